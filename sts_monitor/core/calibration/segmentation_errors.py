"""How well the Appendix-B segmentation found each trial's start and duration, against a session's ground truth.

Holmes et al. 2020 Appendix B estimates the start and the duration T of every trial; a simulated
session (or a lab with a reference method) carries the true values as ``truth["start"]`` and
``truth["T"]``. The end error (start + T) separates a shifted onset from a wrong duration.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sts_monitor.core.calibration.pipeline import GroupResult


def _stats(v: list[float]) -> dict[str, float]:
    a = np.abs(np.asarray(v))
    return {"n": int(a.size), "median_abs_s": float(np.median(a)), "p95_abs_s": float(np.percentile(a, 95)),
            "mean_signed_s": float(np.mean(v)), "median_signed_s": float(np.median(v))}


def segmentation_errors(groups: Mapping[tuple[str, str], GroupResult]) -> dict[str, Any]:
    """Start, T and end (start + T) errors against the ground truth (``true_start_s``, ``true_T_s``
    of the bags), per strategy, over all trials and over the successful ones (key ``<st> success``),
    plus ``all`` strategies together; ``trials`` lists every trial's values.

    ``groups`` are the segmented trials per (subject, strategy); trials without ground truth are left out.
    """
    per: dict[str, dict[str, list[float]]] = {}
    rows = []
    for (_, st), g in sorted(groups.items()):
        for t in g.trials:
            if t.segment is None or "T" not in t.truth or "start" not in t.truth:
                continue
            e_T = t.segment.T - t.truth["T"]
            e_s = t.segment.start - t.truth["start"]
            keys = [st] + ([f"{st} success"] if t.outcome == "success" else [])
            for key in keys:
                d = per.setdefault(key, {"T": [], "start": [], "end": []})
                d["T"].append(e_T)
                d["start"].append(e_s)
                d["end"].append(e_T + e_s)
            rows.append({"trial_id": t.trial_id, "strategy": st, "condition": t.condition, "outcome": t.outcome,
                         "T": t.segment.T, "true_T": t.truth["T"], "start": t.segment.start,
                         "true_start": t.truth["start"], "method": t.segment.method})
    summary = {st: {k: _stats(v) for k, v in d.items()} for st, d in sorted(per.items())}
    plain = [d for st, d in per.items() if not st.endswith(" success")]
    if plain:
        summary["all"] = {k: _stats([e for d in plain for e in d[k]]) for k in ("T", "start", "end")}
    return {"summary": summary, "trials": rows}


def segmentation_text(seg: dict[str, Any]) -> str:
    """The summary of :func:`segmentation_errors` as a table (one line per strategy)."""
    lines = ["Segmentation vs ground truth (|error| median / p95 and signed median, s; end = start + T)",
             f"{'strategy':<11} {'n':>4}  {'T median':>9} {'T p95':>7} {'T bias':>7}  "
             f"{'start median':>12} {'start p95':>9} {'start bias':>10}  {'end median':>10} {'end bias':>8}"]
    for st, d in seg["summary"].items():
        e = d.get("end", {"median_abs_s": float("nan"), "median_signed_s": float("nan")})
        lines.append(f"{st:<11} {d['T']['n']:>4}  {d['T']['median_abs_s']:>9.3f} {d['T']['p95_abs_s']:>7.3f} "
                     f"{d['T']['median_signed_s']:>+7.3f}  {d['start']['median_abs_s']:>12.3f} "
                     f"{d['start']['p95_abs_s']:>9.3f} {d['start']['median_signed_s']:>+10.3f}  "
                     f"{e['median_abs_s']:>10.3f} {e['median_signed_s']:>+8.3f}")
    return "\n".join(lines) + "\n"
