"""Round-off of another machine, emulated: a spec's numeric inputs moved by 1e-15 (relative).

A result solved on one machine and verified on another sees the round-off of another CPU, BLAS
or thread count, of the order of 1e-15 relative in every computed quantity.  Moving the inputs
that enter the arithmetic (poses, and the matrices a spec gives) by that much, solving, and
verifying the answer against the *original* spec emulates it: a genuine file must verify.

Only poses, states and model matrices are moved.  Design parameters (γ, ξ, Σ_K, weights, gain
limits, rates) are read identically on every machine, and verify compares several of them with
the spec exactly (a prescribed ξ must be the spec's).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from paths import PROBLEMS

#: The fields moved, per method, wherever they occur in the spec tree.
MOVED = {
    "hinf": {"poses"},
    "damping": {"q_star", "M", "K", "J"},
    "modal": {"q", "qd", "M", "J", "J_dot", "K_G", "K_C", "C_C", "wrench"},
    "flexible": {"pose", "J", "K"},
}
#: Relative size of the move.
REL = 1e-15
#: Seeds of the moves: each one is another machine.
SEEDS = tuple(range(10))


def _move(x, rng, moving: bool, keys: set[str]):
    if isinstance(x, dict):
        return {k: _move(v, rng, moving or k in keys, keys) for k, v in x.items()}
    if isinstance(x, list):
        return [_move(v, rng, moving, keys) for v in x]
    if moving and isinstance(x, float):
        return x * (1.0 + REL * rng.standard_normal())
    return x


def moved_spec(spec: dict, method: str, seed: int) -> dict:
    """``spec`` (a validated spec's JSON form) with the `MOVED` fields of ``method`` moved by `REL`."""
    return _move(spec, np.random.default_rng(seed), False, MOVED[method])


def shipped_problems() -> list[Path]:
    """Every spec of ``problems/`` that ``solve`` takes (the sweeps are run by ``sweep``)."""
    return sorted(p for p in PROBLEMS.glob("*.yaml") if not p.name.startswith("sweep_"))


def document(result) -> dict:
    """A result's document as a file holds it (a JSON round trip)."""
    return json.loads(json.dumps(result.to_dict()))


def moved_document(problem, seed: int, **options) -> dict:
    """The document solved from ``problem``'s spec moved by ``seed``, holding the original spec."""
    import impedance_synth as isx

    spec = problem.spec.model_dump(mode="json")
    doc = document(isx.load(moved_spec(spec, problem.method, seed), base_dir=problem.base_dir).solve(**options))
    doc["spec"] = spec
    return doc
