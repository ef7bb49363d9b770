"""What a design becomes in a simulation: the robot, the controller and the reference pose.

A `Design` is a spec (solved on its first run) or a result document (its gains are used) of a
simulable method.  Which controller runs follows the design: ``method: hinf`` → the
operation-space controller (2)–(3) with the design's k, b and r = h_c(q*) (`hinf_parts`);
``method: damping`` → the joint PD (8) (or the potential law (2) for a ``potential:``) with the
design's D, or for ``space: task`` the law in task coordinates (`damping_parts`);
``method: modal`` (with a robot, q and frame) → the joint-based Cartesian impedance of
Saldarriaga et al. (5), (18)–(19) with the spec's K_C and C_C, the joint gains re-mapped at every
tick (K_G neglected, as in their §5) (`modal_parts`).  A result file (JSON) carries its spec, so
the same applies.  The scenario's pulses become a disturbance in `scenario_disturbance`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from impedance_synth.core.errors import SpecError
from impedance_synth.workflows.scenario_spec import ReferenceSpec, SimulationSpec

__all__ = ["SIMULABLE", "Design", "load_design", "design_of_document", "design_of_spec", "hinf_parts",
           "damping_parts", "modal_parts", "pose_index", "vector_field", "scenario_disturbance"]

#: The methods whose designs can be simulated.
SIMULABLE = ("hinf", "damping", "modal")


class Design:
    """A design ready to simulate: method, spec, gains, the certified γ and a name.

    Attributes
    ----------
    method : str
        One of `SIMULABLE`.
    spec
        The validated spec of the method.
    doc : dict or None
        The result document; None for a spec not yet solved (solved on its first run, then kept).
    base_dir : Path or None
        Folder the spec's relative paths are relative to.
    name : str
        Name of the runs.
    source : str
        Where the design comes from (recorded in the runs' settings).
    """

    def __init__(self, method: str, spec, doc: dict | None, base_dir: Path | None, name: str, source: str):
        self.method, self.spec, self.doc, self.base_dir, self.name, self.source = method, spec, doc, base_dir, name, source


def _module(method: str, where: str):
    """The method module of a simulable ``method``; `SpecError` naming ``where`` otherwise."""
    from impedance_synth.methods.registry import method_module

    if method not in SIMULABLE:
        raise SpecError(f"{where}: method {method!r} cannot be simulated ({', '.join(SIMULABLE)})")
    return method_module(method)


def design_of_document(doc: dict, source: str, *, where: str | None = None, base_dir: Path | None = None,
                       name: str | None = None) -> Design:
    """A result document as a `Design` (its stored gains are simulated).

    Parameters
    ----------
    doc : dict
        The JSON document of a result, with its ``spec`` (and ``spec_dir``).
    source : str
        Where it comes from (a path).
    where : str, optional
        How messages name it (default ``source``).
    base_dir : Path, optional
        Folder of the spec's relative paths when the document has no ``spec_dir``.
    name : str, optional
        Name of the design when the document has none (default ``source``).
    """
    where = where or source
    if not isinstance(doc, dict):
        raise SpecError(f"{where}: expected a result document (a mapping), got {type(doc).__name__}")
    method = doc.get("method", "hinf")
    if "spec" not in doc:
        raise SpecError(f"{where}: a result needs its spec (field 'spec')")
    spec = _module(method, f"{where} spec").parse_spec(doc["spec"], source=f"{where} spec")
    base = doc.get("spec_dir")
    if base is not None and not isinstance(base, str):
        raise SpecError(f"{where}: spec_dir must be a folder (a string) or null, got {base!r}")
    return Design(method, spec, doc, Path(base) if base else base_dir, doc.get("name", name or source), source)


def design_of_spec(method: str, spec, base_dir: Path | None, source: str) -> Design:
    """A validated spec of ``method`` as a `Design` (solved on its first run)."""
    _module(method, source)
    return Design(method, spec, None, base_dir, spec.name, source)


def load_design(path: str | Path) -> Design:
    """A spec (YAML: solved here) or a result (JSON: its gains are used) as a `Design`."""
    from impedance_synth.core.jsonio import read_json
    from impedance_synth.methods.registry import method_of_file

    path = Path(path)
    if path.suffix == ".json":
        return design_of_document(read_json(path), str(path), where=path.name, base_dir=path.resolve().parent,
                                  name=path.stem)
    method = method_of_file(path)
    spec, base = _module(method, path.name).load_spec(path)
    return design_of_spec(method, spec, base, str(path))


def pose_index(sim: SimulationSpec, spec) -> int:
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
    return pose_index(sim.model_copy(update={"pose": i}), spec)


def _numbers(where: str, v) -> np.ndarray:
    """``v`` as a float array; `SpecError` naming ``where`` for anything but finite numbers."""
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise SpecError(f"{where}: expected numbers, got {v!r}") from None
    if not np.all(np.isfinite(a)):
        raise SpecError(f"{where}: expected finite numbers, got {v!r}")
    return a


def vector_field(name: str, v, n: int) -> np.ndarray:
    """The scenario or design field ``name`` as n numbers; `SpecError` naming ``simulation.<name>`` otherwise."""
    a = _numbers(f"simulation.{name}", v)
    if a.shape != (n,):
        got = f"{a.size}" if a.ndim == 1 else f"shape {a.shape}"
        raise SpecError(f"simulation.{name}: expected {n} numbers, got {got}")
    return a


def _document_field(design: Design, key: str, default=None) -> np.ndarray:
    """A numeric field of the design's result document; `SpecError` naming it when missing or not numbers."""
    if key not in design.doc:
        if default is None:
            raise SpecError(f"{design.source}: field {key!r} is needed to simulate a {design.method} design")
        return np.asarray(default, dtype=float)
    return _numbers(f"{design.source}: {key}", design.doc[key])


def scenario_disturbance(sim: SimulationSpec, robot, h_d):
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


def hinf_parts(design: Design, sim: SimulationSpec, solver: str | None):
    """Robot, controller, performance, q0 of an H∞ design under a scenario."""
    from impedance_synth.design.damping import design_damping
    from impedance_synth.methods.build import build_problem
    from impedance_synth.sim.controllers import OpSpaceImpedance
    from impedance_synth.sim.metrics import Performance

    spec = design.spec
    problem = build_problem(spec, design.base_dir)
    i = pose_index(sim, spec)
    q_star = problem.plants[i].q
    N = problem.h_c.dim
    if design.doc is not None:
        gains = design.doc.get("gains") or {}
        if not isinstance(gains, dict):
            raise SpecError(f"{design.source}: gains must be a mapping with k and b, got {gains!r}")
        k, b, gamma = gains.get("k"), gains.get("b"), design.doc.get("gamma")
        if gamma is not None and (isinstance(gamma, bool) or not isinstance(gamma, (int, float)) or not gamma > 0):
            raise SpecError(f"{design.source}: gamma must be a positive number, got {gamma!r}")
        if k is None or b is None:
            raise SpecError(f"{design.source}: gains.k and gains.b are needed to simulate (diagonal design)")
    else:
        from impedance_synth.methods.hinf import solve

        res = solve(spec, design.base_dir, solver=solver)
        if res.k is None:
            raise SpecError(f"{spec.name}: structure 'full' (LMI 1) has no spring-damper gains to simulate")
        k, b, gamma = res.k, res.b, res.gamma
        design.doc = res.to_dict()  # solved once: further scenarios of this design reuse it
    k = vector_field("gains.k", k, N)
    b = vector_field("gains.b", b, N)
    if sim.gains is not None:
        k, b = vector_field("gains.k", sim.gains.k, N), vector_field("gains.b", sim.gains.b, N)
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


def damping_parts(design: Design, sim: SimulationSpec):
    """Robot, controller, q0 of a damping design (Coleman et al.) under a scenario."""
    from impedance_synth.design.damping import design_damping, naive_damping
    from impedance_synth.methods.build import build_robot
    from impedance_synth.methods.damping import potential_of, solve
    from impedance_synth.sim.controllers import JointPD, JointPotential

    spec = design.spec
    if spec.robot is None:
        raise SpecError(f"{spec.name}: a damping spec with an explicit M has no robot to simulate")
    robot = build_robot(spec.robot, design.base_dir)
    n = robot.n
    if design.doc is None:
        design.doc = solve(spec, design.base_dir).to_dict()  # solved once, reused by further scenarios
    doc = design.doc
    K = _document_field(design, "K")
    D = _document_field(design, "D")
    poses = doc.get("poses") or [{}]
    if not isinstance(poses[0], dict) or poses[0].get("q") is None:
        raise SpecError(f"{design.source}: poses[1].q (q*, rad) is needed to simulate a damping design")
    q_star = vector_field("poses[1].q", poses[0]["q"], n)
    xi = _document_field(design, "xi", 1.0)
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
        pot = potential_of(spec, n, q_star, robot)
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
    from impedance_synth.methods.damping import potential_of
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
    ns = (design.doc or {}).get("nullspace")
    ns = None if ns is None else (np.asarray(ns["K_n"], dtype=float), np.asarray(ns["D_n"], dtype=float))
    if spec.potential is not None:
        names = list(task.labels)
        return TaskPotential(robot, task, potential_of(spec, m, x_star, robot, names), Dx, q_star, nullspace=ns)
    if callable(Dx) or ns is not None:
        return TaskPotential(robot, task, QuadraticPotential(K, x_star), Dx, q_star, nullspace=ns)
    return OpSpaceImpedance(robot, task, K, Dx, x_star)


def modal_parts(design: Design, sim: SimulationSpec):
    """Robot, controller and q of a joint-based Cartesian impedance (Saldarriaga et al.) under a scenario."""
    from impedance_synth.methods.build import build_robot
    from impedance_synth.methods.common import matrix_of
    from impedance_synth.sim.controllers import JointImpedanceTracking, JointTrajectory, circle_reference

    spec = design.spec
    if spec.robot is None:
        raise SpecError(f"{spec.name}: a modal spec with explicit M and J has no robot to simulate; "
                        "give robot, q and frame")
    robot = build_robot(spec.robot, design.base_dir)
    n = robot.n
    q = vector_field("q", spec.q, n)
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
    ns = getattr(spec, "nullspace", None)
    ctrl = JointImpedanceTracking(robot, spec.frame, K_C, C_C, reference, with_KB=mapping == "complete",
                                  nullspace=None if ns is None else (matrix_of("nullspace.stiffness", ns.stiffness, n),
                                                                     matrix_of("nullspace.damping", ns.damping, n)))
    return robot, ctrl, q
