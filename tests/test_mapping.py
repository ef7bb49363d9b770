"""Cartesian ↔ joint impedance (Saldarriaga et al. eqs. 17–21): K_B, K_G and J̇ against finite differences,
round trips, redundant arms, bad input."""

import numpy as np
import pytest

from impedance_synth.design.mapping import (
    cartesian_to_joint,
    damping_stiffness,
    generalized_inverse,
    geometric_stiffness,
    jacobian_derivatives,
    joint_to_cartesian,
    robot_joint_impedance,
)
from impedance_synth.core.errors import DimensionError
from impedance_synth.robots import panda
from saldarriaga_reference import C_C, J_PAPER, K_C

FRAME = "panda_hand_tcp"
FD_STEP = 1e-6          # rad; central differences are accurate to ~h² ≈ 1e-12 here
FD_ATOL = 1e-8          # of J̇ and ∂J/∂q (entries of order 1)
ROUND_TRIP_RTOL = 1e-10

Q0 = np.array([0, -np.pi / 4, 0, -3 * np.pi / 4, 0, np.pi / 2, np.pi / 4])


@pytest.fixture(scope="module")
def robot():
    return panda()


def random_pose(rng):
    return rng.uniform(-1.2, 1.2, 7) + np.array([0, 0, 0, -1.8, 0, 1.6, 0])


def fd_jacobian_dot(robot, q, qd, h=FD_STEP):
    return (robot.frame_jacobian(q + h * qd, FRAME) - robot.frame_jacobian(q - h * qd, FRAME)) / (2 * h)


