"""The conic programme of LMI 1 / LMI 2 (`design.hinf.sdp`): its data, its scaling, no recompilation.

* The conic data of each pose, taken from `lmi_blocks` evaluated on affine Q(x), L(x), γ(x), is
  checked against M̄ assembled by numpy at random points (`lmi_matrix`, continuous and sampled).
* The scaling is a change of coordinates: the scaled data at x̃ = x / d are the physical data at
  x, congruence-scaled; scaled and unscaled solves reach the same γ* (the optimal (Q, L) are not
  unique: on the 2-link problem two certified optima at the same γ* differ by 60 % in k), and the
  scaled answer meets the physical margins.
* Each pose's data is built once over the rounds of constraint generation and the steps of the
  bisections.
"""

from __future__ import annotations

import warnings

import cvxpy as cp
import numpy as np
import pytest

from impedance_synth.core.errors import SolverFailedError
from impedance_synth.design.hinf import GainLimits, lmi_matrix, synthesize
from impedance_synth.design.hinf import sdp
from impedance_synth.design.hinf.conic import Affine, affine_block
from impedance_synth.design.hinf.limits import Bounds
from impedance_synth.analysis.hinf_norm import AXIS_ATOL
from impedance_synth.design.hinf.lmi import DECAY_RATE, lmi_blocks, lmi_stack, max_eigs
from impedance_synth.design.hinf.sdp import LmiProgram, scaling, tame_reference, violation, warm_start
from two_link_reference import random_plants, two_link_plants

GAMMA_RTOL = 1e-5  # γ* of the scaled and the unscaled solve (both interior-point, tolerance ~1e-6)
DATA_RTOL = 1e-12  # conic data against numpy assembly (round-off only)
MARGIN_RTOL = 1e-3  # a margin ε imposed by the solver, met to its feasibility tolerance

LIMITS = GainLimits(k_max=1000.0, b_max=200.0)


# ------------------------------------------------------------------------------------------
# Conic data
# ------------------------------------------------------------------------------------------


def test_affine_arithmetic_matches_numpy():
    rng = np.random.default_rng(0)
    K = 4
    X = Affine(rng.standard_normal((K + 1, 3, 2)))
    g = Affine(rng.standard_normal(K + 1))
    A, B = rng.standard_normal((5, 3)), rng.standard_normal((2, 4))
    x = rng.standard_normal(K)
    Xv, gv = X.value(x), g.value(x)
    assert np.allclose((A @ X @ B).value(x), A @ Xv @ B)
    assert np.allclose((X.T - 2.0 * X.T).value(x), -Xv.T)
    assert np.allclose((-g * np.eye(3) + np.ones((3, 3))).value(x), -gv * np.eye(3) + 1.0)
    blk = affine_block([[X, np.zeros((3, 3))], [np.ones((1, 2)), g * np.ones((1, 3))]], K)
    assert np.allclose(blk.value(x), np.block([[Xv, np.zeros((3, 3))], [np.ones((1, 2)), gv * np.ones((1, 3))]]))
    with pytest.raises(TypeError, match="not affine"):
        X * g


@pytest.mark.parametrize("structure, h", [("diagonal", None), ("full", None), ("diagonal", 0.01)])
def test_pose_data_is_lmi_matrix(structure, h):
    plants = random_plants(3, 2, 2, seed=1)
    prog = LmiProgram(plants, structure, Bounds.resolve(None, 3), 1e-6, sample_time=h)
    rng = np.random.default_rng(2)
    for i, P in enumerate(plants):
        G, hv, s = prog.pose_data(i)
        for _ in range(3):
            x = rng.standard_normal(prog.n_vars)
            Q, L, g = prog.values(x)
            ref = -lmi_matrix(P, abs(g), Q, L, sample_time=h)  # the data are of −M̄ ⪰ 0
            if h is None:  # with the decay rate: M̄ + diag(2αQ, 0, 0) (lmi.DECAY_RATE)
                ref[:6, :6] -= 2 * DECAY_RATE * Q
            x[prog.i_gamma] = abs(g)
            got = (hv - G @ x).reshape(s, s)
            assert np.allclose(got, 0.5 * (ref + ref.T), rtol=DATA_RTOL, atol=DATA_RTOL * np.max(np.abs(ref)))
    assert prog.poses_built == len(plants)
    prog.pose_data(0)
    assert prog.poses_built == len(plants)  # cached


