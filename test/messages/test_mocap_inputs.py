"""Decoders of the mocap drivers' marker messages, and the plug-in point (issue 15, 2).

mocap4r2_msgs and vicon_bridge have no wheels here: their messages are built as objects of the same
shape (the fields the decoder reads), as the module docstring says."""

from __future__ import annotations

import sys
from types import ModuleType, SimpleNamespace

import numpy as np
import pytest

from sts_monitor.messages.mocap_inputs import BUILT_IN, DecoderError, MarkerFrame, load_decoder


def _header(sec: int = 12, nanosec: int = 500, frame: str = "vicon") -> SimpleNamespace:
    return SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec), frame_id=frame)


def _p(x: float, y: float, z: float) -> SimpleNamespace:
    return SimpleNamespace(x=x, y=y, z=z)


def test_vicon_bridge_shape_keeps_names_and_occlusion() -> None:
    msg = SimpleNamespace(header=_header(), markers=[
        SimpleNamespace(marker_name="LKNE", translation=_p(1.0, 2.0, 3.0), occluded=False),
        SimpleNamespace(marker_name="LANK", translation=_p(4.0, 5.0, 6.0), occluded=True)])
    f = load_decoder("vicon_bridge/msg/Markers")(msg)
    assert f.stamp_ns == 12_000_000_500 and f.frame_id == "vicon" and f.labels == ("LKNE", "LANK")
    assert f.positions.tolist() == [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]] and f.visible.tolist() == [True, False]


def test_mocap4r2_shape_without_names_uses_the_index() -> None:
    msg = SimpleNamespace(header=_header(), markers=[SimpleNamespace(marker_index=7, translation=_p(0.1, 0.2, 0.3))])
    f = load_decoder("mocap4r2_msgs/msg/Markers")(msg)
    assert f.labels == ("7",) and f.visible.tolist() == [True]


def test_marker_array_labels_from_text_or_ns_id_and_deletes_skipped() -> None:
    def m(text: str, ns: str, i: int, action: int = 0) -> SimpleNamespace:
        return SimpleNamespace(text=text, ns=ns, id=i, action=action, header=_header(1, 0, "world"),
                               pose=SimpleNamespace(position=_p(i, 0.0, 0.0)))
    msg = SimpleNamespace(markers=[m("LTOE", "", 0), m("", "body", 3), m("", "", 5), m("X", "", 9, action=2)])
    f = load_decoder("visualization_msgs/msg/MarkerArray")(msg)
    assert f.labels == ("LTOE", "body/3", "5") and f.positions[:, 0].tolist() == [0.0, 3.0, 5.0]
    assert f.stamp_ns == 1_000_000_000 and f.frame_id == "world"


def test_marker_set_with_short_visible_counts_the_rest_hidden() -> None:
    msg = SimpleNamespace(header=_header(), names=["a", "b"], positions=[_p(1, 1, 1), _p(2, 2, 2)], visible=[True])
    f = BUILT_IN["sts_monitor_msgs/msg/MarkerSet"](msg)
    assert f.visible.tolist() == [True, False]


def test_a_decoder_named_as_module_function_is_used(monkeypatch: pytest.MonkeyPatch) -> None:
    mod = ModuleType("lab_decoders_for_test")

    def decode(msg: object) -> MarkerFrame:
        return MarkerFrame(1, "lab", ("X",), np.zeros((1, 3)), np.ones(1, dtype=bool))

    mod.decode = decode
    monkeypatch.setitem(sys.modules, "lab_decoders_for_test", mod)
    assert load_decoder("qualisys_driver/msg/Markers", "lab_decoders_for_test:decode") is decode
    with pytest.raises(DecoderError, match="cannot be loaded"):
        load_decoder("x/msg/Y", "lab_decoders_for_test:absent")
    with pytest.raises(DecoderError, match="no decoder for 'qualisys_driver/msg/Markers'"):
        load_decoder("qualisys_driver/msg/Markers")


def test_a_decoder_registered_as_an_entry_point_is_found_by_message_type(monkeypatch: pytest.MonkeyPatch) -> None:
    """Another package registers its decoder once (entry-point group sts_monitor.mocap_decoders)."""
    from importlib.metadata import EntryPoint

    import sts_monitor.messages.mocap_inputs as mi

    mod = ModuleType("lab_plugin_for_test")

    def decode(msg: object) -> MarkerFrame:
        return MarkerFrame(2, "lab", ("Y",), np.zeros((1, 3)), np.ones(1, dtype=bool))

    mod.decode = decode
    monkeypatch.setitem(sys.modules, "lab_plugin_for_test", mod)
    eps = [EntryPoint("qualisys_driver/msg/Markers", "lab_plugin_for_test:decode", mi.ENTRY_POINT_GROUP),
           EntryPoint("broken_driver/msg/Markers", "no_such_module_here:decode", mi.ENTRY_POINT_GROUP)]
    monkeypatch.setattr(mi, "entry_points", lambda group: [e for e in eps if e.group == group])
    assert mi.load_decoder("qualisys_driver/msg/Markers") is decode
    with pytest.raises(DecoderError, match="no_such_module_here:decode"):
        mi.load_decoder("broken_driver/msg/Markers")
    assert mi.load_decoder("vicon_bridge/msg/Markers") is BUILT_IN["vicon_bridge/msg/Markers"]
