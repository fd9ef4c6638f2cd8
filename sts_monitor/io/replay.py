"""The live pipeline on a bag, without DDS: ``com_estimator`` → ``balance_monitor`` as fast as it can.

:func:`run_replay` runs exactly what the live nodes run (through :mod:`sts_monitor.messages.pipeline`
and the same parameter files, :mod:`sts_monitor.io.node_params`) on the messages of a bag read with
rosbags, and can write BalanceState / RiskAlert / TrialEvent to a new MCAP bag. Never imports rclpy.
With the same bag, profile and parameters, the outputs equal those of a live run over DDS
(``processing_latency`` aside, a wall-clock measurement): :func:`parity` checks that on a recording.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sts_monitor.core.live.monitor import AlertSample, BalanceMonitor, BalanceSample, EventSample, MonitorOutput
from sts_monitor.core.profile import SubjectProfile
from sts_monitor.errors import StsMonitorError
from sts_monitor.io.bags import BagReader, BagWriter, bag_folder, header, new_msg
from sts_monitor.io.labels import trial_start_strategy
from sts_monitor.io.node_params import BALANCE_PARAMS, COM_PARAMS, com_estimator, defaults, monitor_config, strategy_code
from sts_monitor.messages.conversions import alert_fields, balance_fields, comparable, event_fields
from sts_monitor.messages.pipeline import (ComOut, estimate_com, feed_cable, feed_seat, feed_toe, feed_trial_start,
                                           judge_com, judge_com_out)
from sts_monitor.core.vocabulary import EventKind, Topic

OUT_STATE = (Topic.BALANCE_STATE, "sts_monitor_msgs/msg/BalanceState")
OUT_ALERT = (Topic.ALERT, "sts_monitor_msgs/msg/RiskAlert")
OUT_EVENT = (Topic.TRIAL_EVENTS, "sts_monitor_msgs/msg/TrialEvent")
LEVELS = {0: "OK", 1: "CAUTION", 2: "DANGER", 3: "UNKNOWN"}
FAILURES = {0: "NONE", 1: "STEP", 2: "SIT"}
KINDS = {0: "ONSET", 1: "SEAT_OFF", 2: "PERTURBATION_ONSET", 3: "STEP", 4: "SIT", 5: "STANDING", 6: "TRIAL_END",
         7: "TRIAL_START"}


class ReplayError(StsMonitorError):
    """A bag that cannot be replayed (the message names the bag and what it lacks)."""


@dataclass
class ReplayResult:
    """Everything a replay produced, in order, plus the inputs the monitor judged."""

    states: list[BalanceSample] = field(default_factory=list)
    latencies: list[float] = field(default_factory=list)  # s, per state
    alerts: list[AlertSample] = field(default_factory=list)
    events: list[EventSample] = field(default_factory=list)
    coms: list[ComOut] = field(default_factory=list)  # markers mode, with keep_coms
    counters: dict[str, int] = field(default_factory=dict)
    messages_in: int = 0
    elapsed_s: float = 0.0
    frame_id: str = "world"
    com_source: str = "markers"  # what was judged: "markers" (estimated) or "com" (the bag's /sts/com)
    first_stamp_ns: int | None = None  # bag time of the first message read: the timeline's zero
    out: Path | None = None  # the bag folder written (``out`` normalised by :func:`~sts_monitor.io.bags.bag_folder`)

    @property
    def invalid_samples(self) -> int:
        """Judged samples whose CoM was invalid (the monitor said UNKNOWN for want of a CoM)."""
        return int(self.counters.get("monitor.invalid_com", 0))

    @property
    def all_invalid(self) -> bool:
        """No sample had a valid CoM (or none was judged): nothing in this run can be scored."""
        return not self.states or self.invalid_samples >= len(self.states)


class _OutputSink:
    """Collects the monitor's outputs into a :class:`ReplayResult` and, given a writer, into the output bag."""

    def __init__(self, res: ReplayResult, writer: BagWriter | None, frame_id: str) -> None:
        self.res = res
        self.writer = writer
        self.frame_id = frame_id  # the configured frame; '' keeps the input's

    def emit(self, o: MonitorOutput, latency: float, frame: str) -> None:
        """Record one monitor call's state, alert and events, stamped with the frame they will carry."""
        res, writer = self.res, self.writer
        frame_out = self.frame_id or frame
        res.frame_id = frame_out
        if o.state is not None:
            res.states.append(o.state)
            res.latencies.append(latency)
            if writer is not None:
                msg = new_msg(OUT_STATE[1], header=header(o.state.stamp_ns, frame_out), **balance_fields(o.state, latency))
                writer.write(OUT_STATE[0], OUT_STATE[1], o.state.stamp_ns, msg)
        if o.alert is not None:
            res.alerts.append(o.alert)
            if writer is not None:
                msg = new_msg(OUT_ALERT[1], header=header(o.alert.stamp_ns, frame_out), **alert_fields(o.alert))
                writer.write(OUT_ALERT[0], OUT_ALERT[1], o.alert.stamp_ns, msg)
        for e in o.events:
            res.events.append(e)
            if writer is not None:
                msg = new_msg(OUT_EVENT[1], header=header(e.stamp_ns, frame_out), **event_fields(e))
                writer.write(OUT_EVENT[0], OUT_EVENT[1], o.state.stamp_ns if o.state else e.stamp_ns, msg)


