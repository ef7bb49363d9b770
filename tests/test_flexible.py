"""Flexible-joint design (Donaire et al.): gains (13)–(15), inverse map (25)–(27), the closed loop
(16)–(19), the robot description, and the time simulation of (39) + (44)."""

import numpy as np
import pytest

from impedance_synth.design.flexible import (
    closed_loop_coordinates,
    closed_loop_model,
    closed_loop_ph,
    controlled_plant,
    coordinate_change,
    gains_from_shaped,
    open_loop_ph,
    shaped_from_gains,
)
from impedance_synth.core.errors import DimensionError
from impedance_synth.robots import planar_2link
from impedance_synth.robots.flexible import FlexibleJointRobot, point_mass
from impedance_synth.core.validate import as_square
from impedance_synth.sim.flexible import (
    FlexibleController,
    StepTorque,
    gravity_compensation,
    simulate_flexible,
    simulate_shaped,
    simulate_target,
)

#: Algebraic identities hold to round-off.
ALG_RTOL = 1e-10
#: §IV-A of the paper.
M1, J1, K1, D1 = 3.0, 3.0, 1e6, 1.0


def spd(rng, n, scale=1.0):
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T + n * np.eye(n))


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def random_robot(rng, n):
    """Constant M, J, K and a damping D = 0.01 K (so that D K⁻¹ K_e is symmetric for any K_e)."""
    M, J, K = spd(rng, n), spd(rng, n, 0.5), spd(rng, n, 100.0)
    return M, J, K, 0.01 * K


# ------------------------------------------------------------------ (13)–(15) and (25)–(27)
@pytest.mark.parametrize("n", [1, 3])
def test_round_trip_shaped_to_gains_to_shaped(rng, n):
    M, J, K, D = random_robot(rng, n)
    J_e, K_e = spd(rng, n, 0.3), spd(rng, n, 50.0)
    d = gains_from_shaped(M, J, K, D, J_e, K_e)
    back = shaped_from_gains(M, J, K, D, d.K_F, d.K_G)
    np.testing.assert_allclose(back.J_e, J_e, rtol=ALG_RTOL, atol=ALG_RTOL * np.abs(J_e).max())
    np.testing.assert_allclose(back.K_e, K_e, rtol=ALG_RTOL, atol=ALG_RTOL * np.abs(K_e).max())
    np.testing.assert_allclose(back.D_e, d.D_e, rtol=ALG_RTOL, atol=ALG_RTOL * np.abs(d.D_e).max())
    np.testing.assert_allclose(back.K_H, d.K_H, rtol=ALG_RTOL, atol=ALG_RTOL)
    assert d.admissible and back.admissible


def test_round_trip_gains_to_shaped_to_gains(rng):
    # a full K_F gives, in general, a K_e of (26) that is not symmetric: the condition says so
    M, J, K, D = random_robot(rng, 2)
    K_F = 0.05 * np.array([[1.0, 0.2], [-0.1, 0.5]])
    d = shaped_from_gains(M, J, K, D, K_F, 0.0)
    K_e = K @ np.linalg.solve(J, J - K_F @ M)
    asym = np.abs(K_e - K_e.T).max() / np.abs(K_e).max()
    claim = next(c for c in d.conditions if c.name == "K_e symmetric")
    assert claim.holds == (asym <= 1e-9) and asym > 1e-6
    # a diagonal robot and diagonal gains always give symmetric matrices
    Md, Jd, Kd, Dd = np.diag([2.0, 1.0]), np.diag([1.5, 0.7]), np.diag([1e4, 5e3]), np.diag([3.0, 1.0])
    KF, KG = np.diag([0.3, -0.2]), np.diag([2.0, 0.5])
    g = shaped_from_gains(Md, Jd, Kd, Dd, KF, KG)
    f = gains_from_shaped(Md, Jd, Kd, Dd, g.J_e, g.K_e)
    np.testing.assert_allclose(f.K_F, KF, atol=1e-12)
    np.testing.assert_allclose(f.K_G, KG, atol=1e-12)


