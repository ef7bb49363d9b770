"""The YAML spec: safe expressions, field-naming errors, building the problem."""

import copy
import math

import numpy as np
import pytest
import yaml

from impedance_synth.core.errors import SingularPoseError, SpecError
from impedance_synth.methods.build import build_problem
from impedance_synth.core.expr import ExpressionError, evaluate
from impedance_synth.methods.schema import load_spec, parse_spec

BASE = yaml.safe_load("""
name: t
method: hinf
robot: {name: planar_2link}
operation_space: [{type: frame_position, frame: ee, axes: [x, y]}]
disturbance: {W1: [1, 10], W2: [0.01, 0.1]}
poses: [[-1.0, pi/2 + 1.0], [0, pi/2]]
gamma: 10
""")


def spec(**changes):
    d = copy.deepcopy(BASE)
    d.update(changes)
    return d


@pytest.mark.parametrize("text, value", [
    ("pi/2 + 1.0", math.pi / 2 + 1.0), ("-pi", -math.pi), ("2*pi/3", 2 * math.pi / 3),
    ("deg(90)", math.pi / 2), ("1e-3", 1e-3), ("(1 + 2) * 3", 9.0), ("2**3", 8.0), (" 0.5 ", 0.5),
])
def test_expressions(text, value):
    assert evaluate(text) == pytest.approx(value, rel=1e-15)


@pytest.mark.parametrize("text", [
    "__import__('os').system('true')", "open('x')", "pi.real", "[1]", "x", "1 if 1 else 2",
    "lambda: 1", "pi/0", "nan", "inf", "1e999", "", "9**9**9", "True",
])
def test_unsafe_or_invalid_expressions_rejected(text):
    with pytest.raises(ExpressionError):
        evaluate(text)


def test_poses_accept_expressions():
    s = parse_spec(BASE)
    assert s.poses[0] == [-1.0, pytest.approx(math.pi / 2 + 1.0)]


@pytest.mark.parametrize("changes, match", [
    ({"gamma": -1}, r"gamma: .*positive"),
    ({"gamma": "maximize"}, r"gamma"),
    ({"gamma": float("nan")}, r"gamma"),
    ({"colour": "red"}, r"colour: unknown field"),
    ({"robot": {"name": "ur5"}}, r"robot.name"),
    ({"robot": {"name": "panda", "l1": 2.0}}, r"robot: l1 apply only to planar_2link"),
    ({"robot": {"name": "urdf"}}, r"robot: robot 'urdf' needs the field urdf"),
    ({"operation_space": [{"type": "frame_position"}]}, r"operation_space\[1\].frame: missing field"),
    ({"operation_space": [{"type": "frame_position", "frame": "ee", "axes": ["w"]}]}, r"operation_space\[1\].axes\[1\]"),
    ({"operation_space": []}, r"operation_space"),
    ({"poses": [[0.1, "pi/"]]}, r"poses: pose 1: cannot parse"),
    ({"poses": [[0.1, float("inf")]]}, r"poses: pose 1"),
    ({"poses": "0 0"}, r"poses"),
    ({"gamma": "minimize"}, r"gamma: minimize needs synthesis.gain_limits"),
    ({"synthesis": {"solver": "CVXOPT", "margin": -1}}, r"synthesis.margin"),
    ({"synthesis": {"gain_limits": {"k_max": -1}}}, r"synthesis.gain_limits.k_max"),
    ({"pose_labels": ["a"]}, r"pose_labels"),
    ({"disturbance": {"W1": [1, 10]}}, r"disturbance.W2: missing field"),
])
def test_bad_specs_name_the_field(changes, match):
    with pytest.raises(SpecError, match=match):
        parse_spec(spec(**changes))


def test_missing_fields_named():
    d = spec()
    del d["robot"], d["gamma"]
    with pytest.raises(SpecError) as info:
        parse_spec(d)
    assert "robot: missing field" in str(info.value) and "gamma: missing field" in str(info.value)


def test_unknown_method_rejected():
    with pytest.raises(SpecError, match="method: unknown method 'lqr'"):
        parse_spec(spec(method="lqr"))


@pytest.mark.parametrize("changes, error, match", [
    ({"poses": [[0.1, 0.2, 0.3]]}, SpecError, r"poses\[1\]: expected 2 joint values"),
    ({"operation_space": [{"type": "frame_position", "frame": "tool", "axes": ["x", "y"]}]}, SpecError,
     r"operation_space: unknown frame 'tool'.*available frames"),
    ({"disturbance": {"W1": [1, 2, 3], "W2": 1}}, SpecError, r"disturbance: .*W1: expected 2 diagonal entries"),
    ({"disturbance": {"W1": [[1, 0], [0, 1], [0, 0]], "W2": 1}}, SpecError, r"W1: expected \(2, 2\)"),
    ({"poses": [[0.5, 1.0], [0.3, 0.0]]}, SingularPoseError, r"pose 2 .*condition number"),
    ({"operation_space": [{"type": "frame_position", "frame": "ee", "axes": ["x"]}]}, SingularPoseError,
     r"pose 1.*not square"),
    ({"synthesis": {"gain_limits": {"k_max": [1, 2, 3], "b_max": 1}}}, SpecError, r"gain_limits.k_max: expected one number or 2"),
])
def test_specs_that_do_not_fit_the_robot(changes, error, match):
    with pytest.raises(error, match=match):
        build_problem(parse_spec(spec(**changes)))


def test_load_spec_errors(tmp_path):
    with pytest.raises(SpecError, match="cannot read spec"):
        load_spec(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(SpecError, match="not valid YAML"):
        load_spec(bad)
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(SpecError, match="expected a mapping"):
        load_spec(bad)


def test_urdf_robot_relative_to_spec(tmp_path):
    import importlib.resources

    urdf = tmp_path / "arm.urdf"
    urdf.write_text((importlib.resources.files("impedance_synth.robots") / "data" / "iiwa14.urdf").read_text())
    d = spec(robot={"urdf": "arm.urdf"},
             operation_space=[{"type": "joints", "joints": [1, 2, 3, 4, 5, 6, 7]}],
             disturbance={"W1": 1.0, "W2": 0.1}, poses=[[0, 0.5, 0, -1.5, 0, -0.5, 0]])
    p = build_problem(parse_spec(d), base_dir=tmp_path)
    assert p.robot.n == 7 and p.labels[0] == "iiwa_joint_1"
    np.testing.assert_allclose(p.plants[0].Lambda, p.robot.mass_matrix(d["poses"][0]), rtol=1e-9, atol=1e-12)
