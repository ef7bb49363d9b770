"""The progress of constraint generation: what `synthesize` reports each round, and the CLI's line."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from rich.console import Console

from impedance_synth.cli import design as cli_design
from impedance_synth.core.errors import InputTypeError
from impedance_synth.design.hinf import synthesize
from impedance_synth.design.hinf.lmi import DEFAULT_MARGIN, max_eigs
from impedance_synth.design.hinf.working_set import INITIAL_POSES, Round
from two_link_reference import plant_from, two_link_lambda, W1, W2

#: 2-link poses beyond the working set's start: q1 over a range, elbow bent (§V-A's arm).
POSES = [(q1, math.pi / 2 + 0.6 * np.sin(3 * q1)) for q1 in np.linspace(-1.2, 1.2, 3 * INITIAL_POSES)]


@pytest.fixture(scope="module")
def plants():
    return [plant_from(two_link_lambda(q), np.eye(2), W1, W2, f"p{i + 1}") for i, q in enumerate(POSES)]


def test_every_round_is_reported_as_the_working_set_grows(plants):
    """The most compliant gains at γ = 0.05: a bisection whose steps add poses to the set."""
    rounds: list[Round] = []
    design = synthesize(plants, 0.05, objective="compliant", progress=rounds.append)
    assert [r.rounds for r in rounds] == list(range(1, design.rounds + 1))
    assert all(r.n_poses == len(plants) for r in rounds)
    sizes = [r.size for r in rounds]
    assert sizes[0] == INITIAL_POSES and sizes == sorted(sizes) and sizes[-1] == len(design.working_set)
    assert sizes[-1] > INITIAL_POSES  # the set grew: the check above saw more than one size


def test_the_reported_worst_eigenvalue_is_the_certificates(plants):
    rounds: list[Round] = []
    design = synthesize(plants, 10.0, progress=rounds.append)
    last = rounds[-1]
    assert last.rounds == design.rounds and last.gamma == pytest.approx(design.gamma)
    lam = max_eigs(plants, design.gamma, design.Q, design.L, None)  # recomputed here
    assert last.worst == pytest.approx(float(np.max(lam)), rel=1e-9, abs=1e-12)
    assert last.worst <= -DEFAULT_MARGIN


def test_progress_must_be_callable(plants):
    with pytest.raises(InputTypeError, match="progress"):
        synthesize(plants, 10.0, progress="yes")


def test_the_cli_line_names_the_round_and_appears_only_after_the_delay(monkeypatch):
    r = Round(rounds=2, size=10, n_poses=500, solves=3, gamma=0.0691, worst=-1.2e-6)
    line = cli_design.round_text(r)
    assert line.startswith("round 2: working set 10 of 500 poses, 3 SDP(s)")
    assert "γ = 0.0691" in line and "-1.2e-06" in line
    out = io.StringIO()
    monkeypatch.setattr(cli_design, "console", Console(file=out, force_terminal=True, width=120))
    with cli_design.progress_line(delay_s=3600.0) as report:
        report(r)
    assert out.getvalue() == ""  # a quick solve prints no progress line
    with cli_design.progress_line(delay_s=0.0) as report:
        report(r)
    assert "round 2: working set 10 of 500" in out.getvalue()
