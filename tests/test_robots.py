"""Tests of the robot models: closed forms, finite differences, identities, published numbers.

Every quantity of `Robot` comes from Pinocchio; these tests check it against something
computed another way: the textbook two-link M(q) and g(q), finite differences of the
forward kinematics, the DH table of the LBR iiwa, MuJoCo's reading of the same URDF,
and the numbers printed in the sources the iiwa URDF cites.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from impedance_synth.core.errors import DimensionError, SpecError, UnknownFrameError
from impedance_synth.robots import from_urdf, iiwa14, panda, planar_2link
from paths import ROOT

# --------------------------------------------------------------------------- tolerances
#: Standard gravity, m/s² (ISO 80000-3), the value the closed forms below use.
G0 = 9.80665
#: Closed form against Pinocchio (double-precision round-off only).
TOL_CLOSED_FORM = 1e-10
#: Central-difference step, rad, and the resulting tolerance (O(h²) truncation + round-off / h).
H_FD = 1e-6
TOL_FD = 1e-7
#: J̇ and Ṁ are differences of Pinocchio outputs along q̇ (|q̇| ~ 1 rad/s).
TOL_FD_RATE = 1e-6
#: Two independent parsers / formulations of the same model (MuJoCo, DH) agree to round-off.
TOL_CROSS = 1e-9
#: Larby & Forni, §V-B, print the flange position at q* to the centimetre.
TOL_PAPER_FLANGE = 0.01  # m
#: ... and the elbow height to one decimal: half a unit of the last printed digit.
TOL_PAPER_ELBOW = 0.05  # m

URDF_IIWA = ROOT / "impedance_synth" / "robots" / "data" / "iiwa14.urdf"

#: Larby & Forni, §V-B: synthesis pose q* and the flange and elbow parts of r = h_c(q*).
Q_STAR = np.array([0.0, 0.5, 0.0, -1.5708, 0.0, -0.5, 0.0])
R_FLANGE_PAPER = np.array([0.68, 0.0, 0.54])
Z_ELBOW_PAPER = 0.7

#: KUKA LBR iiwa 14 R820 specification: DH distances along the arm, m.
IIWA_D = np.array([0.36, 0.0, 0.42, 0.0, 0.40, 0.0, 0.126])
#: Twists of the classical DH table of the LBR iiwa (axes alternately at ∓90°), rad.
IIWA_ALPHA = np.deg2rad([-90.0, 90.0, 90.0, -90.0, -90.0, 90.0, 0.0])
#: KUKA specification: ranges of motion A1..A7, degrees (symmetric, ±).
IIWA_RANGE_DEG = np.array([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0])
#: KUKA LBR iiwa brochure, axis data of the iiwa 14 R820: max. velocity (°/s) and torque (N·m).
IIWA_VEL_DEG = np.array([85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0])
IIWA_EFFORT = np.array([320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0])
#: Drake's iiwa 14 description (iiwa14_no_collision.urdf): link masses, kg.
IIWA_MASSES = {
    "iiwa_link_0": 5.0,
    "iiwa_link_1": 5.76,
    "iiwa_link_2": 6.35,
    "iiwa_link_3": 3.5,
    "iiwa_link_4": 3.5,
    "iiwa_link_5": 3.5,
    "iiwa_link_6": 1.8,
    "iiwa_link_7": 1.2,
}


@pytest.fixture(scope="module")
def robots():
    return {"planar_2link": planar_2link(), "panda": panda(), "iiwa14": iiwa14()}


def _random_q(robot, rng, k):
    """k configurations drawn uniformly inside the joint limits (finite for every model here)."""
    return rng.uniform(robot.lower_limits, robot.upper_limits, size=(k, robot.n))


# ============================================================ planar 2-link: closed forms
PLANAR_PARAMS = [
    (1.0, 1.0, 3.0, 3.0),  # Larby & Forni §V-A
    (0.5, 0.8, 1.2, 0.4),
    (2.0, 0.3, 0.7, 5.0),
]


def _planar_closed_form(q, l1, l2, m1, m2, rod):
    """M(q) and g(q) of the planar 2R arm, gravity along -y.

    Link i has its mass m_i at lc_i from its joint and rotational inertia I_i about its centre
    of mass: point masses lc_i = l_i, I_i = 0; uniform rods lc_i = l_i/2, I_i = m_i l_i²/12.
    """
    lc1, lc2 = (l1 / 2, l2 / 2) if rod else (l1, l2)
    I1, I2 = (m1 * l1**2 / 12, m2 * l2**2 / 12) if rod else (0.0, 0.0)
    c2 = math.cos(q[1])
    M11 = m1 * lc1**2 + I1 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I2
    M12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    M22 = m2 * lc2**2 + I2
    M = np.array([[M11, M12], [M12, M22]])
    # U = m1 g0 y1 + m2 g0 y2 with y1 = lc1 sin q1, y2 = l1 sin q1 + lc2 sin(q1 + q2); g = ∂U/∂q
    c1, c12 = math.cos(q[0]), math.cos(q[0] + q[1])
    g = G0 * np.array([(m1 * lc1 + m2 * l1) * c1 + m2 * lc2 * c12, m2 * lc2 * c12])
    return M, g


def test_planar_point_mass_matrix_is_the_textbook_form():
    """Point masses: M11 = (m1+m2) l1² + m2 l2² + 2 m2 l1 l2 c2, M12 = m2 l2² + m2 l1 l2 c2, M22 = m2 l2²."""
    rng = np.random.default_rng(1)
    for l1, l2, m1, m2 in PLANAR_PARAMS:
        robot = planar_2link(l1, l2, m1, m2)
        for q in rng.uniform(-math.pi, math.pi, size=(20, 2)):
            c2 = math.cos(q[1])
            M11 = (m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2
            M12 = m2 * l2**2 + m2 * l1 * l2 * c2
            M22 = m2 * l2**2
            np.testing.assert_allclose(
                robot.mass_matrix(q), [[M11, M12], [M12, M22]], rtol=0, atol=TOL_CLOSED_FORM * max(1.0, M11)
            )


@pytest.mark.parametrize("distribution", ["point", "rod"])
@pytest.mark.parametrize("params", PLANAR_PARAMS)
def test_planar_mass_matrix_and_gravity_closed_form(params, distribution):
    l1, l2, m1, m2 = params
    robot = planar_2link(l1, l2, m1, m2, mass_distribution=distribution)
    rng = np.random.default_rng(2)
    for q in rng.uniform(-math.pi, math.pi, size=(20, 2)):
        M, g = _planar_closed_form(q, l1, l2, m1, m2, rod=distribution == "rod")
        scale = max(1.0, float(np.max(np.abs(M))), float(np.max(np.abs(g))))
        np.testing.assert_allclose(robot.mass_matrix(q), M, rtol=0, atol=TOL_CLOSED_FORM * scale)
        np.testing.assert_allclose(robot.gravity(q), g, rtol=0, atol=TOL_CLOSED_FORM * scale)


def test_planar_rod_inertia_is_larger_than_the_point_mass_at_the_centre():
    """A rod adds m l²/12 about its centre: M22(rod) = m2 l2²/4 + m2 l2²/12 = m2 l2²/3."""
    l2, m2 = 0.8, 0.4
    robot = planar_2link(0.5, l2, 1.2, m2, mass_distribution="rod")
    assert robot.mass_matrix([0.3, -1.1])[1, 1] == pytest.approx(m2 * l2**2 / 3, rel=TOL_CLOSED_FORM)


def test_planar_horizontal_plane_has_no_gravity_torque():
    rng = np.random.default_rng(3)
    for distribution in ("point", "rod"):
        robot = planar_2link(0.7, 1.3, 2.0, 1.5, mass_distribution=distribution, plane="horizontal")
        for q in rng.uniform(-math.pi, math.pi, size=(10, 2)):
            np.testing.assert_allclose(robot.gravity(q), 0.0, atol=TOL_CLOSED_FORM)


def test_planar_end_effector_position():
    """Larby & Forni §V-A: q_b* = (0, π/2) puts the end effector at r = (1, 1)."""
    robot = planar_2link()
    np.testing.assert_allclose(robot.frame_position([0.0, math.pi / 2], "ee"), [1.0, 1.0, 0.0], atol=TOL_CLOSED_FORM)
    np.testing.assert_allclose(robot.frame_position([0.0, math.pi / 2], "elbow"), [1.0, 0.0, 0.0], atol=TOL_CLOSED_FORM)


# ============================================================ Jacobians by finite differences
JACOBIAN_CASES = [
    ("planar_2link", "ee"),
    ("planar_2link", "elbow"),
    ("panda", "panda_hand_tcp"),
    ("iiwa14", "iiwa_link_ee"),
    ("iiwa14", "iiwa_link_4"),
]


@pytest.mark.parametrize(("name", "frame"), JACOBIAN_CASES)
def test_frame_jacobian_matches_finite_differences(robots, name, frame):
    """Linear rows: ∂p/∂q_i; angular rows: log3(R(q + h e_i) R(q - h e_i)ᵀ) / 2h (world axes)."""
    robot = robots[name]
    rng = np.random.default_rng(4)
    for q in _random_q(robot, rng, 5):
        J = robot.frame_jacobian(q, frame)
        assert J.shape == (6, robot.n)
        J_fd = np.zeros_like(J)
        for i in range(robot.n):
            e = np.zeros(robot.n)
            e[i] = H_FD
            P_plus, P_minus = robot.frame_placement(q + e, frame), robot.frame_placement(q - e, frame)
            J_fd[:3, i] = (P_plus.translation - P_minus.translation) / (2 * H_FD)
            J_fd[3:, i] = pin.log3(P_plus.rotation @ P_minus.rotation.T) / (2 * H_FD)
        np.testing.assert_allclose(J, J_fd, rtol=0, atol=TOL_FD)


@pytest.mark.parametrize(("name", "frame"), JACOBIAN_CASES)
def test_frame_jacobian_dot_matches_finite_differences_along_qd(robots, name, frame):
    """J̇(q, q̇) = (J(q + h q̇) - J(q - h q̇)) / 2h."""
    robot = robots[name]
    rng = np.random.default_rng(5)
    for q in _random_q(robot, rng, 5):
        qd = rng.uniform(-1.0, 1.0, robot.n)
        Jdot = robot.frame_jacobian_dot(q, qd, frame)
        Jdot_fd = (robot.frame_jacobian(q + H_FD * qd, frame) - robot.frame_jacobian(q - H_FD * qd, frame)) / (2 * H_FD)
        np.testing.assert_allclose(Jdot, Jdot_fd, rtol=0, atol=TOL_FD_RATE)


def test_frame_jacobian_dot_gives_the_frame_acceleration(robots):
    """d²p/dt² = J q̈ + J̇ q̇, with d²p/dt² by a second central difference along q(t) = q + q̇ t + q̈ t²/2."""
    robot = robots["iiwa14"]
    rng = np.random.default_rng(6)
    q, qd, qdd = _random_q(robot, rng, 1)[0] * 0.8, rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)
    h = 1e-4
    p = [robot.frame_position(q + qd * t + qdd * t * t / 2, "iiwa_link_ee") for t in (-h, 0.0, h)]
    a_fd = (p[2] - 2 * p[1] + p[0]) / h**2
    a = robot.frame_jacobian(q, "iiwa_link_ee")[:3] @ qdd + robot.frame_jacobian_dot(q, qd, "iiwa_link_ee")[:3] @ qd
    np.testing.assert_allclose(a, a_fd, rtol=0, atol=1e-5)


# ============================================================ Coriolis identities
@pytest.mark.parametrize("name", ["planar_2link", "panda", "iiwa14"])
def test_coriolis_vector_is_the_matrix_times_qd(robots, name):
    robot = robots[name]
    rng = np.random.default_rng(7)
    for q in _random_q(robot, rng, 5):
        qd = rng.uniform(-2.0, 2.0, robot.n)
        c = robot.coriolis(q, qd)
        scale = max(1.0, float(np.max(np.abs(c))))
        np.testing.assert_allclose(c, robot.coriolis_matrix(q, qd) @ qd, rtol=0, atol=1e-10 * scale)


@pytest.mark.parametrize("name", ["planar_2link", "panda", "iiwa14"])
def test_mdot_minus_2c_is_skew_symmetric(robots, name):
    """Ṁ - 2C skew-symmetric, with Ṁ = (M(q + h q̇) - M(q - h q̇)) / 2h."""
    robot = robots[name]
    rng = np.random.default_rng(8)
    for q in _random_q(robot, rng, 5):
        qd = rng.uniform(-1.0, 1.0, robot.n)
        Mdot = (robot.mass_matrix(q + H_FD * qd) - robot.mass_matrix(q - H_FD * qd)) / (2 * H_FD)
        N = Mdot - 2 * robot.coriolis_matrix(q, qd)
        np.testing.assert_allclose(N + N.T, 0.0, atol=TOL_FD_RATE)
        # and the other half of the identity: Ṁ = C + Cᵀ
        C = robot.coriolis_matrix(q, qd)
        np.testing.assert_allclose(Mdot, C + C.T, atol=TOL_FD_RATE)


def test_planar_coriolis_closed_form():
    """Point-mass 2R arm: C q̇ = m2 l1 l2 sin q2 · (-(2 q̇1 q̇2 + q̇2²), q̇1²)."""
    l1, l2, m1, m2 = 0.5, 0.8, 1.2, 0.4
    robot = planar_2link(l1, l2, m1, m2)
    rng = np.random.default_rng(9)
    for q, qd in zip(rng.uniform(-3, 3, (10, 2)), rng.uniform(-2, 2, (10, 2))):
        h = m2 * l1 * l2 * math.sin(q[1])
        expected = h * np.array([-(2 * qd[0] * qd[1] + qd[1] ** 2), qd[0] ** 2])
        np.testing.assert_allclose(robot.coriolis(q, qd), expected, atol=TOL_CLOSED_FORM)


# ============================================================ Panda
def test_panda_has_seven_arm_joints_and_its_frames(robots):
    robot = robots["panda"]
    assert robot.n == 7
    assert robot.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    assert not any("finger" in j for j in robot.joint_names)
    for frame in [f"panda_link{i}" for i in range(1, 9)] + ["panda_hand", "panda_hand_tcp"]:
        assert frame in robot.frame_names
    M = robot.mass_matrix(robot.neutral())
    assert M.shape == (7, 7)
    assert np.min(np.linalg.eigvalsh(M)) > 0.0


# ============================================================ KUKA LBR iiwa 14
def _dh_flange(q):
    """Flange pose from the classical DH table of the LBR iiwa (θ_i = q_i, a_i = 0)."""
    T = np.eye(4)
    for theta, d, alpha in zip(q, IIWA_D, IIWA_ALPHA):
        ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
        T = T @ np.array([[ct, -st * ca, st * sa, 0.0], [st, ct * ca, -ct * sa, 0.0], [0.0, sa, ca, d], [0, 0, 0, 1.0]])
    return T


def test_iiwa14_structure(robots):
    robot = robots["iiwa14"]
    assert robot.n == 7
    assert robot.joint_names == [f"iiwa_joint_{i}" for i in range(1, 8)]
    for frame in [f"iiwa_link_{i}" for i in range(8)] + ["iiwa_link_ee"]:
        assert frame in robot.frame_names


def test_iiwa14_flange_at_larby_forni_pose(robots):
    """Larby & Forni §V-B: h_c(q*) starts with r_ee = (0.68, 0, 0.54) m."""
    p = robots["iiwa14"].frame_position(Q_STAR, "iiwa_link_ee")
    np.testing.assert_allclose(p, R_FLANGE_PAPER, rtol=0, atol=TOL_PAPER_FLANGE)


def test_iiwa14_elbow_height_at_larby_forni_pose(robots):
    """z of iiwa_link_4 (the axis-4 centre) is d1 + d3 cos q2 = 0.7286 m; the paper prints 0.7."""
    z = robots["iiwa14"].frame_position(Q_STAR, "iiwa_link_4")[2]
    assert z == pytest.approx(0.36 + 0.42 * math.cos(Q_STAR[1]), abs=TOL_CROSS)
    assert abs(z - Z_ELBOW_PAPER) <= TOL_PAPER_ELBOW


def test_iiwa14_zero_pose_is_straight_up(robots):
    """At q = 0 the axis centres sit on the z axis at d1, d1 + d3, d1 + d3 + d5; the flange at Σd."""
    robot = robots["iiwa14"]
    q0 = np.zeros(7)
    for frame, z in (("iiwa_link_2", 0.36), ("iiwa_link_4", 0.78), ("iiwa_link_6", 1.18), ("iiwa_link_ee", 1.306)):
        np.testing.assert_allclose(robot.frame_position(q0, frame), [0.0, 0.0, z], atol=TOL_CROSS)


def test_iiwa14_flange_pose_equals_the_dh_table(robots):
    """Position and orientation of iiwa_link_ee equal DH frame 7 over random q inside the limits."""
    robot = robots["iiwa14"]
    rng = np.random.default_rng(10)
    for q in _random_q(robot, rng, 20):
        T = _dh_flange(q)
        oMee = robot.frame_placement(q, "iiwa_link_ee")
        np.testing.assert_allclose(oMee.translation, T[:3, 3], atol=TOL_CROSS)
        np.testing.assert_allclose(oMee.rotation, T[:3, :3], atol=TOL_CROSS)


def test_iiwa14_joint_directions(robots):
    """A positive q2 leans the arm towards +x; a positive q1 turns it about +z."""
    robot = robots["iiwa14"]
    assert robot.frame_position([0, 0.3, 0, 0, 0, 0, 0], "iiwa_link_4")[0] > 0.1
    p = robot.frame_position([0.4, 0.3, 0, 0, 0, 0, 0], "iiwa_link_4")
    assert math.atan2(p[1], p[0]) == pytest.approx(0.4, abs=TOL_CROSS)


def test_iiwa14_limits_as_published(robots):
    robot = robots["iiwa14"]
    np.testing.assert_allclose(robot.upper_limits, np.deg2rad(IIWA_RANGE_DEG), rtol=1e-12)
    np.testing.assert_allclose(robot.lower_limits, -np.deg2rad(IIWA_RANGE_DEG), rtol=1e-12)
    np.testing.assert_allclose(robot.model.velocityLimit, np.deg2rad(IIWA_VEL_DEG), rtol=1e-12)
    np.testing.assert_allclose(robot.model.effortLimit, IIWA_EFFORT, rtol=1e-12)
    np.testing.assert_array_equal(robot.model.damping, 0.0)
    np.testing.assert_array_equal(robot.model.friction, 0.0)


def test_iiwa14_masses_as_cited_and_summed_by_pinocchio(robots):
    """Masses read from the URDF with xml.etree equal the cited values and Pinocchio's total."""
    root = ET.parse(URDF_IIWA).getroot()
    masses = {link.get("name"): float(link.find("inertial/mass").get("value")) for link in root.iter("link")
              if link.find("inertial") is not None}
    assert masses == pytest.approx(IIWA_MASSES, rel=1e-12)
    model = robots["iiwa14"].model
    moving = sum(m for name, m in masses.items() if name != "iiwa_link_0")
    assert pin.computeTotalMass(model) == pytest.approx(moving, rel=1e-12)
    assert moving == pytest.approx(25.61, rel=1e-12)
    # the fixed base link is carried by the universe body
    assert sum(I.mass for I in model.inertias) == pytest.approx(sum(masses.values()), rel=1e-12)


