"""Poses drawn from a workspace region, to check gains over it (``poses=region_poses(...)``).

The region language is that of ``impedance-synth certify`` (`impedance_synth.workflows.certify`):
``limits``, ``box:q2=-1.3..-1.1,…`` (joint ranges, rad), ``ee:x=0.4..0.6,…`` (end-effector
positions, m, reached by `impedance_synth.robots.ik.solve_ik`), a YAML file or its mapping.
Unlisted coordinates are held at the spec's first pose.
"""

from __future__ import annotations

import numpy as np

from impedance_synth.core.errors import InputError
from impedance_synth.testing.specs import Pose, as_problem, spec_poses

__all__ = ["region_poses"]


def region_poses(spec, region, n: int = 50, *, seed: int = 0, grid: bool = False) -> list[Pose]:
    """``n`` poses of ``region`` for the robot of ``spec`` (a ``method: hinf`` or ``damping`` spec).

    Parameters
    ----------
    spec : path, mapping or loaded problem
        The spec whose robot, first pose and (for ``ee`` regions) first frame-position
        coordinate define the region.
    region : str, path or mapping
        As for ``impedance-synth certify --region``.
    n : int
        Number of poses (random, uniform in the box; with ``grid``, at least ``n`` on a grid).
    seed : int
        Seed of the random draw (``numpy.random.default_rng``), so a test checks the same poses
        every run.
    grid : bool
        Evenly spaced values, ends included, along each varying coordinate.

    Returns
    -------
    list of Pose
        Labelled ``region[i]`` (1-based); pass them as ``poses=`` (beside the spec's) or ``at=``.

    Raises
    ------
    SpecError
        A wrong region (the message names the joint, axis or entry).
    InputError
        A spec without a robot, or an ``ee`` target the inverse kinematics does not reach (named
        with its position).
    """
    from impedance_synth.methods.build import build_robot
    from impedance_synth.workflows.certify.region import parse_region, reach, sample_region

    problem = as_problem(spec)
    s = problem.spec
    if getattr(s, "robot", None) is None:
        raise InputError(f"{problem.source}: a region needs a spec with a robot")
    robot = build_robot(s.robot, problem.base_dir)
    first = spec_poses(problem)
    q_ref = np.asarray(first[0].q if first else np.zeros(robot.n), dtype=float)
    tasks = getattr(s, "operation_space", None) or getattr(s, "task", None) or []
    frames = [c.frame for c in tasks if getattr(c, "type", None) == "frame_position"]
    reg = parse_region(region, robot, q_ref, default_frame=frames[0] if frames else None)
    pts = sample_region(reg, n, seed=seed, grid=grid)
    if reg.kind != "ee":
        return [Pose(f"region[{i + 1}]", tuple(float(v) for v in q)) for i, q in enumerate(pts)]
    out = []
    for i, target in enumerate(pts):
        q, err, err_r, converged = reach(robot, reg, target, q_ref, seed=seed * 1_000_003 + i)
        if not converged:
            raise InputError(f"region[{i + 1}]: the end-effector target {np.round(target, 6).tolist()} "
                             f"({', '.join(reg.labels)}; m, rad) of {reg.frame!r} is not reached (position error "
                             f"{err:.3g} m, rotation error {err_r:.3g} rad)")
        out.append(Pose(f"region[{i + 1}]", tuple(float(v) for v in q)))
    return out
