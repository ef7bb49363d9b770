"""Named robots: a planar 2-link arm, the Franka Panda, the KUKA LBR iiwa 14, example-robot-data's arms, any URDF.

Each constructor returns a `Robot`.  Models are read from files that are
installed with a package (ours or example-robot-data): nothing is downloaded.
"""

from __future__ import annotations

import importlib.metadata
import importlib.resources
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from impedance_synth.core.errors import InputError, SpecError
from impedance_synth.core.ranges import LENGTH_RANGE, MASS_RANGE, check_range
from impedance_synth.robots.robot import Robot, unique_frame_names
from impedance_synth.robots.urdf_checks import check_model_masses, check_urdf

__all__ = ["planar_2link", "panda", "iiwa14", "from_urdf", "example_robot_data_path", "example_robot",
           "example_robot_arm", "ExampleArm", "EXAMPLE_ROBOTS", "STANDARD_GRAVITY"]

#: Standard gravity, m/s² (ISO 80000-3).
STANDARD_GRAVITY = 9.80665


def planar_2link(
    l1: float = 1.0,
    l2: float = 1.0,
    m1: float = 3.0,
    m2: float = 3.0,
    mass_distribution: str = "point",
    plane: str = "vertical",
) -> Robot:
    """Planar two-link arm moving in the world x-y plane (joint axes along z).

    Joint angles follow the usual planar convention: q1 is the angle of link 1
    from the x axis, q2 the angle of link 2 relative to link 1, so that the
    end effector sits at (l1 cos q1 + l2 cos(q1+q2), l1 sin q1 + l2 sin(q1+q2)).
    This is the arm of Larby & Forni, §V-A (Fig. 1): 1 m links of 3 kg, with
    ``q_b* = (0, π/2)`` placing the end effector at r = (1, 1).

    Parameters
    ----------
    l1, l2 : float
        Link lengths, m, within `impedance_synth.core.ranges.LENGTH_RANGE` (1 mm to 100 m).
    m1, m2 : float
        Link masses, kg, within `impedance_synth.core.ranges.MASS_RANGE` (1 mg to 100 t: the two
        masses are the arm's whole inertia, so M(q) must stay far from round-off and overflow).
    mass_distribution : {"point", "rod"}
        ``"point"`` (default): each mass is a point at the distal end of its link
        (zero rotational inertia) — the textbook two-link model, and the one
        whose M(q) has the simplest closed form.  The paper does not state the
        distribution; this default is documented, not inferred.  ``"rod"``:
        uniform slender rods, centre of mass at mid-link, inertia m l²/12 about it.
    plane : {"vertical", "horizontal"}
        ``"vertical"`` (default): gravity acts along -y, so y is the height, as
        in the paper's figure.  ``"horizontal"``: gravity along -z, normal to
        the plane of motion (no gravity torque on the joints).

    Returns
    -------
    Robot
        Frames: ``joint1``, ``joint2`` (joint frames), ``link1``, ``link2``
        (bodies), ``elbow`` (distal end of link 1) and ``ee`` (distal end of link 2).
    """
    for name, v, (lo, hi), unit in (("l1", l1, LENGTH_RANGE, "m"), ("l2", l2, LENGTH_RANGE, "m"),
                                    ("m1", m1, MASS_RANGE, "kg"), ("m2", m2, MASS_RANGE, "kg")):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise SpecError(f"robot.{name} must be a positive finite number, got {v!r}")
        try:
            check_range(f"robot.{name}", float(v), lo, hi, unit)
        except (InputError, OverflowError) as e:
            raise SpecError(str(e) if isinstance(e, InputError) else f"robot.{name}: {v!r} is too large") from None
    if mass_distribution not in ("point", "rod"):
        raise SpecError(f"robot.mass_distribution must be 'point' or 'rod', got {mass_distribution!r}")
    if plane not in ("vertical", "horizontal"):
        raise SpecError(f"robot.plane must be 'vertical' or 'horizontal', got {plane!r}")

    model = pin.Model()
    model.name = "planar_2link"
    lengths, masses = (float(l1), float(l2)), (float(m1), float(m2))
    parent = 0
    placement = pin.SE3.Identity()
    for i, (l, m) in enumerate(zip(lengths, masses), start=1):
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i}")
        model.lowerPositionLimit[jid - 1] = -2 * math.pi
        model.upperPositionLimit[jid - 1] = 2 * math.pi
        if mass_distribution == "point":
            inertia = pin.Inertia(m, np.array([l, 0.0, 0.0]), np.zeros((3, 3)))
        else:
            I_c = m * l * l / 12.0
            inertia = pin.Inertia(m, np.array([l / 2, 0.0, 0.0]), np.diag([1e-12 * m, I_c, I_c]))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        jframe = model.addJointFrame(jid)
        model.addBodyFrame(f"link{i}", jid, pin.SE3.Identity(), jframe)
        tip = "elbow" if i == 1 else "ee"
        model.addFrame(
            pin.Frame(tip, jid, pin.SE3(np.eye(3), np.array([l, 0.0, 0.0])), pin.FrameType.OP_FRAME)
        )
        parent = jid
        placement = pin.SE3(np.eye(3), np.array([l, 0.0, 0.0]))
    g = STANDARD_GRAVITY
    model.gravity.linear = np.array([0.0, -g, 0.0]) if plane == "vertical" else np.array([0.0, 0.0, -g])
    src = f"planar_2link(l1={l1}, l2={l2}, m1={m1}, m2={m2}, mass_distribution={mass_distribution!r}, plane={plane!r})"
    return Robot(model, name="planar_2link", source=src)


