"""Benchmark: workspace certification and γ sweeps at scale, on Dask, with 1 and 2 workers.

Two measurements, each with a local cluster of 1 and then of 2 worker processes in the same
run, printed as markdown tables and written to ``benchmarks/results/bench_sweep.json``:

1. **Certification of a 7-DoF design on 10⁴ poses.**  The iiwa 14 hybrid design of Larby &
   Forni §V-B at γ = 10 (``larby_iiwa14_gamma10.yaml``, solved here), certified by
   ``impedance_synth.workflows.certify.certify`` on ``--poses`` poses drawn uniformly within the joint
   limits (``--region``), in chunks of 250: batched linearisation, closed-loop eigenvalues,
   SLICOT H∞ norm per pose.  Target: under 60 s on a 2-core machine.
2. **A 100-point γ sweep** of the same problem (``sweep_iiwa14_gamma.yaml``, γ log-spaced from
   0.3 to 100, ``--points`` points): one LMI 2 solve (CVXOPT) and its independent verification
   per point.

Every measurement writes into a fresh folder (nothing is resumed).  Before each timed run the
cluster runs a small untimed warm-up of the same kind, so the one-off cost of importing
cvxpy, Pinocchio and slycot in each worker process is not in the numbers; the time to start
the cluster is reported on its own.  Speed-up = time with 1 worker / time with 2 workers
(ideal: 2).  The load average of the machine at the start and at the end is printed: on a
shared, loaded machine the speed-up is the number to compare, not the absolute times.

Run ``python benchmarks/bench_sweep.py --help`` for the options (``--quick``: 2000 poses and
20 points).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PROBLEMS = ROOT / "impedance_synth" / "problems"


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _bench_certify(client, design: dict, region: str, n: int, chunk: int) -> dict:
    from impedance_synth.workflows.certify import certify

    with tempfile.TemporaryDirectory() as warm:
        certify(design, region, 2 * chunk, chunk=chunk, out_dir=warm, client=client, progress=False, plot=False,
                seed=123)
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        rep = certify(design, region, n, chunk=chunk, out_dir=out, client=client, progress=False, plot=False)
        wall = time.perf_counter() - t0
    c = rep.counts
    w = rep.worst
    return {"wall_s": wall, "per_item_ms": 1e3 * wall / len(rep.records), "n": len(rep.records), "counts": c,
            "worst_ratio": None if w is None else w["ratio"], "passed": rep.passed}


def _bench_sweep(client, points: int) -> dict:
    import yaml

    from impedance_synth.workflows.sweep import run_sweep

    doc = yaml.safe_load((PROBLEMS / "sweep_iiwa14_gamma.yaml").read_text())
    warm_doc = json.loads(json.dumps(doc))
    warm_doc["sweep"]["parameters"]["gamma"] = {"values": [5.0, 50.0]}
    with tempfile.TemporaryDirectory() as warm:
        run_sweep(warm_doc, warm, base_dir=PROBLEMS, client=client, progress=False, plots=False)
    doc["sweep"]["parameters"]["gamma"]["logspace"]["num"] = points
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        res = run_sweep(doc, out, base_dir=PROBLEMS, client=client, progress=False, plots=False)
        wall = time.perf_counter() - t0
    statuses = [r["status"] for r in res.records]
    return {"wall_s": wall, "per_item_ms": 1e3 * wall / len(res.points), "n": len(res.points),
            "solved": statuses.count("solved"), "verified": sum(bool(r["passed"]) for r in res.records),
            "worker_s_per_point": sum(r["time_s"] for r in res.records) / len(res.records)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--poses", type=int, default=10_000, help="poses of the certification (default 10000)")
    ap.add_argument("--points", type=int, default=100, help="points of the γ sweep (default 100)")
    ap.add_argument("--region", default="limits", help="certification region (default: the joint limits)")
    ap.add_argument("--chunk", type=int, default=250, help="poses per task")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="cluster sizes to compare")
    ap.add_argument("--quick", action="store_true", help="2000 poses and 20 points")
    a = ap.parse_args(argv)
    if a.quick:
        a.poses, a.points = 2000, 20

    from impedance_synth.workflows.parallel import dask_client
    from impedance_synth.methods.hinf import solve
    from impedance_synth.methods.schema import load_spec

    load0 = os.getloadavg()
    spec, base = load_spec(PROBLEMS / "larby_iiwa14_gamma10.yaml")
    design = solve(spec, base).to_dict()
    runs = []
    for w in a.workers:
        _log(f"starting a local cluster of {w} worker process(es)")
        t0 = time.perf_counter()
        with dask_client(workers=w) as client:
            start = time.perf_counter() - t0
            _log(f"  certification of {a.poses} poses")
            cert = _bench_certify(client, design, a.region, a.poses, a.chunk)
            _log(f"    {cert['wall_s']:.2f} s")
            _log(f"  sweep of {a.points} points")
            sw = _bench_sweep(client, a.points)
            _log(f"    {sw['wall_s']:.2f} s")
        runs.append({"workers": w, "cluster_start_s": start, "certify": cert, "sweep": sw})
    load1 = os.getloadavg()

    base_run = runs[0]
    print(f"machine: {os.cpu_count()} cores; load average (1 min) {load0[0]:.2f} at the start, "
          f"{load1[0]:.2f} at the end\n")
    print(f"| task | workers | items | wall s | per item ms | speed-up vs {base_run['workers']} worker(s) |")
    print("|---|---|---|---|---|---|")
    for what, label in (("certify", f"certify iiwa γ = 10, region {a.region!r}"),
                        ("sweep", "γ sweep iiwa (LMI 2 + verification per point)")):
        for r in runs:
            m = r[what]
            sp = base_run[what]["wall_s"] / m["wall_s"]
            print(f"| {label} | {r['workers']} | {m['n']} | {m['wall_s']:.2f} | {m['per_item_ms']:.3f} | {sp:.2f} |")
    print()
    print("| workers | cluster start s |\n|---|---|")
    for r in runs:
        print(f"| {r['workers']} | {r['cluster_start_s']:.2f} |")
    c = runs[-1]["certify"]
    worst = "inf (a closed-loop pole on the imaginary axis to 1e-8)" if c["worst_ratio"] is None \
        else f"{c['worst_ratio']:.3g}"
    print(f"\ncertification outcome: {c['counts']} (worst H∞ norm / γ = {worst})")
    s = runs[-1]["sweep"]
    print(f"sweep outcome: {s['solved']} of {s['n']} solved, {s['verified']} verified; "
          f"{1e3 * s['worker_s_per_point']:.0f} ms of worker time per point")

    from impedance_synth.core.jsonio import write_json

    write_json(HERE / "results" / "bench_sweep.json", {
        "machine": {"cpu_count": os.cpu_count(), "loadavg_start": load0, "loadavg_end": load1},
        "options": vars(a), "runs": runs,
    })
    return 0


if __name__ == "__main__":
    sys.exit(main())
