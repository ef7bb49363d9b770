"""The split of real roots into overdamped modes in ``certify`` of damping and modal designs.

Real roots are split by following them from the undamped loop (`design.modal.follow_modes`), the
modal analysis's rule: the same split as `modal_analysis`, unchanged when the inputs move by
rounding or the steps are made shorter, right on decoupled systems whose modes are known in
closed form, and flagged only where the continuation itself does not decide.
"""

import numpy as np
import pytest

import impedance_synth.design.modal.analysis as analysis
import impedance_synth.workflows.certify as cz
import impedance_synth.workflows.certify.modes as modes_module
from impedance_synth.design.modal import follow_modes, modal_analysis
from impedance_synth.methods.damping import solve_file as solve_damping_file
from impedance_synth.methods.modal import solve_file as solve_modal_file
from impedance_synth.opspace.plant import state_matrix
from impedance_synth.workflows.certify.modes import _built, joint_gains, modes_design
from impedance_synth.workflows.certify.region import parse_region, sample_region
from paths import PROBLEMS

pytestmark = pytest.mark.filterwarnings("ignore:Port .* is already in use:UserWarning")

#: A modal design's region around its pose (one zero mode: the split runs on the reduced system).
CIRCLE_REGION = "box:q2=-1.2..-0.4,q4=-2.8..-1.9,q6=1..2"


@pytest.fixture(scope="module")
def c1():
    return solve_damping_file(PROBLEMS / "coleman_panda_C1.yaml").to_dict()


@pytest.fixture(scope="module")
def circle():
    return solve_modal_file(PROBLEMS / "saldarriaga_panda_circle.yaml").to_dict()


def _systems(doc, region: str, n: int):
    """(q, M, K_q, D_q) at n poses of a region, as certify forms them."""
    design, robot = modes_design(doc)
    spec, _, task_map = _built(design.method, doc["spec"], doc.get("spec_dir"))
    reg = parse_region(region, robot, design.q_ref, default_frame=design.frame)
    out = []
    for q in sample_region(reg, n, seed=3):
        K, D, _ = joint_gains(design, spec, robot, task_map, q)
        out.append((q, robot.mass_matrix(q), K, D))
    return out


def _pairs(labels):
    return sorted(tuple(np.flatnonzero(labels == k)) for k in np.unique(labels))


def _moved(rng):
    """``state_matrix`` with every entry of the result moved by 1e-15 relative (seeded)."""
    def moved(*args):
        A = state_matrix(*args)
        return A * (1.0 + 1e-15 * rng.standard_normal(A.shape))

    return moved


# ------------------------------------------------------------------------------ (a) rounding
@pytest.mark.slow
@pytest.mark.parametrize("case, region, n", [("c1", "limits", 200), ("circle", CIRCLE_REGION, 40)])
def test_rounding_of_A_does_not_change_the_modes(client, tmp_path, monkeypatch, request, case, region, n):
    """The same region certified twice, the second time with every entry of every A(q) moved by
    1e-15 (relative): the same split at every pose, so the same ζ of every mode to rounding."""
    doc = request.getfixturevalue(case)
    kw = dict(region=region, n=n, client=client, progress=False, plot=False)
    ref = cz.certify(doc, out_dir=tmp_path / "ref", **kw)
    monkeypatch.setattr(modes_module, "state_matrix", _moved(np.random.default_rng(7)))
    moved = cz.certify(doc, out_dir=tmp_path / "moved", **kw)
    split = [r["pairing"] for r in ref.records]
    assert split.count("continuation") >= n // 4  # most poses have real roots to split
    for a, b in zip(ref.records, moved.records):
        assert a["pairing"] == b["pairing"] and a["kinds"] == b["kinds"]
        np.testing.assert_allclose(b["omega_n"], a["omega_n"], rtol=1e-9)
        np.testing.assert_allclose(b["zeta"], a["zeta"], rtol=1e-9, atol=1e-12)
    assert ref.n_ambiguous == moved.n_ambiguous == 0


@pytest.mark.slow
def test_shorter_steps_follow_the_same_paths(c1):
    """Steps 64 times shorter than the longest step split the roots of 40 Panda poses the same way:
    the accepted steps resolve the paths, so the split does not depend on which steps are taken."""
    systems = _systems(c1, "limits", 40)
    A = np.stack([state_matrix(M, K, D) for _, M, K, D in systems])
    lam = np.linalg.eigvals(A)
    coarse, st_coarse = follow_modes(A, lam)
    fine, st_fine = follow_modes(A, lam, max_step=1.0 / 1024, max_steps=20000)
    assert np.all(st_coarse == 0) and np.all(st_fine == 0)
    assert [_pairs(x) for x in coarse] == [_pairs(x) for x in fine]


def test_certify_splits_as_the_modal_analysis(c1, circle):
    """At poses away from the design pose certify's modes, overdamped ones included, are those of
    `modal_analysis` (the same rule; the zero mode of the modal design split off the same way)."""
    for doc, region, n in ((c1, "limits", 12), (circle, CIRCLE_REGION, 6)):
        for q, M, K, D in _systems(doc, region, n):
            lam = np.linalg.eigvals(state_matrix(M, K, D))
            ours, pairing = modes_module.pose_modes(lam, M, K, D)
            an = modal_analysis(M, K, D)
            theirs = sorted((m.omega_n, m.zeta) for m in an.modes if m.kind != "zero")
            live = sorted((x["omega_n"], x["zeta"]) for x in ours if x["kind"] != "zero")
            np.testing.assert_allclose(live, theirs, rtol=1e-9)
            assert sum(x["kind"] == "zero" for x in ours) == an.n_zero
            assert pairing in ("conjugate", "continuation")


