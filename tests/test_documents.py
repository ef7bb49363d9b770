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
