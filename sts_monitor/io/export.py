"""Tables out of bags for spreadsheets and pandas: balance states, alerts, events and one row per trial.

:func:`bag_tables` reads a bag of the monitor's outputs (``replay --out``, a live recording) and,
optionally, the session bag it judged, into column-oriented tables (``dict`` column -> numpy
array: ``pandas.DataFrame(table)`` takes one as it is); :func:`write_csv` writes each as CSV.
Enumerations appear twice, as the number of the message and as a ``*_name`` column; times as the
stamp [ns] and as seconds since the session's first stamp (``t_s``). The trial table has the labels
of each TRIAL_START (strategy, condition, outcome, ...) and, from the monitor's outputs, its events'
times, alert count, first DANGER and the lowest basin margin.

Parquet is not written: the one well-kept writer (pyarrow) would add more than a hundred megabytes
to an install whose analysts read CSV with pandas in one line (``pd.read_csv``), and pandas users
who want Parquet write it from the DataFrame (``df.to_parquet``) with their own pyarrow.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sts_monitor.errors import StsMonitorError
from sts_monitor.core.vocabulary import EventKind, Failure, Phase, RiskLevel, Topic
from sts_monitor.io.bags import BagReader, ns_from_time

PHASES = {int(v): v.name for v in Phase}
LEVELS = {int(v): v.name for v in RiskLevel}
FAILURES = {int(v): v.name for v in Failure}
KINDS = {int(v): v.name for v in EventKind}
NAMES = {"phase": PHASES, "risk_level": LEVELS, "level": LEVELS, "previous_level": LEVELS,
         "predicted_failure": FAILURES, "kind": KINDS}
TOPICS = {"balance_states": Topic.BALANCE_STATE, "alerts": Topic.ALERT, "events": Topic.TRIAL_EVENTS}
Table = dict[str, np.ndarray]


class ExportError(StsMonitorError):
    """A bag without anything to export (names the bag and the topics it has)."""


def flatten(msg: Any) -> dict[str, Any]:
    """One message's fields as a flat row: header -> ``stamp_ns``, ``frame_id``; fixed arrays ->
    ``name_0``, ``name_1``, ...; enumerations also as ``name_name``."""
    row: dict[str, Any] = {}
    for name in msg.__dataclass_fields__:
        v = getattr(msg, name)
        if name == "header":
            row["stamp_ns"] = ns_from_time(v.stamp)
            row["frame_id"] = str(v.frame_id)
        elif isinstance(v, np.ndarray) or isinstance(v, (list, tuple)):
            for i, x in enumerate(v):
                row[f"{name}_{i}"] = float(x)
        elif hasattr(v, "__dataclass_fields__"):
            row.update({f"{name}.{k}": x for k, x in flatten(v).items()})
        else:
            row[name] = v.item() if isinstance(v, np.generic) else v
            if name in NAMES:
                row[f"{name}_name"] = NAMES[name].get(int(v), f"{name.upper()}_{int(v)}")
    return row


def _table(rows: list[dict[str, Any]], t0_ns: int) -> Table:
    cols: list[str] = []
    for r in rows:
        cols.extend(c for c in r if c not in cols)
    out: Table = {}
    if rows:
        out["t_s"] = np.array([(r.get("stamp_ns", t0_ns) - t0_ns) * 1e-9 for r in rows])
    for c in cols:
        vals = [r.get(c) for r in rows]
        out[c] = np.array(vals, dtype=object if any(isinstance(v, str) or v is None for v in vals) else None)
    return out


@dataclass
class _Trial:
    trial_id: str
    start_ns: int
    labels: dict[str, Any]
    end_ns: int | None = None
    events: dict[str, float] = field(default_factory=dict)


def _trial_rows(session_events: list[Any], out_events: list[Any], states: Table, alerts: Table,
                t0_ns: int) -> Table:
    trials: dict[str, _Trial] = {}
    for ev in session_events + out_events:
        kind, tid = KINDS.get(int(ev.kind), str(ev.kind)), str(ev.trial_id)
        st = ns_from_time(ev.header.stamp)
        if kind == "TRIAL_START" and tid not in trials:
            try:
                labels = json.loads(ev.detail) if str(ev.detail).strip() else {}
            except json.JSONDecodeError:
                labels = {}
            trials[tid] = _Trial(tid, st, labels if isinstance(labels, dict) else {})
        elif tid in trials:
            tr = trials[tid]
            if kind == "TRIAL_END":
                tr.end_ns = st if tr.end_ns is None else tr.end_ns
            else:
                tr.events.setdefault(kind, (st - tr.start_ns) * 1e-9)
    rows: list[dict[str, Any]] = []
    for tr in sorted(trials.values(), key=lambda x: x.start_ns):
        row: dict[str, Any] = {"trial_id": tr.trial_id, "start_ns": tr.start_ns, "start_s": (tr.start_ns - t0_ns) * 1e-9,
                               "duration_s": (tr.end_ns - tr.start_ns) * 1e-9 if tr.end_ns is not None else math.nan}
        for k in ("subject", "strategy", "condition", "outcome", "force_level", "direction", "mass_kg", "height_m"):
            row[k] = tr.labels.get(k, "") if tr.labels.get(k) is not None else ""
        for kind in ("ONSET", "SEAT_OFF", "PERTURBATION_ONSET", "STANDING", "STEP", "SIT"):
            row[f"{kind.lower()}_s"] = tr.events.get(kind, math.nan)
        sel_s = states.get("trial_id", np.array([])) == tr.trial_id if states else np.array([], dtype=bool)
        margins = states["basin_margin"][sel_s].astype(float) if states and sel_s.any() else np.array([])
        row["min_basin_margin"] = float(np.nanmin(margins)) if margins.size and np.isfinite(margins).any() else math.nan
        sel_a = alerts.get("trial_id", np.array([])) == tr.trial_id if alerts else np.array([], dtype=bool)
        row["alerts"] = int(sel_a.sum()) if alerts else 0
        danger = alerts["stamp_ns"][sel_a & (alerts["level"] == int(RiskLevel.DANGER))] if alerts and sel_a.any() else np.array([])
        row["first_danger_s"] = (int(danger.min()) - tr.start_ns) * 1e-9 if danger.size else math.nan
        rows.append(row)
    return _table(rows, t0_ns) if rows else {}


def _read(bag: Path | str, topics: list[str]) -> tuple[dict[str, list[Any]], int | None]:
    got: dict[str, list[Any]] = {t: [] for t in topics}
    first: int | None = None
    with BagReader(bag) as r:
        have = [t for t in topics if t in r.topics]
        for topic, _, stamp, msg in r.messages(topics=have) if have else iter(()):
            got[topic].append(msg)
            first = stamp if first is None else min(first, stamp)
    return got, first


def bag_tables(outputs: Path | str, session: Path | str | None = None) -> dict[str, Table]:
    """``balance_states``, ``alerts``, ``events`` (the monitor's) and ``trials`` of an outputs bag;
    with ``session`` (the bag it judged) the trial labels and the recorded ground-truth events too.

    Raises
    ------
    ExportError
        When neither bag has any of the monitor's topics or trial events.
    """
    out, first = _read(outputs, list(TOPICS.values()))
    sess_events: list[Any] = []
    firsts = [first] if first is not None else []
    if session is not None:
        got, sfirst = _read(session, [Topic.TRIAL_EVENTS])
        sess_events = got[Topic.TRIAL_EVENTS]
        if sfirst is not None:
            firsts.append(sfirst)
    if not firsts:
        raise ExportError(f"{outputs}{' and ' + str(session) if session else ''}: none of "
                          f"{', '.join(TOPICS.values())} to export")
    t0 = min(firsts)
    tables = {name: _table([flatten(m) for m in out[topic]], t0) for name, topic in TOPICS.items()}
    tables["trials"] = _trial_rows(sess_events, out[Topic.TRIAL_EVENTS], tables["balance_states"], tables["alerts"], t0)
    return tables


def write_csv(tables: dict[str, Table], out_dir: Path | str) -> dict[str, Path]:
    """Each non-empty table as ``<name>.csv`` in ``out_dir`` (created; existing files are refused)."""
    d = Path(out_dir)
    paths = {name: d / f"{name}.csv" for name, t in tables.items() if t}
    clash = [str(p) for p in paths.values() if p.exists()]
    if clash:
        raise ExportError(f"{', '.join(clash)} already exist; choose another --out")
    d.mkdir(parents=True, exist_ok=True)
    for name, path in paths.items():
        t = tables[name]
        cols = list(t)
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            for row in zip(*(t[c] for c in cols)):
                w.writerow(["" if v is None or (isinstance(v, float) and math.isnan(v)) else v for v in row])
    return paths
