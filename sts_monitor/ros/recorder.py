"""recorder: record topics from DDS into a new MCAP bag (rosbags writer), where ``ros2 bag`` is absent.

Topics are subscribed relative to the recorder's namespace (``--ros-args -r __ns:=/rig1`` records
rig1's ``/rig1/sts/alert``) and stored under their root names (``/sts/alert``, what replay, fit and
export read), the namespace in the bag's ``custom_data`` (``sts_monitor.namespace``).
Each message is stored as received (serialised CDR) at its receive time, and each topic with the
QoS profiles its publishers offered (read from the graph when its first message arrives, as
``ros2 bag record`` does), so a played-back ``/sts/alert`` is transient local again. Stops on SIGINT/SIGTERM,
after ``--idle-exit`` seconds without a message other than /diagnostics (once one has arrived), or after ``--duration``.
Prints the per-topic counts as one JSON line on exit. It prints ``recorder: ready`` once its
subscriptions exist, so a script can start the player after it.

Usage: ``python -m sts_monitor.ros.recorder OUT.mcap --topics /sts/balance_state:sts_monitor_msgs/msg/BalanceState
... [--reliability reliable] [--idle-exit 3] [--ros-args ...]``
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from sts_monitor.core.vocabulary import Topic, relative

OUTPUTS = ("/sts/balance_state:sts_monitor_msgs/msg/BalanceState",
           "/sts/alert:sts_monitor_msgs/msg/RiskAlert",
           "/sts/trial_events:sts_monitor_msgs/msg/TrialEvent",
           "/diagnostics:diagnostic_msgs/msg/DiagnosticArray")


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sts_recorder``."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from sts_monitor.io.bags import BagWriter
    from sts_monitor.messages.qos import QosSpec
    from sts_monitor.ros.bag_player import msg_class
    from sts_monitor.ros_support.node_common import spec_of

    argv = sys.argv[1:] if argv is None else argv
    ros_args: list[str] = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    p = argparse.ArgumentParser(prog="recorder", description=__doc__.split("\n\n")[0])
    p.add_argument("out")
    p.add_argument("--topics", nargs="*", default=list(OUTPUTS), help="TOPIC:TYPE pairs")
    p.add_argument("--reliability", default="reliable", choices=["best_effort", "reliable"])
    p.add_argument("--depth", type=int, default=1000)
    p.add_argument("--idle-exit", type=float, default=0.0, help="stop after this many idle seconds (0: never)")
    p.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds (0: never)")
    p.add_argument("--wait-publishers", action="store_true",
                   help="print 'ready' only once every recorded topic has a publisher in the graph")
    p.add_argument("--wait-timeout", type=float, default=60.0)
    args = p.parse_args(argv)
    stop = {"flag": False}
    signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    rclpy.init(args=["recorder", *ros_args])
    node = rclpy.create_node("sts_recorder")
    rel = ReliabilityPolicy.RELIABLE if args.reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT
    counts: dict[str, int] = {}
    last: dict[str, float | None] = {"t": None}
    try:
        with BagWriter(args.out) as writer:
            if node.get_namespace() != "/":  # topics are stored under their root names (replay, fit read them)
                writer.custom_data["sts_monitor.namespace"] = node.get_namespace()
            for spec in args.topics:
                topic, _, msgtype = spec.partition(":")
                durable = topic == Topic.ALERT
                q = QoSProfile(depth=args.depth, reliability=rel, history=HistoryPolicy.KEEP_LAST,
                               durability=DurabilityPolicy.TRANSIENT_LOCAL if durable and rel == ReliabilityPolicy.RELIABLE
                               else DurabilityPolicy.VOLATILE)

                def cb(data: bytes, topic: str = topic, msgtype: str = msgtype) -> None:
                    offered: list[QosSpec] | None = None
                    if topic not in counts:  # the publishers' QoS, once, as the bag's connection is made
                        infos = node.get_publishers_info_by_topic(node.resolve_topic_name(relative(topic)))
                        offered = [q for q in (spec_of(i.qos_profile) for i in infos) if q is not None] or None
                    writer.write_raw(topic, msgtype, time.time_ns(), data, qos=offered)
                    counts[topic] = counts.get(topic, 0) + 1
                    if topic != Topic.DIAGNOSTICS:  # periodic: would keep an idle recorder alive
                        last["t"] = time.monotonic()

                node.create_subscription(msg_class(msgtype), relative(topic), cb, q, raw=True)
            if args.wait_publishers:
                deadline = time.monotonic() + args.wait_timeout
                topics = [s.partition(":")[0] for s in args.topics]
                while any(node.count_publishers(relative(t)) < 1 for t in topics) and time.monotonic() < deadline:
                    rclpy.spin_once(node, timeout_sec=0.05)
            print("recorder: ready", flush=True)
            t0 = time.monotonic()
            while not stop["flag"]:
                rclpy.spin_once(node, timeout_sec=0.05)
                now = time.monotonic()
                if args.idle_exit and (t_last := last["t"]) is not None and now - t_last > args.idle_exit:
                    break
                if args.duration and now - t0 > args.duration:
                    break
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(json.dumps({"recorded": counts}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
