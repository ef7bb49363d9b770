"""Admittance τ_e → q̇ and its positive realness (Donaire et al. §III-C, §IV-A).

Reference values: eq. (31) and the Laplace transform of (28)–(29) with (44) written out here,
textbook positive-real functions, the paper's region −1 < K_F < J/M (§IV-A, Remark 2), and the
paper's qualitative findings of Figs 4–7.
"""

import math

import control
import numpy as np
import pytest

from impedance_synth.analysis.admittance import (
    admittance,
    admittance_1dof,
    admittance_error,
    desired_admittance,
    passivity_margin,
    passivity_region,
)
from impedance_synth.analysis.positive_real import frequency_test, kyp_test, positive_real
from impedance_synth.design.flexible import (
    closed_loop_model,
    gains_from_shaped,
    one_dof_model,
    shaped_from_gains,
)
from impedance_synth.core.errors import DimensionError
from impedance_synth.plotting.flexible import poles_zeros
from impedance_synth.workflows.studies import passivity_map

#: §IV-A: M = J = 3 kg, K = 1e6 N/m, D = 1 N·s/m, K_φ = 100 N/m, D_φ = 10 N·s/m.
M, J, K, D = 3.0, 3.0, 1e6, 1.0
K_PHI, D_PHI = 100.0, 10.0
#: The desired (4) as printed: s/(M_d s² + K_d s + D_d) with M_d = 3, K_d = 10, D_d = 100.
DESIRED_PRINTED = (3.0, 10.0, 100.0)
#: Distance to the bound of −1 < K_F < J/M in the "just inside / just outside" tests.
EPS = 1e-4
GAINS = [(kf, kg) for kf in (-0.9, 0.0, 0.9) for kg in (0.0, 1.0, 4.0)]


def y31(s, J_e, K_e, D_e):
    """Eq. (31) as printed."""
    return (J_e * s**2 + D_e * s + K_e) / (s * (J_e * M * s**2 + D_e * (J_e + M) * s + K_e * (J_e + M)))


def y_with_44(s, J_e, K_e, D_e, K_phi, D_phi):
    """Laplace transform of (28)–(29) with τ_u of (44) (no gravity), solved for q̇/τ_e."""
    A = np.array([[M * s**2 + D_e * s + K_e, -(D_e * s + K_e)],
                  [-(D_e * s + K_e), J_e * s**2 + (D_e + D_phi) * s + K_e + K_phi]], dtype=complex)
    return s * np.linalg.solve(A, np.array([1.0, 0.0]))[0]


# ------------------------------------------------------------------ the admittance
@pytest.mark.parametrize("K_F, K_G", GAINS)
def test_admittance_is_eq31_and_its_extension_with_44(K_F, K_G):
    d = shaped_from_gains(M, J, K, D, K_F, K_G)
    J_e, K_e, D_e = d.J_e[0, 0], d.K_e[0, 0], d.D_e[0, 0]
    w = np.array([0.3, 2.0, 17.0, 900.0, 4e4])
    Y = admittance(closed_loop_model(d))
    np.testing.assert_allclose(Y(1j * w), y31(1j * w, J_e, K_e, D_e), rtol=1e-8)
    np.testing.assert_allclose(admittance_1dof(M, J_e, K_e, D_e)(1j * w), y31(1j * w, J_e, K_e, D_e), rtol=1e-10)
    Y44 = admittance(closed_loop_model(d, K_phi=K_PHI, D_phi=D_PHI))
    ref = np.array([y_with_44(1j * x, J_e, K_e, D_e, K_PHI, D_PHI) for x in w])
    np.testing.assert_allclose(Y44(1j * w), ref, rtol=1e-8)
    np.testing.assert_allclose(admittance_1dof(M, J_e, K_e, D_e, K_PHI, D_PHI)(1j * w), ref, rtol=1e-9)


