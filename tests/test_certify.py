"""Workspace certification: regions, sampling, the checks at every pose, resume, cutting planes."""

import csv
import json

import control
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import impedance_synth.workflows.certify as cz
from impedance_synth.analysis.hinf_norm import closed_loop, hinf_norm, hinf_norm_hamiltonian
from impedance_synth.cli.app import app
from impedance_synth.core.errors import SpecError
from impedance_synth.opspace import linearize
from impedance_synth.opspace.batch import linearize_batch
from impedance_synth.robots import iiwa14, planar_2link
from impedance_synth.robots.ik import IK_TOL
from impedance_synth.methods.build import build_problem
from impedance_synth.methods.hinf import solve, verify
from impedance_synth.methods.schema import load_spec, parse_spec
from paths import PROBLEMS

runner = CliRunner()
#: another Dask cluster on this machine may hold the default HTTP port; ours then picks another
pytestmark = pytest.mark.filterwarnings("ignore:Port .* is already in use:UserWarning")


def _design(name):
    spec, base = load_spec(PROBLEMS / name)
    return solve(spec, base).to_dict()


@pytest.fixture(scope="module")
def two_link_10():
    return _design("larby_two_link_gamma10.yaml")


@pytest.fixture(scope="module")
def two_link_0p1():
    return _design("larby_two_link_gamma0p1.yaml")


def _plant(doc, q):
    spec = parse_spec(doc["spec"])
    pr = build_problem(spec)
    return linearize(pr.h_c, pr.h_d, q, spec.disturbance.W1, spec.disturbance.W2)


def _K(doc):
    return np.hstack([np.diag(doc["gains"]["k"]), np.diag(doc["gains"]["b"])])


# ------------------------------------------------------------------------------------ regions


def test_box_region_syntax():
    robot = planar_2link()
    q_ref = np.array([0.0, np.pi / 2])
    r = cz.parse_region("box:q1=-0.5..0.5,q2=pi/4..pi/2", robot, q_ref)
    np.testing.assert_allclose(r.lo, [-0.5, np.pi / 4])
    np.testing.assert_allclose(r.hi, [0.5, np.pi / 2])
    assert r.varying == [0, 1] and r.kind == "joints"
    r = cz.parse_region("box:joint2=1.0", robot, q_ref)  # by name; a value fixes the joint
    np.testing.assert_allclose(r.lo, [0.0, 1.0])  # q1 held at the design pose
    assert r.varying == []
    r = cz.parse_region("box:q1=limits", robot, q_ref)
    np.testing.assert_allclose([r.lo[0], r.hi[0]], [-2 * np.pi, 2 * np.pi])
    lim = cz.parse_region(None, robot, q_ref)
    np.testing.assert_allclose(lim.lo, robot.lower_limits)
    np.testing.assert_allclose(lim.hi, robot.upper_limits)


def test_region_file_equals_text(tmp_path):
    robot = iiwa14()
    q_ref = np.array([0, 0.5, 0, -1.5708, 0, -0.5, 0])
    f = tmp_path / "r.yaml"
    f.write_text(yaml.safe_dump({"box": {"q2": [0.3, 0.7], "q4": "limits", "q6": -0.4}}))
    a = cz.parse_region(f, robot, q_ref)
    b = cz.parse_region("box:q2=0.3..0.7,q4=limits,q6=-0.4", robot, q_ref)
    np.testing.assert_array_equal(a.lo, b.lo)
    np.testing.assert_array_equal(a.hi, b.hi)
    assert a.lo[3] == pytest.approx(-2.0943951023931953)  # the URDF's limit of joint 4
    e = cz.parse_region("ee:x=0.5..0.7,z=0.5", robot, q_ref, default_frame="iiwa_link_ee")
    p_ref = robot.frame_position(q_ref, "iiwa_link_ee")
    np.testing.assert_allclose(e.lo, [0.5, p_ref[1], 0.5])
    np.testing.assert_allclose(e.hi, [0.7, p_ref[1], 0.5])
    assert e.frame == "iiwa_link_ee" and e.varying == [0]


