"""Figures of simulation results.  matplotlib is imported lazily, inside each function."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from impedance_synth.core.errors import InputError

__all__ = ["plot_result", "plot_response", "plot_energy", "plot_torque", "plot_compare", "save_figures"]


def _units(labels: Sequence[str]) -> list[str]:
    """m for frame coordinates (labelled ``frame.axis``), rad for joint coordinates."""
    return ["m" if "." in lab else "rad" for lab in labels]


def plot_response(res, *, which: str = "z_d", fig=None, label: str | None = None, color=None, title: str | None = None):
    """Deviations z − z_ref of every coordinate, and the disturbance F_d, against time.

    Parameters
    ----------
    res : SimResult
    which : {"z_d", "z_c", "q"}
    fig : matplotlib.figure.Figure, optional
        Draw into this figure's axes (overlay several runs).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    dev, labels = res.deviation(which)
    N = dev.shape[1]
    if fig is None:
        fig, axes = plt.subplots(N + 1, 1, figsize=(7.0, 1.5 * (N + 1) + 0.8), sharex=True, squeeze=False)
        axes = axes[:, 0]
    else:
        axes = fig.axes
    units = _units(labels)
    for i in range(N):
        axes[i].plot(res.t, dev[:, i], color=color, lw=1.2, label=label)
        axes[i].set_ylabel(f"δ {labels[i]}\n({units[i]})", fontsize="small")
        axes[i].grid(True, alpha=0.3)
    if res.F_d.size:
        for j in range(res.F_d.shape[1]):
            if np.any(res.F_d[:, j]):
                axes[N].step(res.t, res.F_d[:, j], where="post", lw=1.0, label=res.F_labels[j] if label is None else None)
    axes[N].set_ylabel("F_d", fontsize="small")
    axes[N].set_xlabel("t (s)")
    axes[N].grid(True, alpha=0.3)
    if label is not None:
        axes[0].legend(fontsize="small")
    elif res.F_d.size and np.any(res.F_d):
        axes[N].legend(fontsize="x-small")
    fig.suptitle(title or f"{res.name}: response", fontsize="medium")
    fig.tight_layout()
    return fig


def plot_energy(res, *, ax=None):
    """Storage change H_d(t) − H_d(0), energy supplied by the disturbance, energy dissipated."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7.0, 3.2))
    ax.plot(res.t, res.supplied, label="supplied ∫F_dᵀż_d dt")
    if res.H_d is not None:
        ax.plot(res.t, res.H_d - res.H_d[0], label="H_d(t) − H_d(0)")
    if res.dissipated is not None:
        ax.plot(res.t, res.dissipated, "--", label="dissipated")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("J")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title(f"{res.name}: energy balance", fontsize="medium")
    ax.figure.tight_layout()
    return ax.figure


def plot_torque(res, *, ax=None):
    """Control torques τ_i(t)."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7.0, 3.2))
    for i in range(res.tau.shape[1]):
        ax.plot(res.t, res.tau[:, i], lw=1.0, label=f"τ{i + 1}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("N·m")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small", ncol=min(7, res.tau.shape[1]))
    ax.set_title(f"{res.name}: control torques", fontsize="medium")
    ax.figure.tight_layout()
    return ax.figure


def plot_result(res, kind: str = "response", **kwargs):
    """``kind`` in {"response", "energy", "torque"}; returns the figure."""
    if kind == "response":
        return plot_response(res, **kwargs)
    if kind == "energy":
        return plot_energy(res, **kwargs)
    if kind == "torque":
        return plot_torque(res, **kwargs)
    raise InputError(f"kind must be 'response', 'energy' or 'torque', got {kind!r}")


def plot_compare(results: Sequence, labels: Sequence[str] | None = None, *, which: str = "z_d", title: str | None = None):
    """Several runs on the same disturbance, overlaid coordinate by coordinate."""
    import matplotlib.pyplot as plt

    labels = list(labels) if labels is not None else [r.name for r in results]
    fig = None
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (r, lab) in enumerate(zip(results, labels)):
        fig = plot_response(r, which=which, fig=fig, label=lab, color=colors[i % len(colors)],
                            title=title or "comparison")
    return fig


def save_figures(res, out_dir: str | Path) -> dict[str, Path]:
    """Write ``<name>.response.png``, ``<name>.energy.png`` and ``<name>.torque.png``."""
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    paths = {}
    for kind in ("response", "energy", "torque"):
        fig = plot_result(res, kind)
        p = out / f"{res.name}.{kind}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths[f"{kind}_png"] = p
    return paths
