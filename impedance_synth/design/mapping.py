"""Cartesian ↔ joint impedance: K_q = JᵀK_C J + K_G + K_B, C_q = JᵀC_C J (Saldarriaga et al.).

From δτ = δJᵀ f + Jᵀ δf with δf = K_C δx + C_C d(δx)/dt, δx = J δq and
d(δx)/dt = J d(δq)/dt + J̇ δq (eqs. 8–16)::

    K_q = JᵀK_C J + K_G + K_B      (18)
    C_q = JᵀC_C J                  (19)
    K_G = [∂Jᵀ/∂q_1 f, …, ∂Jᵀ/∂q_n f]   (17), the change of geometry under the wrench f
    K_B = JᵀC_C J̇                         the apparent stiffness of the damping

and back, with a generalised inverse J* of J (a right inverse, J J* = I, for a
redundant arm)::

    K_C = (Jᵀ)* (K_q - K_G - K_B) J*   (20)
    C_C = (Jᵀ)* C_q J*                 (21)

On a redundant arm (m < n) JᵀK_C J and JᵀC_C J have rank m: the self-motion (the ZP
modes of the modal analysis) has neither stiffness nor damping.  `nullspace_impedance`
adds joint terms that act on the null space of J only::

    K_N = NᵀK_n N,  C_N = NᵀD_n N,   N = I − J̄J,  J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹

with the dynamically consistent inverse J̄ of Khatib (`nullspace_projector`): the torque
Nᵀτ₀ causes no acceleration of the task (J M⁻¹Nᵀ = 0) and a task force Jᵀf none of
the self-motion (N M⁻¹Jᵀ = 0), so that at rest the Cartesian modes are those of
K_C, C_C alone and the null-space modes those of ZᵀMZ s̈ + ZᵀD_nZ ṡ + ZᵀK_nZ s = 0
(Z an orthonormal basis of the null space of J).

``f`` is the Cartesian wrench of eq. (4), τ = Jᵀ f, in the same coordinates
as the rows of J.  With a `Robot`, J is the frame Jacobian in
``LOCAL_WORLD_ALIGNED`` axes (rows v_x, v_y, v_z, ω_x, ω_y, ω_z), J̇ its time
derivative, and ∂J/∂q_i = J̇(q, e_i) exactly, since J̇(q, q̇) = Σ_i ∂J/∂q_i q̇_i
is linear in q̇.  J is 6×7 for the Panda: every function here works for
redundant arms.

References
----------
C. Saldarriaga, J. J. Patiño, C. G. Helguero, I. Kao, "Joint-Based Robotic
Impedance Control Transformations: An Experimental Study", §3, eqs. (17)–(21).
O. Khatib, "A unified approach for motion and force control of robot manipulators: the
operational space formulation", IEEE J. Robotics and Automation 3(1), 1987 (the dynamically
consistent inverse and null space).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impedance_synth.core.validate import as_matrix, as_vector, check_spd
from impedance_synth.core.errors import DimensionError, InputError

__all__ = [
    "JointImpedance",
    "cartesian_to_joint",
    "joint_to_cartesian",
    "generalized_inverse",
    "geometric_stiffness",
    "damping_stiffness",
    "jacobian_derivatives",
    "robot_joint_impedance",
    "nullspace_projector",
    "nullspace_basis",
    "nullspace_impedance",
    "with_nullspace",
]


@dataclass(frozen=True)
class JointImpedance:
    """Joint-space impedance mapped from Cartesian K_C, C_C (eqs. 17–19).

    Attributes
    ----------
    K_q : ndarray, shape (n, n), N·m/rad
        JᵀK_C J + K_G + K_B (18); not symmetric in general when K_G or K_B is present.
    C_q : ndarray, shape (n, n), N·m·s/rad
        JᵀC_C J (19).
    K_J : ndarray, shape (n, n)
        The "classical" (incomplete) term JᵀK_C J.
    K_G : ndarray, shape (n, n)
        Geometric stiffness of the wrench (17) (zeros if no wrench).
    K_B : ndarray, shape (n, n)
        JᵀC_C J̇ (zeros if no joint velocity).
    K_N, C_N : ndarray, shape (n, n), or None
        The null-space stiffness NᵀK_n N (N·m/rad) and damping NᵀD_n N (N·m·s/rad)
        included in K_q and C_q (`with_nullspace`); None without.
    """

    K_q: np.ndarray
    C_q: np.ndarray
    K_J: np.ndarray
    K_G: np.ndarray
    K_B: np.ndarray
    K_N: np.ndarray | None = None
    C_N: np.ndarray | None = None


def _jacobian(J, n: int | None = None) -> np.ndarray:
    return as_matrix("J", J, (None, n))


def damping_stiffness(J, C_C, Jdot) -> np.ndarray:
    """K_B = JᵀC_C J̇, the stiffness that Cartesian damping adds through J̇ (eq. 18).

    Parameters
    ----------
    J, Jdot : array_like, shape (m, n)
        Jacobian and its time derivative at (q, q̇), 1/s for J̇'s angular rows.
    C_C : array_like, shape (m, m)
        Cartesian damping, N·s/m and N·m·s/rad.

    Returns
    -------
    ndarray, shape (n, n), N·m/rad
    """
    J = _jacobian(J)
    m, n = J.shape
    C_C = as_matrix("C_C", C_C, (m, m))
    Jdot = as_matrix("Jdot", Jdot, (m, n))
    return J.T @ C_C @ Jdot


def geometric_stiffness(dJ_dq, f) -> np.ndarray:
    """K_G = [∂Jᵀ/∂q_1 f, …, ∂Jᵀ/∂q_n f], eq. (17).

    Parameters
    ----------
    dJ_dq : array_like, shape (n, m, n)
        ``dJ_dq[i] = ∂J/∂q_i``.
    f : array_like, shape (m,)
        Cartesian wrench of eq. (4) (N, N·m).

    Returns
    -------
    ndarray, shape (n, n), N·m/rad
        Column i is (∂J/∂q_i)ᵀ f.
    """
    dJ = np.asarray(dJ_dq, dtype=float)
    if dJ.ndim != 3 or dJ.shape[0] != dJ.shape[2]:
        raise DimensionError(f"Incompatible dimensions of dJ_dq: expected (n, m, n), got {dJ.shape}")
    if not np.all(np.isfinite(dJ)):
        raise InputError("dJ_dq must hold finite numbers")
    f = as_vector("f", f, dJ.shape[1])
    return np.stack([dJ[i].T @ f for i in range(dJ.shape[0])], axis=1)


def cartesian_to_joint(J, K_C, C_C, *, Jdot=None, K_G=None) -> JointImpedance:
    """Map Cartesian stiffness and damping to joint space, eqs. (18)–(19).

    Parameters
    ----------
    J : array_like, shape (m, n)
        Jacobian at the pose (m = 6, n = 7 for the Panda).
    K_C : array_like, shape (m, m)
        Cartesian stiffness, N/m and N·m/rad (need not be symmetric).
    C_C : array_like, shape (m, m)
        Cartesian damping, N·s/m and N·m·s/rad (need not be symmetric).
    Jdot : array_like, shape (m, n), optional
        J̇ at (q, q̇): adds K_B = JᵀC_C J̇ (the ``complete`` mapping).  Omit it for
        the paper's "classical" transformation (or q̇ = 0).
    K_G : array_like, shape (n, n), optional
        Geometric stiffness (17), e.g. from `geometric_stiffness`.

    Returns
    -------
    JointImpedance
    """
    J = _jacobian(J)
    m, n = J.shape
    K_C = as_matrix("K_C", K_C, (m, m))
    C_C = as_matrix("C_C", C_C, (m, m))
    K_J = J.T @ K_C @ J
    C_q = J.T @ C_C @ J
    K_B = np.zeros((n, n)) if Jdot is None else damping_stiffness(J, C_C, Jdot)
    K_G = np.zeros((n, n)) if K_G is None else as_matrix("K_G", K_G, (n, n))
    return JointImpedance(K_q=K_J + K_G + K_B, C_q=C_q, K_J=K_J, K_G=K_G, K_B=K_B)


def generalized_inverse(J, W=None, *, rtol: float = 1e-10) -> np.ndarray:
    """A generalised inverse J* of J, shape (n, m) (Saldarriaga et al. eqs. 20–21).

    For a redundant arm (m < n, full row rank) the weighted right inverse
    J* = W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹, so that J J* = I; W = I gives the Moore–Penrose
    pseudo-inverse, W = M the dynamically consistent inverse.  For m ≥ n the
    (weighted) left inverse or pseudo-inverse.

    Parameters
    ----------
    J : array_like, shape (m, n)
    W : array_like, shape (n, n), optional
        Symmetric positive definite weight (default I).
    rtol : float
        J must have full rank: smallest singular value > rtol · largest.

    Raises
    ------
    ValueError
        J does not have full rank (a singular pose): the message gives its singular values.
    """
    J = _jacobian(J)
    m, n = J.shape
    s = np.linalg.svd(J, compute_uv=False)
    if s.size == 0 or s[-1] <= rtol * s[0]:
        raise InputError(
            f"J must have full rank {min(m, n)} for a generalised inverse; singular values "
            + ", ".join(f"{v:.3g}" for v in s)
        )
    if W is None:
        return np.linalg.pinv(J)
    W = check_spd("W", W, size=n)
    if m <= n:
        WiJt = np.linalg.solve(W, J.T)
        return WiJt @ np.linalg.inv(J @ WiJt)
    return np.linalg.solve(J.T @ W @ J, J.T @ W)


def joint_to_cartesian(J, K_q, C_q, *, K_G=None, K_B=None, W=None) -> tuple[np.ndarray, np.ndarray]:
    """Cartesian K_C, C_C from joint K_q, C_q, eqs. (20)–(21).

    K_C = (Jᵀ)* (K_q - K_G - K_B) J*, C_C = (Jᵀ)* C_q J*, with J* =
    `generalized_inverse` (J, W) and (Jᵀ)* = (J*)ᵀ.  For a redundant arm this
    inverts `cartesian_to_joint` exactly (J J* = I); joint matrices that are not
    of the form JᵀXJ are projected (their null-space part is lost).

    Parameters
    ----------
    J : array_like, shape (m, n)
    K_q, C_q : array_like, shape (n, n)
        Joint stiffness (N·m/rad) and damping (N·m·s/rad).
    K_G, K_B : array_like, shape (n, n), optional
        The geometric and damping stiffness terms to remove first.
    W : array_like, shape (n, n), optional
        Weight of the generalised inverse (default I: Moore–Penrose).

    Returns
    -------
    K_C, C_C : ndarray, shape (m, m)
    """
    J = _jacobian(J)
    n = J.shape[1]
    K_q = as_matrix("K_q", K_q, (n, n))
    C_q = as_matrix("C_q", C_q, (n, n))
    K = K_q.copy()
    if K_G is not None:
        K = K - as_matrix("K_G", K_G, (n, n))
    if K_B is not None:
        K = K - as_matrix("K_B", K_B, (n, n))
    Js = generalized_inverse(J, W)
    return Js.T @ K @ Js, Js.T @ C_q @ Js


def jacobian_derivatives(robot, q, frame: str) -> np.ndarray:
    """∂J/∂q_i of a frame Jacobian, shape (n, 6, n), exactly: ∂J/∂q_i = J̇(q, e_i).

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (n,), rad
    frame : str
        Frame of the Jacobian (``LOCAL_WORLD_ALIGNED``, rows v then ω).
    """
    n = robot.n
    eye = np.eye(n)
    return np.stack([robot.frame_jacobian_dot(q, eye[i], frame) for i in range(n)])


def robot_joint_impedance(robot, q, frame: str, K_C, C_C, *, f=None, qd=None):
    """The complete mapping (18)–(19) for a `Robot` at pose q.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (n,), rad
    frame : str
        Frame whose twist the Cartesian impedance acts on (e.g. ``panda_hand_tcp``).
    K_C, C_C : array_like, shape (6, 6)
        In the frame's ``LOCAL_WORLD_ALIGNED`` axes: rows and columns x, y, z, rx, ry, rz.
    f : array_like, shape (6,), optional
        External wrench (N, N·m): adds K_G (17).
    qd : array_like, shape (n,), optional
        Joint velocity (rad/s): adds K_B = JᵀC_C J̇(q, q̇).

    Returns
    -------
    imp : JointImpedance
    J : ndarray, shape (6, n)
    Jdot : ndarray, shape (6, n) or None
    """
    J = robot.frame_jacobian(q, frame)
    Jdot = None if qd is None else robot.frame_jacobian_dot(q, qd, frame)
    K_G = None if f is None else geometric_stiffness(jacobian_derivatives(robot, q, frame), f)
    return cartesian_to_joint(J, K_C, C_C, Jdot=Jdot, K_G=K_G), J, Jdot


def nullspace_projector(J, M=None) -> np.ndarray:
    """N = I − J̄J, shape (n, n): the projector on the null space of J (Khatib 1987).

    With M, J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹ is the dynamically consistent inverse (the
    `generalized_inverse` weighted by M): Nᵀ projects torques so that they cause no
    acceleration of the task, J M⁻¹Nᵀ = 0.  Without M, J̄ = J⁺ (Moore–Penrose) and N is
    the orthogonal projector (what franka_example_controllers' Cartesian impedance
    example uses).  Either way J N = 0, N² = N and rank N = n − rank J.

    Parameters
    ----------
    J : array_like, shape (m, n)
        Full row rank m < n.
    M : array_like, shape (n, n), optional
        Joint inertia, kg·m² (symmetric positive definite).

    Returns
    -------
    ndarray, shape (n, n)

    Raises
    ------
    InputError
        J is not of full row rank (a singular pose) or not wide (m ≥ n has no null space).
    """
    J = _jacobian(J)
    m, n = J.shape
    if m >= n:
        raise InputError(f"J: a null space needs more joints than task rows; J is {m}×{n}")
    return np.eye(n) - generalized_inverse(J, M) @ J


def nullspace_basis(J, *, rtol: float = 1e-10) -> np.ndarray:
    """Z, shape (n, n − m): an orthonormal basis of the null space of J (from its SVD).

    Columns are signed so that each one's entry of largest magnitude is positive (the basis
    is then a function of J alone, not of the SVD routine).

    Raises
    ------
    InputError
        J is not of full row rank or not wide.
    """
    J = _jacobian(J)
    m, n = J.shape
    if m >= n:
        raise InputError(f"J: a null space needs more joints than task rows; J is {m}×{n}")
    _, s, Vt = np.linalg.svd(J)
    if s[-1] <= rtol * s[0]:
        raise InputError("J must have full row rank for its null space; singular values "
                         + ", ".join(f"{v:.3g}" for v in s))
    Z = Vt[m:].T.copy()
    for k in range(Z.shape[1]):
        if Z[np.argmax(np.abs(Z[:, k])), k] < 0:
            Z[:, k] = -Z[:, k]
    return Z


def nullspace_impedance(J, M, K_n, D_n) -> tuple[np.ndarray, np.ndarray]:
    """(K_N, C_N) = (NᵀK_n N, NᵀD_n N), N the dynamically consistent `nullspace_projector`.

    Parameters
    ----------
    J : array_like, shape (m, n)
        Task Jacobian at the pose, m < n.
    M : array_like, shape (n, n)
        Joint inertia at the pose, kg·m².
    K_n, D_n : array_like, shape (n, n)
        Joint-space null-space stiffness (N·m/rad) and damping (N·m·s/rad); symmetric
        positive semi-definite for a passive term.

    Returns
    -------
    K_N, C_N : ndarray, shape (n, n)
        Symmetric when K_n, D_n are; they vanish on the range of M⁻¹Jᵀ.
    """
    J = _jacobian(J)
    n = J.shape[1]
    K_n = as_matrix("K_n", K_n, (n, n))
    D_n = as_matrix("D_n", D_n, (n, n))
    N = nullspace_projector(J, as_matrix("M", M, (n, n)))
    return N.T @ K_n @ N, N.T @ D_n @ N


def with_nullspace(imp: JointImpedance, J, M, K_n, D_n) -> JointImpedance:
    """``imp`` with the null-space terms added: K_q + NᵀK_n N, C_q + NᵀD_n N (`nullspace_impedance`)."""
    K_N, C_N = nullspace_impedance(J, M, K_n, D_n)
    return JointImpedance(K_q=imp.K_q + K_N, C_q=imp.C_q + C_N, K_J=imp.K_J, K_G=imp.K_G, K_B=imp.K_B,
                          K_N=K_N, C_N=C_N)
