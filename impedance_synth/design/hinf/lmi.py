"""The matrix M̄ of Larby & Forni's LMI (8) and its sampled-data counterpart, written once.

`lmi_blocks` describes the blocks of the matrix that must be negative definite, in operations
that numpy arrays and affine functions of the LMI variables share (``@``, ``.T``, ``+``, scalar
``*``; :class:`impedance_synth.design.hinf.conic.Affine`); numpy assembles it (`lmi_matrix`, for
the re-checks) and the SDP takes its conic data from it
(:class:`impedance_synth.design.hinf.sdp.LmiProgram`), from that one description.  Also here: the smallest γ a given (Q, L) certifies
(`lmi_gamma`), and the round-off-robust certification test of a returned answer.
"""

from __future__ import annotations

import collections
import math

import numpy as np

from impedance_synth.core.errors import InputError, InputTypeError
from impedance_synth.core.validate import as_matrix
from impedance_synth.design.sampled import delayed, delta_form, zoh
from impedance_synth.opspace.plant import LinearPlant

__all__ = ["CERTIFICATE_RTOL", "DECAY_RATE", "DEFAULT_MARGIN", "certified_robustly", "check_gamma", "clear_stacks", "jacobi_scaled",
           "lmi_blocks", "lmi_gamma", "lmi_gammas", "lmi_matrix", "lmi_stack", "max_eigs",
           "robust_margin", "violated_eigs"]


#: Absolute margin ε that turns the strict LMIs into non-strict ones (see :func:`impedance_synth.design.hinf.synthesize`).
DEFAULT_MARGIN = 1e-6


#: A returned certificate must satisfy λ_max(S M̄_i S) ≤ −CERTIFICATE_RTOL·‖S M̄_i S‖₂ at every
#: pose, with the Jacobi scaling S = diag(|M̄_ii|)^(−1/2).  The congruence keeps definiteness
#: exactly (M̄ ≺ 0 ⇔ S M̄ S ≺ 0) and puts every block on one scale, so the test is not fooled
#: by the size of Q and L: with stiff gains ‖M̄‖ reaches 1e7 at 7 DoF, where the absolute
#: margin ε = 1e-6 is below the round-off of M̄ itself, while the scaled eigenvalue stays near
#: −1e-6 relative.  The independent check uses a 1e-12 floor on the same scaled matrix.  When the
#: test fails, the SDP is solved again with the margin 2·CERTIFICATE_RTOL·max‖M̄_i‖ on the M̄
#: blocks (this costs some γ, so it is the exception).
CERTIFICATE_RTOL = 1e-10


#: Decay rate α (1/s) that a continuous-time synthesis asks of every closed loop: the SDP takes
#: each pose's M̄ with A replaced by A + αI (``decay`` of `lmi_blocks`), i.e. ``(A + αI)Q − B1 L + (·)ᵀ``
#: in the upper-left block.  That is M̄ + diag(2αQ, 0, 0), so ``M̄_α ⪯ −εI`` implies the LMI (8) itself
#: with at least the same margin (Q ≻ 0): the certificate, and everything that re-checks it, is
#: unchanged.  It also puts every pole of A − B1 K at Re p < −α (the Lyapunov inequality of
#: A − B1 K + αI with P = Q⁻¹; the half-plane region of Chilali & Gahinet, "H∞ design with pole
#: placement constraints: an LMI approach", IEEE TAC 41(3), 1996).  Without it only M̄ ⪯ −εI
#: bounds the poles, by Re p ≤ −ε / (2 λ_max(Q)), which is no bound when Q is large: where the
#: optimum of min γ or of the most compliant gains is flat along a gain (the iiwa's elbow height,
#: which is not in the criterion), the solver may drive that gain to ~0 and leave a pole within
#: round-off of the imaginary axis, certified by the LMI and yet an arm that does not hold that
#: coordinate, and one that the independent checks
#: (`impedance_synth.analysis.hinf_norm.AXIS_ATOL`, 1e-8 1/s) call unstable.  The shift also
#: bounds the H∞ norm of the shifted loop, so it costs γ, by about α / |p| relative for a
#: criterion mode p: measured on the 2-link min-γ problem, γ* moves by 1.9e-7 relative at
#: α = 1e-6 (below the solvers' 1e-6) and by 1.9e-4 at α = 1e-3.  Hence 1e-6 1/s: a hundred
#: times the checks' axis tolerance, and no cost a design can see.  Sampled designs keep their
#: loop's own stability margin (`lmi_matrix`).
DECAY_RATE = 1e-6


