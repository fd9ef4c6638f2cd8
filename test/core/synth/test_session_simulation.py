"""A small session end to end: optimisation, perturbed trials, determinism, bag round trip."""

import json

import numpy as np
import pytest

from sts_monitor.core.synth import session_plan as sp
from sts_monitor.core.synth import session_simulation as ss
from sts_monitor.core.synth import optimizer as so
from sts_monitor.core.synth import three_link_model as tlm

_CACHE: dict = {}


def fast_nominal(body, subject, strategy):
    """A cheap optimisation (coarse grid, one pass) shared by the tests of this module."""
    key = (subject.subject, strategy, subject.seat_height)
    if key not in _CACHE:
        _CACHE[key] = so.optimize_sts(body, subject.seat_height, strategy, max_degree=6, n_grid=60, maxiter=15).paths
    return _CACHE[key]


def small_config(seed=7):
    return sp.SessionConfig(seed=seed, n_subjects=1, strategies=("N",), n_nominal=1, foot_shifts=(0.05,),
                            levels=("high",), pulls_per_direction=1, seat_height=0.46)


def test_optimised_motion_is_feasible_and_faster_than_the_start():
    body = tlm.make_body("F", 1.65, 60.0)
    res = so.optimize_sts(body, 0.46, "N", max_degree=6, n_grid=60, maxiter=15)
    ev = res.evaluate(0.01)
    assert res.events().duration < res.initial_duration
    assert ev.reach_error.max() == 0.0
    assert np.isfinite(ev.dynamics.tau).all()


def test_plan_is_reproducible_and_independent_of_session_size():
    a = sp.plan_trials(small_config(), sp.draw_subjects(small_config())[0], 0)
    b = sp.plan_trials(small_config(), sp.draw_subjects(small_config())[0], 0)
    assert a == b
    big = sp.SessionConfig(seed=7, n_subjects=3, strategies=("N",), n_nominal=1, foot_shifts=(0.05,),
                           levels=("high",), pulls_per_direction=1, seat_height=0.46)
    assert sp.draw_subjects(big)[0] == sp.draw_subjects(small_config())[0]
    assert {t.condition for t in a} == {"nominal", "foot_shift", "cable_pull"}
    assert all(sp.TEMPO_RANGE[0] <= t.tempo <= sp.TEMPO_RANGE[1] for t in a)
    reacts = np.array([t.reaction_time for t in a])
    assert np.all((reacts >= sp.REACTION_RANGE[0]) & (reacts <= sp.REACTION_RANGE[1]))
    assert np.unique(reacts).size > 0.8 * reacts.size  # drawn per trial
    with pytest.raises(sp.SessionPlanError, match="strategy"):
        sp.plan_trials(sp.SessionConfig(strategies=("XX",)), sp.draw_subjects(small_config())[0], 0)


def test_session_simulation_is_deterministic_and_bag_round_trips(tmp_path):
    pytest.importorskip("rosbags")
    from sts_monitor.io import bags
    from sts_monitor.io.session_writer import write_session

    s1 = ss.simulate_session(small_config(), fast_nominal)
    s2 = ss.simulate_session(small_config(), fast_nominal)
    for a, b in zip(s1.trials, s2.trials):
        assert a.result.outcome == b.result.outcome
        np.testing.assert_array_equal(a.result.theta, b.result.theta)
    write_session(s1, tmp_path / "a" / "session")
    write_session(s2, tmp_path / "b" / "session")
    fa = sorted((tmp_path / "a" / "session").glob("*.mcap"))[0].read_bytes()
    fb = sorted((tmp_path / "b" / "session").glob("*.mcap"))[0].read_bytes()
    assert fa == fb
    with bags.BagReader(tmp_path / "a" / "session") as r:
        assert {"/sts/markers", "/sts/com", "/sts/cable_force", "/sts/seat_force", "/sts/trial_events"} <= set(r.topics)
        events = [m for tp, _, _, m in r.messages(["/sts/trial_events"])]
    starts = [json.loads(e.detail) for e in events if e.kind == 7]
    assert len(starts) == len(s1.trials)
    assert {"subject", "strategy", "condition", "outcome", "true_T_s", "true_start_s", "mass_kg", "foot"} <= set(starts[0])
    assert sum(e.kind == 6 for e in events) == len(s1.trials)
    pulls = [t for t in s1.trials if t.plan.condition == "cable_pull"]
    assert all("perturbation_onset" in t.result.events for t in pulls)
    summary = ss.summarize(s1)
    high = summary["counts"]["N"]["high"]
    assert high["trials"] == 2 and high["forward"]["trials"] == high["backward"]["trials"] == 1
    assert high["steps"] + high["sits"] == sum(t.result.outcome != "success" for t in pulls)
    assert summary["levels"]["high"]["trials"] == 2
    delays = summary["failure_delay_s"]["N"]
    for kind in ("step", "sit"):
        assert delays[kind]["n"] == sum(t.result.outcome == kind for t in pulls)
        assert len(delays[kind]["holmes_median_p10_p90"]) == 3
        if delays[kind]["n"]:
            # a failure is stamped no earlier than the fastest reaction after the pull
            assert delays[kind]["p10"] >= sp.REACTION_RANGE[0]
    sits = [e for e in events if e.kind == 4]
    assert all(set(json.loads(e.detail)) == {"reason", "gave_up_s"} for e in sits)
    # a sit is declared only with both CoM velocity components negative
    for t in s1.trials:
        if t.result.outcome == "sit":
            i = int(np.searchsorted(t.result.t, t.result.events["sit"]))
            assert t.result.com_vel[i, 0] < 0 and t.result.com_vel[i, 1] < 0


