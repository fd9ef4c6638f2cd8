"""Diagnosis: where do successful trials leave their leave-one-out Input Bounds basin?

For every successful trial that ``sts-monitor evaluate`` predicted to fail with Input Bounds, the
fold basin (all other successes) is rebuilt and the gauge of eq. (2.16) solved exactly at every
checked step: first exit (%STS), share of checked steps outside, maximum gauge, and the state
component that deviates most from the set centre at the first exit (relative to the set's
interval-hull half-width). Also the Input Bounds share kept by group size and by condition, and
the segmentation error of exited vs kept successes (when the fit had ground truth).

Usage::

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/ib_exits.py --fit-dir FIT_DIR --eval-dir EVAL_DIR

Last line: a JSON object with the figures.
"""

from __future__ import annotations

import argparse
import collections
import csv
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

NAMES = ("r_x", "w_x", "r_y", "w_y")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fit-dir", type=Path, required=True)
    ap.add_argument("--eval-dir", type=Path, required=True)
    args = ap.parse_args()

    from sts_monitor.io.trial_file import groups_from_fit_dir
    from sts_monitor.core.calibration.pipeline import FitSettings, fit_basins
    from sts_monitor.core.calibration.leave_one_out import _lp, _to_prepared

    rows = [r for r in csv.DictReader(open(args.eval_dir / "predictions.csv")) if r["basin"] == "inputbounds"]
    pred = {(r["subject"], r["trial_id"]): r for r in rows}
    seg_file = args.fit_dir / "segmentation.json"
    seg = {t["trial_id"]: t for t in json.loads(seg_file.read_text())["trials"]} if seg_file.is_file() else {}
    groups, _ = groups_from_fit_dir(args.fit_dir, None)
    exits = []
    for trs, mass in groups:
        succ = [t for t in trs if t.success]
        for i, tr in enumerate(succ):
            p = pred.get((tr.subject, tr.trial_id))
            if p is None or p["prediction"] == "success":
                continue
            rest = [_to_prepared(t) for j, t in enumerate(succ) if j != i]
            b = fit_basins(rest, mass, FitSettings(controllers=("inputbounds",))).basins["inputbounds"]
            start = float(tr.pert_norm) if np.isfinite(tr.pert_norm) else 0.0
            ks = [k for k in range(200) if k / 200 >= max(0.0, start)]
            g = np.array([_lp(b.centers[k], b.generators[k], tr.states[k]) for k in ks])
            out = [k for k, v in zip(ks, g) if v > 1.0]
            if not out:
                continue
            k0 = out[0]
            dev = (tr.states[k0] - b.centers[k0]) / np.abs(b.generators[k0]).sum(axis=1)
            s = seg.get(tr.trial_id)
            exits.append({"trial": tr.trial_id, "condition": tr.condition, "first_exit": k0 / 200,
                          "share_out": len(out) / len(ks), "max_gauge": float(g.max()),
                          "component": NAMES[int(np.argmax(np.abs(dev)))],
                          "T_err": (s["T"] - s["true_T"]) if s else None})
            print(json.dumps(exits[-1]), flush=True)
    succ_rows = [r for r in rows if r["outcome"] == "success"]
    by_group: dict[tuple[str, str], list[bool]] = collections.defaultdict(list)
    for r in succ_rows:
        by_group[(r["subject"], r["strategy"])].append(r["prediction"] == "success")
    size = collections.defaultdict(lambda: [0, 0])
    for v in by_group.values():
        key = "<=8" if len(v) <= 8 else ("9-14" if len(v) <= 14 else ">=15")
        size[key][0] += sum(v)
        size[key][1] += len(v)
    cond = collections.defaultdict(lambda: [0, 0])
    for r in succ_rows:
        cond[r["condition"]][0] += r["prediction"] == "success"
        cond[r["condition"]][1] += 1
    kept_T = [seg[r["trial_id"]]["T"] - seg[r["trial_id"]]["true_T"] for r in succ_rows
              if r["prediction"] == "success" and r["trial_id"] in seg]
    fe = [e["first_exit"] for e in exits]
    res = {
        "n_exited": len(exits),
        "first_exit_quartiles": [round(float(q), 3) for q in np.percentile(fe, [0, 25, 50, 75, 100])] if fe else None,
        "component_at_first_exit": dict(collections.Counter(e["component"] for e in exits)),
        "condition_of_exited": dict(collections.Counter(e["condition"] for e in exits)),
        "median_share_of_checked_steps_outside": round(float(np.median([e["share_out"] for e in exits])), 3)
        if exits else None,
        "median_max_gauge": round(float(np.median([e["max_gauge"] for e in exits])), 3) if exits else None,
        "kept_by_group_size": {k: {"kept": v[0], "of": v[1]} for k, v in sorted(size.items())},
        "kept_by_condition": {k: {"kept": v[0], "of": v[1]} for k, v in sorted(cond.items())},
        "T_err_median_exited_s": round(float(np.median([e["T_err"] for e in exits if e["T_err"] is not None])), 3)
        if any(e["T_err"] is not None for e in exits) else None,
        "T_err_median_kept_s": round(float(np.median(kept_T)), 3) if kept_T else None,
    }
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
