"""Modal analysis of M q̈ + C q̇ + K q = τ and parameter studies of the damping (Saldarriaga et al.).

The closed loop of a joint-based impedance controller, Saldarriaga et al. eq. (2),
has the state matrix of eq. (23)::

    A = [[0, I], [-M⁻¹K, -M⁻¹C]]

Each *mode* is a pair of eigenvalues of A, with a damping ratio ζ and a natural
frequency ω_n read from the pair's second-order factor λ² + 2ζω_n λ + ω_n²:

* ``underdamped``: a complex-conjugate pair λ, λ̄ (|ζ| < 1), ω_n = |λ|, ζ = -Re λ / |λ|;
* ``overdamped``: two real roots λ_a, λ_b, ω_n = √(λ_a λ_b), ζ = -(λ_a + λ_b) / (2 ω_n) ≥ 1
  (the paper prints these as "1+" with no ω_n);
* ``zero``: a zero-potential-energy (ZP) mode of a redundant arm: a direction of
  joint motion that K and C do not see (J v = 0 for K = JᵀK_C J, C = JᵀC_C J).
  The paper sets these apart; ζ is undefined (None in JSON) and ω_n = 0.

ZP modes are removed exactly: the common null space N of K, C, Kᵀ and Cᵀ is
split off, and the remaining (non-zero-potential, NZP) dynamics are written on
the complement of N that is M-orthogonal to it, where they decouple from the
ZP coordinates (Nᵀ M q̈ = 0).  Two real roots of A have no unique pairing in
general; they are paired by following the roots from the undamped system
(C scaled by s = 0, where each mode is the pair ±√(-μ) of an eigenvalue μ of
M⁻¹K) to s = 1, matching eigenvalues step by step with a predictor.

A parameter study sets one or more elements of C_C (or K_C) to a sweep of
values, maps them to joint space (`impedance_synth.design.mapping`) and follows
each mode across the values by matching modes between neighbouring values
(eigenvalues and mode shapes), not by sorting.

References
----------
C. Saldarriaga, J. J. Patiño, C. G. Helguero, I. Kao, "Joint-Based Robotic
Impedance Control Transformations: An Experimental Study", §4, eqs. (22)–(24),
§5.2 (the modal table), §6 and Fig. 7 (the study of element (3, 5) of C_C).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from impedance_synth.core.validate import as_matrix, as_vector, check_spd
from impedance_synth.core.errors import DimensionError, InputError
from impedance_synth.design.mapping import cartesian_to_joint
from impedance_synth.opspace.plant import state_matrix

__all__ = [
    "KINDS",
    "Mode",
    "ModalAnalysis",
    "ModalStudy",
    "modal_analysis",
    "mode_of_pair",
    "track_modes",
    "study_modes",
    "cartesian_element_study",
]

#: The kinds of mode, in the order they are listed in a `ModalAnalysis`.
KINDS = ("underdamped", "overdamped", "zero")

#: |ζ| ≥ 1 - CRITICAL_TOL counts as overdamped (a computed critically damped pair has ζ = 1 ± rounding).
CRITICAL_TOL = 1e-9

#: Real roots closer than this (relative) are one (nearly) double root: a critically damped mode.
DOUBLE_ROOT_RTOL = 1e-4

#: Roots of different modes closer than this (relative to max |λ|) are not told apart while
#: following them (a defective multiple root is only known to about √ε relative).
COINCIDENT_RTOL = 1e-8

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
        following them from C = 0) or ``"sorted"`` (the continuation could not be
        completed; those real roots paired by sorted order).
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


def _continuation_owners(Mr, Kr, Cr, lam_end: np.ndarray, max_steps: int = 5000) -> np.ndarray | None:
    """Mode label of each eigenvalue at s = 1, following the roots of A(s) from s = 0.

    A(s) = [[0, I], [-M⁻¹K, -s M⁻¹C]].  At s = 0 the roots are ±√(-μ_k) for the
    eigenvalues μ_k of M⁻¹K, which defines mode k.  Each step predicts the roots
    linearly from the last two steps, computes the eigenvalues at the new s and
    matches them to the predictions (Hungarian assignment).  A step is accepted
    when every root lands within a quarter of the distance from its prediction
    to the nearest root of another mode, and the predictor's error expected from
    the last step (it grows like h²) is as small: then the match is unambiguous,
    also where two real roots of different modes cross.  Otherwise the step is
    halved.
    Returns None if the path could not be followed in ``max_steps`` steps (the
    caller then falls back to a sorted pairing and says so).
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
    prev, prev_h, last_err = None, None, None
    scale = max(1.0, float(np.max(np.abs(lam_end))), float(np.max(np.abs(cur))))
    tiny = COINCIDENT_RTOL * scale          # roots of different modes closer than this cannot be told apart
    s, h, h_max, h_min = 0.0, 1.0 / 64, 1.0 / 16, 1e-10
    for _ in range(max_steps):
        if s >= 1.0:
            break
        h = min(h, 1.0 - s)
        pred = cur if prev is None else cur + (cur - prev) * (h / prev_h)
        new = eig(s + h)
        cost = np.abs(pred[:, None] - new[None, :])
        ri, ci = linear_sum_assignment(cost)
        err = cost[ri, ci]
        new_owner = np.empty(2 * m, dtype=int)
        new_owner[ci] = owner[ri]
        other = cost.copy()
        other[owner[:, None] == new_owner[None, :]] = np.inf
        gap = other.min(axis=1)
        # the predictor's error grows like h²: expect last_err · (h / prev_h)² from the last step
        expected = np.zeros(2 * m) if last_err is None else last_err * (h / prev_h) ** 2
        ok = (gap <= tiny) | ((err < 0.25 * gap) & (expected < 0.25 * gap))
        if np.all(ok) or h <= h_min:
            prev, prev_h, last_err = cur, h, err
            cur = new[ci]
            s += h
            h = min(2 * h, h_max)
        else:
            h /= 2
    else:
        return None
    # match the path's end to the eigenvalues the caller computed at s = 1
    cost = np.abs(cur[:, None] - lam_end[None, :])
    ri, ci = linear_sum_assignment(cost)
    out = np.empty(2 * m, dtype=int)
    out[ci] = owner[ri]
    return out


