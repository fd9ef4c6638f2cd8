"""Three-link sagittal sit-to-stand model: shank, thigh and head-arms-trunk over fixed feet.

The model of Norman-Gerum & McPhee (Methods, "Biomechanical model construction"; Appendix,
eqs. 8-11): three rigid links in the sagittal plane on a foot fixed to the floor, joint damping
and passive elastic moments, a knee-extension limit, buttocks-chair contact as a Kelvin-Voigt
element with a gap and tanh-regularised friction. Both legs are lumped into one shank and one
thigh (masses doubled); the arms are crossed over the chest and belong to the HAT.

Coordinates (the papers' pair, DESIGN.md §3): origin at the ankle joint, x anterior, y up.
Generalised coordinates are absolute link angles ``theta = [th_shank, th_thigh, th_hat]``
measured counter-clockwise from the +x axis (upright = pi/2). Relative joint angles are
``phi = [th_shank, th_thigh - th_shank, th_hat - th_thigh]`` (ankle, knee flexion, hip);
joint moments ``tau = [tau_A, tau_K, tau_H]`` act counter-clockwise on the distal link.
Anatomical moments: ankle plantarflexion = tau_A, knee extension = -tau_K, hip extension = tau_H.
All functions broadcast over leading dimensions (time samples, trials).

References
----------
Norman-Gerum V., McPhee J. Constrained dynamic optimization of sit-to-stand motion driven by
Bezier curves. J. Biomech. Eng. (Methods; Appendix eqs. 8-11).
de Leva P. (1996) J. Biomech. 29(9):1223-1230 (segment parameters).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.synth.fast_stack import stack_last

from sts_monitor.core.body import anthropometrics as anth
from sts_monitor.core.synth import passive_moments as pm
from sts_monitor.core.synth.joint_strength import JointStrength
from sts_monitor.errors import StsMonitorError

G = 9.81
Array = NDArray[np.float64]


class ModelError(StsMonitorError):
    """Bad model parameters or an unreachable configuration."""


@dataclass(frozen=True)
class ThreeLinkBody:
    """Parameters of the three-link model of one subject (SI units, origin at the ankle)."""

    sex: str
    height: float
    mass: float
    lengths: Array  # shank (ankle-knee), thigh (knee-hip), HAT (hip-vertex) [m]
    masses: Array  # both shanks, both thighs, HAT incl. arms [kg]
    coms: Array  # CoM distance from the proximal joint along each link [m]
    inertias: Array  # about each link's CoM [kg m^2]
    trunk_length: float  # hip (MIDH) to C7 (CERV) [m]
    foot_mass: float  # both feet [kg]
    foot_com: tuple[float, float]  # foot CoM relative to the ankle [m]
    ankle_height: float  # ankle joint above the floor [m]
    heel: float  # heel (back of the support) relative to the ankle, negative [m]
    mtp: float  # ball of the foot (front of the support, "toe" marker) [m]
    toe_tip: float  # tip of the toes [m]
    strength: JointStrength
    buttock: tuple[float, float] = (-0.085, -0.02)  # contact point in the HAT frame (along, normal)
    waist: float = 0.10  # cable attachment above the hip along the HAT [m]
    seat_stiffness: float = 3.0e4  # Kelvin-Voigt buttocks [N/m]
    seat_damping: float = 1.5e3  # [N s/m]
    seat_friction: float = 0.4  # canvas on steel (Norman-Gerum & McPhee [34])
    seat_slip_velocity: float = 0.01  # tanh regularisation velocity [m/s]
    foot_friction: float = 0.6  # skin/sole on the floor
    joint_damping: Array = field(default_factory=lambda: np.array([1.0, 1.0, 1.0]))  # [N m s/rad]
    knee_limit_stiffness: float = 2.0e3  # [N m/rad], acts when the knee hyperextends
    knee_limit_damping: float = 20.0  # [N m s/rad]

    @property
    def foot_length(self) -> float:
        return self.toe_tip - self.heel

    def with_strength_factor(self, factor: float) -> "ThreeLinkBody":
        """The same body with its maximal joint moments scaled by ``factor``."""
        st = self.strength
        return replace(self, strength=JointStrength.for_subject(self.sex, self.height, self.mass, st.age, factor))

    def strength_bounds(self, theta: Array, dtheta: Array) -> tuple[Array, Array]:
        """Bounds (lo, hi), each (..., 3), on the active ``tau`` at a state (Anderson et al. 2007)."""
        ang = stack_last(0.5 * np.pi - theta[..., 0], theta[..., 1] - theta[..., 0], theta[..., 1] - theta[..., 2])
        rate = stack_last(-dtheta[..., 0], dtheta[..., 1] - dtheta[..., 0], dtheta[..., 1] - dtheta[..., 2])
        return self.strength.bounds(ang, rate)


def make_body(sex: str, height_m: float, mass_kg: float, strength_factor: float = 1.0, age: float = 25.0
              ) -> ThreeLinkBody:
    """Build a :class:`ThreeLinkBody` from de Leva's tables for a subject.

    Parameters
    ----------
    sex : {"F", "M"}
    height_m, mass_kg : float
        Stature [m] and body mass [kg].
    strength_factor : float
        Multiplies the maximal joint moments of Anderson et al. 2007 (1 = the mean of the subject's
        sex and age group).
    age : float
        Age [years] (strength by age group; Holmes et al.'s subjects were 18-32).

    Returns
    -------
    ThreeLinkBody
    """
    if not (0.3 <= strength_factor <= 3.0):
        raise ModelError(f"strength_factor={strength_factor!r} outside [0.3, 3.0]")
    seg = {s: anth.scaled_segment(s, sex, height_m, mass_kg) for s in anth.SEGMENTS}
    shank, thigh, trunk, head = seg["shank"], seg["thigh"], seg["trunk"], seg["head"]
    # shank CoM from the knee in de Leva; the link runs ankle -> knee.
    l1, l2 = shank.length, thigh.length
    c1 = l1 - shank.com
    c2 = l2 - thigh.com  # thigh CoM from the hip in de Leva; link runs knee -> hip
    # HAT = trunk (MIDH..CERV, CoM from CERV) + head (CERV..VERT, CoM from VERT) + crossed arms
    lt, lh = trunk.length, head.length
    parts = [
        (trunk.mass, lt - trunk.com, trunk.inertia),
        (head.mass, lt + (lh - head.com), head.inertia),
    ]
    for arm in ("upper_arm", "forearm", "hand"):
        parts.append((2 * seg[arm].mass, 0.72 * lt, 2 * seg[arm].inertia))
    m3 = sum(p[0] for p in parts)
    c3 = sum(p[0] * p[1] for p in parts) / m3
    i3 = sum(p[2] + p[0] * (p[1] - c3) ** 2 for p in parts)
    foot = seg["foot"]
    fr = anth.foot_geometry_fractions()
    fl = foot.length
    ah = anth.ankle_height_fraction() * height_m
    foot_com_x = fl * (fr["heel"] + anth.segment_com_fraction("foot", sex))
    return ThreeLinkBody(
        sex=sex,
        height=float(height_m),
        mass=float(mass_kg),
        lengths=np.array([l1, l2, lt + lh]),
        masses=np.array([2 * shank.mass, 2 * thigh.mass, m3]),
        coms=np.array([c1, c2, c3]),
        inertias=np.array([2 * shank.inertia, 2 * thigh.inertia, i3]),
        trunk_length=lt,
        foot_mass=2 * foot.mass,
        foot_com=(foot_com_x, -0.5 * ah),
        ankle_height=ah,
        heel=fr["heel"] * fl,
        mtp=fr["mtp"] * fl,
        toe_tip=fr["toe_tip"] * fl,
        strength=JointStrength.for_subject(sex, height_m, mass_kg, age, strength_factor),
    )


# ---------------------------------------------------------------------------------------------
# kinematics


def _e(th: Array) -> Array:
    return stack_last(np.cos(th), np.sin(th))


def _ep(th: Array) -> Array:
    return stack_last(-np.sin(th), np.cos(th))


def _coeffs(body: ThreeLinkBody) -> Array:
    l1, l2, _ = body.lengths
    c1, c2, c3 = body.coms
    return np.array([[c1, 0.0, 0.0], [l1, c2, 0.0], [l1, l2, c3]])


def joint_positions(body: ThreeLinkBody, theta: Array) -> dict[str, Array]:
    """Knee, hip, C7 (shoulder level), head vertex, buttock and waist points [m], shape (..., 2)."""
    theta = np.asarray(theta, dtype=float)
    e = _e(theta)
    l1, l2, l3 = body.lengths
    knee = l1 * e[..., 0, :]
    hip = knee + l2 * e[..., 1, :]
    e3 = e[..., 2, :]
    n3 = stack_last(np.sin(theta[..., 2]), -np.cos(theta[..., 2]))
    return {
        "ankle": np.zeros_like(knee),
        "knee": knee,
        "hip": hip,
        "c7": hip + body.trunk_length * e3,
        "head": hip + l3 * e3,
        "buttock": hip + body.buttock[0] * e3 + body.buttock[1] * n3,
        "waist": hip + body.waist * e3,
    }


def segment_coms(body: ThreeLinkBody, theta: Array) -> Array:
    """CoM of each link, shape (..., 3, 2)."""
    return np.einsum("ij,...jk->...ik", _coeffs(body), _e(np.asarray(theta, dtype=float)))


def com_state(body: ThreeLinkBody, theta: Array, dtheta: Array, ddtheta: Array) -> tuple[Array, Array, Array]:
    """Position, velocity and acceleration of the CoM of the three links, each (..., 2).

    The feet are excluded, as in the 3-segment CoM of Holmes et al. 2020 §2.1.2.
    """
    aw = (body.masses / body.masses.sum()) @ _coeffs(body)  # (3,) weight of each angle's unit vector
    c, s = np.cos(theta), np.sin(theta)
    w2 = dtheta**2
    pos = stack_last(np.sum(aw * c, axis=-1), np.sum(aw * s, axis=-1))
    vel = stack_last(np.sum(aw * -s * dtheta, axis=-1), np.sum(aw * c * dtheta, axis=-1))
    acc = stack_last(np.sum(aw * (-s * ddtheta - c * w2), axis=-1), np.sum(aw * (c * ddtheta - s * w2), axis=-1))
    return pos, vel, acc


def leg_inverse_kinematics(body: ThreeLinkBody, hip: Array) -> tuple[Array, Array, Array]:
    """Shank and thigh angles that put the hip at ``hip`` (relative to the ankle), knee forward.

    Returns ``(th_shank, th_thigh, reach_error)``; ``reach_error`` is eq. 11's excursion beyond
    the workspace ``l_t + l_l`` (zero inside). Unreachable points are projected onto a sphere
    slightly inside the workspace so the angles stay defined.
    """
    l1, l2 = body.lengths[0], body.lengths[1]
    hip = np.asarray(hip, dtype=float)
    d = np.hypot(hip[..., 0], hip[..., 1])
    err = np.maximum(d - (l1 + l2), 0.0)
    dmax = (l1 + l2) * (1.0 - 1e-6)
    dmin = abs(l1 - l2) + 1e-3
    dc = np.clip(d, dmin, dmax)
    beta = np.arctan2(hip[..., 1], hip[..., 0])
    cos_a = (l1 * l1 + dc * dc - l2 * l2) / (2.0 * l1 * dc)
    alpha = np.arccos(np.clip(cos_a, -1.0, 1.0))
    th1 = beta - alpha
    knee = l1 * stack_last(np.cos(th1), np.sin(th1))
    hipc = stack_last(dc * np.cos(beta), dc * np.sin(beta))
    th2 = np.arctan2(hipc[..., 1] - knee[..., 1], hipc[..., 0] - knee[..., 0])
    th2 = np.where(th2 < 0.0, th2 + 2 * np.pi, th2)
    return th1, th2, err


def controls_to_joint_space(
    body: ThreeLinkBody, x: Array, dx: Array, ddx: Array
) -> tuple[Array, Array, Array, Array]:
    """Map the controls (hip X, hip Y, HAT angle) and their time derivatives to ``theta``.

    Parameters
    ----------
    x, dx, ddx : array (..., 3)
        ``[X, Y, th_hat]``, their first and second time derivatives.

    Returns
    -------
    theta, dtheta, ddtheta : array (..., 3)
    reach_error : array (...)
        Workspace error of eq. 11.
    """
    th1, th2, err = leg_inverse_kinematics(body, x[..., :2])
    l1, l2 = body.lengths[0], body.lengths[1]
    c1, s1, c2, s2 = np.cos(th1), np.sin(th1), np.cos(th2), np.sin(th2)
    # d hip / d [th1, th2] = [[-l1 s1, -l2 s2], [l1 c1, l2 c2]]
    j00, j01, j10, j11 = -l1 * s1, -l2 * s2, l1 * c1, l2 * c2
    det = j00 * j11 - j01 * j10
    det = np.where(np.abs(det) < 1e-6, np.copysign(1e-6, det + 1e-300), det)
    vx, vy = dx[..., 0], dx[..., 1]
    w1 = (j11 * vx - j01 * vy) / det
    w2 = (-j10 * vx + j00 * vy) / det
    # hip acceleration minus the centripetal part, then the same inverse
    ax = ddx[..., 0] + l1 * c1 * w1**2 + l2 * c2 * w2**2
    ay = ddx[..., 1] + l1 * s1 * w1**2 + l2 * s2 * w2**2
    a1 = (j11 * ax - j01 * ay) / det
    a2 = (-j10 * ax + j00 * ay) / det
    theta = stack_last(th1, th2, x[..., 2])
    dtheta = stack_last(w1, w2, dx[..., 2])
    ddtheta = stack_last(a1, a2, ddx[..., 2])
    return theta, dtheta, ddtheta, err


def relative_angles(theta: Array) -> Array:
    """``phi = [ankle, knee flexion, hip]`` from absolute angles."""
    return stack_last(theta[..., 0], theta[..., 1] - theta[..., 0], theta[..., 2] - theta[..., 1])


def anatomical_angles_deg(theta: Array) -> Array:
    """Ankle dorsiflexion, knee flexion and hip flexion [deg] (0 when standing upright)."""
    th = np.asarray(theta, dtype=float)
    return np.degrees(
        stack_last(np.pi / 2 - th[..., 0], th[..., 1] - th[..., 0], th[..., 1] - th[..., 2])
    )


def anatomical_moments(tau: Array) -> Array:
    """Ankle plantarflexion, knee extension and hip extension moments [N m]."""
    tau = np.asarray(tau, dtype=float)
    return stack_last(tau[..., 0], -tau[..., 1], tau[..., 2])


# ---------------------------------------------------------------------------------------------
# dynamics


_MASS_CONSTANTS: dict[int, tuple[ThreeLinkBody, Array, Array]] = {}


def _mass_constants(body: ThreeLinkBody) -> tuple[Array, Array, Array]:
    """``mab[j, k] = sum_i m_i a_ij a_ik``, ``mv_j = sum_i m_i a_ij`` and the inertias (3,), cached per body."""
    hit = _MASS_CONSTANTS.get(id(body))
    if hit is None or hit[0] is not body:
        a = _coeffs(body)
        hit = (body, np.einsum("i,ij,ik->jk", body.masses, a, a), body.masses @ a)
        if len(_MASS_CONSTANTS) > 256:
            _MASS_CONSTANTS.clear()
        _MASS_CONSTANTS[id(body)] = hit
    return hit[1], hit[2], body.inertias


def _mass_entries(body: ThreeLinkBody, theta: Array, dtheta: Array) -> tuple[tuple[Array, ...], Array]:
    """The six distinct entries ``(M00, M01, M02, M11, M12, M22)`` of the mass matrix and the bias ``h``.

    Only the three angle differences enter: ``M_jk = mab_jk cos(th_k - th_j)`` off the diagonal,
    ``h_j = -sum_k mab_jk sin(th_k - th_j) w_k^2 + g mv_j cos(th_j)``.
    """
    mab, mv, inertia = _mass_constants(body)
    th = np.asarray(theta, dtype=float)
    w2 = np.asarray(dtheta, dtype=float) ** 2
    d01, d02, d12 = th[..., 1] - th[..., 0], th[..., 2] - th[..., 0], th[..., 2] - th[..., 1]
    c01, c02, c12 = np.cos(d01), np.cos(d02), np.cos(d12)
    s01, s02, s12 = np.sin(d01), np.sin(d02), np.sin(d12)
    ones = np.ones_like(d01)
    entries = (ones * (mab[0, 0] + inertia[0]), mab[0, 1] * c01, mab[0, 2] * c02,
               ones * (mab[1, 1] + inertia[1]), mab[1, 2] * c12, ones * (mab[2, 2] + inertia[2]))
    gc = G * mv * np.cos(th)
    h0 = -(mab[0, 1] * s01 * w2[..., 1] + mab[0, 2] * s02 * w2[..., 2]) + gc[..., 0]
    h1 = -(-mab[0, 1] * s01 * w2[..., 0] + mab[1, 2] * s12 * w2[..., 2]) + gc[..., 1]
    h2 = -(-mab[0, 2] * s02 * w2[..., 0] - mab[1, 2] * s12 * w2[..., 1]) + gc[..., 2]
    return entries, stack_last(h0, h1, h2)


def mass_matrix_and_bias(body: ThreeLinkBody, theta: Array, dtheta: Array) -> tuple[Array, Array]:
    """Mass matrix ``M`` (..., 3, 3) and bias ``h`` (..., 3): ``M th'' + h = Q``.

    ``h`` holds the centripetal and gravity terms for absolute angles.
    """
    (m00, m01, m02, m11, m12, m22), h = _mass_entries(body, theta, dtheta)
    mm = np.stack([stack_last(m00, m01, m02), stack_last(m01, m11, m12), stack_last(m02, m12, m22)], -2)
    return mm, h


def _mass_times(entries: tuple[Array, ...], v: Array) -> Array:
    m00, m01, m02, m11, m12, m22 = entries
    v0, v1, v2 = v[..., 0], v[..., 1], v[..., 2]
    return stack_last(m00 * v0 + m01 * v1 + m02 * v2, m01 * v0 + m11 * v1 + m12 * v2, m02 * v0 + m12 * v1 + m22 * v2)


def _solve_mass(entries: tuple[Array, ...], q: Array) -> Array:
    """Solve ``M x = q`` for the symmetric 3 x 3 mass matrices by Cramer's rule."""
    a, b, c, e, f, i = entries
    co0, co1, co2 = e * i - f * f, f * c - b * i, b * f - e * c
    det = a * co0 + b * co1 + c * co2
    q0, q1, q2 = q[..., 0], q[..., 1], q[..., 2]
    x0 = (q0 * co0 + q1 * co1 + q2 * co2) / det
    x1 = (q0 * co1 + q1 * (a * i - c * c) + q2 * (b * c - a * f)) / det
    x2 = (q0 * co2 + q1 * (b * c - a * f) + q2 * (a * e - b * b)) / det
    return stack_last(x0, x1, x2)


def _link_momentum_rate(body: ThreeLinkBody, theta: Array, dtheta: Array, ddtheta: Array) -> Array:
    """``sum_i m_i a_i`` (..., 2): the rate of linear momentum of the three links."""
    _, mv, _ = _mass_constants(body)
    c, s = np.cos(theta), np.sin(theta)
    w2 = dtheta**2
    ax = np.sum(mv * (-s * ddtheta - c * w2), axis=-1)
    ay = np.sum(mv * (c * ddtheta - s * w2), axis=-1)
    return stack_last(ax, ay)


def _point_jacobian_t(body: ThreeLinkBody, theta: Array, along: float, normal: float) -> Array:
    """Transpose Jacobian (..., 3, 2) of the HAT-fixed point ``hip + along e3 + normal n3``."""
    l1, l2 = body.lengths[0], body.lengths[1]
    j1 = l1 * _ep(theta[..., 0])
    j2 = l2 * _ep(theta[..., 1])
    j3 = along * _ep(theta[..., 2]) + normal * _e(theta[..., 2])
    return np.stack([j1, j2, j3], axis=-2)


def _point_velocity(jt: Array, dtheta: Array) -> Array:
    return np.sum(jt * dtheta[..., :, None], axis=-2)


def _point_generalized(jt: Array, force: Array) -> Array:
    """Generalised forces ``J^T F`` (..., 3) of a force (..., 2) at a point with transpose Jacobian ``jt``."""
    return np.sum(jt * force[..., None, :], axis=-1)


def seat_force(body: ThreeLinkBody, theta: Array, dtheta: Array, seat_height: float | Array) -> tuple[Array, Array]:
    """Buttocks-chair contact force on the body (..., 2) and its generalised forces ``J^T F`` (..., 3).

    Kelvin-Voigt element with a gap (force only while the buttock point is below the seat
    surface, never pulling), tanh-regularised Coulomb friction (Norman-Gerum & McPhee, Methods).
    ``seat_height`` is the seat surface above the floor [m]. The buttock point is
    ``hip + a e3 + n n3`` with ``(a, n) = body.buttock``, ``e3 = (c3, s3)``, ``n3 = (s3, -c3)``.
    """
    th = np.asarray(theta, dtype=float)
    w = np.asarray(dtheta, dtype=float)
    l1, l2 = body.lengths[0], body.lengths[1]
    along, normal = body.buttock
    c, s = np.cos(th), np.sin(th)
    c1, c2, c3, s1, s2, s3 = c[..., 0], c[..., 1], c[..., 2], s[..., 0], s[..., 1], s[..., 2]
    y = l1 * s1 + l2 * s2 + along * s3 - normal * c3
    # columns of the Jacobian of the buttock point: d/d th_i
    j1x, j1y = -l1 * s1, l1 * c1
    j2x, j2y = -l2 * s2, l2 * c2
    j3x, j3y = -along * s3 + normal * c3, along * c3 + normal * s3
    vx = j1x * w[..., 0] + j2x * w[..., 1] + j3x * w[..., 2]
    vy = j1y * w[..., 0] + j2y * w[..., 1] + j3y * w[..., 2]
    pen = (seat_height - body.ankle_height) - y
    fn = np.where(pen > 0.0, body.seat_stiffness * pen - body.seat_damping * vy, 0.0)
    fn = np.maximum(fn, 0.0)
    ft = -body.seat_friction * fn * np.tanh(vx / body.seat_slip_velocity)
    gen = stack_last(j1x * ft + j1y * fn, j2x * ft + j2y * fn, j3x * ft + j3y * fn)
    return stack_last(ft, fn), gen


def passive_moments(body: ThreeLinkBody, theta: Array, dtheta: Array) -> Array:
    """Passive joint moments (..., 3) in the ``tau`` convention: elasticity, damping, knee limit.

    Elastic moments: Riener & Edrich (1999) for both legs (:mod:`passive_moments`), as Norman-Gerum &
    McPhee; viscous joint damping ``joint_damping``; the knee-extension limit (a stiff spring once
    the knee hyperextends; Norman-Gerum & McPhee constrain the knee from extending beyond straight).
    """
    th = np.asarray(theta, dtype=float)
    w = np.asarray(dtheta, dtype=float)
    b = body.joint_damping
    tau = pm.elastic_moments(th)  # a new array: the other terms are added in place
    dknee = w[..., 1] - w[..., 0]
    tau[..., 0] -= b[0] * w[..., 0]
    tau[..., 1] -= b[1] * dknee
    tau[..., 2] -= b[2] * (w[..., 2] - w[..., 1])
    knee = th[..., 1] - th[..., 0]
    tau[..., 1] += np.where(knee < 0.0, -body.knee_limit_stiffness * knee
                            - body.knee_limit_damping * np.minimum(dknee, 0.0), 0.0)
    return tau


def torques_to_generalized(tau: Array) -> Array:
    """Generalised forces of joint moments for absolute angles: ``[tA - tK, tK - tH, tH]``."""
    return stack_last(tau[..., 0] - tau[..., 1], tau[..., 1] - tau[..., 2], tau[..., 2])


def generalized_to_torques(q: Array) -> Array:
    """Inverse of :func:`torques_to_generalized`."""
    return stack_last(q[..., 0] + q[..., 1] + q[..., 2], q[..., 1] + q[..., 2], q[..., 2])


def cable_generalized(body: ThreeLinkBody, theta: Array, force: Array) -> Array:
    """Generalised forces of a force (..., 2) applied at the waist belt."""
    th = np.asarray(theta, dtype=float)
    f = np.asarray(force, dtype=float)
    fx, fy = f[..., 0], f[..., 1]
    c, s = np.cos(th), np.sin(th)
    l1, l2, a = body.lengths[0], body.lengths[1], body.waist
    return stack_last(l1 * (-s[..., 0] * fx + c[..., 0] * fy), l2 * (-s[..., 1] * fx + c[..., 1] * fy),
                      a * (-s[..., 2] * fx + c[..., 2] * fy))


@dataclass
class InverseDynamicsResult:
    """Outputs of :func:`inverse_dynamics`; arrays over the leading (time) dimensions."""

    tau: Array  # active joint moments (..., 3), tau convention
    tau_total: Array  # active + passive
    seat: Array  # seat force on the body (..., 2)
    ankle_reaction: Array  # force of the feet on the shanks (..., 2)
    normal: Array  # ground normal force on the feet (...)
    friction: Array  # ground friction force on the feet (...)
    cop: Array  # centre of pressure relative to the ankle (...)
    error_lift: Array
    error_slip: Array
    error_tip: Array


def inverse_dynamics(
    body: ThreeLinkBody,
    theta: Array,
    dtheta: Array,
    ddtheta: Array,
    seat_height: float,
    cable: Array | None = None,
) -> InverseDynamicsResult:
    """Joint moments of a prescribed motion and the foot's static-equilibrium errors.

    The foot is treated as a free body (Norman-Gerum & McPhee, Appendix, Fig. 10): from the
    ankle reaction and moment, the ground normal force ``N``, friction ``F_f`` and centre of
    pressure ``r_N`` follow; the errors are eq. 8 (lift, ``|N|`` when ``N < 0``), eq. 9 (slip,
    ``|F_f| - mu N`` when positive) and eq. 10 (tip, excursion of ``r_N`` beyond the ball of the
    foot or the heel).
    """
    theta = np.asarray(theta, dtype=float)
    entries, h = _mass_entries(body, theta, dtheta)
    fseat, qseat = seat_force(body, theta, dtheta, seat_height)
    q = _mass_times(entries, ddtheta) + h - qseat
    fext = fseat.copy()
    if cable is not None:
        cable = np.broadcast_to(np.asarray(cable, dtype=float), fseat.shape)
        q = q - cable_generalized(body, theta, cable)
        fext = fext + cable
    tau_total = generalized_to_torques(q)
    tau = tau_total - passive_moments(body, theta, dtheta)
    # Newton for the three links: R + F_ext - sum m g = sum m a
    r = _link_momentum_rate(body, theta, dtheta, ddtheta) - fext
    r[..., 1] += body.masses.sum() * G
    return _foot_equilibrium(body, tau, tau_total, fseat, r)


def _foot_equilibrium(
    body: ThreeLinkBody, tau: Array, tau_total: Array, fseat: Array, r: Array
) -> InverseDynamicsResult:
    mf = body.foot_mass
    fx, fy = body.foot_com
    n = mf * G + r[..., 1]
    ff = r[..., 0]
    nsafe = np.where(np.abs(n) < 1e-6, 1e-6, n)
    cop = (tau_total[..., 0] + fx * mf * G - body.ankle_height * ff) / nsafe
    err_l = np.where(n < 0.0, np.abs(n), 0.0)
    err_s = np.maximum(np.abs(ff) - body.foot_friction * np.maximum(n, 0.0), 0.0)
    err_t = np.where(cop > body.mtp, cop - body.mtp, np.where(cop < body.heel, cop - body.heel, 0.0))
    err_t = np.where(n > 0.0, err_t, 0.0)
    return InverseDynamicsResult(tau, tau_total, fseat, r, n, ff, cop, err_l, err_s, err_t)


def forward_accelerations(
    body: ThreeLinkBody,
    theta: Array,
    dtheta: Array,
    tau: Array,
    seat_height: float | Array,
    cable: Array | None = None,
) -> tuple[Array, Array]:
    """Link angular accelerations under active moments ``tau`` (forward dynamics).

    Returns ``(ddtheta, seat_force)``.
    """
    entries, h = _mass_entries(body, theta, dtheta)
    fseat, qseat = seat_force(body, theta, dtheta, seat_height)
    q = torques_to_generalized(tau + passive_moments(body, theta, dtheta)) - h + qseat
    if cable is not None:
        q = q + cable_generalized(body, theta, cable)
    return _solve_mass(entries, q), fseat


def foot_loads(
    body: ThreeLinkBody,
    theta: Array,
    dtheta: Array,
    ddtheta: Array,
    tau: Array,
    seat: Array,
    cable: Array | None = None,
) -> InverseDynamicsResult:
    """Foot equilibrium for a simulated state (forces known, accelerations from the integrator)."""
    fext = seat if cable is None else seat + cable
    r = _link_momentum_rate(body, theta, dtheta, ddtheta) - fext
    r[..., 1] += body.masses.sum() * G
    tau_total = tau + passive_moments(body, theta, dtheta)
    return _foot_equilibrium(body, tau, tau_total, seat, r)
