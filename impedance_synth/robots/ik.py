"""Inverse kinematics by damped least squares on Pinocchio.

One step rule serves every inverse kinematics of the package:
`damped_least_squares` gives ``Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`` (Levenberg–Marquardt; the
damping keeps the step bounded near a singular J, where the plain pseudo-inverse
blows up), and with ``e = I`` the damped pseudo-inverse ``J⁺`` itself.

* `solve_ik` — a joint vector placing a frame's origin at a world position (closed-loop
  inverse kinematics iterated to a tolerance, joint limits kept at every step, seeded
  restarts); used by the workspace certification of end-effector regions
  (`impedance_synth.workflows.certify`).
* the differential inverse kinematics that turns a Cartesian path into a joint
  reference (`impedance_synth.sim.controllers.circle_reference`) uses the same
  `damped_least_squares` for its damped pseudo-inverse.

The kinematics (frame placements and world-aligned Jacobians) come from Pinocchio through
`impedance_synth.robots.robot.Robot`.

References
----------
Pinocchio's "inverse kinematics (clik)" example (``examples/inverse-kinematics.py``):
the same damped step, ``v = −Jᵀ (J Jᵀ + damp I)⁻¹ err``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from impedance_synth.core.errors import DimensionError, InputError
from impedance_synth.core.validate import as_vector

__all__ = ["IK_TOL", "IK_ROTATION_TOL", "IKSolution", "damped_least_squares", "solve_ik", "pose_error"]

#: Position error, m, below which `solve_ik` counts as converged.
IK_TOL = 1e-6
#: Rotation error, rad, below which `solve_ik` with a target ``rotation`` counts as converged.
IK_ROTATION_TOL = 1e-6


def damped_least_squares(J: np.ndarray, e: np.ndarray, damping: float) -> np.ndarray:
    """Damped least-squares step ``Jᵀ (J Jᵀ + λ² I)⁻¹ e``.

    The minimiser of ``‖J Δq − e‖² + λ² ‖Δq‖²``.

    Parameters
    ----------
    J : ndarray, shape (m, n)
        A task Jacobian (m task rows, n joints).
    e : ndarray, shape (m,) or (m, k)
        Task error (m, rad), or ``np.eye(m)`` for the damped pseudo-inverse ``J⁺``, shape (n, m).
    damping : float
        λ² ≥ 0, in the squared units of the task rows (m² for positions).

    Returns
    -------
    ndarray, shape (n,) or (n, k)
        Joint step, rad (or ``J⁺ e``).
    """
    J = np.asarray(J, dtype=float)
    return J.T @ np.linalg.solve(J @ J.T + damping * np.eye(J.shape[0]), e)


class IKSolution(NamedTuple):
    """Outcome of `solve_ik` (unpacks as ``q, error, converged``).

    Attributes
    ----------
    q : ndarray, shape (n,)
        The best joint vector found, rad, within the joint limits.
    error : float
        ‖target − p(q)‖, m.
    converged : bool
        ``error <= tol``.
    """

    q: np.ndarray
    error: float
    converged: bool


def _positive(name: str, v, *, integer: bool = False, zero: bool = False):
    ok = isinstance(v, (int, np.integer)) if integer else isinstance(v, (int, float, np.floating))
    if isinstance(v, bool) or not ok or not math.isfinite(v) or (v < 0 if zero else v <= 0):
        kind = "integer" if integer else "number"
        raise InputError(f"solve_ik: {name} must be a {'non-negative' if zero else 'positive'} {kind}, got {v!r}")
    return v


def _rotation_error(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """log(R_target Rᵀ), world axes, rad: the rotation that carries R to R_target."""
    import pinocchio as pin

    return np.array(pin.log3(R_target @ R.T))


def pose_error(robot, frame: str, q, target, rotation=None) -> tuple[float, float]:
    """(‖target − p(q)‖ in m, ‖log(rotation R(q)ᵀ)‖ in rad, 0 without ``rotation``) of ``frame`` at q."""
    oMf = robot.frame_placement(q, frame)
    e_p = float(np.linalg.norm(as_vector("target", target, 3) - np.asarray(oMf.translation)))
    if rotation is None:
        return e_p, 0.0
    return e_p, float(np.linalg.norm(_rotation_error(np.asarray(rotation, dtype=float), np.asarray(oMf.rotation))))


def solve_ik(robot, frame: str, target, q0, *, rotation=None, tol: float = IK_TOL,
             rotation_tol: float = IK_ROTATION_TOL, max_iter: int = 200, damping: float = 1e-6,
             max_step: float = 0.3, restarts: int = 3, seed: int = 0) -> IKSolution:
    """Joint vector placing the origin of ``frame`` at the world position ``target``
    (and, with ``rotation``, the frame at that orientation).

    Closed-loop inverse kinematics by damped least squares, joint limits kept:
    ``q ← clip(q + Jᵀ (J Jᵀ + λ² I)⁻¹ e, lower, upper)`` with ``e = target − p(q)`` and
    ``J`` the frame's position Jacobian (the linear rows of the ``LOCAL_WORLD_ALIGNED``
    frame Jacobian), each step scaled down to at most ``max_step`` rad per joint, for at
    most ``max_iter`` steps.  It starts at ``q0`` and, if that does not converge, at
    ``restarts`` poses drawn uniformly within the finite joint limits, and in [−π, π] for
    a continuous joint (``numpy.random.default_rng(seed)``); the best pose over all starts
    is returned.  q are joint angles (a continuous joint's is not wrapped).

    Parameters
    ----------
    robot : impedance_synth.robots.robot.Robot
    frame : str
        Name of the frame whose origin is placed.
    target : array_like, shape (3,)
        World position, m.
    q0 : array_like, shape (n,)
        First start, rad (clipped into the joint limits).
    rotation : array_like, shape (3, 3), optional
        Target orientation of the frame in the world.  The task is then the 6-D pose: the
        error ``[target − p(q); log(rotation R(q)ᵀ)]`` (m; rad, world axes) against the
        whole world-aligned frame Jacobian, whose angular rows give the world angular
        velocity that the rotation error is corrected along.
    tol : float
        Position error, m, at which the iteration stops as converged.
    rotation_tol : float
        With ``rotation``: rotation error, rad, that convergence needs as well.
    max_iter : int
        Most steps per start.
    damping : float
        λ², m², of the damped least-squares step (`damped_least_squares`).
    max_step : float
        Largest change of any joint in one step, rad.
    restarts : int
        Random starts tried after ``q0`` fails (0: ``q0`` only).
    seed : int
        Seed of the random starts.

    Returns
    -------
    IKSolution
        ``(q, error, converged)``; an unreachable target gives ``converged = False`` and
        the pose closest to it that was found (no exception).  ``error`` is the position
        error, m; with ``rotation``, "closest" weighs 1 rad as 1 m and `pose_error` gives
        both errors of ``q``.

    Raises
    ------
    DimensionError
        ``target`` not of length 3 or ``q0`` not of length n.
    InputError
        A non-positive ``tol``, ``max_iter``, ``max_step`` or a negative ``damping`` or ``restarts``.
    UnknownFrameError
        ``frame`` is not a frame of ``robot``.
    """
    target = as_vector("target", target, 3)
    q0 = as_vector("q0", q0, robot.n)
    if rotation is not None:
        rotation = np.asarray(rotation, dtype=float)
        if rotation.shape != (3, 3):
            raise DimensionError(f"solve_ik: rotation must be a 3×3 matrix, got shape {rotation.shape}")
        if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-9) or np.linalg.det(rotation) <= 0:
            raise InputError("solve_ik: rotation must be a rotation matrix (RᵀR = I, det R = 1)")
        _positive("rotation_tol", rotation_tol)
    _positive("tol", tol)
    _positive("max_iter", max_iter, integer=True)
    _positive("max_step", max_step)
    _positive("damping", damping, zero=True)
    _positive("restarts", restarts, integer=True, zero=True)
    robot.frame_id(frame)
    lo, hi = robot.lower_limits, robot.upper_limits
    finite = np.isfinite(lo) & np.isfinite(hi)
    circle = robot.continuous
    rng = np.random.default_rng(seed)
    best_q, best_e = np.clip(q0, lo, hi), math.inf
    starts = [best_q]
    for _ in range(restarts):
        s = best_q.copy()
        s[finite] = rng.uniform(lo[finite], hi[finite])
        s[circle] = rng.uniform(-math.pi, math.pi, int(circle.sum()))
        starts.append(s)
    rows = slice(0, 3) if rotation is None else slice(0, 6)
    best_p = math.inf
    for q in starts:
        q = q.copy()
        for _ in range(max_iter):
            oMf = robot.frame_placement(q, frame)
            e = target - np.asarray(oMf.translation)
            e_p = float(np.linalg.norm(e))
            e_r = 0.0
            if rotation is not None:
                e_rot = _rotation_error(rotation, np.asarray(oMf.rotation))
                e_r = float(np.linalg.norm(e_rot))
                e = np.concatenate([e, e_rot])
            err = math.hypot(e_p, e_r)
            if err < best_e:
                best_q, best_e, best_p = q.copy(), err, e_p
            if e_p <= tol and e_r <= rotation_tol:
                return IKSolution(best_q, best_p, True)
            dq = damped_least_squares(robot.frame_jacobian(q, frame)[rows], e, damping)
            step = float(np.max(np.abs(dq)))
            if step > max_step:
                dq *= max_step / step
            q = np.clip(q + dq, lo, hi)
    e_p, e_r = pose_error(robot, frame, best_q, target, rotation)
    return IKSolution(best_q, e_p, bool(e_p <= tol and (rotation is None or e_r <= rotation_tol)))
