"""Parameter sweeps: many designs from one spec, each verified, run on Dask.

A spec with a ``sweep:`` section is a family of specs.  The section names
parameters by their path in the spec and a range for each::

    sweep:
      name: two_link_gamma          # optional; default: the spec's name
      mode: grid                    # grid (every combination, default) | zip (side by side)
      parameters:
        gamma: {logspace: {start: 0.05, stop: 20, num: 25}}
        disturbance.W1[2]: {values: [5, 10, 20]}
        synthesis.gain_limits.k_max: {linspace: {start: 100, stop: 1000, num: 4}}

**Paths.**  Keys separated by dots walk down mappings (``synthesis.gain_limits.k_max``;
a missing mapping on the way is created).  ``[i]`` picks entry i of a list,
numbered from 1 as the project numbers poses and joints (``disturbance.W1[2]`` is
the second diagonal weight, ``poses[1][2]`` the second joint of the first pose); the
entry must exist.

**Ranges.**  ``values: [...]`` (any YAML values, also lists, or a bare list),
``linspace: {start, stop, num}`` (evenly spaced, both ends included) or
``logspace: {start, stop, num}`` (geometrically spaced between the values start and
stop, both > 0 — the values themselves, not their exponents).  start and stop may
be expressions such as ``pi/2``.

**Modes.**  ``grid``: every combination, the first parameter varying slowest.
``zip``: the i-th values of every parameter together (all ranges equally long).

Every point is the base spec with the ``sweep`` section removed and the point's
values set, solved by the spec's method (``method_module(method)``) and verified
independently by it (``result.passed``).  The driver writes, in ``DIR``:

* ``<name>.points.jsonl`` — one JSON line per finished point, appended as it
  finishes and keyed by a stable hash of the point's spec (`stable_key`): a run
  that is stopped and started again skips the points already there.  A point that
  fails (``infeasible``, ``singular_pose``, ``solver_error``, ``spec_error``,
  ``error``) is recorded with its reason and the others go on;
* ``<name>.points/<key>.json`` — the full result document of each solved point
  (what ``impedance-synth verify`` and ``certify`` read);
* at the end, once every point has a record: ``<name>.sweep.csv`` (one row per
  point: parameters, status, γ bound, true worst H∞ norm, gains per coordinate) and
  ``<name>.<parameter>.png``, the trade-off curves against each numeric parameter.

Every file is written atomically or as complete lines.

On a cluster reached by ``--scheduler``, the workers need ``impedance_synth``
installed and must see the spec's folder at the same path (relative paths in a spec,
such as a URDF, are resolved there).
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import math
import os
import re
import tempfile
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import Field, ValidationError, field_validator, model_validator

from impedance_synth.core.errors import InfeasibleError, InputError, SingularPoseError, SolverFailedError, SpecError
from impedance_synth.core.expr import ExpressionError, evaluate
from impedance_synth.core.jsonio import atomic_write, write_json
from impedance_synth.methods.schema import StrictModel
from impedance_synth.plotting.sweep import plot_sweep
from impedance_synth.workflows.parallel import LazyClient, RecordLog, run_tasks, stable_key

__all__ = [
    "SweepSpec", "SweepPoint", "SweepResult", "load_sweep", "split_sweep", "sweep_points",
    "parse_path", "get_path", "set_path", "run_sweep", "solve_point", "solve_spec", "write_table",
    "POINT_STATUSES",
]

#: Status of a finished point; all but "solved" are failures with a ``reason``.
POINT_STATUSES = ("solved", "infeasible", "singular_pose", "solver_error", "spec_error", "error")

_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")
_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\s*-?\d+\s*\])*)")
_INDEX = re.compile(r"\[\s*(-?\d+)\s*\]")


# --------------------------------------------------------------------------------------------
# Paths into a spec
# --------------------------------------------------------------------------------------------


def parse_path(path: str) -> list[str | int]:
    """Split ``a.b[2].c`` into ``["a", "b", 1, "c"]`` (list indices 0-based in the result).

    Raises
    ------
    ValueError
        Bad syntax, or an index below 1 (indices are numbered from 1).
    """
    if not isinstance(path, str) or not path.strip():
        raise InputError(f"a parameter path must be a non-empty string, got {path!r}")
    out: list[str | int] = []
    for part in path.strip().split("."):
        m = _TOKEN.fullmatch(part.strip())
        if not m:
            raise InputError(
                f"{path!r}: {part!r} is not a field name optionally followed by [i] (e.g. disturbance.W1[2])"
            )
        out.append(m.group(1))
        for idx in _INDEX.findall(m.group(2)):
            i = int(idx)
            if i < 1:
                raise InputError(f"{path!r}: list entries are numbered from 1, got [{i}]")
            out.append(i - 1)
    return out


def _where(tokens: list[str | int], upto: int) -> str:
    s = ""
    for t in tokens[:upto]:
        s += f"[{t + 1}]" if isinstance(t, int) else (f".{t}" if s else t)
    return s or "(spec)"


def get_path(doc: Any, path: str) -> Any:
    """The value at ``path`` in ``doc`` (`SpecError` naming the path if it is not there)."""
    tokens = parse_path(path)
    cur = doc
    for j, t in enumerate(tokens):
        if isinstance(t, int):
            if not isinstance(cur, list) or t >= len(cur):
                raise SpecError(f"{path}: {_where(tokens, j)} has no entry [{t + 1}]")
        elif not isinstance(cur, dict) or t not in cur:
            raise SpecError(f"{path}: {_where(tokens, j)} has no field {t!r}")
        cur = cur[t]
    return cur


def set_path(doc: dict, path: str, value: Any) -> None:
    """Set ``path`` in ``doc`` to ``value`` in place (mappings on the way are created).

    Raises
    ------
    SpecError
        An index beyond a list, an index into something that is not a list, or a field
        of something that is not a mapping; the message names the path.
    """
    try:
        tokens = parse_path(path)
    except ValueError as e:
        raise SpecError(str(e)) from None
    cur: Any = doc
    for j, t in enumerate(tokens):
        last = j == len(tokens) - 1
        here = _where(tokens, j)
        if isinstance(t, int):
            if not isinstance(cur, list):
                kind = "missing" if cur is None else f"a {type(cur).__name__}, not a list"
                raise SpecError(f"{path}: {here} is {kind}; [{t + 1}] does not apply")
            if t >= len(cur):
                raise SpecError(f"{path}: {here} has {len(cur)} entries; there is no [{t + 1}]")
        else:
            if not isinstance(cur, dict):
                raise SpecError(f"{path}: {here} is a {type(cur).__name__}, not a mapping with field {t!r}")
            if not last and cur.get(t) is None:
                if isinstance(tokens[j + 1], int):
                    raise SpecError(f"{path}: {_where(tokens, j + 1)} is missing; [{tokens[j + 1] + 1}] does not apply")
                cur[t] = {}
        if last:
            cur[t] = value
        else:
            cur = cur[t]


# --------------------------------------------------------------------------------------------
# The sweep section
# --------------------------------------------------------------------------------------------


def _number(v):
    try:
        return evaluate(v)
    except ExpressionError as e:
        raise InputError(str(e)) from None


class _Linspace(StrictModel):
    start: float
    stop: float
    num: int = Field(ge=1, le=1_000_000)

    @field_validator("start", "stop", mode="before")
    @classmethod
    def _expression(cls, v):
        return _number(v)


class _Logspace(StrictModel):
    start: float = Field(gt=0)
    stop: float = Field(gt=0)
    num: int = Field(ge=1, le=1_000_000)

    @field_validator("start", "stop", mode="before")
    @classmethod
    def _expression(cls, v):
        return _number(v)


class SweepRange(StrictModel):
    """Values of one swept parameter: exactly one of ``values``, ``linspace``, ``logspace``.

    A superset of `impedance_synth.methods.common.RangeSpec` (which is ``start, stop, num``
    only, evenly spaced, num ≥ 2): here also listed values, geometric spacing and num = 1.
    """

    values: list[Any] | None = Field(default=None, min_length=1)
    linspace: _Linspace | None = None
    logspace: _Logspace | None = None

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, v):
        if isinstance(v, list):
            return {"values": v}
        if not isinstance(v, dict):
            raise InputError("expected {values: [...]}, {linspace: {start, stop, num}}, "
                             "{logspace: {start, stop, num}} or a list of values")
        return v

    @model_validator(mode="after")
    def _one(self) -> "SweepRange":
        given = [f for f in ("values", "linspace", "logspace") if getattr(self, f) is not None]
        if len(given) != 1:
            raise InputError("give exactly one of values, linspace, logspace"
                             + (f" (got {', '.join(given)})" if given else ""))
        return self

    @property
    def kind(self) -> str:
        return "values" if self.values is not None else "linspace" if self.linspace is not None else "logspace"

    def points(self) -> list[Any]:
        """The values, in order (floats for linspace and logspace)."""
        if self.values is not None:
            return list(self.values)
        if self.linspace is not None:
            r = self.linspace
            return [float(x) for x in np.linspace(r.start, r.stop, r.num)]
        r = self.logspace
        return [float(x) for x in np.geomspace(r.start, r.stop, r.num)]


class SweepSpec(StrictModel):
    """The ``sweep:`` section of a spec (see the module notes)."""

    name: str | None = Field(default=None, pattern=_NAME.pattern)
    mode: Literal["grid", "zip"] = "grid"
    parameters: dict[str, SweepRange] = Field(min_length=1)

    @field_validator("parameters", mode="before")
    @classmethod
    def _paths(cls, v):
        if not isinstance(v, dict):
            raise InputError("expected a mapping of parameter paths to ranges, e.g. {gamma: {values: [1, 10]}}")
        for path in v:
            parse_path(path)
        return v

    @model_validator(mode="after")
    def _zip_lengths(self) -> "SweepSpec":
        if self.mode == "zip":
            sizes = {p: len(r.points()) for p, r in self.parameters.items()}
            if len(set(sizes.values())) > 1:
                raise InputError("mode zip needs ranges of equal length; got "
                                 + ", ".join(f"{p}: {n}" for p, n in sizes.items()))
        return self

    @property
    def size(self) -> int:
        lens = [len(r.points()) for r in self.parameters.values()]
        return lens[0] if self.mode == "zip" else math.prod(lens)


class _SweepDoc(StrictModel):
    sweep: SweepSpec


@dataclass
class SweepPoint:
    """One point of a sweep: its number (from 1), its parameter values, its spec and key."""

    index: int
    params: dict[str, Any]
    spec: dict
    key: str


def split_sweep(doc: dict, source: str = "spec") -> tuple[dict, SweepSpec]:
    """Separate a spec with a ``sweep:`` section into the base spec and the `SweepSpec`.

    The base spec is a copy without ``sweep``: what the method's own schema accepts.
    """
    from impedance_synth.methods.schema import spec_error_from_validation

    if not isinstance(doc, dict):
        raise SpecError(f"invalid {source}: expected a mapping of fields, got {type(doc).__name__}")
    if "sweep" not in doc:
        raise SpecError(f"invalid {source}:\n  sweep: missing field (a sweep spec needs a sweep: section)")
    base = copy.deepcopy({k: v for k, v in doc.items() if k != "sweep"})
    try:
        sweep = _SweepDoc.model_validate({"sweep": doc["sweep"]}).sweep
    except ValidationError as e:
        raise spec_error_from_validation(e, source) from None
    return base, sweep


def load_sweep(path: str | Path) -> tuple[dict, SweepSpec, Path]:
    """Read a YAML spec with a ``sweep:`` section: (base spec, sweep, folder of the file)."""
    from impedance_synth.methods.schema import read_yaml

    doc, folder = read_yaml(path)
    base, sweep = split_sweep(doc, source=Path(path).name)
    return base, sweep, folder


def _method_of(base: dict) -> str:
    method = base.get("method", "hinf")
    if not isinstance(method, str):
        raise SpecError(f"method must be a string, got {method!r}")
    return method


def sweep_points(base: dict, sweep: SweepSpec, *, validate: Callable[[dict], Any] | None = None) -> list[SweepPoint]:
    """Every point of ``sweep`` applied to ``base``, validated, with its stable key.

    Parameters
    ----------
    base : dict
        The spec without its ``sweep`` section.
    sweep : SweepSpec
    validate : callable, optional
        Called with each point's spec (e.g. the method's ``parse_spec``); its
        `SpecError` is re-raised naming the point.

    Raises
    ------
    SpecError
        A path that does not fit the spec, a value the method's schema rejects, or two
        points with the same spec.
    """
    paths = list(sweep.parameters)
    ranges = [sweep.parameters[p].points() for p in paths]
    combos = zip(*ranges) if sweep.mode == "zip" else itertools.product(*ranges)
    points: list[SweepPoint] = []
    seen: dict[str, int] = {}
    for i, combo in enumerate(combos, start=1):
        spec = copy.deepcopy(base)
        params = dict(zip(paths, combo))
        where = f"sweep point {i} (" + ", ".join(f"{p} = {v!r}" for p, v in params.items()) + ")"
        for p, v in params.items():
            try:
                set_path(spec, p, copy.deepcopy(v))
            except SpecError as e:
                raise SpecError(f"sweep.parameters: {e}") from None
        if validate is not None:
            try:
                validate(spec)
            except SpecError as e:
                raise SpecError(f"{where}: {e}") from None
        key = stable_key(spec)
        if key in seen:
            raise SpecError(f"sweep.parameters: {where} gives the same spec as sweep point {seen[key]}; "
                            "remove the repeated value")
        seen[key] = i
        points.append(SweepPoint(index=i, params=params, spec=spec, key=key))
    return points


# --------------------------------------------------------------------------------------------
# One point (runs on a worker)
# --------------------------------------------------------------------------------------------


def solve_spec(module, spec: dict, base_dir: str | None):
    """Solve a spec dict through a method module (used by the sweep and by certify's re-synthesis).

    ``module.solve(spec, base_dir)`` when the module has it (the H∞ method does);
    otherwise the spec is written to a scratch YAML file with a unique name beside the
    original spec (so that relative paths in it still resolve), given to
    ``module.solve_file`` and removed (an input, not a result: no atomic write needed).

    Parameters
    ----------
    module : module
        A method module (`impedance_synth.methods.registry.method_module`).
    spec : dict
        The spec, as the method's schema reads it.
    base_dir : str or None
        Folder that relative paths of the spec are relative to.

    Returns
    -------
    impedance_synth.methods.base.Result
    """
    base = Path(base_dir) if base_dir else None
    if callable(getattr(module, "solve", None)):
        return module.solve(spec, base)
    folder = base if base is not None and os.access(base, os.W_OK) else None
    fd, tmp = tempfile.mkstemp(prefix=".sweep-point-", suffix=".yaml", dir=folder)
    try:
        with os.fdopen(fd, "w") as f:
            yaml.safe_dump(spec, f, sort_keys=False)
        return module.solve_file(tmp)
    finally:
        Path(tmp).unlink(missing_ok=True)


def _failed_claims(doc: dict) -> str:
    ver = doc.get("verification") or {}
    bad = [c.get("name", "?") for c in ver.get("claims", []) if c.get("required", True) and not c.get("holds")]
    return "verification failed: " + ("; ".join(bad) if bad else "no claims reported")


def solve_point(method: str, spec: dict, base_dir: str | None = None) -> dict:
    """Design and verify one point; never raises for a failure of the design itself.

    Returns
    -------
    dict
        ``status`` (one of `POINT_STATUSES`), ``reason`` (empty when solved and
        verified), ``passed`` (the method's independent verification; None when not
        solved), ``doc`` (the result document, or None), ``warnings`` and ``time_s``.
    """
    from impedance_synth.methods.registry import method_module

    t0 = time.perf_counter()
    out: dict[str, Any] = {"status": "error", "reason": "", "passed": None, "doc": None, "warnings": []}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            module = method_module(method)
            result = solve_spec(module, spec, base_dir)
            doc = result.to_dict()
            passed = bool(result.passed)
            out.update(status="solved", passed=passed, doc=doc, reason="" if passed else _failed_claims(doc))
        except InfeasibleError as e:
            out.update(status="infeasible", reason=str(e))
        except SingularPoseError as e:
            out.update(status="singular_pose", reason=str(e))
        except SolverFailedError as e:
            out.update(status="solver_error", reason=str(e))
        except SpecError as e:
            out.update(status="spec_error", reason=str(e))
        except Exception as e:  # any other failure of this point is recorded, not raised
            out.update(status="error", reason=f"{type(e).__name__}: {e}")
    out["warnings"] = sorted({f"{w.category.__name__}: {w.message}" for w in caught})
    out["time_s"] = time.perf_counter() - t0
    return out


# --------------------------------------------------------------------------------------------
# The driver
# --------------------------------------------------------------------------------------------


@dataclass
class SweepResult:
    """What a sweep run produced.

    Attributes
    ----------
    name : str
    points : list of SweepPoint
    records : list of dict or None
        The finished record of each point, in point order (None: not finished).
    computed : int
        Points computed by this run (the others came from an earlier run).
    skipped : int
        Points found finished and not computed again.
    lost : list
        Tasks lost by the cluster (`impedance_synth.workflows.parallel.TaskFailure`); a rerun retries them.
    table, plots : Path or None, list of Path
        Written once every point has a record.
    """

    name: str
    out_dir: Path
    points: list[SweepPoint]
    records: list[dict | None]
    computed: int
    skipped: int
    lost: list = field(default_factory=list)
    table: Path | None = None
    plots: list[Path] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        return all(r is not None for r in self.records)

    @property
    def failed(self) -> list[dict]:
        """Records of points that were not solved."""
        return [r for r in self.records if r is not None and r["status"] != "solved"]

    def rows(self) -> list[dict]:
        """The table: one flat dict per finished point (what the CSV holds)."""
        return [_row(r, list(p.params)) for p, r in zip(self.points, self.records) if r is not None]


def _summary(doc: dict | None) -> dict:
    """Flat numbers of a result document: its scalar fields and the gains per coordinate."""
    if not doc:
        return {}
    out: dict[str, Any] = {}
    for k, v in doc.items():
        if k in ("name", "method", "spec_dir", "description"):
            continue
        if v is None or isinstance(v, (bool, int, float, str)):
            out[f"result.{k}"] = v
    labels = doc.get("labels") or []
    gains = doc.get("gains") or {}
    for g in ("k", "b"):
        vec = gains.get(g)
        if isinstance(vec, list):
            for i, x in enumerate(vec):
                lab = labels[i] if i < len(labels) else str(i + 1)
                out[f"{g}[{lab}]"] = x
    timing = doc.get("timing") or {}
    for t in ("total_s", "solver_s"):
        if isinstance(timing.get(t), (int, float)):
            out[f"result.timing.{t}"] = timing[t]
    return out


def _row(record: dict, paths: list[str]) -> dict:
    row = {"index": record["index"], "key": record["key"]}
    for p in paths:
        v = record["params"].get(p)
        row[p] = v if isinstance(v, (int, float, str, bool)) or v is None else yaml.safe_dump(
            v, default_flow_style=True).strip()
    row.update(status=record["status"], passed=record.get("passed"), reason=record.get("reason", ""))
    row.update(record.get("summary") or {})
    row["time_s"] = record.get("time_s")
    return row


def write_table(path: str | Path, rows: list[dict]) -> Path:
    """Write rows (dicts) as CSV, atomically; columns in order of first appearance."""
    cols: list[str] = []
    for r in rows:
        for c in r:
            if c not in cols:
                cols.append(c)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: ("" if r.get(c) is None else r.get(c)) for c in cols})
    return atomic_write(Path(path), buf.getvalue())


def run_sweep(
    spec: str | Path | dict,
    out_dir: str | Path = "results",
    *,
    base_dir: str | Path | None = None,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    processes: bool = True,
    progress: bool = True,
    plots: bool = True,
    on_point: Callable[[dict], None] | None = None,
) -> SweepResult:
    """Run every point of a sweep on Dask, persisting each as it finishes.

    Parameters
    ----------
    spec : path or dict
        A YAML file with a ``sweep:`` section, or the same as a dict.
    out_dir : path
        Folder of the record, the per-point results, the table and the plots.
    base_dir : path, optional
        Folder that relative paths of a dict spec are relative to (a file's own folder
        otherwise).
    client : distributed.Client, optional
        Use this client; otherwise one is opened by `impedance_synth.workflows.parallel.dask_client`
        with ``scheduler``, ``workers`` and ``processes``, and closed at the end.
    progress : bool
        Show a progress bar.
    plots : bool
        Draw the trade-off curves at the end.
    on_point : callable, optional
        Called with each new record right after it is persisted (in this process).  An
        exception raised there stops the run like a kill: finished points stay recorded.

    Returns
    -------
    SweepResult

    Raises
    ------
    SpecError
        The spec, its sweep section or one of its points is invalid (nothing is written).
    """
    from impedance_synth.methods.registry import method_module

    if isinstance(spec, dict):
        base, sweep = split_sweep(spec)
        base_dir = Path(base_dir).resolve() if base_dir is not None else None
    else:
        base, sweep, file_dir = load_sweep(spec)
        base_dir = Path(base_dir).resolve() if base_dir is not None else file_dir
    method = _method_of(base)
    module = method_module(method)
    name = sweep.name or str(base.get("name") or "sweep")
    if not _NAME.match(name):
        raise SpecError(f"name: {name!r} cannot name files; use letters, digits, '_', '.', '-'")
    points = sweep_points(base, sweep, validate=getattr(module, "parse_spec", None))
    lazy = LazyClient(client, scheduler, workers, processes=processes)  # checks the arguments

    out_dir = Path(out_dir)
    docs_dir = out_dir / f"{name}.points"
    base_dir_s = None if base_dir is None else str(base_dir)
    by_key = {p.key: p for p in points}
    computed = 0

    with RecordLog(out_dir / f"{name}.points.jsonl") as log:
        done = {k: r for k, r in log.records.items() if k in by_key}
        todo = [p for p in points if p.key not in done]

        def store(key: str, out: dict) -> None:
            nonlocal computed
            p = by_key[key]
            rec = {
                "key": key, "index": p.index, "params": p.params, "status": out["status"],
                "passed": out["passed"], "reason": out["reason"], "summary": _summary(out["doc"]),
                "warnings": out["warnings"], "time_s": out["time_s"], "result_file": None,
                "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            }
            if out["doc"] is not None:
                path = write_json(docs_dir / f"{key}.json", out["doc"])
                rec["result_file"] = str(path.relative_to(out_dir))
            log.append(rec)
            computed += 1
            if on_point is not None:
                on_point(rec)

        lost = []
        if todo:
            jobs = [(p.key, (method, p.spec, base_dir_s)) for p in todo]
            with lazy as c:
                lost = run_tasks(c.get(), solve_point, jobs, store, progress=progress and f"sweep {name}",
                                 description="sweep").lost
        records = [log.records.get(p.key) for p in points]

    result = SweepResult(name=name, out_dir=out_dir, points=points, records=records, computed=computed,
                         skipped=len(done), lost=lost)
    if result.complete:
        result.table = write_table(out_dir / f"{name}.sweep.csv", result.rows())
        if plots:
            result.plots = plot_sweep(result, sweep, out_dir)
    return result
