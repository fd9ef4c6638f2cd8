"""The live pipeline over DDS on a recorded session, checked against a replay of the same bag.

:func:`run_live` starts ``com_estimator`` and ``balance_monitor`` as plain processes (``--ros-args``,
the parameter files a lab uses), a recorder for their outputs and our small bag player, which plays
the bag into DDS at its recorded pace (``ros2 bag`` does not exist in a pip install), and stops
everything cleanly when the bag has been played. :func:`run_demo` adds what ``sts-monitor demo``
shows: the replay of the same bag without DDS (:func:`sts_monitor.io.replay.run_replay`), the
live/replay parity and the accuracy against the session's ground truth.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypedDict

from sts_monitor.apps.node_processes import REPO, spawn_node, stop_node
from sts_monitor.core.evaluation.session_scores import GroupScores
from sts_monitor.errors import StsMonitorError
from sts_monitor.io.node_params import default_config_dir, load_params
from sts_monitor.io.profile import load_profile
from sts_monitor.io.detection_scores import score_outputs
from sts_monitor.io.replay import ReplayResult, parity, run_replay
from sts_monitor.io.session_evaluation import evaluate_by_strategy
from sts_monitor.core.vocabulary import Topic



class LiveRun(TypedDict, total=False):
    """What :func:`run_live` reports: exit codes, counts per topic and the node logs."""

    logs: dict[str, str]  # node name -> log file
    player_rc: int
    played: dict[str, int]  # topic -> messages the player published
    recorder_rc: int
    recorded: dict[str, int]  # topic -> messages the recorder wrote
    com_estimator_rc: int
    balance_monitor_rc: int


class LiveRunError(StsMonitorError):
    """A node, the recorder or the bag player of a live run failed (the message says which, and its log)."""


def default_profile() -> Path:
    """The shipped demo profile: the subject profile in the package's ``config/demo_profile/`` (from
    ``sts-monitor fit``), found in the checkout or the install (:mod:`sts_monitor.io.package_data`)."""
    from sts_monitor.io.package_data import demo_profile

    return demo_profile()


def default_bag() -> Path:
    """The shipped demo session, ``bags/demo_session`` of the checkout or of the install."""
    from sts_monitor.io.package_data import demo_bag

    return demo_bag()


def _start_nodes(profile: Path | str, env: dict[str, str], cfg: Path, work: Path, reliable: bool, strategy: str,
                 controller: str | None, com_direct: bool = False) -> tuple[subprocess.Popen | None, subprocess.Popen]:
    """com_estimator (none with ``com_direct``) and balance_monitor; ``reliable``: reliable QoS with
    deep queues on every hop."""
    q: dict[str, Any] = {"input_reliability": "reliable", "input_depth": 2000} if reliable else {}
    com = None if com_direct else spawn_node("sts_monitor.ros.com_estimator_node",
                     {**q, **({"output_depth": 2000} if reliable else {}), "profile": str(profile)}, env,
                     work / "com_estimator.log", params_file=cfg / "com_estimator.yaml")
    mon = spawn_node("sts_monitor.ros.balance_monitor_node",
                     {**q, **({"state_reliability": "reliable", "state_depth": 2000} if reliable else {}),
                      "profile": str(profile), "strategy": strategy, **({"controller": controller} if controller else {}),
                      "trial_start_topic": Topic.GROUND_TRUTH_EVENTS},  # the played session's trial ids
                     env, work / "balance_monitor.log", params_file=cfg / "balance_monitor.yaml")
    return com, mon


def _start_recorder(out: Path | str, env: dict[str, str], reliable: bool, nodes: dict[str, subprocess.Popen],
                    work: Path) -> subprocess.Popen:
    """The recorder of the nodes' outputs, once it says it is ready (and the nodes still run)."""
    rec_cmd = [sys.executable, "-m", "sts_monitor.ros.recorder", str(out), "--reliability",
               "reliable" if reliable else "best_effort", "--depth", "5000", "--idle-exit", "4",
               "--wait-publishers", "--wait-timeout", "90"]
    rec = subprocess.Popen(rec_cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=str(REPO))
    deadline = time.monotonic() + 120
    line = ""
    while time.monotonic() < deadline:
        line = rec.stdout.readline() if rec.stdout else ""
        if "recorder: ready" in line or rec.poll() is not None:
            break
        if any(p.poll() is not None for p in nodes.values()):
            break
    if "recorder: ready" not in line:
        stop_node(rec)
        raise LiveRunError(f"the recorder did not start: {rec.stderr.read() if rec.stderr else ''}")
    for name, p in nodes.items():
        if p.poll() is not None:
            stop_node(rec)
            raise LiveRunError(f"{name} exited with code {p.returncode}; see {work / (name + '.log')}")
    return rec


