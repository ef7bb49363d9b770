"""Claims and reports: what was checked, whether it holds, and the numbers.

Kept apart from the numerical checks so that light layers (the simulation's trajectory
checks) can report claims without importing the solvers.  Every verification of every
method answers a `Report` (or a subclass with more fields): its ``passed`` is computed from its
claims, never stored beside them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Claim", "Report"]


@dataclass
class Claim:
    """One checked statement: its name, whether it holds, and the numbers behind it.

    A claim with ``required=False`` is reported for information (e.g. passivity of an LMI 1
    design, which the theory does not promise) and does not enter a report's ``passed``.

    Attributes
    ----------
    name : str
        The readable statement (e.g. ``"‖F_d → y‖∞ ≤ γ at every pose"``).
    holds : bool
    detail : str
        The numbers behind the verdict.
    required : bool
        Enters the report's ``passed``.
    id : str
        A stable identifier of the kind of claim (e.g. ``"hinf_norm"``, ``"positive_real"``,
        ``"sampled_data"``), for code that looks claims up (`Report.claim`); ``""`` when none.
        Not part of `to_dict`: the stored result documents keep their fields.
    """

    name: str
    holds: bool
    detail: str
    required: bool = True
    id: str = ""

    def to_dict(self) -> dict:
        """``name``, ``holds``, ``detail`` and ``required`` (the stored form; ``id`` is not stored)."""
        return {"name": self.name, "holds": bool(self.holds), "detail": self.detail, "required": self.required}

    def __str__(self) -> str:
        tag = ("ok" if self.holds else "FAIL") if self.required else ("info: yes" if self.holds else "info: no")
        return f"[{tag}] {self.name}: {self.detail}"


def _all_hold(claims: list[Claim]) -> bool:
    return all(c.holds for c in claims if c.required)


@dataclass
class Report:
    """A verification: its claims, and ``passed`` when every required claim holds.

    Attributes
    ----------
    claims : list of Claim
    """

    claims: list[Claim] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return _all_hold(self.claims)

    @property
    def failed(self) -> list[Claim]:
        """The required claims that do not hold."""
        return [c for c in self.claims if c.required and not c.holds]

    def claim(self, key: str) -> Claim:
        """The first claim whose ``id`` (or, failing that, whose ``name``) is ``key``.

        Raises
        ------
        KeyError
            No such claim; the message lists the ids and names.
        """
        for c in self.claims:
            if c.id and c.id == key:
                return c
        for c in self.claims:
            if c.name == key:
                return c
        known = ", ".join(f"{c.id} ({c.name})" if c.id else c.name for c in self.claims)
        raise KeyError(f"no claim {key!r}; the claims are: {known}")

    def to_dict(self) -> dict:
        return {"passed": self.passed, "claims": [c.to_dict() for c in self.claims]}

    def __str__(self) -> str:
        return "\n".join(str(c) for c in self.claims)

