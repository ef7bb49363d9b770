"""No silent experiment: the default disturbance, runs that nothing excites, and the spec's control rate.

The floors below follow from the rule of the default disturbance, not from a run of it: each
coordinate's step F_i = δ_i / C_ii would deflect it statically by δ_i (Hooke's law with the
design's stiffness, C the static compliance), and it is held for SETTLE_DECAY / σ_min, after
which the linear response is inside its 2 % settling band (even for a critically damped mode,
7 e⁻⁶ = 1.7 %).  So at the end of its own step a coordinate is within 2 % of δ_i, plus the
nonlinearity of a 1 cm deflection (‖y − y_lin‖₂/‖y_lin‖₂ is a few 1e-3 here): DEFLECTION_RTOL.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from impedance_synth.cli.app import app
from impedance_synth.core.errors import SpecError
from impedance_synth.sim.disturbances import (DEFAULT_DEFLECTION, SETTLE_DECAY, default_pulses, slowest_decay_rate,
                                              static_compliance)
from impedance_synth.sim.metrics import MOVE_ATOL, NO_EXCITATION, segment_metrics
from impedance_synth.workflows.scenario import DEFAULT_CONTROL_RATE, run_design
from impedance_synth.workflows.scenario_designs import load_design
from impedance_synth.methods.build import build_problem
from impedance_synth.methods.schema import load_spec
from saldarriaga_reference import SALDARRIAGA_SPEC as SALDARRIAGA
from paths import PROBLEMS

TWO_LINK = PROBLEMS / "larby_two_link_gamma10.yaml"
NAME = "larby_two_link_gamma10"

#: A coordinate ends its own step within 2 % (settling band) + 1 % (nonlinearity) of its static deflection.
DEFLECTION_RTOL = 0.03
#: Before the next step starts, the response to the previous one is back inside the 2 % band of δ
#: (5 % allows for the nonlinear coupling of the arm).
RESIDUAL_RTOL = 0.05

runner = CliRunner()


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)


@pytest.fixture(scope="module")
def result_doc(tmp_path_factory) -> dict:
    """The γ = 10 design of the 2-link arm, solved once (its result document)."""
    out = tmp_path_factory.mktemp("solved")
    r = runner.invoke(app, ["solve", str(TWO_LINK), "-o", str(out), "-q"])
    assert r.exit_code == 0, r.output
    return json.loads((out / f"{NAME}.json").read_text())


def _write(tmp_path: Path, doc: dict, name: str = "result.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def _simulate(*args):
    return runner.invoke(app, ["simulate", *map(str, args), "--no-plots"], env={"COLUMNS": "250"})


def _check_each_coordinate_excited(doc: dict, npz, delta: np.ndarray) -> None:
    """Every coordinate gets one step of its own, in turn, and responds by its static deflection δ_i."""
    d = doc["settings"]["disturbance"]
    rec = d["default"]
    labels = doc["labels"]["z_d"] or rec["labels"]
    pulses = d["pulses"]
    assert len(pulses) == len(labels)
    t = npz["t"]
    dev = npz["z_d"] - npz["z_d_ref"] if "z_d" in npz.files else npz["z_c"] - npz["z_c_ref"]
    for j, p in enumerate(pulses):
        (on,) = np.nonzero(p["value"])
        assert on.tolist() == [j]  # one coordinate at a time, in order
        if j:  # no overlap: the previous step is over and has settled before this one starts
            assert p["start"] >= pulses[j - 1]["end"] + rec["hold_s"] - 1e-9
            k0 = np.searchsorted(t, p["start"]) - 1
            assert abs(dev[k0, j - 1]) < RESIDUAL_RTOL * delta[j - 1]
        window = (t >= p["start"]) & (t < p["end"])
        k_end = np.searchsorted(t, p["end"]) - 1
        assert np.abs(dev[window, j]).max() >= (1 - DEFLECTION_RTOL) * delta[j]
        assert dev[k_end, j] == pytest.approx(delta[j], rel=DEFLECTION_RTOL)
        assert math.copysign(1.0, dev[k_end, j]) == math.copysign(1.0, p["value"][j])
    peak = doc["metrics"]["coordinates"]["peak"]
    assert all(peak[i] >= (1 - DEFLECTION_RTOL) * delta[i] for i in range(len(labels)))


# --------------------------------------------------------------------------------------------
# method: hinf
# --------------------------------------------------------------------------------------------


def test_a_result_without_a_scenario_gets_the_default_disturbance(tmp_path, result_doc):
    """z_d = (ee.x, ee.y): one step each, F_i = δ k_i (z_d = z_c, so C = K⁻¹), stored and announced."""
    res = _write(tmp_path, result_doc)
    r = _simulate(res, "-o", tmp_path)
    assert r.exit_code == 0, r.output
    assert "default disturbance" in r.output and "ee.x" in r.output and "ee.y" in r.output
    doc = json.loads((tmp_path / f"{NAME}.sim.json").read_text())
    st = doc["settings"]
    assert st["disturbance_source"] == "default" and doc["excited"] is True
    rec = st["disturbance"]["default"]
    k = np.array(result_doc["gains"]["k"])
    delta = np.full(2, DEFAULT_DEFLECTION["linear"])
    # the amplitude rule against the design's own stiffness (Hooke's law), recomputed here
    np.testing.assert_allclose([p["value"][i] for i, p in enumerate(st["disturbance"]["pulses"])], delta * k,
                               rtol=1e-9)
    assert rec["deflection_units"] == ["m", "m"] and rec["unexcitable"] == [] and not rec["overlap"]
    # the hold time from the linear loop at q*: M(q*), K_q = JᵀKJ, D_q = JᵀBJ
    spec, base = load_spec(TWO_LINK)
    problem = build_problem(spec, base)
    q_star = problem.plants[0].q
    J = problem.h_c.jacobian(q_star)
    sigma = slowest_decay_rate(problem.robot.mass_matrix(q_star), J, np.diag(k),
                               np.diag(result_doc["gains"]["b"]))
    assert rec["hold_s"] == pytest.approx(SETTLE_DECAY / sigma, rel=1e-9)
    assert st["duration_s"] == pytest.approx(rec["duration_s"], abs=2e-3)
    # stored twice: as the disturbance that ran, and in the scenario as run (so it can be run again)
    assert [p["value"] for p in st["scenario"]["disturbance"]] == [p["value"] for p in st["disturbance"]["pulses"]]
    _check_each_coordinate_excited(doc, np.load(tmp_path / f"{NAME}.sim.npz"), delta)
    # and the run measures something: its L2 gain matches the linear prediction for the same F_d
    g = doc["metrics"]["l2_gain"]
    assert g["measured"] == pytest.approx(g["linear_prediction"], rel=1e-2) and g["measured"] <= g["gamma"]


def test_a_user_duration_is_kept_and_the_steps_fit_in_it(tmp_path, result_doc):
    res = _write(tmp_path, result_doc)
    r = _simulate(res, "-o", tmp_path, "--duration", "2")
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / f"{NAME}.sim.json").read_text())
    rec = doc["settings"]["disturbance"]["default"]
    pulses = doc["settings"]["disturbance"]["pulses"]
    assert doc["settings"]["duration_s"] == 2.0 and rec["overlap"] is True and "may overlap" in r.output
    assert pulses[-1]["end"] <= 2.0 and pulses[1]["start"] >= pulses[0]["end"]
    # each coordinate is still excited: its peak is that of the linear loop (7) at q* driven by the same
    # shorter steps (y_lin = W1 (z_d − z_d*) in its first columns, W1 = diag(1, 10)), within 10 % for the
    # nonlinearity, and far above the move floor of the metrics
    y_lin = np.load(tmp_path / f"{NAME}.sim.npz")["y_lin"]
    W1 = np.array(result_doc["spec"]["disturbance"]["W1"], dtype=float)
    floor = 0.9 * np.abs(y_lin[:, :2]).max(axis=0) / W1
    peak = np.array(doc["metrics"]["coordinates"]["peak"])
    assert np.all(peak >= floor) and np.all(floor > 1e3 * MOVE_ATOL)


def test_default_pulses_size_each_coordinate_by_its_compliance():
    """A coupled stiffness: F_i = δ / C_ii with C = J_d (J_cᵀ K J_c)⁻¹ J_dᵀ, not δ K_ii."""
    K = np.array([[400.0, 150.0], [150.0, 100.0]])
    J = np.array([[1.0, 0.0], [0.5, 2.0]])
    M = np.eye(2)
    B = 2.0 * np.eye(2)
    pulses, rec = default_pulses(M, J, K, B, J, ["linear", "angular"], ["a", "b"])
    C = np.linalg.inv(K)  # z_d = z_c: the compliance is K⁻¹
    np.testing.assert_allclose(rec["compliance"], np.diag(C), rtol=1e-10)
    np.testing.assert_allclose([pulses[0].value[0], pulses[1].value[1]],
                               [DEFAULT_DEFLECTION["linear"] / C[0, 0], DEFAULT_DEFLECTION["angular"] / C[1, 1]],
                               rtol=1e-10)
    assert rec["deflection_units"] == ["m", "rad"]
    # a coordinate no spring holds has no static deflection to size it by
    with pytest.raises(SpecError, match="held by no spring"):
        static_compliance(np.array([[1.0, 0.0]]), np.array([[10.0]]), np.array([[0.0, 1.0]]))


def test_no_default_for_a_stiffness_that_is_not_positive_exits_2_naming_the_scenario_option(tmp_path, result_doc):
    doc = json.loads(json.dumps(result_doc))
    doc["gains"]["k"] = [-1.0, doc["gains"]["k"][1]]
    r = _simulate(_write(tmp_path, doc), "-o", tmp_path, "--duration", "1")
    assert r.exit_code == 2, r.output
    assert "-s/--scenario" in r.output and "no default disturbance" in r.output


def test_compare_applies_the_first_designs_default_to_every_design(tmp_path):
    """The README's compare line without -s: one F_d(t), sized by the first design, for every variant and design."""
    r = runner.invoke(app, ["compare", str(TWO_LINK), str(PROBLEMS / "larby_two_link_gamma0p1.yaml"),
                            "--variants", "design,naive", "--duration", "4", "-o", str(tmp_path), "--no-plots"],
                      env={"COLUMNS": "250"})
    assert r.exit_code == 0, r.output
    assert "default disturbance" in r.output
    runs = json.loads((tmp_path / "compare.json").read_text())["runs"]
    first = runs[0]["settings"]["disturbance"]
    for run in runs:
        d = run["settings"]["disturbance"]
        assert run["settings"]["disturbance_source"] == "default"
        assert d["pulses"] == first["pulses"] and d["default"]["from"] == NAME
    peak = {x["name"]: x["metrics"]["coordinates"]["peak"][0] for x in runs}
    # the same force along x: the stiffer γ = 0.1 design deflects less
    assert peak["larby_two_link_gamma0p1"] < peak[NAME]


