"""`impedance-synth simulate` and `compare` through typer's CliRunner."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from impedance_synth.cli.app import app
from impedance_synth.methods.build import build_problem
from impedance_synth.methods.schema import load_spec
from saldarriaga_reference import SALDARRIAGA_SPEC as SALDARRIAGA
from paths import PROBLEMS

SCENARIOS = PROBLEMS / "scenarios"
TWO_LINK = PROBLEMS / "larby_two_link_gamma10.yaml"

runner = CliRunner()


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)


def _scenario(tmp_path: Path, **fields) -> Path:
    doc = yaml.safe_load((SCENARIOS / "larby_fig4.yaml").read_text())
    doc.update(fields)
    p = tmp_path / "scenario.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def test_simulate_spec_writes_the_contract_files(tmp_path):
    scen = _scenario(tmp_path, duration=8.0,
                     disturbance=[{"value": [1.0, 0.0], "start": 1.0, "end": 4.0},
                                  {"value": [0.0, 1.0], "start": 4.0, "end": 7.0}])
    r = runner.invoke(app, ["simulate", str(TWO_LINK), "-s", str(scen), "-o", str(tmp_path / "out")])
    assert r.exit_code == 0, r.output
    out = tmp_path / "out"
    name = "larby_two_link_gamma10.fig4"
    for suffix in (".sim.json", ".sim.npz", ".response.png", ".energy.png", ".torque.png"):
        assert (out / f"{name}{suffix}").is_file(), suffix
    doc = json.loads((out / f"{name}.sim.json").read_text())
    assert doc["passed"] is True and doc["f_ext_frame"] == "ee"
    assert doc["settings"]["control_rate_hz"] == 1000 and doc["settings"]["controller"]["type"] == "opspace"
    assert doc["settings"]["control_rate_source"] == "scenario" and doc["settings"]["disturbance_source"] == "scenario"
    assert "default disturbance" not in r.output and "control rate 1000 Hz (scenario" in r.output
    z = np.load(out / f"{name}.sim.npz")
    for key in ("t", "q", "qd", "tau", "f_ext"):
        assert key in z.files
    t, f = z["t"], z["f_ext"]
    assert z["q"].shape == (t.size, 2) and z["tau"].shape == (t.size, 2) and f.shape == (t.size, 6)
    # the disturbance as applied, world axes at the end effector: 1 N along x on [1, 4), along y on [4, 7)
    on_x, on_y = (t >= 1.0) & (t < 4.0), (t >= 4.0) & (t < 7.0)
    np.testing.assert_array_equal(f[on_x], np.tile([1.0, 0, 0, 0, 0, 0], (on_x.sum(), 1)))
    np.testing.assert_array_equal(f[on_y], np.tile([0, 1.0, 0, 0, 0, 0], (on_y.sum(), 1)))
    assert np.all(f[t < 1.0] == 0) and np.all(f[t >= 7.0] == 0)
    # recomputable from the arrays: a world force held constant over [t_k, t_k+1) supplies f_k·(p_k+1 − p_k),
    # p the frame's position, here from Pinocchio's forward kinematics (MuJoCo applied the force)
    spec, base = load_spec(TWO_LINK)
    robot = build_problem(spec, base).robot
    p = np.array([robot.frame_position(qk, "ee") for qk in z["q"]])
    S = np.sum(np.einsum("ij,ij->i", f[:-1, :3], np.diff(p, axis=0)))
    assert S == pytest.approx(doc["metrics"]["energy"]["supplied_J"], rel=1e-9)
    # and τ_ext = J(q)ᵀ f at each sample, so Σ τ_extᵀΔq is the same energy to first order in the step
    S_rect = np.sum(np.einsum("ij,ij->i", z["tau_ext"][:-1], np.diff(z["q"], axis=0)))
    assert S_rect == pytest.approx(S, rel=1e-3)
    g = doc["metrics"]["l2_gain"]
    assert g["measured"] <= g["hinf_norm"] <= g["gamma"] == 10.0
    assert "L2 gain" in r.output and "energy balance" in r.output


def test_simulate_a_result_file(tmp_path):
    r = runner.invoke(app, ["solve", str(TWO_LINK), "-o", str(tmp_path), "-q"])
    assert r.exit_code == 0, r.output
    result = tmp_path / "larby_two_link_gamma10.json"
    gains = json.loads(result.read_text())["gains"]
    r = runner.invoke(app, ["simulate", str(result), "-s", str(SCENARIOS / "larby_fig4.yaml"), "--duration", "2",
                            "-o", str(tmp_path), "--no-plots", "-q"])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "larby_two_link_gamma10.fig4.sim.json").read_text())
    assert doc["settings"]["controller"]["k"] == pytest.approx(gains["k"])
    assert doc["settings"]["duration_s"] == 2.0


@pytest.mark.parametrize("fields, where", [
    ({"duration": -1.0}, "duration"),
    ({"disturbance": [{"value": [1.0, 2.0, 3.0]}]}, "disturbance[1].value"),
    ({"disturbance": [{"frame": "gripper", "force": [1, 0, 0]}]}, "gripper"),
    ({"pose": "z"}, "simulation.pose"),
    ({"integrator": "Verlet"}, "integrator"),
    ({"control_rate": 300, "physics_dt": 0.001}, "physics_dt"),
    ({"wind": 3}, "wind"),
])
def test_bad_scenarios_exit_2_naming_the_field(tmp_path, fields, where):
    scen = _scenario(tmp_path, **fields)
    r = runner.invoke(app, ["simulate", str(TWO_LINK), "-s", str(scen), "-o", str(tmp_path), "--no-plots"])
    assert r.exit_code == 2, r.output
    assert where in r.output


def test_a_failing_check_exits_1(tmp_path):
    """Negative damping is not passive: the energy-balance check fails on the trajectory."""
    scen = _scenario(tmp_path, duration=6.0, gains={"k": [35.38, 293.61], "b": [-0.5, -0.5]})
    r = runner.invoke(app, ["simulate", str(TWO_LINK), "-s", str(scen), "-o", str(tmp_path), "--no-plots"])
    assert r.exit_code == 1, r.output
    assert "energy balance" in r.output
    doc = json.loads((tmp_path / "larby_two_link_gamma10.fig4.sim.json").read_text())
    assert doc["passed"] is False  # the files are written all the same, for inspection


@pytest.mark.slow
def test_compare_designs_and_damping_variants(tmp_path):
    scen = _scenario(tmp_path, duration=6.0,
                     disturbance=[{"value": [1.0, 0.0], "start": 0.5, "end": 3.0}])
    r = runner.invoke(app, ["compare", str(TWO_LINK), str(PROBLEMS / "larby_two_link_gamma0p1.yaml"),
                            "-s", str(scen), "--variants", "design,naive,prescribed", "-o", str(tmp_path)])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "compare.json").read_text())
    names = [d["name"] for d in doc["runs"]]
    assert names == [f"larby_two_link_{g}{v}.fig4" for g in ("gamma10", "gamma0p1")
                     for v in ("", ".naive", ".prescribed")]
    assert (tmp_path / "compare.png").is_file()
    peak = {d["name"]: d["metrics"]["coordinates"]["peak"][0] for d in doc["runs"]}
    # the stiffer γ = 0.1 design deviates less along x than the γ = 10 one under the same force
    assert peak["larby_two_link_gamma0p1.fig4"] < peak["larby_two_link_gamma10.fig4"]
    # the naive damping b = 2ξ√k ignores the inertia: its runs carry no γ claim
    naive = next(d for d in doc["runs"] if d["name"] == "larby_two_link_gamma10.naive.fig4")
    assert naive["metrics"]["l2_gain"]["gamma"] is None
    assert "comparison on one disturbance" in r.output


def test_compare_rejects_unknown_variants(tmp_path):
    r = runner.invoke(app, ["compare", str(TWO_LINK), "--variants", "design,critical", "-o", str(tmp_path)])
    assert r.exit_code == 2 and "critical" in r.output


def test_simulate_a_damping_spec_from_zero(tmp_path):
    """Coleman et al. C1: the Panda from q0 = 0 to q* under the PD law (8) with the designed D."""
    r = runner.invoke(app, ["simulate", str(PROBLEMS / "coleman_panda_C1.yaml"), "-s",
                            str(SCENARIOS / "coleman_step.yaml"), "--duration", "3", "-o", str(tmp_path),
                            "--no-plots"])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "coleman_panda_C1.step.sim.json").read_text())
    final = doc["metrics"]["coordinates"]["final_deviation"]
    assert max(abs(x) for x in final) < 0.01
    assert doc["settings"]["controller"]["type"] == "joint_pd"
    # the start at q0 = 0 is the experiment: no default disturbance on top of it
    assert doc["settings"]["disturbance_source"] == "none" and doc["metrics"]["excitation"]["initial_state"]
    assert doc["excited"] and "default disturbance" not in r.output
    assert all(c["holds"] for c in doc["checks"] if c["required"])


def test_simulate_a_task_space_damping_design_of_a_redundant_arm(tmp_path):
    """Coleman et al. Remark 2 on the Panda (hand position, 3 of 7 joints): a 5 N push along x deflects
    the hand by f / k_x (Hooke's law in the task space, the redundancy left to itself)."""
    spec = tmp_path / "panda_task.yaml"
    spec.write_text("""name: panda_task
method: damping
robot: panda
q_star: [0, "-pi/4", 0, "-3*pi/4", 0, "pi/2", "pi/4"]
space: task
task: [{type: frame_position, frame: panda_hand_tcp}]
K: [3000, 5000, 12000]
xi: 1.0
simulation:
  name: push
  duration: 2.0
  disturbance: [{frame: panda_hand_tcp, force: [5, 0, 0], start: 0.2, end: 1.2}]
""")
    r = runner.invoke(app, ["simulate", str(spec), "-o", str(tmp_path), "--no-plots"])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "panda_task.push.sim.json").read_text())
    assert doc["settings"]["controller"]["type"] == "opspace"
    assert doc["metrics"]["coordinates"]["which"] == "z_c"
    peak = doc["metrics"]["coordinates"]["peak"]
    assert peak[0] == pytest.approx(5.0 / 3000.0, rel=1e-3)  # critically damped: no overshoot
    assert max(peak[1:]) < 0.1 * peak[0]
    assert all(c["holds"] for c in doc["checks"] if c["required"])


