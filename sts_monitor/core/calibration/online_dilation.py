"""Basins that match what the online monitor sees: per-set dilation from the calibration replay.

The basins are fitted on offline states (2 Hz zero-phase filter, Appendix B segmentation of the
whole trial), but the monitor checks causal online states: a low-lag CoM estimate with its noise,
the %STS of an online T̂ that is still converging, the reduced live form of each set. A
calibration success that stays inside its basin offline can leave it online, and every such exit
is a false DANGER. So the calibration session is replayed through the monitor itself, and each
set ``k`` of the basin is dilated about its centre by the factor ``s_k`` that keeps the online
states of the calibration successes inside:

* per successful trial and set, the largest *debounced* gauge: a DANGER needs the margin below
  zero for ``enter`` consecutive samples, so the gauge that matters is the running minimum over
  ``enter`` samples;
* ``s_k`` is the ``quantile`` (default: the largest) of those over the successes, spread over the
  neighbouring ``spread`` sets on each side (a trial visits a set for only a few samples, so
  without the spread a set between two visited ones would keep its tight size), times
  ``1 + margin``, never below 1 and at most ``cap``.

A dilated set ``c + s G [-1, 1]^p`` has gauge ``beta / s``; the monitor divides the live gauge of
set ``k`` by ``s_k``. Only successes set the factors, so a failure is caught as before unless its
states lie where some success's online states were. How much this trades catches for false
alarms is measured on held-out sessions (issue 18), not here.

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, eq. (2.16) (gauge), §2.5.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True)
class JudgedTrial:
    """What the monitor judged while one calibration trial was rising.

    Attributes
    ----------
    steps : (n,) int array
        Basin set of each judged sample (``BalanceState.basin_step``), in sample order.
    gauges : (n,) float array
        Live gauge ``beta`` of each sample (NaN where none).
    success : bool
        Ground truth of the trial.
    """

    steps: IntArray
    gauges: FloatArray
    success: bool


def debounced(gauges: FloatArray, enter: int) -> FloatArray:
    """Running minimum over ``enter`` consecutive samples (NaN counts as inside)."""
    g = np.nan_to_num(np.asarray(gauges, dtype=float), nan=0.0)
    if enter <= 1 or g.size == 0:
        return g
    if g.size < enter:
        return np.full(g.size, g.min())
    win = np.lib.stride_tricks.sliding_window_view(g, enter).min(axis=1)
    return np.concatenate([np.full(enter - 1, win[0]), win])


def dilation_factors(trials: Sequence[JudgedTrial], n_sets: int, enter: int = 3, quantile: float = 1.0,
                     spread: int = 4, margin: float = 0.05, cap: float = 4.0) -> FloatArray:
    """Per-set dilation ``s`` (n_sets,) >= 1 from the successes' online gauges (module docstring)."""
    per_trial = []
    for tr in trials:
        if not tr.success or tr.steps.size == 0:
            continue
        d = debounced(tr.gauges, enter)
        m = np.full(n_sets, np.nan)
        ok = (tr.steps >= 0) & (tr.steps < n_sets)
        for k, g in zip(tr.steps[ok], d[ok]):
            if not g <= m[k]:  # NaN or smaller
                m[k] = g
        per_trial.append(m)
    s = np.ones(n_sets)
    if not per_trial:
        return s
    M = np.stack(per_trial)
    seen = np.isfinite(M)
    q = np.ones(n_sets)
    for k in range(n_sets):
        col = M[seen[:, k], k]
        if col.size:
            q[k] = float(np.quantile(col, quantile))
    spread_q = np.array([q[max(0, k - spread):k + spread + 1].max() for k in range(n_sets)])
    return np.clip(np.maximum(spread_q * (1.0 + margin), 1.0), 1.0, cap)
