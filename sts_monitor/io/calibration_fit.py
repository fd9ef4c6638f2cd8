"""A calibration session's bags → one subject profile per subject, written to a folder (``sts-monitor fit``).

Pipeline (Holmes et al. 2020 §2.1-2.4, Appendix B; DESIGN.md §5): :func:`load_session` (read,
label, CoM, outcome, segmentation), then per subject in a process pool
:func:`~sts_monitor.core.calibration.subject_fit.fit_subject` (basins per strategy, Pai–Patton maps,
foot and origin). :func:`fit_session` writes ``<out>/<subject>.npz`` (:mod:`sts_monitor.io.profile`),
``<subject>_trials.npz`` (the segmented, normalised trials, :mod:`sts_monitor.io.trial_file`, which
``sts-monitor evaluate --fit-dir`` and ``report`` reuse), ``segmentation.json`` (errors against the
bags' ground truth when present) and ``fit_report.txt`` (what was skipped and why).
"""

from __future__ import annotations

import datetime
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import sts_monitor
from sts_monitor.core.calibration.pipeline import GroupResult
from sts_monitor.core.calibration.segmentation_errors import segmentation_errors, segmentation_text
from sts_monitor.core.calibration.subject_fit import FittedSubject, SubjectFit, fit_subject
from sts_monitor.core.profile import SubjectProfile
from sts_monitor.core.vocabulary import CONTROLLERS
from sts_monitor.io.calibration_session import SessionData, SessionOptions, load_session
from sts_monitor.io.ib_slope_choice import SlopeOptions, prior_slopes
from sts_monitor.io.profile import save_profile
from sts_monitor.io.trial_file import save_trials

MAP_SETTINGS = Path("config") / "pai_patton_default.yaml"
"""Friction, torque limits and position error of the fitted maps, in the package's data folder."""


@dataclass(frozen=True)
class FitOptions:
    """What ``fit`` builds: the basin types, their order bound and whether to fit the maps."""

    basins: tuple[str, ...] = CONTROLLERS
    max_order: float = 200.0  # zonotope order bound (4*order generators; CORA run: 200)
    maps: bool = True
    workers: int = 2
    progress: bool = False
    online: bool = False  # replay the calibration trials through the live monitor (online calibration)
    monitor_params: Path | None = None  # balance_monitor parameter YAML of that replay (default: the package's)
    com_params: Path | None = None  # com_estimator parameter YAML of that replay (default: the package's)
    slope: SlopeOptions = SlopeOptions()  # the Input Bounds slope (Definition 2.2 by default)


@dataclass
class FitReport:
    """What a fit wrote and met: profiles, the session data, segmentation errors and the report lines."""

    written: list[Path]
    data: SessionData
    segmentation: dict[str, Any]
    lines: list[str] = field(default_factory=list)  # fit_report.txt, line by line
    elapsed_s: float = 0.0


def map_settings() -> dict[str, Any]:
    """The map settings of ``config/pai_patton_default.yaml`` in the package's data folder (the
    checkout, or ``share/sts_monitor`` of an install; :mod:`sts_monitor.io.package_data`), else of the
    working directory; empty when neither has one."""
    import yaml

    from sts_monitor.io.package_data import PackageDataError, config_dir

    try:
        path = config_dir() / MAP_SETTINGS.name
    except PackageDataError:
        path = MAP_SETTINGS
    return yaml.safe_load(path.read_text()) if path.is_file() else {}


def _fit_tasks(data: SessionData, out: Path, options: FitOptions, session: SessionOptions) -> list[SubjectFit]:
    """One task per subject with usable trials (its trial file written now); the others are skipped and named."""
    by_subject: dict[str, dict[str, GroupResult]] = {}
    for (sub, st), g in data.groups.items():
        if g.trials:
            by_subject.setdefault(sub, {})[st] = g
    for sub in data.subjects:
        if sub not in by_subject:
            data.skipped.append(f"subject {sub}: no usable trials, no profile written")
    created = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    settings = map_settings() if options.maps else {}
    tasks = []
    for sub, groups in sorted(by_subject.items()):
        prov = {"software": f"sts_monitor {sts_monitor.__version__}", "created": created, "bags": data.bags,
                "com_source": session.com_source, "com_model": f"{session.com_model}/{session.anthropometrics}",
                "max_order": options.max_order, "ib_slope": options.slope.ib_slope,
                "foot_origin": sorted({t.origin_source for g in groups.values() for t in g.trials}),
                "skipped": [s for s in data.skipped if sub in s]}
        priors = prior_slopes(options.slope, [(sub, st, data.subjects[sub].mass_kg) for st in groups])
        tasks.append(SubjectFit(sub, groups, data.subjects[sub], options.basins, float(options.max_order),
                                options.maps, prov, settings, options.slope.ib_slope,
                                {st: k for (_, st), k in priors.items()}))
        save_trials(out / f"{sub}_trials.npz", groups)
    return tasks