def test_simulate_a_joint_based_cartesian_impedance_under_a_push(tmp_path):
    """Saldarriaga et al.'s K_C, C_C on the Panda (method: modal with a robot): a constant 5 N push along x
    ends at the Cartesian deflection f / K_C(x) of Hooke's law."""
    spec = tmp_path / "sal.yaml"
    spec.write_text(SALDARRIAGA + """simulation:
  name: push
  duration: 4.0
  disturbance: [{frame: panda_hand_tcp, force: [5, 0, 0], start: 0.5}]
""")
    r = runner.invoke(app, ["simulate", str(spec), "-o", str(tmp_path), "--no-plots"])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "saldarriaga_panda.push.sim.json").read_text())
    assert doc["settings"]["controller"]["type"] == "joint_impedance" and doc["settings"]["controller"]["with_KB"]
    m = doc["metrics"]["coordinates"]
    assert m["which"] == "z_c" and not m["tracking"]
    assert m["final_deviation"][0] == pytest.approx(5.0 / 3000.0, rel=3e-3)  # 7.7e-4 measured
    assert max(abs(x) for x in m["final_deviation"][1:]) < 0.01 * 5.0 / 3000.0


def test_compare_circle_tracking_with_and_without_K_B(tmp_path):
    """Saldarriaga §5: the hand tracks a 0.1 m circle in the xy plane with the complete (K_B) and the
    classical mapping; both stay within millimetres of the circle."""
    spec = tmp_path / "sal.yaml"
    spec.write_text(SALDARRIAGA + "simulation: {name: circle, duration: 5.0, reference: {type: circle}}\n")
    r = runner.invoke(app, ["compare", str(spec), "--variants", "complete,classical", "-o", str(tmp_path),
                            "--no-plots"])
    assert r.exit_code == 0, r.output
    runs = json.loads((tmp_path / "compare.json").read_text())["runs"]
    assert [x["name"] for x in runs] == ["saldarriaga_panda.complete.circle", "saldarriaga_panda.classical.circle"]
    assert [x["settings"]["controller"]["with_KB"] for x in runs] == [True, False]
    for x in runs:
        m = x["metrics"]["coordinates"]
        assert m["tracking"] and m["overshoot"] == [None] * 3
        assert max(m["rms"]) < 5e-3 and max(m["peak"]) < 1e-2
    z = np.load(tmp_path / "saldarriaga_panda.complete.circle.sim.npz")
    ref = z["z_c_ref"]  # the moving reference: on the circle of radius 0.1 m about p0 − 0.1 e_x
    centre = ref[0] - np.array([0.1, 0.0, 0.0])
    np.testing.assert_allclose(np.linalg.norm(ref[:, :2] - centre[:2], axis=1), 0.1, atol=1e-4)
    assert np.ptp(ref[:, 0]) > 0.15  # it goes round


