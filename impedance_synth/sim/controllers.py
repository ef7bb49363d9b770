"""Controllers for the simulated arm, each following one paper's equation.

Every controller maps the measured state (t, q, q̇) to joint torques τ, shape
(n,), N·m.  The simulation calls it at the control rate and holds τ constant
between calls (zero-order hold), whatever the physics step.  The controller
computes with its own model of the arm — the `Robot` on Pinocchio — never
with the simulator's, so a mismatch between the two would show in the
trajectories.

* `OpSpaceImpedance` — energy shaping and damping injection in an operation
  space with gravity compensation, Larby & Forni eqs (2)–(3); storage (1).
* `JointPD` — joint PD plus gravity compensation with a full damping matrix,
  Coleman et al. eq. (8); the damping matrix is constant or recomputed at the
  current pose at every control tick from a callable q ↦ D(q) (the online
  variant of their experiment, Fig. 8).
* `JointPotential` — the control law (2) of Coleman et al. for any desired
  potential V_d given by its gradient, e.g. the C11 potential of
  `impedance_synth.design.damping.coleman_c11_potential`.
* `JointImpedanceTracking` — joint-based Cartesian impedance with the mapping
  of Saldarriaga et al. eqs (18)–(19), K_q = JᵀK_C J (+ K_B), C_q = JᵀC_C J,
  K_B = JᵀC_C J̇, tracking a joint reference such as `circle_reference` (§5).

The damping designs themselves (Coleman Prop. 1, the naive 2ξ√K) are not
made here: `JointPD` takes the matrix D, or a callable returning it.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from impedance_synth.core.validate import as_matrix, as_vector, check_spd
from impedance_synth.core.errors import DimensionError, InputError, SpecError
from impedance_synth.opspace.maps import AXES, FrameHeight, FramePosition, JointCoordinates, Stack, TaskMap
from impedance_synth.robots.ik import damped_least_squares
from impedance_synth.robots.robot import Robot

__all__ = [
    "Controller",
    "OpSpaceImpedance",
    "JointPD",
    "JointPotential",
    "JointImpedanceTracking",
    "JointTrajectory",
    "TaskPotential",
    "circle_reference",
    "TaskKinematics",
]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


# --------------------------------------------------------------------------------------------
# Fast task kinematics: value and Jacobian of a task map in one Pinocchio pass
# --------------------------------------------------------------------------------------------


class TaskKinematics:
    """h(q) and J(q) of a task map from one Pinocchio pass, for the control loop.

    A `TaskMap` evaluates each component separately (one forward-kinematics pass
    per call); at a 1 kHz control rate that cost dominates.  This evaluator runs
    ``computeJointJacobians`` once per state, reads each distinct frame once,
    and forms z and J with two products by constant selection matrices:

        ρ(q) = [p_1; …; p_F; q],            z = S_z ρ(q),
        Φ(q) = [J_1; …; J_F; (J_com); I],    J = S_J Φ(q),

    with p_f the world position of frame f and J_f its LOCAL_WORLD_ALIGNED
    Jacobian (6 × n), and J_com the centre-of-mass Jacobian when ``with_com``
    (rows that no coordinate selects; a controller uses them for gravity).
    A `FramePosition` selects axes of p_f and of the linear rows of J_f, a
    `FrameHeight` projects them on the direction against gravity, a
    `JointCoordinates` component selects entries of q and rows of I.  It gives
    the same numbers as ``h.value(q)`` and ``h.jacobian(q)``.

    ρ and Φ are filled in place in buffers allocated once (`raw`): in the
    simulation loop, allocating a dozen small arrays per tick costs more than
    the arithmetic.

    Parameters
    ----------
    h : TaskMap
        A `FramePosition`, `FrameHeight`, `JointCoordinates` or a `Stack` of
        them; any other map falls back to its own ``value`` and ``jacobian``
        (``raw`` is then unavailable).
    with_com : bool
        Put J_com (3 × n) in Φ, after the frame Jacobians.

    Attributes
    ----------
    S_z : ndarray, shape (dim, 3F + n)
    S_J : ndarray, shape (dim, R), R = 6F (+ 3) + n
    com_rows : slice
        Rows of J_com in Φ (empty without ``with_com``).
    """

    def __init__(self, h: TaskMap, *, with_com: bool = False):
        self.h = h
        self.robot = h.robot
        self.model = h.robot.model
        self.data = self.model.createData()
        n = self.model.nv
        self.dim = h.dim
        comps = h.components if isinstance(h, Stack) else [h]
        self.generic = not all(isinstance(c, (FramePosition, FrameHeight, JointCoordinates)) for c in comps)
        self.with_com = bool(with_com)
        fids: list[int] = []
        for c in comps:
            if isinstance(c, (FramePosition, FrameHeight)):
                fid = self.model.getFrameId(c.frame)
                if fid not in fids:
                    fids.append(fid)
        F = len(fids)
        self.frame_ids = tuple(fids)
        n_com = 3 if self.with_com else 0
        self.com_rows = slice(6 * F, 6 * F + n_com)
        R = 6 * F + n_com + n
        S_z = np.zeros((self.dim, 3 * F + n))
        S_J = np.zeros((self.dim, R))
        row = 0
        for c in comps:
            if isinstance(c, FramePosition):
                f = fids.index(self.model.getFrameId(c.frame))
                for i, a in enumerate(c.axes):
                    S_z[row + i, 3 * f + AXES[a]] = 1.0
                    S_J[row + i, 6 * f + AXES[a]] = 1.0
            elif isinstance(c, FrameHeight):
                f = fids.index(self.model.getFrameId(c.frame))
                g = np.array(self.model.gravity.linear, dtype=float)
                up = -g / np.linalg.norm(g)
                S_z[row, 3 * f:3 * f + 3] = up
                S_J[row, 6 * f:6 * f + 3] = up
            elif isinstance(c, JointCoordinates):
                for i, j in enumerate(c.joints):
                    jj = self.robot.joint_index(j)
                    S_z[row + i, 3 * F + jj] = 1.0
                    S_J[row + i, 6 * F + n_com + jj] = 1.0
            row += c.dim
        self.S_z, self.S_J = S_z, S_J
        # Buffers.  work = [ρ (3F + n); spare (R); 1]: `OpSpaceImpedance` writes Φq̇ into the spare
        # part and applies its law to the whole vector.
        self.work = np.zeros(3 * F + n + R + 1)
        self.work[-1] = 1.0
        self.rho = self.work[:3 * F + n]
        self.spare = self.work[3 * F + n:3 * F + n + R]
        self.Phi = np.zeros((R, n))
        self.Phi[R - n:] = np.eye(n)
        # Views of data.oMf[f].translation: the frame Jacobian call updates them in place.
        p = [self.data.oMf[f].translation for f in fids]
        self._slots = [(fid, slice(6 * i, 6 * i + 6), p[i], slice(3 * i, 3 * i + 3)) for i, fid in enumerate(fids)]
        self._q_slot = slice(3 * F, 3 * F + n)

    def __reduce__(self):
        # The buffers hold views of the Pinocchio data: a copy is built anew, not copied.
        return (_task_kinematics, (self.h, self.with_com))

    def raw(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ρ(q), Φ(q)), shapes (3F + n,) and (R, n): views of the evaluator's buffers, valid until the next call."""
        model, data, Phi, rho = self.model, self.data, self.Phi, self.rho
        pin.computeJointJacobians(model, data, q)
        for fid, rows, p, cols in self._slots:
            Phi[rows] = pin.getFrameJacobian(model, data, fid, _LWA)  # also updates p, a view of data.oMf[fid]
            rho[cols] = p
        if self.with_com:
            Phi[self.com_rows] = pin.jacobianCenterOfMass(model, data, False)  # from the joint Jacobians above
        rho[self._q_slot] = q
        return rho, Phi

    def evaluate(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(h(q), J(q)) with shapes (dim,) and (dim, n)."""
        if self.generic:
            return self.h.value(q), self.h.jacobian(q)
        rho, Phi = self.raw(q)
        return self.S_z @ rho, self.S_J @ Phi

    def evaluate_many(self, Q: np.ndarray, *, jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """h and J at every row of Q, shapes (T, dim) and (T, dim, n) (None without ``jacobian``).

        One Pinocchio pass per row as in `evaluate` (forward kinematics only
        without ``jacobian``); the products with S_z and S_J are done once on the
        stacked arrays.
        """
        Q = np.asarray(Q, dtype=float)
        T = Q.shape[0]
        if self.generic:
            Z = np.array([self.h.value(q) for q in Q]).reshape(T, self.dim)
            return Z, (np.array([self.h.jacobian(q) for q in Q]).reshape(T, self.dim, -1) if jacobian else None)
        rho_all = np.empty((T, self.rho.size))
        if jacobian:
            Phi_all = np.empty((T,) + self.Phi.shape)
            for i in range(T):
                rho_all[i], Phi_all[i] = self.raw(Q[i])
            return rho_all @ self.S_z.T, self.S_J @ Phi_all
        model, data = self.model, self.data
        for i in range(T):
            pin.forwardKinematics(model, data, Q[i])
            for fid, _, p, cols in self._slots:
                pin.updateFramePlacement(model, data, fid)
                rho_all[i, cols] = p
        rho_all[:, self._q_slot] = Q
        return rho_all @ self.S_z.T, None


def _task_kinematics(h: TaskMap, with_com: bool) -> TaskKinematics:
    return TaskKinematics(h, with_com=with_com)


# --------------------------------------------------------------------------------------------
# Base class
# --------------------------------------------------------------------------------------------


class Controller(ABC):
    """A feedback law τ = u(t, q, q̇) for a `Robot`.

    Subclasses give ``torque`` and, where the closed loop has one, the storage
    function H_d (the desired energy) and the power dissipated by the damping
    injection, which the simulation uses for its energy-balance check.
    """

    robot: Robot
    name: str = "controller"

    @property
    def n(self) -> int:
        return self.robot.n

    @abstractmethod
    def torque(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Joint torques τ, shape (n,), N·m, at time t (s) and state (q, q̇)."""

    def storage(self, q, qd) -> float | None:
        """H_d(q, q̇), J, or None when the closed loop has no storage function."""
        return None

    def dissipation(self, q, qd) -> float | None:
        """Power removed by the damping injection at (q, q̇), W (≥ 0), or None."""
        return None

    def storage_series(self, Q: np.ndarray, QD: np.ndarray) -> np.ndarray | None:
        """`storage` at every sample of a trajectory, shape (T,), or None."""
        if self.storage(Q[0], QD[0]) is None:
            return None
        return np.array([self.storage(q, v) for q, v in zip(Q, QD)])

    def dissipation_series(self, Q: np.ndarray, QD: np.ndarray) -> np.ndarray | None:
        """`dissipation` at every sample of a trajectory, shape (T,), or None."""
        if self.dissipation(Q[0], QD[0]) is None:
            return None
        return np.array([self.dissipation(q, v) for q, v in zip(Q, QD)])

    def energy_series(self, Q: np.ndarray, QD: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(`storage_series`, `dissipation_series`) of a trajectory; subclasses may share one pass."""
        return self.storage_series(Q, QD), self.dissipation_series(Q, QD)

    def linear_feedback(self, q_star) -> tuple[TaskMap, np.ndarray] | None:
        """(h_c, K) with K = [K1 K2], shape (N, 2N): the controller linearised at q*.

        The state feedback F_c = −K [z_c − z*; ż_c] of Larby & Forni (7c) that the
        controller reduces to near q*, for the linear prediction of the response.
        None when the controller has no such form.
        """
        return None

    def task_reference(self, t: np.ndarray) -> np.ndarray | None:
        """The reference of ``h_c`` at the times t, shape (T, N), for a controller that tracks a
        moving one; None (the default) for a fixed reference."""
        return None

    def reset(self) -> None:
        """Forget any internal state before a new run."""

    def describe(self) -> dict:
        """Settings for the simulation summary (JSON-ready)."""
        return {"type": type(self).__name__}


def _online_damping(D_of: Callable, q, size: int, name: str) -> np.ndarray:
    """D_of(q), checked to be (size, size): the damping of an online controller at pose q."""
    D = np.asarray(D_of(q), dtype=float)
    if D.shape != (size, size):
        raise DimensionError(f"Incompatible dimensions of {name}: expected ({size}, {size}), got {D.shape}")
    return D


def _gain_matrix(name: str, v, N: int) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        a = np.full(N, float(a))
    if a.ndim == 1:
        a = np.diag(as_vector(name, a, N))
    return as_matrix(name, a, (N, N))


# --------------------------------------------------------------------------------------------
# Larby & Forni (2)–(3)
# --------------------------------------------------------------------------------------------


class OpSpaceImpedance(Controller):
    """Operation-space energy shaping and damping injection, Larby & Forni eqs (2)–(3).

        τ = J_c(q)ᵀ F_c + ∂U/∂q,     F_c = K (r − h_c(q)) − B J_c(q) q̇,

    with K = diag(k), B = diag(b) (or full matrices).  With K symmetric
    positive definite and B positive semi-definite the closed loop is passive
    with storage (1), H_d = ½ q̇ᵀM(q)q̇ + ½ (h_c(q) − r)ᵀK(h_c(q) − r)
    (Theorem 1).

    Parameters
    ----------
    robot : Robot
    h_c : TaskMap
        z_c = h_c(q), N coordinates (where the springs and dampers act).
    k : array_like, shape (N,) or (N, N)
        Stiffness, N/m or N·m/rad per coordinate (a matrix: full stiffness).
    b : array_like, shape (N,) or (N, N)
        Damping, N·s/m or N·m·s/rad.
    r : array_like, shape (N,)
        Reference r, in the coordinates of z_c.
    gravity_compensation : bool
        Add ∂U/∂q = g(q) (default True).
    """

    name = "opspace"

    def __init__(self, robot: Robot, h_c: TaskMap, k, b, r, *, gravity_compensation: bool = True):
        if h_c.robot is not robot:
            raise SpecError("OpSpaceImpedance: h_c must be a map of the same robot")
        self.robot, self.h_c = robot, h_c
        N = h_c.dim
        self.K = _gain_matrix("k", k, N)
        self.B = _gain_matrix("b", b, N)
        self.r = as_vector("r", r, N)
        for a in (self.K, self.B, self.r):
            a.flags.writeable = False  # the law below is precomputed from them
        self.gravity_compensation = bool(gravity_compensation)
        self._kin = kin = TaskKinematics(h_c, with_com=self.gravity_compensation)
        self._gdata = robot.model.createData()
        self._diag = bool(np.all(self.K == np.diag(np.diag(self.K))) and np.all(self.B == np.diag(np.diag(self.B))))
        if not kin.generic:
            # With z = S_z ρ and J = S_J Φ (see TaskKinematics), (2)-(3) is one affine map of
            # w = [ρ; Φ q̇; 1] followed by Φᵀ:  τ = Φᵀ (S_Jᵀ K (r − S_z ρ) − S_Jᵀ B S_J Φ q̇ + c_g),
            # the gravity torque g(q) = ∂U/∂q = −m J_comᵀ g₀ entering through the J_com rows of Φ
            # (c_g = −m g₀ there, zero elsewhere).  Two small matrix products per tick instead of
            # a dozen: the law is evaluated at the control rate.
            S_z, S_J = kin.S_z, kin.S_J
            c = S_J.T @ self.K @ self.r
            if self.gravity_compensation:
                c[kin.com_rows] = -pin.computeTotalMass(robot.model) * np.array(robot.model.gravity.linear)
            self._G = np.hstack([-S_J.T @ self.K @ S_z, -S_J.T @ self.B @ S_J, c[:, None]])
            self._x = np.empty(self._G.shape[0])

    def torque(self, t, q, qd):
        kin = self._kin
        if kin.generic:
            z, J = kin.evaluate(q)
            tau = J.T @ (self.K @ (self.r - z) - self.B @ (J @ qd))
            if self.gravity_compensation:
                tau += pin.computeGeneralizedGravity(self.robot.model, self._gdata, q)
            return tau
        # τ = Φᵀ G [ρ; Φq̇; 1], in the evaluator's buffers (kin.work = [ρ; spare; 1])
        _, Phi = kin.raw(q)
        np.dot(Phi, qd, out=kin.spare)
        x = self._x
        np.dot(self._G, kin.work, out=x)
        return x @ Phi

    def storage(self, q, qd):
        """H_d of eq. (1): ½ q̇ᵀM(q)q̇ + ½ (h_c(q) − r)ᵀK(h_c(q) − r), J."""
        z, _ = self._kin.evaluate(np.asarray(q, dtype=float))
        e = z - self.r
        T = pin.computeKineticEnergy(self.robot.model, self._gdata, np.asarray(q, float), np.asarray(qd, float))
        return float(T + 0.5 * e @ self.K @ e)

    def dissipation(self, q, qd):
        """ż_cᵀ B ż_c, W: the power of the damping injection (Theorem 1's proof)."""
        _, J = self._kin.evaluate(np.asarray(q, dtype=float))
        zd = J @ np.asarray(qd, dtype=float)
        return float(zd @ self.B @ zd)

    def energy_series(self, Q, QD):
        """H_d (1) and ż_cᵀBż_c at every sample, from one kinematics pass per sample."""
        model, data = self.robot.model, self._gdata
        Q, QD = np.asarray(Q, dtype=float), np.asarray(QD, dtype=float)
        Z, J = self._kin.evaluate_many(Q)
        E, ZD = Z - self.r, np.einsum("tij,tj->ti", J, QD)
        kinetic = np.array([pin.computeKineticEnergy(model, data, q, qd) for q, qd in zip(Q, QD)])
        H = kinetic + 0.5 * np.einsum("ti,ij,tj->t", E, self.K, E)
        return H, np.einsum("ti,ij,tj->t", ZD, self.B, ZD)

    def linear_feedback(self, q_star):
        return self.h_c, np.hstack([self.K, self.B])

    def describe(self):
        return {"type": "opspace", "equation": "Larby & Forni (2)-(3)", "labels": self.h_c.labels,
                "k": np.diag(self.K).tolist() if self._diag else self.K.tolist(),
                "b": np.diag(self.B).tolist() if self._diag else self.B.tolist(),
                "r": self.r.tolist(), "gravity_compensation": self.gravity_compensation}


# --------------------------------------------------------------------------------------------
# Coleman et al. (2), (8)
# --------------------------------------------------------------------------------------------


class JointPotential(Controller):
    """Energy shaping with a desired potential V_d and damping, Coleman et al. eq. (2).

        τ = ∂V/∂q − ∂V_d/∂q − D q̇,

    ∂V/∂q = g(q) being the gravity torque (gravity compensation).  The closed
    loop (5) has the storage H_d = ½ q̇ᵀM(q)q̇ + V_d(q) and dissipates q̇ᵀD q̇.

    Parameters
    ----------
    robot : Robot
    q_star : array_like, shape (n,)
        Desired configuration q*, rad.
    grad_V_d : callable
        q̃ = q − q* ↦ ∂V_d/∂q, shape (n,), N·m.  Only the gradient is needed to
        control (case C11 of Coleman et al. is given this way).
    D : array_like, shape (n, n), or callable
        Damping matrix (symmetric positive definite, N·m·s/rad), or a callable
        q ↦ D(q) evaluated at the current pose at every control tick (the
        online update of Coleman et al. §3.2).
    V_d : callable, optional
        q̃ ↦ V_d, J: gives the storage H_d for the energy-balance check.
    hessian : callable, optional
        q̃ ↦ ∂²V_d/∂q², for the linear prediction at q* (default: central
        differences of the gradient).
    """

    name = "joint_potential"

    def __init__(self, robot: Robot, q_star, grad_V_d: Callable, D, *, V_d: Callable | None = None,
                 hessian: Callable | None = None, gravity_compensation: bool = True):
        self.robot = robot
        n = robot.n
        self.q_star = as_vector("q_star", q_star, n)
        self.V_d, self.grad_V_d, self._hessian = V_d, grad_V_d, hessian
        g0 = np.asarray(grad_V_d(np.zeros(n)), dtype=float)
        if g0.shape != (n,):
            raise DimensionError(f"Incompatible dimensions of grad_V_d(q̃): expected ({n},), got {g0.shape}")
        self.online = callable(D)
        if self.online:
            self._D_of = D
            self.D = check_spd("D(q*)", D(self.q_star.copy()), size=n)
        else:
            self.D = check_spd("D", D, size=n)
        self.gravity_compensation = bool(gravity_compensation)
        self._gdata = robot.model.createData()

    @classmethod
    def from_potential(cls, robot: Robot, potential, D, **kwargs) -> "JointPotential":
        """From a `impedance_synth.design.damping.Potential` (value, gradient, hessian of q; q_star)."""
        qs = np.asarray(potential.q_star, dtype=float)
        try:
            potential.value(qs)
            V = lambda e: potential.value(qs + e)  # noqa: E731
        except NotImplementedError:
            V = None
        return cls(robot, qs, lambda e: np.real(potential.gradient(qs + e)), D, V_d=V,
                   hessian=lambda e: potential.hessian(qs + e), **kwargs)

    def damping_matrix(self, q) -> np.ndarray:
        """D at pose q: the constant matrix, or D(q) for the online variant, shape (n, n)."""
        return self.D if not self.online else _online_damping(self._D_of, q, self.n, "D(q)")

    def torque(self, t, q, qd):
        tau = -np.asarray(self.grad_V_d(q - self.q_star), dtype=float) - self.damping_matrix(q) @ qd
        if self.gravity_compensation:
            tau += pin.computeGeneralizedGravity(self.robot.model, self._gdata, q)
        return tau

    def storage(self, q, qd):
        """H_d of eq. (5): ½ q̇ᵀM(q)q̇ + V_d(q − q*), J (None without V_d)."""
        if self.V_d is None:
            return None
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        T = pin.computeKineticEnergy(self.robot.model, self._gdata, q, qd)
        return float(T + self.V_d(q - self.q_star))

    def dissipation(self, q, qd):
        """q̇ᵀ D q̇, W (eq. (6))."""
        qd = np.asarray(qd, dtype=float)
        return float(qd @ self.damping_matrix(np.asarray(q, dtype=float)) @ qd)

    def stiffness_at_star(self, h: float = 1e-6) -> np.ndarray:
        """Hessian 𝒦 of V_d at q*, shape (n, n): analytic if given, else central differences."""
        n = self.n
        if self._hessian is not None:
            K = np.asarray(self._hessian(np.zeros(n)), dtype=float)
        else:
            K = np.empty((n, n))
            for i in range(n):
                e = np.zeros(n)
                e[i] = h
                K[:, i] = (np.asarray(self.grad_V_d(e)) - np.asarray(self.grad_V_d(-e))) / (2 * h)
        return 0.5 * (K + K.T)

    def linear_feedback(self, q_star):
        h = JointCoordinates(self.robot, list(range(1, self.n + 1)))
        return h, np.hstack([self.stiffness_at_star(), self.damping_matrix(np.asarray(q_star, dtype=float))])

    def describe(self):
        return {"type": self.name, "equation": "Coleman et al. (2)", "q_star": self.q_star.tolist(),
                "D": "online D(q)" if self.online else self.D.tolist(),
                "gravity_compensation": self.gravity_compensation}


class JointPD(JointPotential):
    """Joint PD plus gravity compensation with a full damping matrix, Coleman et al. eq. (8).

        τ = ∂V/∂q − K (q − q*) − D q̇,

    the case V_d = ½ q̃ᵀK q̃ of eq. (7) of `JointPotential`.

    Parameters
    ----------
    robot : Robot
    q_star : array_like, shape (n,)
        Desired configuration q*, rad.
    K : array_like, shape (n, n) or (n,)
        Joint stiffness, N·m/rad, symmetric positive definite.
    D : array_like, shape (n, n), or callable
        Damping matrix, N·m·s/rad, or q ↦ D(q) recomputed at every control tick.
    """

    name = "joint_pd"

    def __init__(self, robot: Robot, q_star, K, D, *, gravity_compensation: bool = True):
        n = robot.n
        Kmat = check_spd("K", _gain_matrix("K", K, n), size=n)
        self.K = Kmat
        super().__init__(robot, q_star, lambda e: Kmat @ e, D, V_d=lambda e: 0.5 * float(e @ Kmat @ e),
                         hessian=lambda e: Kmat, gravity_compensation=gravity_compensation)

    def describe(self):
        d = super().describe()
        d.update(type="joint_pd", equation="Coleman et al. (8)", K=self.K.tolist())
        return d


# --------------------------------------------------------------------------------------------
# Coleman et al. Remark 2: the law (2) in task coordinates
# --------------------------------------------------------------------------------------------


class TaskPotential(Controller):
    """Energy shaping with a potential V_d(x) in task coordinates x = h(q), and task damping.

        τ = ∂V/∂q − J(q)ᵀ (∂V_d/∂x (h(q)) + D_x J(q) q̇),

    the law (2) of Coleman et al. written in the task coordinates of their
    Remark 2 (a damping design made with Λ(q*) in place of M(q*)).  The closed
    loop has the storage H_d = ½ q̇ᵀM(q)q̇ + V_d(h(q)) and dissipates ẋᵀD_x ẋ.
    With V_d = ½ x̃ᵀK x̃ and a constant D_x it is the law (2)–(3) of Larby &
    Forni, `OpSpaceImpedance`, which is the faster choice then.

    Parameters
    ----------
    robot : Robot
    h : TaskMap
        x = h(q), m coordinates.
    potential : impedance_synth.design.damping.Potential
        V_d with ``value``, ``gradient``, ``hessian`` of x and its minimum
        ``q_star`` = x* (in the task coordinates, despite the name).
    D : array_like, shape (m, m), or callable
        Task damping (symmetric positive definite), or q ↦ D_x(q) evaluated at
        every control tick (the online variant).
    q_star : array_like, shape (n,)
        The pose of the design (h(q*) = x*): where D_x(q) is checked and the
        loop is linearised.
    """

    name = "task_potential"

    def __init__(self, robot: Robot, h: TaskMap, potential, D, q_star, *, gravity_compensation: bool = True):
        if h.robot is not robot:
            raise SpecError("TaskPotential: h must be a map of the same robot")
        self.robot, self.h_c = robot, h
        m = h.dim
        self.potential = potential
        self.r = as_vector("x_star", potential.q_star, m)
        self.q_star = as_vector("q_star", q_star, robot.n)
        self.online = callable(D)
        self._D_of = D if self.online else None
        self.D = check_spd("D_x(q*)" if self.online else "D_x", D(self.q_star.copy()) if self.online else D, size=m)
        self.gravity_compensation = bool(gravity_compensation)
        self._kin = TaskKinematics(h)
        self._gdata = robot.model.createData()

    def damping_matrix(self, q) -> np.ndarray:
        """D_x at pose q, shape (m, m)."""
        return self.D if not self.online else _online_damping(self._D_of, q, self.h_c.dim, "D_x(q)")

    def torque(self, t, q, qd):
        x, J = self._kin.evaluate(q)
        F = np.real(self.potential.gradient(x)) + self.damping_matrix(q) @ (J @ qd)
        tau = -(J.T @ F)
        if self.gravity_compensation:
            tau += pin.computeGeneralizedGravity(self.robot.model, self._gdata, q)
        return tau

    def storage(self, q, qd):
        """H_d = ½ q̇ᵀM(q)q̇ + V_d(h(q)), J (None if V_d has no value, only a gradient)."""
        H, _ = self.energy_series(np.asarray(q, dtype=float)[None], np.asarray(qd, dtype=float)[None])
        return None if H is None else float(H[0])

    def dissipation(self, q, qd):
        """ẋᵀ D_x(q) ẋ, W."""
        return float(self.energy_series(np.asarray(q, dtype=float)[None], np.asarray(qd, dtype=float)[None])[1][0])

    def energy_series(self, Q, QD):
        """H_d = ½ q̇ᵀMq̇ + V_d(h(q)) and ẋᵀD_x ẋ at every sample."""
        model, data = self.robot.model, self._gdata
        Q, QD = np.asarray(Q, dtype=float), np.asarray(QD, dtype=float)
        X, J = self._kin.evaluate_many(Q)
        XD = np.einsum("tij,tj->ti", J, QD)
        try:
            V = np.array([self.potential.value(x) for x in X])
        except NotImplementedError:
            V = None
        H = None if V is None else V + np.array([pin.computeKineticEnergy(model, data, q, v) for q, v in zip(Q, QD)])
        P = np.array([xd @ self.damping_matrix(q) @ xd for q, xd in zip(Q, XD)])
        return H, P

    def linear_feedback(self, q_star):
        K = np.asarray(self.potential.hessian(), dtype=float)
        return self.h_c, np.hstack([0.5 * (K + K.T), self.damping_matrix(np.asarray(q_star, dtype=float))])

    def describe(self):
        return {"type": self.name, "equation": "Coleman et al. (2), Remark 2", "labels": self.h_c.labels,
                "x_star": self.r.tolist(), "D": "online D_x(q)" if self.online else self.D.tolist(),
                "gravity_compensation": self.gravity_compensation}


# --------------------------------------------------------------------------------------------
# Saldarriaga et al. (5), (18)–(19), §5
# --------------------------------------------------------------------------------------------


@dataclass
class JointTrajectory:
    """A joint reference q_d(t), q̇_d(t) sampled on a time grid, linearly interpolated.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Increasing sample times, s.
    q : ndarray, shape (T, n)
        q_d at the samples, rad.
    qd : ndarray, shape (T, n)
        q̇_d at the samples, rad/s.
    x : ndarray, shape (T, 3), optional
        The Cartesian path it was computed from (m), for plots.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    x: np.ndarray | None = None

    def __post_init__(self):
        self.t = as_vector("trajectory.t", self.t)
        if np.any(np.diff(self.t) <= 0):
            raise InputError("trajectory.t must be strictly increasing")
        T = self.t.size
        self.q = as_matrix("trajectory.q", self.q, (T, None))
        self.qd = as_matrix("trajectory.qd", self.qd, (T, self.q.shape[1]))
        self._dt = float(self.t[1] - self.t[0]) if T > 1 else 1.0
        self._uniform = T > 1 and np.allclose(np.diff(self.t), self._dt, rtol=1e-9, atol=0)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(q_d(t), q̇_d(t)); held at the end values outside the grid."""
        ts = self.t
        if t <= ts[0]:
            return self.q[0], self.qd[0]
        if t >= ts[-1]:
            return self.q[-1], self.qd[-1]
        if self._uniform:
            i = min(int((t - ts[0]) / self._dt), ts.size - 2)
        else:
            i = int(np.searchsorted(ts, t, side="right")) - 1
        w = (t - ts[i]) / (ts[i + 1] - ts[i])
        return (1 - w) * self.q[i] + w * self.q[i + 1], (1 - w) * self.qd[i] + w * self.qd[i + 1]


def circle_reference(
    robot: Robot,
    frame: str,
    q0,
    *,
    radius: float = 0.1,
    period: float = 13.0 / 3.0,
    duration: float = 13.0,
    dt: float = 1e-3,
    plane: str = "xy",
    ramp: float = 0.5,
    ik_gain: float = 50.0,
    null_gain: float = 5.0,
    damping: float = 1e-4,
) -> JointTrajectory:
    """Joint reference tracing a circle with the frame in a Cartesian plane (Saldarriaga §5).

    The frame starts at its position p0 = h(q0) on the circle of centre
    p0 − ρ e1 (e1 the first axis of ``plane``) and runs around it at constant
    angular speed 2π/period after an ease-in of ``ramp`` seconds; its
    orientation is held at the one of q0.  The joint path comes from
    closed-loop differential inverse kinematics integrated with the Euler rule
    at ``dt``:

        q̇_d = J⁺ (v_d + k_ik e) + (I − J⁺J)(−k_null (q_d − q0)),

    J the 6×n frame Jacobian (world-aligned), J⁺ its damped pseudo-inverse, e the
    position and orientation error (log map) and the null-space term keeping a
    redundant arm near q0 (Saldarriaga's Panda: one redundant degree of freedom).

    Parameters
    ----------
    robot : Robot
    frame : str
        The tracking frame (e.g. ``panda_hand_tcp``).
    q0 : array_like, shape (n,)
        Start configuration, rad (Saldarriaga §5: [0, −π/4, 0, −3π/4, 0, π/2, π/4]).
    radius, period, duration : float
        ρ (m), time per turn (s) and length of the reference (s).  The paper gives
        neither radius nor speed, only "13 seconds … for several cycles"; the
        defaults (0.1 m, three turns in 13 s) are our choice.
    dt : float
        Sample time of the reference, s.
    plane : {"xy", "xz", "yz"}
    ramp : float
        Ease-in time, s: the phase is ω t²/(2 ramp) before ``ramp``, so that the
        reference starts at rest.
    ik_gain, null_gain : float
        k_ik, k_null, 1/s.
    damping : float
        λ² of the damped pseudo-inverse J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹
        (`impedance_synth.robots.ik.damped_least_squares`).

    Returns
    -------
    JointTrajectory
        With ``x`` the commanded Cartesian path, shape (T, 3).
    """
    if plane not in ("xy", "xz", "yz"):
        raise SpecError(f"circle plane must be 'xy', 'xz' or 'yz', got {plane!r}")
    for name, v in (("radius", radius), ("period", period), ("duration", duration), ("dt", dt)):
        if not (math.isfinite(v) and v > 0):
            raise SpecError(f"circle {name} must be a positive number, got {v!r}")
    if not (math.isfinite(ramp) and ramp >= 0):
        raise SpecError(f"circle ramp must be a non-negative number, got {ramp!r}")
    n = robot.n
    q0 = as_vector("q0", q0, n)
    fid = robot.frame_id(frame)
    model, data = robot.model, robot.model.createData()
    a, b = (AXES[plane[0]], AXES[plane[1]])
    e1, e2 = np.eye(3)[a], np.eye(3)[b]
    pin.framesForwardKinematics(model, data, q0)
    p0 = data.oMf[fid].translation.copy()
    R0 = data.oMf[fid].rotation.copy()
    centre = p0 - radius * e1
    omega = 2 * math.pi / period

    def phase(t):
        if ramp > 0 and t < ramp:
            return omega * t * t / (2 * ramp), omega * t / ramp
        return omega * (t - ramp / 2), omega

    T = int(round(duration / dt)) + 1
    ts = np.arange(T) * dt
    qs, qds, xs = np.empty((T, n)), np.empty((T, n)), np.empty((T, 3))
    q = q0.copy()
    I = np.eye(n)
    for i, t in enumerate(ts):
        ph, w = phase(t)
        x_d = centre + radius * (math.cos(ph) * e1 + math.sin(ph) * e2)
        v_d = radius * w * (-math.sin(ph) * e1 + math.cos(ph) * e2)
        pin.computeJointJacobians(model, data, q)
        J = pin.getFrameJacobian(model, data, fid, _LWA)
        oMf = data.oMf[fid]
        err = np.concatenate([x_d - oMf.translation, pin.log3(R0 @ oMf.rotation.T)])
        Jp = damped_least_squares(J, np.eye(6), damping)  # J⁺, shape (n, 6)
        qd = Jp @ (np.concatenate([v_d, np.zeros(3)]) + ik_gain * err) - (I - Jp @ J) @ (null_gain * (q - q0))
        qs[i], qds[i], xs[i] = q, qd, x_d
        q = q + dt * qd
    return JointTrajectory(ts, qs, qds, xs)


class JointImpedanceTracking(Controller):
    """Joint-based Cartesian impedance tracking a joint reference, Saldarriaga et al. §5.

        τ = g(q) + C(q, q̇)q̇ − K_q (q − q_d(t)) − C_q (q̇ − q̇_d(t)),        (5)

    with K_q, C_q from the Cartesian K_C, C_C by eqs (18)–(19) at the current
    state (J and J̇ of ``frame`` at (q, q̇), re-evaluated at every control tick),
    K_G neglected as in §5.  ``with_KB=False`` is the "classical" mapping
    K_q = JᵀK_C J.  The gravity and Coriolis terms are compensated, τ_G of Fig. 1.

    Parameters
    ----------
    robot : Robot
    frame : str
        Frame of the Cartesian impedance (6 coordinates: position, orientation).
    K_C, C_C : array_like, shape (6, 6) or (6,)
        Cartesian stiffness and damping (§5: K_C = diag(3000, 5000, 12000, 100,
        150, 100); C_C = diag(20, 30, 40, 12, 22, 0.75), or C_C2 = √K_C).
    reference : JointTrajectory or callable
        t ↦ (q_d, q̇_d).
    with_KB : bool
        Include K_B = JᵀC_C J̇ in K_q (eq. (18)).
    coriolis_compensation : bool
        Add C(q, q̇)q̇ to the gravity compensation (default True, as in §2).
    """

    name = "joint_impedance"

    def __init__(self, robot: Robot, frame: str, K_C, C_C, reference, *, with_KB: bool = True,
                 coriolis_compensation: bool = True):
        self.robot, self.frame = robot, frame
        self.fid = robot.frame_id(frame)
        self.K_C = _gain_matrix("K_C", K_C, 6)
        self.C_C = _gain_matrix("C_C", C_C, 6)
        if not callable(reference):
            raise SpecError("JointImpedanceTracking: reference must be a JointTrajectory or a callable t -> (q_d, qd_d)")
        self.reference = reference
        self.with_KB = bool(with_KB)
        self.coriolis_compensation = bool(coriolis_compensation)
        self._data = robot.model.createData()
        #: The frame's position, for the tracking error of the simulation's metrics.
        self.h_c = FramePosition(robot, frame)

    def task_reference(self, t: np.ndarray) -> np.ndarray:
        """The frame position of the reference, h(q_d(t)), shape (T, 3), m: what the frame should track."""
        kin = TaskKinematics(self.h_c)
        return kin.evaluate_many(np.array([self.reference(float(tk))[0] for tk in np.atleast_1d(t)]),
                                 jacobian=False)[0]

    def gains(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        """(K_q, C_q) at the state (q, q̇), eqs (18)–(19), by `design.mapping.cartesian_to_joint`."""
        from impedance_synth.design.mapping import cartesian_to_joint

        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        J = self.robot.frame_jacobian(q, self.frame)
        Jdot = self.robot.frame_jacobian_dot(q, qd, self.frame) if self.with_KB else None
        m = cartesian_to_joint(J, self.K_C, self.C_C, Jdot=Jdot)
        return m.K_q, m.C_q

    def _gains_fast(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        # eqs (18)–(19) from one Pinocchio pass: the numbers of `gains`, without its validation
        model, data = self.robot.model, self._data
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        pin.updateFramePlacement(model, data, self.fid)
        J = pin.getFrameJacobian(model, data, self.fid, _LWA)
        K_q = J.T @ (self.K_C @ J)
        if self.with_KB:
            K_q += J.T @ (self.C_C @ pin.getFrameJacobianTimeVariation(model, data, self.fid, _LWA))
        return K_q, J.T @ (self.C_C @ J)

    def torque(self, t, q, qd):
        q_d, qd_d = self.reference(t)
        K_q, C_q = self._gains_fast(q, qd)
        model, data = self.robot.model, self._data
        if self.coriolis_compensation:
            comp = pin.nonLinearEffects(model, data, q, qd)
        else:
            comp = pin.computeGeneralizedGravity(model, data, q)
        return comp - K_q @ (q - q_d) - C_q @ (qd - qd_d)

    def describe(self):
        return {"type": self.name, "equation": "Saldarriaga et al. (5), (18)-(19)", "frame": self.frame,
                "K_C": np.diag(self.K_C).tolist(), "C_C": self.C_C.tolist(), "with_KB": self.with_KB,
                "coriolis_compensation": self.coriolis_compensation}
