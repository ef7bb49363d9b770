"""Benchmark: end-to-end ``solve`` on the 7-DoF hybrid problem (Larby & Forni, §V-B).

Three measurements, printed as markdown tables and written to
``benchmarks/results/bench_solve.json``:

1. **Scale and overhead.**  ``impedance_synth.methods.hinf.method`` (spec parsing, robot build,
   linearisation, problem build, cvxpy compilation, solve, independent verification) on the
   iiwa 14 hybrid problem ``larby_iiwa14_gamma10.yaml`` with its pose list replaced by 1, 10,
   100 and 500 poses, for a fixed γ and for γ minimised under gain limits, with every solver
   asked for.  Per case: total wall time, time inside the solver, and their ratio (our
   overhead), with the rest split into setup (problem build and cvxpy compilation),
   verification and other (spec, robot, linearisation, post-processing).  Then, for the
   default solver, minimised γ and 100 poses, every stage of ``solve`` timed on its own
   (spec parsing, linearisation, cvxpy compilation, solver, and the parts of verification:
   LMI re-check, H∞ norms, passivity on a frequency grid and by a KYP certificate per pose).
   "SDPs" counts the semidefinite programmes solved: ``synthesize`` solves again with a
   margin relative to ‖M̄‖ when the returned certificate is too close to round-off, and the
   solver time sums them.
2. **Minimised γ directly vs a bisection on γ** (feasibility SDPs at fixed γ under the same
   gain limits) to the same relative tolerance, by ``synthesize`` on the same plants.
3. **Constraint generation over poses vs one SDP on every pose vs a plain cvxpy + CVXOPT LMI 2**
   (the baseline of issue 11: one ``cp.bmat`` per pose, γ minimised under the same limits), on the
   same poses q* + U(±0.15 rad) (``--ws-sizes``, default 50 and 500; ``--ws-spread``), by
   ``synthesize`` in-process: wall time, γ*, rounds, working-set size and the ratios against the
   baseline.  ``--only-working-set`` runs this measurement alone.
4. **``impedance-synth demo``** as a subprocess (what ``make demo`` runs), wall time including
   the interpreter start and the imports.
5. **Solvers on the scaled problem** (``SOLVER_CASES``; ``--solver-cases``): ``synthesize`` with
   constraint generation and ``scaled=True`` at fixed γ = 10 (no limits) and min γ (the limits
   above), on the poses of 3., each answer re-checked by ``analysis.certificates.verify_design``
   (LMI at margin 0, true H∞ norm and passivity at every pose) and against the gain limits; a
   min-γ answer is *correct* when it passes and its γ* is within ``GAMMA_MATCH_RTOL`` (1e-4) of
   the baseline's.  Ratios are against the baseline of 3., measured in the same run.
6. **Profile of one min-γ solve** (default solver, ``--profile-poses``, default 50): cProfile's
   cumulative seconds of its parts (presolve, conic data, solver, batched checks, design).

``--only-solvers`` runs 3., 5. and 6. alone.

Poses.  Pose 1 is the paper's q*; the others are q* + U(−0.3, 0.3) rad on every joint from a
seeded generator, and a draw whose J_c(q) has a 2-norm condition number above 1e3 is rejected
(``--spread``, ``--max-cond``, ``--seed``).  The pose sets are nested: the 10-pose set starts
with the 1-pose set, and so on.

Time budget.  Sizes run in increasing order per (solver, objective).  Before a size runs, its
time is predicted from the sizes already run: the last one's wall time scaled by
``(n / n_last)^p``, with p the growth exponent measured between the last two sizes (at least 1;
p = 1 after a single size).  If the prediction exceeds ``--budget`` seconds (default 240) the
case is skipped and reported as "skipped (> N s)", and so are the larger sizes of the series.
A case that fails (infeasible, solver error) is reported with its status and stops the larger
sizes of that series.

Timings are single runs after one untimed warm-up solve per solver (which takes the one-off
costs of first calls out of the numbers); on a shared machine compare ratios within one run.
``solver_s`` is what the solver reports through cvxpy (Clarabel: its own solve time; CVXOPT
reports none, so it is the wall time of ``Problem.solve`` minus cvxpy's compilation time).

Run ``python benchmarks/bench_solve.py --help`` for the options; ``make bench`` runs it with
the defaults through ``benchmarks/run_all.py``.
"""

from __future__ import annotations

import argparse
import copy
import importlib.metadata
import importlib.resources
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import yaml

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "results" / "bench_solve.json"

PROBLEM = "larby_iiwa14_gamma10.yaml"
SIZES = (1, 10, 100, 500)
#: Fixed γ of the feasibility cases (the problem's own γ).
GAMMA_FIXED = 10.0
#: Gain limits of the γ-minimisation and of the bisection's feasibility SDPs, per coordinate:
#: N/m and N·s/m for the end-effector position and the elbow height, N·m/rad and N·m·s/rad for
#: joints 5–7.  With LMI 2's linear limit condition and k_max = 2000, b_max = 1000 is reported
#: infeasible for this robot even at q* alone (both solvers), b_max = 4000 is feasible at the
#: 10 sampled poses but not at 100, and b_max = 20000 is feasible up to 500.
K_MAX = 2000.0
B_MAX = 20000.0
SPREAD = 0.3
MAX_COND = 1e3
SEED = 2
BUDGET_S = 240.0
BISECT_RTOL = 1e-4
BISECT_POSES = 10
STAGES_POSES = 100
DEMO_RUNS = 3

#: Targets of issue 2 ("Performance targets").
OVERHEAD_TARGET = 1.5  # total / solver at 100 poses, γ minimised
BISECT_TARGET = 3.0  # bisection time / one γ-minimisation
DEMO_TARGET_S = 5.0


# --------------------------------------------------------------------------------------------
# Problem and poses
# --------------------------------------------------------------------------------------------


def base_spec() -> dict:
    """The iiwa 14 hybrid problem as a plain dict (from the installed package)."""
    ref = importlib.resources.files("impedance_synth") / "problems" / PROBLEM
    return yaml.safe_load(ref.read_text())


