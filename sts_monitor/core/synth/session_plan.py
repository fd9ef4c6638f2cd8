"""The plan of a simulated session: subjects and their trials, drawn reproducibly from a seed.

The protocol of Holmes et al. 2020 §2.1.1 per subject and strategy: nominal trials, foot-shift
trials (feet moved in 0.05 m steps) and cable pulls at three force levels, half forward and half
backward, in random order. Every random draw comes from a numpy Generator whose SeedSequence is
spawned from the session seed and the (subject, strategy, trial) indices, so a trial's draws do
not depend on how many other trials the session has.

Two seeds. ``seed`` draws the subjects; ``trial_seed`` (default: ``seed``) draws everything of
the trials — pull order, tempo, quiet lead-in, pull timing and force, reaction time, and, in the
session writer, marker noise and dropouts. The same ``seed`` with another ``trial_seed`` is a
second session of the *same* subjects with other trial draws: a held-out test session for a
profile calibrated on the first (nominal motions are per subject, so they are shared and cached).

Tempo, between and within subjects. Holmes's trial times (trials.csv) spread both between subjects
(log SD of the subject means: N 0.147, MT 0.143, QS 0.304) and within a subject (mean log SD of one
subject's trials: N 0.100, MT 0.093, QS 0.253). Between subjects the bodies alone spread the
optimised durations by only a few per cent, so each subject draws a pace per strategy
(``SubjectSpec.pace``: log-normal, median 1, sigma ``PACE_SIGMA`` = Holmes's between-subject log SD):
the duration the subject prefers relative to the cohort's. It enters the subject's own optimisation
(:func:`motion_cost.strategy_weights`), so a brisk subject has an optimal brisk motion within
their strength, not a slow motion played fast. Within a subject each trial stretches the optimised
motion in time by a log-normal factor of mean 1 (``TEMPO_SIGMA`` = Holmes's within-subject log SD),
clipped to ``TEMPO_RANGE``.
Reaction time: each trial draws the subject's reaction to a loss of balance (the delay before it
steps or gives up the rise; ``perturbed_trial`` module notes) log-normally around the median
``perturbed_trial.OutcomeRules.reaction_time`` (0.2 s) with sigma ``REACTION_SIGMA`` = 0.2, a
trial-to-trial coefficient of variation of ~20 %, clipped to ``REACTION_RANGE``.

Durations and accelerations come from the optimisation and are compared with Table 1 (N 1.25 s,
MT 1.13 s, QS 2.23 s) rather than forced to it.

References
----------
Holmes P.D. et al. (2020) R. Soc. Open Sci. 7:191410, §2.1.1, Table 1, Appendix A.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from collections.abc import Callable

import numpy as np

from sts_monitor.core.rig import cable_pull as cp
from sts_monitor.errors import StsMonitorError
from sts_monitor.core.vocabulary import STRATEGIES

#: Table 1 of Holmes et al. 2020: trial time mean and standard deviation [s].
TABLE1_TRIAL_TIME: dict[str, tuple[float, float]] = {"N": (1.25, 0.23), "MT": (1.13, 0.21), "QS": (2.23, 0.89)}
#: Table 1: perturbation onset mean and standard deviation [%STS as a fraction].
TABLE1_PERT_ONSET: dict[str, tuple[float, float]] = {"N": (0.50, 0.10), "MT": (0.47, 0.11), "QS": (0.51, 0.17)}
#: Norman-Gerum & McPhee's chairs [m] (the seat study); a session's stools are per subject (thighs horizontal).
SEAT_HEIGHTS: tuple[float, ...] = (0.42, 0.46, 0.51)
#: Log-normal sigma of the trial-to-trial tempo factor per strategy (Holmes trials.csv, within subjects).
TEMPO_SIGMA: dict[str, float] = {"N": 0.100, "MT": 0.093, "QS": 0.253}
TEMPO_RANGE: tuple[float, float] = (0.75, 1.8)
#: Log-normal sigma of a subject's pace per strategy (Holmes trials.csv, log SD of the subject means).
PACE_SIGMA: dict[str, float] = {"N": 0.147, "MT": 0.143, "QS": 0.304}
PACE_RANGE: tuple[float, float] = (0.6, 1.8)
REACTION_MEDIAN = 0.2  # [s], = perturbed_trial.OutcomeRules.reaction_time
REACTION_SIGMA = 0.2
REACTION_RANGE: tuple[float, float] = (0.12, 0.4)  # [s]


class SessionPlanError(StsMonitorError):
    """A session configuration that cannot be planned."""


@dataclass(frozen=True)
class SubjectSpec:
    """A simulated subject."""

    subject: str
    sex: str
    height: float
    mass: float
    strength: float  # strength factor (1 = typical)
    seat_height: float
    force_factor: float  # per-subject calibration of the pull levels (Holmes App. A)
    age: float = 25.0  # [years]: strength by age (Holmes's subjects were 18-32)
    pace: tuple[float, float, float] = (1.0, 1.0, 1.0)  # preferred relative duration per strategy (N, MT, QS)

    def pace_of(self, strategy: str) -> float:
        """The subject's pace for a strategy (1 = the cohort's median duration)."""
        return float(self.pace[STRATEGIES.index(strategy)])


@dataclass(frozen=True)
class PlannedTrial:
    """One trial of the plan (everything except the simulated motion)."""

    trial_id: str
    subject: str
    strategy: str
    condition: str  # "nominal", "foot_shift" or "cable_pull"
    index: int  # running number within (subject, strategy, condition), from 1
    foot_shift: float = 0.0  # [m], forward positive
    level: str = ""  # "low", "medium", "high" for pulls
    direction: str = ""  # "forward", "backward" for pulls
    peak_force: float = 0.0  # [N]
    pull_percent: float = float("nan")  # planned onset as a fraction of the trial time
    tempo: float = 1.0  # time stretch of the nominal motion (true T = tempo x nominal T)
    pre: float = 0.8  # quiet sitting before the rise [s]
    reaction_time: float = REACTION_MEDIAN  # loss of balance -> step or give up the rise [s]


@dataclass
class SessionConfig:
    """What to simulate. Counts are per subject and strategy."""

    seed: int = 0
    n_subjects: int = 2
    strategies: tuple[str, ...] = STRATEGIES
    n_nominal: int = 5
    foot_shifts: tuple[float, ...] = (-0.10, -0.05, 0.05, 0.10)
    levels: tuple[str, ...] = ("low", "medium", "high")
    pulls_per_direction: int = 3
    seat_height: float | None = None  # None: per subject, the listed height nearest thighs-horizontal
    subjects: tuple[SubjectSpec, ...] = field(default_factory=tuple)  # explicit subjects override n_subjects
    trial_seed: int | None = None  # seed of the trial draws (module docstring); None: ``seed``

    @property
    def trial_draw_seed(self) -> int:
        """The seed every per-trial draw comes from: ``trial_seed``, or ``seed`` when it is None."""
        return self.seed if self.trial_seed is None else int(self.trial_seed)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["strategies"] = list(self.strategies)
        return d


def _rng(seed: int, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=tuple(int(k) for k in key)))


def draw_subjects(config: SessionConfig, thighs_horizontal: Callable[[str, float, float], float] | None = None) -> list[SubjectSpec]:
    """Subjects drawn like Holmes's cohort (height 1.70 +- 0.12 m, mass 65.4 +- 10.2 kg, 3 F / 8 M)."""
    if config.subjects:
        return list(config.subjects)
    if config.n_subjects < 1:
        raise SessionPlanError(f"n_subjects must be >= 1, got {config.n_subjects}")
    out = []
    for i in range(config.n_subjects):
        r = _rng(config.seed, 0, i)
        sex = "F" if r.random() < 3.0 / 11.0 else "M"
        height = float(np.clip(r.normal(1.64 if sex == "F" else 1.73, 0.07), 1.50, 1.92))
        bmi = float(np.clip(r.normal(22.3, 2.0), 18.5, 28.0))
        mass = round(bmi * height * height, 1)
        strength = float(np.clip(r.normal(1.0, 0.1), 0.75, 1.3))
        force_factor = float(np.clip(r.normal(1.0, 0.06), 0.85, 1.15))
        seat = _seat_for(config, sex, height, mass, thighs_horizontal)
        out.append(SubjectSpec(f"S{i + 1:02d}", sex, round(height, 3), mass, round(strength, 3), seat, round(force_factor, 3),
                               pace=_draw_pace(r)))
    return out


