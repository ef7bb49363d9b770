"""Claims whose numbers are values: noise floors, orders and templates that round-off cannot change.

The pieces that make a result solved on one machine verify on another: the decade a noise
floor is taken from (`impedance_synth.core.noise`), the order of conjugate poles
(`impedance_synth.methods.flexible.model.sorted_roots`), per-pose claims whose values are
named after their pose (`impedance_synth.testing.feedback.per_pose_claim`) and the energy
balance of a run at round-off (`impedance_synth.sim.checks`).
"""

from types import SimpleNamespace

import numpy as np
import pytest

from impedance_synth.core.claims import Value, render
from impedance_synth.core.documents import compare_documents
from impedance_synth.core.noise import decade, noise_atol


# --------------------------------------------------------------------------- noise floors
def test_a_noise_floor_is_the_same_for_scales_moved_by_round_off():
    for scale in (1e5, 99999.99999999994, 1.0, 0.0508475, 6.388e-4, 2.5, 7.0):
        moved = [scale * (1 + e) for e in (-4e-16, 0.0, 3e-16, 2e-15)]
        assert len({noise_atol(1e-10, s) for s in moved}) == 1, scale
    assert decade(99999.99999999994) == decade(1e5) == 1e5
    assert decade(0.0508) == 0.1 and decade(-3.0) == 1.0 and decade(4.0) == 10.0
    assert decade(0.0) == decade(float("nan")) == decade(float("inf")) == 0.0
    assert noise_atol(1e-9, 0.0) == 0.0  # an exact zero is compared exactly


# --------------------------------------------------------------------------- poles and zeros
def test_conjugate_roots_come_out_in_one_order_whatever_the_last_bits():
    from impedance_synth.methods.flexible.model import sorted_roots

    # a conjugate pair whose real parts differ in the last bits, either way round
    a, b = -99.31666666666689, 1399.5604785272972
    one = sorted_roots([complex(a, -b), complex(a * (1 + 2e-16), b), -7e-16])
    other = sorted_roots([complex(a * (1 + 2e-16), -b), complex(a, b), 0.0])
    assert [z[1] for z in one] == [z[1] for z in other] == [-b, b, 0.0]
    assert compare_documents({"zeros": one}, {"zeros": other}, tolerances={"zeros": (1e-6, 1e-9 * b)}) == []
    # distinct real parts keep their order; within a cluster, the imaginary part decides
    assert sorted_roots([complex(-1, 2), complex(-3, -1), complex(-3, 1)]) == [[-3, -1], [-3, 1], [-1, 2]]
    assert sorted_roots([]) == []


# --------------------------------------------------------------------------- per-pose claims
def test_per_pose_values_are_named_after_their_pose():
    from impedance_synth.testing.feedback import joined, per_pose_claim, pose_part
    from impedance_synth.testing.specs import Pose

    rows = [(Pose("a", (0.1, 0.2)), 0.5), (Pose("b {x}", (0.3, 0.4)), 2.0), (Pose("c", ()), 3.0)]

    def say(r):
        return joined(pose_part(r[0]), (": norm {norm:.3g}", {"norm": Value(r[1], atol=1e-12)}))

    c = per_pose_claim("x", "norm ≤ 1 at every pose", rows, lambda r: r[1] <= 1.0, say, lambda r: r[1])
    assert not c.holds
    assert c.detail == "fails at 2 of 3: 'b {x}' (q = [0.3, 0.4]): norm 2; 'c': norm 3"
    assert set(c.values) == {"n", "n_bad", "p2_label", "p2_q", "p2_norm", "p3_label", "p3_norm"}
    assert c.values["p2_norm"].atol == 1e-12 and c.values["p2_q"].unit == "rad, m"
    assert render(c.template, c.to_dict()["values"]) == c.detail
    ok = per_pose_claim("x", "norm ≤ 5 at every pose", rows, lambda r: r[1] <= 5.0, say, lambda r: r[1])
    assert ok.holds and ok.detail == "holds at all 3; closest: 'c': norm 3"
    # fixed text with braces is text, not a field
    txt = per_pose_claim("y", "y", rows, lambda r: False, lambda r: "set {1, 2}")
    assert txt.detail == "fails at 3 of 3: set {1, 2}; set {1, 2}; set {1, 2}"


# --------------------------------------------------------------------------- the energy balance of a run
def _run(resid_max: float, scale: float):
    from impedance_synth.sim.checks import _energy_claim

    t = np.linspace(0.0, 0.3, 301)
    res = SimpleNamespace(t=t, settings={"control_rate_hz": 1000.0})
    return _energy_claim(res, resid_max, 16, 1e-3 * scale + 1e-9, scale, 1.45e-6)


def test_an_energy_residual_at_round_off_has_no_time():
    """2e-15 J beside an energy scale of 6.4e-4 J is round-off: where its maximum falls means nothing."""
    c = _run(1.995e-15, 6.388e-4)
    assert "t" not in c.values and "(round-off, below 1e-12 J)" in c.detail
    other = _run(-3.1e-15, 6.388e-4 * (1 + 1e-15))
    assert compare_documents({"c": c.to_dict()}, {"c": other.to_dict()}) == []
    real = _run(8.8e-10, 7.179e-3)
    assert real.values["t"].value == pytest.approx(0.016) and real.values["t"].atol == 1e-3
    assert real.detail.startswith("max over t of H_d(t) − H_d(0) − ∫F_dᵀż_d = 8.8e-10 J at t = 0.016 s")
    edited = real.to_dict()
    edited["values"]["resid"]["value"] = 9.9e-10
    edited["detail"] = render(edited["template"], edited["values"])
    assert [m.path for m in compare_documents({"c": edited}, {"c": real.to_dict()})] == ["c.values.resid.value"]
