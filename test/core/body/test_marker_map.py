"""Marker maps: a lab's labels, units and axes -> sts_monitor's seven markers in REP-103 metres (issue 15, 2).

Every expected value below is worked out by hand from the map's axes (left = up x anterior)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sts_monitor.core.body.marker_map import (STS_MARKERS, MarkerMap, MarkerMapError, identity, map_frame, map_frames,
                                              plug_in_gait, rotation_to_rep103)
from sts_monitor.io.marker_map_file import MarkerMapFileError, load_marker_map

ROOT = Path(__file__).resolve().parents[3]
LAB = {"toe": "T", "heel": "HE", "ankle": "A", "knee": "K", "hip": "H", "shoulder": "S", "head": ["H1", "H2"]}
LABELS = ["T", "HE", "A", "K", "H", "S", "H1", "H2"]


def _y_up_mm(**kw: object) -> MarkerMap:
    return MarkerMap({k: tuple(v) if isinstance(v, list) else (v,) for k, v in LAB.items()}, scale=0.001,
                     anterior="+x", up="+y", **kw)


def test_y_up_millimetres_become_rep103_metres() -> None:
    # Y-up: up = +y, anterior = +x, so left = up x anterior = -z (lab)
    pos = np.zeros((1, len(LABELS), 3))
    pos[0, LABELS.index("K")] = (100.0, 450.0, -50.0)
    pos[0, LABELS.index("H1")] = (10.0, 1600.0, 80.0)
    pos[0, LABELS.index("H2")] = (30.0, 1620.0, 120.0)
    for i in range(len(LABELS)):
        if not pos[0, i].any():
            pos[0, i] = (1.0, 1.0, 1.0)
    out, vis = map_frames(_y_up_mm(), LABELS, pos)
    assert out.shape == (1, 7, 3) and vis.all()
    assert out[0, STS_MARKERS.index("knee")] == pytest.approx([0.1, 0.05, 0.45])
    assert out[0, STS_MARKERS.index("head")] == pytest.approx([0.02, -0.1, 1.61])  # mean of both labels


def test_facing_minus_z_in_a_y_up_volume() -> None:
    r = rotation_to_rep103("-z", "+y")  # left = (0,1,0) x (0,0,-1) = (-1, 0, 0)
    assert r @ np.array([30.0, 900.0, -200.0]) == pytest.approx([200.0, -30.0, 900.0])
    mm = load_marker_map(ROOT / "config" / "marker_maps" / "example_lab_y_up.yaml")
    assert mm.scale == 0.001 and mm.anterior == "-z" and mm.sources["head"] == ("L_HEAD", "R_HEAD")


def test_occlusion_zero_nan_and_the_capture_flag_hide_the_marker_and_what_averages_it() -> None:
    pos = np.ones((3, len(LABELS), 3))
    pos[0, LABELS.index("K")] = 0.0  # a gap written as 0,0,0
    pos[1, LABELS.index("H2")] = np.nan  # one of the two head labels lost
    valid = np.ones((3, len(LABELS)), dtype=bool)
    valid[2, LABELS.index("T")] = False
    out, vis = map_frames(_y_up_mm(), LABELS, pos, valid)
    assert not vis[0, STS_MARKERS.index("knee")] and np.isnan(out[0, STS_MARKERS.index("knee")]).all()
    assert not vis[1, STS_MARKERS.index("head")] and vis[1, STS_MARKERS.index("knee")]
    assert not vis[2, STS_MARKERS.index("toe")] and vis[2].sum() == 6
    out, vis = map_frames(_y_up_mm(zero_is_occluded=False), LABELS, pos, valid)
    assert vis[0, STS_MARKERS.index("knee")]  # 0,0,0 is a position when the rule says so


def test_a_live_frame_lacking_a_label_hides_only_the_markers_that_need_it() -> None:
    labels = [x for x in LABELS if x != "S"][::-1]  # another order, shoulder absent
    pos = np.arange(3 * len(labels), dtype=float).reshape(-1, 3) + 1.0
    out, vis, missing = map_frame(_y_up_mm(), labels, pos, np.ones(len(labels), dtype=bool))
    assert missing == ["S"] and not vis[STS_MARKERS.index("shoulder")] and vis.sum() == 6
    k = pos[labels.index("K")]
    assert out[STS_MARKERS.index("knee")] == pytest.approx([k[0] / 1000, -k[2] / 1000, k[1] / 1000])


def test_plug_in_gait_and_identity() -> None:
    pig = plug_in_gait("R")
    assert pig.sources["knee"] == ("RKNE",) and pig.sources["hip"] == ("RASI", "RPSI") and pig.scale == 0.001
    assert len(pig.sources["head"]) == 4
    assert identity().labels == STS_MARKERS and identity().scale == 1.0


@pytest.mark.parametrize("kw, text", [({"anterior": "+y", "up": "+y"}, "different axes"),
                                      ({"anterior": "+w"}, "axis"), ({"scale": -1.0}, "scale")])
def test_bad_maps_are_refused(kw: dict[str, object], text: str) -> None:
    with pytest.raises(MarkerMapError, match=text):
        MarkerMap({m: (m,) for m in STS_MARKERS}, **kw)
    with pytest.raises(MarkerMapError, match="no labels for head"):
        MarkerMap({m: (m,) for m in STS_MARKERS if m != "head"})
    with pytest.raises(MarkerMapError, match="recording has no"):
        map_frames(identity(), ["toe"], np.zeros((1, 1, 3)))


def test_map_files_name_their_mistakes(tmp_path: Path) -> None:
    f = tmp_path / "m.yaml"
    f.write_text("units: inch\nmarkers: {toe: T}\n")
    with pytest.raises(MarkerMapFileError, match="units"):
        load_marker_map(f)
    f.write_text("unit: mm\nmarkers: {toe: T}\n")
    with pytest.raises(MarkerMapFileError, match="unknown key"):
        load_marker_map(f)
    with pytest.raises(MarkerMapFileError, match="neither a built-in"):
        load_marker_map(tmp_path / "absent.yaml")
    assert load_marker_map("plug-in-gait-left", up="+y").up == "+y"
