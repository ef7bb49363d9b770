"""State-space realizations of a square transfer matrix: minimal, balanced, split at the imaginary axis.

What the positive-real test of :mod:`impedance_synth.analysis.positive_real` runs on:

* :func:`as_statespace`, :func:`square_system` — a python-control ``StateSpace`` from a model,
  a transfer function or ``(A, B, C[, D])``.
* :func:`split_realization` — a minimal realization (diagonal scaling, ``control.minreal``),
  split by an ordered real Schur form and a Sylvester equation into its imaginary-axis part
  ``Y_L`` (in real modal form, eigenvalues put exactly on the axis) and the rest ``Y_S``
  (square-root balanced when Hurwitz): ``Y = Y_L + Y_S``.  It also measures the scale that the
  shift δ of the positive-real test is relative to.  :func:`split_parts` and
  :func:`finish_split` are its two halves, before and after the frequency responses its scale
  is measured from, so that many realizations share one batched evaluation.
* :func:`frequency_response`, :func:`frequency_response_grid` — ``C (jωI − A)⁻¹ B + D``;
  :func:`frequency_response_many` — the same for many systems at once, in bounded batches.
* :func:`modal_forms`, :func:`modal_response` — the same responses from an eigendecomposition
  ``A = V Λ V⁻¹``: ``G(jω) = Σ_k (C v_k)(w_kᵀ B) / (jω − λ_k) + D``, one matrix product for all
  frequencies of a system instead of one LU factorisation per frequency.  Only for a
  well-conditioned V (:data:`MODAL_KAPPA_MAX`); callers use them to *screen* frequencies and
  evaluate the ones that decide a result with :func:`frequency_response_many`
  (:func:`impedance_synth.analysis.positive_real.frequency_verdicts_screened`).
* :func:`pole_moduli` — the moduli of the nonzero poles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg as sla

from impedance_synth.core.errors import DimensionError, InputTypeError
from impedance_synth.core.validate import as_matrix

if TYPE_CHECKING:  # annotations only; python-control is imported where it is used
    import control

__all__ = [
    "AXIS_RTOL",
    "AXIS_FLOOR",
    "SplitRealization",
    "as_statespace",
    "square_system",
    "split_realization",
    "frequency_response",
    "frequency_response_grid",
    "frequency_response_many",
    "split_parts",
    "finish_split",
    "pole_moduli",
    "max_norm2",
    "peak_candidates",
    "row_col_sums",
    "ModalForm",
    "modal_forms",
    "modal_response",
    "screened_peaks",
]

#: A pole λ ≠ 0 is on the imaginary axis if ``|Re λ| ≤ AXIS_RTOL · |λ|`` (plus a round-off floor).
AXIS_RTOL = 1e-9
#: Round-off floor of the imaginary-axis test, times ``eps · ‖A‖`` of the balanced realization.
AXIS_FLOOR = 1e4
#: Largest number of (system, frequency) pairs :func:`frequency_response_many` solves at once.
FREQUENCY_CHUNK = 2000
#: Largest condition number ``‖V‖_F ‖V⁻¹‖_F`` of the eigenvector matrix for which
#: :func:`modal_forms` returns a modal form (above it: None, evaluate by LU).  A balanced
#: Hurwitz realization of a damped mechanical port has ``κ ≈ 1–10``; a critically damped mode
#: (a Jordan block) drives it to ``1/√eps`` and beyond.
MODAL_KAPPA_MAX = 1e4
#: Frequencies per matrix product in :func:`modal_response`.  A (450, 13) × (13, 36) complex
#: product is handed to several BLAS threads, which on a loaded 2-core machine costs 1.2 ms
#: against 0.05 ms for the same product in blocks of 64 rows (measured, OpenBLAS 0.3.31).
MODAL_ROWS = 64
#: Screening tolerance of the modal evaluations, relative to the largest response: a modal and
#: an LU response must agree to half of it where both are computed (measured on the iiwa 14
#: problem: 7e-10), and frequencies are screened out only by more than it.
SCREEN_RTOL = 1e-8
#: Every PROBE_STRIDE-th frequency of a screened evaluation is also evaluated by LU, to check
#: the modal one across the band.
PROBE_STRIDE = 32

# --------------------------------------------------------------------------------------------
# Systems
# --------------------------------------------------------------------------------------------


def as_statespace(sys) -> control.StateSpace:
    """A python-control StateSpace from a model, a StateSpace, a TransferFunction or (A, B, C, D).

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction, object with A, B, C, or (A, B, C[, D])
        A model with attributes A, B, C (e.g. a port-Hamiltonian model) gets ``D = 0``.

    Returns
    -------
    control.StateSpace
    """
    import control  # here, not at import: python-control loads scipy.signal and matplotlib

    if isinstance(sys, control.StateSpace):
        return sys
    if isinstance(sys, control.TransferFunction):
        return control.ss(sys)
    if hasattr(sys, "A") and hasattr(sys, "B") and hasattr(sys, "C"):
        A, B, C = np.asarray(sys.A, float), np.asarray(sys.B, float), np.asarray(sys.C, float)
        return control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])))
    if isinstance(sys, (tuple, list)) and len(sys) in (3, 4):
        A = as_matrix("A", sys[0])
        B = as_matrix("B", sys[1], (A.shape[0], None))
        C = as_matrix("C", sys[2], (None, A.shape[0]))
        D = np.zeros((C.shape[0], B.shape[1])) if len(sys) == 3 else as_matrix("D", sys[3], (C.shape[0], B.shape[1]))
        return control.ss(A, B, C, D)
    raise InputTypeError("expected a StateSpace, TransferFunction, model with A, B, C, or (A, B, C[, D]); "
                         f"got {type(sys).__name__}")


def square_system(sys) -> control.StateSpace:
    """:func:`as_statespace` of a square transfer matrix (as many outputs as inputs).

    Raises
    ------
    DimensionError
        When the numbers of inputs and outputs differ.
    """
    ss = as_statespace(sys)
    if ss.ninputs != ss.noutputs:
        raise DimensionError(f"an admittance is square: got {ss.noutputs} outputs for {ss.ninputs} inputs")
    return ss


# --------------------------------------------------------------------------------------------
# Realization: minimal, balanced, split at the imaginary axis
# --------------------------------------------------------------------------------------------


@dataclass
class SplitRealization:
    """``Y = C_L (sI − A_L)⁻¹ B_L + C_S (sI − A_S)⁻¹ B_S + D`` (scaled by 1/scale)."""

    A_L: np.ndarray
    B_L: np.ndarray
    C_L: np.ndarray
    A_S: np.ndarray
    B_S: np.ndarray
    C_S: np.ndarray
    D: np.ndarray
    scale: float
    n_minimal: int
    poles: np.ndarray
    rhp: int
    axis_poles: np.ndarray
    wc: float = 1.0
    rest_scale: float = 1.0

    @property
    def delta_unit(self) -> float:
        """The size δ is relative to, in the scaled units: the peak of Y_S, or 1 if Y_S = 0."""
        return self.rest_scale if self.rest_scale > 0 else 1.0


def _arrays(sys) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C, D)`` of a square system, as float arrays (:func:`square_system` without building one)."""
    if isinstance(sys, (tuple, list)) and len(sys) in (3, 4):
        A = as_matrix("A", sys[0])
        B = as_matrix("B", sys[1], (A.shape[0], None))
        C = as_matrix("C", sys[2], (None, A.shape[0]))
        D = np.zeros((C.shape[0], B.shape[1])) if len(sys) == 3 else as_matrix("D", sys[3], (C.shape[0], B.shape[1]))
        if C.shape[0] != B.shape[1]:
            raise DimensionError(f"an admittance is square: got {C.shape[0]} outputs for {B.shape[1]} inputs")
        return A, B, C, D
    ss = square_system(sys)
    return tuple(np.asarray(x, dtype=float) for x in (ss.A, ss.B, ss.C, ss.D))