def _draw_pace(r: np.random.Generator) -> tuple[float, float, float]:
    """A subject's pace per strategy, drawn after its other draws (so these do not move)."""
    return tuple(round(float(np.clip(np.exp(r.normal(0.0, PACE_SIGMA[st])), *PACE_RANGE)), 4)
                 for st in STRATEGIES)  # type: ignore[return-value]


def _seat_for(config: SessionConfig, sex: str, height: float, mass: float,
              thighs_horizontal: Callable[[str, float, float], float] | None) -> float:
    """The stool of a subject: ``config.seat_height`` if set, else adjusted so the thighs are horizontal
    (Holmes et al. 2020 §2.1.1), to the centimetre."""
    if config.seat_height is not None:
        return float(config.seat_height)
    target = 0.40 + 0.24 * (height - 1.70) if thighs_horizontal is None else thighs_horizontal(sex, height, mass)
    return round(float(target), 2)


def measured_subjects(config: SessionConfig, measured: "list[tuple[str, str, float, float]]",
                      thighs_horizontal: Callable[[str, float, float], float] | None = None) -> tuple[SubjectSpec, ...]:
    """Subjects with measured (id, sex, stature, mass), e.g. Holmes et al.'s eleven (subjects.json).

    Strength and pull-force factors are drawn from the session seed as for drawn subjects (their own
    stream, so a measured cohort does not shift the draws of a drawn one); the stool as for drawn
    subjects (:func:`draw_subjects`).
    """
    out = []
    for i, (sid, sex, height, mass) in enumerate(measured):
        r = _rng(config.seed, 3, i)
        strength = float(np.clip(r.normal(1.0, 0.1), 0.75, 1.3))
        force_factor = float(np.clip(r.normal(1.0, 0.06), 0.85, 1.15))
        seat = _seat_for(config, sex, float(height), float(mass), thighs_horizontal)
        out.append(SubjectSpec(str(sid), sex, round(float(height), 4), round(float(mass), 2), round(strength, 3), seat,
                               round(force_factor, 3), pace=_draw_pace(r)))
    return tuple(out)


