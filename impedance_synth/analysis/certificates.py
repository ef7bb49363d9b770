"""Independent re-checks of H∞ designs (Larby & Forni): never take a solver's word alone.

* :func:`hinf_norm` — closed-loop H∞ norm from ``F_d`` to ``y`` at a pose, by python-control
  (slycot's ``ab13dd``); :func:`hinf_norm_hamiltonian` — the same by a Boyd–Balakrishnan
  level-set iteration on a Hamiltonian matrix, in numpy only, as a second opinion.
* :func:`check_lmi_certificate` — re-assembles ``M̄`` of eq. (8) from the returned ``Q, L``
  and checks its eigenvalues, the sparsity of LMI 2 and the signs of Lemma 1.
* :func:`is_positive_real` — passivity of the linearised closed loop at the co-located port
  ``F_d → ż_d``, by a KYP LMI and on a frequency grid.
* :func:`verify_gains`, :func:`verify_design` — reports that gather all of the above, with
  the LMI bound γ and the true worst-case norm side by side.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np

from impedance_synth.core.validate import as_matrix
from impedance_synth.design.hinf import HinfDesign, lmi_gamma, lmi_matrix
from impedance_synth.opspace.plant import LinearPlant
from impedance_synth.core.errors import DimensionError, InputError, InputTypeError
from impedance_synth.core.claims import Claim, _all_hold
from impedance_synth.analysis.hinf_norm import _check_K, hinf_norm
from impedance_synth.analysis.sampled import discrete_hinf_norm, sampled_lmi_matrix, spectral_radius

__all__ = [
    "Claim",
    "LmiCertificateCheck",
    "PassivityCheck",
    "GainReport",
    "DesignReport",
    "check_lmi_certificate",
    "is_positive_real",
    "verify_gains",
    "verify_design",
]

#: Eigenvalues of the Jacobi-scaled ``S M̄ S`` must be below ``-EIG_RTOL·‖S M̄ S‖₂`` to count as
#: negative (round-off floor; see :func:`check_lmi_certificate`).
EIG_RTOL = 1e-12
#: Off-diagonal entries of the diagonal blocks of Q, L (relative to their largest entry).
STRUCTURE_RTOL = 1e-9
#: Off-diagonal entries of K1, K2 relative to the largest diagonal entry of K.
GAIN_DIAG_RTOL = 1e-8
#: Passivity is checked for ``G + δI`` with ``δ = PASSIVITY_RTOL · max_ω ‖G(jω)‖₂``.
PASSIVITY_RTOL = 1e-6
#: Violation of the KYP LMI allowed in the numpy re-check, relative to ``‖P‖‖A‖``.
KYP_RTOL = 1e-9
#: Relative tolerance of ``‖K_design − L Q⁻¹‖`` in :func:`verify_design`.
CONSISTENCY_RTOL = 1e-8
#: Relative slack of "true norm ≤ smallest γ certified by Q, L" (accuracy of the norm).
NORM_VS_LMI_RTOL = 1e-6


# --------------------------------------------------------------------------------------------
# Result types
# --------------------------------------------------------------------------------------------


def _jsonable(v):
    """Plain Python types for JSON (floats stay floats, inf and nan included)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return v.item()
    if isinstance(v, list):
        return [_jsonable(x) for x in v]
    return v


def _claims_text(title: str, claims: list[Claim]) -> str:
    return "\n".join([title] + [f"  {c}" for c in claims])


@dataclass
class LmiCertificateCheck:
    """Outcome of :func:`check_lmi_certificate`.

    Attributes
    ----------
    passed : bool
        Every claim holds.
    claims : list of Claim
    max_eig : ndarray, shape (n_poses,)
        Largest eigenvalue of ``M̄(P_i, γ, Q, L)`` per pose (must be < 0).
    min_eig_Q : float
        Smallest eigenvalue of Q (must be > 0).
    gamma : float
        The γ that was checked.
    gamma_lmi : float
        Smallest γ that these ``Q, L`` certify (``max_i`` of :func:`lmi_gamma`).
    K : ndarray, shape (N, 2N)
        ``L Q⁻¹``, recomputed.
    k, b : ndarray, shape (N,), or None
        Diagonals of K1 and K2 (structure "diagonal").
    offdiag_rel : float or None
        Largest off-diagonal entry of K1, K2 relative to the largest diagonal entry.
    """

    passed: bool
    claims: list[Claim]
    max_eig: np.ndarray
    min_eig_Q: float
    gamma: float
    gamma_lmi: float
    K: np.ndarray
    k: np.ndarray | None = None
    b: np.ndarray | None = None
    offdiag_rel: float | None = None

    def summary(self) -> str:
        return _claims_text(f"LMI certificate at γ = {self.gamma:.6g}: {'passed' if self.passed else 'FAILED'}",
                            self.claims)

    def to_dict(self) -> dict:
        """JSON-ready dict (lists and floats)."""
        return {
            "passed": self.passed, "claims": [c.to_dict() for c in self.claims],
            "max_eig": _jsonable(self.max_eig), "min_eig_Q": self.min_eig_Q, "gamma": self.gamma,
            "gamma_lmi": self.gamma_lmi, "K": _jsonable(self.K), "k": _jsonable(self.k), "b": _jsonable(self.b),
            "offdiag_rel": self.offdiag_rel,
        }


