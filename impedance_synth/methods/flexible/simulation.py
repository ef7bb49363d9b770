"""The time response of a ``method: flexible`` spec (its ``simulation`` scenario)."""

from __future__ import annotations

import numpy as np

from impedance_synth.core.errors import SpecError, UnknownFrameError
from impedance_synth.core.expr import ExpressionError, evaluate
from impedance_synth.core.ranges import SAMPLES_RANGE, range_text
from impedance_synth.design.flexible import gains_from_shaped
from impedance_synth.methods.flexible.model import Problem, matrix_of_spec, target_tf
from impedance_synth.methods.flexible.schema import PointMassLink

__all__ = ["run_simulation", "simulate_spec"]


#: Bounds of the relative and absolute tolerances of the integrator: positive, and below 1 (a
#: tolerance of 1 or more accepts any answer).
_TOL_RANGE = (0.0, 1.0)


def _sim_options(problem: Problem) -> dict:
    """The ``simulation`` options of a flexible spec, each checked and named when wrong (`SpecError`)."""
    sim = problem.spec.simulation or {}
    if not isinstance(sim, dict):
        raise SpecError(f"simulation: expected a mapping of options, got {type(sim).__name__}")
    sim = dict(sim)
    allowed = {"run", "t_final", "step", "J_e_over_J", "n_samples", "rtol", "atol"}
    unknown = sorted(set(sim) - allowed)
    if unknown:
        raise SpecError(f"simulation: unknown field(s) {', '.join(unknown)}; expected {', '.join(sorted(allowed))}")
    step = sim.get("step") or {}
    if not isinstance(step, dict):
        raise SpecError(f"simulation.step: expected a mapping (joint, value, t_on), got {step!r}")
    unknown = sorted(set(step) - {"joint", "value", "t_on"})
    if unknown:
        raise SpecError(f"simulation.step: unknown field(s) {', '.join(map(str, unknown))}; expected joint, value, t_on")
    factors = sim.get("J_e_over_J", [])
    if not isinstance(factors, list):
        raise SpecError(f"simulation.J_e_over_J: expected a list of factors, got {factors!r}")

    def num(field: str, value):
        try:
            return evaluate(value)
        except ExpressionError as e:
            raise SpecError(f"simulation.{field}: {e}") from None

    t_final = num("t_final", sim.get("t_final", 1.0))
    value = num("step.value", step.get("value", 1.0))
    t_on = num("step.t_on", step.get("t_on", 0.0))
    rtol = num("rtol", sim.get("rtol", 1e-6))
    atol = num("atol", sim.get("atol", 1e-8))
    factors = [num(f"J_e_over_J[{i + 1}]", f) for i, f in enumerate(factors)]
    if not t_final > 0:
        raise SpecError(f"simulation.t_final: must be positive (s), got {t_final}")
    if not 0 <= t_on < t_final:
        raise SpecError(f"simulation.step.t_on: must be within [0, t_final) s, got {t_on}")
    for name, tol in (("rtol", rtol), ("atol", atol)):
        if not _TOL_RANGE[0] < tol < _TOL_RANGE[1]:
            raise SpecError(f"simulation.{name}: an integrator tolerance within (0, 1) is expected, got {tol:g}")
    if any(not f > 0 for f in factors):
        raise SpecError("simulation.J_e_over_J: factors must be positive")
    joint = step.get("joint", 1)
    try:
        j = problem.arm.link.joint_index(joint)
    except UnknownFrameError as e:
        raise SpecError(f"simulation.step.joint: {e}") from None
    n_samples = sim.get("n_samples", 301)
    lo, hi = SAMPLES_RANGE
    if isinstance(n_samples, bool) or not isinstance(n_samples, int) or not lo <= n_samples <= hi:
        raise SpecError(f"simulation.n_samples: a whole number within {range_text(lo, hi)} is expected, got "
                        f"{n_samples!r}")
    return {"t_final": t_final, "joint": j, "value": value, "t_on": t_on, "rtol": rtol, "atol": atol,
            "factors": factors, "n_samples": n_samples}


def _trace(t, y, n_max: int = 201) -> dict:
    idx = np.unique(np.linspace(0, len(t) - 1, min(n_max, len(t))).astype(int))
    return {"t": np.asarray(t)[idx], "y": np.asarray(y)[idx]}


