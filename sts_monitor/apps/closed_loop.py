"""A whole cable-pull protocol, closed loop, on one machine, in real time (``sts-monitor closed-loop``).

:func:`run_closed_loop` starts as plain processes (``--ros-args``; one private ``ROS_DOMAIN_ID``,
localhost discovery): the simulated subject (the synthesiser's forward dynamics stepped against the
wall clock), the simulated rig (commands → ``/sts/cable_force``), com_estimator and balance_monitor
(the live monitor with the given subject profile), the perturbation_manager (the protocol, its
interlocks and its log) and the example exoskeleton consumer (which measures end-to-end latency).
It arms the manager through its service (and re-arms it when an interlock disarmed it, as an
operator would, saying why), waits until the protocol is complete, stops everything and
summarises the run (:func:`run_summary`): trigger timing against the target %STS (online, at the
monitor's PERTURBATION_ONSET, and on the subject's ground truth), outcomes per strategy and force
level from the monitor and from the simulator, and the latency the exoskeleton consumer saw.

Output folder: ``log/`` (the manager's trial log: plan.json, trials.jsonl, trials.csv,
events.jsonl), ``ground_truth.jsonl``, ``exo_stats.json``, ``logs/<node>.log``, ``summary.json``.
Running again with the same folder resumes the protocol where it stopped.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sts_monitor.apps.node_processes import REPO, respawn_node, ros_env, spawn_node, stop_node
from sts_monitor.io.protocol_file import load_protocol
from sts_monitor.core.rig.trial_log import summarise
from sts_monitor.errors import StsMonitorError

if TYPE_CHECKING:  # rclpy only when a session runs (the CLI imports this module to build its parser)
    from rclpy.client import Client
    from rclpy.node import Node


def _package_config_dir() -> Path:
    """The package's ``config/`` (checkout or install); this checkout's path when neither is found."""
    from sts_monitor.io.package_data import PackageDataError, config_dir

    try:
        return config_dir()
    except PackageDataError:
        return REPO / "config"


DEFAULT_CONFIG_DIR = _package_config_dir()
DEFAULT_PROTOCOL = DEFAULT_CONFIG_DIR / "perturbation_protocol.yaml"
PARAMETER_FILES = ("perturbation_manager.yaml", "balance_monitor.yaml", "com_estimator.yaml")


class ClosedLoopError(StsMonitorError):
    """A closed-loop run cannot start or did not finish (names the file, process or limit)."""


@dataclass
class ClosedLoopSettings:
    """What ``sts-monitor closed-loop`` runs: the protocol, the profile, the simulated subject, the limits."""

    profile: Path  # subject profile .npz for com_estimator and balance_monitor
    out: Path  # output folder (an existing one is resumed)
    protocol: Path = DEFAULT_PROTOCOL
    strategies: str | None = None  # comma list: only these strategies of the protocol, in this order
    repetitions: int | None = None  # override of the repetitions per level and direction
    config_dir: Path = DEFAULT_CONFIG_DIR  # the PARAMETER_FILES
    session_seed: int = 0  # simulated subject: seed of `sts-monitor simulate` (the profile's subject)
    subject_index: int = 0  # simulated subject: index in that session
    seed: int = 1  # the live subject's tempo and pauses
    frame_rate: float = 120.0  # marker frame rate of the simulated subject [Hz]
    marker_noise: float = 0.0  # white noise of the simulated markers [m]
    publish_com: bool = False  # the simulated subject publishes /sts/com itself (no com_estimator)
    domain: int | None = None  # ROS_DOMAIN_ID (default from the pid)
    timeout: float = 3600.0  # give up after this many seconds [s]
    rearm: bool = True  # re-arm after an interlock disarmed the manager
    manager_params: list[str] = field(default_factory=list)  # extra NAME:=VALUE for perturbation_manager


def effective_protocol(settings: ClosedLoopSettings) -> Path:
    """The protocol file the manager runs: ``settings.protocol`` as is, or filtered by strategies and
    repetitions into ``OUT/protocol.yaml``."""
    import yaml

    if settings.strategies is None and settings.repetitions is None:
        return settings.protocol
    try:
        doc = yaml.safe_load(settings.protocol.read_text())
        proto = doc["protocol"]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise ClosedLoopError(f"cannot read the protocol {settings.protocol}: {exc}") from None
    if settings.strategies is not None:
        order = [x.strip() for x in settings.strategies.split(",") if x.strip()]
        unknown = [x for x in order if x not in proto.get("strategies", {})]
        if unknown or not order:
            raise ClosedLoopError(f"--strategies {settings.strategies!r}: not in the protocol's strategies "
                                  f"{list(proto.get('strategies', {}))}")
        proto["strategy_order"] = order
        proto["strategies"] = {k: v for k, v in proto["strategies"].items() if k in order}
    if settings.repetitions is not None:
        if settings.repetitions < 1:
            raise ClosedLoopError("--repetitions must be >= 1")
        proto.setdefault("defaults", {})["repetitions"] = settings.repetitions
        for v in proto["strategies"].values():
            if isinstance(v, dict):
                v.pop("repetitions", None)
    settings.out.mkdir(parents=True, exist_ok=True)
    path = settings.out / "protocol.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def match_ground_truth(rows: list[dict[str, Any]], truth: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows with ``true_onset_percent_sts`` and ``true_outcome`` from the simulator, matched by time.

    A pulled row matches the ground-truth trial whose pull reached the subject within 1 s after the
    command was issued (both on the wall clock of this machine).
    """
    out = []
    for r in rows:
        r = dict(r)
        r["true_outcome"] = None
        if r["status"] == "pulled" and r.get("command_wall_time"):
            best = None
            for g in truth:
                if g.get("pull_onset") is None or not math.isfinite(g["pull_onset"]):
                    continue
                dt = g["t0_wall"] + g["pull_onset"] - r["command_wall_time"]
                if -0.05 <= dt <= 1.0 and (best is None or dt < best[0]):
                    best = (dt, g)
            if best is not None:
                r["true_onset_percent_sts"] = best[1]["pull_percent_sts"]
                r["true_outcome"] = best[1]["outcome"]
                r["command_to_force_s"] = best[0]
        out.append(r)
    return out


