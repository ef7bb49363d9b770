"""The scenario of a simulation: the ``simulation:`` section of a spec, or a scenario file.

A scenario reads (in a spec's ``simulation:`` section, or alone in a YAML file
such as ``problems/scenarios/larby_fig4.yaml``)::

    name: fig4                  # appended to the design's name in output files
    duration: 10.0              # s (default 10 s; with the default disturbance, as long as it needs)
    control_rate: 1000          # Hz; the controller's torque is held in between (default below)
    delay_samples: 1            # the torque computed at tick k is applied over period k + N (default below)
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

A scenario says how to run a design (`impedance_synth.workflows.scenario`); which controller a
design becomes is `impedance_synth.workflows.scenario_designs`.  Fields that only one method
reads are refused for the others (`check_fields_apply`), never silently ignored.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal, Union

from pydantic import Field, ValidationError, field_validator, model_validator

from impedance_synth.core.errors import InputError, SpecError
from impedance_synth.core.ranges import CONTROL_RATE_MAX, DELAY_SAMPLES_MAX, Count, check_pose
from impedance_synth.methods.common import number_fields
from impedance_synth.methods.schema import Num, StrictModel, read_yaml, spec_error_from_validation

__all__ = ["PulseSpec", "GainsSpec", "ReferenceSpec", "SimulationSpec", "parse_simulation", "load_scenario",
           "merge_scenarios", "check_fields_apply"]


#: Longest simulated time, s.
MAX_DURATION = 1e4
#: Shortest MuJoCo step, s: a tenth of the shortest control period (`CONTROL_RATE_MAX`).
MIN_PHYSICS_DT = 1e-7


class PulseSpec(StrictModel):
    """One pulse of the disturbance: F_d ``value`` (or a frame wrench) on [start, end)."""

    #: F_d during the pulse, in the coordinates of the spec's z_d (N, N·m).
    value: list[Num] | None = None
    #: Or: a wrench at this frame, held constant in world axes.
    frame: str | None = None
    #: Force at ``frame``, N, world axes.
    force: list[Num] | None = Field(default=None, min_length=3, max_length=3)
    #: Torque at ``frame``, N·m, world axes.
    torque: list[Num] | None = Field(default=None, min_length=3, max_length=3)
    #: Start time, s.
    start: Num = 0.0
    #: End time, s (default: the end of the run).
    end: Num | None = None

    _num = number_fields("value", "force", "torque", "start", "end", optional=True)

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

    #: Stiffnesses, one per coordinate of z_c (N/m or N·m/rad).
    k: list[Num]
    #: Dampings, one per coordinate of z_c (N·s/m or N·m·s/rad).
    b: list[Num]

    _num = number_fields("k", "b")


class ReferenceSpec(StrictModel):
    """What the frame of a joint-based impedance (``method: modal``) tracks."""

    #: ``hold`` (stay at q) or ``circle``.
    type: Literal["hold", "circle"] = "hold"
    #: Circle radius, m.
    radius: float = Field(default=0.1, gt=0)
    #: Time per turn, s (default 13/3, Saldarriaga §5).
    period: float = Field(default=13.0 / 3.0, gt=0)
    #: Plane of the circle.
    plane: Literal["xy", "yz", "xz"] = "xy"
    #: Ease-in time, s.
    ramp: float = Field(default=0.5, ge=0)

    _num = number_fields("radius", "period", "ramp")


class SimulationSpec(StrictModel):
    """A disturbance-response scenario (see the module notes)."""

    #: Appended to the design's name in output files.
    name: str | None = Field(default=None, pattern=r"^[A-Za-z0-9_.\-]+$")
    #: Free text.
    description: str = ""
    #: Simulated time, s (with the default disturbance: as long as it needs); at most 10⁴ s (10⁷ steps at
    #: 1 kHz, minutes of MuJoCo; more is a typo).
    duration: float = Field(default=10.0, gt=0, le=MAX_DURATION)
    #: Rate of the controller, Hz (torque held in between); default: the spec's ``synthesis.control_rate``, else
    #: 1000; at most 1 MHz (``CONTROL_RATE_MAX``).
    control_rate: float | None = Field(default=None, gt=0, le=CONTROL_RATE_MAX)
    #: Samples of computational delay N, 0 … 10: the torque computed at control tick k is applied (held)
    #: over period k + N; default: the spec's ``synthesis.delay_samples``, else 0.
    delay_samples: Count(0, DELAY_SAMPLES_MAX) | None = None
    #: MuJoCo step, s; must divide the control period (default: equal to it); at least 1e-7 s.
    physics_dt: float | None = Field(default=None, ge=MIN_PHYSICS_DT)
    #: MuJoCo's integrator.
    integrator: Literal["RK4", "Euler", "implicit", "implicitfast"] = "RK4"
    #: How the MuJoCo model is built (see `impedance_synth.sim.model`).
    model_source: Literal["auto", "pinocchio", "urdf"] = "auto"
    #: ``hinf``: the reference pose q* among the spec's poses, 1-based number or label.
    pose: Union[Count(1), str] = 1
    #: Initial joints, rad (default q*); each within ±4π.
    q0: list[Num] | None = None
    #: Initial joint velocities, rad/s (default 0).
    qd0: list[Num] | None = None
    #: Pulses of F_d (all of one kind); empty: the default disturbance at q*.
    disturbance: list[PulseSpec] = Field(default_factory=list)
    #: ``hinf``: ``design``, ``naive`` (b = 2ξ√k) or ``prescribed`` (Coleman Prop. 1 with Λ(q*)).
    damping: Literal["design", "naive", "prescribed"] = "design"
    #: Damping ratio of the naive and prescribed damping.
    xi: float = Field(default=1.0, gt=0)
    #: ``hinf``: simulate these gains instead of the design's.
    gains: GainsSpec | None = None
    #: ``damping``: recompute D at the current pose every tick.
    online: bool = False
    #: ``modal``: what the frame tracks (default: hold).
    reference: ReferenceSpec | None = None
    #: ``modal``: ``design`` (the spec's), ``complete`` (with K_B) or ``classical``.
    mapping: Literal["design", "complete", "classical"] = "design"

    _num = number_fields("q0", "qd0", optional=True)

    @field_validator("q0", mode="after")
    @classmethod
    def _q0_in_range(cls, v):
        return None if v is None else check_pose("q0", v)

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


#: Scenario fields that only one method reads, with their defaults.
_METHOD_FIELDS = {"damping": ("hinf", "design"), "gains": ("hinf", None), "pose": ("hinf", 1),
                  "online": ("damping", False), "reference": ("modal", None), "mapping": ("modal", "design")}


def check_fields_apply(sim: SimulationSpec, method: str) -> None:
    """A scenario field set for another method is an error naming it (it would be silently ignored)."""
    for f, (owner, default) in _METHOD_FIELDS.items():
        if owner != method and getattr(sim, f) != default:
            raise SpecError(f"simulation.{f} applies to method: {owner} designs, not to method: {method}")

