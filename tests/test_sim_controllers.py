"""Controllers, disturbances and the checks of `simulate`, against independent references.

References: the control laws written out here from the papers' equations with the
robot layer's public functions; static equilibria that follow from the equations
(Hooke's law in the operation space); the closed-form response of a critically
damped second-order mode (Coleman et al., Prop. 1); a linear simulation by
scipy.signal; textbook step-response formulas for the metrics.
"""

import math

import numpy as np
import pinocchio as pin
import pytest
import scipy.signal
import yaml
from damping_reference import TASK_2LINK, first_order

from impedance_synth.design.damping import (
    LogCoshPotential,
    QuadraticPotential,
    coleman_c11_potential,
    design_damping,
    operational_space_inertia,
)
from impedance_synth.design.mapping import cartesian_to_joint
from impedance_synth.core.errors import DimensionError, SpecError
from impedance_synth.opspace import FramePosition, JointCoordinates, Stack, linearize
from impedance_synth.robots import iiwa14, panda, planar_2link
from impedance_synth.sim import (
    FrameWrench,
    JointImpedanceTracking,
    JointPD,
    JointPotential,
    OpSpaceImpedance,
    Performance,
    Pulse,
    TaskForce,
    TaskKinematics,
    TaskPotential,
    circle_reference,
    larby_fig4,
    larby_fig6,
    segment_metrics,
    simulate,
)
from impedance_synth.methods.build import build_problem
from impedance_synth.methods.schema import load_spec
from paths import PROBLEMS

#: Larby & Forni §V-A, table after Fig. 4: the paper's gains at γ = 0.1.
PAPER_K_0P1, PAPER_B_0P1 = [367.52, 1267.59], [82.57, 20.3]
#: Larby & Forni §V-A weights.
W1, W2 = [1.0, 10.0], [0.01, 0.1]
Q_B = np.array([0.0, np.pi / 2])  # q_b*: end effector at r = (1, 1)


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may be written to the working folder


@pytest.fixture(scope="module")
def two_link():
    robot = planar_2link()
    h = Stack([FramePosition(robot, "ee", ["x", "y"])])
    return robot, h


@pytest.fixture(scope="module")
def iiwa_problem():
    spec, base = load_spec(PROBLEMS / "larby_iiwa14_gamma10.yaml")
    return build_problem(spec, base)


# --------------------------------------------------------------------------------------------
# Control laws against the equations
# --------------------------------------------------------------------------------------------


def test_task_kinematics_equals_the_task_map(iiwa_problem):
    rng = np.random.default_rng(0)
    for h in (iiwa_problem.h_c, iiwa_problem.h_d):
        kin = TaskKinematics(h)
        for _ in range(5):
            q = rng.uniform(-2, 2, 7)
            z, J = kin.evaluate(q)
            np.testing.assert_allclose(z, h.value(q), atol=1e-14)
            np.testing.assert_allclose(J, h.jacobian(q), atol=1e-14)
        Q = rng.uniform(-2, 2, (6, 7))
        Z, JJ = kin.evaluate_many(Q)
        np.testing.assert_allclose(Z, [h.value(q) for q in Q], atol=1e-14)
        np.testing.assert_allclose(JJ, [h.jacobian(q) for q in Q], atol=1e-14)
        # with the centre-of-mass rows in Φ (the controller's evaluator) nothing changes, and
        # those rows are Pinocchio's J_com
        kin_g = TaskKinematics(h, with_com=True)
        Z_g, J_g = kin_g.evaluate_many(Q)
        np.testing.assert_allclose(Z_g, Z, atol=1e-15)
        np.testing.assert_allclose(J_g, JJ, atol=1e-15)
        _, Phi = kin_g.raw(Q[0])
        np.testing.assert_allclose(Phi[kin_g.com_rows], pin.jacobianCenterOfMass(
            iiwa_problem.robot.model, iiwa_problem.robot.model.createData(), Q[0]), atol=1e-14)


