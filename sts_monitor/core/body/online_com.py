"""Causal whole-body CoM estimation from sagittal markers, one frame at a time, with a stated lag.

CoM position. The segment tables of :mod:`sts_monitor.core.body.whole_body_com` (the calibration's; by
default Holmes et al. 2020 §2.1.2's three segments with de Leva's fractions): each segment CoM lies
on the line between two markers at a fixed fraction, the body CoM is their mass-weighted mean, so
the CoM is one fixed linear combination of the marker positions (:class:`SegmentModel`).

Derivatives. A local polynomial least-squares fit of degree ``order`` over the last ``window``
samples (a causal Savitzky–Golay filter), evaluated ``lag`` samples behind the newest one. Any
polynomial of that degree is reproduced exactly at the evaluation point, so the estimate is the
state of ``lag / rate`` seconds ago with no further distortion at low frequency: that is the
*stated lag* (``filter_lag`` of ``ComState``). The low-lag option of issue 18 (``order: 4``) is a
quartic over 0.25 s evaluated 30 ms back: against the true CoM of simulated trials with 1.5 mm marker noise at
480 Hz its velocity error is 0.007 m/s RMS (0.018 m/s p99), against 0.015 (0.080) m/s for the
centred quadratic over 0.24 s of the default (0.12 s lag; its window smears the fast changes of a
cable pull), and a constant-gain Kalman filter at lag 0 reaches only 0.019 (0.069) m/s
(``bench/estimator_lag.py``). The price of the short lag is the acceleration: its noise is several
m/s², so whatever thresholds the acceleration (the onset of a rise) smooths the stream again
(:mod:`sts_monitor.core.live.segmentation_stream`). The paper's offline pipeline used a zero-phase
2 Hz Butterworth, which a live monitor cannot.

Gaps. A frame whose required markers are occluded is bridged for up to ``max_gap`` seconds by
holding each hidden marker's last offset from its proximal neighbour (the ankle is held still);
missing frames (a stamp step of more than 1.5 sample periods) up to ``max_gap`` are filled by linear
interpolation. A longer gap makes the estimate invalid until the window has refilled; it is never a
silent OK.

Frame rate. The window, the lag and the gap rules are set from the nominal ``rate_hz``; the
estimator also measures the rate of the frames it gets (an exponential average over ~64 stamp steps
that are no gap; a few arithmetic operations per frame) and flags ``rate_mismatch`` when it is more
than 20 % off, so 100 Hz data under a
480 Hz configuration is reported (on /diagnostics) instead of being silently "bridged" on every
frame.

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, §2.1.2 (3-segment CoM).
de Leva P. (1996), J. Biomech. 29(9):1223-1230, Table 4.
Savitzky A., Golay M. J. E. (1964), Anal. Chem. 36(8):1627-1639 (local polynomial smoothing).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.stamps import StampTimeline, StampVerdict
from sts_monitor.errors import StsMonitorError

FloatArray = NDArray[np.float64]

#: Chain used to bridge a hidden marker: its offset from this neighbour is held (None: held still).
_PROXIMAL: dict[str, str | None] = {"ankle": None, "knee": "ankle", "hip": "knee", "shoulder": "hip",
                                    "head": "shoulder", "toe": None, "heel": None}


class OnlineComError(StsMonitorError):
    """Invalid parameters of the online CoM estimator."""


class SampleStatus(enum.IntEnum):
    """What :meth:`OnlineComEstimator.update_markers` / ``update_com`` did with a frame."""

    OK = 0            # estimate valid
    WARMING_UP = 1    # accepted, window not yet full: estimate invalid
    BRIDGED = 2       # accepted with hidden markers or missing frames bridged: estimate valid
    GAP = 3           # accepted after a gap longer than max_gap: window restarted, invalid
    DROPPED_STAMP = 4  # duplicate, out-of-order or off-timeline stamp (sts_monitor.core.stamps): ignored
    RESTARTED = 5     # stamps jumped back by more than restart_jump, confirmed: treated as a new session
    DROPPED_DATA = 6  # non-finite values or required markers missing for too long: invalid


@dataclass(frozen=True)
class SegmentModel:
    """The body CoM as a fixed linear combination of marker positions.

    ``com = sum_m coefficients[m] * marker_m``: a segment table of
    :mod:`sts_monitor.core.body.whole_body_com` (segment CoM = proximal + f (distal - proximal), weights
    mass fraction x count, normalised) expanded per marker, so one frame costs a few
    multiply-adds and the result equals :func:`sts_monitor.core.body.whole_body_com.body_com`.

    Parameters
    ----------
    markers : tuple of str
        Marker names the model needs.
    coefficients : (M,) array
        Weight of each marker (they sum to 1).
    name : str
        Name of the segment table.
    """

    markers: tuple[str, ...]
    coefficients: FloatArray
    name: str = ""

    @classmethod
    def from_table(cls, table: object) -> "SegmentModel":
        """From a :class:`sts_monitor.core.body.whole_body_com.SegmentTable`."""
        coef: dict[str, float] = {}
        total = float(table.total_fraction)  # type: ignore[attr-defined]
        for sd in table.segments:  # type: ignore[attr-defined]
            w = sd.mass_fraction * sd.count / total
            coef[sd.proximal] = coef.get(sd.proximal, 0.0) + w * (1.0 - sd.com_fraction)
            coef[sd.distal] = coef.get(sd.distal, 0.0) + w * sd.com_fraction
        names = tuple(coef)
        return cls(names, np.array([coef[n] for n in names]), str(table.name))  # type: ignore[attr-defined]

    @classmethod
    def for_subject(cls, sex: str, model: str = "holmes3", table: str = "deleva") -> "SegmentModel":
        """The calibration's default table (Holmes' 3 segments, de Leva's fractions) for ``sex``."""
        from sts_monitor.core.body.whole_body_com import segment_table

        return cls.from_table(segment_table(model, table, sex))

    def com(self, points: dict[str, FloatArray]) -> FloatArray:
        """CoM (x, y) of one frame from ``{marker: (x, y)}`` (all of :attr:`markers` present)."""
        out = np.zeros(2)
        for name, c in zip(self.markers, self.coefficients):
            out += c * points[name]
        return out


