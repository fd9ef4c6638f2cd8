"""Benchmark: leave-one-out evaluation (Holmes 2020 §2.5.3) and `fit`, each against a baseline in the same run.

Measures, on the trials written by ``sts-monitor fit`` (``--fit-dir``):

* the full leave-one-out evaluation of all four basin types with the Table 5 dilations on
  ``--workers`` processes (what ``sts-monitor evaluate --fit-dir`` runs): wall and CPU seconds,
  folds, Input Bounds share of successes kept;
* on the ``--baseline-groups`` largest subject-strategy groups, the whole leave-one-out (fits and
  checks) with the fast gauges and with the former path (every undecided step refined for 12
  facet-search iterations, the paper's LP form of eq. 2.16), CPU seconds of each and whether
  every prediction agrees;
* the Input Bounds fit of those groups' full training sets, batched (current) against one QP per
  knot and axis (former), CPU seconds;
* with ``--session DIR``: ``sts-monitor fit`` of that session (wall, read/prepare split, trials).

Usage::

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/evaluate_loo.py --fit-dir FIT_DIR [--workers 2]
        [--baseline-groups 1] [--session BAGS --fit-out DIR] [--skip-full]

Last line: a JSON object with the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _ib_per_knot(nts: list, mass: float) -> float:
    """CPU seconds of the former Input Bounds fit: one QP per well-determined knot and axis."""
    from sts_monitor.core.basin.fitting import _input_bounds_axis, _stack, well_determined_knots

    c0 = time.process_time()
    X, U, V = _stack(nts)
    for j in np.flatnonzero(well_determined_knots(X, V)):
        sel = V[:, j]
        for ax in range(2):
            _input_bounds_axis(X[sel, j], U[sel, j, ax])
    return time.process_time() - c0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fit-dir", type=Path, required=True)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--baseline-groups", type=int, default=1, help="largest groups run on the former path too")
    ap.add_argument("--skip-full", action="store_true", help="no full leave-one-out")
    ap.add_argument("--session", type=Path, help="bags to time `sts-monitor fit` on")
    ap.add_argument("--fit-out", type=Path, help="output folder of that fit (default: a temporary one)")
    args = ap.parse_args()

    from sts_monitor.io.trial_file import groups_from_fit_dir
    from sts_monitor.core.calibration.pipeline import fit_input_bounds_standardised, normalised_trials
    from sts_monitor.core.calibration.leave_one_out import _to_prepared, evaluate_all, evaluate_group
    from sts_monitor.core.calibration.tallies import tallies

    load = os.getloadavg()[0]
    groups, _ = groups_from_fit_dir(args.fit_dir, None)
    n_trials = sum(len(g[0]) for g in groups)
    n_folds = sum(sum(t.success for t in g[0]) for g in groups)
    out: dict[str, object] = {"n_groups": len(groups), "n_trials": n_trials, "n_folds": n_folds,
                              "workers": args.workers, "load_avg_1min_at_start": round(load, 2)}
    if not args.skip_full:
        t0 = time.perf_counter()
        evals = evaluate_all(groups, workers=args.workers, progress=True)
        wall = time.perf_counter() - t0
        res = [r for e in evals for r in e.results]
        ib = tallies(res)["table4"].get("inputbounds", {})
        out.update(loo_wall_s=round(wall, 1), loo_cpu_s=round(sum(e.cpu_seconds for e in evals), 1),
                   lp_solved=sum(e.n_lp for e in evals), steps_checked=sum(e.n_gauges for e in evals),
                   ib_success_pct=ib["successful"].percent if ib else None,
                   ib_failure_pct=ib["step_sit"].percent if ib else None)
        print(f"full leave-one-out: {n_trials} trials, {n_folds} folds, {len(groups)} groups: {wall:.1f} s wall, "
              f"{out['loo_cpu_s']} CPU-s on {args.workers} worker(s); {out['lp_solved']} LPs for "
              f"{out['steps_checked']} checked steps", flush=True)

    big = sorted(groups, key=lambda g: -sum(t.success for t in g[0]))[: max(0, args.baseline_groups)]
    fast_cpu = base_cpu = ib_batch = ib_loop = 0.0
    agree = total = 0
    for trs, mass in big:
        preds = {}
        for method in ("fast", "baseline"):
            c0 = time.process_time()
            ge = evaluate_group(trs, mass, gauge_method=method)
            dt = time.process_time() - c0
            if method == "fast":
                fast_cpu += dt
            else:
                base_cpu += dt
            preds[method] = {(r.trial_id, r.basin, r.dilation): r.prediction for r in ge.results}
        total += len(preds["baseline"])
        agree += sum(preds["fast"].get(k) == v for k, v in preds["baseline"].items())
        nts = normalised_trials([_to_prepared(t) for t in trs if t.success])
        c0 = time.process_time()
        fit_input_bounds_standardised(nts, mass)
        ib_batch += time.process_time() - c0
        ib_loop += _ib_per_knot(nts, mass)
        print(f"group {trs[0].subject} {trs[0].strategy} ({sum(t.success for t in trs)} folds): leave-one-out CPU "
              f"fast {fast_cpu:.1f} s vs former {base_cpu:.1f} s; IB fit batched {ib_batch:.3f} s vs per knot "
              f"{ib_loop:.3f} s", flush=True)
    if big:
        out.update(baseline_groups=[f"{g[0][0].subject} {g[0][0].strategy}" for g in big],
                   group_loo_cpu_fast_s=round(fast_cpu, 2), group_loo_cpu_former_s=round(base_cpu, 2),
                   group_loo_speedup=round(base_cpu / fast_cpu, 2) if fast_cpu > 0 else None,
                   predictions_agree=agree, predictions_total=total,
                   ib_fit_cpu_batched_s=round(ib_batch, 3), ib_fit_cpu_per_knot_s=round(ib_loop, 3))

    if args.session is not None:
        import subprocess
        import tempfile

        fit_out = args.fit_out or Path(tempfile.mkdtemp(prefix="bench_fit_")) / "fit"
        cmd = [sys.executable, "-m", "sts_monitor.cli", "fit", str(args.session), "--out", str(fit_out), "--quiet",
               "--workers", str(args.workers)]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=str(Path(__file__).resolve().parents[1]))
        wall = time.perf_counter() - t0
        head = next((ln for ln in proc.stdout.splitlines() if ln.startswith("fit:")), "")
        out.update(fit_wall_s=round(wall, 1), fit_rc=proc.returncode, fit_summary=head)
        print(f"fit of {args.session}: {wall:.1f} s wall (rc {proc.returncode}); {head}", flush=True)
    out["load_avg_1min_at_end"] = round(os.getloadavg()[0], 2)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