def test_step_moves_the_toe_marker_by_the_holmes_distance_at_the_step_event():
    import dataclasses

    from sts_monitor.core.synth import markers as ms
    from sts_monitor.core.synth import perturbed_trial as pt

    s = ss.simulate_session(small_config(), fast_nominal)
    tr = s.trials[0]
    rules = pt.OutcomeRules()
    t_lost = float(tr.result.t[60])
    fake = dataclasses.replace(tr.result, outcome="step", step_direction=-1.0,
                               events=dict(tr.result.events, balance_lost=t_lost))
    m = ms.true_markers(tr.body, fake, 0.0, rules.step_delay)
    toe_dx = m[:, 0, 0] - m[0, 0, 0]
    assert np.interp(t_lost + rules.step_delay, fake.t, toe_dx) == pytest.approx(-pt.STEP_DISTANCE, abs=2e-3)
    assert np.all(toe_dx[fake.t < t_lost] == 0.0)
    # with a step start (a reaction time after the loss) the foot leaves then
    t_start = t_lost + 0.2
    late = dataclasses.replace(fake, events=dict(fake.events, step_start=t_start))
    dx = ms.true_markers(tr.body, late, 0.0, rules.step_delay)[:, 0, 0] - m[0, 0, 0]
    assert np.all(dx[late.t < t_start] == 0.0)
    assert np.interp(t_start + rules.step_delay, late.t, dx) == pytest.approx(-pt.STEP_DISTANCE, abs=2e-3)
    rng = np.random.default_rng(0)
    pos, vis = ms.observe(m, rng)
    assert np.isnan(pos[~vis]).all() and np.isfinite(pos[vis]).all()


def test_an_infeasible_strategy_is_skipped_and_named_the_rest_simulated():
    from sts_monitor.errors import StsMonitorError

    cfg = sp.SessionConfig(seed=7, n_subjects=1, strategies=("N", "QS"), n_nominal=1, foot_shifts=(),
                           levels=("high",), pulls_per_direction=1, seat_height=0.46)

    def nominal(body, subject, strategy):
        if strategy == "QS":
            raise StsMonitorError("lift constraint violated while seated")
        return fast_nominal(body, subject, strategy)

    s = ss.simulate_session(cfg, nominal)
    assert {t.plan.strategy for t in s.trials} == {"N"}
    assert len(s.trials) == 3
    assert s.skipped == {"S01_QS": "lift constraint violated while seated"}
    with pytest.raises(StsMonitorError, match="no trial could be simulated: S01_N"):
        ss.simulate_session(sp.SessionConfig(seed=7, n_subjects=1, strategies=("N",), n_nominal=1, foot_shifts=(),
                                             levels=("high",), pulls_per_direction=1, seat_height=0.46),
                            lambda b, s_, st: (_ for _ in ()).throw(StsMonitorError("infeasible")))


def test_stool_is_adjusted_to_thighs_horizontal():
    # Holmes et al. 2020 §2.1.1: the stool height was adjusted so the subject's thighs were horizontal
    cfg = sp.SessionConfig(seed=2026, n_subjects=11)
    subjects = sp.draw_subjects(cfg, lambda sex, h, m: 0.40 + 0.5 * (h - 1.70))
    for s in subjects:
        assert s.seat_height == round(0.40 + 0.5 * (s.height - 1.70), 2)
    fixed = sp.draw_subjects(sp.SessionConfig(seed=2026, n_subjects=3, seat_height=0.46))
    assert {s.seat_height for s in fixed} == {0.46}


