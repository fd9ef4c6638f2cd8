"""Hand-checked properties of the three-link model, the Bézier paths and the cable pull."""

import numpy as np
import pytest

from sts_monitor.core.body import anthropometrics as anth
from sts_monitor.core.synth import bezier
from sts_monitor.core.rig import cable_pull as cp
from sts_monitor.core.synth import three_link_model as tlm


def test_de_leva_mass_fractions_sum_to_one():
    for sex in ("F", "M"):
        limbs = ("upper_arm", "forearm", "hand", "thigh", "shank", "foot")
        total = anth.segment_mass_fraction("head", sex) + anth.segment_mass_fraction("trunk", sex)
        total += 2 * sum(anth.segment_mass_fraction(s, sex) for s in limbs)
        assert total == pytest.approx(1.0, abs=2e-3)


def test_unknown_segment_is_named():
    with pytest.raises(anth.AnthropometricsError, match="knee_cap"):
        anth.segment_mass_fraction("knee_cap", "F")


def test_energy_is_conserved_without_forces():
    b = tlm.make_body("F", 1.65, 60.0)
    th, w = np.array([1.3, 2.6, 1.4]), np.array([0.5, -1.0, 0.7])

    def energy(th, w):
        mm, _ = tlm.mass_matrix_and_bias(b, th, w)
        pos = tlm.segment_coms(b, th)
        return 0.5 * w @ mm @ w + tlm.G * np.sum(b.masses * pos[:, 1])

    e0, dt = energy(th, w), 2e-4
    for _ in range(2000):  # midpoint rule
        mm, h = tlm.mass_matrix_and_bias(b, th, w)
        a = np.linalg.solve(mm, -h)
        thm, wm = th + 0.5 * dt * w, w + 0.5 * dt * a
        mm, h = tlm.mass_matrix_and_bias(b, thm, wm)
        th, w = th + dt * wm, w + dt * np.linalg.solve(mm, -h)
    assert energy(th, w) == pytest.approx(e0, rel=1e-5)


def test_inverse_and_forward_dynamics_agree():
    b = tlm.make_body("M", 1.78, 75.0)
    rng = np.random.default_rng(3)
    th = np.array([1.35, 2.9, 1.2]) + 0.05 * rng.normal(size=(5, 3))
    dth, ddth = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    cable = np.array([50.0, 0.0])
    inv = tlm.inverse_dynamics(b, th, dth, ddth, 0.46, cable)
    acc, _ = tlm.forward_accelerations(b, th, dth, inv.tau, 0.46, np.broadcast_to(cable, (5, 2)))
    np.testing.assert_allclose(acc, ddth, atol=1e-8)


def test_standing_still_cop_is_under_the_com():
    b = tlm.make_body("M", 1.75, 70.0)
    th = np.array([np.pi / 2 - 0.02, np.pi / 2 - 0.02, np.pi / 2])
    z = np.zeros(3)
    d = tlm.inverse_dynamics(b, th, z, z, 0.3)
    com, _, _ = tlm.com_state(b, th, z, z)
    total = b.masses.sum() + b.foot_mass
    expected = (b.masses.sum() * com[0] + b.foot_mass * b.foot_com[0]) / total
    assert d.normal == pytest.approx(total * tlm.G)
    assert d.cop == pytest.approx(expected, abs=1e-9)
    assert d.error_tip == 0.0 and d.error_lift == 0.0 and d.error_slip == 0.0


def test_workspace_error_eq11():
    b = tlm.make_body("F", 1.6, 55.0)
    reach = b.lengths[0] + b.lengths[1]
    _, _, err = tlm.leg_inverse_kinematics(b, np.array([[0.0, reach + 0.03], [0.0, reach - 0.1]]))
    np.testing.assert_allclose(err, [0.03, 0.0], atol=1e-12)


def test_degree_elevation_keeps_the_curve():
    rng = np.random.default_rng(1)
    ctrl = rng.normal(size=6)
    u = np.linspace(0, 1, 50)
    np.testing.assert_allclose(bezier.evaluate(bezier.elevate(ctrl), u), bezier.evaluate(ctrl, u), atol=1e-12)
    assert bezier.elevate(np.array([0.0, 1.0]))[1] == pytest.approx(0.5)  # eq. 7 by hand