def test_opspace_torque_is_larby_2_3(iiwa_problem):
    p = iiwa_problem
    robot, h = p.robot, p.h_c
    k = np.array([316.01, 50.4, 179.89, 1.55, 2.24, 22.38, 0.32])
    b = np.array([522.8, 32.5, 264.57, 104.17, 0.35, 11.48, 0.04])
    r = h.value(p.plants[0].q) + 0.01
    c = OpSpaceImpedance(robot, h, k, b, r)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, qd = rng.uniform(-2, 2, 7), rng.uniform(-1, 1, 7)
        Jc = h.jacobian(q)
        F_c = k * (r - h.value(q)) - b * (Jc @ qd)  # (3)
        tau_ref = Jc.T @ F_c + robot.gravity(q)  # (2)
        np.testing.assert_allclose(c.torque(0.0, q, qd), tau_ref, atol=1e-10)
        # storage (1)
        e = h.value(q) - r
        H_ref = 0.5 * qd @ robot.mass_matrix(q) @ qd + 0.5 * e @ (k * e)
        assert c.storage(q, qd) == pytest.approx(H_ref, rel=1e-12)
        assert c.dissipation(q, qd) == pytest.approx((Jc @ qd) @ (b * (Jc @ qd)), rel=1e-12)


def test_controllers_survive_pickling(iiwa_problem):
    """A pickled controller (e.g. sent to a Dask worker) computes the same torques: its evaluator's
    buffers, which view Pinocchio's data, are rebuilt rather than copied."""
    import pickle

    p = iiwa_problem
    c = OpSpaceImpedance(p.robot, p.h_c, PAPER_K_0P1[:1] * 7, [5.0] * 7, p.h_c.value(p.plants[0].q))
    rng = np.random.default_rng(9)
    c.torque(0.0, rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7))  # buffers hold some state
    c2 = pickle.loads(pickle.dumps(c))
    kin2 = pickle.loads(pickle.dumps(TaskKinematics(p.h_d)))
    for _ in range(3):
        q, qd = rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)
        np.testing.assert_array_equal(c2.torque(0.0, q, qd), c.torque(0.0, q, qd))
        np.testing.assert_allclose(kin2.evaluate(q)[0], p.h_d.value(q), atol=1e-14)


def test_task_potential_torque_is_coleman_2_in_task_coordinates(two_link):
    """τ = g − Jᵀ(∂V_d/∂x + D_x J q̇) (Coleman et al. (2), Remark 2), written out for a ln cosh V_d."""
    robot, h = two_link
    q_star = np.array([0.3, 1.2])
    x_star = h.value(q_star)
    alpha, beta = np.array([4.0, 9.0]), 10.0
    D = np.array([[20.0, 3.0], [3.0, 30.0]])
    c = TaskPotential(robot, h, LogCoshPotential(alpha, beta, x_star), D, q_star)
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, qd = q_star + rng.uniform(-0.3, 0.3, 2), rng.uniform(-1, 1, 2)
        J, xt = h.jacobian(q), h.value(q) - x_star
        tau_ref = robot.gravity(q) - J.T @ (alpha * beta * np.tanh(beta * xt) + D @ (J @ qd))
        np.testing.assert_allclose(c.torque(0.0, q, qd), tau_ref, atol=1e-12)
        H_ref = 0.5 * qd @ robot.mass_matrix(q) @ qd + np.sum(alpha * np.log(np.cosh(beta * xt)))
        assert c.storage(q, qd) == pytest.approx(H_ref, rel=1e-12)
        assert c.dissipation(q, qd) == pytest.approx((J @ qd) @ D @ (J @ qd), rel=1e-12)
    # a quadratic V_d with a constant D is Larby & Forni's (2)-(3) with full K and B
    K = np.array([[400.0, 50.0], [50.0, 900.0]])
    quad = TaskPotential(robot, h, QuadraticPotential(K, x_star), D, q_star)
    op = OpSpaceImpedance(robot, h, K, D, x_star)
    q, qd = q_star + 0.1, np.array([0.5, -0.2])
    np.testing.assert_allclose(quad.torque(0.0, q, qd), op.torque(0.0, q, qd), atol=1e-12)
    with pytest.raises(ValueError, match="D_x"):
        TaskPotential(robot, h, QuadraticPotential(K, x_star), -D, q_star)


