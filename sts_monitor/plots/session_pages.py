"""The session report's HTML: an index of every trial (labelled vs detected outcome, caught, lead
time) linking to one page per trial with the dashboard's pictures (:mod:`~sts_monitor.plots.trial_figure`)
and the trial's alerts and events. Plain HTML, no script and nothing from another host: the folder
can be opened from disk or archived as it is.

Trial windows and outcomes come from :class:`sts_monitor.dashboard.trial_table.TrialTable`, the
same rules the live dashboard shows.
"""

from __future__ import annotations

import bisect
import html
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from sts_monitor.core.live.monitor import AlertSample, BalanceSample, EventSample
from sts_monitor.core.profile import SubjectProfile
from sts_monitor.core.segmentation.online import EventKind
from sts_monitor.dashboard.trial_table import TrialTable
from sts_monitor.plots.trial_figure import LEVEL_NAMES, TrialSeries, plot_trial

_STYLE = ("body{font:14px system-ui,sans-serif;margin:18px;color:#1d2127}table{border-collapse:collapse}"
          "th,td{padding:3px 8px;border-bottom:1px solid #d9dce1;text-align:left}"
          ".yes{color:#1b8a3a;font-weight:700}.no{color:#c62828;font-weight:700}img{max-width:100%}")


@dataclass(frozen=True)
class SessionReport:
    index: Path
    pages: list[Path]
    totals: dict[str, object]


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name) or "trial"


def _page(title: str, body: str) -> str:
    return (f"<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>"
            f"<style>{_STYLE}</style></head><body>{body}</body></html>\n")


def _num(v: object, digits: int = 2) -> str:
    """A number with ``digits`` decimals; a dash for a missing or non-finite value (or a non-number)."""
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        return "–"
    return f"{float(v):.{digits}f}"


def _caught(row: dict[str, object]) -> str:
    if row["caught"] is None:
        alarms = row["false_alarms"]
        n = alarms if isinstance(alarms, int) else 0
        return f'<td class="no">{n} false alarm(s)</td>' if n else "<td>–</td>"
    return '<td class="yes">caught</td>' if row["caught"] else '<td class="no">missed</td>'


def write_session_report(states: Sequence[BalanceSample], alerts: Sequence[AlertSample],
                         events: Sequence[EventSample], truth: Sequence[EventSample], profile: SubjectProfile,
                         controller: str, out_dir: Path | str, title: str = "") -> SessionReport:
    """Write ``index.html`` and ``trial_<id>.html`` (+ PNG) per labelled trial into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = TrialTable.of_complete_run(truth, events, alerts)
    rows, summaries = table.rows(), table.export()
    stamps = [s.stamp_ns for s in states]
    pages: list[Path] = []
    index_rows = []
    for r, row in zip(rows, summaries):
        end = r.end_ns if r.end_ns is not None else (stamps[-1] if stamps else r.start_ns)
        i0, i1 = bisect.bisect_left(stamps, r.start_ns), bisect.bisect_right(stamps, end)
        name = _safe(r.trial_id)
        tr_alerts = [a for a in alerts if r.start_ns <= a.stamp_ns <= end]
        tr_events = [e for e in events if r.start_ns <= e.stamp_ns <= end]
        body = [f"<p><a href=\"index.html\">session index</a></p><h1>{html.escape(r.trial_id)}</h1>",
                f"<p>condition {html.escape(str(row['condition']) or '–')} · labelled <b>{row['labelled'] or '–'}</b>"
                f" · detected <b>{row['detected'] or '–'}</b> · worst level {row['max_level']} · lead "
                f"{_num(row['lead_s'])} s · monitor trial {html.escape(str(row['monitor_trial']) or '–')}</p>"]
        if i1 > i0:
            series = TrialSeries.of(states[i0:i1], r.start_ns)
            png = plot_trial(series, tr_alerts, r.start_ns, profile, controller, out / f"trial_{name}.png",
                             title=f"{r.trial_id}: strategy {series.strategy}, labelled {row['labelled'] or '?'}, "
                                   f"detected {row['detected'] or '?'}")
            body.append(f'<img src="{png.name}" alt="basins, margin, map and risk of {html.escape(r.trial_id)}">')
        else:
            body.append("<p>No BalanceState of the monitor falls in this trial's window.</p>")
        body.append("<h2>Alerts</h2><table><tr><th>t [s]</th><th>level</th><th>%STS</th><th>margin</th>"
                    "<th>predicted lead [s]</th><th>reason</th></tr>")
        for a in tr_alerts:
            body.append(f"<tr><td>{(a.stamp_ns - r.start_ns) * 1e-9:.3f}</td><td>{LEVEL_NAMES.get(a.previous_level)} → "
                        f"{LEVEL_NAMES.get(a.level)}</td><td>{_num(100 * a.percent_sts, 1)}</td><td>{_num(a.margin, 3)}</td>"
                        f"<td>{_num(a.lead_time)}</td><td>{html.escape(a.reason)}</td></tr>")
        body.append("</table><h2>The monitor's events</h2><table><tr><th>t [s]</th><th>event</th><th>%STS</th></tr>")
        for e in tr_events:
            body.append(f"<tr><td>{(e.stamp_ns - r.start_ns) * 1e-9:.3f}</td><td>{EventKind(e.kind).name}</td>"
                        f"<td>{_num(100 * e.percent_sts, 1)}</td></tr>")
        body.append("</table>")
        page = out / f"trial_{name}.html"
        page.write_text(_page(r.trial_id, "".join(body)))
        pages.append(page)
        index_rows.append(f"<tr><td><a href=\"{page.name}\">{html.escape(r.trial_id)}</a></td>"
                          f"<td>{html.escape(str(row['condition']) or '–')}</td><td>{row['labelled'] or '–'}</td>"
                          f"<td>{row['detected'] or '–'}</td>{_caught(row)}<td>{_num(row['lead_s'])}</td>"
                          f"<td>{row['max_level']}</td></tr>")
    t = table.totals()
    head = (f"<h1>{html.escape(title or 'Session report')}</h1><p>subject {html.escape(profile.subject)} · basin "
            f"{html.escape(controller)} · {t['trials']} trials · failures caught {t['caught']}/{t['failures']} · "
            f"median lead {_num(t['median_lead_s'])} s · false alarms {t['false_alarms']}</p>"
            "<table><tr><th>trial</th><th>condition</th><th>labelled</th><th>detected</th><th>caught</th>"
            "<th>lead [s]</th><th>worst level</th></tr>")
    index = out / "index.html"
    index.write_text(_page(title or "Session report", head + "".join(index_rows) + "</table>"))
    return SessionReport(index, pages, t)
