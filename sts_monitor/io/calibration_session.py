"""A calibration session read from its bags, labelled and segmented (what ``fit`` and ``evaluate`` start from).

:func:`load_session` reads the bags (:func:`sts_monitor.io.session_reader.read_session`), takes the
labels from the TRIAL_START events or a sidecar CSV, the subjects' mass and height from the events
or a JSON file, and prepares every subject's trials in a process pool
(:func:`sts_monitor.core.calibration.subject_preparation.prepare_subject`: CoM, outcome, Holmes
et al. 2020 Appendix B segmentation). Trials that cannot be used are skipped and named.
"""

from __future__ import annotations

import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sts_monitor.core.calibration.pipeline import GroupResult, TrialInput
from sts_monitor.core.calibration.subject_preparation import (PreparedSubject, SubjectParameters,
                                                              SubjectPreparation, prepare_subject)
from sts_monitor.core.vocabulary import Topic
from sts_monitor.errors import StsMonitorError
from sts_monitor.io.labels import LabelError, TrialLabels, read_labels_csv
from sts_monitor.io.session_reader import RawTrial, SessionError, read_session, subject_parameters, trial_input


class CalibrationSessionError(StsMonitorError):
    """A calibration session that cannot be read as asked (the message names the option or file)."""


@dataclass(frozen=True)
class SessionOptions:
    """How to read a calibration session (the session arguments of ``fit`` and ``evaluate``)."""

    bags: tuple[Path, ...]  # bag folders, or folders holding bags
    labels: Path | None = None  # sidecar CSV with trial labels (overrides the bags' labels)
    subjects: Path | None = None  # JSON {subject: {mass_kg, height_m, sex}} when the bags do not carry them
    com_source: str = "markers"  # CoM from the markers, or "com": the recorded /sts/com
    com_model: str = "holmes3"  # segment model of the marker CoM (Holmes 2020 §2.1.2) | penacabra5
    anthropometrics: str = "deleva"  # segment table: deleva | winter | pavol
    max_gap: float | None = None  # longest marker gap to fill [s] (default 0.25)
    foot_origin: tuple[float, float] | None = None  # lab (x, z) of the ball of the foot [m], for trials without a toe marker
    workers: int = 2  # processes
    progress: bool = False  # progress on stderr


@dataclass
class SessionData:
    """Segmented trials per (subject, strategy), subject parameters and what was skipped."""

    groups: dict[tuple[str, str], GroupResult] = field(default_factory=dict)
    subjects: dict[str, SubjectParameters] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    bags: list[str] = field(default_factory=list)
    n_trials: int = 0
    read_s: float = 0.0
    prepare_s: float = 0.0
    inputs: dict[str, list[TrialInput]] = field(default_factory=dict)  # subject -> its trials (the online replay)


def read_subject_file(path: Path | None) -> dict[str, dict[str, Any]]:
    """The ``--subjects`` JSON file: ``{subject: {mass_kg, height_m, sex}}`` (empty without a file)."""
    if path is None:
        return {}
    if not path.is_file():
        raise CalibrationSessionError(f"--subjects: file not found: {path}")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise CalibrationSessionError(f"--subjects: {path} is not JSON: {exc}") from None
    if not isinstance(data, dict):
        raise CalibrationSessionError(f"--subjects: {path} must hold an object {{subject: {{mass_kg, height_m, sex}}}}")
    return data


def _check(options: SessionOptions) -> None:
    if not options.bags:
        raise CalibrationSessionError("give at least one bag folder (or a folder of bags)")
    if options.anthropometrics == "pavol" and options.com_source == "markers" and options.com_model != "penacabra5":
        raise CalibrationSessionError("--anthropometrics pavol gives segment masses only (Pavol et al. 2002); use it "
                                      "with --com-model penacabra5, whose segment CoMs are midpoints")


