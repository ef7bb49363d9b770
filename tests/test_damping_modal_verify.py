"""``impedance-synth verify`` for ``method: damping`` and ``method: modal`` results: a solved result
re-checks (exit 0); a tampered D, ζ, C_q, study or spec disagrees with its recomputation (exit 2, the
field named), and the independent checks alone catch it as well (a failing claim); a malformed file is
refused (exit 2).  Hand-written documents without a spec, with closed-form modes, check the verifier
without the design code (a failing claim exits 1).  The tamper corpus is in test_tamper_damping_modal.py."""

import copy
import json
import math

import numpy as np
import pytest
from damping_reference import TASK_2LINK
from typer.testing import CliRunner

from impedance_synth.cli.app import app
from impedance_synth.core.errors import SpecError
from impedance_synth.methods import damping as spec_damping
from impedance_synth.methods import modal as spec_modal
from paths import PROBLEMS

runner = CliRunner()

TWO_DOF = {"name": "two_dof", "method": "damping", "M": [[2.0, 0.3], [0.3, 1.0]], "K": [[50, 5], [5, 20]],
           "xi": [0.3, 1.4]}


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def as_json(result) -> dict:
    return json.loads(json.dumps(result.to_dict()))


@pytest.fixture(scope="module")
def c1_doc():
    return as_json(spec_damping.solve_file(PROBLEMS / "coleman_panda_C1.yaml"))


@pytest.fixture(scope="module")
def modal_doc():
    return as_json(spec_modal.solve_file(PROBLEMS / "saldarriaga_panda_modal.yaml"))


def write(tmp_path, doc, name="result.json"):
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def claim(report, prefix):
    return next(c for c in report.claims if c.name.startswith(prefix))


# --------------------------------------------------------------------------- CLI: solve → verify
@pytest.mark.parametrize("problem", ["coleman_panda_C1", "coleman_panda_C8", "coleman_panda_C10",
                                     "coleman_panda_C11", "saldarriaga_panda_modal"])
def test_cli_solve_then_verify_exits_0(tmp_path, problem):
    res = run("solve", PROBLEMS / f"{problem}.yaml", "-o", tmp_path, "-q")
    assert res.exit_code == 0, res.output
    res = run("verify", tmp_path / f"{problem}.json")
    assert res.exit_code == 0, res.output
    assert "every claim holds" in res.output


def test_cli_tampered_damping_exits_2(tmp_path, c1_doc):
    doc = copy.deepcopy(c1_doc)
    doc["D"][1][1] *= 1.01                      # still symmetric positive definite, no longer the design
    res = run("verify", write(tmp_path, doc))
    assert res.exit_code == 2, res.output
    assert "result disagrees with its spec: D[2][2]: stored" in res.output
    assert "independent checks that fail as well: stored modes are the modes" in res.output
    report = spec_damping.independent_checks(doc)          # the second opinion catches it by itself
    assert not claim(report, "stored modes are the modes").holds
    assert not claim(report, "damping ratios").holds
    assert claim(report, "D symmetric positive definite").holds
    assert claim(report, "M is M(q*) of the spec").holds and claim(report, "K is the spec's").holds


def test_cli_tampered_zeta_exits_2(tmp_path, c1_doc):
    doc = copy.deepcopy(c1_doc)
    doc["modes"][3]["zeta"] = 0.99
    res = run("verify", write(tmp_path, doc))
    assert res.exit_code == 2, res.output
    assert "modes[4].zeta: stored 0.99, recomputed 0.99999" in res.output
    report = spec_damping.independent_checks(doc)
    assert not claim(report, "stored modes are the modes").holds
    assert claim(report, "damping ratios").holds      # the matrices themselves still give ζ = ξ


