"""The segmentation's smoothed copy of the CoM stream and the monitor judging the newest state."""

from __future__ import annotations

import pytest

from sts_monitor.core.live.monitor import BalanceMonitor, MonitorConfig
from sts_monitor.core.live.segmentation_stream import RATE_PROBE_SAMPLES, SegmentationStream
from sts_monitor.core.segmentation.online import EventKind, Phase
from live_trials import ORIGIN, make_profile, make_trial, true_duration

NS = 1_000_000_000
T0 = 5 * NS


def test_passthrough_when_the_input_is_already_as_late() -> None:
    s = SegmentationStream(0.12, 0.12)
    assert s.passthrough
    out = s.update(T0, (0.1, 0.2), (0.3, 0.4), (0.5, 0.6))
    assert out.valid and out.stamp_ns == T0 and out.acceleration == (0.5, 0.6)


@pytest.mark.parametrize("rate", [480.0, 120.0, 100.0])
def test_smoothed_copy_is_late_by_the_rest_of_the_lag_and_exact_for_a_parabola(rate: float) -> None:
    s = SegmentationStream(0.12, 0.03)
    n_lag = int(round(0.09 * rate))
    outs = []
    for i in range(int(0.6 * rate)):
        t = i / rate
        p = (0.1 + 0.2 * t - 0.4 * t * t, 0.5 + 0.05 * t)
        outs.append((t, s.update(T0 + int(round(t * NS)), p, (0.0, 0.0), (0.0, 0.0))))
    assert not any(o.valid for _, o in outs[:RATE_PROBE_SAMPLES + 1])  # the rate probe, then the window
    assert s.lag_s == pytest.approx(n_lag / rate)
    t, last = outs[-1]
    assert last.valid
    te = t - s.lag_s
    assert last.stamp_ns == T0 + int(round(t * NS)) - int(round(s.lag_s * NS))
    assert last.position == pytest.approx((0.1 + 0.2 * te - 0.4 * te * te, 0.5 + 0.05 * te), abs=1e-7)
    assert last.velocity == pytest.approx((0.2 - 0.8 * te, 0.05), abs=1e-7)
    assert last.acceleration == pytest.approx((-0.8, 0.0), abs=1e-4)


def _run(mon: BalanceMonitor, trial, lag: float = 0.0):
    ox, oy = ORIGIN
    outs = []
    for i in range(len(trial.t)):
        ns = T0 + int(round(trial.t[i] * NS))
        f = 80.0 if trial.push_time is not None and trial.push_time <= trial.t[i] <= trial.push_time + 0.25 else 0.0
        mon.on_cable_force(ns, f)
        outs.append(mon.on_com(ns, trial.pos[i] + [ox, oy], trial.vel[i], trial.acc[i], True, lag, "S99", "world"))
    return outs


def test_monitor_judges_the_newest_state_with_the_segmentation_of_the_smooth_copy() -> None:
    prof = make_profile()
    mon = BalanceMonitor(prof, "N", MonitorConfig())  # default: segmentation smoothed to 0.12 s
    tr = make_trial(1.0)
    outs = _run(mon, tr)
    rising = [o.state for o in outs if o.state.phase == Phase.RISING]
    assert rising and max(s.basin_gauge for s in rising) < 1.0
    onset = next(e for o in outs for e in o.events if e.kind == EventKind.ONSET)
    # the ONSET is found on the copy (0.12 s late) but back-dated to where a_x crossed its threshold
    first_rising = next(o for o in outs if o.state.phase == Phase.RISING)
    assert first_rising.state.stamp_ns - onset.stamp_ns > 0.1 * NS
    # the judged %STS is that of the sample's own stamp: it runs 0.12 s (of T) ahead of the copy's
    T_true = true_duration(1.0)
    start = T0 + tr.rise_start * NS
    for s in rising[len(rising) // 2:]:
        now = (s.stamp_ns - start) / NS / T_true
        assert abs(s.percent_sts - now) < 0.035 < abs(s.percent_sts - (now - 0.12 / T_true))
    # the normalised state is the newest one: T_hat times the velocity given with that stamp
    i = next(k for k, o in enumerate(outs) if o.state is rising[-1])
    assert rising[-1].normalized_state[1] == pytest.approx(rising[-1].duration_estimate * tr.vel[i, 0])
    kinds = [e.kind for o in outs for e in o.events]
    assert kinds[:3] == [EventKind.ONSET, EventKind.SEAT_OFF, EventKind.STANDING]


def test_duration_freezes_once_the_segmentation_has_seen_the_pull() -> None:
    prof = make_profile()
    mon = BalanceMonitor(prof, "N", MonitorConfig())
    tr = make_trial(1.0, push=8.0, push_at=0.45)
    outs = _run(mon, tr)
    pert = [e for o in outs for e in o.events if e.kind == EventKind.PERTURBATION_ONSET]
    assert len(pert) == 1 and pert[0].stamp_ns == pytest.approx(T0 + tr.push_time * NS, abs=3e6)
    late = pert[0].stamp_ns + int((0.12 + 0.02 + 0.01) * NS)
    after = [o.state for o in outs if o.state.stamp_ns > late and o.state.phase == Phase.RISING]
    assert after and len({s.duration_estimate for s in after}) == 1
