"""Simulate a whole session: optimise each subject's nominal motions once, then run every trial.

Optimised nominal motions are cached per (subject, strategy, seat height) — in memory here,
on disk by the ``simulate`` command — so perturbed trials need only forward simulation. A
foot-shift trial reuses the nominal motion with the seated hip moved by the shift (not
re-optimised); the tracking controller absorbs the difference.
"""

from __future__ import annotations

from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from sts_monitor.errors import StsMonitorError
from sts_monitor.core.rig import cable_pull as cp
from sts_monitor.core.synth import perturbed_trial as pt
from sts_monitor.core.synth import session_plan as sp
from sts_monitor.core.synth import motion as mot
from sts_monitor.core.synth import optimizer as so
from sts_monitor.core.synth import three_link_model as tlm

NominalProvider = Callable[[tlm.ThreeLinkBody, sp.SubjectSpec, str], mot.MotionPaths]
#: ``(body, subject, strategy, foot_shift) -> MotionPaths`` of a foot-shift trial (raises StsMonitorError
#: when the subject cannot rise with the feet there).
ShiftedProvider = Callable[[tlm.ThreeLinkBody, sp.SubjectSpec, str, float], mot.MotionPaths]


def subject_body(subject: sp.SubjectSpec) -> tlm.ThreeLinkBody:
    """The three-link body of a simulated subject (sex, stature, mass, strength factor, age)."""
    return tlm.make_body(subject.sex, subject.height, subject.mass, subject.strength, subject.age)


def optimise_nominal(body: tlm.ThreeLinkBody, subject: sp.SubjectSpec, strategy: str, **kw: object) -> mot.MotionPaths:
    """Default provider: run :func:`sts_optimizer.optimize_sts` at the subject's seat height."""
    kw.setdefault("weights", so.strategy_weights(strategy, subject.pace_of(strategy)))
    return so.optimize_sts(body, subject.seat_height, strategy, **kw).paths  # type: ignore[arg-type]


def shifted_paths(body: tlm.ThreeLinkBody, paths: mot.MotionPaths, foot_shift: float) -> mot.MotionPaths:
    """The nominal motion re-posed for feet moved forward by ``foot_shift`` [m]: the seated hip further
    back (its height re-solved), the same standing posture, hip paths mapped affinely between the two
    (:func:`optimizer.warm_start` of the body from its own motion)."""
    if foot_shift == 0.0:
        return paths
    out = so.warm_start(paths, body, body, paths.seat_height, foot_shift)
    out.meta = dict(paths.meta, foot_shift=foot_shift)
    return out


@dataclass
class SimulatedTrial:
    """A planned trial with its body, lab foot position and simulated result."""

    plan: sp.PlannedTrial
    subject: sp.SubjectSpec
    body: tlm.ThreeLinkBody
    result: pt.TrialResult
    subject_index: int
    trial_index: int  # running index within the session

    @property
    def ankle_x(self) -> float:
        return self.plan.foot_shift


@dataclass
class SimulatedSession:
    """All trials of a session in protocol order, with the config that produced them."""

    config: sp.SessionConfig
    subjects: list[sp.SubjectSpec]
    trials: list[SimulatedTrial] = field(default_factory=list)
    nominal_durations: dict[str, float] = field(default_factory=dict)
    #: ``"S07_QS"`` -> why that subject's strategy has no nominal motion (its trials were skipped)
    skipped: dict[str, str] = field(default_factory=dict)
    #: trial id -> why a foot-shift trial was left out (no feasible motion with the feet there; Holmes
    #: et al. 2020 §2.1.3 left such foot positions out of their data set too)
    excluded: dict[str, str] = field(default_factory=dict)


def nominal_events(body: tlm.ThreeLinkBody, paths: mot.MotionPaths, dt: float = 0.005) -> mot.MotionEvents:
    """Events of a motion evaluated on a fine grid."""
    t = np.arange(0.0, mot.WINDOW + 0.5 * dt, dt)
    return mot.motion_events(mot.evaluate_motion(body, paths, t), body.ankle_height)


