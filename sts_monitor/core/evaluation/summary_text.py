"""The evaluation of a monitor run in words: what ``make demo`` and ``replay --evaluate`` print.

Sentences, not keys; a figure that is undefined (no failure to catch, no success to alarm on) is
said so in words instead of printing ``nan`` or ``None``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from sts_monitor.core.evaluation.detection import DetectionSummary, TrialDetection
from sts_monitor.core.evaluation.session_scores import OVERALL, GroupScores

STRATEGY_NAMES = {"N": "natural (N)", "MT": "momentum-transfer (MT)", "QS": "quasi-static (QS)"}


def _ms(seconds: float | None) -> str:
    return "unknown" if seconds is None or not math.isfinite(seconds) else f"{1000 * seconds:.0f} ms"


def _pct(x: float | None) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{100 * x:.0f} %"


def _plural(n: int, word: str) -> str:
    if n == 1:
        return f"{n} {word}"
    return f"{n} {word}es" if word.endswith("s") else f"{n} {word}s"


def _catches(d: DetectionSummary) -> str:
    fails = d.n_step + d.n_sit
    if fails == 0:
        return "no failure to catch in these trials"
    text = f"{d.caught} of {_plural(fails, 'failure')} caught before it happened"
    if d.caught:
        text += f", the mode (step or sit) right for {d.mode_correct} of {d.caught}"
        if d.lead_median_s is not None:
            text += f"; warning {_ms(d.lead_median_s)} ahead (median), {_ms(d.lead_p10_s)} at the 10th percentile"
    return text


def _after_pull_s(r: TrialDetection) -> float | None:
    """Seconds from the start of the trial's pull to the DANGER that caught its failure (negative:
    raised before the pull); None without a catch or a pull."""
    t = r.trial
    if not r.caught or t.failure_ns is None or t.perturbation_ns is None:
        return None
    return (t.failure_ns - t.perturbation_ns) * 1e-9 - r.lead_s


def _pull_catches(trials: Sequence[TrialDetection]) -> str:
    """How many catches came after the pull that caused the failure, and their lead: every failure of
    Holmes's protocol follows a pull, so a DANGER raised before the pull is not a prediction of it."""
    pulled = [r for r in trials if r.caught and _after_pull_s(r) is not None]
    if not pulled:
        return ""
    after = [r for r in pulled if (_after_pull_s(r) or 0.0) >= 0.0]
    text = f"{len(after)} of these {len(pulled)} pulled catches were raised after the pull had started"
    if after:
        lead = float(np.median([r.lead_s for r in after]))
        since = float(np.median([_after_pull_s(r) or 0.0 for r in after]))
        text += (f" ({_ms(since)} after the pull started and {_ms(lead)} before the failure, median)")
    return text


def _false(d: DetectionSummary, level: str) -> str:
    if d.n_success == 0:
        return f"no successful trial to raise a false {level} on"
    per = d.false_per_success if d.false_per_success is not None else 0.0
    return (f"{d.false_alarms} false {level} in {_plural(d.n_success, 'successful trial')} "
            f"({per:.2f} per success; {d.successes_with_alarm} of them had one)")


def _timing(g: GroupScores) -> str:
    parts = []
    for key in ("10%", "20%", "50%", "100%"):
        row = g.timing.by_fraction.get(key, {})
        med, est = row.get("median"), row.get("estimated")
        if est is None:
            continue
        if med is None:
            parts.append(f"at {key}STS no estimate yet")
        else:
            parts.append(f"{_pct(med)} at {key}STS" + (f" ({_pct(est)} of rises estimated)" if est < 1.0 else ""))
    if not parts:
        return "duration estimate: no ground truth duration to compare with"
    return "duration estimate T_hat off by " + ", ".join(parts) + " (median |T_hat - T| / T)"