def test_iiwa14_urdf_is_kinematics_and_inertials_only():
    root = ET.parse(URDF_IIWA).getroot()
    for tag in ("visual", "collision", "gazebo", "transmission", "mesh"):
        assert root.find(f".//{tag}") is None, f"iiwa14.urdf holds a <{tag}> element"
    for joint in root.iter("joint"):
        dyn = joint.find("dynamics")
        if dyn is not None:
            assert float(dyn.get("damping", 0)) == 0.0 and float(dyn.get("friction", 0)) == 0.0


def test_iiwa14_mass_matrix_spd_inside_limits(robots):
    robot = robots["iiwa14"]
    rng = np.random.default_rng(11)
    for q in _random_q(robot, rng, 50):
        M = robot.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.min(np.linalg.eigvalsh(M)) > 1e-4  # kg·m², the wrist inertia sets the scale


def _mujoco_mass_matrix(m, d):
    """Dense M(q) from MuJoCo by multiplying its sparse M with the unit vectors."""
    M = np.zeros((m.nv, m.nv))
    e, col = np.zeros(m.nv), np.zeros(m.nv)
    for i in range(m.nv):
        e[:] = 0.0
        e[i] = 1.0
        mujoco.mj_mulM(m, d, col, e)
        M[:, i] = col
    return M


