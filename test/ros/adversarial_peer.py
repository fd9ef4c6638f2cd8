"""Peer process for the adversarial DDS test (run as a script, not collected).

Feeds com_estimator and balance_monitor a seated subject (still markers), and between runs of good
frames sends one class of bad input at a time: random bytes on /sts/com, /sts/markers,
/sts/cable_force and /sts/seat_force; ComStates with a stamp that is no time, 100 s ahead, a
filter_lag of 1e300, NaN/inf and 1e308 values; an oversized MarkerSet; absurd and badly stamped
forces. Prints one JSON line: the risk level of the first good sample after each attack, the
collected /diagnostics, whether the pipeline judged OK again afterwards.
"""

from __future__ import annotations

import json
import math
import os
import random
import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point, WrenchStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from sts_monitor_msgs.msg import BalanceState, ComState, MarkerSet

NAMES = ["toe", "heel", "ankle", "knee", "hip", "shoulder", "head"]
BASE = {"toe": (0.30, 0.05), "heel": (0.10, 0.05), "ankle": (0.17, 0.12), "knee": (0.35, 0.50),
        "hip": (0.05, 0.55), "shoulder": (0.08, 1.05), "head": (0.10, 1.30)}
Q = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
NS = 1_000_000_000
DT = NS // 480


def stamp(msg, ns: int, sec: int | None = None, nsec: int | None = None) -> None:
    msg.header.stamp.sec = ns // NS if sec is None else sec
    msg.header.stamp.nanosec = ns % NS if nsec is None else nsec
    msg.header.frame_id = "world"


def markers(ns: int, n_extra: int = 0) -> MarkerSet:
    m = MarkerSet()
    stamp(m, ns)
    m.subject = "S99"
    m.names = list(NAMES) + [f"x{i}" for i in range(n_extra)]
    m.positions = [Point(x=BASE[n][0], y=0.0, z=BASE[n][1]) for n in NAMES] + [Point()] * n_extra
    m.visible = [True] * (len(NAMES) + n_extra)
    return m


def com(ns: int, sec: int | None = None, nsec: int | None = None, lag: float = 0.03,
        vx: float = 0.0, x: float = 0.12) -> ComState:
    c = ComState()
    stamp(c, ns, sec, nsec)
    c.subject = "S99"
    c.position.x, c.position.z = x, 0.80
    c.velocity.x = vx
    c.valid = True
    c.filter_lag = lag
    return c


def wrench(ns: int, fx: float = 0.0, fz: float = 0.0, nsec: int | None = None) -> WrenchStamped:
    w = WrenchStamped()
    stamp(w, ns, None, nsec)
    w.wrench.force.x, w.wrench.force.z = fx, fz
    return w


def garbage(rng: random.Random) -> bytes:
    n = rng.choice([0, 1, 3, 4, 8, 12, 40, 200, 3000])
    head = rng.choice([b"", b"\x00\x01\x00\x00", b"\x00\x00\x00\x00", b"\x01\x00\x00\x00"])
    return head + bytes(rng.getrandbits(8) for _ in range(n))


