"""The calibration trials replayed through the live monitor: the online calibration of a profile."""

from __future__ import annotations

import numpy as np

from sts_monitor.core.body.online_com import OnlineComEstimator, SegmentModel
from sts_monitor.core.calibration.online_replay import _threshold, calibrate_online
from sts_monitor.core.calibration.pipeline import TrialInput
from sts_monitor.core.live.monitor import MonitorConfig
from live_trials import ORIGIN, make_profile, make_trial, marker_offsets


def _inputs(trial, tid: str) -> TrialInput:
    offs = marker_offsets("M")
    com = trial.pos + np.array(ORIGIN)
    markers = {k: com + v for k, v in offs.items() if k != "toe"}
    markers["toe"] = np.tile([ORIGIN[0], 0.03], (trial.t.size, 1))
    vis = {k: np.ones(trial.t.size, bool) for k in markers}
    cable_fx = np.zeros(trial.t.size)
    if trial.push_time is not None:
        w = (trial.t >= trial.push_time) & (trial.t <= trial.push_time + 0.25)
        cable_fx[w] = 150.0
    return TrialInput(trial_id=tid, subject="S99", strategy="N", condition="pull" if trial.push else "nominal",
                      outcome="success", marker_t=trial.t, markers=markers, visible=vis, cable_t=trial.t,
                      cable_fx=cable_fx)


def test_dilation_keeps_the_online_states_of_the_successes_inside() -> None:
    prof = make_profile()
    trials = [make_trial(s) for s in (0.95, 1.0, 1.05)] + [make_trial(1.0, push=1.0, push_at=0.5)]
    inputs = [_inputs(tr, f"S99_N_{i:02d}") for i, tr in enumerate(trials)]
    outcomes = {ti.trial_id: ("success", None) for ti in inputs}
    out, replayed = calibrate_online(prof, inputs, outcomes,
                                     lambda: OnlineComEstimator(SegmentModel.for_subject("M"), 480.0, 0.25, 0.03,
                                                                order=4), MonitorConfig())
    assert len(replayed) == 4 and all(r.rising for r in replayed)
    oc = out.strategies["N"].online
    assert oc is not None and oc.dilation.shape == (200,) and np.all(oc.dilation >= 1.0)
    # the pushed success left the box basin after its push: the sets there are widened, the early ones not
    pushed = replayed[3]
    worst = max(pushed.rising, key=lambda s: s.basin_gauge)
    assert 1.0 < worst.basin_gauge < 4.0 and oc.dilation[worst.basin_step] >= worst.basin_gauge
    # mid-rise, before the push (at 50 % of the motion), every success stayed inside: no dilation there
    assert np.all(oc.dilation[40:100] == 1.0)
    assert oc.step_height == 2.0  # no backward failure: backward exits stay sits


def test_step_height_threshold() -> None:
    assert _threshold([]) == 2.0
    assert _threshold([(0.5, False), (0.6, False)]) == 2.0
    # steps high in the rise, sits low: the midpoint between the classes
    assert abs(_threshold([(0.5, False), (0.7, False), (0.9, True), (0.95, True)]) - 0.8) < 1e-12
