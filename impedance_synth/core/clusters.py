"""Clusters of eigenvalues: which roots rounding cannot tell apart, and how to compare them.

A result stores the modes of a first-order matrix A = [[0, I], [-M⁻¹K, -M⁻¹C]]
(Saldarriaga et al. eq. (23)) as pairs of roots with ζ and ω_n.  ``verify`` recomputes A
from the stored spec; the two A differ by rounding (another machine, BLAS or thread count,
inputs moved by the last bit), and so do their eigenvalues, by an amount the perturbation
theory of eigenvalues bounds.  A simple, well separated eigenvalue moves little and is
compared one to one.  Equal or nearly equal eigenvalues are not: their order, and which of
them pair into one mode, is decided by rounding, and each of them alone moves far more than
their mean.  They are compared as a *cluster* here.

Perturbation bounds used
------------------------
Let Ã = D⁻¹AD be A balanced (`balance`: D diagonal, powers of two, so the eigenvalues are
those of A exactly) and E the difference of the two Ã.

* **Pseudospectra.**  Every eigenvalue z of Ã + E lies in the ε-pseudospectrum of Ã,
  σ_min(zI - Ã) ≤ ε = ‖E‖₂ (Trefethen & Embree, *Spectra and Pseudospectra*, 2005, §2).
  This contains Bauer–Fike's discs |z - λ_i| ≤ κ(X) ε, and near a simple eigenvalue the
  disc of radius κ_i ε with κ_i = ‖y_i‖‖x_i‖ / |y_iᴴx_i| (left and right eigenvectors);
  near a defective eigenvalue with Jordan blocks of size p it has radius ∼ ε^{1/p}, and
  Elsner's theorem (|z - λ| ≤ (‖A‖ + ‖A + E‖)^{1-1/n} ‖E‖^{1/n}, Stewart & Sun, *Matrix
  Perturbation Theory*, 1990, Thm IV.1.3) is its worst case.  `pseudospectral_distance`
  is the test of a single stored root; it needs neither the Jordan structure nor a
  pairing.
* **The cluster as a whole** (Kato, *Perturbation Theory for Linear Operators*, II §1–2;
  Stewart & Sun, ch. V).  With the Schur form Ã = Q [[T₁₁, T₁₂], [0, T₂₂]] Qᴴ whose T₁₁
  holds the cluster S (m roots) and R solving T₁₁R - RT₂₂ = T₁₂, the spectral projector of
  S has norm κ_S = √(1 + ‖R‖²), and to first order the perturbed cluster is the spectrum of
  T₁₁ + F with ‖F‖ ≤ (1 + 2‖R‖)‖E‖ ≤ 3κ_S ‖E‖.  The coefficients of the cluster's
  characteristic polynomial P_S(λ) = Π_{λ_i ∈ S}(λ - λ_i) are sums of principal minors of
  T₁₁, and a j×j minor changes by at most j‖F‖(‖T₁₁‖ + ‖F‖)^{j-1} (Ipsen & Rehman, SIAM
  J. Matrix Anal. Appl. 30 (2008), Cor. 2.11).  With the roots scaled by ρ = max |λ_S|,
  c_j = e_j / ρ^j, δ = 3κ_S ‖E‖ / ρ and ν = ‖T₁₁‖ / ρ:

      |Δc_j| ≤ τ_j = C(m, j) · j · δ · (ν + δ)^{j-1}                               (1)

  These coefficients are the cluster's invariants: c₁ its sum, c_m its product; a set of
  modes (ζ_i, ω_n,i) is a valid pairing of the cluster's roots exactly when
  Π_i (λ² + 2ζ_iω_n,iλ + ω_n,i²) = P_S(λ), whatever the split.  (1) is why a cluster's
  mean is as well conditioned as κ_S, while each root alone is only known to ∼ δ^{1/p}.

What ‖E‖ is: the stored A (rebuilt from the stored matrices) against the recomputed one,
measured, plus `COMPUTE_RTOL` · ‖Ã‖ for forming A and for the eigenvalue solver; the
stored modes are then the eigenvalues of a matrix within that distance of the recomputed
A, and (1) and the pseudospectrum hold with `PERTURBATION_SAFETY` to spare for the neglected
second-order terms.

Which roots form a cluster (`clusters`): modes whose roots, or whose ω_n (the order in which
modes are listed), are within `CLUSTER_GAP_RTOL` of each other; a mode whose two roots are
that close (critically damped: a double root) is a cluster on its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import matrix_balance, schur, solve_sylvester
from scipy.optimize import linear_sum_assignment

__all__ = ["CLUSTER_GAP_RTOL", "COMPUTE_RTOL", "PERTURBATION_SAFETY", "mode_roots", "clusters", "balance",
           "Spectrum", "ClusterCheck", "check_cluster", "coefficients", "coefficient_tolerance"]

#: Roots (or ω_n) closer than this, relative to the larger, belong to one cluster.  It must exceed
#: the largest movement of a computed root under rounding, which near a defective double root
#: (a critically damped mode) is √(κ ε_A) relative: ≈ 1e-5 for A by central differences
#: (ε_A ≈ 1e-10, `methods.damping.model.FD_STEP`), ≈ 1e-7 for A formed from matrices; 1e-3 leaves
#: two decades.  Clustering more modes than needed only trades a mode-by-mode comparison for the
#: comparison of their invariants (1), which is as strict for any edit.
CLUSTER_GAP_RTOL = 1e-3

#: Backward error, relative to ‖Ã‖₂, of forming A and of computing its eigenvalues: the solves
#: M⁻¹K, M⁻¹C cost κ(M)·u (≤ 1e3 · 1.1e-16 for the arms here), the eigenvalue solver about
#: 2n·u (Golub & Van Loan, *Matrix Computations*, §7.5.6), the reduction of the zero modes
#: as much; 1e-12 bounds their sum with a factor ≈ 5 to spare.
COMPUTE_RTOL = 1e-12

#: Factor on the first-order bounds (1) and on ‖E‖ in the pseudospectral test: the bounds drop
#: O(‖E‖²) terms and estimate norms; an edit of 10 % of a value is still ≥ 1e4 times larger.
PERTURBATION_SAFETY = 10.0

_U = np.finfo(float).eps


def mode_roots(zeta, omega) -> np.ndarray | None:
    """The roots ω(-ζ ± √(ζ² - 1)) of λ² + 2ζωλ + ω², shape (2,), complex (None if ζ is unknown).

    ω = 0 (a zero mode) gives (0, 0).
    """
    if omega is None or not math.isfinite(float(omega)):
        return None
    omega = float(omega)
    if omega == 0.0:
        return np.zeros(2, dtype=complex)
    if zeta is None or not math.isfinite(float(zeta)):
        return None
    z = float(zeta)
    d = np.sqrt(complex(z * z - 1.0))
    return np.array([omega * (-z + d), omega * (-z - d)], dtype=complex)


def clusters(roots: list[np.ndarray | None], omega: list[float] | None = None,
             gap_rtol: float = CLUSTER_GAP_RTOL) -> list[list[int]]:
    """Items (modes) joined where roots or ω_n of two of them are within ``gap_rtol`` (relative).

    Parameters
    ----------
    roots : list of ndarray or None
        Each mode's roots (None: not known; such a mode joins by ω_n only).
    omega : list of float, optional
        Each mode's ω_n, rad/s; modes listed by ω_n swap places where these are close.
    gap_rtol : float

    Returns
    -------
    list of list of int
        The clusters with more than one mode, and the single modes whose own two roots are
        within ``gap_rtol`` of each other (a double root), each sorted; other modes are in none.
    """
    n = len(roots)
    rep = list(range(n))

    def find(i):
        while rep[i] != i:
            rep[i] = rep[rep[i]]
            i = rep[i]
        return i

    def close(a, b):
        return abs(a - b) <= gap_rtol * max(abs(a), abs(b))

    for i in range(n):
        for j in range(i + 1, n):
            near = omega is not None and close(omega[i], omega[j]) and max(omega[i], omega[j]) > 0
            if not near and roots[i] is not None and roots[j] is not None:
                near = any(close(a, b) for a in roots[i] for b in roots[j])
            if near:
                a, b = find(i), find(j)
                rep[max(a, b)] = min(a, b)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    out = []
    for g in groups.values():
        r = roots[g[0]]
        if len(g) > 1 or (r is not None and close(r[0], r[1]) and abs(r[0]) > 0):
            out.append(sorted(g))
    return out


def balance(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ã = D⁻¹AD with D diagonal (powers of two: the eigenvalues are exactly A's), and diag(D).

    A = [[0, I], [-M⁻¹K, -M⁻¹C]] has blocks of the sizes 1, ω² and ω; balancing (Parlett &
    Reinsch; LAPACK ``gebal``) makes its rows and columns of comparable norm, so that a
    norm of E measures what moves the eigenvalues.
    """
    A = np.asarray(A, dtype=float)
    B, (scale, _) = matrix_balance(A, permute=False, separate=True)
    return B, scale


