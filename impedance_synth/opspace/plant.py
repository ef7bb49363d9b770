"""The linear plant that every H∞ design works on (Larby & Forni, eq. (7)).

Pure numpy: no robot, no I/O.  The operation-space layer builds these from a
robot at a pose; tests and users can build them from any matrices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impedance_synth.core.validate import as_matrix, check_spd
from impedance_synth.core.errors import DimensionError

__all__ = ["LinearPlant", "state_matrix"]


@dataclass(frozen=True)
class LinearPlant:
    """Linearised operation-space dynamics at one pose, Larby & Forni eq. (7).

    ``ẋ = A x + B1 F_c + B2 F_d``, ``y = C x``, with ``x = [z_c - z*; ż_c]``.

    Attributes
    ----------
    A : ndarray, shape (2N, 2N)
        ``[[0, I], [0, 0]]``.
    B1 : ndarray, shape (2N, N)
        ``[0; Λ⁻¹]`` — the control force F_c enters through the inverse
        operation-space inertia.
    B2 : ndarray, shape (2N, m)
        ``[0; Λ⁻¹ J_c⁻ᵀ J_dᵀ]`` — the disturbance F_d (m components).
    C : ndarray, shape (p, 2N)
        ``blkdiag(W1 J_d J_c⁻¹, W2 J_d J_c⁻¹)``.
    label : str
        Name of the pose, for messages and tables.
    """

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C: np.ndarray
    label: str = ""

    def __post_init__(self) -> None:
        A = as_matrix("A", self.A)
        n2 = A.shape[0]
        if A.shape != (n2, n2) or n2 % 2:
            raise DimensionError(f"Incompatible dimensions of A: expected (2N, 2N), got {A.shape}")
        B1 = as_matrix("B1", self.B1, (n2, n2 // 2))
        B2 = as_matrix("B2", self.B2, (n2, None))
        C = as_matrix("C", self.C, (None, n2))
        for k, v in (("A", A), ("B1", B1), ("B2", B2), ("C", C)):
            object.__setattr__(self, k, v)

    @property
    def n(self) -> int:
        """Operation-space dimension N (= degrees of freedom)."""
        return self.A.shape[0] // 2

    @property
    def n_inputs(self) -> int:
        """Number m of disturbance inputs F_d."""
        return self.B2.shape[1]

    @property
    def n_outputs(self) -> int:
        """Number p of weighted outputs y."""
        return self.C.shape[0]


def state_matrix(M, K, C) -> np.ndarray:
    """A = [[0, I], [-M⁻¹K, -M⁻¹C]] of ``M q̈ + C q̇ + K q = 0``, Saldarriaga et al. eq. (23).

    The one place this matrix is written: the designs, the checks, the modal analysis and the
    simulation's references all take it from here.

    Parameters
    ----------
    M : array_like, shape (n, n)
        Inertia, kg·m² (symmetric positive definite).
    K : array_like, shape (n, n)
        Joint stiffness, N·m/rad (need not be symmetric: K_B and K_G are not).
    C : array_like, shape (n, n)
        Joint damping, N·m·s/rad.

    Returns
    -------
    ndarray, shape (2n, 2n)
        For the state z = (q, q̇).
    """
    M = check_spd("M", M)
    n = M.shape[0]
    K = as_matrix("K", K, (n, n))
    C = as_matrix("C", C, (n, n))
    return np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
