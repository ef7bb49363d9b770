"""What the method modules share: readers of spec values and helpers of their verification.

* Spec readers: `matrix_of` (a number, a diagonal or a matrix, `SpecError` naming the field),
  `number_fields` (the schema validator of fields holding numbers or expressions), `RangeSpec`
  (``num`` values from ``start`` to ``stop``), `MatrixIn` (the schema type of a matrix field).
* Stored documents: `result_document` (the fields every method's result document ends with),
  `stored_method` and `doc_array`/`doc_square` (reading a document back).
* Verification helpers: `verify_document` runs the two opinions of a ``verify``: the stored
  document is recomputed from its ``spec`` (`recomputed_document`) and compared field by field
  with the tolerances of its matrices and modes (`matrix_tolerances`, `compare_modes` against
  `first_order_matrix`, `settle_kind`); a document without a spec may hold only the fields its
  independent claims check (`reject_unchecked`).
* Claim values: the numbers of the claims of ``method: damping`` and ``method: modal`` as
  `impedance_synth.core.claims.Value` with their tolerances (`residual_value`, `root_value`,
  `eigenvalue_value`, `spd_part`), and details made of parts (`joined_parts`).
"""

from __future__ import annotations

import copy
import json
import math
import re
from collections import OrderedDict
from pathlib import Path
from typing import Any, Callable, Union

import numpy as np
from pydantic import field_validator
from scipy.optimize import linear_sum_assignment

from impedance_synth.core.claims import Claim, Report, Value, escaped, renamed_part
from impedance_synth.core.clusters import CLUSTER_GAP_RTOL, Spectrum, check_cluster, clusters, mode_roots
from impedance_synth.core.documents import RTOL, Mismatch, compare_documents, mismatch_text
from impedance_synth.core.errors import DimensionError, InputError, SpecError
from impedance_synth.core.expr import numbers
from impedance_synth.core.jsonio import plain
from impedance_synth.core.noise import noise_atol
from impedance_synth.core.ranges import Count
from impedance_synth.core.validate import as_square
from impedance_synth.methods.schema import Num, StrictModel
from impedance_synth.opspace.plant import state_matrix

__all__ = ["matrix_of", "number_fields", "MatrixIn", "RangeSpec", "result_document",
           "stored_method", "doc_array", "doc_square", "rel_diff", "verify_document",
           "spd_part", "residual_value", "root_value", "eigenvalue_value", "escaped", "joined_parts",
           "recomputed_document", "matrix_tolerances", "settle_kind", "mode_tolerances",
           "first_order_matrix", "compare_modes", "in_document_order", "disagreement_error", "design_checks_claim",
           "only_checked_fields", "reject_unchecked", "PROVENANCE", "REBUILD_RTOL", "MATRIX_ATOL_REL",
           "KIND_TOL", "RECOMPUTED_CACHE_SIZE", "MODE_FIELDS"]

#: The schema type of a spec matrix: one number (× I), a diagonal, or a full matrix; expressions allowed.
MatrixIn = Union[float, str, list[Num], list[list[Num]]]


# --------------------------------------------------------------------------- spec readers
def matrix_of(field_name: str, value, n: int, *, mention_scalar: bool = False) -> np.ndarray:
    """A spec matrix: a full n×n list of lists, a diagonal (list of n), or one number (× I).

    The forms are read by `impedance_synth.core.validate.as_square`; this adds the spec's
    messages, which name the field and the expected sizes (`SpecError`).

    Parameters
    ----------
    field_name : str
        The field, e.g. ``"K_C"`` or ``"potential.terms[1].K"``.
    value : float, list of float, or list of lists
    n : int
        Expected size.
    mention_scalar : bool
        List "one number" among the accepted forms in the error message.

    Returns
    -------
    ndarray, shape (n, n)
    """
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise SpecError(f"{field_name}: expected one number, a diagonal of {n} numbers or an {n}×{n} matrix, "
                        f"got {value!r}") from None
    if a.ndim == 1 and a.size != n:
        forms = "one number, a diagonal" if mention_scalar else "a diagonal"
        raise SpecError(f"{field_name}: expected {forms} of {n} numbers or an {n}×{n} matrix, got {a.size} numbers")
    if a.ndim == 2 and a.shape != (n, n):
        raise SpecError(f"{field_name}: expected an {n}×{n} matrix, got shape {a.shape[0]}×{a.shape[1]}")
    try:
        return as_square(field_name, a, n)
    except (InputError, DimensionError) as e:
        raise SpecError(f"{field_name}: {e}") from None