@pytest.mark.parametrize("text, match", [
    ("box:q2=-3..3", r"q2 \(joint 2, iiwa_joint_2\) = -3\.\.3 leaves the joint limits"),
    ("box:q9=0..1", "out of range"),
    ("box:elbow=0..1", "unknown joint 'elbow'"),
    ("box:q1=1..0", "lower bound 1 above upper bound 0"),
    ("box:q1", "must read NAME=lo..hi"),
    ("box:q1=a..b", "not a number or expression"),
    ("ee:w=0..1", "ee coordinates are x, y, z"),
    ("sphere:r=1", "expected 'limits'"),
])
def test_bad_regions_are_named(text, match):
    with pytest.raises(SpecError, match=match):
        cz.parse_region(text, iiwa14(), np.zeros(7), default_frame="iiwa_link_ee")


def test_sampling_is_seeded_and_in_the_box():
    robot = planar_2link()
    r = cz.parse_region("box:q1=-0.5..0.5,q2=0.2..1.5", robot, np.zeros(2))
    a = cz.sample_region(r, 500, seed=7)
    assert a.shape == (500, 2) and np.all(a >= r.lo) and np.all(a <= r.hi)
    np.testing.assert_array_equal(cz.sample_region(r, 500, seed=7), a)
    np.testing.assert_array_equal(cz.sample_region(r, 200, seed=7), a[:200])  # a prefix of a larger sample
    assert not np.array_equal(cz.sample_region(r, 500, seed=8), a)
    g = cz.sample_region(r, 400, grid=True)
    assert g.shape == (400, 2)
    np.testing.assert_allclose(np.unique(g[:, 0]), np.linspace(-0.5, 0.5, 20))
    assert cz.sample_region(r, 401, grid=True).shape == (441, 2)  # ⌈√401⌉ = 21 per axis


# ------------------------------------------------------------------------------------ checks


def test_checks_agree_with_independent_computations(two_link_10):
    """Norms against analysis.hinf_norm (python-control) and a Hamiltonian iteration, ζ against control.damp."""
    doc = two_link_10
    spec = parse_spec(doc["spec"])
    pr = build_problem(spec)
    rng = np.random.default_rng(2)
    poses = np.column_stack([rng.uniform(-1.5, 1.5, 30), rng.uniform(0.1, 3.0, 30)])
    batch = linearize_batch(pr.h_c, pr.h_d, poses, spec.disturbance.W1, spec.disturbance.W2)
    res = cz.certify_poses(batch, doc["gains"]["k"], doc["gains"]["b"], doc["gamma"])
    K = _K(doc)
    for i, q in enumerate(poses):
        plant = linearize(pr.h_c, pr.h_d, q, spec.disturbance.W1, spec.disturbance.W2)
        assert res["hinf_norm"][i] == hinf_norm(plant, K)  # the same SLICOT call
        sys = closed_loop(plant, K)
        assert res["hinf_norm"][i] == pytest.approx(hinf_norm_hamiltonian(sys.A, sys.B, sys.C), rel=1e-6)
        _, zeta, poles = control.damp(sys, doprint=False)
        assert res["min_damping_ratio"][i] == pytest.approx(np.min(zeta), rel=1e-9)
        assert res["max_real_pole"][i] == pytest.approx(np.max(poles.real), rel=1e-9)
    assert np.all(res["stable"]) and np.all(res["passive"])
    np.testing.assert_array_equal(res["passed"], res["hinf_norm"] <= doc["gamma"])


def test_design_poses_reproduce_the_result(two_link_10):
    """At its own poses the design's norms are those that solve reported."""
    spec = parse_spec(two_link_10["spec"])
    pr = build_problem(spec)
    batch = linearize_batch(pr.h_c, pr.h_d, spec.poses, spec.disturbance.W1, spec.disturbance.W2)
    res = cz.certify_poses(batch, two_link_10["gains"]["k"], two_link_10["gains"]["b"], two_link_10["gamma"])
    np.testing.assert_allclose(res["hinf_norm"], [p["hinf_norm"] for p in two_link_10["poses"]], rtol=1e-12)
    assert np.all(res["passed"])