def test_time_path_derivatives_match_finite_differences():
    times = np.array([0.5, 0.9, 1.2, 2.0, 2.5])
    vals = np.array([0.0, 0.0, 0.4, 1.0, 1.0])
    t = np.linspace(0.0, 3.0, 3001)
    v, dv, ddv = bezier.evaluate_time_path(times, vals, t)
    assert v[0] == 0.0 and v[-1] == pytest.approx(1.0)
    inner = (t > 0.6) & (t < 2.4)
    np.testing.assert_allclose(np.gradient(v, t)[inner], dv[inner], atol=2e-4)
    np.testing.assert_allclose(np.gradient(dv, t)[inner], ddv[inner], atol=5e-2)
    with pytest.raises(bezier.BezierError, match="increase"):
        bezier.check_time_order(np.array([0.5, 0.4, 1.0]))


def test_cable_pull_shape():
    pull = cp.CablePull(onset=1.0, peak=cp.peak_for_level("high", 70.0), direction="backward")
    t = np.linspace(0.0, 2.0, 2001)
    f = pull.net_force(t)
    assert f[t < 1.0].max() == 0.0 and f[t > 1.25].max() == 0.0
    assert f.min() == pytest.approx(-(0.37 * 70 * 9.81 - cp.BASELINE_N), rel=1e-3)
    front, back = pull.cable_forces(t)
    assert front.min() == cp.BASELINE_N and back.max() == pytest.approx(pull.peak, rel=1e-3)


# --- nominal optimisation (issue 4, part A) -------------------------------------------------

from sts_monitor.core.synth import motion as mot  # noqa: E402
from sts_monitor.core.synth import motion_cost as mc  # noqa: E402
from sts_monitor.core.synth import optimizer as so  # noqa: E402


def test_de_leva_head_and_trunk_use_one_landmark_set():
    # head VERT-CERV and trunk CERV-MIDH: the chain MIDH -> CERV -> VERT (de Leva Table 4)
    assert anth.segment_endpoints("head") == "VERT-CERV"
    assert anth.segment_endpoints("trunk") == "CERV-MIDH"
    seg = anth.scaled_segment("trunk", "M", 1.741, 73.0)  # de Leva's reference male
    assert seg.length == pytest.approx(0.6033)
    assert seg.com == pytest.approx(0.5138 * 0.6033)  # CoM from CERV
    assert seg.mass == pytest.approx(0.4346 * 73.0)
    assert seg.inertia == pytest.approx(seg.mass * (0.328 * 0.6033) ** 2)
    head = anth.scaled_segment("head", "F", 1.735, 61.9)
    assert head.com == pytest.approx(0.4841 * 0.2437)


def test_static_posture_inverse_dynamics_equals_gravity_moments():
    b = tlm.make_body("F", 1.65, 60.0)
    th = np.array([1.25, 2.4, 1.1])  # crouched, trunk leaning forward, off the seat
    z = np.zeros(3)
    d = tlm.inverse_dynamics(b, th, z, z, 0.0)
    assert np.all(d.seat == 0.0)
    (l1, l2, _), (c1, c2, c3), (m1, m2, m3) = b.lengths, b.coms, b.masses
    g = tlm.G
    hip = m3 * g * c3 * np.cos(th[2])
    knee = hip + m3 * g * l2 * np.cos(th[1]) + m2 * g * c2 * np.cos(th[1])
    ankle = knee + (m2 + m3) * g * l1 * np.cos(th[0]) + m1 * g * c1 * np.cos(th[0])
    np.testing.assert_allclose(d.tau_total, [ankle, knee, hip], rtol=1e-12)


def test_time_path_degree_elevation_keeps_values_and_rates():
    times = np.array([0.5, 0.9, 1.3, 1.6, 4.5])
    vals = np.array([0.0, 0.0, 0.5, 1.0, 1.0])
    t = np.linspace(0.6, 4.4, 200)
    a = bezier.evaluate_time_path(times, vals, t)
    b = bezier.evaluate_time_path(bezier.elevate(times), bezier.elevate(vals), t)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, atol=1e-6)


