"""Does the fit recover a known Input Bounds basin? Trials from the 33 published controllers, fitted back.

For every published Input Bounds controller (Holmes et al. 2020, ../shared/reference/sts_sb) the
truth is that controller on the TIPM (eq. 2.3 in normalised time) with the published target set;
its basin is built by the project's engine. Successful trials are generated from it
(:mod:`sts_monitor.core.basin.known_controller_trials`: initial states uniform in the published
naive basin at t = 0, smooth offsets pressing against the bound box, final states inside X_T,
durations per strategy from Holmes Table 1) and fitted back:

* ``today``: the project's fit as it stands (``calibration.pipeline.fit_basins``: Definition 2.2 by
  its exact QP, target set as the principal-axes box x 1.05) -- the baseline and the default;
* ``corrected``: the narrowest enclosing band (not biased by the feedback correlation of inputs
  and states) and the least-volume box for X_T;
* ``prior`` (5-20 trials): slope from the population prior (median published K/m of the other
  subjects of the strategy, times the subject's mass), offsets from the trials.

Fitted and true basins are compared by support functions -- per step and direction,
``(h_fit - h_true) / width_true``, directions uniform in coordinates scaled by the true set's
half-widths (interval hull) -- and by two-way sampled containment (points uniform in one set,
share inside the other; exact where cheap bounds decide, the LP of eq. 2.16 on subsamples
otherwise). Curves: against the number of successful training trials, and at the largest count
against the share of the box the offsets explore. Decomposition at the largest count: the slope
(true X_T), the target set (true controller), the offsets alone (true slope). Slope errors of the
plain regression (eq. 2.11), Definition 2.2 and the narrowest band show the feedback bias.

Identifiability at the largest count: how often the offsets touch the box edge, whether a band of
another slope is narrower than the band about the true slope (then the data cannot tell the truth
from it), how much of X_T the final states span, and X_T fitted on its true axes (the extent alone).
``--final-weight`` weighs each trial's pull toward a random point of X_T (larger: the final states
fill X_T, as the real final states touch every face of the published X_T / 1.05 by construction).

Run:  OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/fit_recovery.py [--controllers S01_N,S05_QS]
      [--counts 5,10,20,50,200] [--explorations 0.25,0.5,0.75] [--workers 2] [--final-weight 1]
Last line: one JSON object (keys ib_support_err_median, ib_support_err_max, ib_true_in_fit,
ib_fit_in_true at the largest count for today's fit; ``curve`` per count; the same for ``corrected``).
"""

from __future__ import annotations

import _basin_bench  # noqa: F401  (one BLAS thread, repo on sys.path)

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from _basin_bench import REF
from sts_monitor.core.basin.builder import build_basin
from sts_monitor.core.basin.controllers import InputBoundsController
from sts_monitor.core.basin.errors import BasinError
from sts_monitor.core.basin.fitting import fit_input_bounds
from sts_monitor.core.basin.input_bounds_band import band_about_slope, narrowest_band
from sts_monitor.core.basin.known_controller_trials import TrialDesign, generate_trials
from sts_monitor.core.basin.reference_data import STRATEGIES, SUBJECTS, StsSbReference
from sts_monitor.core.basin.target_set import ENLARGE, target_set
from sts_monitor.core.basin.zonotope import Zonotope
from sts_monitor.core.calibration.basin_recovery import SupportReference, containment, unit_directions
from sts_monitor.core.calibration.pipeline import FitSettings, fit_basins
from sts_monitor.core.calibration.population_prior import population_slope
from sts_monitor.errors import StsMonitorError

#: Trial durations mean, SD [s] per strategy (Holmes 2020, Table 1).
DURATIONS = {"N": (1.25, 0.23), "MT": (1.13, 0.21), "QS": (2.23, 0.89)}
#: |e| values kept per (controller, count, estimator) for pooled quantiles.
KEEP = 4000


@dataclass(frozen=True)
class Config:
    counts: tuple[int, ...]
    explorations: tuple[float, ...]
    directions: int
    containment_steps: int
    containment_points: int
    containment_lp: int
    pull_share: float
    seed: int
    ref: str
    final_weight: float = TrialDesign.final_weight


