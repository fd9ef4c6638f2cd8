"""The ``simulate`` subcommand's user errors (the full run is exercised by test_session)."""

from sts_monitor.cli import main


def test_unknown_strategy_is_a_user_error(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path / "bag"), "--strategies", "N,XX", "--quiet"]) == 2
    assert "XX" in capsys.readouterr().err


def test_existing_output_is_refused(tmp_path, capsys):
    (tmp_path / "bag").mkdir()
    assert main(["simulate", "--out", str(tmp_path / "bag"), "--quiet"]) == 2
    assert "already exists" in capsys.readouterr().err


def test_out_is_required_without_seat_study(capsys):
    assert main(["simulate", "--quiet"]) == 2
    assert "--out" in capsys.readouterr().err


def test_the_degree_cap_default_is_the_optimisers():
    from sts_monitor.commands import simulate
    from sts_monitor.core.synth import optimizer

    assert simulate.MAX_DEGREE == optimizer.MAX_DEGREE