def _inputs_by_subject(trials: list[RawTrial], csv_labels: dict[str, TrialLabels], options: SessionOptions,
                       data: SessionData) -> dict[str, list[TrialInput]]:
    """The labelled trials per subject; unlabelled ones and (with markers as CoM source) those without markers are skipped.

    The basin origin of a trial without a toe marker is ``options.foot_origin`` when given, else its
    TRIAL_START label ``foot.mtp_x_m`` (:func:`~sts_monitor.io.session_reader.trial_input`).
    """
    com_source = options.com_source
    per_subject: dict[str, list[TrialInput]] = {}
    for raw in trials:
        data.n_trials += 1
        try:
            ti = trial_input(raw, csv_labels.get(raw.trial_id), options.foot_origin)
        except LabelError as exc:
            data.skipped.append(str(exc))
            continue
        issue = next((i for i in raw.issues if "missing" in i and Topic.MARKERS in i and com_source == "markers"), "")
        if issue:
            data.skipped.append(f"{issue}; trial skipped")
            continue
        per_subject.setdefault(ti.subject, []).append(ti)
    return per_subject


def _preparation_tasks(per_subject: dict[str, list[TrialInput]], params: dict[str, dict[str, Any]],
                       options: SessionOptions, data: SessionData) -> list[SubjectPreparation]:
    """One task per subject whose mass and height are known (the others are skipped and named)."""
    tasks = []
    for sub, inputs in sorted(per_subject.items()):
        p = params.get(sub, {})
        missing = [k for k in ("mass_kg", "height_m") if k not in p]
        if missing:
            data.skipped.append(f"subject {sub}: {', '.join(missing)} unknown (not in the TRIAL_START details; "
                                f"give --subjects); its {len(inputs)} trial(s) skipped")
            continue
        sp = SubjectParameters(float(p["mass_kg"]), float(p["height_m"]), str(p.get("sex", "M")))
        data.subjects[sub] = sp
        tasks.append(SubjectPreparation(sub, inputs, sp, options.com_source, options.com_model,
                                        options.anthropometrics, options.max_gap))
    return tasks


def _prepare_all(tasks: list[SubjectPreparation], workers: int, progress: bool) -> list[PreparedSubject]:
    """:func:`prepare_subject` of every task, in a pool of ``workers`` processes when there are several subjects."""
    results = []
    if workers > 1 and len(tasks) > 1:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            for i, res in enumerate(ex.map(prepare_subject, tasks), start=1):
                results.append(res)
                if progress:
                    print(f"\r[prepare] {i}/{len(tasks)} subjects", end="", file=sys.stderr, flush=True)
    else:
        for i, task in enumerate(tasks, start=1):
            results.append(prepare_subject(task))
            if progress:
                print(f"\r[prepare] {i}/{len(tasks)} subjects", end="", file=sys.stderr, flush=True)
    if progress and tasks:
        print("", file=sys.stderr)
    return results


def load_session(options: SessionOptions) -> SessionData:
    """Read, label, prepare and segment a session as ``options`` say.

    Raises
    ------
    CalibrationSessionError
        For no bags, a segment table that does not fit the CoM model, an unreadable bag set,
        labels file or subjects file.
    """
    _check(options)
    workers = max(1, int(options.workers))
    data = SessionData()
    t0 = time.perf_counter()
    topics = (Topic.MARKERS, Topic.CABLE_FORCE) + ((Topic.COM,) if options.com_source == "com" else ())
    try:
        session = read_session(options.bags, workers=workers, progress=options.progress, topics=topics)
    except SessionError as exc:
        raise CalibrationSessionError(str(exc)) from None
    data.read_s = time.perf_counter() - t0
    data.bags = session.bags
    data.skipped.extend(session.skipped)
    csv_labels = {}
    if options.labels is not None:
        try:
            csv_labels = read_labels_csv(options.labels)
        except LabelError as exc:
            raise CalibrationSessionError(str(exc)) from None
    params = subject_parameters(session.trials)
    for sub, d in read_subject_file(options.subjects).items():
        params.setdefault(sub, {}).update(d)
    per_subject = _inputs_by_subject(session.trials, csv_labels, options, data)
    data.inputs = per_subject
    tasks = _preparation_tasks(per_subject, params, options, data)
    t1 = time.perf_counter()
    for prepared in _prepare_all(tasks, workers, options.progress):
        data.skipped.extend(prepared.skipped)
        data.notes.extend(prepared.notes)
        for st, g in prepared.groups.items():
            data.groups[(prepared.subject, st)] = g
    data.prepare_s = time.perf_counter() - t1
    return data