@dataclass
class PassivityCheck:
    """Outcome of :func:`is_positive_real` at one pose.

    Attributes
    ----------
    passive : bool
        Both verdicts hold (frequency domain and, if run, KYP).
    stable : bool
        All closed-loop poles in the open left half-plane.
    frequency : bool
        Stable and ``λ_min(G(jω) + G(jω)ᴴ) ≥ −2δ`` on the grid.
    kyp : bool or None
        A KYP certificate P was found and re-checked; ``None`` if not run.
    freq_min_eig : float
        ``min_ω λ_min(G(jω) + G(jω)ᴴ)`` on the grid, in (m/s)/N (or rad/s per N·m).
    omega_at_min : float
        Frequency of that minimum, rad/s.
    freq_scale : float
        ``max_ω ‖G(jω)‖₂`` on the grid, same units as ``freq_min_eig``.
    delta : float
        The shift δ of both verdicts (``G + δI`` is checked), same units.
    kyp_status : str
        cvxpy status of the KYP feasibility problem ("optimal", "infeasible", "solver_error",
        "not_run").
    P : ndarray, shape (2N, 2N), or None
        The KYP storage matrix, ``V = xᵀ P x``.
    """

    passive: bool
    stable: bool
    frequency: bool
    kyp: bool | None
    freq_min_eig: float
    omega_at_min: float
    freq_scale: float
    delta: float = 0.0
    kyp_status: str = "not_run"
    P: np.ndarray | None = None

    def to_dict(self) -> dict:
        """JSON-ready dict, without the matrix P."""
        return {
            "passive": self.passive, "stable": self.stable, "frequency": self.frequency, "kyp": self.kyp,
            "freq_min_eig": self.freq_min_eig, "omega_at_min": self.omega_at_min, "freq_scale": self.freq_scale,
            "delta": self.delta, "kyp_status": self.kyp_status,
        }


class _PerPoseNorms:
    """``hinf_norms``: the per-pose H∞ norms of a report (its ``norms``)."""

    norms: np.ndarray

    @property
    def hinf_norms(self) -> np.ndarray:
        return self.norms


@dataclass
class GainReport(_PerPoseNorms):
    """Outcome of :func:`verify_gains`.

    Attributes
    ----------
    passed : bool
        Every claim holds.
    claims : list of Claim
    norms : ndarray, shape (n_poses,)
        Closed-loop H∞ norm from ``F_d`` to ``y`` per pose (inf if unstable).
    worst_norm : float
        ``max(norms)``: the true worst-case L2 gain of the linearisations.
    gamma : float or None
        The bound that was checked (the LMI bound for a design).
    labels : list of str
    K : ndarray, shape (N, 2N)
    passivity : list of PassivityCheck
        One per pose.
    sample_time : float or None
        Sample time h (s) of the zero-order-hold controller that was checked, if any.
    spectral_radii : ndarray, shape (n_poses,), or None
        Spectral radius of the sampled closed loop per pose (< 1: stable at that rate).
    discrete_norms : ndarray, shape (n_poses,), or None
        ℓ2 gain of the sampled closed loop per pose (inf if unstable at that rate).
    """

    passed: bool
    claims: list[Claim]
    norms: np.ndarray
    worst_norm: float
    gamma: float | None
    labels: list[str]
    K: np.ndarray
    passivity: list[PassivityCheck] = field(default_factory=list)
    sample_time: float | None = None
    spectral_radii: np.ndarray | None = None
    discrete_norms: np.ndarray | None = None

    def summary(self) -> str:
        g = "—" if self.gamma is None else f"{self.gamma:.6g}"
        verdict = "passed" if self.passed else "FAILED"
        head = f"gains: γ bound {g}, true worst-case H∞ norm {self.worst_norm:.6g}: {verdict}"
        rows = [f"  {lab or i}: ‖·‖∞ = {nrm:.6g}" for i, (lab, nrm) in enumerate(zip(self.labels, self.norms))]
        return "\n".join([_claims_text(head, self.claims)] + rows)

    def to_dict(self) -> dict:
        """JSON-ready dict (lists and floats; inf marks an unstable pose)."""
        d = {
            "passed": self.passed, "claims": [c.to_dict() for c in self.claims], "gamma": self.gamma,
            "worst_norm": self.worst_norm, "hinf_norms": _jsonable(self.norms), "labels": list(self.labels),
            "K": _jsonable(self.K), "passivity": [c.to_dict() for c in self.passivity],
        }
        if self.sample_time is not None:
            d.update(sample_time=self.sample_time, spectral_radii=_jsonable(self.spectral_radii),
                     discrete_norms=_jsonable(self.discrete_norms))
        return d


