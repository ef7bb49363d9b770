"""The ``simulation:`` section of a spec, scenario files, and running a spec or a result.

A scenario reads (in a spec's ``simulation:`` section, or alone in a YAML file
such as ``problems/scenarios/larby_fig4.yaml``)::

    name: fig4                  # appended to the design's name in output files
    duration: 10.0              # s (default 10 s; with the default disturbance, as long as it needs)
    control_rate: 1000          # Hz; the controller's torque is held in between (default below)
    physics_dt: 0.001           # s, must divide the control period (default: equal to it)
    integrator: RK4             # RK4 | Euler | implicit | implicitfast
    model_source: auto          # auto | pinocchio | urdf (see impedance_synth.sim.model)
    pose: b                     # q* among the spec's poses: 1-based number or label (hinf)
    q0: null                    # initial joints, rad (default q*); expressions allowed
    disturbance:                # pulses of F_d, in the coordinates of the spec's z_d ...
      - {value: [10, 0], start: 1.0, end: 4.0}
      - {value: [0, 10], start: 4.0, end: 7.0}
    #   ... or wrenches at a frame, world axes:  {frame: ee, force: [0, 5, 0], start: 1}
    damping: design             # hinf: design | naive (b = 2ξ√k) | prescribed (Coleman Prop. 1 with Λ(q*))
    xi: 1.0                     # damping ratio of the naive and prescribed damping
    gains: {k: [...], b: [...]} # hinf: simulate these gains instead of the design's
    online: false               # damping: recompute D(q) = design at the current pose every tick
    reference:                  # modal: what the frame tracks; default {type: hold} (stay at q)
      {type: circle, radius: 0.1, period: 4.333, plane: xy, ramp: 0.5}   # Saldarriaga §5
    mapping: design             # modal: design (the spec's) | complete (with K_B) | classical

Which controller runs follows the design: ``method: hinf`` → the operation-space
controller (2)–(3) with the design's k, b and r = h_c(q*); ``method: damping`` →
the joint PD (8) (or the potential law (2) for a ``potential:``) with the
design's D, or for ``space: task`` the law in task coordinates;
``method: modal`` (with a robot, q and frame) → the joint-based Cartesian
impedance of Saldarriaga et al. (5), (18)–(19) with the spec's K_C and C_C,
the joint gains re-mapped at every tick (K_G neglected, as in their §5).  A
result file (JSON) carries its spec, so the same applies.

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
1000 Hz.  Which one applied is stored in ``settings.control_rate_source``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal, Union

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from impedance_synth.core.errors import InputError, SpecError
from impedance_synth.core.expr import numbers
from impedance_synth.methods.schema import Num, StrictModel, spec_error_from_validation

__all__ = ["SimulationSpec", "parse_simulation", "load_scenario", "merge_scenarios", "load_design",
           "Design", "run_design", "run_file", "resolve_control_rate", "DEFAULT_CONTROL_RATE"]

#: Control rate of a run when neither the command line, the scenario nor the spec gives one, Hz.
DEFAULT_CONTROL_RATE = 1000.0


class PulseSpec(StrictModel):
    """One pulse of the disturbance: F_d ``value`` (or a frame wrench) on [start, end)."""

    value: list[Num] | None = None
    frame: str | None = None
    force: list[Num] | None = Field(default=None, min_length=3, max_length=3)
    torque: list[Num] | None = Field(default=None, min_length=3, max_length=3)
    start: Num = 0.0
    end: Num | None = None

    @field_validator("value", "force", "torque", "start", "end", mode="before")
    @classmethod
    def _numbers(cls, v, info):
        return None if v is None else numbers(v, info.field_name)

    @model_validator(mode="after")
    def _one_kind(self) -> "PulseSpec":
        if (self.value is None) == (self.frame is None):
            raise InputError("give either value (F_d in the coordinates of z_d) or frame with force/torque")
        if self.frame is not None and self.force is None and self.torque is None:
            raise InputError(f"frame {self.frame!r}: give force and/or torque (3 numbers each, world axes)")
        if self.value is not None and (self.force is not None or self.torque is not None):
            raise InputError("force and torque go with frame, not with value")
        if self.start < 0:
            raise InputError(f"start must be >= 0 s, got {self.start}")
        if self.end is not None and not self.end > self.start:
            raise InputError(f"end ({self.end} s) must be after start ({self.start} s)")
        return self


class GainsSpec(StrictModel):
    """Operation-space gains to simulate instead of the design's (N/m, N·s/m or per-coordinate units)."""

    k: list[Num]
    b: list[Num]

    @field_validator("k", "b", mode="before")
    @classmethod
    def _numbers(cls, v, info):
        return numbers(v, info.field_name)