COM_SOURCES = ("auto", "markers", "com")


def choose_com_source(bag: Path | str, reader: BagReader, requested: str, needed: tuple[str, ...]) -> str:
    """``markers`` (estimate the CoM from /sts/markers) or ``com`` (judge the bag's /sts/com).

    ``auto`` takes the markers when the bag's first MarkerSet names every marker the CoM model needs
    (``needed``), else the bag's /sts/com: a CoM-only session (an external real-time CoM source such
    as OpenSim RT, perhaps with a toe marker for step detection) replays without flags.

    Raises
    ------
    ReplayError
        When the requested source is not in the bag, naming what it has (and the missing markers).
    """
    have = reader.topics
    if requested not in COM_SOURCES:
        raise ReplayError(f"Unknown CoM source {requested!r}; use one of {', '.join(COM_SOURCES)}")
    if requested == "com":
        if Topic.COM not in have:
            raise ReplayError(f"The bag {bag} has no {Topic.COM} topic (it has {sorted(have)})")
        return "com"
    if Topic.MARKERS not in have:
        if requested == "auto" and Topic.COM in have:
            return "com"
        raise ReplayError(f"The bag {bag} has no {Topic.MARKERS} topic (it has {sorted(have)})")
    first = next(reader.messages([Topic.MARKERS]), None)
    names = set(first[3].names) if first is not None else set()
    missing = [n for n in needed if n not in names]
    if not missing:
        return "markers"
    if requested == "auto" and Topic.COM in have:
        return "com"
    raise ReplayError(f"The bag {bag}: its {Topic.MARKERS} lack {', '.join(missing)} (the CoM model needs "
                      f"{', '.join(needed)}){'' if Topic.COM in have else f', and it has no {Topic.COM}'}")


def _input_topics(bag: Path | str, have: dict[str, str], com_direct: bool, use_toe: bool,
                  trial_events: bool) -> list[str]:
    """The bag's topics a replay reads; the CoM source (markers, or /sts/com) must be there."""
    source = Topic.COM if com_direct else Topic.MARKERS
    if source not in have:
        raise ReplayError(f"The bag {bag} has no {source} topic (it has {sorted(have)})")
    wanted = [t for t in (source, Topic.CABLE_FORCE, Topic.SEAT_FORCE) if t in have]
    if com_direct and use_toe and Topic.MARKERS in have:
        wanted.append(Topic.MARKERS)
    if trial_events and Topic.TRIAL_EVENTS in have:
        wanted.append(Topic.TRIAL_EVENTS)
    return wanted