def stats(e: np.ndarray, rng: np.random.Generator) -> dict[str, Any]:
    a = np.abs(e)
    flat = a.ravel()
    sample = rng.choice(flat, size=min(KEEP, flat.size), replace=False)
    return {"median": float(np.median(a)), "p95": float(np.quantile(a, 0.95)), "max": float(a.max()),
            "max_out": float(e.max()), "max_in": float(-e.min()), "signed_median": float(np.median(e)),
            "_sample": sample.astype(np.float32)}


def slope_error(K: np.ndarray, K_true: np.ndarray) -> float:
    """Median over knots of ||K - K_true||_F / ||K_true||_F."""
    return float(np.median(np.linalg.norm(K - K_true, axis=(1, 2)) / np.linalg.norm(K_true, axis=(1, 2))))


def regression_slope(trials: list, mass: float) -> np.ndarray:
    """Slope of the plain regression of u on [x, 1] per knot (eq. 2.11's estimator)."""
    X = np.stack([t.states for t in trials])
    U = np.stack([t.inputs for t in trials])
    V = np.stack([t.valid for t in trials])
    K = np.empty((X.shape[1], 2, 4))
    for j in range(X.shape[1]):
        s = V[:, j]
        A = np.c_[X[s, j], np.ones(int(s.sum()))]
        K[j] = np.linalg.lstsq(A, U[s, j], rcond=None)[0][:4].T
    return K


def today_fit(trials: list, mass: float) -> Any:
    """The project's fit (calibration.pipeline.fit_basins, Input Bounds only)."""
    prepared = [SimpleNamespace(states_knots=t.states, inputs_knots=t.inputs, valid_knots=t.valid,
                                segment=SimpleNamespace(T=t.duration), condition="nominal") for t in trials]
    fit = fit_basins(prepared, mass, FitSettings(controllers=("inputbounds",)))
    if "inputbounds" not in fit.basins:
        raise StsMonitorError(fit.info["errors"].get("inputbounds", "no Input Bounds basin"))
    return fit.basins["inputbounds"]


def shrunk(ctrl: InputBoundsController, rho: float) -> InputBoundsController:
    mid, half = (ctrl.b_lb + ctrl.b_ub) / 2, (ctrl.b_ub - ctrl.b_lb) / 2
    return InputBoundsController(ctrl.K, mid - rho * half, mid + rho * half, ctrl.mass)


def identifiability(tr: list, offsets: np.ndarray, true: InputBoundsController, XT: Zonotope,
                    band: InputBoundsController, sref: SupportReference) -> dict[str, Any]:
    """What the trials can tell at all: how often the offsets touch the box, whether a band of another
    slope is narrower than the true one, and how much of X_T the final states fill.

    * ``saturated_share``: share of (trial, knot, axis) offsets within 0.1 % of the box edge;
    * ``narrowest_over_true_width``: the narrowest enclosing band's width over the width of the band
      about the true slope (both enclosing every input), median over knots and axes, and the share
      of knot-axes where it is below 0.99 (there the data admit a narrower band of another slope,
      which any width- or fit-minimising estimator prefers to the truth);
    * ``xt_coverage``: per generator of the true X_T, the span of the final states' coordinates as
      a share of the span 2/1.05 the 1.05 enlargement assumes (1 = both faces touched); min over
      generators;
    * ``xt_true_axes``: support error of the true controller with X_T fitted on the true X_T's own
      axes (orientation known, extent from the final states) -- what the extent alone costs.
    """
    X = np.stack([t.states for t in tr])
    U = np.stack([t.inputs for t in tr])
    r = U - np.einsum("jai,nji->nja", true.K, X)
    ratio = (band.b_ub - band.b_lb) / (r.max(axis=0) - r.min(axis=0))
    gam = np.linalg.solve(XT.generators, (X[:, -1] - XT.center).T).T
    cover = np.ptp(gam, axis=0) * ENLARGE / 2.0
    axes = XT.generators / np.linalg.norm(XT.generators, axis=0)
    p = X[:, -1] @ axes
    lo, hi = p.min(axis=0), p.max(axis=0)
    box = Zonotope(axes @ ((lo + hi) / 2.0), axes * ((hi - lo) / 2.0 * ENLARGE))
    e = np.abs(sref.errors(build_basin(true, box)))
    return {"saturated_share": float((np.abs(offsets) > 0.999).mean()),
            "narrowest_over_true_width": float(np.median(ratio)),
            "narrower_share": float((ratio < 0.99).mean()),
            "xt_coverage_min": float(cover.min()), "xt_coverage": cover.tolist(),
            "xt_true_axes_median": float(np.median(e)), "xt_true_axes_max": float(e.max())}


