"""A claim of a verification report: what was checked, whether it holds, and the numbers.

Kept apart from the numerical checks so that light layers (the simulation's trajectory
checks) can report claims without importing the solvers.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Claim"]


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