def run_replay(bag: Path | str, profile: SubjectProfile, strategy: str | None = None,
               params: dict[str, Any] | None = None, com_params: dict[str, Any] | None = None,
               com_direct: bool = False, out: Path | str | None = None, keep_coms: bool = False,
               follow_strategy: bool = False, until_s: float | None = None, lab_trials: bool = True,
               com_source: str | None = None) -> ReplayResult:
    """Replay ``bag`` through the live pipeline's core and optionally write the outputs to ``out``.

    Parameters
    ----------
    bag : path
        A session bag (MCAP or sqlite3) with /sts/markers (or /sts/com with ``com_direct``) and
        optionally /sts/cable_force, /sts/seat_force.
    profile : SubjectProfile
    strategy : str, optional
        Overrides ``params["strategy"]``.
    params, com_params : dict, optional
        balance_monitor / com_estimator parameter values (:mod:`sts_monitor.io.node_params`);
        defaults when omitted.
    com_direct : bool
        Judge the bag's /sts/com instead of estimating the CoM from /sts/markers (``com_source="com"``).
    out : path, optional
        New MCAP bag folder for BalanceState, RiskAlert and TrialEvent (``X.mcap`` names the folder
        ``X``, see :func:`~sts_monitor.io.bags.bag_folder`); it must not exist, and is created only
        once the input bag has been opened and its CoM source found.
    keep_coms : bool
        Keep every estimated CoM in :attr:`ReplayResult.coms` (markers mode).
    follow_strategy : bool
        Switch the monitor's strategy at every TRIAL_START of the bag's /sts/trial_events to the
        trial's labelled strategy, as the bag player's ``--set-strategy`` does live (an operator
        telling the monitor which strategy the subject was asked to use).
    until_s : float, optional
        Only the messages within this many seconds (bag time) of the first one, like the player's
        ``--until``.
    lab_trials : bool
        Hand every TRIAL_START of the bag's /sts/trial_events to the monitor
        (:meth:`~sts_monitor.core.live.monitor.BalanceMonitor.on_trial_start`: the lab's trial ids),
        as the live node does with its ``trial_start_topic``.
    com_source : str, optional
        ``auto`` | ``markers`` | ``com`` (:func:`choose_com_source`); default ``com`` with
        ``com_direct``, else ``markers`` (``auto`` is what ``sts-monitor replay`` uses).

    Raises
    ------
    ReplayError
        When the bag lacks the CoM source; the profile's and bags' own errors pass through.
    """
    p = dict(defaults(BALANCE_PARAMS), **(params or {}))
    cp = dict(defaults(COM_PARAMS), **(com_params or {}))
    strategy = strategy_code(strategy or p["strategy"])
    cfg = monitor_config(p)
    monitor = BalanceMonitor(None, strategy, cfg)
    monitor.load_profile(profile, strategy)
    est = com_estimator(cp, profile.sex)
    com_counters: Counter[str] = Counter()
    res = ReplayResult()
    use_toe = bool(p["use_markers_for_step"])
    source = com_source or ("com" if com_direct else "markers")
    folder = bag_folder(out) if out is not None else None
    if folder is not None and folder.exists():
        raise ReplayError(f"The output bag {folder} already exists; remove it or choose another")
    writer = BagWriter(folder) if folder is not None else None
    res.out = folder
    sink = _OutputSink(res, writer, cfg.frame_id)
    current_strategy: str | None = None
    t0 = time.perf_counter()
    try:
        with BagReader(bag) as reader:  # the input is checked before the output is created
            source = choose_com_source(bag, reader, source, tuple(est.model.markers) if est.model is not None else ())
            com_direct = source == "com"
            res.com_source = source
            wanted = _input_topics(bag, reader.topics, com_direct, use_toe, follow_strategy or lab_trials)
            if writer is not None:
                writer.__enter__()
            first_ns: int | None = None
            for topic, _, log_ns, msg in reader.messages(topics=wanted):
                if first_ns is None:
                    first_ns = log_ns
                    res.first_stamp_ns = log_ns
                if until_s is not None and (log_ns - first_ns) * 1e-9 > until_s:
                    break
                res.messages_in += 1
                if topic == Topic.TRIAL_EVENTS:
                    if lab_trials and int(msg.kind) == EventKind.TRIAL_START:
                        feed_trial_start(monitor, msg)
                    st = trial_start_strategy(msg) if follow_strategy else ""
                    if st and st != current_strategy:  # exactly when the bag player calls SetStrategy
                        try:
                            monitor.set_strategy(st)
                            current_strategy = st
                        except StsMonitorError:  # refused live too: the monitor keeps its strategy
                            res.counters["strategy_refused"] = res.counters.get("strategy_refused", 0) + 1
                    continue
                if topic == Topic.MARKERS:
                    if use_toe:
                        feed_toe(monitor, msg)
                    if com_direct:
                        continue
                    c = estimate_com(est, msg, cp["frame_id"], com_counters)
                    if c is None:
                        continue
                    if keep_coms:
                        res.coms.append(c)
                    t_in = time.perf_counter_ns()
                    o = judge_com_out(monitor, c)
                    sink.emit(o, (time.perf_counter_ns() - t_in) * 1e-9, c.frame_id)
                elif topic == Topic.COM:
                    t_in = time.perf_counter_ns()
                    o = judge_com(monitor, msg)
                    sink.emit(o, (time.perf_counter_ns() - t_in) * 1e-9, str(msg.header.frame_id))
                elif topic == Topic.CABLE_FORCE:
                    feed_cable(monitor, msg)
                elif topic == Topic.SEAT_FORCE:
                    feed_seat(monitor, msg)
    finally:
        if writer is not None and writer.is_open:
            writer.__exit__(None, None, None)
    res.elapsed_s = time.perf_counter() - t0
    res.counters = {**res.counters, **{f"monitor.{k}": int(v) for k, v in monitor.counters.items()},
                    **{f"com.{k}": int(v) for k, v in com_counters.items()}}
    return res


