"""Exit codes of the command line mean what they say, and text from data is never read as markup.

0 success; 1 no design, a failed simulation or a claim that fails; 2 a wrong spec,
result or option (any other error of the package's family); 3 a bug (any other
exception), reported with its traceback.
"""

from types import SimpleNamespace

import pytest
import typer
from typer.testing import CliRunner

import impedance_synth.methods.hinf.method as hinf_method
from impedance_synth.core.claims import Claim
from impedance_synth.cli.app import app
from impedance_synth.cli.common import EXIT_BUG, guarded
from impedance_synth.core.errors import (
    InfeasibleError,
    InputError,
    InputTypeError,
    SimulationError,
    SingularPoseError,
    SolverFailedError,
    SpecError,
    UnknownFrameError,
)
from paths import ROOT

TWO_LINK = ROOT / "problems" / "larby_two_link_gamma10.yaml"
BUG_LINE = "error: this is a bug in impedance_synth (please report it): "
runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def _raising(exc):
    def solve(*args, **kwargs):
        raise exc

    return solve


def _last_line(text: str) -> str:
    return text.rstrip("\n").splitlines()[-1]


@pytest.mark.parametrize("exc, name", [
    (ZeroDivisionError("float division by zero"), "ZeroDivisionError: float division by zero"),
    (ValueError("operands could not be broadcast together"), "ValueError: operands could not be broadcast together"),
    (KeyError("labels"), "KeyError: 'labels'"),
])
def test_unexpected_exception_is_a_bug_exit_3(monkeypatch, tmp_path, exc, name):
    monkeypatch.setattr(hinf_method, "solve", _raising(exc))
    out = tmp_path / "out"
    res = run("solve", TWO_LINK, "-o", out)
    assert res.exit_code == EXIT_BUG == 3, res.output
    assert "Traceback (most recent call last)" in res.stderr
    assert _last_line(res.stderr) == BUG_LINE + name
    assert not out.exists()


def test_bug_after_the_solve_is_caught_too(monkeypatch, tmp_path):
    # the whole body of a command runs inside `guarded`, printing included
    result = SimpleNamespace(name="fake", passed=True, to_dict=lambda: {"name": "fake"})
    monkeypatch.setattr(hinf_method, "solve", lambda *a, **k: result)
    monkeypatch.setattr(hinf_method, "print_result", _raising(IndexError("list index out of range")))
    res = run("solve", TWO_LINK, "-o", tmp_path)
    assert res.exit_code == 3, res.output
    assert _last_line(res.stderr) == BUG_LINE + "IndexError: list index out of range"


def test_bug_type_outside_builtins_is_qualified(monkeypatch, tmp_path):
    import numpy as np

    monkeypatch.setattr(hinf_method, "solve", _raising(np.linalg.LinAlgError("Singular matrix")))
    res = run("solve", TWO_LINK, "-o", tmp_path)
    assert res.exit_code == 3
    assert _last_line(res.stderr) == BUG_LINE + "numpy.linalg.LinAlgError: Singular matrix"


@pytest.mark.parametrize("exc, code, words", [
    (SpecError("gamma: must be positive, got 0"), 2, "error: gamma: must be positive, got 0"),
    (InputError("K must be symmetric"), 2, "error: K must be symmetric"),
    (InputTypeError("plants[1] must be a LinearPlant, got dict"), 2, "must be a LinearPlant"),
    (UnknownFrameError("unknown frame 'hand'"), 2, "error: unknown frame 'hand'"),
    (SingularPoseError("pose 2: J_c is singular"), 2, "error: pose 2: J_c is singular"),
    (InfeasibleError("LMI (8) has no solution"), 1, "error: status infeasible: LMI (8) has no solution"),
    (SolverFailedError("CLARABEL stopped"), 1, "error: solver failed: CLARABEL stopped"),
    (SimulationError("the state diverged at t = 0.3 s"), 1, "error: simulation failed: the state diverged"),
])
def test_package_errors_map_to_their_exit_codes(monkeypatch, tmp_path, exc, code, words):
    monkeypatch.setattr(hinf_method, "solve", _raising(exc))
    out = tmp_path / "out"
    res = run("solve", TWO_LINK, "-o", out)
    assert res.exit_code == code, res.output
    assert words in res.stderr
    assert "Traceback" not in res.output and "this is a bug" not in res.output
    assert not out.exists()


def test_file_that_cannot_be_written_exits_1(tmp_path):
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("")
    res = run("solve", TWO_LINK, "-o", blocker)
    assert res.exit_code == 1, res.output
    assert "cannot write" in res.stderr and "this is a bug" not in res.output


def test_usage_errors_stay_click_errors():
    res = run("solve")  # missing argument: click's usage error
    assert res.exit_code == 2
    assert "this is a bug" not in res.output