def _read_numbers(cls, v):
    return numbers(v, None)  # the validation error's location names the field


def _read_optional_numbers(cls, v):
    return None if v is None else numbers(v, None)


def number_fields(*fields: str, optional: bool = False):
    """The before-validator of spec fields holding numbers, expressions or (nested) lists of them.

    Each value is read by `impedance_synth.core.expr.numbers` under its field's name (an
    expression error names the field).  Use in a model body: ``_num = number_fields("K", "D")``.

    Parameters
    ----------
    *fields : str
        The field names.
    optional : bool
        Keep None (a field left out) as None rather than reject it.
    """
    return field_validator(*fields, mode="before")(_read_optional_numbers if optional else _read_numbers)


class RangeSpec(StrictModel):
    """``num`` evenly spaced values from ``start`` to ``stop`` (both included); each may be an expression.

    The one reader of ``{start, stop, num}`` in specs: a study's values (``method: modal``) and a
    swept parameter's ``linspace`` (`impedance_synth.workflows.sweep`).  A user of it that needs
    more (at least two values, positive ends) checks that itself.
    """

    start: float
    stop: float
    #: How many values (a whole number).
    num: Count(1, 1_000_000)

    _num = number_fields("start", "stop")

    def points(self) -> np.ndarray:
        """The values, shape (num,)."""
        return np.linspace(self.start, self.stop, self.num)


# --------------------------------------------------------------------------- stored documents
def result_document(result, fields: dict, *, report: Report | None = None) -> dict:
    """A result's JSON document: its ``method`` and ``name``, ``fields``, then what every result ends with.

    The end: ``verification`` (``report``, by default the result's own `Report`), ``timing``,
    ``spec`` and ``spec_dir``.  Made plain for JSON (`impedance_synth.core.jsonio.plain`).
    """
    report = result.report if report is None else report
    doc = {"method": result.method, "name": result.name, **fields,
           "verification": report.to_dict(), "timing": result.timing, "spec": result.spec,
           "spec_dir": result.spec_dir}
    return plain(doc)


def stored_method(doc: dict, method: str) -> None:
    """`SpecError` unless ``doc`` is a result document of ``method``."""
    if not isinstance(doc, dict) or doc.get("method") != method:
        raise SpecError(f"result: method must be {method!r}")


def doc_square(doc: dict, key: str) -> np.ndarray:
    """``doc[key]`` as a finite square float matrix (`doc_array`); `SpecError` otherwise."""
    a = doc_array(doc, key, (None, None))
    if a.shape[0] != a.shape[1]:
        raise SpecError(f"result: {key}: expected a square matrix, got {a.shape[0]}×{a.shape[1]}")
    return a


def doc_array(doc: dict, key: str, shape: tuple, *, where: str = "result") -> np.ndarray:
    """``doc[key]`` as a finite float array of ``shape`` (None in ``shape``: any size); `SpecError` otherwise."""
    if not isinstance(doc, dict) or doc.get(key) is None:
        raise SpecError(f"{where}: missing field {key!r}")
    try:
        a = np.asarray(doc[key], dtype=float)
    except (TypeError, ValueError):
        raise SpecError(f"{where}: {key} must be " + ("a list of numbers" if len(shape) == 1 else
                                                     "a matrix of numbers (list of lists)")) from None
    if a.ndim != len(shape) or any(s is not None and s != t for s, t in zip(shape, a.shape)):
        want = "×".join("m" if s is None else str(s) for s in shape)
        raise SpecError(f"{where}: {key}: expected shape {want}, got {'×'.join(map(str, a.shape)) or 'a number'}")
    if not np.all(np.isfinite(a)):
        raise SpecError(f"{where}: {key} must hold finite numbers")
    return a


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max(1, max |b|) (inf for different shapes)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return float("inf")
    return float(np.max(np.abs(a - b), initial=0.0) / max(1.0, float(np.max(np.abs(b), initial=0.0))))


