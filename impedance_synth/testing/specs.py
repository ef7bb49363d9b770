"""What a check is given: a spec (a path, a mapping or a loaded problem) and the poses to check it at.

* `as_problem` — a spec of any method as a `Problem` (method, validated spec, folder, source);
* `Pose` — a labelled joint pose (rad); `spec_poses` — the poses a spec names (``poses`` of an
  H∞ spec, ``q_star`` of a damping spec, ``pose`` of a flexible one);
* `pose_list` — extra poses as given by a user (joint vectors, `Pose`, a mapping label → q);
* `with_extra` — the poses to check: given ones, then extra ones not among them;
* `respecified` — the same spec with one field replaced (re-validated), to check it elsewhere.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from impedance_synth.core.errors import InputError, InputTypeError
from impedance_synth.methods.problem import Problem, load

__all__ = ["Pose", "as_problem", "spec_poses", "pose_list", "respecified", "with_extra"]


class Pose(NamedTuple):
    """A joint pose and the label that names it in messages and in test ids.

    Attributes
    ----------
    label : str
    q : tuple of float
        Joint values, rad (m for a prismatic joint).
    """

    label: str
    q: tuple[float, ...]

    def __str__(self) -> str:
        return f"{self.label!r} (q = [{', '.join(f'{v:.6g}' for v in self.q)}])"


def as_problem(spec) -> Problem:
    """A spec of any method: a YAML file, a mapping of its fields, or a loaded `Problem` (``isx.load``).

    Raises
    ------
    SpecError
        A wrong field (the message names it) or an unknown method.
    InputTypeError
        Neither a path, a mapping nor a loaded problem.
    """
    if isinstance(spec, Problem):
        return spec
    if isinstance(spec, (Mapping, str, Path)):
        return load(spec)
    raise InputTypeError(f"spec: expected a spec file, a mapping of its fields or a loaded problem "
                         f"(isx.load), got {type(spec).__name__}")


def respecified(problem: Problem, **fields) -> Problem:
    """``problem`` with ``fields`` replaced in its spec, validated again by its method."""
    from impedance_synth.methods.registry import method_module

    data = {**problem.spec.model_dump(mode="json"), **fields}
    return Problem(problem.method, method_module(problem.method).parse_spec(data, source=problem.source),
                   problem.base_dir, problem.source)


def spec_poses(problem: Problem) -> list[Pose]:
    """The poses a spec names, labelled as in its messages (``pose_labels``, else ``pose i``)."""
    s = problem.spec
    if problem.method == "hinf":
        labels = s.pose_labels or [f"pose {i + 1}" for i in range(len(s.poses))]
        return [Pose(lab, tuple(float(v) for v in q)) for lab, q in zip(labels, s.poses)]
    q = getattr(s, "q_star", None) if problem.method == "damping" else getattr(s, "pose", None)
    if q is None:
        return []
    label = "q*" if problem.method == "damping" else "pose"
    return [Pose(label, tuple(float(v) for v in np.atleast_1d(np.asarray(q, dtype=float))))]


def pose_list(poses, n: int | None = None) -> list[Pose]:
    """Poses as a user gives them: joint vectors (labelled ``poses[i]``), `Pose` objects, or a
    mapping label → joint vector; ``n`` (if given) is the number of joints each must have."""
    if poses is None:
        return []
    if isinstance(poses, Pose):
        poses = [poses]
    items = poses.items() if isinstance(poses, Mapping) else (
        (p.label, p.q) if isinstance(p, Pose) else (f"poses[{i + 1}]", p) for i, p in enumerate(poses))
    out = []
    for label, q in items:
        try:
            v = np.atleast_1d(np.asarray(q, dtype=float))
        except (TypeError, ValueError) as e:
            raise InputError(f"poses ({label}): expected joint values, got {q!r}") from e
        if v.ndim != 1 or (n is not None and v.size != n):
            raise InputError(f"poses ({label}): expected {n if n is not None else 'a vector of'} joint values, "
                             f"got shape {v.shape}")
        out.append(Pose(str(label), tuple(float(x) for x in v)))
    return out


def with_extra(base: Sequence[Pose], extra: Sequence[Pose]) -> list[Pose]:
    """``base`` then the poses of ``extra`` not already in it (same label and joint values)."""
    return list(base) + [p for p in extra if p not in base]
