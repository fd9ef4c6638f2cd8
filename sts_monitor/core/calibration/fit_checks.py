"""What a fit can stand on: its basins checked on their own training trials, and what few trials can estimate.

A basin fitted from some successful trials must hold those trials (each is a trajectory observed to
reach the target set). An Input Bounds or naive basin that excludes most of them is degenerate -- typically an Input Bounds or FF+FB
fit from about 5 trials, whose slope interpolates the trials (5 unknowns per knot and axis), so the
band has zero width and the gains are arbitrary: the basin is metres to kilometres wide yet misses
the very trials it was made from. :func:`check_training_trials` runs the paper's check (Holmes 2020
§2.5.2-2.5.3, from the perturbation onset to t = 1) of every training trial against every basin;
:func:`what_can_be_estimated` says, per controller model, what the number of successful trials
supports.

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, Definition 2.2, eqs. (2.11), (2.7)-(2.9),
§2.4.1, §2.5.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sts_monitor.core.basin.stability_basin import StabilityBasin
from sts_monitor.core.calibration.leave_one_out import EvalTrial, _check

#: Half-width [m] of a basin in r_x beyond which it says nothing about a person (a basin set
#: wider than this at any step is reported as degenerate whatever its training trials do). Sound
#: Input Bounds basins of the Holmes-size synthetic session reach 2.3-2.5 m at their widest step
#: (S01 and S03 QS, which hold 20/21 and 25/25 of their training trials and keep 89 % of held-out
#: QS successes); the degenerate fits of five real rises were 1.35 m (caught by excluding all five
#: trials) and 4,475 m wide.
ABSURD_HALF_WIDTH_M = 10.0
#: Share of its own training trials a basin may exclude before it is degenerate. A sound Input
#: Bounds or FF+FB basin can miss a few (recovered pulls whose inputs are masked, the zero-order hold
#: of the inputs between knots); one fitted from too few trials misses most or all of them.
MAX_OUTSIDE_SHARE = 0.5
#: Models whose basin must hold the trials it was fitted from: Input Bounds encloses every training
#: input (Definition 2.2), the naive basin every training state. FF+FB and LQR are fixed controllers
#: (eqs. 2.11, 2.6): a trial that followed its own inputs may leave their basin (Holmes 2020 Table 4:
#: they keep 47 % and 12 % of held-out successes), so for them only the width is a degeneracy test.
ENCLOSING_MODELS = ("inputbounds", "naive")


@dataclass
class TrainingCheck:
    """One basin against the trials it was fitted from."""

    controller: str
    n_trials: int
    outside: list[tuple[str, float, float]] = field(default_factory=list)  # (trial id, max gauge, first exit)
    max_half_width_rx: float = 0.0

    @property
    def degenerate(self) -> bool:
        """True if it is absurdly wide, or is an enclosing model (:data:`ENCLOSING_MODELS`) that excludes
        more than :data:`MAX_OUTSIDE_SHARE` of its own training trials."""
        if self.max_half_width_rx > ABSURD_HALF_WIDTH_M:
            return True
        return self.controller in ENCLOSING_MODELS and len(self.outside) > MAX_OUTSIDE_SHARE * self.n_trials

    def describe(self) -> str:
        held = self.n_trials - len(self.outside)
        text = f"{self.controller}: holds {held}/{self.n_trials} of its own training trials"
        if self.outside:
            worst = max(self.outside, key=lambda o: o[1])
            ids = ", ".join(o[0] for o in self.outside[:5]) + ("..." if len(self.outside) > 5 else "")
            at = f" at {100 * worst[2]:.0f} %STS" if np.isfinite(worst[2]) else ""
            text += f" (outside: {ids}; largest gauge {worst[1]:.3g}{at})"
        text += f"; half-width in r_x up to {self.max_half_width_rx:.3g} m"
        if self.degenerate:
            text += " -- DEGENERATE, not usable"
        elif self.outside and self.controller in ENCLOSING_MODELS:
            text += " -- WARNING: it excludes trials it was fitted from"
        elif self.outside:
            text += " (a fixed controller's basin need not hold them: each trial followed its own inputs)"
        return text


def check_training_trials(basins: dict[str, StabilityBasin], trials: list[EvalTrial]) -> dict[str, TrainingCheck]:
    """Each basin against each of its (successful) training trials, with the evaluation's exact check."""
    out: dict[str, TrainingCheck] = {}
    for name, basin in basins.items():
        chk = TrainingCheck(name, len(trials))
        chk.max_half_width_rx = float(np.abs(basin.generators[:, 0, :]).sum(axis=1).max())
        for tr in trials:
            res, _, _ = _check(basin, tr, name, (1.0,))
            r = res[0]
            if r.prediction == "fail":
                chk.outside.append((tr.trial_id, float(r.max_gauge), float(r.first_exit_percent)))
        out[name] = chk
    return out


def what_can_be_estimated(n_success: int) -> list[str]:
    """Plain statements of what ``n_success`` successful trials of one strategy support.

    The thresholds follow the unknowns per knot and axis (Definition 2.2 and eq. 2.11: 4 gains
    and an offset) and ``bench/fit_recovery.py``'s curves on known controllers.
    """
    n = int(n_success)
    lines = [f"{n} successful trial(s):"]
    if n < 5:
        lines.append("  target set X_T and naive basin: NOT estimable (a 4-D box needs at least 5 states)")
    else:
        lines.append("  target set X_T and naive basin: estimable (the naive basin only encloses these trials)")
    if n < 5:
        lines.append("  Input Bounds / FF+FB slope: NOT identified (5 unknowns per knot and axis); "
                     "Input Bounds only with a given slope (the population prior)")
    elif n < 10:
        lines.append("  Input Bounds / FF+FB slope: barely determined (at 5 trials the fit interpolates them: "
                     "zero-width bounds, arbitrary gains); expect a degenerate basin -- use the population prior "
                     "slope or the naive basin")
    elif n < 50:
        lines.append("  Input Bounds: slope and offsets estimated, but the basin is far from the controller's true "
                     "basin (support errors of tens of % of its width on known controllers at 10-20 trials: the "
                     "offsets span only part of the box, the slope is uncertain where the trials do not go)")
    else:
        lines.append("  Input Bounds: slope and offsets estimated; the basin approaches the true one as trials "
                     "are added (bench/fit_recovery.py)")
    lines.append("  LQR: Q/R searched from any number of trials (5 weights), about the average nominal trial")
    return lines
