"""Figures of the flexible-joint designs (Donaire et al., Figs 4–9).

Bode diagrams and pole-zero maps of the closed-loop admittance τ_e → q̇ against the desired
admittance (4), the passivity region in (K_F, K_G), and time responses of the simulations.
matplotlib is imported lazily, inside each function.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["frequency_response", "poles_zeros", "plot_bode", "plot_pzmap", "plot_passivity_region",
           "plot_time_response", "plot_torque"]


def _items(systems) -> list[tuple[str, object]]:
    if isinstance(systems, Mapping):
        return list(systems.items())
    if isinstance(systems, (list, tuple)) and systems and isinstance(systems[0], tuple):
        return [(str(a), b) for a, b in systems]
    return [("", systems)]


def _ss(sys):
    from impedance_synth.analysis.realization import as_statespace

    return as_statespace(sys)


def _axes(ax, figsize: tuple[float, float]):
    """``ax``, or the axes of a new figure of ``figsize`` (inches)."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=figsize)
    return ax


def _finish(ax, xlabel: str, ylabel: str, title: str | None, **legend):
    """Axis labels, a light grid, the legend (``legend``: its options, default small) and the title."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(**({"fontsize": "small"} | legend))
    if title:
        ax.set_title(title)
    return ax


def frequency_response(sys, omega) -> np.ndarray:
    """Complex response of a SISO system at ``jω``, shape (len(omega),)."""
    H = np.asarray(_ss(sys)(1j * np.asarray(omega, dtype=float), squeeze=False))
    return H[0, 0, :]


def poles_zeros(sys) -> tuple[np.ndarray, np.ndarray]:
    """Poles and (transmission) zeros of a minimal realization of a SISO system, 1/s."""
    import warnings

    import control

    s = _ss(sys)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        red = control.minreal(s, verbose=False)
    return np.asarray(control.poles(red), complex), np.asarray(control.zeros(red), complex)


def plot_bode(systems, desired=None, *, omega=None, axes=None, title: str | None = None, desired_label: str = "desired (4)"):
    """Magnitude and phase of admittances, with the desired admittance dashed (Figs 4–6).

    Parameters
    ----------
    systems : mapping label → system, list of (label, system), or one system
        SISO admittances (TransferFunction, StateSpace or a model with A, B, C).
    desired : system, optional
        The target admittance (4).
    omega : array_like, optional
        rad/s (default 1e-2 … 1e5).
    axes : pair of matplotlib Axes, optional

    Returns
    -------
    (Axes, Axes)
        Magnitude (dB of (m/s)/N) and phase (deg).
    """
    import matplotlib.pyplot as plt

    omega = np.logspace(-2, 5, 1200) if omega is None else np.asarray(omega, dtype=float)
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(6.4, 5.0))
    ax_m, ax_p = axes
    for label, sys in _items(systems):
        H = frequency_response(sys, omega)
        ax_m.semilogx(omega, 20 * np.log10(np.abs(H)), label=label)
        ax_p.semilogx(omega, np.degrees(np.unwrap(np.angle(H))))
    if desired is not None:
        H = frequency_response(desired, omega)
        ax_m.semilogx(omega, 20 * np.log10(np.abs(H)), "k--", lw=1.2, label=desired_label)
        ax_p.semilogx(omega, np.degrees(np.unwrap(np.angle(H))), "k--", lw=1.2)
    ax_m.set_ylabel("|Y(jω)| (dB of (m/s)/N)")
    ax_p.set_ylabel("∠Y(jω) (deg)")
    ax_p.set_xlabel("ω (rad/s)")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    ax_p.axhline(90, color="0.6", lw=0.8, ls=":")
    ax_p.axhline(-90, color="0.6", lw=0.8, ls=":")
    ax_m.legend(fontsize="small")
    if title:
        ax_m.set_title(title)
    return ax_m, ax_p


def plot_pzmap(systems, desired=None, *, ax=None, xlim=None, ylim=None, title: str | None = None):
    """Pole-zero map (× poles, ○ zeros) of admittances and the desired admittance (Fig. 7).

    Parameters
    ----------
    systems, desired : as in :func:`plot_bode`
    xlim, ylim : (float, float), optional
        Zoom (the paper's lower plot of Fig. 7 zooms around the origin).
    """
    import matplotlib.pyplot as plt

    ax = _axes(ax, (6.4, 4.0))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (label, sys) in enumerate(_items(systems)):
        p, z = poles_zeros(sys)
        c = colors[i % len(colors)]
        ax.plot(p.real, p.imag, "x", color=c, ms=7, label=label)
        ax.plot(z.real, z.imag, "o", mfc="none", color=c, ms=7)
    if desired is not None:
        p, z = poles_zeros(desired)
        ax.plot(p.real, p.imag, "kx", ms=9, mew=2, label="desired (4)")
        ax.plot(z.real, z.imag, "ko", mfc="none", ms=9, mew=2)
    ax.axhline(0, color="0.6", lw=0.8)
    ax.axvline(0, color="0.6", lw=0.8)
    if xlim is not None:
        ax.set_xlim(*xlim)
    if ylim is not None:
        ax.set_ylim(*ylim)
    return _finish(ax, "Re s (1/s)", "Im s (rad/s)", title, fontsize="x-small", ncol=2)


def plot_passivity_region(M: float, J: float, *, K_F=(-2.0, 2.0), K_G=(-2.0, 5.0), grid=None, points=None, ax=None):
    """The passivity region ``K_F < J/M``, ``K_F + K_G > −1`` (one DoF), shaded.

    Parameters
    ----------
    M, J : float
        Link and motor mass, kg.
    K_F, K_G : (float, float)
        Axis ranges.
    grid : (K_F values, K_G values, bool array of shape (len(K_G), len(K_F))), optional
        A numerical verdict (:func:`impedance_synth.workflows.studies.passivity_map`) drawn as dots.
    points : sequence of (K_F, K_G), optional
        Designs to mark.
    """
    ax = _axes(ax, (5.0, 4.0))
    f = np.linspace(*K_F, 400)
    g = np.linspace(*K_G, 400)
    FF, GG = np.meshgrid(f, g)
    inside = (FF < J / M) & (FF + GG > -1.0)
    ax.contourf(FF, GG, inside.astype(float), levels=[0.5, 1.5], colors=["#cde8cd"])
    ax.plot([J / M, J / M], list(K_G), "g-", lw=1.5, label="K_F = J/M")
    ax.plot(f, -1.0 - f, "g--", lw=1.5, label="K_F + K_G = −1")
    if grid is not None:
        gf, gg, ok = grid
        GF, GGg = np.meshgrid(gf, gg)
        ax.plot(GF[ok], GGg[ok], "g.", ms=4, label="passive (test)")
        ax.plot(GF[~ok], GGg[~ok], "r.", ms=4, label="not passive (test)")
    if points is not None:
        pts = np.asarray(points, dtype=float)
        ax.plot(pts[:, 0], pts[:, 1], "k*", ms=9, label="designs")
    ax.set_xlim(*K_F)
    ax.set_ylim(*K_G)
    ax.set_xlabel("K_F")
    ax.set_ylabel("K_G")
    ax.legend(fontsize="x-small", loc="upper left")
    ax.set_title("passivity region (one DoF)")
    return ax


def plot_time_response(results: Sequence, *, joint: int = 1, target=None, ax=None, relative: bool = True,
                       title: str | None = None):
    """Link position of one joint against time (Fig. 8), each run and the target (45) dashed.

    Parameters
    ----------
    results : sequence of FlexibleSimResult
    joint : int
        0-based joint index (joint 2 of the paper is 1).
    target : TargetSimResult, optional
    relative : bool
        Plot ``q − q(0)`` (rad).
    """
    ax = _axes(ax, (6.4, 3.6))
    for r in results:
        y = r.q[:, joint] - (r.q[0, joint] if relative else 0.0)
        ax.plot(r.t, y, label=r.label)
    if target is not None:
        y = target.q[:, joint] - (target.q[0, joint] if relative else 0.0)
        ax.plot(target.t, y, "k--", lw=1.2, label=target.label)
    return _finish(ax, "t (s)", f"q{joint + 1}{' − q' + str(joint + 1) + '(0)' if relative else ''} (rad)", title)


def plot_torque(results: Sequence, *, joint: int = 1, ax=None, title: str | None = None):
    """Motor torque τ of (39) on one joint against time (Fig. 9)."""
    ax = _axes(ax, (6.4, 3.6))
    for r in results:
        ax.plot(r.t, r.tau[:, joint], label=r.label)
    return _finish(ax, "t (s)", f"τ{joint + 1} (N·m)", title)
