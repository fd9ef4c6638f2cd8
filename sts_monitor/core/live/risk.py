"""Risk level with hysteresis, predicted failure mode and lead time from the basin and map checks.

Level (values equal ``BalanceState.RISK_*``). While rising, the raw level follows the basin margin
``m = 1 - β`` (Holmes 2020, eq. 2.16: inside iff ``β <= 1``): DANGER when ``m < 0`` (outside the
Stability Basin: a step or a sit is predicted), CAUTION when ``m < caution_margin`` or (optionally)
when the Pai–Patton map calls the state unstable, OK otherwise. Hysteresis and debouncing keep it
from chattering: a more severe level is taken once the samples asking for it have lasted
``enter_s``; a milder one only once the samples whose margin clears the threshold by
``hysteresis`` have lasted ``exit_s`` (durations on the sample stamps: the same at any rate; a run
of n samples lasts n sample steps). UNKNOWN (no judgement possible) is taken at once and never treated as
OK. Seated or standing subjects are OK (the map may raise CAUTION while standing); a detected step
or sit is DANGER until the next trial.

Failure mode. A basin exit is called *forward* (STEP) or *backward* (SIT) by the sign of the
state's horizontal deviation from the centre of the current set, each coordinate scaled by the
set's half-width: ``s = (r_x - c_0)/h_0 + (T v_x - c_1)/h_1``; ``s > 0`` → STEP. A forward exit
means the CoM is further forward or faster than any successful trial at that %STS, the situation
in which a step is needed; a backward exit the reverse (Holmes 2020 §3, Fig. 6b). But a backward
loss of balance ends in a *step backwards* as well as a sit, depending on how far the subject has
risen (the hips high above the seat cannot get back to it): with the height of the rise learnt
from the calibration session's backward failures (:func:`failure_mode`, ``step_height``), a
backward exit with the CoM above that share of the rise predicts a STEP.

Lead time. Constant-acceleration extrapolation of the CoM: for a STEP the time until the CoM
reaches the ball of the foot (the front of the support, basin origin ``r_x = 0``); for a SIT the
time until ``v_x`` and ``v_y`` are both negative (the paper's sit definition, §2.1.3). NaN when
the extrapolation never gets there within ``max_lead_s``.

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, §2.1.3, eq. (2.16), §3.
Pena Cabra & Watanabe 2013, §3 (map stability with an error bar).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.vocabulary import Failure, RiskLevel, Vec2

FloatArray = NDArray[np.float64]


@dataclass
class RiskParams:
    """Thresholds of :class:`RiskAssessor`."""

    caution_margin: float = 0.15
    hysteresis: float = 0.05
    enter_s: float = 0.00625  # [s] (3 samples at 480 Hz)
    exit_s: float = 0.05      # [s] (24 samples at 480 Hz)
    map_caution: bool = True
    max_lead_s: float = 2.0


def exit_direction(state: FloatArray, center: FloatArray, halfwidth: FloatArray) -> Failure:
    """STEP for a forward deviation from the set centre, SIT for a backward one (module docstring)."""
    h0 = halfwidth[0] if halfwidth[0] > 0 else 1.0
    h1 = halfwidth[1] if halfwidth[1] > 0 else 1.0
    s = (state[0] - center[0]) / h0 + (state[1] - center[1]) / h1
    return Failure.STEP if s > 0 else Failure.SIT


def failure_mode(direction: Failure, rise_fraction: float, step_height: float) -> Failure:
    """The predicted failure of an exit (module docstring): a backward exit (``SIT`` by
    :func:`exit_direction`) above ``step_height`` of the rise (0 seated, 1 standing) is a STEP."""
    if direction is Failure.SIT and math.isfinite(rise_fraction) and rise_fraction >= step_height:
        return Failure.STEP
    return direction


def _time_to_zero(x: float, v: float, a: float) -> float:
    """Smallest t >= 0 with x + v t + a t²/2 = 0 (x < 0 moving up), inf if never."""
    if x >= 0:
        return 0.0
    if abs(a) < 1e-12:
        return -x / v if v > 0 else math.inf
    disc = v * v - 2.0 * a * x
    if disc < 0:
        return math.inf
    sq = math.sqrt(disc)
    roots = [t for t in ((-v + sq) / a, (-v - sq) / a) if t >= 0]
    return min(roots) if roots else math.inf


def _time_to_negative(v: float, a: float) -> float:
    if v < 0:
        return 0.0
    return -v / a if a < 0 else math.inf


def lead_time(failure: Failure, r: Vec2, v: Vec2, a: Vec2, max_lead_s: float = 2.0) -> float:
    """Predicted time [s] to the onset of the predicted failure (module docstring); NaN if none."""
    if failure is Failure.STEP:
        t = _time_to_zero(float(r[0]), float(v[0]), float(a[0]))
    elif failure is Failure.SIT:
        t = max(_time_to_negative(float(v[0]), float(a[0])), _time_to_negative(float(v[1]), float(a[1])))
    else:
        return math.nan
    return t if t <= max_lead_s else math.nan


@dataclass(frozen=True)
class RiskOutput:
    """One sample's judgement."""

    level: RiskLevel
    previous: RiskLevel
    failure: Failure
    changed: bool
    reason: str


