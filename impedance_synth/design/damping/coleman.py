"""The proposed damping design: Lemma 1 and Proposition 1 (Coleman, Franzese & Borja).

φ_m with M*⁻¹ = φ_mᵀ φ_m (9), φ_m 𝒦 φ_mᵀ = U_mk Σ_mk U_mkᵀ (10)–(11),
W_mk = φ_mᵀ U_mk (17) and D = W_mk⁻ᵀ Σ_D W_mk⁻¹ (12) with σ_D,i = 2 ξ_i √σ_mk,i;
the linearised closed loop 𝒜 of eq. (14) and the damping ratios it achieves.
Conventions and references: `impedance_synth.design.damping`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impedance_synth.core.validate import as_matrix, as_vector, check_spd
from impedance_synth.core.errors import DimensionError, InputError
from impedance_synth.design.modal import modal_analysis

__all__ = [
    "DampingDesign",
    "inertia_factor",
    "simultaneous_diagonalization",
    "design_damping",
    "damping_ratios",
    "linearized_closed_loop",
]


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class DampingDesign:
    """A damping matrix and the modes it is designed for.

    Attributes
    ----------
    approach : {"proposed", "naive", "inertia_shaped"}
    M : ndarray, shape (n, n)
        Inertia used, kg·m² (M(q*) in joint space, Λ(q*) in task space).
    K : ndarray, shape (n, n)
        Stiffness used: the Hessian 𝒦 of V_d at q* (N·m/rad, or N/m in task space).
    D : ndarray, shape (n, n)
        Damping, N·m·s/rad (N·s/m), symmetric positive definite.
    xi : ndarray, shape (n,)
        Prescribed damping ratio per mode.
    predicted_zeta : ndarray, shape (n,)
        Damping ratios the design claims: ξ for the proposed and inertia-shaped
        designs; for the naive design ξ as well, which holds only if M = I.
    predicted_omega_n : ndarray, shape (n,)
        Natural frequencies the design claims, rad/s: √σ_mk,i; for the naive
        design √k_i (the unit-mass assumption).
    W : ndarray, shape (n, n) or None
        W_mk (17) (None for the naive design).
    sigma_mk, sigma_D : ndarray, shape (n,) or None
        Diagonals of Σ_mk (11) and Σ_D (12), 1/s² and 1/s.
    phi : ndarray, shape (n, n) or None
        φ_m (9).
    """

    approach: str
    M: np.ndarray
    K: np.ndarray
    D: np.ndarray
    xi: np.ndarray
    predicted_zeta: np.ndarray
    predicted_omega_n: np.ndarray
    W: np.ndarray | None = None
    sigma_mk: np.ndarray | None = None
    sigma_D: np.ndarray | None = None
    phi: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.D.shape[0]


# --------------------------------------------------------------------------- Lemma 1
def per_mode(name: str, value, n: int, *, expected: str = "({n},)", what: str = "") -> np.ndarray:
    """``value``, one number for every mode or one per mode, as n positive numbers, shape (n,).

    ``expected`` (formatted with ``n``) and ``what`` complete the error messages.
    """
    x = as_vector(name, value)
    if x.size == 1:
        x = np.full(n, x[0])
    if x.size != n:
        raise DimensionError(f"Incompatible dimensions of {name}: expected {expected.format(n=n)}, got ({x.size},)")
    if np.any(x <= 0):
        raise InputError(f"{name} must be positive{what}, got {x.tolist()}")
    return x


def _xi(xi, n: int) -> np.ndarray:
    return per_mode("xi", xi, n, expected="one value or ({n},)", what=" (a damping ratio per mode)")


def inertia_factor(M, *, name: str = "M") -> np.ndarray:
    """φ_m with M⁻¹ = φ_mᵀ φ_m, eq. (9): the upper Cholesky factor of M⁻¹.

    Parameters
    ----------
    M : array_like, shape (n, n)
        Symmetric positive definite inertia, kg·m².

    Returns
    -------
    ndarray, shape (n, n)
        Upper triangular, 1/√(kg·m²).
    """
    M = check_spd(name, M)
    Minv = np.linalg.inv(M)
    Minv = 0.5 * (Minv + Minv.T)
    return np.linalg.cholesky(Minv).T


def simultaneous_diagonalization(N, P, *, names: tuple[str, str] = ("N", "P")):
    """Lemma 1: W with Wᵀ N W = I and Wᵀ P W = Σ (diagonal, positive).

    φ from N⁻¹ = φᵀφ (`inertia_factor`), φ P φᵀ = U Σ Uᵀ by the symmetric
    eigendecomposition (for a positive definite matrix it is its SVD), sorted so
    that σ_1 ≥ … ≥ σ_n as singular values are, and W = φᵀ U.

    Parameters
    ----------
    N, P : array_like, shape (n, n)
        Symmetric positive definite.
    names : (str, str)
        Names of N and P in error messages.

    Returns
    -------
    W : ndarray, shape (n, n)
    sigma : ndarray, shape (n,)
        Diagonal of Σ, descending.
    phi : ndarray, shape (n, n)
    U : ndarray, shape (n, n)
        Orthogonal.
    """
    N = check_spd(names[0], N)
    n = N.shape[0]
    P = check_spd(names[1], P, size=n)
    phi = inertia_factor(N, name=names[0])
    S = phi @ P @ phi.T
    sigma, U = np.linalg.eigh(0.5 * (S + S.T))
    order = np.argsort(sigma)[::-1]
    sigma, U = sigma[order], U[:, order]
    # a deterministic sign: the largest entry of each column positive
    k = np.argmax(np.abs(U), axis=0)
    U = U * np.sign(U[k, np.arange(n)])
    return phi.T @ U, sigma, phi, U


def design_damping(M, K, xi, *, names: tuple[str, str] = ("M", "K")) -> DampingDesign:
    """D for prescribed damping ratios: Proposition 1, eqs. (9)–(13).

    Parameters
    ----------
    M : array_like, shape (n, n)
        M(q*), kg·m² (or Λ(q*) in task space), symmetric positive definite.
    K : array_like, shape (n, n)
        The Hessian 𝒦 of V_d at q*, N·m/rad (K for the quadratic V_d of eq. 7),
        symmetric positive definite (Assumption 2).
    xi : float or array_like, shape (n,)
        Damping ratio per mode, > 0; ξ_i goes with σ_mk,i, highest frequency first.
    names : (str, str)
        Names of M and K in error messages.

    Returns
    -------
    DampingDesign
        D = W_mk⁻ᵀ Σ_D W_mk⁻¹ with σ_D,i = 2 ξ_i √σ_mk,i.
    """
    W, sigma, phi, _ = simultaneous_diagonalization(M, K, names=names)
    M = check_spd(names[0], M)
    K = check_spd(names[1], K)
    n = M.shape[0]
    xi = _xi(xi, n)
    sigma_D = 2.0 * xi * np.sqrt(sigma)
    Winv = np.linalg.inv(W)
    D = Winv.T @ np.diag(sigma_D) @ Winv
    D = 0.5 * (D + D.T)
    return DampingDesign(approach="proposed", M=M, K=K, D=D, xi=xi, predicted_zeta=xi.copy(),
                         predicted_omega_n=np.sqrt(sigma), W=W, sigma_mk=sigma, sigma_D=sigma_D, phi=phi)


def damping_ratios(M, K, D) -> tuple[np.ndarray, np.ndarray]:
    """ζ_i and ω_n,i of the linearised closed loop M q̃'' + D q̃' + K q̃ = 0, by mode.

    An independent route to the modes (no simultaneous diagonalisation): the
    eigenvalues of A_d = [[0, I], [-M⁻¹K, -M⁻¹D]] (the companion form in the
    proof of Proposition 1) paired into modes by `impedance_synth.design.modal`.

    Returns
    -------
    zeta, omega_n : ndarray, shape (n,)
        By decreasing ω_n (the order of `design_damping`), rad/s.
    """
    an = modal_analysis(M, K, D)
    order = np.argsort(an.omega_n)[::-1]
    return an.zeta[order], an.omega_n[order]


# --------------------------------------------------------------------------- closed loop
def linearized_closed_loop(M, K, D) -> np.ndarray:
    """𝒜 of eq. (14): the linearisation of (5) at (q*, 0) in z = (q - q*, p).

    𝒜 = [[0, M*⁻¹], [-𝒦, -D M*⁻¹]], shape (2n, 2n).  It is similar to the
    companion form A_d = [[0, I], [-M*⁻¹𝒦, -M*⁻¹D]] (proof of Proposition 1).
    """
    M = check_spd("M", M)
    n = M.shape[0]
    K = as_matrix("K", K, (n, n))
    D = as_matrix("D", D, (n, n))
    Minv = np.linalg.inv(M)
    return np.block([[np.zeros((n, n)), Minv], [-K, -D @ Minv]])

