"""sts_scene_markers: a ``visualization_msgs/MarkerArray`` of the subject for RViz and Foxglove.

Subscribes (raw CDR, best effort, keep last) to ``/sts/markers``, ``/sts/com`` and
``/sts/balance_state``, keeps only the newest of each (O(1) per message), and at ``rate`` publishes
on ``/sts/visualization/markers`` in the lab frame of the markers: the visible markers, the body
segments between them, the CoM as a sphere coloured by the risk level (grey when UNKNOWN or when
no judgement is younger than ``stale_after``) with its velocity arrow and a text label, and the
foot support (heel to toe on the floor; from the profile's foot geometry when those markers are
hidden). Every marker has a lifetime of ``lifetime`` s, so a silent pipeline empties the view
instead of freezing an old picture. The scene is built by :func:`sts_monitor.dashboard.scene.build_scene`.

Parameters: ``rate`` [Hz], ``stale_after`` [s], ``lifetime`` [s], ``profile`` (foot geometry;
'' = the profile balance_monitor reports on /diagnostics), ``frame_id`` ('' = the markers' frame).
"""

from __future__ import annotations

import math
import sys
import time

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from sts_monitor.core.live.monitor import BalanceSample
from sts_monitor.core.live.risk import Failure, RiskLevel
from sts_monitor.dashboard.scene import SceneInput, SceneItem, build_scene
from sts_monitor.errors import StsMonitorError
from sts_monitor.messages.cdr import CdrError, decode_balance_state, decode_com_state, decode_marker_set
from sts_monitor.ros_support.callback_guard import CallbackGuard
from sts_monitor.ros_support.node_common import refuse_unknown_parameters, declare, qos, run_node
from sts_monitor_msgs.msg import BalanceState, ComState, MarkerSet
from sts_monitor.core.vocabulary import Topic, relative

KINDS = {"points": Marker.SPHERE_LIST, "lines": Marker.LINE_LIST, "sphere": Marker.SPHERE, "arrow": Marker.ARROW,
         "box": Marker.CUBE, "text": Marker.TEXT_VIEW_FACING}
PARAMS = {
    "rate": (30.0, "MarkerArray messages per second [Hz]", 1.0, 120.0),
    "stale_after": (0.5, "a judgement older than this colours the CoM UNKNOWN [s]", 0.05, 10.0),
    "lifetime": (0.5, "lifetime of every marker [s] (a silent pipeline empties the view)", 0.05, 10.0),
    "profile": ("", "profile for the foot geometry; '' = balance_monitor's (from /diagnostics)", None, None),
    "frame_id": ("", "frame of the MarkerArray; '' = the MarkerSet's lab frame", None, None),
}


def to_marker(item: SceneItem, k: int, frame: str, stamp: object, lifetime_s: float) -> Marker:
    """A visualization_msgs/Marker of a scene item."""
    m = Marker()
    m.header.frame_id = frame
    m.header.stamp = stamp
    m.ns, m.id, m.type, m.action = item.ns, k, KINDS[item.kind], Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = item.scale
    m.color = ColorRGBA(r=item.color[0], g=item.color[1], b=item.color[2], a=item.color[3])
    sec = int(lifetime_s)
    m.lifetime = Duration(sec=sec, nanosec=int((lifetime_s - sec) * 1e9))
    if item.kind in ("sphere", "box", "text"):
        m.pose.position.x, m.pose.position.y, m.pose.position.z = item.points[0]
    else:
        m.points = [Point(x=p[0], y=p[1], z=p[2]) for p in item.points]
    m.text = item.text
    return m


