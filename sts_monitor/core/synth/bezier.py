"""Bézier curves in the time domain: evaluation, derivatives and degree elevation.

A path is a planar Bézier curve whose control points are ``(time, value)`` pairs (eqs. 1-2 of
Norman-Gerum & McPhee); with control-point times in increasing order (eq. 3) its time component
is monotone, so the value is a function of time. Degree elevation (eq. 7) adds a control point
without changing the curve. Functions broadcast over leading batch dimensions.

References
----------
Norman-Gerum V., McPhee J. Constrained dynamic optimization of sit-to-stand motion driven by
Bezier curves. J. Biomech. Eng., eqs. 1-3 and 7.
"""

from __future__ import annotations

from functools import lru_cache
from math import comb

import numpy as np
from numpy.typing import NDArray

from sts_monitor.errors import StsMonitorError

Array = NDArray[np.float64]


class BezierError(StsMonitorError):
    """Control points of the wrong shape or out of time order."""


def _powers(x: Array, n: int) -> Array:
    """``x**k`` for ``k = 0..n`` along a new last axis, by cumulative products."""
    out = np.empty(x.shape + (n + 1,))
    out[..., 0] = 1.0
    if n > 0:
        out[..., 1:] = x[..., None]
        np.cumprod(out[..., 1:], axis=-1, out=out[..., 1:])
    return out


def bernstein(n: int, u: Array) -> Array:
    """Bernstein basis of degree ``n`` at parameters ``u``: shape ``u.shape + (n + 1,)`` (eq. 1)."""
    u = np.asarray(u, dtype=float)
    coef = np.array([comb(n, k) for k in range(n + 1)], dtype=float)
    return coef * _powers(u, n) * _powers(1.0 - u, n)[..., ::-1]


def evaluate(ctrl: Array, u: Array) -> Array:
    """Evaluate Bézier curves with control values ``ctrl`` (..., n+1) at ``u`` (..., K).

    ``u`` broadcasts against the batch dimensions of ``ctrl``; the result has shape (..., K).
    """
    ctrl = np.asarray(ctrl, dtype=float)
    n = ctrl.shape[-1] - 1
    if n < 0:
        raise BezierError("a Bézier curve needs at least one control point")
    return np.einsum("...kj,...j->...k", bernstein(n, u), ctrl)


@lru_cache(maxsize=64)
def power_matrix(n: int) -> Array:
    """The basis transformation ``M_B`` of eq. 2 for degree ``n``: ``p(u) = U M_B P`` with
    ``U = [1, u, ..., u^n]``; row ``k`` gives the coefficient of ``u^k`` from each control point:
    ``C(n, j) C(n - j, k - j) (-1)^(k - j)`` for ``j <= k``."""
    m = np.zeros((n + 1, n + 1))
    for k in range(n + 1):
        for j in range(k + 1):
            m[k, j] = comb(n, j) * comb(n - j, k - j) * (-1.0) ** (k - j)
    m.setflags(write=False)
    return m


def _horner(coef: Array, u: Array) -> Array:
    """Polynomials with power coefficients ``coef`` (B, n+1) at ``u`` (B, K)."""
    out = np.repeat(coef[:, -1:], u.shape[1], axis=1)
    for k in range(coef.shape[1] - 2, -1, -1):
        out *= u
        out += coef[:, k : k + 1]
    return out


def _poly_derivative(coef: Array) -> Array:
    n = coef.shape[1] - 1
    if n == 0:
        return np.zeros_like(coef)
    return coef[:, 1:] * np.arange(1, n + 1)


def derivative_points(ctrl: Array) -> Array:
    """Control values of the derivative curve d/du (degree n-1): ``n (p_{i+1} - p_i)``."""
    ctrl = np.asarray(ctrl, dtype=float)
    n = ctrl.shape[-1] - 1
    if n == 0:
        return np.zeros_like(ctrl)
    return n * np.diff(ctrl, axis=-1)


def elevate(ctrl: Array) -> Array:
    """Raise the degree by one without changing the curve (eq. 7).

    ``p'_i = i/(n+1) p_{i-1} + (1 - i/(n+1)) p_i`` for ``i = 0..n+1``.
    """
    ctrl = np.asarray(ctrl, dtype=float)
    n = ctrl.shape[-1] - 1
    i = np.arange(n + 2) / (n + 1)
    pad = np.zeros(ctrl.shape[:-1] + (1,))
    prev = np.concatenate([pad, ctrl], axis=-1)
    cur = np.concatenate([ctrl, pad], axis=-1)
    return i * prev + (1.0 - i) * cur


