"""The law (2) of Coleman et al. in task coordinates (their Remark 2): a potential V_d(x) of
x = h(q) and a task damping D_x, constant or recomputed at the current pose."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from impedance_synth.core.errors import SpecError
from impedance_synth.core.validate import as_vector, check_spd
from impedance_synth.opspace.maps import JointCoordinates, TaskMap
from impedance_synth.robots.robot import Robot
from impedance_synth.sim.controllers.base import Controller, gain_matrix, online_damping, same_robot
from impedance_synth.sim.kinematics import TaskKinematics

__all__ = ["TaskPotential"]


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
    nullspace : (K_n, D_n), optional
        On a redundant arm, the null-space stiffness (N·m/rad) and damping
        (N·m·s/rad) of a ``nullspace`` design, n×n each: the law gains

            τ_n = −N(q)ᵀ(K_n N(q)(q − q*) + D_n N(q) q̇),  N = I − J̄J,  J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹,

        with the dynamically consistent projector of the design
        (`impedance_synth.design.mapping.nullspace_projector`), whose linearisation at q*
        is the design's NᵀK_nN, NᵀD_nN.  N depends on q, so this spring has no storage
        function: the run then has no H_d (and no energy-balance check).
    """

    name = "task_potential"

    def __init__(self, robot: Robot, h: TaskMap, potential, D, q_star, *, gravity_compensation: bool = True,
                 nullspace=None):
        self.robot, self.h_c = robot, same_robot(h, robot, "TaskPotential: h")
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
        self.K_n = self.D_n = None
        if nullspace is not None:
            n = robot.n
            if m >= n:
                raise SpecError(f"TaskPotential: nullspace needs fewer task coordinates ({m}) than joints ({n})")
            self.K_n = gain_matrix("K_n", nullspace[0], n)
            self.D_n = gain_matrix("D_n", nullspace[1], n)

    def nullspace_torque(self, q, qd, J) -> np.ndarray | float:
        """τ_n = −Nᵀ(K_n N (q − q*) + D_n N q̇), N·m (0 without a null-space term); J = J(q)."""
        if self.K_n is None:
            return 0.0
        M = pin.crba(self.robot.model, self._gdata, q)
        M = np.triu(M) + np.triu(M, 1).T
        # N = I − J̄J of `design.mapping.nullspace_projector`, written out: that function validates
        # its arguments (an SVD of J, an SPD check of M) at every call, which a 1 kHz loop pays for.
        MiJt = np.linalg.solve(M, J.T)
        N = np.eye(self.n) - MiJt @ np.linalg.solve(J @ MiJt, J)
        return -N.T @ (self.K_n @ (N @ (q - self.q_star)) + self.D_n @ (N @ qd))

    def joint_reference(self, t):
        """q* at every time t, shape (T, n): the posture of the null-space spring."""
        return np.tile(self.q_star, (np.atleast_1d(t).size, 1))

    def task_jacobian(self, q):
        return self.h_c.jacobian(q)

    def damping_matrix(self, q) -> np.ndarray:
        """D_x at pose q, shape (m, m)."""
        return self.D if not self.online else online_damping(self._D_of, q, self.h_c.dim, "D_x(q)")

    def torque(self, t, q, qd):
        x, J = self._kin.evaluate(q)
        F = np.real(self.potential.gradient(x)) + self.damping_matrix(q) @ (J @ qd)
        return self.gravity_torque(q) - J.T @ F + self.nullspace_torque(q, qd, J)

    def storage(self, q, qd):
        """H_d = ½ q̇ᵀM(q)q̇ + V_d(h(q)), J (None if V_d has no value, only a gradient)."""
        H, _ = self.energy_series(np.asarray(q, dtype=float)[None], np.asarray(qd, dtype=float)[None])
        return None if H is None else float(H[0])

    def dissipation(self, q, qd):
        """ẋᵀ D_x(q) ẋ, W (None with a null-space term)."""
        if self.K_n is not None:
            return None
        return float(self.energy_series(np.asarray(q, dtype=float)[None], np.asarray(qd, dtype=float)[None])[1][0])

    def energy_series(self, Q, QD):
        """H_d = ½ q̇ᵀMq̇ + V_d(h(q)) and ẋᵀD_x ẋ at every sample."""
        if self.K_n is not None:
            return None, None  # N(q) varies: the null-space spring has no storage function
        Q, QD = np.asarray(Q, dtype=float), np.asarray(QD, dtype=float)
        X, XD = self._kin.evaluate_motion(Q, QD)
        try:
            V = np.array([self.potential.value(x) for x in X])
        except NotImplementedError:
            V = None
        H = None if V is None else V + self.kinetic_energy_series(Q, QD)
        P = np.array([xd @ self.damping_matrix(q) @ xd for q, xd in zip(Q, XD)])
        return H, P

    def linear_feedback(self, q_star):
        """(h_c, [K D_x]) at q*; with a null-space term, in joint coordinates: (q, [K_q D_q]) with
        K_q = JᵀKJ + NᵀK_nN and D_q = JᵀD_xJ + NᵀD_nN at q* (the task and null-space springs together)."""
        if self.K_n is not None:
            qs = np.asarray(q_star, dtype=float)
            J = self.h_c.jacobian(qs)
            K = np.asarray(self.potential.hessian(), dtype=float)
            M = self.robot.mass_matrix(qs)
            MiJt = np.linalg.solve(M, J.T)
            N = np.eye(self.n) - MiJt @ np.linalg.solve(J @ MiJt, J)
            K_q = J.T @ (0.5 * (K + K.T)) @ J + N.T @ self.K_n @ N
            D_q = J.T @ self.damping_matrix(qs) @ J + N.T @ self.D_n @ N
            return JointCoordinates(self.robot, list(range(1, self.n + 1))), np.hstack([K_q, D_q])
        K = np.asarray(self.potential.hessian(), dtype=float)
        return self.h_c, np.hstack([0.5 * (K + K.T), self.damping_matrix(np.asarray(q_star, dtype=float))])

    def describe(self):
        return {"type": self.name, "equation": "Coleman et al. (2), Remark 2", "labels": self.h_c.labels,
                "x_star": self.r.tolist(), "D": "online D_x(q)" if self.online else self.D.tolist(),
                "gravity_compensation": self.gravity_compensation,
                "nullspace": None if self.K_n is None else {
                    "projector": "dynamically_consistent", "K_n": self.K_n.tolist(), "D_n": self.D_n.tolist()}}