def sample_poses(doc: dict, count: int, *, spread: float, max_cond: float, seed: int) -> tuple[list, dict]:
    """q* and ``count − 1`` draws q* + U(−spread, spread) with cond(J_c) ≤ max_cond.

    Returns the poses (lists of floats) and sampling statistics.
    """
    from impedance_synth.methods.build import build_problem
    from impedance_synth.methods.schema import parse_spec

    problem = build_problem(parse_spec(doc))
    q_star = np.asarray(problem.plants[0].q, dtype=float)
    h_c = problem.h_c
    rng = np.random.default_rng(seed)
    poses, conds, rejected = [q_star], [float(np.linalg.cond(h_c.jacobian(q_star)))], 0
    while len(poses) < count:
        q = q_star + rng.uniform(-spread, spread, q_star.size)
        c = float(np.linalg.cond(h_c.jacobian(q)))
        if not np.isfinite(c) or c > max_cond:
            rejected += 1
            continue
        poses.append(q)
        conds.append(c)
    stats = {"spread_rad": spread, "max_cond": max_cond, "seed": seed, "rejected": rejected,
             "cond_median": float(np.median(conds)), "cond_max": float(np.max(conds))}
    return [q.tolist() for q in poses], stats


def case_spec(doc: dict, poses: list, objective: str) -> dict:
    """The problem with ``poses`` and either the fixed γ or γ minimised under the limits."""
    d = copy.deepcopy(doc)
    d["name"] = f"bench_iiwa14_{objective}_{len(poses)}"
    d["poses"] = poses
    d.pop("pose_labels", None)
    syn = d.setdefault("synthesis", {})
    if objective == "min":
        d["gamma"] = "minimize"
        syn["gain_limits"] = {"k_max": K_MAX, "b_max": B_MAX}
    else:
        d["gamma"] = GAMMA_FIXED
        syn.pop("gain_limits", None)
    return d


# --------------------------------------------------------------------------------------------
# 1. Scale and overhead
# --------------------------------------------------------------------------------------------


def run_case(doc: dict, solver: str) -> dict:
    """One ``solve``; times in seconds."""
    from impedance_synth.methods.hinf import solve

    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = solve(doc, solver=solver)
    except Exception as e:  # noqa: BLE001 - a failed case is data
        return {"status": f"failed: {type(e).__name__}", "error": str(e)[:300],
                "wall_s": time.perf_counter() - t0}
    wall = time.perf_counter() - t0
    t = r.timing
    other = t["total_s"] - t["solver_s"] - t["setup_s"] - t["verify_s"]
    failed = [c["name"] for c in (r.verification or {}).get("claims", []) if c["required"] and not c["holds"]]
    return {
        "status": r.status, "passed": bool(r.passed), "failed_claims": failed,
        "gamma": r.gamma, "worst_hinf_norm": r.worst_hinf_norm,
        "active_limits": len(r.active_limits), "n_solves": int(t.get("n_solves", 1)), "wall_s": wall,
        "total_s": t["total_s"], "solver_s": t["solver_s"],
        "setup_s": t["setup_s"], "verify_s": t["verify_s"], "other_s": other,
        "ratio": t["total_s"] / t["solver_s"] if t["solver_s"] > 0 else math.inf,
    }


def bench_scale(doc, poses, solvers, sizes, budget, log) -> list[dict]:
    rows = []
    for solver in solvers:
        log(f"warm-up solve ({solver}, 1 pose)")
        run_case(case_spec(doc, poses[:1], "fixed"), solver)
        for objective in ("fixed", "min"):
            done: list[tuple[int, float]] = []  # (size, wall) of the cases that ran
            stop = None
            for n in sizes:
                row = {"solver": solver, "objective": objective, "n_poses": n}
                predicted = predict(done, n)
                if stop is not None:
                    row.update(status=stop)
                elif predicted > budget:
                    row.update(status=f"skipped (> {budget:g} s)", predicted_s=predicted)
                    stop = row["status"]
                else:
                    log(f"{solver}, {objective}, {n} poses ...")
                    row.update(run_case(case_spec(doc, poses[:n], objective), solver))
                    log(f"  {row['status']}, {row['wall_s']:.2f} s")
                    if row["status"].startswith("failed"):
                        stop = f"not run (after {row['status']})"
                    done.append((n, row["wall_s"]))
                rows.append(row)
    return rows


def predict(done: list[tuple[int, float]], n: int) -> float:
    """Predicted wall time at ``n`` poses from the (size, wall) pairs already measured."""
    if not done:
        return 0.0
    n1, w1 = done[-1]
    p = 1.0
    if len(done) >= 2:
        n0, w0 = done[-2]
        if w0 > 0 and w1 > 0 and n1 > n0:
            p = max(1.0, math.log(w1 / w0) / math.log(n1 / n0))
    return w1 * (n / n1) ** p


def _f(x, fmt=".2f") -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def table_scale(rows) -> str:
    head = ("| solver | γ | poses | status | verified | γ bound | worst ‖·‖∞ | SDPs | total s | solver s "
            "| setup s | verify s | other s | total/solver |")
    lines = [head, "|" + "---|" * 14]
    claims: dict[str, str] = {}
    for r in rows:
        g = f"{GAMMA_FIXED:g}" if r["objective"] == "fixed" else "min"
        if "total_s" not in r:
            lines.append(f"| {r['solver']} | {g} | {r['n_poses']} | {r['status']} |" + " |" * 10)
            continue
        tags = [claims.setdefault(c, chr(ord("a") + len(claims))) for c in r["failed_claims"]]
        verified = "yes" if r["passed"] else f"no ({', '.join(tags)})"
        lines.append(
            f"| {r['solver']} | {g} | {r['n_poses']} | {r['status']} | {verified} | {_f(r['gamma'], '.5g')} "
            f"| {_f(r['worst_hinf_norm'], '.4g')} | {r['n_solves']} | {_f(r['total_s'])} | {_f(r['solver_s'])} "
            f"| {_f(r['setup_s'])} "
            f"| {_f(r['verify_s'])} | {_f(r['other_s'])} | {_f(r['ratio'])} |"
        )
    if claims:
        lines.append("")
        lines.append("Claims of the independent verification that did not hold: "
                     + "; ".join(f"({t}) {c}" for c, t in claims.items()) + ".")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# 1b. Where the time of one solve goes
# --------------------------------------------------------------------------------------------


