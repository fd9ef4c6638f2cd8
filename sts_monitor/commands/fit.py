"""``sts-monitor fit``: a calibration session's bags → one subject profile per subject.

Pipeline (Holmes et al. 2020 §2.1-2.4, Appendix B; DESIGN.md §5): read the bags, take labels from
the TRIAL_START events or a sidecar CSV, compute the CoM from the markers, filter, detect missing
outcomes, build the nominal template and segment every trial, fit the target set, the controllers
and the four basins per strategy, fit l(θ) and compute both Pai–Patton maps, and write
``<out>/<subject>.npz`` (:mod:`sts_monitor.io.profile`). Alongside: ``<subject>_trials.npz`` (the
segmented, normalised trials, which ``sts-monitor evaluate --fit-dir`` reuses),
``segmentation.json`` (errors against the bags' ground truth when present) and ``fit_report.txt``
(what was skipped and why).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sts_monitor.errors import CommandError, StsMonitorError
from sts_monitor.core.vocabulary import CONTROLLERS, STRATEGIES, Topic

if TYPE_CHECKING:
    from sts_monitor.core.balance_map.query import BalanceMap



def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``fit`` subcommand."""
    p = subparsers.add_parser(
        "fit", help="fit subject profiles (basins, template, maps) from a calibration session's bags",
        description=("Read a calibration session (rosbag2 bags with /sts/markers, /sts/trial_events, "
                     "/sts/cable_force; nominal, foot-shift and cable-pull trials) and write one subject "
                     "profile per subject: per strategy the segmentation template and T_nom and the "
                     "Stability Basins (Input Bounds, FF+FB, LQR, naive), the Pai-Patton maps with the "
                     "l(theta) fit, and provenance. Trials that cannot be used are skipped and listed."))
    add_session_arguments(p)
    p.add_argument("--out", type=Path, required=True, help="folder for the profiles (created)")
    p.add_argument("--basins", default=",".join(CONTROLLERS), help="comma list of inputbounds,fffb,lqr,naive")
    p.add_argument("--max-order", type=float, default=200.0,
                   help="zonotope order bound of the basins (4*order generators; CORA run: 200)")
    p.add_argument("--no-maps", action="store_true", help="skip the Pai-Patton maps")
    p.add_argument("--online", action="store_true",
                   help="replay the calibration trials through the live monitor and store its online calibration "
                        "in the profile (per-set basin dilation, the height above which a backward exit is a step); "
                        "used when balance_monitor's online_calibration is true")
    p.add_argument("--params", type=Path, default=None,
                   help="balance_monitor parameter YAML of the online replay (default config/balance_monitor.yaml)")
    p.add_argument("--com-params", type=Path, default=None,
                   help="com_estimator parameter YAML of the online replay (default config/com_estimator.yaml)")
    p.set_defaults(func=run)


