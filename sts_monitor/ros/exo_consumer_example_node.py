"""exo_consumer_example: how a wearable robot's controller should use /sts/balance_state and /sts/alert.

An example for integrators (docs/exoskeleton_contract.md), not a controller. It chooses an
assistance *mode* per balance sample and publishes it as JSON on ``/sts/exo/mode``
(std_msgs/String), so the policy can be watched and recorded:

* ``transparent`` — risk OK: nominal assistance;
* ``brace`` — CAUTION: raise joint impedance, pre-load the side of the predicted failure;
* ``resist_forward`` — DANGER with a predicted STEP: add plantarflexion / hip-extension moment to
  brake the forward CoM motion (support at the ball of the foot; lead time says how soon);
* ``assist_rise`` — DANGER with a predicted SIT: add knee/hip extension to carry the CoM up and
  forward over the feet;
* ``safe_hold`` — no judgement: risk UNKNOWN, *or no BalanceState for ``watchdog_s``* (the topic
  is best effort; a silent monitor must never look like OK).

``/sts/alert`` (reliable, transient local) is used for what it is good at: a controller that
starts late gets the latest level at once, and a level change arrives even if best-effort states
are dropped. The per-sample stream then refines it.

It also measures what an integrator cares about: sample stamp → receipt here (end-to-end, with
the monitor's own ``processing_latency`` inside it), and the gaps of the state stream; a JSON
summary is written to ``stats_file`` (if set) every second and at shutdown. The figures cover the
last ``WINDOW`` (8192) samples of each kind and the last 1000 alerts (bounded memory and a stats
time that does not grow with the run: issue 13, item 11); ``total`` counts since the start. A
callback that fails is counted (``callback_errors`` in the stats), never ends the node.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections import Counter, deque
from dataclasses import dataclass

import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from sts_monitor_msgs.msg import BalanceState, RiskAlert
from sts_monitor.ros_support.callback_guard import CallbackGuard
from sts_monitor.ros_support.node_common import refuse_unknown_parameters, run_node
from sts_monitor.core.vocabulary import Topic, relative

STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
WINDOW = 8192  # latency and gap samples kept for the stats (the most recent)
ALERT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                       history=HistoryPolicy.KEEP_LAST)


@dataclass(frozen=True)
class ExoDecision:
    """Mode and a 0..1 urgency (1 = the predicted failure is imminent)."""

    mode: str
    urgency: float
    why: str


def decide(level: int, failure: int, lead_time: float, margin: float, data_age: float, watchdog: float) -> ExoDecision:
    """The example policy (module docstring). Pure; every input straight from the contract."""
    if not math.isfinite(data_age) or data_age > watchdog:
        return ExoDecision("safe_hold", 1.0, f"no balance state for {data_age:.3f} s")
    if level == BalanceState.RISK_UNKNOWN or level not in (0, 1, 2):
        return ExoDecision("safe_hold", 1.0, "monitor cannot judge (UNKNOWN)")
    if level == BalanceState.RISK_OK:
        return ExoDecision("transparent", 0.0, "inside the basin")
    urgency = 1.0 if not math.isfinite(lead_time) else float(np.clip(1.0 - lead_time / 0.5, 0.1, 1.0))
    if level == BalanceState.RISK_CAUTION:
        side = {BalanceState.FAILURE_STEP: "forward", BalanceState.FAILURE_SIT: "backward"}.get(failure, "either")
        return ExoDecision("brace", 0.5 * urgency, f"margin {margin:.2f}, {side} side")
    if failure == BalanceState.FAILURE_STEP:
        return ExoDecision("resist_forward", urgency, f"step predicted, lead {lead_time:.2f} s")
    if failure == BalanceState.FAILURE_SIT:
        return ExoDecision("assist_rise", urgency, f"sit predicted, lead {lead_time:.2f} s")
    return ExoDecision("brace", 1.0, "danger without a predicted direction")


class ExoConsumer(Node):
    """Subscribes to the contract topics, applies :func:`decide`, reports latency."""

    def __init__(self) -> None:
        super().__init__("exo_consumer_example")
        self.declare_parameter("watchdog_s", 0.05)
        self.declare_parameter("stats_file", "")
        self.watchdog = float(self.get_parameter("watchdog_s").value)
        self.stats_file = str(self.get_parameter("stats_file").value)
        self.last: BalanceState | None = None
        self.last_rx = -math.inf
        self.alert_level = BalanceState.RISK_UNKNOWN
        self.mode = ""
        self.e2e: deque[float] = deque(maxlen=WINDOW)
        self.proc: deque[float] = deque(maxlen=WINDOW)
        self.gaps: deque[float] = deque(maxlen=WINDOW)
        self.alerts: deque[dict] = deque(maxlen=1000)
        self.alert_e2e: deque[float] = deque(maxlen=WINDOW)
        self.totals: Counter[str] = Counter()
        self.modes: dict[str, int] = {}
        self.guard = CallbackGuard(self, self.totals)
        g = self.guard.wrap
        self.pub = self.create_publisher(String, relative(Topic.EXO_MODE), 10)
        self.create_subscription(BalanceState, relative(Topic.BALANCE_STATE), g(self.on_state), STATE_QOS)
        self.create_subscription(RiskAlert, relative(Topic.ALERT), g(self.on_alert), ALERT_QOS)
        self.create_timer(self.watchdog / 2, g(self.on_watchdog))
        self.create_timer(1.0, g(self.write_stats))
        refuse_unknown_parameters(self)

    def on_state(self, msg: BalanceState) -> None:
        now = time.time()
        mono = time.monotonic()
        self.totals["states"] += 1
        if self.last is not None:
            self.gaps.append(mono - self.last_rx)
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.e2e.append(now - stamp)
        if math.isfinite(msg.processing_latency):
            self.proc.append(float(msg.processing_latency))
        self.last, self.last_rx = msg, mono
        self._apply(decide(msg.risk_level, msg.predicted_failure, msg.lead_time, msg.basin_margin, 0.0, self.watchdog))

    def on_alert(self, msg: RiskAlert) -> None:
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.alert_e2e.append(time.time() - stamp)
        self.totals["alerts"] += 1
        self.alert_level = msg.level
        self.alerts.append({"level": int(msg.level), "previous": int(msg.previous_level),
                            "failure": int(msg.predicted_failure), "percent_sts": float(msg.percent_sts),
                            "trial_id": msg.trial_id, "reason": msg.reason})
        # an alert can come before (or instead of) the dropped state sample that caused it
        if msg.level == RiskAlert.RISK_DANGER:
            self._apply(decide(msg.level, msg.predicted_failure, msg.lead_time, msg.margin, 0.0, self.watchdog))

    def on_watchdog(self) -> None:
        age = time.monotonic() - self.last_rx
        if age > self.watchdog:
            self._apply(decide(BalanceState.RISK_UNKNOWN, 0, math.nan, math.nan, age, self.watchdog))

    def _apply(self, d: ExoDecision) -> None:
        self.modes[d.mode] = self.modes.get(d.mode, 0) + 1
        if d.mode != self.mode:
            self.mode = d.mode
            self.get_logger().info(f"mode -> {d.mode} ({d.why})")
        self.pub.publish(String(data=json.dumps({"mode": d.mode, "urgency": round(d.urgency, 3), "why": d.why})))

    def stats(self) -> dict:
        def q(x: deque[float]) -> dict:
            if not x:
                return {"n": 0}
            a = np.asarray(x) * 1e3
            return {"n": int(a.size), "p50_ms": float(np.median(a)), "p99_ms": float(np.percentile(a, 99)),
                    "max_ms": float(a.max())}

        return {"state_end_to_end": q(self.e2e), "monitor_processing": q(self.proc), "state_gaps": q(self.gaps),
                "alert_end_to_end": q(self.alert_e2e), "alerts": self.totals["alerts"], "mode_samples": self.modes,
                "total": dict(self.totals)}

    def on_shutdown(self) -> None:
        """Called by :func:`run_node` before the node is destroyed."""
        self.write_stats()

    def write_stats(self) -> None:
        if self.stats_file:
            with open(self.stats_file + ".tmp", "w") as fh:
                json.dump(self.stats(), fh)
            import os

            os.replace(self.stats_file + ".tmp", self.stats_file)


def main(args: list[str] | None = None) -> int:
    """Run the node (``python -m sts_monitor.ros.exo_consumer_example_node --ros-args ...``)."""
    return run_node(ExoConsumer, args)


if __name__ == "__main__":
    sys.exit(main())