# --------------------------------------------------------------------------------------------
# method: damping and modal
# --------------------------------------------------------------------------------------------


def test_a_joint_damping_design_gets_one_torque_step_per_joint(tmp_path):
    """Coleman C1 on the Panda, held at q*: τ_i = δ K_ii (C = K⁻¹ in joint coordinates)."""
    r = _simulate(PROBLEMS / "coleman_panda_C1.yaml", "-o", tmp_path)
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "coleman_panda_C1.sim.json").read_text())
    rec = doc["settings"]["disturbance"]["default"]
    assert rec["coordinates"] == "joints (torques)" and rec["deflection_units"] == ["rad"] * 7
    K = np.array(yaml.safe_load((PROBLEMS / "coleman_panda_C1.yaml").read_text())["K"], dtype=float)
    np.testing.assert_allclose(rec["amplitude"], DEFAULT_DEFLECTION["angular"] * K, rtol=1e-9)
    _check_each_coordinate_excited(doc, np.load(tmp_path / "coleman_panda_C1.sim.npz"),
                                   np.full(7, DEFAULT_DEFLECTION["angular"]))


def test_a_task_space_damping_design_gets_one_force_step_per_task_coordinate(tmp_path):
    """Coleman et al. Remark 2 on the redundant Panda (hand position, 7 joints): f_i = δ K_x,ii; the
    unsprung self-motion does not set the hold time."""
    spec = tmp_path / "panda_task.yaml"
    spec.write_text("""name: panda_task
method: damping
robot: panda
q_star: [0, "-pi/4", 0, "-3*pi/4", 0, "pi/2", "pi/4"]
space: task
task: [{type: frame_position, frame: panda_hand_tcp}]
K: [3000, 5000, 12000]
xi: 1.0
""")
    r = _simulate(spec, "-o", tmp_path)
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "panda_task.sim.json").read_text())
    rec = doc["settings"]["disturbance"]["default"]
    assert rec["coordinates"] == "task coordinates" and rec["hold_s"] < 1.0
    np.testing.assert_allclose(rec["amplitude"], DEFAULT_DEFLECTION["linear"] * np.array([3000, 5000, 12000.0]),
                               rtol=1e-9)
    _check_each_coordinate_excited(doc, np.load(tmp_path / "panda_task.sim.npz"),
                                   np.full(3, DEFAULT_DEFLECTION["linear"]))


