"""Figures of the modal toolkit and the damping designs (Saldarriaga et al. Fig. 7; Coleman et al.).

* `plot_study` — ζ_i(v) and ω_n,i(v) of each mode against the studied value, with the values
  where a mode is in the right half plane or the varied matrix is not positive definite shaded;
* `plot_poles` — the eigenvalues of a `ModalAnalysis` in the complex plane;
* `plot_damping_poles` — the closed-loop eigenvalues of a damping design against the rays of
  constant damping ratio ζ = ξ, beside those of the comparison design.

matplotlib is imported lazily, inside each function.
"""

from __future__ import annotations

import math

import numpy as np

from impedance_synth.opspace.plant import state_matrix

__all__ = ["plot_damping_poles", "plot_poles", "plot_study"]

#: Shading of values where some mode is in the open right half plane.
UNSTABLE_STYLE = {"color": "tab:red", "alpha": 0.15, "lw": 0}
#: Shading of values where the varied matrix is not positive definite.
NOT_PD_STYLE = {"color": "0.5", "alpha": 0.2, "lw": 0, "hatch": "//"}


def _runs(values: np.ndarray, bad: np.ndarray) -> list[tuple[float, float]]:
    """Intervals covering each run of consecutive ``bad`` values, edges halfway to the neighbours."""
    v = np.asarray(values, dtype=float)
    if v.size == 1:
        return [(v[0] - 0.5, v[0] + 0.5)] if bad[0] else []
    mid = 0.5 * (v[1:] + v[:-1])
    lo = np.concatenate([[v[0] - (mid[0] - v[0])], mid])
    hi = np.concatenate([mid, [v[-1] + (v[-1] - mid[-1])]])
    out, k = [], 0
    while k < v.size:
        if bad[k]:
            j = k
            while j + 1 < v.size and bad[j + 1]:
                j += 1
            a, b = lo[k], hi[j]
            out.append((min(a, b), max(a, b)))
            k = j + 1
        else:
            k += 1
    return out


