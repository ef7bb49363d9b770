"""Certification of damping (Coleman et al.) and modal (Saldarriaga et al.) designs over regions.

References: at q* the design's ξ (Coleman et al. Proposition 1) and its predicted ω_n; away from
q* the eigenvalues of the nonlinear closed loop linearised by central differences of Pinocchio's
forward dynamics (`methods.damping.model.linearise_robot`), and the underdamped modes of a second
algorithm (`design.modal.modal_analysis`, whose split of real roots into overdamped modes certify
shares: tests/test_certify_pairing.py compares those too); closed-form modes of decoupled toy
systems.
"""

import json

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment
from typer.testing import CliRunner

import impedance_synth as isx
import impedance_synth.workflows.certify as cz
import impedance_synth.workflows.certify.modes as modes_module
from impedance_synth.cli.app import app
from impedance_synth.core.errors import SpecError
from impedance_synth.design.modal import modal_analysis
from impedance_synth.methods.damping import solve as solve_damping
from impedance_synth.methods.damping import solve_file as solve_damping_file
from impedance_synth.methods.damping.model import linearise_robot
from impedance_synth.methods.modal import solve_file as solve_modal_file
from impedance_synth.opspace.plant import state_matrix
from impedance_synth.robots import panda
from paths import PROBLEMS

runner = CliRunner()
pytestmark = pytest.mark.filterwarnings("ignore:Port .* is already in use:UserWarning")

#: A UR5 with a Cartesian position task and the wrist joints (Coleman et al. Remark 2), ξ = 1.
UR5_TASK = {"name": "ur5_task", "method": "damping", "robot": {"example_robot_data": "ur5"},
            "q_star": [0, "-pi/2", "pi/2", "-pi/2", "-pi/2", 0], "space": "task",
            "task": [{"type": "frame_position", "frame": "tool0"}, {"type": "joints", "joints": [4, 5, 6]}],
            "K": [2000, 2000, 2000, 20, 20, 20], "xi": 1.0}


@pytest.fixture(scope="module")
def c1():
    return solve_damping_file(PROBLEMS / "coleman_panda_C1.yaml").to_dict()


@pytest.fixture(scope="module")
def c4():
    return solve_damping_file(PROBLEMS / "coleman_panda_C4.yaml").to_dict()


@pytest.fixture(scope="module")
def ur5():
    return solve_damping(UR5_TASK).to_dict()


@pytest.fixture(scope="module")
def circle():
    return solve_modal_file(PROBLEMS / "saldarriaga_panda_circle.yaml").to_dict()


def _roots(zeta, omega):
    """The roots ω(−ζ ± √(ζ² − 1)) of the modes (ζ_i, ω_i)."""
    out = []
    for z, w in zip(zeta, omega):
        d = np.sqrt(complex(z * z - 1.0))
        out += [w * (-z + d), w * (-z - d)]
    return np.array(out)


def _same_roots(a, b, atol):
    cost = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(cost)
    return float(np.max(cost[r, c])) <= atol


# ------------------------------------------------------------------------------ modes of a pose
def test_modes_of_decoupled_systems_are_closed_form():
    """M q̈ + D q̇ + K q = 0 with diagonal M, K, D: mode i has ω = √(k/m), ζ = d / (2√(k m))."""
    M, K, D = np.diag([1.0, 2.0]), np.diag([1.0, 200.0]), np.diag([3.0, 60.0])  # both ζ = 1.5
    lam = np.linalg.eigvals(state_matrix(M, K, D))
    assert np.sum(lam.imag == 0) == 4  # roots −0.38, −2.62 and −3.82, −26.2
    got, pairing = modes_module.pose_modes(lam, M, K, D)
    assert pairing == "continuation" and [m["kind"] for m in got] == ["overdamped", "overdamped"]
    np.testing.assert_allclose([m["omega_n"] for m in got], [10.0, 1.0], rtol=1e-12)
    np.testing.assert_allclose([m["zeta"] for m in got], [1.5, 1.5], rtol=1e-12)
    # an undamped mode, and a direction with neither stiffness nor damping
    M, K, D = np.eye(3), np.diag([4.0, 1.0, 0.0]), np.diag([0.4, 0.0, 0.0])
    lam = np.linalg.eigvals(state_matrix(M, K, D))
    got, _ = modes_module.pose_modes(lam, M, K, D)
    assert [m["kind"] for m in got] == ["underdamped", "undamped", "zero"]
    np.testing.assert_allclose([got[0]["omega_n"], got[0]["zeta"]], [2.0, 0.4 / 4.0], rtol=1e-12)
    assert got[1]["omega_n"] == pytest.approx(1.0) and abs(got[1]["zeta"]) <= modes_module.UNDAMPED_ZETA


