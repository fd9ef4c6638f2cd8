"""The calibration report of a ``fit`` folder: every figure and ``report.md`` (``sts-monitor report``).

* ``basins_<subject>_<strategy>.png``: basin projections of the four basin types with the trial
  trajectories (like Holmes et al. 2020 Figs 6 and 9; :func:`~sts_monitor.plots.calibration.plot_basins`);
* ``map_<subject>.png``: both Pai–Patton maps with every trial's seat-off state and its ±1.5 cm
  error bar (like Pena Cabra & Watanabe 2013 Fig. 3; open = successful trial, filled = step/sit);
* ``segmentation_errors.png``: start and T errors against the bags' ground truth, when known;
* ``report.md``: the list of figures, the evaluation tables (of an ``evaluate`` folder) and what was
  skipped.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sts_monitor.core.basin.target_set import target_set
from sts_monitor.errors import StsMonitorError
from sts_monitor.core.profile import SubjectProfile
from sts_monitor.io.profile import ProfileError, load_profile
from sts_monitor.io.trial_file import TrialRecord, load_trials
from sts_monitor.plots.balance_map import plot_balance_maps
from sts_monitor.plots.calibration import plot_basins, plot_segmentation_errors


class ReportError(StsMonitorError):
    """The fit folder is missing or holds no profiles."""


@dataclass
class CalibrationReport:
    """The figures drawn (file names in ``out``) and the problems met."""

    figures: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


def seat_off_points(trials: Sequence[TrialRecord], foot_length: float, height: float) -> dict[str, np.ndarray]:
    """Map position/velocity at seat-off: the SEAT_OFF event if the bag had one, else the time of the
    peak forward CoM velocity (close to seat-off in natural STS, Pena Cabra 2013 §4)."""
    pos, vel, ok = [], [], []
    for d in trials:
        k = d["kin"]  # columns t, x, y, vx, vy (basin coordinates)
        t_so = d.get("seat_off")
        i = int(np.argmin(np.abs(k[:, 0] - t_so))) if t_so is not None else int(np.argmax(k[:, 3]))
        pos.append(-k[i, 1] / foot_length)
        vel.append(k[i, 3] / height)
        ok.append(d["outcome"] == "success")
    return {"position": np.array(pos), "velocity": np.array(vel), "stable": np.array(ok, dtype=bool)}


def _basin_figures(prof: SubjectProfile, trials: list[TrialRecord], out: Path, strategies: list[str] | None,
                   rep: CalibrationReport) -> None:
    """One basin figure per strategy, with the target set of the successes' final states (>= 5 of them)."""
    for st, sp in sorted(prof.strategies.items()):
        if strategies and st not in strategies:
            continue
        trs = [d for d in trials if d["strategy"] == st]
        succ = [d["states"][-1] for d in trs if d["outcome"] == "success"]
        target = None
        try:
            if len(succ) >= 5:
                z = target_set(np.array(succ))
                target = (z.center, z.generators)
        except StsMonitorError:
            target = None
        f = out / f"basins_{prof.subject}_{st}.png"
        plot_basins(sp.basins, trs, f, title=(f"{prof.subject} {st}: basins (all {sp.n_trials} successes) "
                                              f"with {len(trs)} trials; T_nom {sp.T_nom:.2f} s"), target=target)
        rep.figures.append(f.name)


def _map_figure(prof: SubjectProfile, trials: list[TrialRecord], out: Path, rep: CalibrationReport) -> None:
    """The subject's maps with the trials' seat-off points (when it has maps and trials)."""
    if not (prof.maps and trials):
        return
    pts = seat_off_points(trials, prof.foot.foot_length, prof.height_m)
    f = out / f"map_{prof.subject}.png"
    plot_balance_maps(prof.maps, f, points=pts,
                      title=f"{prof.subject}: seat-off of {len(trials)} trials (open: success, filled: step/sit)")
    rep.figures.append(f.name)


def _write_markdown(fit_dir: Path, eval_dir: Path | None, out: Path, rep: CalibrationReport) -> None:
    lines = ["# Calibration report", "", f"fit folder: `{fit_dir}`", ""]
    lines += ["## Figures", ""] + [f"- ![{f}]({f})" for f in rep.figures] + [""]
    if eval_dir is not None:
        tt = eval_dir / "tallies.txt"
        if tt.is_file():
            lines += ["## Leave-one-out evaluation", "", "```", tt.read_text().rstrip(), "```", ""]
        else:
            rep.problems.append(f"--eval-dir: {tt} not found")
    fr = fit_dir / "fit_report.txt"
    if fr.is_file():
        lines += ["## Fit log (skipped trials and notes)", "", "```", fr.read_text().rstrip(), "```", ""]
    if rep.problems:
        lines += ["## Problems", ""] + [f"- {p}" for p in rep.problems]
    (out / "report.md").write_text("\n".join(lines) + "\n")


def draw_calibration_report(fit_dir: Path, out: Path, eval_dir: Path | None = None,
                            subjects: list[str] | None = None, strategies: list[str] | None = None) -> CalibrationReport:
    """Draw every figure of ``fit_dir`` (only ``subjects`` / ``strategies`` when given) into ``out``
    (created) and write ``report.md``; profiles that cannot be read are named in the problems.

    Raises
    ------
    ReportError
        When ``fit_dir`` is not a folder or holds no subject profiles.
    """
    if not fit_dir.is_dir():
        raise ReportError(f"--fit-dir: {fit_dir} is not a folder")
    profiles = sorted(p for p in fit_dir.glob("*.npz") if not p.name.endswith("_trials.npz"))
    if not profiles:
        raise ReportError(f"--fit-dir: no subject profiles (*.npz) in {fit_dir}")
    out.mkdir(parents=True, exist_ok=True)
    rep = CalibrationReport()
    for ppath in profiles:
        try:
            prof = load_profile(ppath)
        except ProfileError as exc:
            rep.problems.append(str(exc))
            continue
        if subjects and prof.subject not in subjects:
            continue
        tpath = fit_dir / f"{prof.subject}_trials.npz"
        trials = load_trials(tpath) if tpath.is_file() else []
        _basin_figures(prof, trials, out, strategies, rep)
        _map_figure(prof, trials, out, rep)
    seg_path = fit_dir / "segmentation.json"
    seg = json.loads(seg_path.read_text()) if seg_path.is_file() else {"trials": []}
    if seg.get("trials"):
        f = out / "segmentation_errors.png"
        plot_segmentation_errors(seg["trials"], f)
        rep.figures.append(f.name)
    _write_markdown(fit_dir, eval_dir, out, rep)
    return rep
