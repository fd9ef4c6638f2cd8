"""``sts-monitor evaluate``: the leave-one-out protocol of Holmes et al. 2020 §2.5.3 and Tables 2-5.

Successful trials are checked against basins trained without them; failures against the single
basin of all successes; checks run from the perturbation onset to the failure onset. Input Bounds,
FF+FB, LQR and naive basins, the last three also dilated by 5 % and 25 % (Table 5). Writes
``tallies.txt``, ``tallies.json``, ``predictions.csv`` (one row per trial, basin and dilation) and
``evaluate_report.txt`` (timings, what was skipped) into ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sts_monitor.commands.fit import add_session_arguments, session_options, slope_options
from sts_monitor.errors import CommandError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``evaluate`` subcommand."""
    p = subparsers.add_parser(
        "evaluate", help="leave-one-out evaluation of the basins (Holmes 2020 Tables 2-5)",
        description=("Leave-one-out evaluation (Holmes et al. 2020 §2.5.3) of Input Bounds, FF+FB, LQR and "
                     "naive basins on a session: from its bags, or from the trial files `sts-monitor fit` "
                     "wrote (--fit-dir, much faster). Prints Tables 2-5 and writes them as text and JSON."))
    add_session_arguments(p)
    p.add_argument("--fit-dir", type=Path, help="use the <subject>_trials.npz and profiles written by `fit`")
    p.add_argument("--out", type=Path, required=True, help="folder for tallies and predictions (created)")
    p.add_argument("--basins", default="inputbounds,fffb,lqr,naive", help="comma list of basin types")
    p.add_argument("--dilations", default="1.0,1.05,1.25", help="generator scalings of FF+FB/LQR/naive")
    p.add_argument("--max-order", type=float, default=200.0, help="zonotope order bound of the basins")
    p.add_argument("--lqr-starts", type=int, default=3, help="starting points of the LQR weight search")
    p.add_argument("--subject", action="append", help="evaluate only this subject (repeatable)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Evaluate, write the tables into ``--out`` and print them."""
    from sts_monitor.io.leave_one_out_run import LeaveOneOutSettings, run_leave_one_out

    basins = tuple(b.strip() for b in args.basins.split(",") if b.strip())
    try:
        dilations = tuple(float(d) for d in args.dilations.split(","))
    except ValueError:
        raise CommandError(f"--dilations: not a comma list of numbers: {args.dilations!r}") from None
    if 1.0 not in dilations:
        dilations = (1.0, *dilations)
    settings = LeaveOneOutSettings(basins=basins, dilations=dilations, max_order=args.max_order,
                                   lqr_starts=args.lqr_starts, workers=args.workers, slope=slope_options(args))
    session = session_options(args) if args.fit_dir is None else None
    loo = run_leave_one_out(args.out, settings, fit_dir=args.fit_dir, session=session, subjects=args.subject,
                            progress=not args.quiet)
    out: Path = args.out
    print(loo.head)
    print()
    print(loo.text)
    skipped = loo.skipped
    if skipped:
        print(f"skipped / problems: {len(skipped)} (listed in {out / 'evaluate_report.txt'})")
        for s in skipped[:10]:
            print(f"  - {s}")
        if len(skipped) > 10:
            print(f"  ... and {len(skipped) - 10} more")
    print(f"wrote {out / 'tallies.txt'}, {out / 'tallies.json'}, {out / 'predictions.csv'}", file=sys.stderr)
    return 0