def test_iiwa14_mujoco_reads_the_same_dynamics(robots):
    """MuJoCo's own URDF parser gives the same M(q) and bias forces as Pinocchio's."""
    robot = robots["iiwa14"]
    m = mujoco.MjModel.from_xml_path(str(URDF_IIWA))
    d = mujoco.MjData(m)
    assert m.nv == 7
    m.opt.gravity[:] = robot.model.gravity.linear
    rng = np.random.default_rng(12)
    for q in _random_q(robot, rng, 5):
        qd = rng.uniform(-1.0, 1.0, 7)
        d.qpos[:], d.qvel[:] = q, qd
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(_mujoco_mass_matrix(m, d), robot.mass_matrix(q), atol=TOL_CROSS)
        np.testing.assert_allclose(d.qfrc_bias, robot.coriolis(q, qd) + robot.gravity(q), atol=1e-8)


# ============================================================ bad input
def test_wrong_length_q_names_q(robots):
    robot = robots["iiwa14"]
    with pytest.raises(DimensionError, match=r"dimensions of q: expected \(7,\), got \(6,\)"):
        robot.mass_matrix(np.zeros(6))
    with pytest.raises(DimensionError, match=r"dimensions of qd: expected \(7,\), got \(8,\)"):
        robot.coriolis(np.zeros(7), np.zeros(8))
    with pytest.raises(DimensionError, match=r"dimensions of q"):
        robots["planar_2link"].frame_jacobian(np.zeros(3), "ee")


