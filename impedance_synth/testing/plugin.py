"""The pytest plugin of impedance_synth (entry point ``pytest11``, name ``impedance_synth``).

Fixtures, both of session scope, so that a spec or a result is read (and a design solved) once
per test run however many tests use it:

* ``impedance_problem(spec)`` — a spec file (or a mapping) loaded and validated, as
  `impedance_synth.methods.problem.Problem` (``method``, ``spec``, ``base_dir``, ``solve()``);
* ``impedance_result(source, **options)`` — a JSON result file read as its document, or a spec
  file solved (``options`` are the method's); either can be given to ``assert_certified``.

::

    import pytest
    from impedance_synth.testing import assert_l2_gain, poses_of

    SPEC = "problems/larby_two_link_gamma0p1.yaml"

    @pytest.mark.parametrize("pose", poses_of(SPEC))
    def test_gamma(impedance_problem, pose):
        assert_l2_gain(impedance_problem(SPEC), (367.52, 1267.59), (82.57, 20.3), 0.1, at=pose)

The assertions hide their own frames (``__tracebackhide__``): a failure shows the test's line
and the message (pose, claim, number against the bound), not the toolbox's internals.
"""

from __future__ import annotations

from pathlib import Path

import pytest

__all__ = ["impedance_problem", "impedance_result", "pytest_report_header"]


def _key(source) -> str | None:
    """Cache key of a spec or result given by path; None for anything else (not cached)."""
    return str(Path(source).resolve()) if isinstance(source, (str, Path)) else None


def pytest_report_header(config) -> str:
    from impedance_synth import __version__

    return f"impedance_synth {__version__}: fixtures impedance_problem, impedance_result"


@pytest.fixture(scope="session")
def impedance_problem():
    """Factory ``load(spec)``: a spec file or mapping, validated once per test run (by path)."""
    from impedance_synth.testing.specs import as_problem

    cache: dict[str, object] = {}

    def load(spec):
        __tracebackhide__ = True
        key = _key(spec)
        if key is None:
            return as_problem(spec)
        if key not in cache:
            cache[key] = as_problem(spec)
        return cache[key]

    return load


@pytest.fixture(scope="session")
def impedance_result(impedance_problem):
    """Factory ``result(source, **options)``: a ``.json`` result read once, or a spec solved once."""
    from impedance_synth.core.errors import InputError
    from impedance_synth.core.jsonio import read_json

    cache: dict[tuple, object] = {}

    def result(source, **options):
        __tracebackhide__ = True
        key = _key(source)
        if key is None:  # a mapping: solved, not cached
            return impedance_problem(source).solve(**options)
        full = (key, tuple(sorted(options.items())))
        if full not in cache:
            if Path(source).suffix == ".json":
                if options:
                    raise InputError("impedance_result: options go with a spec to solve, not with a result file")
                cache[full] = read_json(source)
            else:
                cache[full] = impedance_problem(source).solve(**options)
        return cache[full]

    return result
