"""``impedance-synth sweep`` and ``impedance-synth certify``: thin layers over `sweep` and `certify`.

``certify`` takes H∞ results and damping and modal results alike (`impedance_synth.workflows.certify`).

Exit codes as for the other commands (see `impedance_synth.cli.app`): 0 success; 1 work that
could not be done or a certificate that does not hold; 2 a wrong spec, result, region or
option (the message names it; nothing is written); 3 a bug.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from impedance_synth.core.report import cell, fmt, fmt_vec, holds_tag, literal, new_table, status_cell, text

__all__ = ["register"]

_MAX_ROWS = 40


def _guard(call):
    """Run ``call``; a record locked by another run exits 1 (the command runs inside `guarded`)."""
    from impedance_synth.cli.common import fail
    from impedance_synth.workflows.parallel import RunLockedError

    try:
        return call()
    except RunLockedError as e:
        fail(str(e), 1)


def sweep(
    spec: Path = typer.Argument(..., help="YAML spec with a sweep: section"),
    out: Path = typer.Option(Path("results"), "-o", "--out", help="folder of the record, table and plots"),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="address of a running Dask scheduler "
                                            "(tcp://host:8786); default: a local cluster"),
    workers: Optional[int] = typer.Option(None, "--workers", min=1, help="worker processes of the local cluster "
                                          "(default: one per core)"),
    plots: bool = typer.Option(True, "--plots/--no-plots", help="draw the trade-off curves"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress bar and no table"),
) -> None:
    """Solve and verify every point of a sweep; resume where a stopped run left off.

    The record DIR/<name>.points.jsonl grows by one line per finished point; at the end
    DIR/<name>.sweep.csv and DIR/<name>.<parameter>.png are written.  Exit 0 when every
    point has a record (failed points included: see their status), 1 when a point
    could not be run (rerun to retry it).
    """
    from impedance_synth.cli.common import console, fail
    from impedance_synth.workflows.sweep import run_sweep

    res = _guard(lambda: run_sweep(spec, out, scheduler=scheduler, workers=workers, progress=not quiet,
                                   plots=plots))
    if not quiet:
        params = list(res.points[0].params) if res.points else []
        t = new_table(f"sweep {res.name}: {len(res.points)} points",
                      ("#", *params, "status", "γ bound", "worst H∞ norm", "max k", "max b", "verified"),
                      left={"status", "verified"})
        rows = res.rows()
        for r in rows[:_MAX_ROWS]:
            ks = [v for c, v in r.items() if c.startswith("k[") and v is not None]
            bs = [v for c, v in r.items() if c.startswith("b[") and v is not None]
            t.add_row(str(r["index"]), *[cell(r[p]) for p in params], status_cell(r["status"]),
                      cell(r.get("result.gamma")), cell(r.get("result.worst_hinf_norm")),
                      cell(max(ks) if ks else None), cell(max(bs) if bs else None), holds_tag(r["passed"]))
        if len(rows) > _MAX_ROWS:
            t.add_row("…", *["" for _ in params], f"{len(rows) - _MAX_ROWS} more rows in the table", "", "", "", "",
                      "")
        console.print(t)
    n_failed = len(res.failed)
    console.print(f"{res.computed} point(s) computed, {res.skipped} found finished, {n_failed} failed "
                  f"(status other than solved)")
    for f in res.failed[:10]:
        literal(console, f"  point {f['index']}: {f['status']}: {f['reason']}", wrap=False)
    if res.table is not None:
        literal(console, f"wrote {res.table}")
    for p in res.plots:
        literal(console, f"wrote {p}")
    if not res.complete:
        missing = sum(r is None for r in res.records)
        reasons = "; ".join(f"{x.reason}" for x in res.lost[:3])
        fail(f"{missing} point(s) could not be run ({reasons}); run the same command again to retry them", 1)


def certify(
    result: Path = typer.Argument(..., help="result JSON (impedance-synth solve)"),
    region: str = typer.Option("limits", "--region", help="limits | box:q1=lo..hi,q2=… | "
                               "ee:x=lo..hi,y=…,rz=lo..hi,frame=NAME | a YAML file (see the docs of impedance_synth.workflows.certify)"),
    n: int = typer.Option(1000, "-n", min=1, help="number of poses"),
    out: Path = typer.Option(Path("results"), "-o", "--out", help="folder of the record, table and report"),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="address of a running Dask scheduler"),
    workers: Optional[int] = typer.Option(None, "--workers", min=1, help="worker processes of the local cluster"),
    seed: int = typer.Option(0, "--seed", help="seed of the random poses"),
    grid: bool = typer.Option(False, "--grid", help="a regular grid instead of random poses"),
    gamma: Optional[float] = typer.Option(None, "--gamma", help="check the H∞ norms against this γ instead of "
                                          "the result's"),
    min_damping_ratio: Optional[float] = typer.Option(None, "--min-damping-ratio",
                                                      help="fail poses with a less damped closed-loop pole"),
    near_singular: float = typer.Option(1e3, "--near-singular", help="list poses whose J_c has a larger "
                                        "condition number"),
    chunk: int = typer.Option(250, "--chunk", min=1, help="poses per task and per line of the record"),
    resynthesize: bool = typer.Option(False, "--resynthesize", help="add the worst failing poses to the spec "
                                      "and solve again until the sample passes"),
    max_rounds: int = typer.Option(5, "--max-rounds", min=1, help="most designs tried with --resynthesize"),
    add_per_round: int = typer.Option(3, "--add-per-round", min=1, help="poses added per round"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress bar"),
    xi_tol: Optional[float] = typer.Option(None, "--xi-tol", help="damping and modal designs: the largest "
                                           "deviation of ζ from ξ (either sign) that passes (default 0.1; inf: only --min-damping-ratio)"),
    xi: Optional[float] = typer.Option(None, "--xi", help="damping and modal designs: one reference damping "
                                       "ratio for every mode instead of the design's ξ (or a modal result's ζ)"),
) -> None:
    """Check a design at N poses of a workspace region.

    H∞ designs: passivity, stability, H∞ norm vs γ, damping.  Damping (Coleman) and modal
    (Saldarriaga) designs: the damping ratio ζ and natural frequency ω_n of every mode of the
    closed loop with the design's fixed gains, against ξ within --xi-tol.  Exit 0 when every
    pose passes, 1 when some do not (the report names the worst), 2 on a wrong result,
    region or option.
    """
    from impedance_synth.cli.common import console
    from impedance_synth.workflows.certify import ModesReport
    from impedance_synth.workflows.certify import certify as run

    rep = _guard(lambda: run(result, region, n, out_dir=out, seed=seed, grid=grid, gamma=gamma,
                             near_singular=near_singular, min_damping_ratio=min_damping_ratio, chunk=chunk,
                             resynthesize=resynthesize, max_rounds=max_rounds, add_per_round=add_per_round,
                             scheduler=scheduler, workers=workers, progress=not quiet, xi=xi, xi_tol=xi_tol))
    if isinstance(rep, ModesReport):
        _print_modes(rep)
        return
    labels = rep.design.get("labels") or []
    if len(rep.rounds) > 1:
        t = new_table("cutting-plane rounds", ("round", "poses in spec", "failing", "k", "b"), left={"k", "b"})
        for r in rep.rounds:
            t.add_row(str(r["round"]), str(r["n_poses_in_spec"]), str(r["n_fail"]),
                      text(fmt_vec(r["k"], brackets=False)), text(fmt_vec(r["b"], brackets=False)))
        console.print(t)
    bad = rep.failing
    if bad:
        t = new_table(f"poses that do not pass ({len(bad)}; worst first)",
                      ("#", "status", "q (rad)", "H∞ norm / γ", "min ζ", "cond J_c", "reason"),
                      left={"status", "q (rad)", "reason"})
        for r in bad[:15]:
            # a null ratio of a linearised pose, or a null condition number of a singular one, is infinite
            ratio = float("inf") if r["status"] == "fail" and r.get("ratio") is None else r.get("ratio")
            cond = float("inf") if r["status"] == "singular" and r.get("cond_Jc") is None else r.get("cond_Jc")
            t.add_row(str(r["index"]), text(r["status"]), text(fmt_vec(r.get("q"), 3)), cell(ratio),
                      cell(r.get("min_damping_ratio")), cell(cond), text(r.get("reason", "")))
        console.print(t)
    literal(console, rep.summary(), wrap=False)
    if labels:
        literal(console, "gains: " + ", ".join(
            f"{lab}: k {fmt(k)}, b {fmt(b)}" for lab, k, b in zip(labels, rep.rounds[-1]["k"], rep.rounds[-1]["b"])),
            wrap=False)
    _finish(rep, ("table", "map", "report", "design"), "the design does not hold at every sampled pose",
            "the design holds at every sampled pose")


def _print_modes(rep) -> None:
    """The outcome of certifying a damping or modal design; exits 1 unless it holds everywhere."""
    from impedance_synth.cli.common import console

    bad = rep.failing
    if bad:
        t = new_table(f"poses that do not pass ({len(bad)}; worst first)",
                      ("#", "status", "q (rad)", "max |ζ − ξ|", "min ζ", "ω_n (rad/s)", "reason"),
                      left={"status", "q (rad)", "ω_n (rad/s)", "reason"})
        for r in bad[:15]:
            span = (f"{fmt(r['omega_min'])}..{fmt(r['omega_max'])}" if r.get("omega_min") is not None else "")
            t.add_row(str(r["index"]), text(r["status"]), text(fmt_vec(r.get("q"), 3)),
                      cell(r.get("max_zeta_error")), cell(r.get("min_damping_ratio")), text(span),
                      text(r.get("reason", "")))
        console.print(t)
    literal(console, rep.summary(), wrap=False)
    _finish(rep, ("table", "map", "report"),
            "the damping ratios drift beyond the tolerance (or a mode is unstable) at some sampled pose",
            "the damping ratios hold within the tolerance at every sampled pose")


def _finish(rep, files: tuple[str, ...], failed: str, held: str) -> None:
    """The end of a certify printout: the files written, then exit 1 for lost chunks or a failure."""
    from impedance_synth.cli.common import console, fail

    for key in files:
        if rep.files.get(key):
            literal(console, f"wrote {rep.files[key]}")
    if rep.lost:
        fail(f"{len(rep.lost)} chunk(s) of poses could not be run; run the same command again to retry them", 1)
    if not rep.passed:
        fail(failed, 1)
    console.print(f"[green]{held}[/]")


def register(app: typer.Typer) -> None:
    """Add ``sweep`` and ``certify`` to the command line."""
    app.command("sweep")(sweep)
    app.command("certify")(certify)
