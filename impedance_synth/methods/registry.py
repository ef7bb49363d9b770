"""Which module solves which ``method:`` of a spec.

Each method module provides

* ``solve_file(path, **options) -> result`` — read, validate and solve a YAML spec,
  raising `SpecError` (bad spec), `InfeasibleError` or `SolverFailedError`;
* ``print_result(result, console)`` — a readable table (rich);
* optionally ``verify(doc, **options) -> report`` — re-check a result document,
  the report having ``passed`` and ``claims`` (each ``name``, ``holds``, ``detail``).

A result has ``name``, ``to_dict()`` (the JSON document) and ``passed`` (its own
independent verification).  Modules are imported only when their method is used,
so the CLI starts fast.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType


from impedance_synth.core.errors import SpecError

__all__ = ["METHODS", "method_module", "method_of_file"]

#: method name → module implementing it.
METHODS: dict[str, str] = {
    "hinf": "impedance_synth.methods.hinf.method",
    "damping": "impedance_synth.methods.damping",
    "modal": "impedance_synth.methods.modal",
    "flexible": "impedance_synth.methods.flexible",
}


def method_module(method: str) -> ModuleType:
    """The module that implements ``method``; `SpecError` naming the choices otherwise."""
    if method not in METHODS:
        raise SpecError(f"method: unknown method {method!r}; expected one of {', '.join(sorted(METHODS))}")
    return importlib.import_module(METHODS[method])


def method_of_file(path: str | Path) -> str:
    """The ``method`` field of a YAML spec or JSON result (default ``hinf``)."""
    from impedance_synth.methods.schema import read_yaml

    path = Path(path)
    doc, _ = read_yaml(path)
    if not isinstance(doc, dict):
        raise SpecError(f"{path.name}: expected a mapping of fields, got {type(doc).__name__}")
    method = doc.get("method", "hinf")
    if not isinstance(method, str):
        raise SpecError(f"{path.name}: method must be a string, got {method!r}")
    return method
