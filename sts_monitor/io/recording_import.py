"""A lab's recordings (C3D, OpenSim .trc + .mot) -> one session bag that ``fit`` and ``replay`` accept.

Per recording: the markers through a :class:`~sts_monitor.core.body.marker_map.MarkerMap` (labels,
units, axes, occlusion) onto ``/sts/markers``; a cable-force channel onto ``/sts/cable_force`` (the
anterior force, N) and the seat force (a force plate, or a channel) onto ``/sts/seat_force``, both
sampled at the marker frames; and the trials on ``/sts/trial_events``: a ``TRIAL_START`` whose
detail holds the labels (trial id, subject, body, strategy, condition, outcome) and a
``TRIAL_END``. Trials come from a table (:func:`read_trial_table`) or, when none is given, from
the motion itself (:func:`sts_monitor.core.segmentation.cycles.find_cycles` on the hip marker's
height), so one recording with several sit-stand-sit cycles gives several trials. Recordings follow
each other in the bag with a 2 s gap; the marker rate is the file's (100 Hz as well as 480 Hz).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from sts_monitor.core.body.marker_map import STS_MARKERS, MarkerMap, MarkerMapError, map_frames, rotation_to_rep103
from sts_monitor.core.segmentation.cycles import find_cycles
from sts_monitor.core.vocabulary import EventKind, Topic
from sts_monitor.errors import StsMonitorError
from sts_monitor.io import bags
from sts_monitor.io.labels import LabelError, normalise_condition, normalise_outcome, normalise_strategy
from sts_monitor.io.recordings import Recording, RecordingError, read_recording

SESSION_START_NS = 1_767_225_600 * 1_000_000_000  # 2026-01-01T00:00:00Z, as simulated sessions
GAP_S = 2.0
T_MARKERS = "sts_monitor_msgs/msg/MarkerSet"
T_EVENT = "sts_monitor_msgs/msg/TrialEvent"
T_WRENCH = "geometry_msgs/msg/WrenchStamped"


class RecordingImportError(StsMonitorError):
    """Recordings that cannot be imported (names the file, channel, trial or marker)."""


@dataclass(frozen=True)
class Subject:
    """Who was recorded (the labels ``fit`` reads: mass and height scale the basins)."""

    subject: str
    mass_kg: float | None = None
    height_m: float | None = None
    sex: str | None = None


@dataclass(frozen=True)
class TrialWindow:
    """One trial: [start_s, end_s] of a recording's time, with its labels."""

    trial_id: str
    start_s: float
    end_s: float
    strategy: str
    condition: str = "nominal"
    outcome: str = ""
    recording: str = ""  # file name (or stem) the window belongs to; '' = every recording
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class ImportSummary:
    """What was written: the bag, per recording its rate and trials, and what was skipped."""

    bag: Path
    recordings: list[dict[str, Any]] = field(default_factory=list)
    trials: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


def read_trial_table(path: Path | str) -> list[TrialWindow]:
    """Trials from a CSV with columns ``trial_id, start_s, end_s, strategy`` and optionally
    ``recording, condition, outcome`` (other columns are kept as labels).

    Raises
    ------
    RecordingImportError
        Naming the row and column of a missing or bad value.
    """
    p = Path(path)
    try:
        rows = list(csv.DictReader(p.read_text().splitlines()))
    except OSError as exc:
        raise RecordingImportError(f"The trial table {p} cannot be read: {exc}") from exc
    out: list[TrialWindow] = []
    for i, r in enumerate(rows, start=2):
        where = f"{p}, line {i}"
        try:
            tid = (r.get("trial_id") or "").strip()
            if not tid:
                raise RecordingImportError(f"{where}: trial_id is empty")
            start, end = float(r["start_s"]), float(r["end_s"])
            if not end > start:
                raise RecordingImportError(f"{where}: end_s must be after start_s")
            known = {"trial_id", "start_s", "end_s", "strategy", "condition", "outcome", "recording"}
            out.append(TrialWindow(tid, start, end, normalise_strategy(r.get("strategy", ""), where),
                                   normalise_condition(r.get("condition") or "nominal", where),
                                   normalise_outcome(r.get("outcome"), where), (r.get("recording") or "").strip(),
                                   {k: v for k, v in r.items() if k not in known and v not in (None, "")}))
        except (KeyError, ValueError) as exc:
            raise RecordingImportError(f"{where}: {exc}") from exc
        except LabelError as exc:
            raise RecordingImportError(str(exc)) from exc
    return out


