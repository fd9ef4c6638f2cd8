"""Maximal voluntary joint moments of hip, knee and ankle by sex and age: Anderson, Madigan & Nussbaum (2007).

Anderson et al. measured isometric and isokinetic strength of the hip, knee and ankle, in flexion and
extension, of young (18-25 y), middle-aged (55-65 y) and older (> 65 y) men and women and fitted, per
joint, direction, sex and age group (their Table 3),

    T_max(theta, omega) = c1 m g H cos(c2 (theta - c3)) f_v(omega),

with body mass ``m``, stature ``H``, the joint angle ``theta`` [rad] (hip and knee flexion positive,
ankle dorsiflexion positive, 0 = upright standing: the fitted peak angles ``c3`` put knee extension
strongest at 65 deg of flexion and plantarflexion strongest in dorsiflexion, as measured), ``c2 = pi /
(theta_max - theta_min)`` the width of the torque-angle curve, and a torque-velocity factor that is 1
isometrically, 0.75 at the concentric velocity ``c4`` and 0.5 at ``c5`` [rad/s]. The rectangular
hyperbola through those three points is

    f_v(omega) = (2 c4 c5 + omega (c5 - 3 c4)) / (2 c4 c5 + omega (2 c5 - 4 c4)),

zero at ``omega_max = 2 c4 c5 / (3 c4 - c5)``. Eccentrically (lengthening) the factor is held at 1 (a
conservative choice: Anderson et al. fit an eccentric rise we do not use). Values are per leg; the
lumped legs of the three-link model have twice the moment. Between the age groups' centres (21.5,
60 and 70 y) the coefficients are interpolated linearly in age (our choice; the paper gives groups).
The cosine is floored at :data:`MIN_ANGLE_FACTOR` of its peak: outside the measured range of motion
the fit falls to zero, which no real joint does within its range.

Norman-Gerum & McPhee compare their moments with normative strengths (Schultz et al. 1992, their
Fig. 4) after the fact; here the strength bounds the optimised motion and the tracking controller.

References
----------
Anderson D.E., Madigan M.L., Nussbaum M.A. (2007) Maximum voluntary joint torque as a function of
joint angle and angular velocity: model development and application to the lower limb.
J. Biomech. 40(14):3105-3113, Table 3 (coefficient means). doi:10.1016/j.jbiomech.2007.03.022
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.synth.fast_stack import stack_last
from sts_monitor.errors import StsMonitorError

Array = NDArray[np.float64]
G = 9.81
LEGS = 2.0
MIN_ANGLE_FACTOR = 0.2
#: Centre ages of Anderson et al.'s groups 18-25, 55-65 and > 65 years.
AGE_CENTRES: tuple[float, float, float] = (21.5, 60.0, 70.0)
JOINT_MOMENTS: tuple[str, ...] = (
    "hip_extension", "hip_flexion", "knee_extension", "knee_flexion", "ankle_plantarflexion", "ankle_dorsiflexion")


class StrengthError(StsMonitorError):
    """An unknown sex or a non-physical age, mass, stature or strength factor."""


# Table 3 means, (c1, c2, c3, c4, c5) per joint moment, sex and age group (young, middle, old).
_TABLE3: dict[str, dict[str, tuple[tuple[float, float, float, float, float], ...]]] = {
    "hip_extension": {
        "M": ((0.161, 0.958, 0.932, 1.578, 3.190), (0.171, 0.922, 1.176, 1.601, 3.236), (0.144, 0.896, 1.125, 1.561, 3.152)),
        "F": ((0.181, 0.697, 1.242, 1.567, 3.164), (0.140, 0.830, 1.241, 1.444, 2.919), (0.138, 0.707, 1.542, 1.613, 3.256)),
    },
    "hip_flexion": {
        "M": ((0.113, 0.738, -0.214, 2.095, 4.267), (0.107, 0.712, -0.192, 2.038, 4.145), (0.101, 0.762, -0.269, 1.875, 3.819)),
        "F": ((0.127, 0.650, -0.350, 2.136, 4.349), (0.091, 0.812, -0.196, 2.145, 4.366), (0.081, 0.625, -0.422, 2.084, 4.245)),
    },
    "knee_extension": {
        "M": ((0.163, 1.258, 1.133, 1.517, 3.952), (0.156, 1.225, 1.173, 1.518, 3.954), (0.137, 1.310, 1.067, 1.141, 3.152)),
        "F": ((0.159, 1.187, 1.274, 1.393, 3.623), (0.128, 1.286, 1.141, 1.332, 3.469), (0.124, 1.347, 1.140, 1.066, 2.855)),
    },
    "knee_flexion": {
        "M": ((0.087, 0.869, 0.522, 2.008, 5.233), (0.081, 0.986, 0.523, 1.830, 4.777), (0.069, 0.838, 0.437, 1.718, 4.476)),
        "F": ((0.080, 0.873, 0.635, 1.698, 4.412), (0.060, 0.967, 0.402, 1.693, 4.410), (0.060, 0.897, 0.445, 1.121, 2.922)),
    },
    "ankle_plantarflexion": {
        "M": ((0.095, 1.391, 0.408, 0.987, 3.558), (0.114, 1.444, 0.551, 0.593, 2.128), (0.106, 1.465, 0.498, 0.490, 1.767)),
        "F": ((0.104, 1.399, 0.424, 0.862, 3.109), (0.093, 1.504, 0.381, 0.860, 3.126), (0.125, 1.299, 0.580, 0.587, 1.819)),
    },
    "ankle_dorsiflexion": {
        "M": ((0.033, 1.510, -0.187, 0.699, 1.940), (0.028, 1.293, -0.284, 0.634, 1.759), (0.029, 1.419, -0.174, 0.561, 1.558)),
        "F": ((0.027, 1.079, -0.302, 0.864, 2.399), (0.024, 1.308, -0.254, 0.596, 1.654), (0.022, 1.096, -0.369, 0.458, 1.242)),
    },
}


def coefficients(moment: str, sex: str, age: float) -> Array:
    """``(c1, c2, c3, c4, c5)`` of one joint moment for a sex and age (linear in age between the groups)."""
    if moment not in _TABLE3:
        raise StrengthError(f"unknown joint moment {moment!r}; expected one of {JOINT_MOMENTS}")
    if sex not in ("F", "M"):
        raise StrengthError(f"sex must be 'F' or 'M', got {sex!r}")
    if not (16.0 <= age <= 100.0):
        raise StrengthError(f"age {age!r} outside the adult range [16, 100] years")
    rows = np.asarray(_TABLE3[moment][sex], dtype=float)
    return np.array([np.interp(age, AGE_CENTRES, rows[:, j]) for j in range(5)])


def velocity_factor(c4: Array, c5: Array, omega: Array) -> Array:
    """Torque-velocity factor: 1 at rest and eccentrically, 0.75 at ``c4``, 0.5 at ``c5``, 0 beyond omega_max."""
    w = np.maximum(np.asarray(omega, dtype=float), 0.0)
    num = 2.0 * c4 * c5 + w * (c5 - 3.0 * c4)
    den = 2.0 * c4 * c5 + w * (2.0 * c5 - 4.0 * c4)
    return np.clip(num / den, 0.0, 1.0)


@dataclass(frozen=True)
class JointStrength:
    """Both legs' maximal joint moments of one subject, as functions of posture and joint velocity.

    ``table`` (6, 5): Anderson et al.'s coefficients per joint moment (order :data:`JOINT_MOMENTS`),
    ``scale`` = c1-to-N m factor ``legs x factor x m g H``.
    """

    sex: str
    age: float
    mass: float
    height: float
    factor: float
    table: Array

    @classmethod
    def for_subject(cls, sex: str, height_m: float, mass_kg: float, age: float = 25.0, factor: float = 1.0
                    ) -> "JointStrength":
        """Strength of a subject; ``factor`` scales every peak moment (1 = the group mean)."""
        if not (0.3 <= factor <= 3.0):
            raise StrengthError(f"strength factor {factor!r} outside [0.3, 3.0]")
        if not (1.0 <= height_m <= 2.5 and 20.0 <= mass_kg <= 250.0):
            raise StrengthError(f"non-physical stature {height_m!r} m or mass {mass_kg!r} kg")
        table = np.stack([coefficients(m, sex, age) for m in JOINT_MOMENTS])
        return cls(sex, float(age), float(mass_kg), float(height_m), float(factor), table)

    @property
    def scale(self) -> float:
        return LEGS * self.factor * self.mass * G * self.height

    def peaks(self) -> dict[str, float]:
        """Peak isometric moment of both legs per joint moment [N m] (at the optimal angle)."""
        return {m: float(self.scale * self.table[i, 0]) for i, m in enumerate(JOINT_MOMENTS)}

    def maxima(self, angles: Array, rates: Array) -> Array:
        """Maximal moments (..., 6) in :data:`JOINT_MOMENTS` order [N m].

        ``angles`` (..., 3) = ankle dorsiflexion, knee flexion, hip flexion [rad] (0 upright);
        ``rates`` their time derivatives [rad/s]. A moment's concentric velocity is the rate at which
        it moves its joint (e.g. knee extension: minus the knee-flexion rate).
        """
        a = np.asarray(angles, dtype=float)
        r = np.asarray(rates, dtype=float)
        # joint angle and concentric velocity of each moment, Anderson et al.'s sign conventions
        theta = stack_last(a[..., 2], a[..., 2], a[..., 1], a[..., 1], a[..., 0], a[..., 0])
        omega = stack_last(-r[..., 2], r[..., 2], -r[..., 1], r[..., 1], -r[..., 0], r[..., 0])
        c = self.table
        ang = np.maximum(np.cos(c[:, 1] * (theta - c[:, 2])), MIN_ANGLE_FACTOR)
        ang = np.where(np.abs(c[:, 1] * (theta - c[:, 2])) < 0.5 * np.pi, ang, MIN_ANGLE_FACTOR)
        return self.scale * c[:, 0] * ang * velocity_factor(c[:, 3], c[:, 4], omega)

    def _moment(self, rows: list[int], angles: Array, omega: Array) -> Array:
        c = self.table[rows]
        arg = c[:, 1] * (angles - c[:, 2])
        ang = np.where(np.abs(arg) < 0.5 * np.pi, np.maximum(np.cos(arg), MIN_ANGLE_FACTOR), MIN_ANGLE_FACTOR)
        return self.scale * c[:, 0] * ang * velocity_factor(c[:, 3], c[:, 4], omega)

    def bounds(self, angles: Array, rates: Array) -> tuple[Array, Array]:
        """Lower and upper bounds (..., 3) on the model's ``tau = [tau_A, tau_K, tau_H]``.

        ``tau_A`` > 0 is plantarflexion, ``tau_K`` > 0 knee flexion, ``tau_H`` > 0 hip extension.
        Below: dorsiflexion, knee extension, hip flexion; above: plantarflexion, knee flexion, hip
        extension (each angle is the joint's own, so no reordering of ``angles`` is needed).
        """
        a = np.asarray(angles, dtype=float)
        r = np.asarray(rates, dtype=float)
        lo = -self._moment(_LOWER, a, r * _LOWER_SIGN)
        hi = self._moment(_UPPER, a, r * _UPPER_SIGN)
        return lo, hi


# rows of JOINT_MOMENTS bounding tau_A, tau_K, tau_H from below / above, and the sign turning each
# joint's rate (dorsiflexion, knee flexion, hip flexion) into that moment's concentric velocity
_LOWER = [5, 2, 1]
_UPPER = [4, 3, 0]
_LOWER_SIGN = np.array([1.0, -1.0, 1.0])
_UPPER_SIGN = np.array([-1.0, 1.0, -1.0])
