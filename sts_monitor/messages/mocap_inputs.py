"""Labelled marker frames out of the message types motion-capture drivers publish (no rclpy).

The mocap adapter node subscribes to a lab's marker topic and needs, per message, the stamp, the
frame id, the labels and positions and which markers the system saw: a :class:`MarkerFrame`. A
*decoder* turns one message into one; decoders are looked up by the message type
(``pkg/msg/Name``). Built in:

* ``sts_monitor_msgs/msg/MarkerSet`` -- a lab's own bridge publishing MarkerSet with its own labels,
  units or axes;
* ``visualization_msgs/msg/MarkerArray`` -- drivers that publish their markers as spheres for RViz:
  the label is the marker's ``text``, else ``ns/id`` (``id`` alone without a namespace);
* ``mocap4r2_msgs/msg/Markers`` (mocap4ros2: Vicon, OptiTrack, Qualisys, Technaid drivers) and
  ``vicon_bridge/msg/Markers`` -- a list ``markers`` whose items carry ``marker_name`` (or
  ``marker_index``) and ``translation``; vicon_bridge's ``occluded`` flag is honoured. These
  packages have no wheels for a pip install; the decoder reads them by field name and is tested on
  messages of that shape (see docs/lab_setup.md).

**Plug-in point** for any other type: a function ``decode(msg) -> MarkerFrame`` named by the
adapter's ``decoder`` parameter as ``package.module:function`` (it must be importable), or
registered by another package under the entry-point group ``sts_monitor.mocap_decoders`` with the
message type as the entry point's name.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from sts_monitor.errors import StsMonitorError

ENTRY_POINT_GROUP = "sts_monitor.mocap_decoders"


class DecoderError(StsMonitorError):
    """No decoder for a message type, or a decoder that cannot be loaded (names it)."""


@dataclass(frozen=True)
class MarkerFrame:
    """One capture frame: labels with positions (lab units and axes) and the system's visibility."""

    stamp_ns: int
    frame_id: str
    labels: tuple[str, ...]
    positions: NDArray[np.float64]  # (L, 3)
    visible: NDArray[np.bool_]  # (L,)


Decoder = Callable[[Any], MarkerFrame]


def _stamp(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _xyz(p: Any) -> tuple[float, float, float]:
    return float(p.x), float(p.y), float(p.z)


def decode_marker_set(msg: Any) -> MarkerFrame:
    """``sts_monitor_msgs/msg/MarkerSet`` (``visible`` shorter than ``names`` counts as hidden)."""
    names = tuple(str(n) for n in msg.names)
    pos = np.array([_xyz(p) for p in msg.positions], dtype=float).reshape(-1, 3)
    vis = np.zeros(len(names), dtype=bool)
    given = np.asarray(list(msg.visible), dtype=bool)[: len(names)]
    vis[: len(given)] = given
    if len(pos) != len(names):
        pos, vis = np.full((len(names), 3), np.nan), np.zeros(len(names), dtype=bool)
    return MarkerFrame(_stamp(msg.header), str(msg.header.frame_id), names, pos, vis)


def decode_marker_array(msg: Any) -> MarkerFrame:
    """``visualization_msgs/msg/MarkerArray``: one label per ADD marker (``text``, else ``ns/id``)."""
    items = [m for m in msg.markers if int(getattr(m, "action", 0)) == 0]
    labels = tuple(str(m.text) if str(m.text) else (f"{m.ns}/{m.id}" if str(m.ns) else str(m.id)) for m in items)
    pos = np.array([_xyz(m.pose.position) for m in items], dtype=float).reshape(-1, 3)
    first = items[0].header if items else None
    stamp = _stamp(first) if first is not None else 0
    return MarkerFrame(stamp, str(first.frame_id) if first is not None else "", labels, pos,
                       np.ones(len(labels), dtype=bool))


def decode_named_markers(msg: Any) -> MarkerFrame:
    """A ``markers`` list of items with ``marker_name`` (or ``marker_index``) and ``translation``
    (mocap4r2_msgs/Markers, vicon_bridge/Markers); ``occluded`` items are hidden."""
    items = list(msg.markers)
    labels = tuple(str(getattr(m, "marker_name", "") or getattr(m, "marker_index", i)) for i, m in enumerate(items))
    pos = np.array([_xyz(m.translation) for m in items], dtype=float).reshape(-1, 3)
    vis = np.array([not bool(getattr(m, "occluded", False)) for m in items], dtype=bool)
    return MarkerFrame(_stamp(msg.header), str(msg.header.frame_id), labels, pos, vis)


BUILT_IN: dict[str, Decoder] = {
    "sts_monitor_msgs/msg/MarkerSet": decode_marker_set,
    "visualization_msgs/msg/MarkerArray": decode_marker_array,
    "mocap4r2_msgs/msg/Markers": decode_named_markers,
    "vicon_bridge/msg/Markers": decode_named_markers,
}


def load_decoder(input_type: str, decoder: str = "") -> Decoder:
    """The decoder for ``input_type``: ``decoder`` (``module:function``) if given, else a registered
    one (entry points of :data:`ENTRY_POINT_GROUP`), else a built-in.

    Raises
    ------
    DecoderError
        When none exists or the named one cannot be imported, naming what was tried.
    """
    if decoder:
        mod, _, fn = decoder.partition(":")
        try:
            found = getattr(importlib.import_module(mod), fn)
        except (ImportError, AttributeError, ValueError) as exc:
            raise DecoderError(f"decoder {decoder!r} cannot be loaded: {exc}") from exc
        if not callable(found):
            raise DecoderError(f"decoder {decoder!r} is not a function")
        return found
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name == input_type:
            try:
                return ep.load()
            except Exception as exc:  # a broken plug-in: say which
                raise DecoderError(f"decoder {ep.value!r} registered for {input_type} cannot be loaded: {exc}") from exc
    if input_type in BUILT_IN:
        return BUILT_IN[input_type]
    raise DecoderError(f"no decoder for {input_type!r}; built in: {', '.join(BUILT_IN)}; give one as the decoder "
                       "parameter (package.module:function)")
