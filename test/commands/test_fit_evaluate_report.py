"""`sts-monitor fit`, `evaluate`, `report` on small analytic sessions, including bad input."""

from __future__ import annotations

import json

import pytest

from sts_monitor.cli import main
from sts_monitor.io.profile import load_profile


def test_fit_writes_a_loadable_profile(fitted):
    prof = load_profile(fitted / "S01.npz")
    sp = prof.strategies["N"]
    assert set(sp.basins) == {"fffb", "naive"}
    assert sp.basins["fffb"].centers.shape == (200, 4) and sp.basins["naive"].kind == "time_point"
    assert 0.5 < sp.T_nom < 2.0 and sp.template.pos.shape == (201, 2)
    assert prof.mass_kg == 70.0 and prof.foot.heel_x == pytest.approx(-0.25, abs=0.01)
    assert prof.origin_lab[0] == pytest.approx(0.28, abs=0.005)
    assert len(prof.provenance["strategies"]["N"]["trials"]) == 20
    seg = json.loads((fitted / "segmentation.json").read_text())
    assert seg["summary"]["N"]["T"]["n"] == 20


def test_fit_online_replays_the_trials_through_the_live_monitor(small_session, tmp_path):
    out = tmp_path / "online"
    rc = main(["fit", str(small_session), "--out", str(out), "--basins", "inputbounds", "--no-maps", "--online",
               "--workers", "1", "--quiet"])
    assert rc == 0
    prof = load_profile(out / "S01.npz")
    cal = prof.strategies["N"].online
    assert cal is not None and cal.problems(prof.strategies["N"].basins["inputbounds"].centers.shape[0]) == []
    assert "online calibration from" in (out / "fit_report.txt").read_text()


def test_evaluate_and_report(fitted, tmp_path):
    ev = tmp_path / "ev"
    rc = main(["evaluate", "--fit-dir", str(fitted), "--out", str(ev), "--basins", "fffb,naive", "--workers", "1",
               "--quiet"])
    assert rc == 0
    js = json.loads((ev / "tallies.json").read_text())
    t4 = js["tallies"]["table4"]
    n_succ = t4["fffb"]["successful"]["total"]
    n_fail = t4["fffb"]["step_sit"]["total"]
    assert n_succ + n_fail == js["n_trials"] > 0
    # every successful trial was tested once per dilation of each basin type
    rows = (ev / "predictions.csv").read_text().splitlines()
    assert len(rows) - 1 == js["n_trials"] * 2 * 3
    assert "Table 4" in (ev / "tallies.txt").read_text()
    rep = tmp_path / "rep"
    assert main(["report", "--fit-dir", str(fitted), "--eval-dir", str(ev), "--out", str(rep)]) == 0
    assert (rep / "basins_S01_N.png").stat().st_size > 10_000
    assert "Leave-one-out" in (rep / "report.md").read_text()


def test_bad_input_is_named_and_the_rest_processed(bad_session, tmp_path, capsys):
    out = tmp_path / "fit"
    rc = main(["fit", str(bad_session), "--out", str(out), "--basins", "naive", "--no-maps", "--workers", "1",
               "--quiet"])
    assert rc == 0
    text = (out / "fit_report.txt").read_text()
    assert "/sts/markers is missing (trial S04_N_nominal_01)" in text
    assert "subject S03 strategy N: no successful nominal trials" in text
    assert "trial S02_N_footshift_02: /sts/markers occluded too long for the CoM (knee 400 ms" in text
    assert "trial S02_N_pull_01: labelled nominal but /sts/cable_force shows a pull" in text
    assert "unknown strategy 'XX'" in text and "S05_XX_nominal_01" in text
    assert (out / "S02.npz").is_file() and not (out / "S03.npz").exists()
    printed = capsys.readouterr().out
    assert "skipped" in printed


def test_no_bags_is_a_clear_error(tmp_path, capsys):
    rc = main(["fit", str(tmp_path), "--out", str(tmp_path / "o"), "--quiet"])
    assert rc == 2
    assert "no rosbag2 bags" in capsys.readouterr().err


def test_pavol_table_needs_the_midpoint_model(small_session, tmp_path, capsys):
    rc = main(["fit", str(small_session), "--out", str(tmp_path / "o"), "--anthropometrics", "pavol", "--quiet"])
    assert rc == 2
    assert "--anthropometrics pavol" in capsys.readouterr().err
    rc = main(["fit", str(small_session), "--out", str(tmp_path / "p"), "--anthropometrics", "pavol",
               "--com-model", "penacabra5", "--basins", "naive", "--no-maps", "--workers", "1", "--quiet"])
    assert rc == 0
    assert load_profile(tmp_path / "p" / "S01.npz").provenance["com_model"] == "penacabra5/pavol"
