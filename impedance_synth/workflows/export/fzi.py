"""``cartesian_compliance_controller`` of the FZI cartesian_controllers (ROS 2): its parameter file.

The controller (Forward Dynamics Compliance Control) turns a Cartesian error into joint position
or velocity commands through a simulated forward-dynamics model.  Its restoring wrench is
``K_c · e`` with ``K_c = diag(stiffness.trans_x … rot_z)`` expressed in the axes of
``compliance_ref_link`` (rotated into ``robot_base_link`` at every cycle), e the position error
(m) and the rotation vector of the orientation error (rad).  It has no damping parameter: how fast
it moves is set by its solver (``solver.error_scale``, ``solver.iterations``) and ``pd_gains``.

What the export maps: the design's six world-axis stiffnesses of one frame, turned into the axes of
``compliance_ref_link`` at the design poses (``K_c = Rᵀ K R``, R the link's orientation in the
world).  What it refuses: a design that is not the six Cartesian coordinates of one link, coupling
(off-diagonal K or D), and axes of ``compliance_ref_link`` that are not aligned with the world's at
a design pose (``Rᵀ K R`` not diagonal) or turn between the design poses.  What it cannot carry and
says so: the damping and the certificate (they assume the torque-level impedance law).
"""

from __future__ import annotations

import numpy as np

from impedance_synth.core.errors import SpecError
from impedance_synth.workflows.export.cartesian import cartesian_gains, link_frames
from impedance_synth.workflows.export.design import ExportDesign

__all__ = ["FORMAT", "ALIGNMENT_TOL", "fzi_document"]

FORMAT = "cartesian_compliance_controller"

#: Largest coupling max|off-diag(Rᵀ K R)| / max diag accepted (and spread of the diagonal over the poses).
ALIGNMENT_TOL = 1e-3

_KEYS = ("trans_x", "trans_y", "trans_z", "rot_x", "rot_y", "rot_z")


def _base_link(robot) -> str:
    """The link the chain starts from: the first link fixed to the world, other than one named ``world``."""
    import pinocchio as pin

    fixed = [f.name for f in robot.model.frames if f.type == pin.FrameType.BODY and f.parentJoint == 0]
    named = [f for f in fixed if f != "world"] or fixed
    if not named:
        raise SpecError(f"format {FORMAT}: the robot has no link fixed to the world to name as robot_base_link")
    return named[0]


def _in_chain(robot, link: str, tip: str) -> bool:
    """True where ``link`` moves with a joint that also moves ``tip`` (a segment of the chain to ``tip``)."""
    model = robot.model
    j_link = model.frames[robot.frame_id(link)].parentJoint
    j_tip = model.frames[robot.frame_id(tip)].parentJoint
    return j_link > 0 and j_link in list(model.supports[j_tip])


