"""A rigid robot arm on a Pinocchio model.

The class is a thin, validated layer over Pinocchio: every quantity is computed
by Pinocchio's algorithms (CRBA for M(q), RNEA for the bias and gravity terms,
frame Jacobians and their time variation).  Joint vectors are numpy arrays of
shape ``(n,)`` with ``n = model.nv``.

Joint coordinates are angles (rad) and displacements (m)
------------------------------------------------------------
Revolute, prismatic and *continuous* (unbounded revolute) joints are handled.
Pinocchio describes a continuous joint by the point (cos θ, sin θ) on the unit
circle (two configuration entries for one velocity, so ``nq ≠ nv``); here every
joint vector the user meets — poses in specs, results, inverse kinematics,
simulation (MuJoCo's hinge ``qpos``) — is the vector of joint *angles*, shape
(n,) = (nv,).  The conversion is made in one place, when the `Robot` is built
(`angle_model`): each continuous joint of the Pinocchio model is replaced by the
revolute joint about the same axis, with the same placement, inertia and
effort, velocity and friction data, and position limits ±inf.  The kinematics
and dynamics of a revolute joint at angle θ are those of the continuous joint at
(cos θ, sin θ), so every Pinocchio algorithm — here and in every module that
calls Pinocchio with ``robot.model`` — takes angles directly, and θ and θ + 2π
give the same placements, Jacobians and dynamics.  A continuous joint is the one
revolute joint with both limits infinite (`Robot.continuous`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from impedance_synth.core.validate import as_vector
from impedance_synth.core.errors import SpecError, UnknownFrameError

__all__ = ["Robot", "angle_model", "unique_frame_names"]

_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: Pinocchio's continuous joints and the revolute joint about the same axis.
_UNBOUNDED = {
    "JointModelRUBX": lambda j: pin.JointModelRX(),
    "JointModelRUBY": lambda j: pin.JointModelRY(),
    "JointModelRUBZ": lambda j: pin.JointModelRZ(),
    "JointModelRevoluteUnboundedUnaligned": lambda j: pin.JointModelRevoluteUnaligned(
        np.array(j.extract().axis, dtype=float)),
}
#: Joints with one configuration entry per velocity: kept as they are.
_ONE_DOF = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
            "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
#: Velocity-sized per-joint data of a Pinocchio model (3.x or 4.x names), copied by `angle_model`.
_PER_DOF = ("effortLimit", "velocityLimit", "lowerEffortLimit", "upperEffortLimit", "lowerVelocityLimit",
            "upperVelocityLimit", "friction", "lowerDryFrictionLimit", "upperDryFrictionLimit", "damping",
            "armature", "rotorInertia", "rotorGearRatio")
#: Configuration-sized per-joint data, and its value on a former continuous joint.
_PER_CONFIGURATION = {"lowerPositionLimit": -np.inf, "upperPositionLimit": np.inf, "positionLimitMargin": 0.0}


def angle_model(model: pin.Model, name: str = "robot") -> pin.Model:
    """The Pinocchio model with every continuous joint replaced by a revolute one (angle θ, rad).

    Parameters
    ----------
    model : pinocchio.Model
        Revolute, prismatic and continuous (``JointModelRUBX/Y/Z``,
        ``JointModelRevoluteUnboundedUnaligned``) joints.
    name : str
        Robot name, for messages.

    Returns
    -------
    pinocchio.Model
        ``model`` itself when it has no continuous joint (``nq == nv``); else a new model
        with ``nq == nv``: the same joint tree, names, placements, inertias, frames (same
        ids), gravity, effort/velocity/friction/damping/armature data, and position limits
        ±inf on the former continuous joints.  Its configuration at joint angles θ has the
        kinematics and dynamics of the original model at (cos θ, sin θ).

    Raises
    ------
    SpecError
        A joint of any other kind (spherical, floating, planar, mimic, ...).
    """
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    bad = [(model.names[j], k) for j, k in enumerate(kinds, start=1) if k not in _ONE_DOF and k not in _UNBOUNDED]
    if bad:
        raise SpecError(
            f"robot {name!r}: only revolute, continuous and prismatic joints are supported; "
            + ", ".join(f"joint {n!r} is {k}" for n, k in bad)
        )
    if model.nq == model.nv:
        return model
    out = pin.Model()
    out.name = model.name
    out.gravity = pin.Motion(model.gravity)
    q_of = []  # for each configuration entry of `out`, the entry of `model` it comes from (-1: none)
    for j, kind in enumerate(kinds, start=1):
        jm = model.joints[j]
        new = _UNBOUNDED[kind](jm) if kind in _UNBOUNDED else jm
        jid = out.addJoint(int(model.parents[j]), new, model.jointPlacements[j], model.names[j])
        out.appendBodyToJoint(jid, model.inertias[j], pin.SE3.Identity())
        q_of.append(-1 if kind in _UNBOUNDED else jm.idx_q)
    # Per-joint data, whichever of these the installed Pinocchio has: the velocity-sized
    # vectors keep their order; the configuration-sized ones are mapped joint by joint.
    for attr in _PER_DOF:
        if hasattr(model, attr):
            setattr(out, attr, np.array(getattr(model, attr), dtype=float))
    q_of = np.array(q_of)
    for attr, free in _PER_CONFIGURATION.items():
        if hasattr(model, attr):
            setattr(out, attr, np.where(q_of >= 0, np.asarray(getattr(model, attr), dtype=float)[np.maximum(q_of, 0)],
                                        free))
    for f in list(model.frames)[1:]:  # frame 0, the universe, exists in every model
        out.addFrame(f.copy(), False)  # the inertias are already in model.inertias
    return out


def unique_frame_names(model: pin.Model) -> pin.Model:
    """Give every frame of ``model`` its own name, in place, so that each name resolves.

    A URDF may name a link and a joint alike (the Unitree Z1's ``gripperStator``, the
    SO-ARM100's ``gripper``); Pinocchio then refuses the name.  The link (``BODY``) frame
    keeps it, the other frames get their type appended: ``gripperStator_fixed_joint``,
    ``gripper_joint``.  Placements and ids are unchanged.

    Parameters
    ----------
    model : pinocchio.Model

    Returns
    -------
    pinocchio.Model
        ``model`` itself.
    """
    names = [f.name for f in model.frames]
    taken = set(names)
    for name in sorted({n for n in names if names.count(n) > 1}):
        ids = [i for i, n in enumerate(names) if n == name]
        keep = next((i for i in ids if model.frames[i].type == pin.FrameType.BODY), ids[0])
        for i in ids:
            if i == keep:
                continue
            new = base = f"{name}_{str(model.frames[i].type).rsplit('.', 1)[-1].lower()}"
            k = 2
            while new in taken:
                new, k = f"{base}{k}", k + 1
            model.frames[i].name = new
            taken.add(new)
    return model


@dataclass
class Robot:
    """A fixed-base robot arm described by a Pinocchio model.

    Parameters
    ----------
    model : pinocchio.Model
        Kinematic and inertial model (SI units: m, kg, kg·m²): revolute,
        continuous and prismatic joints.  Continuous joints are replaced by
        revolute ones (`angle_model`, module notes), so that ``self.model``
        always has ``nq == nv`` and every joint vector is one of angles.
        Frames sharing a name are renamed (`unique_frame_names`).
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
        self.model = unique_frame_names(angle_model(self.model, self.name))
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
        """Lower joint position limits, shape (n,), rad or m (-inf when unlimited, e.g. continuous)."""
        return np.array(self.model.lowerPositionLimit, dtype=float)

    @property
    def upper_limits(self) -> np.ndarray:
        """Upper joint position limits, shape (n,), rad or m (+inf when unlimited, e.g. continuous)."""
        return np.array(self.model.upperPositionLimit, dtype=float)

    @property
    def joint_kinds(self) -> list[str]:
        """Kind of each of the n joints, in the order of q: ``"revolute"`` (rad),
        ``"continuous"`` (a revolute joint without limits, rad) or ``"prismatic"`` (m)."""
        kinds = [""] * self.n
        for j in range(1, self.model.njoints):
            jm = self.model.joints[j]
            if jm.shortname() not in _REVOLUTE:
                kinds[jm.idx_v] = "prismatic"
            elif self.model.lowerPositionLimit[jm.idx_q] == -np.inf and self.model.upperPositionLimit[jm.idx_q] == np.inf:
                kinds[jm.idx_v] = "continuous"
            else:
                kinds[jm.idx_v] = "revolute"
        return kinds

    @property
    def continuous(self) -> np.ndarray:
        """Which joints are continuous (revolute without limits), bool array of shape (n,)."""
        return np.array([k == "continuous" for k in self.joint_kinds], dtype=bool)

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
        """The zero configuration, shape (n,), rad or m (angle 0 for a continuous joint)."""
        return np.array(pin.neutral(self.model))
