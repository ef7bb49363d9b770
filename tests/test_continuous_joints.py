"""Continuous joints (Pinocchio nq ≠ nv): the Kinova Jaco² of example-robot-data, by joint angles.

The arm's joints 1, 4 and 6 are URDF ``continuous`` joints, which Pinocchio describes by
(cos θ, sin θ).  `Robot` takes joint angles θ everywhere; these tests check what it computes
at θ against computations made another way:

* Pinocchio on the unmodified URDF model at (cos θ, sin θ) (the conversion to angles),
* MuJoCo's own URDF import at qpos = θ (M(q) by ``mj_fullM``, bias forces, site positions,
  forward dynamics),
* central finite differences of the frame placement (the frame Jacobian),
* θ + 2π on the continuous joints (the same arm),
* the joint kinds and limits read from the URDF XML.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from impedance_synth.methods.build import build_robot
from impedance_synth.methods.schema import RobotSpec
from impedance_synth.opspace.linearize import linearize
from impedance_synth.opspace.maps import FramePosition, JointCoordinates, Stack
from impedance_synth.core.errors import SpecError
from impedance_synth.robots import EXAMPLE_ROBOTS, Robot, example_robot, example_robot_arm
from impedance_synth.robots.ik import solve_ik
from impedance_synth.sim import OpSpaceImpedance, Pulse, TaskForce, simulate
from impedance_synth.sim.model import build_model

#: Two descriptions of the same model evaluated in double precision.
TOL_CROSS = 1e-9
#: Central-difference step, rad, and its tolerance (O(h²) truncation + round-off / h).
H_FD = 1e-6
TOL_FD = 1e-7

EE = EXAMPLE_ROBOTS["kinova"].end_effector
#: The Jaco² "home" pose of Kinova's documentation (rad), inside the joint limits.
HOME = np.array([4.8, 2.9, 1.0, 4.2, 1.4, 1.3])
#: Poses spread over the joints' ranges, continuous joints well outside (−π, π].
POSES = [HOME, np.array([-5.0, 1.5, 2.0, 7.5, 3.0, -9.0]), np.array([0.3, 4.0, 4.5, -2.0, 2.0, 12.0])]


@pytest.fixture(scope="module")
def jaco():
    return example_robot_arm("kinova")


@pytest.fixture(scope="module")
def mj(jaco):
    return build_model(jaco, source="urdf")


def _urdf_joints():
    """(name, type, lower, upper, effort, velocity) of the movable URDF joints, read from the XML itself."""
    root = ET.parse(example_robot("kinova")).getroot()
    out = []
    for j in root.findall("joint"):
        if j.get("type") in ("revolute", "continuous", "prismatic"):
            lim = j.find("limit")
            out.append((j.get("name"), j.get("type"), *(float(lim.get(k)) for k in ("lower", "upper", "effort", "velocity"))))
    return out


def _pin_configuration(model: pin.Model, theta: np.ndarray) -> np.ndarray:
    """Pinocchio configuration of the unmodified model at joint angles θ: (cos θ, sin θ) per continuous joint."""
    q = np.zeros(model.nq)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        t = theta[jm.idx_v]
        q[jm.idx_q:jm.idx_q + jm.nq] = [math.cos(t), math.sin(t)] if jm.nq == 2 else [t]
    return q


def test_the_jaco_loads_by_name_with_its_three_continuous_joints(jaco):
    xml = _urdf_joints()
    assert jaco.n == len(xml) == 6 and jaco.model.nq == jaco.model.nv == 6
    assert jaco.joint_names == [name for name, *_ in xml]
    assert jaco.joint_kinds == [t for _, t, *_ in xml]
    assert jaco.continuous.tolist() == [True, False, False, True, False, True]
    for i, (name, kind, lo, hi, effort, velocity) in enumerate(xml):
        if kind == "continuous":  # URDF: a continuous joint has no limits (its <limit> bounds are ignored)
            assert jaco.lower_limits[i] == -np.inf and jaco.upper_limits[i] == np.inf, name
        else:
            assert jaco.lower_limits[i] == lo and jaco.upper_limits[i] == hi, name
        assert jaco.model.effortLimit[i] == effort and jaco.model.velocityLimit[i] == velocity, name
    assert np.array_equal(jaco.neutral(), np.zeros(6))


def test_a_spec_names_the_jaco_by_example_robot_data_name():
    robot = build_robot(RobotSpec.model_validate({"name": "urdf", "example_robot_data": "kinova"}))
    assert robot.n == 6 and robot.continuous.sum() == 3
    robot.frame_id(EE)


@pytest.mark.parametrize("theta", POSES, ids=range(len(POSES)))
def test_angles_give_what_pinocchio_gives_at_cos_sin(jaco, theta):
    """The angle model against the URDF's own model at (cos θ, sin θ): M, g, C q̇, every frame placement."""
    model = pin.buildModelFromUrdf(str(example_robot("kinova")))
    assert (model.nq, model.nv) == (9, 6)
    data = model.createData()
    qc = _pin_configuration(model, theta)
    qd = np.linspace(-1.0, 1.0, 6)
    M = pin.crba(model, data, qc)
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(jaco.mass_matrix(theta), M, rtol=0, atol=TOL_CROSS)
    np.testing.assert_allclose(jaco.gravity(theta), pin.computeGeneralizedGravity(model, data, qc), atol=TOL_CROSS)
    np.testing.assert_allclose(jaco.coriolis(theta, qd) + jaco.gravity(theta), pin.rnea(model, data, qc, qd, np.zeros(6)),
                               atol=TOL_CROSS)
    pin.framesForwardKinematics(model, data, qc)
    for fid, f in enumerate(model.frames):
        np.testing.assert_allclose(jaco.frame_placement(theta, jaco.frame_names[fid]).homogeneous,
                                   data.oMf[fid].homogeneous, atol=TOL_CROSS, err_msg=f.name)


