"""The smooth, later copy of the CoM stream that the online segmentation runs on.

The monitor judges the newest state it is given (a low-lag estimate, :mod:`sts_monitor.core.body.
online_com` at ~30 ms), but the segmentation thresholds the horizontal acceleration (the onset at
20 % of the nominal peak, Holmes 2020 Appendix B step 2(d)), which a low-lag estimate cannot
give with marker noise: its acceleration noise is several m/s². So the segmentation gets its own
copy of the stream, smoothed by a centred quadratic fit over ``2 (lag_total - input_lag)`` of the
received positions; position, velocity and acceleration then share the stated lag ``lag_total``
(0.12 s by default, the lag the segmentation had before, so its thresholds keep their meaning).
The judged state and the segmentation then refer to two times: the judgement uses the newest
state with the onset and T̂ that the segmentation has found up to ``lag_total`` ago.

The sample period is not configured: it is the median stamp step of the first samples (the
monitor also runs on 100-480 Hz recordings), fixed for the stream until :meth:`reset`.

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, Appendix B.
Savitzky A., Golay M. J. E. (1964), Anal. Chem. 36(8):1627-1639.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sts_monitor.core.body.online_com import ComEstimate, OnlineComEstimator

RATE_PROBE_SAMPLES = 8
"""Stamp steps whose median fixes the sample period of the stream."""


@dataclass(frozen=True)
class StreamSample:
    """One sample of the segmentation stream (core coordinates), valid or not."""

    stamp_ns: int
    position: tuple[float, float]
    velocity: tuple[float, float]
    acceleration: tuple[float, float]
    valid: bool


class SegmentationStream:
    """Centred smoothing of a received CoM stream to a total lag (module docstring).

    Parameters
    ----------
    lag_total_s : float
        Lag of the segmentation stream behind the capture [s].
    input_lag_s : float
        Stated lag of the received stream (``ComState.filter_lag``) [s]; when it is already
        ``lag_total_s`` or more, samples pass through unchanged.
    max_gap_s : float
        Longest stamp gap that is bridged [s].
    """

    def __init__(self, lag_total_s: float, input_lag_s: float, max_gap_s: float = 0.1) -> None:
        self.lag_total_s = float(lag_total_s)
        self.input_lag_s = float(input_lag_s)
        self.extra_lag_s = max(0.0, self.lag_total_s - self.input_lag_s)
        self.max_gap_s = float(max_gap_s)
        self.reset()

    @property
    def passthrough(self) -> bool:
        """True when the received stream is used as it is."""
        return self.extra_lag_s < 1e-4

    @property
    def lag_s(self) -> float:
        """Lag added to the received stream [s] (0 until the sample period is known)."""
        return 0.0 if self._est is None else self._est.lag

    def reset(self) -> None:
        """Forget the stream (and its sample period)."""
        self._est: OnlineComEstimator | None = None
        self._probe: list[int] = []

    def _start(self) -> None:
        steps = np.diff(np.asarray(self._probe, dtype=np.int64))
        dt = float(np.median(steps)) * 1e-9
        rate = 1.0 / dt
        n_lag = max(1, int(round(self.extra_lag_s * rate)))
        self._est = OnlineComEstimator(None, rate, (2 * n_lag + 1) / rate, n_lag / rate, self.max_gap_s,
                                       restart_jump_s=1e9)

    def update(self, stamp_ns: int, position: tuple[float, float], velocity: tuple[float, float],
               acceleration: tuple[float, float]) -> StreamSample:
        """Feed one valid received sample (the state of ``stamp_ns``); returns the segmentation
        sample of ``stamp_ns - lag_s`` (invalid while the window fills)."""
        if self.passthrough:
            return StreamSample(stamp_ns, position, velocity, acceleration, True)
        if self._est is None:
            self._probe.append(int(stamp_ns))
            if len(self._probe) <= RATE_PROBE_SAMPLES:
                return StreamSample(stamp_ns, position, velocity, acceleration, False)
            self._start()
        assert self._est is not None
        e: ComEstimate = self._est.update_com(int(stamp_ns), np.array(position, dtype=float))
        out_ns = int(stamp_ns) - int(round(self._est.lag * 1e9))
        if not e.valid:
            return StreamSample(out_ns, position, velocity, acceleration, False)
        return StreamSample(out_ns, (float(e.position[0]), float(e.position[1])),
                            (float(e.velocity[0]), float(e.velocity[1])),
                            (float(e.acceleration[0]), float(e.acceleration[1])), True)
