"""The fit's check of a trial and `replay --evaluate`'s offline check of the same trial agree (issue 17, 5).

Both judge a trial in its own basin origin (the initial toe marker) and at the knots ``k/200`` by
linear interpolation; before, the offline check used the profile's single origin (foot-shift trials
read 3-6 where the fit read 0.95) and the nearest sample (nominal trials 1.06 against 0.95).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sts_monitor.cli import main
from sts_monitor.core.calibration.leave_one_out import _check
from sts_monitor.io.profile import load_profile
from sts_monitor.io.trial_file import groups_from_fit_dir


@pytest.fixture(scope="module")
def session_fit_replay(tmp_path_factory):
    from synth_session import default_trials, write_session

    d = tmp_path_factory.mktemp("agree")
    trials = default_trials("S01", ("N",), n_nominal=6, n_pull=2, seed=8)
    bag = write_session(d / "bag", trials, subject="S01")
    assert main(["fit", str(bag), "--out", str(d / "fit"), "--basins", "naive", "--no-maps", "--workers", "1",
                 "--quiet"]) == 0
    params = d / "monitor.yaml"
    text = (Path(__file__).resolve().parents[2] / "config" / "balance_monitor.yaml").read_text()
    assert 'controller: "inputbounds"' in text
    params.write_text(text.replace('controller: "inputbounds"', 'controller: "naive"'))
    assert main(["replay", str(bag), "--profile", str(d / "fit" / "S01.npz"), "--out", str(d / "out.mcap"),
                 "--evaluate", "--summary", str(d / "summary.json"), "--quiet", "--params", str(params)]) == 0
    return d


def test_every_trial_gets_the_same_gauge_in_the_fit_and_offline(session_fit_replay):
    d = session_fit_replay
    basin = load_profile(d / "fit" / "S01.npz").strategies["N"].basins["naive"]
    groups, _ = groups_from_fit_dir(d / "fit", None)
    in_fit = {tr.trial_id: _check(basin, tr, "naive", (1.0,))[0][0] for trs, _ in groups for tr in trs}
    rows = json.loads((d / "summary.json").read_text())["accuracy_trials"]["N"]
    compared = 0
    for row in rows:
        r = in_fit.get(row["trial_id"])
        if r is None or "offline_max_beta" not in row:
            continue
        compared += 1
        assert row["offline_fail"] == (r.prediction == "fail"), row["trial_id"]
        if r.outcome == "success":
            assert row["offline_max_beta"] == pytest.approx(r.max_gauge, rel=2e-3), row["trial_id"]
    assert compared >= 10
    # the foot-shift trials are among them (5-10 cm from the profile's origin)
    assert any("footshift" in row["trial_id"] and np.isfinite(row["offline_max_beta"]) for row in rows)
