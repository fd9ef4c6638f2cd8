"""Optimal sit-to-stand motions: the iterative elevate-and-minimise routine of Norman-Gerum & McPhee (Fig. 3).

Start from a slow motion, first move the control points until the motion is feasible (the paper's
initial problem on eq. 4), then minimise the cost (:mod:`motion_cost`), elevate every path by one
degree (eq. 7) and minimise again, "until successive solutions demonstrate convergence": the
routine stops when an elevation lowers the cost by less than ``rtol`` (default 1 %) of it -- a
stopping rule on the cost; ``max_degree`` is only a safety cap, and a result that reaches it
unconverged says so (``OptimalMotion.converged``). scipy's SLSQP replaces MATLAB's fmincon;
values alone for the line search.
Gradients: one batch of forward differences in all parameters (default), or the chain rule through
the samples (``gradient="chain"``, :mod:`cost_gradient`: the three-link model differentiated at each
sample in its nine controls, the paths in their parameters; the batch where a value is not finite).
Both agree to ~1e-4 of the largest entry, but SLSQP then takes another path to a slightly different
optimum (seed 2026 S04 N, degree 7: duration 2.000 -> 2.035 s, cost +0.35 %), and the chain rule is
no faster over a whole optimisation (bench/synth_optimise_speed.py, same CPU time within the noise;
per SLSQP iteration 51 -> 45 ms at degree 8, 375 -> 383 ms at degree 13): the batch stays the
default so that cached motions and simulated sessions keep their values bit for bit.

How the paper's requirements are met:

* Paths (eqs. 1-3): the motion component of every path spans the fixed interval
  ``[T_SIT_END, T_STAND_START] = [0.5, 4.5] s`` of the 5 s window, as in the paper; its interior
  control-point times are free and kept in order (eq. 3) by a softmax of the gaps, each gap at
  least ``motion_cost.MIN_GAP``. The event-defined duration of the rise is set by where the
  optimiser places the interior points, not by a free start or end time.
* Feasibility (eq. 4 = 0 at the optimum): the foot errors of eqs. 8-10, the workspace error of
  eq. 11 and the joint strength are hard inequality constraints of SLSQP on the quadrature grid,
  each with a small margin; the feasible start minimises the squared violations first. A
  transient between grid points is removed by re-solving on a grid twice as fine ("polish") until
  eqs. 8-11 hold on a 1 ms grid. The reported cost adds eq. 4 with the paper's weights, which is
  zero at a feasible optimum.
* Cost units: eq. 5 in N^2 m^2 s; SLSQP sees it divided by ``(m g l_leg)^2`` so one scaling fits
  every subject.

References
----------
Norman-Gerum V., McPhee J. J. Biomech. Eng., eqs. 1-11 and Fig. 3.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray
from scipy import optimize

from sts_monitor.core.synth import motion as mot
from sts_monitor.core.synth import cost_gradient as cg
from sts_monitor.core.synth import motion_cost as mc
from sts_monitor.core.synth import three_link_model as tlm
from sts_monitor.core.synth.motion_cost import STRATEGIES, CostWeights, PathLayout, strategy_weights
from sts_monitor.core.synth.seated_posture import SeatedPostureError, seated_hip_height
from sts_monitor.errors import StsMonitorError

Array = NDArray[np.float64]

__all__ = ["STRATEGIES", "CostWeights", "PathLayout", "strategy_weights", "OptimizationError", "OptimizationStep",
           "OptimalMotion", "optimize_sts", "optimize_sts_multistart", "optimize_nominal", "warm_start", "is_feasible",
           "acceptable"]

#: Relative cost improvement of one elevation below which the routine has converged.
RTOL = 0.01
#: Safety cap on the degree of the motion components (never the stopping rule of a converged run).
MAX_DEGREE = 14
#: SLSQP's precision goal on the scaled objective (cost / (m g l_leg)^2, about 0.05 at an optimum).
FTOL = 1e-9


class OptimizationError(StsMonitorError):
    """The routine found no feasible motion or got an unknown strategy."""


@dataclass
class OptimizationStep:
    """One pass of the routine: the degree of each path, the cost it reached and its motion's duration."""

    degrees: tuple[int, ...]
    cost: float  # eq. 6 with the torque-rate and strategy terms [N^2 m^2 s]
    torque: float  # eq. 5
    error: float  # eq. 4
    iterations: int
    feasible: bool = True
    duration: float = float("nan")  # event-defined duration of the pass's motion [s]
    cpu_s: float = float("nan")  # CPU time of the pass (its SLSQP run) [s]


