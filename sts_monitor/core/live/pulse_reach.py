"""Perturbation-aware prediction: can the state still end the cable pull inside the Stability Basin?

During a pull the monitor knows more than the basin check uses: the rig's force is measured and
its shape is fixed by the protocol (a raised-cosine rise to the peak in 0.10 s and the fall back to
the baseline by 0.25 s, Holmes 2020 Appendix A; :mod:`sts_monitor.core.rig.cable_pull`). So the
judged state can be propagated through the rest of the pulse with the TIPM (eq. 2.3), the
subject's Input Bounds controller (Definition 2.2: any input in ``[K x + b_lb, K x + b_ub]``) and
the cable force as a known input, giving the *forward reachable set* at the pulse's end: the
states the subject can be in when the pull is over. If that set does not meet the Stability Basin
there, no admissible input lets the subject finish the rise with the strategy (Definition 2.3: the
basin is the set of states from which an admissible trajectory reaches the target set): a failure
is predicted while the pull is still going on.

Dynamics in normalised time ``t = tau / T`` (held constant over a basin step, as in the backward
reachability of :mod:`sts_monitor.core.basin.reachability`; the controller of knot ``j+1`` drives
step ``j``)::

    dx/dt = M x + w + W beta + e F,   |beta|_inf <= 1,   e = [0, T^2/m, 0, 0]

with ``M = A0 + B K``, ``w = B (b_lb + b_ub)/2 + [0, 0, 0, -g]``, ``W = B (b_ub - b_lb)/2``
(:meth:`InputBoundsController.closed_loop`) and ``F`` the net horizontal cable force [N]
(anterior positive). ``u_x = m T^2 a_x`` (:mod:`sts_monitor.core.basin.tipm`), so a force ``F``
adds ``T^2 F`` to ``u_x`` and ``T^2 F / m`` to ``d(T v_x)/dt``. A step maps
``x -> Phi_j x + Gamma_j (w_{j+1} + e F_j) + Gamma_j W_{j+1} beta_j`` (``Phi = e^{M h}``,
``Gamma = int_0^h e^{M s} ds``, input and force held over the step, ``F_j`` the forecast at the
step's midpoint). From a state ``x`` at knot ``k`` the reachable set at the end knot ``n`` is the
zonotope with centre ``y = P_k x + sum_{j>=k} P_{j+1} Gamma_j (w_{j+1} + e F_j)`` and generators
``P_{j+1} Gamma_j W_{j+1}`` (``P_j = Phi_{n-1} ... Phi_j``; Althoff 2010 §3.2). ``beta`` held
constant per step makes this the reachable set of piecewise-constant inputs (an inner
approximation of the set under every measurable input, exact as the step shrinks).

Test. The live basin's set at the end is ``{z : |N (z - c)|_inf <= d}`` (scaled facet normals,
:class:`~sts_monitor.core.basin.stability_basin.LiveBasin`; ``d`` the online dilation of that set,
1 without). For the zonotope ``Y = y + G [-1, 1]^p``, ``min_{z in Y} max_i |n_i (z - c)| >=
max_i max(0, |n_i (y - c)| - |n_i G|_1)``: a *lower bound* of the gauge of every reachable state.
When it exceeds ``d`` the whole set lies outside (a certain exit, under the model); the *reach
margin* is ``1 -`` that bound over ``d`` (negative: no admissible input ends the pull inside). The
bound needs only ``|n_i G|_1``, precomputed once per pull; a sample then costs one 4x4 and one
(facets x 4) product.

The state of a sample at %STS ``t`` is propagated from the nearest knot (``round(t S)``): at most
half a step (``0.0025 T``, ~5 ms) of the propagation is misplaced.

Force forecast (:class:`PulseForecast`). Without the rig's command: until the measured force has
peaked, the pull is assumed to hold at the largest measured excess as its peak until the
protocol's rise time has passed since its onset (the least force it can still reach: the forecast
never invents a pull), then to fall along the raised cosine; once the measured force falls, the
rest of the fall from the measured peak. With the rig's PerturbationCommand (peak, rise and
duration known before the pull), the whole raised-cosine pulse is known from its onset, the onset
itself back-dated from the threshold crossing.

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, eq. (2.3), Definitions 2.2-2.3,
§2.4.2, Appendix A.
Althoff M. (2010), PhD thesis, TU Munich, §3.2 (reachable sets of linear systems with inputs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from sts_monitor.core.basin.controllers import InputBoundsController
from sts_monitor.core.basin.stability_basin import LiveBasin
from sts_monitor.core.basin.tipm import N_STEPS
from sts_monitor.core.rig.cable_pull import PULSE_S, RISE_S

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class StepMaps:
    """Per step ``j`` (0..S-1) of the closed loop: ``Phi_j``, ``Gamma_j``, drift ``w_{j+1}`` and
    input-set generators ``W_{j+1}`` (module docstring)."""

    phi: FloatArray    # (S, 4, 4)
    gamma: FloatArray  # (S, 4, 4)
    w: FloatArray      # (S, 4)
    W: FloatArray      # (S, 4, 2)
    mass: float

    @classmethod
    def from_controller(cls, ctrl: InputBoundsController, h: float = 1.0 / N_STEPS) -> StepMaps:
        """Exact ``e^{Mh}`` and ``int_0^h e^{Ms} ds`` of every step, from one augmented exponential
        ``exp([[M h, I h], [0, 0]]) = [[e^{Mh}, Gamma], [0, I]]``."""
        loop = ctrl.closed_loop()
        M = loop.M[1:]
        S = M.shape[0]
        aug = np.zeros((S, 8, 8))
        aug[:, :4, :4] = M * h
        aug[:, :4, 4:] = np.eye(4)[None] * h
        ex = np.stack([expm(a) for a in aug])
        return cls(ex[:, :4, :4].copy(), ex[:, :4, 4:].copy(), np.asarray(loop.w[1:], dtype=float).copy(),
                   np.asarray(loop.W[1:], dtype=float).copy(), float(ctrl.mass))


def _fall_shape(s: FloatArray, fall_s: float) -> FloatArray:
    """Raised-cosine fall from 1 at ``s = 0`` to 0 at ``s = fall_s`` (0 after, 1 before)."""
    shape = 0.5 + 0.5 * np.cos(np.pi * np.clip(s / fall_s, 0.0, 1.0))
    return np.where(s > fall_s, 0.0, shape)


class PulseForecast:
    """Net cable force excess over a pull: measured so far, then the protocol's shape (module docstring).

    Parameters
    ----------
    onset_ns : int
        Where the measured excess crossed the pull threshold.
    baseline : float
        Net force before the pull [N] (the excess is relative to it).
    rise_s, duration_s : float
        Rise time and total duration of the pulse [s] (Holmes 2020 Appendix A: 0.10, 0.25).
    commanded_peak : float or None
        Signed peak excess [N] of the rig's command when it is known; then the whole pulse is
        known from the onset, back-dated from the threshold crossing by ``threshold``.
    threshold : float
        The excess [N] whose crossing marked the onset (used only with ``commanded_peak``).
    """

    def __init__(self, onset_ns: int, baseline: float, rise_s: float = RISE_S, duration_s: float = PULSE_S,
                 commanded_peak: float | None = None, threshold: float = 10.0) -> None:
        if not (0.0 < rise_s < duration_s):
            raise ValueError(f"need 0 < rise ({rise_s}) < duration ({duration_s})")
        self.baseline = float(baseline)
        self.rise_s = float(rise_s)
        self.duration_s = float(duration_s)
        self.commanded = commanded_peak is not None and math.isfinite(commanded_peak) and commanded_peak != 0.0
        self.peak = float(commanded_peak) if self.commanded and commanded_peak is not None else 0.0
        self.onset_ns = int(onset_ns)
        if self.commanded and abs(threshold) < abs(self.peak):
            # 0.5 - 0.5 cos(pi s / rise) = threshold / |peak|  ->  s
            s_thr = self.rise_s / math.pi * math.acos(1.0 - 2.0 * abs(threshold) / abs(self.peak))
            self.onset_ns -= int(round(s_thr * 1e9))
        self.peak_ns = self.onset_ns + (int(round(self.rise_s * 1e9)) if self.commanded else 0)
        self.falling = False

    @property
    def end_ns(self) -> int:
        """End of the pulse by the protocol's duration (from the measured peak once it falls)."""
        if self.falling and not self.commanded:
            return self.peak_ns + int(round((self.duration_s - self.rise_s) * 1e9))
        return self.onset_ns + int(round(self.duration_s * 1e9))

    def add(self, stamp_ns: int, force: float) -> None:
        """One measured net force sample [N] (ignored with a known command)."""
        if self.commanded:
            return
        ex = float(force) - self.baseline
        if not math.isfinite(ex):
            return
        if abs(ex) > abs(self.peak):
            self.peak, self.peak_ns = ex, int(stamp_ns)
        elif abs(ex) < 0.95 * abs(self.peak) and (stamp_ns - self.onset_ns) * 1e-9 > 0.3 * self.rise_s:
            self.falling = True

    def excess(self, t_ns: FloatArray) -> FloatArray:
        """Forecast excess force [N] at stamps ``t_ns`` [ns]."""
        t = np.asarray(t_ns, dtype=float)
        fall = self.duration_s - self.rise_s
        if self.commanded:
            s = (t - self.onset_ns) * 1e-9
            up = 0.5 - 0.5 * np.cos(np.pi * np.clip(s / self.rise_s, 0.0, 1.0))
            shape = np.where(s < self.rise_s, up, _fall_shape(s - self.rise_s, fall))
            return self.peak * np.where((s < 0.0) | (s > self.duration_s), 0.0, shape)
        if self.falling:
            return self.peak * _fall_shape((t - self.peak_ns) * 1e-9, fall)
        peak_at = self.onset_ns + self.rise_s * 1e9
        return self.peak * _fall_shape(np.maximum(0.0, (t - peak_at) * 1e-9), fall)


