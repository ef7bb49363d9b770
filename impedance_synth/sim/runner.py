"""Run a controller on the MuJoCo arm under a disturbance, and check the guarantees on the trajectory.

`simulate` steps MuJoCo at the physics step and calls the controller at the
control rate (its torque held in between); the disturbance is a force constant
in world axes between its switching times, which MuJoCo applies at its frame
through its own kinematics (`impedance_synth.sim.applied`).  The returned
`SimResult` holds the trajectories and two checks of the design's claims
(Larby & Forni, Theorem 1):

* **energy balance** (passivity): H_d(t) − H_d(0) ≤ ∫₀ᵗ F_dᵀ ż_d dτ for all t,
  H_d the controller's storage (1), within `ENERGY_RTOL` of the energy scale of
  the run (plus `ENERGY_ATOL`).  The supplied energy is f·Δp per interval for a
  force f at a frame whose position moves by Δp, and τ·Δq for a joint torque:
  exact for forces held constant (`AppliedDisturbance.work`).
* **L2 gain**: ‖y‖₂ / ‖F_d‖₂ with y = [W1 (z_d − z_d*); W2 ż_d] (eqs (5), (7b))
  over the run, next to the bound γ, the linear H∞ norm of the plant (7) at q*
  under the same gains, and the gain of the linear closed loop driven by the
  same F_d(t) (the "linear prediction"; small disturbances should match it).

A run that nothing excites — F_d ≡ 0, the arm at rest at its reference, a
reference that holds — measures nothing: its L2 gain, overshoot and settling
time are reported as "not measured: no excitation" (``SimResult.excited`` is
False and an information check says so), never as numbers computed on
round-off.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from impedance_synth.core.validate import as_vector
from impedance_synth.core.claims import Claim
from impedance_synth.core.errors import SpecError
from impedance_synth.opspace.linearize import linearize, weight_matrix
from impedance_synth.opspace.maps import TaskMap
from impedance_synth.robots.robot import Robot
from impedance_synth.sim.applied import AppliedDisturbance
from impedance_synth.sim.controllers import Controller, TaskKinematics
from impedance_synth.sim.disturbances import Disturbance
from impedance_synth.sim.model import SimModel, build_model

__all__ = ["Performance", "SimResult", "simulate", "ENERGY_RTOL", "ENERGY_ATOL", "GAIN_RTOL", "SETTLING_BAND",
           "MIN_MOVE", "MOVE_ATOL", "NO_EXCITATION"]

#: Tolerance of the energy-balance check, relative to the energy scale of the run
#: (largest of |∫F_dᵀż_d|, |H_d(t) − H_d(0)| and the dissipated energy).
ENERGY_RTOL = 1e-3
#: Absolute floor of the energy-balance tolerance, J.
ENERGY_ATOL = 1e-9
#: Relative slack of "measured L2 gain ≤ γ" and "≤ linear H∞ norm".
GAIN_RTOL = 0.05
#: Settling band, fraction of the change of a coordinate within a segment.
SETTLING_BAND = 0.02
#: Segments where a coordinate moves less than this fraction of its peak deviation are not
#: used for its overshoot and settling time.
MIN_MOVE = 0.1
#: Absolute floor of a move that counts for overshoot and settling time, m or rad: a nanometre
#: or a nanoradian, some 10⁶ times the round-off of coordinates of order 1 (a run at rest
#: deviates by ~1e-17) and 10⁷ below the default deflection of 1 cm.  A coordinate whose peak
#: deviation stays below it has no overshoot or settling time (None: not measured).
MOVE_ATOL = 1e-9
#: What the checks and metrics that need an excitation say when there is none.
NO_EXCITATION = "not measured: no excitation"


@dataclass
class Performance:
    """The performance output of Larby & Forni (5), (7b): y = [W1 (z_d − z_d*); W2 ż_d].

    Parameters
    ----------
    h_d : TaskMap
        z_d = h_d(q), m coordinates.
    W1, W2 : array_like, shape (m, m) or (m,)
        Weights (a vector is a diagonal).
    q_star : array_like, shape (n,)
        The pose q* of the linearisation; z_d* = h_d(q*).
    gamma : float, optional
        The L2-gain bound the design certifies.
    """

    h_d: TaskMap
    W1: np.ndarray
    W2: np.ndarray
    q_star: np.ndarray
    gamma: float | None = None

    def __post_init__(self):
        m = self.h_d.dim
        self.W1 = weight_matrix("W1", self.W1, m)
        self.W2 = weight_matrix("W2", self.W2, m)
        self.q_star = as_vector("q_star", self.q_star, self.h_d.robot.n)
        if self.gamma is not None and not (math.isfinite(self.gamma) and self.gamma > 0):
            raise SpecError(f"gamma must be a positive number, got {self.gamma!r}")


@dataclass
class SimResult:
    """Trajectories of one simulation and what was checked on them.

    Arrays are sampled at the control ticks t_k = k / control_rate, k = 0 … K;
    ``tau``, ``tau_ext``, ``f_ext`` and ``F_d`` at index k are the values held
    over [t_k, t_k+1).

    Attributes
    ----------
    t : ndarray, shape (K+1,)
        s.
    q, qd : ndarray, shape (K+1, n)
        rad, rad/s.
    tau : ndarray, shape (K+1, n)
        Control torques, N·m.
    tau_ext : ndarray, shape (K+1, n)
        Joint torques of the disturbance, J_dᵀF_d, N·m.
    f_ext : ndarray, shape (K+1, 6)
        The disturbance wrench [force (N); torque (N·m)] in world axes at its
        frame ``f_ext_frame`` (zero when it acts on joints only).
    F_d : ndarray, shape (K+1, m)
        The disturbance in its own coordinates.
    z_c, z_d : ndarray or None
        Operation-space and performance coordinates along the run.
    z_c_ref, z_d_ref : ndarray or None
        Their references: shape (N,), or (K+1, N) for a controller tracking a
        moving reference (``task_reference``).
    y : ndarray or None, shape (K+1, p)
        Weighted output [W1 (z_d − z_d*); W2 ż_d].
    H_d : ndarray or None, shape (K+1,)
        Storage of the controller, J.
    supplied : ndarray, shape (K+1,)
        ∫₀ᵗ F_dᵀ ż_d dτ, J.
    dissipated : ndarray or None, shape (K+1,)
        ∫₀ᵗ (power of the damping injection) dτ, J (trapezoidal rule).
    y_lin : ndarray or None
        y of the linear closed loop (7) driven by the same F_d(t).
    metrics : dict
        Per coordinate: peak deviation, overshoot, settling time; L2 gains; peak torque.
    checks : list of Claim
    settings : dict
    """

    name: str
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    tau_ext: np.ndarray
    f_ext: np.ndarray
    F_d: np.ndarray
    supplied: np.ndarray
    control_work: np.ndarray
    f_ext_frame: str | None = None
    F_labels: list[str] = field(default_factory=list)
    z_c: np.ndarray | None = None
    z_c_ref: np.ndarray | None = None
    c_labels: list[str] = field(default_factory=list)
    z_d: np.ndarray | None = None
    z_d_ref: np.ndarray | None = None
    d_labels: list[str] = field(default_factory=list)
    y: np.ndarray | None = None
    y_lin: np.ndarray | None = None
    H_d: np.ndarray | None = None
    dissipated: np.ndarray | None = None
    metrics: dict = field(default_factory=dict)
    checks: list[Claim] = field(default_factory=list)
    settings: dict = field(default_factory=dict)
    events: list[float] = field(default_factory=list)
    wall_time: float = math.nan
    diverged: bool = False

    @property
    def passed(self) -> bool:
        """True if every required check holds."""
        return all(c.holds for c in self.checks if c.required)

    @property
    def excited(self) -> bool:
        """True if something drives the run: F_d ≢ 0, a start away from rest at the reference, or a moving
        reference (``metrics["excitation"]``)."""
        e = self.metrics.get("excitation")
        return True if e is None else any(e.values())

    @property
    def energy_residual(self) -> np.ndarray | None:
        """H_d(t) − H_d(0) − ∫F_dᵀż_d: must stay ≤ the tolerance (≈ −dissipated)."""
        if self.H_d is None:
            return None
        return self.H_d - self.H_d[0] - self.supplied

    @property
    def energy_balance_error(self) -> np.ndarray | None:
        """H_d(t) − H_d(0) − ∫F_dᵀż_d + dissipated: zero for the continuous-time loop."""
        if self.H_d is None or self.dissipated is None:
            return None
        return self.H_d - self.H_d[0] - self.supplied + self.dissipated

    def deviation(self, which: str = "z_d") -> tuple[np.ndarray, list[str]]:
        """(z − z_ref, labels) for ``which`` in {"z_d", "z_c", "q"}."""
        if which == "z_d" and self.z_d is not None:
            return self.z_d - self.z_d_ref, self.d_labels
        if which in ("z_d", "z_c") and self.z_c is not None:
            return self.z_c - self.z_c_ref, self.c_labels
        q_ref = np.asarray(self.settings.get("q_ref", self.q[-1]))
        return self.q - q_ref, [f"q{i + 1}" for i in range(self.q.shape[1])]

    def to_dict(self) -> dict:
        """The summary document (``<name>.sim.json``): settings, metrics, checks."""
        from impedance_synth.core.jsonio import plain

        return plain({
            "kind": "simulation",
            "name": self.name,
            "passed": self.passed,
            "excited": self.excited,
            "diverged": self.diverged,
            "checks": [c.to_dict() for c in self.checks],
            "metrics": self.metrics,
            "settings": self.settings,
            "events": self.events,
            "labels": {"z_c": self.c_labels, "z_d": self.d_labels, "F_d": self.F_labels},
            "f_ext_frame": self.f_ext_frame,
            "wall_time_s": self.wall_time,
            "arrays": sorted(self.arrays()),
        })

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays of ``<name>.sim.npz`` (``t, q, qd, tau, f_ext`` always)."""
        out = {"t": self.t, "q": self.q, "qd": self.qd, "tau": self.tau, "f_ext": self.f_ext,
               "tau_ext": self.tau_ext, "F_d": self.F_d, "supplied": self.supplied,
               "control_work": self.control_work}
        for k in ("z_c", "z_c_ref", "z_d", "z_d_ref", "y", "y_lin", "H_d", "dissipated"):
            v = getattr(self, k)
            if v is not None:
                out[k] = np.asarray(v)
        return out

    def save(self, out_dir: str | Path, *, plots: bool = True) -> dict[str, Path]:
        """Write ``<name>.sim.json``, ``<name>.sim.npz`` and (``plots``) PNG figures into ``out_dir``."""
        from impedance_synth.core.jsonio import write_json

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"json": write_json(out / f"{self.name}.sim.json", self.to_dict())}
        npz = out / f"{self.name}.sim.npz"
        tmp = out / f".{self.name}.sim.tmp.npz"
        np.savez_compressed(tmp, **self.arrays())
        tmp.replace(npz)
        paths["npz"] = npz
        if plots:
            from impedance_synth.plotting import sim as plots_sim

            paths.update(plots_sim.save_figures(self, out))
        return paths

    def plot(self, kind: str = "response", **kwargs):
        """Figure of the run: ``"response"`` (deviations and F_d), ``"energy"``, ``"torque"``.

        Delegates to `impedance_synth.plotting.sim`; returns the matplotlib figure.
        """
        from impedance_synth.plotting import sim as plots_sim

        return plots_sim.plot_result(self, kind=kind, **kwargs)