def test_the_saldarriaga_circle_problem_solves_and_runs(tmp_path):
    r = runner.invoke(app, ["solve", str(PROBLEMS / "saldarriaga_panda_circle.yaml"), "-o", str(tmp_path)])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "saldarriaga_panda_circle.json").read_text())
    assert doc["method"] == "modal" and doc["n_zero_modes"] == 1  # 7 joints, 6 Cartesian coordinates
    r = runner.invoke(app, ["simulate", str(PROBLEMS / "saldarriaga_panda_circle.yaml"), "--duration", "1",
                            "-o", str(tmp_path), "--no-plots"])
    assert r.exit_code == 0, r.output
    sim = json.loads((tmp_path / "saldarriaga_panda_circle.circle.sim.json").read_text())
    assert sim["metrics"]["coordinates"]["tracking"] and sim["passed"]
    assert sim["settings"]["disturbance_source"] == "none" and sim["excited"]  # tracking is the experiment


def test_a_scenario_field_of_another_method_is_refused(tmp_path):
    spec = tmp_path / "sal.yaml"
    spec.write_text(SALDARRIAGA + "simulation: {duration: 1.0, damping: naive}\n")
    r = runner.invoke(app, ["simulate", str(spec), "-o", str(tmp_path)])
    assert r.exit_code == 2 and "simulation.damping applies to method: hinf" in r.output
    r = runner.invoke(app, ["simulate", str(TWO_LINK), "-o", str(tmp_path), "--duration", "0.1"],
                      env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    assert "default disturbance" in r.output  # no scenario: not 0.1 s of nothing
    scen = _scenario(tmp_path, reference={"type": "circle"})
    r = runner.invoke(app, ["simulate", str(TWO_LINK), "-s", str(scen), "-o", str(tmp_path)])
    assert r.exit_code == 2 and "simulation.reference applies to method: modal" in r.output


def test_simulate_missing_file_exits_2(tmp_path):
    r = runner.invoke(app, ["simulate", str(tmp_path / "nope.yaml")])
    assert r.exit_code == 2 and "nope.yaml" in r.output