@dataclass
class Spectrum:
    """A (balanced) and its eigenvalues, for the checks of clusters of it.

    Attributes
    ----------
    A : ndarray, shape (N, N)
        The balanced matrix Ã (`balance`) the recomputed modes are the eigenvalues of.
    eta : float
        The bound on ‖E‖₂ the checks use (see the module notes).
    eigenvalues : ndarray, shape (N,), complex
    """

    A: np.ndarray
    eta: float
    eigenvalues: np.ndarray

    @classmethod
    def of(cls, A_recomputed: np.ndarray, A_stored: np.ndarray | None = None) -> "Spectrum":
        """The recomputed A balanced, with ‖E‖ from the stored A (None: not known, see below).

        η = `PERTURBATION_SAFETY` · (‖D⁻¹(A_s - A_r)D‖₂ + `COMPUTE_RTOL` · ‖Ã_r‖₂).  Without a
        usable stored A (missing, of another shape or not finite) ‖E‖ is taken as
        ``RTOL`` · ‖Ã_r‖_F, the relative allowance verify gives every stored number.
        """
        from impedance_synth.core.documents import RTOL

        Ar, d = balance(A_recomputed)
        norm = float(np.linalg.norm(Ar, 2))
        diff = None
        if A_stored is not None:
            As = np.asarray(A_stored, dtype=float)
            if As.shape == Ar.shape and np.all(np.isfinite(As)):
                diff = float(np.linalg.norm((As / d[:, None]) * d[None, :] - Ar, 2))
        if diff is None:
            diff = RTOL * float(np.linalg.norm(Ar, "fro"))
        eta = PERTURBATION_SAFETY * (diff + COMPUTE_RTOL * norm)
        return cls(Ar, eta, np.linalg.eigvals(Ar))


