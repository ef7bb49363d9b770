"""Per-pose bounded-real certificates: the Hamiltonian test of ‖G‖∞ < γ at one level.

For a stable ``G = (A, B, C, D)`` and a level γ > σ_max(D), the bounded-real lemma has three
equivalent forms (Boyd, Balakrishnan & Kabamba 1989; Zhou, Doyle & Glover, Thm 13.7 / Cor. 13.10):

1. ‖G‖∞ < γ;
2. a P ≻ 0 (for a minimal realisation; P ⪰ 0 otherwise) with the KYP inequality
   ``[[AᵀP + PA + CᵀC, PB + CᵀD], [·ᵀ, DᵀD − γ²I]] ≺ 0`` — a stabilising Riccati solution;
3. the Hamiltonian

       H(γ) = [[A − B R⁻¹ Dᵀ C, −γ B R⁻¹ Bᵀ], [γ Cᵀ S⁻¹ C, −Aᵀ + Cᵀ D R⁻¹ Bᵀ]],
       R = DᵀD − γ²I,  S = DDᵀ − γ²I,

   has no eigenvalue on the imaginary axis.

The certificate of an exact design (``synthesis.bound: exact``) is form 3 at the certified
level, recomputed here by whoever checks it: one eigenvalue computation per pose, no solver,
nothing stored that must be trusted (a stored P_i would need a semidefinite solve per pose to
find and is no easier to check).  The test holds when every pole of A has real part below ``−AXIS_ATOL`` (as
:mod:`impedance_synth.analysis.hinf_norm`) and every eigenvalue λ_i of H, computed after
balancing (``H_b = D⁻¹ H D``, scipy's ``matrix_balance``), lies off the axis by more than
`HAMILTONIAN_SAFETY` times its first-order error estimate ``ε ‖H_b‖_F κ_i`` (ε the machine
epsilon, κ_i = ‖y_i‖‖x_i‖ / |y_iᴴ x_i| the condition number of λ_i from its left and right
eigenvectors): a backward error of ε‖H_b‖ (what LAPACK's QR algorithm commits) moves λ_i by
about κ_i ε‖H_b‖ to first order, so an imaginary-axis eigenvalue cannot have been computed
that far off the axis.  It is the perturbation-theory estimate, not a rigorous enclosure; near
a double imaginary pair it is pessimistic (measured on the iiwa 14: the computed real parts of
the pair nearest the axis agree between two LAPACK drivers to 1e-4 of their size, while the
estimate is 1/20 of it).  A tolerance relative to ‖H‖ alone would not do: on a
7-DoF arm with soft gains the closed loop has time scales 10⁴ apart, the binding peak is a
slow, lightly damped mode, and its eigenvalues of H sit 10⁻¹¹‖H‖ off the axis yet are
resolved to four digits.  The design's margin ρ (`impedance_synth.design.hinf.exact.EXACT_MARGIN`)
keeps the certified level clear of the peak so that the test decides.

A zero-order-hold loop ``(Φ, Γ, C)`` is tested through the bilinear map ``z = (1 + s)/(1 − s)``,
which takes the unit circle onto the imaginary axis and keeps the norm:
``A_c = (I + Φ)⁻¹(Φ − I)``, ``B_c = (I + Φ)⁻¹Γ``, ``C_c = C (I − A_c)``, ``D_c = −C B_c``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from impedance_synth.analysis.hinf_norm import AXIS_ATOL
from impedance_synth.analysis.sampled import discretize
from impedance_synth.core.errors import InputError
from impedance_synth.core.jsonio import plain
from impedance_synth.core.validate import as_matrix
from impedance_synth.opspace.plant import LinearPlant

__all__ = ["HAMILTONIAN_SAFETY", "BoundedRealCheck", "bilinear", "hamiltonian_matrix", "hamiltonian_test",
           "pose_certificates"]

#: An eigenvalue of H(γ) counts as off the imaginary axis when |Re λ| exceeds this many times
#: its first-order error estimate ε ‖H_b‖_F κ (module notes).
HAMILTONIAN_SAFETY = 1.0


@dataclass(frozen=True)
class BoundedRealCheck:
    """The Hamiltonian test at one pose and one level.

    Attributes
    ----------
    level : float
        The γ tested.
    max_pole_real : float
        Largest real part of the eigenvalues of A (1/s; sampled: of the bilinear image).
    axis_distance : float
        Smallest over the eigenvalues λ_i of H(γ) of |Re λ_i| / (ε ‖H_b‖_F κ_i): the distance
        to the imaginary axis in units of the eigenvalue's error bound (module notes).
    holds : bool
        A stable, γ > σ_max(D) and ``axis_distance > HAMILTONIAN_SAFETY``: ‖G‖∞ < γ.
    """

    level: float
    max_pole_real: float
    axis_distance: float
    holds: bool

    def to_dict(self) -> dict:
        return plain({"level": self.level, "max_pole_real": self.max_pole_real,
                      "axis_distance": self.axis_distance, "holds": self.holds}, keep_nonfinite=True)


def hamiltonian_matrix(A, B, C, D, level: float) -> np.ndarray:
    """H(γ) of the module notes, shape (2n, 2n); needs γ > σ_max(D)."""
    m, p = B.shape[1], C.shape[0]
    g = float(level)
    R = D.T @ D - g**2 * np.eye(m)
    S = D @ D.T - g**2 * np.eye(p)
    Ri = np.linalg.inv(R)
    return np.block([[A - B @ Ri @ D.T @ C, -g * B @ Ri @ B.T],
                     [g * C.T @ np.linalg.solve(S, C), -A.T + C.T @ D @ Ri @ B.T]])


def hamiltonian_test(A, B, C, D=None, *, level: float) -> BoundedRealCheck:
    """Decide ‖(A, B, C, D)‖∞ < level by the Hamiltonian's eigenvalues (continuous time).

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    C : array_like, shape (p, n)
    D : array_like, shape (p, m), optional
        Feedthrough; None means zero.
    level : float
        γ > 0.

    Returns
    -------
    BoundedRealCheck
    """
    A = as_matrix("A", A)
    n = A.shape[0]
    B = as_matrix("B", B, (n, None))
    C = as_matrix("C", C, (None, n))
    D = np.zeros((C.shape[0], B.shape[1])) if D is None else as_matrix("D", D, (C.shape[0], B.shape[1]))
    g = float(level)
    if not (math.isfinite(g) and g > 0.0):
        raise InputError(f"level must be a positive number, got {level!r}")
    rmax = float(np.max(np.linalg.eigvals(A).real))
    if not rmax < -AXIS_ATOL or not g > float(np.linalg.norm(D, 2)):
        return BoundedRealCheck(g, rmax, math.nan, False)
    Hb = scipy.linalg.matrix_balance(hamiltonian_matrix(A, B, C, D, g), permute=False)[0]
    ev, vl, vr = scipy.linalg.eig(Hb, left=True, right=True)
    kappa = np.linalg.norm(vl, axis=0) * np.linalg.norm(vr, axis=0) / np.abs(np.sum(vl.conj() * vr, axis=0))
    bound = np.finfo(float).eps * float(np.linalg.norm(Hb)) * kappa
    dist = float(np.min(np.abs(ev.real) / bound))
    return BoundedRealCheck(g, rmax, dist, bool(dist > HAMILTONIAN_SAFETY))


def bilinear(Phi, G, C) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The continuous-time ``(A_c, B_c, C_c, D_c)`` with the norm of ``(Φ, Γ, C, 0)`` (module notes)."""
    Phi, G, C = (np.asarray(X, dtype=float) for X in (Phi, G, C))
    I = np.eye(Phi.shape[0])
    Ac = np.linalg.solve(I + Phi, Phi - I)
    Bc = np.linalg.solve(I + Phi, G)
    return Ac, Bc, C @ (I - Ac), -C @ Bc


