"""Constraint generation over poses: solve LMI (8) on a working set of poses, check every pose.

At the optimum of LMI 1 / LMI 2 over many poses almost every pose's ``M̄_i ⪯ −εI`` is slack:
the few poses that bind decide (Q, L, γ).  So the SDP is solved on a working set W of poses
(started with a few well-spread ones, `spread_poses`), every pose is checked at the answer by
whether its re-assembled ``M̄_i ⪯ −εI`` holds (one batched ``eigvalsh`` over the stacked Schur
complements, :func:`impedance_synth.design.hinf.lmi.violated_eigs`), the ``ADD_PER_ROUND``
poses violated most (``λ_max > −ε``) join W, and this repeats until no pose is violated
(`generate`).  Then the answer satisfies every pose's LMI with the margin the full SDP imposes,
and since the SDP on W is a relaxation of the full one (fewer constraints), an optimum on W
that is feasible for all poses is an optimum of the full SDP: the same γ* (to the solver's
tolerance).  Conversely, an SDP on W that is infeasible proves the full problem infeasible.

The working set only grows, so the loop ends after at most ``P / ADD_PER_ROUND`` rounds; the
bisections (compliance scale, the min-γ fallback) carry one `WorkingSet` across their steps,
so a pose found binding at one step is in the SDP of every later step.

`binding_poses` names the poses whose LMI is active at a design, from the certificate alone.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from impedance_synth.design.hinf.lmi import max_eigs, violated_eigs

__all__ = ["ADD_PER_ROUND", "BINDING_FACTOR", "INITIAL_POSES", "WHOLE_UP_TO", "Round", "WorkingSet", "binding_poses",
           "generate", "spread_poses"]


#: Problems with at most this many poses are solved on every pose at once (one SDP).
WHOLE_UP_TO = 5

#: Size of the first working set of a larger problem.
INITIAL_POSES = 3

#: Poses added per round: the violated ones with the largest λ_max(M̄_i), at most this many.
#: Small sets and small steps are fastest: an SDP's time grows faster than its number of poses,
#: and most of the poses a large step adds turn out slack.  Measured (min γ under k ≤ 2000,
#: b ≤ 20000, iiwa 14, q* ± 0.15 rad; synthesis s at 50 / 500 / 10⁴ poses, one run each): (5, 5)
#: 1.04 / 2.86 / 8.2, (3, 3) 0.67 / 1.27 / 7.7, (3, 2) 0.58 / 1.10 / 7.0, (8, 8) 0.92 / 1.11 / 11.1;
#: the compliant bisection on 500 poses 9.7 / 5.5 / 4.0 s for (5, 5) / (3, 3) / (3, 2), the UR5 at
#: 1 kHz (100 poses, min γ) 1.9 / 1.3 / 1.2 s.  (3, 3) needs fewer rounds where poses disagree most.
ADD_PER_ROUND = 3

#: A pose binds when its slack −λ_max(M̄_i) is within this factor of the smallest slack over
#: the poses (see `binding_poses`).
BINDING_FACTOR = 2.0


def spread_poses(plants, count: int) -> list[int]:
    """``count`` well-spread poses: farthest-point sampling in the linearisation data.

    Each pose is the vector of its (A, B1, B2, C) entries, every entry divided by its spread
    over the poses (entries constant over the poses are dropped); the first pose (e.g. the
    nominal q*) starts, and each next pick is the pose farthest (Euclidean) from those picked.

    Returns
    -------
    list of int
        Sorted indices into ``plants``, ``min(count, len(plants))`` of them.
    """
    P = len(plants)
    if count >= P:
        return list(range(P))
    X = np.stack([np.concatenate([p.A.ravel(), p.B1.ravel(), p.B2.ravel(), p.C.ravel()]) for p in plants])
    sd = X.std(axis=0)
    keep = sd > 1e-12 * np.maximum(np.abs(X).max(axis=0), 1.0)
    X = (X[:, keep] - X[:, keep].mean(axis=0)) / sd[keep]
    picked = [0]
    dist = np.linalg.norm(X - X[0], axis=1)
    while len(picked) < count:
        j = int(np.argmax(dist))
        if dist[j] <= 0.0:  # every remaining pose duplicates a picked one
            j = next(i for i in range(P) if i not in picked)
        picked.append(j)
        dist = np.minimum(dist, np.linalg.norm(X - X[j], axis=1))
    return sorted(picked)


class Round(NamedTuple):
    """Where constraint generation stands after one round (what a progress line shows).

    Attributes
    ----------
    rounds : int
        Rounds so far.
    size, n_poses : int
        Poses in the working set, and in the whole problem.
    solves : int
        SDPs solved so far.
    gamma : float or None
        γ of the round's answer (None: the SDP gave none).
    worst : float or None
        Largest ``λ_max(M̄_i)`` over every pose at that answer (< −margin: every pose holds).
    """

    rounds: int
    size: int
    n_poses: int
    solves: int
    gamma: float | None
    worst: float | None


@dataclass
class WorkingSet:
    """The poses whose LMIs are in the SDP, and how many rounds and SDPs found them.

    Attributes
    ----------
    n_poses : int
        Number of poses of the whole problem.
    active : list of int
        Sorted indices of the poses in the SDP.
    rounds : int
        Times the working set was solved and every pose checked at the answer.
    solves : int
        SDPs solved (rounds, re-solves against round-off, bisection steps).
    progress : callable, optional
        Called after every round with a `Round`: how far the search is (for a progress line).
    checked : tuple or None
        ``(Q, L, γ, λ)``: the last answer whose ``λ_max(M̄_i)`` `generate` computed at every pose
        (for the progress line), reused by `max_eigs_at` instead of computing it again.
    """

    n_poses: int
    active: list[int] = field(default_factory=list)
    rounds: int = 0
    solves: int = 0
    progress: Callable[[Round], None] | None = None
    checked: tuple | None = None

    @classmethod
    def start(cls, plants, enabled: bool = True, progress: Callable[[Round], None] | None = None) -> WorkingSet:
        """`INITIAL_POSES` well-spread poses, or every pose when ``enabled`` is False or there are
        at most `WHOLE_UP_TO`."""
        P = len(plants)
        whole = not enabled or P <= WHOLE_UP_TO
        return cls(P, list(range(P)) if whole else spread_poses(plants, INITIAL_POSES), progress=progress)

    def report(self, gamma: float | None, worst: float | None) -> None:
        """Tell `progress` (if any) where the search stands after a round."""
        if self.progress is not None:
            self.progress(Round(self.rounds, len(self.active), self.n_poses, self.solves, gamma, worst))

    @property
    def complete(self) -> bool:
        return len(self.active) == self.n_poses

    def subset(self, plants) -> list:
        return [plants[i] for i in self.active]

    def grow(self, lam: np.ndarray, margin: float) -> bool:
        """Add the poses outside the set with ``λ_max(M̄_i) > −margin``, worst first, at most
        `ADD_PER_ROUND`; False when there is none (every pose holds with the margin)."""
        inside = np.zeros(self.n_poses, dtype=bool)
        inside[self.active] = True
        out = np.flatnonzero(~inside & (lam > -float(margin)))
        if out.size == 0:
            return False
        worst = out[np.argsort(-lam[out], kind="stable")[:ADD_PER_ROUND]]
        self.active = sorted(self.active + [int(i) for i in worst])
        return True

    def max_eigs_at(self, plants, gamma, Q, L, sample_time=None, delay: int = 0) -> np.ndarray:
        """`max_eigs` of the answer (γ, Q, L): the one `generate` computed if it is that answer."""
        c = self.checked
        if c is not None and c[0] is Q and c[1] is L and c[2] == gamma:
            return c[3]
        return max_eigs(plants, gamma, Q, L, sample_time, delay)

    def proof_text(self) -> str:
        """What an infeasible SDP on this set proves (empty when the set is every pose)."""
        if self.complete:
            return ""
        return (f" on a working set of {len(self.active)} of the {self.n_poses} poses; each of its LMIs is one of the "
                "whole problem's, so no design exists for all poses")


def generate(ws: WorkingSet, plants, solve_on: Callable, margin: float, sample_time=None, delay: int = 0,
             decay: float = 0.0):
    """Constraint generation: ``solve_on(subset)`` until every pose holds with ``margin``.

    ``solve_on`` takes the working set's pose indices (sorted) and returns ``(Q, L, γ)``, or None when that
    SDP gave no answer (then None is returned; infeasibility is the caller's to report or
    raise).  After each answer every pose is checked (`violated_eigs`: ``λ_max(M̄_i)`` where
    ``M̄_i ⪯ −εI`` fails) and the violated poses join the set (`WorkingSet.grow`); the answer on
    which no pose outside the set is violated is returned.  With ``delay`` samples of delay the
    check is that of the delayed loop's certificate (:mod:`impedance_synth.design.hinf.delay`).
    The poses are checked against the M̄ the SDP holds, with its ``decay``
    (:data:`impedance_synth.design.hinf.lmi.DECAY_RATE`); the progress line reports the largest
    λ_max of the certificate's own M̄ (8).
    """
    while True:
        vals = solve_on(list(ws.active))
        ws.rounds += 1
        if vals is None:
            ws.report(None, None)
            return None
        Q, L, g = vals
        if ws.complete:
            ws.report(float(g), None)
            return vals
        lam = violated_eigs(plants, g, Q, L, margin, sample_time, delay, decay)
        if ws.grow(lam, margin):
            ws.report(float(g), float(np.max(lam)))
            continue
        if ws.progress is not None:  # every pose holds: the largest λ_max over all of them
            ws.checked = (Q, L, g, max_eigs(plants, g, Q, L, sample_time, delay))
            ws.report(float(g), float(np.max(ws.checked[3])))
        return vals


def binding_poses(lmi_max_eig: np.ndarray) -> list[int]:
    """Indices of the poses whose LMI is active: ``−λ_max(M̄_i) ≤ BINDING_FACTOR · min_j −λ_max(M̄_j)``.

    At an optimum (γ minimised, the most compliant gains) the smallest slack is the margin ε
    of ``M̄_i ⪯ −εI`` up to the solver's tolerance, and the poses that bind have slack ε; the
    slack of the others is of the size of M̄.  The test uses only the certificate's own
    eigenvalues, so it is recomputed from (Q, L, γ) exactly.  At a feasibility point (fixed
    γ) these are the tightest poses.  When some ``λ_max ≥ 0`` (not certified) they are the
    violated poses.

    Parameters
    ----------
    lmi_max_eig : ndarray, shape (P,)
        ``λ_max(M̄(P_i, γ, Q, L))`` per pose.

    Returns
    -------
    list of int
        Sorted indices into the poses.
    """
    lam = np.asarray(lmi_max_eig, dtype=float)
    if lam.size == 0:
        return []
    worst = float(np.max(lam))
    hit = lam >= 0.0 if worst >= 0.0 else lam >= BINDING_FACTOR * worst
    return [int(i) for i in np.flatnonzero(hit)]