def spd_part(name: str, X: np.ndarray, unit: str = "") -> tuple[bool, str, dict]:
    """Whether X is symmetric (to 1e-12) positive definite, and the numbers behind it.

    Returns
    -------
    ok : bool
    template : str
        ``"{name}: max |{name} - {name}ᵀ| / max |{name}| = …, smallest eigenvalue …"``.
    values : dict
        ``{name}_asym``, a relative residual (`residual_value`), and ``{name}_lam``, the smallest
        eigenvalue in ``unit`` (`eigenvalue_value`).
    """
    asym = rel_diff(X, X.T)
    lam = np.linalg.eigvalsh(0.5 * (X + X.T))
    ok = asym <= 1e-12 and lam[0] > 0
    template = (f"{name}: max |{name} - {name}ᵀ| / max |{name}| = {{{name}_asym:.2e}}, "
                f"smallest eigenvalue {{{name}_lam:.6g}}")
    return bool(ok), template, {f"{name}_asym": residual_value(asym),
                                f"{name}_lam": eigenvalue_value(lam[0], lam, unit)}


# --------------------------------------------------------------------------- claim values
def residual_value(err: float, unit: str = "") -> Value:
    """A relative residual or difference (scale 1) as a claim's value: `MATRIX_ATOL_REL` absolutely.

    Stored matrices and the same matrices rebuilt or mapped back agree to the round-off of their
    largest entries (`MATRIX_ATOL_REL`); below it the number says "round-off", whatever its digits.
    """
    return Value(float(err), unit, atol=noise_atol(MATRIX_ATOL_REL, 1.0))


def root_value(x: float, unit: str = "1/s") -> Value:
    """A real part or modulus of an eigenvalue of A as a claim's value: `CLUSTER_GAP_RTOL` relative.

    Near a double root (a critically damped mode) a computed root moves by √ of A's round-off,
    ≈ 1e-5 relative for A by central differences; `CLUSTER_GAP_RTOL` bounds that movement.
    """
    return Value(float(x), unit, rtol=CLUSTER_GAP_RTOL)


def eigenvalue_value(lam: float, eigenvalues, unit: str = "") -> Value:
    """An eigenvalue of a symmetric matrix as a claim's value: `MATRIX_ATOL_REL` of the decade of
    its largest |eigenvalue| absolutely (the round-off of the matrix's largest entries)."""
    scale = float(np.max(np.abs(eigenvalues), initial=0.0))
    return Value(float(lam), unit, atol=noise_atol(MATRIX_ATOL_REL, scale))


def joined_parts(parts: list[tuple[str, dict]], prefix: str, sep: str = ", ") -> tuple[str, dict]:
    """Parts of a detail, each a (template, values) pair, joined by ``sep``.

    The fields of part k (from 1) are renamed ``{prefix}{k}_{name}``, so that parts may use the
    same names (``"mode {i}: ζ {z:.6g}"`` for every mode that is wrong).
    """
    out, values = [], {}
    for k, (template, vals) in enumerate(parts, start=1):
        t, v = renamed_part(template, vals, f"{prefix}{k}_")
        out.append(t)
        values.update(v)
    return sep.join(out), values


