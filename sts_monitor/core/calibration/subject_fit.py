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
from numpy.typing import NDArray

from sts_monitor.core.balance_map.query import BalanceMap
from sts_monitor.core.basin.stability_basin import StabilityBasin
from sts_monitor.core.calibration.fit_checks import check_training_trials, what_can_be_estimated
from sts_monitor.core.calibration.leave_one_out import eval_trial
from sts_monitor.core.calibration.map_fit import fit_maps, mean_foot
from sts_monitor.core.calibration.pipeline import FitSettings, FittedBasins, GroupResult, PreparedTrial, fit_basins
from sts_monitor.core.calibration.subject_preparation import SubjectParameters
from sts_monitor.core.profile import FootGeometry, StrategyProfile, SubjectProfile
from sts_monitor.errors import StsMonitorError

FloatArray = NDArray[np.float64]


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
    ib_slope: str = "paper"  # Input Bounds slope (FitSettings.ib_slope)
    prior_slopes: Mapping[str, FloatArray] = field(default_factory=dict)  # per strategy, with ib_slope "prior"


@dataclass
class FittedSubject:
    """:func:`fit_subject`'s result: the profile (possibly without strategies) and the problems met."""

    subject: str
    profile: SubjectProfile
    problems: list[str]
    support: list[str] = field(default_factory=list)  # what the trials support, and each basin's training check


def _strategy_profile(task: SubjectFit, st: str, g: GroupResult, problems: list[str],
                      support: list[str]) -> StrategyProfile | None:
    """Basins of one strategy's successes with its template; None (and a problem) when no basin could be
    fitted or the strategy has no template."""
    succ = [t for t in g.trials if t.success]
    where = f"subject {task.subject} strategy {st}"
    support.extend(f"{where}: {line.strip()}" for line in what_can_be_estimated(len(succ)))
    try:
        fb: FittedBasins = fit_basins(succ, task.params.mass_kg,
                                      FitSettings(max_order=task.max_order, controllers=task.basins,
                                                  ib_slope=task.ib_slope, prior_slope=task.prior_slopes.get(st)))
    except StsMonitorError as exc:
        problems.append(f"{where}: no basins ({exc})")
        return None
    for name, err in fb.info.get("errors", {}).items():
        problems.append(f"{where}: the {name} basin failed ({err})")
    basins = _usable_basins(fb, succ, where, problems, support)
    if not basins:
        problems.append(f"{where}: no usable basin")
        return None
    if g.template is None:
        problems.append(f"subject {task.subject} strategy {st}: no segmentation template")
        return None
    task.provenance.setdefault("strategies", {})[st] = {
        "trials": [t.trial_id for t in g.trials], "successes": [t.trial_id for t in succ],
        "segments": {t.trial_id: [round(t.segment.start, 5), round(t.segment.T, 5)] for t in g.trials if t.segment},
        "lqr_q": fb.info.get("lqr_q"), "lqr_r": fb.info.get("lqr_r")}
    return StrategyProfile(strategy=st, template=g.template, basins=basins, n_trials=len(succ))


def _usable_basins(fb: FittedBasins, succ: list[PreparedTrial], where: str, problems: list[str],
                   support: list[str]) -> dict[str, StabilityBasin]:
    """The basins that hold their own training trials (Holmes 2020 §2.5.3's check, the one ``evaluate``
    runs) and are not metres wide; a degenerate one is a problem and is left out of the profile."""
    checks = check_training_trials(dict(fb.basins), [eval_trial(t) for t in succ])
    usable = {}
    for name, basin in fb.basins.items():
        chk = checks[name]
        support.append(f"{where}: {chk.describe()}")
        if chk.degenerate:
            problems.append(f"{where}: the {name} basin is degenerate and NOT written to the profile "
                            f"({chk.describe()})")
        else:
            usable[name] = basin
    return usable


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
    support: list[str] = []
    strategies = {}
    for st, g in sorted(task.groups.items()):
        sp = _strategy_profile(task, st, g, problems, support)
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
    return FittedSubject(task.subject, prof, problems, support)