@dataclass
class OptimalMotion:
    """Result of :func:`optimize_sts`: the optimal paths and the history of the routine."""

    body: tlm.ThreeLinkBody
    strategy: str
    paths: mot.MotionPaths
    history: list[OptimizationStep] = field(default_factory=list)
    initial_duration: float = float("nan")
    converged: bool = False  # the last elevation improved the cost by less than rtol

    def evaluate(self, dt: float = 0.005) -> mot.MotionEvaluation:
        t = np.arange(0.0, mot.WINDOW + 0.5 * dt, dt)
        return mot.evaluate_motion(self.body, self.paths, t)

    def events(self, dt: float = 0.005) -> mot.MotionEvents:
        return mot.motion_events(self.evaluate(dt), self.body.ankle_height)

    @property
    def cost(self) -> float:
        return self.history[-1].cost if self.history else float("nan")


class _Batch:
    """Cost and constraints with their gradients for SLSQP.

    Values are evaluated for the point alone (SLSQP's line search asks for many); gradients from one
    batched evaluation of the ``size`` forward perturbations, or (``gradient_method="chain"``) by the
    chain rule through the samples (:mod:`cost_gradient`; the batch wherever a value is not finite).
    """

    def __init__(self, body: tlm.ThreeLinkBody, layout: PathLayout, weights: CostWeights, n_grid: int, phase: str,
                 h: float = cg.H, gradient_method: str = "batch") -> None:
        self.body, self.layout, self.weights, self.n_grid, self.phase, self.h = body, layout, weights, n_grid, phase, h
        self.gradient_method = gradient_method
        self.scale = (body.mass * tlm.G * (body.lengths[0] + body.lengths[1])) ** 2
        self._vkey: bytes | None = None
        self._gkey: bytes | None = None
        self.error = np.inf

    def _objective(self, terms: mc.CostTerms) -> tuple[Array, Array]:
        f = terms.violation if self.phase == "feasible" else terms.objective / self.scale
        f = np.where(np.isfinite(f), f, 1e12)
        c = np.where(np.isfinite(terms.constraints), terms.constraints, -1e3)
        return f, c

    def _terms(self, p: Array) -> mc.CostTerms:
        return mc.cost_terms(self.body, self.layout, p, self.weights, self.n_grid, errors_only=self.phase == "feasible")

    def _value(self, p: Array) -> None:
        key = p.tobytes()
        if key == self._vkey:
            return
        terms = self._terms(p[None])
        f, c = self._objective(terms)
        self.error = float(terms.error[0]) if np.isfinite(terms.error[0]) else np.inf
        self.f, self.c = float(f[0]), c[0]
        self._vkey = key

    def _grad(self, p: Array) -> None:
        key = p.tobytes()
        if key == self._gkey:
            return
        self._value(p)
        g = None
        if self.gradient_method == "chain":
            g = cg.cost_gradient(self.body, self.layout, p, self.weights, self.n_grid, self.phase == "feasible")
        if g is not None:
            self.df = g.d_violation if self.phase == "feasible" else g.d_objective / self.scale
            self.dc = g.d_constraints
        else:  # the batch of P perturbations (also where the chain rule meets a non-finite value)
            f, c = self._objective(self._terms(p + self.h * np.eye(p.size)))
            self.df = (f - self.f) / self.h
            self.dc = ((c - self.c) / self.h).T
        self._gkey = key

    def value(self, p: Array) -> float:
        self._value(p)
        return self.f

    def gradient(self, p: Array) -> Array:
        self._grad(p)
        return self.df

    def cons(self, p: Array) -> Array:
        self._value(p)
        return self.c

    def cons_jac(self, p: Array) -> Array:
        self._grad(p)
        return self.dc


