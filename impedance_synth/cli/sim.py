"""``impedance-synth simulate`` and ``impedance-synth compare``: the simulation on the command line.

Exit codes as for the other commands: 0 every required check holds; 1 a
check fails (energy balance, L2 gain above γ, a diverging simulation); 2 a
wrong spec, result or scenario (the message names the field).

Without a disturbance (no ``-s/--scenario`` and no ``simulation.disturbance``)
a run at rest gets the default disturbance of `impedance_synth.workflows.scenario`: one
step per coordinate of z_d (hinf), of the joints or task coordinates
(damping), or of the frame position (modal), each the force or torque of a
1 cm / 0.01 rad static deflection under the design's stiffness; one console
line says what it is and the ``.sim.json`` records it under
``settings.disturbance.default``.  ``compare`` sizes it by the first design and
applies the same F_d(t) to every design with the same coordinates.  A run that
nothing excites says so instead of reporting its checks as measured.  The
control rate is, in this order, ``--control-rate``, the scenario's, the spec's
``simulation.control_rate``, its ``synthesis.control_rate``, or 1 kHz; one line
names the one used.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from impedance_synth.core.report import MISSING, cell, fmt, literal, new_table, pct, text, verdict

__all__ = ["register"]


def _overrides(duration, control_rate, physics_dt, integrator, damping, xi, online, delay_samples=None) -> dict:
    """The scenario fields set on the command line (None: not given)."""
    out = {"duration": duration, "control_rate": control_rate, "physics_dt": physics_dt,
           "integrator": integrator, "damping": damping, "xi": xi, "delay_samples": delay_samples}
    if online:
        out["online"] = True
    return {k: v for k, v in out.items() if v is not None}


def _scenario(path: Optional[Path]) -> dict:
    from impedance_synth.workflows.scenario_spec import load_scenario

    return {} if path is None else load_scenario(path)


def _interval(p) -> str:
    end = "∞" if p["end"] is None else fmt(p["end"], 3)
    return f"[{fmt(p['start'], 3)}, {end}) s"


def setup_lines(res, scenario: Optional[Path] = None) -> list[str]:
    """What drives the run and at which rate, one line each: the default disturbance and the control rate."""
    st = res.settings
    lines = []
    d = st.get("disturbance") or {}
    rec = d.get("default")
    if rec is not None:
        units = ["N" if u == "m" else "N·m" for u in rec["deflection_units"]]
        parts = []
        for p in d["pulses"]:
            i = next(j for j, v in enumerate(p["value"]) if v != 0.0)
            parts.append(f"{rec['labels'][i]} {fmt(p['value'][i])} {units[i]} on {_interval(p)}")
        defl = " / ".join(sorted({f"{fmt(x)} {u}" for x, u in zip(rec["deflection"], rec["deflection_units"])}))
        sized = "" if rec.get("from") in (None, st.get("design", {}).get("name")) else f" (sized by {rec['from']})"
        lines.append(f"default disturbance (no -s/--scenario, no simulation.disturbance): one step per coordinate "
                     f"of {rec['coordinates']}, each a static deflection of {defl} under the design's stiffness"
                     f"{sized}: " + ", ".join(parts)
                     + (f"; not excitable: {', '.join(rec['unexcitable'])}" if rec["unexcitable"] else "")
                     + ("; the duration is shorter than the responses need: they may overlap" if rec["overlap"]
                        else ""))
    src = st.get("control_rate_source", "default")
    if src == "scenario" and scenario is not None:
        src = f"scenario {scenario}"
    n = st.get("delay_samples", 0)
    late = (f", torque applied {n} control period{'s' if n != 1 else ''} after it is computed "
            f"({st.get('delay_samples_source', 'default')})") if n else ""
    lines.append(f"control rate {fmt(st['control_rate_hz'])} Hz ({src}){late}")
    return lines


def _tag(c) -> str:
    if not c.holds and c.name == "excitation":
        return "[yellow]none[/]"
    if not c.holds and c.detail.startswith("not measured"):
        return "[yellow]not measured[/]"
    return verdict(c.holds, c.required)


def excitation_warning(res) -> Optional[str]:
    """The warning of a run that nothing excites, or None."""
    if res.excited:
        return None
    return (f"{res.name}: no excitation (F_d ≡ 0, at rest at the reference): the L2 gain, overshoot and settling "
            "time are not measured and the energy balance holds trivially; give a disturbance with -s/--scenario")


def print_sim(res, console) -> None:
    """The checks and the per-coordinate metrics of one run, as rich tables."""
    t = new_table(f"simulation {res.name}", ())
    t.add_column("check")
    t.add_column("result")
    t.add_column("detail", overflow="fold")
    for c in res.checks:
        t.add_row(text(c.name), _tag(c), text(c.detail))
    console.print(t)
    m = res.metrics.get("coordinates", {})
    if m:
        t2 = new_table(f"response ({m['which']} − reference)",
                       ("coordinate", "peak", "rms", "overshoot %", "settling s", "final"), left={"coordinate"})
        for i, lab in enumerate(m["labels"]):
            t2.add_row(text(lab), cell(m["peak"][i]), cell(m["rms"][i]), pct(m["overshoot"][i]),
                       cell(m["settling_time"][i], 3), cell(m["final_deviation"][i]))
        console.print(t2)
    g = res.metrics.get("l2_gain")
    if g and g.get("measured") is None:
        literal(console, f"L2 gain ‖y‖₂/‖F_d‖₂ {g.get('not_measured', 'not measured')}   "
                         f"linear H∞ norm at q* {fmt(g['hinf_norm'])}   γ {fmt(g['gamma'])}")
    elif g:
        literal(console, f"L2 gain ‖y‖₂/‖F_d‖₂ = {fmt(g['measured'])}   linear prediction "
                         f"{fmt(g['linear_prediction'])}   linear H∞ norm at q* {fmt(g['hinf_norm'])}   "
                         f"γ {fmt(g['gamma'])}")
    sm = res.metrics.get("self_motion")
    if sm:
        literal(console, f"self-motion: max null-space drift ‖(I − J⁺J)(q − q_d)‖ {fmt(sm['max_nullspace_drift'])} rad, "
                         f"final {fmt(sm['final_nullspace_drift'])} rad; max joint deviation "
                         f"{fmt(sm['max_joint_deviation'])} rad")
    literal(console, f"peak torque {fmt(res.metrics['peak_torque']['max'])} N·m;  "
                     f"simulated {res.t[-1]:.3g} s in {res.wall_time:.3g} s of wall time")


def _compare_table(results, console) -> None:
    t = new_table("comparison on one disturbance", ("design", "coordinate", "peak", "rms", "overshoot %",
                                                    "settling s"), left={"design", "coordinate"})
    for r in results:
        m = r.metrics["coordinates"]
        for i, lab in enumerate(m["labels"]):
            t.add_row(text(r.name) if i == 0 else "", text(lab), cell(m["peak"][i]), cell(m["rms"][i]),
                      pct(m["overshoot"][i]), cell(m["settling_time"][i], 3))
    console.print(t)
    t2 = new_table(None, ("design", "L2 gain", "linear H∞", "γ", "peak torque N·m", "energy balance", "passed"),
                   left={"design"})
    for r in results:
        g = r.metrics.get("l2_gain") or {}
        e = next((c for c in r.checks if c.name.startswith("energy balance")), None)
        t2.add_row(text(r.name), cell(g.get("measured")), cell(g.get("hinf_norm")), cell(g.get("gamma")),
                   cell(r.metrics["peak_torque"]["max"]), MISSING if e is None else ("ok" if e.holds else "FAIL"),
                   ("yes" if r.excited else "yes, [yellow]not excited[/]") if r.passed else "[red]no[/]")
    console.print(t2)


#: The variants of ``compare`` per method, and the scenario field each sets.
_VARIANTS = {"hinf": ("naive", "prescribed"), "modal": ("complete", "classical")}
_VARIANT_FIELD = {"hinf": "damping", "modal": "mapping"}


def register(app: typer.Typer) -> None:
    """Add the ``simulate`` and ``compare`` commands to the CLI ``app``."""
    from impedance_synth.cli.common import console, fail, warn  # every command of the app runs inside cli.guarded

    @app.command()
    def simulate(
        source: Path = typer.Argument(..., help="YAML spec (designed here) or JSON result (its gains are used)"),
        out: Path = typer.Option(Path("results"), "-o", "--out", help="folder for <name>.sim.json, .sim.npz, PNGs"),
        scenario: Optional[Path] = typer.Option(None, "--scenario", "-s",
                                                help="scenario YAML (overrides the spec's simulation: section)"),
        duration: Optional[float] = typer.Option(None, help="simulated time, s"),
        control_rate: Optional[float] = typer.Option(None, help="control rate, Hz"),
        delay_samples: Optional[int] = typer.Option(
            None, help="samples of computational delay: the torque of tick k is applied over period k + N "
                       "(default: the spec's synthesis.delay_samples, else 0)"),
        physics_dt: Optional[float] = typer.Option(None, help="MuJoCo step, s"),
        integrator: Optional[str] = typer.Option(None, help="RK4, Euler, implicit or implicitfast"),
        damping: Optional[str] = typer.Option(None, help="hinf designs: design, naive or prescribed"),
        xi: Optional[float] = typer.Option(None, help="damping ratio of the naive/prescribed damping"),
        online: bool = typer.Option(False, "--online", help="damping designs: recompute D at the current pose"),
        plots: bool = typer.Option(True, "--plots/--no-plots", help="write PNG figures"),
        quiet: bool = typer.Option(False, "-q", "--quiet", help="print only the paths written"),
    ) -> None:
        """Simulate a design under a disturbance in MuJoCo; check energy balance and the L2 gain.

        Without -s/--scenario and without a simulation.disturbance in the spec, a run at rest gets the
        default disturbance: one step per coordinate of z_d (hinf), of the joints or task coordinates
        (damping) or of the frame position (modal), in turn, each the force (N) or torque (N·m) that
        deflects its coordinate by 1 cm or 0.01 rad under the design's stiffness, held until the slowest
        mode has settled (and the run as long as the steps need, unless --duration is given).  The control
        rate is --control-rate, else the scenario's, else the spec's synthesis.control_rate, else 1 kHz;
        the torque is applied --delay-samples control periods after it is computed, else the scenario's,
        else the spec's synthesis.delay_samples, else at once.  A run that grows without bound exits 1.
        """

        from impedance_synth.workflows.scenario import run_file

        res = run_file(source, _scenario(scenario),
                       overrides=_overrides(duration, control_rate, physics_dt, integrator, damping, xi, online,
                                            delay_samples))
        paths = res.save(out, plots=plots)
        if not quiet:
            for line in setup_lines(res, scenario):
                literal(console, line)
            print_sim(res, console)
        warning = excitation_warning(res)
        if warning:
            warn(warning)
        for p in paths.values():
            literal(console, f"wrote {p}")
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
        """Run several designs on one disturbance; one table of metrics and overlaid plots.

        Without -s/--scenario, the default disturbance of `simulate` is sized by the first design and the
        same F_d(t) is applied to every design with the same disturbance coordinates.
        """
        from impedance_synth.core.jsonio import write_json

        wanted = [v.strip() for v in variants.split(",") if v.strip()]

        from impedance_synth.workflows.scenario import run_design
        from impedance_synth.workflows.scenario_designs import load_design

        known = {v for vs in _VARIANTS.values() for v in vs} | {"design"}
        bad = [v for v in wanted if v not in known]
        if bad or not wanted:
            from impedance_synth.core.errors import SpecError

            raise SpecError(f"--variants: expected {', '.join(sorted(known))}, got {', '.join(bad) or 'nothing'}")
        layer = _scenario(scenario)
        over = _overrides(duration, control_rate, None, None, None, xi, False)
        results = []
        default = None  # the first default disturbance, applied to the designs after it
        for src in sources:
            d = load_design(src)
            field, own = _VARIANT_FIELD.get(d.method), _VARIANTS.get(d.method, ())
            mine = [v for v in wanted if v == "design" or v in own] or ["design"]
            for v in mine:
                name = d.name if v == "design" else f"{d.name}.{v}"
                r = run_design(d, layer, overrides={**over, field: v} if field else over, name=name,
                               default_disturbance=default)
                rec = (r.settings.get("disturbance") or {}).get("default")
                if default is None and rec is not None:
                    default = {"pulses": r.settings["disturbance"]["pulses"], "record": rec}
                results.append(r)
        for r in results:
            r.save(out, plots=False)
        shown = set()
        for r in results:
            for line in setup_lines(r, scenario):
                if line not in shown:
                    shown.add(line)
                    literal(console, f"{r.name}: {line}")
        _compare_table(results, console)
        for r in results:
            warning = excitation_warning(r)
            if warning:
                warn(warning)
        doc = {"kind": "comparison", "runs": [r.to_dict() for r in results]}
        literal(console, f"wrote {write_json(out / 'compare.json', doc)}")
        if plots:
            import matplotlib.pyplot as plt

            from impedance_synth.plotting.sim import plot_compare

            if len({tuple(r.deviation()[1]) for r in results}) == 1:
                fig = plot_compare(results)
                p = out / "compare.png"
                fig.savefig(p, dpi=110)
                plt.close(fig)
                literal(console, f"wrote {p}")
            else:
                console.print("the designs have different coordinates: no overlaid plot")
        if not all(r.passed for r in results):
            fail("a check on a trajectory fails: " + ", ".join(r.name for r in results if not r.passed), 1)
