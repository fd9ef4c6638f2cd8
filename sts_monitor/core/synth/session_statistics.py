"""A simulated session's statistics beside Holmes et al.'s: what issue 16 measures the synthesiser by.

Each row names a statistic, our value, the published value (:mod:`published_statistics`), the goal
and whether it is met:

* trial time per strategy (Table 1: mean and SD over all trials of a strategy; ours: the true
  duration T of every simulated trial, and of the successful ones alone): mean within 5 %, SD within
  20 %;
* minimum and maximum horizontal CoM acceleration of successful trials between onset and standing
  (§3, Fig. 8; ours: mean over trials): the strategies in Holmes's order (MT largest, QS smallest) and
  each within 30 % of his value;
* failures (steps + sits) per pull level, all strategies (Table 3): within 5 points;
* steps and sits per strategy and pull direction as a share of the pulls (trials.csv): within 10 points;
* foot-shift failures: none (Holmes: every foot-shift trial succeeded);
* peak cable force per level as a fraction of body weight (Appendix A: about 22 / 32 / 37 %) is reported;
* pull onset (Table 1, %STS) and failure onset (trials.csv, s after the pull) are reported without a goal.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from sts_monitor.core.synth import published_statistics as ps

if TYPE_CHECKING:
    from sts_monitor.core.synth.session_simulation import SimulatedSession, SimulatedTrial

G = 9.81
MEAN_TOL = 0.05
SD_TOL = 0.20
ACC_TOL = 0.30
LEVEL_TOL = 0.05
DIRECTION_TOL = 0.10


@dataclass(frozen=True)
class Comparison:
    """One statistic: ours beside the published value, the goal, and whether it holds (None: no goal)."""

    name: str
    ours: float
    published: float
    goal: str
    met: bool | None
    n: int = 0

    def line(self) -> str:
        mark = "" if self.met is None else ("ok " if self.met else "MISS")
        return f"{mark:4s} {self.name:44s} ours {_fmt(self.ours):>8s}  published {_fmt(self.published):>8s}  {self.goal} (n={self.n})"


def _fmt(x: float) -> str:
    return "nan" if not np.isfinite(x) else f"{x:.3f}"


@dataclass(frozen=True)
class TrialRecord:
    """What the statistics need of one simulated trial (from a session or from a bench's JSON records).

    ``duration`` is the true trial time T [s]; ``acc_x_min``/``acc_x_max`` the extreme horizontal CoM
    accelerations between onset and standing [m/s^2] (nan when the window is too short);
    ``events`` the trial's event stamps [s] (``perturbation_onset``, ``step``, ``sit``, ...);
    ``body_weight`` [N].
    """

    subject: str
    strategy: str
    condition: str
    level: str
    direction: str
    outcome: str
    duration: float
    acc_x_min: float
    acc_x_max: float
    pull_percent: float
    peak_force: float
    body_weight: float
    events: dict[str, float]

    @property
    def group(self) -> str:
        """The pull level of a cable pull, else the condition (nominal, foot_shift)."""
        return self.level or self.condition


def record_of(t: "SimulatedTrial") -> TrialRecord:
    """The record of a simulated trial."""
    r = t.result
    on, dur = r.spec.true_onset, r.spec.true_duration
    m = (r.t >= on) & (r.t <= on + dur)
    lo, hi = (float(r.com_acc[m, 0].min()), float(r.com_acc[m, 0].max())) if m.sum() >= 3 else (np.nan, np.nan)
    return TrialRecord(t.subject.subject, t.plan.strategy, t.plan.condition, t.plan.level, t.plan.direction,
                       r.outcome, float(dur), lo, hi, float(t.plan.pull_percent), float(t.plan.peak_force),
                       float(t.subject.mass * G), {k: float(v) for k, v in r.events.items()})


def _close(ours: float, ref: float, tol: float) -> bool:
    return bool(np.isfinite(ours) and abs(ours - ref) <= tol * abs(ref))


def comparisons(session: "SimulatedSession") -> list[Comparison]:
    """Every statistic of the module docstring for a simulated session."""
    return record_comparisons([record_of(t) for t in session.trials], session.config.strategies)


def _mean_sd(x: list[float]) -> tuple[float, float]:
    a = np.asarray(x, dtype=float)
    return (float(a.mean()), float(a.std())) if a.size else (float("nan"), float("nan"))


def record_comparisons(trials: list[TrialRecord], strategies: tuple[str, ...]) -> list[Comparison]:
    """Every statistic of the module docstring for a list of trial records."""
    rows: list[Comparison] = []
    acc: dict[str, tuple[float, float]] = {}
    for st in strategies:
        sel = [t for t in trials if t.strategy == st]
        ok = [t for t in sel if t.outcome == "success"]
        ref = ps.TABLE1[st]
        for label, group in (("all", sel), ("successful", ok)):
            mean, sd = _mean_sd([t.duration for t in group])
            rows.append(Comparison(f"{st} trial time mean, {label} [s]", mean, ref.trial_time_s[0],
                                   f"within {MEAN_TOL:.0%}", _close(mean, ref.trial_time_s[0], MEAN_TOL), len(group)))
            rows.append(Comparison(f"{st} trial time SD, {label} [s]", sd, ref.trial_time_s[1],
                                   f"within {SD_TOL:.0%}", _close(sd, ref.trial_time_s[1], SD_TOL), len(group)))
        ranges = [(t.acc_x_min, t.acc_x_max) for t in ok if np.isfinite(t.acc_x_min)]
        amin = float(np.mean([r[0] for r in ranges])) if ranges else float("nan")
        amax = float(np.mean([r[1] for r in ranges])) if ranges else float("nan")
        acc[st] = (amin, amax)
        pub = ps.FIG8_ACC_X[st]
        rows.append(Comparison(f"{st} min a_x of successes [m/s^2]", amin, pub[0], f"within {ACC_TOL:.0%}",
                               _close(amin, pub[0], ACC_TOL), len(ranges)))
        rows.append(Comparison(f"{st} max a_x of successes [m/s^2]", amax, pub[1], f"within {ACC_TOL:.0%}",
                               _close(amax, pub[1], ACC_TOL), len(ranges)))
        pulls = [t for t in sel if t.condition == "cable_pull"]
        pct = [t.pull_percent for t in pulls]
        rows.append(Comparison(f"{st} pull onset [%STS/100]", float(np.mean(pct)) if pct else float("nan"),
                               ref.pert_onset[0], "reported", None, len(pct)))
        for direction in ps.DIRECTIONS:
            dp = [t for t in pulls if t.direction == direction]
            n_ref, s_ref, t_ref = ps.TRIALS_BY_DIRECTION[st][direction]
            for kind, k_ref in (("step", s_ref), ("sit", t_ref)):
                share = sum(t.outcome == kind for t in dp) / len(dp) if dp else float("nan")
                rows.append(Comparison(f"{st} {direction} pulls: {kind}s [share]", share, k_ref / n_ref,
                                       f"within {DIRECTION_TOL:.0%} points",
                                       bool(np.isfinite(share) and abs(share - k_ref / n_ref) <= DIRECTION_TOL), len(dp)))
        for kind in ("step", "sit"):
            dl = [t.events[kind] - t.events["perturbation_onset"] for t in pulls
                  if t.outcome == kind and "perturbation_onset" in t.events]
            rows.append(Comparison(f"{st} pull -> {kind} median [s]", float(np.median(dl)) if dl else float("nan"),
                                   ps.FAILURE_DELAY_S[st][kind][0], "reported", None, len(dl)))
    order = [s for s in ("MT", "N", "QS") if s in acc]
    if len(order) > 1:
        maxs = [acc[s][1] for s in order]
        mins = [acc[s][0] for s in order]
        held = bool(all(a > b for a, b in zip(maxs, maxs[1:])) and all(a < b for a, b in zip(mins, mins[1:])))
        rows.append(Comparison("a_x order MT > N > QS (max and |min|)", float(held), 1.0, "holds", held, len(order)))
    for lv in ps.LEVELS:
        sel = [t for t in trials if t.group == lv]
        if not sel:
            continue
        share = sum(t.outcome != "success" for t in sel) / len(sel)
        n_ref, f_ref = ps.TABLE3_PULLS[lv]
        rows.append(Comparison(f"{lv} pulls: failures [share]", share, f_ref / n_ref, f"within {LEVEL_TOL:.0%} points",
                               abs(share - f_ref / n_ref) <= LEVEL_TOL, len(sel)))
        force = float(np.mean([t.peak_force / t.body_weight for t in sel]))
        rows.append(Comparison(f"{lv} pulls: peak force [body weight]", force, ps.PEAK_FORCE_BW[lv], "reported",
                               None, len(sel)))
    shift = [t for t in trials if t.condition == "foot_shift"]
    if shift:
        nf = sum(t.outcome != "success" for t in shift)
        rows.append(Comparison("foot-shift failures [count]", float(nf), float(ps.FOOT_SHIFT_FAILURES), "none",
                               nf == ps.FOOT_SHIFT_FAILURES, len(shift)))
    nominal = [t for t in trials if t.condition == "nominal"]
    if nominal:
        nf = sum(t.outcome != "success" for t in nominal)
        rows.append(Comparison("nominal failures [count]", float(nf), 0.0, "none", nf == 0, len(nominal)))
    return rows


def as_json(rows: list[Comparison]) -> list[dict]:
    """Rows as plain dictionaries (for the ``--summary`` JSON)."""
    return [asdict(r) for r in rows]