def test_a_modal_design_held_at_q_gets_one_force_step_per_axis_at_its_frame(tmp_path):
    """Saldarriaga's K_C on the Panda: f_i = δ K_C,ii along x, y, z (C = the position block of K_C⁻¹)."""
    spec = tmp_path / "sal.yaml"
    spec.write_text(SALDARRIAGA)
    r = _simulate(spec, "-o", tmp_path)
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "saldarriaga_panda.sim.json").read_text())
    rec = doc["settings"]["disturbance"]["default"]
    np.testing.assert_allclose(rec["amplitude"], DEFAULT_DEFLECTION["linear"] * np.array([3000, 5000, 12000.0]),
                               rtol=1e-6)
    _check_each_coordinate_excited(doc, np.load(tmp_path / "saldarriaga_panda.sim.npz"),
                                   np.full(3, DEFAULT_DEFLECTION["linear"]))


def test_a_tracking_reference_is_an_experiment_of_its_own(tmp_path):
    spec = tmp_path / "sal.yaml"
    spec.write_text(SALDARRIAGA + "simulation: {name: circle, duration: 0.5, reference: {type: circle}}\n")
    r = _simulate(spec, "-o", tmp_path)
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "saldarriaga_panda.circle.sim.json").read_text())
    assert doc["settings"]["disturbance_source"] == "none" and doc["settings"]["disturbance"] is None
    assert doc["excited"] is True and doc["metrics"]["excitation"]["reference"] is True
    assert "default disturbance" not in r.output and "no excitation" not in r.output


