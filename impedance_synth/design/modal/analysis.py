"""Modal analysis of M q̈ + C q̇ + K q = τ: modes, their kinds, ζ and ω_n (Saldarriaga et al. §4).

Each mode is a pair of eigenvalues of the state matrix A of eq. (23); zero-potential
modes are split off exactly and real roots are paired by continuation from the
undamped system.  Conventions and references: `impedance_synth.design.modal`.

Pairing rules (`_continuation_owners`), chosen so that rounding cannot change them:

* a complex root pairs with its conjugate, always (the factor (λ - a)(λ - ā) is real);
* real roots keep the partner they had along A(s) = [[0, I], [-M⁻¹K, -s M⁻¹C]] from
  s = 0 (C = 0), where every mode is a conjugate pair ±iω_k: the labels of the modes at
  s = 0 mean nothing (a repeated eigenvalue of M⁻¹K, as for the inertia-shaped stiffness of
  Coleman et al. §3.1 whose Σ_K repeats, has copies that only the damping tells apart), only
  which roots were conjugates does; a conjugate pair that reaches the real axis gives the
  two real roots of one mode;
* roots of different modes that the path cannot tell apart (within `COINCIDENT_RTOL`: equal
  modes, or equal modes meeting at one exceptional point) are paired nested once real,
  slowest with fastest (`_nested_labels`), exact for a cluster of equal classically damped
  modes (λ₊λ₋ = ω_n² for each, Coleman et al. eq. (12)); pairing such copies by the order
  the solver returns them made e.g. K = 100·M with ξ = 1.5 into modes of ζ = 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from impedance_synth.core.validate import as_matrix, check_spd
from impedance_synth.opspace.plant import state_matrix

__all__ = ["KINDS", "Mode", "ModalAnalysis", "modal_analysis", "mode_of_pair"]

#: The kinds of mode, in the order they are listed in a `ModalAnalysis`.
KINDS = ("underdamped", "overdamped", "zero")

#: |ζ| ≥ 1 - CRITICAL_TOL counts as overdamped (a computed critically damped pair has ζ = 1 ± rounding).
CRITICAL_TOL = 1e-9

#: A mode whose two real roots are closer than this (relative) is a (nearly) double root, a
#: critically damped mode: the pairing is then named ``"conjugate"`` (see `ModalAnalysis.pairing`),
#: whether rounding leaves the double root real or makes it a complex pair.
DOUBLE_ROOT_RTOL = 1e-4

#: Roots of different modes closer than this (relative to max |λ|) are not told apart while
#: following them (a defective multiple root is only known to about √ε relative).
COINCIDENT_RTOL = 1e-8

#: |Im λ| ≤ REAL_RTOL · max(1, |λ|) counts as a real root: a (nearly) double real root may come
#: out of the eigenvalue solver as a complex pair with an imaginary part at rounding level.
REAL_RTOL = 1e-9

#: Real parts below MARGINAL_RTOL · |λ| are rounding, not instability.
MARGINAL_RTOL = 1e-12

#: Relative rank tolerance for the common null space of K and C (ZP modes).
DEFAULT_RANK_RTOL = 1e-9


@dataclass(frozen=True)
class Mode:
    """One mode: a pair of eigenvalues of A (23) and what they mean.

    Attributes
    ----------
    kind : {"underdamped", "overdamped", "zero"}
    eigenvalues : ndarray, shape (2,), complex, rad/s
        The pair; for an underdamped mode the one with Im ≥ 0 first, for an
        overdamped mode the slower (smaller |λ|) first.
    zeta : float
        Damping ratio, dimensionless; NaN for a zero mode (and for a real pair
        of opposite signs, a saddle).
    omega_n : float
        Natural frequency √(λ_a λ_b), rad/s (0 for a zero mode).
    shape : ndarray, shape (n,), complex
        Joint-space mode shape (the q part of the right eigenvector of the first
        eigenvalue), normalised to xᴴ M x = 1 with its largest entry real positive.
    """

    kind: str
    eigenvalues: np.ndarray
    zeta: float
    omega_n: float
    shape: np.ndarray

    @property
    def unstable(self) -> bool:
        """True if an eigenvalue lies in the open right half plane.

        Real parts within rounding of 0 (`MARGINAL_RTOL` · |λ|, an undamped mode)
        count as marginal, not unstable.
        """
        lam = self.eigenvalues
        return bool(self.kind != "zero" and np.max(lam.real) > MARGINAL_RTOL * max(1.0, float(np.max(np.abs(lam)))))

    def to_dict(self) -> dict:
        """JSON form: ``kind``, ``zeta``, ``omega_n``, ``eigenvalues`` as [re, im] pairs, ``stable``."""
        z = float(self.zeta)
        return {
            "kind": self.kind,
            "zeta": z if np.isfinite(z) else None,
            "omega_n": float(self.omega_n),
            "eigenvalues": [[float(l.real), float(l.imag)] for l in self.eigenvalues],
            "stable": not self.unstable,
        }


@dataclass
class ModalAnalysis:
    """Modes of (M, K, C): eq. (23) of Saldarriaga et al.

    Attributes
    ----------
    modes : list of Mode
        ``n`` modes: underdamped and overdamped ones by increasing ω_n, then the zero modes.
    A : ndarray, shape (2n, 2n)
        The state matrix (23).
    null_space : ndarray, shape (n, n_zp)
        Orthonormal basis of the ZP directions removed exactly (may have 0 columns).
    pairing : str
        ``"conjugate"`` (complex roots with their conjugates, nearly double real
        roots with each other), ``"continuation"`` (other real roots paired by
        following them from C = 0, see the module notes) or ``"sorted"`` (the
        continuation could not be completed; those real roots paired by sorted order).
    """

    modes: list[Mode]
    A: np.ndarray
    null_space: np.ndarray
    pairing: str = "conjugate"

    @property
    def eigenvalues(self) -> np.ndarray:
        """All 2n eigenvalues of A, mode by mode, shape (2n,), complex, rad/s."""
        return np.concatenate([m.eigenvalues for m in self.modes])

    @property
    def zeta(self) -> np.ndarray:
        """Damping ratio per mode, shape (n,) (NaN for zero modes)."""
        return np.array([m.zeta for m in self.modes])

    @property
    def omega_n(self) -> np.ndarray:
        """Natural frequency per mode, shape (n,), rad/s."""
        return np.array([m.omega_n for m in self.modes])

    @property
    def kinds(self) -> list[str]:
        return [m.kind for m in self.modes]

    @property
    def n_zero(self) -> int:
        """Number of zero (ZP) modes."""
        return sum(m.kind == "zero" for m in self.modes)

    def nonzero(self) -> list[Mode]:
        """The modes that are not zero modes (the NZP modes)."""
        return [m for m in self.modes if m.kind != "zero"]

    @property
    def stable(self) -> bool:
        """True if no mode has an eigenvalue in the open right half plane."""
        return not any(m.unstable for m in self.modes)

    def to_dict(self) -> list[dict]:
        return [m.to_dict() for m in self.modes]


# --------------------------------------------------------------------------- basics
def _check_system(M, K, C) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    M = check_spd("M", M)
    n = M.shape[0]
    K = as_matrix("K", K, (n, n))
    C = as_matrix("C", C, (n, n))
    return M, K, C


def mode_of_pair(l1: complex, l2: complex, zero_tol: float = 0.0) -> tuple[str, float, float]:
    """Kind, ζ and ω_n of the second-order factor (λ - λ1)(λ - λ2) = λ² + 2ζω_n λ + ω_n².

    ζ and ω_n come from the factor's coefficients (sum and product of the
    roots), which stay accurate for a (nearly) double root, where each root on
    its own is only accurate to about √ε: a critically damped pair has ζ = 1 to
    rounding even when its computed roots carry a small imaginary part.

    Returns
    -------
    kind : str
        ``"zero"`` if a root is within ``zero_tol`` of 0, ``"underdamped"`` for a
        complex pair, ``"overdamped"`` for two real roots.
    zeta : float
        NaN for a zero mode or for real roots of opposite signs.
    omega_n : float, rad/s
    """
    l1, l2 = complex(l1), complex(l2)
    if min(abs(l1), abs(l2)) <= zero_tol:
        return "zero", float("nan"), 0.0
    s = (l1 + l2).real
    p = (l1 * l2).real
    if p <= 0.0:  # real roots of opposite signs: a saddle, no damping ratio
        return "overdamped", float("nan"), float(np.sqrt(abs(p)))
    w = float(np.sqrt(p))
    zeta = float(-s / (2.0 * w))
    # ζ ≥ 1 is overdamped (critically damped included), as in Saldarriaga et al. §5.2
    kind = "overdamped" if abs(zeta) >= 1.0 - CRITICAL_TOL else "underdamped"
    return kind, zeta, w


def _null_space(X: np.ndarray, rtol: float) -> np.ndarray:
    """Orthonormal basis of the null space of X (columns), by SVD."""
    _, s, Vt = np.linalg.svd(X)
    if s.size == 0 or s[0] == 0.0:
        return np.eye(X.shape[1])
    rank = int(np.sum(s > rtol * s[0]))
    return Vt[rank:].T.copy()


def _normalise_shape(x: np.ndarray, M: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=complex)
    nrm = np.sqrt(abs(np.vdot(x, M @ x)))
    if nrm == 0.0:
        return x
    x = x / nrm
    k = int(np.argmax(np.abs(x)))
    return x * (abs(x[k]) / x[k]) if x[k] != 0 else x


# --------------------------------------------------------------------------- pairing
def _conjugate_pairs(idx: list[int], lam: np.ndarray) -> list[tuple[int, int]]:
    """Pair the roots in ``idx`` (all with Im ≠ 0) with their conjugates."""
    up = [i for i in idx if lam[i].imag > 0]
    down = [i for i in idx if lam[i].imag < 0]
    if len(up) != len(down):
        raise ArithmeticError("complex eigenvalues of a real matrix without their conjugates")
    if not up:
        return []
    cost = np.abs(lam[up][:, None] - np.conj(lam[down])[None, :])
    r, c = linear_sum_assignment(cost)
    return [(up[i], down[j]) for i, j in zip(r, c)]


def _is_real(roots: np.ndarray) -> np.ndarray:
    """Which roots count as real (`REAL_RTOL`), shape like ``roots``."""
    return np.abs(roots.imag) <= REAL_RTOL * np.maximum(np.abs(roots), 1.0)


def _partner(owner: np.ndarray, i: int) -> int:
    """The other root with the label of root ``i``."""
    j = np.flatnonzero(owner == owner[i])
    return int(j[0] if j[0] != i else j[1])


def _conjugates_share_labels(roots: np.ndarray, owner: np.ndarray) -> None:
    """Relabel (in place) so that every complex root has the label of its conjugate.

    A real matrix has a conjugate-symmetric spectrum, and a complex root and its conjugate
    are always one mode (their factor is the real quadratic (λ - a)(λ - ā)).  Where the
    labels disagree (i with label L₁ beside a, its conjugate j with label L₂ beside b) the
    partners are exchanged: {i, j} keep L₁ and {a, b} take L₂.  This is what a conjugate
    pair born from two real roots of different modes (the two meet and leave the real axis)
    does to the modes, and it makes labels at s = 0, where every mode is a conjugate pair,
    irrelevant.
    """
    idx = list(np.flatnonzero(~_is_real(roots)))
    try:
        pairs = _conjugate_pairs(idx, roots)
    except ArithmeticError:
        return
    for i, j in pairs:
        if owner[i] == owner[j]:
            continue
        a = _partner(owner, i)
        l1, l2 = owner[i], owner[j]
        owner[j], owner[a] = l1, l2


def _nested_labels(roots: np.ndarray, owner: np.ndarray, members: np.ndarray) -> None:
    """Relabel the roots ``members`` (in place): conjugate pairs, and the real ones nested.

    ``members`` are the 2k roots of k labels that the matching did not tell apart
    (`_split_coincident`).  Complex ones pair with their conjugates; the real ones, sorted by
    value, pair the r-th with the (2j - 1 - r)-th (slowest with fastest).  For a cluster of
    k equal classically damped modes (the same ω_n and ζ > 1: roots λ₊ (slow) and λ₋ (fast),
    each k times, with λ₊λ₋ = ω_n², Coleman et al. eq. (12) with σ_D,i = 2ξ_i√σ_mk,i) this is
    the exact pairing, whatever the order rounding gives the copies.  It is also the pairing
    whose products λ_a λ_b (the ω_n² of the modes) are as equal as possible: of four negative
    roots |a| < |b| < |c| < |d|, (a, d), (b, c) has a smaller largest product than (a, c),
    (b, d) (bd > ad, bc) or (a, b), (c, d), and a larger smallest one; and for a critically
    damped cluster (all 2k roots at -ω_n) every pairing is the same.  If the members cannot
    be paired so (an odd number of real ones), they are left as they are.
    """
    real = members[_is_real(roots[members])]
    cplx = [int(i) for i in members if i not in set(real.tolist())]
    if real.size % 2:
        return
    try:
        conj = _conjugate_pairs(cplx, roots)
    except ArithmeticError:
        return
    order = real[np.argsort(roots[real].real, kind="stable")]
    pairs = conj + [(int(order[r]), int(order[-1 - r])) for r in range(order.size // 2)]
    for label, (a, b) in zip(sorted(set(owner[members].tolist())), pairs):
        owner[a] = owner[b] = label


def _label_groups(roots: np.ndarray, owner: np.ndarray, tiny: float) -> np.ndarray:
    """Group of each root: labels joined where roots of different labels lie within ``tiny``.

    Returns an array of group numbers (the smallest label of the group), one per root;
    a label whose roots coincide with no other label's is a group of its own.
    """
    rep = {int(l): int(l) for l in owner}

    def find(l):
        while rep[l] != l:
            rep[l] = rep[rep[l]]
            l = rep[l]
        return l

    close = np.abs(roots[:, None] - roots[None, :]) <= tiny
    for i, j in zip(*np.nonzero(np.triu(close, 1))):
        if owner[i] != owner[j]:
            a, b = find(int(owner[i])), find(int(owner[j]))
            if a != b:
                rep[max(a, b)] = min(a, b)
    return np.array([find(int(l)) for l in owner])


def _split_coincident(group: np.ndarray, new: np.ndarray, owner: np.ndarray) -> None:
    """Labels of roots that coincided at the last step, settled by a rule round-off cannot flip.

    Roots of different labels that coincided at the previous step (``group``, from
    `_label_groups`: a repeated mode, or several equal modes meeting at one exceptional
    point) are not told apart by the matching: the assignment among them is round-off.
    Each group of 2k roots (k > 1) is relabelled by `_nested_labels`.
    """
    for g in np.unique(group):
        members = np.flatnonzero(group == g)
        if members.size > 2:
            _nested_labels(new, owner, members)


def _continuation_owners(Mr, Kr, Cr, lam_end: np.ndarray, max_steps: int = 5000) -> np.ndarray | None:
    """Mode label of each eigenvalue at s = 1, following the roots of A(s) from s = 0.

    A(s) = [[0, I], [-M⁻¹K, -s M⁻¹C]].  At s = 0 the roots are ±√(-μ_k) for the
    eigenvalues μ_k of M⁻¹K: a conjugate pair ±iω_k per mode.  Each step predicts the
    roots linearly from the last two steps, computes the eigenvalues at the new s and
    matches them to the predictions (Hungarian assignment).  A step is accepted when
    every root lands within a quarter of the distance from its prediction to the nearest
    root of another mode, and the predictor's error expected from the last step (it grows
    like h²) is as small: then the match is unambiguous, also where two real roots of
    different modes cross.  Otherwise the step is halved.

    What a label means is only which two roots share it, and two rules keep that free of
    round-off where the matching alone is not:

    * a complex root always shares its label with its conjugate
      (`_conjugates_share_labels`): at s = 0 every mode is a conjugate pair, so a repeated
      μ (the inertia-shaped K of Coleman et al. §3.1, whose Σ_K repeats) needs no
      labelling of its copies, and a conjugate pair that meets the real axis gives two
      real roots of one mode;
    * roots of different modes that coincide (within `COINCIDENT_RTOL` of the largest
      |λ|, where the matching cannot tell them apart) are relabelled nested once they
      are real (`_split_coincident`), which is exact for equal modes.

    Returns None if the path could not be followed in ``max_steps`` steps (the caller
    then falls back to a sorted pairing and says so).
    """
    m = Mr.shape[0]
    A1 = state_matrix(Mr, Kr, Cr)
    MiK = -A1[m:, :m]
    As = A1.copy()

    def eig(s):
        As[m:, m:] = s * A1[m:, m:]  # A(s): the damping block -M⁻¹C scaled by s
        return np.linalg.eigvals(As)

    mu = np.linalg.eigvals(MiK)
    r = np.sqrt(-mu.astype(complex))
    cur = np.concatenate([r, -r])
    owner = np.concatenate([np.arange(m), np.arange(m)])
    _conjugates_share_labels(cur, owner)
    prev, prev_h, last_err = None, None, None
    scale = max(1.0, float(np.max(np.abs(lam_end))), float(np.max(np.abs(cur))))
    tiny = COINCIDENT_RTOL * scale          # roots of different modes closer than this cannot be told apart
    s, h, h_max, h_min = 0.0, 1.0 / 64, 1.0 / 16, 1e-10
    at_end = None
    for _ in range(max_steps):
        if s >= 1.0:
            break
        h = min(h, 1.0 - s)
        last = s + h >= 1.0
        pred = cur if prev is None else cur + (cur - prev) * (h / prev_h)
        new = lam_end if last else eig(s + h)
        cost = np.abs(pred[:, None] - new[None, :])
        ri, ci = linear_sum_assignment(cost)
        err = cost[ri, ci]
        new_owner = np.empty(2 * m, dtype=int)
        new_owner[ci] = owner[ri]
        # the distance to the nearest root of another mode, where roots that coincided at the
        # last step (copies of one repeated mode) count as one mode: their order is settled below
        group = _label_groups(cur, owner, tiny)
        new_group = np.empty(2 * m, dtype=int)
        new_group[ci] = group[ri]
        other = cost.copy()
        other[group[:, None] == new_group[None, :]] = np.inf
        gap = other.min(axis=1)
        # the predictor's error grows like h²: expect last_err · (h / prev_h)² from the last step
        expected = np.zeros(2 * m) if last_err is None else last_err * (h / prev_h) ** 2
        ok = (gap <= tiny) | ((err < 0.25 * gap) & (expected < 0.25 * gap))
        if np.all(ok) or h <= h_min:
            step = new[ci]
            _split_coincident(group, step, owner)
            _conjugates_share_labels(step, owner)
            prev, prev_h, last_err = cur, h, err
            cur = step
            s = 1.0 if last else s + h
            h = min(2 * h, h_max)
            if last:
                at_end = ci
        else:
            h /= 2
    else:
        return None
    out = np.empty(2 * m, dtype=int)
    out[at_end] = owner
    return out


def _pair_roots(Mr, Kr, Cr, lam: np.ndarray, zero_tol: float) -> tuple[list[tuple[int, int]], str]:
    """Indices of the eigenvalues ``lam`` of the reduced A, paired into modes.

    Complex roots pair with their conjugates; real roots by `_continuation_owners` (which
    pairs the two roots of a critically damped mode, a double root that rounding splits
    into two close real ones, with each other, and a cluster of equal modes nested).  The
    pairing is called ``"conjugate"`` when every real pair is such a double root (within
    `DOUBLE_ROOT_RTOL`), so that the name does not depend on whether rounding leaves a
    double root real or makes it a complex pair.
    """
    is_real = _is_real(lam)
    real = [i for i in range(lam.size) if is_real[i]]
    cplx = [i for i in range(lam.size) if not is_real[i]]
    pairs = _conjugate_pairs(cplx, lam)
    if not real:
        return pairs, "conjugate"
    owners = _continuation_owners(Mr, Kr, Cr, lam)
    left = list(real)
    if owners is not None:
        by_owner: dict[int, list[int]] = {}
        for i in real:
            by_owner.setdefault(int(owners[i]), []).append(i)
        left = []
        for idx in by_owner.values():
            if len(idx) == 2:
                pairs.append((idx[0], idx[1]))
            else:
                left += idx
    def double(i, j):
        return abs(lam[i] - lam[j]) <= DOUBLE_ROOT_RTOL * max(abs(lam[i]), abs(lam[j]), zero_tol)

    method = "conjugate" if all(double(i, j) for i, j in pairs if i in real) else "continuation"
    if left:
        method = "sorted" if owners is None or len(left) == len(real) else "continuation+sorted"
        left.sort(key=lambda i: lam[i].real)
        pairs += [(left[k], left[k + 1]) for k in range(0, len(left) - 1, 2)]
    return pairs, method


# --------------------------------------------------------------------------- analysis
def modal_analysis(M, K, C, *, zero_tol: float | None = None, rank_rtol: float = DEFAULT_RANK_RTOL) -> ModalAnalysis:
    """Modes of M q̈ + C q̇ + K q = 0: ζ_i and ω_n,i per mode, ZP modes set apart.

    Saldarriaga et al. §4, eqs. (22)–(23): the eigenvalues of
    A = [[0, I], [-M⁻¹K, -M⁻¹C]], grouped into modes (see the module notes).

    Parameters
    ----------
    M : array_like, shape (n, n)
        Inertia, kg·m², symmetric positive definite.
    K : array_like, shape (n, n)
        Stiffness, N·m/rad; symmetric or not (K_B, K_G make it non-symmetric).
    C : array_like, shape (n, n)
        Damping, N·m·s/rad; symmetric or not.
    zero_tol : float, optional
        Eigenvalues with |λ| ≤ zero_tol (rad/s) that remain after the exact
        removal of the common null space of K and C are zero modes too.
        Default 1e-6 · max(1, max |λ|).
    rank_rtol : float
        Relative singular-value tolerance for the common null space of
        [K; C; Kᵀ; Cᵀ] (the ZP directions).

    Returns
    -------
    ModalAnalysis
    """
    M, K, C = _check_system(M, K, C)
    n = M.shape[0]
    A = state_matrix(M, K, C)
    N = _null_space(np.vstack([K, C, K.T, C.T]), rank_rtol)
    if N.shape[1]:
        # V: basis of the complement of N that is M-orthogonal to it (Nᵀ M V = 0)
        V = _null_space((M @ N).T, 1e-12) if N.shape[1] < n else np.zeros((n, 0))
    else:
        V = np.eye(n)
    modes: list[Mode] = []
    pairing = "conjugate"
    r = V.shape[1]
    if r:
        Mr, Kr, Cr = V.T @ M @ V, V.T @ K @ V, V.T @ C @ V
        Mr = 0.5 * (Mr + Mr.T)
        Ar = state_matrix(Mr, Kr, Cr)
        lam, X = np.linalg.eig(Ar)
        tol = zero_tol if zero_tol is not None else 1e-6 * max(1.0, float(np.max(np.abs(lam))))
        pairs, pairing = _pair_roots(Mr, Kr, Cr, lam, tol)
        for i, j in pairs:
            a, b = lam[i], lam[j]
            if a.imag < 0 or (a.imag == 0 and abs(b) < abs(a)):  # Im ≥ 0 first, or the slower root first
                i, j, a, b = j, i, b, a
            kind, zeta, w = mode_of_pair(a, b, tol)
            shape = _normalise_shape(V @ X[:r, i], M)
            modes.append(Mode(kind, np.array([a, b], dtype=complex), zeta, w, shape))
    # exact ZP modes: double zero eigenvalues along N, M-orthonormalised
    if N.shape[1]:
        L = np.linalg.cholesky(N.T @ M @ N)
        Nm = N @ np.linalg.inv(L).T
        for k in range(Nm.shape[1]):
            modes.append(Mode("zero", np.zeros(2, dtype=complex), float("nan"), 0.0,
                              _normalise_shape(Nm[:, k], M)))
    order = {k: i for i, k in enumerate(KINDS)}
    modes.sort(key=lambda m: (m.kind == "zero", m.omega_n, order[m.kind]))
    return ModalAnalysis(modes=modes, A=A, null_space=N, pairing=pairing)