class SceneMarkersNode(Node):
    """Newest markers / CoM / judgement -> MarkerArray at a fixed rate."""

    def __init__(self) -> None:
        super().__init__("sts_scene_markers")
        p = {name: declare(self, name, d, desc, lo, hi) for name, (d, desc, lo, hi) in PARAMS.items()}
        self.stale_ns = int(float(p["stale_after"]) * 1e9)
        self.lifetime = float(p["lifetime"])
        self.frame_cfg = str(p["frame_id"])
        self.fixed_profile = str(p["profile"])
        self.markers: dict[str, tuple[float, float, float] | None] = {}
        self.frame = "world"
        self.com: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
        self.state: tuple[int, BalanceSample] | None = None  # (received monotonic ns, the newest judgement)
        self.foot_x: tuple[float, float] | None = None
        self.profile_path = ""
        self.counters = {"undecodable": 0}
        if self.fixed_profile:
            self._load(self.fixed_profile)
        q = qos("best_effort", 5)
        g = CallbackGuard(self, self.counters)  # no callback ends the node (ros_support/callback_guard.py)
        self.create_subscription(MarkerSet, relative(Topic.MARKERS), g.wrap(self.on_markers), q, raw=True)
        self.create_subscription(ComState, relative(Topic.COM), g.wrap(self.on_com), q, raw=True)
        self.create_subscription(BalanceState, relative(Topic.BALANCE_STATE), g.wrap(self.on_state), q, raw=True)
        self.create_subscription(DiagnosticArray, relative(Topic.DIAGNOSTICS), g.wrap(self.on_diagnostics),
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                            history=HistoryPolicy.KEEP_LAST))
        self.pub = self.create_publisher(MarkerArray, relative(Topic.VISUALIZATION_MARKERS), 5)
        self.create_timer(1.0 / float(p["rate"]), g.wrap(self.on_tick))
        refuse_unknown_parameters(self)

    def _load(self, path: str) -> None:
        from sts_monitor.io.profile import load_profile

        self.profile_path = path
        try:
            prof = load_profile(path)
            ox = float(prof.origin_lab[0])
            self.foot_x = (ox + float(prof.foot.heel_x), ox + float(prof.foot.toe_x))
        except (StsMonitorError, OSError) as exc:
            self.foot_x = None
            self.get_logger().warning(f"sts_scene_markers: no foot geometry from {path}: {exc}")

    def on_markers(self, data: bytes) -> None:
        try:
            m = decode_marker_set(data)
        except CdrError:
            self.counters["undecodable"] += 1
            return
        self.frame = m.header.frame_id or self.frame
        self.markers = {n: ((p.x, p.y, p.z) if v else None) for n, p, v in zip(m.names, m.positions, m.visible)}

    def on_com(self, data: bytes) -> None:
        try:
            f = decode_com_state(data)
        except CdrError:
            self.counters["undecodable"] += 1
            return
        self.com = (f.position, f.velocity) if f.valid else None

    def on_state(self, data: bytes) -> None:
        try:
            self.state = (time.monotonic_ns(), decode_balance_state(data).sample)
        except CdrError:
            self.counters["undecodable"] += 1

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        if self.fixed_profile:
            return
        for s in msg.status:
            if s.name == "sts_monitor/balance_monitor":
                path = next((kv.value for kv in s.values if kv.key == "profile"), "")
                if path and path != "(none)" and path != self.profile_path:
                    self._load(path)

    def on_tick(self) -> None:
        level, mode, lead, pct = "UNKNOWN", "NONE", math.nan, math.nan
        if self.state is not None and time.monotonic_ns() - self.state[0] <= self.stale_ns:
            s = self.state[1]
            level, mode = RiskLevel(s.risk_level).name, Failure(s.predicted_failure).name
            lead, pct = s.lead_time, s.percent_sts
        com, vel = self.com if self.com is not None else (None, None)
        items = build_scene(SceneInput(self.markers, com, vel, level, mode, lead, pct, self.foot_x))
        frame = self.frame_cfg or self.frame
        stamp = self.get_clock().now().to_msg()
        self.pub.publish(MarkerArray(markers=[to_marker(it, k, frame, stamp, self.lifetime) for k, it in enumerate(items)]))


def main(args: list[str] | None = None) -> int:
    """Console entry point ``sts_scene_markers``."""
    return run_node(SceneMarkersNode, args, executor="events")


if __name__ == "__main__":
    sys.exit(main())
