"""The screened frequency test of the batched verification against the LU evaluation of every frequency.

``positive_real_checks`` (the batched path of ``verify_design`` and ``verify_gains``) evaluates
each pose's grid from the modal form of the balanced rest ``A_S`` and sends to LU only the
frequencies where the minimum of ``λ_min(G + Gᴴ)`` or the peak ``max ‖G‖₂`` can be, with the
modal error bound checked at every LU frequency.  The claim is digit-for-digit equality with
``frequency_verdict`` on the LU responses of the whole grid (what ``is_positive_real``, the
pose-by-pose path, computes).  The references here are that LU evaluation of every frequency
and, for the bounds, the full ``eigvalsh`` / ``svd`` of every matrix; the systems are
mechanical ports ``G(s) = s (M s² + D s + K)⁻¹`` (positive real for D ⪰ 0, Larby & Forni
Theorem 1), lightly damped, near critically damped (a defective A), and with a negative
damping entry (not passive).
"""

from __future__ import annotations

import numpy as np
import pytest

import impedance_synth.analysis.certificates as certificates
import impedance_synth.analysis.positive_real as positive_real
import impedance_synth.analysis.realization as realization
from impedance_synth.analysis.certificates import is_positive_real, positive_real_checks, verify_gains
from impedance_synth.analysis.positive_real import (_lambda_min, _lambda_min_screened, frequency_grid,
                                                    frequency_verdict, frequency_verdicts_screened)
from impedance_synth.analysis.realization import (frequency_response_grid, frequency_response_many, max_norm2,
                                                  modal_forms, modal_response, peak_candidates, row_col_sums,
                                                  screened_peaks,
                                                  split_realization)
from impedance_synth.methods.build import build_problem
from impedance_synth.methods.schema import parse_spec
from test_verify_batched import MODAL_MIN_RTOL, assert_same, assert_same_minimum, both
from test_working_set import iiwa_doc
from two_link_reference import PAPER_GAINS, two_link_plants


def _spd(rng, n, lo, hi):
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return (Q * np.exp(rng.uniform(np.log(lo), np.log(hi), n))) @ Q.T


def mechanical_port(M, D, K):
    """``(A, B, C)`` of ``ż`` for ``M z̈ + D ż + K z = F``: ``G(s) = s (M s² + D s + K)⁻¹``."""
    n = M.shape[0]
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ D]])
    B = np.vstack([np.zeros((n, n)), Mi])
    C = np.hstack([np.zeros((n, n)), np.eye(n)])
    return A, B, C