def bench_stages(doc, poses, n_poses, solver, log) -> dict:
    """The stages of ``solve`` timed one by one on the γ-minimisation with ``n_poses`` poses.

    The same calls as ``spec.run.solve`` and ``analysis.certificates.verify_design`` make, timed
    separately; the passivity check is run once without and once with its KYP certificate, and
    the KYP time is the difference.
    """
    from impedance_synth.analysis.certificates import check_lmi_certificate, is_positive_real
    from impedance_synth.analysis.hinf_norm import hinf_norm
    from impedance_synth.design.hinf import GainLimits, synthesize
    from impedance_synth.methods.build import build_problem
    from impedance_synth.methods.schema import parse_spec

    log(f"stages of one solve ({solver}, min γ, {n_poses} poses) ...")
    out: dict = {"solver": solver, "n_poses": n_poses}
    t = time.perf_counter()
    spec = parse_spec(case_spec(doc, poses[:n_poses], "min"))
    out["spec parsing"] = time.perf_counter() - t
    t = time.perf_counter()
    plants = build_problem(spec).plants
    out["robot build, task maps, linearisation"] = time.perf_counter() - t
    t = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            d = synthesize(plants, "minimize", limits=GainLimits(k_max=K_MAX, b_max=B_MAX), solver=solver)
    except Exception as e:  # noqa: BLE001
        out["status"] = f"failed: {type(e).__name__}"
        return out
    wall = time.perf_counter() - t
    out["problem build + cvxpy compilation"] = d.setup_time
    out["inside the solver"] = d.solve_time
    out["synthesis post-processing (K, numpy LMI re-check)"] = wall - d.setup_time - d.solve_time
    t = time.perf_counter()
    check_lmi_certificate(plants, d.gamma, d.Q, d.L, d.structure, margin=0.0)
    out["verify: LMI certificate re-check"] = time.perf_counter() - t
    t = time.perf_counter()
    for P in plants:
        hinf_norm(P, d.K)
    out["verify: H∞ norms (slycot)"] = time.perf_counter() - t
    t = time.perf_counter()
    for P in plants:
        is_positive_real(P, d.K, kyp=False)
    t_freq = time.perf_counter() - t
    out["verify: passivity, frequency grid"] = t_freq
    t = time.perf_counter()
    for P in plants:
        is_positive_real(P, d.K, kyp=True)
    out["verify: passivity, KYP certificate"] = time.perf_counter() - t - t_freq
    out["status"] = d.status
    out["n_solves"] = d.n_solves
    return out


STAGE_KEYS = (
    "spec parsing", "robot build, task maps, linearisation", "problem build + cvxpy compilation", "inside the solver",
    "synthesis post-processing (K, numpy LMI re-check)", "verify: LMI certificate re-check",
    "verify: H∞ norms (slycot)", "verify: passivity, frequency grid", "verify: passivity, KYP certificate",
)


def table_stages(st: dict) -> str:
    if not str(st.get("status", "")).startswith("optimal"):
        return f"stages not measured ({st.get('status')})"
    total = sum(st[k] for k in STAGE_KEYS)
    lines = ["| stage | s | share | per pose, ms |", "|---|---|---|---|"]
    for k in STAGE_KEYS:
        lines.append(f"| {k} | {st[k]:.3f} | {100 * st[k] / total:.0f} % | {1e3 * st[k] / st['n_poses']:.1f} |")
    lines.append(f"| **sum** | {total:.3f} | | |")
    lines.append(f"| sum / inside the solver | {total / st['inside the solver']:.2f} | | |")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# 2. One γ-minimisation vs a bisection on γ
# --------------------------------------------------------------------------------------------


def _timed_synth(plants, gamma, limits, solver):
    from impedance_synth.design.hinf import synthesize
    from impedance_synth.core.errors import InfeasibleError, SolverFailedError

    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            d = synthesize(plants, gamma, limits=limits, solver=solver)
    except (InfeasibleError, SolverFailedError) as e:
        # Neither gives a certificate at this γ: the bisection counts it as infeasible.
        return None, time.perf_counter() - t0, float("nan"), type(e).__name__
    return d, time.perf_counter() - t0, d.solve_time, d.status


def bisect_gamma(plants, limits, solver: str, rtol: float) -> dict:
    """Bisection on γ with feasibility SDPs at fixed γ (see :func:`bench_bisection`)."""
    from impedance_synth.analysis.certificates import check_lmi_certificate

    tally = {"solves": 0, "sdps": 0, "wall_s": 0.0, "solver_s": 0.0, "failures": 0}

    def feasible(g: float) -> bool:
        d, wall, solver_s, status = _timed_synth(plants, g, limits, solver)
        tally["solves"] += 1
        tally["sdps"] += 1 if d is None else d.n_solves
        tally["wall_s"] += wall
        # No solver time is reported for a failed solve: count its wall time.
        tally["solver_s"] += wall if math.isnan(solver_s) else solver_s
        tally["failures"] += status == "SolverFailedError"
        return d is not None and check_lmi_certificate(plants, d.gamma, d.Q, d.L, d.structure).passed

    hi = GAMMA_FIXED
    if not feasible(hi):
        return {**tally, "status": f"γ = {hi:g} not feasible"}
    lo = hi / 10.0
    while feasible(lo):
        hi, lo = lo, lo / 10.0
    bracket = tally["solves"]
    while hi / lo - 1.0 > rtol:
        mid = math.sqrt(hi * lo)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return {**tally, "status": "ok", "gamma": hi, "bracket_solves": bracket}


