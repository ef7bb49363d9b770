"""Benchmark: simulated seconds per wall second, 7-DoF arm, 1 kHz control, operation-space controller.

The KUKA iiwa 14 of Larby & Forni §V-B under the controller (2)–(3) (the paper's γ = 10 gains,
which are stable at 1 kHz) and the disturbance of Fig. 6 (10 N along (1, 1, 1)/√3 at the end
effector on [1, 4) s of every 8 s), in MuJoCo with a 1 ms physics step.  Printed as a markdown
table and written to ``benchmarks/results/bench_sim.json``, for MuJoCo's RK4 (the default of
`simulate`) and semi-implicit Euler:

* **bare MuJoCo** — ``mj_step`` in a Python loop with a constant control, no controller, on the
  robot's model (the simulation steps the same model with one massless body added at the
  end effector, which carries the disturbance): the ceiling for any Python controller loop;
* **controller only** — calls per second of ``OpSpaceImpedance.torque`` (Pinocchio kinematics,
  Jacobians and gravity of the controller's own model);
* **simulate loop** — `impedance_synth.sim.runner` with the controller in the loop at 1 kHz
  (its ``wall_time``: the loop only);
* **simulate total** — the same including the analysis after the loop (storage, output y,
  linear prediction, metrics), what a caller waits for.

Target: simulate loop ≥ 50× real time.  Each number is the best of ``--repeat`` runs (default 3)
after a warm-up run; the load average at the start and at the end is printed, because on a
shared machine the absolute rates move with the load and the ratio to bare MuJoCo is the more
stable number.

Run ``python benchmarks/bench_sim.py --help`` for the options (``--quick``: 4 s simulated).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PROBLEMS = ROOT / "impedance_synth" / "problems"

#: Larby & Forni §V-B, the table of gains for γ = 10.
PAPER_K = [316.01, 50.4, 179.89, 1.55, 2.24, 22.38, 0.32]
PAPER_B = [522.8, 32.5, 264.57, 104.17, 0.35, 11.48, 0.04]
TARGET = 50.0


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _best(f, repeat: int) -> float:
    f()  # warm-up
    return min(f() for _ in range(repeat))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=16.0, help="simulated seconds per run (default 16)")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per measurement, best kept (default 3)")
    ap.add_argument("--quick", action="store_true", help="4 s simulated, 2 repeats")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "bench_sim.json")
    args = ap.parse_args(argv)
    if args.quick:
        args.duration, args.repeat = 4.0, 2

    import mujoco
    import numpy as np

    from impedance_synth.sim import OpSpaceImpedance, Performance, Pulse, TaskForce, build_model, simulate
    from impedance_synth.methods.build import build_problem
    from impedance_synth.methods.schema import load_spec

    load0 = os.getloadavg()
    spec, base = load_spec(PROBLEMS / "larby_iiwa14_gamma10.yaml")
    problem = build_problem(spec, base)
    robot, q_star = problem.robot, problem.plants[0].q
    ctrl = OpSpaceImpedance(robot, problem.h_c, PAPER_K, PAPER_B, problem.h_c.value(q_star))
    perf = Performance(problem.h_d, spec.disturbance.W1, spec.disturbance.W2, q_star, gamma=10.0)
    v = 10.0 / np.sqrt(3.0)
    pulses = [Pulse([v, v, v, 0, 0, 0], s + 1.0, s + 4.0) for s in np.arange(0.0, args.duration, 8.0)]
    dist = TaskForce(problem.h_d, pulses)
    dt = 1e-3
    steps = int(round(args.duration / dt))
    warnings: list[str] = []
    mujoco.set_mju_user_warning(warnings.append)  # no log file; any warning invalidates the run
    rows = []
    for integrator in ("RK4", "Euler"):
        _log(f"{integrator}: bare MuJoCo")
        sm = build_model(robot, timestep=dt, integrator=integrator)
        d = sm.make_data()

        def bare():
            # constant gravity-compensating torque; the uncontrolled arm drifts off q*, so it is put
            # back every simulated second (a free swing would end in a numerical blow-up)
            d.ctrl[:] = robot.gravity(q_star)
            t0 = time.perf_counter()
            for i in range(steps):
                if i % 1000 == 0:
                    sm.set_state(d, q_star)
                mujoco.mj_step(sm.model, d)
            return time.perf_counter() - t0

        t_bare = _best(bare, args.repeat)
        _log(f"{integrator}: controller only")
        qd = np.full(7, 0.1)

        def controller_only():
            t0 = time.perf_counter()
            for _ in range(steps):
                ctrl.torque(0.0, q_star, qd)
            return time.perf_counter() - t0

        t_ctrl = _best(controller_only, args.repeat)
        _log(f"{integrator}: simulate")
        loop, total, last = [], [], None
        for i in range(args.repeat + 1):
            t0 = time.perf_counter()
            last = simulate(sm, ctrl, args.duration, q0=q_star, disturbance=dist, performance=perf, name="bench")
            if i:  # the first run warms up
                total.append(time.perf_counter() - t0)
                loop.append(last.wall_time)
        assert last.passed, [str(c) for c in last.checks]
        t_loop, t_total = min(loop), min(total)
        rows.append({
            "integrator": integrator, "simulated_s": args.duration, "physics_dt_s": dt, "control_rate_hz": 1000.0,
            "bare_mujoco_x_realtime": args.duration / t_bare,
            "bare_mujoco_steps_per_s": steps / t_bare,
            "controller_calls_per_s": steps / t_ctrl,
            "simulate_loop_x_realtime": args.duration / t_loop,
            "simulate_total_x_realtime": args.duration / t_total,
            "loop_over_bare": t_loop / t_bare,
            "target_met": args.duration / t_loop >= TARGET,
        })
    load1 = os.getloadavg()
    if warnings:
        raise RuntimeError(f"MuJoCo warned during the benchmark: {warnings[:3]}")

    print(f"\n### Simulation speed: iiwa 14, operation-space controller at 1 kHz, physics step 1 ms "
          f"({args.duration:g} s simulated, best of {args.repeat})\n")
    print("| integrator | bare MuJoCo (× real time) | controller calls/s | simulate loop (× real time) "
          "| simulate + analysis (× real time) | loop / bare | ≥ 50× |")
    print("|---|---:|---:|---:|---:|---:|:---:|")
    for r in rows:
        print(f"| {r['integrator']} | {r['bare_mujoco_x_realtime']:.0f} | {r['controller_calls_per_s']:.0f} "
              f"| {r['simulate_loop_x_realtime']:.1f} | {r['simulate_total_x_realtime']:.1f} "
              f"| {r['loop_over_bare']:.1f} | {'yes' if r['target_met'] else 'no'} |")
    print(f"\nload average (1, 5, 15 min): start {tuple(round(x, 2) for x in load0)}, "
          f"end {tuple(round(x, 2) for x in load1)}; {os.cpu_count()} cores")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"benchmark": "bench_sim", "rows": rows, "load_start": load0,
                                    "load_end": load1, "target_x_realtime": TARGET}, indent=2) + "\n")
    _log(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
