"""Trade-off curves of a parameter sweep (`impedance_synth.workflows.sweep`).

`plot_sweep` draws, against each numeric swept parameter, the gains, the γ bound of the
LMI and the true worst H∞ norm of every solved point, one PNG per parameter.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from impedance_synth.core.jsonio import atomic_write

__all__ = ["plot_sweep"]


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_") or "parameter"


def plot_sweep(result, sweep, out_dir: str | Path | None = None) -> list[Path]:
    """Trade-off curves: gains, γ bound and true worst H∞ norm against each numeric parameter.

    One PNG per parameter whose values are all numbers, ``<name>.<parameter>.png``;
    with several parameters (grid), one curve per combination of the others (up to 6).
    Points that were not solved are marked with red crosses on the bottom axis.

    Parameters
    ----------
    result : impedance_synth.workflows.sweep.SweepResult
        Its ``rows()`` (the table), ``name`` and ``out_dir`` are read.
    sweep : impedance_synth.workflows.sweep.SweepSpec
        The swept ``parameters`` (their order, and ``kind`` for the axis scale).
    out_dir : path, optional
        Folder of the PNGs (default ``result.out_dir``); each is written atomically.

    Returns
    -------
    list of Path
    """
    from matplotlib.figure import Figure

    out_dir = Path(out_dir or result.out_dir)
    rows = result.rows()
    paths = list(sweep.parameters)
    written = []
    for p in paths:
        xs = [r[p] for r in rows]
        if not xs or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs):
            continue
        others = [q for q in paths if q != p]
        groups: dict[tuple, list[dict]] = {}
        for r in rows:
            groups.setdefault(tuple(str(r[q]) for q in others), []).append(r)
        if len(groups) > 6:
            continue
        gain_cols = [c for c in rows[0] if c.startswith(("k[", "b["))] if rows else []
        for r in rows:
            for c in r:
                if c.startswith(("k[", "b[")) and c not in gain_cols:
                    gain_cols.append(c)
        fig = Figure(figsize=(7.0, 7.5), layout="constrained")
        axs = fig.subplots(3, 1, sharex=True)
        logx = sweep.parameters[p].kind == "logspace" or (min(xs) > 0 and max(xs) / min(xs) >= 100)
        for g, grp in groups.items():
            grp = sorted(grp, key=lambda r: r[p])
            ok = [r for r in grp if r["status"] == "solved"]
            tag = (" (" + ", ".join(f"{q}={v}" for q, v in zip(others, g)) + ")") if others else ""
            x = [r[p] for r in ok]
            for ax, prefix in ((axs[0], "k["), (axs[1], "b[")):
                for c in gain_cols:
                    if c.startswith(prefix):
                        ax.plot(x, [r.get(c) for r in ok], marker="o", ms=3, label=c + tag)
            if any("result.worst_hinf_norm" in r for r in ok):
                axs[2].plot(x, [r.get("result.worst_hinf_norm") for r in ok], marker="o", ms=3,
                            label="true worst H∞ norm" + tag)
            if any("result.gamma" in r for r in ok):
                axs[2].plot(x, [r.get("result.gamma") for r in ok], ls="--", label="γ bound (LMI)" + tag)
            bad = [r[p] for r in grp if r["status"] != "solved"]
            if bad:
                axs[2].plot(bad, [0.0] * len(bad), "rx", transform=axs[2].get_xaxis_transform(),
                            clip_on=False, label="not solved" + tag)
        axs[0].set_ylabel("stiffness k")
        axs[1].set_ylabel("damping b")
        axs[2].set_ylabel("L2 gain F_d → y")
        axs[2].set_xlabel(p)
        for ax in axs:
            if logx:
                ax.set_xscale("log")
            ys = [y for line in ax.get_lines() if not line.get_label().startswith("not solved")
                  for y in np.asarray(line.get_ydata(), dtype=float)]
            if ys and min(ys) > 0:
                ax.set_yscale("log")
            ax.grid(True, which="both", alpha=0.3)
            if ax.has_data():
                ax.legend(fontsize="x-small", ncols=2)
        fig.suptitle(f"{result.name}: trade-off against {p}")
        written.append(atomic_write(out_dir / f"{result.name}.{_slug(p)}.png", lambda tmp: fig.savefig(tmp, dpi=110)))
    return written
