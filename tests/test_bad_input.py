"""Every input is checked where it is read, before any numerics: a corpus of bad inputs at the command line.

Each case is a spec, result, gains, region, scenario or URDF file (or an option) that an
audit found silently accepted or ending in a traceback.  Each must now exit 2 with one line
``error: …`` naming the file's field (and its line where the file has lines), print no
traceback, and write nothing.  The near-singular poses get a warning in the result instead,
up to the refusal level.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from impedance_synth.cli.app import app
from impedance_synth.core.jsonio import load_json, load_yaml
from impedance_synth.core.errors import SpecError
from paths import PROBLEMS

runner = CliRunner()
TWO_LINK = (PROBLEMS / "larby_two_link_gamma10.yaml").read_text()
DONAIRE = (PROBLEMS / "donaire_1dof.yaml").read_text()

#: A planar 2-link arm as a URDF: 1 m links of 3 kg as slender rods (I = m l²/12 about the centre).
TWO_LINK_URDF = """<robot name="two_link">
  <link name="base"/>
  <link name="link1"><inertial><origin xyz="0.5 0 0"/><mass value="3"/>
    <inertia ixx="0.001" iyy="0.25" izz="0.25" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0.5 0 0"/><mass value="3"/>
    <inertia ixx="0.001" iyy="0.25" izz="0.25" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="ee"/>
  <joint name="joint1" type="revolute"><parent link="base"/><child link="link1"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="10"/></joint>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="1 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-6.2832" upper="6.2832" effort="100" velocity="10"/></joint>
  <joint name="ee_joint" type="fixed"><parent link="link2"/><child link="ee"/><origin xyz="1 0 0"/></joint>
</robot>
"""
URDF_SPEC = """name: urdf_two_link
method: hinf
robot: {urdf: arm.urdf}
operation_space:
  - {type: frame_position, frame: ee, axes: [x, y]}
disturbance: {at: same, W1: [1.0, 10.0], W2: [0.01, 0.1]}
poses:
  - [-1.0, pi/2 + 1.0]
  - [0.0, pi/2]
