"""A subject's Pai–Patton balance maps from its calibration trials (Pena Cabra & Watanabe 2013).

The foot geometry comes from the heel and ankle markers (median over trials); the inertia-variable
model's pendulum length l(θ) is fitted to the CoM of the subject's nominal rises (eq. 6), whose
standing length is also the simple model's length. Friction, torque limits and the position error
come from the map settings (``config/pai_patton_default.yaml``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sts_monitor.core.balance_map.length_fit import com_angle_and_length, fit_length
from sts_monitor.core.balance_map.parameters import PaiPattonParams
from sts_monitor.core.balance_map.query import BalanceMap, compute_balance_maps
from sts_monitor.core.body import anthropometrics as anth
from sts_monitor.core.calibration.pipeline import GroupResult, PreparedTrial
from sts_monitor.core.calibration.subject_preparation import SubjectParameters
from sts_monitor.core.vocabulary import STRATEGIES
from sts_monitor.errors import StsMonitorError

FootGeometry = dict[str, float]
"""heel_x, ankle_x, ankle_height, toe_x (= 0) and foot_length [m], basin coordinates
(the fields of :class:`sts_monitor.core.profile.FootGeometry`)."""


def mean_foot(trials: list[PreparedTrial]) -> FootGeometry:
    """Median foot geometry of ``trials`` (toe at the origin); raises when the markers give none."""
    keys = ("heel_x", "ankle_x", "ankle_height")
    vals = {k: [t.foot[k] for t in trials if k in t.foot] for k in keys}
    missing = [k for k, v in vals.items() if not v]
    if missing:
        raise StsMonitorError(f"foot geometry unknown: the heel/ankle markers give no {missing}")
    foot = {k: float(np.median(v)) for k, v in vals.items()}
    foot["toe_x"] = 0.0
    foot["foot_length"] = foot["toe_x"] - foot["heel_x"]
    return foot


def fit_maps(groups: Mapping[str, GroupResult], params: SubjectParameters, settings: Mapping[str, Any]
             ) -> tuple[dict[str, BalanceMap], FootGeometry]:
    """Pai–Patton maps of one subject with l(θ) fitted to its nominal trials (Pena Cabra 2013 eq. 6).

    Returns the maps per model (``simple``, ``inertia_variable``; the l(θ) fit in their ``info``)
    and the foot geometry they were computed with.
    """
    trials = [t for st in STRATEGIES if st in groups for t in groups[st].trials]
    nominal = [t for t in trials if t.condition == "nominal" and t.success] or [t for t in trials if t.success]
    if not nominal:
        raise StsMonitorError("no successful trials for the l(theta) fit")
    foot = mean_foot(nominal)
    m, h = params.mass_kg, params.height_m
    m_feet = 2 * anth.segment_mass_fraction("foot", params.sex) * m
    ankle = (foot["ankle_x"], foot["ankle_height"])
    th, ln = [], []
    for t in nominal[:5] if any(x.strategy == "N" for x in nominal) else nominal:
        k = t.kin
        assert t.segment is not None
        sel = (k.t >= t.segment.start) & (k.t <= t.segment.start + t.segment.T)
        a, b = com_angle_and_length(k.pos[sel, 0], k.pos[sel, 1], ankle[0], ankle[1])
        th.append(a)
        ln.append(b)
    fit = fit_length(np.concatenate(th), np.concatenate(ln))
    fl = -foot["heel_x"]
    pp = PaiPattonParams(
        body_mass=m - m_feet, body_height=h, foot_length=fl, heel_to_ankle=foot["ankle_x"] - foot["heel_x"],
        ankle_height=max(foot["ankle_height"], 0.0), foot_mass=m_feet,
        foot_com_anterior=0.5 * fl - (foot["ankle_x"] - foot["heel_x"]),
        friction_coefficient=float(settings.get("friction_coefficient", 0.8)),
        max_plantarflexion=float(settings.get("torque_limits", {}).get("plantarflexion", 150.0)),
        max_dorsiflexion=float(settings.get("torque_limits", {}).get("dorsiflexion", 40.0)),
        simple_length=float(fit.standing_length),
        position_error=float(settings.get("position_error", 0.015)))
    return compute_balance_maps(pp, fit.length, info={"length_fit": fit.to_dict()}), foot
