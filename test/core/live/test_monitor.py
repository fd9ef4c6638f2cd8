"""Hand-checked cases of the online CoM estimator, segmenter, risk hysteresis and monitor core."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sts_monitor.core.body.whole_body_com import body_com, segment_table
from sts_monitor.core.live.monitor import BalanceMonitor, MonitorConfig
from sts_monitor.core.body.online_com import OnlineComEstimator, SampleStatus, SegmentModel, savgol_endpoint_weights
from sts_monitor.core.live.risk import RiskAssessor, lead_time
from sts_monitor.core.vocabulary import EventKind, Failure, Phase, RiskLevel
from live_trials import ORIGIN, make_profile, make_trial, true_duration

NS = 1_000_000_000
T0 = 5 * NS
#: These cases feed the true CoM at lag 0; without the segmentation copy (issue 18: smoothed to 0.12 s
#: for noisy low-lag estimates) onset, T_hat and freeze are those of the exact stream.
EXACT = MonitorConfig(segmentation_lag_s=0.0)


def test_savgol_weights_reproduce_a_quadratic_at_the_stated_lag() -> None:
    dt = 1 / 480
    w = savgol_endpoint_weights(48, 12, dt)
    t = (np.arange(48) - 47) * dt
    y = 0.3 + 1.5 * t - 4.0 * t * t
    te = -12 * dt
    pos, vel, acc = w @ y
    assert pos == pytest.approx(0.3 + 1.5 * te - 4.0 * te * te, abs=1e-12)
    assert vel == pytest.approx(1.5 - 8.0 * te, abs=1e-9)
    assert acc == pytest.approx(-8.0, abs=1e-6)


def test_segment_model_equals_the_calibration_body_com() -> None:
    table = segment_table("holmes3", "deleva", "F")
    model = SegmentModel.for_subject("F")
    rng = np.random.default_rng(1)
    pts = {m: rng.normal(size=2) for m in table.markers}
    ref = body_com({m: p[None, :] for m, p in pts.items()}, table)[0]
    assert np.allclose(model.com(pts), ref, atol=1e-14)
    assert model.coefficients.sum() == pytest.approx(1.0)


def _frames(model: SegmentModel, n: int, rate: float = 480.0):
    """Markers whose CoM follows a quadratic: all markers = CoM + offsets with zero weighted sum."""
    offs = {m: np.array([0.1 * i, 0.2 * i]) for i, m in enumerate(model.markers)}
    corr = sum(c * offs[m] for m, c in zip(model.markers, model.coefficients))
    for i in range(n):
        t = i / rate
        com = np.array([0.1 + 0.5 * t + 0.25 * t * t, 0.8 + 0.2 * t])
        yield T0 + int(round(t * NS)), {m: com + offs[m] - corr for m in model.markers}, com


def test_online_com_lag_gap_bridging_and_long_gaps() -> None:
    model = SegmentModel.for_subject("M")
    est = OnlineComEstimator(model, rate_hz=480.0, window_s=0.1, lag_s=0.025, max_gap_s=0.1)
    outs = []
    for i, (ns, mk, _com) in enumerate(_frames(model, 400)):
        if 200 <= i < 220:  # knee hidden for ~40 ms: bridged
            mk = dict(mk)
            mk["knee"] = None
        if 300 <= i < 360:  # hip hidden for 125 ms: too long
            mk = dict(mk)
            mk["hip"] = None
        outs.append(est.update_markers(ns, mk))
    assert not outs[10].valid and outs[10].status is SampleStatus.WARMING_UP
    ok = outs[150]
    t_lag = 150 / 480 - est.lag
    assert ok.valid and ok.lag == pytest.approx(12 / 480)
    assert ok.position[0] == pytest.approx(0.1 + 0.5 * t_lag + 0.25 * t_lag**2, abs=1e-9)
    assert ok.velocity[0] == pytest.approx(0.5 + 0.5 * t_lag, abs=1e-7)
    assert ok.acceleration[0] == pytest.approx(0.5, abs=1e-4)
    assert all(o.valid for o in outs[200:220]) and outs[205].status is SampleStatus.BRIDGED
    assert any(not o.valid and o.status is SampleStatus.DROPPED_DATA for o in outs[300:360])
    assert not outs[365].valid  # window restarting after the long gap: never a silent OK


def test_online_com_stamps_duplicates_and_restart() -> None:
    est = OnlineComEstimator(None, rate_hz=100.0, window_s=0.05, lag_s=0.0)
    for i in range(10):
        est.update_com(T0 + i * 10_000_000, np.array([0.0, float(i)]))
    assert est.update_com(T0 + 9 * 10_000_000, np.array([0.0, 9.0])).status is SampleStatus.DROPPED_STAMP
    assert est.update_com(T0 + 8 * 10_000_000, np.array([0.0, 8.0])).status is SampleStatus.DROPPED_STAMP
    assert est.update_com(T0 + 10 * 10_000_000, np.array([np.nan, 1.0])).status is SampleStatus.DROPPED_DATA
    # one stray stamp, ahead or back by more than restart_jump_s, is dropped and the stream goes on
    assert est.update_com(T0 + 100 * NS, np.array([0.0, 1.0])).status is SampleStatus.DROPPED_STAMP
    assert est.update_com(T0 - 3 * NS, np.array([0.0, 1.0])).status is SampleStatus.DROPPED_STAMP
    assert est.update_com(T0 + 11 * 10_000_000, np.array([0.0, 11.0])).status is not SampleStatus.DROPPED_STAMP
    # five samples that follow one another well behind the clock: a restarted stream
    back = [est.update_com(T0 - 3 * NS + i * 10_000_000, np.array([0.0, 0.0])) for i in range(5)]
    assert [r.status for r in back[:4]] == [SampleStatus.DROPPED_STAMP] * 4
    assert back[4].status is SampleStatus.RESTARTED and not back[4].valid


def run(mon: BalanceMonitor, trial, cable: bool = True, subject: str = "S99", frame: str = "world",
        cable_first: bool = True, t0: int = T0):
    outs = []
    ox, oy = ORIGIN
    for i in range(len(trial.t)):
        ns = t0 + int(round(trial.t[i] * NS))
        f = 0.0
        if trial.push_time is not None and trial.push_time <= trial.t[i] <= trial.push_time + 0.25:
            f = 80.0
        if cable and cable_first:
            mon.on_cable_force(ns, f)
        outs.append(mon.on_com(ns, trial.pos[i] + [ox, oy], trial.vel[i], trial.acc[i], True, 0.0, subject, frame))
        if cable and not cable_first:
            mon.on_cable_force(ns, f)
    return outs


@pytest.mark.parametrize("scale", [0.85, 1.0, 1.2])
def test_duration_estimate_converges_and_nominal_stays_inside(scale: float) -> None:
    prof = make_profile()
    outs = run(BalanceMonitor(prof, "N", EXACT), make_trial(scale))
    rising = [o.state for o in outs if o.state.phase == Phase.RISING]
    T_true = true_duration(scale)
    errs = [abs(s.duration_estimate - T_true) / T_true for s in rising]
    late = [e for s, e in zip(rising, errs) if s.percent_sts > 0.5]
    assert max(late) < 0.02, max(late)
    assert errs[5] > 0.9 * min(errs[5], abs(prof.strategies["N"].T_nom - T_true) / T_true)  # starts from T_nom
    assert max(s.basin_gauge for s in rising) < 1.0
    kinds = [e.kind for o in outs for e in o.events]
    assert kinds[:3] == [EventKind.ONSET, EventKind.SEAT_OFF, EventKind.STANDING]
    # UNKNOWN until the subject has been seen seated and still for seen_seated_s (0.1 s), then OK throughout
    seen = int(0.1 * 480)
    assert all(o.state.risk_level == RiskLevel.UNKNOWN for o in outs[:seen])
    assert all(o.state.risk_level == RiskLevel.OK for o in outs[seen + 1:])


def test_duration_freezes_at_the_perturbation_and_exit_direction() -> None:
    prof = make_profile()
    for push, mode in ((8.0, Failure.STEP), (-8.0, Failure.SIT)):
        tr = make_trial(1.0, push=push, push_at=0.45)
        outs = run(BalanceMonitor(prof, "N", EXACT), tr)
        pert = [e for o in outs for e in o.events if e.kind == EventKind.PERTURBATION_ONSET]
        assert len(pert) == 1 and pert[0].stamp_ns == pytest.approx(T0 + tr.push_time * NS, abs=3e6)
        after = [o.state for o in outs if o.state.stamp_ns > pert[0].stamp_ns + 0.05 * NS and o.state.phase == 1]
        assert len({s.duration_estimate for s in after}) == 1  # frozen
        alerts = [o.alert for o in outs if o.alert is not None]
        danger = [a for a in alerts if a.level == RiskLevel.DANGER]
        assert danger and danger[0].predicted_failure == mode
        assert danger[0].stamp_ns > pert[0].stamp_ns


def test_monitor_is_deterministic_and_independent_of_side_channel_arrival_order() -> None:
    prof = make_profile()
    tr = make_trial(1.1, push=8.0)
    a = run(BalanceMonitor(prof, "N"), tr, cable_first=True)
    b = run(BalanceMonitor(prof, "N"), tr, cable_first=False)
    assert [o.state for o in a] == [o.state for o in b] or all(
        _same(x.state, y.state) for x, y in zip(a, b))
    assert [o.alert for o in a] == [o.alert for o in b]
    assert [o.events for o in a] == [o.events for o in b]


def _same(x, y) -> bool:
    for f in x._fields:
        u, v = getattr(x, f), getattr(y, f)
        if isinstance(u, float) and math.isnan(u) and math.isnan(v):
            continue
        if isinstance(u, tuple):
            if not all((p == q) or (math.isnan(p) and math.isnan(q)) for p, q in zip(u, v)):
                return False
            continue
        if u != v:
            return False
    return True


def test_monitor_reports_unknown_where_it_cannot_judge() -> None:
    prof = make_profile()
    tr = make_trial(1.0)
    mon = BalanceMonitor(None, "N")
    assert run(mon, tr)[100].state.risk_level == RiskLevel.UNKNOWN
    assert mon.counters["no_profile"] > 0
    mon = BalanceMonitor(prof, "N")
    outs = run(mon, tr, subject="S01")
    assert all(o.state.risk_level == RiskLevel.UNKNOWN and o.state.phase == Phase.UNKNOWN for o in outs)
    assert mon.counters["subject_mismatch"] == len(outs)
    mon = BalanceMonitor(prof, "N")
    outs = run(mon, tr, frame="camera")
    assert all(o.state.risk_level == RiskLevel.UNKNOWN for o in outs) and mon.counters["wrong_frame"] == len(outs)
    mon = BalanceMonitor(prof, "N")
    out = mon.on_com(T0, np.array([np.nan, 1.0]), np.zeros(2), np.zeros(2), True, 0.0, "S99", "world")
    assert out.state.risk_level == RiskLevel.UNKNOWN and mon.counters["non_finite"] == 1
    out = mon.on_com(T0 + 1, np.array([0.3, 0.8]), np.zeros(2), np.array([np.inf, 0.0]), True, 0.0, "S99", "world")
    assert out.state.risk_level == RiskLevel.UNKNOWN
    assert mon.on_com(T0 + 1, np.array([0.3, 0.8]), np.zeros(2), np.zeros(2)).state is None  # duplicate
    assert mon.counters["dropped_stamp"] == 1


def test_time_jumping_back_restarts_the_stream() -> None:
    prof = make_profile()
    tr = make_trial(1.0, push=8.0)
    mon = BalanceMonitor(prof, "N")
    first = run(mon, tr)
    again = run(mon, tr)  # the same bag played again: stamps jump back by the whole trial
    assert mon.counters["restarts"] == 1
    def strip(outs):
        return [(a.stamp_ns, a.level, a.previous_level, a.predicted_failure, a.reason)
                for o in outs if (a := o.alert) is not None]
    # the replay restarts after restart_confirm (5) samples that follow one another behind the clock:
    # the first 4 are dropped, the restart is published as an alert to UNKNOWN, and the judgement
    # comes back only once the subject is seen seated (seen_seated_s after the restart), then the
    # same alerts as the first play
    assert mon.counters["stamp_jump"] == 4
    a0 = strip(again)[0]
    assert a0[1] == RiskLevel.UNKNOWN and a0[2] == RiskLevel.OK  # the restart is alerted (it was standing, OK)
    assert strip(again)[1][4] == "seated" and strip(again)[1][0] > strip(first)[0][0]
    assert strip(first)[1:] == strip(again)[2:] and len(strip(first)) >= 3


def test_risk_hysteresis_does_not_chatter() -> None:
    risk = RiskAssessor()
    rng = np.random.default_rng(0)
    levels = []
    risk.update(0.5, Failure.NONE, None, 0.3, 0)
    for i, m in enumerate(0.0 + 0.02 * rng.standard_normal(2000), start=1):  # noisy margin around the exit threshold
        levels.append(risk.update(float(m), Failure.STEP, None, 0.5, i * 2_083_333))
    changes = sum(o.changed for o in levels)
    assert levels[-1].level == RiskLevel.DANGER and changes <= 3


def test_lead_time_kinematics() -> None:
    # CoM 0.1 m behind the toe moving forward at 0.5 m/s: 0.2 s
    assert lead_time(Failure.STEP, np.array([-0.1, 0.9]), np.array([0.5, 0.0]), np.zeros(2)) == pytest.approx(0.2)
    # v_x already negative, v_y = 0.2 m/s decelerating at 1 m/s^2: 0.2 s
    assert lead_time(Failure.SIT, np.zeros(2), np.array([-0.1, 0.2]), np.array([0.0, -1.0])) == pytest.approx(0.2)
    assert math.isnan(lead_time(Failure.STEP, np.array([-0.1, 0.9]), np.array([-0.5, 0.0]), np.zeros(2)))


def test_halfspace_gauge_in_the_monitor_equals_the_lp_on_published_basins() -> None:
    from conftest import ROOT

    path = ROOT.parent / "shared" / "reference" / "sts_sb" / "naive_basins.npz"
    if not path.is_file():
        pytest.skip(f"shared reference data absent ({path})")
    from sts_monitor.core.basin.stability_basin import StabilityBasin
    from sts_monitor.core.basin.zonotope import Zonotope

    z = np.load(path)
    c, g = z["S01_N_centers"], z["S01_N_generators"]
    prof = make_profile()
    sp = prof.strategies["N"]
    prof = dataclasses.replace(prof, strategies={"N": dataclasses.replace(
        sp, basins={"inputbounds": StabilityBasin(np.linspace(0, 1, 201), c, g, "time_point")})})
    mon = BalanceMonitor(prof, "N")  # the basin form the monitor judges with
    basin = mon._basin
    assert basin is not None
    rng = np.random.default_rng(3)
    for k in (0, 57, 199):
        pts = c[k] + (g[k] @ rng.uniform(-1.6, 1.6, size=(4, 6))).T
        lp = Zonotope(c[k], g[k]).gauge_lp(pts)
        assert basin.step_at((k + 0.5) / 200) == k
        assert np.allclose([basin.gauge_at_step(k, p) for p in pts], lp, rtol=1e-6, atol=1e-9)


def test_prepare_all_readies_every_strategy_so_a_switch_needs_no_preparation() -> None:
    # a node prepares every strategy at configure: a switch in the middle of a session must not
    # rebuild a basin (seconds per strategy for a real profile, a stall of the live stream)
    n, mt = make_profile(strategy="N"), make_profile(strategy="MT")
    qs = dataclasses.replace(make_profile(strategy="QS").strategies["QS"], basins={})  # no Input Bounds basin
    prof = dataclasses.replace(n, strategies={"N": n.strategies["N"], "MT": mt.strategies["MT"], "QS": qs})
    m = BalanceMonitor(prof, "N")
    problems = m.prepare_all()
    assert len(problems) == 1 and problems[0].startswith("strategy QS:") and "inputbounds" in problems[0]
    calls: list[str] = []
    m._prepared = _Spy(m._prepared, calls)  # any preparation after this is a miss of the cache
    ready = m.prepared("MT")
    m.set_strategy("MT")
    assert m.strategy == "MT" and m.prepared("MT") is ready and calls == []
    with pytest.raises(Exception, match="inputbounds"):
        m.set_strategy("QS")  # refused with the reason prepare_all gave
    assert m.strategy == "MT"


class _Spy(dict):
    """The monitor's preparation cache, recording every store into it."""

    def __init__(self, data: dict, calls: list[str]) -> None:
        super().__init__(data)
        self.calls = calls

    def __setitem__(self, key, value) -> None:
        self.calls.append(str(key))
        super().__setitem__(key, value)