def run_controller(task: tuple[int, str, Config]) -> dict[str, Any]:
    subj, strat, cfg = task
    t_start, c_start = time.perf_counter(), time.process_time()
    ref = StsSbReference(cfg.ref)
    name = f"S{subj:02d}_{strat}"
    rng = np.random.default_rng([cfg.seed, subj, STRATEGIES.index(strat)])
    dirs = unit_directions(cfg.directions, np.random.default_rng([cfg.seed, 99]))
    true = ref.controller(subj, strat, "inputbounds")
    assert isinstance(true, InputBoundsController)
    mass = true.mass
    XT = ref.target_set(subj, strat)
    c0, g0 = ref.naive_basin(subj, strat)
    Z0 = Zonotope(c0[0], g0[0] / 1.05)
    n_max = max(cfg.counts)
    gen = generate_trials(true, XT, Z0, n_max, rng, TrialDesign(pull_share=cfg.pull_share, final_weight=cfg.final_weight),
                          DURATIONS[strat])
    tb = build_basin(true, XT)
    sref = SupportReference(tb, dirs)
    prior_K = population_slope(ref, strat, mass, exclude=(subj,))
    out: dict[str, Any] = {"controller": name, "draws": gen.initial_draws, "curve": {}, "errors": []}

    def measure(label: str, make: Any) -> dict[str, Any] | None:
        try:
            fb = make()
        except (StsMonitorError, BasinError, np.linalg.LinAlgError) as exc:
            out["errors"].append(f"{label}: {type(exc).__name__}: {exc}")
            return None
        return stats(sref.errors(fb), rng)

    for n in cfg.counts:
        tr = gen.trials[:n]
        X = np.stack([t.states for t in tr])
        row: dict[str, Any] = {}
        row["today"] = measure(f"today n={n}", lambda tr=tr: today_fit(tr, mass))
        row["corrected"] = measure(f"corrected n={n}", lambda tr=tr, X=X: build_basin(
            narrowest_band(tr, mass), target_set(X[:, -1], orientation="min_volume")))
        if n <= 20:
            row["prior"] = measure(f"prior n={n}", lambda tr=tr, X=X: build_basin(
                band_about_slope(tr, mass, prior_K), target_set(X[:, -1])))
        out["curve"][n] = row
    # decomposition and slope bias at the largest count
    tr = gen.trials
    X = np.stack([t.states for t in tr])
    U = np.stack([t.inputs for t in tr])
    paper = fit_input_bounds(tr, mass)
    band = narrowest_band(tr, mass)
    r = U - np.einsum("jai,nji->nja", true.K, X)
    true_k = InputBoundsController(true.K, r.min(axis=0), r.max(axis=0), mass)
    out["decomposition"] = {
        "paper_slope_true_XT": measure("paper slope", lambda: build_basin(paper, XT)),
        "band_slope_true_XT": measure("band slope", lambda: build_basin(band, XT)),
        "true_slope_fitted_offsets_true_XT": measure("offsets", lambda: build_basin(true_k, XT)),
        "true_controller_principal_XT": measure("XT principal", lambda: build_basin(true, target_set(X[:, -1]))),
        "true_controller_min_volume_XT": measure("XT min-volume", lambda: build_basin(
            true, target_set(X[:, -1], orientation="min_volume"))),
    }
    out["slope_error"] = {"regression_2_11": slope_error(regression_slope(tr, mass), true.K),
                          "definition_2_2": slope_error(paper.K, true.K),
                          "narrowest_band": slope_error(band.K, true.K),
                          "prior": slope_error(prior_K, true.K)}
    corr = []
    for j in range(20, 200, 20):
        xs = (X[:, j] - X[:, j].mean(axis=0)) / X[:, j].std(axis=0)
        b = gen.offsets[:, j]
        corr.extend(abs(float(np.corrcoef(b[:, a], xs[:, i])[0, 1])) for a in range(2) for i in range(4))
    out["offset_state_corr_median"] = float(np.median(corr))
    out["identifiability"] = identifiability(tr, gen.offsets, true, XT, band, sref)
    # containment at the largest count
    if cfg.containment_steps > 0:
        steps = np.linspace(5, 195, cfg.containment_steps).round().astype(int)
        out["containment"] = {}
        for label, make in (("today", lambda: today_fit(tr, mass)),
                            ("corrected", lambda: build_basin(band, target_set(X[:, -1], orientation="min_volume")))):
            try:
                c = containment(tb, make(), steps, cfg.containment_points, rng, cfg.containment_lp)
                out["containment"][label] = {"true_in_fit": c.true_in_fit, "fit_in_true": c.fit_in_true,
                                             "points": c.n_points}
            except (StsMonitorError, BasinError) as exc:
                out["errors"].append(f"containment {label}: {exc}")
    # exploration of the box
    out["exploration"] = {}
    for rho in cfg.explorations:
        try:
            g2 = generate_trials(true, XT, Z0, n_max, rng, TrialDesign(exploration=rho, pull_share=cfg.pull_share,
                                                                          final_weight=cfg.final_weight),
                                 DURATIONS[strat])
        except StsMonitorError as exc:
            out["errors"].append(f"exploration {rho}: {exc}")
            continue
        try:
            fb = today_fit(g2.trials, mass)
        except StsMonitorError as exc:
            out["errors"].append(f"exploration {rho} fit: {exc}")
            continue
        out["exploration"][rho] = {"vs_true": stats(sref.errors(fb), rng),
                                   "vs_explored": stats(SupportReference(build_basin(shrunk(true, rho), XT), dirs)
                                                        .errors(fb), rng),
                                   "draws": g2.initial_draws}
    out["seconds"] = time.perf_counter() - t_start
    out["cpu_seconds"] = time.process_time() - c_start
    return out


