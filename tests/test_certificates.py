"""Tests of the independent re-checks: H∞ norms, LMI certificates, passivity, reports."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import control
import numpy as np
import pytest

from impedance_synth.analysis.hinf_norm import closed_loop, hinf_norm, hinf_norm_hamiltonian
from impedance_synth.analysis.certificates import (
    Claim,
    DesignReport,
    GainReport,
    check_lmi_certificate,
    is_positive_real,
    verify_design,
    verify_gains,
)
from impedance_synth.design.hinf import GainLimits, synthesize
from impedance_synth.opspace.plant import LinearPlant
from impedance_synth.core.errors import DimensionError, InfeasibleError, SolverFailedError
from two_link_reference import PAPER_GAINS, POSES, W1, W2, plant_from, two_link_lambda
from paths import PROBLEMS

# Named tolerances.
NORM_RTOL = 1e-6  # python-control (slycot) against the Hamiltonian iteration
ANALYTIC_RTOL = 1e-7  # Hamiltonian iteration against a closed-form peak
KYP_ATOL = 1e-10  # physical storage matrix in the KYP identities

@pytest.fixture(scope="module")
def plants():
    return [plant_from(two_link_lambda(q), np.eye(2), W1, W2, name) for name, q in POSES.items()]


@pytest.fixture(scope="module")
def design(plants):
    return synthesize(plants, 0.1)


def random_stable(rng, n, m, p, with_d=False):
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + rng.uniform(0.1, 1.0)) * np.eye(n)
    D = rng.standard_normal((p, m)) if with_d else np.zeros((p, m))
    return A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), D


# ------------------------------------------------------------------------------------------
# H∞ norms
# ------------------------------------------------------------------------------------------


def test_hamiltonian_against_closed_form_peak():
    # G(s) = 1/(s² + 2ζωs + ω²): for ζ < 1/√2 the peak is 1 / (2ζ√(1 − ζ²) ω²).
    zeta, w = 0.1, 2.0
    A = np.array([[0.0, 1.0], [-(w**2), -2 * zeta * w]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    peak = 1.0 / (2 * zeta * math.sqrt(1 - zeta**2) * w**2)
    assert hinf_norm_hamiltonian(A, B, C, tol=1e-10) == pytest.approx(peak, rel=ANALYTIC_RTOL)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("with_d", [False, True])
def test_hamiltonian_agrees_with_python_control(seed, with_d):
    rng = np.random.default_rng(seed)
    n, m, p = int(rng.integers(2, 9)), int(rng.integers(1, 4)), int(rng.integers(1, 5))
    A, B, C, D = random_stable(rng, n, m, p, with_d)
    ref = control.norm(control.ss(A, B, C, D), "inf", tol=1e-10, method="slycot")
    assert hinf_norm_hamiltonian(A, B, C, D, tol=1e-10) == pytest.approx(ref, rel=NORM_RTOL)


def test_closed_loop_norms_agree(plants, design):
    for P in plants:
        sys = closed_loop(P, design.K)
        np.testing.assert_array_equal(sys.A, P.A - P.B1 @ design.K)
        assert (sys.ninputs, sys.noutputs, sys.nstates) == (2, 4, 4)
        ref = hinf_norm(P, design.K)
        assert hinf_norm_hamiltonian(sys.A, sys.B, sys.C) == pytest.approx(ref, rel=NORM_RTOL)


def test_unstable_is_infinite(plants):
    K = np.hstack([np.diag([100.0, 100.0]), np.diag([-5.0, 5.0])])  # negative damping along x
    assert hinf_norm(plants[0], K) == math.inf
    sys = closed_loop(plants[0], K)
    assert hinf_norm_hamiltonian(sys.A, sys.B, sys.C) == math.inf


def test_hamiltonian_bad_shapes():
    with pytest.raises(DimensionError, match="B"):
        hinf_norm_hamiltonian(-np.eye(3), np.ones((2, 1)), np.ones((1, 3)))
    with pytest.raises(DimensionError, match="K"):
        hinf_norm(LinearPlant(np.zeros((4, 4)), np.zeros((4, 2)), np.zeros((4, 2)), np.zeros((1, 4))), np.eye(2))


# ------------------------------------------------------------------------------------------
# LMI certificate
# ------------------------------------------------------------------------------------------


def test_certificate_passes_on_a_design(plants, design):
    cert = check_lmi_certificate(plants, design.gamma, design.Q, design.L, "diagonal")
    assert cert.passed, cert.summary()
    assert np.all(cert.max_eig < 0) and cert.min_eig_Q > 0
    np.testing.assert_allclose(cert.k, design.k)
    assert cert.offdiag_rel == 0.0
    assert cert.gamma_lmi < design.gamma
    assert all(isinstance(c, Claim) and c.holds for c in cert.claims)


def _failed(cert) -> set[str]:
    return {c.name for c in cert.claims if not c.holds}


def test_certificate_catches_tampering(plants, design):
    Q, L = design.Q.copy(), design.L.copy()
    # γ below what Q, L certify.
    cert = check_lmi_certificate(plants, 0.5 * design.gamma_lmi, Q, L)
    assert not cert.passed and "M̄(P_i, γ, Q, L) ≺ 0 at every pose" in _failed(cert)
    # Q12 ≻ 0 breaks Lemma 1's sign argument.
    Qp = Q.copy()
    Qp[0, 2] = Qp[2, 0] = abs(Q[0, 2])
    assert "Q12 ≺ 0" in _failed(check_lmi_certificate(plants, design.gamma, Qp, L))
    # A coupling entry in L1 breaks the diagonal structure of K.
    Lp = L.copy()
    Lp[0, 1] = 0.1 * L[0, 0]
    failed = _failed(check_lmi_certificate(plants, design.gamma, Q, Lp))
    assert {"Q11, Q12, Q22, L1, L2 diagonal", "K = L Q⁻¹ = [diag(k) diag(b)]"} <= failed
    # The required margin is honoured.
    big = -2 * float(np.max(design.lmi_max_eig))
    assert not check_lmi_certificate(plants, design.gamma, Q, L, margin=big).passed


def test_certificate_full_structure_skips_lemma1(plants):
    f = synthesize(plants, 0.1, structure="full")
    cert = check_lmi_certificate(plants, 0.1, f.Q, f.L, "full")
    assert cert.passed and cert.k is None
    assert len(cert.claims) == 3


def test_certificate_bad_input(plants, design):
    with pytest.raises(ValueError, match="gamma"):
        check_lmi_certificate(plants, float("nan"), design.Q, design.L)
    with pytest.raises(DimensionError, match="Q"):
        check_lmi_certificate(plants, 1.0, np.eye(3), design.L)
    with pytest.raises(ValueError, match="at least one"):
        check_lmi_certificate([], 1.0, design.Q, design.L)


# ------------------------------------------------------------------------------------------
# Passivity
# ------------------------------------------------------------------------------------------


def test_positive_gains_are_passive_and_physical_storage_is_a_kyp_certificate(plants):
    k, b = np.array([300.0, 900.0]), np.array([40.0, 20.0])
    K = np.hstack([np.diag(k), np.diag(b)])
    for P in plants:
        chk = is_positive_real(P, K)
        assert chk.passive and chk.stable and chk.frequency and chk.kyp
        assert chk.freq_min_eig >= 0.0 or abs(chk.freq_min_eig) < 1e-9 * chk.freq_scale
        # Storage ½żᵀΛż + ½z̃ᵀK1z̃, i.e. P = blkdiag(K1, Λ):
        # AᵀP + PA = blkdiag(0, −2 K2) and P B2 = Cpᵀ = [0; Tᵀ] (T = I here).
        Lam = np.linalg.inv(P.B1[2:])
        Pst = np.block([[np.diag(k), np.zeros((2, 2))], [np.zeros((2, 2)), Lam]])
        Acl = P.A - P.B1 @ K
        lyap = Acl.T @ Pst + Pst @ Acl
        expected = np.zeros((4, 4))
        expected[2:, 2:] = -2 * np.diag(b)
        np.testing.assert_allclose(lyap, expected, atol=KYP_ATOL * np.max(k))
        np.testing.assert_allclose(Pst @ P.B2, np.vstack([np.zeros((2, 2)), np.eye(2)]), atol=KYP_ATOL)


def test_negative_damping_or_stiffness_is_not_passive(plants):
    P = plants[1]
    neg_b = np.hstack([np.diag([300.0, 900.0]), np.diag([-4.0, 20.0])])
    chk = is_positive_real(P, neg_b)
    assert not chk.passive and not chk.stable and chk.freq_min_eig < 0 and chk.kyp is False
    neg_k = np.hstack([np.diag([-300.0, 900.0]), np.diag([40.0, 20.0])])
    chk = is_positive_real(P, neg_k)
    # Re G(jω) ⪰ 0 still holds on the axis, but a pole sits in the right half-plane.
    assert not chk.passive and not chk.stable and not chk.frequency and chk.kyp is False


def test_non_square_port_is_passive():
    # 3 coordinates, 2 disturbance components (m < N): G(s) = T H(s) Tᵀ is 2×2.
    rng = np.random.default_rng(7)
    R, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    P = plant_from(R @ np.diag([1.0, 2.0, 4.0]) @ R.T, rng.standard_normal((2, 3)), np.eye(2), 0.1 * np.eye(2))
    K = np.hstack([np.diag([50.0, 80.0, 30.0]), np.diag([5.0, 9.0, 3.0])])
    chk = is_positive_real(P, K)
    assert chk.passive and chk.kyp and chk.P.shape == (6, 6)


def test_seven_dof_port_with_stiff_gains():
    # N = 7, m = 6 (elbow coordinate not in z_d), gains 2000 N/m, 1000 N·s/m against Λ of a
    # few kg: the KYP LMI of the velocity port has no interior, the δ-shift keeps it solvable.
    rng = np.random.default_rng(11)
    R, _ = np.linalg.qr(rng.standard_normal((7, 7)))
    Lam = R @ np.diag(rng.uniform(0.5, 5.0, 7)) @ R.T
    T = np.delete(np.eye(7), 3, axis=0) + 0.2 * rng.standard_normal((6, 7))
    P = plant_from(Lam, T, np.eye(6), 0.1 * np.eye(6))
    K = np.hstack([2000.0 * np.eye(7), 1000.0 * np.eye(7)])
    chk = is_positive_real(P, K, physical=False)
    assert chk.passive and chk.kyp and chk.kyp_status == "optimal"
    chk = is_positive_real(P, K)
    assert chk.passive and chk.kyp and chk.kyp_status.startswith("physical storage")
    b = np.full(7, 1000.0)
    b[2] = -1.0  # one slightly negative damper among stiff ones
    chk = is_positive_real(P, np.hstack([2000.0 * np.eye(7), np.diag(b)]))
    assert not chk.passive and chk.kyp is False and chk.freq_min_eig < -2 * chk.delta


def test_passivity_needs_mechanical_structure():
    A = np.zeros((4, 4))
    B = np.ones((4, 2))
    with pytest.raises(ValueError, match="mechanical structure"):
        is_positive_real(LinearPlant(A, B, B, np.ones((2, 4))), np.ones((2, 4)))


# ------------------------------------------------------------------------------------------
# Reports
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("gamma", sorted(PAPER_GAINS))
def test_paper_gains_meet_their_gamma_on_this_model(plants, gamma):
    # On this model (point masses) the paper's gains give norms far below their γ:
    # 0.150 for γ = 10 and 0.051 for γ = 0.1 (worst pose q_a = q_c by symmetry).
    k, b = PAPER_GAINS[gamma]
    rep = verify_gains(plants, k, b, gamma)
    assert isinstance(rep, GainReport) and rep.passed, rep.summary()
    expected = {10.0: 0.149643, 0.1: 0.0508076}[gamma]
    assert rep.worst_norm == pytest.approx(expected, rel=1e-5)
    assert rep.norms[0] == pytest.approx(rep.norms[2], rel=1e-9)
    assert rep.worst_norm < 0.6 * gamma


def test_verify_gains_reports_bad_gains_as_claims(plants):
    rep = verify_gains(plants, [float("nan"), 1.0], [1.0, 1.0], 1.0)
    assert not rep.passed
    assert not next(c for c in rep.claims if c.name == "k finite and > 0").holds
    rep = verify_gains(plants, [100.0, 100.0], [1.0, -1.0], 1.0, kyp=False)
    failed = {c.name for c in rep.claims if c.required and not c.holds}
    expected = {"b finite and > 0", "closed loop stable at every pose", "passive at F_d → ż_d at every pose"}
    assert expected <= failed
    rep = verify_gains(plants, [1.0, 1.0], [1.0, 1.0], 1e-3, kyp=False)  # soft gains, tight γ
    assert not rep.passed and np.all(np.isfinite(rep.norms)) and rep.worst_norm > 1e-3
    with pytest.raises(DimensionError, match="k"):
        verify_gains(plants, [1.0, 2.0, 3.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="gamma"):
        verify_gains(plants, [1.0, 1.0], [1.0, 1.0], -1.0)


def test_verify_design_puts_bound_and_true_norm_side_by_side(plants, design):
    rep = verify_design(plants, design)
    assert isinstance(rep, DesignReport) and rep.passed, rep.summary()
    assert rep.gamma == design.gamma
    assert rep.worst_norm <= rep.gamma_lmi < rep.gamma
    assert rep.worst_norm == pytest.approx(max(hinf_norm(P, design.K) for P in plants))
    assert "true worst-case" in rep.summary()


def test_verify_design_min_gamma_and_full(plants):
    d = synthesize(plants, "minimize", limits=GainLimits(k_max=1000.0, b_max=200.0))
    rep = verify_design(plants, d, kyp=False)
    assert rep.passed and rep.worst_norm <= rep.gamma_lmi
    f = synthesize(plants, 0.1, structure="full")
    rep = verify_design(plants, f, kyp=False)
    assert rep.passed
    info = [c for c in rep.claims if "not guaranteed by LMI 1" in c.name]
    assert len(info) == 1 and not info[0].required


def test_verify_design_catches_inconsistent_K(plants, design):
    bad = replace(design, K=design.K * 1.01)
    rep = verify_design(plants, bad, kyp=False)
    assert not rep.passed
    assert {c.name for c in rep.claims if c.required and not c.holds} == {"design.K = L Q⁻¹"}


def test_reports_serialise_to_json(plants, design):
    rep = verify_design(plants, design)
    doc = json.loads(json.dumps(rep.to_dict()))
    assert doc["passed"] is True and len(doc["hinf_norms"]) == 3
    np.testing.assert_allclose(doc["hinf_norms"], rep.hinf_norms)
    assert doc["certificate"]["gamma"] == design.gamma
    assert {c["name"] for c in doc["claims"]} == {c.name for c in rep.claims}
    g = verify_gains(plants, design.k, design.b, design.gamma).to_dict()
    assert json.loads(json.dumps(g))["passivity"][0]["passive"] is True


def test_stiff_7dof_min_gamma_design_is_certified_robustly():
    """Gains near their 2000 N/m limits make ‖M̄‖ ≈ 1e7: the certificate must still clear the
    verifier's round-off floor, and passivity must be certified (physical KYP storage)."""
    from impedance_synth.methods.build import build_problem
    from impedance_synth.methods.schema import load_spec

    spec, base = load_spec(PROBLEMS / "larby_iiwa14_gamma10.yaml")
    plants = build_problem(spec, base).plants
    limits = GainLimits(k_max=2000.0, b_max=2000.0)
    design = synthesize(plants, "minimize", limits=limits)
    report = verify_design(plants, design)
    assert report.passed, report.summary()
    assert report.gains.passivity[0].kyp_status.startswith("physical storage")
    # the certificate of the first solve is kept, so γ is the minimum: 1 % below it nothing exists
    assert design.n_solves == 1
    with pytest.raises((InfeasibleError, SolverFailedError)):
        synthesize(plants, design.gamma * (1 - 1e-2), limits=limits)


def test_physical_storage_rejects_negative_damping(plants):
    K = np.hstack([np.diag([50.0, 80.0]), np.diag([10.0, -1.0])])
    check = is_positive_real(plants[0], K)
    assert not check.passive and not check.kyp
