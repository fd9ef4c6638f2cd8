"""Judging a state over the plausible range of the duration estimate T̂ instead of one point.

The online segmentation's T̂ is off by 5-12 % (median) and up to 14-31 % (p90) early in the rise
(bench/online_reach.py, T̂ error table); the state ``x = [r_x, T v_x, r_y, T v_y]`` and the %STS
``t = tau / T`` of a sample both depend on it (Holmes 2020, eq. 2.4). So the gauge of a sample is
taken as the least over the durations ``T̂ (1 - r)``, ``T̂`` and ``T̂ (1 + r)``: a state is called
outside only when it is outside for every plausible duration (each with its own %STS and set).

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, eq. (2.4), Appendix B.
"""

from __future__ import annotations

import math

import numpy as np

from sts_monitor.core.basin.stability_basin import LiveBasin
from sts_monitor.core.vocabulary import Vec2


def least_gauge_over_durations(basin: LiveBasin, tau: float, T: float, r: Vec2, v: Vec2, spread: float) -> float:
    """Least gauge of the CoM ``r`` [m] (basin frame), ``v`` [m/s] at ``tau`` [s] into the rise over
    the durations ``T (1 - spread)``, ``T``, ``T (1 + spread)`` [s]; NaN if ``T`` or ``tau`` is not finite."""
    if not (math.isfinite(T) and T > 0 and math.isfinite(tau)):
        return math.nan
    best = math.inf
    for f in (1.0 - spread, 1.0, 1.0 + spread):
        Tf = T * f
        if Tf <= 0:
            continue
        k = basin.step_at(tau / Tf)
        best = min(best, basin.gauge_at_step(k, np.array([r[0], Tf * v[0], r[1], Tf * v[1]])))
    return best