def pose_certificates(plants, K, level: float, *, sample_time: float | None = None) -> list[BoundedRealCheck]:
    """`hamiltonian_test` of every pose's closed loop ``F_d → y`` with ``F_c = −K x`` at ``level``.

    Parameters
    ----------
    plants : sequence of LinearPlant
        Linearisations of eq. (7).
    K : array_like, shape (N, 2N)
        State feedback, for spring–damper gains ``[diag(k) diag(b)]``.
    level : float
        γ (units of y per unit F_d).
    sample_time : float, optional
        Sample time h (s): the zero-order-hold loop (python-control's discretisation,
        :func:`impedance_synth.analysis.sampled.discretize`) through `bilinear`.
    """
    out = []
    for P in plants:
        if not isinstance(P, LinearPlant):
            raise InputError(f"plants must be LinearPlant, got {type(P).__name__}")
        Kp = as_matrix("K", K, (P.n, 2 * P.n))
        if sample_time is None:
            out.append(hamiltonian_test(P.A - P.B1 @ Kp, P.B2, P.C, level=level))
            continue
        sysd = discretize(P, Kp, sample_time)
        Phi = np.asarray(sysd.A)
        if np.any(np.abs(np.linalg.eigvals(Phi)) >= 1.0):
            out.append(BoundedRealCheck(float(level), math.inf, math.nan, False))
            continue
        out.append(hamiltonian_test(*bilinear(Phi, sysd.B, sysd.C), level=level))
    return out
