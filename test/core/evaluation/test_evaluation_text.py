"""The evaluation in words: no raw nan/None, undefined figures said in words, caught failures with their lead."""

from __future__ import annotations

import numpy as np

from sts_monitor.core.evaluation.ground_truth import TrialTruth
from sts_monitor.core.evaluation.session_scores import score_session
from sts_monitor.core.evaluation.summary_text import caught_failures, describe
from sts_monitor.core.evaluation.track import MonitorTrack

S = 1_000_000_000


def _track(t, level, phase, failure):
    n = len(t)
    return MonitorTrack.from_arrays({
        "stamp_ns": (t * S).round().astype(np.int64), "phase": phase, "level": level, "failure": failure,
        "margin": np.full(n, np.nan), "percent": np.full(n, np.nan), "duration": np.full(n, np.nan),
        "state": np.full((n, 4), np.nan), "map_margin_forward": np.full(n, np.nan),
        "map_margin_backward": np.full(n, np.nan), "map_stable": np.zeros(n, bool), "latency": np.full(n, np.nan),
        "trial_id": np.array(["x"] * n)})


def test_describe_in_words() -> None:
    t = np.arange(0, 21, 0.01)
    level = np.where((t > 2.6) & (t < 3.5), 2, 0)
    phase = np.where((t > 1.2) & (t < 3.0), 1, 0)
    trials = [TrialTruth("S01_N_pull_high_bac_02", "S01", "N", "cable_pull", "step", 0, 10 * S, failure_ns=3 * S),
              TrialTruth("S01_QS_nominal_01", "S01", "QS", "nominal", "success", 11 * S, 20 * S)]
    lines = describe(score_session(trials, _track(t, level, phase, np.where(level == 2, 1, 0)), 0.12))
    text = "\n".join(lines)
    assert "nan" not in text.lower() and "None" not in text
    assert "1 of 1 failure caught" in text and "DANGER 0.39 s before the step (predicted step)" in text
    assert "no failure to catch in these trials" in text  # QS has none
    assert "the monitor never saw this rise start" in text  # the QS trial was never RISING
    assert "1 success, 1 step, 0 sits" in text


def test_catches_are_timed_from_the_pull_and_named_in_short() -> None:
    # DANGER from 2.61 s; the pull started at 2.5 s and the step at 3.0 s: 0.39 s ahead, 0.11 s after the pull
    t = np.arange(0, 21, 0.01)
    level = np.where((t > 2.6) & (t < 3.5), 2, 0)
    phase = np.where((t > 1.2) & (t < 3.0), 1, 0)
    caught = TrialTruth("S01_N_pull_high_bac_02", "S01", "N", "cable_pull", "step", 0, 10 * S, failure_ns=3 * S,
                        perturbation_ns=int(2.5 * S))
    late = TrialTruth("S01_MT_pull_high_bac_02", "S01", "MT", "cable_pull", "sit", 11 * S, 20 * S,
                      failure_ns=15 * S, perturbation_ns=int(14.5 * S))
    scores = score_session([caught, late], _track(t, level, phase, np.where(level == 2, 1, 0)), 0.12)
    text = "\n".join(describe(scores))
    assert "raised 0.11 s after the pull started; the step came 0.50 s after the pull" in text
    assert "1 of these 1 pulled catches were raised after the pull had started (110 ms after" in text
    short = caught_failures(scores)
    assert short.startswith("1 of 2 failures caught before it happened: ")
    assert "S01_N_pull_high_bac_02 (step) caught 0.39 s before it happened, 0.11 s after the pull started (right mode)" in short
    assert "S01_MT_pull_high_bac_02 (sit) missed" in short
