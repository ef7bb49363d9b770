"""Fast task kinematics for the control loop and the analysis of a run: value and Jacobian of a
task map in one Pinocchio pass (`TaskKinematics`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from impedance_synth.opspace.maps import AXES, FrameHeight, FramePosition, JointCoordinates, Stack, TaskMap

__all__ = ["TaskKinematics", "LWA"]

#: Pinocchio's world-aligned frame convention, used for every frame Jacobian of the simulation.
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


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
            Phi[rows] = pin.getFrameJacobian(model, data, fid, LWA)  # also updates p, a view of data.oMf[fid]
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

    def evaluate_motion(self, Q: np.ndarray, QD: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """h and its rate ż = J(q) q̇ at every row of (Q, Q̇), shapes (T, dim) and (T, dim)."""
        Z, J = self.evaluate_many(Q)
        return Z, np.einsum("tij,tj->ti", J, np.asarray(QD, dtype=float))


def _task_kinematics(h: TaskMap, with_com: bool) -> TaskKinematics:
    return TaskKinematics(h, with_com=with_com)
