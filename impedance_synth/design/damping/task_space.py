"""Damping design in task space (Coleman, Franzese & Borja, Remark 2).

The operational-space inertia Λ = (J M⁻¹ Jᵀ)⁻¹ takes the place of M in Proposition 1.
"""

from __future__ import annotations

import numpy as np

from impedance_synth.core.validate import as_matrix, check_spd
from impedance_synth.core.errors import DimensionError, InputError
from impedance_synth.design.damping.coleman import DampingDesign, design_damping

__all__ = ["operational_space_inertia", "design_task_space_damping"]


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

