"""Parametrise a pytest check over the poses of a spec: one test per pose, named by its label."""

from __future__ import annotations

from impedance_synth.testing.specs import as_problem, pose_list, spec_poses, with_extra

__all__ = ["poses_of"]


def poses_of(spec, poses=None) -> list:
    """The spec's poses (and ``poses``) as ``pytest.param(Pose, id=label)``, for ``parametrize``.

    ::

        @pytest.mark.parametrize("pose", poses_of(SPEC))
        def test_gamma(pose):
            assert_l2_gain(SPEC, k, b, 0.1, at=pose)

    Parameters
    ----------
    spec : path, mapping or loaded problem
        Of any method: the ``poses`` of an H∞ spec, ``q_star`` of a damping spec, ``pose`` of a
        flexible one.
    poses : list, optional
        More joint poses (joint vectors, `Pose` objects, or a mapping label → joint vector).

    Returns
    -------
    list of pytest.param
        Each holds one `impedance_synth.testing.Pose` (label, q in rad), with the label as test id.
    """
    import pytest

    chosen = with_extra(spec_poses(as_problem(spec)), pose_list(poses))
    return [pytest.param(p, id=p.label) for p in chosen]