def test_unknown_frame_lists_the_frames(robots):
    with pytest.raises(UnknownFrameError, match=r"unknown frame 'flange'.*available frames:.*iiwa_link_ee"):
        robots["iiwa14"].frame_position(np.zeros(7), "flange")
    with pytest.raises(UnknownFrameError, match=r"available frames:.*\bee\b"):
        robots["planar_2link"].frame_jacobian(np.zeros(2), "tcp")


@pytest.mark.parametrize("number", [0, 8, -1])
def test_joint_number_out_of_range(robots, number):
    with pytest.raises(UnknownFrameError, match=rf"joint number {number} out of range.*1\.\.7"):
        robots["iiwa14"].joint_index(number)


def test_joint_index_by_number_and_name(robots):
    robot = robots["iiwa14"]
    assert [robot.joint_index(i) for i in range(1, 8)] == list(range(7))
    assert robot.joint_index("iiwa_joint_4") == 3
    with pytest.raises(UnknownFrameError, match=r"unknown joint 'iiwa_joint_8'"):
        robot.joint_index("iiwa_joint_8")


def test_from_urdf_missing_file(tmp_path):
    with pytest.raises(SpecError, match=r"robot\.urdf: no such file"):
        from_urdf(tmp_path / "nowhere.urdf")


def test_from_urdf_unknown_locked_joint():
    with pytest.raises(SpecError, match=r"robot\.locked_joints: unknown joint 'iiwa_joint_9'"):
        from_urdf(URDF_IIWA, locked_joints={"iiwa_joint_9": 0.0})


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"l1": -1.0}, "robot.l1"),
        ({"l2": 0.0}, "robot.l2"),
        ({"m1": float("nan")}, "robot.m1"),
        ({"mass_distribution": "foo"}, "robot.mass_distribution"),
        ({"plane": "sideways"}, "robot.plane"),
    ],
)
def test_planar_2link_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(SpecError, match=field.replace(".", r"\.")):
        planar_2link(**kwargs)


