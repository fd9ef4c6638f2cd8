"""The monitor's input guard (core/live/input_guard.py): stray stamps, absurd values and resets are
UNKNOWN, never OK, until the subject is seen seated again (issue 13, items 2, 5 and 10)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import Phase as HypothesisPhase
from hypothesis import given, settings
from hypothesis import strategies as st

from sts_monitor.core.live.input_guard import PlausibilityLimits, implausible_com
from sts_monitor.core.live.monitor import BalanceMonitor, MonitorOutput
from sts_monitor.core.stamps import MAX_STAMP_NS
from sts_monitor.core.vocabulary import EventKind, RiskLevel
from live_trials import ORIGIN, make_profile, make_trial

NS = 1_000_000_000
T0 = 5 * NS
PROFILE = make_profile()
TRIAL = make_trial(1.0, push=8.0)
STAMPS = [T0 + int(round(t * NS)) for t in TRIAL.t]


def sample(i: int) -> tuple[list[float], list[float], list[float]]:
    return list(TRIAL.pos[i] + ORIGIN), list(TRIAL.vel[i]), list(TRIAL.acc[i])


def clean_run() -> list[MonitorOutput]:
    mon = BalanceMonitor(PROFILE, "N")
    return [mon.on_com(STAMPS[i], *sample(i), True, 0.0, "S99", "world") for i in range(len(STAMPS))]


CLEAN = clean_run()
FAST = [HypothesisPhase.explicit, HypothesisPhase.generate]  # whole trials per example: no shrinking
ONSET = next(i for i, o in enumerate(CLEAN) if any(e.kind == EventKind.ONSET for e in o.events))


def test_the_clean_trial_is_judged_and_ends_standing_ok() -> None:
    levels = [o.state.risk_level for o in CLEAN]
    assert RiskLevel.DANGER in levels and levels[-1] == RiskLevel.OK


value = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e300, -1e308, 0.0, 0.4]))
stray_stamp = st.one_of(st.integers(-2 ** 63, -1), st.integers(MAX_STAMP_NS, 2 ** 64),
                        st.integers(int(1.01 * NS), 10 ** 6 * NS).map(lambda d: STAMPS[-1] + d),
                        st.integers(int(1.01 * NS) + 4 * NS, 10 ** 6 * NS).map(lambda d: max(0, STAMPS[0] - d)))


@settings(max_examples=10, deadline=None, phases=FAST)
@given(at=st.integers(ONSET, len(STAMPS) - 1), stamps=st.lists(stray_stamp, min_size=1, max_size=4),
       values=st.lists(st.tuples(value, value, value, value, value, value), min_size=4, max_size=4),
       lag=value)
def test_stray_stamps_during_the_rise_never_give_ok_again(at, stamps, values, lag) -> None:
    """Up to four messages with a stamp off the timeline (far ahead, far back, not a ROS Time) and
    any values, sent in the middle of the rise: the monitor keeps the samples before them as they
    were, never dies, and reports nothing OK for the rest of the trial (the subject is never seen
    seated again in it)."""
    mon = BalanceMonitor(PROFILE, "N")
    outs = []
    for i in range(len(STAMPS)):
        if i == at:
            for s, (px, py, vx, vy, ax, ay) in zip(stamps, values):
                outs.append(mon.on_com(s, [px, py], [vx, vy], [ax, ay], True, lag, "S99", "world"))
        outs.append(mon.on_com(STAMPS[i], *sample(i), True, 0.0, "S99", "world"))
    assert [repr(o.state) for o in outs[:at]] == [repr(o.state) for o in CLEAN[:at]]  # NaN-safe
    after = [o.state for o in outs[at:] if o.state is not None]
    assert after and all(s.risk_level != RiskLevel.OK for s in after)
    assert mon.counters["stamp_jump"] + mon.counters["bad_stamp"] >= 1


@settings(max_examples=10, deadline=None, phases=FAST)
@given(at=st.integers(ONSET, len(STAMPS) - 1),
       bad=st.sampled_from(["velocity", "acceleration", "position", "lag"]),
       huge=st.sampled_from([60.0, 1e10, 1e308, -1e308]))
def test_an_absurd_sample_during_the_rise_is_unknown_and_never_ok_again(at, bad, huge) -> None:
    """One finite but physically absurd CoM sample (issue 13, item 10): UNKNOWN, counted, and no OK
    until the subject is seen seated again."""
    mon = BalanceMonitor(PROFILE, "N")
    outs = []
    for i in range(len(STAMPS)):
        p, v, a = sample(i)
        lag = 0.0
        if i == at:
            if bad == "velocity":
                v = [v[0], huge]
            elif bad == "acceleration":
                a = [huge, a[1]]
            elif bad == "position":
                p = [p[0], p[1] + abs(huge)]
            else:
                lag = abs(huge)
        outs.append(mon.on_com(STAMPS[i], p, v, a, True, lag, "S99", "world"))
    assert outs[at].state is not None and outs[at].state.risk_level == RiskLevel.UNKNOWN
    assert mon.counters[f"implausible_{bad}"] == 1
    assert all(o.state.risk_level != RiskLevel.OK for o in outs[at:])


def test_a_stray_stamp_while_seated_costs_seen_seated_s_of_unknown() -> None:
    """Seated and still: a message stamped 100 s ahead makes the judgement UNKNOWN for seen_seated_s
    (0.1 s), then OK again; the stream is not restarted."""
    mon = BalanceMonitor(PROFILE, "N")
    at = ONSET // 2
    outs = []
    for i in range(ONSET):
        if i == at:
            assert mon.on_com(STAMPS[i] + 100 * NS, *sample(i), True, 0.0, "S99", "world").state is None
        outs.append(mon.on_com(STAMPS[i], *sample(i), True, 0.0, "S99", "world"))
    levels = [o.state.risk_level for o in outs]
    held = int(0.1 * 480)
    assert levels[at - 1] == RiskLevel.OK
    assert all(lv == RiskLevel.UNKNOWN for lv in levels[at:at + held])
    assert all(lv == RiskLevel.OK for lv in levels[at + held + 1:])
    assert mon.counters["stamp_jump"] == 1 and mon.counters["restarts"] == 0
    assert outs[at].alert is not None and outs[at].alert.level == RiskLevel.UNKNOWN


def test_implausible_com_limits_by_hand() -> None:
    L = PlausibilityLimits()
    assert implausible_com((0.1, 0.8), (0.9, 0.5), (3.0, -2.0), 0.03, L) == ("", "")
    assert implausible_com((0.1, 0.8), (5.1, 0.5), (0, 0), 0.03, L)[0] == "implausible_velocity"
    assert implausible_com((0.1, 0.8), (0, 0), (0, 51.0), 0.03, L)[0] == "implausible_acceleration"
    assert implausible_com((0.1, 2.6), (0, 0), (0, 0), 0.03, L)[0] == "implausible_position"
    assert implausible_com((0.1, 0.8), (0, 0), (0, 0), 1e300, L)[0] == "implausible_lag"
    assert implausible_com((0.1, 0.8), (0, 0), (0, 0), math.nan, L)[0] == "implausible_lag"


@pytest.mark.parametrize("kind,value", [("cable", 1e6), ("seat", -5000.0), ("toe", 1e308)])
def test_absurd_side_values_are_dropped_and_counted(kind: str, value: float) -> None:
    mon = BalanceMonitor(PROFILE, "N")
    getattr(mon, {"cable": "on_cable_force", "seat": "on_seat_force", "toe": "on_toe"}[kind])(T0, value)
    assert mon.counters[f"implausible_{kind}"] == 1
    mon.on_cable_force(T0, math.nan)
    assert mon.counters["invalid_cable"] == 1
    assert np.isfinite(STAMPS[0])


def test_an_implausible_lag_leaves_the_segmentation_stream_alone() -> None:
    """A garbage filter_lag (1e300, NaN) is UNKNOWN for its sample but does not restart the monitor's
    smoothed segmentation copy (which would cost a window of 'warming up' after every such message)."""
    mon = BalanceMonitor(PROFILE, "N")
    for i in range(ONSET // 2):
        mon.on_com(STAMPS[i], *sample(i), True, 0.03, "S99", "world")
    warm = mon.counters["segmentation_warming_up"]
    i = ONSET // 2
    for k, lag in enumerate((1e300, math.nan, -1.0)):
        out = mon.on_com(STAMPS[i] + (k + 1) * 400_000, *sample(i), True, lag, "S99", "world")
        assert out.state is not None and out.state.risk_level == RiskLevel.UNKNOWN
    for j in range(i + 1, i + 20):
        mon.on_com(STAMPS[j], *sample(j), True, 0.03, "S99", "world")
    assert mon.counters["segmentation_warming_up"] == warm
    assert mon.counters["implausible_lag"] == 3
