"""Which module solves which ``method:`` of a spec.

Each method module has the functions of `impedance_synth.methods.base.Method`: ``parse_spec``,
``load_spec``, ``solve``, ``solve_file(path, **options)`` (raising `SpecError` for a bad spec or
an option it does not take, `InfeasibleError` or `SolverFailedError`), ``verify(doc, **options)``
(a `Report`: ``passed`` from its claims) and ``print_result(result, console)``.  Its result
derives from `impedance_synth.methods.base.Result`.  ``tests/test_methods_shape.py`` holds every
registered module to this.

Modules are imported only when their method is used, so the CLI starts fast.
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
    "flexible": "impedance_synth.methods.flexible.method",
}


def method_module(method: str) -> ModuleType:
    """The module that implements ``method``; `SpecError` naming the field ``method`` and the
    choices otherwise (a value that is not a string included)."""
    if not isinstance(method, str):
        raise SpecError(f"method: must be a string, one of {', '.join(sorted(METHODS))}; got {method!r}")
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
