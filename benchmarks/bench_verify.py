"""Benchmark: the independent verification of an H∞ design at thousands of poses (issue 11).

``impedance_synth.analysis.certificates.verify_design`` on the iiwa 14 hybrid problem
(``larby_iiwa14_gamma10.yaml``) at N poses q* + U(±0.15 rad) (seeded; nested sets), for the
design of γ minimised under k ≤ 2000, b ≤ 20000 made on the largest set: the batched path
(default: the passivity test of every pose at once) against the pose-by-pose path
(``batched=False``), in one run, with their ratio and a check that both give the same claims.
The batched path runs with its worker processes (``--workers``, default
``certificates.WORKERS``) and, where the budget allows, also in one process.  With
``--baseline DIR`` (a directory holding another version's ``impedance_synth`` package, e.g.
``git archive <commit> impedance_synth | tar -x -C DIR``) the same plants and design are also
verified by that version's batched path, in a subprocess of the same run, for a before/after
ratio.  Then, at ``--profile-sizes`` (in one process), where the batched path's time goes
(cProfile, cumulative seconds of the stages: LMI re-check, H∞ norms, split realizations,
screened peaks, LU responses, screened frequency verdicts, storage re-check).

Time budget: before a size runs, its time is predicted from the last size (linear in N); a
path predicted above ``--budget`` seconds (default 120) is skipped at that size and larger.

Results: markdown tables on stdout, numbers in ``benchmarks/results/bench_verify.json``.
Run ``python benchmarks/bench_verify.py --help`` for the options.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import yaml

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
DEFAULT_OUT = HERE / "results" / "bench_verify.json"
PROBLEM = ROOT / "problems" / "larby_iiwa14_gamma10.yaml"
#: cProfile entries reported as stages of the batched path (function name → label).
STAGES = {
    "check_lmi_certificate": "LMI re-check (M̄ at every pose)",
    "hinf_norm": "H∞ norms (SLICOT, per pose)",
    "split_parts": "minimal split realizations (per pose)",
    "screened_peaks": "realization peaks (modal screen + LU)",
    "finish_split": "realization scales",
    "frequency_grid": "refined grids (per pose)",
    "frequency_verdicts_screened": "frequency verdicts (modal screen + LU)",
    "modal_response": "  of which modal responses",
    "_lambda_min_screened": "  of which λ_min(G + Gᴴ) screened (Gershgorin + eigvalsh)",
    "peak_candidates": "  of which peak bounds",
    "frequency_response_many": "LU responses (batched solves, all stages)",
    "frequency_verdict": "frequency verdicts on LU (unscreened poses)",
    "kyp_residual_many": "storage re-check (batched)",
}


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _plants(n: int, spread: float, seed: int):
    from impedance_synth.methods.build import build_problem
    from impedance_synth.methods.schema import parse_spec

    doc = yaml.safe_load(PROBLEM.read_text())
    q0 = np.asarray(doc["poses"][0], dtype=float)
    rng = np.random.default_rng(seed)
    doc["poses"] = [q0.tolist()] + [(q0 + rng.uniform(-spread, spread, q0.size)).tolist() for _ in range(n - 1)]
    doc.pop("pose_labels", None)
    return build_problem(parse_spec(doc)).plants


def _claims(report) -> list:
    return [(c.name, c.holds, c.required, c.detail) for c in report.claims]


def _profile(plants, design) -> dict:
    import impedance_synth.analysis.certificates as certificates

    workers = getattr(certificates, "WORKERS", 1)
    certificates.WORKERS = 1  # cProfile sees this process only
    prof = cProfile.Profile()
    try:
        prof.enable()
        certificates.verify_design(plants, design)
        prof.disable()
    finally:
        certificates.WORKERS = workers
    stats = pstats.Stats(prof).stats
    total = sum(v[3] for k, v in stats.items() if k[2] == "verify_design")
    out = {"total": total}
    for (_, _, name), (_, _, _, cum, _) in stats.items():
        if name in STAGES:
            out[name] = out.get(name, 0.0) + cum
    return out


_BASELINE = """
import pickle, sys, time, types, warnings
import impedance_synth
print("baseline package:", impedance_synth.__file__, file=sys.stderr)
plants, attrs = pickle.load(open(sys.argv[1], "rb"))
sizes = [int(sys.argv[3])]
from impedance_synth.analysis.certificates import verify_design
design = types.SimpleNamespace(**attrs)
verify_design(plants[:3], design)
out = {}
for n in sizes:
    t = time.perf_counter()
    rep = verify_design(plants[:n], design)
    out[n] = (time.perf_counter() - t, bool(rep.passed), [(c.name, c.holds, c.required, c.detail) for c in rep.claims])
