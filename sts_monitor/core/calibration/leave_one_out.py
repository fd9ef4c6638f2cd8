"""Leave-one-out evaluation of Stability Basins (Holmes et al. 2020, §2.5.3, Fig. 6, Tables 2-5).

Per subject and strategy, with the target set X_T formed once from all successful trials:

* each successful trial (nominal, foot-shift, successful pull) is checked against basins whose
  controllers (Input Bounds, FF+FB, LQR) or naive boxes were fitted *without* it;
* each failed trial (step or sit) is checked against the single basin of all successes;
* a check covers the steps from the perturbation onset (0 without a pull) to the failure onset
  ``t_f = min(1, step, sit)`` (§2.5.1), with the semantics of
  :func:`sts_monitor.core.basin.trajectory_check.check_trajectory` (state at ``tau_k = k/200`` against
  set k);
* dilated basins (generators × 1.05 and × 1.25, Table 5) need no new sets: the gauge of a point
  in ``c + s G [-1, 1]^p`` is ``beta / s``.

LQR folds reuse the Q/R weights searched on all successes of the group and re-average the
nominal trajectory without the left-out trial (the gains depend only on Q, R and the mass), so a
fold costs one Riccati solve instead of a weight search (a documented shortcut of the paper's
"train the controller without one trial").

Gauges are computed exactly but cheaply (:func:`gauge_bounds`): Lawson's iteratively reweighted
least squares gives, for all steps at once, a feasible ``beta`` (an upper bound) and a dual
direction (a lower bound by the support function); the LP of eq. (2.16) is solved only for the
steps whose bounds straddle a decision threshold.

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, §2.4.1, §2.5, eq. (2.16), Tables 2-5.
Lawson C. L. (1961), Contributions to the theory of linear least maximum approximation, PhD
thesis, UCLA (IRLS for minimax problems); Rice J. R., Usow K. H. (1968), Math. Comp. 22:118-127.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sts_monitor.errors import StsMonitorError
from sts_monitor.core.basin.target_set import BoxOrientation
from sts_monitor.core.vocabulary import CONTROLLERS

FloatArray = NDArray[np.float64]

N_STEPS = 200
DILATIONS = (1.0, 1.05, 1.25)
#: Facet-search iterations (:func:`refine_gauge`) before an undecided step goes to the LP (1 was
#: the cheapest on a 20-successes group: 2.5 vs 4.6 CPU-s with 12, 3.7 with none).
REFINE_ITER = 1


class EvaluationError(StsMonitorError):
    """The evaluation cannot run for a group (too few successes, no target set); names the group."""


# ------------------------------------------------------------------------------------------ gauges
def gauge_bounds(centers: FloatArray, generators: FloatArray, points: FloatArray,
                 thresholds: tuple[float, ...] = DILATIONS, max_iter: int = 30, rtol: float = 1e-9,
                 return_directions: bool = False, stop_above: float | None = None) -> Any:
    """Lower and upper bounds of ``beta(x) = min ||b||_inf s.t. c + G b = x`` for many (set, point) pairs.

    Lawson's iteration: with positive weights ``w``, ``b = W G' (G W G')^-1 (x - c)`` is feasible
    (so ``||b||_inf`` is an upper bound) and ``d = (G W G')^-1 (x - c)`` is a dual direction
    (``d'(x - c) / sum_i |d' g_i|`` is a lower bound, by the support function of the zonotope);
    ``w <- w |b|`` drives both to the optimum. Pairs stop iterating once their bounds no longer
    straddle any of ``thresholds`` or meet within ``rtol``.

    Parameters
    ----------
    centers : (M, 4) array
    generators : (M, 4, P) array
        Zero columns are allowed (padding).
    points : (M, 4) array
    thresholds : tuple of float
        Decision levels (1 and the dilations).
    stop_above : float, optional
        Stop every pair as soon as one pair's lower bound exceeds this level (the pairs are the
        steps of one trajectory: one step surely outside the largest dilation decides them all).

    Returns
    -------
    lower, upper : (M,) arrays
        ``lower <= beta <= upper``; ``inf`` for both when ``x - c`` is outside the span of ``G``.
    """
    c = np.asarray(centers, dtype=float)
    G = np.asarray(generators, dtype=float)
    y = np.asarray(points, dtype=float) - c
    M, n, P = G.shape
    lower = np.zeros(M)
    upper = np.full(M, np.inf)
    best_d = np.zeros((M, n))
    norms = np.linalg.norm(G, axis=1)  # (M, P)
    active = np.ones(M, dtype=bool)
    w = np.where(norms > 0, 1.0, 0.0)
    thr = np.asarray(thresholds, dtype=float)
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        Gi, yi, wi = G[idx], y[idx], w[idx]
        A = np.einsum("mip,mp,mjp->mij", Gi, wi, Gi)
        # tiny ridge keeps rank-deficient weights solvable; feasibility is restored below
        A += 1e-14 * np.trace(A, axis1=1, axis2=2)[:, None, None] * np.eye(n)
        try:
            d = np.linalg.solve(A, yi[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            d = np.stack([np.linalg.lstsq(a, b, rcond=None)[0] for a, b in zip(A, yi)])
        s = np.einsum("mip,mi->mp", Gi, d)
        b = wi * s
        # exact feasibility: correct the (rounding) residual by least norm
        r = yi - np.einsum("mip,mp->mi", Gi, b)
        b = b + np.einsum("mip,mi->mp", Gi, _least_norm(Gi, r))
        res = np.abs(yi - np.einsum("mip,mp->mi", Gi, b)).max(axis=1)
        scale = np.abs(yi).max(axis=1) + 1e-300
        ub = np.abs(b).max(axis=1)
        h = np.abs(s).sum(axis=1)
        lb = np.where(h > 0, np.abs((d * yi).sum(axis=1)) / np.where(h > 0, h, 1.0), 0.0)
        ok = res <= 1e-9 * scale
        upper[idx] = np.where(ok, np.minimum(upper[idx], ub), upper[idx])
        better = lb > lower[idx]
        best_d[idx[better]] = d[better]
        lower[idx] = np.maximum(lower[idx], lb)
        lo, up = lower[idx], upper[idx]
        straddle = np.any((lo[:, None] <= thr[None, :]) & (up[:, None] > thr[None, :]), axis=1)
        close = up - lo <= rtol * np.maximum(up, 1.0)
        done = ~straddle | close
        active[idx[done]] = False
        if stop_above is not None and np.any(lo > stop_above):
            break
        wn = wi * np.abs(b)
        tot = wn.sum(axis=1, keepdims=True)
        w[idx] = np.where(tot > 0, wn / np.where(tot > 0, tot, 1.0), wi)
        # a generator whose weight collapsed to 0 can never return; keep a floor
        w[idx] = np.maximum(w[idx], 1e-12 * (norms[idx] > 0))
    if return_directions:
        return lower, upper, best_d
    return lower, upper


def refine_gauge(center: FloatArray, generators: FloatArray, point: FloatArray, direction: FloatArray,
                 lower: float, upper: float, n_facet: int = 10, n_big: int = 6, max_iter: int = 12,
                 rtol: float = 1e-9) -> tuple[float, float]:
    """Tighten gauge bounds of one (set, point) pair by facet search on inner zonotopes.

    With a direction ``d``, the inner zonotope keeps the generators most orthogonal to ``d`` (the
    candidates for the facet exposed by ``d``) and the largest ones, and replaces all others by
    their sign-aligned sum ``sum_i sign(d'g_i) g_i`` (a subset of their Minkowski sum with the same
    support in ``d``). Its exact gauge (facet normals of generator triples) is an upper bound; the
    normal of its maximising facet, with the full support function, a lower bound and the next
    ``d``. At a fixed point the two coincide (the facet is a facet of the full zonotope).
    """
    from sts_monitor.core.basin.zonotope_halfspace import triple_normals

    G = generators[:, np.linalg.norm(generators, axis=0) > 0]
    y = point - center
    d = np.asarray(direction, dtype=float)
    nrm = np.linalg.norm(G, axis=0)
    lo, up = float(lower), float(upper)
    for _ in range(max_iter):
        s = d @ G
        cos = np.abs(s) / (nrm * max(np.linalg.norm(d), 1e-300))
        keep = np.unique(np.concatenate([np.argsort(cos)[:n_facet], np.argsort(-nrm)[:n_big]]))
        rest = np.setdiff1d(np.arange(G.shape[1]), keep)
        cols = [G[:, keep]]
        if rest.size:
            cols.append((np.sign(s[rest]) * G[:, rest]).sum(axis=1, keepdims=True))
        Gin = np.concatenate(cols, axis=1)
        normals = triple_normals(Gin)
        dF = np.abs(normals @ Gin).sum(axis=1)
        ok = dF > 1e-12 * dF.max(initial=0.0)
        if not ok.any():
            break
        ratio = np.abs(normals[ok] @ y) / dF[ok]
        j = int(np.argmax(ratio))
        up = min(up, float(ratio[j]))
        n = normals[ok][j]
        h = float(np.abs(n @ G).sum())
        if h > 0:
            lo = max(lo, float(abs(n @ y) / h))
        if up - lo <= rtol * max(up, 1.0):
            break
        d = n
    return lo, up


def _least_norm(G: FloatArray, r: FloatArray) -> FloatArray:
    """``z`` with ``G G' z = r`` per pair (so ``G' z`` is the least-norm correction)."""
    A = np.einsum("mip,mjp->mij", G, G)
    try:
        return np.linalg.solve(A, r[:, :, None])[:, :, 0]
    except np.linalg.LinAlgError:
        return np.stack([np.linalg.lstsq(a, b, rcond=None)[0] for a, b in zip(A, r)])


def exact_gauges(centers: FloatArray, generators: FloatArray, points: FloatArray,
                 thresholds: tuple[float, ...] = DILATIONS) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Gauges that decide every threshold exactly; returns ``(value, used_lp)``.

    The value is the LP optimum (eq. 2.16) where the bounds straddle a threshold, else the upper
    bound (on the same side of every threshold as the true gauge).
    """
    lo, up = tight_bounds(centers, generators, points, thresholds)
    thr = np.asarray(thresholds)
    straddle = _straddles(lo, up, thr)
    val = up.copy()
    for i in np.flatnonzero(straddle):
        val[i] = _lp(centers[i], generators[i], points[i])
    return val, straddle


