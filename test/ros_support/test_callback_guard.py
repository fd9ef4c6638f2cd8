"""The callback wrapper every node uses: an exception is counted, reported and never ends the node."""

from __future__ import annotations

from collections import Counter
from types import SimpleNamespace

import pytest

from sts_monitor.ros_support.callback_guard import CallbackGuard


class FakeNode:
    def __init__(self) -> None:
        self.logged: list[str] = []

    def get_logger(self):
        return SimpleNamespace(error=self.logged.append)


def test_exceptions_are_counted_logged_once_per_second_and_never_raised() -> None:
    node, counters = FakeNode(), Counter()
    g = CallbackGuard(node, counters)

    def on_com(data: bytes) -> None:
        raise OverflowError("cannot convert float infinity to integer")

    cb = g.wrap(on_com)
    for _ in range(1000):
        assert cb(b"x") is None
    assert counters["callback_errors"] == 1000 and counters["callback_errors_on_com"] == 1000
    assert len(node.logged) == 1 and "OverflowError" in node.logged[0]  # no log flood
    assert g.last_error.startswith("on_com: OverflowError")
    assert g.wrap(lambda x: x + 1, "inc")(1) == 2  # a good callback is untouched


def test_a_failing_service_answers_unsuccessfully() -> None:
    g = CallbackGuard(FakeNode(), Counter())

    def srv(req, resp):
        raise KeyError(req.path)

    resp = g.wrap_service(srv)(SimpleNamespace(path="p"), SimpleNamespace(success=True, message=""))
    assert resp.success is False and "KeyError" in resp.message
    assert g.counters["callback_errors_srv"] == 1


@pytest.mark.parametrize("exc", [SystemExit, KeyboardInterrupt])
def test_shutdown_still_ends_the_node(exc) -> None:
    def cb() -> None:
        raise exc()

    with pytest.raises(exc):
        CallbackGuard(FakeNode(), Counter()).wrap(cb)()