# ------------------------------------------------------------------------------ (b) closed form
@pytest.mark.parametrize("seed", range(4))
def test_decoupled_modes_are_split_into_their_closed_form(seed):
    """Four overdamped modes (ω, ζ) and an underdamped one, decoupled in coordinates hidden by a
    random congruence T: roots ω(−ζ ± √(ζ² − 1)).  Their real roots interleave at s = 1 (a split
    by sorted order is wrong), and on the way from s = 0 the fast root of the mode ω = 7.7 crosses
    the fast roots of the three others (exactly: the modes are decoupled)."""
    rng = np.random.default_rng(seed)
    w = np.array([1.0, 2.3, 4.1, 7.7, 3.0])
    zeta = np.array([5.3, 2.9, 1.6, 1.15, 0.3])
    T = rng.normal(size=(5, 5)) + 3 * np.eye(5)
    M, K, D = T.T @ T, T.T @ np.diag(w**2) @ T, T.T @ np.diag(2 * zeta * w) @ T
    lam = np.linalg.eigvals(state_matrix(M, K, D))
    assert np.count_nonzero(lam.imag == 0) == 8
    got, pairing = modes_module.pose_modes(lam, M, K, D)
    assert pairing == "continuation"
    order = np.argsort(-w)  # certify lists modes by decreasing ω_n
    np.testing.assert_allclose([m["omega_n"] for m in got], w[order], rtol=1e-8)
    np.testing.assert_allclose([m["zeta"] for m in got], zeta[order], rtol=1e-8)
    assert [m["kind"] for m in got] == ["overdamped", "overdamped", "underdamped", "overdamped", "overdamped"]
    real = np.sort(lam[lam.imag == 0].real)
    sorted_zeta = [-(a + b) / (2 * np.sqrt(a * b)) for a, b in zip(real[0::2], real[1::2])]
    assert not np.allclose(np.sort(sorted_zeta), np.sort(zeta[zeta > 1]), rtol=1e-3)


def test_a_redundant_task_has_its_zero_modes_split_off():
    """K_q = JᵀK_xJ, D_q = JᵀD_xJ of a 3×7 task: four exact zero modes (the self-motion) set apart,
    the three task modes followed on the reduced system and equal to its modal analysis."""
    rng = np.random.default_rng(4)
    J = rng.normal(size=(3, 7))
    B = rng.normal(size=(7, 7))
    M = B @ B.T + 7 * np.eye(7)
    K, D = J.T @ np.diag([400.0, 900.0, 100.0]) @ J, J.T @ np.diag([300.0, 20.0, 150.0]) @ J
    lam = np.linalg.eigvals(state_matrix(M, K, D))
    got, _ = modes_module.pose_modes(lam, M, K, D)
    assert [m["kind"] for m in got].count("zero") == 4
    an = modal_analysis(M, K, D)
    theirs = sorted((m.omega_n, m.zeta) for m in an.modes if m.kind != "zero")
    np.testing.assert_allclose(sorted((m["omega_n"], m["zeta"]) for m in got if m["kind"] != "zero"), theirs,
                               rtol=1e-9)


# ------------------------------------------------------------------------------ (c) flagged poses
@pytest.mark.slow
def test_no_pose_of_a_panda_region_is_flagged(client, tmp_path, c1):
    """1000 poses within the Panda's joint limits (C1, ξ = 1): the continuation splits the real roots
    at every pose (986 of them were flagged by the earlier split by mode shapes)."""
    rep = cz.certify(c1, "limits", 1000, out_dir=tmp_path, client=client, progress=False, plot=False)
    assert rep.n_ambiguous == 0 and rep.to_dict()["n_ambiguous_pairing"] == 0
    assert {r["pairing"] for r in rep.records} <= {"conjugate", "continuation"}
    assert "continuation from C = 0" not in rep.summary()


def test_poses_the_continuation_does_not_decide_are_flagged(client, tmp_path, monkeypatch, c1):
    """A continuation cut short (3 steps) pairs by sorted order and flags the pose; one whose steps
    may not be halved below 1/32 takes them untested and flags the pose as unresolved."""
    kw = dict(region="limits", n=8, client=client, progress=False, plot=False)
    monkeypatch.setattr(modes_module, "follow_modes", lambda A, lam: follow_modes(A, lam, max_steps=3))
    cut = cz.certify(c1, out_dir=tmp_path / "cut", **kw)
    split = [r for r in cut.records if r["pairing"] != "conjugate"]
    assert split and all(r["pairing"] == "sorted" and r["ambiguous_pairing"] for r in split)
    assert cut.n_ambiguous == len(split) and "continuation from C = 0 did not split" in cut.summary()
    monkeypatch.setattr(modes_module, "follow_modes", follow_modes)
    monkeypatch.setattr(analysis, "_H_MIN", 1.0 / 32)
    coarse = cz.certify(c1, out_dir=tmp_path / "coarse", **kw)
    assert any(r["pairing"] == "unresolved" and r["ambiguous_pairing"] for r in coarse.records)
    rows = (tmp_path / "coarse" / "coleman_panda_C1.certify.csv").read_text().splitlines()
    assert "pairing" in rows[0].split(",") and any(",unresolved," in row for row in rows[1:])