class RiskAssessor:
    """Per-sample risk level with hysteresis (module docstring)."""

    def __init__(self, params: RiskParams | None = None) -> None:
        self.params = params or RiskParams()
        self.reset()

    def reset(self) -> None:
        """Start from UNKNOWN (nothing judged yet)."""
        self.level = RiskLevel.UNKNOWN
        self.failure = Failure.NONE
        self._up_since: int | None = None
        self._up_target = RiskLevel.OK
        self._down_since: int | None = None
        self._last_ns: int | None = None
        self._step_ns = 0
        self.reason = "no data yet"

    def _set(self, level: RiskLevel, failure: Failure, reason: str) -> RiskOutput:
        prev = self.level
        changed = level != prev
        self.level, self.failure, self.reason = level, failure, reason
        self._up_since = self._down_since = None
        return RiskOutput(level, prev, failure, changed, reason)

    def _keep(self) -> RiskOutput:
        return RiskOutput(self.level, self.level, self.failure, False, self.reason)

    def unknown(self, reason: str) -> RiskOutput:
        """No judgement possible (bad or missing data, no profile)."""
        if self.level is RiskLevel.UNKNOWN:
            self.reason = reason
            return self._keep()
        return self._set(RiskLevel.UNKNOWN, Failure.NONE, reason)

    def fixed(self, level: RiskLevel, failure: Failure, reason: str) -> RiskOutput:
        """A level decided by the phase (seated/standing OK, detected failure DANGER): no debounce."""
        if level == self.level and failure == self.failure:
            return self._keep()
        return self._set(level, failure, reason)

    def _lasted(self, since: int, stamp_ns: int, need_s: float) -> bool:
        return (stamp_ns - since + self._step_ns) * 1e-9 >= need_s - 1e-9

    def update(self, margin: float, direction: Failure, map_stable: bool | None, percent_sts: float,
               stamp_ns: int, from_reach: bool = False) -> RiskOutput:
        """Judge one sample (capture stamp ``stamp_ns``) while rising from the basin margin ``1 - β``
        and the map flag; ``from_reach``: the margin is the pulse reach's
        (:mod:`~sts_monitor.core.live.pulse_reach`), smaller than the basin's (said in the reason)."""
        p = self.params
        if self._last_ns is not None and stamp_ns > self._last_ns:
            self._step_ns = stamp_ns - self._last_ns
        self._last_ns = stamp_ns
        if not math.isfinite(margin):
            return self.unknown("basin gauge not finite")
        raw = RiskLevel.DANGER if margin < 0 else (RiskLevel.CAUTION if margin < p.caution_margin else RiskLevel.OK)
        map_bad = p.map_caution and map_stable is False
        if map_bad and raw is RiskLevel.OK:
            raw = RiskLevel.CAUTION
        pct = f"{100 * percent_sts:.0f} %STS" if math.isfinite(percent_sts) else "unknown %STS"
        if self.level is RiskLevel.UNKNOWN:
            return self._set(raw, direction if raw >= RiskLevel.CAUTION else Failure.NONE,
                             self._reason(raw, direction, margin, map_bad, pct, from_reach))
        if raw > self.level:
            self._down_since = None
            if self._up_since is None or raw != self._up_target:
                self._up_since = stamp_ns
            self._up_target = raw
            if self._lasted(self._up_since, stamp_ns, p.enter_s):
                return self._set(raw, direction, self._reason(raw, direction, margin, map_bad, pct, from_reach))
            return self._keep()
        self._up_since = None
        if raw < self.level:
            # the margin must clear the threshold of the current level by the hysteresis band
            thr = 0.0 if self.level is RiskLevel.DANGER else p.caution_margin
            clear = margin >= thr + p.hysteresis and not (map_bad and self.level is RiskLevel.CAUTION)
            if clear:
                if self._down_since is None:
                    self._down_since = stamp_ns
                if self._lasted(self._down_since, stamp_ns, p.exit_s):
                    new = raw
                    return self._set(new, direction if new >= RiskLevel.CAUTION else Failure.NONE,
                                     self._reason(new, direction, margin, map_bad, pct, from_reach))
            else:
                self._down_since = None
            return self._keep()
        self._down_since = None
        return self._keep()

    def _reason(self, level: RiskLevel, direction: Failure, margin: float, map_bad: bool, pct: str,
                from_reach: bool = False) -> str:
        way = "forward" if direction is Failure.STEP else "backward"
        if level is RiskLevel.DANGER and from_reach:
            return f"pull predicted to end outside the basin ({way}) at {pct} (reach margin {margin:+.3f})"
        if level is RiskLevel.DANGER:
            return f"basin exit {way} at {pct} (margin {margin:+.3f})"
        if level is RiskLevel.CAUTION:
            if margin < self.params.caution_margin or not map_bad:
                return f"close to the basin boundary ({way}) at {pct} (margin {margin:+.3f})"
            return f"Pai-Patton map unstable at {pct}"
        return f"inside the basin at {pct} (margin {margin:+.3f})"