@dataclass
class DesignReport(_PerPoseNorms):
    """Outcome of :func:`verify_design`: certificate re-check plus the gains' true norms.

    Attributes
    ----------
    passed : bool
        Every claim holds.
    claims : list of Claim
        Certificate claims, then gain claims.
    gamma : float
        The LMI bound of the design.
    gamma_lmi : float
        Smallest γ that the design's ``Q, L`` certify.
    worst_norm : float
        True worst-case closed-loop H∞ norm over the poses (``≤ gamma_lmi`` for a valid
        certificate; usually well below, LMI 2 being conservative).
    norms : ndarray, shape (n_poses,)
    certificate : LmiCertificateCheck
    gains : GainReport
    """

    passed: bool
    claims: list[Claim]
    gamma: float
    gamma_lmi: float
    worst_norm: float
    norms: np.ndarray
    certificate: LmiCertificateCheck
    gains: GainReport

    def summary(self) -> str:
        head = (f"design: LMI bound γ = {self.gamma:.6g} (Q, L certify down to {self.gamma_lmi:.6g}), "
                f"true worst-case H∞ norm {self.worst_norm:.6g}: {'passed' if self.passed else 'FAILED'}")
        return _claims_text(head, self.claims)

    def to_dict(self) -> dict:
        """JSON-ready dict (lists and floats)."""
        return {
            "passed": self.passed, "claims": [c.to_dict() for c in self.claims], "gamma": self.gamma,
            "gamma_lmi": self.gamma_lmi, "worst_norm": self.worst_norm, "hinf_norms": _jsonable(self.norms),
            "certificate": self.certificate.to_dict(), "gains": self.gains.to_dict(),
        }


# --------------------------------------------------------------------------------------------
# Norms
# --------------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------------
# LMI certificate
# --------------------------------------------------------------------------------------------


def _offdiag_max(X: np.ndarray) -> float:
    return float(np.max(np.abs(X - np.diag(np.diag(X))))) if X.size else 0.0


