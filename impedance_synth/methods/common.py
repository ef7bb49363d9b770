"""What the method modules share: readers of spec values and helpers of their verification."""

from __future__ import annotations

import numpy as np

from impedance_synth.core.errors import SpecError

__all__ = ["matrix_of"]


def matrix_of(field_name: str, value, n: int, *, mention_scalar: bool = False) -> np.ndarray:
    """A spec matrix: a full n×n list of lists, a diagonal (list of n), or one number (× I).

    ``mention_scalar`` lists "one number" among the accepted forms in the error message.
    """
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return float(a) * np.eye(n)
    if a.ndim == 1:
        if a.size != n:
            forms = "one number, a diagonal" if mention_scalar else "a diagonal"
            raise SpecError(f"{field_name}: expected {forms} of {n} numbers or an {n}×{n} matrix, "
                            f"got {a.size} numbers")
        return np.diag(a)
    if a.shape != (n, n):
        raise SpecError(f"{field_name}: expected an {n}×{n} matrix, got shape {a.shape[0]}×{a.shape[1]}")
    return a
