"""Positive realness of a square transfer matrix: one frequency-domain test and one KYP LMI.

The single implementation of passivity by the positive-real lemma.  Both users build a
state-space model of their port and call it: the flexible-joint admittance ``τ_e → q̇``
(:mod:`impedance_synth.analysis.admittance`, Donaire et al.) and the co-located port
``F_d → ż_d`` of an H∞ design (:func:`impedance_synth.analysis.certificates.is_positive_real`,
Larby & Forni Theorem 1).

* :func:`positive_real` — is Y positive real?  Two independent verdicts on the same minimal
  realization: a frequency-domain test (:func:`frequency_test`) and a KYP LMI in cvxpy
  (:func:`kyp_test`).  Both handle poles at s = 0, other poles and zeros on the imaginary axis
  (lossless parts), and poles in the right half-plane.
* :func:`kyp_residual` — the numpy re-check of a storage matrix P against the KYP LMI, for the
  P a solver returned or one known in closed form (a physical storage function);
  :func:`kyp_residual_many` for a stack of them.
* :func:`frequency_grid`, :func:`frequency_verdict` — the two halves of :func:`frequency_test`
  around its frequency responses, for callers that evaluate many systems at once;
  :func:`frequency_verdicts_screened` — the verdicts of many systems with most frequencies
  screened by a modal evaluation and the deciding ones evaluated as :func:`frequency_test` does.

Screened verdicts (many systems)
--------------------------------
On the ~450 frequencies of a grid the LU solves of ``(jωI − A_S) X = B_S`` are most of the cost of
:func:`frequency_test`.  :func:`frequency_verdicts_screened` evaluates every frequency from the
eigendecomposition of ``A_S`` instead (``A_S`` is balanced, so its eigenvectors are well
conditioned; :func:`~impedance_synth.analysis.realization.modal_forms` refuses ``κ(V) > 10⁴``) and
then, by LU as :func:`frequency_test` does, every frequency where the smallest eigenvalue
``λ_f(ω)`` of the modal ``½(G + Gᴴ)`` is within ``2e`` of its minimum, ``e = SCREEN_RTOL · max_ω ‖G‖_F``.
If the two evaluations differ by at most e, every other frequency has an LU eigenvalue above
``min λ_f + e``, which an evaluated frequency reaches: the minimum and its frequency are those of
the LU evaluation of the whole grid, number for number.  That premise is checked, not assumed:
at every evaluated frequency and at every :data:`PROBE_STRIDE`-th one, the two responses must
agree to ``e/2`` (Frobenius norm, which bounds the eigenvalue difference); otherwise, and for a
system without a modal form, the whole grid is evaluated by LU.  The peak ``max_ω ‖Y_S(jω)‖₂``
is found the same way: LU at the frequencies where the modal bounds of
:func:`~impedance_synth.analysis.realization.peak_candidates`, widened by e, allow it.  So the
screened verdicts, minima, frequencies and peaks are those of :func:`frequency_verdict` on the
LU responses of the whole grid, digit for digit; only the work differs (on the iiwa 14
problem about 100 of 445 frequencies per pose go to LU).  The modal evaluation only decides
where *not* to look, and each such decision is backed by the checked error bound.

How imaginary-axis poles are handled
------------------------------------
A rational matrix Y is positive real (PR) iff it is analytic in Re s > 0, its poles on the
imaginary axis are simple with Hermitian positive semidefinite residues, and
``Y(jω) + Y(jω)ᴴ ⪰ 0`` at every other ω.  After a minimal realization, the state space is split
(ordered real Schur form and a Sylvester equation) into an imaginary-axis part ``Y_L`` and the
rest ``Y_S``; ``Y = Y_L + Y_S`` and, with Hermitian residues, ``Y_L(jω) + Y_L(jω)ᴴ = 0``, so Y
is PR iff Y_L is (residues) and Y_S is.  The split is
:func:`impedance_synth.analysis.realization.split_realization`.  The pole at s = 0 of Donaire et
al. (31) has the residue ``(M + J_e)⁻¹`` for one DoF: it is negative exactly when the shaped
inertia has made the total mass negative, which is how (31) fails at K_F + K_G < −1.

Y is never strictly PR in these uses (``Y(j∞) = 0``), so a strict LMI has no interior.  Both
verdicts are stated for ``Y_S + δI`` with ``δ = rtol · max_ω ‖Y_S(jω)‖₂`` (or rtol times the
typical ‖Y(jω)‖ near the characteristic frequency when Y_S = 0): "positive real up to δ".  The
imaginary-axis part is tested exactly (residues; equality constraints in the LMI).  The
frequency test samples a logarithmic grid refined at every pole and at every crossing frequency
of the passivity Hamiltonian of ``Y_S + δI`` (the frequencies where ``Y_S + Y_Sᴴ + 2δI`` is
singular), so narrow resonances (K = 10⁶ N/m against D = 1 N·s/m) are not missed.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from impedance_synth.analysis.realization import (PROBE_STRIDE, SCREEN_RTOL, ModalForm, SplitRealization,
                                                  frequency_response_grid, frequency_response_many, max_norm2,
                                                  modal_response, norm2, norms2, peak_candidates, pole_moduli,
                                                  row_col_sums, split_realization)
from impedance_synth.core.claims import Claim, Value

__all__ = [
    "PositiveRealCheck",
    "FrequencyTest",
    "KypTest",
    "frequency_test",
    "frequency_grid",
    "frequency_verdict",
    "frequency_verdicts_screened",
    "kyp_test",
    "kyp_residual",
    "kyp_residual_many",
    "positive_real",
    "round_off_minimum",
]

#: Relative size of the shift δ: both verdicts are for ``Y_S + δI``, ``δ = PR_RTOL · scale``.
PR_RTOL = 1e-7
#: Residues count as Hermitian PSD down to ``−RESIDUE_RTOL · (residue scale)``.
RESIDUE_RTOL = 1e-10
#: Violation of the KYP LMI allowed in the numpy re-check, relative to the LMI's data.
KYP_RTOL = 1e-7
#: Absolute tolerance of the re-check's relative numbers (``max_eig``, ``min_eig_P``) against a
#: recomputation: 1 % of the threshold they are tested against, below which a difference cannot
#: change the verdict (the floor a flexible result's stored ``kyp`` fields are compared with).
KYP_ATOL = 1e-2 * KYP_RTOL
#: Absolute tolerance of a KYP certificate's ``min_eig_P`` (λ_min(P)/‖P‖, dimensionless, at most
#: 1).  The KYP LMI is a feasibility problem: any P of the feasible set is a certificate, and the
#: interior-point solver returns a point that depends on its path, so inputs moved by round-off
#: move it visibly (over 30 copies of donaire_1dof with every number moved by 1e-15 relative,
#: 0.8788–0.8821, 0.4 %).  What the data decide is its sign against −KYP_RTOL, the claim's verdict
#: (compared exactly); the value is held to 0.05, ten times that spread.
KYP_P_ATOL = 0.05
#: cvxpy solvers of the KYP LMI, tried in this order until one returns a usable status.
DEFAULT_SOLVERS = ("CLARABEL", "CVXOPT")


# --------------------------------------------------------------------------------------------
# Frequency-domain test
# --------------------------------------------------------------------------------------------


@dataclass
class FrequencyTest:
    """Outcome of :func:`frequency_test` (quantities in the units of Y unless said).

    Attributes
    ----------
    passive : bool
        No pole in Re s > 0, imaginary-axis poles simple with Hermitian PSD residues, and
        ``λ_min(Y_S(jω) + Y_S(jω)ᴴ) ≥ −2δ`` at every sampled ω.
    rhp_poles : int
        Poles of the minimal realization in Re s > 0.
    axis_poles : ndarray
        Imaginary-axis poles (ω ≥ 0 of each conjugate pair), rad/s.
    residue_min_eig : float
        Smallest eigenvalue of the Hermitian parts of their residues (inf if none).
    simple : bool
        The imaginary-axis poles are simple (no Jordan blocks).
    residues_ok : bool
        Simple, with Hermitian PSD residues (down to ``−RESIDUE_RTOL · scale · ω_c``, ω_c the
        geometric mean of the pole moduli).
    min_eig : float
        ``min_ω λ_min(Y_S(jω) + Y_S(jω)ᴴ) / 2``: the worst real part of the rest of Y.
    omega_at_min : float or None
        Where, rad/s; None where the minimum is round-off, ``|2 min_eig| ≤ δ`` (see
        `round_off_minimum`): a velocity port has ``Y(0) = 0``, and its minimum then sits at
        whichever low frequency the round-off of that machine makes smallest.
    delta : float
        The shift δ (units of Y).
    scale : float
        The scale δ is relative to.
    n_frequencies : int
        Size of the refined grid.
    peak : float
        ``max_ω ‖Y_S(jω)‖₂`` on the refined grid (units of Y; not in :meth:`to_dict`).
    """

    passive: bool
    rhp_poles: int
    axis_poles: np.ndarray
    residue_min_eig: float
    simple: bool
    residues_ok: bool
    min_eig: float
    omega_at_min: float | None
    delta: float
    scale: float
    n_frequencies: int
    peak: float = math.nan

    def to_dict(self) -> dict:
        return {"passive": self.passive, "rhp_poles": self.rhp_poles,
                "axis_poles": [float(w) for w in self.axis_poles], "residue_min_eig": self.residue_min_eig,
                "simple": self.simple, "residues_ok": self.residues_ok, "min_eig": self.min_eig, "omega_at_min": self.omega_at_min,
                "delta": self.delta, "scale": self.scale, "n_frequencies": self.n_frequencies}


def _residues(sp: SplitRealization) -> tuple[np.ndarray, float, bool]:
    """Imaginary-axis poles (ω ≥ 0), smallest Hermitian-part eigenvalue of their residues, simple?"""
    nL = sp.A_L.shape[0]
    if nL == 0:
        return np.zeros(0), math.inf, True
    lam, V = np.linalg.eig(sp.A_L)
    if np.linalg.cond(V) > 1e10:
        return np.abs(lam.imag), -math.inf, False
    W = np.linalg.inv(V)
    lam_scale = max(float(np.max(np.abs(lam))), 1.0)
    tol = 1e-7 * lam_scale
    done = np.zeros(nL, bool)
    omegas, worst = [], math.inf
    res_scale = 0.0
    groups = []
    for i in range(nL):
        if done[i]:
            continue
        idx = np.where(np.abs(lam - lam[i]) <= tol)[0]
        done[idx] = True
        R = sp.C_L @ V[:, idx] @ W[idx, :] @ sp.B_L
        groups.append((lam[i], R))
        res_scale = max(res_scale, norm2(R))
    for li, R in groups:
        if li.imag < -tol:
            continue  # the conjugate's residue is the conjugate
        omegas.append(abs(li.imag))
        Hm = 0.5 * (R + R.conj().T)
        asym = norm2(R - R.conj().T)
        e = float(np.linalg.eigvalsh(Hm)[0])
        if asym > 1e-6 * max(res_scale, 1e-300):
            e = min(e, -asym)  # a non-Hermitian residue is not PR
        worst = min(worst, e)
    return np.array(sorted(omegas)), worst, True


def _hamiltonian_frequencies(A, B, C, D, delta) -> np.ndarray:
    """Frequencies where ``Y_S + Y_Sᴴ + 2δI`` may be singular: imaginary eigenvalues of its Hamiltonian."""
    nx, m = A.shape[0], B.shape[1]
    if nx == 0:
        return np.zeros(0)
    R = D + D.T + 2.0 * delta * np.eye(m)
    try:
        Ri = np.linalg.inv(R)
    except np.linalg.LinAlgError:
        return np.zeros(0)
    H = np.block([[A - B @ Ri @ C, -B @ Ri @ B.T], [C.T @ Ri @ C, -A.T + C.T @ Ri @ B.T]])
    ev = np.linalg.eigvals(H)
    close = np.abs(ev.real) <= 1e-6 * np.abs(ev) + 1e-9 * np.linalg.norm(H, 1)
    return np.unique(np.abs(ev[close].imag))


def frequency_grid(sp: SplitRealization, *, omega=None, n_omega: int = 400, rtol: float = PR_RTOL) -> np.ndarray:
    """The refined grid of :func:`frequency_test` for a split realization, rad/s (sorted, ≥ 0).

    A logarithmic base grid of ``n_omega`` points from 1e-3 × the slowest to 1e3 × the fastest
    pole modulus, points around every pole of the rest ``Y_S``, the crossing frequencies of the
    passivity Hamiltonian of ``Y_S + δI`` and the midpoints between them, and ``omega``.
    """
    delta = rtol * sp.delta_unit
    A, B, C, D = sp.A_S, sp.B_S, sp.C_S, sp.D
    mags = pole_moduli(sp.poles)
    lo = 1e-3 * (float(mags.min()) if mags.size else 1.0)
    hi = 1e3 * (float(mags.max()) if mags.size else 1.0)
    grid = [np.logspace(np.log10(lo), np.log10(hi), int(n_omega))]
    if A.shape[0]:
        ls = np.linalg.eigvals(A)
        for l in ls:
            w0, bw = abs(l.imag), max(abs(l.real), 1e-12 * max(abs(l), 1.0))
            grid.append(np.clip(w0 + bw * np.array([-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0]), 0.0, None))
            grid.append([abs(l)])
        cross = _hamiltonian_frequencies(A, B, C, D, delta)
        if cross.size:
            pts = np.sort(np.concatenate([cross, [0.0, hi]]))
            grid.append(cross)
            grid.append(0.5 * (pts[:-1] + pts[1:]))
    if omega is not None:
        grid.append(np.asarray(omega, dtype=float).ravel())
    w_all = np.unique(np.concatenate([np.asarray(g, dtype=float).ravel() for g in grid]))
    return w_all[np.isfinite(w_all) & (w_all >= 0)]


def frequency_verdict(sp: SplitRealization, w_all: np.ndarray, G: np.ndarray | None,
                      *, rtol: float = PR_RTOL) -> FrequencyTest:
    """:func:`frequency_test` from its grid and the response of the rest on it.

    Parameters
    ----------
    sp : SplitRealization
    w_all : ndarray, shape (W,)
        :func:`frequency_grid` of ``sp``, rad/s.
    G : ndarray, shape (W, m, m), or None
        ``Y_S(jω) + D`` on ``w_all`` in the scaled units of ``sp``; None when ``jωI − A_S`` is
        singular at a grid point (a right-half-plane pole of the rest exactly on it).
    rtol : float
        As for :func:`frequency_test`.
    """
    if G is None:
        G = np.full((w_all.size,) + sp.D.shape, np.nan, complex)
    peak = max_norm2(G) if w_all.size else 0.0
    fmin, wmin = math.inf, math.nan
    if sp.rhp == 0 and w_all.size:
        lam_min = _lambda_min(G)
        i_min = int(np.argmin(lam_min))
        fmin, wmin = float(lam_min[i_min]), float(w_all[i_min])
    return _outcome(sp, w_all, fmin, wmin, peak, rtol)


def _lambda_min(G: np.ndarray) -> np.ndarray:
    """``λ_min(½(G + Gᴴ))`` of a stack, shape (W,)."""
    return np.linalg.eigvalsh(0.5 * (G + np.conj(np.swapaxes(G, 1, 2))))[:, 0]


def _lambda_min_screened(G: np.ndarray, e: float, n_seed: int = 8) -> np.ndarray:
    """:func:`_lambda_min` where it can be within ``2e`` of the minimum, +inf elsewhere.

    ``u``, the smallest ``λ_min`` at the ``n_seed`` frequencies of smallest diagonal entry, bounds
    the minimum from above.  A frequency where the diagonally scaled ``H − (u + 2e)I``
    (``H = ½(G + Gᴴ)``, scaled by ``diag(H − (u + 2e)I)^(−1/2)``, a congruence) is strictly
    diagonally dominant with a positive diagonal has ``λ_min(H) > u + 2e`` (Gershgorin's theorem)
    and is not computed.
    """
    H = 0.5 * (G + np.conj(np.swapaxes(G, 1, 2)))
    d = np.real(np.diagonal(H, axis1=1, axis2=2))
    seed = np.argsort(np.min(d, axis=1))[:n_seed]
    lam = np.full(G.shape[0], np.inf)
    lam[seed] = np.linalg.eigvalsh(H[seed])[:, 0]
    t = float(np.min(lam[seed])) + 2.0 * e
    dt = d - t
    pos = np.all(dt > 0.0, axis=1)
    r = np.where(dt > 0.0, 1.0 / np.sqrt(np.where(dt > 0.0, dt, 1.0)), 0.0)
    S = np.abs(H) * r[:, :, None] * r[:, None, :]
    off = row_col_sums(S)[1] - np.abs(d) * r * r
    rest = ~(pos & np.all(off < 1.0 - 1e-9, axis=1))
    rest[seed] = False
    lam[rest] = np.linalg.eigvalsh(H[rest])[:, 0]
    return lam


def round_off_minimum(fmin: float, delta: float) -> bool:
    """Whether a grid minimum ``fmin`` of ``½λ_min(Y + Yᴴ)`` is round-off: ``|2 fmin| ≤ δ``.

    Such a minimum says "zero, to round-off": it cannot change the verdict (taken against
    ``−δ``), its digits differ from machine to machine, and so does the frequency where it is
    smallest, so :class:`FrequencyTest` gives no frequency for it.  (Units: those of ``fmin``
    and δ, scaled or not alike.)
    """
    return bool(math.isfinite(fmin) and 2.0 * abs(fmin) <= delta)


def _outcome(sp: SplitRealization, w_all, fmin: float, wmin: float | None, peak: float, rtol: float) -> FrequencyTest:
    """The FrequencyTest of ``sp`` from the minimum of ``½λ_min`` on its grid and the peak (scaled units)."""
    delta = rtol * sp.delta_unit  # in the scaled units of sp
    omegas, res_min, simple = _residues(sp)
    if sp.rhp:
        fmin = -math.inf
    # residues are in units of (Y / scale)·rad/s: compare with the characteristic frequency
    res_ok = bool(simple and (omegas.size == 0 or res_min >= -RESIDUE_RTOL * sp.wc))
    passive = sp.rhp == 0 and res_ok and fmin >= -delta
    if round_off_minimum(fmin, delta):
        wmin = None
    return FrequencyTest(
        passive=bool(passive), rhp_poles=sp.rhp, axis_poles=omegas, residue_min_eig=float(res_min) * sp.scale,
        simple=simple, residues_ok=res_ok, min_eig=float(fmin) * sp.scale, omega_at_min=wmin, delta=delta * sp.scale, scale=sp.scale,
        n_frequencies=int(w_all.size), peak=peak * sp.scale,
    )


def frequency_verdicts_screened(sps, grids, modal, *, rtol: float = PR_RTOL, respond=frequency_response_many,
                                stride: int | None = None) -> list[FrequencyTest]:
    """:func:`frequency_verdict` of many systems, most frequencies screened by a modal evaluation.

    The same verdict, minimum, frequency of the minimum and peak as ``frequency_verdict(sp, w, G)``
    with G evaluated by LU on the whole grid, number for number; see "Screened verdicts" in
    the module notes for the argument and its checks.

    Parameters
    ----------
    sps : sequence of SplitRealization
    grids : sequence of ndarray, shape (W_i,)
        :func:`frequency_grid` of each, rad/s.
    modal : sequence of ModalForm or None
        :func:`~impedance_synth.analysis.realization.modal_forms` of each ``sp.A_S``; None: the
        whole grid by LU.
    rtol : float
        As for :func:`frequency_test`.
    respond : callable
        ``respond(systems, omegas) -> list of ndarray or None``, the LU evaluation
        (:func:`~impedance_synth.analysis.realization.frequency_response_many`).
    stride : int, optional
        Probe stride (default :data:`PROBE_STRIDE`).

    Returns
    -------
    list of FrequencyTest
    """
    stride = PROBE_STRIDE if stride is None else int(stride)
    n = len(sps)
    out: list[FrequencyTest | None] = [None] * n
    full: list[int] = []  # evaluated by LU on the whole grid
    screened = []  # (i, Gf, λ_f, e, candidates, probes)
    for i, (sp, w, mf) in enumerate(zip(sps, grids, modal)):
        if not isinstance(mf, ModalForm) or sp.rhp or w.size == 0 or sp.A_S.shape[0] == 0:
            full.append(i)
            continue
        Gf = modal_response(mf, sp.B_S, sp.C_S, sp.D, w)
        if not np.all(np.isfinite(Gf)):
            full.append(i)
            continue
        e = SCREEN_RTOL * float(np.sqrt(np.max(np.sum((Gf.real ** 2 + Gf.imag ** 2).reshape(w.size, -1), axis=1))))
        lam_f = _lambda_min_screened(Gf, e)
        # A modal minimum inside the round-off band by more than the modal error leaves LU's minimum
        # in it too: the minimum is reported from the modal evaluation, with no frequency, and its
        # candidates need no LU (on the iiwa 14 problem 91 of 445 frequencies per pose).
        band = round_off_minimum(float(np.min(lam_f)) + np.copysign(e, float(np.min(lam_f))), rtol * sp.delta_unit)
        cand = np.flatnonzero(lam_f <= float(np.min(lam_f)) + 2.0 * e)
        pc = peak_candidates(Gf, e)
        probes = np.union1d(pc if band else np.union1d(cand, pc), np.arange(0, w.size, stride))
        screened.append((i, Gf, lam_f, e, pc, None if band else cand, probes))
    Gx = respond([(sps[i].A_S, sps[i].B_S, sps[i].C_S, sps[i].D) for i, *_ in screened],
                 [grids[i][probes] for i, *_, probes in screened]) if screened else []
    for (i, Gf, lam_f, e, pc, cand, probes), G in zip(screened, Gx):
        if G is None:
            full.append(i)
            continue
        dev = np.sqrt(np.sum(np.abs(G - Gf[probes]) ** 2, axis=(1, 2)))
        lam_x = _lambda_min(G)
        lam_p = lam_f[probes]
        known = np.isfinite(lam_p)  # the others were screened out by Gershgorin's theorem
        if not (np.all(dev <= 0.5 * e) and np.all(np.abs(lam_x[known] - lam_p[known]) <= 0.5 * e)):
            full.append(i)  # the premise of the screen does not hold: no screen
            continue
        peak = float(np.max(norms2(G[np.isin(probes, pc)])))
        if cand is None:  # round-off: the modal minimum (LU's is within e/2 of it), no frequency
            out[i] = _outcome(sps[i], grids[i], float(np.min(lam_f)), None, peak, rtol)
            continue
        at = np.isin(probes, cand)
        j = int(np.argmin(lam_x[at]))  # candidates in grid order: the first minimum, as argmin on the grid
        k = int(probes[at][j])
        out[i] = _outcome(sps[i], grids[i], float(lam_x[at][j]), float(grids[i][k]), peak, rtol)
    full.sort()
    Gs = (respond([(sps[i].A_S, sps[i].B_S, sps[i].C_S, sps[i].D) for i in full], [grids[i] for i in full])
          if full else [])
    for i, G in zip(full, Gs):
        out[i] = frequency_verdict(sps[i], grids[i], G, rtol=rtol)
    return out


def frequency_test(sys, *, omega=None, n_omega: int = 400, rtol: float = PR_RTOL, realization=None) -> FrequencyTest:
    """Frequency-domain positive-realness test of a square transfer matrix Y.

    The grid is :func:`frequency_grid`, the verdict :func:`frequency_verdict`; a caller with
    many realizations evaluates all their grids at once with
    :func:`impedance_synth.analysis.realization.frequency_response_many` between the two.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction, model with A, B, C, or (A, B, C[, D])
        The admittance (any realization; a minimal one is computed).
    omega : array_like, optional
        Extra frequencies to sample, rad/s.
    n_omega : int
        Size of the base logarithmic grid (1e-3 × the slowest to 1e3 × the fastest pole).
    rtol : float
        δ relative to the scale (see the module notes).
    realization : SplitRealization, optional
        :func:`impedance_synth.analysis.realization.split_realization` of ``sys``, if already
        computed (``sys`` is then not read).

    Returns
    -------
    FrequencyTest
    """
    sp = realization or split_realization(sys)
    w_all = frequency_grid(sp, omega=omega, n_omega=n_omega, rtol=rtol)
    try:
        G = frequency_response_grid(sp.A_S, sp.B_S, sp.C_S, sp.D, w_all)
    except np.linalg.LinAlgError:  # a right-half-plane pole of the rest exactly on a grid point
        G = None
    return frequency_verdict(sp, w_all, G, rtol=rtol)


# --------------------------------------------------------------------------------------------
# KYP LMI
# --------------------------------------------------------------------------------------------


@dataclass
class KypTest:
    """Outcome of :func:`kyp_test`.

    Attributes
    ----------
    passive : bool
        A storage ``V = xᵀPx``, ``P ⪰ 0``, satisfying the KYP LMI of ``Y_S + δI`` (and its
        equalities on the imaginary-axis part) was found by cvxpy and re-checked with numpy.
    status : str
        cvxpy status ("optimal", "infeasible", …, or "solver_error").
    solver : str
    max_eig : float
        Largest eigenvalue of the re-assembled KYP matrix, relative to its data (≤ KYP_RTOL).
    min_eig_P : float
        Smallest eigenvalue of P, relative to ‖P‖.
    equality_residual : float
        ``‖A_LᵀP_L + P_LA_L‖ + ‖P_LB_L − C_Lᵀ‖`` relative to ‖P_L‖‖A_L‖ + ‖C_L‖.
    P : ndarray or None
        ``blkdiag(P_L, P_S)`` in the split, balanced coordinates of the scaled Y.
    """

    passive: bool
    status: str
    solver: str
    max_eig: float = math.nan
    min_eig_P: float = math.nan
    equality_residual: float = math.nan
    P: np.ndarray | None = None

    def to_dict(self) -> dict:
        return {"passive": self.passive, "status": self.status, "solver": self.solver, "max_eig": self.max_eig,
                "min_eig_P": self.min_eig_P, "equality_residual": self.equality_residual}


def kyp_test(sys, *, rtol: float = PR_RTOL, solver: str | None = None, realization=None) -> KypTest:
    """KYP (positive-real lemma) LMI for Y in cvxpy, with a numpy re-check.

    On the split realization (imaginary-axis part L, rest S, see the module notes), find
    ``P = blkdiag(P_L, P_S)`` with::

        A_Lᵀ P_L + P_L A_L = 0,   P_L B_L = C_Lᵀ,   P_L ⪰ 0             (lossless part)
        [[A_Sᵀ P_S + P_S A_S, P_S B_S − C_Sᵀ], [B_Sᵀ P_S − C_S, −(D + Dᵀ) − 2δI]] ⪯ 0,   P_S ⪰ 0,

    the KYP LMI of ``Y + δI``; feasibility means ``xᵀPx`` is a storage function, i.e. Y is
    positive real up to δ.  Then the full LMI is re-assembled with numpy from the returned P.

    Parameters
    ----------
    sys : as for :func:`frequency_test`
    rtol : float
        δ relative to the scale.
    solver : str, optional
        cvxpy solver; by default CLARABEL, then CVXOPT when it gives no re-checked certificate (Clarabel
        stops with a numerical error on some near-boundary designs that CVXOPT solves).
    realization : SplitRealization, optional
        As for :func:`frequency_test`.

    Returns
    -------
    KypTest
    """
    import cvxpy as cp  # here, not at import: only the KYP LMI needs it

    sp = realization or split_realization(sys)
    solvers = (solver,) if solver else DEFAULT_SOLVERS
    delta = rtol * sp.delta_unit
    m = sp.D.shape[0]
    nL, nS = sp.A_L.shape[0], sp.A_S.shape[0]
    cons = []
    PL = PS = None
    if nL:
        PL = cp.Variable((nL, nL), symmetric=True)
        cons += [sp.A_L.T @ PL + PL @ sp.A_L == 0, PL @ sp.B_L == sp.C_L.T, PL >> 0]
    Dsum = sp.D + sp.D.T + 2.0 * delta * np.eye(m)
    if nS:
        PS = cp.Variable((nS, nS), symmetric=True)
        lmi = cp.bmat([[sp.A_S.T @ PS + PS @ sp.A_S, PS @ sp.B_S - sp.C_S.T],
                       [sp.B_S.T @ PS - sp.C_S, -Dsum]])
        cons += [0.5 * (lmi + lmi.T) << 0, PS >> 0]
    elif np.linalg.eigvalsh(0.5 * Dsum)[0] < 0:
        return KypTest(False, "infeasible", solvers[0])
    if not cons:
        return KypTest(True, "optimal", solvers[0], 0.0, 0.0, 0.0, np.zeros((0, 0)))
    prob = cp.Problem(cp.Minimize(0), cons)
    first = None
    for name in solvers:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                prob.solve(solver=name)
            status = str(prob.status)
        except cp.error.SolverError:
            status = "solver_error"
        if status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            result = _recheck(sp, PL, PS, Dsum, status, name)
            if result.passive:
                return result
        else:
            result = KypTest(False, status, name)
        first = first or result
    return first


def kyp_residual(A, B, C, Dsum, P, *, floor: float = 1.0) -> tuple[float, float]:
    """The KYP LMI of a storage matrix P, re-assembled with numpy.

    ``[[AᵀP + PA, PB − Cᵀ], [BᵀP − C, −Dsum]] ⪯ 0`` with ``P ⪰ 0`` proves that ``xᵀPx`` is a
    storage function of ``(A, B, C, D)`` for ``Dsum = D + Dᵀ`` (positive-real lemma); use
    ``Dsum = D + Dᵀ + 2δI`` for "positive real up to δ".

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    C : ndarray, shape (m, n)
    Dsum : ndarray, shape (m, m)
    P : ndarray, shape (n, n)
        Symmetric candidate (symmetrised before use).
    floor : float
        Floor of ``‖A‖`` and ``‖B‖`` and additive constant of the data scale (1 in the scaled
        units of :func:`kyp_test`; 0 for a realization in physical units).

    Returns
    -------
    max_eig : float
        Largest eigenvalue of the KYP matrix over ``‖P‖·max(‖A‖, ‖B‖, floor) + ‖C‖ + floor``.
    min_eig_P : float
        Smallest eigenvalue of P over ‖P‖ (0 for an empty P).
    """
    max_eig, min_eig_P = kyp_residual_many(A[None], B[None], C[None], Dsum[None], P[None], floor=floor)
    return float(max_eig[0]), float(min_eig_P[0])


def kyp_residual_many(A, B, C, Dsum, P, *, floor: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """:func:`kyp_residual` of a stack of systems and storages at once.

    Parameters
    ----------
    A : ndarray, shape (k, n, n)
    B : ndarray, shape (k, n, m)
    C : ndarray, shape (k, m, n)
    Dsum : ndarray, shape (k, m, m)
    P : ndarray, shape (k, n, n)
    floor : float
        As for :func:`kyp_residual`.

    Returns
    -------
    max_eig, min_eig_P : ndarray, shape (k,)
        As for :func:`kyp_residual`, per system.
    """
    A, B, C, Dsum, P = (np.asarray(x, dtype=float) for x in (A, B, C, Dsum, P))
    k = P.shape[0]
    P = 0.5 * (P + np.swapaxes(P, 1, 2))
    At, Bt, Ct = (np.swapaxes(X, 1, 2) for X in (A, B, C))
    Mk = np.concatenate([np.concatenate([At @ P + P @ A, P @ B - Ct], axis=2),
                         np.concatenate([Bt @ P - C, -Dsum], axis=2)], axis=1)

    def each(X):  # 2-norm of each matrix of the stack
        return norms2(X) if X.size else np.zeros(k)

    nP = np.maximum(each(P), 1e-300) if P.size else np.full(k, 1e-300)
    data = np.maximum(nP * np.maximum(np.maximum(each(A), each(B)), floor) + each(C) + floor, 1e-300)
    max_eig = np.linalg.eigvalsh(0.5 * (Mk + np.swapaxes(Mk, 1, 2)))[:, -1] / data
    min_eig_P = np.linalg.eigvalsh(P)[:, 0] / nP if P.size else np.zeros(k)
    return max_eig, min_eig_P


def _recheck(sp: SplitRealization, PL, PS, Dsum, status: str, solver: str) -> KypTest:
    """Re-assemble the KYP LMI with numpy from the solver's P (a proof only if this passes)."""
    nL = sp.A_L.shape[0]
    Pl = np.zeros((0, 0)) if PL is None else 0.5 * (PL.value + PL.value.T)
    Ps = np.zeros((0, 0)) if PS is None else 0.5 * (PS.value + PS.value.T)
    P = sla.block_diag(Pl, Ps)
    A = sla.block_diag(sp.A_L, sp.A_S)
    B = np.vstack([sp.B_L, sp.B_S])
    C = np.hstack([sp.C_L, sp.C_S])
    max_eig, min_eig_P = kyp_residual(A, B, C, Dsum, P)
    eq = 0.0
    if nL:
        eq = (float(np.linalg.norm(sp.A_L.T @ Pl + Pl @ sp.A_L)) + float(np.linalg.norm(Pl @ sp.B_L - sp.C_L.T))) / (
            max(float(np.linalg.norm(Pl, 2)), 1e-300) * max(float(np.linalg.norm(sp.A_L, 2)), 1.0)
            + float(np.linalg.norm(sp.C_L, 2)))
    ok = max_eig <= KYP_RTOL and min_eig_P >= -KYP_RTOL and eq <= 1e-6
    return KypTest(bool(ok), status, solver, max_eig, min_eig_P, eq, P)


# --------------------------------------------------------------------------------------------
# Both, with claims
# --------------------------------------------------------------------------------------------


@dataclass
class PositiveRealCheck:
    """Outcome of :func:`positive_real`.

    Attributes
    ----------
    passive : bool
        The frequency-domain verdict, confirmed by the KYP LMI when it was run.
    frequency : FrequencyTest
    kyp : KypTest or None
    agree : bool or None
        Both verdicts are the same (None when the KYP LMI was not run).
    n_states : int
        Order of the minimal realization.
    poles : ndarray
        Poles of the minimal realization, 1/s.
    claims : list of Claim
    """

    passive: bool
    frequency: FrequencyTest
    kyp: KypTest | None
    agree: bool | None
    n_states: int
    poles: np.ndarray
    claims: list[Claim] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"passive": self.passive, "agree": self.agree, "n_states": self.n_states,
                "frequency": self.frequency.to_dict(), "kyp": None if self.kyp is None else self.kyp.to_dict(),
                "claims": [c.to_dict() for c in self.claims]}


