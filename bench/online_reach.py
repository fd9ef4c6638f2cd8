"""Benchmark: the judgement levers of issue 18 nobody had measured — pulse reachability, judging over
the plausible T-hat range, the failure mode from more than the exit's sign — on a held-out session.

Protocol (that of bench/online_levers.py, whose recordings this reuses): a calibration session and a
test session of the same simulated subjects with other trial draws; profiles fitted on the
calibration session only (``sts-monitor fit --online``). Both sessions run once through the live
objects (the causal CoM estimator on the markers, :class:`BalanceMonitor` with the plain basins);
per judged sample the recording keeps the margin, set, exit direction, the judged state
``x = [r_x, T v_x, r_y, T v_y]``, T-hat, %STS and the share of the rise. Every lever is then
re-judged on those samples with the real :class:`~sts_monitor.core.live.risk.RiskAssessor`, on top
of the recommended setting of bench/online_levers.py (online dilation ``dilation_scale`` before a
pull and ``dilation_scale_after_pull`` after, ``risk.enter_s``):

* *pulse reach* (``pulse_reach``, :mod:`sts_monitor.core.live.pulse_reach`): the signed cable force
  fed to :class:`PulseTracker` up to each judged state's time less ``side_delay`` (as the monitor
  does), the state propagated through the rest of the pull with the TIPM and the subject's Input
  Bounds controller (fitted on the calibration session's successes); the judged margin is
  ``min(basin margin, reach margin - pulse_reach_margin)``, the mode then from the reachable set's
  centre. *command*: the pulse's peak known beforehand (the rig's PerturbationCommand: the level's
  mean share of body weight, Holmes 2020 App. A, and the direction of the label);
* *T-hat range*: the gauge is the least over durations ``T-hat (1 + e)``, ``e`` in ``{-r, 0, +r}``
  with ``r`` a fixed share or the calibration session's p90 of ``|T-hat / T - 1|`` at that %STS
  (the T-hat error table is printed first, calibration and test);
* *failure mode* at the first DANGER: the exit's sign (today), the profile's learnt step-vs-sit
  height (``OnlineCalibration.step_height``), the pull's direction (forward pull: STEP; backward:
  SIT below a height learnt on the calibration session's failures, STEP above), and the CoM height and
  velocity (STEP when the rise share is above ``h`` or ``T v_x`` above the set's centre); confusion
  matrices on the test session.

Scores against the test bag's ground truth, per setting: failures caught (first DANGER before the
step or sit onset), of them after the pull started, mode right, false DANGER and false CAUTION per
successful trial, lead median/p10 (from the failure onset; all catches and after-pull catches).
Nothing of the test session sets a threshold; the settings printed are a grid, not a tuned point.

Usage::

    OPENBLAS_NUM_THREADS=1 nice -n 10 .venv/bin/python bench/online_reach.py \\
        --cal CAL_BAG --test TEST_BAG --profiles FIT_DIR [--test-com rate_hz=120] [--out DIR]

``FIT_DIR`` holds ``<subject>.npz`` (``sts-monitor fit``: the plain basins, judged undilated while
recording) and ``<subject>_trials.npz`` (the calibration trials, for the controllers); the online
calibration (dilation, step-vs-sit height) is learnt here from the calibration recording as
``fit --online`` learns it. Cost: the recordings as in
bench/online_levers.py (cached, ~20 min per 480 Hz session at load 10), then ~10 s per setting.
Last line: one JSON object (``that_error``, ``points``: per setting the keys of
bench/online_levers.py plus ``false_caution_per_success``, ``mode_confusion``; ``reach_cost_us_p99``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import pickle
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

from online_levers import JudgedRun, _kv, dilations, run_session  # noqa: E402

from sts_monitor.core.basin.controllers import InputBoundsController  # noqa: E402
from sts_monitor.core.basin.stability_basin import DEFAULT_LIVE_ORDER, LiveBasin  # noqa: E402
from sts_monitor.core.basin.tipm import NormalisedTrial  # noqa: E402
from sts_monitor.core.live.pulse_reach import PulseReach, PulseTracker, StepMaps  # noqa: E402
from sts_monitor.core.live.risk import RiskAssessor, RiskParams, exit_direction, failure_mode  # noqa: E402
from sts_monitor.core.rig.cable_pull import peak_for_level  # noqa: E402
from sts_monitor.core.vocabulary import Failure, RiskLevel  # noqa: E402
from sts_monitor.io.node_params import load_params  # noqa: E402
from sts_monitor.io.profile import load_profile  # noqa: E402

Key = tuple[str, str]
#: pulse_reach_input_scale values traced (the Input Bounds band widened about its centre)
SCALES = (1.0, 2.0, 4.0)


@dataclass
class Model:
    """What the levers need of one (subject, strategy)."""

    basin: LiveBasin
    reach: PulseReach | None
    mass: float
    step_height: float   # the profile's online calibration (2: never)


@dataclass
class ReachTrace:
    """Per judged sample of a run: the reach's gauge bound at the pulse's end (NaN when no pull is
    being judged), its end set and the exit direction of the reachable set's centre."""

    bound: dict[float, np.ndarray]  # per input_scale
    end_set: np.ndarray
    direction: np.ndarray
    excess: np.ndarray     # signed excess force the tracker has seen (0 before a pull) [N]
    cost_s: list[float]