def test_layout_keeps_the_paper_window_and_time_order():
    body = tlm.make_body("M", 1.75, 70.0)
    paths = so._prepare(body, 0.46, 0.0, None, 2.0)
    lay = mc.PathLayout(paths.degrees, paths.postures, 0.46)
    p = lay.pack(paths)
    back = lay.paths(p)
    for t0, t1 in zip(paths.times, back.times):
        np.testing.assert_allclose(t1, t0, atol=1e-9)
    rng = np.random.default_rng(5)
    times, _ = lay.unpack(p + rng.normal(scale=3.0, size=(4, p.size)))
    for tk in times:  # eq. 3 for any parameter vector; motion component on [0.5, 4.5] s
        assert np.all(np.diff(tk, axis=1) >= mc.MIN_GAP - 1e-12)
        np.testing.assert_allclose(tk[:, 0], mot.T_SIT_END)
        np.testing.assert_allclose(tk[:, -1], mot.T_STAND_START)


def test_feasibility_constraints_agree_with_eqs_8_to_10():
    b = tlm.make_body("M", 1.75, 70.0)
    z = np.zeros(3)
    upright = np.array([np.pi / 2, np.pi / 2, np.pi / 2])
    x_ok = np.array([0.0, 0.8, np.pi / 2])
    ok = tlm.inverse_dynamics(b, upright, z, z, 0.0)
    c_ok = mc.feasibility(b, x_ok, ok)
    assert np.all(c_ok > 0) and ok.error_tip == 0.0
    # random accelerations: whenever eq. 10 reports tipping over the toes (heel) the toe (heel)
    # constraint is negative, and where both hold the tip error is zero
    rng = np.random.default_rng(2)
    ddth = rng.normal(scale=4.0, size=(400, 3))
    th = np.broadcast_to(upright, (400, 3))
    d = tlm.inverse_dynamics(b, th, np.zeros((400, 3)), ddth, 0.0)
    c = mc.feasibility(b, np.broadcast_to(x_ok, (400, 3)), d)
    on = d.normal > 0
    assert np.any(d.error_tip[on] > 0) and np.any(d.error_tip[on] < 0)
    assert np.all(c[on & (d.error_tip > 0), 0] < 0) and np.all(c[on & (d.error_tip < 0), 1] < 0)
    assert np.all(d.error_tip[on & (c[:, 0] >= 0) & (c[:, 1] >= 0)] == 0.0)
    assert np.all(c[~on, 2] < 0)  # lift (eq. 8) violates the normal-force constraint


def test_short_optimisation_has_zero_foot_errors():
    body = tlm.make_body("F", 1.65, 60.0)
    res = so.optimize_sts(body, 0.46, "N", max_degree=6, n_grid=81, maxiter=60)
    assert res.history[-1].feasible
    assert so.is_feasible(body, res.paths, dt=0.001)
    ev = res.evaluate(0.001)
    assert np.abs(ev.dynamics.error_tip).max() == 0.0 and ev.dynamics.error_lift.max() == 0.0
    assert ev.dynamics.error_slip.max() == 0.0 and ev.reach_error.max() == 0.0
    assert res.events().duration < res.initial_duration
    # a warm start of the same body from its own optimum reproduces the control points
    ws = so.warm_start(res.paths, body, body, 0.46)
    for a, b in zip(ws.values, res.paths.values):
        np.testing.assert_allclose(a, b, atol=1e-9)


def test_a_seated_posture_with_unloaded_feet_is_refused_at_once(monkeypatch):
    """A seat whose buttock contact lies far behind the feet cannot leave the feet loaded (eq. 8) at any
    hip height; optimize_nominal must say so instead of trying every start."""
    from dataclasses import replace

    from sts_monitor.core.synth import optimizer as so

    def no_pass(*a, **k):
        raise AssertionError("an optimisation pass was started for an infeasible seated posture")

    monkeypatch.setattr(so, "optimize_sts", no_pass)
    ok = tlm.make_body("F", 1.519, 44.9, 0.803)  # seed 2026's S07, refused before the seated posture was fixed
    with pytest.raises(AssertionError, match="optimisation pass was started"):
        so.optimize_nominal(ok, 0.34, "N")
    bad = replace(ok, heel=-0.004, mtp=0.004)  # an 8 mm foot: no seated load keeps its centre of pressure on it
    with pytest.raises(so.OptimizationError, match=r"feet loaded"):
        so.optimize_nominal(bad, 0.34, "N")
