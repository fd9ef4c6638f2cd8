"""Replay the calibration trials through the live monitor and learn its online calibration.

After the basins are fitted (offline states), ``sts-monitor fit`` runs every calibration trial
through the very objects the live nodes run: the causal CoM estimator
(:class:`~sts_monitor.core.body.online_com.OnlineComEstimator`) on the markers and the
:class:`~sts_monitor.core.live.monitor.BalanceMonitor` with the new profile, the cable force fed
as the node does, the strategy set per trial (the operator's SetStrategy) and each trial announced
as a lab TRIAL_START. From what the monitor judged while each trial was rising, per strategy:

* the per-set dilation that keeps the successes' online states inside the basin
  (:func:`~sts_monitor.core.calibration.online_dilation.dilation_factors`; only samples before a
  failure's onset are kept, and only successes set the factors);
* the share of the rise above which a backward exit is a step rather than a sit
  (:func:`step_height`), from the first basin exit of each backward failure.

Trials are replayed on a clock of their own (each starts 100 s after the previous one), so the
monitor sees every trial from a seated rest as live. Seat forces are not part of the calibration
input (:class:`~sts_monitor.core.calibration.pipeline.TrialInput`); seat-off is kinematic here, which
only changes when the Pai–Patton map starts to count.

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, §2.1.3, eq. (2.16), §2.5.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.body.online_com import OnlineComEstimator, SampleStatus
from sts_monitor.core.basin.stability_basin import LiveBasin
from sts_monitor.core.calibration.online_dilation import JudgedTrial, debounced, dilation_factors
from sts_monitor.core.calibration.pipeline import TrialInput
from sts_monitor.core.live.monitor import BalanceMonitor, BalanceSample, MonitorConfig
from sts_monitor.core.profile import OnlineCalibration
from sts_monitor.core.live.risk import Failure, exit_direction
from sts_monitor.core.profile import SubjectProfile
from sts_monitor.errors import StsMonitorError

FloatArray = NDArray[np.float64]

TRIAL_SPACING_NS = 100_000_000_000
"""Each replayed trial starts this long after the previous one on the replay clock."""


@dataclass(frozen=True)
class ReplayedTrial:
    """One calibration trial as the monitor judged it."""

    trial_id: str
    strategy: str
    outcome: str            # success | step | sit
    failure_ns: int | None  # failure onset on the replay clock (None for successes)
    rising: list[BalanceSample]  # the states judged while rising, before the failure onset

    @property
    def success(self) -> bool:
        return self.outcome == "success"


def replay_trial(monitor: BalanceMonitor, estimator: OnlineComEstimator, trial: TrialInput, start_ns: int,
                 failure_s: float | None) -> ReplayedTrial:
    """Feed one trial (markers, toe, cable force) to ``monitor``; keep its rising states."""
    t = np.asarray(trial.marker_t, dtype=float)
    stamps = start_ns + np.round(t * 1e9).astype(np.int64)
    names = list(trial.markers)
    cable = (np.interp(t, trial.cable_t, trial.cable_fx) if np.asarray(trial.cable_t).size else None)
    fail_ns = None if failure_s is None or not math.isfinite(failure_s) else start_ns + int(round(failure_s * 1e9))
    try:
        monitor.set_strategy(trial.strategy)
    except StsMonitorError:
        return ReplayedTrial(trial.trial_id, trial.strategy, trial.outcome, fail_ns, [])
    monitor.on_trial_start(start_ns, trial.trial_id)
    rising: list[BalanceSample] = []
    for i in range(t.size):
        ns = int(stamps[i])
        frame = {n: (trial.markers[n][i] if trial.visible[n][i] else None) for n in names}
        toe = frame.get("toe")
        if toe is not None and np.all(np.isfinite(toe)):
            monitor.on_toe(ns, float(toe[0]))
        e = estimator.update_markers(ns, frame)
        if e.status is SampleStatus.DROPPED_STAMP:
            continue
        o = monitor.on_com(ns, e.position, e.velocity, e.acceleration, e.valid, estimator.lag, trial.subject, None)
        if cable is not None:
            monitor.on_cable_force(ns, float(cable[i]))
        s = o.state
        if s is not None and s.phase == 1 and (fail_ns is None or ns < fail_ns):
            rising.append(s)
    return ReplayedTrial(trial.trial_id, trial.strategy, trial.outcome, fail_ns, rising)


def step_height(trials: Sequence[ReplayedTrial], basin: LiveBasin, dilation: FloatArray, enter: int,
                heights: tuple[float, float]) -> list[tuple[float, bool]]:
    """(share of the rise, ended in a step) at the first predicted exit of each backward failure.

    The first exit is where the gauge divided by the set's dilation has stayed above 1 for
    ``enter`` samples (what the monitor with this online calibration will alarm on); it is a
    backward exit when :func:`~sts_monitor.core.live.risk.exit_direction` says SIT there. The share
    of the rise is ``(r_y - seated) / (standing - seated)`` with the template's heights.
    """
    lo, hi = heights
    pts: list[tuple[float, bool]] = []
    for tr in trials:
        if tr.success or not tr.rising:
            continue
        k = np.array([s.basin_step for s in tr.rising])
        g = np.array([s.basin_gauge for s in tr.rising]) / dilation[np.clip(k, 0, len(dilation) - 1)]
        over = debounced(g, enter) > 1.0
        if not over.any():
            continue
        s = tr.rising[int(np.argmax(over))]
        x = np.asarray(s.normalized_state, dtype=float)
        kk = int(np.clip(s.basin_step, 0, basin.n_sets - 1))
        if exit_direction(x, basin.centers[kk], basin.halfwidths[kk]) is Failure.SIT:
            pts.append(((x[2] - lo) / max(1e-6, hi - lo), tr.outcome == "step"))
    return pts


def _threshold(pts: list[tuple[float, bool]]) -> float:
    """The share of the rise that best separates backward steps (above) from sits (below): the
    midpoint that classifies most points right, the highest such one on a tie; 2.0 (never a step)
    when no step is among them or predicting none is as good."""
    steps = [h for h, is_step in pts if is_step]
    if not steps:
        return 2.0
    hs = sorted({h for h, _ in pts})
    cands = [hs[0] - 1e-3] + [(a + b) / 2 for a, b in zip(hs, hs[1:])] + [hs[-1] + 1e-3]
    best, best_ok = 2.0, sum(not s for _, s in pts)  # never STEP
    for c in cands:
        ok = sum((h >= c) == s for h, s in pts)
        if ok > best_ok or (ok == best_ok and c > best and best < 2.0):
            best, best_ok = c, ok
    return float(best)


def calibrate_online(profile: SubjectProfile, trials: Sequence[TrialInput], outcomes: dict[str, tuple[str, float | None]],
                     make_estimator: Callable[[], OnlineComEstimator], config: MonitorConfig,
                     controller: str = "inputbounds") -> tuple[SubjectProfile, list[ReplayedTrial]]:
    """The profile with each strategy's :class:`OnlineCalibration` (module docstring).

    Parameters
    ----------
    profile : SubjectProfile
        Freshly fitted (no online calibration yet: the replay judges with the plain basins).
    trials : TrialInput sequence
        The subject's calibration trials.
    outcomes : dict
        trial id -> (outcome ``success | step | sit``, failure onset [s on the trial clock] or None),
        as the calibration determined them.
    make_estimator : callable
        A fresh estimator configured as the live com_estimator.
    config : MonitorConfig
        The live balance_monitor's configuration.
    """
    plain = dataclasses.replace(profile, strategies={k: dataclasses.replace(v, online=None)
                                                     for k, v in profile.strategies.items()})
    usable = [tr for tr in trials if tr.strategy in plain.strategies and tr.trial_id in outcomes
              and controller in plain.strategies[tr.strategy].basins]
    if not usable:
        return profile, []
    monitor = BalanceMonitor(plain, usable[0].strategy, dataclasses.replace(config, controller=controller))
    replayed = []
    for i, tr in enumerate(usable):
        outcome, fail_s = outcomes[tr.trial_id]
        replayed.append(replay_trial(monitor, make_estimator(), dataclasses.replace(tr, outcome=outcome),
                                     (i + 1) * TRIAL_SPACING_NS, fail_s))
    enter = max(1, int(round(config.risk.enter_s * 480.0)))

    dilations: dict[str, FloatArray] = {}
    pts: list[tuple[float, bool]] = []
    for name, sp in plain.strategies.items():
        mine = [r for r in replayed if r.strategy == name]
        if not mine:
            continue
        jts = [JudgedTrial(np.array([s.basin_step for s in r.rising], dtype=np.intp),
                           np.array([s.basin_gauge for s in r.rising]), r.success) for r in mine]
        dilations[name] = dilation_factors(jts, sp.basins[controller].n_sets, enter=enter)
        basin, seg = monitor.prepared(name)
        pts += step_height(mine, basin, dilations[name], enter, (seg.seated_height, seg.stand_height))
    # the mode threshold pools the strategies: shares of the rise are comparable, few failures each
    h = _threshold(pts)
    new = {name: (dataclasses.replace(sp, online=OnlineCalibration(dilations[name], controller, h))
                  if name in dilations else sp) for name, sp in plain.strategies.items()}
    return dataclasses.replace(profile, strategies=new), replayed
