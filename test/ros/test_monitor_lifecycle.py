"""balance_monitor as a managed (lifecycle) node over DDS (issue 13): only an active monitor judges.

Unconfigured and inactive it publishes no BalanceState (and its /diagnostics say ERROR, not
judging); active it judges and takes LoadProfile; deactivated it sends one RiskAlert UNKNOWN at
once and then goes silent (never OK); activated again it starts from UNKNOWN; cleanup removes its
services; SIGINT still ends it with exit code 0.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")
pytest.importorskip("sts_monitor_msgs.msg", reason="sts_monitor_msgs is not built (run `make setup`)")

from sts_monitor.apps.node_processes import spawn_node, stop_node  # noqa: E402
from sts_monitor.io.node_params import default_config_dir  # noqa: E402
from sts_monitor.io.profile import save_profile  # noqa: E402
from live_trials import make_profile  # noqa: E402

PEER = Path(__file__).with_name("lifecycle_peer.py")
OK, UNKNOWN, ERROR = 0, 3, 2


@pytest.mark.dds
def test_only_an_active_monitor_judges(ros_env, tmp_path) -> None:
    prof = save_profile(make_profile("S99"), tmp_path / "S99.npz")
    mon = spawn_node("sts_monitor.ros.balance_monitor_node",
                     {"autostart": False, "profile": str(prof), "input_reliability": "reliable", "input_depth": 500,
                      "state_reliability": "reliable", "state_depth": 500, "use_markers_for_step": False},
                     ros_env, tmp_path / "mon.log", params_file=default_config_dir() / "balance_monitor.yaml")
    try:
        peer = subprocess.run([sys.executable, str(PEER), str(prof)], env=ros_env, capture_output=True, text=True,
                              timeout=300)
        assert peer.returncode == 0, peer.stderr[-3000:]
        res = json.loads(peer.stdout.strip().splitlines()[-1])
        (tmp_path / "peer.json").write_text(json.dumps(res, indent=1))
        assert mon.poll() is None, "the node died"
    finally:
        rc = stop_node(mon)
    log = (tmp_path / "mon.log").read_text()
    assert rc == 0, (rc, log[-2000:])
    assert res["start"] == "unconfigured" and res["unconfigured"] == []
    d = res["diag_unconfigured"]
    assert d["level"] == ERROR and d["lifecycle_state"] == "unconfigured", d
    assert res["configure"] and res["after_configure"] == "inactive"
    assert res["inactive"] == []  # configured, not active: nothing judged
    d = res["diag_inactive"]
    assert d["level"] == ERROR and d["lifecycle_state"] == "inactive" and int(d["ignored_inactive"]) >= 60, d
    assert res["activate"] and res["after_activate"] == "active"
    assert len(res["active"]) >= 250 and res["active"][0] == UNKNOWN and res["active"][-1] == OK, res["active"]
    assert res["load_while_active"]["success"], res["load_while_active"]
    assert len(res["active_after_load"]) >= 250 and res["active_after_load"][-1] == OK
    assert res["diag_active"]["lifecycle_state"] == "active" and res["diag_active"]["level"] < ERROR
    assert res["deactivate"] and res["after_deactivate"] == "inactive"
    assert [a["level"] for a in res["alerts_on_deactivate"]] == [UNKNOWN], res["alerts_on_deactivate"]
    assert "not judging" in res["alerts_on_deactivate"][0]["reason"]
    assert res["deactivated"] == []  # silent, never OK
    assert res["diag_deactivated"]["level"] == ERROR
    assert res["reactivate"] and res["reactivated"][0] == UNKNOWN and res["reactivated"][-1] == OK, res["reactivated"]
    assert res["deactivate_again"] and res["cleanup"] and res["after_cleanup"] == "unconfigured"
    assert not res["load_service_after_cleanup"]
    assert res["diag_cleaned_up"]["lifecycle_state"] == "unconfigured" and res["diag_cleaned_up"]["level"] == ERROR
    assert "callback_errors" not in log and "Traceback" not in log, log[-2000:]
