"""The public entry points: load a problem of any method, solve it, verify, simulate, certify, sweep.

::

    import impedance_synth as isx

    problem = isx.load("problems/larby_two_link_gamma10.yaml")   # any method; or a mapping (+ base_dir)
    result = problem.solve(solver="CLARABEL")                    # the method's options as keywords
    report = result.verify()                                     # a Report: .passed, .claims
    result.write("results/")                                     # results/<name>.json, atomically
    isx.verify("results/larby_two_link_gamma10.json")            # a stored result → Report
    sim = isx.simulate(result)                                   # the default disturbance, or a scenario
    isx.certify(result, "limits", n=200)                         # the workflows
    isx.sweep("problems/sweep_two_link_gamma.yaml")

The method of a spec (its ``method:`` field, default ``hinf``) chooses the module that parses,
solves and verifies it (`impedance_synth.methods.registry`); every such module provides the
functions of `impedance_synth.methods.base.Method`.  Nothing heavy is imported before it is used.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from impedance_synth.core.errors import InputError, InputTypeError, SpecError

__all__ = ["Problem", "load", "solve", "verify", "simulate", "certify", "sweep"]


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

    def simulate(self, scenario=None, *, run_name: str | None = None, **fields):
        """`simulate` this problem's design (solved first); see `simulate`."""
        return simulate(self, scenario, run_name=run_name, **fields)

    def __repr__(self) -> str:
        return f"Problem(method={self.method!r}, name={self.name!r}, source={self.source!r})"


def _method_of_mapping(data: Mapping) -> str:
    method = data.get("method", "hinf")
    if not isinstance(method, str):
        raise SpecError(f"method: must be a string, got {method!r}")
    return method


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
        method = _method_of_mapping(data)
        spec = method_module(method).parse_spec(data, source="spec")
        return Problem(method, spec, None if base_dir is None else Path(base_dir), "mapping")
    if isinstance(source, (str, Path)):
        if base_dir is not None:
            raise InputError("base_dir: goes with a mapping; a file's relative paths are relative to its folder")
        method = method_of_file(source)
        spec, folder = method_module(method).load_spec(source)
        return Problem(method, spec, folder, str(source))
    raise InputTypeError(f"source: expected a path or a mapping of spec fields, got {type(source).__name__}")


def solve(source: str | Path | Mapping | Problem, **options):
    """`load` then `Problem.solve` (``options`` are the method's)."""
    problem = source if isinstance(source, Problem) else load(source)
    return problem.solve(**options)


def _document(result) -> tuple[dict, str]:
    """The JSON document of a result (object, mapping or file) and how messages name it."""
    from impedance_synth.methods.base import Result

    if isinstance(result, Result):
        return result.to_dict(), f"result {result.name}"
    if isinstance(result, Mapping):
        return dict(result), "result"
    if isinstance(result, (str, Path)):
        from impedance_synth.core.jsonio import read_json

        return read_json(result), Path(result).name
    raise InputTypeError(f"result: expected a result, its document or a result file, got {type(result).__name__}")


def verify(result, **options):
    """Re-check a stored result from scratch, as ``impedance-synth verify`` does.

    Parameters
    ----------
    result : path, mapping or Result
        A result file (JSON, or YAML with spec, gains and gamma), its document, or a result.
    **options
        The method's options of its verification (e.g. ``gamma=`` for ``hinf``).

    Returns
    -------
    impedance_synth.core.claims.Report
        ``passed`` and ``claims``.
    """
    from impedance_synth.methods.registry import method_module

    doc, _ = _document(result)
    return method_module(_method_of_mapping(doc)).verify(doc, **options)


def _design(design):
    """What `simulate` is given, as a `impedance_synth.workflows.scenario_designs.Design`."""
    from impedance_synth.workflows.scenario_designs import design_of_document, design_of_spec, load_design

    if isinstance(design, Problem):
        return design_of_spec(design.method, design.spec, design.base_dir, design.source)
    if isinstance(design, (str, Path)):
        return load_design(design)
    doc, where = _document(design)
    return design_of_document(doc, where)


def simulate(design, scenario: str | Path | Mapping | None = None, *, run_name: str | None = None, **fields):
    """Simulate a design in MuJoCo under a disturbance and check its trajectory.

    Parameters
    ----------
    design : Result, Problem, path or mapping
        A result (its gains are simulated), a problem (solved first), a spec (YAML) or result
        (JSON) file, or a result document; of method ``hinf``, ``damping`` or ``modal``.
    scenario : path or mapping, optional
        A scenario (`impedance_synth.workflows.scenario_spec`): a YAML file or its fields.  They
        override the spec's ``simulation:`` section.  Without a disturbance, a run at rest gets
        the default disturbance (one step per coordinate, `impedance_synth.workflows.scenario`).
    run_name : str, optional
        Name of the run (default the design's); a scenario ``name`` is appended to it.
    **fields
        Scenario fields that override ``scenario`` (e.g. ``duration=2.0``, ``gains={...}``,
        ``name="small"``).

    Returns
    -------
    impedance_synth.sim.result.SimResult
        Trajectories, ``checks``, ``passed``, ``metrics``; ``save(folder)`` writes them.
    """
    from impedance_synth.workflows.scenario import run_design
    from impedance_synth.workflows.scenario_spec import load_scenario

    if scenario is None:
        layer: dict = {}
    elif isinstance(scenario, Mapping):
        layer = dict(scenario)
    elif isinstance(scenario, (str, Path)):
        layer = load_scenario(scenario)
    else:
        raise InputTypeError(f"scenario: expected a scenario file or a mapping of fields, got "
                             f"{type(scenario).__name__}")
    return run_design(_design(design), {**layer, **fields}, name=run_name)


def certify(result, region=None, n: int = 1000, **options):
    """Certify a design over a region of the workspace (`impedance_synth.workflows.certify.certify`).

    ``result`` is a result, its document or a result file; ``options`` are those of the workflow
    (``out_dir``, ``seed``, ``grid``, ``gamma``, ``resynthesize``, ``workers``, ...).
    """
    from impedance_synth.workflows.certify import certify as run

    source = result if isinstance(result, (str, Path, Mapping)) else _document(result)[0]
    return run(source, region, n, **options)


def sweep(spec, out_dir: str | Path = "results", **options):
    """Solve and verify every point of a sweep (`impedance_synth.workflows.sweep.run_sweep`).

    ``spec`` is a YAML file with a ``sweep:`` section or the same as a mapping; ``options`` are
    those of the workflow (``base_dir``, ``workers``, ``scheduler``, ``progress``, ``plots``, ...).
    """
    from impedance_synth.workflows.sweep import run_sweep

    return run_sweep(dict(spec) if isinstance(spec, Mapping) else spec, out_dir, **options)