gamma: 10.0
"""


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def replaced(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def assert_refused(res, *words: str, written: Path | None = None) -> str:
    """Exit 2, one line ``error: …`` holding ``words`` (regular expressions), no traceback, nothing written."""
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and "this is a bug" not in res.output, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    for w in words:
        assert re.search(w, lines[0]), (w, lines[0])
    if written is not None:
        assert not written.exists() or not any(written.iterdir()), sorted(written.iterdir())
    return lines[0]


def solve_text(tmp_path: Path, text: str, name: str = "spec.yaml", *extra):
    spec = tmp_path / name
    spec.write_text(text)
    out = tmp_path / "out"
    return run("solve", spec, "-o", out, "-q", *extra), out


@pytest.fixture(scope="module")
def two_link_result(tmp_path_factory) -> Path:
    """The shipped 2-link problem solved once: a result to tamper with."""
    out = tmp_path_factory.mktemp("result")
    res = run("solve", PROBLEMS / "larby_two_link_gamma10.yaml", "-o", out, "-q")
    assert res.exit_code == 0, res.output
    return out / "larby_two_link_gamma10.json"


# --------------------------------------------------------------------------- 1. keys given twice
@pytest.mark.parametrize("old, new, words", [
    # the second gamma used to win: the design was solved at 0.001
    ("gamma: 10.0", "gamma: 10.0\ngamma: 0.001", [r"spec\.yaml: line 27: duplicate key 'gamma' \(first at line 26\)"]),
    # a second structure gave a full design
    ("  structure: diagonal        # LMI 2", "  structure: diagonal\n  structure: full",
     [r"line 29: synthesis: duplicate key 'structure' \(first at line 28\)"]),
    ("  - {type: frame_position, frame: ee, axes: [x, y]}", "  - {type: frame_position, frame: ee, frame: elbow, axes: [x]}",
     [r"line 16: operation_space\[1\]: duplicate key 'frame'"]),
    ("  m2: 3.0            # kg", "  m2: 3.0\n  m2: 30.0", [r"robot: duplicate key 'm2'"]),
])
def test_a_key_given_twice_in_a_spec_is_refused(tmp_path, old, new, words):
    res, out = solve_text(tmp_path, replaced(TWO_LINK, old, new))
    assert_refused(res, *words, written=out)


def test_keys_merged_from_an_anchor_may_still_be_overridden():
    doc = load_yaml("base: &b {W1: 1, W2: 2}\ndisturbance:\n  <<: *b\n  W2: 3\n", "s.yaml")
    assert doc["disturbance"] == {"W1": 1, "W2": 3}


def test_a_gains_file_with_two_gains_keys_is_refused(tmp_path):
    spec = load_yaml(TWO_LINK, "spec")
    gains = tmp_path / "gains.yaml"
    text = "spec:\n" + "".join(f"  {line}\n" for line in json.dumps(spec, indent=1).splitlines())
    gains.write_text(text + "gains: {k: [1000, 1000], b: [100, 100]}\ngains: {k: [35.38, 293.61], b: [31.2, 14.32]}\n"
                     "gamma: 10\n")
    assert_refused(run("verify", gains), r"gains\.yaml: line \d+: duplicate key 'gains' \(first at line \d+\)")


def test_a_result_with_a_key_twice_is_refused(two_link_result, tmp_path):
    text = two_link_result.read_text()
    bad = tmp_path / "r.json"
    bad.write_text(replaced(text, '"gamma": 10.0,', '"gamma": 10.0,\n  "gamma": 0.5,'))
    assert_refused(run("verify", bad), r"r\.json: line \d+: duplicate key 'gamma'")
    nested = tmp_path / "nested.json"
    nested.write_text(replaced(text, '"k": [', '"k": [1, 1],\n    "k": ['))
    assert_refused(run("verify", nested), r"nested\.json: line \d+: gains: duplicate key 'k'")


def test_region_scenario_and_sweep_files_refuse_a_key_twice(two_link_result, tmp_path):
    region = tmp_path / "region.yaml"
    region.write_text("box:\n  q1: -0.1..0.1\n  q1: -3..3\n")
    out = tmp_path / "cert"
    assert_refused(run("certify", two_link_result, "--region", region, "-n", 4, "-o", out, "-q"),
                   r"region: region\.yaml: line 3: box: duplicate key 'q1'", written=out)
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text("duration: 1.0\nduration: 1e4\n")
    sim = tmp_path / "sim"
    assert_refused(run("simulate", two_link_result, "-s", scenario, "-o", sim),
                   r"scenario\.yaml: line 2: duplicate key 'duration'", written=sim)
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(replaced(TWO_LINK, "gamma: 10.0", "gamma: 10.0\nsweep:\n  parameters:\n    gamma: [1, 10]\n"
                              "    gamma: [0.1]"))
    assert_refused(run("sweep", sweep, "-o", tmp_path / "sw", "-q"), r"line 30: sweep\.parameters: duplicate key 'gamma'",
                   written=tmp_path / "sw")


def test_a_record_line_with_a_key_twice_is_refused_not_guessed(tmp_path):
    from impedance_synth.workflows.parallel import RecordLog

    path = tmp_path / "r.jsonl"
    path.write_text('{"key": "a", "status": "pass"}\n{"key": "b", "status": "pass", "status": "fail"}\n')
    with pytest.raises(SpecError, match=r"r\.jsonl: line 2: duplicate key 'status'"):
        with RecordLog(path):
            pass
    with RecordLog(path.with_name("other.jsonl")):  # the lock of the refused log was released
        pass
    path.write_text('{"key": "a"}\nnot json\n')  # a line that is not JSON is redone, as before
    with RecordLog(path) as log:
        assert list(log.records) == ["a"]


# --------------------------------------------------------------------------- 2. robot models
def _urdf_case(tmp_path: Path, urdf: str):
    (tmp_path / "arm.urdf").write_text(urdf)
    return solve_text(tmp_path, URDF_SPEC)


def test_the_two_link_urdf_solves(tmp_path):
    res, out = _urdf_case(tmp_path, TWO_LINK_URDF)
    assert res.exit_code == 0, res.output


@pytest.mark.parametrize("old, new, words", [
    # Pinocchio printed "Could not parse inertial element", dropped the link's inertia and exited 0
    ('<mass value="3"/>', '<mass value="nan"/>', [r"link 'link1': inertial\.mass: 'nan' is not a finite number"]),
    ('<mass value="3"/>', '<mass value="inf"/>', [r"link 'link1': inertial\.mass: 'inf' is not a finite number"]),
    ('<mass value="3"/>', '<mass value="three"/>', [r"inertial\.mass: 'three' is not a finite number"]),
    # a traceback (a singular Λ) before
    ('<mass value="3"/>', '<mass value="-3"/>', [r"link 'link1': inertial\.mass: -3 kg is outside \[0, 100000\] kg"]),
    ('<mass value="3"/>', '<mass value="1e300"/>', [r"inertial\.mass: 1e\+300 kg is outside"]),
    ('iyy="0.25"', 'iyy="nan"', [r"link 'link1': inertial\.inertia\.iyy: 'nan' is not a finite number"]),
    ('iyy="0.25"', 'iyy="-1"', [r"link 'link1': inertial\.inertia: not positive semidefinite"]),
    ('ixx="0.001" iyy="0.25" izz="0.25"', 'ixx="0.01" iyy="0.01" izz="0.25"',
     [r"link 'link1': inertial\.inertia: principal moments .* break the triangle inequality"]),
    ('ixx="0.001" iyy="0.25" izz="0.25"', 'ixx="1e9" iyy="1e9" izz="1e9"', [r"radius of gyration above 100 m"]),
    ('<mass value="3"/>', '<mass value="0"/>', [r"link 'link1': inertial\.inertia: a link of mass 0 has rotational"]),
    ('lower="-6.2832" upper="6.2832"', 'lower="1" upper="-1"', [r"joint 'joint1': limit: lower 1 is above upper -1"]),
    ('lower="-6.2832" upper="6.2832"', 'lower="-inf" upper="6.2832"', [r"joint 'joint1': limit\.lower: '-inf'"]),
    ('<origin xyz="1 0 0"/>\n    <axis', '<origin xyz="nan 0 0"/>\n    <axis', [r"joint 'joint2': origin\.xyz: 'nan'"]),
    ('<origin xyz="0.5 0 0"/>', '<origin xyz="0.5 0" />', [r"link 'link1': inertial\.origin\.xyz: expected 3 numbers"]),
    ('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', [r"joint 'joint1': axis\.xyz: a joint axis of zero length"]),
    ('<robot name="two_link">', '<robot name="two_link"><link', [r"arm\.urdf: not valid XML"]),
])
def test_a_urdf_that_is_not_physical_is_refused(tmp_path, old, new, words):
    res, out = _urdf_case(tmp_path, replaced(TWO_LINK_URDF, old, new))
    assert_refused(res, r"robot\.urdf: ", *words, written=out)


def test_a_urdf_whose_joint_moves_no_mass_is_named_at_its_pose(tmp_path):
    massless = re.sub(r'(<link name="link2"><inertial>.*?)<mass value="3"/>\s*<inertia [^/]*/>',
                      r'\1<mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/>',
                      TWO_LINK_URDF, flags=re.S)
    assert massless != TWO_LINK_URDF
    res, out = _urdf_case(tmp_path, massless)
    assert_refused(res, r"pose 1: the joint-space inertia M\(q\) of 'arm' is not positive definite", written=out)


def test_the_model_pinocchio_built_holds_the_files_mass(tmp_path, monkeypatch):
    """Had the parser dropped a link's inertial, the total mass would tell (a second line of defence)."""
    import impedance_synth.robots.named as named

    monkeypatch.setattr(named, "check_urdf", lambda path: 9.0)  # the XML says 9 kg, the model holds 6
    (tmp_path / "arm.urdf").write_text(TWO_LINK_URDF)
    with pytest.raises(SpecError, match=r"robot\.urdf: arm\.urdf: Pinocchio's model holds 6 kg of the file's 9 kg"):
        named.from_urdf(tmp_path / "arm.urdf")