def test_n_dof_admittance_is_the_inverse_impedance():
    """n DoF: Y(s) = s [M s² + a − a (J_e s² + a)⁻¹ a]⁻¹ with a = D_e s + K_e (from (28)–(29))."""
    rng = np.random.default_rng(3)
    n = 3
    A = rng.normal(size=(n, n))
    Mn = A @ A.T + n * np.eye(n)
    Kn = np.diag([2e3, 1e3, 5e2])
    d = gains_from_shaped(Mn, np.diag([0.5, 0.4, 0.2]), Kn, 0.01 * Kn, np.diag([0.1, 0.1, 0.05]), 2 * Kn)
    Y = admittance(closed_loop_model(d))
    for w in (0.5, 7.0, 300.0):
        s = 1j * w
        a = d.D_e * s + d.K_e
        Z = d.M * s**2 + a - a @ np.linalg.solve(d.J_e * s**2 + a, a)
        np.testing.assert_allclose(np.asarray(Y(s)), s * np.linalg.inv(Z), rtol=1e-8, atol=1e-14)


def test_desired_admittance_naming():
    """(4) as printed: s/(3 s² + 10 s + 100); here written with D_d = 10 (damping), K_d = 100 (stiffness)."""
    Md, Kd_printed, Dd_printed = DESIRED_PRINTED
    Yd = desired_admittance(Md, D_d=Kd_printed, K_d=Dd_printed)
    p, z = poles_zeros(Yd)
    np.testing.assert_allclose(np.sort_complex(p), np.sort_complex(np.roots([Md, Kd_printed, Dd_printed])), rtol=1e-12)
    np.testing.assert_allclose(z, [0.0], atol=1e-12)
    with pytest.raises(ValueError, match="M_d > 0"):
        desired_admittance(0.0, 10.0, 100.0)


def test_closed_loop_approaches_the_printed_desired_admittance_not_the_swapped_one():
    """Why the naming is resolved as it is: as J_e → 0 the closed loop with (44) tends to
    s/(M s² + D_φ s + K_φ) = s/(3 s² + 10 s + 100), the printed (4); the other reading of §IV-A
    (stiffness 10, damping 100) stays far away."""
    w = np.logspace(-1, 2, 200)
    best = one_dof_model(M, J, K, D, 0.9, 4.0, K_phi=K_PHI, D_phi=D_PHI)[1]
    printed = desired_admittance(3.0, 10.0, 100.0)
    swapped = desired_admittance(3.0, 100.0, 10.0)
    assert admittance_error(best, printed, w) < 0.05
    assert admittance_error(best, swapped, w) > 1.0
    tiny = gains_from_shaped(M, J, K, D, 1e-4, K)  # J_e = 1e-4 kg, K_e = K
    assert admittance_error(closed_loop_model(tiny, K_phi=K_PHI, D_phi=D_PHI), printed, w) < 1e-3


# ------------------------------------------------------------------ positive realness
@pytest.mark.parametrize("outer", [False, True], ids=["tau_u=0 (31)", "with (44)"])
@pytest.mark.parametrize("K_F, passive", [(J / M - EPS, True), (J / M + EPS, False), (-1 + EPS, True), (-1 - EPS, False)])
def test_passive_just_inside_the_KF_bound_and_not_just_outside(outer, K_F, passive):
    """§IV-A / Remark 2: with K_G = 0 the closed loop is passive iff −1 < K_F < J/M."""
    kw = {"K_phi": K_PHI, "D_phi": D_PHI} if outer else {}
    d, model = one_dof_model(M, J, K, D, K_F, 0.0, **kw)
    check = positive_real(model)
    assert check.passive is passive
    assert check.agree
    assert (passivity_margin(d) > 0) is passive


@pytest.mark.parametrize("K_G", [1.0, 4.0])
def test_region_boundary_with_K_G(K_G):
    """With K_G ≠ 0 the lower bound moves to K_F = −1 − K_G (J_e of (25) changes sign)."""
    for K_F, passive in ((-1 - K_G + EPS, True), (-1 - K_G - EPS, False), (J / M - EPS, True), (J / M + EPS, False)):
        _, model = one_dof_model(M, J, K, D, K_F, K_G, K_phi=K_PHI, D_phi=D_PHI)
        assert positive_real(model, kyp=False).passive is passive, (K_F, K_G)
        assert bool(passivity_region(M, J).contains(K_F, K_G)) is passive


