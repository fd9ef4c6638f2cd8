"""/diagnostics published from a thread of their own, so that no callback can hold them up.

A node's executor runs its callbacks one at a time. With the diagnostics on an executor timer, a
long callback or a backlog of queued messages (a burst of garbage on a loaded machine) delays the
timer by as much: the adversarial DDS test measured balance_monitor's /diagnostics silent for
0.93 s with a 0.5 s period at load ~11 (issue 13 asks for <= 0.6 s). Here the status is built and
published by a daemon thread on a fixed schedule (``period_s``, catching up without bursts after a
stall of the whole process), whatever the executor is doing: a silence is then bounded by the
period plus the operating system's and the GIL's scheduling delay, not by the callbacks.

So that a wedged executor is not hidden behind diagnostics that keep coming, the executor touches
:meth:`DiagnosticsThread.executor_alive` from a cheap timer (:meth:`watch_executor`); the status
builders get :meth:`executor_lag_s` and report an executor that has not run that timer for
:data:`EXECUTOR_STALL_S` at ERROR.

rclpy's ``Publisher.publish`` may be called from any thread (rcl_publish is thread safe per
publisher). The builders read the node's counters from this thread while the executor writes them:
:func:`snapshot` copies a counter dict safely.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

EXECUTOR_STALL_S = 2.0
"""An executor that has not run its watchdog timer for this long is reported stalled [s]."""
WATCHDOG_PERIOD_S = 0.1
"""Period of the executor watchdog timer [s]."""


def snapshot(counters: Mapping[str, int]) -> dict[str, int]:
    """A copy of a counter dict that another thread may be adding keys to.

    ``dict(d)`` of a dict (a Counter too) is one C-level copy under the GIL; the retry is for a
    mapping type whose copy runs Python code and can see a resize.
    """
    for _ in range(10):
        try:
            return dict(counters)
        except RuntimeError:  # "dictionary changed size during iteration"
            continue
    return {}


class DiagnosticsThread:
    """Calls ``publish()`` every ``period_s`` from a daemon thread until :meth:`stop`.

    Parameters
    ----------
    period_s : float
        Publishing period [s].
    publish : callable
        Builds and publishes one DiagnosticArray; an exception is passed to ``on_error`` and the
        schedule goes on.
    on_error : callable, optional
        Receives an exception of ``publish`` (count it; it must not raise).
    name : str
        Thread name (shows in ``py-spy`` / ``top -H``).
    """

    def __init__(self, period_s: float, publish: Callable[[], None],
                 on_error: Callable[[BaseException], None] | None = None, name: str = "diagnostics") -> None:
        if not period_s > 0:
            raise ValueError(f"period_s={period_s!r} must be positive")
        self.period_s = float(period_s)
        self._publish = publish
        self._on_error = on_error
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._alive = time.monotonic()
        self.published = 0
        self.errors = 0
        self.longest_gap_s = 0.0
        self.longest_gap_cpu_s = 0.0  # CPU time the whole process got during that gap
        self.gaps_over_0_6_s = 0  # gaps between two publishes longer than 0.6 s (issue 13's bound)
        self._last: float | None = None
        self._last_cpu = 0.0

    # -- executor watchdog ------------------------------------------------------------------
    def executor_alive(self) -> None:
        """Called from the executor (a timer): it is running callbacks."""
        self._alive = time.monotonic()

    def executor_lag_s(self) -> float:
        """Seconds since the executor last ran :meth:`executor_alive`."""
        return time.monotonic() - self._alive

    def watch_executor(self, node: Any, wrap: Callable[[Callable[[], None]], Callable[[], None]] | None = None) -> Any:
        """Create the watchdog timer on ``node``'s executor (``wrap``: e.g. a callback guard)."""
        self._alive = time.monotonic()
        cb = self.executor_alive if wrap is None else wrap(self.executor_alive)
        return node.create_timer(WATCHDOG_PERIOD_S, cb)

    # -- thread -----------------------------------------------------------------------------
    def start(self) -> DiagnosticsThread:
        """Publish once now, in the caller's thread (the node reports its state at once, and the
        first publish's one-time costs, ~1 s of lazy imports and type-support loading on a loaded
        machine, are paid before the schedule starts), then every ``period_s`` from the thread."""
        self._publish_once(time.monotonic(), time.process_time(), first=True)
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop publishing (idempotent); waits for a publish under way."""
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)

    @property
    def running(self) -> bool:
        return self._thread.is_alive() and not self._stop.is_set()

    def _publish_once(self, now: float, cpu: float, first: bool = False) -> None:
        try:
            self._publish()
            self.published += 1
        except Exception as exc:  # a failed publish must not end the schedule
            self.errors += 1
            if self._on_error is not None:
                try:
                    self._on_error(exc)
                except Exception:
                    pass
        if first:  # gaps count from the end of the first publish
            now, cpu = time.monotonic(), time.process_time()
        elif self._last is not None:
            gap = now - self._last
            if gap > self.longest_gap_s:
                self.longest_gap_s, self.longest_gap_cpu_s = gap, cpu - self._last_cpu
            self.gaps_over_0_6_s += gap > 0.6
        self._last, self._last_cpu = now, cpu

    def _run(self) -> None:
        due = time.monotonic() + self.period_s
        while not self._stop.wait(max(0.0, due - time.monotonic())):
            now = time.monotonic()
            self._publish_once(now, time.process_time())
            due += self.period_s
            if due < now:  # the whole process was stalled: resume the schedule, no burst
                due = now + self.period_s
