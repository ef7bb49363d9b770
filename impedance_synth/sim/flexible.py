"""Time simulation of a flexible-joint arm under the law (39) with the outer loop (44).

Donaire et al., §III-D, §III-E and §IV-B: the robot (1)–(2) — links by the `Robot`'s Pinocchio
model (ABA for q̈, CRBA for M(q), RNEA for C q̇ + g), motors ``J θ̈ = τ − τ_a`` by hand — in
closed loop with::

    τ   = K_F(q) τ_e − K_G(q) τ_a − K_F(q) (C(q, q̇) q̇ + g(q)) + K_H τ_u          (39)
    τ_u = −K_φ (φ − φ_d) − D_φ φ̇ + ḡ(φ)                                          (44)

with K_F(q), K_G(q) from (13)–(14) at the current M(q) and φ from (42).  The closed loop is then
the flexible-joint robot ``(J_e, K_e, D_e)`` driven by τ_u (40), which :func:`simulate_flexible` can also
integrate directly (:func:`shaped_robot`) to check that both give the same trajectories.  The
target (45), ``M(q) q̈ + (C(q, q̇) + D_θ) q̇ + K_θ (q − q_d) = τ_e``, is :func:`simulate_target`.

Gravity compensation ḡ (Ott et al. 2008, the paper's [10]): ``ḡ(φ) = g(q̄(φ))`` where q̄(φ)
is the link position at which the shaped spring holds the links against gravity,
``K_e(φ − q̄) = g(q̄)``, found by the fixed-point iteration ``q̄ ← φ − K_e⁻¹ g(q̄)`` (a
contraction while ‖K_e⁻¹ ∂g/∂q‖ < 1).  With ``φ_d = q_d + K_e⁻¹ g(q_d)`` the equilibrium at
τ_e = 0 is exactly ``q = q_d``.

Why not MuJoCo: MuJoCo has no built-in elasticity between a motor rotor and a link — a joint's
stiffness springs it to a fixed reference position and ``armature`` adds rotor inertia rigidly
to the joint.  Modelling (1)–(2) there needs an extra body per joint and the coupling spring as
a user force, whereas the two-state model is a few lines on top of Pinocchio's ABA.

Integration: scipy ``solve_ivp`` (default RK45 with tight tolerances), split at the switching
times of the inputs so that steps never straddle a discontinuity.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from impedance_synth.core.validate import as_vector, check_spd
from impedance_synth.core.validate import as_square
from impedance_synth.design.flexible import closed_loop_storage
from impedance_synth.robots.flexible import FlexibleJointRobot
from impedance_synth.robots.robot import Robot
from impedance_synth.core.errors import InputError, SimulationError

__all__ = [
    "StepTorque",
    "FlexibleController",
    "FlexibleSimResult",
    "TargetSimResult",
    "shaped_robot",
    "simulate_flexible",
    "simulate_shaped",
    "simulate_target",
    "gravity_compensation",
]


# --------------------------------------------------------------------------------------------
# Inputs
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StepTorque:
    """External torque ``τ_e(t) = value · e_joint`` for ``t ≥ t_on``, else 0.

    Parameters
    ----------
    n : int
        Number of joints.
    joint : int
        0-based index of the joint the torque acts on (§IV-B: joint 2, index 1).
    value : float
        Torque, N·m (§IV-B: 10 N·m).
    t_on : float
        Switching time, s.
    """

    n: int
    joint: int
    value: float
    t_on: float = 0.0

    def __post_init__(self) -> None:
        if not 0 <= int(self.joint) < int(self.n):
            raise InputError(f"StepTorque.joint must be in 0..{self.n - 1} (0-based), got {self.joint}")
        if not (math.isfinite(self.value) and math.isfinite(self.t_on)):
            raise InputError(f"StepTorque.value and t_on must be finite, got {self.value}, {self.t_on}")

    @property
    def breaks(self) -> tuple[float, ...]:
        """Times at which τ_e jumps, s."""
        return (float(self.t_on),)

    def __call__(self, t: float) -> np.ndarray:
        out = np.zeros(self.n)
        if t >= self.t_on:
            out[self.joint] = self.value
        return out


def _tau_e_fn(tau_e, n: int) -> tuple[Callable[[float], np.ndarray], tuple[float, ...]]:
    if tau_e is None:
        return (lambda t: np.zeros(n)), ()
    if callable(tau_e):
        return tau_e, tuple(getattr(tau_e, "breaks", ()))
    const = as_vector("tau_e", tau_e, n)
    return (lambda t: const), ()


# --------------------------------------------------------------------------------------------
# Controller (39) + (44)
# --------------------------------------------------------------------------------------------


def gravity_compensation(arm: FlexibleJointRobot, K_e, phi, *, q_start=None, tol: float = 1e-12,
                         max_iter: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """``ḡ(φ) = g(q̄(φ))`` with ``K_e(φ − q̄) = g(q̄)`` (Ott et al. 2008), by fixed-point iteration.

    Parameters
    ----------
    arm : FlexibleJointRobot
    K_e : array_like, shape (n, n)
        Shaped joint stiffness, N·m/rad.
    phi : array_like, shape (n,)
        Shaped motor position, rad.
    q_start : array_like, shape (n,), optional
        Starting guess of q̄ (default φ).

    Returns
    -------
    gbar : ndarray, shape (n,)
        N·m.
    qbar : ndarray, shape (n,)
        rad.
    """
    K_e_inv = np.linalg.inv(np.asarray(K_e, dtype=float))
    phi = as_vector("phi", phi, arm.n)
    qbar = phi.copy() if q_start is None else as_vector("q_start", q_start, arm.n).copy()
    return _gbar(arm, K_e_inv, phi, qbar, tol, max_iter)


def _gbar(arm: FlexibleJointRobot, K_e_inv: np.ndarray, phi: np.ndarray, qbar: np.ndarray, tol: float = 1e-12,
          max_iter: int = 50) -> tuple[np.ndarray, np.ndarray]:
    bound = tol * max(1.0, float(np.max(np.abs(phi))))
    for _ in range(max_iter):
        g = arm._g(qbar)
        new = phi - K_e_inv @ g
        step = float(np.max(np.abs(new - qbar)))
        qbar = new
        if step <= bound:
            return arm._g(qbar), qbar
    raise SimulationError("gravity compensation: the iteration q̄ ← φ − K_e⁻¹ g(q̄) did not converge "
                       "(K_e too soft against gravity)")


@dataclass
class FlexibleController:
    """The law (39) with the outer loop (44), for a flexible-joint arm.

    Parameters
    ----------
    arm : FlexibleJointRobot
    J_e : array_like, shape (n, n)
        Shaped motor inertia, SPD, kg·m².
    K_e : array_like, shape (n, n)
        Shaped joint stiffness, SPD, N·m/rad; ``D_e = D K⁻¹ K_e`` must be symmetric.
    K_phi, D_phi : array_like, shape (n, n), optional
        Gains of (44) (§IV-B: ``K_φ = K_θ``, ``D_φ = D_θ``); default 0 (τ_u = ḡ(φ) or 0).
    q_d : array_like, shape (n,), optional
        Desired link position, rad (default zeros); ``φ_d = q_d + K_e⁻¹ g(q_d)``.
    gravity_compensation : bool
        Add ḡ(φ) to τ_u (44).
    outer_loop : bool
        ``False`` gives τ_u = 0 (the passivity experiment of Proposition 2, no input).
    """

    arm: FlexibleJointRobot
    J_e: np.ndarray
    K_e: np.ndarray
    K_phi: np.ndarray | None = None
    D_phi: np.ndarray | None = None
    q_d: np.ndarray | None = None
    gravity_compensation: bool = True
    outer_loop: bool = True
    _qbar: np.ndarray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        n = self.arm.n
        self.J_e = check_spd("J_e", as_square("J_e", self.J_e, n))
        self.K_e = check_spd("K_e", as_square("K_e", self.K_e, n))
        self.K_phi = np.zeros((n, n)) if self.K_phi is None else as_square("K_phi", self.K_phi, n)
        self.D_phi = np.zeros((n, n)) if self.D_phi is None else as_square("D_phi", self.D_phi, n)
        self.q_d = np.zeros(n) if self.q_d is None else as_vector("q_d", self.q_d, n)
        self.D_e = self.arm.D @ np.linalg.solve(self.arm.K, self.K_e)
        scale = max(float(np.max(np.abs(self.D_e))), 1e-300)
        if np.max(np.abs(self.D_e - self.D_e.T)) > 1e-9 * scale and np.max(np.abs(self.D_e)) > 0:
            raise InputError("D_e = D K⁻¹ K_e must be symmetric (Donaire et al., Proposition 2)")
        JKi = self.arm.J @ np.linalg.inv(self.arm.K)
        self._JKi_dK = JKi @ (self.K_e - self.arm.K)                # J K⁻¹ (K_e − K)
        self.K_H = JKi @ self.K_e @ np.linalg.inv(self.J_e)         # (15)
        self._Ta, self._Tb = _phi_maps(self.arm, self.K_e)
        self._K_e_inv = np.linalg.inv(self.K_e)
        self._I = np.eye(n)
        g_d = self.arm.gravity(self.q_d) if self.gravity_compensation else np.zeros(n)
        self.phi_d = self.q_d + np.linalg.solve(self.K_e, g_d)

    def gains(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(K_F(q), K_G(q), K_H)`` of (13)–(15) at the link inertia M(q)."""
        Mi = np.linalg.inv(self.arm._M(np.asarray(q, dtype=float)))
        K_F = -self._JKi_dK @ Mi
        return K_F, self.K_H - K_F - self._I, self.K_H

    def phi(self, q, theta, qd=None, thetad=None):
        """φ (42) and, with velocities, φ̇."""
        phi = self._Ta @ q + self._Tb @ theta
        if qd is None:
            return phi, None
        return phi, self._Ta @ qd + self._Tb @ thetad

    def tau_u(self, phi, phid) -> np.ndarray:
        """Outer loop (44), N·m."""
        n = self.arm.n
        if not self.outer_loop:
            return np.zeros(n)
        out = -self.K_phi @ (phi - self.phi_d) - self.D_phi @ phid
        if self.gravity_compensation:
            start = phi.copy() if self._qbar is None else self._qbar
            gbar, self._qbar = _gbar(self.arm, self._K_e_inv, phi, start)
            out = out + gbar
        return out

    def torque(self, q, qd, theta, thetad, tau_e) -> tuple[np.ndarray, np.ndarray]:
        """Motor torque τ of (39) and the τ_u used, both shape (n,), N·m."""
        arm = self.arm
        K_F, K_G, K_H = self.gains(q)
        tau_a = arm.K @ (theta - q) + arm.D @ (thetad - qd)
        phi, phid = self.phi(q, theta, qd, thetad)
        tu = self.tau_u(phi, phid)
        tau = K_F @ (tau_e - arm._nle(q, qd)) - K_G @ tau_a + K_H @ tu
        return tau, tu

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Rest at the equilibrium of (39)+(44): ``q = q_d``, ``K(θ − q) = g(q_d)`` (or g = 0 without ḡ)."""
        theta = self.arm.static_motor_position(self.q_d) if self.gravity_compensation else self.q_d.copy()
        return self.q_d.copy(), theta


def _phi_maps(arm: FlexibleJointRobot, K_e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T_a, T_b) of φ = T_a q + T_b θ (42): K_e⁻¹(K_e − K) and K_e⁻¹K."""
    return np.linalg.solve(K_e, K_e - arm.K), np.linalg.solve(K_e, arm.K)


