"""A spec of any method, loaded: what `impedance_synth.load` answers and every layer above accepts.

The method of a spec (its ``method:`` field, default ``hinf``) chooses the module that parses,
solves and verifies it (`impedance_synth.methods.registry`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from impedance_synth.core.errors import InputError, InputTypeError

__all__ = ["Problem", "load"]


class Problem:
    """A validated spec of one method, with the folder its relative paths (a URDF) are relative to.

    Attributes
    ----------
    method : str
        The spec's ``method:`` (``hinf``, ``damping``, ``modal`` or ``flexible``).
    spec
        The validated spec (the method's pydantic model).
    base_dir : Path or None
        Folder of the spec's relative paths; None for a mapping given without one.
    source : str
        Where the spec comes from (a path, or ``"mapping"``), for messages.
    """

    def __init__(self, method: str, spec: Any, base_dir: Path | None, source: str):
        self.method, self.spec, self.base_dir, self.source = method, spec, base_dir, source

    @property
    def name(self) -> str:
        """The spec's ``name`` (the stem of its result file)."""
        return self.spec.name

    @property
    def module(self):
        """The method module that parses, solves and verifies this spec."""
        from impedance_synth.methods.registry import method_module

        return method_module(self.method)

    def solve(self, **options):
        """Design and verify; ``options`` are the method's (e.g. ``solver=`` for ``hinf``).

        Returns
        -------
        impedance_synth.methods.base.Result
            With ``passed``, ``verify()``, ``write(path)`` and ``print()``.

        Raises
        ------
        SpecError
            An option the method does not take, or a spec the design refuses.
        InfeasibleError, SolverFailedError
            No design.
        """
        return self.module.solve(self.spec, self.base_dir, **options)

    def __repr__(self) -> str:
        return f"Problem(method={self.method!r}, name={self.name!r}, source={self.source!r})"


def load(source: str | Path | Mapping, base_dir: str | Path | None = None) -> Problem:
    """Read and validate a spec of any method.

    Parameters
    ----------
    source : path or mapping
        A YAML spec file, or the same fields as a mapping.
    base_dir : path, optional
        With a mapping: the folder its relative paths are relative to.  A file's own folder is
        used for a file.

    Returns
    -------
    Problem

    Raises
    ------
    SpecError
        A wrong field (the message names it) or an unknown method.
    InputTypeError
        ``source`` is neither a path nor a mapping.
    """
    from impedance_synth.methods.registry import method_module, method_of_file

    if isinstance(source, Mapping):
        data = dict(source)
        method = data.get("method", "hinf")  # the registry names a wrong one
        spec = method_module(method).parse_spec(data, source="spec")
        return Problem(method, spec, None if base_dir is None else Path(base_dir), "mapping")
    if isinstance(source, (str, Path)):
        if base_dir is not None:
            raise InputError("base_dir: goes with a mapping; a file's relative paths are relative to its folder")
        method = method_of_file(source)
        spec, folder = method_module(method).load_spec(source)
        return Problem(method, spec, folder, str(source))
    raise InputTypeError(f"source: expected a path or a mapping of spec fields, got {type(source).__name__}")
