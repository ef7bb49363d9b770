"""Running a design under a scenario: the default disturbance, the control rate, the run.

The scenario's fields are those of `impedance_synth.workflows.scenario_spec`; the robot,
controller and reference a design becomes are those of `impedance_synth.workflows.scenario_designs`.

**No silent experiment.**  A run for which neither the scenario nor the spec's
``simulation:`` section gives a ``disturbance``, that starts at rest at the
reference (no ``q0``/``qd0`` away from it) and tracks no moving reference (a
``reference: circle`` is an experiment of its own) gets the default
disturbance of `impedance_synth.sim.disturbances.default_pulses`: one step per
coordinate, in turn, each the force or torque that deflects its coordinate by
1 cm or 0.01 rad under the design's stiffness.  The coordinates are those of
z_d for ``method: hinf`` (``disturbance.at``, or z_c for ``same``), the joints
(torques) for a ``method: damping`` design in joint space, its task coordinates
for ``space: task``, and the frame's position (a force at the frame) for
``method: modal``.  Without a ``duration`` the run lasts as long as the pulses
need.  It is recorded in the result's ``settings.disturbance.default`` and
``settings.scenario.disturbance``.  Where no such default exists (a coordinate
no spring holds, a stiffness that is not positive) the run is refused with a
`SpecError` that asks for a disturbance (``-s/--scenario``).  ``disturbance:
[]`` asks for a run without one; it is reported as not excited.

**Control rate.**  The first of: the ``overrides`` (``--control-rate``), the
scenario, the spec's ``simulation.control_rate``, the spec's
``synthesis.control_rate`` (the rate the design is for, method hinf), and
1000 Hz.  Which one applied is stored in ``settings.control_rate_source``.  The samples of
computational delay (the torque computed at tick k applied over period k + N) come the same
way: ``--delay-samples``, the scenario, the spec's ``simulation.delay_samples``, the spec's
``synthesis.delay_samples`` (the delay the design is certified for), and 0; stored in
``settings.delay_samples`` and ``settings.delay_samples_source``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from impedance_synth.core.errors import SpecError
from impedance_synth.workflows.scenario_designs import (Design, damping_parts, hinf_parts, load_design,
                                                        modal_parts, scenario_disturbance, vector_field)
from impedance_synth.workflows.scenario_spec import PulseSpec, check_fields_apply, merge_scenarios, parse_simulation

__all__ = ["run_design", "run_file", "resolve_control_rate", "resolve_delay", "DEFAULT_CONTROL_RATE"]

#: Control rate of a run when neither the command line, the scenario nor the spec gives one, Hz.
DEFAULT_CONTROL_RATE = 1000.0


def _spec_control_rate(design: Design) -> tuple[float | None, str]:
    """``synthesis.control_rate`` of the design's (validated) spec, Hz, and where it was read;
    None for methods without the field."""
    rate = getattr(getattr(design.spec, "synthesis", None), "control_rate", None)
    where = ("synthesis.control_rate of the result's spec" if design.doc is not None
             else "synthesis.control_rate of the spec")
    return (None if rate is None else float(rate)), where


def resolve_control_rate(design: Design, own: dict | None, scenario: dict | None,
                         overrides: dict | None) -> tuple[float, str]:
    """The control rate of a run, Hz, and where it comes from.

    The first that gives one of: ``overrides`` (the command line,
    ``"--control-rate"``), ``scenario`` (``"scenario"``), the spec's own
    ``simulation:`` section, the spec's ``synthesis.control_rate`` (the rate the
    design is for), and `DEFAULT_CONTROL_RATE` (``"default"``).
    """
    for layer, where in ((overrides, "--control-rate"), (scenario, "scenario"),
                         (own, "simulation.control_rate of the spec")):
        if layer and layer.get("control_rate") is not None:
            return layer["control_rate"], where
    rate, where = _spec_control_rate(design)
    if rate is not None:
        return rate, where
    return DEFAULT_CONTROL_RATE, "default"


def resolve_delay(design: Design, own: dict | None, scenario: dict | None,
                  overrides: dict | None) -> tuple[int, str]:
    """The samples of computational delay of a run and where they come from: ``overrides``
    (``"--delay-samples"``), ``scenario``, the spec's own ``simulation:`` section, the spec's
    ``synthesis.delay_samples`` (the delay the design is certified for), else 0 (``"default"``)."""
    for layer, where in ((overrides, "--delay-samples"), (scenario, "scenario"),
                         (own, "simulation.delay_samples of the spec")):
        if layer and layer.get("delay_samples") is not None:
            return int(layer["delay_samples"]), where
    n = getattr(getattr(design.spec, "synthesis", None), "delay_samples", None)
    if n is not None:
        return int(n), ("synthesis.delay_samples of the result's spec" if design.doc is not None
                        else "synthesis.delay_samples of the spec")
    return 0, "default"


def _default_coordinates(design: Design, robot, ctrl, q_star, h_d):
    """(coordinate map, J_c, K, B) of the default disturbance of a design: where it acts and which springs hold it."""
    if design.method == "hinf":
        return h_d, ctrl.h_c.jacobian(q_star), ctrl.K, ctrl.B
    if design.method == "modal":
        return ctrl.h_c, robot.frame_jacobian(q_star, ctrl.frame), ctrl.K_C, ctrl.C_C
    lin = ctrl.linear_feedback(q_star)
    if lin is None:  # pragma: no cover - every damping controller has a linear form
        raise SpecError(f"{design.name}: no default disturbance for this controller; "
                        "give a disturbance with -s/--scenario")
    h, KB = lin
    N = h.dim
    return h, h.jacobian(q_star), KB[:, :N], KB[:, N:]


def _default_disturbance(design: Design, robot, ctrl, q_star, h_d, duration: float | None, reuse: dict | None):
    """The default disturbance (`default_pulses`) of a design, or ``reuse``'s pulses for the same coordinates."""
    from impedance_synth.opspace.maps import JointCoordinates
    from impedance_synth.sim.disturbances import Pulse, TaskForce, default_pulses

    h, J_c, K, B = _default_coordinates(design, robot, ctrl, q_star, h_d)
    if reuse is not None and list(reuse["record"]["labels"]) == list(h.labels):
        pulses = [Pulse(p["value"], p["start"], math.inf if p["end"] is None else p["end"]) for p in reuse["pulses"]]
        record = dict(reuse["record"])  # its "from" names the design whose stiffness sized it
    else:
        try:
            pulses, record = default_pulses(robot.mass_matrix(q_star), J_c, K, B, h.jacobian(q_star), h.kinds,
                                            h.labels, duration=duration)
        except SpecError as e:
            raise SpecError(f"{design.name}: no default disturbance ({e}); "
                            "give a disturbance with -s/--scenario or a simulation: section") from None
        record["from"] = design.name
    if design.method == "hinf":
        record["coordinates"] = "z_d"
    elif design.method == "modal":
        record["coordinates"] = "frame position (a force at the frame)"
    else:
        record["coordinates"] = "joints (torques)" if isinstance(h, JointCoordinates) else "task coordinates"
    dist = TaskForce(h, pulses)
    dist.default = record
    return dist