@pytest.mark.parametrize("K_F", [-0.9, -0.5, 0.0, 0.5, 0.9])
def test_remark2_closed_forms(K_F):
    """Remark 2 (K_G = 0): J_e = (J − K_F M)/(K_F + 1), K_e = K/J (J − K_F M), D_e = D/J (J − K_F M)."""
    d = shaped_from_gains(M1, J1, K1, D1, K_F, 0.0)
    assert d.J_e[0, 0] == pytest.approx((J1 - K_F * M1) / (K_F + 1), rel=1e-14)
    assert d.K_e[0, 0] == pytest.approx(K1 / J1 * (J1 - K_F * M1), rel=1e-14)
    assert d.D_e[0, 0] == pytest.approx(D1 / J1 * (J1 - K_F * M1), rel=1e-14)


@pytest.mark.parametrize("K_F, K_G", [(-0.9, 0.0), (0.0, 1.0), (0.9, 4.0)])
def test_gains_13_to_15_one_dof(K_F, K_G):
    """Scalar (13)–(15) written out: K_F = −J/K (K_e − K)/M, K_H = J K_e/(K J_e), K_G = K_H − K_F − 1."""
    J_e = (J1 - K_F * M1) / (K_F + K_G + 1)
    K_e = K1 / J1 * (J1 - K_F * M1)
    d = gains_from_shaped(M1, J1, K1, D1, J_e, K_e)
    assert d.K_F[0, 0] == pytest.approx(-J1 / K1 * (K_e - K1) / M1, rel=1e-12)
    assert d.K_H[0, 0] == pytest.approx(J1 * K_e / (K1 * J_e), rel=1e-12)
    assert d.K_F[0, 0] == pytest.approx(K_F, abs=1e-12)
    assert d.K_G[0, 0] == pytest.approx(K_G, abs=1e-11)
    assert d.K_H[0, 0] == pytest.approx(K_F + K_G + 1, rel=1e-12)


def test_d_e_condition_reported_for_gains():
    """The inverse map reports (does not raise) a non-passive point: K_F above J/M gives K_e < 0."""
    d = shaped_from_gains(M1, J1, K1, D1, 1.1, 0.0)
    failed = {c.name for c in d.conditions if not c.holds}
    assert "K_e ≻ 0 (shaped stiffness)" in failed and not d.admissible
    lossless = gains_from_shaped(M1, J1, K1, 0.0, 1.0, 2 * K1)
    assert lossless.admissible and np.all(lossless.D_e == 0)
    info = [c for c in lossless.conditions if not c.required]
    assert info and not info[0].holds  # D_e ≻ 0 fails as information only


# ------------------------------------------------------------------ bad input
def test_bad_input_names_the_matrix(rng):
    M, J, K, D = random_robot(rng, 2)
    with pytest.raises(ValueError, match="K must be positive definite"):
        gains_from_shaped(M, J, np.diag([1.0, -1.0]), D, J, K)
    with pytest.raises(ValueError, match="J_e must be symmetric"):
        gains_from_shaped(M, J, K, D, np.array([[1.0, 0.5], [0.0, 1.0]]), K)
    with pytest.raises(ValueError, match="D must be positive semidefinite"):
        gains_from_shaped(M, J, K, np.diag([1.0, -1.0]), J, K)
    with pytest.raises(DimensionError, match=r"K_e: expected \(2, 2\), got \(3, 3\)"):
        gains_from_shaped(M, J, K, D, J, np.eye(3))
    with pytest.raises(ValueError, match="M must be a number"):
        gains_from_shaped("heavy", J1, K1, D1, 1.0, 1.0)
    # D_e = D K⁻¹ K_e not symmetric: diagonal D and K, full K_e
    with pytest.raises(ValueError, match=r"D_e = D K⁻¹ K_e must be symmetric \(Donaire et al., Proposition 1\)"):
        gains_from_shaped(np.eye(2), np.eye(2), np.diag([1e3, 2e3]), np.diag([1.0, 5.0]), np.eye(2),
                          np.array([[1e3, 300.0], [300.0, 2e3]]))
    with pytest.raises(ValueError, match="K_F \\+ K_G \\+ I is singular"):
        shaped_from_gains(M1, J1, K1, D1, -0.5, -0.5)
    with pytest.raises(DimensionError, match="square matrix"):
        as_square("J", np.ones((2, 3)))


