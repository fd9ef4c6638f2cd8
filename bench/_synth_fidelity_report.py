"""The report of bench/synth_fidelity.py: both arms' statistics beside Holmes et al. 2020's, the CoM
paths against Holmes's average nominal trajectories, the speed, a figure and the JSON line."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from sts_monitor.core.synth import motion as mot
from sts_monitor.core.synth import published_statistics as ps
from sts_monitor.core.synth import session_plan as sp
from sts_monitor.core.synth import session_statistics as sst
from sts_monitor.core.synth import three_link_model as tlm

TAU = np.linspace(0.0, 1.0, 51)


def _records(arm: dict, weights: dict[str, float]) -> list[sst.TrialRecord]:
    out = []
    for r in arm["records"]:
        out.append(sst.TrialRecord(
            r["subject"], r["strategy"], r["condition"], r["level"], r["direction"], r["outcome"], r["duration"],
            r.get("acc_x_min", float("nan")), r.get("acc_x_max", float("nan")), r["pull_percent"], r["peak_force"],
            weights[r["subject"]], r["events"]))
    return out


def holmes_nominal_paths(ref: Path) -> dict[str, np.ndarray] | None:
    """Holmes's average nominal CoM path per strategy, (subjects, 51, 2) [r_x, r_y] over %STS, from
    controllers.npz (``lqr_x_nom``, the average nominal trajectory of each subject and strategy)."""
    f = ref / "controllers.npz"
    if not f.is_file():
        return None
    d = np.load(f)
    tau = d["tau"]
    out = {}
    for st in ps.TABLE1:
        paths = []
        for i in range(1, 12):
            x = d[f"S{i:02d}_{st}_lqr_x_nom"]
            paths.append(np.stack([np.interp(TAU, tau, x[:, 0]), np.interp(TAU, tau, x[:, 2])], axis=-1))
        out[st] = np.stack(paths)
    return out


def synth_nominal_paths(arm: dict) -> dict[str, np.ndarray]:
    """Per strategy, the mean CoM path of each subject's successful nominal trials, (subjects, 51, 2)."""
    out = {}
    for st in ps.TABLE1:
        per_subject: dict[str, list] = {}
        for r in arm["records"]:
            if r["strategy"] == st and r["condition"] == "nominal" and r["outcome"] == "success" and "com_path" in r:
                per_subject.setdefault(r["subject"], []).append(np.array(r["com_path"]).T)
        if per_subject:
            out[st] = np.stack([np.mean(v, axis=0) for v in per_subject.values()])
    return out


def path_stats(paths: np.ndarray) -> dict[str, float]:
    """Seated and standing CoM (cohort means) and the peak forward CoM displacement [m]."""
    m = paths.mean(axis=0)
    return {"seated_rx": float(m[0, 0]), "standing_rx": float(m[-1, 0]), "seated_ry": float(m[0, 1]),
            "standing_ry": float(m[-1, 1]), "rise_ry": float(m[-1, 1] - m[0, 1]),
            "forward_rx": float(m[-1, 0] - m[0, 0])}


def path_rms(a: np.ndarray, b: np.ndarray) -> float:
    """RMS distance between two cohort-mean CoM paths over %STS [m]."""
    return float(np.sqrt(np.mean(np.sum((a.mean(axis=0) - b.mean(axis=0)) ** 2, axis=-1))))


def _fmt(x: float) -> str:
    return "nan" if not np.isfinite(x) else f"{x:8.3f}"


