"""Benchmark: the false-alarm levers of issue 18 on a held-out session, as a trade-off curve.

Protocol. A calibration session and a test session of the same simulated subjects with other
trial draws (``sts-monitor simulate --seed S --trial-seed A`` / ``--trial-seed B``); the profiles
are fitted on the calibration session only (``sts-monitor fit``). Both sessions are run through the
live objects (the causal CoM estimator on the markers, then :class:`BalanceMonitor` with the cable
force and the lab's TRIAL_STARTs) with the plain basins; per judged sample the monitor's basin
margin, set, exit direction and whether it has seen a pull in this rise are kept.

Levers, judged by the real :class:`~sts_monitor.core.live.risk.RiskAssessor` on those samples:

* *online dilation* (``online_calibration``): per subject and strategy, the per-set dilation
  ``d_k`` that keeps the calibration successes' online states inside
  (:func:`~sts_monitor.core.calibration.online_dilation.dilation_factors`, what ``fit --online``
  stores), used as ``1 + a (d_k - 1)`` with ``a = dilation_scale`` until a pull is seen and
  ``dilation_scale_after_pull`` after; the monitor divides the gauge of set k by that factor,
  which is exactly what is re-judged here (test/io/test_profile_online.py);
* *time outside*: ``risk.enter_s``, how long the margin must stay below zero before DANGER.

Baseline in the same run: the plain basins (``a = 0``) at config/balance_monitor.yaml's ``enter_s``
(30 ms since issue 18 made this configuration the default; 6.25 ms before); the monitor's own DANGER
alerts (plain basins) on the test session are counted too, as the check of the re-judging.
Scores against the test bag's ground truth: failures caught (the *first* DANGER onset before the
step or sit onset, even one withdrawn before it: ``replay --evaluate`` and ``make demo`` count
only a DANGER still in force at the onset, and time the lead from that DANGER), of them caught after the pull started (a DANGER before the pull cannot be predicting what
the pull does), mode right, false DANGER per successful trial, lead time median and p10 (all
catches, and after the pull only). Nothing of the test session sets a factor.

Usage::

    OPENBLAS_NUM_THREADS=1 nice -n 10 .venv/bin/python bench/online_levers.py \\
        --cal CAL_BAG --test TEST_BAG --profiles FIT_DIR [--com order=4,window_s=0.25,lag_s=0.03] \\
        [--set origin_from_toe=true] [--out DIR]

Cost: the runs of the two sessions (~1 ms CPU per sample and stage; ~0.3 M samples per 162-trial
session at 480 Hz) are cached under ``--cache`` keyed by the code and parameters; the sweep costs
~10 s per point. Last line: one JSON object (``baseline``, ``monitor_alerts``, ``points``: one per
lever setting, with ``caught``, ``caught_after_pull``, ``mode_correct``, ``false_danger_per_success``,
``lead_median_s``, ``lead_p10_s``, ``lead_after_pull_median_s``, ``lead_after_pull_p10_s``).
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import math
import os
import pickle
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from sts_monitor.core.calibration.online_dilation import JudgedTrial, dilation_factors  # noqa: E402
from sts_monitor.core.live.monitor import BalanceMonitor  # noqa: E402
from sts_monitor.core.live.risk import RiskAssessor  # noqa: E402
from sts_monitor.core.vocabulary import Failure, RiskLevel  # noqa: E402
from sts_monitor.io.node_params import com_estimator, load_params, monitor_config  # noqa: E402
from sts_monitor.io.profile import load_profile  # noqa: E402
from sts_monitor.io.session_reader import RawTrial, read_session  # noqa: E402

#: judgement levers re-judged from the recording, off while it is made: their code does not change it
NOT_RECORDED = {"pulse_reach.py"}
CODE = ("sts_monitor/core/live", "sts_monitor/core/segmentation", "sts_monitor/core/body/online_com.py",
        "sts_monitor/core/basin/stability_basin.py", "sts_monitor/io/node_params.py", "bench/online_levers.py")


@dataclass
class JudgedRun:
    """One trial as the monitor judged it (plain basins), with its ground truth."""

    trial_id: str
    subject: str
    strategy: str
    outcome: str                 # success | step | sit
    fail_ns: int | None          # failure onset (ground truth)
    pert_ns: int | None          # pull onset (ground truth)
    stamps: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    margins: np.ndarray = field(default_factory=lambda: np.zeros(0))
    steps: np.ndarray = field(default_factory=lambda: np.zeros(0, np.intp))
    direction: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    pulled: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    pct: np.ndarray = field(default_factory=lambda: np.zeros(0))
    monitor_dangers: list[int] = field(default_factory=list)  # the monitor's own DANGER alert stamps
    # for the judgement levers of bench/online_reach.py (pulse reach, T-hat range, failure mode):
    states: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # judged x = [r_x, T v_x, r_y, T v_y]
    durations: np.ndarray = field(default_factory=lambda: np.zeros(0))   # T-hat of each judged sample [s]
    judged_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # stamp - filter lag
    rise: np.ndarray = field(default_factory=lambda: np.zeros(0))        # share of the rise (0 seated, 1 standing)
    cable_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # the bag's cable samples
    cable_fx: np.ndarray = field(default_factory=lambda: np.zeros(0))
    level: str = ""              # the pull's label (force level, direction) where there is one
    pull_direction: str = ""
    onset_ns: int | None = None  # ground-truth rise onset and standing (the T-hat error)
    standing_ns: int | None = None


def truth(tr: RawTrial) -> tuple[str, int | None, int | None]:
    """(outcome, failure onset ns, pull onset ns) from the bag's labels and events."""
    kinds = {e.kind: e.t for e in reversed(tr.events)}
    lab = tr.labels
    outcome = (lab.outcome if lab is not None and lab.outcome else
               "step" if "STEP" in kinds else "sit" if "SIT" in kinds else "success")
    tf = kinds.get("STEP") if outcome == "step" else kinds.get("SIT") if outcome == "sit" else None

    def ns(x: float | None) -> int | None:
        return None if x is None else tr.start_ns + int(round(x * 1e9))

    return outcome, ns(tf), ns(kinds.get("PERTURBATION_ONSET"))