@pytest.mark.parametrize("seed", range(3))
def test_jacobian_dot_and_K_B_against_finite_differences(robot, seed):
    """J̇ = dJ/dt along q̇ and K_B = JᵀC_C J̇ (eq. 18), against central differences of J(q)."""
    rng = np.random.default_rng(seed)
    q, qd = random_pose(rng), rng.normal(size=7)
    Jdot_fd = fd_jacobian_dot(robot, q, qd)
    Jdot = robot.frame_jacobian_dot(q, qd, FRAME)
    np.testing.assert_allclose(Jdot, Jdot_fd, atol=FD_ATOL * max(1.0, np.linalg.norm(qd)))
    J = robot.frame_jacobian(q, FRAME)
    C = C_C + rng.normal(size=(6, 6))                     # non-symmetric damping is allowed (§6)
    K_B = damping_stiffness(J, C, Jdot)
    np.testing.assert_allclose(K_B, J.T @ C @ Jdot_fd, atol=FD_ATOL * np.abs(C).max() * 10)
    imp, _, _ = robot_joint_impedance(robot, q, FRAME, K_C, C, qd=qd)
    np.testing.assert_allclose(imp.K_B, K_B, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(imp.K_q, J.T @ K_C @ J + J.T @ C @ Jdot_fd, rtol=1e-7, atol=1e-6)


def test_K_B_is_the_velocity_part_of_the_apparent_velocity(robot):
    """d/dt (J δq) = J d(δq)/dt + J̇ δq (eq. 9) along a trajectory q(t) = q + t q̇ with δq fixed."""
    rng = np.random.default_rng(4)
    q, qd, dq = random_pose(rng), rng.normal(size=7), rng.normal(size=7)
    h = FD_STEP
    lhs = (robot.frame_jacobian(q + h * qd, FRAME) @ dq - robot.frame_jacobian(q - h * qd, FRAME) @ dq) / (2 * h)
    np.testing.assert_allclose(robot.frame_jacobian_dot(q, qd, FRAME) @ dq, lhs, atol=1e-7)


@pytest.mark.parametrize("seed", range(2))
def test_K_G_against_finite_differences(robot, seed):
    """K_G columns (∂J/∂q_i)ᵀ f (eq. 17) against central differences of J(q)ᵀ f."""
    rng = np.random.default_rng(10 + seed)
    q = random_pose(rng)
    f = rng.normal(size=6) * np.array([10, 10, 10, 1, 1, 1])      # N, N·m
    dJ = jacobian_derivatives(robot, q, FRAME)
    for i in range(7):
        e = np.zeros(7)
        e[i] = FD_STEP
        fd = (robot.frame_jacobian(q + e, FRAME) - robot.frame_jacobian(q - e, FRAME)) / (2 * FD_STEP)
        np.testing.assert_allclose(dJ[i], fd, atol=FD_ATOL)
    K_G = geometric_stiffness(dJ, f)
    K_G_fd = np.column_stack([
        (robot.frame_jacobian(q + FD_STEP * e, FRAME).T @ f - robot.frame_jacobian(q - FD_STEP * e, FRAME).T @ f)
        / (2 * FD_STEP) for e in np.eye(7)])
    np.testing.assert_allclose(K_G, K_G_fd, atol=1e-7)
    imp, _, _ = robot_joint_impedance(robot, q, FRAME, K_C, C_C, f=f)
    np.testing.assert_allclose(imp.K_G, K_G, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("seed", range(4))
def test_cartesian_joint_cartesian_round_trip(robot, seed):
    """K_C, C_C → (18)–(19) → (20)–(21) gives them back for a redundant arm (J is 6×7), with K_G and K_B."""
    rng = np.random.default_rng(20 + seed)
    q, qd = random_pose(rng), rng.normal(size=7)
    KC = rng.normal(size=(6, 6)) * 100 + np.diag([3000.0, 5000, 12000, 100, 150, 100])
    CC = rng.normal(size=(6, 6)) * 5 + np.diag([20.0, 30, 40, 12, 22, 0.75])
    f = rng.normal(size=6) * 10
    imp, J, _ = robot_joint_impedance(robot, q, FRAME, KC, CC, f=f, qd=qd)
    assert J.shape == (6, 7)
    for W in (None, robot.mass_matrix(q)):            # Moore–Penrose and dynamically consistent inverses
        KC2, CC2 = joint_to_cartesian(J, imp.K_q, imp.C_q, K_G=imp.K_G, K_B=imp.K_B, W=W)
        np.testing.assert_allclose(KC2, KC, rtol=0, atol=ROUND_TRIP_RTOL * np.abs(KC).max())
        np.testing.assert_allclose(CC2, CC, rtol=0, atol=ROUND_TRIP_RTOL * np.abs(CC).max())


def test_joint_cartesian_joint_projects_onto_the_task(robot):
    """Joint matrices not of the form JᵀXJ come back projected: Pᵀ K_q P with P = J⁺J."""
    rng = np.random.default_rng(30)
    J = robot.frame_jacobian(random_pose(rng), FRAME)
    A = rng.normal(size=(7, 7))
    K_q = A @ A.T
    KC, _ = joint_to_cartesian(J, K_q, np.eye(7))
    P = np.linalg.pinv(J) @ J
    np.testing.assert_allclose(cartesian_to_joint(J, KC, np.eye(6)).K_q, P.T @ K_q @ P, atol=1e-10)


def test_classical_terms_and_the_null_space(robot):
    """C_q = JᵀC_C J (19) is symmetric PSD of rank 6 and its null space is the redundancy, J v = 0."""
    J = robot.frame_jacobian(Q0, FRAME)
    imp = cartesian_to_joint(J, K_C, C_C)
    np.testing.assert_allclose(imp.K_q, J.T @ K_C @ J, rtol=1e-14)
    np.testing.assert_allclose(imp.C_q, imp.C_q.T, atol=1e-12)
    lam = np.linalg.eigvalsh(imp.C_q)
    assert lam[0] > -1e-10 and np.sum(lam > 1e-8 * lam[-1]) == 6
    v = np.linalg.svd(J)[2][-1]
    np.testing.assert_allclose(imp.C_q @ v, 0, atol=1e-10)
    np.testing.assert_allclose(imp.K_B, 0) and np.testing.assert_allclose(imp.K_G, 0)


def test_panda_model_reproduces_the_appendix_jacobian(robot):
    """At q0 of §5 our Panda's TCP Jacobian is within 0.003 of the Appendix J(q0) (measured robot)."""
    assert np.max(np.abs(robot.frame_jacobian(Q0, FRAME) - J_PAPER)) < 0.0035


def test_generalized_inverse_cases():
    rng = np.random.default_rng(1)
    J = rng.normal(size=(6, 7))
    np.testing.assert_allclose(J @ generalized_inverse(J), np.eye(6), atol=1e-12)
    A = rng.normal(size=(7, 7))
    W = A @ A.T + np.eye(7)
    Js = generalized_inverse(J, W)
    np.testing.assert_allclose(J @ Js, np.eye(6), atol=1e-10)
    np.testing.assert_allclose(Js, np.linalg.solve(W, J.T) @ np.linalg.inv(J @ np.linalg.solve(W, J.T)), rtol=1e-10)
    S = rng.normal(size=(6, 6))
    np.testing.assert_allclose(generalized_inverse(S), np.linalg.inv(S), rtol=1e-9, atol=1e-10)


def test_bad_input_names_the_matrix():
    J = np.ones((6, 7))
    with pytest.raises(ValueError, match="J must have full rank 6"):
        generalized_inverse(J)
    J = np.random.default_rng(0).normal(size=(6, 7))
    with pytest.raises(DimensionError, match=r"Incompatible dimensions of K_C: expected \(6, 6\), got \(7, 7\)"):
        cartesian_to_joint(J, np.eye(7), np.eye(6))
    with pytest.raises(DimensionError, match=r"Incompatible dimensions of C_C"):
        cartesian_to_joint(J, np.eye(6), np.eye(5))
    with pytest.raises(DimensionError, match=r"Incompatible dimensions of Jdot: expected \(6, 7\)"):
        cartesian_to_joint(J, np.eye(6), np.eye(6), Jdot=np.eye(6))
    with pytest.raises(DimensionError, match=r"Incompatible dimensions of K_G"):
        cartesian_to_joint(J, np.eye(6), np.eye(6), K_G=np.eye(6))
    with pytest.raises(DimensionError, match=r"Incompatible dimensions of f: expected \(6,\)"):
        geometric_stiffness(np.zeros((7, 6, 7)), np.zeros(3))
    with pytest.raises(DimensionError, match=r"dJ_dq"):
        geometric_stiffness(np.zeros((6, 7)), np.zeros(6))
    with pytest.raises(ValueError, match="K_q must hold finite numbers"):
        joint_to_cartesian(J, np.full((7, 7), np.nan), np.eye(7))
    with pytest.raises(ValueError, match="^W must be positive definite"):
        generalized_inverse(J, -np.eye(7))