# --------------------------------------------------------------------------- the recomputation
#: Fields of a result that are not claims and are not compared with the recomputation.
#: ``timing``: the wall-clock times of the run that wrote the file; no recomputation repeats them.
#: ``spec_dir``: an input beside ``spec``, not a claim: the folder the spec's relative paths (a
#: ``urdf``) resolve from.  verify rebuilds from it: where it matters, a wrong folder changes or
#: breaks the rebuild and is caught; where it does not (a named robot), no number depends on it.
PROVENANCE = ("timing", "spec_dir")
#: Stored matrices vs the same matrices rebuilt from the stored spec, relative to the largest entry.
REBUILD_RTOL = 1e-9
#: Entries of a stored matrix are compared with an absolute tolerance of this times the matrix's
#: largest |entry| (beside `RTOL`): an entry that is zero up to round-off (K_q[5][7] ≈ 1e-14 beside
#: entries of 10⁴) carries the round-off of the largest entries, not of its own size.
MATRIX_ATOL_REL = 1e-12
#: |ζ - 1| below which a mode may be called underdamped or overdamped (both are right).
KIND_TOL = 1e-6
#: Recomputed documents kept, by spec: repeated checks of results of one spec solve it once.
RECOMPUTED_CACHE_SIZE = 8

_OSCILLATORY = ("underdamped", "overdamped")
_recomputed: OrderedDict[str, dict] = OrderedDict()


def recomputed_document(doc: dict, method: str, parse, solve_spec) -> dict:
    """The document a fresh solve of the stored ``spec`` (with ``spec_dir``) writes, in JSON form.

    Parameters
    ----------
    doc : dict
        A result document with a ``spec``.
    method : str
        Its method (part of the cache key).
    parse, solve_spec : callable
        The method's ``parse_spec(data, source)`` and ``solve(spec, base_dir)``.

    Returns
    -------
    dict
        ``solve(...).to_dict()`` after a JSON round trip.  Kept for the last
        `RECOMPUTED_CACHE_SIZE` specs (not for a ``urdf`` robot, whose file may change);
        the caller must not modify it.

    Raises
    ------
    SpecError
        The stored spec is not valid or cannot be solved (the message names the field).
    """
    base = doc.get("spec_dir")
    if base is not None and not isinstance(base, str):
        raise SpecError(f"result: spec_dir must be a folder (a string) or null, got {base!r}")
    spec = parse(doc["spec"], source="result spec")
    robot = getattr(spec, "robot", None)
    cacheable = robot is None or robot.name != "urdf"
    key = json.dumps([method, doc["spec"], base], sort_keys=True, default=str)
    if cacheable and key in _recomputed:
        _recomputed.move_to_end(key)
        return _recomputed[key]
    try:
        result = solve_spec(spec, None if base is None else Path(base))
    except SpecError as e:
        raise SpecError(f"result spec: {e}") from None
    rec = json.loads(json.dumps(result.to_dict()))
    if cacheable:
        _recomputed[key] = rec
        while len(_recomputed) > RECOMPUTED_CACHE_SIZE:
            _recomputed.popitem(last=False)
    return rec


def matrix_tolerances(doc: dict, paths) -> dict[str, tuple[float, float]]:
    """(`RTOL`, `MATRIX_ATOL_REL` · max |X|) for each array field ``paths`` (dotted) of ``doc``."""
    out = {}
    for path in paths:
        node = doc
        for key in path.split("."):
            node = node.get(key) if isinstance(node, dict) else None
        try:
            a = np.asarray(node, dtype=float)
        except (TypeError, ValueError):
            continue
        if a.size and np.all(np.isfinite(a)):
            out[path] = (RTOL, MATRIX_ATOL_REL * float(np.max(np.abs(a))))
    return out


