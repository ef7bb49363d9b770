"""Operation-space linearisation at a pose (Larby & Forni §IV-A, eqs (6)–(7)).

At a pose q* with ż_c = 0 and gravity compensated, the operation-space
dynamics Λ(q) z̈_c + μ(q, q̇) ż_c = F_c + J_c⁻ᵀ J_dᵀ F_d linearise to

    z̃̈_c = Λ(q*)⁻¹ (F_c + J_c(q*)⁻ᵀ J_d(q*)ᵀ F_d),     Λ = J_c⁻ᵀ M J_c⁻¹,    (6)

the μ term vanishing with ż_c.  With x = [z_c − z*; ż_c] and the weighted
output y = [W1 (z_d − z_d*); W2 ż_d] this is the plant (7).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from impedance_synth.core.errors import DimensionError, InputError, SingularPoseError
from impedance_synth.core.forked import WORKERS, map_forked
from impedance_synth.core.ranges import DEFAULT_MAX_CONDITION as _DEFAULT_MAX_CONDITION
from impedance_synth.core.validate import as_matrix
from impedance_synth.opspace.plant import LinearPlant
from impedance_synth.opspace.maps import TaskMap

__all__ = ["DEFAULT_MAX_CONDITION", "FORK_MIN_POSES", "OpSpacePlant", "linearize", "linearize_poses", "weight_matrix",
           "check_inertia"]

#: Poses from which `linearize_poses` splits the poses between this process and a forked worker.
#: Measured on the iiwa 14 at 10⁴ poses: 2.1–2.3 s in one process (0.2 ms a pose), 1.75 s split
#: (the worker's plants pickle to 33 MB, about 0.25 s to send and 0.1 s to load); below this the
#: fork and the pickles cost more than they save.
FORK_MIN_POSES = 2000

#: Largest 2-norm condition number of J_c(q*) accepted before a pose is called singular
#: (`impedance_synth.core.ranges.DEFAULT_MAX_CONDITION`, 1e6, and why): cond(Λ) of
#: Λ = J_c⁻ᵀ M J_c⁻¹ grows as cond(J_c)², and beyond it the certified gains are round-off.
DEFAULT_MAX_CONDITION = _DEFAULT_MAX_CONDITION


@dataclass(frozen=True)
class OpSpacePlant(LinearPlant):
    """The plant (7) at one pose, with the quantities it was built from.

    Attributes
    ----------
    q : ndarray, shape (n,)
        The pose q*, rad.
    Lambda : ndarray, shape (N, N)
        Operation-space inertia Λ(q*) = J_c⁻ᵀ M J_c⁻¹ (kg, kg·m² mixed by coordinate).
    M : ndarray, shape (n, n)
        Joint-space inertia M(q*).
    Jc : ndarray, shape (N, n)
        Jacobian of the control map h_c at q*.
    Jd : ndarray, shape (m, n)
        Jacobian of the disturbance map h_d at q*.
    z_c, z_d : ndarray
        h_c(q*) and h_d(q*).
    cond_Jc : float
        2-norm condition number of J_c(q*).
    """

    q: np.ndarray = field(default=None)
    Lambda: np.ndarray = field(default=None)
    M: np.ndarray = field(default=None)
    Jc: np.ndarray = field(default=None)
    Jd: np.ndarray = field(default=None)
    z_c: np.ndarray = field(default=None)
    z_d: np.ndarray = field(default=None)
    cond_Jc: float = float("nan")


def weight_matrix(name: str, W, size: int) -> np.ndarray:
    """A weight W1 or W2 as a (size, size) matrix; a vector means a diagonal matrix."""
    a = np.asarray(W, dtype=float)
    if a.ndim == 0:
        a = np.full(size, float(a))
    if a.ndim == 1:
        if a.shape[0] != size:
            raise DimensionError(f"Incompatible dimensions of {name}: expected {size} diagonal entries, got {a.shape[0]}")
        a = np.diag(a)
    return as_matrix(name, a, (size, size))


def linearize(
    h_c: TaskMap,
    h_d: TaskMap,
    q,
    W1,
    W2,
    *,
    label: str = "",
    pose_index: int | None = None,
    max_condition: float = DEFAULT_MAX_CONDITION,
) -> OpSpacePlant:
    """Linearise the robot in the operation space of ``h_c`` at pose ``q`` (eq. (7)).

    Parameters
    ----------
    h_c : TaskMap
        Where the virtual springs and dampers act, z_c = h_c(q); its dimension
        N must equal the robot's degrees of freedom n (J_c square).
    h_d : TaskMap
        Where the disturbance acts and what is weighted, z_d = h_d(q), m coordinates.
    q : array_like, shape (n,)
        The pose q*, rad.
    W1, W2 : array_like, shape (m, m) or (m,)
        Weights on z_d − z_d* and ż_d (eq. (5)); a vector is a diagonal.
    max_condition : float
        A pose whose J_c has a larger condition number raises `SingularPoseError`,
        as does a pose where a map is undefined (a frame orientation near π from
        its reference: `impedance_synth.opspace.maps.FrameOrientation`).

    Returns
    -------
    OpSpacePlant
        ``A = [[0, I], [0, 0]]``, ``B1 = [0; Λ⁻¹]``, ``B2 = [0; Λ⁻¹ J_c⁻ᵀ J_dᵀ]``,
        ``C = blkdiag(W1 J_d J_c⁻¹, W2 J_d J_c⁻¹)``.

    Notes
    -----
    Λ⁻¹ = J_c M⁻¹ J_cᵀ and Λ⁻¹ J_c⁻ᵀ J_dᵀ = J_c M⁻¹ J_dᵀ are formed without
    inverting J_c; J_d J_c⁻¹ is a linear solve.
    """
    robot = h_c.robot
    q = robot._q(q)
    where = f"pose {pose_index + 1}" if pose_index is not None else "pose"
    if label:
        where += f" ({label})"
    n, N, m = robot.n, h_c.dim, h_d.dim
    try:
        Jc = h_c.jacobian(q)
        Jd = h_d.jacobian(q)
        z_c, z_d = h_c.value(q), h_d.value(q)
    except SingularPoseError as e:  # a map undefined at q (an orientation near the log map's cut)
        raise SingularPoseError(f"{where}: {e}", pose_index=pose_index, q=q, condition_number=float("inf")) from None
    if N != n:
        raise SingularPoseError(
            f"{where}: J_c is {N}×{n}, not square — the operation space must have as many "
            f"coordinates as the robot has joints ({n}) (Larby & Forni §IV-A)",
            pose_index=pose_index, q=q, condition_number=float("inf"),
        )
    cond = float(np.linalg.cond(Jc))
    if not np.isfinite(cond) or cond > max_condition:
        raise SingularPoseError(
            f"{where} q = [{', '.join(f'{x:.6g}' for x in q)}]: J_c is singular or nearly so "
            f"(condition number {cond:.3g} > {max_condition:.3g})",
            pose_index=pose_index, q=q, condition_number=cond,
        )
    W1m, W2m = weight_matrix("W1", W1, m), weight_matrix("W2", W2, m)
    M = robot.mass_matrix(q)
    check_inertia(M, where, robot.name)
    Minv_JcT = np.linalg.solve(M, Jc.T)
    Lambda_inv = Jc @ Minv_JcT
    Lambda_inv = 0.5 * (Lambda_inv + Lambda_inv.T)
    Lambda = np.linalg.inv(Lambda_inv)
    Lambda = 0.5 * (Lambda + Lambda.T)
    T = np.linalg.solve(Jc.T, Jd.T).T  # J_d J_c⁻¹, shape (m, N)
    Z, I = np.zeros((N, N)), np.eye(N)
    A = np.block([[Z, I], [Z, Z]])
    B1 = np.vstack([Z, Lambda_inv])
    B2 = np.vstack([np.zeros((N, m)), Lambda_inv @ T.T])
    C = np.block([[W1m @ T, np.zeros((m, N))], [np.zeros((m, N)), W2m @ T]])
    return OpSpacePlant(
        A=A, B1=B1, B2=B2, C=C, label=label, q=q, Lambda=Lambda, M=M, Jc=Jc, Jd=Jd,
        z_c=z_c, z_d=z_d, cond_Jc=cond,
    )


def check_inertia(M: np.ndarray, where: str, robot: str = "robot") -> None:
    """`InputError` naming ``where`` unless M (shape (n, n), or a stack (P, n, n)) is positive definite.

    A robot whose M(q) is singular has a joint that moves no mass or inertia (all links beyond
    it massless): Λ = (J_c M⁻¹ J_cᵀ)⁻¹ does not exist, and no gain acts on that joint.
    """
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        stack = M if M.ndim == 3 else M[None]
        lam = np.linalg.eigvalsh(stack)[:, 0]
        i = int(np.argmin(lam))
        at = f"{where} {i + 1}" if M.ndim == 3 else where
        raise InputError(f"{at}: the joint-space inertia M(q) of {robot!r} is not positive definite (smallest "
                         f"eigenvalue {lam[i]:.3g} kg·m²): a joint moves no mass (every link beyond it is massless)") \
            from None


def linearize_poses(h_c: TaskMap, h_d: TaskMap, poses: Sequence, W1, W2, *, labels=None,
                    max_condition: float = DEFAULT_MAX_CONDITION) -> list[OpSpacePlant]:
    """`linearize` at every pose of ``poses``; errors name the pose (1-based).

    From `FORK_MIN_POSES` poses on, the poses are split between this process and forked workers
    (:func:`impedance_synth.core.forked.map_forked`), which inherit the robot model; the plants
    are the same numbers either way.  If a worker fails, the poses are linearised again here, so
    that the error raised is the loop's own (the first failing pose).
    """
    labels = labels or [""] * len(poses)

    def run(start: int, stop: int) -> list[OpSpacePlant]:
        return [linearize(h_c, h_d, poses[i], W1, W2, label=labels[i], pose_index=i, max_condition=max_condition)
                for i in range(start, stop)]

    P = len(poses)
    if P < FORK_MIN_POSES or WORKERS < 2:
        return run(0, P)
    step = -(-P // WORKERS)
    try:
        return map_forked(run, [(s, min(s + step, P)) for s in range(0, P, step)], WORKERS, here=True)
    except Exception:
        return run(0, P)