def shaped_robot(arm: FlexibleJointRobot, J_e, K_e) -> FlexibleJointRobot:
    """The closed loop (40) as a flexible-joint robot: the same links, motor (J_e, K_e, D K⁻¹ K_e)."""
    K_e = as_square("K_e", K_e, arm.n)
    D_e = arm.D @ np.linalg.solve(arm.K, K_e)
    return FlexibleJointRobot(arm.link, J_e, K_e, 0.5 * (D_e + D_e.T), name=f"{arm.name} (shaped)",
                              source="closed loop (40): J_e, K_e, D_e = D K⁻¹ K_e")


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


@dataclass
class FlexibleSimResult:
    """Trajectory of a flexible-joint arm (samples in rows).

    Attributes
    ----------
    t : ndarray, shape (T,)
        s.
    q, qd, theta, thetad : ndarray, shape (T, n)
        Link and motor positions (rad) and velocities (rad/s).
    phi, phid : ndarray, shape (T, n)
        φ of (42) and φ̇ (for the shaped robot: its own motor coordinates).
    tau, tau_u, tau_e : ndarray, shape (T, n)
        Motor torque (39), outer-loop input (44), external torque, N·m.
    storage : ndarray, shape (T,)
        ``H_NCL`` (41), J (zero reference of V as in the Robot's model).
    label : str
    wall_time_s : float
    status : str
        solve_ivp's message.
    n_rhs : int
        Right-hand-side evaluations.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    theta: np.ndarray
    thetad: np.ndarray
    phi: np.ndarray
    phid: np.ndarray
    tau: np.ndarray
    tau_u: np.ndarray
    tau_e: np.ndarray
    storage: np.ndarray
    label: str = ""
    wall_time_s: float = math.nan
    status: str = ""
    n_rhs: int = 0

    def plot(self, joint: int = 1, *, target=None, ax=None):
        """Link position of ``joint`` (0-based) against time; see `plots_flexible.plot_time_response`."""
        from impedance_synth.plotting.flexible import plot_time_response

        return plot_time_response([self], joint=joint, target=target, ax=ax)


@dataclass
class TargetSimResult:
    """Trajectory of the target dynamics (45): t (T,), q and qd (T, n), tau_e (T, n)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau_e: np.ndarray
    label: str = "target (45)"
    wall_time_s: float = math.nan


