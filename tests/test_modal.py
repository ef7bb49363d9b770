"""Modal analysis and parameter studies (Saldarriaga et al. §4–§6): the §5.2 table from the Appendix
matrices, closed-form single modes, exact pairing of overdamped roots, ZP modes, mode tracking, flags."""

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from impedance_synth.design.mapping import cartesian_to_joint
from impedance_synth.design.modal import (
    cartesian_element_study,
    modal_analysis,
    mode_of_pair,
    study_modes,
)
from impedance_synth.core.errors import DimensionError
from impedance_synth.opspace.plant import state_matrix
from saldarriaga_reference import C_C, J_PAPER, K_C, M_PAPER


#: §5.2 (diagonal C_C) and §6 (C_C(3,5) = 55): the underdamped pairs (ζ, ω_n in rad/s) as printed,
#: with the number of decimals printed; the other two non-zero modes are printed "1+" (overdamped).
TABLE_5_2 = [(0.089, 3, 49.1, 1), (0.20, 2, 15.0, 1), (0.26, 2, 31.8, 1), (0.68, 2, 179, 0)]
TABLE_6 = [(0.1037, 4, 51.6, 1), (0.20, 2, 15.1, 1), (0.26, 2, 31.8, 1), (0.68, 2, 179, 0)]


def table_modes(c35=0.0):
    CC = C_C.copy()
    CC[2, 4] = c35
    imp = cartesian_to_joint(J_PAPER, K_C, CC)
    return modal_analysis(M_PAPER, imp.K_q, imp.C_q)


def match_printed(an, table):
    """Printed (ζ, ω_n) of each underdamped pair → the computed mode nearest in ω_n."""
    under = [m for m in an.modes if m.kind == "underdamped"]
    assert len(under) == len(table)
    cost = np.array([[abs(np.log(m.omega_n / w)) for m in under] for _, _, w, _ in table])
    r, c = linear_sum_assignment(cost)
    return [under[j] for j in c[np.argsort(r)]]


def within_last_digit(value, printed, decimals):
    """True if ``value`` rounds or truncates to ``printed``: |value - printed| < one unit of the last digit."""
    return abs(value - printed) < 10.0 ** (-decimals)


def test_saldarriaga_table_5_2_from_the_appendix_matrices():
    """§5.2: ζ = (0.089, 0.20, 0.26, 1+, 1+, 0.68), ω_n = (49.1, 15.0, 31.8, –, –, 179) rad/s, one ZP mode."""
    an = table_modes()
    assert [m.kind for m in an.modes].count("overdamped") == 2          # the two "1+" entries
    assert all(m.zeta >= 1 for m in an.modes if m.kind == "overdamped")
    assert an.n_zero == 1 and np.all(an.modes[-1].eigenvalues == 0)    # one redundant DoF
    for (z, dz, w, dw), m in zip(TABLE_5_2, match_printed(an, TABLE_5_2)):
        assert within_last_digit(m.omega_n, w, dw), (m.omega_n, w)
        if z == 0.089:
            # The printed matrices give 0.0910 for this mode, not 0.089 (2.3 % off, beyond rounding:
            # ±0.5e-4 on every printed entry moves it by < 1e-4); the same matrices reproduce the
            # §6 value 0.1037 for C_C(3,5) = 55 to all four digits (next test).
            assert abs(m.zeta - z) < 0.0025
            assert m.zeta == pytest.approx(0.0910, abs=5e-5)
        else:
            assert within_last_digit(m.zeta, z, dz), (m.zeta, z)


def test_saldarriaga_table_6_with_off_diagonal_damping():
    """§6: C_C(3,5) = 55 gives ζ = (0.1037, 0.20, 0.26, 1+, 1+, 0.68), ω_n = (51.6, 15.1, 31.8, –, –, 179)."""
    an = table_modes(55.0)
    assert [m.kind for m in an.modes].count("overdamped") == 2 and an.n_zero == 1
    for (z, dz, w, dw), m in zip(TABLE_6, match_printed(an, TABLE_6)):
        assert within_last_digit(m.zeta, z, dz), (m.zeta, z)
        assert within_last_digit(m.omega_n, w, dw), (m.omega_n, w)


def test_modes_are_the_eigenvalues_of_the_full_state_matrix():
    """The deflated, paired modes hold exactly numpy's eigenvalues of A (23) (ZP ones to √ε)."""
    for c35 in (0.0, 55.0):
        an = table_modes(c35)
        lam_ref = np.linalg.eigvals(an.A)
        cost = np.abs(an.eigenvalues[:, None] - lam_ref[None, :])
        r, c = linear_sum_assignment(cost)
        nz = np.abs(lam_ref[c]) > 1e-3
        assert np.max(cost[r, c][nz]) < 1e-9 * np.max(np.abs(lam_ref))
        assert np.max(cost[r, c][~nz]) < 1e-5