def bench_bisection(doc, poses, solvers, n_poses, rtol, log) -> list[dict]:
    """Solve count and time of a bisection on γ against one direct γ-minimisation.

    The bisection starts from the fixed γ of the problem (feasible), brackets the optimum by
    factors of 10 downwards, then halves the bracket geometrically until
    ``γ_hi / γ_lo − 1 ≤ rtol``.  A γ counts as feasible only when the solver returns a design
    that passes the independent LMI re-check that ``solve`` runs
    (``analysis.certificates.check_lmi_certificate``, margin 0); a solver error counts as
    infeasible.
    """
    from impedance_synth.design.hinf import GainLimits
    from impedance_synth.methods.build import build_problem
    from impedance_synth.methods.schema import parse_spec

    plants = build_problem(parse_spec(case_spec(doc, poses[:n_poses], "min"))).plants
    limits = GainLimits(k_max=K_MAX, b_max=B_MAX)
    rows = []
    for solver in solvers:
        log(f"bisection vs min γ ({solver}, {n_poses} poses) ...")
        d, wall_min, solver_min, status_min = _timed_synth(plants, "minimize", limits, solver)
        if d is None:
            rows.append({"solver": solver, "n_poses": n_poses, "status": f"min γ failed: {status_min}"})
            continue
        b = bisect_gamma(plants, limits, solver, rtol)
        if b["status"] != "ok":
            rows.append({"solver": solver, "n_poses": n_poses, "status": b["status"]})
            continue
        rows.append({
            "solver": solver, "n_poses": n_poses, "status": "ok", "rtol": rtol,
            "gamma_min": d.gamma, "min_sdps": d.n_solves, "min_wall_s": wall_min, "min_solver_s": solver_min,
            "gamma_bisection": b["gamma"], "gamma_rel_diff": b["gamma"] / d.gamma - 1.0,
            "bisection_solves": b["solves"], "bisection_sdps": b["sdps"], "bracket_solves": b["bracket_solves"],
            "solver_failures": b["failures"],
            "bisection_wall_s": b["wall_s"], "bisection_solver_s": b["solver_s"],
            "ratio_wall": b["wall_s"] / wall_min,
            "ratio_solver": b["solver_s"] / solver_min if solver_min > 0 else math.inf,
        })
        log(f"  {b['solves']} solves, {b['wall_s']:.2f} s vs {wall_min:.2f} s")
    return rows


def table_bisection(rows) -> str:
    head = ("| solver | poses | min γ | SDPs | s | bisection γ_hi | γ values tried (bracket) | SDPs | s "
            "| ratio wall | ratio solver |")
    lines = [head, "|" + "---|" * 11]
    for r in rows:
        if r["status"] != "ok":
            lines.append(f"| {r['solver']} | {r['n_poses']} | {r['status']} |" + " |" * 8)
            continue
        fails = f", {r['solver_failures']} solver errors" if r["solver_failures"] else ""
        lines.append(
            f"| {r['solver']} | {r['n_poses']} | {r['gamma_min']:.6g} | {r['min_sdps']} | {r['min_wall_s']:.2f} | "
            f"{r['gamma_bisection']:.6g} ({r['gamma_rel_diff']:+.1e}) | {r['bisection_solves']} "
            f"({r['bracket_solves']}{fails}) | {r['bisection_sdps']} | {r['bisection_wall_s']:.2f} | "
            f"{r['ratio_wall']:.1f}× | {r['ratio_solver']:.1f}× |"
        )
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# 3. The demo as a user runs it
# --------------------------------------------------------------------------------------------


def demo_command() -> list[str]:
    exe = Path(sys.executable).parent / "impedance-synth"
    if exe.exists():
        return [str(exe), "demo"]
    found = shutil.which("impedance-synth")
    if found:
        return [found, "demo"]
    return [sys.executable, "-c", "from impedance_synth.cli.app import main; main()", "demo"]


def bench_demo(runs: int, log) -> dict:
    cmd = demo_command()
    env = {**os.environ, "MPLBACKEND": "Agg"}
    walls, codes = [], []
    for i in range(runs):
        log(f"demo run {i + 1}/{runs} ...")
        t0 = time.perf_counter()
        p = subprocess.run(cmd, check=False, capture_output=True, text=True, env=env, cwd=HERE.parent)
        walls.append(time.perf_counter() - t0)
        codes.append(p.returncode)
    return {"command": " ".join(Path(c).name if j == 0 else c for j, c in enumerate(cmd)),
            "runs_s": walls, "median_s": statistics.median(walls), "returncodes": codes}


# --------------------------------------------------------------------------------------------
# 3. Constraint generation over poses vs every pose vs a plain cvxpy + CVXOPT baseline
# --------------------------------------------------------------------------------------------

WS_SIZES = (50, 500)
WS_SPREAD = 0.15


def baseline_lmi2(plants, k_max: float, b_max: float, margin: float = 1e-6) -> float:
    """min γ of LMI 2 under k ≤ k_max, b ≤ b_max as a plain cvxpy model solved by CVXOPT; returns γ*."""
    import cvxpy as cp

    n = plants[0].n
    q11, q12, q22, l1, l2 = (cp.Variable(n) for _ in range(5))
    g = cp.Variable(nonneg=True)
    Q = cp.bmat([[cp.diag(q11), cp.diag(q12)], [cp.diag(q12), cp.diag(q22)]])
    L = cp.hstack([cp.diag(l1), cp.diag(l2)])
    cons = [Q >> margin * np.eye(2 * n), q12 <= -margin, l1 >= margin, l2 >= margin,
            k_max * q11 + b_max * q12 - l1 >= 0, k_max * q12 + b_max * q22 - l2 >= 0]
    for P in plants:
        m, p = P.n_inputs, P.n_outputs
        S = P.A @ Q - P.B1 @ L
        M = cp.bmat([[S + S.T, P.B2, Q @ P.C.T], [P.B2.T, -g * np.eye(m), np.zeros((m, p))],
                     [P.C @ Q, np.zeros((p, m)), -g * np.eye(p)]])
        cons.append(M << -margin * np.eye(M.shape[0]))
    prob = cp.Problem(cp.Minimize(g), cons)
    prob.solve(solver="CVXOPT")
    return float(g.value)