def _straddles(lo: FloatArray, up: FloatArray, thr: FloatArray) -> NDArray[np.bool_]:
    return np.any((lo[:, None] <= thr[None, :]) & (up[:, None] > thr[None, :]), axis=1) & (up - lo > 1e-9)


def _lp(center: FloatArray, generators: FloatArray, point: FloatArray) -> float:
    """The gauge of eq. (2.16) by one LP, in the scaled form with 4 equality rows.

    ``min ||b||_inf s.t. G b = y`` (``y = x - c``) equals ``1 / lambda*`` with
    ``lambda* = max lambda s.t. G g = lambda y, -1 <= g <= 1`` (substitute ``b = g / lambda``):
    the same optimum, but the box is simple bounds, so HiGHS' dual simplex works on 4 rows
    instead of ``2 P + 4`` (about 9x faster for 800 generators). ``inf`` when ``y`` is outside
    the span of ``G``; 0 at the centre.
    """
    from scipy.optimize import linprog

    G = generators[:, np.linalg.norm(generators, axis=0) > 0]
    y = np.asarray(point, dtype=float) - center
    if not np.any(y):
        return 0.0
    P = G.shape[1]
    cost = np.zeros(P + 1)
    cost[0] = -1.0
    a_eq = np.concatenate([-y[:, None], G], axis=1)
    bounds = np.empty((P + 1, 2))
    bounds[0] = (0.0, np.inf)
    bounds[1:] = (-1.0, 1.0)
    res = linprog(cost, A_eq=a_eq, b_eq=np.zeros(y.shape[0]), bounds=bounds, method="highs-ds")
    if res.status != 0:
        # badly scaled sets (a blown-up basin, generators ~1e40) can make HiGHS refuse the scaled
        # model; the paper's form then decides as before
        return _paper_lp(center, generators, point)
    lam = -float(res.fun)
    return float("inf") if lam <= 0.0 else 1.0 / lam