def test_task_space_damping_design_has_its_modes_on_the_arm(tmp_path):
    """A task-space design (Coleman et al. Remark 2) on the 2-link arm: from a small offset the simulated
    end effector follows the linear task loop Λ(q*) x̃̈ + D_x x̃̇ + K_x x̃ = 0 of the design."""
    from scipy.linalg import expm

    from impedance_synth.workflows.scenario import run_file

    spec = tmp_path / "task.yaml"
    spec.write_text(yaml.safe_dump({**TASK_2LINK, "simulation": {"name": "offset", "duration": 2.0,
                                                                 "control_rate": 4000, "q0": [0.3005, 1.1995]}}))
    res = run_file(spec)
    assert res.passed and res.settings["controller"]["type"] == "opspace"
    robot = planar_2link()
    h = Stack([FramePosition(robot, "ee", ["x", "y"])])
    q_star = np.array([0.3, 1.2])
    Lam = operational_space_inertia(robot.mass_matrix(q_star), h.jacobian(q_star))
    K = np.array([[400.0, 50.0], [50.0, 900.0]])
    D = design_damping(Lam, K, [0.4, 1.7]).D
    np.testing.assert_allclose(res.settings["controller"]["b"], D, rtol=1e-9)
    A = first_order(Lam, K, D)
    x0 = np.concatenate([res.z_c[0] - h.value(q_star), np.zeros(2)])
    X = np.array([(expm(A * t) @ x0)[:2] for t in res.t[::200]])
    dev = res.z_c[::200] - h.value(q_star)
    # the nonlinear arm, sampled at 4 kHz, against the design's linear task loop (8.5e-4 measured);
    # the naive D = 2ξ√K would be off by tens of per cent
    assert np.abs(dev - X).max() < 5e-3 * np.abs(X).max()


def test_online_task_damping_keeps_the_ratios_at_every_pose(tmp_path):
    """simulation.online for a task-space design: D_x(q) from Λ(q) gives ζ = ξ at every pose."""
    from impedance_synth.workflows.scenario_designs import damping_parts, load_design
    from impedance_synth.workflows.scenario_spec import parse_simulation

    spec = tmp_path / "task.yaml"
    spec.write_text(yaml.safe_dump(TASK_2LINK))
    design = load_design(spec)
    robot, c, _ = damping_parts(design, parse_simulation({"online": True}))
    assert isinstance(c, TaskPotential) and c.online
    K = np.array([[400.0, 50.0], [50.0, 900.0]])
    h = c.h_c
    for q in (np.array([0.3, 1.2]), np.array([0.1, 1.6]), np.array([-0.4, 0.9])):
        J = h.jacobian(q)
        Lam = np.linalg.inv(J @ np.linalg.solve(robot.mass_matrix(q), J.T))
        lam = np.linalg.eigvals(first_order(Lam, K, c.damping_matrix(q)))
        # ζ = 0.4: a complex pair with −Re λ / |λ| = 0.4; ξ = 1.7: two real roots ω(−ξ ± √(ξ² − 1)),
        # whose sum is −2ξω and product ω²
        pair = [z for z in lam if z.imag > 1e-9]
        real = np.array([z.real for z in lam if abs(z.imag) <= 1e-9])
        assert len(pair) == 1 and -pair[0].real / abs(pair[0]) == pytest.approx(0.4, rel=1e-9)
        assert -real.sum() / (2 * np.sqrt(real.prod())) == pytest.approx(1.7, rel=1e-9)


def test_opspace_rejects_bad_gains(two_link):
    robot, h = two_link
    with pytest.raises(DimensionError, match="k"):
        OpSpaceImpedance(robot, h, [1.0, 2.0, 3.0], [1.0, 1.0], [1.0, 1.0])
    with pytest.raises(SpecError, match="same robot"):
        OpSpaceImpedance(planar_2link(), h, [1, 1], [1, 1], [1, 1])


def test_joint_pd_torque_is_coleman_8():
    robot = panda()
    q_star = np.full(7, 0.25)
    K = np.diag([80, 40, 80, 40, 80, 80, 20.0])
    D = design_damping(robot.mass_matrix(q_star), K, 1.0).D
    c = JointPD(robot, q_star, K, D)
    q, qd = np.linspace(-1, 1, 7), np.linspace(0.3, -0.2, 7)
    tau_ref = robot.gravity(q) - K @ (q - q_star) - D @ qd  # (8)
    np.testing.assert_allclose(c.torque(0.0, q, qd), tau_ref, atol=1e-10)
    with pytest.raises(ValueError, match="D must be symmetric"):
        JointPD(robot, q_star, K, D + np.triu(np.ones((7, 7)), 1))


