"""Where our leave-one-out differs from Holmes Table 4: successes kept per trial condition and strategy, ours vs the paper.

Table 4 (Holmes et al. 2020) pools every successful trial of a basin type. The paper's per-trial
results (../shared/reference/sts_sb/trials.csv; Holmes et al. 2020, R. Soc. Open Sci. 7:191410,
data doi 10.7302/mhjr-k798, CC BY 4.0) split that figure by condition (nominal, foot shift, cable
pull) and strategy, and give where each success left the basin (first exit, share of the rise).
This bench puts the same split of our ``sts-monitor evaluate`` output (``predictions.csv``, no
dilation) beside it, so a gap in Table 4 can be traced: a fault of the definition or of the check
shifts every condition the same way; a difference in the trials (the synthesiser's pulls, foot
shifts or strategies) shows in some conditions only.

With ``--fit-dir`` (the folder of ``sts-monitor fit`` whose trials were evaluated) it also refits the
Input Bounds controller of every subject and strategy from all its successes (Definition 2.2, the
default fit) and compares the width of its bound box, ``b_ub - b_lb`` over ``m g`` (median over knots
20-180, then subjects), with the published controllers' of the same strategy: the box is the input
variability of the successful trials, and the basin grows with it.

Run:  .venv/bin/python bench/table4_conditions.py PREDICTIONS_CSV [--fit-dir FIT] [--ref ../shared/reference/sts_sb]
Last line: one JSON object {basin: {"ours": {group: [kept, n]}, "paper": {...}, "exit_at_start": ...},
"ib_box_width_over_mg": {strategy: {"ours": [x, y], "published": [x, y]}}}.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections import defaultdict
from pathlib import Path

REF = Path(__file__).resolve().parents[1] / ".." / "shared" / "reference" / "sts_sb"
#: Basin type names: ours (predictions.csv) -> the paper's (trials.csv).
BASINS = {"inputbounds": "InputBounds", "fffb": "FFFB", "lqr": "LQR", "naive": "naive"}


def _condition(name: str) -> str:
    """nominal / footshift / pull, from either table's condition names."""
    n = name.lower()
    return "footshift" if n.startswith("foot") else "pull" if n.startswith("pull") else "nominal"


