"""``sts-monitor fit``: a calibration session's bags → one subject profile per subject.

Pipeline (Holmes et al. 2020 §2.1-2.4, Appendix B; DESIGN.md §5): read the bags, take labels from
the TRIAL_START events or a sidecar CSV, compute the CoM from the markers, filter, detect missing
outcomes, build the nominal template and segment every trial, fit the target set, the controllers
and the four basins per strategy, fit l(θ) and compute both Pai–Patton maps, and write
``<out>/<subject>.npz`` (:mod:`sts_monitor.io.profile`). Alongside: ``<subject>_trials.npz`` (the
segmented, normalised trials, which ``sts-monitor evaluate --fit-dir`` reuses),
``segmentation.json`` (errors against the bags' ground truth when present) and ``fit_report.txt``
(what was skipped and why).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from sts_monitor.core.vocabulary import CONTROLLERS, IB_SLOPES
from sts_monitor.errors import CommandError

if TYPE_CHECKING:
    from sts_monitor.io.calibration_session import SessionOptions
    from sts_monitor.io.ib_slope_choice import SlopeOptions

def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``fit`` subcommand."""
    p = subparsers.add_parser(
        "fit", help="fit subject profiles (basins, template, maps) from a calibration session's bags",
        description=("Read a calibration session (rosbag2 bags with /sts/markers, /sts/trial_events, "
                     "/sts/cable_force; nominal, foot-shift and cable-pull trials) and write one subject "
                     "profile per subject: per strategy the segmentation template and T_nom and the "
                     "Stability Basins (Input Bounds, FF+FB, LQR, naive), the Pai-Patton maps with the "
                     "l(theta) fit, and provenance. Trials that cannot be used are skipped and listed."))
    add_session_arguments(p)
    p.add_argument("--out", type=Path, required=True, help="folder for the profiles (created)")
    p.add_argument("--basins", default=",".join(CONTROLLERS), help="comma list of inputbounds,fffb,lqr,naive")
    p.add_argument("--max-order", type=float, default=200.0,
                   help="zonotope order bound of the basins (4*order generators; CORA run: 200)")
    p.add_argument("--no-maps", action="store_true", help="skip the Pai-Patton maps")
    p.add_argument("--online", action="store_true",
                   help="replay the calibration trials through the live monitor and store its online calibration "
                        "in the profile (per-set basin dilation, the height above which a backward exit is a step); "
                        "used when balance_monitor's online_calibration is true")
    p.add_argument("--params", type=Path, default=None,
                   help="balance_monitor parameter YAML of the online replay (default config/balance_monitor.yaml)")
    p.add_argument("--com-params", type=Path, default=None,
                   help="com_estimator parameter YAML of the online replay (default config/com_estimator.yaml)")
    p.set_defaults(func=run)


def add_session_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments shared by ``fit`` and ``evaluate`` to read a session."""
    p.add_argument("bags", nargs="*", type=Path, help="bag folders, or folders holding bags")
    p.add_argument("--labels", type=Path, help="sidecar CSV with trial labels (overrides the bags' labels)")
    p.add_argument("--subjects", type=Path,
                   help="JSON {subject: {mass_kg, height_m, sex}} when the bags do not carry them")
    p.add_argument("--com-source", choices=("markers", "com"), default="markers",
                   help="CoM from the markers (default) or the recorded /sts/com topic")
    p.add_argument("--com-model", choices=("holmes3", "penacabra5"), default="holmes3",
                   help="segment model for the marker CoM (default holmes3, Holmes 2020 §2.1.2)")
    p.add_argument("--anthropometrics", choices=("deleva", "winter", "pavol"), default="deleva",
                   help="segment table (default de Leva 1996)")
    p.add_argument("--max-gap", type=float, default=None, help="longest marker gap to fill [s] (default 0.25)")
    p.add_argument("--foot-origin", type=foot_origin, default=None, metavar="X,Z",
                   help="lab x,z [m] of the ball of the foot: the basin origin of trials without a toe marker "
                        "(default: each trial's TRIAL_START label foot.mtp_x_m; needed for a CoM-only session "
                        "whose bags do not carry it)")
    p.add_argument("--ib-slope", choices=IB_SLOPES, default="paper",
                   help="Input Bounds slope: paper (Definition 2.2, default), band (narrowest enclosing band, "
                        "not biased by feedback), prior (the population prior of the 33 published controllers "
                        "scaled to the subject's mass, offsets from the trials; for 4-10 trials; needs --reference-dir)")
    p.add_argument("--reference-dir", type=Path, default=None,
                   help="the published sts_sb reference data (Holmes et al. 2020, doi 10.7302/mhjr-k798), "
                        "for --ib-slope prior")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2, both cores)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


def foot_origin(text: str) -> tuple[float, float]:
    """``X,Z`` [m] → (x, z); an argparse type."""
    try:
        x, z = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Z in metres, got {text!r}") from None
    if not (math.isfinite(x) and math.isfinite(z)):
        raise argparse.ArgumentTypeError(f"expected finite X,Z in metres, got {text!r}")
    return x, z


def slope_options(args: argparse.Namespace) -> SlopeOptions:
    """The :class:`~sts_monitor.io.ib_slope_choice.SlopeOptions` of ``--ib-slope`` and ``--reference-dir``."""
    from sts_monitor.io.ib_slope_choice import SlopeOptions

    if args.ib_slope == "prior" and args.reference_dir is None:
        raise CommandError("--ib-slope prior needs --reference-dir (the sts_sb reference data)")
    return SlopeOptions(args.ib_slope, args.reference_dir)


def session_options(args: argparse.Namespace) -> SessionOptions:
    """The :class:`~sts_monitor.io.calibration_session.SessionOptions` of the session arguments."""
    from sts_monitor.io.calibration_session import SessionOptions

    return SessionOptions(bags=tuple(args.bags), labels=args.labels, subjects=args.subjects,
                          com_source=args.com_source, com_model=args.com_model, anthropometrics=args.anthropometrics,
                          max_gap=args.max_gap, foot_origin=args.foot_origin, workers=int(args.workers),
                          progress=not args.quiet)


def run(args: argparse.Namespace) -> int:
    """Fit and write the profiles; print what was skipped."""
    from sts_monitor.io.calibration_fit import FitOptions, fit_session

    basins = tuple(b.strip() for b in args.basins.split(",") if b.strip())
    bad = [b for b in basins if b not in CONTROLLERS]
    if bad:
        raise CommandError(f"--basins: unknown {bad}; choose from {','.join(CONTROLLERS)}")
    rep = fit_session(session_options(args), args.out,
                      FitOptions(basins=basins, max_order=float(args.max_order), maps=not args.no_maps,
                                 workers=args.workers, progress=not args.quiet, online=args.online,
                                 monitor_params=args.params, com_params=args.com_params, slope=slope_options(args)))
    data, lines, written = rep.data, rep.lines, rep.written
    short = lines[: 3 + len(written) + 8] if len(data.skipped) > 20 else lines[: len(lines) - len(data.notes) - 1]
    print("\n".join(short))
    if len(data.skipped) > 20:
        print(f"  ... {len(data.skipped)} skipped in all; see {args.out / 'fit_report.txt'}")
    print(f"({len(data.notes)} notes, e.g. label/data disagreements, in {args.out / 'fit_report.txt'})")
    return 0 if written else 1
