"""``impedance-synth robot``: joints, limits and frame positions of an arm, by name, URDF or spec."""

from __future__ import annotations

import math

from typer.testing import CliRunner

from impedance_synth.cli.app import app
from paths import PROBLEMS

runner = CliRunner()


def _run(*args):
    return runner.invoke(app, ["robot", *map(str, args)], env={"COLUMNS": "200"})


def _row(output: str, first: str) -> list[str]:
    for line in output.splitlines():
        cells = [c.strip() for c in line.strip("│ ").split("│")]
        if cells and cells[0] == first:
            return cells
    raise AssertionError(f"no row {first!r} in:\n{output}")


def test_the_2link_end_effector_is_where_the_hand_computation_puts_it():
    """§V-A's arm, 1 m links: ee = (cos q1 + cos(q1 + q2), sin q1 + sin(q1 + q2)) in the vertical plane."""
    q1, q2 = 0.3, 1.2
    r = _run("planar_2link", "--q", q1, "--q", q2)
    assert r.exit_code == 0, r.output
    x, y, z = (float(c) for c in _row(r.output, "ee")[1:4])
    assert math.isclose(x, math.cos(q1) + math.cos(q1 + q2), abs_tol=5e-4)
    assert math.isclose(y, math.sin(q1) + math.sin(q1 + q2), abs_tol=5e-4)
    assert z == 0.0
    assert _row(r.output, "1")[1] == "joint1" and _row(r.output, "2")[1] == "joint2"


def test_an_example_robot_data_arm_by_name_lists_its_joints_and_limits():
    r = _run("example_robot_data:ur5")
    assert r.exit_code == 0, r.output
    assert "6 joints" in r.output
    assert _row(r.output, "1")[1] == "shoulder_pan_joint" and _row(r.output, "6")[1] == "wrist_3_joint"
    assert _row(r.output, "3")[2:4] == ["-3.142", "3.142"]  # the UR5 elbow, ±π


def test_a_spec_shows_its_robot_at_its_first_pose():
    r = _run(PROBLEMS / "coleman_panda_C1.yaml")
    assert r.exit_code == 0, r.output
    assert "7 joints" in r.output and _row(r.output, "1")[1] == "panda_joint1"
    assert _row(r.output, "1")[4] == "0.25"  # q* of case C1


def test_list_names_every_known_robot():
    from impedance_synth.robots import EXAMPLE_ROBOTS

    r = _run("--list")
    assert r.exit_code == 0
    for name in ("planar_2link", "panda", "iiwa14"):
        assert _row(r.output, name)
    for name, arm in EXAMPLE_ROBOTS.items():
        assert _row(r.output, "example_robot_data:" + name)[2] == arm.end_effector
    assert _row(r.output, "example_robot_data:kinova")[1] == "6"
    assert _row(r.output, "example_robot_data:z1")[1] == "6"  # gripper locked


def test_continuous_joints_show_as_such_and_a_bare_name_is_enough():
    """The Jaco²'s joints 1, 4, 6 are URDF continuous joints; its joint 2 is limited to [47°, 313°]."""
    r = _run("kinova", "--q", 7.0, "--q", 3.0, "--q", 1.0, "--q", 4.0, "--q", 2.0, "--q", -8.0)
    assert r.exit_code == 0, r.output
    assert "6 joints" in r.output and "end effector j2s6s200_end_effector" in r.output
    for number in ("1", "4", "6"):
        assert _row(r.output, number)[2:4] == ["continuous", "continuous"] and _row(r.output, number)[5] == "continuous"
    assert _row(r.output, "2")[2:4] == ["0.8203", "5.463"] and _row(r.output, "2")[5] == "revolute"
    assert _row(r.output, "6")[4] == "-8"  # angles are shown as given, not wrapped
    assert _run("example_robot_data:kinova").exit_code == 0


def test_wrong_input_is_named_with_exit_code_2():
    r = _run("gen3")
    assert r.exit_code == 2 and "unknown robot 'gen3'" in r.output and "example_robot_data:ur5" in r.output
    r = _run("example_robot_data:gen3")
    assert r.exit_code == 2 and "unknown robot 'gen3'" in r.output and "kinova" in r.output
    r = _run("panda", "--q", 1.0)
    assert r.exit_code == 2 and "--q: expected 7 joint values" in r.output