def test_robot_description_validated():
    link = planar_2link()
    arm = FlexibleJointRobot(link, J=[0.5, 0.3], K=1e3, D=0.0)
    np.testing.assert_array_equal(arm.K, 1e3 * np.eye(2))
    with pytest.raises(ValueError, match="K must be positive definite"):
        FlexibleJointRobot(link, J=[0.5, 0.3], K=[1e3, -1.0], D=0.0)
    with pytest.raises(DimensionError, match=r"J: expected \(2, 2\), got \(3, 3\)"):
        FlexibleJointRobot(link, J=[0.5, 0.3, 0.1], K=1e3)
    with pytest.raises(ValueError, match="D must be symmetric"):
        FlexibleJointRobot(link, J=0.5, K=1e3, D=[[1.0, 0.5], [0.0, 1.0]])


def test_point_mass_is_constant_and_horizontal():
    link = point_mass(3.0)
    for q in (-1.0, 0.0, 2.5):
        assert link.mass_matrix([q])[0, 0] == pytest.approx(3.0, rel=1e-15)
        assert link.gravity([q])[0] == pytest.approx(0.0, abs=1e-15)


# ------------------------------------------------------------------ closed loop (16)–(19)
@pytest.mark.parametrize("n, with_gravity", [(1, False), (3, False), (3, True)])
def test_controlled_plant_has_the_state_matrix_of_16(rng, n, with_gravity):
    M, J, K, D = random_robot(rng, n)
    d = gains_from_shaped(M, J, K, D, spd(rng, n, 0.3), spd(rng, n, 80.0))
    K_link = spd(rng, n, 2.0) if with_gravity else None
    plant = controlled_plant(d, K_link=K_link)
    ph = closed_loop_ph(d, K_link=K_link)
    T = coordinate_change(d)
    A_new = T @ plant.A @ np.linalg.inv(T)
    np.testing.assert_allclose(A_new, ph.A, atol=ALG_RTOL * np.abs(ph.A).max())
    np.testing.assert_allclose(T @ plant.B, ph.B, atol=ALG_RTOL)
    # the same trajectories: x_new(t) = T x(t) by the matrix exponential
    from scipy.linalg import expm

    x0 = rng.normal(size=4 * n)
    for t in (0.01, 0.1):
        np.testing.assert_allclose(expm(ph.A * t) @ (T @ x0), T @ (expm(plant.A * t) @ x0), rtol=1e-8, atol=1e-9)


def test_closed_loop_ph_structure(rng):
    """(16): skew interconnection, dissipation [[D_e, −D_e], [−D_e, D_e]] on the momenta, 𝒬 from (17)."""
    n = 2
    M, J, K, D = random_robot(rng, n)
    d = gains_from_shaped(M, J, K, D, spd(rng, n, 0.3), spd(rng, n, 80.0))
    ph = closed_loop_ph(d)
    Jm, R = ph.interconnection, ph.dissipation
    np.testing.assert_array_equal(Jm, -Jm.T)
    np.testing.assert_allclose(R[2 * n:3 * n, 2 * n:3 * n], d.D_e)
    np.testing.assert_allclose(R[2 * n:3 * n, 3 * n:], -d.D_e)
    assert np.linalg.eigvalsh(0.5 * (R + R.T))[0] >= -1e-12
    np.testing.assert_allclose(ph.hessian[3 * n:, 3 * n:], np.linalg.inv(d.J_e), rtol=1e-12)
    # open loop (5)–(6): the same structure with (J, K, D)
    ol = open_loop_ph(M, J, K, D)
    np.testing.assert_allclose(ol.hessian[:n, n:2 * n], -K)
    np.testing.assert_allclose(ol.dissipation[2 * n:3 * n, 2 * n:3 * n], D)