def run_gains(task: tuple[int, str, str, Config]) -> dict[str, Any]:
    """FF+FB (eq. 2.11) or LQR (eqs. 2.6-2.9) recovered from trials of a known controller.

    FF+FB: the published controller. LQR: gains of the project's Riccati solution for weights drawn
    log-uniformly in the middle half of the boxes (2.8)/(2.9) about the published nominal (the
    published LQR gains were integrated forward, not a finite-horizon LQR, README of the data).
    Initial states uniform in the true basin at t = 0 (a deterministic closed loop's basin is a
    thin parallelotope, so the naive box would mostly miss it); input deviations of a share of the
    subject's Input Bounds half-width (0 = exact controller), steered to X_T as for Input Bounds.
    """
    from sts_monitor.core.basin.controllers import LqrController
    from sts_monitor.core.basin.fitting import Q_BOUNDS, R_BOUNDS, fit_fffb, fit_lqr, riccati_gains
    from sts_monitor.core.basin.reachability import backward_reachable_sets

    subj, strat, model, cfg = task
    t_start, c_start = time.perf_counter(), time.process_time()
    ref = StsSbReference(cfg.ref)
    rng = np.random.default_rng([cfg.seed, subj, STRATEGIES.index(strat), 7 if model == "lqr" else 5])
    dirs = unit_directions(cfg.directions, np.random.default_rng([cfg.seed, 99]))
    XT = ref.target_set(subj, strat)
    ib = ref.controller(subj, strat, "inputbounds")
    half = (ib.b_ub - ib.b_lb) / 2.0
    mass = ib.mass
    out: dict[str, Any] = {"controller": f"S{subj:02d}_{strat}", "model": model, "rows": [], "errors": []}
    if model == "fffb":
        truth: Any = ref.controller(subj, strat, "fffb")
        weights = None
    else:
        lo = np.log10([b[0] for b in Q_BOUNDS] + [b[0] for b in R_BOUNDS])
        hi = np.log10([b[1] for b in Q_BOUNDS] + [b[1] for b in R_BOUNDS])
        th = lo + (hi - lo) * rng.uniform(0.25, 0.75, 5)
        w = 10.0 ** th
        weights = (np.array([1.0, w[0], w[1], w[2]]), w[3:])
        pub = ref.controller(subj, strat, "lqr")
        truth = LqrController(K=riccati_gains(mass, *weights), u_ff=pub.u_ff, x_nom=pub.x_nom, mass=mass)
    z0 = backward_reachable_sets(truth, XT).point_sets[0]
    Z0 = Zonotope(z0.center, z0.generators / 1.05)
    sref = SupportReference(build_basin(truth, XT), dirs)
    counts = (20, max(cfg.counts)) if model == "fffb" else (50,)
    for sigma in ((0.0, 0.25, 0.5) if model == "fffb" else (0.0, 0.25)):
        try:
            gen = generate_trials(truth, XT, Z0, max(counts), rng, TrialDesign(), DURATIONS[strat],
                                  offset_scale=np.maximum(sigma * half, 1e-9))
        except StsMonitorError as exc:
            out["errors"].append(f"sigma {sigma}: {exc}")
            continue
        for n in counts:
            tr = gen.trials[:n]
            X = np.stack([t.states for t in tr])
            row: dict[str, Any] = {"sigma": sigma, "n": n}
            try:
                if model == "fffb":
                    ctrl = fit_fffb(tr, mass)
                else:
                    fit = fit_lqr(tr, tr, mass)
                    ctrl = fit.controller
                    row["log10_weight_error"] = (np.log10(np.r_[fit.q_diag[1:], fit.r_diag])
                                                 - np.log10(np.r_[weights[0][1:], weights[1]])).tolist()
                    # the y block (Q33, Q44, R22) is decoupled from the x block: only its ratios count
                    row["log10_ratio_error_y"] = [
                        float(np.log10(fit.q_diag[2] / fit.r_diag[1]) - np.log10(weights[0][2] / weights[1][1])),
                        float(np.log10(fit.q_diag[3] / fit.r_diag[1]) - np.log10(weights[0][3] / weights[1][1]))]
                row["slope_error"] = slope_error(ctrl.K, truth.K)
                row["support"] = stats(sref.errors(build_basin(ctrl, target_set(X[:, -1]))), rng)
                row["support_true_XT"] = stats(sref.errors(build_basin(ctrl, XT)), rng)
            except (StsMonitorError, BasinError, np.linalg.LinAlgError) as exc:
                out["errors"].append(f"sigma {sigma} n {n}: {type(exc).__name__}: {exc}")
                continue
            out["rows"].append(row)
    out["seconds"] = time.perf_counter() - t_start
    out["cpu_seconds"] = time.process_time() - c_start
    return out


