"""/diagnostics from a thread of their own (issue 13: balance_monitor's were silent for 0.93 s behind its
callbacks): they keep coming while the "executor" is busy in one long callback, a failing publish does
not end them, a stalled executor is reported, and balance_monitor's status says when it is not judging."""

from __future__ import annotations

import time
from collections import Counter

import pytest

pytest.importorskip("diagnostic_msgs.msg", reason="rclpy messages are not installed (run `make setup`)")

from sts_monitor.core.live.monitor import BalanceMonitor  # noqa: E402
from sts_monitor.ros_support.balance_diagnostics import balance_monitor_status  # noqa: E402
from sts_monitor.ros_support.diagnostics_thread import EXECUTOR_STALL_S, DiagnosticsThread, snapshot  # noqa: E402
from sts_monitor.ros_support.node_common import LatencyStats  # noqa: E402
from live_trials import make_profile  # noqa: E402


def _busy(seconds: float) -> None:
    end = time.monotonic() + seconds
    x = 0
    while time.monotonic() < end:  # pure Python: holds the GIL but for the interpreter's switches
        x += 1


def test_it_publishes_while_one_callback_holds_the_thread_that_would_run_a_timer() -> None:
    stamps: list[float] = []
    d = DiagnosticsThread(0.05, lambda: stamps.append(time.monotonic())).start()
    try:
        assert len(stamps) == 1  # once at start, in the caller's thread
        t0 = time.monotonic()
        _busy(2.0)  # an executor timer could not fire during this
        during = [t for t in stamps if t > t0]
    finally:
        d.stop()
    n = len(stamps)
    time.sleep(0.2)
    assert during, "no diagnostics while the callback ran"
    assert len(stamps) == n and not d.running  # stopped means stopped


def test_a_failing_publish_is_counted_and_the_schedule_goes_on() -> None:
    calls: list[int] = []
    errors: list[BaseException] = []

    def publish() -> None:
        calls.append(1)
        if len(calls) % 2:
            raise RuntimeError("publisher gone")

    d = DiagnosticsThread(0.02, publish, errors.append).start()
    deadline = time.monotonic() + 30
    while len(calls) < 6 and time.monotonic() < deadline:
        time.sleep(0.02)
    d.stop()
    assert len(calls) >= 6 and d.errors >= 3 and len(errors) == d.errors and d.published >= 2


def test_the_executor_lag_grows_until_the_executor_runs_again() -> None:
    d = DiagnosticsThread(10.0, lambda: None)
    d.executor_alive()
    time.sleep(0.05)
    assert d.executor_lag_s() >= 0.05
    d.executor_alive()
    assert d.executor_lag_s() < 0.05
    with pytest.raises(ValueError):
        DiagnosticsThread(0.0, lambda: None)


def test_snapshot_copies_a_counter() -> None:
    c: Counter[str] = Counter(a=1)
    s = snapshot(c)
    c["b"] += 1
    assert s == {"a": 1}


def test_the_monitor_status_says_when_it_is_not_judging() -> None:
    lat = LatencyStats()
    st = balance_monitor_status(None, lat, 0.0, "", "not configured", "", "unconfigured")
    assert st.level == st.ERROR and "not judging" in st.message
    mon = BalanceMonitor(make_profile(), "N")
    assert balance_monitor_status(mon, lat, 0.0, "p.npz", "loaded", "", "inactive").level == st.ERROR
    mon.counters["ignored_inactive"] = 60  # inputs while inactive are no problem of the data
    assert balance_monitor_status(mon, lat, 480.0, "p.npz", "loaded", "", "active").level == st.OK
    mon.counters["undecodable_com"] = 1
    warn = balance_monitor_status(mon, lat, 480.0, "p.npz", "loaded", "", "active")
    assert warn.level == st.WARN and "undecodable_com=1" in warn.message
    stalled = balance_monitor_status(mon, lat, 0.0, "p.npz", "loaded", "", "active", EXECUTOR_STALL_S + 1)
    assert stalled.level == st.ERROR and "executor stalled" in stalled.message
