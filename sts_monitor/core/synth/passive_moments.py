"""Passive elastic joint moments of the lower limb: the double-exponential model of Riener & Edrich (1999).

Norman-Gerum & McPhee include passive elastic joint moments after Riener & Edrich (their ref. 26).
Riener & Edrich fitted, from ten healthy subjects, the passive moment of each joint as a function of
its own angle and of the adjacent joints' angles (the bi-articular muscles couple them), per leg, with
angles in degrees: hip flexion ``phi_H`` (positive flexion), knee flexion ``phi_K`` (positive
flexion, 0 = straight) and ankle ``phi_A`` (positive plantarflexion); each moment is positive in the
direction of its angle (hip flexion, knee flexion, ankle plantarflexion):

    M_H = exp(1.4655 - 0.0034 phi_K - 0.0750 phi_H) - exp(1.3403 - 0.0226 phi_K + 0.0305 phi_H) + 8.072
    M_K = exp(1.800 - 0.0460 phi_A - 0.0352 phi_K + 0.0217 phi_H)
          - exp(-3.971 - 0.0004 phi_A + 0.0495 phi_K - 0.0128 phi_H) - 4.820 + exp(2.220 - 0.150 phi_K)
    M_A = exp(2.1016 - 0.0843 phi_A - 0.0176 phi_K) - exp(-7.9763 + 0.1949 phi_A + 0.0008 phi_K) - 1.792

(the last knee term is the capsule and ligaments resisting hyperextension). The coefficients were
read in independent re-implementations of the paper (the paper itself was not at hand), which agree
with one another; they are not refitted here. The lumped legs of the three-link model carry twice the
per-leg moment. Exponents are capped (``EXPONENT_CAP``) so that a far-out configuration an optimiser
may probe stays finite; inside the range of a sit-to-stand the cap is never reached.

References
----------
Riener R., Edrich T. (1999) Identification of passive elastic joint moments in the lower
extremities. J. Biomech. 32(5):539-544. doi:10.1016/S0021-9290(99)00009-3
Norman-Gerum V., McPhee J. J. Biomech. Eng. (Methods, "Biomechanical model construction").
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.synth.fast_stack import stack_last

Array = NDArray[np.float64]

#: Legs lumped into the model's shank and thigh.
LEGS = 2.0
#: Largest exponent evaluated (e^8 ~ 3000 N m: far beyond any reachable posture).
EXPONENT_CAP = 8.0


def _exp(x: Array) -> Array:
    return np.exp(np.minimum(x, EXPONENT_CAP))


def riener_edrich_per_leg(hip_flexion_deg: Array, knee_flexion_deg: Array, ankle_plantarflexion_deg: Array
                          ) -> tuple[Array, Array, Array]:
    """Passive hip-flexion, knee-flexion and ankle-plantarflexion moments of one leg [N m] (angles in degrees)."""
    h, k, a = (np.asarray(v, dtype=float) for v in (hip_flexion_deg, knee_flexion_deg, ankle_plantarflexion_deg))
    m_h = _exp(1.4655 - 0.0034 * k - 0.0750 * h) - _exp(1.3403 - 0.0226 * k + 0.0305 * h) + 8.072
    m_k = (_exp(1.800 - 0.0460 * a - 0.0352 * k + 0.0217 * h) - _exp(-3.971 - 0.0004 * a + 0.0495 * k - 0.0128 * h)
           - 4.820 + _exp(2.220 - 0.150 * k))
    m_a = _exp(2.1016 - 0.0843 * a - 0.0176 * k) - _exp(-7.9763 + 0.1949 * a + 0.0008 * k) - 1.792
    return m_h, m_k, m_a


def elastic_moments(theta: Array) -> Array:
    """Passive elastic moments of both legs (..., 3) in the three-link model's ``tau`` convention.

    ``theta`` holds the absolute link angles (shank, thigh, HAT) of
    :mod:`sts_monitor.core.synth.three_link_model`; ``tau = [tau_A, tau_K, tau_H]`` with ankle
    plantarflexion = ``tau_A``, knee flexion = ``tau_K`` and hip extension = ``tau_H``.
    """
    th = np.asarray(theta, dtype=float)
    deg = 180.0 / np.pi
    dorsi = (0.5 * np.pi - th[..., 0]) * deg
    knee = (th[..., 1] - th[..., 0]) * deg
    hip = (th[..., 1] - th[..., 2]) * deg
    m_h, m_k, m_a = riener_edrich_per_leg(hip, knee, -dorsi)
    return LEGS * stack_last(m_a, m_k, -m_h)
