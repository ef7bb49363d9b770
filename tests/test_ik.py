"""Inverse kinematics by damped least squares (impedance_synth.robots.ik)."""

import math

import numpy as np
import pytest

from impedance_synth.core.errors import DimensionError, InputError, UnknownFrameError
from impedance_synth.robots import iiwa14, planar_2link
from impedance_synth.robots.ik import IK_TOL, IKSolution, damped_least_squares, solve_ik

#: iiwa pose of the Larby & Forni specs (rad)
Q_IIWA = np.array([0, 0.5, 0, -1.5708, 0, -0.5, 0])


def test_damped_step_is_the_regularised_least_squares_minimiser():
    rng = np.random.default_rng(0)
    J, e, lam2 = rng.normal(size=(3, 7)), rng.normal(size=3), 0.3
    dq = damped_least_squares(J, e, lam2)
    # normal equations of min ‖J dq − e‖² + λ²‖dq‖²: (JᵀJ + λ²I) dq = Jᵀ e
    np.testing.assert_allclose((J.T @ J + lam2 * np.eye(7)) @ dq, J.T @ e, atol=1e-12)
    # no damping, full row rank: the Moore–Penrose pseudo-inverse; e = I gives the matrix itself
    np.testing.assert_allclose(damped_least_squares(J, np.eye(3), 0.0), np.linalg.pinv(J), atol=1e-12)


def test_two_link_reaches_targets_to_tolerance():
    robot = planar_2link()  # links of 1 m: reach 2 m
    rng = np.random.default_rng(3)
    q0 = np.array([0.3, 1.2])
    for _ in range(10):
        r, phi = rng.uniform(0.3, 1.9), rng.uniform(-math.pi, math.pi)
        target = np.array([r * math.cos(phi), r * math.sin(phi), 0.0])
        sol = solve_ik(robot, "ee", target, q0)
        assert isinstance(sol, IKSolution) and sol.converged and sol.error <= IK_TOL
        np.testing.assert_allclose(robot.frame_position(sol.q, "ee"), target, atol=IK_TOL)
        # the elbow angle of a 2-link arm is fixed by the distance: cos q2 = (r² − 2) / 2
        assert math.cos(sol.q[1]) == pytest.approx((r * r - 2.0) / 2.0, abs=1e-5)


def test_iiwa_reaches_targets_within_limits():
    robot = iiwa14()
    rng = np.random.default_rng(1)
    for target in robot.frame_position(Q_IIWA, "iiwa_link_ee") + rng.uniform(-0.15, 0.15, (10, 3)):
        q, err, ok = solve_ik(robot, "iiwa_link_ee", target, Q_IIWA)
        assert ok and err <= IK_TOL
        np.testing.assert_allclose(robot.frame_position(q, "iiwa_link_ee"), target, atol=IK_TOL)
        assert np.all(q >= robot.lower_limits) and np.all(q <= robot.upper_limits)


def test_a_tighter_tolerance_is_met_and_the_iteration_cap_is_honoured():
    robot = iiwa14()
    target = robot.frame_position(Q_IIWA, "iiwa_link_ee") + np.array([0.1, -0.1, 0.05])
    fine = solve_ik(robot, "iiwa_link_ee", target, Q_IIWA, tol=1e-10)
    assert fine.converged and fine.error <= 1e-10
    # one step from q0, no restarts: not there yet, and said so
    one = solve_ik(robot, "iiwa_link_ee", target, Q_IIWA, max_iter=1, restarts=0)
    assert not one.converged and one.error == pytest.approx(np.linalg.norm(target - robot.frame_position(
        Q_IIWA, "iiwa_link_ee")))


@pytest.mark.parametrize("make, frame, target, q0, reach", [
    (planar_2link, "ee", [2.5, 0.0, 0.0], [0.3, 1.2], 2.0),
    (iiwa14, "iiwa_link_ee", [2.0, 0.0, 0.4], Q_IIWA, None),
])
def test_unreachable_target_is_reported_not_raised(make, frame, target, q0, reach):
    robot = make()
    q, err, ok = solve_ik(robot, frame, target, q0, restarts=1)
    assert not ok and err > 0.4
    np.testing.assert_allclose(np.linalg.norm(target - robot.frame_position(q, frame)), err, rtol=1e-12)
    assert np.all(q >= robot.lower_limits) and np.all(q <= robot.upper_limits)
    if reach is not None:  # stretched out towards the target: the error is the distance beyond reach
        assert err == pytest.approx(np.linalg.norm(target) - reach, abs=1e-3)


def test_bad_arguments_are_named():
    robot = planar_2link()
    with pytest.raises(DimensionError, match="target"):
        solve_ik(robot, "ee", [1.0, 0.0], [0.0, 0.0])
    with pytest.raises(DimensionError, match="q0"):
        solve_ik(robot, "ee", [1.0, 0.0, 0.0], [0.0])
    with pytest.raises(InputError, match="tol"):
        solve_ik(robot, "ee", [1.0, 0.0, 0.0], [0.0, 0.0], tol=0.0)
    with pytest.raises(InputError, match="max_iter"):
        solve_ik(robot, "ee", [1.0, 0.0, 0.0], [0.0, 0.0], max_iter=0)
    with pytest.raises(UnknownFrameError, match="nowhere"):
        solve_ik(robot, "nowhere", [1.0, 0.0, 0.0], [0.0, 0.0])
