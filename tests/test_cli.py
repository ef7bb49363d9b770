"""The command line: contract keys, exit codes, messages that name the field, no partial files."""

import json

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from impedance_synth.cli.app import app
from paths import ROOT
from two_link_reference import PAPER_GAINS

PAPER_K, PAPER_B = PAPER_GAINS[10.0]  # Larby & Forni §V-A, γ = 10

TWO_LINK = ROOT / "problems" / "larby_two_link_gamma10.yaml"
runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    res = run("solve", TWO_LINK, "-o", out)
    assert res.exit_code == 0, res.output
    return out / "larby_two_link_gamma10.json", res.output


def test_solve_writes_contract_keys(solved):
    path, output = solved
    doc = json.loads(path.read_text())
    assert doc["method"] == "hinf" and doc["name"] == "larby_two_link_gamma10"
    assert len(doc["gains"]["k"]) == 2 and len(doc["gains"]["b"]) == 2
    assert all(v > 0 for v in doc["gains"]["k"] + doc["gains"]["b"])
    assert doc["status"] == "optimal" and isinstance(doc["solver"], str)
    assert doc["gamma"] <= 10.0
    assert len(doc["poses"]) == 3
    for pose in doc["poses"]:
        assert set(pose) >= {"q", "z_c", "hinf_norm"}
        assert pose["hinf_norm"] <= doc["gamma"]
    assert doc["worst_hinf_norm"] == max(p["hinf_norm"] for p in doc["poses"])
    assert set(doc["timing"]) >= {"total_s", "solver_s"}
    assert doc["spec"]["name"] == "larby_two_link_gamma10" and doc["spec"]["gamma"] == 10.0
    # q_b* = (0, π/2) puts the end effector at r = (1, 1) (Larby & Forni §V-A)
    np.testing.assert_allclose(doc["poses"][1]["z_c"], [1.0, 1.0], atol=1e-12)
    # K = L Q⁻¹ recomputed from the stored certificate
    Q, L = np.array(doc["certificate"]["Q"]), np.array(doc["certificate"]["L"])
    np.testing.assert_allclose(L @ np.linalg.inv(Q), np.array(doc["gains"]["K"]), rtol=1e-8, atol=1e-8)
    for word in ("ee.x", "N/m", "N·s/m", "H∞ norm", "γ bound"):
        assert word in output


def test_verify_result(solved):
    res = run("verify", solved[0])
    assert res.exit_code == 0, res.output
    assert "every claim holds" in res.output


def test_verify_fails_on_tampered_certificate(solved, tmp_path):
    doc = json.loads(solved[0].read_text())
    doc["certificate"]["L"][0][0] *= 50.0  # K no longer matches, M̄ no longer negative
    bad = tmp_path / "tampered.json"
    bad.write_text(json.dumps(doc))
    res = run("verify", bad)
    assert res.exit_code == 2  # the stored gains and eigenvalues no longer follow from the certificate
    assert "gains.k[1]" in res.output


def test_verify_fails_when_gamma_below_true_norm(solved):
    doc = json.loads(solved[0].read_text())
    res = run("verify", solved[0], "--gamma", 0.5 * doc["worst_hinf_norm"])
    assert res.exit_code == 1


def test_verify_hand_written_gains(solved, tmp_path):
    spec = json.loads(solved[0].read_text())["spec"]
    hand = tmp_path / "paper_gains.yaml"
    # Larby & Forni §V-A, γ = 10
    hand.write_text(yaml.safe_dump({"spec": spec, "gains": {"k": list(PAPER_K), "b": list(PAPER_B)}, "gamma": 10.0}))
    res = run("verify", hand)
    assert res.exit_code == 0, res.output
    hand.write_text(yaml.safe_dump({"spec": spec, "gains": {"k": [PAPER_K[0], -1.0], "b": list(PAPER_B)}, "gamma": 10.0}))
    res = run("verify", hand)
    assert res.exit_code == 1


def test_verify_bad_files(tmp_path):
    f = tmp_path / "x.json"
    f.write_text("{not json")
    assert run("verify", f).exit_code == 2
    f.write_text(json.dumps({"gains": {"k": [1, 2], "b": [1, 2]}, "gamma": 1}))
    res = run("verify", f)
    assert res.exit_code == 2 and "spec" in res.output


def _write_spec(tmp_path, **changes):
    d = yaml.safe_load(TWO_LINK.read_text())
    d.update(changes)
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


@pytest.mark.parametrize("changes, words", [
    ({"poses": [[0.0, "pi/2 +"]]}, "poses"),
    ({"gamma": 0}, "gamma"),
    ({"robot": {"name": "planar_2link", "l1": -1.0}}, "robot.l1"),
    ({"operation_space": [{"type": "frame_position", "frame": "hand", "axes": ["x", "y"]}]}, "unknown frame 'hand'"),
    ({"poses": [[0.0, 0.0]], "pose_labels": ["straight"]}, "condition number"),
    ({"extra": 1}, "extra: unknown field"),
])
def test_bad_spec_exits_2_and_writes_nothing(tmp_path, changes, words):
    out = tmp_path / "out"
    res = run("solve", _write_spec(tmp_path, **changes), "-o", out)
    assert res.exit_code == 2, res.output
    assert words in res.output
    assert not out.exists() or not any(out.iterdir())


def test_infeasible_exits_1_and_writes_nothing(tmp_path):
    spec = _write_spec(tmp_path, gamma=1e-3, synthesis={"gain_limits": {"k_max": 1.0, "b_max": 1.0}})
    out = tmp_path / "out"
    res = run("solve", spec, "-o", out)
    assert res.exit_code == 1, res.output
    assert "infeasible" in res.output.lower()
    assert not out.exists() or not any(out.iterdir())


def test_missing_spec_file(tmp_path):
    res = run("solve", tmp_path / "none.yaml")
    assert res.exit_code == 2


def test_demo_prints_table():
    res = run("demo")
    assert res.exit_code == 0, res.output
    assert "larby_two_link_gamma10" in res.output and "every claim holds" in res.output


def test_problems_lists_paper_examples():
    res = run("problems")
    assert res.exit_code == 0
    assert "larby_iiwa14_gamma10.yaml" in res.output


def test_result_file_is_readable_by_others(solved):
    import os
    import stat

    mode = stat.S_IMODE(os.stat(solved[0]).st_mode)
    mask = os.umask(0)
    os.umask(mask)
    assert mode == 0o666 & ~mask
