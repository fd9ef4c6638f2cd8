"""The C3D reader on files written byte by byte without ezc3d (test/support/c3d_bytes.py), with
known contents: labels, units, rate, positions, a gap (residual -1), analog channels at twice the
marker rate; and a Plug-in Gait file of that kind imported into a session (issue 15, 2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from c3d_bytes import write_c3d_bytes
from sts_monitor.core.body.marker_map import STS_MARKERS, plug_in_gait
from sts_monitor.io.bags import BagReader
from sts_monitor.io.recording_import import Subject, import_recordings
from sts_monitor.io.recordings import RecordingError, read_recording


def test_known_contents_read_back_exactly(tmp_path: Path) -> None:
    pos = np.array([[[1.5, 2.0, 3.25], [10.0, 20.0, 30.0]],
                    [[1.75, 2.5, 3.5], [np.nan, np.nan, np.nan]],
                    [[2.0, 3.0, 4.0], [11.0, 21.0, 31.0]]])
    f = tmp_path / "known.c3d"
    write_c3d_bytes(f, 100.0, ["LKNE", "LANK"], pos, "mm", {"Cable": np.arange(6) * 0.5, "SeatFz": -np.arange(6.0)},
                    samples_per_frame=2)
    rec = read_recording(f)
    assert rec.rate_hz == 100.0 and rec.labels == ["LKNE", "LANK"] and rec.units == "mm"
    assert rec.valid.tolist() == [[True, True], [True, False], [True, True]]
    assert np.array_equal(rec.positions[rec.valid], pos[rec.valid])
    assert rec.channel_rate_hz == 200.0
    assert rec.channels["Cable"].tolist() == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5]
    assert rec.channels["SeatFz"].tolist() == [-0.0, -1.0, -2.0, -3.0, -4.0, -5.0]
    # the mean over each frame's interval [t - 5 ms, t + 5 ms): frame 1 averages the samples at 5 and 10 ms
    assert rec.channel_at_frames("Cable").tolist() == [0.0, 0.75, 1.75]


def test_a_byte_level_plug_in_gait_file_imports(tmp_path: Path) -> None:
    """Plug-in Gait labels in mm, Z up, facing +x: a seated frame, then the hip 0.4 m higher."""
    labels = ["LTOE", "LHEE", "LANK", "LKNE", "LASI", "LPSI", "LSHO", "LFHD", "RFHD", "LBHD", "RBHD"]
    seated = np.array([[250, 100, 20], [0, 100, 20], [50, 100, 80], [300, 100, 500], [120, 100, 560], [-80, 100, 520],
                       [0, 100, 1100], [60, 60, 1300], [60, -60, 1300], [-60, 60, 1300], [-60, -60, 1300]], dtype=float)
    standing = seated + np.array([0.0, 0.0, 400.0]) * (np.arange(len(labels)) >= 4)[:, None]
    rate = 100.0
    frames = np.concatenate([np.repeat(seated[None], 200, 0), np.repeat(standing[None], 200, 0),
                             np.repeat(seated[None], 200, 0)])
    write_c3d_bytes(tmp_path / "pig.c3d", rate, labels, frames, "mm")
    s = import_recordings([tmp_path / "pig.c3d"], tmp_path / "bag", plug_in_gait("L"), Subject("S03", 70.0, 1.75, "M"))
    assert len(s.trials) == 1
    with BagReader(s.bag) as r:
        sets = [m for _, _, _, m in r.messages(["/sts/markers"])]
    assert len(sets) == len(frames) and list(sets[0].names) == list(STS_MARKERS)
    hip = sets[0].positions[STS_MARKERS.index("hip")]
    assert (hip.x, hip.y, hip.z) == pytest.approx((0.02, 0.1, 0.54))  # mean of LASI and LPSI, mm -> m
    assert sets[300].positions[STS_MARKERS.index("hip")].z == pytest.approx(0.94)


def test_a_force_plate_under_the_seat_gives_the_seat_force(tmp_path: Path) -> None:
    """A type-2 plate (ezc3d turns its six channels into the force in the lab frame): the subject
    presses the plate down with 400 N while seated, nothing once up; the session's seat force pushes
    the subject up (+z) while seated."""
    labels = ["LTOE", "LHEE", "LANK", "LKNE", "LASI", "LPSI", "LSHO", "LFHD", "RFHD", "LBHD", "RBHD"]
    seated = np.array([[250, 100, 20], [0, 100, 20], [50, 100, 80], [300, 100, 500], [120, 100, 560], [-80, 100, 520],
                       [0, 100, 1100], [60, 60, 1300], [60, -60, 1300], [-60, 60, 1300], [-60, -60, 1300]], dtype=float)
    up = seated + np.array([0.0, 0.0, 400.0]) * (np.arange(len(labels)) >= 4)[:, None]
    frames = np.concatenate([np.repeat(seated[None], 150, 0), np.repeat(up[None], 150, 0), np.repeat(seated[None], 150, 0)])
    n = len(frames)
    on_seat = np.r_[np.ones(150), np.zeros(150), np.ones(150)]
    zeros = np.zeros(n)
    analog = {"Fx1": zeros, "Fy1": zeros, "Fz1": -400.0 * on_seat, "Mx1": zeros, "My1": zeros, "Mz1": zeros}
    write_c3d_bytes(tmp_path / "plate.c3d", 100.0, labels, frames, "mm", analog,
                    plate_corners=np.array([[-100, 300, 450], [-100, -100, 450], [300, -100, 450], [300, 300, 450]]))
    s = import_recordings([tmp_path / "plate.c3d"], tmp_path / "bag", plug_in_gait("L"), Subject("S04"), seat="plate1")
    with BagReader(s.bag) as r:
        seat = np.array([m.wrench.force.z for _, _, _, m in r.messages(["/sts/seat_force"])])
    assert len(seat) == n
    assert seat[:140] == pytest.approx(400.0) and seat[160:290] == pytest.approx(0.0, abs=1e-6)


def test_not_a_c3d_file_is_named(tmp_path: Path) -> None:
    f = tmp_path / "broken.c3d"
    f.write_bytes(b"\x02\x50" + b"\0" * 100)
    with pytest.raises(RecordingError, match="broken.c3d"):
        read_recording(f)