def test_every_shipped_robot_passes_the_physical_checks():
    from impedance_synth.robots.named import EXAMPLE_ROBOTS, example_robot_arm, iiwa14, panda

    assert [example_robot_arm(name).n > 0 for name in EXAMPLE_ROBOTS] == [True] * len(EXAMPLE_ROBOTS)
    assert iiwa14().n == panda().n == 7


# --------------------------------------------------------------------------- 3. huge and non-finite numbers, binary files
@pytest.mark.parametrize("old, new, words", [
    ("  m1: 3.0            # kg", "  m1: 1e300", [r"robot\.m1: 1e\+300 is beyond ±1e\+100"]),  # was a traceback
    ("  m1: 3.0            # kg", "  m1: 1e6", [r"robot\.m1: Input should be less than or equal to (100000|1e\+05)"]),
    ("gamma: 10.0", "gamma: " + "1" * 400, [r"line 26: gamma: a number of 400 characters"]),  # was a traceback
    ("gamma: 10.0", 'gamma: "' + "1" * 400 + '"', [r"gamma: .*an expression of 400 characters"]),
    ("gamma: 10.0", "gamma: 1e308", [r"gamma: .*1e\+308 is beyond ±1e\+100"]),  # reached the solver
    ("gamma: 10.0", "gamma: 1e7", [r"gamma: gamma must be within \[1e-06, 1e\+06\]"]),
    ("gamma: 10.0", "gamma: 1.0e+308", [r"line 26: gamma: 1\.0e\+308 is beyond ±1e\+100"]),
    ("gamma: 10.0", "gamma: .inf", [r"line 26: gamma: \.inf is not a finite number"]),
    ("gamma: 10.0", "gamma: 1e-9", [r"gamma: gamma must be within"]),
    ("  - [0.0, pi/2]", "  - [0." + "1" * 5000 + ", pi/2]", [r"line 23: poses\[2\]\[1\]: a number of 5002 characters"]),
    ("  - [0.0, pi/2]", "  - [" + "1" * 5000 + ", pi/2]", [r"line 23: poses\[2\]\[1\]: a number of 5000 characters"]),
    ("  - [0.0, pi/2]", "  - [.nan, pi/2]", [r"line 23: poses\[2\]\[1\]: \.nan is not a finite number"]),
    ("  - [0.0, pi/2]", "  - [1e200, pi/2]", [r"poses: pose 2: .*1e\+200 is beyond"]),
    ("gamma: 10.0", "gamma: __import__('os').system('true')", [r"gamma: .*cannot parse|only numbers"]),
])
def test_huge_and_non_finite_numbers_in_a_spec_are_refused(tmp_path, old, new, words):
    res, out = solve_text(tmp_path, replaced(TWO_LINK, old, new))
    assert_refused(res, *words, written=out)