@pytest.mark.parametrize("m, c, k", [(2.0, 1.0, 50.0), (0.5, 20.0, 8.0), (1.0, 4.0, 4.0), (3.0, 0.0, 12.0)])
def test_single_mode_closed_form(m, c, k):
    """m q̈ + c q̇ + k q = 0: ω_n = √(k/m), ζ = c / (2√(km)), kind by ζ < 1 or ≥ 1."""
    an = modal_analysis([[m]], [[k]], [[c]])
    mode = an.modes[0]
    assert mode.omega_n == pytest.approx(np.sqrt(k / m), rel=1e-12)
    assert mode.zeta == pytest.approx(c / (2 * np.sqrt(k * m)), rel=1e-12, abs=1e-15)
    assert mode.kind == ("overdamped" if c / (2 * np.sqrt(k * m)) >= 1 else "underdamped")
    assert not mode.unstable and an.stable          # c = 0 is marginal (Re λ = 0), not unstable
    np.testing.assert_allclose(np.sort_complex(mode.eigenvalues),
                               np.sort_complex(np.roots([m, c, k]).astype(complex)), rtol=1e-7)


def test_mode_of_pair():
    assert mode_of_pair(-1 + 2j, -1 - 2j)[0] == "underdamped"
    kind, zeta, w = mode_of_pair(-1.0, -4.0)
    assert kind == "overdamped" and w == pytest.approx(2.0) and zeta == pytest.approx(1.25)
    kind, zeta, w = mode_of_pair(1.0, -4.0)                      # a saddle
    assert kind == "overdamped" and np.isnan(zeta) and w == pytest.approx(2.0)
    kind, zeta, _ = mode_of_pair(0.5 + 1j, 0.5 - 1j)               # unstable: ζ < 0
    assert kind == "underdamped" and zeta < 0
    assert mode_of_pair(0.0, -3.0, zero_tol=1e-9)[0] == "zero"