def positive_real(sys, *, kyp: bool = True, solver: str | None = None, n_omega: int = 400,
                  rtol: float = PR_RTOL) -> PositiveRealCheck:
    """Is the admittance Y positive real (the port passive)?  Frequency test and KYP LMI.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction, PortHamiltonianModel or (A, B, C[, D])
        Square transfer matrix, e.g. ``admittance(closed_loop_model(design))``.
    kyp : bool
        Also solve the KYP LMI (cvxpy) and compare.
    solver : str, optional
        cvxpy solver of the KYP LMI.
    n_omega : int
        Base grid of the frequency test.
    rtol : float
        δ relative to the scale: both verdicts are for ``Y + δI``.

    Returns
    -------
    PositiveRealCheck
        Claims: no right-half-plane pole; imaginary-axis poles simple with PSD residues;
        Re Y ⪰ −δ on the axis; KYP certificate found (if run); the two verdicts agree.
    """
    sp = split_realization(sys)
    ft = frequency_test(None, n_omega=n_omega, rtol=rtol, realization=sp)
    kt = kyp_test(None, rtol=rtol, solver=solver, realization=sp) if kyp else None
    agree = None if kt is None else bool(kt.passive == ft.passive)
    claims = [
        Claim("no pole in Re s > 0", ft.rhp_poles == 0, "{n} pole(s) in the right half-plane",
              values={"n": int(ft.rhp_poles)}, id="no_rhp_pole"),
        _axis_claim(sp, ft),
        _frequency_claim(ft),
    ]
    if kt is not None:
        # Both numbers are relative to the LMI's data, tested against KYP_RTOL.  max_eig is held to
        # KYP_ATOL; min eig P to KYP_P_ATOL, since P is the solver's choice among the storages of a
        # feasibility problem and a solve from data moved by round-off returns another one.
        claims.append(Claim("KYP certificate P ⪰ 0 (cvxpy, re-checked)", kt.passive,
                            "status {status} ({solver}), max eig {max_eig:.3g}, min eig P {min_eig_P:.3g}",
                            values={"status": kt.status, "solver": kt.solver,
                                    "max_eig": Value(kt.max_eig, atol=KYP_ATOL),
                                    "min_eig_P": Value(kt.min_eig_P, atol=KYP_P_ATOL)}, id="kyp_certificate"))
        claims.append(Claim("frequency test and KYP LMI agree", bool(agree),
                            f"frequency {'passive' if ft.passive else 'not passive'}, "
                            f"KYP {'passive' if kt.passive else 'not passive'}", id="kyp_agree"))
    passive = ft.passive and (kt is None or kt.passive)
    return PositiveRealCheck(bool(passive), ft, kt, agree, sp.n_minimal, sp.poles, claims)