@pytest.mark.parametrize("old, new, words", [
    ("  n_samples: 2001", "  n_samples: .nan", [r"line 41: simulation\.n_samples: \.nan is not a finite number"]),
    ("  n_samples: 2001", "  n_samples: 2001.5", [r"simulation\.n_samples: a whole number within \[2, 1e\+06\]"]),
    ("  n_samples: 2001", "  n_samples: true", [r"simulation\.n_samples: a whole number"]),
    ("  t_final: 5.0 ", "  t_final: .inf ", [r"simulation\.t_final: \.inf is not a finite number"]),
    ("  step: {joint: 1, value: 1.0}", "  step: {joint: 1, value: 1.0, valeu: 2}", [r"simulation\.step: unknown field"]),
])
def test_the_options_of_a_flexible_simulation_are_checked(tmp_path, old, new, words):
    res, out = solve_text(tmp_path, replaced(DONAIRE, old, new))
    assert_refused(res, *words, written=out)


@pytest.mark.parametrize("name", ["spec.yaml", "spec.json"])
def test_a_binary_file_is_refused(tmp_path, name):
    spec = tmp_path / name
    spec.write_bytes(bytes(range(256)) * 4)
    out = tmp_path / "out"
    assert_refused(run("solve", spec, "-o", out), rf"{name}: not a text file: byte 0x80 at offset 128", written=out)
    assert_refused(run("verify", spec), rf"{name}: not a text file")
    nul = tmp_path / "nul.yaml"
    nul.write_bytes(TWO_LINK.encode() + b"\x00")
    assert_refused(run("solve", nul, "-o", out), r"nul\.yaml: not a text file: a NUL byte at offset")


