"""Benchmark: ``certify`` of a damping design over a region, before and after a change of its pairing.

The Panda design ``coleman_panda_C1.yaml`` (Coleman et al. Table 1 C1, ξ = 1) certified over
``--n`` poses (default 1000) of the region ``limits`` (seed 0) by two versions of
``impedance_synth.workflows.certify.modes`` in one run and one process: the module of the
working tree ("after") and the module as of ``--before REV`` ("before", read with
``git show REV:impedance_synth/workflows/certify/modes.py``; by default the parent of the
newest commit that removed ``PAIRING_MARGIN`` from it, i.e. the shape-based pairing).  The
rest of the package is the working tree's for both.  Both runs go through
``impedance_synth.workflows.certify.certify`` on one shared in-process Dask worker (one
thread), so the cluster's start is not timed; each version runs ``--repeat`` times
(alternating, after an untimed warm-up of 20 poses each) and its fastest run is reported.

Reported per version: wall seconds of ``certify``, poses flagged ``ambiguous_pairing``, and how
many poses change their per-mode ζ by more than 1e-9 when every A(q) entry is moved by 1e-15
relative (seeded), which is what "rounding cannot change the pairing" means in numbers.

Results: a markdown table on stdout, numbers in ``benchmarks/results/bench_certify_modes.json``.
Run ``python benchmarks/bench_certify_modes.py --help`` for the options.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
DEFAULT_OUT = HERE / "results" / "bench_certify_modes.json"
PROBLEM = ROOT / "problems" / "coleman_panda_C1.yaml"
MODULE = "impedance_synth/workflows/certify/modes.py"


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _default_before() -> str:
    """The parent of the newest commit that removed ``PAIRING_MARGIN`` from the module."""
    out = subprocess.run(["git", "-C", str(ROOT), "log", "-1", "--format=%H", "-S", "PAIRING_MARGIN", "--", MODULE],
                         capture_output=True, text=True, check=True).stdout.strip()
    if not out:
        raise SystemExit("no commit changes PAIRING_MARGIN in the module: give --before REV")
    return out + "^"


def _module_at(rev: str) -> types.ModuleType:
    """``impedance_synth.workflows.certify.modes`` as of ``rev``, as a module of its own."""
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{MODULE}"], capture_output=True, text=True,
                         check=True).stdout
    name = "impedance_synth.workflows.certify._modes_before"
    spec = importlib.util.spec_from_loader(name, loader=None)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    exec(compile(src, f"{rev}:{MODULE}", "exec"), mod.__dict__)
    return mod


def _certify(module, doc, n: int, client, out_dir: Path):
    """``certify`` with the chunks computed by ``module.modes_chunk``; (report, seconds)."""
    import impedance_synth.workflows.certify.runner as runner
    from impedance_synth.workflows.certify import certify

    saved = runner.modes_chunk
    runner.modes_chunk = module.modes_chunk
    try:
        t = time.perf_counter()
        rep = certify(doc, "limits", n, seed=0, out_dir=out_dir, client=client, progress=False, plot=False)
        return rep, time.perf_counter() - t
    finally:
        runner.modes_chunk = saved


def _moved_state_matrix(module, rng):
    """A ``state_matrix`` for ``module`` whose every entry is moved by 1e-15 relative (seeded)."""
    orig = module.state_matrix

    def moved(*args):
        A = orig(*args)
        return A * (1.0 + 1e-15 * rng.standard_normal(A.shape))

    return moved


def _zeta_changes(rep_a, rep_b, rtol: float = 1e-9) -> int:
    """Poses whose per-mode ζ differ by more than ``rtol`` (relative) between two reports."""
    bad = 0
    for a, b in zip(rep_a.records, rep_b.records):
        za = np.array([np.nan if z is None else z for z in a.get("zeta") or []], dtype=float)
        zb = np.array([np.nan if z is None else z for z in b.get("zeta") or []], dtype=float)
        if za.shape != zb.shape or not np.allclose(za, zb, rtol=rtol, atol=0.0, equal_nan=True):
            bad += 1
    return bad


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="poses of the region (default 1000)")
    ap.add_argument("--before", help="git revision of the module to compare with (default: see the docstring)")
    ap.add_argument("--repeat", type=int, default=2, help="timed runs per version (default 2)")
    ap.add_argument("--quick", action="store_true", help="200 poses, one run each")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    a = ap.parse_args(argv)
    if a.quick:
        a.n, a.repeat = 200, 1
    from distributed import Client, LocalCluster

    import impedance_synth.workflows.certify.modes as after
    from impedance_synth.methods.damping import solve_file

    rev = a.before or _default_before()
    before = _module_at(rev)
    _log(f"load average at start: {os.getloadavg()}")
    doc = solve_file(PROBLEM).to_dict()
    versions = {"before": before, "after": after}
    times: dict[str, list[float]] = {k: [] for k in versions}
    reports = {}
    with tempfile.TemporaryDirectory() as tmp, \
            LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        tmp = Path(tmp)
        for name, mod in versions.items():
            _certify(mod, doc, 20, client, tmp / f"warm_{name}")
        for r in range(a.repeat):
            for name, mod in versions.items():
                rep, dt = _certify(mod, doc, a.n, client, tmp / f"{name}_{r}")
                times[name].append(dt)
                reports[name] = rep
                _log(f"{name} run {r + 1}: {dt:.2f} s, {rep.n_ambiguous} flagged")
        moved = {}
        for name, mod in versions.items():
            saved = mod.state_matrix
            mod.state_matrix = _moved_state_matrix(mod, np.random.default_rng(1))
            try:
                moved[name], _ = _certify(mod, doc, a.n, client, tmp / f"{name}_moved")
            finally:
                mod.state_matrix = saved
    rows = []
    for name in versions:
        rep = reports[name]
        rows.append({"version": name, "seconds": min(times[name]), "runs": times[name],
                     "per_pose_ms": 1e3 * min(times[name]) / len(rep.records), "poses": len(rep.records),
                     "flagged": rep.n_ambiguous, "zeta_changed_by_rounding": _zeta_changes(rep, moved[name])})
    _log(f"load average at end: {os.getloadavg()}")
    print(f"\n### certify of {PROBLEM.name} over {a.n} poses of 'limits' (before: {rev})\n")
    print("| version | s (fastest) | ms/pose | flagged ambiguous_pairing | ζ changed by 1e-15 moves |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['version']} | {r['seconds']:.2f} | {r['per_pose_ms']:.2f} | {r['flagged']} / {r['poses']} | "
              f"{r['zeta_changed_by_rounding']} / {r['poses']} |")
    print(f"\nafter / before time: {rows[1]['seconds'] / rows[0]['seconds']:.2f}")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps({"problem": PROBLEM.name, "n": a.n, "before": rev, "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