def _minimize(body: tlm.ThreeLinkBody, layout: PathLayout, p0: Array, weights: CostWeights, phase: str,
              maxiter: int, n_grid: int, gradient: str = "batch") -> tuple[Array, int]:
    """One SLSQP pass. ``phase='feasible'`` minimises the squared violations (the paper's
    initial problem on eq. 4); ``phase='optimal'`` minimises the cost subject to the constraints.
    A pass that ends worse than it started keeps its start."""
    bounds = layout.bounds()
    p0 = np.clip(p0, [b[0] for b in bounds], [b[1] for b in bounds])
    batch = _Batch(body, layout, weights, n_grid, phase, gradient_method=gradient)
    if phase == "feasible":
        f0 = batch.value(p0)
        if f0 == 0.0:
            return p0, 0
        res = optimize.minimize(batch.value, p0, jac=batch.gradient, method="SLSQP", bounds=bounds,
                                options={"maxiter": maxiter, "ftol": 1e-12})
        ok = np.all(np.isfinite(res.x)) and batch.value(res.x) <= f0
        return (res.x if ok else p0), int(res.nit)
    cons = {"type": "ineq", "fun": batch.cons, "jac": batch.cons_jac}
    c0 = batch.cons(p0)
    f0 = batch.value(p0)
    e0 = batch.error
    x, nit = p0, 0
    for _ in range(3):  # restart SLSQP where its iteration cap left it outside the constraints
        res = optimize.minimize(batch.value, x, jac=batch.gradient, method="SLSQP", bounds=bounds, constraints=[cons],
                                options={"maxiter": maxiter, "ftol": FTOL})
        nit += int(res.nit)
        if not np.all(np.isfinite(res.x)):
            break
        x = res.x
        batch.value(x)
        if batch.error == 0.0 or res.status != 9:
            break
    if not np.all(np.isfinite(x)):
        return p0, nit
    c1 = batch.cons(x)
    v0, v1 = np.sum(np.minimum(c0, 0) ** 2), np.sum(np.minimum(c1, 0) ** 2)
    f1 = batch.value(x)
    e1 = batch.error
    # accept a lower cost that keeps eqs. 8-11 (zero error on the grid), or any step that
    # reduces the violations of an infeasible start
    if (e1 == 0.0 and (f1 <= f0 or e0 > 0.0)) or (e0 > 0.0 and v1 < v0):
        return x, nit
    return p0, nit


def is_feasible(body: tlm.ThreeLinkBody, paths: mot.MotionPaths, dt: float = 0.005, tol: float = 1e-9,
                strength: bool = True) -> bool:
    """True when eqs. 8-11 hold (zero foot and workspace errors) on a fine grid over the window
    and, with ``strength``, the active joint moments stay within the body's strength
    (1 % tolerance: SLSQP may end a hair outside)."""
    t = np.arange(0.0, mot.WINDOW + 0.5 * dt, dt)
    ev = mot.evaluate_motion(body, paths, t)
    d = ev.dynamics
    ok = bool(np.all(np.abs(d.error_tip) <= tol) and np.all(d.error_lift <= tol)
              and np.all(d.error_slip <= tol) and np.all(ev.reach_error <= tol))
    if ok and strength:
        lo, hi = body.strength_bounds(ev.theta, ev.dtheta)
        ok = bool(np.all(d.tau <= 1.01 * hi) and np.all(d.tau >= 1.01 * lo))
    return ok


def _prepare(body: tlm.ThreeLinkBody, seat_height: float, foot_shift: float,
             start: mot.MotionPaths | None, initial_duration: float) -> mot.MotionPaths:
    post = mot.default_postures(body, seat_height, foot_shift)
    if start is None:
        paths = mot.initial_paths(body, seat_height, foot_shift, initial_duration)
    else:
        paths = mot.MotionPaths([x.copy() for x in start.times], [v.copy() for v in start.values], seat_height, post)
    ys = seated_hip_height(body, post, seat_height)
    paths.postures = replace(post, y_sit=ys)
    paths.values[0][:3] = post.x_sit
    paths.values[1][:3] = ys
    return paths


def _pass_step(body: tlm.ThreeLinkBody, layout: PathLayout, p: Array, weights: CostWeights, n_grid: int, nit: int,
               cpu_s: float = float("nan")) -> OptimizationStep:
    terms = mc.cost_terms(body, layout, p[None], weights, n_grid)
    t = np.arange(0.0, mot.WINDOW + 0.0025, 0.005)
    dur = mot.motion_events(mot.evaluate_motion(body, layout.paths(p), t), body.ankle_height).duration
    return OptimizationStep(layout.degrees, float(terms.total[0]), float(terms.torque[0]), float(terms.error[0]), nit,
                            bool(terms.error[0] == 0.0), dur, cpu_s)