def settle_kind(stored: Any, recomputed: Any, zeta=None) -> None:
    """Where the recomputed ζ is within `KIND_TOL` of 1, take its kind into ``stored`` (a copy).

    ``stored`` and ``recomputed`` are modes (dicts with ``kind`` and ``zeta``), or with ``zeta``
    given, lists of kinds beside the recomputed ζ.  A critically damped mode is underdamped or
    overdamped by round-off: either name is right, every number of it is still compared.
    """
    if zeta is not None:
        if isinstance(stored, list) and isinstance(recomputed, list) and len(stored) == len(recomputed):
            for k, (a, b, z) in enumerate(zip(stored, recomputed, zeta)):
                if a in _OSCILLATORY and b in _OSCILLATORY and _is_num(z) and abs(z - 1.0) <= KIND_TOL:
                    stored[k] = b
        return
    if isinstance(stored, dict) and isinstance(recomputed, dict):
        z = recomputed.get("zeta")
        if stored.get("kind") in _OSCILLATORY and recomputed.get("kind") in _OSCILLATORY and _is_num(z) \
                and abs(z - 1.0) <= KIND_TOL:
            stored["kind"] = recomputed["kind"]


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


#: The fields of a mode that describe its roots (compared as a cluster where modes are clustered);
#: a mode's other fields (its designed ``xi``, ``predicted_zeta``, ``predicted_omega_n``) belong to
#: its place in the list and are compared there.
MODE_FIELDS = ("kind", "zeta", "omega_n", "eigenvalues", "stable")


def mode_tolerances(path: str, mode: dict) -> dict[str, tuple[float, float]]:
    """Tolerances of one recomputed mode at ``path`` (normalised, e.g. ``modes[]``) outside clusters.

    Its eigenvalues are simple and at least `CLUSTER_GAP_RTOL` apart (relative) from any other
    root (`compare_modes`), so each has a condition number ≲ 1 / `CLUSTER_GAP_RTOL` and moves by
    far less than `RTOL`; the absolute part, `MATRIX_ATOL_REL` times the largest |λ|, is for a
    component that is zero up to rounding (the imaginary part of a real root).
    """
    lam = np.asarray((mode.get("eigenvalues") if isinstance(mode, dict) else None) or [[0.0, 0.0]], dtype=float)
    return {f"{path}.eigenvalues": (RTOL, MATRIX_ATOL_REL * float(np.max(np.abs(lam))))}


def _roots_of(mode: Any, eigenvalues: bool) -> np.ndarray | None:
    """A mode's two roots: its ``eigenvalues`` ([re, im] pairs) or, with ``eigenvalues`` False,
    the roots of its (ζ, ω_n); None where they are missing or malformed."""
    if not isinstance(mode, dict):
        return None
    if eigenvalues:
        try:
            lam = np.asarray(mode.get("eigenvalues"), dtype=float)
        except (TypeError, ValueError):
            return None
        if lam.shape != (2, 2) or not np.all(np.isfinite(lam)):
            return None
        return lam[:, 0] + 1j * lam[:, 1]
    z, w = mode.get("zeta"), mode.get("omega_n")
    if not _is_num(w) or (z is not None and not _is_num(z)):
        return None
    return mode_roots(z, w)


def _consistency(mode: dict, with_eigenvalues: bool) -> list[str]:
    """What is wrong inside one stored mode of a cluster: its kind against its ζ, its eigenvalues
    against its ζ and ω_n (their sum -2ζω_n and product ω_n², within `RTOL`), ``stable``."""
    from impedance_synth.design.modal.analysis import MARGINAL_RTOL

    z, w, kind = mode.get("zeta"), mode.get("omega_n"), mode.get("kind")
    wrong = []
    if kind not in _OSCILLATORY or (z is None and kind != "overdamped") or (
            _is_num(z) and abs(z - 1.0) > KIND_TOL and kind != ("underdamped" if abs(z) < 1.0 else "overdamped")):
        wrong.append("kind")
    if with_eigenvalues:
        lam = _roots_of(mode, True)
        if lam is None or not _is_num(w):
            return wrong + ["eigenvalues"]
        s, p = complex(lam[0] + lam[1]), complex(lam[0] * lam[1])
        size = float(np.max(np.abs(lam)))
        if z is not None and abs(s + 2.0 * z * w) > RTOL * 2.0 * size:
            wrong.append("eigenvalues")
        elif abs(abs(p) - w * w) > RTOL * size * size or abs(p.imag) > RTOL * size * size:
            wrong.append("eigenvalues")
        if "stable" in mode:
            unstable = float(np.max(lam.real)) > MARGINAL_RTOL * max(1.0, size)
            if mode["stable"] is not (not unstable):
                wrong.append("stable")
    return wrong


