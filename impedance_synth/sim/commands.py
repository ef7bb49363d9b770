"""``impedance-synth simulate`` and ``impedance-synth compare``: the simulation on the command line.

Exit codes as for the other commands: 0 every required check holds; 1 a
check fails (energy balance, L2 gain above γ, a diverging simulation); 2 a
wrong spec, result or scenario (the message names the field).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import typer

__all__ = ["register"]


def _fmt(x, digits: int = 4) -> str:
    if x is None:
        return "—"
    if isinstance(x, float) and not math.isfinite(x):
        return "—"
    return f"{x:.{digits}g}"


def _pct(x) -> str:
    return "—" if x is None else _fmt(100 * x, 3)


def _overrides(duration, control_rate, physics_dt, integrator, damping, xi, online) -> dict:
    out = {"duration": duration, "control_rate": control_rate, "physics_dt": physics_dt,
           "integrator": integrator, "damping": damping, "xi": xi}
    if online:
        out["online"] = True
    return {k: v for k, v in out.items() if v is not None}


def _scenario(path: Optional[Path]) -> dict:
    from .spec import load_scenario

    return {} if path is None else load_scenario(path)


def print_sim(res, console) -> None:
    """The checks and the per-coordinate metrics of one run, as rich tables."""
    from rich.table import Table

    t = Table(title=f"simulation {res.name}")
    t.add_column("check")
    t.add_column("result")
    t.add_column("detail", overflow="fold")
    for c in res.checks:
        tag = ("[green]ok[/]" if c.holds else "[red]FAIL[/]") if c.required else ("info: yes" if c.holds else "info: no")
        t.add_row(c.name, tag, c.detail)
    console.print(t)
    m = res.metrics.get("coordinates", {})
    if m:
        t2 = Table(title=f"response ({m['which']} − reference)")
        for col in ("coordinate", "peak", "rms", "overshoot %", "settling s", "final"):
            t2.add_column(col, justify="right" if col != "coordinate" else "left")
        for i, lab in enumerate(m["labels"]):
            t2.add_row(lab, _fmt(m["peak"][i]), _fmt(m["rms"][i]), _pct(m["overshoot"][i]),
                       _fmt(m["settling_time"][i], 3), _fmt(m["final_deviation"][i]))
        console.print(t2)
    g = res.metrics.get("l2_gain")
    if g:
        console.print(f"L2 gain ‖y‖₂/‖F_d‖₂ = {_fmt(g['measured'])}   linear prediction {_fmt(g['linear_prediction'])}"
                      f"   linear H∞ norm at q* {_fmt(g['hinf_norm'])}   γ {_fmt(g['gamma'])}")
    console.print(f"peak torque {_fmt(res.metrics['peak_torque']['max'])} N·m;  "
                  f"simulated {res.t[-1]:.3g} s in {res.wall_time:.3g} s of wall time")


def _compare_table(results, console) -> None:
    from rich.table import Table

    t = Table(title="comparison on one disturbance")
    for col in ("design", "coordinate", "peak", "rms", "overshoot %", "settling s"):
        t.add_column(col, justify="left" if col in ("design", "coordinate") else "right")
    for r in results:
        m = r.metrics["coordinates"]
        for i, lab in enumerate(m["labels"]):
            t.add_row(r.name if i == 0 else "", lab, _fmt(m["peak"][i]), _fmt(m["rms"][i]),
                      _pct(m["overshoot"][i]), _fmt(m["settling_time"][i], 3))
    console.print(t)
    t2 = Table()
    for col in ("design", "L2 gain", "linear H∞", "γ", "peak torque N·m", "energy balance", "passed"):
        t2.add_column(col, justify="left" if col == "design" else "right")
    for r in results:
        g = r.metrics.get("l2_gain") or {}
        e = next((c for c in r.checks if c.name.startswith("energy balance")), None)
        t2.add_row(r.name, _fmt(g.get("measured")), _fmt(g.get("hinf_norm")), _fmt(g.get("gamma")),
                   _fmt(r.metrics["peak_torque"]["max"]), "—" if e is None else ("ok" if e.holds else "FAIL"),
                   "yes" if r.passed else "[red]no[/]")
    console.print(t2)


#: The variants of ``compare`` per method, and the scenario field each sets.
_VARIANTS = {"hinf": ("naive", "prescribed"), "modal": ("complete", "classical")}
_VARIANT_FIELD = {"hinf": "damping", "modal": "mapping"}


def register(app: typer.Typer) -> None:
    """Add the ``simulate`` and ``compare`` commands to the CLI ``app``."""
    from ..cli import console, fail, guarded

    @app.command()
    def simulate(
        source: Path = typer.Argument(..., help="YAML spec (designed here) or JSON result (its gains are used)"),
        out: Path = typer.Option(Path("results"), "-o", "--out", help="folder for <name>.sim.json, .sim.npz, PNGs"),
        scenario: Optional[Path] = typer.Option(None, "--scenario", "-s",
                                                help="scenario YAML (overrides the spec's simulation: section)"),
        duration: Optional[float] = typer.Option(None, help="simulated time, s"),
        control_rate: Optional[float] = typer.Option(None, help="control rate, Hz"),
        physics_dt: Optional[float] = typer.Option(None, help="MuJoCo step, s"),
        integrator: Optional[str] = typer.Option(None, help="RK4, Euler, implicit or implicitfast"),
        damping: Optional[str] = typer.Option(None, help="hinf designs: design, naive or prescribed"),
        xi: Optional[float] = typer.Option(None, help="damping ratio of the naive/prescribed damping"),
        online: bool = typer.Option(False, "--online", help="damping designs: recompute D at the current pose"),
        plots: bool = typer.Option(True, "--plots/--no-plots", help="write PNG figures"),
        quiet: bool = typer.Option(False, "-q", "--quiet", help="print only the paths written"),
    ) -> None:
        """Simulate a design under a disturbance in MuJoCo; check energy balance and the L2 gain."""

        def call():
            from .spec import run_file

            layer = {**_scenario(scenario), **_overrides(duration, control_rate, physics_dt, integrator,
                                                          damping, xi, online)}
            return run_file(source, layer)

        res = guarded(call)
        paths = res.save(out, plots=plots)
        if not quiet:
            print_sim(res, console)
        for p in paths.values():
            console.print(f"wrote {p}")
        if not res.passed:
            failed = ", ".join(c.name for c in res.checks if c.required and not c.holds)
            fail(f"a check on the trajectory fails: {failed}", 1)

    @app.command()
    def compare(
        sources: list[Path] = typer.Argument(..., help="specs or results to run on the same scenario"),
        out: Path = typer.Option(Path("results"), "-o", "--out", help="folder for the runs and compare.* files"),
        scenario: Optional[Path] = typer.Option(None, "--scenario", "-s", help="scenario YAML used for every design"),
        variants: str = typer.Option("design", help="comma-separated variants: design; for hinf designs naive, "
                                                     "prescribed (damping); for modal designs complete, "
                                                     "classical (mapping)"),
        xi: Optional[float] = typer.Option(None, help="damping ratio of the naive/prescribed variants"),
        duration: Optional[float] = typer.Option(None, help="simulated time, s"),
        control_rate: Optional[float] = typer.Option(None, help="control rate, Hz"),
        plots: bool = typer.Option(True, "--plots/--no-plots", help="write PNG figures"),
    ) -> None:
        """Run several designs on one disturbance; one table of metrics and overlaid plots."""
        from ..results import write_json

        wanted = [v.strip() for v in variants.split(",") if v.strip()]

        def call():
            from .spec import load_design, run_design

            known = {v for vs in _VARIANTS.values() for v in vs} | {"design"}
            bad = [v for v in wanted if v not in known]
            if bad or not wanted:
                from ..exceptions import SpecError

                raise SpecError(f"--variants: expected {', '.join(sorted(known))}, got {', '.join(bad) or 'nothing'}")
            layer = {**_scenario(scenario), **_overrides(duration, control_rate, None, None, None, xi, False)}
            runs = []
            for src in sources:
                d = load_design(src)
                field, own = _VARIANT_FIELD.get(d.method), _VARIANTS.get(d.method, ())
                mine = [v for v in wanted if v == "design" or v in own] or ["design"]
                for v in mine:
                    name = d.name if v == "design" else f"{d.name}.{v}"
                    runs.append(run_design(d, {**layer, field: v} if field else layer, name=name))
            return runs

        results = guarded(call)
        for r in results:
            r.save(out, plots=False)
        _compare_table(results, console)
        doc = {"kind": "comparison", "runs": [r.to_dict() for r in results]}
        console.print(f"wrote {write_json(out / 'compare.json', doc)}")
        if plots:
            import matplotlib.pyplot as plt

            from ..plots_sim import plot_compare

            if len({tuple(r.deviation()[1]) for r in results}) == 1:
                fig = plot_compare(results)
                p = out / "compare.png"
                fig.savefig(p, dpi=110)
                plt.close(fig)
                console.print(f"wrote {p}")
            else:
                console.print("the designs have different coordinates: no overlaid plot")
        if not all(r.passed for r in results):
            fail("a check on a trajectory fails: " + ", ".join(r.name for r in results if not r.passed), 1)