def test_cli_tampered_modal_results_exit_2(tmp_path, modal_doc):
    for change in ("zeta", "C_q", "study", "kind"):
        doc = copy.deepcopy(modal_doc)
        if change == "zeta":
            i = next(k for k, m in enumerate(doc["modes"]) if m["kind"] == "underdamped")
            doc["modes"][i]["zeta"] += 1e-4
            failing, field = "ζ, ω_n and kind", f"modes[{i + 1}].zeta"
        elif change == "C_q":
            doc["C_q"][2][2] *= 1.001
            failing, field = "eigenvalues of A", "C_q[3][3]"
        elif change == "kind":
            i = next(k for k, m in enumerate(doc["modes"]) if m["kind"] == "overdamped")
            doc["modes"][i]["kind"] = "underdamped"
            failing, field = "ζ, ω_n and kind", f"modes[{i + 1}].kind"
        else:
            doc["study"]["zeta"][2][40] += 1e-3
            failing, field = "study: modes", "study.zeta[3][41]"
        res = run("verify", write(tmp_path, doc, f"{change}.json"))
        assert res.exit_code == 2, (change, res.output)
        assert f"result disagrees with its spec: {field}: stored" in res.output, (change, res.output)
        assert not claim(spec_modal.independent_checks(doc), failing).holds, change


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.pop("D"), "missing field 'D'"),
    (lambda d: d.update(D=[[1.0, 0.0], [0.0, 1.0]]), "D: expected shape 7×7, got 2×2"),
    (lambda d: d.update(K="stiff"), "K must be a matrix of numbers"),
    (lambda d: d.update(xi=[1.0] * 6), "xi: expected shape 7, got 6"),
    (lambda d: d.update(modes=d["modes"][:3]), "modes must be a list of 7 modes"),
    (lambda d: d["modes"][0].update(zeta="one"), r"modes\[1\].zeta must be a number"),
    (lambda d: d["spec"].update(xi=-1), "result spec"),
])
def test_cli_malformed_damping_result_exits_2(tmp_path, c1_doc, edit, message):
    doc = copy.deepcopy(c1_doc)
    edit(doc)
    res = run("verify", write(tmp_path, doc))
    assert res.exit_code == 2, res.output
    with pytest.raises(SpecError, match=message):
        spec_damping.verify(doc)


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.pop("K_q"), "missing field 'K_q'"),
    (lambda d: d["modes"][0].update(kind="fast"), r"modes\[1\].kind must be underdamped"),
    (lambda d: d["modes"][0].update(eigenvalues=[[1.0, 0.0]]), r"eigenvalues: expected shape 2×2"),
    (lambda d: d["study"].update(values=d["study"]["values"][:5]), r"study: omega_n: expected shape 7×5, got 7×81"),
    (lambda d: d["study"].update(element=[[3, 9]]), r"study.element must be a list of \[row, col\] pairs"),
])
def test_cli_malformed_modal_result_exits_2(tmp_path, modal_doc, edit, message):
    doc = copy.deepcopy(modal_doc)
    edit(doc)
    res = run("verify", write(tmp_path, doc))
    assert res.exit_code == 2, res.output
    with pytest.raises(SpecError, match=message):
        spec_modal.verify(doc)


def test_cli_unreadable_files_and_options_exit_2(tmp_path, c1_doc):
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    assert run("verify", bad).exit_code == 2
    res = run("verify", write(tmp_path, c1_doc), "--gamma", "3")
    assert res.exit_code == 2 and "verify of method 'damping': unknown option(s) gamma" in res.output


# --------------------------------------------------------------------------- the verifier itself
def spring_doc(m, k, d, xi, approach="proposed"):
    """A hand-written damping result of n uncoupled mass-spring-dampers: ζ_i = d_i / (2√(k_i m_i))."""
    m, k, d, xi = (np.asarray(v, dtype=float) for v in (m, k, d, xi))
    zeta = d / (2 * np.sqrt(k * m))
    return {"method": "damping", "approach": approach, "M": np.diag(m).tolist(), "K": np.diag(k).tolist(),
            "D": np.diag(d).tolist(), "xi": xi.tolist(),
            "modes": [{"zeta": float(z), "omega_n": float(w)} for z, w in zip(zeta, np.sqrt(k / m))]}


def test_hand_written_closed_form_result():
    """m = (2, 0.5), k = (50, 8): D = diag(2ξ√(km)) gives ζ = ξ; the naive diag(2ξ√k) does not."""
    m, k, xi = [2.0, 0.5], [50.0, 8.0], [0.3, 1.0]
    d = 2 * np.array(xi) * np.sqrt(np.multiply(k, m))
    report = spec_damping.verify(spring_doc(m, k, d, xi))
    assert report.passed, [str(c) for c in report.claims]
    d_naive = 2 * np.array(xi) * np.sqrt(k)
    report = spec_damping.verify(spring_doc(m, k, d_naive, xi))   # its modes are stored truthfully
    assert claim(report, "stored modes are the modes").holds and not claim(report, "damping ratios").holds
    assert not report.passed
    report = spec_damping.verify(spring_doc(m, k, d_naive, xi, approach="naive"))
    assert report.passed and not claim(report, "damping ratios (not claimed").holds