def main() -> None:
    rng = random.Random(13)
    node = rclpy.create_node("adversarial_peer")
    pub_m = node.create_publisher(MarkerSet, "/sts/markers", Q)
    pub_c = node.create_publisher(ComState, "/sts/com", Q)
    pub_cable = node.create_publisher(WrenchStamped, "/sts/cable_force", Q)
    states: list[BalanceState] = []
    diags: dict[str, dict] = {}
    node.create_subscription(BalanceState, "/sts/balance_state", states.append, Q)

    diag_rx: dict[str, list[float]] = {}
    diag_tx: dict[str, list[tuple[float, float]]] = {}  # (received, monotonic) by the header stamp: when published

    def on_diag(msg: DiagnosticArray) -> None:
        for s in msg.status:
            diag_rx.setdefault(s.name, []).append(time.monotonic())
            sent = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9  # the node's system clock
            diag_tx.setdefault(s.name, []).append((sent, time.time()))
            lv = int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level)
            diags[s.name] = {"level": lv, "message": s.message, **{kv.key: kv.value for kv in s.values}}

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, Q)

    def spin(sec: float) -> None:
        end = time.monotonic() + sec
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.005)

    # each attack from a writer of its own: a reliable writer whose sample a reader cannot take
    # holds back its own later samples (head-of-line), and must not hold back the next attack's
    types = {"com": (ComState, "/sts/com"), "markers": (MarkerSet, "/sts/markers"),
             "cable": (WrenchStamped, "/sts/cable_force"), "seat": (WrenchStamped, "/sts/seat_force")}
    plan = {"garbage_com": "com", "garbage_markers": "markers", "garbage_cable": "cable", "garbage_seat": "seat",
            "stamp_overflow": "com", "stamp_future": "com", "stamp_back": "com", "lag_1e300": "com",
            "velocity_1e308": "com", "nan_inf": "com", "huge_markerset": "markers", "cable_absurd": "cable",
            "cable_bad_stamp": "cable", "seat_absurd": "seat"}
    pubs = {name: node.create_publisher(*types[topic], Q) for name, topic in plan.items()}
    deadline = time.monotonic() + 60
    while (any(p.get_subscription_count() < 1 for p in pubs.values()) or pub_m.get_subscription_count() < 2 or pub_c.get_subscription_count() < 1
           or pub_cable.get_subscription_count() < 1 or node.count_publishers("/sts/balance_state") < 1) \
            and time.monotonic() < deadline:
        spin(0.05)
    spin(1.0)
    t = 1000 * NS

    def good(n: int) -> int:
        nonlocal t
        for _ in range(n):
            t += DT
            pub_m.publish(markers(t))
            pub_cable.publish(wrench(t, fx=19.6))
            spin(0.002)
        return t

    attacks = {
        "garbage_com": lambda p: [p.publish(garbage(rng)) for _ in range(50)],
        "garbage_markers": lambda p: [p.publish(garbage(rng)) for _ in range(50)],
        "garbage_cable": lambda p: [p.publish(garbage(rng)) for _ in range(50)],
        "garbage_seat": lambda p: [p.publish(garbage(rng)) for _ in range(50)],
        "stamp_overflow": lambda p: p.publish(com(t, sec=2 ** 31 - 1, nsec=2 ** 32 - 1)),
        "stamp_future": lambda p: p.publish(com(t + 100 * NS)),
        "stamp_back": lambda p: p.publish(com(t - 50 * NS)),
        "lag_1e300": lambda p: p.publish(com(t + DT // 2, lag=1e300)),
        "velocity_1e308": lambda p: p.publish(com(t + DT // 2, vx=1e308)),
        "nan_inf": lambda p: p.publish(com(t + DT // 2, lag=math.nan, vx=math.inf, x=math.nan)),
        "huge_markerset": lambda p: p.publish(markers(t + DT // 2, n_extra=20_000)),
        "cable_absurd": lambda p: p.publish(wrench(t + DT // 2, fx=1e6)),
        "cable_bad_stamp": lambda p: p.publish(wrench(t + DT // 2, fx=19.6, nsec=2 ** 32 - 1)),
        "seat_absurd": lambda p: p.publish(wrench(t + DT // 2, fz=-1e9)),
    }
    marks: dict[str, list[int]] = {}
    good(400)  # the filter warms up, the subject is seen seated: OK
    marks["good"] = [t]
    attacks_from, attacks_from_wall = time.monotonic(), time.time()
    def wait_for(ns: int, timeout: float = 30.0) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not any(
                s.header.stamp.sec * NS + s.header.stamp.nanosec == ns for s in states[-50:]):
            spin(0.01)

    for name, attack in attacks.items():
        good(150)
        before = t
        wait_for(before)  # the monitor has judged the last good sample: the attack lands after it
        attack(pubs[name])
        spin(0.2)
        after = good(1)
        good(119)
        marks[name] = [before, after, t, before + DT // 2]  # the last: the stamp of an injected sample
    attacks_to, attacks_to_wall = time.monotonic(), time.time()
    good(200)
    end = t
    wait = time.monotonic() + 60
    while time.monotonic() < wait and not any(s.header.stamp.sec * NS + s.header.stamp.nanosec == end for s in states):
        spin(0.05)
    spin(2.5)  # the last /diagnostics
    by_stamp = {s.header.stamp.sec * NS + s.header.stamp.nanosec: int(s.risk_level) for s in states}
    window = {k: sorted({lv for ns, lv in by_stamp.items() if vs[0] < ns <= vs[2]})
              for k, vs in marks.items() if len(vs) > 1}
    # the longest silence of each node's /diagnostics while the attacks ran [s]
    silence = {name: max(np.diff([attacks_from] + [x for x in rx if attacks_from <= x <= attacks_to] + [attacks_to]))
               for name, rx in diag_rx.items()}
    # ... and between the stamps of consecutive statuses: how long the node itself went without
    # publishing (this peer's own pauses, e.g. building the 20 000-marker set, not included)
    silence_tx = {name: max(np.diff([attacks_from_wall] + [x for x, _ in tx if attacks_from_wall <= x <= attacks_to_wall]
                                    + [attacks_to_wall]))
                  for name, tx in diag_tx.items()}
    out = {"diagnostics_silence_published_s": {k: round(float(v), 3) for k, v in silence_tx.items()},
           "load_average": round(os.getloadavg()[0], 2), "risk": {k: [by_stamp.get(v) for v in vs] for k, vs in marks.items()}, "window": window,
           "diagnostics_silence_s": {k: round(float(v), 3) for k, v in silence.items()},
           "n_states": len(states),
           "end_risk": by_stamp.get(end), "diagnostics": diags}
    print(json.dumps(out))


if __name__ == "__main__":
    rclpy.init(args=sys.argv)
    try:
        main()
    finally:
        rclpy.try_shutdown()
