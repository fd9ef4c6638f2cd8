"""The leave-one-out evaluation of a session written to a folder (``sts-monitor evaluate``).

Holmes et al. 2020 §2.5.3 and Tables 2-5 (:mod:`sts_monitor.core.calibration.leave_one_out`,
:mod:`sts_monitor.core.calibration.tallies`): successful trials are checked against basins trained
without them, failures against the basin of all successes, from the perturbation onset to the
failure onset. :func:`run_leave_one_out` evaluates the groups of a fit folder or of a session's bags
and writes ``tallies.txt``, ``tallies.json``, ``predictions.csv`` (one row per trial, basin and
dilation) and ``evaluate_report.txt`` (timings, what was skipped).
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sts_monitor.core.calibration.leave_one_out import EvalTrial, TrialResult, eval_trial, evaluate_all
from sts_monitor.core.calibration.tallies import as_json, as_text, tallies
from sts_monitor.errors import StsMonitorError
from sts_monitor.io.calibration_session import SessionOptions, load_session
from sts_monitor.io.ib_slope_choice import SlopeOptions, prior_slopes
from sts_monitor.io.trial_file import groups_from_fit_dir

EvalGroup = tuple[list[EvalTrial], float]
"""The trials of one subject and strategy with the subject's mass [kg]."""


class EvaluationInputError(StsMonitorError):
    """Nothing to evaluate (the message says why)."""


@dataclass(frozen=True)
class LeaveOneOutSettings:
    """Which basins the evaluation builds and how (Holmes 2020 §2.5.3, Table 5's dilations)."""

    basins: tuple[str, ...] = ("inputbounds", "fffb", "lqr", "naive")
    dilations: tuple[float, ...] = (1.0, 1.05, 1.25)  # generator scalings of FF+FB / LQR / naive
    max_order: float = 200.0  # zonotope order bound
    lqr_starts: int = 3  # starting points of the LQR weight search
    workers: int = 2
    slope: SlopeOptions = SlopeOptions()  # the Input Bounds slope (Definition 2.2 by default)


@dataclass
class LeaveOneOutRun:
    """What an evaluation produced: the per-trial results, the tables and the report lines."""

    results: list[TrialResult]
    text: str  # the tables (Holmes 2020 Tables 2-5)
    summary: dict[str, Any]  # tallies.json
    head: str  # one-line summary (counts and timings)
    skipped: list[str] = field(default_factory=list)


def write_predictions(path: Path, results: Sequence[TrialResult]) -> None:
    """``predictions.csv``: one row per trial, basin type and dilation."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["trial_id", "subject", "strategy", "condition", "force_level", "outcome", "basin", "dilation",
                    "prediction", "correct", "max_gauge", "max_gauge_percent", "first_exit_percent", "n_checked"])
        for r in results:
            w.writerow([r.trial_id, r.subject, r.strategy, r.condition, r.force_level, r.outcome, r.basin,
                        r.dilation, r.prediction, int(r.correct), f"{r.max_gauge:.6g}", f"{r.max_gauge_percent:.4g}",
                        f"{r.first_exit_percent:.4g}", r.n_checked])


def _groups_of_session(options: SessionOptions, subjects: list[str] | None, skipped: list[str],
                       timing: dict[str, float]) -> tuple[list[EvalGroup], int]:
    """The segmented trials of a session's bags, per subject and strategy (``subjects`` only, when
    given), and the number of bags read."""
    data = load_session(options)
    skipped.extend(data.skipped)
    timing.update(read_s=data.read_s, prepare_s=data.prepare_s)
    groups = []
    for (sub, _), g in sorted(data.groups.items()):
        if subjects and sub not in subjects:
            continue
        if g.trials:
            groups.append(([eval_trial(t) for t in g.trials], data.subjects[sub].mass_kg))
    return groups, len(data.bags)


def run_leave_one_out(out: Path, settings: LeaveOneOutSettings, fit_dir: Path | None = None,
                      session: SessionOptions | None = None, subjects: list[str] | None = None,
                      progress: bool = False) -> LeaveOneOutRun:
    """Evaluate the trials of ``fit_dir`` (the trial files of ``sts-monitor fit``) or else of the
    ``session``'s bags, and write the tables, predictions and report into ``out`` (created).

    Raises
    ------
    EvaluationInputError
        When there are no segmented trials to evaluate.
    """
    t0 = time.perf_counter()
    skipped: list[str] = []
    timing: dict[str, float] = {}
    if fit_dir is not None:
        groups, skipped = groups_from_fit_dir(fit_dir, subjects)
        source = f"fit dir {fit_dir}"
    else:
        assert session is not None, "give a fit folder or a session"
        groups, n_bags = _groups_of_session(session, subjects, skipped, timing)
        source = f"{n_bags} bag(s)"
    if not groups:
        raise EvaluationInputError("nothing to evaluate: no segmented trials")
    t1 = time.perf_counter()
    priors = prior_slopes(settings.slope, [(tr[0].subject, tr[0].strategy, mass) for tr, mass in groups if tr])
    evals = evaluate_all(groups, workers=max(1, settings.workers), progress=progress, basin_types=settings.basins,
                         dilations=settings.dilations, max_order=settings.max_order, lqr_starts=settings.lqr_starts,
                         ib_slope=settings.slope.ib_slope, prior_slopes=priors)
    timing["loo_s"] = time.perf_counter() - t1
    timing["loo_cpu_s"] = sum(e.cpu_seconds for e in evals)
    timing["total_s"] = time.perf_counter() - t0
    results = [r for e in evals for r in e.results]
    for e in evals:
        skipped.extend(e.skipped)
    t = tallies(results)
    out.mkdir(parents=True, exist_ok=True)
    text = as_text(t)
    n_trials = len({r.trial_id for r in results})
    n_lp = sum(e.n_lp for e in evals)
    n_g = sum(e.n_gauges for e in evals)
    js = {"tallies": as_json(t), "n_trials": n_trials, "n_groups": len(groups), "source": source,
          "timing_s": {k: round(v, 2) for k, v in timing.items()}, "workers": settings.workers,
          "gauges": {"checked_steps": n_g, "lp_solved": n_lp}, "skipped": skipped,
          "settings": {"basins": settings.basins, "dilations": settings.dilations, "max_order": settings.max_order,
                       "ib_slope": settings.slope.ib_slope}}
    (out / "tallies.txt").write_text(text)
    (out / "tallies.json").write_text(json.dumps(js, indent=1))
    write_predictions(out / "predictions.csv", results)
    head = (f"evaluate: {n_trials} trial(s) in {len(groups)} subject-strategy group(s) from {source}; "
            f"leave-one-out {timing['loo_s']:.1f} s wall ({timing['loo_cpu_s']:.1f} CPU-s in the workers), "
            f"total {timing['total_s']:.1f} s on {settings.workers} worker(s); "
            f"{n_g} basin steps checked, {n_lp} by LP")
    report = [head, "", text, f"skipped / problems ({len(skipped)}):"] + [f"  - {s}" for s in skipped]
    (out / "evaluate_report.txt").write_text("\n".join(report) + "\n")
    return LeaveOneOutRun(results, text, js, head, skipped)
