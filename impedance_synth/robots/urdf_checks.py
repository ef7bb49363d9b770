"""A URDF's physics checked before Pinocchio reads it, and Pinocchio's model checked against it.

Pinocchio's URDF parser (urdfdom) accepts physically impossible models and recovers from
some errors by dropping data: a ``<mass value="nan"/>`` prints "Could not parse inertial
element" on stderr and the link loses its whole inertial (M₁₁ of a 2-link fell from 0.945 to
0.770 without an error); a negative mass loads and makes Λ singular later.  `check_urdf`
reads the XML itself (``xml.etree``) and refuses, naming the link or joint and the field:

* every number not a finite decimal (``nan``, ``inf``, ``abc``, ``1e999``);
* a link's ``<inertial>``: mass outside [0, `LINK_MASS_MAX`]; a rotational inertia that is
  not positive semidefinite, larger than the mass at 100 m would give (a radius of gyration
  beyond the longest link of `LENGTH_RANGE`), or whose principal moments break the triangle
  inequality I1 + I2 ≥ I3 (any body's moments satisfy it, as I1 + I2 − I3 = 2∫z² dm ≥ 0),
  both to `INERTIA_RTOL` relative to the largest moment; a zero mass with a non-zero
  inertia (a massless frame, such as a TCP, has neither);
* a joint's ``<origin>`` and ``<axis>`` not finite, a zero axis, a ``<limit>`` with
  lower > upper.

Principal moments of zero are accepted: shipped arms model tool frames as massless links
(the Panda's ``panda_link8``) and sensor frames as point masses (the SO-101's
``gripper_frame_link``, 1e-9 kg), and Pinocchio and MuJoCo (`impedance_synth.sim.model`
floors them) handle both.  After Pinocchio has read the file, `check_model_masses` compares
the model's total mass with the XML's: anything the parser dropped shows there.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from impedance_synth.core.errors import SpecError
from impedance_synth.core.jsonio import read_text
from impedance_synth.core.ranges import INERTIA_RTOL, LENGTH_RANGE, LINK_MASS_MAX

__all__ = ["check_urdf", "check_model_masses", "MASS_RTOL"]

#: A decimal number as URDF writes it (urdfdom's parser takes no more: no ``nan``, ``inf``, ``1_0``).
_DECIMAL = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")
#: Relative difference allowed between the total mass of the Pinocchio model and the XML's: the
#: parser adds the same numbers (merging fixed links into their parent), so only round-off.
MASS_RTOL = 1e-9
_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


class _Where:
    """What a message names: the file and an element."""

    def __init__(self, file: str, element: str):
        self.file, self.element = file, element

    def error(self, field: str, message: str) -> SpecError:
        return SpecError(f"robot.urdf: {self.file}: {self.element}: {field}: {message}")


def _numbers(where: _Where, field: str, text: str | None, count: int, default: str | None = None) -> np.ndarray:
    """``count`` finite decimals separated by blanks (``text``, or ``default`` when it is absent)."""
    if text is None:
        if default is None:
            raise where.error(field, "missing")
        text = default
    parts = text.split()
    if len(parts) != count:
        raise where.error(field, f"expected {count} number{'s' if count > 1 else ''}, got {text!r}")
    out = []
    for part in parts:
        value = float(part) if _DECIMAL.fullmatch(part) else math.nan
        if not math.isfinite(value):
            raise where.error(field, f"{part!r} is not a finite number")
        out.append(value)
    return np.array(out)


def _origin(where: _Where, parent: ET.Element, what: str) -> None:
    origin = parent.find("origin")
    if origin is not None:
        _numbers(where, f"{what}origin.xyz", origin.get("xyz"), 3, "0 0 0")
        _numbers(where, f"{what}origin.rpy", origin.get("rpy"), 3, "0 0 0")


def _inertial(where: _Where, inertial: ET.Element) -> float:
    """Check one ``<inertial>``; return its mass, kg."""
    _origin(where, inertial, "inertial.")
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise where.error("inertial.mass", "missing")
    mass = float(_numbers(where, "inertial.mass", mass_el.get("value"), 1)[0])
    if not 0.0 <= mass <= LINK_MASS_MAX:
        raise where.error("inertial.mass", f"{mass:g} kg is outside [0, {LINK_MASS_MAX:g}] kg (a mass is not negative; "
                                           f"a link of more than 100 t is a unit slip)")
    el = inertial.find("inertia")
    if el is None:
        raise where.error("inertial.inertia", "missing")
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    ixx, ixy, ixz, iyy, iyz, izz = (float(_numbers(where, f"inertial.inertia.{n}", el.get(n), 1)[0]) for n in names)
    I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    lam = np.linalg.eigvalsh(I)
    scale = float(np.max(np.abs(lam)))
    if mass == 0.0:
        if scale > 0.0:
            raise where.error("inertial.inertia", f"a link of mass 0 has rotational inertia {lam.tolist()} kg·m² "
                                                  f"(principal moments); a massless link has none")
        return mass
    tol = INERTIA_RTOL * scale
    if lam[-1] > mass * LENGTH_RANGE[1] ** 2:
        raise where.error("inertial.inertia", f"principal moment {lam[-1]:g} kg·m² for {mass:g} kg: a radius of "
                                              f"gyration above {LENGTH_RANGE[1]:g} m (a unit slip)")
    if lam[0] < -tol:
        raise where.error("inertial.inertia", f"not positive semidefinite: principal moments {lam.tolist()} kg·m²")
    if lam[0] + lam[1] < lam[2] - tol:
        raise where.error("inertial.inertia", f"principal moments {lam.tolist()} kg·m² break the triangle inequality "
                                              f"I1 + I2 ≥ I3 (no body has them: I1 + I2 − I3 = 2∫z² dm)")
    return mass


def _joint(where: _Where, joint: ET.Element) -> None:
    kind = joint.get("type")
    if kind not in _JOINT_TYPES:
        raise where.error("type", f"{kind!r} is not a URDF joint type ({', '.join(_JOINT_TYPES)})")
    _origin(where, joint, "")
    if kind in ("revolute", "continuous", "prismatic", "planar"):
        axis = joint.find("axis")
        a = _numbers(where, "axis.xyz", None if axis is None else axis.get("xyz"), 3, "1 0 0")
        if not np.linalg.norm(a) > 0:
            raise where.error("axis.xyz", "a joint axis of zero length")
    limit = joint.find("limit")
    if limit is not None:
        lower, upper = (float(_numbers(where, f"limit.{f}", limit.get(f), 1, "0")[0]) for f in ("lower", "upper"))
        if kind in ("revolute", "prismatic") and lower > upper:
            raise where.error("limit", f"lower {lower:g} is above upper {upper:g}")
        for f in ("effort", "velocity"):
            if limit.get(f) is not None:
                v = float(_numbers(where, f"limit.{f}", limit.get(f), 1)[0])
                if v < 0:
                    raise where.error(f"limit.{f}", f"{v:g} is negative")
    dynamics = joint.find("dynamics")
    if dynamics is not None:
        for f in ("damping", "friction"):
            if dynamics.get(f) is not None:
                v = float(_numbers(where, f"dynamics.{f}", dynamics.get(f), 1)[0])
                if v < 0:
                    raise where.error(f"dynamics.{f}", f"{v:g} is negative")


def check_urdf(path: str | Path) -> float:
    """Check the physics of a URDF file (see the module notes); return its total mass, kg.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    float
        The sum of the links' masses, kg (for `check_model_masses`).

    Raises
    ------
    SpecError
        The file is not UTF-8 XML with a ``<robot>`` root, or a link or joint breaks a rule:
        the message names the file, the element (``link 'link1'``, ``joint 'joint2'``) and the
        field (``inertial.mass``, ``limit``).
    """
    path = Path(path)
    text = read_text(path, "URDF")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        line, column = e.position
        raise SpecError(f"robot.urdf: {path.name}: not valid XML: line {line}, column {column + 1}") from None
    if root.tag != "robot":
        raise SpecError(f"robot.urdf: {path.name}: the root element is <{root.tag}>, not <robot>")
    total = 0.0
    for link in root.findall("link"):  # direct children: <transmission> and <gazebo> name joints too
        where = _Where(path.name, f"link {link.get('name')!r}")
        inertial = link.find("inertial")
        if inertial is not None:
            total += _inertial(where, inertial)
    for joint in root.findall("joint"):
        _joint(_Where(path.name, f"joint {joint.get('name')!r}"), joint)
    return total


def check_model_masses(model, xml_mass: float, path: str | Path) -> None:
    """`SpecError` unless the Pinocchio ``model`` read from ``path`` holds the XML's total mass.

    The parser merges links fixed to each other into one body and keeps the base's inertia on
    the universe joint, so the sum over ``model.inertias`` is the sum over the XML's links;
    a link whose ``<inertial>`` the parser dropped (with a message on stderr only) shows as
    a missing mass.
    """
    got = float(sum(model.inertias[j].mass for j in range(model.njoints)))
    if not abs(got - xml_mass) <= MASS_RTOL * max(1.0, xml_mass):
        raise SpecError(f"robot.urdf: {Path(path).name}: Pinocchio's model holds {got:.9g} kg of the file's "
                        f"{xml_mass:.9g} kg: its parser dropped inertial data (see its messages above)")
