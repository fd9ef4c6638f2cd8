"""perturbation_manager: runs a cable-pull protocol against the live monitor, behind interlocks.

The node converts messages into the inputs of the trial sequencer
(:mod:`sts_monitor.core.rig.trial_sequencer`, which holds every decision) and carries out the
actions it returns. For each plan entry (sts_monitor.core.rig.protocol) the manager

1. cues the trial (TrialEvent TRIAL_START on ``/sts/perturbation/cue``, detail = JSON labels) and
   asks the balance monitor to check the entry's strategy (SetStrategy service), once armed and
   after a rest;
2. binds the next trial id the monitor reports as RISING on ``/sts/balance_state``;
3. at the first sample whose online %STS reaches the entry's target, asks the interlocks
   (sts_monitor.core.rig.interlocks) and either publishes a PerturbationCommand on
   ``/sts/perturbation/command`` or logs the refusal with its reasons;
4. takes the outcome from ``/sts/trial_events`` (STEP, SIT, or STANDING with no failure within
   ``settle_after_standing_s``; TRIAL_END closes the trial) and writes the trial log
   (sts_monitor.core.rig.trial_log), which lets a restarted manager continue where it stopped.

A managed (lifecycle) node: *configure* loads and checks the protocol (every entry against the
interlocks' caps: a protocol with one entry over the cap is refused here, before any subject is
cued) and opens the trial log; *activate* makes it arm-able; *deactivate* disarms. With
``autostart`` (config/perturbation_manager.yaml sets it for the closed loop) it configures and
activates itself at start.

Arming: service ``~/arm`` (std_srvs/SetBool; data=true twice, 0.2-5 s apart, arms; false
disarms; the response says why an arm was refused). E-stop: ``/sts/estop`` (std_msgs/Bool, true
= stop; disarms at once and never touches the disk; released by a false, never re-arms by
itself). To the rig: ``/sts/rig/heartbeat`` (RigHeartbeat, every ``heartbeat_period_s``, armed or
not); from the rig: ``/sts/rig/pulse_report`` (what it delivered, logged into the trial row).
The trial-log row of a pull is written and fsynced before the command is published; a write
that fails (ENOSPC, ...) withholds the command, disarms and reports ERROR on /diagnostics; no
callback ends the node (errors are counted and reported). Status: ``/diagnostics`` at 1 Hz.
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any, Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from sts_monitor.ros_support.node_common import refuse_unknown_parameters
from sts_monitor.ros_support.strategy_request import StrategyRequestError, strategy_request
from sts_monitor.core.rig.interlocks import InterlockConfig, Interlocks
from sts_monitor.core.rig.protocol import PlannedTrial, build_plan
from sts_monitor.core.rig.trial_log import TrialBook, TrialLog
from sts_monitor.core.rig.trial_sequencer import (Action, BalanceInput, Cue, MonitorEvent, ProtocolComplete,
                                                  PublishCommand, PulseReportInput, RecordEvent, RequestStrategy, Say,
                                                  SequencerConfig, TrialEventInput, TrialSequencer, WriteRow)
from sts_monitor.errors import StsMonitorError
from sts_monitor.io.protocol_file import load_protocol
from sts_monitor_msgs.msg import BalanceState, PerturbationCommand, PulseReport, RigHeartbeat, TrialEvent
from sts_monitor_msgs.srv import SetStrategy
from sts_monitor.core.vocabulary import Topic, relative

PHASE_NAMES = {BalanceState.PHASE_SITTING: "SITTING", BalanceState.PHASE_RISING: "RISING",
               BalanceState.PHASE_STANDING: "STANDING", BalanceState.PHASE_FAILED: "FAILED",
               BalanceState.PHASE_UNKNOWN: "UNKNOWN"}
DIRECTION = {"forward": PerturbationCommand.DIRECTION_FORWARD, "backward": PerturbationCommand.DIRECTION_BACKWARD}
EVENT_KINDS = {TrialEvent.KIND_PERTURBATION_ONSET: MonitorEvent.PERTURBATION_ONSET, TrialEvent.KIND_STEP: MonitorEvent.STEP,
               TrialEvent.KIND_SIT: MonitorEvent.SIT, TrialEvent.KIND_STANDING: MonitorEvent.STANDING,
               TrialEvent.KIND_TRIAL_END: MonitorEvent.TRIAL_END}

BALANCE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
RELIABLE_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
CUE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
ESTOP_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)  # volatile: matches any publisher
HEARTBEAT_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
REPORT_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
REPORT_STATUS = {PulseReport.STATUS_DELIVERED: "delivered", PulseReport.STATUS_ABORTED_ESTOP: "aborted_estop",
                 PulseReport.STATUS_ABORTED_HEARTBEAT: "aborted_heartbeat",
                 PulseReport.STATUS_ABORTED_DISARMED: "aborted_disarmed",
                 PulseReport.STATUS_ABORTED_LIMIT: "aborted_limit", PulseReport.STATUS_REFUSED: "refused"}
MAX_QUEUED_EVENTS = 10_000  # interlock events waiting for the disk (oldest dropped, counted)

# interlock parameter name -> (default, lo, hi, description)
INTERLOCK_PARAMS: dict[str, tuple[float, float, float, str]] = {
    "max_peak_force_fraction": (0.40, 0.01, 1.0, "peak-force cap as a fraction of body weight"),
    "max_peak_force": (400.0, 1.0, 5000.0, "absolute peak-force cap [N]"),
    "max_baseline_force": (40.0, 0.0, 500.0, "largest allowed pretension [N]"),
    "max_pulse_duration": (0.5, 0.01, 5.0, "longest allowed pulse [s]"),
    "min_pull_interval": (3.0, 0.0, 3600.0, "minimum time between two pulls [s]"),
    "rate_window": (120.0, 1.0, 86400.0, "window of the pull-count cap [s]"),
    "data_deadline": (0.1, 0.001, 10.0, "a trigger needs a balance state younger than this [s]"),
    "stale_disarm_after": (0.5, 0.001, 60.0, "disarm when no balance state arrives for this long [s]"),
    "trigger_window_min": (0.05, 0.0, 1.0, "earliest %STS at which a pull may fire (0..1)"),
    "trigger_window_max": (0.95, 0.0, 1.0, "latest %STS at which a pull may fire (0..1)"),
    "max_trigger_lateness": (0.10, 0.0, 1.0, "refuse when the online %STS is this far past the target"),
}


def _stamp_s(msg_stamp) -> float:
    return msg_stamp.sec + msg_stamp.nanosec * 1e-9


class PerturbationManager(LifecycleNode):
    """The manager node: parameters, topics, services; the decisions are in the trial sequencer."""

    def __init__(self) -> None:
        super().__init__("perturbation_manager")
        d = self.declare_parameter
        d("protocol_file", "", ParameterDescriptor(description="protocol YAML (config/perturbation_protocol.yaml)",
                                                   read_only=True))
        d("log_dir", "perturbation_log", ParameterDescriptor(description="trial-log directory (resumed)",
                                                             read_only=True))
        d("max_attempts", 3, ParameterDescriptor(description="attempts per plan entry before it is skipped",
                                                 integer_range=[IntegerRange(from_value=1, to_value=20, step=1)]))
        d("max_pulls_per_window", 12, ParameterDescriptor(description="pull-count cap per rate_window",
                                                          integer_range=[IntegerRange(from_value=1, to_value=1000,
                                                                                      step=1)]))
        for name, (default, lo, hi, text) in INTERLOCK_PARAMS.items():
            d(name, default, ParameterDescriptor(description=text, read_only=True, floating_point_range=[
                FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]))
        d("rest_between_trials_s", 1.0, ParameterDescriptor(description="wait after a trial before the next cue [s]"))
        d("cue_timeout_s", 20.0, ParameterDescriptor(description="re-cue when no rise follows a cue [s]"))
        d("settle_after_standing_s", 4.0, ParameterDescriptor(
            description="after STANDING, wait this long for a late STEP/SIT before calling it a success [s]"))
        d("trial_timeout_s", 15.0, ParameterDescriptor(description="close a bound trial with no outcome [s]"))
        d("monitor_strategy_service", "balance_monitor/set_strategy",
          ParameterDescriptor(description="SetStrategy service of the balance monitor ('none' = do not call)"))
        d("lead_compensation", True, ParameterDescriptor(
            description="fire when the %STS predicted for the moment the pull reaches the subject hits the target"))
        d("rig_latency_s", 0.01, ParameterDescriptor(description="command -> force on the subject, for the prediction [s]"))
        d("max_compensation_s", 0.15, ParameterDescriptor(
            description="largest look-ahead used by the prediction (guards against clock offsets) [s]"))
        d("report_timeout_s", 0.5, ParameterDescriptor(
            description="after the pulse should have ended, wait this long for the rig's report, then disarm [s]"))
        d("arm_confirm_max_s", 5.0, ParameterDescriptor(
            description="arming needs a second request within this many seconds of the first (0 = one request)"))
        d("max_stamp_age_s", 2.0, ParameterDescriptor(
            description="a balance state stamped older is suspect [s] (freshness itself: data_deadline, on receipt)"))
        d("max_stamp_future_s", 0.05, ParameterDescriptor(description="a balance state stamped further ahead is suspect [s]"))
        d("heartbeat_period_s", 0.02, ParameterDescriptor(description="period of the arming heartbeat to the rig [s]",
                                                          read_only=True))
        d("exit_when_complete", False, ParameterDescriptor(description="shut down when the protocol is complete"))
        d("autostart", False, ParameterDescriptor(description="configure and activate at start (else: lifecycle "
                                                              "transitions from the operator or a launch file)",
                                                  read_only=True))
        self.seq: TrialSequencer | None = None
        self.log: TrialLog | None = None
        self.active = False
        self.exit_when_complete = bool(self.get_parameter("exit_when_complete").value)
        self.errors = 0
        self.last_error = ""
        self.events_dropped = 0
        self.queued_events: deque[RecordEvent] = deque()
        self.unwritten_rows: list[dict] = []
        self.beat = 0
        self.pub_diag = self.create_publisher(DiagnosticArray, relative(Topic.DIAGNOSTICS), 10)
        self.pub_beat = self.create_publisher(RigHeartbeat, relative(Topic.RIG_HEARTBEAT), HEARTBEAT_QOS)
        self.create_timer(float(self.get_parameter("heartbeat_period_s").value), self._safe(self.publish_heartbeat))
        self.create_timer(1.0, self._safe(self.publish_diagnostics))
        refuse_unknown_parameters(self)
        if bool(self.get_parameter("autostart").value):
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise StsMonitorError(f"configure failed: {self.last_error}")
            self.trigger_activate()

    # ---- lifecycle ---------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load and check the protocol against the interlocks, open the log, build the sequencer."""
        try:
            self._configure()
        except (StsMonitorError, OSError) as exc:
            self.last_error = str(exc)
            self.get_logger().error(f"configure refused: {exc}")
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def _configure(self) -> None:
        p = self.get_parameter
        protocol_file = p("protocol_file").value
        if not protocol_file:
            raise StsMonitorError("parameter protocol_file is empty: give the protocol YAML")
        protocol = load_protocol(protocol_file)
        plan: list[PlannedTrial] = build_plan(protocol)
        cfg = InterlockConfig(
            **{k: float(p(k).value) for k in INTERLOCK_PARAMS if not k.startswith("trigger_window")},
            max_pulls_per_window=int(p("max_pulls_per_window").value),
            trigger_window=(float(p("trigger_window_min").value), float(p("trigger_window_max").value)),
            expected_subject=protocol.subject)
        interlocks = Interlocks(cfg, protocol.body_mass_kg)
        over = [f"{e.plan_id}: " + "; ".join(str(r) for r in interlocks.pulse_reasons(
                    e.direction, e.peak_force, e.baseline_force, e.rise_duration, e.pulse_duration))
                for e in plan if interlocks.pulse_reasons(e.direction, e.peak_force, e.baseline_force,
                                                          e.rise_duration, e.pulse_duration)]
        if over:
            raise StsMonitorError(f"{protocol_file}: {len(over)} of {len(plan)} entries break the interlocks, "
                                  f"e.g. {over[0]}" + (f" (and {len(over) - 1} more)" if len(over) > 1 else ""))
        self.log = TrialLog(Path(p("log_dir").value), protocol.digest(), plan,
                            max_attempts=int(p("max_attempts").value))
        seq_cfg = SequencerConfig(
            rest_between_trials_s=float(p("rest_between_trials_s").value), cue_timeout_s=float(p("cue_timeout_s").value),
            settle_after_standing_s=float(p("settle_after_standing_s").value),
            trial_timeout_s=float(p("trial_timeout_s").value), lead_compensation=bool(p("lead_compensation").value),
            rig_latency_s=float(p("rig_latency_s").value), max_compensation_s=float(p("max_compensation_s").value),
            report_timeout_s=float(p("report_timeout_s").value), arm_confirm_max_s=float(p("arm_confirm_max_s").value),
            max_stamp_age_s=float(p("max_stamp_age_s").value), max_stamp_future_s=float(p("max_stamp_future_s").value))
        self.seq = TrialSequencer(plan, TrialBook(plan, self.log.max_attempts, dict(self.log.rows)), interlocks, seq_cfg)
        self.protocol, self.plan = protocol, plan
        self.pub_cmd = self.create_publisher(PerturbationCommand, relative(Topic.PERTURBATION_COMMAND), COMMAND_QOS)
        self.pub_cue = self.create_publisher(TrialEvent, relative(Topic.PERTURBATION_CUE), CUE_QOS)
        self.create_subscription(BalanceState, relative(Topic.BALANCE_STATE), self._safe(self.on_balance), BALANCE_QOS)
        self.create_subscription(TrialEvent, relative(Topic.TRIAL_EVENTS), self._safe(self.on_event), RELIABLE_QOS)
        self.create_subscription(Bool, relative(Topic.ESTOP), self._safe(self.on_estop), ESTOP_QOS)
        self.create_subscription(PulseReport, relative(Topic.RIG_PULSE_REPORT), self._safe(self.on_pulse_report), REPORT_QOS)
        self.create_service(SetBool, "~/arm", self.on_arm)
        srv = p("monitor_strategy_service").value
        self.strategy_client = self.create_client(SetStrategy, srv) if srv and srv != "none" else None
        self.create_timer(0.05, self._safe(self.on_tick))
        self._carry_out(self.seq.start(time.monotonic()))
        nxt = self.log.next_index()
        self.get_logger().info(
            f"protocol {protocol_file} ({len(plan)} pulls, digest {protocol.digest()}), log {self.log.directory}, "
            f"{'complete' if nxt is None else f'next entry {nxt}'}; peak cap {interlocks.peak_force_cap:.1f} N; "
            f"disarmed")

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Arm-able from now on (arming still takes the operator)."""
        self.active = True
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Disarm and refuse arming."""
        self.active = False
        if self.seq is not None:
            self._carry_out(self.seq.on_arm(time.monotonic(), False)[1])
        return super().on_deactivate(state)

    # ---- never die on a callback -------------------------------------------------------------
    def _safe(self, fn: Callable[..., None]) -> Callable[..., None]:
        def wrapped(*args: Any) -> None:
            try:
                fn(*args)
            except SystemExit:
                raise
            except Exception as exc:  # count, report, disarm; the rig stops on its own without beats
                self._fault(f"{fn.__name__}: {type(exc).__name__}: {exc}")
        return wrapped

    def _fault(self, text: str) -> None:
        self.errors += 1
        self.last_error = text
        self.get_logger().error(text)
        if self.seq is not None:
            try:
                self.seq.interlocks.armed = False
            except Exception:  # pragma: no cover - nothing else to do
                pass

    # ---- the sequencer's actions -------------------------------------------------------------
    def _carry_out(self, actions: list[Action]) -> None:
        """Carry out ``actions`` in order; a row that cannot be written withholds what follows it."""
        seq = self.seq
        assert seq is not None and self.log is not None
        withheld: PublishCommand | None = None
        failed = ""
        for a in actions:
            if isinstance(a, WriteRow):
                if failed or not self._write_row(a.row):
                    failed = failed or self.last_error
            elif isinstance(a, PublishCommand):
                if failed:
                    withheld = a
                else:
                    self._publish_command(a)
            elif isinstance(a, RecordEvent):
                self._queue_event(a)
            elif isinstance(a, Say):
                if a.warning:  # one call site per severity: rclpy refuses to change it between calls
                    self.get_logger().warning(a.text)
                else:
                    self.get_logger().info(a.text)
            elif isinstance(a, Cue):
                if not failed:
                    self._publish_cue(a)
            elif isinstance(a, RequestStrategy):
                self._request_strategy(a)
            elif isinstance(a, ProtocolComplete):
                self.get_logger().info(f"log in {self.log.directory}")
                if self.exit_when_complete:
                    raise SystemExit(0)
        if failed:
            self.get_logger().error(f"trial log not writable ({failed}): disarmed"
                                    + (f"; command for trial '{withheld.trial_id}' withheld" if withheld else ""))
            for b in seq.on_log_error(time.monotonic(), failed, withheld):
                if isinstance(b, WriteRow):
                    self.unwritten_rows.append(b.row)
                elif isinstance(b, RecordEvent):
                    self._queue_event(b)

    def _write_row(self, row: dict) -> bool:
        assert self.log is not None
        try:
            self.log.write(row)
            return True
        except OSError as exc:
            self.unwritten_rows.append(row)
            self.last_error = f"{type(exc).__name__}: {exc}"
            self.errors += 1
            return False

    def _queue_event(self, a: RecordEvent) -> None:
        """Interlock events go to the disk from the tick, never from the callback (the e-stop path)."""
        self.queued_events.append(a)
        while len(self.queued_events) > MAX_QUEUED_EVENTS:
            self.queued_events.popleft()
            self.events_dropped += 1

    def _flush_to_disk(self) -> bool:
        """Write queued events and rows that failed before; False (and the fault kept) on an I/O error."""
        assert self.log is not None
        try:
            while self.unwritten_rows:
                self.log.write(self.unwritten_rows[0])
                self.unwritten_rows.pop(0)
            while self.queued_events:
                a = self.queued_events[0]
                self.log.event(a.kind, list(a.reasons), trial_id=a.trial_id)
                self.queued_events.popleft()
        except OSError as exc:
            self.last_error = f"{type(exc).__name__}: {exc}"
            if self.seq is not None and not self.seq.log_fault:
                for b in self.seq.on_log_error(time.monotonic(), self.last_error, None):
                    if isinstance(b, RecordEvent):
                        self._queue_event(b)
            return False
        return True

    def _publish_command(self, a: PublishCommand) -> None:
        cmd = PerturbationCommand()
        cmd.header.stamp = self.get_clock().now().to_msg()
        cmd.header.frame_id = a.frame_id
        cmd.trial_id = a.trial_id
        cmd.direction = DIRECTION[a.direction]
        cmd.peak_force = a.peak_force
        cmd.baseline_force = a.baseline_force
        cmd.rise_duration = a.rise_duration
        cmd.pulse_duration = a.pulse_duration
        cmd.target_percent_sts = a.target_percent_sts
        cmd.trigger_percent_sts = a.trigger_percent_sts
        cmd.reason = a.reason
        self.pub_cmd.publish(cmd)

    def _publish_cue(self, a: Cue) -> None:
        cue = TrialEvent()
        cue.header.stamp = self.get_clock().now().to_msg()
        cue.kind = TrialEvent.KIND_TRIAL_START
        cue.trial_id = a.plan_id
        cue.percent_sts = math.nan
        cue.detail = a.detail
        self.pub_cue.publish(cue)

    def _request_strategy(self, a: RequestStrategy) -> None:
        if self.strategy_client is None:
            return
        try:
            request = strategy_request(a.strategy)  # exactly N, MT or QS: the wire cannot carry a NUL
        except StrategyRequestError as exc:
            self._fault(str(exc))
            return
        if self.strategy_client.service_is_ready():
            self.strategy_client.call_async(request)
        else:
            self.get_logger().warning(f"{self.strategy_client.srv_name} not available; the monitor checks "
                                      f"'{a.current}', the trial needs '{a.strategy}'")

    # ---- callbacks: message -> sequencer input -----------------------------------------------
    def on_arm(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        try:
            seq = self.seq
            if seq is None or (request.data and not self.active):
                response.success, response.message = False, "arm refused: the manager is not active (lifecycle)"
                return response
            now = time.monotonic()
            if request.data and seq.log_fault and self._flush_to_disk():
                seq.on_log_recovered()
                self.get_logger().info("trial log writable again")
            n = self.count_publishers(relative(Topic.BALANCE_STATE))
            if request.data and n > 1:
                self._carry_out(seq.on_suspect(now, f"{n} publishers on /sts/balance_state"))
                response.success, response.message = False, (f"arm refused: {n} publishers on /sts/balance_state "
                                                             f"(only the balance monitor may publish it)")
                return response
            reply, actions = seq.on_arm(now, bool(request.data))
            response.success, response.message = reply.success, reply.message
            self._carry_out(actions)
        except Exception as exc:
            self._fault(f"on_arm: {type(exc).__name__}: {exc}")
            response.success, response.message = False, f"arm refused: internal error ({exc})"
        return response

    def on_estop(self, msg: Bool) -> None:
        assert self.seq is not None
        self._carry_out(self.seq.on_estop(time.monotonic(), bool(msg.data)))  # events queued: no disk here

    def on_balance(self, msg: BalanceState) -> None:
        assert self.seq is not None
        now, wall = time.monotonic(), time.time()
        b = BalanceInput(now=now, wall=wall, phase=PHASE_NAMES.get(msg.phase, "UNKNOWN"), subject=msg.subject,
                         strategy=msg.strategy, trial_id=msg.trial_id, percent_sts=float(msg.percent_sts),
                         duration_estimate=float(msg.duration_estimate), stamp_age=wall - _stamp_s(msg.header.stamp),
                         frame_id=msg.header.frame_id)
        self._carry_out(self.seq.on_balance(b))

    def on_event(self, msg: TrialEvent) -> None:
        assert self.seq is not None
        kind = EVENT_KINDS.get(msg.kind)
        if kind is None:
            return
        self._carry_out(self.seq.on_event(TrialEventInput(time.monotonic(), msg.trial_id, kind,
                                                          float(msg.percent_sts))))

    def on_pulse_report(self, msg: PulseReport) -> None:
        assert self.seq is not None
        r = PulseReportInput(time.monotonic(), str(msg.trial_id), REPORT_STATUS.get(msg.status, "unknown_status"),
                             float(msg.delivered_peak_net_force), float(msg.delivered_duration), str(msg.reason))
        self._carry_out(self.seq.on_pulse_report(r))

    def on_tick(self) -> None:
        assert self.seq is not None
        now = time.monotonic()
        if self.seq.interlocks.armed and self.count_publishers(relative(Topic.BALANCE_STATE)) > 1:
            self._carry_out(self.seq.on_suspect(now, "more than one publisher on /sts/balance_state"))
        self._carry_out(self.seq.on_tick(now, time.time()))
        if not self.seq.log_fault:
            self._flush_to_disk()

    def publish_heartbeat(self) -> None:
        seq = self.seq
        armed = bool(seq is not None and self.active and seq.interlocks.armed and not seq.interlocks.estop)
        m = RigHeartbeat(sequence=self.beat, armed=armed)
        m.header.stamp = self.get_clock().now().to_msg()
        self.beat += 1
        self.pub_beat.publish(m)

    def publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name="perturbation_manager", hardware_id="cable_rig")
        seq = self.seq
        if seq is None:
            status.level, status.message = DiagnosticStatus.WARN, "unconfigured" + (
                f" ({self.last_error})" if self.last_error else "")
            values: dict[str, Any] = {"active": False}
        else:
            st = seq.status(time.monotonic())
            if seq.log_fault:
                status.level, status.message = DiagnosticStatus.ERROR, f"trial log not writable: {seq.log_fault}; disarmed"
            elif st.estop:
                status.level, status.message = DiagnosticStatus.ERROR, "e-stop asserted"
            elif not st.armed:
                status.level, status.message = DiagnosticStatus.WARN, "disarmed" + (
                    f" ({st.last_refusal})" if st.last_refusal else "")
            else:
                status.level, status.message = DiagnosticStatus.OK, f"armed, {st.state.value}"
            values = {"armed": st.armed, "estop": st.estop, "state": st.state.value, "active": self.active,
                      "next_entry": -1 if st.next_entry is None else st.next_entry, "entries": st.entries,
                      "pulled": st.pulled, "data_age_s": f"{st.data_age_s:.3f}",
                      "peak_force_cap_n": f"{st.peak_force_cap_n:.1f}", "last_refusal": st.last_refusal,
                      "trial_id": st.trial_id, "log_fault": seq.log_fault, "unwritten_rows": len(self.unwritten_rows),
                      "queued_events": len(self.queued_events), "events_dropped": self.events_dropped}
        if self.errors and status.level == DiagnosticStatus.OK:
            status.level = DiagnosticStatus.WARN
        values.update(callback_errors=self.errors, last_error=self.last_error)
        status.level = bytes([status.level]) if isinstance(status.level, int) else status.level
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(arr)


def main(args: list[str] | None = None) -> int:
    """Run the node (``python -m sts_monitor.ros.perturbation_manager_node --ros-args ...``)."""
    rclpy.init(args=args if args is not None else sys.argv)
    try:
        node = PerturbationManager()
    except StsMonitorError as exc:
        print(f"perturbation_manager: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    code = 0
    try:
        rclpy.spin(node)
    except SystemExit as exc:
        code = int(exc.code or 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
