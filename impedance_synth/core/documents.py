"""Compare a stored result document with the one recomputed from its spec.

Every number a result file stores is a claim: ``verify`` recomputes the document from the
stored ``spec`` (and, where a solver chose them, from the stored gains and certificate) and
rejects the file when a stored value differs from the recomputed one.  This module does the
comparison, field by field, for JSON-like trees (dicts, lists, numbers, strings, booleans,
None), and names every field that differs.

Rules (:func:`compare_documents`)
---------------------------------
* Dicts must have the same keys: a stored key that the recomputation does not produce is
  "not recomputed" (a file with extra fields is rejected, so nothing unchecked can hide in
  it), a missing one is "missing".  Lists must have the same length.
* Booleans, None and strings without numbers must be equal.
* Numbers agree when ``|s − r| ≤ rtol·max(|s|, |r|) + atol``; the default ``rtol`` is
  :data:`RTOL` and ``atol`` 0, and a caller gives other tolerances per field (by path
  prefix, the longest matching prefix wins), e.g. for quantities whose round-off is set by a
  larger matrix.
* Numbers inside strings (the claims' details, such as ``"worst 0.0931 at pose 2"``) are
  compared as numbers: the text between them must be equal, and two numbers agree when
  they differ by at most an absolute floor, the larger of :data:`TEXT_ATOL_REL` times the
  largest number in the same string (a noise-level value beside a γ of 10 is not read to 17
  digits) and :data:`TEXT_ATOL`; beyond it, integers printed as such (pose numbers,
  counts) must be equal, and other numbers must agree within ``rtol`` plus the precision
  they are printed with: one unit of the last digit of the coarser of the two (a value on a
  rounding boundary prints either way; an edit of more than one unit is caught).
* A claim with values (a dict with ``template`` and ``values``, see
  `impedance_synth.core.claims`) is compared by its values, never by its text: name,
  ``holds``, ``required`` and template must be equal; each value must agree with the
  recomputed one within the recomputed value's own ``rtol``/``atol`` (its stored unit must be
  the recomputed one and its stored tolerance agree with the recomputed one to :data:`RTOL`,
  so a file cannot loosen its own check: a tolerance derived from a computed scale, such as
  ``1e-12·max|M̄|``, carries that scale's round-off); and the stored ``detail`` must be the
  template rendered with the stored values.  The text rules below remain for strings outside
  such claims (claims without values hold no number).
* Why a text has an absolute floor.  A claim's detail prints residuals that are round-off by
  nature (``relative error 1.42e-15``, a finite-difference error of ``1.27e-11``, a minimum
  eigenvalue of ``-2.99e-14`` where the exact value is 0): another BLAS, thread count or CPU
  gives other digits, and a file written on one machine must still verify on another.  Every
  such number is dimensionless or in the units of a quantity whose own field is compared
  with its own tolerance (``freq_min_eig`` against ``freq_scale``), and its verdict — the
  claim's ``holds`` — is compared exactly; below :data:`TEXT_ATOL` a printed number says
  "round-off", whatever its digits.

Paths name list entries from 1, as the spec's error messages do: ``poses[2].hinf_norm`` is
the second pose's norm.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from impedance_synth.core.claims import render

__all__ = ["Mismatch", "compare_documents", "RTOL", "TEXT_ATOL", "TEXT_ATOL_REL", "mismatch_text"]

#: Default relative tolerance of a stored number against its recomputation.  Recomputation
#: repeats the same floating-point operations, so agreement is usually exact; 1e-6 leaves room
#: for another BLAS or thread count, and is far below any edit a person makes.
RTOL = 1e-6

#: Absolute floor for numbers inside a string, relative to the largest number in that string.
TEXT_ATOL_REL = 1e-9

#: Absolute floor for numbers inside a string: two printed values closer than this are the
#: same round-off (see the module notes).  It is far below the physical numbers claims print
#: (gains, norms, eigenvalues of M̄), whose own fields are compared with their own tolerances.
TEXT_ATOL = 1e-9

_INTEGER = re.compile(r"[-+]?\d+")
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?inf|nan")


@dataclass(frozen=True)
class Mismatch:
    """A stored field that differs from its recomputation.

    Attributes
    ----------
    path : str
        Where, e.g. ``gains.k[2]`` (list entries numbered from 1).
    stored, recomputed : object
        The two values (``recomputed`` is ``None`` for a field that is not recomputed).
    reason : str
        ``"differs"``, ``"missing"``, ``"not recomputed"`` or ``"length"``.
    """

    path: str
    stored: Any
    recomputed: Any
    reason: str = "differs"

    def __str__(self) -> str:
        if self.reason == "missing":
            return f"{self.path}: missing (recomputed {_short(self.recomputed)})"
        if self.reason == "not recomputed":
            return f"{self.path}: a field that verify does not produce (stored {_short(self.stored)})"
        if self.reason == "length":
            return f"{self.path}: {len(self.stored)} entries stored, {len(self.recomputed)} recomputed"
        return f"{self.path}: stored {_short(self.stored)}, recomputed {_short(self.recomputed)}"


def _short(v: Any, limit: int = 80) -> str:
    s = repr(v)
    return s if len(s) <= limit else s[: limit - 1] + "…"


def _norm_path(path: str) -> str:
    """``poses[2].q[1]`` → ``poses[].q[]`` (the form tolerances and skips are given in)."""
    return re.sub(r"\[\d+\]", "[]", path)


def _tolerance(norm: str, rtol: float, atol: float, tolerances: dict[str, tuple[float, float]]):
    best = None
    for prefix in tolerances:
        if norm == prefix or norm.startswith(prefix + ".") or norm.startswith(prefix + "["):
            if best is None or len(prefix) > len(best):
                best = prefix
    return (rtol, atol) if best is None else tolerances[best]


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _numbers_close(s: float, r: float, rtol: float, atol: float) -> bool:
    s, r = float(s), float(r)
    if math.isnan(s) or math.isnan(r):
        return math.isnan(s) and math.isnan(r)
    if math.isinf(s) or math.isinf(r):
        return s == r
    return abs(s - r) <= rtol * max(abs(s), abs(r)) + atol


def _last_digit(token: str) -> float:
    """One unit of the last printed digit of a number token (0 for inf and nan)."""
    t = token.lstrip("+-")
    if t in ("inf", "nan"):
        return 0.0
    mant, _, exp = t.lower().partition("e")
    e = int(exp) if exp else 0
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return 10.0 ** (e - decimals)


def _text_close(s: str, r: str, rtol: float) -> bool:
    ts, tr = _NUMBER.split(s), _NUMBER.split(r)
    ns, nr = _NUMBER.findall(s), _NUMBER.findall(r)
    if ts != tr or len(ns) != len(nr):
        return False
    vals = [abs(float(x)) for x in ns + nr if math.isfinite(float(x))]
    floor = max(TEXT_ATOL_REL * (max(vals) if vals else 0.0), TEXT_ATOL)
    for a, b in zip(ns, nr):
        fa, fb = float(a), float(b)
        if math.isfinite(fa) and math.isfinite(fb) and abs(fa - fb) <= floor:
            continue
        if _INTEGER.fullmatch(a) and _INTEGER.fullmatch(b):
            if int(a) != int(b):
                return False
        elif not _numbers_close(fa, fb, rtol, max(_last_digit(a), _last_digit(b))):
            return False
    return True


def compare_documents(
    stored: Any,
    recomputed: Any,
    *,
    path: str = "",
    rtol: float = RTOL,
    atol: float = 0.0,
    tolerances: dict[str, tuple[float, float]] | None = None,
    skip: frozenset[str] | set[str] = frozenset(),
) -> list[Mismatch]:
    """Every field where ``stored`` differs from ``recomputed`` (empty list: they agree).

    Parameters
    ----------
    stored : dict, list, number, str, bool or None
        The document (or part of it) read from the file.
    recomputed : same
        What verify computed from the spec (same layout).
    path : str
        Name of the root, prefixed to every path reported.
    rtol, atol : float
        Default tolerance of numbers (see the module notes).
    tolerances : dict of str to (rtol, atol), optional
        Tolerances by path prefix in the normalised form ``poses[].hinf_norm`` (list indices
        written ``[]``).
    skip : set of str
        Normalised paths not compared (provenance that cannot be recomputed, such as timings;
        each caller lists them and documents why).

    Returns
    -------
    list of Mismatch
    """
    tolerances = tolerances or {}
    out: list[Mismatch] = []
    _compare(stored, recomputed, path, _norm_path(path), rtol, atol, tolerances, frozenset(skip), out)
    return out


def _child(path: str, key) -> str:
    if isinstance(key, int):
        return f"{path}[{key + 1}]"
    return f"{path}.{key}" if path else str(key)


def _compare(s, r, path, norm, rtol, atol, tolerances, skip, out) -> None:
    """Compare ``s`` with ``r`` at ``path``; ``norm`` is ``path`` normalised (list indices ``[]``),
    carried down the tree so that no path is parsed again."""
    if norm in skip:
        return
    if isinstance(s, dict) and isinstance(r, dict):
        if "template" in r and "values" in r:
            _compare_claim(s, r, path, norm, skip, out)
            return
        for key in list(s) + [k for k in r if k not in s]:  # document order
            child = f"{norm}.{key}" if norm else str(key)
            if child in skip:
                continue
            if key not in r:
                out.append(Mismatch(_child(path, key), s[key], None, "not recomputed"))
            elif key not in s:
                out.append(Mismatch(_child(path, key), None, r[key], "missing"))
            else:
                _compare(s[key], r[key], _child(path, key), child, rtol, atol, tolerances, skip, out)
        return
    if isinstance(s, list) and isinstance(r, list):
        if len(s) != len(r):
            out.append(Mismatch(path, s, r, "length"))
            return
        for i, (a, b) in enumerate(zip(s, r)):
            _compare(a, b, _child(path, i), norm + "[]", rtol, atol, tolerances, skip, out)
        return
    rt, at = _tolerance(norm, rtol, atol, tolerances)
    if _is_number(s) and _is_number(r):
        if not _numbers_close(s, r, rt, at):
            out.append(Mismatch(path, s, r))
        return
    if isinstance(s, str) and isinstance(r, str):
        if s != r and not _text_close(s, r, rt):
            out.append(Mismatch(path, s, r))
        return
    if type(s) is not type(r) or s != r:
        out.append(Mismatch(path, s, r))


_CLAIM_EXACT = ("name", "holds", "required", "template")
_VALUE_KEYS = ("value", "unit", "rtol", "atol")


def _compare_claim(s: dict, r: dict, path: str, norm: str, skip, out: list) -> None:
    """A stored claim with values against its recomputation (module notes: claims).

    Its name, verdict, ``required`` and template must be equal; each value agrees within the
    recomputed value's own tolerance (its unit must be the recomputed one, its tolerance agree
    with the recomputed one to `RTOL`: a tolerance from a computed scale carries its round-off);
    the stored detail must be the recomputed template rendered with the *stored* values, so
    no digit of text is ever compared and an edited detail is still caught.
    """
    for key in list(s) + [k for k in r if k not in s]:
        if f"{norm}.{key}" in skip:
            continue
        if key not in r:
            out.append(Mismatch(_child(path, key), s[key], None, "not recomputed"))
        elif key not in s:
            out.append(Mismatch(_child(path, key), None, r[key], "missing"))
        elif key in _CLAIM_EXACT and (type(s[key]) is not type(r[key]) or s[key] != r[key]):
            out.append(Mismatch(_child(path, key), s[key], r[key]))
    sv, rv = s.get("values"), r["values"]
    where = _child(path, "values")
    if not isinstance(sv, dict):
        out.append(Mismatch(where, sv, rv))
        return
    well_formed = True
    for key in list(sv) + [k for k in rv if k not in sv]:
        at = _child(where, key)
        if key not in rv:
            out.append(Mismatch(at, sv[key], None, "not recomputed"))
            well_formed = False
            continue
        if key not in sv:
            out.append(Mismatch(at, None, rv[key], "missing"))
            well_formed = False
            continue
        a, b = sv[key], rv[key]
        if not isinstance(a, dict) or set(a) != set(_VALUE_KEYS):
            out.append(Mismatch(at, a, b))
            well_formed = False
            continue
        if type(a["unit"]) is not type(b["unit"]) or a["unit"] != b["unit"]:
            out.append(Mismatch(_child(at, "unit"), a["unit"], b["unit"]))
        for k in ("rtol", "atol"):  # the recomputed tolerance is the one used; the stored one must be it
            if not (_is_number(a[k]) and _is_number(b[k]) and _numbers_close(a[k], b[k], RTOL, 0.0)):
                out.append(Mismatch(_child(at, k), a[k], b[k]))
        if not _value_close(a["value"], b["value"], float(b["rtol"]), float(b["atol"])):
            out.append(Mismatch(_child(at, "value"), a["value"], b["value"]))
    if "detail" in s and "detail" in r and well_formed:
        try:
            expected = render(r["template"], sv)
        except (KeyError, ValueError, TypeError, IndexError):
            expected = None
        if s["detail"] != expected:
            out.append(Mismatch(_child(path, "detail"), s["detail"], expected if expected is not None else r["detail"]))


def _value_close(s: Any, r: Any, rtol: float, atol: float) -> bool:
    """A claim's stored value against the recomputed one (`impedance_synth.core.claims.Value`)."""
    if isinstance(r, list):
        return isinstance(s, list) and len(s) == len(r) and all(_value_close(a, b, rtol, atol) for a, b in zip(s, r))
    if isinstance(r, int) and not isinstance(r, bool):  # a count or an index
        return type(s) is int and s == r
    if _is_number(r) and _is_number(s) and not isinstance(s, int):
        return _numbers_close(s, r, rtol, atol)
    return type(s) is type(r) and s == r


def mismatch_text(mismatches: list[Mismatch], limit: int = 5) -> str:
    """The first ``limit`` mismatches as one line each, and how many more there are."""
    lines = [str(m) for m in mismatches[:limit]]
    if len(mismatches) > limit:
        lines.append(f"… and {len(mismatches) - limit} more field(s)")
    return "; ".join(lines)