def _check_QL(plant: LinearPlant, Q, L, delay: int = 0) -> tuple[np.ndarray, np.ndarray]:
    n = plant.n
    na = (2 + int(delay)) * n  # the state of (D1): x and the pending forces
    Q = as_matrix("Q", Q, (na, na))
    L = as_matrix("L", L, (n, na))
    return Q, L


def _sampled(plant: LinearPlant, sample_time: float, delay: int = 0):
    """The ZOH plant at ``sample_time`` with ``delay`` samples of delay, open: eq. (D2) of
    :mod:`impedance_synth.design.sampled` (the plain ZOH plant when the delay is 0)."""
    return delayed(zoh(plant, sample_time), delay)


def _tr(X):
    """Transpose of a matrix, an `Affine` or a stack (P, a, b) of matrices (the last two axes)."""
    return X.T if not isinstance(X, np.ndarray) or X.ndim == 2 else np.swapaxes(X, -1, -2)


def _rows(A, B1, B2, C, gamma, Q, L, m: int, p: int, *, sample_time=None, delay: int = 0,
          decay: float = 0.0) -> list[list]:
    """The blocks of the matrix that must be negative definite (`lmi_blocks`), written once for
    one plant or for stacks (P, ·, ·) of them, and for numpy or `Affine` Q, L, γ.

    The plant data are (A, B1, B2, C) in continuous time, (Δ_A, Δ_B1, Δ_B2, C) of the δ-operator
    form sampled without delay, and (Φ_a, Γ_u, Γ2_a, C_a) of the delayed loop (D2) with a delay.
    """
    Z = np.zeros
    if sample_time is None:  # (8), with A + decay·I
        S = A @ Q - B1 @ L
        if decay:
            S = S + Q * decay
        CQ = C @ Q
        return [
            [S + _tr(S), B2, _tr(CQ)],
            [_tr(B2), -gamma * np.eye(m), Z((m, p))],
            [CQ, Z((p, m)), -gamma * np.eye(p)],
        ]
    n2 = Q.shape[0]
    if not delay:  # −N, the δ-operator form (`lmi_matrix`)
        h = float(sample_time)
        r = math.sqrt(h)
        Qt, Lt = Q * (1.0 / h), L * (1.0 / h)
        Y = A @ Qt - B1 @ Lt
        CQ = C @ Qt
        return [
            [-Qt, -r * Y, -r * B2, Z((n2, p))],
            [-r * _tr(Y), Y + _tr(Y), B2, -_tr(CQ)],
            [-r * _tr(B2), _tr(B2), -gamma * np.eye(m), Z((m, p))],
            [Z((p, n2)), -CQ, Z((p, m)), -gamma * np.eye(p)],
        ]
    CQ = C @ Q  # −M_d of the delayed loop
    X = A @ Q - B1 @ L
    return [
        [-Q, -X, -B2, Z((n2, p))],
        [-_tr(X), -Q, Z((n2, m)), -_tr(CQ)],
        [-_tr(B2), Z((m, n2)), -gamma * np.eye(m), Z((m, p))],
        [Z((p, n2)), -CQ, Z((p, m)), -gamma * np.eye(p)],
    ]


def _no_delay_without_rate(sample_time, delay) -> None:
    if delay and sample_time is None:
        raise InputError(f"delay = {delay} samples needs a sample time: a delay counts periods of a sampled "
                         "controller")


def check_gamma(gamma) -> float:
    if isinstance(gamma, bool) or not isinstance(gamma, (int, float, np.integer, np.floating)):
        raise InputTypeError(f"gamma must be a number, got {gamma!r}")
    g = float(gamma)
    if not math.isfinite(g) or g <= 0.0:
        raise InputError(f"gamma must be a positive finite number, got {g!r}")
    return g