def check_lmi_certificate(
    plants: Sequence[LinearPlant],
    gamma: float,
    Q,
    L,
    structure: str = "diagonal",
    margin: float = 0.0,
    sample_time: float | None = None,
) -> LmiCertificateCheck:
    """Re-check an LMI 1 / LMI 2 certificate ``(γ, Q, L)`` with numpy (Larby & Forni §IV).

    Parameters
    ----------
    plants : sequence of LinearPlant
        The linearisations of eq. (7).
    gamma : float
        The bound γ > 0.
    Q : array_like, shape (2N, 2N)
    L : array_like, shape (N, 2N)
    structure : {"diagonal", "full"}
        "diagonal" adds the checks of LMI 2 and Lemma 1.
    margin : float
        Required strictness: ``λ_max(M̄_i) < −margin`` and ``λ_min(Q) > margin``.  Whatever
        the margin, the largest eigenvalue of the Jacobi-scaled ``S M̄_i S``
        (``S = diag(|M̄_jj|)^(−1/2)``, a congruence that keeps definiteness) must be below
        ``−EIG_RTOL·‖S M̄_i S‖₂`` (round-off).  Use
        0 to check the theorem's strict inequalities; a solver's own margin ε is met only to
        the solver's tolerance.
    sample_time : float, optional
        Sample time h (s) of a zero-order-hold controller: M̄ is then the sampled-data LMI
        (:func:`impedance_synth.analysis.sampled.sampled_lmi_matrix`, assembled from
        python-control's discretisation).

    Returns
    -------
    LmiCertificateCheck
        Claims: Q symmetric, Q ≻ 0, M̄(P_i) ≺ 0 at every pose and, for "diagonal", the five
        blocks diagonal, Q12 ≺ 0, L1, L2 ≻ 0, K = L Q⁻¹ block-diagonal with k, b > 0.
    """
    plants = list(plants)
    if not plants:
        raise InputError("plants must hold at least one LinearPlant, got an empty sequence")
    if structure not in ("diagonal", "full"):
        raise InputError(f"structure must be 'diagonal' or 'full', got {structure!r}")
    g = float(gamma)
    if not (math.isfinite(g) and g > 0.0):
        raise InputError(f"gamma must be a positive finite number, got {gamma!r}")
    n = plants[0].n
    Q = as_matrix("Q", Q, (2 * n, 2 * n))
    L = as_matrix("L", L, (n, 2 * n))
    claims: list[Claim] = []

    asym = float(np.max(np.abs(Q - Q.T)))
    qscale = float(np.max(np.abs(Q))) or 1.0
    claims.append(Claim("Q symmetric", asym <= STRUCTURE_RTOL * qscale, f"max |Q − Qᵀ| = {asym:.3g}"))
    Qs = 0.5 * (Q + Q.T)
    min_eig_Q = float(np.linalg.eigvalsh(Qs)[0])
    claims.append(Claim("Q ≻ 0", min_eig_Q > margin, f"λ_min(Q) = {min_eig_Q:.6g}"))

    max_eig = np.empty(len(plants))
    ok = True
    worst = 0
    for i, P in enumerate(plants):
        M = lmi_matrix(P, g, Qs, L) if sample_time is None else sampled_lmi_matrix(P, g, Qs, L, sample_time)
        M = 0.5 * (M + M.T)
        lam = np.linalg.eigvalsh(M)
        max_eig[i] = lam[-1]
        # Round-off is judged on the Jacobi-scaled S M̄ S, S = diag(|M̄_jj|)^(-1/2): a congruence,
        # so M̄ ≺ 0 ⇔ S M̄ S ≺ 0, with every block on one scale whatever the size of Q and L.
        d = np.sqrt(np.abs(np.diag(M)))
        d[d == 0.0] = 1.0
        lam_s = np.linalg.eigvalsh(M / np.outer(d, d))
        if not (lam[-1] < -margin and lam_s[-1] < -EIG_RTOL * float(np.max(np.abs(lam_s)))):
            ok = False
        if max_eig[i] > max_eig[worst]:
            worst = i
    lab = plants[worst].label or f"pose {worst + 1}"
    name = "M̄(P_i, γ, Q, L) ≺ 0 at every pose" if sample_time is None else (
        "sampled-data M̄_d(P_i, γ, Q, L) ≺ 0 at every pose")
    claims.append(Claim(name, ok, f"max λ_max = {max_eig[worst]:.6g} at {lab} (γ = {g:.6g}, margin {margin:g})"))
    if sample_time is None:
        gamma_lmi = max(lmi_gamma(P, Qs, L) for P in plants)
    else:
        gamma_lmi = max(_sampled_gamma(P, Qs, L, sample_time) for P in plants)

    try:
        K = np.linalg.solve(Qs, L.T).T
    except np.linalg.LinAlgError:
        K = np.full((n, 2 * n), np.nan)
    k = b = None
    offdiag_rel = None
    if structure == "diagonal":
        blocks = {"Q11": Q[:n, :n], "Q12": Q[:n, n:], "Q22": Q[n:, n:], "L1": L[:, :n], "L2": L[:, n:]}
        scale = max(qscale, float(np.max(np.abs(L))) or 1.0)
        off = {name: _offdiag_max(X) for name, X in blocks.items()}
        worst_block = max(off, key=off.get)
        claims.append(Claim("Q11, Q12, Q22, L1, L2 diagonal", off[worst_block] <= STRUCTURE_RTOL * scale,
                            f"largest off-diagonal entry {off[worst_block]:.3g} in {worst_block}"))
        q12, l1, l2 = np.diag(blocks["Q12"]), np.diag(blocks["L1"]), np.diag(blocks["L2"])
        claims.append(Claim("Q12 ≺ 0", bool(np.max(q12) < -margin), f"max diag(Q12) = {np.max(q12):.6g}"))
        lmin = float(min(np.min(l1), np.min(l2)))
        claims.append(Claim("L1, L2 ≻ 0", lmin > margin, f"min diag(L1, L2) = {lmin:.6g}"))
        K1, K2 = K[:, :n], K[:, n:]
        k, b = np.diag(K1).copy(), np.diag(K2).copy()
        dscale = float(max(np.max(np.abs(k)), np.max(np.abs(b)))) if np.all(np.isfinite(K)) else math.nan
        offdiag_rel = max(_offdiag_max(K1), _offdiag_max(K2)) / dscale if dscale > 0 else math.inf
        claims.append(Claim("K = L Q⁻¹ = [diag(k) diag(b)]", bool(offdiag_rel <= GAIN_DIAG_RTOL),
                            f"off-diagonal of K1, K2 relative to diagonal = {offdiag_rel:.3g}"))
        pos = bool(np.all(k > 0) and np.all(b > 0))
        claims.append(Claim("k > 0 and b > 0 (Lemma 1)", pos,
                            f"min k = {np.min(k):.6g}, min b = {np.min(b):.6g}"))
    return LmiCertificateCheck(
        passed=_all_hold(claims),
        claims=claims,
        max_eig=max_eig,
        min_eig_Q=min_eig_Q,
        gamma=g,
        gamma_lmi=gamma_lmi,
        K=K,
        k=k,
        b=b,
        offdiag_rel=offdiag_rel,
    )


def _sampled_gamma(plant: LinearPlant, Q: np.ndarray, L: np.ndarray, h: float) -> float:
    """Smallest γ with ``−M_d(γ) ≺ 0``: ``M_d = [[W, G], [Gᵀ, γI]]`` is positive definite iff
    ``W ≻ 0`` and ``γ > λ_max(Gᵀ W⁻¹ G)`` (Schur complement); inf when W is not definite."""
    n2 = Q.shape[0]
    M1 = -sampled_lmi_matrix(plant, 1.0, Q, L, h)
    W = M1[: 2 * n2, : 2 * n2]
    G = M1[: 2 * n2, 2 * n2:]
    try:
        U = np.linalg.cholesky(0.5 * (W + W.T))
    except np.linalg.LinAlgError:
        return math.inf
    Y = np.linalg.solve(U, G)
    return float(np.linalg.norm(Y, 2) ** 2)


