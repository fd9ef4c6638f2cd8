"""Quiet sitting: the seated hip height at which the model rests on the chair with its feet loaded.

Norman-Gerum & McPhee leave the seated hip height free "to meet this requirement" that the model
contacts the chair while keeping the hip's position relative to the ankle. The buttocks are a
Kelvin-Voigt element, so the hip height sets how much of the body the seat carries; the feet carry
the rest through the legs. Sitting is statically indeterminate (seat and feet), and the joint
moments decide the split: among the hip heights at which the feet stay on the floor with a load of
at least :data:`MIN_FOOT_LOAD` of body weight and the centre of pressure inside the foot (eqs. 8 and
10 with the optimiser's margins), the one with the smallest squared joint moments is quiet sitting.
Healthy young adults sitting upright with the thighs supported carry about a quarter of their
weight on the feet (Mbada et al. 2016: ischiofemoral sitting, 15.9 of 65.4 kg, 210 adults aged
17-35); the optimum here lies near 0.35-0.45 of body weight for every adult stature and mass tried,
because the model's thighs rest on no seat.

The search is a dense grid over the penetration range followed by a bounded refinement inside the
admissible interval; a previous single bounded search could end at a penalty kink with unloaded
feet (a 1.50 m, 45 kg woman: foot load 0).

References
----------
Norman-Gerum V., McPhee J. J. Biomech. Eng. (Methods, "Motion model"; Appendix eqs. 8, 10).
Mbada C.E. et al. (2016) Biomechanical effect of sitting postures on sitting load and feet weight in
apparently healthy individuals. Nigerian J. Health Sci. 16:15-21. doi:10.4103/1596-4078.190030
"""

from __future__ import annotations

import numpy as np
from scipy import optimize

from sts_monitor.core.synth import motion as mot
from sts_monitor.core.synth import three_link_model as tlm
from sts_monitor.errors import StsMonitorError

#: Smallest seated foot load [fraction of body weight] (the optimiser's lift margin, eq. 8).
MIN_FOOT_LOAD = 0.05
#: Centre of pressure at least this far inside heel and ball of the foot while seated [m].
COP_MARGIN = 0.005
#: Hip heights searched below the no-contact height [m] and grid points.
SEARCH_DEPTH = 0.08
GRID = 161


class SeatedPostureError(StsMonitorError):
    """No seated hip height keeps the feet loaded and the centre of pressure under the foot."""


def _evaluate(body: tlm.ThreeLinkBody, postures: mot.Postures, seat_height: float, y: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    x = np.stack([np.full_like(y, postures.x_sit), y, np.full_like(y, postures.hat_sit)], axis=-1)
    th, dth, ddth, _ = tlm.controls_to_joint_space(body, x, np.zeros_like(x), np.zeros_like(x))
    d = tlm.inverse_dynamics(body, th, dth, ddth, seat_height)
    w = body.mass * tlm.G
    ok = ((d.normal >= MIN_FOOT_LOAD * w) & (d.cop >= body.heel + COP_MARGIN) & (d.cop <= body.mtp - COP_MARGIN)
          & (d.seat[..., 1] > 0.0) & (d.error_slip <= 0.0))
    return np.sum(d.tau**2, axis=-1), ok


def seated_hip_height(body: tlm.ThreeLinkBody, postures: mot.Postures, seat_height: float) -> float:
    """Hip height above the ankle [m] of quiet sitting (see the module docstring).

    Raises :class:`SeatedPostureError` when no hip height keeps the feet loaded.
    """
    top = postures.y_sit + 0.012  # buttock point at the seat surface
    y = np.linspace(top - SEARCH_DEPTH, top, GRID)
    cost, ok = _evaluate(body, postures, seat_height, y)
    if not ok.any():
        raise SeatedPostureError(
            f"no seated hip height keeps the feet loaded (>= {MIN_FOOT_LOAD:.0%} of body weight) with the centre of "
            f"pressure under the foot: seat {seat_height:.3f} m, hip {postures.x_sit:.3f} m behind the ankle")
    i = int(np.argmin(np.where(ok, cost, np.inf)))
    lo, hi = y[max(i - 1, 0)], y[min(i + 1, GRID - 1)]

    def penalised(v: float) -> float:
        c, k = _evaluate(body, postures, seat_height, np.array([v]))
        return float(c[0]) if k[0] else float(cost[i]) * 10.0 + 1.0

    res = optimize.minimize_scalar(penalised, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
    best = float(res.x)
    return best if _evaluate(body, postures, seat_height, np.array([best]))[1][0] and penalised(best) <= cost[i] else float(y[i])
