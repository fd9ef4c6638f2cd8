"""Bags say what ros2 bag needs: the publishers' QoS per topic and the ROS distribution (issue 15, 4)."""

from __future__ import annotations

from pathlib import Path

import yaml

from sts_monitor.io.bags import BagReader, BagWriter, header, new_msg
from sts_monitor.messages.qos import QosSpec


def _alert(stamp_ns: int):
    return new_msg("sts_monitor_msgs/msg/RiskAlert", header=header(stamp_ns), level=2, previous_level=0,
                   predicted_failure=1, reason="basin exit", percent_sts=0.4, margin=-0.1, trial_id="t1",
                   subject="S01", lead_time=0.3)


def _topics(bag: Path) -> dict[str, dict]:
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {t["topic_metadata"]["name"]: t["topic_metadata"] for t in meta["topics_with_message_count"]}, meta


def test_metadata_has_publishers_qos_and_jazzy(tmp_path: Path) -> None:
    bag = tmp_path / "out"
    with BagWriter(bag) as w:
        w.write("/sts/alert", "sts_monitor_msgs/msg/RiskAlert", 1_000, _alert(1_000))
        w.write("/rig2/sts/alert", "sts_monitor_msgs/msg/RiskAlert", 2_000, _alert(2_000))
        w.write("/sts/other", "sts_monitor_msgs/msg/RiskAlert", 3_000, _alert(3_000))
        w.write("/sts/custom", "sts_monitor_msgs/msg/RiskAlert", 4_000, _alert(4_000),
                qos=[QosSpec("best_effort", "volatile", 3)])
    topics, meta = _topics(bag)
    assert meta["ros_distro"] == "jazzy"
    for name in ("/sts/alert", "/rig2/sts/alert"):
        (q,) = topics[name]["offered_qos_profiles"]
        assert (q["reliability"], q["durability"], q["history"], q["depth"]) == ("reliable", "transient_local",
                                                                                  "keep_last", 10)
        assert q["deadline"] == {"sec": 9223372036, "nsec": 854775807}  # rmw's infinite, as rosbag2 writes it
    assert topics["/sts/other"]["offered_qos_profiles"] == []  # not ours: nothing invented
    (c,) = topics["/sts/custom"]["offered_qos_profiles"]
    assert (c["reliability"], c["depth"]) == ("best_effort", 3)
    data = next(bag.glob("*.mcap")).read_bytes()  # the MCAP's own copy of the metadata says it too
    assert b"ros_distro: jazzy" in data and b"ros_distro: rosbags" not in data
    with BagReader(bag) as r:
        assert r.ros_distro == "jazzy"
        assert r.offered_qos("/sts/alert") == [QosSpec("reliable", "transient_local", 10)]
        assert r.offered_qos("/sts/other") == []
