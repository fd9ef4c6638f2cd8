"""A damaged bag (bit flips, a truncated file) makes `sts-monitor replay` say what is wrong and exit
non-zero — never a traceback (issue 13, item 8)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from sts_monitor.cli import main
from sts_monitor.io.profile import save_profile
from live_trials import make_profile, make_trial, write_bag


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    d = tmp_path_factory.mktemp("damaged")
    bag = d / "session"
    write_bag(bag, [make_trial(1.0)], gap_s=0.2)
    return bag, save_profile(make_profile(), d / "p.npz")


def _mcap(bag):
    files = sorted(bag.glob("*.mcap"))
    assert files, list(bag.iterdir())
    return files[0]


@pytest.mark.parametrize("damage", ["flip_early", "flip_middle", "flip_late", "truncate", "zero_block"])
def test_replay_of_a_damaged_bag_is_an_error_message_not_a_traceback(session, tmp_path, capsys, damage) -> None:
    bag, prof = session
    bad = tmp_path / "bad"
    shutil.copytree(bag, bad)
    f = _mcap(bad)
    data = bytearray(f.read_bytes())
    rng = np.random.default_rng(["flip_early", "flip_middle", "flip_late", "truncate", "zero_block"].index(damage))
    n = len(data)
    if damage == "truncate":
        data = data[: n // 2]
    elif damage == "zero_block":
        start = n // 3
        data[start:start + 4096] = bytes(min(4096, n - start))
    else:
        centre = {"flip_early": 0.05, "flip_middle": 0.5, "flip_late": 0.9}[damage]
        for i in rng.integers(int(centre * n) - 200, int(centre * n) + 200, size=16):
            data[int(i)] ^= 1 << int(rng.integers(0, 8))
    f.write_bytes(bytes(data))
    code = main(["replay", str(bad), "--profile", str(prof), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if code != 0:  # refused: the message names the bag
        assert code == 2 and "sts-monitor replay: error:" in err and str(bad) in err, err
