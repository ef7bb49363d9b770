"""Assertion that a flexible-joint closed loop is passive at τ_e → q̇ (Donaire et al. §III-C).

::

    from impedance_synth.testing import assert_positive_real

    def test_joint_stays_passive():
        assert_positive_real("problems/donaire_1dof.yaml", design={"K_F": 0.9, "K_G": 4.0})
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from impedance_synth.core.claims import Report, renamed_part
from impedance_synth.core.errors import InputError
from impedance_synth.testing.failures import raise_unless_passed
from impedance_synth.testing.feedback import joined, per_pose_claim, pose_part
from impedance_synth.testing.specs import Pose, as_problem, pose_list, respecified, spec_poses, with_extra

__all__ = ["AdmittanceCheck", "assert_positive_real"]


@dataclass(kw_only=True)
class AdmittanceCheck(Report):
    """Claim ``positive_real`` at every pose, with the test of each.

    Attributes
    ----------
    claims : list of Claim
    poses : list of Pose
    checks : list of PositiveRealCheck
        One per pose (:func:`impedance_synth.analysis.positive_real.positive_real`).
    """

    poses: list[Pose] = field(default_factory=list)
    checks: list = field(default_factory=list)


def _is_spec(system) -> bool:
    return isinstance(system, (str, Path, Mapping)) or all(hasattr(system, a) for a in ("method", "spec", "base_dir"))


def _admittances(system, design, poses, at, kyp, rtol):
    """(poses, checks, source) of a flexible spec at its poses, or of one linear system."""
    from impedance_synth.analysis.positive_real import PR_RTOL, positive_real

    rtol = PR_RTOL if rtol is None else rtol
    if not _is_spec(system):
        if design is not None or poses is not None or at is not None:
            raise InputError("design, poses and at go with a flexible spec, not with a linear system")
        return [Pose("system", ())], [positive_real(system, kyp=kyp, rtol=rtol)], "the admittance"
    from impedance_synth.methods.flexible.model import build

    problem = as_problem(system)
    if problem.method != "flexible":
        raise InputError(f"{problem.source}: a flexible-joint admittance needs a spec of method 'flexible', "
                         f"got {problem.method!r}")
    if design is not None:
        problem = respecified(problem, design=dict(design))
    # a point-mass link without ``pose``: its one (constant-mass) model, labelled "pose"
    chosen = with_extra(spec_poses(problem) if at is None else pose_list(at), pose_list(poses)) or [Pose("pose", ())]
    checks, analysis = [], problem.spec.analysis
    for p in chosen:
        spec = problem.spec if not p.q else respecified(problem, pose=list(p.q)).spec
        built = build(spec, problem.base_dir)
        checks.append(positive_real(built.model(), kyp=kyp and analysis.kyp, solver=analysis.solver,
                                    n_omega=analysis.n_omega, rtol=rtol))
    return chosen, checks, problem.source


def assert_positive_real(system, *, design: Mapping | None = None, poses=None, at=None, kyp: bool = True,
                         tol: float | None = None) -> AdmittanceCheck:
    """Assert that the admittance ``Y(s) = L[q̇]/L[τ_e]`` is positive real (the port passive).

    Parameters
    ----------
    system : path, mapping, loaded problem or linear system
        A ``method: flexible`` spec (its closed loop (16)–(17) with the outer loop (44), at its
        ``pose``), or a square linear system (``control.StateSpace``, ``(A, B, C[, D])``, a
        port-Hamiltonian model).
    design : mapping, optional
        Replaces the spec's ``design`` (e.g. ``{"K_F": 0.9, "K_G": 4.0}`` or
        ``{"J_e": ..., "K_e": ...}``).
    poses, at : list, optional
        More joint poses (rad) beside the spec's ``pose``, or poses instead of it.
    kyp : bool
        Also find a KYP certificate (and with the spec's ``analysis.kyp``).
    tol : float, optional
        δ relative to max‖Y‖ (both verdicts are for ``Y + δI``); default
        :data:`impedance_synth.analysis.positive_real.PR_RTOL`.

    Returns
    -------
    AdmittanceCheck

    Raises
    ------
    AssertionError
        Not positive real at a pose: the message names it and each failing sub-test (a pole in
        Re s > 0, a residue, the minimum of Y + Yᴴ and its frequency, the KYP LMI).
    """
    __tracebackhide__ = True
    chosen, checks, source = _admittances(system, design, poses, at, kyp, tol)

    def say(item):
        pose, pr = item
        parts = [pose_part(pose), ": "]
        failing = [c for c in pr.claims if not c.holds]
        for k, c in enumerate(failing):
            parts.append(("; " if k else "") + f"{c.name} (")
            # a failing sub-test's own numbers, as values when it has them (named c1_…, c2_…)
            parts.append(renamed_part(c.template, c.values, f"c{k + 1}_") if c.values else c.detail)
            parts.append(")")
        if not failing:
            parts.append("not passive")
        return joined(*parts)

    claim = per_pose_claim("positive_real", "admittance τ_e → q̇ positive real at every pose",
                           list(zip(chosen, checks)), lambda it: it[1].passive, say)
    return raise_unless_passed("positive realness", source, AdmittanceCheck(claims=[claim], poses=chosen,
                                                                            checks=checks))
