"""The comparison of a stored document with its recomputation (`impedance_synth.core.documents`).

Claims' details print numbers; a file written on one machine must verify on another, where
round-off residuals come out with other digits, while an edited number must still be caught.
"""

from impedance_synth.core.documents import TEXT_ATOL, compare_documents


def _detail(text):
    return {"verification": {"claims": [{"name": "c", "holds": True, "detail": text}]}}


def test_round_off_residuals_in_a_detail_agree_across_machines():
    # Digits of round-off: the same claim on two machines (seen: -2.99e-14 vs another BLAS).
    a = _detail("min λ_min(G + Gᴴ) on the grid = -2.99e-14 (max ‖G‖ ≤ 16, shift δ ≤ 1.6e-05)")
    b = _detail("min λ_min(G + Gᴴ) on the grid = 3.1e-15 (max ‖G‖ ≤ 16, shift δ ≤ 1.6e-05)")
    assert compare_documents(a, b) == []
    a = _detail("relative error 1.42e-15")
    b = _detail("relative error 8.9e-16")
    assert compare_documents(a, b) == []


def test_an_edited_number_in_a_detail_is_caught():
    a = _detail("worst 3.15706 at pose 2 vs γ = 10 (ratio 0.316)")
    for edited in ("worst 3.15806 at pose 2 vs γ = 10 (ratio 0.316)",
                   "worst 3.15706 at pose 3 vs γ = 10 (ratio 0.316)",
                   "worst 3.15706 at pose 2 vs γ = 10 (ratio 0.314)",
                   "worst 3.15706 at pose 2 vs Γ = 10 (ratio 0.316)"):
        found = compare_documents(_detail(edited), a)
        assert [m.path for m in found] == ["verification.claims[1].detail"], edited


def test_the_floor_is_absolute_and_small():
    # Just above the floor a difference counts, even between two small numbers.
    a = _detail(f"residual {3 * TEXT_ATOL:.3g}")
    b = _detail(f"residual {TEXT_ATOL / 10:.3g}")
    assert compare_documents(a, b) != []
    assert compare_documents(_detail("residual 0"), _detail(f"residual {0.5 * TEXT_ATOL:.3g}")) == []


def test_numbers_outside_text_keep_their_relative_tolerance():
    assert compare_documents({"x": -2.99e-14}, {"x": 3.1e-15}) != []
    assert compare_documents({"x": 1.0}, {"x": 1.0 + 1e-7}) == []


def test_one_unit_of_the_last_digit_is_a_rounding_boundary_not_an_edit():
    # 0.3155 ± round-off prints as 0.316 or 0.315; two units apart is an edit.
    assert compare_documents(_detail("ratio 0.316"), _detail("ratio 0.315")) == []
    assert compare_documents(_detail("ratio 0.316"), _detail("ratio 0.314")) != []
    assert compare_documents(_detail("418 frequencies"), _detail("419 frequencies")) != []


# --------------------------------------------------------------------------- claims with values
from impedance_synth.core.claims import Claim, Value, render  # noqa: E402


def _claim_doc(err, tol=1e-6, *, detail=None, atol=1e-9):
    c = Claim("residual", err <= tol, "max error {err:.3g} (≤ {tol:g}) at pose {i}",
              values={"err": Value(err, atol=atol), "tol": tol, "i": 2}).to_dict()
    if detail is not None:
        c["detail"] = detail
    return {"verification": {"claims": [c]}}


def test_a_claim_is_rendered_from_its_values():
    c = Claim("x", True, "k = {k:.3g} N/m, {n} poses, label {lab}, missing {m:.2g}",
              values={"k": [1.0, 2.5e3], "n": 3, "lab": "q*", "m": None})
    assert c.detail == "k = [1, 2.5e+03] N/m, 3 poses, label q*, missing —"
    assert c.to_dict()["template"].startswith("k = {k:.3g}")
    assert c.to_dict()["values"]["n"] == {"value": 3, "unit": "", "rtol": 1e-6, "atol": 0.0}
    assert render(c.template, c.to_dict()["values"]) == c.detail


