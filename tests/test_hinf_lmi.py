"""Tests of the H∞ LMI synthesis (Larby & Forni, §IV-B to §IV-D, example §V-A)."""

from __future__ import annotations

import warnings

import cvxpy as cp
import numpy as np
import pytest

from impedance_synth.analysis.hinf_norm import closed_loop, hinf_norm, hinf_norm_hamiltonian
from impedance_synth.analysis.certificates import (
    check_lmi_certificate,
    verify_design,
)
from impedance_synth.design.hinf import (
    COMPLIANT_RTOL,
    DEFAULT_SOLVER,
    SOLVERS,
    GainLimits,
    HinfDesign,
    lmi_gamma,
    lmi_matrix,
    synthesize,
)
from impedance_synth.core.errors import DimensionError, InfeasibleError, SolverFailedError
from two_link_reference import POSES, W1, W2, plant_from, random_plants, two_link_lambda, two_link_plants

# Named tolerances.
SOLVER_AGREE_RTOL = 1e-2  # min γ of two interior-point solvers
ABOVE_GAMMA = 1e-3  # relative step above γ* that must be feasible
BELOW_GAMMA = 1e-2  # relative step below γ* that must be infeasible
LAMBDA_ATOL = 1e-12  # closed-form Λ(q_b)
IDENTITY_RTOL = 1e-6  # step around lmi_gamma
NORM_RTOL = 1e-6  # python-control (slycot) against the Hamiltonian iteration

LIMITS = GainLimits(k_max=1000.0, b_max=200.0)  # N/m, N·s/m



@pytest.fixture(scope="module")
def plants():
    return two_link_plants()


@pytest.fixture(scope="module")
def designs(plants):
    """Feasibility designs of the paper's two γ with the default solver."""
    return {g: synthesize(plants, g) for g in (10.0, 0.1)}


@pytest.fixture(scope="module")
def min_gamma_design(plants):
    return synthesize(plants, "minimize", limits=LIMITS, solver="CVXOPT")


# ------------------------------------------------------------------------------------------
# The model
# ------------------------------------------------------------------------------------------


def test_two_link_lambda_closed_form_at_q_b():
    # q_b = (0, π/2): M = [[9, 3], [3, 3]] kg m², J = [[-1, -1], [1, 0]] m, so Λ = diag(3, 6) kg.
    np.testing.assert_allclose(two_link_lambda(POSES["q_b"]), np.diag([3.0, 6.0]), atol=LAMBDA_ATOL)


def test_lmi_matrix_blocks_and_symmetry(plants):
    rng = np.random.default_rng(0)
    P = plants[0]
    X = rng.standard_normal((4, 4))
    Q = X @ X.T + np.eye(4)
    L = rng.standard_normal((2, 4))
    M = lmi_matrix(P, 0.7, Q, L)
    assert M.shape == (4 + 2 + 4, 4 + 2 + 4)
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    np.testing.assert_allclose(M[:4, :4], Q @ P.A.T - L.T @ P.B1.T + P.A @ Q - P.B1 @ L)
    np.testing.assert_allclose(M[:4, 4:6], P.B2)
    np.testing.assert_allclose(M[6:, :4], P.C @ Q)
    np.testing.assert_allclose(M[4:, 4:], -0.7 * np.eye(6))


def test_lmi_gamma_is_the_threshold_of_eq8(designs, plants):
    d = designs[10.0]
    for P in plants:
        g0 = lmi_gamma(P, d.Q, d.L)
        above = np.linalg.eigvalsh(lmi_matrix(P, g0 * (1 + IDENTITY_RTOL), d.Q, d.L))[-1]
        below = np.linalg.eigvalsh(lmi_matrix(P, g0 * (1 - IDENTITY_RTOL), d.Q, d.L))[-1]
        assert above < 0.0 < below


# ------------------------------------------------------------------------------------------
# LMI 2 at the paper's γ
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("gamma", [10.0, 0.1])
def test_lmi2_feasible_and_certified(designs, plants, gamma):
    d = designs[gamma]
    assert isinstance(d, HinfDesign)
    assert (d.structure, d.objective, d.status, d.solver) == ("diagonal", "feasibility", "optimal", DEFAULT_SOLVER)
    assert d.gamma == gamma == d.gamma_requested
    assert np.all(d.k > 0) and np.all(d.b > 0)
    # K = L Q⁻¹ is exactly [diag(k) diag(b)] (Lemma 1): Q and L are assembled from vectors.
    np.testing.assert_array_equal(d.K, np.hstack([np.diag(d.k), np.diag(d.b)]))
    assert d.certified and d.gamma_lmi < gamma
    cert = check_lmi_certificate(plants, gamma, d.Q, d.L, "diagonal")
    assert cert.passed, cert.summary()
    for P in plants:
        nrm = hinf_norm(P, d.K)
        assert nrm <= d.gamma_lmi < gamma
        cl = closed_loop(P, d.K)
        assert hinf_norm_hamiltonian(cl.A, cl.B, cl.C) == pytest.approx(nrm, rel=NORM_RTOL)
    assert d.n_solves == 1 and d.solve_time > 0 and d.setup_time > 0


