"""Spec → design → analysis → `FlexibleResult`: the one pipeline that `solve` and `verify` run."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from impedance_synth.analysis.admittance import admittance_error, passivity_margin
from impedance_synth.analysis.positive_real import positive_real
from impedance_synth.core.claims import Claim, Report, Value
from impedance_synth.design.flexible import FlexibleDesign
from impedance_synth.methods.flexible.model import (MARGIN_ATOL, Problem, build, design_of, round_trip_claim,
                                                    sorted_roots, state_matrix_claim, target_tf)
from impedance_synth.methods.flexible.result import FlexiblePose, FlexibleResult
from impedance_synth.methods.flexible.schema import AnalysisSpec, FlexibleSpec, parse_spec
from impedance_synth.methods.flexible.simulation import simulate_spec
from impedance_synth.methods.schema import RobotSpec

__all__ = ["solve_problem"]


def _design_summary(problem: Problem, design: FlexibleDesign, Y_d, omega, analysis: AnalysisSpec) -> dict:
    model = problem.model(design)
    pr = positive_real(model, kyp=analysis.kyp, solver=analysis.solver, n_omega=analysis.n_omega)
    out = {
        "K_F": design.K_F, "K_G": design.K_G, "K_H": design.K_H,
        "J_e": design.J_e, "K_e": design.K_e, "D_e": design.D_e,
        "admissible": design.admissible,
        "passive": pr.passive, "passivity_margin": passivity_margin(design),
        "frequency_passive": pr.frequency.passive, "kyp_passive": None if pr.kyp is None else pr.kyp.passive,
        "agree": pr.agree,
    }
    if Y_d is not None and pr.frequency.rhp_poles == 0:
        out["target_error"] = admittance_error(model, Y_d, omega)
    elif Y_d is not None:
        out["target_error"] = None
    return out, pr, model


def _poles_zeros(model) -> dict:
    import control

    sys = control.ss(model.A, model.B, model.C, np.zeros((model.B.shape[1], model.B.shape[1])))
    try:
        red = control.minreal(sys, verbose=False)
    except Exception:  # noqa: BLE001 - slycot failures: report the full realization
        red = sys
    poles = np.linalg.eigvals(red.A) if red.nstates else np.zeros(0)
    zeros = control.zeros(red) if red.ninputs == 1 else np.zeros(0)
    return {"poles": sorted_roots(poles), "zeros": sorted_roots(zeros)}


def _uses_spec_dir(spec: FlexibleSpec) -> bool:
    """Does building the spec read a file relative to its folder (a relative URDF path)?"""
    link = spec.robot.link
    return isinstance(link, RobotSpec) and link.name == "urdf" and not Path(link.urdf).is_absolute()


def solve_problem(spec: FlexibleSpec | dict, base_dir: Path | None, *, simulate: bool | None,
           solver: str | None) -> tuple[FlexibleResult, Problem]:
    """`solve`, also returning the `Problem` it built (which `verify` reuses for its own checks)."""
    t0 = time.perf_counter()
    if isinstance(spec, dict):
        spec = parse_spec(spec)
    if solver is not None:
        spec = spec.model_copy(update={"analysis": spec.analysis.model_copy(update={"solver": solver})})
    problem = build(spec, base_dir)
    analysis = spec.analysis
    Y_d, omega = target_tf(problem)
    main, pr, model = _design_summary(problem, problem.design, Y_d, omega, analysis)
    t_analysis = time.perf_counter()
    margin = main["passivity_margin"]
    claims = [c for c in problem.design.conditions]
    claims.append(round_trip_claim(problem.design, problem.joints))
    claims.append(state_matrix_claim(problem.design, K_link=problem.K_link))
    claims += pr.claims
    claims.append(Claim("passive ⇔ margin > 0", bool(pr.passive == (margin > 0)),
                        "passive {passive}, margin {margin:.4g}",
                        values={"passive": bool(pr.passive), "margin": Value(float(margin), atol=MARGIN_ATOL)},
                        required=False))
    cases = []
    for i, c in enumerate(spec.cases):
        d = design_of(f"cases[{i + 1}]", c, problem.M, problem.arm.J, problem.arm.K, problem.arm.D, problem.joints)
        summary, _, m = _design_summary(problem, d, Y_d, omega, analysis)
        summary.update(_poles_zeros(m))
        cases.append(summary)
    admittance = {"n_states": pr.n_states, **_poles_zeros(model), "passivity": pr.to_dict()}
    target = None
    if Y_d is not None:
        target = {"error": main.get("target_error"), "omega_range": [float(omega[0]), float(omega[-1])]}
        if problem.arm.n == 1:
            target.update(_poles_zeros(Y_d if hasattr(Y_d, "A") else _ss(Y_d)))
    time_response, run_times = None, []
    if spec.simulation and (simulate or (simulate is None and spec.simulation.get("run", True))):
        if pr.frequency.rhp_poles:
            time_response = {"skipped": f"the closed loop is unstable ({pr.frequency.rhp_poles} pole(s) in Re s > 0)"}
        else:
            time_response, run_times = simulate_spec(problem)
    t1 = time.perf_counter()
    timing = {"total_s": t1 - t0, "analysis_s": t_analysis - t0}
    if run_times:
        timing["simulation_runs_s"] = run_times
    result = FlexibleResult(
        name=spec.name, design=problem.design, passive=pr.passive, passivity_margin=margin,
        verification=Report(claims),
        admittance=admittance, cases=cases, target=target, robot=problem.arm.describe(),
        poses=[FlexiblePose(q=problem.pose.tolist())], notes=problem.notes, spec=spec.model_dump(mode="json"),
        spec_dir=str(base_dir) if base_dir is not None and _uses_spec_dir(spec) else None,
        time_response=time_response, timing=timing,
    )
    return result, problem


def _ss(tf):
    import control

    return control.ss(tf)
