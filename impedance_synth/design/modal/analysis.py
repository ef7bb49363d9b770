"""Modal analysis of M q̈ + C q̇ + K q = τ: modes, their kinds, ζ and ω_n (Saldarriaga et al. §4).

Each mode is a pair of eigenvalues of the state matrix A of eq. (23); zero-potential
modes are split off exactly and real roots are paired by continuation from the
undamped system.  Conventions and references: `impedance_synth.design.modal`.

Pairing rules (`follow_modes`, `pairs_from_labels`), chosen so that rounding cannot change them:

* a complex root pairs with its conjugate, always (the factor (λ - a)(λ - ā) is real);
* real roots keep the partner they had along A(s) = [[0, I], [-M⁻¹K, -s M⁻¹C]] from
  s = 0 (C = 0), where every mode is a conjugate pair ±iω_k: the labels of the modes at
  s = 0 mean nothing (a repeated eigenvalue of M⁻¹K, as for the inertia-shaped stiffness of
  Coleman et al. §3.1 whose Σ_K repeats, has copies that only the damping tells apart), only
  which roots were conjugates does; a conjugate pair that reaches the real axis gives the
  two real roots of one mode, and two real roots of different modes that meet and leave the
  real axis become one mode (their former partners the other).  Wherever at most two roots
  are real the split is forced, so the path is followed from the last such s found
  (`_forced_start`), not from s = 0;
* whole modes that the path cannot tell apart (within `COINCIDENT_RTOL`: equal modes, or
  equal modes meeting at one exceptional point) are paired nested once real, slowest with
  fastest (`_nested_labels`), exact for a cluster of equal classically damped modes
  (λ₊λ₋ = ω_n² for each, Coleman et al. eq. (12)); pairing such copies by the order the
  solver returns them made e.g. K = 100·M with ξ = 1.5 into modes of ζ = 1.  A single root of
  one mode crossing a single root of another (a decoupled system) is carried through by the
  prediction instead.

Why rounding cannot change the pairing.  The eigenvalues of A(s) are continuous in s (Kato,
*Perturbation Theory for Linear Operators*, 1995, II §5.1), and the sum and product of a
mode's two roots are analytic while the mode stays apart from the others (Kato II §1.8), so
"the roots a mode's pair ±iω_k becomes at s = 1" is well defined wherever modes do not meet
on the way; `follow_modes` follows them with steps that must resolve every encounter (each
root within a quarter of its gap to other modes, no distance between modes changing by half
of itself within a step).  Computed eigenvalues are those of A(s) + E with ‖E‖ ≲ c·n·u·‖A(s)‖
(the QR algorithm is backward stable, Golub & Van Loan, *Matrix Computations*, 4th ed.,
§7.5.6), hence within κ(X)‖E‖ of the exact ones (Bauer & Fike, Numer. Math. 2 (1960) 137;
within ‖E‖^{1/2} near a defective double root, the worst case of Elsner's bound, Stewart &
Sun, *Matrix Perturbation Theory*, 1990, IV.1.3).  The step tests compare errors and
motions with distances between roots of different modes, and only distances above
`COINCIDENT_RTOL` · max |λ| ≈ √u · max |λ| count: that is the size of the rounding error at a
defective double root, and a simple root moves by κ(X)‖E‖, orders of magnitude less, so
moving the inputs by rounding cannot change the match of an accepted step.  It can move an
accept/reject decision that sits at its threshold, which changes the steps taken but not
the labels, since every sequence of accepted steps resolves the same paths
(tests/test_certify_pairing.py: steps 64 times shorter give the same pairs).  What remains
decided by rounding is what the module cannot resolve, and it says so: modes within
`COINCIDENT_RTOL` of each other (paired nested, exact for equal modes), a step taken at the
smallest step without passing its tests (status `UNRESOLVED`) and a path not completed in
`MAX_STEPS` steps (`NOT_FOLLOWED`: pairing ``"sorted"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from impedance_synth.core.validate import as_matrix, check_spd
from impedance_synth.opspace.plant import state_matrix

__all__ = ["KINDS", "Mode", "ModalAnalysis", "modal_analysis", "mode_of_pair", "follow_modes", "pairs_from_labels",
           "reduced_system"]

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

#: A continuation step is accepted only if every root lands within this fraction of its gap (the
#: distance from its prediction to the nearest root of another mode), see `follow_modes`.
MATCH_FRACTION = 0.25

#: ... and if the distance between any two roots of different modes changes by less than this
#: fraction of itself within the step (`follow_modes`).
MOTION_FRACTION = 0.5

#: Most steps tried on one continuation path (`follow_modes`).
MAX_STEPS = 5000

#: `follow_modes` status: followed, but a step was taken at the smallest step without passing its tests.
UNRESOLVED = 1

#: `follow_modes` status: not completed in ``max_steps`` steps.
NOT_FOLLOWED = 2

#: First, largest and smallest step in s of the continuation.
_H0, _H_MAX, _H_MIN = 1.0 / 64, 1.0 / 16, 1e-10

#: Halvings of [0, 1] in the search for the start of the continuation (`_forced_start`).
_START_LEVELS = 4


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
    """Group of each root: labels joined where whole modes coincide (roots within ``tiny``).

    A label joins a group only when *both* its roots lie within ``tiny`` of roots of other
    labels: copies of one repeated mode (equal modes, or equal modes meeting at one exceptional
    point), which only `_split_coincident` can tell apart.  A single root of one mode meeting a
    single root of another (two real roots crossing, as in a decoupled system) leaves both labels
    apart: the match by prediction carries them through, and nesting them would pair the crossing
    roots with each other's partners.

    Returns an array of group numbers (the smallest label of the group), one per root; a label
    that coincides with no other as a whole is a group of its own.
    """
    close = (np.abs(roots[:, None] - roots[None, :]) <= tiny) & (owner[:, None] != owner[None, :])
    covered = {int(l): True for l in owner}
    for i in range(roots.size):
        covered[int(owner[i])] &= bool(close[i].any())
    rep = {int(l): int(l) for l in owner}

    def find(l):
        while rep[l] != l:
            rep[l] = rep[rep[l]]
            l = rep[l]
        return l

    for i, j in zip(*np.nonzero(np.triu(close, 1))):
        a, b = int(owner[i]), int(owner[j])
        if covered[a] and covered[b]:
            a, b = find(a), find(b)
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


def _label_pairs(owner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the two roots of each label, shape (P, m) each, for labels (P, 2m) used twice each."""
    order = np.argsort(owner, axis=1, kind="stable")
    return order[:, 0::2], order[:, 1::2]