def test_structure_of_Q_and_L():
    prog = LmiProgram(random_plants(3, 2, 1, 0), "diagonal", Bounds.resolve(LIMITS, 3), 1e-6)
    x = np.arange(1.0, prog.n_vars + 1.0)
    Q, L, g = prog.values(x)
    n = 3
    assert np.allclose(Q, Q.T) and np.allclose(Q[:n, :n], np.diag(np.diag(Q[:n, :n])))
    assert np.array_equal(np.diag(Q[:n, n:]), x[n:2 * n]) and np.array_equal(np.diag(L[:, n:]), x[4 * n:5 * n])
    assert g == x[prog.i_gamma]


# ------------------------------------------------------------------------------------------
# Scaling
# ------------------------------------------------------------------------------------------


def test_scaling_is_a_congruence_and_a_change_of_variables():
    # For any x: the scaled constraint values at x̃ = x / d are W · (physical values at x), so the
    # feasible sets correspond one to one and λ signs (definiteness) are kept.
    plants = random_plants(3, 2, 2, seed=4)
    prog = LmiProgram(plants, "diagonal", Bounds.resolve(LIMITS, 3), 1e-6)
    rng = np.random.default_rng(5)
    blocks = [prog.pose_data(i) for i in range(2)]
    Gs = np.vstack([b[0].toarray() for b in blocks])
    hs = np.concatenate([b[1] for b in blocks])
    sizes = [b[2] for b in blocks]
    Gl = rng.standard_normal((4, prog.n_vars))
    hl = rng.standard_normal(4)
    x_ref = rng.uniform(0.1, 10.0, prog.n_vars)
    d, r, w = scaling(Gl, hl, Gs, hs, sizes, x_ref)
    assert np.all(d > 0) and np.all(r > 0) and np.all(w > 0)
    x = rng.standard_normal(prog.n_vars)
    xt = x / d
    assert np.allclose(r * hl - (Gl * d * r[:, None]) @ xt, r * (hl - Gl @ x))
    assert np.allclose(w * hs - (w[:, None] * Gs * d) @ xt, w * (hs - Gs @ x))
    # Jacobi: at x_ref the scaled blocks have unit diagonal magnitude
    F = (w * (hs - Gs @ x_ref))[: sizes[0] ** 2].reshape(sizes[0], sizes[0])
    assert np.allclose(np.abs(np.diag(F)), 1.0)


def _pairs():
    yield "two-link", two_link_plants(), LIMITS
    for seed in (0, 1, 2):
        yield f"random {seed}", random_plants(4, 3, 6, seed), GainLimits(k_max=500.0, b_max=100.0)


@pytest.mark.parametrize("name, plants, limits", list(_pairs()), ids=lambda v: v if isinstance(v, str) else "")
def test_scaled_and_unscaled_same_min_gamma(name, plants, limits):
    a = synthesize(plants, "minimize", limits=limits, scaled=True)
    b = synthesize(plants, "minimize", limits=limits, scaled=False)
    assert a.certified and b.certified
    assert a.gamma == pytest.approx(b.gamma, rel=GAMMA_RTOL)
    # Both sit on the same limits (the optimal face), both meet the physical margin ε at the
    # binding poses: M̄ ⪯ −εI, not a margin in the scaled coordinates.
    assert set(a.active_limits) == set(b.active_limits)
    assert np.max(a.lmi_max_eig) <= -a.margin * (1 - MARGIN_RTOL)
    n = plants[0].n
    assert np.max(np.diag(a.Q[:n, n:])) <= -a.margin * (1 - MARGIN_RTOL)
    assert min(np.min(np.diag(a.L[:, :n])), np.min(np.diag(a.L[:, n:]))) >= a.margin * (1 - MARGIN_RTOL)


def test_a_runaway_reference_entry_is_capped_within_its_group():
    groups = np.array([0, 0, 0, 0, 1, 1, 1])
    x = np.array([0.04, 0.03, -1.8e13, 0.05, 2e2, -3e2, 2.8e3])
    y = tame_reference(x, groups)
    cap = sdp.REFERENCE_CAP * 0.045  # median |x| of group 0
    assert y[2] == pytest.approx(-cap) and np.array_equal(np.delete(y, 2), np.delete(x, 2))
    assert np.array_equal(tame_reference(np.delete(x, 2), np.delete(groups, 2)), np.delete(x, 2))
    assert x[2] == -1.8e13  # the answer itself is not changed


