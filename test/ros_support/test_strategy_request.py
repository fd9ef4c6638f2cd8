"""SetStrategy requests are checked by the sender (issue 13, item 12): the wire cuts a string at a NUL,
so ``"N\\x00"`` would reach the monitor as ``"N"``; our senders refuse it before it goes out."""

from __future__ import annotations

import pytest

rclpy_serialization = pytest.importorskip("rclpy.serialization")
from sts_monitor_msgs.srv import SetStrategy  # noqa: E402

from sts_monitor.core.vocabulary import STRATEGIES  # noqa: E402
from sts_monitor.ros_support.strategy_request import StrategyRequestError, strategy_request  # noqa: E402


def test_the_wire_cuts_a_strategy_at_a_nul_so_the_monitor_cannot_refuse_it() -> None:
    sent = rclpy_serialization.serialize_message(SetStrategy.Request(strategy="N\x00QS"))
    assert rclpy_serialization.deserialize_message(sent, SetStrategy.Request).strategy == "N"


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_exact_strategy_codes_are_sent(strategy: str) -> None:
    assert strategy_request(strategy).strategy == strategy


@pytest.mark.parametrize("bad", ["N\x00", "N\x00QS", "QS\x00", " N", "N ", "n", "natural", "", "N\n", None, 1, b"N"])
def test_anything_else_is_refused_before_it_is_sent(bad: object) -> None:
    with pytest.raises(StrategyRequestError):
        strategy_request(bad)
