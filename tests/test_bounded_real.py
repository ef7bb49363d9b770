"""KYP certificates of exact designs (`analysis.bounded_real`, `design.hinf.exact.kyp_certificate`).

References from outside the code under test:

* the round-off bound of the assembly against exact rational arithmetic (``fractions``) on the
  same doubles, with entries spread over twelve orders of magnitude;
* the verdict against SLICOT's ``ab13dd`` norm (python-control's routine) at levels 1 ± 1e-3 and
  1 ± 1e-6 times the norm (a certificate is found above, none can hold below);
* a KYP matrix found by cvxpy (an SDP, maximising the margin) on small random systems: its
  verdict agrees with the Riccati route's, and the check accepts cvxpy's P as well;
* the discrete KYP matrix against SLICOT's discrete norm, with P from scipy's own DARE;
* another machine, simulated: a stored certificate still holds on plants whose every entry is
  moved by one unit in the last place.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from fractions import Fraction

import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg

from impedance_synth.analysis import bounded_real as br
from impedance_synth.analysis.bounded_real import DESIGN_SAFETY, kyp_check, kyp_matrix, pose_certificates
from impedance_synth.analysis.hinf_norm import system_hinf_norm
from impedance_synth.design.hinf.exact import kyp_certificate
from impedance_synth.methods.build import build_problem
from impedance_synth.methods.schema import load_spec, parse_spec
from impedance_synth.opspace.plant import LinearPlant
from paths import PROBLEMS

#: Steps either side of the norm (relative).
NEAR, NEARER = 1e-3, 1e-6


def _stable(rng, n: int, m: int, p: int, shift: float = 0.3):
    A = rng.normal(size=(n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + shift) * np.eye(n)
    return A, rng.normal(size=(n, m)), rng.normal(size=(p, n))


def _plant(A, B, C) -> LinearPlant:
    """A LinearPlant whose closed loop with any gains is A itself (B1 = 0)."""
    n2 = A.shape[0]
    return LinearPlant(A, np.zeros((n2, n2 // 2)), B, C)


def _unit_gains(n2: int):
    return np.ones(n2 // 2), np.ones(n2 // 2)


def _check(plant: LinearPlant, cert, level, safety=br.SAFETY):
    k, b = _unit_gains(plant.A.shape[0])
    return kyp_check(plant.A, plant.B1, plant.B2, plant.C, k, b, cert[0], level, cert[1], safety=safety)


# ------------------------------------------------------------------------------- the round-off bound
def _exact(X) -> list:
    return [[Fraction(float(x)) for x in row] for row in np.atleast_2d(X)]


def _mm(X, Y):
    return [[sum(a * b for a, b in zip(row, col)) for col in zip(*Y)] for row in X]


def _exact_kyp(A, B1, B2, C, k, b, P, g, d, sampled):
    n = len(k)
    kb = [Fraction(float(x)) for x in np.concatenate([k, b])]
    A_, B1_ = _exact(A), _exact(B1)
    Acl = [[A_[i][j] - B1_[i][j % n] * kb[j] for j in range(2 * n)] for i in range(2 * n)]
    P_, B_, C_ = _exact(P), _exact(B2), _exact(C)
    T = lambda X: [list(r) for r in zip(*X)]  # noqa: E731
    g2, d_ = Fraction(float(g)) ** 2, Fraction(float(d))
    m = len(B_[0])
    if sampled:
        PA = _mm(P_, Acl)
        M11 = [[a - p + c for a, p, c in zip(r1, r2, r3)] for r1, r2, r3 in zip(_mm(T(Acl), PA), P_, _mm(T(C_), C_))]
        M12 = _mm(T(PA), B_)
        M22 = _mm(T(B_), _mm(P_, B_))
    else:
        F = _mm(T(Acl), P_)
        M11 = [[F[i][j] + F[j][i] + c for j, c in enumerate(r)] for i, r in enumerate(_mm(T(C_), C_))]
        M12 = _mm(P_, B_)
        M22 = [[Fraction(0)] * m for _ in range(m)]
    for i in range(2 * n):
        M11[i][i] += d_
    for i in range(m):
        M22[i][i] += d_ - g2
    top = [r1 + r2 for r1, r2 in zip(M11, M12)]
    bottom = [r1 + r2 for r1, r2 in zip(T(M12), M22)]
    return top + bottom


@pytest.mark.parametrize("sampled", [False, True])
@pytest.mark.parametrize("seed", [0, 1])
def test_the_assembly_bound_holds_against_exact_arithmetic(seed, sampled):
    rng = np.random.default_rng(seed)
    n, m, p = 2, 2, 3
    spread = lambda *s: rng.normal(size=s) * 10.0 ** rng.uniform(-6, 6, size=s)  # noqa: E731
    A, B1, B2, C = spread(2 * n, 2 * n), spread(2 * n, n), spread(2 * n, m), spread(p, 2 * n)
    k, b = 10.0 ** rng.uniform(-3, 3, n), 10.0 ** rng.uniform(-3, 3, n)
    X = spread(2 * n, 2 * n)
    P = X + X.T
    g, d = 0.37, 1e-5
    M, E = kyp_matrix(A, B1, B2, C, k, b, P, g, d, sampled=sampled)
    exact = _exact_kyp(A, B1, B2, C, k, b, P, g, d, sampled)
    err = np.array([[abs(Fraction(float(M[i, j])) - exact[i][j]) for j in range(M.shape[1])]
                    for i in range(M.shape[0])], dtype=object)
    assert all(err[i, j] <= Fraction(float(E[i, j])) for i in range(M.shape[0]) for j in range(M.shape[1]))
    # and the bound is of the order of the result's own rounding, not of |A||P|: a compensated sum
    scale = np.abs(M) + 1e-300
    assert np.max(E / scale) < 1e-13


# ------------------------------------------------------------------------------- verdicts and references
@pytest.mark.parametrize("seed", range(6))
def test_the_verdict_agrees_with_slycot(seed):
    rng = np.random.default_rng(10 + seed)
    A, B, C = _stable(rng, 6, 2, 3)
    plant = _plant(A, B, C)
    g = system_hinf_norm(A, B, C)
    k, b = _unit_gains(6)
    for above, below in ((1 + NEAR, 1 - NEAR), (1 + NEARER, 1 - NEARER)):
        cert = kyp_certificate(plant, k, b, g * above)
        assert cert is not None
        assert _check(plant, (cert.P, cert.delta), g * above, safety=DESIGN_SAFETY).holds
        # below the norm no P can certify: the found one fails, and none is proposed
        assert not _check(plant, (cert.P, cert.delta), g * below).kyp_holds
        assert kyp_certificate(plant, k, b, g * below) is None


def _cvxpy_kyp(A, B, C, level):
    """max t s.t. KYP(P, γ) ⪯ −tI, P ⪰ tI, P ⪯ I (a normalisation): the SDP's P and t."""
    n, m = B.shape
    P = cp.Variable((n, n), symmetric=True)
    t = cp.Variable()
    M = cp.bmat([[A.T @ P + P @ A + C.T @ C, P @ B], [B.T @ P, -level ** 2 * np.eye(m)]])
    prob = cp.Problem(cp.Maximize(t), [M << -t * np.eye(n + m), P >> t * np.eye(n), P << 1e3 * np.eye(n)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prob.solve(solver="CLARABEL")
    return P.value, float(t.value)


@pytest.mark.parametrize("seed", range(4))
def test_the_verdict_agrees_with_a_cvxpy_kyp_solve(seed):
    rng = np.random.default_rng(20 + seed)
    A, B, C = _stable(rng, 4, 2, 2, shift=0.5)
    plant = _plant(A, B, C)
    g = system_hinf_norm(A, B, C)
    k, b = _unit_gains(4)
    for level, feasible in ((1.05 * g, True), (0.95 * g, False)):
        P, t = _cvxpy_kyp(A, B, C, level)
        assert (t > 1e-7) is feasible
        assert (kyp_certificate(plant, k, b, level) is not None) is feasible
        if feasible:
            # the SDP's P, an independent certificate, passes the check with a quarter of its margin
            Ps = 0.5 * (P + P.T)
            assert _check(plant, (Ps, 0.25 * t), level).holds


@pytest.mark.parametrize("seed", range(4))
def test_the_discrete_kyp_matrix_agrees_with_slycot(seed):
    rng = np.random.default_rng(30 + seed)
    n, m, p = 6, 2, 3
    Phi = rng.normal(size=(n, n))
    Phi *= 0.9 / np.max(np.abs(np.linalg.eigvals(Phi)))
    G, C = rng.normal(size=(n, m)), rng.normal(size=(p, n))
    g = system_hinf_norm(Phi, G, C, sample_time=1.0)
    k, b = _unit_gains(n)
    B1 = np.zeros((n, n // 2))
    lev = g * (1 + NEAR)
    # ε below (γ² − ‖G‖²) / ‖(zI − Φ)⁻¹Γ‖²: the regularised DARE then has a stabilising solution
    eps = 0.5 * (lev ** 2 - g ** 2) / system_hinf_norm(Phi, G, np.eye(n), sample_time=1.0) ** 2
    X = scipy.linalg.solve_discrete_are(Phi, G, C.T @ C + eps * np.eye(n), -lev ** 2 * np.eye(m))
    X = 0.5 * (X + X.T)
    M, _ = kyp_matrix(Phi, B1, G, C, k, b, X, lev, 0.0, sampled=True)
    delta = 0.25 * -np.linalg.eigvalsh(M)[-1]
    assert kyp_check(Phi, B1, G, C, k, b, X, lev, delta, sampled=True).holds
    assert not kyp_check(Phi, B1, G, C, k, b, X, g * (1 - NEAR), delta, sampled=True).kyp_holds


def test_a_sampled_design_has_certificates_at_its_gamma():
    spec, base = load_spec(PROBLEMS / "larby_two_link_gamma10.yaml")
    plants = build_problem(spec, base).plants
    k, b = np.array([50.0, 80.0]), np.array([3.0, 4.0])
    h = 0.01
    from impedance_synth.analysis.sampled import discrete_hinf_norm

    K = np.hstack([np.diag(k), np.diag(b)])
    norms = [discrete_hinf_norm(P, K, h) for P in plants]
    level = 1.01 * max(norms)
    certs = [kyp_certificate(P, k, b, level, sample_time=h) for P in plants]
    assert all(c is not None for c in certs)
    checks = pose_certificates(plants, k, b, [(c.P, c.delta) for c in certs], level, sample_time=h)
    assert all(c.holds for c in checks)
    worst = int(np.argmax(norms))
    below = pose_certificates(plants, k, b, [(c.P, c.delta) for c in certs], 0.99 * max(norms), sample_time=h)
    assert not below[worst].kyp_holds


def test_malformed_certificates_fail_with_a_reason():
    rng = np.random.default_rng(3)
    A, B, C = _stable(rng, 4, 2, 2)
    plant = _plant(A, B, C)
    g = system_hinf_norm(A, B, C)
    cert = kyp_certificate(plant, *_unit_gains(4), 1.1 * g)
    P = cert.P.copy()
    P[0, 1] *= 1.0 + 1e-15 if P[0, 1] else 1.0
    P[0, 1] += 1e-300
    assert _check(plant, (P, cert.delta), 1.1 * g).why == "P is not symmetric"
    assert _check(plant, (cert.P, -cert.delta), 1.1 * g).why.startswith("δ")
    assert not _check(plant, (-cert.P, cert.delta), 1.1 * g).P_holds  # not positive definite
    assert not _check(plant, (cert.P, 1e6 * cert.delta), 1.1 * g).kyp_holds  # a margin it does not have


# ------------------------------------------------------------------------------- another machine
def test_a_certificate_survives_round_off_level_changes_of_the_plants():
    """What another BLAS does to the rebuilt plants (moves entries by an ulp or so) cannot flip a
    stored certificate: the design keeps only certificates that pass with DESIGN_SAFETY."""
    spec, base = load_spec(PROBLEMS / "larby_iiwa14_gamma10.yaml")
    data = spec.model_dump(mode="json")
    plants = build_problem(parse_spec(data), base).plants
    k = np.array([300.0, 200.0, 250.0, 50.0, 20.0, 100.0, 5.0])
    b = np.array([40.0, 30.0, 35.0, 20.0, 2.0, 10.0, 0.5])
    K = np.hstack([np.diag(k), np.diag(b)])
    level = 1.001 * system_hinf_norm(plants[0].A - plants[0].B1 @ K, plants[0].B2, plants[0].C)
    cert = kyp_certificate(plants[0], k, b, level)
    assert cert is not None
    assert pose_certificates(plants[:1], k, b, [(cert.P, cert.delta)], level, safety=DESIGN_SAFETY)[0].holds
    rng = np.random.default_rng(0)
    for _ in range(5):
        f = lambda X: X * (1 + 2.0 ** -52 * rng.choice([-1.0, 0.0, 1.0], size=X.shape))  # noqa: E731
        P = plants[0]
        moved = replace(P, A=f(P.A), B1=f(P.B1), B2=f(P.B2), C=f(P.C))
        assert pose_certificates([moved], k, b, [(cert.P, cert.delta)], level)[0].holds
