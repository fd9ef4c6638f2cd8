"""Hand-written CDR codecs for the messages on the per-sample path (ComState, MarkerSet,
WrenchStamped, BalanceState), so the nodes take and publish raw bytes without building rclpy message objects.

Why: at 480 Hz, ``deserialize_message`` (a ComState is seven nested Python objects) and the
type-checking attribute setters of a BalanceState were about half of balance_monitor's per-message
time. These functions read/write the same bytes with precompiled :mod:`struct` formats.

Format: the ROS 2 default, classic CDR (XCDR1), as rmw_fastrtps and rmw_cyclonedds write it: a
4-byte encapsulation header (``00 01 00 00`` little endian; ``00 00`` big endian is read too), then
the fields in declaration order, each primitive aligned to its own size (at most 8) counted from
the end of the header; a string is a uint32 length including the terminating NUL, the bytes and
the NUL; a sequence a uint32 count and its elements; a fixed array just its elements. CDR of
another encapsulation (parameter lists, XCDR2) raises :class:`ForeignEncoding`, and only then do
the callers fall back to rclpy's own deserialisation (an unusual peer is slower, never misread);
anything else (no CDR header, a truncated or inconsistent buffer) raises :class:`CdrError` and is
dropped at once: a classic-CDR buffer this codec cannot read is no message of the type, and
rclpy's decoder would only refuse it much more slowly (issue 13, the soak). The tests check every
codec byte for byte against ``rclpy.serialization`` (little endian) and rosbags (big endian).

No rclpy import here (replay and tests can use it without ROS).
"""

from __future__ import annotations

import struct
from typing import Any, NamedTuple

from sts_monitor.core.live.monitor import BalanceSample
from sts_monitor.messages.errors import CdrError, ForeignEncoding
from sts_monitor.messages.validation import (MAX_COM_STATE_BYTES, MAX_MARKER_SET_BYTES, MAX_WRENCH_STAMPED_BYTES,
                                             check_buffer, check_marker_count)

_HDR = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_D = struct.Struct("<d")
_BB = struct.Struct("<BB")

#: Encapsulation ids (byte 1 of the header; byte 0 is 0) of CDR this codec does not read: parameter
#: lists (PL_CDR, 2/3) and XCDR2 (6..11). rclpy's deserialisation may; :class:`ForeignEncoding`.
FOREIGN_ENCAPSULATIONS = frozenset({2, 3, 6, 7, 8, 9, 10, 11})


class _Order:
    """The precompiled formats of one byte order (classic CDR: 0 big endian, 1 little endian)."""

    __slots__ = ("c", "u32", "time", "d3", "d", "bb", "d6")

    def __init__(self, c: str) -> None:
        self.c = c
        self.u32, self.time, self.d3 = struct.Struct(c + "I"), struct.Struct(c + "iI"), struct.Struct(c + "3d")
        self.d, self.bb, self.d6 = struct.Struct(c + "d"), struct.Struct(c + "BB"), struct.Struct(c + "6d")


_ORDERS = (_Order(">"), _Order("<"))


def _pad(off: int, n: int) -> int:
    """Offset ``off`` (absolute, header included) rounded up to a multiple of ``n`` after the header."""
    r = (off - 4) % n
    return off if r == 0 else off + n - r


def _string(data: bytes, off: int, u32: struct.Struct = _U32) -> tuple[str, int]:
    off = _pad(off, 4)
    (n,) = u32.unpack_from(data, off)
    off += 4
    if n == 0 or off + n > len(data) or data[off + n - 1] != 0:
        raise CdrError(f"bad string of length {n} at byte {off}")
    return data[off:off + n - 1].decode("utf-8"), off + n


def _check(data: bytes) -> None:
    if len(data) < 12 or data[:2] != _HDR[:2]:
        raise CdrError("not little-endian classic CDR (encapsulation header "
                       f"{bytes(data[:4]).hex() if len(data) >= 4 else 'missing'})")