def lmi_matrix(plant: LinearPlant, gamma: float, Q, L, *, sample_time: float | None = None,
               delay: int = 0) -> np.ndarray:
    """Assemble ``M̄(P, γ, Q, L)`` of Larby & Forni, eq. (8), with numpy.

    Parameters
    ----------
    plant : LinearPlant
        Linearisation ``P`` (eq. (7)) with N coordinates, m disturbance inputs, p outputs.
    gamma : float
        Bound γ > 0 on the L2 gain from ``F_d`` to ``y``.
    Q : array_like, shape (2N, 2N)
        Symmetric LMI variable.
    L : array_like, shape (N, 2N)
        LMI variable.
    sample_time : float, optional
        Sample time h (s) of a controller that holds ``F_c`` over each period (zero-order
        hold).  Given, the matrix is the sampled-data counterpart of (8): the discrete
        bounded-real inequality of the ZOH plant (see Notes).
    delay : int
        Samples of computational delay N (with a sample time): the inequality is that of the
        loop (D1) of :mod:`impedance_synth.design.sampled`, whose state ``x_a`` holds the N
        pending forces too; Q then has shape (2N_c + N·N_c,)·2 and L shape (N_c, 2N_c + N·N_c),
        with ``[K, 0] = L Q⁻¹`` (see Notes).

    Returns
    -------
    ndarray, shape (2N + m + p, 2N + m + p), or (4N + m + p, 4N + m + p) with a sample time
        Continuous time: ``[[Q Aᵀ − Lᵀ B1ᵀ + A Q − B1 L, B2, Q Cᵀ], [B2ᵀ, −γI, 0], [C Q, 0, −γI]]``;
        with a sample time: ``−N`` (below; ``−M_d`` with a delay).  In every case ``≺ 0``
        certifies the bound; symmetric when Q is.

    Notes
    -----
    With ``(Φ, Γ1, Γ2)`` the ZOH discretisation of (A, B1, B2) at h (the disturbance held
    over each period too, :func:`impedance_synth.design.sampled.zoh`), the closed loop
    ``x_{k+1} = (Φ − Γ1 K) x_k + Γ2 F_d,k``, ``y_k = C x_k`` with ``K = L Q⁻¹`` is stable
    with ℓ2 gain below γ if (discrete bounded-real lemma, congruence with ``Q = P⁻¹``)

        M_d = [[Q, ΦQ − Γ1L, Γ2, 0], [(ΦQ − Γ1L)ᵀ, Q, 0, QCᵀ], [Γ2ᵀ, 0, γI, 0], [0, CQ, 0, γI]] ≻ 0.

    It is affine in (Q, L, γ) like (8), so LMI 2's structure (diagonal Q11, Q12, Q22, L1,
    L2 with Q12 ≺ 0, L ≻ 0) gives ``K = [diag(k) diag(b)]`` with k, b > 0 exactly as in
    Lemma 1, and the gain limits carry over unchanged.

    **δ-operator form.**  As h → 0, Φ → I, Γ → 0 and the storage ``Q⁻¹`` grows like 1/h, so M_d
    tends to a singular matrix: its certifying eigenvalues are O(h²) beside entries O(h), and a
    margin ε has no fixed meaning across rates.  Without delay the matrix used is instead

        N = [[Q̃, √h Ỹ, √h Δ_B2, 0], [√h Ỹᵀ, −(Ỹ + Ỹᵀ), −Δ_B2, Q̃Cᵀ], [√h Δ_B2ᵀ, −Δ_B2ᵀ, γI, 0],
             [0, CQ̃, 0, γI]] ≻ 0,

    with ``Q̃ = Q/h``, ``L̃ = L/h``, ``Ỹ = Δ_A Q̃ − Δ_B1 L̃`` and the δ-form plant of
    :func:`impedance_synth.design.sampled.delta_form`.  ``N = Sᵀ M_d S / h`` for the invertible
    ``S = [[I, −I/√h, 0, 0], [0, I/√h, 0, 0], [0, 0, √h I, 0], [0, 0, 0, √h I]]`` (substitute
    ``ΦQ − Γ1L = h(Q̃ + hỸ)``), so ``N ≻ 0 ⇔ M_d ≻ 0`` at every h: the same certificate, for the
    same storage ``Q⁻¹``.  As h → 0, N tends to ``blkdiag(Q̃, −M̄)`` with M̄ of (8) at (Q̃, L̃):
    the sampled design tends to the continuous one, and its margins mean the same at every
    rate (the synthesis puts them on Q̃ and L̃, :class:`impedance_synth.design.hinf.sdp.LmiProgram`).

    With N samples of delay the same inequality is written for the loop (D1): ``(Φ, Γ1, Γ2, C)``
    replaced by ``(Φ_a, Γ_u, Γ2,a, C_a)`` of (D2), Q by the inverse storage matrix of ``x_a``
    and L by ``[K, 0] Q``.  It certifies a given K (Q is then found by an SDP in Q alone), but
    the gain structure ``L Q⁻¹ = [K, 0]`` is not a linear condition on (Q, L); the delayed
    synthesis is in :mod:`impedance_synth.design.hinf.delay`.
    """
    g = check_gamma(gamma)
    _no_delay_without_rate(sample_time, delay)
    Q, L = _check_QL(plant, Q, L, delay)
    return np.block(lmi_blocks(plant, g, Q, L, sample_time=sample_time, delay=delay))