# ------------------------------------------------------------------------------ damping designs
@pytest.mark.parametrize("case", ["c1", "c4"])
def test_at_q_star_zeta_is_the_design_xi(client, tmp_path, case, request):
    """C1 (ξ = 1, critically damped) and C4 (ξ_i from 0.5 to 1.5, one per mode) at q* itself."""
    doc = request.getfixturevalue(case)
    rep = cz.certify(doc, "box:q1=0.25", 1, out_dir=tmp_path, client=client, progress=False)
    (r,) = rep.records
    assert r["q"] == [0.25] * 7 and r["status"] == "pass" and rep.passed
    np.testing.assert_allclose(r["zeta"], np.atleast_1d(doc["xi"]) * np.ones(7), atol=1e-6)
    assert r["max_zeta_error"] <= 1e-6 and r["n_zero_modes"] == 0
    predicted = [m["omega_n"] for m in doc["predicted_modes"]]  # the design's order: decreasing ω_n
    np.testing.assert_allclose(r["omega_n"], predicted, rtol=1e-6)
    report = json.loads((tmp_path / f"{doc['name']}.certify.json").read_text())
    assert report["passed"] and report["method"] == "damping" and report["worst"]["index"] == 1


def test_drift_around_q_star_names_the_worst_pose(client, tmp_path, c1):
    rep = cz.certify(c1, "box:q2=-0.25..0.75,q6=0..0.75", 24, out_dir=tmp_path, client=client, progress=False)
    robot = panda()
    K, D = np.array(c1["K"]), np.array(c1["D"])
    for r in rep.records:
        q = np.array(r["q"])
        # the nonlinear closed loop with its set point at q, linearised by finite differences
        lam = np.linalg.eigvals(linearise_robot(robot, q, lambda qq, q=q: K @ (qq - q), D))
        assert _same_roots(lam, _roots(r["zeta"], r["omega_n"]), atol=1e-3 * max(r["omega_n"]))
        with np.errstate(invalid="ignore"):
            fd_min = float(np.min(np.minimum(1.0, -lam.real / np.abs(lam))))
        if fd_min < 0.999:  # the least damped mode is oscillatory: its ζ does not depend on any pairing
            assert r["min_damping_ratio"] == pytest.approx(fd_min, abs=1e-5)
        # the underdamped modes against a second algorithm's
        ours = sorted((w, z) for w, z, k in zip(r["omega_n"], r["zeta"], r["kinds"])
                      if k == "underdamped" and z < 0.999)
        theirs = sorted((m.omega_n, m.zeta) for m in modal_analysis(robot.mass_matrix(q), K, D).modes
                        if m.eigenvalues[0].imag != 0 and m.zeta < 0.999)
        np.testing.assert_allclose(np.array(ours).reshape(-1, 2), np.array(theirs).reshape(-1, 2), rtol=1e-7)
    w = rep.worst
    assert w["index"] == 1 + int(np.argmax([r["max_zeta_error"] for r in rep.records]))
    assert w["max_zeta_error"] > 0.1 and not rep.passed and w["status"] == "fail"
    # the worst mode's two roots are eigenvalues of the finite-difference linearisation at the worst pose
    q_w = np.array(w["q"])
    lam = np.linalg.eigvals(linearise_robot(robot, q_w, lambda qq: K @ (qq - q_w), D))
    i = w["worst_mode"] - 1
    for root in _roots([w["zeta"][i]], [w["omega_n"][i]]):
        assert np.min(np.abs(lam - root)) <= 1e-4 * w["omega_n"][i]
    assert abs(w["zeta"][i] - 1.0) == pytest.approx(w["max_zeta_error"], rel=1e-12)
    assert f"worst pose {w['index']}: q = " in rep.summary()
    d = rep.drift
    assert d["zeta_min"] < 1.0 - 0.1 < 1.0 + 0.1 < d["zeta_max"]  # ξ = 1 drifts both ways
    assert d["zeta_min"] == rep.least_damped["min_damping_ratio"]
    rows = (tmp_path / "coleman_panda_C1.certify.csv").read_text().splitlines()
    assert len(rows) == 25 and "zeta_7" in rows[0] and (tmp_path / "coleman_panda_C1.certify.png").exists()


