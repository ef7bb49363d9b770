"""What a ``method: damping`` spec fixes before and around the design (Coleman et al.).

* `build_system`: the robot, q*, the inertia M(q*) (or Λ(q*) in task space, Remark 2), the task
  Jacobian, ξ and the potential V_d of a spec (`DampingModel`);
* `design_of`: the design of the spec's approach (Proposition 1, the naive eq. 19, or the
  inertia-shaped K = φ⁻¹ Σ_K φ⁻ᵀ);
* `nullspace_of`: the null-space stiffness and damping of a task-space design on a redundant
  arm (`NullspaceTerms`);
* `linearise_robot`: the nonlinear closed loop (2) linearised at (q*, 0) by central
  differences of the forward dynamics, independently of the design.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from impedance_synth.core.errors import DimensionError, InputError, SingularPoseError, SpecError, UnknownFrameError
from impedance_synth.core.validate import check_spd
from impedance_synth.design.damping import (
    DampingDesign,
    LogCoshPotential,
    PowerPotential,
    QuadraticPotential,
    SumPotential,
    design_damping,
    design_nullspace_damping,
    inertia_shaped_design,
    naive_design,
    operational_space_inertia,
)
from impedance_synth.design.mapping import nullspace_basis, nullspace_impedance, nullspace_projector
from impedance_synth.design.modal import modal_analysis
from impedance_synth.methods.common import matrix_of
from impedance_synth.methods.damping.schema import DampingSpec

__all__ = ["DampingModel", "NullspaceTerms", "build_system", "design_of", "joint_index", "linearise_robot",
           "nullspace_of", "potential_of", "FD_STEP"]

#: Step of the central differences of the forward dynamics (rad, rad/s).
FD_STEP = 1e-6


def joint_index(joint, n: int, robot, where: str, labels: list[str] | None = None) -> int:
    """0-based index of a joint (or, with ``labels``, of a task coordinate) numbered from 1 or named."""
    what = "joint" if labels is None else "task coordinate"
    if isinstance(joint, bool):
        raise SpecError(f"{where}: {what} must be a 1-based number or a name, got {joint!r}")
    if isinstance(joint, int):
        if not 1 <= joint <= n:
            raise SpecError(f"{where}: {what} number {joint} out of range, expected 1..{n}")
        return joint - 1
    if labels is not None:
        if joint not in labels:
            raise SpecError(f"{where}: unknown task coordinate {joint!r}; coordinates: {', '.join(labels)}")
        return labels.index(joint)
    if robot is None:
        raise SpecError(f"{where}: joint names need a robot; number the joints from 1 instead")
    try:
        return robot.joint_index(joint)
    except UnknownFrameError as e:
        raise SpecError(f"{where}: {e}") from None


def potential_of(spec: DampingSpec, n: int, q_star: np.ndarray, robot, labels: list[str] | None = None):
    """V_d of the spec's ``potential`` in the design's coordinates: joints (q - q*), or task coordinates (x - x*).

    Parameters
    ----------
    spec : DampingSpec
        A spec with a ``potential``.
    n : int
        Number of design coordinates (joints, or task coordinates).
    q_star : ndarray, shape (n,)
        The minimum of V_d: q* in rad, or x* = h(q*) in task space.
    robot : Robot or None
        Names the joints of a power term (None: numbers only).
    labels : list of str, optional
        Task space: the coordinate labels that name a power term's coordinate.

    Returns
    -------
    SumPotential
        Value, gradient and Hessian of V_d (Coleman et al. eq. 7 for a quadratic term).
    """
    terms = []
    for k, t in enumerate(spec.potential.terms, start=1):
        where = f"potential.terms[{k}]"
        try:
            if t.type == "quadratic":
                terms.append(QuadraticPotential(matrix_of(f"{where}.K", t.K, n), q_star))
            elif t.type == "log_cosh":
                alpha = np.atleast_1d(np.asarray(t.alpha, dtype=float))
                if alpha.size == 1:
                    alpha = np.full(n, alpha[0])
                if alpha.size != n:
                    raise SpecError(f"{where}.alpha: expected one number or {n}, got {alpha.size}")
                terms.append(LogCoshPotential(alpha, float(t.beta), q_star))
            else:
                j = joint_index(t.joint, n, robot, f"{where}.joint", labels)
                terms.append(PowerPotential(n, j, float(t.coefficient), t.exponent, q_star))
        except SpecError:
            raise
        except ValueError as e:
            raise SpecError(f"{where}: {e}") from None
    return SumPotential(terms)


@dataclass
class DampingModel:
    """What a spec fixes before any design: the robot, q*, the inertia, the task and the stiffness.

    In joint space the design coordinates are q (``M = M_q``, V_d in q - q*); in
    task space they are x = h(q) (``M = Λ(q*)``, V_d in x - x*, x* = h(q*)).
    """

    space: str
    robot: object | None
    q_star: np.ndarray | None
    M_q: np.ndarray
    J: np.ndarray | None
    task_map: object | None
    labels: list[str]
    M: np.ndarray
    x_star: np.ndarray
    xi: np.ndarray
    potential: object | None
    source: str

    @property
    def n(self) -> int:
        """Size of the design (joints, or task coordinates)."""
        return self.M.shape[0]

    def joint_gradient(self, q) -> np.ndarray:
        """∂V_d(h(q))/∂q = J(q)ᵀ ∂V_d/∂x in task space, ∂V_d/∂q in joint space, N·m."""
        if self.task_map is None:
            return np.real(self.potential.gradient(q))
        return self.task_map.jacobian(q).T @ np.real(self.potential.gradient(self.task_map.value(q)))


def build_system(spec: DampingSpec, base_dir: Path | None = None) -> DampingModel:
    """M(q*) (or Λ(q*)), the task Jacobian, ξ and V_d of a spec, checked (`SpecError` names the field)."""
    from impedance_synth.opspace import build_map
    from impedance_synth.methods.build import build_robot

    robot = None
    if spec.robot is not None:
        robot = build_robot(spec.robot, base_dir)
        n_q = robot.n
    else:
        n_q = len(spec.M)
    q_star = None
    if spec.q_star is not None:
        qs = np.atleast_1d(np.asarray(spec.q_star, dtype=float))
        if qs.size == 1:
            qs = np.full(n_q, qs[0])
        if qs.size != n_q:
            raise SpecError(f"q_star: expected one value or {n_q} joint values, got {qs.size}")
        q_star = qs
    if robot is not None:
        M_q = robot.mass_matrix(q_star)
    else:
        try:
            M_q = check_spd("M", np.asarray(spec.M, dtype=float))
        except (DimensionError, ValueError) as e:
            raise SpecError(f"M: {e}") from None
    task_map, J = None, None
    if spec.space == "joint":
        M, labels = M_q, (robot.joint_names if robot is not None else [f"q{i + 1}" for i in range(n_q)])
        x_star = q_star if q_star is not None else np.zeros(n_q)
    else:
        if robot is not None:
            try:
                task_map = build_map(robot, [c.model_dump() for c in spec.task])
            except UnknownFrameError as e:
                raise SpecError(f"task: {e}") from None
            except SpecError as e:
                raise SpecError(f"task: {e}") from None
            J, labels = task_map.jacobian(q_star), list(task_map.labels)
            x_star = task_map.value(q_star)
        else:
            J = np.asarray(spec.J, dtype=float)
            if J.ndim != 2 or J.shape[1] != n_q:
                raise SpecError(f"J: expected m×{n_q} (one column per joint of M), got shape {J.shape}")
            labels = [f"x{i + 1}" for i in range(J.shape[0])]
            x_star = np.zeros(J.shape[0])
        if J.shape[0] > n_q:
            raise SpecError(f"task: {J.shape[0]} task coordinates for {n_q} joints; expected at most {n_q}")
        try:
            M = operational_space_inertia(M_q, J)
        except ValueError as e:
            where = "" if q_star is None else " at q* = [" + ", ".join(f"{v:.4g}" for v in q_star) + "] rad"
            raise SingularPoseError(f"task: the task Jacobian is singular{where}: {e}",
                                    q=q_star, condition_number=float(np.linalg.cond(J))) from None
    n = M.shape[0]
    xi = np.atleast_1d(np.asarray(spec.xi, dtype=float))
    if xi.size not in (1, n):
        per = "mode" if spec.space == "joint" else "task mode"
        raise SpecError(f"xi: expected one damping ratio or {n} (one per {per}), got {xi.size}")
    xi = np.full(n, xi[0]) if xi.size == 1 else xi

    names = None if spec.space == "joint" else labels
    if spec.K is not None:
        K_in = matrix_of("K", spec.K, n)
        try:
            K_in = check_spd("K", K_in)
        except ValueError as e:
            raise SpecError(f"K: {e}") from None
        potential, source = QuadraticPotential(K_in, x_star), "K"
    elif spec.potential is not None:
        potential, source = potential_of(spec, n, x_star, robot, names), "potential"
    else:
        potential, source = None, "sigma_K"
    return DampingModel(space=spec.space, robot=robot, q_star=q_star, M_q=M_q, J=J, task_map=task_map,
                  labels=labels, M=M, x_star=x_star, xi=xi, potential=potential, source=source)


def design_of(spec: DampingSpec, model: DampingModel) -> DampingDesign:
    """The design of the spec's approach with the model's M (or Λ) and V_d; sets the model's V_d for sigma_K."""
    try:
        if spec.approach == "inertia_shaped":
            sK = np.atleast_1d(np.asarray(spec.sigma_K, dtype=float))
            if sK.size not in (1, model.n):
                raise SpecError(f"sigma_K: expected one value or {model.n}, got {sK.size}")
            design = inertia_shaped_design(model.M, sK, model.xi)
            model.potential = QuadraticPotential(design.K, model.x_star)
            return design
        g0 = np.real(model.potential.gradient(model.x_star))
        if np.max(np.abs(g0)) > 1e-9:
            raise SpecError(f"potential: its gradient at q* must vanish (Assumption 1), got {g0.tolist()}")
        Kh = model.potential.hessian()
        what = "K" if model.source == "K" else "potential"
        try:
            check_spd("Hessian of V_d at q*", Kh)
        except ValueError as e:
            raise SpecError(f"{what}: {e} (Assumption 2)") from None
        if spec.approach == "proposed":
            return design_damping(model.M, Kh, model.xi)
        return naive_design(model.M, Kh, model.xi)
    except SpecError:
        raise
    except ValueError as e:
        raise SpecError(f"{spec.approach}: {e}") from None