# --------------------------------------------------------------------------------------------
# Passivity
# --------------------------------------------------------------------------------------------


def _port(plant: LinearPlant) -> tuple[np.ndarray, np.ndarray]:
    """Output matrix of ``ż_d`` and the disturbance input, from the structure of eq. (7).

    ``B1 = [0; Λ⁻¹]`` and ``B2 = [0; Λ⁻¹ Tᵀ]`` with ``T = J_d J_c⁻¹``, so ``Tᵀ = Λ B2_lower``
    and ``ż_d = T ż_c``: the port output is ``[0, T] x``.
    """
    n = plant.n
    B1u, B1l = plant.B1[:n], plant.B1[n:]
    B2u, B2l = plant.B2[:n], plant.B2[n:]
    tiny = 1e-12 * max(1.0, float(np.max(np.abs(plant.B1))), float(np.max(np.abs(plant.B2))))
    if np.max(np.abs(B1u)) > tiny or np.max(np.abs(B2u)) > tiny:
        raise InputError(
            "is_positive_real needs the mechanical structure of eq. (7): the upper N rows of B1 and B2 "
            f"must be zero (plant {plant.label!r})"
        )
    Lam = np.linalg.inv(B1l)
    T = (Lam @ B2l).T
    Cp = np.hstack([np.zeros((plant.n_inputs, n)), T])
    return Cp, plant.B2


def _kyp(A: np.ndarray, B: np.ndarray, C: np.ndarray, delta: float, solver: str):
    """KYP LMI of ``G + δI``: find P ⪰ 0 with [[AᵀP + PA, PB − Cᵀ], [BᵀP − C, −2δI]] ⪯ 0.

    Returns (verdict, cvxpy status, P).  The P found is re-checked with numpy: the KYP matrix
    may exceed 0 by at most ``KYP_RTOL`` relative to ``‖P‖‖A‖``, and P by as much below 0.
    """
    nx, m = B.shape
    P = cp.Variable((nx, nx), symmetric=True)
    kyp = cp.bmat([[A.T @ P + P @ A, P @ B - C.T], [B.T @ P - C, -2.0 * delta * np.eye(m)]])
    prob = cp.Problem(cp.Minimize(0), [P >> 0, kyp << 0])
    try:
        prob.solve(solver=solver)
    except cp.error.SolverError:
        return False, "solver_error", None
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or P.value is None:
        return False, str(prob.status), None
    Pv = 0.5 * (P.value + P.value.T)
    Mv = np.block([[A.T @ Pv + Pv @ A, Pv @ B - C.T], [B.T @ Pv - C, -2.0 * delta * np.eye(m)]])
    scale = max(float(np.linalg.norm(Pv, 2)) * float(np.linalg.norm(A, 2)), float(np.linalg.norm(C, 2)))
    ok = np.linalg.eigvalsh(Mv)[-1] <= KYP_RTOL * scale and np.linalg.eigvalsh(Pv)[0] >= -KYP_RTOL * scale
    return bool(ok), str(prob.status), Pv


def _kyp_physical(plant: LinearPlant, K: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray):
    """KYP certificate from the physical storage of Theorem 1, checked with numpy.

    For ``K = [K1 K2]`` with K1, K2 symmetric, the storage ``½ z̃ᵀ K1 z̃ + ½ żᵀ Λ ż`` is
    ``½ xᵀ P x`` with ``P = blkdiag(K1, Λ)``; for the closed loop of eq. (7) it gives
    ``AᵀP + PA = blkdiag(0, −2 K2)`` and ``P B = Cᵀ`` (KYP with D = 0).  The three conditions
    are evaluated on the actual matrices (no solver), each within ``KYP_RTOL`` of its scale;
    when one fails, :func:`is_positive_real` falls back to the KYP LMI in cvxpy.

    Returns (verdict, status, P).
    """
    n = plant.n
    K1, K2 = K[:, :n], K[:, n:]
    if not (np.allclose(K1, K1.T, rtol=0, atol=KYP_RTOL * np.max(np.abs(K1)))
            and np.allclose(K2, K2.T, rtol=0, atol=KYP_RTOL * max(np.max(np.abs(K2)), 1e-300))):
        return False, "physical storage: K1, K2 not symmetric", None
    Lam = np.linalg.inv(plant.B1[n:])
    P = np.block([[0.5 * (K1 + K1.T), np.zeros((n, n))], [np.zeros((n, n)), 0.5 * (Lam + Lam.T)]])
    scale = float(np.linalg.norm(P, 2)) * float(np.linalg.norm(A, 2))
    lam_P = np.linalg.eigvalsh(P)[0]
    lam_D = np.linalg.eigvalsh(A.T @ P + P @ A)[-1]
    dev = float(np.max(np.abs(P @ B - C.T)))
    ok = lam_P > 0 and lam_D <= KYP_RTOL * scale and dev <= KYP_RTOL * max(float(np.max(np.abs(C))), 1e-300) * 10
    status = "physical storage blkdiag(K1, Λ)" if ok else "physical storage rejected"
    return bool(ok), status, P if ok else None