def simulate_session(
    config: sp.SessionConfig,
    nominal: NominalProvider | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    gains: pt.ControllerGains = pt.ControllerGains(),
    rules: pt.OutcomeRules = pt.OutcomeRules(),
    shifted: ShiftedProvider | None = None,
    workers: int = 1,
) -> SimulatedSession:
    """Plan and simulate a session.

    Parameters
    ----------
    config : SessionConfig
    nominal : callable, optional
        ``(body, subject, strategy) -> MotionPaths``; defaults to :func:`optimise_nominal`.
    progress : callable, optional
        Called as ``progress(stage, done, total)``.
    shifted : callable, optional
        ``(body, subject, strategy, foot_shift) -> MotionPaths`` of foot-shift trials; default the
        nominal motion re-posed for the feet (:func:`shifted_paths`). A foot position it refuses is
        left out (``SimulatedSession.excluded``).
    workers : int
        Processes simulating the subjects' trials (each subject's trials are one batch, the same
        computation in whichever process: the session does not depend on ``workers``). The nominal
        motions are asked for first, in this process, subject by subject.

    Returns
    -------
    SimulatedSession
    """
    nominal = nominal or optimise_nominal
    subjects = sp.draw_subjects(config, lambda sex, h, m: mot.thighs_horizontal_seat_height(tlm.make_body(sex, h, m)))
    session = SimulatedSession(config, subjects)
    plans = [sp.plan_trials(config, s, i) for i, s in enumerate(subjects)]
    total = sum(len(p) for p in plans)
    done = 0
    batches: list[tuple[tlm.ThreeLinkBody, list[pt.TrialSpec], list[sp.PlannedTrial]]] = []
    for subject, trials in zip(subjects, plans):
        specs, kept, skipped = _subject_trials(session, subject, trials, nominal, shifted, progress, done, total)
        done += skipped
        batches.append((subject_body(subject), specs, kept))
    k = 0
    for si, (results, (body, specs, kept)) in enumerate(zip(_simulate_batches(batches, gains, rules, workers), batches)):
        subject = subjects[si]
        for plan, res in zip(kept, results):
            session.trials.append(SimulatedTrial(plan, subject, body, res, si, k))
            k += 1
        done += len(kept)
        if progress:
            progress(f"simulated {subject.subject} ({len(specs)} trials)", done, total)
    if not session.trials:
        raise pt.TrialSimulationError(
            "no trial could be simulated: " + "; ".join(f"{k}: {v}" for k, v in session.skipped.items()))
    return session


def _subject_trials(session: SimulatedSession, subject: sp.SubjectSpec, trials: list[sp.PlannedTrial],
                    nominal: NominalProvider, shifted: ShiftedProvider | None,
                    progress: Callable[[str, int, int], None] | None, done: int, total: int
                    ) -> tuple[list[pt.TrialSpec], list[sp.PlannedTrial], int]:
    """The trial specs of one subject (its nominal motions asked for), the plans they belong to and
    how many planned trials were dropped (no nominal motion, or a foot position left out)."""
    body = subject_body(subject)
    motions: dict[str, mot.MotionPaths] = {}
    for st in session.config.strategies:
        if progress:
            progress(f"optimising {subject.subject} {st}", done, total)
        try:
            motions[st] = nominal(body, subject, st)
        except StsMonitorError as exc:  # one subject's infeasible motion must not lose the session
            session.skipped[f"{subject.subject}_{st}"] = str(exc)
            if progress:
                progress(f"skipping {subject.subject} {st}: {exc}", done, total)
            continue
        session.nominal_durations[f"{subject.subject}_{st}"] = nominal_events(body, motions[st]).duration
    dropped = sum(p.strategy not in motions for p in trials)
    specs: list[pt.TrialSpec] = []
    kept: list[sp.PlannedTrial] = []
    for plan in (p for p in trials if p.strategy in motions):
        if plan.foot_shift == 0.0:
            paths = motions[plan.strategy]
        elif shifted is None:
            paths = shifted_paths(body, motions[plan.strategy], plan.foot_shift)
        else:
            try:
                paths = shifted(body, subject, plan.strategy, plan.foot_shift)
            except StsMonitorError as exc:
                session.excluded[plan.trial_id] = str(exc)
                dropped += 1
                continue
        ev = nominal_events(body, paths)
        if not (0.3 < ev.duration < 4.5):
            raise pt.TrialSimulationError(
                f"nominal motion of {subject.subject} {plan.strategy} has duration {ev.duration:.3f} s; "
                "the optimisation failed (clear the nominal cache or change --max-degree)")
        spec = pt.TrialSpec(plan.trial_id, paths, ev, scale=plan.tempo, pre=plan.pre, reaction_time=plan.reaction_time)
        if plan.condition == "cable_pull":
            onset = spec.true_onset + plan.pull_percent * spec.true_duration
            spec.pull = cp.CablePull(round(onset, 6), plan.peak_force, plan.direction)
        specs.append(spec)
        kept.append(plan)
    return specs, kept, dropped


