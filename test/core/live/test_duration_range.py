"""Judging over the plausible T-hat range (core/live/duration_range.py) on hand-checked cases."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sts_monitor.core.basin.stability_basin import LiveBasin
from sts_monitor.core.live.duration_range import least_gauge_over_durations
from sts_monitor.core.live.monitor import BalanceMonitor, MonitorConfig
from sts_monitor.core.vocabulary import Phase
from live_trials import ORIGIN, make_profile, make_trial

NS = 1_000_000_000


def _ramp_basin() -> LiveBasin:
    """Unit boxes whose centre in T v_x rises with %STS: c_1(t) = 2 t (sets at their step midpoints)."""
    mid = (np.arange(200) + 0.5) / 200
    centers = np.zeros((200, 4))
    centers[:, 1] = 2.0 * mid
    normals = np.repeat(np.eye(4)[None], 200, axis=0)
    return LiveBasin(np.linspace(0.0, 1.0, 201), centers, normals, np.ones((200, 4)), 1.0, "girard")


def test_least_gauge_is_the_best_of_the_three_durations() -> None:
    b = _ramp_basin()
    # tau = 0.5 s, T = 1 s, v_x = 2.2 m/s: at T the state is T v_x = 2.2 in set 100 (centre 2 x 0.5025) -> 1.195;
    # at 0.8 T: 1.76 at t = 0.625, set 125 (centre 1.255) -> 0.505; at 1.2 T: 2.64 in set 83 (centre 0.835) -> 1.805
    g = least_gauge_over_durations(b, 0.5, 1.0, (0.0, 0.0), (2.2, 0.0), 0.2)
    k = b.step_at(0.5 / 0.8)
    assert g == pytest.approx(abs(0.8 * 2.2 - 2.0 * (k + 0.5) / 200), abs=1e-12)
    assert g == pytest.approx(0.505, abs=1e-12)
    assert least_gauge_over_durations(b, 0.5, 1.0, (0.0, 0.0), (2.2, 0.0), 0.0) == pytest.approx(1.195, abs=1e-12)
    assert math.isnan(least_gauge_over_durations(b, 0.5, math.nan, (0.0, 0.0), (2.2, 0.0), 0.2))


def test_monitor_range_never_raises_the_gauge_and_lowers_it_when_that_is_wrong() -> None:
    prof = make_profile()
    tr = make_trial(1.25)  # a slow rise: T_hat starts from T_nom, 20 % short
    outs = {}
    for r in (0.0, 0.2):
        mon = BalanceMonitor(prof, "N", MonitorConfig(segmentation_lag_s=0.0, t_hat_range=r))
        outs[r] = []
        for i in range(len(tr.t)):
            ns = 5 * NS + int(round(tr.t[i] * NS))
            mon.on_cable_force(ns, 0.0)
            outs[r].append(mon.on_com(ns, tr.pos[i] + list(ORIGIN), tr.vel[i], tr.acc[i], True, 0.0, "S99", "world").state)
    pairs = [(a, b) for a, b in zip(outs[0.0], outs[0.2]) if a.phase == Phase.RISING and math.isfinite(a.basin_gauge)]
    assert pairs and all(b.basin_gauge <= a.basin_gauge + 1e-12 for a, b in pairs)
    assert any(b.basin_gauge < a.basin_gauge - 0.05 for a, b in pairs)
    # the state, %STS and T_hat published are the point estimate's
    assert all(a.percent_sts == b.percent_sts and a.duration_estimate == b.duration_estimate for a, b in pairs)
    assert dataclasses.replace(MonitorConfig(), t_hat_range=0.0) == MonitorConfig()
