"""Task maps z = h(q): where virtual springs act, or where a disturbance acts.

Each map is bound to a `Robot` and gives the value h(q), the Jacobian
J(q) = ∂h/∂q and its time derivative J̇(q, q̇), all from Pinocchio's frame
kinematics.  Components stack into one operation space, e.g. the hybrid space
of Larby & Forni §V-B: end-effector position, elbow height, joints 5–7.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from impedance_synth.core.errors import SpecError, UnknownFrameError
from impedance_synth.robots.robot import Robot

__all__ = ["TaskMap", "FramePosition", "FrameHeight", "JointCoordinates", "Stack", "AXES"]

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


class JointCoordinates(TaskMap):
    """Chosen joint coordinates themselves (rad for revolute joints).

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
        self.kinds = ["angular"] * len(joints)  # revolute joints (all named robots)
        self._S = np.eye(robot.n)[self._idx]

    def value(self, q):
        return np.asarray(q, dtype=float)[self._idx]

    def jacobian(self, q):
        return self._S.copy()

    def jacobian_dot(self, q, qd):
        return np.zeros_like(self._S)

    def _describe(self):
        return {"type": "joints", "joints": list(self.joints)}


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
    (``frame``, ``axes``), ``frame_height`` (``frame``) or ``joints``
    (``joints``: 1-based numbers or names).
    """
    built: list[TaskMap] = []
    for i, c in enumerate(components):
        kind = c.get("type")
        try:
            if kind == "frame_position":
                built.append(FramePosition(robot, c["frame"], c.get("axes", ("x", "y", "z"))))
            elif kind == "frame_height":
                built.append(FrameHeight(robot, c["frame"]))
            elif kind == "joints":
                built.append(JointCoordinates(robot, c["joints"]))
            else:
                raise SpecError(
                    f"component {i + 1}: unknown type {kind!r}; expected frame_position, frame_height or joints"
                )
        except UnknownFrameError:
            raise
        except KeyError as e:
            raise SpecError(f"component {i + 1} ({kind}): missing field {e.args[0]!r}") from e
    return Stack(built)
