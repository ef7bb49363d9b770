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
import scipy.sparse as sp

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


class SparseAffine:
    """``F(x) = F_0 + mat(J x)``: an affine matrix function with a sparse coefficient map.

    The counterpart of `Affine` for programmes with many variables (the storage matrix of a loop
    with pending forces has n_a(n_a + 1)/2 entries), where the dense coefficient stack
    ``(K + 1) × r × c`` of `Affine` would not fit in memory: ``J`` maps x to the entries of F in
    row-major order, and the operations use ``vec(U X V) = (U ⊗ Vᵀ) vec(X)`` (row-major vec).

    Parameters
    ----------
    const : ndarray, shape () or (r, c)
        ``F_0``.
    J : scipy.sparse matrix, shape (r·c, K) (or (1, K) for a scalar)
    """

    __array_ufunc__ = None  # numpy defers to the reflected operators below

    def __init__(self, const, J):
        self.const = np.asarray(const, dtype=float)
        self.J = sp.csr_matrix(J)

    @classmethod
    def variable(cls, n_vars: int, index, shape: tuple[int, ...]) -> SparseAffine:
        """Entry ``pos`` of the result is ``x_k`` for each ``(k, pos)`` of ``index`` (`Affine.variable`)."""
        size = int(np.prod(shape)) if shape else 1
        rows = [int(np.ravel_multi_index(pos, shape)) if shape else 0 for _, pos in index]
        cols = [int(k) for k, _ in index]
        J = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(size, n_vars))
        return cls(np.zeros(shape), J)

    @classmethod
    def constant(cls, value, n_vars: int) -> SparseAffine:
        value = np.asarray(value, dtype=float)
        return cls(value, sp.csr_matrix((max(value.size, 1), n_vars)))

    @property
    def shape(self) -> tuple[int, ...]:
        return self.const.shape

    @property
    def n_vars(self) -> int:
        return self.J.shape[1]

    def value(self, x) -> np.ndarray:
        """``F(x)``."""
        return self.const + (self.J @ np.asarray(x, dtype=float)).reshape(self.shape)

    @property
    def T(self) -> SparseAffine:
        if self.const.ndim < 2:
            return self
        r, c = self.shape
        perm = np.arange(r * c).reshape(r, c).T.ravel()  # entry (j, i) of Fᵀ is entry (i, j) of F
        return SparseAffine(self.const.T, self.J[perm])

    def _other(self, other) -> SparseAffine:
        if isinstance(other, SparseAffine):
            return other
        return SparseAffine.constant(np.broadcast_to(np.asarray(other, dtype=float), self.shape), self.n_vars)

    def __add__(self, other) -> SparseAffine:
        o = self._other(other)
        return SparseAffine(self.const + o.const, self.J + o.J)

    __radd__ = __add__

    def __neg__(self) -> SparseAffine:
        return SparseAffine(-self.const, -self.J)

    def __sub__(self, other) -> SparseAffine:
        return self + (-self._other(other))

    def __rsub__(self, other) -> SparseAffine:
        return (-self) + other

    def __mul__(self, other) -> SparseAffine:
        """A constant times F; a scalar F (shape ()) times a constant matrix."""
        if isinstance(other, SparseAffine):
            raise TypeError("the product of two affine functions is not affine")
        a = np.asarray(other, dtype=float)
        if self.const.ndim == 0 and a.ndim:
            return SparseAffine(self.const * a, sp.csr_matrix(a.reshape(-1, 1)) @ self.J)
        if a.ndim == 0:
            return SparseAffine(self.const * a, self.J * float(a))
        return SparseAffine(self.const * a, sp.diags(np.broadcast_to(a, self.shape).ravel()) @ self.J)

    __rmul__ = __mul__

    def __matmul__(self, other) -> SparseAffine:
        """``F V``: ``vec(F V) = (I ⊗ Vᵀ) vec(F)``."""
        V = np.asarray(other, dtype=float)
        r = self.shape[0]
        return SparseAffine(self.const @ V, sp.kron(sp.identity(r), sp.csr_matrix(V.T), format="csr") @ self.J)

    def __rmatmul__(self, other) -> SparseAffine:
        """``U F``: ``vec(U F) = (U ⊗ I) vec(F)``."""
        U = np.asarray(other, dtype=float)
        c = self.shape[1]
        return SparseAffine(U @ self.const, sp.kron(sp.csr_matrix(U), sp.identity(c), format="csr") @ self.J)


def sparse_block(rows, n_vars: int) -> SparseAffine:
    """``np.block`` for rows of `SparseAffine` and constant matrices (2-D blocks)."""
    heights = [np.shape(row[0].const if isinstance(row[0], SparseAffine) else row[0])[0] for row in rows]
    widths = [np.shape(b.const if isinstance(b, SparseAffine) else b)[1] for b in rows[0]]
    H, W = sum(heights), sum(widths)
    const = np.zeros((H, W))
    parts = []
    r0 = 0
    for row, h in zip(rows, heights):
        c0 = 0
        for b, w in zip(row, widths):
            if isinstance(b, SparseAffine):
                const[r0:r0 + h, c0:c0 + w] = b.const
                J = b.J.tocoo()
                i, j = np.divmod(J.row, w)
                parts.append(((r0 + i) * W + (c0 + j), J.col, J.data))
            else:
                const[r0:r0 + h, c0:c0 + w] = b
            c0 += w
        r0 += h
    if parts:
        rr, cc, vv = (np.concatenate(x) for x in zip(*parts))
    else:
        rr = cc = np.zeros(0, dtype=int)
        vv = np.zeros(0)
    return SparseAffine(const, sp.csr_matrix((vv, (rr, cc)), shape=(H * W, n_vars)))


def psd_data(F: SparseAffine) -> tuple:
    """Conic data of ``F(x) ⪰ 0`` (F symmetrised): ``(G, h, s)`` with ``vec(F(x)) = h − G x``."""
    s = F.shape[0]
    Fs = 0.5 * (F + F.T)
    return -Fs.J, Fs.const.ravel(), s
