"""Field checks and size caps of sts_monitor.messages.validation, in the codecs and the shared pipeline."""

from __future__ import annotations

import math
import struct
from collections import Counter
from types import SimpleNamespace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sts_monitor.core.live.monitor import BalanceMonitor
from sts_monitor.messages import cdr
from sts_monitor.messages.pipeline import feed_cable, judge_com_fields
from sts_monitor.messages.validation import MAX_MARKERS, MessageRejected, stamp_problem
from live_trials import make_profile


def _str(s: bytes) -> bytes:
    return struct.pack("<I", len(s) + 1) + s + b"\x00"


def marker_set_bytes(n: int) -> bytes:
    """A well-formed MarkerSet of n markers (little-endian CDR, hand-laid)."""
    out = bytearray(b"\x00\x01\x00\x00" + struct.pack("<iI", 100, 0))
    out += _str(b"world")
    out += b"\x00" * ((-(len(out) - 4)) % 4) + _str(b"S99")
    out += b"\x00" * ((-(len(out) - 4)) % 4) + struct.pack("<I", n)
    for i in range(n):
        out += b"\x00" * ((-(len(out) - 4)) % 4) + _str(b"m%d" % i)
    out += b"\x00" * ((-(len(out) - 4)) % 4) + struct.pack("<I", n)
    out += b"\x00" * ((-(len(out) - 4)) % 8) + struct.pack(f"<{3 * n}d", *([0.1] * 3 * n))
    out += struct.pack("<I", n) + b"\x01" * n
    return bytes(out)


def test_stamp_problems() -> None:
    assert stamp_problem(5, 0) == "" and stamp_problem(2 ** 31 - 1, 10 ** 9 - 1) == ""
    assert "nanosec" in stamp_problem(2 ** 31 - 1, 2 ** 32 - 1)
    assert "before 1970" in stamp_problem(-1, 0)


def test_an_oversized_marker_set_is_refused_before_any_decoding() -> None:
    assert len(cdr.decode_marker_set(marker_set_bytes(MAX_MARKERS)).names) == MAX_MARKERS
    big = marker_set_bytes(100_000)  # issue 13, item 11: stalled both nodes ~0.5 s in the fallback decoder
    with pytest.raises(MessageRejected, match=r"MarkerSet of \d+ bytes"):  # refused on its length, not parsed
        cdr.decode_marker_set(big)
    with pytest.raises(MessageRejected):
        cdr.decode_marker_set(marker_set_bytes(MAX_MARKERS + 1))
    with pytest.raises(MessageRejected):
        cdr.decode_com_state(b"\x00\x01\x00\x00" + bytes(10_000))


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400))
def test_random_bytes_are_a_cdr_error_or_a_message_never_anything_else(data: bytes) -> None:
    for decode in (cdr.decode_com_state, cdr.decode_marker_set, cdr.decode_balance_state):
        try:
            decode(b"\x00\x01\x00\x00" + data)
        except (cdr.CdrError, MessageRejected):
            pass


def test_a_com_state_that_is_no_time_is_refused_counted_and_a_doubt() -> None:
    mon = BalanceMonitor(make_profile(), "N")
    f = cdr.ComFields(2 ** 31 - 1, 2 ** 32 - 1, "world", (0.1, 0, 0.8), (0, 0, 0), (0, 0, 0), True, 0, 0.03, "S99")
    assert judge_com_fields(mon, f).state is None
    assert mon.counters["rejected_com"] == 1 and not mon.guard.seated.seen
    assert "refused" in mon.guard.seated.cause


def test_a_cable_force_that_is_no_time_is_refused_and_counted() -> None:
    mon = BalanceMonitor(make_profile(), "N")
    msg = SimpleNamespace(header=SimpleNamespace(frame_id="world", stamp=SimpleNamespace(sec=5, nanosec=2 ** 32 - 1)),
                          wrench=SimpleNamespace(force=SimpleNamespace(x=19.6, z=0.0)))
    feed_cable(mon, msg)
    assert mon.counters["rejected_cable"] == 1
    msg.header.stamp.nanosec = 0
    msg.wrench.force.x = math.inf
    feed_cable(mon, msg)
    assert mon.counters["invalid_cable"] == 1
    assert sum(Counter(mon.counters).values()) >= 2