def models(profiles: Path, keys: set[Key], cache: Path) -> dict[Key, Model]:
    """Live basins and Input Bounds controllers (fitted on the calibration successes, cached)."""
    from sts_monitor.core.calibration.pipeline import fit_input_bounds_standardised
    from sts_monitor.io.trial_file import load_trials

    out: dict[Key, Model] = {}
    for subject in sorted({k[0] for k in keys}):
        prof = load_profile(profiles / f"{subject}.npz")
        tfile = profiles / f"{subject}_trials.npz"
        h = hashlib.sha1(tfile.read_bytes()).hexdigest()[:10]
        for (s, st) in sorted(k for k in keys if k[0] == subject):
            sp = prof.strategies.get(st)
            if sp is None or "inputbounds" not in sp.basins:
                continue
            basin = sp.basins["inputbounds"].live(DEFAULT_LIVE_ORDER, "girard", True)
            f = cache / f"ctrl_{subject}_{st}_{h}.pkl"
            if f.exists():
                ctrl: InputBoundsController = pickle.loads(f.read_bytes())
            else:
                succ = [t for t in load_trials(tfile) if t["strategy"] == st and t["outcome"] == "success"]
                nts = [NormalisedTrial(states=t["states"], inputs=t["inputs"], valid=t["valid"], duration=t["T"])
                       for t in succ]
                ctrl = fit_input_bounds_standardised(nts, prof.mass_kg)
                cache.mkdir(parents=True, exist_ok=True)
                f.write_bytes(pickle.dumps(ctrl))
            oc = sp.online
            out[(s, st)] = Model(basin, PulseReach(StepMaps.from_controller(ctrl), basin), prof.mass_kg,
                                 oc.step_height if oc is not None else 2.0)
    return out


def learn_step_heights(cal: list[JudgedRun], mdl: dict[Key, Model], dil: dict[Key, np.ndarray], enter_s: float,
                       rate_hz: float = 480.0) -> None:
    """Per subject the step-vs-sit height of ``fit --online`` (pooled over the strategies,
    :func:`sts_monitor.core.calibration.online_replay.step_height` and its threshold) from the
    calibration recording: the first debounced exit of each backward failure with the full dilation."""
    from sts_monitor.core.calibration.online_dilation import debounced
    from sts_monitor.core.calibration.online_replay import _threshold

    enter = max(1, int(round(enter_s * rate_hz)))
    for subject in sorted({r.subject for r in cal}):
        pts: list[tuple[float, bool]] = []
        for r in cal:
            m, d = mdl.get((r.subject, r.strategy)), dil.get((r.subject, r.strategy))
            if r.subject != subject or r.fail_ns is None or m is None or d is None or r.stamps.size == 0:
                continue
            keep = (r.stamps < r.fail_ns) & (r.steps >= 0)
            g = (1.0 - r.margins[keep]) / d[r.steps[keep]]
            over = debounced(g, enter) > 1.0
            if not over.any():
                continue
            i = int(np.flatnonzero(keep)[int(np.argmax(over))])
            if exit_directions(r, m)[i] == int(Failure.SIT):
                pts.append((float(r.rise[i]), r.outcome == "step"))
        h = _threshold(pts)
        for key, m in mdl.items():
            if key[0] == subject:
                m.step_height = h