def test_paper_findings_vertical_stiffer_and_smaller_gamma_larger_gains(designs):
    # §V-A: k_y > k_x for W1 = diag(1, 10).  The feasibility point of the interior-point
    # solvers shows it clearly (k_y/k_x ≈ 20–30); the compliant design only weakly (k_y = s·1 is
    # the binding coordinate), so the feasibility designs are asserted here.
    for solver in ("CVXOPT", "CLARABEL"):
        lo = synthesize(two_link_plants(), 10.0, solver=solver)
        hi = synthesize(two_link_plants(), 0.1, solver=solver)
        for d in (lo, hi):
            assert d.k[1] > 5.0 * d.k[0]
        # Both stiffnesses and both dampings grow when γ drops from 10 to 0.1.
        assert np.all(hi.k > lo.k) and np.all(hi.b > lo.b)
    c10 = synthesize(two_link_plants(), 10.0, objective="compliant")
    c01 = synthesize(two_link_plants(), 0.1, objective="compliant")
    assert c10.k[1] >= c10.k[0] and c01.k[1] >= c01.k[0]
    assert c01.scale > 10.0 * c10.scale


# ------------------------------------------------------------------------------------------
# Minimum γ with gain limits
# ------------------------------------------------------------------------------------------


def test_min_gamma_is_one_sdp_and_limits_are_active(min_gamma_design, plants):
    d = min_gamma_design
    assert d.objective == "min_gamma" and d.gamma_requested is None and d.n_solves == 1
    assert d.certified
    assert np.all(d.k <= 1000.0 * (1 + 1e-6)) and np.all(d.b <= 200.0 * (1 + 1e-6))
    # The vertical coordinate (weight 10) is pushed to both of its limits.
    assert "k_max[2]" in d.active_limits and "b_max[2]" in d.active_limits
    assert verify_design(plants, d, kyp=False).passed


def test_min_gamma_boundary(min_gamma_design, plants):
    g = min_gamma_design.gamma
    above = synthesize(plants, g * (1 + ABOVE_GAMMA), limits=LIMITS, solver="CVXOPT")
    assert above.certified
    # CVXOPT certifies infeasibility just below γ* (Clarabel tends to stop with a numerical error).
    with pytest.raises(InfeasibleError, match="infeasible") as info:
        synthesize(plants, g * (1 - BELOW_GAMMA), limits=LIMITS, solver="CVXOPT")
    assert info.value.solver == "CVXOPT" and info.value.status == "infeasible"
    with pytest.raises((InfeasibleError, SolverFailedError), match="CLARABEL"):
        synthesize(plants, g * (1 - BELOW_GAMMA), limits=LIMITS, solver="CLARABEL")


def test_min_gamma_clarabel_and_cvxopt_agree(min_gamma_design, plants):
    d = synthesize(plants, "minimize", limits=LIMITS, solver="CLARABEL")
    assert d.gamma == pytest.approx(min_gamma_design.gamma, rel=SOLVER_AGREE_RTOL)


def test_min_gamma_smaller_with_larger_limits(min_gamma_design, plants):
    d = synthesize(plants, "minimize", limits=GainLimits(k_max=4000.0, b_max=800.0))
    assert d.gamma < min_gamma_design.gamma


def test_lower_gain_limits(plants):
    d = synthesize(plants, 10.0, limits=GainLimits(k_max=1000.0, b_max=200.0, k_min=[50.0, 400.0], b_min=20.0))
    assert np.all(d.k >= np.array([50.0, 400.0]) * (1 - 1e-6)) and np.all(d.b >= 20.0 * (1 - 1e-6))
    assert d.certified


def test_min_gamma_7dof_cvxopt_brackets_the_optimum():
    plants7 = random_plants(7, 6, 4, seed=1)
    lim = GainLimits(k_max=2000.0, b_max=1000.0)
    d = synthesize(plants7, "minimize", limits=lim, solver="CVXOPT")
    assert d.certified and d.k.shape == (7,)
    with pytest.raises(InfeasibleError):
        synthesize(plants7, d.gamma * (1 - BELOW_GAMMA), limits=lim, solver="CVXOPT")