def test_a_binary_urdf_and_region_are_refused(two_link_result, tmp_path):
    (tmp_path / "arm.urdf").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    res, out = solve_text(tmp_path, URDF_SPEC)
    assert_refused(res, r"arm\.urdf: not a text file", written=out)
    region = tmp_path / "region.yaml"
    region.write_bytes(b"\xff\xfe" + bytes(range(256)))
    assert_refused(run("certify", two_link_result, "--region", region, "-n", 3, "-o", tmp_path / "c", "-q"),
                   r"region: region\.yaml: not a text file", written=tmp_path / "c")


@pytest.mark.parametrize("old, new, words", [
    ('"total_s": ', '"total_s": Infinity, "x": ', [r"line \d+: timing\.total_s: Infinity is not a finite number"]),
    ('"gamma": 10.0,', '"gamma": NaN,', [r"line \d+: gamma: NaN is not a finite number"]),
    ('"gamma": 10.0,', '"gamma": 1e999,', [r"line \d+: gamma: 1e999 is beyond ±1e\+100"]),
    ('"gamma": 10.0,', '"gamma": ' + "1" * 400 + ",", [r"line \d+: gamma: a number of 400 characters"]),
    ('"k": [', '"k": [-Infinity, ', [r"gains\.k\[1\]: -Infinity is not a finite number"]),
])
def test_non_finite_and_huge_numbers_in_a_result_are_refused(two_link_result, tmp_path, old, new, words):
    bad = tmp_path / "r.json"
    bad.write_text(replaced(two_link_result.read_text(), old, new))
    assert_refused(run("verify", bad), r"r\.json: ", *words)


def test_non_finite_numbers_in_any_result_are_refused_before_its_method(tmp_path):
    modal = tmp_path / "modal.json"
    modal.write_text('{"method": "modal", "modes": [{"zeta": 0.7, "omega_n": Infinity}]}')
    assert_refused(run("verify", modal), r"modal\.json: line 1: modes\[1\]\.omega_n: Infinity is not a finite number")


def test_timing_of_a_result_must_be_finite_through_the_python_api_too(two_link_result):
    from impedance_synth.methods.hinf.method import verify

    doc = json.loads(two_link_result.read_text())
    doc["timing"]["total_s"] = float("inf")
    with pytest.raises(SpecError, match=r"timing\.total_s must be a finite number of seconds"):
        verify(doc)