def lmi_blocks(plant: LinearPlant, gamma, Q, L, *, sample_time: float | None = None, delay: int = 0,
               decay: float = 0.0) -> list[list]:
    """The blocks of the matrix that must be negative definite, for numpy or `Affine` operands.

    Parameters
    ----------
    plant : LinearPlant
        Linearisation ``P`` (eq. (7)), N coordinates, m disturbance inputs, p outputs.
    gamma : float or Affine
        γ (a variable when γ is minimised).
    Q : ndarray or Affine, shape (2N, 2N)
    L : ndarray or Affine, shape (N, 2N)
    sample_time : float, optional
        Sample time h (s) of a zero-order-hold controller: the blocks of ``−N`` (``−M_d`` with a
        delay, see :func:`lmi_matrix`) instead of those of ``M̄`` (8).
    delay : int
        Samples of computational delay (with a sample time): the blocks of the delayed loop
        (D1), Q and L of its augmented size (see :func:`lmi_matrix`).
    decay : float
        Continuous time: A taken as A + decay·I, i.e. M̄ + diag(2·decay·Q, 0, 0) (`DECAY_RATE`);
        ignored with a sample time.

    Returns
    -------
    list of list
        Rows of blocks, for ``np.block`` or :func:`impedance_synth.design.hinf.conic.affine_block`.
    """
    _no_delay_without_rate(sample_time, delay)
    m, p = plant.n_inputs, plant.n_outputs
    if sample_time is None:
        data = (plant.A, plant.B1, plant.B2, plant.C)
    elif not delay:
        d = delta_form(plant, sample_time)
        data = (d.DA, d.DB1, d.DB2, d.C)
    else:
        d = _sampled(plant, sample_time, delay)
        data = (d.Phi, d.G1, d.G2, d.C)
    return _rows(*data, gamma, Q, L, m, p, sample_time=sample_time, delay=delay, decay=decay)


def lmi_gamma(plant: LinearPlant, Q, L, *, sample_time: float | None = None, delay: int = 0) -> float:
    """Smallest γ for which given ``Q, L`` satisfy ``M̄(P, γ, Q, L) ≺ 0`` (eq. (8)).

    With ``X = Q Aᵀ − Lᵀ B1ᵀ + A Q − B1 L`` and ``G = [B2, Q Cᵀ]``, the Schur complement of the
    ``−γI`` block gives ``M̄ ≺ 0  ⇔  X ≺ 0  and  γ > λ_max(Gᵀ (−X)⁻¹ G)``, so the returned value
    is the infimum (not attained) of the certified γ.  With a sample time the same holds for
    ``N = [[W, G], [Gᵀ, γI]]`` of :func:`lmi_matrix` (or ``M_d`` with a delay), ``−X`` replaced
    by its first two block rows and columns W.

    Parameters
    ----------
    plant : LinearPlant
        Linearisation, eq. (7).
    Q : array_like, shape (2N, 2N)
    L : array_like, shape (N, 2N)
    sample_time : float, optional
        Sample time h (s) of a zero-order-hold controller.
    delay : int
        Samples of computational delay (with a sample time), see :func:`lmi_matrix`.

    Returns
    -------
    float
        ``λ_max(Gᵀ (−X)⁻¹ G)``, or ``inf`` when ``X`` is not negative definite.
    """
    _no_delay_without_rate(sample_time, delay)
    Q, L = _check_QL(plant, Q, L, delay)
    Qs = 0.5 * (Q + Q.T) if sample_time is not None else Q
    # The matrix at γ = 1 is [[X, G], [Gᵀ, −I]] (the γ blocks last, nothing else in them).
    M1 = np.block(lmi_blocks(plant, 1.0, Qs, L, sample_time=sample_time, delay=delay))
    k = M1.shape[0] - plant.n_inputs - plant.n_outputs
    negX = -0.5 * (M1[:k, :k] + M1[:k, :k].T)
    G = M1[:k, k:]
    try:
        U = np.linalg.cholesky(negX)  # -X = U Uᵀ
    except np.linalg.LinAlgError:
        return math.inf
    Y = np.linalg.solve(U, G)  # Gᵀ(−X)⁻¹G = YᵀY
    return float(np.linalg.norm(Y, 2) ** 2)


