"""``method: flexible``: specs, results, the CLI (Donaire et al. §IV-A and §IV-B problems)."""

import json

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from impedance_synth.cli.app import app
from impedance_synth.core.errors import SpecError
from impedance_synth.methods import flexible as fx
from impedance_synth.methods.flexible import method as fx_method
from impedance_synth.methods.registry import method_module
from paths import ROOT

ONE_DOF = ROOT / "problems" / "donaire_1dof.yaml"
SEVEN_DOF = ROOT / "problems" / "donaire_7dof.yaml"
CONTRACT = ("method", "K_F", "K_G", "K_H", "J_e", "K_e", "D_e", "passive", "passivity_margin")
runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def base() -> dict:
    return yaml.safe_load(ONE_DOF.read_text())


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    res = run("solve", ONE_DOF, "-o", out)
    assert res.exit_code == 0, res.output
    return out / "donaire_1dof.json", res.output


def test_method_registered():
    assert method_module("flexible") is fx_method
    assert fx_method.solve is fx.solve and fx_method.verify is fx.verify


def test_cli_solve_writes_the_contract_keys(solved):
    path, output = solved
    doc = json.loads(path.read_text())
    for key in CONTRACT:
        assert key in doc, key
    assert doc["method"] == "flexible" and doc["passive"] is True
    for key in ("K_F", "K_G", "K_H", "J_e", "K_e", "D_e"):
        assert isinstance(doc[key], list) and isinstance(doc[key][0], list), key
    # §IV-A with K_F = 0.9, K_G = 4, by (25)–(27) and K_H = K_F + K_G + 1 written out
    assert doc["K_F"] == [[0.9]] and doc["K_G"] == [[4.0]]
    assert doc["K_H"][0][0] == pytest.approx(5.9, rel=1e-14)
    assert doc["J_e"][0][0] == pytest.approx((3.0 - 0.9 * 3.0) / 5.9, rel=1e-14)
    assert doc["K_e"][0][0] == pytest.approx(1e6 / 3.0 * (3.0 - 0.9 * 3.0), rel=1e-14)
    assert doc["D_e"][0][0] == pytest.approx(1.0 / 3.0 * (3.0 - 0.9 * 3.0), rel=1e-14)
    assert doc["passivity_margin"] == pytest.approx(min(1 - 0.9, 1 + 0.9 + 4.0), rel=1e-12)
    assert doc["verification"]["passed"] is True
    assert "passive" in output and "wrote" in output


def test_cli_result_verifies_and_a_tampered_one_does_not(solved, tmp_path):
    path, _ = solved
    res = run("verify", path)
    assert res.exit_code == 0, res.output
    doc = json.loads(path.read_text())
    doc["K_F"] = [[1.2]]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    res = run("verify", bad)
    # a stored number that its spec does not give is a malformed file (exit 2), named with both values
    assert res.exit_code == 2
    assert "result disagrees with its spec: K_F[1][1]: stored 1.2, recomputed 0.9" in res.output


def test_cases_reproduce_figs_4_to_6(solved):
    """The nine pairs of §IV-A are passive (−1 < K_F < J/M) and approach (4) as K_F and K_G grow."""
    doc = json.loads(solved[0].read_text())
    err = {(c["K_F"][0][0], c["K_G"][0][0]): c["target_error"] for c in doc["cases"]}
    assert len(err) == 9 and all(c["passive"] and c["agree"] for c in doc["cases"])
    for kg in (0.0, 1.0, 4.0):
        assert err[(-0.9, kg)] > err[(0.0, kg)] > err[(0.9, kg)]
    for kf in (-0.9, 0.0, 0.9):
        assert err[(kf, 0.0)] > err[(kf, 1.0)] > err[(kf, 4.0)]
    tr = doc["time_response"]
    assert tr["kind"] == "linear step response"
    # 1 N on the link: the static deflection is 1/K_φ plus the joint's 1/K_e (series springs)
    assert tr["runs"][0]["q_final"] == pytest.approx(1 / 100.0 + 1 / doc["K_e"][0][0], rel=1e-3)
    assert tr["target"]["q_final"] == pytest.approx(1 / 100.0, rel=1e-3)


@pytest.mark.parametrize("change, match", [
    (lambda d: d["robot"].update(K=-1.0), r"robot: K must be positive definite"),
    (lambda d: d["robot"].update(J="3 kg"), r"robot.J"),
    (lambda d: d["design"].update(K_X=1.0), r"design.K_X: unknown field"),
    (lambda d: d.pop("design"), r"design: missing field"),
    (lambda d: d["design"].update(J_e=0.1), r"design: .*either the gains K_F, K_G or the shaped"),
    (lambda d: d["robot"].update(link={"name": "point_mass"}), r"robot.link.mass: missing field"),
    (lambda d: d["robot"].update(link={"name": "point_mass", "mass": -3}), r"robot.link.mass: .*positive"),
    (lambda d: d["robot"].update(link="ur5"), r"robot.link.name"),
    (lambda d: d["outer_loop"].update(K_phi=[1.0, 2.0]), r"outer_loop.K_phi: expected one number"),
    (lambda d: d["cases"].append({"K_F": 0.1, "J_e": 1.0}), r"cases\[10\]: .*not both"),
    (lambda d: d.update(pose=[0.0, 1.0]), r"pose: expected 1 joint values"),
])
def test_bad_specs_name_the_field(change, match):
    d = base()
    change(d)
    with pytest.raises(SpecError, match=match):
        fx.solve(d, simulate=False)


