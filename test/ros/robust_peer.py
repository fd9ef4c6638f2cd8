"""Peer process for the robustness test (run as a script, not collected).

Feeds com_estimator (/sts/markers) and balance_monitor (/sts/com) with good and bad messages,
calls the services, collects /sts/balance_state and /diagnostics, and prints one JSON line.
"""

from __future__ import annotations

import json
import math
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from sts_monitor_msgs.msg import BalanceState, ComState, MarkerSet
from sts_monitor_msgs.srv import LoadProfile, SetStrategy

NAMES = ["toe", "heel", "ankle", "knee", "hip", "shoulder", "head"]
BASE = {"toe": (0.30, 0.05), "heel": (0.10, 0.05), "ankle": (0.17, 0.12), "knee": (0.35, 0.50),
        "hip": (0.05, 0.55), "shoulder": (0.08, 1.05), "head": (0.10, 1.30)}
Q = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
NS = 1_000_000_000


def markers(ns: int, subject: str = "S99", frame: str = "world", hide: tuple[str, ...] = (),
            nan: tuple[str, ...] = (), extra_name: bool = False) -> MarkerSet:
    m = MarkerSet()
    m.header.stamp.sec, m.header.stamp.nanosec = ns // NS, ns % NS
    m.header.frame_id = frame
    m.subject = subject
    m.names = list(NAMES) + (["extra"] if extra_name else [])
    m.positions = [Point(x=math.nan if n in nan else BASE[n][0], y=0.0, z=BASE[n][1]) for n in NAMES]
    m.visible = [n not in hide for n in NAMES]
    return m


def com(ns: int, x: float = 0.1, subject: str = "S99") -> ComState:
    c = ComState()
    c.header.stamp.sec, c.header.stamp.nanosec = ns // NS, ns % NS
    c.header.frame_id = "world"
    c.subject = subject
    c.position.x, c.position.z = x, 0.8
    c.velocity.x = math.inf
    c.valid = True
    return c


def main() -> None:
    profile_path, other_profile = sys.argv[1], sys.argv[2]
    node = rclpy.create_node("robust_peer")
    pub_m = node.create_publisher(MarkerSet, "/sts/markers", Q)
    pub_c = node.create_publisher(ComState, "/sts/com", Q)
    states: list[BalanceState] = []
    diags: dict[str, dict[str, str]] = {}
    node.create_subscription(BalanceState, "/sts/balance_state", states.append, Q)

    def on_diag(msg: DiagnosticArray) -> None:
        for s in msg.status:
            diags[s.name] = {"level": int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level),
                             "message": s.message, **{kv.key: kv.value for kv in s.values}}

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, Q)
    out: dict[str, object] = {}

    def spin(sec: float) -> None:
        end = time.monotonic() + sec
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.01)

    deadline = time.monotonic() + 60
    while (pub_m.get_subscription_count() < 2 or pub_c.get_subscription_count() < 1
           or node.count_publishers("/sts/balance_state") < 1) and time.monotonic() < deadline:
        spin(0.05)
    spin(1.0)
    t = 1000 * NS
    dt = NS // 480

    def send(msg: MarkerSet, n: int = 1) -> None:
        pub_m.publish(msg)
        spin(0.002)

    marks: dict[str, int] = {}

    def wait_for(ns: int, timeout: float = 60.0) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not any(
                s.header.stamp.sec * NS + s.header.stamp.nanosec == ns for s in states[-400:]):
            spin(0.05)
    for _ in range(300):  # good frames: the filter warms up
        t += dt
        send(markers(t))
    marks["good"] = t
    t += dt
    send(markers(t, nan=("knee",)))  # NaN position of a visible marker: bridged like an occlusion
    marks["nan_marker"] = t
    for _ in range(100):  # hip hidden for ~0.2 s: beyond the gap limit -> invalid -> UNKNOWN
        t += dt
        send(markers(t, hide=("hip",)))
    marks["long_gap_end"] = t
    for _ in range(100):
        t += dt
        send(markers(t))
    send(markers(t))            # duplicate stamp
    send(markers(t - 5 * dt))   # out of order
    t += dt
    send(markers(t, frame="camera"))  # wrong frame id
    marks["wrong_frame"] = t
    t += dt
    send(markers(t, extra_name=True))  # names/positions lengths differ
    marks["malformed"] = t
    for _ in range(60):
        t += dt
        send(markers(t, subject="S01"))  # data of another subject than the profile's
    marks["other_subject"] = t
    t -= 100 * NS  # time jumps back (a bag restarted)
    for _ in range(250):  # longer than the filter window: judged again afterwards
        t += dt
        send(markers(t))
    marks["after_restart"] = t
    t += dt
    t += dt
    pub_c.publish(com(t))  # an inf velocity straight on /sts/com (on the stream's timeline: judged UNKNOWN)
    marks["inf_com"] = t
    wait_for(marks["inf_com"])  # the pipeline may lag on a loaded machine: let it catch up before the burst
    t += 20 * NS
    t0_burst = time.monotonic()
    for _ in range(10_000):  # a burst as fast as we can publish
        t += dt
        pub_m.publish(markers(t))
    out["burst_s"] = time.monotonic() - t0_burst
    spin(3.0)
    # services: a missing file, another subject's profile, a bad strategy, then back to a good one
    cli_load = node.create_client(LoadProfile, "/balance_monitor/load_profile")
    cli_strat = node.create_client(SetStrategy, "/balance_monitor/set_strategy")
    cli_load.wait_for_service(timeout_sec=30)
    cli_strat.wait_for_service(timeout_sec=30)

    def call(cli, req):
        fut = cli.call_async(req)
        end = time.monotonic() + 30
        while not fut.done() and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        r = fut.result()
        return {"success": bool(r.success), "message": r.message, **({"subject": r.subject} if hasattr(r, "subject") else {})}

    out["load_missing"] = call(cli_load, LoadProfile.Request(path="/nonexistent/p.npz", strategy=""))
    out["load_other"] = call(cli_load, LoadProfile.Request(path=other_profile, strategy="N"))
    for _ in range(50):  # S99 data against the S01 profile: UNKNOWN
        t += dt
        send(markers(t))
    marks["after_other_profile"] = t
    wait_for(t)
    out["strategy_bad"] = call(cli_strat, SetStrategy.Request(strategy="XX"))
    out["strategy_missing"] = call(cli_strat, SetStrategy.Request(strategy="QS"))
    out["load_back"] = call(cli_load, LoadProfile.Request(path=profile_path, strategy="N"))
    spin(2.5)
    by_stamp = {s.header.stamp.sec * NS + s.header.stamp.nanosec: s for s in states}

    def risk_at(ns: int) -> int | None:
        s = by_stamp.get(ns)
        return None if s is None else int(s.risk_level)

    out["risk"] = {k: risk_at(v) for k, v in marks.items()}
    out["n_states"] = len(states)
    out["diagnostics"] = diags
    print(json.dumps(out))


if __name__ == "__main__":
    rclpy.init(args=sys.argv)
    try:
        main()
    finally:
        rclpy.try_shutdown()