def fzi_document(design: ExportDesign, *, compliance_link: str | None = None, base_link: str | None = None,
                 controller_name: str = FORMAT) -> tuple[dict, list[str], list[str]]:
    """The controller's ROS 2 parameters for ``design``.

    Parameters
    ----------
    design : ExportDesign
        A 6-D Cartesian design (see `impedance_synth.workflows.export.cartesian.cartesian_gains`).
    compliance_link : str, optional
        ``compliance_ref_link``: the link whose axes the stiffness is expressed in; default the
        design's frame (the end effector).  Its axes must be aligned with the world's at every
        design pose (up to signs and order).
    base_link : str, optional
        ``robot_base_link``; default the first link fixed to the world.
    controller_name : str
        The controller's name in the file.

    Returns
    -------
    document : dict
        ``{controller_name: {"ros__parameters": {...}}}``.
    comments : list of str
        What each field holds, for the file's header.
    warnings : list of str
        What the controller cannot represent (its damping), also printed by the CLI.

    Raises
    ------
    SpecError
        A design the controller cannot hold (the message says which field and why).
    """
    g = cartesian_gains(design, FORMAT)
    robot = design.robot
    links = link_frames(robot)
    if g.frame not in links:
        raise SpecError(f"format {FORMAT}: end_effector_link must be a link of the robot's URDF; {g.frame!r} is a "
                        "frame the spec adds (robot.frames) or an operational frame of the model; design at one of "
                        f"the links, e.g. {', '.join(links[-3:])}")
    tip = g.frame
    comp = compliance_link or tip
    if comp not in links:
        raise SpecError(f"compliance_link: {comp!r} is not a link of {robot.name}; expected one of {', '.join(links)}")
    if not _in_chain(robot, comp, tip):
        raise SpecError(f"compliance_link: {comp!r} must lie on the kinematic chain to {tip!r} and move with one of "
                        "its joints (the controller's compliance_ref_link is one of the chain's segments)")
    base = base_link or _base_link(robot)
    if base not in links:
        raise SpecError(f"base_link: {base!r} is not a link of {robot.name}; expected one of {', '.join(links)}")
    if not design.poses:
        raise SpecError(f"format {FORMAT}: the design has no pose, so the axes of {comp} are unknown")

    Kw_t, Kw_r = np.diag(g.k[:3]), np.diag(g.k[3:])
    per_pose = []
    for p in design.poses:
        R = np.array(robot.frame_placement(np.asarray(p["q"], dtype=float), comp).rotation)
        kc = []
        for Kw in (Kw_t, Kw_r):
            Kc = R.T @ Kw @ R
            scale = float(np.max(np.abs(np.diag(Kw))))
            coupling = float(np.max(np.abs(Kc - np.diag(np.diag(Kc))))) / scale
            if coupling > ALIGNMENT_TOL:
                raise SpecError(
                    f"format {FORMAT}: the controller's stiffness is diagonal in the axes of compliance_ref_link "
                    f"{comp!r}, which at pose {p['label']} are not aligned with the world axes of the design "
                    f"(RᵀKR couples them by {coupling:.3g} of the largest stiffness, more than {ALIGNMENT_TOL:g}); "
                    "pass a compliance link whose axes are aligned with the world's at the design poses "
                    "(--compliance-link), or design at a pose where the frame's axes are")
            kc.append(np.diag(Kc))
        per_pose.append(np.concatenate(kc))
    kc = per_pose[0]
    spread = max(float(np.max(np.abs(k - kc) / np.max(np.abs(kc)))) for k in per_pose)
    if spread > ALIGNMENT_TOL:
        raise SpecError(f"format {FORMAT}: the axes of compliance_ref_link {comp!r} turn between the design poses, so "
                        f"one diagonal stiffness in them cannot equal the design's world-axis stiffness at all of them "
                        f"(they differ by {spread:.3g} of the largest); pass a link that keeps its axes "
                        "(--compliance-link) or export the design as neutral")

    # which world axis each of the link's axes is, at the first pose (for the comments)
    R0 = np.array(robot.frame_placement(np.asarray(design.poses[0]["q"], dtype=float), comp).rotation)
    mapping = []
    for i, key in enumerate(_KEYS):
        col = R0[:, i % 3]
        w = int(np.argmax(np.abs(col)))
        sign = "-" if col[w] < 0 else ""
        world = ("x", "y", "z")[w] if i < 3 else ("rx", "ry", "rz")[w]
        unit = "N/m" if i < 3 else "N·m/rad"
        mapping.append(f"stiffness.{key} = {kc[i]:.6g} {unit}: {comp} axis {'xyz'[i % 3]} = world {sign}{world[-1]}, "
                       f"the design's {g.frame}.{world}")
    params = {
        "end_effector_link": tip,
        "robot_base_link": base,
        "compliance_ref_link": comp,
        "ft_sensor_ref_link": tip,
        "joints": list(robot.joint_names),
        "command_interfaces": ["position"],
        "stiffness": {k: float(v) for k, v in zip(_KEYS, kc)},
    }
    cert = design.certificate
    damping = ", ".join(f"{a}: {v:.6g}" for a, v in zip(("x", "y", "z", "rx", "ry", "rz"), g.d))
    warnings = [
        f"{FORMAT} has no damping parameter: its motion is set by its forward-dynamics solver "
        f"(solver.error_scale, solver.iterations, pd_gains) on a position or velocity interface, so the design's "
        f"damping ({damping}; N·s/m, N·m·s/rad) is not written"
        + (f" and its certificate (γ = {cert['gamma']:.6g}) does not carry over: it holds for the torque-level law "
           "F = −K Δz − B ż; only the stiffness (the static compliance) does"
           if isinstance(cert.get("gamma"), (int, float)) else "; only the stiffness (the static compliance) carries over"),
    ]
    comments = [
        f"stiffness w.r.t. compliance_ref_link {comp} (its axes at the design pose(s); world-axis design at {g.frame}):",
        *[f"  {m}" for m in mapping],
        f"end_effector_link {tip}: the frame of the design; robot_base_link {base}: the first link fixed to the world",
        f"ft_sensor_ref_link {tip}: set it to the link of your force-torque sensor (the controller reads the sensor's "
        "wrench in it)",
        f"joints: the {robot.n} joints of {robot.name}, in the model's order; command_interfaces: position (or velocity)",
        "not written (not given by the design): solver.error_scale, solver.iterations, pd_gains — the controller's "
        "defaults apply; tune them for its speed of response",
    ]
    return {controller_name: {"ros__parameters": params}}, comments, warnings
