"""Execution on Dask: a local cluster on this machine's cores, or an existing scheduler.

Sweeps and workspace certifications hand their tasks to one function,
`run_tasks`, through a ``distributed.Client``.  `dask_client` opens that client
either on a `LocalCluster` started for the run (default: one single-threaded
worker process per core) or on a running scheduler given by its address
(``tcp://host:8786``): the code after it is the same for both.  On a remote
cluster the workers must have ``impedance_synth`` installed (tasks are
module-level functions, sent by reference).

Results come back to the calling process as they complete and are handed to a
callback there, so a single process writes the results to disk: nothing is lost
when a run is stopped, and nothing is written twice.
"""

from __future__ import annotations

import contextlib
import logging
import os
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from impedance_synth.core.errors import InputError, SpecError
from impedance_synth.core.jsonio import load_json, plain

__all__ = [
    "dask_client", "dask_client_check", "LazyClient", "run_tasks", "TaskFailure", "RunSummary",
    "default_workers", "iter_chunks",
    "RecordLog", "RunLockedError", "run_recorded", "stable_key",
]


def default_workers() -> int:
    """Number of worker processes of a local cluster: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def dask_client(
    scheduler: str | None = None,
    workers: int | None = None,
    *,
    processes: bool = True,
    threads_per_worker: int = 1,
    quiet: bool = True,
) -> Iterator[Any]:
    """A ``distributed.Client`` on a local cluster or on an existing scheduler.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:port``).  The client connects
        to it and, on exit, disconnects without stopping the cluster.  When None, a
        `LocalCluster` is started for the duration of the block and shut down after.
    workers : int, optional
        Worker processes of the local cluster (default: `default_workers`).  Not
        allowed with ``scheduler``: the cluster's size is set where it runs.
    processes : bool
        Local workers in separate processes (default; numerical work is limited by
        the GIL in threads) or as threads of this process.
    threads_per_worker : int
        Threads of each local worker.  One: the BLAS of each worker process is then
        single-threaded too (Dask's nanny sets ``OMP_NUM_THREADS=1``), so two workers
        on two cores do not oversubscribe them.
    quiet : bool
        Keep Dask's informational logging out of the terminal.

    Yields
    ------
    distributed.Client
    """
    from distributed import Client, LocalCluster

    dask_client_check(scheduler, workers)
    silenced = []
    if quiet:
        for name in ("distributed", "distributed.scheduler", "distributed.nanny", "distributed.worker",
                     "distributed.core", "distributed.http.proxy"):
            log = logging.getLogger(name)
            silenced.append((log, log.level))
            log.setLevel(logging.ERROR)
    cluster = None
    try:
        if scheduler is not None:
            try:
                client = Client(scheduler, timeout="10s")
            except OSError as e:
                raise InputError(f"scheduler: cannot connect to {scheduler!r}: {e}") from None
        else:
            with warnings.catch_warnings():  # "port 8787 in use" when another cluster runs here
                warnings.filterwarnings("ignore", message=r"Port \d+ is already in use", category=UserWarning)
                cluster = LocalCluster(
                    n_workers=workers or default_workers(), threads_per_worker=threads_per_worker,
                    processes=processes, dashboard_address=None,
                )
            client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()
        for log, level in silenced:
            log.setLevel(level)


class LazyClient:
    """A Dask client opened on first use: `get` opens it, leaving the block closes it.

    With ``client`` given, that client is used and left open; otherwise `dask_client`
    is called with the other arguments — so a run whose work is all found finished
    starts no cluster.
    """

    def __init__(self, client=None, scheduler: str | None = None, workers: int | None = None, *,
                 processes: bool = True):
        if client is not None and (scheduler is not None or workers is not None):
            raise InputError("give a client, or scheduler/workers, not both")
        self._client = client
        self._args = (scheduler, workers, processes)
        self._cm = None
        if client is None:
            dask_client_check(scheduler, workers)

    def get(self):
        """The client (opened now if needed)."""
        if self._client is None:
            scheduler, workers, processes = self._args
            self._cm = dask_client(scheduler, workers, processes=processes)
            self._client = self._cm.__enter__()
        return self._client

    def __enter__(self) -> "LazyClient":
        return self

    def __exit__(self, *exc) -> None:
        if self._cm is not None:
            cm, self._cm, self._client = self._cm, None, None
            cm.__exit__(*exc)


def dask_client_check(scheduler: str | None, workers: int | None) -> None:
    """Validate the arguments of `dask_client` without starting anything."""
    if scheduler is not None and workers is not None:
        raise InputError("workers: the number of workers is set by the cluster at --scheduler, not here")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers must be a positive integer, got {workers!r}")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise InputError(f"scheduler must be an address such as tcp://host:8786, got {scheduler!r}")


@dataclass
class TaskFailure:
    """A task that did not return: the worker died or the cluster lost it.

    Errors *inside* a computation are the task's business (it returns them as data);
    this is what is left: infrastructure failures, which a rerun retries.
    """

    key: str
    reason: str


@dataclass
class RunSummary:
    """What `run_tasks` did: results handed on, tasks lost, and whether it was stopped."""

    done: int = 0
    lost: list[TaskFailure] = field(default_factory=list)
    stopped: bool = False


def run_tasks(
    client,
    fn: Callable[..., Any],
    jobs: Sequence[tuple[str, tuple]],
    on_result: Callable[[str, Any], None],
    *,
    progress: bool | str = True,
    description: str = "tasks",
    priority_order: bool = True,
) -> RunSummary:
    """Run ``fn(*args)`` for every ``(key, args)`` of ``jobs`` and hand each result on.

    ``on_result(key, result)`` is called in this process as each task finishes, in
    the order they finish.  If it raises (or the user presses Ctrl-C) the remaining
    tasks are cancelled and the exception propagates: whatever ``on_result`` had
    already stored stays stored.

    Parameters
    ----------
    client : distributed.Client
    fn : callable
        A module-level function (workers import it by name).
    jobs : sequence of (str, tuple)
        Unique keys and the arguments of each call.
    on_result : callable
        Receives ``(key, result)``.
    progress : bool or str
        Show a progress bar (rich) on the terminal; a string is the bar's title.
    priority_order : bool
        Ask the scheduler to start the tasks in the order given.

    Returns
    -------
    RunSummary
    """
    import uuid

    from distributed import as_completed

    summary = RunSummary()
    if not jobs:
        return summary
    keys = [k for k, _ in jobs]
    if len(set(keys)) != len(keys):
        raise InputError("run_tasks: job keys must be unique")
    token = uuid.uuid4().hex[:8]  # a run's task keys never meet those of an earlier run
    futures = []
    index = {}
    for i, (key, args) in enumerate(jobs):
        fut = client.submit(fn, *args, key=f"{description}-{key}-{token}", pure=False,
                            priority=(len(jobs) - i) if priority_order else 0)
        futures.append(fut)
        index[fut.key] = key
    bar = _progress(progress, description, len(jobs))
    try:
        with bar as advance:
            for fut in as_completed(futures):
                key = index[fut.key]
                if fut.status == "finished":
                    try:
                        result = fut.result()
                    except Exception as e:  # pragma: no cover - finished futures hold a value
                        summary.lost.append(TaskFailure(key, f"{type(e).__name__}: {e}"))
                        continue
                    on_result(key, result)
                    summary.done += 1
                elif fut.status == "error":
                    exc = fut.exception()
                    summary.lost.append(TaskFailure(key, f"{type(exc).__name__}: {exc}"))
                else:
                    summary.lost.append(TaskFailure(key, f"task {fut.status}"))
                fut.release()
                advance()
    except BaseException:
        summary.stopped = True
        client.cancel([f for f in futures if not f.done()])
        raise
    return summary


@contextlib.contextmanager
def _progress(progress: bool | str, description: str, total: int):
    if not progress:
        yield lambda: None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, \
        TimeRemainingColumn

    title = progress if isinstance(progress, str) else description
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  TimeRemainingColumn(), transient=False) as bar:
        task = bar.add_task(title, total=total)
        yield lambda: bar.advance(task)


def iter_chunks(items: Iterable, size: int) -> Iterator[list]:
    """Consecutive lists of at most ``size`` items."""
    if size < 1:
        raise InputError(f"chunk size must be positive, got {size}")
    chunk = []
    for x in items:
        chunk.append(x)
        if len(chunk) == size:
            yield chunk
            chunk = []
    if chunk:
        yield chunk


# --------------------------------------------------------------------------------------------
# The record of finished work
# --------------------------------------------------------------------------------------------


class RunLockedError(RuntimeError):
    """Another process is writing the same record file."""


class RecordLog:
    """An append-only JSON-lines file of finished work, one complete line per record.

    Each record is a JSON object with a ``key``.  A record is appended in one
    ``write`` followed by ``fsync``, so a process killed at any moment leaves at most
    a partial *last* line; `open` cuts such a tail off (that work is simply done
    again), as it skips a line that is not JSON.  A line of JSON that holds a key twice or
    a non-finite number was not written by `append` (strict JSON): it is refused
    (`SpecError` naming the line and the field), not guessed at.  While open, the file is locked against a second writer (``flock`` on a
    hidden ``.<file>.lock`` beside it, which stays: removing it would open a race).

    Use as a context manager::

        with RecordLog(path) as log:
            done = log.records          # key → record, from earlier runs
            log.append({"key": ..., ...})
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.records: dict[str, dict] = {}
        self.dropped_tail = 0
        self._lock = None
        self._made: list[Path] = []

    def __enter__(self) -> "RecordLog":
        import fcntl

        self._made = [d for d in (self.path.parent, *self.path.parent.parents) if not d.exists()]
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.path.with_name(f".{self.path.name}.lock"), "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            self._lock = None
            raise RunLockedError(f"another run is writing {self.path}; wait for it or stop it") from None
        try:
            self._read()
        except BaseException:  # a refused record: the lock is released, nothing is left behind
            self.__exit__(None, None, None)
            raise
        return self

    def _read(self) -> None:
        """Load the records of an existing file into `records` (see the class notes)."""
        import json

        if not self.path.exists():
            return
        data = self.path.read_bytes()
        end = data.rfind(b"\n") + 1
        if end < len(data):  # a line cut short by a kill: drop it
            self.dropped_tail = len(data) - end
            with open(self.path, "r+b") as f:
                f.truncate(end)
        for number, raw in enumerate(data[:end].splitlines(), start=1):
            if not raw.strip():
                continue
            try:
                rec = load_json(raw.decode("utf-8"), self.path.name, first_line=number)
            except UnicodeDecodeError:  # not text: its work is done again
                continue
            except SpecError:
                try:
                    json.loads(raw)
                except ValueError:  # not JSON: its work is done again
                    continue
                # JSON with a key twice or a non-finite number was not written by `append`
                # (strict JSON): refused, naming the line and the field.
                raise
            if isinstance(rec, dict) and isinstance(rec.get("key"), str):
                self.records[rec["key"]] = rec

    def append(self, record: dict) -> None:
        """Append one record as one complete line, flushed to disk."""
        import json

        if self._lock is None:
            raise RuntimeError("RecordLog.append outside its 'with' block")
        line = json.dumps(plain(record), ensure_ascii=False, allow_nan=False) + "\n"
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
        self.records[record["key"]] = json.loads(line)  # as a later run will read it

    def __exit__(self, *exc) -> None:
        if self._lock is not None:
            import fcntl

            if not self.path.exists():  # nothing was recorded: leave no trace (lock, new folders)
                Path(self._lock.name).unlink(missing_ok=True)
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()
            self._lock = None
            if not self.path.exists():
                for d in self._made:  # innermost first
                    try:
                        d.rmdir()
                    except OSError:
                        break


def run_recorded(
    client: LazyClient,
    log: RecordLog,
    fn: Callable[..., Any],
    jobs: Sequence[tuple[str, tuple]],
    record: Callable[[str, Any], dict],
    *,
    on_record: Callable[[dict], None] | None = None,
    progress: bool | str = True,
    description: str = "tasks",
) -> RunSummary:
    """Run the jobs that ``log`` has no record of yet and record each result as it comes back.

    The resumable loop of sweeps and certifications: every ``(key, args)`` of ``jobs``
    whose key is not in ``log.records`` runs as ``fn(*args)`` through `run_tasks`; each
    result becomes the line ``{"key": key, **record(key, result)}``, appended to ``log``
    and then handed to ``on_record``.  An exception in ``record`` or ``on_record`` stops
    the run like a kill: the lines already appended stay.  When every job is recorded,
    the client is not opened (no cluster starts).

    Parameters
    ----------
    client : LazyClient
    log : RecordLog
        Open (inside its ``with`` block).
    fn, jobs, progress, description
        As for `run_tasks`.
    record : callable
        ``(key, result) -> dict``: the fields of the line besides ``key``.
    on_record : callable, optional
        Receives each line right after it is written.

    Returns
    -------
    RunSummary
        ``done`` counts the lines written by this call.
    """
    todo = [(key, args) for key, args in jobs if key not in log.records]
    if not todo:
        return RunSummary()

    def store(key: str, result: Any) -> None:
        line = {"key": key, **record(key, result)}
        log.append(line)
        if on_record is not None:
            on_record(line)

    return run_tasks(client.get(), fn, todo, store, progress=progress, description=description)


def stable_key(obj: Any, length: int = 16) -> str:
    """A hash of ``obj`` that is the same in every run and on every machine.

    ``obj`` is written as canonical JSON (sorted keys, no spaces, floats by their
    shortest round-trip ``repr``) and hashed with SHA-256; the first ``length`` hex
    digits are returned.
    """
    import hashlib
    import json

    text = json.dumps(plain(obj), sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:length]
