"""LMI 1 / LMI 2 of Larby & Forni re-assembled from the paper's definitions, in numpy.

The checks of :mod:`impedance_synth.analysis.certificates` evaluate a returned certificate
``(γ, Q, L)`` with these functions, never with the synthesis code that produced it:

* :func:`lmi_matrix` — ``M̄(P_i, γ, Q, L)`` of eq. (8) (continuous time), or the sampled-data
  counterpart ``−M_d`` of :func:`impedance_synth.analysis.sampled.sampled_lmi_matrix` (a
  zero-order-hold controller at period h);
* :func:`lmi_gamma` — the smallest γ that given ``Q, L`` certify at one linearisation, by the
  Schur complement of the γ blocks;
* :func:`lmi_matrices`, :func:`lmi_gammas` — the same at many poses at once (stacked arrays);
* :func:`gain_matrix` — ``K = L Q⁻¹ = L P`` of eq. (7c), with ``P = Q⁻¹`` of eq. (9), so that
  ``[K1 K2] = [L1 L2] P`` is eq. (10).

The same matrices are assembled by :mod:`impedance_synth.design.hinf.lmi` for the solver.  The
repetition is deliberate: this module is the independent re-assembly that the check relies on,
so it does not import the design (the analysis layer never does) and a mistake in one copy shows
up as a failed claim rather than being shared by the design and its check.
"""

from __future__ import annotations

import math

import numpy as np

from impedance_synth.analysis.sampled import sampled_lmi_matrix
from impedance_synth.core.errors import DimensionError, InputError
from impedance_synth.core.validate import as_matrix
from impedance_synth.opspace.plant import LinearPlant

__all__ = ["lmi_matrix", "lmi_matrices", "lmi_gamma", "lmi_gammas", "gammas_of", "gain_matrix"]


def _check(plant: LinearPlant, Q, L, delay: int = 0) -> tuple[np.ndarray, np.ndarray]:
    n = plant.n
    na = 2 * n + int(delay) * n  # x and, with a delay, the pending forces
    return as_matrix("Q", Q, (na, na)), as_matrix("L", L, (n, na))


def _gamma(gamma) -> float:
    try:
        g = float(gamma)
    except (TypeError, ValueError) as e:
        raise InputError(f"gamma must be a positive finite number, got {gamma!r}") from e
    if not (math.isfinite(g) and g > 0.0):
        raise InputError(f"gamma must be a positive finite number, got {gamma!r}")
    return g


def lmi_matrix(plant: LinearPlant, gamma: float, Q, L, *, sample_time: float | None = None,
               delay: int = 0) -> np.ndarray:
    """``M̄(P_i, γ, Q, L)`` of Larby & Forni, eq. (8); ``≺ 0`` certifies ``‖F_d → y‖∞ < γ``.

    Parameters
    ----------
    plant : LinearPlant
        The linearisation ``P_i`` of eq. (7): N coordinates, m disturbance inputs, p outputs.
    gamma : float
        The bound γ > 0.
    Q : array_like, shape (2N, 2N)
        LMI variable (symmetric; used as given).
    L : array_like, shape (N, 2N)
        LMI variable.
    sample_time : float, optional
        Sample time h (s) of a zero-order-hold controller: the matrix is then ``−M_d`` of
        :func:`impedance_synth.analysis.sampled.sampled_lmi_matrix` (the discrete bounded-real
        inequality, assembled from python-control's discretisation).
    delay : int
        Samples of computational delay (with a sample time): the inequality of the loop whose
        state holds the pending forces, Q of size 2N + delay·N and ``L = [K, 0] Q``
        (:func:`impedance_synth.analysis.sampled.sampled_lmi_matrix`).

    Returns
    -------
    ndarray, shape (2N + m + p, 2N + m + p), or (2 n_a + m + p, ·) with a sample time (n_a = 2N + delay·N)
        ``[[Q Aᵢᵀ − Lᵀ B1ᵢᵀ + Aᵢ Q − B1ᵢ L, B2ᵢ, Q Cᵢᵀ], [B2ᵢᵀ, −γI, 0], [Cᵢ Q, 0, −γI]]``.

    References
    ----------
    Larby & Forni, eq. (8), LMI 1 and LMI 2.
    """
    g = _gamma(gamma)
    if delay and sample_time is None:
        raise InputError(f"delay = {delay} samples needs a sample time")
    Q, L = _check(plant, Q, L, delay)
    if sample_time is not None:
        return sampled_lmi_matrix(plant, g, Q, L, sample_time, delay)
    m, p = plant.n_inputs, plant.n_outputs
    top_left = Q @ plant.A.T - L.T @ plant.B1.T + plant.A @ Q - plant.B1 @ L
    CQ = plant.C @ Q
    return np.block(
        [
            [top_left, plant.B2, CQ.T],
            [plant.B2.T, -g * np.eye(m), np.zeros((m, p))],
            [CQ, np.zeros((p, m)), -g * np.eye(p)],
        ]
    )