def example_robot_data_path(relative: str) -> Path:
    """Path of a file shipped by the installed example-robot-data package.

    The package (6.x on PyPI) installs its robots under the ``cmeel.prefix``
    share folder and has no Python loader; the file is found through the
    package's installed-file record, never through a hard-coded path.

    Parameters
    ----------
    relative : str
        Path below ``share/example-robot-data/robots``, e.g.
        ``"panda_description/urdf/panda.urdf"``.
    """
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError as e:
        raise SpecError("this robot needs the package example-robot-data (pip install example-robot-data)") from e
    suffix = "example-robot-data/robots/" + relative
    for f in files:
        if str(f).replace("\\", "/").endswith(suffix):
            p = Path(f.locate())
            if p.is_file():
                return p
    raise SpecError(f"example-robot-data is installed but has no file {relative!r}")


class ExampleArm(NamedTuple):
    """A fixed-base arm of example-robot-data, as `EXAMPLE_ROBOTS` names it.

    Attributes
    ----------
    urdf : str
        Its URDF, below the package's ``robots`` folder.
    end_effector : str
        The frame at the tool (flange, TCP or hand), for ``frame_position`` maps and disturbances.
    locked_joints : dict
        Gripper joints held by default (name → rad or m), so that ``n`` counts the arm's joints.
    description : str
        What the arm is: maker, model, degrees of freedom, continuous joints.
    """

    urdf: str
    end_effector: str
    locked_joints: dict[str, float]
    description: str


#: Fixed-base arms of example-robot-data by name (``robot: {example_robot_data: NAME}``).
EXAMPLE_ROBOTS: dict[str, ExampleArm] = {
    "panda": ExampleArm("panda_description/urdf/panda.urdf", "panda_hand_tcp",
                        {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0},
                        "Franka Emika Panda, 7 DoF; fingers locked closed (as `panda`)"),
    "ur3": ExampleArm("ur_description/urdf/ur3_robot.urdf", "tool0", {},
                      "Universal Robots UR3, 6 DoF, joints ±2π (elbow ±π)"),
    "ur5": ExampleArm("ur_description/urdf/ur5_robot.urdf", "tool0", {},
                      "Universal Robots UR5, 6 DoF, joints ±2π (elbow ±π)"),
    "ur10": ExampleArm("ur_description/urdf/ur10_robot.urdf", "tool0", {},
                       "Universal Robots UR10, 6 DoF, joints ±2π (elbow ±π)"),
    "kinova": ExampleArm("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector", {},
                         "Kinova Jaco² j2s6s200, 6 DoF, joints 1, 4 and 6 continuous; 2-finger hand fixed"),
    "xarm7": ExampleArm("xarm_description/urdf/xarm7.urdf", "link_eef", {},
                        "UFactory xArm 7, 7 DoF"),
    "z1": ExampleArm("z1_description/urdf/z1.urdf", "gripperStator", {"jointGripper": 0.0},
                     "Unitree Z1, 6 DoF; gripper joint locked at 0"),
    "so100": ExampleArm("so_arm_description/urdf/so100.urdf", "gripper", {"gripper": 0.0},
                        "SO-ARM100, 5 DoF; jaw joint locked at 0 (frame 'gripper' is the fixed-jaw link)"),
    "so101": ExampleArm("so_arm_description/urdf/so101.urdf", "gripper_frame_link", {"gripper": 0.0},
                        "SO-101, 5 DoF; jaw joint locked at 0"),
    "double_pendulum": ExampleArm("double_pendulum_description/urdf/double_pendulum_continuous.urdf", "link2", {},
                                  "double pendulum, 2 DoF, both joints continuous"),
}


def _unknown_example(name) -> SpecError:
    return SpecError(f"robot.example_robot_data: unknown robot {name!r}; expected one of "
                     f"{', '.join(EXAMPLE_ROBOTS)} or a path such as 'ur_description/urdf/ur5_robot.urdf'")


def example_robot(name: str) -> Path:
    """The URDF of an example-robot-data arm, by name (`EXAMPLE_ROBOTS`) or by its path below
    the package's ``robots`` folder (``"ur_description/urdf/ur5_robot.urdf"``)."""
    if not isinstance(name, str):
        raise _unknown_example(name)
    if name in EXAMPLE_ROBOTS:
        return example_robot_data_path(EXAMPLE_ROBOTS[name].urdf)
    if "/" in name and name.endswith(".urdf"):
        return example_robot_data_path(name)
    raise _unknown_example(name)