def _paper_lp(center: FloatArray, generators: FloatArray, point: FloatArray) -> float:
    """Eq. (2.16) as the paper writes it (``min t s.t. G b = y, |b_i| <= t``), by HiGHS."""
    from sts_monitor.core.basin.zonotope import Zonotope

    return float(Zonotope(center, generators).drop_zero_generators().gauge_lp(point))


def tight_bounds(centers: FloatArray, generators: FloatArray, points: FloatArray,
                 thresholds: tuple[float, ...] = DILATIONS, refine_iter: int = 12) -> tuple[FloatArray, FloatArray]:
    """:func:`gauge_bounds`, then :func:`refine_gauge` on the pairs that straddle a threshold."""
    lo, up, dirs = gauge_bounds(centers, generators, points, thresholds, return_directions=True)
    thr = np.asarray(thresholds)
    for i in np.flatnonzero(_straddles(lo, up, thr)):
        lo[i], up[i] = refine_gauge(centers[i], generators[i], points[i], dirs[i], lo[i], up[i], max_iter=refine_iter)
    return lo, up


def decide(centers: FloatArray, generators: FloatArray, points: FloatArray, threshold: float,
           lo: FloatArray, up: FloatArray, cache: dict[int, float], lp: Any = None) -> tuple[FloatArray, int]:
    """Per-step gauges that decide "does the trajectory leave ``threshold``?" exactly, with as few LPs
    as possible: none if some step is surely outside or all are surely inside; otherwise the
    undecided steps in time order until the first exit. ``cache`` holds LP optima by step.

    Returns the values to hand to the trajectory check (exact where solved, else a bound on the
    correct side of the threshold; undecided steps after a sure exit get their lower bound) and
    the number of new LPs.
    """
    val = np.where(up <= threshold, up, lo)
    for i, v in cache.items():
        val[i] = v
    if np.any(lo > threshold) or np.all(up <= threshold):
        return val, 0
    n_new = 0
    for i in map(int, np.flatnonzero((lo <= threshold) & (up > threshold) & (up - lo > 1e-9))):
        if i not in cache:
            cache[i] = (lp or _lp)(centers[i], generators[i], points[i])
            n_new += 1
        val[i] = cache[i]
        if val[i] > threshold:
            break
    return val, n_new


