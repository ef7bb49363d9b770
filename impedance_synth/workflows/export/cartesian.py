"""What a 6-D Cartesian impedance controller needs from a design, and the refusals when it is not there.

A Cartesian controller holds one stiffness (and, where it has one, one damping) per axis of one
frame: translations along x, y, z and rotations about them.  A design fits when its coordinates
are exactly those six of one frame — ``frame_position`` (x, y, z) and ``frame_orientation`` of the
same frame in ``method: hinf`` or a task-space ``method: damping``, or the Cartesian K_C, C_C of
``method: modal`` — with diagonal K and D.  Every coordinate is in world-aligned axes (the
positions of `impedance_synth.opspace.maps.FramePosition`, the rotation vector of
`impedance_synth.opspace.maps.FrameOrientation`, the ``LOCAL_WORLD_ALIGNED`` Jacobian of
``method: modal``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impedance_synth.core.errors import SpecError
from impedance_synth.workflows.export.design import CARTESIAN_AXES, ExportDesign

__all__ = ["CartesianGains", "cartesian_gains", "task_inertia", "link_frames"]


@dataclass
class CartesianGains:
    """The six diagonal gains of a Cartesian design at one frame, world-aligned axes.

    Attributes
    ----------
    frame : str
    k : ndarray, shape (6,)
        Stiffness along/about x, y, z, rx, ry, rz: N/m (3) then N·m/rad (3).
    d : ndarray, shape (6,)
        Damping, N·s/m (3) then N·m·s/rad (3).
    """

    frame: str
    k: np.ndarray
    d: np.ndarray


def cartesian_gains(design: ExportDesign, fmt: str) -> CartesianGains:
    """The six Cartesian gains of ``design``, or `SpecError` saying why ``fmt`` cannot hold it.

    Parameters
    ----------
    design : ExportDesign
    fmt : str
        The format's name, for the messages.

    Raises
    ------
    SpecError
        The design has no robot; or coordinates that are not the six Cartesian ones of one frame
        (joints, an elbow height, a partial set of axes, two frames); or off-diagonal stiffness or
        damping (a diagonal controller cannot hold coupling).
    """
    where = f"format {fmt}"
    if design.robot is None:
        raise SpecError(f"{where}: the design gives explicit matrices, no robot, so there is no frame or joint to "
                        "name in a controller's file; export it as neutral")
    foreign = [c.label for c in design.coordinates if c.type not in ("frame_position", "frame_orientation", "cartesian")]
    if foreign:
        raise SpecError(f"{where}: a Cartesian controller acts on the position and orientation of one frame; "
                        f"coordinate(s) {', '.join(foreign)} ({_types(design, foreign)}) cannot be loaded into it "
                        "(export the design as neutral, or design in a 6-D Cartesian operation space: "
                        "frame_position x, y, z and frame_orientation of one frame)")
    frames = sorted({c.frame for c in design.coordinates})
    if len(frames) != 1:
        raise SpecError(f"{where}: a Cartesian controller has one end-effector frame; the design acts on "
                        f"{', '.join(frames)}")
    frame = frames[0]
    axes = [c.axis for c in design.coordinates]
    missing = [a for a in CARTESIAN_AXES if a not in axes]
    if missing:
        raise SpecError(f"{where}: the controller sets a stiffness on all six axes of {frame}; the design gives none "
                        f"for {', '.join(missing)} (expected the coordinates {frame}.x … {frame}.rz: frame_position "
                        "with axes x, y, z and frame_orientation of the same frame)")
    order = [axes.index(a) for a in CARTESIAN_AXES]
    K = design.K[np.ix_(order, order)]
    D = design.D[np.ix_(order, order)]
    for name, X in (("stiffness", K), ("damping", D)):
        off = X - np.diag(np.diag(X))
        scale = float(np.max(np.abs(np.diag(X)))) or 1.0
        if float(np.max(np.abs(off))) > 1e-9 * scale:
            i, j = np.unravel_index(int(np.argmax(np.abs(off))), off.shape)
            raise SpecError(f"{where}: the controller holds one {name} per axis (a diagonal matrix); the design's "
                            f"{name} couples {frame}.{CARTESIAN_AXES[i]} and {frame}.{CARTESIAN_AXES[j]} "
                            f"(entry {off[i, j]:.6g}, against the largest diagonal entry {scale:.6g})")
    k, d = np.diag(K).copy(), np.diag(D).copy()
    _check_orientation_reference(design, frame, k[3:], where)
    return CartesianGains(frame, k, d)


#: Largest coupling of the rotational stiffness, AᵀKA against diagonal, accepted (see below).
REFERENCE_TOL = 1e-3


def _check_orientation_reference(design: ExportDesign, frame: str, k_rot: np.ndarray, where: str) -> None:
    """Refuse orientation coordinates e = log(R R_refᵀ) whose reference is far from a design pose.

    A controller's rotational spring acts on the small rotation about its target orientation (the
    design pose's), in world axes; the design's acts on e, with δe = A δφ, A = Jlog3(E) Eᵀ, E =
    R(q*) R_refᵀ.  Its stiffness on δφ is AᵀKA, which is K only where R_ref = R(q*).
    """
    import pinocchio as pin

    from impedance_synth.opspace.maps import reference_rotation

    comps = [c for c in design.components if c.get("type") == "frame_orientation" and c.get("frame") == frame]
    if not comps:
        return
    R_ref = reference_rotation(design.robot, frame, comps[0].get("reference"))
    scale = float(np.max(np.abs(k_rot))) or 1.0
    for p in design.poses:
        E = np.array(design.robot.frame_placement(np.asarray(p["q"], dtype=float), frame).rotation) @ R_ref.T
        A = np.array(pin.Jlog3(E)) @ E.T
        Kw = A.T @ np.diag(k_rot) @ A
        coupling = float(np.max(np.abs(Kw - np.diag(k_rot)))) / scale
        if coupling > REFERENCE_TOL:
            theta = float(np.linalg.norm(pin.log3(E)))
            raise SpecError(f"{where}: the orientation coordinates of {frame} are measured from a reference "
                            f"{theta:.3g} rad away from the frame's orientation at pose {p['label']}, so about that "
                            f"pose their stiffness is AᵀKA, not diagonal (off by {coupling:.3g} of the largest), "
                            "while the controller's rotational spring acts about its target orientation; design with "
                            "reference: {pose: <the design pose>}")


def _types(design: ExportDesign, labels: list[str]) -> str:
    kinds = {c.type for c in design.coordinates if c.label in labels}
    return ", ".join(sorted("joint coordinates" if k == "joints" else "an elbow or frame height"
                            if k == "frame_height" else k for k in kinds))


def task_inertia(robot, q, frame: str) -> np.ndarray:
    """Λ(q) = (J M⁻¹ Jᵀ)⁻¹, the Cartesian inertia of ``frame`` (Khatib), shape (6, 6), world-aligned axes.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (n,)
        Pose, rad.
    frame : str

    Returns
    -------
    ndarray, shape (6, 6)
        kg (translational block), kg·m² (rotational block).

    Raises
    ------
    SpecError
        Where J M⁻¹ Jᵀ is singular (fewer than six joints, or a singular pose).
    """
    q = np.asarray(q, dtype=float)
    J = robot.frame_jacobian(q, frame)
    M = robot.mass_matrix(q)
    A = J @ np.linalg.solve(M, J.T)
    if np.linalg.cond(A) > 1e12:
        raise SpecError(f"the Cartesian inertia of {frame} at q = {np.round(q, 6).tolist()} is singular "
                        f"(J M⁻¹ Jᵀ of rank {np.linalg.matrix_rank(A)} < 6)")
    return np.linalg.inv(A)


def link_frames(robot) -> list[str]:
    """Names of the robot's links (Pinocchio BODY frames): what a URDF-based controller can name."""
    import pinocchio as pin

    return [f.name for f in robot.model.frames if f.type == pin.FrameType.BODY]
