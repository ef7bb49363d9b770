"""A boundary γ printed by the command line can be used: a solve at the printed value succeeds.

The smallest γ of a design (``gamma: minimize``) and the best γ an infeasible solve names are
printed rounded up at their digits from γ*·(1 + BOUNDARY_RTOL): ``{:.6g}`` rounds to the nearest
and prints 0.00817928 for γ* = 0.0081792828 of the 2-link min-γ problem, where the fixed-γ
SDP is infeasible or stops.
"""

from __future__ import annotations

import json
import re

import pytest
import yaml
from typer.testing import CliRunner

from impedance_synth.cli.app import app
from impedance_synth.core.rounding import round_up
from impedance_synth.design.hinf.diagnose import BOUNDARY_RTOL, boundary_gamma
from paths import PROBLEMS

MIN_GAMMA = PROBLEMS / "larby_two_link_min_gamma.yaml"
runner = CliRunner()


def _run(*args):
    return runner.invoke(app, [str(a) for a in args])


def _output(res) -> str:
    """The output on one line (rich wraps long lines at the terminal's width)."""
    return " ".join(res.output.split())


def _spec_at(tmp_path, gamma, **synthesis) -> str:
    spec = yaml.safe_load(MIN_GAMMA.read_text())
    spec["gamma"] = gamma
    spec["synthesis"].update(synthesis)
    path = tmp_path / f"at_{len(list(tmp_path.iterdir()))}.yaml"
    path.write_text(yaml.safe_dump(spec, allow_unicode=True))
    return path


def test_round_up_prints_on_the_safe_side():
    assert round_up(0.0081792800046, 6) == 0.00817929
    assert f"{round_up(0.0081792800046, 6):.6g}" == "0.00817929"
    assert round_up(0.00817928, 6) == 0.00817928  # already at its digits
    assert round_up(0.00817928, 6, 1e-6) == 0.00817929  # the safety moves it up one digit
    assert round_up(10.0, 6) == 10.0 and round_up(999999.5, 6) == 1e6
    assert round_up(-0.0012345678, 3) == -0.00123  # towards +∞
    for x in (0.0, float("inf")):
        assert round_up(x, 3) == x
    with pytest.raises(ValueError, match="digits"):
        round_up(1.0, 0)
    g = 0.0081792800046
    assert g * (1 + BOUNDARY_RTOL) <= boundary_gamma(g) <= g * (1 + BOUNDARY_RTOL + 1e-5)


@pytest.mark.parametrize("objective", ["feasibility", "compliant"])
def test_the_printed_min_gamma_solves(tmp_path, objective):
    res = _run("solve", MIN_GAMMA, "-o", tmp_path / "out")
    assert res.exit_code == 0, res.output
    printed = re.search(r"min γ ([0-9.e+-]+) \(rounded up", _output(res))
    assert printed, res.output
    gamma = float(printed.group(1))
    g_star = json.loads((tmp_path / "out" / "larby_two_link_min_gamma.json").read_text())["gamma"]
    # printed: γ*·(1 + BOUNDARY_RTOL) rounded up at six digits, so at or above it, and the
    # nearest rounding of γ* itself ({:.6g}) may be below γ*, where the fixed-γ SDP fails
    assert gamma == boundary_gamma(g_star) and gamma >= g_star * (1 + BOUNDARY_RTOL)
    assert len(f"{gamma:.6g}".lstrip("0.").replace(".", "").rstrip("0")) <= 6
    res = _run("solve", _spec_at(tmp_path, gamma, objective=objective), "-o", tmp_path / "out")
    assert res.exit_code == 0, res.output


def test_the_best_gamma_of_an_infeasible_solve_solves(tmp_path):
    res = _run("solve", _spec_at(tmp_path, 0.005), "-o", tmp_path / "out")
    assert res.exit_code == 1, res.output
    printed = re.search(r"best γ achievable with these limits is ([0-9.e+-]+) \(rounded up", _output(res))
    assert printed, res.output
    res = _run("solve", _spec_at(tmp_path, float(printed.group(1))), "-o", tmp_path / "out")
    assert res.exit_code == 0, res.output
    assert "every claim holds" in res.output
