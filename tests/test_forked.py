"""Blocks in forked workers (core.forked): order, inherited state, errors, the in-process fallback."""

from __future__ import annotations

import os

import numpy as np
import pytest

from impedance_synth.core import forked

pytestmark = pytest.mark.skipif(not forked.can_fork(), reason="the platform does not fork")


def _blocks(n, size):
    return [(s, min(s + size, n)) for s in range(0, n, size)]


@pytest.mark.parametrize("here", [False, True])
def test_blocks_come_back_in_order_from_inherited_state(here):
    data = np.arange(100.0) ** 2  # inherited by the workers, not sent

    def fn(start, stop):
        return [(float(data[i]), os.getpid()) for i in range(start, stop)]

    out = forked.map_forked(fn, _blocks(100, 7), 2, here=here)
    assert [v for v, _ in out] == list(data)
    pids = {p for _, p in out}
    assert len(pids) >= 2 if here else os.getpid() not in pids  # here: this process took the first block
    if here:
        assert {p for _, p in out[:7]} == {os.getpid()}


def test_one_worker_or_one_block_runs_here():
    def fn(start, stop):
        return [os.getpid()] * (stop - start)

    assert set(forked.map_forked(fn, _blocks(10, 3), 1)) == {os.getpid()}
    assert set(forked.map_forked(fn, [(0, 10)], 2)) == {os.getpid()}


def test_an_error_in_a_worker_reaches_the_caller():
    def fn(start, stop):
        if start >= 5:
            raise ValueError(f"block {start}")
        return list(range(start, stop))

    with pytest.raises(ValueError, match="block 5"):
        forked.map_forked(fn, _blocks(10, 5), 2)