def run_design(design: Design, scenario: dict | None = None, *, solver: str | None = None, name: str | None = None,
               overrides: dict | None = None, default_disturbance: dict | None = None):
    """Simulate a `Design` under a scenario (the spec's ``simulation:`` overridden by ``scenario``).

    Without a disturbance, at rest at the reference and with no moving
    reference, the run gets the default disturbance (module notes,
    `impedance_synth.sim.disturbances.default_pulses`).

    Parameters
    ----------
    design : Design
    scenario : dict, optional
        Scenario fields (a file's, or the caller's); override the spec's ``simulation:``.
    solver : str, optional
        Solver of a spec that is designed here.
    name : str, optional
        Name of the run (default the design's).
    overrides : dict, optional
        Fields set on the command line; override ``scenario`` (their ``control_rate`` is reported as
        ``--control-rate``).
    default_disturbance : dict, optional
        ``{"pulses": [...], "record": {...}}`` of an earlier run's default
        (``settings.disturbance`` of its result): reused when this design's
        default coordinates are the same, so that designs compared on a default
        disturbance meet the same F_d(t).

    Returns
    -------
    SimResult
        ``settings`` records the scenario as run, ``disturbance_source``
        (``"scenario"``, ``"default"`` or ``"none"``) and ``control_rate_source``.
    """
    from impedance_synth.sim.runner import simulate

    own = getattr(design.spec, "simulation", None)
    merged = merge_scenarios(own, scenario, overrides)
    sim = parse_simulation(merged, source="simulation")
    check_fields_apply(sim, design.method)
    rate, rate_source = resolve_control_rate(design, own, scenario, overrides)
    delay, delay_source = resolve_delay(design, own, scenario, overrides)
    sim = sim.model_copy(update={"control_rate": float(rate), "delay_samples": delay})
    perf, h_d = None, None
    if design.method == "hinf":
        robot, ctrl, perf, q_star, h_d = hinf_parts(design, sim, solver)
    elif design.method == "damping":
        robot, ctrl, q_star = damping_parts(design, sim)
    elif design.method == "modal":
        robot, ctrl, q_star = modal_parts(design, sim)
    else:  # pragma: no cover - load_design refuses other methods
        raise SpecError(f"method {design.method!r} cannot be simulated")
    n = robot.n
    q0 = q_star if sim.q0 is None else vector_field("q0", sim.q0, n)
    qd0 = None if sim.qd0 is None else vector_field("qd0", sim.qd0, n)
    at_rest = bool(np.all(q0 == q_star)) and (qd0 is None or not np.any(qd0))
    tracking = sim.reference is not None and sim.reference.type != "hold"
    duration = sim.duration
    if "disturbance" in merged or not at_rest or tracking:
        dist = scenario_disturbance(sim, robot, h_d)
        source = "scenario" if sim.disturbance else "none"
    else:
        dist = _default_disturbance(design, robot, ctrl, q_star, h_d,
                                    sim.duration if "duration" in merged else None, default_disturbance)
        duration = sim.duration if "duration" in merged else dist.default["duration_s"]
        sim = sim.model_copy(update={"duration": duration, "disturbance": [
            PulseSpec(value=p.value.tolist(), start=p.start, end=p.end) for p in dist.pulses]})
        source = "default"
    base = name or design.name
    run_name = base if not sim.name else f"{base}.{sim.name}"
    res = simulate(robot, ctrl, duration, q0=q0, qd0=qd0, disturbance=dist, control_rate=sim.control_rate,
                   physics_dt=sim.physics_dt, integrator=sim.integrator, model_source=sim.model_source,
                   performance=perf, name=run_name, q_ref=q_star, delay_samples=delay)
    res.settings["design"] = {"method": design.method, "name": design.name, "source": design.source,
                              "damping": sim.damping, "xi": sim.xi, "online": sim.online,
                              "mapping": sim.mapping}
    res.settings["scenario"] = sim.model_dump(mode="json")
    res.settings["disturbance_source"] = source
    res.settings["control_rate_source"] = rate_source
    res.settings["delay_samples_source"] = delay_source
    return res


def run_file(path: str | Path, scenario: dict | None = None, *, solver: str | None = None,
             overrides: dict | None = None):
    """`run_design` for a spec (YAML) or result (JSON) file."""
    return run_design(load_design(path), scenario, solver=solver, overrides=overrides)
