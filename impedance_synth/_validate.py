"""Input validation shared by every public entry point.

Each helper converts to a float array, checks shape, finiteness and, where
asked, symmetry and definiteness, and names the matrix in its message.
"""

from __future__ import annotations

import numpy as np

from .exceptions import DimensionError, InputError

__all__ = ["as_matrix", "as_vector", "check_spd", "check_finite"]


def check_finite(name: str, a: np.ndarray) -> np.ndarray:
    """Raise ``ValueError`` naming ``name`` if ``a`` holds NaN or inf."""
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} must hold finite numbers, got {np.asarray(a).tolist()}")
    return a


def as_vector(name: str, v, size: int | None = None) -> np.ndarray:
    """Return ``v`` as a finite 1-D float array of length ``size`` (if given)."""
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError) as e:
        raise InputError(f"{name} must be a vector of numbers, got {v!r}") from e
    if a.ndim == 0:
        a = a.reshape(1)
    if a.ndim != 1:
        raise DimensionError(f"Incompatible dimensions of {name}: expected a vector, got shape {a.shape}")
    if size is not None and a.shape[0] != size:
        raise DimensionError(f"Incompatible dimensions of {name}: expected ({size},), got {a.shape}")
    return check_finite(name, a)


def as_matrix(name: str, m, shape: tuple[int | None, int | None] | None = None) -> np.ndarray:
    """Return ``m`` as a finite 2-D float array; ``None`` in ``shape`` means any size."""
    try:
        a = np.asarray(m, dtype=float)
    except (TypeError, ValueError) as e:
        raise InputError(f"{name} must be a matrix of numbers, got {m!r}") from e
    if a.ndim != 2:
        raise DimensionError(f"Incompatible dimensions of {name}: expected a matrix, got shape {a.shape}")
    if shape is not None:
        exp = tuple(a.shape[i] if s is None else s for i, s in enumerate(shape))
        if a.shape != exp:
            raise DimensionError(f"Incompatible dimensions of {name}: expected {exp}, got {a.shape}")
    return check_finite(name, a)


def check_spd(name: str, m, *, size: int | None = None, rtol: float = 1e-9) -> np.ndarray:
    """Return ``m`` as a symmetric positive definite float matrix or raise naming it.

    Symmetry is checked to ``rtol`` relative to the largest entry; the matrix is
    then symmetrised and its smallest eigenvalue must be positive.
    """
    a = as_matrix(name, m, (size, size) if size is not None else None)
    if a.shape[0] != a.shape[1]:
        raise DimensionError(f"{name} must be square, got shape {a.shape}")
    scale = max(1.0, float(np.max(np.abs(a))))
    if np.max(np.abs(a - a.T)) > rtol * scale:
        raise InputError(f"{name} must be symmetric (max |{name} - {name}^T| = {np.max(np.abs(a - a.T)):.3g})")
    a = 0.5 * (a + a.T)
    lam = np.linalg.eigvalsh(a)
    if lam[0] <= 0.0:
        raise InputError(f"{name} must be positive definite, smallest eigenvalue is {lam[0]:.6g}")
    return a
