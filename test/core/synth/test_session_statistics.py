"""The statistics a synthesised session is judged by (issue 16), on hand-made trial records."""

from __future__ import annotations

import math

from sts_monitor.core.synth import published_statistics as ps
from sts_monitor.core.synth import session_statistics as sst

BW = 700.0


def _rec(strategy, condition, outcome, duration, level="", direction="", acc=(-1.0, 1.0), events=None, force=0.0):
    return sst.TrialRecord("S01", strategy, condition, level, direction, outcome, duration, acc[0], acc[1],
                           0.5 if condition == "cable_pull" else math.nan, force, BW, events or {})


def _by_name(rows):
    return {r.name: r for r in rows}


def test_trial_time_mean_and_sd_against_table1():
    # N: 1.2, 1.3 -> mean 1.25 (Holmes 1.25), population SD 0.05 (Holmes 0.23: missed)
    rows = _by_name(sst.record_comparisons([_rec("N", "nominal", "success", 1.2), _rec("N", "nominal", "success", 1.3)],
                                           ("N",)))
    mean, sd = rows["N trial time mean, all [s]"], rows["N trial time SD, all [s]"]
    assert mean.ours == 1.25 and mean.published == ps.TABLE1["N"].trial_time_s[0] and mean.met
    assert abs(sd.ours - 0.05) < 1e-12 and sd.met is False
    assert rows["nominal failures [count]"].met


def test_failures_per_level_directions_delays_and_peak_force():
    ev_step = {"perturbation_onset": 1.0, "step": 1.5}
    ev_sit = {"perturbation_onset": 1.0, "sit": 1.4}
    recs = [_rec("QS", "cable_pull", "step", 2.0, "high", "forward", events=ev_step, force=0.4 * BW),
            _rec("QS", "cable_pull", "sit", 2.0, "high", "backward", events=ev_sit, force=0.3 * BW),
            _rec("QS", "cable_pull", "success", 2.0, "low", "backward", events={"perturbation_onset": 1.0}, force=0.2 * BW),
            _rec("QS", "foot_shift", "sit", 2.0)]
    rows = _by_name(sst.record_comparisons(recs, ("QS",)))
    assert rows["high pulls: failures [share]"].ours == 1.0 and not rows["high pulls: failures [share]"].met
    assert rows["low pulls: failures [share]"].ours == 0.0
    assert abs(rows["high pulls: peak force [body weight]"].ours - 0.35) < 1e-12
    assert rows["QS forward pulls: steps [share]"].ours == 1.0
    assert rows["QS backward pulls: sits [share]"].ours == 0.5  # one sit of two backward pulls
    assert abs(rows["QS pull -> step median [s]"].ours - 0.5) < 1e-12
    assert abs(rows["QS pull -> sit median [s]"].ours - 0.4) < 1e-12
    shift = rows["foot-shift failures [count]"]
    assert shift.ours == 1.0 and shift.met is False  # Holmes: no foot-shift trial failed
    assert "medium pulls: failures [share]" not in rows  # no medium pulls, no row


def test_acceleration_order_of_fig8():
    recs = [_rec("MT", "nominal", "success", 1.1, acc=(-2.0, 2.2)), _rec("N", "nominal", "success", 1.2, acc=(-1.3, 1.5)),
            _rec("QS", "nominal", "success", 2.2, acc=(-0.8, 0.6))]
    rows = _by_name(sst.record_comparisons(recs, ("N", "MT", "QS")))
    assert rows["a_x order MT > N > QS (max and |min|)"].met
    swapped = [_rec("MT", "nominal", "success", 1.1, acc=(-0.5, 0.5))] + recs[1:]
    assert not _by_name(sst.record_comparisons(swapped, ("N", "MT", "QS")))["a_x order MT > N > QS (max and |min|)"].met


def test_published_tallies_are_those_of_trials_csv(reference_dir):
    """TRIALS_BY_DIRECTION and TABLE3_PULLS recounted from the data set (InputBounds rows): the pull
    direction is the first word of ``notes`` (front/forward or back...), label 6 step, 7 sit."""
    import csv
    import re

    rows = [r for r in csv.DictReader(open(reference_dir / "trials.csv")) if r["basin_type"] == "InputBounds"]
    tally: dict = {}
    per_level: dict = {}
    for r in rows:
        if not r["condition"].startswith("pull"):
            continue
        word = re.split(r"[ ,\-]", r["notes"].strip().lower())[0]
        direction = "forward" if word in ("front", "forward") else "backward" if word.startswith("back") else word
        n, s, t = tally.get((r["strategy"], direction), (0, 0, 0))
        tally[(r["strategy"], direction)] = (n + 1, s + (r["label"] == "6"), t + (r["label"] == "7"))
        lv = {"pull_low": "low", "pull_med": "medium", "pull_high": "high"}[r["condition"]]
        n, f = per_level.get(lv, (0, 0))
        per_level[lv] = (n + 1, f + (r["label"] in ("6", "7")))
    assert tally == {(st, d): v for st, by in ps.TRIALS_BY_DIRECTION.items() for d, v in by.items()}
    assert per_level == ps.TABLE3_PULLS
    shifts = [r for r in rows if r["condition"].startswith("footshift")]
    assert shifts and all(r["label"] == "2" for r in shifts) and ps.FOOT_SHIFT_FAILURES == 0