@dataclass
class NullspaceTerms:
    """The null-space terms of a task-space design at q* (see `TaskNullspaceSpec`).

    Attributes
    ----------
    K_n, D_n : ndarray, shape (n, n)
        Joint-space null-space stiffness (N·m/rad) and damping (N·m·s/rad); D_n designed
        from ``xi`` or given.
    xi : ndarray, shape (r,), or None
        The prescribed damping ratios of the r = n − m null-space modes (by decreasing ω_n).
    K_N, C_N : ndarray, shape (n, n)
        NᵀK_nN and NᵀD_nN at q*, N the dynamically consistent projector.
    predicted_zeta, predicted_omega_n : ndarray, shape (r,)
        The modes of the self-motion (ZᵀMZ, ZᵀK_nZ, ZᵀD_nZ), by decreasing ω_n.
    """

    K_n: np.ndarray
    D_n: np.ndarray
    xi: np.ndarray | None
    K_N: np.ndarray
    C_N: np.ndarray
    predicted_zeta: np.ndarray
    predicted_omega_n: np.ndarray

    def projector(self, M, J) -> np.ndarray:
        """N = I − J̄J at another state (M, J), for the nonlinear law."""
        return nullspace_projector(J, M)


def nullspace_of(spec: DampingSpec, model: DampingModel) -> NullspaceTerms | None:
    """The spec's null-space terms at q* (None without ``nullspace``); `SpecError` naming the field."""
    ns = spec.nullspace
    if ns is None:
        return None
    J, M_q = model.J, model.M_q
    m, n_q = J.shape
    if m >= n_q:
        raise SpecError(f"nullspace: the task has {m} coordinates for {n_q} joints, so no null space")
    K_n = matrix_of("nullspace.stiffness", ns.stiffness, n_q)
    try:
        Z = nullspace_basis(J)
        r = Z.shape[1]
        K_s = Z.T @ K_n @ Z
        if not np.allclose(K_n, K_n.T, rtol=0, atol=1e-12 * max(1.0, float(np.max(np.abs(K_n))))) \
                or np.linalg.eigvalsh(0.5 * (K_s + K_s.T))[0] <= 0:
            raise SpecError("nullspace.stiffness: expected a symmetric K_n, positive definite on the null space "
                            "of J(q*) (ZᵀK_nZ > 0)")
        xi = None
        if ns.xi is not None:
            xi = np.atleast_1d(np.asarray(ns.xi, dtype=float))
            if xi.size not in (1, r):
                raise SpecError(f"nullspace.xi: expected one damping ratio or {r} (one per null-space mode), "
                                f"got {xi.size}")
            xi = np.full(r, xi[0]) if xi.size == 1 else xi
            D_n, des = design_nullspace_damping(M_q, J, K_n, xi)
            zeta_p, omega_p = des.predicted_zeta, des.predicted_omega_n
        else:
            D_n = matrix_of("nullspace.damping", ns.damping, n_q)
            an = modal_analysis(Z.T @ M_q @ Z, K_s, Z.T @ D_n @ Z)
            order = np.argsort([-md.omega_n for md in an.modes], kind="stable")
            zeta_p = np.array([an.modes[i].zeta for i in order], dtype=float)
            omega_p = np.array([an.modes[i].omega_n for i in order], dtype=float)
        K_N, C_N = nullspace_impedance(J, M_q, K_n, D_n)
    except SpecError:
        raise
    except (InputError, ValueError) as e:
        raise SpecError(f"nullspace: {e}") from None
    return NullspaceTerms(K_n=K_n, D_n=D_n, xi=xi, K_N=K_N, C_N=C_N, predicted_zeta=zeta_p,
                          predicted_omega_n=omega_p)


def linearise_robot(robot, q_star: np.ndarray, gradient, damping, h: float = FD_STEP) -> np.ndarray:
    """A = ∂(q̇, q̈)/∂(q, q̇) at (q*, 0) of the nonlinear closed loop (2), by central differences.

    q̈ = ABA(q, q̇, τ) with τ = g(q) - ∂V_d/∂q - τ_D(q, q̇): the forward dynamics, the
    gravity torque and the potential's gradient only (no Hessian, no M).  ``damping``
    is D (τ_D = D q̇) or a callable τ_D(q, q̇) (J(q)ᵀ D_x J(q) q̇ in task space).
    """
    n = robot.n
    tau_d = damping if callable(damping) else (lambda q, qd: damping @ qd)

    def f(x):
        q, qd = x[:n], x[n:]
        tau = robot.gravity(q) - np.real(gradient(q)) - tau_d(q, qd)
        return np.concatenate([qd, robot.forward_dynamics(q, qd, tau)])

    x0 = np.concatenate([q_star, np.zeros(n)])
    A = np.empty((2 * n, 2 * n))
    for j in range(2 * n):
        e = np.zeros(2 * n)
        e[j] = h
        A[:, j] = (f(x0 + e) - f(x0 - e)) / (2 * h)
    return A