def bench_working_set(doc, sizes, spread, max_cond, seed, log) -> list[dict]:
    """Working set, every pose, and the baseline on the same plants; wall seconds of ``synthesize``."""
    from impedance_synth.design.hinf import GainLimits, synthesize
    from impedance_synth.methods.build import build_problem
    from impedance_synth.methods.schema import parse_spec

    limits = GainLimits(k_max=K_MAX, b_max=B_MAX)
    poses, _ = sample_poses(doc, max(sizes), spread=spread, max_cond=max_cond, seed=seed)
    rows = []
    for n in sizes:
        plants = build_problem(parse_spec(case_spec(doc, poses[:n], "min"))).plants
        row: dict = {"n_poses": n}
        for key, ws in (("working_set", True), ("all_poses", False)):
            log(f"{key}, min γ, {n} poses ...")
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                d = synthesize(plants, "minimize", limits=limits, working_set=ws)
            row[key] = {"wall_s": time.perf_counter() - t0, "gamma": d.gamma, "rounds": d.rounds,
                        "working_set": len(d.working_set), "n_solves": d.n_solves, "solver_s": d.solve_time,
                        "setup_s": d.setup_time, "binding": [i + 1 for i in d.binding_poses],
                        "certified": bool(d.certified)}
        log(f"baseline (plain cvxpy + CVXOPT), {n} poses ...")
        t0 = time.perf_counter()
        g = baseline_lmi2(plants, K_MAX, B_MAX)
        row["baseline"] = {"wall_s": time.perf_counter() - t0, "gamma": g}
        base = row["baseline"]["wall_s"]
        row["speedup_working_set"] = base / row["working_set"]["wall_s"]
        row["speedup_all_poses"] = base / row["all_poses"]["wall_s"]
        row["gamma_rel_diff"] = row["working_set"]["gamma"] / row["all_poses"]["gamma"] - 1.0
        rows.append(row)
    return rows


def table_working_set(rows) -> str:
    lines = ["| poses | working set s | all poses s | baseline s | baseline / working set | baseline / all poses "
             "| γ* working set | γ* all poses (rel. diff) | γ* baseline | rounds | working-set size | SDPs | binding |",
             "|" + "---|" * 13]
    for r in rows:
        w, a, b = r["working_set"], r["all_poses"], r["baseline"]
        lines.append(
            f"| {r['n_poses']} | {w['wall_s']:.2f} | {a['wall_s']:.2f} | {b['wall_s']:.2f} "
            f"| {r['speedup_working_set']:.1f}× | {r['speedup_all_poses']:.2f}× | {w['gamma']:.7g} "
            f"| {a['gamma']:.7g} ({r['gamma_rel_diff']:+.1e}) | {b['gamma']:.7g} | {w['rounds']} | {w['working_set']} "
            f"| {w['n_solves']} | {', '.join(map(str, w['binding']))} |")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# 4. Solvers on the scaled problem, and where the time of one solve goes
# --------------------------------------------------------------------------------------------

#: (label, solver, solver_options) of the solver comparison.  CVXOPT's default KKT solver is its
#: Cholesky one ("chol"); "CVXOPT ldl" (its LDLᵀ one) is 16× slower at fixed γ, 50 poses (measured),
#: and SCS is given an iteration cap, since without one it runs for minutes on min γ.
SOLVER_CASES = (
    ("CVXOPT", "CVXOPT", {}),
    ("CVXOPT ldl", "CVXOPT", {"kktsolver": "ldl"}),
    ("SDPA", "SDPA", {}),
    ("CLARABEL", "CLARABEL", {}),
    ("SCS", "SCS", {"max_iters": 5000}),
)
#: The cases run by default.
DEFAULT_SOLVER_CASES = ("CVXOPT", "SDPA", "CLARABEL", "SCS")
#: γ* of a solver must match the baseline's to this (relative) to count as correct.
GAMMA_MATCH_RTOL = 1e-4
#: A gain may exceed its limit by this much (relative) and still count as within it.
LIMIT_RTOL = 1e-6


def bench_cli(doc, sizes, spread, max_cond, seed, baselines: dict, log) -> list[dict]:
    """``impedance-synth solve`` of the working-set problem as a subprocess (interpreter start,
    imports, spec, linearisation, design, independent verification, the file) against the
    in-process baseline of the same run (issue 11's target: CLI wall time, imports included)."""
    import tempfile

    import yaml

    rows = []
    for n in sizes:
        poses, _ = sample_poses(doc, n, spread=spread, max_cond=max_cond, seed=seed)
        spec = case_spec(doc, poses, "min")
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "spec.yaml"
            path.write_text(yaml.safe_dump(spec))
            log(f"CLI solve, {n} poses")
            t0 = time.perf_counter()
            run = subprocess.run(demo_command()[:-1] + ["solve", str(path), "-o", tmp, "-q"],
                                 capture_output=True, text=True)
            wall = time.perf_counter() - t0
            out = json.loads((Path(tmp) / f"{spec['name']}.json").read_text()) if run.returncode == 0 else {}
        base_wall, base_gamma = baselines.get(n, (None, None))
        rows.append({"n_poses": n, "wall_s": wall, "returncode": run.returncode, "gamma": out.get("gamma"),
                     "method_s": (out.get("timing") or {}).get("total_s"),
                     "verify_s": (out.get("timing") or {}).get("verify_s"), "baseline_s": base_wall,
                     "baseline_gamma": base_gamma,
                     "ratio": None if base_wall is None or run.returncode else base_wall / wall})
    return rows


