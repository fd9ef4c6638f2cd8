"""Sit-stand-sit cycles in a long recording, from the height of a trunk marker.

A lab's recording often holds several rises one after another (seated rest, rise, stand, sit back
down, rest, ...). :func:`find_cycles` cuts it into one window per rise, so that each window starts
and ends in the middle of a seated rest: the window's seated part is what the offline
segmentation (Holmes et al. 2020, Appendix B) needs before the onset. A rise is a run of the
smoothed height above ``seated + fraction · (standing - seated)``, where the seated and standing
levels are the recording's low and high percentiles; a rise that gives up early (a sit) still
crosses a low ``fraction``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Cycle:
    """One window [start_s, end_s] around a rise whose height crossed the threshold at rise_s."""

    start_s: float
    end_s: float
    rise_s: float
    peak_height: float


def _smooth(t: NDArray[np.float64], x: NDArray[np.float64], window_s: float) -> NDArray[np.float64]:
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    k = max(1, int(round(window_s / dt)))
    if k <= 1:
        return x
    pad = np.pad(x, (k // 2, k - 1 - k // 2), mode="edge")
    return np.convolve(pad, np.ones(k) / k, mode="valid")


def find_cycles(t: NDArray[np.float64], height: NDArray[np.float64], fraction: float = 0.3,
                min_rise_m: float = 0.1, min_rest_s: float = 0.3, smooth_s: float = 0.1) -> list[Cycle]:
    """Windows around each rise of ``height`` [m] (hip or another trunk marker) over ``t`` [s].

    Parameters
    ----------
    fraction : float
        Threshold between the seated (5th percentile) and standing (95th) levels.
    min_rise_m : float
        A recording whose levels differ by less holds no rise (an empty list).
    min_rest_s : float
        Dips below the threshold shorter than this (a stumble while standing) do not end a rise.
    smooth_s : float
        Moving-average window applied before thresholding [s].

    Hidden samples (NaN) are bridged by linear interpolation before smoothing.
    """
    t = np.asarray(t, dtype=float)
    h = np.asarray(height, dtype=float)
    ok = np.isfinite(h)
    if ok.sum() < 3:
        return []
    h = np.interp(t, t[ok], h[ok])
    hs = _smooth(t, h, smooth_s)
    lo, hi = np.percentile(hs, [5, 95])
    if hi - lo < min_rise_m:
        return []
    above = hs > lo + fraction * (hi - lo)
    edges = np.flatnonzero(np.diff(above.astype(np.int8)))
    starts = list(edges[~above[edges]] + 1)  # rising edges
    ends = list(edges[above[edges]] + 1)  # falling edges
    if above[0]:
        starts.insert(0, 0)
    if above[-1]:
        ends.append(len(t))
    runs = [[s, e] for s, e in zip(starts, ends)]
    merged: list[list[int]] = []
    for s, e in runs:
        if merged and t[s] - t[merged[-1][1] - 1] < min_rest_s:
            merged[-1][1] = e
        else:
            merged.append([s, e])
    out: list[Cycle] = []
    for k, (s, e) in enumerate(merged):
        if s == 0:
            continue  # standing when the recording starts: no seated part before the rise
        prev_end = t[merged[k - 1][1] - 1] if k > 0 else t[0]
        nxt = t[merged[k + 1][0]] if k + 1 < len(merged) else t[-1]
        start = t[0] if k == 0 else 0.5 * (prev_end + t[s])
        end = t[-1] if k + 1 == len(merged) else 0.5 * (t[e - 1] + nxt)
        out.append(Cycle(float(start), float(end), float(t[s]), float(np.max(hs[s:e]))))
    return out