def run_simulation(problem: Problem) -> dict:
    """The spec's time response: a torque step on one joint, the design (and the ``J_e_over_J``
    variants) against the target.

    One DoF with a constant mass: the exact step response of the linear closed loop (28)–(29)
    with (44) (python-control, matrix exponential) against the target (4).  A robot: the
    nonlinear simulation of (1)–(2) under (39) + (44) (`impedance_synth.sim.flexible`) against
    the target (45) with ``K_θ = K_d`` and ``D_θ = D_d``.

    Both are deterministic functions of the spec (fixed grids, fixed integrator tolerances), so
    `verify` re-runs them; the wall-clock time of each run goes to the result's ``timing``.
    """
    return simulate_spec(problem)[0]


def simulate_spec(problem: Problem) -> tuple[dict, list[float]]:
    """`run_simulation` and the wall-clock time of each nonlinear run, s (empty for one DoF)."""
    import control

    opt = _sim_options(problem)
    spec = problem.spec
    designs = [("design", problem.design)]
    for f in opt["factors"]:
        d = gains_from_shaped(problem.M, problem.arm.J, problem.arm.K, problem.arm.D, f * problem.arm.J,
                              problem.design.K_e, check=True, joints=problem.joints)
        designs.append((f"J_e = {f:g} J", d))
    runs, target = [], None
    j, value, T = opt["joint"], opt["value"], opt["t_final"]
    if isinstance(spec.robot.link, PointMassLink):
        t = np.linspace(0.0, T, opt["n_samples"])
        for label, d in designs:
            m = problem.model(d)
            sys = control.ss(m.A, m.B, np.hstack([np.eye(1), np.zeros((1, 3))]), 0)
            y = value * control.step_response(sys, T=t).outputs.ravel()
            runs.append({"label": label, "J_e": d.J_e, "q_final": float(y[-1]), "q_peak": float(np.max(np.abs(y))),
                         "trace": _trace(t, y)})
        Y_d, _ = target_tf(problem)
        if Y_d is not None:
            pos = control.tf([1.0], [1.0, 0.0]) * Y_d
            y = value * control.step_response(pos, T=t).outputs.ravel()
            target = {"label": "target (4)", "q_final": float(y[-1]), "q_peak": float(np.max(np.abs(y))),
                      "trace": _trace(t, y)}
            for r in runs:
                e = np.interp(t, r["trace"]["t"], r["trace"]["y"]) - y
                r["rms_error"] = float(np.sqrt(np.mean(e ** 2)))
        return {"kind": "linear step response", "joint": j + 1, "value": value, "t_final": T, "runs": runs,
                "target": target}, []
    from impedance_synth.sim.flexible import FlexibleController, StepTorque, simulate_flexible, simulate_target

    if spec.outer_loop is None:
        raise SpecError("simulation: needs outer_loop (44) to hold the arm against gravity")
    tau_e = StepTorque(problem.arm.n, j, value, opt["t_on"])
    tg = None
    if spec.target is not None:
        n = problem.arm.n
        tg = simulate_target(problem.arm.link, matrix_of_spec("target.K_d", spec.target.K_d, n),
                             matrix_of_spec("target.D_d", spec.target.D_d, n), problem.pose, T, tau_e=tau_e,
                             n_samples=opt["n_samples"])
        target = {"label": "target (45)", "q_final": float(tg.q[-1, j]), "q_peak": float(np.max(tg.q[:, j])),
                  "trace": _trace(tg.t, tg.q[:, j])}
    run_times = []
    for label, d in designs:
        ctrl = FlexibleController(problem.arm, d.J_e, d.K_e, K_phi=problem.K_phi, D_phi=problem.D_phi,
                                  q_d=problem.pose, gravity_compensation=spec.outer_loop.gravity_compensation)
        r = simulate_flexible(problem.arm, ctrl, T, tau_e=tau_e, n_samples=opt["n_samples"], rtol=opt["rtol"],
                     atol=opt["atol"], label=label)
        run = {"label": label, "J_e": d.J_e, "q_final": float(r.q[-1, j]), "q_peak": float(np.max(r.q[:, j])),
               "tau_range": [float(r.tau[:, j].min()), float(r.tau[:, j].max())],
               "trace": _trace(r.t, r.q[:, j])}
        run_times.append(r.wall_time_s)
        if tg is not None:
            e = r.q[:, j] - tg.q[:, j]
            run["rms_error"] = float(np.sqrt(np.mean(e ** 2)))
            run["max_error"] = float(np.max(np.abs(e)))
        runs.append(run)
    return {"kind": "nonlinear simulation (39)+(44)", "joint": j + 1, "value": value, "t_final": T, "runs": runs,
            "target": target}, run_times
