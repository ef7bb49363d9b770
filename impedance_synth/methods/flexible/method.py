"""``method: flexible`` as a method module: solve, solve_file, verify and print_result.

`parse_spec` and `load_spec` come from `impedance_synth.methods.flexible.schema`; the pipeline
that `solve` and `verify` share is `impedance_synth.methods.flexible.pipeline`.
"""

from __future__ import annotations

from pathlib import Path

from impedance_synth.core.documents import mismatch_text
from impedance_synth.core.errors import SpecError
from impedance_synth.methods.base import check_options
from impedance_synth.methods.flexible.checks import (FlexibleReport, Recomputation, compare_with_recomputation,
                                                     independent_claims, origin_of, recompute, require_spec)
from impedance_synth.methods.flexible.pipeline import solve_problem
from impedance_synth.methods.flexible.result import FlexibleResult
from impedance_synth.methods.flexible.schema import FlexibleSpec, load_spec, parse_spec

__all__ = ["load_spec", "parse_spec", "print_result", "solve", "solve_file", "verify"]


#: The options of `solve` and `solve_file`.
SOLVE_OPTIONS = ("simulate", "solver")


def solve(spec: FlexibleSpec | dict, base_dir: Path | None = None, **options) -> FlexibleResult:
    """Design, analyse and verify a flexible-joint task.

    Parameters
    ----------
    spec : FlexibleSpec or dict
    base_dir : Path, optional
        Folder that a URDF path is relative to.  The result stores it as ``spec_dir`` only when
        the spec reads a file relative to it (a ``urdf`` link with a relative path).
    **options
        ``simulate`` (bool): run the spec's ``simulation`` scenario (default: whenever the spec
        has one).  ``solver`` (str): cvxpy solver of the KYP LMI (overrides ``analysis.solver``;
        the stored ``spec`` records the solver used, so that `verify` repeats the same
        computation).  Any other option is a `SpecError` naming it (`SOLVE_OPTIONS`).

    Raises
    ------
    SpecError
        Bad spec or unknown option (exit code 2 in the CLI).
    """
    check_options("flexible", options, SOLVE_OPTIONS, what="solve")
    return solve_problem(spec, base_dir, simulate=options.get("simulate"), solver=options.get("solver"))[0]


def solve_file(path: str | Path, **options) -> FlexibleResult:
    """`solve` for a YAML spec file; an option other than ``simulate`` and ``solver`` is a `SpecError`."""
    check_options("flexible", options, SOLVE_OPTIONS)
    spec, base_dir = load_spec(path)
    return solve(spec, base_dir, **options)


def verify(doc: dict, *, reference: Recomputation | None = None, **options) -> FlexibleReport:
    """Re-check a result: every stored field against its recomputation, then independent claims.

    1. The document is recomputed from its ``spec`` (and ``spec_dir``) by `recompute` and compared
       field by field (`impedance_synth.core.documents.compare_documents`, tolerances of
       `document_tolerances`); only :data:`PROVENANCE` is left out.  A field that differs, is
       missing or is not produced by the recomputation rejects the file.
    2. The stored numbers are checked on their own: Proposition 1 for the stored J_e, K_e, D_e;
       the round trip (13)–(15) ↔ (25)–(27) between the stored gains and shaped matrices; the
       controlled plant (7)–(12) in the coordinates (18)–(19) against (16); the storage of the
       port-Hamiltonian loop (information); the frequency-domain and KYP positive-realness tests
       of the admittance τ_e → q̇ built from the stored matrices; the stored verdict ``passive``
       and ``passivity_margin`` against them.

    Parameters
    ----------
    doc : dict
        A result document (`FlexibleResult.to_dict`, read from JSON).
    reference : Recomputation, optional
        A recomputation of a document with the same ``spec``, ``spec_dir`` and presence of a
        time response (e.g. ``verify(first).recomputation``), to check many documents of one
        spec without recomputing each; one of another origin is ignored and the document is
        recomputed.

    Returns
    -------
    FlexibleReport
        ``passed`` is False when a claim of step 2 fails (exit code 1 in the CLI).

    Raises
    ------
    SpecError
        No spec ("verify needs the spec the result was made from"), a malformed spec, or a
        stored field that disagrees with the recomputation: "result disagrees with its spec:
        <field>: stored …, recomputed …" (exit code 2 in the CLI).
    """
    check_options("flexible", options, (), what="verify")
    require_spec(doc)
    rec = reference if reference is not None and reference.origin == origin_of(doc) else recompute(doc)
    mismatches = compare_with_recomputation(doc, rec.document)
    if mismatches:
        raise SpecError(f"result disagrees with its spec: {mismatch_text(mismatches)}")
    claims = independent_claims(doc, rec.problem)
    return FlexibleReport(claims, rec)


def print_result(result: FlexibleResult, console) -> None:
    """Tables: gains, shaped matrices, passivity verdict, compared cases, checks."""
    from impedance_synth.methods.flexible.report import print_flexible_result

    print_flexible_result(result, console)