@pytest.mark.slow
def test_min_gamma_7dof_clarabel_not_below_cvxopt():
    # Clarabel reports "Solved" at a γ a few per cent above CVXOPT's certified one on this
    # problem class; it is never below it.
    plants7 = random_plants(7, 6, 10, seed=1)
    lim = GainLimits(k_max=2000.0, b_max=1000.0)
    ref = synthesize(plants7, "minimize", limits=lim, solver="CVXOPT")
    cla = synthesize(plants7, "minimize", limits=lim, solver="CLARABEL")
    assert cla.gamma >= ref.gamma * (1 - 1e-6)


# ------------------------------------------------------------------------------------------
# Most compliant gains
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("gamma", [10.0, 0.1])
def test_compliant_gains_smaller_and_certified(designs, plants, gamma):
    c = synthesize(plants, gamma, objective="compliant")
    f = designs[gamma]
    assert c.objective == "compliant" and c.n_solves > 5 and c.certified
    # Reference gains are 1 N/m and 1 N·s/m: s bounds every k_j and b_j.
    assert max(np.max(c.k), np.max(c.b)) <= c.scale * (1 + 1e-6)
    assert max(np.max(c.k), np.max(c.b)) < max(np.max(f.k), np.max(f.b))
    assert verify_design(plants, c, kyp=False).passed
    # The bisection's answer is within COMPLIANT_RTOL of the smallest feasible s: s itself is
    # the feasibility problem with limits (s, s), and 1 % below it is infeasible.
    s = c.scale
    with pytest.raises(InfeasibleError):
        synthesize(plants, gamma, limits=GainLimits(k_max=0.99 * s, b_max=0.99 * s))
    s_up = s * (1 + 2 * COMPLIANT_RTOL)
    assert synthesize(plants, gamma, limits=GainLimits(k_max=s_up, b_max=s_up)).certified


def test_compliant_with_limits_scales_them(plants):
    c = synthesize(plants, 1.0, objective="compliant", limits=LIMITS)
    assert 0 < c.scale <= 1.0
    assert np.all(c.k <= c.scale * 1000.0 * (1 + 1e-6)) and np.all(c.b <= c.scale * 200.0 * (1 + 1e-6))
    with pytest.raises(InfeasibleError, match="within the gain limits"):
        synthesize(plants, 1e-3, objective="compliant", limits=LIMITS)


def test_compliant_bisection_builds_each_pose_once(plants, monkeypatch):
    # Every step of the bisection on s reuses the poses' conic data: s only rewrites the rows of
    # the compliance condition (the SDP is never rebuilt from scratch).
    from impedance_synth.design.hinf import sdp

    built = []
    orig = sdp.LmiProgram.pose_data

    def counting(self, i):
        if i not in self._pose:
            built.append(i)
        return orig(self, i)

    monkeypatch.setattr(sdp.LmiProgram, "pose_data", counting)
    c = synthesize(plants, 1.0, objective="compliant", limits=LIMITS)
    assert c.certified and c.n_solves > 5
    assert sorted(built) == list(range(len(plants)))


# ------------------------------------------------------------------------------------------
# LMI 1 (full K)
# ------------------------------------------------------------------------------------------


def test_full_is_less_conservative_than_diagonal(plants, min_gamma_design):
    # Same (sufficient) norm condition on both structures: the full feasible set contains the
    # diagonal one, so its γ* cannot be larger.
    lim = GainLimits(norm_max=1000.0)
    d = synthesize(plants, "minimize", limits=lim)
    f = synthesize(plants, "minimize", structure="full", limits=lim)
    assert f.structure == "full" and f.k is None and f.b is None
    assert f.gamma <= d.gamma * (1 + 1e-6)
    assert np.linalg.norm(f.K, 2) <= 1000.0 * (1 + 1e-6)
    assert check_lmi_certificate(plants, f.gamma, f.Q, f.L, "full").passed
    # Elementwise limits have no counterpart in LMI 1; without limits LMI 1 is feasible at the
    # γ* of LMI 2 with elementwise limits (every LMI 2 solution solves LMI 1).
    g = synthesize(plants, min_gamma_design.gamma, structure="full")
    assert g.certified


def test_full_coupled_plants_cvxopt_retry():
    # LMI 1 on coupled 2-DoF plants: CVXOPT's Cholesky KKT solver stops with "singular KKT
    # matrix" on this instance (CVXOPT 1.3), the solve is repeated with its QR solver, and the
    # answer agrees with Clarabel's.
    rng = np.random.default_rng(3)
    ps = []
    for _ in range(3):
        R, _ = np.linalg.qr(rng.standard_normal((2, 2)))
        Lam = R @ np.diag(rng.uniform(1, 5, 2)) @ R.T
        ps.append(plant_from(Lam, np.eye(2) + 0.5 * rng.standard_normal((2, 2)), W1, W2))
    lim = GainLimits(norm_max=100.0)
    a = synthesize(ps, "minimize", structure="full", limits=lim, solver="CVXOPT")
    b = synthesize(ps, "minimize", structure="full", limits=lim, solver="CLARABEL")
    assert a.gamma == pytest.approx(b.gamma, rel=SOLVER_AGREE_RTOL)