#: Round-off of an eigenvalue (a pole frequency) relative to the largest pole modulus (at least
#: 1 rad/s): a pole at s = 0 has an imaginary part of that order, not 0.
POLE_ROUND_OFF = 1e-12


def _axis_claim(sp: SplitRealization, ft: FrequencyTest) -> Claim:
    """The claim on the imaginary-axis poles: their frequencies and the smallest residue eigenvalue."""
    name = "imaginary-axis poles simple, residues ⪰ 0"
    if not ft.axis_poles.size:
        return Claim(name, ft.residues_ok, "none", id="axis_poles")
    mags = pole_moduli(sp.poles)
    w_atol = POLE_ROUND_OFF * max(float(mags.max()) if mags.size else 1.0, 1.0)
    # A residue that is PSD with a zero eigenvalue (rank-deficient) has round-off there; the
    # verdict already counts anything above −RESIDUE_RTOL·ω_c (scaled units) as PSD, so that is
    # the level below which the eigenvalue means round-off.
    r_atol = RESIDUE_RTOL * sp.wc * sp.scale
    return Claim(name, ft.residues_ok, "at ω = {omega:.4g} rad/s, min residue eigenvalue {res:.4g}",
                 values={"omega": Value([float(w) for w in ft.axis_poles], "rad/s", atol=w_atol),
                         "res": Value(float(ft.residue_min_eig), atol=r_atol)}, id="axis_poles")


def _frequency_claim(ft: FrequencyTest) -> Claim:
    """The claim on the grid minimum of ``½λ_min(Y + Yᴴ)`` (units of Y): compared to δ, below which
    it is round-off (`round_off_minimum`), as its verdict is taken against −δ."""
    values = {"min": Value(ft.min_eig, atol=ft.delta if math.isfinite(ft.delta) else 0.0), "delta": ft.delta,
              "n": int(ft.n_frequencies)}
    if ft.omega_at_min is None:
        where = "(round-off, within ±δ/2 of 0)"
    else:
        where = "at ω = {omega:.4g} rad/s"
        values["omega"] = Value(float(ft.omega_at_min), "rad/s")
    return Claim("Y(jω) + Y(jω)ᴴ ⪰ −2δ on the axis", bool(ft.min_eig >= -ft.delta),
                 "min ½λ_min = {min:.4g} " + where + " (δ = {delta:.3g}, {n} frequencies)", values=values,
                 id="positive_real")
