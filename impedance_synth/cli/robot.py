"""The ``robot`` command: what an arm is (joints, limits, frames) and where its frames are at a pose.

A user writing a spec for an arm the project ships no problem for needs its joint names and
numbers (for ``joints`` task maps and ``locked_joints``), their kinds and limits (for poses and
certify regions; a continuous joint has none) and its frame names (for ``frame_position`` maps
and disturbances).
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer

from impedance_synth.cli.common import console
from impedance_synth.core.errors import InputError, SpecError
from impedance_synth.core.ranges import check_pose
from impedance_synth.core.report import fmt, new_table, text

#: Robots known by name: the package's own, then example-robot-data's arms.
OWN_ROBOTS = ("planar_2link", "panda", "iiwa14")
#: Prefix naming an arm of example-robot-data (``example_robot_data:ur5``; ``ur5`` alone also works).
ERD_PREFIX = "example_robot_data:"


def named_robots() -> list[str]:
    """Every robot ``robot NAME`` (and a spec's ``robot:``) knows by name."""
    from impedance_synth.robots.named import EXAMPLE_ROBOTS

    return list(OWN_ROBOTS) + [ERD_PREFIX + n for n in EXAMPLE_ROBOTS]


def resolve_robot(source: str):
    """``(robot, pose, where)`` of a robot name, a URDF file or a YAML spec (its robot, first pose).

    ``source`` is a YAML spec, a ``.urdf`` file, one of `OWN_ROBOTS`, ``example_robot_data:NAME``
    (a name of `EXAMPLE_ROBOTS` or a URDF path below example-robot-data's ``robots`` folder) or
    such a NAME alone.  An example-robot-data arm by name comes with its default locked joints
    (its gripper) and its end-effector frame is named in ``where``.

    Raises
    ------
    SpecError
        An unknown name (the message lists the known ones) or a wrong spec.
    """
    from impedance_synth.methods.build import build_robot
    from impedance_synth.methods.schema import RobotSpec
    from impedance_synth.robots.named import EXAMPLE_ROBOTS, example_robot_arm

    path = Path(source)
    if path.suffix in (".yaml", ".yml"):
        from impedance_synth.methods.problem import load

        problem = load(path)
        robot_spec = getattr(problem.spec, "robot", None)
        if robot_spec is None:
            raise SpecError(f"{source}: the spec names no robot (its matrices are given directly)")
        robot = build_robot(robot_spec, problem.base_dir)
        poses = getattr(problem.spec, "poses", None) or [getattr(problem.spec, "q_star", None)
                                                          or getattr(problem.spec, "q", None)]
        q = None if poses[0] is None else np.asarray(poses[0], dtype=float)
        return robot, q, f"{source} (robot of the spec, its first pose)"
    if path.suffix == ".urdf" and not source.startswith(ERD_PREFIX):
        return build_robot(RobotSpec(name="urdf", urdf=str(path))), None, str(path)
    if source in OWN_ROBOTS:
        return build_robot(RobotSpec(name=source)), None, source
    erd = source[len(ERD_PREFIX):] if source.startswith(ERD_PREFIX) else source
    if source.startswith(ERD_PREFIX) or erd in EXAMPLE_ROBOTS:
        robot = example_robot_arm(erd)
        where = ERD_PREFIX + erd
        if erd in EXAMPLE_ROBOTS:
            arm = EXAMPLE_ROBOTS[erd]
            where += f" ({arm.description}; end effector {arm.end_effector})"
        return robot, None, where
    raise SpecError(f"robot: unknown robot {source!r}; expected a YAML spec, a .urdf file or one of "
                    f"{', '.join(named_robots())}")


def pose_of(robot, q: Optional[list[float]], default) -> np.ndarray:
    """The pose to show: ``--q``, else the spec's, else zero clipped into the joint limits."""
    if q:
        v = np.asarray(q, dtype=float)
        if v.shape != (robot.n,):
            raise InputError(f"--q: expected {robot.n} joint values (rad or m), got {v.size}")
        check_pose("--q", v.tolist())
        return v
    if default is not None:
        return default
    return np.clip(np.zeros(robot.n), robot.lower_limits, robot.upper_limits)


def _limit(value: float, kind: str) -> str:
    return "continuous" if kind == "continuous" else fmt(value)


def _list_robots() -> None:
    from impedance_synth.robots.named import EXAMPLE_ROBOTS, example_robot_arm

    t = new_table("robots known by name (robot: NAME in a spec, or robot: {example_robot_data: NAME})",
                  ["name", "n", "end effector", "description"], left={"name", "end effector", "description"})
    own = {"planar_2link": ("2", "ee", "planar two-link arm of Larby & Forni §V-A"),
           "panda": ("7", "panda_hand_tcp", "Franka Emika Panda (example-robot-data), fingers locked"),
           "iiwa14": ("7", "iiwa_link_ee", "KUKA LBR iiwa 14 R820 (URDF shipped with this package)")}
    for name in OWN_ROBOTS:
        t.add_row(text(name), *(text(c) for c in own[name]))
    for name, arm in EXAMPLE_ROBOTS.items():
        n = example_robot_arm(name).n
        t.add_row(text(ERD_PREFIX + name), str(n), text(arm.end_effector), text(arm.description))
    console.print(t)


def robot(
    source: Optional[str] = typer.Argument(None, help="a robot name, a .urdf file or a YAML spec"),
    q: Optional[list[float]] = typer.Option(None, "--q", help="joint values of the pose to show (repeat --q per joint)"),
    list_: bool = typer.Option(False, "--list", help="list the robots known by name"),
) -> None:
    """Show a robot: its joints (number, name, limits, kind), its frames and their positions at a pose."""
    if list_ or source is None:
        _list_robots()
        return
    arm, default, where = resolve_robot(source)
    pose = pose_of(arm, q, default)
    console.print(text(f"{where}: {arm.n} joints, {len(arm.frame_names)} frames"))
    joints = new_table("joints (q in this order, angles rad or displacements m; a continuous joint has no limits)",
                       ["#", "name", "lower", "upper", "q", "kind"], left={"name", "kind"})
    for i, (name, lo, hi, v, kind) in enumerate(zip(arm.joint_names, arm.lower_limits, arm.upper_limits, pose,
                                                     arm.joint_kinds)):
        joints.add_row(str(i + 1), text(name), _limit(float(lo), kind), _limit(float(hi), kind), fmt(float(v)),
                       text(kind))
    console.print(joints)
    frames = new_table("frames: position in the world at q (m)", ["frame", "x", "y", "z"], left={"frame"})
    for name in arm.frame_names:
        if name == "universe":
            continue
        p = arm.frame_position(pose, name)
        frames.add_row(text(name), *(fmt(float(c)) for c in p))
    console.print(frames)


def register(app: typer.Typer) -> None:
    """Add the ``robot`` command to ``app``."""
    app.command()(robot)
