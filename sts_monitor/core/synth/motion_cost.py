"""The cost of a candidate sit-to-stand (Norman-Gerum & McPhee eqs. 4-6) and its feasibility constraints.

A candidate is a vector of free control-point parameters (:class:`PathLayout`); :func:`cost_terms`
evaluates a batch of them on a quadrature grid over the 5 s window:

* eq. 5, the squared net joint moments (inverse dynamics; the active moments are these minus the
  passive ones and must lie within the subject's strength), and eq. 4, the infeasibility errors with
  the paper's weights;
* the torque-rate term ``T_c^2 integral sum (d tau/dt)^2 dt`` (:data:`TORQUE_TIME_CONSTANT`). Eq. 5
  alone has no optimum at a finite speed here: each degree elevation lowers it while the rise gets
  faster (46 cm, the 1.65 m female: degree 6/7/8/9 -> 2.31/1.64/1.47/1.36 s, cost still falling 5 %
  per elevation), so the paper's "until successive solutions demonstrate convergence" never
  happens. Adding the torque-rate term makes the optimum the minimum of ``integral u^2 dt`` for the
  neural drive ``u`` of a first-order torque generator ``tau + T_c d tau/dt = u``: ``integral u^2 =
  eq. 5 + T_c^2 integral (d tau/dt)^2 + T_c [tau^2]``, and the last term is fixed by the sitting and
  standing postures. It is the minimum torque-change criterion of Uno, Kawato & Suzuki (1989) added
  to eq. 5. ``T_c`` is the one calibrated constant: set so that the optimal natural rise of
  Norman-Gerum & McPhee's female model from a 46 cm chair takes their 1.24 s; muscle excitation-
  contraction dynamics have time constants of this order (tens of ms to ~0.1 s);
* feasibility as hard inequality constraints (``>= 0``, scaled to order one): the foot errors of
  eqs. 8-10 in moment form with margins, the workspace error of eq. 11, the joint moments within the
  subject's strength (:mod:`joint_strength`), postures within the normal passive range of motion
  (:data:`PASSIVE_LIMIT`), and the strategy's constraint (below).

Strategies (Holmes et al. 2020 §1, after Hughes et al. 1994: quasi-static rises keep the body
statically stable throughout, momentum-transfer rises are statically unstable and use momentum):

* ``N``: the cost above alone;
* ``MT``: the CoM still lies behind the heels while the seat carries more than
  :data:`MT_SEAT_LOAD` of body weight, i.e. the body leaves the seat statically unstable and its
  momentum carries the CoM over the feet;
* ``QS``: the CoM lies over the base of support (heel to ball of the foot, with a margin) whenever
  the seat carries less than :data:`QS_UNLOADED` of body weight, plus a CoM-acceleration cost
  ``accel * m^2 * integral |a_com|^2 dt`` (a slow, smooth rise).

References
----------
Norman-Gerum V., McPhee J. J. Biomech. Eng., eqs. 1-11.
Uno Y., Kawato M., Suzuki R. (1989) Formation and control of optimal trajectory in human multijoint
arm movement: minimum torque-change model. Biol. Cybern. 61:89-101.
Holmes P.D. et al. (2020) R. Soc. Open Sci. 7:191410, §1 and §2.1.1.
Hughes M.A., Weiner D.K., Schenkman M.L., Long R.M., Studenski S.A. (1994) Chair rise strategies in
the elderly. Clin. Biomech. 9:187-192.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.synth import bezier
from sts_monitor.core.synth import motion as mot
from sts_monitor.core.synth import passive_moments as pm
from sts_monitor.core.synth import three_link_model as tlm
from sts_monitor.core.vocabulary import STRATEGIES
from sts_monitor.errors import StsMonitorError

Array = NDArray[np.float64]

#: Time constant of the torque generator whose squared drive is minimised [s] (module docstring):
#: N and QS, and MT's.
TORQUE_TIME_CONSTANT = 0.1
MT_TORQUE_TIME_CONSTANT = 0.07
#: QS: weight of the CoM-acceleration cost.
QS_ACCEL = 2.0
#: d ln(duration) / d ln(speed constant) of the optimised motions: N and MT per ln T_c, QS per ln accel.
DURATION_ELASTICITY: dict[str, float] = {"N": 0.26, "MT": 0.26, "QS": 0.3}
#: Smallest time between successive control points [s] (keeps eq. 3 strict and the time
#: component of each path well conditioned).
MIN_GAP = 0.04
#: Margins of the hard feasibility constraints: centre of pressure this far inside the foot's
#: support [m], normal force at least this fraction of body weight, friction this fraction
#: inside the cone, hip this far inside the workspace [m].
TIP_MARGIN = 0.003
LIFT_MARGIN = 0.05
#: Active joint moments at most this fraction below the strength on the grid (so they hold between
#: the grid points too, where :func:`optimizer.is_feasible` checks them on a 1 ms grid).
STRENGTH_MARGIN = 0.03
SLIP_MARGIN = 0.02
REACH_MARGIN = 0.0
#: QS: seat load below which the CoM must lie over the feet (fraction of body weight), margin [m].
QS_UNLOADED = 0.2
QS_BOS_MARGIN = 0.02
#: Largest passive elastic moment of one leg at any joint [N m]: Riener & Edrich's moments grow
#: exponentially past the normal range of motion; 40 N m is about their passive hip moment at a
#: straight-leg raise of 80 deg (knee straight), the normal hamstring-length limit. Postures beyond
#: it (e.g. knees straight under a trunk flexed 130 deg, which an optimiser otherwise uses as a
#: spring) are outside the range the fit describes.
PASSIVE_LIMIT = 40.0
#: MT: seat load above which the CoM must still be behind the heels (fraction of body weight), margin [m].
MT_SEAT_LOAD = 0.05
MT_MARGIN = 0.0


class CostError(StsMonitorError):
    """An unknown strategy."""


@dataclass(frozen=True)
class CostWeights:
    """Weights of eq. 4 (``w_h, w_t, w_l, w_s``, the paper's values), the torque-rate term and the strategy.

    Eq. 4 is reported with these weights; at a feasible optimum it is zero because the errors are
    hard constraints. ``torque_rate`` [s^2] weighs ``integral sum (d tau/dt)^2 dt``; ``accel`` is the
    dimensionless multiplier of ``m^2 integral |a_com|^2 dt`` (QS); ``static`` (QS) and ``momentum``
    (MT) switch on the strategy constraints of the module docstring.
    """

    w_h: float = 1.0
    w_t: float = 1.0e3
    w_l: float = 1.0
    w_s: float = 1.0
    torque_rate: float = TORQUE_TIME_CONSTANT**2
    accel: float = 0.0
    static: bool = False
    momentum: bool = False


def strategy_weights(strategy: str, pace: float = 1.0) -> CostWeights:
    """Cost weights producing a strategy (module docstring) for a subject of ``pace``.

    ``pace`` is the subject's preferred duration relative to the cohort's median
    (:attr:`session_plan.SubjectSpec.pace`). It scales the strategy's speed-setting constant by the
    power that moves the optimised duration by that factor: the duration grows as
    ``T_c ** DURATION_ELASTICITY[strategy]`` (N, MT) and as ``accel ** DURATION_ELASTICITY["QS"]``
    (QS), exponents measured on the optimiser (seed-2026 subject S01).
    """
    if strategy not in STRATEGIES:
        raise CostError(f"unknown strategy {strategy!r}; expected one of {STRATEGIES}")
    if not (0.2 <= pace <= 5.0):
        raise CostError(f"pace {pace!r} outside [0.2, 5]")
    k = pace ** (1.0 / DURATION_ELASTICITY[strategy])
    if strategy == "N":
        return CostWeights(torque_rate=(TORQUE_TIME_CONSTANT * k) ** 2)
    if strategy == "MT":
        return CostWeights(torque_rate=(MT_TORQUE_TIME_CONSTANT * k) ** 2, momentum=True)
    return CostWeights(accel=QS_ACCEL * k, static=True)


@dataclass
class PathLayout:
    """Free parameters of the three paths: standing hip X, per path the log-gaps and inner values.

    The first and last control points of each motion component sit at ``T_SIT_END`` and
    ``T_STAND_START``; the ``n`` gaps between the ``n + 1`` points are a softmax share of the
    span beyond ``n * MIN_GAP`` (eq. 3 holds by construction). The first three and last three
    values are the sitting and standing values.
    """

    degrees: tuple[int, ...]
    postures: mot.Postures
    seat_height: float

    @property
    def size(self) -> int:
        return 1 + sum(n + max(n - 5, 0) for n in self.degrees)

    def bounds(self) -> list[tuple[float, float]]:
        """Box bounds keeping SLSQP inside plausible motions (it can otherwise diverge)."""
        post = self.postures
        vb = [
            (min(post.x_sit, -0.05) - 0.25, 0.35),  # hip X [m]
            (0.1, post.stand_reach),  # hip Y [m]
            (np.radians(10.0), np.radians(110.0)),  # HAT angle [rad]
        ]
        out: list[tuple[float, float]] = [(-0.15, 0.2)]
        for k, n in enumerate(self.degrees):
            out += [(-12.0, 12.0)] * n + [vb[k]] * max(n - 5, 0)
        return out

    def pack(self, paths: mot.MotionPaths) -> Array:
        out = [paths.values[0][-1]]
        for tk, vk in zip(paths.times, paths.values):
            n = len(tk) - 1
            gaps = np.diff(np.asarray(tk, dtype=float))
            span = mot.T_STAND_START - mot.T_SIT_END
            share = np.maximum(gaps - MIN_GAP, 1e-5) / max(span - n * MIN_GAP, 1e-6)
            out.extend(np.log(share))
            out.extend(vk[3 : n - 2])
        return np.asarray(out, dtype=float)

    def unpack(self, p: Array) -> tuple[list[Array], list[Array]]:
        """Batch of parameter vectors (B, size) -> per path times and values (B, n+1)."""
        p = np.atleast_2d(p)
        b = p.shape[0]
        x_stand = p[:, 0]
        post = self.postures
        sit = [np.full(b, post.x_sit), np.full(b, post.y_sit), np.full(b, post.hat_sit)]
        stand = [x_stand, post.y_stand(x_stand), np.full(b, post.hat_stand)]
        span = mot.T_STAND_START - mot.T_SIT_END
        i = 1
        times, values = [], []
        for k, n in enumerate(self.degrees):
            z = p[:, i : i + n]
            i += n
            g = np.exp(z - z.max(axis=1, keepdims=True))
            g = g / g.sum(axis=1, keepdims=True)
            gaps = MIN_GAP + (span - n * MIN_GAP) * g
            tk = mot.T_SIT_END + np.concatenate([np.zeros((b, 1)), np.cumsum(gaps, axis=1)], axis=1)
            tk[:, -1] = mot.T_STAND_START
            times.append(tk)
            ni = max(n - 5, 0)
            inner = p[:, i : i + ni]
            i += ni
            s, e = sit[k][:, None], stand[k][:, None]
            values.append(np.concatenate([s, s, s, inner, e, e, e], axis=1))
        return times, values

    def paths(self, p: Array, meta: dict | None = None) -> mot.MotionPaths:
        times, values = self.unpack(p)
        return mot.MotionPaths([t[0] for t in times], [v[0] for v in values], self.seat_height, self.postures, meta or {})


@dataclass
class CostTerms:
    """Parts of the cost of a batch of candidate motions, each (B,), and the constraints (B, m).

    ``torque`` is eq. 5 on the net joint moments [N^2 m^2 s], ``error`` eq. 4 with the paper's weights, ``rate`` the
    torque-rate term and ``strategy`` the strategy term, both in the units of eq. 5;
    ``constraints >= 0`` is feasibility, scaled to be of order one.
    """

    torque: Array
    error: Array
    rate: Array
    strategy: Array
    constraints: Array

    @property
    def objective(self) -> Array:
        """What the optimiser minimises: eq. 5 + torque-rate term + strategy term."""
        return self.torque + self.rate + self.strategy

    @property
    def total(self) -> Array:
        """Eq. 6 (eq. 5 + eq. 4) with the torque-rate and strategy terms."""
        return self.objective + self.error

    @property
    def violation(self) -> Array:
        """Sum of squared constraint violations (B,)."""
        return np.sum(np.minimum(self.constraints, 0.0) ** 2, axis=-1)


def feasibility(body: tlm.ThreeLinkBody, x: Array, dyn: tlm.InverseDynamicsResult) -> Array:
    """Constraint values (..., 6) that are >= 0 when eqs. 8-11 hold with margins.

    In moment form, so they stay smooth where the normal force is small: ``N (d_toe - r_N)``
    and ``N (r_N + d_heel)`` (eq. 10), ``N`` (eq. 8), ``mu N -+ F_f`` (eq. 9), and the reach
    left in the workspace (eq. 11).
    """
    w = (body.mass + body.foot_mass) * tlm.G
    n = dyn.normal
    ncop = dyn.cop * np.where(np.abs(n) < 1e-6, 1e-6, n)
    lf = body.foot_length
    reach = body.lengths[0] + body.lengths[1] - REACH_MARGIN - np.hypot(x[..., 0], x[..., 1])
    mu = body.foot_friction * (1.0 - SLIP_MARGIN)
    return np.stack([
        (n * (body.mtp - TIP_MARGIN) - ncop) / (w * lf),
        (ncop - n * (body.heel + TIP_MARGIN)) / (w * lf),
        n / w - LIFT_MARGIN,
        (mu * n - dyn.friction) / w,
        (mu * n + dyn.friction) / w,
        reach / 0.05,
    ], axis=-1)


def _eq4(reach: Array, dyn: tlm.InverseDynamicsResult, weights: CostWeights) -> Array:
    """Integrand of eq. 4 with the paper's weights."""
    return (weights.w_h * reach**2 + weights.w_t * dyn.error_tip**2
            + weights.w_l * dyn.error_lift**2 + weights.w_s * dyn.error_slip**2)


def quadrature_grid(n_grid: int) -> tuple[Array, Array]:
    """Quadrature times over the motion component and their trapezoid weights."""
    t = np.linspace(mot.T_SIT_END, mot.T_STAND_START, n_grid)
    w = np.full(n_grid, (t[1] - t[0]))
    w[0] = w[-1] = 0.5 * (t[1] - t[0])
    return t, w


def _path_values(times: Array, values: Array, t: Array) -> tuple[Array, Array, Array]:
    """:func:`bezier.evaluate_time_path` for a batch, each distinct row evaluated once.

    A forward-difference batch perturbs one parameter per row, which belongs to one path: the other
    two paths repeat the base row, so each path is evaluated for about a third of the rows.
    """
    key = np.concatenate([times, values], axis=1)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    if uniq.shape[0] == key.shape[0]:
        return bezier.evaluate_time_path(times, values, t)
    n = times.shape[1]
    v, dv, ddv = bezier.evaluate_time_path(uniq[:, :n], uniq[:, n:], t)
    inv = inv.reshape(-1)
    return v[inv], dv[inv], ddv[inv]


def control_samples(layout: PathLayout, p: Array, n_grid: int) -> tuple[Array, Array, Array]:
    """The controls (hip X, hip Y, HAT angle) of a batch ``p`` (B, size) and their first two time
    derivatives, each (B, n_grid + 2, 3): the quadrature grid of the motion component, then static
    sitting and static standing (zero rates)."""
    p = np.atleast_2d(p)
    b = p.shape[0]
    times, values = layout.unpack(p)
    tq, _ = quadrature_grid(n_grid)
    if len({tk.shape[1] for tk in times}) == 1:  # one evaluation for the three paths (fewer numpy calls)
        v, dv, ddv = _path_values(np.concatenate(times), np.concatenate(values), tq)
        x, dx, ddx = (np.stack(np.split(a, 3), axis=-1) for a in (v, dv, ddv))
    else:
        out = [_path_values(tk, vk, tq) for tk, vk in zip(times, values)]
        x, dx, ddx = (np.stack([o[i] for o in out], axis=-1) for i in range(3))
    post = layout.postures
    sit = np.broadcast_to(np.array([post.x_sit, post.y_sit, post.hat_sit]), (b, 3))
    stand = np.stack([p[:, 0], post.y_stand(p[:, 0]), np.full(b, post.hat_stand)], axis=-1)
    xa = np.concatenate([x, sit[:, None], stand[:, None]], axis=1)
    za = np.zeros((b, 2, 3))
    return xa, np.concatenate([dx, za], axis=1), np.concatenate([ddx, za], axis=1)


@dataclass
class PointTerms:
    """What the cost and the constraints need at each sample, each (B, K, ...): a function of that
    sample's controls alone (no coupling between samples), so its derivatives are local.

    ``net`` the net joint moments (eq. 5's integrand before squaring), ``eq4`` eq. 4's integrand,
    ``feasible`` (6) the foot and workspace constraints, ``strong`` (6) the active moments within the
    strength (upper then lower), ``passive`` (3) the range of motion, ``static`` / ``momentum`` the
    strategy constraints (``None`` when off), ``com_acc`` the CoM acceleration (QS cost; ``None`` when off).
    """

    net: Array
    eq4: Array
    feasible: Array
    strong: Array
    passive: Array
    static: Array | None = None
    momentum: Array | None = None
    com_acc: Array | None = None

    def fields(self) -> dict[str, Array]:
        return {k: v for k, v in self.__dict__.items() if v is not None}


def point_terms(body: tlm.ThreeLinkBody, seat_height: float, weights: CostWeights, xa: Array, dxa: Array, ddxa: Array
                ) -> PointTerms:
    """:class:`PointTerms` at samples of the controls ``xa, dxa, ddxa`` (..., 3)."""
    th, dth, ddth, reach = tlm.controls_to_joint_space(body, xa, dxa, ddxa)
    dyn = tlm.inverse_dynamics(body, th, dth, ddth, seat_height)
    # eq. 5 on the net joint moments of inverse dynamics (the paper's A_M, K_M, H_M): passive elastic
    # moments are no free spring for the optimiser (with the active moments alone it straightens the
    # knees under a flexed trunk, using hamstring tension to raise it)
    feas = feasibility(body, xa, dyn)
    # joint moments within the subject's strength (joint_strength.JointStrength, Anderson et al. 2007)
    lo, hi = body.strength_bounds(th, dth)
    lo, hi = (1.0 - STRENGTH_MARGIN) * lo, (1.0 - STRENGTH_MARGIN) * hi
    mgl = body.mass * tlm.G * (body.lengths[0] + body.lengths[1])
    strong = np.concatenate([(hi - dyn.tau) / mgl, (dyn.tau - lo) / mgl], axis=-1)
    # postures within the normal passive range of motion (PASSIVE_LIMIT per leg)
    per_leg = np.abs(pm.elastic_moments(th)) / pm.LEGS
    out = PointTerms(dyn.tau_total, _eq4(reach, dyn, weights), feas, strong, (PASSIVE_LIMIT - per_leg) / PASSIVE_LIMIT)
    if weights.accel > 0.0 or weights.static or weights.momentum:
        c, _, ca = tlm.com_state(body, th, dth, ddth)
        seat = dyn.seat[..., 1] / (body.mass * tlm.G)
        if weights.accel > 0.0:
            out.com_acc = ca
        if weights.static:
            # relaxed (+10) where the seat still carries the body: a smooth switch
            loaded = np.clip(seat / QS_UNLOADED, 0.0, 1.0)
            g = np.minimum(c[..., 0] - (body.heel + QS_BOS_MARGIN), (body.mtp - QS_BOS_MARGIN) - c[..., 0]) / 0.05
            out.static = g + 10.0 * loaded
        if weights.momentum:
            # relaxed (+10) once the seat carries less than MT_SEAT_LOAD
            carried = np.clip(seat / MT_SEAT_LOAD, 0.0, 1.0)
            out.momentum = (body.heel - MT_MARGIN - c[..., 0]) / 0.05 + 10.0 * (1.0 - carried)
    return out


def constraint_rows(pt: PointTerms, n_grid: int) -> Array:
    """The hard constraints (B, m) from point terms (or from their derivatives: a linear selection).

    Foot, workspace, strength and range of motion on the grid and at standing (sitting is fixed),
    the strategy constraints on the grid.
    """
    idx = np.r_[0:n_grid, n_grid + 1]
    b = pt.net.shape[0]
    cons = [pt.feasible[:, idx].reshape(b, -1), pt.strong[:, idx, :3].reshape(b, -1),
            pt.strong[:, idx, 3:].reshape(b, -1), pt.passive[:, idx].reshape(b, -1)]
    cons += [a[:, :n_grid] for a in (pt.static, pt.momentum) if a is not None]
    return np.concatenate(cons, axis=1)


def sample_weights(n_grid: int) -> tuple[Array, Array]:
    """Integration weights: of the grid alone (n_grid,) and of grid, sitting and standing (n_grid + 2,)."""
    _, wq = quadrature_grid(n_grid)
    return wq, np.concatenate([wq, [mot.T_SIT_END, mot.WINDOW - mot.T_STAND_START]])


def terms_from_points(body: tlm.ThreeLinkBody, pt: PointTerms, weights: CostWeights, n_grid: int,
                      errors_only: bool = False) -> CostTerms:
    """Eqs. 4-6, the torque-rate and strategy terms and the constraints from the point terms."""
    tq, _ = quadrature_grid(n_grid)
    wq, wall = sample_weights(n_grid)
    net = pt.net
    b = net.shape[0]
    torque = np.sum(wall * np.sum(net**2, axis=-1), axis=-1)
    error = np.sum(wall * pt.eq4, axis=-1)
    rate = np.zeros(b)
    strategy = np.zeros(b)
    if not errors_only and weights.torque_rate > 0.0:
        h = tq[1] - tq[0]
        rate = weights.torque_rate * np.sum(np.diff(net[:, :n_grid], axis=1) ** 2, axis=(1, 2)) / h
    if pt.com_acc is not None and not errors_only:
        strategy = weights.accel * body.mass**2 * np.sum(wq * np.sum(pt.com_acc[:, :n_grid] ** 2, axis=-1), axis=-1)
    return CostTerms(torque, error, rate, strategy, constraint_rows(pt, n_grid))


def cost_terms(
    body: tlm.ThreeLinkBody, layout: PathLayout, p: Array, weights: CostWeights, n_grid: int = 121,
    errors_only: bool = False,
) -> CostTerms:
    """Eqs. 4-6, the torque-rate and strategy terms and the constraints for a batch ``p`` (B, size).

    The integrals run over the 5 s window: quiet sitting on ``[0, 0.5]`` and standing on
    ``[4.5, 5]`` are static postures (their integrand times 0.5 s), the motion component on
    ``[0.5, 4.5]`` uses the trapezoidal rule on ``n_grid`` fixed times; the torque rate is the
    first difference on that grid. ``errors_only`` skips the rate and strategy terms (the
    feasible-start phase minimises the violations alone).
    """
    xa, dxa, ddxa = control_samples(layout, p, n_grid)
    pt = point_terms(body, layout.seat_height, weights, xa, dxa, ddxa)
    return terms_from_points(body, pt, weights, n_grid, errors_only)
