"""Figures.  matplotlib is imported lazily, inside each function, so that the
math and the CLI never pay for it."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["plot_sigma"]


def plot_sigma(plants: Sequence, K, gamma: float | None = None, *, omega=None, ax=None, title: str | None = None):
    """Largest singular value of the closed loop F_d → y over frequency, one curve per pose.

    Parameters
    ----------
    plants : sequence of LinearPlant
    K : array_like, shape (N, 2N)
        State feedback of the design.
    gamma : float, optional
        The LMI bound, drawn as a horizontal line.
    omega : array_like, optional
        Frequencies, rad/s (default 1e-2 … 1e3).

    Returns
    -------
    matplotlib.axes.Axes
    """
    import control
    import matplotlib.pyplot as plt

    from impedance_synth.analysis.hinf_norm import closed_loop

    if omega is None:
        omega = np.logspace(-2, 3, 400)
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 3.6))
    for i, p in enumerate(plants):
        sv = control.singular_values_response(closed_loop(p, np.asarray(K)), omega)
        ax.loglog(omega, sv.magnitude[0, 0, :], label=f"pose {p.label or i + 1}")
    if gamma is not None:
        ax.axhline(gamma, color="k", ls="--", lw=1, label=f"LMI bound γ = {gamma:.3g}")
    ax.set_xlabel("ω (rad/s)")
    ax.set_ylabel("σ_max of F_d → y")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    return ax
