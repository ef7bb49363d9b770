"""Every registered method module has the shape of `impedance_synth.methods.base.Method`.

For each method: the module has the protocol's functions; solving one small shipped problem
gives a `Result` whose ``passed`` is the verdict of its claims, whose document names the pose
under ``poses[0].q``, and whose ``verify()`` passes; an option the method does not take (of
``solve``, ``solve_file`` or ``verify``) is a `SpecError` naming it, and so is a ``method`` that is
not a registered name.
"""

from __future__ import annotations

import json

import pytest

from impedance_synth.core.claims import Claim
from impedance_synth.core.errors import SpecError
from impedance_synth.methods.base import Method, Result
from impedance_synth.methods.registry import METHODS, method_module, method_of_file
from paths import PROBLEMS


#: One small shipped problem per method, each at a robot's pose (saldarriaga_panda_modal.yaml
#: gives M and J as matrices, so its result has no pose: the circle task of the same paper is used).
SMALL = {
    "hinf": "larby_two_link_gamma10.yaml",
    "damping": "coleman_panda_C1.yaml",
    "modal": "saldarriaga_panda_circle.yaml",
    "flexible": "donaire_1dof.yaml",
}

PROTOCOL = ("parse_spec", "load_spec", "solve", "solve_file", "verify", "print_result")


def test_every_method_has_a_small_problem():
    assert set(SMALL) == set(METHODS)
    for method, name in SMALL.items():
        assert method_of_file(PROBLEMS / name) == method


@pytest.mark.parametrize("method", sorted(METHODS))
def test_module_has_the_protocol_functions(method):
    module = method_module(method)
    missing = [f for f in PROTOCOL if not callable(getattr(module, f, None))]
    assert not missing, f"{METHODS[method]} lacks {missing}"
    assert isinstance(module, Method)


@pytest.fixture(scope="module")
def solved():
    """``solved(method)``: its small problem solved once."""
    cache = {}

    def get(method: str):
        if method not in cache:
            cache[method] = method_module(method).solve_file(PROBLEMS / SMALL[method])
        return cache[method]

    return get


@pytest.mark.parametrize("method", sorted(METHODS))
def test_solved_result_has_the_shape_of_a_result(solved, method):
    result = solved(method)
    assert isinstance(result, Result) and result.method == method
    claims = result.claims
    assert claims and all(isinstance(c, Claim) for c in claims)
    assert result.passed == all(c.holds for c in claims if c.required)
    assert result.passed, [str(c) for c in claims if c.required and not c.holds]
    assert result.report.passed == result.passed
    doc = json.loads(json.dumps(result.to_dict()))
    assert doc["method"] == method and doc["name"] == result.name
    q = doc["poses"][0]["q"]
    assert isinstance(q, list) and q and all(isinstance(v, float) for v in q)
    assert callable(getattr(result, "plot", None))


@pytest.mark.parametrize("method", sorted(METHODS))
def test_result_verifies_from_its_document(solved, method):
    report = solved(method).verify()
    assert report.passed, [str(c) for c in report.claims if c.required and not c.holds]


@pytest.mark.parametrize("method", sorted(METHODS))
def test_solve_file_rejects_an_unknown_option(method):
    with pytest.raises(SpecError, match=r"unknown option\(s\) colour"):
        method_module(method).solve_file(PROBLEMS / SMALL[method], colour="red")


@pytest.mark.parametrize("method", sorted(METHODS))
def test_solve_and_verify_reject_an_unknown_option(solved, method):
    module = method_module(method)
    spec, base_dir = module.load_spec(PROBLEMS / SMALL[method])
    with pytest.raises(SpecError, match=r"solve of method .*unknown option\(s\) colour"):
        module.solve(spec, base_dir, colour="red")
    with pytest.raises(SpecError, match="colour"):
        module.verify(solved(method).to_dict(), colour="red")


@pytest.mark.parametrize("method", [3, None, ["hinf"], b"hinf"])
def test_method_module_of_a_non_string_names_the_field(method):
    with pytest.raises(SpecError, match=r"^method: must be a string"):
        method_module(method)


def test_method_module_of_an_unknown_name_names_the_choices():
    with pytest.raises(SpecError, match=r"^method: unknown method 'nonsense'; expected one of damping, flexible"):
        method_module("nonsense")


@pytest.mark.parametrize("method", ["hinf", "flexible"])
def test_result_plots(solved, method):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    try:
        assert solved(method).plot() is not None
    finally:
        plt.close("all")
