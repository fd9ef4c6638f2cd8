"""`sts-monitor replay --evaluate` end to end on a CoM-only session (no markers at all), issue 17 item 4.

A lab without markers records /sts/com and the foot in the TRIAL_START label; it fits its profile
with `fit --com-source com` and replays the session. The replay must judge from /sts/com without
being told (the bag has no markers), judge every labelled trial online and offline, and its offline
check must give each trial the gauge the fit's own check gave it (the same origin -- the label's foot
-- and the same knots), as on a marker session (test/io/test_offline_check_agreement.py).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sts_monitor.cli import main
from sts_monitor.core.calibration.leave_one_out import _check
from sts_monitor.io.bags import BagReader
from sts_monitor.io.profile import load_profile
from sts_monitor.io.trial_file import groups_from_fit_dir


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    from synth_session import default_trials, write_session

    d = tmp_path_factory.mktemp("replay_com_only")
    trials = default_trials("S01", ("N",), n_nominal=6, n_pull=2, seed=8)
    bag = write_session(d / "bag", trials, subject="S01", com_only=True)
    assert main(["fit", str(bag), "--out", str(d / "fit"), "--basins", "naive", "--no-maps", "--workers", "1",
                 "--quiet", "--com-source", "com"]) == 0
    params = d / "monitor.yaml"
    text = (Path(__file__).resolve().parents[2] / "config" / "balance_monitor.yaml").read_text()
    assert 'controller: "inputbounds"' in text
    params.write_text(text.replace('controller: "inputbounds"', 'controller: "naive"'))
    assert main(["replay", str(bag), "--profile", str(d / "fit" / "S01.npz"), "--out", str(d / "out"),
                 "--evaluate", "--summary", str(d / "summary.json"), "--quiet", "--params", str(params)]) == 0
    return d, bag, trials, json.loads((d / "summary.json").read_text())


def test_the_markerless_bag_is_judged_from_its_com(replayed):
    d, bag, _, summary = replayed
    with BagReader(bag) as r:
        counts = r.message_counts
    assert "/sts/markers" not in counts
    assert summary["com_source"] == "com" and summary["invalid_samples"] == 0
    assert summary["balance_states"] == counts["/sts/com"]
    assert summary["counters"]["monitor.judged"] > 0.5 * counts["/sts/com"]
    with BagReader(d / "out") as r:
        out = r.message_counts
    assert out["/sts/balance_state"] == counts["/sts/com"] and out["/sts/alert"] >= 2


def test_every_labelled_trial_is_judged_online_and_offline(replayed):
    _, _, trials, summary = replayed
    rows = {row["trial_id"]: row for row in summary["accuracy_trials"]["N"]}
    assert set(rows) == {t.trial_id for t in trials}
    for tid, row in rows.items():
        assert isinstance(row["online_fail"], bool), tid
        assert isinstance(row["offline_fail"], bool) and np.isfinite(row["offline_max_beta"]), tid
    acc = summary["accuracy"]["N"]
    assert acc["n_trials"] == len(trials) and acc["n_failures"] == sum(t.outcome != "success" for t in trials)


def test_offline_check_gives_each_trial_the_fits_gauge(replayed):
    d, _, _, summary = replayed
    basin = load_profile(d / "fit" / "S01.npz").strategies["N"].basins["naive"]
    groups, _ = groups_from_fit_dir(d / "fit", None)
    in_fit = {tr.trial_id: _check(basin, tr, "naive", (1.0,))[0][0] for trs, _ in groups for tr in trs}
    compared = 0
    for row in summary["accuracy_trials"]["N"]:
        r = in_fit.get(row["trial_id"])
        if r is None:
            continue
        compared += 1
        assert row["offline_fail"] == (r.prediction == "fail"), row["trial_id"]
        if r.outcome == "success":
            assert row["offline_max_beta"] == pytest.approx(r.max_gauge, rel=2e-3), row["trial_id"]
    assert compared >= 10
    # the foot-shift trials (5-10 cm from the first trial's foot) are judged in their own origin
    assert any("footshift" in row["trial_id"] and row["offline_max_beta"] <= 1.0
               for row in summary["accuracy_trials"]["N"])
