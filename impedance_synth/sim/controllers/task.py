"""The law (2) of Coleman et al. in task coordinates (their Remark 2): a potential V_d(x) of
x = h(q) and a task damping D_x, constant or recomputed at the current pose."""

from __future__ import annotations

import numpy as np

from impedance_synth.core.validate import as_vector, check_spd
from impedance_synth.opspace.maps import TaskMap
from impedance_synth.robots.robot import Robot
from impedance_synth.sim.controllers.base import Controller, online_damping, same_robot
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
    """

    name = "task_potential"

    def __init__(self, robot: Robot, h: TaskMap, potential, D, q_star, *, gravity_compensation: bool = True):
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

    def damping_matrix(self, q) -> np.ndarray:
        """D_x at pose q, shape (m, m)."""
        return self.D if not self.online else online_damping(self._D_of, q, self.h_c.dim, "D_x(q)")

    def torque(self, t, q, qd):
        x, J = self._kin.evaluate(q)
        F = np.real(self.potential.gradient(x)) + self.damping_matrix(q) @ (J @ qd)
        return self.gravity_torque(q) - J.T @ F

    def storage(self, q, qd):
        """H_d = ½ q̇ᵀM(q)q̇ + V_d(h(q)), J (None if V_d has no value, only a gradient)."""
        H, _ = self.energy_series(np.asarray(q, dtype=float)[None], np.asarray(qd, dtype=float)[None])
        return None if H is None else float(H[0])

    def dissipation(self, q, qd):
        """ẋᵀ D_x(q) ẋ, W."""
        return float(self.energy_series(np.asarray(q, dtype=float)[None], np.asarray(qd, dtype=float)[None])[1][0])

    def energy_series(self, Q, QD):
        """H_d = ½ q̇ᵀMq̇ + V_d(h(q)) and ẋᵀD_x ẋ at every sample."""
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
        K = np.asarray(self.potential.hessian(), dtype=float)
        return self.h_c, np.hstack([0.5 * (K + K.T), self.damping_matrix(np.asarray(q_star, dtype=float))])

    def describe(self):
        return {"type": self.name, "equation": "Coleman et al. (2), Remark 2", "labels": self.h_c.labels,
                "x_star": self.r.tolist(), "D": "online D_x(q)" if self.online else self.D.tolist(),
                "gravity_compensation": self.gravity_compensation}
