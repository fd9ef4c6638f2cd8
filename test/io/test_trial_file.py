"""The segmented-trials file of a fit folder (io/trial_file.py): round trip, evaluation records, folder errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sts_monitor.core.calibration.pipeline import GroupResult, PreparedTrial
from sts_monitor.core.segmentation.offline import Kinematics, Segment
from sts_monitor.io.profile import save_profile
from sts_monitor.io.trial_file import TrialFileError, eval_trial_from_record, groups_from_fit_dir, load_trials, save_trials
from live_trials import make_profile


def _trial(i: int, outcome: str, rng: np.random.Generator) -> PreparedTrial:
    t = np.linspace(0.0, 3.0, 31)
    kin = Kinematics(t, rng.normal(size=(31, 2)), rng.normal(size=(31, 2)), rng.normal(size=(31, 2)))
    tr = PreparedTrial(trial_id=f"S99_N_{i:02d}", subject="S99", strategy="N", condition="pull", outcome=outcome,
                       outcome_source="label", force_level="high", direction="forward", kin=kin,
                       origin_lab=(0.3, 0.05), origin_source="initial toe (MTP) marker", foot={"heel_x": -0.2, "ankle_x": -0.13, "ankle_height": 0.07},
                       pert_time=1.2, pert_end=1.45, step_time=math.nan, sit_time=math.nan,
                       truth={"T": 1.2, "start": 0.9, "seat_off": 1.1})
    tr.segment = Segment(start=0.92, T=1.18, rmse=0.01, method="rmse", n_rmse_samples=40)
    tr.states_knots = rng.normal(size=(201, 4))
    tr.inputs_knots = rng.normal(size=(201, 2))
    tr.valid_knots = rng.random(201) > 0.1
    tr.pert_norm = 0.25
    tr.step_norm = 0.6 if outcome == "step" else math.nan
    return tr


def test_trials_survive_the_file_and_become_evaluation_trials(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    trials = [_trial(1, "success", rng), _trial(2, "step", rng)]
    save_trials(tmp_path / "S99_trials.npz", {"N": GroupResult("S99", "N", None, trials, [])})
    back = load_trials(tmp_path / "S99_trials.npz")
    assert [d["trial_id"] for d in back] == ["S99_N_01", "S99_N_02"]
    for tr, d in zip(trials, back):
        np.testing.assert_array_equal(d["states"], tr.states_knots)
        np.testing.assert_array_equal(d["valid"], tr.valid_knots)
        np.testing.assert_array_equal(d["kin"][:, 0], tr.kin.t)
        np.testing.assert_array_equal(d["kin"][:, 1:3], tr.kin.pos)
        assert (d["T"], d["start"], d["seat_off"]) == (1.18, 0.92, 1.1)
    assert back[0]["step_norm"] is None and back[1]["step_norm"] == 0.6 and back[0]["sit_norm"] is None
    ev = eval_trial_from_record(back[0])
    assert ev.outcome == "success" and ev.T == 1.18 and ev.pert_norm == 0.25
    assert math.isnan(ev.step_norm) and math.isnan(ev.record_end_norm) and ev.force_level == "high"


def test_groups_from_a_fit_folder_take_the_mass_from_the_profile(tmp_path: Path) -> None:
    rng = np.random.default_rng(6)
    save_trials(tmp_path / "S99_trials.npz", {"N": GroupResult("S99", "N", None, [_trial(1, "success", rng)], [])})
    save_trials(tmp_path / "S98_trials.npz", {"N": GroupResult("S98", "N", None, [_trial(1, "success", rng)], [])})
    save_profile(make_profile("S99"), tmp_path / "S99.npz")  # S98 has no profile
    groups, skipped = groups_from_fit_dir(tmp_path, None)
    assert [(len(trs), mass) for trs, mass in groups] == [(1, make_profile("S99").mass_kg)]
    assert len(skipped) == 1 and skipped[0].startswith("subject S98:")
    assert groups_from_fit_dir(tmp_path, ["S98"]) == ([], skipped)


def test_a_fit_folder_without_trial_files_is_named(tmp_path: Path) -> None:
    with pytest.raises(TrialFileError, match=r"no <subject>_trials\.npz"):
        groups_from_fit_dir(tmp_path, None)
    with pytest.raises(TrialFileError, match="is not a folder"):
        groups_from_fit_dir(tmp_path / "missing", None)