def trace_reach(r: JudgedRun, m: Model, command: bool, side_delay_s: float, threshold_n: float) -> ReachTrace:
    """The pulse reach of every judged sample of ``r``, as the monitor computes it (module docstring)."""
    n = r.stamps.size
    out = ReachTrace({g: np.full(n, np.nan) for g in SCALES}, np.full(n, -1, np.intp), np.zeros(n, np.int8),
                     np.zeros(n), [])
    if m.reach is None or n == 0:
        return out
    tracker = PulseTracker(threshold_n)
    reach = m.reach
    reach.reset()
    ci = 0
    first = True
    for i in range(n):
        limit = int(r.judged_ns[i]) - int(side_delay_s * 1e9)
        while ci < r.cable_ns.size and r.cable_ns[ci] <= limit:
            tracker.add(int(r.cable_ns[ci]), float(r.cable_fx[ci]))
            ci += 1
        if first:  # the monitor forgets a pull at the rise's onset: it is not this rise's
            tracker.reset()
            first = False
            if command and r.level and r.pull_direction:
                sign = 1.0 if r.pull_direction == "forward" else -1.0
                tracker.command = sign * (peak_for_level(r.level, m.mass) - 19.6)
        fc = tracker.forecast
        if fc is None:
            continue
        out.excess[i] = fc.peak
        x, T, pct = r.states[i], float(r.durations[i]), float(r.pct[i])
        t0 = time.perf_counter()
        res = reach.judge(x, pct, float(r.judged_ns[i]) - pct * T * 1e9, T, fc)
        out.cost_s.append(time.perf_counter() - t0)
        if math.isfinite(res.margin):
            out.bound[1.0][i] = 1.0 - res.margin
            for g in SCALES[1:]:
                out.bound[g][i] = 1.0 - reach.judge(x, pct, float(r.judged_ns[i]) - pct * T * 1e9, T, fc,
                                                    input_scale=g).margin
            out.end_set[i] = res.end_set
            out.direction[i] = int(exit_direction(res.end_state, m.basin.centers[res.end_set],
                                                  m.basin.halfwidths[res.end_set]))
    return out


def t_hat_error(runs: list[JudgedRun]) -> dict[str, list[float | None]]:
    """|T-hat / T - 1| (median, p90) and its signed median per 10 %STS bin of the true %STS, on the
    successes (T = STANDING - ONSET of the bag's ground truth)."""
    bins = np.arange(0.1, 1.01, 0.1)
    errs: list[list[float]] = [[] for _ in bins]
    for r in runs:
        if r.fail_ns is not None or r.onset_ns is None or r.standing_ns is None or r.durations.size == 0:
            continue
        T = (r.standing_ns - r.onset_ns) * 1e-9
        u = (r.judged_ns - r.onset_ns) * 1e-9 / T
        e = r.durations / T - 1.0
        for j, b in enumerate(bins):
            sel = (u >= b - 0.05) & (u < b + 0.05) & np.isfinite(e)
            if np.any(sel):
                errs[j].append(float(np.median(e[sel])))
    def q(v: list[float], f: Callable[[np.ndarray], float]) -> float | None:
        return round(float(f(np.asarray(v))), 4) if v else None
    return {"percent_sts": [round(float(b) * 100) for b in bins],
            "abs_median": [q(v, lambda a: np.median(np.abs(a))) for v in errs],
            "abs_p90": [q(v, lambda a: np.percentile(np.abs(a), 90)) for v in errs],
            "signed_median": [q(v, np.median) for v in errs]}


def range_gauges(r: JudgedRun, m: Model, spread: np.ndarray) -> np.ndarray:
    """Least gauge of each sample over T-hat (1 + e), e in {-s, 0, s} (``spread`` per sample)."""
    best = np.full(r.stamps.size, np.inf)
    ok = np.isfinite(r.pct) & np.isfinite(r.durations) & np.all(np.isfinite(r.states), axis=1) & (r.steps >= 0)
    if not np.any(ok):
        return np.full(r.stamps.size, np.nan)
    tau = r.pct[ok] * r.durations[ok]
    v = r.states[ok][:, [1, 3]] / r.durations[ok, None]
    for sgn in (-1.0, 0.0, 1.0):
        Tf = r.durations[ok] * (1.0 + sgn * spread[ok])
        t = np.clip(tau / Tf, 0.0, 1.0)
        x = np.column_stack([r.states[ok][:, 0], Tf * v[:, 0], r.states[ok][:, 2], Tf * v[:, 1]])
        best[ok] = np.minimum(best[ok], m.basin.gauge(t, x))
    best[~ok] = np.nan
    return best


