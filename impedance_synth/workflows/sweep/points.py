"""The points of a sweep: the base spec with each combination of values set, validated and keyed."""

from __future__ import annotations

import copy
import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from impedance_synth.core.errors import SpecError
from impedance_synth.workflows.parallel import stable_key
from impedance_synth.workflows.sweep.paths import set_path
from impedance_synth.workflows.sweep.schema import SweepSpec

__all__ = ["SweepPoint", "sweep_points"]


@dataclass
class SweepPoint:
    """One point of a sweep: its number (from 1), its parameter values, its spec and key."""

    index: int
    params: dict[str, Any]
    spec: dict
    key: str


def sweep_points(base: dict, sweep: SweepSpec, *, validate: Callable[[dict], Any] | None = None) -> list[SweepPoint]:
    """Every point of ``sweep`` applied to ``base``, validated, with its stable key.

    Parameters
    ----------
    base : dict
        The spec without its ``sweep`` section.
    sweep : SweepSpec
    validate : callable, optional
        Called with each point's spec (e.g. the method's ``parse_spec``); its
        `SpecError` is re-raised naming the point.

    Raises
    ------
    SpecError
        A path that does not fit the spec, a value the method's schema rejects, or two
        points with the same spec.
    """
    paths = list(sweep.parameters)
    ranges = [sweep.parameters[p].points() for p in paths]
    combos = zip(*ranges) if sweep.mode == "zip" else itertools.product(*ranges)
    points: list[SweepPoint] = []
    seen: dict[str, int] = {}
    for i, combo in enumerate(combos, start=1):
        spec = copy.deepcopy(base)
        params = dict(zip(paths, combo))
        where = f"sweep point {i} (" + ", ".join(f"{p} = {v!r}" for p, v in params.items()) + ")"
        for p, v in params.items():
            try:
                set_path(spec, p, copy.deepcopy(v))
            except SpecError as e:
                raise SpecError(f"sweep.parameters: {e}") from None
        if validate is not None:
            try:
                validate(spec)
            except SpecError as e:
                raise SpecError(f"{where}: {e}") from None
        key = stable_key(spec)
        if key in seen:
            raise SpecError(f"sweep.parameters: {where} gives the same spec as sweep point {seen[key]}; "
                            "remove the repeated value")
        seen[key] = i
        points.append(SweepPoint(index=i, params=params, spec=spec, key=key))
    return points
