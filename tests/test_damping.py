"""Damping for prescribed damping ratios (Coleman, Franzese & Borja): Lemma 1, Prop. 1, eq. (19), C11.

Reference values come from the paper (Table 1, §3.1) or from computations that
do not go through the design's own path: the generalised symmetric eigenproblem
K v = ω² M v solved by scipy, the eigenvalues of 𝒜 (14) from numpy, and the
closed-form roots ω(-ξ ± √(ξ² - 1)) of each second-order factor (18).
"""

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import linear_sum_assignment

from impedance_synth.design.damping import (
    GradientPotential,
    LogCoshPotential,
    PowerPotential,
    QuadraticPotential,
    coleman_c11_potential,
    complex_step_hessian,
    damping_ratios,
    design_damping,
    design_from_potential,
    design_task_space_damping,
    inertia_factor,
    inertia_shaped_design,
    inertia_shaped_stiffness,
    linearized_closed_loop,
    naive_damping,
    naive_design,
    operational_space_inertia,
    simultaneous_diagonalization,
)
from impedance_synth.core.errors import DimensionError

ZETA_TOL = 1e-10        # ζ of the exact linear closed loop vs the prescribed ξ
ROOT_RTOL = 1e-9        # eigenvalues of 𝒜 vs the closed-form roots, relative to max |λ|
MATRIX_RTOL = 1e-10     # matrix identities, relative to the largest entry

#: Coleman et al. §3.1: K_d and ξ_d.
K_D = np.diag([80.0, 40, 80, 40, 80, 80, 20])
XI_D = np.array([0.5, 0.7, 0.7, 1, 1.3, 1.3, 1.5])


def random_spd(rng, n, scale=1.0, floor=0.05):
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T + floor * n * np.eye(n))


def reference_roots(M, K, xi):
    """Roots of the n decoupled factors λ² + 2ξ_iω_iλ + ω_i², ω_i² from scipy's eigh(K, M), highest first."""
    w2 = scipy.linalg.eigh(K, M, eigvals_only=True)[::-1]
    w = np.sqrt(w2)
    d = np.sqrt((xi**2 - 1).astype(complex))
    return np.concatenate([w * (-xi + d), w * (-xi - d)])


def assert_same_multiset(a, b, rtol):
    cost = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(cost)
    assert np.max(cost[r, c]) <= rtol * max(1.0, np.max(np.abs(b)))