def _minreal(A, B, C) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``control.minreal`` of ``(A, B, C)``: SLICOT ``tb01pd`` called as python-control calls it.

    Called directly (as :mod:`impedance_synth.analysis.hinf_norm` calls ``ab13dd``): the batched
    checks reduce thousands of realizations and python-control builds three ``StateSpace``
    objects around each call.  Same routine, same arguments, same numbers.
    """
    from slycot import tb01pd

    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    Bw = np.empty((n, max(m, p)))
    Bw[:, :m] = B
    Cw = np.empty((max(p, m), n))
    Cw[:p, :] = C
    Ar, Br, Cr, nr = tb01pd(n, m, p, A, Bw, Cw, tol=None)
    return Ar[:nr, :nr], Br[:nr, :m], Cr[:p, :nr]


def _minimal(A, B, C, D) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    if A.shape[0] == 0:
        return A, B, C, D
    # diagonal scaling first: the joint stiffness (1e6) and the masses (1) differ by decades
    _, (s, _perm) = sla.matrix_balance(A, permute=False, separate=True)
    A, B, C = A * (1.0 / s)[:, None] * s[None, :], B / s[:, None], C * s[None, :]
    A, B, C = (np.asarray(x, dtype=float) for x in _minreal(A, B, C))
    if A.shape[0]:
        _, (s, _perm) = sla.matrix_balance(A, permute=False, separate=True)
        A, B, C = A * (1.0 / s)[:, None] * s[None, :], B / s[:, None], C * s[None, :]
    return A, B, C, D


def _on_axis(lam: np.ndarray, normA: float) -> np.ndarray:
    floor = AXIS_FLOOR * np.finfo(float).eps * max(normA, 1.0)
    return np.abs(lam.real) <= AXIS_RTOL * np.abs(lam) + floor


def _balance_stable(A, B, C):
    """Square-root balanced realization of a Hurwitz (A, B, C); falls back to the input."""
    if A.shape[0] == 0:
        return A, B, C
    try:
        Wc = sla.solve_continuous_lyapunov(A, -B @ B.T)
        Wo = sla.solve_continuous_lyapunov(A.T, -C.T @ C)

        def sqrtm_psd(W):
            lam, V = np.linalg.eigh(0.5 * (W + W.T))
            lam = np.clip(lam, lam.max() * 1e-15 if lam.max() > 0 else 0.0, None)
            return V * np.sqrt(lam)

        Lc, Lo = sqrtm_psd(Wc), sqrtm_psd(Wo)
        U, sig, Vt = np.linalg.svd(Lo.T @ Lc)
        if sig[-1] <= sig[0] * 1e-13:
            return A, B, C
        T = Lc @ Vt.T / np.sqrt(sig)
        Ti = (U / np.sqrt(sig)).T @ Lo.T
        if not np.all(np.isfinite(T)) or np.linalg.norm(Ti @ T - np.eye(A.shape[0])) > 1e-6:
            return A, B, C
        return Ti @ A @ T, Ti @ B, C @ T
    except (np.linalg.LinAlgError, ValueError):
        return A, B, C


def _lossless_canonical(A, B, C):
    """Real modal form of the imaginary-axis part, with its eigenvalues put exactly on the axis.

    Each simple pole at 0 becomes a 1×1 block ``[0]``, each pair ±jω a block
    ``[[0, ω], [−ω, 0]]``; each block is scaled so that its rows of B and columns of C have the
    same norm.  If the part is not diagonalizable (a Jordan block: a multiple pole, not positive
    real) the Schur block is returned with its diagonal zeroed.
    """
    nL = A.shape[0]
    if nL == 0:
        return A, B, C
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) > 1e10:
        A = A.copy()
        A[np.diag_indices(nL)] = 0.0
        return A, B, C
    tol = 1e-7 * max(float(np.max(np.abs(lam))), 1.0)
    cols, blocks = [], []
    for i in np.argsort(np.abs(lam.imag)):
        w = float(lam[i].imag)
        if w < -tol:
            continue
        v = V[:, i]
        if abs(w) <= tol:
            v = v * np.exp(-1j * np.angle(v[np.argmax(np.abs(v))]))  # make it real
            cols.append(v.real[:, None])
            blocks.append(np.zeros((1, 1)))
        else:
            cols.append(np.column_stack([v.real, v.imag]))
            blocks.append(np.array([[0.0, w], [-w, 0.0]]))
    T = np.hstack(cols)
    if T.shape != (nL, nL) or np.linalg.cond(T) > 1e10:
        A = A.copy()
        A[np.diag_indices(nL)] = 0.0
        return A, B, C
    Bn, Cn = np.linalg.solve(T, B), C @ T
    k = 0
    for blk in blocks:
        m = blk.shape[0]
        nb, nc = np.linalg.norm(Bn[k:k + m]), np.linalg.norm(Cn[:, k:k + m])
        if nb > 0 and nc > 0:
            t = math.sqrt(nc / nb)
            Bn[k:k + m] /= t
            Cn[:, k:k + m] *= t
        k += m
    return sla.block_diag(*blocks), Bn, Cn


@dataclass
class _SplitParts:
    """A split realization before its scale: the frequencies its scale is measured at.

    ``peak_omega`` are evaluated on ``(A_S, B_S, C_S, D)`` and ``near_omega`` on the unsplit
    minimal ``(A, B, C, D)`` (:func:`split_realization`); :func:`finish_split` takes their
    responses, so that many realizations can be evaluated in one batch
    (:func:`frequency_response_many`).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    A_L: np.ndarray
    B_L: np.ndarray
    C_L: np.ndarray
    A_S: np.ndarray
    B_S: np.ndarray
    C_S: np.ndarray
    lam: np.ndarray
    axis: np.ndarray
    rhp: int
    wc: float
    peak_omega: np.ndarray
    near_omega: np.ndarray

    @property
    def rest(self) -> tuple:
        """``(A_S, B_S, C_S, D)``: the system ``peak_omega`` is evaluated on."""
        return self.A_S, self.B_S, self.C_S, self.D

    @property
    def full(self) -> tuple:
        """``(A, B, C, D)``: the system ``near_omega`` is evaluated on."""
        return self.A, self.B, self.C, self.D