# --------------------------------------------------------------------------------------------
# A run that nothing excites
# --------------------------------------------------------------------------------------------


def test_a_zero_amplitude_scenario_measures_no_overshoot_and_no_gain(tmp_path, result_doc):
    scen = tmp_path / "zero.yaml"
    scen.write_text(yaml.safe_dump({"name": "zero", "duration": 1.0,
                                    "disturbance": [{"value": [0, 0], "start": 0.1, "end": 0.5}]}))
    r = _simulate(_write(tmp_path, result_doc), "-s", scen, "-o", tmp_path)
    assert r.exit_code == 0, r.output
    assert NO_EXCITATION in r.output and "warning" in r.output
    doc = json.loads((tmp_path / f"{NAME}.zero.sim.json").read_text())
    assert doc["excited"] is False
    m = doc["metrics"]
    assert m["coordinates"]["overshoot"] == [None, None] and m["coordinates"]["settling_time"] == [None, None]
    assert m["l2_gain"]["measured"] is None and m["l2_gain"]["not_measured"].startswith(NO_EXCITATION)
    gamma = next(c for c in doc["checks"] if "≤ γ" in c["name"])
    assert not gamma["required"] and gamma["detail"].startswith(NO_EXCITATION)


def test_an_empty_disturbance_asks_for_no_default_and_is_reported_unexcited(tmp_path, result_doc):
    scen = tmp_path / "none.yaml"
    scen.write_text(yaml.safe_dump({"name": "none", "duration": 0.5, "disturbance": []}))
    r = _simulate(_write(tmp_path, result_doc), "-s", scen, "-o", tmp_path)
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / f"{NAME}.none.sim.json").read_text())
    assert doc["settings"]["disturbance_source"] == "none" and doc["excited"] is False
    assert "no excitation" in r.output