def _read_jsonl_rows(out: Path) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The manager's trial rows (last record per index and attempt) and the simulator's ground truth."""
    rows = {}
    journal = out / "log" / "trials.jsonl"
    if journal.exists():
        for line in journal.read_text().splitlines():
            try:
                r = json.loads(line)
            except json.JSONDecodeError:
                continue
            rows[(r["index"], r["attempt"])] = r
    truth = []
    gt = out / "ground_truth.jsonl"
    if gt.exists():
        truth = [json.loads(x) for x in gt.read_text().splitlines() if x.strip()]
    return [rows[k] for k in sorted(rows)], truth


def run_summary(out: Path) -> dict[str, Any]:
    """Figures of a (finished or partial) closed-loop run in ``out``
    (:func:`sts_monitor.core.rig.trial_log.summarise` plus the ground-truth comparison)."""
    rows, truth = _read_jsonl_rows(out)
    matched = match_ground_truth(rows, truth)
    s = summarise(matched)
    true_out: dict[str, dict[str, dict[str, int]]] = {}
    agree = total = 0
    lat = []
    for r in matched:
        if r["status"] != "pulled" or r.get("true_outcome") is None:
            continue
        d = true_out.setdefault(r["strategy"], {}).setdefault(r["level"], {})
        d[r["true_outcome"]] = d.get(r["true_outcome"], 0) + 1
        total += 1
        agree += int(r["true_outcome"] == r["outcome"])
        lat.append(r["command_to_force_s"])
    s["ground_truth_outcomes"] = true_out
    s["monitor_outcome_agrees_with_truth"] = {"agree": agree, "of": total}
    if lat:
        lat.sort()
        s["command_to_force_onset_ms"] = {"p50": 1e3 * lat[len(lat) // 2], "max": 1e3 * lat[-1], "n": len(lat)}
    exo = out / "exo_stats.json"
    if exo.exists():
        s["exo_consumer"] = json.loads(exo.read_text())
    s["simulated_trials"] = len(truth)
    return s


def _start_nodes(settings: ClosedLoopSettings, protocol_file: Path, first_strategy: str, env: dict[str, str],
                 procs: dict[str, subprocess.Popen]) -> None:
    """Start every node of the loop into ``procs`` (filled as they start, so a failure stops those started)."""
    out, cfg, logs = settings.out, settings.config_dir, settings.out / "logs"
    profile = str(settings.profile.resolve())
    procs["rig_driver_sim"] = spawn_node("sts_monitor.ros.rig_driver_sim_node", {}, env, logs / "rig_driver_sim.log",
                                         cfg / "perturbation_manager.yaml")
    procs["simulated_subject"] = spawn_node(
        "sts_monitor.ros.simulated_subject_node",
        {"session_seed": settings.session_seed, "subject_index": settings.subject_index, "seed": settings.seed,
         "frame_rate": float(settings.frame_rate), "marker_noise": float(settings.marker_noise),
         "publish_com": bool(settings.publish_com), "ground_truth_log": str((out / "ground_truth.jsonl").resolve())},
        env, logs / "simulated_subject.log")
    if not settings.publish_com:
        procs["com_estimator"] = spawn_node("sts_monitor.ros.com_estimator_node",
                                            {"profile": profile, "rate_hz": float(settings.frame_rate)}, env,
                                            logs / "com_estimator.log", cfg / "com_estimator.yaml")
    procs["balance_monitor"] = spawn_node("sts_monitor.ros.balance_monitor_node",
                                          {"profile": profile, "strategy": first_strategy}, env,
                                          logs / "balance_monitor.log", cfg / "balance_monitor.yaml")
    procs["perturbation_manager"] = spawn_node(
        "sts_monitor.ros.perturbation_manager_node",
        {"protocol_file": str(protocol_file.resolve()), "log_dir": str((out / "log").resolve()),
         "exit_when_complete": True}, env, logs / "perturbation_manager.log",
        cfg / "perturbation_manager.yaml", extra=list(settings.manager_params))
    procs["exo_consumer_example"] = spawn_node("sts_monitor.ros.exo_consumer_example_node",
                                               {"stats_file": str((out / "exo_stats.json").resolve())}, env,
                                               logs / "exo_consumer_example.log")


def _arm(node: Node, client: Client, on: bool, timeout: float = 5.0) -> tuple[bool, str]:
    """Call the manager's ``~/arm`` (std_srvs/SetBool); returns its success flag and message."""
    import rclpy
    from std_srvs.srv import SetBool

    fut = client.call_async(SetBool.Request(data=on))
    end = time.monotonic() + timeout
    while not fut.done() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    if not fut.done():
        return False, "no answer from ~/arm"
    res = fut.result()
    return bool(res.success), str(res.message)