def _channel(rec: Recording, spec: str) -> np.ndarray:
    """``NAME`` or ``NAME*SCALE`` (e.g. a load cell in volts: ``Cable*250``) at the marker frames."""
    name, _, scale = spec.partition("*")
    try:
        k = float(scale) if scale else 1.0
    except ValueError:
        raise RecordingImportError(f"channel {spec!r}: the scale after '*' must be a number") from None
    return rec.channel_at_frames(name.strip()) * k


def _seat_force(rec: Recording, spec: str, mm: MarkerMap) -> np.ndarray:
    """Vertical seat force [N] at the marker frames, positive while seated (the plate reads the
    force on it, the monitor wants the force on the subject: the sign that makes the first
    second's median positive is taken)."""
    if spec.startswith("plate") and "." not in spec:
        comps = np.stack([rec.channel_at_frames(f"{spec}.F{a}") for a in "xyz"], axis=1)
        fz = (comps @ rotation_to_rep103(mm.anterior, mm.up).T)[:, 2]
    else:
        fz = _channel(rec, spec)
    head = fz[: max(1, int(rec.rate_hz))]
    return -fz if np.nanmedian(head) < 0 else fz


def windows_for(rec: Recording, markers: np.ndarray, visible: np.ndarray, table: Sequence[TrialWindow] | None,
                subject: str, strategy: str, condition: str, outcome: str = "") -> list[TrialWindow]:
    """The recording's trials: the table's rows for this file, else the rises found in the motion."""
    t = rec.times
    if table is not None:
        names = {rec.source.name, rec.source.stem}
        return [w for w in table if not w.recording or w.recording in names]
    hip = STS_MARKERS.index("hip")
    height = np.where(visible[:, hip], markers[:, hip, 2], np.nan)
    return [TrialWindow(f"{subject}_{strategy}_{rec.source.stem}_{k:02d}", c.start_s, c.end_s, strategy, condition, outcome,
                        extra={"found_from": "hip marker height", "rise_s": round(c.rise_s, 4)})
            for k, c in enumerate(find_cycles(t, height), start=1)]


def _labels(w: TrialWindow, who: Subject, rec: Recording, mm: MarkerMap) -> dict[str, Any]:
    d: dict[str, Any] = {"trial_id": w.trial_id, "subject": who.subject, "strategy": w.strategy,
                         "condition": w.condition, "outcome": w.outcome or None, "source": rec.source.name,
                         "source_start_s": round(w.start_s, 6), "source_end_s": round(w.end_s, 6),
                         "frame_rate_hz": rec.rate_hz, "marker_map": mm.name,
                         "times_relative_to": "TRIAL_START stamp", **w.extra}
    for k, v in (("mass_kg", who.mass_kg), ("height_m", who.height_m), ("sex", who.sex)):
        if v not in (None, ""):
            d[k] = v
    return d


def _write_recording(w: bags.BagWriter, rec: Recording, mm: MarkerMap, who: Subject, trials: list[TrialWindow],
                     cable: np.ndarray | None, seat: np.ndarray | None, t0_ns: int, markers: np.ndarray,
                     visible: np.ndarray) -> int:
    """Write one recording from ``t0_ns`` on; returns the stamp of its last frame."""
    store = bags.get_typestore()
    MarkerSet, TrialEvent = store.types[T_MARKERS], store.types[T_EVENT]
    Wrench, WrenchStamped = store.types["geometry_msgs/msg/Wrench"], store.types[T_WRENCH]
    t = rec.times - rec.times[0]
    stamps = t0_ns + np.round(t * 1e9).astype(np.int64)
    zero = bags.vector3(0.0, 0.0, 0.0)
    events = []
    for tr in trials:
        s = t0_ns + int(round((tr.start_s - rec.times[0]) * 1e9))
        e = t0_ns + int(round((tr.end_s - rec.times[0]) * 1e9))
        events.append((s, TrialEvent(header=bags.header(s), trial_id=tr.trial_id, kind=int(EventKind.TRIAL_START),
                                     percent_sts=math.nan, detail=json.dumps(_labels(tr, who, rec, mm), sort_keys=True))))
        events.append((e, TrialEvent(header=bags.header(e), trial_id=tr.trial_id, kind=int(EventKind.TRIAL_END),
                                     percent_sts=math.nan, detail=tr.outcome)))
    events.sort(key=lambda x: x[0])
    ei = 0
    for i, st in enumerate(map(int, stamps)):
        while ei < len(events) and events[ei][0] <= st:
            w.write(Topic.TRIAL_EVENTS, T_EVENT, events[ei][0], events[ei][1])
            ei += 1
        hdr = bags.header(st)
        pts = [bags.point(*(np.nan_to_num(markers[i, j]))) for j in range(len(STS_MARKERS))]
        w.write(Topic.MARKERS, T_MARKERS, st, MarkerSet(header=hdr, subject=who.subject, names=list(STS_MARKERS),
                                                          positions=pts, visible=np.asarray(visible[i], dtype=bool)))
        if cable is not None:
            w.write(Topic.CABLE_FORCE, T_WRENCH, st, WrenchStamped(
                header=hdr, wrench=Wrench(force=bags.vector3(float(cable[i]), 0.0, 0.0), torque=zero)))
        if seat is not None:
            w.write(Topic.SEAT_FORCE, T_WRENCH, st, WrenchStamped(
                header=hdr, wrench=Wrench(force=bags.vector3(0.0, 0.0, float(seat[i])), torque=zero)))
    for sn, ev in events[ei:]:
        w.write(Topic.TRIAL_EVENTS, T_EVENT, sn, ev)
    return int(stamps[-1]) if len(stamps) else t0_ns


