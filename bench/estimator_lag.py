"""Lag and noise of the causal CoM estimator at 480 and 120 Hz with 0.5-1.5 mm marker noise.

Input: a simulated session bag (``sts-monitor simulate``), whose ``/sts/com`` is the true CoM (with
its velocity). Each trial's true CoM gets white measurement noise of the marker CoM (``0.568 x``
the marker noise: the 3-segment de Leva model averages five markers with weights whose 2-norm is
0.568) and is fed, at the full rate or every fourth sample (120 Hz), to the causal local
polynomial fits of :mod:`sts_monitor.core.body.online_com` given as ``order:window:lag``:

* baseline ``2:0.24:0.12``: the default (quadratic, 0.24 s window evaluated at its centre);
* ``4:0.25:0.03``: the low-lag option of issue 18 (quartic, 0.25 s window evaluated 30 ms back);
* and, for comparison, a constant-gain Kalman filter (white-jerk model, stated lag 0, the gain of
  the discrete Riccati equation for the jerk spectral density ``--kalman-q``), the textbook
  low-lag estimator (Bar-Shalom et al. 2001, §6.2-6.5).

Figures, over the samples from 0.3 s before the true onset to 1.2 true durations after it (to the
failure onset for failed trials):

* ``v_rms``: RMS of the velocity error against the truth at the *stated* lag (the state the
  monitor judges is that of stamp - lag), x and y together [m/s]; ``v_p99``: its 99th percentile;
* ``eff_lag``: the shift of the truth (0-200 ms) that minimises that RMS: the effective delay [s];
  the information age of the judged state is ``max(stated, effective) lag`` plus processing;
* ``v_noise`` / ``a_noise``: velocity / acceleration RMS error while seated (pure noise);
* ``pull_vx_rms``: RMS of the v_x error over 0.4 s from each pull onset (the transient) [m/s].

The last line is one JSON object.

Usage::

    .venv/bin/python bench/estimator_lag.py BAG [--trials 40] [--configs 2:0.24:0.12,4:0.25:0.03]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from scipy.linalg import solve_discrete_are

from sts_monitor.core.body.online_com import OnlineComEstimator
from sts_monitor.io.session_reader import read_session

COM_WEIGHT_NORM = 0.568


def run_fit(t, z, rate, order, window, lag):
    """One trial through :class:`OnlineComEstimator` (CoM given directly)."""
    est = OnlineComEstimator(None, rate, window, lag, order=order)
    out = np.full((t.size, 3, 2), np.nan)
    for i in range(t.size):
        e = est.update_com(int(round(t[i] * 1e9)), z[i])
        if e.valid:
            out[i] = (e.position, e.velocity, e.acceleration)
    return out, est.lag


def run_kalman(z, rate, q, sd):
    """Constant-gain white-jerk Kalman filter per axis (comparison only), started on the first
    sample and used once 0.5 s have passed."""
    dt = 1.0 / rate
    F = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    Q = q * np.array([[dt ** 5 / 20, dt ** 4 / 8, dt ** 3 / 6], [dt ** 4 / 8, dt ** 3 / 3, dt ** 2 / 2],
                      [dt ** 3 / 6, dt ** 2 / 2, dt]])
    P = solve_discrete_are(F.T, np.array([[1.0], [0.0], [0.0]]), Q, np.array([[sd * sd]]))
    K = P[:, 0] / (P[0, 0] + sd * sd)
    s = np.zeros((3, 2))
    s[0] = z[0]
    out = np.full((z.shape[0], 3, 2), np.nan)
    for i in range(1, z.shape[0]):
        s = F @ s
        s += np.outer(K, z[i] - s[0])
        if i * dt >= 0.5:
            out[i] = s
    return out, 0.0


def _metrics(trials, results, lag, rate):
    """Pooled figures of one estimator over the trials (module docstring)."""
    shifts = np.arange(0, int(0.2 * rate) + 1)
    sse = np.zeros(shifts.size)
    cnt = np.zeros(shifts.size)
    errs, noise_v, noise_a, pull = [], [], [], []
    lag_n = int(round(lag * rate))
    for (t, v, onset, pert, standing, fail), out in zip(trials, results):
        T = (standing - onset) if standing is not None else 1.5
        sel = (t >= onset - 0.3) & (t <= onset + 1.2 * T)
        if fail is not None:
            sel &= t <= fail
        idx = np.flatnonzero(sel & np.isfinite(out[:, 1, 0]))
        for j, s in enumerate(shifts):
            k = idx[idx - s >= 0]
            d = out[k, 1] - v[k - s]
            sse[j] += float(np.sum(d * d))
            cnt[j] += d.size
        k = idx[idx - lag_n >= 0]
        errs.append(np.abs(out[k, 1] - v[k - lag_n]).ravel())
        seated = np.flatnonzero((t < onset - 0.05) & np.isfinite(out[:, 1, 0]))
        if seated.size:
            noise_v.append((out[seated, 1] - v[seated]).ravel())
            noise_a.append(out[seated, 2].ravel())
        if pert is not None:
            pw = np.flatnonzero((t >= pert) & (t <= pert + 0.4) & np.isfinite(out[:, 1, 0]))
            pw = pw[pw - lag_n >= 0]
            pull.append(out[pw, 1, 0] - v[pw - lag_n, 0])

    def rms(parts):
        a = np.concatenate(parts) if parts else np.zeros(1)
        return float(np.sqrt(np.mean(a * a)))

    e = np.concatenate(errs) if errs else np.zeros(1)
    return {"stated_lag": lag, "eff_lag": float(shifts[int(np.argmin(np.sqrt(sse / np.maximum(cnt, 1))))] / rate),
            "v_rms": float(np.sqrt(np.mean(e * e))), "v_p99": float(np.percentile(e, 99)),
            "v_noise": rms(noise_v), "a_noise": rms(noise_a), "pull_vx_rms": rms(pull)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bag")
    ap.add_argument("--trials", type=int, default=40, help="trials used (pulls first)")
    ap.add_argument("--configs", default="2:0.24:0.12,4:0.25:0.03", help="order:window_s:lag_s of each fit")
    ap.add_argument("--kalman-q", type=float, default=10.0, help="jerk PSD of the comparison Kalman filter (0: none)")
    ap.add_argument("--noise-mm", default="0.5,1.0,1.5", help="marker noise levels [mm]")
    ap.add_argument("--rates", default="480,120")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    t0 = time.perf_counter()
    session = read_session([a.bag], topics=("/sts/com",))
    trs = [tr for tr in session.trials if tr.com_t.size > 100 and tr.event_time("ONSET") is not None]
    trs.sort(key=lambda tr: tr.event_time("PERTURBATION_ONSET") is None)
    trs = trs[: a.trials]
    configs = [tuple(float(x) for x in c.split(":")) for c in a.configs.split(",")]
    rng = np.random.default_rng(a.seed)
    print(f"{len(trs)} trials of {a.bag} ({sum(tr.event_time('PERTURBATION_ONSET') is not None for tr in trs)} pulls)")
    out: dict[str, dict[str, dict[str, float]]] = {}
    for rate in (float(r) for r in a.rates.split(",")):
        dec = max(1, int(round(480.0 / rate)))
        for mm in (float(x) for x in a.noise_mm.split(",")):
            sd = COM_WEIGHT_NORM * mm * 1e-3
            trials, noisy = [], []
            for tr in trs:
                t, v = tr.com_t[::dec], tr.com_vel[::dec]
                trials.append((t, v, tr.event_time("ONSET"), tr.event_time("PERTURBATION_ONSET"),
                               tr.event_time("STANDING"), tr.event_time("STEP") or tr.event_time("SIT")))
                noisy.append(tr.com_pos[::dec] + rng.normal(0.0, sd, (t.size, 2)))
            key = f"{int(rate)}Hz_{mm:.1f}mm"
            res: dict[str, dict[str, float]] = {}
            for order, window, lag in configs:
                r = [run_fit(tt[0], z, rate, int(order), window, lag) for tt, z in zip(trials, noisy)]
                res[f"fit_{int(order)}:{window:g}:{lag:g}"] = _metrics(trials, [x[0] for x in r], r[0][1], rate)
            if a.kalman_q > 0:
                r = [run_kalman(z, rate, a.kalman_q, sd) for z in noisy]
                res[f"kalman_q{a.kalman_q:g}"] = _metrics(trials, [x[0] for x in r], 0.0, rate)
            out[key] = res
            print(f"\n{key}  {'estimator':<18} {'stated lag':>10} {'eff lag':>8} {'v rms':>7} {'v p99':>7} "
                  f"{'v noise':>8} {'a noise':>8} {'pull vx':>8}")
            for name, m in res.items():
                print(f"{'':>{len(key)}}  {name:<18} {m['stated_lag'] * 1e3:>8.1f}ms {m['eff_lag'] * 1e3:>6.1f}ms "
                      f"{m['v_rms']:>7.4f} {m['v_p99']:>7.4f} {m['v_noise']:>8.4f} {m['a_noise']:>8.3f} "
                      f"{m['pull_vx_rms']:>8.4f}")
    print(f"\n{time.perf_counter() - t0:.1f} s (velocities in m/s, accelerations in m/s^2)")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
