"""Claims and reports: what was checked, whether it holds, and the numbers.

Kept apart from the numerical checks so that light layers (the simulation's trajectory
checks) can report claims without importing the solvers.  Every verification of every
method answers a `Report` (or a subclass with more fields): its ``passed`` is computed from its
claims, never stored beside them.

Numbers are values, not text
----------------------------
A claim's numbers are stored as structured `Value` fields (value, unit, and the tolerance a
recomputation is held to), and its ``detail`` is formatted from them by a template::

    Claim("damping ratios", err <= tol, "max |ζ − ξ| = {err:.2e} (≤ {tol:g})",
          values={"err": Value(err, atol=1e-9), "tol": tol})

``verify`` compares the values with their tolerances (`impedance_synth.core.documents`) and
checks that the stored detail is the template formatted with the *stored* values: it never
compares digits of text, so a residual at round-off level (1e-15 here, 3e-15 on another CPU)
is a number held to its own absolute tolerance, while an edited detail is still caught.
A template is code, never input: `render` is only ever called with a template the package
wrote, and its fields name values (no attribute or index lookups).
"""

from __future__ import annotations

import math
import numbers
import re
import string
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Claim", "Report", "Value", "render", "escaped", "renamed_fields", "renamed_part", "VALUE_RTOL"]

#: Default relative tolerance of a claim's value against its recomputation (the documents'
#: ``RTOL``): recomputation repeats the same operations; 1e-6 leaves room for another BLAS.
VALUE_RTOL = 1e-6

_FIELD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


@dataclass(frozen=True)
class Value:
    """One number of a claim (or a vector of numbers, or a label), and how it is re-checked.

    Attributes
    ----------
    value : float, int, str, None, or list of float
        The number.  An ``int`` is a count or an index (compared exactly); a ``str`` a label
        (a pose's name, compared exactly); a list is compared entry by entry.
    unit : str
        Its unit (``""``: dimensionless, or the unit is in the template's text).
    rtol, atol : float
        A recomputed value ``r`` agrees with the stored ``s`` when
        ``|s − r| ≤ rtol·max(|s|, |r|) + atol``.  A number at noise level (a residual of
        1e-15, a grid minimum that is zero up to round-off) gets an ``atol`` at the level
        below which it means "round-off" and says why where it is made.
    """

    value: Any
    unit: str = ""
    rtol: float = VALUE_RTOL
    atol: float = 0.0

    def to_dict(self) -> dict:
        return {"value": _plain_value(self.value), "unit": self.unit, "rtol": float(self.rtol),
                "atol": float(self.atol)}


def _plain_value(v: Any) -> Any:
    """A value in its stored form: Python numbers, lists, str or None.

    NaN and ±inf are stored as the text they print as (``"nan"``, ``"inf"``, ``"-inf"``): a
    result file is strict JSON, where they would become null, and the detail rendered from the
    stored values must read as the one rendered from the numbers (an unstable pose's norm is
    ``inf``, not ``—``).
    """
    if v is None or isinstance(v, str):
        return v
    if isinstance(v, (bool, np.bool_)):  # before Integral: a NumPy bool is neither int nor Real
        return bool(v)
    if isinstance(v, numbers.Integral):
        return int(v)
    if isinstance(v, numbers.Real):
        f = float(v)
        return f if math.isfinite(f) else repr(f)
    try:
        return [_plain_value(x) for x in v]  # arrays, tuples, lists
    except TypeError:
        return str(v)


def escaped(text: str) -> str:
    """Fixed text for a claim's template: braces doubled."""
    return text.replace("{", "{{").replace("}", "}}")


def renamed_fields(template: str, prefix: str) -> str:
    """``template`` with every field name ``x`` renamed ``prefix + x`` (conversions, format specs
    and literal braces kept): the parts of a detail made of several items' templates."""
    out = []
    for literal, name, spec, conversion in string.Formatter().parse(template):
        out.append(escaped(literal))
        if name is not None:
            out.append("{" + prefix + name + (f"!{conversion}" if conversion else "") + (f":{spec}" if spec else "") + "}")
    return "".join(out)


def renamed_part(template: str, values: dict, prefix: str) -> tuple[str, dict]:
    """A (template, values) part of a detail with every field and value name ``x`` renamed
    ``prefix + x`` (`renamed_fields`): parts that use the same names can then be joined."""
    return renamed_fields(template, prefix), {prefix + k: v for k, v in values.items()}


def _as_value(v: Any) -> Value:
    if isinstance(v, Value):
        return v
    if isinstance(v, dict) and "value" in v:  # the stored form
        return Value(v["value"], v.get("unit", ""), v.get("rtol", VALUE_RTOL), v.get("atol", 0.0))
    return Value(v)


