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

The calibration figures are drawn by :func:`sts_monitor.plots.calibration_report.draw_calibration_report`,
the session pages by :func:`sts_monitor.plots.session_pages.write_session_report`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sts_monitor.errors import CommandError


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
    """The session pages (``--bag``) and/or the calibration figures (``--fit-dir``)."""
    if args.bag is not None:
        code = run_session(args)
        if args.fit_dir is None:
            return code
    elif args.fit_dir is None:
        raise CommandError("give --fit-dir (calibration figures) or --bag with --profile (session pages)")
    return run_calibration(args)


def run_calibration(args: argparse.Namespace) -> int:
    """``--fit-dir``: draw the calibration figures and report.md; print where they are and the problems met."""
    from sts_monitor.plots.calibration_report import draw_calibration_report

    out: Path = args.out
    rep = draw_calibration_report(args.fit_dir, out, args.eval_dir, args.subject, args.strategy)
    print(f"report: {len(rep.figures)} figure(s) in {out} ({out / 'report.md'})")
    for p in rep.problems:
        print(f"  - {p}")
    return 0 if rep.figures else 1