def test_d_e_not_symmetric_rejected():
    d = {"name": "t", "method": "flexible",
         "robot": {"link": {"name": "planar_2link"}, "J": [0.5, 0.3], "K": [1e3, 2e3], "D": [1.0, 5.0]},
         "pose": [0.0, 1.0], "gravity": False,
         "design": {"J_e": [0.1, 0.1], "K_e": [[1e3, 300.0], [300.0, 2e3]]}}
    with pytest.raises(SpecError, match=r"design: D_e = D K⁻¹ K_e must be symmetric"):
        fx.solve(d)


def test_cli_bad_spec_exits_2_naming_the_field(tmp_path):
    d = base()
    d["robot"]["K"] = [[1.0, 2.0], [3.0, 4.0]]
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(d))
    res = run("solve", bad, "-o", tmp_path / "out")
    assert res.exit_code == 2
    assert "robot.K: expected an 1×1 matrix" in res.output
    assert not (tmp_path / "out").exists()


def test_non_passive_design_exits_1(tmp_path):
    d = base()
    d["design"] = {"K_F": 1.0001, "K_G": 0.0}   # just above J/M = 1
    d["cases"] = []
    path = tmp_path / "np.yaml"
    path.write_text(yaml.safe_dump(d))
    res = run("solve", path, "-o", tmp_path)
    assert res.exit_code == 1
    doc = json.loads((tmp_path / "donaire_1dof.json").read_text())
    assert doc["passive"] is False and doc["passivity_margin"] < 0
    assert "unstable" in doc["time_response"]["skipped"]


def test_solve_file_rejects_unknown_options():
    r = fx.solve_file(ONE_DOF, solver=None, simulate=False)
    assert r.passed and r.name == "donaire_1dof" and r.time_response is None
    with pytest.raises(SpecError, match=r"solve_file of method 'flexible': unknown option\(s\) colour"):
        fx.solve_file(ONE_DOF, simulate=False, colour="red")


def test_shaped_design_and_relative_factors():
    d = base()
    d["design"] = {"J_e_over_J": 0.1, "K_e_over_K": 0.5}
    r = fx.solve(d, simulate=False)
    assert r.design.J_e[0, 0] == pytest.approx(0.3) and r.design.K_e[0, 0] == pytest.approx(5e5)
    # (13): K_F = −J K⁻¹ (K_e − K) M⁻¹ = −3/1e6 · (−5e5)/3 = 0.5
    assert r.design.K_F[0, 0] == pytest.approx(0.5, rel=1e-12)
    assert r.passed


def test_seven_dof_problem():
    """§IV-B on the iiwa 14: K_e = 2K gives K_F(q*) = −J M(q*)⁻¹ by (13), D = 0 gives D_e = 0."""
    r = fx.solve_file(SEVEN_DOF, simulate=False)
    spec = yaml.safe_load(SEVEN_DOF.read_text())
    J = np.diag(spec["robot"]["J"])
    K = np.diag([float(k) for k in spec["robot"]["K"]])
    from impedance_synth.robots import iiwa14

    Mq = iiwa14().mass_matrix(spec["pose"])
    np.testing.assert_allclose(r.design.K_F, -J @ np.linalg.inv(Mq), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(r.design.K_e, 2 * K)
    np.testing.assert_allclose(r.design.J_e, 0.1 * J)
    assert np.all(r.design.D_e == 0)
    assert r.passive and r.passed
    names = {c.name: c for c in r.claims}
    assert names["frequency test and KYP LMI agree"].holds
    assert any("∂g/∂q" in n for n in r.notes)


@pytest.mark.slow
def test_seven_dof_time_response_short():
    """Fig. 8 in miniature: a 10 N·m step on joint 2; the smaller J_e follows (45) more closely."""
    d = yaml.safe_load(SEVEN_DOF.read_text())
    d["simulation"] = {"t_final": 0.3, "step": {"joint": 2, "value": 10.0}, "J_e_over_J": [1.0], "n_samples": 151}
    r = fx.solve(d, base_dir=SEVEN_DOF.parent)
    runs = {x["label"]: x for x in r.time_response["runs"]}
    assert runs["design"]["max_error"] < 0.8 * runs["J_e = 1 J"]["max_error"]
    # the static deflection 10/K_θ = 0.01 rad is reached within the spring K_e = 2K in series
    assert abs(runs["design"]["q_final"] - r.poses[0].q[1] - 0.01) < 1e-3