def add_session_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments shared by ``fit`` and ``evaluate`` to read a session."""
    p.add_argument("bags", nargs="*", type=Path, help="bag folders, or folders holding bags")
    p.add_argument("--labels", type=Path, help="sidecar CSV with trial labels (overrides the bags' labels)")
    p.add_argument("--subjects", type=Path,
                   help="JSON {subject: {mass_kg, height_m, sex}} when the bags do not carry them")
    p.add_argument("--com-source", choices=("markers", "com"), default="markers",
                   help="CoM from the markers (default) or the recorded /sts/com topic")
    p.add_argument("--com-model", choices=("holmes3", "penacabra5"), default="holmes3",
                   help="segment model for the marker CoM (default holmes3, Holmes 2020 §2.1.2)")
    p.add_argument("--anthropometrics", choices=("deleva", "winter", "pavol"), default="deleva",
                   help="segment table (default de Leva 1996)")
    p.add_argument("--max-gap", type=float, default=None, help="longest marker gap to fill [s] (default 0.25)")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2, both cores)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


@dataclass
class SessionData:
    """Segmented trials per (subject, strategy), subject parameters and what was skipped."""

    groups: dict[tuple[str, str], Any] = field(default_factory=dict)
    subjects: dict[str, dict[str, Any]] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    bags: list[str] = field(default_factory=list)
    n_trials: int = 0
    read_s: float = 0.0
    prepare_s: float = 0.0
    inputs: dict[str, list[Any]] = field(default_factory=dict)  # subject -> TrialInputs (the online replay)


def _subject_file(path: Path | None) -> dict[str, dict[str, Any]]:
    if path is None:
        return {}
    if not path.is_file():
        raise CommandError(f"--subjects: file not found: {path}")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise CommandError(f"--subjects: {path} is not JSON: {exc}") from None
    if not isinstance(data, dict):
        raise CommandError(f"--subjects: {path} must hold an object {{subject: {{mass_kg, height_m, sex}}}}")
    return data


def _prepare_subject(args: tuple[str, list[Any], dict[str, Any], str, str, str, float | None]
                     ) -> tuple[str, dict[str, Any], list[str], list[str]]:
    """CoM, outcome and segmentation of one subject's trials (runs in a worker)."""
    from sts_monitor.core.body import whole_body_com as bc
    from sts_monitor.core.calibration import pipeline as cal

    subject, inputs, params, com_source, model, table, max_gap = args
    skipped: list[str] = []
    notes: list[str] = []
    tab = bc.segment_table(model, table, str(params.get("sex", "M")))
    prepared: dict[str, list[Any]] = {}
    for ti in inputs:
        try:
            p = cal.prepare_trial(ti, tab, com_source, bc.MAX_GAP_S if max_gap is None else max_gap)
        except StsMonitorError as exc:
            skipped.append(str(exc))
            continue
        prepared.setdefault(p.strategy, []).append(p)
    groups = {}
    for st, trs in sorted(prepared.items()):
        g = cal.segment_group(trs, float(params["mass_kg"]), subject, st)
        skipped.extend(g.skipped)
        for t in trs:
            notes.extend(n if n.startswith("trial ") else f"trial {t.trial_id}: {n}" for n in t.notes)
        for t in g.trials:  # the raw kinematics are not needed any more; keep what plots need
            t.kin = _thin(t.kin)
        groups[st] = g
    return subject, groups, skipped, notes


def _thin(kin: Any) -> Any:
    """Kinematics at 1/4 of the rate (figures and the l(θ) fit do not need 480 Hz)."""
    from sts_monitor.core.segmentation.offline import Kinematics

    return Kinematics(kin.t[::4].copy(), kin.pos[::4].copy(), kin.vel[::4].copy(), kin.acc[::4].copy())


