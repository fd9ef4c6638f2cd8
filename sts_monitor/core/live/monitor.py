"""The per-sample balance monitor: one deterministic object that both the ROS node and replay call.

Per CoM sample (:meth:`BalanceMonitor.on_com`): validate (stamp order, finiteness, frame,
subject), segment online and estimate T̂ (:mod:`~sts_monitor.core.segmentation.online`), form the
normalised state ``x = [r_x, T̂ v_x, r_y, T̂ v_y]`` at ``t̂ = τ / T̂`` (Holmes 2020, eq. 2.4), take
the basin gauge β of the set whose step contains ``t̂`` with the exact halfspace form of the
zonotope (eq. 2.16, :mod:`~sts_monitor.core.basin.zonotope_halfspace`), query the Pai–Patton maps
(:class:`~sts_monitor.core.balance_map.query.BalanceMap`), and judge the risk
(:mod:`~sts_monitor.core.live.risk`). Returns a :class:`MonitorOutput` with the state, an alert when
the level changed, and the events.

Determinism. The output depends only on the sequence of CoM samples and on the side-channel
samples (cable force, seat force, toe marker) whose stamps are older than the CoM sample's
*effective time* ``stamp - filter_lag - side_delay``. Side samples are buffered and applied in
stamp order at that watermark, so the order in which DDS happens to deliver the different topics
does not matter as long as a side sample arrives within ``side_delay`` (default 20 ms) plus the
filter lag of its stamp. A later one is applied at once and counted (``late_side``). Times are
integer nanoseconds throughout.

Trials. A lab's ``TRIAL_START`` (:meth:`BalanceMonitor.on_trial_start`, applied like a side sample
at its stamp) names the trial: its id goes on every state, alert and event from then on, seated
included, and a trial still open then ends with its outcome (the next trial starts clean: no
DANGER carried into it). A second rise inside one lab trial (5×STS) is ``<id>#2``, ``#3``...
Without a lab id the monitor numbers the rises itself (``<subject>_<strategy>_<n>``, the id of
the coming rise while seated). A trial whose data stop ends with its outcome (success after
STANDING, the detected step or sit) — only a rise cut short is *abandoned*.

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, eqs. (2.4), (2.16), Appendix B.
Pena Cabra & Watanabe 2013, Fig. 2, §3.
"""

from __future__ import annotations

import bisect
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.balance_map.query import BalanceMap
from sts_monitor.core.basin.controllers import InputBoundsController
from sts_monitor.core.basin.errors import BasinError
from sts_monitor.core.basin.stability_basin import DEFAULT_LIVE_ORDER, LiveBasin
from sts_monitor.core.live.duration_range import least_gauge_over_durations
from sts_monitor.core.live.input_guard import GuardParams, InputGuard
from sts_monitor.core.live.pulse_reach import PulseReach, PulseTracker, StepMaps
from sts_monitor.core.live.risk import RiskAssessor, RiskOutput, RiskParams, exit_direction, failure_mode, lead_time
from sts_monitor.core.profile import OnlineCalibration, SubjectProfile
from sts_monitor.core.live.segmentation_stream import SegmentationStream
from sts_monitor.core.segmentation.online import Event, OnlineSegmenter, SegmentationTemplate, SegmenterParams
from sts_monitor.core.vocabulary import EventKind, Failure, Phase, RiskLevel, Vec2
from sts_monitor.errors import StsMonitorError

FloatArray = NDArray[np.float64]
NAN = math.nan


class MonitorError(StsMonitorError):
    """The monitor cannot use a profile or a strategy (the message says why)."""


@dataclass
class MonitorConfig:
    """Settings of :class:`BalanceMonitor` (the node's parameters map onto these)."""

    controller: str = "inputbounds"
    map_model: str = "simple"
    frame_id: str = "world"           # expected lab frame; "" accepts any
    side_delay_s: float = 0.02
    pert_threshold_n: float = 10.0    # cable force above its running baseline that marks a pull
    pert_baseline_tau_s: float = 1.0
    max_invalid_s: float = 0.5        # a longer run of invalid samples abandons the trial
    restart_jump_s: float = 1.0       # a CoM stamp this far from the stream clock is off its timeline
    guard: GuardParams = field(default_factory=GuardParams)  # input checks (core/live/input_guard.py)
    segmentation_lag_s: float = 0.12  # the segmentation runs on a copy smoothed to this total lag
    online_calibration: bool = False  # use the profile's online calibration (basin dilation) when it has one
    dilation_scale: float = 1.0       # share a of the online dilation used (set k: 1 + a (d_k - 1)) ...
    dilation_scale_after_pull: float = 1.0  # ... and once a pull was seen in this rise
    pulse_reach: bool = False         # judge a seen pull's reachable set at its end (core/live/pulse_reach.py)
    pulse_reach_margin: float = 0.0   # ... DANGER when its reach margin stays below this
    pulse_reach_input_scale: float = 1.0  # ... with the Input Bounds band widened by this about its centre
    t_hat_range: float = 0.0          # judge with the least gauge over T_hat (1 -+ r) (core/live/duration_range.py); 0 off
    origin_from_toe: bool = False     # basin origin x = the trial's own seated toe marker (Holmes 2020 §2.2.1)
    origin_tau_s: float = 0.25        # ... averaged over this time constant while seated [s]
    match_signal: str = "auto"        # T-hat template matching on: auto (a_x; QS v_y) | acc_x | vel_x | vel_y
    segmenter: SegmenterParams = field(default_factory=SegmenterParams)
    risk: RiskParams = field(default_factory=RiskParams)


