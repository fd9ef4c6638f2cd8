"""The stream clock (sts_monitor.core.stamps): hand-checked rules and properties over arbitrary stamps."""

from __future__ import annotations

from hypothesis import assume, given, settings
from hypothesis import strategies as st

from sts_monitor.core.stamps import MAX_STAMP_NS, StampTimeline, StampVerdict

NS = 1_000_000_000
STEP = 2_083_333  # 480 Hz
T0 = 100 * NS


def stream(tl: StampTimeline, n: int, t0: int = T0) -> list[StampVerdict]:
    return [tl.check(t0 + i * STEP) for i in range(n)]


def test_rules_by_hand() -> None:
    tl = StampTimeline(NS)
    assert set(stream(tl, 10)) == {StampVerdict.ACCEPT}
    clock = tl.clock_ns
    assert tl.check(clock) is StampVerdict.DUPLICATE
    assert tl.check(clock - STEP) is StampVerdict.DUPLICATE
    assert tl.check(clock + 100 * NS) is StampVerdict.OFF_TIMELINE       # one stamp 100 s ahead
    assert tl.check(clock - 100 * NS) is StampVerdict.OFF_TIMELINE
    assert tl.check(-1) is StampVerdict.OUT_OF_RANGE
    assert tl.check(MAX_STAMP_NS) is StampVerdict.OUT_OF_RANGE           # sec = 2^31: not a Time
    assert tl.clock_ns == clock                                          # none of them moved the clock
    assert tl.check(clock + STEP) is StampVerdict.ACCEPT
    # a pause of 5 s: the first sample after it is off the timeline, the second resumes
    c = tl.clock_ns
    assert tl.check(c + 5 * NS) is StampVerdict.OFF_TIMELINE
    assert tl.check(c + 5 * NS + STEP) is StampVerdict.RESUME
    # the bag played again: five samples that follow one another 10 s back restart the stream
    c = tl.clock_ns
    verdicts = [tl.check(c - 10 * NS + i * STEP) for i in range(5)]
    assert verdicts == [StampVerdict.OFF_TIMELINE] * 4 + [StampVerdict.RESTART]
    # one stamp 0.5 s ahead (inside max_step) is accepted; the stream going on behind it is
    # five "duplicates" in a row, then a restart from there (not 0.5 s of silence)
    c = tl.clock_ns
    assert tl.check(c + NS // 2) is StampVerdict.ACCEPT
    verdicts = [tl.check(c + (i + 1) * STEP) for i in range(5)]
    assert verdicts == [StampVerdict.DUPLICATE] * 4 + [StampVerdict.RESTART]
    assert tl.check(c + 6 * STEP) is StampVerdict.ACCEPT


far = st.one_of(st.integers(-2 ** 63, 2 ** 63 - 1),
                st.integers(MAX_STAMP_NS, 2 ** 64),
                st.builds(lambda k: T0 + k, st.integers(NS + 1, 10 ** 6 * NS)),
                st.builds(lambda k: T0 - k, st.integers(NS + 1, T0 + NS)))


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 400), far), min_size=1, max_size=30))
def test_stray_stamps_interleaved_with_a_stream_never_move_its_clock(injections) -> None:
    """However many stray stamps (off the timeline: ahead, back, out of range) arrive between the
    samples of a live stream, each is refused and the stream goes on untouched — as long as no
    ``confirm`` of them follow one another (that is a stream of its own: kept apart here)."""
    stamps = sorted(s for _, s in injections)
    assume(all(b - a > NS for a, b in zip(stamps, stamps[1:])))
    assume(all(abs(s - T0) > 2 * NS for s in stamps))
    at: dict[int, list[int]] = {}
    for k, s in injections:
        at.setdefault(k, []).append(s)
    tl = StampTimeline(NS)
    for i in range(401):
        assert tl.check(T0 + i * STEP) is StampVerdict.ACCEPT
        for s in at.get(i, ()):
            assert tl.check(s) in (StampVerdict.OFF_TIMELINE, StampVerdict.OUT_OF_RANGE)
            assert tl.clock_ns == T0 + i * STEP


@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(-2 ** 64, 2 ** 64), max_size=200))
def test_the_clock_only_ever_holds_an_encodable_stamp(stamps) -> None:
    tl = StampTimeline(NS)
    for s in stamps:
        v = tl.check(s)
        if v is StampVerdict.OUT_OF_RANGE:
            assert not 0 <= s < MAX_STAMP_NS
        assert tl.clock_ns is None or 0 <= tl.clock_ns < MAX_STAMP_NS
        if v in (StampVerdict.ACCEPT, StampVerdict.RESUME, StampVerdict.RESTART):
            assert tl.clock_ns == s
