"""mocap_adapter over DDS: a lab's MarkerArray (its own labels, millimetres, Y up, facing -z) in,
sts_monitor's MarkerSet in REP-103 metres out, with the capture's stamp; an occluded label hides its
marker; a frame lacking most labels does not stop the node (issue 15, 2). Run through tools/run_tests.sh."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")
import rclpy  # noqa: E402
import rclpy.executors  # noqa: E402
pytest.importorskip("sts_monitor_msgs.msg", reason="sts_monitor_msgs is not built (run `make setup`)")

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from sts_monitor.apps.node_processes import spawn_node, stop_node  # noqa: E402
from sts_monitor_msgs.msg import MarkerSet  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
Q = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: config/marker_maps/example_lab_y_up.yaml's labels -> a lab position (mm, Y up, the subject faces -z)
LAB = {"L_MT2": (30.0, 20.0, -250.0), "L_HEEL": (30.0, 40.0, -20.0), "L_LMAL": (30.0, 80.0, -60.0),
       "L_LEPI": (30.0, 500.0, -400.0), "L_GTR": (30.0, 900.0, -50.0), "L_ACR": (30.0, 1400.0, -100.0),
       "L_HEAD": (10.0, 1650.0, -120.0), "R_HEAD": (-170.0, 1650.0, -120.0)}


def _array(stamp_sec: int, hide: str = "") -> MarkerArray:
    arr = MarkerArray()
    for i, (label, (x, y, z)) in enumerate(LAB.items()):
        if label == hide:
            continue
        m = Marker(id=i, text=label, action=Marker.ADD)
        m.header.stamp.sec, m.header.frame_id = stamp_sec, "mocap"
        m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, z
        arr.markers.append(m)
    return arr


def test_mocap_adapter_maps_a_labs_marker_array(ros_env, tmp_path: Path) -> None:
    log = tmp_path / "mocap.log"
    proc = spawn_node("sts_monitor.ros.mocap_adapter_node",
                      {"input_type": "visualization_msgs/msg/MarkerArray", "input_topic": "lab/markers",
                       "marker_map": str(ROOT / "config" / "marker_maps" / "example_lab_y_up.yaml"),
                       "input_reliability": "reliable", "output_reliability": "reliable", "subject": "S09"},
                      ros_env, log)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("mocap_test_peer", context=ctx)
    ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    got: list[MarkerSet] = []
    try:
        node.create_subscription(MarkerSet, "/sts/markers", got.append, Q)
        pub = node.create_publisher(MarkerArray, "/lab/markers", Q)
        end = time.monotonic() + 60
        while pub.get_subscription_count() < 1 or node.count_publishers("/sts/markers") < 1:
            assert proc.poll() is None and time.monotonic() < end, log.read_text()
            ex.spin_once(timeout_sec=0.05)

        def send_until(msg: MarkerArray, sec: int) -> MarkerSet:
            """Publish ``msg`` until a MarkerSet stamped ``sec`` comes back (earlier ones may still be in flight)."""
            stop = time.monotonic() + 20
            while time.monotonic() < stop:
                pub.publish(msg)
                ex.spin_once(timeout_sec=0.05)
                mine = [m for m in got if m.header.stamp.sec == sec]
                if mine:
                    return mine[-1]
            raise AssertionError(f"no MarkerSet stamped {sec}: {log.read_text()}")

        pub.publish(MarkerArray(markers=[Marker(text="L_MT2", action=Marker.ADD)]))  # one label only: a partial frame
        out = send_until(_array(100), 100)
        assert out.names == ["toe", "heel", "ankle", "knee", "hip", "shoulder", "head"] and out.subject == "S09"
        assert out.header.frame_id == "world" and all(out.visible)
        # facing -z in a Y-up volume: anterior = -z, left = -x, up = +y (mm -> m)
        knee = out.positions[3]
        assert (knee.x, knee.y, knee.z) == pytest.approx((0.4, -0.03, 0.5))
        head = out.positions[6]
        assert (head.x, head.y, head.z) == pytest.approx((0.12, 0.08, 1.65))  # mean of L_HEAD and R_HEAD
        out = send_until(_array(101, hide="R_HEAD"), 101)
        assert out.visible == [True] * 6 + [False]
        assert proc.poll() is None, log.read_text()
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        stop_node(proc)
