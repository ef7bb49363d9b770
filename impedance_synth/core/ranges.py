"""The physical ranges every input is held to, and the bounded number types of the spec schemas.

One place for each range, with the reason for it beside it: the spec schemas
(`impedance_synth.methods.schema` and the method and workflow schemas), the robot loaders
(`impedance_synth.robots`) and the linearisation (`impedance_synth.opspace`) all read them
here, and the generated spec reference prints them.  A value outside its range is refused
where it is read, naming the field, before any numerics; the ranges are wide (decades
around the papers' values) so that no meaningful design is refused, and narrow enough that
none of the numbers reaches the limits of double precision or of the SDP solvers.

The number types (`Number`, `bounded`, `Count`) accept a number or a safe expression
(`impedance_synth.core.expr`), refuse ``true``/``false`` as numbers and NaN/±inf, and
state their range as pydantic constraints, which the spec reference renders.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import BeforeValidator, Field, Strict

from impedance_synth.core.errors import InputError
from impedance_synth.core.expr import MAX_NUMBER, ExpressionError, evaluate  # MAX_NUMBER: defined where every number read is evaluated

__all__ = ["MAX_NUMBER", "MAX_NUMBER_TEXT", "POSE_MAX", "GAMMA_RANGE", "WEIGHT_RANGE", "MASS_RANGE",
           "LINK_MASS_MAX", "LENGTH_RANGE", "INERTIA_RTOL", "NEAR_SINGULAR_CONDITION", "DEFAULT_MAX_CONDITION",
           "MAX_CONDITION_CEILING", "CONTROL_RATE_MAX", "DELAY_SAMPLES_MAX", "SAMPLES_RANGE", "Number", "bounded", "Count", "number", "range_text",
           "check_range", "check_pose", "check_unique"]

#: The most characters of a number as written.  A 64-bit float holds 17 significant digits, and
#: an expression (`impedance_synth.core.expr`) may take 200 characters; a literal beyond that (a
#: pose entry of 5000 digits) is not a value anyone meant, and an integer of more than 4300
#: digits would stop Python's own conversion with a traceback.
MAX_NUMBER_TEXT = 200
#: Largest |q| of a pose entry, rad (or m for a prismatic joint): two turns either way.  Wide
#: enough for a continuous joint wound twice and for every limit of the shipped arms (UR's
#: ±2π the widest), and a pose beyond it is a unit slip (degrees for radians: 90 is out) or a
#: typo, not a configuration: 1e200 rad evaluates sin and cos of round-off.
POSE_MAX = 4 * math.pi
#: The L2-gain bound γ of Larby & Forni's LMI (8): six decades either side of 1 around the
#: papers' 0.1 … 10.  γ enters the LMI as a −γI block beside the plant's entries of order 1
#: (weights of order 1, Λ⁻¹ of a robot); below 1e-6 it is the size of the solvers' absolute
#: tolerances and of the default margin (1e-6), above 1e6 the block dwarfs the others by more
#: than the solvers' relative accuracy (about 1e-8) can resolve — γ = 1e308 reached the
#: solver and overflowed there.
GAMMA_RANGE = (1e-6, 1e6)
#: Entries (or eigenvalues) of the weights W1, W2 of eq. (5): positive (a zero or negative
#: weight removes or inverts a coordinate of y, which makes γ mean nothing there) and within
#: the same six decades as γ, against which they are measured.
WEIGHT_RANGE = (1e-6, 1e6)
#: Mass of a link of ``planar_2link``, kg: from a milligram to 100 t.  The 2-link's two masses
#: are its whole inertia, so each must be physical: M(q) then stays far above round-off and
#: far below overflow (1e300 kg made Λ singular in double precision).
MASS_RANGE = (1e-6, 1e5)
#: Largest mass of one link of a URDF, kg (100 t: beyond the heaviest link of any industrial
#: arm).  A URDF link may weigh nothing (a tool or sensor frame, mass 0 and inertia 0).
LINK_MASS_MAX = 1e5
#: Length of a link of ``planar_2link``, m: a millimetre to 100 m.
LENGTH_RANGE = (1e-3, 1e2)
#: Relative tolerance of the physical checks of a link's rotational inertia (principal moments
#: ≥ 0 and I1 + I2 ≥ I3): a thin rod sits exactly on the triangle inequality (I1 ≈ 0, I2 = I3),
#: and moments printed to 4 significant digits each carry a rounding of up to 5e-4 of
#: themselves, so two of them may miss it by 1e-3 of the largest.  The Panda's link 2 has
#: I1 + I2 − I3 = 5.5e-5 of I3, inside the tolerance on the right side.
INERTIA_RTOL = 1e-3
#: Condition number of J_c above which a pose gets a warning naming it (the gains there are
#: certified but sensitive).  Λ = J_c⁻ᵀ M J_c⁻¹ has cond(Λ) ≤ cond(J_c)² cond(M): at 1e3
#: the stiffest and softest directions of Λ differ by 1e6 times cond(M), so the gains along
#: the near-singular direction grow with it and a small error of the pose moves them a lot.
NEAR_SINGULAR_CONDITION = 1e3
#: Condition number of J_c above which a pose is refused (`SingularPoseError`) unless the
#: spec raises ``synthesis.max_jacobian_condition``.  At 1e6, cond(Λ) reaches 1e12 cond(M):
#: the LMI then holds entries 12 decades apart, beyond the solvers' relative accuracy (about
#: 1e-8) by four, and the certified gains are numbers of the solver's round-off (measured: the
#: 2-link at q = (0, 1e-7), cond 5e7, returned k = 4.7e11 N/m).
DEFAULT_MAX_CONDITION = 1e6
#: The largest ``max_jacobian_condition`` a spec may ask for: at 1e8, cond(Λ) ≈ 1e16 reaches
#: the precision of a double itself, and Λ is round-off in the inverse.
MAX_CONDITION_CEILING = 1e8
#: Fastest controller rate, Hz (``synthesis.control_rate``, a scenario's ``control_rate``): 1 MHz,
#: twenty times the fastest torque loops of industrial drives; beyond it the zero-order hold is
#: continuous time to the precision of the certificate, and a simulation needs 10⁶ steps a second.
CONTROL_RATE_MAX = 1e6
#: Most samples of computational delay (``synthesis.delay_samples``): the torque of period k is
#: computed from the state of period k − N.  Real torque loops have one (ros2_control's
#: read → update → write, libfranka, KUKA FRI) or two; ten is 10 ms at 1 kHz, beyond any
#: computational delay, and each sample adds N_c states to the certified loop (the pending
#: torques): at 7 coordinates and N = 10 the sampled LMI's blocks are 186 × 186.
DELAY_SAMPLES_MAX = 10
#: Samples of a time response (``simulation.n_samples``): at least 2 (a start and an end),
#: at most 10⁶ (a result stores traces of them; more is a typo).
SAMPLES_RANGE = (2, 1_000_000)


def number(value: Any, what: str | None = None) -> float:
    """``value`` (a number or a safe expression) as a finite float; `InputError` otherwise.

    ``true``/``false`` are not numbers here (Python counts them as 1 and 0); an integer too
    large for a float is refused by name.  ``what`` prefixes the message (None: the bare
    reason, for pydantic validators whose error location names the field).
    """
    try:
        return evaluate(value)
    except ExpressionError as e:
        raise InputError(str(e) if what is None else f"{what}: {e}") from None


def _number(value: Any) -> Any:
    """Before-validator of `Number`: expressions evaluated, booleans refused, the rest left to pydantic."""
    if isinstance(value, (bool, int, float, str)):
        return number(value)
    return value


#: A finite number, or an expression such as ``pi/2`` evaluated to one.
Number = Annotated[float, BeforeValidator(_number), Field(allow_inf_nan=False)]


def bounded(lo: float | None = None, hi: float | None = None, *, low_open: bool = False) -> Any:
    """A `Number` within ``[lo, hi]`` (``(lo, hi]`` with ``low_open``); None: no bound on that side.

    The bounds are pydantic constraints: the error names the field and the bound, and the
    spec reference prints them.
    """
    lower = {} if lo is None else ({"gt": lo} if low_open else {"ge": lo})
    upper = {} if hi is None else {"le": hi}
    return Annotated[Number, Field(**lower, **upper)]


def Count(lo: int | None = None, hi: int | None = None) -> Any:  # noqa: N802 (a type, spelt as one)
    """A whole number within ``[lo, hi]``: strictly an integer (``2001.5`` and ``2001.0`` are
    refused, as are ``true``/``false``), as pydantic constraints."""
    bounds = {**({} if lo is None else {"ge": lo}), **({} if hi is None else {"le": hi})}
    return Annotated[int, Strict(), Field(**bounds)]


def range_text(lo: float | None, hi: float | None, unit: str = "", *, low_open: bool = False) -> str:
    """``[lo, hi] unit`` (``(lo, hi]``, ``≥ lo``, ``≤ hi``) for messages; "" without bounds."""
    u = f" {unit}" if unit else ""
    if lo is None and hi is None:
        return ""
    if hi is None:
        return f"{'>' if low_open else '≥'} {lo:g}{u}"
    if lo is None:
        return f"≤ {hi:g}{u}"
    return f"{'(' if low_open else '['}{lo:g}, {hi:g}]{u}"


def check_range(what: str, value: float, lo: float | None, hi: float | None, unit: str = "",
                *, low_open: bool = False) -> float:
    """``value`` if it is finite and within ``[lo, hi]`` (``(lo, hi]``); `InputError` naming ``what``."""
    ok = math.isfinite(value) and (lo is None or (value > lo if low_open else value >= lo)) \
        and (hi is None or value <= hi)
    if not ok:
        where = range_text(lo, hi, unit, low_open=low_open)
        where = f" {'in ' if where.startswith(('[', '(')) else ''}{where}" if where else ""
        raise InputError(f"{what} must be a finite number{where}, got {value:g}{' ' + unit if unit else ''}")
    return value


def check_pose(what: str, q) -> list[float]:
    """Every entry of the pose ``q`` within ±`POSE_MAX`; `InputError` naming ``what`` and the joint."""
    if not isinstance(q, (list, tuple)):
        raise InputError(f"{what}: expected a list of joint values, got {q!r}")
    for j, x in enumerate(q, start=1):
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise InputError(f"{what}, joint {j}: expected a number, got {x!r}")
        if not math.isfinite(x):
            raise InputError(f"{what}, joint {j}: {x!r} is not a finite number")
        if not abs(x) <= POSE_MAX:
            raise InputError(f"{what}, joint {j}: {x:g} is beyond ±4π = ±{POSE_MAX:.4g} rad (or m) — two turns; "
                             f"joint values are in rad, not degrees")
    return list(q)


def check_unique(what: str | None, labels) -> None:
    """`InputError` naming ``what`` (None: a pydantic validator's, whose location names the field)
    and the repeated entry unless every entry of ``labels`` differs."""
    seen: dict = {}
    for i, label in enumerate(labels, start=1):
        if label in seen:
            raise InputError(f"{what + ': ' if what else ''}{label!r} is given twice (entries {seen[label]} and {i}); "
                             f"each must differ")
        seen[label] = i
