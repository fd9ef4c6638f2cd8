"""Peer process for the lifecycle test of balance_monitor (run as a script, not collected).

Drives /balance_monitor through its lifecycle (configure, activate, deactivate, activate, deactivate,
cleanup) with lifecycle_msgs services while feeding it a seated subject on /sts/com, and records in
each state how many BalanceStates came back and at what risk levels, the alerts, LoadProfile while
active, and the node's /diagnostics. Prints one JSON line.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from sts_monitor_msgs.msg import BalanceState, ComState, RiskAlert
from sts_monitor_msgs.srv import LoadProfile

Q = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
ALERT_Q = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
NS = 1_000_000_000
DT = NS // 480


def main() -> None:
    profile = sys.argv[1]
    node = rclpy.create_node("lifecycle_peer")
    pub = node.create_publisher(ComState, "/sts/com", Q)
    states: list[BalanceState] = []
    alerts: list[RiskAlert] = []
    diags: list[dict] = []
    node.create_subscription(BalanceState, "/sts/balance_state", states.append, Q)
    node.create_subscription(RiskAlert, "/sts/alert", alerts.append, ALERT_Q)

    def on_diag(msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name == "sts_monitor/balance_monitor":
                lv = int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level)
                diags.append({"level": lv, "message": s.message, **{kv.key: kv.value for kv in s.values}})

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, Q)
    change = node.create_client(ChangeState, "/balance_monitor/change_state")
    get = node.create_client(GetState, "/balance_monitor/get_state")
    load = node.create_client(LoadProfile, "/balance_monitor/load_profile")

    def spin(sec: float) -> None:
        end = time.monotonic() + sec
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.005)

    def call(client, request, timeout: float = 30.0):
        if not client.wait_for_service(timeout_sec=timeout):
            return None
        fut = client.call_async(request)
        end = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.01)
        return fut.result()

    def state() -> str:
        r = call(get, GetState.Request())
        return "" if r is None else r.current_state.label

    def transition(tid: int) -> bool:
        r = call(change, ChangeState.Request(transition=Transition(id=tid)))
        return bool(r is not None and r.success)

    t = 1000 * NS

    def feed(n: int, judged: bool = True) -> list[int]:
        """n seated samples; the risk levels of the BalanceStates that came back for them (``judged``:
        wait for the answer to the last one; else only as long as a judging node would need)."""
        nonlocal t
        first = t + DT
        for _ in range(n):
            t += DT
            c = ComState()
            c.header.stamp.sec, c.header.stamp.nanosec = t // NS, t % NS
            c.header.frame_id, c.subject = "world", "S99"
            c.position.x, c.position.z = 0.12, 0.80
            c.valid, c.filter_lag = True, 0.03
            pub.publish(c)
            spin(0.002)
        end = time.monotonic() + (20 if judged else 0)  # the last of them through a judging node
        while time.monotonic() < end and not any(s.header.stamp.sec * NS + s.header.stamp.nanosec == t
                                                 for s in states[-20:]):
            spin(0.05)
        spin(1.0 if judged else 2.5)
        return [int(s.risk_level) for s in states if first <= s.header.stamp.sec * NS + s.header.stamp.nanosec <= t]

    deadline = time.monotonic() + 60
    while (pub.get_subscription_count() < 1 and time.monotonic() < deadline) or not get.service_is_ready():
        spin(0.05)
        if time.monotonic() > deadline:
            break
    out: dict = {"start": state()}
    spin(1.0)
    out["diag_unconfigured"] = diags[-1] if diags else None
    out["unconfigured"] = feed(60, judged=False)  # nothing subscribes yet: nothing judged
    out["configure"] = transition(Transition.TRANSITION_CONFIGURE)
    out["after_configure"] = state()
    out["inactive"] = feed(60, judged=False)
    end = time.monotonic() + 20  # a status that has counted them (the node may lag on a loaded machine)
    while time.monotonic() < end and not (diags and int(diags[-1].get("ignored_inactive", 0)) >= 60):
        spin(0.05)
    out["diag_inactive"] = diags[-1] if diags else None
    out["activate"] = transition(Transition.TRANSITION_ACTIVATE)
    out["after_activate"] = state()
    out["active"] = feed(300)
    lp = call(load, LoadProfile.Request(path=profile, strategy=""))
    out["load_while_active"] = None if lp is None else {"success": lp.success, "message": lp.message}
    out["active_after_load"] = feed(300)
    spin(0.6)
    out["diag_active"] = diags[-1] if diags else None
    n_alerts = len(alerts)
    out["deactivate"] = transition(Transition.TRANSITION_DEACTIVATE)
    out["after_deactivate"] = state()
    spin(0.5)
    out["alerts_on_deactivate"] = [{"level": int(a.level), "reason": a.reason} for a in alerts[n_alerts:]]
    out["deactivated"] = feed(60, judged=False)
    spin(0.6)
    out["diag_deactivated"] = diags[-1] if diags else None
    out["reactivate"] = transition(Transition.TRANSITION_ACTIVATE)
    out["reactivated"] = feed(300)
    out["deactivate_again"] = transition(Transition.TRANSITION_DEACTIVATE)
    out["cleanup"] = transition(Transition.TRANSITION_CLEANUP)
    out["after_cleanup"] = state()
    spin(1.0)
    out["load_service_after_cleanup"] = load.service_is_ready()
    out["diag_cleaned_up"] = diags[-1] if diags else None
    print(json.dumps(out))


if __name__ == "__main__":
    rclpy.init(args=sys.argv)
    try:
        main()
    finally:
        rclpy.try_shutdown()