def test_a_claim_template_takes_plain_names_only():
    import pytest

    with pytest.raises(ValueError, match="plain names only"):
        render("{x.__class__}", {"x": 1.0})
    with pytest.raises(KeyError):
        render("{y}", {"x": 1.0})


def test_round_off_of_a_claim_value_is_not_a_disagreement():
    # a residual at round-off level, printed with other digits on another machine
    assert compare_documents(_claim_doc(2.99e-14), _claim_doc(3.1e-15)) == []


def test_an_edited_claim_is_caught_field_by_field():
    good = _claim_doc(2.0e-7)
    assert compare_documents(good, good) == []
    edited_value = _claim_doc(2.0e-7)
    edited_value["verification"]["claims"][0]["values"]["err"]["value"] = 3.0e-7
    edited_value["verification"]["claims"][0]["detail"] = "max error 3e-07 (≤ 1e-06) at pose 2"
    loosened = _claim_doc(2.0e-7, atol=1.0)
    for doc, path in ((_claim_doc(2.0e-7, detail="max error 2e-07 (≤ 1e-06) at pose 3"), "detail"),
                      (_claim_doc(2.0e-7, detail="max error 1e-07 (≤ 1e-06) at pose 2"), "detail"),
                      (edited_value, "values.err.value"),
                      (loosened, "values.err.atol")):
        found = compare_documents(doc, good)
        assert [m.path for m in found] == [f"verification.claims[1].{path}"], doc


def test_an_index_or_count_of_a_claim_is_compared_exactly():
    a = _claim_doc(2.0e-7)
    b = _claim_doc(2.0e-7)
    b["verification"]["claims"][0]["values"]["i"]["value"] = 3
    b["verification"]["claims"][0]["detail"] = "max error 2e-07 (≤ 1e-06) at pose 3"
    assert [m.path for m in compare_documents(b, a)] == ["verification.claims[1].values.i.value"]


def test_a_tolerance_from_a_computed_scale_may_carry_its_round_off():
    # atol = 1e-12·max|M̄| computed on two machines: the same tolerance to RTOL, never looser
    a, b = _claim_doc(2.0e-7, atol=1.2e-9), _claim_doc(2.0e-7, atol=1.2e-9 * (1 + 1e-15))
    assert compare_documents(a, b) == []
    c = _claim_doc(2.0e-7, atol=1.2e-9 * (1 + 1e-3))
    assert [m.path for m in compare_documents(c, b)] == ["verification.claims[1].values.err.atol"]


def test_non_finite_values_are_stored_as_the_text_they_print():
    """A result file is strict JSON (inf would become null): an unstable pose's norm is stored as
    "inf", and the detail rendered from the stored values reads as the one rendered from the numbers."""
    import json

    from impedance_synth.core.jsonio import plain

    c = Claim("‖F_d → y‖∞ ≤ γ", False, "worst {w:.6g} (ratio {r:.3g}), poles {p:.3g}",
              values={"w": float("inf"), "r": float("nan"), "p": [-1.0, float("-inf")]})
    assert c.detail == "worst inf (ratio nan), poles [-1, -inf]"
    stored = json.loads(json.dumps(plain(c.to_dict())))
    assert stored["values"]["w"]["value"] == "inf"
    assert render(stored["template"], stored["values"]) == c.detail
    doc = {"verification": {"claims": [stored]}}
    assert compare_documents(doc, {"verification": {"claims": [plain(c.to_dict())]}}) == []


def test_a_numpy_bool_value_is_stored_as_a_bool():
    """np.bool_ is neither an int nor a Real: it is stored as JSON true/false, and renders as Python's bool."""
    import numpy as np

    from impedance_synth.core.claims import Claim, Value

    c = Claim("flag", True, "flag {f}", values={"f": Value(np.bool_(True))})
    d = c.to_dict()
    assert d["values"]["f"]["value"] is True
    assert d["detail"] == "flag True"
