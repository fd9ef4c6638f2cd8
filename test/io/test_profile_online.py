"""The optional online calibration of a strategy in the profile file, and the monitor using it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sts_monitor.core.live.monitor import BalanceMonitor, MonitorConfig
from sts_monitor.core.profile import OnlineCalibration
from sts_monitor.io.profile import ProfileError, load_profile, save_profile
from live_trials import ORIGIN, make_profile, make_trial

NS = 1_000_000_000


def _with_dilation(d: np.ndarray):
    prof = make_profile()
    sp = prof.strategies["N"]
    return replace(prof, strategies={**prof.strategies, "N": replace(sp, online=OnlineCalibration(d))})


def test_round_trip_and_older_files(tmp_path) -> None:
    n = make_profile().strategies["N"].basins["inputbounds"].n_sets
    d = np.linspace(1.0, 2.0, n)
    back = load_profile(save_profile(_with_dilation(d), tmp_path / "S99.npz"))
    assert back.strategies["N"].online is not None
    assert back.strategies["N"].online.dilation.tolist() == d.tolist()
    assert back.strategies["N"].online.controller == "inputbounds"
    plain = load_profile(save_profile(make_profile(), tmp_path / "S98.npz"))
    assert plain.strategies["N"].online is None


def test_bad_dilation_is_refused_by_name(tmp_path) -> None:
    n = make_profile().strategies["N"].basins["inputbounds"].n_sets
    with pytest.raises(ProfileError, match="shape"):
        save_profile(_with_dilation(np.ones(n - 1)), tmp_path / "a.npz")
    with pytest.raises(ProfileError, match=">= 1"):
        save_profile(_with_dilation(np.full(n, 0.5)), tmp_path / "b.npz")


def test_monitor_divides_the_gauge_by_the_dilation() -> None:
    n = make_profile().strategies["N"].basins["inputbounds"].n_sets
    tr = make_trial(1.0)
    ox, oy = ORIGIN

    def gauges(prof, cfg):
        mon = BalanceMonitor(prof, "N", cfg)
        out = []
        for i in range(len(tr.t)):
            o = mon.on_com(5 * NS + int(round(tr.t[i] * NS)), tr.pos[i] + [ox, oy], tr.vel[i], tr.acc[i], True, 0.0)
            if o.state.phase == 1:
                out.append((o.state.basin_step, o.state.basin_gauge))
        return out

    plain = gauges(make_profile(), MonitorConfig())
    d = np.linspace(1.0, 3.0, n)
    dil = gauges(_with_dilation(d), MonitorConfig(online_calibration=True))
    off = gauges(_with_dilation(d), MonitorConfig())  # the default ignores it (issue 18: opt-in)
    assert len(plain) == len(dil) > 100 and off == plain
    for (k, g0), (k1, g1) in zip(plain, dil):
        assert k == k1 and g1 == pytest.approx(g0 / d[k], rel=1e-12)


def test_dilation_share_before_and_after_a_pull() -> None:
    """dilation_scale a dilates set k by 1 + a (d_k - 1) until a pull is seen in the rise,
    dilation_scale_after_pull from then on (the samples after the cable force rose)."""
    n = make_profile().strategies["N"].basins["inputbounds"].n_sets
    tr = make_trial(1.0, push=2.0, push_at=0.5)
    assert tr.push_time is not None
    ox, oy = ORIGIN
    d = np.linspace(1.0, 3.0, n)

    def gauges(prof, cfg):
        mon = BalanceMonitor(prof, "N", cfg)
        out = []
        for i in range(len(tr.t)):
            ns = 5 * NS + int(round(tr.t[i] * NS))
            pulling = tr.push_time <= tr.t[i] <= tr.push_time + 0.25
            mon.on_cable_force(ns, 80.0 if pulling else 0.0)
            o = mon.on_com(ns, tr.pos[i] + [ox, oy], tr.vel[i], tr.acc[i], True, 0.0)
            if o.state.phase == 1:
                out.append((tr.t[i], o.state.basin_step, o.state.basin_gauge))
        return out

    plain = gauges(make_profile(), MonitorConfig())
    mixed = gauges(_with_dilation(d), MonitorConfig(online_calibration=True, dilation_scale=0.5,
                                                    dilation_scale_after_pull=0.0))
    assert len(plain) == len(mixed) > 100
    before = after = 0
    for (t, k, g0), (_, k1, g1) in zip(plain, mixed):
        assert k == k1
        if t < tr.push_time:
            assert g1 == pytest.approx(g0 / (1.0 + 0.5 * (d[k] - 1.0)), rel=1e-12)
            before += 1
        elif t > tr.push_time + 0.2:  # seen at the segmentation copy's time (0.12 s later) + side delay
            assert g1 == pytest.approx(g0, rel=1e-12)
            after += 1
    assert before > 20 and after > 20


def test_the_load_message_says_which_basins_judge() -> None:
    """A lab reads in the node's log and /diagnostics whether its profile's online calibration is
    used; a profile without one still loads and is judged with the plain basins, said so."""
    n = make_profile().strategies["N"].basins["inputbounds"].n_sets
    on = MonitorConfig(online_calibration=True)
    msg = BalanceMonitor(make_profile(), "N", on).load_profile(make_profile(), "N")
    assert "undilated" in msg and "fit --online" in msg
    msg = BalanceMonitor(make_profile(), "N", on).load_profile(_with_dilation(np.linspace(1.0, 2.0, n)), "N")
    assert "dilated by the profile's online calibration" in msg and "undilated" not in msg
    msg = BalanceMonitor(make_profile(), "N", MonitorConfig()).load_profile(_with_dilation(np.ones(n)), "N")
    assert "online_calibration is off" in msg