def test_violation_detects_a_point_outside():
    prog = LmiProgram(two_link_plants(), "diagonal", Bounds.resolve(LIMITS, 2), 1e-6)
    d = synthesize(two_link_plants(), "minimize", limits=LIMITS)
    n = 2
    x = np.concatenate([np.diag(d.Q)[:n], np.diag(d.Q[:n, n:]), np.diag(d.Q)[n:], np.diag(d.L[:, :n]),
                        np.diag(d.L[:, n:]), [d.gamma]])
    lin, psd, _ = prog._fixed
    Gl = np.vstack([-F.C[1:].reshape(prog.n_vars, -1).T for F in lin])
    hl = np.concatenate([F.C[0].ravel() for F in lin])
    Gs = np.vstack([prog.pose_data(i)[0].toarray() for i in range(3)])
    hs = np.concatenate([prog.pose_data(i)[1] - 1e-6 * np.eye(prog.pose_data(i)[2]).ravel() for i in range(3)])
    sizes = [prog.pose_data(i)[2] for i in range(3)]
    assert violation(Gl, hl, Gs, hs, sizes, x) <= sdp.VIOLATION_TOL
    bad = x.copy()
    bad[3 * n] *= 10.0  # l1_1 ten times larger: k_1 far above k_max
    assert violation(Gl, hl, Gs, hs, sizes, bad) > 1e-3
    bad = x.copy()
    bad[prog.i_gamma] *= 0.5  # γ halved: the binding pose's LMI fails
    assert violation(Gl, hl, Gs, hs, sizes, bad) > 1e-3


# ------------------------------------------------------------------------------------------
# No recompilation
# ------------------------------------------------------------------------------------------


def _count_builds(monkeypatch):
    built = []
    orig = LmiProgram.pose_data

    def counting(self, i):
        if i not in self._pose:
            built.append(i)
        return orig(self, i)

    monkeypatch.setattr(LmiProgram, "pose_data", counting)
    return built


def test_working_set_rounds_build_each_pose_once(monkeypatch):
    built = _count_builds(monkeypatch)
    plants = random_plants(4, 3, 40, seed=7)
    d = synthesize(plants, "minimize", limits=GainLimits(k_max=500.0, b_max=100.0))
    assert d.rounds >= 2
    assert sorted(built) == sorted(d.working_set)  # the poses that entered an SDP, each once


def test_gamma_bisection_fallback_builds_each_pose_once(monkeypatch):
    # The min-γ fallback (a bisection on γ when the direct SDP fails) reuses the programme.
    built = _count_builds(monkeypatch)
    plants = two_link_plants()
    orig = LmiProgram.solve
    calls = []

    def failing_min(self, active, solver, options, *, gamma=None, **kw):
        calls.append(gamma)
        if gamma is None:
            raise SolverFailedError("forced")
        return orig(self, active, solver, options, gamma=gamma, **kw)

    monkeypatch.setattr(LmiProgram, "solve", failing_min)
    d = synthesize(plants, "minimize", limits=LIMITS)
    assert d.certified and len(calls) > 5
    assert sorted(built) == list(range(len(plants)))


# ------------------------------------------------------------------------------------------
# Warm starts
# ------------------------------------------------------------------------------------------