def split_parts(sys) -> _SplitParts | SplitRealization:
    """The part of :func:`split_realization` before its frequency responses.

    Returns the finished :class:`SplitRealization` when Y has no states (nothing to evaluate).
    """
    A, B, C, D = _minimal(*_arrays(sys))
    nx, m = A.shape[0], B.shape[1]
    if nx == 0:
        scale = max(float(np.linalg.norm(D, 2)), np.finfo(float).tiny)
        e = np.zeros((0, 0))
        return SplitRealization(e, np.zeros((0, m)), np.zeros((m, 0)), e, np.zeros((0, m)), np.zeros((m, 0)), D / scale,
                      scale, 0, np.zeros(0, complex), 0, np.zeros(0, complex), 1.0)
    normA = norm2(A)
    lam = np.linalg.eigvals(A)
    axis = _on_axis(lam, normA)
    rhp = int(np.sum((lam.real > 0) & ~axis))

    floor = AXIS_FLOOR * np.finfo(float).eps * max(normA, 1.0)

    def select(re, im):  # _on_axis of one eigenvalue (called by LAPACK for each: kept scalar)
        return abs(re) <= AXIS_RTOL * abs(complex(re, im)) + floor

    T, Zs, sdim = sla.schur(A, output="real", sort=select)
    nL = int(sdim)
    T11, T12, T22 = T[:nL, :nL], T[:nL, nL:], T[nL:, nL:]
    X = sla.solve_sylvester(T11, -T22, -T12) if nL and nL < nx else np.zeros((nL, nx - nL))
    S = np.block([[np.eye(nL), X], [np.zeros((nx - nL, nL)), np.eye(nx - nL)]])
    Si = np.block([[np.eye(nL), -X], [np.zeros((nx - nL, nL)), np.eye(nx - nL)]])
    Bt = Si @ Zs.T @ B
    Ct = C @ Zs @ S
    A_L, B_L, C_L = _lossless_canonical(T11, Bt[:nL], Ct[:, :nL])
    A_S, B_S, C_S = T22, Bt[nL:], Ct[:, nL:]
    if rhp == 0:
        A_S, B_S, C_S = _balance_stable(A_S, B_S, C_S)
    # scale: the peak of the rest, and the typical size of Y within a decade of the
    # characteristic frequency (geometric mean, on points that avoid the axis poles)
    mags = pole_moduli(lam)
    wc = float(np.exp(np.mean(np.log(mags)))) if mags.size else 1.0
    grid = np.logspace(np.log10(wc) - 4, np.log10(wc) + 4, 81)
    peak_w = np.concatenate([grid, np.abs(lam[~axis].imag), np.abs(lam[~axis])]) if rhp == 0 else np.zeros(0)
    near = wc * np.logspace(-1, 1, 21) * 1.0137
    near = near[np.min(np.abs(lam[None, :] - 1j * near[:, None]), axis=1) > 1e-3 * near]
    return _SplitParts(A, B, C, D, A_L, B_L, C_L, A_S, B_S, C_S, lam, axis, rhp, wc, peak_w[peak_w > 0], near)