def example_robot_arm(name: str, locked_joints: dict[str, float] | None = None) -> Robot:
    """An example-robot-data arm as a `Robot`, by name (`EXAMPLE_ROBOTS`) or URDF path.

    Parameters
    ----------
    name : str
        A key of `EXAMPLE_ROBOTS` (its default ``locked_joints`` apply) or a path below
        the package's ``robots`` folder (nothing locked by default).
    locked_joints : dict, optional
        Joint name → position (rad or m) to lock, on top of the arm's defaults (a value
        given here replaces a default's).

    Returns
    -------
    Robot
        Named ``name`` for a known arm (the file stem for a path); ``source`` is the URDF
        path (the simulation reads the same file).
    """
    path = example_robot(name)
    arm = EXAMPLE_ROBOTS.get(name)
    locked = {**(arm.locked_joints if arm else {}), **(locked_joints or {})}
    return from_urdf(path, locked_joints=locked, name=name if arm else None)


def from_urdf(path: str | Path, *, locked_joints: dict[str, float] | None = None, name: str | None = None) -> Robot:
    """Load any fixed-base URDF, optionally locking joints at given positions.

    Parameters
    ----------
    path : str or Path
        URDF file.  Only kinematics and inertials are read (no meshes).  Its physics is checked
        first (`impedance_synth.robots.urdf_checks.check_urdf`: finite numbers, masses, inertias
        and limits), and Pinocchio's model is then checked to hold the file's total mass.
    locked_joints : dict, optional
        Joint name → position (rad or m) for joints to remove from the model
        (Pinocchio ``buildReducedModel``).
    name : str, optional
        Robot name in results; default the file stem.
    """
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"robot.urdf: no such file {str(path)!r}")
    xml_mass = check_urdf(path)  # the physics, before the parser can drop or accept anything
    try:
        model = pin.buildModelFromUrdf(str(path))
    except Exception as e:  # Pinocchio raises bare RuntimeError/ValueError on bad URDF
        raise SpecError(f"robot.urdf: cannot read {str(path)!r}: {e}") from e
    check_model_masses(model, xml_mass, path)
    unique_frame_names(model)  # a link and a joint of the same name would stop buildReducedModel
    if locked_joints:
        ids, q0 = [], pin.neutral(model)
        for jname, value in locked_joints.items():
            if not model.existJointName(jname):
                raise SpecError(f"robot.locked_joints: unknown joint {jname!r} in {path.name}")
            jid = model.getJointId(jname)
            idx = model.joints[jid].idx_q
            if model.joints[jid].nq == 1:  # a revolute or prismatic joint: held within its limits
                lo, hi = float(model.lowerPositionLimit[idx]), float(model.upperPositionLimit[idx])
                if not (math.isfinite(float(value)) and lo - 1e-12 <= float(value) <= hi + 1e-12):
                    raise SpecError(f"robot.locked_joints.{jname}: {value!r} is outside the joint's limits "
                                    f"[{lo:g}, {hi:g}]")
            ids.append(jid)
            # Locked, its joint frame becomes a fixed frame named after the joint: use the joint
            # frame's name, made unique by unique_frame_names (so100: "gripper" -> "gripper_joint").
            jframe = next(f for f in model.frames if f.type == pin.FrameType.JOINT and f.parentJoint == jid)
            model.names[jid] = jframe.name
            q0[model.joints[jid].idx_q] = float(value)
        model = pin.buildReducedModel(model, ids, q0)
    return Robot(model, name=name or path.stem, source=str(path))


def panda(finger_width: float = 0.0) -> Robot:
    """Franka Emika Panda, 7 DoF, from example-robot-data's ``panda.urdf``.

    The two finger joints are locked (at ``finger_width / 2`` each, m) so
    that the arm has 7 degrees of freedom.  Frames of interest:
    ``panda_link1`` … ``panda_link8``, ``panda_hand``, ``panda_hand_tcp``.
    """
    path = example_robot_data_path("panda_description/urdf/panda.urdf")
    half = float(finger_width) / 2
    robot = from_urdf(path, locked_joints={"panda_finger_joint1": half, "panda_finger_joint2": half}, name="panda")
    robot.source = f"example-robot-data {importlib.metadata.version('example-robot-data')}: {path.name}, fingers locked"
    return robot


def iiwa14() -> Robot:
    """KUKA LBR iiwa 14 R820, 7 DoF, from the URDF shipped with this package.

    The URDF (``robots/data/iiwa14.urdf``) is written from published kinematic
    and inertial parameters; its header cites the sources.  Frames of
    interest: ``iiwa_link_1`` … ``iiwa_link_7``, ``iiwa_link_ee`` (flange).
    """
    ref = importlib.resources.files("impedance_synth.robots") / "data" / "iiwa14.urdf"
    with importlib.resources.as_file(ref) as p:
        robot = from_urdf(p, name="iiwa14")
    robot.source = "impedance_synth/robots/data/iiwa14.urdf"
    return robot
