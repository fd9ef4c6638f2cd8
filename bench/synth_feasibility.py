"""Issue 16 feasibility: does every subject get a nominal motion for every strategy, on the real optimiser?

The cohort, in this order: the drawn subject of ``--seed`` that last failed (seed 2026 S01: no
feasible N or MT motion at its own pace; the median-pace fallback of
``nominal_provider._nominal_with_pace_fallback`` had only been unit-tested), a 5th-percentile adult
(female, 1.50 m, 45 kg) and a 95th-percentile adult (male, 1.90 m, 110 kg) at the median pace, then
Holmes et al.'s eleven subjects (``subjects.json``: sex, stature, model mass; strength, pull factor and
pace drawn from ``--seed`` as ``session_plan.measured_subjects`` does, stool at thighs-horizontal).
Each (subject, strategy) is optimised cold from the slow initial motion by the provider's own worker
(``nominal_provider.optimise_job``: the starts of ``optimize_nominal``, then the median-pace fallback),
``--workers`` at a time. Each result is printed as it completes (feasible and how: start, fallback,
degree, convergence, duration; or the error) with its CPU time, and stored under ``--cache-dir`` in the
provider's file format and key, so ``sts-monitor simulate --seed SEED --cache-dir DIR`` reuses the
drawn subject's motions.

``--median-pace`` optimises every subject at the cohort's median pace: what the pace fallback runs
after the subject's own pace failed, without the failing starts first; ``--subjects S01,...`` keeps some.

Run:  OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/synth_feasibility.py [--seed 2026] [--cohort all]
      [--reference-dir ../shared/reference/sts_sb] [--cache-dir DIR]
The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from sts_monitor.core.synth import motion as mot  # noqa: E402
from sts_monitor.core.synth import nominal_provider as npv  # noqa: E402
from sts_monitor.core.synth import optimizer as so  # noqa: E402
from sts_monitor.core.synth import session_plan as sp  # noqa: E402
from sts_monitor.core.synth import session_simulation as ss  # noqa: E402
from sts_monitor.core.synth import three_link_model as tlm  # noqa: E402
from sts_monitor.io.reference_subjects import read_subjects  # noqa: E402

#: 5th- and 95th-percentile adults (stature, mass), as test_strength_and_passive's size range.
PERCENTILE_ADULTS = (("P05", "F", 1.50, 45.0), ("P95", "M", 1.90, 110.0))


def _thighs(sex: str, h: float, m: float) -> float:
    return mot.thighs_horizontal_seat_height(tlm.make_body(sex, h, m))


def _job(job: npv.OptimisationJob) -> tuple[dict | None, str, float]:
    c0 = time.process_time()
    try:
        return npv.optimise_job(job), "", time.process_time() - c0
    except npv.NominalMotionError as exc:
        return None, str(exc), time.process_time() - c0


def cohort(seed: int, which: str, reference: Path) -> list[tuple[str, sp.SubjectSpec]]:
    cfg = sp.SessionConfig(seed=seed, n_subjects=11)
    out: list[tuple[str, sp.SubjectSpec]] = []
    if which in ("all", "drawn"):
        out.append((f"seed{seed}", sp.draw_subjects(cfg, _thighs)[0]))
    if which in ("all", "percentiles"):
        for sid, sex, h, m in PERCENTILE_ADULTS:
            out.append(("percentile", sp.SubjectSpec(sid, sex, h, m, 1.0, round(_thighs(sex, h, m), 2), 1.0)))
    if which in ("all", "holmes") and (reference / "subjects.json").is_file():
        measured = [(s.subject, s.sex, s.height, s.mass) for s in read_subjects(reference)]
        out += [("holmes", s) for s in sp.measured_subjects(cfg, measured, _thighs)]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--cohort", default="all", choices=("all", "drawn", "percentiles", "holmes"))
    ap.add_argument("--strategies", default="N,MT,QS")
    ap.add_argument("--reference-dir", type=Path, default=REPO / ".." / "shared" / "reference" / "sts_sb")
    ap.add_argument("--cache-dir", type=Path, default=None)
    ap.add_argument("--max-degree", type=int, default=so.MAX_DEGREE)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--median-pace", action="store_true",
                    help="every subject at the cohort's median pace (what the pace fallback optimises; "
                         "skips the at-pace starts that fail first)")
    ap.add_argument("--subjects", default="", help="comma list of subject ids to keep (default all)")
    a = ap.parse_args()
    strategies = [s for s in a.strategies.split(",") if s]
    jobs = {}
    keep = {x for x in a.subjects.split(",") if x}
    for group, s in cohort(a.seed, a.cohort, a.reference_dir):
        if keep and s.subject not in keep:
            continue
        if a.median_pace:
            s = replace(s, pace=(1.0, 1.0, 1.0))
        for st in strategies:
            jobs[(group, s.subject, st)] = (s, npv.OptimisationJob(s, st, a.max_degree))
    t0 = time.perf_counter()
    rows = []
    with ProcessPoolExecutor(max_workers=a.workers) as pool:
        futures = {pool.submit(_job, job): key for key, (_, job) in jobs.items()}
        for fut in as_completed(futures):
            key = futures[fut]
            subject = jobs[key][0]
            d, err, cpu = fut.result()
            row = {"group": key[0], "subject": key[1], "strategy": key[2], "sex": subject.sex, "height": subject.height,
                   "mass": subject.mass, "seat": subject.seat_height, "pace": subject.pace_of(key[2]),
                   "cpu_s": round(cpu, 1), "wall_since_start_s": round(time.perf_counter() - t0, 1),
                   "load": round(os.getloadavg()[0], 1), "ok": d is not None}
            if d is not None:
                paths = npv.paths_from_dict(d)
                body = ss.subject_body(subject)
                row.update(duration_s=round(ss.nominal_events(body, paths).duration, 3),
                           feasible_1ms=bool(so.is_feasible(body, paths, dt=0.001)), start=paths.meta.get("start"),
                           pace_fallback=bool(paths.meta.get("pace_fallback", False)),
                           degree=paths.meta.get("degree"), converged=paths.meta.get("converged"))
                if a.cache_dir is not None:
                    key_s = npv.cache_key(subject, key[2], a.max_degree)
                    provider = npv.CachedNominalProvider(a.cache_dir, a.max_degree)
                    provider._store(key_s, d)
            else:
                row["error"] = err
            rows.append(row)
            print(json.dumps(row), flush=True)
    failed = [f"{r['subject']}_{r['strategy']}" for r in rows if not r["ok"]]
    print(json.dumps({"bench": "synth_feasibility", "seed": a.seed, "cohort": a.cohort, "motions": len(rows),
                      "feasible": sum(r["ok"] for r in rows), "failed": failed,
                      "pace_fallbacks": [f"{r['subject']}_{r['strategy']}" for r in rows if r.get("pace_fallback")],
                      "total_wall_s": round(time.perf_counter() - t0, 1),
                      "total_cpu_s": round(sum(r["cpu_s"] for r in rows), 1), "workers": a.workers}))


if __name__ == "__main__":
    main()
