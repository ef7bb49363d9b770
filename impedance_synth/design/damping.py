"""Damping for prescribed damping ratios ξ_i (Coleman, Franzese & Borja).

Near the desired configuration q*, the closed loop (5) of the control law (2)
τ = ∂V/∂q - ∂V_d/∂q - D q̇ behaves like M* q̃'' + D q̃' + 𝒦 q̃ = 0, with
M* = M(q*) and 𝒦 the Hessian of the desired potential V_d at q* (eq. 14).
Lemma 1 diagonalises M* and 𝒦 at once:

* φ_m with M*⁻¹ = φ_mᵀ φ_m (9),
* φ_m 𝒦 φ_mᵀ = U_mk Σ_mk U_mkᵀ (10), Σ_mk = diag(σ_mk,1 ≥ … ≥ σ_mk,n) ≻ 0 (11),
* W_mk = φ_mᵀ U_mk (17), so W_mkᵀ M* W_mk = I and W_mkᵀ 𝒦 W_mk = Σ_mk,

and D = W_mk⁻ᵀ Σ_D W_mk⁻¹ (12) with σ_D,i = 2 ξ_i √σ_mk,i turns the linearised
closed loop into n decoupled second-order systems λ² + σ_D,i λ + σ_mk,i = 0
(18) with damping ratio ξ_i (13) and natural frequency ω_n,i = √σ_mk,i.

Conventions
-----------
* φ_m is the upper-triangular Cholesky factor of M*⁻¹ (M*⁻¹ = φ_mᵀ φ_m), the
  choice of the authors' published controller (the repository cited in the
  paper's footnote 4).  D does not depend on this choice (any other φ is Q φ_m
  with Q orthogonal, and W_mk is unchanged); the inertia-shaped stiffness
  K = φ_m⁻¹ Σ_K φ_m⁻ᵀ does when Σ_K is not a multiple of I.
* The modes are ordered like the singular values of (10): σ_mk,1 ≥ … ≥ σ_mk,n,
  i.e. highest natural frequency first; ξ_i belongs to the i-th mode in that order.
* Remark 2: the same construction holds in task space with the
  operational-space inertia Λ in place of M (`design_task_space_damping`).

References
----------
T. Coleman, G. Franzese, P. Borja, "Damping Design for Robot Manipulators",
HFR 2022, Springer Proc. Adv. Robotics 26 (2023), pp. 74–89: Lemma 1,
Proposition 1, eqs. (9)–(19), Table 1, §3.1.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from impedance_synth.core.validate import as_matrix, as_vector, check_spd
from impedance_synth.core.errors import DimensionError, InputError

__all__ = [
    "DampingDesign",
    "inertia_factor",
    "simultaneous_diagonalization",
    "damping_ratios",
    "design_damping",
    "naive_damping",
    "naive_design",
    "inertia_shaped_stiffness",
    "inertia_shaped_design",
    "operational_space_inertia",
    "design_task_space_damping",
    "linearized_closed_loop",
    "Potential",
    "QuadraticPotential",
    "LogCoshPotential",
    "PowerPotential",
    "SumPotential",
    "GradientPotential",
    "complex_step_hessian",
    "coleman_c11_potential",
    "design_from_potential",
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
def _xi(xi, n: int) -> np.ndarray:
    x = as_vector("xi", xi)
    if x.size == 1:
        x = np.full(n, x[0])
    if x.size != n:
        raise DimensionError(f"Incompatible dimensions of xi: expected one value or ({n},), got ({x.size},)")
    if np.any(x <= 0):
        raise InputError(f"xi must be positive (a damping ratio per mode), got {x.tolist()}")
    return x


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
    from impedance_synth.design.modal import modal_analysis

    an = modal_analysis(M, K, D)
    order = np.argsort(an.omega_n)[::-1]
    return an.zeta[order], an.omega_n[order]


# --------------------------------------------------------------------------- naive
def naive_damping(K, xi) -> np.ndarray:
    """The naive design (19): D = 2 ξ K^½, which ignores the inertia (assumes M = I).

    For a diagonal K this is diag(2 ξ_i √k_i), σ_d,i = 2ξ_i√k_i (Coleman et al.
    §3.1, case C10).  A non-diagonal K uses its symmetric square root, and a
    vector ξ enters as Ξ^½ K^½ Ξ^½ (Ξ = diag ξ), which reduces to the above for
    diagonal K.

    Parameters
    ----------
    K : array_like, shape (n, n)
        Stiffness, N·m/rad, symmetric positive definite.
    xi : float or array_like, shape (n,)
        Damping ratio, > 0 (per joint for a vector).

    Returns
    -------
    ndarray, shape (n, n), N·m·s/rad
    """
    K = check_spd("K", K)
    n = K.shape[0]
    xi = _xi(xi, n)
    if np.count_nonzero(K - np.diag(np.diag(K))) == 0:
        root = np.diag(np.sqrt(np.diag(K)))
    else:
        lam, V = np.linalg.eigh(K)
        root = V @ np.diag(np.sqrt(lam)) @ V.T
    s = np.sqrt(xi)
    D = 2.0 * (s[:, None] * root * s[None, :])
    return 0.5 * (D + D.T)


def naive_design(M, K, xi) -> DampingDesign:
    """`naive_damping` as a `DampingDesign` (its claim: ζ_i = ξ_i, ω_n,i = √k_ii, true only if M = I)."""
    M = check_spd("M", M)
    K = check_spd("K", K, size=M.shape[0])
    xi = _xi(xi, M.shape[0])
    D = naive_damping(K, xi)
    return DampingDesign(approach="naive", M=M, K=K, D=D, xi=xi, predicted_zeta=xi.copy(),
                         predicted_omega_n=np.sqrt(np.diag(K)))


# --------------------------------------------------------------------------- inertia shaped
def inertia_shaped_stiffness(M, sigma_K) -> np.ndarray:
    """K = φ_m⁻¹ Σ_K φ_m⁻ᵀ (Coleman et al. §3.1, "Non-diagonal K"; K_m of Table 1).

    With this K, W_mk = φ_mᵀ and the modes have σ_mk,i = σ_K,i exactly.

    Parameters
    ----------
    M : array_like, shape (n, n)
        M(q*), kg·m².
    sigma_K : array_like, shape (n,)
        Σ_K diagonal, > 0, 1/s² (ω_n,i²).  Table 1's K_m is 1000 φ_m⁻¹ diag(2.5, 2.5,
        2.5, 2.5, 3.6, 2.5, 10) φ_m⁻ᵀ, i.e. σ_K = (2500, …, 3600, 2500, 10000).

    Returns
    -------
    ndarray, shape (n, n), N·m/rad
    """
    phi = inertia_factor(M)
    n = phi.shape[0]
    s = as_vector("sigma_K", sigma_K)
    if s.size == 1:
        s = np.full(n, s[0])
    if s.size != n:
        raise DimensionError(f"Incompatible dimensions of sigma_K: expected ({n},), got ({s.size},)")
    if np.any(s <= 0):
        raise InputError(f"sigma_K must be positive, got {s.tolist()}")
    phi_inv = np.linalg.inv(phi)
    K = phi_inv @ np.diag(s) @ phi_inv.T
    return 0.5 * (K + K.T)


def inertia_shaped_design(M, sigma_K, xi) -> DampingDesign:
    """Stiffness and damping chosen together: K = φ_m⁻¹Σ_Kφ_m⁻ᵀ, D = φ_m⁻¹Σ_Dφ_m⁻ᵀ.

    W_mk = φ_mᵀ in (12), so (13) reduces to ξ_i = σ_D,i / (2√σ_K,i) (Coleman et
    al. §3.1): σ_D,i = 2ξ_i√σ_K,i.  The modes keep the order of ``sigma_K``.

    Returns
    -------
    DampingDesign
        ``approach = "inertia_shaped"``.
    """
    M = check_spd("M", M)
    n = M.shape[0]
    K = inertia_shaped_stiffness(M, sigma_K)
    phi = inertia_factor(M)
    s = as_vector("sigma_K", sigma_K)
    s = np.full(n, s[0]) if s.size == 1 else s
    xi = _xi(xi, n)
    sigma_D = 2.0 * xi * np.sqrt(s)
    phi_inv = np.linalg.inv(phi)
    D = phi_inv @ np.diag(sigma_D) @ phi_inv.T
    return DampingDesign(approach="inertia_shaped", M=M, K=K, D=0.5 * (D + D.T), xi=xi,
                         predicted_zeta=xi.copy(), predicted_omega_n=np.sqrt(s), W=phi.T,
                         sigma_mk=s.copy(), sigma_D=sigma_D, phi=phi)


# --------------------------------------------------------------------------- task space
def operational_space_inertia(M, J, *, rtol: float = 1e-10) -> np.ndarray:
    """Λ = (J M⁻¹ Jᵀ)⁻¹, the task-space inertia (kg, kg·m²), shape (m, m).

    Parameters
    ----------
    M : array_like, shape (n, n)
    J : array_like, shape (m, n), m ≤ n, full row rank.
    """
    M = check_spd("M", M)
    n = M.shape[0]
    J = as_matrix("J", J, (None, n))
    m = J.shape[0]
    if m > n:
        raise DimensionError(f"Incompatible dimensions of J: expected at most {n} rows for {n} joints, got {J.shape}")
    s = np.linalg.svd(J, compute_uv=False)
    if s[-1] <= rtol * s[0]:
        raise InputError(f"J must have full row rank {m}; its singular values are "
                         + ", ".join(f"{v:.3g}" for v in s))
    L = np.linalg.inv(J @ np.linalg.solve(M, J.T))
    return 0.5 * (L + L.T)


def design_task_space_damping(M, J, K_x, xi) -> DampingDesign:
    """Proposition 1 in task space (Remark 2): M → Λ = (J M⁻¹ Jᵀ)⁻¹, K → K_x.

    Parameters
    ----------
    M : array_like, shape (n, n)
        M(q*), kg·m².
    J : array_like, shape (m, n)
        Task Jacobian at q*.
    K_x : array_like, shape (m, m)
        Task stiffness (Hessian of V_d in task coordinates), N/m and N·m/rad.
    xi : float or array_like, shape (m,)

    Returns
    -------
    DampingDesign
        In task coordinates (``M`` is Λ); the joint torque is -Jᵀ D ẋ.
    """
    Lam = operational_space_inertia(M, J)
    return design_damping(Lam, K_x, xi, names=("Lambda", "K_x"))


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


# --------------------------------------------------------------------------- potentials
class Potential:
    """A desired potential V_d(q) with its minimum at ``q_star``: value, gradient, Hessian.

    Subclasses implement ``_value``, ``_gradient`` and ``_hessian`` in q̃ = q - q*.
    Gradients written with numpy ufuncs also accept complex q̃ (used by
    `complex_step_hessian`).
    """

    n: int
    q_star: np.ndarray

    def _qt(self, q) -> np.ndarray:
        q = np.asarray(q)
        if q.shape != (self.n,):
            raise DimensionError(f"Incompatible dimensions of q: expected ({self.n},), got {q.shape}")
        return q - self.q_star

    def value(self, q) -> float:
        """V_d(q), J."""
        return float(self._value(self._qt(q)))

    def gradient(self, q) -> np.ndarray:
        """∂V_d/∂q, shape (n,), N·m (complex q gives the complex extension)."""
        return self._gradient(self._qt(q))

    def hessian(self, q=None) -> np.ndarray:
        """∂²V_d/∂q², shape (n, n), N·m/rad (at q*, i.e. 𝒦, if q is None)."""
        q = self.q_star if q is None else q
        return self._hessian(self._qt(np.asarray(q, dtype=float)))

    def _value(self, qt):  # pragma: no cover - abstract
        raise NotImplementedError

    def _gradient(self, qt):  # pragma: no cover - abstract
        raise NotImplementedError

    def _hessian(self, qt):  # pragma: no cover - abstract
        raise NotImplementedError

    def __add__(self, other: Potential) -> SumPotential:
        return SumPotential([self, other])


def _q_star(q_star, n: int | None) -> np.ndarray:
    if q_star is None:
        if n is None:
            raise InputError("q_star is needed when the size n cannot be inferred")
        return np.zeros(n)
    return as_vector("q_star", q_star, n)


class QuadraticPotential(Potential):
    """V_d = ½ q̃ᵀ K q̃, eq. (7): the PD controller plus gravity compensation (8).

    Parameters
    ----------
    K : array_like, shape (n, n)
        Symmetric positive definite, N·m/rad.
    q_star : array_like, shape (n,), optional
        Minimum, rad (default 0).
    """

    def __init__(self, K, q_star=None):
        self.K = check_spd("K", K)
        self.n = self.K.shape[0]
        self.q_star = _q_star(q_star, self.n)

    def _value(self, qt):
        return 0.5 * qt @ self.K @ qt

    def _gradient(self, qt):
        return self.K @ qt

    def _hessian(self, qt):
        return self.K.copy()


class LogCoshPotential(Potential):
    """V_d = Σ_i α_i ln cosh(β q̃_i), the saturating spring of case C11.

    Gradient α_i β tanh(β q̃_i), Hessian diag(α_i β² sech²(β q̃_i)) (closed form);
    at q* the Hessian is diag(α_i β²).

    Parameters
    ----------
    alpha : array_like, shape (n,)
        α_i ≥ 0, J.
    beta : float
        β > 0, 1/rad (10 in C11).
    q_star : array_like, shape (n,), optional
    """

    def __init__(self, alpha, beta: float = 10.0, q_star=None):
        self.alpha = as_vector("alpha", alpha)
        if np.any(self.alpha < 0):
            raise InputError(f"alpha must be non-negative, got {self.alpha.tolist()}")
        if not (np.isfinite(beta) and beta > 0):
            raise InputError(f"beta must be a positive number, got {beta!r}")
        self.beta = float(beta)
        self.n = self.alpha.size
        self.q_star = _q_star(q_star, self.n)

    def _value(self, qt):
        x = self.beta * np.abs(qt)
        # ln cosh x = x + ln(1 + e^{-2x}) - ln 2, stable for large x
        return float(np.sum(self.alpha * (x + np.log1p(np.exp(-2 * x)) - np.log(2.0))))

    def _gradient(self, qt):
        return self.alpha * self.beta * np.tanh(self.beta * qt)

    def _hessian(self, qt):
        return np.diag(self.alpha * self.beta**2 / np.cosh(self.beta * qt) ** 2)


class PowerPotential(Potential):
    """V_d = c q̃_j^p on one joint (the ¼ q̃_2⁴ of case C11).

    Gradient c p q̃_j^(p-1) e_j, Hessian c p (p-1) q̃_j^(p-2) e_j e_jᵀ.

    Parameters
    ----------
    n : int
        Number of joints.
    joint : int
        0-based index j.
    coefficient : float
        c > 0.
    exponent : int
        p ≥ 2, even (so that V_d ≥ 0).
    q_star : array_like, shape (n,), optional
    """

    def __init__(self, n: int, joint: int, coefficient: float, exponent: int = 4, q_star=None):
        if not (isinstance(n, (int, np.integer)) and n >= 1):
            raise InputError(f"n must be a positive integer, got {n!r}")
        if not (isinstance(joint, (int, np.integer)) and 0 <= joint < n):
            raise InputError(f"joint must be an index 0..{n - 1}, got {joint!r}")
        if not (isinstance(exponent, (int, np.integer)) and exponent >= 2 and exponent % 2 == 0):
            raise InputError(f"exponent must be an even integer ≥ 2, got {exponent!r}")
        if not (np.isfinite(coefficient) and coefficient > 0):
            raise InputError(f"coefficient must be positive, got {coefficient!r}")
        self.n, self.joint, self.c, self.p = int(n), int(joint), float(coefficient), int(exponent)
        self.q_star = _q_star(q_star, self.n)

    def _value(self, qt):
        return self.c * qt[self.joint] ** self.p

    def _gradient(self, qt):
        g = np.zeros(self.n, dtype=np.result_type(qt, float))
        g[self.joint] = self.c * self.p * qt[self.joint] ** (self.p - 1)
        return g

    def _hessian(self, qt):
        H = np.zeros((self.n, self.n))
        H[self.joint, self.joint] = self.c * self.p * (self.p - 1) * qt[self.joint] ** (self.p - 2)
        return H


class SumPotential(Potential):
    """The sum of potentials with the same n and q*."""

    def __init__(self, terms: Sequence[Potential]):
        terms = list(terms)
        if not terms:
            raise InputError("a sum of potentials needs at least one term")
        flat: list[Potential] = []
        for t in terms:
            flat += t.terms if isinstance(t, SumPotential) else [t]
        self.terms = flat
        self.n = flat[0].n
        self.q_star = flat[0].q_star
        for t in flat[1:]:
            if t.n != self.n:
                raise DimensionError(f"potential terms have different sizes: {self.n} and {t.n}")
            if not np.allclose(t.q_star, self.q_star, rtol=0, atol=1e-12):
                raise InputError("potential terms must share q_star")

    def _value(self, qt):
        return sum(t._value(qt) for t in self.terms)

    def _gradient(self, qt):
        return sum(t._gradient(qt) for t in self.terms)

    def _hessian(self, qt):
        return sum(t._hessian(qt) for t in self.terms)


def coleman_c11_potential(q_star=None) -> SumPotential:
    """V_d of case C11: Σ α_i ln cosh(10 q̃_i) + ¼ q̃_2⁴ (Coleman et al. §3.1).

    α = (0.8, 0.4, 0.8, 0.4, 0.8, 0.8, 0.2), so ∂V_d/∂q = (8 tanh 10q̃_1, 4 tanh 10q̃_2
    + q̃_2³, 8 tanh 10q̃_3, 4 tanh 10q̃_4, 8 tanh 10q̃_5, 8 tanh 10q̃_6, 2 tanh 10q̃_7)
    and the Hessian at q* is diag(80, 40, 80, 40, 80, 80, 20) = K_d: the
    linearisations of C1 and C11 are the same.
    """
    alpha = [0.8, 0.4, 0.8, 0.4, 0.8, 0.8, 0.2]
    return SumPotential([LogCoshPotential(alpha, 10.0, q_star),
                         PowerPotential(7, 1, 0.25, 4, q_star)])


def complex_step_hessian(gradient: Callable, q, *, h: float = 1e-30, name: str = "gradient") -> np.ndarray:
    """Hessian of V from its gradient by the complex step: H[:, j] = Im ∇V(q + i h e_j) / h.

    Exact to rounding for any gradient that is a real-analytic function written
    with operations that extend to complex numbers (numpy ufuncs, +, *, /, **):
    there is no subtraction of nearly equal numbers, so h can be tiny and the
    truncation error O(h²) vanishes (Squire & Trapp, SIAM Rev. 40(1), 1998).

    Parameters
    ----------
    gradient : callable
        q ↦ ∂V/∂q, shape (n,).  Must accept a complex q (no abs, no np.real,
        no conversion to float inside).
    q : array_like, shape (n,)
    h : float
        Imaginary step.

    Raises
    ------
    ValueError
        The gradient drops the imaginary part (it cannot take complex input),
        or its Jacobian is not symmetric (it is not the gradient of a potential).
    """
    q = as_vector("q", q)
    n = q.size
    H = np.empty((n, n))
    for j in range(n):
        x = q.astype(complex)
        x[j] += 1j * h
        try:
            g = np.asarray(gradient(x))
        except TypeError as e:
            raise InputError(f"{name} must accept complex input for the complex-step Hessian: {e}") from e
        if g.shape != (n,):
            raise DimensionError(f"Incompatible dimensions of {name}(q): expected ({n},), got {g.shape}")
        if not np.iscomplexobj(g):
            raise InputError(
                f"{name} returned real numbers for a complex q: it cannot be differentiated by the "
                "complex step; give its Hessian explicitly"
            )
        H[:, j] = g.imag / h
    scale = max(1.0, float(np.max(np.abs(H))))
    asym = float(np.max(np.abs(H - H.T)))
    if asym > 1e-8 * scale:
        raise InputError(f"the Jacobian of {name} is not symmetric (max |H - Hᵀ| = {asym:.3g}): "
                         "it is not the gradient of a potential")
    return 0.5 * (H + H.T)


class GradientPotential(Potential):
    """A potential given by its gradient only; Hessian analytic if given, else by the complex step.

    Parameters
    ----------
    gradient : callable
        q̃ ↦ ∂V_d/∂q at q = q* + q̃, shape (n,).
    q_star : array_like, shape (n,)
    hessian : callable, optional
        q̃ ↦ ∂²V_d/∂q².  Without it, `complex_step_hessian` is used.
    """

    def __init__(self, gradient: Callable, q_star, hessian: Callable | None = None):
        self.q_star = as_vector("q_star", q_star)
        self.n = self.q_star.size
        self._grad, self._hess = gradient, hessian

    def _value(self, qt):
        raise NotImplementedError("a potential given by its gradient has no value function")

    def _gradient(self, qt):
        return np.asarray(self._grad(qt))

    def _hessian(self, qt):
        if self._hess is not None:
            return as_matrix("hessian(q)", self._hess(qt), (self.n, self.n))
        return complex_step_hessian(self._grad, qt, name="gradient")


def design_from_potential(M, potential: Potential, xi, *, approach: str = "proposed",
                          gradient_tol: float = 1e-9) -> DampingDesign:
    """Proposition 1 for a general V_d: 𝒦 = ∂²V_d/∂q² at q*, exactly.

    Checks Assumption 1 (∂V_d/∂q = 0 at q*) and Assumption 2 (𝒦 ≻ 0).

    Parameters
    ----------
    M : array_like, shape (n, n)
        M(q*), kg·m².
    potential : Potential
    xi : float or array_like, shape (n,)
    approach : {"proposed", "naive"}
    gradient_tol : float
        Largest |∂V_d/∂q(q*)| accepted, N·m.
    """
    g = np.asarray(potential.gradient(potential.q_star), dtype=complex)
    if np.max(np.abs(g)) > gradient_tol:
        raise InputError(f"the gradient of V_d at q* must vanish (Assumption 1), got {np.real(g).tolist()}")
    Kh = potential.hessian()
    name = "Hessian of V_d at q*"
    if approach == "proposed":
        return design_damping(M, Kh, xi, names=("M", name))
    if approach == "naive":
        check_spd(name, Kh)
        return naive_design(M, Kh, xi)
    raise InputError(f"approach must be 'proposed' or 'naive' for a potential, got {approach!r}")