def test_task_space_design_over_an_ee_region(client, tmp_path, ur5):
    """A UR5 task-space design: K_q = J(q)ᵀK_x J(q), D_q = J(q)ᵀD_x J(q) at each pose reached by IK."""
    rep = cz.certify(ur5, "ee:x=-0.1..0.1,z=-0.05..0.05", 8, out_dir=tmp_path, client=client, progress=False)
    assert rep.region.frame == "tool0" and rep.counts["ik_failed"] == 0
    from impedance_synth.methods.build import build_robot
    from impedance_synth.methods.damping.schema import parse_spec
    from impedance_synth.opspace import build_map

    spec = parse_spec(ur5["spec"])
    robot = build_robot(spec.robot)
    h = build_map(robot, [c.model_dump() for c in spec.task])
    K, D = np.array(ur5["K"]), np.array(ur5["D"])
    for r in rep.records:
        q = np.array(r["q"])
        np.testing.assert_allclose(h.value(q)[:3], r["target"], atol=1e-6)
        x_w = h.value(q)

        def gradient(qq):
            return h.jacobian(qq).T @ (K @ (h.value(qq) - x_w))

        def damping(qq, qd):
            Jq = h.jacobian(qq)
            return Jq.T @ (D @ (Jq @ qd))

        lam = np.linalg.eigvals(linearise_robot(robot, q, gradient, damping))
        assert _same_roots(lam, _roots(r["zeta"], r["omega_n"]), atol=1e-3 * max(r["omega_n"]))
    w = rep.worst
    assert w["max_zeta_error"] == max(r["max_zeta_error"] for r in rep.records) > 0.1  # ξ = 1 drifts
    # at q* itself it holds
    at = cz.certify(ur5, "box:q1=0", 1, out_dir=tmp_path / "at", client=client, progress=False)
    assert at.passed and at.records[0]["max_zeta_error"] <= 1e-6