def load_session(args: argparse.Namespace) -> SessionData:
    """Read, label, prepare and segment a session as the ``fit`` and ``evaluate`` arguments say."""
    from sts_monitor.io.labels import LabelError, read_labels_csv
    from sts_monitor.io.session_reader import SessionError, read_session, subject_parameters, trial_input

    if not args.bags:
        raise CommandError("give at least one bag folder (or a folder of bags)")
    if args.anthropometrics == "pavol" and args.com_source == "markers" and args.com_model != "penacabra5":
        raise CommandError("--anthropometrics pavol gives segment masses only (Pavol et al. 2002); use it with "
                           "--com-model penacabra5, whose segment CoMs are midpoints")
    progress = not args.quiet
    workers = max(1, int(args.workers))
    data = SessionData()
    t0 = time.perf_counter()
    topics = (Topic.MARKERS, Topic.CABLE_FORCE) + ((Topic.COM,) if args.com_source == "com" else ())
    try:
        session = read_session(args.bags, workers=workers, progress=progress, topics=topics)
    except SessionError as exc:
        raise CommandError(str(exc)) from None
    data.read_s = time.perf_counter() - t0
    data.bags = session.bags
    data.skipped.extend(session.skipped)
    csv_labels = {}
    if args.labels is not None:
        try:
            csv_labels = read_labels_csv(args.labels)
        except LabelError as exc:
            raise CommandError(str(exc)) from None
    params = subject_parameters(session.trials)
    for sub, d in _subject_file(args.subjects).items():
        params.setdefault(sub, {}).update(d)
    per_subject: dict[str, list[Any]] = {}
    for raw in session.trials:
        data.n_trials += 1
        try:
            ti = trial_input(raw, csv_labels.get(raw.trial_id))
        except LabelError as exc:
            data.skipped.append(str(exc))
            continue
        for issue in raw.issues:
            if "missing" in issue and Topic.MARKERS in issue and args.com_source == "markers":
                break
        else:
            issue = ""
        if issue:
            data.skipped.append(f"{issue}; trial skipped")
            continue
        per_subject.setdefault(ti.subject, []).append(ti)
    data.inputs = per_subject
    tasks = []
    for sub, inputs in sorted(per_subject.items()):
        p = params.get(sub, {})
        missing = [k for k in ("mass_kg", "height_m") if k not in p]
        if missing:
            data.skipped.append(f"subject {sub}: {', '.join(missing)} unknown (not in the TRIAL_START details; "
                                f"give --subjects); its {len(inputs)} trial(s) skipped")
            continue
        p = {"mass_kg": float(p["mass_kg"]), "height_m": float(p["height_m"]), "sex": str(p.get("sex", "M"))}
        data.subjects[sub] = p
        tasks.append((sub, inputs, p, args.com_source, args.com_model, args.anthropometrics, args.max_gap))
    t1 = time.perf_counter()
    results = []
    if workers > 1 and len(tasks) > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers) as ex:
            for i, res in enumerate(ex.map(_prepare_subject, tasks), start=1):
                results.append(res)
                if progress:
                    print(f"\r[prepare] {i}/{len(tasks)} subjects", end="", file=sys.stderr, flush=True)
    else:
        for i, task in enumerate(tasks, start=1):
            results.append(_prepare_subject(task))
            if progress:
                print(f"\r[prepare] {i}/{len(tasks)} subjects", end="", file=sys.stderr, flush=True)
    if progress and tasks:
        print("", file=sys.stderr)
    for sub, groups, skipped, notes in results:
        data.skipped.extend(skipped)
        data.notes.extend(notes)
        for st, g in groups.items():
            data.groups[(sub, st)] = g
    data.prepare_s = time.perf_counter() - t1
    return data


# ----------------------------------------------------------------------------------- segmentation
def segmentation_errors(data: SessionData) -> dict[str, Any]:
    """Start, T and end (start + T) errors against the bags' ground truth (``true_start_s``,
    ``true_T_s``), per strategy, over all trials and over the successful ones (key ``<st>
    success``): the end error separates a shifted onset from a wrong duration."""
    per: dict[str, dict[str, list[float]]] = {}
    rows = []
    for (_sub, st), g in sorted(data.groups.items()):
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

    def stats(v: list[float]) -> dict[str, float]:
        a = np.abs(np.asarray(v))
        return {"n": int(a.size), "median_abs_s": float(np.median(a)), "p95_abs_s": float(np.percentile(a, 95)),
                "mean_signed_s": float(np.mean(v)), "median_signed_s": float(np.median(v))}

    summary = {st: {k: stats(v) for k, v in d.items()} for st, d in sorted(per.items())}
    plain = [d for st, d in per.items() if not st.endswith(" success")]
    if plain:
        summary["all"] = {k: stats([e for d in plain for e in d[k]]) for k in ("T", "start", "end")}
    return {"summary": summary, "trials": rows}


def segmentation_text(seg: dict[str, Any]) -> str:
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


# ----------------------------------------------------------------------------------- trial cache
def save_trials(path: Path, groups: dict[str, Any]) -> None:
    """The segmented trials of one subject (for ``evaluate --fit-dir`` and ``report``)."""
    arrays: dict[str, np.ndarray] = {}
    meta: list[dict[str, Any]] = []
    for _st, g in sorted(groups.items()):
        for t in g.trials:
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
    np.savez_compressed(path, **arrays)  # type: ignore[arg-type]  # numpy's stub types **kwds as allow_pickle


