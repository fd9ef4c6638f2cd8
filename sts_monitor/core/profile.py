"""The subject profile (DESIGN.md §5): the typed contract between calibration, profile files and the monitor.

``sts-monitor fit`` builds a :class:`SubjectProfile` from a calibration session;
:mod:`sts_monitor.io.profile` writes it to and reads it from one versioned ``.npz`` per subject; the
live monitor (:class:`sts_monitor.core.live.monitor.BalanceMonitor`), replay and the report take it
as it is. A profile holds:

* the subject parameters: mass, height, sex, the foot geometry (:class:`FootGeometry`) and the lab
  position of the basin origin (``origin_lab``);
* per strategy (:class:`StrategyProfile`): the nominal segmentation template with ``T_nom``
  (Holmes 2020 Appendix B; :class:`~sts_monitor.core.segmentation.offline.Template`) and the
  Stability Basins by controller model
  (:class:`~sts_monitor.core.basin.stability_basin.StabilityBasin`; its per-sample form is
  ``basin.live()``);
* the Pai–Patton maps by model (Pena Cabra & Watanabe 2013, Fig. 2;
  :class:`~sts_monitor.core.balance_map.query.BalanceMap`), each carrying in ``info`` its
  parameters and the l(θ) fit (eq. 6) it was computed with;
* provenance: source bags, trial ids, software version, creation time (JSON).

Coordinates (DESIGN.md §3): basin coordinates are sagittal (x anterior, y vertical) with the origin
at the ball of the foot; a lab CoM ``(x, z)`` (REP-103) maps to ``r = (x - origin_lab[0],
z - origin_lab[1])``. Basin states are ``[r_x, T v_x, r_y, T v_y]`` at %STS ``t = τ / T``.

The dataclasses are frozen: a loaded profile is shared by the monitor's strategies and never
changed in place (build a new one with :func:`dataclasses.replace`). They do not check their
contents; :func:`sts_monitor.io.profile.save_profile` and ``load_profile`` do, naming the key.

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, §2.2.2, §2.4, Appendix B.
Pena Cabra & Watanabe (2013), Fig. 2, eq. 6.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TypeAlias

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.balance_map.query import BalanceMap
from sts_monitor.core.basin.stability_basin import StabilityBasin
from sts_monitor.core.segmentation.offline import Template

FloatArray = NDArray[np.float64]

#: Pai–Patton map models (Pena Cabra & Watanabe 2013): constant and θ-dependent pendulum length.
MAP_MODELS: tuple[str, ...] = ("simple", "inertia_variable")

#: A JSON value (provenance is free JSON).
JsonValue: TypeAlias = None | bool | int | float | str | list["JsonValue"] | dict[str, "JsonValue"]


@dataclass(frozen=True)
class FootGeometry:
    """The subject's foot in basin coordinates (x anterior from the ball of the foot), metres.

    Attributes
    ----------
    foot_length : float
        Toe to heel along x [m] (``toe_x - heel_x``); the Pai–Patton maps' position unit.
    heel_x, toe_x, ankle_x : float
        Anterior positions of the heel, toe and ankle joint [m] (heel and ankle negative).
    ankle_height : float
        Height of the ankle joint above the floor [m].
    """

    foot_length: float
    heel_x: float
    toe_x: float
    ankle_x: float
    ankle_height: float


#: Field names of :class:`FootGeometry`, in file order.
FOOT_KEYS: tuple[str, ...] = ("foot_length", "heel_x", "toe_x", "ankle_x", "ankle_height")


@dataclass(frozen=True)
class OnlineCalibration:
    """What the replay of the calibration session through the live monitor adds to a strategy's profile.

    ``sts-monitor fit`` fits the basins on offline states; it then replays the calibration trials
    through the monitor itself (the causal estimator, the online segmentation, the live basin form)
    and stores, per strategy, what the live judgement needs to match what it will see
    (:mod:`sts_monitor.core.calibration.online_dilation`):

    * ``dilation`` (S,): per basin set the factor that keeps the online states of the calibration
      successes inside (the monitor divides the live gauge of set k by ``dilation[k]``);
    * ``controller``: the basin those factors belong to (``inputbounds``);
    * ``step_height``: the share of the rise (0 seated, 1 standing: the template's heights) above
      which a backward exit predicts a step backwards rather than a sit
      (:func:`sts_monitor.core.live.risk.failure_mode`), learnt from the calibration failures; 2 (never)
      when they do not tell.

    A profile without it (older files, or a fit without ``--online``) is judged with the undilated basins.

    References
    ----------
    Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, eq. (2.16), §2.5.
    """

    dilation: FloatArray
    controller: str = "inputbounds"
    step_height: float = 2.0

    def __post_init__(self) -> None:
        d = np.asarray(self.dilation, dtype=np.float64)
        object.__setattr__(self, "dilation", d)

    def problems(self, n_sets: int) -> list[str]:
        """What makes it unusable with a basin of ``n_sets`` sets ([] if nothing)."""
        out = []
        if self.dilation.shape != (n_sets,):
            out.append(f"dilation has shape {self.dilation.shape}, the basin has {n_sets} sets")
        elif not np.all(np.isfinite(self.dilation)) or np.any(self.dilation < 1.0):
            out.append("dilation must be finite and >= 1")
        if not np.isfinite(self.step_height):
            out.append("step_height must be finite")
        return out


@dataclass(frozen=True)
class StrategyProfile:
    """What the monitor needs for one (subject, strategy): segmentation template and basins.

    Attributes
    ----------
    strategy : str
        ``N`` | ``MT`` | ``QS``.
    template : Template
        Mean nominal trajectory over %STS (Appendix B step 2): knots ``t (K,)`` in [0, 1];
        ``pos (K, 2)`` [m] basin coordinates, ``vel (K, 2)`` [m/s], ``acc (K, 2)`` [m/s²], physical
        at ``T_nom`` [s], the mean duration of the nominal trials; ``peak_ax`` [m/s²] its peak
        horizontal acceleration, the onset at ``onset_fraction`` (0.2) of it.
    basins : mapping
        Controller (``inputbounds`` | ``fffb`` | ``lqr`` | ``naive``) → its Stability Basin on
        the 0:0.005:1 grid (set k covers ``[times[k], times[k+1]]``).
    n_trials : int
        Number of successful trials the basins were fitted from.
    online : OnlineCalibration or None
        What the replay of the calibration session through the live monitor adds (issue 18: the
        per-set dilation that keeps the online states of the successes inside); None in older files.
    """

    strategy: str
    template: Template
    basins: Mapping[str, StabilityBasin] = field(default_factory=dict)
    n_trials: int = 0
    online: OnlineCalibration | None = None

    @property
    def T_nom(self) -> float:
        """Nominal duration [s] (Appendix B): ``template.T_nom``."""
        return self.template.T_nom


@dataclass(frozen=True)
class SubjectProfile:
    """One subject's calibration (DESIGN.md §5).

    Attributes
    ----------
    subject : str
        Subject id, e.g. ``S01`` (the monitor refuses data of another subject).
    mass_kg, height_m : float
        Body mass [kg] and height [m].
    sex : str
        ``F`` | ``M`` (segment tables of the CoM model).
    foot : FootGeometry
        Foot geometry [m] in basin coordinates.
    origin_lab : (float, float)
        Lab (x, z) [m] (REP-103) of the basin origin (mean initial toe/MTP marker).
    strategies : mapping
        Strategy → :class:`StrategyProfile`.
    maps : mapping
        Pai–Patton model (``simple`` | ``inertia_variable``) → its tabulated map.
    provenance : mapping
        Source bags, trial ids, software version, creation time, skipped trials (JSON).
    """

    subject: str
    mass_kg: float
    height_m: float
    sex: str
    foot: FootGeometry
    origin_lab: tuple[float, float]
    strategies: Mapping[str, StrategyProfile] = field(default_factory=dict)
    maps: Mapping[str, BalanceMap] = field(default_factory=dict)
    provenance: Mapping[str, JsonValue] = field(default_factory=dict)