# --------------------------------------------------------------------------------------------
# Integration
# --------------------------------------------------------------------------------------------


def _segments(t_final: float, breaks: Sequence[float]) -> list[tuple[float, float]]:
    pts = sorted({0.0, float(t_final)} | {float(b) for b in breaks if 0.0 < b < t_final})
    return list(zip(pts[:-1], pts[1:]))


def _integrate(rhs, x0, t_final, breaks, t_eval, method, rtol, atol, max_step):
    """solve_ivp on each interval between switching times; samples at ``t_eval``.

    A sample at a switching time is taken from the later interval (after the switch).
    """
    ts, xs, msgs = [], [], []
    x = np.asarray(x0, dtype=float)
    segs = _segments(t_final, breaks)
    for i, (a, b) in enumerate(segs):
        last = i == len(segs) - 1
        te = t_eval[(t_eval >= a) & ((t_eval <= b) if last else (t_eval < b))]
        sol = solve_ivp(rhs, (a, b), x, method=method, rtol=rtol, atol=atol, max_step=max_step,
                        t_eval=np.unique(np.concatenate([te, [b]])))
        if not sol.success:
            raise SimulationError(f"simulation failed at t = {sol.t[-1] if sol.t.size else a:.4g} s: {sol.message}")
        x = sol.y[:, -1]
        keep = np.isin(sol.t, te)
        ts.append(sol.t[keep])
        xs.append(sol.y.T[keep])
        msgs.append(sol.message)
    return np.concatenate(ts), np.vstack(xs), "; ".join(sorted(set(msgs)))


