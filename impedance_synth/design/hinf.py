"""H∞ synthesis of stiffness and damping by LMIs (Larby & Forni, §IV-B to §IV-D).

For a set of linearisations ``P_i`` (eq. (7), :class:`~impedance_synth.opspace.plant.LinearPlant`)
the state feedback ``F_c = -K x`` with ``K = L Q⁻¹`` guarantees an L2 gain below γ from the
disturbance ``F_d`` to the weighted output ``y`` at every pose if

    Q ≻ 0,   M̄(P_i, γ, Q, L) ≺ 0   for every i                         (LMI 1, eq. (8))

and, with ``Q11, Q12, Q22, L1, L2`` diagonal, ``Q12 ≺ 0`` and ``L1, L2 ≻ 0`` (LMI 2), the gain
is ``K = [diag(k) diag(b)]`` with ``k, b > 0`` (Lemma 1): a spring–damper controller that keeps
the robot passive (Theorem 1).

γ enters (8) linearly, so the smallest γ is one semidefinite programme, not a bisection.

Everything here is pure math: numpy in, dataclasses out; cvxpy builds and solves the SDP.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np

from impedance_synth.core.validate import as_matrix
from impedance_synth.core.errors import DimensionError, InfeasibleError, InputError, InputTypeError, SolverFailedError
from impedance_synth.opspace.plant import LinearPlant
from impedance_synth.design.sampled import zoh

__all__ = [
    "DEFAULT_SOLVER",
    "DEFAULT_MARGIN",
    "SOLVERS",
    "GainLimits",
    "HinfDesign",
    "synthesize",
    "lmi_matrix",
    "lmi_gamma",
    "certificate_design",
]

#: Solvers that :func:`synthesize` accepts (MOSEK only when installed and licensed).
SOLVERS = ("CLARABEL", "CVXOPT", "SCS", "MOSEK")

# Measured on random well-conditioned 7-DoF plants (N = 7, m = 6, p = 12; Λ with eigenvalues
# in [0.5, 5] kg, T near a selection), LMI 2 with k_max = 2000, b_max = 1000, two CPU cores.
# Seconds in the solver / setup (problem build + cvxpy compilation):
#                         CVXOPT          CLARABEL (default chordal decomposition)
#   fixed γ,  10 poses:   0.14 / 0.03     0.91 / 0.08
#   min γ,    10 poses:   0.57 / 0.05     3.5  / 0.07   γ* +4.6 % above CVXOPT's
#   fixed γ, 100 poses:   1.9  / 0.27     12.6 / 0.53
#   min γ,   100 poses:   8.5  / 0.52     34   / 0.65   γ* +29 % above CVXOPT's
# CVXOPT's γ* is certified (numpy re-check) and CVXOPT certifies infeasibility 0.1 % below it;
# Clarabel stops with "Solved" above the optimum (without chordal decomposition: +0.9 % and
# 6.8 s at 10 poses; with tolerances 1e-11: +0.3 % and 15 s), and near the boundary raises
# NumericalError rather than certifying infeasibility.  On the 2-link arm both agree to 1e-8.
# SCS, min γ at 10 poses: 22 s, "optimal" at +4.5 % with M̄ not negative definite.
DEFAULT_SOLVER = "CVXOPT"

#: Absolute margin ε that turns the strict LMIs into non-strict ones (see :func:`synthesize`).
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

#: How many times the SDP may be solved again with a relative margin.
CERTIFICATE_RETRIES = 2

#: Relative tolerance of the bisection on the compliance scale s (objective "compliant").
COMPLIANT_RTOL = 1e-3

#: Relative tolerance within which a gain counts as sitting on its limit (``active_limits``).
ACTIVE_RTOL = 1e-3

_STRUCTURES = ("diagonal", "full")
_OBJECTIVES = ("feasibility", "min_gamma", "compliant")
_SOLVED = (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
_INFEASIBLE = (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE)


# --------------------------------------------------------------------------------------------
# Gain limits
# --------------------------------------------------------------------------------------------


def _limit_value(name: str, value, *, allow_zero: bool):
    """Validate one limit: None, a float, or a sequence of floats; returns None/float/tuple."""
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    if arr.ndim > 1:
        raise DimensionError(
            f"Incompatible dimensions of {name}: expected a scalar or a vector, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must hold finite numbers, got {arr.tolist()}")
    if allow_zero and np.any(arr < 0):
        raise InputError(f"{name} must be >= 0, got {arr.tolist()}")
    if not allow_zero and np.any(arr <= 0):
        raise InputError(f"{name} must be > 0, got {arr.tolist()}")
    return float(arr) if arr.ndim == 0 else tuple(float(v) for v in arr)


@dataclass(frozen=True)
class GainLimits:
    """Physical bounds on the synthesised gains.

    Each per-coordinate bound is ``None`` (not imposed), one float for every coordinate or a
    sequence of N floats (coordinate j of ``z_c``).  Units follow the coordinate: N/m or
    N·m/rad for stiffness, N·s/m or N·m·s/rad for damping.

    Attributes
    ----------
    k_max, b_max : float or sequence of float or None
        Upper bounds on the stiffness ``k_j`` and damping ``b_j`` (structure "diagonal").
        They are imposed together, through one linear condition per coordinate that bounds
        both (see :func:`synthesize`), so give both or neither.
    k_min, b_min : float or sequence of float or None
        Lower bounds on ``k_j`` and ``b_j`` (structure "diagonal"); ``None`` means 0 (the gains
        are positive anyway).
    norm_max : float or None
        Bound on the spectral norm ``‖K‖₂`` of the whole gain matrix, in the SI units of K.
        Meant for structure "full"; also valid for "diagonal", where
        ``‖K‖₂ = max_j √(k_j² + b_j²)``.
    """

    k_max: float | Sequence[float] | None = None
    b_max: float | Sequence[float] | None = None
    k_min: float | Sequence[float] | None = None
    b_min: float | Sequence[float] | None = None
    norm_max: float | None = None

    def __post_init__(self) -> None:
        for name in ("k_max", "b_max"):
            object.__setattr__(self, name, _limit_value(name, getattr(self, name), allow_zero=False))
        for name in ("k_min", "b_min"):
            object.__setattr__(self, name, _limit_value(name, getattr(self, name), allow_zero=True))
        if self.norm_max is not None:
            nm = _limit_value("norm_max", self.norm_max, allow_zero=False)
            if not isinstance(nm, float):
                raise InputError(f"norm_max must be one number, got {self.norm_max!r}")
            object.__setattr__(self, "norm_max", nm)
        if (self.k_max is None) != (self.b_max is None):
            raise InputError(
                "GainLimits: k_max and b_max must be given together "
                f"(got k_max={self.k_max!r}, b_max={self.b_max!r}); the linear condition of LMI 2 "
                "bounds stiffness and damping of a coordinate at once"
            )

    @property
    def has_elementwise(self) -> bool:
        """True if any of k_max, b_max, k_min, b_min is set."""
        return any(v is not None for v in (self.k_max, self.b_max, self.k_min, self.b_min))

    @property
    def has_upper(self) -> bool:
        """True if k_max and b_max are set."""
        return self.k_max is not None and self.b_max is not None

    def vector(self, name: str, n: int) -> np.ndarray | None:
        """Limit ``name`` as a float array of length ``n`` (``None`` if not set)."""
        value = getattr(self, name)
        if value is None:
            return None
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            return np.full(n, float(arr))
        if arr.shape != (n,):
            raise DimensionError(f"Incompatible dimensions of GainLimits.{name}: expected ({n},), got {arr.shape}")
        return arr.copy()


@dataclass
class _Bounds:
    """GainLimits resolved to arrays of length N."""

    k_max: np.ndarray | None
    b_max: np.ndarray | None
    k_min: np.ndarray
    b_min: np.ndarray
    norm_max: float | None

    @classmethod
    def resolve(cls, limits: GainLimits | None, n: int) -> _Bounds:
        if limits is None:
            return cls(None, None, np.zeros(n), np.zeros(n), None)
        if not isinstance(limits, GainLimits):
            raise InputTypeError(f"limits must be a GainLimits or None, got {type(limits).__name__}")
        k_min = limits.vector("k_min", n)
        b_min = limits.vector("b_min", n)
        out = cls(
            limits.vector("k_max", n),
            limits.vector("b_max", n),
            np.zeros(n) if k_min is None else k_min,
            np.zeros(n) if b_min is None else b_min,
            limits.norm_max,
        )
        if out.k_max is not None:
            for lo, hi, what in ((out.k_min, out.k_max, "k"), (out.b_min, out.b_max, "b")):
                bad = np.flatnonzero(lo > hi)
                if bad.size:
                    j = int(bad[0])
                    raise InputError(
                        f"GainLimits: {what}_min[{j + 1}] = {lo[j]:g} exceeds {what}_max[{j + 1}] = {hi[j]:g}"
                    )
        return out

    @property
    def has_lower(self) -> bool:
        return bool(np.any(self.k_min > 0) or np.any(self.b_min > 0))


# --------------------------------------------------------------------------------------------
# Result
# --------------------------------------------------------------------------------------------


@dataclass
class HinfDesign:
    """Outcome of :func:`synthesize`: the gains, the LMI certificate and how it was found.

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
    Q : ndarray, shape (2N, 2N)
        LMI variable, ``Q = P⁻¹`` of the storage function ``xᵀ P x`` (proof of Theorem 1).
    L : ndarray, shape (N, 2N)
        LMI variable ``L = K Q``.
    status : str
        cvxpy status of the final solve ("optimal", "optimal_inaccurate").
    solver : str
        Solver name.
    solve_time : float
        Seconds inside the solver, summed over all solves (cvxpy's
        ``solver_stats.solve_time``; wall time of ``Problem.solve`` minus compilation when the
        solver does not report it).
    setup_time : float
        Seconds spent building the cvxpy problem and compiling it, summed over all solves.
    margin : float
        The absolute margin ε of the strict inequalities.
    active_limits : list of str
        Gain limits met within ``ACTIVE_RTOL`` (relative), e.g. ``"k_max[1]"`` with
        coordinates numbered from 1, or ``"norm_max"``.
    n_solves : int
        Number of SDPs solved (1 unless the bisection of objective "compliant").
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
    n_poses: int = 0
    labels: list[str] = field(default_factory=list)
    lmi_max_eig: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gamma_lmi: float = math.nan
    scale: float | None = None
    limits: GainLimits | None = None
    sample_time: float | None = None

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
        lines.append(
            f"  {self.n_solves} solve(s): {self.solve_time:.3f} s in solver, {self.setup_time:.3f} s setup; "
            f"max eig M̄ = {np.max(self.lmi_max_eig):.3g}"
        )
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Numpy assembly of the LMI
# --------------------------------------------------------------------------------------------


