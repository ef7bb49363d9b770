"""From a validated spec to the objects the math works on: robot, task maps, plants."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from impedance_synth.core.errors import DimensionError, SingularPoseError, SpecError, UnknownFrameError
from impedance_synth.core.ranges import MAX_CONDITION_CEILING
from impedance_synth.opspace import OpSpacePlant, Stack, build_map, linearize_poses
from impedance_synth.robots import Robot, from_urdf, iiwa14, panda, planar_2link
from impedance_synth.robots.named import example_robot_arm
from impedance_synth.methods.schema import HinfSpec, RobotSpec

__all__ = ["Problem", "build_robot", "build_problem", "expand"]


def build_robot(spec: RobotSpec, base_dir: Path | None = None) -> Robot:
    """The `Robot` a spec names, with its extra point frames."""
    if spec.name == "planar_2link":
        kw = {k: getattr(spec, k) for k in ("l1", "l2", "m1", "m2", "mass_distribution", "plane")
              if getattr(spec, k) is not None}
        robot = planar_2link(**kw)
    elif spec.name == "panda":
        robot = panda()
    elif spec.name == "iiwa14":
        robot = iiwa14()
    else:
        if spec.example_robot_data:
            # A known arm comes with its gripper locked (the same robot `impedance-synth robot NAME` shows).
            robot = example_robot_arm(spec.example_robot_data, locked_joints=spec.locked_joints)
        else:
            path = Path(spec.urdf)
            if not path.is_absolute() and base_dir is not None:
                path = base_dir / path
            robot = from_urdf(path, locked_joints=spec.locked_joints)
    for f in spec.frames:
        try:
            robot.add_point_frame(f.name, f.parent, f.xyz)
        except UnknownFrameError as e:
            raise SpecError(f"robot.frames ({f.name}): {e}") from None
    return robot


def expand(name: str, value, size: int) -> np.ndarray | None:
    """A scalar or a list of ``size`` numbers as a vector (None stays None)."""
    if value is None:
        return None
    a = np.atleast_1d(np.asarray(value, dtype=float))
    if a.shape == (1,):
        a = np.full(size, a[0])
    if a.shape != (size,):
        raise SpecError(f"{name}: expected one number or {size} numbers (one per coordinate), got {a.size}")
    return a


@dataclass
class Problem:
    """A spec made concrete: the robot, the maps h_c and h_d, and a plant per pose."""

    spec: HinfSpec
    robot: Robot
    h_c: Stack
    h_d: Stack
    plants: list[OpSpacePlant]

    @property
    def labels(self) -> list[str]:
        """Operation-space coordinate labels, in the order of k and b."""
        return self.h_c.labels

    @property
    def units(self) -> tuple[list[str], list[str]]:
        """Units of k and b per coordinate."""
        k = ["N/m" if kind == "linear" else "N·m/rad" for kind in self.h_c.kinds]
        b = ["N·s/m" if kind == "linear" else "N·m·s/rad" for kind in self.h_c.kinds]
        return k, b


def build_problem(spec: HinfSpec, base_dir: Path | None = None) -> Problem:
    """Build the robot, the task maps and the plant (7) at every pose of ``spec``.

    Raises
    ------
    SpecError
        A field does not fit the robot (pose length, unknown frame, weight size).
    SingularPoseError
        J_c is singular or non-square at a pose, or its condition number is above
        ``synthesis.max_jacobian_condition`` (the message names the pose and how to proceed).
    """
    robot = build_robot(spec.robot, base_dir)
    try:
        h_c = build_map(robot, [c.model_dump() for c in spec.operation_space])
    except UnknownFrameError as e:
        raise SpecError(f"operation_space: {e}") from None
    if spec.disturbance.at == "same":
        h_d = h_c
    else:
        try:
            h_d = build_map(robot, [c.model_dump() for c in spec.disturbance.at])
        except UnknownFrameError as e:
            raise SpecError(f"disturbance.at: {e}") from None
    for i, q in enumerate(spec.poses):
        if len(q) != robot.n:
            raise SpecError(f"poses[{i + 1}]: expected {robot.n} joint values for {robot.name}, got {len(q)}")
    labels = spec.pose_labels or [""] * len(spec.poses)
    try:
        plants = linearize_poses(h_c, h_d, [np.array(q) for q in spec.poses],
                                 spec.disturbance.W1, spec.disturbance.W2, labels=labels,
                                 max_condition=spec.synthesis.max_jacobian_condition)
    except DimensionError as e:
        raise SpecError(f"disturbance: {e} (z_d has {h_d.dim} coordinates: {', '.join(h_d.labels)})") from None
    except SingularPoseError as e:
        limit = spec.synthesis.max_jacobian_condition
        if not (limit < e.condition_number <= MAX_CONDITION_CEILING):
            raise
        raise SingularPoseError(
            f"{e}: the gains there would be the solver's round-off (cond(Λ) grows as cond(J_c)²); move the pose "
            f"away from the singularity, or raise synthesis.max_jacobian_condition (at most "
            f"{MAX_CONDITION_CEILING:g}) to accept it", pose_index=e.pose_index, q=e.q,
            condition_number=e.condition_number) from None
    if spec.synthesis.gain_limits is not None:
        for f in ("k_max", "b_max", "k_min", "b_min"):
            expand(f"synthesis.gain_limits.{f}", getattr(spec.synthesis.gain_limits, f), h_c.dim)
    return Problem(spec=spec, robot=robot, h_c=h_c, h_d=h_d, plants=plants)
