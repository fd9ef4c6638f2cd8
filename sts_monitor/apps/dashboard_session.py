"""A session bag played live through com_estimator -> balance_monitor -> sts_dashboard.

``sts-monitor dashboard --bag B --profile P`` and the dashboard's screenshots and browser tests use
this: the nodes run as separate processes in an isolated ROS domain (the same parameter files a
lab uses, every hop lossless so the judgement equals a replay's), the dashboard node serves the
page, and our bag player plays the session at ``rate`` times real time (x1 or faster), telling
the monitor each trial's labelled strategy as an operator would.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sts_monitor.apps.node_processes import REPO, ros_env, spawn_node, stop_node
from sts_monitor.errors import StsMonitorError

URL_RE = re.compile(r"sts_dashboard: serving (http://\S+)")


class DashboardSessionError(StsMonitorError):
    """A node did not start or the bag could not be played; the message names the log to read."""


def config_dir() -> Path:
    """The package's ``config/`` (checkout or install: :func:`sts_monitor.io.package_data.config_dir`)."""
    from sts_monitor.io.package_data import config_dir as package_config_dir

    return package_config_dir()


@dataclass
class DashboardSession:
    """Context manager: on entry the three nodes run and :attr:`url` serves the page; :meth:`play`
    plays the bag; on exit every process is stopped (SIGINT, then SIGKILL)."""

    bag: Path
    profile: Path
    rate: float = 1.0
    host: str = "127.0.0.1"
    port: int = 8080
    display_rate: float = 25.0
    strategy: str = "N"
    domain: int | None = None
    until_s: float | None = None
    workdir: Path | None = None
    start_timeout_s: float = 120.0
    scene_markers: bool = False        # also run sts_scene_markers (MarkerArray for RViz / Foxglove)
    url: str = ""
    env: dict[str, str] = field(default_factory=dict)
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.rate < 1.0:
            raise DashboardSessionError(f"rate {self.rate:g}: the dashboard replays at x1 or faster")
        self.work = Path(self.workdir or tempfile.mkdtemp(prefix="sts_dashboard_"))
        self.work.mkdir(parents=True, exist_ok=True)
        self.env = self.env or ros_env(self.domain)

    def log(self, name: str) -> Path:
        return self.work / f"{name}.log"

    def __enter__(self) -> "DashboardSession":
        cfg = config_dir()
        q = {"input_reliability": "reliable", "input_depth": 2000}
        try:
            self.procs["com_estimator"] = spawn_node(
                "sts_monitor.ros.com_estimator_node", {**q, "output_depth": 2000, "profile": str(self.profile)},
                self.env, self.log("com_estimator"), params_file=cfg / "com_estimator.yaml")
            self.procs["balance_monitor"] = spawn_node(
                "sts_monitor.ros.balance_monitor_node",
                {**q, "state_reliability": "reliable", "state_depth": 2000, "profile": str(self.profile),
                 "strategy": self.strategy}, self.env, self.log("balance_monitor"),
                params_file=cfg / "balance_monitor.yaml")
            self.procs["sts_dashboard"] = spawn_node(
                "sts_monitor.ros.dashboard_node", {"host": self.host, "port": int(self.port),
                                                   "display_rate": float(self.display_rate)},
                self.env, self.log("sts_dashboard"))
            if self.scene_markers:
                self.procs["sts_scene_markers"] = spawn_node("sts_monitor.ros.scene_markers_node", {}, self.env,
                                                             self.log("sts_scene_markers"))
            self.url = self._wait_url()
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _wait_url(self) -> str:
        deadline = time.monotonic() + self.start_timeout_s
        while time.monotonic() < deadline:
            for name, p in self.procs.items():
                if p.poll() is not None:
                    raise DashboardSessionError(f"{name} exited with code {p.returncode}; see {self.log(name)}")
            m = URL_RE.search(self.log("sts_dashboard").read_text(errors="replace"))
            if m:
                return m.group(1)
            time.sleep(0.1)
        raise DashboardSessionError(f"sts_dashboard did not report its URL within {self.start_timeout_s:g} s; "
                                    f"see {self.log('sts_dashboard')}")

    def player_command(self) -> list[str]:
        cmd = [sys.executable, "-m", "sts_monitor.ros.bag_player", str(self.bag), "--rate", str(self.rate),
               "--reliability", "reliable", "--depth", "2000", "--wait", "/sts/markers:2", "/sts/cable_force:1",
               "--wait-graph", "/sts/com:1:1", "--settle", "2.0", "--linger", "2",
               "--set-strategy", "/balance_monitor/set_strategy"]
        if self.until_s is not None:
            cmd += ["--until", str(self.until_s)]
        return cmd

    def start_player(self) -> subprocess.Popen:
        """Start playing the bag; returns the player process (stdout: its JSON summary)."""
        p = subprocess.Popen(self.player_command(), env=self.env, stdout=subprocess.PIPE,
                             stderr=open(self.log("bag_player"), "w"), text=True, cwd=str(REPO))
        self.procs["bag_player"] = p
        return p

    def finish_player(self, p: subprocess.Popen, timeout: float) -> dict[str, Any]:
        import json

        out, _ = p.communicate(timeout=timeout)
        if p.returncode != 0:
            raise DashboardSessionError(f"the bag player failed ({p.returncode}); see {self.log('bag_player')}")
        lines = [ln for ln in out.strip().splitlines() if ln.startswith("{")]
        return json.loads(lines[-1]) if lines else {}

    def play(self, timeout: float = 1800.0) -> dict[str, Any]:
        """Play the bag to its end (blocking); returns the player's summary."""
        return self.finish_player(self.start_player(), timeout)

    def __exit__(self, *exc: object) -> None:
        for name in ("bag_player", "sts_scene_markers", "sts_dashboard", "balance_monitor", "com_estimator"):
            p = self.procs.get(name)
            if p is not None:
                stop_node(p)


def serve_bag(session: DashboardSession, linger_s: float | None, say: Any = print) -> dict[str, Any]:
    """Run ``session``: say the URL, play the bag, keep serving ``linger_s`` seconds (None: until
    interrupted), stop everything; returns the player's summary."""
    with session:
        say(f"dashboard: open {session.url} (playing {session.bag} at x{session.rate:g}; logs in {session.work})")
        summary = session.play()
        say(f"dashboard: bag played ({summary.get('played', {})}); "
            + ("serving until Ctrl-C" if linger_s is None else f"serving {linger_s:g} s more"))
        end = None if linger_s is None else time.monotonic() + linger_s
        try:
            while end is None or time.monotonic() < end:
                if session.procs["sts_dashboard"].poll() is not None:
                    break
                time.sleep(0.2)
        except KeyboardInterrupt:
            pass
    return summary