# --------------------------------------------------------------------------- example-robot-data arms by name
#: Degrees of freedom of each arm (its maker's specification), once its gripper is locked.
ARM_DOF = {"panda": 7, "ur3": 6, "ur5": 6, "ur10": 6, "kinova": 6, "xarm7": 7, "z1": 6, "so100": 5, "so101": 5,
           "double_pendulum": 2}


def _urdf_movable_joints(path) -> dict[str, tuple[str, float | None, float | None]]:
    """Movable joints of a URDF, read from its XML: name → (type, lower, upper)."""
    out = {}
    for j in ET.parse(path).getroot().findall("joint"):
        if j.get("type") in ("revolute", "continuous", "prismatic"):
            lim = j.find("limit")
            get = (lambda k: float(lim.get(k)) if lim is not None and lim.get(k) is not None else None)
            out[j.get("name")] = (j.get("type"), get("lower"), get("upper"))
    return out


def test_every_example_arm_is_listed_with_its_dof():
    from impedance_synth.robots import EXAMPLE_ROBOTS

    assert set(EXAMPLE_ROBOTS) == set(ARM_DOF)


@pytest.mark.parametrize("name", sorted(ARM_DOF))
def test_an_example_arm_by_name_has_its_joints_limits_and_end_effector(name):
    from impedance_synth.robots import EXAMPLE_ROBOTS, example_robot, example_robot_arm

    arm = EXAMPLE_ROBOTS[name]
    robot = example_robot_arm(name)
    assert robot.name == name and robot.n == ARM_DOF[name]
    xml = _urdf_movable_joints(example_robot(name))
    assert set(xml) - set(robot.joint_names) == set(arm.locked_joints)
    for i, jname in enumerate(robot.joint_names):
        kind, lo, hi = xml[jname]
        assert robot.joint_kinds[i] == kind
        if kind == "continuous":
            assert (robot.lower_limits[i], robot.upper_limits[i]) == (-np.inf, np.inf)
        else:
            assert (robot.lower_limits[i], robot.upper_limits[i]) == (lo, hi), jname
    fid = robot.frame_id(arm.end_effector)
    assert robot.model.frames[fid].name == arm.end_effector
    # the end effector moves with the last joint of the arm
    assert robot.model.frames[fid].parentJoint == robot.model.njoints - 1


