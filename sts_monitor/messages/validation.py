"""What a decoded message's fields must satisfy before the shared pipeline uses them, and the caps
on message size.

A decoder (:mod:`sts_monitor.messages.cdr`, rclpy's, rosbags') checks that the bytes are a
message of the type; this module checks that the message makes sense as data (issue 13, item 5):

* a stamp is a ``builtin_interfaces/Time``: ``sec >= 0`` (nothing of ours is stamped before 1970)
  and ``0 <= nanosec < 10^9`` (``sec = 2^31 - 1, nanosec = 2^32 - 1`` is not a time: it used to
  overflow the codec's ``struct.pack`` when the monitor published its output with that stamp);
* a MarkerSet has at most :data:`MAX_MARKERS` markers and its buffer at most
  :data:`MAX_MARKER_SET_BYTES` bytes. A body model uses 3-40 markers (Holmes 2020: 7); a lab's
  full-body set is under 100. Beyond the cap the message is refused *before* any decoder works on
  it (a 10^5-marker MarkerSet used to stall both nodes for ~0.5 s in rclpy's decoder, item 11);
* strings (frame id, subject, marker names) are at most :data:`MAX_STRING` characters.

Values themselves (NaN, infinities, 1e300) are the core's business: the CoM estimator and the
monitor's input guard judge them UNKNOWN and count them (:mod:`sts_monitor.core.live.input_guard`).
No rclpy import here.
"""

from __future__ import annotations

from typing import Any

from sts_monitor.messages.errors import MessageRejected

__all__ = ["MAX_COM_STATE_BYTES", "MAX_MARKERS", "MAX_MARKER_SET_BYTES", "MAX_STRING", "MAX_WRENCH_STAMPED_BYTES", "MessageRejected",
           "check_buffer", "check_marker_count", "check_strings", "header_stamp_ns", "stamp_problem"]

MAX_MARKERS = 256
"""Most markers a MarkerSet may carry."""
MAX_STRING = 256
"""Longest frame id, subject or marker name [characters]."""
MAX_MARKER_SET_BYTES = 4 + 12 + 3 * (4 + MAX_STRING + 1) + MAX_MARKERS * (4 + MAX_STRING + 1 + 24 + 1) + 16
"""Largest MarkerSet buffer the caps allow [bytes] (all strings at their longest)."""
MAX_COM_STATE_BYTES = 4 + 12 + 2 * (4 + MAX_STRING + 1) + 10 * 8 + 16
"""Largest ComState buffer the caps allow [bytes]."""
MAX_WRENCH_STAMPED_BYTES = 4 + 12 + 4 + MAX_STRING + 1 + 7 + 6 * 8 + 16
"""Largest WrenchStamped buffer the caps allow [bytes]."""
NS = 1_000_000_000




def stamp_problem(sec: int, nanosec: int) -> str:
    """Why ``(sec, nanosec)`` is not a usable stamp, or ``''``."""
    if not isinstance(sec, int) or not isinstance(nanosec, int):
        return f"stamp fields are not integers ({type(sec).__name__}, {type(nanosec).__name__})"
    if sec < 0:
        return f"stamp sec={sec} is before 1970"
    if not 0 <= nanosec < NS:
        return f"stamp nanosec={nanosec} is not in [0, 10^9)"
    return ""


def header_stamp_ns(header: Any) -> int:
    """Integer nanoseconds of a ``std_msgs/Header``'s stamp; raises :class:`MessageRejected` when it is
    not a usable time (:func:`stamp_problem`)."""
    sec, nsec = int(header.stamp.sec), int(header.stamp.nanosec)
    why = stamp_problem(sec, nsec)
    if why:
        raise MessageRejected(why)
    return sec * NS + nsec


def check_strings(**fields: str) -> None:
    """Raise :class:`MessageRejected` when a string field is longer than :data:`MAX_STRING`."""
    for name, s in fields.items():
        if len(s) > MAX_STRING:
            raise MessageRejected(f"{name} is {len(s)} characters long (at most {MAX_STRING})")


def check_marker_count(n: int) -> None:
    """Raise :class:`MessageRejected` for a MarkerSet of more than :data:`MAX_MARKERS` markers."""
    if n > MAX_MARKERS:
        raise MessageRejected(f"MarkerSet of {n} markers (at most {MAX_MARKERS})")


def check_buffer(data: bytes, limit: int, what: str) -> None:
    """Raise :class:`MessageRejected` for a serialised message longer than ``limit`` bytes."""
    if len(data) > limit:
        raise MessageRejected(f"{what} of {len(data)} bytes (at most {limit})")