# ------------------------------------------------------------------------------ modal designs
def test_modal_design_certifies(client, tmp_path, circle):
    """Saldarriaga's Panda: at its pose the modal table; nearby, the mapping at each pose; one ZP mode."""
    at = cz.certify(circle, "box:q1=0", 1, out_dir=tmp_path, client=client, progress=False)
    (r,) = at.records
    table = sorted((m for m in circle["modes"] if m["kind"] != "zero"), key=lambda m: -m["omega_n"])
    np.testing.assert_allclose(r["zeta"], [m["zeta"] for m in table], rtol=1e-9)
    np.testing.assert_allclose(r["omega_n"], [m["omega_n"] for m in table], rtol=1e-9)
    assert r["n_zero_modes"] == 1 == at.n_zero and at.passed and "zero mode" in at.meaning
    rep = cz.certify(circle, "box:q2=-0.82..-0.75,q4=-2.39..-2.32", 9, grid=True, out_dir=tmp_path / "box",
                     client=client, progress=False)
    robot = panda()
    K_C, C_C = np.array(circle["K_C"]), np.array(circle["C_C"])
    for r in rep.records:
        J = robot.frame_jacobian(r["q"], "panda_hand_tcp")
        an = modal_analysis(robot.mass_matrix(r["q"]), J.T @ K_C @ J, J.T @ C_C @ J)
        roots = np.concatenate([m.eigenvalues for m in an.modes if m.kind != "zero"])
        assert _same_roots(roots, _roots(r["zeta"], r["omega_n"]), atol=1e-9 * max(r["omega_n"]))
        ours = sorted((w, z) for w, z, k in zip(r["omega_n"], r["zeta"], r["kinds"]) if k == "underdamped")
        theirs = sorted((m.omega_n, m.zeta) for m in an.modes if m.kind == "underdamped")
        np.testing.assert_allclose(ours, theirs, rtol=1e-9)
        assert r["n_zero_modes"] == 1 == an.n_zero
    assert rep.passed, rep.summary()  # ±0.035 rad about q0: every ζ within 0.1 of the table's


def test_designs_without_a_robot_and_wrong_options_are_refused(tmp_path, c1):
    explicit = solve_modal_file(PROBLEMS / "saldarriaga_panda_modal.yaml").to_dict()
    with pytest.raises(SpecError, match="certify needs a robot"):
        cz.certify(explicit, "limits", 5, out_dir=tmp_path)
    with pytest.raises(SpecError, match="resynthesize: a damping design has no cutting-plane loop"):
        cz.certify(c1, "box:q2=0..0.5", 5, out_dir=tmp_path, resynthesize=True)
    with pytest.raises(SpecError, match="gamma: a damping design has no H∞ bound"):
        cz.certify(c1, "box:q2=0..0.5", 5, out_dir=tmp_path, gamma=1.0)
    with pytest.raises(SpecError, match="xi_tol: a tolerance ≥ 0"):
        cz.certify(c1, "box:q2=0..0.5", 5, out_dir=tmp_path, xi_tol=-0.1)
    with pytest.raises(SpecError, match="region: ee needs frame=NAME"):
        cz.certify(c1, "ee:x=0.3..0.4", 5, out_dir=tmp_path)
    assert not any(tmp_path.iterdir())  # nothing written


def test_tolerance_and_floor_readings(client, tmp_path, c1):
    """The same poses pass with a wide tolerance, and the "at least" reading fails on min ζ alone."""
    kw = dict(region="box:q2=0.3..0.5", n=6, client=client, progress=False)
    wide = cz.certify(c1, out_dir=tmp_path / "wide", xi_tol=5.0, **kw)
    assert wide.passed
    floor = min(r["min_damping_ratio"] for r in wide.records)
    low = cz.certify(c1, out_dir=tmp_path / "low", xi_tol=float("inf"), min_damping_ratio=floor - 1e-6, **kw)
    high = cz.certify(c1, out_dir=tmp_path / "high", xi_tol=float("inf"), min_damping_ratio=floor + 1e-6, **kw)
    assert low.passed and not high.passed and high.counts["fail"] == 1
    assert "damping ratio" in high.failing[0]["reason"]


