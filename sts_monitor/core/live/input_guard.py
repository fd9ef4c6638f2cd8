"""What an input sample must satisfy before the balance monitor judges it, and when a judgement may start.

Three checks, all driven only by the samples themselves (so a replay reproduces a live run):

1. **The stream clocks** (:class:`sts_monitor.core.stamps.StampTimeline`, one for the CoM samples and
   one per side channel): a sample far ahead of or behind its stream's own clock is dropped and
   counted; only samples that follow one another resume the stream after a pause or restart it.
   A stamp ahead of the clock or a jump never resets the judgement to OK (issue 13, item 2): a CoM
   sample off the timeline (or not a ROS Time) is a *doubt* (check 3).
2. **Plausibility** (:class:`PlausibilityLimits`): a finite but physically absurd sample (a CoM
   velocity of 1e308 m/s) is UNKNOWN, never judged, and a doubt (item 10); an absurd side-channel
   value (cable or seat force, toe marker) is dropped, counted and a doubt; a side sample off its
   channel's timeline is dropped and counted.
3. **Seen seated** (:class:`SeatedWatch`, applied by :meth:`InputGuard.gate` to what the monitor
   publishes): after any reset or doubt (the start of the data, a restarted stream, a trial closed
   without its end — abandoned mid-rise, a gap in the valid data, a strategy switched —, a stray
   stamp, an implausible value, an undecodable message the node reports with :meth:`InputGuard.doubt`)
   the risk is UNKNOWN until the subject has been seen seated and still, with the
   segmentation waiting for a rise, for ``seen_seated_s`` (0.1 s): the CoM inside the seated band
   (below the template's start height + ``rearm_height_margin``) and slower than ``rearm_speed``
   (0.05 m/s). A rise is never that slow that low for that long (the CoM moves at 0.1–1 m/s
   between onset and standing), so this tells a seated subject from one caught mid-rise; a longer
   wait would cost whole trials (the demo session's Quasi-Static recordings start 0.3 s before the
   rise). A reset that finds the subject already seated that long keeps the judgement.

Plausibility limits (SI, core coordinates: x anterior, y vertical; positions from the basin origin,
the ball of the foot, DESIGN.md §3). They are bounds on a human body, not on a sit-to-stand, chosen
several times wider than anything a person does so that they never refuse real data:

* CoM position: ``|r_x| <= 10 m`` and ``-0.2 m <= r_y <= 2.5 m``. Horizontally the subject may step
  and walk away after a failure, so the bound is the size of a motion-capture volume, not of a
  rise; vertically a CoM never lies below the floor (the origin is at MTP height, a few cm above
  it) and stays near 0.55 body heights (the tallest adults, 2.5 m: about 1.4 m; standing on a
  chair adds 0.5 m).
* CoM velocity: ``|v| <= 5 m/s`` per axis. Free fall of the standing CoM (≈1.1 m) reaches
  √(2 g h) ≈ 4.6 m/s at the floor; sit-to-stand peaks at 0.4–1 m/s (Holmes 2020 Table 1, Fig. 8;
  the shipped demo session: 0.96 m/s).
* CoM acceleration: ``|a| <= 50 m/s²`` per axis. The body's CoM acceleration is the net external
  force over its mass; landing from a jump loads the floor with 3–5 body weights, i.e. at most
  ≈4 g ≈ 40 m/s² net; a sit-to-stand stays below 3 m/s², a 400 N pull (the rig's cap) on a 40 kg
  subject adds 10 m/s² (demo session: 7.2 m/s² including filter noise).
* Filter lag: ``0 <= filter_lag <= 1 s`` (the range of com_estimator's ``lag_s``; a causal filter
  later than that describes a past movement).
* Cable force: ``|F_x| <= 2000 N``, five times the rig's net-force cap (400 N; Holmes 2020 pulled
  up to 15 % of body weight).
* Seat force: ``-1000 N <= F_z <= 5000 N`` (a 150 kg subject dropping onto the seat: about 3 body
  weights; a small negative value is a plate offset).
* Toe marker: ``|toe_x - origin_x| <= 10 m`` (the capture volume, as the CoM position).

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, §2.1.3, Table 1, Fig. 8.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.live.risk import RiskAssessor, RiskOutput
from sts_monitor.core.profile import SubjectProfile
from sts_monitor.core.segmentation.online import OnlineSegmenter
from sts_monitor.core.stamps import StampTimeline, StampVerdict
from sts_monitor.core.vocabulary import Failure, Phase, RiskLevel

Pair = tuple[float, float]
Values = Sequence[float] | NDArray[np.float64]
_STAMP_COUNTER = {StampVerdict.DUPLICATE: "dropped_stamp", StampVerdict.OFF_TIMELINE: "stamp_jump",
                  StampVerdict.OUT_OF_RANGE: "bad_stamp"}


@dataclass(frozen=True)
class PlausibilityLimits:
    """Bounds on a human body's CoM and on the side channels (module docstring, SI units)."""

    max_abs_x_m: float = 10.0
    min_height_m: float = -0.2
    max_height_m: float = 2.5
    max_speed_mps: float = 5.0
    max_accel_mps2: float = 50.0
    max_filter_lag_s: float = 1.0
    max_cable_force_n: float = 2000.0
    min_seat_force_n: float = -1000.0
    max_seat_force_n: float = 5000.0
    max_toe_offset_m: float = 10.0