def _order(data: bytes) -> _Order:
    """The byte order of a classic-CDR buffer (either: rmw_fastrtps and rmw_cyclonedds write little
    endian, a big-endian peer is legal). Raises :class:`ForeignEncoding` for CDR of another
    encapsulation (another decoder may read it) and :class:`CdrError` for anything that is no CDR at
    all or too short for a header and a stamp (no decoder can: issue 13, the soak's random bytes used
    to cost ~0.8 ms each in rclpy's decoder)."""
    if len(data) < 12 or data[0] != 0:
        raise CdrError(f"no CDR encapsulation header ({bytes(data[:4]).hex() or 'empty'}, {len(data)} bytes)")
    kind = data[1]
    if kind <= 1:
        return _ORDERS[kind]
    if kind in FOREIGN_ENCAPSULATIONS:
        raise ForeignEncoding(f"CDR encapsulation {kind} (parameter list or XCDR2)")
    raise CdrError(f"unknown CDR encapsulation {kind}")


class ComFields(NamedTuple):
    """A decoded ComState (REP-103 triples)."""

    sec: int
    nanosec: int
    frame_id: str
    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    acceleration: tuple[float, float, float]
    valid: bool
    source: int
    filter_lag: float
    subject: str

    @property
    def stamp_ns(self) -> int:
        return self.sec * 1_000_000_000 + self.nanosec


def decode_com_state(data: bytes) -> ComFields:
    """sts_monitor_msgs/ComState from CDR bytes; raises :class:`CdrError` on anything unexpected and
    :class:`~sts_monitor.messages.validation.MessageRejected` for a buffer beyond the size cap (no
    other decoder should try it then)."""
    check_buffer(data, MAX_COM_STATE_BYTES, "ComState")
    o = _order(data)
    try:
        sec, nsec = o.time.unpack_from(data, 4)
        frame, off = _string(data, 12, o.u32)
        off = _pad(off, 8)
        pos = o.d3.unpack_from(data, off)
        vel = o.d3.unpack_from(data, off + 24)
        acc = o.d3.unpack_from(data, off + 48)
        valid, source = o.bb.unpack_from(data, off + 72)
        off = _pad(off + 74, 8)
        (lag,) = o.d.unpack_from(data, off)
        subject, off = _string(data, off + 8, o.u32)
    except (struct.error, UnicodeDecodeError) as exc:
        raise CdrError(f"ComState: {exc}") from exc
    if off > len(data) or valid > 1:
        raise CdrError("ComState: inconsistent buffer")
    return ComFields(sec, nsec, frame, pos, vel, acc, bool(valid), source, lag, subject)


class _W:
    """A small little-endian CDR writer."""

    __slots__ = ("parts", "off")

    def __init__(self) -> None:
        self.parts: list[bytes] = [_HDR]
        self.off = 4

    def align(self, n: int) -> None:
        o = _pad(self.off, n)
        if o != self.off:
            self.parts.append(b"\x00" * (o - self.off))
            self.off = o

    def raw(self, b: bytes) -> None:
        self.parts.append(b)
        self.off += len(b)

    def string(self, s: str) -> None:
        b = s.encode("utf-8")
        self.align(4)
        self.raw(_U32.pack(len(b) + 1) + b + b"\x00")

    def bytes(self) -> bytes:
        return b"".join(self.parts)


def encode_com_state(sec: int, nanosec: int, frame_id: str, position: Any, velocity: Any, acceleration: Any,
                     valid: bool, source: int, filter_lag: float, subject: str) -> bytes:
    """CDR bytes of a ComState (the same bytes ``serialize_message`` gives)."""
    w = _W()
    w.raw(_TIME.pack(int(sec), int(nanosec)))
    w.string(frame_id)
    w.align(8)
    w.raw(struct.pack("<9d", *position, *velocity, *acceleration))
    w.raw(_BB.pack(1 if valid else 0, int(source)))
    w.align(8)
    w.raw(_D.pack(float(filter_lag)))
    w.string(subject)
    return w.bytes()


# BalanceState after the phase byte, from an 8-aligned offset: percent_sts, duration_estimate,
# normalized_state[4], basin_gauge, basin_margin, basin_step, (4 pad), map_position ..
# map_margin_backward_variable, map_stable, risk_level, predicted_failure, (5 pad), lead_time,
# processing_latency
_BS_TAIL = struct.Struct("<8di4x6d3B5x2d")
_BS_PREFIX: dict[tuple[str, str, str, str], tuple[bytes, bytes]] = {}