def is_positive_real(
    plant: LinearPlant,
    K,
    *,
    omega: np.ndarray | None = None,
    n_omega: int = 400,
    kyp: bool = True,
    solver: str = "CVXOPT",
    physical: bool = True,
) -> PassivityCheck:
    """Passivity of the linearised closed loop at the co-located port ``F_d → ż_d``.

    The transfer matrix is ``G(s) = T (Λ s² + K2 s + K1)⁻¹ s Tᵀ`` in the plant's coordinates
    (Larby & Forni eq. (7)); it is built as ``(A − B1 K, B2, [0, T], 0)`` from the plant, with
    ``Λ = (B1_lower)⁻¹`` and ``Tᵀ = Λ B2_lower``.  Theorem 1 predicts passivity for
    ``K = [diag(k) diag(b)]`` with ``k, b > 0`` (storage ``½ż_cᵀ Λ ż_c + ½ z̃_cᵀ K1 z̃_c``).

    G is positive real but not strictly (``G(0) = 0`` and ``G(∞) = 0`` for a velocity port),
    so its KYP LMI has no interior and interior-point solvers fail on it.  Both verdicts are
    therefore stated for ``G + δI`` with ``δ = PASSIVITY_RTOL · max_ω ‖G(jω)‖₂``, i.e.
    "passive up to δ":

    * KYP: first the physical storage ``P = blkdiag(K1, Λ)`` of Theorem 1, checked with numpy
      (:func:`_kyp_physical`; exact for symmetric K1, K2); otherwise find ``P ⪰ 0`` with ``[[AᵀP + PA, PB − Cᵀ], [BᵀP − C, −2δI]] ⪯ 0`` (the KYP LMI
      with ``D = δI``, strictly feasible for a passive G) in cvxpy, then re-check P with numpy;
    * frequency domain: closed loop stable and ``λ_min(G(jω) + G(jω)ᴴ) ≥ −2δ`` on a
      logarithmic grid.

    Parameters
    ----------
    plant : LinearPlant
        Linearisation with ``B1 = [0; Λ⁻¹]``, ``B2 = [0; Λ⁻¹ Tᵀ]``.
    K : array_like, shape (N, 2N)
        State feedback.
    omega : array_like, optional
        Frequency grid, rad/s.  Default: ``n_omega`` points from 1e-3 × the slowest to 1e3 ×
        the fastest closed-loop pole modulus.
    n_omega : int
        Size of the default grid.
    kyp : bool
        Also run the KYP LMI.
    solver : str
        cvxpy solver of the KYP LMI (CVXOPT was the most reliable on it).
    physical : bool
        Try the physical storage of Theorem 1 before the KYP LMI (False: LMI only).

    Returns
    -------
    PassivityCheck
    """
    K = _check_K(plant, K)
    Cp, B = _port(plant)
    A = plant.A - plant.B1 @ K
    poles = np.linalg.eigvals(A)
    stable = bool(np.all(poles.real < 0.0))
    if omega is None:
        mags = np.abs(poles)
        mags = mags[mags > 0]
        lo = 1e-3 * (float(np.min(mags)) if mags.size else 1.0)
        hi = 1e3 * (float(np.max(mags)) if mags.size else 1.0)
        omega = np.logspace(np.log10(lo), np.log10(hi), int(n_omega))
    omega = np.asarray(omega, dtype=float).ravel()
    nx = A.shape[0]
    # G(jω) = Cp (jωI − A)⁻¹ B on the whole grid at once (batched solve, eigvalsh and svd).
    G = Cp @ np.linalg.solve(1j * omega[:, None, None] * np.eye(nx) - A, np.broadcast_to(B, (omega.size,) + B.shape))
    lam = np.linalg.eigvalsh(G + np.conj(np.swapaxes(G, 1, 2)))[:, 0]
    i_min = int(np.argmin(lam))
    fmin, wmin = float(lam[i_min]), float(omega[i_min])
    fscale = float(np.max(np.linalg.norm(G, 2, axis=(1, 2))))
    delta = PASSIVITY_RTOL * max(fscale, np.finfo(float).tiny)
    frequency = stable and fmin >= -2.0 * delta
    kyp_ok, kyp_status, P = (None, "not_run", None)
    if kyp:
        kyp_ok = False
        if physical:
            kyp_ok, kyp_status, P = _kyp_physical(plant, K, A, B, Cp)
        if not kyp_ok:
            kyp_ok, kyp_status, P = _kyp(A, B, Cp, delta, solver)
    passive = frequency and (kyp_ok is None or kyp_ok)
    return PassivityCheck(
        passive=bool(passive), stable=stable, frequency=bool(frequency), kyp=kyp_ok, freq_min_eig=fmin,
        omega_at_min=wmin, freq_scale=fscale, delta=delta, kyp_status=kyp_status, P=P,
    )


# --------------------------------------------------------------------------------------------
# Reports
# --------------------------------------------------------------------------------------------