def _pair_roots(Mr, Kr, Cr, lam: np.ndarray, zero_tol: float) -> tuple[list[tuple[int, int]], str]:
    """Indices of the eigenvalues ``lam`` of the reduced A, paired into modes.

    Complex roots pair with their conjugates.  Real roots that are equal to
    within `DOUBLE_ROOT_RTOL` (a critically damped mode: a double root that
    rounding splits into two close real ones) pair with each other; any other
    real roots are paired by `_continuation_owners`.
    """
    scale = np.maximum(np.abs(lam), 1.0)
    real = [i for i in range(lam.size) if abs(lam[i].imag) <= 1e-9 * scale[i]]
    cplx = [i for i in range(lam.size) if i not in real]
    pairs = _conjugate_pairs(cplx, lam)
    if not real:
        return pairs, "conjugate"
    real.sort(key=lambda i: lam[i].real)
    rest: list[int] = []
    k = 0
    while k < len(real):
        i = real[k]
        if k + 1 < len(real):
            j = real[k + 1]
            if abs(lam[i] - lam[j]) <= DOUBLE_ROOT_RTOL * max(abs(lam[i]), abs(lam[j]), zero_tol):
                pairs.append((i, j))
                k += 2
                continue
        rest.append(i)
        k += 1
    if not rest:
        return pairs, "conjugate"
    owners = _continuation_owners(Mr, Kr, Cr, lam)
    left = list(rest)
    method = "continuation"
    if owners is not None:
        by_owner: dict[int, list[int]] = {}
        for i in rest:
            by_owner.setdefault(int(owners[i]), []).append(i)
        left = []
        for idx in by_owner.values():
            while len(idx) >= 2:
                pairs.append((idx.pop(), idx.pop()))
            left += idx
    if left:
        method = "sorted" if owners is None or len(left) == len(rest) else "continuation+sorted"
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