def savgol_endpoint_weights(window: int, lag: int, dt: float, order: int = 2) -> FloatArray:
    """FIR weights of a causal polynomial least-squares fit, evaluated ``lag`` samples back.

    Parameters
    ----------
    window : int
        Number of samples in the fit (> ``order``).
    lag : int
        Evaluation point in samples behind the newest sample (0 <= lag < window).
    dt : float
        Sample period [s].
    order : int
        Degree of the local polynomial (2..6).

    Returns
    -------
    (3, window) array
        Rows give position, velocity and acceleration at the evaluation point when applied to the
        samples oldest first.
    """
    if not 2 <= order <= 6:
        raise OnlineComError(f"Savitzky-Golay order={order} must be in 2..6")
    if window <= order or not 0 <= lag < window:
        raise OnlineComError(f"Savitzky-Golay window={window} must exceed the order {order} and lag={lag} "
                             "lie in [0, window)")
    t = (np.arange(window) - (window - 1) + lag) * dt
    vander = np.stack([t ** k for k in range(order + 1)], axis=1)
    coef = np.linalg.pinv(vander)[:3].copy()  # value, slope, half the curvature at the evaluation point
    coef[2] *= 2.0
    return coef


@dataclass(frozen=True)
class ComEstimate:
    """One output of the estimator (core coordinates: x anterior, y vertical, lab frame)."""

    stamp_ns: int
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    valid: bool
    status: SampleStatus
    lag: float