class PulseTracker:
    """The signed net cable force of a rise: its running baseline, a pull's onset and its forecast.

    Fed with every cable sample the judgement may use (stamp order); a pull starts when the excess
    over the baseline (exponential average with ``baseline_tau_s`` while no pull is on) exceeds
    ``threshold_n``; :attr:`forecast` is then the pull's :class:`PulseForecast` until the monitor
    resets it (trial end). ``command`` (signed peak excess [N]) is the rig's pulse when it is known.
    """

    def __init__(self, threshold_n: float = 10.0, baseline_tau_s: float = 1.0) -> None:
        self.threshold_n = float(threshold_n)
        self.baseline_tau_s = float(baseline_tau_s)
        self.command: float | None = None
        self._base: float | None = None
        self._last_ns: int | None = None
        self.forecast: PulseForecast | None = None

    def reset(self) -> None:
        """Forget the pull (a new trial); keeps the baseline and a command not yet used."""
        self.forecast = None

    def add(self, stamp_ns: int, force: float) -> None:
        f = float(force)
        if not math.isfinite(f):
            return
        if self._base is None:
            self._base = f
        if self.forecast is not None:
            self.forecast.add(stamp_ns, f)
        elif abs(f - self._base) > self.threshold_n:
            self.forecast = PulseForecast(stamp_ns, self._base, commanded_peak=self.command, threshold=self.threshold_n)
            self.command = None  # a command is one pulse
            self.forecast.add(stamp_ns, f)
        else:
            dt = 0.0 if self._last_ns is None else max(0.0, (stamp_ns - self._last_ns) * 1e-9)
            self._base += min(1.0, dt / self.baseline_tau_s) * (f - self._base)
        self._last_ns = int(stamp_ns)