def finish_split(parts: _SplitParts, G_peak: np.ndarray | None, G_near: np.ndarray, *,
                 peak: float | None = None) -> SplitRealization:
    """:func:`split_realization` from :func:`split_parts` and the responses at its frequencies.

    Parameters
    ----------
    parts : _SplitParts
    G_peak : ndarray, shape (len(parts.peak_omega), m, m), or None
        ``parts.rest`` at ``parts.peak_omega`` (None when ``peak`` is given).
    G_near : ndarray, shape (len(parts.near_omega), m, m)
        ``parts.full`` at ``parts.near_omega``.
    peak : float, optional
        ``max ‖G_peak‖₂`` when the caller has it (from a modal evaluation, units of Y).
    """
    if peak is None:
        # the largest norm, without nan (the norms were maximised one by one from 0)
        finite = ~np.any(np.isnan(G_peak), axis=(1, 2))
        peak = max(max_norm2(G_peak[finite]), 0.0) if np.any(finite) else 0.0
    near = norms2(G_near)
    typical = near[(near > 0) & np.isfinite(near)]
    full_c = float(np.exp(np.mean(np.log(typical)))) if typical.size else 0.0
    D = parts.D
    nD = norm2(D)
    scale = max(peak, full_c, nD, np.finfo(float).tiny)
    rest = max(peak, nD) / scale
    return SplitRealization(parts.A_L, parts.B_L, parts.C_L / scale, parts.A_S, parts.B_S, parts.C_S / scale, D / scale,
                            scale, parts.A.shape[0], parts.lam, parts.rhp, parts.lam[parts.axis], parts.wc, rest)


