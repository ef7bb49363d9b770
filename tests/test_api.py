"""The top-level API: ``import impedance_synth as isx``; load, solve, verify, write, simulate."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import impedance_synth as isx

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
TWO_LINK = PROBLEMS / "larby_two_link_gamma10.yaml"

#: What ``import impedance_synth`` must not load (the solvers, the simulator, plotting, clusters).
HEAVY = ("cvxpy", "pinocchio", "mujoco", "matplotlib", "dask")


def _loaded_after(code: str) -> list[str]:
    probe = (f"import sys\n{code}\n"
             f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().replace("'", '"'))


def test_import_is_light():
    assert _loaded_after("import impedance_synth") == []


def test_the_entry_points_are_light():
    """Reaching the entry points imports no solver, simulator or plotting (a method loads its own)."""
    assert _loaded_after("import impedance_synth as isx\nisx.load, isx.simulate, isx.SpecError, isx.Report") == []


def test_an_hinf_solve_on_the_command_line_loads_only_what_it_uses(tmp_path):
    """``impedance-synth solve`` of an H∞ spec (design, independent verification, the file) loads
    neither python-control (scipy.signal, matplotlib), cvxpy (CVXOPT is called directly),
    scipy.optimize (only exact designs use it), MuJoCo nor Dask: they are imported where they are used."""
    code = ("import sys\nfrom impedance_synth.cli.app import app\n"
            f"sys.argv = ['impedance-synth', 'solve', {str(TWO_LINK)!r}, '-o', {str(tmp_path)!r}, '-q']\n"
            "try:\n    app()\nexcept SystemExit as e:\n    assert not e.code, e.code\n"
            "print(sorted(({m.split('.')[0] for m in sys.modules} & "
            "{'control', 'cvxpy', 'matplotlib', 'mujoco', 'dask', 'distributed'}) | "
            "({'scipy.optimize'} & set(sys.modules))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout
    assert (tmp_path / "larby_two_link_gamma10.json").is_file()


def test_unknown_name_raises_attribute_error():
    with pytest.raises(AttributeError, match="no_such_thing"):
        isx.no_such_thing  # noqa: B018
    assert not hasattr(isx, "_WHERE_NOT")


def test_every_public_name_resolves_and_is_listed():
    for name in isx.__all__:
        assert getattr(isx, name) is not None, name
    assert set(isx.__all__) <= set(dir(isx))
    assert {"load", "solve", "verify", "simulate", "certify", "sweep", "Problem", "Robot", "linearize",
            "LinearPlant", "synthesize", "verify_gains", "design_damping", "cartesian_to_joint",
            "modal_analysis", "SpecError", "Claim", "Report", "SimResult", "Result"} <= set(isx.__all__)
    from impedance_synth.core.errors import SpecError
    from impedance_synth.robots import planar_2link

    assert isx.SpecError is SpecError and isx.planar_2link is planar_2link


@pytest.fixture(scope="module")
def result():
    problem = isx.load(TWO_LINK)
    assert problem.method == "hinf" and problem.name == "larby_two_link_gamma10"
    return problem.solve()


def test_solve_verify_write(result, tmp_path):
    assert isinstance(result, isx.Result) and result.passed
    report = result.verify()
    assert isinstance(report, isx.Report) and report.passed and report.claims  # passed from the claims
    assert all(isinstance(c, isx.Claim) for c in report.claims)
    path = result.write(tmp_path)
    assert path == tmp_path / "larby_two_link_gamma10.json"
    assert json.loads(path.read_text())["gains"]["k"] == pytest.approx(result.k)
    stored = isx.verify(path)
    assert stored.passed and [c.name for c in stored.claims] == [c.name for c in report.claims]


#: One small shipped problem per method (those of tests/test_methods_shape.py).
SMALL = {
    "hinf": "larby_two_link_gamma10.yaml",
    "damping": "coleman_panda_C1.yaml",
    "modal": "saldarriaga_panda_circle.yaml",
    "flexible": "donaire_1dof.yaml",
}


@pytest.fixture(scope="module")
def solved():
    """``solved(method)``: its small problem solved once through the top-level API."""
    cache = {}

    def get(method: str):
        if method not in cache:
            cache[method] = isx.solve(PROBLEMS / SMALL[method])
        return cache[method]

    return get


@pytest.mark.parametrize("method", sorted(SMALL))
def test_every_method_verifies_to_a_report(solved, method):
    """Every method's verification is a `Report` whose ``passed`` is computed from its claims."""
    from impedance_synth.methods.registry import METHODS

    assert set(SMALL) == set(METHODS)
    result = solved(method)
    assert result.method == method
    for report in (result.verify(), isx.verify(result.to_dict())):
        assert isinstance(report, isx.Report), type(report)
        assert isinstance(type(report).passed, property)  # computed, never stored
        assert report.passed == all(c.holds for c in report.claims if c.required)
        assert report.passed, [str(c) for c in report.failed]