def optimize_sts(
    body: tlm.ThreeLinkBody,
    seat_height: float,
    strategy: str = "N",
    foot_shift: float = 0.0,
    max_degree: int = MAX_DEGREE,
    n_grid: int = 121,
    rtol: float = RTOL,
    maxiter: int = 150,
    start: mot.MotionPaths | None = None,
    initial_duration: float = 3.5,
    polish: int = 2,
    weights: CostWeights | None = None,
    gradient: str = "batch",
) -> OptimalMotion:
    """Find the optimal sit-to-stand of a body from a seat (Norman-Gerum & McPhee Fig. 3).

    Parameters
    ----------
    body : ThreeLinkBody
    seat_height : float
        Seat surface above the floor [m] (e.g. 0.42, 0.46, 0.51).
    strategy : {"N", "MT", "QS"}
    foot_shift : float
        Feet moved forward from their marked position [m] (foot-shift trials).
    max_degree : int
        Safety cap on the degree; the routine stops earlier when converged.
    n_grid : int
        Quadrature points over the 4 s motion component (121: 33 ms apart).
    rtol : float
        Convergence: stop when an elevation improves the cost by less than this fraction.
    maxiter : int
        SLSQP iterations per pass.
    start : MotionPaths, optional
        Warm start (e.g. a template motion scaled to this body, :func:`warm_start`).
    initial_duration : float
        Duration of the initial slow motion [s] when no ``start`` is given.
    polish : int
        At most this many re-solves of the best pass on a grid twice as fine when eqs. 8-11 fail
        between the quadrature points (checked on a 1 ms grid).
    weights : CostWeights, optional
        Override the strategy's weights (experiments, the seat study's calibration).
    gradient : {"batch", "chain"}
        How SLSQP's gradients are formed (module docstring); "batch" (default) gives the established
        optimum bit for bit.

    Returns
    -------
    OptimalMotion
        ``history[-1]`` describes the returned motion (its ``feasible``: eqs. 8-11 hold on a 1 ms
        grid); ``converged`` whether the stopping rule ended the routine.
    """
    w = strategy_weights(strategy) if weights is None else weights
    paths = _prepare(body, seat_height, foot_shift, start, initial_duration)
    t = np.arange(0.0, mot.WINDOW + 0.0025, 0.005)
    init_dur = mot.motion_events(mot.evaluate_motion(body, paths, t), body.ankle_height).duration
    layout = PathLayout(paths.degrees, paths.postures, seat_height)
    p = layout.pack(paths)
    # 1. feasible start: reduce the errors of eq. 4 (the constraint violations) until they vanish
    p, _ = _minimize(body, layout, p, w, "feasible", maxiter, n_grid, gradient)
    history: list[OptimizationStep] = []
    best: tuple[mot.MotionPaths, OptimizationStep] | None = None
    prev = np.inf
    converged = False
    while True:
        c0 = time.process_time()
        p, nit = _minimize(body, layout, p, w, "optimal", maxiter, n_grid, gradient)
        step = _pass_step(body, layout, p, w, n_grid, nit, time.process_time() - c0)
        history.append(step)
        if best is None or (not step.feasible, step.cost) < (not best[1].feasible, best[1].cost):
            best = (layout.paths(p), step)
        converged = bool(np.isfinite(prev) and (prev - step.cost) <= rtol * abs(prev))
        if converged or max(layout.degrees) >= max_degree:
            break
        prev = step.cost
        paths = layout.paths(p).elevated()
        layout = PathLayout(paths.degrees, paths.postures, seat_height)
        p = layout.pack(paths)
    history.remove(best[1])
    history.append(best[1])  # the best pass last: history[-1] describes the returned motion
    paths = best[0]
    # 2. eqs. 8-11 on a 1 ms grid: re-solve the best pass on a grid twice as fine where they fail
    grid = n_grid
    for _ in range(polish):
        if is_feasible(body, paths, dt=0.001):
            break
        grid = 2 * grid - 1
        layout = PathLayout(paths.degrees, paths.postures, seat_height)
        c0 = time.process_time()
        p, nit = _minimize(body, layout, layout.pack(paths), w, "optimal", maxiter, grid, gradient)
        history.append(_pass_step(body, layout, p, w, grid, nit, time.process_time() - c0))
        paths = layout.paths(p)
    history[-1].feasible = is_feasible(body, paths, dt=0.001)
    paths.meta.update({"strategy": strategy, "foot_shift": foot_shift, "converged": converged,
                       "degree": int(max(paths.degrees))})
    return OptimalMotion(body, strategy, paths, history, init_dur, converged)


def optimize_sts_multistart(
    body: tlm.ThreeLinkBody, seat_height: float, strategy: str = "N",
    initial_durations: tuple[float, ...] = (3.5, 2.0), **kw: object,
) -> OptimalMotion:
    """:func:`optimize_sts` from several initial durations; the lowest final cost wins.

    The routine is local; a second start guards against a poor local minimum.
    """
    runs = [optimize_sts(body, seat_height, strategy, initial_duration=d, **kw) for d in initial_durations]  # type: ignore[arg-type]
    feasible = [r for r in runs if r.history and r.history[-1].feasible]
    return min(feasible or runs, key=lambda r: r.cost)


