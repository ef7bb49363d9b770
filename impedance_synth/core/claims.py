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
    """

    name: str
    holds: bool
    detail: str
    required: bool = True

    def to_dict(self) -> dict:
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

    def claim(self, name: str) -> Claim:
        """The claim called ``name``; `KeyError` listing the names otherwise."""
        for c in self.claims:
            if c.name == name:
                return c
        raise KeyError(f"no claim {name!r}; the claims are: {', '.join(c.name for c in self.claims)}")

    def to_dict(self) -> dict:
        return {"passed": self.passed, "claims": [c.to_dict() for c in self.claims]}

    def __str__(self) -> str:
        return "\n".join(str(c) for c in self.claims)

