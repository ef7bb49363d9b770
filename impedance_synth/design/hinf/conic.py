"""Affine matrix functions of the LMI variables, in numpy, for building the SDP's conic data.

An `Affine` holds ``F(x) = F_0 + Σ_k x_k F_k`` as the coefficient stack ``(F_0, F_1, …, F_K)``
and supports the operations that :func:`impedance_synth.design.hinf.lmi.lmi_blocks` uses on its
operands (``@`` with constant matrices, ``.T``, ``+``, ``−``, scalar and elementwise ``*``).
Evaluating `lmi_blocks` on the `Affine` Q, L and γ of a variable layout therefore gives every
coefficient of the pose's M̄ at once, from the one description of (8) that the numpy re-checks
also use: the conic data of an LMI is computed in numpy, once per pose, with no modelling
layer in between (see :mod:`impedance_synth.design.hinf.sdp`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["Affine", "affine_block"]


class Affine:
    """``F(x) = C[0] + Σ_k x_k C[k+1]`` for x of length K; ``C`` has shape ``(K + 1, *shape)``.

    Parameters
    ----------
    C : ndarray, shape (K + 1,) + shape
        The constant term and one coefficient per variable; ``shape`` is () (a scalar), (r,)
        (a vector) or (r, c) (a matrix).
    """

    __array_ufunc__ = None  # numpy defers to the reflected operators below

    def __init__(self, C: np.ndarray):
        self.C = np.asarray(C, dtype=float)

    @classmethod
    def variable(cls, n_vars: int, index, shape: tuple[int, ...], values=None) -> Affine:
        """A variable part: entry ``pos[j]`` of the result is ``values[j]·x[index[j]]``.

        Parameters
        ----------
        n_vars : int
            K, the length of x.
        index : sequence of (int, tuple) pairs
            ``(k, pos)``: x_k (from 0) enters the entry ``pos`` of the result.
        shape : tuple of int
            Shape of the result.
        values : sequence of float, optional
            Coefficients (default 1).
        """
        C = np.zeros((n_vars + 1,) + tuple(shape))
        for j, (k, pos) in enumerate(index):
            C[(k + 1,) + tuple(pos)] += 1.0 if values is None else values[j]
        return cls(C)

    @property
    def shape(self) -> tuple[int, ...]:
        return self.C.shape[1:]

    @property
    def n_vars(self) -> int:
        return self.C.shape[0] - 1

    @property
    def T(self) -> Affine:
        return Affine(np.swapaxes(self.C, -1, -2)) if self.C.ndim == 3 else self

    def value(self, x: np.ndarray) -> np.ndarray:
        """``F(x)``."""
        return self.C[0] + np.tensordot(np.asarray(x, dtype=float), self.C[1:], axes=(0, 0))

    def _const(self, other) -> np.ndarray:
        a = np.asarray(other, dtype=float)
        return np.broadcast_to(a, self.shape)

    def __add__(self, other) -> Affine:
        if isinstance(other, Affine):
            return Affine(self.C + other.C)
        C = self.C.copy()
        C[0] = C[0] + self._const(other)
        return Affine(C)

    __radd__ = __add__

    def __neg__(self) -> Affine:
        return Affine(-self.C)

    def __sub__(self, other) -> Affine:
        return self + (-other)

    def __rsub__(self, other) -> Affine:
        return (-self) + other

    def __mul__(self, other) -> Affine:
        if isinstance(other, Affine):
            raise TypeError("the product of two affine functions is not affine")
        a = np.asarray(other, dtype=float)
        if self.C.ndim == 1:  # a scalar function times a constant array
            return Affine(self.C.reshape((-1,) + (1,) * a.ndim) * a)
        return Affine(self.C * a)

    __rmul__ = __mul__

    def __matmul__(self, other) -> Affine:
        return Affine(self.C @ np.asarray(other, dtype=float))

    def __rmatmul__(self, other) -> Affine:
        return Affine(np.asarray(other, dtype=float) @ self.C)


def affine_block(rows, n_vars: int) -> Affine:
    """``np.block`` for rows of `Affine` and constant matrices (2-D blocks)."""
    heights = [_shape(row[0])[0] for row in rows]
    widths = [_shape(b)[1] for b in rows[0]]
    C = np.zeros((n_vars + 1, sum(heights), sum(widths)))
    r0 = 0
    for row, h in zip(rows, heights):
        c0 = 0
        for b, w in zip(row, widths):
            if isinstance(b, Affine):
                C[:, r0:r0 + h, c0:c0 + w] = b.C
            else:
                C[0, r0:r0 + h, c0:c0 + w] = b
            c0 += w
        r0 += h
    return Affine(C)


def _shape(b) -> tuple[int, int]:
    return b.shape if isinstance(b, Affine) else np.shape(b)