def ports(seed=0):
    """Labelled mechanical ports: damped, lightly damped, near critical, not passive."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(3):
        n = 3 + i
        M, K = _spd(rng, n, 0.5, 5.0), _spd(rng, n, 1e2, 1e5)
        out.append((f"damped {n}", mechanical_port(M, _spd(rng, n, 1.0, 100.0), K)))
        out.append((f"lightly damped {n}", mechanical_port(M, _spd(rng, n, 1e-3, 1e-2), K)))
    # one DoF at critical damping (b² = 4 m k: a double pole, A defective) beside a damped one
    m, k = 2.0, 800.0
    Mc, Kc = np.diag([m, 1.0]), np.diag([k, 50.0])
    out.append(("critical", mechanical_port(Mc, np.diag([2.0 * np.sqrt(m * k) * (1 + 1e-12), 3.0]), Kc)))
    # a negative damping entry: unstable, not passive
    out.append(("negative damping", mechanical_port(Mc, np.diag([-0.5, 3.0]), Kc)))
    # stable but not passive: a circulatory (skew) stiffness
    skew = np.array([[0.0, 300.0], [-300.0, 0.0]])
    out.append(("circulatory", mechanical_port(Mc, np.diag([5.0, 3.0]), Kc + skew)))
    return out


class Counting:
    """``frequency_response_many`` that counts the (system, ω) pairs it evaluates."""

    def __init__(self):
        self.pairs = 0

    def __call__(self, systems, omegas):
        self.pairs += sum(np.asarray(w).size for w in omegas)
        return frequency_response_many(systems, omegas)


def _reference(sp, w):
    try:
        G = frequency_response_grid(sp.A_S, sp.B_S, sp.C_S, sp.D, w)
    except np.linalg.LinAlgError:
        G = None
    return frequency_verdict(sp, w, G, rtol=certificates.PASSIVITY_RTOL)


def _fields(ft):
    return (ft.passive, ft.peak, ft.delta, ft.scale, ft.n_frequencies, ft.rhp_poles)


def assert_same_test(got, ref):
    """Screened and LU FrequencyTests: every field equal; a round-off minimum (no frequency) to the
    modal error, any other minimum and its frequency number for number."""
    assert _fields(got) == _fields(ref)
    assert (got.omega_at_min is None) == (ref.omega_at_min is None)
    if ref.omega_at_min is None:
        assert 2 * abs(ref.min_eig) <= ref.delta and 2 * abs(got.min_eig) <= got.delta
        assert abs(got.min_eig - ref.min_eig) <= 0.5 * MODAL_MIN_RTOL * ref.peak
    else:
        assert (got.min_eig, got.omega_at_min) == (ref.min_eig, ref.omega_at_min)


def test_modal_response_agrees_with_lu_to_round_off():
    for label, (A, B, C) in ports():
        sp = split_realization((A, B, C))
        mf = modal_forms([sp.A_S])[0]
        if mf is None:
            continue
        w = frequency_grid(sp)
        G = frequency_response_grid(sp.A_S, sp.B_S, sp.C_S, sp.D, w)
        Gf = modal_response(mf, sp.B_S, sp.C_S, sp.D, w)
        scale = float(np.max(np.abs(G)))
        assert np.max(np.abs(Gf - G)) <= 1e-9 * scale, label


def test_modal_forms_refuse_a_defective_matrix():
    jordan = np.array([[-3.0, 1.0], [0.0, -3.0]])
    normal = np.array([[-1.0, 2.0], [-2.0, -1.0]])
    got = modal_forms([jordan, normal, np.zeros((0, 0))])
    assert got[0] is None and got[2] is None
    assert got[1] is not None and got[1].kappa == pytest.approx(2.0, rel=1e-12)  # ‖V‖_F ‖V⁻¹‖_F of a unitary V
    sp = split_realization(ports()[-3][1])  # critical damping
    assert modal_forms([sp.A_S])[0] is None


def _plateau(rng, K=300, m=6):
    """Matrices whose largest singular values are equal to ~1e-12 over most of the stack."""
    U, _ = np.linalg.qr(rng.standard_normal((m, m)) + 1j * rng.standard_normal((m, m)))
    V, _ = np.linalg.qr(rng.standard_normal((m, m)) + 1j * rng.standard_normal((m, m)))
    s = np.sort(rng.uniform(0.1, 0.9, (K, m)), axis=1)[:, ::-1]
    s[:, 0] = 1.0 + 1e-12 * rng.standard_normal(K)
    s[: K // 3, 0] *= rng.uniform(0.2, 0.99, K // 3)
    return np.einsum("ij,kj,jl->kil", U, s, V.conj().T)


def test_max_norm2_and_peak_candidates_hold_the_maximum():
    rng = np.random.default_rng(4)
    for G in (_plateau(rng), _plateau(rng, m=2), rng.standard_normal((50, 3, 3)) + 0j):
        norms = np.linalg.norm(G, 2, axis=(1, 2))
        assert max_norm2(G) == float(np.max(norms))
        for slack in (1e-10, 1e-6):
            pc = peak_candidates(G, slack)
            # any G' within `slack` of G has its maximum among the candidates
            E = rng.standard_normal(G.shape) + 1j * rng.standard_normal(G.shape)
            E *= (slack / np.linalg.norm(E, 2, axis=(1, 2)))[:, None, None]
            Gp = G + E
            assert int(np.argmax(np.linalg.norm(Gp, 2, axis=(1, 2)))) in set(pc.tolist())
        assert peak_candidates(G).size < G.shape[0]  # the bounds do prune


def test_row_col_sums_equal_numpy_sums():
    rng = np.random.default_rng(6)
    for shape in ((443, 6, 6), (9, 7, 3), (4, 1, 5)):
        X = rng.standard_normal(shape) ** 2
        cols, rows = row_col_sums(X)
        np.testing.assert_array_equal(cols, np.sum(X, axis=1))
        np.testing.assert_array_equal(rows, np.sum(X, axis=2))


def test_lambda_min_screened_equals_eigvalsh_where_it_computes():
    for label, (A, B, C) in ports():
        sp = split_realization((A, B, C))
        w = frequency_grid(sp)
        try:
            G = frequency_response_grid(sp.A_S, sp.B_S, sp.C_S, sp.D, w)
        except np.linalg.LinAlgError:
            continue
        full = _lambda_min(G)
        e = 1e-8 * float(np.max(np.abs(G)))
        got = _lambda_min_screened(G, e)
        done = np.isfinite(got)
        np.testing.assert_array_equal(got[done], full[done])
        assert np.all(full[~done] > float(np.min(full)) + 2.0 * e), label


@pytest.mark.parametrize("label, system", ports())
def test_screened_verdict_equals_lu_on_every_frequency(label, system):
    sp = split_realization(system)
    w = frequency_grid(sp, rtol=certificates.PASSIVITY_RTOL)
    counting = Counting()
    got = frequency_verdicts_screened([sp], [w], modal_forms([sp.A_S]), rtol=certificates.PASSIVITY_RTOL,
                                      respond=counting)[0]
    ref = _reference(sp, w)
    assert_same_test(got, ref)
    if label.startswith("damped"):
        assert ref.passive
        assert counting.pairs < 0.7 * w.size  # the screen was used
    if label in ("negative damping", "circulatory"):
        assert not got.passive


def test_a_failed_premise_falls_back_to_lu(monkeypatch):
    """With a screening tolerance below round-off the modal/LU check fails: every frequency by LU."""
    label, system = ports()[0]
    sp = split_realization(system)
    w = frequency_grid(sp, rtol=certificates.PASSIVITY_RTOL)
    monkeypatch.setattr(positive_real, "SCREEN_RTOL", 1e-30)
    counting = Counting()
    got = frequency_verdicts_screened([sp], [w], modal_forms([sp.A_S]), rtol=certificates.PASSIVITY_RTOL,
                                      respond=counting)[0]
    assert counting.pairs > w.size  # the probes, then the whole grid
    assert_same_test(got, _reference(sp, w))
    monkeypatch.setattr(realization, "SCREEN_RTOL", 1e-30)
    rest = (sp.A_S, sp.B_S, sp.C_S, sp.D)
    assert screened_peaks([rest], [w], modal_forms([sp.A_S])) == [None]


def test_screened_peaks_equal_max_norm2_of_lu():
    systems, omegas = [], []
    for label, (A, B, C) in ports():
        sp = split_realization((A, B, C))
        if sp.rhp == 0 and sp.A_S.shape[0]:
            systems.append((sp.A_S, sp.B_S, sp.C_S, sp.D))
            omegas.append(frequency_grid(sp))
    got = screened_peaks(systems, omegas, modal_forms([s[0] for s in systems]))
    for sysm, w, pk in zip(systems, omegas, got):
        if pk is not None:
            assert pk == max_norm2(frequency_response_grid(*sysm, w))
    assert sum(pk is not None for pk in got) >= len(systems) - 1  # only the defective one without


@pytest.mark.parametrize("block", [5, 256])  # blocks of 5 in two workers; two halves, one here (SPLIT_MIN)
def test_workers_do_not_change_the_checks(monkeypatch, block):
    plants = two_link_plants() * 6
    assert certificates.SPLIT_MIN <= len(plants) <= 2 * 256
    k, b = PAPER_GAINS[10.0]
    K = np.hstack([np.diag(k), np.diag(b)])
    monkeypatch.setattr(certificates, "POSE_BLOCK", block)
    one = positive_real_checks(plants, K, workers=1)
    two = positive_real_checks(plants, K, workers=2)
    key = [(c.passive, c.kyp_status, c.freq_min_eig, c.omega_at_min, c.freq_scale, c.delta) for c in one]
    assert key == [(c.passive, c.kyp_status, c.freq_min_eig, c.omega_at_min, c.freq_scale, c.delta) for c in two]
    for a, P in zip(one, plants):
        b = is_positive_real(P, K)
        assert (a.passive, a.kyp_status, a.freq_scale, a.delta) == (b.passive, b.kyp_status, b.freq_scale, b.delta)
        assert_same_minimum(a, b)


@pytest.fixture(scope="module")
def iiwa_plants():
    return build_problem(parse_spec(iiwa_doc(24, seed=7))).plants


@pytest.mark.parametrize("b_scale", [1.0, 1e-3])
def test_iiwa_gains_agree_pose_by_pose(iiwa_plants, b_scale):
    """Damped and lightly damped (b · 1e-3) gains on the iiwa 14 hybrid problem: one report both ways."""
    k = np.full(7, 800.0)
    b = np.full(7, 4000.0) * b_scale
    rb, rp = both(verify_gains, iiwa_plants, k, b, 1.0, kyp=False)
    assert_same(rb, rp)


def test_iiwa_negative_damping_fails_alike(iiwa_plants):
    k = np.full(7, 800.0)
    b = np.full(7, 4000.0)
    b[2] = -1.0
    rb, rp = both(verify_gains, iiwa_plants[:8], k, b, 1.0, kyp=False)
    assert not rb.passed
    assert_same(rb, rp)
    assert not all(c.passive for c in rb.passivity)