def test_a_trial_seed_redraws_the_trials_of_the_same_subjects():
    import dataclasses

    base = small_config()
    held_out = dataclasses.replace(base, trial_seed=8)
    assert dataclasses.replace(base, trial_seed=base.seed).trial_draw_seed == base.trial_draw_seed == 7
    assert sp.draw_subjects(held_out) == sp.draw_subjects(base)
    subject = sp.draw_subjects(base)[0]
    a, b = sp.plan_trials(base, subject, 0), sp.plan_trials(held_out, subject, 0)
    assert a == sp.plan_trials(dataclasses.replace(base, trial_seed=7), subject, 0)
    assert [t.condition for t in a] == [t.condition for t in b]  # the same protocol ...
    drawn = lambda plan: [(t.tempo, t.pre, t.reaction_time, t.pull_percent, t.peak_force) for t in plan]  # noqa: E731
    assert all(x != y for x, y in zip(drawn(a), drawn(b)))  # ... with other draws in every trial
    assert held_out.as_dict()["trial_seed"] == 8


def test_the_trial_seed_draws_the_marker_noise_of_the_bag(tmp_path):
    import dataclasses

    pytest.importorskip("rosbags")
    from sts_monitor.io import bags
    from sts_monitor.io.session_writer import write_session

    cfg = sp.SessionConfig(seed=7, n_subjects=1, strategies=("N",), n_nominal=1, foot_shifts=(), levels=(),
                           seat_height=0.46)
    s = ss.simulate_session(cfg, fast_nominal)
    markers = {}
    for name, trial_seed in (("same", None), ("seven", 7), ("other", 8)):
        write_session(dataclasses.replace(s, config=dataclasses.replace(cfg, trial_seed=trial_seed)),
                      tmp_path / name)
        with bags.BagReader(tmp_path / name) as r:
            markers[name] = np.array([(p.x, p.z) for _, _, _, m in r.messages(["/sts/markers"]) for p in m.positions])
    np.testing.assert_array_equal(markers["same"], markers["seven"])  # NaN (dropouts) equal NaN here
    assert markers["same"].shape == markers["other"].shape
    assert not np.array_equal(markers["same"], markers["other"], equal_nan=True)
    # a 120 Hz capture keeps every 4th frame; forces stay at the simulation's 480 Hz
    write_session(s, tmp_path / "slow", frame_rate=120.0, marker_noise=(0.0005, 0.0005))
    with bags.BagReader(tmp_path / "slow") as r:
        counts = r.message_counts
        t = np.array([ns for _, _, ns, _ in r.messages(["/sts/markers"])])
    with bags.BagReader(tmp_path / "same") as r:
        full = r.message_counts
    assert counts["/sts/markers"] == -(-full["/sts/markers"] // 4) and counts["/sts/cable_force"] == full["/sts/cable_force"]
    assert np.allclose(np.diff(t) * 1e-9, 1 / 120.0, atol=1e-6)
    with pytest.raises(ValueError, match="divide"):
        write_session(s, tmp_path / "bad", frame_rate=100.0)


def test_the_summary_compares_a_session_with_holmes():
    """The rows ``sts-monitor simulate --summary`` prints: each statistic beside Holmes's value."""
    from sts_monitor.core.synth import session_statistics as sst

    session = ss.simulate_session(small_config(), fast_nominal)
    rows = {r.name: r for r in sst.comparisons(session)}
    n_trials = len(session.trials)
    assert rows["N trial time mean, all [s]"].n == n_trials
    assert rows["N trial time mean, all [s]"].published == 1.25
    high = rows["high pulls: failures [share]"]
    assert high.n == 2 and high.ours in (0.0, 0.5, 1.0)
    assert rows["foot-shift failures [count]"].n == 1
    assert all(r.line().split()[0] in ("ok", "MISS") or r.met is None for r in rows.values())


def test_trials_simulated_in_a_pool_are_those_of_one_process():
    cfg = sp.SessionConfig(seed=7, n_subjects=2, strategies=("N",), n_nominal=1, foot_shifts=(), levels=("high",),
                           pulls_per_direction=1, seat_height=0.46)
    one = ss.simulate_session(cfg, fast_nominal)
    two = ss.simulate_session(cfg, fast_nominal, workers=2)
    assert [t.plan.trial_id for t in one.trials] == [t.plan.trial_id for t in two.trials]
    assert len({t.subject.subject for t in two.trials}) == 2
    for a, b in zip(one.trials, two.trials):
        assert (a.result.outcome, a.subject_index, a.trial_index) == (b.result.outcome, b.subject_index, b.trial_index)
        np.testing.assert_array_equal(a.result.theta, b.result.theta)