@pytest.mark.parametrize("seed", range(6))
def test_overdamped_roots_paired_by_their_mode(seed):
    """Decoupled modes with interleaved real roots, hidden by a random congruence T: the pairing
    recovers each mode's roots (a sorted pairing would not)."""
    rng = np.random.default_rng(seed)
    n = 6
    w = rng.uniform(1, 30, n)
    zeta = rng.uniform(1.2, 6, n)                    # all overdamped: 2n real roots
    zeta[: n // 3] = rng.uniform(0.1, 0.9, n // 3)   # and some underdamped
    T = rng.normal(size=(n, n)) + 3 * np.eye(n)
    M = T.T @ T
    K = T.T @ np.diag(w**2) @ T
    C = T.T @ np.diag(2 * zeta * w) @ T
    an = modal_analysis(M, K, C)
    got = sorted((m.omega_n, m.zeta) for m in an.modes)
    np.testing.assert_allclose(np.array(got), np.array(sorted(zip(w, zeta))), rtol=1e-8)
    assert an.pairing in ("conjugate", "continuation")


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("zeta", [1.0, 1.5, 3.0])
def test_equal_modes_are_paired_by_their_mode(seed, zeta):
    """Repeated classically damped modes (ω, ζ) = (10, ζ) three times beside (5, ζ) and (20, ζ),
    hidden by a random congruence T: each copy is the roots ω(−ζ ± √(ζ² − 1)) of one mode.  The
    copies of λ₊ (and of λ₋) are equal, so their order in the solver's output is rounding; pairing
    them by that order gave modes (λ₊, λ₊), (λ₋, λ₋) of ζ = 1."""
    rng = np.random.default_rng(seed)
    w = np.array([20.0, 10.0, 10.0, 10.0, 5.0])
    T = rng.normal(size=(5, 5)) + 3 * np.eye(5)
    M, K, C = T.T @ T, T.T @ np.diag(w**2) @ T, T.T @ np.diag(2 * zeta * w) @ T
    an = modal_analysis(M, K, C)
    np.testing.assert_allclose([m.omega_n for m in an.modes], np.sort(w), rtol=1e-6)
    np.testing.assert_allclose([m.zeta for m in an.modes], zeta, rtol=1e-6)


def c8_on_the_appendix_inertia():
    """C8's stiffness on the printed Panda inertia M(q0) (Saldarriaga et al., Appendix):
    K = φ⁻¹ Σ_K φ⁻ᵀ with Σ_K = 1000 diag(2.5, 2.5, 2.5, 2.5, 3.6, 2.5, 10) (Coleman et al. §3.1,
    φ the upper Cholesky factor of M⁻¹), and the naive D = 2K^½ (eq. 19, ξ = 1), which does not
    diagonalise with M: most roots are real and their split into modes is the continuation's."""
    phi = np.linalg.cholesky(np.linalg.inv(M_PAPER)).T
    phi_inv = np.linalg.inv(phi)
    K = phi_inv @ np.diag([2500.0, 2500, 2500, 2500, 3600, 2500, 10000]) @ phi_inv.T
    lam, V = np.linalg.eigh(K)
    return M_PAPER, K, 2 * V @ np.diag(np.sqrt(lam)) @ V.T


def test_pairing_of_a_repeated_undamped_frequency_is_not_rounding():
    """The continuation starts at C = 0, where Σ_K's 2500 is a fivefold ±50i whose copies only the
    damping separates: labels given to them there are rounding.  Inputs moved by 1e-15 (relative),
    twenty times, give the same modes, and the modes hold the naive loop's eigenvalues."""
    M, K, C = c8_on_the_appendix_inertia()
    ref = modal_analysis(M, K, C)
    assert ref.pairing == "continuation" and sum(m.kind == "overdamped" for m in ref.modes) >= 4
    lam = np.linalg.eigvals(state_matrix(M, K, C))
    cost = np.abs(ref.eigenvalues[:, None] - lam[None, :])
    r, c = linear_sum_assignment(cost)
    assert np.max(cost[r, c]) <= 1e-9 * np.max(np.abs(lam))
    rng = np.random.default_rng(0)
    for _ in range(20):
        Mp = M * (1 + 1e-15 * rng.standard_normal(M.shape))
        Kp = K * (1 + 1e-15 * rng.standard_normal(K.shape))
        an = modal_analysis(0.5 * (Mp + Mp.T), 0.5 * (Kp + Kp.T), C)
        np.testing.assert_allclose(an.omega_n, ref.omega_n, rtol=1e-9)
        np.testing.assert_allclose(an.zeta, ref.zeta, rtol=1e-9)
        assert an.kinds == ref.kinds and an.pairing == ref.pairing


def test_zero_modes_of_a_redundant_arm_are_set_apart():
    """Random 6×7 J and SPD K_C, C_C: one ZP mode along null(J), exact zeros, shape ∝ the null vector."""
    rng = np.random.default_rng(3)
    J = rng.normal(size=(6, 7))
    A, B = rng.normal(size=(6, 6)), rng.normal(size=(6, 6))
    imp = cartesian_to_joint(J, A @ A.T + np.eye(6), B @ B.T + np.eye(6))
    Mh = rng.normal(size=(7, 7))
    an = modal_analysis(Mh @ Mh.T + np.eye(7), imp.K_q, imp.C_q)
    assert an.n_zero == 1 and an.modes[-1].kind == "zero"
    v = np.linalg.svd(J)[2][-1]
    x = an.modes[-1].shape
    assert abs(abs(np.vdot(v, x)) / np.linalg.norm(x) - 1) < 1e-10
    assert len(an.nonzero()) == 6


def test_tracking_follows_a_mode_through_a_frequency_crossing():
    """ω_1 = √v crosses ω_2 = 2 at v = 4: the tracked mode 1 keeps its shape e_1 (sorting would swap)."""
    values = np.linspace(1.0, 9.0, 37)                     # 4 is not among them
    st = study_modes(values, lambda v: (np.eye(2), np.diag([v, 4.0]), np.diag([0.2, 0.2])), label="k_1")
    first = int(np.argmax([abs(m.shape[0]) for m in st.analyses[0].modes]))
    np.testing.assert_allclose(st.omega_n[first], np.sqrt(values), rtol=1e-12)
    np.testing.assert_allclose(st.omega_n[1 - first], 2.0, rtol=1e-12)
    np.testing.assert_allclose(st.zeta[first], 0.2 / (2 * np.sqrt(values)), rtol=1e-10)
    assert st.flags == []


def test_study_flags_a_crossing_into_the_right_half_plane():
    """Damping c_1 = v from 0.45 to -0.55: mode 1 becomes unstable between 0.05 and -0.05."""
    values = np.linspace(0.45, -0.55, 11)
    st = study_modes(values, lambda v: (np.eye(2), np.diag([1.0, 9.0]), np.diag([v, 1.0])), label="c_1")
    assert list(st.stable) == [v > 0 for v in values]
    assert "c_1 between 0.05 and -0.05: a mode crosses into the right half plane" in st.flags
    assert any(f.startswith("c_1 between 0.05 and -0.05: mode") for f in st.flags)


def test_figure_7_study_of_C_C_3_5():
    """Fig. 7 / §6: ζ of the ≈49 rad/s mode grows with C_C(3,5), 0.0910 → 0.1037 at 55; C_C loses
    positive definiteness (yᵀC_C y > 0) past |C_C(3,5)| = 2√(40·22) ≈ 59.33."""
    values = np.arange(0.0, 81.0)
    st = cartesian_element_study(M_PAPER, J_PAPER, K_C, C_C, [(2, 4)], values)
    i = int(np.nanargmin(np.abs(st.omega_n[:, 0] - 49.1)))
    assert np.all(np.diff(st.zeta[i]) > 0)
    assert st.zeta[i][55] == pytest.approx(0.1037, abs=5e-5)
    assert st.omega_n[i][55] == pytest.approx(51.6, abs=0.05)
    np.testing.assert_array_equal(st.positive_definite, values < 2 * np.sqrt(40 * 22))
    assert any("between 59 and 60" in f and "positive definiteness" in f for f in st.flags)
    assert st.stable.all()
    # each tracked mode is the same as an untracked analysis at that value, up to order
    for k in (0, 40, 80):
        ref = sorted(m.omega_n for m in table_modes(values[k]).modes)
        np.testing.assert_allclose(sorted(st.omega_n[:, k]), ref, rtol=1e-12)


def test_state_matrix_and_bad_input():
    A = state_matrix(np.diag([2.0, 4.0]), np.diag([8.0, 4.0]), np.diag([2.0, 2.0]))
    np.testing.assert_allclose(A, [[0, 0, 1, 0], [0, 0, 0, 1], [-4, 0, -1, 0], [0, -1, 0, -0.5]])
    with pytest.raises(ValueError, match="^M must be positive definite"):
        modal_analysis(-np.eye(2), np.eye(2), np.eye(2))
    with pytest.raises(DimensionError, match=r"Incompatible dimensions of K: expected \(2, 2\)"):
        modal_analysis(np.eye(2), np.eye(3), np.eye(2))
    with pytest.raises(DimensionError, match=r"Incompatible dimensions of C"):
        modal_analysis(np.eye(2), np.eye(2), np.eye(3))
    with pytest.raises(DimensionError, match="not an element of the 6×6 matrix C_C"):
        cartesian_element_study(M_PAPER, J_PAPER, K_C, C_C, [(2, 6)], [0.0])
    with pytest.raises(ValueError, match="matrix must be 'C_C' or 'K_C'"):
        cartesian_element_study(M_PAPER, J_PAPER, K_C, C_C, [(2, 4)], [0.0], matrix="M")
    with pytest.raises(DimensionError, match=r"Incompatible dimensions of J"):
        cartesian_element_study(M_PAPER, J_PAPER.T, K_C, C_C, [(2, 4)], [0.0])


def test_study_plot_draws_one_line_per_mode_and_shades_the_flags():
    """Fig. 7 study: six NZP modes drawn (the ZP mode only on request), ζ_i(v) as computed; the values past
    2√(40·22) ≈ 59.33, where C_C is not positive definite, shaded from halfway between 59 and 60."""
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from impedance_synth.plotting.modal import plot_study

    values = np.arange(0.0, 81.0)
    st = cartesian_element_study(M_PAPER, J_PAPER, K_C, C_C, [(2, 4)], values)
    ax_z, ax_w = plot_study(st)
    nzp = [i for i in range(st.n_modes) if not all(k == "zero" for k in st.kinds[i])]
    assert len(nzp) == 6
    assert len(ax_z.get_lines()) == 6 and len(ax_w.get_lines()) == 6
    for line, i in zip(ax_z.get_lines(), nzp):
        np.testing.assert_array_equal(line.get_xdata(), values)
        np.testing.assert_array_equal(line.get_ydata(), st.zeta[i])
    spans = [p for p in ax_z.patches if p.get_label() == "not positive definite"]
    assert len(spans) == 1
    span = spans[0]
    assert (span.get_x(), span.get_x() + span.get_width()) == pytest.approx((59.5, 80.5))
    ax_z, _ = plot_study(st, include_zero=True)
    assert len(ax_z.get_lines()) == 7
    # a crossing into the right half plane: shaded, and the unstable points of mode 1 marked
    values = np.linspace(0.45, -0.55, 11)
    st = study_modes(values, lambda v: (np.eye(2), np.diag([1.0, 9.0]), np.diag([v, 1.0])), label="c_1")
    ax_z, ax_w = plot_study(st)
    assert len(ax_z.get_lines()) == 2 and ax_w.get_xlabel() == "c_1"
    assert [p.get_label() for p in ax_z.patches] == ["right half plane"]
    marked = ax_z.collections[0].get_offsets()
    np.testing.assert_allclose(np.sort(marked[:, 0]), np.sort(values[values < 0]))
    plt.close("all")
