"""``method: flexible``: every stored field of a result is checked by ``verify`` (tamper corpus).

For Donaire et al.'s §IV-A problem (one joint) and the §IV-B problem on the iiwa 14, each leaf of
the result document except the spec (the input of the recomputation) and the wall-clock
provenance is edited in turn (`tests.tamper`), and ``verify`` must reject the copy: a
``SpecError`` naming the field (exit 2), or a failing claim (exit 1).
"""

import copy
import json
import re
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from impedance_synth.cli.app import app
from impedance_synth.core.errors import SpecError
from impedance_synth.methods import flexible as fx
from tamper import tampered
from paths import PROBLEMS as PROBLEM_DIR

PROBLEMS = {"1dof": PROBLEM_DIR / "donaire_1dof.yaml", "7dof": PROBLEM_DIR / "donaire_7dof.yaml"}
SKIP = ("spec", "timing", *fx.PROVENANCE)
runner = CliRunner()


def as_json(doc: dict) -> dict:
    """The document as a file holds it (JSON round trip)."""
    return json.loads(json.dumps(doc))


@pytest.fixture(scope="module")
def solved():
    """``solved(key)``: the problem solved once, its document and the report of verifying it untouched."""
    cache = {}

    def get(key: str):
        if key not in cache:
            doc = as_json(fx.solve_file(PROBLEMS[key]).to_dict())
            cache[key] = (doc, fx.verify(doc))
        return cache[key]

    return get


def rejected(doc: dict, reference) -> tuple[bool, str]:
    """Does verify reject ``doc``, and with which message (or failing claims)?"""
    try:
        report = fx.verify(doc, reference=reference)
    except SpecError as e:
        return True, str(e)
    failing = [c.name for c in report.claims if c.required and not c.holds]
    return not report.passed, "failing claims: " + ", ".join(failing)


@pytest.mark.parametrize("key", ["1dof", pytest.param("7dof", marks=pytest.mark.slow)])
def test_untouched_result_verifies(solved, key):
    doc, report = solved(key)
    assert report.passed, [str(c) for c in report.claims if not c.holds]
    names = {c.name for c in report.claims}
    # the independent second opinion still runs beside the recomputation
    assert "frequency test and KYP LMI agree" in names
    assert "stored J_e, K_e ≻ 0 and D_e ⪰ 0, symmetric (Proposition 1)" in names
    assert "passivity margin of the stored J_e, K_e as the result says" in names
    # verifying with the recomputation of the first verify gives the same verdict
    again = fx.verify(doc, reference=report.recomputation)
    assert again.passed and [c.holds for c in again.claims] == [c.holds for c in report.claims]


@pytest.mark.parametrize("key", ["1dof", pytest.param("7dof", marks=pytest.mark.slow)])
def test_every_tampered_copy_is_rejected(solved, key):
    doc, report = solved(key)
    t0 = time.perf_counter()
    corpus = list(tampered(doc, skip=SKIP))
    survivors, unnamed = [], []
    for path, bad in corpus:
        caught, why = rejected(bad, report.recomputation)
        if not caught:
            survivors.append(path)
        elif path not in why:
            unnamed.append((path, why))
    elapsed = time.perf_counter() - t0
    print(f"\n{key}: {len(corpus)} tampered copies checked in {elapsed:.2f} s")
    assert len(corpus) > 100
    assert not survivors, f"verify accepted edits of: {survivors}"
    assert not unnamed, f"the rejection does not name the edited field: {unnamed[:3]}"


def test_passivity_margin_edit_is_named(solved):
    """The reported bug: an edited passivity margin used to verify (here without a reference)."""
    doc = copy.deepcopy(solved("1dof")[0])
    doc["passivity_margin"] = 0.5
    with pytest.raises(SpecError, match=r"result disagrees with its spec: passivity_margin: stored 0\.5, "
                                        r"recomputed 0\.0999"):
        fx.verify(doc)


@pytest.mark.parametrize("edit, match", [
    (lambda d: d.pop("spec"), r"verify needs the spec the result was made from"),
    (lambda d: d.update(spec_dir=3.0), r"spec_dir must be a folder path"),
    (lambda d: d.update(spec_dir="/somewhere/else"), r"spec_dir: stored '/somewhere/else', recomputed None"),
    (lambda d: d.update(extra=1.0), r"extra: a field that verify does not produce"),
    (lambda d: d.pop("cases"), r"cases: missing"),
    (lambda d: d["cases"].pop(), r"cases: 8 entries stored, 9 recomputed"),
    (lambda d: d["spec"]["design"].update(K_F=0.8), r"K_F\[1\]\[1\]: stored 0\.9, recomputed 0\.8"),
    (lambda d: d["poses"][0]["q"].__setitem__(0, 0.5), r"poses\[1\]\.q\[1\]: stored 0\.5, recomputed 0"),
    (lambda d: d.update(pose=d.pop("poses")[0]["q"]), r"pose: a field that verify does not produce"),
])
def test_malformed_or_disagreeing_documents_name_the_field(solved, edit, match):
    doc = copy.deepcopy(solved("1dof")[0])
    edit(doc)
    with pytest.raises(SpecError, match=match):
        fx.verify(doc)


