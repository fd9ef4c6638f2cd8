"""Driver of bench/synth_optimise_speed.py: one subject-strategy optimised by the code on sys.path.

Run by the bench in a subprocess with PYTHONPATH set to the arm's source tree (the baseline's
exported package or this tree); prints one JSON line: wall and CPU time, the returned paths and
the optimiser's own history.
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--subjects", type=int, required=True)
    ap.add_argument("--subject", required=True)
    ap.add_argument("--strategy", required=True)
    ap.add_argument("--max-degree", type=int, required=True)
    ap.add_argument("--initial-duration", type=float, default=3.5)
    ap.add_argument("--gradient", default="", help="optimize_sts's gradient method (this tree only; '' = its default)")
    a = ap.parse_args()
    from sts_monitor.core.synth import motion as mot
    from sts_monitor.core.synth import optimizer as so
    from sts_monitor.core.synth import session_plan as sp
    from sts_monitor.core.synth import session_simulation as ss
    from sts_monitor.core.synth import three_link_model as tlm

    cfg = sp.SessionConfig(seed=a.seed, n_subjects=a.subjects)
    subjects = sp.draw_subjects(cfg, lambda s, h, m: mot.thighs_horizontal_seat_height(tlm.make_body(s, h, m)))
    sub = next(s for s in subjects if s.subject == a.subject)
    body = ss.subject_body(sub)
    weights = so.strategy_weights(a.strategy, sub.pace_of(a.strategy))
    t0, c0 = time.perf_counter(), time.process_time()
    extra = {"gradient": a.gradient} if a.gradient else {}
    res = so.optimize_sts(body, sub.seat_height, a.strategy, weights=weights, max_degree=a.max_degree,
                          initial_duration=a.initial_duration, **extra)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(json.dumps({
        "wall_s": wall, "cpu_s": cpu, "load_after": os.getloadavg()[0],
        "cost": res.cost, "converged": bool(res.converged), "feasible": bool(res.history[-1].feasible),
        "duration_s": res.events().duration,
        "passes": [[list(h.degrees), h.cost, h.iterations, h.duration, getattr(h, "cpu_s", None)] for h in res.history],
        "paths": {"times": [t.tolist() for t in res.paths.times], "values": [v.tolist() for v in res.paths.values],
                  "seat_height": res.paths.seat_height, "postures": res.paths.postures.__dict__},
    }))


if __name__ == "__main__":
    main()