def test_pole_at_zero_residue_is_the_inverse_total_mass():
    """(31) has a pole at s = 0 with residue K_e/(K_e (J_e + M)) = 1/(J_e + M)."""
    for K_F, K_G in ((0.0, 0.0), (0.9, 4.0), (-0.9, 0.0)):
        d, model = one_dof_model(M, J, K, D, K_F, K_G)
        ft = frequency_test(model)
        np.testing.assert_allclose(ft.axis_poles, [0.0], atol=1e-9)
        assert ft.residue_min_eig == pytest.approx(1.0 / (d.J_e[0, 0] + M), rel=1e-6)
    # K_F + K_G < −1 with K_F < J/M: J_e < −M, the residue is negative
    d, model = one_dof_model(M, J, K, D, -1.0 - EPS, 0.0)
    ft = frequency_test(model)
    assert ft.residue_min_eig == pytest.approx(1.0 / (d.J_e[0, 0] + M), rel=1e-4)
    assert ft.residue_min_eig < 0 and not ft.passive and not ft.residues_ok


def test_lossless_joint_poles_and_zeros_on_the_imaginary_axis():
    """D = 0 (§IV-B): (31) becomes (J_e s² + K_e)/(s [J_e M s² + K_e (J_e + M)]): a Foster function."""
    for K_F, passive in ((0.5, True), (-0.5, True), (1.0 + EPS, False)):
        d, model = one_dof_model(M, J, K, 0.0, K_F, 0.0)
        J_e, K_e = d.J_e[0, 0], d.K_e[0, 0]
        check = positive_real(model)
        w_pole = math.sqrt(K_e * (J_e + M) / (J_e * M))
        np.testing.assert_allclose(check.frequency.axis_poles, [0.0, w_pole], rtol=1e-7, atol=1e-7)
        assert check.passive is passive and check.agree
        _, z = poles_zeros(model)
        np.testing.assert_allclose(np.sort(np.abs(z.imag)), [math.sqrt(K_e / J_e)] * 2, rtol=1e-6)
        np.testing.assert_allclose(z.real, 0.0, atol=1e-6 * math.sqrt(abs(K_e / J_e)))


@pytest.mark.parametrize("num, den, passive", [
    ([1.0], [1.0, 1.0], True),                       # 1/(s + 1)
    ([1.0], [1.0, 0.0], True),                       # 1/s
    ([-1.0], [1.0, 0.0], False),                     # −1/s: negative residue at 0
    ([1.0, 0.0], [1.0, 0.0, 1.0], True),             # s/(s² + 1): lossless
    ([1.0], [1.0, 0.0, 0.0], False),                 # 1/s²: double pole at 0
    ([1.0, -1.0], [1.0, 2.0, 1.0], False),           # (s − 1)/(s + 1)²: RHP zero
    ([1.0, 0.0, 1.0], [1.0, 0.0, 4.0, 0.0], True),   # (s² + 1)/(s (s² + 4)): poles and zeros interlace
    ([1.0, 0.0, 4.0], [1.0, 0.0, 1.0, 0.0], False),  # (s² + 4)/(s (s² + 1)): residue −3/2 at j
    ([1.0, 2.0], [1.0, -1.0], False),                # (s + 2)/(s − 1): RHP pole
    ([1.0, 0.1, 1.0], [1.0, 1.0, 1.0], True),        # (s² + 0.1 s + 1)/(s² + s + 1): min Re ≥ 0
    ([1.0, 0.0, 1.0], [1.0, 1.0, 1.0], True),        # zeros on the axis at ±j, Re ≥ 0
    ([1.0, -0.5, 1.0], [1.0, 1.0, 1.0], False),      # RHP zeros
])
def test_textbook_positive_real_functions(num, den, passive):
    check = positive_real(control.tf(num, den))
    assert check.frequency.passive is passive
    assert check.kyp.passive is passive