def plan_trials(config: SessionConfig, subject: SubjectSpec, subject_index: int) -> list[PlannedTrial]:
    """All trials of one subject, strategies in the configured order, pulls in random order."""
    trials: list[PlannedTrial] = []
    for si, strategy in enumerate(config.strategies):
        if strategy not in TABLE1_TRIAL_TIME:
            raise SessionPlanError(f"unknown strategy {strategy!r}; expected one of {STRATEGIES}")
        sigma = TEMPO_SIGMA[strategy]
        specs: list[dict] = [{"condition": "nominal"} for _ in range(config.n_nominal)]
        specs += [{"condition": "foot_shift", "foot_shift": s} for s in config.foot_shifts]
        pulls = [
            {"condition": "cable_pull", "level": lv, "direction": d}
            for lv in config.levels
            for d in cp.DIRECTIONS
            for _ in range(config.pulls_per_direction)
        ]
        order = _rng(config.trial_draw_seed, 1, subject_index, si).permutation(len(pulls))
        specs += [pulls[k] for k in order]
        counters: dict[str, int] = {}
        for ti, sp in enumerate(specs):
            r = _rng(config.trial_draw_seed, 2, subject_index, si, ti)
            cond = sp["condition"]
            counters[cond] = counters.get(cond, 0) + 1
            tempo = float(np.clip(np.exp(r.normal(-0.5 * sigma * sigma, sigma)), *TEMPO_RANGE))
            pre = float(r.uniform(0.5, 0.9))
            extra: dict = {}
            if cond == "cable_pull":
                pm, ps = TABLE1_PERT_ONSET[strategy]
                extra["pull_percent"] = float(np.clip(r.normal(pm, ps), 0.15, 0.9))
                extra["peak_force"] = round(
                    cp.peak_for_level(sp["level"], subject.mass, subject.force_factor * float(r.normal(1.0, 0.05))), 2
                )
                tag = f"pull_{sp['level']}_{sp['direction'][:3]}"
            elif cond == "foot_shift":
                tag = f"shift_{int(round(sp['foot_shift'] * 100)):+d}cm"
            else:
                tag = "nominal"
            tid = f"{subject.subject}_{strategy}_{tag}_{counters[cond]:02d}"
            # drawn last, so the earlier draws of the trial do not depend on it
            react = float(np.clip(REACTION_MEDIAN * np.exp(r.normal(0.0, REACTION_SIGMA)), *REACTION_RANGE))
            trials.append(
                PlannedTrial(
                    tid, subject.subject, strategy, cond, counters[cond],
                    foot_shift=float(sp.get("foot_shift", 0.0)), level=sp.get("level", ""),
                    direction=sp.get("direction", ""), tempo=round(tempo, 4), pre=round(pre, 4),
                    reaction_time=round(react, 4), **extra,
                )
            )
    return trials