def _balance_prefix(frame_id: str, subject: str, strategy: str, trial_id: str) -> tuple[bytes, bytes]:
    """The four strings after the stamp, and the padding after the phase byte (cached: they change
    once per trial)."""
    key = (frame_id, subject, strategy, trial_id)
    got = _BS_PREFIX.get(key)
    if got is None:
        w = _W()
        w.raw(b"\x00" * 8)  # the stamp
        for x in key:
            w.string(x)
        strings = b"".join(w.parts[2:])
        w.raw(b"\x00")  # the phase
        pad = b"\x00" * (_pad(w.off, 8) - w.off)
        if len(_BS_PREFIX) > 1024:
            _BS_PREFIX.clear()
        got = _BS_PREFIX[key] = (strings, pad)
    return got


def encode_balance_state(s: Any, sec: int, nanosec: int, frame_id: str, latency: float) -> bytearray:
    """CDR bytes of a BalanceState from a :class:`sts_monitor.core.live.monitor.BalanceSample` ``s``.

    Returned as a bytearray whose last 8 bytes are ``processing_latency``: :func:`set_latency`
    overwrites them in place just before publishing.
    """
    strings, pad = _balance_prefix(frame_id, s.subject, s.strategy, s.trial_id)
    x = s.normalized_state
    tail = _BS_TAIL.pack(s.percent_sts, s.duration_estimate, x[0], x[1], x[2], x[3], s.basin_gauge, s.basin_margin,
                         s.basin_step, s.map_position, s.map_velocity, s.map_margin_forward_simple,
                         s.map_margin_backward_simple, s.map_margin_forward_variable, s.map_margin_backward_variable,
                         1 if s.map_stable else 0, s.risk_level, s.predicted_failure, s.lead_time, float(latency))
    return bytearray(b"".join((_HDR, _TIME.pack(int(sec), int(nanosec)), strings, bytes((s.phase,)), pad, tail)))


def set_latency(buf: bytearray, latency: float) -> None:
    """Overwrite ``processing_latency`` (the last field) of :func:`encode_balance_state`'s buffer."""
    _D.pack_into(buf, len(buf) - 8, float(latency))


class BalanceStateFields(NamedTuple):
    """A decoded BalanceState: the core's sample, the header frame and ``processing_latency``."""

    sample: BalanceSample
    frame_id: str
    processing_latency: float


def decode_balance_state(data: bytes) -> BalanceStateFields:
    """sts_monitor_msgs/BalanceState from CDR bytes (the inverse of :func:`encode_balance_state`);
    raises :class:`CdrError` on anything unexpected."""
    try:
        _check(data)
        sec, nsec = _TIME.unpack_from(data, 4)
        frame, off = _string(data, 12)
        subject, off = _string(data, off)
        strategy, off = _string(data, off)
        trial_id, off = _string(data, off)
        phase = data[off]
        off = _pad(off + 1, 8)
        t = _BS_TAIL.unpack_from(data, off)
    except (struct.error, UnicodeDecodeError, IndexError) as exc:
        raise CdrError(f"BalanceState: {exc}") from exc
    if off + _BS_TAIL.size != len(data) or t[15] > 1:
        raise CdrError("BalanceState: inconsistent buffer")
    sample = BalanceSample(stamp_ns=sec * 1_000_000_000 + nsec, subject=subject, strategy=strategy, trial_id=trial_id,
                           phase=phase, percent_sts=t[0], duration_estimate=t[1], normalized_state=(t[2], t[3], t[4], t[5]),
                           basin_gauge=t[6], basin_margin=t[7], basin_step=t[8], map_position=t[9], map_velocity=t[10],
                           map_margin_forward_simple=t[11], map_margin_backward_simple=t[12],
                           map_margin_forward_variable=t[13], map_margin_backward_variable=t[14],
                           map_stable=bool(t[15]), risk_level=t[16], predicted_failure=t[17], lead_time=t[18])
    return BalanceStateFields(sample, frame, t[19])


class _Stamp:
    __slots__ = ("sec", "nanosec")

    def __init__(self, sec: int, nanosec: int) -> None:
        self.sec, self.nanosec = sec, nanosec


class _Header:
    __slots__ = ("stamp", "frame_id")

    def __init__(self, sec: int, nanosec: int, frame_id: str) -> None:
        self.stamp, self.frame_id = _Stamp(sec, nanosec), frame_id


