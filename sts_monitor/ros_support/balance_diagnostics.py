"""balance_monitor's /diagnostics status, built from what the node holds (shared with
``bench/soak_malformed.py``, which publishes the same status from the same thread class while it
floods the receive path).

Level: ERROR without a profile, when the node is not active (lifecycle: it does not judge, its
consumers must treat the silence of /sts/balance_state as UNKNOWN) or when its executor has not run
for :data:`~sts_monitor.ros_support.diagnostics_thread.EXECUTOR_STALL_S`; WARN once any drop or
doubt counter is non-zero; OK otherwise.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus

from sts_monitor.core.live.monitor import BalanceMonitor
from sts_monitor.ros_support.diagnostics_thread import EXECUTOR_STALL_S, snapshot
from sts_monitor.ros_support.node_common import LatencyStats, diag_status

NAME = "sts_monitor/balance_monitor"


def balance_monitor_status(monitor: BalanceMonitor | None, latency: LatencyStats, rate_hz: float, profile_path: str,
                           load_message: str, last_error: str, state: str = "active",
                           executor_lag_s: float = 0.0) -> DiagnosticStatus:
    """The DiagnosticStatus of balance_monitor (module docstring). ``state``: the lifecycle state
    (``unconfigured``, ``inactive``, ``active``); ``monitor`` is None before *configure*."""
    values: dict[str, object] = {"lifecycle_state": state, "executor_lag_s": round(executor_lag_s, 3)}
    if monitor is None:
        return diag_status(NAME, "balance_monitor", 2, f"{state}: not judging ({load_message})", values)
    m = monitor
    c = snapshot(m.counters)
    p50, p99, pmax = latency.percentiles()
    problems = {k: int(v) for k, v in c.items() if k not in ("received", "judged", "ignored_inactive")
                and not k.startswith("alerts_")}
    values.update({"profile": profile_path or "(none)", "subject": m.subject or "(none)", "strategy": m.strategy,
                   "controller": m.config.controller, "map_model": m.config.map_model, "risk_level": m.risk.level.name,
                   "reason": m.risk.reason, "rate_hz": rate_hz, "latency_p50_ms": p50 * 1e3,
                   "latency_p99_ms": p99 * 1e3, "latency_max_ms": pmax * 1e3, "last_error": last_error or "(none)"})
    values.update({k: int(v) for k, v in sorted(c.items())})
    if executor_lag_s > EXECUTOR_STALL_S:
        level, text = 2, f"executor stalled: no callback for {executor_lag_s:.1f} s"
    elif state != "active":
        level, text = 2, f"{state}: not judging (UNKNOWN); {load_message}"
    elif m.profile is None:
        level, text = 2, load_message
    elif any(problems.values()):
        level = 1
        text = "; ".join(f"{k}={v}" for k, v in sorted(problems.items()) if v)
    else:
        level, text = 0, f"ok: {load_message}"
    return diag_status(NAME, "balance_monitor", level, text, values)