def report_ib(results: list[dict[str, Any]], cfg: Config) -> dict[str, Any]:
    """Print the Input Bounds figures; return them for the JSON line."""
    n_max = max(cfg.counts)
    print(f"Fit recovery on {len(results)} published Input Bounds controllers ({n_max} successful trials each, "
          f"offsets exploring the whole box, pull share {cfg.pull_share}); support error = (h_fit - h_true) / "
          f"true width, % (|e| pooled over steps x {cfg.directions} directions x controllers; out = fit beyond "
          "the truth, in = short of it)")
    curve: dict[str, dict[str, Any]] = {}
    for n in cfg.counts:
        curve[str(n)] = {}
        for est in ("today", "corrected", "prior"):
            p = pooled([r["curve"][n].get(est) for r in results])
            if p is None and est == "prior":
                continue
            curve[str(n)][est] = p
            print(f"  n = {n:4d}  {est:9s} {fmt(p)}")
    print(f"Decomposition at n = {n_max} (one part estimated, the rest true):")
    for key in results[0]["decomposition"]:
        print(f"  {key:36s} {fmt(pooled([r['decomposition'][key] for r in results]))}")
    se = {k: float(np.median([r["slope_error"][k] for r in results])) for k in results[0]["slope_error"]}
    corr = float(np.median([r["offset_state_corr_median"] for r in results]))
    print(f"Slope error ||K - K_true|| / ||K_true|| (median over knots, then controllers) at n = {n_max}: "
          + ", ".join(f"{k} {100 * v:.1f} %" for k, v in se.items())
          + f"; median |corr(offset, state)| {corr:.2f}")
    idf = {k: float(np.median([r["identifiability"][k] for r in results]))
           for k in ("saturated_share", "narrowest_over_true_width", "narrower_share", "xt_coverage_min",
                     "xt_true_axes_median")}
    idf["xt_true_axes_max"] = float(max(r["identifiability"]["xt_true_axes_max"] for r in results))
    print(f"Identifiability at n = {n_max} (medians over controllers): offsets within 0.1 % of the box edge "
          f"{100 * idf['saturated_share']:.1f} % of samples; narrowest enclosing band / band about the true slope "
          f"{idf['narrowest_over_true_width']:.3f} (below 0.99 at {100 * idf['narrower_share']:.0f} % of knot-axes: "
          f"there a band of another slope is narrower than the truth); final states span "
          f"{100 * idf['xt_coverage_min']:.0f} % of X_T along its least-filled generator; X_T on its true axes, "
          f"extent from the final states: med {100 * idf['xt_true_axes_median']:.1f} max "
          f"{100 * idf['xt_true_axes_max']:.1f} %")
    cont: dict[str, dict[str, float]] = {}
    for est in ("today", "corrected"):
        vals = [r["containment"][est] for r in results if est in r.get("containment", {})]
        if vals:
            cont[est] = {"true_in_fit": float(np.mean([v["true_in_fit"] for v in vals])),
                         "fit_in_true": float(np.mean([v["fit_in_true"] for v in vals])),
                         "true_in_fit_min": float(np.min([v["true_in_fit"] for v in vals])),
                         "fit_in_true_min": float(np.min([v["fit_in_true"] for v in vals])),
                         "points_per_controller": int(np.median([v["points"] for v in vals]))}
            c = cont[est]
            print(f"Containment at n = {n_max}, {est}: true in fit {100 * c['true_in_fit']:.1f} % (min "
                  f"{100 * c['true_in_fit_min']:.1f}), fit in true {100 * c['fit_in_true']:.1f} % (min "
                  f"{100 * c['fit_in_true_min']:.1f}); ~{c['points_per_controller']} points per controller and way "
                  f"over {cfg.containment_steps} steps")
    expl: dict[str, Any] = {}
    for rho in cfg.explorations:
        vt = pooled([r["exploration"].get(rho, {}).get("vs_true") for r in results])
        ve = pooled([r["exploration"].get(rho, {}).get("vs_explored") for r in results])
        base = pooled([r["curve"][n_max]["today"] for r in results if rho in r["exploration"]])
        if rho == cfg.explorations[0]:
            print(f"Exploration of the box at n = {n_max} (today's fit; the controllers explored, full box: {fmt(base)})")
        expl[str(rho)] = {"vs_true": vt, "vs_explored": ve}
        print(f"  exploration {rho:.2f}: vs true basin {fmt(vt)}")
        print(f"                     vs basin of the explored box {fmt(ve)}")
    top = curve[str(n_max)]["today"] or {}
    cor = curve[str(n_max)]["corrected"] or {}
    return {
        "ib_support_err_median": top.get("median"), "ib_support_err_max": top.get("max"),
        "ib_support_err_max_out": top.get("max_out"),
        "ib_true_in_fit": cont.get("today", {}).get("true_in_fit"),
        "ib_fit_in_true": cont.get("today", {}).get("fit_in_true"),
        "corrected_support_err_median": cor.get("median"), "corrected_support_err_max": cor.get("max"),
        "corrected_true_in_fit": cont.get("corrected", {}).get("true_in_fit"),
        "corrected_fit_in_true": cont.get("corrected", {}).get("fit_in_true"),
        "curve": {n: {est: (None if p is None else {k: p[k] for k in ("median", "p95", "max", "max_out", "max_in")})
                      for est, p in row.items()} for n, row in curve.items()},
        "exploration": {rho: {k: (None if p is None else {kk: p[kk] for kk in ("median", "max", "max_out", "max_in")})
                              for k, p in v.items()} for rho, v in expl.items()},
        "slope_error": se, "offset_state_corr_median": corr, "n_controllers": len(results), "trials": n_max,
        "identifiability": idf,
    }