#: Poses per chunk of the stacked assemblies (`lmi_stack`, `lmi_gammas`): bounds their memory
#: (2048 × 28 × 28 doubles, 13 MB, for the 7-DoF problem) without giving up the batched LAPACK calls.
STACK_CHUNK = 2048


#: Stacked plant data of the last few chunks (`_stacked`): constraint generation checks every pose
#: at every round, and each check would otherwise stack (or, sampled, discretise) them again.  An
#: entry holds its plants (so their ids cannot be reused while it exists); `synthesize` empties
#: the cache when it returns (`clear_stacks`), so that no plants outlive it here.
_STACKS: collections.OrderedDict = collections.OrderedDict()
_STACKS_KEPT = 8


def clear_stacks() -> None:
    """Forget the stacked plant data of `_stacked`."""
    _STACKS.clear()


def _stacked(plants, sample_time, delay: int = 0):
    """The plants' (A, B1, B2, C) stacked, shapes (P, ·, ·) (plants of one shape); sampled,
    (Δ_A, Δ_B1, Δ_B2, C) of the δ-operator form, or with a delay (Φ, Γ1, Γ2, C) of the delayed
    loop (D2)."""
    _no_delay_without_rate(sample_time, delay)
    key = (tuple(map(id, plants)), sample_time, int(delay))
    hit = _STACKS.get(key)
    if hit is not None:
        _STACKS.move_to_end(key)
        return hit[1]
    if sample_time is None:
        mats = [(P.A, P.B1, P.B2, P.C) for P in plants]
    elif not delay:  # the δ-operator form (`lmi_matrix`)
        mats = [(d.DA, d.DB1, d.DB2, d.C) for d in (delta_form(P, sample_time) for P in plants)]
    else:
        mats = [(d.Phi, d.G1, d.G2, d.C) for d in (_sampled(P, sample_time, delay) for P in plants)]
    stacks = tuple(np.stack(x) for x in zip(*mats))
    _STACKS[key] = (tuple(plants), stacks)
    while len(_STACKS) > _STACKS_KEPT:
        _STACKS.popitem(last=False)
    return stacks


def _assemble(stacks, gamma: float, Q: np.ndarray, L: np.ndarray, sample_time, delay: int = 0,
              decay: float = 0.0) -> np.ndarray:
    """The blocks of `lmi_blocks` for stacked plants, written into one (P, s, s) array (numpy only)."""
    A, B1, B2, C = stacks
    m, p = B2.shape[2], C.shape[1]
    rows = _rows(A, B1, B2, C, gamma, Q, L, m, p, sample_time=sample_time, delay=delay, decay=decay)
    offs = np.cumsum([0] + [blk.shape[-1] for blk in rows[0]])
    M = np.zeros((A.shape[0], offs[-1], offs[-1]))
    for i, row in enumerate(rows):
        for j, blk in enumerate(row):
            M[:, offs[i]:offs[i + 1], offs[j]:offs[j + 1]] = blk
    return M


def lmi_stack(plants, gamma, Q, L, sample_time=None, delay: int = 0, decay: float = 0.0) -> np.ndarray:
    """``M̄(P_i, γ, Q, L)`` of every pose (of one shape) stacked, symmetrised: shape (P, s, s).

    The blocks of `lmi_blocks` (``decay`` as there), written into one array for all poses at once
    (batched products).
    """
    M = _assemble(_stacked(list(plants), sample_time, delay), float(gamma), np.asarray(Q, dtype=float),
                  np.asarray(L, dtype=float), sample_time, delay, decay)
    return 0.5 * (M + np.swapaxes(M, 1, 2))


def _chunks(plants):
    plants = list(plants)
    return [plants[s:s + STACK_CHUNK] for s in range(0, len(plants), STACK_CHUNK)]


def max_eigs(plants, gamma, Q, L, sample_time=None, delay: int = 0) -> np.ndarray:
    """``λ_max(M̄(P_i, γ, Q, L))`` of every pose, shape (P,): batched ``eigvalsh`` over `lmi_stack`, by chunks."""
    return np.concatenate([np.linalg.eigvalsh(lmi_stack(c, gamma, Q, L, sample_time, delay))[:, -1]
                           for c in _chunks(plants)])