# --------------------------------------------------------------------------- studies
@dataclass
class ModalStudy:
    """Modes followed across the values of a parameter (Saldarriaga et al. §6, Fig. 7).

    Attributes
    ----------
    label : str
        What was varied, e.g. ``"C_C(3,5)"``.
    values : ndarray, shape (n_values,)
        The parameter values, in the units of the varied element.
    analyses : list of ModalAnalysis
        One per value, with its modes re-ordered so that ``modes[i]`` is the
        same physical mode at every value (mode i is numbered by its position
        at the first value).
    zeta, omega_n : ndarray, shape (n_modes, n_values)
        ζ_i(v) and ω_n,i(v) (rad/s) per mode per value; NaN for zero modes.
    kinds : list of list of str
        ``kinds[i][k]``: kind of mode i at value k.
    stable : ndarray of bool, shape (n_values,)
        No eigenvalue in the open right half plane.
    positive_definite : ndarray of bool, shape (n_values,)
        The varied matrix satisfies yᵀXy > 0 for all y ≠ 0 (its symmetric part is
        positive definite), the condition of Saldarriaga et al. §6.
    flags : list of str
        Values where a mode crosses into the right half plane or the matrix
        loses positive definiteness (and where they come back).
    """

    label: str
    values: np.ndarray
    analyses: list[ModalAnalysis]
    zeta: np.ndarray
    omega_n: np.ndarray
    kinds: list[list[str]]
    stable: np.ndarray
    positive_definite: np.ndarray
    flags: list[str] = field(default_factory=list)

    @property
    def n_modes(self) -> int:
        return self.zeta.shape[0]


def _mode_cost(a: Mode, b: Mode) -> float:
    """Dissimilarity of two modes: relative distance of eigenvalue pairs plus 1 - MAC of the shapes."""
    if (a.kind == "zero") != (b.kind == "zero"):
        return 1e6
    la, lb = a.eigenvalues, b.eigenvalues
    d = min(abs(la[0] - lb[0]) + abs(la[1] - lb[1]), abs(la[0] - lb[1]) + abs(la[1] - lb[0]))
    size = np.sum(np.abs(la)) + np.sum(np.abs(lb))
    rel = d / size if size > 0 else 0.0
    xa, xb = a.shape, b.shape
    mac = abs(np.vdot(xa, xb)) ** 2 / max(np.vdot(xa, xa).real * np.vdot(xb, xb).real, 1e-300)
    return float(rel + (1.0 - mac))


def track_modes(analyses: Sequence[ModalAnalysis]) -> list[ModalAnalysis]:
    """Re-order the modes of each analysis so that mode i stays the same mode across a sweep.

    Neighbouring analyses are matched by a Hungarian assignment on the
    relative distance of their eigenvalue pairs plus (1 - MAC) of their shapes;
    the order of the first analysis is kept.
    """
    out: list[ModalAnalysis] = []
    for k, an in enumerate(analyses):
        if k == 0:
            out.append(an)
            continue
        ref = out[-1].modes
        if len(an.modes) != len(ref):
            raise DimensionError(
                f"track_modes: analysis {k + 1} has {len(an.modes)} modes, the previous one {len(ref)}"
            )
        cost = np.array([[_mode_cost(a, b) for b in an.modes] for a in ref])
        ri, ci = linear_sum_assignment(cost)
        modes = [an.modes[j] for j in ci[np.argsort(ri)]]
        out.append(ModalAnalysis(modes=modes, A=an.A, null_space=an.null_space, pairing=an.pairing))
    return out


def _crossings(label: str, values: np.ndarray, ok: np.ndarray, bad: str, good: str) -> list[str]:
    flags = []
    if not ok[0]:
        flags.append(f"{label} = {values[0]:.6g}: {bad}")
    for k in range(1, values.size):
        if ok[k - 1] and not ok[k]:
            flags.append(f"{label} between {values[k - 1]:.6g} and {values[k]:.6g}: {bad}")
        elif ok[k] and not ok[k - 1]:
            flags.append(f"{label} between {values[k - 1]:.6g} and {values[k]:.6g}: {good}")
    return flags