def check_time_order(times: Array, name: str = "times") -> None:
    """Raise :class:`BezierError` unless control-point times strictly increase (eq. 3)."""
    times = np.asarray(times, dtype=float)
    if times.shape[-1] < 2 or np.any(np.diff(times, axis=-1) <= 0.0):
        raise BezierError(f"{name} must strictly increase along the last axis (eq. 3), got {times!r}")


def evaluate_time_path(
    times: Array, values: Array, t: Array, n_grid: int = 256
) -> tuple[Array, Array, Array]:
    """Value and its first two time derivatives of time-domain Bézier paths at times ``t``.

    Parameters
    ----------
    times, values : array (..., n+1)
        Control points ``(time, value)`` of the motion component; times strictly increasing.
        Before the first control time the path holds the first value, after the last one it
        holds the last value (the sitting and standing components, each two equal points).
    t : array (K,) or (B, K)
        Query times [s], shared or one row per path of the (flattened) batch.
    n_grid : int
        Parameter samples used to invert ``time(u)`` before one Newton refinement.

    Returns
    -------
    v, dv, ddv : array (..., K)

    Notes
    -----
    The curves are evaluated in the power basis of eq. 2 (``U M_B P``) by Horner's rule, which is
    the same polynomial as eq. 1 and an order of magnitude cheaper than forming the Bernstein basis
    for every batch member and query time.
    """
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    t = np.asarray(t, dtype=float)
    batch = np.broadcast_shapes(times.shape[:-1], values.shape[:-1])
    n = times.shape[-1] - 1
    times = np.broadcast_to(times, batch + (n + 1,)).reshape(-1, n + 1)
    values = np.broadcast_to(values, batch + (n + 1,)).reshape(-1, n + 1)
    nb = times.shape[0]
    t2 = np.broadcast_to(t, (nb, t.shape[-1])) if t.ndim == 1 else t.reshape(nb, -1)
    mb = power_matrix(n)
    ct = times @ mb.T  # power coefficients of time(u), (nb, n+1)
    cv = values @ mb.T
    ug = np.broadcast_to(np.linspace(0.0, 1.0, n_grid), (nb, n_grid))
    tg = _horner(ct, ug)
    # batched inversion of the monotone time(u) by searchsorted on offset rows
    span = (tg[:, -1] - tg[:, 0]).max() + abs(t).max() + 10.0
    off = np.arange(nb)[:, None] * span * 2.0
    flat = (tg + off).ravel()
    tq = np.clip(t2, tg[:, :1], tg[:, -1:])
    idx = np.searchsorted(flat, (tq + off).ravel()).reshape(nb, -1) - np.arange(nb)[:, None] * n_grid
    idx = np.clip(idx, 1, n_grid - 1)
    t0 = np.take_along_axis(tg, idx - 1, axis=1)
    t1 = np.take_along_axis(tg, idx, axis=1)
    frac = np.where(t1 > t0, (tq - t0) / np.where(t1 > t0, t1 - t0, 1.0), 0.0)
    u = (idx - 1 + frac) / (n_grid - 1)
    dct = _poly_derivative(ct)
    ddct = _poly_derivative(dct)
    # Newton refinement of time(u) = t
    u = np.clip(u - (_horner(ct, u) - tq) / np.maximum(_horner(dct, u), 1e-12), 0.0, 1.0)
    dcv = _poly_derivative(cv)
    v = _horner(cv, u)
    vu = _horner(dcv, u)
    vuu = _horner(_poly_derivative(dcv), u) if n >= 2 else np.zeros_like(u)
    tu = np.maximum(_horner(dct, u), 1e-12)
    tuu = _horner(ddct, u) if n >= 2 else np.zeros_like(u)
    dv = vu / tu
    ddv = (vuu * tu - vu * tuu) / tu**3
    outside = (t2 < tg[:, :1]) | (t2 > tg[:, -1:])
    dv = np.where(outside, 0.0, dv)
    ddv = np.where(outside, 0.0, ddv)
    shape = batch + (t.shape[-1],)
    return v.reshape(shape), dv.reshape(shape), ddv.reshape(shape)
