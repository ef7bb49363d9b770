"""Damping design in task space (Coleman, Franzese & Borja, Remark 2).

The operational-space inertia Λ = (J M⁻¹ Jᵀ)⁻¹ takes the place of M in Proposition 1.

On a redundant arm (m < n) the task leaves the self-motion q = Z s (Z an orthonormal basis
of the null space of J) without stiffness or damping.  A null-space stiffness K_n and
damping D_n, projected with the dynamically consistent N = I − M⁻¹JᵀΛJ, add NᵀK_nN and
NᵀD_nN to the joint matrices; at q* the self-motion then obeys, decoupled from the task,

    (ZᵀMZ) s̈ + (ZᵀD_nZ) ṡ + (ZᵀK_nZ) s = 0,

so Proposition 1 applies to it with M → ZᵀMZ and K → ZᵀK_nZ: `design_nullspace_damping`
gives a D_n for which every null-space mode has the damping ratio ξ, the same meaning
ξ has for the task modes.
"""

from __future__ import annotations

import numpy as np

from impedance_synth.core.validate import as_matrix, check_spd
from impedance_synth.core.errors import DimensionError, InputError
from impedance_synth.design.damping.coleman import DampingDesign, design_damping
from impedance_synth.design.mapping import nullspace_basis

__all__ = ["operational_space_inertia", "design_task_space_damping", "design_nullspace_damping"]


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



def design_nullspace_damping(M, J, K_n, xi) -> tuple[np.ndarray, DampingDesign]:
    """Proposition 1 on the self-motion: D_n such that every null-space mode has damping ratio ξ.

    With Z = `nullspace_basis` (J), shape (n, r), r = n − m, the self-motion's inertia
    ZᵀMZ and stiffness ZᵀK_nZ are designed for (`design_damping`), and the designed
    D_s (r×r) is returned in joint space as D_n = Z D_s Zᵀ (ZᵀD_nZ = D_s).

    Parameters
    ----------
    M : array_like, shape (n, n)
        M(q*), kg·m².
    J : array_like, shape (m, n)
        Task Jacobian at q*, m < n, full row rank.
    K_n : array_like, shape (n, n)
        Null-space stiffness, N·m/rad; ZᵀK_nZ must be positive definite.
    xi : float or array_like, shape (r,)
        Damping ratio of the null-space modes.

    Returns
    -------
    D_n : ndarray, shape (n, n)
        N·m·s/rad, symmetric positive semi-definite (rank r).
    design : DampingDesign
        The design in the null-space coordinates s (``M`` is ZᵀMZ, ``K`` is ZᵀK_nZ).
    """
    M = check_spd("M", M)
    n = M.shape[0]
    J = as_matrix("J", J, (None, n))
    K_n = as_matrix("K_n", K_n, (n, n))
    Z = nullspace_basis(J)
    design = design_damping(Z.T @ M @ Z, Z.T @ K_n @ Z, xi, names=("ZᵀMZ", "ZᵀK_nZ"))
    D_n = Z @ design.D @ Z.T
    return 0.5 * (D_n + D_n.T), design