def timeline(res: ReplayResult, t0_ns: int | None = None) -> list[str]:
    """Readable lines: every alert and event, in time order, in seconds since ``t0_ns`` (default:
    the bag's first message, :attr:`ReplayResult.first_stamp_ns`; the bag clock is epoch time)."""
    rows: list[tuple[int, str]] = []
    for a in res.alerts:
        lead = f", lead {a.lead_time:.2f} s" if math.isfinite(a.lead_time) else ""
        pct = f"{100 * a.percent_sts:5.1f} %STS" if math.isfinite(a.percent_sts) else "      --  "
        rows.append((a.stamp_ns, f"ALERT {LEVELS[a.previous_level]:>7} -> {LEVELS[a.level]:<7} {FAILURES[a.predicted_failure]:<4} "
                                 f"{pct} {a.trial_id:<12} {a.reason}{lead}"))
    for e in res.events:
        pct = f"{100 * e.percent_sts:5.1f} %STS" if math.isfinite(e.percent_sts) else "      --  "
        rows.append((e.stamp_ns, f"event {KINDS.get(e.kind, e.kind):<18} {pct} {e.trial_id:<12} {e.detail}"))
    rows.sort(key=lambda r: r[0])
    zero = t0_ns if t0_ns is not None else (res.first_stamp_ns if res.first_stamp_ns is not None
                                            else (rows[0][0] if rows else 0))
    return [f"{(ns - zero) * 1e-9:9.3f} s  {text}" for ns, text in rows]


def result_messages(res: ReplayResult) -> dict[str, list[Any]]:
    """The replay's outputs as rosbags messages, per output topic (what ``out`` would hold)."""
    f = res.frame_id
    return {OUT_STATE[0]: [new_msg(OUT_STATE[1], header=header(s.stamp_ns, f), **balance_fields(s, lat))
                           for s, lat in zip(res.states, res.latencies)],
            OUT_ALERT[0]: [new_msg(OUT_ALERT[1], header=header(a.stamp_ns, f), **alert_fields(a)) for a in res.alerts],
            OUT_EVENT[0]: [new_msg(OUT_EVENT[1], header=header(e.stamp_ns, f), **event_fields(e)) for e in res.events]}


def parity(live_bag: Path | str, res: ReplayResult) -> dict[str, Any]:
    """Compare a live recording with a replay: per output topic, counts and whether the sequences are equal.

    Messages are compared field by field (NaN equals NaN; ``processing_latency`` is skipped because it
    is a wall-clock measurement). The first differing index is reported when they differ.
    Returns ``{"identical": bool, <topic>: {"live": n, "replay": n, "identical": bool[, "first_difference": i]}}``.
    """
    replay = result_messages(res)
    live: dict[str, list[Any]] = {t: [] for t in replay}
    with BagReader(live_bag) as r:
        have = [t for t in replay if t in r.topics]
        for topic, _, _, msg in r.messages(topics=have):
            live[topic].append(msg)
    out: dict[str, Any] = {"identical": True}
    for topic in replay:
        a = [comparable(m) for m in live[topic]]
        b = [comparable(m) for m in replay[topic]]
        same = a == b
        first = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), None if len(a) == len(b) else min(len(a), len(b)))
        out[topic] = {"live": len(a), "replay": len(b), "identical": same, **({"first_difference": first} if not same else {})}
        out["identical"] = out["identical"] and same
    return out