def test_a_link_and_a_joint_of_the_same_name_stay_apart():
    """Z1: link and fixed joint ``gripperStator``; SO-ARM100: link and (locked) joint ``gripper``."""
    from impedance_synth.robots import example_robot_arm

    z1 = example_robot_arm("z1")
    fid = z1.frame_id("gripperStator")
    assert z1.model.frames[fid].type == pin.FrameType.BODY
    np.testing.assert_allclose(z1.frame_position(np.zeros(6), "gripperStator_fixed_joint"),
                               z1.frame_position(np.zeros(6), "gripperStator"), atol=1e-12)
    so = example_robot_arm("so100")
    assert so.model.frames[so.frame_id("gripper")].type == pin.FrameType.BODY
    assert "gripper_joint" in so.frame_names and "gripper" not in so.joint_names


def test_locked_joints_add_to_an_arm_s_defaults():
    from impedance_synth.robots import example_robot_arm

    robot = example_robot_arm("z1", locked_joints={"joint6": 0.3})
    assert robot.n == 5 and "joint6" not in robot.joint_names and "jointGripper" not in robot.joint_names


def test_an_unknown_example_arm_lists_the_known_ones():
    from impedance_synth.robots import example_robot_arm

    with pytest.raises(SpecError, match="unknown robot 'gen3'.*kinova.*xarm7"):
        example_robot_arm("gen3")