def test_zeta_tolerance_boundary():
    """A stored ζ off by 0.1·MODES_TOL passes; by 10·MODES_TOL it fails (ξ = 0.3 mode)."""
    m, k, xi = [2.0, 0.5], [50.0, 8.0], [0.3, 1.0]
    d = 2 * np.array(xi) * np.sqrt(np.multiply(k, m))
    for factor, ok in ((0.1, True), (10.0, False)):
        doc = spring_doc(m, k, d, xi)
        doc["modes"][0]["zeta"] += factor * spec_damping.MODES_TOL
        assert claim(spec_damping.verify(doc), "stored modes are the modes").holds is ok


def test_d_not_positive_definite_fails():
    doc = spring_doc([1.0, 1.0], [4.0, 9.0], [2.0, 3.0], [0.5, 0.5])
    doc["D"] = [[2.0, 3.0], [3.0, 3.0]]                     # symmetric, eigenvalues of both signs
    assert not claim(spec_damping.verify(doc), "D symmetric positive definite").holds


def test_result_against_its_spec(c1_doc):
    """A stored spec with another pose (or stiffness) than the stored M (or K) is rejected (the fields
    named), and fails its independent claim."""
    doc = copy.deepcopy(c1_doc)
    doc["spec"]["q_star"] = [0.3] * 7
    with pytest.raises(SpecError, match=r"result disagrees with its spec: M\[1\]\[1\]: stored .*M is M\(q\*\)"):
        spec_damping.verify(doc)
    report = spec_damping.independent_checks(doc)
    assert not claim(report, "M is M(q*) of the spec").holds and claim(report, "K is the spec's").holds
    doc = copy.deepcopy(c1_doc)
    doc["spec"]["K"] = [80, 40, 80, 40, 80, 80, 21]
    with pytest.raises(SpecError, match=r"result disagrees with its spec: .*K\[7\]\[7\]: stored 20\.0, recomputed 21\.0"):
        spec_damping.verify(doc)
    assert not claim(spec_damping.independent_checks(doc), "K is the spec's").holds


def test_explicit_and_task_space_results_verify():
    doc = as_json(spec_damping.solve(TWO_DOF))
    assert spec_damping.verify(doc).passed
    doc = as_json(spec_damping.solve(TASK_2LINK))
    report = spec_damping.verify(doc)
    assert report.passed, [str(c) for c in report.claims]
    assert claim(report, "joint-space loop has the task modes").holds
    assert claim(report, "M is Λ(q*) of the spec").holds
    doc["task"]["D_q"][0][1] += 1.0
    doc["task"]["D_q"][1][0] += 1.0
    with pytest.raises(SpecError, match=r"task\.D_q\[1\]\[2\]: stored .*task\.D_q\[2\]\[1\]"):
        spec_damping.verify(doc)
    report = spec_damping.independent_checks(doc)
    assert not claim(report, "joint matrices").holds and not claim(report, "joint-space loop").holds


def test_hand_written_modal_result():
    """One joint, m = 2, k = 50, c = 3: ζ = c / (2√(km)) = 0.15, ω_n = 5; the second joint is a ZP mode."""
    m, k, c = 2.0, 50.0, 3.0
    zeta, w = c / (2 * math.sqrt(k * m)), math.sqrt(k / m)
    lam = w * (-zeta + 1j * math.sqrt(1 - zeta**2))
    doc = {"method": "modal", "M": [[m, 0.0], [0.0, 1.0]], "K_q": [[k, 0.0], [0.0, 0.0]],
           "C_q": [[c, 0.0], [0.0, 0.0]],
           "modes": [{"kind": "underdamped", "zeta": zeta, "omega_n": w,
                      "eigenvalues": [[lam.real, lam.imag], [lam.real, -lam.imag]]},
                     {"kind": "zero", "zeta": None, "omega_n": 0.0, "eigenvalues": [[0.0, 0.0], [0.0, 0.0]]}]}
    report = spec_modal.verify(doc)
    assert report.passed, [str(c) for c in report.claims]
    bad = copy.deepcopy(doc)
    bad["modes"][0]["omega_n"] = 5.001
    assert not claim(spec_modal.verify(bad), "ζ, ω_n and kind").holds
    bad = copy.deepcopy(doc)
    bad["modes"][1]["kind"] = "overdamped"
    bad["modes"][1]["zeta"] = 1.0
    assert not spec_modal.verify(bad).passed


def test_modal_study_positive_definiteness_rechecked(modal_doc):
    doc = copy.deepcopy(modal_doc)
    doc["study"]["positive_definite"] = [True] * len(doc["study"]["values"])   # past 2√(40·22) it is not
    with pytest.raises(SpecError, match=r"study\.positive_definite\[61\]: stored True, recomputed False"):
        spec_modal.verify(doc)
    report = spec_modal.independent_checks(doc)
    assert not claim(report, "study: stable and positive definite").holds
    assert claim(report, "study: modes at every value").holds
