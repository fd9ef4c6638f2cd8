"""The ``sts-monitor`` command: one entry point, one module per subcommand.

Subcommands live in :mod:`sts_monitor.commands`; each module defines ``register(subparsers)``.
Offline subcommands never import rclpy (DESIGN.md §1), so they work in a plain Python install.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from typing import Any, Sequence

from sts_monitor import __version__
from sts_monitor import commands as _commands
from sts_monitor.errors import StsMonitorError


class DefaultsHelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Help text with each option's default, ``(default: X)``, unless it has none (None, False, an
    empty list) or its help already speaks of its default; descriptions keep their line breaks."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help
        if text is None or text == argparse.SUPPRESS or "default" in text.lower() or not action.option_strings:
            return text
        d = action.default
        if d is None or d is False or d is argparse.SUPPRESS or (isinstance(d, (list, tuple)) and not d):
            return text
        return f"{text} (default: %(default)s)"


class CommandParser(argparse.ArgumentParser):
    """The parser of ``sts-monitor`` and of each subcommand: help shows the defaults."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:  # argparse's own signature, forwarded
        kwargs.setdefault("formatter_class", DefaultsHelpFormatter)
        super().__init__(*args, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every subcommand found in :mod:`sts_monitor.commands`."""
    parser = CommandParser(
        prog="sts-monitor",
        description=(
            "Sit-to-stand balance monitoring: Stability Basins (Holmes et al. 2020) and "
            "Pai-Patton balance maps (Pena Cabra & Watanabe 2013) for live ROS 2 sessions, "
            "bag replay, calibration and synthetic trials."
        ),
    )
    parser.add_argument("--version", action="version", version=f"sts_monitor {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(_commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{_commands.__name__}.{info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(list(argv) if argv is not None else None)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 1
    try:
        return int(func(args) or 0)
    except StsMonitorError as exc:
        print(f"sts-monitor {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"sts-monitor {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
