"""Small calibration sessions (issue 17): degenerate basins are flagged, the prior slope works with 4 trials."""

from __future__ import annotations

import numpy as np
import pytest

from sts_monitor.core.basin.known_controller_trials import TrialDesign, generate_trials
from sts_monitor.core.calibration.fit_checks import check_training_trials, what_can_be_estimated
from sts_monitor.core.calibration.leave_one_out import EvalTrial, evaluate_group
from sts_monitor.core.calibration.pipeline import FitSettings, fit_basins

from basin_trials import MASS, known_input_bounds


@pytest.fixture(scope="module")
def five():
    truth, target, initial = known_input_bounds(n_free=40)
    gen = generate_trials(truth, target, initial, 5, np.random.default_rng(3), TrialDesign(n_basis=24))
    trials = [EvalTrial(trial_id=f"t{i}", subject="S01", strategy="N", condition="nominal", outcome="success",
                        force_level="", states=t.states, inputs=t.inputs, valid=t.valid, T=t.duration,
                        pert_norm=float("nan"), step_norm=float("nan"), sit_norm=float("nan"))
              for i, t in enumerate(gen.trials)]
    return truth, trials


def _prepared(trials):
    from types import SimpleNamespace

    return [SimpleNamespace(states_knots=t.states, inputs_knots=t.inputs, valid_knots=t.valid,
                            segment=SimpleNamespace(T=t.T), condition=t.condition) for t in trials]


def test_five_trials_give_a_degenerate_paper_basin_and_a_sound_prior_one(five):
    truth, trials = five
    paper = fit_basins(_prepared(trials), MASS, FitSettings(controllers=("inputbounds", "naive"), max_order=25))
    checks = check_training_trials(paper.basins, trials)
    assert checks["inputbounds"].degenerate, checks["inputbounds"].describe()
    assert not checks["naive"].degenerate  # the naive boxes enclose their own trials by construction
    prior = fit_basins(_prepared(trials), MASS, FitSettings(controllers=("inputbounds",), max_order=25,
                                                           ib_slope="prior", prior_slope=truth.K))
    good = check_training_trials(prior.basins, trials)["inputbounds"]
    assert not good.degenerate, good.describe()
    assert "DEGENERATE" in checks["inputbounds"].describe()


def test_leave_one_out_runs_with_four_training_trials(five):
    truth, trials = five
    ge = evaluate_group(trials, MASS, basin_types=("inputbounds", "fffb", "naive"), dilations=(1.0,),
                        max_order=25, ib_slope="prior", prior_slope=truth.K)
    ib = [r for r in ge.results if r.basin == "inputbounds"]
    assert len(ib) == 5 and all(np.isfinite(r.max_gauge) for r in ib)  # every fold of 4 judged its trial
    # the models that need 5 training trials are named, per fold, not silently dropped
    assert any("fffb" in s for s in ge.skipped) and any("naive" in s for s in ge.skipped)
    # without the prior the Input Bounds folds are refused by name
    ge2 = evaluate_group(trials, MASS, basin_types=("inputbounds",), dilations=(1.0,), max_order=25)
    assert not [r for r in ge2.results if r.basin == "inputbounds"]
    assert any("not identified" in s for s in ge2.skipped)


def test_what_can_be_estimated_names_the_limits():
    assert any("NOT estimable" in s for s in what_can_be_estimated(4))
    assert any("NOT identified" in s for s in what_can_be_estimated(4))
    assert any("degenerate" in s for s in what_can_be_estimated(6))
    assert not any("NOT" in s for s in what_can_be_estimated(60))