def report_gains(gains: list[dict[str, Any]]) -> dict[str, Any]:
    """Print the FF+FB and LQR recovery figures; return them for the JSON line."""
    out: dict[str, Any] = {}
    for model in ("fffb", "lqr"):
        rows = [(r["controller"], row) for r in gains if r["model"] == model for row in r["rows"]]
        if not rows:
            continue
        out[model] = {}
        title = "FF+FB (eq. 2.11, published controllers)" if model == "fffb" else \
            "LQR (eqs. 2.6-2.9, known Q/R in the boxes)"
        print(f"{title}, {len({c for c, _ in rows})} controllers; input deviation sigma = share of the subject's "
              "Input Bounds half-width:")
        for key in sorted({(row["sigma"], row["n"]) for _, row in rows}):
            sel = [row for _, row in rows if (row["sigma"], row["n"]) == key]
            se = float(np.median([row["slope_error"] for row in sel]))
            sup = pooled([row["support"] for row in sel])
            sup_t = pooled([row["support_true_XT"] for row in sel])
            entry: dict[str, Any] = {"slope_error_median": se, "support": sup and {k: sup[k] for k in ("median", "max")},
                                     "support_true_XT": sup_t and {k: sup_t[k] for k in ("median", "max")}}
            line = f"  sigma {key[0]:.2f} n = {key[1]:3d}: gain error {100 * se:6.2f} %; basin {fmt(sup)}"
            if model == "lqr":
                we = np.median(np.abs([row["log10_weight_error"] for row in sel]), axis=0)
                re = np.median(np.abs([row["log10_ratio_error_y"] for row in sel]), axis=0)
                entry["log10_weight_error_median"] = we.tolist()
                entry["log10_ratio_error_y_median"] = re.tolist()
                line += (f"\n      |log10 error| Q22 {we[0]:.2f} Q33 {we[1]:.2f} Q44 {we[2]:.2f} R11 {we[3]:.2f} "
                         f"R22 {we[4]:.2f}; ratios Q33/R22 {re[0]:.2f}, Q44/R22 {re[1]:.2f}")
            print(line)
            out[model][f"sigma{key[0]}_n{key[1]}"] = entry
    return out