def report(arms: dict[str, dict], args: argparse.Namespace, ref: Path) -> None:
    cfg = sp.SessionConfig(seed=args.seed, n_subjects=args.subjects)
    subjects = sp.draw_subjects(cfg, lambda s, h, m: mot.thighs_horizontal_seat_height(tlm.make_body(s, h, m)))
    weights = {s.subject: s.mass * tlm.G for s in subjects}
    strategies = tuple(args.strategies.split(","))
    rows = {a: sst.record_comparisons(_records(d, weights), strategies) for a, d in arms.items()}
    names = [a for a in ("baseline", "current") if a in arms]
    print(f"\nsession: seed {args.seed}, {args.subjects} drawn subjects, strategies {','.join(strategies)}; "
          f"baseline = main at {args.baseline_rev} (max degree {arms.get('baseline', {}).get('max_degree')}), "
          f"current = this tree (max degree {arms.get('current', {}).get('max_degree')})")
    print(f"{'statistic':46s} {'Holmes':>8s} " + " ".join(f"{a:>12s}" for a in names) + "  goal")
    by_name = {a: {r.name: r for r in rows[a]} for a in names}
    for r in rows[names[-1]]:
        cells = []
        for a in names:
            x = by_name[a].get(r.name)
            mark = "" if x is None or x.met is None else ("+" if x.met else "-")
            cells.append(f"{_fmt(x.ours) if x else 'n/a':>10s} {mark:1s}")
        print(f"{r.name:46s} {_fmt(r.published)} " + " ".join(cells) + f"  {r.goal}")
    summary: dict = {"bench": "synth_fidelity", "seed": args.seed, "subjects": args.subjects}
    for a in names:
        d = arms[a]
        skipped_subjects = sorted({k.split("_")[0] for k in d["skipped"]})
        goals = [r for r in rows[a] if r.met is not None]
        summary[a] = {
            "goals_met": sum(bool(r.met) for r in goals), "goals": len(goals),
            "missed": [r.name for r in goals if not r.met],
            "trials": len(d["records"]), "subjects_simulated": len(d["subjects"]) - len(skipped_subjects),
            "skipped": d["skipped"], "excluded_foot_positions": len(d.get("excluded", {})),
            "simulate_wall_s": d["wall_s"], "simulate_cpu_s": d["cpu_s"], "cold_cache": d.get("cold_cache"),
            "stats": {r.name: (round(r.ours, 4) if np.isfinite(r.ours) else None) for r in rows[a]},
        }
        print(f"[{a}] goals met {summary[a]['goals_met']}/{summary[a]['goals']}; subjects simulated "
              f"{summary[a]['subjects_simulated']}/{len(d['subjects'])} (skipped: {', '.join(sorted(d['skipped'])) or 'none'}); "
              f"foot positions left out {summary[a]['excluded_foot_positions']}; simulate {d['wall_s']:.0f} s wall, "
              f"{d['cpu_s']:.0f} s CPU ({'empty' if d.get('cold_cache') else 'warm'} nominal cache)")
    holmes = holmes_nominal_paths(ref)
    synth = {a: synth_nominal_paths(arms[a]) for a in names}
    if holmes is not None:
        print("\nnominal CoM paths (cohort means; origin at the ball of the foot; Holmes: controllers.npz lqr_x_nom)")
        print(f"{'':10s} {'':10s} {'seat rx':>8s} {'stand rx':>8s} {'seat ry':>8s} {'stand ry':>8s} {'RMS vs H':>8s}")
        paths_json: dict = {}
        for st in strategies:
            h = path_stats(holmes[st])
            print(f"{st:10s} {'Holmes':10s} {h['seated_rx']:8.3f} {h['standing_rx']:8.3f} {h['seated_ry']:8.3f} "
                  f"{h['standing_ry']:8.3f} {'':>8s}")
            paths_json[st] = {"holmes": {k: round(v, 4) for k, v in h.items()}}
            for a in names:
                if st not in synth[a]:
                    continue
                s = path_stats(synth[a][st])
                rms = path_rms(synth[a][st], holmes[st])
                print(f"{'':10s} {a:10s} {s['seated_rx']:8.3f} {s['standing_rx']:8.3f} {s['seated_ry']:8.3f} "
                      f"{s['standing_ry']:8.3f} {rms:8.3f}")
                paths_json[st][a] = dict({k: round(v, 4) for k, v in s.items()}, rms_vs_holmes_m=round(rms, 4))
        summary["com_paths"] = paths_json
    if args.figure is not None:
        from sts_monitor.plots.synth import plot_fidelity

        plot_fidelity({a: rows[a] for a in names}, holmes or {}, synth, args.figure)
        print(f"figure: {args.figure}")
        summary["figure"] = str(args.figure)
    print(json.dumps(summary, sort_keys=True))