def lmi_gamma(plant: LinearPlant, Q, L, *, sample_time: float | None = None, delay: int = 0) -> float:
    """Smallest γ with ``M̄(P_i, γ, Q, L) ≺ 0`` (an infimum, not attained).

    ``M̄ = [[X, G], [Gᵀ, −γI]]`` (the two γ blocks together) is negative definite iff ``X ≺ 0``
    and ``γ > λ_max(Gᵀ (−X)⁻¹ G)`` (Schur complement).  Continuous time: X is the top-left
    block of eq. (8) and ``G = [B2ᵢ, Q Cᵢᵀ]``; with a sample time the same holds for
    ``−M_d = −[[W, G], [Gᵀ, γI]]`` with ``−X = W``.

    Parameters
    ----------
    plant : LinearPlant
        Linearisation, eq. (7).
    Q : array_like, shape (2N, 2N)
        Symmetrised before use.
    L : array_like, shape (N, 2N)
    sample_time : float, optional
        Sample time h (s) of a zero-order-hold controller.
    delay : int
        Samples of computational delay (with a sample time), as for :func:`lmi_matrix`.

    Returns
    -------
    float
        ``λ_max(Gᵀ (−X)⁻¹ G)``, or ``inf`` when ``X`` is not negative definite.
    """
    Q, L = _check(plant, Q, L, delay)
    Qs = 0.5 * (Q + Q.T)
    # The γ-free part: M̄ at γ = 1 plus the identity on the γ blocks.
    M1 = lmi_matrix(plant, 1.0, Qs, L, sample_time=sample_time, delay=delay)
    k = M1.shape[0] - plant.n_inputs - plant.n_outputs
    negX = -0.5 * (M1[:k, :k] + M1[:k, :k].T)
    G = M1[:k, k:]
    try:
        U = np.linalg.cholesky(negX)  # −X = U Uᵀ
    except np.linalg.LinAlgError:
        return math.inf
    Y = np.linalg.solve(U, G)  # Gᵀ (−X)⁻¹ G = Yᵀ Y
    return float(np.linalg.norm(Y, 2) ** 2)


