"""One subject's profile from its segmented calibration trials: basins per strategy, maps, foot and origin.

:func:`fit_subject` fits, per strategy, the target set, the controllers and the Stability Basins of
the successful trials (Holmes et al. 2020 §2.3-2.4, :func:`~sts_monitor.core.calibration.pipeline.fit_basins`),
keeps the strategy's segmentation template (Appendix B), fits the Pai–Patton maps
(:func:`~sts_monitor.core.calibration.map_fit.fit_maps`) and takes the foot geometry and the lab
position of the basin origin from the nominal trials. What cannot be fitted is named in the
returned problems; the profile holds what could. It is the unit of work of the fit's process pool.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sts_monitor.core.balance_map.query import BalanceMap
from sts_monitor.core.calibration.map_fit import fit_maps, mean_foot
from sts_monitor.core.calibration.pipeline import FitSettings, FittedBasins, GroupResult, fit_basins
from sts_monitor.core.calibration.subject_preparation import SubjectParameters
from sts_monitor.core.profile import FootGeometry, StrategyProfile, SubjectProfile
from sts_monitor.errors import StsMonitorError


@dataclass
class SubjectFit:
    """The task of :func:`fit_subject`: one subject's segmented trials per strategy and the fit settings."""

    subject: str
    groups: dict[str, GroupResult]
    params: SubjectParameters
    basins: tuple[str, ...]  # controllers to build basins for
    max_order: float  # zonotope order bound
    maps: bool  # also fit the Pai-Patton maps
    provenance: dict[str, Any] = field(default_factory=dict)  # filled in: strategies, problems
    map_settings: Mapping[str, Any] = field(default_factory=dict)  # config/pai_patton_default.yaml


@dataclass
class FittedSubject:
    """:func:`fit_subject`'s result: the profile (possibly without strategies) and the problems met."""

    subject: str
    profile: SubjectProfile
    problems: list[str]


def _strategy_profile(task: SubjectFit, st: str, g: GroupResult, problems: list[str]) -> StrategyProfile | None:
    """Basins of one strategy's successes with its template; None (and a problem) when no basin could be
    fitted or the strategy has no template."""
    succ = [t for t in g.trials if t.success]
    try:
        fb: FittedBasins = fit_basins(succ, task.params.mass_kg,
                                      FitSettings(max_order=task.max_order, controllers=task.basins))
    except StsMonitorError as exc:
        problems.append(f"subject {task.subject} strategy {st}: no basins ({exc})")
        return None
    for name, err in fb.info.get("errors", {}).items():
        problems.append(f"subject {task.subject} strategy {st}: the {name} basin failed ({err})")
    if g.template is None:
        problems.append(f"subject {task.subject} strategy {st}: no segmentation template")
        return None
    task.provenance.setdefault("strategies", {})[st] = {
        "trials": [t.trial_id for t in g.trials], "successes": [t.trial_id for t in succ],
        "segments": {t.trial_id: [round(t.segment.start, 5), round(t.segment.T, 5)] for t in g.trials if t.segment},
        "lqr_q": fb.info.get("lqr_q"), "lqr_r": fb.info.get("lqr_r")}
    return StrategyProfile(strategy=st, template=g.template, basins=dict(fb.basins), n_trials=len(succ))


def _maps_and_foot(task: SubjectFit, problems: list[str]) -> tuple[dict[str, BalanceMap], FootGeometry]:
    """The maps (when asked and possible) and the foot geometry (zeros, and a problem, when unknown)."""
    map_dict: dict[str, BalanceMap] = {}
    foot = None
    if task.maps:
        try:
            map_dict, foot = fit_maps(task.groups, task.params, task.map_settings)
        except StsMonitorError as exc:
            problems.append(f"subject {task.subject}: no Pai-Patton maps ({exc})")
    if foot is None:
        all_trials = [t for g in task.groups.values() for t in g.trials]
        try:
            foot = mean_foot([t for t in all_trials if t.condition == "nominal"] or all_trials)
        except StsMonitorError as exc:
            problems.append(f"subject {task.subject}: {exc}")
            foot = {"foot_length": 0.0, "heel_x": 0.0, "toe_x": 0.0, "ankle_x": 0.0, "ankle_height": 0.0}
    return map_dict, FootGeometry(**foot)


def fit_subject(task: SubjectFit) -> FittedSubject:
    """The profile of one subject (runs in a worker); see the module docstring."""
    problems: list[str] = []
    strategies = {}
    for st, g in sorted(task.groups.items()):
        sp = _strategy_profile(task, st, g, problems)
        if sp is not None:
            strategies[st] = sp
    map_dict, foot = _maps_and_foot(task, problems)
    all_trials = [t for g in task.groups.values() for t in g.trials]
    nominal = [t for t in all_trials if t.condition == "nominal"] or all_trials
    origin = tuple(np.median([t.origin_lab for t in nominal], axis=0)) if nominal else (0.0, 0.0)
    task.provenance["problems"] = problems
    prof = SubjectProfile(subject=task.subject, mass_kg=task.params.mass_kg, height_m=task.params.height_m,
                          sex=task.params.sex, foot=foot, origin_lab=(float(origin[0]), float(origin[1])),
                          strategies=strategies, maps=map_dict, provenance=task.provenance)
    return FittedSubject(task.subject, prof, problems)
