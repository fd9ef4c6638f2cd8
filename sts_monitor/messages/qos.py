"""The QoS every sts_monitor topic is offered with, as plain data (no rclpy).

One table serves the nodes (:mod:`sts_monitor.ros_support.node_common` turns a :class:`QosSpec` into
an rclpy ``QoSProfile``) and the bag writer (:mod:`sts_monitor.io.bags` writes it into
``metadata.yaml`` as ``offered_qos_profiles``), so a bag written offline (replay, simulate, import)
tells ``ros2 bag play`` and our player the same QoS the live publishers offer. Without it rosbag2
plays every topic reliable and volatile, and a transient-local subscriber of ``/sts/alert`` (as
docs/exoskeleton_contract.md asks) is incompatible with it and receives nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

#: rmw's "infinite" duration (RMW_DURATION_INFINITE: 2^63 - 1 ns), as rosbag2 writes it.
INFINITE_NS = 2**63 - 1

Reliability = Literal["reliable", "best_effort"]
Durability = Literal["volatile", "transient_local"]
History = Literal["keep_last", "keep_all", "unknown"]

#: The spellings rosbag2 and rclpy use (lower case) -> the typed value (others are not definite).
RELIABILITIES: dict[str, Reliability] = {"reliable": "reliable", "best_effort": "best_effort"}
DURABILITIES: dict[str, Durability] = {"volatile": "volatile", "transient_local": "transient_local"}
HISTORIES: dict[str, History] = {"keep_last": "keep_last", "keep_all": "keep_all"}


@dataclass(frozen=True)
class QosSpec:
    """One publisher's QoS: the fields rosbag2 stores per offered profile (times in ns)."""

    reliability: Reliability
    durability: Durability = "volatile"
    depth: int = 10
    history: History = "keep_last"
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness_lease_ns: int = INFINITE_NS


#: Sensor data in (markers, forces): best effort, keep last 10.
SENSOR = QosSpec("best_effort", "volatile", 10)
#: ComState out of com_estimator (its ``output_reliability`` / ``output_depth`` defaults).
COM = QosSpec("reliable", "volatile", 50)
#: BalanceState: best effort, keep last (balance_monitor's ``state_*`` defaults).
STATE = QosSpec("best_effort", "volatile", 10)
#: RiskAlert: reliable and transient local, so a late subscriber gets the current level.
ALERT = QosSpec("reliable", "transient_local", 10)
#: TrialEvent and the other event streams: reliable, keep last 50.
EVENTS = QosSpec("reliable", "volatile", 50)
#: /diagnostics.
DIAGNOSTICS = QosSpec("reliable", "volatile", 10)
#: Commands to the rig and the e-stop.
COMMAND = QosSpec("reliable", "volatile", 10)

#: Topic (relative to the rig's namespace, without the leading '/') -> the QoS its publisher offers.
PUBLISHER_QOS: dict[str, QosSpec] = {
    "sts/markers": SENSOR,
    "sts/cable_force": SENSOR,
    "sts/seat_force": SENSOR,
    "sts/com": COM,
    "sts/balance_state": STATE,
    "sts/alert": ALERT,
    "sts/trial_events": EVENTS,
    "sts/ground_truth/trial_events": EVENTS,
    "sts/perturbation/cue": EVENTS,
    "sts/perturbation/command": COMMAND,
    "sts/estop": COMMAND,
    "diagnostics": DIAGNOSTICS,
}


def offered_qos(topic: str) -> QosSpec | None:
    """The QoS sts_monitor's publisher of ``topic`` offers (None for a topic it does not publish).

    ``topic`` may carry a namespace (``/rig1/sts/alert``): the part from ``sts/`` on is looked up.
    """
    name = topic.lstrip("/")
    if name in PUBLISHER_QOS:
        return PUBLISHER_QOS[name]
    i = name.find("sts/")
    while i > 0 and name[i - 1] != "/":
        i = name.find("sts/", i + 1)
    return PUBLISHER_QOS.get(name[i:]) if i > 0 else None
