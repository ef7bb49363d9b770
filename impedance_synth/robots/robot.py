"""A rigid robot arm on a Pinocchio model.

The class is a thin, validated layer over Pinocchio: every quantity is computed
by Pinocchio's algorithms (CRBA for M(q), RNEA for the bias and gravity terms,
frame Jacobians and their time variation).  Joint vectors are numpy arrays of
shape ``(n,)`` with ``n = model.nv``; the models handled here have only
revolute or prismatic joints, so ``model.nq == model.nv``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from impedance_synth.core.validate import as_vector
from impedance_synth.core.errors import SpecError, UnknownFrameError

__all__ = ["Robot"]

_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass
class Robot:
    """A fixed-base robot arm described by a Pinocchio model.

    Parameters
    ----------
    model : pinocchio.Model
        Kinematic and inertial model (SI units: m, kg, kg·m²).  Must have
        ``nq == nv`` (revolute/prismatic joints only).
    name : str
        Short name used in results and messages.
    source : str
        Where the model comes from (URDF path, generator and parameters).
    """

    model: pin.Model
    name: str = "robot"
    source: str = ""
    data: pin.Data = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.model.nq != self.model.nv:
            raise SpecError(
                f"robot {self.name!r}: only revolute/prismatic joints are supported "
                f"(nq = {self.model.nq} differs from nv = {self.model.nv})"
            )
        self.data = self.model.createData()

    # ------------------------------------------------------------------ sizes
    @property
    def n(self) -> int:
        """Number of degrees of freedom, ``model.nv``."""
        return self.model.nv

    @property
    def joint_names(self) -> list[str]:
        """Names of the n joints, in the order of q (the universe joint left out)."""
        return [self.model.names[i] for i in range(1, self.model.njoints)]

    @property
    def frame_names(self) -> list[str]:
        """Names of every frame of the model (bodies, joints, fixed frames)."""
        return [f.name for f in self.model.frames]

    @property
    def lower_limits(self) -> np.ndarray:
        """Lower joint position limits, shape (n,), rad or m (-inf when unlimited)."""
        return np.array(self.model.lowerPositionLimit, dtype=float)

    @property
    def upper_limits(self) -> np.ndarray:
        """Upper joint position limits, shape (n,), rad or m (+inf when unlimited)."""
        return np.array(self.model.upperPositionLimit, dtype=float)

    # ------------------------------------------------------------- lookups
    def frame_id(self, frame: str) -> int:
        """Index of the frame named ``frame``; raise `UnknownFrameError` listing the choices."""
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            raise UnknownFrameError(
                f"unknown frame {frame!r} in robot {self.name!r}; available frames: "
                + ", ".join(self.frame_names)
            )
        return self.model.getFrameId(frame)

    def joint_index(self, joint: str | int) -> int:
        """0-based index into q of ``joint``, given by name or 1-based number as in the papers."""
        if isinstance(joint, bool):
            raise UnknownFrameError(f"joint must be a name or a 1-based number, got {joint!r}")
        if isinstance(joint, (int, np.integer)):
            if not 1 <= int(joint) <= self.n:
                raise UnknownFrameError(
                    f"joint number {joint} out of range for robot {self.name!r}: expected 1..{self.n}"
                )
            return int(joint) - 1
        names = self.joint_names
        if joint not in names:
            raise UnknownFrameError(
                f"unknown joint {joint!r} in robot {self.name!r}; joints: " + ", ".join(names)
            )
        return names.index(joint)

    def _q(self, q) -> np.ndarray:
        return as_vector("q", q, self.n)

    def _qd(self, qd) -> np.ndarray:
        return as_vector("qd", qd, self.n)

    # ------------------------------------------------------------- dynamics
    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia M(q), shape (n, n), kg·m² (CRBA, symmetrised)."""
        M = pin.crba(self.model, self.data, self._q(q))
        return np.triu(M) + np.triu(M, 1).T

    def coriolis_matrix(self, q, qd) -> np.ndarray:
        """Coriolis matrix C(q, q̇), shape (n, n), with Ṁ - 2C skew-symmetric."""
        return np.array(pin.computeCoriolisMatrix(self.model, self.data, self._q(q), self._qd(qd)))

    def coriolis(self, q, qd) -> np.ndarray:
        """Coriolis and centrifugal torques C(q, q̇)q̇, shape (n,), N·m."""
        q, qd = self._q(q), self._qd(qd)
        return pin.rnea(self.model, self.data, q, qd, np.zeros(self.n)) - self.gravity(q)

    def gravity(self, q) -> np.ndarray:
        """Gravity torques g(q) = ∂U/∂q, shape (n,), N·m."""
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, self._q(q)))

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """Joint accelerations q̈ = M⁻¹(τ - C q̇ - g), shape (n,) (ABA)."""
        return np.array(pin.aba(self.model, self.data, self._q(q), self._qd(qd), as_vector("tau", tau, self.n)))

    # ------------------------------------------------------------- kinematics
    def frame_placement(self, q, frame: str) -> pin.SE3:
        """Placement ``oMf`` of ``frame`` in the world at q (rotation and translation, m)."""
        fid = self.frame_id(frame)
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return pin.SE3(self.data.oMf[fid])

    def frame_position(self, q, frame: str) -> np.ndarray:
        """World position of ``frame`` at q, shape (3,), m."""
        return np.array(self.frame_placement(q, frame).translation)

    def frame_jacobian(self, q, frame: str) -> np.ndarray:
        """Frame Jacobian at q, shape (6, n): rows (v_x, v_y, v_z, ω_x, ω_y, ω_z).

        Expressed in ``LOCAL_WORLD_ALIGNED``: the linear rows are the time
        derivative of the world position of the frame origin, the angular rows
        the angular velocity in world axes.
        """
        fid = self.frame_id(frame)
        return np.array(pin.computeFrameJacobian(self.model, self.data, self._q(q), fid, _WORLD_ALIGNED))

    def frame_jacobian_dot(self, q, qd, frame: str) -> np.ndarray:
        """Time derivative J̇(q, q̇) of `frame_jacobian`, shape (6, n).

        The linear rows satisfy d²p/dt² = J q̈ + J̇ q̇ for the frame origin p.
        """
        fid = self.frame_id(frame)
        q, qd = self._q(q), self._qd(qd)
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, qd)
        pin.updateFramePlacements(self.model, self.data)
        return np.array(pin.getFrameJacobianTimeVariation(self.model, self.data, fid, _WORLD_ALIGNED))

    def add_point_frame(self, name: str, parent: str, xyz) -> None:
        """Add a frame ``name`` fixed to frame ``parent``, offset by ``xyz`` (m) in ``parent``'s axes.

        Used to place a virtual spring on a point of a link (e.g. a point off
        the arm's plane for an elbow-height coordinate).
        """
        if self.model.existFrame(name):
            raise SpecError(f"robot.frames: frame {name!r} already exists in robot {self.name!r}")
        pid = self.frame_id(parent)
        pf = self.model.frames[pid]
        placement = pf.placement * pin.SE3(np.eye(3), as_vector("robot.frames.xyz", xyz, 3))
        self.model.addFrame(pin.Frame(name, pf.parentJoint, pid, placement, pin.FrameType.OP_FRAME))
        self.data = self.model.createData()

    def neutral(self) -> np.ndarray:
        """The zero configuration, shape (n,)."""
        return np.array(pin.neutral(self.model))
