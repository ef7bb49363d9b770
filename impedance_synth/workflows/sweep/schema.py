"""The ``sweep:`` section of a spec: parameters by path, a range for each, grid or zip."""

from __future__ import annotations

import copy
import math
import re
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from impedance_synth.core.errors import InputError, SpecError
from impedance_synth.methods.common import RangeSpec
from impedance_synth.methods.schema import StrictModel
from impedance_synth.workflows.sweep.paths import parse_path

__all__ = ["SweepRange", "SweepSpec", "split_sweep", "load_sweep", "method_of", "check_name", "NAME"]

#: What a sweep's name (and so its files) may be made of.
NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")


class _Logspace(RangeSpec):
    """``num`` geometrically spaced values from ``start`` to ``stop`` (both included, both > 0)."""

    start: float = Field(gt=0)
    stop: float = Field(gt=0)

    def points(self) -> np.ndarray:
        """The values, shape (num,)."""
        return np.geomspace(self.start, self.stop, self.num)


class SweepRange(StrictModel):
    """Values of one swept parameter: exactly one of ``values``, ``linspace``, ``logspace``.

    ``linspace`` is an `impedance_synth.methods.common.RangeSpec` (``start, stop, num``,
    evenly spaced); ``logspace`` the same with both ends > 0, geometrically spaced.
    """

    #: The values, listed.
    values: list[Any] | None = Field(default=None, min_length=1)
    #: ``{start, stop, num}``, evenly spaced.
    linspace: RangeSpec | None = None
    #: ``{start, stop, num}``, geometrically spaced (actual values, not exponents).
    logspace: _Logspace | None = None

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, v):
        if isinstance(v, list):
            return {"values": v}
        if not isinstance(v, dict):
            raise InputError("expected {values: [...]}, {linspace: {start, stop, num}}, "
                             "{logspace: {start, stop, num}} or a list of values")
        return v

    @model_validator(mode="after")
    def _one(self) -> "SweepRange":
        given = [f for f in ("values", "linspace", "logspace") if getattr(self, f) is not None]
        if len(given) != 1:
            raise InputError("give exactly one of values, linspace, logspace"
                             + (f" (got {', '.join(given)})" if given else ""))
        return self

    @property
    def kind(self) -> str:
        return "values" if self.values is not None else "linspace" if self.linspace is not None else "logspace"

    def points(self) -> list[Any]:
        """The values, in order (floats for linspace and logspace)."""
        if self.values is not None:
            return list(self.values)
        r = self.linspace if self.linspace is not None else self.logspace
        return [float(x) for x in r.points()]


class SweepSpec(StrictModel):
    """The ``sweep:`` section of a spec (see `impedance_synth.workflows.sweep`)."""

    #: Name of the sweep's output files (default: the spec's name).
    name: str | None = Field(default=None, pattern=NAME.pattern)
    #: ``grid``: every combination; ``zip``: the parameters' values taken together (equal lengths).
    mode: Literal["grid", "zip"] = "grid"
    #: Dotted path (1-based list indices, e.g. ``disturbance.W1[2]``) → its values.
    parameters: dict[str, SweepRange] = Field(min_length=1)

    @field_validator("parameters", mode="before")
    @classmethod
    def _paths(cls, v):
        if not isinstance(v, dict):
            raise InputError("expected a mapping of parameter paths to ranges, e.g. {gamma: {values: [1, 10]}}")
        for path in v:
            parse_path(path)
        return v

    @model_validator(mode="after")
    def _zip_lengths(self) -> "SweepSpec":
        if self.mode == "zip":
            sizes = {p: len(r.points()) for p, r in self.parameters.items()}
            if len(set(sizes.values())) > 1:
                raise InputError("mode zip needs ranges of equal length; got "
                                 + ", ".join(f"{p}: {n}" for p, n in sizes.items()))
        return self

    @property
    def size(self) -> int:
        lens = [len(r.points()) for r in self.parameters.values()]
        return lens[0] if self.mode == "zip" else math.prod(lens)


class _SweepDoc(StrictModel):
    sweep: SweepSpec


def split_sweep(doc: dict, source: str = "spec") -> tuple[dict, SweepSpec]:
    """Separate a spec with a ``sweep:`` section into the base spec and the `SweepSpec`.

    The base spec is a copy without ``sweep``: what the method's own schema accepts.
    """
    from impedance_synth.methods.schema import spec_error_from_validation

    if not isinstance(doc, dict):
        raise SpecError(f"invalid {source}: expected a mapping of fields, got {type(doc).__name__}")
    if "sweep" not in doc:
        raise SpecError(f"invalid {source}:\n  sweep: missing field (a sweep spec needs a sweep: section)")
    base = copy.deepcopy({k: v for k, v in doc.items() if k != "sweep"})
    try:
        sweep = _SweepDoc.model_validate({"sweep": doc["sweep"]}).sweep
    except ValidationError as e:
        raise spec_error_from_validation(e, source) from None
    return base, sweep


def load_sweep(path: str | Path) -> tuple[dict, SweepSpec, Path]:
    """Read a YAML spec with a ``sweep:`` section: (base spec, sweep, folder of the file)."""
    from impedance_synth.methods.schema import read_yaml

    doc, folder = read_yaml(path)
    base, sweep = split_sweep(doc, source=Path(path).name)
    return base, sweep, folder


def method_of(base: dict) -> str:
    """The ``method:`` of a base spec (``hinf`` when missing); `SpecError` if it is not a string."""
    method = base.get("method", "hinf")
    if not isinstance(method, str):
        raise SpecError(f"method must be a string, got {method!r}")
    return method


def check_name(name: str) -> str:
    """``name`` if it can name files (`NAME`); `SpecError` otherwise."""
    if not NAME.match(name):
        raise SpecError(f"name: {name!r} cannot name files; use letters, digits, '_', '.', '-'")
    return name
