"""bag_player: play a rosbag2 bag (MCAP or sqlite3) into DDS in real time, where ``ros2 bag`` is absent.

Topics are published relative to the player's namespace (``--ros-args -r __ns:=/rig1`` plays the
bag's ``/sts/markers`` on ``/rig1/sts/markers``; /diagnostics stays absolute).
Messages are published as the bag holds them (serialised CDR, header stamps untouched), paced by
their bag times (``--rate`` 1 = real time, 0 = as fast as possible), each topic with the QoS its
recorded publishers offered (``offered_qos_profiles`` of the bag's metadata, as ``ros2 bag play``
does; an explicit ``--reliability`` overrides it, keeping a recorded transient-local durability).
Topics the live pipeline
produces itself are not played by default (``/sts/com``, ``/sts/balance_state``, ``/sts/alert``,
``/diagnostics``); the synthesiser's ground-truth ``/sts/trial_events`` go to
``/sts/ground_truth/trial_events`` so they cannot be mistaken for the monitor's. Before playing it
waits until the given topics have the given number of subscribers (``--wait /sts/markers:2``).

Usage: ``python -m sts_monitor.ros.bag_player BAG [--rate 1] [--wait TOPIC:N ...]
[--reliability best_effort|reliable] [--depth N] [--ros-args ...]``
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from sts_monitor.core.vocabulary import Topic, relative

DEFAULT_SKIP = (Topic.COM, Topic.BALANCE_STATE, Topic.ALERT, Topic.DIAGNOSTICS)
DEFAULT_REMAP = {Topic.TRIAL_EVENTS: Topic.GROUND_TRUTH_EVENTS}


def msg_class(msgtype: str) -> type:
    """The rclpy class of ``pkg/msg/Name``."""
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="bag_player", description=__doc__.split("\n\n")[0])
    p.add_argument("bag")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed (1 real time, 0 as fast as possible)")
    p.add_argument("--skip", nargs="*", default=list(DEFAULT_SKIP), help="topics not played")
    p.add_argument("--topics", nargs="*", default=None, help="play only these topics")
    p.add_argument("--com-direct", action="store_true", help="also play /sts/com (no com_estimator running)")
    p.add_argument("--wait", nargs="*", default=[], help="TOPIC:N, wait for N subscribers before playing")
    p.add_argument("--wait-graph", nargs="*", default=[],
                   help="TOPIC:P:S, wait until the graph shows P publishers and S subscribers of TOPIC")
    p.add_argument("--wait-timeout", type=float, default=60.0)
    p.add_argument("--settle", type=float, default=0.5, help="seconds to wait after matching, before playing")
    p.add_argument("--reliability", default=None, choices=["best_effort", "reliable"],
                   help="reliability of every played topic (default: what the bag recorded its publishers "
                        "offered; best_effort where it recorded nothing)")
    p.add_argument("--depth", type=int, default=10, help="keep-last depth (at least this)")
    p.add_argument("--linger", type=float, default=2.0, help="seconds to stay up after the last message")
    p.add_argument("--until", type=float, default=None, help="play only the first this many seconds (bag time)")
    p.add_argument("--set-strategy", default="",
                   help="SetStrategy service to call with each trial's labelled strategy at its TRIAL_START "
                        "(e.g. /balance_monitor/set_strategy), waiting for the answer before playing on")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``sts_bag_player``."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from sts_monitor.io.bags import BagReader
    from sts_monitor.ros_support.node_common import rclpy_qos

    argv = sys.argv[1:] if argv is None else argv
    ros_args: list[str] = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    args = parse_args(argv)
    skip = set(args.skip) - ({Topic.COM} if args.com_direct else set())
    rclpy.init(args=["bag_player", *ros_args])
    node = rclpy.create_node("bag_player")
    rel = ReliabilityPolicy.RELIABLE if args.reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT
    counts: dict[str, int] = {}
    try:
        with BagReader(args.bag) as reader:
            topics = {t: ty for t, ty in reader.topics.items()
                      if t not in skip and (args.topics is None or t in args.topics)}
            pubs = {}
            for t, ty in topics.items():
                recorded = reader.offered_qos(t)  # transient local stays transient local
                latched = any(r.durability == "transient_local" for r in recorded)
                if recorded and args.reliability is None:
                    prof = rclpy_qos(next(r for r in recorded if r.durability == "transient_local") if latched
                                     else recorded[0])
                else:
                    prof = QoSProfile(depth=args.depth, reliability=rel, history=HistoryPolicy.KEEP_LAST,
                                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
                prof.depth = max(prof.depth, args.depth)
                pubs[t] = node.create_publisher(msg_class(ty), relative(DEFAULT_REMAP.get(t, t)), prof)
            strategy_cli = None
            if args.set_strategy:
                from rclpy.serialization import deserialize_message

                from sts_monitor.io.labels import trial_start_strategy
                from sts_monitor.ros_support.strategy_request import strategy_request
                from sts_monitor_msgs.msg import TrialEvent
                from sts_monitor_msgs.srv import SetStrategy

                strategy_cli = node.create_client(SetStrategy, args.set_strategy)
                if not strategy_cli.wait_for_service(timeout_sec=args.wait_timeout):
                    print(f"bag_player: service {args.set_strategy} not available", file=sys.stderr)
                    return 3
            current = None
            deadline = time.monotonic() + args.wait_timeout
            for spec in args.wait:
                topic, _, n = spec.rpartition(":")
                while pubs[topic].get_subscription_count() < int(n):
                    if time.monotonic() > deadline:
                        print(f"bag_player: {topic} has {pubs[topic].get_subscription_count()} subscribers, "
                              f"expected {n}", file=sys.stderr)
                        return 3
                    rclpy.spin_once(node, timeout_sec=0.05)
            for spec in args.wait_graph:
                topic, npub, nsub = spec.rsplit(":", 2)
                while node.count_publishers(relative(topic)) < int(npub) or node.count_subscribers(relative(topic)) < int(nsub):
                    if time.monotonic() > deadline:
                        print(f"bag_player: {topic} has {node.count_publishers(relative(topic))} publishers and "
                              f"{node.count_subscribers(relative(topic))} subscribers, expected {npub} and {nsub}",
                              file=sys.stderr)
                        return 3
                    rclpy.spin_once(node, timeout_sec=0.05)
            time.sleep(args.settle)  # let the other endpoints finish matching
            t_bag0 = None
            t_wall0 = time.perf_counter()
            for topic, _, stamp, data in reader.messages(topics=list(topics), raw=True):
                if t_bag0 is None:
                    t_bag0 = stamp
                if args.until is not None and (stamp - t_bag0) * 1e-9 > args.until:
                    break
                if args.rate > 0:
                    due = t_wall0 + (stamp - t_bag0) * 1e-9 / args.rate
                    while True:
                        wait = due - time.perf_counter()
                        if wait <= 0:
                            break
                        time.sleep(wait if wait < 0.002 else wait - 0.001)
                if strategy_cli is not None and topic == Topic.TRIAL_EVENTS:
                    st = trial_start_strategy(deserialize_message(data, TrialEvent))
                    if st and st != current:
                        fut = strategy_cli.call_async(strategy_request(st))  # exactly N, MT or QS
                        end = time.monotonic() + 300
                        while not fut.done() and time.monotonic() < end:
                            rclpy.spin_once(node, timeout_sec=0.05)
                        r = fut.result()
                        if r is None:
                            print(f"bag_player: SetStrategy {st}: no answer", file=sys.stderr)
                            return 4
                        if r.success:
                            current = st
                        else:  # the monitor keeps its strategy (and says why); play on, as an operator would
                            print(f"bag_player: SetStrategy {st} refused: {r.message}", file=sys.stderr)
                        t_wall0 += time.perf_counter() - (t_wall0 + (stamp - t_bag0) * 1e-9 / args.rate) \
                            if args.rate > 0 else 0.0  # keep pacing from here on
                pubs[topic].publish(data)
                counts[topic] = counts.get(topic, 0) + 1
            print(f"bag_player: played {sum(counts.values())} messages; staying up {args.linger:g} s", flush=True)
            end = time.monotonic() + args.linger
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(json.dumps({"played": counts}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