def test_mimo_positive_realness():
    s = control.tf("s")
    g = 1 / (s + 1)
    good = control.ss(control.append(control.ss(g), control.ss(1 / (s + 2))))
    assert positive_real(good).passive
    # G + Gᴴ = 2 Re g [[1, c], [c̄, 1]]-type with an off-diagonal 2g: indefinite
    bad = control.ss(control.tf([[[1.0], [2.0]], [[0.0], [1.0]]], [[[1.0, 1.0], [1.0, 1.0]], [[1.0], [1.0, 1.0]]]))
    check = positive_real(bad)
    assert not check.passive and check.agree


def test_frequency_test_and_kyp_agree_on_random_designs():
    """n = 3 closed loops (with and without (44)), some with K_e scaled below zero by K_F > J/M."""
    rng = np.random.default_rng(11)
    n = 3
    verdicts = []
    for trial in range(6):
        A = rng.normal(size=(n, n))
        Mn = A @ A.T + n * np.eye(n)
        Kn = np.diag(rng.uniform(500, 2000, n))
        Jn = np.diag(rng.uniform(0.3, 1.0, n))
        scale = (0.5, 1.5)[trial % 2]                       # K_F = scale · J M⁻¹ ⇒ K_e = (1 − scale) K ...
        K_F = scale * Jn @ np.linalg.inv(Mn)
        d = shaped_from_gains(Mn, Jn, Kn, 0.01 * Kn, K_F, np.eye(n))
        kw = {"K_phi": 100 * np.eye(n), "D_phi": 10 * np.eye(n)} if trial % 3 else {}
        check = positive_real(closed_loop_model(d, **kw))
        assert check.agree, (trial, check.claims)
        verdicts.append(check.passive)
        if d.admissible:
            assert check.passive
    assert any(verdicts) and not all(verdicts)


def test_kyp_certificate_is_rechecked():
    _, model = one_dof_model(M, J, K, D, 0.9, 4.0, K_phi=K_PHI, D_phi=D_PHI)
    kt = kyp_test(model)
    assert kt.passive and kt.status in ("optimal", "optimal_inaccurate")
    assert kt.max_eig <= 1e-7 and kt.min_eig_P >= -1e-7
    assert np.allclose(kt.P, kt.P.T)
    kt_cvx = kyp_test(model, solver="CVXOPT")
    assert kt_cvx.passive


def test_ph_storage_is_a_kyp_certificate():
    """For the pH closed loop, P = 𝒬 (the Hessian of H) satisfies the KYP conditions exactly:
    Aᵀ𝒬 + 𝒬A = −2𝒬ℛ𝒬 ⪯ 0 and 𝒬B = Cᵀ (Proposition 1 (ii))."""
    _, model = one_dof_model(M, J, K, D, 0.9, 4.0, K_phi=K_PHI, D_phi=D_PHI)
    Q, A, B, C = model.hessian, model.A, model.B, model.C
    L = A.T @ Q + Q @ A
    np.testing.assert_allclose(L, -2 * Q @ model.dissipation @ Q, atol=1e-9 * np.abs(L).max())
    assert np.linalg.eigvalsh(0.5 * (L + L.T))[-1] <= 1e-9 * np.abs(L).max()
    np.testing.assert_allclose(Q @ B, C.T, atol=1e-15)


def test_admittance_bad_input():
    with pytest.raises(DimensionError, match="square"):
        admittance(control.ss(np.eye(2), np.ones((2, 1)), np.ones((2, 2)), np.zeros((2, 1))))
    with pytest.raises(TypeError, match="StateSpace"):
        positive_real("not a system")
    with pytest.raises(ValueError, match="M and J must be positive"):
        passivity_region(-3.0, 3.0)