def first_order_matrix(doc: dict, *keys: str) -> np.ndarray | None:
    """The first-order matrix of a document's modes (the ``A`` of `compare_modes`), or None where its
    fields are missing or malformed.

    ``keys`` are dotted paths into ``doc``: three name M, K and C, whose
    A = [[0, I], [-M⁻¹K, -M⁻¹C]] is returned; one names a stored A (used if square and finite).
    """
    def get(path):
        node = doc
        for k in path.split("."):
            node = node.get(k) if isinstance(node, dict) else None
        return np.asarray(node, dtype=float)

    try:
        if len(keys) == 1:
            A = get(keys[0])
            return A if A.ndim == 2 and A.shape[0] == A.shape[1] and np.all(np.isfinite(A)) else None
        return state_matrix(*(get(k) for k in keys))
    except (TypeError, ValueError, InputError, DimensionError, np.linalg.LinAlgError):
        return None


def compare_modes(stored: Any, recomputed: list, path: str, *, A=None, A_stored=None) -> list[Mismatch]:
    """A stored list of modes against the recomputed one: mode by mode, and clusters as clusters.

    Modes whose roots or ω_n are within `CLUSTER_GAP_RTOL` of each other, and a mode whose two
    roots are (a double root, critically damped), form clusters (`impedance_synth.core.clusters`):
    rounding decides their order in the list and, for real roots, which of them pair into one
    mode, and each of their roots alone is only known to about the square root of A's error.
    A cluster is compared without any index pairing:

    * each stored mode on its own: its kind against its ζ, its eigenvalues against its ζ and
      ω_n, ``stable`` against its eigenvalues (`_consistency`), and its other fields (the
      designed ``xi``, ``predicted_*``) in its place;
    * the cluster: the stored roots (from the eigenvalues, and from ζ, ω_n) against the
      eigenvalues of the recomputed A, by the coefficients of the cluster's characteristic
      polynomial (its sum, product, …: eq. (1) of `impedance_synth.core.clusters`), and each
      stored root by its distance to the pseudospectrum, with ‖E‖ from A against ``A_stored``
      (`impedance_synth.core.clusters.Spectrum`).  Any valid split of the roots into modes
      passes; a single mode of a double root keeps its ζ and ω_n to `RTOL`.

    Other modes are compared one to one (`mode_tolerances`); zero modes always are.

    Parameters
    ----------
    stored, recomputed : list of dict
        The modes (``kind``, ``zeta``, ``omega_n``, maybe ``eigenvalues``, ``stable``, others).
    path : str
        The list's path in the document, e.g. ``"comparison.modes"``.
    A, A_stored : array_like, shape (N, N), optional
        The first-order matrix whose eigenvalues the recomputed modes are, and the one rebuilt
        from the stored document (None: its error is taken as `RTOL`).  Without ``A`` every mode
        is compared one to one.
    """
    if not isinstance(stored, list) or len(stored) != len(recomputed):
        return compare_documents(stored, recomputed, path=path)
    norm = re.sub(r"\[\d+\]", "[]", path) + "[]"
    has_eig = [isinstance(b, dict) and "eigenvalues" in b for b in recomputed]
    live = [i for i, b in enumerate(recomputed) if isinstance(b, dict) and b.get("kind") != "zero"]
    groups = []
    if A is not None and live:
        roots = [_roots_of(recomputed[i], has_eig[i]) for i in live]
        omega = [float(recomputed[i].get("omega_n") or 0.0) for i in live]
        groups = [[live[k] for k in g] for g in clusters(roots, omega)]
    in_cluster = {i for g in groups for i in g}
    out = []
    for i, (a, b) in enumerate(zip(stored, recomputed)):
        a = copy.deepcopy(a)
        settle_kind(a, b)
        tol = mode_tolerances(norm, b)
        skip = set()
        if i in in_cluster:
            single = next(len(g) == 1 for g in groups if i in g)
            skip = {f"{norm}.{k}" for k in MODE_FIELDS if not (single and k in ("zeta", "omega_n", "kind"))}
        out += compare_documents(a, b, path=f"{path}[{i + 1}]", tolerances=tol, skip=skip)
    if groups:
        spectrum = Spectrum.of(A, A_stored)
        for g in groups:
            out += _compare_cluster(stored, recomputed, g, path, norm, spectrum, has_eig[g[0]])
    return sorted(out, key=lambda m: _mode_index(m.path, path))


