"""Gains checked over a workspace region: `region_poses` feeding the assert helpers."""

from __future__ import annotations

import numpy as np
import pytest

from impedance_synth.core.errors import InputError, SpecError
from impedance_synth.testing import assert_l2_gain, region_poses
from paths import PROBLEMS
from two_link_reference import PAPER_GAINS

SPEC = PROBLEMS / "larby_two_link_gamma0p1.yaml"


def test_joint_box_poses_lie_in_the_box_and_repeat_with_the_seed():
    poses = region_poses(SPEC, "box:q2=1.2..1.8", n=20, seed=3)
    q = np.array([p.q for p in poses])
    assert q.shape == (20, 2) and np.all((q[:, 1] >= 1.2) & (q[:, 1] <= 1.8))
    assert np.ptp(q[:, 0]) == 0.0  # q1 held at the spec's first pose
    assert [p.label for p in poses[:2]] == ["region[1]", "region[2]"]
    assert region_poses(SPEC, "box:q2=1.2..1.8", n=20, seed=3) == poses


def test_ee_region_poses_reach_their_targets():
    """The end effector of §V-A's arm (1 m links) by hand: x = c1 + c12, y = s1 + s12."""
    poses = region_poses(SPEC, "ee:x=0.6..0.9,y=0.4..0.6", n=6, seed=1)
    assert len(poses) == 6
    for p in poses:
        q1, q2 = p.q
        x, y = np.cos(q1) + np.cos(q1 + q2), np.sin(q1) + np.sin(q1 + q2)
        assert 0.6 - 1e-5 <= x <= 0.9 + 1e-5 and 0.4 - 1e-5 <= y <= 0.6 + 1e-5


def test_l2_gain_over_a_region_names_the_region_pose_that_fails():
    k, b = PAPER_GAINS[0.1]
    near = region_poses(SPEC, "box:q1=-1.05..-0.95,q2=2.52..2.62", n=4)  # around the paper's pose a
    assert_l2_gain(SPEC, k, b, 0.1, poses=near, tol=0.1)
    soft_k, soft_b = PAPER_GAINS[10.0]
    with pytest.raises(AssertionError, match=r"'region\[\d+\]' \(q = \["):
        assert_l2_gain(SPEC, soft_k, soft_b, 0.1, at=near)


def test_bad_regions_are_named():
    with pytest.raises(SpecError, match="region"):
        region_poses(SPEC, "sphere:r=1", n=3)
    with pytest.raises(InputError, match="not reached"):
        region_poses(SPEC, "ee:x=5..6", n=2)  # 2 m of reach
