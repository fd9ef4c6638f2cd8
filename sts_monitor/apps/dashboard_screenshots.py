"""Screenshots of the dashboard while a session bag plays: seated, rising, a caught failure, and the
tables after a failure (``sts-monitor dashboard --bag B --screenshots DIR``; docs/dashboard/ is made so).

A headless Chromium (:mod:`sts_monitor.apps.browser`) opens the page of a
:class:`~sts_monitor.apps.dashboard_session.DashboardSession` before the bag starts, then reads the
page's own DOM (what an operator sees) about 20 times a second and saves a PNG the first time
each moment is on screen:

* ``seated``: phase SITTING with live data;
* ``rising``: phase RISING, level OK, past 35 %STS;
* ``danger``: the first DANGER with a predicted STEP or SIT (a prediction, not a detection);
* ``caught_failure``: the DANGER prediction of a trial that the table then marks as a failure
  caught in time (every trial's first DANGER is kept until its row is judged);
* ``failure_table``: the first labelled failure once judged (caught or missed), with the timeline.

Which moments a bag holds depends on the monitor: the ones never seen are returned as missing.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sts_monitor.apps.browser import HeadlessChromium
from sts_monitor.apps.dashboard_session import DashboardSession
from sts_monitor.core.live.monitor import AlertSample, BalanceSample, EventSample
from sts_monitor.core.profile import SubjectProfile
from sts_monitor.dashboard.basin_view import BasinView
from sts_monitor.dashboard.server import DashboardServer
from sts_monitor.dashboard.trial_table import TrialTable, is_prediction
from sts_monitor.dashboard.view_model import DashboardConfig, DashboardModel

PAGE_STATE_JS = """
const q = (id) => document.getElementById(id);
const rows = (sel) => [...document.querySelectorAll('#trials tbody tr' + sel)].map((r) => r.dataset.monitorTrial);
return {level: q('level').dataset.level, phase: q('phase').textContent, pct: q('pct').textContent,
        mode: q('mode').textContent, trial: q('trial').textContent,
        caught: rows('[data-caught="true"]:not([data-detected=""])'),
        judged_failures: rows('[data-caught="true"]:not([data-detected=""]), [data-caught="false"]:not([data-detected=""])').length,
        alerts: document.querySelectorAll('#alerts tbody tr').length,
        frames: window.sts ? window.sts.framesDrawn() : 0};
"""


def _pct(text: str) -> float:
    try:
        return float(text.split()[0]) / 100.0
    except (ValueError, IndexError):
        return float("nan")


def _predicting(s: dict[str, Any]) -> bool:
    return s["level"] == "DANGER" and ("STEP predicted" in s["mode"] or "SIT predicted" in s["mode"])


MOMENTS: dict[str, Callable[[dict[str, Any]], bool]] = {
    "seated": lambda s: s["phase"] == "SITTING" and s["level"] != "UNKNOWN" and s["frames"] > 25,
    "rising": lambda s: s["phase"] == "RISING" and s["level"] == "OK" and _pct(s["pct"]) >= 0.35,
    "danger": _predicting,
    "failure_table": lambda s: s["judged_failures"] > 0,
}
ALL_MOMENTS = ("seated", "rising", "danger", "caught_failure", "failure_table")


@dataclass
class ScreenshotResult:
    files: dict[str, Path]
    missing: list[str]
    player: dict[str, Any]


def capture_screenshots(session: DashboardSession, out_dir: Path, width: int = 1600, height: int = 1080,
                        poll_s: float = 0.05, timeout_s: float = 1800.0) -> ScreenshotResult:
    """Play ``session``'s bag with a headless browser on its page and save the moments' PNGs.

    ``session`` must already be entered (its nodes running). Stops polling when every moment has
    been saved or the bag has been played; returns the files and the moments never seen.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    with HeadlessChromium(width, height) as browser:
        browser.get(session.url)
        deadline = time.monotonic() + 60
        while not browser.js("return !!(window.sts && window.sts.framesDrawn() > 0);"):
            if time.monotonic() > deadline:
                raise TimeoutError(f"the dashboard page at {session.url} drew no frame within 60 s")
            time.sleep(0.2)
        player = session.start_player()
        end = time.monotonic() + timeout_s
        pending: dict[str, Path] = {}  # the first DANGER prediction of each monitor trial, until judged
        grace_end = None  # the nodes judge the last samples after the player is done
        while len(files) < len(ALL_MOMENTS) and time.monotonic() < end:
            if player.poll() is not None:
                grace_end = grace_end or time.monotonic() + 15.0
                if time.monotonic() > grace_end:
                    break
            state = browser.js(PAGE_STATE_JS)
            for name, seen in MOMENTS.items():
                if name not in files and seen(state):
                    files[name] = browser.screenshot(out_dir / f"dashboard_{name}.png")
            if "caught_failure" not in files:
                if _predicting(state) and state["trial"] not in pending:
                    pending[state["trial"]] = browser.screenshot(out_dir / f".danger_{len(pending)}.png")
                hit = next((pending[t] for t in state["caught"] if t in pending), None)
                if hit is not None:
                    files["caught_failure"] = hit.rename(out_dir / "dashboard_caught_failure.png")
            time.sleep(poll_s)
        for p in pending.values():
            p.unlink(missing_ok=True)
        if player.poll() is None:  # every moment saved: the rest of the bag is not needed
            player.terminate()
            player.wait(timeout=30)
            summary: dict[str, Any] = {"stopped_early": True}
        else:
            summary = session.finish_player(player, timeout=60)
    return ScreenshotResult(files, [m for m in ALL_MOMENTS if m not in files], summary)


