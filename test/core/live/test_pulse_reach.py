"""Pulse reachability (core/live/pulse_reach.py) on hand-checked cases, and in the monitor."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sts_monitor.core.basin.controllers import InputBoundsController
from sts_monitor.core.basin.stability_basin import LiveBasin
from sts_monitor.core.basin.tipm import GRAVITY
from sts_monitor.core.live.monitor import BalanceMonitor, MonitorConfig
from sts_monitor.core.live.pulse_reach import PulseForecast, PulseReach, PulseTracker, StepMaps
from sts_monitor.core.vocabulary import Failure, Phase, RiskLevel
from live_trials import ORIGIN, make_profile, make_trial

NS = 1_000_000_000
H = 1.0 / 200


def free_controller(mass: float = 1.0, half_x: float = 0.0) -> InputBoundsController:
    """K = 0 and the input centred on gravity: the closed loop is a free double integrator, with
    ``half_x`` [N] of admissible horizontal input either way."""
    b = np.zeros((201, 2))
    b[:, 1] = mass * GRAVITY
    half = np.zeros((201, 2))
    half[:, 0] = half_x
    return InputBoundsController(np.zeros((201, 2, 4)), b - half, b + half, mass)


def box_basin(half: tuple[float, float, float, float], center: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)) -> LiveBasin:
    hw = np.asarray(half, dtype=float)
    normals = np.repeat(np.diag(1.0 / hw)[None], 200, axis=0)
    return LiveBasin(np.linspace(0.0, 1.0, 201), np.repeat(np.asarray(center, float)[None], 200, axis=0),
                     normals, np.repeat(hw[None], 200, axis=0), 1.0, "girard")


def test_step_maps_of_a_free_double_integrator() -> None:
    maps = StepMaps.from_controller(free_controller())
    phi = np.eye(4)
    phi[0, 1] = phi[2, 3] = H
    gamma = np.diag([H, H, H, H])
    gamma[0, 1] = gamma[2, 3] = H * H / 2
    assert np.allclose(maps.phi[0], phi, atol=1e-15) and np.allclose(maps.phi[199], phi, atol=1e-15)
    assert np.allclose(maps.gamma[57], gamma, atol=1e-15)
    assert np.allclose(maps.w, 0.0, atol=1e-12)  # gravity cancelled by the centred input


def _quiet_pulse(end_s: float) -> PulseForecast:
    """A pulse with no force, ending at ``end_s`` [s]."""
    return PulseForecast(int(round((end_s - 0.25) * NS)), 0.0)


def test_drift_of_a_free_state_to_the_end_of_the_pulse() -> None:
    # x at t = 0.5 of a 1 s rise, pulse over at 0.6 s: 0.1 of normalised time of free motion
    reach = PulseReach(StepMaps.from_controller(free_controller()), box_basin((0.5, 1.0, 1.0, 1.0)))
    x = np.array([0.1, 0.5, 0.8, 0.2])
    r = reach.judge(x, 0.5, 0.0, 1.0, _quiet_pulse(0.6))
    assert np.allclose(r.end_state, [0.15, 0.5, 0.82, 0.2], atol=1e-12)
    assert r.end_set == 119
    assert r.margin == pytest.approx(1.0 - 0.82, abs=1e-12)  # the r_y facet: 0.82 / 1
    # the same with a 2 s rise: 0.05 of normalised time, the velocities are T v
    r2 = reach.judge(x, 0.5, 0.0, 2.0, PulseForecast(int(0.85 * NS), 0.0))
    assert np.allclose(r2.end_state, [0.125, 0.5, 0.81, 0.2], atol=1e-12)
    # the dilation of the end set divides the bound
    d = np.full(200, 2.0)
    assert reach.judge(x, 0.5, 0.0, 1.0, _quiet_pulse(0.6), d).margin == pytest.approx(1.0 - 0.41, abs=1e-12)


def test_admissible_inputs_widen_the_reachable_set_and_lower_the_bound() -> None:
    # |u_x| <= 2 N on m = 1 kg over 0.1: T v_x within +-0.2, r_x within +-0.01 (= 2 * 0.1^2 / 2)
    x = np.array([0.0, 1.5, 0.0, 0.0])
    basin = box_basin((1.0, 1.0, 1.0, 1.0))
    plain = PulseReach(StepMaps.from_controller(free_controller()), basin).judge(x, 0.5, 0.0, 1.0, _quiet_pulse(0.6))
    wide = PulseReach(StepMaps.from_controller(free_controller(half_x=2.0)), basin).judge(
        x, 0.5, 0.0, 1.0, _quiet_pulse(0.6))
    assert plain.margin == pytest.approx(-0.5, abs=1e-12)   # |T v_x| = 1.5 at the end
    assert wide.margin == pytest.approx(-0.3, abs=1e-12)    # the least |T v_x| it can reach: 1.3
    # a 2 N half-width can save a state that would end 0.15 outside: it can end at |T v_x| = 0.95,
    # inside (margin > 0: some admissible input ends the pull inside)
    x2 = np.array([0.0, 1.15, 0.0, 0.0])
    assert PulseReach(StepMaps.from_controller(free_controller(half_x=2.0)), basin).judge(
        x2, 0.5, 0.0, 1.0, _quiet_pulse(0.6)).margin == pytest.approx(0.05, abs=1e-12)


def test_a_known_pulse_adds_its_impulse_scaled_by_t_squared() -> None:
    # commanded pulse of peak 10 N from 0.35 s (rise 0.1, fall 0.15 s), a 1 s rise, m = 1 kg, judged
    # at 0.5 s: the rest of the fall, int_{0.05}^{0.15} 10 (1/2 + cos(pi u / 0.15) / 2) du
    impulse = 10.0 * (0.05 + 0.5 * 0.15 / math.pi * (math.sin(math.pi) - math.sin(math.pi / 3)))
    fc = PulseForecast(int(0.35 * NS), 0.0, commanded_peak=10.0, threshold=0.0)
    assert fc.end_ns == int(0.6 * NS)
    reach = PulseReach(StepMaps.from_controller(free_controller()), box_basin((1.0, 1.0, 1.0, 1.0)))
    r = reach.judge(np.zeros(4), 0.5, 0.0, 1.0, fc)
    assert r.end_state[1] == pytest.approx(impulse, rel=2e-3)           # T^2 / m * impulse, T = 1
    r2 = PulseReach(StepMaps.from_controller(free_controller()), box_basin((1.0, 1.0, 1.0, 1.0))).judge(
        np.zeros(4), 0.5, 0.0, 2.0, PulseForecast(int(0.85 * NS), 0.0, commanded_peak=10.0, threshold=0.0))
    assert r2.end_state[1] == pytest.approx(2.0 * impulse, rel=2e-3)    # T^2 / T of normalised time: x T
    # a force that pushes the state out is seen before the state is out
    strong = PulseForecast(int(0.35 * NS), 0.0, commanded_peak=100.0, threshold=0.0)
    assert reach.judge(np.zeros(4), 0.5, 0.0, 1.0, strong).margin < 0.0


def test_forecast_from_the_measured_force_only() -> None:
    fc = PulseForecast(0, 5.0)
    for ms, f in ((0, 20.0), (20, 60.0), (40, 90.0)):
        fc.add(ms * 1_000_000, f)
    assert not fc.falling and fc.end_ns == int(0.25 * NS)
    # held at the largest excess (85 N) until the protocol's rise time, then the raised-cosine fall
    ex = fc.excess(np.array([0.05, 0.1, 0.175, 0.25, 0.3]) * NS)
    assert np.allclose(ex, [85.0, 85.0, 42.5, 0.0, 0.0], atol=1e-9)
    fc.add(int(0.09 * NS), 5.0 + 120.0)   # peak at 90 ms
    fc.add(int(0.12 * NS), 5.0 + 100.0)   # below 95 % of it: falling, the end is 0.15 s after the peak
    assert fc.falling and fc.end_ns == int(0.24 * NS)
    assert fc.excess(np.array([0.09 * NS, 0.165 * NS]))[1] == pytest.approx(60.0)
    # a known command back-dates the onset from the threshold crossing: 10 N of a 100 N pulse
    cmd = PulseForecast(int(0.2 * NS), 0.0, commanded_peak=-100.0, threshold=10.0)
    s_thr = 0.1 / math.pi * math.acos(1 - 0.2)
    assert cmd.onset_ns == int(0.2 * NS) - int(round(s_thr * NS))
    assert cmd.excess(np.array([cmd.onset_ns + 0.1 * NS]))[0] == pytest.approx(-100.0)


def test_tracker_finds_the_pull_on_its_baseline_and_uses_a_command_once() -> None:
    tr = PulseTracker(threshold_n=10.0, baseline_tau_s=1.0)
    for i in range(500):  # 5 s of a 3 N net force with +-0.5 N of noise: the baseline settles at 3 N
        tr.add(i * 10_000_000, 3.0 + (0.5 if i % 2 else -0.5))
    assert tr.forecast is None
    tr.command = -50.0
    tr.add(6 * NS, 3.0 - 12.0)
    assert tr.forecast is not None and tr.forecast.commanded and tr.forecast.peak == -50.0
    assert tr.forecast.baseline == pytest.approx(3.0, abs=0.05) and tr.command is None
    tr.reset()
    assert tr.forecast is None
    tr.add(7 * NS, float("nan"))  # ignored
    tr.add(7 * NS + 1, 3.0 + 30.0)
    assert tr.forecast is not None and not tr.forecast.commanded and tr.forecast.peak == pytest.approx(30.0, abs=0.1)


def _nominal_controller(prof) -> InputBoundsController:  # noqa: ANN001
    """K = 0 and the nominal rise's own input (u = m T^2 a + [0, m g]) with a 20 N band."""
    tmpl = prof.strategies["N"].template
    T, m = tmpl.T_nom, prof.mass_kg
    knots = np.linspace(0.0, 1.0, 201)
    a = np.stack([np.interp(knots, tmpl.t, tmpl.acc[:, j]) for j in range(2)], axis=1)
    u = m * T * T * a
    u[:, 1] += m * GRAVITY
    return InputBoundsController(np.zeros((201, 2, 4)), u - 20.0, u + 20.0, m)