def _min_gamma_program(plants, n):
    prog = LmiProgram(plants, "diagonal", Bounds.resolve(GainLimits(k_max=500.0, b_max=100.0), n), 1e-6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = prog.solve(range(len(plants)), "CVXOPT", {})
    assert out.status == "optimal"
    return prog


def test_warm_start_is_interior_and_the_answer():
    plants = random_plants(4, 3, 6, seed=5)
    prog = _min_gamma_program(plants[:3], 4)
    prog.plants = plants  # the same programme on more poses (as a round of constraint generation)
    x = prog.reference
    c, Gl, hl, Gs, hs, sizes, keep = prog.data(range(6))
    d, r, w = scaling(Gl, hl, Gs, hs, sizes, x[keep], prog.groups[keep])
    st = warm_start(Gl, hl, Gs, hs, sizes, x[keep], (d, r, w))
    assert np.allclose(st["x"] * d, x[keep], rtol=1e-14)
    nl = len(hl)
    assert np.all(st["s"][:nl] >= sdp.WARM_SHIFT)
    off = nl
    for s in sizes:
        F = st["s"][off:off + s * s].reshape(s, s)
        assert np.array_equal(F, F.T)
        assert np.linalg.eigvalsh(F)[0] >= sdp.WARM_SHIFT * (1 - 1e-6)
        off += s * s
    # a block already inside its cone at x is moved by WARM_SHIFT·I, a violated one (a new pose) by more
    off = nl
    for s in sizes:
        Fx = (w * (hs - Gs @ x[keep]))[off - nl:off - nl + s * s].reshape(s, s)
        Fx = 0.5 * (Fx + Fx.T)
        shift = sdp.WARM_SHIFT + max(-float(np.linalg.eigvalsh(Fx)[0]), 0.0)
        np.testing.assert_allclose(st["s"][off:off + s * s], (Fx + shift * np.eye(s)).ravel(), rtol=1e-9,
                                   atol=1e-12 * max(1.0, float(np.max(np.abs(Fx)))))
        off += s * s
    assert min(np.linalg.eigvalsh((w * (hs - Gs @ x[keep]))[-sizes[-1] ** 2:].reshape(sizes[-1], sizes[-1]))) < 0


def _iterations(monkeypatch):
    its = []
    orig = sdp._cvxopt

    def counting(*a, **k):
        out = orig(*a, **k)
        its.append((out[3], k.get("start") is not None))
        return out

    monkeypatch.setattr(sdp, "_cvxopt", counting)
    monkeypatch.setitem(sdp._SOLVE, "CVXOPT", counting)
    return its


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_warm_started_rounds_give_the_full_sdps_gamma(monkeypatch, seed):
    its = _iterations(monkeypatch)
    plants = random_plants(4, 3, 40, seed=seed)
    limits = GainLimits(k_max=500.0, b_max=100.0)
    d = synthesize(plants, "minimize", limits=limits)
    full = synthesize(plants, "minimize", limits=limits, working_set=False)
    assert d.rounds >= 2 and any(w for _, w in its)  # rounds after the first started warm
    assert d.certified and d.gamma == pytest.approx(full.gamma, rel=1e-4)  # issue 11's target


def test_a_warm_start_that_stalls_is_solved_cold(monkeypatch):
    # A warm start given one iteration stops without an answer; the solve is repeated from
    # CVXOPT's own starting point and gives the cold answer.
    plants = random_plants(4, 3, 40, seed=1)
    limits = GainLimits(k_max=500.0, b_max=100.0)
    monkeypatch.setattr(sdp, "WARM_START", False)
    cold = synthesize(plants, "minimize", limits=limits)
    monkeypatch.setattr(sdp, "WARM_START", True)
    monkeypatch.setattr(sdp, "WARM_MAX_ITERS", 1)
    its = _iterations(monkeypatch)
    d = synthesize(plants, "minimize", limits=limits)
    assert d.gamma == cold.gamma and d.working_set == cold.working_set
    assert [n for n, w in its if w] and all(n >= 2 for n, w in its if w)  # one wasted iteration each


# ------------------------------------------------------------------------------------------
# Solvers
# ------------------------------------------------------------------------------------------


@pytest.mark.skipif("SDPA" not in cp.installed_solvers(), reason="sdpa-python is not installed")
def test_sdpa_is_silent_and_agrees(capfd):
    plants = two_link_plants()
    a = synthesize(plants, "minimize", limits=LIMITS, solver="SDPA")
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""
    b = synthesize(plants, "minimize", limits=LIMITS, solver="CVXOPT")
    assert a.certified and a.gamma == pytest.approx(b.gamma, rel=1e-4)


def test_max_eigs_of_the_answer_match_the_programme():
    # The programme's answer, re-assembled by numpy, is what the design reports.
    plants = random_plants(3, 2, 3, seed=9)
    prog = LmiProgram(plants, "diagonal", Bounds.resolve(GainLimits(k_max=500.0, b_max=100.0), 3), 1e-6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = prog.solve(range(3), "CVXOPT", {})
    lam = max_eigs(plants, out.gamma, out.Q, out.L)
    assert out.status == "optimal" and np.max(lam) <= -1e-6 * (1 - MARGIN_RTOL)
    M = np.block(lmi_blocks(plants[0], out.gamma, out.Q, out.L))
    assert np.linalg.eigvalsh(0.5 * (M + M.T))[-1] == pytest.approx(lam[0], rel=1e-9)


def test_the_decay_rate_adds_two_alpha_q_to_the_upper_left_block():
    """M̄ with the decay rate is M̄ + diag(2αQ, 0, 0) in continuous time, M̄ itself sampled: so
    M̄_α ⪯ −εI implies M̄ ⪯ −εI for any Q ≻ 0 (the certificate is unchanged)."""
    P = random_plants(3, 2, 1, seed=3)[0]
    rng = np.random.default_rng(4)
    R = rng.standard_normal((6, 6))
    Q, L = R @ R.T + np.eye(6), rng.standard_normal((3, 6))
    alpha = 0.25
    shift = np.zeros((6 + P.n_inputs + P.n_outputs,) * 2)
    shift[:6, :6] = 2 * alpha * Q
    np.testing.assert_allclose(np.block(lmi_blocks(P, 2.0, Q, L, decay=alpha)), lmi_matrix(P, 2.0, Q, L) + shift,
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(lmi_stack([P, P], 2.0, Q, L, decay=alpha)[1], lmi_matrix(P, 2.0, Q, L) + shift,
                               rtol=0, atol=1e-12)
    np.testing.assert_array_equal(np.block(lmi_blocks(P, 2.0, Q, L, sample_time=1e-3, decay=alpha)),
                                  lmi_matrix(P, 2.0, Q, L, sample_time=1e-3))  # sampled: the loop's own LMI
    assert LmiProgram([P], "diagonal", Bounds.resolve(None, 3), 1e-6).decay == DECAY_RATE
    assert DECAY_RATE > 10 * AXIS_ATOL  # a pole the synthesis keeps is clear of the checks' axis


def _iiwa_plants(count, spread=0.3, seed=2):
    """The iiwa 14 hybrid problem (larby_iiwa14_gamma10.yaml) at q* and ``count − 1`` draws
    q* + U(±spread) with cond J_c ≤ 1e3."""
    import importlib.resources

    import yaml

    from impedance_synth.methods.build import build_problem
    from impedance_synth.methods.schema import parse_spec

    doc = yaml.safe_load((importlib.resources.files("impedance_synth") / "problems" / "larby_iiwa14_gamma10.yaml")
                         .read_text())
    problem = build_problem(parse_spec(doc))
    q0 = np.asarray(problem.plants[0].q, dtype=float)
    rng = np.random.default_rng(seed)
    poses = [q0]
    while len(poses) < count:
        q = q0 + rng.uniform(-spread, spread, q0.size)
        if np.linalg.cond(problem.h_c.jacobian(q)) <= 1e3:
            poses.append(q)
    doc.update(poses=[q.tolist() for q in poses], gamma="minimize")
    doc.pop("pose_labels")
    doc["synthesis"]["gain_limits"] = {"k_max": 2000.0, "b_max": 20000.0}
    return build_problem(parse_spec(doc)).plants


@pytest.mark.slow
@pytest.mark.parametrize("objective", ["min_gamma", "compliant"])
def test_a_flat_optimum_keeps_every_pole_clear_of_the_axis(objective):
    """Min γ (and the most compliant gains) on the iiwa at 500 poses under k ≤ 2000, b ≤ 20000:
    the optimum is flat along the elbow-height stiffness, which the scaled programme drove to
    ~0 without a decay rate (a pole at −5e-8 1/s, measured, inside the checks' reach of the
    axis on a machine whose round-off differs).  With it, every pole of every pose's closed loop,
    computed by numpy, lies left of −α."""
    plants = _iiwa_plants(500)
    limits = GainLimits(k_max=2000.0, b_max=20000.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if objective == "min_gamma":
            d = synthesize(plants, "minimize", limits=limits, scaled=True)
        else:
            d = synthesize(plants, 2.0, objective="compliant", limits=limits, scaled=True)
    assert d.certified
    Acl = np.stack([P.A - P.B1 @ d.K for P in plants])
    assert np.max(np.linalg.eigvals(Acl).real) < -0.5 * DECAY_RATE