class BalanceSample(NamedTuple):
    """Everything of one ``BalanceState`` except the header frame and the processing latency
    (a NamedTuple: built once per sample, and a frozen dataclass's ``__init__`` cost several µs)."""

    stamp_ns: int
    subject: str
    strategy: str
    trial_id: str
    phase: int
    percent_sts: float
    duration_estimate: float
    normalized_state: tuple[float, float, float, float]
    basin_gauge: float
    basin_margin: float
    basin_step: int
    map_position: float
    map_velocity: float
    map_margin_forward_simple: float
    map_margin_backward_simple: float
    map_margin_forward_variable: float
    map_margin_backward_variable: float
    map_stable: bool
    risk_level: int
    predicted_failure: int
    lead_time: float


@dataclass(frozen=True)
class AlertSample:
    """One ``RiskAlert`` (without header frame)."""

    stamp_ns: int
    trial_id: str
    subject: str
    level: int
    previous_level: int
    predicted_failure: int
    percent_sts: float
    margin: float
    lead_time: float
    reason: str


@dataclass(frozen=True)
class EventSample:
    """One ``TrialEvent`` (without header frame)."""

    stamp_ns: int
    trial_id: str
    kind: int
    percent_sts: float
    detail: str


@dataclass
class MonitorOutput:
    """Result of one :meth:`BalanceMonitor.on_com` call; ``state`` is None for a dropped sample."""

    state: BalanceSample | None
    alert: AlertSample | None = None
    events: list[EventSample] = field(default_factory=list)