def plot_study(study, *, axes=None, include_zero: bool = False, shade: bool = True, title: str | None = None):
    """ζ_i(v) (top) and ω_n,i(v) (bottom) of each mode of a `ModalStudy`, one line per mode.

    Modes keep the numbering of the study (tracked across the values, not sorted).
    Values where a mode lies in the open right half plane are shaded red, values
    where the varied matrix is not positive definite grey and hatched (Saldarriaga
    et al. §6); points of an unstable mode are marked with a cross.

    Parameters
    ----------
    study : ModalStudy
    axes : pair of matplotlib Axes, optional
        Axes for ζ and ω_n; a new figure with two stacked axes by default.
    include_zero : bool
        Also draw the modes that are zero (ZP) modes at every value (their ζ is
        undefined and ω_n = 0); left out by default, as the paper sets them apart.
    shade : bool
        Shade the flagged values.
    title : str, optional

    Returns
    -------
    (Axes, Axes)
        ζ (dimensionless) and ω_n (rad/s) against the studied value.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(6.4, 5.6))
    ax_z, ax_w = axes
    v = np.asarray(study.values, dtype=float)
    for i in range(study.n_modes):
        kinds = study.kinds[i]
        if not include_zero and all(k == "zero" for k in kinds):
            continue
        z, w = np.asarray(study.zeta[i], dtype=float), np.asarray(study.omega_n[i], dtype=float)
        w0 = w[np.isfinite(w)]
        label = f"mode {i + 1}" + (f" (ω_n ≈ {w0[0]:.3g} rad/s)" if w0.size and w0[0] > 0 else " (zero)")
        (line,) = ax_z.plot(v, z, label=label)
        ax_w.plot(v, w, color=line.get_color(), label=label)
        unstable = np.array([an.modes[i].unstable for an in study.analyses], dtype=bool)
        if unstable.any():
            ax_z.scatter(v[unstable], z[unstable], marker="x", color=line.get_color())
            ax_w.scatter(v[unstable], w[unstable], marker="x", color=line.get_color())
    if shade:
        for ax in (ax_z, ax_w):
            for k, (a, b) in enumerate(_runs(v, ~np.asarray(study.stable, dtype=bool))):
                ax.axvspan(a, b, label="right half plane" if (k == 0 and ax is ax_z) else None, **UNSTABLE_STYLE)
            for k, (a, b) in enumerate(_runs(v, ~np.asarray(study.positive_definite, dtype=bool))):
                ax.axvspan(a, b, label="not positive definite" if (k == 0 and ax is ax_z) else None,
                           **NOT_PD_STYLE)
    ax_z.set_ylabel("damping ratio ζ")
    ax_w.set_ylabel("ω_n (rad/s)")
    ax_w.set_xlabel(study.label)
    ax_z.grid(True, alpha=0.3)
    ax_w.grid(True, alpha=0.3)
    ax_z.legend(fontsize="small", loc="best")
    ax_z.set_title(title if title is not None else f"modes against {study.label}")
    return ax_z, ax_w


def plot_poles(analysis, *, ax=None, title: str | None = None):
    """Eigenvalues of A (23) of a `ModalAnalysis`, one marker series per mode.

    Returns
    -------
    matplotlib.axes.Axes
        Re λ against Im λ, 1/s.
    """
    ax = _pole_axes(ax)
    for i, m in enumerate(analysis.modes):
        lam = np.asarray(m.eigenvalues)
        z = "—" if not math.isfinite(m.zeta) else f"{m.zeta:.3g}"
        ax.plot(lam.real, lam.imag, "x", label=f"mode {i + 1}: {m.kind}, ζ = {z}, ω_n = {m.omega_n:.3g}")
    return _finish_pole_axes(ax, title or "eigenvalues of A = [[0, I], [-M⁻¹K, -M⁻¹C]]")


def plot_damping_poles(result, *, ax=None, title: str | None = None):
    """Closed-loop eigenvalues of a `DampingResult` against the rays of constant ζ = ξ.

    The design's modes (crosses) lie on the rays arg λ = π ± arccos ξ_i where ξ_i < 1,
    and on the negative real axis where ξ_i ≥ 1; the comparison design (the naive
    one beside the proposed one, or the reverse; circles) in general does not.

    Returns
    -------
    matplotlib.axes.Axes
        Re λ against Im λ, 1/s.
    """
    ax = _pole_axes(ax)
    modes = result.modes()
    lam = np.array([complex(*e) for m in modes for e in m["eigenvalues"]])
    lam_other = np.linalg.eigvals(state_matrix(result.M, result.K, result.comparison["D"]))
    reach = 1.05 * max(float(np.max(np.abs(lam))), float(np.max(np.abs(lam_other))))
    for k, xi in enumerate(sorted({float(x) for x in result.xi})):
        if xi < 1.0:
            theta = math.acos(xi)
            x, y = -reach * math.cos(theta), reach * math.sin(theta)
            ax.plot([0.0, x, np.nan, 0.0, x], [0.0, y, np.nan, 0.0, -y], ls=":", color="0.5", lw=0.9,
                    label="ζ = ξ" if k == 0 else None)
            ax.annotate(f"ξ = {xi:.3g}", (x, y), fontsize="x-small", color="0.4")
    ax.plot(lam.real, lam.imag, "x", color="tab:blue", label=f"{result.approach}: closed loop")
    ax.plot(lam_other.real, lam_other.imag, "o", mfc="none", color="tab:orange",
            label=f"{result.comparison['approach']} (same M, K, ξ)")
    return _finish_pole_axes(ax, title or f"{result.name}: closed-loop eigenvalues")


def _pole_axes(ax):
    """``ax``, or the axes of a new figure for a pole plot."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 4.4))
    return ax


def _finish_pole_axes(ax, title: str):
    """The imaginary axis, labels (1/s), grid, legend and title of a pole plot; returns ``ax``."""
    ax.axvline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("Re λ (1/s)")
    ax.set_ylabel("Im λ (1/s)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="best")
    ax.set_title(title)
    return ax