def _mode_index(p: str, path: str) -> int:
    m = re.match(re.escape(path) + r"\[(\d+)", p)
    return int(m.group(1)) if m else 0


def _compare_cluster(stored: list, recomputed: list, group: list[int], path: str, norm: str,
                     spectrum: Spectrum, with_eigenvalues: bool) -> list[Mismatch]:
    """The cluster ``group`` (indices into both lists) of `compare_modes`."""
    out = []
    sets = {"zeta": [], "eigenvalues": []}
    for i in group:
        a = stored[i]
        if not isinstance(a, dict):
            return []  # compare_documents has named it
        for key in _consistency(a, with_eigenvalues):
            out.append(Mismatch(f"{path}[{i + 1}].{key}", a.get(key), recomputed[i].get(key)))
        sets["zeta"].append(_roots_of(a, False))
        if with_eigenvalues:
            sets["eigenvalues"].append(_roots_of(a, True))
    rec = np.concatenate([_roots_of(recomputed[i], with_eigenvalues) for i in group])
    stored_sets = []
    for key, parts in sets.items():
        if parts and any(p is None for p in parts):
            bad = [i for i, p in zip(group, parts) if p is None]
            out += [Mismatch(f"{path}[{i + 1}].{key}",
                             stored[i].get(key), recomputed[i].get(key)) for i in bad]
        elif parts:
            stored_sets.append(np.concatenate(parts))
    if out or not stored_sets:
        return out
    check = check_cluster(spectrum, rec, stored_sets)
    if check.holds:
        return []
    # name the fields: each stored mode against the recomputed one nearest to it
    keys = [(float(stored[i].get("omega_n") or 0.0), float(stored[i].get("zeta") or 0.0)) for i in group]
    ref = [(float(recomputed[i].get("omega_n") or 0.0), float(recomputed[i].get("zeta") or 0.0)) for i in group]
    cost = np.array([[abs(math.log(max(a[0], 1e-300) / max(b[0], 1e-300))) + abs(a[1] - b[1]) for b in ref]
                     for a in keys])
    r, c = linear_sum_assignment(cost)
    named = []
    for k, j in zip(r, c):
        i, i_rec = group[k], group[j]
        named += compare_documents({f: stored[i].get(f) for f in MODE_FIELDS if f in stored[i]},
                                   {f: recomputed[i_rec].get(f) for f in MODE_FIELDS if f in stored[i]},
                                   path=f"{path}[{i + 1}]", tolerances=mode_tolerances(norm, recomputed[i_rec]))
    if named:
        return named
    label = ",".join(str(i + 1) for i in group)
    return [Mismatch(f"{path}[{label}]", [[round(z.real, 12), round(z.imag, 12)] for z in stored_sets[0]],
                     [[round(z.real, 12), round(z.imag, 12)] for z in rec])]


def in_document_order(mismatches: list[Mismatch], doc: dict) -> list[Mismatch]:
    """``mismatches`` sorted by the position of their top-level field in ``doc`` (stable within one)."""
    order = {k: i for i, k in enumerate(doc)}
    return sorted(mismatches, key=lambda m: order.get(re.split(r"[.\[]", m.path, maxsplit=1)[0], len(order)))