class _Point:
    __slots__ = ("x", "y", "z")

    def __init__(self, x: float, y: float, z: float) -> None:
        self.x, self.y, self.z = x, y, z


class MarkerSetView:
    """A decoded MarkerSet with the attribute names of the rclpy/rosbags message (``header.stamp``,
    ``header.frame_id``, ``subject``, ``names``, ``positions[i].x/.y/.z``, ``visible``), so the
    shared pipeline functions take it like a message."""

    __slots__ = ("header", "subject", "names", "positions", "visible")

    def __init__(self, header: _Header, subject: str, names: list[str], positions: list[_Point],
                 visible: list[bool]) -> None:
        self.header, self.subject, self.names, self.positions, self.visible = header, subject, names, positions, visible


def decode_marker_set(data: bytes) -> MarkerSetView:
    """sts_monitor_msgs/MarkerSet from CDR bytes; raises :class:`CdrError` on anything unexpected and
    :class:`~sts_monitor.messages.validation.MessageRejected` beyond the caps (``MAX_MARKERS``, the
    buffer size): no other decoder should try it then (issue 13, item 11)."""
    check_buffer(data, MAX_MARKER_SET_BYTES, "MarkerSet")
    o = _order(data)
    u32 = o.u32
    try:
        sec, nsec = o.time.unpack_from(data, 4)
        frame, off = _string(data, 12, u32)
        subject, off = _string(data, off, u32)
        off = _pad(off, 4)
        (n,) = u32.unpack_from(data, off)
        off += 4
        check_marker_count(n)
        names = []
        for _ in range(n):
            s, off = _string(data, off, u32)
            names.append(s)
        off = _pad(off, 4)
        (n_p,) = u32.unpack_from(data, off)
        off += 4
        check_marker_count(n_p)
        if n_p:
            off = _pad(off, 8)
        flat = struct.unpack_from(f"{o.c}{3 * n_p}d", data, off)
        off += 24 * n_p
        positions = [_Point(flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]) for i in range(n_p)]
        off = _pad(off, 4)
        (n_v,) = u32.unpack_from(data, off)
        off += 4
        if off + n_v > len(data):
            raise CdrError("MarkerSet: visible runs past the buffer")
        vis = data[off:off + n_v]
        if any(b > 1 for b in vis):
            raise CdrError("MarkerSet: visible holds a value that is not a bool")
        visible = [b == 1 for b in vis]
    except (struct.error, UnicodeDecodeError) as exc:
        raise CdrError(f"MarkerSet: {exc}") from exc
    return MarkerSetView(_Header(sec, nsec, frame), subject, names, positions, visible)


class _Wrench:
    __slots__ = ("force", "torque")

    def __init__(self, force: _Point, torque: _Point) -> None:
        self.force, self.torque = force, torque


class WrenchStampedView:
    """A decoded geometry_msgs/WrenchStamped with the message's attribute names (``header.stamp``,
    ``header.frame_id``, ``wrench.force.x`` ...), for the shared pipeline functions."""

    __slots__ = ("header", "wrench")

    def __init__(self, header: _Header, wrench: _Wrench) -> None:
        self.header, self.wrench = header, wrench


def decode_wrench_stamped(data: bytes) -> WrenchStampedView:
    """geometry_msgs/WrenchStamped (the cable and seat forces) from CDR bytes; raises
    :class:`CdrError` on anything unexpected (:class:`ForeignEncoding` when another decoder may read
    it). Replaces rclpy's deserialisation on balance_monitor's force topics: about 10x cheaper on a
    good message and far cheaper on garbage, which rclpy's decoder rejects by a C++ exception."""
    check_buffer(data, MAX_WRENCH_STAMPED_BYTES, "WrenchStamped")
    o = _order(data)
    try:
        sec, nsec = o.time.unpack_from(data, 4)
        frame, off = _string(data, 12, o.u32)
        v = o.d6.unpack_from(data, _pad(off, 8))
    except (struct.error, UnicodeDecodeError) as exc:
        raise CdrError(f"WrenchStamped: {exc}") from exc
    return WrenchStampedView(_Header(sec, nsec, frame), _Wrench(_Point(v[0], v[1], v[2]), _Point(v[3], v[4], v[5])))
