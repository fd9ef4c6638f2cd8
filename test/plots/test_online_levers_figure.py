"""The judgement-lever trade-off figure (plots/online_levers.py) of bench/online_reach.py points."""

from __future__ import annotations

from pathlib import Path

from sts_monitor.plots.online_levers import lever_family, plot_judgement_levers


def test_each_setting_falls_in_its_lever_family_and_the_figure_is_written(tmp_path: Path) -> None:
    base = {"failures": 30, "caught": 20, "caught_after_pull": 18, "false_danger_per_success": 0.4,
            "lead_after_pull_median_s": 0.3, "pulse_reach_margin": None, "command": False, "t_hat_range": "",
            "mode_rule": "exit"}
    pts = [base, dict(base, pulse_reach_margin=-0.5), dict(base, pulse_reach_margin=0.0, command=True),
           dict(base, t_hat_range="p90"), dict(base, pulse_reach_margin=0.0, mode_rule="pull")]
    assert [lever_family(p) for p in pts] == ["recommended", "reach", "command", "range", "mode"]
    out = plot_judgement_levers(pts, tmp_path / "f.png")
    assert out.exists() and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