def _num(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def _median(v: list[float]) -> float:
    v = sorted(x for x in v if not math.isnan(x))
    if not v:
        return math.nan
    m = len(v) // 2
    return v[m] if len(v) % 2 else (v[m - 1] + v[m]) / 2.0


def tally(rows: list[dict[str, str]], kept_key: str, exit_key: str) -> dict[str, object]:
    """Successes kept per condition, per strategy and overall; exits at the first checked step."""
    groups: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    exits: list[float] = []
    at_start = [0, 0]
    for r in rows:
        ok = int(r[kept_key] in ("1", "True", "true"))
        for g in ("all", "cond " + _condition(r["condition"]), "strategy " + r["strategy"]):
            groups[g][0] += ok
            groups[g][1] += 1
        if not ok:
            e = _num(r[exit_key])
            exits.append(e)
            if _condition(r["condition"]) != "pull":  # a pulled trial is checked from the pull onset
                at_start[1] += 1
                at_start[0] += int(e == 0.0)
    return {"groups": dict(groups), "exit_median": _median(exits), "exit_at_start": at_start}


def box_widths(fit_dir: Path, ref_dir: Path) -> dict[str, dict[str, list[float]]]:
    """Input Bounds box width over m g, ours (refitted from the fit folder's successes) and published."""
    import numpy as np

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from sts_monitor.core.basin.fitting import fit_input_bounds
    from sts_monitor.core.basin.reference_data import StsSbReference
    from sts_monitor.core.basin.tipm import GRAVITY, NormalisedTrial
    from sts_monitor.errors import StsMonitorError
    from sts_monitor.io.trial_file import groups_from_fit_dir

    groups, _ = groups_from_fit_dir(fit_dir, None)
    ref = StsSbReference(ref_dir)
    ours: dict[str, list[np.ndarray]] = defaultdict(list)
    pub: dict[str, list[np.ndarray]] = defaultdict(list)
    for trials, mass in groups:
        ok = [t for t in trials if t.success]
        if not ok:
            continue
        st = ok[0].strategy
        try:
            c = fit_input_bounds([NormalisedTrial(t.states, t.inputs, t.valid, t.T) for t in ok], mass)
        except StsMonitorError:
            continue
        ours[st].append(np.median((c.b_ub - c.b_lb)[20:181], axis=0) / (mass * GRAVITY))
    for st in ours:
        for subj in range(1, 12):
            c = ref.controller(subj, st, "inputbounds")
            pub[st].append(np.median((c.b_ub - c.b_lb)[20:181], axis=0) / (c.mass * GRAVITY))
    return {st: {"ours": np.median(ours[st], axis=0).tolist(), "published": np.median(pub[st], axis=0).tolist(),
                 "groups": [len(ours[st]), len(pub[st])]} for st in sorted(ours)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("predictions", help="predictions.csv of `sts-monitor evaluate`")
    ap.add_argument("--ref", default=str(REF))
    ap.add_argument("--fit-dir", default="", help="the fit folder: also compare the Input Bounds box widths")
    a = ap.parse_args()
    ref = Path(a.ref) / "trials.csv"
    if not ref.is_file():
        print(f"reference trials not found at {ref}", file=sys.stderr)
        sys.exit(2)
    with open(a.predictions, newline="", encoding="utf-8") as fh:
        ours_all = [r for r in csv.DictReader(fh) if r["outcome"] == "success" and _num(r["dilation"]) == 1.0]
    with open(ref, newline="", encoding="utf-8") as fh:
        paper_all = [r for r in csv.DictReader(fh) if r["classification"] == "success"]
    out: dict[str, object] = {}
    print("Successes kept inside the leave-one-out basin (no dilation): ours | paper (Holmes 2020 trials.csv)")
    for ob, pb in BASINS.items():
        ours = tally([r for r in ours_all if r["basin"] == ob], "correct", "first_exit_percent")
        paper = tally([r for r in paper_all if r["basin_type"] == pb], "prediction_correct", "firstexit_percent")
        og, pg = ours["groups"], paper["groups"]
        assert isinstance(og, dict) and isinstance(pg, dict)
        if not og:
            continue
        print(f"{ob}:")
        for g in sorted(set(og) | set(pg), key=lambda s: (s != "all", s)):
            o, p = og.get(g, [0, 0]), pg.get(g, [0, 0])
            fo = f"{o[0]:4d}/{o[1]:<4d} {100 * o[0] / o[1]:5.1f} %" if o[1] else "       -       "
            fp = f"{p[0]:4d}/{p[1]:<4d} {100 * p[0] / p[1]:5.1f} %" if p[1] else "       -       "
            gap = f"{100 * (o[0] / o[1] - p[0] / p[1]):+6.1f}" if o[1] and p[1] else ""
            print(f"  {g:14s} {fo} | {fp}  {gap}")
        oa, pa = ours["exit_at_start"], paper["exit_at_start"]
        assert isinstance(oa, list) and isinstance(pa, list)
        print(f"  missed successes: first exit median {ours['exit_median']:.3f} | {paper['exit_median']:.3f} of the "
              f"rise; unpulled ones leaving at the first step {oa[0]}/{oa[1]} | {pa[0]}/{pa[1]}")
        out[ob] = {"ours": og, "paper": pg, "exit_median": [ours["exit_median"], paper["exit_median"]],
                   "exit_at_start": [oa, pa]}
    if a.fit_dir:
        widths = box_widths(Path(a.fit_dir), Path(a.ref))
        print("Input Bounds box width b_ub - b_lb over m g (median over knots 20-180, then subjects; u_x, u_y): "
              "ours refitted from all successes | published")
        for st, w in widths.items():
            print(f"  {st:3s} {w['ours'][0]:.3f} {w['ours'][1]:.3f} | {w['published'][0]:.3f} {w['published'][1]:.3f}"
                  f"  ({w['groups'][0]} | {w['groups'][1]} subjects)")
        out["ib_box_width_over_mg"] = widths
    print(json.dumps(out))


if __name__ == "__main__":
    main()