def split_realization(sys) -> SplitRealization:
    """Minimal, balanced realization of a square Y split into its imaginary-axis part and the rest.

    Computed once and passed as ``realization=`` to :func:`frequency_test` and
    :func:`kyp_test` when both are run on the same Y (see the module notes).
    """
    parts = split_parts(sys)
    if isinstance(parts, SplitRealization):
        return parts
    return finish_split(parts, frequency_response_grid(*parts.rest, parts.peak_omega),
                        frequency_response_grid(*parts.full, parts.near_omega))


def frequency_response(A, B, C, D, w: float) -> np.ndarray:
    """``C (jωI − A)⁻¹ B + D`` at one frequency ω (rad/s), shape (p, m)."""
    if A.shape[0] == 0:
        return D.astype(complex)
    return C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B) + D


def frequency_response_grid(A, B, C, D, omega: np.ndarray) -> np.ndarray:
    """``C (jωI − A)⁻¹ B + D`` at every ω of ``omega`` at once, shape (len(omega), p, m)."""
    if A.shape[0] == 0:
        return np.broadcast_to(D.astype(complex), (omega.size,) + D.shape).copy()
    n = A.shape[0]
    X = np.linalg.solve(1j * omega[:, None, None] * np.eye(n) - A, np.broadcast_to(B, (omega.size,) + B.shape))
    return C @ X + D


def frequency_response_many(systems, omegas, *, chunk: int = FREQUENCY_CHUNK) -> list[np.ndarray | None]:
    """:func:`frequency_response_grid` of many systems, each at its own frequencies, in batches.

    Systems of equal shape are stacked, with their (system, ω) pairs, into one
    ``np.linalg.solve`` of at most ``chunk`` pairs at a time (memory: ``chunk · n² · 16`` bytes);
    each system's response is the same number by number as its own
    :func:`frequency_response_grid`.

    Parameters
    ----------
    systems : sequence of tuple (A, B, C, D)
        ``A`` shape (n, n), ``B`` (n, m), ``C`` (p, n), ``D`` (p, m).
    omegas : sequence of ndarray
        Frequencies of each system, rad/s.
    chunk : int
        Largest number of (system, ω) pairs solved at once.

    Returns
    -------
    list of ndarray or None
        Shape (len(omegas[i]), p, m) each; None for a system with ``jωI − A`` singular at one of
        its frequencies (where :func:`frequency_response_grid` raises ``LinAlgError``).
    """
    out: list[np.ndarray | None] = [None] * len(systems)
    groups: dict[tuple, list[int]] = {}
    for i, (A, B, C, D) in enumerate(systems):
        w = np.asarray(omegas[i], dtype=float)
        if A.shape[0] == 0 or w.size == 0:
            out[i] = frequency_response_grid(A, B, C, D, w)
        else:
            groups.setdefault((A.shape, B.shape, C.shape), []).append(i)
    for members in groups.values():
        # batches of whole systems with at most `chunk` pairs (one system may exceed it alone)
        batch, size = [], 0
        for i in members + [None]:
            w_i = 0 if i is None else np.asarray(omegas[i]).size
            if batch and (i is None or size + w_i > chunk):
                _response_batch(systems, omegas, batch, out)
                batch, size = [], 0
            if i is not None:
                batch.append(i)
                size += w_i
    return out


