"""The live simulated subject steps exactly the synthesiser's dynamics (sts_monitor.core.synth.perturbed_trial).

Stepping frame by frame with the cable force looked up per integration step must reproduce the
synthesiser's batch simulation of the same trial and pull: the same joint angles (to rounding)
and the same outcome and events. Uses the quick initial paths, no optimisation.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")
pytest.importorskip("sts_monitor_msgs.msg", reason="sts_monitor_msgs is not built (run `make setup`)")

from sts_monitor.core.rig import cable_pull as cp  # noqa: E402
from sts_monitor.core.synth import perturbed_trial as pt  # noqa: E402
from sts_monitor.core.synth import session_simulation as ss  # noqa: E402
from sts_monitor.core.synth import motion as mot  # noqa: E402
from sts_monitor.core.synth import three_link_model as tlm  # noqa: E402
from sts_monitor.errors import StsMonitorError  # noqa: E402
from sts_monitor.ros.simulated_subject_node import TrialStepper  # noqa: E402


@pytest.fixture(scope="module")
def setup():
    body = tlm.make_body("M", 1.70, 70.0)
    paths = mot.initial_paths(body, mot.thighs_horizontal_seat_height(body), duration=1.6)
    return body, paths, ss.nominal_events(body, paths)


@pytest.mark.parametrize("peak, direction, at", [(250.0, "backward", 0.5)])
def test_live_stepping_equals_batch_simulation(setup, peak, direction, at) -> None:
    body, paths, ev = setup
    spec = pt.TrialSpec("t", paths, ev, scale=1.0, pre=0.3)
    pull = None if peak is None else cp.CablePull(round(spec.true_onset + at * spec.true_duration, 6), peak, direction)
    spec.pull = pull
    batch = pt.simulate_trials(body, [spec])[0]
    live_spec = pt.TrialSpec("t", paths, ev, scale=1.0, pre=0.3)
    stepper = TrialStepper(body, 240.0)
    tr = stepper.start("t", "N", live_spec, t0_wall=1000.0)
    force = (lambda tw: 0.0) if pull is None else (lambda tw: float(pull.net_force(np.array([tw - 1000.0]))[0]))
    while not stepper.done(tr):
        stepper.step_frame(tr, force)
    live = stepper.finish(tr)
    m = min(len(batch.t), len(live.t))
    assert m > 400
    np.testing.assert_allclose(live.theta[:m], batch.theta[:m], atol=1e-9)
    np.testing.assert_allclose(live.cable[:m], batch.cable[:m], atol=1e-9)
    assert live.outcome == batch.outcome
    for k in set(batch.events) - {"end", "perturbation_onset"}:
        assert live.events[k] == pytest.approx(batch.events[k]), k


def test_frame_rate_must_divide_480() -> None:
    with pytest.raises(StsMonitorError, match="frame_rate"):
        TrialStepper(tlm.make_body("M", 1.70, 70.0), 250.0)


def test_the_live_foot_moves_after_a_forward_step() -> None:
    """A high forward pull makes the live subject step: its foot markers stay put until the step
    starts and have moved the 0.0762 m of Holmes's step rule a step_delay later. The motion is the
    quick initial one re-timed so the trunk leans first (feasible with the feet 8 cm back, as in
    test/core/synth/test_outcomes.py, with its strong subject: under Anderson et al.'s strength a
    0.9-strength subject cannot track this hand-made motion and sits back before the pull acts)."""
    from types import SimpleNamespace

    from sts_monitor.ros.simulated_subject_node import SimulatedSubject

    body = tlm.make_body("M", 1.85, 80.0, 2.0)
    seat = mot.thighs_horizontal_seat_height(body)
    quick = mot.initial_paths(body, seat, -0.08, 1.6)
    shape = ([0.05, 0.20, 0.30, 0.45, 0.60, 0.80, 1.0], [0.20, 0.30, 0.40, 0.50, 0.65, 0.80, 1.0],
             [0.00, 0.10, 0.20, 0.35, 0.55, 0.75, 1.0])
    paths = mot.MotionPaths([mot.T_SIT_END + 0.05 + 1.6 * np.array(x) for x in shape], quick.values, seat, quick.postures)
    spec = pt.TrialSpec("t", paths, ss.nominal_events(body, paths), scale=1.0, pre=0.3)
    spec.pull = cp.CablePull(round(spec.true_onset + 0.5 * spec.true_duration, 6), cp.peak_for_level("high", 80.0), "forward")
    stepper = TrialStepper(body, 240.0)
    tr = stepper.start("t", "N", spec, t0_wall=1000.0)
    force = lambda tw: float(spec.pull.net_force(np.array([tw - 1000.0]))[0])  # noqa: E731
    while not stepper.done(tr):
        stepper.step_frame(tr, force)
    assert tr.lost_at is not None and tr.lost_dir > 0 and not tr.sat_back
    fake = SimpleNamespace(body=body, rules=stepper.rules)
    start = tr.lost_at + float(tr.sim.react[0])
    before = SimulatedSubject._foot_offset(fake, tr, start - 0.05)
    after = SimulatedSubject._foot_offset(fake, tr, start + stepper.rules.step_delay + 0.01)
    assert np.allclose(before, 0.0)
    assert np.hypot(*after) >= pt.STEP_DISTANCE