def decide_trajectory(centers: FloatArray, generators: FloatArray, points: FloatArray,
                      thresholds: tuple[float, ...] = DILATIONS, refine_iter: int | None = None
                      ) -> tuple[dict[float, FloatArray], int]:
    """Per-threshold gauge values that decide exactly whether one trajectory leaves each dilation.

    The same decision as :func:`tight_bounds` followed by :func:`decide`, with work done only
    where a decision needs it:

    1. Lawson's bounds (:func:`gauge_bounds`) for all steps at once, stopped for the whole
       trajectory as soon as one step is surely outside the largest dilation (then it leaves
       every dilation);
    2. per threshold, largest first: a step surely outside, or every step surely inside, decides
       it; otherwise the undecided steps are refined (:func:`refine_gauge`) in time order, and
       solved by the LP of eq. (2.16) if still undecided, until one is outside or none is left.
       Refinements and LP optima are shared between thresholds.

    Returns the values to hand to the trajectory check per threshold (exact where solved, else a
    bound on the correct side of that threshold: the upper bound of steps surely inside, the
    lower bound elsewhere, so the first reported exit is the first step *proven* outside) and the
    number of LPs solved.
    """
    if refine_iter is None:
        refine_iter = REFINE_ITER
    thr = sorted({float(t) for t in thresholds})
    lo, up, dirs = gauge_bounds(centers, generators, points, tuple(thr), return_directions=True,
                                stop_above=thr[-1])
    refined = np.zeros(lo.shape[0], dtype=bool)
    solved: dict[int, float] = {}
    out: dict[float, FloatArray] = {}
    for s in reversed(thr):
        if not np.any(lo > s):
            for i in map(int, np.flatnonzero((lo <= s) & (up > s) & (up - lo > 1e-9))):
                if not refined[i] and refine_iter > 0:
                    lo[i], up[i] = refine_gauge(centers[i], generators[i], points[i], dirs[i], lo[i], up[i],
                                                max_iter=refine_iter)
                refined[i] = True
                if lo[i] <= s < up[i] and up[i] - lo[i] > 1e-9:
                    if i not in solved:
                        solved[i] = _lp(centers[i], generators[i], points[i])
                    lo[i] = up[i] = solved[i]
                if lo[i] > s:
                    break
        out[s] = np.where(up <= s, up, lo)
    return out, len(solved)


