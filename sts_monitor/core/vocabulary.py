"""The shared vocabulary of sts_monitor: strategies, controllers, phases, levels, failures, events, topics.

Every package names these things through this module, so a strategy, a risk level or a topic is
spelt once. The integer enums carry the values of the message constants (``BalanceState.PHASE_*``,
``RISK_*``, ``FAILURE_*``, ``TrialEvent.KIND_*`` in msg_defs/), which lets the rclpy-free code compare
message fields with names instead of numbers.

References
----------
Holmes et al. 2020, §2.1 (the three sit-to-stand strategies, the cable-pull protocol, step and sit
failures) and §2.3 (the controller models behind the Stability Basins).
"""

from __future__ import annotations

import enum
from typing import Final, Union

import numpy as np
from numpy.typing import NDArray


class Strategy(str, enum.Enum):
    """Sit-to-stand strategies of Holmes et al. 2020 (§2.1.1)."""

    NATURAL = "N"
    MOMENTUM_TRANSFER = "MT"
    QUASI_STATIC = "QS"

    @property
    def label(self) -> str:
        """Human-readable name, as in Holmes's tables."""
        return {"N": "natural", "MT": "Momentum-Transfer", "QS": "Quasi-Static"}[self.value]


#: The strategy codes in Holmes's order (N, MT, QS): the form used in files, labels and parameters.
STRATEGIES: tuple[str, ...] = tuple(s.value for s in Strategy)


class Controller(str, enum.Enum):
    """Controller models whose Stability Basins sts_monitor computes (Holmes et al. 2020 §2.3)."""

    INPUT_BOUNDS = "inputbounds"
    FFFB = "fffb"
    LQR = "lqr"
    NAIVE = "naive"

    @property
    def label(self) -> str:
        """Human-readable name, as in Holmes's tables."""
        return {"inputbounds": "Input Bounds", "fffb": "FF+FB", "lqr": "LQR", "naive": "naive"}[self.value]


#: The controller codes in the order of Holmes's Table 4 columns.
CONTROLLERS: tuple[str, ...] = tuple(c.value for c in Controller)

#: How the Input Bounds slope is estimated (Holmes et al. 2020 Definition 2.2): ``paper`` (the
#: paper's constrained least squares, the default), ``band`` (the narrowest enclosing band) or
#: ``prior`` (a given slope, e.g. the population prior, with the offsets from the trials).
IB_SLOPES: tuple[str, ...] = ("paper", "band", "prior")


class Phase(enum.IntEnum):
    """Trial phase; values equal ``BalanceState.PHASE_*``."""

    SITTING = 0
    RISING = 1
    STANDING = 2
    FAILED = 3
    UNKNOWN = 4


class RiskLevel(enum.IntEnum):
    """Values equal ``BalanceState.RISK_*`` / ``RiskAlert.RISK_*``."""

    OK = 0
    CAUTION = 1
    DANGER = 2
    UNKNOWN = 3


class Failure(enum.IntEnum):
    """Predicted or detected failure mode; values equal ``BalanceState.FAILURE_*``."""

    NONE = 0
    STEP = 1
    SIT = 2


class EventKind(enum.IntEnum):
    """Trial event kinds; values equal ``TrialEvent.KIND_*``."""

    ONSET = 0
    SEAT_OFF = 1
    PERTURBATION_ONSET = 2
    STEP = 3
    SIT = 4
    STANDING = 5
    TRIAL_END = 6
    TRIAL_START = 7


class Topic:
    """Topic names of the sts_monitor graph (DESIGN.md §1 and §4): plain strings, as rclpy takes them."""

    MARKERS: Final[str] = "/sts/markers"
    COM: Final[str] = "/sts/com"
    CABLE_FORCE: Final[str] = "/sts/cable_force"
    SEAT_FORCE: Final[str] = "/sts/seat_force"
    BALANCE_STATE: Final[str] = "/sts/balance_state"
    ALERT: Final[str] = "/sts/alert"
    TRIAL_EVENTS: Final[str] = "/sts/trial_events"
    PERTURBATION_COMMAND: Final[str] = "/sts/perturbation/command"
    PERTURBATION_CUE: Final[str] = "/sts/perturbation/cue"
    GROUND_TRUTH_EVENTS: Final[str] = "/sts/ground_truth/trial_events"
    ESTOP: Final[str] = "/sts/estop"
    DIAGNOSTICS: Final[str] = "/diagnostics"
    EXO_MODE: Final[str] = "/sts/exo/mode"
    SIM_TRIAL_EVENTS: Final[str] = "/sts/sim/trial_events"
    RIG_HEARTBEAT: Final[str] = "/sts/rig/heartbeat"
    RIG_PULSE_REPORT: Final[str] = "/sts/rig/pulse_report"
    VISUALIZATION_MARKERS: Final[str] = "/sts/visualization/markers"


def relative(topic: str) -> str:
    """The name a node creates ``topic`` with: relative (``sts/markers``), so that it resolves under
    the node's namespace (``namespace:=rig1`` -> ``/rig1/sts/markers``) and two rigs stay apart;
    ``/diagnostics`` stays absolute (one aggregator for the machine; the status names say which node).
    The :class:`Topic` constants are the names in the root namespace, which bags store."""
    return topic if topic == Topic.DIAGNOSTICS or not topic.startswith("/") else topic[1:]


#: A sagittal-plane vector in core coordinates (x anterior, y vertical; m, m/s or m/s²): a pair or a (2,) array.
Vec2 = Union[tuple[float, float], NDArray[np.float64]]


def name_of(enum_type: type[enum.IntEnum], value: int) -> str:
    """The member name of ``value`` in an integer enum, or ``"<ENUM>_<value>"`` for a value outside it
    (a message from a newer peer must still print)."""
    try:
        return enum_type(int(value)).name
    except ValueError:
        return f"{enum_type.__name__.upper()}_{int(value)}"
