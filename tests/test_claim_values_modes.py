"""Claims of ``method: damping`` and ``method: modal`` carry their numbers as values.

For every shipped problem of the two methods (Coleman et al. C1–C11, Saldarriaga et al.'s modal,
circle and null-space problems) and the task-space design of ``damping_reference.TASK_2LINK``:
every number of a claim's detail comes from a value (the template's fixed text holds no digit
but those of fixed words: equation numbers, "2n×2n", "1/s", comparisons with 0); verify accepts
the result; a value edited beyond its tolerance is rejected naming that value, one edited within
it (the detail rendered again) is accepted; and results solved from inputs moved by 1e-15
(relative) verify against the original spec, claims and all.
"""

import copy
import json
import math
import re
import string
from pathlib import Path

import numpy as np
import pytest
from damping_reference import TASK_2LINK

from impedance_synth.core.claims import render
from impedance_synth.core.errors import SpecError
from impedance_synth.methods import damping as spec_damping
from impedance_synth.methods import modal as spec_modal
from paths import PROBLEMS

SHIPPED = sorted(p.stem for p in PROBLEMS.glob("*.yaml") if p.stem.startswith(("coleman_", "saldarriaga_")))
CASES = SHIPPED + ["two_link_task"]

#: Fixed words of the templates that hold digits: equation numbers ("(2)", "(18)–(19)", "eqs
#: 20–21"), the size of A ("2n×2n"), its block form ("[[0, I], …]"), the unit 1/s, comparisons with 0.
FIXED_WORDS = re.compile(r"\(\d+\)(?:–\(\d+\))?|eqs? \d+–\d+|2n×2n|\[\[0, I\]|1/s|(?<=[<>] )0\b|\bof 0\b")

#: The spec fields moved by round-off (those present in a spec): poses and matrices.
MOVED = {"damping": ("q_star", "M", "K", "J"),
         "modal": ("q", "qd", "M", "J", "J_dot", "K_G", "K_C", "C_C", "wrench")}
#: Fields holding symmetric matrices: moved symmetrically, so that they stay symmetric.
SYMMETRIC = {"M", "K", "K_G", "K_C", "C_C"}


def module_of(case: str):
    return spec_damping if case.startswith("coleman") or case == "two_link_task" else spec_modal


def as_json(result) -> dict:
    return json.loads(json.dumps(result.to_dict()))


@pytest.fixture(scope="module")
def solved():
    """``solved(case)``: the case solved once (JSON form) and the report of verifying it."""
    cache = {}

    def get(case: str):
        if case not in cache:
            module = module_of(case)
            if case == "two_link_task":
                result = module.solve(TASK_2LINK)
            else:
                result = module.solve_file(PROBLEMS / f"{case}.yaml")
            doc = as_json(result)
            cache[case] = (doc, module.verify(doc))
        return cache[case]

    return get


def fixed_text(claim: dict) -> str:
    """A stored claim's detail without the numbers of its values: its template's literal text."""
    if "template" not in claim:
        return claim["detail"]
    return "".join(literal for literal, *_ in string.Formatter().parse(claim["template"]))


def valued_claims(doc: dict) -> list[tuple[int, dict]]:
    """(position from 1, claim) of the stored claims that have values."""
    return [(i, c) for i, c in enumerate(doc["verification"]["claims"], start=1) if "values" in c]


def rejection(module, doc: dict) -> str | None:
    """The message of verify's SpecError for ``doc``, or None if it verifies and passes."""
    try:
        report = module.verify(doc)
    except SpecError as e:
        return str(e)
    assert report.passed, [str(c) for c in report.claims if c.required and not c.holds]
    return None


def is_real(v) -> bool:
    return isinstance(v, float) and math.isfinite(v)


