"""A MuJoCo model built from a `Robot`: same kinematics, masses and inertias.

Two ways to build it, which must give the same dynamics:

* ``source="pinocchio"`` — MJCF generated from the Pinocchio model itself: one
  MuJoCo body per Pinocchio joint, placed at the joint placement, with the
  joint's spatial inertia (mass, centre of mass, inertia about it).  Works for
  every `Robot`, including the programmatic `planar_2link`.
* ``source="urdf"`` — the robot's URDF read by MuJoCo's own URDF importer,
  stripped of everything that is not kinematics or inertia (visual and
  collision elements — the Panda's ``.dae`` meshes do not load in MuJoCo —,
  ``<dynamics>`` damping and friction, ``<limit>``, ``<safety_controller>``,
  transmissions), compiled with ``fusestatic="false"`` so that massless frames
  such as a TCP survive.  Joints that the `Robot` locked (the Panda's
  fingers) become fixed joints at the locked position.  This parser is
  independent of Pinocchio's, so the comparison of M(q) and of the bias forces
  with Pinocchio's is a genuine cross-check of the model.

Continuous (unbounded revolute) joints are MuJoCo hinges in both builds (the
`Robot` holds them as revolute joints without limits, `impedance_synth.robots.robot`;
MuJoCo's URDF importer makes a ``continuous`` joint a hinge), so ``qpos`` of
every joint is the joint angle or displacement, the robot's q.

Nothing is added that the `Robot` does not have: no joint damping, armature,
friction, joint limits, contacts or actuator limits, unless asked for
(``joint_damping``, ``armature``).  Every frame of the `Robot` gets a MuJoCo
site of the same name, fixed to the body of its parent joint.  A disturbance
acting at a frame is applied through a *port* (``ports``,
`SimModel.with_ports`): a body without mass, inertia or joint welded at the
frame, named ``PORT_PREFIX + frame``, whose ``xfrc_applied`` acts at the frame.
It changes neither M(q) nor the bias forces.

MuJoCo needs a positive mass and positive principal moments of inertia for
every moving body; the point masses of `planar_2link` have zero rotational
inertia.  Such moments are raised to `MIN_INERTIA` (and a zero mass to
`MIN_MASS`); `SimModel.inertia_added` reports the largest change, which is
far below the precision of the comparison with Pinocchio.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from impedance_synth.core.validate import as_vector
from impedance_synth.core.errors import SpecError, UnknownFrameError
from impedance_synth.robots.robot import Robot

__all__ = ["SimModel", "build_model", "mjcf_from_robot", "MIN_INERTIA", "MIN_MASS", "INTEGRATORS", "PORT_PREFIX"]

#: Floor on each principal moment of inertia of a moving body, kg·m² (MuJoCo rejects zero).
MIN_INERTIA = 1e-12
#: Floor on the mass of a moving body, kg.
MIN_MASS = 1e-12
#: MuJoCo integrators by name.
INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}

#: Name prefix of the massless port bodies at which disturbances act.
PORT_PREFIX = "port:"

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _fmt(v) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(v))


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(np.asarray(R, dtype=float)).normalized().coeffs()
    return np.array([w, x, y, z])


def _joint_kind(jmodel) -> tuple[str, np.ndarray]:
    """MuJoCo joint type and axis (in the joint frame) of a Pinocchio joint model."""
    name = jmodel.shortname()
    if name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return "hinge", np.array(_AXES[name[-1]])
    if name in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return "slide", np.array(_AXES[name[-1]])
    if name == "JointModelRevoluteUnaligned":
        return "hinge", np.array(jmodel.extract().axis, dtype=float)
    if name == "JointModelPrismaticUnaligned":
        return "slide", np.array(jmodel.extract().axis, dtype=float)
    raise SpecError(f"the simulation supports revolute, continuous and prismatic joints only, got {name}")


def _floored_inertia(inertia: pin.Inertia) -> tuple[float, np.ndarray, np.ndarray, float]:
    """Mass, centre of mass, rotational inertia about it (floored), and the largest change."""
    mass = float(inertia.mass)
    com = np.array(inertia.lever, dtype=float)
    I = np.array(inertia.inertia, dtype=float)
    I = 0.5 * (I + I.T)
    lam, V = np.linalg.eigh(I)
    lam_f = np.maximum(lam, MIN_INERTIA)
    added = float(np.max(lam_f - lam))
    if mass < MIN_MASS:
        added = max(added, MIN_MASS - mass)
        mass = MIN_MASS
    return mass, com, (V * lam_f) @ V.T, added


def _frame_sites(robot: Robot) -> dict[int, list[tuple[str, pin.SE3]]]:
    """Sites per Pinocchio joint id: (frame name, placement in the joint frame); names unique."""
    out: dict[int, list[tuple[str, pin.SE3]]] = {}
    seen: set[str] = set()
    for f in robot.model.frames:
        if f.name in seen or f.name == "universe":
            continue
        seen.add(f.name)
        out.setdefault(int(f.parentJoint), []).append((f.name, pin.SE3(f.placement)))
    return out


def _port_frames(robot: Robot, ports) -> set[str]:
    """The frames asked for as ports, checked against the robot's frames."""
    ports = set(ports)
    names = {f.name for f in robot.model.frames}
    for p in sorted(ports):
        if p not in names or p == "universe":
            raise UnknownFrameError(f"unknown frame {p!r} in robot {robot.name!r} for a disturbance port")
    return ports