# --------------------------------------------------------------------------- 4. ranges and types
@pytest.mark.parametrize("old, new, words", [
    ("W1: [1.0, 10.0] ", "W1: [-1, 10] ", [r"disturbance\.W1: weights must be positive, within \[1e-06, 1e\+06\].*got -1"]),
    ("W1: [1.0, 10.0] ", "W1: [0, 0] ", [r"disturbance\.W1: weights must be positive.*got 0"]),
    ("W2: [0.01, 0.1] ", "W2: 0 ", [r"disturbance\.W2: weights must be positive"]),
    ("W1: [1.0, 10.0] ", "W1: [[1, 2], [0, 1]] ", [r"disturbance\.W1: a full weight matrix must be symmetric"]),
    ("W1: [1.0, 10.0] ", "W1: [[1, 2], [2, 1]] ", [r"disturbance\.W1: a full weight matrix must be positive definite"]),
    ("  - [0.0, pi/2]", "  - [100, pi/2]", [r"pose 2, joint 1: 100 is beyond ±4π"]),
    ("  - [0.0, pi/2]", "  - [90, 45]", [r"pose 2, joint 1: 90 is beyond ±4π .* rad, not degrees"]),
    ("pose_labels: [a, b, c]", "pose_labels: [a, a, c]", [r"pose_labels: 'a' is given twice \(entries 1 and 2\)"]),
    ("  l1: 1.0            # m (§V-A)", "  l1: 0", [r"robot\.l1: Input should be greater than or equal to 0\.001"]),
    ("  m2: 3.0            # kg", "  m2: -3", [r"robot\.m2: Input should be greater than or equal to (1e-06|0\.000001)"]),
    ("  m2: 3.0            # kg", "  m2: true", [r"robot\.m2: expected a number, got True"]),
    ("  m2: 3.0            # kg", "  m2: 3 kg", [r"robot\.m2: .*cannot parse '3 kg'"]),
    ("  structure: diagonal        # LMI 2", "  structure: diagonal\n  max_jacobian_condition: 1e9",
     [r"synthesis\.max_jacobian_condition: Input should be less than or equal to (1e\+08|100000000)"]),
    ("  structure: diagonal        # LMI 2", "  structure: diagonal\n  control_rate: 1.0e+9",
     [r"synthesis\.control_rate: Input should be less than or equal to 1000000"]),
    ("  - {type: frame_position, frame: ee, axes: [x, y]}", "  - {type: joints, joints: [1.0, 2]}",
     [r"operation_space\[1\]\.joints\[1\]"]),
])
def test_values_outside_their_ranges_are_refused(tmp_path, old, new, words):
    res, out = solve_text(tmp_path, replaced(TWO_LINK, old, new))
    assert_refused(res, *words, written=out)


def test_the_ranges_are_in_the_spec_reference():
    """The generated reference prints each field's bounds from the schema itself."""
    import sys

    from paths import ROOT

    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    try:
        from spec_reference import _constraints
    finally:
        sys.path.pop(0)
    from impedance_synth.methods.schema import RobotSpec, SynthesisSpec

    assert _constraints(RobotSpec.model_fields["m1"]) == "≥ 1e-06; ≤ 100000"
    assert _constraints(RobotSpec.model_fields["l2"]) == "≥ 0.001; ≤ 100"
    assert "≤ 1e+08" in _constraints(SynthesisSpec.model_fields["max_jacobian_condition"])


def test_whole_numbers_are_integers(tmp_path):
    study = """name: m
method: modal
M: [[2, 0], [0, 1]]
J: [[1, 0], [0, 1]]
K_C: [100, 100]
C_C: [10, 10]
study: {element: [1, 1], values: {start: 1, stop: 10, num: 5.5}}
"""
    res, out = solve_text(tmp_path, study)
    assert_refused(res, r"study\.values\.RangeSpec\.num|study\.values.*num", written=out)


# --------------------------------------------------------------------------- 5. near-singular poses
def test_a_near_singular_pose_is_refused_naming_it(tmp_path):
    # cond J_c 5e7 was under the old limit of 1e8: k = 4.7e11 N/m came back with no warning
    res, out = solve_text(tmp_path, replaced(TWO_LINK, "  - [0.0, pi/2]", "  - [0, 1e-7]"))
    assert_refused(res, r"pose 2 \(b\) q = \[0, 1e-07\]: J_c is singular or nearly so \(condition number 5e\+07 > 1e\+06\)",
                   r"raise synthesis\.max_jacobian_condition \(at most 1e\+08\)", written=out)


def test_a_pose_beyond_the_warning_level_is_named_in_the_results_warnings(tmp_path):
    res, out = solve_text(tmp_path, replaced(TWO_LINK, "  - [0.0, pi/2]", "  - [0, 2e-3]"))
    assert res.exit_code == 0, res.output
    path = out / "larby_two_link_gamma10.json"
    doc = json.loads(path.read_text())
    (w,) = doc["warnings"]
    assert re.match(r"poses\[2\] \(b\): J_c is near-singular, condition number 2\.5e\+03 > 1000", w), w
    assert run("verify", path).exit_code == 0  # verify recomputes the same warning
    doc["warnings"] = []
    path.write_text(json.dumps(doc))
    assert_refused(run("verify", path), r"warnings: 0 entries stored, 1 recomputed")


