"""balance_monitor: /sts/com (+ cable force, seat force, toe marker) → BalanceState, RiskAlert, TrialEvent.

Every ComState goes to :class:`sts_monitor.core.live.monitor.BalanceMonitor` (the same object replay
uses) and its judgement is published at once:

* ``/sts/balance_state`` (BalanceState, every sample; best effort, keep last ``state_depth``);
* ``/sts/alert`` (RiskAlert on a level change; reliable, transient local, depth 10);
* ``/sts/trial_events`` (TrialEvent; reliable, depth 50);
* ``/diagnostics`` (DiagnosticArray every ``diagnostics_period``: lifecycle state, input rate,
  drops and their causes, latency message received → BalanceState published (p50/p99 of the last
  8192, max since start), profile in use).

Inputs use sensor-data QoS by default (best effort, keep last); ``input_reliability: reliable``
makes them lossless for recordings and tests. Services: ``~/load_profile``
(sts_monitor_msgs/LoadProfile) and ``~/set_strategy`` (SetStrategy). The lab's TRIAL_STARTs on
``trial_start_topic`` (default ``/sts/perturbation/cue``, the manager's; ``''`` for none) name the
trials on every output. A refused request leaves the
previous profile in use and says why. A bad message never stops the node: it is dropped or judged
UNKNOWN, counted and reported on /diagnostics.

A managed (lifecycle) node, like perturbation_manager: *configure* reads the parameters and loads
the profile (a refused profile fails the transition: the node stays unconfigured and says why on
/diagnostics); *activate* makes it judge; *deactivate* stops judging: it publishes one RiskAlert
UNKNOWN ("not judging") at once, then nothing on /sts/balance_state (its consumers treat that
silence as UNKNOWN, never OK), counts the inputs it ignores (``ignored_inactive``) and on the next
*activate* forgets the stream (UNKNOWN until the subject is seen seated); *cleanup* drops the
profile, topics and services; *shutdown* (also on SIGINT/SIGTERM) says UNKNOWN first if it was
judging. With ``autostart`` (config/balance_monitor.yaml sets it) the node configures and activates
itself at start. ``~/load_profile`` and ``~/set_strategy`` exist from *configure* on and work while
inactive or active.

/diagnostics come from a thread of their own
(:mod:`sts_monitor.ros_support.diagnostics_thread`) in every state, so that no callback or backlog
delays them; a stalled executor is reported at ERROR.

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

import math
import time
from collections import Counter
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.service import Service
from rclpy.subscription import Subscription

from sts_monitor.core.live.monitor import AlertSample, BalanceMonitor
from sts_monitor.errors import StsMonitorError
from sts_monitor.messages.cdr import encode_balance_state, set_latency
from sts_monitor.messages.conversions import alert_fields, event_fields, fill_rclpy, split_ns
from sts_monitor.io.node_params import BALANCE_PARAMS, RENAMED, monitor_config, strategy_code
from sts_monitor.messages.pipeline import feed_trial_start
from sts_monitor.ros_support.balance_diagnostics import balance_monitor_status
from sts_monitor.ros_support.callback_guard import CallbackGuard
from sts_monitor.ros_support.diagnostics_thread import DiagnosticsThread
from sts_monitor.ros_support.receive import com_to_judgement, markers_to_toe, wrench_to_monitor
from sts_monitor.ros_support.node_common import (ALERT_QOS, DIAG_QOS, EVENT_QOS, LatencyStats, declare, lost_callbacks,
                                                 now_ns, publish_diagnostics, qos, refuse_unknown_parameters, run_node)
from sts_monitor_msgs.msg import BalanceState, ComState, MarkerSet, RiskAlert, TrialEvent
from sts_monitor_msgs.srv import LoadProfile, SetStrategy
from sts_monitor.core.vocabulary import STRATEGIES, RiskLevel, Topic, relative



class BalanceMonitorNode(LifecycleNode):
    """Parameters, topics, services and diagnostics around :class:`BalanceMonitor` (module docstring)."""

    def __init__(self) -> None:
        super().__init__("balance_monitor")
        for name, (d, desc, lo, hi) in BALANCE_PARAMS.items():
            declare(self, name, d, desc, lo, hi, read_only=name in ("autostart", "diagnostics_period"))
        refuse_unknown_parameters(self, RENAMED)  # before anything slow (the profile) is loaded
        self.monitor: BalanceMonitor | None = None
        self.active = False
        self.state = "unconfigured"
        self.profile_path = ""
        self.load_message = "not configured"
        self.node_counters: Counter[str] = Counter()  # before configure (no monitor yet)
        self.guard = CallbackGuard(self, self.node_counters)  # no callback ends the node
        self.latency = LatencyStats()
        self._period = {"com": 0}
        self._last_diag_ns = now_ns()
        self._entities: list[Any] = []  # what configure made, destroyed by cleanup
        self.pub_diag = self.create_publisher(DiagnosticArray, relative(Topic.DIAGNOSTICS), DIAG_QOS)
        self.diag = DiagnosticsThread(float(self.get_parameter("diagnostics_period").value), self.on_diagnostics,
                                      lambda exc: self.guard.failed("on_diagnostics", exc), name="balance_monitor_diag")
        self.diag.watch_executor(self, self.guard.wrap)
        self.diag.start()
        if bool(self.get_parameter("autostart").value):
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise StsMonitorError(f"configure failed: {self.load_message}")
            self.trigger_activate()

    # -- lifecycle ---------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Read the parameters, build the monitor, load the profile, create topics and services."""
        p = {name: self.get_parameter(name).value for name in BALANCE_PARAMS}
        try:
            strategy = strategy_code(p["strategy"])  # N, or natural (the spelling YAML cannot take for false)
            monitor = BalanceMonitor(None, strategy, monitor_config(p))
        except (StsMonitorError, ValueError) as exc:
            self.load_message = f"configure refused: {exc}"
            self.get_logger().error(self.load_message)
            return TransitionCallbackReturn.FAILURE
        self.params = p
        self.monitor, self.profile_path, self.load_message = monitor, "", "no profile loaded"
        if p["profile"]:
            ok, msg = self._load(p["profile"], strategy)
            if not ok:
                self.monitor, self.load_message = None, msg
                self.get_logger().error(f"configure refused: {msg}")
                return TransitionCallbackReturn.FAILURE
            self.load_message = msg
        monitor.counters.update(self.node_counters)  # errors counted before configure stay visible
        self.guard.counters = monitor.counters
        self._create_entities(p)
        self.state = "inactive"
        self.get_logger().info(f"balance_monitor configured: {self.load_message}")
        return TransitionCallbackReturn.SUCCESS

    def _create_entities(self, p: dict[str, Any]) -> None:
        assert self.monitor is not None
        g, c = self.guard, self.monitor.counters
        st_q, in_q = qos(p["state_reliability"], p["state_depth"]), qos(p["input_reliability"], p["input_depth"])
        self.pub_state = self.create_publisher(BalanceState, relative(Topic.BALANCE_STATE), st_q)
        self.pub_alert = self.create_publisher(RiskAlert, relative(Topic.ALERT), ALERT_QOS)
        self.pub_event = self.create_publisher(TrialEvent, relative(Topic.TRIAL_EVENTS), EVENT_QOS)
        made = [self.pub_state, self.pub_alert, self.pub_event,
                self.create_subscription(ComState, relative(Topic.COM), g.wrap(self.on_com), in_q, raw=True,
                                         event_callbacks=lost_callbacks(c)),
                self.create_subscription(WrenchStamped, relative(Topic.CABLE_FORCE), g.wrap(self.on_cable), in_q,
                                         raw=True),
                self.create_subscription(WrenchStamped, relative(Topic.SEAT_FORCE), g.wrap(self.on_seat), in_q,
                                         raw=True),
                self.create_service(LoadProfile, "~/load_profile", g.wrap_service(self.srv_load_profile)),
                self.create_service(SetStrategy, "~/set_strategy", g.wrap_service(self.srv_set_strategy))]
        if p["use_markers_for_step"]:
            made.append(self.create_subscription(MarkerSet, relative(Topic.MARKERS), g.wrap(self.on_markers), in_q,
                                                 raw=True))
        if p["trial_start_topic"]:
            made.append(self.create_subscription(TrialEvent, p["trial_start_topic"], g.wrap(self.on_trial_event),
                                                 qos(p["input_reliability"], max(50, p["input_depth"]))))
        self._entities = made

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Judge from now on; after an inactive spell the stream is forgotten (UNKNOWN until seated)."""
        self.active, self.state = True, "active"  # deactivate has reset the stream: UNKNOWN until seated
        self.get_logger().info("balance_monitor active: judging")
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop judging: one RiskAlert UNKNOWN now, then silence on /sts/balance_state."""
        self._stop_judging("deactivated")
        self.state = "inactive"
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Drop the profile, topics and services (back to unconfigured)."""
        self._destroy_entities()
        self.monitor, self.profile_path, self.load_message = None, "", "cleaned up: not configured"
        self.guard.counters = self.node_counters
        self.state = "unconfigured"
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Say UNKNOWN if judging, then release everything."""
        self._stop_judging("shutting down")
        self._destroy_entities()
        self.state = "finalized"
        return TransitionCallbackReturn.SUCCESS

    def _stop_judging(self, why: str) -> None:
        was_active, self.active = self.active, False
        m = self.monitor
        if not was_active or m is None:
            return
        r = m.risk
        m.reset(f"the monitor was {why}")
        alert = AlertSample(stamp_ns=time.time_ns(), trial_id=m.trial_id, subject=m.subject, level=int(RiskLevel.UNKNOWN),
                            previous_level=int(r.level), predicted_failure=0, percent_sts=math.nan, margin=math.nan,
                            lead_time=math.nan, reason=f"not judging: balance_monitor {why}")
        try:
            self.pub_alert.publish(fill_rclpy(RiskAlert(), alert_fields(alert), alert.stamp_ns,
                                              m.config.frame_id or "world"))
        except Exception as exc:  # a context already shut down: nothing more to say
            self.guard.failed("stop_judging", exc)
        self.get_logger().warning(f"balance_monitor {why}: not judging (UNKNOWN)")

    def _destroy_entities(self) -> None:
        for e in self._entities:
            try:
                if isinstance(e, Service):
                    self.destroy_service(e)
                elif isinstance(e, Subscription):
                    self.destroy_subscription(e)
                else:
                    self.destroy_publisher(e)
            except Exception as exc:
                self.guard.failed("cleanup", exc)
        self._entities = []

    def destroy_node(self) -> None:
        self.diag.stop()
        super().destroy_node()

    # -- profile -----------------------------------------------------------------------------
    def _load(self, path: str, strategy: str) -> tuple[bool, str]:
        from sts_monitor.io.profile import load_profile

        assert self.monitor is not None
        try:
            prof = load_profile(path)
            msg = self.monitor.load_profile(prof, strategy or None)
            unprepared = self.monitor.prepare_all()  # a strategy switch mid-session is then a lookup, not a stall
        except StsMonitorError as exc:
            self.monitor.counters["profile_refused"] += 1
            return False, f"profile refused: {exc}"
        self.profile_path = path
        ready = f"; not usable: {'; '.join(unprepared)}" if unprepared else "; every strategy prepared"
        return True, f"loaded {path}: {msg}{ready}"

    def srv_load_profile(self, req: LoadProfile.Request, resp: LoadProfile.Response) -> LoadProfile.Response:
        if self.monitor is None:
            resp.success, resp.message = False, "not configured"
            return resp
        ok, msg = self._load(req.path, req.strategy)
        resp.success, resp.message, resp.subject = ok, msg, self.monitor.subject
        if ok:
            self.load_message = msg
        self.get_logger().info(msg) if ok else self.get_logger().warning(msg)
        return resp

    def srv_set_strategy(self, req: SetStrategy.Request, resp: SetStrategy.Response) -> SetStrategy.Response:
        if self.monitor is None:
            resp.success, resp.message = False, "not configured"
            return resp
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
    def _judging(self) -> BalanceMonitor | None:
        """The monitor when active; else None, and the input is counted as ignored."""
        if self.active and self.monitor is not None:
            return self.monitor
        self.guard.counters["ignored_inactive"] += 1
        return None

    def on_cable(self, data: bytes) -> None:
        if (m := self._judging()) is not None:
            wrench_to_monitor(m, data, "cable")

    def on_seat(self, data: bytes) -> None:
        if (m := self._judging()) is not None:
            wrench_to_monitor(m, data, "seat")

    def on_trial_event(self, msg: TrialEvent) -> None:
        if (m := self._judging()) is not None:
            feed_trial_start(m, msg)

    def on_markers(self, data: bytes) -> None:
        if (m := self._judging()) is not None:
            markers_to_toe(m, data)

    def on_com(self, data: bytes) -> None:
        """Raw ComState bytes -> monitor -> raw BalanceState bytes (:mod:`sts_monitor.messages.cdr`; rclpy's
        deserialisation only for CDR of an encapsulation the fast codec does not read)."""
        t_in = now_ns()
        if (m := self._judging()) is None:
            return
        self._period["com"] += 1
        out, frame = com_to_judgement(m, data)
        frame_out = m.config.frame_id or frame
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

    # -- diagnostics (the DiagnosticsThread's, not the executor's) -------------------------------
    def on_diagnostics(self) -> None:
        t = now_ns()
        n, self._period["com"] = self._period["com"], 0
        rate = n / max(1e-9, (t - self._last_diag_ns) * 1e-9)
        self._last_diag_ns = t
        status = balance_monitor_status(self.monitor, self.latency, rate, self.profile_path, self.load_message,
                                        self.guard.last_error, self.state, self.diag.executor_lag_s())
        publish_diagnostics(self, self.pub_diag, [status])


def main(args: list[str] | None = None) -> int:
    """Console entry point ``balance_monitor``."""
    return run_node(BalanceMonitorNode, args, executor="events")


if __name__ == "__main__":
    sys.exit(main())