def lmi_matrices(plants, gamma: float, Q, L, *, sample_time: float | None = None, delay: int = 0) -> np.ndarray:
    """:func:`lmi_matrix` of every plant, stacked: shape (P, s, s).

    Continuous time: the blocks are written into one array from batched products (``A_i Q`` of
    every pose in one ``matmul``); with a sample time :func:`lmi_matrix` pose by pose.

    Parameters
    ----------
    plants : sequence of LinearPlant
        Linearisations of one shape (N, m, p).
    gamma, Q, L, sample_time, delay
        As for :func:`lmi_matrix`.

    Returns
    -------
    ndarray, shape (P, 2N + m + p, 2N + m + p) (or (P, 4N + m + p, ·) with a sample time)
    """
    plants = list(plants)
    g = _gamma(gamma)
    Q, L = _check(plants[0], Q, L, delay)
    shapes = sorted({(P.n, P.n_inputs, P.n_outputs) for P in plants})
    if len(shapes) != 1:
        raise DimensionError(f"plants must share one shape (N, m, p) to be stacked, got {shapes}")
    if sample_time is not None:
        return np.stack([lmi_matrix(P, g, Q, L, sample_time=sample_time, delay=delay) for P in plants])
    A = np.stack([P.A for P in plants])
    B1 = np.stack([P.B1 for P in plants])
    B2 = np.stack([P.B2 for P in plants])
    C = np.stack([P.C for P in plants])
    n2, m, p = A.shape[1], B2.shape[2], C.shape[1]
    CQ = C @ Q
    M = np.zeros((len(plants), n2 + m + p, n2 + m + p))
    M[:, :n2, :n2] = Q @ np.swapaxes(A, 1, 2) - L.T @ np.swapaxes(B1, 1, 2) + A @ Q - B1 @ L
    M[:, :n2, n2:n2 + m] = B2
    M[:, :n2, n2 + m:] = np.swapaxes(CQ, 1, 2)
    M[:, n2:n2 + m, :n2] = np.swapaxes(B2, 1, 2)
    M[:, n2 + m:, :n2] = CQ
    d = np.arange(n2, n2 + m + p)
    M[:, d, d] = -g
    return M


def lmi_gammas(plants, Q, L, *, sample_time: float | None = None, delay: int = 0) -> np.ndarray:
    """:func:`lmi_gamma` of every plant, shape (P,), from :func:`lmi_matrices` with batched factorisations.

    Where some pose's ``−X`` is not positive definite (its γ is ``inf``) every pose is done by
    :func:`lmi_gamma` on its own.
    """
    plants = list(plants)
    Q, L = _check(plants[0], Q, L, delay)
    Qs = 0.5 * (Q + Q.T)
    return gammas_of(lmi_matrices(plants, 1.0, Qs, L, sample_time=sample_time, delay=delay), plants, Qs, L,
                     sample_time=sample_time, delay=delay)


def gammas_of(M: np.ndarray, plants, Q, L, *, sample_time: float | None = None, delay: int = 0) -> np.ndarray:
    """:func:`lmi_gammas` from the stacked :func:`lmi_matrices` ``M`` of ``plants`` at any γ (Q symmetric).

    Only the blocks without γ are read (``X`` and ``G`` of :func:`lmi_gamma`), so a caller that has
    assembled M̄ at its γ gets the smallest certified γ of every pose without assembling again.
    """
    k = M.shape[1] - plants[0].n_inputs - plants[0].n_outputs
    X = M[:, :k, :k]
    negX = -0.5 * (X + np.swapaxes(X, 1, 2))
    try:
        U = np.linalg.cholesky(negX)
    except np.linalg.LinAlgError:  # some pose's −X is not positive definite (γ = inf): each on its own
        return np.array([lmi_gamma(P, Q, L, sample_time=sample_time, delay=delay) for P in plants])
    Y = np.linalg.solve(U, M[:, :k, k:])
    return np.linalg.norm(Y, 2, axis=(1, 2)) ** 2


def gain_matrix(Q, L) -> np.ndarray:
    """``K = L Q⁻¹`` (eq. (7c)) by a linear solve, or NaN when Q is singular.

    Parameters
    ----------
    Q : array_like, shape (2N, 2N)
        Symmetric; ``P = Q⁻¹`` is eq. (9).  With a delay: shape (n_a, n_a), the state of the
        loop with its pending forces.
    L : array_like, shape (N, 2N), or (N, n_a) with a delay

    Returns
    -------
    ndarray, shape (N, 2N), or (N, n_a) with a delay (``[K, 0]`` for a delayed certificate)
        ``[K1 K2] = [L1 P11 + L2 P12ᵀ, L1 P12 + L2 P22]`` (eq. (10)).
    """
    Q = np.asarray(Q, dtype=float)
    L = np.asarray(L, dtype=float)
    try:
        return np.linalg.solve(Q, L.T).T
    except np.linalg.LinAlgError:
        return np.full(L.shape, np.nan)
