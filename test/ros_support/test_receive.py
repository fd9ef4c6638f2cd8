"""The nodes' receive paths (sts_monitor.ros_support.receive) on garbage: every bad buffer is dropped and
counted by the fast codec, and rclpy's decoder (a C++ exception per refusal, ~0.8 ms) is only ever
tried on CDR of an encapsulation the codec does not read (issue 13, the soak)."""

from __future__ import annotations

from collections import Counter
from functools import lru_cache

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

rclpy_serialization = pytest.importorskip("rclpy.serialization")
from geometry_msgs.msg import WrenchStamped  # noqa: E402

from sts_monitor.core.body.online_com import OnlineComEstimator  # noqa: E402
from sts_monitor.core.live.monitor import BalanceMonitor  # noqa: E402
from sts_monitor.messages import cdr  # noqa: E402
from sts_monitor.ros_support import receive  # noqa: E402
from live_trials import make_profile  # noqa: E402

HEADS = [b"", b"\x00\x01\x00\x00", b"\x00\x00\x00\x00", b"\x01\x00\x00\x00", b"\x00\x07\x00\x00", b"\x00\x0f\x00\x00"]


@lru_cache(maxsize=1)
def _monitor() -> BalanceMonitor:
    return BalanceMonitor(make_profile(), "N")  # one for all examples: building a profile takes a while


def _drops(c: Counter[str]) -> int:
    return sum(v for k, v in c.items() if k.startswith(("undecodable", "rejected")))


DECODERS = {"com": (cdr.decode_com_state, "ComState"), "markers": (cdr.decode_marker_set, "MarkerSet"),
            "estimator": (cdr.decode_marker_set, "MarkerSet"), "cable": (cdr.decode_wrench_stamped, "WrenchStamped"),
            "seat": (cdr.decode_wrench_stamped, "WrenchStamped")}


def _readable(data: bytes, target: str) -> bool:
    """Whether some decoder makes a message of ``data`` (then it is fed, not dropped as garbage)."""
    decode, typename = DECODERS[target]
    try:
        decode(data)
        return True
    except cdr.ForeignEncoding:
        from sts_monitor_msgs.msg import ComState, MarkerSet
        cls = {"ComState": ComState, "MarkerSet": MarkerSet, "WrenchStamped": WrenchStamped}[typename]
        try:
            rclpy_serialization.deserialize_message(data, cls)
            return True
        except Exception:
            return False
    except cdr.CdrError:
        return False


@settings(max_examples=200, deadline=None)
@given(head=st.sampled_from(HEADS), body=st.binary(max_size=300), target=st.sampled_from(sorted(DECODERS)))
def test_garbage_is_counted_and_reaches_rclpy_only_when_foreign(head: bytes, body: bytes, target: str) -> None:
    calls: list[bytes] = []
    real = receive.deserialize_message

    def spy(data: bytes, cls: type) -> object:
        calls.append(data)
        return real(data, cls)

    data = head + body
    mon = _monitor()
    mon.counters.clear()
    counters: Counter[str] = Counter()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(receive, "deserialize_message", spy)
        if target == "com":
            out, _ = receive.com_to_judgement(mon, data)
            assert out.state is None or out.state.risk_level != 0  # garbage is never OK
        elif target == "markers":
            receive.markers_to_toe(mon, data)
        elif target == "estimator":
            receive.markers_to_com(OnlineComEstimator(None), data, "world", counters)
        else:
            receive.wrench_to_monitor(mon, data, target)
    foreign = len(data) >= 12 and data[0] == 0 and data[1] in cdr.FOREIGN_ENCAPSULATIONS
    assert len(calls) == (1 if foreign else 0), (data[:4].hex(), len(calls))
    if not _readable(data, target):  # garbage: dropped and counted exactly once
        assert _drops(mon.counters) + _drops(counters) == 1, (mon.counters, counters)


def test_a_good_force_reads_the_same_through_the_fast_codec() -> None:
    w = WrenchStamped()
    w.header.stamp.sec, w.header.stamp.nanosec, w.header.frame_id = 1000, 5, "world"
    w.wrench.force.x, w.wrench.force.z = 37.5, 650.0
    data = rclpy_serialization.serialize_message(w)
    got: list[tuple[str, int, float]] = []
    mon = BalanceMonitor(make_profile(), "N")
    mon.on_cable_force = lambda ns, fx: got.append(("cable", ns, fx))  # type: ignore[method-assign]
    mon.on_seat_force = lambda ns, fz: got.append(("seat", ns, fz))  # type: ignore[method-assign]
    receive.wrench_to_monitor(mon, data, "cable")
    receive.wrench_to_monitor(mon, data, "seat")
    assert got == [("cable", 1000 * 10**9 + 5, 37.5), ("seat", 1000 * 10**9 + 5, 650.0)]
    for what in ("cable", "seat"):
        receive.wrench_to_monitor(mon, data[:-3], what)
        assert mon.counters[f"undecodable_{what}"] == 1
