"""rig_driver_sim: a simulated cable rig that turns PerturbationCommands into a cable-force topic.

Stands in for the motor drive and the cable force sensors of Holmes et al. 2020 (Appendix A) and
is the reference every lab's real driver copies: all of its limits live in the pure
:mod:`sts_monitor.core.rig.rig_guard`, which it consults on every command and every control tick.

* ``/sts/perturbation/command`` (PerturbationCommand): a pulse, started at once when the guard
  accepts it (net force, pretension, duration, rate, one pulse per trial, fresh stamp, the
  manager's arming heartbeat alive, no e-stop latched), else refused with every reason;
* ``/sts/rig/heartbeat`` (RigHeartbeat): the manager's arming heartbeat; silence for
  ``heartbeat_timeout`` or a disarmed beat stops a running pulse at the next control tick;
* ``/sts/estop`` (std_msgs/Bool): ``true`` latches the e-stop and drops the force to the
  pretension at once; ``false`` does nothing. The latch is cleared only by a **local reset**:
  SIGUSR1 sent to this process on the rig's own host (``kill -USR1 <pid>``), i.e. by someone
  with an account on that machine — the simulation's stand-in for the reset button on a real
  rig's cabinet; nothing on the network can clear it;
* ``/sts/cable_force`` (geometry_msgs/WrenchStamped) at ``rate_hz``: ``wrench.force.x`` = net
  horizontal force on the subject at the waist [N], REP-103 (+x anterior): 0 between pulses,
  ``+(F(t) - baseline)`` forward, ``-(F(t) - baseline)`` backward;
* ``/sts/rig/pulse_report`` (PulseReport): for every command, what was delivered (net force,
  duration) or why it was refused or stopped;
* ``/diagnostics`` at 1 Hz: e-stop, heartbeat age, pulses, refusals, callback errors.

In-band cross-check: a command is refused while more than one node publishes commands or
heartbeats (a second participant on the domain), see docs/safety.md.
"""

from __future__ import annotations

import math
import os
import signal
import sys
import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool

from sts_monitor.core.rig.rig_guard import PulseReport as GuardReport
from sts_monitor.core.rig.rig_guard import PulseStatus, RigCommand, RigGuard, RigLimits
from sts_monitor.ros_support.node_common import refuse_unknown_parameters, DIAG_QOS, diag_status, publish_diagnostics, run_node
from sts_monitor_msgs.msg import PerturbationCommand, PulseReport, RigHeartbeat
from sts_monitor.core.vocabulary import Topic, relative

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
FORCE_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
ESTOP_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
HEARTBEAT_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
REPORT_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
DIRECTIONS = {PerturbationCommand.DIRECTION_FORWARD: "forward", PerturbationCommand.DIRECTION_BACKWARD: "backward"}
STATUS = {PulseStatus.DELIVERED: PulseReport.STATUS_DELIVERED, PulseStatus.ABORTED_ESTOP: PulseReport.STATUS_ABORTED_ESTOP,
          PulseStatus.ABORTED_HEARTBEAT: PulseReport.STATUS_ABORTED_HEARTBEAT,
          PulseStatus.ABORTED_DISARMED: PulseReport.STATUS_ABORTED_DISARMED,
          PulseStatus.ABORTED_LIMIT: PulseReport.STATUS_ABORTED_LIMIT, PulseStatus.REFUSED: PulseReport.STATUS_REFUSED}

# parameter -> (RigLimits field, default, lo, hi, description)
LIMIT_PARAMS: dict[str, tuple[str, float, float, float, str]] = {
    "max_force": ("max_peak_tension", 400.0, 1.0, 5000.0, "rig limit on the peak cable tension [N]"),
    "max_net_force": ("max_net_force", 400.0, 1.0, 5000.0, "rig limit on the net force on the subject [N]"),
    "max_baseline_force": ("max_baseline_force", 40.0, 0.0, 500.0, "largest pretension accepted [N]"),
    "max_pulse_duration": ("max_pulse_duration", 0.5, 0.01, 5.0, "longest pulse the rig accepts [s]"),
    "min_pulse_interval": ("min_pulse_interval", 2.0, 0.0, 3600.0, "minimum time between two pulse starts [s]"),
    "rate_window": ("rate_window", 120.0, 1.0, 86400.0, "window of the pulse-count cap [s]"),
    "heartbeat_timeout": ("heartbeat_timeout", 0.045, 0.005, 1.0,
                          "stop a pulse when the manager's heartbeat is silent this long [s]"),
    "max_command_age": ("max_command_age", 0.25, 0.001, 10.0, "refuse a command stamped further from the clock [s]"),
    "estop_release_hold": ("estop_release_hold", 0.5, 0.01, 60.0,
                           "a local reset needs this long without an e-stop 'true' [s]"),
}


