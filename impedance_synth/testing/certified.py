"""Assertion that a stored result of any method still verifies (``impedance-synth verify``)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from impedance_synth.core.claims import Report
from impedance_synth.core.errors import InputTypeError, SpecError
from impedance_synth.testing.failures import raise_unless_passed

__all__ = ["assert_certified"]


def assert_certified(result, **options) -> Report:
    """Assert that a result re-checks from scratch: its method's ``verify`` on the document.

    Parameters
    ----------
    result : path, mapping or Result
        A result file (JSON, or a YAML gains file with spec, gains and gamma), its document, or
        a result object (``isx.solve(...)``); of any method (its ``method`` field).
    **options
        The method's verification options (e.g. ``gamma=`` for ``hinf``).

    Returns
    -------
    Report
        The method's report (``passed``, ``claims``).

    Raises
    ------
    AssertionError
        The document disagrees with its recomputation (the message names the fields, stored and
        recomputed values) or a required claim fails (its id, statement and numbers).
    """
    __tracebackhide__ = True
    from impedance_synth.core.jsonio import read_json
    from impedance_synth.methods.registry import method_module

    if isinstance(result, (str, Path)):
        source = str(result)
        doc = read_json(result)
    elif isinstance(result, Mapping):
        doc, source = dict(result), "the result document"
    elif hasattr(result, "to_dict") and hasattr(result, "method"):
        doc, source = result.to_dict(), f"result {getattr(result, 'name', '')}".strip()
    else:
        raise InputTypeError(f"result: expected a result file, its document or a result, got {type(result).__name__}")
    try:
        report = method_module(doc.get("method", "hinf")).verify(doc, **options)
    except SpecError as e:
        raise AssertionError(f"certified result fails for {source}: {e}") from None
    return raise_unless_passed("certified result", source, report)