class ReachResult(NamedTuple):
    """One reach judgement: the margin (module docstring; NaN when there is nothing to judge), the
    centre of the reachable set at the pulse's end and the basin set index there."""

    margin: float
    end_state: FloatArray
    end_set: int


_NONE = ReachResult(math.nan, np.full(4, math.nan), -1)


@dataclass
class _PulsePlan:
    key: tuple[int, int, int]
    k0: int
    P: FloatArray        # (n, 4, 4): P[i] maps knot k0+i to the end knot
    drift: FloatArray    # (n, 4): sum_{j>=k} P_{j+1} Gamma_j w_{j+1}
    cable: FloatArray    # (n, 4): P_{j+1} Gamma_j e (per unit force), j = k0+i
    radius: FloatArray   # (n, F): sum_{j>=k} |N P_{j+1} Gamma_j W_{j+1}|_1
    knot_ns: FloatArray  # (n,) stamps of the step midpoints j = k0+i
    end_set: int


class PulseReach:
    """Lower bound of the basin gauge at the end of a pull over all admissible inputs (module docstring).

    Parameters
    ----------
    maps : StepMaps
        The subject's Input Bounds closed loop for the strategy.
    basin : LiveBasin
        The strategy's live basin (the sets the monitor judges with).
    """

    def __init__(self, maps: StepMaps, basin: LiveBasin) -> None:
        if maps.phi.shape[0] != basin.n_sets:
            raise ValueError(f"the controller has {maps.phi.shape[0]} steps, the basin {basin.n_sets} sets")
        self.maps = maps
        self.basin = basin
        self._plan: _PulsePlan | None = None

    def _make_plan(self, start_ns: float, T: float, end_ns: int, k0: int, key: tuple[int, int, int]) -> _PulsePlan:
        S = self.maps.phi.shape[0]
        h = 1.0 / S
        k_end = int(min(S, max(k0 + 1, math.ceil(((end_ns - start_ns) * 1e-9 / T) / h - 1e-9))))
        n = k_end - k0
        P = np.empty((n + 1, 4, 4))
        P[n] = np.eye(4)
        for i in range(n - 1, -1, -1):
            P[i] = P[i + 1] @ self.maps.phi[k0 + i]
        G = np.einsum("nij,njk->nik", P[1:], self.maps.gamma[k0:k_end])  # P_{j+1} Gamma_j
        e = np.array([0.0, T * T / self.maps.mass, 0.0, 0.0])
        drift = np.cumsum(np.einsum("nij,nj->ni", G, self.maps.w[k0:k_end])[::-1], axis=0)[::-1]
        end_set = k_end - 1  # the set whose step ends at the end knot
        N = self.basin.normals[end_set]
        gens = np.einsum("nij,njq->niq", G, self.maps.W[k0:k_end])  # (n, 4, 2)
        r = np.abs(np.einsum("fi,niq->nfq", N, gens)).sum(axis=2)     # (n, F)
        radius = np.cumsum(r[::-1], axis=0)[::-1]
        mids = start_ns + (np.arange(k0, k_end) + 0.5) * h * T * 1e9
        return _PulsePlan(key, k0, P[:n], drift, G @ e, radius, mids, end_set)

    def reset(self) -> None:
        """Forget the current pull's precomputation."""
        self._plan = None

    def judge(self, x: FloatArray, t_now: float, start_ns: float, T: float, forecast: PulseForecast,
              dilation: FloatArray | None = None, input_scale: float = 1.0) -> ReachResult:
        """Reach margin of state ``x`` (``[r_x, T v_x, r_y, T v_y]``) at %STS ``t_now`` of a rise
        that started at ``start_ns`` [ns] with duration ``T`` [s]; NaN when the pulse is over, the
        state not finite or ``t_now`` outside [0, 1). ``dilation`` (S,) the online dilation of the
        sets; ``input_scale`` widens the admissible input band about its centre (1: the fitted
        Input Bounds; a reaction to the pull may use more than the unperturbed rises showed)."""
        S = self.maps.phi.shape[0]
        if not (math.isfinite(t_now) and 0.0 <= t_now < 1.0 and math.isfinite(T) and T > 0
                and math.isfinite(start_ns) and np.all(np.isfinite(x))):
            return _NONE
        end_ns = forecast.end_ns
        if start_ns + t_now * T * 1e9 >= end_ns:
            return _NONE
        k = min(int(round(t_now * S)), S - 1)
        # start_ns is recomputed per sample from %STS and T (float rounding): the plan is kept while the
        # rise's start, T and the pulse's end agree to 1 us
        key = (int(round(start_ns * 1e-3)), int(round(T * 1e6)), int(round(end_ns * 1e-3)))
        plan = self._plan
        if plan is None or plan.key != key or k < plan.k0:
            plan = self._plan = self._make_plan(start_ns, T, end_ns, k, key)
        i = k - plan.k0
        if i >= plan.P.shape[0]:
            return _NONE
        f = forecast.excess(plan.knot_ns[i:])
        y = plan.P[i] @ x + plan.drift[i] + plan.cable[i:].T @ f
        c = self.basin.centers[plan.end_set]
        v = np.abs(self.basin.normals[plan.end_set] @ (y - c)) - input_scale * plan.radius[i]
        bound = max(0.0, float(v.max()))
        d = 1.0 if dilation is None else float(dilation[plan.end_set])
        return ReachResult(1.0 - bound / d, y, plan.end_set)