def _format_one(x: Any, spec: str) -> str:
    if x is None:
        return "—"
    if isinstance(x, (bool, np.bool_, str)):
        return str(x)
    if isinstance(x, numbers.Integral):
        return format(int(x), spec)
    if isinstance(x, numbers.Real):
        return format(float(x), spec)
    return str(x)


class _Formatter(string.Formatter):
    def get_field(self, field_name, args, kwargs):
        if not _FIELD.match(field_name):
            raise ValueError(f"claim template field {field_name!r}: plain names only")
        return kwargs[field_name], field_name

    def format_field(self, value, format_spec):
        if isinstance(value, list):
            return "[" + ", ".join(_format_one(x, format_spec) for x in value) + "]"
        return _format_one(value, format_spec)


_FORMATTER = _Formatter()


def render(template: str, values: dict[str, Any]) -> str:
    """``template`` with each ``{name:spec}`` replaced by ``values[name]`` formatted by ``spec``.

    Parameters
    ----------
    template : str
        Python format syntax with plain field names (``{err:.2e}``); ``{{`` and ``}}`` are
        literal braces.  None prints as ``—``; a list as ``[a, b, …]``, ``spec`` applied to
        each entry; an integer with a float spec as that integer.
    values : dict of str to Value (or a bare value, or the stored form of a Value)

    Raises
    ------
    KeyError
        A field of the template has no value.
    """
    return _FORMATTER.vformat(template, (), {k: _as_value(v).value for k, v in values.items()})


@dataclass
class Claim:
    """One checked statement: its name, whether it holds, and the numbers behind it.

    A claim with ``required=False`` is reported for information (e.g. passivity of an LMI 1
    design, which the theory does not promise) and does not enter a report's ``passed``.

    Attributes
    ----------
    name : str
        The readable statement (e.g. ``"‖F_d → y‖∞ ≤ γ at every pose"``).
    holds : bool
    detail : str
        The numbers behind the verdict, as text.  With ``values``, the argument is the
        template (see the module notes) and ``detail`` its rendering.
    required : bool
        Enters the report's ``passed``.
    id : str
        A stable identifier of the kind of claim (e.g. ``"hinf_norm"``, ``"positive_real"``,
        ``"sampled_data"``), for code that looks claims up (`Report.claim`); ``""`` when none.
        Not part of `to_dict`: the stored result documents keep their fields.
    values : dict of str to Value
        The claim's numbers by the names its template uses (a bare number is a `Value` with
        the default tolerance).  Empty for a claim whose detail holds no number.
    template : str or None
        The detail's template; None when there are no values (the detail is then fixed text).
    """

    name: str
    holds: bool
    detail: str = ""
    required: bool = True
    id: str = ""
    values: dict = field(default_factory=dict)
    template: str | None = None

    def __post_init__(self) -> None:
        self.values = {k: _as_value(v) for k, v in (self.values or {}).items()}
        if self.values:
            if self.template is None:
                self.template = self.detail
            self.detail = render(self.template, self.values)
        elif self.template is not None:
            self.detail = self.template

    def value(self, key: str) -> Any:
        """The number ``key`` of the claim (``values[key].value``)."""
        return self.values[key].value

    def to_dict(self) -> dict:
        """The stored form: ``name``, ``holds``, ``detail``, ``required``, and with values
        ``template`` and ``values`` (``id`` is not stored)."""
        out = {"name": self.name, "holds": bool(self.holds), "detail": self.detail, "required": self.required}
        if self.values:
            out["template"] = self.template
            out["values"] = {k: v.to_dict() for k, v in self.values.items()}
        return out

    def __str__(self) -> str:
        tag = ("ok" if self.holds else "FAIL") if self.required else ("info: yes" if self.holds else "info: no")
        return f"[{tag}] {self.name}: {self.detail}"


def _all_hold(claims: list[Claim]) -> bool:
    return all(c.holds for c in claims if c.required)


@dataclass
class Report:
    """A verification: its claims, and ``passed`` when every required claim holds.

    Attributes
    ----------
    claims : list of Claim
    """

    claims: list[Claim] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return _all_hold(self.claims)

    @property
    def failed(self) -> list[Claim]:
        """The required claims that do not hold."""
        return [c for c in self.claims if c.required and not c.holds]

    def claim(self, key: str) -> Claim:
        """The first claim whose ``id`` (or, failing that, whose ``name``) is ``key``.

        Raises
        ------
        KeyError
            No such claim; the message lists the ids and names.
        """
        for c in self.claims:
            if c.id and c.id == key:
                return c
        for c in self.claims:
            if c.name == key:
                return c
        known = ", ".join(f"{c.id} ({c.name})" if c.id else c.name for c in self.claims)
        raise KeyError(f"no claim {key!r}; the claims are: {known}")

    def to_dict(self) -> dict:
        return {"passed": self.passed, "claims": [c.to_dict() for c in self.claims]}

    def __str__(self) -> str:
        return "\n".join(str(c) for c in self.claims)