def beyond(v, rtol: float, atol: float):
    """``v`` edited beyond its tolerance (a number), or changed (a count, a label, a flag)."""
    if isinstance(v, list):
        return [beyond(v[0], rtol, atol)] + v[1:] if v else [1.0]
    if isinstance(v, bool):
        return not v
    if isinstance(v, int):
        return v + 1
    if is_real(v):
        step = 3.0 * (rtol * abs(v) + atol)
        return v + (step if step > 0 else 1.0)
    if isinstance(v, str):
        return v + " (edited)"
    return 1.0  # None


def within(v, rtol: float, atol: float):
    """``v`` moved within its tolerance (the numbers of a list too); counts, labels and flags kept."""
    if isinstance(v, list):
        return [within(x, rtol, atol) for x in v]
    if is_real(v):
        return v + 0.4 * (rtol * abs(v) + atol)
    return v


def with_value(claim: dict, key: str, value) -> None:
    """Set a stored claim's value and render its detail again (an edit that keeps the text consistent)."""
    claim["values"][key]["value"] = value
    claim["detail"] = render(claim["template"], claim["values"])


# --------------------------------------------------------------------------- (a) numbers are values
@pytest.mark.parametrize("case", CASES)
def test_every_number_of_a_claim_is_a_value(solved, case):
    doc, report = solved(case)
    claims = doc["verification"]["claims"] + [c.to_dict() for c in report.claims]
    for c in claims:
        left = FIXED_WORDS.sub("", fixed_text(c))
        assert not re.search(r"\d", left), (c["name"], c["detail"])
        if "values" in c:
            assert render(c["template"], c["values"]) == c["detail"]
            for key, v in c["values"].items():
                assert set(v) == {"value", "unit", "rtol", "atol"} and isinstance(v["unit"], str), (c["name"], key)
    # the stored claims of these problems all hold numbers
    assert all("values" in c for c in doc["verification"]["claims"])


def test_counts_are_integers_and_labels_text(solved):
    doc, _ = solved("saldarriaga_panda_modal")
    zp = next(c for c in doc["verification"]["claims"] if c["name"] == "ZP modes = redundancy")
    assert zp["detail"] == "1 zero mode(s); n - rank J = 7 - 6 = 1"
    assert all(type(zp["values"][k]["value"]) is int for k in ("n_zero", "n", "rank", "diff"))
    _, report = solved("saldarriaga_panda_circle")
    spec = report.claim("matrices of the spec")
    assert spec.value("robot") == "panda" and spec.detail.startswith("stored vs rebuilt from panda at q: M 0.00e+00")
    doc, _ = solved("two_link_task")
    zero = next(c for c in doc["verification"]["claims"] if c["name"] == "zero modes = redundancy")
    assert [zero["values"][k]["value"] for k in ("n_zero", "n_q", "m")] == [0, 2, 2]


def test_noise_level_values_have_absolute_tolerances(solved):
    doc, _ = solved("coleman_panda_C1")
    by_name = {c["name"]: c for c in doc["verification"]["claims"]}
    assert by_name["linearisation"]["values"]["err"]["atol"] == 1e-8            # FD_ATOL_REL
    assert by_name["damping ratios"]["values"]["err"]["atol"] == 1e-8
    assert by_name["stable"]["values"]["max_re"]["rtol"] == 1e-3                 # CLUSTER_GAP_RTOL: a double root
    assert by_name["D symmetric positive definite"]["values"]["lam"]["unit"] == "N·m·s/rad"
    doc, _ = solved("saldarriaga_panda_modal")
    by_name = {c["name"]: c for c in doc["verification"]["claims"]}
    eig = by_name["eigenvalues of A (23)"]["values"]["err"]
    assert eig["unit"] == "1/s" and eig["atol"] == pytest.approx(1e-3) and eig["value"] < 1e-5  # the ZP mode's √ε
    assert by_name["mapping round trip"]["values"]["err"]["atol"] == 1e-12     # MATRIX_ATOL_REL


