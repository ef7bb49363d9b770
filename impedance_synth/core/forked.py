"""Blocks of a computation in forked worker processes, for the per-pose work at scale.

The batched checks (:mod:`impedance_synth.analysis.certificates`) and the linearisation of many
poses (:mod:`impedance_synth.opspace.linearize`) are loops over poses whose inputs are already in
memory (plants, a robot model).  Forked workers inherit them instead of receiving them pickled;
only each block's bounds go to a worker, and only its results come back.  A pure helper of
the standard library's process pool: no library spreads a loop over forked processes with
inherited state.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor

__all__ = ["WORKERS", "can_fork", "map_forked"]


#: Worker processes of the forked maps: one per core, at most two (the number measured with); the
#: blocks are independent, so the results do not depend on it.
WORKERS = min(2, os.cpu_count() or 1)

#: What forked workers of :func:`map_forked` inherit: the function of a block.
_INHERITED: Callable | None = None


def can_fork() -> bool:
    """Whether worker processes can be forked here (a POSIX platform, not inside a daemonic
    process such as a Dask or multiprocessing worker, which may not have children)."""
    return "fork" in multiprocessing.get_all_start_methods() and not multiprocessing.current_process().daemon


def _run(bounds: tuple[int, int]) -> list:
    return _INHERITED(*bounds)


def map_forked(fn: Callable[[int, int], list], blocks: Sequence[tuple[int, int]], workers: int, *,
               here: bool = False) -> list:
    """``fn(start, stop)`` for each block, in ``workers`` forked processes; the lists concatenated in order.

    ``fn`` may close over anything in memory (it is inherited, not pickled); its results are
    pickled back.  ``here``: this process runs the first block itself while ``workers − 1``
    forked ones run the rest (for a few large blocks, whose results would otherwise all be
    pickled).  With fewer than two workers or blocks, or where :func:`can_fork` is False, the
    blocks run in this process.

    BLAS keeps its default threads in the workers: one thread per worker measured no faster
    (``verify_design`` at 3000 iiwa poses, two workers: 2.43–2.63 ms a pose with the defaults,
    2.41–2.72 with one thread, eight timings each way).
    """
    global _INHERITED
    n_workers = min(int(workers), len(blocks))
    out: list = []
    if n_workers < 2 or not can_fork():
        for start, stop in blocks:
            out += fn(start, stop)
        return out
    _INHERITED = fn
    try:
        with ProcessPoolExecutor(max_workers=n_workers - 1 if here else n_workers,
                                 mp_context=multiprocessing.get_context("fork")) as pool:
            rest = pool.map(_run, blocks[1:] if here else blocks)
            if here:
                out += fn(*blocks[0])
            for part in rest:
                out += part
    finally:
        _INHERITED = None
    return out
