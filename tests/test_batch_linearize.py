"""Batched linearisation (opspace.batch) against the pose-by-pose `linearize` (Larby & Forni eq. (7))."""

import importlib

import numpy as np
import pytest

from impedance_synth.core.errors import DimensionError, SingularPoseError
from impedance_synth.opspace import linearize
from impedance_synth.opspace.batch import linearize_batch
from impedance_synth.methods.build import build_problem
from impedance_synth.methods.schema import load_spec
from paths import ROOT
from two_link_reference import PAPER_GAINS

#: numpy's stacked solve/inv/matmul run the same LAPACK/BLAS kernels per slice: equal to round-off.
RTOL = 1e-12
FIELDS = ("B1", "B2", "C", "Lambda", "M", "Jc", "Jd", "z_c", "z_d")


def _problem(name):
    spec, base = load_spec(ROOT / "problems" / name)
    return spec, build_problem(spec, base)


def _random_poses(robot, P, seed):
    rng = np.random.default_rng(seed)
    lo, hi = np.maximum(robot.lower_limits, -3.0), np.minimum(robot.upper_limits, 3.0)
    return lo + rng.random((P, robot.n)) * (hi - lo)


def _assert_same(batch, i, plant):
    for f in FIELDS:
        x, y = getattr(batch, f)[i], getattr(plant, f)
        scale = max(1.0, float(np.max(np.abs(y))))
        np.testing.assert_allclose(x, y, rtol=RTOL, atol=RTOL * scale, err_msg=f"{f} at pose {i + 1}")
    np.testing.assert_array_equal(batch.A, plant.A)
    assert batch.cond_Jc[i] == pytest.approx(plant.cond_Jc, rel=RTOL)


@pytest.mark.parametrize("name", ["larby_two_link_gamma10.yaml", "larby_iiwa14_gamma10.yaml"])
def test_batch_equals_pose_by_pose(name):
    spec, pr = _problem(name)
    poses = _random_poses(pr.robot, 200, seed=3)
    W1, W2 = spec.disturbance.W1, spec.disturbance.W2
    batch = linearize_batch(pr.h_c, pr.h_d, poses, W1, W2)
    assert len(batch) == 200 and not np.any(batch.singular)
    for i, q in enumerate(poses):
        _assert_same(batch, i, linearize(pr.h_c, pr.h_d, q, W1, W2))


def test_batch_plant_is_an_opspace_plant():
    spec, pr = _problem("larby_iiwa14_gamma10.yaml")
    batch = linearize_batch(pr.h_c, pr.h_d, spec.poses, spec.disturbance.W1, spec.disturbance.W2, labels=["q*"])
    p, ref = batch.plant(0), pr.plants[0]  # the spec's own plant, built by linearize
    assert p.label == "q*"
    for f in ("A", "B1", "B2", "C", "Lambda"):
        np.testing.assert_allclose(getattr(p, f), getattr(ref, f), rtol=RTOL, atol=1e-14)


def test_closed_loop_matrices():
    spec, pr = _problem("larby_two_link_gamma10.yaml")
    poses = _random_poses(pr.robot, 20, seed=5)
    batch = linearize_batch(pr.h_c, pr.h_d, poses, spec.disturbance.W1, spec.disturbance.W2)
    K = np.hstack([np.diag(PAPER_GAINS[10.0][0]), np.diag(PAPER_GAINS[10.0][1])])  # Larby & Forni §V-A, γ = 10
    Acl = batch.closed_loop_A(K)
    for i in range(20):
        p = batch.plant(i)
        np.testing.assert_allclose(Acl[i], p.A - p.B1 @ K, rtol=1e-13, atol=1e-12)
    with pytest.raises(DimensionError, match="K"):
        batch.closed_loop_A(np.eye(2))