def test_transformation_18_19_velocity_form(rng):
    """(21): φ̇ = J_e⁻¹ z with z of (19)."""
    n = 2
    M, J, K, D = random_robot(rng, n)
    d = gains_from_shaped(M, J, K, D, spd(rng, n, 0.3), spd(rng, n, 80.0))
    q, th, qd, thd = (rng.normal(size=n) for _ in range(4))
    phi, phid = closed_loop_coordinates(K, d.K_e, q, th, qd, thd)
    x_new = coordinate_change(d) @ np.concatenate([q, th, M @ qd, J @ thd])
    np.testing.assert_allclose(x_new[n:2 * n], phi, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.solve(d.J_e, x_new[3 * n:]), phid, rtol=1e-10)


def test_storage_of_linear_closed_loop_never_increases(rng):
    """Along the linear pH closed loop without input, H_CL(t) (17) is non-increasing."""
    from scipy.linalg import expm

    from impedance_synth.design.flexible import one_dof_model

    _, model = one_dof_model(M1, J1, K1, D1, 0.9, 4.0, K_phi=100.0, D_phi=10.0)
    x0 = np.array([0.01, -0.02, 0.3, 0.0])
    ts = np.linspace(0.0, 0.2, 2001)
    Phi = expm(model.A * (ts[1] - ts[0]))
    xs = [x0]
    for _ in ts[1:]:
        xs.append(Phi @ xs[-1])
    H = model.hamiltonian(np.array(xs))
    assert np.max(np.diff(H)) <= 1e-12 * H[0]
    assert H[-1] < 0.9 * H[0]


# ------------------------------------------------------------------ simulation (39) + (44)
@pytest.fixture(scope="module")
def two_link_arm():
    """A vertical 2-link arm (gravity, configuration-dependent M(q)) with elastic joints."""
    return FlexibleJointRobot(planar_2link(), J=[0.5, 0.3], K=[2e3, 1e3], D=[2.0, 1.0])


@pytest.mark.parametrize("damped", [True, False])
def test_storage_never_increases_without_input(two_link_arm, damped):
    """Proposition 2 (ii): with τ_e = τ_u = 0 the storage H_NCL (41) never increases (is conserved for D = 0)."""
    arm = two_link_arm if damped else FlexibleJointRobot(two_link_arm.link, two_link_arm.J, two_link_arm.K, 0.0)
    ctrl = FlexibleController(arm, 0.5 * arm.J, 1.5 * arm.K, outer_loop=False)
    r = simulate_flexible(arm, ctrl, 0.4, q0=[0.3, 0.5], theta0=[0.32, 0.45], qd0=[0.5, -1.0], thetad0=[0.0, 0.5],
                 rtol=1e-10, atol=1e-12, n_samples=801)
    H = r.storage
    if damped:
        assert np.max(np.diff(H)) <= 1e-9 * abs(H[0])
        assert H[-1] < H[0] - 1e-3 * abs(H[0])
    else:
        assert np.max(np.abs(H - H[0])) <= 1e-8 * abs(H[0])


def test_physical_arm_and_closed_loop_40_have_the_same_trajectories(two_link_arm):
    """Proposition 2 (i): the arm under (39)+(44) moves as the robot (J_e, K_e, D_e) under τ_u, φ = (42)."""
    arm = two_link_arm
    ctrl = FlexibleController(arm, 0.4 * arm.J, 2.0 * arm.K, K_phi=[200.0, 100.0], D_phi=[20.0, 10.0], q_d=[0.3, 0.6])
    tau = StepTorque(2, 1, 5.0, 0.05)
    r1 = simulate_flexible(arm, ctrl, 0.3, tau_e=tau, rtol=1e-10, atol=1e-12)
    r2 = simulate_shaped(arm, ctrl, 0.3, tau_e=tau, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(r1.q - r1.q[0])) > 1e-3  # the step moved the arm
    np.testing.assert_allclose(r1.q, r2.q, atol=1e-9)
    np.testing.assert_allclose(r1.phi, r2.theta, atol=1e-9)


