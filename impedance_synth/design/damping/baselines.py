"""The two designs Proposition 1 is compared with (Coleman, Franzese & Borja, §3.1, Table 1).

* the naive design (19), D = 2 ξ K^½, which ignores the inertia;
* the inertia-shaped stiffness K = φ_m⁻¹ Σ_K φ_m⁻ᵀ with its damping.
"""

from __future__ import annotations

import numpy as np

from impedance_synth.core.validate import check_spd
from impedance_synth.design.damping.coleman import DampingDesign, _xi, inertia_factor, per_mode

__all__ = ["naive_damping", "naive_design", "inertia_shaped_stiffness", "inertia_shaped_design"]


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
    s = per_mode("sigma_K", sigma_K, n)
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
    s = per_mode("sigma_K", sigma_K, n)
    xi = _xi(xi, n)
    sigma_D = 2.0 * xi * np.sqrt(s)
    phi_inv = np.linalg.inv(phi)
    D = phi_inv @ np.diag(sigma_D) @ phi_inv.T
    return DampingDesign(approach="inertia_shaped", M=M, K=K, D=0.5 * (D + D.T), xi=xi,
                         predicted_zeta=xi.copy(), predicted_omega_n=np.sqrt(s), W=phi.T,
                         sigma_mk=s.copy(), sigma_D=sigma_D, phi=phi)

