"""``sts-monitor import RECORDING... --marker-map MAP --out BAG``: a lab's C3D / OpenSim recordings as a session bag.

The format comes from each file's suffix: ``.c3d`` (markers, analog channels, force plates; read
with ezc3d) or ``.trc`` (markers) with an optional ``.mot`` per file (``--forces``). The marker map
(a built-in: plug-in-gait-left, plug-in-gait-right, sts; or a YAML file, see
:mod:`sts_monitor.io.marker_map_file`) gives sts_monitor's seven markers, the units and the axes.
Trials come from ``--trials table.csv`` or are found from the motion (each sit-stand-sit cycle of
the hip marker). The bag has /sts/markers, /sts/cable_force and /sts/seat_force (when their channels
are named) and /sts/trial_events with TRIAL_START labels: ``sts-monitor fit`` and ``replay`` read it
as they read a recorded session (:func:`sts_monitor.io.recording_import.import_recordings`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from sts_monitor.errors import CommandError, StsMonitorError


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("import", help="C3D / OpenSim .trc+.mot recordings -> a session bag for fit and replay",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("recordings", nargs="+", type=Path, help=".c3d or .trc files (one session of one subject)")
    p.add_argument("--out", required=True, type=Path, help="new session bag folder (OUT or OUT.mcap: the folder OUT)")
    p.add_argument("--marker-map", required=True,
                   help="plug-in-gait-left | plug-in-gait-right | sts | a marker map YAML file")
    p.add_argument("--anterior", default=None, help="override the map's anterior lab axis (e.g. +x, -y)")
    p.add_argument("--up", default=None, help="override the map's vertical lab axis (e.g. +y for Y-up)")
    p.add_argument("--scale", type=float, default=None, help="override the map's metres per unit (0.001 for mm)")
    p.add_argument("--subject", required=True, help="subject id")
    p.add_argument("--mass", type=float, default=None, help="body mass [kg] (fit needs it)")
    p.add_argument("--height", type=float, default=None, help="body height [m] (fit needs it)")
    p.add_argument("--sex", choices=("M", "F"), default=None, help="selects the anthropometric table")
    p.add_argument("--strategy", default="N", help="strategy of trials found from the motion: N | MT | QS")
    p.add_argument("--condition", default="nominal", help="condition of trials found from the motion")
    p.add_argument("--outcome", default="", help="outcome of trials found from the motion: success | step | sit "
                   "(fit builds its nominal template from successes; default: unknown, as the motion alone "
                   "cannot tell a completed rise from one saved by a step)")
    p.add_argument("--trials", type=Path, default=None,
                   help="CSV of trials: trial_id,start_s,end_s,strategy[,recording,condition,outcome] "
                        "(default: one trial per sit-stand-sit cycle found from the hip marker)")
    p.add_argument("--cable-channel", default=None,
                   help="analog / .mot column of the cable force, NAME or NAME*SCALE (anterior, N)")
    p.add_argument("--seat-channel", default=None,
                   help="seat force: a force plate (plate1, plate2, ...) or a vertical-force channel NAME[*SCALE]")
    p.add_argument("--forces", nargs="*", type=Path, default=None, help="a .mot file per .trc recording (same order)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Import the recordings; print one line per recording and a JSON summary."""
    from sts_monitor.io.marker_map_file import load_marker_map
    from sts_monitor.io.recording_import import Subject, import_recordings, read_trial_table

    try:
        mm = load_marker_map(args.marker_map, args.anterior, args.up, args.scale)
        table = read_trial_table(args.trials) if args.trials else None
        summary = import_recordings(args.recordings, args.out, mm, Subject(args.subject, args.mass, args.height, args.sex),
                                    args.strategy, args.condition, table, args.cable_channel, args.seat_channel,
                                    args.forces, args.outcome)
    except StsMonitorError as exc:
        raise CommandError(str(exc)) from exc
    for r in summary.recordings:
        print(f"import: {r['file']}: {r['frames']} frames at {r['rate_hz']:g} Hz, {len(r['trials'])} trial(s), "
              f"markers visible {100 * r['visible_share']:.1f} %")
    print(f"import: {len(summary.trials)} trials -> {summary.bag}")
    print(json.dumps({"bag": str(summary.bag), "trials": summary.trials, "recordings": summary.recordings}))
    return 0