def _conjugates_paired(roots: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """Per row: every label holds two real roots or an exact conjugate pair, shape (P,), bool.

    Then `_conjugates_share_labels` changes nothing (for rows without coincident roots, where
    the conjugate of a root is the only root at its place).
    """
    i1, i2 = _label_pairs(owner)
    a, b = np.take_along_axis(roots, i1, axis=1), np.take_along_axis(roots, i2, axis=1)
    ra, rb = _is_real(a), _is_real(b)
    return np.all((ra & rb) | (~ra & ~rb & (b == np.conj(a))), axis=1)


def _predict(cur: np.ndarray, prev: np.ndarray, owner: np.ndarray, ratio: np.ndarray) -> np.ndarray:
    """The roots predicted at the next step, mode by mode, shape (P, 2m).

    The sum σ and product π of the two roots of each label are extrapolated linearly (secant
    through the last two steps, ``ratio`` = h / previous h, shape (P, 1)), and the prediction
    is the two roots of λ² − σλ + π.  σ and π of a mode are analytic in s as long as its roots
    stay apart from the other modes' (Kato, *Perturbation Theory for Linear Operators*, II §1.8:
    the symmetric functions of a separated group of eigenvalues), also where the two roots meet
    the real axis, at which each root alone has a square-root singularity that a root-by-root
    extrapolation cannot follow.  Each predicted root goes to the index whose own secant
    prediction it is nearer to (which of a mode's two roots is which does not matter).
    """
    lin = cur + (cur - prev) * ratio
    i1, i2 = _label_pairs(owner)
    a, b = np.take_along_axis(cur, i1, 1), np.take_along_axis(cur, i2, 1)
    pa, pb = np.take_along_axis(prev, i1, 1), np.take_along_axis(prev, i2, 1)
    sig = (a + b) + ((a + b) - (pa + pb)) * ratio
    pi = a * b + (a * b - pa * pb) * ratio
    d = np.sqrt(sig * sig / 4 - pi)
    d = np.where(sig.real * d.real + sig.imag * d.imag < 0, -d, d)   # z1 the root of larger modulus
    z1 = sig / 2 + d
    safe = np.where(z1 != 0, z1, 1.0)
    z2 = np.where(z1 != 0, pi / safe, sig / 2 - d)                    # the other from the product
    la, lb = np.take_along_axis(lin, i1, 1), np.take_along_axis(lin, i2, 1)
    swap = np.abs(z1 - la) + np.abs(z2 - lb) > np.abs(z1 - lb) + np.abs(z2 - la)
    pred = np.empty_like(cur)
    np.put_along_axis(pred, i1, np.where(swap, z2, z1), 1)
    np.put_along_axis(pred, i2, np.where(swap, z1, z2), 1)
    return pred


@dataclass
class _Paths:
    """The state of many continuations (rows: paths), advanced together by `follow_modes`."""

    cur: np.ndarray       # (P, 2m) roots at s, in the order of the labels' indices
    prev: np.ndarray      # (P, 2m) the same roots one accepted step earlier
    owner: np.ndarray     # (P, 2m) label of each root
    prev_h: np.ndarray    # (P,) the last accepted step
    last_err: np.ndarray  # (P, 2m) its prediction errors
    has_prev: np.ndarray  # (P,) bool
    s: np.ndarray         # (P,)
    h: np.ndarray         # (P,) the next step to try
    tries: np.ndarray     # (P,) steps tried
    forced: np.ndarray    # (P,) steps taken at _H_MIN without passing the tests
    halved: np.ndarray    # (P,) bool: the last step tried was rejected
    at_end: np.ndarray    # (P, 2m) index into lam_end of each root at s = 1
    done: np.ndarray      # (P,) bool
    failed: np.ndarray    # (P,) bool


def follow_modes(A, lam_end, *, max_steps: int = MAX_STEPS,
                 max_step: float = _H_MAX) -> tuple[np.ndarray, np.ndarray]:
    """Mode label of each eigenvalue of many state matrices, following the roots of A(s) from s = 0.

    For each A = [[0, I], [-M⁻¹K, -M⁻¹C]] (Saldarriaga et al. eq. (23)) the path is
    A(s) = [[0, I], [-M⁻¹K, -s M⁻¹C]], s from 0 to 1.  At s = 0 the roots are ±√(-μ_k) for
    the eigenvalues μ_k of M⁻¹K: a conjugate pair ±iω_k per mode; the path is taken up where
    the split is forced (at most two real roots, `_forced_start`).  Each step predicts the
    roots mode by mode (`_predict`), computes the eigenvalues at the new s (one batched
    ``eigvals`` for all paths) and matches them to the predictions (Hungarian assignment).
    A step is accepted when

    * every root lands within a quarter of the distance from its prediction to the nearest
      root of another mode (the *gap*), and so would the prediction error expected from the
      last step (it grows like h²): the match is then unambiguous;
    * the distance between any two roots of different modes changes in the step by less than
      `MOTION_FRACTION` (half) of itself: no two modes can have passed through each other
      within the step, which the end points alone do not show where a step jumps over a
      narrow avoided crossing (two real roots that approach and part again, exchanging their
      velocities, look like two roots that cross).

    Otherwise the step is halved; the step after an accepted one is twice as long (as long, right
    after a halving), up to ``max_step``.  Roots of different modes closer than
    `COINCIDENT_RTOL` · max |λ| are not told apart (the limit below which rounding decides, see
    the module notes) and exempt from both tests;
    two roots that become a conjugate pair in the step (two real roots of different modes that
    meet and leave the real axis) are exempt from each other, since they are one mode
    afterwards whichever way they were matched (`_conjugates_share_labels`).

    What a label means is only which two roots share it, and two rules keep that free of
    round-off where the matching alone is not:

    * a complex root always shares its label with its conjugate
      (`_conjugates_share_labels`): at s = 0 every mode is a conjugate pair, so a repeated
      μ (the inertia-shaped K of Coleman et al. §3.1, whose Σ_K repeats) needs no
      labelling of its copies, and a conjugate pair that meets the real axis gives two
      real roots of one mode;
    * whole modes that coincide (within `COINCIDENT_RTOL` of the largest |λ|, where the
      matching cannot tell them apart) are relabelled nested once they are real
      (`_split_coincident`), which is exact for equal modes.

    Parameters
    ----------
    A : array_like, shape (P, 2m, 2m)
        The state matrices at s = 1 (`impedance_synth.opspace.plant.state_matrix`), 1/s and 1/s².
    lam_end : array_like, shape (P, 2m), complex
        Their eigenvalues, 1/s (the last step matches to these, so the labels refer to them).
    max_steps : int
        Most steps tried per path.
    max_step : float
        Longest step in s (default 1/16).  Shorter steps follow the same paths at more cost
        (the tests use it to check that the steps resolve them).

    Returns
    -------
    labels : ndarray, shape (P, 2m), int
        The mode (0 … m − 1) of each entry of ``lam_end``: each label is used twice; -1 on a
        row whose path was not followed.
    status : ndarray, shape (P,), int
        0: followed; `UNRESOLVED`: followed, but some step was taken at the smallest step without
        passing the tests (the match there is the prediction's, not a verified one);
        `NOT_FOLLOWED`: not completed in ``max_steps`` steps.
    """
    A1 = np.asarray(A, dtype=float)
    lam_end = np.asarray(lam_end, dtype=complex)
    P, N = lam_end.shape
    m = N // 2
    if P == 0:
        return np.zeros((0, N), dtype=int), np.zeros(0, dtype=int)
    damping = A1[:, m:, m:].copy()
    r = np.sqrt(-np.linalg.eigvals(-A1[:, m:, :m]).astype(complex))
    cur = np.concatenate([r, -r], axis=1)
    owner = np.tile(np.concatenate([np.arange(m), np.arange(m)]), (P, 1))
    scale = np.maximum(1.0, np.maximum(np.max(np.abs(lam_end), axis=1), np.max(np.abs(cur), axis=1)))
    tiny = COINCIDENT_RTOL * scale          # roots of different modes closer than this cannot be told apart
    As = A1.copy()
    s0, at_s0 = _forced_start(As, damping, m)
    late = s0 > 0
    cur[late] = at_s0[late]
    for p in np.flatnonzero(late):
        owner[p] = _forced_labels(cur[p])
    for p in np.flatnonzero(~_conjugates_paired(cur, owner)):
        _conjugates_share_labels(cur[p], owner[p])
    st = _Paths(cur=cur, prev=cur.copy(), owner=owner, prev_h=np.ones(P), last_err=np.zeros((P, N)),
                has_prev=np.zeros(P, dtype=bool), s=s0, h=np.full(P, min(_H0, max_step)), tries=np.zeros(P, dtype=int),
                forced=np.zeros(P, dtype=int), halved=np.zeros(P, dtype=bool), at_end=np.zeros((P, N), dtype=int),
                done=np.zeros(P, dtype=bool),
                failed=np.zeros(P, dtype=bool))
    while True:
        idx = np.flatnonzero(~st.done & ~st.failed)
        over = st.tries[idx] >= max_steps
        st.failed[idx[over]] = True
        idx = idx[~over]
        if idx.size == 0:
            break
        _advance(st, idx, As, damping, lam_end, tiny, m, max_step)
    labels = np.full((P, N), -1, dtype=int)
    for p in np.flatnonzero(~st.failed):
        labels[p, st.at_end[p]] = st.owner[p]
    status = np.where(st.failed, NOT_FOLLOWED, np.where(st.forced > 0, UNRESOLVED, 0))
    return labels, status


def _forced_start(As: np.ndarray, damping: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Per path, an s where at most two roots of A(s) are real, found by bisection, and the roots there.

    Where at most two roots are real, the split of the roots into modes is forced: a complex
    root pairs with its conjugate, and the two real roots, if any, are the mode left.  The
    labels there do not depend on the path before, so the continuation starts at the largest
    such s the bisection finds (`_START_LEVELS` halvings of [0, 1]; s = 0 if none: the
    undamped roots ±iω_k).  The property need not hold on all of [0, s]: any s where it
    holds will do.

    Returns
    -------
    s0 : ndarray, shape (P,)
    roots : ndarray, shape (P, 2m), complex
        The eigenvalues of A(s0) (unused where s0 = 0).
    """
    P = As.shape[0]
    lo, hi = np.zeros(P), np.ones(P)
    roots = np.zeros((P, 2 * m), dtype=complex)
    for _ in range(_START_LEVELS):
        mid = 0.5 * (lo + hi)
        As[:, m:, m:] = mid[:, None, None] * damping
        lam = np.linalg.eigvals(As)
        few = np.count_nonzero(_is_real(lam), axis=1) <= 2
        roots[few] = lam[few]
        lo = np.where(few, mid, lo)
        hi = np.where(few, hi, mid)
    return lo, roots


def _forced_labels(roots: np.ndarray) -> np.ndarray:
    """Labels of roots with at most two real ones: conjugates share a label, the real ones the last."""
    labels = np.empty(roots.size, dtype=int)
    real = np.flatnonzero(_is_real(roots))
    pairs = _conjugate_pairs([int(i) for i in np.flatnonzero(~_is_real(roots))], roots)
    if real.size == 2:
        pairs.append((int(real[0]), int(real[1])))
    for k, (i, j) in enumerate(pairs):
        labels[i] = labels[j] = k
    return labels


def _advance(st: _Paths, idx: np.ndarray, As: np.ndarray, damping: np.ndarray, lam_end: np.ndarray,
             tiny: np.ndarray, m: int, max_step: float) -> None:
    """Try one step on each path ``idx`` of ``st`` (the rules: `follow_modes`); update ``st`` in place."""
    N = 2 * m
    st.tries[idx] += 1
    h = np.minimum(st.h[idx], 1.0 - st.s[idx])
    st.h[idx] = h
    last = st.s[idx] + h >= 1.0
    new = np.empty((idx.size, N), dtype=complex)
    mid = idx[~last]
    if mid.size:
        As[mid, m:, m:] = (st.s[mid] + st.h[mid])[:, None, None] * damping[mid]  # A(s): the damping block scaled
        new[~last] = np.linalg.eigvals(As[mid])
    new[last] = lam_end[idx[last]]
    ratio = np.where(st.has_prev[idx], h / st.prev_h[idx], 0.0)[:, None]
    cur, own = st.cur[idx], st.owner[idx]
    pred = _predict(cur, st.prev[idx], own, ratio)
    cost = np.abs(pred[:, :, None] - new[:, None, :])
    ci = np.argmin(cost, axis=2)
    for k in np.flatnonzero(~np.all(np.sort(ci, axis=1) == np.arange(N), axis=1)):
        ci[k] = linear_sum_assignment(cost[k])[1]       # nearest roots clash: the optimal assignment
    err = np.take_along_axis(cost, ci[:, :, None], axis=2)[:, :, 0]
    t = tiny[idx][:, None]
    t3 = t[:, :, None]
    d0 = cur[:, :, None] - cur[:, None, :]
    a0 = np.abs(d0)
    # groups: a label each, except where whole modes coincided at the last step (copies of one
    # repeated mode count as one mode; their order is settled below)
    differ = own[:, :, None] != own[:, None, :]
    coinc = np.any((a0 <= t3) & differ, axis=(1, 2))
    group = own.copy()
    for k in np.flatnonzero(coinc):
        group[k] = _label_groups(cur[k], own[k], float(tiny[idx[k]]))
        differ[k] = group[k][:, None] != group[k][None, :]
    new_group = np.empty_like(group)
    np.put_along_axis(new_group, ci, group, axis=1)
    step = np.take_along_axis(new, ci, axis=1)
    # conj[k, i, j]: step j is the conjugate of step i (non-real): the two are one mode after the
    # step however they were matched, so neither counts in the other's gap or motion
    conj = (np.abs(step[:, :, None] - np.conj(step)[:, None, :]) <= t3) & ~_is_real(step)[:, :, None]
    # the gap: distance from each prediction to the nearest root of another group
    other = np.where(group[:, :, None] == new_group[:, None, :], np.inf, cost)
    kk, ii, jj = np.nonzero(conj)
    other[kk, ii, ci[kk, jj]] = np.inf
    gap = other.min(axis=2)
    expected = st.last_err[idx] * ratio ** 2
    ok = np.all((gap <= t) | ((err < MATCH_FRACTION * gap) & (expected < MATCH_FRACTION * gap)), axis=1)
    # no two modes pass through each other within the step
    d1 = step[:, :, None] - step[:, None, :]
    amin = np.minimum(a0, np.abs(d1))
    watched = differ & ~conj & ~conj.transpose(0, 2, 1) & (amin > t3)
    ok &= ~np.any(watched & (np.abs(d1 - d0) >= MOTION_FRACTION * amin), axis=(1, 2))
    small = h <= _H_MIN
    st.forced[idx[~ok & small]] += 1
    accept = ok | small
    was_halved = st.halved[idx]
    st.h[idx[~accept]] /= 2
    st.halved[idx] = ~accept
    ka = np.flatnonzero(accept)
    if ka.size == 0:
        return
    pa = idx[ka]
    for k in ka[coinc[ka]]:
        _split_coincident(group[k], step[k], st.owner[idx[k]])
    for k in ka[~_conjugates_paired(step[ka], st.owner[pa])]:
        _conjugates_share_labels(step[k], st.owner[idx[k]])
    st.prev[pa] = st.cur[pa]
    st.prev_h[pa] = h[ka]
    st.last_err[pa] = err[ka]
    st.has_prev[pa] = True
    st.cur[pa] = step[ka]
    fin = last[ka]
    st.s[pa[~fin]] += h[ka][~fin]
    st.s[pa[fin]] = 1.0
    st.done[pa[fin]] = True
    st.at_end[pa[fin]] = ci[ka][fin]
    st.h[pa] = np.minimum(np.where(was_halved[ka], 1.0, 2.0) * h[ka], max_step)  # no growth right after a halving


def _continuation_owners(Ar: np.ndarray, lam_end: np.ndarray, max_steps: int = MAX_STEPS) -> np.ndarray | None:
    """Mode label of each eigenvalue ``lam_end`` of the state matrix ``Ar`` of (Mr, Kr, Cr) (`follow_modes`).

    Returns None if the path could not be followed in ``max_steps`` steps (the caller then
    falls back to a sorted pairing and says so).
    """
    labels, status = follow_modes(Ar[None], np.asarray(lam_end, dtype=complex)[None],
                                  max_steps=max_steps)
    return None if status[0] == NOT_FOLLOWED else labels[0]


def pairs_from_labels(lam: np.ndarray, labels: np.ndarray | None,
                      zero_tol: float = 0.0) -> tuple[list[tuple[int, int]], str]:
    """Indices of the eigenvalues ``lam`` paired into modes: complex roots with their conjugates,
    real roots by their ``labels`` (`follow_modes`).

    Parameters
    ----------
    lam : ndarray, shape (2m,), complex
        Eigenvalues of a state matrix, 1/s.
    labels : ndarray, shape (2m,), int, or None
        Their mode labels; None (or a real root whose label is not shared with another real
        root) falls back to pairing the real roots left by sorted order.
    zero_tol : float
        Roots within this of 0 count as nearly double with each other (for the name only), 1/s.

    Returns
    -------
    pairs : list of (int, int)
        m pairs of indices into ``lam``.
    pairing : str
        ``"conjugate"`` when every real pair is a (nearly) double root (within
        `DOUBLE_ROOT_RTOL`: a critically damped mode, whichever way rounding leaves it, real or
        a complex pair), ``"continuation"`` when the labels paired other real roots,
        ``"sorted"`` or ``"continuation+sorted"`` when all or some real roots were paired by
        sorted order (see `ModalAnalysis.pairing`).
    """
    is_real = _is_real(lam)
    real = [i for i in range(lam.size) if is_real[i]]
    cplx = [i for i in range(lam.size) if not is_real[i]]
    pairs = _conjugate_pairs(cplx, lam)
    if not real:
        return pairs, "conjugate"
    left = list(real)
    if labels is not None and len(real) > 2:
        by_label: dict[int, list[int]] = {}
        for i in real:
            by_label.setdefault(int(labels[i]), []).append(i)
        left = []
        for ij in by_label.values():
            if len(ij) == 2:
                pairs.append((ij[0], ij[1]))
            else:
                left += ij
    elif len(real) == 2:  # two real roots are one mode, whatever their labels
        pairs.append((real[0], real[1]))
        left = []

    def double(i, j):
        return abs(lam[i] - lam[j]) <= DOUBLE_ROOT_RTOL * max(abs(lam[i]), abs(lam[j]), zero_tol)

    method = "conjugate" if all(double(i, j) for i, j in pairs if i in real) else "continuation"
    if left:
        method = "sorted" if labels is None or len(left) == len(real) else "continuation+sorted"
        left.sort(key=lambda i: lam[i].real)
        pairs += [(left[k], left[k + 1]) for k in range(0, len(left) - 1, 2)]
    return pairs, method


def _pair_roots(Ar: np.ndarray, lam: np.ndarray, zero_tol: float) -> tuple[list[tuple[int, int]], str]:
    """Indices of the eigenvalues ``lam`` of the reduced A ``Ar``, paired into modes (`pairs_from_labels`).

    The continuation (`follow_modes`) is run only where more than two roots are real: two real
    roots are one mode, and complex roots pair with their conjugates.
    """
    labels = _continuation_owners(Ar, lam) if np.count_nonzero(_is_real(lam)) > 2 else None
    return pairs_from_labels(lam, labels, zero_tol)


# --------------------------------------------------------------------------- analysis
def reduced_system(M, K, C, rank_rtol: float = DEFAULT_RANK_RTOL):
    """The ZP directions of (M, K, C) and the system on the complement that is M-orthogonal to them.

    Parameters
    ----------
    M, K, C : ndarray, shape (n, n)
        Inertia (SPD), stiffness and damping (SI joint units).
    rank_rtol : float
        Relative singular-value tolerance for the common null space of [K; C; Kᵀ; Cᵀ].

    Returns
    -------
    N : ndarray, shape (n, d)
        Orthonormal basis of the common null space (the ZP directions; d may be 0).
    V : ndarray, shape (n, n - d)
        Basis of its complement with Nᵀ M V = 0 (the identity when d = 0).
    (Mr, Kr, Cr) : tuple of ndarray, each shape (n - d, n - d)
        VᵀMV (symmetrised), VᵀKV, VᵀCV: the NZP dynamics, which decouple from the ZP
        coordinates (Nᵀ M q̈ = 0 along N); their 2(n - d) roots are the nonzero roots of the
        full state matrix.
    """
    N = _zp_directions(K, C, rank_rtol)
    V, reduced = _complement_system(M, K, C, N)
    return N, V, reduced


def _zp_directions(K, C, rank_rtol: float = DEFAULT_RANK_RTOL) -> np.ndarray:
    """N of `reduced_system`: orthonormal basis of the common null space of [K; C; Kᵀ; Cᵀ]."""
    return _null_space(np.vstack([K, C, K.T, C.T]), rank_rtol)


def _complement_system(M, K, C, N: np.ndarray):
    """V and (Mr, Kr, Cr) of `reduced_system` for the ZP directions N (`_zp_directions`)."""
    n = M.shape[0]
    if N.shape[1]:
        # V: basis of the complement of N that is M-orthogonal to it (Nᵀ M V = 0)
        V = _null_space((M @ N).T, 1e-12) if N.shape[1] < n else np.zeros((n, 0))
    else:
        V = np.eye(n)
    Mr, Kr, Cr = V.T @ M @ V, V.T @ K @ V, V.T @ C @ V
    return V, (0.5 * (Mr + Mr.T), Kr, Cr)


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
    A = state_matrix(M, K, C)
    N, V, (Mr, Kr, Cr) = reduced_system(M, K, C, rank_rtol)
    modes: list[Mode] = []
    pairing = "conjugate"
    r = V.shape[1]
    if r:
        Ar = state_matrix(Mr, Kr, Cr)
        lam, X = np.linalg.eig(Ar)
        tol = zero_tol if zero_tol is not None else 1e-6 * max(1.0, float(np.max(np.abs(lam))))
        pairs, pairing = _pair_roots(Ar, lam, tol)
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