def study_modes(values, system: Callable[[float], tuple], *, label: str = "parameter",
                positive_definite: Callable[[float], bool] | None = None,
                zero_tol: float | None = None) -> ModalStudy:
    """Follow each mode of ``system(v) = (M, K, C)`` across ``values``.

    Parameters
    ----------
    values : array_like, shape (n_values,)
        Parameter values, in order (neighbours are matched to each other).
    system : callable
        ``v ↦ (M, K, C)``, each shape (n, n).
    label : str
        Name of the parameter in flags and plots.
    positive_definite : callable, optional
        ``v ↦ bool``: does the varied matrix stay positive definite; default: always True.
    zero_tol : float, optional
        Passed to `modal_analysis`.

    Returns
    -------
    ModalStudy
    """
    values = as_vector("values", values)
    if values.size < 1:
        raise DimensionError("values: expected at least one parameter value")
    analyses = track_modes([modal_analysis(*system(float(v)), zero_tol=zero_tol) for v in values])
    zeta = np.array([[an.modes[i].zeta for an in analyses] for i in range(len(analyses[0].modes))])
    omega = np.array([[an.modes[i].omega_n for an in analyses] for i in range(len(analyses[0].modes))])
    kinds = [[an.modes[i].kind for an in analyses] for i in range(len(analyses[0].modes))]
    stable = np.array([an.stable for an in analyses])
    pd = np.array([True if positive_definite is None else bool(positive_definite(float(v))) for v in values])
    flags = _crossings(label, values, stable, "a mode crosses into the right half plane",
                       "every mode is back in the left half plane")
    for i in range(zeta.shape[0]):
        unstable = np.array([an.modes[i].unstable for an in analyses])
        flags += _crossings(label, values, ~unstable, f"mode {i + 1} crosses into the right half plane",
                            f"mode {i + 1} returns to the left half plane")
    flags += _crossings(label, values, pd, "loses positive definiteness (yᵀXy > 0 fails for some y)",
                        "is positive definite again")
    return ModalStudy(label=label, values=values, analyses=analyses, zeta=zeta, omega_n=omega,
                      kinds=kinds, stable=stable, positive_definite=pd, flags=flags)


def _sym_pd(X: np.ndarray) -> bool:
    return bool(np.linalg.eigvalsh(0.5 * (X + X.T))[0] > 0.0)


def cartesian_element_study(M, J, K_C, C_C, elements: Sequence[tuple[int, int]], values, *,
                            matrix: str = "C_C", Jdot=None, K_G=None,
                            zero_tol: float | None = None) -> ModalStudy:
    """Parameter study of elements of C_C (or K_C): ζ_i(v), ω_n,i(v) of the joint-space closed loop.

    For each value v, every element in ``elements`` of the chosen Cartesian
    matrix is set to v, the pair is mapped to joint space with eqs. (18)–(19)
    (K_q = JᵀK_C J + K_G + K_B, C_q = JᵀC_C J, K_B = JᵀC_C J̇ when ``Jdot`` is
    given, so K_B follows C_C) and the modes of (M, K_q, C_q) are followed
    across the values.  This is the study of Saldarriaga et al. Fig. 7.

    Parameters
    ----------
    M : array_like, shape (n, n)
        Joint inertia at the pose, kg·m².
    J : array_like, shape (m, n)
        Jacobian at the pose (rows v_x, v_y, v_z, ω_x, ω_y, ω_z for m = 6).
    K_C, C_C : array_like, shape (m, m)
        Cartesian stiffness (N/m, N·m/rad) and damping (N·s/m, N·m·s/rad).
    elements : sequence of (row, col)
        0-based indices of the varied elements; all take the same value.
    values : array_like, shape (n_values,)
    matrix : {"C_C", "K_C"}
    Jdot : array_like, shape (m, n), optional
        J̇ at the pose and joint velocity, for K_B.
    K_G : array_like, shape (n, n), optional
        Geometric stiffness from an external wrench, eq. (17) (independent of K_C, C_C).

    Returns
    -------
    ModalStudy
        ``positive_definite`` refers to the varied Cartesian matrix.
    """
    if matrix not in ("C_C", "K_C"):
        raise InputError(f"matrix must be 'C_C' or 'K_C', got {matrix!r}")
    M = check_spd("M", M)
    n = M.shape[0]
    J = as_matrix("J", J, (None, n))
    m = J.shape[0]
    K_C = as_matrix("K_C", K_C, (m, m))
    C_C = as_matrix("C_C", C_C, (m, m))
    elements = [tuple(int(x) for x in e) for e in elements]
    if not elements:
        raise DimensionError("elements: expected at least one (row, col) element")
    for e in elements:
        if len(e) != 2 or not all(0 <= x < m for x in e):
            raise DimensionError(f"elements: {e} is not an element of the {m}×{m} matrix {matrix}")

    def with_value(v):
        X = (C_C if matrix == "C_C" else K_C).copy()
        for i, j in elements:
            X[i, j] = v
        return X

    def system(v):
        X = with_value(v)
        KC, CC = (K_C, X) if matrix == "C_C" else (X, C_C)
        imp = cartesian_to_joint(J, KC, CC, Jdot=Jdot, K_G=K_G)
        return M, imp.K_q, imp.C_q

    label = f"{matrix}(" + "; ".join(f"{i + 1},{j + 1}" for i, j in elements) + ")"
    return study_modes(values, system, label=label, positive_definite=lambda v: _sym_pd(with_value(v)),
                       zero_tol=zero_tol)
