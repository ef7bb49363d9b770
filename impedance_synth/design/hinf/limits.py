"""Physical bounds on the synthesised gains, and which of them a design sits on.

`GainLimits` is what a caller gives (per coordinate of ``z_c``, in its SI units); `Bounds` is
the same resolved to arrays of length N for the SDP (:mod:`impedance_synth.design.hinf.sdp`,
where the limits enter LMI 2 as linear conditions, see
:func:`impedance_synth.design.hinf.synthesize`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from impedance_synth.core.errors import DimensionError, InputError, InputTypeError

__all__ = ["ACTIVE_RTOL", "Bounds", "GainLimits", "active_limits", "within_limits"]


#: Relative tolerance within which a gain counts as sitting on its limit (``active_limits``).
ACTIVE_RTOL = 1e-3


def _limit_value(name: str, value, *, allow_zero: bool):
    """Validate one limit: None, a float, or a sequence of floats; returns None/float/tuple."""
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    if arr.ndim > 1:
        raise DimensionError(
            f"Incompatible dimensions of {name}: expected a scalar or a vector, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must hold finite numbers, got {arr.tolist()}")
    if allow_zero and np.any(arr < 0):
        raise InputError(f"{name} must be >= 0, got {arr.tolist()}")
    if not allow_zero and np.any(arr <= 0):
        raise InputError(f"{name} must be > 0, got {arr.tolist()}")
    return float(arr) if arr.ndim == 0 else tuple(float(v) for v in arr)


@dataclass(frozen=True)
class GainLimits:
    """Physical bounds on the synthesised gains.

    Each per-coordinate bound is ``None`` (not imposed), one float for every coordinate or a
    sequence of N floats (coordinate j of ``z_c``).  Units follow the coordinate: N/m or
    N·m/rad for stiffness, N·s/m or N·m·s/rad for damping.

    Attributes
    ----------
    k_max, b_max : float or sequence of float or None
        Upper bounds on the stiffness ``k_j`` and damping ``b_j`` (structure "diagonal").
        They are imposed together, through one linear condition per coordinate that bounds
        both (see :func:`impedance_synth.design.hinf.synthesize`), so give both or neither.
    k_min, b_min : float or sequence of float or None
        Lower bounds on ``k_j`` and ``b_j`` (structure "diagonal"); ``None`` means 0 (the gains
        are positive anyway).
    norm_max : float or None
        Bound on the spectral norm ``‖K‖₂`` of the whole gain matrix, in the SI units of K.
        Meant for structure "full"; also valid for "diagonal", where
        ``‖K‖₂ = max_j √(k_j² + b_j²)``.
    """

    k_max: float | Sequence[float] | None = None
    b_max: float | Sequence[float] | None = None
    k_min: float | Sequence[float] | None = None
    b_min: float | Sequence[float] | None = None
    norm_max: float | None = None

    def __post_init__(self) -> None:
        for name in ("k_max", "b_max"):
            object.__setattr__(self, name, _limit_value(name, getattr(self, name), allow_zero=False))
        for name in ("k_min", "b_min"):
            object.__setattr__(self, name, _limit_value(name, getattr(self, name), allow_zero=True))
        if self.norm_max is not None:
            nm = _limit_value("norm_max", self.norm_max, allow_zero=False)
            if not isinstance(nm, float):
                raise InputError(f"norm_max must be one number, got {self.norm_max!r}")
            object.__setattr__(self, "norm_max", nm)
        if (self.k_max is None) != (self.b_max is None):
            raise InputError(
                "GainLimits: k_max and b_max must be given together "
                f"(got k_max={self.k_max!r}, b_max={self.b_max!r}); the linear condition of LMI 2 "
                "bounds stiffness and damping of a coordinate at once"
            )

    @property
    def has_elementwise(self) -> bool:
        """True if any of k_max, b_max, k_min, b_min is set."""
        return any(v is not None for v in (self.k_max, self.b_max, self.k_min, self.b_min))

    @property
    def has_upper(self) -> bool:
        """True if k_max and b_max are set."""
        return self.k_max is not None and self.b_max is not None

    def vector(self, name: str, n: int) -> np.ndarray | None:
        """Limit ``name`` as a float array of length ``n`` (``None`` if not set)."""
        value = getattr(self, name)
        if value is None:
            return None
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            return np.full(n, float(arr))
        if arr.shape != (n,):
            raise DimensionError(f"Incompatible dimensions of GainLimits.{name}: expected ({n},), got {arr.shape}")
        return arr.copy()


@dataclass
class Bounds:
    """GainLimits resolved to arrays of length N."""

    k_max: np.ndarray | None
    b_max: np.ndarray | None
    k_min: np.ndarray
    b_min: np.ndarray
    norm_max: float | None

    @classmethod
    def resolve(cls, limits: GainLimits | None, n: int) -> Bounds:
        if limits is None:
            return cls(None, None, np.zeros(n), np.zeros(n), None)
        if not isinstance(limits, GainLimits):
            raise InputTypeError(f"limits must be a GainLimits or None, got {type(limits).__name__}")
        k_min = limits.vector("k_min", n)
        b_min = limits.vector("b_min", n)
        out = cls(
            limits.vector("k_max", n),
            limits.vector("b_max", n),
            np.zeros(n) if k_min is None else k_min,
            np.zeros(n) if b_min is None else b_min,
            limits.norm_max,
        )
        if out.k_max is not None:
            for lo, hi, what in ((out.k_min, out.k_max, "k"), (out.b_min, out.b_max, "b")):
                bad = np.flatnonzero(lo > hi)
                if bad.size:
                    j = int(bad[0])
                    raise InputError(
                        f"GainLimits: {what}_min[{j + 1}] = {lo[j]:g} exceeds {what}_max[{j + 1}] = {hi[j]:g}"
                    )
        return out

    @property
    def has_lower(self) -> bool:
        return bool(np.any(self.k_min > 0) or np.any(self.b_min > 0))


def active_limits(k, b, Q, L, bounds: Bounds, rtol: float) -> list[str]:
    """Limits met within ``rtol``: elementwise ones by the gains themselves, ``norm_max`` by
    the bound that the LMI proves, ``‖L‖₂ / λ_min(Q)`` (``‖K‖₂`` itself may stay below it)."""
    active: list[str] = []
    if k is not None:
        n = k.size
        for j in range(n):
            if bounds.k_max is not None and k[j] >= bounds.k_max[j] * (1.0 - rtol):
                active.append(f"k_max[{j + 1}]")
            if bounds.b_max is not None and b[j] >= bounds.b_max[j] * (1.0 - rtol):
                active.append(f"b_max[{j + 1}]")
            if bounds.k_min[j] > 0 and k[j] <= bounds.k_min[j] * (1.0 + rtol):
                active.append(f"k_min[{j + 1}]")
            if bounds.b_min[j] > 0 and b[j] <= bounds.b_min[j] * (1.0 + rtol):
                active.append(f"b_min[{j + 1}]")
    if bounds.norm_max is not None and (
        np.linalg.norm(L, 2) / np.linalg.eigvalsh(Q)[0] >= bounds.norm_max * (1.0 - rtol)
    ):
        active.append("norm_max")
    return active


def within_limits(k, b, K, bounds: Bounds) -> bool:
    """Whether gains meet the limits exactly (no tolerance): ``k_min ≤ k ≤ k_max``, the same for
    b (structure "diagonal"; k, b None for "full"), and ``‖K‖₂ ≤ norm_max``."""
    if k is not None:
        if bounds.k_max is not None and (np.any(k > bounds.k_max) or np.any(b > bounds.b_max)):
            return False
        if np.any(k < bounds.k_min) or np.any(b < bounds.b_min):
            return False
    return bounds.norm_max is None or bool(np.linalg.norm(K, 2) <= bounds.norm_max)
