"""Accuracy of a replay (= a live run) against a session bag's ground truth and the offline Appendix-B check.

:func:`evaluate_session` scores the outputs of :func:`sts_monitor.io.replay.run_replay` trial by
trial: the online DANGER predictions against the labelled outcomes and failure onsets, the
monitor's own STEP/SIT and ONSET detections, the offline check of Holmes et al. 2020 §2.5.3 with
the Appendix-B segmentation on the same trials, and the online duration estimate T̂ against the
offline T and the synthesiser's true T.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.basin.trajectory_check import GaugeSource, check_trajectory
from sts_monitor.core.body.offline_filter import filter_and_differentiate
from sts_monitor.core.body.whole_body_com import SegmentTable, com_from_markers, segment_table
from sts_monitor.core.live.monitor import AlertSample, BalanceSample, EventSample
from sts_monitor.core.profile import SubjectProfile
from sts_monitor.core.segmentation.offline import Kinematics, Template, segment_trial
from sts_monitor.errors import StsMonitorError
from sts_monitor.io.replay import FAILURES, ReplayResult
from sts_monitor.io.session_reader import RawTrial, read_session

Row = dict[str, Any]
"""One trial's figures (JSON-ready)."""

PERCENT_BINS = [round(0.1 * i, 1) for i in range(1, 11)]
"""The %STS (as fractions) at which T̂ is compared with T: 10 %, 20 %, ..., 100 %."""

_LEVEL_DANGER = 2
_KIND_ONSET, _KIND_STEP, _KIND_SIT = 0, 3, 4
_PHASES_TIMED = (1, 2, 3)  # RISING, STANDING, FAILED: T̂ is the monitor's estimate there


class _StateIndex:
    """The replay's BalanceStates with their stamps, searchable by time."""

    def __init__(self, states: list[BalanceSample], lag_ns: int) -> None:
        self.states = states
        self.stamps: NDArray[np.int64] = np.array([s.stamp_ns for s in states], dtype=np.int64)
        self.lag_ns = lag_ns  # the CoM filter's lag: a state judges the body this long before its stamp

    @property
    def last_ns(self) -> int:
        return int(self.stamps[-1]) if len(self.stamps) else -1

    def span(self, start_ns: int, end_ns: int) -> tuple[int, int]:
        """Index range of the states stamped within [start_ns, end_ns)."""
        i0, i1 = np.searchsorted(self.stamps, [start_ns, end_ns])
        return int(i0), int(i1)

    def at(self, i0: int, i1: int, t_ns: int) -> BalanceSample | None:
        """The first state of [i0, i1) that judges the body at ``t_ns`` or later (None past the end)."""
        j = int(np.searchsorted(self.stamps[i0:i1], t_ns + self.lag_ns)) + i0
        return self.states[j] if j < i1 else None

    def t_hat_errors(self, i0: int, i1: int, trial_ns: int, start: float, T: float) -> dict[float, float]:
        """|T̂ - T| / T at each of :data:`PERCENT_BINS` of the motion starting ``start`` s into the trial."""
        errs = {}
        for b in PERCENT_BINS:
            s = self.at(i0, i1, trial_ns + int(round((start + b * T) * 1e9)))
            if s is not None and s.phase in _PHASES_TIMED and math.isfinite(s.duration_estimate):
                errs[b] = abs(s.duration_estimate - T) / T
        return errs


def _pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def _online_columns(row: Row, alerts: list[AlertSample], fail_ns: int | None) -> None:
    """Online: a failure is caught by a DANGER prediction before its onset; one in a success is a false alarm."""
    preds = [a for a in alerts if a.level == _LEVEL_DANGER and not a.reason.endswith("detected")]
    if fail_ns is not None:
        early = [a for a in preds if a.stamp_ns < fail_ns]
        row["online_fail"] = bool(early)
        if early:
            row["lead_s"] = (fail_ns - early[0].stamp_ns) * 1e-9
            row["predicted_mode"] = FAILURES[early[0].predicted_failure].lower()
            row["predicted_lead_s"] = early[0].lead_time
    else:
        row["online_fail"] = bool(preds)
        row["false_alarms"] = len(preds)