def pseudospectral_distance(A: np.ndarray, z: complex) -> float:
    """σ_min(zI - A): the smallest ‖E‖₂ for which z is an eigenvalue of A + E."""
    return float(np.linalg.svd(z * np.eye(A.shape[0]) - A, compute_uv=False)[-1])


def _select(lam: np.ndarray, roots: np.ndarray) -> np.ndarray:
    """Indices of the eigenvalues ``lam`` nearest to ``roots``, one each (Hungarian)."""
    cost = np.abs(roots[:, None] - lam[None, :])
    _, c = linear_sum_assignment(cost)
    return np.sort(c)


def cluster_condition(A: np.ndarray, lam: np.ndarray, selected: np.ndarray) -> tuple[float, float]:
    """κ_S = ‖P_S‖₂ of the eigenvalues ``lam[selected]`` of A, and ‖T₁₁‖₂ (see the module notes).

    The Schur form is reordered (complex Schur form, LAPACK ``trsen`` through scipy) to put
    the eigenvalues nearest to the selected ones first; R solves T₁₁R - RT₂₂ = T₁₂.  Where the
    reordering does not return the cluster (its eigenvalues are not told apart from the others),
    κ_S = ‖X_S‖‖Y_S‖ from the eigenvectors is used.
    """
    k = selected.size
    N = A.shape[0]
    mine = np.zeros(N, dtype=bool)
    mine[selected] = True
    if k == N:
        return 1.0, float(np.linalg.norm(A, 2))

    def pick(x):
        return bool(mine[int(np.argmin(np.abs(lam - x)))])

    T, _, sdim = schur(A.astype(complex), output="complex", sort=pick)
    if sdim == k:
        T11, T12, T22 = T[:k, :k], T[:k, k:], T[k:, k:]
        R = solve_sylvester(T11, -T22, T12)
        if np.all(np.isfinite(R)):
            return float(math.sqrt(1.0 + np.linalg.norm(R, 2) ** 2)), float(np.linalg.norm(T11, 2))
    w, X = np.linalg.eig(A)
    sel = _select(w, lam[selected])
    Y = np.linalg.inv(X)
    P = X[:, sel] @ Y[sel, :]
    return max(1.0, float(np.linalg.norm(P, 2))), float(np.max(np.abs(lam[selected])))


