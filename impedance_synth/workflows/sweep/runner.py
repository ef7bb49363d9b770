"""Running a sweep: every point on Dask, each recorded as it finishes, then the table and the plots."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from impedance_synth.core.jsonio import write_json
from impedance_synth.plotting.sweep import plot_sweep
from impedance_synth.workflows.parallel import LazyClient, RecordLog, run_recorded
from impedance_synth.workflows.sweep.points import SweepPoint, sweep_points
from impedance_synth.workflows.sweep.schema import check_name, load_sweep, method_of, split_sweep
from impedance_synth.workflows.sweep.solve import solve_point
from impedance_synth.workflows.sweep.table import point_row, summarize, write_table

__all__ = ["SweepResult", "run_sweep"]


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
        return [point_row(r, list(p.params)) for p, r in zip(self.points, self.records) if r is not None]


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
    method = method_of(base)
    module = method_module(method)
    name = check_name(sweep.name or str(base.get("name") or "sweep"))
    points = sweep_points(base, sweep, validate=getattr(module, "parse_spec", None))
    lazy = LazyClient(client, scheduler, workers, processes=processes)  # checks the arguments

    out_dir = Path(out_dir)
    docs_dir = out_dir / f"{name}.points"
    base_dir_s = None if base_dir is None else str(base_dir)
    by_key = {p.key: p for p in points}

    def record(key: str, out: dict) -> dict:
        p = by_key[key]
        rec = {
            "index": p.index, "params": p.params, "status": out["status"], "passed": out["passed"],
            "reason": out["reason"], "summary": summarize(out["doc"]), "warnings": out["warnings"],
            "time_s": out["time_s"], "result_file": None, "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        if out["doc"] is not None:
            path = write_json(docs_dir / f"{key}.json", out["doc"])
            rec["result_file"] = str(path.relative_to(out_dir))
        return rec

    with RecordLog(out_dir / f"{name}.points.jsonl") as log, lazy:
        skipped = sum(p.key in log.records for p in points)
        jobs = [(p.key, (method, p.spec, base_dir_s)) for p in points]
        run = run_recorded(lazy, log, solve_point, jobs, record, on_record=on_point,
                           progress=progress and f"sweep {name}", description="sweep")
        records = [log.records.get(p.key) for p in points]

    result = SweepResult(name=name, out_dir=out_dir, points=points, records=records, computed=run.done,
                         skipped=skipped, lost=run.lost)
    if result.complete:
        result.table = write_table(out_dir / f"{name}.sweep.csv", result.rows())
        if plots:
            result.plots = plot_sweep(result, sweep, out_dir)
    return result
