"""The public entry points: load a problem of any method, solve it, verify, simulate, certify, sweep, export.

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
    isx.export(result, "neutral", "gains.yaml")                  # gains for a controller, verified first

The method of a spec (its ``method:`` field, default ``hinf``) chooses the module that parses,
solves and verifies it (`impedance_synth.methods.registry`); every such module provides the
functions of `impedance_synth.methods.base.Method`.  Nothing heavy is imported before it is used.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from impedance_synth.core.errors import InputTypeError
from impedance_synth.methods.problem import Problem, load

__all__ = ["Problem", "load", "solve", "verify", "simulate", "certify", "sweep"]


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
    return method_module(doc.get("method", "hinf")).verify(doc, **options)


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


def export(result, fmt: str = "neutral", out: str | Path | None = None, **options):
    """Export a verified design's gains for a controller (`impedance_synth.workflows.export`).

    ``result`` is a result, its document or a result file; ``fmt`` one of
    `impedance_synth.workflows.export.FORMATS` (``neutral``, ``cartesian_compliance_controller``,
    ``franka_cartesian_impedance``).  The result is verified first; a design the format cannot
    hold is refused (`SpecError`).  With ``out`` (or a result file, whose default output is
    ``<stem>.<fmt>.yaml`` beside it) the file is written atomically.

    Returns
    -------
    Exported
        ``.text`` is the file, ``.warnings`` what the controller cannot represent.
    """
    from impedance_synth.core.jsonio import atomic_write
    from impedance_synth.workflows.export import export as run, export_file

    if isinstance(result, (str, Path)):
        return export_file(result, fmt, out, **options)[1]
    doc = dict(result) if isinstance(result, Mapping) else _document(result)[0]
    exported = run(doc, fmt, **options)
    if out is not None:
        atomic_write(Path(out), exported.text)
    return exported