def _fit_all(tasks: list[SubjectFit], options: FitOptions, t0: float) -> list[FittedSubject]:
    """:func:`fit_subject` of every task (in a pool when there are several), in subject order."""
    results = []

    def show(i: int) -> None:
        if options.progress:
            print(f"\r[fit] {i}/{len(tasks)} subjects, {time.perf_counter() - t0:.0f} s", end="",
                  file=sys.stderr, flush=True)

    if options.workers > 1 and len(tasks) > 1:
        with ProcessPoolExecutor(max_workers=options.workers) as ex:
            futs = [ex.submit(fit_subject, t) for t in tasks]
            for i, f in enumerate(as_completed(futs), start=1):
                results.append(f.result())
                show(i)
    else:
        for i, t in enumerate(tasks, start=1):
            results.append(fit_subject(t))
            show(i)
    if options.progress and tasks:
        print("", file=sys.stderr)
    return sorted(results, key=lambda r: r.subject)


def _online(prof: SubjectProfile, data: SessionData, options: FitOptions) -> SubjectProfile:
    """The profile with its online calibration: the subject's calibration trials replayed through the
    live monitor (:func:`sts_monitor.core.calibration.online_replay.calibrate_online`)."""
    from sts_monitor.core.calibration.online_replay import calibrate_online
    from sts_monitor.io.node_params import com_estimator, load_params, monitor_config

    params, com_params = load_params(options.monitor_params, options.com_params)
    outcomes: dict[str, tuple[str, float | None]] = {}
    for (sub, _st), g in data.groups.items():
        if sub != prof.subject:
            continue
        for t in g.trials:
            fail = t.step_time if t.outcome == "step" else t.sit_time if t.outcome == "sit" else None
            outcomes[t.trial_id] = (t.outcome, None if fail is None or not np.isfinite(fail) else float(fail))
    t0 = time.perf_counter()
    out, replayed = calibrate_online(prof, data.inputs.get(prof.subject, []), outcomes,
                                     lambda: com_estimator(com_params, prof.sex), monitor_config(params))
    data.notes.append(f"subject {prof.subject}: online calibration from {len(replayed)} trials replayed through the "
                      f"live monitor in {time.perf_counter() - t0:.1f} s")
    return out


def fit_session(session: SessionOptions, out: Path, options: FitOptions) -> FitReport:
    """Fit and write the profiles of ``session`` into ``out`` (created); see the module docstring."""
    t0 = time.perf_counter()
    data = load_session(session)
    out.mkdir(parents=True, exist_ok=True)
    tasks = _fit_tasks(data, out, options, session)
    written = []
    support: list[str] = []
    for fitted in _fit_all(tasks, options, t0):
        data.skipped.extend(fitted.problems)
        support.extend(fitted.support)
        if fitted.profile.strategies:
            prof = _online(fitted.profile, data, options) if options.online else fitted.profile
            written.append(save_profile(prof, out / f"{fitted.subject}.npz"))
        else:
            data.skipped.append(f"subject {fitted.subject}: no strategy could be fitted; no profile written")
    seg = segmentation_errors(data.groups)
    (out / "segmentation.json").write_text(json.dumps(seg, indent=1))
    elapsed = time.perf_counter() - t0
    lines = [f"fit: {len(written)} profile(s) from {data.n_trials} trial(s) in {len(data.bags)} bag(s), "
             f"{elapsed:.1f} s (read {data.read_s:.1f} s, prepare {data.prepare_s:.1f} s)"]
    lines += [f"  {p}" for p in written]
    if seg["summary"]:
        lines.append(segmentation_text(seg).rstrip())
    lines.append("basin origin: " + "; ".join(sorted({t.origin_source for g in data.groups.values()
                                                       for t in g.trials})))
    lines.append(f"what the trials support (Input Bounds slope: {options.slope.ib_slope}):")
    lines += [f"  {s}" for s in support]
    lines.append(f"skipped / problems ({len(data.skipped)}):")
    lines += [f"  - {s}" for s in data.skipped]
    lines.append(f"notes ({len(data.notes)}):")
    lines += [f"  - {s}" for s in data.notes]
    (out / "fit_report.txt").write_text("\n".join(lines) + "\n")
    return FitReport(written, data, seg, lines, elapsed)