def capture_offline_screenshots(states: Sequence[BalanceSample], alerts: Sequence[AlertSample],
                                events: Sequence[EventSample], truth: Sequence[EventSample], profile: SubjectProfile,
                                profile_path: str, out_dir: Path, width: int = 1600,
                                height: int = 1080) -> ScreenshotResult:
    """The same moments from a replay's outputs (bit for bit the live monitor's), fed to the same view
    model and page at their bag times: reproducible pictures, whatever the machine's load.

    The moments are found on the complete outputs: ``caught_failure`` is the first DANGER prediction of
    the first labelled failure the table marks caught, ``failure_table`` the end of the first labelled
    failure, ``danger`` the first DANGER prediction of any trial.
    """
    table = TrialTable.of_complete_run(truth, events, alerts)
    rows = table.rows()
    summaries = {r.trial_id: s for r, s in zip(rows, table.export())}
    moments: dict[str, int] = {}
    preds = [a for a in alerts if is_prediction(a)]
    if preds:
        moments["danger"] = preds[0].stamp_ns + 1
    fails = [r for r in rows if summaries[r.trial_id]["labelled"] in ("step", "sit") and r.end_ns is not None]
    caught = [r for r in fails if summaries[r.trial_id]["caught"]]
    if caught:
        moments["caught_failure"] = sorted(caught[0].predictions, key=lambda a: a.stamp_ns)[0].stamp_ns + 1
    end_of_first_failure = fails[0].end_ns if fails else None
    if end_of_first_failure is not None:
        moments["failure_table"] = int(end_of_first_failure) + 1
    first = next((s for s in states if s.phase == 0 and s.risk_level == 0), None)
    if first is not None:
        moments["seated"] = first.stamp_ns + 500_000_000
    rising = next((s for s in states if s.phase == 1 and s.risk_level == 0 and s.percent_sts >= 0.5), None)
    if rising is not None:
        moments["rising"] = rising.stamp_ns
    out_dir.mkdir(parents=True, exist_ok=True)
    model = DashboardModel(DashboardConfig(), BasinView(profile, profile_path))
    items = sorted([(s.stamp_ns, 0, i) for i, s in enumerate(states)] + [(a.stamp_ns, 1, i) for i, a in enumerate(alerts)]
                   + [(e.stamp_ns, 2, i) for i, e in enumerate(events)] + [(e.stamp_ns, 3, i) for i, e in enumerate(truth)])
    server = DashboardServer("127.0.0.1", 0).start()
    files: dict[str, Path] = {}
    try:
        with HeadlessChromium(width, height) as browser:
            browser.get(server.url)
            todo = sorted(moments.items(), key=lambda kv: kv[1])
            j = 0
            for name, at in todo:
                while j < len(items) and items[j][0] <= at:
                    stamp, kind, i = items[j]
                    if kind == 0:
                        model.on_state(states[i], 1e-4, stamp, time.time_ns())
                    elif kind == 1:
                        model.on_alert(alerts[i])
                    else:
                        model.on_event(events[i] if kind == 2 else truth[i], truth=kind == 3)
                    j += 1
                for _ in range(3):  # the page draws the frames it is sent; the clock is the bag's
                    server.publish(model.sections(at, time.time_ns()))
                    time.sleep(0.4)
                seq = model.latest.count
                end = time.monotonic() + 30
                while browser.js("return ((window.sts.sections.live || {}).seq || 0)") != seq:
                    if time.monotonic() > end:
                        raise TimeoutError(f"the page did not draw the {name} frame")
                    server.publish(model.sections(at, time.time_ns()))
                    time.sleep(0.2)
                time.sleep(0.3)
                files[name] = browser.screenshot(out_dir / f"dashboard_{name}.png")
    finally:
        server.stop()
    return ScreenshotResult(files, [m for m in ALL_MOMENTS if m not in files], {"moments_s": {
        k: round((v - (states[0].stamp_ns if states else 0)) * 1e-9, 3) for k, v in moments.items()}})
