"""Regenerate the README figure: σ_max of the closed loop F_d → y at each pose, 2-link arm.

Run: .venv/bin/python docs/make_figures.py   (writes docs/two_link_sigma.png)
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import impedance_synth as isx  # noqa: E402
from impedance_synth.methods.build import build_problem  # noqa: E402
from impedance_synth.plotting.hinf import plot_sigma  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def main() -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    for ax, name in zip(axes, ["larby_two_link_gamma10", "larby_two_link_gamma0p1"]):
        problem = isx.load(ROOT / "problems" / f"{name}.yaml")
        result = problem.solve()
        plants = build_problem(problem.spec, problem.base_dir).plants
        k = np.round(result.k, 1).tolist()
        b = np.round(result.b, 1).tolist()
        plot_sigma(plants, result.K, result.gamma, ax=ax, title=f"γ = {problem.spec.gamma:g}: k = {k}, b = {b}")
    fig.tight_layout()
    out = ROOT / "docs" / "two_link_sigma.png"
    fig.savefig(out, dpi=110)
    return out


if __name__ == "__main__":
    print(main())