def test_c11_potential_has_the_linearisation_of_c1():
    """Coleman et al. §3.1: the Hessian of the C11 potential at q* is K_d = diag(80, 40, ..., 20)."""
    robot = panda()
    q_star = np.full(7, 0.25)
    pot = coleman_c11_potential(q_star)
    D = np.eye(7)
    c = JointPotential.from_potential(robot, pot, D)
    h, K = c.linear_feedback(q_star)
    np.testing.assert_allclose(K[:, :7], np.diag([80, 40, 80, 40, 80, 80, 20.0]), atol=1e-9)
    # its gradient, written out from the paper
    e = np.linspace(-0.3, 0.3, 7)
    grad = np.array([8 * math.tanh(10 * e[0]), 4 * math.tanh(10 * e[1]) + e[1] ** 3, 8 * math.tanh(10 * e[2]),
                     4 * math.tanh(10 * e[3]), 8 * math.tanh(10 * e[4]), 8 * math.tanh(10 * e[5]),
                     2 * math.tanh(10 * e[6])])
    q = q_star + e
    np.testing.assert_allclose(c.torque(0.0, q, np.zeros(7)), robot.gravity(q) - grad, atol=1e-12)


def test_saldarriaga_gains_equal_the_mapping():
    robot = panda()
    q0 = np.array([0, -np.pi / 4, 0, -3 * np.pi / 4, 0, np.pi / 2, np.pi / 4])
    K_C = np.diag([3000, 5000, 12000, 100, 150, 100.0])
    C_C = np.diag([20, 30, 40, 12, 22, 0.75])
    ref = lambda t: (q0, np.zeros(7))  # noqa: E731
    q, qd = q0 + 0.05, np.linspace(-0.5, 0.5, 7)
    J = robot.frame_jacobian(q, "panda_hand_tcp")
    Jdot = robot.frame_jacobian_dot(q, qd, "panda_hand_tcp")
    for with_kb in (False, True):
        c = JointImpedanceTracking(robot, "panda_hand_tcp", K_C, C_C, ref, with_KB=with_kb)
        K_q_ref = J.T @ K_C @ J + (J.T @ C_C @ Jdot if with_kb else 0.0)  # (18), K_G neglected (§5)
        C_q_ref = J.T @ C_C @ J  # (19)
        for K_q, C_q in (c.gains(q, qd), c._gains_fast(q, qd)):
            np.testing.assert_allclose(K_q, K_q_ref, atol=1e-9)
            np.testing.assert_allclose(C_q, C_q_ref, atol=1e-9)
        m = cartesian_to_joint(J, K_C, C_C, Jdot=Jdot if with_kb else None)
        tau_ref = pin.nonLinearEffects(robot.model, robot.model.createData(), q, qd) - m.K_q @ (q - q0) - m.C_q @ qd
        np.testing.assert_allclose(c.torque(0.0, q, qd), tau_ref, atol=1e-8)


def test_circle_reference_traces_the_circle():
    robot = panda()
    q0 = np.array([0, -np.pi / 4, 0, -3 * np.pi / 4, 0, np.pi / 2, np.pi / 4])
    ref = circle_reference(robot, "panda_hand_tcp", q0, radius=0.05, period=2.0, duration=2.5, ramp=0.5)
    p0 = robot.frame_position(q0, "panda_hand_tcp")
    R0 = robot.frame_placement(q0, "panda_hand_tcp").rotation
    centre = p0 - np.array([0.05, 0.0, 0.0])
    for t in (0.0, 0.3, 1.0, 1.7, 2.5):
        q_d, _ = ref(t)
        p = robot.frame_position(q_d, "panda_hand_tcp")
        assert np.linalg.norm(p[:2] - centre[:2]) == pytest.approx(0.05, abs=2e-4)
        assert p[2] == pytest.approx(p0[2], abs=2e-4)
        R = robot.frame_placement(q_d, "panda_hand_tcp").rotation
        assert np.linalg.norm(pin.log3(R0.T @ R)) < 1e-3
    # the reference velocity is the derivative of the reference
    t = 1.2
    qa, qda = ref(t)
    qb, _ = ref(t + 1e-3)
    np.testing.assert_allclose((qb - qa) / 1e-3, qda, atol=2e-2 * np.abs(qda).max() + 1e-6)


