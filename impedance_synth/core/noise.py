"""Absolute tolerances of claim values at noise level, from the scale they are computed at.

A claim's number that is zero in exact arithmetic (a residual, an asymmetry, the smallest
eigenvalue of a singular matrix) means "round-off" below some absolute level, proportional
to the scale of the quantity it is computed from: a `Value` gets that level as its ``atol``
(`impedance_synth.core.claims`).  The tolerance is itself compared exactly by ``verify`` (a
stored file cannot loosen its own check), so it must come out the same on every machine and
for inputs moved by round-off, whereas a scale computed from the data does not: the scale is
first rounded to its nearest power of ten (`decade`).  Only a scale within round-off of a
rounding boundary, 10^(k + ½) = 3.162…·10^k, can land on either side; the two tolerances then
differ by a factor of ten and a file solved on one side does not verify on the other.
"""

from __future__ import annotations

import math

__all__ = ["decade", "noise_atol"]


def decade(x: float) -> float:
    """|x| rounded to its nearest power of ten (on a log scale); 0 for 0, NaN or ±inf.

    The power is parsed from text (``float("1e-5")``), which is correctly rounded on every
    platform, rather than computed with ``pow``.
    """
    x = abs(float(x))
    if x == 0.0 or not math.isfinite(x):
        return 0.0
    return float(f"1e{round(math.log10(x))}")


def noise_atol(rel: float, scale: float) -> float:
    """``rel`` times the decade of ``scale``: the absolute tolerance of a value at noise level.

    Parameters
    ----------
    rel : float
        The level below which the value means round-off, relative to its scale (e.g. 1e-10).
    scale : float
        The size of the quantities the value is computed from (same unit as the value).

    Returns
    -------
    float
        0 when the scale is 0 (an exact zero: the value is compared exactly).
    """
    return float(rel) * decade(scale)