def warm_start(template: mot.MotionPaths, template_body: tlm.ThreeLinkBody, body: tlm.ThreeLinkBody,
               seat_height: float, foot_shift: float = 0.0) -> mot.MotionPaths:
    """A start for ``body`` from another optimum of the same strategy: another subject's, or the same
    subject's nominal motion for a foot-shift trial.

    Control-point times are kept (the same clock) and the trunk angles too; hip X and hip Y are mapped
    affinely so that the template's sitting and standing values become the new ones: the new seated
    hip (this body's, feet moved forward by ``foot_shift``, seated height re-solved) and the
    template's standing hip X scaled by the ratio of leg lengths (shank + thigh). A Bézier curve
    maps with its control points, so the start is the template's motion re-posed; :func:`optimize_sts`
    from it needs a pass at the template's degree and one elevation to confirm convergence.
    """
    post = mot.default_postures(body, seat_height, foot_shift)
    ys = seated_hip_height(body, post, seat_height)
    tp = template.postures
    ratio = float((body.lengths[0] + body.lengths[1]) / (template_body.lengths[0] + template_body.lengths[1]))
    tx = np.asarray(template.values[0], dtype=float)
    x_stand = float(np.clip(tx[-1] * ratio, -0.15, 0.2))

    def affine(v: Array, a0: float, a1: float, b0: float, b1: float) -> Array:
        return b0 + (v - a0) * ((b1 - b0) / (a1 - a0) if abs(a1 - a0) > 1e-9 else 1.0)

    vx = affine(tx, tp.x_sit, float(tx[-1]), post.x_sit, x_stand)
    vy = affine(np.asarray(template.values[1], dtype=float), tp.y_sit, float(tp.y_stand(tx[-1])), ys,
                float(post.y_stand(x_stand)))
    vh = np.asarray(template.values[2], dtype=float).copy()
    return mot.MotionPaths([np.asarray(t, dtype=float).copy() for t in template.times], [vx, vy, vh],
                           float(seat_height), replace(post, y_sit=ys, x_stand=x_stand))


def acceptable(body: tlm.ThreeLinkBody, result: OptimalMotion) -> bool:
    """A usable nominal motion: eqs. 8-11 hold and the event-defined duration is in (0.3, 4.5) s."""
    dur = result.events().duration
    return bool(result.history and result.history[-1].feasible and 0.3 < dur < 4.5)


def optimize_nominal(
    body: tlm.ThreeLinkBody, seat_height: float, strategy: str,
    template: tuple[tlm.ThreeLinkBody, mot.MotionPaths] | None = None,
    starts: tuple[float, ...] = (3.5, 2.0, 2.8), **kw: object,
) -> OptimalMotion:
    """The nominal motion of a subject: warm start from ``template`` if given, else cold starts.

    ``template = (body_ref, paths_ref)`` is another optimum of the same strategy (:func:`warm_start`
    scales it). If the warm-started result is not :func:`acceptable`, or no template is given, the
    routine runs from the slow initial motions of ``starts`` in turn and returns the first
    acceptable result. Raises :class:`OptimizationError` when none is.
    """
    shift = float(kw.get("foot_shift", 0.0))  # type: ignore[arg-type]
    try:  # every start shares the seated posture: refuse at once when it cannot keep the feet loaded
        _prepare(body, seat_height, shift, None, starts[0] if starts else 3.5)
    except SeatedPostureError as exc:
        raise OptimizationError(f"no feasible {strategy} motion for seat {seat_height} m: {exc}") from None
    tried: list[str] = []
    if template is not None:
        res = optimize_sts(body, seat_height, strategy,
                           start=warm_start(template[1], template[0], body, seat_height, shift), **kw)  # type: ignore[arg-type]
        if acceptable(body, res):
            res.paths.meta["start"] = "warm"
            return res
        tried.append(f"warm start (duration {res.events().duration:.3f} s, feasible {res.history[-1].feasible})")
    for d in starts:
        res = optimize_sts(body, seat_height, strategy, initial_duration=d, **kw)  # type: ignore[arg-type]
        if acceptable(body, res):
            res.paths.meta["start"] = f"cold {d} s"
            return res
        tried.append(f"start {d} s (duration {res.events().duration:.3f} s, feasible {res.history[-1].feasible})")
    raise OptimizationError(f"no feasible {strategy} motion for seat {seat_height} m: " + "; ".join(tried))