def implausible_com(r: Pair, v: Pair, a: Pair, filter_lag: float,
                    limits: PlausibilityLimits) -> tuple[str, str]:
    """``(counter, reason)`` for a finite CoM sample outside ``limits``, or ``("", "")`` if plausible.

    ``r`` is the position from the basin origin [m], ``v`` [m/s], ``a`` [m/s²] (core x, y).
    """
    L = limits
    if not (math.isfinite(filter_lag) and 0.0 <= filter_lag <= L.max_filter_lag_s):
        return "implausible_lag", f"implausible filter lag {filter_lag!r} s"
    if abs(r[0]) > L.max_abs_x_m or not L.min_height_m <= r[1] <= L.max_height_m:
        return "implausible_position", f"implausible CoM position ({r[0]:.3g}, {r[1]:.3g}) m from the foot"
    if abs(v[0]) > L.max_speed_mps or abs(v[1]) > L.max_speed_mps:
        return "implausible_velocity", f"implausible CoM velocity ({v[0]:.3g}, {v[1]:.3g}) m/s"
    if abs(a[0]) > L.max_accel_mps2 or abs(a[1]) > L.max_accel_mps2:
        return "implausible_acceleration", f"implausible CoM acceleration ({a[0]:.3g}, {a[1]:.3g}) m/s^2"
    return "", ""


def implausible_side(kind: str, value: float, origin_x: float | None, limits: PlausibilityLimits) -> bool:
    """True when a side-channel value (``cable``/``seat`` force [N], ``toe`` x [m]) is outside ``limits``."""
    L = limits
    if kind == "cable":
        return abs(value) > L.max_cable_force_n
    if kind == "seat":
        return not L.min_seat_force_n <= value <= L.max_seat_force_n
    if kind == "toe":
        return origin_x is not None and abs(value - origin_x) > L.max_toe_offset_m
    return False


class SeatedWatch:
    """Whether the subject has been seen seated since the last reset (module docstring, check 3).

    :meth:`update` is given, for every sample, whether it shows the subject seated and still with
    the segmentation waiting for a rise; ``rest_s`` of such samples in a row make :attr:`seen`.
    """

    def __init__(self) -> None:
        self.seen = False
        self.cause = "the start of the data"
        self._since: int | None = None
        self._held = False  # the current seated run has lasted rest_s

    def require(self, cause: str, unless_seated: bool = False) -> None:
        """A reset or a doubt: UNKNOWN until seen seated again, unless ``unless_seated`` and the
        current sample run already shows the subject seated and still."""
        if unless_seated and self._held:
            return
        self.seen, self.cause = False, cause
        self._since, self._held = None, False

    def update(self, stamp_ns: int, seated: bool, rest_s: float) -> bool:
        """Feed one sample; returns :attr:`seen`."""
        if not seated:
            self._since, self._held = None, False
            return self.seen
        if self._since is None:
            self._since = stamp_ns
        if (stamp_ns - self._since) * 1e-9 >= rest_s - 1e-9:
            self._held = True
            self.seen = True
        return self.seen


