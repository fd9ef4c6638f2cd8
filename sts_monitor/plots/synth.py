"""Figures of the synthesiser: seat-height study (joint angles over %STS), session statistics, and a
session beside Holmes et al. 2020 (CoM paths, trial times, failures).

The seat study's numbers are :mod:`sts_monitor.core.synth.seat_study`.

matplotlib is imported inside the functions (Agg backend) so the core imports fast.

References
----------
Norman-Gerum V., McPhee J. J. Biomech. Eng., Figs. 8-9 (joint angles, hip flexion velocity).
Holmes P.D. et al. (2020) R. Soc. Open Sci. 7:191410, Table 1 and Fig. 8.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sts_monitor.core.synth import motion as mot
from sts_monitor.core.synth import published_statistics as ps
from sts_monitor.core.synth import three_link_model as tlm
from sts_monitor.core.synth.optimizer import OptimalMotion
from sts_monitor.core.synth.session_simulation import SimulatedSession
from sts_monitor.core.synth.session_statistics import Comparison


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_joint_angles(body: tlm.ThreeLinkBody, results: dict[float, OptimalMotion], out: Path | str) -> None:
    """Ankle dorsiflexion, knee and hip flexion over %STS (onset to standing) for each seat."""
    plt = _plt()
    fig, axes = plt.subplots(1, 4, figsize=(15, 3.6))
    for seat, res in sorted(results.items()):
        ev = res.evaluate(0.005)
        e = mot.motion_events(ev, body.ankle_height)
        m = (ev.t >= e.onset) & (ev.t <= e.standing)
        pct = 100 * (ev.t[m] - e.onset) / e.duration
        ang = tlm.anatomical_angles_deg(ev.theta[m])
        for k, name in enumerate(("ankle dorsiflexion", "knee flexion", "hip flexion")):
            axes[k].plot(pct, ang[:, k], label=f"{seat * 100:.0f} cm")
            axes[k].set_title(name + " [deg]")
        hv = np.gradient(tlm.anatomical_angles_deg(ev.theta)[:, 2], ev.t)[m]
        axes[3].plot(pct, hv, label=f"{seat * 100:.0f} cm")
        axes[3].set_title("hip flexion velocity [deg/s]")
    for a in axes:
        a.set_xlabel("%STS")
        a.grid(alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_session(session: SimulatedSession, out: Path | str) -> None:
    """Outcomes per force level and strategy, trial times and CoM acceleration extremes (Fig. 8)."""
    plt = _plt()
    strategies = list(session.config.strategies)
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.8))
    levels = ["nominal", "foot_shift", "low", "medium", "high"]
    w = 0.8 / max(len(strategies), 1)
    for i, st in enumerate(strategies):
        steps, sits = [], []
        for lv in levels:
            sel = [t for t in session.trials if t.plan.strategy == st and (t.plan.level or t.plan.condition) == lv]
            steps.append(np.mean([t.result.outcome == "step" for t in sel]) if sel else np.nan)
            sits.append(np.mean([t.result.outcome == "sit" for t in sel]) if sel else np.nan)
        x = np.arange(len(levels)) + i * w
        bars = axes[0].bar(x, steps, w, label=f"{st} step")
        axes[0].bar(x, sits, w, bottom=np.nan_to_num(steps), color=bars[0].get_facecolor(), alpha=0.45,
                    hatch="//", label=f"{st} sit")
    # Holmes et al. 2020 Table 3: failed pulls per force level, all strategies (20/196, 65/197, 113/198)
    holmes = {"low": 20 / 196, "medium": 65 / 197, "high": 113 / 198}
    xs = [levels.index(lv) + 0.4 - w / 2 for lv in holmes]
    axes[0].scatter(xs, list(holmes.values()), marker="*", s=120, c="r", zorder=3, label="Holmes 2020")
    axes[0].set_xticks(np.arange(len(levels)) + 0.4 - w / 2, levels)
    axes[0].set_ylabel("fraction failed (step / sit hatched)")
    axes[0].legend(fontsize=7, ncol=2)
    times, amin, amax = [], [], []
    for st in strategies:
        ok = [t for t in session.trials if t.plan.strategy == st and t.result.outcome == "success"]
        tt, lo, hi = [], [], []
        for t in ok:
            r = t.result
            m = (r.t >= r.spec.true_onset) & (r.t <= r.spec.true_onset + r.spec.true_duration)
            if m.sum() > 2:
                tt.append(r.spec.true_duration)
                lo.append(r.com_acc[m, 0].min())
                hi.append(r.com_acc[m, 0].max())
        times.append(tt)
        amin.append(lo)
        amax.append(hi)
    ref_t = {"N": 1.25, "MT": 1.13, "QS": 2.23}
    ref_lo = {"N": -1.3, "MT": -2.1, "QS": -0.8}
    ref_hi = {"N": 1.5, "MT": 2.2, "QS": 0.6}
    for ax, data, ref, title in ((axes[1], times, ref_t, "trial time T [s]"), (axes[2], amax, ref_hi, "max a_x [m/s²]"),
                                 (axes[3], amin, ref_lo, "min a_x [m/s²]")):
        ax.boxplot([d if d else [np.nan] for d in data], tick_labels=strategies)
        ax.scatter(np.arange(1, len(strategies) + 1), [ref[s] for s in strategies], marker="*", s=120, c="r",
                   label="Holmes 2020", zorder=3)
        ax.set_title(title)
        ax.grid(alpha=0.3)
    axes[1].legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_fidelity(rows: dict[str, list[Comparison]], holmes_paths: dict[str, np.ndarray],
                  synth_paths: dict[str, dict[str, np.ndarray]], out: Path | str) -> None:
    """Synthesised sessions beside Holmes et al. 2020 (bench/synth_fidelity.py, issue 16).

    Top row, per strategy: the nominal CoM path in the sagittal plane (origin at the ball of the foot;
    Holmes's per-subject average nominal trajectories in grey, their mean in black, each arm's cohort
    mean). Bottom row: trial time mean +- SD per strategy (Table 1), failures per pull level (Table 3),
    steps and sits per strategy and pull direction (trials.csv). ``rows`` maps an arm name to its
    :func:`session_statistics.record_comparisons`; paths are (subjects, knots, 2) [r_x, r_y] [m].
    """
    plt = _plt()
    strategies = list(ps.TABLE1)
    colours = {"baseline": "tab:blue", "current": "tab:orange"}
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5))
    for ax, st in zip(axes[0], strategies):
        for p in holmes_paths.get(st, []):
            ax.plot(p[:, 0], p[:, 1], color="0.75", lw=0.8)
        if st in holmes_paths:
            m = holmes_paths[st].mean(axis=0)
            ax.plot(m[:, 0], m[:, 1], color="k", lw=2.2, label="Holmes 2020 (mean of 11)")
        for arm, paths in synth_paths.items():
            if st in paths:
                m = paths[st].mean(axis=0)
                ax.plot(m[:, 0], m[:, 1], color=colours.get(arm, "tab:green"), lw=2.0,
                        ls="--" if arm == "baseline" else "-", label=f"{arm} (mean of {len(paths[st])})")
        ax.set_title(f"{st}: nominal CoM path")
        ax.set_xlabel("r_x from the ball of the foot [m]")
        ax.set_ylabel("r_y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    vals = {a: {r.name: r for r in rs} for a, rs in rows.items()}
    arms = list(rows)
    w = 0.8 / (len(arms) + 1)
    ax = axes[1][0]
    x = np.arange(len(strategies))
    ax.bar(x, [ps.TABLE1[s].trial_time_s[0] for s in strategies], w, yerr=[ps.TABLE1[s].trial_time_s[1] for s in strategies],
           color="k", alpha=0.7, capsize=3, label="Holmes Table 1")
    for i, a in enumerate(arms, 1):
        mean = [vals[a].get(f"{s} trial time mean, all [s]") for s in strategies]
        sd = [vals[a].get(f"{s} trial time SD, all [s]") for s in strategies]
        ax.bar(x + i * w, [m.ours if m else np.nan for m in mean], w, yerr=[d.ours if d else np.nan for d in sd],
               color=colours.get(a, "tab:green"), capsize=3, label=a)
    ax.set_xticks(x + w * len(arms) / 2, strategies)
    ax.set_ylabel("trial time T [s] (mean ± SD)")
    ax.legend(fontsize=8)
    ax = axes[1][1]
    levels = list(ps.LEVELS)
    x = np.arange(len(levels))
    ax.bar(x, [f / n for n, f in (ps.TABLE3_PULLS[lv] for lv in levels)], w, color="k", alpha=0.7, label="Holmes Table 3")
    for i, a in enumerate(arms, 1):
        r = [vals[a].get(f"{lv} pulls: failures [share]") for lv in levels]
        ax.bar(x + i * w, [v.ours if v else np.nan for v in r], w, color=colours.get(a, "tab:green"), label=a)
    ax.set_xticks(x + w * len(arms) / 2, levels)
    ax.set_ylabel("failed pulls (steps + sits), all strategies")
    ax.legend(fontsize=8)
    ax = axes[1][2]
    cats = [(s, d) for s in strategies for d in ps.DIRECTIONS]
    x = np.arange(len(cats))
    ref = ps.direction_rates()
    for j, (kind, hatch) in enumerate((("step", ""), ("sit", "//"))):
        ax.scatter(x + 0.4 * j, [ref[s][d][kind] for s, d in cats], marker="*" if kind == "step" else "x", s=90,
                   c="k", zorder=3, label=f"Holmes {kind}s")
        for i, a in enumerate(arms):
            r = [vals[a].get(f"{s} {d} pulls: {kind}s [share]") for s, d in cats]
            ax.bar(x + 0.4 * j + (i - 0.5) * 0.18, [v.ours if v else np.nan for v in r], 0.18, hatch=hatch,
                   color=colours.get(a, "tab:green"), alpha=0.8, label=f"{a} {kind}s")
    ax.set_xticks(x + 0.2, [f"{s}\n{d[:3]}" for s, d in cats])
    ax.set_ylabel("share of the pulls (left: steps, right: sits)")
    ax.set_ylim(0.0, 1.0)
    ax.legend(fontsize=7, ncol=3, loc="upper left")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