def _response_batch(systems, omegas, batch: list[int], out: list) -> None:
    counts = [np.asarray(omegas[i]).size for i in batch]
    owner = np.repeat(np.arange(len(batch)), counts)
    w = np.concatenate([np.asarray(omegas[i], dtype=float).ravel() for i in batch])
    A, B, C, D = (np.stack([systems[i][k] for i in batch]) for k in range(4))
    n = A.shape[1]
    # jωI − A entry by entry as frequency_response_grid forms it (0 − a off the diagonal)
    M = np.zeros((w.size, n, n), complex)
    np.subtract(0.0, A[owner], out=M.real)
    M.imag[:, np.arange(n), np.arange(n)] = w[:, None]
    try:
        G = C[owner] @ np.linalg.solve(M, B[owner]) + D[owner]
    except np.linalg.LinAlgError:  # one of them singular: each on its own
        for i in batch:
            try:
                out[i] = frequency_response_grid(*systems[i], np.asarray(omegas[i], dtype=float))
            except np.linalg.LinAlgError:
                out[i] = None
        return
    for j, piece in zip(batch, np.split(G, np.cumsum(counts)[:-1])):
        out[j] = piece


def row_col_sums(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sums of a stack of small matrices over their columns and rows: shapes (K, m) and (K, p).

    ``np.sum(X, axis=1), np.sum(X, axis=2)`` of X (shape (K, p, m)), the same numbers (the entries
    are added in the same order), by one slice addition per row or column: numpy's reductions over
    axes of length 6 or 7 cost about eight times as much (measured 45 µs against 6 µs at K = 443).
    """
    cols = X[:, 0, :].copy()
    for i in range(1, X.shape[1]):
        cols += X[:, i, :]
    rows = X[:, :, 0].copy()
    for j in range(1, X.shape[2]):
        rows += X[:, :, j]
    return cols, rows


def norm2(X: np.ndarray) -> float:
    """``np.linalg.norm(X, 2)`` of one non-empty matrix: its largest singular value.

    The same number (numpy's norm takes the largest of the same ``svd`` values) without the axis
    handling around it, which costs about as much as the SVD of a 7×7 matrix; the checks of
    many poses take thousands of these.
    """
    return float(np.linalg.svd(X, compute_uv=False)[0])


def norms2(G: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(G, 2, axis=(1, 2))`` of a stack of matrices, shape (K, p, m) → (K,) (see `norm2`)."""
    return np.linalg.svd(G, compute_uv=False)[:, 0] if G.shape[0] else np.zeros(0)


def max_norm2(G: np.ndarray) -> float:
    """``max_k ‖G[k]‖₂`` of a stack of matrices, shape (K, p, m); nan if any entry is nan.

    The same number as ``np.max(np.linalg.norm(G, 2, axis=(1, 2)))`` with singular values
    computed only at :func:`peak_candidates`.
    """
    if G.shape[0] == 0:
        raise ValueError("max_norm2 of an empty stack")
    return float(np.max(norms2(G[peak_candidates(G)])))


def peak_candidates(G: np.ndarray, slack: float = 0.0) -> np.ndarray:
    """Indices k where ``‖G[k]‖₂`` can be ``max_k ‖G[k]‖₂``, also after an error of up to ``slack``.

    Every ``‖G[k]‖₂`` is at least the largest column or row norm of ``G[k]`` (the norm of the
    matrix where that is largest bounds the maximum from below) and at most
    ``min(‖G[k]‖_F, √(‖G[k]‖₁ ‖G[k]‖_∞))`` and, with ``M = G[k]ᴴ G[k]``, at most
    ``‖M⁸‖_F^(1/16)`` (``‖M⁸‖_F ≥ λ_max(M)⁸``, within a factor ``min(p, m)^(1/16)``).  A matrix
    whose upper bound is below the lower bound (with a margin for round-off) cannot reach the
    maximum; with ``slack > 0`` the bounds are widened by it, so that the candidates of a
    computed ``G`` hold the maximum of any ``G'`` with ``‖G'[k] − G[k]‖₂ ≤ slack`` at every k.

    Parameters
    ----------
    G : ndarray, shape (K, p, m)
    slack : float
        Error bound of G in the 2-norm (units of G).

    Returns
    -------
    ndarray of int
        Sorted indices (all of them when G is not finite).
    """
    K = G.shape[0]
    A2 = G.real ** 2 + G.imag ** 2
    F = np.sqrt(np.sum(A2.reshape(K, -1), axis=1))
    if K == 0 or not np.all(np.isfinite(F)):
        return np.arange(K)
    cols2, rows2 = row_col_sums(A2)
    line = np.maximum(np.max(cols2, axis=1), np.max(rows2, axis=1))
    i0 = int(np.argmax(line))
    lower = (1.0 - 1e-9) * max(float(np.sqrt(line[i0])), norm2(G[i0])) - 2.0 * slack
    # The 1-∞ bound only where the Frobenius one leaves a chance (it is at most F): the same set,
    # for the square roots of a few matrices instead of all.  i0 is among them (its upper bound is
    # at least ‖G[i0]‖₂ ≥ lower), so the largest upper bound below is also the largest of all.
    pre = np.flatnonzero(F >= lower)
    cols, rows = row_col_sums(np.sqrt(A2[pre]))
    upper = np.minimum(F[pre], np.sqrt(np.max(cols, axis=1) * np.max(rows, axis=1)))
    keep = pre[upper >= lower]
    if keep.size > 8 and lower > 0.5 * float(np.max(upper)):
        top = float(np.max(F[keep]))
        Gk = G[keep] / top  # entries ≤ 1, and λ_max(M) ≥ 1/(4 min(p, m)²) on these: no underflow
        M = np.conj(np.swapaxes(Gk, 1, 2)) @ Gk
        for _ in range(3):
            M = M @ M
        upper8 = np.sqrt(np.sqrt(np.sqrt(np.sqrt(np.sqrt(np.sum((M.real ** 2 + M.imag ** 2).reshape(keep.size, -1),
                                                                   axis=1)))))) * top
        keep = keep[upper8 * (1.0 + 1e-12) >= lower]
    return keep


@dataclass
class ModalForm:
    """``A = V diag(λ) W`` with ``W = V⁻¹`` (complex), for :func:`modal_response`."""

    lam: np.ndarray
    V: np.ndarray
    W: np.ndarray
    kappa: float


def modal_forms(As) -> list[ModalForm | None]:
    """Eigendecompositions of many square matrices (stacked where they share a shape).

    Parameters
    ----------
    As : sequence of ndarray, shape (n, n) each

    Returns
    -------
    list of ModalForm or None
        None for an empty matrix, a non-finite decomposition or an eigenvector matrix with
        ``‖V‖_F ‖V⁻¹‖_F > MODAL_KAPPA_MAX`` (nearly defective: the modal sum would lose
        digits to cancellation).
    """
    out: list[ModalForm | None] = [None] * len(As)
    groups: dict[tuple, list[int]] = {}
    for i, A in enumerate(As):
        if A.shape[0]:
            groups.setdefault(A.shape, []).append(i)
    for members in groups.values():
        stack = np.stack([As[i] for i in members])
        if not np.all(np.isfinite(stack)):
            continue
        lam, V = np.linalg.eig(stack)
        with np.errstate(all="ignore"):
            try:
                W = np.linalg.inv(V)
            except np.linalg.LinAlgError:  # one of them singular: each on its own
                W = np.stack([np.linalg.pinv(v) for v in V])
            kappa = np.linalg.norm(V, axis=(1, 2)) * np.linalg.norm(W, axis=(1, 2))
        for j, i in enumerate(members):
            if np.isfinite(kappa[j]) and kappa[j] <= MODAL_KAPPA_MAX:
                out[i] = ModalForm(lam[j], V[j], W[j], float(kappa[j]))
    return out


def modal_response(mf: ModalForm, B, C, D, omega) -> np.ndarray:
    """``Σ_k (C v_k)(w_kᵀ B) / (jω − λ_k) + D`` at every ω of ``omega``, shape (len(omega), p, m).

    ``C (jωI − A)⁻¹ B + D`` from the modal form of A: one ``(W, n) × (n, p·m)`` product.  Its
    round-off grows with ``mf.kappa``; it agrees with :func:`frequency_response_grid` to round-off
    for a well-conditioned V but not digit for digit.
    """
    omega = np.asarray(omega, dtype=float).ravel()
    CV, WB = C @ mf.V, mf.W @ B
    p, m = C.shape[0], B.shape[1]
    # complex R: a product of complex and real arrays does not go through BLAS
    R = (CV.T[:, :, None] * WB[:, None, :]).reshape(mf.lam.size, p * m).astype(complex, copy=False)
    X = 1.0 / (1j * omega[:, None] - mf.lam[None, :])
    G = np.empty((omega.size, p * m), complex)
    for start in range(0, omega.size, MODAL_ROWS):  # small products: one BLAS thread, no hand-off
        G[start:start + MODAL_ROWS] = X[start:start + MODAL_ROWS] @ R
    return G.reshape(omega.size, p, m) + D


def pole_moduli(poles: np.ndarray) -> np.ndarray:
    """``|λ|`` of the poles, without those below ``1e-8`` of the largest (the poles at s = 0), 1/s."""
    mags = np.abs(np.asarray(poles))
    return mags[mags > 1e-8 * float(np.max(mags))] if mags.size and np.max(mags) > 0 else mags[:0]


def screened_peaks(systems, omegas, modal, *, respond=None, stride: int = PROBE_STRIDE) -> list[float | None]:
    """``max_ω ‖G(jω)‖₂`` of many systems by LU, at the frequencies where a modal evaluation says it can be.

    For each system with a modal form, the modal responses at all its frequencies give the
    :func:`peak_candidates` for an error ``e = SCREEN_RTOL · max_ω ‖G(jω)‖_F``; those (and every
    ``stride``-th frequency, as a check) are evaluated by LU (``respond``).  If the two
    evaluations agree to ``e/2`` there (Frobenius norm), the maximum over the candidates is
    ``max_norm2`` of the LU responses at all frequencies, number for number.

    Parameters
    ----------
    systems : sequence of tuple (A, B, C, D)
    omegas : sequence of ndarray
        Frequencies of each, rad/s.
    modal : sequence of ModalForm or None
        :func:`modal_forms` of each A.
    respond : callable, optional
        LU evaluation, ``respond(systems, omegas)`` (default :func:`frequency_response_many`).
    stride : int

    Returns
    -------
    list of float or None
        The peak (≥ 0), or None where there is no modal form, the modal responses are not
        finite, LU fails or the check fails (the caller then evaluates every frequency by LU).
    """
    respond = frequency_response_many if respond is None else respond
    out: list[float | None] = [None] * len(systems)
    jobs = []
    for i, (sysm, w, mf) in enumerate(zip(systems, omegas, modal)):
        w = np.asarray(w, dtype=float)
        if not isinstance(mf, ModalForm) or w.size == 0:
            continue
        Gf = modal_response(mf, *sysm[1:], w)
        F = np.sqrt(np.sum((Gf.real ** 2 + Gf.imag ** 2).reshape(w.size, -1), axis=1))
        if not np.all(np.isfinite(F)):
            continue
        e = SCREEN_RTOL * float(np.max(F))
        pc = peak_candidates(Gf, e)
        probes = np.union1d(pc, np.arange(0, w.size, stride))
        jobs.append((i, Gf, e, pc, probes))
    Gx = respond([systems[i] for i, *_ in jobs], [np.asarray(omegas[i], dtype=float)[pr] for i, *_, pr in jobs])
    for (i, Gf, e, pc, probes), G in zip(jobs, Gx):
        if G is None or not np.all(np.isfinite(G)):
            continue
        if np.all(np.sqrt(np.sum(np.abs(G - Gf[probes]) ** 2, axis=(1, 2))) <= 0.5 * e):
            out[i] = max(float(np.max(norms2(G[np.isin(probes, pc)]))), 0.0)
    return out