def test_singular_pose_is_marked_not_raised():
    """q2 = 0 stretches the 2-link arm: J_c is singular; the other poses are unaffected."""
    spec, pr = _problem("larby_two_link_gamma10.yaml")
    W1, W2 = spec.disturbance.W1, spec.disturbance.W2
    poses = np.array([[0.3, 1.0], [0.5, 0.0], [-0.2, 2.0], [0.1, 1e-9]])
    batch = linearize_batch(pr.h_c, pr.h_d, poses, W1, W2)
    np.testing.assert_array_equal(batch.singular, [False, True, False, True])
    assert not np.isfinite(batch.cond_Jc[1]) or batch.cond_Jc[1] > 1e8
    assert batch.cond_Jc[3] > 1e8  # sin(1e-9) ≈ 1e-9: condition number ≈ 1/q2
    assert np.all(np.isnan(batch.B1[1])) and np.all(np.isnan(batch.C[3]))
    for i in (0, 2):
        _assert_same(batch, i, linearize(pr.h_c, pr.h_d, poses[i], W1, W2))
    with pytest.raises(SingularPoseError, match=r"pose 2 .*condition number"):
        batch.plant(1)
    # the same limit as linearize: a pose above it is singular there too
    with pytest.raises(SingularPoseError):
        linearize(pr.h_c, pr.h_d, poses[3], W1, W2)


def test_bad_inputs_are_named():
    spec, pr = _problem("larby_two_link_gamma10.yaml")
    W1, W2 = spec.disturbance.W1, spec.disturbance.W2
    with pytest.raises(DimensionError, match="poses"):
        linearize_batch(pr.h_c, pr.h_d, np.zeros((3, 3)), W1, W2)
    with pytest.raises(ValueError, match="pose 2"):
        linearize_batch(pr.h_c, pr.h_d, [[0.0, 1.0], [np.nan, 1.0]], W1, W2)
    with pytest.raises(DimensionError, match="W1"):
        linearize_batch(pr.h_c, pr.h_d, [[0.0, 1.0]], [1.0, 2.0, 3.0], W2)
    from impedance_synth.opspace import build_map

    h_x = build_map(pr.robot, [{"type": "frame_position", "frame": "ee", "axes": ["x"]}])
    with pytest.raises(SingularPoseError, match="not square"):
        linearize_batch(h_x, h_x, [[0.0, 1.0]], [1.0], [1.0])


def test_poses_split_over_forked_workers_are_the_same_plants(monkeypatch):
    """`linearize_poses` over a worker and this process: the loop's plants, number for number, and
    the loop's error (naming the first singular pose) when a pose in the worker's half is singular."""
    lin = importlib.import_module("impedance_synth.opspace.linearize")  # the module, not the function

    spec, problem = _problem("larby_iiwa14_gamma10.yaml")
    poses = list(_random_poses(problem.robot, 12, seed=4))
    args = (problem.h_c, problem.h_d, poses, spec.disturbance.W1, spec.disturbance.W2)
    serial = lin.linearize_poses(*args)
    calls = []
    real = lin.map_forked
    monkeypatch.setattr(lin, "map_forked", lambda *a, **k: calls.append(a[1]) or real(*a, **k))
    monkeypatch.setattr(lin, "WORKERS", 2)
    monkeypatch.setattr(lin, "FORK_MIN_POSES", 4)
    forked = lin.linearize_poses(*args)
    assert calls == [[(0, 6), (6, 12)]]  # the forked path ran, in two halves
    assert len(forked) == len(serial)
    for a, b in zip(forked, serial):
        for f in FIELDS + ("A", "q"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
        assert a.cond_Jc == b.cond_Jc
    # a limit that the first half (this process) meets and some pose of the second half (the worker) does not
    conds = [p.cond_Jc for p in serial]
    limit = max(conds[:6]) * 1.0001
    first = next((i for i in range(6, 12) if conds[i] > limit), None)
    if first is None:  # the draw put the worst pose in the first half: swap the halves
        poses, conds = poses[6:] + poses[:6], conds[6:] + conds[:6]
        args = (problem.h_c, problem.h_d, poses, spec.disturbance.W1, spec.disturbance.W2)
        limit = max(conds[:6]) * 1.0001
        first = next(i for i in range(6, 12) if conds[i] > limit)
    errors = []
    for fork_min in (10**6, 4):
        monkeypatch.setattr(lin, "FORK_MIN_POSES", fork_min)
        with pytest.raises(SingularPoseError) as e:
            lin.linearize_poses(*args, max_condition=limit)
        errors.append(e.value)
    assert [err.pose_index for err in errors] == [first, first]
    assert str(errors[0]) == str(errors[1]) and f"pose {first + 1} " in str(errors[1])