def _detection_columns(row: Row, events: list[EventSample], tr: RawTrial) -> None:
    """The monitor's own detections: outcome (first STEP/SIT event) and onset (against the true start)."""
    fails = [e for e in events if e.kind in (_KIND_STEP, _KIND_SIT)]
    row["detected"] = "success" if not fails else ("step" if fails[0].kind == _KIND_STEP else "sit")
    if fails:
        row["detected_at_s"] = (fails[0].stamp_ns - tr.start_ns) * 1e-9
    onsets = [e for e in events if e.kind == _KIND_ONSET]
    row["onsets"] = len(onsets)
    det = tr.detail if isinstance(tr.detail, dict) else {}
    if onsets and det.get("true_start_s") is not None:
        row["onset_error_s"] = (onsets[0].stamp_ns - tr.start_ns) * 1e-9 - float(det["true_start_s"])


def _true_motion(tr: RawTrial) -> tuple[float, float] | None:
    """The synthesiser's (onset, standing) [s into the trial]: TRIAL_START ``true_start_s`` +
    ``true_T_s``, else ``events_s`` onset and standing; None when the session does not carry them."""
    det = tr.detail if isinstance(tr.detail, dict) else {}
    ev = det.get("events_s", {}) if isinstance(det.get("events_s"), dict) else {}
    if det.get("true_T_s") is not None and det.get("true_start_s") is not None:
        ev = {"onset": float(det["true_start_s"]), "standing": float(det["true_start_s"]) + float(det["true_T_s"])}
    if ev.get("onset") is None or ev.get("standing") is None:
        return None
    return float(ev["onset"]), float(ev["standing"])


def _offline_columns(row: Row, tr: RawTrial, strategy: str, gauge: GaugeSource, template: Template, table: SegmentTable,
                     origin: tuple[float, float], kinds: dict[str, float], index: _StateIndex) -> None:
    """Offline Appendix B (Holmes 2020 §2.5.3) and the T̂ errors; raises StsMonitorError when it cannot segment."""
    t_pert = kinds.get("PERTURBATION_ONSET")
    if tr.markers:
        com, valid, _ = com_from_markers(tr.marker_t, tr.markers, tr.visible, table)
        t, com = tr.marker_t[valid], com[valid]
    else:  # a CoM-only session: the recorded /sts/com, as `fit --com-source com` takes it
        ok = np.all(np.isfinite(tr.com_pos), axis=1)
        t, com = tr.com_t[ok], tr.com_pos[ok]
    p, v, a = filter_and_differentiate(t, com - np.array(origin))
    seg = segment_trial(Kinematics(t, p, v, a), template, strategy, t_pert)
    T, start = seg.T, seg.start
    pct = (t - start) / T
    x = np.stack([p[:, 0], T * v[:, 0], p[:, 1], T * v[:, 1]], axis=1)
    norm = lambda tt: None if tt is None else max(0.0, (tt - start) / T)  # noqa: E731
    chk = check_trajectory(gauge, states_at_steps(pct, x), norm(t_pert),
                           norm(kinds.get("STEP")), norm(kinds.get("SIT")))
    row.update({"offline_T": T, "offline_fail": chk.prediction == "fail", "offline_max_beta": chk.max_gauge})
    i0, i1 = index.span(tr.start_ns, tr.end_ns)
    row["T_hat_rel_error"] = index.t_hat_errors(i0, i1, tr.start_ns, start, T)
    truth = _true_motion(tr)
    if truth is not None:
        onset, standing = truth
        T_true = standing - onset
        row["true_T"] = T_true
        row["T_hat_rel_error_truth"] = index.t_hat_errors(i0, i1, tr.start_ns, onset, T_true)
        row["offline_T_rel_error_truth"] = abs(T - T_true) / T_true
        if t_pert is not None:  # T_hat (frozen at the pull) and the %STS the monitor gave the pull
            s = index.at(i0, i1, tr.start_ns + int(round(t_pert * 1e9)))
            if s is not None and math.isfinite(s.duration_estimate):
                row["T_hat_ratio_at_pull"] = s.duration_estimate / T_true
                row["pull_percent_error"] = s.percent_sts - (t_pert - onset) / T_true
    row["online_onset_found"] = any(s.phase == 1 for s in index.states[i0:i1])