@pytest.mark.parametrize("theta", POSES, ids=range(len(POSES)))
def test_mass_matrix_and_bias_forces_agree_with_mujoco_at_the_same_angles(jaco, mj, theta):
    qd = np.array([0.5, -0.3, 0.8, -1.0, 0.2, 0.6])
    np.testing.assert_allclose(mj.mass_matrix(theta), jaco.mass_matrix(theta), atol=TOL_CROSS)
    np.testing.assert_allclose(mj.bias_forces(theta, np.zeros(6)), jaco.gravity(theta), atol=TOL_CROSS)
    np.testing.assert_allclose(mj.bias_forces(theta, qd), jaco.coriolis(theta, qd) + jaco.gravity(theta), atol=TOL_CROSS)


@pytest.mark.parametrize("theta", POSES, ids=range(len(POSES)))
def test_frame_positions_agree_with_mujoco_sites(jaco, mj, theta):
    d = mj.make_data()
    mj.set_state(d, theta)
    mujoco.mj_kinematics(mj.model, d)
    for frame in ("j2s6s200_link_1", "j2s6s200_link_4", "j2s6s200_link_6", EE):
        np.testing.assert_allclose(mj.site_position(d, frame), jaco.frame_position(theta, frame), atol=TOL_CROSS)


@pytest.mark.parametrize("theta", POSES, ids=range(len(POSES)))
def test_frame_jacobian_matches_finite_differences_of_the_placement(jaco, theta):
    """Linear rows: d p / dθ; angular rows: log₃(R(θ + h eᵢ) R(θ − h eᵢ)ᵀ) / 2h (world axes)."""
    J = jaco.frame_jacobian(theta, EE)
    J_fd = np.zeros((6, 6))
    for i in range(6):
        e = np.zeros(6)
        e[i] = H_FD
        Pp, Pm = jaco.frame_placement(theta + e, EE), jaco.frame_placement(theta - e, EE)
        J_fd[:3, i] = (Pp.translation - Pm.translation) / (2 * H_FD)
        J_fd[3:, i] = pin.log3(Pp.rotation @ Pm.rotation.T) / (2 * H_FD)
    np.testing.assert_allclose(J, J_fd, atol=TOL_FD)


def test_a_turn_of_a_continuous_joint_is_the_same_arm(jaco):
    turn = 2 * math.pi * np.array([1.0, 0.0, 0.0, -2.0, 0.0, 3.0])
    theta = POSES[1]
    for frame in (EE, "j2s6s200_link_4"):
        np.testing.assert_allclose(jaco.frame_placement(theta + turn, frame).homogeneous,
                                   jaco.frame_placement(theta, frame).homogeneous, atol=TOL_CROSS)
        np.testing.assert_allclose(jaco.frame_jacobian(theta + turn, frame), jaco.frame_jacobian(theta, frame),
                                   atol=TOL_CROSS)
    np.testing.assert_allclose(jaco.mass_matrix(theta + turn), jaco.mass_matrix(theta), atol=TOL_CROSS)
    np.testing.assert_allclose(jaco.gravity(theta + turn), jaco.gravity(theta), atol=TOL_CROSS)
    # ... while a turn of a revolute joint (joint 2) is a different arm
    other = theta + np.array([0.0, 0.5, 0.0, 0.0, 0.0, 0.0])
    assert np.linalg.norm(jaco.frame_position(other, EE) - jaco.frame_position(theta, EE)) > 0.01