def _check_plants(plants) -> list[LinearPlant]:
    if isinstance(plants, LinearPlant):
        plants = [plants]
    plants = list(plants)
    if not plants:
        raise InputError("plants must hold at least one LinearPlant, got an empty sequence")
    for i, P in enumerate(plants):
        if not isinstance(P, LinearPlant):
            raise InputTypeError(f"plants[{i}] must be a LinearPlant, got {type(P).__name__}")
        if (P.n, P.n_inputs, P.n_outputs) != (plants[0].n, plants[0].n_inputs, plants[0].n_outputs):
            raise DimensionError(
                f"Incompatible dimensions of plants[{i}]: expected (N, m, p) = "
                f"{(plants[0].n, plants[0].n_inputs, plants[0].n_outputs)}, got {(P.n, P.n_inputs, P.n_outputs)}"
            )
    return plants


def _gain_vector(name: str, v, n: int) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError) as e:
        raise InputError(f"{name} must be a vector of numbers, got {v!r}") from e
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise DimensionError(f"Incompatible dimensions of {name}: expected ({n},), got {a.shape}")
    return a


def _pose_name(labels: list[str], i: int) -> str:
    return labels[i] or f"pose {i + 1}"


def _check_norms(plants, K, gamma, *, passivity: bool, passivity_required: bool, kyp: bool,
                 sample_time: float | None = None) -> GainReport:
    claims: list[Claim] = []
    labels = [P.label for P in plants]
    finite = bool(np.all(np.isfinite(K)))
    norms = np.full(len(plants), math.nan)
    checks: list[PassivityCheck] = []
    sampled = sample_time is not None
    if finite:
        norms = np.array([hinf_norm(P, K) for P in plants])
        rates = [float(np.max(np.linalg.eigvals(P.A - P.B1 @ K).real)) for P in plants]
        iw = int(np.argmax(rates))
        claims.append(Claim("closed loop stable at every pose", bool(np.all(np.isfinite(norms))),
                            f"largest pole real part {rates[iw]:.6g} 1/s at {_pose_name(labels, iw)}"))
    worst = float(np.max(norms)) if finite else math.nan
    if gamma is not None:
        iw = int(np.nanargmax(norms)) if finite and not np.all(np.isnan(norms)) else 0
        holds = finite and bool(np.all(norms <= gamma))
        name = "‖F_d → y‖∞ ≤ γ at every pose" + (" (continuous time; γ bounds the sampled loop)" if sampled else "")
        claims.append(Claim(name, holds,
                            f"worst {worst:.6g} at {_pose_name(labels, iw)} vs γ = {gamma:.6g} "
                            f"(ratio {worst / gamma:.3g})", required=not sampled))
    radii = dnorms = None
    if sampled:
        rate = 1.0 / sample_time
        if finite:
            radii = np.array([spectral_radius(P, K, sample_time) for P in plants])
            dnorms = np.array([discrete_hinf_norm(P, K, sample_time) for P in plants])
        else:
            radii = dnorms = np.full(len(plants), math.nan)
        ir = int(np.nanargmax(radii)) if not np.all(np.isnan(radii)) else 0
        claims.append(Claim(f"sampled loop stable at {rate:g} Hz at every pose (zero-order hold)",
                            finite and bool(np.all(radii < 1.0)),
                            f"largest spectral radius {radii[ir]:.9g} at {_pose_name(labels, ir)} (must be < 1)"))
        if gamma is not None:
            idn = int(np.nanargmax(dnorms)) if not np.all(np.isnan(dnorms)) else 0
            dworst = float(np.max(dnorms)) if finite else math.nan
            claims.append(Claim(f"sampled ‖F_d → y‖ ≤ γ at {rate:g} Hz at every pose", finite and bool(np.all(dnorms <= gamma)),
                                f"worst ℓ2 gain {dworst:.6g} at {_pose_name(labels, idn)} vs γ = {gamma:.6g} "
                                f"(ratio {dworst / gamma:.3g})"))
    else:
        claims.append(Claim("control rate", False,
                            "none given: certified for a continuous-time controller only; a digital controller "
                            "at a fixed rate can lose stability (set synthesis.control_rate, Hz)", required=False))
    if passivity and finite:
        checks = [is_positive_real(P, K, kyp=kyp) for P in plants]
        bad = [_pose_name(labels, i) for i, c in enumerate(checks) if not c.passive]
        fmin = min(c.freq_min_eig for c in checks)
        kyp_txt = "" if not kyp else (f", KYP {'found' if all(c.kyp for c in checks) else 'not found'} ("
                                       + ", ".join(sorted({c.kyp_status for c in checks})) + ")")
        name = "passive at F_d → ż_d at every pose"
        if not passivity_required:
            name += " (not guaranteed by LMI 1)"
        claims.append(Claim(name, not bad,
                            f"min λ_min(G + Gᴴ) on the grid = {fmin:.3g}{kyp_txt}"
                            + (f"; fails at {', '.join(bad)}" if bad else ""), required=passivity_required))
    return GainReport(
        passed=_all_hold(claims), claims=claims, norms=norms, worst_norm=worst, gamma=gamma,
        labels=labels, K=K, passivity=checks, sample_time=sample_time, spectral_radii=radii,
        discrete_norms=dnorms,
    )