# --------------------------------------------------------------------------------------------
# The simulation loop
# --------------------------------------------------------------------------------------------


def _steps(control_rate: float, physics_dt: float) -> int:
    if not (isinstance(control_rate, (int, float)) and math.isfinite(control_rate) and control_rate > 0):
        raise SpecError(f"simulation.control_rate must be a positive number of Hz, got {control_rate!r}")
    ratio = 1.0 / (control_rate * physics_dt)
    n_sub = int(round(ratio))
    if n_sub < 1 or abs(ratio - n_sub) > 1e-6 * ratio:
        raise SpecError(
            f"simulation.physics_dt ({physics_dt:g} s) must divide the control period "
            f"(1/{control_rate:g} Hz = {1 / control_rate:g} s) a whole number of times"
        )
    return n_sub


def simulate(
    robot: Robot | SimModel,
    controller: Controller,
    duration: float,
    *,
    q0=None,
    qd0=None,
    disturbance: Disturbance | None = None,
    control_rate: float = 1000.0,
    physics_dt: float | None = None,
    integrator: str = "RK4",
    model_source: str = "auto",
    performance: Performance | None = None,
    name: str = "sim",
    q_ref=None,
) -> SimResult:
    """Simulate ``controller`` on the MuJoCo arm for ``duration`` seconds.

    Parameters
    ----------
    robot : Robot or SimModel
        The arm; a `Robot` is turned into a MuJoCo model with `build_model`
        (``physics_dt``, ``integrator``, ``model_source``).
    controller : Controller
        Called at ``control_rate``; its torque is held until the next call.
    duration : float
        s.
    q0, qd0 : array_like, shape (n,), optional
        Initial state (rad, rad/s); default q0 = ``performance.q_star``, q̇0 = 0.
    disturbance : Disturbance, optional
    control_rate : float
        Hz (default 1 kHz).
    physics_dt : float, optional
        MuJoCo step, s; must divide the control period (default: the control period).
    integrator : {"RK4", "Euler", "implicit", "implicitfast"}
    model_source : {"auto", "pinocchio", "urdf"}
    performance : Performance, optional
        Output y and bound γ for the L2-gain check (Larby & Forni (5)); with an
        `OpSpaceImpedance` (or any controller with ``linear_feedback``) the linear
        prediction and H∞ norm at q* are computed too.
    name : str
        Name of the run (file names).
    q_ref : array_like, shape (n,), optional
        Joint reference for the metrics when there is no task space (e.g. q* of a
        joint PD); default the controller's ``q_star`` if it has one.

    Returns
    -------
    SimResult
    """
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise SpecError(f"simulation.duration must be a positive number of seconds, got {duration!r}")
    control_dt = 1.0 / float(control_rate)
    if isinstance(robot, SimModel):
        sm = robot
        if physics_dt is not None and abs(physics_dt - sm.timestep) > 1e-12:
            raise SpecError(f"physics_dt {physics_dt} differs from the model's timestep {sm.timestep}")
        physics_dt = sm.timestep
    else:
        physics_dt = control_dt if physics_dt is None else float(physics_dt)
        sm = build_model(robot, source=model_source, timestep=physics_dt, integrator=integrator)
    robot = sm.robot
    if controller.robot is not robot:
        raise SpecError("the controller and the simulated model must be built from the same Robot")
    n = robot.n
    n_sub = _steps(control_rate, physics_dt)
    if q0 is None:
        if performance is None:
            raise SpecError("simulate needs q0 (or a performance with q_star)")
        q0 = performance.q_star
    q0 = as_vector("q0", q0, n)
    qd0 = np.zeros(n) if qd0 is None else as_vector("qd0", qd0, n)
    K = int(round(duration / control_dt))

    applied = AppliedDisturbance(sm, disturbance)
    sm_run = applied.sm  # with a port body at each frame the disturbance acts on
    m_, d_ = sm_run.model, sm_run.make_data()
    sm_run.set_state(d_, q0, qd0)
    mujoco.mj_forward(m_, d_)
    act = np.array([mujoco.mj_name2id(m_, mujoco.mjtObj.mjOBJ_ACTUATOR, j) for j in robot.joint_names])
    qa, da = sm_run.qpos_adr, sm_run.dof_adr
    identity = bool(np.all(qa == np.arange(n)) and np.all(da == np.arange(n)) and np.all(act == np.arange(n)))
    if disturbance is not None:
        ev, vals = disturbance.schedule()
    else:
        ev, vals = np.array([0.0]), np.zeros((1, 0))
    # physics step at which each switching time takes effect: the first at or after it
    ev_step = np.array([math.ceil((e - 1e-12) / physics_dt) for e in ev], dtype=np.int64)
    ev_step[0] = 0
    f_frame = disturbance.frames()[0] if disturbance is not None and disturbance.frames() else None

    T = K + 1
    t_log = np.arange(T) * control_dt
    q_log, qd_log, tau_log = np.empty((T, n)), np.empty((T, n)), np.empty((T, n))
    splits: list[tuple[int, int, np.ndarray, np.ndarray, int]] = []  # switches inside a control period
    n_ev = ev.size
    ev_i = 0
    applied.apply(d_, vals[0])
    never = np.iinfo(np.int64).max
    next_step = int(ev_step[1]) if n_ev > 1 else never
    qsel, dsel, asel = (slice(None),) * 3 if identity else (qa, da, act)
    torque, mj_step = controller.torque, mujoco.mj_step
    # MuJoCo's warnings (a diverging acceleration or control) are collected instead of being
    # printed and written to a log file in the working folder; any warning ends the run.
    warnings: list[str] = []
    previous_handler = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(warnings.append)
    diverged = False
    controller.reset()
    t_wall = time.perf_counter()
    k_end = K
    step = 0
    try:
        qpos, qvel, ctrl = d_.qpos, d_.qvel, d_.ctrl
        for k in range(T):
            q, qd = q_log[k], qd_log[k]
            q[:] = qpos[qsel]
            qd[:] = qvel[dsel]
            tau = torque(k * control_dt, q, qd)
            tau_log[k] = tau
            if k == K:
                break
            ctrl[asel] = tau
            if next_step >= step + n_sub:  # no switching time in this control period
                mj_step(m_, d_, n_sub)
            else:
                for s in range(n_sub):
                    if step + s == next_step:
                        while ev_i + 1 < n_ev and ev_step[ev_i + 1] <= step + s:
                            ev_i += 1
                        next_step = int(ev_step[ev_i + 1]) if ev_i + 1 < n_ev else never
                        applied.apply(d_, vals[ev_i])
                        if s:
                            splits.append((k, s, qpos[qa].copy(), qvel[da].copy(), ev_i))
                    mj_step(m_, d_)
            step += n_sub
            if warnings:
                diverged = True
                k_end = k + 1
                break
    finally:
        mujoco.set_mju_user_warning(previous_handler)
    wall = time.perf_counter() - t_wall
    if diverged:
        T = k_end
        t_log, q_log, qd_log, tau_log = t_log[:T], q_log[:T], qd_log[:T], tau_log[:T]
        splits = [sp for sp in splits if sp[0] < T - 1]
    # F_d held over [t_k, t_k+1): its value at the first physics step of the period
    F_log = vals[np.searchsorted(ev_step, np.arange(T) * n_sub, side="right") - 1]
    # Work of the control torques held over [t_k, t_k+1): exactly τ_kᵀ(q_k+1 − q_k).
    dq_log = np.diff(q_log, axis=0)
    W_log = np.zeros(T)
    W_log[1:] = np.cumsum(np.einsum("ij,ij->i", tau_log[:-1], dq_log))
    # Work of the disturbance, piece by piece between the control ticks and any switch inside a period.
    tick_at = np.arange(T) + np.searchsorted([sp[0] for sp in splits], np.arange(T), side="left")
    P = T + len(splits)
    ts, Qs, QDs, Fs = np.empty(P), np.empty((P, n)), np.empty((P, n)), np.empty((P, vals.shape[1]))
    ts[tick_at], Qs[tick_at], QDs[tick_at], Fs[tick_at] = t_log, q_log, qd_log, F_log
    for i, (k, s, qs, qds, e) in enumerate(splits):
        j = tick_at[k] + 1 + sum(1 for sp in splits[:i] if sp[0] == k)
        ts[j], Qs[j], QDs[j], Fs[j] = k * control_dt + s * physics_dt, qs, qds, vals[e]
    W_ext, tau_ext_all = applied.work(ts, Qs, QDs, Fs)
    S_all = np.concatenate([[0.0], np.cumsum(W_ext)])
    S_log = S_all[tick_at]
    text_log = tau_ext_all[tick_at]
    f_ext = F_log @ disturbance.wrench_matrix(f_frame).T if f_frame is not None else np.zeros((T, 6))

    settings = {
        "robot": robot.name, "robot_source": robot.source, "model_source": sm.source,
        "duration_s": float(duration), "control_rate_hz": float(control_rate), "physics_dt_s": float(physics_dt),
        "integrator": sm.integrator, "q0": q0.tolist(), "qd0": qd0.tolist(),
        "controller": controller.describe(),
        "disturbance": None if disturbance is None else disturbance.describe(),
        "energy_rtol": ENERGY_RTOL, "energy_atol_J": ENERGY_ATOL, "gain_rtol": GAIN_RTOL,
        "settling_band": SETTLING_BAND, "mujoco_version": mujoco.__version__,
        "inertia_floor_added": sm.inertia_added, "mujoco_warnings": warnings,
        "disturbance_ports": sorted(sm_run.port_ids),
    }
    if q_ref is None and hasattr(controller, "q_star"):
        q_ref = controller.q_star
    if q_ref is not None:
        settings["q_ref"] = as_vector("q_ref", q_ref, n).tolist()
    res = SimResult(
        name=name, t=t_log, q=q_log, qd=qd_log, tau=tau_log, tau_ext=text_log, f_ext=f_ext, F_d=F_log,
        supplied=S_log, control_work=W_log, f_ext_frame=f_frame,
        F_labels=[] if disturbance is None else list(disturbance.labels),
        settings=settings, events=[float(e) for e in ev if 0 < e < duration] if disturbance is not None else [],
        wall_time=wall, diverged=diverged,
    )
    _analyse(res, controller, performance, disturbance)
    return res