def _check_options(timestep: float, integrator: str) -> None:
    if not (isinstance(timestep, (int, float)) and math.isfinite(timestep) and timestep > 0):
        raise SpecError(f"simulation.physics_dt must be a positive number of seconds, got {timestep!r}")
    if integrator not in INTEGRATORS:
        raise SpecError(f"simulation.integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")


def mjcf_from_robot(
    robot: Robot,
    *,
    timestep: float = 1e-3,
    integrator: str = "RK4",
    joint_damping=None,
    armature=None,
    ports=(),
) -> tuple[str, float]:
    """MJCF text of the robot, generated from its Pinocchio model.

    Parameters
    ----------
    robot : Robot
    timestep : float
        Physics step, s.
    integrator : {"Euler", "RK4", "implicit", "implicitfast"}
    joint_damping, armature : array_like, shape (n,), optional
        Viscous joint damping (N·m·s/rad) and rotor inertia (kg·m²) per joint;
        default none (zero), as in the Pinocchio model.
    ports : iterable of str
        Frames that get a massless port body (see the module notes).

    Returns
    -------
    xml : str
    inertia_added : float
        Largest change made by the floors `MIN_INERTIA`, `MIN_MASS` (kg·m² or kg).
    """
    _check_options(timestep, integrator)
    model = robot.model
    n = robot.n
    damping = np.zeros(n) if joint_damping is None else as_vector("joint_damping", joint_damping, n)
    arm = np.zeros(n) if armature is None else as_vector("armature", armature, n)
    g = np.array(model.gravity.linear, dtype=float)
    sites = _frame_sites(robot)
    ports = _port_frames(robot, ports)
    children: dict[int, list[int]] = {}
    for j in range(1, model.njoints):
        children.setdefault(int(model.parents[j]), []).append(j)

    root = ET.Element("mujoco", model=robot.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false",
                  balanceinertia="false", fusestatic="false")
    opt = ET.SubElement(root, "option", timestep=repr(float(timestep)), gravity=_fmt(g), integrator=integrator)
    ET.SubElement(opt, "flag", contact="disable")
    world = ET.SubElement(root, "worldbody")
    actuators = ET.SubElement(root, "actuator")
    added = 0.0

    def add_sites(parent_el, jid):
        for name, M in sites.get(jid, []):
            pos, quat = _fmt(M.translation), _fmt(_quat_wxyz(M.rotation))
            ET.SubElement(parent_el, "site", name=name, pos=pos, quat=quat)
            if name in ports:
                port = ET.SubElement(parent_el, "body", name=PORT_PREFIX + name, pos=pos, quat=quat)
                ET.SubElement(port, "inertial", pos="0 0 0", mass="0", diaginertia="0 0 0")

    def add_body(parent_el, jid):
        nonlocal added
        jname = model.names[jid]
        M = model.jointPlacements[jid]
        body = ET.SubElement(parent_el, "body", name=f"{jname}_body", pos=_fmt(M.translation),
                             quat=_fmt(_quat_wxyz(M.rotation)))
        kind, axis = _joint_kind(model.joints[jid])
        i = model.joints[jid].idx_v
        ET.SubElement(body, "joint", name=jname, type=kind, axis=_fmt(axis), pos="0 0 0",
                      damping=repr(float(damping[i])), armature=repr(float(arm[i])), limited="false")
        mass, com, I, a = _floored_inertia(model.inertias[jid])
        added = max(added, a)
        ET.SubElement(body, "inertial", pos=_fmt(com), mass=repr(mass),
                      fullinertia=_fmt([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))
        add_sites(body, jid)
        ET.SubElement(actuators, "motor", name=jname, joint=jname, gear="1")
        for c in children.get(jid, []):
            add_body(body, c)

    add_sites(world, 0)
    for c in children.get(0, []):
        add_body(world, c)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode"), added


def _stripped_urdf(robot: Robot, path: Path) -> str:
    """The URDF text with only links, joints, origins, axes and inertials; locked joints fixed."""
    try:
        tree = ET.parse(path)
    except (OSError, ET.ParseError) as e:
        raise SpecError(f"cannot read URDF {str(path)!r} for the simulation: {e}") from e
    urdf = tree.getroot()
    for tag in ("transmission", "gazebo", "mujoco"):
        for el in urdf.findall(tag):
            urdf.remove(el)
    for link in urdf.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    model = robot.model
    movable = set(robot.joint_names)
    for joint in urdf.findall("joint"):
        for tag in ("dynamics", "limit", "safety_controller", "mimic", "calibration"):
            for el in joint.findall(tag):
                joint.remove(el)
        name, jtype = joint.get("name"), joint.get("type")
        if jtype in ("fixed", "floating", "planar") or name in movable:
            if jtype in ("floating", "planar"):
                raise SpecError(f"URDF joint {name!r} of type {jtype} is not supported by the simulation")
            continue
        # A joint the Robot locked: fixed at the placement Pinocchio used (child link relative to parent link).
        parent = joint.find("parent").get("link")
        child = joint.find("child").get("link")
        if not (model.existFrame(parent) and model.existFrame(child)):
            raise SpecError(f"URDF joint {name!r} is neither a joint of robot {robot.name!r} nor locked in it")
        fp, fc = model.frames[model.getFrameId(parent)], model.frames[model.getFrameId(child)]
        if fp.parentJoint != fc.parentJoint:
            raise SpecError(f"URDF joint {name!r}: cannot recover its locked position from the Pinocchio model")
        rel = fp.placement.inverse() * fc.placement
        joint.set("type", "fixed")
        for el in joint.findall("origin") + joint.findall("axis"):
            joint.remove(el)
        rpy = pin.rpy.matrixToRpy(rel.rotation)
        ET.SubElement(joint, "origin", xyz=_fmt(rel.translation), rpy=_fmt(rpy))
    ext = ET.SubElement(urdf, "mujoco")
    ET.SubElement(ext, "compiler", fusestatic="false", discardvisual="true", balanceinertia="false",
                  strippath="true")
    return ET.tostring(urdf, encoding="unicode")


def _urdf_path(robot: Robot) -> Path | None:
    """The URDF file of a robot loaded from one, else None."""
    from impedance_synth.robots.named import example_robot_data_path

    if robot.name == "panda":
        return example_robot_data_path("panda_description/urdf/panda.urdf")
    if robot.name == "iiwa14":
        import importlib.resources

        ref = importlib.resources.files("impedance_synth.robots") / "data" / "iiwa14.urdf"
        return Path(str(ref))
    p = Path(robot.source) if robot.source else None
    return p if p is not None and p.suffix == ".urdf" and p.is_file() else None


def _spec_from_urdf(robot: Robot, path: Path, timestep, integrator, damping, arm, ports=()) -> "mujoco.MjSpec":
    spec = mujoco.MjSpec.from_string(_stripped_urdf(robot, path))
    spec.option.timestep = float(timestep)
    spec.option.integrator = INTEGRATORS[integrator]
    spec.option.gravity = np.array(robot.model.gravity.linear, dtype=float)
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    model = robot.model
    for i, name in enumerate(robot.joint_names):
        j = spec.joint(name)
        if j is None:
            raise SpecError(f"MuJoCo's URDF import has no joint {name!r} of robot {robot.name!r}")
        j.damping = np.array([float(damping[i]), 0.0, 0.0])  # MuJoCo 4: polynomial damping coefficients
        j.stiffness = np.zeros(3)
        j.armature = float(arm[i])
        j.frictionloss = 0.0
        j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gear[0] = 1.0
    # The body that carries each Pinocchio joint is the URDF child link of that joint.
    child_of = {}
    for body in spec.bodies:
        for j in body.joints:
            child_of[j.name] = body
    ports = _port_frames(robot, ports)
    for jid, items in _frame_sites(robot).items():
        body = spec.worldbody if jid == 0 else child_of[model.names[jid]]
        for name, M in items:
            pos, quat = np.array(M.translation), _quat_wxyz(M.rotation)
            body.add_site(name=name, pos=pos, quat=quat)
            if name in ports:
                port = body.add_body(name=PORT_PREFIX + name, pos=pos, quat=quat)
                port.explicitinertial = True
                port.mass, port.ipos, port.iquat, port.inertia = 0.0, np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3)
    return spec