@pytest.mark.parametrize("method", sorted(SMALL))
def test_unknown_options_are_spec_errors_naming_them(solved, method):
    with pytest.raises(isx.SpecError, match=r"unknown option\(s\) foo"):
        isx.solve(PROBLEMS / SMALL[method], foo=1)
    with pytest.raises(isx.SpecError, match=r"unknown option\(s\) foo"):
        isx.load(PROBLEMS / SMALL[method]).solve(foo=1)
    with pytest.raises(isx.SpecError, match="foo"):
        isx.verify(solved(method).to_dict(), foo=1)


def test_hinf_verify_gamma_option(result):
    doc = result.to_dict()
    report = isx.verify(doc, gamma=2 * result.gamma)
    assert isinstance(report, isx.Report) and report.passed
    for bad in ("ten", -1.0, 0, True, float("inf")):
        with pytest.raises(isx.SpecError, match="gamma"):
            isx.verify(doc, gamma=bad)


def test_solver_option_is_passed_to_the_method():
    res = isx.solve(TWO_LINK, solver="CLARABEL")
    assert res.solver == "CLARABEL" and res.passed


def test_a_mapping_with_base_dir():
    import yaml

    data = yaml.safe_load(TWO_LINK.read_text())
    problem = isx.load(data, base_dir=PROBLEMS)
    assert problem.base_dir == PROBLEMS and problem.source == "mapping"
    assert problem.spec == isx.load(TWO_LINK).spec


def test_a_wrong_spec_names_the_field():
    import yaml

    data = yaml.safe_load(TWO_LINK.read_text())
    data["gamma"] = "ten"
    with pytest.raises(isx.SpecError, match="gamma"):
        isx.load(data)
    with pytest.raises(isx.SpecError, match="method"):
        isx.load({**data, "method": "nonsense"})
    bad = {**data}
    del bad["poses"]
    with pytest.raises(isx.SpecError, match="poses"):
        isx.load(bad)


def test_wrong_arguments_are_the_package_errors():
    with pytest.raises(isx.InputTypeError, match="source"):
        isx.load(42)
    with pytest.raises(isx.InputError, match="base_dir"):
        isx.load(TWO_LINK, base_dir=PROBLEMS)
    with pytest.raises(isx.InputTypeError, match="scenario"):
        isx.simulate(TWO_LINK, scenario=3)


def test_simulate_a_result_on_the_default_disturbance(result):
    sim = isx.simulate(result)
    assert isinstance(sim, isx.SimResult) and sim.passed and sim.excited
    assert sim.settings["disturbance_source"] == "default"
    assert sim.settings["design"]["name"] == "larby_two_link_gamma10"


def test_simulate_under_a_scenario_file_with_fields(result):
    k, b = [35.38, 293.61], [31.2, 14.32]
    sim = isx.simulate(result, PROBLEMS / "scenarios" / "larby_fig4.yaml", run_name="paper", duration=2.0,
                       gains={"k": k, "b": b})
    assert sim.name == "paper.fig4" and sim.settings["disturbance_source"] == "scenario"
    assert sim.settings["scenario"]["duration"] == 2.0 and sim.settings["scenario"]["gains"]["k"] == k
    assert sim.t[-1] == pytest.approx(2.0)


def test_export_a_result_object_and_a_file(result, tmp_path):
    import yaml

    exported = isx.export(result, "neutral", tmp_path / "gains.yaml")
    doc = yaml.safe_load((tmp_path / "gains.yaml").read_text())
    assert (tmp_path / "gains.yaml").read_text() == exported.text
    stored = result.to_dict()["gains"]
    assert [g["stiffness"] for g in doc["gains"]] == stored["k"]
    assert [g["damping"] for g in doc["gains"]] == stored["b"]
    path = result.write(tmp_path)
    again = isx.export(path, "neutral")
    assert (tmp_path / f"{Path(path).stem}.neutral.yaml").read_text() == again.text
    with pytest.raises(isx.InputError, match="unknown format"):
        isx.export(result, "urscript")
