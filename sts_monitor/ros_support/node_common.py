"""Small pieces the sts_monitor nodes share: parameter declaration, QoS by name, latency stats,
diagnostics and a clean run loop (SIGINT/SIGTERM → destroy the node, shut down, exit 0)."""

from __future__ import annotations

import gc
import os
import signal
import sys
import time
from typing import Any, Callable

import numpy as np
import rclpy
import rclpy.executors
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.lifecycle import LifecycleNode
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from sts_monitor.messages import qos as topic_qos
from sts_monitor.messages.qos import QosSpec


def rclpy_qos(spec: QosSpec) -> QoSProfile:
    """The rclpy ``QoSProfile`` of a :class:`~sts_monitor.messages.qos.QosSpec` (history ``unknown``
    becomes keep last; depth at least 1)."""
    return QoSProfile(depth=max(1, int(spec.depth)),
                      reliability=(ReliabilityPolicy.RELIABLE if spec.reliability == "reliable"
                                   else ReliabilityPolicy.BEST_EFFORT),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if spec.durability == "transient_local"
                                  else DurabilityPolicy.VOLATILE),
                      history=HistoryPolicy.KEEP_ALL if spec.history == "keep_all" else HistoryPolicy.KEEP_LAST)


def spec_of(profile: QoSProfile) -> QosSpec | None:
    """A :class:`QosSpec` of an rclpy profile (e.g. a publisher's, from the graph); None when its
    reliability or durability is not a definite one."""
    rel = topic_qos.RELIABILITIES.get(profile.reliability.name.lower())
    dur = topic_qos.DURABILITIES.get(profile.durability.name.lower())
    if rel is None or dur is None:
        return None
    return QosSpec(rel, dur, int(profile.depth), topic_qos.HISTORIES.get(profile.history.name.lower(), "unknown"),
                   profile.deadline.nanoseconds, profile.lifespan.nanoseconds,
                   profile.liveliness_lease_duration.nanoseconds)


DIAG_QOS = rclpy_qos(topic_qos.DIAGNOSTICS)
ALERT_QOS = rclpy_qos(topic_qos.ALERT)
EVENT_QOS = rclpy_qos(topic_qos.EVENTS)


def qos(reliability: str, depth: int) -> QoSProfile:
    """``sensor_data``/``best_effort`` (best effort, keep last) or ``reliable`` (keep last ``depth``)."""
    r = ReliabilityPolicy.RELIABLE if reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT
    return QoSProfile(depth=max(1, int(depth)), reliability=r, history=HistoryPolicy.KEEP_LAST,
                      durability=DurabilityPolicy.VOLATILE)