@dataclass
class SimModel:
    """A compiled MuJoCo model of a `Robot`, with the maps between the two.

    Attributes
    ----------
    robot : Robot
        The robot it was built from (the controller's model).
    model : mujoco.MjModel
    source : {"pinocchio", "urdf"}
        Which description MuJoCo compiled (see the module notes).
    xml : str
        The MJCF of the compiled model (``mujoco.mj_saveLastXML`` style text).
    qpos_adr, dof_adr : ndarray of int, shape (n,)
        MuJoCo qpos and dof address of each joint, in the order of the robot's q.
    site_ids : dict
        Frame name → MuJoCo site id (every frame of the robot).
    inertia_added : float
        Largest change made by the floors `MIN_INERTIA`, `MIN_MASS`.
    port_ids : dict
        Frame name → MuJoCo body id of its port (only the frames built with one).
    options : dict
        The options of `build_model` it was built with (to derive `with_ports`).
    """

    robot: Robot
    model: "mujoco.MjModel"
    source: str
    xml: str
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    site_ids: dict[str, int] = field(default_factory=dict)
    inertia_added: float = 0.0
    port_ids: dict[str, int] = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    _derived: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def n(self) -> int:
        return self.robot.n

    @property
    def timestep(self) -> float:
        """Physics step, s."""
        return float(self.model.opt.timestep)

    @property
    def integrator(self) -> str:
        inv = {int(v): k for k, v in INTEGRATORS.items()}
        return inv[int(self.model.opt.integrator)]

    def make_data(self) -> "mujoco.MjData":
        return mujoco.MjData(self.model)

    def site_id(self, frame: str) -> int:
        """MuJoCo site id of ``frame``; `UnknownFrameError` listing the frames otherwise."""
        if frame not in self.site_ids:
            raise UnknownFrameError(
                f"unknown frame {frame!r} in robot {self.robot.name!r}; available frames: "
                + ", ".join(self.site_ids)
            )
        return self.site_ids[frame]

    def port_body(self, frame: str) -> int:
        """MuJoCo body id of the port at ``frame`` (`with_ports`)."""
        self.site_id(frame)
        if frame not in self.port_ids:
            raise UnknownFrameError(f"frame {frame!r} has no disturbance port in this model; use with_ports")
        return self.port_ids[frame]

    def with_ports(self, frames) -> "SimModel":
        """This model with a port at each of ``frames`` (built once, then reused).

        The ports are massless bodies (module notes), so the dynamics are those
        of this model; timestep and integrator are this model's current ones.
        """
        want = frozenset(frames)
        if want <= set(self.port_ids):
            return self
        key = (want | frozenset(self.port_ids), self.timestep, self.integrator)
        if key not in self._derived:
            opts = {**self.options, "timestep": self.timestep, "integrator": self.integrator}
            self._derived[key] = build_model(self.robot, ports=sorted(key[0]), **opts)
        return self._derived[key]

    def set_state(self, data, q, qd=None) -> None:
        """Write q (rad) and q̇ (rad/s), in the robot's joint order, into ``data``."""
        data.qpos[self.qpos_adr] = as_vector("q", q, self.n)
        data.qvel[self.dof_adr] = 0.0 if qd is None else as_vector("qd", qd, self.n)

    def q(self, data) -> np.ndarray:
        return np.array(data.qpos[self.qpos_adr])

    def qd(self, data) -> np.ndarray:
        return np.array(data.qvel[self.dof_adr])

    def mass_matrix(self, q, data=None) -> np.ndarray:
        """MuJoCo's joint-space inertia M(q), shape (n, n), kg·m², in the robot's joint order."""
        data = self.make_data() if data is None else data
        self.set_state(data, q)
        mujoco.mj_forward(self.model, data)
        M = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, data, M)
        return M[np.ix_(self.dof_adr, self.dof_adr)]

    def bias_forces(self, q, qd, data=None) -> np.ndarray:
        """MuJoCo's bias forces C(q, q̇)q̇ + g(q), shape (n,), N·m (``qfrc_bias``)."""
        data = self.make_data() if data is None else data
        self.set_state(data, q, qd)
        mujoco.mj_forward(self.model, data)
        return np.array(data.qfrc_bias[self.dof_adr])

    def site_position(self, data, frame: str) -> np.ndarray:
        """World position of a frame's site, m (kinematics of ``data`` must be current)."""
        return np.array(data.site_xpos[self.site_id(frame)])


