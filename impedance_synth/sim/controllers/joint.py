"""Joint-space energy shaping and damping of Coleman et al.: the law (2) for any potential
(`JointPotential`) and its PD case (8) (`JointPD`), with a constant damping matrix or one
recomputed at the current pose (the online variant of their Fig. 8).

The damping designs themselves (Coleman Prop. 1, the naive 2ξ√K) are not made here: the
controllers take the matrix D, or a callable returning it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from impedance_synth.core.validate import as_vector, check_spd
from impedance_synth.core.errors import DimensionError
from impedance_synth.opspace.maps import JointCoordinates
from impedance_synth.robots.robot import Robot
from impedance_synth.sim.controllers.base import Controller, gain_matrix, online_damping

__all__ = ["JointPotential", "JointPD"]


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
        return self.D if not self.online else online_damping(self._D_of, q, self.n, "D(q)")

    def torque(self, t, q, qd):
        return (-np.asarray(self.grad_V_d(q - self.q_star), dtype=float) - self.damping_matrix(q) @ qd
                + self.gravity_torque(q))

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
        Kmat = check_spd("K", gain_matrix("K", K, n), size=n)
        self.K = Kmat
        super().__init__(robot, q_star, lambda e: Kmat @ e, D, V_d=lambda e: 0.5 * float(e @ Kmat @ e),
                         hessian=lambda e: Kmat, gravity_compensation=gravity_compensation)

    def describe(self):
        d = super().describe()
        d.update(type="joint_pd", equation="Coleman et al. (8)", K=self.K.tolist())
        return d