def test_overshoot_is_not_computed_on_round_off():
    """A run at rest deviates by ~1e-17: no overshoot (None), where the relative MIN_MOVE rule alone gave 100 %."""
    t = np.linspace(0.0, 1.0, 1001)
    noise = 1e-17 * np.sin(37.0 * t)[:, None]
    m = segment_metrics(t, noise, [0.5])
    assert m["overshoot"] == [None] and m["settling_time"] == [None]
    step = np.where(t >= 0.5, 1e-3 * (1 - np.exp(-(t - 0.5) / 0.05)), 0.0)[:, None]
    m2 = segment_metrics(t, step, [0.5])
    assert m2["overshoot"][0] == pytest.approx(0.0, abs=1e-12) and m2["settling_time"][0] is not None


# --------------------------------------------------------------------------------------------
# The control rate of the design
# --------------------------------------------------------------------------------------------


def test_the_results_synthesis_control_rate_is_the_default_rate(tmp_path, result_doc):
    doc = json.loads(json.dumps(result_doc))
    doc["spec"]["synthesis"]["control_rate"] = 500
    res = _write(tmp_path, doc)
    r = _simulate(res, "-o", tmp_path, "--duration", "0.5")
    assert r.exit_code == 0, r.output
    assert "control rate 500 Hz (synthesis.control_rate of the result's spec)" in r.output
    sim = json.loads((tmp_path / f"{NAME}.sim.json").read_text())
    assert sim["settings"]["control_rate_hz"] == 500
    assert sim["settings"]["control_rate_source"] == "synthesis.control_rate of the result's spec"
    assert np.diff(np.load(tmp_path / f"{NAME}.sim.npz")["t"][:2])[0] == pytest.approx(1 / 500)
    # the command line and a scenario's rate come first
    r = _simulate(res, "-o", tmp_path, "--duration", "0.5", "--control-rate", "2000")
    assert r.exit_code == 0 and "control rate 2000 Hz (--control-rate)" in r.output
    scen = tmp_path / "s.yaml"
    scen.write_text(yaml.safe_dump({"duration": 0.5, "control_rate": 250}))
    r = _simulate(res, "-s", scen, "-o", tmp_path)
    assert r.exit_code == 0 and "control rate 250 Hz (scenario" in r.output
    # and without any, 1 kHz
    r = _simulate(_write(tmp_path, result_doc, "plain.json"), "-o", tmp_path, "--duration", "0.5")
    assert r.exit_code == 0 and f"control rate {DEFAULT_CONTROL_RATE:g} Hz (default)" in r.output


def test_a_bad_synthesis_control_rate_names_the_field(tmp_path, result_doc):
    doc = json.loads(json.dumps(result_doc))
    doc["spec"]["synthesis"]["control_rate"] = -5
    r = _simulate(_write(tmp_path, doc), "-o", tmp_path, "--duration", "0.5")
    assert r.exit_code == 2 and "synthesis.control_rate" in r.output


def test_the_yaml_specs_synthesis_control_rate_is_the_default_rate(tmp_path):
    """The rate is part of the design: a spec designed for 500 Hz is simulated at 500 Hz."""
    doc = yaml.safe_load(TWO_LINK.read_text())
    doc["synthesis"]["control_rate"] = 500
    spec = tmp_path / "two_link_500.yaml"
    spec.write_text(yaml.safe_dump(doc))
    r = _simulate(spec, "-o", tmp_path, "--duration", "0.5")
    assert r.exit_code == 0, r.output
    assert "control rate 500 Hz (synthesis.control_rate of the spec)" in r.output
    sim = json.loads((tmp_path / f"{NAME}.sim.json").read_text())
    assert sim["settings"]["control_rate_hz"] == 500


def test_the_rate_is_read_from_the_parsed_spec_and_from_the_document(result_doc):
    """`resolve_control_rate` reads the result's (validated) spec's synthesis.control_rate; a scenario's
    rate comes first."""
    from impedance_synth.workflows.scenario import resolve_control_rate

    doc = json.loads(json.dumps(result_doc))
    doc["spec"]["synthesis"]["control_rate"] = 250
    design = load_design(_write(Path.cwd(), doc))
    assert resolve_control_rate(design, None, None, None) == (250.0, "synthesis.control_rate of the result's spec")
    assert resolve_control_rate(design, None, {"control_rate": 4000}, None) == (4000, "scenario")
    res = run_design(load_design(_write(Path.cwd(), doc)), {"duration": 0.2})
    assert res.settings["control_rate_hz"] == 250.0
