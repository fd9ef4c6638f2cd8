"""Soak of the nodes' receive paths with malformed messages mixed into a real stream (issue 13, soak).

The demo session bag (bags/demo_session: /sts/markers, /sts/cable_force, /sts/seat_force, raw CDR)
is looped ``--loops`` times as one continuing stream (each loop's stamps shifted past the last by
2 s, a pause the monitor sees as such), and pushed through exactly what com_estimator and
balance_monitor do with the bytes they take from DDS (:mod:`sts_monitor.ros_support.receive`:
the fast codec, rclpy's fallback decoder, the caps, :mod:`sts_monitor.messages.pipeline`, the
monitor core; the BalanceState is encoded as the node does). No DDS: this measures the code, not
the middleware, and is reproducible on a loaded machine.

Three runs in the same process: the **baseline** (the stream alone), the **soak** (``--garbage``
bad messages per good message, drawn at random from these classes, each on the topic it attacks):
random bytes on /sts/com, /sts/markers, /sts/cable_force, /sts/seat_force; ComStates stamped
100 s ahead, 50 s back, sec=2^31-1/nanosec=2^32-1, with filter_lag 1e300, a velocity of 1e308,
NaN/inf values; a 10^5-marker MarkerSet; MarkerSets and forces whose stamp is no time; cable and
seat forces of 10^6 N; then the baseline again (the throughput ratio is taken against the mean of
the two baselines: the machine's load drifts).

Reported per run: good MarkerSets per second through both nodes' paths (garbage handling included
in the soak's time), latency of a good MarkerSet from bytes in to BalanceState bytes out (p50, p99,
max) and of a bad message (p99, max), the share of good samples judged UNKNOWN (the price of the
doubts), RSS at the start and the end; for the soak: exceptions that escaped a receive function
(crashes: a node would have counted them in its callback guard), garbage ComStates judged OK, bad
messages that moved no drop counter (uncounted), and the counters. Not measured here: DDS, and
/diagnostics timing (the nodes publish it from a timer: see test/ros/test_adversarial_dds.py).

Usage: ``.venv/bin/python bench/soak_malformed.py [--loops 1] [--garbage 0.1] [--seed 13]``. The
issue's soak (≥ 30 min of data, 10^6 malformed messages): ``--loops 40 --garbage 1.2``.
The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import struct
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

NS = 1_000_000_000
DROP_KEYS = ("undecodable", "rejected", "stamp_jump", "bad_stamp", "implausible", "non_finite", "invalid",
             "dropped_stamp", "off_timeline", "malformed", "wrong_frame")


def rss_kb() -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return -1


def restamp(data: bytes, ns: int) -> bytes:
    """The same CDR message with its header stamp (bytes 4..12, every type here) set to ``ns``."""
    return data[:4] + struct.pack("<iI", ns // NS, ns % NS) + data[12:]


def stamp_of(data: bytes) -> int:
    sec, nsec = struct.unpack_from("<iI", data, 4)
    return sec * NS + nsec


def load_stream(bag: Path) -> list[tuple[str, bytes]]:
    from sts_monitor.io.bags import BagReader

    with BagReader(bag) as r:
        topics = [t for t in ("/sts/markers", "/sts/cable_force", "/sts/seat_force") if t in r.topics]
        return [(topic, data) for topic, _, _, data in r.messages(topics=topics, raw=True)]


class Garbage:
    """Bad messages of every class, each with the topic it goes to."""

    def __init__(self, rng: random.Random) -> None:
        from rclpy.serialization import serialize_message
        from geometry_msgs.msg import Point, WrenchStamped
        from sts_monitor_msgs.msg import ComState, MarkerSet

        self.rng = rng
        self._ser = serialize_message
        self._ComState, self._Wrench = ComState, WrenchStamped
        big = MarkerSet()
        big.header.frame_id, big.subject = "world", "S01"
        big.names = [f"m{i}" for i in range(100_000)]
        big.positions = [Point()] * 100_000
        big.visible = [True] * 100_000
        self.big_markers = serialize_message(big)
        self.classes = ["bytes_com", "bytes_markers", "bytes_cable", "bytes_seat", "com_future", "com_back",
                        "com_overflow", "com_lag_1e300", "com_v_1e308", "com_nan", "markers_100k",
                        "markers_bad_stamp", "cable_1e6", "seat_1e6", "cable_bad_stamp"]

    def _bytes(self) -> bytes:
        n = self.rng.choice([0, 1, 4, 11, 12, 40, 200, 3000])
        head = self.rng.choice([b"", b"\x00\x01\x00\x00", b"\x00\x00\x00\x00"])
        return head + self.rng.randbytes(n)

    def _com(self, sec: int, nsec: int, lag: float = 0.03, v: float = 0.0, x: float = 0.1) -> bytes:
        c = self._ComState()
        c.header.stamp.sec, c.header.stamp.nanosec = sec, nsec
        c.header.frame_id, c.subject = "world", "S01"
        c.position.x, c.position.z, c.velocity.x = x, 0.8, v
        c.valid, c.filter_lag = True, lag
        return self._ser(c)

    def _wrench(self, ns: int, f: float, nsec: int | None = None) -> bytes:
        w = self._Wrench()
        w.header.stamp.sec, w.header.stamp.nanosec = ns // NS, ns % NS if nsec is None else nsec
        w.header.frame_id = "world"
        w.wrench.force.x = w.wrench.force.z = f
        return self._ser(w)

    def draw(self, clock_ns: int, markers: bytes) -> tuple[str, str, bytes]:
        """(class, topic, bytes) of one bad message near the stream clock ``clock_ns``."""
        k = self.rng.choice(self.classes)
        s, half = clock_ns // NS, clock_ns + 1_000_000
        if k.startswith("bytes_"):
            return k, k[6:], self._bytes()
        if k == "com_future":
            return k, "com", self._com(s + 100, 0)
        if k == "com_back":
            return k, "com", self._com(max(0, s - 50), 0)
        if k == "com_overflow":
            return k, "com", self._com(2 ** 31 - 1, 2 ** 32 - 1)
        if k == "com_lag_1e300":
            return k, "com", self._com(half // NS, half % NS, lag=1e300)
        if k == "com_v_1e308":
            return k, "com", self._com(half // NS, half % NS, v=1e308)
        if k == "com_nan":
            return k, "com", self._com(half // NS, half % NS, lag=float("nan"), v=float("inf"), x=float("nan"))
        if k == "markers_100k":
            return k, "markers", self.big_markers
        if k == "markers_bad_stamp":
            return k, "markers", markers[:8] + struct.pack("<I", 2 ** 32 - 1) + markers[12:]
        if k == "cable_bad_stamp":
            return k, "cable", self._wrench(half, 19.6, nsec=2 ** 32 - 1)
        return k, k.split("_")[0], self._wrench(half, 1e6 if k == "cable_1e6" else -1e9)


def drops(counters: Counter[str]) -> int:
    return sum(v for k, v in counters.items() if any(k.startswith(p) for p in DROP_KEYS))


def run(stream: list[tuple[str, bytes]], loops: int, garbage: float, seed: int) -> dict:
    from sts_monitor.io.node_params import com_estimator, load_params, monitor_config
    from sts_monitor.io.profile import load_profile
    from sts_monitor.messages.cdr import encode_balance_state, encode_com_state
    from sts_monitor.messages.conversions import split_ns
    from sts_monitor.core.live.monitor import BalanceMonitor
    from sts_monitor.ros_support.receive import com_to_judgement, markers_to_com, markers_to_toe, wrench_to_monitor

    params, com_params = load_params()
    prof = load_profile(REPO / "config" / "demo_profile" / "S01.npz")
    monitor = BalanceMonitor(prof, "N", monitor_config(params))
    est = com_estimator(com_params, prof.sex)
    frame = str(com_params.get("frame_id", "world"))
    com_counters: Counter[str] = Counter()
    rng = random.Random(seed)
    bad = Garbage(rng) if garbage > 0 else None
    lat_good: list[float] = []
    lat_bad: list[float] = []
    levels = Counter()
    crashes = ok_on_garbage = uncounted = n_good = n_bad = 0
    per_class: Counter[str] = Counter()
    first, last = stamp_of(stream[0][1]), max(stamp_of(d) for _, d in stream)
    period = last - first + 2 * NS
    rss0 = rss_kb()
    t_start = time.perf_counter()
    carry = 0.0
    last_markers = stream[0][1]
    for loop in range(loops):
        shift = loop * period
        for topic, data in stream:
            data = restamp(data, stamp_of(data) + shift) if shift else data
            t0 = time.perf_counter_ns()
            if topic == "/sts/markers":
                last_markers = data
                n_good += 1
                markers_to_toe(monitor, data)
                c = markers_to_com(est, data, frame, com_counters)
                if c is not None:
                    sec, nsec = split_ns(c.stamp_ns)
                    out, fr = com_to_judgement(monitor, encode_com_state(sec, nsec, c.frame_id, c.position, c.velocity,
                                                                         c.acceleration, c.valid, 0, c.filter_lag,
                                                                         c.subject))
                    if out.state is not None:
                        s2, n2 = split_ns(out.state.stamp_ns)
                        encode_balance_state(out.state, s2, n2, fr, 0.0)
                        levels[int(out.state.risk_level)] += 1
                lat_good.append((time.perf_counter_ns() - t0) * 1e-9)
            else:
                wrench_to_monitor(monitor, data, "cable" if topic == "/sts/cable_force" else "seat")
            if bad is None:
                continue
            carry += garbage
            while carry >= 1.0:
                carry -= 1.0
                clock = monitor.guard.timeline.clock_ns or stamp_of(data)
                k, target, g = bad.draw(clock, last_markers)
                per_class[k] += 1
                n_bad += 1
                before = drops(monitor.counters) + drops(com_counters)
                t1 = time.perf_counter_ns()
                try:
                    if target == "com":
                        out, _ = com_to_judgement(monitor, g)
                        if out.state is not None and out.state.risk_level == 0:
                            ok_on_garbage += 1
                    elif target == "markers":
                        markers_to_toe(monitor, g)
                        markers_to_com(est, g, frame, com_counters)
                    else:
                        wrench_to_monitor(monitor, g, target)
                except Exception:
                    crashes += 1
                lat_bad.append((time.perf_counter_ns() - t1) * 1e-9)
                if drops(monitor.counters) + drops(com_counters) == before:
                    uncounted += 1
    wall = time.perf_counter() - t_start
    g = np.asarray(lat_good) * 1e6
    b = np.asarray(lat_bad) * 1e6 if lat_bad else np.zeros(1)
    judged = sum(levels.values())
    return {"good_markersets": n_good, "bad_messages": n_bad, "wall_s": round(wall, 2),
            "good_per_s": round(n_good / wall, 1),
            "good_latency_us": {"p50": round(float(np.percentile(g, 50)), 1), "p99": round(float(np.percentile(g, 99)), 1),
                                "max": round(float(g.max()), 1)},
            "bad_latency_us": {"p99": round(float(np.percentile(b, 99)), 1), "max": round(float(b.max()), 1)},
            "unknown_share": round(levels[3] / max(1, judged), 4), "levels": {str(k): v for k, v in sorted(levels.items())},
            "crashes": crashes, "ok_on_garbage": ok_on_garbage, "uncounted": uncounted,
            "rss_kb": {"start": rss0, "end": rss_kb()}, "bad_by_class": dict(sorted(per_class.items())),
            "monitor_counters": {k: v for k, v in sorted(monitor.counters.items()) if any(k.startswith(p) for p in DROP_KEYS)},
            "com_counters": {k: v for k, v in sorted(com_counters.items()) if any(k.startswith(p) for p in DROP_KEYS)}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--loops", type=int, default=1, help="times the demo bag is played, as one stream")
    ap.add_argument("--garbage", type=float, default=0.1, help="bad messages per good message in the soak")
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--bag", type=Path, default=REPO / "bags" / "demo_session")
    a = ap.parse_args()
    stream = load_stream(a.bag)
    base = run(stream, a.loops, 0.0, a.seed)
    soak = run(stream, a.loops, a.garbage, a.seed)
    base2 = run(stream, a.loops, 0.0, a.seed)  # the baseline again: the machine drifts (ratios hold)
    load = os.getloadavg()[0]
    print(f"stream: {a.bag} x{a.loops} ({base['good_markersets']} MarkerSets); load average {load:.1f} on {os.cpu_count()} cores")
    for name, r in (("baseline", base), (f"soak ({a.garbage:g} bad per good)", soak), ("baseline again", base2)):
        print(f"{name:28s} {r['good_per_s']:9.0f} good/s  latency p50 {r['good_latency_us']['p50']:7.1f} us  "
              f"p99 {r['good_latency_us']['p99']:7.1f} us  UNKNOWN {100 * r['unknown_share']:5.1f} %  "
              f"RSS {r['rss_kb']['start']} -> {r['rss_kb']['end']} kB")
    print(f"soak: {soak['bad_messages']} bad messages, crashes {soak['crashes']}, OK on garbage {soak['ok_on_garbage']}, "
          f"uncounted {soak['uncounted']}, bad-message p99 {soak['bad_latency_us']['p99']:.1f} us")
    print(json.dumps({"loops": a.loops, "garbage_per_good": a.garbage, "seed": a.seed, "load_average": round(load, 2),
                      "throughput_ratio": round(soak["good_per_s"] / (0.5 * (base["good_per_s"] + base2["good_per_s"])), 3),
                      "baseline": base, "soak": soak, "baseline_again": base2}))


if __name__ == "__main__":
    main()
