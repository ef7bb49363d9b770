"""What a ``method: modal`` spec fixes: the inertia, the Jacobian (and J̇, K_G) at the pose, and
the matrix elements a study varies (Saldarriaga et al.)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from impedance_synth.core.errors import DimensionError, SpecError, UnknownFrameError
from impedance_synth.core.validate import check_spd
from impedance_synth.design.mapping import geometric_stiffness, jacobian_derivatives
from impedance_synth.methods.modal.schema import ModalSpec, StudySpec

__all__ = ["AXIS_NAMES", "ModalSystem", "build_system", "element_index", "study_elements"]

#: Cartesian axis names of the rows of a 6×n Jacobian, numbered 1..6.
AXIS_NAMES = ("x", "y", "z", "rx", "ry", "rz")


class ModalSystem(NamedTuple):
    """The matrices of a spec at its pose.

    Attributes
    ----------
    robot : Robot or None
    M : ndarray, shape (n, n)
        Joint inertia, kg·m².
    J : ndarray, shape (m, n)
        Jacobian of the impedance frame (rows x, y, z, rx, ry, rz for m = 6).
    Jdot : ndarray, shape (m, n), or None
        J̇(q, q̇), for K_B = JᵀC_C J̇ (eq. 18).
    K_G : ndarray, shape (n, n), or None
        Geometric stiffness of the wrench (eq. 17).
    """

    robot: Any
    M: np.ndarray
    J: np.ndarray
    Jdot: np.ndarray | None
    K_G: np.ndarray | None


def element_index(e, m: int, where: str) -> tuple[int, int]:
    """0-based (row, col) of a matrix element given as [row, col] from 1, or by axis names (m = 6)."""
    if not isinstance(e, list) or len(e) != 2:
        raise SpecError(f"{where}: expected [row, col], got {e!r}")
    out = []
    for x in e:
        if isinstance(x, bool):
            raise SpecError(f"{where}: {x!r} is not a row or column")
        if isinstance(x, int):
            if not 1 <= x <= m:
                raise SpecError(f"{where}: index {x} out of range, expected 1..{m}")
            out.append(x - 1)
        elif isinstance(x, str):
            if m != 6:
                raise SpecError(f"{where}: axis names need a 6-row J (x, y, z, rx, ry, rz); J has {m} rows")
            if x not in AXIS_NAMES:
                raise SpecError(f"{where}: unknown axis {x!r}; expected one of {', '.join(AXIS_NAMES)}")
            out.append(AXIS_NAMES.index(x))
        else:
            raise SpecError(f"{where}: expected a number from 1 or an axis name, got {x!r}")
    return out[0], out[1]


def study_elements(study: StudySpec, m: int) -> list[tuple[int, int]]:
    """The element(s) a study varies, 0-based (row, col); one element or a list of them."""
    el = study.element
    if all(not isinstance(x, list) for x in el):
        return [element_index(el, m, "study.element")]
    return [element_index(e, m, f"study.element[{k}]") for k, e in enumerate(el, start=1)]


def build_system(spec: ModalSpec, base_dir: Path | None = None) -> ModalSystem:
    """M, J, J̇ (or None) and K_G (or None) of a spec: from the robot at q, or the explicit matrices.

    Returns
    -------
    ModalSystem
        ``(robot, M, J, Jdot, K_G)``; J̇ and K_G are None with ``mapping: classical``.

    Raises
    ------
    SpecError
        A field is wrong (the message names it): sizes, a non-SPD M, an unknown frame.
    """
    from impedance_synth.methods.build import build_robot

    robot = None
    Jdot = None
    K_G = None
    if spec.robot is not None:
        robot = build_robot(spec.robot, base_dir)
        n = robot.n
        q = np.asarray(spec.q, dtype=float)
        if q.size != n:
            raise SpecError(f"q: expected {n} joint values for {robot.name}, got {q.size}")
        try:
            J = robot.frame_jacobian(q, spec.frame)
        except UnknownFrameError as e:
            raise SpecError(f"frame: {e}") from None
        M = robot.mass_matrix(q)
        if spec.qd is not None:
            qd = np.asarray(spec.qd, dtype=float)
            if qd.size != n:
                raise SpecError(f"qd: expected {n} joint velocities, got {qd.size}")
            Jdot = robot.frame_jacobian_dot(q, qd, spec.frame)
        if spec.wrench is not None:
            f = np.asarray(spec.wrench, dtype=float)
            if f.size != J.shape[0]:
                raise SpecError(f"wrench: expected {J.shape[0]} numbers (force N, torque N·m), got {f.size}")
            K_G = geometric_stiffness(jacobian_derivatives(robot, q, spec.frame), f)
    else:
        try:
            M = check_spd("M", np.asarray(spec.M, dtype=float))
        except (DimensionError, ValueError) as e:
            raise SpecError(f"M: {e}") from None
        n = M.shape[0]
        J = np.asarray(spec.J, dtype=float)
        if J.ndim != 2 or J.shape[1] != n:
            raise SpecError(f"J: expected m×{n} (one column per joint of M), got shape {J.shape}")
        if spec.J_dot is not None:
            Jdot = np.asarray(spec.J_dot, dtype=float)
            if Jdot.shape != J.shape:
                raise SpecError(f"J_dot: expected the shape of J {J.shape}, got {Jdot.shape}")
        if spec.K_G is not None:
            K_G = np.asarray(spec.K_G, dtype=float)
            if K_G.shape != (n, n):
                raise SpecError(f"K_G: expected {n}×{n}, got {K_G.shape}")
    if spec.mapping == "classical":
        Jdot, K_G = None, None
    return ModalSystem(robot, M, J, Jdot, K_G)
