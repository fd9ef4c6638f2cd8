"""Leave-one-out on small sessions of a known controller: Definition 2.2 (the baseline) against the population prior slope.

A lab's calibration is often 5-10 unperturbed rises. For published Input Bounds controllers
(Holmes et al. 2020, data doi 10.7302/mhjr-k798, CC BY 4.0) the bench generates ``n`` successful
trials on the TIPM (:mod:`sts_monitor.core.basin.known_controller_trials`, the trials of
``bench/fit_recovery.py``) and runs the project's leave-one-out (§2.5.3) on them: each trial is
checked against the Input Bounds basin fitted from the other ``n - 1``, with the slope of
Definition 2.2 (the default; refused below 5 training trials) and with the population prior
(median published ``K/m`` of the other subjects of the strategy, times the mass; offsets from the
trials). All trials are successes, so only the share kept is measured: a basin that is too large
also keeps them (``bench/fit_recovery.py`` gives the prior's support errors).

Run:  OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/small_session_loo.py [--counts 5,10] [--controllers S01_N,S05_MT,S09_QS]
Last line: one JSON object {"<n>": {"paper": [kept, judged], "prior": [kept, judged]}, ...}.
"""

from __future__ import annotations

import _basin_bench  # noqa: F401  (one BLAS thread, repo on sys.path)

import argparse
import json
import time

import numpy as np

from _basin_bench import REF
from sts_monitor.core.basin.known_controller_trials import TrialDesign, generate_trials
from sts_monitor.core.basin.reference_data import StsSbReference
from sts_monitor.core.basin.zonotope import Zonotope
from sts_monitor.core.calibration.leave_one_out import EvalTrial, evaluate_group
from sts_monitor.core.calibration.population_prior import population_slope

#: Trial durations mean, SD [s] per strategy (Holmes 2020, Table 1).
DURATIONS = {"N": (1.25, 0.23), "MT": (1.13, 0.21), "QS": (2.23, 0.89)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--counts", default="5,10")
    ap.add_argument("--controllers", default="S01_N,S05_MT,S09_QS")
    ap.add_argument("--max-order", type=float, default=50.0)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--ref", default=str(REF))
    a = ap.parse_args()
    ref = StsSbReference(a.ref)
    counts = [int(c) for c in a.counts.split(",")]
    tally = {n: {"paper": [0, 0], "prior": [0, 0]} for n in counts}
    t0 = time.perf_counter()
    for name in a.controllers.split(","):
        subj, st = int(name[1:3]), name.split("_")[1]
        true = ref.controller(subj, st, "inputbounds")
        c0, g0 = ref.naive_basin(subj, st)
        gen = generate_trials(true, ref.target_set(subj, st), Zonotope(c0[0], g0[0] / 1.05), max(counts),
                              np.random.default_rng([a.seed, subj]), TrialDesign(), DURATIONS[st])
        prior = population_slope(ref, st, true.mass, exclude=(subj,))
        for n in counts:
            trials = [EvalTrial(trial_id=f"t{i}", subject=name[:3], strategy=st, condition="nominal", outcome="success",
                                force_level="", states=t.states, inputs=t.inputs, valid=t.valid, T=t.duration,
                                pert_norm=float("nan"), step_norm=float("nan"), sit_norm=float("nan"))
                      for i, t in enumerate(gen.trials[:n])]
            for slope in ("paper", "prior"):
                ge = evaluate_group(trials, true.mass, basin_types=("inputbounds",), dilations=(1.0,),
                                    max_order=a.max_order, ib_slope=slope, prior_slope=prior)
                res = [r for r in ge.results if r.basin == "inputbounds"]
                kept = sum(r.correct for r in res)
                tally[n][slope][0] += kept
                tally[n][slope][1] += len(res)
                print(f"{name} n = {n:2d} (folds of {n - 1}) {slope:5s}: held-out successes kept {kept}/{len(res)}"
                      + (f"; {len(ge.skipped)} fold(s) refused ({ge.skipped[0]})" if ge.skipped else ""), flush=True)
    for n in counts:
        print(f"all, n = {n:2d}: " + ", ".join(f"{s} {k}/{j}" for s, (k, j) in tally[n].items()))
    print(f"{time.perf_counter() - t0:.0f} s")
    print(json.dumps({str(n): v for n, v in tally.items()}))


if __name__ == "__main__":
    main()
