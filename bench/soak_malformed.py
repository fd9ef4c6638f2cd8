"""Soak of the nodes' receive paths with malformed messages mixed into a real stream (issue 13, soak).

The demo session bag (bags/demo_session: /sts/markers, /sts/cable_force, /sts/seat_force, raw CDR)
is looped ``--loops`` times as one continuing stream (each loop's stamps shifted past the last by
2 s, a pause the monitor sees as such), and pushed through exactly what com_estimator and
balance_monitor do with the bytes they take from DDS (:mod:`sts_monitor.ros_support.receive`:
the fast codec, rclpy's fallback decoder, the caps, :mod:`sts_monitor.messages.pipeline`, the
monitor core; the BalanceState is encoded as the node does). No DDS: this measures the code, not
the middleware, and is reproducible on a loaded machine.

Three runs in the same process: the **baseline** (the stream alone, ``--baseline-loops``), the
**soak** (``--garbage`` bad messages per stream message, drawn at random from these classes, each on
the topic it attacks): random bytes on /sts/com, /sts/markers, /sts/cable_force, /sts/seat_force
(no header, a little- or a big-endian CDR header); ComStates stamped 100 s ahead, 50 s back,
sec=2^31-1/nanosec=2^32-1, with filter_lag 1e300, a velocity of 1e308, NaN/inf values; a
10^5-marker MarkerSet; MarkerSets and forces whose stamp is no time; cable and seat forces of
10^6 N; then the baseline again (the throughput ratio is taken against the mean of the two
baselines: the machine's load drifts). The bad messages are serialised once and restamped, so the
bench's own cost stays small.

While each run goes, balance_monitor's /diagnostics status is built and serialised on schedule by
the node's own diagnostics thread
(:class:`sts_monitor.ros_support.diagnostics_thread.DiagnosticsThread`, ``--diagnostics-period``)
beside the receive path, as in the node: its longest gap between two statuses is reported (the
GIL and the scheduler included, DDS not), with the CPU time the process got during that gap (a
gap with almost none is the operating system starving the process, which no design inside it can
help) and the number of gaps over 0.6 s.

Reported per run: good MarkerSets per second through both nodes' paths (garbage handling included
in the soak's time), latency of a good MarkerSet from bytes in to BalanceState bytes out (p50, p99,
max) and of a bad message (p50, p99, max), the share of good samples judged UNKNOWN (the price of
the doubts), RSS at the start, after the first loop, at the end and per loop (latency records are
preallocated: the growth after the first loop is the code's); for the soak: exceptions that
escaped a receive function (crashes: a node would have counted them in its callback guard),
garbage ComStates judged OK, bad messages that moved no drop counter (uncounted), and the counters.
Progress, one line per loop, goes to stderr. Not measured here: DDS (see
test/ros/test_adversarial_dds.py for the same attacks over DDS).

Usage: ``.venv/bin/python bench/soak_malformed.py [--loops 1] [--baseline-loops N] [--baseline-messages N]
[--garbage 0.1] [--minutes M] [--min-bad N] [--seed 13]``: the soak loops at least ``--loops`` times
and on until ``--minutes`` of wall time have passed and ``--min-bad`` bad messages were sent. The
issue's soak (>= 30 min, >= 10^6 malformed messages) on this shared machine:
``nice -n 10 .venv/bin/python bench/soak_malformed.py --loops 1 --baseline-messages 3000 --garbage 8
--minutes 30 --min-bad 1000000`` (how many minutes of bag data that covers depends on the CPU the
process gets: it is printed; 27 loops are 32 min of data).
The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import gc
import itertools
import math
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
    """Bad messages of every class, each with the topic it goes to. The messages are serialised once
    (templates) and restamped per draw, so that the bench's own cost stays small beside what it
    measures."""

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
        self.com_ok = self._com(0, 0)
        self.com_overflow = self._com(2 ** 31 - 1, 2 ** 32 - 1)
        self.com_lag = self._com(0, 0, lag=1e300)
        self.com_v = self._com(0, 0, v=1e308)
        self.com_nan = self._com(0, 0, lag=float("nan"), v=float("inf"), x=float("nan"))
        self.cable_1e6 = self._wrench(0, 1e6)
        self.seat_1e9 = self._wrench(0, -1e9)
        self.cable_ok = self._wrench(0, 19.6)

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

    def _wrench(self, ns: int, f: float) -> bytes:
        w = self._Wrench()
        w.header.stamp.sec, w.header.stamp.nanosec = ns // NS, ns % NS
        w.header.frame_id = "world"
        w.wrench.force.x = w.wrench.force.z = f
        return self._ser(w)

    def draw(self, clock_ns: int, markers: bytes) -> tuple[str, str, bytes]:
        """(class, topic, bytes) of one bad message near the stream clock ``clock_ns``."""
        k = self.rng.choice(self.classes)
        half = clock_ns + 1_000_000
        if k.startswith("bytes_"):
            return k, k[6:], self._bytes()
        if k == "com_future":
            return k, "com", restamp(self.com_ok, clock_ns + 100 * NS)
        if k == "com_back":
            return k, "com", restamp(self.com_ok, max(0, clock_ns - 50 * NS))
        if k == "com_overflow":
            return k, "com", self.com_overflow
        if k == "com_lag_1e300":
            return k, "com", restamp(self.com_lag, half)
        if k == "com_v_1e308":
            return k, "com", restamp(self.com_v, half)
        if k == "com_nan":
            return k, "com", restamp(self.com_nan, half)
        if k == "markers_100k":
            return k, "markers", self.big_markers
        if k == "markers_bad_stamp":
            return k, "markers", markers[:8] + struct.pack("<I", 2 ** 32 - 1) + markers[12:]
        if k == "cable_bad_stamp":
            return k, "cable", self.cable_ok[:4] + struct.pack("<iI", half // NS, 2 ** 32 - 1) + self.cable_ok[12:]
        if k == "cable_1e6":
            return k, "cable", restamp(self.cable_1e6, half)
        return k, "seat", restamp(self.seat_1e9, half)


class DropTotal:
    """The sum of a counter dict's drop counters (:data:`DROP_KEYS`), with the key list cached until a
    new key appears (the bench asks before and after every bad message)."""

    def __init__(self, *counters: Counter[str]) -> None:
        self._counters = counters
        self._sizes: tuple[int, ...] = ()
        self._keys: list[tuple[Counter[str], str]] = []

    def __call__(self) -> int:
        sizes = tuple(len(c) for c in self._counters)
        if sizes != self._sizes:
            self._sizes = sizes
            self._keys = [(c, k) for c in self._counters for k in list(c) if k.startswith(DROP_KEYS)]
        return sum(c[k] for c, k in self._keys)


class LogHistogram:
    """Latencies in log-spaced bins (1 us .. 100 s, 200 per decade: percentiles to ~1.2 %) and the exact
    maximum: constant memory however long the soak runs, so the RSS shows the code's, not the bench's."""

    PER_DECADE = 200

    def __init__(self) -> None:
        self.counts = np.zeros(8 * self.PER_DECADE + 1, dtype=np.int64)
        self.n = 0
        self.max = float("nan")

    def add(self, seconds: float) -> None:
        i = int(math.log10(max(seconds, 1e-6) * 1e6) * self.PER_DECADE)
        self.counts[min(i, len(self.counts) - 1)] += 1
        self.n += 1
        if not seconds <= self.max:
            self.max = seconds

    def summary_us(self) -> dict[str, float]:
        if not self.n:
            return {"p50": float("nan"), "p99": float("nan"), "max": float("nan")}
        cum = np.cumsum(self.counts)
        out = {}
        for name, q in (("p50", 0.5), ("p99", 0.99)):
            i = int(np.searchsorted(cum, q * self.n))
            out[name] = round(10 ** ((i + 0.5) / self.PER_DECADE), 1)  # bin centre [us]
        out["max"] = round(self.max * 1e6, 1)
        return out


def run(stream: list[tuple[str, bytes]], loops: int, garbage: float, seed: int, diag_period: float,
        label: str = "", minutes: float = 0.0, min_bad: int = 0) -> dict:
    """The stream at least ``loops`` times, and on until ``minutes`` of wall time have passed and
    ``min_bad`` bad messages were sent, with ``garbage`` bad messages per stream message mixed in, while
    balance_monitor's /diagnostics status is built and serialised every ``diag_period`` by the node's
    own thread class (:class:`sts_monitor.ros_support.diagnostics_thread.DiagnosticsThread`; no DDS)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import serialize_message

    from sts_monitor.io.node_params import com_estimator, load_params, monitor_config
    from sts_monitor.io.profile import load_profile
    from sts_monitor.messages.cdr import encode_balance_state, encode_com_state
    from sts_monitor.messages.conversions import split_ns
    from sts_monitor.core.live.monitor import BalanceMonitor
    from sts_monitor.ros_support.balance_diagnostics import balance_monitor_status
    from sts_monitor.ros_support.diagnostics_thread import DiagnosticsThread
    from sts_monitor.ros_support.node_common import LatencyStats
    from sts_monitor.ros_support.receive import com_to_judgement, markers_to_com, markers_to_toe, wrench_to_monitor

    params, com_params = load_params()
    prof = load_profile(REPO / "config" / "demo_profile" / "S01.npz")
    monitor = BalanceMonitor(prof, "N", monitor_config(params))
    est = com_estimator(com_params, prof.sex)
    frame = str(com_params.get("frame_id", "world"))
    com_counters: Counter[str] = Counter()
    rng = random.Random(seed)
    bad = Garbage(rng) if garbage > 0 else None
    lat_good, lat_bad = LogHistogram(), LogHistogram()
    levels: Counter[int] = Counter()
    crashes = ok_on_garbage = uncounted = n_good = n_bad = 0
    per_class: Counter[str] = Counter()
    first, last = stamp_of(stream[0][1]), max(stamp_of(d) for _, d in stream)
    period = last - first + 2 * NS
    latency = LatencyStats()
    drop_total = DropTotal(monitor.counters, com_counters)
    diag = DiagnosticsThread(diag_period, lambda: serialize_message(DiagnosticArray(status=[balance_monitor_status(
        monitor, latency, 0.0, "config/demo_profile/S01.npz", "soak", "", "active", diag.executor_lag_s())])),
        name="soak-diagnostics")
    gc.collect()
    gc.freeze()  # as run_node does once a node is built: the per-message path does not rescan the profile
    rss0 = rss_kb()
    cpu0 = time.process_time()
    next_note = time.perf_counter() + 60.0
    rss_loops: list[int] = []
    t_start = time.perf_counter()
    carry = 0.0
    done_fraction = 1.0
    last_markers = stream[0][1]
    diag.start()
    def done() -> bool:
        return time.perf_counter() - t_start >= 60 * minutes and n_bad >= min_bad

    for loop in itertools.count():
        if loop >= loops and done():
            break
        shift = loop * period
        for i_msg, (topic, data) in enumerate(stream):
            if i_msg % 1000 == 0 and i_msg:
                if loop >= loops and done():
                    done_fraction = i_msg / len(stream)  # the goals are met in the middle of a loop: stop there
                    break
                if time.perf_counter() >= next_note:
                    next_note = time.perf_counter() + 60.0
                    print(f"[{label}] loop {loop + 1}, message {i_msg}: {time.perf_counter() - t_start:7.1f} s wall, "
                          f"{n_good} good, {n_bad} bad, crashes {crashes}, OK on garbage {ok_on_garbage}, "
                          f"uncounted {uncounted}, RSS {rss_kb()} kB, longest diagnostics gap {diag.longest_gap_s:.3f} s",
                          file=sys.stderr, flush=True)
            data = restamp(data, stamp_of(data) + shift) if shift else data
            t0 = time.perf_counter_ns()
            if topic == "/sts/markers":
                last_markers = data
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
                dt = (time.perf_counter_ns() - t0) * 1e-9
                lat_good.add(dt)
                latency.add(dt)
                n_good += 1
            else:
                wrench_to_monitor(monitor, data, "cable" if topic == "/sts/cable_force" else "seat")
            diag.executor_alive()
            if bad is None:
                continue
            carry += garbage
            while carry >= 1.0:
                carry -= 1.0
                clock = monitor.guard.timeline.clock_ns or stamp_of(data)
                k, target, g = bad.draw(clock, last_markers)
                per_class[k] += 1
                before = drop_total()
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
                lat_bad.add((time.perf_counter_ns() - t1) * 1e-9)
                n_bad += 1
                if drop_total() == before:
                    uncounted += 1
        rss_loops.append(rss_kb())
        el = time.perf_counter() - t_start
        print(f"[{label}] loop {loop + 1}: {el:7.1f} s wall, {n_good} good ({n_good / el:.0f}/s), {n_bad} bad, "
              f"crashes {crashes}, OK on garbage {ok_on_garbage}, uncounted {uncounted}, RSS {rss_loops[-1]} kB, "
              f"longest diagnostics gap {diag.longest_gap_s:.3f} s (process CPU in it {diag.longest_gap_cpu_s:.3f} s), "
              f"gaps > 0.6 s {diag.gaps_over_0_6_s}, load {os.getloadavg()[0]:.1f}",
              file=sys.stderr, flush=True)
    wall = time.perf_counter() - t_start
    cpu = time.process_time() - cpu0
    diag.stop()
    judged = sum(levels.values())
    growth = rss_loops[-1] - rss_loops[0] if rss_loops else 0
    return {"good_markersets": n_good, "bad_messages": n_bad, "wall_s": round(wall, 2), "cpu_s": round(cpu, 2),
            "good_per_s": round(n_good / wall, 1), "bad_per_s": round(n_bad / wall, 1),
            "loops": round(len(rss_loops) - 1 + done_fraction, 3) if rss_loops else 0,
            "data_minutes": round((len(rss_loops) - 1 + done_fraction) * period / NS / 60, 2) if rss_loops else 0.0,
            "good_latency_us": lat_good.summary_us(), "bad_latency_us": lat_bad.summary_us(),
            "unknown_share": round(levels[3] / max(1, judged), 4), "levels": {str(k): v for k, v in sorted(levels.items())},
            "crashes": crashes, "ok_on_garbage": ok_on_garbage, "uncounted": uncounted,
            "rss_kb": {"start": rss0, "after_first_loop": rss_loops[0] if rss_loops else rss0, "end": rss_kb(),
                       "growth_after_first_loop": growth, "per_loop": rss_loops},
            "diagnostics": {"period_s": diag_period, "published": diag.published, "errors": diag.errors,
                            "longest_gap_s": round(diag.longest_gap_s, 4),
                            "cpu_s_in_longest_gap": round(diag.longest_gap_cpu_s, 4),
                            "gaps_over_0_6_s": diag.gaps_over_0_6_s},
            "bad_by_class": dict(sorted(per_class.items())),
            "monitor_counters": {k: v for k, v in sorted(monitor.counters.items()) if any(k.startswith(p) for p in DROP_KEYS)},
            "com_counters": {k: v for k, v in sorted(com_counters.items()) if any(k.startswith(p) for p in DROP_KEYS)}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--loops", type=int, default=1, help="times the demo bag is played, as one stream, in the soak")
    ap.add_argument("--baseline-loops", type=int, default=None, help="loops of each baseline run (default: --loops)")
    ap.add_argument("--baseline-messages", type=int, default=0,
                    help="baselines on only the first N stream messages (0: all; a short baseline on a loaded machine)")
    ap.add_argument("--garbage", type=float, default=0.1, help="bad messages per stream message in the soak")
    ap.add_argument("--minutes", type=float, default=0.0, help="the soak goes on looping until this much wall time")
    ap.add_argument("--min-bad", type=int, default=0, help="... and until this many bad messages were sent")
    ap.add_argument("--diagnostics-period", type=float, default=0.25,
                    help="period of the diagnostics thread [s] (config/balance_monitor.yaml's)")
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--bag", type=Path, default=REPO / "bags" / "demo_session")
    a = ap.parse_args()
    stream = load_stream(a.bag)
    nb = max(1, a.loops) if a.baseline_loops is None else max(1, a.baseline_loops)  # a baseline is always run
    bstream = stream[:a.baseline_messages] if a.baseline_messages > 0 else stream
    base = run(bstream, nb, 0.0, a.seed, a.diagnostics_period, "baseline")
    soak = run(stream, a.loops, a.garbage, a.seed, a.diagnostics_period, "soak", a.minutes, a.min_bad)
    base2 = run(bstream, nb, 0.0, a.seed, a.diagnostics_period, "baseline again")  # the machine drifts
    load = os.getloadavg()[0]
    print(f"stream: {a.bag} x{soak['loops']} in the soak ({soak['data_minutes']:.1f} min of data, "
          f"{soak['good_markersets']} MarkerSets, {soak['wall_s'] / 60:.1f} min wall), "
          f"baselines x{nb} of {len(bstream)} messages; load average {load:.1f} on {os.cpu_count()} cores")
    for name, r in (("baseline", base), (f"soak ({a.garbage:g} bad per msg)", soak), ("baseline again", base2)):
        print(f"{name:28s} {r['good_per_s']:9.0f} good/s  latency p50 {r['good_latency_us']['p50']:7.1f} us  "
              f"p99 {r['good_latency_us']['p99']:7.1f} us  UNKNOWN {100 * r['unknown_share']:5.1f} %  "
              f"RSS {r['rss_kb']['start']} -> {r['rss_kb']['after_first_loop']} -> {r['rss_kb']['end']} kB  "
              f"diagnostics gap max {r['diagnostics']['longest_gap_s']:.3f} s (CPU in it "
              f"{r['diagnostics']['cpu_s_in_longest_gap']:.3f} s, {r['diagnostics']['gaps_over_0_6_s']} > 0.6 s)  wall {r['wall_s']:.0f} s")
    print(f"soak: {soak['bad_messages']} bad messages ({soak['bad_per_s']:.0f}/s), crashes {soak['crashes']}, "
          f"OK on garbage {soak['ok_on_garbage']}, uncounted {soak['uncounted']}, bad-message latency "
          f"p50 {soak['bad_latency_us']['p50']:.1f} us p99 {soak['bad_latency_us']['p99']:.1f} us, RSS growth after "
          f"the first loop {soak['rss_kb']['growth_after_first_loop']} kB")
    print(json.dumps({"loops": a.loops, "baseline_loops": nb, "baseline_messages": len(bstream), "garbage_per_message": a.garbage, "seed": a.seed,
                      "minutes": a.minutes, "min_bad": a.min_bad, "load_average": round(load, 2),
                      "throughput_ratio": round(soak["good_per_s"] / max(1e-9, 0.5 * (base["good_per_s"] + base2["good_per_s"])), 3),
                      "baseline": base, "soak": soak, "baseline_again": base2}))


if __name__ == "__main__":
    main()