def exit_directions(r: JudgedRun, m: Model) -> np.ndarray:
    """The monitor's exit direction (:func:`~sts_monitor.core.live.risk.exit_direction`) of every
    judged sample, from its state and set (the recording keeps only the risk's failure, which is
    NONE while the plain monitor was OK)."""
    out = np.full(r.stamps.size, int(Failure.NONE), np.int8)
    ok = r.steps >= 0
    if not np.any(ok):
        return out
    c, h = m.basin.centers[r.steps[ok]], m.basin.halfwidths[r.steps[ok]]
    h0 = np.where(h[:, 0] > 0, h[:, 0], 1.0)
    h1 = np.where(h[:, 1] > 0, h[:, 1], 1.0)
    s = (r.states[ok, 0] - c[:, 0]) / h0 + (r.states[ok, 1] - c[:, 1]) / h1
    out[ok] = np.where(s > 0, int(Failure.STEP), int(Failure.SIT))
    return out


@dataclass(frozen=True)
class Setting:
    name: str
    post: float = 0.0            # dilation_scale_after_pull
    reach: float | None = None   # pulse_reach_margin (None: off)
    scale: float = 1.0           # pulse_reach_input_scale
    command: bool = False
    t_range: str = ""            # "" | "p90" | a share such as "0.1"
    mode: str = "exit"           # exit | height | pull | kinematic


def judge_setting(runs: list[JudgedRun], mdl: dict[Key, Model], dil: dict[Key, np.ndarray], pre: float, s: Setting,
                  enter_s: float, traces: dict[tuple[str, bool], ReachTrace], spread_of: Callable[[np.ndarray], np.ndarray],
                  mode_params: dict[str, float]) -> list[tuple[JudgedRun, list[tuple[int, Failure, int]], int]]:
    """(run, DANGER onsets (stamp, mode, sample index), CAUTION onsets) of every run under ``s``."""
    res = []
    for r in runs:
        key = (r.subject, r.strategy)
        m = mdl.get(key)
        d = dil.get(key)
        ra = RiskAssessor(RiskParams(enter_s=enter_s, map_caution=False))
        ra.fixed(RiskLevel.OK, Failure.NONE, "seated")
        ok = r.steps >= 0
        a = np.where(r.pulled, s.post, pre)
        fac = np.ones(r.stamps.size)
        if d is not None:
            fac[ok] = 1.0 + a[ok] * (d[r.steps[ok]] - 1.0)
        if s.t_range and m is not None:
            g = range_gauges(r, m, spread_of(r.pct))
        else:
            g = 1.0 - r.margins
        margin = 1.0 - g / fac
        direction = exit_directions(r, m) if m is not None else r.direction.astype(np.int8).copy()
        from_reach = np.zeros(r.stamps.size, bool)
        if s.reach is not None and m is not None:
            tr = traces[(r.trial_id, s.command)]
            bound = tr.bound[s.scale]
            have = np.isfinite(bound)
            if np.any(have):
                dend = np.ones(r.stamps.size)
                if d is not None:
                    dend[have] = 1.0 + a[have] * (d[tr.end_set[have]] - 1.0)
                rm = np.full(r.stamps.size, np.inf)
                rm[have] = 1.0 - bound[have] / dend[have] - s.reach
                from_reach = rm < margin
                margin = np.where(from_reach, rm, margin)
                direction = np.where(from_reach, tr.direction, direction)
        dangers, cautions = [], 0
        for i, (ns, mm, dirn) in enumerate(zip(r.stamps.tolist(), margin.tolist(), direction.tolist())):
            o = ra.update(mm, Failure(dirn) if dirn in (1, 2) else Failure.NONE, None, float(r.pct[i]), ns,
                          bool(from_reach[i])) if math.isfinite(mm) else ra.unknown("gauge")
            if o.changed and o.level is RiskLevel.DANGER:
                dangers.append((ns, predict_mode(s.mode, o.failure, r, i, m, traces, mode_params), i))
            elif o.changed and o.level is RiskLevel.CAUTION and o.previous is not RiskLevel.DANGER:
                cautions += 1
        res.append((r, dangers, cautions))
    return res