class ReferenceSpec(StrictModel):
    """What the frame of a joint-based impedance (``method: modal``) tracks."""

    type: Literal["hold", "circle"] = "hold"
    radius: float = Field(default=0.1, gt=0)  # m
    period: float = Field(default=13.0 / 3.0, gt=0)  # s per turn
    plane: Literal["xy", "yz", "xz"] = "xy"
    ramp: float = Field(default=0.5, ge=0)  # s of ease-in

    @field_validator("radius", "period", "ramp", mode="before")
    @classmethod
    def _numbers(cls, v, info):
        return numbers(v, info.field_name)


class SimulationSpec(StrictModel):
    """A disturbance-response scenario (see the module notes)."""

    name: str | None = Field(default=None, pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    duration: float = Field(default=10.0, gt=0)
    control_rate: float | None = Field(default=None, gt=0)  # Hz; None: see `resolve_control_rate`
    physics_dt: float | None = Field(default=None, gt=0)
    integrator: Literal["RK4", "Euler", "implicit", "implicitfast"] = "RK4"
    model_source: Literal["auto", "pinocchio", "urdf"] = "auto"
    pose: Union[int, str] = 1
    q0: list[Num] | None = None
    qd0: list[Num] | None = None
    disturbance: list[PulseSpec] = Field(default_factory=list)
    damping: Literal["design", "naive", "prescribed"] = "design"
    xi: float = Field(default=1.0, gt=0)
    gains: GainsSpec | None = None
    online: bool = False
    reference: ReferenceSpec | None = None
    mapping: Literal["design", "complete", "classical"] = "design"

    @field_validator("q0", "qd0", mode="before")
    @classmethod
    def _numbers(cls, v, info):
        return None if v is None else numbers(v, info.field_name)

    @model_validator(mode="after")
    def _consistent(self) -> "SimulationSpec":
        kinds = {"value" if p.value is not None else "frame" for p in self.disturbance}
        if len(kinds) > 1:
            raise InputError("disturbance: all pulses must be of one kind (value, or frame wrenches)")
        frames = {p.frame for p in self.disturbance if p.frame is not None}
        if len(frames) > 1:
            raise InputError(f"disturbance: wrenches at one frame only, got {sorted(frames)}")
        if self.gains is not None and self.damping != "design":
            raise InputError("gains and damping: naive|prescribed exclude each other")
        return self


def parse_simulation(data: Any, source: str = "simulation") -> SimulationSpec:
    """Validate a scenario given as a dict; `SpecError` naming each wrong field."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise SpecError(f"invalid {source}: expected a mapping of fields, got {type(data).__name__}")
    try:
        return SimulationSpec.model_validate(data)
    except ValidationError as e:
        raise spec_error_from_validation(e, source) from None


def load_scenario(path: str | Path) -> dict:
    """Read a scenario YAML file (a bare scenario, or a spec whose ``simulation:`` is taken)."""
    from impedance_synth.methods.schema import read_yaml

    path = Path(path)
    doc, _ = read_yaml(path, what="scenario")
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise SpecError(f"{path.name}: expected a mapping of fields, got {type(doc).__name__}")
    if "simulation" in doc and "method" in doc:
        doc = doc["simulation"] or {}
    parse_simulation(doc, source=path.name)
    return doc


def merge_scenarios(*layers: dict | None) -> dict:
    """Later layers override earlier ones, field by field (None layers are skipped)."""
    out: dict = {}
    for layer in layers:
        if layer:
            out.update({k: v for k, v in layer.items() if v is not None})
    return out


# --------------------------------------------------------------------------------------------
# Designs: what to simulate
# --------------------------------------------------------------------------------------------


class Design:
    """A design ready to simulate: method, spec, gains, the certified γ and a name."""

    def __init__(self, method: str, spec, doc: dict | None, base_dir: Path | None, name: str, source: str):
        self.method, self.spec, self.doc, self.base_dir, self.name, self.source = method, spec, doc, base_dir, name, source


def load_design(path: str | Path) -> Design:
    """A spec (YAML: solved here) or a result (JSON: its gains are used) as a `Design`."""
    from impedance_synth.core.jsonio import read_json
    from impedance_synth.methods.registry import method_of_file

    path = Path(path)
    if path.suffix == ".json":
        doc = read_json(path)
        method = doc.get("method", "hinf")
        if "spec" not in doc:
            raise SpecError(f"{path.name}: a result needs its spec (field 'spec')")
        base = doc.get("spec_dir")
        spec = _parse_method_spec(method, doc["spec"], f"{path.name} spec")
        return Design(method, spec, doc, Path(base) if base else path.resolve().parent, doc.get("name", path.stem),
                      str(path))
    method = method_of_file(path)
    if method == "hinf":
        from impedance_synth.methods.schema import load_spec

        spec, base = load_spec(path)
    elif method == "damping":
        from impedance_synth.methods.damping import load_spec

        spec, base = load_spec(path)
    elif method == "modal":
        from impedance_synth.methods.modal import load_spec

        spec, base = load_spec(path)
    else:
        raise SpecError(f"{path.name}: method {method!r} cannot be simulated (hinf, damping, modal)")
    return Design(method, spec, None, base, spec.name, str(path))


def _parse_method_spec(method: str, data: dict, source: str):
    if method == "hinf":
        from impedance_synth.methods.schema import parse_spec

        return parse_spec(data, source=source)
    if method == "damping":
        from impedance_synth.methods.damping import parse_spec

        return parse_spec(data, source=source)
    if method == "modal":
        from impedance_synth.methods.modal import parse_spec

        return parse_spec(data, source=source)
    raise SpecError(f"{source}: method {method!r} cannot be simulated (hinf, damping, modal)")


#: Scenario fields that only one method reads, with their defaults.
_METHOD_FIELDS = {"damping": ("hinf", "design"), "gains": ("hinf", None), "pose": ("hinf", 1),
                  "online": ("damping", False), "reference": ("modal", None), "mapping": ("modal", "design")}


def _check_fields_apply(sim: SimulationSpec, method: str) -> None:
    """A scenario field set for another method is an error naming it (it would be silently ignored)."""
    for f, (owner, default) in _METHOD_FIELDS.items():
        if owner != method and getattr(sim, f) != default:
            raise SpecError(f"simulation.{f} applies to method: {owner} designs, not to method: {method}")


def _pose_index(sim: SimulationSpec, spec) -> int:
    labels = spec.pose_labels or []
    p = sim.pose
    if isinstance(p, int) and not isinstance(p, bool):
        if not 1 <= p <= len(spec.poses):
            raise SpecError(f"simulation.pose: {p} out of range 1..{len(spec.poses)}")
        return p - 1
    if p in labels:
        return labels.index(p)
    try:
        i = int(str(p))
    except ValueError:
        raise SpecError(f"simulation.pose: {p!r} is neither a pose number (1..{len(spec.poses)}) "
                        f"nor a pose label ({', '.join(labels) or 'none'})") from None
    return _pose_index(sim.model_copy(update={"pose": i}), spec)


def _vector(name: str, v, n: int) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (n,):
        raise SpecError(f"simulation.{name}: expected {n} numbers, got {a.size}")
    return a


def _disturbance(sim: SimulationSpec, robot, h_d):
    from impedance_synth.sim.disturbances import FrameWrench, Pulse, TaskForce

    if not sim.disturbance:
        return None
    pulses = []
    if sim.disturbance[0].frame is not None:
        frame = sim.disturbance[0].frame
        six = any(p.torque is not None for p in sim.disturbance)
        for p in sim.disturbance:
            f = p.force if p.force is not None else [0.0, 0.0, 0.0]
            v = list(f) + (list(p.torque or [0.0, 0.0, 0.0]) if six else [])
            pulses.append(Pulse(v, p.start, math.inf if p.end is None else p.end))
        try:
            return FrameWrench(robot, frame, pulses)
        except KeyError as e:
            raise SpecError(f"simulation.disturbance: {e}") from None
    if h_d is None:
        raise SpecError("simulation.disturbance: value pulses need a z_d (a hinf spec); use frame wrenches")
    for i, p in enumerate(sim.disturbance):
        if len(p.value) != h_d.dim:
            raise SpecError(f"simulation.disturbance[{i + 1}].value: expected {h_d.dim} numbers "
                            f"({', '.join(h_d.labels)}), got {len(p.value)}")
        pulses.append(Pulse(p.value, p.start, math.inf if p.end is None else p.end))
    return TaskForce(h_d, pulses)


def _hinf_parts(design: Design, sim: SimulationSpec, solver: str | None):
    """Robot, controller, performance, q0 of an H∞ design under a scenario."""
    from impedance_synth.design.damping import design_damping
    from impedance_synth.methods.build import build_problem
    from impedance_synth.sim.controllers import OpSpaceImpedance
    from impedance_synth.sim.runner import Performance

    spec = design.spec
    problem = build_problem(spec, design.base_dir)
    i = _pose_index(sim, spec)
    q_star = problem.plants[i].q
    N = problem.h_c.dim
    if design.doc is not None:
        gains = design.doc.get("gains") or {}
        k, b, gamma = gains.get("k"), gains.get("b"), design.doc.get("gamma")
        if k is None or b is None:
            raise SpecError(f"{design.source}: gains.k and gains.b are needed to simulate (diagonal design)")
    else:
        from impedance_synth.methods.hinf import solve

        res = solve(spec, design.base_dir, solver=solver)
        if res.k is None:
            raise SpecError(f"{spec.name}: structure 'full' (LMI 1) has no spring-damper gains to simulate")
        k, b, gamma = res.k, res.b, res.gamma
        design.doc = res.to_dict()  # solved once: further scenarios of this design reuse it
    k = _vector("gains.k", k, N)
    b = _vector("gains.b", b, N)
    if sim.gains is not None:
        k, b = _vector("gains.k", sim.gains.k, N), _vector("gains.b", sim.gains.b, N)
    B = np.diag(b)
    if sim.damping == "naive":
        B = np.diag(2.0 * sim.xi * np.sqrt(k))
    elif sim.damping == "prescribed":
        B = design_damping(problem.plants[i].Lambda, np.diag(k), sim.xi, names=("Lambda(q*)", "diag(k)")).D
    r = problem.h_c.value(q_star)
    ctrl = OpSpaceImpedance(problem.robot, problem.h_c, k, B, r)
    g = float(gamma) if isinstance(gamma, (int, float)) and sim.damping == "design" and sim.gains is None else None
    perf = Performance(problem.h_d, spec.disturbance.W1, spec.disturbance.W2, q_star, gamma=g)
    return problem.robot, ctrl, perf, q_star, problem.h_d


def _damping_parts(design: Design, sim: SimulationSpec):
    """Robot, controller, q0 of a damping design (Coleman et al.) under a scenario."""
    from impedance_synth.design.damping import design_damping, naive_damping
    from impedance_synth.methods.build import build_robot
    from impedance_synth.methods.damping import _potential, solve
    from impedance_synth.sim.controllers import JointPD, JointPotential

    spec = design.spec
    if spec.robot is None:
        raise SpecError(f"{spec.name}: a damping spec with an explicit M has no robot to simulate")
    robot = build_robot(spec.robot, design.base_dir)
    n = robot.n
    if design.doc is None:
        design.doc = solve(spec, design.base_dir).to_dict()  # solved once, reused by further scenarios
    doc = design.doc
    K = np.asarray(doc["K"], dtype=float)
    D = np.asarray(doc["D"], dtype=float)
    q_star = _vector("q_star", doc["q_star"], n)
    xi = np.asarray(doc.get("xi", 1.0), dtype=float)
    if doc.get("space", "joint") == "task":
        return robot, _task_space_controller(spec, design, robot, q_star, K, D, xi, sim), q_star
    Dq = D
    if sim.online:
        if doc.get("approach") == "naive":
            Dq = naive_damping(K, xi)  # does not depend on the pose
        elif doc.get("approach") == "proposed":
            Dq = lambda q: design_damping(robot.mass_matrix(q), K, xi).D  # noqa: E731
        else:
            raise SpecError("simulation.online: only the proposed and naive designs can be recomputed online")
    if spec.potential is not None:
        pot = _potential(spec, n, q_star, robot)
        ctrl = JointPotential.from_potential(robot, pot, Dq)
    else:
        ctrl = JointPD(robot, q_star, K, Dq)
    return robot, ctrl, q_star


def _task_space_controller(spec, design: Design, robot, q_star, K, D, xi, sim):
    """The controller of a task-space damping design (Coleman et al. Remark 2).

    K and D of the design are task matrices: they act on x = h(q) through J(q).
    A quadratic V_d with a constant D is the operation-space law (2)–(3) of
    Larby & Forni; a potential, or D recomputed online from Λ(q), is the law (2)
    in task coordinates (`TaskPotential`).
    """
    from impedance_synth.design.damping import QuadraticPotential, design_damping, operational_space_inertia
    from impedance_synth.opspace import build_map
    from impedance_synth.methods.damping import _potential
    from impedance_synth.sim.controllers import OpSpaceImpedance, TaskPotential

    task = build_map(robot, [c.model_dump() for c in spec.task])
    x_star = task.value(q_star)
    m = task.dim
    Dx = D
    if sim.online:
        approach = design.doc.get("approach")
        if approach == "proposed":
            def Dx(q):  # noqa: E306 - D_x(q) from Λ(q) = (J M⁻¹ Jᵀ)⁻¹ at the current pose
                return design_damping(operational_space_inertia(robot.mass_matrix(q), task.jacobian(q)), K, xi).D
        elif approach != "naive":  # the naive D does not depend on the pose
            raise SpecError("simulation.online: only the proposed and naive designs can be recomputed online")
    if spec.potential is not None:
        names = list(task.labels)
        return TaskPotential(robot, task, _potential(spec, m, x_star, robot, names), Dx, q_star)
    if callable(Dx):
        return TaskPotential(robot, task, QuadraticPotential(K, x_star), Dx, q_star)
    return OpSpaceImpedance(robot, task, K, Dx, x_star)


def _modal_parts(design: Design, sim: SimulationSpec):
    """Robot, controller and q of a joint-based Cartesian impedance (Saldarriaga et al.) under a scenario."""
    from impedance_synth.methods.build import build_robot
    from impedance_synth.methods.modal import matrix_of
    from impedance_synth.sim.controllers import JointImpedanceTracking, JointTrajectory, circle_reference

    spec = design.spec
    if spec.robot is None:
        raise SpecError(f"{spec.name}: a modal spec with explicit M and J has no robot to simulate; "
                        "give robot, q and frame")
    robot = build_robot(spec.robot, design.base_dir)
    n = robot.n
    q = _vector("q", spec.q, n)
    K_C, C_C = matrix_of("K_C", spec.K_C, 6), matrix_of("C_C", spec.C_C, 6)
    ref = sim.reference or ReferenceSpec()
    if ref.type == "circle":
        try:
            reference = circle_reference(robot, spec.frame, q, radius=ref.radius, period=ref.period,
                                         duration=sim.duration, dt=1.0 / sim.control_rate, plane=ref.plane,
                                         ramp=ref.ramp)
        except ValueError as e:
            raise SpecError(f"simulation.reference: {e}") from None
    else:
        reference = JointTrajectory(np.array([0.0]), q[None, :], np.zeros((1, n)))  # held: q_d = q at all t
    mapping = spec.mapping if sim.mapping == "design" else sim.mapping
    ctrl = JointImpedanceTracking(robot, spec.frame, K_C, C_C, reference, with_KB=mapping == "complete")
    return robot, ctrl, q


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
    _check_fields_apply(sim, design.method)
    rate, rate_source = resolve_control_rate(design, own, scenario, overrides)
    sim = sim.model_copy(update={"control_rate": float(rate)})
    perf, h_d = None, None
    if design.method == "hinf":
        robot, ctrl, perf, q_star, h_d = _hinf_parts(design, sim, solver)
    elif design.method == "damping":
        robot, ctrl, q_star = _damping_parts(design, sim)
    elif design.method == "modal":
        robot, ctrl, q_star = _modal_parts(design, sim)
    else:  # pragma: no cover - load_design refuses other methods
        raise SpecError(f"method {design.method!r} cannot be simulated")
    n = robot.n
    q0 = q_star if sim.q0 is None else _vector("q0", sim.q0, n)
    qd0 = None if sim.qd0 is None else _vector("qd0", sim.qd0, n)
    at_rest = bool(np.all(q0 == q_star)) and (qd0 is None or not np.any(qd0))
    tracking = sim.reference is not None and sim.reference.type != "hold"
    duration = sim.duration
    if "disturbance" in merged or not at_rest or tracking:
        dist = _disturbance(sim, robot, h_d)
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
                   performance=perf, name=run_name, q_ref=q_star)
    res.settings["design"] = {"method": design.method, "name": design.name, "source": design.source,
                              "damping": sim.damping, "xi": sim.xi, "online": sim.online,
                              "mapping": sim.mapping}
    res.settings["scenario"] = sim.model_dump(mode="json")
    res.settings["disturbance_source"] = source
    res.settings["control_rate_source"] = rate_source
    return res


def run_file(path: str | Path, scenario: dict | None = None, *, solver: str | None = None,
             overrides: dict | None = None):
    """`run_design` for a spec (YAML) or result (JSON) file."""
    return run_design(load_design(path), scenario, solver=solver, overrides=overrides)
