"""What the nodes do with the raw bytes of one input message, shared by com_estimator, balance_monitor
and ``bench/soak_malformed.py`` (so the soak measures the nodes' own receive paths).

Each function decodes with the fast codec (:mod:`sts_monitor.messages.cdr`), falls back to rclpy's
deserialisation only for CDR of an encapsulation the codec does not read (``ForeignEncoding``), and
drops and counts what neither can read (``undecodable_*``: garbage costs a few microseconds, not
rclpy's ~0.8 ms C++ exception) or what the caps refuse (``rejected_*``,
:mod:`sts_monitor.messages.validation`; no fallback then: a 10^5-marker MarkerSet must not reach
rclpy's decoder). On balance_monitor's inputs a dropped message is also a doubt: the judgement is
UNKNOWN until the subject has been seen seated again (:mod:`sts_monitor.core.live.input_guard`).
The message-level steps after decoding are :mod:`sts_monitor.messages.pipeline`'s, shared with replay.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message

from sts_monitor.core.body.online_com import OnlineComEstimator
from sts_monitor.core.live.monitor import BalanceMonitor, MonitorOutput
from sts_monitor.messages.cdr import (CdrError, ComFields, ForeignEncoding, decode_com_state, decode_marker_set,
                                      decode_wrench_stamped)
from sts_monitor.messages.pipeline import ComOut, estimate_com, feed_cable, feed_seat, feed_toe, judge_com_fields
from sts_monitor.messages.validation import MessageRejected
from sts_monitor_msgs.msg import ComState, MarkerSet


def _undecodable(monitor: BalanceMonitor, what: str) -> None:
    monitor.counters[f"undecodable_{what}"] += 1
    monitor.guard.doubt(f"an undecodable {what} message")


def _rejected(monitor: BalanceMonitor, what: str, exc: MessageRejected) -> None:
    monitor.counters[f"rejected_{what}"] += 1
    monitor.guard.doubt(f"a {what} message refused: {exc}")


def _marker_set(data: bytes) -> Any:
    """A MarkerSet view of ``data``; raises MessageRejected beyond the caps, ValueError if unreadable."""
    try:
        return decode_marker_set(data)
    except ForeignEncoding:
        try:
            return deserialize_message(data, MarkerSet)
        except Exception as exc:  # rclpy raises several types on garbage
            raise ValueError(str(exc)) from exc
    except MessageRejected:  # a CdrError too, but no fallback for it
        raise
    except CdrError as exc:
        raise ValueError(str(exc)) from exc


def markers_to_com(est: OnlineComEstimator, data: bytes, frame_id: str, counters: Counter[str]) -> ComOut | None:
    """com_estimator: raw MarkerSet bytes → the ComState to publish, or None (dropped, counted)."""
    try:
        msg = _marker_set(data)
    except MessageRejected:
        counters["rejected"] += 1
        return None
    except ValueError:
        counters["undecodable"] += 1
        return None
    return estimate_com(est, msg, frame_id, counters)


def com_to_judgement(monitor: BalanceMonitor, data: bytes) -> tuple[MonitorOutput, str]:
    """balance_monitor: raw ComState bytes → the monitor's output (state None when dropped) and the
    header's frame id."""
    try:
        f = decode_com_state(data)
    except MessageRejected as exc:
        _rejected(monitor, "com", exc)
        return MonitorOutput(None), ""
    except ForeignEncoding:
        try:
            msg = deserialize_message(data, ComState)
        except Exception:
            _undecodable(monitor, "com")
            return MonitorOutput(None), ""
        p, v, a = msg.position, msg.velocity, msg.acceleration
        st = msg.header.stamp
        f = ComFields(int(st.sec), int(st.nanosec), str(msg.header.frame_id), (p.x, p.y, p.z), (v.x, v.y, v.z),
                      (a.x, a.y, a.z), bool(msg.valid), int(msg.source), float(msg.filter_lag), str(msg.subject))
    except CdrError:
        _undecodable(monitor, "com")
        return MonitorOutput(None), ""
    return judge_com_fields(monitor, f), f.frame_id


def markers_to_toe(monitor: BalanceMonitor, data: bytes) -> None:
    """balance_monitor: raw MarkerSet bytes → the toe marker (step detection)."""
    try:
        msg = _marker_set(data)
    except MessageRejected as exc:
        _rejected(monitor, "markers", exc)
        return
    except ValueError:
        _undecodable(monitor, "markers")
        return
    feed_toe(monitor, msg)


def wrench_to_monitor(monitor: BalanceMonitor, data: bytes, what: str) -> None:
    """balance_monitor: raw WrenchStamped bytes of the ``cable`` or ``seat`` force → the monitor
    (undecodable ones counted: issue 13, item 9; beyond the size cap: ``rejected_<what>``)."""
    msg: Any
    try:
        msg = decode_wrench_stamped(data)
    except MessageRejected as exc:
        _rejected(monitor, what, exc)
        return
    except ForeignEncoding:
        try:
            msg = deserialize_message(data, WrenchStamped)
        except Exception:
            _undecodable(monitor, what)
            return
    except CdrError:
        _undecodable(monitor, what)
        return
    (feed_cable if what == "cable" else feed_seat)(monitor, msg)