def test_result_without_time_response_recomputes_without_simulating(solved):
    """``time_response: null`` (solved with ``simulate=False``) claims no time response; the rest is checked."""
    doc = as_json(fx.solve_file(PROBLEMS["1dof"], simulate=False).to_dict())
    assert doc["time_response"] is None
    assert fx.verify(doc).passed
    doc["cases"][2]["target_error"] *= 1.01
    with pytest.raises(SpecError, match=r"cases\[3\]\.target_error"):
        fx.verify(doc)


def test_solver_override_is_recorded_in_the_spec():
    """``solve(solver=...)`` stores the solver it used, so verify repeats the same KYP LMI."""
    r = fx.solve_file(PROBLEMS["1dof"], simulate=False, solver="CVXOPT")
    doc = as_json(r.to_dict())
    assert doc["spec"]["analysis"]["solver"] == "CVXOPT"
    assert doc["admittance"]["passivity"]["kyp"]["solver"] == "CVXOPT"
    assert fx.verify(doc).passed


# --------------------------------------------------------------------------- CLI
def write(tmp_path: Path, doc: dict, name: str = "r.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(doc, indent=2))
    return path


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_cli_untouched_exits_0(solved, tmp_path):
    res = run("verify", write(tmp_path, solved("1dof")[0]))
    assert res.exit_code == 0, res.output
    assert "every claim holds" in res.output


@pytest.mark.parametrize("field, value", [
    ("passivity_margin", 0.5),
    ("K_H", [[6.0]]),
    ("passive", False),
])
def test_cli_disagreeing_file_exits_2_naming_the_field(solved, tmp_path, field, value):
    doc = copy.deepcopy(solved("1dof")[0])
    doc[field] = value
    res = run("verify", write(tmp_path, doc))
    assert res.exit_code == 2, res.output
    assert "result disagrees with its spec" in res.output and field in res.output
    assert "every claim holds" not in res.output


def test_cli_tampered_trace_sample_exits_2(solved, tmp_path):
    doc = copy.deepcopy(solved("1dof")[0])
    doc["time_response"]["runs"][0]["trace"]["y"][100] *= 1.001
    res = run("verify", write(tmp_path, doc))
    assert res.exit_code == 2, res.output
    assert "time_response.runs[1].trace.y[101]" in res.output


def test_cli_malformed_file_exits_2(tmp_path):
    res = run("verify", write(tmp_path, {"method": "flexible", "K_F": [[0.9]]}))
    assert res.exit_code == 2
    assert "verify needs the spec the result was made from" in res.output


def test_cli_failing_claim_exits_1(tmp_path):
    """A result that agrees with its spec but whose design is not passive: a claim fails, exit 1."""
    import yaml

    spec = yaml.safe_load(PROBLEMS["1dof"].read_text())
    spec["design"] = {"K_F": 1.0001, "K_G": 0.0}  # just above J/M = 1 (Remark 2)
    spec["cases"] = []
    spec.pop("simulation")
    doc = as_json(fx.solve(spec).to_dict())
    assert doc["passive"] is False
    res = run("verify", write(tmp_path, doc))
    assert res.exit_code == 1, res.output
    assert "a claim does not hold" in res.output


# --------------------------------------------------------------------------- claims carry values
STATE_MATRIX = "controlled plant (7)–(12) in coordinates (18)–(19) = (16)"


def claim_at(doc: dict, name: str) -> tuple[int, dict]:
    """(position from 1, claim) of the claim ``name`` in ``verification.claims``."""
    return next((i + 1, c) for i, c in enumerate(doc["verification"]["claims"]) if c["name"] == name)


def with_value(claim: dict, key: str, value) -> None:
    """Set a claim's value and render its detail again (an edit that keeps the text consistent)."""
    from impedance_synth.core.claims import render

    claim["values"][key]["value"] = value
    claim["detail"] = render(claim["template"], claim["values"])


def test_claims_of_a_result_carry_values(solved):
    doc = solved("1dof")[0]
    i, c = claim_at(doc, STATE_MATRIX)
    assert c["template"] == "max relative difference of T A T⁻¹ vs (𝒥 − ℛ)𝒬 and T B vs 𝒢 = {err:.3g} (≤ {tol:g})"
    assert c["values"]["err"]["atol"] == 1e-10 and c["values"]["err"]["value"] < 1e-14
    _, lo = claim_at(doc, "K_e ≻ 0 (shaped stiffness)")
    assert lo["values"]["lo"]["unit"] == "N/m" and lo["detail"] == "eigenvalues of sym(K_e) in [100000, 100000] N/m"
    for c in doc["verification"]["claims"] + doc["conditions"]:  # no claim of this module prints a bare number
        assert "values" in c or c["name"] in ANALYSIS_CLAIMS, c["name"]


#: The positive-realness tests of `impedance_synth.analysis.positive_real`, which keep their text.
ANALYSIS_CLAIMS = {"no pole in Re s > 0", "imaginary-axis poles simple, residues ⪰ 0",
                   "Y(jω) + Y(jω)ᴴ ⪰ −2δ on the axis", "KYP certificate P ⪰ 0 (cvxpy, re-checked)",
                   "frequency test and KYP LMI agree"}


def test_round_off_of_a_noise_level_claim_value_verifies(solved):
    """A residual of 3e-16 that another machine computes as 3e-15 (its text rendered from it)."""
    doc, report = solved("1dof")
    doc = copy.deepcopy(doc)
    i, c = claim_at(doc, STATE_MATRIX)
    with_value(c, "err", 3.3e-15)
    assert c["detail"].endswith("= 3.3e-15 (≤ 1e-09)")
    assert fx.verify(doc, reference=report.recomputation).passed


@pytest.mark.parametrize("edit, field", [
    (lambda c: with_value(c, "err", 5e-10), "values.err.value"),        # a residual edited, text consistent
    (lambda c: c["values"]["err"].update(atol=1.0), "values.err.atol"),  # a file that loosens its own check
    (lambda c: c["values"]["err"].update(rtol=0.5), "values.err.rtol"),
    (lambda c: c["values"]["err"].update(unit="J"), "values.err.unit"),
    (lambda c: c.update(detail=c["detail"].replace("(≤ 1e-09)", "(≤ 1e-06)")), "detail"),  # the text alone
    (lambda c: c.update(detail=c["detail"].replace("e-16", "e-17")), "detail"),
    (lambda c: c.update(template=c["template"].replace("{err:.3g}", "{err:.1g}")), "template"),
    (lambda c: c["values"].pop("tol"), "values.tol"),
])
def test_an_edited_claim_is_named(solved, edit, field):
    doc, report = solved("1dof")
    doc = copy.deepcopy(doc)
    i, c = claim_at(doc, STATE_MATRIX)
    edit(c)
    with pytest.raises(SpecError, match=re.escape(f"verification.claims[{i}].{field}")):
        fx.verify(doc, reference=report.recomputation)


def test_an_edited_condition_value_is_named(solved):
    """The conditions of Proposition 1 (``conditions``) are claims with values too."""
    doc, report = solved("1dof")
    doc = copy.deepcopy(doc)
    k, c = next((k + 1, c) for k, c in enumerate(doc["conditions"]) if c["name"] == "J_e ≻ 0 (shaped inertia)")
    with_value(c, "lo", 0.06)
    with pytest.raises(SpecError, match=re.escape(f"conditions[{k}].values.lo.value: stored 0.06, recomputed 0.0508")):
        fx.verify(doc, reference=report.recomputation)


# --------------------------------------------------------------------------- inputs moved by round-off
#: The sections of a spec whose numbers are moved: the robot, the pose, the design, the outer loop,
#: the target and the compared cases (the simulation's settings and the analysis options are not
#: physical inputs).
MOVED = ("robot", "pose", "design", "outer_loop", "target", "cases")


def moved_by(x, rng, rel: float):
    """``x`` with every float multiplied by 1 + rel·N(0, 1) (zeros stay zero; ints and text stay)."""
    if isinstance(x, dict):
        return {k: moved_by(v, rng, rel) for k, v in x.items()}
    if isinstance(x, list):
        return [moved_by(v, rng, rel) for v in x]
    if isinstance(x, float):
        return x * (1.0 + rel * rng.standard_normal())
    return x


def moved_spec(spec: dict, seed: int, rel: float = 1e-15) -> dict:
    import numpy as np

    rng = np.random.default_rng(seed)
    return {k: moved_by(v, rng, rel) if k in MOVED else copy.deepcopy(v) for k, v in spec.items()}


def check_round_off_verifies(doc: dict, report, seeds) -> None:
    for seed in seeds:
        spec = moved_spec(doc["spec"], seed)
        assert spec != doc["spec"]
        other = as_json(fx.solve(spec).to_dict())
        other["spec"] = doc["spec"]  # as if solved on another machine from the original spec
        try:
            again = fx.verify(other, reference=report.recomputation)
        except SpecError as e:
            raise AssertionError(f"seed {seed}: {e}") from None
        assert again.passed, (seed, [str(c) for c in again.claims if c.required and not c.holds])


def test_round_off_in_the_inputs_of_the_1dof_problem_is_not_a_disagreement(solved):
    """Every number of the spec moved by 1e-15 (relative), 12 times: the result still verifies
    against the original spec, claims and all (conjugate zeros in another order, a KYP certificate
    from another solver path and round-off residuals included)."""
    doc, report = solved("1dof")
    check_round_off_verifies(doc, report, range(12))


@pytest.mark.slow
def test_round_off_in_the_inputs_of_the_7dof_problem_is_not_a_disagreement(solved):
    """The same for the iiwa 14 (pose, J, K, outer loop and target moved), nonlinear simulation included:
    one seed, since a solve and a verify take some 18 s."""
    doc, report = solved("7dof")
    check_round_off_verifies(doc, report, [5])
