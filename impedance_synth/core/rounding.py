"""Numbers printed so that they can be used: a bound rounded up at its printed digits.

A bound printed to six digits by ``{:.6g}`` is rounded to the nearest: half the time below the
number it prints.  For a boundary value (the smallest γ a design certifies) that is the wrong
side: a task that asks for the printed γ asks for less than the boundary and is infeasible.
`round_up` prints such a number on the safe side.
"""

from __future__ import annotations

import math
from decimal import ROUND_CEILING, Decimal

__all__ = ["round_up"]


def round_up(x: float, digits: int = 6, rtol: float = 0.0) -> float:
    """The smallest number of ``digits`` significant digits that is at least ``x·(1 + rtol)``.

    The result prints as those digits with ``{:.{digits}g}``: ``round_up(0.0081792800046, 6,
    1e-6)`` is ``0.00817929`` (``0.00817928`` is below the number, and below it by less than
    ``rtol``).  Zero, negative numbers (rounded towards +∞), inf and NaN are returned as they are
    (a negative ``x`` is moved by ``rtol·|x|`` towards +∞ too).

    Parameters
    ----------
    x : float
    digits : int
        Significant digits, ≥ 1.
    rtol : float
        Relative safety added before rounding (≥ 0), e.g. the relative accuracy of the solver
        that computed ``x``.
    """
    if digits < 1:
        raise ValueError(f"digits must be >= 1, got {digits!r}")
    x = float(x)
    if not math.isfinite(x) or x == 0.0:
        return x
    y = Decimal(repr(x)) + Decimal(repr(abs(x) * float(rtol)))
    exponent = y.adjusted() - digits + 1  # the place of the last printed digit
    z = y.quantize(Decimal(1).scaleb(exponent), rounding=ROUND_CEILING)
    return float(z)
