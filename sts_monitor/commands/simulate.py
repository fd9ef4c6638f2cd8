"""``sts-monitor simulate``: synthesise a sit-to-stand session (Holmes 2020 protocol) into a bag."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from sts_monitor.errors import CommandError
from sts_monitor.core.vocabulary import STRATEGIES

#: = core.synth.optimizer.MAX_DEGREE (not imported: the command module stays light)
MAX_DEGREE = 14

if TYPE_CHECKING:
    from sts_monitor.core.synth.session_plan import SessionConfig


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="simulate a session of sit-to-stand trials (nominal, foot-shift, cable pulls) into an MCAP bag",
        description=(
            "Build a session like Holmes et al. 2020 §2.1.1 from a seed: subjects x strategies x "
            "(nominal, foot-shift, cable-pull trials). Nominal motions are optimised (Norman-Gerum & "
            "McPhee) once per subject and strategy and cached; trials are forward simulations. "
            "Same seed and options -> identical messages."
        ),
    )
    p.add_argument("--out", type=Path, default=None, help="bag folder to create (must not exist)")
    p.add_argument("--seed", type=int, default=0, help="seed of the subjects (and of the trials without --trial-seed)")
    p.add_argument("--trial-seed", type=int, default=None,
                   help="seed of the trial draws (pull order, timing and force, tempo, reaction times, marker noise "
                        "and dropouts); the subjects stay those of --seed: another value is a held-out session of the "
                        "same subjects (default: --seed)")
    p.add_argument("--subjects", type=int, default=2, help="number of simulated subjects")
    p.add_argument("--strategies", default="N,MT,QS", help="comma list of N, MT, QS")
    p.add_argument("--nominal", type=int, default=5, help="nominal trials per subject and strategy")
    p.add_argument("--foot-shifts", default="-0.10,-0.05,0.05,0.10",
                   help="foot shifts [m], comma list; write --foot-shifts=-0.05,0.05 (with =) when it starts with a minus, '' for none")
    p.add_argument("--levels", default="low,medium,high", help="pull force levels ('' for no pulls)")
    p.add_argument("--pulls-per-direction", type=int, default=3, help="pulls per level and direction")
    p.add_argument("--seat-height", type=float, default=None, help="seat height [m] for all subjects (default: per subject)")
    p.add_argument("--frame-rate", type=float, default=480.0,
                   help="motion-capture frame rate of /sts/markers [Hz], a divisor of the simulation's 480 Hz (e.g. 120)")
    p.add_argument("--marker-noise", default=None,
                   help="LO,HI [m]: each trial's white marker noise drawn uniformly in this range "
                        "(default: 0.0015 m for every trial)")
    p.add_argument("--max-degree", type=int, default=MAX_DEGREE,
                   help="safety cap on the Bézier degree (the optimisation stops when the cost has converged)")
    p.add_argument("--cache-dir", type=Path, default=Path.home() / ".cache" / "sts_monitor" / "nominal",
                   help="cache of optimised nominal motions")
    p.add_argument("--summary", type=Path, default=None, help="write a JSON summary (counts, Table-1 statistics) and print the session's "
                        "statistics beside Holmes et al. 2020's (issue 16)")
    p.add_argument("--figures", type=Path, default=None,
                   help="folder for session figures (outcomes per level, trial times, CoM accelerations)")
    p.add_argument("--seat-study", type=Path, default=None,
                   help="folder: optimise the natural rise of a 1.65 m, 60 kg female from 42/46/51 cm seats "
                        "(Norman-Gerum & McPhee; two starts, 3.5 s and 2 s) and write seat_study.json/.md and "
                        "seat_study_joint_angles.png; no bag needed")
    p.add_argument("--workers", type=int, default=2,
                   help="processes optimising the nominal motions and simulating the subjects' trials (the result does not depend on it)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=run)


def _floats(text: str, name: str) -> tuple[float, ...]:
    try:
        return tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise CommandError(f"--{name} must be a comma list of numbers, got {text!r}") from None


def _noise_range(text: str | None) -> tuple[float, float] | None:
    if not text:
        return None
    v = _floats(text, "marker-noise")
    if len(v) != 2 or not 0.0 <= v[0] <= v[1]:
        raise CommandError(f"--marker-noise must be LO,HI with 0 <= LO <= HI [m], got {text!r}")
    return v[0], v[1]


def _progress(quiet: bool) -> Callable[[str, int, int], None]:
    """A one-line progress bar on stderr (silent with ``quiet``)."""
    start = time.monotonic()

    def show(stage: str, done: int, total: int) -> None:
        if quiet:
            return
        width = 24
        fill = int(width * done / max(total, 1))
        sys.stderr.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {done}/{total} {time.monotonic() - start:6.1f}s {stage[:48]:48s}")
        sys.stderr.flush()

    return show


def _seat_study(args: argparse.Namespace) -> None:
    """Optimise and tabulate the seat study; write seat_study.json/.md and the joint-angle figure."""
    from sts_monitor.core.synth.seat_study import run_seat_study
    from sts_monitor.plots.synth import plot_joint_angles

    out: Path = args.seat_study
    out.mkdir(parents=True, exist_ok=True)
    study = run_seat_study(args.max_degree, _progress(args.quiet))
    if not args.quiet:
        sys.stderr.write("\n")
    (out / "seat_study.json").write_text(json.dumps(study.rows, indent=1))
    lines = study.markdown()
    (out / "seat_study.md").write_text("\n".join(lines) + "\n")
    plot_joint_angles(study.body, study.motions, out / "seat_study_joint_angles.png")
    print("\n".join(lines))


def _session_config(args: argparse.Namespace) -> SessionConfig:
    """The session the arguments describe (refusing unknown strategies and levels)."""
    from sts_monitor.core.synth import session_plan as sp

    strategies = tuple(s.strip() for s in args.strategies.split(",") if s.strip())
    for s in strategies:
        if s not in STRATEGIES:
            raise CommandError(f"--strategies: unknown strategy {s!r}; use N, MT, QS")
    levels = tuple(x.strip() for x in args.levels.split(",") if x.strip())
    for lv in levels:
        if lv not in ("low", "medium", "high"):
            raise CommandError(f"--levels: unknown level {lv!r}; use low, medium, high")
    if args.out.exists():
        raise CommandError(f"--out {args.out} already exists; remove it or choose another path")
    return sp.SessionConfig(
        seed=args.seed, n_subjects=args.subjects, strategies=strategies, n_nominal=args.nominal,
        foot_shifts=_floats(args.foot_shifts, "foot-shifts"), levels=levels,
        pulls_per_direction=args.pulls_per_direction, seat_height=args.seat_height, trial_seed=args.trial_seed,
    )


def run(args: argparse.Namespace) -> int:
    """The seat study and/or the session bag; print what was simulated."""
    if args.seat_study is not None:
        _seat_study(args)
        if args.out is None:
            return 0
    if args.out is None:
        raise CommandError("--out is required (unless only --seat-study is given)")
    from sts_monitor.io.simulated_bag import simulate_to_bag

    cfg = _session_config(args)
    noise = _noise_range(args.marker_noise)
    step = 480.0 / args.frame_rate if args.frame_rate > 0 else 0.0
    if step < 1.0 or abs(step - round(step)) > 1e-9:
        raise CommandError(f"--frame-rate {args.frame_rate:g} Hz must divide the simulation's 480 Hz (480, 240, 160, 120, ...)")
    show = _progress(args.quiet)
    sim = simulate_to_bag(cfg, args.out, args.cache_dir, args.max_degree, args.frame_rate, noise, show, args.workers)
    if not args.quiet:
        sys.stderr.write("\n")
    session = sim.session
    if args.figures is not None:
        from sts_monitor.plots.synth import plot_session

        args.figures.mkdir(parents=True, exist_ok=True)
        plot_session(session, args.figures / "session_outcomes.png")
    if args.summary is not None:
        summary = dict(sim.summary(), bag=str(args.out), frame_rate_hz=args.frame_rate, marker_noise_m=args.marker_noise)
        args.summary.write_text(json.dumps(summary, indent=1, sort_keys=True))
        print("\n".join(r.line() for r in sim.comparisons()))
    n = len(session.trials)
    fails = sum(t.result.outcome != "success" for t in session.trials)
    print(f"simulate: {n} trials ({fails} failures) -> {args.out}")
    for key, why in session.skipped.items():
        print(f"simulate: skipped the trials of {key}: {why}")
    return 0
