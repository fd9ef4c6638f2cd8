"""The clock of a sample stream: its own stamps, never the wall clock, so a replay follows it exactly.

A live node and ``sts-monitor replay`` must judge the same bag bit for bit, so "the clock" a stamp is
checked against cannot be the receive time (a replay has none, and a live receive time differs run
to run). It is the stream's own monotonic progress: the stamp of the last sample accepted.

Rules (:meth:`StampTimeline.check`), with ``max_step`` the largest stamp step that still continues
the stream (``restart_jump_s``, default 1 s):

* ``0 < stamp - clock <= max_step``: the sample continues the stream (ACCEPT);
* ``-max_step <= stamp - clock <= 0``: a duplicate or a sample overtaken in transport (DUPLICATE,
  dropped) — unless ``confirm_back`` (5) such samples follow one another: then one stamp had pushed
  the clock ahead by less than ``max_step`` and the stream goes on behind it (RESTART, so a small
  forward jump costs five samples, not ``max_step`` of silence);
* anything further away, ahead or back, is OFF_TIMELINE: dropped and counted, the clock does not
  move. One sample stamped 100 s in the future therefore cannot restart the stream (issue 13,
  item 2); the monitor takes it as a doubt (UNKNOWN until the subject is seen seated again,
  :mod:`sts_monitor.core.live.input_guard`);
* off-timeline samples that follow one another (each step in ``(0, max_step]``) are a candidate
  timeline. Ahead of the clock, ``confirm_ahead`` (2) of them are the stream going on after a pause
  (RESUME: accepted, nothing is reset; the caller's gap rules apply); behind it, ``confirm_back``
  (5) of them are a new stream (a bag restarted, a clock set back: RESTART, the caller restarts
  its stream state on it). A sample that continues the old timeline in between discards the
  candidate, so a fake stream interleaved with the real one never takes over. A pause longer than
  ``max_step`` therefore costs its first sample.

Stamps outside ``[0, MAX_STAMP_NS)`` (before the epoch, or beyond a ``builtin_interfaces/Time``'s
int32 seconds) are never accepted (OUT_OF_RANGE): the outputs carry the input stamp and must stay
encodable.
"""

from __future__ import annotations

import enum

MAX_STAMP_NS = (2 ** 31) * 1_000_000_000
"""One past the largest stamp a ``builtin_interfaces/Time`` (int32 seconds) can carry [ns]."""


class StampVerdict(enum.Enum):
    """What :meth:`StampTimeline.check` decided about one stamp."""

    ACCEPT = "accept"
    RESUME = "resume"
    DUPLICATE = "duplicate"
    OFF_TIMELINE = "off_timeline"
    RESTART = "restart"
    OUT_OF_RANGE = "out_of_range"


class StampTimeline:
    """The stream clock of one sample stream (module docstring).

    Parameters
    ----------
    max_step_ns : int
        The largest stamp step, ahead or back, that still belongs to the stream [ns].
    confirm_ahead, confirm_back : int
        Off-timeline samples, following one another, that resume the stream after a pause (ahead of
        the clock) or restart it (behind the clock).
    """

    def __init__(self, max_step_ns: int, confirm_ahead: int = 2, confirm_back: int = 5) -> None:
        if max_step_ns <= 0 or confirm_ahead < 1 or confirm_back < 1:
            raise ValueError("StampTimeline needs max_step_ns > 0 and confirmations >= 1, got "
                             f"{max_step_ns}, {confirm_ahead}, {confirm_back}")
        self.max_step_ns = int(max_step_ns)
        self.confirm_ahead, self.confirm_back = int(confirm_ahead), int(confirm_back)
        self.clock_ns: int | None = None
        self._candidate: list[int] = []

    def reset(self) -> None:
        """Forget the clock: the next stamp in range starts the stream."""
        self.clock_ns = None
        self._candidate.clear()

    def check(self, stamp_ns: int) -> StampVerdict:
        """Classify ``stamp_ns`` and advance the clock when it is accepted (module docstring)."""
        if not 0 <= stamp_ns < MAX_STAMP_NS:
            return StampVerdict.OUT_OF_RANGE
        clock = self.clock_ns
        if clock is None:
            self.clock_ns = stamp_ns
            return StampVerdict.ACCEPT
        d = stamp_ns - clock
        if 0 < d <= self.max_step_ns:
            self.clock_ns = stamp_ns
            self._candidate.clear()
            return StampVerdict.ACCEPT
        if d == 0:
            return StampVerdict.DUPLICATE
        if -self.max_step_ns <= d < 0:
            return self._behind(stamp_ns, clock)
        cand = self._candidate
        if cand and 0 < stamp_ns - cand[-1] <= self.max_step_ns:
            cand.append(stamp_ns)
        else:
            cand[:] = [stamp_ns]
        ahead = cand[0] > clock
        if len(cand) >= (self.confirm_ahead if ahead else self.confirm_back):
            cand.clear()
            self.clock_ns = stamp_ns
            return StampVerdict.RESUME if ahead else StampVerdict.RESTART
        return StampVerdict.OFF_TIMELINE

    def _behind(self, stamp_ns: int, clock: int) -> StampVerdict:
        """A stamp less than ``max_step`` behind the clock: overtaken in transport (DUPLICATE), unless
        ``confirm_back`` of them follow one another (the clock had been pushed ahead by a stamp
        that jumped forward by less than ``max_step``): then the stream goes on from there (RESTART)."""
        cand = self._candidate
        if cand and cand[0] < clock and 0 < stamp_ns - cand[-1] <= self.max_step_ns:
            cand.append(stamp_ns)
        else:
            cand[:] = [stamp_ns]
        if len(cand) >= self.confirm_back:
            cand.clear()
            self.clock_ns = stamp_ns
            return StampVerdict.RESTART
        return StampVerdict.DUPLICATE
