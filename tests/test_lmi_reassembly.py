"""The analysis layer's LMI (Larby & Forni eq. (8)) against the synthesis code's assembly.

``impedance_synth.analysis.lmi`` re-assembles ``M̄(P_i, γ, Q, L)`` and the smallest certified γ
from the paper; ``impedance_synth.design.hinf`` has its own assembly for the solver.  Both are
compared here, to round-off, on random plants and on the two-link problem of §V-A, in
continuous time and with a zero-order-hold controller.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov

from impedance_synth.analysis import lmi as analysis_lmi
from impedance_synth.core.errors import DimensionError
from impedance_synth.design import hinf as design_lmi
from impedance_synth.design.hinf import GainLimits, synthesize
from two_link_reference import plant_from, two_link_plants

#: Entries of the two assemblies, relative to the largest entry of the matrix.
MATRIX_RTOL = 1e-13
#: The two Schur-complement γ's (a Cholesky factor and a spectral norm apart).
GAMMA_RTOL = 1e-9
#: Sample time of the sampled-data comparison, s (1 kHz).
H = 1e-3


def _random_plant(rng, n: int, m: int, p: int):
    R, _ = np.linalg.qr(rng.standard_normal((n, n)))
    Lam = R @ np.diag(rng.uniform(0.5, 5.0, n)) @ R.T
    T = rng.standard_normal((m, n))
    return plant_from(Lam, T, np.diag(rng.uniform(0.5, 2.0, m)), np.diag(rng.uniform(0.01, 0.2, m)), f"random {n}")


def _random_certificate(rng, P):
    """Positive gains K and ``Q ≻ 0`` with ``(A − B1 K) Q + Q (A − B1 K)ᵀ = −I``, ``L = K Q``:
    the top-left block of eq. (8) is then −I, so every such (Q, L) certifies some finite γ."""
    n = P.n
    K = np.hstack([np.diag(rng.uniform(50.0, 500.0, n)), np.diag(rng.uniform(5.0, 50.0, n))])
    Q = solve_continuous_lyapunov(P.A - P.B1 @ K, -np.eye(2 * n))
    return 0.5 * (Q + Q.T), K @ Q


def _cases():
    rng = np.random.default_rng(2024)
    cases = []
    for n, m in ((2, 2), (3, 2), (4, 4), (7, 6)):
        P = _random_plant(rng, n, m, 2 * m)
        Q, L = _random_certificate(rng, P)
        cases.append((P, Q, L))
    return cases


CASES = _cases()


def _assert_same_matrix(a, b):
    assert a.shape == b.shape
    np.testing.assert_allclose(a, b, rtol=0, atol=MATRIX_RTOL * float(np.max(np.abs(b))))


@pytest.mark.parametrize("sample_time", [None, H])
@pytest.mark.parametrize("case", range(len(CASES)))
def test_random_plants_assemble_the_same_lmi(case, sample_time):
    P, Q, L = CASES[case]
    for gamma in (0.05, 1.0, 30.0):
        _assert_same_matrix(analysis_lmi.lmi_matrix(P, gamma, Q, L, sample_time=sample_time),
                            design_lmi.lmi_matrix(P, gamma, Q, L, sample_time=sample_time))
    ga = analysis_lmi.lmi_gamma(P, Q, L, sample_time=sample_time)
    gd = design_lmi.lmi_gamma(P, Q, L, sample_time=sample_time)
    if sample_time is None:
        assert math.isfinite(ga)
    assert ga == pytest.approx(gd, rel=GAMMA_RTOL) or (math.isinf(ga) and math.isinf(gd))


@pytest.mark.parametrize("sample_time", [None, H])
def test_two_link_design_assembles_the_same_lmi(sample_time):
    plants = two_link_plants()
    d = synthesize(plants, 0.1, sample_time=sample_time)
    for P in plants:
        Ma = analysis_lmi.lmi_matrix(P, d.gamma, d.Q, d.L, sample_time=sample_time)
        _assert_same_matrix(Ma, design_lmi.lmi_matrix(P, d.gamma, d.Q, d.L, sample_time=sample_time))
        assert np.linalg.eigvalsh(0.5 * (Ma + Ma.T))[-1] < 0.0  # the certificate holds
        ga = analysis_lmi.lmi_gamma(P, d.Q, d.L, sample_time=sample_time)
        assert math.isfinite(ga) and ga < d.gamma
        assert ga == pytest.approx(design_lmi.lmi_gamma(P, d.Q, d.L, sample_time=sample_time), rel=GAMMA_RTOL)
    np.testing.assert_allclose(analysis_lmi.gain_matrix(d.Q, d.L), d.K, rtol=1e-9, atol=1e-9 * np.max(np.abs(d.K)))


def test_lmi_gamma_is_the_boundary_of_the_lmi():
    """Just above the smallest certified γ, M̄ ≺ 0; just below, not (Schur complement)."""
    P, Q, L = CASES[1]
    g = analysis_lmi.lmi_gamma(P, Q, L)
    assert math.isfinite(g)
    for factor, negative in ((1.0 + 1e-6, True), (1.0 - 1e-6, False)):
        M = analysis_lmi.lmi_matrix(P, g * factor, Q, L)
        assert bool(np.linalg.eigvalsh(0.5 * (M + M.T))[-1] < 0.0) is negative


def test_uncertified_q_l_give_an_infinite_gamma():
    P, Q, L = CASES[0]
    assert analysis_lmi.lmi_gamma(P, Q, -L) == math.inf  # X = sym(AQ − B1 L) not ≺ 0
    assert design_lmi.lmi_gamma(P, Q, -L) == math.inf


def test_bad_input_is_named():
    P, Q, L = CASES[0]
    with pytest.raises(ValueError, match="gamma"):
        analysis_lmi.lmi_matrix(P, float("nan"), Q, L)
    with pytest.raises(ValueError, match="Q"):
        analysis_lmi.lmi_matrix(P, 1.0, np.eye(3), L)


def _poses_of(rng, count: int):
    """``count`` plants of one 4-DoF robot-like shape (random Λ per pose, one T) and a certificate of the first."""
    R, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    T = rng.standard_normal((3, 4))
    plants = []
    for i in range(count):
        Lam = R @ np.diag(rng.uniform(0.5, 5.0, 4)) @ R.T
        plants.append(plant_from(Lam, T, np.eye(3), 0.1 * np.eye(3), f"p{i}"))
    Q, L = _random_certificate(rng, plants[0])
    return plants, Q, L


@pytest.mark.parametrize("sample_time", [None, H])
def test_stacked_assemblies_equal_the_pose_by_pose_ones(sample_time):
    """``lmi_matrices`` / ``lmi_stack`` and ``lmi_gammas`` of both layers, against the pose-by-pose
    functions of the same layer, at every pose (some certified, some not)."""
    plants, Q, L = _poses_of(np.random.default_rng(7), 9)
    Ma = analysis_lmi.lmi_matrices(plants, 0.7, Q, L, sample_time=sample_time)
    Md = design_lmi.lmi.lmi_stack(plants, 0.7, Q, L, sample_time)
    for i, P in enumerate(plants):
        _assert_same_matrix(Ma[i], analysis_lmi.lmi_matrix(P, 0.7, Q, L, sample_time=sample_time))
        M = design_lmi.lmi_matrix(P, 0.7, Q, L, sample_time=sample_time)
        _assert_same_matrix(Md[i], 0.5 * (M + M.T))
    ga = analysis_lmi.lmi_gammas(plants, Q, L, sample_time=sample_time)
    gd = design_lmi.lmi.lmi_gammas(plants, Q, L, sample_time=sample_time)
    ref = np.array([analysis_lmi.lmi_gamma(P, Q, L, sample_time=sample_time) for P in plants])
    assert np.isfinite(ref).sum() >= 1
    for got in (ga, gd):
        assert np.array_equal(np.isinf(got), np.isinf(ref))
        np.testing.assert_allclose(got[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=GAMMA_RTOL)


def test_stacked_max_eigs_by_chunks_and_cached_stacks(monkeypatch):
    """Chunked `max_eigs` equals one eigenvalue computation per pose; the cached stacks of one list of
    plants are not reused for another list (same length, other plants)."""
    rng = np.random.default_rng(8)
    plants, Q, L = _poses_of(rng, 7)
    others, _, _ = _poses_of(rng, 7)
    monkeypatch.setattr(design_lmi.lmi, "STACK_CHUNK", 3)
    for pl in (plants, others, plants):
        lam = design_lmi.lmi.max_eigs(pl, 2.0, Q, L)
        ref = [np.linalg.eigvalsh(0.5 * (M + M.T))[-1] for M in (design_lmi.lmi_matrix(P, 2.0, Q, L) for P in pl)]
        np.testing.assert_allclose(lam, ref, rtol=1e-12, atol=1e-12 * float(np.max(np.abs(ref))))
    assert design_lmi.lmi._STACKS  # the chunks of both lists are kept …
    synthesize(plants[:1], 10.0)
    assert not design_lmi.lmi._STACKS  # … until a synthesis returns: no plants outlive it there


def test_plants_of_different_shapes_are_not_stacked():
    rng = np.random.default_rng(9)
    (P1,), Q, L = _poses_of(rng, 1)
    R, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    P2 = plant_from(R @ np.diag([1.0, 2.0, 3.0, 4.0]) @ R.T, rng.standard_normal((2, 4)), np.eye(2), 0.1 * np.eye(2))
    for f in (lambda: analysis_lmi.lmi_matrices([P1, P2], 1.0, Q, L), lambda: analysis_lmi.lmi_gammas([P1, P2], Q, L)):
        with pytest.raises(DimensionError, match=r"one shape \(N, m, p\)"):
            f()


@pytest.mark.parametrize("sample_time", [None, H])
def test_violated_eigs_by_the_schur_complement_match_max_eigs(monkeypatch, sample_time):
    """The round check of constraint generation: ``λ_max(M̄_i)`` where ``M̄_i ⪯ −εI`` fails, −inf
    where it holds, against the full eigenvalues of every M̄_i (poses on both sides of −ε)."""
    plants, _, _ = _poses_of(np.random.default_rng(11), 9)
    d = synthesize(plants[:3], "minimize", limits=GainLimits(k_max=500.0, b_max=100.0), working_set=False,
                   sample_time=sample_time)  # holds at these 3 poses
    monkeypatch.setattr(design_lmi.lmi, "STACK_CHUNK", 4)
    seen = np.zeros(2, dtype=int)
    for gamma in (d.gamma, 1.5 * d.gamma, 10.0 * d.gamma):
        ref = design_lmi.lmi.max_eigs(plants, gamma, d.Q, d.L, sample_time)
        for eps in (1e-6, 0.5 * float(np.median(np.abs(ref)))):
            got = design_lmi.lmi.violated_eigs(plants, gamma, d.Q, d.L, eps, sample_time)
            far = np.abs(ref + eps) > 1e-9 * np.max(np.abs(ref))  # not within round-off of the threshold
            held, bad = far & (ref < -eps), far & (ref >= -eps)
            seen += [held.sum(), bad.sum()]
            np.testing.assert_array_equal(got[held], -np.inf)
            np.testing.assert_array_equal(got[bad], ref[bad])
    assert np.all(seen > 0)  # both sides were checked
    # γ at or below ε: nothing can hold, every pose is computed
    got = design_lmi.lmi.violated_eigs(plants, 1e-7, d.Q, d.L, 1e-6, sample_time)
    np.testing.assert_array_equal(got, design_lmi.lmi.max_eigs(plants, 1e-7, d.Q, d.L, sample_time))
