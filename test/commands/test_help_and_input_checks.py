"""`--help` of every subcommand shows the defaults; a misspelt input leaves no output behind (issue 15, 9)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from live_trials import make_profile
from sts_monitor.cli import build_parser, main
from sts_monitor.io.profile import save_profile


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_option_with_a_default_shows_it() -> None:
    missing = []
    for name, sub in _subparsers().items():
        text = sub.format_help()
        for a in sub._actions:
            d = a.default
            if not a.option_strings or a.help in (None, argparse.SUPPRESS) or d in (None, False, argparse.SUPPRESS):
                continue
            if isinstance(d, (list, tuple)) and not d:
                continue
            if "default" not in (a.help or "") and f"(default: {d})" not in " ".join(text.split()):
                missing.append(f"{name} {a.option_strings[0]}={d!r}")
    assert not missing, missing


def test_help_texts_name_the_defaults_of_the_lab_commands() -> None:
    subs = _subparsers()
    assert "(default: auto)" in " ".join(subs["replay"].format_help().split())
    assert "(default: N)" in " ".join(subs["import"].format_help().split())


def test_a_misspelt_bag_creates_no_output_so_the_corrected_rerun_is_not_refused(tmp_path: Path, capsys) -> None:
    prof = save_profile(make_profile(), tmp_path / "p.npz")
    out = tmp_path / "out.mcap"
    assert main(["replay", str(tmp_path / "sesion"), "--profile", str(prof), "--out", str(out)]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not out.exists() and not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv", [["import", "nope.c3d", "--marker-map", "sts", "--subject", "S1"]])
def test_import_checks_its_inputs_before_the_bag_exists(tmp_path: Path, argv: list[str], capsys) -> None:
    out = tmp_path / "bag"
    assert main([*argv, "--out", str(out)]) == 2
    assert "nope.c3d" in capsys.readouterr().err and not out.exists()
