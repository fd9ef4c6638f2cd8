"""Calibration pipeline: raw trials → CoM → filtered kinematics → segmented, normalised trials → basins.

Per trial (:func:`prepare_trial`): body CoM from markers (:mod:`body_com`, gaps filled or the trial
rejected) or the recorded ``/sts/com``; basin origin at the trial's initial toe (MTP) marker
(Holmes 2020 §2.2.1), or -- a CoM-only session without markers -- at the foot position the trial
carries (the TRIAL_START label ``foot.mtp_x_m`` or a position the user gives); 2 Hz zero-phase filtering and differentiation (§2.1.2); outcome from the
labels or, when absent, detected (§2.1.3). Per subject and strategy (:func:`segment_group`): the
average nominal template and the segmentation of every trial (Appendix B), normalisation (eq. 2.4)
and inverse dynamics with the perturbation masked (Remark 2.1). Then (:func:`fit_basins`): target
set, controllers (Input Bounds, FF+FB, LQR), naive basin and backward reachable sets (§2.3-2.4),
all from the basin engine (``sts_monitor.core.basin.fitting``, ``target_set``,
``basin_builder``).

This module holds no I/O: trials come in as plain arrays (:class:`TrialInput`).

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, §2.1-2.4, Appendix B.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.basin.stability_basin import StabilityBasin
from sts_monitor.core.basin.target_set import BoxOrientation
from sts_monitor.core.body import whole_body_com as bc
from sts_monitor.core.body.offline_filter import FilterError, filter_and_differentiate, sample_rate
from sts_monitor.core.segmentation.outcome import OutcomeError, detect_outcome
from sts_monitor.core.segmentation.offline import Kinematics, Segment, SegmentationError, Template, build_template, segment_trial
from sts_monitor.errors import StsMonitorError
from sts_monitor.core.vocabulary import CONTROLLERS, IB_SLOPES

FloatArray = NDArray[np.float64]

N_STEPS = 200
KNOTS = np.linspace(0.0, 1.0, N_STEPS + 1)
PULL_THRESHOLD_N = 5.0
DEFAULT_PULL_S = 0.25


class CalibrationError(StsMonitorError):
    """A trial or a subject cannot be calibrated; the message names it."""


@dataclass
class TrialInput:
    """One trial as plain arrays (what :mod:`sts_monitor.io.session_reader` yields, decoupled from I/O).

    Times are seconds on the trial clock; positions are lab (x anterior, y = lab z up) [m].
    """

    trial_id: str
    subject: str
    strategy: str
    condition: str
    outcome: str  # "", success, step, sit
    force_level: str = ""
    direction: str = ""
    marker_t: FloatArray = field(default_factory=lambda: np.zeros(0))
    markers: dict[str, FloatArray] = field(default_factory=dict)
    visible: dict[str, NDArray[np.bool_]] = field(default_factory=dict)
    com_t: FloatArray = field(default_factory=lambda: np.zeros(0))
    com_pos: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    cable_t: FloatArray = field(default_factory=lambda: np.zeros(0))
    cable_fx: FloatArray = field(default_factory=lambda: np.zeros(0))
    pert_event_t: float | None = None
    truth: dict[str, float] = field(default_factory=dict)  # optional ground truth: start, T, step, sit
    foot_origin: tuple[float, float] | None = None  # lab (x, y) of the ball of the foot when no toe marker
    foot_origin_source: str = ""  # where foot_origin came from (said in the fit report)
    foot_labels: dict[str, float] = field(default_factory=dict)  # lab heel_x, ankle_x, ankle_height [m]


@dataclass
class PreparedTrial:
    """A trial ready for segmentation: filtered kinematics in basin coordinates and its outcome."""

    trial_id: str
    subject: str
    strategy: str
    condition: str
    outcome: str  # success, step, sit
    outcome_source: str  # label or detected
    force_level: str
    direction: str
    kin: Kinematics  # basin coordinates (origin at the initial toe marker)
    origin_lab: tuple[float, float]
    foot: dict[str, float]
    origin_source: str
    pert_time: float | None
    pert_end: float | None
    step_time: float
    sit_time: float
    truth: dict[str, float]
    notes: list[str] = field(default_factory=list)
    # filled by segment_group
    segment: Segment | None = None
    states_knots: FloatArray | None = None  # (201, 4)
    inputs_knots: FloatArray | None = None  # (201, 2)
    valid_knots: NDArray[np.bool_] | None = None
    pert_norm: float = float("nan")
    pert_end_norm: float = float("nan")
    record_end_norm: float = float("nan")  # set when a failed trial's recording ends before t_f
    step_norm: float = float("nan")
    sit_norm: float = float("nan")

    @property
    def success(self) -> bool:
        return self.outcome == "success"

    @property
    def failure_norm(self) -> float:
        """``t_f`` (§2.5.1): earlier of step and sit in %STS; NaN for successes and for a failure whose
        onset was not found."""
        times = [t for t in (self.step_norm, self.sit_norm) if np.isfinite(t)]
        return float(min(times)) if times and not self.success else float("nan")


def _initial(t: FloatArray, x: FloatArray, span: float = 0.2) -> FloatArray:
    ok = np.all(np.isfinite(x), axis=1)
    if not ok.any():
        return np.full(x.shape[1], np.nan)
    t_ok = t[ok]
    sel = t_ok <= t_ok[0] + span
    return np.median(x[ok][sel], axis=0)


def perturbation_window(ti: TrialInput) -> tuple[float | None, float | None]:
    """Cable-pull onset and end [s] from the force (first/last sample > 5 N above the baseline),
    else from the PERTURBATION_ONSET event with the default 0.25 s duration."""
    if ti.cable_t.size > 10:
        f = ti.cable_fx
        base = float(np.median(f[: max(5, int(0.1 * f.size))]))
        dev = np.abs(f - base) > PULL_THRESHOLD_N
        idx = np.flatnonzero(dev)
        if idx.size:
            return float(ti.cable_t[idx[0]]), float(ti.cable_t[idx[-1]])
    if ti.pert_event_t is not None:
        return float(ti.pert_event_t), float(ti.pert_event_t) + DEFAULT_PULL_S
    return None, None


@dataclass(frozen=True)
class BasinOrigin:
    """The basin origin of a trial (lab x, z of the ball of the foot) and where it came from."""

    origin: FloatArray  # (2,)
    source: str
    foot: dict[str, float]  # heel_x, ankle_x, ankle_height relative to the origin, when known; toe_x = 0
    toe: FloatArray | None  # the gap-filled toe marker (N, 2), None without one


def basin_origin(ti: TrialInput, max_gap_s: float = bc.MAX_GAP_S) -> BasinOrigin:
    """The origin of Holmes 2020 §2.1.2 for one trial: the toe (MTP) marker over the trial's first 0.2 s,
    else ``ti.foot_origin`` (the TRIAL_START label ``foot.mtp_x_m`` or a given position).

    The fit and the offline check of ``replay --evaluate`` both take it from here, so they judge a
    trial in the same coordinates.

    Raises
    ------
    CalibrationError
        When the toe marker is never visible at the start and no foot position is given.
    """
    where = f"trial {ti.trial_id}"
    t = np.asarray(ti.marker_t, dtype=float)
    foot: dict[str, float] = {"toe_x": 0.0}
    if "toe" in ti.markers:
        toe_filled, _ = bc.fill_gaps(t, ti.markers["toe"], ti.visible.get("toe", np.ones(t.size, bool)), "toe",
                                     max_gap_s)
        origin = _initial(t, toe_filled)
        if not np.all(np.isfinite(origin)):
            raise CalibrationError(f"{where}: the toe marker is never visible at the start of the trial")
        for name in ("heel", "ankle"):
            if name in ti.markers:
                p0 = _initial(t, np.where(ti.visible.get(name, np.ones(t.size, bool))[:, None], ti.markers[name],
                                          np.nan))
                if np.all(np.isfinite(p0)):
                    foot[f"{name}_x"] = float(p0[0] - origin[0])
                    if name == "ankle":
                        foot["ankle_height"] = float(p0[1] - origin[1])
        return BasinOrigin(origin, "initial toe (MTP) marker", foot, toe_filled)
    if ti.foot_origin is not None and np.all(np.isfinite(ti.foot_origin)):
        origin = np.asarray(ti.foot_origin, dtype=float)
        for name in ("heel", "ankle"):
            if f"{name}_x" in ti.foot_labels:
                foot[f"{name}_x"] = float(ti.foot_labels[f"{name}_x"] - origin[0])
        if "ankle_height" in ti.foot_labels:
            foot["ankle_height"] = float(ti.foot_labels["ankle_height"] - origin[1])
        return BasinOrigin(origin, ti.foot_origin_source or "given foot origin", foot, None)
    raise CalibrationError(f"{where}: no 'toe' marker and no foot position, so the basin origin (ball of the "
                           "foot) is unknown; give it as the TRIAL_START label foot.mtp_x_m or --foot-origin")


def prepare_trial(ti: TrialInput, table: bc.SegmentTable, com_source: str = "markers",
                  max_gap_s: float = bc.MAX_GAP_S) -> PreparedTrial:
    """CoM, origin, filtering and outcome of one trial.

    The basin origin is the initial toe (MTP) marker when there is one, else ``ti.foot_origin``
    (CoM-only sessions; ``PreparedTrial.origin_source`` says which). Without a toe marker steps
    cannot be detected from the data: the labelled outcome and the bag's STEP event are used.

    Raises
    ------
    CalibrationError
        Naming the trial and what is missing (toe marker, markers for the CoM, long occlusions).
    """
    where = f"trial {ti.trial_id}"
    notes: list[str] = []
    t = np.asarray(ti.marker_t, dtype=float)
    bo = basin_origin(ti, max_gap_s)
    origin, origin_source, foot, toe_filled = bo.origin, bo.source, bo.foot, bo.toe
    if com_source == "markers":
        com, valid, report = bc.com_from_markers(t, ti.markers, ti.visible, table, max_gap_s)
        if report.gaps:
            notes.append(report.summary())
        if not valid.all():
            bad = report.unfilled()
            desc = ", ".join(f"{g.marker} {g.duration_s * 1000:.0f} ms at {g.start_s:.2f} s" for g in bad[:3])
            raise CalibrationError(f"{where}: /sts/markers occluded too long for the CoM ({desc}; gaps over "
                                   f"{max_gap_s * 1000:.0f} ms are not filled); trial skipped")
        tc = t
    elif com_source == "com":
        if ti.com_t.size < 16:
            raise CalibrationError(f"{where}: topic /sts/com has no samples in this trial")
        ok = np.all(np.isfinite(ti.com_pos), axis=1)
        if not ok.all():
            raise CalibrationError(f"{where}: /sts/com is invalid for {int((~ok).sum())} samples; trial skipped")
        tc, com = np.asarray(ti.com_t, dtype=float), np.asarray(ti.com_pos, dtype=float)
    else:
        raise CalibrationError(f"unknown CoM source {com_source!r}; use 'markers' or 'com'")
    try:
        sample_rate(tc, f"{where} sample times")
        pos, vel, acc = filter_and_differentiate(tc, com - origin[None, :])
    except FilterError as exc:
        raise CalibrationError(f"{where}: {exc}") from None
    kin = Kinematics(tc, pos, vel, acc)
    pert, pert_end = perturbation_window(ti) if ti.condition == "pull" else (None, None)
    if ti.condition == "pull" and pert is None:
        notes.append(f"{where}: labelled a cable pull but neither /sts/cable_force nor a PERTURBATION_ONSET "
                     "event shows one (the trial may have ended before the planned pull); checked as unperturbed")
    if ti.condition != "pull":
        p2, _ = perturbation_window(ti)
        if p2 is not None and ti.cable_t.size > 10:
            notes.append(f"{where}: labelled {ti.condition} but /sts/cable_force shows a pull at {p2:.2f} s "
                         "(mislabelled?)")
    toe_x = toe_filled[:, 0] if toe_filled is not None and np.isfinite(toe_filled[:, 0]).sum() > 2 else None
    try:
        det = detect_outcome(t, toe_x, tc, pos[:, 1], vel)
    except OutcomeError as exc:
        raise CalibrationError(f"{where}: {exc}") from None
    outcome, source = ti.outcome, "label"
    if not outcome:
        outcome, source = det.outcome, "detected"
    elif outcome != det.outcome:
        notes.append(f"{where}: labelled {outcome!r} but the data show {det.outcome!r}"
                     + (f" (step at {det.step_time:.2f} s)" if np.isfinite(det.step_time) else "")
                     + (f" (sit at {det.sit_time:.2f} s)" if np.isfinite(det.sit_time) else "")
                     + "; the label is used")
    step_t = det.step_time if outcome == "step" else float("nan")
    sit_t = det.sit_time if outcome == "sit" else float("nan")
    if outcome == "step" and not np.isfinite(step_t):
        step_t = float(ti.truth.get("step", np.nan))
    if outcome == "sit" and not np.isfinite(sit_t):
        sit_t = float(ti.truth.get("sit", np.nan))
    if outcome in ("step", "sit") and not np.isfinite(np.nanmin([step_t, sit_t, np.inf])):
        notes.append(f"{where}: labelled {outcome} but no onset found; t_f = end of trial")
    return PreparedTrial(trial_id=ti.trial_id, subject=ti.subject, strategy=ti.strategy, condition=ti.condition,
                         outcome=outcome, outcome_source=source, force_level=ti.force_level,
                         direction=ti.direction, kin=kin, origin_lab=(float(origin[0]), float(origin[1])),
                         foot=foot, origin_source=origin_source, pert_time=pert, pert_end=pert_end, step_time=step_t, sit_time=sit_t,
                         truth=dict(ti.truth), notes=notes)


def normalise(tr: PreparedTrial, mass: float, knots: FloatArray = KNOTS) -> None:
    """Fill ``states_knots``, ``inputs_knots``, ``valid_knots`` and the normalised onsets of a segmented trial.

    State ``[r_x, T v_x, r_y, T v_y]`` (eq. 2.4), inputs ``[m T² a_x, m T² a_y + m g]`` (eq. 2.3,
    DESIGN.md §3) from the filtered kinematics; samples beyond the recording are NaN.
    """
    from sts_monitor.core.basin.tipm import GRAVITY

    assert tr.segment is not None
    T, s0 = tr.segment.T, tr.segment.start
    tt = s0 + knots * T
    k = tr.kin
    inside = (tt >= k.t[0]) & (tt <= k.t[-1])

    def at(a: FloatArray) -> FloatArray:
        out = np.stack([np.interp(tt, k.t, a[:, j]) for j in range(a.shape[1])], axis=1)
        out[~inside] = np.nan
        return out

    p, v, a = at(k.pos), at(k.vel), at(k.acc)
    tr.states_knots = np.stack([p[:, 0], T * v[:, 0], p[:, 1], T * v[:, 1]], axis=1)
    u = mass * T ** 2 * a
    u[:, 1] += mass * GRAVITY
    tr.inputs_knots = u
    valid = inside.copy()

    def norm(x: float | None) -> float:
        return float((x - s0) / T) if x is not None and np.isfinite(x) else float("nan")

    tr.pert_norm, tr.pert_end_norm = norm(tr.pert_time), norm(tr.pert_end)
    if np.isfinite(tr.pert_norm):
        valid &= ~((knots >= tr.pert_norm) & (knots <= tr.pert_end_norm))
    tr.valid_knots = valid
    tr.step_norm, tr.sit_norm = norm(tr.step_time), norm(tr.sit_time)


@dataclass
class GroupResult:
    """Segmented trials of one subject and strategy, with the template and what was skipped."""

    subject: str
    strategy: str
    template: Template | None
    trials: list[PreparedTrial]
    skipped: list[str]


def segment_group(trials: list[PreparedTrial], mass: float, subject: str, strategy: str) -> GroupResult:
    """Template from the nominal successes, then segment and normalise every trial (Appendix B)."""
    skipped: list[str] = []
    nominal = [t for t in trials if t.condition == "nominal" and t.success]
    if not nominal:
        return GroupResult(subject, strategy, None, [],
                           [f"subject {subject} strategy {strategy}: no successful nominal trials, so no "
                            f"segmentation template; its {len(trials)} trial(s) skipped "
                            f"({', '.join(t.trial_id for t in trials[:5])}{'...' if len(trials) > 5 else ''})"])
    try:
        template = build_template([t.kin for t in nominal])
    except SegmentationError as exc:
        return GroupResult(subject, strategy, None, [], [f"subject {subject} strategy {strategy}: {exc}; "
                                                         f"{len(trials)} trial(s) skipped"])
    out: list[PreparedTrial] = []
    for tr in trials:
        try:
            tr.segment = segment_trial(tr.kin, template, strategy, tr.pert_time)
        except SegmentationError as exc:
            skipped.append(f"trial {tr.trial_id}: segmentation failed: {exc}")
            continue
        normalise(tr, mass)
        assert tr.states_knots is not None
        if tr.success and not np.all(np.isfinite(tr.states_knots)):
            skipped.append(f"trial {tr.trial_id}: the segmented window [{tr.segment.start:.2f}, "
                           f"{tr.segment.start + tr.segment.T:.2f}] s runs outside the recording; trial skipped")
            continue
        if not tr.success:
            tf = tr.failure_norm
            end = min(1.0, tf) if np.isfinite(tf) else 1.0
            finite = np.all(np.isfinite(tr.states_knots), axis=1)
            last = int(np.argmin(finite)) - 1 if not finite.all() else len(KNOTS) - 1
            if not finite[0]:
                skipped.append(f"trial {tr.trial_id}: the segmented start lies outside the recording; trial skipped")
                continue
            if KNOTS[last] < end:
                tr.record_end_norm = float(KNOTS[last])
                tr.notes.append(f"trial {tr.trial_id}: the recording ends at {KNOTS[last]:.3f} of the segmented "
                                f"trial, before t_f = {end:.3f}; checked up to the end of the recording")
        out.append(tr)
    return GroupResult(subject, strategy, template, out, skipped)


# --------------------------------------------------------------------------------------------- fit

#: Fewer successful trials than this: the Definition 2.2 slope is not identified (5 unknowns per
#: knot and axis; at 5 trials it interpolates them and the band has zero width).
MIN_SLOPE_TRIALS = 5


@dataclass
class FitSettings:
    """Settings of the basin computation (see ``backward_reachable_sets``) and of the Input Bounds slope."""

    max_order: float = 200.0
    lqr_starts: int = 3
    controllers: tuple[str, ...] = CONTROLLERS
    ib_slope: str = "paper"
    prior_slope: FloatArray | None = None  # (201, 2, 4), with ib_slope "prior"
    target_orientation: BoxOrientation = "principal"  # X_T box axes: "principal" (the paper's) or "min_volume"


def normalised_trials(trials: list[PreparedTrial]) -> list[Any]:
    """``NormalisedTrial`` objects of the basin engine for the given (segmented) trials."""
    from sts_monitor.core.basin.tipm import NormalisedTrial

    out = []
    for t in trials:
        assert t.states_knots is not None and t.inputs_knots is not None and t.valid_knots is not None
        out.append(NormalisedTrial(states=t.states_knots, inputs=t.inputs_knots, valid=t.valid_knots,
                                   duration=float(t.segment.T if t.segment else 1.0)))
    return out


def fit_input_bounds_standardised(nts: list[Any], mass: float) -> Any:
    """Input Bounds controller (Definition 2.2) fitted with per-knot standardised states.

    The QP of each knot is invariant under an affine change of the regressors, so the engine
    (:func:`sts_monitor.core.basin.fitting.fit_input_bounds`) standardises the states of
    every knot itself before solving its QP exactly; seated states (velocities near zero) made
    the raw QP ill-conditioned. Standardising here as well would bias the ridge that ties an
    under-determined knot (fewer than 5 valid samples) to its neighbours' slopes, because each
    knot would be in its own units; so the raw states are passed on.
    """
    from sts_monitor.core.basin.fitting import fit_input_bounds

    return fit_input_bounds(nts, mass)


_GAIN_CACHE: dict[tuple[float, tuple[float, ...], tuple[float, ...]], FloatArray] = {}


def _gains(mass: float, weights: tuple[FloatArray, FloatArray]) -> FloatArray:
    """LQR gains for (mass, Q, R), cached: leave-one-out folds share the weights."""
    from sts_monitor.core.basin.fitting import riccati_gains

    key = (float(mass), tuple(map(float, weights[0])), tuple(map(float, weights[1])))
    if key not in _GAIN_CACHE:
        _GAIN_CACHE.clear()
        _GAIN_CACHE[key] = riccati_gains(mass, weights[0], weights[1])
    return _GAIN_CACHE[key]


@dataclass
class FittedBasins:
    """Basins (``StabilityBasin`` of the engine) per controller, plus the fitted models."""

    basins: dict[str, StabilityBasin]
    target: Any
    lqr_weights: tuple[FloatArray, FloatArray] | None
    info: dict[str, Any]


def fit_basins(successes: list[PreparedTrial], mass: float, settings: FitSettings | None = None,
               target: Any = None, lqr_weights: tuple[FloatArray, FloatArray] | None = None) -> FittedBasins:
    """Target set, controllers and basins from the successful trials of one subject-strategy.

    Parameters
    ----------
    successes : list of PreparedTrial
        Segmented successful trials (nominal, foot-shift, successful pulls).
    target : Zonotope, optional
        Use this X_T instead of fitting one (the leave-one-out keeps the full-data X_T, §2.5.3).
    lqr_weights : (q_diag, r_diag), optional
        Use these LQR weights instead of searching them (the leave-one-out folds reuse the
        full-data weights and re-average the nominal trajectory; see loo_evaluation).
    """
    from sts_monitor.core.basin.builder import build_basin, naive_stability_basin
    from sts_monitor.core.basin.fitting import average_nominal, fit_fffb, fit_lqr
    from sts_monitor.core.basin.controllers import LqrController
    from sts_monitor.core.basin.target_set import naive_basin, target_set
    from sts_monitor.core.basin.zonotope import stack_padded

    settings = FitSettings() if settings is None else settings
    if target is None and len(successes) < 5:
        raise CalibrationError(f"{len(successes)} successful trial(s); at least 5 are needed for the target set "
                               "X_T (a 4-D box) and the controllers")
    if not successes:
        raise CalibrationError("no successful trial to fit the controllers from")
    if settings.ib_slope not in IB_SLOPES:
        raise CalibrationError(f"unknown Input Bounds slope {settings.ib_slope!r}; use one of {', '.join(IB_SLOPES)}")
    nts = normalised_trials(successes)
    X = np.stack([n.states for n in nts])
    if target is None:
        target = target_set(X[:, -1], orientation=settings.target_orientation)
    basins: dict[str, StabilityBasin] = {}
    info: dict[str, Any] = {"n_trials": len(successes), "ib_slope": settings.ib_slope}
    weights = lqr_weights
    errors: dict[str, str] = {}

    def attempt(name: str, make: Callable[[], StabilityBasin]) -> None:
        if name not in settings.controllers:
            return
        try:
            basins[name] = make()
        except StsMonitorError as exc:  # one controller failing must not lose the others
            errors[name] = f"{type(exc).__name__}: {exc}"

    def input_bounds() -> StabilityBasin:
        from sts_monitor.core.basin.input_bounds_band import band_about_slope, narrowest_band

        if settings.ib_slope == "prior":
            if settings.prior_slope is None:
                raise CalibrationError("Input Bounds slope 'prior' needs FitSettings.prior_slope")
            ctrl = band_about_slope(nts, mass, settings.prior_slope)
        elif len(successes) < MIN_SLOPE_TRIALS:
            raise CalibrationError(f"{len(successes)} training trial(s): the Input Bounds slope (Definition 2.2) "
                                   f"is not identified below {MIN_SLOPE_TRIALS}; use the population prior slope")
        elif settings.ib_slope == "band":
            ctrl = narrowest_band(nts, mass)
        else:
            ctrl = fit_input_bounds_standardised(nts, mass)
        return build_basin(ctrl, target, {"controller": "inputbounds", "ib_slope": settings.ib_slope},
                           max_order=settings.max_order)

    attempt("inputbounds", input_bounds)
    attempt("fffb", lambda: build_basin(fit_fffb(nts, mass), target, {"controller": "fffb"},
                                        max_order=settings.max_order))

    def make_lqr() -> StabilityBasin:
        nonlocal weights
        nominal = [n for n, t in zip(nts, successes) if t.condition == "nominal"] or nts
        if weights is None:
            fit = fit_lqr(nts, nominal, mass, n_starts=settings.lqr_starts)
            ctrl = fit.controller
            weights = (np.asarray(fit.q_diag), np.asarray(fit.r_diag))
            info["lqr_cost"] = float(fit.cost)
            info["lqr_q"] = [float(v) for v in fit.q_diag]
            info["lqr_r"] = [float(v) for v in fit.r_diag]
        else:
            xbar, u_ol = average_nominal(nominal, mass)
            ctrl = LqrController(K=_gains(mass, weights), u_ff=u_ol, x_nom=xbar, mass=mass)
        return build_basin(ctrl, target, {"controller": "lqr"}, max_order=settings.max_order)

    attempt("lqr", make_lqr)

    def make_naive() -> StabilityBasin:
        c, g, _ = stack_padded(naive_basin(X[:, :N_STEPS]))
        return naive_stability_basin(c, g, {"controller": "naive"})

    attempt("naive", make_naive)
    info["errors"] = errors
    return FittedBasins(basins, target, weights, info)
