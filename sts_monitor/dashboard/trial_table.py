"""The trial table: per trial the labelled outcome, the monitor's detected outcome, whether a
failure was caught in time and the lead time.

Trials are the labelled windows ``TRIAL_START .. TRIAL_END`` of the ground truth (the session's
``/sts/trial_events``, played on ``/sts/ground_truth/trial_events``; a lab's operator cue, on
``/sts/perturbation/cue``, opens a window too). The monitor's own events and alerts are assigned
to a window by their stamps, so the order in which the topics arrive does not matter. Without any
labelled window the monitor's own trials (its trial ids) make the rows, labelled outcome unknown.

Rules (the same as the session evaluation, ``sts-monitor replay --evaluate``):

* labelled outcome: the TRIAL_START labels' ``outcome`` if given, else the first labelled STEP or
  SIT event in the window, else ``success`` once the window has closed;
* failure onset: the labelled STEP / SIT stamp (Holmes 2020 §2.1.3: the toe moves 7.62 cm, or
  v_x < 0 and v_y < 0);
* detected: the first STEP / SIT event the monitor published in the window, else ``success``
  once the monitor's own output has gone past the window's end (the monitor lags the labels by its
  filter and queue delays; until then the row says it is pending);
* caught: a failure whose first DANGER *prediction* (an alert to DANGER whose reason is not a
  detection) comes before the failure onset; lead time = onset - that alert;
* a DANGER prediction in a trial that succeeded is a false alarm.
"""

from __future__ import annotations

import bisect
import json
import math
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from sts_monitor.core.live.monitor import AlertSample, EventSample
from sts_monitor.core.live.risk import Failure, RiskLevel
from sts_monitor.core.segmentation.online import EventKind

_FAIL_KINDS = {int(EventKind.STEP): "step", int(EventKind.SIT): "sit"}


def is_prediction(alert: AlertSample) -> bool:
    """An alert to DANGER that predicts a failure (not the report of a detected step or sit)."""
    return alert.level == int(RiskLevel.DANGER) and not alert.reason.endswith("detected")


@dataclass
class TrialRow:
    """One labelled (or, without labels, one monitored) trial with what fell in its window."""

    trial_id: str
    start_ns: int
    end_ns: int | None = None
    labels: dict[str, Any] = field(default_factory=dict)
    truth_failure: tuple[int, str] | None = None      # (stamp, "step" | "sit") of the labelled onset
    detected: tuple[int, str] | None = None           # first STEP / SIT the monitor published
    judged: bool = False                              # the monitor's output has passed the window's end
    monitor_trial: str = ""
    predictions: list[AlertSample] = field(default_factory=list)
    max_level: int = int(RiskLevel.OK)

    def contains(self, stamp_ns: int) -> bool:
        return stamp_ns >= self.start_ns and (self.end_ns is None or stamp_ns <= self.end_ns)

    @property
    def closed(self) -> bool:
        return self.end_ns is not None

    def labelled_outcome(self) -> str:
        """``success`` | ``step`` | ``sit``, or ``""`` while unknown."""
        out = str(self.labels.get("outcome") or "")
        if out in ("success", "step", "sit"):
            return out
        if self.truth_failure is not None:
            return self.truth_failure[1]
        return "success" if self.closed and self.labels else ""

    def add_event(self, e: EventSample) -> None:
        if e.trial_id and not self.monitor_trial:
            self.monitor_trial = e.trial_id
        if e.kind in _FAIL_KINDS and (self.detected is None or e.stamp_ns < self.detected[0]):
            self.detected = (e.stamp_ns, _FAIL_KINDS[e.kind])

    def add_alert(self, a: AlertSample) -> None:
        if a.level != int(RiskLevel.UNKNOWN):
            self.max_level = max(self.max_level, a.level)
        if is_prediction(a):
            self.predictions.append(a)
        if a.trial_id and not self.monitor_trial:
            self.monitor_trial = a.trial_id

    def summary(self, origin_ns: int) -> dict[str, Any]:
        """The row as the page shows it (times in s since ``origin_ns``)."""
        lab = self.labelled_outcome()
        det = self.detected[1] if self.detected else ("success" if self.closed and self.judged else "")
        row: dict[str, Any] = {"trial_id": self.trial_id, "monitor_trial": self.monitor_trial,
                               "condition": str(self.labels.get("condition", "")),
                               "strategy": str(self.labels.get("strategy", "")),
                               "start_s": round((self.start_ns - origin_ns) * 1e-9, 3),
                               "labelled": lab, "detected": det, "open": not self.closed,
                               "max_level": RiskLevel(self.max_level).name,
                               "caught": None, "lead_s": None, "predicted": None, "false_alarms": 0}
        preds = sorted(self.predictions, key=lambda a: a.stamp_ns)
        if lab in ("step", "sit"):
            if self.truth_failure is not None:
                onset = self.truth_failure[0]
                early = [a for a in preds if a.stamp_ns < onset]
                row["caught"] = bool(early)
                if early:
                    row["lead_s"] = round((onset - early[0].stamp_ns) * 1e-9, 3)
                    row["predicted"] = Failure(early[0].predicted_failure).name.lower()
            elif self.closed:  # labelled a failure without an onset stamp: caught if predicted at all
                row["caught"] = bool(preds)
        elif lab == "success":
            row["false_alarms"] = len(preds)
        return row


