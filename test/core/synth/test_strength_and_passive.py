"""Joint strength (Anderson et al. 2007) and passive moments (Riener & Edrich 1999) on hand-checked cases."""

import numpy as np
import pytest

from sts_monitor.core.synth import joint_strength as js
from sts_monitor.core.synth import passive_moments as pm
from sts_monitor.core.synth import three_link_model as tlm


def test_riener_edrich_at_hand_checked_postures():
    # all joints at 0 deg: e^1.4655 - e^1.3403 + 8.072 etc., evaluated by hand
    m_h, m_k, m_a = pm.riener_edrich_per_leg(0.0, 0.0, 0.0)
    assert m_h == pytest.approx(8.5815, abs=1e-3)
    assert m_k == pytest.approx(10.4181, abs=1e-3)
    assert m_a == pytest.approx(6.3869, abs=1e-3)
    # seated-like: hip and knee flexed 90 deg, ankle 20 deg dorsiflexed (plantarflexion -20)
    m_h, m_k, m_a = pm.riener_edrich_per_leg(90.0, 90.0, -20.0)
    assert m_h == pytest.approx(0.2977, abs=1e-3)
    assert m_k == pytest.approx(-0.8327, abs=1e-3)
    assert m_a == pytest.approx(7.2656, abs=1e-3)


def test_passive_moments_resist_the_ends_of_the_range_in_the_model_convention():
    up = np.array([np.pi / 2, np.pi / 2, np.pi / 2])
    tau = pm.elastic_moments(up)
    # upright: flexion moments at hip and knee, plantarflexion at the ankle (both legs)
    assert tau[0] == pytest.approx(2 * 6.3869, abs=1e-2)  # tau_A = plantarflexion
    assert tau[1] == pytest.approx(2 * 10.4181, abs=1e-2)  # tau_K = knee flexion
    assert tau[2] == pytest.approx(-2 * 8.5815, abs=1e-2)  # tau_H = hip extension = -flexion
    # deep hip flexion (trunk far forward) is resisted by an extension moment
    deep = np.array([np.pi / 2, np.pi, np.radians(50.0)])  # thigh horizontal, hip flexed 130 deg
    assert pm.elastic_moments(deep)[2] > 0.0
    # hyperextending the knee is resisted by a flexion moment that grows fast
    straight = pm.elastic_moments(np.array([np.pi / 2, np.pi / 2, np.pi / 2]))[1]
    hyper = pm.elastic_moments(np.array([np.pi / 2, np.pi / 2 - np.radians(5.0), np.pi / 2 - np.radians(5.0)]))[1]
    assert hyper > 1.5 * straight
    assert np.isfinite(pm.elastic_moments(np.array([0.0, 6.0, -6.0]))).all()


def test_anderson_strength_peak_and_velocity_factor():
    s = js.JointStrength.for_subject("M", 1.75, 70.0, age=21.5)
    # young men, knee extension: c1 = 0.163 of m g H per leg, peak at c3 = 1.133 rad of knee flexion
    assert s.peaks()["knee_extension"] == pytest.approx(0.163 * 70 * 9.81 * 1.75 * 2, rel=1e-9)
    c4, c5 = 1.517, 3.952
    assert float(js.velocity_factor(c4, c5, 0.0)) == pytest.approx(1.0)
    assert float(js.velocity_factor(c4, c5, c4)) == pytest.approx(0.75)
    assert float(js.velocity_factor(c4, c5, c5)) == pytest.approx(0.5)
    assert float(js.velocity_factor(c4, c5, -2.0)) == 1.0  # eccentric: held at 1
    assert float(js.velocity_factor(c4, c5, 2 * c4 * c5 / (3 * c4 - c5) + 1.0)) == 0.0
    angles = np.array([0.0, 1.133, 0.5])
    m = s.maxima(angles, np.zeros(3))
    assert m[2] == pytest.approx(s.peaks()["knee_extension"], rel=1e-9)
    # extending the knee at c4 rad/s (knee-flexion rate -c4): 75 % of the isometric moment
    m_fast = s.maxima(angles, np.array([0.0, -c4, 0.0]))
    assert m_fast[2] == pytest.approx(0.75 * m[2], rel=1e-9)
    assert m_fast[3] == pytest.approx(m[3], rel=1e-9)  # the flexors lengthen: no loss


def test_strength_bounds_signs_follow_the_model_convention():
    body = tlm.make_body("F", 1.65, 60.0)
    seated = np.array([np.pi / 2 - np.radians(14.0), np.pi, np.radians(84.0)])
    lo, hi = body.strength_bounds(seated, np.zeros(3))
    assert np.all(lo < 0.0) and np.all(hi > 0.0)
    m = body.strength.maxima(tlm.anatomical_angles_deg(seated) * np.pi / 180, np.zeros(3))
    assert hi[0] == pytest.approx(m[4]) and lo[0] == pytest.approx(-m[5])  # ankle: plantar / dorsi
    assert hi[1] == pytest.approx(m[3]) and lo[1] == pytest.approx(-m[2])  # knee: flexion / extension
    assert hi[2] == pytest.approx(m[0]) and lo[2] == pytest.approx(-m[1])  # hip: extension / flexion


def test_strength_by_sex_and_age_and_refusals():
    young = js.JointStrength.for_subject("F", 1.6, 60.0, age=21.5).peaks()
    old = js.JointStrength.for_subject("F", 1.6, 60.0, age=70.0).peaks()
    assert old["knee_extension"] < young["knee_extension"]
    mid = js.coefficients("knee_extension", "F", 40.75)  # halfway between the young and middle groups
    assert mid[0] == pytest.approx(0.5 * (0.159 + 0.128))
    with pytest.raises(js.StrengthError, match="sex"):
        js.coefficients("knee_extension", "X", 30.0)
    with pytest.raises(js.StrengthError, match="unknown joint moment"):
        js.coefficients("elbow", "F", 30.0)
    with pytest.raises(js.StrengthError, match="age"):
        js.JointStrength.for_subject("F", 1.6, 60.0, age=5.0)


@pytest.mark.parametrize("sex,height,mass", [
    ("F", 1.50, 45.0), ("F", 1.50, 72.0), ("F", 1.65, 60.0), ("M", 1.6256, 53.8),
    ("M", 1.90, 65.0), ("M", 1.90, 110.0), ("M", 1.9558, 80.0),
])
def test_seated_posture_keeps_the_feet_loaded_for_adults_of_every_size(sex, height, mass):
    # 5th-95th percentile adult statures (1.50-1.90 m) and masses (45-110 kg), and Holmes's S07 and S09;
    # the stool at thighs-horizontal and 5 cm off it
    from sts_monitor.core.synth import motion as mot
    from sts_monitor.core.synth import seated_posture as spos

    body = tlm.make_body(sex, height, mass)
    for seat in np.array([-0.05, 0.0, 0.05]) + mot.thighs_horizontal_seat_height(body):
        post = mot.default_postures(body, seat)
        y = spos.seated_hip_height(body, post, seat)
        x = np.array([[post.x_sit, y, post.hat_sit]])
        th, dth, ddth, _ = tlm.controls_to_joint_space(body, x, 0 * x, 0 * x)
        d = tlm.inverse_dynamics(body, th, dth, ddth, seat)
        w = body.mass * tlm.G
        assert d.normal[0] >= spos.MIN_FOOT_LOAD * w - 1e-6
        assert d.seat[0, 1] > 0.3 * w  # the seat carries the trunk
        assert body.heel < d.cop[0] < body.mtp
