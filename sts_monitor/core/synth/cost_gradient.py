"""Gradients of the sit-to-stand cost and constraints by the chain rule through the samples.

The cost and constraints of :mod:`motion_cost` are sums and selections of *point terms*
(:class:`motion_cost.PointTerms`), each a function of one sample's controls ``z = (x, dx/dt,
d2x/dt2)`` (9 numbers: hip X, hip Y, HAT angle and their rates) and of nothing else. So

    d(point term at t) / dp = sum_q  d(point term) / d z_q (t)  *  d z_q(t) / dp,

where ``dz/dp`` comes from the Bézier paths alone (eqs. 1-3) and ``d(point term)/dz`` from central differences
of the three-link model at every sample. A forward difference in all ``P``
parameters at once (:func:`batched_forward_difference`, the previous method) evaluates the model
``P`` times at every sample; here 18 times (a central difference in each control), whatever the degree of the paths
(``P`` = 22 at degree 6, 70 at degree 14). The integrals (eq. 5, the torque rate, the QS CoM
acceleration, eq. 4) are then differentiated exactly from the point derivatives.

Both are finite differences (the paths' forward, the model's central), so their gradients agree to
a few parts in 1e5 of the largest entry; where a sample sits on a kink of the model (seat contact,
a clipped switch) the two one-sided slopes may differ, as any forward difference's do.

References
----------
Norman-Gerum V., McPhee J. J. Biomech. Eng., eqs. 1-6 and 8-11 (the quantities differentiated).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.synth import motion_cost as mc
from sts_monitor.core.synth import three_link_model as tlm

Array = NDArray[np.float64]

#: Forward-difference step in the free parameters (absolute; the paths' derivatives).
H = 1e-6
#: Central-difference step in each sample's controls, relative to ``1 + |z|``: central, because near
#: standing the hip-X and hip-Y terms nearly cancel (the standing posture keeps the knee angle as
#: the standing hip X moves), which a one-sided difference's O(h) error does not survive.
POINT_STEP = 1e-5


@dataclass
class CostGradient:
    """The terms at ``p`` and their derivatives: ``d_objective`` (P,) of the objective (eq. 5 + rate +
    strategy, unscaled), ``d_violation`` (P,) of the squared violations, ``d_constraints`` (m, P)."""

    terms: mc.CostTerms
    d_objective: Array
    d_violation: Array
    d_constraints: Array


def _point_jacobian(body: tlm.ThreeLinkBody, seat_height: float, weights: mc.CostWeights, z: Array,
                    base: mc.PointTerms) -> dict[str, Array]:
    """Central differences of every point term in the nine controls of each sample: name -> (9, K, ...)."""
    k = z.shape[0]
    step = POINT_STEP * (1.0 + np.abs(z))  # (K, 9)
    zz = np.broadcast_to(z, (18, k, 9)).copy()
    zz[np.arange(9), :, np.arange(9)] += step.T
    zz[9 + np.arange(9), :, np.arange(9)] -= step.T
    pert = mc.point_terms(body, seat_height, weights, zz[..., :3], zz[..., 3:6], zz[..., 6:])
    out: dict[str, Array] = {}
    for name, value in pert.fields().items():
        d = value[:9] - value[9:]
        out[name] = d / (2.0 * step.T.reshape((9, k) + (1,) * (d.ndim - 2)))
    return out


def cost_gradient(body: tlm.ThreeLinkBody, layout: mc.PathLayout, p: Array, weights: mc.CostWeights,
                  n_grid: int = 121, errors_only: bool = False) -> CostGradient | None:
    """Terms and gradients at one parameter vector ``p`` (size,), or ``None`` where any value or
    derivative is not finite (the caller then differentiates the batch, which handles those)."""
    p = np.asarray(p, dtype=float)
    size = p.size
    xa, dxa, ddxa = mc.control_samples(layout, np.vstack([p, p + H * np.eye(size)]), n_grid)
    z_all = np.concatenate([xa, dxa, ddxa], axis=-1)  # (1 + P, K, 9)
    z = z_all[0]
    jz = (z_all[1:] - z) / H  # (P, K, 9): d controls / d p
    base = mc.point_terms(body, layout.seat_height, weights, xa[:1], dxa[:1], ddxa[:1])
    terms = mc.terms_from_points(body, base, weights, n_grid, errors_only)
    dpt = _point_jacobian(body, layout.seat_height, weights, z, base)
    # (9, K, r) x (P, K, 9) -> (P, K, r) for all point terms in one batched product over the samples
    k = z.shape[0]
    flat = np.concatenate([d.reshape(9, k, -1) for d in dpt.values()], axis=-1)  # (9, K, R)
    prod = np.matmul(jz.transpose(1, 0, 2), flat.transpose(1, 0, 2)).transpose(1, 0, 2)  # (P, K, R)
    chained: dict[str, Array] = {}
    at = 0
    for name, d in dpt.items():
        r = int(np.prod(d.shape[2:], dtype=int))
        chained[name] = prod[..., at:at + r].reshape((size, k) + d.shape[2:])
        at += r
    values = [terms.torque, terms.error, terms.rate, terms.strategy, terms.constraints]
    if not all(np.all(np.isfinite(v)) for v in values) or not all(np.all(np.isfinite(v)) for v in chained.values()):
        return None
    tq, _ = mc.quadrature_grid(n_grid)
    wq, wall = mc.sample_weights(n_grid)
    net, dnet = base.net[0], chained["net"]
    d_obj = 2.0 * np.einsum("k,kj,pkj->p", wall, net, dnet)
    if not errors_only and weights.torque_rate > 0.0:
        dd = np.diff(net[:n_grid], axis=0)
        d_obj += weights.torque_rate * 2.0 * np.einsum("kj,pkj->p", dd, np.diff(dnet[:, :n_grid], axis=1)) / (tq[1] - tq[0])
    if base.com_acc is not None and not errors_only:
        ca = base.com_acc[0, :n_grid]
        d_obj += weights.accel * body.mass**2 * 2.0 * np.einsum("k,kj,pkj->p", wq, ca, chained["com_acc"][:, :n_grid])
    point_derivatives = mc.PointTerms(**chained)
    d_cons = mc.constraint_rows(point_derivatives, n_grid)  # (P, m)
    d_viol = 2.0 * d_cons @ np.minimum(terms.constraints[0], 0.0)
    return CostGradient(terms, d_obj, d_viol, d_cons.T)


def batched_forward_difference(body: tlm.ThreeLinkBody, layout: mc.PathLayout, p: Array, weights: mc.CostWeights,
                               n_grid: int = 121, errors_only: bool = False) -> tuple[mc.CostTerms, mc.CostTerms]:
    """The terms at ``p`` and at the ``P`` perturbations ``p + H e_i`` (one batch): the previous method."""
    base = mc.cost_terms(body, layout, p[None], weights, n_grid, errors_only=errors_only)
    return base, mc.cost_terms(body, layout, p + H * np.eye(p.size), weights, n_grid, errors_only=errors_only)
