"""balance_monitor: /sts/com (+ cable force, seat force, toe marker) → BalanceState, RiskAlert, TrialEvent.

Every ComState goes to :class:`sts_monitor.core.live.monitor.BalanceMonitor` (the same object replay
uses) and its judgement is published at once:

* ``/sts/balance_state`` (BalanceState, every sample; best effort, keep last ``state_depth``);
* ``/sts/alert`` (RiskAlert on a level change; reliable, transient local, depth 10);
* ``/sts/trial_events`` (TrialEvent; reliable, depth 50);
* ``/diagnostics`` (DiagnosticArray at ``diagnostics_period``: input rate, drops and their
  causes, latency message received → BalanceState published (p50/p99 of the last 8192, max since
  start), profile in use).

Inputs use sensor-data QoS by default (best effort, keep last); ``input_reliability: reliable``
makes them lossless for recordings and tests. Services: ``~/load_profile``
(sts_monitor_msgs/LoadProfile) and ``~/set_strategy`` (SetStrategy). The lab's TRIAL_STARTs on
``trial_start_topic`` (default ``/sts/perturbation/cue``, the manager's; ``''`` for none) name the
trials on every output. A refused request leaves the
previous profile in use and says why. A bad message never stops the node: it is dropped or judged
UNKNOWN, counted and reported on /diagnostics.

Run: ``python -m sts_monitor.ros.balance_monitor_node --ros-args --params-file config/balance_monitor.yaml``.
"""

from __future__ import annotations

import os
import sys

# One BLAS/OpenMP thread, set before numpy is first imported: the per-sample maths is a few tiny
# matrix-vector products, and BLAS worker threads spin-waiting beside the DDS threads on a small
# machine cost more than they give (issue 3 note). An explicit setting in the environment wins.
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from sts_monitor.core.live.monitor import BalanceMonitor
from sts_monitor.errors import StsMonitorError
from sts_monitor.messages.cdr import encode_balance_state, set_latency
from sts_monitor.messages.conversions import alert_fields, event_fields, fill_rclpy, split_ns
from sts_monitor.io.node_params import BALANCE_PARAMS, RENAMED, monitor_config, strategy_code
from sts_monitor.messages.pipeline import feed_trial_start
from sts_monitor.ros_support.callback_guard import CallbackGuard
from sts_monitor.ros_support.receive import com_to_judgement, markers_to_toe, wrench_to_monitor
from sts_monitor.ros_support.node_common import (refuse_unknown_parameters, ALERT_QOS, lost_callbacks, DIAG_QOS, EVENT_QOS, LatencyStats, declare, diag_status, now_ns,
                                         publish_diagnostics, qos, run_node)
from sts_monitor_msgs.msg import BalanceState, ComState, MarkerSet, RiskAlert, TrialEvent
from sts_monitor_msgs.srv import LoadProfile, SetStrategy
from sts_monitor.core.vocabulary import STRATEGIES, Topic, relative



