"""Constraint generation over poses (design.hinf.working_set) against the SDP on every pose.

The iiwa 14 hybrid problem of Larby & Forni §V-B (``larby_iiwa14_gamma10.yaml``) at 60 poses
q* + U(−0.15, 0.15) rad: the working set must reach the same γ* as one SDP on every pose, give
a certificate that holds at every pose (checked independently), and agree on feasibility and
infeasibility at fixed γ.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import yaml

from impedance_synth.analysis.certificates import verify_design
from impedance_synth.core.errors import InfeasibleError, InputTypeError
from impedance_synth.design.hinf import GainLimits, synthesize
from impedance_synth.design.hinf.working_set import (
    INITIAL_POSES, WorkingSet, binding_poses, generate, spread_poses)
from impedance_synth.methods.build import build_problem
from impedance_synth.methods.hinf import solve, verify
from impedance_synth.methods.schema import parse_spec
from paths import PROBLEMS
from two_link_reference import two_link_plants

N_POSES = 60
SPREAD = 0.15
LIMITS = GainLimits(k_max=2000.0, b_max=20000.0)
GAMMA_RTOL = 1e-4


def iiwa_doc(n_poses: int, seed: int = 0) -> dict:
    doc = yaml.safe_load((PROBLEMS / "larby_iiwa14_gamma10.yaml").read_text())
    q0 = np.asarray(doc["poses"][0], dtype=float)
    rng = np.random.default_rng(seed)
    doc["poses"] = [q0.tolist()] + [(q0 + rng.uniform(-SPREAD, SPREAD, q0.size)).tolist()
                                    for _ in range(n_poses - 1)]
    doc.pop("pose_labels", None)
    return doc


@pytest.fixture(scope="module")
def plants():
    return build_problem(parse_spec(iiwa_doc(N_POSES))).plants


@pytest.fixture(scope="module")
def min_designs(plants):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return (synthesize(plants, "minimize", limits=LIMITS),
                synthesize(plants, "minimize", limits=LIMITS, working_set=False))


def test_min_gamma_agrees_with_all_poses(min_designs, plants):
    ws, full = min_designs
    assert ws.gamma == pytest.approx(full.gamma, rel=GAMMA_RTOL)
    assert ws.certified and full.certified
    # Generation ran: fewer poses in the SDP than in the problem, more than one round.
    assert INITIAL_POSES < len(ws.working_set) < len(plants) and ws.rounds >= 2 and ws.n_solves >= ws.rounds
    assert full.working_set == list(range(len(plants))) and full.rounds == 1
    # The tightest pose is in the working set (the SDP had to see it), and both designs share binding poses.
    assert int(np.argmax(ws.lmi_max_eig)) in ws.working_set
    assert ws.binding_poses and set(ws.binding_poses) & set(full.binding_poses)


def test_certificate_holds_at_every_pose_independently(min_designs, plants):
    ws, _ = min_designs
    report = verify_design(plants, ws, kyp=False)
    assert report.passed, report.summary()
    assert np.all(ws.lmi_max_eig <= -0.5 * ws.margin)


@pytest.mark.slow
def test_fixed_gamma_feasibility_agrees(min_designs, plants):
    g = min_designs[1].gamma
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        above = [synthesize(plants, g * 1.05, limits=LIMITS, working_set=w) for w in (True, False)]
    assert all(d.certified for d in above)
    assert verify_design(plants, above[0], kyp=False).passed
    for w in (True, False):
        with pytest.raises(InfeasibleError) as info:
            synthesize(plants, g * 0.97, limits=LIMITS, working_set=w)
        if w:
            assert "working set" in str(info.value) and "no design exists for all poses" in str(info.value)


@pytest.mark.slow
def test_compliant_agrees_with_all_poses(plants):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = synthesize(plants[:20], 10.0, objective="compliant")
        b = synthesize(plants[:20], 10.0, objective="compliant", working_set=False)
    assert a.scale == pytest.approx(b.scale, rel=3e-3)
    assert verify_design(plants[:20], a, kyp=False).passed
    assert len(a.working_set) < 20


def test_lmi1_feasibility_by_working_set(min_designs, plants):
    # LMI 1 (any K) relaxes LMI 2, so it is feasible at a γ where LMI 2 is; certified at every pose.
    lim = GainLimits(norm_max=25000.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = synthesize(plants, min_designs[1].gamma * 1.05, structure="full", limits=lim)
    assert d.structure == "full" and d.certified and len(d.working_set) < len(plants)
    assert verify_design(plants, d, kyp=False).passed


def test_few_poses_are_one_sdp_unchanged():
    plants2 = two_link_plants()
    a = synthesize(plants2, 10.0)
    b = synthesize(plants2, 10.0, working_set=False)
    np.testing.assert_array_equal(a.K, b.K)
    assert a.rounds == 1 and a.n_solves == 1 and a.working_set == list(range(len(plants2)))


def test_working_set_option_is_a_bool():
    with pytest.raises(InputTypeError):
        synthesize(two_link_plants(), 10.0, working_set="yes")


def test_spread_poses_and_growth():
    plants2 = two_link_plants()
    assert spread_poses(plants2, 10) == list(range(len(plants2)))
    ws = WorkingSet(6, [0, 2])
    lam = np.array([-1.0, 0.5, -1.0, -2e-6, 3.0, -0.5e-6])
    assert ws.grow(lam, 1e-6)
    assert ws.active == [0, 1, 2, 4, 5]  # the violated ones outside the set, pose 3 holds with the margin
    assert not ws.grow(lam, 1e-6)
    assert "working set of 5 of the 6 poses" in ws.proof_text()


def test_generate_stops_when_the_subset_gives_no_answer():
    ws = WorkingSet.start(two_link_plants())
    assert generate(ws, two_link_plants(), lambda subset: None, 1e-6) is None and ws.rounds == 1


def test_binding_poses_from_the_eigenvalues():
    assert binding_poses(np.array([-1e-6, -1.5e-6, -5e-6, -1e-3])) == [0, 1]
    assert binding_poses(np.array([-1e-6, 2e-7, -1e-3])) == [1]
    assert binding_poses(np.zeros(0)) == []


def test_result_document_reports_and_verify_recomputes():
    import copy

    from impedance_synth.core.errors import SpecError

    doc = iiwa_doc(12, seed=1)
    doc["gamma"] = "minimize"
    doc["synthesis"]["gain_limits"] = {"k_max": 2000.0, "b_max": 20000.0}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = solve(doc)
    d = json.loads(json.dumps(r.to_dict()))
    binding = [i for i, p in enumerate(d["poses"]) if p["binding"]]
    assert binding and d["timing"]["rounds"] >= 1 and 1 <= len(d["timing"]["working_set"]) <= 12
    assert verify(d).passed

    def edited(fn):
        e = copy.deepcopy(d)
        fn(e)
        return e

    free = next(i for i in range(12) if i not in binding)
    for fn in (lambda e: e["poses"][binding[0]].__setitem__("binding", False),
               lambda e: e["poses"][free].__setitem__("binding", True),
               lambda e: e["timing"].__setitem__("rounds", 0),
               lambda e: e["timing"].__setitem__("working_set", [13]),
               lambda e: e["timing"].__setitem__("working_set", [2, 1])):
        with pytest.raises(SpecError):
            verify(edited(fn))