# ------------------------------------------------------------------------------ resume, CLI, API
def test_interrupted_certification_resumes(client, wait_idle, tmp_path, c1, monkeypatch):
    class Killed(Exception):
        pass

    got = []

    def kill_after_one(line):
        got.append(line["key"])
        raise Killed

    kw = dict(region="box:q2=-0.25..0.75,q6=0..0.75", n=40, chunk=10, out_dir=tmp_path, client=client,
              progress=False)
    with pytest.raises(Killed):
        cz.certify(c1, on_chunk=kill_after_one, **kw)
    record = tmp_path / "coleman_panda_C1.certify.jsonl"
    assert [json.loads(x)["key"] for x in record.read_text().splitlines()] == got
    wait_idle()
    counted = []
    orig = modes_module.pose_modes  # the worker thread looks the function up in its module at run time
    monkeypatch.setattr(modes_module, "pose_modes", lambda *a: counted.append(1) or orig(*a))
    rep = cz.certify(c1, **kw)
    assert len(counted) == 30  # 4 chunks of 10, 1 finished before: no pose computed twice
    assert [r["index"] for r in rep.records] == list(range(1, 41))
    fresh = cz.certify(c1, **{**kw, "out_dir": tmp_path / "fresh"})
    assert [r["zeta"] for r in fresh.records] == [r["zeta"] for r in rep.records]


def test_cli_certify_damping(cluster, tmp_path, c1):
    res = tmp_path / "c1.json"
    res.write_text(json.dumps(c1))
    out = tmp_path / "out"
    base = ["certify", str(res), "-o", str(out), "--scheduler", cluster.scheduler_address, "-q"]
    ok = runner.invoke(app, base + ["--region", "box:q1=0.25", "-n", "1"])
    assert ok.exit_code == 0, ok.output
    assert "CERTIFIED" in ok.output and (out / "coleman_panda_C1.certify.json").exists()
    bad = runner.invoke(app, base + ["--region", "box:q2=0..0.5", "-n", "6"])
    assert bad.exit_code == 1 and "worst pose" in bad.output and "|ζ − ξ|" in bad.output
    wide = runner.invoke(app, base + ["--region", "box:q2=0..0.5", "-n", "6", "--xi-tol", "5"])
    assert wide.exit_code == 0, wide.output
    refused = runner.invoke(app, ["certify", str(res), "--region", "box:q2=0..0.5", "--resynthesize",
                                  "-o", str(tmp_path / "none")])
    assert refused.exit_code == 2 and "no cutting-plane loop" in refused.output
    assert not (tmp_path / "none").exists()


def test_python_entry_takes_a_result_object(client, tmp_path):
    res = solve_damping_file(PROBLEMS / "coleman_panda_C4.yaml")
    rep = isx.certify(res, region="box:q1=0.25", n=1, out_dir=tmp_path, client=client, progress=False)
    assert isinstance(rep, cz.ModesReport) and rep.passed


def test_a_nullspace_design_is_certified_with_its_self_motion_damped(tmp_path):
    """The modal circle design with null-space terms: no zero mode anywhere, and at the design
    pose the joint gains certify rebuilds (its own N(q)) are the stored K_q, C_q."""
    import numpy as np

    import impedance_synth as isx
    from impedance_synth.workflows.certify.modes import _built, joint_gains, modes_design

    result = isx.load(PROBLEMS / "saldarriaga_panda_circle_nullspace.yaml").solve()
    doc = json.loads(json.dumps(result.to_dict()))
    design, robot = modes_design(doc)
    assert design.n_zero == 0 and design.K_n is not None
    spec, _, task_map = _built("modal", doc["spec"], doc.get("spec_dir"))
    K_q, C_q, _ = joint_gains(design, spec, robot, task_map, design.q_ref)
    np.testing.assert_allclose(K_q, np.asarray(doc["K_q"]), rtol=1e-9, atol=1e-9 * np.abs(K_q).max())
    np.testing.assert_allclose(C_q, np.asarray(doc["C_q"]), rtol=1e-9, atol=1e-9 * np.abs(C_q).max())
    rep = isx.certify(result, "box:q1=-0.2..0.2,q3=-0.2..0.2", n=8, out_dir=tmp_path, workers=1)
    assert all(r["n_zero_modes"] == 0 for r in rep.records)
    assert all(r["min_damping_ratio"] > 0 for r in rep.records)