# ------------------------------------------------------------------------------------------
# Solvers
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("solver", ["CLARABEL", "cvxopt", "SCS", "SDPA"])
def test_every_solver_fixed_gamma(plants, solver):
    if solver.upper() not in cp.installed_solvers():
        pytest.skip(f"{solver} is not installed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SCS may report an inaccurate solution
        d = synthesize(plants, 1.0, solver=solver)
    assert d.solver == solver.upper()
    assert d.status in ("optimal", "optimal_inaccurate")
    # The solver's word is not enough: the independent re-check decides.
    assert check_lmi_certificate(plants, 1.0, d.Q, d.L, "diagonal").passed


@pytest.mark.mosek
def test_mosek_fixed_gamma(plants):
    if "MOSEK" not in cp.installed_solvers():
        pytest.skip("MOSEK is not installed (pip install mosek, and a licence)")
    d = synthesize(plants, 1.0, solver="MOSEK")
    assert d.certified


def test_default_solver_is_a_known_one():
    assert DEFAULT_SOLVER in SOLVERS and DEFAULT_SOLVER in cp.installed_solvers()


# ------------------------------------------------------------------------------------------
# Bad input
# ------------------------------------------------------------------------------------------


def test_bad_plants(plants):
    with pytest.raises(ValueError, match="at least one"):
        synthesize([], 1.0)
    other = random_plants(3, 2, 1, seed=0)[0]
    with pytest.raises(DimensionError, match=r"plants\[1\]"):
        synthesize([plants[0], other], 1.0)
    with pytest.raises(TypeError, match=r"plants\[0\]"):
        synthesize([np.eye(4)], 1.0)


@pytest.mark.parametrize("gamma", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_gamma(plants, gamma):
    with pytest.raises(ValueError, match="gamma"):
        synthesize(plants, gamma)


def test_bad_options(plants):
    with pytest.raises(ValueError, match="Unknown solver"):
        synthesize(plants, 1.0, solver="GUROBI_NOPE")
    if "MOSEK" not in cp.installed_solvers():
        with pytest.raises(ValueError, match="installed_solvers"):
            synthesize(plants, 1.0, solver="mosek")
    with pytest.raises(ValueError, match="gain limits"):
        synthesize(plants, "minimize")
    with pytest.raises(ValueError, match="norm_max"):
        synthesize(plants, "minimize", structure="full", limits=LIMITS)
    with pytest.raises(ValueError, match="'minimize'"):
        synthesize(plants, "maximize")
    with pytest.raises(ValueError, match="min_gamma"):
        synthesize(plants, 1.0, objective="min_gamma")
    with pytest.raises(ValueError, match="structure"):
        synthesize(plants, 1.0, structure="banded")
    with pytest.raises(ValueError, match="objective"):
        synthesize(plants, 1.0, objective="fastest")
    with pytest.raises(ValueError, match="compliant"):
        synthesize(plants, 1.0, structure="full", objective="compliant")
    with pytest.raises(ValueError, match="margin"):
        synthesize(plants, 1e-7, margin=1e-6)
    with pytest.raises(ValueError, match="margin"):
        synthesize(plants, 1.0, margin=-1.0)


def test_bad_limits(plants):
    with pytest.raises(ValueError, match="k_max and b_max"):
        GainLimits(k_max=100.0)
    with pytest.raises(ValueError, match="k_max must be > 0"):
        GainLimits(k_max=-1.0, b_max=1.0)
    with pytest.raises(ValueError, match="b_min must be >= 0"):
        GainLimits(b_min=-1.0)
    with pytest.raises(ValueError, match="finite"):
        GainLimits(norm_max=float("nan"))
    with pytest.raises(DimensionError, match="k_max"):
        synthesize(plants, 1.0, limits=GainLimits(k_max=[1.0, 2.0, 3.0], b_max=1.0))
    with pytest.raises(ValueError, match=r"k_min\[2\]"):
        synthesize(plants, 1.0, limits=GainLimits(k_max=100.0, b_max=10.0, k_min=[1.0, 200.0]))
    with pytest.raises(TypeError, match="GainLimits"):
        synthesize(plants, 1.0, limits={"k_max": 1.0})