def simulate_flexible(arm: FlexibleJointRobot, controller: FlexibleController | None, t_final: float, *,
             tau_e=None, motor_torque: Callable | None = None, q0=None, theta0=None, qd0=None, thetad0=None,
             n_samples: int = 501, method: str = "RK45", rtol: float = 1e-8, atol: float = 1e-10,
             max_step: float = np.inf, label: str = "", storage_Ke=None, storage_Je=None) -> FlexibleSimResult:
    """Integrate the flexible-joint arm (1)–(2) in closed loop.

    Parameters
    ----------
    arm : FlexibleJointRobot
        The robot (J, K, D and the links).
    controller : FlexibleController or None
        The law (39) + (44).  ``None`` with ``motor_torque`` integrates the arm under any torque
        (e.g. the shaped robot of (40) under τ_u only).
    t_final : float
        Duration, s.
    tau_e : StepTorque, callable t ↦ (n,), array_like (n,), or None
        External torque at the links, N·m.
    motor_torque : callable (t, q, qd, theta, thetad, tau_e) ↦ (n,), optional
        Used when ``controller`` is None.
    q0, theta0, qd0, thetad0 : array_like, shape (n,), optional
        Initial state; default the controller's equilibrium at rest.
    n_samples : int
        Samples returned, evenly spaced over [0, t_final].
    method, rtol, atol, max_step
        Passed to ``scipy.integrate.solve_ivp``.
    label : str
    storage_Ke, storage_Je : array_like, optional
        (J_e, K_e) of the storage H_NCL (41) when ``controller`` is None (default the arm's own K, J:
        then the storage is H_OL (6)).

    Returns
    -------
    FlexibleSimResult
    """
    n = arm.n
    t_final = float(t_final)
    if not (math.isfinite(t_final) and t_final > 0):
        raise InputError(f"t_final must be a positive number of seconds, got {t_final!r}")
    if controller is None and motor_torque is None:
        raise InputError("simulate_flexible needs a controller or a motor_torque function")
    fe, breaks = _tau_e_fn(tau_e, n)
    if controller is not None:
        qa, tha = controller.initial_state()
    else:
        qa, tha = np.zeros(n), np.zeros(n)
    q0 = qa if q0 is None else as_vector("q0", q0, n)
    theta0 = tha if theta0 is None else as_vector("theta0", theta0, n)
    qd0 = np.zeros(n) if qd0 is None else as_vector("qd0", qd0, n)
    thetad0 = np.zeros(n) if thetad0 is None else as_vector("thetad0", thetad0, n)
    x0 = np.concatenate([q0, theta0, qd0, thetad0])
    counter = [0]
    Ji = np.linalg.inv(arm.J)

    def torque(t, q, qd, th, thd, te):
        if controller is not None:
            return controller.torque(q, qd, th, thd, te)
        return np.asarray(motor_torque(t, q, qd, th, thd, te), dtype=float), np.zeros(n)

    def rhs(t, x):
        counter[0] += 1
        q, th, qd, thd = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
        te = fe(t)
        tau, _ = torque(t, q, qd, th, thd, te)
        tau_a = arm.K @ (th - q) + arm.D @ (thd - qd)
        qdd = arm._aba(q, qd, tau_a + te)
        thdd = Ji @ (tau - tau_a)
        return np.concatenate([qd, thd, qdd, thdd])

    t_eval = np.linspace(0.0, t_final, int(n_samples))
    t0 = time.perf_counter()
    t, X, status = _integrate(rhs, x0, t_final, breaks, t_eval, method, rtol, atol, max_step)
    wall = time.perf_counter() - t0
    q, th, qd, thd = X[:, :n], X[:, n:2 * n], X[:, 2 * n:3 * n], X[:, 3 * n:]
    taus, tus, tes = np.zeros_like(q), np.zeros_like(q), np.zeros_like(q)
    for k in range(t.size):
        tes[k] = fe(t[k])
        taus[k], tus[k] = torque(t[k], q[k], qd[k], th[k], thd[k], tes[k])
    if controller is not None:
        J_e, K_e, Ta, Tb = controller.J_e, controller.K_e, controller._Ta, controller._Tb
    else:
        J_e = arm.J if storage_Je is None else as_square("storage_Je", storage_Je, n)
        K_e = arm.K if storage_Ke is None else as_square("storage_Ke", storage_Ke, n)
        Ta, Tb = _phi_maps(arm, K_e)
    phi, phid = q @ Ta.T + th @ Tb.T, qd @ Ta.T + thd @ Tb.T
    Ms = np.array([arm.mass_matrix(qk) for qk in q])
    V = np.array([arm.potential_energy(qk) for qk in q])
    H = closed_loop_storage(Ms, J_e, K_e, q, phi, qd, phid, V)
    return FlexibleSimResult(t=t, q=q, qd=qd, theta=th, thetad=thd, phi=phi, phid=phid, tau=taus, tau_u=tus,
                             tau_e=tes, storage=H, label=label, wall_time_s=wall, status=status, n_rhs=counter[0])