def disagreement_error(mismatches: list[Mismatch], report: Report) -> SpecError:
    """The `SpecError` for a document that differs from its recomputation (fields named)."""
    failing = [c.name for c in report.failed]
    return SpecError("result disagrees with its spec: " + mismatch_text(mismatches)
                     + (f" (independent checks that fail as well: {', '.join(failing)})" if failing else ""))


def design_checks_claim(recomputed: dict) -> Claim:
    """The design's own checks, rerun by the recomputation: a claim of the report.

    Its values are the number of checks (a count), their names and those of the failing ones
    (labels): all compared exactly.
    """
    ver = recomputed.get("verification") or {}
    claims = ver.get("claims") or []
    failing = [c["name"] for c in claims if c.get("required", True) and not c.get("holds")]
    values = {"n": len(claims), "names": ", ".join(c["name"] for c in claims)}
    if failing:
        values["failing"] = ", ".join(failing)
    return Claim("the design's own checks, rerun from the spec", bool(ver.get("passed")) and not failing,
                 "{n} checks of the solve recomputed ({names}): "
                 + ("failing: {failing}" if failing else "every required one holds")
                 + "; every stored field agrees with the recomputed document", values=values)


def verify_document(doc: dict, method: str, *, parse, solve_spec, independent_checks: Callable[[dict], Report],
                    mismatches: Callable[[dict, dict], list[Mismatch]], specless: Callable[[dict], dict]) -> Report:
    """The two opinions of a method's ``verify``: the independent checks, and the recomputation.

    With a stored ``spec`` the document is recomputed (`recomputed_document`) and must agree
    with it (``mismatches(doc, recomputed)`` empty, else `disagreement_error`); the rerun
    design checks are then one claim of the report (`design_checks_claim`).  Without a spec,
    the document may hold only the fields ``specless(doc)`` (`reject_unchecked`) and is
    checked by the independent claims alone.

    Parameters
    ----------
    doc : dict
        The stored result document.
    method : str
        Its method (``doc["method"]`` must be it).
    parse, solve_spec : callable
        The method's ``parse_spec`` and ``solve`` (see `recomputed_document`).
    independent_checks : callable
        ``doc -> Report``, the claims that do not use the design code.
    mismatches : callable
        ``(doc, recomputed) -> list of Mismatch``, with the method's tolerances.
    specless : callable
        ``doc -> dict``, the fields a document without a spec may hold (see `only_checked_fields`).
    """
    stored_method(doc, method)
    if doc.get("spec") is None:
        reject_unchecked(doc, specless(doc))
        return independent_checks(doc)
    report = independent_checks(doc)
    rec = recomputed_document(doc, method, parse, solve_spec)
    found = mismatches(doc, rec)
    if found:
        raise disagreement_error(found, report)
    report.claims.append(design_checks_claim(rec))
    return report


def only_checked_fields(doc: dict, allowed: dict, where: str = "") -> list[str]:
    """Fields of ``doc`` outside ``allowed`` (a tree of names; None: a leaf, a dict: its fields,
    applied to each entry of a list), as paths."""
    extra = []
    for key, value in doc.items():
        path = f"{where}.{key}" if where else key
        if key not in allowed:
            extra.append(path)
            continue
        sub = allowed[key]
        if sub is None:
            continue
        items = value if isinstance(value, list) else [value]
        for i, item in enumerate(items):
            if isinstance(item, dict):
                extra += only_checked_fields(item, sub, f"{path}[{i + 1}]" if isinstance(value, list) else path)
    return extra


def reject_unchecked(doc: dict, allowed: dict) -> None:
    """`SpecError` if a document without ``spec`` holds a field that no independent claim checks."""
    extra = only_checked_fields({k: v for k, v in doc.items() if not (k in ("spec", "spec_dir") and v is None)},
                                allowed)
    if extra:
        shown = ", ".join(extra[:6]) + (f" and {len(extra) - 6} more" if len(extra) > 6 else "")
        raise SpecError(f"result: no spec, and {shown} cannot be checked without one: verify needs the spec the "
                        f"result was made from (a hand-written result may hold only {', '.join(allowed)})")
