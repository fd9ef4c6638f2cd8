"""Figure of the false-alarm levers (bench/online_levers.py): catches vs false DANGER vs lead.

One marker per lever setting (online dilation share before / after a pull, time outside the basin):
x = false DANGER per successful trial, y = share of the failures caught before their onset, colour
= median lead time of the catches made after the pull started; the plain basins (the baseline) as
a black cross and the goal region of issue 18 (>= 96 % caught, <= 0.02 false DANGER per success)
shaded.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from sts_monitor.plots.online_detection import GOAL_CAUGHT, GOAL_FALSE


Figures = Mapping[str, float | int | None]
"""One setting's figures (bench/online_levers.py ``score``, plus the lever values)."""


def _num(p: Mapping[str, object], key: str) -> float:
    v = p.get(key)
    return float(v) if isinstance(v, (int, float)) else 0.0


def plot_lever_trade_off(baseline: Figures, points: Sequence[Figures], out: Path | str) -> Path:
    """Write the trade-off figure of the lever settings ``points`` (module docstring) to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def xy(p: Figures) -> tuple[float, float]:
        return _num(p, "false_danger_per_success"), _num(p, "caught") / (_num(p, "failures") or 1.0)

    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    ax.axvspan(0.0, GOAL_FALSE, ymin=GOAL_CAUGHT / 1.02, ymax=1.0, color="#d9f0d3", zorder=0, label="goal")
    xs, ys, cs, ms = [], [], [], []
    for p in points:
        x, y = xy(p)
        xs.append(x)
        ys.append(y)
        cs.append(_num(p, "lead_after_pull_median_s"))
        ms.append("o" if _num(p, "enter_s") < 0.01 else "s")
    for marker, label in (("o", "enter 6 ms"), ("s", "enter >= 10 ms")):
        idx = [i for i, m in enumerate(ms) if m == marker]
        if idx:
            sc = ax.scatter([xs[i] for i in idx], [ys[i] for i in idx], c=[cs[i] for i in idx], cmap="viridis",
                            vmin=0.0, vmax=0.5, marker=marker, edgecolors="k", linewidths=0.5, label=label)
    for p, x, y in zip(points, xs, ys):
        ax.annotate(f"{_num(p, 'dilation_scale'):g}/{_num(p, 'dilation_scale_after_pull'):g}", (x, y), fontsize=6,
                    xytext=(3, 2), textcoords="offset points")
    bx, by = xy(baseline)
    ax.plot([bx], [by], "kx", ms=10, mew=2, label="plain basins")
    if xs:
        fig.colorbar(sc, ax=ax, label="median lead after the pull [s]")
    ax.set_xlabel("false DANGER per successful trial")
    ax.set_ylabel("failures caught before onset")
    ax.set_ylim(0.0, 1.02)
    ax.set_xlim(0.0, None)
    ax.set_title("online dilation share (before/after a pull) and time outside, held-out session", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


#: marker and legend label per lever family of bench/online_reach.py (``family`` of a point)
_FAMILIES: dict[str, tuple[str, str]] = {
    "recommended": ("X", "recommended (dilation 1/0, 30 ms)"),
    "reach": ("o", "+ pulse reach (force measured)"),
    "command": ("^", "+ pulse reach (pulse commanded)"),
    "range": ("s", "+ T-hat range"),
    "mode": ("D", "+ failure-mode rule"),
}


def lever_family(p: Mapping[str, object]) -> str:
    """Which family of :data:`_FAMILIES` a bench/online_reach.py point belongs to."""
    if p.get("mode_rule") not in (None, "exit"):
        return "mode"
    if p.get("t_hat_range"):
        return "range"
    if p.get("pulse_reach_margin") is not None:
        return "command" if p.get("command") else "reach"
    return "recommended"


def plot_judgement_levers(points: Sequence[Mapping[str, object]], out: Path | str, title: str = "") -> Path:
    """Trade-off of the judgement levers (bench/online_reach.py): per setting, failures caught before
    onset (left) and caught after the pull (right) against false DANGER per successful trial; colour
    the median lead after the pull, the goal region of issue 18 shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.8), sharey=True)
    sc = None
    for ax, key, ylab in ((axes[0], "caught", "failures caught before onset"),
                          (axes[1], "caught_after_pull", "caught before onset and after the pull")):
        ax.axvspan(0.0, GOAL_FALSE, ymin=GOAL_CAUGHT / 1.02, ymax=1.0, color="#d9f0d3", zorder=0, label="goal")
        for fam, (marker, label) in _FAMILIES.items():
            mine = [p for p in points if lever_family(p) == fam]
            if not mine:
                continue
            xs = [_num(p, "false_danger_per_success") for p in mine]
            ys = [_num(p, key) / (_num(p, "failures") or 1.0) for p in mine]
            cs = [_num(p, "lead_after_pull_median_s") for p in mine]
            sc = ax.scatter(xs, ys, c=cs, cmap="viridis", vmin=0.0, vmax=0.5, marker=marker, s=46 if fam != "recommended" else 90,
                            edgecolors="k", linewidths=0.5, label=label)
        ax.set_xlabel("false DANGER per successful trial")
        ax.set_ylabel(ylab)
        ax.set_ylim(0.0, 1.02)
        ax.set_xlim(0.0, None)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    if sc is not None:
        fig.colorbar(sc, ax=list(axes), label="median lead after the pull [s]")
    fig.suptitle(title or "judgement levers of issue 18 on a held-out session", fontsize=9)
    out = Path(out)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