def trial_line(r: TrialDetection) -> str:
    """One sentence on one trial."""
    t = r.trial
    what = {"success": "success", "step": "STEP", "sit": "SIT"}[t.outcome]
    head = f"{t.trial_id} ({what})"
    if not r.judged:
        return f"{head}: the monitor never saw this rise start"
    if t.failed:
        if r.caught:
            mode = f"predicted {r.predicted_mode}" if r.predicted_mode else "no mode given"
            text = f"{head}: DANGER {r.lead_s:.2f} s before the {t.outcome} ({mode})"
            since = _after_pull_s(r)
            if since is not None:
                pull_to_fail = r.lead_s + since
                text += (f", raised {since:.2f} s after the pull started" if since >= 0 else
                         f", raised {-since:.2f} s before the pull started (not a prediction of the pull)")
                text += f"; the {t.outcome} came {pull_to_fail:.2f} s after the pull"
            return text
        return f"{head}: missed — no DANGER in force before the {t.outcome}"
    if r.false_alarms:
        return f"{head}: {_plural(r.false_alarms, 'false DANGER')} (first {r.first_alarm_s:.2f} s into the trial)"
    return f"{head}: no false alarm"


def describe(scores: Mapping[str, GroupScores], per_trial: bool = True) -> list[str]:
    """Readable lines for every strategy and overall, and (optionally) one line per trial."""
    lines: list[str] = []
    for key, g in scores.items():
        d = g.danger
        name = "All strategies" if key == OVERALL else f"Strategy {STRATEGY_NAMES.get(key, key)}"
        lines.append(f"{name}: {_plural(g.n_trials, 'trial')} ({_plural(d.n_success, 'success')}, "
                     f"{_plural(d.n_step, 'step')}, {_plural(d.n_sit, 'sit')}); the monitor saw {d.judged} of them rise")
        lines.append(f"  {_catches(d)}")
        pulled = _pull_catches(g.trials)
        if pulled:
            lines.append(f"  {pulled}")
        lines.append(f"  {_false(d, 'DANGER')}; {_false(g.caution, 'CAUTION or worse')}")
        if d.carried:
            lines.append(f"  {_plural(d.carried, 'trial')} began with an alarm still in force from before")
        lines.append(f"  {_timing(g)}")
        if g.timing.onset_error_median_s is not None:
            lines.append(f"  rise onset found {_ms(g.timing.onset_error_median_s)} from the truth (median), "
                         f"{_ms(g.timing.onset_delay_median_s)} after it happened the monitor said RISING")
        if g.info_age_p99_s is not None:
            lines.append(f"  information age: {_ms(g.filter_lag_s)} filter lag + processing = "
                         f"{_ms(g.info_age_p99_s)} at the 99th percentile")
        if g.trial_id_match is not None:
            lines.append(f"  {_pct(g.trial_id_match)} of the states carry the session's trial id")
        if per_trial and key != OVERALL:
            lines.extend(f"    {trial_line(r)}" for r in g.trials)
    return lines


def caught_failures(scores: Mapping[str, GroupScores]) -> str:
    """One sentence naming each failure of the run: caught (lead before the failure, time after the
    pull, mode) or missed."""
    trials = [r for key, g in scores.items() if key != OVERALL for r in g.trials if r.trial.failed]
    if not trials:
        return "no trial of this run failed, so there was no failure to catch"
    parts = []
    for r in trials:
        t = r.trial
        if not r.caught:
            parts.append(f"{t.trial_id} ({t.outcome}) missed")
            continue
        since = _after_pull_s(r)
        when = "" if since is None else (f", {since:.2f} s after the pull started" if since >= 0 else
                                         f", {-since:.2f} s before the pull started")
        mode = "right mode" if r.predicted_mode == t.outcome else f"predicted {r.predicted_mode or 'no mode'}"
        parts.append(f"{t.trial_id} ({t.outcome}) caught {r.lead_s:.2f} s before it happened{when} ({mode})")
    n = sum(r.caught for r in trials)
    return f"{n} of {_plural(len(trials), 'failure')} caught before it happened: " + "; ".join(parts)