def test_gravity_compensation_holds_the_pose(two_link_arm):
    """With (44) and ḡ, q = q_d, φ = φ_d = q_d + K_e⁻¹g(q_d) is an equilibrium at τ_e = 0."""
    arm = two_link_arm
    K_e = 2.0 * arm.K
    ctrl = FlexibleController(arm, 0.4 * arm.J, K_e, K_phi=[200.0, 100.0], D_phi=[20.0, 10.0], q_d=[0.3, 0.6])
    _, qbar = gravity_compensation(arm, K_e, ctrl.phi_d)
    np.testing.assert_allclose(K_e @ (ctrl.phi_d - qbar), arm.gravity(qbar), atol=1e-9)
    np.testing.assert_allclose(qbar, [0.3, 0.6], atol=1e-10)
    r = simulate_flexible(arm, ctrl, 0.2, rtol=1e-10, atol=1e-12, n_samples=21)
    assert np.max(np.abs(r.q - [0.3, 0.6])) < 1e-9


def test_equilibrium_under_load_matches_statics(two_link_arm):
    """The arm under (39)+(44) rests, with a constant τ_e, where the statics of (28)–(29) + (44) put it.

    The equilibrium (q, φ) is solved independently (fsolve); the simulation started there,
    with θ from inverting (42), must not move.
    """
    from scipy.optimize import fsolve

    arm = two_link_arm
    K_e, K_phi, q_d = 2.0 * arm.K, np.diag([200.0, 100.0]), np.array([0.3, 0.6])
    ctrl = FlexibleController(arm, 0.4 * arm.J, K_e, K_phi=K_phi, D_phi=[80.0, 15.0], q_d=q_d)
    tau_e = np.array([0.0, 3.0])

    def statics(x):
        q, phi = x[:2], x[2:]
        _, qbar = gravity_compensation(arm, K_e, phi)
        return np.concatenate([K_e @ (phi - q) - arm.gravity(q) + tau_e,
                               -K_e @ (phi - q) - K_phi @ (phi - ctrl.phi_d) + arm.gravity(qbar)])

    x = fsolve(statics, np.concatenate([q_d, ctrl.phi_d]), xtol=1e-14)
    q0, phi0 = x[:2], x[2:]
    theta0 = np.linalg.solve(arm.K, K_e @ phi0 - (K_e - arm.K) @ q0)     # (42) inverted
    assert np.max(np.abs(q0 - q_d)) > 1e-3                                # the load moved it
    r = simulate_flexible(arm, ctrl, 0.2, tau_e=tau_e, q0=q0, theta0=theta0, rtol=1e-10, atol=1e-12, n_samples=11)
    assert np.max(np.abs(r.q - q0)) < 1e-8
    assert np.max(np.abs(r.phi - phi0)) < 1e-8


def test_target_45_settles_at_the_spring_deflection():
    """(45) at rest: K_θ (q − q_d) = τ_e."""
    link = planar_2link()
    q_d = np.array([0.3, 0.6])
    r = simulate_target(link, [400.0, 200.0], [200.0, 100.0], q_d, 6.0, tau_e=StepTorque(2, 0, 4.0), n_samples=41)
    assert np.max(np.abs(r.qd[-1])) < 1e-6
    np.testing.assert_allclose(r.q[-1] - q_d, [4.0 / 400.0, 0.0], atol=1e-7)


def test_closed_loop_model_one_dof_matches_28_29():
    """closed_loop_model is (28)–(29) with (44): check ẋ = A x against the equations written out."""
    d = shaped_from_gains(M1, J1, K1, D1, 0.9, 4.0)
    m = closed_loop_model(d, K_phi=100.0, D_phi=10.0)
    q, phi, qd, phid = 0.01, 0.02, 0.3, -0.1
    x = np.array([q, phi, M1 * qd, d.J_e[0, 0] * phid])
    xdot = m.A @ x
    Je, Ke, De = d.J_e[0, 0], d.K_e[0, 0], d.D_e[0, 0]
    qdd = (Ke * (phi - q) + De * (phid - qd)) / M1
    phidd = (-Ke * (phi - q) - De * (phid - qd) - 100.0 * phi - 10.0 * phid) / Je
    np.testing.assert_allclose(xdot, [qd, phid, M1 * qdd, Je * phidd], rtol=1e-12)