def _simulate_batches(batches: list[tuple[tlm.ThreeLinkBody, list[pt.TrialSpec], list[sp.PlannedTrial]]],
                      gains: pt.ControllerGains, rules: pt.OutcomeRules, workers: int) -> Iterator[list[pt.TrialResult]]:
    """Each subject's trials simulated as one batch, in order; in a pool when ``workers > 1``."""
    todo = [(body, specs) for body, specs, _ in batches]
    if workers <= 1 or sum(bool(s) for _, s in todo) <= 1:
        for body, specs in todo:
            yield pt.simulate_trials(body, specs, gains, rules) if specs else []
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(pt.simulate_trials, body, specs, gains, rules) if specs else None for body, specs in todo]
        for fut in futures:
            yield fut.result() if fut is not None else []


def _tally(trials: list[SimulatedTrial]) -> dict:
    return {
        "trials": len(trials),
        "steps": sum(t.result.outcome == "step" for t in trials),
        "sits": sum(t.result.outcome == "sit" for t in trials),
    }


#: Failure onset after the perturbation onset in Holmes et al.'s trials [s]: median, 10th and 90th
#: percentile of (step or sit %STS - first perturbation %STS) x trial time over the InputBounds
#: rows of the reference trials.csv (labels 6 = step, 7 = sit).
HOLMES_FAILURE_DELAY: dict[str, dict[str, tuple[float, float, float]]] = {
    "N": {"step": (0.54, 0.43, 0.90), "sit": (0.47, 0.35, 0.67)},
    "MT": {"step": (0.67, 0.43, 1.10), "sit": (0.50, 0.39, 0.62)},
    "QS": {"step": (0.58, 0.42, 1.12), "sit": (0.52, 0.40, 0.65)},
}


def failure_delays(session: SimulatedSession) -> dict:
    """Per strategy and failure kind: the delay from the pull onset to the STEP / SIT stamp [s]
    (count, median, 10th and 90th percentile) next to Holmes's (:data:`HOLMES_FAILURE_DELAY`)."""
    out: dict = {}
    for st in session.config.strategies:
        out[st] = {}
        for kind in ("step", "sit"):
            d = [t.result.events[kind] - t.result.spec.pull.onset for t in session.trials
                 if t.plan.strategy == st and t.result.outcome == kind and t.result.spec.pull is not None]
            row: dict = {"n": len(d)}
            if d:
                row.update(median=round(float(np.median(d)), 3), p10=round(float(np.percentile(d, 10)), 3),
                           p90=round(float(np.percentile(d, 90)), 3))
            if st in HOLMES_FAILURE_DELAY:
                row["holmes_median_p10_p90"] = list(HOLMES_FAILURE_DELAY[st][kind])
            out[st][kind] = row
    return out


def summarize(session: SimulatedSession) -> dict:
    """Counts per strategy, force level and direction, failure rates per level (Holmes Table 3:
    low 20/196, medium 65/197, high 113/198), Table-1 / Fig. 8 statistics of successful trials and
    the failure onsets after the pull (:func:`failure_delays`)."""
    out: dict = {"counts": {}, "strategies": {}, "levels": {}, "failure_delay_s": failure_delays(session)}
    for lv in ("nominal", "foot_shift", "low", "medium", "high"):
        tl = _tally([t for t in session.trials if (t.plan.level or t.plan.condition) == lv])
        tl["failure_rate"] = round((tl["steps"] + tl["sits"]) / tl["trials"], 4) if tl["trials"] else float("nan")
        out["levels"][lv] = tl
    for st in session.config.strategies:
        trials = [t for t in session.trials if t.plan.strategy == st]
        counts = {}
        for lv in ("nominal", "foot_shift", "low", "medium", "high"):
            sel = [t for t in trials if (t.plan.level or t.plan.condition) == lv]
            counts[lv] = _tally(sel)
            if lv in ("low", "medium", "high"):
                for d in cp.DIRECTIONS:
                    counts[lv][d] = _tally([t for t in sel if t.plan.direction == d])
        out["counts"][st] = counts
        ok = [t for t in trials if t.result.outcome == "success"]
        times, amin, amax = [], [], []
        for t in ok:
            r = t.result
            on, dur = r.spec.true_onset, r.spec.true_duration
            m = (r.t >= on) & (r.t <= on + dur)
            if m.sum() < 3:
                continue
            times.append(dur)
            amin.append(float(r.com_acc[m, 0].min()))
            amax.append(float(r.com_acc[m, 0].max()))
        def ms(x: list[float]) -> list[float]:
            return [float(np.mean(x)), float(np.std(x))] if x else [float("nan"), float("nan")]
        out["strategies"][st] = {
            "successful": len(ok),
            "trial_time_mean_sd": ms(times),
            "min_acc_x_mean_sd": ms(amin),
            "max_acc_x_mean_sd": ms(amax),
        }
    return out