pickle.dump(out, open(sys.argv[2], "wb"))
"""


def _baseline(directory: Path, plants, design, n: int, tmp: Path) -> tuple:
    """verify_design (batched) of another version of the package at n poses, in a subprocess: (s, passed, claims)."""
    import pickle
    import subprocess

    src, dst = tmp / "in.pkl", tmp / "out.pkl"
    if not src.exists():
        attrs = {a: getattr(design, a) for a in ("gamma", "Q", "L", "K", "structure", "sample_time")}
        src.write_bytes(pickle.dumps((plants, attrs)))
    env = dict(os.environ, PYTHONPATH=str(directory))
    # cwd: `python -c` puts the working directory first on sys.path, before PYTHONPATH
    subprocess.run([sys.executable, "-c", _BASELINE, str(src), str(dst), str(n)], env=env, check=True,
                   cwd=str(directory))
    return pickle.loads(dst.read_bytes())[n]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="verify_design at many iiwa poses, batched vs pose by pose.")
    ap.add_argument("--sizes", type=int, nargs="+", default=[200, 2000, 10000], help="pose counts (default 200 2000 10000)")
    ap.add_argument("--spread", type=float, default=0.15, help="pose spread around q*, rad (default 0.15)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--budget", type=float, default=120.0, help="skip a path predicted above this many seconds")
    ap.add_argument("--quick", action="store_true", help="sizes 50 and 200 only")
    ap.add_argument("--workers", type=int, default=None, help="worker processes of the batched path "
                    "(default certificates.WORKERS)")
    ap.add_argument("--profile-sizes", type=int, nargs="+", default=None,
                    help="pose counts to profile (default: the smallest size; e.g. 200 2000)")
    ap.add_argument("--baseline", type=Path, default=None,
                    help="directory with another version's impedance_synth package to time in the same run")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="JSON output (default benchmarks/results/)")
    args = ap.parse_args(argv)
    sizes = sorted([50, 200] if args.quick else args.sizes)

    import impedance_synth.analysis.certificates as certificates
    from impedance_synth.analysis.certificates import verify_design
    from impedance_synth.design.hinf import GainLimits, synthesize

    if args.workers is not None:
        certificates.WORKERS = args.workers
    workers = certificates.WORKERS

    load0 = os.getloadavg()
    _log(f"building {sizes[-1]} poses …")
    t = time.perf_counter()
    plants = _plants(sizes[-1], args.spread, args.seed)
    build_s = time.perf_counter() - t
    _log(f"synthesizing on {sizes[-1]} poses …")
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        design = synthesize(plants, "minimize", limits=GainLimits(k_max=2000.0, b_max=20000.0))
    synth_s = time.perf_counter() - t
    # the certificate alone (Q, L, γ re-assembled and checked at every pose), as verify_design runs it
    t = time.perf_counter()
    certificates.check_lmi_certificate(plants, design.gamma, design.Q, design.L, design.structure, margin=0.0)
    cert_s = time.perf_counter() - t
    verify_design(plants[:3], design)  # warm-up: first calls
    verify_design(plants[:3], design, batched=False)

    import tempfile

    rows, last, batched_claims = [], {}, {}
    tmp = Path(tempfile.mkdtemp(prefix="bench_verify_"))
    for n in sizes:
        row = {"poses": n}
        reports = {}
        paths = [("batched", True, workers), ("per_pose", False, 1)]
        if workers > 1:
            paths.insert(1, ("batched_1proc", True, 1))
        if args.baseline is not None:  # next to the batched paths, under the same load
            _log(f"{n} poses, baseline {args.baseline} …")
            row["baseline_s"], row["baseline_passed"], base_claims = _baseline(args.baseline, plants, design, n, tmp)
        for path, batched, nw in paths:
            prev = last.get(path)
            predicted = None if prev is None else prev[1] * n / prev[0]
            if prev is False or (predicted is not None and predicted > args.budget):
                row[path + "_s"] = None
                last[path] = False
                continue
            _log(f"{n} poses, {path} …")
            certificates.WORKERS = nw
            t = time.perf_counter()
            reports[path] = verify_design(plants[:n], design, batched=batched)
            row[path + "_s"] = time.perf_counter() - t
            certificates.WORKERS = workers
            last[path] = (n, row[path + "_s"])
        b, p = row.get("batched_s"), row.get("per_pose_s")
        row["ratio"] = p / b if b and p else None
        row["passed"] = reports["batched"].passed if "batched" in reports else None
        row["same_claims"] = (_claims(reports["batched"]) == _claims(reports["per_pose"])
                              if "batched" in reports and "per_pose" in reports else None)
        if "batched" in reports and "batched_1proc" in reports:
            row["same_claims_1proc"] = _claims(reports["batched"]) == _claims(reports["batched_1proc"])
        rows.append(row)
        if "batched" in reports:
            batched_claims[n] = _claims(reports["batched"])
        reports.clear()
        if args.baseline is not None:
            row["baseline_ratio"] = row["baseline_s"] / row["batched_s"] if row.get("batched_s") else None
            row["baseline_same_claims"] = base_claims == batched_claims.get(n)
    for f in tmp.iterdir():
        f.unlink()
    tmp.rmdir()
    prof_sizes = args.profile_sizes or [sizes[0]]
    stages = {}
    for n in prof_sizes:
        _log(f"profiling {n} poses …")
        stages[str(n)] = _profile(plants[:n], design)
    load1 = os.getloadavg()

    def fmt(x, f="{:.2f}"):
        return "skipped" if x is None else f.format(x)

    print(f"\n## verify_design, iiwa 14 hybrid, q* ± {args.spread} rad (design: γ* = {design.gamma:.6g} "
          f"on {sizes[-1]} poses, synthesis {synth_s:.1f} s, plants built in {build_s:.1f} s)\n")
    print(f"batched path with {workers} worker process(es)" + ("; baseline: " + str(args.baseline)
                                                                if args.baseline is not None else "") + "\n")
    print("| poses | batched s | batched 1 process s | per pose s | per-pose / batched | baseline s | "
          "baseline / batched | batched ms/pose | passed | same claims |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        ms = None if r["batched_s"] is None else 1e3 * r["batched_s"] / r["poses"]
        print(f"| {r['poses']} | {fmt(r['batched_s'])} | {fmt(r.get('batched_1proc_s'))} | {fmt(r['per_pose_s'])} | "
              f"{fmt(r['ratio'], '{:.2f}×')} | {fmt(r.get('baseline_s'))} | {fmt(r.get('baseline_ratio'), '{:.2f}×')} | "
              f"{fmt(ms, '{:.1f}')} | {r['passed']} | {r['same_claims']} |")
    for n, st in stages.items():
        print(f"\n## where the batched path's time goes ({n} poses, one process, cProfile, cumulative s)\n")
        print("| stage | s | ms/pose | share |")
        print("|---|---|---|---|")
        for name, label in STAGES.items():
            if name in st:
                print(f"| {label} | {st[name]:.3f} | {1e3 * st[name] / int(n):.2f} | {100 * st[name] / st['total']:.0f} % |")
        print(f"| total (profiled) | {st['total']:.3f} | {1e3 * st['total'] / int(n):.2f} | 100 % |")
    full = next((r["batched_s"] for r in rows if r["poses"] == sizes[-1] and r.get("batched_s")), None)
    print(f"\n{sizes[-1]} poses end to end: plants {build_s:.1f} s + synthesis {synth_s:.1f} s + the certificate "
          f"re-checked at every pose {cert_s:.1f} s = {build_s + synth_s + cert_s:.1f} s (solved and certified)"
          + ("" if full is None else f"; with the whole verification ({full:.1f} s) instead of the certificate alone: "
             f"{build_s + synth_s + full:.1f} s (solved and verified)"))
    print(f"\nload average {load0[0]:.2f} at start, {load1[0]:.2f} at end")

    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"rows": rows, "stages_s": stages, "workers": workers, "gamma": design.gamma,
                                    "synthesis_s": synth_s, "build_s": build_s, "certificate_s": cert_s,
                                    "loadavg_start": load0,
                                    "loadavg_end": load1}, indent=2))
    return 0 if all(r["same_claims"] in (True, None) and r.get("same_claims_1proc", True) for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
