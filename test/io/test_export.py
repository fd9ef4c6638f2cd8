"""Export to CSV: balance states, alerts, events and one row per trial, for spreadsheets and pandas (issue 15, 8)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from live_trials import make_profile, make_trial, write_bag
from sts_monitor.cli import main
from sts_monitor.io.bags import BagWriter
from sts_monitor.io.export import ExportError, bag_tables, write_csv
from sts_monitor.io.replay import run_replay


@pytest.fixture(scope="module")
def replayed(tmp_path_factory) -> tuple[Path, Path, object]:
    d = tmp_path_factory.mktemp("export")
    write_bag(d / "session", [make_trial(1.0, push=8.0), make_trial(1.0)])
    res = run_replay(d / "session", make_profile(), out=d / "outputs")
    return d / "session", d / "outputs", res


def test_tables_hold_every_output_with_enumeration_names(replayed) -> None:
    session, outputs, res = replayed
    t = bag_tables(outputs, session)
    states, alerts, events, trials = t["balance_states"], t["alerts"], t["events"], t["trials"]
    assert len(states["t_s"]) == len(res.states) and len(alerts["t_s"]) == len(res.alerts)
    assert len(events["t_s"]) == len(res.events)
    assert states["t_s"][0] >= 0.0 and np.all(np.diff(states["stamp_ns"].astype(np.int64)) > 0)
    assert set(states["risk_level_name"]) <= {"OK", "CAUTION", "DANGER", "UNKNOWN"}
    assert [str(k) for k in events["kind_name"][:2]] == ["ONSET", "SEAT_OFF"]
    assert list(trials["trial_id"]) == ["S99_N_001", "S99_N_002"] and list(trials["strategy"]) == ["N", "N"]
    assert np.isfinite(trials["onset_s"].astype(float)).all() and np.isfinite(trials["perturbation_onset_s"][0])
    assert trials["alerts"].sum() == len(res.alerts) - sum(a.trial_id not in ("S99_N_001", "S99_N_002")
                                                           for a in res.alerts)


def test_csv_files_read_back_and_are_never_overwritten(replayed, tmp_path: Path) -> None:
    session, outputs, res = replayed
    paths = write_csv(bag_tables(outputs, session), tmp_path / "csv")
    assert set(paths) == {"balance_states", "alerts", "events", "trials"}
    with paths["balance_states"].open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(res.states) and {"t_s", "stamp_ns", "risk_level", "risk_level_name", "trial_id"} <= set(rows[0])
    with pytest.raises(ExportError, match="already exist"):
        write_csv(bag_tables(outputs, session), tmp_path / "csv")


def test_the_command_and_a_bag_with_nothing_to_export(replayed, tmp_path: Path, capsys) -> None:
    session, outputs, _ = replayed
    assert main(["export", str(outputs), "--session", str(session), "--out", str(tmp_path / "c")]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["rows"]["trials"] == 2 and Path(summary["files"]["alerts"]).is_file()
    with BagWriter(tmp_path / "empty"):
        pass  # a bag without any topic
    with pytest.raises(ExportError, match="none of"):
        bag_tables(tmp_path / "empty")