def test_a_raised_limit_accepts_a_near_singular_pose_with_its_warning(tmp_path):
    text = replaced(TWO_LINK, "  - [0.0, pi/2]", "  - [0, 1e-5]")
    text = replaced(text, "  structure: diagonal        # LMI 2", "  structure: diagonal\n  max_jacobian_condition: 1e8")
    res, out = solve_text(tmp_path, text)
    assert res.exit_code == 0, res.output
    (w,) = json.loads((out / "larby_two_link_gamma10.json").read_text())["warnings"]
    assert "poses[2] (b): J_c is near-singular, condition number 5e+05" in w


def test_no_shipped_problem_gets_a_near_singular_warning():
    from impedance_synth.methods.build import build_problem
    from impedance_synth.methods.hinf.method import spec_warnings
    from impedance_synth.methods.schema import parse_spec

    checked = 0
    for path in sorted(PROBLEMS.glob("*.yaml")):
        doc = load_yaml(path.read_text(), path.name)
        if doc.get("method", "hinf") != "hinf":
            continue
        doc.pop("sweep", None)
        spec = parse_spec(doc, path.name)
        problem = build_problem(spec, PROBLEMS)
        assert not [w for w in spec_warnings(spec, problem) if "near-singular" in w], path.name
        checked += 1
    assert checked >= 10


# --------------------------------------------------------------------------- options
@pytest.mark.parametrize("args, words", [
    (("verify", "{result}", "--gamma", "1e308"), [r"verify option gamma must be within \[1e-06, 1e\+06\]"]),
    (("certify", "{result}", "-n", "3", "--seed", "-1"), [r"seed: .* whole number >= 0, got -1"]),
    (("certify", "{result}", "-n", "3", "--min-damping-ratio", "nan"), [r"min_damping_ratio: .* within \[-1, 1\]"]),
    (("certify", "{result}", "-n", "3", "--gamma", "inf"), [r"gamma: the bound to check against"]),
    (("certify", "{result}", "-n", "3", "--region", "box:q1=0..1e200"), [r"region: q1 .*beyond ±1e\+100"]),
    (("robot", str(PROBLEMS / "larby_two_link_gamma10.yaml"), "--q", "1e200", "--q", "0"), [r"--q, joint 1: 1e\+200 is beyond"]),
    (("simulate", "{result}", "--control-rate", "1e99"), [r"control_rate: Input should be less than or equal to 1000000"]),
])
def test_options_are_held_to_the_ranges_of_the_fields(two_link_result, tmp_path, args, words):
    out = tmp_path / "out"
    args = [a.format(result=two_link_result) for a in args]
    if args[0] in ("certify", "simulate"):
        args += ["-o", str(out)]
    assert_refused(run(*args), *words, written=out)


# --------------------------------------------------------------------------- the readers
def test_the_readers_name_line_and_field():
    with pytest.raises(SpecError, match=r"^r\.json: line 3: a: duplicate key 'b' \(first at line 2\)$"):
        load_json('{"a":\n  {"b": 1,\n   "b": 2}}', "r.json")
    with pytest.raises(SpecError, match=r"^r\.json: line 1: \[2\]\.q: -Infinity is not a finite number"):
        load_json('[{}, {"q": -Infinity}]', "r.json")
    with pytest.raises(SpecError, match=r"^r\.json: not valid JSON: nested too deeply"):
        load_json("[" * 100_000, "r.json")
    with pytest.raises(SpecError, match=r"^s\.yaml: not valid YAML: line 2, column 1: did not find expected"):
        load_yaml("x: [1, 2\n", "s.yaml")
    assert load_json('{"ok": [1, 2.5, "x", null, true, 1e100]}') == {"ok": [1, 2.5, "x", None, True, 1e100]}


def test_the_yaml_reader_is_libyamls_parser():
    """The checks sit on the constructor; the parser stays libyaml's (speed is measured by the benchmarks)."""
    import yaml

    import impedance_synth.core.jsonio as jsonio

    load_yaml("a: 1", "s.yaml")
    assert issubclass(jsonio._LOADER, getattr(yaml, "CSafeLoader", yaml.SafeLoader))
