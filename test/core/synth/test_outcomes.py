"""Outcomes of simulated trials come from the dynamics: quiet standing, sitting back, stepping.

Uses a simple hand-made motion (degree-6 paths, trunk lean first; no optimisation, so the test
does not depend on the optimiser). With the feet 0.08 m behind the default position it is
feasible; at the default position its CoM is still
behind the heels after seat-off, which a subject cannot recover: it sits back down.
"""

from __future__ import annotations

import numpy as np
import pytest

from sts_monitor.core.rig import cable_pull as cp
from sts_monitor.core.synth import perturbed_trial as pt
from sts_monitor.core.synth import session_simulation as ss
from sts_monitor.core.synth import motion as mot
from sts_monitor.core.synth import three_link_model as tlm

MASS = 80.0
#: normalised control-point times (hip X, hip Y, trunk): the trunk leans first, the hip rises later
SHAPE = (
    np.array([0.05, 0.20, 0.30, 0.45, 0.60, 0.80, 1.0]),
    np.array([0.20, 0.30, 0.40, 0.50, 0.65, 0.80, 1.0]),
    np.array([0.00, 0.10, 0.20, 0.35, 0.55, 0.75, 1.0]),
)


def simple_paths(body, seat, foot_shift, duration):
    """The optimiser's initial control points (three equal points open and close each path, one
    middle point with a 40 deg trunk lean), re-timed by SHAPE so the trunk leans first."""
    quick = mot.initial_paths(body, seat, foot_shift, duration)
    times = [mot.T_SIT_END + 0.05 + duration * s for s in SHAPE]
    return mot.MotionPaths(times, quick.values, float(seat), quick.postures)


def _spec(body, paths, name, pull_at=None, direction="backward", level="high"):
    ev = ss.nominal_events(body, paths)
    spec = pt.TrialSpec(name, paths, ev, scale=1.0, pre=0.3)
    if pull_at is not None:
        onset = round(spec.true_onset + pull_at * spec.true_duration, 6)
        spec.pull = cp.CablePull(onset, cp.peak_for_level(level, MASS), direction)
    return spec


@pytest.fixture(scope="module")
def trials():
    # a tall subject: with joint PD tracking alone (no ankle balance term) its CoM drifted 9 cm back
    # after standing up. Strength factor 2: the hand-made (not optimised, its centre of pressure briefly
    # leaves the feet) motion asks a 0.9-strength subject for up to 2.7x the ankle and 1.3x the knee
    # moment of Anderson et al.'s angle- and velocity-dependent strength (joint_strength); the
    # saturated tracking then lags: it sat back unperturbed at 0.9-1.1, and at 1.3-1.5 its CoM was
    # still 2-4 cm behind the reference when standing was reached. At 2 it tracks the motion.
    body = tlm.make_body("M", 1.85, MASS, 2.0)
    seat = mot.thighs_horizontal_seat_height(body)
    feasible = simple_paths(body, seat, -0.08, 1.6)
    too_far = simple_paths(body, seat, 0.0, 2.0)
    specs = [
        _spec(body, feasible, "nominal"),
        _spec(body, feasible, "backward_early", pull_at=0.2, direction="backward"),
        _spec(body, feasible, "forward_mid", pull_at=0.5, direction="forward"),
        _spec(body, too_far, "cannot_reach_feet"),
    ]
    return body, dict(zip([s.trial_id for s in specs], pt.simulate_trials(body, specs)))


def test_successful_trial_stands_still_after_standing(trials):
    body, res = trials
    r = res["nominal"]
    assert r.outcome == "success"
    after = r.t >= r.events["standing"]
    assert after.sum() > 0.9 * pt.FRAME_RATE * pt.OutcomeRules().after_standing
    x, y = r.com[after, 0], r.com[after, 1]
    # a person standing quietly: the CoM stays within 2 cm, it does not drift back and down
    assert np.ptp(x) < 0.02
    assert y.max() - y.min() < 0.02
    assert "sit" not in r.events and "step" not in r.events
    assert np.all(r.seat[after, 1] <= 1e-6)  # never back on the seat