def _check_QL(plant: LinearPlant, Q, L) -> tuple[np.ndarray, np.ndarray]:
    n = plant.n
    Q = as_matrix("Q", Q, (2 * n, 2 * n))
    L = as_matrix("L", L, (n, 2 * n))
    return Q, L


def _check_gamma_value(gamma) -> float:
    if isinstance(gamma, bool) or not isinstance(gamma, (int, float, np.integer, np.floating)):
        raise InputTypeError(f"gamma must be a number, got {gamma!r}")
    g = float(gamma)
    if not math.isfinite(g) or g <= 0.0:
        raise InputError(f"gamma must be a positive finite number, got {g!r}")
    return g


def lmi_matrix(plant: LinearPlant, gamma: float, Q, L, *, sample_time: float | None = None) -> np.ndarray:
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

    Returns
    -------
    ndarray, shape (2N + m + p, 2N + m + p), or (4N + m + p, 4N + m + p) with a sample time
        Continuous time: ``[[Q Aᵀ − Lᵀ B1ᵀ + A Q − B1 L, B2, Q Cᵀ], [B2ᵀ, −γI, 0], [C Q, 0, −γI]]``;
        with a sample time: ``−M_d`` (below).  In both cases ``≺ 0`` certifies the bound;
        symmetric when Q is.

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
    """
    g = _check_gamma_value(gamma)
    Q, L = _check_QL(plant, Q, L)
    m, p = plant.n_inputs, plant.n_outputs
    if sample_time is not None:
        d = zoh(plant, sample_time)
        X = d.Phi @ Q - d.G1 @ L
        CQ = plant.C @ Q
        n2 = Q.shape[0]
        Md = np.block(
            [
                [Q, X, d.G2, np.zeros((n2, p))],
                [X.T, Q, np.zeros((n2, m)), CQ.T],
                [d.G2.T, np.zeros((m, n2)), g * np.eye(m), np.zeros((m, p))],
                [np.zeros((p, n2)), CQ, np.zeros((p, m)), g * np.eye(p)],
            ]
        )
        return -Md
    A, B1, B2, C = plant.A, plant.B1, plant.B2, plant.C
    S = A @ Q - B1 @ L
    CQ = C @ Q
    return np.block(
        [
            [S + S.T, B2, CQ.T],
            [B2.T, -g * np.eye(m), np.zeros((m, p))],
            [CQ, np.zeros((p, m)), -g * np.eye(p)],
        ]
    )


def lmi_gamma(plant: LinearPlant, Q, L, *, sample_time: float | None = None) -> float:
    """Smallest γ for which given ``Q, L`` satisfy ``M̄(P, γ, Q, L) ≺ 0`` (eq. (8)).

    With ``X = Q Aᵀ − Lᵀ B1ᵀ + A Q − B1 L`` and ``G = [B2, Q Cᵀ]``, the Schur complement of the
    ``−γI`` block gives ``M̄ ≺ 0  ⇔  X ≺ 0  and  γ > λ_max(Gᵀ (−X)⁻¹ G)``, so the returned value
    is the infimum (not attained) of the certified γ.  With a sample time the same holds for
    ``M_d`` of :func:`lmi_matrix` with ``−X`` replaced by ``W = [[Q, ΦQ − Γ1L], [·ᵀ, Q]]`` and
    ``G = [[Γ2, 0], [0, QCᵀ]]``.

    Parameters
    ----------
    plant : LinearPlant
        Linearisation, eq. (7).
    Q : array_like, shape (2N, 2N)
    L : array_like, shape (N, 2N)
    sample_time : float, optional
        Sample time h (s) of a zero-order-hold controller.

    Returns
    -------
    float
        ``λ_max(Gᵀ (−X)⁻¹ G)``, or ``inf`` when ``X`` is not negative definite.
    """
    Q, L = _check_QL(plant, Q, L)
    if sample_time is not None:
        d = zoh(plant, sample_time)
        X = d.Phi @ Q - d.G1 @ L
        Qs = 0.5 * (Q + Q.T)
        W = np.block([[Qs, X], [X.T, Qs]])
        n2, m, p = Q.shape[0], plant.n_inputs, plant.n_outputs
        G = np.block([[d.G2, np.zeros((n2, p))], [np.zeros((n2, m)), Qs @ plant.C.T]])
        negX = W
    else:
        S = plant.A @ Q - plant.B1 @ L
        X = 0.5 * ((S + S.T) + (S + S.T).T)
        negX = -X
        G = np.hstack([plant.B2, Q @ plant.C.T])
    try:
        U = np.linalg.cholesky(negX)  # -X = U Uᵀ
    except np.linalg.LinAlgError:
        return math.inf
    Y = np.linalg.solve(U, G)  # Gᵀ(−X)⁻¹G = YᵀY
    return float(np.linalg.norm(Y, 2) ** 2)


# --------------------------------------------------------------------------------------------
# Validation of synthesize's inputs
# --------------------------------------------------------------------------------------------


def _check_plants(plants) -> list[LinearPlant]:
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


def _resolve_solver(solver) -> str:
    if solver is None:
        name = DEFAULT_SOLVER
    elif isinstance(solver, str):
        name = solver.upper()
    else:
        raise InputTypeError(f"solver must be a string, one of {SOLVERS}, got {solver!r}")
    if name not in SOLVERS:
        raise InputError(f"Unknown solver {solver!r}: expected one of {SOLVERS} (case-insensitive)")
    installed = cp.installed_solvers()
    if name not in installed:
        raise InputError(f"solver {name!r} is not installed; cvxpy.installed_solvers() = {installed}")
    return name


def _resolve_problem(gamma, objective, structure, bounds: _Bounds, sampled: bool = False) -> tuple[float | None, str]:
    if structure not in _STRUCTURES:
        raise InputError(f"structure must be one of {_STRUCTURES}, got {structure!r}")
    if isinstance(gamma, str):
        if gamma.lower() != "minimize":
            raise InputError(f"gamma must be a positive number or 'minimize', got {gamma!r}")
        if objective not in (None, "min_gamma"):
            raise InputError(f"gamma='minimize' goes with objective 'min_gamma', got objective={objective!r}")
        g, obj = None, "min_gamma"
    else:
        g = _check_gamma_value(gamma)
        obj = "feasibility" if objective is None else objective
        if obj not in _OBJECTIVES:
            raise InputError(f"objective must be one of {_OBJECTIVES}, got {objective!r}")
        if obj == "min_gamma":
            raise InputError(f"objective 'min_gamma' needs gamma='minimize', got gamma={gamma!r}")
    if structure == "full":
        if bounds.k_max is not None or bounds.has_lower:
            raise InputError(
                "gain limits k_max, b_max, k_min, b_min apply to structure 'diagonal'; "
                "for structure 'full' bound the gains with GainLimits(norm_max=...)"
            )
        if obj == "compliant":
            raise InputError("objective 'compliant' needs structure 'diagonal' (it bounds k and b per coordinate)")
    if obj == "min_gamma":
        bounded = bounds.norm_max is not None or (structure == "diagonal" and bounds.k_max is not None)
        # Sampled, large gains destabilise the held loop, so the smallest γ is finite without limits.
        if not bounded and not sampled:
            need = "GainLimits(k_max=..., b_max=...) or GainLimits(norm_max=...)" if structure == "diagonal" else (
                "GainLimits(norm_max=...)"
            )
            raise InputError(
                "gamma='minimize' needs gain limits: without gain_limits the infimum of γ is 0, reached only "
                f"with infinite gains; pass limits={need}"
            )
    return g, obj


# --------------------------------------------------------------------------------------------
# The cvxpy problem
# --------------------------------------------------------------------------------------------


@dataclass
class _Sdp:
    """A built cvxpy problem and handles on its variables."""

    problem: cp.Problem
    Q: cp.Expression
    L: cp.Expression
    gamma: cp.Expression | float
    scale: cp.Parameter | None
    build_time: float


def _build(plants, structure, gamma, bounds: _Bounds, margin, *, compliant_ref=None, lmi_margin=None,
           sample_time=None) -> _Sdp:
    """Build LMI 1 or LMI 2 for every plant; ``gamma=None`` makes γ a variable to minimise.

    ``lmi_margin`` (default ``margin``) is the margin of the M̄ blocks alone; with
    ``sample_time`` the M̄ blocks are the sampled-data ones of :func:`lmi_matrix`.
    """
    t0 = time.perf_counter()
    n = plants[0].n
    m, p = plants[0].n_inputs, plants[0].n_outputs
    eps = float(margin)
    cons: list[cp.Constraint] = []

    if structure == "diagonal":
        q11, q12, q22 = cp.Variable(n, name="q11"), cp.Variable(n, name="q12"), cp.Variable(n, name="q22")
        l1, l2 = cp.Variable(n, name="l1"), cp.Variable(n, name="l2")
        Q = cp.bmat([[cp.diag(q11), cp.diag(q12)], [cp.diag(q12), cp.diag(q22)]])
        L = cp.hstack([cp.diag(l1), cp.diag(l2)])
        # Q ≻ 0 is, after a permutation, N blocks [[q11_j, q12_j], [q12_j, q22_j]] ≻ 0.
        cons += [Q >> eps * np.eye(2 * n), q12 <= -eps, l1 >= eps, l2 >= eps]
        if bounds.k_max is not None:
            # [k_max_j, b_max_j] Q_j − [l1_j, l2_j] ≥ 0  ⇒  k_j ≤ k_max_j, b_j ≤ b_max_j.
            cons += [
                cp.multiply(bounds.k_max, q11) + cp.multiply(bounds.b_max, q12) - l1 >= 0,
                cp.multiply(bounds.k_max, q12) + cp.multiply(bounds.b_max, q22) - l2 >= 0,
            ]
        if bounds.has_lower:
            # [l1_j, l2_j] − [k_min_j, b_min_j] Q_j ≥ 0  ⇒  k_j ≥ k_min_j, b_j ≥ b_min_j.
            cons += [
                l1 - cp.multiply(bounds.k_min, q11) - cp.multiply(bounds.b_min, q12) >= 0,
                l2 - cp.multiply(bounds.k_min, q12) - cp.multiply(bounds.b_min, q22) >= 0,
            ]
        scale = None
        if compliant_ref is not None:
            k_ref, b_ref = compliant_ref
            scale = cp.Parameter(nonneg=True, name="s")
            cons += [
                scale * (cp.multiply(k_ref, q11) + cp.multiply(b_ref, q12)) - l1 >= 0,
                scale * (cp.multiply(k_ref, q12) + cp.multiply(b_ref, q22)) - l2 >= 0,
            ]
    else:
        Q = cp.Variable((2 * n, 2 * n), symmetric=True, name="Q")
        L = cp.Variable((n, 2 * n), name="L")
        cons += [Q >> eps * np.eye(2 * n)]
        scale = None

    if bounds.norm_max is not None:
        # Q ⪰ αI and ‖L‖₂ ≤ norm_max·α  ⇒  ‖K‖₂ = ‖L Q⁻¹‖₂ ≤ ‖L‖₂ / λ_min(Q) ≤ norm_max;
        # ‖L‖₂ ≤ t  ⇔  [[t I, L], [Lᵀ, t I]] ⪰ 0.
        alpha = cp.Variable(nonneg=True, name="alpha")
        t = bounds.norm_max * alpha
        cons += [
            Q >> alpha * np.eye(2 * n),
            cp.bmat([[t * np.eye(n), L], [L.T, t * np.eye(2 * n)]]) >> 0,
        ]

    if gamma is None:
        g = cp.Variable(nonneg=True, name="gamma")
        objective = cp.Minimize(g)
    else:
        g = float(gamma)
        objective = cp.Minimize(0)

    I_m, I_p, Z_mp = np.eye(m), np.eye(p), np.zeros((m, p))
    if sample_time is not None:
        cons += _sampled_blocks(plants, Q, L, g, sample_time, eps if lmi_margin is None else float(lmi_margin))
        problem = cp.Problem(objective, cons)
        return _Sdp(problem, Q, L, g, scale, time.perf_counter() - t0)
    big = 2 * n + m + p
    neg_eps = -(eps if lmi_margin is None else float(lmi_margin)) * np.eye(big)
    # A Q is shared between plants with the same A (A = [[0, I], [0, 0]] for every pose of eq. (7)).
    AQ_cache: dict[bytes, cp.Expression] = {}
    for P in plants:
        key = P.A.tobytes()
        if key not in AQ_cache:
            AQ_cache[key] = P.A @ Q
        S = AQ_cache[key] - P.B1 @ L
        CQ = P.C @ Q
        Mbar = cp.bmat(
            [
                [S + S.T, P.B2, CQ.T],
                [P.B2.T, -g * I_m, Z_mp],
                [CQ, Z_mp.T, -g * I_p],
            ]
        )
        cons.append(Mbar << neg_eps)

    problem = cp.Problem(objective, cons)
    return _Sdp(problem, Q, L, g, scale, time.perf_counter() - t0)


def _sampled_blocks(plants, Q, L, g, h: float, margin: float) -> list[cp.Constraint]:
    """``M_d(P_i) ⪰ margin·I`` for every plant (the sampled-data LMI of :func:`lmi_matrix`)."""
    n = plants[0].n
    m, p = plants[0].n_inputs, plants[0].n_outputs
    n2 = 2 * n
    big = 2 * n2 + m + p
    cons = []
    for P in plants:
        d = zoh(P, h)
        X = d.Phi @ Q - d.G1 @ L
        CQ = P.C @ Q
        Md = cp.bmat(
            [
                [Q, X, d.G2, np.zeros((n2, p))],
                [X.T, Q, np.zeros((n2, m)), CQ.T],
                [d.G2.T, np.zeros((m, n2)), g * np.eye(m), np.zeros((m, p))],
                [np.zeros((p, n2)), CQ, np.zeros((p, m)), g * np.eye(p)],
            ]
        )
        cons.append(Md >> margin * np.eye(big))
    return cons


@dataclass
class _Outcome:
    status: str
    solve_time: float
    compile_time: float


def _solve_once(sdp: _Sdp, solver: str, options: dict) -> tuple[float, float]:
    """Call ``Problem.solve``; return (solve_time, compile_time) in seconds."""
    t0 = time.perf_counter()
    sdp.problem.solve(solver=solver, **options)
    wall = time.perf_counter() - t0
    compile_time = sdp.problem.compilation_time
    compile_time = 0.0 if compile_time is None else float(compile_time)
    st = sdp.problem.solver_stats
    solve_time = st.solve_time if st is not None and st.solve_time is not None else max(wall - compile_time, 0.0)
    return float(solve_time), compile_time


def _run(sdp: _Sdp, solver: str, options: dict, what: str) -> _Outcome:
    """Solve; map cvxpy's SolverError to SolverFailedError (the status is data otherwise).

    CVXOPT's default KKT solver (Cholesky) sometimes stops with "singular KKT matrix" on
    LMI 1, whose constraint map is nearly rank-deficient (with one pose, ``L2 → L2 + Λ S``
    with S skew leaves M̄ unchanged); when the caller did not choose a ``kktsolver``, the solve
    is repeated once with CVXOPT's QR-based one, about 1.3× slower on LMI 2 at 7 DoF.
    """
    solve_time = compile_time = 0.0
    try:
        try:
            solve_time, compile_time = _solve_once(sdp, solver, options)
        except cp.error.SolverError:
            if solver != "CVXOPT" or "kktsolver" in options:
                raise
            solve_time, compile_time = _solve_once(sdp, solver, {**options, "kktsolver": "qr"})
    except cp.error.SolverError as e:
        raise SolverFailedError(
            f"{solver} stopped without an answer on {what}: {e} Near the feasibility boundary this is "
            "usually numerical trouble rather than a certificate of infeasibility; try another solver "
            f"(one of {SOLVERS}) or a γ further from the boundary"
        ) from e
    return _Outcome(str(sdp.problem.status), solve_time, compile_time)


def _values(sdp: _Sdp) -> tuple[np.ndarray, np.ndarray, float]:
    Q = np.asarray(sdp.Q.value, dtype=float)
    L = np.asarray(sdp.L.value, dtype=float)
    Q = 0.5 * (Q + Q.T)
    g = float(sdp.gamma.value) if isinstance(sdp.gamma, cp.Expression) else float(sdp.gamma)
    return Q, L, g


def _gains(Q: np.ndarray, L: np.ndarray) -> np.ndarray:
    """K = L Q⁻¹, by a linear solve (Q symmetric)."""
    return np.linalg.solve(Q, L.T).T


def _max_eigs(plants, gamma, Q, L, sample_time=None) -> np.ndarray:
    out = np.empty(len(plants))
    for i, P in enumerate(plants):
        M = lmi_matrix(P, gamma, Q, L, sample_time=sample_time)
        out[i] = np.linalg.eigvalsh(0.5 * (M + M.T))[-1]
    return out


def jacobi_scaled(M: np.ndarray) -> np.ndarray:
    """``S M S`` with ``S = diag(|M_ii|)^(−1/2)`` (entries with a zero diagonal left unscaled)."""
    d = np.sqrt(np.abs(np.diag(M)))
    d[d == 0.0] = 1.0
    return M / np.outer(d, d)


def _certified_robustly(plants, gamma, Q, L, sample_time=None) -> bool:
    """λ_max(S M̄_i S) ≤ −CERTIFICATE_RTOL·‖S M̄_i S‖₂ at every pose (see CERTIFICATE_RTOL)."""
    for P in plants:
        Ms = jacobi_scaled(lmi_matrix(P, gamma, Q, L, sample_time=sample_time))
        lam = np.linalg.eigvalsh(0.5 * (Ms + Ms.T))
        if lam[-1] > -CERTIFICATE_RTOL * float(np.max(np.abs(lam))):
            return False
    return True


def _robust_margin(plants, gamma, Q, L, sample_time=None) -> float:
    """An absolute margin large against round-off at this scale: CERTIFICATE_RTOL·max_i ‖M̄_i‖₂."""
    return CERTIFICATE_RTOL * max(
        float(np.linalg.norm(lmi_matrix(P, gamma, Q, L, sample_time=sample_time), 2)) for P in plants)


def _active_limits(k, b, Q, L, bounds: _Bounds, rtol: float) -> list[str]:
    """Limits met within ``rtol``: elementwise ones by the gains themselves, ``norm_max`` by
    the bound that the LMI proves, ``‖L‖₂ / λ_min(Q)`` (``‖K‖₂`` itself may stay below it)."""
    active: list[str] = []
    if k is not None:
        n = k.size
        for j in range(n):
            if bounds.k_max is not None and k[j] >= bounds.k_max[j] * (1.0 - rtol):
                active.append(f"k_max[{j + 1}]")
            if bounds.b_max is not None and b[j] >= bounds.b_max[j] * (1.0 - rtol):
                active.append(f"b_max[{j + 1}]")
            if bounds.k_min[j] > 0 and k[j] <= bounds.k_min[j] * (1.0 + rtol):
                active.append(f"k_min[{j + 1}]")
            if bounds.b_min[j] > 0 and b[j] <= bounds.b_min[j] * (1.0 + rtol):
                active.append(f"b_min[{j + 1}]")
    if bounds.norm_max is not None and (
        np.linalg.norm(L, 2) / np.linalg.eigvalsh(Q)[0] >= bounds.norm_max * (1.0 - rtol)
    ):
        active.append("norm_max")
    return active


def _gamma_text(gamma) -> str:
    return "γ minimised" if gamma is None else f"γ = {gamma:g}"


# --------------------------------------------------------------------------------------------
# synthesize
# --------------------------------------------------------------------------------------------


def synthesize(
    plants: Sequence[LinearPlant] | LinearPlant,
    gamma: float | str,
    *,
    structure: str = "diagonal",
    objective: str | None = None,
    limits: GainLimits | None = None,
    margin: float = DEFAULT_MARGIN,
    solver: str | None = None,
    solver_options: dict | None = None,
    sample_time: float | None = None,
) -> HinfDesign:
    """Synthesise a state feedback ``K = L Q⁻¹`` with L2 gain below γ at every pose.

    Larby & Forni, LMI 1 (structure "full", §IV-B) and LMI 2 (structure "diagonal", §IV-C),
    both built on ``M̄`` of eq. (8).  With "diagonal", ``K = [diag(k) diag(b)]`` with
    ``k, b > 0`` (Lemma 1), i.e. the spring–damper controller (3), passive by Theorem 1.

    Parameters
    ----------
    plants : sequence of LinearPlant, or one LinearPlant
        Linearisations ``P_i`` (eq. (7)), all with the same N, m and p.
    gamma : float or "minimize"
        Bound γ > 0 on the L2 gain from ``F_d`` to ``y`` (same units as ``y / F_d``), or
        ``"minimize"`` to find the smallest γ; that needs gain limits.
    structure : {"diagonal", "full"}
        LMI 2 (diagonal, positive k and b) or LMI 1 (any K).
    objective : {"feasibility", "compliant", "min_gamma"}, optional
        With a float γ: "feasibility" (default) returns the solver's feasible point;
        "compliant" returns the smallest gains that meet γ (below).  With
        ``gamma="minimize"``: "min_gamma" (the default there).
    limits : GainLimits, optional
        Physical bounds on the gains (below).
    margin : float
        Absolute margin ε ≥ 0 of the strict inequalities (below).
    solver : {"CVXOPT", "CLARABEL", "SCS", "MOSEK"}, optional
        Case-insensitive; default :data:`DEFAULT_SOLVER`.  MOSEK only when installed.
    solver_options : dict, optional
        Keyword arguments passed to ``cvxpy.Problem.solve``.
    sample_time : float, optional
        Sample time h = 1 / control rate (s) of a digital controller that holds ``F_c`` over
        each period.  Given, every pose's M̄ is the sampled-data LMI of :func:`lmi_matrix`
        (discrete bounded-real lemma of the zero-order-hold plant): the design is then stable
        at that rate with discrete ℓ2 gain below γ at every pose, the structure and the
        gain limits unchanged.  ``gamma="minimize"`` needs no gain limits then.

    Returns
    -------
    HinfDesign
        Gains, certificate ``(Q, L, γ)``, status, timings and the limits met.

    Raises
    ------
    InfeasibleError
        The solver certified that no ``Q, L`` exist (status "infeasible" or
        "infeasible_inaccurate"); the message names the solver and γ, and says what binds
        (``diagnosis``, from :func:`_diagnose`): the smallest γ reachable under the same
        limits and rate, the poses whose M̄ is violated most there at the requested γ, and the
        limits active there.
    SolverFailedError
        The solver stopped without an answer (cvxpy ``SolverError``, e.g. Clarabel's
        ``NumericalError`` near the boundary of feasibility).  This is not read as
        infeasibility: no certificate exists, and a different solver often decides the case.
    ValueError, DimensionError, TypeError
        Invalid input, named in the message.

    Notes
    -----
    **Strict inequalities.**  Solvers handle only non-strict LMIs, so the strict ones are
    imposed with an absolute margin ε: ``M̄(P_i, γ, Q, L) ⪯ −εI``, ``Q ⪰ εI``,
    ``Q12 ⪯ −εI`` (diagonal) and ``L1, L2 ≥ ε`` elementwise.  Q and L are not normalised
    (M̄ is affine, not homogeneous, in (Q, L) because of the constant ``B2`` and ``−γI``
    blocks), so ε is absolute and compares with the size of the solution: ``Q = P⁻¹`` is the
    inverse of the storage matrix and ``L = K Q``.  On the paper's 2-link problem (three
    poses, γ = 0.1…10 and min γ) and on random 7-DoF plants shaped like the paper's iiwa
    example (N = 7, m = 6, p = 12) the smallest entries of ``λ(Q)``, ``|Q12|`` and ``L`` at the solutions are
    1e-5 or more and the solvers' feasibility tolerances 1e-8 or below; ε = 1e-6
    (:data:`DEFAULT_MARGIN`) sits between the two, so the returned point is strictly feasible
    by a margin that numpy resolves, while min γ moves by about ε (measured: +0.03 % at
    γ* ≈ 0.011 for the 2-link arm, +0.08 % at γ* ≈ 0.0017 for random 7-DoF plants).  With
    ε = 0 the solvers return points on the boundary that the numpy re-check rejects.  For
    problems scaled very differently (e.g. γ below 1e-4) pass a margin well below the
    expected γ, ``|Q12|`` and ``L``.

    **Gain limits, structure "diagonal".**  For coordinate j write the 2×2 block
    ``Q_j = [[q11_j, q12_j], [q12_j, q22_j]]`` (Q is, after a permutation, ``blkdiag(Q_j)``)
    and ``l_j = [l1_j, l2_j]``, so that ``[k_j, b_j] Q_j = l_j``.  ``Q_j ≻ 0`` and
    ``q12_j < 0`` make ``Q_j⁻¹ = (1/det Q_j) [[q22_j, −q12_j], [−q12_j, q11_j]]`` entrywise
    positive.  Hence the *linear* constraints

        ``r_j = [k_max_j, b_max_j] Q_j − l_j ≥ 0``  (elementwise)

    imply ``[k_max_j, b_max_j] − [k_j, b_j] = r_j Q_j⁻¹ ≥ 0``, i.e. ``k_j ≤ k_max_j`` and
    ``b_j ≤ b_max_j``; likewise ``l_j − [k_min_j, b_min_j] Q_j ≥ 0`` implies
    ``k_j ≥ k_min_j`` and ``b_j ≥ b_min_j``.  The condition is sufficient, not necessary
    (it asks for both gains of a coordinate at once, so k_max and b_max go together), uses
    the limits in their physical units and has no tuning parameter.  A limit that is None is
    not imposed (k_min, b_min None mean 0).

    **Gain limits, norm bound.**  With a scalar α, ``Q ⪰ αI`` and ``‖L‖₂ ≤ norm_max·α``
    (jointly convex) imply ``‖K‖₂ ≤ ‖L‖₂ ‖Q⁻¹‖₂ ≤ norm_max``.  Valid for both structures.

    **Minimum γ.**  γ is a variable and the objective is ``min γ``: one SDP.  Without gain
    limits the infimum is 0 (infinite gains), so "min_gamma" requires k_max and b_max
    (diagonal) or norm_max.

    **Most compliant gains** (objective "compliant", structure "diagonal").  Minimise s with
    ``k_j ≤ s k_ref_j`` and ``b_j ≤ s b_ref_j`` for every j, where
    ``(k_ref, b_ref) = (k_max, b_max)`` when limits are given (then s ≤ 1) and 1 N/m,
    1 N·s/m (SI units) otherwise.  Through the linear condition above this is bilinear in s and
    Q, so s is bisected geometrically: each step is a feasibility SDP with s a
    ``cvxpy.Parameter`` (the problem is DPP and is compiled once), a bracket is found by
    factors of 10, and the bisection stops when ``s_hi / s_lo − 1 ≤ COMPLIANT_RTOL``.  A step
    counts as feasible only when the solver returns a solution *and* the numpy re-assembly of
    every ``M̄`` is negative definite; a step the solver cannot decide counts as infeasible,
    so the returned design (at the smallest feasible s found) is always certified.

    **Solvers.**  CVXOPT (default) was the fastest and the most accurate on this problem
    class, and it certifies infeasibility near the boundary (see :data:`DEFAULT_SOLVER`).  When
    its Cholesky KKT solver stops ("singular KKT matrix", seen on LMI 1) and no ``kktsolver``
    was given, the solve is repeated once with ``kktsolver="qr"``.  LMI 1 over poses that
    share one Λ (e.g. a single pose) without a norm bound has a line of solutions
    (``L2 → L2 + Λ S`` with S skew leaves every M̄ unchanged); CVXOPT fails on such a
    rank-deficient problem, use CLARABEL there.

    **Status.**  "optimal" is returned silently, "optimal_inaccurate" is returned with a
    ``RuntimeWarning`` and the status stored in the design; a ``RuntimeWarning`` is also issued
    when the numpy re-assembly of M̄ is not negative definite at γ (``design.certified`` is
    False).  Check designs independently with
    :func:`impedance_synth.analysis.certificates.verify_design`.

    References
    ----------
    Larby & Forni, "A Passivity Preserving H∞ Synthesis Technique for Robot Control",
    eqs. (7), (8), LMI 1, LMI 2, Lemma 1, Theorem 1.
    """
    plants = _check_plants(plants)
    n = plants[0].n
    bounds = _Bounds.resolve(limits, n)
    if sample_time is not None:
        sample_time = float(sample_time)
        if not (math.isfinite(sample_time) and sample_time > 0.0):
            raise InputError(f"sample_time must be a positive number of seconds, got {sample_time!r}")
    g_req, obj = _resolve_problem(gamma, objective, structure, bounds, sampled=sample_time is not None)
    margin = float(margin)
    if not math.isfinite(margin) or margin < 0.0:
        raise InputError(f"margin must be a finite number >= 0, got {margin!r}")
    if g_req is not None and margin >= g_req:
        raise InputError(f"margin = {margin:g} must be below gamma = {g_req:g} (M̄ has a −γI block)")
    name = _resolve_solver(solver)
    options = dict(solver_options or {})
    options.setdefault("verbose", False)

    h = sample_time
    try:
        if obj == "compliant":
            return _compliant(plants, g_req, bounds, limits, margin, name, options, h)
        if obj == "min_gamma":
            return _min_gamma(plants, structure, bounds, limits, margin, name, options, h)
        return _solve_direct(plants, structure, obj, g_req, bounds, limits, margin, name, options, h)
    except InfeasibleError as e:
        if g_req is None or e.diagnosis is not None:
            raise
        diag = _diagnose(plants, structure, g_req, bounds, margin, name, options, h)
        raise InfeasibleError(f"{e} {diag['text']}", status=e.status, solver=e.solver, diagnosis=diag) from None


#: Relative accuracy of the γ bisection that replaces the direct min-γ SDP when a solver stops on it.
GAMMA_BISECTION_RTOL = 1e-3


def _min_gamma(plants, structure, bounds, limits, margin, name, options, h, *, start: float = 1.0) -> HinfDesign:
    """min γ in one SDP; if the solver stops on it, a geometric bisection on γ instead.

    Sampled at a fixed rate without gain limits, the smallest γ sits where the gains are at the
    edge of the held loop's stability, and the γ-minimising SDP is badly scaled there (measured:
    CVXOPT and Clarabel both stop on the iiwa 14 problem at 1 kHz).  Feasibility SDPs at fixed γ
    are well posed and CVXOPT certifies their infeasibility, so γ is then bracketed by factors
    of 10 from ``start`` and bisected to ``GAMMA_BISECTION_RTOL``; the design returned is the
    one at the smallest feasible γ found, so it is certified.
    """
    try:
        return _solve_direct(plants, structure, "min_gamma", None, bounds, limits, margin, name, options, h)
    except SolverFailedError:
        pass
    n_solves = 0
    best: HinfDesign | None = None

    def feasible(g: float) -> bool:
        nonlocal best, n_solves
        n_solves += 1
        try:
            d = _solve_direct(plants, structure, "feasibility", g, bounds, limits, margin, name, options, h)
        except (InfeasibleError, SolverFailedError):
            return False
        if not d.certified:
            return False
        if best is None or g < best.gamma:
            best = d
        return True

    if not _geometric_search(feasible, float(start), GAMMA_BISECTION_RTOL, cap=1e12):
        raise InfeasibleError(f"no γ below 1e12 is certified{_rate_text(h)} ({name})", solver=name)
    best.objective = "min_gamma"
    best.gamma_requested = None
    best.n_solves = n_solves
    return best


def _geometric_search(feasible, start: float, rtol: float, *, cap: float, floor: float = 1e-12) -> bool:
    """Bracket the threshold of a monotone test by factors of 10 from ``start``, then bisect it.

    ``feasible(x)`` is True above a threshold and False below it; the caller records the
    best feasible point it sees.  Downward the bracket stops below ``floor``; upward, past
    ``cap`` the search gives up and returns False (nothing feasible up to ``cap``).  The
    bisection is geometric and stops when ``hi / lo − 1 ≤ rtol``.
    """
    lo = hi = start
    if feasible(hi):
        lo = hi / 10.0
        while feasible(lo):
            hi, lo = lo, lo / 10.0
            if lo < floor:
                break
    else:
        lo, hi = hi, hi * 10.0
        while hi <= cap and not feasible(hi):
            lo, hi = hi, hi * 10.0
        if hi > cap:
            return False
    while hi / lo - 1.0 > rtol:
        mid = math.sqrt(hi * lo)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return True


def _rate_text(h) -> str:
    return "" if h is None else f", sampled at {1.0 / h:g} Hz"


def _solve_direct(plants, structure, obj, g_req, bounds, limits, margin, name, options, h) -> HinfDesign:
    """One SDP (fixed γ or min γ), solved again with a relative margin if round-off needs it."""
    what = (f"{'LMI 2' if structure == 'diagonal' else 'LMI 1'} with {len(plants)} pose(s), "
            f"{_gamma_text(g_req)}{_rate_text(h)}")
    lmi_margin = margin
    solve_time = setup_time = 0.0
    for n_solves in range(1, 2 + CERTIFICATE_RETRIES):
        sdp = _build(plants, structure, g_req, bounds, margin, lmi_margin=lmi_margin, sample_time=h)
        out = _run(sdp, name, options, what)
        solve_time += out.solve_time
        setup_time += sdp.build_time + out.compile_time
        if out.status in _INFEASIBLE:
            raise InfeasibleError(
                f"{what} is infeasible ({name} status {out.status!r}).", status="infeasible", solver=name
            )
        if out.status not in _SOLVED:
            raise SolverFailedError(f"{name} returned status {out.status!r} on {what}")
        Q, L, g = _values(sdp)
        if _certified_robustly(plants, g, Q, L, h):
            break
        # The certificate is within round-off: solve again with a margin relative to ‖M̄‖.
        lmi_margin = 2.0 * _robust_margin(plants, g, Q, L, h)
    if out.status == cp.OPTIMAL_INACCURATE:
        warnings.warn(f"{name} returned 'optimal_inaccurate' on {what}; re-check the design", RuntimeWarning,
                      stacklevel=2)
    design = _design(
        plants, structure, obj, Q, L, g, g_req, out.status, name, solve_time,
        setup_time, lmi_margin, bounds, limits, n_solves=n_solves, sample_time=h,
    )
    if not design.certified:
        warnings.warn(
            f"{name} returned status {out.status!r} on {what}, but the re-assembled M̄ has eigenvalue "
            f"{np.max(design.lmi_max_eig):.3g} >= 0: the numbers do not certify γ = {g:.6g}; "
            "try another solver", RuntimeWarning, stacklevel=2,
        )
    return design


def certificate_design(plants, *, structure: str, objective: str, Q, L, gamma: float, gamma_requested,
                       status: str, solver: str, margin: float, limits: GainLimits | None = None,
                       sample_time: float | None = None, n_solves: int = 1) -> HinfDesign:
    """The `HinfDesign` a stored certificate (Q, L, γ) states, its derived numbers recomputed.

    ``K = L Q⁻¹``, k, b, the re-assembled M̄'s largest eigenvalues, ``gamma_lmi`` and the active
    limits are computed exactly as :func:`synthesize` computes them for its answer, so a result
    file can be compared with them field by field.  Timings are NaN (not known).
    """
    plants = _check_plants(plants)
    Q = as_matrix("Q", Q, (2 * plants[0].n, 2 * plants[0].n))
    L = as_matrix("L", L, (plants[0].n, 2 * plants[0].n))
    bounds = _Bounds.resolve(limits, plants[0].n)
    return _design(plants, structure, objective, Q, L, float(gamma), gamma_requested, status, solver, math.nan,
                   math.nan, float(margin), bounds, limits, n_solves=n_solves, sample_time=sample_time)


def _design(plants, structure, obj, Q, L, g, g_req, status, solver, solve_time, setup_time, margin, bounds,
            limits, *, n_solves, scale=None, sample_time=None) -> HinfDesign:
    K = _gains(Q, L)
    n = plants[0].n
    if structure == "diagonal":
        k, b = np.diag(K[:, :n]).copy(), np.diag(K[:, n:]).copy()
    else:
        k = b = None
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
        active_limits=_active_limits(k, b, Q, L, bounds, ACTIVE_RTOL),
        n_solves=n_solves,
        n_poses=len(plants),
        labels=[P.label for P in plants],
        lmi_max_eig=_max_eigs(plants, g, Q, L, sample_time),
        gamma_lmi=max(lmi_gamma(P, Q, L, sample_time=sample_time) for P in plants),
        scale=scale,
        limits=limits,
        sample_time=sample_time,
    )


def _compliant(plants, gamma, bounds: _Bounds, limits, margin, solver, options, h=None) -> HinfDesign:
    """Bisection on the compliance scale s (objective "compliant"); see synthesize's notes."""
    n = plants[0].n
    if bounds.k_max is not None:
        k_ref, b_ref = bounds.k_max, bounds.b_max
        s_cap = 1.0
    else:
        k_ref, b_ref = np.ones(n), np.ones(n)
        s_cap = 1e12
    sdp = _build(plants, "diagonal", gamma, bounds, margin, compliant_ref=(k_ref, b_ref), sample_time=h)
    setup_time = sdp.build_time
    solve_time = 0.0
    n_solves = 0
    what = f"LMI 2 with {len(plants)} pose(s), γ = {gamma:g}{_rate_text(h)}, compliance scale"
    best = None  # (s, Q, L, status)

    def feasible(s: float) -> bool:
        nonlocal setup_time, solve_time, n_solves, best
        sdp.scale.value = s
        n_solves += 1
        try:
            out = _run(sdp, solver, options, f"{what} s = {s:g}")
        except SolverFailedError:
            return False
        setup_time += out.compile_time
        solve_time += out.solve_time
        if out.status not in _SOLVED:
            return False
        Q, L, _ = _values(sdp)
        if not _certified_robustly(plants, gamma, Q, L, h) or np.linalg.eigvalsh(Q)[0] <= 0.0:
            return False  # not certified robustly against round-off (see CERTIFICATE_RTOL)
        if best is None or s < best[0]:
            best = (s, Q, L, out.status)
        return True

    # Bracket [s_lo infeasible, s_hi feasible] by factors of 10 from 1 (up to the cap), then bisect.
    if not _geometric_search(feasible, 1.0, COMPLIANT_RTOL, cap=s_cap):
        hint = "within the gain limits" if bounds.k_max is not None else "with gains below 1e12"
        raise InfeasibleError(
            f"{what}: no certified design {hint} ({solver}); γ = {gamma:g} is too small.",
            status="infeasible", solver=solver,
        )
    s_best, Q, L, status = best
    if status == cp.OPTIMAL_INACCURATE:
        warnings.warn(
            f"{solver} returned 'optimal_inaccurate' at the chosen compliance scale; re-check the design",
            RuntimeWarning, stacklevel=3,
        )
    return _design(
        plants, "diagonal", "compliant", Q, L, gamma, gamma, status, solver, solve_time, setup_time, margin,
        bounds, limits, n_solves=n_solves, scale=s_best, sample_time=h,
    )


