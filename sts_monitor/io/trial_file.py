"""The segmented trials of one subject as ``<subject>_trials.npz`` (written by ``fit``, read by ``evaluate`` and ``report``).

Layout: per trial ``i`` the arrays ``t<i>/states`` (201, 4) and ``t<i>/inputs`` (201, 2) at the
knots k/200, ``t<i>/valid`` (201,) and ``t<i>/kin`` (N, 5: t, x, y, v_x, v_y in basin coordinates,
at a quarter of the recording rate); ``meta`` is a JSON list with one object per trial (ids,
labels, outcome and its source, segmentation T and start, normalised perturbation / step / sit /
record-end times or null, seat-off time, ground truth, foot geometry).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sts_monitor.core.calibration.leave_one_out import EvalTrial
from sts_monitor.core.calibration.pipeline import GroupResult
from sts_monitor.errors import StsMonitorError
from sts_monitor.io.profile import ProfileError, load_profile

TrialRecord = dict[str, Any]
"""One trial of the file: its ``meta`` entry with the arrays ``states``, ``inputs``, ``valid``, ``kin``."""


class TrialFileError(StsMonitorError):
    """A fit folder without trial files, or not a folder (the message names it)."""


def _f(v: float | None) -> float | None:
    return None if v is None or not np.isfinite(v) else float(v)


def save_trials(path: Path, groups: Mapping[str, GroupResult]) -> None:
    """Write the segmented trials of one subject (``groups`` per strategy) to ``path``."""
    arrays: dict[str, np.ndarray] = {}
    meta: list[dict[str, Any]] = []
    for _, g in sorted(groups.items()):
        for t in g.trials:
            assert t.segment is not None and t.states_knots is not None
            assert t.inputs_knots is not None and t.valid_knots is not None
            i = len(meta)
            arrays[f"t{i}/states"] = t.states_knots
            arrays[f"t{i}/inputs"] = t.inputs_knots
            arrays[f"t{i}/valid"] = t.valid_knots
            arrays[f"t{i}/kin"] = np.concatenate([t.kin.t[:, None], t.kin.pos, t.kin.vel], axis=1)
            meta.append({"trial_id": t.trial_id, "subject": t.subject, "strategy": t.strategy,
                         "condition": t.condition, "outcome": t.outcome, "outcome_source": t.outcome_source,
                         "force_level": t.force_level, "direction": t.direction, "T": t.segment.T,
                         "start": t.segment.start, "pert_norm": _f(t.pert_norm), "step_norm": _f(t.step_norm),
                         "sit_norm": _f(t.sit_norm), "record_end_norm": _f(t.record_end_norm),
                         "seat_off": t.truth.get("seat_off"), "truth": t.truth,
                         "foot": t.foot})
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez_compressed(path, **arrays)  # type: ignore[arg-type]  # numpy's stub reads **arrays as allow_pickle


def load_trials(path: Path) -> list[TrialRecord]:
    """Inverse of :func:`save_trials`: one record per trial, in the order written."""
    z = np.load(path, allow_pickle=False)
    meta = json.loads(str(z["meta"]))
    out = []
    for i, m in enumerate(meta):
        d = dict(m)
        d["states"] = z[f"t{i}/states"]
        d["inputs"] = z[f"t{i}/inputs"]
        d["valid"] = z[f"t{i}/valid"].astype(bool)
        d["kin"] = z[f"t{i}/kin"]
        out.append(d)
    return out


def eval_trial_from_record(d: TrialRecord) -> EvalTrial:
    """What the leave-one-out evaluation needs of a record (null times become NaN)."""
    nan = float("nan")
    return EvalTrial(
        trial_id=d["trial_id"], subject=d["subject"], strategy=d["strategy"], condition=d["condition"],
        outcome=d["outcome"], force_level=d.get("force_level") or "", states=d["states"],
        inputs=d["inputs"], valid=d["valid"], T=float(d["T"]),
        pert_norm=nan if d["pert_norm"] is None else d["pert_norm"],
        step_norm=nan if d["step_norm"] is None else d["step_norm"],
        sit_norm=nan if d["sit_norm"] is None else d["sit_norm"],
        record_end_norm=nan if d.get("record_end_norm") is None else d["record_end_norm"])


def groups_from_fit_dir(fit_dir: Path, subjects: list[str] | None) -> tuple[list[tuple[list[EvalTrial], float]], list[str]]:
    """The evaluation groups (trials of one subject and strategy, with the subject's mass) of a fit folder.

    Reads every ``<subject>_trials.npz`` (only ``subjects`` when given) and the mass from the
    subject's profile; a subject whose profile cannot be read is skipped and named in the second
    return value.
    """
    if not fit_dir.is_dir():
        raise TrialFileError(f"--fit-dir: {fit_dir} is not a folder")
    files = sorted(fit_dir.glob("*_trials.npz"))
    if not files:
        raise TrialFileError(f"--fit-dir: no <subject>_trials.npz in {fit_dir} (run `sts-monitor fit` first)")
    groups: list[tuple[list[EvalTrial], float]] = []
    skipped: list[str] = []
    for f in files:
        sub = f.name[: -len("_trials.npz")]
        if subjects and sub not in subjects:
            continue
        try:
            mass = load_profile(fit_dir / f"{sub}.npz").mass_kg
        except ProfileError as exc:
            skipped.append(f"subject {sub}: {exc}; not evaluated")
            continue
        by_st: dict[str, list[EvalTrial]] = {}
        for d in load_trials(f):
            by_st.setdefault(d["strategy"], []).append(eval_trial_from_record(d))
        groups.extend((trs, mass) for _, trs in sorted(by_st.items()))
    return groups, skipped