@pytest.mark.parametrize("seed", range(12))
def test_closed_loop_damping_ratios_equal_prescribed(seed):
    """Random SPD M, K and random ξ: the linearised closed loop has ζ_i = ξ_i (Prop. 1)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 10))
    M = random_spd(rng, n, 0.5)
    K = random_spd(rng, n, 30.0)
    # away from ξ = 1, where a double root makes the individual roots ill-conditioned
    xi = np.where(rng.random(n) < 0.5, rng.uniform(0.05, 0.8, n), rng.uniform(1.3, 4.0, n))
    d = design_damping(M, K, xi)
    zeta, omega = damping_ratios(M, K, d.D)
    np.testing.assert_allclose(zeta, xi, rtol=0, atol=ZETA_TOL)
    w_ref = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)[::-1])
    np.testing.assert_allclose(omega, w_ref, rtol=1e-10)
    np.testing.assert_allclose(d.predicted_omega_n, w_ref, rtol=1e-10)
    # independent of the pairing: every eigenvalue of 𝒜 (14) is a root of its mode's factor (18)
    lam = np.linalg.eigvals(linearized_closed_loop(M, K, d.D))
    assert_same_multiset(lam, reference_roots(M, K, xi), ROOT_RTOL)


@pytest.mark.parametrize("seed", range(4))
def test_critically_damped_modes(seed):
    """ξ = 1 for every mode (Table 1, C1): double roots, ζ = 1 to rounding, roots at -ω_i."""
    rng = np.random.default_rng(100 + seed)
    n = 7
    M, K = random_spd(rng, n), random_spd(rng, n, 50.0)
    d = design_damping(M, K, 1.0)
    zeta, _ = damping_ratios(M, K, d.D)
    np.testing.assert_allclose(zeta, 1.0, rtol=0, atol=1e-7)
    # the pencil M λ² + D λ + K is singular at λ = -ω_i (a double root of (18))
    for w in np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)):
        s = np.linalg.svd(M * w**2 - d.D * w + K, compute_uv=False)
        assert s[-1] <= 1e-9 * s[0]


def test_lemma_1_identities():
    """Wᵀ M W = I, Wᵀ K W = Σ_mk (Lemma 1), Wᵀ D W = Σ_D (12), M⁻¹ = φᵀφ (9)."""
    rng = np.random.default_rng(7)
    M, K = random_spd(rng, 6), random_spd(rng, 6, 20.0)
    xi = rng.uniform(0.2, 2.0, 6)
    d = design_damping(M, K, xi)
    I = np.eye(6)
    np.testing.assert_allclose(d.W.T @ M @ d.W, I, atol=MATRIX_RTOL)
    np.testing.assert_allclose(d.W.T @ K @ d.W, np.diag(d.sigma_mk), atol=MATRIX_RTOL * np.max(d.sigma_mk))
    np.testing.assert_allclose(d.W.T @ d.D @ d.W, np.diag(d.sigma_D), atol=MATRIX_RTOL * np.max(d.sigma_D))
    np.testing.assert_allclose(d.sigma_D, 2 * xi * np.sqrt(d.sigma_mk), rtol=1e-14)  # (13)
    np.testing.assert_allclose(d.phi.T @ d.phi, np.linalg.inv(M), rtol=1e-10, atol=1e-12)
    assert np.allclose(d.phi, np.triu(d.phi)), "φ_m is the upper Cholesky factor of M⁻¹"
    assert np.all(np.diff(d.sigma_mk) <= 0), "modes in the order of the singular values of (10)"
    np.testing.assert_allclose(d.D, d.D.T, atol=0)
    assert np.linalg.eigvalsh(d.D)[0] > 0


def test_damping_does_not_depend_on_the_choice_of_phi():
    """Any φ with M⁻¹ = φᵀφ gives the same D (φ' = Qφ, Q orthogonal): compare with φ = M^-½."""
    rng = np.random.default_rng(3)
    M, K = random_spd(rng, 5), random_spd(rng, 5, 10.0)
    xi = np.array([0.3, 0.6, 0.9, 1.4, 2.0])
    phi = np.real(scipy.linalg.inv(scipy.linalg.sqrtm(M)))      # symmetric square root of M⁻¹
    sigma, U = np.linalg.eigh(phi @ K @ phi.T)
    U, sigma = U[:, ::-1], sigma[::-1]
    W = phi.T @ U
    D_ref = np.linalg.inv(W).T @ np.diag(2 * xi * np.sqrt(sigma)) @ np.linalg.inv(W)
    np.testing.assert_allclose(design_damping(M, K, xi).D, D_ref, rtol=1e-9, atol=1e-12)


def test_proposed_equals_naive_for_unit_inertia_and_diagonal_K():
    """M = I and K diagonal: Prop. 1 reduces to D = 2ξK^½ (eq. 19, Coleman et al. §3.1, C10)."""
    k = np.array([80.0, 40, 80, 40, 80, 80, 20]) / 4          # K_d / 4 (Table 1, C9 and C10)
    I = np.eye(7)
    for xi in (1.0, np.sqrt(2) / 2, 1.5):
        np.testing.assert_allclose(design_damping(I, np.diag(k), xi).D, naive_damping(np.diag(k), xi), rtol=1e-13)
        np.testing.assert_allclose(naive_damping(np.diag(k), xi), np.diag(2 * xi * np.sqrt(k)), rtol=1e-15)
    # a ratio per mode: mode i of Prop. 1 is the i-th stiffest joint here, so with K sorted
    # descending the two designs agree joint by joint
    k_sorted = np.array([90.0, 70, 50, 30, 20, 10, 5])
    np.testing.assert_allclose(design_damping(I, np.diag(k_sorted), XI_D).D,
                               np.diag(2 * XI_D * np.sqrt(k_sorted)), rtol=1e-13)


def test_proposed_differs_from_naive_when_inertia_matters():
    """For M ≠ I the naive design misses ξ (Coleman et al. §3.1, Figs. 6, 9)."""
    rng = np.random.default_rng(11)
    M = random_spd(rng, 7, 0.2)
    zeta, _ = damping_ratios(M, K_D, naive_damping(K_D, 1.0))
    assert np.max(np.abs(zeta - 1.0)) > 0.1
    zeta, _ = damping_ratios(M, K_D, design_damping(M, K_D, 1.0).D)
    np.testing.assert_allclose(zeta, 1.0, atol=1e-7)


def test_naive_design_predicts_unit_mass_modes():
    d = naive_design(np.eye(3), np.diag([9.0, 4, 1]), 0.5)
    np.testing.assert_allclose(d.predicted_omega_n, [3, 2, 1])
    np.testing.assert_allclose(d.D, np.diag([3.0, 2, 1]))


def test_naive_non_diagonal_K_uses_the_matrix_square_root():
    K = np.array([[184.0, -72], [-72, 76]])                   # the q2-q4 block of K_n (§3.1)
    D = naive_damping(K, 1.0)
    np.testing.assert_allclose((D / 2) @ (D / 2), K, rtol=1e-12)
    np.testing.assert_allclose(D, 2 * np.real(scipy.linalg.sqrtm(K)), rtol=1e-12)


def test_inertia_shaped_stiffness_and_damping():
    """K = φ⁻¹Σ_Kφ⁻ᵀ gives W_mk = φᵀ and σ_mk = σ_K (Coleman et al. §3.1, K_m of C8)."""
    rng = np.random.default_rng(5)
    M = random_spd(rng, 7, 0.3)
    sigma_K = 1000 * np.array([2.5, 2.5, 2.5, 2.5, 3.6, 2.5, 10])   # K_m (§3.1)
    K = inertia_shaped_stiffness(M, sigma_K)
    phi_ref = np.linalg.cholesky(np.linalg.inv(M)).T
    np.testing.assert_allclose(K, np.linalg.inv(phi_ref) @ np.diag(sigma_K) @ np.linalg.inv(phi_ref).T, rtol=1e-9)
    np.testing.assert_allclose(np.sort(scipy.linalg.eigh(K, M, eigvals_only=True)), np.sort(sigma_K), rtol=1e-10)
    d = inertia_shaped_design(M, sigma_K, 1.0)
    np.testing.assert_allclose(d.W, phi_ref.T, rtol=1e-10, atol=1e-12)
    # the proposed design for the same K gives the same D
    np.testing.assert_allclose(design_damping(M, K, 1.0).D, d.D, rtol=1e-8, atol=1e-10)
    zeta, omega = damping_ratios(M, K, d.D)
    np.testing.assert_allclose(zeta, 1.0, atol=1e-6)   # repeated σ_K: a defective cluster at ω = 50
    np.testing.assert_allclose(np.sort(omega), np.sort(np.sqrt(sigma_K)), rtol=1e-5)


def test_task_space_damping_on_a_square_jacobian():
    """Remark 2: design with Λ = J⁻ᵀ M J⁻¹; the joint loop with Jᵀ K_x J, Jᵀ D_x J has ζ = ξ."""
    from impedance_synth.robots import planar_2link

    robot = planar_2link()
    q = np.array([0.3, 1.2])
    M, J = robot.mass_matrix(q), robot.frame_jacobian(q, "ee")[:2]
    Lam = operational_space_inertia(M, J)
    Jinv = np.linalg.inv(J)
    np.testing.assert_allclose(Lam, Jinv.T @ M @ Jinv, rtol=1e-12)
    K_x = np.array([[400.0, 50], [50, 900]])
    d = design_task_space_damping(M, J, K_x, [0.4, 1.7])
    zeta, _ = damping_ratios(M, J.T @ K_x @ J, J.T @ d.D @ J)
    np.testing.assert_allclose(zeta, [0.4, 1.7], atol=1e-10)


# --------------------------------------------------------------------------- C11
def paper_c11_gradient(qt):
    """∂V_d/∂q of C11 exactly as printed in Coleman et al. §3.1."""
    t = np.tanh(10 * qt)
    return np.array([8 * t[0], 4 * t[1] + qt[1] ** 3, 8 * t[2], 4 * t[3], 8 * t[4], 8 * t[5], 2 * t[6]])


def test_c11_hessian_at_q_star_is_K_d():
    """The C11 linearisation equals C1's: Hessian at q* = diag(80, 40, 80, 40, 80, 80, 20) = K_d (§3.1)."""
    q_star = np.full(7, 0.25)
    V = coleman_c11_potential(q_star)
    np.testing.assert_allclose(V.hessian(), K_D, rtol=1e-15)
    np.testing.assert_allclose(V.gradient(q_star), 0.0, atol=0)
    rng = np.random.default_rng(0)
    M = random_spd(rng, 7, 0.2)
    np.testing.assert_allclose(design_from_potential(M, V, 1.0).D, design_damping(M, K_D, 1.0).D, rtol=1e-13)


def test_c11_gradient_matches_the_paper_and_hessian_is_exact_everywhere():
    q_star = np.full(7, 0.25)
    V = coleman_c11_potential(q_star)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = q_star + rng.uniform(-0.3, 0.3, 7)
        np.testing.assert_allclose(V.gradient(q), paper_c11_gradient(q - q_star), rtol=1e-14, atol=1e-14)
        H_ref = complex_step_hessian(paper_c11_gradient, q - q_star)   # from the printed gradient only
        np.testing.assert_allclose(V.hessian(q), H_ref, rtol=1e-13, atol=1e-12)
        # and a central difference of the printed gradient agrees to its truncation error
        h = 1e-6
        H_fd = np.column_stack([(paper_c11_gradient(q - q_star + h * e) - paper_c11_gradient(q - q_star - h * e)) / (2 * h)
                                for e in np.eye(7)])
        np.testing.assert_allclose(V.hessian(q), H_fd, rtol=1e-6, atol=1e-6)


def test_potential_values_and_gradients_agree():
    """∇V from the terms against a central difference of their values (ln cosh, power, quadratic)."""
    rng = np.random.default_rng(2)
    q_star = rng.normal(size=4)
    V = (LogCoshPotential([0.5, 1.0, 0.2, 0.7], 3.0, q_star) + PowerPotential(4, 2, 0.3, 4, q_star)
         + QuadraticPotential(random_spd(rng, 4), q_star))
    q = q_star + rng.normal(size=4) * 0.4
    h = 1e-6
    g_fd = np.array([(V.value(q + h * e) - V.value(q - h * e)) / (2 * h) for e in np.eye(4)])
    np.testing.assert_allclose(V.gradient(q), g_fd, rtol=1e-7, atol=1e-8)
    assert V.value(q_star) == pytest.approx(0.0, abs=1e-15)


def test_gradient_potential_uses_the_complex_step():
    """A user gradient without a Hessian: the complex step is exact (no step-size error)."""
    def grad(qt):
        return np.array([np.sinh(qt[0]) + qt[1] ** 2, 2 * qt[0] * qt[1] + np.exp(qt[1]) - 1])

    V = GradientPotential(grad, [0.0, 0.0])
    qt = np.array([0.7, -0.4])
    H_exact = np.array([[np.cosh(0.7), 2 * -0.4], [2 * -0.4, 2 * 0.7 + np.exp(-0.4)]])
    np.testing.assert_allclose(V.hessian(qt), H_exact, rtol=1e-15, atol=1e-15)


def test_complex_step_rejects_what_it_cannot_differentiate():
    with pytest.raises(ValueError, match="returned real numbers"):
        complex_step_hessian(lambda q: np.abs(q).astype(float), np.ones(3))
    with pytest.raises(ValueError, match="not symmetric"):
        complex_step_hessian(lambda q: np.array([q[1], 2 * q[0]]), np.ones(2))


def test_assumption_1_and_2_checked():
    M = np.eye(2)
    V = GradientPotential(lambda qt: qt + 1.0, [0.0, 0.0])
    with pytest.raises(ValueError, match="Assumption 1"):
        design_from_potential(M, V, 1.0)
    V = GradientPotential(lambda qt: np.array([qt[0], -qt[1]]), [0.0, 0.0])
    with pytest.raises(ValueError, match="Hessian of V_d at q\\* must be positive definite"):
        design_from_potential(M, V, 1.0)


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("M, K, xi, error, match", [
    (np.diag([1.0, -1.0]), np.eye(2), 1.0, ValueError, r"^M must be positive definite"),
    (np.array([[1.0, 0.5], [0.0, 1.0]]), np.eye(2), 1.0, ValueError, r"^M must be symmetric"),
    (np.eye(2), np.diag([1.0, 0.0]), 1.0, ValueError, r"^K must be positive definite"),
    (np.eye(2), np.array([[1.0, 2.0], [0.0, 1.0]]), 1.0, ValueError, r"^K must be symmetric"),
    (np.eye(2), np.eye(3), 1.0, DimensionError, r"Incompatible dimensions of K: expected \(2, 2\), got \(3, 3\)"),
    (np.eye(2), np.eye(2), 0.0, ValueError, r"xi must be positive"),
    (np.eye(2), np.eye(2), [1.0, -0.5], ValueError, r"xi must be positive"),
    (np.eye(2), np.eye(2), [1.0, 1.0, 1.0], DimensionError, r"Incompatible dimensions of xi"),
    (np.ones((2, 3)), np.eye(2), 1.0, DimensionError, r"M must be square"),
    (np.array([[1.0, np.nan], [np.nan, 1.0]]), np.eye(2), 1.0, ValueError, r"M must hold finite numbers"),
])
def test_bad_input_names_the_matrix(M, K, xi, error, match):
    with pytest.raises(error, match=match):
        design_damping(M, K, xi)


def test_bad_input_elsewhere():
    with pytest.raises(ValueError, match="^M must be positive definite"):
        inertia_factor(-np.eye(2))
    with pytest.raises(ValueError, match="sigma_K must be positive"):
        inertia_shaped_stiffness(np.eye(2), [1.0, -1.0])
    with pytest.raises(DimensionError, match="Incompatible dimensions of J"):
        operational_space_inertia(np.eye(2), np.ones((3, 2)))
    with pytest.raises(ValueError, match="J must have full row rank"):
        operational_space_inertia(np.eye(3), np.array([[1.0, 0, 0], [2.0, 0, 0]]))
    with pytest.raises(ValueError, match="^K must be positive definite"):
        naive_damping(-np.eye(2), 1.0)
    with pytest.raises(ValueError, match="exponent must be an even integer"):
        PowerPotential(3, 1, 0.25, 3)
    _, sigma, _, _ = simultaneous_diagonalization(np.eye(2), np.diag([1.0, 4.0]))
    np.testing.assert_allclose(sigma, [4.0, 1.0])
