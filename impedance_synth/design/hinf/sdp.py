"""The conic programme of LMI 1 / LMI 2, built in numpy, scaled, and solved.

`LmiProgram` holds one problem (plants, structure, gain limits, margins, sample time) and
solves it on any subset of the poses, at a variable or fixed γ and, for the objective
"compliant", at any compliance scale s.  Nothing is compiled per solve:

* every pose's M̄ (:func:`impedance_synth.design.hinf.lmi.lmi_blocks`, the one description of
  (8) that the numpy re-checks also use) is evaluated once on the affine Q(x), L(x), γ(x) of
  the variable layout (:class:`impedance_synth.design.hinf.conic.Affine`), which gives its conic
  data ``vec(−M̄_i(x)) = h_i − G_i x`` directly; it is kept for later solves
  (`LmiProgram.poses_built` counts these evaluations);
* a solve stacks the cached data of the poses asked for, folds a fixed γ into the constant,
  writes s into the few rows of the compliance condition, scales the programme (below) and
  hands it to the solver's own interface (CVXOPT ``conelp``, SDPA ``sdpap.solve``; Clarabel, SCS
  and MOSEK through a vectorised cvxpy model of the same data).

**Scaling.**  The physical variables are badly scaled: at the 50-pose iiwa optimum (k ≤ 2000,
b ≤ 20000) the entries of Q range from 1e-3 to 7e2, those of L from 4e-6 to 1e4, γ* ≈ 0.09.  The
solver sees the programme in coordinates ``x = D x̃`` (one positive factor per variable) with
every LMI block congruence-scaled, ``W F W`` with a positive diagonal W (which keeps ``F ⪰ 0``
exactly), and every linear row divided by a positive number.  Each of these maps is a bijection
of the feasible set onto itself, so the answer, mapped back, is a point of the *physical*
problem, and every margin keeps its physical meaning: ``M̄_i ⪯ −εI`` becomes ``W M̄_i W ⪯ −εW²``,
not ``⪯ −εI``.  The factors (`scaling`) make the programme's data of order one: D from the
size of the variables at a reference point (the previous answer of the same programme when
there is one, e.g. the last round of constraint generation or the last bisection step;
otherwise a loose unscaled solve on one pose, see `LmiProgram.reference_point`), each block's
W from the diagonal of that block at the reference point (Jacobi scaling, as in
:func:`impedance_synth.design.hinf.lmi.jacobi_scaled`), and the objective is divided by its
norm (the solvers measure the dual residual and the gap against ``max(1, ‖c‖)``; without it
CVXOPT stopped 0.9 % above γ* on a random 4-DoF plant).  The returned Q, L, γ are in physical
units, and the certificate the independent checks re-assemble is unchanged in meaning.
Measured on the iiwa problem at 50 poses (γ minimised): CVXOPT needs 19–26 iterations per round
instead of 45–50, and SDPA reports "infeasible" at fixed γ without the scaling.

**Warm starts.**  A scaled CVXOPT solve after the first starts its primal iterate from the last
answer (`warm_start`): its x, with the slacks there moved into the interior of each cone; the
dual iterate is CVXOPT's own.  A warm start that has not converged after `WARM_MAX_ITERS`
iterations is dropped for CVXOPT's own starting point, so it changes the time of a solve, not
whether it has an answer.  The other solvers start cold (SDPA's and cvxpy's interfaces take no
starting point here).
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import sys
import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from impedance_synth.core.errors import InputError, InputTypeError, SolverFailedError
from impedance_synth.design.hinf.conic import Affine, affine_block
from impedance_synth.design.hinf.limits import Bounds
from impedance_synth.design.hinf.lmi import DECAY_RATE, lmi_blocks

__all__ = ["DEFAULT_SOLVER", "INFEASIBLE", "SOLVED", "SOLVERS", "LmiProgram", "Outcome", "resolve_solver"]


#: Solvers that :func:`impedance_synth.design.hinf.synthesize` accepts (SDPA and MOSEK only when installed).
SOLVERS = ("CLARABEL", "CVXOPT", "SCS", "SDPA", "MOSEK")


# Measured (benchmarks/bench_solve.py --only-solvers; one run, 2 shared cores): the iiwa 14 hybrid
# problem (N = 7, m = 6, p = 12), poses q* ± 0.15 rad, constraint generation, scaled; fixed γ = 10
# without limits / min γ under k ≤ 2000, b ≤ 20000.  Wall s of `synthesize`; "ok" = passes
# analysis.certificates.verify_design and the limits, and (min γ) γ* within 1e-4 of the baseline
# (plain cvxpy + CVXOPT on every pose: 5.85 s at 50 poses, 95.8 s at 500, same run).
#                    50 poses: fixed γ    min γ                   500 poses: fixed γ   min γ
#   CVXOPT (chol)        0.18 ok      1.00 ok   (−1.3e-7)             0.39 ok       5.27 ok  (−3.3e-7)
#   SDPA                 5.61 no      0.61 no   (+8.1e-7)             failed        5.25 no  (γ = 1e6)
#   CLARABEL             0.27 ok      5.32 ok   (+1.9e-5)             0.38 ok      56.6  no  (+2.3e-2)
#   SCS (≤ 5000 it.)     1.07 ok     83.0  no   (+6.2e-2)             8.45 no      78.3  no  (+6.4e-1)
# CVXOPT with kktsolver="ldl": 7.2 s at fixed γ, 50 poses.  SDPA is the fastest per solve, but its
# answers fail the independent check: on min γ it drives the stiffness of the elbow coordinate
# to ~1e-6 N/m (the optimum is flat there), leaving a closed-loop pole at 1e-11 1/s that the
# stability check rejects, and at fixed γ without limits it runs off along unbounded gains.
# Without the scaling it reports "infeasible" where CVXOPT finds the optimum.  So CVXOPT, the
# fastest that certifies.
DEFAULT_SOLVER = "CVXOPT"


#: CVXOPT options of the presolve that sets the first scaling (`LmiProgram.reference_point`).
PRESOLVE_OPTIONS = {"abstol": 1e-4, "reltol": 1e-3, "feastol": 1e-5}


#: A solver's answer whose relative constraint violation (`violation`) exceeds this is a failure.
VIOLATION_TOL = 1e-6


#: The gain limits inside the SDP are tightened by this (relative): ``k_max (1 − τ)``,
#: ``k_min (1 + τ)``, the same for b and norm_max.  A solver meets its constraints only to its
#: feasibility tolerance (CVXOPT's default ``feastol`` is 1e-7), and the linear condition of LMI 2
#: passes that on to the gains: measured, CVXOPT's "optimal" answer on the 2-link min-γ problem
#: has k = k_max (1 + 6.8e-9) untightened.  With τ = 1e-7 the gains come back inside the true
#: limits; where they still do not, the solve paths tighten by `TIGHTEN_FACTOR` and solve again
#: (:mod:`impedance_synth.design.hinf.solve`).  The cost in γ* is of the order of τ.
LIMIT_TIGHTENING = 1e-7
#: Factor by which a solve path tightens the limits again when an answer's gains are outside them.
TIGHTEN_FACTOR = 10.0


OPTIMAL = "optimal"
OPTIMAL_INACCURATE = "optimal_inaccurate"
SOLVED = (OPTIMAL, OPTIMAL_INACCURATE)
INFEASIBLE = ("infeasible", "infeasible_inaccurate")


#: Solvers called directly, and the module each needs.
_DIRECT = {"CVXOPT": "cvxopt", "SDPA": "sdpap"}


def _installed(name: str) -> tuple[bool, list[str] | None]:
    """Whether solver ``name`` can be used (and cvxpy's list when it was asked)."""
    if name in _DIRECT:
        return importlib.util.find_spec(_DIRECT[name]) is not None, None
    import cvxpy as cp

    names = list(cp.installed_solvers())
    return name in names, names


def resolve_solver(solver) -> str:
    if solver is None:
        name = DEFAULT_SOLVER
    elif isinstance(solver, str):
        name = solver.upper()
    else:
        raise InputTypeError(f"solver must be a string, one of {SOLVERS}, got {solver!r}")
    if name not in SOLVERS:
        raise InputError(f"Unknown solver {solver!r}: expected one of {SOLVERS} (case-insensitive)")
    ok, names = _installed(name)
    if not ok:
        where = f"module {_DIRECT[name]!r} not found" if names is None else f"cvxpy.installed_solvers() = {names}"
        raise InputError(f"solver {name!r} is not installed; {where}")
    return name


@dataclass
class Outcome:
    """One solve: the status, the answer in physical units (None without one) and its times (s)."""

    status: str
    Q: np.ndarray | None
    L: np.ndarray | None
    gamma: float | None
    solve_time: float
    setup_time: float
    iterations: int | None = None


class LmiProgram:
    """LMI 1 or LMI 2 (Larby & Forni, eq. (8)) for a set of plants, solvable on any subset.

    Parameters
    ----------
    plants : sequence of LinearPlant
        All poses of the problem (same N, m, p).
    structure : {"diagonal", "full"}
        LMI 2 (Q11, Q12, Q22, L1, L2 diagonal, Q12 ≺ 0, L ≻ 0) or LMI 1 (Q, L free).
    bounds : Bounds
        Gain limits (see :func:`impedance_synth.design.hinf.synthesize`).
    margin : float
        Absolute margin ε of ``Q ⪰ εI``, ``Q12 ⪯ −εI``, ``L1, L2 ≥ ε`` (physical units).
    compliant_ref : (ndarray, ndarray), optional
        ``(k_ref, b_ref)``, shape (N,) each: adds ``s [k_ref_j, b_ref_j] Q_j − l_j ≥ 0`` with the
        compliance scale s given per solve (structure "diagonal").
    sample_time : float, optional
        Sample time of a zero-order-hold controller (sampled-data blocks of `lmi_blocks`).
    scaled : bool
        True (default): solve in the scaled coordinates of the module notes; False: as posed.

    Attributes
    ----------
    scaled : bool
        As the parameter (may be changed between solves).
    presolves : int
        Loose unscaled solves run to find a first reference point (`reference_point`).
    poses_built : int
        Evaluations of a pose's M̄ coefficients so far (each pose at most once).
    reference : ndarray or None
        The variables x of the last answer, the reference point of the next scaling.
    warm : bool
        Start each CVXOPT solve from the last answer (`warm_start`; default True).
    """

    def __init__(self, plants, structure: str, bounds: Bounds, margin: float, *, compliant_ref=None,
                 sample_time: float | None = None, scaled: bool = True):
        self.plants = list(plants)
        #: The decay rate of the poses' M̄ (continuous time, `DECAY_RATE`); constraint generation
        #: checks the poses with it too.
        self.decay = DECAY_RATE if sample_time is None else 0.0
        #: Q = var_scale·Q(x), L = var_scale·L(x): sampled, the variables are Q̃ = Q/h and L̃ = L/h
        #: of the δ-operator form (:func:`impedance_synth.design.hinf.lmi.lmi_matrix`), so the
        #: margins ε on Q ≻ 0, Q12 ≺ 0, L ≻ 0 mean the same at every rate (M̄'s blocks are N's).
        self.var_scale = 1.0 if sample_time is None else float(sample_time)
        self.structure = structure
        self.bounds = bounds
        self.margin = float(margin)
        self.compliant_ref = compliant_ref
        self.sample_time = sample_time
        self.scaled = bool(scaled)
        self.presolves = 0
        self.presolve_time = 0.0
        self.poses_built = 0
        self.reference: np.ndarray | None = None
        self.warm = WARM_START
        self.tightening = LIMIT_TIGHTENING
        self._pose: dict[int, tuple[sp.csr_matrix, np.ndarray, int]] = {}
        n = self.plants[0].n
        self.n = n
        if structure == "diagonal":
            K = 5 * n
            self.i_gamma = K
            K += 1
            self.i_alpha = K if bounds.norm_max is not None else None
            K += bounds.norm_max is not None
            self.n_vars = K
            rng = np.arange(n)
            q11, q12, q22, l1, l2 = (rng + j * n for j in range(5))
            self.Q = Affine.variable(K, [(int(q11[j]), (j, j)) for j in range(n)]
                                     + [(int(q12[j]), (j, n + j)) for j in range(n)]
                                     + [(int(q12[j]), (n + j, j)) for j in range(n)]
                                     + [(int(q22[j]), (n + j, n + j)) for j in range(n)], (2 * n, 2 * n))
            self.L = Affine.variable(K, [(int(l1[j]), (j, j)) for j in range(n)]
                                     + [(int(l2[j]), (j, n + j)) for j in range(n)], (n, 2 * n))
            self._slices = {"q11": q11, "q12": q12, "q22": q22, "l1": l1, "l2": l2}
            # scale groups: q11, q12, q22, l1, l2, γ, α
            self.groups = np.concatenate([np.full(n, j) for j in range(5)] + [[5]] + ([[6]] if self.i_alpha else []))
        else:
            iu = np.triu_indices(2 * n)
            nq = iu[0].size
            K = nq + 2 * n * n
            self.i_gamma = K
            K += 1
            self.i_alpha = K if bounds.norm_max is not None else None
            K += bounds.norm_max is not None
            self.n_vars = K
            idx = []
            for k, (a, b) in enumerate(zip(*iu)):
                idx.append((k, (a, b)))
                if a != b:
                    idx.append((k, (b, a)))
            self.Q = Affine.variable(K, idx, (2 * n, 2 * n))
            self.L = Affine.variable(K, [(nq + a * 2 * n + b, (a, b)) for a in range(n) for b in range(2 * n)],
                                     (n, 2 * n))
            self._slices = {}
            # scale groups: Q, L, γ, α
            self.groups = np.concatenate([np.zeros(nq, dtype=int), np.ones(2 * n * n, dtype=int), [2]]
                                         + ([[3]] if self.i_alpha else []))
        self.gamma = Affine.variable(K, [(self.i_gamma, ())], ())
        self._fixed = self._fixed_blocks()

    # ---------------------------------------------------------------- data
    def _var(self, name: str) -> Affine:
        idx = self._slices[name]
        return Affine.variable(self.n_vars, [(int(k), (j,)) for j, k in enumerate(idx)], (self.n,))

    def _fixed_blocks(self) -> tuple[list[Affine], list[Affine], list[Affine]]:
        """(linear rows ≥ 0, PSD blocks ⪰ 0, compliance rows ≥ 0 per unit s and constant) not of a pose."""
        eps, n, b = self.margin, self.n, self.bounds
        lin: list[Affine] = []
        psd: list[Affine] = []
        comp: list[Affine] = []
        if self.structure == "diagonal":
            q11, q12, q22, l1, l2 = (self._var(k) for k in ("q11", "q12", "q22", "l1", "l2"))
            lin += [-q12 - eps, l1 - eps, l2 - eps]
            # Q ≻ 0 is, after a permutation, N blocks [[q11_j, q12_j], [q12_j, q22_j]] ⪰ εI.
            for j in range(n):
                psd.append(Affine(self.Q.C[:, [[j, j], [n + j, n + j]], [[j, n + j], [j, n + j]]]) - eps * np.eye(2))
            up, down = 1.0 - self.tightening, 1.0 + self.tightening  # LIMIT_TIGHTENING
            if b.k_max is not None:
                # [k_max_j, b_max_j] Q_j − [l1_j, l2_j] ≥ 0  ⇒  k_j ≤ k_max_j, b_j ≤ b_max_j.
                kx, bx = b.k_max * up, b.b_max * up
                lin += [q11 * kx + q12 * bx - l1, q12 * kx + q22 * bx - l2]
            if b.has_lower:
                # [l1_j, l2_j] − [k_min_j, b_min_j] Q_j ≥ 0  ⇒  k_j ≥ k_min_j, b_j ≥ b_min_j.
                kn, bn = b.k_min * down, b.b_min * down
                lin += [l1 - q11 * kn - q12 * bn, l2 - q12 * kn - q22 * bn]
            if self.compliant_ref is not None:
                k_ref, b_ref = (np.asarray(v, dtype=float) for v in self.compliant_ref)
                # s [k_ref_j, b_ref_j] Q_j − l_j ≥ 0: the parts times s, then the parts without.
                comp += [q11 * k_ref + q12 * b_ref, q12 * k_ref + q22 * b_ref, -l1, -l2]
        else:
            psd.append(self.Q - eps * np.eye(2 * n))
        if b.norm_max is not None:
            # Q ⪰ αI and ‖L‖₂ ≤ norm_max·α  ⇒  ‖K‖₂ = ‖L Q⁻¹‖₂ ≤ ‖L‖₂ / λ_min(Q) ≤ norm_max;
            # ‖L‖₂ ≤ t  ⇔  [[t I, L], [Lᵀ, t I]] ⪰ 0; α ≥ 0.
            alpha = Affine.variable(self.n_vars, [(self.i_alpha, ())], ())
            t = alpha * (b.norm_max * (1.0 - self.tightening))
            psd += [self.Q - alpha * np.eye(2 * n),
                    affine_block([[t * np.eye(n), self.L], [self.L.T, t * np.eye(2 * n)]], self.n_vars)]
            lin.append(Affine(alpha.C[:, None]))
        return lin, psd, comp

    def pose_data(self, i: int) -> tuple[sp.csr_matrix, np.ndarray, int]:
        """Conic data of ``−M̄(P_i, γ, Q, L) ⪰ 0``: (G_i, h_i, s) with ``vec(−M̄_i) = h_i − G_i x``."""
        if i not in self._pose:
            M = affine_block(lmi_blocks(self.plants[i], self.gamma, self.Q * self.var_scale,
                                        self.L * self.var_scale, sample_time=self.sample_time, decay=self.decay),
                             self.n_vars)
            s = M.shape[0]
            C = -0.5 * (M.C + np.swapaxes(M.C, 1, 2))  # −M̄, symmetric
            G = sp.csr_matrix(-C[1:].reshape(self.n_vars, s * s).T)
            self._pose[i] = (G, C[0].ravel(), s)
            self.poses_built += 1
        return self._pose[i]

    def values(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(Q, L, γ) at x (γ as stored in x)."""
        Q = self.Q.value(x) * self.var_scale
        return 0.5 * (Q + Q.T), self.L.value(x) * self.var_scale, float(x[self.i_gamma])

    def set_compliant_ref(self, compliant_ref) -> None:
        """Use another ``(k_ref, b_ref)`` in the compliance condition (the poses' data are kept)."""
        self.compliant_ref = compliant_ref
        self._fixed = self._fixed_blocks()

    def tighten(self) -> None:
        """Tighten the gain limits of the programme by `TIGHTEN_FACTOR` (from at least `LIMIT_TIGHTENING`)."""
        self.tightening = TIGHTEN_FACTOR * max(self.tightening, LIMIT_TIGHTENING)
        self._fixed = self._fixed_blocks()

    # ---------------------------------------------------------------- solve
    def solve(self, active, solver: str, options: dict, *, gamma: float | None = None,
              lmi_margin: float | None = None, scale: float | None = None, what: str = "the LMI") -> Outcome:
        """Solve on the poses ``active``: min γ (``gamma=None``) or feasibility at ``gamma``.

        ``lmi_margin`` (default ``margin``) is the margin of the M̄ blocks; ``scale`` the
        compliance scale s (needed with ``compliant_ref``).  A solver that stops without an
        answer raises `SolverFailedError`; otherwise the status is data (`Outcome`).
        """
        return self._solve(active, solver, options, gamma=gamma, lmi_margin=lmi_margin, scale=scale, what=what,
                           scaled=self.scaled)

    def data(self, active, *, gamma: float | None = None, lmi_margin: float | None = None,
             scale: float | None = None):
        """The physical programme on the poses ``active``: ``min cᵀx`` s.t. ``hl − Gl x ≥ 0``,
        ``mat(hs − Gs x) ⪰ 0`` (blocks of ``sizes``: the fixed ones, then one per pose).

        Returns
        -------
        c, Gl, hl, Gs, hs, sizes, keep
            With a fixed ``gamma`` it is folded into the constants and its column dropped;
            ``keep`` marks the columns of x that remain (bool, shape (n_vars,)).
        """
        lm = self.margin if lmi_margin is None else float(lmi_margin)
        lin, psd, comp = self._fixed
        lin = list(lin)
        if comp:
            if scale is None:
                raise InputError("the compliance condition needs a scale s")
            lin += [comp[0] * float(scale) + comp[2], comp[1] * float(scale) + comp[3]]
        blocks = []  # (G, h, s) of the PSD blocks, physical
        for F in psd:
            s = F.shape[0]
            blocks.append((sp.csr_matrix(-F.C[1:].reshape(self.n_vars, s * s).T), F.C[0].ravel(), s))
        for i in active:
            G, h, s = self.pose_data(int(i))
            blocks.append((G, h - lm * np.eye(s).ravel(), s))
        Gl = np.vstack([-F.C[1:].reshape(self.n_vars, -1).T for F in lin]) if lin else np.zeros((0, self.n_vars))
        hl = np.concatenate([F.C[0].ravel() for F in lin]) if lin else np.zeros(0)
        keep = np.ones(self.n_vars, dtype=bool)
        c = np.zeros(self.n_vars)
        if gamma is None:
            c[self.i_gamma] = 1.0
            lin_g = np.zeros(self.n_vars)
            lin_g[self.i_gamma] = -1.0  # γ ≥ 0
            Gl, hl = np.vstack([Gl, lin_g]), np.append(hl, 0.0)
        else:
            keep[self.i_gamma] = False
        Gs = sp.vstack([b[0] for b in blocks], format="csc")
        hs = np.concatenate([b[1] for b in blocks])
        sizes = [b[2] for b in blocks]
        if gamma is not None:  # fold γ into the constants
            g = float(gamma)
            hl = hl - g * Gl[:, self.i_gamma]
            hs = hs - g * Gs[:, [self.i_gamma]].toarray().ravel()
        return c[keep], Gl[:, keep], hl, Gs[:, keep], hs, sizes, keep

    def _solve(self, active, solver, options, *, gamma, lmi_margin, scale, what, scaled: bool,
               check: bool = True) -> Outcome:
        t0 = time.perf_counter()
        lm = self.margin if lmi_margin is None else float(lmi_margin)
        c, Gl, hl, Gs, hs, sizes, keep = self.data(active, gamma=gamma, lmi_margin=lm, scale=scale)
        presolve = 0.0
        if scaled:
            p0 = self.presolve_time
            x_ref = tame_reference(self.reference_point(gamma, active, lm, scale), self.groups)
            presolve = self.presolve_time - p0
            d, r, w = scaling(Gl, hl, Gs, hs, sizes, x_ref[keep], self.groups[keep])
        else:
            d, r, w = np.ones(Gl.shape[1]), np.ones(Gl.shape[0]), np.ones(Gs.shape[0])
        Gl_s = (Gl * d) * r[:, None]
        hl_s = hl * r
        Gs_s = sp.diags(w) @ Gs @ sp.diags(d)
        hs_s = hs * w
        c_s = c * d
        if scaled and np.any(c_s):
            # ‖c‖ = 1: the solvers measure the dual residual and the gap against max(1, ‖c‖).
            c_s = c_s / np.linalg.norm(c_s)
        start = None
        if scaled and solver == "CVXOPT" and self.warm and self.reference is not None:
            start = warm_start(Gl, hl, Gs, hs, sizes, x_ref[keep], (d, r, w))
        setup = time.perf_counter() - t0 - presolve
        args = (c_s, Gl_s, hl_s, Gs_s.tocsc(), hs_s, sizes, options, what)
        if start is not None:
            status, xs, solve_time, iters = _cvxopt(*args, start=start)
        else:
            status, xs, solve_time, iters = _SOLVE[solver](*args)
        solve_time += presolve
        if xs is None:
            return Outcome(status, None, None, None, solve_time, setup, iters)
        worst = violation(Gl, hl, Gs, hs, sizes, d * xs) if check else 0.0
        if worst > VIOLATION_TOL:
            raise _fail(solver, what, f"status {status!r}, but the point returned violates its constraints by "
                        f"{worst:.2g} (relative).")
        x = np.zeros(self.n_vars)
        x[keep] = d * xs
        if gamma is not None:
            x[self.i_gamma] = float(gamma)
        self.reference = x
        Q, L, g = self.values(x)
        return Outcome(status, Q, L, g, solve_time, setup, iters)

    def reference_point(self, gamma: float | None, active, lmi_margin: float, scale: float | None = None) -> np.ndarray:
        """The point whose size the scaling takes: the last answer, else a coarse one.

        Without an answer yet, the programme is solved unscaled on the first pose of ``active``
        alone with CVXOPT at a loose tolerance (`PRESOLVE_OPTIONS`); only the magnitudes of that
        answer matter, they set the variables' scale factors and the blocks' Jacobi factors.
        If that solve gives no answer, every factor is 1.
        """
        if self.reference is not None:
            return self.reference
        self.presolves += 1
        try:
            out = self._solve([int(active[0])] if len(active) else [], "CVXOPT", PRESOLVE_OPTIONS, gamma=gamma,
                              lmi_margin=lmi_margin, scale=scale, what="the presolve", scaled=False, check=False)
        except SolverFailedError:
            out = None
        self.presolve_time += 0.0 if out is None else out.solve_time + out.setup_time
        if out is None or out.Q is None:
            return np.ones(self.n_vars)
        x, self.reference = self.reference, None
        return x


#: Whether a new `LmiProgram` starts each scaled CVXOPT solve from its last answer (`warm_start`).
#: Measured on the iiwa problem (min γ under k ≤ 2000, b ≤ 20000, two runs each way, the same
#: numbers in both): at 50 poses the last two rounds take 18 and 16 iterations instead of 25 and
#: 23 (synthesis 0.50 s instead of 0.63–0.65 s), on the first 500 poses of
#: ``benchmarks/bench_verify.py`` 25 and 16 instead of 32 and 26 (0.65 s instead of 0.76–0.80 s).
WARM_START = True

#: Distance from the cone's boundary of a warm start, in the scaled coordinates (`warm_start`).
#: Measured (the iiwa at 50, 500 and 10⁴ poses, the Panda at 200 and four random 4-DoF plants, min
#: γ): 758 CVXOPT iterations in all at 1e-2 and 764 at 1e-3, against 838 cold.
WARM_SHIFT = 1e-2


#: Iterations a warm-started CVXOPT solve may take before it is given up for a cold one.  Cold
#: solves of the iiwa and the Panda problems take 20–60.
WARM_MAX_ITERS = 50


def warm_start(Gl, hl, Gs, hs, sizes, x, factors) -> dict:
    """A primal starting point of CVXOPT ``conelp`` for the scaled programme, from an answer x.

    The point is x itself with the slacks ``s = h − G x`` of the scaled rows and blocks, each
    block moved into the interior of its cone by a multiple of I (``WARM_SHIFT`` beyond its
    smallest eigenvalue; a pose new to the working set is violated at x), each linear row to at
    least ``WARM_SHIFT``.  Interior-point methods are sensitive to how central a start is; the
    shift keeps it off the boundary, where the last answer lies.  The dual iterate is left to
    CVXOPT: starting it from the last duals as well was measured slower (824 iterations on the
    problems of `WARM_SHIFT` at a shift of 1e-3, against 764 for the primal start alone; on the
    Panda that start ran 50 iterations to "unknown" before the cold solve took 58).

    Parameters
    ----------
    Gl, hl, Gs, hs, sizes
        The physical programme (before scaling), as in `scaling`.
    x : ndarray
        The answer, physical.
    factors : (d, r, w)
        This solve's scale factors (`scaling`).

    Returns
    -------
    dict
        ``{"x", "s"}``: the scaled x̃ = x / d and the slack (CVXOPT's order: the linear rows,
        then each block's s² entries, column-major).
    """
    d, r, w = factors
    x = np.asarray(x, dtype=float)
    sl = r * (hl - Gl @ x)
    ss = w * (hs - Gs @ x)
    off = 0
    for n in sizes:
        part = slice(off, off + n * n)
        ss[part] = _interior(ss[part], n)
        off += n * n
    return {"x": x / d, "s": np.concatenate([np.maximum(sl, 0.0) + WARM_SHIFT, ss])}


def _interior(v: np.ndarray, n: int) -> np.ndarray:
    """vec(F + t I) for the symmetric part F of mat(v), with t making λ_min = ``WARM_SHIFT``."""
    F = v.reshape(n, n)
    F = 0.5 * (F + F.T)
    t = WARM_SHIFT - min(float(np.linalg.eigvalsh(F)[0]), 0.0)
    return (F + t * np.eye(n)).ravel()


#: A reference value more than this many times the median magnitude of its group (`tame_reference`)
#: is brought down to it before the scale factors are taken.
REFERENCE_CAP = 1e6


def tame_reference(x: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """The reference point of a scaling (and of a warm start) with its runaway entries capped.

    Where the optimum is flat along a gain, an answer can put one entry far beyond the others of
    its kind: on the iiwa at 10⁴ poses the 9-pose answer had q11 = 1.8e13 for one coordinate
    against 0.03–0.04 for the six others (a stiffness l1/q11 of ~1e-12).  Scale factors taken
    from it made the next round (12 poses) stall: 50 warm and 80 cold CVXOPT iterations ended
    "unknown", and the programme was solved again unscaled.  Each entry is capped at
    ``REFERENCE_CAP`` times the median magnitude of its group (`LmiProgram.groups`), sign kept.
    Any positive factors give the same programme (a change of variables), and a warm start is
    moved into the interior anyway, so this changes only how well the solve is conditioned and
    where it starts.  Measured (one run each, warm starts on): that 10⁴-pose synthesis took 3.3 s
    instead of 6.2 s (4 SDPs instead of 6, γ* within 5e-7); at 50 poses, where the same q11 reached
    6.0e3 and 5.7e4 in two rounds (capped at 5.4e3 and 8.6e3), at 500 poses and on random 4-DoF
    plants, the same times and γ* within 3e-7.
    """
    x = np.array(x, dtype=float)
    for g in np.unique(groups):
        sel = groups == g
        top = REFERENCE_CAP * float(np.median(np.abs(x[sel])))
        over = sel & (np.abs(x) > top)
        if top > 0:
            x[over] = np.sign(x[over]) * top
    return x


def violation(Gl, hl, Gs, hs, sizes, x) -> float:
    """How far x is outside the constraints, relative to their size at x (0 inside).

    Each linear row ``hl − Gl x ≥ 0`` is divided by the largest magnitude among its terms at
    x, each block ``F(x) = mat(hs − Gs x) ⪰ 0`` is Jacobi-scaled at x (`scaling`); the result is
    the largest of ``−row`` and ``−λ_min(block)`` (or 0).
    """
    x = np.asarray(x, dtype=float)
    _, _, w = scaling(Gl, hl, Gs, hs, sizes, x)
    worst = 0.0
    if len(hl):
        size = np.maximum(np.max(np.abs(Gl * x), axis=1), np.abs(hl))
        worst = max(worst, float(np.max(-(hl - Gl @ x) / np.where(size > 0, size, 1.0))))
    Fv = (hs - Gs @ x) * w
    off = 0
    for s in sizes:
        F = Fv[off:off + s * s].reshape(s, s)
        worst = max(worst, float(-np.linalg.eigvalsh(0.5 * (F + F.T))[0]))
        off += s * s
    return worst


def scaling(Gl, hl, Gs, hs, sizes, x_ref, groups=None, floor: float = 1e-6):
    """Scale factors (d, r, w): variables ``x = d ⊙ x̃``, linear rows ``r``, PSD entries ``w``.

    ``d_k = |x_ref,k|``, floored at ``floor`` times the largest ``|x_ref|`` of its group
    (``groups``: one label per variable, e.g. every q12_j one group; default: all one group)
    so that a variable at zero keeps a scale of its kind; each linear row is divided by the
    largest magnitude among its scaled coefficients and constant; each PSD block F is replaced by
    ``V F V`` with ``V = diag(|F_ii(x_ref)|)^(−1/2)`` (entries of a zero diagonal: 1), and ``w``
    is ``vec(v vᵀ)`` stacked over the blocks.  All factors are positive.
    """
    d = np.abs(np.asarray(x_ref, dtype=float))
    groups = np.zeros(d.size, dtype=int) if groups is None else np.asarray(groups)
    for g in np.unique(groups):
        sel = groups == g
        top = float(np.max(d[sel]))
        low = floor * top if top > 0 else 1.0
        d[sel] = np.where(d[sel] > low, d[sel], low)
    # linear rows
    A = np.abs(Gl * d)
    rmax = np.maximum(A.max(axis=1) if A.size else np.zeros(len(hl)), np.abs(hl))
    r = 1.0 / np.where(rmax > 0, rmax, 1.0)
    # PSD blocks: the diagonal of F(x_ref) = h − G x_ref, block by block
    Fv = hs - Gs @ (np.asarray(x_ref, dtype=float))
    ws = []
    off = 0
    for s in sizes:
        F = Fv[off:off + s * s].reshape(s, s)
        v = np.sqrt(np.abs(np.diag(F)))
        good = v > 0
        v = np.where(good, 1.0 / np.where(good, v, 1.0), 1.0)
        ws.append(np.outer(v, v).ravel())
        off += s * s
    w = np.concatenate(ws) if ws else np.zeros(0)
    return d, r, w


# ------------------------------------------------------------------------------ solver interfaces
# Each takes the scaled programme  min cᵀx  s.t.  hl − Gl x ≥ 0,  mat(hs − Gs x) ⪰ 0 (blocks of
# ``sizes``, column-major) and returns (status, x or None, seconds in the solver, iterations).


def _fail(solver: str, what: str, detail: str) -> SolverFailedError:
    return SolverFailedError(
        f"{solver} stopped without an answer on {what}: {detail} Near the feasibility boundary this is "
        "usually numerical trouble rather than a certificate of infeasibility; try another solver "
        f"(one of {SOLVERS}) or a γ further from the boundary"
    )


#: Largest G (rows × columns) handed to CVXOPT as a dense matrix (8 bytes an entry).
_CVXOPT_DENSE_MAX = 2 * 10**7


def _cvxopt(c, Gl, hl, Gs, hs, sizes, options, what, start: dict | None = None):
    """CVXOPT ``conelp`` on the data directly (its Cholesky KKT solver unless ``kktsolver`` is given).

    CVXOPT's Cholesky KKT solver sometimes stops with "singular KKT matrix" on LMI 1, whose
    constraint map is nearly rank-deficient (with one pose, ``L2 → L2 + Λ S`` with S skew leaves
    M̄ unchanged); when the caller did not choose a ``kktsolver`` the solve is repeated once
    with the LDL one.  ``start`` (`warm_start`): the primal starting point; a warm start that
    ends without a status (an error, or "unknown") is repeated from CVXOPT's own
    starting point (the start is given at most `WARM_MAX_ITERS` iterations), so a start can cost
    time but never an answer.
    """
    import cvxopt
    from cvxopt import solvers

    opts = dict(options)
    opts.setdefault("show_progress", bool(opts.pop("verbose", False)))
    if "max_iters" in opts:  # cvxpy's name of the option
        opts["maxiters"] = opts.pop("max_iters")
    kkt = opts.pop("kktsolver", None)
    opts.setdefault("refinement", 1)
    G = sp.vstack([sp.csr_matrix(Gl), Gs], format="coo")
    if G.shape[0] * G.shape[1] <= _CVXOPT_DENSE_MAX:
        # conelp copies G into a dense array at every iteration: a dense G copies faster.
        Gc = cvxopt.matrix(G.toarray())
    else:
        Gc = cvxopt.spmatrix(G.data.tolist(), G.row.tolist(), G.col.tolist(), G.shape)
    h = cvxopt.matrix(np.concatenate([hl, hs]))
    dims = {"l": int(len(hl)), "q": [], "s": [int(s) for s in sizes]}
    cc = cvxopt.matrix(c)
    t0 = time.perf_counter()
    res, iters = None, 0
    if start is not None:
        begin = {"primalstart": {"x": cvxopt.matrix(start["x"]), "s": cvxopt.matrix(start["s"])}}
        warm_opts = {**opts, "maxiters": min(int(opts.get("maxiters", 100)), WARM_MAX_ITERS)}
        try:
            res = solvers.conelp(cc, Gc, h, dims, kktsolver=kkt or "chol", options=warm_opts, **begin)
            iters = res.get("iterations") or 0
            if res["status"] not in ("optimal", "primal infeasible", "dual infeasible"):
                res = None
        except (ArithmeticError, ValueError):
            res = None
    if res is None:
        try:
            try:
                res = solvers.conelp(cc, Gc, h, dims, kktsolver=kkt or "chol", options=opts)
            except (ArithmeticError, ValueError):
                if kkt is not None:
                    raise
                res = solvers.conelp(cc, Gc, h, dims, kktsolver="ldl", options=opts)
        except (ArithmeticError, ValueError) as e:
            raise _fail("CVXOPT", what, f"{e}.") from e
        iters += res.get("iterations") or 0
    t = time.perf_counter() - t0
    st = res["status"]
    if st == "optimal":
        return OPTIMAL, np.array(res["x"]).ravel(), t, iters
    if st == "primal infeasible":
        return "infeasible", None, t, iters
    if st == "dual infeasible":
        return "unbounded", None, t, iters
    # "unknown": stopped at the iteration limit or for lack of progress; cvxpy maps this to a
    # solver error.
    raise _fail("CVXOPT", what, f"status {st!r} after {iters} iterations.")


_SDPA_STATUS = {"pdOPT": OPTIMAL, "pFEAS": OPTIMAL_INACCURATE, "dFEAS": OPTIMAL_INACCURATE,
                "pdFEAS": OPTIMAL_INACCURATE, "pdINF": "infeasible", "pINF_dFEAS": "infeasible",
                "dUNBD": "infeasible", "pFEAS_dINF": "unbounded", "pUNBD": "unbounded"}


@contextlib.contextmanager
def _quiet_stdout(quiet: bool):
    """Send what C code writes to file descriptor 1 to /dev/null (SDPA prints notes there)."""
    if not quiet:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


#: Options of SDPA that differ from its defaults: one thread (no faster on these 28×28 blocks,
#: slower on a shared machine) and accuracies 1e-6 (with SDPA's 1e-7 it stops with "pdFEAS" at
#: the same iterate on the iiwa problem, 5 to 6 digits of γ*).
SDPA_OPTIONS = {"numThreads": 1, "epsilonStar": 1e-6, "epsilonDash": 1e-6}


def _sdpa(c, Gl, hl, Gs, hs, sizes, options, what):
    """SDPA (``sdpap.solve``, CLP form ``A x − b ∈ J``, x free) on the data directly."""
    import sdpap

    opts = {**SDPA_OPTIONS, **options}
    verbose = bool(opts.pop("verbose", False))
    opts.setdefault("print", "display" if verbose else "no")
    A = sp.vstack([sp.csr_matrix(-Gl), -Gs], format="csc")
    b = -np.concatenate([hl, hs])
    K = sdpap.SymCone(f=len(c))
    J = sdpap.SymCone(l=int(len(hl)), s=tuple(int(s) for s in sizes))
    t0 = time.perf_counter()
    with _quiet_stdout(not verbose), warnings.catch_warnings():
        # sdpap's own error estimate calls scipy's sparse eigs on small blocks, which warns
        warnings.filterwarnings("ignore", category=RuntimeWarning, module="sdpap")
        x, _y, info, _ti, _si = sdpap.solve(A, b, np.asarray(c, dtype=float), K, J, opts)
    t = time.perf_counter() - t0
    st = _SDPA_STATUS.get(info["phasevalue"])
    if st is None:
        raise _fail("SDPA", what, f"phase {info['phasevalue']!r}.")
    iters = _si.get("iteration")
    if st in SOLVED:
        return st, np.asarray(x.toarray()).ravel(), t, iters
    return st, None, t, iters


def _via_cvxpy(name):
    def solve(c, Gl, hl, Gs, hs, sizes, options, what):
        """A vectorised cvxpy model of the data (one ``reshape(h − G x)`` per block)."""
        import cvxpy as cp

        x = cp.Variable(len(c))
        cons = [Gl @ x <= hl] if len(hl) else []
        off = 0
        Gs = Gs.tocsr()
        for s in sizes:
            E = cp.reshape(hs[off:off + s * s] - Gs[off:off + s * s] @ x, (s, s), order="F")
            cons.append(0.5 * (E + E.T) >> 0)
            off += s * s
        prob = cp.Problem(cp.Minimize(c @ x), cons)
        t0 = time.perf_counter()
        try:
            prob.solve(solver=name, **options)
        except cp.error.SolverError as e:
            raise _fail(name, what, f"{e}") from e
        st = prob.solver_stats
        t = st.solve_time if st is not None and st.solve_time is not None else time.perf_counter() - t0
        iters = None if st is None else st.num_iters
        status = str(prob.status)
        if status in SOLVED and x.value is not None:
            return status, np.asarray(x.value).ravel(), float(t), iters
        return status, None, float(t), iters
    return solve


_SOLVE = {"CVXOPT": _cvxopt, "SDPA": _sdpa, "CLARABEL": _via_cvxpy("CLARABEL"), "SCS": _via_cvxpy("SCS"),
          "MOSEK": _via_cvxpy("MOSEK")}
