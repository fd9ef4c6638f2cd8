"""The published figures the synthesiser is compared with: Holmes et al. 2020 and Norman-Gerum & McPhee.

Holmes et al. 2020 (R. Soc. Open Sci. 7:191410): Table 1 (per strategy: trials, pulls, steps, sits,
trial time, perturbation onset, step and sit %STS), §3 / Fig. 8 (minimum and maximum horizontal CoM
acceleration of successful trials), Table 3 (pulls and failures per force level), and the per-trial
outcomes of the published data set (doi 10.7302/mhjr-k798, ``trials.csv``, InputBounds rows): the
pull direction of every cable-pull trial is the first word of its ``notes`` column ("front"/"forward"
or "back"), its outcome the ``label`` (4 success, 6 step, 7 sit); the direction tallies below were
counted from that file.

Norman-Gerum & McPhee (J. Biomech. Eng.): the optimal natural rise of their 1.65 m female model from
a 46 cm chair lasts 1.24 s (from a 3.96 s initial motion); standing is reached within 1.5 s from all
three chairs (42, 46, 51 cm); cost, peak hip flexion (Fig. 8) and peak hip-flexion angular velocity
(Fig. 9) rise as the seat is lowered.
"""

from __future__ import annotations

from dataclasses import dataclass


LEVELS: tuple[str, ...] = ("low", "medium", "high")
DIRECTIONS: tuple[str, ...] = ("forward", "backward")


@dataclass(frozen=True)
class Table1Row:
    """One strategy of Holmes et al. 2020 Table 1 (means and standard deviations over all its trials)."""

    trials: int
    pulls: int
    steps: int
    sits: int
    trial_time_s: tuple[float, float]
    pert_onset: tuple[float, float]  # fraction of the trial time (%STS / 100)
    step_percent: tuple[float, float]  # failure onset, fraction of the trial time
    sit_percent: tuple[float, float]


TABLE1: dict[str, Table1Row] = {
    "N": Table1Row(326, 197, 42, 29, (1.25, 0.23), (0.50, 0.10), (1.07, 0.21), (0.96, 0.15)),
    "MT": Table1Row(322, 198, 40, 19, (1.13, 0.21), (0.47, 0.11), (1.14, 0.33), (0.99, 0.15)),
    "QS": Table1Row(300, 196, 39, 29, (2.23, 0.89), (0.51, 0.17), (0.95, 0.21), (0.85, 0.20)),
}

#: §3 and Fig. 8: minimum and maximum horizontal CoM acceleration of successful trials [m/s^2].
FIG8_ACC_X: dict[str, tuple[float, float]] = {"N": (-1.3, 1.5), "MT": (-2.1, 2.2), "QS": (-0.8, 0.6)}

#: Table 3: cable pulls and failures (steps + sits) per force level, all strategies together.
TABLE3_PULLS: dict[str, tuple[int, int]] = {"low": (196, 20), "medium": (197, 65), "high": (198, 113)}

#: trials.csv (InputBounds rows): cable pulls, steps and sits per strategy and pull direction.
TRIALS_BY_DIRECTION: dict[str, dict[str, tuple[int, int, int]]] = {
    "N": {"forward": (99, 17, 1), "backward": (98, 25, 28)},
    "MT": {"forward": (98, 21, 0), "backward": (100, 19, 19)},
    "QS": {"forward": (98, 20, 0), "backward": (98, 19, 29)},
}

#: trials.csv: pull onset -> failure stamp [s], median, 10th and 90th percentile, per strategy and kind:
#: (step or sit %STS - first perturbation %STS) x trial time over the InputBounds rows.
FAILURE_DELAY_S: dict[str, dict[str, tuple[float, float, float]]] = {
    "N": {"step": (0.54, 0.43, 0.90), "sit": (0.47, 0.35, 0.67)},
    "MT": {"step": (0.67, 0.43, 1.10), "sit": (0.50, 0.39, 0.62)},
    "QS": {"step": (0.58, 0.42, 1.12), "sit": (0.52, 0.40, 0.65)},
}

#: Appendix A / Fig. 12: average peak cable force per level as a fraction of body weight.
PEAK_FORCE_BW: dict[str, float] = {"low": 0.22, "medium": 0.32, "high": 0.37}

#: Holmes et al. 2020 §2.1.3: every foot-shift trial of the data set is a success.
FOOT_SHIFT_FAILURES = 0


def failure_rate_per_level() -> dict[str, float]:
    """Table 3 as failure fractions per level (low 0.102, medium 0.330, high 0.571)."""
    return {lv: f / n for lv, (n, f) in TABLE3_PULLS.items()}


def direction_rates() -> dict[str, dict[str, dict[str, float]]]:
    """trials.csv as step and sit fractions of the pulls per strategy and direction."""
    return {st: {d: {"step": s / n, "sit": t / n} for d, (n, s, t) in rows.items()}
            for st, rows in TRIALS_BY_DIRECTION.items()}


#: Norman-Gerum & McPhee: seat heights studied [m] and the optimal 46 cm rise [s].
NG_SEATS: tuple[float, ...] = (0.42, 0.46, 0.51)
NG_DURATION_46CM_S = 1.24
NG_INITIAL_DURATION_46CM_S = 3.96
NG_MAX_DURATION_S = 1.5
NG_BODY: tuple[str, float, float] = ("F", 1.65, 60.0)  # the seat study's body here (their female model)