# --------------------------------------------------------------------------------------- records
@dataclass
class EvalTrial:
    """What the evaluation needs of one segmented trial (no raw kinematics)."""

    trial_id: str
    subject: str
    strategy: str
    condition: str
    outcome: str
    force_level: str
    states: FloatArray  # (201, 4) at the knots
    inputs: FloatArray  # (201, 2)
    valid: NDArray[np.bool_]  # (201,)
    T: float
    pert_norm: float
    step_norm: float
    sit_norm: float
    record_end_norm: float = float("nan")

    @property
    def success(self) -> bool:
        return self.outcome == "success"


@dataclass
class TrialResult:
    """Prediction of one trial by one basin type at one dilation."""

    trial_id: str
    subject: str
    strategy: str
    condition: str
    outcome: str
    force_level: str
    basin: str
    dilation: float
    prediction: str
    max_gauge: float
    max_gauge_percent: float
    first_exit_percent: float
    n_checked: int
    n_lp: int

    @property
    def correct(self) -> bool:
        return (self.prediction == "success") == (self.outcome == "success")


@dataclass
class GroupEvaluation:
    subject: str
    strategy: str
    results: list[TrialResult] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    n_lp: int = 0
    n_gauges: int = 0


def _to_prepared(tr: EvalTrial) -> Any:
    """A minimal object with the fields ``calibration.normalised_trials`` and ``fit_basins`` read."""
    from types import SimpleNamespace

    return SimpleNamespace(states_knots=tr.states, inputs_knots=tr.inputs, valid_knots=tr.valid,
                           segment=SimpleNamespace(T=tr.T), condition=tr.condition)


def _scaled_gauge(beta: FloatArray, dilation: float) -> Callable[[int, FloatArray], float]:
    """The per-step gauge of a basin dilated by ``dilation`` (Table 5), from its undilated gauges."""

    def gauge(k: int, _x: FloatArray) -> float:
        return float(beta[k] / dilation)

    return gauge


def _check(basin: Any, tr: EvalTrial, name: str, dilations: tuple[float, ...],
           method: str = "fast") -> tuple[list[TrialResult], int, int]:
    """Check one trial against one basin at every dilation.

    ``method``: ``"fast"`` (:func:`decide_trajectory`), ``"bounds"`` (the former path: every
    undecided step refined, then :func:`decide`), ``"baseline"`` (that path with the paper's LP
    form, as before the scaled LP: the bench's baseline) or ``"lp"`` (the reference: the LP of eq. 2.16
    as the paper writes it, :meth:`Zonotope.gauge_lp`, at every checked step). All three give the same predictions; ``max_gauge`` and the first exit
    are exact only with ``"lp"`` (the others report bounds on the correct side of each threshold).
    """
    from sts_monitor.core.basin.trajectory_check import check_trajectory

    for what, v in (("step", tr.step_norm), ("sit", tr.sit_norm)):
        if np.isfinite(v) and v < 0:
            raise EvaluationError(f"trial {tr.trial_id}: the {what} onset ({v:.2f} %STS/100) precedes the segmented "
                                  "start, so no step of the basin can be checked before it")

    x = tr.states[:N_STEPS]
    tk = np.arange(N_STEPS) / N_STEPS
    # a pull that began before the segmented start (still seated): every basin step follows it
    pert = float(tr.pert_norm) if np.isfinite(tr.pert_norm) else float("nan")
    if np.isfinite(pert) and pert < 0.0:
        pert = 0.0
    start = 0.0 if not np.isfinite(pert) else pert
    # a failed trial whose recording ends before t_f is checked up to the end of the recording
    tf = float(np.nanmin([tr.step_norm, tr.sit_norm, tr.record_end_norm, np.inf]))
    tf = float("nan") if not np.isfinite(tf) else tf
    end = float(np.nanmin([1.0, tf]))
    steps = np.flatnonzero((tk >= start) & (tk <= end))
    n_lp = 0
    out = []
    vals: dict[float, FloatArray] = {}
    if steps.size:
        C, G, X = basin.centers[steps], basin.generators[steps], x[steps]
        if method == "fast":
            vals, n_lp = decide_trajectory(C, G, X, dilations)
        elif method in ("bounds", "baseline"):
            lo, up = tight_bounds(C, G, X, dilations)
            cache: dict[int, float] = {}
            lp = _paper_lp if method == "baseline" else None
            for s in dilations:
                vals[float(s)], n_new = decide(C, G, X, s, lo, up, cache, lp)
                n_lp += n_new
        elif method == "lp":
            exact = np.array([_paper_lp(C[i], G[i], X[i]) for i in range(steps.size)])
            vals = {float(s): exact for s in dilations}
            n_lp = int(steps.size)
        else:
            raise EvaluationError(f"unknown gauge method {method!r}; use fast, bounds, baseline or lp")
    for s in dilations:
        beta = np.full(N_STEPS, np.nan)
        if steps.size:
            beta[steps] = vals[float(s)]
        chk = check_trajectory(_scaled_gauge(beta, float(s)), np.nan_to_num(x), pert, tf, None)
        out.append(TrialResult(tr.trial_id, tr.subject, tr.strategy, tr.condition, tr.outcome, tr.force_level,
                               name, s, chk.prediction, chk.max_gauge, chk.max_gauge_percent,
                               chk.first_exit_percent, int(chk.checked_steps.size), n_lp))
    return out, n_lp, int(steps.size)