# ------------------------------------------------------------------ margin and region
@pytest.mark.parametrize("K_F, K_G", GAINS + [(1.2, 0.0), (-1.5, 0.0), (0.0, -3.0)])
def test_margin_one_dof_closed_form(K_F, K_G):
    """min(1 − K_F M/J, 1 + K_F + K_G) from (25)–(26)."""
    d = shaped_from_gains(M, J, K, D, K_F, K_G)
    assert passivity_margin(d) == pytest.approx(min(1 - K_F * M / J, 1 + K_F + K_G), rel=1e-10, abs=1e-12)
    assert passivity_region(M, J).margin(K_F, K_G) == pytest.approx(passivity_margin(d), rel=1e-10, abs=1e-12)


def test_passivity_map_matches_the_region():
    """The numerical verdict on a grid equals the region K_F < J/M, K_F + K_G > −1 (§IV-A)."""
    K_F = np.array([-2.55, -1.45, -0.9, 0.0, 0.9, 1.05, 1.6])
    K_G = np.array([-0.5, 0.0, 1.0, 4.0])
    grid = passivity_map(M, J, K, D, K_F, K_G, K_phi=K_PHI, D_phi=D_PHI)
    FF, GG = np.meshgrid(K_F, K_G)
    np.testing.assert_array_equal(grid, passivity_region(M, J).contains(FF, GG))


# ------------------------------------------------------------------ Figs 4–7
def _error_table():
    # a band of two decades either side of the desired natural frequency √(100/3) ≈ 5.8 rad/s
    w = np.logspace(np.log10(np.sqrt(100 / 3)) - 2, np.log10(np.sqrt(100 / 3)) + 2, 400)
    Yd = desired_admittance(3.0, 10.0, 100.0)
    return {(kf, kg): admittance_error(one_dof_model(M, J, K, D, kf, kg, K_phi=K_PHI, D_phi=D_PHI)[1], Yd, w)
            for kf, kg in GAINS}


def test_figs_4_to_6_closer_to_desired_as_KF_and_KG_grow():
    """§IV-A: the closed loop approximates (4) better as K_F → J/M and as K_G increases."""
    err = _error_table()
    for kg in (0.0, 1.0, 4.0):
        assert err[(-0.9, kg)] > err[(0.0, kg)] > err[(0.9, kg)]
    for kf in (-0.9, 0.0, 0.9):
        assert err[(kf, 0.0)] > err[(kf, 1.0)] > err[(kf, 4.0)]


def test_fig7_poles_approach_desired_and_extra_pair_cancels():
    """Fig. 7: the slow closed-loop poles approach those of (4), the extra pole-zero pair nearly cancels."""
    p_d, _ = poles_zeros(desired_admittance(3.0, 10.0, 100.0))
    dist, gap = {}, {}
    for kf, kg in GAINS:
        p, z = poles_zeros(one_dof_model(M, J, K, D, kf, kg, K_phi=K_PHI, D_phi=D_PHI)[1])
        slow = p[np.argsort(np.abs(p))[:2]]
        dist[(kf, kg)] = max(np.min(np.abs(slow - x)) for x in p_d)
        fast_p = p[np.argsort(np.abs(p))[2:]]
        fast_z = z[np.abs(z) > 1e-6]
        gap[(kf, kg)] = np.min(np.abs(fast_p[fast_p.imag > 0][0] - fast_z)) / np.abs(fast_p).max()
    for kg in (0.0, 1.0, 4.0):
        assert dist[(-0.9, kg)] > dist[(0.0, kg)] > dist[(0.9, kg)]
        assert gap[(-0.9, kg)] > gap[(0.0, kg)] > gap[(0.9, kg)]
    for kf in (-0.9, 0.0, 0.9):
        assert dist[(kf, 0.0)] > dist[(kf, 1.0)] > dist[(kf, 4.0)]
        assert gap[(kf, 0.0)] > gap[(kf, 1.0)] > gap[(kf, 4.0)]
    assert dist[(0.9, 4.0)] < 0.1 and gap[(0.9, 4.0)] < 0.01
