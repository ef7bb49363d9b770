"""Joint references for a tracking controller: a sampled trajectory q_d(t), q̇_d(t)
(`JointTrajectory`) and the circle of Saldarriaga et al. §5 (`circle_reference`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from impedance_synth.core.validate import as_matrix, as_vector
from impedance_synth.core.errors import InputError, SpecError
from impedance_synth.opspace.maps import AXES
from impedance_synth.robots.ik import damped_least_squares
from impedance_synth.robots.robot import Robot
from impedance_synth.sim.kinematics import LWA

__all__ = ["JointTrajectory", "circle_reference"]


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
        J = pin.getFrameJacobian(model, data, fid, LWA)
        oMf = data.oMf[fid]
        err = np.concatenate([x_d - oMf.translation, pin.log3(R0 @ oMf.rotation.T)])
        Jp = damped_least_squares(J, np.eye(6), damping)  # J⁺, shape (n, 6)
        qd = Jp @ (np.concatenate([v_d, np.zeros(3)]) + ik_gain * err) - (I - Jp @ J) @ (null_gain * (q - q0))
        qs[i], qds[i], xs[i] = q, qd, x_d
        q = q + dt * qd
    return JointTrajectory(ts, qs, qds, xs)