@dataclass(frozen=True)
class GuardParams:
    """Settings of :class:`InputGuard` beyond the monitor's ``restart_jump_s``."""

    restart_confirm: int = 5      # consecutive samples behind the clock that restart the CoM stream
    seen_seated_s: float = 0.1    # after a reset or a doubt: UNKNOWN until seated and still this long [s]
    max_trial_starts: int = 256   # pending lab TRIAL_STARTs kept (the earliest)
    limits: PlausibilityLimits = field(default_factory=PlausibilityLimits)


class Admission(NamedTuple):
    """What :meth:`InputGuard.admit` decided about one CoM sample."""

    drop: bool          # not judged, no output: a duplicate or a stamp off the stream's timeline
    restart: bool       # the stream restarted (its stamps jumped back and went on): reset, then judge
    why: str            # non-empty: UNKNOWN for this reason, the sample is not fed to the segmentation
    filter_lag: float   # the filter lag to use [s] (the last plausible one when the stated one is not)


def _pair(values: Values) -> Pair | None:
    try:
        if len(values) != 2:
            return None
        x, y = float(values[0]), float(values[1])
    except (TypeError, IndexError, ValueError, OverflowError):
        return None
    return (x, y) if math.isfinite(x) and math.isfinite(y) else None


class InputGuard:
    """The monitor's input checks (module docstring): the stream clocks, plausibility, seen seated.

    Parameters
    ----------
    restart_jump_s : float
        Largest stamp step, ahead or back, that continues a stream [s].
    params : GuardParams, optional
    counters : Counter, optional
        Where the drops are counted (the monitor's counters, published on /diagnostics).
    """

    def __init__(self, restart_jump_s: float, params: GuardParams | None = None,
                 counters: Counter[str] | None = None) -> None:
        self.params = params or GuardParams()
        self.limits = self.params.limits
        self.max_step_ns = max(1, int(round(restart_jump_s * 1e9)))
        self.timeline = StampTimeline(self.max_step_ns, 2, self.params.restart_confirm)
        self._side: dict[str, StampTimeline] = {}
        self.counters: Counter[str] = Counter() if counters is None else counters
        self.seated = SeatedWatch()
        self._published = RiskLevel.UNKNOWN  # the level last published through gate
        self._lag = 0.0  # the last plausible filter lag [s]

    def reset(self, cause: str) -> None:
        """Forget every stream clock (a restarted stream, a new session); UNKNOWN until seen seated."""
        self.timeline.reset()
        for t in self._side.values():
            t.reset()
        self.seated.require(cause)

    def doubt(self, cause: str) -> None:
        """Something arrived that cannot be trusted (an undecodable or off-timeline message): UNKNOWN
        until the subject is seen seated again."""
        self.seated.require(cause)

    def admit(self, stamp_ns: int, position: Values, velocity: Values, acceleration: Values, valid: bool, filter_lag: float,
              profile: SubjectProfile | None, segmenter: OnlineSegmenter | None) -> Admission:
        """Check one CoM sample (core coordinates, lab frame) before the monitor judges it.

        The stamp against the stream clock (dropped off it; a jump sets :attr:`seated` back), the
        values against :class:`PlausibilityLimits`, and whether the subject is seated and still now
        (for :meth:`gate`). ``segmenter`` is the monitor's, read before it sees this sample.
        """
        verdict = self.timeline.check(stamp_ns)
        restart = verdict is StampVerdict.RESTART
        if restart:
            self.counters["restarts"] += 1
        elif verdict is StampVerdict.RESUME:  # after a pause: the monitor's gap rules close the trial
            self.counters["stream_pauses"] += 1
        elif verdict is not StampVerdict.ACCEPT:
            self.counters[_STAMP_COUNTER[verdict]] += 1
            if verdict is not StampVerdict.DUPLICATE:
                self.doubt(f"a CoM sample off the stream's timeline ({verdict.value})")
            return Admission(True, False, "", 0.0)
        L = self.limits
        lag_ok = isinstance(filter_lag, (int, float)) and math.isfinite(filter_lag) \
            and 0.0 <= filter_lag <= L.max_filter_lag_s
        if lag_ok:
            self._lag = float(filter_lag)
        lag = self._lag  # an implausible lag changes nothing downstream (the segmentation stream is kept)
        p, v, a = _pair(position), _pair(velocity), _pair(acceleration)
        why = ""
        seated = False
        if valid and p is not None and v is not None and a is not None and profile is not None:
            ox, oy = profile.origin_lab
            bad, why = implausible_com((p[0] - ox, p[1] - oy), v, a, filter_lag if lag_ok else math.inf, L)
            if bad:
                self.counters[bad] += 1
                self.doubt(why)
            elif segmenter is not None and segmenter.phase is Phase.SITTING:
                sp = segmenter.params
                seated = p[1] - oy < segmenter.seated_height + sp.rearm_height_margin \
                    and math.hypot(v[0], v[1]) < sp.rearm_speed
        self.seated.update(stamp_ns, seated, self.params.seen_seated_s)
        return Admission(False, restart, why, lag)

    def gate(self, risk_out: RiskOutput, lead_time: float, risk: RiskAssessor) -> tuple[RiskOutput, float]:
        """The published judgement: UNKNOWN (no lead time) until the subject has been seen seated
        since the last reset or doubt; otherwise ``risk_out`` unchanged.

        While it holds the judgement back, ``risk`` is set to UNKNOWN after every sample (so the first
        judgement after it is an alert from UNKNOWN). The alert flag and the previous level always
        follow what was published, so a reset (which sets ``risk`` back to UNKNOWN silently) is
        alerted with the first sample after it.
        """
        if self.seated.seen or risk_out.level is RiskLevel.UNKNOWN:
            prev, self._published = self._published, risk_out.level
            if prev is not risk_out.previous:  # a silent reset in between (RiskAssessor.reset): say it
                risk_out = RiskOutput(risk_out.level, prev, risk_out.failure, risk_out.level is not prev,
                                      risk_out.reason)
            return risk_out, lead_time
        self.counters["unknown_not_seen_seated"] += 1
        reason = f"not yet seen seated since {self.seated.cause}"
        risk.unknown(reason)
        prev, self._published = self._published, RiskLevel.UNKNOWN
        return RiskOutput(RiskLevel.UNKNOWN, prev, Failure.NONE, prev is not RiskLevel.UNKNOWN, reason), math.nan

    def admit_side(self, kind: str, stamp_ns: int, value: float, origin_x: float | None) -> bool:
        """Whether a side-channel sample (``cable``/``seat`` force [N], ``toe`` x [m]) may be used:
        finite, plausible, and on its channel's timeline (duplicates and samples overtaken in
        transport are fine: the monitor's side buffer orders them by stamp). Counts what it drops."""
        if not math.isfinite(value):
            self.counters[f"invalid_{kind}"] += 1
            return False
        if implausible_side(kind, value, origin_x, self.limits):
            self.counters[f"implausible_{kind}"] += 1
            self.doubt(f"an implausible {kind} value")
            return False
        tl = self._side.get(kind)
        if tl is None:
            tl = self._side[kind] = StampTimeline(self.max_step_ns, 2, self.params.restart_confirm)
        if tl.check(stamp_ns) in (StampVerdict.OFF_TIMELINE, StampVerdict.OUT_OF_RANGE):
            self.counters[f"off_timeline_{kind}"] += 1
            return False
        return True
