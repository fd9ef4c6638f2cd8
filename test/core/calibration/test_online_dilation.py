"""Per-set dilation of the online judgement from the calibration replay (issue 18)."""

from __future__ import annotations

import numpy as np
import pytest

from sts_monitor.core.calibration.online_dilation import JudgedTrial, debounced, dilation_factors


def test_debounced_is_the_running_minimum_over_the_enter_run() -> None:
    g = np.array([0.5, 1.4, 0.9, 1.3, 1.2, 1.1, np.nan, 0.2])
    assert debounced(g, 1).tolist() == pytest.approx([0.5, 1.4, 0.9, 1.3, 1.2, 1.1, 0.0, 0.2])
    # a DANGER needs 3 samples outside: the single 1.4 does not count, the run 1.3, 1.2, 1.1 does
    assert debounced(g, 3)[2:].tolist() == pytest.approx([0.5, 0.9, 0.9, 1.1, 0.0, 0.0])


def test_successes_set_the_factors_failures_do_not() -> None:
    steps = np.repeat(np.arange(10), 4)
    ok = JudgedTrial(steps, np.full(40, 0.6), True)
    out = np.full(40, 0.6)
    out[20:24] = 1.5   # this success leaves set 5 for 4 samples
    wide = JudgedTrial(steps, out, True)
    fail = JudgedTrial(steps, np.full(40, 3.0), False)
    s = dilation_factors([ok, wide, fail], n_sets=20, enter=3, spread=1, margin=0.0)
    assert s[5] == pytest.approx(1.5) and s[4] == pytest.approx(1.5) and s[6] == pytest.approx(1.5)
    assert np.all(s[[0, 1, 2, 3, 7, 8, 9]] == 1.0)  # never below 1 (the successes were inside)
    assert np.all(s[10:] == 1.0)                      # sets no trial visited keep their size
    # the failure alone changes nothing
    assert np.all(dilation_factors([fail], n_sets=20) == 1.0)
    # the quantile ignores the one wide success of two at 0.0 ... and caps
    assert dilation_factors([ok, wide], 20, enter=3, spread=0, margin=0.0, quantile=0.0)[5] == 1.0
    assert dilation_factors([JudgedTrial(steps, np.full(40, 9.0), True)], 20, cap=4.0).max() == 4.0