def test_non_positive_gain_is_not_passive(two_link_10):
    spec = parse_spec(two_link_10["spec"])
    pr = build_problem(spec)
    batch = linearize_batch(pr.h_c, pr.h_d, spec.poses, spec.disturbance.W1, spec.disturbance.W2)
    k = list(two_link_10["gains"]["k"])
    k[0] = -k[0]
    res = cz.certify_poses(batch, k, two_link_10["gains"]["b"], two_link_10["gamma"])
    assert not np.any(res["passive"]) and not np.any(res["passed"])
    assert not np.any(res["stable"])  # a negative spring: an unstable closed loop, infinite norm
    assert np.all(np.isinf(res["hinf_norm"]))


def test_region_through_the_singularity_is_reported(client, tmp_path, two_link_10):
    """q2 = 0 (arm stretched) is in the box: those poses are reported singular, their neighbours fail."""
    rep = cz.certify(two_link_10, "box:q1=-1.5..1.5,q2=-0.04..0.04", 441, grid=True, out_dir=tmp_path,
                     client=client, progress=False)
    c = rep.counts
    assert not rep.passed
    assert c["singular"] == 21  # the grid's q2 = 0 column, one pose per q1
    assert all(abs(r["q"][1]) < 1e-12 for r in rep.records if r["status"] == "singular")
    assert c["pass"] + c["fail"] + c["singular"] == 441 == len(rep.records)  # nothing dropped
    assert c["fail"] > 0 and c["near_singular"] >= c["singular"]
    worst = rep.worst
    assert worst["status"] == "fail" and abs(worst["q"][1]) <= 0.004 + 1e-12  # next to the singularity
    # independently: linearise the worst pose and compute its norm with python-control
    assert hinf_norm(_plant(two_link_10, worst["q"]), _K(two_link_10)) == pytest.approx(worst["hinf_norm"])
    assert worst["hinf_norm"] > two_link_10["gamma"]
    report = json.loads((tmp_path / "larby_two_link_gamma10.certify.json").read_text())
    assert report["passed"] is False and report["counts"]["singular"] == 21
    assert report["worst"]["index"] == worst["index"]
    assert report["failing"][0]["status"] == "fail" and report["near_singular"]
    rows = list(csv.DictReader((tmp_path / "larby_two_link_gamma10.certify.csv").open()))
    assert len(rows) == 441 and sum(r["status"] == "singular" for r in rows) == 21
    assert (tmp_path / "larby_two_link_gamma10.certify.png").stat().st_size > 0


def test_ee_region_and_unreachable_targets(client, tmp_path, two_link_10):
    """End-effector positions by IK; targets beyond the 2 m reach are reported, not dropped."""
    rep = cz.certify(two_link_10, "ee:x=1.0..2.4,y=0.2..0.6", 40, out_dir=tmp_path, client=client, progress=False)
    assert len(rep.records) == 40
    robot = planar_2link()
    for r in rep.records:
        reach = np.hypot(*r["target"][:2])
        if r["status"] == "ik_failed":
            assert reach > 2.0 - 1e-6 and r["ik_error"] > IK_TOL
        else:
            assert reach < 2.0
            np.testing.assert_allclose(robot.frame_position(r["q"], "ee"), r["target"], atol=IK_TOL)
    assert 0 < rep.counts["ik_failed"] < 40


