"""Issue 16 speed: one cold nominal-motion optimisation, the baseline optimiser against this tree's.

Both arms optimise the same subject-strategies of a drawn session (``sts-monitor simulate --seed``
subjects, each at its own pace and stool) from the same slow initial motion with the same
``--max-degree``, one after the other, each in its own subprocess (bench/_synth_optimise_case.py):
the *baseline* is main's synthesiser at ``--baseline-rev`` (exported with ``git archive`` into
``--cache-root``), *current* this tree. Per case: wall and CPU time of each arm (the load average is
printed beside them: on the shared 2-core machine wall time tracks the load, CPU time much less), the
speed-up in CPU time, and whether the optimum is the same: the event-defined duration, and the cost
of both returned motions evaluated by this tree's cost (eq. 6 with the torque-rate and strategy
terms) on one common fine grid (``--check-grid`` points), so quadrature differences do not count.

``--gradient chain|batch`` picks this tree's gradient method (optimizer.optimize_sts).

Measured (issue 16, 17 Dec 2026, shared machine at load 9-19, so read the CPU times; degree cap 7):
S02 QS baseline 33.7 s CPU, T 2.605 s, cost@961 40295.3; chain rule 32.6 s, 2.605 s, -0.25 %;
batch (this tree's default) 34.1 s, bit-identical cost 39946.197361354934. S04 N baseline 18.3 s,
T 2.000 s; chain rule 26.1 s, T 2.035 s, +0.35 % (another SLSQP path with more polish). Per pass
(S02 QS, batch): degree 6 6.5 s, degree 7 5.3 s, polish on 241 points 6.1 s, on 481 points 14.5 s:
the polish is two thirds of the CPU time.

Run:  OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/synth_optimise_speed.py [--cases S02:QS,S04:N]
      [--max-degree 8] [--baseline-rev d1cc1d9] [--gradient chain]
Prints a readable table; the last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from _git_baseline import baseline_tree  # noqa: E402

from sts_monitor.core.synth import motion as mot  # noqa: E402
from sts_monitor.core.synth import motion_cost as mc  # noqa: E402
from sts_monitor.core.synth import optimizer as so  # noqa: E402
from sts_monitor.core.synth import session_plan as sp  # noqa: E402
from sts_monitor.core.synth import session_simulation as ss  # noqa: E402
from sts_monitor.core.synth import three_link_model as tlm  # noqa: E402

#: main before the chain-rule gradient (issue 16, this stop).
BASELINE_REV = "d1cc1d9"




def _run(code_root: Path, case: tuple[str, str], a: argparse.Namespace) -> dict:
    env = dict(os.environ, PYTHONPATH=str(code_root), OPENBLAS_NUM_THREADS="1")
    cmd = [sys.executable, str(REPO / "bench" / "_synth_optimise_case.py"), "--seed", str(a.seed),
           "--subjects", str(a.subjects), "--subject", case[0], "--strategy", case[1],
           "--max-degree", str(a.max_degree)]
    if a.gradient and code_root == REPO:
        cmd += ["--gradient", a.gradient]
    load0 = os.getloadavg()[0]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True, cwd=str(code_root)).stdout
    r = json.loads(out.strip().splitlines()[-1])
    r["load_before"] = load0
    return r


def _common_cost(body: tlm.ThreeLinkBody, strategy: str, pace: float, d: dict, grid: int) -> float:
    post = mot.Postures(**d["postures"])
    import numpy as np
    paths = mot.MotionPaths([np.array(t) for t in d["times"]], [np.array(v) for v in d["values"]], d["seat_height"], post)
    layout = mc.PathLayout(paths.degrees, post, paths.seat_height)
    terms = mc.cost_terms(body, layout, layout.pack(paths)[None], so.strategy_weights(strategy, pace), grid)
    return float(terms.objective[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--subjects", type=int, default=11)
    ap.add_argument("--cases", default="S02:QS,S04:N,S06:MT")
    ap.add_argument("--max-degree", type=int, default=8)
    ap.add_argument("--baseline-rev", default=BASELINE_REV)
    ap.add_argument("--check-grid", type=int, default=961)
    ap.add_argument("--cache-root", type=Path, default=Path("/tmp/sts_bench_optimise_speed"))
    ap.add_argument("--arms", default="baseline,current")
    ap.add_argument("--gradient", default="", help="the current arm's gradient method (chain or batch; '' = default)")
    a = ap.parse_args()
    cases = [tuple(c.split(":")) for c in a.cases.split(",") if c]
    roots = {"baseline": baseline_tree(a.baseline_rev, a.cache_root), "current": REPO}
    arms = [x for x in a.arms.split(",") if x]
    cfg = sp.SessionConfig(seed=a.seed, n_subjects=a.subjects)
    subjects = {s.subject: s for s in sp.draw_subjects(
        cfg, lambda sx, h, m: mot.thighs_horizontal_seat_height(tlm.make_body(sx, h, m)))}
    rows = []
    t0 = time.perf_counter()
    for case in cases:
        sub = subjects[case[0]]
        body = ss.subject_body(sub)
        row: dict = {"case": f"{case[0]}_{case[1]}"}
        for arm in arms:
            r = _run(roots[arm], case, a)
            r["common_cost"] = _common_cost(body, case[1], sub.pace_of(case[1]), r.pop("paths"), a.check_grid)
            row[arm] = r
            print(f"{row['case']:8s} {arm:9s} wall {r['wall_s']:7.1f} s  cpu {r['cpu_s']:7.1f} s  load "
                  f"{r['load_before']:.1f}->{r['load_after']:.1f}  T {r['duration_s']:.3f} s  cost {r['cost']:.1f}  "
                  f"cost@{a.check_grid} {r['common_cost']:.1f}  degree {max(r['passes'][-1][0])}  "
                  f"feasible {r['feasible']}  converged {r['converged']}", flush=True)
            for deg, cost, nit, dur, cpu in r["passes"]:
                print(f"    pass degree {max(deg):2d}  iterations {nit:3d}  cost {cost:.1f}  T {dur:.3f} s"
                      + (f"  cpu {cpu:.1f} s" if cpu is not None else ""), flush=True)
        if "baseline" in row and "current" in row:
            b, c = row["baseline"], row["current"]
            row["cpu_speedup"] = b["cpu_s"] / c["cpu_s"]
            row["wall_speedup"] = b["wall_s"] / c["wall_s"]
            row["duration_diff_s"] = c["duration_s"] - b["duration_s"]
            row["common_cost_diff_pct"] = 100.0 * (c["common_cost"] - b["common_cost"]) / b["common_cost"]
            print(f"{row['case']:8s} speed-up cpu x{row['cpu_speedup']:.2f} wall x{row['wall_speedup']:.2f}; "
                  f"duration {row['duration_diff_s']:+.3f} s; cost on the common grid {row['common_cost_diff_pct']:+.2f} %",
                  flush=True)
        rows.append(row)
    summary = {"bench": "synth_optimise_speed", "seed": a.seed, "max_degree": a.max_degree,
               "baseline_rev": a.baseline_rev, "check_grid": a.check_grid, "total_wall_s": round(time.perf_counter() - t0, 1),
               "cases": [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()
                          if not isinstance(v, dict)} | {arm: {k: row[arm][k] for k in
                          ("wall_s", "cpu_s", "load_before", "load_after", "duration_s", "cost", "common_cost",
                           "feasible", "converged")} for arm in arms if arm in row} for row in rows]}
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
