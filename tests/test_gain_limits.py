"""Gain limits held exactly: the designs meet ``synthesis.gain_limits``, and verify holds every
design to them with one relative tolerance (`LIMITS_RTOL`), LMI and exact alike.

The reference is the limit itself: a gain 1e-8 (relative) above it is rejected, whatever else
in the file is consistent.
"""

from __future__ import annotations

import copy
import json
import warnings

import numpy as np
import pytest

from impedance_synth.core.errors import SpecError
from impedance_synth.design.hinf import GainLimits, certificate_design, synthesize
from impedance_synth.design.hinf import sdp
from impedance_synth.design.hinf.limits import Bounds, within_limits
from impedance_synth.methods.build import build_problem
from impedance_synth.methods.hinf import method as hinf_method
from impedance_synth.methods.hinf import solve, verify
from impedance_synth.methods.schema import load_spec, parse_spec
from paths import PROBLEMS
from two_link_reference import random_plants, two_link_plants

#: The excess over a limit that a file may not have (relative): ten times `LIMITS_RTOL`.
OVER = 1e-8


def _spec(name: str, **synthesis) -> tuple[dict, object]:
    spec, base = load_spec(PROBLEMS / name)
    data = spec.model_dump(mode="json")
    data["synthesis"].update(synthesis)
    return data, base


def _doc(result) -> dict:
    return json.loads(json.dumps(result.to_dict()))


@pytest.fixture(scope="module")
def min_gamma_lmi():
    data, base = _spec("larby_two_link_min_gamma.yaml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return data, base, solve(copy.deepcopy(data), base)


def test_the_tolerance_is_below_the_excess_the_test_uses():
    assert hinf_method.LIMITS_RTOL < OVER


@pytest.mark.parametrize("solver", ["CVXOPT", "CLARABEL"])
def test_lmi_gains_meet_the_limits_exactly(solver):
    """Untightened, CVXOPT's "optimal" answer on this problem had k = k_max (1 + 6.8e-9)."""
    data, base = _spec("larby_two_link_min_gamma.yaml")
    plants = build_problem(parse_spec(data), base).plants
    limits = GainLimits(k_max=[1500.0, 1500.0], b_max=[150.0, 150.0])
    d = synthesize(plants, "minimize", limits=limits, solver=solver)
    assert d.certified and "k_max[2]" in d.active_limits
    assert np.all(d.k <= 1500.0) and np.all(d.b <= 150.0)


def test_an_answer_outside_the_limits_is_solved_again_tighter(monkeypatch):
    """With no tightening the solver's answer sits outside the limits by its tolerance: the
    solve path tightens and solves again, and the design it returns is inside."""
    orig = sdp.LmiProgram.__init__
    made = []

    def untightened(self, *args, **kwargs):
        orig(self, *args, **kwargs)
        self.tightening = 0.0
        self._fixed = self._fixed_blocks()
        made.append(self)

    monkeypatch.setattr(sdp.LmiProgram, "__init__", untightened)
    limits = GainLimits(k_max=[1500.0, 1500.0], b_max=[150.0, 150.0])
    d = synthesize(two_link_plants(), "minimize", limits=limits)
    assert np.all(d.k <= 1500.0) and np.all(d.b <= 150.0)
    assert any(p.tightening > 0.0 for p in made)


def test_limits_with_lower_bounds_are_met_exactly():
    plants = random_plants(3, 2, 4, seed=11)
    limits = GainLimits(k_max=500.0, b_max=100.0, k_min=50.0, b_min=5.0)
    d = synthesize(plants, "minimize", limits=limits)
    assert within_limits(d.k, d.b, d.K, Bounds.resolve(limits, 3))


def test_a_verified_lmi_result_carries_the_limits_claim(min_gamma_lmi):
    _, _, result = min_gamma_lmi
    rep = verify(_doc(result))
    assert rep.passed
    c = rep.claim("gain_limits")
    assert c.holds and c.value("excess") <= 0.0 and c.value("tol") == hinf_method.LIMITS_RTOL


def _over_the_limit(data, base, result) -> dict:
    """The result's certificate with L changed so that K = L Q⁻¹ has the stiffness at its limit
    k_max (1 + OVER), and every other number of the file recomputed from it: a consistent file,
    but for the limit."""
    spec = parse_spec(data)
    problem = build_problem(spec, base)
    Q, L = np.array(result.Q), np.array(result.L)
    K = np.linalg.solve(Q, L.T).T
    j = int(np.argmax(np.diag(K[:, :2])))
    K[j, j] = 1500.0 * (1.0 + OVER)
    design = certificate_design(
        problem.plants, structure="diagonal", objective="min_gamma", Q=Q, L=K @ Q, gamma=result.gamma,
        gamma_requested=None, status=result.status, solver=result.solver, margin=result.margin,
        limits=hinf_method.gain_limits_of(spec, 2), n_solves=result.n_solves, rounds=result.timing["rounds"],
        working_set=[i - 1 for i in result.timing["working_set"]])
    assert design.k[j] > 1500.0 * (1.0 + hinf_method.LIMITS_RTOL)
    report = hinf_method._lmi_report(spec, problem, design, [])
    return _doc(hinf_method._result(spec, base, problem, design, report, result.timing))


def test_an_lmi_file_with_k_above_k_max_by_1e_8_is_rejected(min_gamma_lmi):
    data, base, result = min_gamma_lmi
    doc = _over_the_limit(data, base, result)
    rep = verify(doc)
    assert not rep.passed
    assert not rep.claim("gain_limits").holds
    assert all(c.holds for c in rep.claims if c.id != "gain_limits" and c.required)
    # the same file claiming the limits are met: the claim disagrees with its recomputation
    stored = next(c for c in doc["verification"]["claims"] if c["name"] == "gains within synthesis.gain_limits")
    stored["holds"] = True
    with pytest.raises(SpecError, match="verification"):
        verify(doc)


def test_stored_gains_above_the_limit_are_rejected_even_where_L_Q_inverse_is_inside(min_gamma_lmi):
    """The stored gains may differ from L Q⁻¹ by GAINS_RTOL (1e-8): the limits claim is about both."""
    _, _, result = min_gamma_lmi
    doc = _doc(result)
    j = int(np.argmax(np.array(doc["gains"]["k"]) / 1500.0))
    doc["gains"]["k"][j] = 1500.0 * (1.0 + OVER)
    doc["gains"]["K"][j][j] = 1500.0 * (1.0 + OVER)
    with pytest.raises(SpecError):
        verify(doc)  # the claim recomputed from these gains fails, the stored one holds


def test_an_exact_file_with_k_above_k_max_by_1e_8_is_rejected():
    data, base = _spec("larby_two_link_min_gamma.yaml", bound="exact")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = solve(copy.deepcopy(data), base)
    assert result.passed
    spec = parse_spec(data)
    problem = build_problem(spec, base)
    k = np.array(result.k)
    j = int(np.argmax(k / 1500.0))
    k[j] = 1500.0 * (1.0 + OVER)
    certs = [(np.array(c["P"]), c["delta"]) for c in result.exact["certificates"]]
    out, report = hinf_method._exact_result(
        spec, base, problem, k, np.array(result.b), "min_gamma", result.exact["seed"], result.exact["status"],
        margin=result.margin, gamma=result.gamma, certificates=certs, solver=result.solver,
        n_solves=result.n_solves, timing=result.timing)
    assert not report.claim("gain_limits").holds
    doc = _doc(out)
    rep = verify(doc)
    assert not rep.passed and not rep.claim("gain_limits").holds
