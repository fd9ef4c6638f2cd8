"""A recorded /sts/alert played back reaches a late transient-local subscriber (issue 15, 4).

docs/exoskeleton_contract.md tells a controller to subscribe reliable + transient local; a player
that offered the alert volatile (what rosbag2 does when the bag records no QoS) is incompatible with
it, and the controller would never learn the current level.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")
pytest.importorskip("sts_monitor_msgs.msg", reason="sts_monitor_msgs is not built (run `make setup`)")

from sts_monitor.io.bags import BagWriter, header, new_msg  # noqa: E402

LISTENER = """
import sys, time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
from sts_monitor_msgs.msg import RiskAlert
rclpy.init(); n = rclpy.create_node('exo_late')
got = []
q = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
               history=HistoryPolicy.KEEP_LAST)
n.create_subscription(RiskAlert, '/sts/alert', got.append, q)
end = time.monotonic() + float(sys.argv[1])
while not got and time.monotonic() < end:
    rclpy.spin_once(n, timeout_sec=0.05)
print(f"{got[0].level} {got[0].trial_id}" if got else "none", flush=True)
"""


@pytest.mark.dds
def test_played_alert_reaches_late_transient_local_subscriber(ros_env, tmp_path: Path) -> None:
    bag = tmp_path / "alerts"
    with BagWriter(bag) as w:
        w.write("/sts/alert", "sts_monitor_msgs/msg/RiskAlert", 5_000, new_msg(
            "sts_monitor_msgs/msg/RiskAlert", header=header(5_000), level=2, previous_level=1, predicted_failure=1,
            reason="basin exit", percent_sts=0.41, margin=-0.2, trial_id="S01_N_pull_03",
            subject="S01", lead_time=0.25))
    player = subprocess.Popen([sys.executable, "-m", "sts_monitor.ros.bag_player", str(bag), "--topics", "/sts/alert",
                               "--skip", "--rate", "0", "--settle", "0", "--linger", "40"],
                              env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert player.stdout is not None
        line = player.stdout.readline()  # "played ...": the alert is out before the subscriber exists
        assert "played 1 messages" in line, (line, player.stderr.read() if player.poll() is not None else "")
        time.sleep(0.5)
        late = subprocess.run([sys.executable, "-c", LISTENER, "30"], env=ros_env, capture_output=True, text=True,
                              timeout=90)
        assert late.returncode == 0, late.stderr
        assert late.stdout.strip() == "2 S01_N_pull_03"
    finally:
        player.terminate()
        player.communicate(timeout=30)
