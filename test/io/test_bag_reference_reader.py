"""Our bags through the reference MCAP readers (Foxglove's mcap + mcap-ros2-support, what Foxglove
Studio and many lab scripts use), not through rosbags that wrote them (issue 15, 4): every channel
is CDR with a ros2msg schema that decodes every message; each channel carries the offered QoS as
rosbag2 writes it (/sts/alert reliable + transient local); the rosbag2 metadata record says jazzy."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from live_trials import make_profile, make_trial, write_bag
from sts_monitor.io.bags import BagReader
from sts_monitor.io.replay import run_replay

mcap_reader = pytest.importorskip("mcap.reader", reason="mcap is not installed (run `make setup`)")
ros2_decoder = pytest.importorskip("mcap_ros2.decoder", reason="mcap-ros2-support is not installed (run `make setup`)")


def test_replay_outputs_decode_with_the_reference_reader(tmp_path: Path) -> None:
    write_bag(tmp_path / "session", [make_trial(1.0, push=8.0)])
    run_replay(tmp_path / "session", make_profile(), out=tmp_path / "outputs.mcap")
    with BagReader(tmp_path / "outputs") as r:
        ours = r.message_counts
    (f,) = (tmp_path / "outputs").glob("*.mcap")
    with f.open("rb") as fh:
        reader = mcap_reader.make_reader(fh, decoder_factories=[ros2_decoder.DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None
        qos = {}
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr" and summary.schemas[ch.schema_id].encoding == "ros2msg"
            qos[ch.topic] = yaml.safe_load(ch.metadata["offered_qos_profiles"])
        counts: dict[str, int] = {}
        alerts = []
        for _, channel, _, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/sts/alert":
                alerts.append(decoded)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert counts == ours and len(alerts) >= 2
    assert {a.level for a in alerts} >= {0} and all(a.trial_id == "S99_N_001" for a in alerts[1:])
    (alert_qos,) = qos["/sts/alert"]
    assert (alert_qos["reliability"], alert_qos["durability"]) == ("reliable", "transient_local")
    assert qos["/sts/balance_state"][0]["reliability"] == "best_effort"
    assert yaml.safe_load(meta["rosbag2"]["serialized_metadata"])["ros_distro"] == "jazzy"