MAX_RESTARTS = 3  # per node and session: a node that keeps dying is a fault to look at, not to hide


def restart_dead_nodes(procs: dict[str, subprocess.Popen], env: dict[str, str], logs: Path,
                       restarts: dict[str, int], max_restarts: int = MAX_RESTARTS) -> bool:
    """Restart every node of ``procs`` that exited (its log says so); True when the manager finished.

    The manager resumes from its trial log (a pull whose outcome it never saw is logged
    ``unconfirmed``/``unknown``), the others start afresh. A node that died more than
    ``max_restarts`` times ends the session (ClosedLoopError).
    """
    for name, p in list(procs.items()):
        if p.poll() is None:
            continue
        if name == "perturbation_manager" and p.returncode == 0:
            return True
        restarts[name] = restarts.get(name, 0) + 1
        if restarts[name] > max_restarts:
            raise ClosedLoopError(f"{name} exited with code {p.returncode} for the {restarts[name]}th time; "
                                  f"see {logs / (name + '.log')}")
        print(f"closed-loop: {name} exited with code {p.returncode}; restarting it "
              f"({restarts[name]}/{max_restarts})", flush=True)
        procs[name] = respawn_node(p, env, logs / (name + ".log"))
    return False


def _operate(settings: ClosedLoopSettings, env: dict[str, str], procs: dict[str, subprocess.Popen]) -> None:
    """The operator: arm, re-arm after an interlock, wait for the manager to finish."""
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR")})
    import rclpy
    from std_srvs.srv import SetBool

    rclpy.init()
    node = rclpy.create_node("closed_loop_operator")
    try:
        client = node.create_client(SetBool, "/perturbation_manager/arm")
        deadline = time.monotonic() + settings.timeout
        armed_once = False
        last_msg = ""
        next_try = 0.0
        restarts: dict[str, int] = {}
        while time.monotonic() < deadline:
            if restart_dead_nodes(procs, env, settings.out / "logs", restarts):
                return
            rclpy.spin_once(node, timeout_sec=0.2)
            if time.monotonic() < next_try or not client.service_is_ready():
                continue
            if armed_once and not settings.rearm:
                continue
            ok, msg = _arm(node, client, True)
            if ok and msg == "armed":
                print(f"closed-loop: {'re-' if armed_once else ''}armed", flush=True)
            elif not ok and msg != last_msg:
                print(f"closed-loop: {msg}", flush=True)
            last_msg = msg
            armed_once = armed_once or ok
            next_try = time.monotonic() + 2.0
        raise ClosedLoopError(f"the protocol did not finish within {settings.timeout:.0f} s; resume with the same --out")
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def run_closed_loop(settings: ClosedLoopSettings) -> dict[str, Any]:
    """Run the closed-loop session (see the module docstring); returns :func:`run_summary` with the
    processes' ``exit_codes``, also written to ``OUT/summary.json``. Prints the operator's
    arming messages as they happen.

    Raises
    ------
    ClosedLoopError
        Before any process starts when the protocol, the profile or a parameter file is missing or bad;
        after stopping every process when one of them died or the protocol did not finish in time.
    """
    protocol_file = effective_protocol(settings)
    protocol = load_protocol(protocol_file)  # fail fast on a bad protocol
    if not settings.profile.is_file():
        raise ClosedLoopError(f"profile not found: {settings.profile} (make one with `sts-monitor fit`)")
    for name in PARAMETER_FILES:
        if not (settings.config_dir / name).is_file():
            raise ClosedLoopError(f"missing parameter file {settings.config_dir / name}")
    (settings.out / "logs").mkdir(parents=True, exist_ok=True)
    env = ros_env(settings.domain)
    procs: dict[str, subprocess.Popen] = {}
    try:
        _start_nodes(settings, protocol_file, protocol.strategies[0].strategy, env, procs)
        _operate(settings, env, procs)
    finally:
        codes = {name: stop_node(p) for name, p in reversed(list(procs.items()))}
    s = run_summary(settings.out)
    s["exit_codes"] = codes
    (settings.out / "summary.json").write_text(json.dumps(s, indent=1))
    return s