class BalanceMonitorNode(Node):
    """Parameters, topics, services and diagnostics around :class:`BalanceMonitor`."""

    def __init__(self) -> None:
        super().__init__("balance_monitor")
        p = {name: declare(self, name, d, desc, lo, hi) for name, (d, desc, lo, hi) in BALANCE_PARAMS.items()}
        refuse_unknown_parameters(self, RENAMED)  # before anything slow (the profile) is loaded
        self.params = p
        self.profile_path = p["profile"]
        strategy = strategy_code(p["strategy"])  # N, or natural (the spelling YAML cannot take for false)
        cfg = monitor_config(p)
        self.use_markers = p["use_markers_for_step"]
        in_rel, in_depth = p["input_reliability"], p["input_depth"]
        st_rel, st_depth = p["state_reliability"], p["state_depth"]
        period = p["diagnostics_period"]
        self.monitor = BalanceMonitor(None, strategy, cfg)
        g = self.guard = CallbackGuard(self, self.monitor.counters)  # no callback ends the node
        self.load_message = "no profile loaded"
        if self.profile_path:
            ok, self.load_message = self._load(self.profile_path, strategy)
            if not ok:
                self.get_logger().error(self.load_message)
        self.latency = LatencyStats()
        self._period = {"com": 0}
        self._last_diag_ns = now_ns()
        self.pub_state = self.create_publisher(BalanceState, relative(Topic.BALANCE_STATE), qos(st_rel, st_depth))
        self.pub_alert = self.create_publisher(RiskAlert, relative(Topic.ALERT), ALERT_QOS)
        self.pub_event = self.create_publisher(TrialEvent, relative(Topic.TRIAL_EVENTS), EVENT_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, relative(Topic.DIAGNOSTICS), DIAG_QOS)
        q = qos(in_rel, in_depth)
        self.create_subscription(ComState, relative(Topic.COM), g.wrap(self.on_com), q, raw=True,
                                 event_callbacks=lost_callbacks(self.monitor.counters))
        self.create_subscription(WrenchStamped, relative(Topic.CABLE_FORCE), g.wrap(self.on_cable), q, raw=True)
        self.create_subscription(WrenchStamped, relative(Topic.SEAT_FORCE), g.wrap(self.on_seat), q, raw=True)
        if self.use_markers:
            self.create_subscription(MarkerSet, relative(Topic.MARKERS), g.wrap(self.on_markers), q, raw=True)
        if p["trial_start_topic"]:
            self.create_subscription(TrialEvent, p["trial_start_topic"], g.wrap(self.on_trial_event),
                                     qos(in_rel, max(50, in_depth)))
        self.create_service(LoadProfile, "~/load_profile", g.wrap_service(self.srv_load_profile))
        self.create_service(SetStrategy, "~/set_strategy", g.wrap_service(self.srv_set_strategy))
        self.create_timer(period, g.wrap(self.on_diagnostics))
        self.get_logger().info(f"balance_monitor: {self.load_message}")

    # -- profile -----------------------------------------------------------------------------
    def _load(self, path: str, strategy: str) -> tuple[bool, str]:
        from sts_monitor.io.profile import load_profile

        try:
            prof = load_profile(path)
            msg = self.monitor.load_profile(prof, strategy or None)
        except StsMonitorError as exc:
            self.monitor.counters["profile_refused"] += 1
            return False, f"profile refused: {exc}"
        self.profile_path = path
        return True, f"loaded {path}: {msg}"

    def srv_load_profile(self, req: LoadProfile.Request, resp: LoadProfile.Response) -> LoadProfile.Response:
        ok, msg = self._load(req.path, req.strategy)
        resp.success, resp.message, resp.subject = ok, msg, self.monitor.subject
        if ok:
            self.load_message = msg
        self.get_logger().info(msg) if ok else self.get_logger().warning(msg)
        return resp

    def srv_set_strategy(self, req: SetStrategy.Request, resp: SetStrategy.Response) -> SetStrategy.Response:
        if req.strategy not in STRATEGIES:
            resp.success, resp.message = False, f"unknown strategy {req.strategy!r}; use one of {STRATEGIES}"
            return resp
        try:
            resp.message = self.monitor.set_strategy(req.strategy)
            resp.success = True
            self.load_message = f"loaded {self.profile_path}: {resp.message}"
        except StsMonitorError as exc:
            resp.success, resp.message = False, f"strategy refused: {exc}"
        return resp

    # -- inputs (raw bytes: sts_monitor.ros_support.receive, shared with bench/soak_malformed.py) --
    def on_cable(self, data: bytes) -> None:
        wrench_to_monitor(self.monitor, data, "cable")

    def on_seat(self, data: bytes) -> None:
        wrench_to_monitor(self.monitor, data, "seat")

    def on_trial_event(self, msg: TrialEvent) -> None:
        feed_trial_start(self.monitor, msg)

    def on_markers(self, data: bytes) -> None:
        markers_to_toe(self.monitor, data)

    def on_com(self, data: bytes) -> None:
        """Raw ComState bytes -> monitor -> raw BalanceState bytes (:mod:`sts_monitor.messages.cdr`; rclpy's
        deserialisation only for a buffer the fast codec does not accept)."""
        t_in = now_ns()
        self._period["com"] += 1
        out, frame = com_to_judgement(self.monitor, data)
        frame_out = self.monitor.config.frame_id or frame
        if out.state is not None:
            sec, nsec = split_ns(out.state.stamp_ns)
            buf = encode_balance_state(out.state, sec, nsec, frame_out, 0.0)
            lat = (now_ns() - t_in) * 1e-9
            set_latency(buf, lat)
            self.pub_state.publish(bytes(buf))
            self.latency.add((now_ns() - t_in) * 1e-9)
        if out.alert is not None:
            self.pub_alert.publish(fill_rclpy(RiskAlert(), alert_fields(out.alert), out.alert.stamp_ns, frame_out))
        for e in out.events:
            self.pub_event.publish(fill_rclpy(TrialEvent(), event_fields(e), e.stamp_ns, frame_out))

    # -- diagnostics -------------------------------------------------------------------------
    def on_diagnostics(self) -> None:
        t = now_ns()
        rate = self._period["com"] / max(1e-9, (t - self._last_diag_ns) * 1e-9)
        self._period["com"], self._last_diag_ns = 0, t
        p50, p99, pmax = self.latency.percentiles()
        m = self.monitor
        c = m.counters
        problems = {k: int(v) for k, v in c.items() if k not in ("received", "judged") and not k.startswith("alerts_")}
        values = {"profile": self.profile_path or "(none)", "subject": m.subject or "(none)", "strategy": m.strategy,
                  "controller": m.config.controller, "map_model": m.config.map_model, "risk_level": m.risk.level.name, "reason": m.risk.reason,
                  "rate_hz": rate, "latency_p50_ms": p50 * 1e3, "latency_p99_ms": p99 * 1e3,
                  "latency_max_ms": pmax * 1e3, "last_error": self.guard.last_error or "(none)"}
        values.update({k: int(v) for k, v in sorted(c.items())})
        if m.profile is None:
            level, text = 2, self.load_message
        elif any(problems.values()):
            level = 1
            text = "; ".join(f"{k}={v}" for k, v in sorted(problems.items()) if v)
        else:
            level, text = 0, f"ok: {self.load_message}"
        publish_diagnostics(self, self.pub_diag, [diag_status("sts_monitor/balance_monitor", "balance_monitor",
                                                              level, text, values)])


def main(args: list[str] | None = None) -> int:
    """Console entry point ``balance_monitor``."""
    return run_node(BalanceMonitorNode, args, executor="events")


if __name__ == "__main__":
    sys.exit(main())