def _play(bag: Path | str, env: dict[str, str], rate: float, reliable: bool, follow_strategy: bool,
          until_s: float | None, timeout: float, com_direct: bool = False) -> dict[str, int]:
    """Play ``bag`` into DDS once the nodes have subscribed; returns the player's counts per topic.
    ``com_direct``: the bag's /sts/com goes straight to balance_monitor (an external CoM source)."""
    waits = (["--com-direct", "--wait", f"{Topic.COM}:1"] if com_direct else
             ["--wait", f"{Topic.MARKERS}:2", f"{Topic.CABLE_FORCE}:1", "--wait-graph", f"{Topic.COM}:1:1"])
    play_cmd = [sys.executable, "-m", "sts_monitor.ros.bag_player", str(bag), "--rate", str(rate),
                "--reliability", "reliable" if reliable else "best_effort", "--depth", "2000" if reliable else "10",
                *waits, "--settle", "3.0", "--linger", "3"]
    if follow_strategy:
        play_cmd += ["--set-strategy", "/balance_monitor/set_strategy"]
    if until_s is not None:
        play_cmd += ["--until", str(until_s)]
    player = subprocess.run(play_cmd, env=env, capture_output=True, text=True, timeout=timeout, cwd=str(REPO))
    if player.returncode != 0:
        raise LiveRunError(f"the bag player failed ({player.returncode}): {player.stderr.strip()[-2000:]}")
    played: dict[str, int] = json.loads(player.stdout.strip().splitlines()[-1])["played"]
    return played


def run_live(bag: Path | str, profile: Path | str, out: Path | str, env: dict[str, str], rate: float = 1.0,
             reliable: bool = True, config_dir: Path | None = None, strategy: str = "N", workdir: Path | None = None,
             timeout: float = 600.0, controller: str | None = None, follow_strategy: bool = False,
             until_s: float | None = None, com_direct: bool = False) -> LiveRun:
    """Play ``bag`` through live com_estimator → balance_monitor over DDS and record the outputs to ``out``.

    ``reliable`` switches every hop to reliable QoS with deep queues (lossless: what a recording or
    a parity check needs); otherwise the nodes run with their configured sensor-data QoS.
    ``follow_strategy`` has the player switch the monitor's strategy at each TRIAL_START, ``until_s``
    plays only the bag's first seconds. ``com_direct`` runs no com_estimator: the player plays the
    bag's /sts/com to balance_monitor, as an external real-time CoM source would publish it (the
    replay to compare with is ``run_replay(com_source="com")``). Returns the exit codes (``com_estimator_rc``,
    ``balance_monitor_rc``, ``player_rc``, ``recorder_rc``), the player's and recorder's counts per
    topic (``played``, ``recorded``) and the node log paths (``logs``).

    Raises
    ------
    LiveRunError
        When a node, the recorder or the player fails (the nodes are stopped first).
    """
    cfg = config_dir or default_config_dir()
    work = Path(workdir or tempfile.mkdtemp(prefix="sts_live_"))
    work.mkdir(parents=True, exist_ok=True)
    com, mon = _start_nodes(profile, env, cfg, work, reliable, strategy, controller, com_direct)
    rec = None
    nodes = {"balance_monitor": mon, **({"com_estimator": com} if com is not None else {})}
    result: LiveRun = {"logs": {name: str(work / f"{name}.log") for name in nodes}}
    try:
        rec = _start_recorder(out, env, reliable, nodes, work)
        played = _play(bag, env, rate, reliable, follow_strategy, until_s, timeout, com_direct)
        result["player_rc"] = 0
        result["played"] = played
        out_text, _ = rec.communicate(timeout=timeout)
        result["recorder_rc"] = rec.returncode
        lines = [ln for ln in out_text.strip().splitlines() if ln.startswith("{")]
        result["recorded"] = json.loads(lines[-1])["recorded"] if lines else {}
    finally:
        if com is not None:
            result["com_estimator_rc"] = stop_node(com)
        result["balance_monitor_rc"] = stop_node(mon)
        if rec is not None and rec.poll() is None:
            stop_node(rec)
    return result


@dataclass
class DemoResult:
    """What a demo run produced: the live run, the replay of the same bag, their parity and the scores."""

    live: LiveRun
    live_s: float  # wall time of the live run
    replay: ReplayResult
    parity: dict[str, Any]  # io.replay.parity of the recording and the replay
    scores: dict[str, GroupScores]  # online detection per strategy and overall (io.detection_scores)
    offline_comparison: dict[str, dict[str, Any]]  # per strategy, io.session_evaluation.evaluate_session


def run_demo(bag: Path, profile: Path, out_dir: Path, env: dict[str, str], rate: float = 1.0, reliable: bool = True,
             strategy: str = "N", controller: str | None = None, until_s: float | None = None) -> DemoResult:
    """Live run of ``bag`` (strategies followed per trial) recorded to ``out_dir/live_outputs``, its
    replay, their parity, the online scores against the session's ground truth and the offline
    Appendix-B comparison; both are also written to ``out_dir/accuracy.json`` (``online``,
    ``offline_comparison`` with the per-trial rows)."""
    t0 = time.monotonic()
    live = run_live(bag, profile, out_dir / "live_outputs", env, rate=rate, reliable=reliable, strategy=strategy,
                    workdir=out_dir, controller=controller, follow_strategy=True, until_s=until_s)
    live_s = time.monotonic() - t0
    prof = load_profile(profile)
    params, com_params = load_params()
    if controller:
        params["controller"] = controller
    res = run_replay(bag, prof, strategy, params, com_params, follow_strategy=True, until_s=until_s)
    par = parity(out_dir / "live_outputs", res)
    scores = score_outputs(bag, res.states, res.latencies, res.events, float(com_params["lag_s"]))
    accs = evaluate_by_strategy(bag, prof, res, params["controller"], float(com_params["lag_s"]))
    (out_dir / "accuracy.json").write_text(json.dumps({"online": {k: g.as_dict() for k, g in scores.items()},
                                                       "offline_comparison": accs}, indent=2, default=str))
    return DemoResult(live, live_s, res, par, scores, accs)