def predict_mode(rule: str, exit_mode: Failure, r: JudgedRun, i: int, m: Model | None,
                 traces: dict[tuple[str, bool], ReachTrace], p: dict[str, float]) -> Failure:
    """The failure mode predicted at sample ``i`` by ``rule`` (module docstring)."""
    rise = float(r.rise[i])
    if rule == "exit":
        return exit_mode
    if rule == "height":
        return failure_mode(exit_mode, rise, m.step_height if m is not None else 2.0)
    if rule == "pull":
        tr = traces.get((r.trial_id, False))
        ex = float(tr.excess[i]) if tr is not None else 0.0
        if ex > 0:
            return Failure.STEP
        if ex < 0:
            return Failure.STEP if rise >= p["pull_height"] else Failure.SIT
        return exit_mode
    if rule == "kinematic":
        if m is None or r.steps[i] < 0:
            return exit_mode
        forward = r.states[i][1] > m.basin.centers[r.steps[i]][1]
        return Failure.STEP if forward or rise >= p["kin_height"] else Failure.SIT
    raise ValueError(rule)


def learn_heights(judged: list[tuple[JudgedRun, list[tuple[int, Failure, int]], int]], mdl: dict[Key, Model],
                  traces: dict[tuple[str, bool], ReachTrace]) -> dict[str, float]:
    """The rise share above which the ``pull`` and ``kinematic`` rules call a STEP, chosen on the
    calibration session's caught failures (the most right; ties: the middle of the best range)."""
    out = {}
    cand = np.linspace(0.0, 1.2, 61)
    for name in ("pull_height", "kin_height"):
        rule = name.split("_")[0] if name != "kin_height" else "kinematic"
        scores = []
        for h in cand:
            p = {"pull_height": h, "kin_height": h}
            right = n = 0
            for r, d, _ in judged:
                early = [x for x in d if r.fail_ns is not None and x[0] < r.fail_ns]
                if not early:
                    continue
                n += 1
                mode = predict_mode(rule, early[0][1], r, early[0][2], mdl.get((r.subject, r.strategy)), traces, p)
                right += {Failure.STEP: "step", Failure.SIT: "sit"}.get(mode) == r.outcome
            scores.append(right / max(1, n))
        sc = np.asarray(scores)
        best = np.flatnonzero(sc == sc.max())
        out[name] = float(cand[best[len(best) // 2]])
    return out


def score(judged: list[tuple[JudgedRun, list[tuple[int, Failure, int]], int]]) -> dict[str, object]:
    """The figures of one setting (module docstring)."""
    fail = [(r, d) for r, d, _ in judged if r.fail_ns is not None]
    succ = [(r, d, c) for r, d, c in judged if r.fail_ns is None]
    leads, post_leads, mode_ok = [], [], 0
    conf = {"step": {"step": 0, "sit": 0}, "sit": {"step": 0, "sit": 0}}
    per: dict[str, list[int]] = {}
    for r, d in fail:
        assert r.fail_ns is not None
        early = [x for x in d if x[0] < r.fail_ns]
        per.setdefault(r.strategy, [0, 0])[1] += 1
        if early:
            per[r.strategy][0] += 1
            leads.append((r.fail_ns - early[0][0]) * 1e-9)
            pred = {Failure.STEP: "step", Failure.SIT: "sit"}.get(early[0][1], "sit")
            conf[r.outcome][pred] += 1
            mode_ok += pred == r.outcome
        post = [x for x in early if r.pert_ns is not None and x[0] >= r.pert_ns]
        if post:
            post_leads.append((r.fail_ns - post[0][0]) * 1e-9)

    def pct(v: list[float], q: float) -> float | None:
        return round(float(np.percentile(v, q)), 3) if v else None

    ns = max(1, len(succ))
    return {"failures": len(fail), "caught": len(leads), "caught_after_pull": len(post_leads),
            "mode_correct": round(mode_ok / max(1, len(leads)), 3), "mode_confusion": conf,
            "caught_per_strategy": {k: f"{v[0]}/{v[1]}" for k, v in sorted(per.items())},
            "successes": len(succ), "false_danger_per_success": round(sum(len(d) for _, d, _ in succ) / ns, 3),
            "successes_with_false_danger": sum(bool(d) for _, d, _ in succ),
            "false_caution_per_success": round(sum(c for _, _, c in succ) / ns, 3),
            "lead_median_s": pct(leads, 50), "lead_p10_s": pct(leads, 10),
            "lead_after_pull_median_s": pct(post_leads, 50), "lead_after_pull_p10_s": pct(post_leads, 10)}


SETTINGS = [Setting("recommended (dilation 1/0, 30 ms)"),
            Setting("recommended, full dilation after pull", post=1.0)] + \
    [Setting(f"reach {thr:+.1f} band x{g:g}", reach=thr, scale=g) for g in SCALES for thr in (-1.5, -1.0, -0.5, 0.0)] + \
    [Setting(f"reach {thr:+.1f} band x{g:g}, dilated after pull", post=1.0, reach=thr, scale=g)
     for g in (1.0, 4.0) for thr in (-0.5, 0.0)] + \
    [Setting(f"reach {thr:+.1f} band x{g:g} + command", reach=thr, scale=g, command=True)
     for g in SCALES for thr in (-1.0, -0.5, 0.0)] + \
    [Setting(f"T-hat range {r}", t_range=r) for r in ("0.05", "0.1", "p90")] + \
    [Setting(f"recommended, mode {m}", mode=m) for m in ("height", "pull", "kinematic")] + \
    [Setting(f"reach -0.5 band x2, mode {m}", reach=-0.5, scale=2.0, mode=m) for m in ("height", "pull", "kinematic")] + \
    [Setting("reach +0.0 band x1, T-hat range p90", reach=0.0, t_range="p90"),
     Setting("reach +0.0 band x1, dilated after pull, T-hat range p90", post=1.0, reach=0.0, t_range="p90"),
     Setting("reach +0.0 band x1 + command, dilated after pull", post=1.0, reach=0.0, command=True),
     Setting("reach +0.0 band x1, dilated after pull, mode height", post=1.0, reach=0.0, mode="height"),
     Setting("reach +0.0 band x1, dilated after pull, T-hat p90, mode height", post=1.0, reach=0.0, t_range="p90",
             mode="height"),
     Setting("T-hat range p90, mode height", t_range="p90", mode="height"),
     Setting("reach +0.25 band x1, dilated after pull", post=1.0, reach=0.25),
     Setting("T-hat range 0.2", t_range="0.2"),
     Setting("reach +0.0 band x1, dilated after pull, T-hat range 0.2", post=1.0, reach=0.0, t_range="0.2")]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cal", type=Path, required=True)
    ap.add_argument("--test", type=Path, required=True)
    ap.add_argument("--profiles", type=Path, required=True, help="fit output: <subject>.npz, <subject>_trials.npz")
    ap.add_argument("--com", action="append", default=["order=4,window_s=0.25,lag_s=0.03"])
    ap.add_argument("--test-com", action="append", default=[])
    ap.add_argument("--set", action="append", default=["origin_from_toe=true"])
    ap.add_argument("--pre-scale", type=float, default=1.0, help="dilation_scale (before a pull)")
    ap.add_argument("--enter", type=float, default=0.03, help="risk.enter_s [s]")
    ap.add_argument("--only", default="", help="comma list of setting names to run (default all)")
    ap.add_argument("--cache", type=Path, default=Path("/work/cache/reach/levers"))
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()
    params, com_params = load_params()
    params.update(_kv(a.set))
    com_params.update(_kv(a.com))
    t0 = time.time()
    cal = run_session(a.cal, a.profiles, params, com_params, a.cache)
    test = run_session(a.test, a.profiles, params, dict(com_params, **_kv(a.test_com)), a.cache)
    mdl = models(a.profiles, {(r.subject, r.strategy) for r in cal + test}, a.cache)
    dil = dilations(cal, a.enter)
    learn_step_heights(cal, mdl, dil, a.enter)
    side, thr = float(params["side_delay_s"]), float(params["perturbation_threshold"])
    err_cal, err_test = t_hat_error(cal), t_hat_error(test)
    p90 = np.array([v if v is not None else np.nan for v in err_cal["abs_p90"]], dtype=float)
    centres = np.array(err_cal["percent_sts"], dtype=float) / 100.0
    p90 = np.where(np.isfinite(p90), p90, np.nanmax(p90))

    def spread_of(name: str) -> Callable[[np.ndarray], np.ndarray]:
        if name == "p90":
            return lambda pct: np.interp(np.nan_to_num(pct, nan=0.0), centres, p90)
        return lambda pct: np.full(pct.shape, float(name))

    print(f"held-out judgement levers: calibration {a.cal.name} ({len(cal)} trials), test {a.test.name} "
          f"({len(test)} trials); recordings {time.time() - t0:.0f} s")
    print("T-hat error |T-hat/T - 1| on the successes by true %STS (median / p90 / signed median):")
    for name, e in (("calibration", err_cal), ("test", err_test)):
        row = " ".join(f"{p:>3}%: {m!s:>6}/{q!s:>6}/{s!s:>7}" for p, m, q, s in
                       zip(e["percent_sts"], e["abs_median"], e["abs_p90"], e["signed_median"]))
        print(f"  {name:>11} {row}")
    selected = [s for s in SETTINGS if not a.only or s.name in a.only.split(",")]
    # traces are keyed by trial id (the sessions share them): the calibration's first, for the mode heights
    cal_traces = {(r.trial_id, c): trace_reach(r, mdl[(r.subject, r.strategy)], c, side, thr)
                  for r in cal for c in (False, True) if (r.subject, r.strategy) in mdl}
    base_cal = judge_setting(cal, mdl, dil, a.pre_scale, Setting("cal", reach=-0.5, scale=2.0), a.enter, cal_traces,
                             spread_of("0"), {"pull_height": 2.0, "kin_height": 2.0})
    heights = learn_heights(base_cal, mdl, cal_traces)
    test_traces = {(r.trial_id, c): trace_reach(r, mdl[(r.subject, r.strategy)], c, side, thr)
                   for r in test for c in (False, True) if (r.subject, r.strategy) in mdl}
    cost = [c for tr in test_traces.values() for c in tr.cost_s]
    print(f"mode heights learnt on the calibration failures: {heights}; step_height of the profiles: "
          f"{ {k: round(v.step_height, 3) for k, v in mdl.items()} }")
    points = []
    head = f"{'setting':>40} | {'caught':>7} {'after pull':>10} {'mode':>5} | {'fDANGER/s':>9} {'fCAUT/s':>7} | " \
           f"{'lead med':>8} {'p10':>6} | {'after-pull med':>13} {'p10':>6} | per strategy"
    print(head)
    for s in selected:
        p = score(judge_setting(test, mdl, dil, a.pre_scale, s, a.enter, test_traces, spread_of(s.t_range or "0"), heights))
        p = {"setting": s.name, "dilation_scale": a.pre_scale, "dilation_scale_after_pull": s.post, "enter_s": a.enter,
             "pulse_reach_margin": s.reach, "command": s.command, "t_hat_range": s.t_range, "mode_rule": s.mode, **p}
        points.append(p)
        print(f"{s.name:>40} | {p['caught']:>3}/{p['failures']:<3} {p['caught_after_pull']:>10} {p['mode_correct']:>5} | "
              f"{p['false_danger_per_success']:>9} {p['false_caution_per_success']:>7} | {p['lead_median_s']!s:>8} "
              f"{p['lead_p10_s']!s:>6} | {p['lead_after_pull_median_s']!s:>13} {p['lead_after_pull_p10_s']!s:>6} | "
              f"{p['caught_per_strategy']} {p['mode_confusion']}", flush=True)
    cost_us = np.asarray(cost) * 1e6
    p99 = round(float(np.percentile(cost_us, 99)), 1) if cost_us.size else None
    print(f"pulse reach per judged sample during a pull: p50 {np.percentile(cost_us, 50):.1f} us, p99 {p99} us "
          f"({cost_us.size} samples; load {os.getloadavg()[0]:.1f})")
    out = a.out or a.cache / f"reach_{a.test.name}"
    out.mkdir(parents=True, exist_ok=True)
    from sts_monitor.plots.online_levers import plot_judgement_levers

    fig = plot_judgement_levers(points, out / "online_reach_trade_off.png",
                                f"judgement levers, test {a.test.name} (profiles and thresholds from {a.cal.name})")
    result = {"calibration": str(a.cal), "test": str(a.test), "t_hat_error": {"calibration": err_cal, "test": err_test},
              "mode_heights": heights, "reach_cost_us_p99": p99, "figure": str(fig), "points": points}
    (out / "online_reach.json").write_text(json.dumps(result, indent=1, default=str))
    print(json.dumps(result, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
