"""The energy a disturbance supplies, against the mechanical energy balance of the arm.

Reference, independent of the supplied-energy bookkeeping under test: with no
damping in the model, the arm's own energy E = ½q̇ᵀM(q)q̇ + U(q) (Pinocchio's
kinetic and potential energy) changes by the work of the control torques plus
the work of the disturbance.  The control torques are held over each control
period, so their work is exactly Σ τ_kᵀ(q_k+1 − q_k) (the arrays of the run);
what remains of ΔE is the disturbance's work, up to the integrator's error.
"""

import numpy as np
import pinocchio as pin

from impedance_synth.opspace import FramePosition, Stack
from impedance_synth.robots import iiwa14, planar_2link
from impedance_synth.sim import FrameWrench, JointPD, OpSpaceImpedance, Pulse, TaskForce, simulate

Q_B = np.array([0.0, np.pi / 2])


def _mechanical_energy(robot, q, qd):
    model, data = robot.model, robot.model.createData()
    return np.array([pin.computeKineticEnergy(model, data, a, b) + pin.computePotentialEnergy(model, data, a)
                     for a, b in zip(q, qd)])


def _disturbance_work_from_balance(robot, res):
    """ΔE − Σ τ_kᵀΔq_k at every sample: the work of the disturbance by the balance."""
    E = _mechanical_energy(robot, res.q, res.qd)
    return E - E[0] - res.control_work


def test_switches_inside_a_control_period_are_accounted_for():
    """250 Hz control, 1 ms physics: the force switches on and off in the middle of control periods."""
    robot = planar_2link()
    h = Stack([FramePosition(robot, "ee", ["x", "y"])])
    c = OpSpaceImpedance(robot, h, [300.0, 300.0], [30.0, 30.0], h.value(Q_B))
    f = np.array([8.0, -5.0])
    dist = TaskForce(h, [Pulse(f, 0.1015, 0.6023)])  # physics steps 102 and 603: inside periods 25 and 150
    res = simulate(robot, c, 1.0, q0=Q_B, disturbance=dist, control_rate=250, physics_dt=1e-3)
    assert res.t.size == 251 and not res.diverged
    W_ref = _disturbance_work_from_balance(robot, res)
    scale = np.abs(res.supplied).max()
    assert scale > 0.05
    np.testing.assert_allclose(res.supplied, W_ref, rtol=0, atol=1e-9 * scale)
    # the same bookkeeping on whole control periods (the force taken at each tick) misses the
    # parts of periods 25 and 150 before the switch: the reference tells the two apart
    p = np.array([robot.frame_position(qk, "ee")[:2] for qk in res.q])
    naive = np.concatenate([[0.0], np.cumsum(np.einsum("ij,ij->i", res.F_d[:-1], np.diff(p, axis=0)))])
    assert np.abs(naive - W_ref).max() > 1e5 * 1e-9 * scale


def test_a_wrench_with_torque_supplies_what_the_balance_says():
    """A force and a torque at the iiwa's flange; the torque's work is integrated by the trapezoidal rule."""
    robot = iiwa14()
    q0 = np.array([0, 0.5, 0, -1.5708, 0, -0.5, 0])
    w = np.array([6.0, -4.0, 3.0, 0.8, -0.6, 0.5])
    M0 = robot.mass_matrix(q0)
    c = JointPD(robot, q0, 400.0 * M0, 40.0 * M0)  # ω = 20 rad/s, ζ = 1 in every mode: stable at 1 kHz
    errors = []
    for rate in (1000, 4000):
        dist = FrameWrench(robot, "iiwa_link_ee", [Pulse(w, 0.05, 0.4)])
        res = simulate(robot, c, 0.6, q0=q0, disturbance=dist, control_rate=rate, physics_dt=2.5e-4)
        assert not res.diverged
        W_ref = _disturbance_work_from_balance(robot, res)
        scale = np.abs(res.supplied).max()
        assert scale > 1.0
        errors.append(np.abs(res.supplied - W_ref).max() / scale)
        # the applied joint torques are Pinocchio's J(q)ᵀw at the logged states
        k = res.t.size // 3
        J = robot.frame_jacobian(res.q[k], "iiwa_link_ee")
        np.testing.assert_allclose(res.tau_ext[k], J.T @ w, atol=1e-10)
    # small, and second order in the sampling period of the torque's share
    assert errors[0] < 1e-5
    assert errors[0] / errors[1] > 10.0