def states_at_steps(percent: NDArray[np.float64], states: NDArray[np.float64], n_steps: int = 200) -> NDArray[np.float64]:
    """States at ``tau_k = k / n_steps`` linearly interpolated between samples, as the fit normalises its
    trials (:func:`~sts_monitor.core.calibration.pipeline.normalise`); the nearest sample, at 100-120 Hz,
    is up to half a frame (0.4 % of a 1.2 s rise) off the knot, enough to put a training trial outside
    the tight naive box it was fitted into."""
    tk = np.arange(n_steps) / n_steps
    return np.stack([np.interp(tk, percent, states[:, j]) for j in range(states.shape[1])], axis=1)


def trial_origin(tr: RawTrial, default: tuple[float, float]) -> tuple[float, float]:
    """The trial's own basin origin, as the fit takes it (:func:`~sts_monitor.core.calibration.pipeline.basin_origin`:
    the initial toe marker, else the TRIAL_START label ``foot.mtp_x_m``); ``default`` (the profile's
    origin) when the trial has neither.

    The offline check judges each trial in the coordinates its basin was fitted in: with the
    profile's single origin a foot-shift trial sits the shift away from where it was fitted, and
    the two checks of one trial disagreed (in-fit gauge 1.0, offline 3-6, on a 5-10 cm shift).
    """
    from sts_monitor.core.calibration.pipeline import CalibrationError, basin_origin
    from sts_monitor.io.session_reader import trial_input

    try:
        o = basin_origin(trial_input(tr)).origin
    except (CalibrationError, StsMonitorError):
        return default
    return float(o[0]), float(o[1])


def _trial_row(tr: RawTrial, res: ReplayResult, strategy: str, gauge: GaugeSource, template: Template, table: SegmentTable,
               origin: tuple[float, float], index: _StateIndex) -> Row:
    """Every figure of one trial (online, detections, offline; ``offline_error`` when it cannot be segmented)."""
    lab = tr.labels
    assert lab is not None
    kinds = {e.kind: e.t for e in reversed(tr.events)}
    outcome = lab.outcome or ("step" if "STEP" in kinds else "sit" if "SIT" in kinds else "success")
    t_fail = kinds.get("STEP") if outcome == "step" else kinds.get("SIT") if outcome == "sit" else None
    fail_ns = tr.start_ns + int(round(t_fail * 1e9)) if t_fail is not None else None
    row: Row = {"trial_id": tr.trial_id, "condition": lab.condition, "outcome": outcome}
    _online_columns(row, [a for a in res.alerts if tr.start_ns <= a.stamp_ns <= tr.end_ns], fail_ns)
    _detection_columns(row, [e for e in res.events if tr.start_ns <= e.stamp_ns <= tr.end_ns], tr)
    try:
        origin = trial_origin(tr, origin)
        _offline_columns(row, tr, strategy, gauge, template, table, origin, kinds, index)
    except StsMonitorError as exc:
        row["offline_error"] = str(exc)
    return row