# --------------------------------------------------------------------------- (b) verify accepts the file
@pytest.mark.parametrize("case", CASES)
def test_the_result_verifies(solved, case):
    doc, report = solved(case)
    assert report.passed, [str(c) for c in report.claims if c.required and not c.holds]


# --------------------------------------------------------------------------- (c) an edit beyond tolerance
@pytest.mark.parametrize("case", CASES)
def test_a_value_edited_beyond_its_tolerance_is_named(solved, case):
    doc, _ = solved(case)
    module = module_of(case)
    edits = 0
    for i, c in valued_claims(doc):
        for key, v in c["values"].items():
            edited = copy.deepcopy(doc)
            claim = edited["verification"]["claims"][i - 1]
            with_value(claim, key, beyond(v["value"], v["rtol"], v["atol"]))
            why = rejection(module, edited)
            assert why is not None and f"verification.claims[{i}].values.{key}.value" in why, (c["name"], key, why)
            edits += 1
    assert edits >= 5


# --------------------------------------------------------------------------- (d) an edit within tolerance
@pytest.mark.parametrize("case", CASES)
def test_values_moved_within_their_tolerance_verify(solved, case):
    """Every number of every stored claim moved by 0.4 of its tolerance at once, the details
    rendered again: round-off that another machine may produce."""
    doc, _ = solved(case)
    edited = copy.deepcopy(doc)
    moved = 0
    for i, c in valued_claims(edited):
        for key, v in c["values"].items():
            new = within(v["value"], v["rtol"], v["atol"])
            moved += new != v["value"]
            v["value"] = new
        c["detail"] = render(c["template"], c["values"])
    assert moved >= 3
    assert rejection(module_of(case), edited) is None


def test_a_value_moved_within_tolerance_may_change_its_digits(solved):
    """A residual at round-off printed with other digits is the same claim (C1's linearisation error)."""
    doc, _ = solved("coleman_panda_C1")
    edited = copy.deepcopy(doc)
    i, c = next((i, c) for i, c in valued_claims(edited) if c["name"] == "linearisation")
    with_value(c, "err", 3.3e-9)
    assert c["detail"].endswith("= 3.30e-09 (≤ 1e-05)")
    assert rejection(spec_damping, edited) is None
    c["detail"] = c["detail"].replace("3.30e-09", "3.31e-09")  # the text alone: not the rendering
    assert f"verification.claims[{i}].detail" in rejection(spec_damping, edited)


# --------------------------------------------------------------------------- (e) inputs moved by round-off
def moved(x, rng, rel: float, symmetric: bool):
    """A spec value (a number, a diagonal or a matrix) with every float multiplied by 1 + rel·N(0, 1);
    a symmetric matrix moved symmetrically.  Zeros stay zero."""
    if x is None or isinstance(x, str):
        return x
    a = np.asarray(x, dtype=float)
    f = 1.0 + rel * rng.standard_normal(a.shape)
    if symmetric and a.ndim == 2 and a.shape[0] == a.shape[1]:
        f = np.triu(f) + np.triu(f, 1).T
    return (a * f).tolist()


def moved_spec(spec: dict, method: str, seed: int, rel: float = 1e-15) -> dict:
    rng = np.random.default_rng(seed)
    out = copy.deepcopy(spec)
    for key in MOVED[method]:
        if out.get(key) is not None:
            out[key] = moved(out[key], rng, rel, key in SYMMETRIC)
    return out


@pytest.mark.parametrize("case", CASES)
def test_round_off_in_the_inputs_is_not_a_disagreement(solved, case):
    doc, _ = solved(case)
    module = module_of(case)
    base = Path(doc["spec_dir"]) if doc["spec_dir"] else None
    for seed in range(3):
        spec = moved_spec(doc["spec"], doc["method"], seed)
        assert spec != doc["spec"]
        other = as_json(module.solve(spec, base))
        other["spec"] = doc["spec"]  # as if solved on another machine from the original spec
        assert rejection(module, other) is None, seed