# --------------------------------------------------------------------------------------------
# Closed loops in MuJoCo
# --------------------------------------------------------------------------------------------


def test_gravity_compensation_holds_the_pose(iiwa_problem):
    p = iiwa_problem
    q_star = p.plants[0].q
    c = OpSpaceImpedance(p.robot, p.h_c, np.ones(7), np.ones(7), p.h_c.value(q_star))
    res = simulate(p.robot, c, 1.0, q0=q_star)
    assert np.abs(res.q - q_star).max() < 1e-9


def test_static_deflection_is_hookes_law(two_link):
    """At rest, J_cᵀ K (r − h_c) + J_dᵀ F_d = 0 with J_d = J_c, so h_c − r = K⁻¹ F_d exactly."""
    robot, h = two_link
    r = h.value(Q_B)
    c = OpSpaceImpedance(robot, h, PAPER_K_0P1, PAPER_B_0P1, r)
    F = np.array([6.0, -4.0])
    dist = TaskForce(h, [Pulse(F, 0.0)])
    res = simulate(robot, c, 8.0, q0=Q_B, disturbance=dist)
    np.testing.assert_allclose(res.z_c[-1] - r, F / np.array(PAPER_K_0P1), rtol=1e-4)
    # the force applied by MuJoCo is J_d(q)ᵀ F at every logged state (Pinocchio's Jacobian)
    for kk in (0, 500, 4000):
        np.testing.assert_allclose(res.tau_ext[kk], h.jacobian(res.q[kk]).T @ F, atol=1e-9)
    np.testing.assert_allclose(res.f_ext[:-1, :3], np.tile([6.0, -4.0, 0.0], (res.t.size - 1, 1)))


def test_frame_wrench_torque_acts_through_the_angular_jacobian():
    robot = iiwa14()
    q = np.array([0, 0.5, 0, -1.5708, 0, -0.5, 0])
    w = np.array([1.0, -2.0, 3.0, 0.4, -0.5, 0.6])
    dist = FrameWrench(robot, "iiwa_link_ee", [Pulse(w, 0.0, 0.01)])
    c = JointPD(robot, q, np.full(7, 100.0), 0.2 * np.eye(7))
    res = simulate(robot, c, 0.02, q0=q, disturbance=dist)
    assert not res.diverged and res.t.size == 21
    J = robot.frame_jacobian(q, "iiwa_link_ee")
    np.testing.assert_allclose(res.tau_ext[0], J.T @ w, atol=1e-10)
    np.testing.assert_allclose(res.f_ext[0], w)
    assert np.all(res.tau_ext[15] == 0) and np.all(res.f_ext[15] == 0)  # after the pulse


def test_small_signal_gain_matches_an_independent_linear_simulation(two_link):
    """Larby & Forni (7) closed by F_c = −Kx, simulated by scipy.signal.lsim, vs the nonlinear arm."""
    robot, h = two_link
    k, b = np.array(PAPER_K_0P1), np.array(PAPER_B_0P1)
    c = OpSpaceImpedance(robot, h, k, b, h.value(Q_B))
    F0 = 1e-3
    dist = TaskForce(h, [Pulse([F0, 0.0], 0.5, 2.0), Pulse([0.0, F0], 2.0, 3.5)])
    perf = Performance(h, W1, W2, Q_B, gamma=0.1)
    res = simulate(robot, c, 6.0, disturbance=dist, performance=perf, control_rate=4000)
    P = linearize(h, h, Q_B, W1, W2)
    K = np.hstack([np.diag(k), np.diag(b)])
    sys = scipy.signal.StateSpace(P.A - P.B1 @ K, P.B2, P.C, np.zeros((4, 2)))
    t = np.linspace(0, 6.0, 24001)
    u = np.array([dist.value(tt) for tt in t])
    _, y, _ = scipy.signal.lsim(sys, u, t)
    gain_ref = math.sqrt(np.trapezoid(np.sum(y**2, 1), t) / np.trapezoid(np.sum(u**2, 1), t))
    g = res.metrics["l2_gain"]
    assert g["measured"] == pytest.approx(gain_ref, rel=2e-3)
    assert g["measured"] <= g["hinf_norm"] <= 0.1
    assert all(ch.holds for ch in res.checks)


