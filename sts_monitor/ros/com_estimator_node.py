"""com_estimator: /sts/markers (MarkerSet) → /sts/com (ComState), causal, with a stated lag.

The science is :class:`sts_monitor.core.body.online_com.OnlineComEstimator`; this node converts
messages (REP-103 → core), publishes, and reports on /diagnostics (rates, drops, latency). Bad
frames (wrong frame id, mismatched arrays, NaN, occluded markers beyond the gap limit) are never
fatal: they produce ``valid = false`` (so the monitor says UNKNOWN) and are counted. Duplicate and
out-of-order stamps are dropped and counted; a stamp more than ``restart_jump_s`` off the stream's
clock is dropped, and five in a row behind it (a bag restarted) restart the filter
(:mod:`sts_monitor.core.stamps`). Bytes that are no MarkerSet or beyond the caps are dropped and
counted (``undecodable``, ``rejected``); no callback ends the node.

Run: ``python -m sts_monitor.ros.com_estimator_node --ros-args --params-file config/com_estimator.yaml``.
"""

from __future__ import annotations

import os
import sys

# One BLAS/OpenMP thread, set before numpy is first imported: the per-sample maths is a few tiny
# matrix-vector products, and BLAS worker threads spin-waiting beside the DDS threads on a small
# machine cost more than they give (issue 3 note). An explicit setting in the environment wins.
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
from collections import Counter

from rclpy.node import Node

from sts_monitor.messages.cdr import encode_com_state
from sts_monitor.messages.conversions import split_ns
from sts_monitor.io.node_params import COM_PARAMS, RENAMED, com_estimator
from sts_monitor.ros_support.callback_guard import CallbackGuard
from sts_monitor.ros_support.diagnostics_thread import EXECUTOR_STALL_S, DiagnosticsThread, snapshot
from sts_monitor.ros_support.receive import markers_to_com
from sts_monitor.ros_support.node_common import (refuse_unknown_parameters, DIAG_QOS, lost_callbacks, LatencyStats, declare, diag_status, now_ns, publish_diagnostics,
                                         qos, run_node)
from sts_monitor_msgs.msg import ComState, MarkerSet
from sts_monitor.core.vocabulary import Topic, relative
from diagnostic_msgs.msg import DiagnosticArray


class ComEstimatorNode(Node):
    """Parameters, topics and diagnostics around the online CoM estimator."""

    def __init__(self) -> None:
        super().__init__("com_estimator")
        p = {name: declare(self, name, d, desc, lo, hi) for name, (d, desc, lo, hi) in COM_PARAMS.items()}
        refuse_unknown_parameters(self, RENAMED)  # before anything slow (the profile) is loaded
        self.params = p
        sex = None
        if p["profile"]:
            from sts_monitor.io.profile import load_profile

            sex = load_profile(p["profile"]).sex
        self.est = com_estimator(p, sex)
        self.segments = self.est.model
        self.rate_hz = p["rate_hz"]
        self.frame_id = p["frame_id"]
        in_rel, in_depth = p["input_reliability"], p["input_depth"]
        out_rel, out_depth = p["output_reliability"], p["output_depth"]
        period = p["diagnostics_period"]
        self.counters: Counter[str] = Counter()
        self.guard = CallbackGuard(self, self.counters)  # no callback ends the node
        self.latency = LatencyStats()
        self._period_count = 0
        self._last_diag_ns = now_ns()
        self.pub = self.create_publisher(ComState, relative(Topic.COM), qos(out_rel, out_depth))
        self.pub_diag = self.create_publisher(DiagnosticArray, relative(Topic.DIAGNOSTICS), DIAG_QOS)
        self.create_subscription(MarkerSet, relative(Topic.MARKERS), self.guard.wrap(self.on_markers), qos(in_rel, in_depth),
                                 raw=True,
                                 event_callbacks=lost_callbacks(self.counters))
        # /diagnostics from a thread of their own: no callback or backlog delays them (issue 13)
        self.diag = DiagnosticsThread(period, self.on_diagnostics, lambda exc: self.guard.failed("on_diagnostics", exc),
                                      name="com_estimator_diag")
        self.diag.watch_executor(self, self.guard.wrap)
        self.diag.start()
        self.get_logger().info(f"com_estimator: {self.est.segment_table_name}, {self.rate_hz:g} Hz, lag {self.est.lag * 1e3:.1f} ms")

    def on_markers(self, data: bytes) -> None:
        t_in = now_ns()
        self.counters["received"] += 1
        self._period_count += 1
        c = markers_to_com(self.est, data, self.frame_id, self.counters)  # ros_support/receive.py
        if c is None:
            return
        sec, nsec = split_ns(c.stamp_ns)
        self.pub.publish(encode_com_state(sec, nsec, c.frame_id, c.position, c.velocity, c.acceleration, c.valid,
                                          ComState.SOURCE_MARKERS, c.filter_lag, c.subject))
        self.counters["published"] += 1
        self.latency.add((now_ns() - t_in) * 1e-9)

    def on_diagnostics(self) -> None:
        t = now_ns()
        rate = self._period_count / max(1e-9, (t - self._last_diag_ns) * 1e-9)
        self._period_count, self._last_diag_ns = 0, t
        p50, p99, pmax = self.latency.percentiles()
        c = Counter(snapshot(self.counters))  # the executor thread writes them meanwhile
        bad = c["wrong_frame"] + c["dropped_stamp"] + c["dropped_data"] + c["malformed"] + c["undecodable"] \
            + c["rejected"] + c["callback_errors"]
        values = {"rate_hz": rate, "latency_p50_ms": p50 * 1e3, "latency_p99_ms": p99 * 1e3,
                  "latency_max_ms": pmax * 1e3, "filter_lag_ms": self.est.lag * 1e3, "segment_table": self.est.segment_table_name,
                  "last_error": self.guard.last_error or "(none)"}
        values.update({k: int(v) for k, v in sorted(c.items())})
        values["missing_frames"] = int(self.est.missing_frames)
        bad += c["dds_lost"] + self.est.missing_frames
        values["measured_frame_rate_hz"] = self.est.measured_rate_hz
        lag = self.diag.executor_lag_s()
        values["executor_lag_s"] = round(lag, 3)
        level = 1 if bad or self.est.rate_mismatch else 0
        msg = "ok" if not bad else f"{bad} bad frames so far (see counters)"
        if lag > EXECUTOR_STALL_S:
            level, msg = 2, f"executor stalled: no callback for {lag:.1f} s; " + msg
        if self.est.rate_mismatch:
            msg = (f"frames arrive at {self.est.measured_rate_hz:.0f} Hz but rate_hz is {self.est.rate_hz:g}: "
                   "set rate_hz to the capture rate; " + msg)
        publish_diagnostics(self, self.pub_diag, [diag_status("sts_monitor/com_estimator", "com_estimator", level, msg, values)])


    def destroy_node(self) -> None:
        self.diag.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console entry point ``com_estimator``."""
    return run_node(ComEstimatorNode, args, executor="events")


if __name__ == "__main__":
    sys.exit(main())
