"""`HinfDesign`: the gains, the LMI certificate (Q, L, γ) and how it was found.

`make_design` derives every number of a design from its certificate (K = L Q⁻¹, k, b, the
re-assembled M̄'s largest eigenvalues, the smallest γ the certificate proves, the limits met);
the solve paths and `certificate_design` (a stored certificate) both go through it, so a
result file can be compared with its recomputation field by field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from impedance_synth.core.errors import DimensionError, InputError, InputTypeError
from impedance_synth.design.hinf.limits import ACTIVE_RTOL, Bounds, GainLimits, active_limits
from impedance_synth.design.hinf.lmi import _check_QL, lmi_gammas
from impedance_synth.design.hinf.working_set import WorkingSet, binding_poses
from impedance_synth.opspace.plant import LinearPlant

__all__ = ["HinfDesign", "certificate_design", "check_plants", "gains_of", "make_design"]


@dataclass
class HinfDesign:
    """Outcome of :func:`impedance_synth.design.hinf.synthesize`: the gains, the LMI certificate and how it was found.

    Attributes
    ----------
    structure : str
        "diagonal" (LMI 2) or "full" (LMI 1).
    objective : str
        "feasibility", "min_gamma" or "compliant".
    K : ndarray, shape (N, 2N)
        State feedback ``K = L Q⁻¹`` (eq. (7c)), ``F_c = -K [z_c - z*; ż_c]``.
    k, b : ndarray, shape (N,), or None
        Stiffness ``diag(K1)`` (N/m or N·m/rad) and damping ``diag(K2)`` (N·s/m or N·m·s/rad)
        for structure "diagonal"; ``None`` for "full".
    gamma : float
        The certified LMI bound: the γ in the final LMI (8) that was solved.
    gamma_requested : float or None
        The γ asked for; ``None`` for objective "min_gamma".
    Q : ndarray, shape (2N, 2N), or (n_a, n_a) with a delay
        LMI variable, ``Q = P⁻¹`` of the storage function ``xᵀ P x`` (proof of Theorem 1); with
        ``delay`` = N_d samples, of the storage ``x_aᵀ Q⁻¹ x_a`` of the delayed loop (state x
        and the N_d pending forces, n_a = 2N + N_d·N; :mod:`impedance_synth.design.hinf.delay`).
    L : ndarray, shape (N, 2N), or (N, n_a) with a delay
        LMI variable ``L = K Q`` (with a delay ``[K, 0] Q``).
    status : str
        Status of the final solve, in cvxpy's words ("optimal", "optimal_inaccurate").
    solver : str
        Solver name.
    solve_time : float
        Seconds in the solver calls, summed over all solves, the presolve that sets the first
        scaling included (wall time of CVXOPT's ``conelp`` or SDPA's ``sdpap.solve``; cvxpy's
        ``solver_stats.solve_time`` for the solvers called through cvxpy).
    setup_time : float
        Seconds spent building the conic data (each pose's once) and scaling it, summed over
        all solves.
    margin : float
        The absolute margin ε of the strict inequalities.
    active_limits : list of str
        Gain limits met within ``ACTIVE_RTOL`` (relative), e.g. ``"k_max[1]"`` with
        coordinates numbered from 1, or ``"norm_max"``.
    n_solves : int
        Number of SDPs solved: the rounds of constraint generation, the re-solves against
        round-off and the steps of a bisection (objective "compliant", the min-γ fallback).
    rounds : int
        Rounds of constraint generation over the poses: times a working set was solved and
        every pose checked at the answer (`impedance_synth.design.hinf.working_set`).
    working_set : list of int
        Indices (from 0) of the poses whose LMIs were in the final SDP; every pose when the
        working set grew to all of them or constraint generation was off.
    binding_poses : list of int
        Indices (from 0) of the poses whose LMI is active at the certificate, recomputed from
        ``lmi_max_eig`` (:func:`impedance_synth.design.hinf.working_set.binding_poses`): where
        the design is tight.
    n_poses : int
        Number of linearisations in the LMI.
    labels : list of str
        The plants' labels.
    lmi_max_eig : ndarray, shape (n_poses,)
        Largest eigenvalue of ``M̄(P_i, gamma, Q, L)`` re-assembled with numpy; negative
        when the returned numbers certify the bound.
    gamma_lmi : float
        Smallest γ that the returned ``Q, L`` certify (by Schur complement, :func:`lmi_gamma`);
        ``gamma_lmi < gamma`` for a certified design.
    scale : float or None
        Objective "compliant": the compliance scale s, ``k_j ≤ s k_ref_j`` and
        ``b_j ≤ s b_ref_j``; ``None`` otherwise.
    limits : GainLimits or None
        The limits that were imposed.
    sample_time : float or None
        Sample time h (s) of the zero-order-hold controller the certificate is for; None for
        a continuous-time controller.
    delay : int
        Samples of computational delay of that controller (0: none).
    delay_method : str or None
        With a delay: how the gains were found, "dilated" (the dilated LMI of
        :mod:`impedance_synth.design.hinf.delay`) or "scaled" (the LMI 2 design without delay,
        scaled by ``delay_scale``); the certificate (Q, L) is the same kind either way.
    delay_scale : float or None
        "scaled": the factor of the LMI 2 gains.
    """

    structure: str
    objective: str
    K: np.ndarray
    k: np.ndarray | None
    b: np.ndarray | None
    gamma: float
    gamma_requested: float | None
    Q: np.ndarray
    L: np.ndarray
    status: str
    solver: str
    solve_time: float
    setup_time: float
    margin: float
    active_limits: list[str] = field(default_factory=list)
    n_solves: int = 1
    rounds: int = 1
    working_set: list[int] = field(default_factory=list)
    binding_poses: list[int] = field(default_factory=list)
    n_poses: int = 0
    labels: list[str] = field(default_factory=list)
    lmi_max_eig: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gamma_lmi: float = math.nan
    scale: float | None = None
    limits: GainLimits | None = None
    sample_time: float | None = None
    delay: int = 0
    delay_method: str | None = None
    delay_scale: float | None = None

    @property
    def certified(self) -> bool:
        """True if every re-assembled ``M̄`` is negative definite at ``gamma``."""
        return bool(self.lmi_max_eig.size) and bool(np.all(self.lmi_max_eig < 0.0))

    def summary(self) -> str:
        """A few lines for a terminal."""
        lines = [
            f"H∞ design ({self.structure}, {self.objective}) with {self.solver}: status {self.status}",
            f"  γ = {self.gamma:.6g} (requested {self.gamma_requested}), "
            f"certified by Q, L down to {self.gamma_lmi:.6g}",
        ]
        if self.k is not None:
            lines.append(f"  k = {np.array2string(self.k, precision=4)}")
            lines.append(f"  b = {np.array2string(self.b, precision=4)}")
        else:
            lines.append(f"  ‖K‖₂ = {np.linalg.norm(self.K, 2):.6g}")
        if self.active_limits:
            lines.append(f"  active limits: {', '.join(self.active_limits)}")
        binding = ", ".join(self.labels[i] or str(i + 1) for i in self.binding_poses)
        lines.append(f"  binding poses: {binding or 'none'}; working set {len(self.working_set)} of "
                     f"{self.n_poses} poses after {self.rounds} round(s)")
        lines.append(
            f"  {self.n_solves} solve(s): {self.solve_time:.3f} s in solver, {self.setup_time:.3f} s setup; "
            f"max eig M̄ = {np.max(self.lmi_max_eig):.3g}"
        )
        return "\n".join(lines)


def check_plants(plants) -> list[LinearPlant]:
    if isinstance(plants, LinearPlant):
        plants = [plants]
    try:
        plants = list(plants)
    except TypeError as e:
        raise InputTypeError(f"plants must be a sequence of LinearPlant, got {type(plants).__name__}") from e
    if not plants:
        raise InputError("plants must hold at least one LinearPlant, got an empty sequence")
    for i, P in enumerate(plants):
        if not isinstance(P, LinearPlant):
            raise InputTypeError(f"plants[{i}] must be a LinearPlant, got {type(P).__name__}")
    ref = plants[0]
    dims0 = (ref.n, ref.n_inputs, ref.n_outputs)
    for i, P in enumerate(plants[1:], start=1):
        dims = (P.n, P.n_inputs, P.n_outputs)
        if dims != dims0:
            raise DimensionError(
                f"Incompatible dimensions of plants[{i}] ({P.label or 'unlabelled'}): expected (N, m, p) = "
                f"{dims0} as plants[0], got {dims}"
            )
    return plants


def gains_of(Q: np.ndarray, L: np.ndarray) -> np.ndarray:
    """K = L Q⁻¹, by a linear solve (Q symmetric)."""
    return np.linalg.solve(Q, L.T).T


def certificate_design(plants, *, structure: str, objective: str, Q, L, gamma: float, gamma_requested,
                       status: str, solver: str, margin: float, limits: GainLimits | None = None,
                       sample_time: float | None = None, n_solves: int = 1, rounds: int = 1,
                       working_set=None, delay: int = 0) -> HinfDesign:
    """The `HinfDesign` a stored certificate (Q, L, γ) states, its derived numbers recomputed.

    ``K = L Q⁻¹``, k, b, the re-assembled M̄'s largest eigenvalues, ``gamma_lmi`` and the active
    limits are computed exactly as :func:`impedance_synth.design.hinf.synthesize` computes them for its answer, so a result
    file can be compared with them field by field, and so are the binding poses.  Timings are NaN
    (not known); ``n_solves``, ``rounds`` and ``working_set`` (pose indices from 0; default every
    pose) say how the certificate was found and are taken as given.  With ``delay`` samples,
    (Q, L) is the certificate of the delayed loop, of its augmented size.
    """
    plants = check_plants(plants)
    Q, L = _check_QL(plants[0], Q, L, delay)
    bounds = Bounds.resolve(limits, plants[0].n)
    ws = WorkingSet(len(plants), list(range(len(plants))) if working_set is None else sorted(working_set),
                    rounds=rounds, solves=n_solves)
    return make_design(plants, structure, objective, Q, L, float(gamma), gamma_requested, status, solver, math.nan,
                       math.nan, float(margin), bounds, limits, n_solves=n_solves, sample_time=sample_time,
                       working_set=ws, delay=int(delay))


def make_design(plants, structure, obj, Q, L, g, g_req, status, solver, solve_time, setup_time, margin, bounds,
                limits, *, n_solves, scale=None, sample_time=None, working_set: WorkingSet | None = None,
                delay: int = 0, delay_method: str | None = None, delay_scale: float | None = None) -> HinfDesign:
    K = gains_of(Q, L)
    n = plants[0].n
    if delay:
        K = K[:, :2 * n]  # [K, 0] = L Q⁻¹: the feedback sees x only
    if structure == "diagonal":
        k, b = np.diag(K[:, :n]).copy(), np.diag(K[:, n:]).copy()
    else:
        k = b = None
    ws = WorkingSet(len(plants), list(range(len(plants)))) if working_set is None else working_set
    lam = ws.max_eigs_at(plants, g, Q, L, sample_time, delay)
    if delay:
        # The storage of the delayed loop proves no norm bound on K: the gains are held to it directly.
        active = active_limits(k, b, np.eye(2 * n), K, bounds, ACTIVE_RTOL)
    else:
        active = active_limits(k, b, Q, L, bounds, ACTIVE_RTOL)
    return HinfDesign(
        structure=structure,
        objective=obj,
        K=K,
        k=k,
        b=b,
        gamma=g,
        gamma_requested=g_req,
        Q=Q,
        L=L,
        status=status,
        solver=solver,
        solve_time=solve_time,
        setup_time=setup_time,
        margin=margin,
        active_limits=active,
        n_solves=n_solves,
        rounds=max(ws.rounds, 1),
        working_set=list(ws.active),
        binding_poses=binding_poses(lam),
        n_poses=len(plants),
        labels=[P.label for P in plants],
        lmi_max_eig=lam,
        gamma_lmi=float(np.max(lmi_gammas(plants, Q, L, sample_time=sample_time, delay=delay))),
        scale=scale,
        limits=limits,
        sample_time=sample_time,
        delay=int(delay),
        delay_method=delay_method,
        delay_scale=delay_scale,
    )
