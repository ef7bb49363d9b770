"""How a `Disturbance` enters the MuJoCo model, and the energy it supplies.

* **At a frame** — a world force f = A F_d and torque τ = B F_d (`Disturbance`
  channels).  They are written once per switching time into ``xfrc_applied``
  of a massless body welded at the frame, a *port* (`SimModel.with_ports`).
  MuJoCo applies ``xfrc_applied`` at a body's centre of mass, and the centre of
  mass of a massless body is its origin, the frame; MuJoCo maps the wrench to
  joint torques J(q)ᵀ[f; τ] with its own kinematics at every stage of the
  integrator.  The force therefore stays constant in world axes while the arm
  moves under it — what a step force at the end effector is — and nothing is
  computed in Python between switching times.
* **At a joint** — a constant torque in ``qfrc_applied``.

The supplied energy ∫F_dᵀż_d dt over an interval on which F_d is constant is
computed after the run from the states at its two ends:

* force f at a frame: f·(p(t₁) − p(t₀)), p the frame's world position — exact,
  the work of a constant force depends on the end points only;
* torque τ at a joint: τ·(q(t₁) − q(t₀)) — exact for the same reason;
* torque τ at a frame: τ·∫ω dt by the trapezoidal rule on the two ends, ω the
  frame's angular velocity (an angular velocity has no potential, so this is
  the one second-order term).

p, ω and the joint torques J(q)ᵀ[f; τ] at the samples come from MuJoCo's
kinematics (``mj_kinematics``, ``mj_comPos``, ``mj_jacSite``) at the logged
states, not from the controller's Pinocchio model.
"""

from __future__ import annotations

import mujoco
import numpy as np

from impedance_synth.sim.disturbances import Disturbance
from impedance_synth.sim.model import SimModel

__all__ = ["AppliedDisturbance"]


class AppliedDisturbance:
    """A `Disturbance` wired into a MuJoCo model with a port at each of its frames.

    Parameters
    ----------
    sm : SimModel
        The model of the arm; a model with ports at the disturbance's frames is
        derived from it (``self.sm``), identical in its dynamics.
    dist : Disturbance or None
        None: nothing is applied and nothing is supplied.

    Attributes
    ----------
    sm : SimModel
        The model to simulate.
    """

    def __init__(self, sm: SimModel, dist: Disturbance | None):
        self.dist = dist
        n = sm.n
        m = 0 if dist is None else dist.dim
        frame_channels = [] if dist is None else [c for c in dist.channels if c.kind == "frame"]
        self.sm = sm.with_ports([c.target for c in frame_channels]) if frame_channels else sm
        # (port body id, site id, A (3, m), B (3, m) or None) per frame channel
        self.frames = [(self.sm.port_body(c.target), self.sm.site_id(c.target), c.force, c.torque)
                       for c in frame_channels]
        # joint torques in the robot's joint order: τ_j = T_joint F_d
        self.T_joint = np.zeros((n, m))
        for c in [] if dist is None else dist.channels:
            if c.kind == "joint":
                self.T_joint[int(c.target)] += c.force
        self.has_joint = bool(np.any(self.T_joint))
        self.has_torque = any(B is not None and np.any(B) for _, _, _, B in self.frames)

    def apply(self, data, F: np.ndarray) -> None:
        """Write F_d into ``data.xfrc_applied`` (ports) and ``data.qfrc_applied`` (joints)."""
        for bid, _, _, _ in self.frames:
            data.xfrc_applied[bid] = 0.0
        for bid, _, A, B in self.frames:
            data.xfrc_applied[bid, :3] += A @ F
            if B is not None:
                data.xfrc_applied[bid, 3:] += B @ F
        if self.has_joint:
            data.qfrc_applied[self.sm.dof_adr] = self.T_joint @ F

    def work(self, t: np.ndarray, Q: np.ndarray, QD: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Energy supplied over each interval between samples, and the joint torques at each sample.

        Parameters
        ----------
        t : ndarray, shape (P,)
            Sample times, s (increasing).
        Q, QD : ndarray, shape (P, n)
            States at the samples, rad and rad/s.
        F : ndarray, shape (P, m)
            F_d held from each sample to the next.

        Returns
        -------
        W : ndarray, shape (P − 1,)
            ∫ F_dᵀ ż_d dt over [t_i, t_i+1), J.
        tau_ext : ndarray, shape (P, n)
            J(q_i)ᵀ [f; τ] + joint torques for F[i] at each sample, N·m.
        """
        P, n = Q.shape
        W = np.zeros(max(P - 1, 0))
        tau_ext = F @ self.T_joint.T if self.has_joint else np.zeros((P, n))
        if P == 0:
            return W, tau_ext
        if self.has_joint:
            W += np.einsum("ij,ij->i", tau_ext[:-1], np.diff(Q, axis=0))
        if not self.frames:
            return W, tau_ext
        forces = [(F @ A.T, None if B is None else F @ B.T) for _, _, A, B in self.frames]  # (P, 3) each
        on = np.zeros(P, dtype=bool)
        for f, tq in forces:
            on |= np.any(f != 0, axis=1)
            if tq is not None:
                on |= np.any(tq != 0, axis=1)
        need = on.copy()
        need[1:] |= on[:-1]  # both ends of every interval with a force
        idx = np.nonzero(need)[0]
        m_, d_ = self.sm.model, self.sm.make_data()
        qa, da = self.sm.qpos_adr, self.sm.dof_adr
        nf = len(self.frames)
        pos = np.zeros((nf, P, 3))
        omega = np.zeros((nf, P, 3))
        jacp, jacr = np.zeros((3, m_.nv)), np.zeros((3, m_.nv))
        for i in idx:
            d_.qpos[qa] = Q[i]
            mujoco.mj_kinematics(m_, d_)
            jacobians = bool(on[i]) or self.has_torque  # τ_ext where a force acts, ω for a torque's work
            if jacobians:
                mujoco.mj_comPos(m_, d_)  # the site Jacobians need it
            for c, (_, sid, _, _) in enumerate(self.frames):
                pos[c, i] = d_.site_xpos[sid]
                if not jacobians:
                    continue
                mujoco.mj_jacSite(m_, d_, jacp, jacr, sid)
                Jp, Jr = jacp[:, da], jacr[:, da]
                f, tq = forces[c]
                tau_ext[i] += f[i] @ Jp
                if tq is not None:
                    tau_ext[i] += tq[i] @ Jr
                    omega[c, i] = Jr @ QD[i]
        dt = np.diff(t)
        for c, (f, tq) in enumerate(forces):
            W += np.einsum("ij,ij->i", f[:-1], np.diff(pos[c], axis=0))
            if tq is not None:
                W += np.einsum("ij,ij->i", tq[:-1], 0.5 * (omega[c, :-1] + omega[c, 1:])) * dt
        return W, tau_ext