@pytest.mark.parametrize("exc", [typer.Exit(4), KeyboardInterrupt(), SystemExit(5)])
def test_guarded_lets_exits_and_interrupts_through(exc):
    with pytest.raises(type(exc)) as info:
        guarded(_raising(exc))
    assert info.value is exc


def test_every_command_runs_inside_guarded():
    from typer.main import get_command

    names = set(get_command(app).commands)
    assert {"solve", "verify", "demo", "problems", "sweep", "certify", "simulate", "compare", "compare-bounds", "export", "robot"} <= names
    for info in app.registered_commands:
        assert hasattr(info.callback, "__wrapped__"), info.callback  # `_guarded_command` wraps it
    # one command per name: a second registration under a taken name would hide the first
    given = [info.name or info.callback.__name__.replace("_", "-") for info in app.registered_commands]
    assert len(given) == len(set(given)), sorted(given)


def test_error_message_is_printed_literally(monkeypatch, tmp_path):
    message = "poses[2]: [red]not a number[/red] [bold]"
    monkeypatch.setattr(hinf_method, "solve", _raising(SpecError(message)))
    res = run("solve", TWO_LINK, "-o", tmp_path)
    assert res.exit_code == 2
    assert _last_line(res.stderr) == "error: " + message


def test_claim_names_and_details_are_printed_literally(monkeypatch, tmp_path):
    name = "K = L Q⁻¹ = [diag(k) diag(b)]"
    detail = "[red]λ[/red] at [nan, inf]"
    report = SimpleNamespace(passed=True, claims=[Claim(name, True, detail)])
    monkeypatch.setattr(hinf_method, "verify", lambda doc, **kw: report)
    f = tmp_path / "[bold]result.json"
    f.write_text('{"method": "hinf"}')
    res = run("verify", f)
    assert res.exit_code == 0, res.output
    assert name in res.stdout
    assert detail in res.stdout
    assert "verification of [bold]result.json" in res.stdout


def test_hinf_tables_print_labels_and_poses_literally():
    from rich.console import Console

    from impedance_synth.methods.hinf.report import print_hinf_result

    pose = SimpleNamespace(label=None, q=[float("nan"), float("inf")], hinf_norm=1.0, lmi_max_eig=-0.1)
    result = SimpleNamespace(
        name="two [link]", structure="diag", objective="min_gamma", k=[1.0], b=[2.0], labels=["[ee.x]"],
        units={"k": ["N/m"], "b": ["N·s/m"]}, poses=[pose, pose], gamma=10.0, passed=True, active_limits=["[k_max]"],
        status="optimal", solver="CLARABEL", worst_hinf_norm=1.0, timing={"total_s": 1.0, "solver_s": 0.5, "n_solves": 1},
    )
    console = Console(record=True, width=200)
    print_hinf_result(result, console)
    text = console.export_text()
    for words in ("two [link]", "[ee.x]", "[nan, inf]", "[k_max]"):
        assert words in text
    # poses are numbered from 1
    rows = [line for line in text.splitlines() if "[nan, inf]" in line]
    assert [r.split("│")[1].strip() for r in rows] == ["1", "2"]


@pytest.fixture(scope="module")
def two_link_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("result")
    res = run("solve", TWO_LINK, "-o", out, "-q")
    assert res.exit_code == 0, res.output
    import json

    return json.loads((out / "larby_two_link_gamma10.json").read_text())


@pytest.mark.parametrize("change, words", [
    (lambda d: d["gains"].update(k=["a", "b"]), "simulation.gains.k: expected numbers"),
    (lambda d: d["gains"].update(k=[[1.0, 2.0]]), "simulation.gains.k: expected 2 numbers, got shape (1, 2)"),
    (lambda d: d.update(gains="x"), "gains must be a mapping"),
    (lambda d: d.update(gamma="big"), "gamma must be a positive number"),
    (lambda d: d.update(spec_dir=5), "spec_dir must be a folder"),
    (lambda d: d.update(spec="nope"), "expected a mapping of fields"),
    (lambda d: d.update(method="flexible"), "cannot be simulated"),
])
def test_a_wrong_result_to_simulate_exits_2_naming_the_field(two_link_result, tmp_path, change, words):
    """Whatever a result file holds, simulating it is an error of the package (exit 2), never a bug."""
    import copy
    import json

    doc = copy.deepcopy(two_link_result)
    change(doc)
    path = tmp_path / "tampered.json"
    path.write_text(json.dumps(doc))
    res = run("simulate", path, "-o", tmp_path / "out", "--no-plots", "--duration", "0.2")
    assert res.exit_code == 2, res.output
    assert words in res.output and BUG_LINE not in res.output


def test_a_method_that_is_not_a_string_exits_2(tmp_path):
    path = tmp_path / "m.json"
    path.write_text('{"method": [1], "spec": {}}')
    res = run("verify", path)
    assert res.exit_code == 2 and "method must be a string" in res.output, res.output
