"""C3D and OpenSim recordings -> a session bag that fit's reader and replay accept (issue 15, 2).

The tests write their own files: a Plug-in Gait marker set in millimetres with the Y axis up,
three sit-stand-sit cycles in one recording (the importer must find them), occlusions written as
0,0,0 and as empty cells, a cable load cell in volts and a seat force channel with the plate's
sign, at 100 Hz and at 480 Hz.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from synth_session import SynthTrial, kinematics

from sts_monitor.core.body.marker_map import STS_MARKERS, plug_in_gait
from sts_monitor.io.bags import BagReader
from sts_monitor.io.marker_map_file import load_marker_map
from sts_monitor.io.recording_import import RecordingImportError, Subject, import_recordings, read_trial_table
from sts_monitor.io.recordings import read_recording
from sts_monitor.io.recordings.opensim import write_mot, write_trc
from sts_monitor.io.session_reader import read_session, subject_parameters, trial_input

LATERAL = -100.0  # mm, the left side (REP-103 y = +0.1 m)
PIG = ["LTOE", "LHEE", "LANK", "LKNE", "LASI", "LPSI", "LSHO", "LFHD", "RFHD", "LBHD", "RBHD"]


def cycles(rate: float, n: int = 3) -> tuple[np.ndarray, dict[str, np.ndarray], list[tuple[float, float]]]:
    """``n`` rise / stand / sit-down cycles with seated rests; markers (N, 2) lab (x, z) in m; rise windows."""
    parts: dict[str, list[np.ndarray]] = {m: [] for m in STS_MARKERS}
    t0, rises = 0.0, []
    for k in range(n):
        tr = SynthTrial(f"c{k}", "N", "nominal", "success", 1.3 + 0.1 * k, onset=1.2)
        t = np.arange(0.0, tr.onset + tr.duration + 1.0, 1.0 / rate)
        mk = kinematics(tr, t)
        for m in STS_MARKERS:  # rise, then the same path backwards (sitting down), then a short rest
            parts[m] += [mk[m], mk[m][::-1], np.repeat(mk[m][:1], int(0.6 * rate), axis=0)]
        rises.append((t0, t0 + 2 * len(t) / rate + 0.6))
        t0 += (2 * len(t) + int(0.6 * rate)) / rate
    markers = {m: np.concatenate(parts[m]) for m in STS_MARKERS}
    time = np.arange(len(markers["hip"])) / rate
    return time, markers, rises


def pig_positions(markers: dict[str, np.ndarray]) -> np.ndarray:
    """Plug-in Gait markers (N, 11, 3) in mm with Y up and Z lateral; hip = mean(ASIS, PSIS), head = mean of 4."""
    def lab(xz: np.ndarray, dx: float = 0.0, dz: float = 0.0, lat: float = LATERAL) -> np.ndarray:
        return np.stack([1000 * xz[:, 0] + dx, 1000 * xz[:, 1] + dz, np.full(len(xz), lat)], axis=1)
    cols = [lab(markers["toe"]), lab(markers["heel"]), lab(markers["ankle"]), lab(markers["knee"]),
            lab(markers["hip"], 60, 40), lab(markers["hip"], -60, -40), lab(markers["shoulder"]),
            lab(markers["head"], 80, 0, -60), lab(markers["head"], 80, 0, 60), lab(markers["head"], -80, 0, -60),
            lab(markers["head"], -80, 0, 60)]
    return np.stack(cols, axis=1)


def write_cycles_c3d(path: Path, rate: float) -> tuple[np.ndarray, dict[str, np.ndarray], list[tuple[float, float]]]:
    from sts_monitor.io.recordings.c3d import write_c3d

    t, mk, rises = cycles(rate)
    pos = pig_positions(mk)
    pos[50:60, PIG.index("LKNE")] = 0.0  # an occlusion as Vicon writes it
    analog_rate = 1000.0
    ta = np.arange(int(len(t) * analog_rate / rate)) / analog_rate
    cable_n = 19.6 + 150.0 * ((ta > 2.0) & (ta < 2.25))
    seated = np.interp(ta, t, (mk["hip"][:, 1] < 0.7).astype(float))
    seat_on_plate = -400.0 * seated  # the force the subject puts on the plate: downwards
    write_c3d(path, rate, PIG, pos, "mm", {"Cable": cable_n / 250.0, "SeatFz": seat_on_plate}, analog_rate)
    return t, mk, rises


def test_c3d_round_trip_through_ezc3d(tmp_path: Path) -> None:
    t, mk, _ = write_cycles_c3d(tmp_path / "s.c3d", 100.0)
    rec = read_recording(tmp_path / "s.c3d")
    assert rec.rate_hz == 100.0 and rec.labels == PIG and rec.units == "mm"
    assert rec.positions.shape == (len(t), len(PIG), 3)
    assert np.allclose(rec.positions[:, PIG.index("LTOE"), 0], 1000 * mk["toe"][:, 0], atol=1e-3)
    assert rec.channel_rate_hz == 1000.0 and set(rec.channels) == {"Cable", "SeatFz"}
    assert abs(rec.channel_at_frames("Cable").max() * 250.0 - 169.6) < 1e-3


@pytest.mark.parametrize("rate", [100.0, 480.0])
def test_c3d_import_finds_the_cycles_and_writes_a_session_fit_can_read(tmp_path: Path, rate: float) -> None:
    t, mk, rises = write_cycles_c3d(tmp_path / "lab_session.c3d", rate)
    mm = load_marker_map("plug-in-gait-left", up="+y")  # this lab's volume is Y-up
    summary = import_recordings([tmp_path / "lab_session.c3d"], tmp_path / "bag.mcap", mm,
                                Subject("S07", 68.0, 1.72, "F"), strategy="natural",
                                cable="Cable*250", seat="SeatFz")
    assert summary.bag == tmp_path / "bag"  # --out X.mcap: the bag folder X
    assert summary.trials == [f"S07_N_lab_session_{k:02d}" for k in (1, 2, 3)]
    with BagReader(summary.bag) as r:
        topics = r.topics
        msgs = list(r.messages(["/sts/markers", "/sts/seat_force", "/sts/cable_force"]))
    assert {"/sts/markers", "/sts/cable_force", "/sts/seat_force", "/sts/trial_events"} <= set(topics)
    markers = [m for tp, _, _, m in msgs if tp == "/sts/markers"]
    assert len(markers) == len(t)
    hip = np.array([[m.positions[4].x, m.positions[4].y, m.positions[4].z] for m in markers])
    assert np.allclose(hip[:, 0], mk["hip"][:, 0], atol=1e-6) and np.allclose(hip[:, 2], mk["hip"][:, 1], atol=1e-6)
    assert np.allclose(hip[:, 1], 0.1, atol=1e-9)  # left of the subject: REP-103 +y
    knee_vis = np.array([m.visible[3] for m in markers])
    assert not knee_vis[50:60].any() and knee_vis[:50].all()
    seat = np.array([m.wrench.force.z for tp, _, _, m in msgs if tp == "/sts/seat_force"])
    assert seat[0] > 300.0  # the force on the subject, upwards while seated
    cable = np.array([m.wrench.force.x for tp, _, _, m in msgs if tp == "/sts/cable_force"])
    assert abs(cable.max() - 169.6) < 1.0 and abs(np.median(cable) - 19.6) < 1e-6
    # what `sts-monitor fit` reads: trials with labels, subject parameters, markers in core coordinates
    session = read_session([summary.bag])
    assert [tr.trial_id for tr in session.trials] == summary.trials and not session.skipped
    params = subject_parameters(session.trials)
    assert params["S07"] == {"mass_kg": 68.0, "height_m": 1.72, "sex": "F"}
    for tr, (a, _b) in zip(session.trials, rises):
        ti = trial_input(tr)
        assert ti.strategy == "N" and ti.condition == "nominal"
        assert set(STS_MARKERS) <= set(ti.markers)
        assert abs(tr.marker_t[-1] - (tr.end_ns - tr.start_ns) * 1e-9) < 2.0 / rate  # markers fill the window
        start_s = json.loads(json.dumps(tr.detail))["source_start_s"]
        assert a - 0.5 <= start_s <= a + 1.2  # in the seated rest before the rise
        seated = ti.markers["hip"][: int(0.3 * rate), 1]
        assert np.all(seated < 0.7)  # the trial opens seated


def test_trc_with_mot_forces_and_a_trial_table(tmp_path: Path) -> None:
    t, mk, rises = cycles(120.0, n=2)
    pos = pig_positions(mk)
    pos[100:110, PIG.index("LSHO")] = np.nan  # empty cells in the .trc
    write_trc(tmp_path / "walk.trc", 120.0, PIG, pos, "mm")
    write_mot(tmp_path / "walk.mot", t, {"cable_fx": np.full(len(t), 19.6), "seat_vz": np.full(len(t), 350.0)})
    table = tmp_path / "trials.csv"
    table.write_text("trial_id,recording,start_s,end_s,strategy,condition,outcome,force_level\n"
                     f"S02_MT_01,walk.trc,{rises[0][0]},{rises[0][1] - 0.1},MT,pull,sit,high\n"
                     f"S02_MT_02,walk,{rises[1][0]},{rises[1][1] - 0.1},momentum-transfer,nominal,success,\n")
    mm = load_marker_map("plug-in-gait-left", up="+y")
    summary = import_recordings([tmp_path / "walk.trc"], tmp_path / "out", mm, Subject("S02", 80.0, 1.80),
                                table=read_trial_table(table), cable="cable_fx", seat="seat_vz",
                                forces=[tmp_path / "walk.mot"])
    session = read_session([summary.bag])
    a, b = session.trials
    assert (a.trial_id, a.labels.strategy, a.labels.condition, a.labels.outcome, a.labels.force_level) == \
        ("S02_MT_01", "MT", "pull", "sit", "high")
    assert (b.trial_id, b.labels.outcome) == ("S02_MT_02", "success")
    shoulder_vis = a.visible["shoulder"]
    assert not shoulder_vis[100:110].any() and shoulder_vis[:100].all()
    assert np.allclose(a.cable_fx, 19.6)


def test_inputs_are_checked_before_the_bag_is_created(tmp_path: Path) -> None:
    write_cycles_c3d(tmp_path / "s.c3d", 100.0)
    out = tmp_path / "bag"
    with pytest.raises(RecordingImportError, match="no RTOE"):  # the right-side map on left-side labels
        import_recordings([tmp_path / "s.c3d"], out, plug_in_gait("R"), Subject("S1"))
    with pytest.raises(RecordingImportError, match="no channel 'Cabel'"):
        import_recordings([tmp_path / "s.c3d"], out, plug_in_gait("L"), Subject("S1"), cable="Cabel")
    with pytest.raises(RecordingImportError, match="does not exist"):
        import_recordings([tmp_path / "nope.c3d"], out, plug_in_gait("L"), Subject("S1"))
    assert not out.exists()


def test_an_imported_100_hz_session_replays(tmp_path: Path) -> None:
    """`replay` accepts the imported bag as it is (CoM from the markers, at the file's 100 Hz)."""
    from sts_monitor.io.package_data import demo_profile
    from sts_monitor.io.profile import load_profile
    from sts_monitor.io.replay import run_replay

    t, _, _ = write_cycles_c3d(tmp_path / "s.c3d", 100.0)
    s = import_recordings([tmp_path / "s.c3d"], tmp_path / "bag", load_marker_map("plug-in-gait-left", up="+y"),
                          Subject("S07", 68.0, 1.72, "F"), cable="Cable*250", seat="SeatFz")
    res = run_replay(s.bag, load_profile(demo_profile()), com_params={"rate_hz": 100.0}, com_source="auto")
    assert res.com_source == "markers" and len(res.states) == len(t)
    assert res.invalid_samples < 0.02 * len(t) and not res.all_invalid  # only the filter's warm-up


def test_trials_found_from_the_motion_carry_the_outcome_given(tmp_path: Path) -> None:
    """A calibration session of plain rises: --outcome success, so fit can build its nominal template;
    by default the outcome stays unknown (the motion alone cannot tell a rise saved by a step)."""
    write_cycles_c3d(tmp_path / "s.c3d", 100.0)
    mm = load_marker_map("plug-in-gait-left", up="+y")
    for outcome, want in (("success", "success"), ("", "")):
        s = import_recordings([tmp_path / "s.c3d"], tmp_path / f"bag_{outcome or 'none'}", mm, Subject("S07", 68.0, 1.72),
                              outcome=outcome)
        assert [tr.labels.outcome for tr in read_session([s.bag]).trials] == [want] * 3
    with pytest.raises(RecordingImportError, match="outcome"):
        import_recordings([tmp_path / "s.c3d"], tmp_path / "bag_bad", mm, Subject("S07"), outcome="fell")