def verify_gains(
    plants: Sequence[LinearPlant] | LinearPlant,
    k,
    b,
    gamma: float | None = None,
    *,
    kyp: bool = True,
    sample_time: float | None = None,
) -> GainReport:
    """Check spring–damper gains without an LMI certificate (Larby & Forni eq. (3), Thm 1).

    Parameters
    ----------
    plants : sequence of LinearPlant
        Linearisations of eq. (7).
    k : array_like, shape (N,)
        Stiffness, N/m or N·m/rad per coordinate.
    b : array_like, shape (N,)
        Damping, N·s/m or N·m·s/rad per coordinate.
    gamma : float, optional
        Bound on the L2 gain to check every pose's H∞ norm against.
    kyp : bool
        Run the KYP LMI of :func:`is_positive_real` at every pose (the frequency check always
        runs).
    sample_time : float, optional
        Sample time h (s) of a zero-order-hold controller: adds the sampled loop's stability
        and ℓ2 gain at every pose as required claims (γ then bounds the sampled loop, and the
        continuous-time norm is reported for information).

    Returns
    -------
    GainReport
        Claims: k, b finite and > 0; closed loop stable; ``‖F_d → y‖∞ ≤ γ`` at every pose (if
        γ given); passive at ``F_d → ż_d``.  Non-finite or non-positive gains are reported as
        failing claims, not raised.
    """
    plants = _check_plants(plants)
    n = plants[0].n
    k = _gain_vector("k", k, n)
    b = _gain_vector("b", b, n)
    if gamma is not None:
        gamma = float(gamma)
        if not (math.isfinite(gamma) and gamma > 0):
            raise InputError(f"gamma must be a positive finite number, got {gamma!r}")
    claims = []
    for name, v in (("k", k), ("b", b)):
        claims.append(Claim(f"{name} finite and > 0", bool(np.all(np.isfinite(v)) and np.all(v > 0)),
                            f"{name} = {np.array2string(v, precision=6)}"))
    K = np.hstack([np.diag(k), np.diag(b)])
    rep = _check_norms(plants, K, gamma, passivity=True, passivity_required=True, kyp=kyp, sample_time=sample_time)
    rep.claims = claims + rep.claims
    rep.passed = _all_hold(rep.claims)
    return rep


def verify_design(
    plants: Sequence[LinearPlant] | LinearPlant, design: HinfDesign, *, kyp: bool = True
) -> DesignReport:
    """Re-check an :class:`~impedance_synth.design.hinf.HinfDesign` from its numbers.

    Runs :func:`check_lmi_certificate` on ``(design.gamma, design.Q, design.L)`` with margin 0,
    checks that ``design.K`` equals ``L Q⁻¹``, computes the true H∞ norm at every pose and
    checks it against the LMI bound, and (structure "diagonal") checks k, b > 0 and
    passivity.  The solver's status and claims are not used.

    Parameters
    ----------
    plants : sequence of LinearPlant
        The linearisations the design was made for (or others, to test robustness).
    design : HinfDesign
    kyp : bool
        Run the KYP LMI at every pose.

    Returns
    -------
    DesignReport
    """
    plants = _check_plants(plants)
    if not isinstance(design, HinfDesign):
        raise InputTypeError(f"design must be a HinfDesign, got {type(design).__name__}")
    h = design.sample_time
    cert = check_lmi_certificate(plants, design.gamma, design.Q, design.L, design.structure, margin=0.0,
                                 sample_time=h)
    K = np.asarray(design.K, dtype=float)
    kscale = float(np.max(np.abs(cert.K))) if np.all(np.isfinite(cert.K)) else math.nan
    dev = float(np.max(np.abs(K - cert.K))) if K.shape == cert.K.shape else math.inf
    consistent = bool(dev <= CONSISTENCY_RTOL * kscale)
    claims = list(cert.claims)
    claims.append(Claim("design.K = L Q⁻¹", consistent, f"max deviation {dev:.3g} (largest gain {kscale:.6g})"))
    diag = design.structure == "diagonal"
    gains = _check_norms(plants, cert.K, design.gamma, passivity=True, passivity_required=diag, kyp=kyp,
                         sample_time=h)
    claims += gains.claims
    worst = gains.worst_norm if h is None else float(np.max(gains.discrete_norms))
    claims.append(Claim("true worst-case norm ≤ smallest certified γ (Q, L)" if h is None else
                        "true worst-case sampled ℓ2 gain ≤ smallest certified γ (Q, L)",
                        bool(worst <= cert.gamma_lmi * (1 + NORM_VS_LMI_RTOL)),
                        f"{worst:.6g} vs {cert.gamma_lmi:.6g}"))
    return DesignReport(
        passed=_all_hold(claims), claims=claims, gamma=design.gamma, gamma_lmi=cert.gamma_lmi,
        worst_norm=gains.worst_norm, norms=gains.norms, certificate=cert, gains=gains,
    )