def violated_eigs(plants, gamma, Q, L, margin: float, sample_time=None, delay: int = 0,
                  decay: float = 0.0) -> np.ndarray:
    """``λ_max(M̄_i)`` at the poses where ``M̄_i ⪯ −margin·I`` fails, ``−inf`` where it holds; shape (P,).

    M̄ ends in the block ``−γI`` (size m + p, nothing else in it), so with ``M̄ = [[X, G], [Gᵀ, −γI]]``
    and ε = margin, ``M̄ + εI ≺ 0`` if and only if ``γ > ε`` and ``X + εI + G Gᵀ / (γ − ε) ≺ 0``
    (its Schur complement).  The test takes one batched ``eigvalsh`` of the (P, k, k) complements
    (k = 2N, or 4N sampled: 14 instead of 32 on the iiwa, about 3× faster at 10⁴ poses, measured)
    and `max_eigs`' own eigenvalue only at the poses it finds violated, where constraint generation
    ranks them.  Up to round-off the two tests agree; a pose within round-off of ``−ε`` may fall
    on either side (the design's certificate is checked afterwards at every pose).
    """
    eps = float(margin)
    out = []
    for c in _chunks(plants):
        M = lmi_stack(c, gamma, Q, L, sample_time, delay, decay)
        lam = np.full(M.shape[0], -np.inf)
        if float(gamma) <= eps:
            bad = np.ones(M.shape[0], dtype=bool)
        else:
            k = M.shape[1] - c[0].n_inputs - c[0].n_outputs
            G = M[:, :k, k:]
            S = M[:, :k, :k] + (G @ np.swapaxes(G, 1, 2)) / (float(gamma) - eps)
            bad = np.linalg.eigvalsh(S)[:, -1] >= -eps
        if np.any(bad):
            lam[bad] = np.linalg.eigvalsh(M[bad])[:, -1]
        out.append(lam)
    return np.concatenate(out)


def lmi_gammas(plants, Q, L, *, sample_time: float | None = None, delay: int = 0) -> np.ndarray:
    """`lmi_gamma` of every pose, shape (P,): batched Cholesky factors and 2-norms, by chunks."""
    out = []
    for c in _chunks(plants):
        Q_, L_ = _check_QL(c[0], Q, L, delay)
        M1 = _assemble(_stacked(c, sample_time, delay), 1.0, 0.5 * (Q_ + Q_.T) if sample_time is not None else Q_, L_,
                       sample_time, delay)
        k = M1.shape[1] - c[0].n_inputs - c[0].n_outputs
        X = M1[:, :k, :k]
        negX = -0.5 * (X + np.swapaxes(X, 1, 2))
        G = M1[:, :k, k:] if sample_time is None else -M1[:, :k, k:]
        try:
            U = np.linalg.cholesky(negX)
        except np.linalg.LinAlgError:  # some pose's −X is not positive definite: each on its own
            out.append(np.array([lmi_gamma(P, Q_, L_, sample_time=sample_time, delay=delay) for P in c]))
            continue
        Y = np.linalg.solve(U, G)
        out.append(np.linalg.norm(Y, 2, axis=(1, 2)) ** 2)
    return np.concatenate(out)


def jacobi_scaled(M: np.ndarray) -> np.ndarray:
    """``S M S`` with ``S = diag(|M_ii|)^(−1/2)`` (entries with a zero diagonal left unscaled).

    ``M`` has shape (s, s) or a stack (P, s, s); each matrix is scaled by its own diagonal.
    """
    d = np.sqrt(np.abs(np.diagonal(M, axis1=-2, axis2=-1)))
    d = np.where(d == 0.0, 1.0, d)
    return M / (d[..., :, None] * d[..., None, :])


def certified_robustly(plants, gamma, Q, L, sample_time=None, delay: int = 0) -> bool:
    """λ_max(S M̄_i S) ≤ −CERTIFICATE_RTOL·‖S M̄_i S‖₂ at every pose (see CERTIFICATE_RTOL)."""
    for c in _chunks(plants):
        lam = np.linalg.eigvalsh(jacobi_scaled(lmi_stack(c, gamma, Q, L, sample_time, delay)))
        if not np.all(lam[:, -1] <= -CERTIFICATE_RTOL * np.max(np.abs(lam), axis=1)):
            return False
    return True


def robust_margin(plants, gamma, Q, L, sample_time=None, delay: int = 0) -> float:
    """An absolute margin large against round-off at this scale: CERTIFICATE_RTOL·max_i ‖M̄_i‖₂."""
    return CERTIFICATE_RTOL * max(
        float(np.max(np.abs(np.linalg.eigvalsh(lmi_stack(c, gamma, Q, L, sample_time, delay))))) for c in _chunks(plants))