def code_hash(extra: object) -> str:
    h = hashlib.sha1(json.dumps(extra, sort_keys=True, default=str).encode())
    for rel in CODE:
        p = REPO / rel
        for f in sorted(p.rglob("*.py")) if p.is_dir() else [p]:
            if f.name in NOT_RECORDED:
                continue
            h.update(f.read_bytes())
    return h.hexdigest()[:12]


def run_session(bag: Path, profiles: Path, params: dict, com_params: dict, cache: Path) -> list[JudgedRun]:
    """Every labelled trial of ``bag`` through the estimator and the monitor (cached)."""
    prof_hash = hashlib.sha1(b"".join(p.read_bytes() for p in sorted(profiles.glob("*.npz")))).hexdigest()[:8]
    key = code_hash([str(bag), prof_hash, params, com_params])
    f = cache / f"levers_{bag.name}_{key}.pkl"
    if f.exists():
        return pickle.loads(f.read_bytes())
    t0 = time.time()
    session = read_session([bag])
    cfg = monitor_config(dict(params, online_calibration=False))
    out: list[JudgedRun] = []
    for subject in sorted({t.subject for t in session.trials}):
        prof = load_profile(profiles / f"{subject}.npz")
        trials = [t for t in session.trials if t.subject == subject and t.labels is not None
                  and t.labels.strategy in prof.strategies]
        if not trials:
            continue
        mon = BalanceMonitor(prof, trials[0].labels.strategy, cfg)  # type: ignore[union-attr]
        for tr in trials:
            out.append(_run_trial(mon, com_estimator(com_params, prof.sex), tr))
        print(f"  {bag.name} {subject}: {len(trials)} trials, {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
    cache.mkdir(parents=True, exist_ok=True)
    f.write_bytes(pickle.dumps(out, protocol=5))
    return out


def _run_trial(mon: BalanceMonitor, est, tr: RawTrial) -> JudgedRun:  # noqa: ANN001
    assert tr.labels is not None
    outcome, fail_ns, pert_ns = truth(tr)
    run = JudgedRun(tr.trial_id, tr.subject, tr.labels.strategy, outcome, fail_ns, pert_ns)
    kinds = {e.kind: e.t for e in reversed(tr.events)}
    run.onset_ns, run.standing_ns = (None if kinds.get(k) is None else tr.start_ns + int(round(kinds[k] * 1e9))
                                     for k in ("ONSET", "STANDING"))
    run.level = str(getattr(tr.labels, "force_level", "") or "")
    run.pull_direction = str(getattr(tr.labels, "direction", "") or "")
    run.cable_ns = tr.start_ns + np.round(tr.cable_t * 1e9).astype(np.int64)
    run.cable_fx = np.asarray(tr.cable_fx, dtype=float)
    mon.set_strategy(tr.labels.strategy)
    mon.on_trial_start(tr.start_ns, tr.trial_id)
    stamps = tr.start_ns + np.round(tr.marker_t * 1e9).astype(np.int64)
    cable = np.interp(tr.marker_t, tr.cable_t, tr.cable_fx) if tr.cable_t.size else None
    names = list(tr.markers)
    rows: list[tuple[int, float, int, int, bool, float, tuple[float, ...], float, int, float]] = []
    for i in range(stamps.size):
        ns = int(stamps[i])
        frame = {n: (tr.markers[n][i] if tr.visible[n][i] else None) for n in names}
        toe = frame.get("toe")
        if toe is not None and np.all(np.isfinite(toe)):
            mon.on_toe(ns, float(toe[0]))
        e = est.update_markers(ns, frame)
        if e.status.name == "DROPPED_STAMP":
            continue
        o = mon.on_com(ns, e.position, e.velocity, e.acceleration, e.valid, est.lag, tr.subject, None)
        if cable is not None:
            mon.on_cable_force(ns, float(cable[i]))
        if o.alert is not None and o.alert.level == int(RiskLevel.DANGER) and not o.alert.reason.endswith("detected"):
            run.monitor_dangers.append(int(o.alert.stamp_ns))
        s = o.state
        if s is not None and s.phase == 1:
            seg = mon.segmenter
            rise = math.nan if seg is None else \
                (s.normalized_state[2] - seg.seated_height) / max(1e-6, seg.stand_height - seg.seated_height)
            rows.append((s.stamp_ns, float(s.basin_margin), int(s.basin_step), int(s.predicted_failure),
                         bool(seg is not None and seg.pull_ns is not None), float(s.percent_sts),
                         tuple(s.normalized_state), float(s.duration_estimate),
                         s.stamp_ns - int(round(float(est.lag) * 1e9)), float(rise)))
    if rows:
        a = list(zip(*rows))
        run.stamps = np.array(a[0], np.int64)
        run.margins = np.array(a[1])
        run.steps = np.array(a[2], np.intp)
        run.direction = np.array(a[3], np.int8)
        run.pulled = np.array(a[4], bool)
        run.pct = np.array(a[5])
        run.states = np.array(a[6], dtype=float).reshape(-1, 4)
        run.durations = np.array(a[7])
        run.judged_ns = np.array(a[8], np.int64)
        run.rise = np.array(a[9])
    return run


def dilations(cal: list[JudgedRun], enter_s: float) -> dict[tuple[str, str], np.ndarray]:
    """Per (subject, strategy) the dilation of the calibration successes (samples before a failure)."""
    out = {}
    for key in sorted({(r.subject, r.strategy) for r in cal}):
        jts = []
        for r in cal:
            if (r.subject, r.strategy) != key:
                continue
            keep = np.ones(r.stamps.size, bool) if r.fail_ns is None else r.stamps < r.fail_ns
            jts.append(JudgedTrial(r.steps[keep], 1.0 - r.margins[keep], r.outcome == "success"))
        out[key] = dilation_factors(jts, 200, enter=max(1, int(round(enter_s * 480.0))))
    return out


def judge(runs: list[JudgedRun], dil: dict[tuple[str, str], np.ndarray] | None, a_pre: float, a_post: float,
          enter_s: float) -> list[tuple[JudgedRun, list[tuple[int, Failure]]]]:
    """The DANGER onsets (stamp, mode) of each trial under one lever setting (module docstring)."""
    from sts_monitor.core.live.risk import RiskParams

    res = []
    for r in runs:
        ra = RiskAssessor(RiskParams(enter_s=enter_s, map_caution=False))
        ra.fixed(RiskLevel.OK, Failure.NONE, "seated")
        d = dil.get((r.subject, r.strategy)) if dil is not None else None
        m = r.margins.copy()
        if d is not None:
            ok = r.steps >= 0
            a = np.where(r.pulled, a_post, a_pre)
            fac = 1.0 + a[ok] * (d[r.steps[ok]] - 1.0)
            m[ok] = 1.0 - (1.0 - m[ok]) / fac
        dangers = []
        for ns, mm, dirn, p in zip(r.stamps.tolist(), m.tolist(), r.direction.tolist(), r.pct.tolist()):
            o = ra.update(mm, Failure(dirn) if dirn in (1, 2) else Failure.NONE, None, p, ns) \
                if math.isfinite(mm) else ra.unknown("gauge")
            if o.changed and o.level is RiskLevel.DANGER:
                dangers.append((ns, o.failure))
        res.append((r, dangers))
    return res


def score(judged: list[tuple[JudgedRun, list[tuple[int, Failure]]]]) -> dict[str, object]:
    """Catch, mode, false DANGER and lead figures of one setting."""
    fail = [(r, d) for r, d in judged if r.fail_ns is not None]
    succ = [(r, d) for r, d in judged if r.fail_ns is None]
    leads, post_leads, mode_ok = [], [], 0
    for r, d in fail:
        assert r.fail_ns is not None
        early = [x for x in d if x[0] < r.fail_ns]
        if early:
            leads.append((r.fail_ns - early[0][0]) * 1e-9)
            mode_ok += {Failure.STEP: "step", Failure.SIT: "sit"}.get(early[0][1]) == r.outcome
        post = [x for x in early if r.pert_ns is not None and x[0] >= r.pert_ns]
        if post:
            post_leads.append((r.fail_ns - post[0][0]) * 1e-9)

    def pct(v: list[float], q: float) -> float | None:
        return round(float(np.percentile(v, q)), 3) if v else None

    return {"failures": len(fail), "caught": len(leads), "caught_after_pull": len(post_leads),
            "mode_correct": round(mode_ok / max(1, len(leads)), 3),
            "successes": len(succ), "false_danger_per_success": round(sum(len(d) for _, d in succ) / max(1, len(succ)), 3),
            "successes_with_false_danger": sum(bool(d) for _, d in succ),
            "lead_median_s": pct(leads, 50), "lead_p10_s": pct(leads, 10),
            "lead_after_pull_median_s": pct(post_leads, 50), "lead_after_pull_p10_s": pct(post_leads, 10)}


def _kv(items: list[str]) -> dict[str, object]:
    out: dict[str, object] = {}
    for it in items:
        for kv in filter(None, it.split(",")):
            k, v = kv.split("=", 1)
            out[k] = json.loads(v)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cal", type=Path, required=True, help="calibration session bag (the profiles' source)")
    ap.add_argument("--test", type=Path, required=True, help="held-out session bag (other trial draws)")
    ap.add_argument("--profiles", type=Path, required=True, help="directory of <subject>.npz fitted on --cal")
    ap.add_argument("--com", action="append", default=["order=4,window_s=0.25,lag_s=0.03"],
                    help="com_estimator parameters k=v[,k=v] (default: the low-lag option)")
    ap.add_argument("--test-com", action="append", default=[],
                    help="com_estimator parameters of the test session only (e.g. rate_hz=120 for a 120 Hz session)")
    ap.add_argument("--set", action="append", default=["origin_from_toe=true"], help="balance_monitor k=v[,k=v]")
    ap.add_argument("--scales", default="0,0.25,0.5,0.75,1", help="dilation_scale_after_pull values")
    ap.add_argument("--pre-scales", default="0,0.5,1", help="dilation_scale values (before a pull)")
    ap.add_argument("--enter", default="0.00625,0.03", help="risk.enter_s values [s]")
    ap.add_argument("--cache", type=Path, default=Path("/work/cache/predict/levers"))
    ap.add_argument("--out", type=Path, default=None, help="figure and JSON (default: CACHE/report)")
    a = ap.parse_args()
    params, com_params = load_params()
    params.update(_kv(a.set))
    com_params.update(_kv(a.com))
    t0 = time.time()
    cal = run_session(a.cal, a.profiles, params, com_params, a.cache)
    test_com = dict(com_params, **_kv(a.test_com))
    test = run_session(a.test, a.profiles, params, test_com, a.cache)
    base_enter = float(params["risk.enter_s"])
    monitor_alerts = {"false_danger_per_success": round(
        sum(len(r.monitor_dangers) for r in test if r.fail_ns is None) / max(1, sum(r.fail_ns is None for r in test)), 3),
        "caught": sum(any(s < r.fail_ns for s in r.monitor_dangers) for r in test if r.fail_ns is not None)}
    baseline = score(judge(test, None, 0.0, 0.0, base_enter))
    points = []
    for enter_s in [float(x) for x in a.enter.split(",")]:
        dil = dilations(cal, enter_s)
        for pre, post in itertools.product([float(x) for x in a.pre_scales.split(",")],
                                           [float(x) for x in a.scales.split(",")]):
            s = score(judge(test, dil, pre, post, enter_s))
            points.append({"dilation_scale": pre, "dilation_scale_after_pull": post, "enter_s": enter_s, **s})
    print(f"held-out levers: calibration {a.cal.name} ({len(cal)} trials), test {a.test.name} ({len(test)} trials: "
          f"{baseline['failures']} failures, {baseline['successes']} successes); estimator {test_com.get('order')}/"
          f"{test_com.get('window_s')} s/{test_com.get('lag_s')} s at {test_com.get('rate_hz')} Hz; {time.time() - t0:.0f} s")
    print(f"the monitor's own alerts (plain basins): caught {monitor_alerts['caught']}, false DANGER "
          f"{monitor_alerts['false_danger_per_success']} per success")
    head = f"{'scale pre':>9} {'post':>5} {'enter':>7} | {'caught':>7} {'after pull':>10} {'mode':>5} | " \
           f"{'false DANGER/succ':>17} | {'lead med':>8} {'p10':>6} | {'after-pull med':>13} {'p10':>6}"
    print(head)

    def line(name: str, p: dict) -> str:
        return (f"{name:>23} | {p['caught']:>3}/{p['failures']:<3} {p['caught_after_pull']:>10} {p['mode_correct']:>5} | "
                f"{p['false_danger_per_success']:>17} | {p['lead_median_s']!s:>8} {p['lead_p10_s']!s:>6} | "
                f"{p['lead_after_pull_median_s']!s:>13} {p['lead_after_pull_p10_s']!s:>6}")

    print(line("plain basins (baseline)", baseline))
    for p in points:
        print(line(f"{p['dilation_scale']:>9} {p['dilation_scale_after_pull']:>5} {p['enter_s']:>7}", p))
    out = a.out or a.cache / "report"
    out.mkdir(parents=True, exist_ok=True)
    from sts_monitor.plots.online_levers import plot_lever_trade_off

    fig = plot_lever_trade_off(baseline, points, out / "online_levers_trade_off.png")
    result = {"calibration": str(a.cal), "test": str(a.test), "com": com_params, "test_com": test_com, "figure": str(fig),
              "monitor_alerts": monitor_alerts, "baseline": baseline, "points": points}
    (out / "online_levers.json").write_text(json.dumps(result, indent=1, default=str))
    print(json.dumps(result, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
