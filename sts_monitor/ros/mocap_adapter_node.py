"""mocap_adapter: a lab's motion-capture marker stream -> sts/markers (MarkerSet, REP-103, metres).

Subscribes to ``input_topic`` of ``input_type`` (a message type a mocap driver publishes; see
:mod:`sts_monitor.messages.mocap_inputs` for the built-in decoders and the plug-in point), maps
the lab's labels onto sts_monitor's seven markers with ``marker_map`` (a built-in name or a YAML
file: :mod:`sts_monitor.io.marker_map_file`), converts units (``scale``) and axes (``anterior``,
``up``; e.g. a Y-up capture volume), applies the occlusion rule and publishes a MarkerSet on
``sts/markers`` (relative: under the node's namespace) stamped with the capture's stamp, for
com_estimator and balance_monitor. A frame that lacks labels of the map hides only the markers
that need them; com_estimator bridges short gaps and says ``valid=false`` beyond them. Nothing
stops the node: an undecodable message is counted and reported on /diagnostics.

Parameters: ``input_type``, ``input_topic``, ``decoder`` (``module:function``, '' = built in),
``marker_map``, ``scale`` (0 = the map's), ``anterior``/``up`` ('' = the map's), ``occlusion``
(``nan`` | ``nan_or_zero``; '' = the map's), ``frame_id`` (of the output), ``subject``,
``input_reliability``/``input_depth``, ``output_reliability``/``output_depth``, ``diagnostics_period``.

Run: ``mocap_adapter --ros-args --params-file config/mocap_adapter.yaml``.
"""

from __future__ import annotations

import sys
from collections import Counter
from dataclasses import replace
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point
from rclpy.node import Node

from sts_monitor.core.body.marker_map import STS_MARKERS, map_frame
from sts_monitor.io.marker_map_file import load_marker_map
from sts_monitor.messages.mocap_inputs import load_decoder
from sts_monitor.ros.bag_player import msg_class
from sts_monitor.ros_support.node_common import (DIAG_QOS, declare, diag_status, publish_diagnostics, qos,
                                                 refuse_unknown_parameters, run_node)
from sts_monitor_msgs.msg import MarkerSet
from sts_monitor.core.vocabulary import Topic, relative

PARAMS: dict[str, tuple[Any, str, float | None, float | None]] = {
    "input_type": ("sts_monitor_msgs/msg/MarkerSet", "message type of the lab's marker topic (pkg/msg/Name)", None, None),
    "input_topic": ("mocap/markers", "the lab's marker topic (relative names resolve in the node's namespace)",
                    None, None),
    "decoder": ("", "package.module:function decoding input_type into a MarkerFrame ('' = built in)", None, None),
    "marker_map": ("sts", "plug-in-gait-left | plug-in-gait-right | sts | a marker map YAML file", None, None),
    "scale": (0.0, "metres per unit of the input (0.001 for mm); 0 = the map's", 0.0, 1000.0),
    "anterior": ("", "input axis the seated subject faces (+x, -y, ...); '' = the map's", None, None),
    "up": ("", "input's vertical axis (+z, +y for Y-up, ...); '' = the map's", None, None),
    "occlusion": ("", "nan (only missing values hide a marker) | nan_or_zero (also 0,0,0); '' = the map's", None, None),
    "frame_id": ("world", "frame_id of the published MarkerSet (the lab frame of DESIGN.md §3)", None, None),
    "subject": ("", "subject id written into each MarkerSet", None, None),
    "input_reliability": ("best_effort", "input QoS: best_effort (sensor data) | reliable", None, None),
    "input_depth": (10, "input keep-last depth", 1, 100000),
    "output_reliability": ("best_effort", "sts/markers QoS: best_effort | reliable", None, None),
    "output_depth": (10, "sts/markers keep-last depth", 1, 100000),
    "diagnostics_period": (1.0, "period of /diagnostics [s]", 0.05, 60.0),
}


class MocapAdapterNode(Node):
    """Decoder + marker map between a mocap driver's topic and sts/markers."""

    def __init__(self) -> None:
        super().__init__("mocap_adapter")
        p = {name: declare(self, name, d, desc, lo, hi) for name, (d, desc, lo, hi) in PARAMS.items()}
        refuse_unknown_parameters(self)
        occ = str(p["occlusion"])
        if occ not in ("", "nan", "nan_or_zero"):
            raise ValueError(f"occlusion {occ!r}: use nan or nan_or_zero")
        mm = load_marker_map(p["marker_map"], p["anterior"] or None, p["up"] or None, p["scale"] or None)
        self.map = replace(mm, zero_is_occluded=occ == "nan_or_zero") if occ else mm
        self.decode = load_decoder(p["input_type"], p["decoder"])
        self.frame_id, self.subject = str(p["frame_id"]), str(p["subject"])
        self.counters: Counter[str] = Counter()
        self.missing: set[str] = set()
        self.pub = self.create_publisher(MarkerSet, relative(Topic.MARKERS), qos(p["output_reliability"], p["output_depth"]))
        self.pub_diag = self.create_publisher(DiagnosticArray, Topic.DIAGNOSTICS, DIAG_QOS)
        self.create_subscription(msg_class(p["input_type"]), p["input_topic"], self.on_frame,
                                 qos(p["input_reliability"], p["input_depth"]))
        self.create_timer(float(p["diagnostics_period"]), self.on_diagnostics)
        self.get_logger().info(f"mocap_adapter: {p['input_type']} on {p['input_topic']} -> sts/markers, "
                               f"map {self.map.name} (scale {self.map.scale:g}, anterior {self.map.anterior}, "
                               f"up {self.map.up})")

    def on_frame(self, msg: Any) -> None:
        self.counters["received"] += 1
        try:
            f = self.decode(msg)
            pos, vis, missing = map_frame(self.map, f.labels, f.positions, f.visible)
        except Exception:  # a driver's odd message: drop it, count it, keep running
            self.counters["undecodable"] += 1
            return
        if missing:
            self.counters["frames_missing_labels"] += 1
            self.missing.update(missing)
        self.counters["hidden_markers"] += int((~vis).sum())
        out = MarkerSet()
        out.header.stamp.sec, out.header.stamp.nanosec = divmod(int(f.stamp_ns), 1_000_000_000)
        out.header.frame_id, out.subject, out.names = self.frame_id, self.subject, list(STS_MARKERS)
        out.positions = [Point(x=x, y=y, z=z) if ok else Point() for (x, y, z), ok in zip(pos.tolist(), vis)]
        out.visible = [bool(v) for v in vis]
        self.pub.publish(out)
        self.counters["published"] += 1

    def on_diagnostics(self) -> None:
        c = self.counters
        level = 1 if c["undecodable"] or self.missing else (2 if not c["received"] else 0)
        text = ("no frames received yet" if not c["received"] else
                f"labels missing from the input: {', '.join(sorted(self.missing))}" if self.missing else
                f"{c['undecodable']} undecodable frames" if c["undecodable"] else "ok")
        values = {"marker_map": self.map.name, **{k: int(v) for k, v in sorted(c.items())}}
        publish_diagnostics(self, self.pub_diag, [diag_status("sts_monitor/mocap_adapter", "mocap_adapter", level,
                                                              text, values)])


def main(args: list[str] | None = None) -> int:
    """Console entry point ``mocap_adapter``."""
    return run_node(MocapAdapterNode, args)


if __name__ == "__main__":
    sys.exit(main())