def test_energy_balance_holds_for_passive_and_fails_for_active_damping(two_link):
    robot, h = two_link
    dist = larby_fig4(h, magnitude=2.0)
    for b, passive in ((PAPER_B_0P1, True), ([-0.5, -0.5], False)):
        c = OpSpaceImpedance(robot, h, PAPER_K_0P1, b, h.value(Q_B))
        res = simulate(robot, c, 8.0, q0=Q_B, disturbance=dist)
        check = next(ch for ch in res.checks if ch.name.startswith("energy balance"))
        assert check.holds is passive
        assert res.passed is passive
        if passive:
            e = res.metrics["energy"]
            # supplied energy = storage change + dissipation, to the accuracy of the sampled loop
            assert abs(e["supplied_J"] - e["storage_change_J"] - e["dissipated_J"]) < 2e-2 * e["supplied_J"]


def test_online_damping_is_recomputed_every_tick():
    robot = panda()
    q_star = np.full(7, 0.25)
    K = np.diag([80, 40, 80, 40, 80, 80, 20.0])
    calls = []

    def D_of(q):
        calls.append(q.copy())
        return design_damping(robot.mass_matrix(q), K, 1.0).D

    c = JointPD(robot, q_star, K, D_of)
    calls.clear()
    res = simulate(robot, c, 0.2, q0=np.zeros(7), control_rate=500, physics_dt=1e-3)
    # once per control tick (101 ticks, two physics steps each), at the measured pose of that tick
    assert len(calls) >= res.t.size
    np.testing.assert_array_equal(np.array(calls[:res.t.size]), res.q)
    assert np.abs(res.q[-1]).max() > 0.05  # the pose changed, so D(q) did


def test_critically_damped_modes_follow_the_closed_form():
    """Coleman et al. Prop. 1 with ξ = 1: each mode η_i of q̃ = W η decays as (1 + ω_i t) e^{−ω_i t}."""
    robot = panda()
    q_star = np.full(7, 0.25)
    K = np.diag([80, 40, 80, 40, 80, 80, 20.0])
    des = design_damping(robot.mass_matrix(q_star), K, 1.0)
    W, omega = des.W, np.sqrt(des.sigma_mk)
    eta0 = 1e-3 * np.ones(7)
    q0 = q_star + W @ eta0
    c = JointPD(robot, q_star, K, des.D)
    res = simulate(robot, c, 1.0, q0=q0, control_rate=5000)
    eta = np.linalg.solve(W, (res.q - q_star).T).T
    ref = eta0 * (1 + np.outer(res.t, omega)) * np.exp(-np.outer(res.t, omega))
    assert np.abs(eta - ref).max() < 0.02 * eta0.max()


def test_c11_reaches_q_star_from_zero():
    robot = panda()
    q_star = np.full(7, 0.25)
    pot = coleman_c11_potential(q_star)
    D = design_damping(robot.mass_matrix(q_star), pot.hessian(), 1.0).D
    c = JointPotential.from_potential(robot, pot, D)
    res = simulate(robot, c, 4.0, q0=np.zeros(7))
    assert np.abs(res.q[-1] - q_star).max() < 1e-3
    assert all(ch.holds for ch in res.checks if ch.required)  # H_d does not grow without input
    # without input the storage only decreases, up to the O(dt²) work of the held torque per tick
    assert np.all(np.diff(res.H_d) <= 1e-6 * res.H_d[0])
    assert res.H_d[-1] < 1e-6 * res.H_d[0]


def test_tracking_with_2sqrtK_damping_diverges_at_1khz():
    """Saldarriaga §5.1: C_C1 = 2√K_C made the Panda unstable; so does the 1 kHz sampled loop here."""
    robot = panda()
    q0 = np.array([0, -np.pi / 4, 0, -3 * np.pi / 4, 0, np.pi / 2, np.pi / 4])
    ref = circle_reference(robot, "panda_hand_tcp", q0, duration=0.5)
    K_C = np.array([3000, 5000, 12000, 100, 150, 100.0])
    bad = simulate(robot, JointImpedanceTracking(robot, "panda_hand_tcp", K_C, 2 * np.sqrt(K_C), ref), 0.5, q0=q0)
    assert bad.diverged and not bad.passed and bad.t[-1] < 0.5
    good = simulate(robot, JointImpedanceTracking(robot, "panda_hand_tcp", K_C, [20, 30, 40, 12, 22, 0.75], ref),
                    0.5, q0=q0)
    assert not good.diverged and good.passed
    x = np.array([robot.frame_position(q, "panda_hand_tcp") for q in good.q[::50]])
    xd = np.array([robot.frame_position(ref(t)[0], "panda_hand_tcp") for t in good.t[::50]])
    assert np.abs(x - xd).max() < 5e-3