# --------------------------------------------------------------------------------------------
# Analysis of a run
# --------------------------------------------------------------------------------------------


def _trapz_cumulative(t: np.ndarray, f: np.ndarray) -> np.ndarray:
    out = np.zeros_like(t)
    if t.size > 1:
        out[1:] = np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))
    return out


def _l2(t: np.ndarray, y: np.ndarray) -> float:
    """‖y‖₂ over the run (trapezoidal rule), y of shape (T, p)."""
    if t.size < 2:
        return 0.0
    s = np.sum(y * y, axis=1)
    return math.sqrt(float(np.sum(0.5 * (s[1:] + s[:-1]) * np.diff(t))))


def _l2_held(t: np.ndarray, F: np.ndarray) -> float:
    """‖F‖₂ of a signal held constant over [t_k, t_k+1) (exact)."""
    if t.size < 2:
        return 0.0
    return math.sqrt(float(np.sum(np.sum(F[:-1] ** 2, axis=1) * np.diff(t))))


def _linear_response(plant, K: np.ndarray, t: np.ndarray, F: np.ndarray) -> np.ndarray:
    """y of the closed loop ẋ = (A − B1K)x + B2F, y = Cx, x(0) = 0, F held over each interval."""
    from scipy.linalg import expm

    A = plant.A - plant.B1 @ K
    B = plant.B2
    nx, m = B.shape
    dt = float(t[1] - t[0])
    aug = np.zeros((nx + m, nx + m))
    aug[:nx, :nx] = A * dt
    aug[:nx, nx:] = B * dt
    E = expm(aug)
    Phi, Gam = E[:nx, :nx], E[:nx, nx:]
    x = np.zeros(nx)
    X = np.empty((t.size, nx))
    for k in range(t.size):
        X[k] = x
        x = Phi @ x + Gam @ F[k]
    return X @ plant.C.T


