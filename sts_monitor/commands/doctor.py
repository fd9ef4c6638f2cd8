"""``sts-monitor doctor`` and ``sts-monitor version``: what this installation found, and what it lacks.

A lab installing the package wants to know, in one screen, whether ROS 2 Jazzy, an RMW, our
message package and the scientific libraries are there, and for each one that is missing, what
that disables (the offline commands need no ROS at all). The checks are
:func:`sts_monitor.installation.run_checks`.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from dataclasses import asdict

from sts_monitor import __version__


def _run_doctor(args: argparse.Namespace) -> int:
    """Print the installation report; exit 1 when a required component (or, with --live, ROS) is missing."""
    from sts_monitor.installation import run_checks

    checks = run_checks()
    if args.json:
        print(json.dumps({"sts_monitor": __version__, "checks": [asdict(c) for c in checks]}, indent=2))
    else:
        print(f"sts_monitor {__version__}")
        for c in checks:
            mark = "ok " if c.ok else ("MISSING" if c.required else "absent")
            print(f"  [{mark:>7}] {c.name:<18} {c.detail}")
            if not c.ok:
                print(f"  {'':>9} {'':<18} needed for: {c.needed_for}")
    bad_required = [c.name for c in checks if c.required and not c.ok]
    live_missing = [c.name for c in checks if c.name in ("rclpy", "sts_monitor_msgs") and not c.ok]
    if args.live and live_missing:
        print(f"doctor: the live nodes cannot run: {', '.join(live_missing)} missing", file=sys.stderr)
        return 1
    if bad_required:
        print(f"doctor: required components missing: {', '.join(bad_required)}", file=sys.stderr)
        return 1
    return 0


def _run_version(args: argparse.Namespace) -> int:
    """Print the version of sts_monitor, of Python and of the ROS 2 found."""
    from sts_monitor.installation import ros_distro

    distro, _ = ros_distro()
    print(f"sts_monitor {__version__} (python {platform.python_version()}, ROS 2 {distro or 'not found'})")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("doctor", help="report which ROS 2, RMW, message package and libraries were found",
                              description=__doc__)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--live", action="store_true", help="fail (exit 1) unless the live nodes can run (rclpy + messages)")
    p.set_defaults(func=_run_doctor)
    v = subparsers.add_parser("version", help="print the version of sts_monitor and of the ROS 2 it found")
    v.set_defaults(func=_run_version)