def _stamp_s(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


class RigDriverSim(Node):
    """Simulated rig: command in, cable force and pulse reports out; every limit in the RigGuard."""

    def __init__(self) -> None:
        super().__init__("rig_driver_sim")
        d = self.declare_parameter
        d("rate_hz", 250.0, ParameterDescriptor(description="control tick and cable-force rate [Hz]", read_only=True,
                                                floating_point_range=[FloatingPointRange(from_value=50.0,
                                                                                         to_value=2000.0, step=0.0)]))
        for name, (_f, default, lo, hi, text) in LIMIT_PARAMS.items():
            d(name, default, ParameterDescriptor(description=text, read_only=True, floating_point_range=[
                FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]))
        for name, default, text in (("max_pulses_per_window", 20, "pulse-count cap per rate_window"),
                                    ("min_heartbeats", 3, "consecutive armed heartbeats needed before a pulse")):
            d(name, default, ParameterDescriptor(description=text, read_only=True, integer_range=[
                IntegerRange(from_value=1, to_value=10000, step=1)]))
        d("frame_id", "world", ParameterDescriptor(description="lab frame", read_only=True))
        p = self.get_parameter
        limits = RigLimits(**{f: float(p(n).value) for n, (f, *_r) in LIMIT_PARAMS.items()},
                           max_pulses_per_window=int(p("max_pulses_per_window").value),
                           min_heartbeats=int(p("min_heartbeats").value))
        self.guard = RigGuard(limits)
        self.frame_id = str(p("frame_id").value)
        self.errors = 0
        self.last_error = ""
        self.reset_requested = False
        self.pub = self.create_publisher(WrenchStamped, relative(Topic.CABLE_FORCE), FORCE_QOS)
        self.pub_report = self.create_publisher(PulseReport, relative(Topic.RIG_PULSE_REPORT), REPORT_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, relative(Topic.DIAGNOSTICS), DIAG_QOS)
        self.create_subscription(PerturbationCommand, relative(Topic.PERTURBATION_COMMAND), self._safe(self.on_command),
                                 COMMAND_QOS)
        self.create_subscription(Bool, relative(Topic.ESTOP), self._safe(self.on_estop), ESTOP_QOS)
        self.create_subscription(RigHeartbeat, relative(Topic.RIG_HEARTBEAT), self._safe(self.on_heartbeat), HEARTBEAT_QOS)
        self.create_timer(1.0 / float(p("rate_hz").value), self.on_timer)
        self.create_timer(1.0, self._safe(self.publish_diagnostics))
        signal.signal(signal.SIGUSR1, self._on_local_reset)
        refuse_unknown_parameters(self)
        self.get_logger().info(f"rig limits: {limits}; local e-stop reset: kill -USR1 {os.getpid()}")

    # ---- callbacks (none may end the node) ---------------------------------------------------
    def _safe(self, fn: Callable[..., None]) -> Callable[..., None]:
        def wrapped(*args: Any) -> None:
            try:
                fn(*args)
            except Exception as exc:  # count, report, carry on; the control tick stops any pulse
                self.errors += 1
                self.last_error = f"{fn.__name__}: {type(exc).__name__}: {exc}"
                self.get_logger().error(self.last_error)
        return wrapped

    def _on_local_reset(self, signum: int, frame: Any) -> None:
        self.reset_requested = True  # handled in the control tick (signal handlers stay tiny)

    def on_command(self, cmd: PerturbationCommand) -> None:
        now, wall = time.monotonic(), time.time()
        rc = RigCommand(trial_id=str(cmd.trial_id), direction=DIRECTIONS.get(cmd.direction, f"code {cmd.direction}"),
                        peak_force=float(cmd.peak_force), baseline_force=float(cmd.baseline_force),
                        rise_duration=float(cmd.rise_duration), pulse_duration=float(cmd.pulse_duration),
                        stamp_age=wall - _stamp_s(cmd.header.stamp))
        extra = [f"{n} publishers on {topic}" for topic, n in
                 ((Topic.PERTURBATION_COMMAND, self.count_publishers(relative(Topic.PERTURBATION_COMMAND))),
                  (Topic.RIG_HEARTBEAT, self.count_publishers(relative(Topic.RIG_HEARTBEAT)))) if n > 1]
        report = self.guard.on_command(now, rc) if not extra else None
        if extra:  # a second participant commands or beats: refuse (docs/safety.md, in-band checks)
            report = GuardReport(rc.trial_id, PulseStatus.REFUSED, rc.direction, rc.peak_force - rc.baseline_force,
                                 rc.pulse_duration, 0.0, 0.0, "; ".join(extra))
            self.guard.refused += 1
        if report is not None:
            self.get_logger().error(f"refused command for trial '{rc.trial_id}': {report.reason}")
            self._publish_report(report)
        else:
            self.get_logger().info(f"pulse {self.guard.delivered + 1}: trial '{rc.trial_id}' {rc.direction} "
                                   f"{rc.peak_force:.1f} N over {rc.baseline_force:.1f} N")

    def on_estop(self, msg: Bool) -> None:
        for r in self.guard.on_estop(time.monotonic(), bool(msg.data)):
            self.get_logger().error(f"e-stop: pulse for trial '{r.trial_id}' stopped after {r.delivered_duration:.3f} s")
            self._publish_report(r)

    def on_heartbeat(self, msg: RigHeartbeat) -> None:
        self.guard.on_heartbeat(time.monotonic(), int(msg.sequence), bool(msg.armed))

    def on_timer(self) -> None:
        now = time.monotonic()
        force, reports = 0.0, list[GuardReport]()
        try:
            if self.reset_requested:
                self.reset_requested = False
                self._say_reset(*self.guard.local_reset(now))
            force, reports = self.guard.force(now)
        except Exception as exc:  # the output stage itself failed: no force, and say so
            self.errors += 1
            self.last_error = f"control tick: {type(exc).__name__}: {exc}"
            self.get_logger().error(self.last_error)
            force, reports = 0.0, self.guard.fault(now, self.last_error)
        w = WrenchStamped()
        w.header.stamp = self.get_clock().now().to_msg()
        w.header.frame_id = self.frame_id
        w.wrench.force.x = force
        self.pub.publish(w)
        for r in reports:
            if r.status is not PulseStatus.DELIVERED:
                self.get_logger().error(f"pulse for trial '{r.trial_id}' {r.status.value}: {r.reason}")
            self._publish_report(r)

    def _say_reset(self, ok: bool, why: str) -> None:
        if ok:
            self.get_logger().info(f"local reset: {why}")
        else:
            self.get_logger().warning(f"local reset refused: {why}")

    def _publish_report(self, r: GuardReport) -> None:
        m = PulseReport()
        m.header.stamp = self.get_clock().now().to_msg()
        m.header.frame_id = self.frame_id
        m.trial_id = r.trial_id
        m.status = STATUS[r.status]
        m.direction = PerturbationCommand.DIRECTION_BACKWARD if r.direction == "backward" else \
            PerturbationCommand.DIRECTION_FORWARD
        m.commanded_net_force = r.commanded_net_force
        m.commanded_duration = r.commanded_duration
        m.delivered_peak_net_force = r.delivered_peak_net_force
        m.delivered_duration = r.delivered_duration
        m.reason = r.reason[:1000]
        self.pub_report.publish(m)

    def publish_diagnostics(self) -> None:
        g = self.guard
        age = time.monotonic() - g.beat_time
        level, message = (2, "e-stop latched (local reset: SIGUSR1)") if g.estop_latched else (
            (1, f"{self.errors} callback error(s): {self.last_error}") if self.errors else (0, "ok"))
        values = {"estop_latched": g.estop_latched, "heartbeat_age_s": age if math.isfinite(age) else -1.0,
                  "heartbeat_armed": g.beat_armed, "pulse_running": g.running is not None,
                  "pulses_delivered": g.delivered, "commands_refused": g.refused, "stale_heartbeats": g.bad_beats,
                  "callback_errors": self.errors}
        publish_diagnostics(self, self.pub_diag, [diag_status("rig_driver_sim", "cable_rig", level, message, values)])


def main(args: list[str] | None = None) -> int:
    """Run the node (``python -m sts_monitor.ros.rig_driver_sim_node --ros-args ...``)."""
    return run_node(RigDriverSim, args)


if __name__ == "__main__":
    sys.exit(main())