def _f(v: float) -> float | None:
    return None if v is None or not np.isfinite(v) else float(v)


def load_trials(path: Path) -> list[dict[str, Any]]:
    """Inverse of :func:`save_trials`: a list of dicts with arrays and metadata."""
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


# ------------------------------------------------------------------------------------------ maps
def fit_maps(groups: dict[str, Any], params: dict[str, Any]) -> tuple[dict[str, BalanceMap], dict[str, float]]:
    """Pai–Patton maps of one subject with l(θ) fitted to its nominal trials (Pena Cabra 2013 eq. 6)."""
    import yaml

    from sts_monitor.core.body import anthropometrics as anth
    from sts_monitor.core.balance_map.query import compute_balance_maps
    from sts_monitor.core.balance_map.length_fit import com_angle_and_length, fit_length
    from sts_monitor.core.balance_map.parameters import PaiPattonParams

    trials = [t for st in STRATEGIES if st in groups for t in groups[st].trials]
    nominal = [t for t in trials if t.condition == "nominal" and t.success] or [t for t in trials if t.success]
    if not nominal:
        raise StsMonitorError("no successful trials for the l(theta) fit")
    foot = _mean_foot(nominal)
    from sts_monitor.io.package_data import PackageDataError, config_dir

    try:
        cfg_path = config_dir() / "pai_patton_default.yaml"
    except PackageDataError:
        cfg_path = Path("config") / "pai_patton_default.yaml"
    cfg = yaml.safe_load(cfg_path.read_text()) if cfg_path.is_file() else {}
    m, h = float(params["mass_kg"]), float(params["height_m"])
    m_feet = 2 * anth.segment_mass_fraction("foot", params.get("sex", "M")) * m
    ankle = (foot["ankle_x"], foot["ankle_height"])
    th, ln = [], []
    for t in nominal[:5] if any(x.strategy == "N" for x in nominal) else nominal:
        k = t.kin
        sel = (k.t >= t.segment.start) & (k.t <= t.segment.start + t.segment.T)
        a, b = com_angle_and_length(k.pos[sel, 0], k.pos[sel, 1], ankle[0], ankle[1])
        th.append(a)
        ln.append(b)
    fit = fit_length(np.concatenate(th), np.concatenate(ln))
    fl = -foot["heel_x"]
    pp = PaiPattonParams(
        body_mass=m - m_feet, body_height=h, foot_length=fl, heel_to_ankle=foot["ankle_x"] - foot["heel_x"],
        ankle_height=max(foot["ankle_height"], 0.0), foot_mass=m_feet,
        foot_com_anterior=0.5 * fl - (foot["ankle_x"] - foot["heel_x"]),
        friction_coefficient=float(cfg.get("friction_coefficient", 0.8)),
        max_plantarflexion=float(cfg.get("torque_limits", {}).get("plantarflexion", 150.0)),
        max_dorsiflexion=float(cfg.get("torque_limits", {}).get("dorsiflexion", 40.0)),
        simple_length=float(fit.standing_length),
        position_error=float(cfg.get("position_error", 0.015)))
    return compute_balance_maps(pp, fit.length, info={"length_fit": fit.to_dict()}), foot


def _mean_foot(trials: list[Any]) -> dict[str, float]:
    keys = ("heel_x", "ankle_x", "ankle_height")
    vals = {k: [t.foot[k] for t in trials if k in t.foot] for k in keys}
    missing = [k for k, v in vals.items() if not v]
    if missing:
        raise StsMonitorError(f"foot geometry unknown: the heel/ankle markers give no {missing}")
    foot = {k: float(np.median(v)) for k, v in vals.items()}
    foot["toe_x"] = 0.0
    foot["foot_length"] = foot["toe_x"] - foot["heel_x"]
    return foot