def coefficients(roots: np.ndarray, rho: float) -> np.ndarray:
    """c_j = e_j / ρ^j, j = 1..m: the coefficients of Π(λ/ρ - λ_i/ρ) after the leading 1."""
    return np.poly(np.asarray(roots, dtype=complex) / rho)[1:]


def coefficient_tolerance(m: int, delta: float, nu: float) -> np.ndarray:
    """τ_j of (1), j = 1..m, plus the rounding of forming the coefficients (4·m·u·C(m, j)·ν^j)."""
    j = np.arange(1, m + 1)
    binom = np.array([math.comb(m, int(i)) for i in j], dtype=float)
    return binom * (j * delta * (nu + delta) ** (j - 1) + 4 * m * _U * np.maximum(nu, 1.0) ** j)


@dataclass
class ClusterCheck:
    """The outcome of `check_cluster`: each number is the worst error over its tolerance (≤ 1 holds).

    Attributes
    ----------
    invariants : float
        max_j |Δc_j| / τ_j over the stored root sets: the cluster's sum, product and the
        other coefficients of its characteristic polynomial (1).
    pseudospectrum : float
        max over the stored roots of σ_min(zI - Ã) / η.
    match : float
        The largest distance of the best one-to-one match of stored to recomputed roots, 1/s
        (reported, not a criterion: the two above bound it).
    kappa : float
        κ_S, the norm of the cluster's spectral projector.
    """

    invariants: float
    pseudospectrum: float
    match: float
    kappa: float

    @property
    def holds(self) -> bool:
        return self.invariants <= 1.0 and self.pseudospectrum <= 1.0


def check_cluster(spectrum: Spectrum, recomputed: np.ndarray, stored: list[np.ndarray]) -> ClusterCheck:
    """Stored roots of a cluster against the recomputed ones, by invariants and by pseudospectrum.

    Parameters
    ----------
    spectrum : Spectrum
        The recomputed A (balanced) and η.
    recomputed : ndarray, shape (m,), complex
        The cluster's recomputed roots (or roots from the recomputed ζ, ω_n: only used to pick
        the eigenvalues of Ã that make up the cluster).
    stored : list of ndarray, each shape (m,), complex
        The stored roots, each set on its own (from the stored eigenvalues, and from the stored
        ζ, ω_n); all must pass.

    Returns
    -------
    ClusterCheck
    """
    A, lam, eta = spectrum.A, spectrum.eigenvalues, spectrum.eta
    recomputed = np.asarray(recomputed, dtype=complex)
    selected = _select(lam, recomputed)
    roots = lam[selected]
    m = roots.size
    rho = max(float(np.max(np.abs(roots))), 1e-300)
    kappa, t11 = cluster_condition(A, lam, selected)
    delta = 3.0 * kappa * eta / rho
    tau = coefficient_tolerance(m, delta, t11 / rho)
    c_rec = coefficients(roots, rho)
    inv = pseudo = match = 0.0
    for z in stored:
        z = np.asarray(z, dtype=complex)
        if z.size != m or not np.all(np.isfinite(z)):
            return ClusterCheck(math.inf, math.inf, math.inf, kappa)
        inv = max(inv, float(np.max(np.abs(coefficients(z, rho) - c_rec) / tau)))
        pseudo = max(pseudo, max(pseudospectral_distance(A, complex(x)) for x in z) / eta)
        cost = np.abs(z[:, None] - roots[None, :])
        r, c = linear_sum_assignment(cost)
        match = max(match, float(np.max(cost[r, c])))
    return ClusterCheck(inv, pseudo, match, kappa)
