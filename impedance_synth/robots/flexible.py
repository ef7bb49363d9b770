"""A flexible-joint robot: a rigid `Robot` for the links plus motor inertia, joint stiffness and damping.

The model is Donaire et al. (1)–(2) (the standard reduced model of Spong, with the motors'
kinetic energy due to their own spin only)::

    M(q) q̈ + C(q, q̇) q̇ + g(q) = τ_a + τ_e,      τ_a = K(θ − q) + D(θ̇ − q̇)    (1), (12)
    J θ̈ = τ − τ_a                                                             (2)

q are the link positions, θ the motor positions reflected through the gears (rad, or m for a
prismatic joint), τ the motor torques and τ_e the external torques at the links.  The link
side is any `Robot` (Pinocchio model: M(q) by CRBA, C q̇ + g by RNEA, q̈ by ABA); J, K and D
are constant n × n matrices in SI units, given as numbers, diagonals or full matrices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from impedance_synth.core.validate import as_vector, check_spd
from impedance_synth.core.validate import as_square, check_psd
from impedance_synth.core.errors import InputTypeError, SpecError
from impedance_synth.robots.robot import Robot

__all__ = ["FlexibleJointRobot", "point_mass"]


def point_mass(mass: float, *, name: str = "point_mass") -> Robot:
    """One prismatic joint moving a point mass horizontally: the constant-inertia link of §IV-A.

    The joint slides along the world x axis; gravity (−z) is normal to the motion, so
    ``g(q) = 0`` and ``M(q) = mass`` for every q (assumption A1 of Donaire et al.).

    Parameters
    ----------
    mass : float
        Link mass M, kg (§IV-A: 3 kg).
    """
    m = float(mass)
    if not (np.isfinite(m) and m > 0):
        raise SpecError(f"robot.link.mass must be a positive finite number (kg), got {mass!r}")
    model = pin.Model()
    model.name = name
    jid = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "joint1")
    model.lowerPositionLimit[0] = -np.inf
    model.upperPositionLimit[0] = np.inf
    model.appendBodyToJoint(jid, pin.Inertia(m, np.zeros(3), np.zeros((3, 3))), pin.SE3.Identity())
    jframe = model.addJointFrame(jid)
    model.addBodyFrame("link1", jid, pin.SE3.Identity(), jframe)
    model.gravity.linear = np.array([0.0, 0.0, -9.80665])
    return Robot(model, name=name, source=f"point_mass(mass={m}) — one prismatic joint along x, horizontal")


@dataclass
class FlexibleJointRobot:
    """A robot with elastic joints, Donaire et al. (1)–(2).

    Parameters
    ----------
    link : Robot
        The rigid link side (revolute, continuous or prismatic joints, n = ``link.n``; q are
        joint angles and displacements, so Pinocchio takes them as they are).
    J : array_like, shape (n, n), (n,) or scalar
        Motor inertia reflected to the link side, kg·m² (kg), symmetric positive definite.
    K : array_like, shape (n, n), (n,) or scalar
        Joint stiffness, N·m/rad (N/m), symmetric positive definite.
    D : array_like, shape (n, n), (n,) or scalar
        Joint damping, N·m·s/rad (N·s/m), symmetric positive semidefinite (0 allowed, as in
        the paper's §IV-B).
    name : str
        Name in results (default: the link's).
    source : str
        Where J, K and D come from.

    A scalar means that value on every joint, a vector a diagonal matrix.
    """

    link: Robot
    J: np.ndarray
    K: np.ndarray
    D: np.ndarray | float = 0.0
    name: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.link, Robot):
            raise InputTypeError(f"link must be a Robot, got {type(self.link).__name__}")
        n = self.link.n
        self.J = check_spd("J", as_square("J", self.J, n))
        self.K = check_spd("K", as_square("K", self.K, n))
        self.D = check_psd("D", self.D, n)
        self.name = self.name or self.link.name
        self._Ji = np.linalg.inv(self.J)

    # ------------------------------------------------------------------ sizes
    @property
    def n(self) -> int:
        """Number of joints."""
        return self.link.n

    def _v(self, name, v) -> np.ndarray:
        return as_vector(name, v, self.n)

    # ------------------------------------------------------------- link side
    def mass_matrix(self, q) -> np.ndarray:
        """Link inertia M(q), shape (n, n), kg·m²."""
        return self.link.mass_matrix(q)

    def gravity(self, q) -> np.ndarray:
        """Gravity torques g(q) = ∇V(q), shape (n,), N·m."""
        return self.link.gravity(q)

    def gravity_jacobian(self, q) -> np.ndarray:
        """∂g/∂q (the Hessian of V), shape (n, n), N·m/rad, symmetrised (Pinocchio derivatives)."""
        G = np.array(pin.computeGeneralizedGravityDerivatives(self.link.model, self.link.data, self._v("q", q)))
        return 0.5 * (G + G.T)

    def potential_energy(self, q) -> float:
        """Gravity potential V(q), J (Pinocchio; zero reference at the world origin)."""
        return float(pin.computePotentialEnergy(self.link.model, self.link.data, self._v("q", q)))

    def nonlinear_effects(self, q, qd) -> np.ndarray:
        """``C(q, q̇) q̇ + g(q)``, shape (n,), N·m (RNEA)."""
        return np.array(pin.rnea(self.link.model, self.link.data, self._v("q", q), self._v("qd", qd), np.zeros(self.n)))

    # ---------------------------------------------------------------- joints
    def joint_torque(self, q, qd, theta, thetad) -> np.ndarray:
        """Elastic joint torque ``τ_a = K(θ − q) + D(θ̇ − q̇)`` (12), shape (n,), N·m."""
        q, qd, theta, thetad = (self._v(k, v) for k, v in (("q", q), ("qd", qd), ("theta", theta), ("thetad", thetad)))
        return self.K @ (theta - q) + self.D @ (thetad - qd)

    def forward_dynamics(self, q, qd, theta, thetad, tau, tau_e=None) -> tuple[np.ndarray, np.ndarray]:
        """Accelerations ``(q̈, θ̈)`` of (1)–(2), each shape (n,).

        Parameters
        ----------
        q, qd, theta, thetad : array_like, shape (n,)
            Link and motor positions (rad) and velocities (rad/s).
        tau : array_like, shape (n,)
            Motor torques, N·m.
        tau_e : array_like, shape (n,), optional
            External torques at the links, N·m (default 0).
        """
        tau_a = self.joint_torque(q, qd, theta, thetad)
        te = np.zeros(self.n) if tau_e is None else self._v("tau_e", tau_e)
        qdd = self.link.forward_dynamics(q, qd, tau_a + te)
        thetadd = self._Ji @ (self._v("tau", tau) - tau_a)
        return qdd, thetadd

    def energy(self, q, qd, theta, thetad) -> float:
        """Open-loop total energy H_OL (6), J: link and motor kinetic, spring and gravity."""
        q, qd, theta, thetad = (self._v(k, v) for k, v in (("q", q), ("qd", qd), ("theta", theta), ("thetad", thetad)))
        e = theta - q
        return float(0.5 * qd @ self.mass_matrix(q) @ qd + 0.5 * thetad @ self.J @ thetad + 0.5 * e @ self.K @ e
                     + self.potential_energy(q))

    def static_motor_position(self, q) -> np.ndarray:
        """Motor position θ that holds the links at rest at q: ``K(θ − q) = g(q)``, shape (n,), rad."""
        q = self._v("q", q)
        return q + np.linalg.solve(self.K, self.gravity(q))

    # ------------------------------------------- unvalidated fast paths (simulation loops)
    def _M(self, q: np.ndarray) -> np.ndarray:
        M = pin.crba(self.link.model, self.link.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def _g(self, q: np.ndarray) -> np.ndarray:
        return pin.computeGeneralizedGravity(self.link.model, self.link.data, q)

    def _nle(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return pin.rnea(self.link.model, self.link.data, q, qd, np.zeros(self.n))

    def _aba(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return pin.aba(self.link.model, self.link.data, q, qd, tau)

    def describe(self) -> dict:
        """Plain-data description (name, n, J, K, D, sources) for results."""
        return {"name": self.name, "n": self.n, "link": self.link.name, "link_source": self.link.source,
                "J": self.J.tolist(), "K": self.K.tolist(), "D": self.D.tolist(), "source": self.source}
