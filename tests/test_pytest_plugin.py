"""The pytest plugin (entry point ``pytest11``): a user's five-line test file, run by pytester.

In a subprocess: an in-process run would re-import numpy's extension modules after pytester
restores ``sys.modules``."""

from __future__ import annotations

from paths import PROBLEMS

pytest_plugins = ["pytester"]

SPEC = PROBLEMS / "larby_two_link_gamma0p1.yaml"

#: The README's example: the paper's γ = 0.1 gains (Larby & Forni §V-A), one test per pose.
USER_FILE = '''
import pytest
from impedance_synth.testing import assert_l2_gain, poses_of
SPEC = {spec!r}
@pytest.mark.parametrize("pose", poses_of(SPEC))
def test_gamma(impedance_problem, pose):
    assert_l2_gain(impedance_problem(SPEC), k={k}, b={b}, gamma=0.1, at=pose)
'''


def _user_file(pytester, k, b):
    return pytester.makepyfile(test_user=USER_FILE.format(spec=str(SPEC), k=k, b=b))


def test_the_entry_point_registers_the_plugin():
    from importlib.metadata import entry_points

    found = {e.name: e.value for e in entry_points(group="pytest11")}
    assert found.get("impedance_synth") == "impedance_synth.testing.plugin"


def test_the_papers_gains_pass_one_test_per_pose(pytester):
    _user_file(pytester, (367.52, 1267.59), (82.57, 20.3))
    result = pytester.runpytest_subprocess("-v", "-p", "no:cacheprovider")
    result.assert_outcomes(passed=3)
    result.stdout.fnmatch_lines(["*test_gamma?a? PASSED*", "*test_gamma?b? PASSED*", "*test_gamma?c? PASSED*"])
    result.stdout.fnmatch_lines(["impedance_synth *: fixtures impedance_problem, impedance_result"])


def test_too_soft_gains_fail_with_the_pose_and_the_norm_and_no_deep_traceback(pytester):
    _user_file(pytester, (35.38, 293.61), (31.2, 14.32))
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    result.assert_outcomes(failed=3)
    out = result.stdout.str()
    result.stdout.fnmatch_lines(["*AssertionError: L2 gain ≤ γ = 0.1 fails for *larby_two_link_gamma0p1.yaml:",
                                 "*[[]hinf_norm[]] ‖F_d → y‖∞ ≤ γ at every pose: fails at 1 of 1: 'a' (q = [[]-1, 2.5708[]]):"
                                 " ‖F_d → y‖∞ = 0.149643 vs γ = 0.1 (ratio 1.5)"])
    # the frames of the toolbox are hidden: the user's line, then the message
    assert "impedance_synth/testing" not in out and "raise_unless_passed" not in out
    assert "assert_l2_gain(impedance_problem(SPEC)" in out


def test_fixtures_load_once_per_run(pytester, tmp_path):
    import impedance_synth as isx
    from impedance_synth.core.jsonio import write_json

    path = tmp_path / "r.json"
    write_json(path, isx.solve(PROBLEMS / "larby_two_link_gamma10.yaml").to_dict())
    pytester.makepyfile(test_fixtures=f'''
from impedance_synth.testing import assert_certified
SEEN = []
def test_one(impedance_problem, impedance_result):
    SEEN.append((impedance_problem({str(SPEC)!r}), impedance_result({str(path)!r})))
def test_two(impedance_problem, impedance_result):
    p, r = impedance_problem({str(SPEC)!r}), impedance_result({str(path)!r})
    assert p is SEEN[0][0] and r is SEEN[0][1] and p.method == "hinf"
    assert_certified(r)
''')
    pytester.runpytest_subprocess("-p", "no:cacheprovider").assert_outcomes(passed=2)
