"""What the replay of the calibration session through the live monitor adds to a strategy's profile.

``sts-monitor fit`` fits the basins on offline states; it then replays the calibration trials
through the monitor itself (the causal estimator, the online segmentation, the live basin form)
and stores, per strategy, what the live judgement needs to match what it will see
(:mod:`sts_monitor.core.calibration.online_dilation`):

* ``dilation`` (S,): per basin set the factor that keeps the online states of the calibration
  successes inside (the monitor divides the live gauge of set k by ``dilation[k]``);
* ``controller``: the basin those factors belong to (``inputbounds``);
* ``step_height``: the share of the rise (0 seated, 1 standing: the template's heights) above
  which a backward exit predicts a step backwards rather than a sit
  (:func:`sts_monitor.core.live.risk.failure_mode`), learnt from the calibration failures; 2 (never)
  when they do not tell.

A profile without it (older files, or ``fit --no-online``) is judged with the undilated basins.

References
----------
Holmes P. D. et al. (2020), R. Soc. Open Sci. 7:191410, eq. (2.16), §2.5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class OnlineCalibration:
    """Live-judgement calibration of one strategy (module docstring)."""

    dilation: FloatArray
    controller: str = "inputbounds"
    step_height: float = 2.0

    def __post_init__(self) -> None:
        d = np.asarray(self.dilation, dtype=np.float64)
        object.__setattr__(self, "dilation", d)

    def problems(self, n_sets: int) -> list[str]:
        """What makes it unusable with a basin of ``n_sets`` sets ([] if nothing)."""
        out = []
        if self.dilation.shape != (n_sets,):
            out.append(f"dilation has shape {self.dilation.shape}, the basin has {n_sets} sets")
        elif not np.all(np.isfinite(self.dilation)) or np.any(self.dilation < 1.0):
            out.append("dilation must be finite and >= 1")
        if not np.isfinite(self.step_height):
            out.append("step_height must be finite")
        return out