def simulate_shaped(arm: FlexibleJointRobot, controller: FlexibleController, t_final: float, *, tau_e=None,
                    **options) -> FlexibleSimResult:
    """Integrate the closed loop (40) directly: the robot ``(J_e, K_e, D_e)`` driven by τ_u (44) alone.

    Proposition 2 says this is the same motion as `simulate_flexible` of the physical arm under (39):
    the links' q(t) agree and the shaped robot's motor position is φ(t) of (42).  Starts at the
    controller's equilibrium (φ(0) from (42)) unless ``q0``/``theta0`` are given in ``options``
    (``theta0`` is then φ(0)).

    Parameters
    ----------
    arm : FlexibleJointRobot
        The physical robot (its links and its J, K, D define ``D_e = D K⁻¹ K_e``).
    controller : FlexibleController
        Supplies J_e, K_e and the outer loop (44).
    t_final : float
        s.
    tau_e, options
        As in :func:`simulate_flexible`.
    """
    shaped = shaped_robot(arm, controller.J_e, controller.K_e)
    if "q0" not in options and "theta0" not in options:
        q0, th0 = controller.initial_state()
        options["q0"], options["theta0"] = q0, controller.phi(q0, th0)[0]

    def motor_torque(t, q, qd, phi, phid, te):
        return controller.tau_u(phi, phid)

    label = options.pop("label", "closed loop (40)")
    return simulate_flexible(shaped, None, t_final, tau_e=tau_e, motor_torque=motor_torque, storage_Je=controller.J_e,
                    storage_Ke=controller.K_e, label=label, **options)


