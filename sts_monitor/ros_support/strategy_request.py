"""The one way our nodes build a SetStrategy request: only an exact strategy code goes out.

rclpy's C layer cuts a ROS string at its first NUL when it serialises it, so a request for
``"N\\x00anything"`` reaches balance_monitor as ``"N"`` and no check in the monitor can see what was
meant (issue 13, item 12: SetStrategy ``"N\\x00"`` was accepted as N). The check therefore belongs to
the sender: :func:`strategy_request` refuses anything that is not exactly one of
:data:`~sts_monitor.core.vocabulary.STRATEGIES` (no alias, no whitespace, no control character),
and the perturbation manager and the bag player send through it.
"""

from __future__ import annotations

from sts_monitor.core.vocabulary import STRATEGIES
from sts_monitor.errors import StsMonitorError
from sts_monitor_msgs.srv import SetStrategy


class StrategyRequestError(StsMonitorError):
    """A strategy that must not be sent (its text says why)."""


def strategy_request(strategy: object) -> SetStrategy.Request:
    """A SetStrategy request for ``strategy``, which must be exactly ``N``, ``MT`` or ``QS``.

    Raises
    ------
    StrategyRequestError
        For anything else (``"N\\x00"``, ``" N"``, ``"natural"``, a non-string), naming it.
    """
    if not isinstance(strategy, str) or strategy not in STRATEGIES:
        raise StrategyRequestError(f"refusing to send SetStrategy {strategy!r}: not exactly one of {STRATEGIES} "
                                   "(the wire would cut a string at a NUL and the monitor could not tell)")
    return SetStrategy.Request(strategy=strategy)