def _run(mon: BalanceMonitor, trial, force: float):  # noqa: ANN001
    outs = []
    for i in range(len(trial.t)):
        ns = 5 * NS + int(round(trial.t[i] * NS))
        on = trial.push_time is not None and trial.push_time <= trial.t[i] <= trial.push_time + 0.25
        mon.on_cable_force(ns, force if on else 0.0)
        outs.append(mon.on_com(ns, trial.pos[i] + list(ORIGIN), trial.vel[i], trial.acc[i], True, 0.0, "S99", "world"))
    return outs


def _first_danger(outs):  # noqa: ANN001
    return next((o.alert for o in outs if o.alert is not None and o.alert.level == RiskLevel.DANGER), None)


def test_monitor_warns_during_the_pull_before_the_state_leaves_the_basin() -> None:
    prof = make_profile()
    # a forward pull of 80 N on 70 kg: the CoM is pushed out of the basin (half-width 0.12 in T v_x)
    tr = make_trial(1.0, push=80.0 / 70.0 * math.pi / 2, push_at=0.45)
    base = MonitorConfig(segmentation_lag_s=0.0)
    plain = _run(BalanceMonitor(prof, "N", base), tr, 80.0)
    on = BalanceMonitor(prof, "N", dataclasses.replace(base, pulse_reach=True))
    without_model = _run(on, tr, 80.0)
    assert repr([o.state for o in without_model]) == repr([o.state for o in plain])  # no controller: the basin alone
    mon = BalanceMonitor(prof, "N", dataclasses.replace(base, pulse_reach=True))
    mon.set_pulse_models({"N": _nominal_controller(prof)})
    reach = _run(mon, tr, 80.0)
    d0, d1 = _first_danger(plain), _first_danger(reach)
    assert d0 is not None and d1 is not None
    assert d1.predicted_failure == int(Failure.STEP) and "pull predicted" in d1.reason
    pull_ns = 5 * NS + int(round(tr.push_time * NS))
    assert pull_ns < d1.stamp_ns < d0.stamp_ns - int(0.03 * NS)
    # the published basin margin is still the basin's own
    assert [o.state.basin_margin for o in reach] == pytest.approx([o.state.basin_margin for o in plain], nan_ok=True)


def test_monitor_reach_keeps_a_nominal_rise_with_a_weak_pull_ok() -> None:
    prof = make_profile()
    tr = make_trial(1.0, push=0.0)
    tr = dataclasses.replace(tr, push_time=tr.rise_start + 0.45 * tr.scale * 1.6)  # a 12 N pull, no motion
    mon = BalanceMonitor(prof, "N", MonitorConfig(segmentation_lag_s=0.0, pulse_reach=True))
    mon.set_pulse_models({"N": _nominal_controller(prof)})
    outs = _run(mon, tr, 12.0)
    rising = [o.state for o in outs if o.state.phase == Phase.RISING]
    assert rising and all(s.risk_level == RiskLevel.OK for s in rising)
