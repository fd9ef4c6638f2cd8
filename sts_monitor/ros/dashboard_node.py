"""sts_dashboard: the operator's live page in a browser, fed by the monitor's topics.

Subscribes (never publishes anything the monitor or the rig reads):

* ``/sts/balance_state`` (raw CDR, best effort, keep last ``state_depth``: a slow dashboard loses
  display samples, counted, and never holds up the monitor's publisher);
* ``/sts/alert`` (reliable, transient local), ``/sts/trial_events`` (the monitor's),
  ``/sts/ground_truth/trial_events`` (labels of a played session), ``/sts/perturbation/cue`` and
  ``/sts/perturbation/command`` (the rig manager's plan and pulls), ``/diagnostics``.

Every message goes to :class:`sts_monitor.dashboard.view_model.DashboardModel`; a timer at
``display_rate`` hands the changed sections to the web server
(:class:`sts_monitor.dashboard.server.DashboardServer`), which streams them to the page. The basin
and map drawn are those of the profile the monitor reports on /diagnostics (``profile`` overrides).

Parameters: ``host`` (127.0.0.1; anything else logs a warning), ``port`` (8080; 0 = any free port,
the URL is logged), ``display_rate`` [Hz], ``profile``, ``controller``, ``map_model``,
``stale_after`` [s], ``max_clients``, ``state_depth``.

Run: ``python -m sts_monitor.ros.dashboard_node --ros-args -p port:=8080`` then open the logged URL.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from sts_monitor.dashboard.basin_view import BasinView
from sts_monitor.dashboard.server import DashboardServer, bind_warning
from sts_monitor.dashboard.view_model import DashboardConfig, DashboardModel, PullCommand
from sts_monitor.errors import StsMonitorError
from sts_monitor.messages.cdr import CdrError, decode_balance_state
from sts_monitor.messages.conversions import alert_sample, balance_sample, event_sample, stamp_ns
from sts_monitor.ros_support.callback_guard import CallbackGuard
from sts_monitor.ros_support.node_common import refuse_unknown_parameters, ALERT_QOS, EVENT_QOS, declare, lost_callbacks, qos, run_node
from sts_monitor_msgs.msg import BalanceState, PerturbationCommand, RiskAlert, TrialEvent
from sts_monitor.core.vocabulary import Topic, relative

CUE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     history=HistoryPolicy.KEEP_LAST)
RELIABLE_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
DIRECTIONS = {PerturbationCommand.DIRECTION_FORWARD: "forward", PerturbationCommand.DIRECTION_BACKWARD: "backward"}

PARAMS: dict[str, tuple[Any, str, float | None, float | None]] = {
    "host": ("127.0.0.1", "address to listen on; not loopback = anyone on the network sees the page (warned)", None, None),
    "port": (8080, "TCP port (0: any free port; the URL is logged)", 0, 65535),
    "display_rate": (25.0, "frames per second sent to the page (the monitor's rate is not touched) [Hz]", 1.0, 60.0),
    "profile": ("", "subject profile to draw; '' = the one balance_monitor reports on /diagnostics", None, None),
    "controller": ("", "basin to draw; '' = the monitor's", None, None),
    "map_model": ("", "map whose error bar is drawn; '' = the monitor's (else simple)", None, None),
    "stale_after": (0.5, "no BalanceState for this long is shown as UNKNOWN [s]", 0.05, 10.0),
    "max_clients": (8, "pages served at once", 1, 64),
    "state_depth": (500, "BalanceState queue (best effort; overflow = display samples dropped, counted)", 1, 10000),
}


class DashboardNode(Node):
    """Subscriptions -> :class:`DashboardModel`; a display-rate timer -> :class:`DashboardServer`."""

    def __init__(self) -> None:
        super().__init__("sts_dashboard")
        p = {name: declare(self, name, d, desc, lo, hi) for name, (d, desc, lo, hi) in PARAMS.items()}
        self.fixed_profile = str(p["profile"])
        self.model = DashboardModel(DashboardConfig(controller=str(p["controller"]), map_model=str(p["map_model"]),
                                                    stale_after_s=float(p["stale_after"])))
        self.loaded_path = ""
        if self.fixed_profile:
            self._load(self.fixed_profile)
        self.server = DashboardServer(str(p["host"]), int(p["port"]), max_clients=int(p["max_clients"])).start()
        warning = bind_warning(str(p["host"]), self.server.port)
        if warning:
            self.get_logger().warning(warning)
        c = self.model.counters
        g = CallbackGuard(self, self.model.counters)  # no callback ends the node (ros_support/callback_guard.py)
        self.create_subscription(BalanceState, relative(Topic.BALANCE_STATE),
                                 g.wrap(self.on_state), qos("best_effort", int(p["state_depth"])), raw=True,
                                 event_callbacks=lost_callbacks(c))
        self.create_subscription(RiskAlert, relative(Topic.ALERT), g.wrap(self.on_alert), ALERT_QOS)
        self.create_subscription(TrialEvent, relative(Topic.TRIAL_EVENTS), g.wrap(self.on_event), EVENT_QOS)
        self.create_subscription(TrialEvent, relative(Topic.GROUND_TRUTH_EVENTS), g.wrap(self.on_truth), EVENT_QOS)
        self.create_subscription(TrialEvent, relative(Topic.PERTURBATION_CUE), g.wrap(self.on_cue), CUE_QOS)
        self.create_subscription(PerturbationCommand, relative(Topic.PERTURBATION_COMMAND), g.wrap(self.on_pull), RELIABLE_QOS)
        self.create_subscription(DiagnosticArray, relative(Topic.DIAGNOSTICS), g.wrap(self.on_diagnostics), RELIABLE_QOS)
        self.create_timer(1.0 / float(p["display_rate"]), g.wrap(self.on_tick))
        refuse_unknown_parameters(self)
        self.get_logger().info(f"sts_dashboard: serving {self.server.url}")

    # -- profile ---------------------------------------------------------------------------------
    def _load(self, path: str) -> None:
        from sts_monitor.io.profile import load_profile

        self.loaded_path = path
        try:
            self.model.set_view(BasinView(load_profile(path), path), path)
            self.get_logger().info(f"sts_dashboard: drawing the basins and maps of {path}")
        except (StsMonitorError, OSError) as exc:
            self.model.set_view(None, path)
            self.get_logger().error(f"sts_dashboard: cannot draw profile {path}: {exc}")

    # -- inputs ----------------------------------------------------------------------------------
    def on_state(self, data: bytes) -> None:
        t_mono, t_wall = time.monotonic_ns(), time.time_ns()
        try:
            f = decode_balance_state(data)
            sample, latency = f.sample, f.processing_latency
        except CdrError:  # an unusual peer's encoding: rclpy's own deserialisation, slower, never misread
            try:
                msg = deserialize_message(data, BalanceState)
                sample, latency = balance_sample(msg), float(msg.processing_latency)
            except Exception:
                self.model.counters["undecodable"] += 1
                return
        self.model.on_state(sample, latency, t_mono, t_wall)

    def on_alert(self, m: RiskAlert) -> None:
        self.model.on_alert(alert_sample(m))

    def on_event(self, m: TrialEvent) -> None:
        self.model.on_event(event_sample(m), truth=False)

    def on_truth(self, m: TrialEvent) -> None:
        self.model.on_event(event_sample(m), truth=True)

    def on_cue(self, m: TrialEvent) -> None:
        self.model.on_cue(event_sample(m))

    def on_pull(self, m: PerturbationCommand) -> None:
        self.model.on_pull(PullCommand(stamp_ns(m.header), m.trial_id, DIRECTIONS.get(m.direction, str(m.direction)),
                                       float(m.peak_force), float(m.target_percent_sts), float(m.trigger_percent_sts),
                                       m.reason))

    def on_diagnostics(self, m: DiagnosticArray) -> None:
        now = time.monotonic_ns()
        for s in m.status:
            level = s.level[0] if isinstance(s.level, (bytes, bytearray)) else int(s.level)
            self.model.on_diagnostics(s.name, level, s.message, {kv.key: kv.value for kv in s.values}, now)

    # -- display ---------------------------------------------------------------------------------
    def on_tick(self) -> None:
        if not self.fixed_profile:
            want = self.model.monitor_profile()
            if want and want != self.loaded_path:
                self._load(want)
        self.server.publish(self.model.sections(time.monotonic_ns(), time.time_ns()))

    def on_shutdown(self) -> None:
        self.server.stop()


def main(args: list[str] | None = None) -> int:
    """Console entry point ``sts_dashboard``."""
    return run_node(DashboardNode, args, executor="events")


if __name__ == "__main__":
    sys.exit(main())
