"""The checks of a design's claims on a simulated run (Larby & Forni, Theorem 1), and `analyse`,
which fills a `SimResult` with them and with its metrics.

* **energy balance** (passivity): H_d(t) − H_d(0) ≤ ∫₀ᵗ F_dᵀ ż_d dτ for all t, H_d the
  controller's storage (1), within `ENERGY_RTOL` of the energy scale of the run (plus
  `ENERGY_ATOL`).
* **L2 gain**: ‖y‖₂ / ‖F_d‖₂ with y = [W1 (z_d − z_d*); W2 ż_d] (eqs (5), (7b)) over the run,
  next to the bound γ, the linear H∞ norm of the plant (7) at q* under the same gains, and the
  gain of the linear closed loop driven by the same F_d(t) (the "linear prediction").
* **sampled-data stability**: the spectral radius of the linear loop (7) at q* with the torque
  held over each control period.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from impedance_synth.core.claims import Claim, Value
from impedance_synth.core.noise import noise_atol
from impedance_synth.design.sampled import loop_radius, zoh
from impedance_synth.opspace.linearize import linearize
from impedance_synth.sim.controllers.base import Controller
from impedance_synth.sim.disturbances import Disturbance
from impedance_synth.sim.kinematics import TaskKinematics
from impedance_synth.sim.metrics import (MOVE_ATOL, NO_EXCITATION, Performance, coordinate_metrics,
                                         self_motion_metrics,
                                         cumulative_trapezoid, l2_norm, l2_norm_held)
from impedance_synth.sim.result import SimResult

__all__ = ["analyse", "energy_balance", "l2_gain", "linear_response", "sampled_spectral_radius",
           "ENERGY_RTOL", "ENERGY_ATOL", "GAIN_RTOL", "ENERGY_NOISE_REL", "RATIO_ATOL"]

#: Tolerance of the energy-balance check, relative to the energy scale of the run
#: (largest of |∫F_dᵀż_d|, |H_d(t) − H_d(0)| and the dissipated energy).
ENERGY_RTOL = 1e-3
#: Absolute floor of the energy-balance tolerance, J.
ENERGY_ATOL = 1e-9
#: Relative slack of "measured L2 gain ≤ γ" and "≤ linear H∞ norm".
GAIN_RTOL = 0.05

# The numbers of the checks are claim values (`impedance_synth.core.claims.Value`): a gain, an
# energy or a spectral radius is held to the default relative tolerance, and the numbers that
# are zero in exact arithmetic to an absolute one:
#: The level below which an energy of a run means round-off, relative to the energy scale of
#: the run (rounded to its decade, `impedance_synth.core.noise`).  The energy residual
#: H_d(t) − H_d(0) − ∫F_dᵀż_d starts at 0 and stays at round-off while nothing dissipates
#: (2e-15 J beside an energy scale of 6e-4 J for the 2-link arm); a re-run on another machine
#: changes it by round-off grown through the stable loop, and 1e-9 of the scale (10⁶ ε) is far
#: above that and 10⁶ below the check's own tolerance `ENERGY_RTOL`.
ENERGY_NOISE_REL = 1e-9
#: Absolute tolerance of a dimensionless relative difference of two signals (‖y − y_lin‖₂ /
#: ‖y_lin‖₂): zero for a linear plant, where it is round-off of the two responses.
RATIO_ATOL = 1e-9


# --------------------------------------------------------------------------------------------
# The linear loop (7) at q*
# --------------------------------------------------------------------------------------------


def linear_response(plant, K: np.ndarray, t: np.ndarray, F: np.ndarray) -> np.ndarray:
    """y of the closed loop ẋ = (A − B1K)x + B2F, y = Cx, x(0) = 0, F held over each interval.

    Parameters
    ----------
    plant : LinearPlant
    K : ndarray, shape (N, 2N)
    t : ndarray, shape (T,)
        Evenly spaced sample times, s.
    F : ndarray, shape (T, m)

    Returns
    -------
    ndarray, shape (T, p)
    """
    loop = zoh(dataclasses.replace(plant, A=plant.A - plant.B1 @ K), float(t[1] - t[0]))
    x = np.zeros(loop.Phi.shape[0])
    X = np.empty((t.size, x.size))
    for k in range(t.size):
        X[k] = x
        x = loop.Phi @ x + loop.G2 @ F[k]
    return X @ plant.C.T


def sampled_spectral_radius(lin, q_star: np.ndarray, control_rate: float, delay: int = 0) -> float | None:
    """Largest |eigenvalue| of the linear loop (7) at q* with the torque held over each control period,
    applied ``delay`` periods after it is computed (the loop (D1) of `impedance_synth.design.sampled`).

    ``lin`` is ``(h_c, K)`` of `Controller.linear_feedback`; None where (7) has no linearisation.
    """
    h_lin, Kfb = lin
    try:
        P = linearize(h_lin, h_lin, q_star, np.zeros(h_lin.dim), np.zeros(h_lin.dim))
    except ValueError:
        return None
    return loop_radius(P, Kfb, 1.0 / control_rate, delay)


def _linear_plant(lin, perf: Performance):
    """The plant (7) from F_d to y at q*, or None where it has no linearisation."""
    try:
        return linearize(lin[0], perf.h_d, perf.q_star, perf.W1, perf.W2)
    except ValueError:
        return None


# --------------------------------------------------------------------------------------------
# The checks
# --------------------------------------------------------------------------------------------


def energy_balance(res: SimResult, controller: Controller) -> tuple[dict, Claim] | None:
    """Storage, dissipated energy and the check H_d(t) − H_d(0) ≤ ∫F_dᵀż_d of a run.

    Sets ``res.H_d`` and ``res.dissipated``; returns (``metrics["energy"]``, the claim), or None
    when the controller has no storage function.
    """
    t = res.t
    H, p = controller.energy_series(res.q, res.qd) if t.size else (None, None)
    if H is None:
        return None
    res.H_d = H
    if p is not None:
        res.dissipated = cumulative_trapezoid(t, p)
    resid = res.energy_residual
    scale = max(float(np.max(np.abs(res.supplied))), float(np.max(np.abs(res.H_d - res.H_d[0]))),
                float(res.dissipated[-1]) if res.dissipated is not None else 0.0)
    tol = ENERGY_RTOL * scale + ENERGY_ATOL
    worst = int(np.argmax(resid))
    err = res.energy_balance_error
    metrics = {
        "supplied_J": float(res.supplied[-1]), "storage_change_J": float(res.H_d[-1] - res.H_d[0]),
        "dissipated_J": None if res.dissipated is None else float(res.dissipated[-1]),
        "max_residual_J": float(resid[worst]), "tolerance_J": tol, "scale_J": scale,
        "max_balance_error_J": None if err is None else float(np.max(np.abs(err))),
    }
    return metrics, _energy_claim(res, float(resid[worst]), worst, tol, scale,
                                  None if err is None else float(np.max(np.abs(err))))


def _energy_claim(res: SimResult, resid: float, worst: int, tol: float, scale: float, err: float | None) -> Claim:
    """The claim of `energy_balance`, its numbers as values.

    The residual and the balance error are held to `ENERGY_NOISE_REL` of the energy scale
    absolutely.  Where the residual is at that noise level, the time of its maximum is the
    largest of round-off samples, which another machine draws elsewhere: it is not reported.
    Else the time is held to one control period (a neighbouring sample is the same maximum up
    to round-off where the residual is flat).
    """
    noise = noise_atol(ENERGY_NOISE_REL, scale)
    values = {"resid": Value(resid, "J", atol=noise), "tol": Value(tol, "J"), "rtol": ENERGY_RTOL,
              "scale": Value(scale, "J"), "atol": Value(ENERGY_ATOL, "J")}
    if abs(resid) <= noise:
        where = "(round-off, below {noise:.2g} J)"
        values["noise"] = Value(noise, "J")
    else:
        where = "at t = {t:.3f} s"
        rate = res.settings.get("control_rate_hz")
        values["t"] = Value(float(res.t[worst]), "s", atol=1.0 / float(rate) if rate else 0.0)
    template = ("max over t of H_d(t) − H_d(0) − ∫F_dᵀż_d = {resid:.4g} J " + where
                + " (tolerance {tol:.3g} J = {rtol:g} × {scale:.4g} J + {atol:g} J)")
    if err is not None:
        template += "; |balance with dissipation| ≤ {err:.3g} J"
        values["err"] = Value(err, "J", atol=noise)
    return Claim("energy balance H_d(t) − H_d(0) ≤ ∫F_dᵀż_d dt", bool(resid <= tol), template, values=values)


def l2_gain(res: SimResult, perf: Performance, dist: Disturbance | None, lin, *,
            excited: bool) -> tuple[dict, list[Claim]]:
    """The L2 gain ‖y‖₂/‖F_d‖₂ of a run against γ, the linear H∞ norm and the linear prediction.

    Sets ``res.y_lin`` when the linear prediction is made.  ``excited`` says whether F_d ≢ 0:
    without it the gain is not measured (``metrics["l2_gain"]["not_measured"]``).

    Returns
    -------
    (dict, list of Claim)
        ``metrics["l2_gain"]`` and the checks.
    """
    t = res.t
    same_port = dist is None or list(dist.labels) == list(perf.h_d.labels)
    plant = _linear_plant(lin, perf) if lin is not None and same_port else None
    hn = None
    if plant is not None:
        from impedance_synth.analysis.hinf_norm import hinf_norm

        hn = float(hinf_norm(plant, lin[1]))
    checks: list[Claim] = []
    if not excited:
        gains = {"measured": None, "gamma": perf.gamma, "hinf_norm": hn, "linear_prediction": None,
                 "nonlinear_vs_linear": None, "norm_F_d": 0.0, "norm_y": None,
                 "not_measured": f"{NO_EXCITATION} (F_d ≡ 0)"}
        if perf.gamma is not None:
            checks.append(Claim("measured L2 gain ≤ γ (Theorem 1, local)", False,
                                f"{NO_EXCITATION} (F_d ≡ 0): ‖y‖₂/‖F_d‖₂ is undefined; γ = {{gamma:.4g}}",
                                values={"gamma": float(perf.gamma)}, required=False))
        return gains, checks
    nF = l2_norm_held(t, res.F_d)
    ny = l2_norm(t, res.y)
    gain = ny / nF if nF > 0 else math.nan
    gains = {"measured": gain, "gamma": perf.gamma, "hinf_norm": None, "linear_prediction": None,
             "nonlinear_vs_linear": None, "norm_F_d": nF, "norm_y": ny}
    if plant is not None:
        res.y_lin = linear_response(plant, lin[1], t, res.F_d)
        gl = l2_norm(t, res.y_lin) / nF if nF > 0 else math.nan
        diff = l2_norm(t, res.y - res.y_lin) / max(l2_norm(t, res.y_lin), 1e-300)
        gains.update(hinf_norm=hn, linear_prediction=gl, nonlinear_vs_linear=diff)
        checks.append(Claim("measured L2 gain ≤ linear H∞ norm", bool(gain <= hn * (1 + GAIN_RTOL)),
                            "{gain:.4g} vs ‖F_d → y‖∞ = {hn:.4g} at q* (slack {slack:g}); "
                            "linear prediction for this F_d {gl:.4g}, ‖y − y_lin‖₂/‖y_lin‖₂ = {diff:.3g}",
                            values={"gain": float(gain), "hn": hn, "slack": GAIN_RTOL, "gl": float(gl),
                                    "diff": Value(float(diff), atol=RATIO_ATOL)}, required=False))
    if perf.gamma is not None and same_port:
        checks.append(Claim("measured L2 gain ≤ γ (Theorem 1, local)", bool(gain <= perf.gamma * (1 + GAIN_RTOL)),
                            "‖y‖₂/‖F_d‖₂ = {gain:.4g} vs γ = {gamma:.4g}",
                            values={"gain": float(gain), "gamma": float(perf.gamma)}))
    return gains, checks


# --------------------------------------------------------------------------------------------
# Analysis of a run
# --------------------------------------------------------------------------------------------


def _task_coordinates(res: SimResult, controller: Controller, perf: Performance | None, lin, q_lin) -> bool:
    """Fill z_c (and its reference) and z_d, y of a run; True if the reference of z_c moves."""
    h_c = getattr(controller, "h_c", None)
    if h_c is None and lin is not None:
        h_c = lin[0]
    moving = False
    if h_c is not None:
        res.c_labels = list(h_c.labels)
        res.z_c = TaskKinematics(h_c).evaluate_many(res.q, jacobian=False)[0]
        r = getattr(controller, "r", None)
        zr = controller.task_reference(res.t)
        if zr is not None:  # a tracking controller: the reference may move, shape (T, N)
            res.z_c_ref = zr[0] if zr.size and np.all(zr == zr[0]) else zr
            moving = bool(np.ndim(res.z_c_ref) == 2)
        else:
            res.z_c_ref = np.asarray(r, dtype=float) if r is not None else h_c.value(q_lin)
    if perf is not None:
        res.d_labels = list(perf.h_d.labels)
        res.z_d, res.z_d_ref, res.y = perf.output(res.q, res.qd)
    return moving


def analyse(res: SimResult, controller: Controller, perf: Performance | None, dist: Disturbance | None) -> None:
    """Fill ``res.metrics``, ``res.checks`` and the task-space signals of a run just simulated.

    What drives the run is recorded in ``metrics["excitation"]``: a disturbance that is not
    identically zero, a start away from rest at the reference, or a reference that moves.  A run
    that nothing excites gets an information check saying so, and no L2 gain, overshoot or
    settling time.
    """
    t, q, qd = res.t, res.q, res.qd
    T = t.size
    if res.diverged:
        finite = Claim("simulation finite", False, "MuJoCo stopped at t = {t:.4g} s: {warnings}",
                       values={"t": Value(float(t[-1]), "s"), "warnings": "; ".join(res.settings["mujoco_warnings"])})
    else:
        finite = Claim("simulation finite", True, "{n} samples, no numerical blow-up", values={"n": int(T)})
    checks: list[Claim] = [finite]
    metrics: dict = {}
    q_ref = res.settings.get("q_ref")
    off = 0.0 if q_ref is None or not T else float(np.max(np.abs(q[0] - np.asarray(q_ref))))
    excitation = {"disturbance": bool(dist is not None and T and np.any(res.F_d != 0.0)),
                  "initial_state": bool(T and (off > MOVE_ATOL or np.any(qd[0] != 0.0))),
                  "reference": False}
    q_lin = perf.q_star if perf is not None else np.asarray(getattr(controller, "q_star", q[0]), dtype=float)
    lin = controller.linear_feedback(q_lin)
    excitation["reference"] = _task_coordinates(res, controller, perf, lin, q_lin)
    energy = energy_balance(res, controller)
    if energy is not None:
        metrics["energy"] = energy[0]
        checks.append(energy[1])
    metrics["excitation"] = excitation
    excited = any(excitation.values())
    if not excited:
        checks.append(Claim("excitation", False,
                            "none: F_d ≡ 0, the arm starts at rest at its reference and the reference holds; "
                            "the L2 gain, overshoot and settling time are not measured and the energy balance "
                            "holds trivially", required=False))
    if perf is not None and T > 1:
        metrics["l2_gain"], gain_checks = l2_gain(res, perf, dist, lin, excited=excitation["disturbance"])
        checks.extend(gain_checks)
    if lin is not None and T > 1:
        rate = res.settings["control_rate_hz"]
        delay = int(res.settings.get("delay_samples", 0))
        rho = sampled_spectral_radius(lin, q_lin, rate, delay)
        if rho is not None:
            metrics["sampled_spectral_radius"] = rho
            late = " with {delay} sample(s) of delay" if delay else ""
            values = {"rate": Value(float(rate), "Hz"), "rho": float(rho)}
            if delay:
                values["delay"] = delay
            checks.append(Claim("sampled-data loop stable at q*", bool(rho < 1.0),
                                "spectral radius of the zero-order-hold closed loop (7) at {rate:g} Hz" + late
                                + " = {rho:.6f}", values=values, required=False))
    metrics.update(coordinate_metrics(res, excited=excited))
    self_motion = self_motion_metrics(res, controller)
    if self_motion is not None:
        metrics["self_motion"] = self_motion
    res.metrics = metrics
    res.checks = checks
