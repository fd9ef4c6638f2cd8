"""Callbacks that never end a node: an exception is caught, counted and reported, the message dropped.

rclpy lets an exception raised in a subscription, timer or service callback out of ``spin``, which
ends the node (issue 13, item 5: one ComState with ``filter_lag`` ≈ 1e300 killed balance_monitor).
Every callback of our nodes goes through :meth:`CallbackGuard.wrap`: on an exception the message is
dropped, ``callback_errors`` and ``callback_errors_<callback>`` are counted in the node's counters
(which its /diagnostics publishes, at WARN or worse), the last error text is kept for the
diagnostics, and the node logs it — at most once per second per callback, so a flood of bad
messages cannot flood the log. A service callback that fails answers with its default response
(``success = false`` where the response has it) instead of leaving the client waiting.

``SystemExit`` and ``KeyboardInterrupt`` still end the node (a shutdown is not an error).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from typing import Any

LOG_PERIOD_S = 1.0


class CallbackGuard:
    """Wraps a node's callbacks (module docstring).

    Parameters
    ----------
    node : rclpy.node.Node
        The node whose logger reports the errors.
    counters : Counter or dict
        The node's drop counters (published on /diagnostics).
    """

    def __init__(self, node: Any, counters: Counter[str] | dict[str, int]) -> None:
        self._node = node
        self.counters = counters
        self.last_error = ""
        self._logged: dict[str, float] = {}

    def failed(self, name: str, exc: BaseException) -> None:
        """Count and report one exception of callback ``name``."""
        for key in ("callback_errors", f"callback_errors_{name}"):  # a plain dict works too
            self.counters[key] = self.counters.get(key, 0) + 1
        self.last_error = f"{name}: {type(exc).__name__}: {exc}"[:300]
        now = time.monotonic()
        if now - self._logged.get(name, -LOG_PERIOD_S) >= LOG_PERIOD_S:
            self._logged[name] = now
            try:
                self._node.get_logger().error(f"dropped a message: {self.last_error} "
                                              f"({self.counters.get(f'callback_errors_{name}', 0)} so far)")
            except Exception:  # the logger itself must not end the node either
                pass

    def wrap(self, fn: Callable[..., Any], name: str | None = None) -> Callable[..., Any]:
        """``fn`` for a subscription or a timer: exceptions are counted and reported, never raised."""
        label: str = name or str(getattr(fn, "__name__", "callback"))

        def guarded(*args: Any) -> Any:
            try:
                return fn(*args)
            except (SystemExit, KeyboardInterrupt):
                raise
            except Exception as exc:
                self.failed(label, exc)
                return None

        guarded.__name__ = label
        return guarded

    def wrap_service(self, fn: Callable[[Any, Any], Any], name: str | None = None) -> Callable[[Any, Any], Any]:
        """``fn(request, response)`` for a service: on an exception the response goes back with
        ``success = false`` and the error as ``message`` (where it has those fields)."""
        label: str = name or str(getattr(fn, "__name__", "service"))

        def guarded(request: Any, response: Any) -> Any:
            try:
                return fn(request, response)
            except (SystemExit, KeyboardInterrupt):
                raise
            except Exception as exc:
                self.failed(label, exc)
                for field, value in (("success", False), ("message", f"internal error: {type(exc).__name__}")):
                    try:
                        setattr(response, field, value)
                    except Exception:  # the response type has no such field
                        pass
                return response

        guarded.__name__ = label
        return guarded