def _with_forces(rec: Recording, forces: Path | None) -> Recording:
    if forces is None:
        return rec
    f = read_recording(forces)
    rec.channels.update(f.channels)
    rec.channel_rate_hz, rec.channel_start_s = f.channel_rate_hz, f.channel_start_s
    return rec


def import_recordings(paths: Sequence[Path | str], out: Path | str, marker_map: MarkerMap, who: Subject,
                      strategy: str = "N", condition: str = "nominal", table: Sequence[TrialWindow] | None = None,
                      cable: str | None = None, seat: str | None = None,
                      forces: Sequence[Path | str] | None = None, outcome: str = "") -> ImportSummary:
    """Import ``paths`` into the new bag ``out`` (see the module docstring).

    Every input is read and checked (markers of the map, channels, trial windows) before the bag is
    created. ``forces`` pairs a ``.mot`` with each ``.trc`` (same order). ``outcome`` labels the
    trials found from the motion (``success`` for a calibration session of plain rises: ``fit``
    builds the nominal template from successful trials only); '' leaves it unknown, because the hip
    height alone cannot tell a completed rise from one saved by a step.

    Raises
    ------
    RecordingImportError
        For an unreadable file, a label or channel that is missing, or a recording without trials.
    """
    folder = bags.bag_folder(out)
    if folder.exists():
        raise RecordingImportError(f"The output bag {folder} already exists; remove it or choose another --out")
    if forces is not None and len(forces) != len(paths):
        raise RecordingImportError(f"{len(forces)} force files for {len(paths)} recordings: give one per recording")
    try:
        strategy = normalise_strategy(strategy, "--strategy")
        condition = normalise_condition(condition, "--condition")
        outcome = normalise_outcome(outcome or None, "--outcome")
    except LabelError as exc:
        raise RecordingImportError(str(exc)) from exc
    prepared = []
    summary = ImportSummary(folder)
    for k, p in enumerate(paths):
        try:
            rec = _with_forces(read_recording(p), Path(forces[k]) if forces is not None else None)
            mk, vis = map_frames(marker_map, rec.labels, rec.positions, rec.valid)
            cab = _channel(rec, cable) if cable else None
            st = _seat_force(rec, seat, marker_map) if seat else None
        except (RecordingError, MarkerMapError) as exc:
            raise RecordingImportError(str(exc)) from exc
        trials = windows_for(rec, mk, vis, table, who.subject, strategy, condition, outcome)
        if not trials:
            raise RecordingImportError(f"{p}: no trials (no rise found in the hip marker's height, and no trial table row "
                               "for this file); give them with --trials")
        lo, hi = rec.times[0], rec.times[-1]
        bad = [tr.trial_id for tr in trials if tr.start_s < lo - 1e-9 or tr.end_s > hi + 1e-9]
        if bad:
            raise RecordingImportError(f"{p}: trial(s) {', '.join(bad)} lie outside the recording ({lo:.3f}-{hi:.3f} s)")
        prepared.append((rec, mk, vis, cab, st, trials))
    ids = [tr.trial_id for *_, trials in prepared for tr in trials]
    dup = sorted({x for x in ids if ids.count(x) > 1})
    if dup:
        raise RecordingImportError(f"trial id(s) {', '.join(dup)} occur more than once")
    t0 = SESSION_START_NS
    with bags.BagWriter(folder, storage="mcap", compression="zstd") as w:
        for rec, mk, vis, cab, st, trials in prepared:
            last = _write_recording(w, rec, marker_map, who, trials, cab, st, t0, mk, vis)
            summary.recordings.append({"file": str(rec.source), "rate_hz": rec.rate_hz, "frames": len(rec.times),
                                       "trials": [tr.trial_id for tr in trials],
                                       "visible_share": round(float(vis.mean()), 4) if vis.size else 0.0})
            summary.trials.extend(tr.trial_id for tr in trials)
            t0 = last + int(GAP_S * 1e9)
    return summary