# ------------------------------------------------------------------------------------------- run
def _fit_subject(args: tuple[str, dict[str, Any], dict[str, Any], tuple[str, ...], float, bool, dict[str, Any]]
                 ) -> tuple[str, Any, list[str]]:
    from sts_monitor.core.calibration.pipeline import FitSettings, fit_basins
    from sts_monitor.core.profile import FootGeometry, StrategyProfile, SubjectProfile

    subject, groups, params, basins, max_order, maps, prov = args
    problems: list[str] = []
    strategies = {}
    for st, g in sorted(groups.items()):
        succ = [t for t in g.trials if t.success]
        try:
            fb = fit_basins(succ, params["mass_kg"], FitSettings(max_order=max_order, controllers=basins))
        except StsMonitorError as exc:
            problems.append(f"subject {subject} strategy {st}: no basins ({exc})")
            continue
        for name, err in fb.info.get("errors", {}).items():
            problems.append(f"subject {subject} strategy {st}: the {name} basin failed ({err})")
        if g.template is None:
            problems.append(f"subject {subject} strategy {st}: no segmentation template")
            continue
        strategies[st] = StrategyProfile(strategy=st, template=g.template, basins=dict(fb.basins), n_trials=len(succ))
        prov.setdefault("strategies", {})[st] = {
            "trials": [t.trial_id for t in g.trials], "successes": [t.trial_id for t in succ],
            "segments": {t.trial_id: [round(t.segment.start, 5), round(t.segment.T, 5)] for t in g.trials},
            "lqr_q": fb.info.get("lqr_q"), "lqr_r": fb.info.get("lqr_r")}
    map_dict: dict[str, BalanceMap] = {}
    foot = None
    if maps:
        try:
            map_dict, foot = fit_maps(groups, params)
        except StsMonitorError as exc:
            problems.append(f"subject {subject}: no Pai-Patton maps ({exc})")
    all_trials = [t for g in groups.values() for t in g.trials]
    if foot is None:
        try:
            foot = _mean_foot([t for t in all_trials if t.condition == "nominal"] or all_trials)
        except StsMonitorError as exc:
            problems.append(f"subject {subject}: {exc}")
            foot = {"foot_length": 0.0, "heel_x": 0.0, "toe_x": 0.0, "ankle_x": 0.0, "ankle_height": 0.0}
    nominal = [t for t in all_trials if t.condition == "nominal"] or all_trials
    origin = tuple(np.median([t.origin_lab for t in nominal], axis=0)) if nominal else (0.0, 0.0)
    prov["problems"] = problems
    prof = SubjectProfile(subject=subject, mass_kg=params["mass_kg"], height_m=params["height_m"],
                          sex=params.get("sex", "M"), foot=FootGeometry(**foot),
                          origin_lab=(float(origin[0]), float(origin[1])),
                          strategies=strategies, maps=map_dict, provenance=prov)
    return subject, prof, problems


def _online(prof: Any, data: SessionData, groups: dict[str, Any], args: argparse.Namespace) -> Any:
    """The profile with its online calibration: the calibration trials replayed through the live
    monitor (:func:`sts_monitor.core.calibration.online_replay.calibrate_online`)."""
    from sts_monitor.core.calibration.online_replay import calibrate_online
    from sts_monitor.io.node_params import com_estimator, load_params, monitor_config

    params, com_params = load_params(args.params, args.com_params)
    outcomes = {}
    for g in groups.values():
        for t in g.trials:
            fail = t.step_time if t.outcome == "step" else t.sit_time if t.outcome == "sit" else None
            outcomes[t.trial_id] = (t.outcome, None if fail is None or not np.isfinite(fail) else float(fail))
    t0 = time.perf_counter()
    out, replayed = calibrate_online(prof, data.inputs.get(prof.subject, []), outcomes,
                                     lambda: com_estimator(com_params, prof.sex), monitor_config(params))
    data.notes.append(f"subject {prof.subject}: online calibration from {len(replayed)} trials replayed through the "
                      f"live monitor in {time.perf_counter() - t0:.1f} s")
    return out


