"""Assertions on operation-space gains of an H∞ spec (Larby & Forni): L2 gain and passivity.

::

    from impedance_synth.testing import assert_l2_gain

    def test_my_gains():
        assert_l2_gain("problems/larby_two_link_gamma0p1.yaml", k=(367.52, 1267.59), b=(82.57, 20.3),
                       gamma=0.1)
"""

from __future__ import annotations

from impedance_synth.core.errors import InputError
from impedance_synth.testing.failures import raise_unless_passed
from impedance_synth.testing.feedback import FeedbackCheck, check_feedback, feedback_matrix
from impedance_synth.testing.specs import as_problem, pose_list, respecified, spec_poses, with_extra

__all__ = ["assert_l2_gain", "assert_passive", "check_hinf_gains"]


def check_hinf_gains(spec, k, b, *, gamma=None, passivity=False, poses=None, at=None, control_rate=None,
                     delay_samples=None, tol=0.0, kyp=True) -> tuple[FeedbackCheck, str]:
    """The `FeedbackCheck` of gains on a ``method: hinf`` spec, and how messages name the spec.

    The plants (7) are built at the spec's poses (or at ``at``) and at ``poses``; the control
    rate is ``control_rate`` or else the spec's ``synthesis.control_rate``, and the samples of
    computational delay ``delay_samples`` or else the spec's ``synthesis.delay_samples`` (0
    without a rate).
    """
    from impedance_synth.methods.build import build_problem

    problem = as_problem(spec)
    if problem.method != "hinf":
        raise InputError(f"{problem.source}: gains in operation space need a spec of method 'hinf', "
                         f"got method {problem.method!r}")
    chosen = with_extra(spec_poses(problem) if at is None else pose_list(at), pose_list(poses))
    if not chosen:
        raise InputError("at: no pose to check")
    problem = respecified(problem, poses=[list(p.q) for p in chosen], pose_labels=[p.label for p in chosen])
    built = build_problem(problem.spec, problem.base_dir)
    K = feedback_matrix(k, b, built.h_c.dim)
    syn = problem.spec.synthesis
    rate = syn.control_rate if control_rate is None else control_rate
    delay = syn.delay if delay_samples is None else delay_samples  # 0 without the spec's control_rate (schema)
    report = check_feedback(built.plants, chosen, K, gamma=gamma, passivity=passivity, kyp=kyp,
                            control_rate=rate, delay_samples=delay, tol=tol)
    return report, problem.source


def assert_l2_gain(spec, k, b=None, gamma=None, *, poses=None, at=None, control_rate=None, delay_samples=None,
                   tol: float = 0.0, passive: bool = False, kyp: bool = True) -> FeedbackCheck:
    """Assert that gains keep ‖F_d → y‖∞ ≤ γ at every pose of a spec (Larby & Forni eq. (3)).

    Parameters
    ----------
    spec : path, mapping or loaded problem
        A ``method: hinf`` spec (robot, task maps, weights W1, W2, poses): a YAML file, its
        fields, or ``isx.load(...)``.
    k : array_like, shape (N,), (N, N) or (N, 2N)
        Stiffness diag(k) (N/m or N·m/rad per coordinate), a full K1, or the whole ``[K1 K2]``
        (then ``b`` is None).
    b : array_like, shape (N,) or (N, N), optional
        Damping diag(b) (N·s/m or N·m·s/rad) or a full K2.
    gamma : float
        The bound on the L2 gain from F_d to y = (W1 δz_d, W2 ż_d).
    poses : list, optional
        More joint poses (rad) to check beside the spec's: joint vectors, `Pose` objects (e.g.
        from `poses_of`), or a mapping label → joint vector.
    at : list or Pose, optional
        Check at these poses instead of the spec's (same forms as ``poses``).
    control_rate : float, optional
        Hz: also check the zero-order-hold loop at this rate (stability, ℓ2 gain ≤ γ).  Default:
        the spec's ``synthesis.control_rate``.
    delay_samples : int, optional
        Samples of computational delay of that loop (the force of period k computed from the
        state of period k − N).  Default: the spec's ``synthesis.delay_samples`` (0 if not given).
    tol : float
        Relative slack of the bound (passes up to ``γ (1 + tol)``).
    passive : bool
        Also assert passivity at F_d → ż_d (as `assert_passive`).
    kyp : bool
        With ``passive``: also look for a KYP certificate.

    Returns
    -------
    FeedbackCheck
        Claims (ids ``stable``, ``hinf_norm``, ``sampled_stable``, ``sampled_data``,
        ``positive_real``) and the numbers of every pose.

    Raises
    ------
    AssertionError
        A claim fails: the message names the pose (label and joint values), the claim and the
        norm against γ.
    InputError, DimensionError, SpecError
        Wrong arguments or spec.
    """
    __tracebackhide__ = True
    if gamma is None:
        raise InputError("gamma: the bound of the L2 gain is required")
    report, source = check_hinf_gains(spec, k, b, gamma=gamma, passivity=passive, poses=poses, at=at,
                                      control_rate=control_rate, delay_samples=delay_samples, tol=tol, kyp=kyp)
    return raise_unless_passed(f"L2 gain ≤ γ = {float(gamma):g}", source, report)


def assert_passive(spec, k, b=None, *, poses=None, at=None, control_rate=None, delay_samples=None,
                   tol: float = 0.0, kyp: bool = True) -> FeedbackCheck:
    """Assert that gains keep the port ``F_d → ż_d`` passive at every pose (Larby & Forni Thm 1).

    The closed loop must be stable and its admittance positive real at each pose (the frequency
    test and, with ``kyp``, a KYP certificate; :func:`impedance_synth.analysis.certificates.is_positive_real`).
    Theorem 1 promises it for ``diag(k), diag(b) ≻ 0``; a full K1, K2 is checked, not assumed.
    Parameters as for `assert_l2_gain` (without γ); with a control rate the sampled loop (with
    its delay) must also be stable.  ``tol`` lets ``λ_min(G + Gᴴ)`` go down to ``−2 tol max‖G‖``.

    Returns
    -------
    FeedbackCheck

    Raises
    ------
    AssertionError
        Not passive (or unstable) at a pose: the message names it and ``λ_min(G + Gᴴ)``.
    """
    __tracebackhide__ = True
    report, source = check_hinf_gains(spec, k, b, passivity=True, poses=poses, at=at,
                                      control_rate=control_rate, delay_samples=delay_samples, tol=tol, kyp=kyp)
    return raise_unless_passed("passivity at F_d → ż_d", source, report)
