"""The shipped SROS2 policy (security/sts_monitor.policy.xml): well formed, one enclave per node, and
the grants that protect the subject (docs/safety.md §3). SROS2 itself cannot run with these wheels."""

from __future__ import annotations

import fnmatch
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

POLICY = Path(__file__).resolve().parents[2] / "security" / "sts_monitor.policy.xml"


def grants() -> dict[str, dict[str, set[str]]]:
    """enclave path -> {"publish"|"subscribe"|"reply"|"request": names}."""
    root = ET.parse(POLICY).getroot()
    assert root.tag == "policy" and root.get("version") == "0.2.0"
    out: dict[str, dict[str, set[str]]] = {}
    for enclave in root.find("enclaves"):
        path = enclave.get("path")
        assert path and path.startswith("/sts_monitor/") and path not in out
        g: dict[str, set[str]] = {"publish": set(), "subscribe": set(), "reply": set(), "request": set()}
        profiles = enclave.find("profiles")
        assert len(profiles) == 1, f"{path}: one node per enclave"
        for prof in profiles:
            assert prof.tag == "profile" and prof.get("ns") == "/" and prof.get("node")
            for block in prof:
                assert block.tag in ("topics", "services")
                for rule, value in block.attrib.items():
                    assert rule in g and value == "ALLOW", (path, rule, value)
                    g[rule] |= {el.text.strip() for el in block}
        out[path] = g
    return out


def who(rule: str, name: str) -> set[str]:
    return {e for e, g in grants().items() if any(fnmatch.fnmatchcase(name, pat) for pat in g[rule])}


def test_one_enclave_per_node() -> None:
    assert set(grants()) == {f"/sts_monitor/{n}" for n in ("perturbation_manager", "rig_driver", "balance_monitor",
                                                           "com_estimator", "operator", "estop_button", "exo_consumer")}


@pytest.mark.parametrize("rule, name, allowed", [
    ("publish", "sts/perturbation/command", {"/sts_monitor/perturbation_manager"}),
    ("publish", "sts/rig/heartbeat", {"/sts_monitor/perturbation_manager"}),
    ("publish", "sts/estop", {"/sts_monitor/operator", "/sts_monitor/estop_button"}),
    ("request", "perturbation_manager/arm", {"/sts_monitor/operator"}),
    ("request", "perturbation_manager/change_state", {"/sts_monitor/operator"}),
    ("request", "balance_monitor/change_state", {"/sts_monitor/operator"}),
    ("reply", "balance_monitor/change_state", {"/sts_monitor/balance_monitor"}),
    ("reply", "balance_monitor/get_state", {"/sts_monitor/balance_monitor"}),
    ("publish", "sts/balance_state", {"/sts_monitor/balance_monitor"}),
    ("publish", "sts/trial_events", {"/sts_monitor/balance_monitor"}),
    ("publish", "sts/cable_force", {"/sts_monitor/rig_driver"}),
    ("publish", "sts/rig/pulse_report", {"/sts_monitor/rig_driver"}),
    ("subscribe", "sts/perturbation/command", {"/sts_monitor/rig_driver"}),
])
def test_only_the_right_enclave_may(rule: str, name: str, allowed: set[str]) -> None:
    assert who(rule, name) == allowed


def test_every_topic_the_manager_and_rig_use_is_granted() -> None:
    """A node whose topic is missing from the policy would fail closed; check the ones that matter."""
    g = grants()
    mgr, rig = g["/sts_monitor/perturbation_manager"], g["/sts_monitor/rig_driver"]
    assert {"sts/balance_state", "sts/trial_events", "sts/estop", "sts/rig/pulse_report"} <= mgr["subscribe"]
    assert {"sts/perturbation/command", "sts/rig/heartbeat", "sts/estop"} <= rig["subscribe"]
    assert "perturbation_manager/arm" in mgr["reply"]
