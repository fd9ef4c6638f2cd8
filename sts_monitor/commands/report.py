"""``sts-monitor report``: calibration figures from a ``fit`` folder (and an ``evaluate`` folder), and
with ``--bag B --profile P`` a session report: the bag judged by the live monitor's core (a replay,
bit for bit the live alerts), one HTML page per trial with the dashboard's pictures (basin
cross-sections with the trajectory, margin over %STS, Pai–Patton map with the CoM and its error
bar, risk level and alerts), linked from ``index.html`` (labelled vs detected, caught, lead time).

* ``basins_<subject>_<strategy>.png``: basin projections of the four basin types with the trial
  trajectories (like Holmes et al. 2020 Figs 6 and 9);
* ``map_<subject>.png``: both Pai–Patton maps with every trial's seat-off state and its ±1.5 cm
  error bar (like Pena Cabra & Watanabe 2013 Fig. 3; open = successful trial, filled = step/sit);
* ``segmentation_errors.png``: start and T errors against the bags' ground truth, when known;
* ``report.md``: the list of figures, the evaluation tables and what was skipped.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from sts_monitor.errors import CommandError, StsMonitorError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``report`` subcommand."""
    p = subparsers.add_parser(
        "report", help="figures of a calibration: basins with trajectories, maps with seat-off points",
        description=("Draw the calibration figures from the folder `sts-monitor fit` wrote: per subject and "
                     "strategy the basin projections with the trial trajectories (Holmes 2020 Figs 6/9), "
                     "per subject the Pai-Patton maps with seat-off points (Pena Cabra 2013 Fig. 3), and "
                     "the segmentation errors; with --eval-dir also the tables of `sts-monitor evaluate`."))
    p.add_argument("--fit-dir", type=Path, help="folder written by `sts-monitor fit` (calibration figures)")
    p.add_argument("--bag", type=Path, help="session bag: per-trial HTML pages of the monitor's judgement (with --profile)")
    p.add_argument("--profile", type=Path, help="subject profile for --bag")
    p.add_argument("--controller", default=None, help="basin drawn for --bag (default: balance_monitor.yaml's)")
    p.add_argument("--eval-dir", type=Path, help="folder written by `sts-monitor evaluate` (optional)")
    p.add_argument("--out", type=Path, required=True, help="folder for the figures (created)")
    p.add_argument("--subject", action="append", help="only this subject (repeatable; default all)")
    p.add_argument("--strategy", action="append", help="only this strategy (repeatable; default all)")
    p.set_defaults(func=run)


def _seat_off_points(trials: list[dict[str, Any]], foot_length: float, height: float) -> dict[str, np.ndarray]:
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


def run_session(args: argparse.Namespace) -> int:
    """``--bag``: replay the bag through the monitor's core and write the per-trial pages."""
    from sts_monitor.io.node_params import load_params
    from sts_monitor.io.replay import run_replay
    from sts_monitor.core.live.monitor import EventSample
    from sts_monitor.io.profile import load_profile
    from sts_monitor.io.trial_events import read_trial_events
    from sts_monitor.plots.session_pages import write_session_report

    if args.profile is None:
        raise CommandError("--bag needs --profile (the subject profile the monitor uses)")
    prof = load_profile(args.profile)
    params, com = load_params()
    if args.controller:
        params["controller"] = args.controller
    res = run_replay(args.bag, prof, params["strategy"], params, com, follow_strategy=True)
    truth = [EventSample(e.stamp_ns, e.trial_id, e.kind, float("nan"), e.detail) for e in read_trial_events(args.bag)]
    rep = write_session_report(res.states, res.alerts, res.events, truth, prof, params["controller"], args.out,
                               title=f"{Path(args.bag).name}: {prof.subject}")
    t = rep.totals
    print(f"report: {len(rep.pages)} trial page(s) in {args.out}, open {rep.index}; failures caught "
          f"{t['caught']}/{t['failures']}, false alarms {t['false_alarms']}")
    return 0 if rep.pages else 1


def run(args: argparse.Namespace) -> int:
    if args.bag is not None:
        code = run_session(args)
        if args.fit_dir is None:
            return code
    elif args.fit_dir is None:
        raise CommandError("give --fit-dir (calibration figures) or --bag with --profile (session pages)")
    return run_calibration(args)


def run_calibration(args: argparse.Namespace) -> int:
    from sts_monitor.io.trial_file import load_trials
    from sts_monitor.plots.calibration import plot_basins, plot_segmentation_errors
    from sts_monitor.plots.balance_map import plot_balance_maps
    from sts_monitor.core.basin.target_set import target_set
    from sts_monitor.io.profile import ProfileError, load_profile

    fit_dir: Path = args.fit_dir
    if not fit_dir.is_dir():
        raise CommandError(f"--fit-dir: {fit_dir} is not a folder")
    profiles = sorted(p for p in fit_dir.glob("*.npz") if not p.name.endswith("_trials.npz"))
    if not profiles:
        raise CommandError(f"--fit-dir: no subject profiles (*.npz) in {fit_dir}")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    figures: list[str] = []
    problems: list[str] = []
    for ppath in profiles:
        try:
            prof = load_profile(ppath)
        except ProfileError as exc:
            problems.append(str(exc))
            continue
        if args.subject and prof.subject not in args.subject:
            continue
        tpath = fit_dir / f"{prof.subject}_trials.npz"
        trials = load_trials(tpath) if tpath.is_file() else []
        for st, sp in sorted(prof.strategies.items()):
            if args.strategy and st not in args.strategy:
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
            figures.append(f.name)
        if prof.maps and trials:
            pts = _seat_off_points(trials, prof.foot.foot_length, prof.height_m)
            f = out / f"map_{prof.subject}.png"
            plot_balance_maps(prof.maps, f, points=pts,
                              title=f"{prof.subject}: seat-off of {len(trials)} trials (open: success, filled: step/sit)")
            figures.append(f.name)
    seg_path = fit_dir / "segmentation.json"
    seg = json.loads(seg_path.read_text()) if seg_path.is_file() else {"trials": []}
    if seg.get("trials"):
        f = out / "segmentation_errors.png"
        plot_segmentation_errors(seg["trials"], f)
        figures.append(f.name)
    lines = ["# Calibration report", "", f"fit folder: `{fit_dir}`", ""]
    lines += ["## Figures", ""] + [f"- ![{f}]({f})" for f in figures] + [""]
    if args.eval_dir is not None:
        tt = args.eval_dir / "tallies.txt"
        if tt.is_file():
            lines += ["## Leave-one-out evaluation", "", "```", tt.read_text().rstrip(), "```", ""]
        else:
            problems.append(f"--eval-dir: {tt} not found")
    fr = fit_dir / "fit_report.txt"
    if fr.is_file():
        lines += ["## Fit log (skipped trials and notes)", "", "```", fr.read_text().rstrip(), "```", ""]
    if problems:
        lines += ["## Problems", ""] + [f"- {p}" for p in problems]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    print(f"report: {len(figures)} figure(s) in {out} ({out / 'report.md'})")
    for p in problems:
        print(f"  - {p}")
    return 0 if figures else 1
