"""Nominal-motion optimisation: cold start (the paper's routine) against a warm start.

Run: OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/optimise_nominal.py [--subjects 3] [--seed 2026]

Subjects are drawn like ``sts-monitor simulate --seed SEED``. Baseline in the same run: every
(subject, strategy) optimised cold from the slow initial motion; the same problems warm-started
from subject S01's optimum of the strategy (sts_optimizer.warm_start). Reports wall time per
optimisation, event-defined durations, costs and whether eqs. 8-11 hold; the last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sts_monitor.core import session_plan as sp  # noqa: E402
from sts_monitor.core import session_simulation as ss  # noqa: E402
from sts_monitor.core import sts_motion as mot  # noqa: E402
from sts_monitor.core import sts_optimizer as so  # noqa: E402
from sts_monitor.core import three_link_model as tlm  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--subjects", type=int, default=3)
    ap.add_argument("--strategies", default="N,MT,QS")
    a = ap.parse_args()
    strategies = [s for s in a.strategies.split(",") if s]
    cfg = sp.SessionConfig(seed=a.seed, n_subjects=a.subjects, strategies=tuple(strategies))
    subjects = sp.draw_subjects(cfg, lambda s, h, m: mot.thighs_horizontal_seat_height(tlm.make_body(s, h, m)))
    rows = []
    templates = {}
    for subj in subjects:
        body = tlm.make_body(subj.sex, subj.height, subj.mass, subj.strength)
        for st in strategies:
            t0 = time.perf_counter()
            cold = so.optimize_sts(body, subj.seat_height, st)
            t_cold = time.perf_counter() - t0
            row = {"subject": subj.subject, "strategy": st, "seat_m": subj.seat_height,
                   "cold_s": round(t_cold, 2), "cold_T_s": round(ss.nominal_events(body, cold.paths).duration, 3),
                   "cold_cost": round(cold.cost, 1), "cold_feasible": cold.history[-1].feasible}
            if st in templates:
                tb, tp = templates[st]
                t0 = time.perf_counter()
                warm = so.optimize_sts(body, subj.seat_height, st, start=so.warm_start(tp, tb, body, subj.seat_height))
                row.update({"warm_s": round(time.perf_counter() - t0, 2),
                            "warm_T_s": round(ss.nominal_events(body, warm.paths).duration, 3),
                            "warm_cost": round(warm.cost, 1), "warm_feasible": warm.history[-1].feasible})
            else:
                templates[st] = (body, cold.paths)
            rows.append(row)
            print(row, flush=True)
    warm_rows = [r for r in rows if "warm_s" in r]
    cold_mean = sum(r["cold_s"] for r in warm_rows) / max(len(warm_rows), 1)
    warm_mean = sum(r["warm_s"] for r in warm_rows) / max(len(warm_rows), 1)
    print(json.dumps({
        "bench": "optimise_nominal", "seed": a.seed, "subjects": a.subjects, "strategies": strategies,
        "optimisations": len(rows), "cold_s_mean": round(sum(r["cold_s"] for r in rows) / len(rows), 2),
        "compared": len(warm_rows), "cold_s_mean_compared": round(cold_mean, 2), "warm_s_mean": round(warm_mean, 2),
        "speedup": round(cold_mean / warm_mean, 2) if warm_mean > 0 else None,
        "all_feasible_cold": all(r["cold_feasible"] for r in rows),
        "all_feasible_warm": all(r.get("warm_feasible", True) for r in rows),
        "warm_cost_ratio_mean": round(sum(r["warm_cost"] / r["cold_cost"] for r in warm_rows) / max(len(warm_rows), 1), 4),
    }))


if __name__ == "__main__":
    main()
