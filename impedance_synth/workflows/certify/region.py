"""Regions of the workspace to certify, and the poses drawn from them.

The region language (see `impedance_synth.workflows.certify` for the full syntax):
``limits``; ``box:q1=lo..hi,q2=v,q3=limits`` over joints; ``ee:x=lo..hi,…,frame=NAME``
over positions of a frame, ``ee:x=…,rz=-0.3..0.3,frame=NAME`` over its position and
orientation (rx, ry, rz: rotations about the world axes from its orientation at the
reference pose, rad); or a YAML file holding the same as a mapping.
`parse_region` reads it into a `Region`, `sample_region` draws points from it (joint
vectors, or positions that the certification reaches by inverse kinematics).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from impedance_synth.core.errors import SpecError
from impedance_synth.core.jsonio import load_yaml, read_text

__all__ = ["Region", "parse_region", "sample_region", "reach"]


@dataclass(frozen=True)
class Region:
    """A box of joint space (``kind="joints"``) or of end-effector positions (``kind="ee"``).

    Attributes
    ----------
    kind : {"joints", "ee"}
    lo, hi : ndarray
        Bounds per coordinate: (n,) joints, rad; or (3,) world x, y, z of ``frame``, m; or,
        when the region boxes the frame's orientation too, (6,): x, y, z (m) and rx, ry, rz,
        the rotation vector log(R R_refᵀ) in world axes (rad), R_ref the frame's
        orientation at the reference pose (the convention of
        `impedance_synth.opspace.maps.FrameOrientation` with ``reference: {pose: q_ref}``).
        ``lo == hi`` holds a coordinate fixed.
    labels : list of str
        ``q1 … qn``, ``x, y, z`` or ``x, y, z, rx, ry, rz``.
    frame : str or None
        The frame whose position (and orientation) is boxed (kind "ee").
    text : str
        The region as written.
    rotation_ref : ndarray, shape (3, 3), or None
        R_ref of a region with orientation coordinates.
    """

    kind: str
    lo: np.ndarray
    hi: np.ndarray
    labels: list[str]
    frame: str | None = None
    text: str = ""
    rotation_ref: np.ndarray | None = None

    def target(self, point) -> tuple[np.ndarray, np.ndarray | None]:
        """(world position, m; world orientation or None) of a point of an ``ee`` region."""
        point = np.asarray(point, dtype=float)
        if self.rotation_ref is None:
            return point[:3], None
        import pinocchio as pin

        return point[:3], np.array(pin.exp3(point[3:6])) @ self.rotation_ref

    @property
    def varying(self) -> list[int]:
        """Indices of the coordinates that vary (hi > lo)."""
        return [i for i in range(len(self.lo)) if self.hi[i] > self.lo[i]]

    def to_dict(self) -> dict:
        d = {"kind": self.kind, "text": self.text, "frame": self.frame, "labels": list(self.labels),
             "lo": self.lo.tolist(), "hi": self.hi.tolist()}
        if self.rotation_ref is not None:
            d["rotation_ref"] = self.rotation_ref.tolist()
        return d


def _value(text: str, where: str) -> float:
    from impedance_synth.core.expr import ExpressionError, evaluate

    try:
        return float(evaluate(text.strip() if isinstance(text, str) else text))
    except (ExpressionError, TypeError, ValueError) as e:
        raise SpecError(f"region: {where}: {text!r} is not a number or expression ({e})") from None


def _interval(spec, where: str, full: tuple[float, float]) -> tuple[float, float]:
    """``lo..hi``, ``[lo, hi]``, a single value, or ``limits``."""
    if isinstance(spec, str) and spec.strip() == "limits":
        return full
    if isinstance(spec, str) and ".." in spec:
        a, _, b = spec.partition("..")
        lo, hi = _value(a, where), _value(b, where)
    elif isinstance(spec, (list, tuple)):
        if len(spec) != 2:
            raise SpecError(f"region: {where}: expected [lo, hi], got {list(spec)!r}")
        lo, hi = _value(spec[0], where), _value(spec[1], where)
    else:
        lo = hi = _value(spec, where)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise SpecError(f"region: {where}: bounds must be finite, got {lo}..{hi}")
    if lo > hi:
        raise SpecError(f"region: {where}: lower bound {lo:g} above upper bound {hi:g}")
    return lo, hi


def _joint_of(robot, name: str) -> int:
    from impedance_synth.core.errors import UnknownFrameError

    m = re.fullmatch(r"q(\d+)", name.strip())
    try:
        return robot.joint_index(int(m.group(1)) if m else name.strip())
    except UnknownFrameError as e:
        raise SpecError(f"region: {e}") from None


def _items(text: str) -> list[tuple[str, str]]:
    out = []
    for part in text.split(","):
        if not part.strip():
            continue
        name, eq, val = part.partition("=")
        if not eq or not name.strip() or not val.strip():
            raise SpecError(f"region: {part.strip()!r} must read NAME=lo..hi, NAME=value or NAME=limits")
        out.append((name.strip(), val.strip()))
    return out


def _joint_region(robot, q_ref: np.ndarray, entries: dict, text: str) -> Region:
    n = robot.n
    lim_lo, lim_hi = robot.lower_limits, robot.upper_limits
    lo, hi = q_ref.astype(float).copy(), q_ref.astype(float).copy()
    labels = [f"q{i + 1}" for i in range(n)]
    for name, spec in entries.items():
        j = _joint_of(robot, str(name))
        where = f"{name} (joint {j + 1}, {robot.joint_names[j]})"
        full = (float(lim_lo[j]), float(lim_hi[j]))
        if spec == "limits" and not (math.isfinite(full[0]) and math.isfinite(full[1])):
            raise SpecError(f"region: {where} has no finite joint limits; give its range as lo..hi")
        a, b = _interval(spec, where, full)
        tol = 1e-12 * max(1.0, abs(a), abs(b))
        if a < lim_lo[j] - tol or b > lim_hi[j] + tol:
            raise SpecError(f"region: {where} = {a:g}..{b:g} leaves the joint limits "
                            f"[{lim_lo[j]:g}, {lim_hi[j]:g}]")
        lo[j], hi[j] = max(a, lim_lo[j]), min(b, lim_hi[j])
    return Region("joints", lo, hi, labels, None, text)


def _ee_region(robot, q_ref, entries: dict, default_frame: str | None, text: str) -> Region:
    frame = entries.pop("frame", None) or default_frame
    if frame is None:
        raise SpecError("region: ee needs frame=NAME (the operation space has no frame_position component)")
    try:
        p_ref = robot.frame_position(q_ref, str(frame))
    except KeyError as e:
        raise SpecError(f"region: {e}") from None
    names = ["x", "y", "z", "rx", "ry", "rz"]
    bad = [k for k in entries if k not in names]
    if bad:
        raise SpecError(f"region: ee coordinates are x, y, z (m), rx, ry, rz (rad) and frame, got {bad[0]!r}")
    oriented = any(k in entries for k in ("rx", "ry", "rz"))
    dim = 6 if oriented else 3
    lo, hi = np.zeros(dim), np.zeros(dim)
    lo[:3], hi[:3] = p_ref, p_ref
    for name, spec in entries.items():
        i = names.index(name)
        lo[i], hi[i] = _interval(spec, f"ee {name}", (lo[i], hi[i]))
    R_ref = None
    if oriented:
        from impedance_synth.opspace.maps import MAX_ROTATION

        far = float(np.linalg.norm(np.maximum(np.abs(lo[3:]), np.abs(hi[3:]))))
        if far > MAX_ROTATION:
            raise SpecError(f"region: ee rotations reach {far:.4g} rad from the reference pose's orientation, beyond "
                            f"{MAX_ROTATION:.4g} rad (the log map is discontinuous at π)")
        R_ref = np.array(robot.frame_placement(q_ref, str(frame)).rotation)
    return Region("ee", lo, hi, names[:dim], str(frame), text, R_ref)


def parse_region(region: str | Path | dict | None, robot, q_ref, *, default_frame: str | None = None) -> Region:
    """Read a region (syntax: `impedance_synth.workflows.certify`).

    Parameters
    ----------
    region : str, Path, dict or None
        ``limits`` (also None), ``box:…``, ``ee:…``, a YAML file, or its mapping.
    robot : Robot
    q_ref : array_like, shape (n,)
        The pose at which unlisted coordinates are held (the design's first pose).
    default_frame : str, optional
        Frame of ``ee`` regions that do not name one.

    Raises
    ------
    SpecError
        Naming the joint, axis or entry that is wrong.
    """
    q_ref = np.asarray(q_ref, dtype=float)
    if region is None:
        region = "limits"
    if isinstance(region, (str, Path)) and not str(region).startswith(("box:", "ee:")) \
            and str(region).strip() != "limits":
        path = Path(region)
        if path.suffix not in (".yaml", ".yml") or not path.is_file():
            raise SpecError(f"region: expected 'limits', 'box:q1=lo..hi,…', 'ee:x=lo..hi,…' or a YAML file, "
                            f"got {str(region)!r}")
        try:
            region = load_yaml(read_text(path, "region file"), path.name)
        except SpecError as e:
            raise SpecError(f"region: {e}") from None
        if not isinstance(region, dict):
            raise SpecError(f"region: {path.name} must hold a mapping with one of limits, box, ee")
    if isinstance(region, dict):
        if len(region) != 1 or next(iter(region)) not in ("limits", "box", "ee"):
            raise SpecError(f"region: expected one of the keys limits, box, ee; got {sorted(region)!r}")
        (kind, body), = region.items()
        text = f"{kind}: {body!r}"
        if kind == "limits":
            return _joint_region(robot, q_ref, {f"q{i + 1}": "limits" for i in range(robot.n)}, text)
        if not isinstance(body, dict) or not body:
            raise SpecError(f"region: {kind} must map coordinates to ranges, got {body!r}")
        if kind == "box":
            return _joint_region(robot, q_ref, dict(body), text)
        return _ee_region(robot, q_ref, dict(body), default_frame, text)
    text = str(region).strip()
    if text == "limits":
        return _joint_region(robot, q_ref, {f"q{i + 1}": "limits" for i in range(robot.n)}, text)
    kind, _, body = text.partition(":")
    entries: dict[str, str] = {}
    for name, val in _items(body):
        if name in entries:
            raise SpecError(f"region: {name} is given twice")
        entries[name] = val
    if not entries:
        raise SpecError(f"region: {kind}: needs at least one entry, e.g. {kind}:"
                        + ("q1=-0.5..0.5" if kind == "box" else "x=0.4..0.6"))
    if kind == "box":
        return _joint_region(robot, q_ref, entries, text)
    return _ee_region(robot, q_ref, entries, default_frame, text)


def sample_region(region: Region, n: int, *, seed: int = 0, grid: bool = False) -> np.ndarray:
    """Points of ``region``: joint vectors (n_joints columns) or positions (3 columns).

    Random points are uniform in the box, drawn with ``numpy.random.default_rng(seed)``
    row by row (the first N of a larger sample are the N of a smaller one).  A grid has
    ⌈n^(1/d)⌉ evenly spaced values, ends included, along each of the d varying
    coordinates (so it may hold more than n points).
    """
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise SpecError(f"n: the number of poses must be a positive integer, got {n!r}")
    var = region.varying
    dim = len(region.lo)
    if not var:
        return region.lo[None, :].copy()
    if grid:
        per = int(math.ceil(n ** (1.0 / len(var)) - 1e-9))
        axes = [np.linspace(region.lo[i], region.hi[i], per) for i in var]
        mesh = np.meshgrid(*axes, indexing="ij")
        pts = np.tile(region.lo, (per ** len(var), 1))
        for i, m in zip(var, mesh):
            pts[:, i] = m.ravel()
        return pts
    rng = np.random.default_rng(seed)
    u = rng.random((int(n), dim))
    return region.lo + u * (region.hi - region.lo)


def reach(robot, region: Region, point, q_ref, *, seed: int = 0) -> tuple[np.ndarray, float, float, bool]:
    """The joint vector that puts the frame of an ``ee`` region at one of its points.

    Inverse kinematics (`impedance_synth.robots.ik.solve_ik`) from ``q_ref``, to the
    position, and with orientation coordinates to the pose (`Region.target`).

    Returns
    -------
    q : ndarray, shape (n,)
        rad.
    position_error : float
        m.
    rotation_error : float
        rad (0 for a region of positions).
    converged : bool
    """
    from impedance_synth.robots.ik import pose_error, solve_ik

    position, rotation = region.target(point)
    q, _, converged = solve_ik(robot, region.frame, position, q_ref, rotation=rotation, seed=seed)
    e_p, e_r = pose_error(robot, region.frame, q, position, rotation)
    return q, e_p, e_r, converged