class OnlineComEstimator:
    """Frame-by-frame CoM position, velocity and acceleration from markers (or a CoM stream).

    Parameters
    ----------
    model : SegmentModel or None
        Segment parameters; ``None`` means :meth:`update_com` only (CoM given directly).
    rate_hz : float
        Nominal frame rate.
    window_s, lag_s : float
        Savitzky–Golay window length and evaluation lag [s] (see module docstring).
    order : int
        Degree of the local polynomial (2..6); the defaults (here and in the node) are the centred
        quadratic; issue 18's low-lag option is order 4, window 0.25 s, lag 0.03 s.
    max_gap_s : float
        Longest occlusion or frame gap that is bridged [s].
    restart_jump_s : float
        A stamp more than this ahead of or behind the stream clock is off the timeline and dropped;
        five such samples in a row behind it start a new session (a bag restarted), two ahead resume
        after a pause (:mod:`sts_monitor.core.stamps`); smaller steps back and duplicates are dropped.
    """

    def __init__(self, model: SegmentModel | None, rate_hz: float = 480.0, window_s: float = 0.24,
                 lag_s: float = 0.12, max_gap_s: float = 0.1, restart_jump_s: float = 1.0, order: int = 2) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise OnlineComError(f"rate_hz={rate_hz!r} must be positive")
        self.model = model
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        self.order = int(order)
        self.window = max(3, self.order + 1, int(round(window_s * rate_hz)))
        self.lag_samples = int(round(lag_s * rate_hz))
        self.lag = self.lag_samples * self.dt
        self.max_gap_s = float(max_gap_s)
        self.restart_jump_ns = int(restart_jump_s * 1e9)
        if not 0 <= self.lag_samples < self.window:
            raise OnlineComError(f"lag_s={lag_s} must be in [0, window_s={window_s})")
        self._weights = savgol_endpoint_weights(self.window, self.lag_samples, self.dt, self.order)
        # bridging order: proximal markers first, so a hidden marker can follow its neighbour
        chain = ["ankle", "knee", "hip", "shoulder", "head", "toe", "heel"]
        names = list(model.markers) if model is not None else []
        self._chain = [n for n in chain if n in names] + [n for n in names if n not in chain]
        self._wt = np.ascontiguousarray(self._weights.T)  # (window, 3)
        self.reset()

    # -- state -----------------------------------------------------------------------------

    @property
    def segment_table_name(self) -> str:
        """Name of the segment table in use ("none" before a profile is loaded)."""
        return self.model.name if self.model is not None else "none"
    def reset(self) -> None:
        """Forget everything (a new session)."""
        self._buf = np.zeros((2 * self.window, 2))  # doubled ring buffer: a contiguous view always exists
        self._head = 0
        self._count = 0
        self._last_ns: int | None = None
        self._timeline = StampTimeline(max(1, self.restart_jump_ns))  # the stream clock: one stray stamp is dropped
        self._last_pos: FloatArray | None = None
        self._markers: dict[str, FloatArray] = {}
        self._offsets: dict[str, FloatArray] = {}
        self._hidden_since: dict[str, int] = {}
        self._broken = False
        self.missing_frames = 0  # frames absent from the stream, inferred from stamp steps
        self._step_mean = 0.0  # exponential average of the stamp steps that are no gap [s]
        self._step_n = 0

    def _push(self, p: FloatArray) -> None:
        i = self._head
        self._buf[i] = p
        self._buf[i + self.window] = p
        self._head = (i + 1) % self.window
        self._count += 1

    def _window(self) -> FloatArray:
        h = self._head
        return self._buf[h:h + self.window]

    # -- inputs ----------------------------------------------------------------------------
    def _check_stamp(self, stamp_ns: int) -> SampleStatus | None:
        verdict = self._timeline.check(stamp_ns)
        if verdict is StampVerdict.RESTART:
            self.reset()
            return SampleStatus.RESTARTED
        if verdict is StampVerdict.ACCEPT or verdict is StampVerdict.RESUME:
            return None
        return SampleStatus.DROPPED_STAMP

    def update_com(self, stamp_ns: int, com: FloatArray, bridged: bool = False) -> ComEstimate:
        """Feed one CoM position (x, y) [m] at ``stamp_ns``; returns the filtered state."""
        stamp_ns = int(stamp_ns)
        st = self._check_stamp(stamp_ns)
        if st is SampleStatus.DROPPED_STAMP:
            return self._invalid(stamp_ns, st)
        return self._filter(stamp_ns, com, bridged, st is SampleStatus.RESTARTED)

    def _filter(self, stamp_ns: int, com: FloatArray, bridged: bool, restarted: bool) -> ComEstimate:
        """One CoM position whose stamp :meth:`_check_stamp` has accepted, through the filter."""
        p = np.asarray(com, dtype=np.float64)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            return self._invalid(stamp_ns, SampleStatus.DROPPED_DATA)
        status = SampleStatus.RESTARTED if restarted else SampleStatus.OK
        if self._broken:
            self._broken = False
            self._count = 0
            self._last_pos = None
            status = SampleStatus.GAP
        if self._last_ns is not None and self._last_pos is not None:
            gap = (stamp_ns - self._last_ns) * 1e-9
            if gap <= self.max_gap_s:
                self._step_n += 1
                self._step_mean += (gap - self._step_mean) / min(self._step_n, 64)
            self.missing_frames += max(0, int(round(gap / self.dt)) - 1)
            if gap > self.max_gap_s:
                self._count = 0
                status = SampleStatus.GAP
            elif gap > 1.5 * self.dt:
                n_missing = int(round(gap / self.dt)) - 1
                for j in range(1, n_missing + 1):
                    self._push(self._last_pos + (p - self._last_pos) * (j / (n_missing + 1)))
                bridged = True
        self._push(p)
        self._last_ns = stamp_ns
        self._last_pos = p
        if self._count < self.window:
            return ComEstimate(stamp_ns, p.copy(), np.full(2, np.nan), np.full(2, np.nan), False,
                               status if status is not SampleStatus.OK else SampleStatus.WARMING_UP, self.lag)
        est = self._window().T @ self._wt  # (2, 3): rows x, y; columns pos, vel, acc
        if status is SampleStatus.OK and bridged:
            status = SampleStatus.BRIDGED
        return ComEstimate(stamp_ns, est[:, 0].copy(), est[:, 1].copy(), est[:, 2].copy(), True, status, self.lag)

    def update_markers(self, stamp_ns: int, markers: dict[str, FloatArray | None]) -> ComEstimate:
        """Feed one marker frame: name → (x, y) in core coordinates, or ``None`` when occluded.

        Hidden markers are bridged for up to ``max_gap_s`` (module docstring); beyond that, or with
        non-finite values, the frame is invalid.
        """
        if self.model is None:
            raise OnlineComError("this estimator has no SegmentModel; feed CoM positions with update_com")
        stamp_ns = int(stamp_ns)
        st = self._check_stamp(stamp_ns)
        if st is SampleStatus.DROPPED_STAMP:
            return self._invalid(stamp_ns, st)
        if st is SampleStatus.RESTARTED:
            self.reset()
        pts: dict[str, FloatArray] = {}
        bridged = False
        for name in self.model.markers:
            v = markers.get(name)
            if v is not None:
                a = np.asarray(v, dtype=np.float64)
                if a.shape == (2,) and np.all(np.isfinite(a)):
                    pts[name] = a
        for name in self._chain:
            if name in pts:
                self._hidden_since.pop(name, None)
                continue
            since = self._hidden_since.setdefault(name, stamp_ns)
            held = self._markers.get(name)
            if held is None or (stamp_ns - since) * 1e-9 > self.max_gap_s:
                self._broken = True  # the window restarts when the markers are back
                return self._invalid(stamp_ns, SampleStatus.DROPPED_DATA)
            prox = _PROXIMAL.get(name)
            if prox is not None and prox in pts and name in self._offsets:
                pts[name] = pts[prox] + self._offsets[name]
            else:
                pts[name] = held
            bridged = True
        for name in self._chain:
            self._markers[name] = pts[name]
            prox = _PROXIMAL.get(name)
            if prox is not None and prox in pts:
                self._offsets[name] = pts[name] - pts[prox]
        com = self.model.com(pts)
        if st is SampleStatus.RESTARTED:
            est = self._filter(stamp_ns, com, bridged, False)
            return ComEstimate(est.stamp_ns, est.position, est.velocity, est.acceleration, est.valid,
                               SampleStatus.RESTARTED, est.lag)
        return self._filter(stamp_ns, com, bridged, False)

    @property
    def measured_rate_hz(self) -> float:
        """Frame rate measured from the recent stamp steps (NaN before 8 of them)."""
        if self._step_n < 8 or self._step_mean <= 0.0:
            return math.nan
        return 1.0 / self._step_mean

    @property
    def rate_mismatch(self) -> bool:
        """The measured frame rate is more than 20 % away from ``rate_hz`` (module docstring)."""
        return self._step_n >= 32 and self._step_mean > 0.0 and abs(self.dt / self._step_mean - 1.0) > 0.2

    def _invalid(self, stamp_ns: int, status: SampleStatus) -> ComEstimate:
        nan = np.full(2, np.nan)
        return ComEstimate(stamp_ns, nan, nan.copy(), nan.copy(), False, status, self.lag)