class BalanceMonitor:
    """Online balance judgement for one subject (module docstring).

    Parameters
    ----------
    profile : SubjectProfile or None
        The subject's calibration (:mod:`sts_monitor.core.profile`); without one every sample is
        UNKNOWN.
    strategy : str
        ``N``, ``MT`` or ``QS``.
    config : MonitorConfig, optional
    """

    def __init__(self, profile: SubjectProfile | None = None, strategy: str = "N",
                 config: MonitorConfig | None = None) -> None:
        self.config = config or MonitorConfig()
        self.counters: Counter[str] = Counter()
        self.guard = InputGuard(self.config.restart_jump_s, self.config.guard, self.counters)
        self.profile: SubjectProfile | None = None
        self.strategy = strategy
        self._basin: LiveBasin | None = None
        self._step_height = 2.0  # share of the rise above which a backward exit predicts a step (never: 2)
        self._dilation: FloatArray | None = None  # per-set dilation of the online calibration in use
        self._maps: Mapping[str, BalanceMap] = {}
        self._prepared: dict[tuple[str, str], tuple[LiveBasin, OnlineSegmenter]] = {}
        self._pulse_models: dict[str, InputBoundsController] = {}  # strategy -> the subject's controller
        self._reach_cache: dict[tuple[str, str], PulseReach] = {}
        self._reach: PulseReach | None = None  # pulse reachability of the strategy in use (pulse_reach on)
        self._pulse = PulseTracker(self.config.pert_threshold_n, self.config.pert_baseline_tau_s)
        self._cable_raw: list[tuple[int, float]] = []  # signed cable samples not yet given to _pulse
        self._reach_fed_ns = -(2 ** 62)
        self.segmenter: OnlineSegmenter | None = None
        self.risk = RiskAssessor(self.config.risk)
        self._side: list[tuple[int, int, str, float]] = []  # (stamp, seq, kind, value), sorted
        self._side_seq = 0
        self._pending: list[EventSample] = []  # events to publish with the next output
        self._watermark = -(2 ** 62)
        self._reset_stream()
        if profile is not None:
            self.load_profile(profile, strategy)

    # -- configuration ---------------------------------------------------------------------
    @property
    def subject(self) -> str:
        return "" if self.profile is None else self.profile.subject

    def load_profile(self, profile: SubjectProfile, strategy: str | None = None) -> str:
        """Use ``profile`` (and ``strategy``, default: keep the current one); returns a summary.

        Raises :class:`MonitorError` naming what is missing; the previous profile stays in use then.
        """
        strategy = strategy or self.strategy
        if strategy not in profile.strategies:
            raise MonitorError(f"profile {profile.subject} has no strategy {strategy!r} "
                               f"(it has {sorted(profile.strategies)})")
        if profile is not self.profile:
            self._prepared = {}
        basin, segmenter = self._prepare(profile, strategy)
        if self._last_valid_ns is not None:  # an open trial ends with its outcome, published with the next state
            self._close_trial(self._last_valid_ns, f"strategy changed to {strategy}", self._pending)
        self.profile, self.strategy, self._basin, self.segmenter = profile, strategy, basin, segmenter
        oc = profile.strategies[strategy].online
        use = self.config.online_calibration and oc is not None and oc.controller == self.config.controller \
            and not oc.problems(basin.n_sets)
        self._step_height = oc.step_height if use and oc is not None else 2.0
        self._dilation = oc.dilation if use and oc is not None else None
        self._reach = self._reach_for(strategy, basin)
        self._maps = profile.maps
        self.risk.reset()
        self._reset_trial_outputs()
        return (f"subject {profile.subject}, strategy {strategy}, controller {self.config.controller}, "
                f"{basin.n_sets} basin sets, maps {sorted(self._maps) or 'none'}; "
                f"{self._judging_basins(oc, basin.n_sets, use)}")

    def _judging_basins(self, oc: OnlineCalibration | None, n_sets: int, used: bool) -> str:
        """Which basins the judgement uses, in words, for the node's log and /diagnostics: the online
        calibration's dilated ones, or the plain (undilated) ones and why."""
        if used:
            return "judging with the basins dilated by the profile's online calibration (fit --online)"
        if not self.config.online_calibration:
            return "judging with undilated basins (online_calibration is off)"
        if oc is None:
            return ("judging with undilated basins: the profile has no online calibration for this strategy "
                    "(fit it with `sts-monitor fit --online`)")
        if oc.controller != self.config.controller:
            return (f"judging with undilated basins: the profile's online calibration is for controller "
                    f"{oc.controller}, not {self.config.controller}")
        return f"judging with undilated basins: the profile's online calibration is unusable ({'; '.join(oc.problems(n_sets))})"

    def set_pulse_models(self, controllers: Mapping[str, InputBoundsController]) -> None:
        """The subject's Input Bounds controllers per strategy (Definition 2.2), which the pulse
        reachability (``pulse_reach``, :mod:`~sts_monitor.core.live.pulse_reach`) propagates the
        judged state with; a strategy without one is judged by the basin alone."""
        self._pulse_models = dict(controllers)
        self._reach_cache = {}
        if self._basin is not None:
            self._reach = self._reach_for(self.strategy, self._basin)

    def set_pulse_command(self, peak_excess_n: float | None) -> None:
        """The rig's coming pulse (signed peak of the net force over its baseline [N], anterior
        positive), when its command is known before the pull; None: forecast from the force alone."""
        self._pulse.command = None if peak_excess_n is None or not math.isfinite(peak_excess_n) else float(peak_excess_n)

    def _reach_for(self, strategy: str, basin: LiveBasin) -> PulseReach | None:
        ctrl = self._pulse_models.get(strategy)
        if not self.config.pulse_reach or ctrl is None:
            return None
        key = (strategy, self.config.controller)
        if key not in self._reach_cache:
            self._reach_cache[key] = PulseReach(StepMaps.from_controller(ctrl), basin)
        return self._reach_cache[key]

    def set_strategy(self, strategy: str) -> str:
        """Switch the strategy of the loaded profile; raises :class:`MonitorError` if impossible."""
        if self.profile is None:
            raise MonitorError("no profile is loaded")
        return self.load_profile(self.profile, strategy)

    def prepare_all(self) -> list[str]:
        """Prepare every strategy of the loaded profile now, not at its first :meth:`set_strategy`.

        The per-sample basin form (:meth:`_prepare`) costs seconds per strategy (about 10 s for a
        200-set demo basin on a loaded 2-core machine); done at the first switch it stalls the live
        stream for that long in the middle of a session. A node calls this when it loads a profile
        (lifecycle *configure*). Returns, in words, the strategies that cannot be prepared (they stay
        refused by :meth:`set_strategy` with the same reason); the judgement is unchanged.
        """
        if self.profile is None:
            raise MonitorError("no profile is loaded")
        problems = []
        for strategy in sorted(self.profile.strategies):
            try:
                basin, _ = self._prepare(self.profile, strategy)
                self._reach_for(strategy, basin)
            except MonitorError as exc:
                problems.append(f"strategy {strategy}: {exc}")
        return problems

    def prepared(self, strategy: str) -> tuple[LiveBasin, OnlineSegmenter]:
        """The per-sample basin form (without the online dilation, which the judgement applies) and
        the segmenter the loaded profile's ``strategy`` is judged with."""
        if self.profile is None:
            raise MonitorError("no profile is loaded")
        return self._prepare(self.profile, strategy)

    def _prepare(self, profile: SubjectProfile, strategy: str) -> tuple[LiveBasin, OnlineSegmenter]:
        """Per-sample basin form and segmenter of ``strategy``, cached per profile: switching back and
        forth between strategies costs the basin preparation (seconds for 800-generator sets) once.

        The basin form is :meth:`StabilityBasin.live` at ``DEFAULT_LIVE_ORDER`` (Girard reduction,
        facet offsets tightened to the full set's support): one small matrix-vector product per
        sample, exact for sets of at most ``4 * DEFAULT_LIVE_ORDER`` generators, an
        over-approximation of larger ones.
        """
        key = (strategy, self.config.controller)
        cached = self._prepared.get(key)
        if cached is not None:
            return cached
        sp = profile.strategies[strategy]
        if self.config.controller not in sp.basins:
            raise MonitorError(f"profile {profile.subject} strategy {strategy} has no {self.config.controller!r} "
                               f"basin (it has {sorted(sp.basins)})")
        try:
            basin = sp.basins[self.config.controller].live(DEFAULT_LIVE_ORDER, "girard", True)
        except BasinError as exc:
            raise MonitorError(f"basin cannot be prepared for live checks: {exc}") from exc
        try:
            signal = None if self.config.match_signal == "auto" else self.config.match_signal
            seg = OnlineSegmenter(SegmentationTemplate.from_template(sp.template, strategy, signal),
                                  self.config.segmenter)
        except StsMonitorError as exc:
            raise MonitorError(f"profile {profile.subject} strategy {strategy}: {exc}") from exc
        self._prepared[key] = (basin, seg)
        return basin, seg

    def _reset_stream(self) -> None:
        self._last_valid_ns: int | None = None
        self._side.clear()
        self._cable_raw.clear()
        self._reach_fed_ns = -(2 ** 62)
        self._pulse = PulseTracker(self.config.pert_threshold_n, self.config.pert_baseline_tau_s)
        self._watermark = -(2 ** 62)
        self._seat: float | None = None
        self._toe: float | None = None
        self._cable_base: float | None = None
        self._cable_last_ns: int | None = None
        self._pull_active = False
        self._pull_pending: int | None = None
        self._stream: SegmentationStream | None = None
        self._origin_x: float | None = None   # the trial's basin origin x (seated toe), lab frame
        self._origin_ns: int | None = None
        self._trial_starts: list[tuple[int, int, str]] = []  # pending lab TRIAL_STARTs (stamp, seq, id)
        self.lab_trial = ""   # the lab's current trial id ('' when none was given)
        self._lab_rises = 0   # rises seen inside the current lab trial
        self.trial_id = ""

    def _reset_trial_outputs(self) -> None:
        if self.segmenter is not None:
            self.segmenter.reset()
        self._pulse.reset()
        if self._reach is not None:
            self._reach.reset()
        self.trial_id = self._coming_trial_id()

    def _coming_trial_id(self) -> str:
        """The id states carry while waiting for a rise: the lab's trial, else the next own number."""
        if self.lab_trial:
            return self.lab_trial
        if self.segmenter is None or self.profile is None:
            return ""
        return f"{self.subject}_{self.strategy}_{self.segmenter.trial_count + 1:03d}"

    def _close_trial(self, stamp_ns: int, cause: str, out_events: list[EventSample]) -> None:
        """End the open trial at ``stamp_ns`` with its outcome (module docstring) and reset it."""
        seg = self.segmenter
        if seg is None or seg.phase is Phase.SITTING:
            return
        if seg.phase is Phase.STANDING:
            detail = f"trial ended: success (standing; {cause})"
        elif seg.phase is Phase.FAILED:
            detail = f"trial ended: {'step' if seg.failure is EventKind.STEP else 'sit'} ({cause})"
        else:
            detail = f"trial abandoned while rising: {cause}"
        out_events.append(EventSample(stamp_ns, self.trial_id, int(EventKind.TRIAL_END), NAN, detail))
        self._reset_trial_outputs()
        self.guard.seated.require(f"the last trial was closed ({cause})", unless_seated=True)

    def _apply_trial_starts(self, t_eff: int, out_events: list[EventSample]) -> None:
        limit = t_eff - int(self.config.side_delay_s * 1e9)
        while self._trial_starts and self._trial_starts[0][0] <= limit:
            stamp, _, tid = self._trial_starts.pop(0)
            self._close_trial(stamp, f"next trial {tid} started", out_events)
            if tid != self.lab_trial:
                self.lab_trial, self._lab_rises = tid, 0
            self.trial_id = self._coming_trial_id()


    def reset(self, cause: str = "a reset") -> None:
        """Forget the stream (a restarted bag or a new session); keeps the profile. UNKNOWN until the
        subject is seen seated again (:mod:`~sts_monitor.core.live.input_guard`)."""
        self._reset_stream()
        self._reset_trial_outputs()
        self.risk.reset()
        self.guard.reset(cause)

    # -- side channels ---------------------------------------------------------------------
    def _side_in(self, stamp_ns: int, kind: str, value: float) -> None:
        if not self.guard.admit_side(kind, stamp_ns, value, None if self.profile is None else self.profile.origin_lab[0]):
            return
        if kind == "cable" and self._reach is not None:  # the pulse reach reads it sooner than the segmentation
            if stamp_ns <= self._reach_fed_ns:
                self._pulse.add(int(stamp_ns), float(value))
            else:
                bisect.insort(self._cable_raw, (int(stamp_ns), float(value)))
                del self._cable_raw[:-20000]
        if stamp_ns <= self._watermark:
            self.counters["late_side"] += 1
            self._apply_side(stamp_ns, kind, value, [])
            return
        self._side_seq += 1
        bisect.insort(self._side, (int(stamp_ns), self._side_seq, kind, float(value)))
        if len(self._side) > 20000:  # a burst without CoM samples: keep the newest
            self.counters["side_overflow"] += len(self._side) - 10000
            del self._side[:-10000]

    def on_cable_force(self, stamp_ns: int, force_x: float) -> None:
        """Horizontal cable force [N] (WrenchStamped force.x); marks perturbation onsets."""
        self._side_in(int(stamp_ns), "cable", float(force_x))

    def on_seat_force(self, stamp_ns: int, force_z: float) -> None:
        """Vertical seat force [N]; seat-off when it drops below the threshold."""
        self._side_in(int(stamp_ns), "seat", float(force_z))

    def on_toe(self, stamp_ns: int, toe_x: float) -> None:
        """Anterior position [m] of the toe marker (lab frame, core x); step detection."""
        self._side_in(int(stamp_ns), "toe", float(toe_x))

    def on_trial_start(self, stamp_ns: int, trial_id: str) -> None:
        """A lab's TRIAL_START (module docstring, *Trials*); an empty id is ignored."""
        if not trial_id:
            return
        self._side_seq += 1
        self._trial_starts.append((int(stamp_ns), self._side_seq, str(trial_id)))
        self._trial_starts.sort()
        del self._trial_starts[self.config.guard.max_trial_starts:]  # starts stamped far ahead: keep the earliest

    def _apply_side(self, stamp_ns: int, kind: str, value: float, events: list[Event]) -> None:
        if kind == "seat":
            self._seat = value
        elif kind == "toe":
            self._toe = value
        elif kind == "cable":
            c = self.config
            f = abs(value)
            if self._cable_base is None:
                self._cable_base = f
            excess = f - self._cable_base
            if not self._pull_active and excess > c.pert_threshold_n:
                self._pull_active = True
                self._pull_pending = stamp_ns
            elif self._pull_active and excess < 0.5 * c.pert_threshold_n:
                self._pull_active = False
            if not self._pull_active:
                dt = 0.0 if self._cable_last_ns is None else max(0.0, (stamp_ns - self._cable_last_ns) * 1e-9)
                alpha = min(1.0, dt / c.pert_baseline_tau_s)
                self._cable_base += alpha * (f - self._cable_base)
            self._cable_last_ns = stamp_ns

    def _feed_pulse(self, limit: int) -> None:
        """Signed cable samples up to ``limit`` into the pulse tracker (the judged state's time less
        ``side_delay``: what the reach may know of the force when it judges that state)."""
        n = 0
        for stamp, value in self._cable_raw:
            if stamp > limit:
                break
            self._pulse.add(stamp, value)
            n += 1
        if n:
            del self._cable_raw[:n]
        self._reach_fed_ns = max(self._reach_fed_ns, limit)

    def _advance_side(self, t_eff: int, events: list[Event]) -> None:
        limit = t_eff - int(self.config.side_delay_s * 1e9)
        n = 0
        for stamp, _, kind, value in self._side:
            if stamp > limit:
                break
            self._apply_side(stamp, kind, value, events)
            n += 1
        if n:
            del self._side[:n]
        if limit > self._watermark:
            self._watermark = limit

    # -- the per-sample path ---------------------------------------------------------------
    def on_com(self, stamp_ns: int, position: Sequence[float] | FloatArray, velocity: Sequence[float] | FloatArray,
               acceleration: Sequence[float] | FloatArray,
               valid: bool = True, filter_lag: float = 0.0, subject: str = "", frame_id: str | None = None) -> MonitorOutput:
        """Judge one CoM sample (core coordinates: x anterior, y vertical, lab frame) at ``stamp_ns``.

        Returns ``MonitorOutput(state=None)`` for a duplicate or out-of-order stamp (dropped and
        counted); every other sample gets a state, UNKNOWN where it cannot be judged.
        """
        stamp_ns = int(stamp_ns)
        c = self.config
        self.counters["received"] += 1
        gate = self.guard.admit(stamp_ns, position, velocity, acceleration, valid, filter_lag, self.profile, self.segmenter)
        if gate.drop:  # a duplicate, or a stamp off the stream's timeline (core/stamps.py): counted
            return MonitorOutput(None)
        if gate.restart:  # the stamps jumped back and went on: the open trial ends, a new stream starts
            if self._last_valid_ns is not None:
                self._close_trial(self._last_valid_ns, "the stream restarted", self._pending)
            self.reset("the stream restarted (its stamps jumped back)")
        filter_lag = gate.filter_lag
        lag = filter_lag if math.isfinite(filter_lag) and 0 <= filter_lag < 1.0 else 0.0
        t_judged = stamp_ns - int(round(lag * 1e9))  # the state of this sample is that of t_judged
        stream = self._stream
        if stream is None or stream.input_lag_s != lag:
            stream = self._stream = SegmentationStream(c.segmentation_lag_s, lag)
        # side channels and trial starts act at the segmentation's time (the smooth copy's stamps)
        t_eff = t_judged - int(round(stream.lag_s * 1e9))
        events: list[Event] = []
        if stream.passthrough or stream.lag_s > 0:
            self._advance_side(t_eff, events)
        out_events: list[EventSample] = self._pending
        self._pending = []
        self._apply_trial_starts(t_eff, out_events)
        if self._reach is not None:
            self._feed_pulse(t_judged - int(c.side_delay_s * 1e9))

        # -- can we judge at all? --
        why = ""
        smooth = None
        if self.profile is None or self.segmenter is None or self._basin is None:
            why = "no profile loaded"
            self.counters["no_profile"] += 1
        elif c.frame_id and frame_id is not None and frame_id != c.frame_id:
            why = f"frame {frame_id!r} is not the lab frame {c.frame_id!r}"
            self.counters["wrong_frame"] += 1
        elif subject and subject != self.subject:
            why = f"data of subject {subject!r} but the profile is for {self.subject!r}"
            self.counters["subject_mismatch"] += 1
        elif gate.why:  # implausible (core/live/input_guard.py): counted there
            why = gate.why
        else:
            try:
                p = (float(position[0]), float(position[1]))
                v = (float(velocity[0]), float(velocity[1]))
                a = (float(acceleration[0]), float(acceleration[1]))
                finite = all(map(math.isfinite, (*p, *v, *a))) and len(position) == len(velocity) == len(acceleration) == 2
            except (TypeError, IndexError, ValueError):
                finite = False
            if not valid:
                why = "CoM estimate invalid (marker gap or filter warming up)"
                self.counters["invalid_com"] += 1
            elif not finite:
                why = "non-finite CoM sample"
                self.counters["non_finite"] += 1
            else:
                smooth = stream.update(t_judged, p, v, a)
                if not smooth.valid:
                    why = "segmentation filter warming up"
                    self.counters["segmentation_warming_up"] += 1
        if why:
            if self._last_valid_ns is not None and (stamp_ns - self._last_valid_ns) * 1e-9 > c.max_invalid_s:
                self._close_trial(self._last_valid_ns, "the data stopped", out_events)
            r = self.risk.unknown(why)
            return self._emit(stamp_ns, r, Phase.UNKNOWN, NAN, NAN, None, NAN, -1, None, NAN, out_events)

        assert self.segmenter is not None and self._basin is not None and self.profile is not None and smooth is not None
        if self._last_valid_ns is not None and (stamp_ns - self._last_valid_ns) * 1e-9 > c.max_invalid_s:
            self._close_trial(self._last_valid_ns, "the data stopped", out_events)
        self._last_valid_ns = stamp_ns
        self.counters["judged"] += 1
        ox, oy = self._origin(stamp_ns)
        r_b = (p[0] - ox, p[1] - oy)
        t_eff = smooth.stamp_ns
        r_s = (smooth.position[0] - ox, smooth.position[1] - oy)
        seg = self.segmenter
        if self._pull_pending is not None:
            pert = self._pull_pending
            self._pull_pending = None
            if seg.phase in (Phase.RISING, Phase.STANDING):
                froze = seg.freeze(pert)
                out_events.append(EventSample(pert, self.trial_id, int(EventKind.PERTURBATION_ONSET),
                                              seg.percent(pert), "cable force above baseline"
                                              + ("; T_hat frozen" if froze else "")))
        toe = None if self._toe is None else self._toe - ox
        st = seg.update(t_eff, r_s, smooth.velocity, smooth.acceleration, seat_force=self._seat, toe_x=toe)
        for e in st.events:
            if e.kind is EventKind.ONSET:  # the lab's id (#2, #3... for further rises inside it), else our own
                self._pulse.reset()  # a pull before this rise is not its pull
                if self.lab_trial:
                    self.trial_id = self.lab_trial if self._lab_rises == 0 else f"{self.lab_trial}#{self._lab_rises + 1}"
                else:
                    self.trial_id = f"{self.subject}_{self.strategy}_{seg.trial_count:03d}"
                self._lab_rises += 1
            out_events.append(EventSample(e.stamp_ns, self.trial_id, int(e.kind), e.percent_sts, e.detail))
        trial_id_out = self.trial_id
        if any(e.kind is EventKind.TRIAL_END for e in st.events):
            self.trial_id = self._coming_trial_id()

        T = st.duration
        # the judged state is the newest one (t_judged); the segmentation has found the onset and T_hat
        # on the smooth copy up to t_eff
        pct = seg.percent(t_judged) if t_judged != t_eff and st.phase in (Phase.RISING, Phase.STANDING,
                                                                          Phase.FAILED) else st.percent_sts
        x = np.array([r_b[0], T * v[0], r_b[1], T * v[1]] if math.isfinite(T) else [r_b[0], NAN, r_b[1], NAN])
        beta, k = NAN, -1
        judged = NAN
        reach_cause = False
        direction = Failure.NONE
        if st.phase is Phase.RISING and math.isfinite(pct) and pct >= 0:
            k = self._basin.step_at(pct)
            beta = self._basin.gauge_at_step(k, x)
            if c.t_hat_range > 0.0:  # outside only if outside for every plausible T_hat
                beta = min(beta, least_gauge_over_durations(self._basin, pct * T, T, r_b, v, c.t_hat_range))
            if self._dilation is not None:
                # set k dilated about its centre by 1 + a (d_k - 1) (core.calibration.online_dilation): its
                # gauge is beta / that; a = dilation_scale, or dilation_scale_after_pull once a pull was seen
                share = c.dilation_scale if seg.pull_ns is None else c.dilation_scale_after_pull
                beta = beta / (1.0 + share * (float(self._dilation[k]) - 1.0))
            direction = exit_direction(x, self._basin.centers[k], self._basin.halfwidths[k])
            rise = (r_b[1] - seg.seated_height) / max(1e-6, seg.stand_height - seg.seated_height)
            if self._step_height < 2.0:
                direction = failure_mode(direction, rise, self._step_height)
            judged = 1.0 - beta
            forecast = self._pulse.forecast
            if self._reach is not None and forecast is not None and math.isfinite(T):
                d = None
                if self._dilation is not None:
                    share = c.dilation_scale if seg.pull_ns is None else c.dilation_scale_after_pull
                    d = 1.0 + share * (self._dilation - 1.0)
                rr = self._reach.judge(x, pct, t_judged - pct * T * 1e9, T, forecast, d, c.pulse_reach_input_scale)
                if math.isfinite(rr.margin) and rr.margin - c.pulse_reach_margin < judged:
                    judged = rr.margin - c.pulse_reach_margin
                    reach_cause = True
                    s_end = rr.end_set
                    direction = exit_direction(rr.end_state, self._basin.centers[s_end], self._basin.halfwidths[s_end])
                    if self._step_height < 2.0:
                        direction = failure_mode(direction, rise, self._step_height)
        mp = self._map(r_b, v)
        # the Pai-Patton maps judge a CoM over the feet (Pena Cabra 2013 evaluate them from seat-off);
        # before seat-off the seated CoM lies far behind the heel, outside every map
        stable = mp[6] if mp is not None and seg.seat_off_ns is not None else None
        starting = self._trial_starts[0] if self._trial_starts else None
        if starting is not None and starting[0] <= t_judged - int(c.side_delay_s * 1e9):
            # the judged state belongs to the lab's next trial, which the segmentation (later by its
            # smoothing) has not reached yet: nothing of the previous trial carries over
            r = self.risk.unknown(f"next trial {starting[2]} starting")
            return self._emit(stamp_ns, r, Phase.UNKNOWN, NAN, T, x, NAN, -1, mp, NAN, out_events, trial_id=starting[2])
        if st.phase is Phase.RISING:
            r = self.risk.update(judged, direction, stable, pct, stamp_ns, reach_cause) if k >= 0 else \
                self.risk.unknown("before the start of the basin")
        elif st.phase is Phase.FAILED:
            fail = Failure.STEP if seg.failure is EventKind.STEP else Failure.SIT
            r = self.risk.fixed(RiskLevel.DANGER, fail, f"{fail.name.lower()} detected")
        elif st.phase is Phase.STANDING:
            if stable is False and c.risk.map_caution:
                r = self.risk.fixed(RiskLevel.CAUTION, Failure.STEP if mp is not None and mp[2] < mp[3] else Failure.SIT,
                                    "standing, Pai-Patton map unstable")
            else:
                r = self.risk.fixed(RiskLevel.OK, Failure.NONE, "standing")
        elif r_b[1] >= seg.seated_height + seg.params.rearm_height_margin:
            r = self.risk.unknown("waiting for the subject to be seated")  # after a reset: not seen seated yet
        else:
            r = self.risk.fixed(RiskLevel.OK, Failure.NONE, "seated")
        lt = NAN
        if r.level in (RiskLevel.CAUTION, RiskLevel.DANGER) and st.phase is not Phase.FAILED:
            lt = lead_time(r.failure, r_b, v, smooth.acceleration, c.risk.max_lead_s)
        elif st.phase is Phase.FAILED:
            lt = 0.0
        return self._emit(stamp_ns, r, st.phase, pct, T, x, beta, k, mp, lt, out_events, trial_id=trial_id_out)

    def _origin(self, stamp_ns: int) -> tuple[float, float]:
        """Lab (x, z) of the basin origin for this sample: the ball of the foot of *this* trial.

        Holmes 2020 §2.2.1 puts the origin at the trial's initial toe (MTP) marker, and the
        calibration does so per trial; the profile's ``origin_lab`` is the median over the nominal
        trials. A trial whose feet stand elsewhere (the foot-shift trials: 5-10 cm) would be judged
        5-10 cm off. So while the subject sits the origin follows the toe marker (exponential
        average, ``origin_tau_s``) and it is held from the onset to the end of the trial; without a
        toe marker the profile's origin is used.
        """
        assert self.profile is not None and self.segmenter is not None
        ox, oy = self.profile.origin_lab
        c = self.config
        if not c.origin_from_toe or self._toe is None:
            return ox, oy
        if self.segmenter.phase is Phase.SITTING:
            if self._origin_x is None or self._origin_ns is None:
                self._origin_x = self._toe
            else:
                a = min(1.0, max(0.0, (stamp_ns - self._origin_ns) * 1e-9) / c.origin_tau_s)
                self._origin_x += a * (self._toe - self._origin_x)
            self._origin_ns = stamp_ns
        return (self._origin_x if self._origin_x is not None else ox), oy

    def _map(self, r_b: Vec2, v: Vec2) -> tuple[float, float, float, float, float, float, bool] | None:
        """(position, velocity, fwd simple, bwd simple, fwd variable, bwd variable, stable of the model in use)."""
        if not self._maps:
            return None
        assert self.profile is not None
        toe_x = self.profile.foot.toe_x
        any_map = next(iter(self._maps.values()))
        pos = (toe_x - float(r_b[0])) / any_map.foot_length
        vel = float(v[0]) / any_map.body_height
        out = [pos, vel, NAN, NAN, NAN, NAN]
        stable = None
        for i, name in ((2, "simple"), (4, "inertia_variable")):
            m = self._maps.get(name)
            if m is None:
                continue
            ok, _, _, fwd_v, bwd_v = m.query_one(pos, vel)
            out[i], out[i + 1] = fwd_v, bwd_v
            if name == self.config.map_model or stable is None:
                stable = bool(ok)
        return out[0], out[1], out[2], out[3], out[4], out[5], bool(stable)

    def _emit(self, stamp_ns: int, r: RiskOutput, phase: Phase, pct: float, T: float, x: FloatArray | None, beta: float,
              k: int, mp: tuple | None, lt: float, events: list[EventSample], trial_id: str | None = None) -> MonitorOutput:
        r, lt = self.guard.gate(r, lt, self.risk)  # UNKNOWN until seen seated after a reset or a doubt
        tid = self.trial_id if trial_id is None else trial_id
        xs = (NAN, NAN, NAN, NAN) if x is None else (float(x[0]), float(x[1]), float(x[2]), float(x[3]))
        m = mp if mp is not None else (NAN, NAN, NAN, NAN, NAN, NAN, False)
        state = BalanceSample(stamp_ns=stamp_ns, subject=self.subject, strategy=self.strategy, trial_id=tid,
                              phase=int(phase), percent_sts=float(pct), duration_estimate=float(T),
                              normalized_state=xs, basin_gauge=float(beta),
                              basin_margin=float(1.0 - beta) if math.isfinite(beta) else NAN, basin_step=int(k),
                              map_position=float(m[0]), map_velocity=float(m[1]),
                              map_margin_forward_simple=float(m[2]), map_margin_backward_simple=float(m[3]),
                              map_margin_forward_variable=float(m[4]), map_margin_backward_variable=float(m[5]),
                              map_stable=bool(m[6]), risk_level=int(r.level), predicted_failure=int(r.failure),
                              lead_time=float(lt))
        alert = None
        if r.changed:
            alert = AlertSample(stamp_ns=stamp_ns, trial_id=tid, subject=self.subject, level=int(r.level),
                                previous_level=int(r.previous), predicted_failure=int(r.failure),
                                percent_sts=float(pct), margin=state.basin_margin, lead_time=float(lt), reason=r.reason)
            self.counters[f"alerts_{RiskLevel(r.level).name.lower()}"] += 1
        return MonitorOutput(state, alert, events)