# --------------------------------------------------------------------------------------------
# Timing, disturbances, metrics
# --------------------------------------------------------------------------------------------


def test_control_rate_is_independent_of_the_physics_step(two_link):
    robot, h = two_link
    c = OpSpaceImpedance(robot, h, PAPER_K_0P1, PAPER_B_0P1, h.value(Q_B))
    dist = TaskForce(h, [Pulse([3.0, 0.0], 0.1)])
    runs = [simulate(robot, c, 1.0, q0=Q_B, disturbance=dist, control_rate=250, physics_dt=dt)
            for dt in (4e-3, 1e-3, 2.5e-4)]
    assert all(r.t.size == 251 for r in runs)  # samples at the control ticks
    # a finer physics step changes nothing but the integration error of the same sampled loop ...
    assert max(np.abs(r.q - runs[2].q).max() for r in runs) < 1e-7
    # ... while another control rate is another loop
    faster = simulate(robot, c, 1.0, q0=Q_B, disturbance=dist, control_rate=1000, physics_dt=2.5e-4)
    assert np.abs(faster.q[::4] - runs[2].q).max() > 1e-5
    with pytest.raises(SpecError, match="divide the control period"):
        simulate(robot, c, 1.0, q0=Q_B, control_rate=300, physics_dt=1e-3)


def test_pulses_and_schedules():
    robot = planar_2link()
    h = FramePosition(robot, "ee", ["x", "y"])
    d = TaskForce(h, [Pulse([1.0, 0.0], 1.0, 3.0), Pulse([0.0, 2.0], 2.0)])
    np.testing.assert_array_equal(d.value(0.5), [0, 0])
    np.testing.assert_array_equal(d.value(2.5), [1, 2])
    np.testing.assert_array_equal(d.value(3.0), [0, 2])
    with pytest.raises(SpecError, match="after its start"):
        Pulse([1.0], 2.0, 1.0)
    with pytest.raises(SpecError, match="expected 2 values"):
        TaskForce(h, [Pulse([1.0, 2.0, 3.0])])
    with pytest.raises(SpecError, match="3 .* or 6"):
        FrameWrench(robot, "ee", [Pulse([1.0, 2.0])])
    with pytest.raises(SpecError, match=r"z_d = \(x, y\)"):
        larby_fig4(Stack([h, JointCoordinates(robot, [1])]))


def test_fig6_force_is_ten_newtons_along_the_diagonal(iiwa_problem):
    d = larby_fig6(iiwa_problem.h_d)
    F = d.value(2.0)
    assert np.linalg.norm(F[:3]) == pytest.approx(10.0)
    np.testing.assert_allclose(F[:3], F[0]) and np.testing.assert_array_equal(F[3:], 0)
    np.testing.assert_array_equal(d.value(5.0), 0)


def test_segment_metrics_of_textbook_responses():
    t = np.linspace(0, 10, 100001)
    tau = 0.5
    first = 1 - np.exp(-t / tau)  # settles into 2 % at ln(50) τ
    zeta, wn = 0.3, 4.0
    wd = wn * math.sqrt(1 - zeta**2)
    second = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    m = segment_metrics(t, np.stack([first, second], 1), [])
    assert m["settling_time"][0] == pytest.approx(math.log(50) * tau, abs=1e-3)
    assert m["overshoot"][0] == pytest.approx(0.0, abs=1e-9)
    assert m["overshoot"][1] == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=1e-4)
    assert m["peak"][1] == pytest.approx(1 + math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=1e-4)
    # a response that is still moving at the end of its segment has not settled
    m2 = segment_metrics(t, (1 - np.exp(-t / 5.0))[:, None], [])
    assert m2["settling_time"][0] is None