def _sampled_spectral_radius(lin, q_star: np.ndarray, control_rate: float) -> float | None:
    """Largest |eigenvalue| of the linear loop (7) at q* with the torque held over each control period."""
    from scipy.linalg import expm

    h_lin, Kfb = lin
    try:
        P = linearize(h_lin, h_lin, q_star, np.zeros(h_lin.dim), np.zeros(h_lin.dim))
    except ValueError:
        return None
    N = P.n
    dt = 1.0 / control_rate
    aug = np.zeros((3 * N, 3 * N))
    aug[:2 * N, :2 * N] = P.A * dt
    aug[:2 * N, 2 * N:] = P.B1 * dt
    E = expm(aug)
    return float(np.max(np.abs(np.linalg.eigvals(E[:2 * N, :2 * N] - E[:2 * N, 2 * N:] @ Kfb))))


def segment_metrics(t: np.ndarray, dev: np.ndarray, events, band: float = SETTLING_BAND) -> dict:
    """Peak deviation, overshoot and settling time of each coordinate of ``dev``.

    The run is cut into segments at the disturbance switching times (and t = 0).
    Within a segment a coordinate moves from its value at the start to its value
    at the end; its overshoot is the largest excursion beyond the end value, in
    the direction of the move, relative to the size of the move; its settling
    time is the time from the segment start until it stays within ``band`` ×
    the move of the end value.  A coordinate still outside the band in the last
    tenth of a segment has not settled (settling time None).  Segments in which a
    coordinate moves by less than `MIN_MOVE` × its peak deviation, or by less
    than `MOVE_ATOL` (1e-9 m or rad), are not counted for it (e.g. the small
    coupled motion of y while a force acts along x); a coordinate with no such
    segment has overshoot 0 and settling time 0 if its peak deviation reaches
    `MOVE_ATOL`, and None (not measured: it did not move, e.g. round-off of a
    run at rest) if it does not.

    Parameters
    ----------
    t : ndarray, shape (T,)
    dev : ndarray, shape (T, N)
        z − z_ref per coordinate.
    events : sequence of float
        Switching times, s.

    Returns
    -------
    dict
        ``peak`` (N,), ``overshoot`` (N,) fraction or None, ``settling_time`` (N,) s or None.
    """
    T, N = dev.shape
    cuts = [0] + [int(np.searchsorted(t, e - 1e-12)) for e in events if t[0] < e < t[-1]] + [T]
    cuts = sorted(set(cuts))
    peak = np.max(np.abs(dev), axis=0) if T else np.zeros(N)
    over = np.zeros(N)
    settle: list[float | None] = [0.0] * N
    for a, b in zip(cuts[:-1], cuts[1:]):
        if b - a < 2:
            continue
        seg = dev[a:b]
        ts = t[a:b]
        for i in range(N):
            delta = seg[-1, i] - seg[0, i]
            if abs(delta) < max(MIN_MOVE * peak[i], MOVE_ATOL):
                continue
            s = math.copysign(1.0, delta)
            over[i] = max(over[i], max(0.0, float(np.max(s * (seg[:, i] - seg[-1, i])))) / abs(delta))
            outside = np.nonzero(np.abs(seg[:, i] - seg[-1, i]) > band * abs(delta))[0]
            if outside.size == 0:
                ts_i = 0.0
            else:
                last = int(outside[-1])
                ts_i = None if last >= int(0.9 * (b - a)) else float(ts[min(last + 1, b - a - 1)] - ts[0])
            if settle[i] is not None:
                settle[i] = None if ts_i is None else max(settle[i], ts_i)
    still = peak < MOVE_ATOL
    return {"peak": peak.tolist(), "overshoot": [None if still[i] else float(over[i]) for i in range(N)],
            "settling_time": [None if still[i] else settle[i] for i in range(N)]}


