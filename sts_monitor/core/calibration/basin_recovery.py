"""How close a fitted Stability Basin is to the true one: support functions and sampled containment.

Both basins are per-step zonotope arrays (:class:`~sts_monitor.core.basin.stability_basin.StabilityBasin`).

* Support error (:func:`support_errors`): per step ``k`` and direction ``d``,
  ``e = (h_fit(d) - h_true(d)) / (h_true(d) + h_true(-d))`` -- the outward (``e > 0``) or inward
  (``e < 0``) offset of the fitted set's supporting plane, as a share of the true set's width in
  that direction. Directions are uniform on the unit sphere of coordinates scaled by the true
  set's half-widths at that step (its interval hull), so that ``r_x`` and ``w_y``, which differ
  by orders of magnitude, weigh alike.
* Containment (:func:`containment`): points drawn uniformly from set ``k`` of one basin (rejection
  from the bounding box of its principal axes) and the share of them inside set ``k`` of the
  other, with exact gauges (eq. 2.16 where the cheap bounds do not decide).

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, eqs. (2.15)-(2.16).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.basin.stability_basin import StabilityBasin

FloatArray = NDArray[np.float64]


def unit_directions(n: int, rng: np.random.Generator, dim: int = 4) -> FloatArray:
    """``n`` directions uniform on the unit sphere of R^dim."""
    d = rng.standard_normal((n, dim))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


class SupportReference:
    """The true basin's side of :func:`support_errors`, computed once for many fitted basins.

    ``directions (D, 4)`` are unit vectors in half-width-scaled coordinates; at step ``k`` the
    physical direction is ``diag(1 / r_k) d`` with ``r_k`` the true set's interval-hull radius.
    """

    def __init__(self, true: StabilityBasin, directions: FloatArray) -> None:
        radius = np.abs(true.generators).sum(axis=2)  # (S, 4)
        radius = np.where(radius > 0, radius, 1.0)
        self.n_sets = true.n_sets
        self.dirs = np.ascontiguousarray(directions[None, :, :] / radius[:, None, :])  # (S, D, 4)
        self.center_t = np.einsum("sdi,si->sd", self.dirs, true.centers)
        self.spread_t = _spread(self.dirs, true.generators)

    def errors(self, fitted: StabilityBasin) -> FloatArray:
        """Support errors ``(S, D)`` of ``fitted`` (see the module docstring)."""
        if fitted.n_sets != self.n_sets:
            raise ValueError(f"basins have {self.n_sets} and {fitted.n_sets} sets")
        shift = np.einsum("sdi,si->sd", self.dirs, fitted.centers) - self.center_t
        return (shift + _spread(self.dirs, fitted.generators) - self.spread_t) / (2.0 * self.spread_t)


def _spread(dirs: FloatArray, generators: FloatArray) -> FloatArray:
    """``sum_i |d . g_i|`` per step and direction, by batched matrix products in chunks of steps."""
    out = np.empty(dirs.shape[:2])
    for a in range(0, dirs.shape[0], 20):
        out[a:a + 20] = np.abs(np.matmul(dirs[a:a + 20], generators[a:a + 20])).sum(axis=2)
    return out


def support_errors(true: StabilityBasin, fitted: StabilityBasin, directions: FloatArray) -> FloatArray:
    """Support errors ``(S, D)`` of ``fitted`` against ``true`` (see the module docstring)."""
    return SupportReference(true, directions).errors(fitted)


@dataclass(frozen=True)
class MembershipBounds:
    """Cheap two-sided gauge bounds of one zonotope, exact where they do not decide.

    With ``G_in`` the ``n_keep`` largest generators, each with the remaining generators most
    parallel to it added (turned to point the same way), the zonotope ``c + G_in [-1, 1]`` lies
    inside ``Z`` (a common coefficient for a group is one choice of coefficients). For every facet normal ``n`` of that inner zonotope,
    ``|n.(x - c)| / h_Z(n)`` is a lower bound of the gauge of ``x`` in ``Z`` (the slab of ``n``
    through ``Z``'s support contains ``Z``) and the maximum over the facets of
    ``|n.(x - c)| / h_in(n)`` is the inner zonotope's exact gauge, an upper bound. Points the two
    bounds do not decide get the linear program of eq. (2.16).
    """

    center: FloatArray
    generators: FloatArray
    normals_full: FloatArray  # (F, 4) normals / h_Z(n)
    normals_inner: FloatArray  # (F, 4) normals / h_in(n)

    @classmethod
    def of(cls, center: FloatArray, generators: FloatArray, n_keep: int = 36) -> "MembershipBounds":
        from sts_monitor.core.basin.zonotope_halfspace import triple_normals

        G = generators[:, np.abs(generators).sum(axis=0) > 0]
        if G.shape[1] <= n_keep + 4:
            g_in = G
        else:
            order = np.argsort(-np.linalg.norm(G, axis=0))
            keep, rest = G[:, order[:n_keep]], G[:, order[n_keep:]]
            unit = keep / np.linalg.norm(keep, axis=0)
            cos = unit.T @ (rest / np.linalg.norm(rest, axis=0))  # (n_keep, r)
            near = np.argmax(np.abs(cos), axis=0)
            sign = np.sign(cos[near, np.arange(rest.shape[1])])
            g_in = keep.copy()
            np.add.at(g_in.T, near, (rest * sign).T)
        n = triple_normals(g_in)
        norms = np.linalg.norm(n, axis=1)
        n = n[norms > 1e-12 * norms.max()]
        h_full = np.abs(n @ G).sum(axis=1)
        h_in = np.abs(n @ g_in).sum(axis=1)
        return cls(center, G, n / h_full[:, None], n / h_in[:, None])

    def bounds(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Lower and upper gauge bounds of ``points (m, 4)`` from the facet normals."""
        y = points - self.center
        return np.abs(y @ self.normals_full.T).max(axis=1), np.abs(y @ self.normals_inner.T).max(axis=1)

    def inside_estimate(self, points: FloatArray, rng: np.random.Generator, max_lp: int = 12
                        ) -> tuple[NDArray[np.bool_], NDArray[np.bool_], FloatArray]:
        """Membership of ``points``: decided by the bounds, else by the LP on a random subsample.

        Returns ``(inside, known, weight)``: ``known`` marks points decided exactly (bounds or
        LP); an undecided point outside the subsample is ``known`` False, and every LP-decided
        point carries the weight ``n_undecided / n_lp`` so that weighted shares are unbiased.
        """
        from sts_monitor.core.calibration.leave_one_out import _lp

        lo, up = self.bounds(points)
        inside = up <= 1.0
        known = (up <= 1.0) | (lo > 1.0)
        weight = np.ones(points.shape[0])
        und = np.flatnonzero(~known)
        if und.size:
            pick = rng.choice(und, size=min(max_lp, und.size), replace=False)
            for i in pick:
                inside[i] = _lp(self.center, self.generators, points[i]) <= 1.0
            known[pick] = True
            weight[pick] = und.size / pick.size
        return inside, known, weight


def sample_uniform(bounds: MembershipBounds, n: int, rng: np.random.Generator, max_lp: int = 12
                   ) -> tuple[FloatArray, FloatArray]:
    """About ``n`` points uniform in the zonotope of ``bounds``, with importance weights.

    Candidates are uniform in the zonotope's bounding box along the principal axes of ``G G'``;
    those the bounds put inside are kept with weight 1; of the undecided, a random subsample of
    at most ``max_lp`` is decided by the LP and the inside ones are kept with weight
    ``n_undecided / n_subsample`` (a weighted sample of the uniform distribution).
    Returns ``(points (m, 4), weights (m,))``.
    """
    G = bounds.generators
    _, axes = np.linalg.eigh(G @ G.T)
    half = np.abs(axes.T @ G).sum(axis=1)  # support of the zonotope along each principal axis
    batch = max(20 * n, 512)
    cand = bounds.center + (rng.uniform(-1.0, 1.0, (batch, 4)) * half) @ axes.T
    inside, known, weight = bounds.inside_estimate(cand, rng, max_lp)
    keep = inside & known
    pts, w = cand[keep], weight[keep]
    scale = n / max(float(w.sum()), 1e-12)
    if scale < 1.0:  # thin out to about n points, keeping the weights' proportions
        sel = rng.uniform(size=pts.shape[0]) < scale
        pts, w = pts[sel], w[sel]
    return pts, w


@dataclass(frozen=True)
class Containment:
    """Weighted shares of points sampled uniformly in one basin's sets that lie in the other's."""

    true_in_fit: float
    fit_in_true: float
    n_points: int
    n_steps: int


def containment(true: StabilityBasin, fitted: StabilityBasin, steps: NDArray[np.intp], n_points: int,
                rng: np.random.Generator, max_lp: int = 12) -> Containment:
    """Two-way sampled containment at the given steps (about ``n_points`` per step and direction).

    Exact where the facet bounds decide; the undecided points (a shell near the boundary) are
    decided by the LP of eq. (2.16) on random subsamples of at most ``max_lp`` per step and
    direction, with importance weights, so the shares are unbiased estimates.
    """
    num = {"tf": 0.0, "ft": 0.0}
    den = {"tf": 0.0, "ft": 0.0}
    count = 0
    for k in steps:
        mt = MembershipBounds.of(true.centers[k], true.generators[k])
        mf = MembershipBounds.of(fitted.centers[k], fitted.generators[k])
        for key, a, b in (("tf", mt, mf), ("ft", mf, mt)):
            pts, w = sample_uniform(a, n_points, rng, max_lp)
            if pts.shape[0] == 0:
                continue
            inside, known, w2 = b.inside_estimate(pts, rng, max_lp)
            ww = w * w2 * known
            num[key] += float((ww * inside).sum())
            den[key] += float(ww.sum())
            count += pts.shape[0] if key == "tf" else 0
    return Containment(true_in_fit=num["tf"] / max(den["tf"], 1e-300), fit_in_true=num["ft"] / max(den["ft"], 1e-300),
                       n_points=count, n_steps=int(len(steps)))