def test_interrupted_certification_resumes_by_chunk(client, wait_idle, tmp_path, two_link_0p1, monkeypatch):
    class Killed(Exception):
        pass

    got = []

    def kill_after_two(line):
        got.append(line["key"])
        if len(got) == 2:
            raise Killed

    kw = dict(region="box:q1=-1..1,q2=0.3..2.8", n=300, chunk=50, out_dir=tmp_path, client=client, progress=False)
    with pytest.raises(Killed):
        cz.certify(two_link_0p1, on_chunk=kill_after_two, **kw)
    record = tmp_path / "larby_two_link_gamma0p1.certify.jsonl"
    assert [json.loads(x)["key"] for x in record.read_text().splitlines()] == got

    wait_idle()

    import impedance_synth.opspace.batch as batch_module

    linearised = []  # the worker thread looks the function up in its module at run time
    orig = batch_module.linearize_batch

    def counting(h_c, h_d, poses, *a, **k):
        linearised.append(len(poses))
        return orig(h_c, h_d, poses, *a, **k)

    monkeypatch.setattr(batch_module, "linearize_batch", counting)
    rep = cz.certify(two_link_0p1, **kw)
    assert linearised == [50] * 4  # 6 chunks of 50, 2 finished before: no pose computed twice
    lines = [json.loads(x) for x in record.read_text().splitlines()]
    assert len(lines) == len({x["key"] for x in lines}) == 6
    assert [r["index"] for r in rep.records] == list(range(1, 301))
    # the resumed sample is the uninterrupted one
    fresh = cz.certify(two_link_0p1, **{**kw, "out_dir": tmp_path / "fresh"})
    assert [r["hinf_norm"] for r in fresh.records] == [r["hinf_norm"] for r in rep.records]


def test_cutting_planes_converge(client, tmp_path, two_link_0p1):
    """The γ = 0.1 design fails near q2 = 3 in this box; adding that pose and re-solving fixes it."""
    rep = cz.certify(two_link_0p1, "box:q1=-1.5..1.5,q2=0.1..3.0", 60, out_dir=tmp_path, client=client,
                     progress=False, resynthesize=True, max_rounds=4)
    first, last = rep.rounds[0], rep.rounds[-1]
    assert first["n_fail"] > 0 and last["n_fail"] == 0 and rep.passed
    assert 2 <= len(rep.rounds) <= 4
    assert last["n_poses_in_spec"] == 3 + sum(len(r["added"]) for r in rep.rounds)
    final = json.loads((tmp_path / last["design_file"]).read_text())
    assert final["spec"]["poses"][3] == first["added"][0]
    assert verify(final).passed  # the new design, re-verified from its file
    K = _K(final)
    for q in first["added"]:  # the poses that failed now meet γ, computed independently
        assert hinf_norm(_plant(final, q), K) <= 0.1
    # the original design really failed there
    assert hinf_norm(_plant(two_link_0p1, first["added"][0]), _K(two_link_0p1)) > 0.1


def test_cli_certify(cluster, tmp_path, two_link_10):
    res_path = tmp_path / "design.json"
    res_path.write_text(json.dumps(two_link_10))
    out = tmp_path / "out"
    ok = runner.invoke(app, ["certify", str(res_path), "--region", "box:q1=-0.5..0.5,q2=1.0..2.0", "-n", "30",
                             "-o", str(out), "--scheduler", cluster.scheduler_address, "-q"])
    assert ok.exit_code == 0, ok.output
    assert "CERTIFIED" in ok.output and (out / "larby_two_link_gamma10.certify.json").exists()
    assert "continuous-time controller only" in ok.output  # the spec has no synthesis.control_rate
    bad = runner.invoke(app, ["certify", str(res_path), "--region", "box:q1=-0.5..0.5,q2=-0.1..0.1", "--grid",
                              "-n", "25", "-o", str(out), "--scheduler", cluster.scheduler_address, "-q"])
    assert bad.exit_code == 1 and "singular" in bad.output and "worst pose" in bad.output
    wrong = runner.invoke(app, ["certify", str(res_path), "--region", "box:q7=0..1", "-o", str(tmp_path / "none")])
    assert wrong.exit_code == 2 and "joint number 7 out of range" in wrong.output
    assert not (tmp_path / "none").exists()
