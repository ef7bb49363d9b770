"""Parameter sweeps: many designs from one spec, each verified, run on Dask.

A spec with a ``sweep:`` section is a family of specs.  The section names
parameters by their path in the spec and a range for each::

    sweep:
      name: two_link_gamma          # optional; default: the spec's name
      mode: grid                    # grid (every combination, default) | zip (side by side)
      parameters:
        gamma: {logspace: {start: 0.05, stop: 20, num: 25}}
        disturbance.W1[2]: {values: [5, 10, 20]}
        synthesis.gain_limits.k_max: {linspace: {start: 100, stop: 1000, num: 4}}

**Paths.**  Keys separated by dots walk down mappings (``synthesis.gain_limits.k_max``;
a missing mapping on the way is created).  ``[i]`` picks entry i of a list,
numbered from 1 as the project numbers poses and joints (``disturbance.W1[2]`` is
the second diagonal weight, ``poses[1][2]`` the second joint of the first pose); the
entry must exist.

**Ranges.**  ``values: [...]`` (any YAML values, also lists, or a bare list),
``linspace: {start, stop, num}`` (evenly spaced, both ends included) or
``logspace: {start, stop, num}`` (geometrically spaced between the values start and
stop, both > 0 — the values themselves, not their exponents).  start and stop may
be expressions such as ``pi/2``.

**Modes.**  ``grid``: every combination, the first parameter varying slowest.
``zip``: the i-th values of every parameter together (all ranges equally long).

Every point is the base spec with the ``sweep`` section removed and the point's
values set, solved by the spec's method (``method_module(method)``) and verified
independently by it (``result.passed``).  The driver writes, in ``DIR``:

* ``<name>.points.jsonl`` — one JSON line per finished point, appended as it
  finishes and keyed by a stable hash of the point's spec (`stable_key`): a run
  that is stopped and started again skips the points already there.  A point that
  fails (``infeasible``, ``singular_pose``, ``solver_error``, ``spec_error``,
  ``error``) is recorded with its reason and the others go on;
* ``<name>.points/<key>.json`` — the full result document of each solved point
  (what ``impedance-synth verify`` and ``certify`` read);
* at the end, once every point has a record: ``<name>.sweep.csv`` (one row per
  point: parameters, status, γ bound, true worst H∞ norm, gains per coordinate) and
  ``<name>.<parameter>.png``, the trade-off curves against each numeric parameter.

Every file is written atomically or as complete lines.

On a cluster reached by ``--scheduler``, the workers need ``impedance_synth``
installed and must see the spec's folder at the same path (relative paths in a spec,
such as a URDF, are resolved there).
"""

from __future__ import annotations

from impedance_synth.workflows.sweep.paths import get_path, parse_path, set_path
from impedance_synth.workflows.sweep.points import SweepPoint, sweep_points
from impedance_synth.workflows.sweep.runner import SweepResult, run_sweep
from impedance_synth.workflows.sweep.schema import SweepRange, SweepSpec, load_sweep, split_sweep
from impedance_synth.workflows.sweep.solve import POINT_STATUSES, solve_point, solve_spec
from impedance_synth.workflows.sweep.table import write_table

__all__ = [
    "SweepSpec", "SweepRange", "SweepPoint", "SweepResult", "load_sweep", "split_sweep", "sweep_points",
    "parse_path", "get_path", "set_path", "run_sweep", "solve_point", "solve_spec", "write_table",
    "POINT_STATUSES",
]
