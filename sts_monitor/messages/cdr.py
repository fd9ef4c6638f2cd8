"""Hand-written CDR codecs for the three messages on the per-sample path (ComState, MarkerSet,
BalanceState), so the nodes take and publish raw bytes without building rclpy message objects.

Why: at 480 Hz, ``deserialize_message`` (a ComState is seven nested Python objects) and the
type-checking attribute setters of a BalanceState were about half of balance_monitor's per-message
time. These functions read/write the same bytes with precompiled :mod:`struct` formats.

Format: the ROS 2 default, classic CDR (XCDR1) little endian, as rmw_fastrtps and rmw_cyclonedds
write it: a 4-byte encapsulation header ``00 01 00 00``, then the fields in declaration order,
each primitive aligned to its own size (at most 8) counted from the end of the header; a string is
a uint32 length including the terminating NUL, the bytes and the NUL; a sequence a uint32 count
and its elements; a fixed array just its elements. Anything else (big endian, another encoding, a
truncated or inconsistent buffer) raises :class:`CdrError`, and the callers then fall back to
rclpy's own deserialisation, so an unusual peer is slower, never misread. The tests check every
codec byte for byte against ``rclpy.serialization``.

No rclpy import here (replay and tests can use it without ROS).
"""

from __future__ import annotations

import struct
from typing import Any, NamedTuple

from sts_monitor.core.live.monitor import BalanceSample
from sts_monitor.messages.errors import CdrError
from sts_monitor.messages.validation import MAX_COM_STATE_BYTES, MAX_MARKER_SET_BYTES, check_buffer, check_marker_count

_HDR = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_3D = struct.Struct("<3d")
_D = struct.Struct("<d")
_BB = struct.Struct("<BB")




def _pad(off: int, n: int) -> int:
    """Offset ``off`` (absolute, header included) rounded up to a multiple of ``n`` after the header."""
    r = (off - 4) % n
    return off if r == 0 else off + n - r


def _string(data: bytes, off: int) -> tuple[str, int]:
    off = _pad(off, 4)
    (n,) = _U32.unpack_from(data, off)
    off += 4
    if n == 0 or off + n > len(data) or data[off + n - 1] != 0:
        raise CdrError(f"bad string of length {n} at byte {off}")
    return data[off:off + n - 1].decode("utf-8"), off + n


def _check(data: bytes) -> None:
    if len(data) < 12 or data[:2] != _HDR[:2]:
        raise CdrError("not little-endian classic CDR (encapsulation header "
                       f"{bytes(data[:4]).hex() if len(data) >= 4 else 'missing'})")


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
    try:
        _check(data)
        sec, nsec = _TIME.unpack_from(data, 4)
        frame, off = _string(data, 12)
        off = _pad(off, 8)
        pos = _3D.unpack_from(data, off)
        vel = _3D.unpack_from(data, off + 24)
        acc = _3D.unpack_from(data, off + 48)
        valid, source = _BB.unpack_from(data, off + 72)
        off = _pad(off + 74, 8)
        (lag,) = _D.unpack_from(data, off)
        subject, off = _string(data, off + 8)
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
    try:
        _check(data)
        sec, nsec = _TIME.unpack_from(data, 4)
        frame, off = _string(data, 12)
        subject, off = _string(data, off)
        off = _pad(off, 4)
        (n,) = _U32.unpack_from(data, off)
        off += 4
        check_marker_count(n)
        names = []
        for _ in range(n):
            s, off = _string(data, off)
            names.append(s)
        off = _pad(off, 4)
        (n_p,) = _U32.unpack_from(data, off)
        off += 4
        check_marker_count(n_p)
        if n_p:
            off = _pad(off, 8)
        flat = struct.unpack_from(f"<{3 * n_p}d", data, off)
        off += 24 * n_p
        positions = [_Point(flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]) for i in range(n_p)]
        off = _pad(off, 4)
        (n_v,) = _U32.unpack_from(data, off)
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

