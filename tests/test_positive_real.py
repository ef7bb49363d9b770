"""The one positive-real test, as both of its users call it.

The co-located port ``F_d → ż_d`` of an H∞ design (Larby & Forni Theorem 1, through
``certificates.is_positive_real``) and the flexible-joint admittance (Donaire et al., through
the flexible-joint method) are judged by the same frequency test and KYP LMI of
``impedance_synth.analysis.positive_real``; here both ends are checked against each other
and against textbook positive-real functions with poles on the imaginary axis.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from impedance_synth.analysis.certificates import is_positive_real
from impedance_synth.analysis.positive_real import (
    frequency_test,
    kyp_residual,
    kyp_test,
    positive_real,
)
from impedance_synth.analysis.realization import split_realization
from two_link_reference import POSES, W1, W2, plant_from, two_link_lambda

#: Round-off of the KYP matrix of an exact storage, relative to its data.
EXACT_RTOL = 1e-12


@pytest.fixture(scope="module")
def plant():
    return plant_from(two_link_lambda(POSES["q_b"]), np.eye(2), W1, W2, "q_b")


def _port(P, K):
    """``(A − B1 K, B2, [0, T])`` of eq. (7), T = I for the two-link plant's T."""
    n = P.n
    return P.A - P.B1 @ K, P.B2, np.hstack([np.zeros((n, n)), np.eye(n)])


def test_certificate_and_admittance_entry_points_agree(plant):
    K = np.hstack([np.diag([300.0, 900.0]), np.diag([40.0, 20.0])])
    cert = is_positive_real(plant, K, physical=False)
    pr = positive_real(_port(plant, K), rtol=1e-6)
    assert cert.passive and pr.passive and pr.agree
    # same grid and δ: λ_min(G + Gᴴ) of the certificate is twice the min ½λ_min of the test
    assert cert.freq_min_eig == pytest.approx(2 * pr.frequency.min_eig, rel=1e-9, abs=1e-15)
    assert cert.delta == pytest.approx(pr.frequency.delta, rel=1e-12)
    bad = np.hstack([np.diag([300.0, 900.0]), np.diag([-4.0, 20.0])])
    assert not is_positive_real(plant, bad).passive
    assert not positive_real(_port(plant, bad), rtol=1e-6).passive


def test_lossless_port_has_imaginary_axis_poles_and_is_positive_real(plant):
    """b = 0: G(s) = T(Λs² + K1)⁻¹ s Tᵀ, poles ±jω with PSD residues — PR, but not stable."""
    K = np.hstack([np.diag([300.0, 900.0]), np.zeros((2, 2))])
    pr = positive_real(_port(plant, K))
    assert pr.passive and pr.agree and pr.frequency.axis_poles.size == 2 and pr.frequency.residues_ok
    # the H∞ check requires a stable loop besides positive realness
    chk = is_positive_real(plant, K, kyp=False)
    assert not chk.stable and not chk.passive


def test_integrator_and_negative_integrator():
    s = control.tf("s")
    assert positive_real(1 / s).passive                  # residue +1 at s = 0
    chk = positive_real(-1 / s)                          # residue −1
    assert not chk.passive and not chk.frequency.residues_ok and chk.agree
    ft = frequency_test(2 * s / (s**2 + 4))              # residue at ±2j: 1 each
    assert ft.passive and ft.axis_poles == pytest.approx([2.0])


def test_physical_storage_is_exact_in_the_shared_recheck(plant):
    k, b = np.array([300.0, 900.0]), np.array([40.0, 20.0])
    K = np.hstack([np.diag(k), np.diag(b)])
    A, B, C = _port(plant, K)
    Lam = np.linalg.inv(plant.B1[2:])
    P = np.block([[np.diag(k), np.zeros((2, 2))], [np.zeros((2, 2)), Lam]])
    max_eig, min_eig_P = kyp_residual(A, B, C, np.zeros((2, 2)), P, floor=0.0)
    assert max_eig <= EXACT_RTOL and min_eig_P > 0
    chk = is_positive_real(plant, K)
    assert chk.kyp and chk.kyp_status == "physical storage blkdiag(K1, Λ)"
    np.testing.assert_allclose(chk.P, P, rtol=0, atol=1e-12 * np.max(P))
    # with a negative damper the same storage violates the KYP LMI by 2|b| along that damper
    Kbad = np.hstack([np.diag(k), np.diag([40.0, -20.0])])
    max_eig, _ = kyp_residual(*_port(plant, Kbad), np.zeros((2, 2)), P, floor=0.0)
    assert max_eig > 1e-6


def test_one_realization_serves_both_verdicts(plant):
    K = np.hstack([np.diag([300.0, 900.0]), np.diag([40.0, 20.0])])
    sp = split_realization(_port(plant, K))
    ft = frequency_test(None, realization=sp)
    kt = kyp_test(None, realization=sp)
    assert ft.passive and kt.passive and kt.P.shape == (sp.n_minimal, sp.n_minimal)