def evaluate_group(trials: list[EvalTrial], mass: float, basin_types: tuple[str, ...] = CONTROLLERS,
                   dilations: tuple[float, ...] = DILATIONS, max_order: float = 200.0,
                   lqr_starts: int = 3, gauge_method: str = "fast", ib_slope: str = "paper",
                   prior_slope: FloatArray | None = None,
                   target_orientation: BoxOrientation = "principal") -> GroupEvaluation:
    """Leave-one-out evaluation of one subject and strategy (§2.5.3).

    Input Bounds is evaluated without dilation only (as in Table 5); the other types at every
    dilation in ``dilations``. ``gauge_method`` is passed to :func:`_check` (``"lp"`` is the slow
    reference path: one LP per checked step). ``ib_slope``/``prior_slope``: how the Input Bounds
    slope is estimated (:class:`~sts_monitor.core.calibration.pipeline.FitSettings`); with the
    prior slope a group of 5 successes is evaluated with folds of 4 training trials (the other
    models that cannot be fitted from 4 are named in ``skipped``). ``target_orientation``: the axes of
    X_T's box (the paper's principal axes, or the least-volume frame), formed once from all successes.
    """
    from sts_monitor.core.calibration.pipeline import CalibrationError, FitSettings, fit_basins

    t0 = time.perf_counter()
    c0 = time.process_time()
    if not trials:
        raise EvaluationError("no trials to evaluate")
    ge = GroupEvaluation(trials[0].subject, trials[0].strategy)
    succ = [t for t in trials if t.success]
    fails = [t for t in trials if not t.success]
    where = f"subject {ge.subject} strategy {ge.strategy}"
    settings = FitSettings(max_order=max_order, lqr_starts=lqr_starts, controllers=basin_types, ib_slope=ib_slope,
                           prior_slope=prior_slope, target_orientation=target_orientation)
    try:
        full = fit_basins([_to_prepared(t) for t in succ], mass, settings)
    except (CalibrationError, StsMonitorError) as exc:
        ge.skipped.append(f"{where}: basins cannot be fitted ({exc}); {len(trials)} trial(s) not evaluated")
        ge.seconds = time.perf_counter() - t0
        ge.cpu_seconds = time.process_time() - c0
        return ge
    for name, err in full.info.get("errors", {}).items():
        ge.skipped.append(f"{where}: the {name} basin of all successes cannot be fitted ({err}); its "
                          f"{len(fails)} failure trial(s) are not evaluated with it")

    def dil(name: str) -> tuple[float, ...]:
        return (1.0,) if name == "inputbounds" else dilations

    def check_all(basins: dict[str, Any], tr: EvalTrial) -> None:
        for name, basin in basins.items():
            try:
                res, n_lp, n = _check(basin, tr, name, dil(name), gauge_method)
            except StsMonitorError as exc:
                ge.skipped.append(f"{where}: {exc}; not evaluated")
                return
            ge.results.extend(res)
            ge.n_lp += n_lp
            ge.n_gauges += n

    for tr in fails:
        check_all(full.basins, tr)
    for i, tr in enumerate(succ):
        rest = [_to_prepared(t) for j, t in enumerate(succ) if j != i]
        try:
            fold = fit_basins(rest, mass, settings, target=full.target, lqr_weights=full.lqr_weights)
        except (CalibrationError, StsMonitorError) as exc:
            ge.skipped.append(f"{where}: trial {tr.trial_id}: leave-one-out basins cannot be fitted ({exc})")
            continue
        for name, err in fold.info.get("errors", {}).items():
            ge.skipped.append(f"{where}: trial {tr.trial_id}: its leave-one-out {name} basin cannot be fitted "
                              f"({err}); not evaluated with {name}")
        check_all(fold.basins, tr)
    ge.seconds = time.perf_counter() - t0
    ge.cpu_seconds = time.process_time() - c0
    return ge


