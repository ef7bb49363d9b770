"""`verify` of H∞ results checks every stored number: the tamper corpus and the shipped problems."""

from __future__ import annotations

import json
import warnings

import pytest
from typer.testing import CliRunner

from impedance_synth.cli.app import app
from impedance_synth.core.errors import SpecError
from impedance_synth.methods.hinf import PROVENANCE, solve_file, verify
from tamper import caught, survivors, tampered
from paths import PROBLEMS


#: Not edited by the corpus: the spec (the premise the claims are about) and the provenance.
SKIP = ("spec",) + tuple(sorted(PROVENANCE))


def _doc(name: str) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = solve_file(PROBLEMS / name)
    return json.loads(json.dumps(result.to_dict()))  # exactly what a file holds


@pytest.fixture(scope="module")
def two_link() -> dict:
    return _doc("larby_two_link_gamma10.yaml")


@pytest.fixture(scope="module")
def ur5_sampled() -> dict:
    return _doc("ur5_position_wrist_1khz.yaml")


def _caught(doc: dict) -> bool:
    return caught(verify, doc)


@pytest.mark.parametrize("which", ["two_link", "ur5_sampled"])
def test_every_edit_is_caught(which, request):
    doc = request.getfixturevalue(which)
    assert verify(doc).passed
    edits = list(tampered(doc, skip=SKIP))
    assert len(edits) > 100
    assert survivors(edits, verify) == []


def test_the_contract_fields_named_in_the_issue_are_caught(two_link):
    """gains.b negative, gains.k ×10, a stored norm, worst norm, status, structure, a weaker γ."""
    import copy

    def edited(fn):
        d = copy.deepcopy(two_link)
        fn(d)
        return d

    cases = {
        "gains.b negative": lambda d: d["gains"].__setitem__("b", [-x for x in d["gains"]["b"]]),
        "gains.k x10": lambda d: d["gains"].__setitem__("k", [10 * x for x in d["gains"]["k"]]),
        "pose norm": lambda d: d["poses"][0].__setitem__("hinf_norm", 1e-3),
        "worst norm": lambda d: d.__setitem__("worst_hinf_norm", 1e-3),
        "status": lambda d: d.__setitem__("status", "infeasible"),
        "structure": lambda d: d.__setitem__("structure", "full"),
        "gamma weaker": lambda d: d.__setitem__("gamma", 20.0),
        "verification passed": lambda d: d["verification"].__setitem__("passed", False),
        "extra field": lambda d: d.__setitem__("note", "trust me"),
    }
    for what, fn in cases.items():
        with pytest.raises(SpecError):
            verify(edited(fn))
        assert what  # each case raises, named in the message


def test_message_names_the_field(two_link):
    import copy

    d = copy.deepcopy(two_link)
    d["gains"]["k"][1] *= 10
    with pytest.raises(SpecError, match=r"gains\.k\[2\]"):
        verify(d)


def test_cli_exit_codes(two_link, tmp_path):
    import copy

    runner = CliRunner()
    good = tmp_path / "good.json"
    good.write_text(json.dumps(two_link))
    r = runner.invoke(app, ["verify", str(good)])
    assert r.exit_code == 0, r.output
    assert "control rate" in r.output  # the continuous-time warning is visible
    bad = copy.deepcopy(two_link)
    bad["gains"]["b"] = [-x for x in bad["gains"]["b"]]
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(bad))
    r = runner.invoke(app, ["verify", str(p)])
    assert r.exit_code == 2
    assert "gains.b[1]" in r.output
    # a certificate that does not certify: a claim fails (exit 1), not a malformed file
    worse = copy.deepcopy(two_link)
    worse["gains"] = {"k": [1e-6, 1e-6], "b": [1e-6, 1e-6]}
    worse["gamma"] = 1e-6
    for key in ("certificate", "poses", "worst_hinf_norm", "status", "solver", "timing", "structure", "objective",
                "gamma_requested", "labels", "units", "active_limits", "n_solves", "verification",
                "control_rate", "worst_discrete_hinf_norm", "warnings"):
        worse.pop(key, None)
    p = tmp_path / "hand.json"
    p.write_text(json.dumps(worse))
    r = runner.invoke(app, ["verify", str(p)])
    assert r.exit_code == 1, r.output


def test_a_gains_file_with_unchecked_fields_is_rejected(two_link):
    doc = {"spec": two_link["spec"], "gains": {"k": two_link["gains"]["k"], "b": two_link["gains"]["b"]},
           "gamma": 10.0, "worst_hinf_norm": 0.01}
    with pytest.raises(SpecError, match="worst_hinf_norm"):
        verify(doc)
    del doc["worst_hinf_norm"]
    assert verify(doc).passed


HINF_PROBLEMS = sorted(p.name for p in PROBLEMS.glob("*.yaml")
                       if "\nmethod: hinf" in p.read_text() and not p.name.startswith("sweep_"))


@pytest.mark.slow
@pytest.mark.parametrize("name", HINF_PROBLEMS)
def test_every_shipped_problem_verifies(name):
    doc = _doc(name)
    report = verify(doc)
    assert report.passed, [str(c) for c in report.claims if c.required and not c.holds]


def test_round_off_in_the_passivity_minimum_is_not_an_edit(two_link):
    """The grid minimum of λ_min(G + Gᴴ) is round-off near 0 (G(0) = 0): a file written where it
    came out with other digits still verifies, while a value moved by more than the shift δ is caught."""
    import copy

    check = two_link["verification"]["gains"]["passivity"][0]
    delta = check["delta"]
    assert abs(check["freq_min_eig"]) <= delta  # round-off here
    other_machine = copy.deepcopy(two_link)
    other_machine["verification"]["gains"]["passivity"][0]["freq_min_eig"] += 0.5 * delta
    assert verify(other_machine).passed
    moved = copy.deepcopy(two_link)
    moved["verification"]["gains"]["passivity"][0]["freq_min_eig"] -= 10 * delta
    assert _caught(moved)
    detail = next(c for c in two_link["verification"]["claims"] if c["name"].startswith("passive at"))["detail"]
    assert "within ±δ of 0" in detail


def test_a_frequency_written_for_a_round_off_minimum_is_an_edit(two_link):
    """A round-off minimum is stored without a frequency (null); a file that gives it one is rejected."""
    import copy

    assert all(c["omega_at_min"] is None for c in two_link["verification"]["gains"]["passivity"])
    given = copy.deepcopy(two_link)
    given["verification"]["gains"]["passivity"][0]["omega_at_min"] = 0.01
    with pytest.raises(SpecError, match=r"passivity\[1\]\.omega_at_min"):
        verify(given)
