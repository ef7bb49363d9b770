"""Task maps z = h(q): where virtual springs act, or where a disturbance acts.

Each map is bound to a `Robot` and gives the value h(q), the Jacobian
J(q) = ∂h/∂q and its time derivative J̇(q, q̇), all from Pinocchio's frame
kinematics.  Components stack into one operation space, e.g. the hybrid space
of Larby & Forni §V-B: end-effector position, elbow height, joints 5–7, or the
6-D Cartesian pose of a tool: its position (`FramePosition`) and its
orientation (`FrameOrientation`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from impedance_synth.core.errors import SingularPoseError, SpecError, UnknownFrameError
from impedance_synth.core.expr import ExpressionError, evaluate
from impedance_synth.robots.robot import Robot

__all__ = ["TaskMap", "FramePosition", "FrameHeight", "FrameOrientation", "JointCoordinates", "NullspaceCoordinates",
           "Stack", "AXES",
           "MAX_ROTATION", "reference_rotation"]

#: Cartesian axis names and their row in a frame Jacobian.
AXES = {"x": 0, "y": 1, "z": 2}


class TaskMap(ABC):
    """A differentiable map z = h(q) from joint space to task coordinates.

    Attributes
    ----------
    robot : Robot
    dim : int
        Number of task coordinates.
    labels : list of str
        One label per coordinate (e.g. ``"ee.x"``, ``"q5"``).
    kinds : list of str
        ``"linear"`` (m) or ``"angular"`` (rad) per coordinate; a spring on a
        linear coordinate has stiffness in N/m, on an angular one in N·m/rad.
    """

    robot: Robot
    labels: list[str]
    kinds: list[str]

    @property
    def dim(self) -> int:
        return len(self.labels)

    @abstractmethod
    def value(self, q) -> np.ndarray:
        """h(q), shape (dim,)."""

    @abstractmethod
    def jacobian(self, q) -> np.ndarray:
        """J(q) = ∂h/∂q, shape (dim, n)."""

    @abstractmethod
    def jacobian_dot(self, q, qd) -> np.ndarray:
        """J̇(q, q̇), shape (dim, n), so that z̈ = J q̈ + J̇ q̇."""

    def describe(self) -> list[dict]:
        """The map as spec components (inverse of `impedance_synth.opspace.build_map`)."""
        return [self._describe()]

    @abstractmethod
    def _describe(self) -> dict: ...


class FramePosition(TaskMap):
    """World position of a frame's origin along chosen axes (m).

    Parameters
    ----------
    robot : Robot
    frame : str
        Frame name in the robot model.
    axes : sequence of {"x", "y", "z"}
        World axes to keep, in order.
    """

    def __init__(self, robot: Robot, frame: str, axes: Sequence[str] = ("x", "y", "z")):
        robot.frame_id(frame)  # raises with the list of frames
        axes = list(axes)
        bad = [a for a in axes if a not in AXES]
        if bad or not axes or len(set(axes)) != len(axes):
            raise SpecError(f"frame_position axes must be distinct names among x, y, z; got {axes!r}")
        self.robot, self.frame, self.axes = robot, frame, axes
        self._rows = [AXES[a] for a in axes]
        self.labels = [f"{frame}.{a}" for a in axes]
        self.kinds = ["linear"] * len(axes)

    def value(self, q):
        return self.robot.frame_position(q, self.frame)[self._rows]

    def jacobian(self, q):
        return self.robot.frame_jacobian(q, self.frame)[self._rows]

    def jacobian_dot(self, q, qd):
        return self.robot.frame_jacobian_dot(q, qd, self.frame)[self._rows]

    def _describe(self):
        return {"type": "frame_position", "frame": self.frame, "axes": list(self.axes)}


class FrameHeight(TaskMap):
    """Height of a frame's origin: its position against the direction of gravity (m).

    For the iiwa (gravity along −z) this is the z coordinate — Larby & Forni's
    elbow height z_el; for the planar arm in a vertical plane it is y.
    """

    def __init__(self, robot: Robot, frame: str):
        robot.frame_id(frame)
        g = np.array(robot.model.gravity.linear, dtype=float)
        if np.linalg.norm(g) == 0.0:
            raise SpecError(f"frame_height of {frame!r}: the robot model has zero gravity, so 'up' is undefined")
        self.robot, self.frame = robot, frame
        self._up = -g / np.linalg.norm(g)
        self.labels = [f"{frame}.height"]
        self.kinds = ["linear"]

    def value(self, q):
        return np.array([self._up @ self.robot.frame_position(q, self.frame)])

    def jacobian(self, q):
        return (self._up @ self.robot.frame_jacobian(q, self.frame)[:3])[None, :]

    def jacobian_dot(self, q, qd):
        return (self._up @ self.robot.frame_jacobian_dot(q, qd, self.frame)[:3])[None, :]

    def _describe(self):
        return {"type": "frame_height", "frame": self.frame}


#: Largest rotation |e| = θ from the reference, rad, at which a `FrameOrientation` is evaluated
#: (0.95 π, 171°).  The log map is smooth for θ < π but jumps at θ = π (the rotations by θ and by
#: 2π − θ about opposite axes meet there); within 9° of π a disturbance of a few degrees crosses
#: that cut, where the spring's force would flip, so the map refuses the region instead.
MAX_ROTATION = 0.95 * math.pi


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _numbers(name: str, values, size: int | None) -> np.ndarray:
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
        raise SpecError(f"{name}: expected a list of numbers, got {values!r}")
    try:
        out = np.array([evaluate(v) for v in values], dtype=float)
    except ExpressionError as e:
        raise SpecError(f"{name}: {e}") from None
    if size is not None and out.size != size:
        raise SpecError(f"{name}: expected {size} values, got {out.size}")
    return out


def reference_rotation(robot: Robot, frame: str, reference: Mapping | None) -> np.ndarray:
    """The reference orientation R_ref of a `FrameOrientation`, shape (3, 3), world axes.

    Parameters
    ----------
    robot : Robot
    frame : str
        The frame whose orientation is measured.
    reference : mapping or None
        ``None`` (or ``{}``): the frame's orientation at the robot's neutral
        configuration (`Robot.neutral`, q = 0 for revolute joints).  Otherwise exactly
        one of ``pose`` (a joint configuration, rad: the frame's orientation there),
        ``rpy`` (roll, pitch, yaw about the world's fixed x, y, z axes, rad:
        R = R_z(yaw) R_y(pitch) R_x(roll), Pinocchio's ``rpyToMatrix``) or
        ``quaternion`` (``[x, y, z, w]``, normalised here).  Entries may be
        expressions such as ``pi/2``.

    Raises
    ------
    SpecError
        Naming the ``reference`` field that is wrong.
    """
    given = {} if reference is None else {k: v for k, v in dict(reference).items() if v is not None}
    keys = ("pose", "rpy", "quaternion")
    bad = [k for k in given if k not in keys]
    if bad or len(given) > 1:
        raise SpecError(f"frame_orientation of {frame!r}: reference takes one of pose, rpy or quaternion; "
                        f"got {sorted(given)!r}")
    if not given:
        return np.array(robot.frame_placement(robot.neutral(), frame).rotation)
    (key, values), = given.items()
    where = f"frame_orientation of {frame!r}: reference.{key}"
    if key == "pose":
        q = _numbers(where, values, None)
        try:
            return np.array(robot.frame_placement(q, frame).rotation)
        except ValueError as e:  # the wrong number of joints
            raise SpecError(f"{where}: {e}") from None
    if key == "rpy":
        r, p, y = _numbers(where, values, 3)
        return np.array(pin.rpy.rpyToMatrix(r, p, y))
    xyzw = _numbers(where, values, 4)
    norm = float(np.linalg.norm(xyzw))
    if not norm > 1e-9:
        raise SpecError(f"{where}: a quaternion [x, y, z, w] of non-zero norm is expected, got {xyzw.tolist()}")
    return np.array(pin.Quaternion(xyzw / norm).toRotationMatrix())


class FrameOrientation(TaskMap):
    """Orientation of a frame: the rotation vector e = log(R(q) R_refᵀ), world axes (rad).

    R(q) is the frame's orientation in the world, R_ref a fixed reference
    orientation, and log the SO(3) logarithm (Pinocchio's ``log3``): e = θ u is
    the rotation, angle θ = |e| ≤ π about the world axis u, that carries R_ref to
    R(q).  Its coordinates ``FRAME.rx, .ry, .rz`` are angles (kind
    ``"angular"``): a spring on them has stiffness in N·m/rad and a force on them
    is a moment in N·m.

    Why this convention: expressed in world axes, like the positions of
    `FramePosition`, a diagonal stiffness on [position; orientation] is a
    diagonal 6×6 world-axis Cartesian stiffness; and where R = R_ref the
    Jacobian is the angular rows of the world-aligned frame Jacobian, so the
    coordinates are the small rotations about the world axes of the usual
    Cartesian impedance controllers.  For that, put R_ref at the design's pose
    (``reference: {pose: …}``).

    With E = R R_refᵀ, Ė = [ω]× E for the world angular velocity ω = J_ω q̇, so

        ė = A(E) ω,   A = Jlog3(E) Eᵀ,       J = A J_ω,
        J̇ = Ȧ J_ω + A J̇_ω,   Ȧ = Hlog3(E, Eᵀω) Eᵀ − Jlog3(E) Eᵀ [ω]×,

    with J_ω, J̇_ω the angular rows of `Robot.frame_jacobian` and
    `Robot.frame_jacobian_dot` (``LOCAL_WORLD_ALIGNED``), Jlog3(E) the
    derivative of log along a body-frame rotation of E (E → E exp([v]×)) and
    Hlog3(E, v) its rate along v, both Pinocchio's.  A = I at R = R_ref.

    Parameters
    ----------
    robot : Robot
    frame : str
        Frame name in the robot model.
    reference : mapping, optional
        The reference orientation (see `reference_rotation`); default: the frame's
        orientation at the neutral configuration.

    Raises
    ------
    SingularPoseError
        From `value`, `jacobian`, `jacobian_dot` where the rotation from R_ref
        exceeds `MAX_ROTATION` (near π, where the log map is discontinuous).
    """

    def __init__(self, robot: Robot, frame: str, reference: Mapping | None = None):
        robot.frame_id(frame)
        self.robot, self.frame = robot, frame
        self.reference = None if not reference else {k: v for k, v in dict(reference).items() if v is not None} or None
        self.R_ref = reference_rotation(robot, frame, self.reference)
        self.labels = [f"{frame}.{a}" for a in ("rx", "ry", "rz")]
        self.kinds = ["angular"] * 3

    def _error(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(E = R(q) R_refᵀ, e = log3(E)); raise near θ = π."""
        E = np.array(self.robot.frame_placement(q, self.frame).rotation) @ self.R_ref.T
        e = np.array(pin.log3(E))
        theta = float(np.linalg.norm(e))
        if theta > MAX_ROTATION:
            qq = np.asarray(q, dtype=float)
            raise SingularPoseError(
                f"frame_orientation of {self.frame!r}: at q = {np.round(qq, 6).tolist()} the frame is rotated by "
                f"{theta:.4g} rad ({math.degrees(theta):.1f}°) from its reference orientation, beyond "
                f"{MAX_ROTATION:.4g} rad ({math.degrees(MAX_ROTATION):.0f}°): the log map is discontinuous at π; "
                "give a reference orientation nearer the poses (reference: {pose: [...]}, {rpy: [...]} or "
                "{quaternion: [...]})",
                q=qq, condition_number=float("inf"),
            )
        return E, e

    def value(self, q):
        return self._error(q)[1]

    def _A(self, E: np.ndarray) -> np.ndarray:
        return np.array(pin.Jlog3(E)) @ E.T

    def jacobian(self, q):
        E, _ = self._error(q)
        return self._A(E) @ self.robot.frame_jacobian(q, self.frame)[3:]

    def jacobian_dot(self, q, qd):
        E, _ = self._error(q)
        J_w = self.robot.frame_jacobian(q, self.frame)[3:]
        Jd_w = self.robot.frame_jacobian_dot(q, qd, self.frame)[3:]
        w = J_w @ np.asarray(qd, dtype=float)
        Jl = np.array(pin.Jlog3(E))
        A_dot = np.array(pin.Hlog3(E, E.T @ w)) @ E.T - Jl @ E.T @ _skew(w)
        return A_dot @ J_w + Jl @ E.T @ Jd_w

    def _describe(self):
        d = {"type": "frame_orientation", "frame": self.frame}
        if self.reference:
            d["reference"] = {k: (list(v) if isinstance(v, (list, tuple, np.ndarray)) else v)
                              for k, v in self.reference.items()}
        return d


class JointCoordinates(TaskMap):
    """Chosen joint coordinates themselves (rad for revolute joints, m for prismatic ones).

    Parameters
    ----------
    joints : sequence of int or str
        1-based joint numbers as in the papers (``[5, 6, 7]``) or joint names.
    """

    def __init__(self, robot: Robot, joints: Sequence[int | str]):
        joints = list(joints)
        if not joints:
            raise SpecError("joints component needs at least one joint")
        self._idx = [robot.joint_index(j) for j in joints]
        if len(set(self._idx)) != len(self._idx):
            raise SpecError(f"joints component lists a joint twice: {joints!r}")
        self.robot, self.joints = robot, joints
        names = robot.joint_names
        self.labels = [names[i] for i in self._idx]
        kinds = robot.joint_kinds
        self.kinds = ["linear" if kinds[i] == "prismatic" else "angular" for i in self._idx]
        self._S = np.eye(robot.n)[self._idx]

    def value(self, q):
        return np.asarray(q, dtype=float)[self._idx]

    def jacobian(self, q):
        return self._S.copy()

    def jacobian_dot(self, q, qd):
        return np.zeros_like(self._S)

    def _describe(self):
        return {"type": "joints", "joints": list(self.joints)}


class NullspaceCoordinates(TaskMap):
    """Joint coordinates along the null space of a task's Jacobian at a fixed pose (rad).

        s = Zᵀ (q − q₀),   J = Zᵀ (constant),   J̇ = 0,

    with Z, shape (n, r), an orthonormal basis of the null space of J_t(q₀), the Jacobian of
    the task ``of`` at the pose q₀ (r = n − rank J_t; from the SVD of J_t, each column signed
    so that its entry of largest magnitude is positive).  On a redundant arm these are the
    coordinates of its self-motion at q₀: stacked under the task they complete it to a square
    operation space whose Jacobian [J_t; Zᵀ] at q₀ has the singular values of J_t and r ones
    (the rows of Zᵀ are orthonormal and orthogonal to those of J_t), as Larby & Forni §V-B
    complete theirs with chosen joints.  Away from q₀ the null space of J_t(q) turns and the
    coordinates are no longer exactly the self-motion; J stays well conditioned while the
    rows of J_t(q) stay far from the span of Zᵀ.

    Each coordinate is a unit-norm combination of the joint angles (kind ``"angular"``, rad,
    for revolute joints): a spring on it has stiffness in N·m/rad.

    Parameters
    ----------
    robot : Robot
    task : TaskMap
        The task whose null space is measured (e.g. the 6-D pose of the hand).
    pose : array_like, shape (n,)
        q₀, rad.
    rtol : float
        J_t(q₀) must have full row rank: smallest singular value > rtol · largest.
    """

    def __init__(self, robot: Robot, task: TaskMap, pose, *, rtol: float = 1e-8, spec: list[dict] | None = None):
        q0 = np.asarray(pose, dtype=float)
        if q0.shape != (robot.n,):
            raise SpecError(f"nullspace: pose: expected {robot.n} joint values, got {q0.size}")
        Jt = np.asarray(task.jacobian(q0), dtype=float)
        m, n = Jt.shape
        if m >= n:
            raise SpecError(f"nullspace: the task has {m} coordinates for {n} joints, so no null space")
        _, sv, Vt = np.linalg.svd(Jt)
        if sv[-1] <= rtol * sv[0]:
            raise SingularPoseError(
                "nullspace: the task's Jacobian is singular at the pose (singular values "
                + ", ".join(f"{v:.3g}" for v in sv) + "): its null space is not defined",
                q=q0, condition_number=float(sv[0] / max(sv[-1], 1e-300)))
        Z = Vt[m:].T.copy()
        for k in range(Z.shape[1]):
            if Z[np.argmax(np.abs(Z[:, k])), k] < 0:
                Z[:, k] = -Z[:, k]
        self.robot, self.task, self.pose, self.Z = robot, task, q0, Z
        self._spec = spec if spec is not None else task.describe()
        r = Z.shape[1]
        self.labels = ["nullspace" if r == 1 else f"nullspace.{k + 1}" for k in range(r)]
        self.kinds = ["angular"] * r

    def value(self, q):
        return self.Z.T @ (np.asarray(q, dtype=float) - self.pose)

    def jacobian(self, q):
        return self.Z.T.copy()

    def jacobian_dot(self, q, qd):
        return np.zeros_like(self.Z.T)

    def _describe(self):
        return {"type": "nullspace", "of": list(self._spec), "pose": self.pose.tolist()}


class Stack(TaskMap):
    """Several components stacked into one task vector, in the order given."""

    def __init__(self, components: Sequence[TaskMap]):
        components = list(components)
        if not components:
            raise SpecError("an operation space needs at least one component")
        robots = {id(c.robot) for c in components}
        if len(robots) != 1:
            raise SpecError("all components of a stack must belong to the same robot")
        self.robot = components[0].robot
        self.components = components
        self.labels = [l for c in components for l in c.labels]
        self.kinds = [k for c in components for k in c.kinds]
        if len(set(self.labels)) != len(self.labels):
            raise SpecError(f"operation space repeats a coordinate: {self.labels}")

    def value(self, q):
        return np.concatenate([c.value(q) for c in self.components])

    def jacobian(self, q):
        return np.vstack([c.jacobian(q) for c in self.components])

    def jacobian_dot(self, q, qd):
        return np.vstack([c.jacobian_dot(q, qd) for c in self.components])

    def describe(self):
        return [c._describe() for c in self.components]

    def _describe(self):  # pragma: no cover - stacks describe themselves as lists
        raise NotImplementedError


def build_map(robot: Robot, components: Sequence[dict]) -> Stack:
    """Build a `Stack` from spec components.

    Each component is a dict with ``type`` one of ``frame_position``
    (``frame``, ``axes``), ``frame_height`` (``frame``), ``frame_orientation``
    (``frame``, optional ``reference``: see `FrameOrientation`), ``joints``
    (``joints``: 1-based numbers or names) or ``nullspace`` (``of``: a list of
    components, ``pose``: q₀ in rad; see `NullspaceCoordinates`).
    """
    built: list[TaskMap] = []
    for i, c in enumerate(components):
        kind = c.get("type")
        try:
            if kind == "frame_position":
                built.append(FramePosition(robot, c["frame"], c.get("axes", ("x", "y", "z"))))
            elif kind == "frame_height":
                built.append(FrameHeight(robot, c["frame"]))
            elif kind == "frame_orientation":
                built.append(FrameOrientation(robot, c["frame"], c.get("reference")))
            elif kind == "joints":
                built.append(JointCoordinates(robot, c["joints"]))
            elif kind == "nullspace":
                of = c["of"]
                if not of or any(isinstance(x, dict) and x.get("type") == "nullspace" for x in of):
                    raise SpecError(f"component {i + 1} (nullspace): 'of' must list the task's components "
                                    "(not another nullspace)")
                pose = _numbers(f"component {i + 1} (nullspace): pose", c["pose"], robot.n)
                built.append(NullspaceCoordinates(robot, build_map(robot, of), pose, spec=[dict(x) for x in of]))
            else:
                raise SpecError(
                    f"component {i + 1}: unknown type {kind!r}; expected frame_position, frame_height, "
                    "frame_orientation or joints (or nullspace)"
                )
        except UnknownFrameError:
            raise
        except KeyError as e:
            raise SpecError(f"component {i + 1} ({kind}): missing field {e.args[0]!r}") from e
    return Stack(built)
