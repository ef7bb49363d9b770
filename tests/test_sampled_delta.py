"""The sampled programme at any rate (δ-operator form of the discrete bounded-real inequality).

* The matrix the synthesis and the checks use, ``N``, is the congruence ``Sᵀ M_d S / h`` of the
  discrete bounded-real matrix ``M_d`` written from python-control's discretisation here, so it
  certifies the same loop; as h → 0 it tends to ``blkdiag(Q̃, −M̄)`` of the continuous LMI (8).
* Min γ and the most compliant gains at a rate converge to the continuous ones from 100 Hz to
  1 MHz (Larby & Forni's 2-link, reference values from the continuous solve of the same code path
  and from the independent checks: ρ < 1 and the discrete ℓ2 gain of the held loop).
* Compliant at 1 kHz: γ = 10 solves with gains close to the continuous ones; below the rate's
  smallest γ it refuses, and the γ it suggests, ×1.01, solves.
"""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest
import yaml

from impedance_synth.analysis.sampled import discrete_hinf_norm, open_loop_zoh, spectral_radius
from impedance_synth.core.errors import InfeasibleError
from impedance_synth.design.hinf import GainLimits, lmi_matrix, synthesize
from impedance_synth.methods.build import build_problem
from impedance_synth.methods.schema import parse_spec
from paths import PROBLEMS
from two_link_reference import random_plants


def _two_link():
    return build_problem(parse_spec(yaml.safe_load((PROBLEMS / "larby_two_link_gamma10.yaml").read_text()))).plants


def _quiet(f, *a, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return f(*a, **kw)


def _held_gain(plants, d, h):
    """(largest spectral radius, largest discrete ℓ2 gain) of the held loops, by analysis.sampled."""
    K = np.hstack([np.diag(d.k), np.diag(d.b)])
    return (max(spectral_radius(P, K, h) for P in plants), max(discrete_hinf_norm(P, K, h) for P in plants))


@pytest.mark.parametrize("h", [1e-2, 1e-4, 1e-6])
def test_the_matrix_is_a_congruence_of_the_discrete_bounded_real_matrix(h):
    P = random_plants(3, 2, 1, seed=3)[0]
    rng = np.random.default_rng(5)
    R = rng.standard_normal((6, 6))
    Q, L, g = h * (R @ R.T + np.eye(6)), h * rng.standard_normal((3, 6)), 1.7
    Phi, G1, G2 = open_loop_zoh(P, h)  # python-control
    X = Phi @ Q - G1 @ L
    m, p = P.n_inputs, P.n_outputs
    Z = np.zeros
    Md = np.block([[Q, X, G2, Z((6, p))], [X.T, Q, Z((6, m)), Q @ P.C.T],
                   [G2.T, Z((m, 6)), g * np.eye(m), Z((m, p))], [Z((p, 6)), P.C @ Q, Z((p, m)), g * np.eye(p)]])
    r = math.sqrt(h)
    S = np.zeros_like(Md)
    S[:6, :6], S[:6, 6:12], S[6:12, 6:12] = np.eye(6), -np.eye(6) / r, np.eye(6) / r
    S[12:, 12:] = r * np.eye(m + p)
    N = -lmi_matrix(P, g, Q, L, sample_time=h)
    ref = S.T @ Md @ S / h
    np.testing.assert_allclose(N, ref, rtol=0, atol=1e-9 * np.max(np.abs(ref)))


def test_min_gamma_at_a_rate_converges_to_the_continuous_one():
    plants = random_plants(3, 2, 4, seed=5)
    lim = GainLimits(k_max=100.0, b_max=50.0)
    g0 = _quiet(synthesize, plants, "minimize", limits=lim).gamma
    gaps = []
    for h in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
        d = _quiet(synthesize, plants, "minimize", limits=lim, sample_time=h)
        rho, gain = _held_gain(plants, d, h)
        assert d.certified and rho < 1 and gain <= d.gamma * (1 + 1e-9)
        gaps.append(abs(d.gamma / g0 - 1.0))
    # measured: 1.0e-2, 1.3e-4, 8.2e-6, 3.1e-7, 4.4e-7 (from 10 kHz on, near the solvers' tolerance)
    assert gaps[0] > gaps[1] > max(gaps[2:])
    assert max(gaps[2:]) < 5e-5


@pytest.mark.slow
def test_compliant_at_a_rate_converges_to_the_continuous_design():
    plants = _two_link()
    cont = _quiet(synthesize, plants, 10.0, objective="compliant")
    s_cont = max(np.max(cont.k), np.max(cont.b))  # the compliance scale: the largest gain
    for h in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
        d = _quiet(synthesize, plants, 10.0, objective="compliant", sample_time=h)
        rho, gain = _held_gain(plants, d, h)
        assert rho < 1 and gain <= 10.0
        s = max(np.max(d.k), np.max(d.b))
        # measured: 3.9196, 3.8975, 3.8956, 3.8955, 3.8955 against 3.8955 continuous
        assert s >= s_cont * (1 - 2e-3)
        assert s <= s_cont * (1 + (0.02 if h >= 1e-2 else 2e-3 if h >= 1e-3 else 2e-4))


def test_compliant_at_1khz_is_close_to_the_continuous_gains():
    plants = _two_link()
    cont = _quiet(synthesize, plants, 10.0, objective="compliant")
    d = _quiet(synthesize, plants, 10.0, objective="compliant", sample_time=1e-3)
    rho, gain = _held_gain(plants, d, 1e-3)
    assert rho < 1 and gain <= 10.0
    # measured: k 2.59, 3.90 and b 2.26, 3.90 against 2.39, 3.90 and 2.06, 3.90 (≤ 1.09×)
    assert np.all(d.k <= 1.5 * cont.k) and np.all(d.b <= 1.5 * cont.b)


def test_below_the_rates_smallest_gamma_compliant_refuses_and_its_suggestion_solves():
    plants = _two_link()
    h = 1e-3
    g_star = _quiet(synthesize, plants, "minimize", sample_time=h).gamma  # 2.35e-5, no limits
    with pytest.raises(InfeasibleError) as e:
        _quiet(synthesize, plants, 0.4 * g_star, objective="compliant", sample_time=h)
    text = " ".join(str(e.value).split())
    best = float(re.search(r"best γ achievable with these limits, sampled at 1000 Hz is ([0-9.e+-]+)", text).group(1))
    assert best >= g_star and "is violated most at" in text
    for lam in re.findall(r"λ_max (-?[0-9.]+(?:e[+-]?[0-9]+)?)", text):
        assert float(lam) > -1e-6  # named violated only where λ_max(M̄) > −ε
    d = _quiet(synthesize, plants, 1.01 * best, objective="compliant", sample_time=h)
    rho, gain = _held_gain(plants, d, h)
    assert rho < 1 and gain <= 1.01 * best


def test_a_pose_that_holds_is_not_called_violated():
    """The diagnosis of a γ that min γ can meet (a failure elsewhere) names the tightest poses,
    not violated ones."""
    from impedance_synth.design.hinf.diagnose import diagnose
    from impedance_synth.design.hinf.limits import Bounds

    plants = _two_link()
    bounds = Bounds.resolve(GainLimits(k_max=1500.0, b_max=150.0), 2)
    out = _quiet(diagnose, plants, "diagonal", 1.0, bounds, 1e-6, "CVXOPT", {"verbose": False}, None)
    assert out["best_gamma"] < 1.0
    assert "violated" not in out["text"] and "holds at every pose" in out["text"]