def _analyse(res: SimResult, controller: Controller, perf: Performance | None, dist: Disturbance | None) -> None:
    t, q, qd = res.t, res.q, res.qd
    T = t.size
    checks: list[Claim] = []
    checks.append(Claim("simulation finite", not res.diverged,
                        f"MuJoCo stopped at t = {t[-1]:.4g} s: {'; '.join(res.settings['mujoco_warnings'])}"
                        if res.diverged
                        else f"{T} samples, no numerical blow-up"))
    metrics: dict = {}
    # what drives the run: a disturbance that is not identically zero, a start away from rest at the
    # reference, or a reference that moves (set below once z_c_ref is known)
    q_ref = res.settings.get("q_ref")
    off = 0.0 if q_ref is None or not T else float(np.max(np.abs(q[0] - np.asarray(q_ref))))
    excitation = {"disturbance": bool(dist is not None and T and np.any(res.F_d != 0.0)),
                  "initial_state": bool(T and (off > MOVE_ATOL or np.any(qd[0] != 0.0))),
                  "reference": False}
    q_lin = perf.q_star if perf is not None else np.asarray(getattr(controller, "q_star", q[0]), dtype=float)
    lin = controller.linear_feedback(q_lin)
    h_c = getattr(controller, "h_c", None)
    if h_c is None and lin is not None:
        h_c = lin[0]
    if h_c is not None:
        res.c_labels = list(h_c.labels)
        res.z_c = TaskKinematics(h_c).evaluate_many(q, jacobian=False)[0]
        r = getattr(controller, "r", None)
        zr = controller.task_reference(t)
        if zr is not None:  # a tracking controller: the reference may move, shape (T, N)
            res.z_c_ref = zr[0] if zr.size and np.all(zr == zr[0]) else zr
            excitation["reference"] = bool(np.ndim(res.z_c_ref) == 2)
        else:
            res.z_c_ref = np.asarray(r, dtype=float) if r is not None else h_c.value(q_lin)
    if perf is not None:
        h_d = perf.h_d
        res.d_labels = list(h_d.labels)
        res.z_d, J_d = TaskKinematics(h_d).evaluate_many(q)
        zdd = np.einsum("tij,tj->ti", J_d, qd)
        res.z_d_ref = h_d.value(perf.q_star)
        res.y = np.hstack([(res.z_d - res.z_d_ref) @ perf.W1.T, zdd @ perf.W2.T])
    # storage and energy balance
    H, p = controller.energy_series(q, qd) if T else (None, None)
    if H is not None:
        res.H_d = H
        if p is not None:
            res.dissipated = _trapz_cumulative(t, p)
        resid = res.energy_residual
        scale = max(float(np.max(np.abs(res.supplied))), float(np.max(np.abs(res.H_d - res.H_d[0]))),
                    float(res.dissipated[-1]) if res.dissipated is not None else 0.0)
        tol = ENERGY_RTOL * scale + ENERGY_ATOL
        worst = int(np.argmax(resid))
        err = res.energy_balance_error
        metrics["energy"] = {
            "supplied_J": float(res.supplied[-1]), "storage_change_J": float(res.H_d[-1] - res.H_d[0]),
            "dissipated_J": None if res.dissipated is None else float(res.dissipated[-1]),
            "max_residual_J": float(resid[worst]), "tolerance_J": tol, "scale_J": scale,
            "max_balance_error_J": None if err is None else float(np.max(np.abs(err))),
        }
        checks.append(Claim(
            "energy balance H_d(t) − H_d(0) ≤ ∫F_dᵀż_d dt", bool(resid[worst] <= tol),
            f"max over t of H_d(t) − H_d(0) − ∫F_dᵀż_d = {resid[worst]:.4g} J at t = {t[worst]:.3f} s "
            f"(tolerance {tol:.3g} J = {ENERGY_RTOL:g} × {scale:.4g} J + {ENERGY_ATOL:g} J)"
            + ("" if err is None else f"; |balance with dissipation| ≤ {np.max(np.abs(err)):.3g} J")))
    metrics["excitation"] = excitation
    excited = any(excitation.values())
    if not excited:
        checks.append(Claim("excitation", False,
                            "none: F_d ≡ 0, the arm starts at rest at its reference and the reference holds; "
                            "the L2 gain, overshoot and settling time are not measured and the energy balance "
                            "holds trivially", required=False))
    # L2 gain
    if perf is not None and not excitation["disturbance"] and T > 1:
        hn = None
        if lin is not None and (dist is None or list(dist.labels) == list(perf.h_d.labels)):
            from impedance_synth.analysis.hinf_norm import hinf_norm

            try:
                hn = float(hinf_norm(linearize(lin[0], perf.h_d, perf.q_star, perf.W1, perf.W2), lin[1]))
            except ValueError:
                hn = None
        metrics["l2_gain"] = {"measured": None, "gamma": perf.gamma, "hinf_norm": hn, "linear_prediction": None,
                              "nonlinear_vs_linear": None, "norm_F_d": 0.0, "norm_y": None,
                              "not_measured": f"{NO_EXCITATION} (F_d ≡ 0)"}
        if perf.gamma is not None:
            checks.append(Claim("measured L2 gain ≤ γ (Theorem 1, local)", False,
                                f"{NO_EXCITATION} (F_d ≡ 0): ‖y‖₂/‖F_d‖₂ is undefined; "
                                f"γ = {perf.gamma:.4g}",
                                required=False))
    if perf is not None and excitation["disturbance"] and T > 1:
        nF = _l2_held(t, res.F_d)
        ny = _l2(t, res.y)
        gain = ny / nF if nF > 0 else math.nan
        gains = {"measured": gain, "gamma": perf.gamma, "hinf_norm": None, "linear_prediction": None,
                 "nonlinear_vs_linear": None, "norm_F_d": nF, "norm_y": ny}
        same_port = list(dist.labels) == list(perf.h_d.labels)
        if lin is not None and same_port:
            from impedance_synth.analysis.hinf_norm import hinf_norm

            h_lin, Kfb = lin
            try:
                plant = linearize(h_lin, perf.h_d, perf.q_star, perf.W1, perf.W2)
            except ValueError:
                plant = None
            if plant is not None:
                hn = float(hinf_norm(plant, Kfb))
                res.y_lin = _linear_response(plant, Kfb, t, res.F_d)
                gl = _l2(t, res.y_lin) / nF if nF > 0 else math.nan
                diff = _l2(t, res.y - res.y_lin) / max(_l2(t, res.y_lin), 1e-300)
                gains.update(hinf_norm=hn, linear_prediction=gl, nonlinear_vs_linear=diff)
                checks.append(Claim("measured L2 gain ≤ linear H∞ norm", bool(gain <= hn * (1 + GAIN_RTOL)),
                                    f"{gain:.4g} vs ‖F_d → y‖∞ = {hn:.4g} at q* (slack {GAIN_RTOL:g}); "
                                    f"linear prediction for this F_d {gl:.4g}, "
                                    f"‖y − y_lin‖₂/‖y_lin‖₂ = {diff:.3g}", required=False))
        if perf.gamma is not None and same_port:
            checks.append(Claim("measured L2 gain ≤ γ (Theorem 1, local)", bool(gain <= perf.gamma * (1 + GAIN_RTOL)),
                                f"‖y‖₂/‖F_d‖₂ = {gain:.4g} vs γ = {perf.gamma:.4g}"))
        metrics["l2_gain"] = gains
    if lin is not None and T > 1:
        rho = _sampled_spectral_radius(lin, q_lin, res.settings["control_rate_hz"])
        if rho is not None:
            metrics["sampled_spectral_radius"] = rho
            checks.append(Claim("sampled-data loop stable at q*", bool(rho < 1.0),
                                f"spectral radius of the zero-order-hold closed loop (7) at "
                                f"{res.settings['control_rate_hz']:g} Hz = {rho:.6f}", required=False))
    which = "z_d" if res.z_d is not None else ("z_c" if res.z_c is not None else "q")
    dev, labels = res.deviation(which)
    sm = segment_metrics(t, dev, res.events)
    tracking = which == "z_c" and res.z_c_ref is not None and np.ndim(res.z_c_ref) == 2
    if tracking or not excited:  # step-response measures: not defined against a moving reference or without
        sm["overshoot"] = [None] * dev.shape[1]  # a step (a run at rest would measure its round-off)
        sm["settling_time"] = [None] * dev.shape[1]
    metrics["coordinates"] = {"which": which, "labels": labels, "tracking": tracking, **sm,
                              "rms": np.sqrt(np.mean(dev**2, axis=0)).tolist() if T else [],
                              "final_deviation": dev[-1].tolist() if T else []}
    metrics["peak_torque"] = {"per_joint": np.max(np.abs(res.tau), axis=0).tolist() if T else [],
                              "max": float(np.max(np.abs(res.tau))) if T else 0.0}
    res.metrics = metrics
    res.checks = checks
