"""Map of a workspace certification (`impedance_synth.workflows.certify`) over a joint-space region."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from impedance_synth.core.jsonio import atomic_write

__all__ = ["plot_region_map"]


def plot_region_map(report, *, x: int | None = None, y: int | None = None, ax=None, path=None):
    """Map of a joint-space region: checked norm / γ at every pose, failures marked.

    The checked norm is the sampled ℓ2 gain with a control rate (a pose unstable at the
    rate has none and is marked as failing), the continuous-time H∞ norm without.  A report
    of a damping or modal design (`impedance_synth.workflows.certify.modes.ModesReport`)
    names its own colour (``map_quantity``: max |ζ − ξ| / tolerance, the records'
    ``ratio``) and title (``map_title``).

    Parameters
    ----------
    report : impedance_synth.workflows.certify.CertifyReport
        Its ``region``, ``records``, ``design``, ``name``, ``counts``, and ``gamma`` and
        ``control_rate`` (or ``map_quantity`` and ``map_title``) are read.
    x, y : int, optional
        Joint indices (0-based) of the axes; default: the two varying joints.
    ax : matplotlib Axes, optional
    path : path, optional
        Write a PNG there (atomically) and return its path; otherwise return the Axes.
    """
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.figure import Figure

    var = report.region.varying
    x = var[0] if x is None else x
    y = var[1] if y is None else y
    fig = None
    if ax is None:
        fig = Figure(figsize=(6.4, 5.4), layout="constrained")
        ax = fig.subplots()
    recs = [r for r in report.records if r.get("q") is not None]
    qx = np.array([r["q"][x] for r in recs])
    qy = np.array([r["q"][y] for r in recs])
    ratio = np.array([np.nan if r.get("ratio") is None else r["ratio"] for r in recs], dtype=float)
    status = np.array([r["status"] for r in recs])
    finite = np.isfinite(ratio) & (ratio > 0)
    if np.any(finite):
        lr = np.log10(ratio[finite])
        span = max(float(np.max(np.abs(lr))), 1e-3)
        sc = ax.scatter(qx[finite], qy[finite], c=lr, s=14, cmap="RdYlGn_r",
                        norm=TwoSlopeNorm(vcenter=0.0, vmin=-span, vmax=span))
        what = getattr(report, "map_quantity", None)
        if what is None:
            rate = report.control_rate
            what = ("H∞ norm" if rate is None else f"sampled ℓ2 gain at {rate:g} Hz") + " / γ"
        ax.figure.colorbar(sc, ax=ax, label=f"log₁₀({what})   (> 0 fails)")
    for st, mk, col, lab in (("fail", "x", "red", "fails"), ("singular", "s", "black", "singular J_c")):
        m = status == st
        if np.any(m):
            ax.scatter(qx[m], qy[m], marker=mk, c=col, s=18, label=lab)
    spec_poses = report.design["spec"].get("poses")  # H∞ specs list poses; damping and modal results hold {"q": …}
    if spec_poses is None:
        spec_poses = [p["q"] for p in report.design.get("poses") or []]
    design_poses = np.asarray(spec_poses, dtype=float).reshape(-1, len(report.region.lo))
    ax.scatter(design_poses[:, x], design_poses[:, y], marker="*", s=120, c="white", edgecolors="k",
               label="design poses")
    ax.set_xlabel(f"q{x + 1} (rad)")
    ax.set_ylabel(f"q{y + 1} (rad)")
    c = report.counts
    bound = getattr(report, "map_title", None) or f"γ = {report.gamma:g}"
    ax.set_title(f"{report.name}: {c['pass']}/{len(report.records)} poses pass ({bound})")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(0.0, -0.12), ncols=3, frameon=False)
    if path is None:
        return ax
    return atomic_write(Path(path), lambda tmp: (fig or ax.figure).savefig(tmp, dpi=110))