def declare(node: Node, name: str, default: Any, description: str, lo: float | None = None,
            hi: float | None = None, read_only: bool = False) -> Any:
    """Declare a parameter with a descriptor (and a range for numbers); returns its value."""
    d = ParameterDescriptor(description=description, read_only=read_only)
    if lo is not None and hi is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
        elif isinstance(default, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    return node.declare_parameter(name, default, d).value


class LatencyStats:
    """The most recent ``n`` processing latencies [s] in a preallocated ring, with percentiles for
    /diagnostics, and the maximum since start.

    A ring of 8192 (17 s at 480 Hz) rather than a long deque: the percentiles run in the executor
    thread once per diagnostics period, and sorting 50 000 values there (about 5 ms) held up the next
    few samples every second.
    """

    def __init__(self, n: int = 8192) -> None:
        self._buf = np.zeros(max(1, int(n)))
        self._n = 0
        self._max = float("nan")

    def add(self, v: float) -> None:
        self._buf[self._n % len(self._buf)] = v
        self._n += 1
        if not v <= self._max:  # also replaces the initial NaN
            self._max = v

    def __len__(self) -> int:
        return min(self._n, len(self._buf))

    def percentiles(self) -> tuple[float, float, float]:
        """(p50, p99) of the recent values and the maximum since start; NaN before the first value."""
        if self._n == 0:
            return float("nan"), float("nan"), float("nan")
        p50, p99 = np.percentile(self._buf[:len(self)], [50, 99])
        return float(p50), float(p99), float(self._max)


class UnknownParameterError(ValueError):
    """A node was given parameters it does not declare (a misspelt name would otherwise be ignored
    silently and the node would run with the default)."""


def refuse_unknown_parameters(node: Node, renamed: dict[str, str] | None = None) -> None:
    """Raise :class:`UnknownParameterError` naming every parameter given to ``node`` (parameter files,
    ``-p``, launch overrides) that it has not declared; call it once the node has declared all of its
    own. ``renamed`` maps old names to what replaced them, for a clearer message.

    rclpy keeps the overrides meant for a node in ``Node._parameter_overrides`` and, unless
    undeclared parameters are allowed, drops the ones never declared without a word; ``replay``
    refuses the same file (:func:`sts_monitor.io.node_params.read_params_file`), so the node does too.
    """
    given = set(getattr(node, "_parameter_overrides", {}) or {})
    unknown = sorted(n for n in given if not node.has_parameter(n))
    if not unknown:
        return
    parts = [f"{n!r} (replaced by {renamed[n]!r})" if renamed and n in renamed else repr(n) for n in unknown]
    raise UnknownParameterError(f"{node.get_name()}: unknown parameter(s) {', '.join(parts)}; it declares "
                                f"{', '.join(sorted(node._parameters))}")  # noqa: SLF001 - rclpy has no public list


def diag_status(name: str, hardware_id: str, level: int, message: str, values: dict[str, Any]) -> DiagnosticStatus:
    """A DiagnosticStatus whose values are ``str()`` of ``values`` (floats with 6 significant digits)."""
    kv = [KeyValue(key=k, value=(f"{v:.6g}" if isinstance(v, float) else str(v))) for k, v in values.items()]
    lvl = {0: DiagnosticStatus.OK, 1: DiagnosticStatus.WARN, 2: DiagnosticStatus.ERROR}.get(level, DiagnosticStatus.STALE)
    return DiagnosticStatus(level=lvl, name=name, message=message, hardware_id=hardware_id, values=kv)


def publish_diagnostics(node: Node, pub: Any, statuses: list[DiagnosticStatus]) -> None:
    arr = DiagnosticArray()
    arr.header.stamp = node.get_clock().now().to_msg()
    arr.status = statuses
    pub.publish(arr)


def make_executor(kind: str) -> Any:
    """An executor by name: ``events`` (rclpy's C++ EventsExecutor: no Python wait-set rebuild per
    message, a fraction of the CPU per callback) or ``single`` (SingleThreadedExecutor). ``events``
    falls back to ``single`` when this rclpy has no EventsExecutor. The environment variable
    ``STS_MONITOR_EXECUTOR`` overrides ``kind`` (for comparisons)."""
    kind = os.environ.get("STS_MONITOR_EXECUTOR", kind) or kind
    if kind not in ("events", "single"):
        raise ValueError(f"STS_MONITOR_EXECUTOR / executor {kind!r}: use 'events' or 'single'")
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:  # pragma: no cover - rclpy before 7.1.x / Kilted
            return rclpy.executors.SingleThreadedExecutor()
        return EventsExecutor()
    return rclpy.executors.SingleThreadedExecutor()


def run_node(factory: Callable[[], Node], args: list[str] | None = None, executor: str = "single") -> int:
    """Init rclpy with ``args``, build the node, spin until SIGINT/SIGTERM, then clean up; exit code.

    ``executor``: see :func:`make_executor`. After the node is built the objects made so far are
    moved out of the garbage collector's reach (``gc.freeze``) so that the per-message path does not
    pay for scanning the profile and the imported modules in a collection.
    """
    rclpy.init(args=sys.argv if args is None else args)
    node: Node | None = None
    stop = {"flag": False}

    def on_signal(signum: int, frame: Any) -> None:
        stop["flag"] = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    code = 0
    try:
        node = factory()
        ex = make_executor(executor)
        ex.add_node(node)
        gc.collect()
        gc.freeze()
        while not stop["flag"] and rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    except Exception as exc:  # a failure to start (bad parameters, unreadable profile): say so, exit 2
        print(f"{type(exc).__name__}: {exc}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            try:
                if isinstance(node, LifecycleNode):  # the shutdown transition (its on_shutdown), if not done
                    if node._state_machine.current_state[1] != "finalized":  # noqa: SLF001 - no public getter
                        node.trigger_shutdown()
                elif hasattr(node, "on_shutdown"):
                    node.on_shutdown()
            except Exception as exc:  # never block shutdown
                print(f"shutdown: {exc}", file=sys.stderr)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def lost_callbacks(counters: Any) -> Any:
    """Subscription event callbacks that count samples DDS reports lost (``dds_lost``), or None."""
    try:
        from rclpy.event_handler import SubscriptionEventCallbacks
    except ImportError:  # pragma: no cover - older rclpy
        return None

    def on_lost(info: Any) -> None:
        counters["dds_lost"] += int(getattr(info, "total_count_change", 1) or 1)

    return SubscriptionEventCallbacks(message_lost=on_lost)


def now_ns() -> int:
    """Monotonic clock [ns] for latency measurements."""
    return time.perf_counter_ns()
