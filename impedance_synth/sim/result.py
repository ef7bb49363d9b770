"""The result of one simulation: its trajectories, metrics and checks, and their files
(``<name>.sim.json``, ``<name>.sim.npz``, figures)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from impedance_synth.core.claims import Claim

__all__ = ["SimResult"]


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