def run(args: argparse.Namespace) -> int:
    """Fit and write the profiles; print what was skipped."""
    import datetime

    import sts_monitor
    from sts_monitor.io.profile import save_profile

    basins = tuple(b.strip() for b in args.basins.split(",") if b.strip())
    bad = [b for b in basins if b not in CONTROLLERS]
    if bad:
        raise CommandError(f"--basins: unknown {bad}; choose from {','.join(CONTROLLERS)}")
    t0 = time.perf_counter()
    data = load_session(args)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    by_subject: dict[str, dict[str, Any]] = {}
    for (sub, st), g in data.groups.items():
        if g.trials:
            by_subject.setdefault(sub, {})[st] = g
    for sub in data.subjects:
        if sub not in by_subject:
            data.skipped.append(f"subject {sub}: no usable trials, no profile written")
    created = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    tasks = []
    for sub, groups in sorted(by_subject.items()):
        prov = {"software": f"sts_monitor {sts_monitor.__version__}", "created": created, "bags": data.bags,
                "com_source": args.com_source, "com_model": f"{args.com_model}/{args.anthropometrics}",
                "max_order": args.max_order,
                "skipped": [s for s in data.skipped if sub in s]}
        tasks.append((sub, groups, data.subjects[sub], basins, float(args.max_order), not args.no_maps, prov))
        save_trials(out / f"{sub}_trials.npz", groups)
    progress = not args.quiet
    written = []
    results = []
    if args.workers > 1 and len(tasks) > 1:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=args.workers) as ex:
            futs = [ex.submit(_fit_subject, t) for t in tasks]
            for i, f in enumerate(as_completed(futs), start=1):
                results.append(f.result())
                if progress:
                    print(f"\r[fit] {i}/{len(tasks)} subjects, {time.perf_counter() - t0:.0f} s", end="",
                          file=sys.stderr, flush=True)
    else:
        for i, t in enumerate(tasks, start=1):
            results.append(_fit_subject(t))
            if progress:
                print(f"\r[fit] {i}/{len(tasks)} subjects, {time.perf_counter() - t0:.0f} s", end="",
                      file=sys.stderr, flush=True)
    if progress and tasks:
        print("", file=sys.stderr)
    for sub, prof, problems in sorted(results, key=lambda r: r[0]):
        data.skipped.extend(problems)
        if prof.strategies:
            if args.online:
                prof = _online(prof, data, by_subject[sub], args)
            written.append(save_profile(prof, out / f"{sub}.npz"))
        else:
            data.skipped.append(f"subject {sub}: no strategy could be fitted; no profile written")
    seg = segmentation_errors(data)
    (out / "segmentation.json").write_text(json.dumps(seg, indent=1))
    lines = [f"fit: {len(written)} profile(s) from {data.n_trials} trial(s) in {len(data.bags)} bag(s), "
             f"{time.perf_counter() - t0:.1f} s (read {data.read_s:.1f} s, prepare {data.prepare_s:.1f} s)"]
    lines += [f"  {p}" for p in written]
    if seg["summary"]:
        lines.append(segmentation_text(seg).rstrip())
    lines.append(f"skipped / problems ({len(data.skipped)}):")
    lines += [f"  - {s}" for s in data.skipped]
    lines.append(f"notes ({len(data.notes)}):")
    lines += [f"  - {s}" for s in data.notes]
    text = "\n".join(lines) + "\n"
    (out / "fit_report.txt").write_text(text)
    short = lines[: 3 + len(written) + 8] if len(data.skipped) > 20 else lines[: len(lines) - len(data.notes) - 1]
    print("\n".join(short))
    if len(data.skipped) > 20:
        print(f"  ... {len(data.skipped)} skipped in all; see {out / 'fit_report.txt'}")
    print(f"({len(data.notes)} notes, e.g. label/data disagreements, in {out / 'fit_report.txt'})")
    return 0 if written else 1