class TrialTable:
    """Labelled windows plus the monitor's events and alerts; the rows are rebuilt from these sets
    (so they do not depend on the order in which the topics arrived)."""

    def __init__(self, max_rows: int = 500, max_items: int = 5000) -> None:
        self.max_rows = int(max_rows)
        self.windows: list[TrialRow] = []
        self.events: deque[EventSample] = deque(maxlen=max_items)
        self.alerts: deque[AlertSample] = deque(maxlen=max_items)
        self.version = 0
        self._origin_ns: int | None = None
        self._built: tuple[int, list[TrialRow]] = (-1, [])
        self.progress_ns = -(2**63)      # newest stamp the monitor has published (any topic)
        self._next_end: int | None = None  # the earliest window end the monitor has not passed yet

    @classmethod
    def of_complete_run(cls, truth: Iterable[EventSample], events: Iterable[EventSample],
                        alerts: Iterable[AlertSample]) -> TrialTable:
        """The table of a finished run (a replay or a recorded session): every labelled event, event
        and alert kept (no display caps) and every window judged."""
        table = cls(max_rows=100_000, max_items=10_000_000)
        for e in truth:
            table.on_truth_event(e)
        for e in events:
            table.on_monitor_event(e)
        for a in alerts:
            table.on_alert(a)
        table.note_progress(2**62)  # the run is complete: every window has been judged
        return table

    # -- inputs ---------------------------------------------------------------------------------
    def on_truth_event(self, e: EventSample) -> None:
        """A labelled event (ground truth or operator cue)."""
        self._seen(e.stamp_ns)
        if e.kind == int(EventKind.TRIAL_START):
            labels = _labels(e.detail)
            tid = str(labels.get("trial_id") or labels.get("plan_id") or e.trial_id)
            last = self.windows[-1] if self.windows else None
            if last is not None and not last.closed:
                if last.trial_id == tid:
                    last.labels.update(labels)  # the same window announced twice (cue, then ground truth)
                    self.version += 1
                    return
                last.end_ns = e.stamp_ns - 1
            self.windows.append(TrialRow(trial_id=tid, start_ns=e.stamp_ns, labels=labels or {"trial_id": tid}))
            del self.windows[:-self.max_rows]
        else:
            w = _window_at(self.windows, e.stamp_ns)
            if w is None:
                return
            if e.kind in _FAIL_KINDS and (w.truth_failure is None or e.stamp_ns < w.truth_failure[0]):
                w.truth_failure = (e.stamp_ns, _FAIL_KINDS[e.kind])
            elif e.kind == int(EventKind.TRIAL_END):
                w.end_ns = e.stamp_ns
        self._update_next_end()
        self.version += 1

    def on_monitor_event(self, e: EventSample) -> None:
        """One of the monitor's own TrialEvents."""
        self._seen(e.stamp_ns)
        self.events.append(e)
        self.note_progress(e.stamp_ns)
        self.version += 1

    def on_alert(self, a: AlertSample) -> None:
        self._seen(a.stamp_ns)
        self.alerts.append(a)
        self.note_progress(a.stamp_ns)
        self.version += 1

    def note_progress(self, stamp_ns: int) -> None:
        """The monitor has published something stamped ``stamp_ns`` (O(1); called for every BalanceState)."""
        if stamp_ns > self.progress_ns:
            self.progress_ns = stamp_ns
            if self._next_end is not None and stamp_ns > self._next_end:
                self._update_next_end()
                self.version += 1

    def _update_next_end(self) -> None:
        ends = [w.end_ns for w in self.windows[-50:] if w.end_ns is not None and w.end_ns >= self.progress_ns]
        self._next_end = min(ends) if ends else None

    # -- output ---------------------------------------------------------------------------------
    def rows(self) -> list[TrialRow]:
        """The rows for the current inputs (rebuilt only when an input changed)."""
        if self._built[0] == self.version:
            return self._built[1]
        rows = self._labelled_rows() if self.windows else self._monitor_rows()
        self._built = (self.version, rows)
        return rows

    def export(self) -> list[dict[str, Any]]:
        origin = self._origin_ns or 0
        return [r.summary(origin) for r in self.rows()]

    def totals(self) -> dict[str, Any]:
        """Failures labelled / caught, median lead time, false alarms (closed rows only)."""
        rows = [r.summary(0) for r in self.rows() if r.closed]
        fails = [r for r in rows if r["labelled"] in ("step", "sit")]
        caught = [r for r in fails if r["caught"]]
        leads = sorted(r["lead_s"] for r in caught if r["lead_s"] is not None)
        n = len(leads)
        med = None if not n else (leads[n // 2] if n % 2 else 0.5 * (leads[n // 2 - 1] + leads[n // 2]))
        return {"trials": len(rows), "failures": len(fails), "caught": len(caught), "median_lead_s": med,
                "false_alarms": sum(r["false_alarms"] for r in rows),
                "detected_right": sum(1 for r in rows if r["labelled"] and r["detected"] == r["labelled"])}

    # -- internals ------------------------------------------------------------------------------
    def _seen(self, stamp_ns: int) -> None:
        if self._origin_ns is None or stamp_ns < self._origin_ns:
            self._origin_ns = stamp_ns

    def _labelled_rows(self) -> list[TrialRow]:
        rows = [TrialRow(w.trial_id, w.start_ns, w.end_ns, w.labels, w.truth_failure,
                         judged=w.end_ns is not None and self.progress_ns > w.end_ns) for w in self.windows]
        starts = [r.start_ns for r in rows]
        for e in self.events:
            r = _window_at(rows, e.stamp_ns, starts)
            if r is not None:
                r.add_event(e)
        for a in self.alerts:
            r = _window_at(rows, a.stamp_ns, starts)
            if r is not None:
                r.add_alert(a)
        return rows

    def _monitor_rows(self) -> list[TrialRow]:
        by_id: dict[str, TrialRow] = {}
        for e in sorted(self.events, key=lambda x: x.stamp_ns):
            if not e.trial_id:
                continue
            r = by_id.get(e.trial_id)
            if r is None:
                r = by_id[e.trial_id] = TrialRow(e.trial_id, e.stamp_ns, monitor_trial=e.trial_id)
            r.add_event(e)
            if e.kind == int(EventKind.TRIAL_END):
                r.end_ns, r.judged = e.stamp_ns, True
        rows = sorted(by_id.values(), key=lambda r: r.start_ns)[-self.max_rows:]
        starts = [r.start_ns for r in rows]
        for a in self.alerts:  # by the monitor's trial id, else by time
            r = by_id.get(a.trial_id) or _window_at(rows, a.stamp_ns, starts)
            if r is not None:
                r.add_alert(a)
        return rows


def _window_at(rows: list[TrialRow], stamp_ns: int, starts: list[int] | None = None) -> TrialRow | None:
    """The row whose window holds ``stamp_ns`` (rows in start order; ``starts`` their start stamps)."""
    i = bisect.bisect_right(starts if starts is not None else [r.start_ns for r in rows], stamp_ns) - 1
    return rows[i] if i >= 0 and rows[i].contains(stamp_ns) else None


def _labels(detail: str) -> dict[str, Any]:
    try:
        d = json.loads(detail) if detail else {}
    except ValueError:
        return {}
    return {str(k): v for k, v in d.items()} if isinstance(d, dict) else {}


def finite_or_none(v: float, digits: int = 4) -> float | None:
    """A JSON-safe number: None for NaN and infinities."""
    return round(float(v), digits) if isinstance(v, (int, float)) and math.isfinite(v) else None