def _evaluate_task(args: tuple[list[EvalTrial], float, tuple[str, ...], tuple[float, ...], float, int, str,
                               FloatArray | None, BoxOrientation]) -> GroupEvaluation:
    trials, mass, types, dils, max_order, lqr_starts, ib_slope, prior, orientation = args
    try:
        return evaluate_group(trials, mass, types, dils, max_order, lqr_starts, ib_slope=ib_slope, prior_slope=prior,
                              target_orientation=orientation)
    except Exception as exc:  # one group must not stop the others; report it
        ge = GroupEvaluation(trials[0].subject if trials else "?", trials[0].strategy if trials else "?")
        ge.skipped.append(f"subject {ge.subject} strategy {ge.strategy}: evaluation failed: "
                          f"{type(exc).__name__}: {exc}")
        return ge


def evaluate_all(groups: list[tuple[list[EvalTrial], float]], workers: int = 2, progress: bool = True,
                 basin_types: tuple[str, ...] = CONTROLLERS, dilations: tuple[float, ...] = DILATIONS,
                 max_order: float = 200.0, lqr_starts: int = 3, ib_slope: str = "paper",
                 prior_slopes: dict[tuple[str, str], FloatArray] | None = None,
                 target_orientation: BoxOrientation = "principal") -> list[GroupEvaluation]:
    """Evaluate every ``(trials, mass)`` group in ``workers`` processes, progress on stderr.

    ``prior_slopes`` maps ``(subject, strategy)`` to the Input Bounds slope used with
    ``ib_slope="prior"``.
    """
    def prior(tr: list[EvalTrial]) -> FloatArray | None:
        if not tr or prior_slopes is None:
            return None
        return prior_slopes.get((tr[0].subject, tr[0].strategy))

    tasks = [(tr, m, basin_types, dilations, max_order, lqr_starts, ib_slope, prior(tr), target_orientation)
             for tr, m in groups]
    out: list[GroupEvaluation] = []
    t0 = time.perf_counter()
    n_trials = sum(len(t[0]) for t in tasks)
    done_trials = 0

    def report(ge: GroupEvaluation) -> None:
        nonlocal done_trials
        done_trials += len({r.trial_id for r in ge.results})
        if progress:
            el = time.perf_counter() - t0
            print(f"\r[evaluate] {len(out)}/{len(tasks)} groups, {done_trials}/{n_trials} trials, "
                  f"{el:.0f} s elapsed (last: {ge.subject} {ge.strategy} {ge.seconds:.1f} s)   ",
                  end="", file=sys.stderr, flush=True)

    # longest groups first keeps both workers busy to the end
    order = sorted(range(len(tasks)), key=lambda i: -len(tasks[i][0]))
    if workers > 1 and len(tasks) > 1:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=workers) as ex:
            futs = [ex.submit(_evaluate_task, tasks[i]) for i in order]
            for f in as_completed(futs):
                ge = f.result()
                out.append(ge)
                report(ge)
    else:
        for i in order:
            ge = _evaluate_task(tasks[i])
            out.append(ge)
            report(ge)
    if progress:
        print("", file=sys.stderr)
    out.sort(key=lambda g: (g.subject, g.strategy))
    return out


def eval_trial(tr: Any) -> EvalTrial:
    """The :class:`EvalTrial` of a segmented ``calibration.PreparedTrial``."""
    if tr.states_knots is None or tr.segment is None:
        raise EvaluationError(f"trial {tr.trial_id} is not segmented")
    return EvalTrial(trial_id=tr.trial_id, subject=tr.subject, strategy=tr.strategy, condition=tr.condition,
                     outcome=tr.outcome, force_level=tr.force_level, states=tr.states_knots,
                     inputs=tr.inputs_knots, valid=tr.valid_knots, T=float(tr.segment.T),
                     pert_norm=float(tr.pert_norm), step_norm=float(tr.step_norm), sit_norm=float(tr.sit_norm),
                     record_end_norm=float(getattr(tr, "record_end_norm", float("nan"))))
