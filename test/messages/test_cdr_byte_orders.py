"""The fast codecs read classic CDR in both byte orders (rosbags writes big endian too) and tell CDR of
another encapsulation (which rclpy may read) from buffers no decoder can read (issue 13, the soak)."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

rclpy_serialization = pytest.importorskip("rclpy.serialization")
from geometry_msgs.msg import WrenchStamped  # noqa: E402

from sts_monitor.io.bags import get_typestore, header, new_msg, point, vector3  # noqa: E402
from sts_monitor.messages import cdr  # noqa: E402
from sts_monitor.messages.errors import ForeignEncoding, MessageRejected  # noqa: E402

NS = 1_000_000_000


def _ser(msg: object, typename: str, little: bool) -> bytes:
    return bytes(get_typestore().serialize_cdr(msg, typename, little_endian=little))


@pytest.mark.parametrize("little", [True, False])
@pytest.mark.parametrize("frame", ["", "w", "world", "a longer frame id ä"])
def test_com_state_in_either_byte_order(little: bool, frame: str) -> None:
    m = new_msg("sts_monitor_msgs/msg/ComState", header=header(1234 * NS + 567, frame), position=point(0.1, -0.2, 0.8),
                velocity=vector3(math.inf, 0.5, -1.5), acceleration=vector3(3.0, 4.0, 5.0), valid=True, source=2,
                filter_lag=0.03125, subject="S01" + frame)
    f = cdr.decode_com_state(_ser(m, "sts_monitor_msgs/msg/ComState", little))
    assert (f.sec, f.nanosec, f.frame_id, f.subject, f.valid, f.source, f.filter_lag) == \
        (1234, 567, frame, "S01" + frame, True, 2, 0.03125)
    assert f.position == (0.1, -0.2, 0.8) and f.velocity == (math.inf, 0.5, -1.5) and f.acceleration == (3.0, 4.0, 5.0)


@pytest.mark.parametrize("little", [True, False])
def test_marker_set_in_either_byte_order(little: bool) -> None:
    m = new_msg("sts_monitor_msgs/msg/MarkerSet", header=header(7 * NS + 11, "world"), subject="S01",
                names=["toe", "heel", "knee"], positions=[point(0.3, 0.0, 0.05), point(0.1, 0.0, 0.05),
                                                          point(0.35, 0.1, 0.5)],
                visible=np.array([True, False, True]))  # rosbags takes a bool[] as an array
    v = cdr.decode_marker_set(_ser(m, "sts_monitor_msgs/msg/MarkerSet", little))
    assert (v.header.stamp.sec, v.header.stamp.nanosec, v.header.frame_id, v.subject) == (7, 11, "world", "S01")
    assert v.names == ["toe", "heel", "knee"] and v.visible == [True, False, True]
    assert [(p.x, p.y, p.z) for p in v.positions] == [(0.3, 0.0, 0.05), (0.1, 0.0, 0.05), (0.35, 0.1, 0.5)]


@pytest.mark.parametrize("little", [True, False])
@pytest.mark.parametrize("frame", ["", "w", "wor", "world", "seat_plate"])
def test_wrench_stamped_in_either_byte_order_and_as_rclpy_writes_it(little: bool, frame: str) -> None:
    m = new_msg("geometry_msgs/msg/WrenchStamped", header=header(99 * NS + 5, frame),
                wrench=new_msg("geometry_msgs/msg/Wrench", force=vector3(19.6, -1.0, 700.0),
                               torque=vector3(0.5, math.nan, -2.0)))
    buffers = [_ser(m, "geometry_msgs/msg/WrenchStamped", little)]
    if little:
        w = WrenchStamped()
        w.header.stamp.sec, w.header.stamp.nanosec, w.header.frame_id = 99, 5, frame
        w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = 19.6, -1.0, 700.0
        w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = 0.5, math.nan, -2.0
        buffers.append(rclpy_serialization.serialize_message(w))
    for b in buffers:
        v = cdr.decode_wrench_stamped(b)
        assert (v.header.stamp.sec, v.header.stamp.nanosec, v.header.frame_id) == (99, 5, frame)
        f, t = v.wrench.force, v.wrench.torque
        assert (f.x, f.y, f.z, t.x, t.z) == (19.6, -1.0, 700.0, 0.5, -2.0) and math.isnan(t.y)


def test_wrench_stamped_truncated_or_oversized_is_refused() -> None:
    w = WrenchStamped()
    w.header.frame_id = "world"
    b = rclpy_serialization.serialize_message(w)
    for k in range(len(b)):
        with pytest.raises(cdr.CdrError):
            cdr.decode_wrench_stamped(b[:k])
    big = b[:12] + struct.pack("<I", 5000) + b"x" * 4999 + b"\x00" + bytes(48)
    with pytest.raises(MessageRejected):
        cdr.decode_wrench_stamped(big)


@pytest.mark.parametrize("kind", sorted(cdr.FOREIGN_ENCAPSULATIONS))
def test_other_cdr_encapsulations_are_foreign_not_garbage(kind: int) -> None:
    buf = bytes([0, kind, 0, 0]) + bytes(60)
    for decode in (cdr.decode_com_state, cdr.decode_marker_set, cdr.decode_wrench_stamped):
        with pytest.raises(ForeignEncoding):
            decode(buf)


@pytest.mark.parametrize("head", [b"", b"\x01\x01\x00\x00", b"\x00\x05\x00\x00", b"\x00\x0c\x00\x00", b"\x00\x01\x00"])
def test_no_cdr_header_is_garbage_not_foreign(head: bytes) -> None:
    buf = head + bytes(60 if head else 3)
    for decode in (cdr.decode_com_state, cdr.decode_marker_set, cdr.decode_wrench_stamped):
        with pytest.raises(cdr.CdrError) as err:
            decode(buf)
        assert not isinstance(err.value, ForeignEncoding)