def test_the_jaco_linearises_about_its_home_pose(jaco, mj):
    """Larby & Forni (7) on h_c = (end-effector position, joints 4-6): the input block Λ⁻¹ = J_c M⁻¹ J_cᵀ
    against J_c by finite differences of h_c and M from MuJoCo."""
    h_c = Stack([FramePosition(jaco, EE), JointCoordinates(jaco, [4, 5, 6])])
    h_d = Stack([FramePosition(jaco, EE)])
    plant = linearize(h_c, h_d, HOME, np.ones(3), np.ones(3))
    Jc = np.zeros((6, 6))
    for i in range(6):
        e = np.zeros(6)
        e[i] = H_FD
        Jc[:, i] = (h_c.value(HOME + e) - h_c.value(HOME - e)) / (2 * H_FD)
    Lambda_inv = Jc @ np.linalg.solve(mj.mass_matrix(HOME), Jc.T)
    np.testing.assert_allclose(plant.B1[6:], Lambda_inv, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(plant.Jc, Jc, atol=TOL_FD)
    assert np.all(plant.A[:6, 6:] == np.eye(6))


def test_mujoco_moves_the_jaco_as_pinocchio_does(jaco, mj):
    """Forward dynamics at the same state and torques (MuJoCo's qacc against ABA), then 0.5 s held
    by Pinocchio's gravity torque: the arm does not move."""
    d = mj.make_data()
    theta, qd = POSES[2], np.array([0.4, -0.2, 0.1, 0.9, -0.5, 1.2])
    tau = np.array([1.0, -2.0, 0.5, 0.3, -0.1, 0.2])
    mj.set_state(d, theta, qd)
    d.qfrc_applied[mj.dof_adr] = tau
    mujoco.mj_forward(mj.model, d)
    np.testing.assert_allclose(d.qacc[mj.dof_adr], jaco.forward_dynamics(theta, qd, tau), rtol=1e-7, atol=1e-7)
    mj.set_state(d, HOME)
    for _ in range(500):
        d.qfrc_applied[mj.dof_adr] = jaco.gravity(mj.q(d))
        mujoco.mj_step(mj.model, d)
    assert np.max(np.abs(mj.q(d) - HOME)) < 1e-9


def test_the_mujoco_models_from_pinocchio_and_from_the_urdf_agree(jaco, mj):
    mjp = build_model(jaco, source="pinocchio")
    for theta in POSES:
        np.testing.assert_allclose(mjp.mass_matrix(theta), mj.mass_matrix(theta), atol=TOL_CROSS)


def test_inverse_kinematics_reaches_a_pose_of_the_jaco(jaco):
    target = jaco.frame_position(POSES[1], EE)
    sol = solve_ik(jaco, EE, target, HOME)
    assert sol.converged and np.linalg.norm(jaco.frame_position(sol.q, EE) - target) <= 1e-6
    lo, hi = jaco.lower_limits, jaco.upper_limits
    assert np.all(sol.q >= lo) and np.all(sol.q <= hi)


def test_a_model_with_another_joint_kind_is_refused_by_name():
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(SpecError, match="joint 'ball' is JointModelSpherical"):
        Robot(model, name="ball_arm")


def test_simulated_impedance_on_the_jaco_obeys_hookes_law(jaco):
    """Larby & Forni (2)-(3) on h_c = (end-effector position, joints 4-6) with a constant force F at the
    end effector: at rest J_cᵀ(K(r − h_c) + [F; 0]) = 0, so h_c − r = K⁻¹[F; 0] exactly (J_c invertible);
    joint 4 starts at 4.2 rad, outside (−π, π], and the controller must hold it there."""
    h_c = Stack([FramePosition(jaco, EE), JointCoordinates(jaco, [4, 5, 6])])
    h_d = Stack([FramePosition(jaco, EE)])
    k = np.array([400.0, 400.0, 400.0, 5.0, 5.0, 0.5])  # wrist: Λ down to 8e-4 kg·m² at HOME
    b = np.array([60.0, 60.0, 60.0, 3.0, 3.0, 0.04])
    r = h_c.value(HOME)
    F = np.array([2.0, -1.0, 3.0])
    res = simulate(jaco, OpSpaceImpedance(jaco, h_c, k, b, r), 5.0, q0=HOME,
                   disturbance=TaskForce(h_d, [Pulse(F, 0.0)]))
    assert not res.diverged
    np.testing.assert_allclose(res.z_c[-1] - r, np.concatenate([F, np.zeros(3)]) / k, rtol=0, atol=1e-5)  # 0.2 % of F/k
    assert abs(res.q[-1, 3] - 4.2) < 0.05


def test_flexible_joint_jaco_gravity_derivatives_are_those_of_the_angles(jaco):
    """Donaire et al.'s link side on the Jaco: ∂g/∂θ and ∇V against central differences in the angles."""
    from impedance_synth.robots.flexible import FlexibleJointRobot

    flex = FlexibleJointRobot(jaco, J=0.01, K=100.0)
    theta = POSES[1]
    G_fd, g_fd = np.zeros((6, 6)), np.zeros(6)
    for i in range(6):
        e = np.zeros(6)
        e[i] = H_FD
        G_fd[:, i] = (flex.gravity(theta + e) - flex.gravity(theta - e)) / (2 * H_FD)
        g_fd[i] = (flex.potential_energy(theta + e) - flex.potential_energy(theta - e)) / (2 * H_FD)
    np.testing.assert_allclose(flex.gravity_jacobian(theta), 0.5 * (G_fd + G_fd.T), atol=1e-6)
    np.testing.assert_allclose(flex.gravity(theta), g_fd, atol=1e-6)
