"""``sts-monitor export OUTPUTS --out DIR [--session BAG]``: balance states, alerts, events and a trial table as CSV.

OUTPUTS is a bag of the monitor's outputs (``sts-monitor replay --out``, or a live recording of
/sts/balance_state, /sts/alert, /sts/trial_events); ``--session`` adds the judged session's trial
labels and ground-truth events to the trial table. One CSV per table in DIR, with enumerations as
numbers and names and times as stamps and seconds since the session's start
(:func:`sts_monitor.io.export.bag_tables`). pandas reads each with ``pd.read_csv``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from sts_monitor.errors import CommandError, StsMonitorError


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("export", help="balance states, alerts, events and a trial table from bags as CSV",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("outputs", type=Path, help="bag of the monitor's outputs (replay --out, a live recording)")
    p.add_argument("--out", required=True, type=Path, help="folder for balance_states.csv, alerts.csv, events.csv, "
                                                            "trials.csv")
    p.add_argument("--session", type=Path, default=None, help="the session bag the outputs judged (trial labels)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Read the bags, write the CSV files, print their rows and paths."""
    from sts_monitor.io.export import bag_tables, write_csv

    try:
        tables = bag_tables(args.outputs, args.session)
        paths = write_csv(tables, args.out)
    except StsMonitorError as exc:
        raise CommandError(str(exc)) from exc
    rows = {name: len(next(iter(tables[name].values()))) for name in paths}
    for name, path in paths.items():
        print(f"export: {rows[name]:7d} rows -> {path}")
    print(json.dumps({"files": {k: str(v) for k, v in paths.items()}, "rows": rows}))
    return 0
