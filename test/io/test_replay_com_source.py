"""CoM-only sessions replay without flags; a run with no valid CoM says so and scores nothing (issue 15, 3).

An external real-time CoM source (OpenSim RT, a force-plate integrator) publishes /sts/com and no
full marker set. Before: `replay` estimated the CoM from markers unless --com-direct was given,
marked every sample invalid and still printed its accuracy."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from com_only import write_com_only_bag
from live_trials import make_profile, make_trial, write_bag
from sts_monitor.cli import main
from sts_monitor.io.bags import BagReader
from sts_monitor.io.profile import save_profile
from sts_monitor.io.replay import ReplayError, run_replay

@pytest.fixture(scope="module")
def profile_path(tmp_path_factory) -> Path:
    return save_profile(make_profile(), tmp_path_factory.mktemp("com_only") / "p.npz")


@pytest.mark.parametrize("toe", [False, True])
def test_a_com_only_bag_is_judged_from_its_com_without_flags(tmp_path: Path, profile_path: Path, toe: bool) -> None:
    from sts_monitor.io.profile import load_profile

    n = write_com_only_bag(tmp_path / "bag", toe=toe)
    res = run_replay(tmp_path / "bag", load_profile(profile_path), com_source="auto")
    assert res.com_source == "com" and len(res.states) == n
    assert res.invalid_samples == 0 and not res.all_invalid
    assert {e.kind for e in res.events} >= {0, 1}  # ONSET and SEAT_OFF found on the external CoM


def test_markers_requested_on_a_com_only_bag_names_what_is_missing(tmp_path: Path, profile_path: Path) -> None:
    from sts_monitor.io.profile import load_profile

    write_com_only_bag(tmp_path / "bag", toe=True)
    with pytest.raises(ReplayError, match="lack knee"):
        run_replay(tmp_path / "bag", load_profile(profile_path), com_source="markers", out=tmp_path / "out")
    assert not (tmp_path / "out").exists()  # refused before the output was created


def test_a_marker_bag_still_uses_its_markers(tmp_path: Path, profile_path: Path) -> None:
    from sts_monitor.io.profile import load_profile

    write_bag(tmp_path / "bag", [make_trial(1.0, push=8.0)])
    assert run_replay(tmp_path / "bag", load_profile(profile_path), com_source="auto").com_source == "markers"


def test_all_invalid_says_so_loudly_and_reports_no_accuracy(tmp_path: Path, profile_path: Path, capsys) -> None:
    write_com_only_bag(tmp_path / "bag", valid=False)
    rc = main(["replay", str(tmp_path / "bag"), "--profile", str(profile_path), "--out", str(tmp_path / "out"),
               "--evaluate", "--quiet", "--summary", str(tmp_path / "s.json")])
    cap = capsys.readouterr()
    assert rc == 3 and "ERROR: none of the" in cap.err and "no accuracy" in cap.err
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["all_invalid"] is True and summary["accuracy"] is None and "successes" not in json.dumps(summary)
    with BagReader(tmp_path / "out") as r:  # the UNKNOWN states are still written, for inspection
        assert r.message_counts["/sts/balance_state"] > 0
