"""The message-level steps the nodes run, as plain code shared with ``sts-monitor replay``.

``com_estimator`` and ``balance_monitor`` call exactly these functions on their (rclpy) messages,
and replay calls them on the same messages read by rosbags, so a replay reproduces a live run.
No rclpy import here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.live.monitor import BalanceMonitor, MonitorOutput
from sts_monitor.core.body.online_com import OnlineComEstimator, SampleStatus
from sts_monitor.messages.conversions import com_fields, com_to_core, markers_to_core
from sts_monitor.messages.validation import MAX_MARKERS, MessageRejected, check_strings, header_stamp_ns, stamp_problem
from sts_monitor.core.vocabulary import EventKind

FloatArray = NDArray[np.float64]
NAN3 = (math.nan, math.nan, math.nan)


@dataclass
class ComOut:
    """What com_estimator publishes for one MarkerSet (ComState fields, REP-103 triples)."""

    stamp_ns: int
    frame_id: str
    subject: str
    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    acceleration: tuple[float, float, float]
    valid: bool
    filter_lag: float
    status: str


def estimate_com(est: OnlineComEstimator, msg: Any, frame_id: str, counters: Any) -> ComOut | None:
    """One MarkerSet through the estimator; None when the frame is dropped (duplicate stamp).

    A frame in the wrong lab frame gives an invalid ComState carrying that frame id (so the
    monitor says UNKNOWN and names it); its markers are not used. A frame whose stamp is not a
    time, with more than ``MAX_MARKERS`` markers or overlong strings is dropped and counted
    (``rejected``; :mod:`sts_monitor.messages.validation`).
    """
    try:
        stamp = header_stamp_ns(msg.header)
        frame = str(msg.header.frame_id)
        check_strings(frame_id=frame, subject=str(msg.subject))
        if max(len(msg.names), len(msg.positions), len(msg.visible)) > MAX_MARKERS:
            raise MessageRejected(f"MarkerSet of more than {MAX_MARKERS} markers")
    except MessageRejected:
        counters["rejected"] += 1
        return None
    if frame_id and frame != frame_id:
        counters["wrong_frame"] += 1
        return ComOut(stamp, frame, str(msg.subject), NAN3, NAN3, NAN3, False, float(est.lag), "wrong_frame")
    markers, problem = markers_to_core(msg)
    if problem:
        counters["malformed"] += 1
    e = est.update_markers(stamp, markers)
    if e.status is SampleStatus.DROPPED_STAMP:
        counters["dropped_stamp"] += 1
        return None
    counters[e.status.name.lower()] += 1
    if est.rate_mismatch:  # frames arrive at another rate than rate_hz: reported on /diagnostics
        counters["rate_mismatch"] += 1
    f = com_fields(e.position, e.velocity, e.acceleration)
    return ComOut(stamp, frame, str(msg.subject), f["position"], f["velocity"], f["acceleration"], bool(e.valid),
                  float(est.lag), e.status.name.lower())


def _rejected(monitor: BalanceMonitor, why: str) -> MonitorOutput:
    """A ComState refused by :mod:`sts_monitor.messages.validation`: no output, counted, and a doubt
    (UNKNOWN until the subject is seen seated again)."""
    monitor.counters["rejected_com"] += 1
    monitor.guard.doubt(f"a ComState refused: {why}")
    return MonitorOutput(None)


def judge_com(monitor: BalanceMonitor, msg: Any) -> MonitorOutput:
    """One ComState (rclpy or rosbags message) through the monitor."""
    why = stamp_problem(int(msg.header.stamp.sec), int(msg.header.stamp.nanosec))
    if why:
        return _rejected(monitor, why)
    stamp, pos, vel, acc, valid, lag, subject, frame = com_to_core(msg)
    return monitor.on_com(stamp, pos, vel, acc, valid, lag, subject, frame)


def judge_com_fields(monitor: BalanceMonitor, f: Any) -> MonitorOutput:
    """A decoded ComState (:class:`sts_monitor.messages.cdr.ComFields`) through the monitor; same values
    as :func:`judge_com` on the message (REP-103 x/z are the core x/y)."""
    why = stamp_problem(f.sec, f.nanosec)
    if why:
        return _rejected(monitor, why)
    p, v, a = f.position, f.velocity, f.acceleration
    return monitor.on_com(f.stamp_ns, (p[0], p[2]), (v[0], v[2]), (a[0], a[2]), f.valid, f.filter_lag, f.subject,
                          f.frame_id)


def judge_com_out(monitor: BalanceMonitor, c: ComOut) -> MonitorOutput:
    """A :class:`ComOut` straight into the monitor (replay without serialising); same values as
    :func:`judge_com` on the ComState built from it."""
    pos = np.array([c.position[0], c.position[2]])
    vel = np.array([c.velocity[0], c.velocity[2]])
    acc = np.array([c.acceleration[0], c.acceleration[2]])
    return monitor.on_com(c.stamp_ns, pos, vel, acc, c.valid, c.filter_lag, c.subject, c.frame_id)


def _side_stamp(monitor: BalanceMonitor, msg: Any, what: str) -> int | None:
    """The stamp of a side-channel message, or None (counted ``rejected_<what>``, and a doubt: UNKNOWN
    until the subject is seen seated again) when it is not a time."""
    try:
        return header_stamp_ns(msg.header)
    except MessageRejected as exc:
        monitor.counters[f"rejected_{what}"] += 1
        monitor.guard.doubt(f"a {what} message refused: {exc}")
        return None


def _frame_ok(monitor: BalanceMonitor, frame: str, what: str) -> bool:
    want = monitor.config.frame_id
    if want and frame != want:
        monitor.counters[f"wrong_frame_{what}"] += 1
        return False
    return True


def feed_cable(monitor: BalanceMonitor, msg: Any) -> None:
    """A cable-force WrenchStamped (net horizontal force, force.x) into the monitor."""
    if _frame_ok(monitor, str(msg.header.frame_id), "cable") and (ns := _side_stamp(monitor, msg, "cable")) is not None:
        monitor.on_cable_force(ns, float(msg.wrench.force.x))


def feed_seat(monitor: BalanceMonitor, msg: Any) -> None:
    """A seat-force WrenchStamped (vertical force, force.z) into the monitor."""
    if _frame_ok(monitor, str(msg.header.frame_id), "seat") and (ns := _side_stamp(monitor, msg, "seat")) is not None:
        monitor.on_seat_force(ns, float(msg.wrench.force.z))


def feed_toe(monitor: BalanceMonitor, msg: Any) -> None:
    """The toe marker of a MarkerSet (step detection) into the monitor, if visible."""
    if not _frame_ok(monitor, str(msg.header.frame_id), "markers"):
        return
    if len(msg.names) > MAX_MARKERS or (ns := _side_stamp(monitor, msg, "markers")) is None:
        return
    names = list(msg.names)
    if "toe" in names and len(names) == len(msg.positions) == len(msg.visible):
        i = names.index("toe")
        if msg.visible[i]:
            monitor.on_toe(ns, float(msg.positions[i].x))


def feed_trial_start(monitor: BalanceMonitor, msg: Any) -> None:
    """A TrialEvent into the monitor if it is a TRIAL_START (kind 7) with a trial id: the lab's trial."""
    if int(msg.kind) == EventKind.TRIAL_START and str(msg.trial_id) and len(str(msg.trial_id)) <= 256 \
            and (ns := _side_stamp(monitor, msg, "trial_start")) is not None:
        monitor.on_trial_start(ns, str(msg.trial_id))