#: How many poses an infeasibility diagnosis names.
DIAGNOSIS_POSES = 3


def _diagnose(plants, structure, gamma, bounds: _Bounds, margin, solver, options, h) -> dict:
    """Why no design meets ``gamma``: what binds at the smallest γ reachable (see synthesize).

    Relaxing γ is the natural relaxation of the problem: γ* = min γ under the same structure,
    limits and rate.  If it exists, γ* > γ is the best γ achievable; at its optimum (Q*, L*),
    the poses whose M̄ evaluated at the requested γ has the largest eigenvalue are those that
    bind most, and the limits the gains sit on are the ones that keep γ from going lower.  If
    even min γ is infeasible, no gains within the limits make every pose's (sampled) loop
    satisfy the LMI at any γ.  Without limits in continuous time the relaxation is unbounded
    (γ → 0 with infinite gains) and nothing is reported.
    """
    out: dict = {"best_gamma": None, "worst_poses": [], "active_limits": [], "limits_alone": False, "text": ""}
    bounded = bounds.norm_max is not None or (structure == "diagonal" and bounds.k_max is not None)
    if not bounded and h is None:
        return out
    try:
        best = _min_gamma(plants, structure, bounds, None, margin, solver, options, h, start=gamma)
    except InfeasibleError:
        out["limits_alone"] = True
        out["text"] = ("Even with γ free no gains within the limits satisfy the LMI at every pose"
                       + (" at this rate" if h is not None else "") + ": relax the gain limits"
                       + (" or raise the control rate" if h is not None else "") + ".")
        return out
    except SolverFailedError:
        return out
    out["best_gamma"] = float(best.gamma)
    lam = _max_eigs(plants, gamma, best.Q, best.L, h)
    order = [int(i) for i in np.argsort(-lam)[:DIAGNOSIS_POSES]]
    out["worst_poses"] = [{"pose": i + 1, "label": plants[i].label, "max_eig": float(lam[i])} for i in order]
    out["active_limits"] = list(best.active_limits)
    poses = ", ".join(f"pose {w['pose']}" + (f" ({w['label']})" if w["label"] else "") + f" λ_max {w['max_eig']:.3g}"
                      for w in out["worst_poses"])
    lim = f"; limits active there: {', '.join(best.active_limits)}" if best.active_limits else ""
    out["text"] = (f"The best γ achievable with these limits{_rate_text(h)} is {best.gamma:.6g}; at that design "
                   f"the LMI at γ = {gamma:g} is violated most at {poses}{lim}.")
    return out
