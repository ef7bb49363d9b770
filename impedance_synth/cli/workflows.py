"""``impedance-synth sweep`` and ``impedance-synth certify``: thin layers over `sweep` and `certify`.

Exit codes as for the other commands (see `impedance_synth.cli.app`): 0 success; 1 work that
could not be done or a certificate that does not hold; 2 a wrong spec, result, region or
option (the message names it; nothing is written); 3 a bug.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape

__all__ = ["register"]

_MAX_ROWS = 40


def _fmt(x, digits: int = 4) -> str:
    if x is None:
        return "—"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def _cell(x, digits: int = 4) -> str:
    """`_fmt` for a table cell: the text is shown literally, not read as rich markup."""
    return escape(_fmt(x, digits))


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
    from rich.table import Table

    from impedance_synth.cli.common import console, fail
    from impedance_synth.workflows.sweep import run_sweep

    res = _guard(lambda: run_sweep(spec, out, scheduler=scheduler, workers=workers, progress=not quiet,
                                   plots=plots))
    if not quiet:
        params = list(res.points[0].params) if res.points else []
        t = Table(title=f"sweep {escape(res.name)}: {len(res.points)} points")
        t.add_column("#", justify="right")
        for p in params:
            t.add_column(escape(p), justify="right")
        t.add_column("status")
        t.add_column("γ bound", justify="right")
        t.add_column("worst H∞ norm", justify="right")
        t.add_column("max k", justify="right")
        t.add_column("max b", justify="right")
        t.add_column("verified")
        rows = res.rows()
        for r in rows[:_MAX_ROWS]:
            ks = [v for c, v in r.items() if c.startswith("k[") and v is not None]
            bs = [v for c, v in r.items() if c.startswith("b[") and v is not None]
            ver = "—" if r["passed"] is None else ("[green]yes[/]" if r["passed"] else "[red]NO[/]")
            st = escape(str(r["status"]))
            st = st if r["status"] == "solved" else f"[red]{st}[/]"
            t.add_row(str(r["index"]), *[_cell(r[p]) for p in params], st, _cell(r.get("result.gamma")),
                      _cell(r.get("result.worst_hinf_norm")), _cell(max(ks) if ks else None),
                      _cell(max(bs) if bs else None), ver)
        if len(rows) > _MAX_ROWS:
            t.add_row("…", *["" for _ in params], f"{len(rows) - _MAX_ROWS} more rows in the table", "", "", "", "",
                      "")
        console.print(t)
    n_failed = len(res.failed)
    console.print(f"{res.computed} point(s) computed, {res.skipped} found finished, {n_failed} failed "
                  f"(status other than solved)")
    for f in res.failed[:10]:
        console.print(f"  point {f['index']}: {f['status']}: {f['reason']}", highlight=False, markup=False,
                      soft_wrap=True)
    if res.table is not None:
        console.print(f"wrote {escape(str(res.table))}")
    for p in res.plots:
        console.print(f"wrote {escape(str(p))}")
    if not res.complete:
        missing = sum(r is None for r in res.records)
        reasons = "; ".join(f"{x.reason}" for x in res.lost[:3])
        fail(f"{missing} point(s) could not be run ({reasons}); run the same command again to retry them", 1)


def certify(
    result: Path = typer.Argument(..., help="result JSON (impedance-synth solve)"),
    region: str = typer.Option("limits", "--region", help="limits | box:q1=lo..hi,q2=… | "
                               "ee:x=lo..hi,y=…,frame=NAME | a YAML file (see the docs of impedance_synth.workflows.certify)"),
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
) -> None:
    """Check a design at N poses of a workspace region: passivity, stability, H∞ norm vs γ, damping.

    Exit 0 when every pose passes, 1 when some do not (the report names the worst), 2 on
    a wrong result, region or option.
    """
    from rich.table import Table

    from impedance_synth.workflows.certify import certify as run

    from impedance_synth.cli.common import console, fail

    rep = _guard(lambda: run(result, region, n, out_dir=out, seed=seed, grid=grid, gamma=gamma,
                             near_singular=near_singular, min_damping_ratio=min_damping_ratio, chunk=chunk,
                             resynthesize=resynthesize, max_rounds=max_rounds, add_per_round=add_per_round,
                             scheduler=scheduler, workers=workers, progress=not quiet))
    labels = rep.design.get("labels") or []
    if len(rep.rounds) > 1:
        t = Table(title="cutting-plane rounds")
        t.add_column("round", justify="right")
        t.add_column("poses in spec", justify="right")
        t.add_column("failing", justify="right")
        t.add_column("k")
        t.add_column("b")
        for r in rep.rounds:
            t.add_row(str(r["round"]), str(r["n_poses_in_spec"]), str(r["n_fail"]),
                      escape(", ".join(_fmt(v) for v in r["k"])), escape(", ".join(_fmt(v) for v in r["b"])))
        console.print(t)
    bad = rep.failing
    if bad:
        t = Table(title=f"poses that do not pass ({len(bad)}; worst first)")
        t.add_column("#", justify="right")
        t.add_column("status")
        t.add_column("q (rad)")
        t.add_column("H∞ norm / γ", justify="right")
        t.add_column("min ζ", justify="right")
        t.add_column("cond J_c", justify="right")
        t.add_column("reason")
        for r in bad[:15]:
            lin = r["status"] == "fail"  # linearised: a null norm is an infinite one
            t.add_row(str(r["index"]), escape(r["status"]),
                      escape("[" + ", ".join(f"{v:.3g}" for v in r.get("q") or []) + "]"),
                      "∞" if lin and r.get("ratio") is None else _cell(r.get("ratio")),
                      _cell(r.get("min_damping_ratio")), "∞" if r["status"] == "singular" and r.get("cond_Jc") is None
                      else _cell(r.get("cond_Jc")), escape(str(r.get("reason", ""))))
        console.print(t)
    console.print(rep.summary(), highlight=False, markup=False, soft_wrap=True)
    if labels:
        console.print("gains: " + ", ".join(
            f"{lab}: k {_fmt(k)}, b {_fmt(b)}" for lab, k, b in zip(labels, rep.rounds[-1]["k"], rep.rounds[-1]["b"])),
            highlight=False, markup=False, soft_wrap=True)
    for key in ("table", "map", "report", "design"):
        if rep.files.get(key):
            console.print(f"wrote {escape(str(rep.files[key]))}")
    if rep.lost:
        fail(f"{len(rep.lost)} chunk(s) of poses could not be run; run the same command again to retry them", 1)
    if not rep.passed:
        fail("the design does not hold at every sampled pose", 1)
    console.print("[green]the design holds at every sampled pose[/]")


def register(app: typer.Typer) -> None:
    """Add ``sweep`` and ``certify`` to the command line."""
    app.command("sweep")(sweep)
    app.command("certify")(certify)