def simulate_target(robot: Robot, K_theta, D_theta, q_d, t_final: float, *, tau_e=None, q0=None, qd0=None,
                    n_samples: int = 501, method: str = "RK45", rtol: float = 1e-8, atol: float = 1e-10,
                    label: str = "target (45)") -> TargetSimResult:
    """Integrate the target dynamics (45): ``M(q) q̈ + (C(q, q̇) + D_θ) q̇ + K_θ (q − q_d) = τ_e``.

    Gravity is absent from (45) (it is compensated); the link inertia and Coriolis terms are the
    Robot's (ABA with ``τ = τ_e − D_θ q̇ − K_θ(q − q_d) + g(q)``).

    Parameters
    ----------
    robot : Robot
        Link side.
    K_theta : array_like, shape (n, n) or (n,)
        Target stiffness, N·m/rad (§IV-B: 1000 on every joint).
    D_theta : array_like, shape (n, n) or (n,)
        Target damping, N·m·s/rad (§IV-B: 135 on joints 1–4, 13.5 on 5–7).
    q_d : array_like, shape (n,)
        Rest position, rad.
    t_final : float
        s.
    tau_e : as in :func:`simulate_flexible`
    """
    n = robot.n
    Kt = check_spd("K_theta", as_square("K_theta", K_theta, n))
    Dt = as_square("D_theta", D_theta, n)
    q_d = as_vector("q_d", q_d, n)
    fe, breaks = _tau_e_fn(tau_e, n)
    x0 = np.concatenate([q_d if q0 is None else as_vector("q0", q0, n), np.zeros(n) if qd0 is None else as_vector("qd0", qd0, n)])

    import pinocchio as pin

    model, data = robot.model, robot.data

    def rhs(t, x):
        q, qd = x[:n], x[n:]
        tau = fe(t) - Dt @ qd - Kt @ (q - q_d) + pin.computeGeneralizedGravity(model, data, q)
        return np.concatenate([qd, pin.aba(model, data, q, qd, tau)])

    t_eval = np.linspace(0.0, float(t_final), int(n_samples))
    t0 = time.perf_counter()
    t, X, _ = _integrate(rhs, x0, float(t_final), breaks, t_eval, method, rtol, atol, np.inf)
    tes = np.array([fe(tk) for tk in t])
    return TargetSimResult(t=t, q=X[:, :n], qd=X[:, n:], tau_e=tes, label=label, wall_time_s=time.perf_counter() - t0)