def _detection_summary(rows: list[Row]) -> dict[str, Any]:
    """How well the monitor's own detections (outcome, onset, T̂ at the pull) match the labels and truth."""
    succ = [r for r in rows if r["outcome"] == "success"]
    fail = [r for r in rows if r["outcome"] != "success"]
    agree = [r["detected"] == r["outcome"] for r in rows]
    oe = [r["onset_error_s"] for r in rows if "onset_error_s" in r]
    ratio = [r["T_hat_ratio_at_pull"] for r in rows if "T_hat_ratio_at_pull" in r]
    pe = [r["pull_percent_error"] for r in rows if "pull_percent_error" in r]
    return {
        "detected_outcome_agreement": (sum(agree) / len(agree)) if agree else None,
        "successes_reported_sit": sum(r["detected"] == "sit" for r in succ),
        "successes_reported_step": sum(r["detected"] == "step" for r in succ),
        "failures_detected_as_labelled": sum(r["detected"] == r["outcome"] for r in fail),
        "onset_error_median_s": _pct(oe, 50), "onset_error_abs_p90_s": _pct([abs(x) for x in oe], 90),
        "onsets_early_by_0.2s_or_more": sum(x <= -0.2 for x in oe),
        "trials_with_more_than_one_onset": sum(r["onsets"] > 1 for r in rows),
        "trials_without_onset": sum(r["onsets"] == 0 for r in rows),
        "T_hat_over_true_at_pull_median": _pct(ratio, 50), "T_hat_over_true_at_pull_p10_p90": [_pct(ratio, 10), _pct(ratio, 90)],
        "pull_percent_sts_error_median": _pct(pe, 50), "pull_percent_sts_abs_error_median": _pct([abs(x) for x in pe], 50),
    }


def _prediction_summary(rows: list[Row]) -> dict[str, Any]:
    """Online and offline prediction figures over the trials (Holmes 2020 Tables 2-5 style shares)."""
    succ = [r for r in rows if r["outcome"] == "success"]
    fail = [r for r in rows if r["outcome"] != "success"]
    both = [r for r in rows if "offline_fail" in r]
    caught = [r for r in fail if r["online_fail"]]
    # a failure labelled without its STEP/SIT event has no onset time, so no lead time nor predicted mode
    leads = [r["lead_s"] for r in caught if "lead_s" in r]
    mode_ok = [r["predicted_mode"] == r["outcome"] for r in caught if "predicted_mode" in r]
    lead_err = [abs(r["predicted_lead_s"] - r["lead_s"]) for r in caught if math.isfinite(r.get("predicted_lead_s", math.nan))]
    t_err = {f"{int(100 * b)}%": _pct([r["T_hat_rel_error"][b] for r in rows if b in r.get("T_hat_rel_error", {})], 50)
             for b in PERCENT_BINS}
    t_err_gt = {f"{int(100 * b)}%": _pct([r["T_hat_rel_error_truth"][b] for r in rows
                                          if b in r.get("T_hat_rel_error_truth", {})], 50) for b in PERCENT_BINS}
    return {
        "n_trials": len(rows), "n_success": len(succ), "n_failures": len(fail),
        "online_success_kept_inside": (sum(not r["online_fail"] for r in succ) / len(succ)) if succ else None,
        "online_failures_caught": (len(caught) / len(fail)) if fail else None,
        "offline_success_kept_inside": (sum(not r["offline_fail"] for r in succ if "offline_fail" in r)
                                        / max(1, sum("offline_fail" in r for r in succ))) if succ else None,
        "offline_failures_caught": (sum(r["offline_fail"] for r in fail if "offline_fail" in r)
                                    / max(1, sum("offline_fail" in r for r in fail))) if fail else None,
        "agreement_online_offline": (sum(r["online_fail"] == r["offline_fail"] for r in both) / len(both)) if both else None,
        "lead_time_median_s": _pct(leads, 50), "lead_time_p10_s": _pct(leads, 10),
        "false_alarms_per_successful_trial": (sum(r["false_alarms"] for r in succ) / len(succ)) if succ else None,
        "predicted_mode_correct": (sum(mode_ok) / len(mode_ok)) if mode_ok else None,
        "lead_estimate_abs_error_median_s": _pct(lead_err, 50),
        "T_hat_median_rel_error_by_offline_percent_sts": t_err,
        "T_hat_median_rel_error_vs_truth_by_true_percent_sts": t_err_gt,
        "offline_T_median_rel_error_vs_truth": _pct([r["offline_T_rel_error_truth"] for r in rows
                                                     if "offline_T_rel_error_truth" in r], 50),
    }