def build_model(
    robot: Robot,
    *,
    source: str = "auto",
    timestep: float = 1e-3,
    integrator: str = "RK4",
    joint_damping=None,
    armature=None,
    ports=(),
) -> SimModel:
    """Build the MuJoCo model of ``robot``.

    Parameters
    ----------
    robot : Robot
    source : {"auto", "pinocchio", "urdf"}
        ``"auto"``: MuJoCo's URDF import for robots loaded from a URDF (Panda,
        iiwa 14, ``urdf:``), MJCF generated from the Pinocchio model otherwise.
    timestep : float
        Physics step, s.
    integrator : {"Euler", "RK4", "implicit", "implicitfast"}
        MuJoCo's integrator.  RK4 (default) is the most accurate for the
        smooth, contact-free dynamics simulated here.
    joint_damping, armature : array_like, shape (n,), optional
        Only if asked: viscous joint damping (N·m·s/rad) and armature (kg·m²).
    ports : iterable of str
        Frames that get a massless port body for disturbances (module notes);
        `simulate` adds the ones it needs through `SimModel.with_ports`.

    Returns
    -------
    SimModel
    """
    _check_options(timestep, integrator)
    if source not in ("auto", "pinocchio", "urdf"):
        raise SpecError(f"simulation.model_source must be 'auto', 'pinocchio' or 'urdf', got {source!r}")
    n = robot.n
    damping = np.zeros(n) if joint_damping is None else as_vector("joint_damping", joint_damping, n)
    arm = np.zeros(n) if armature is None else as_vector("armature", armature, n)
    if np.any(damping < 0) or np.any(arm < 0):
        raise SpecError("simulation: joint_damping and armature must be non-negative")
    path = _urdf_path(robot) if source in ("auto", "urdf") else None
    if source == "urdf" and path is None:
        raise SpecError(f"robot {robot.name!r} was not loaded from a URDF file; use model_source 'pinocchio'")
    added = 0.0
    try:
        if path is not None:
            spec = _spec_from_urdf(robot, path, timestep, integrator, damping, arm, ports)
            mjm = spec.compile()
            xml = spec.to_xml()
            used = "urdf"
        else:
            xml, added = mjcf_from_robot(robot, timestep=timestep, integrator=integrator,
                                         joint_damping=damping, armature=arm, ports=ports)
            mjm = mujoco.MjModel.from_xml_string(xml)
            used = "pinocchio"
    except ValueError as e:  # MuJoCo's compiler errors
        raise SpecError(f"MuJoCo cannot compile robot {robot.name!r}: {e}") from e
    qpos_adr, dof_adr = [], []
    for name in robot.joint_names:
        jid = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise SpecError(f"MuJoCo model of {robot.name!r} has no joint {name!r}")
        qpos_adr.append(int(mjm.jnt_qposadr[jid]))
        dof_adr.append(int(mjm.jnt_dofadr[jid]))
    if mjm.nv != n:
        raise SpecError(f"MuJoCo model of {robot.name!r} has {mjm.nv} degrees of freedom, the robot {n}")
    sites = {mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_SITE, i): i for i in range(mjm.nsite)}
    port_ids = {}
    for frame in sorted(set(ports)):
        port_ids[frame] = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, PORT_PREFIX + frame)
        if port_ids[frame] < 0:
            raise SpecError(f"MuJoCo model of {robot.name!r} has no port body for frame {frame!r}")
    options = {"source": used, "joint_damping": damping, "armature": arm}
    return SimModel(robot=robot, model=mjm, source=used, xml=xml, qpos_adr=np.array(qpos_adr),
                    dof_adr=np.array(dof_adr), site_ids=sites, inertia_added=added, port_ids=port_ids,
                    options=options)
