"""Operation-space impedance of Larby & Forni, eqs (2)–(3), with the storage (1)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from impedance_synth.core.validate import as_vector
from impedance_synth.robots.robot import Robot
from impedance_synth.opspace.maps import TaskMap
from impedance_synth.sim.controllers.base import Controller, gain_matrix, same_robot
from impedance_synth.sim.kinematics import TaskKinematics

__all__ = ["OpSpaceImpedance"]


class OpSpaceImpedance(Controller):
    """Operation-space energy shaping and damping injection, Larby & Forni eqs (2)–(3).

        τ = J_c(q)ᵀ F_c + ∂U/∂q,     F_c = K (r − h_c(q)) − B J_c(q) q̇,

    with K = diag(k), B = diag(b) (or full matrices).  With K symmetric
    positive definite and B positive semi-definite the closed loop is passive
    with storage (1), H_d = ½ q̇ᵀM(q)q̇ + ½ (h_c(q) − r)ᵀK(h_c(q) − r)
    (Theorem 1).

    On orientation coordinates e = log(R R_refᵀ) (`impedance_synth.opspace.maps.FrameOrientation`)
    r − h_c(q) is a difference of rotation vectors.  It is still the gradient of the storage
    above, so passivity and the linearisation at q* (the design's plant) hold for any R_ref;
    with R_ref the frame's orientation at q* (``reference: {pose: q*}``), r = 0 and the spring
    is −K log(R R*ᵀ), a torque about the rotation that carries the target orientation R* to R,
    as in the usual Cartesian impedance controllers.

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
        self.robot, self.h_c = robot, same_robot(h_c, robot, "OpSpaceImpedance: h_c")
        N = h_c.dim
        self.K = gain_matrix("k", k, N)
        self.B = gain_matrix("b", b, N)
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
            return J.T @ (self.K @ (self.r - z) - self.B @ (J @ qd)) + self.gravity_torque(q)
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
        Q, QD = np.asarray(Q, dtype=float), np.asarray(QD, dtype=float)
        Z, ZD = self._kin.evaluate_motion(Q, QD)
        E = Z - self.r
        H = self.kinetic_energy_series(Q, QD) + 0.5 * np.einsum("ti,ij,tj->t", E, self.K, E)
        return H, np.einsum("ti,ij,tj->t", ZD, self.B, ZD)

    def linear_feedback(self, q_star):
        return self.h_c, np.hstack([self.K, self.B])

    def describe(self):
        return {"type": "opspace", "equation": "Larby & Forni (2)-(3)", "labels": self.h_c.labels,
                "k": np.diag(self.K).tolist() if self._diag else self.K.tolist(),
                "b": np.diag(self.B).tolist() if self._diag else self.B.tolist(),
                "r": self.r.tolist(), "gravity_compensation": self.gravity_compensation}
