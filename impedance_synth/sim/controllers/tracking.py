"""Joint-based Cartesian impedance tracking a joint reference, Saldarriaga et al. (5), (18)–(19), §5."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from impedance_synth.core.errors import SpecError
from impedance_synth.opspace.maps import FramePosition
from impedance_synth.robots.robot import Robot
from impedance_synth.sim.controllers.base import Controller, gain_matrix
from impedance_synth.sim.kinematics import LWA, TaskKinematics

__all__ = ["JointImpedanceTracking"]


class JointImpedanceTracking(Controller):
    """Joint-based Cartesian impedance tracking a joint reference, Saldarriaga et al. §5.

        τ = g(q) + C(q, q̇)q̇ − K_q (q − q_d(t)) − C_q (q̇ − q̇_d(t)),        (5)

    with K_q, C_q from the Cartesian K_C, C_C by eqs (18)–(19) at the current
    state (J and J̇ of ``frame`` at (q, q̇), re-evaluated at every control tick),
    K_G neglected as in §5.  ``with_KB=False`` is the "classical" mapping
    K_q = JᵀK_C J.  The gravity and Coriolis terms are compensated, τ_G of Fig. 1.

    On a redundant arm K_q and C_q have rank 6 and the self-motion is free.  With
    ``nullspace = (K_n, D_n)`` the controller adds, at every tick,

        K_q += N(q)ᵀK_n N(q),  C_q += N(q)ᵀD_n N(q),   N = I − J̄J,  J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹,

    i.e. the null-space torque τ_n = −Nᵀ(K_n N (q − q_d) + D_n N (q̇ − q̇_d)), the
    posture being the joint reference q_d(t) itself.  N is the dynamically consistent
    projector of `impedance_synth.design.mapping.nullspace_projector` (the one of the
    ``nullspace`` of a ``method: modal`` design): τ_n causes no acceleration of the hand
    (J M⁻¹Nᵀ = 0).  Projecting on both sides keeps the added joint stiffness and damping
    symmetric positive semi-definite and makes them, at rest, exactly the terms the modal
    analysis adds.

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
    nullspace : (K_n, D_n), optional
        Null-space stiffness (N·m/rad) and damping (N·m·s/rad): a number (× I), a
        diagonal of n or an n×n matrix each, symmetric positive semi-definite.
    """

    name = "joint_impedance"

    def __init__(self, robot: Robot, frame: str, K_C, C_C, reference, *, with_KB: bool = True,
                 coriolis_compensation: bool = True, nullspace=None):
        self.robot, self.frame = robot, frame
        self.fid = robot.frame_id(frame)
        self.K_C = gain_matrix("K_C", K_C, 6)
        self.C_C = gain_matrix("C_C", C_C, 6)
        if not callable(reference):
            raise SpecError("JointImpedanceTracking: reference must be a JointTrajectory or a callable t -> (q_d, qd_d)")
        self.reference = reference
        self.with_KB = bool(with_KB)
        self.coriolis_compensation = bool(coriolis_compensation)
        self._data = robot.model.createData()
        #: The frame's position, for the tracking error of the simulation's metrics.
        self.h_c = FramePosition(robot, frame)
        self.K_n = self.D_n = None
        if nullspace is not None:
            n = robot.n
            if n <= 6:
                raise SpecError(f"JointImpedanceTracking: nullspace needs a redundant arm (more than 6 joints); "
                                f"{robot.name} has {n}")
            self.K_n = _psd("nullspace stiffness K_n", gain_matrix("K_n", nullspace[0], n))
            self.D_n = _psd("nullspace damping D_n", gain_matrix("D_n", nullspace[1], n))

    def joint_reference(self, t: np.ndarray) -> np.ndarray:
        """q_d(t) at the times t, shape (T, n), rad."""
        return np.array([self.reference(float(tk))[0] for tk in np.atleast_1d(t)])

    def task_jacobian(self, q) -> np.ndarray:
        """J(q) of the frame, shape (6, n): its null space is the self-motion."""
        return self.robot.frame_jacobian(q, self.frame)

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
        if self.K_n is None:
            return m.K_q, m.C_q
        from impedance_synth.design.mapping import with_nullspace

        m = with_nullspace(m, J, self.robot.mass_matrix(q), self.K_n, self.D_n)
        return m.K_q, m.C_q

    def _gains_fast(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        # eqs (18)–(19) from one Pinocchio pass: the numbers of `gains`, without its validation
        model, data = self.robot.model, self._data
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        pin.updateFramePlacement(model, data, self.fid)
        J = pin.getFrameJacobian(model, data, self.fid, LWA)
        K_q = J.T @ (self.K_C @ J)
        if self.with_KB:
            K_q += J.T @ (self.C_C @ pin.getFrameJacobianTimeVariation(model, data, self.fid, LWA))
        C_q = J.T @ (self.C_C @ J)
        if self.K_n is not None:
            M = pin.crba(model, data, q)
            M = np.triu(M) + np.triu(M, 1).T
            MiJt = np.linalg.solve(M, J.T)
            N = np.eye(self.robot.n) - MiJt @ np.linalg.solve(J @ MiJt, J)
            K_q += N.T @ (self.K_n @ N)
            C_q += N.T @ (self.D_n @ N)
        return K_q, C_q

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
                "coriolis_compensation": self.coriolis_compensation,
                "nullspace": None if self.K_n is None else {
                    "projector": "dynamically_consistent", "K_n": self.K_n.tolist(), "D_n": self.D_n.tolist()}}


def _psd(name: str, X: np.ndarray) -> np.ndarray:
    """X, checked symmetric positive semi-definite (`SpecError` naming it otherwise)."""
    scale = max(1.0, float(np.max(np.abs(X))))
    if not np.allclose(X, X.T, rtol=0.0, atol=1e-12 * scale) or np.linalg.eigvalsh(0.5 * (X + X.T))[0] < -1e-12 * scale:
        raise SpecError(f"{name}: expected a symmetric positive semi-definite matrix")
    return 0.5 * (X + X.T)