def evaluate_session(bag: Path | str, profile: SubjectProfile, res: ReplayResult, strategy: str,
                     controller: str = "inputbounds", filter_lag: float = 0.025) -> dict[str, Any]:
    """Accuracy of a replay (= a live run) against the ground truth of a session, and against the
    offline Appendix B normalisation of the same trials.

    Per trial of ``strategy`` that the replay covered (ground truth from the session's TrialEvents
    and labels):

    * online: the monitor's DANGER alerts that are predictions (not a detected step/sit); a
      failure is *caught* if the first one comes before the failure onset, the lead time is
      onset minus that alert; a DANGER alert in a successful trial is a false alarm;
    * offline (Holmes 2020 §2.5.3 with Appendix B): CoM from the markers (the calibration's
      3-segment model), 2 Hz zero-phase filter, T and the start by
      :func:`sts_monitor.core.segmentation.offline.segment_trial` (pre-perturbation RMSE), states sampled
      at ``k/200`` and checked against the same basin from the perturbation onset to
      ``min(1, failure onset)``;
    * T̂ error: the online T̂ against the offline T at 10 %, 20 %, ... of the offline %STS, and
      against the synthesiser's true duration (TRIAL_START ``true_T_s`` / ``true_start_s``, else
      ``events_s`` standing - onset) when the session carries it.

    Parameters
    ----------
    bag : path
        The session bag that was replayed.
    profile : SubjectProfile
        The profile the replay ran with (its basin of ``controller`` is checked offline).
    res : ReplayResult
    strategy, controller : str
    filter_lag : float
        The online CoM filter's lag [s]: a state stamped ``t`` judges the body at ``t - filter_lag``.

    Returns
    -------
    dict
        JSON-ready figures, with the per-trial rows under ``trials``.
    """
    sp = profile.strategies[strategy]
    if controller not in sp.basins:
        return {"strategy": strategy, "trials": [], "n_trials": 0,
                "note": f"profile has no {controller} basin for {strategy}; not evaluated"}
    basin = sp.basins[controller].live()  # the per-sample form the monitor judges with
    template = sp.template
    table = segment_table("holmes3", "deleva", profile.sex)
    index = _StateIndex(res.states, int(round(filter_lag * 1e9)))
    rows: list[Row] = []
    for tr in read_session([bag]).trials:
        lab = tr.labels
        if lab is None or lab.strategy != strategy or _last_sample_ns(tr, res.com_source) > index.last_ns:
            continue  # only trials the replay covered (not those cut off by --until)
        rows.append(_trial_row(tr, res, strategy, basin, template, table, profile.origin_lab, index))
    return {**_detection_summary(rows), "strategy": strategy, "trials": rows, **_prediction_summary(rows)}


def _last_sample_ns(tr: RawTrial, com_source: str) -> int:
    """Stamp of the trial's last sample of the stream the replay judged (its TRIAL_END if it has none).

    A trial counts as covered by the replay when the replay reached its last sample, not its
    TRIAL_END: the TRIAL_END is stamped after the last sample (1 ns in our simulated bags, whenever
    the operator ends the trial in a lab), so comparing with it dropped the last trial of every bag.
    """
    t = tr.com_t if com_source == "com" else tr.marker_t
    return tr.start_ns + int(round(float(t[-1]) * 1e9)) if len(t) else tr.end_ns


def evaluate_by_strategy(bag: Path | str, profile: SubjectProfile, res: ReplayResult,
                         controller: str = "inputbounds", filter_lag: float = 0.025) -> dict[str, dict[str, Any]]:
    """:func:`evaluate_session` for each of the profile's strategies (in name order) that has trials in the replay."""
    out = {}
    for st in sorted(profile.strategies):
        acc = evaluate_session(bag, profile, res, st, controller, filter_lag)
        if acc["n_trials"]:
            out[st] = acc
    return out