def run_task(task: tuple[str, Any]) -> dict[str, Any]:
    kind, args = task
    return run_controller(args) if kind == "ib" else run_gains(args)


def pooled(rows: list[dict[str, Any] | None]) -> dict[str, Any] | None:
    rows = [r for r in rows if r is not None]
    if not rows:
        return None
    sample = np.concatenate([r["_sample"] for r in rows])
    return {"n_controllers": len(rows), "median": float(np.median(sample)), "p95": float(np.quantile(sample, 0.95)),
            "max": max(r["max"] for r in rows), "max_out": max(r["max_out"] for r in rows),
            "max_in": max(r["max_in"] for r in rows),
            "median_of_controller_max": float(np.median([r["max"] for r in rows])),
            "signed_median": float(np.median([r["signed_median"] for r in rows]))}


def fmt(p: dict[str, Any] | None) -> str:
    if p is None:
        return "      (no fit)"
    return (f"med {100 * p['median']:5.1f}  p95 {100 * p['p95']:5.1f}  max {100 * p['max']:6.1f}  "
            f"out {100 * p['max_out']:6.1f}  in {100 * p['max_in']:5.1f}  (ctrl-max median {100 * p['median_of_controller_max']:5.1f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--controllers", default="all", help="all, or a comma list like S01_N,S05_QS")
    ap.add_argument("--counts", default="5,10,20,50,200")
    ap.add_argument("--explorations", default="0.25,0.5,0.75", help="shares of the box below 1 ('' for none)")
    ap.add_argument("--exploration-controllers", default="rotate",
                    help="'rotate' (one strategy per subject, N/MT/QS in turn: 11 controllers), 'all', or a list")
    ap.add_argument("--directions", type=int, default=300)
    ap.add_argument("--containment-steps", type=int, default=4)
    ap.add_argument("--containment-points", type=int, default=60)
    ap.add_argument("--containment-lp", type=int, default=8, help="LPs per step and direction for undecided points")
    ap.add_argument("--pull-share", type=float, default=0.0, help="share of pulled training trials (masked inputs)")
    ap.add_argument("--models", default="ib,fffb,lqr", help="which controller models to recover")
    ap.add_argument("--lqr-controllers", default="S01_N,S02_MT,S03_QS,S06_N,S08_MT,S10_QS",
                    help="the LQR weight search is costly: these subject-strategies only ('all' for all)")
    ap.add_argument("--final-weight", type=float, default=TrialDesign.final_weight,
                    help="weight of the pull of each trial's final state toward a random point of X_T (larger fills X_T)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--ref", default=str(REF))
    ap.add_argument("--json-out", default="", help="also write every controller's figures here")
    a = ap.parse_args()
    if not os.path.isdir(a.ref):
        print(f"reference data not found at {a.ref}", file=sys.stderr)
        sys.exit(2)
    cfg = Config(tuple(int(c) for c in a.counts.split(",")),
                 tuple(float(r) for r in a.explorations.split(",") if r.strip()), a.directions,
                 a.containment_steps, a.containment_points, a.containment_lp, a.pull_share, a.seed, a.ref,
                 a.final_weight)
    pairs = [(s, st) for st in STRATEGIES for s in SUBJECTS]
    if a.controllers != "all":
        want = set(a.controllers.split(","))
        pairs = [(s, st) for s, st in pairs if f"S{s:02d}_{st}" in want]
    models = set(a.models.split(","))
    lqr_pairs = pairs if a.lqr_controllers == "all" else [
        (s, st) for s, st in pairs if f"S{s:02d}_{st}" in set(a.lqr_controllers.split(","))]
    if a.exploration_controllers == "rotate":
        explore = {f"S{s:02d}_{STRATEGIES[(s - 1) % 3]}" for s in SUBJECTS}
    elif a.exploration_controllers == "all":
        explore = {f"S{s:02d}_{st}" for s, st in pairs}
    else:
        explore = set(a.exploration_controllers.split(","))
    no_expl = Config(cfg.counts, (), cfg.directions, cfg.containment_steps, cfg.containment_points,
                     cfg.containment_lp, cfg.pull_share, cfg.seed, cfg.ref, cfg.final_weight)
    tasks: list[tuple[str, Any]] = [("ib", (s, st, cfg if f"S{s:02d}_{st}" in explore else no_expl))
                                    for s, st in pairs if "ib" in models]
    tasks += [("gain", (s, st, "fffb", cfg)) for s, st in pairs if "fffb" in models]
    tasks += [("gain", (s, st, "lqr", cfg)) for s, st in lqr_pairs if "lqr" in models]
    t0 = time.perf_counter()
    load0 = os.getloadavg()[0]
    done: list[dict[str, Any]] = []
    if a.workers > 1 and len(tasks) > 1:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=a.workers) as ex:
            futs = [ex.submit(run_task, t) for t in tasks]
            for f in as_completed(futs):
                done.append(f.result())
                print(f"[fit_recovery] {len(done)}/{len(tasks)} {done[-1].get('model', 'ib')} {done[-1]['controller']} "
                      f"{done[-1]['seconds']:.0f} s", file=sys.stderr, flush=True)
    else:
        for t in tasks:
            done.append(run_task(t))
            print(f"[fit_recovery] {len(done)}/{len(tasks)} {done[-1].get('model', 'ib')} {done[-1]['controller']} "
                  f"{done[-1]['seconds']:.0f} s", file=sys.stderr, flush=True)
    results = [r for r in done if "model" not in r]
    gains = [r for r in done if "model" in r]
    results.sort(key=lambda r: r["controller"])
    wall = time.perf_counter() - t0
    out: dict[str, Any] = {}
    if results:
        out.update(report_ib(results, cfg))
    if gains:
        out["gains"] = report_gains(gains)
    errors = [e for r in done for e in r["errors"]]
    if errors:
        print(f"{len(errors)} fits failed (first: {errors[0]})")
    cpu = sum(r["cpu_seconds"] for r in done)
    print(f"Wall {wall:.0f} s with {a.workers} workers ({cpu:.0f} CPU-s in the workers); load average "
          f"{load0:.1f} at start, {os.getloadavg()[0]:.1f} at the end")
    if a.json_out:
        with open(a.json_out, "w", encoding="utf-8") as fh:
            json.dump(done, fh, default=lambda o: None)
    out.update({"wall_s": wall, "workers": a.workers, "load_start": load0})
    print(json.dumps(out))


if __name__ == "__main__":
    main()