def test_backward_high_pull_early_in_the_rise_sits_back_down(trials):
    body, res = trials
    r = res["backward_early"]
    assert r.outcome == "sit"
    assert r.sit_reason
    t_sit = r.events["sit"]
    assert r.events["seat_off"] < t_sit and r.events["perturbation_onset"] < t_sit
    i = int(np.searchsorted(r.t, t_sit))
    # Holmes §2.1.3 ground truth: the CoM moves back towards the seat
    assert r.com_vel[i, 0] < 0 and r.com_vel[i, 1] < 0
    # ... and really gets there: back down, the seat carrying most of the weight again
    assert r.com[-1, 1] < r.com[i, 1]
    assert abs(r.com[-1, 1] - r.com[0, 1]) < 0.01  # seated height again
    assert r.com[-1, 0] < r.com[i, 0]
    assert r.seat[-1, 1] > 0.3 * MASS * tlm.G
    assert "step" not in r.events and "standing" not in r.events


def test_forward_pull_makes_a_forward_step_not_a_sit(trials):
    _body, res = trials
    r = res["forward_mid"]
    assert r.outcome == "step"
    assert r.step_direction == 1.0
    rules = pt.OutcomeRules()
    # the subject reacts a reaction time after the loss of balance; the toe then needs step_delay
    assert r.events["step_start"] == pytest.approx(r.events["balance_lost"] + rules.reaction_time)
    assert r.events["step"] == pytest.approx(r.events["step_start"] + rules.step_delay)
    assert r.events["step"] - r.events["perturbation_onset"] > rules.reaction_time + rules.step_delay


def test_a_sit_comes_no_earlier_than_the_reaction_time_after_the_loss_of_balance(trials):
    _body, res = trials
    r = res["backward_early"]
    rules = pt.OutcomeRules()
    assert r.events["balance_lost"] > r.events["perturbation_onset"]
    assert r.events["sit"] >= r.events["balance_lost"] + rules.reaction_time
    assert r.events["sit"] - r.events["perturbation_onset"] >= rules.reaction_time


def test_during_the_reaction_time_the_subject_keeps_rising(trials):
    """Two reaction times: identical motion until the shorter one has passed, then the quicker
    subject starts down first (its SIT, from the CoM velocity, comes earlier)."""
    import dataclasses

    body, res = trials
    ref = res["backward_early"].spec
    quick = dataclasses.replace(ref, trial_id="quick", reaction_time=0.1)
    slow = dataclasses.replace(ref, trial_id="slow", reaction_time=0.3)
    rq, rs = pt.simulate_trials(body, [quick, slow])
    assert rq.outcome == rs.outcome == "sit"
    assert rq.events["balance_lost"] == rs.events["balance_lost"]
    t_react = rq.events["balance_lost"] + 0.1
    n = min(len(rq.t), len(rs.t))
    same = rq.t[:n] <= t_react
    np.testing.assert_allclose(rq.theta[:n][same], rs.theta[:n][same], atol=1e-12)
    assert not np.allclose(rq.theta[:n][~same], rs.theta[:n][~same], atol=1e-3)
    assert rq.events["sit"] < rs.events["sit"]
    # the slow subject's hip is still rising 0.1 s after the quick one gave up
    i = int(np.searchsorted(rs.t, t_react + 0.1))
    hip = tlm.joint_positions(body, rs.theta)["hip"][:, 1]
    assert hip[i] > hip[int(np.searchsorted(rs.t, t_react))]


def test_reaction_time_out_of_range_is_refused(trials):
    _body, res = trials
    import dataclasses

    with pytest.raises(pt.TrialSimulationError, match="reaction_time"):
        dataclasses.replace(res["nominal"].spec, reaction_time=-0.1)


def test_rise_that_cannot_bring_the_com_over_the_feet_sits_back(trials):
    body, res = trials
    r = res["cannot_reach_feet"]
    assert r.spec.pull is None
    assert r.outcome == "sit"
    i = int(np.searchsorted(r.t, r.events["sit"]))
    assert r.com_vel[i, 0] < 0 and r.com_vel[i, 1] < 0
    assert r.seat[-1, 1] > 0.3 * MASS * tlm.G


def test_stepper_driven_step_by_step_equals_the_batch(trials):
    body, res = trials
    spec = res["backward_early"].spec
    st = pt.TrialStepper(body, [spec])
    force = spec.pull.net_force(st.t)
    while not st.done:
        st.step(force[st.k])
    live = st.results()[0]
    ref = res["backward_early"]
    np.testing.assert_allclose(live.theta, ref.theta, atol=1e-12)
    assert live.outcome == ref.outcome and live.events == ref.events
    with pytest.raises(pt.TrialSimulationError, match="stepped through"):
        st.step(0.0)
    with pytest.raises(pt.TrialSimulationError, match="at least one"):
        pt.TrialStepper(body, [])