def table_cli(rows) -> str:
    out = ["| poses | `impedance-synth solve` wall | of which design + verify | verify | baseline (in-process) "
           "| baseline / CLI | γ* vs baseline |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        rel = (f"{r['gamma'] / r['baseline_gamma'] - 1:+.1e}" if r["gamma"] and r["baseline_gamma"] else "—")
        out.append(f"| {r['n_poses']} | {_f(r['wall_s'])} s | {_f(r['method_s'])} s | {_f(r['verify_s'])} s | "
                   f"{_f(r['baseline_s'])} s | {_f(r['ratio'])}× | {rel} |")
    return "\n".join(out)


def check_answer(plants, d, k_max, b_max) -> dict:
    """The independent check of a design: ``verify_design`` (LMI re-check at margin 0, true H∞ norm and
    passivity at every pose; frequency grid, no KYP) and the gain limits, if any."""
    from impedance_synth.analysis.certificates import verify_design

    rep = verify_design(plants, d, kyp=False)
    within = True
    if k_max is not None:
        within = bool(np.all(d.k <= k_max * (1 + LIMIT_RTOL)) and np.all(d.b <= b_max * (1 + LIMIT_RTOL)))
    return {"verified": bool(rep.passed), "within_limits": within}


def bench_solvers(doc, sizes, spread, max_cond, seed, baselines: dict, cases, log) -> list[dict]:
    """Every solver of ``cases`` by ``synthesize`` (constraint generation, scaled) at fixed γ and min γ.

    Fixed γ is the problem's γ = 10 without limits (scaled too, ``scaled=True``); min γ is under the
    limits of the working-set comparison.  ``baselines`` maps a pose count to the baseline's
    (wall s, γ*) measured in the same run; a min-γ answer is correct when it passes `check_answer`
    and its γ* is within `GAMMA_MATCH_RTOL` of the baseline's.
    """
    from impedance_synth.design.hinf import GainLimits, synthesize
    from impedance_synth.design.hinf.sdp import resolve_solver
    from impedance_synth.methods.build import build_problem
    from impedance_synth.methods.schema import parse_spec

    poses, _ = sample_poses(doc, max(sizes), spread=spread, max_cond=max_cond, seed=seed)
    rows = []
    for n in sizes:
        plants = build_problem(parse_spec(case_spec(doc, poses[:n], "min"))).plants
        for label, solver, opts in cases:
            try:
                resolve_solver(solver)
            except ValueError as e:
                rows.append({"n_poses": n, "solver": label, "objective": "—", "status": f"not installed ({e})"})
                continue
            for objective in ("fixed", "min"):
                log(f"solvers: {label}, {objective} γ, {n} poses ...")
                row = {"n_poses": n, "solver": label, "objective": objective}
                lim = None if objective == "fixed" else GainLimits(k_max=K_MAX, b_max=B_MAX)
                gamma = GAMMA_FIXED if objective == "fixed" else "minimize"
                t0 = time.perf_counter()
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        d = synthesize(plants, gamma, limits=lim, solver=solver, solver_options=dict(opts),
                                       scaled=True)
                except Exception as e:  # noqa: BLE001 - a failure is data
                    row.update(status=f"failed: {type(e).__name__}", wall_s=time.perf_counter() - t0,
                               error=str(e)[:200])
                    rows.append(row)
                    continue
                wall = time.perf_counter() - t0
                row.update(status=d.status, wall_s=wall, solver_s=d.solve_time, gamma=d.gamma, rounds=d.rounds,
                           n_solves=d.n_solves, working_set=len(d.working_set))
                row.update(check_answer(plants, d, *((None, None) if lim is None else (K_MAX, B_MAX))))
                base = baselines.get(n)
                if base is not None:
                    row["baseline_s"] = base[0]
                    row["speedup"] = base[0] / wall
                    if objective == "min":
                        row["gamma_rel_diff"] = d.gamma / base[1] - 1.0
                ok = row["verified"] and row["within_limits"]
                if objective == "min":
                    ok = ok and base is not None and abs(row["gamma_rel_diff"]) <= GAMMA_MATCH_RTOL
                row["correct"] = bool(ok)
                rows.append(row)
                log(f"  {d.status}, {wall:.2f} s, γ = {d.gamma:.7g}, correct {row['correct']}")
    return rows


def table_solvers(rows) -> str:
    lines = ["| poses | solver | γ | status | wall s | solver s | SDPs | γ* (rel. to baseline) | verified | within "
             "limits | correct | baseline / wall |", "|" + "---|" * 12]
    for r in rows:
        g = f"{GAMMA_FIXED:g}" if r["objective"] == "fixed" else ("min" if r["objective"] == "min" else "—")
        if "wall_s" not in r or "gamma" not in r:
            lines.append(f"| {r['n_poses']} | {r['solver']} | {g} | {r['status']} |" + " |" * 8)
            continue
        rel = f" ({r['gamma_rel_diff']:+.1e})" if "gamma_rel_diff" in r else ""
        lines.append(
            f"| {r['n_poses']} | {r['solver']} | {g} | {r['status']} | {r['wall_s']:.2f} | {r['solver_s']:.2f} "
            f"| {r['n_solves']} | {r['gamma']:.7g}{rel} | {'yes' if r['verified'] else '**no**'} "
            f"| {'yes' if r['within_limits'] else '**no**'} | {'yes' if r['correct'] else '**no**'} "
            f"| {_f(r.get('speedup'), '.1f')}× |")
    return "\n".join(lines)


#: Functions whose cumulative time the profile of one solve reports, with what they do.
PROFILE_PARTS = (
    ("impedance_synth/design/hinf/sdp.py", "reference_point", "presolve for the first scaling (1 pose, loose)"),
    ("impedance_synth/design/hinf/sdp.py", "pose_data", "conic data of each pose's M̄ (once per pose)"),
    ("impedance_synth/design/hinf/sdp.py", "scaling", "scale factors"),
    ("impedance_synth/design/hinf/sdp.py", "violation", "constraint check of each answer"),
    ("impedance_synth/design/hinf/sdp.py", "_cvxopt", "CVXOPT conelp"),
    ("impedance_synth/design/hinf/sdp.py", "_sdpa", "SDPA"),
    ("impedance_synth/design/hinf/sdp.py", "warm_start", "starting points from the last answer"),
    ("impedance_synth/design/hinf/lmi.py", "violated_eigs", "round checks (batched Schur complements)"),
    ("impedance_synth/design/hinf/lmi.py", "max_eigs", "batched λ_max(M̄_i) of every pose (last round, design)"),
    ("impedance_synth/design/hinf/lmi.py", "certified_robustly", "round-off-robust certification test"),
    ("impedance_synth/design/hinf/certificate.py", "make_design", "design from the certificate"),
)


def bench_profile(doc, n_poses, spread, max_cond, seed, solver, log) -> dict:
    """cProfile of one min-γ ``synthesize`` (constraint generation) at ``n_poses`` poses: cumulative
    seconds of the parts in `PROFILE_PARTS` (they nest: the presolve includes a CVXOPT solve)."""
    import cProfile
    import pstats

    from impedance_synth.design.hinf import GainLimits, synthesize
    from impedance_synth.methods.build import build_problem
    from impedance_synth.methods.schema import parse_spec

    log(f"profile of one min-γ solve ({solver}, {n_poses} poses) ...")
    poses, _ = sample_poses(doc, n_poses, spread=spread, max_cond=max_cond, seed=seed)
    plants = build_problem(parse_spec(case_spec(doc, poses, "min"))).plants
    lim = GainLimits(k_max=K_MAX, b_max=B_MAX)
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    d = synthesize(plants, "minimize", limits=lim, solver=solver)
    prof.disable()
    wall = time.perf_counter() - t0
    stats = pstats.Stats(prof).stats
    parts = {}
    for path, func, what in PROFILE_PARTS:
        cum = sum(v[3] for (f, _line, name), v in stats.items() if f.endswith(path) and name == func)
        calls = sum(v[1] for (f, _line, name), v in stats.items() if f.endswith(path) and name == func)
        parts[f"{func}: {what}"] = {"s": cum, "calls": calls}
    return {"solver": solver, "n_poses": n_poses, "wall_s": wall, "rounds": d.rounds, "n_solves": d.n_solves,
            "gamma": d.gamma, "parts": parts}


def table_profile(pr: dict) -> str:
    lines = ["| part | calls | s | share of the solve |", "|---|---|---|---|"]
    for k, v in pr["parts"].items():
        if v["calls"]:
            lines.append(f"| {k} | {v['calls']} | {v['s']:.3f} | {100 * v['s'] / pr['wall_s']:.0f} % |")
    lines.append(f"| **one min-γ synthesize (profiled)** | | {pr['wall_s']:.3f} | 100 % |")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------------------------


def _git_commit() -> str | None:
    """The commit of the checkout the package runs from (None outside a git clone)."""
    try:
        p = subprocess.run(["git", "rev-parse", "--short", "HEAD"], check=False, capture_output=True, text=True,
                           cwd=HERE.parent, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return p.stdout.strip() or None


def _versions() -> dict:
    out = {"python": platform.python_version(), "machine": platform.machine(), "cpus": os.cpu_count()}
    for pkg in ("impedance_synth", "cvxpy", "clarabel", "cvxopt", "numpy", "scipy", "control", "slycot", "pin"):
        try:
            out[pkg] = importlib.metadata.version(pkg.replace("_", "-"))
        except importlib.metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def targets(scale, bisect, demo, default_solver) -> list[dict]:
    out = []
    r = next((x for x in scale if x["solver"] == default_solver and x["objective"] == "min"
              and x["n_poses"] == 100 and "ratio" in x), None)
    out.append({"target": f"total ≤ {OVERHEAD_TARGET}× solver, 100 poses, min γ, {default_solver}",
                "value": None if r is None else r["ratio"],
                "met": None if r is None else bool(r["ratio"] <= OVERHEAD_TARGET)})
    b = next((x for x in bisect if x["solver"] == default_solver and x["status"] == "ok"), None)
    out.append({"target": f"bisection ≥ {BISECT_TARGET}× one min-γ solve (wall), {default_solver}",
                "value": None if b is None else b["ratio_wall"],
                "met": None if b is None else bool(b["ratio_wall"] >= BISECT_TARGET)})
    out.append({"target": f"impedance-synth demo < {DEMO_TARGET_S} s (median)",
                "value": None if demo is None else demo["median_s"],
                "met": None if demo is None else bool(demo["median_s"] < DEMO_TARGET_S
                                                       and not any(demo["returncodes"]))})
    return out


def table_targets(rows) -> str:
    lines = ["| target | measured | met |", "|---|---|---|"]
    for t in rows:
        v = "not measured" if t["value"] is None else f"{t['value']:.2f}"
        met = "—" if t["met"] is None else ("yes" if t["met"] else "**no**")
        lines.append(f"| {t['target']} | {v} | {met} |")
    return "\n".join(lines)


def _sizes(text: str) -> tuple[int, ...]:
    try:
        sizes = tuple(sorted({int(s) for s in text.split(",") if s.strip()}))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if not sizes or sizes[0] < 1:
        raise argparse.ArgumentTypeError(f"pose counts must be >= 1, got {text!r}")
    return sizes


def main(argv: list[str] | None = None) -> int:
    from impedance_synth.design.hinf import DEFAULT_SOLVER

    default_solvers = ",".join(dict.fromkeys([DEFAULT_SOLVER, "CLARABEL", "CVXOPT"]))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=_sizes, default=SIZES, help="pose counts (default: 1,10,100,500)")
    ap.add_argument("--solvers", default=default_solvers, help=f"comma-separated (default: {default_solvers})")
    ap.add_argument("--budget", type=float, default=BUDGET_S,
                    help=f"skip a case whose predicted time exceeds this many seconds (default {BUDGET_S:g})")
    ap.add_argument("--bisect-poses", type=int, default=BISECT_POSES,
                    help=f"poses of the bisection comparison (default {BISECT_POSES}; 0 skips it)")
    ap.add_argument("--stages-poses", type=int, default=STAGES_POSES,
                    help=f"poses of the per-stage timing (default {STAGES_POSES}; 0 skips it)")
    ap.add_argument("--demo-runs", type=int, default=DEMO_RUNS, help=f"default {DEMO_RUNS}; 0 skips the demo")
    ap.add_argument("--spread", type=float, default=SPREAD, help=f"pose spread around q*, rad (default {SPREAD})")
    ap.add_argument("--max-cond", type=float, default=MAX_COND, help=f"reject poses above (default {MAX_COND:g})")
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--quick", action="store_true",
                    help="smaller defaults: sizes 1,10, bisection on 1 pose, stages on 10, one demo run")
    ap.add_argument("--ws-sizes", type=_sizes, default=WS_SIZES,
                    help="pose counts of the working-set comparison (default 50,500)")
    ap.add_argument("--ws-spread", type=float, default=WS_SPREAD,
                    help=f"pose spread of the working-set comparison, rad (default {WS_SPREAD})")
    ap.add_argument("--only-working-set", action="store_true", help="run the working-set comparison alone")
    ap.add_argument("--solver-cases", default=",".join(DEFAULT_SOLVER_CASES),
                    help="solvers of the solver comparison (labels of SOLVER_CASES; empty skips it)")
    ap.add_argument("--profile-poses", type=int, default=WS_SIZES[0],
                    help=f"poses of the profile of one min-γ solve (default {WS_SIZES[0]}; 0 skips it)")
    ap.add_argument("--only-solvers", action="store_true",
                    help="run the working-set comparison (for the baseline), the solver comparison and the profile")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="JSON output (default benchmarks/results/)")
    ap.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    if "--quick" in (sys.argv[1:] if argv is None else argv):
        ap.set_defaults(sizes=(1, 10), bisect_poses=1, stages_poses=10, demo_runs=1, ws_sizes=(50,))
    a = ap.parse_args(argv)
    solvers = [s.strip().upper() for s in a.solvers.split(",") if s.strip()]

    def log(msg: str) -> None:
        if not a.quiet:
            print(f"[bench_solve] {msg}", file=sys.stderr, flush=True)

    load0 = os.getloadavg()
    commit = _git_commit()
    t_start = time.perf_counter()
    doc = base_spec()
    ws_rows = bench_working_set(doc, a.ws_sizes, a.ws_spread, a.max_cond, a.seed, log)
    ws_title = ("### constraint generation over poses vs every pose vs plain cvxpy + CVXOPT (min γ, "
                f"k_max = {K_MAX:g}, b_max = {B_MAX:g}; poses q* ± {a.ws_spread:g} rad; wall s, one run each)\n")
    if a.only_working_set:
        print(ws_title)
        print(table_working_set(ws_rows))
        return 0
    labels = [x.strip() for x in a.solver_cases.split(",") if x.strip()]
    cases = [c for c in SOLVER_CASES if c[0] in labels]
    baselines = {r["n_poses"]: (r["baseline"]["wall_s"], r["baseline"]["gamma"]) for r in ws_rows}
    solver_rows = bench_solvers(doc, a.ws_sizes, a.ws_spread, a.max_cond, a.seed, baselines, cases, log) if cases else []
    cli_rows = bench_cli(doc, a.ws_sizes, a.ws_spread, a.max_cond, a.seed, baselines, log)
    cli_title = ("### `impedance-synth solve` on the command line (a subprocess: start-up, imports, spec, "
                 "linearisation, design, verification) against the in-process baseline of the same run\n")
    profile = (bench_profile(doc, a.profile_poses, a.ws_spread, a.max_cond, a.seed, DEFAULT_SOLVER, log)
               if a.profile_poses > 0 else None)
    solver_title = (f"### solvers on the scaled problem by `synthesize` (constraint generation; fixed γ = {GAMMA_FIXED:g} "
                    f"without limits, min γ under k_max = {K_MAX:g}, b_max = {B_MAX:g}; poses q* ± {a.ws_spread:g} rad; "
                    "baseline: plain cvxpy + CVXOPT on every pose, min γ, same run)\n")
    profile_title = ("### where the time of one min-γ solve goes ({solver}, {n_poses} poses, {rounds} rounds, "
                     "cProfile, cumulative)\n")

    def print_scale_sections() -> None:
        """The working-set, solver, command-line and profile tables (both modes print them)."""
        print(ws_title)
        print(table_working_set(ws_rows))
        if solver_rows:
            print("\n" + solver_title)
            print(table_solvers(solver_rows))
        print("\n" + cli_title)
        print(table_cli(cli_rows))
        if profile:
            print("\n" + profile_title.format(**profile))
            print(table_profile(profile))

    if a.only_solvers:
        print_scale_sections()
        return 0
    poses, pose_stats = sample_poses(doc, max(max(a.sizes), a.bisect_poses, a.stages_poses, 1), spread=a.spread,
                                     max_cond=a.max_cond, seed=a.seed)
    scale = bench_scale(doc, poses, solvers, a.sizes, a.budget, log)
    stages = bench_stages(doc, poses, a.stages_poses, DEFAULT_SOLVER, log) if a.stages_poses > 0 else None
    bisect = bench_bisection(doc, poses, solvers, a.bisect_poses, BISECT_RTOL, log) if a.bisect_poses > 0 else []
    demo = bench_demo(a.demo_runs, log) if a.demo_runs > 0 else None
    tg = targets(scale, bisect, demo, DEFAULT_SOLVER)

    print(f"## bench_solve: `solve` on the iiwa 14 hybrid problem (N = 7), default solver {DEFAULT_SOLVER}"
          + (f" (commit {commit})" if commit else "") + "\n")
    print(f"Poses: q* and q* + U(±{a.spread:g} rad), cond(J_c) ≤ {a.max_cond:g} (seed {a.seed}; "
          f"{pose_stats['rejected']} draws rejected, median cond {pose_stats['cond_median']:.0f}). "
          f"Fixed γ = {GAMMA_FIXED:g} without gain limits; min γ with k_max = {K_MAX:g}, b_max = {B_MAX:g} "
          "(N/m, N·s/m; N·m/rad, N·m·s/rad) on every coordinate. Times in seconds, one run each.\n")
    print(table_scale(scale))
    if stages:
        print(f"\n### where the time of one solve goes ({stages['solver']}, min γ, {stages['n_poses']} poses, "
              f"{stages.get('n_solves', '—')} SDPs)\n")
        print(table_stages(stages))
    if bisect:
        print(f"\n### min γ directly vs bisection on γ (relative tolerance {BISECT_RTOL:g}, `synthesize` only)\n")
        print(table_bisection(bisect))
    print()
    print_scale_sections()
    if demo:
        runs = ", ".join(f"{w:.2f}" for w in demo["runs_s"])
        print(f"\n### `impedance-synth demo` (subprocess, imports included): {runs} s; median "
              f"{demo['median_s']:.2f} s; exit codes {demo['returncodes']}")
    print("\n### targets (issue 2)\n")
    print(table_targets(tg))
    load1 = os.getloadavg()
    print(f"\nload average (1 min) {load0[0]:.2f} at start, {load1[0]:.2f} at end; "
          f"{os.cpu_count()} CPUs; {time.perf_counter() - t_start:.0f} s in all")

    doc_out = {
        "benchmark": "bench_solve", "problem": PROBLEM, "default_solver": DEFAULT_SOLVER,
        "settings": {"sizes": list(a.sizes), "solvers": solvers, "budget_s": a.budget, "gamma_fixed": GAMMA_FIXED,
                     "gain_limits": {"k_max": K_MAX, "b_max": B_MAX}, "bisect_rtol": BISECT_RTOL,
                     "bisect_poses": a.bisect_poses, "stages_poses": a.stages_poses, "poses": pose_stats},
        "scale": scale, "working_set": ws_rows, "solvers": solver_rows, "cli": cli_rows, "profile": profile, "stages": stages, "bisection": bisect, "demo": demo, "targets": tg,
        "environment": {**_versions(), "commit": commit, "loadavg_start": load0, "loadavg_end": load1},
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(doc_out, indent=1, default=float) + "\n")
    log(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
