"""Running a study: where its rows are computed (a local process pool, or a
dask.distributed cluster) and how the table on disk grows.

The default is a :class:`concurrent.futures.ProcessPoolExecutor`, one process per core:
it comes with Python (dask is an optional extra, ``pip install 'navreach[cluster]'``),
has no scheduler process and no network layer between the command and its workers, and
costs a fraction of a millisecond per task, against the tens of milliseconds to seconds
a scenario takes.  Its processes are forked from a ``forkserver`` that has imported
navreach once (see :func:`_context`).  The scenarios are validated on the pool too, in
chunks, before any is computed.  With ``--scheduler tcp://host:port`` the same tasks go to a running
``dask scheduler``: each task is a :class:`~navreach.sweep.SweepTask` (the scenario's
text and what to measure), each result a row, nothing goes through a shared file system.
The scheduler moves the tasks of a worker that dies to the others (at most
:data:`DASK_ALLOWED_FAILURES` deaths per task).

dask and distributed are imported here only, and only for ``--scheduler``.
"""

from __future__ import annotations

import multiprocessing
import os
import re
import signal
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from .errors import NavreachError
from .files import refuse_inputs_as_outputs
from .sweep import STATUSES, SweepProgress, SweepSummary, SweepTask, check_texts, compute_row, expand_study, load_study, row_columns, scenario_error
from .sweep_table import BatchWriter, read_table, table_format

__all__ = ["run_sweep", "CONNECT_SECONDS", "WORKER_WAIT_SECONDS", "DASK_ALLOWED_FAILURES", "VALIDATE_CHUNK", "LocalPool", "DaskPool", "check_address", "local_workers", "run_local"]

#: How long ``--scheduler`` tries to reach the scheduler.
CONNECT_SECONDS = 10

#: How long ``--scheduler`` waits for a first worker to join a scheduler that has none.
WORKER_WAIT_SECONDS = 60

#: How many worker deaths one task may see before the sweep gives up on it (dask's
#: ``distributed.scheduler.allowed-failures``, whose default this is).
DASK_ALLOWED_FAILURES = 3

#: A scheduler's address: tcp:// or tls:// (or none, meaning tcp), a host and a port.
_ADDRESS = re.compile(r"((tcp|tls)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):[0-9]{1,5}")

#: Scenarios validated per task on the workers before any is computed.
VALIDATE_CHUNK = 64

OnRow = Callable[[SweepTask, dict[str, Any]], None]


def local_workers(workers: int | None, tasks: int) -> int:
    """The pool's size: *workers*, or one per core the process may use; never more than
    there are tasks, at least one."""
    if workers is None:
        try:
            workers = len(os.sched_getaffinity(0))
        except AttributeError:  # pragma: no cover - macOS, Windows
            workers = os.cpu_count() or 1
    return max(1, min(workers, tasks))


def _quiet_worker() -> None:
    # A Ctrl-C reaches the whole process group: the command stops the workers itself
    # and keeps the finished rows, the workers must not print tracebacks of their own.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _context() -> Any:
    """``forkserver`` with navreach's modules preloaded where the platform has it (each
    worker is forked from a process that has imported numpy, cdd and navreach once, a
    second or so of CPU saved per worker), else ``spawn``; never plain ``fork``, which
    would copy the command's threads' locks."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(_PRELOAD)
        return context
    return multiprocessing.get_context("spawn")  # pragma: no cover - Windows


#: What the local workers import before their first task (see :func:`_context`).
_PRELOAD = ["navreach.sweep", "navreach.result", "navreach.control"]


def _chunks(tasks: Sequence[SweepTask], size: int) -> list[list[SweepTask]]:
    return [list(tasks[i : i + size]) for i in range(0, len(tasks), size)]


class LocalPool:
    """A local process pool of *workers* processes (see the module docstring)."""

    def __init__(self, workers: int | None, tasks: int) -> None:
        self.count = local_workers(workers, tasks)
        self.label = f"local pool of {self.count} process{'' if self.count == 1 else 'es'}"
        self._before = set(multiprocessing.active_children())
        self._pool = ProcessPoolExecutor(self.count, mp_context=_context(), initializer=_quiet_worker)
        self._futures: dict[Any, Any] = {}

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[Any, Any]]:
        """``(item, fn(item))`` for each of *items*, as they finish."""
        futures = {self._pool.submit(fn, item): item for item in items}
        self._futures = futures
        try:
            for future in as_completed(futures):
                yield futures[future], future.result()
        except BrokenProcessPool:
            raise NavreachError("a worker process of the local pool died (killed, or out of memory); the finished rows are kept: run the sweep again for the rest") from None

    def close(self, finished: bool) -> None:
        """Shut the pool down; unless *finished*, cancel what has not started and end the
        pool's processes (the children that were not there before it)."""
        if finished:
            self._pool.shutdown()
            return
        for future in self._futures:
            future.cancel()
        for child in set(multiprocessing.active_children()) - self._before:
            child.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)


def _worker_version() -> str:
    """Run on every dask worker before the tasks: navreach must import there."""
    from ._version import __version__

    return __version__


def check_address(address: str) -> None:
    """Raise NavreachError unless *address* looks like a scheduler's (tcp://HOST:PORT)."""
    if _ADDRESS.fullmatch(address) is None:
        raise NavreachError(f"--scheduler: {address!r} is not a scheduler address: give tcp://HOST:PORT (dask scheduler prints it)")


class DaskPool:
    """The workers of the dask.distributed scheduler at *address*.

    Raises
    ------
    NavreachError
        When distributed is not installed, the scheduler cannot be reached, no worker joins
        within :data:`WORKER_WAIT_SECONDS`, or a worker runs another navreach version or
        cannot import it.
    """

    def __init__(self, address: str) -> None:
        from ._version import __version__

        check_address(address)
        try:
            import dask
            from distributed import Client
        except ImportError:
            raise NavreachError("--scheduler needs dask.distributed: pip install 'navreach[cluster]'") from None
        self.address = address
        try:
            with dask.config.set({"distributed.scheduler.allowed-failures": DASK_ALLOWED_FAILURES}):
                self._client = Client(address, timeout=CONNECT_SECONDS, set_as_default=False)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise NavreachError(f"{address}: cannot reach the dask scheduler: {' '.join(str(exc).split())[:200]}") from None
        self._futures: list[Any] = []
        try:
            try:
                self._client.wait_for_workers(1, timeout=WORKER_WAIT_SECONDS)
            except TimeoutError:
                raise NavreachError(f"{address}: no dask worker joined the scheduler within {WORKER_WAIT_SECONDS} s (start some with: dask worker {address})") from None
            try:
                versions = self._client.run(_worker_version)
            except Exception as exc:
                raise NavreachError(f"{address}: a dask worker cannot import navreach ({type(exc).__name__}: {' '.join(str(exc).split())[:200]}); install navreach {__version__} on every worker") from None
            other = sorted({v for v in versions.values() if v != __version__})
            if other:
                raise NavreachError(f"{address}: dask workers run navreach {', '.join(other)}, this command {__version__}: install the same version everywhere, so that rows agree")
        except BaseException:
            self._client.close()
            raise
        self.count = len(versions)
        self.label = f"dask scheduler {address} ({self.count} workers)"

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[Any, Any]]:
        """``(item, fn(item))`` for each of *items*, as they finish (a task whose workers
        died is run again elsewhere, up to :data:`DASK_ALLOWED_FAILURES` times)."""
        from distributed import as_completed as dask_completed

        futures = self._client.map(fn, list(items), pure=False)
        self._futures = futures
        by_key = {f.key: item for f, item in zip(futures, items)}
        with self._client.as_current():  # as_completed asks for the current client
            for future in dask_completed(futures):
                item = by_key[future.key]
                try:
                    result = future.result()
                except Exception as exc:
                    raise NavreachError(f"{self.address}: a task could not be run on the dask workers: {type(exc).__name__}: {' '.join(str(exc).split())[:200]}") from None
                future.release()
                yield item, result

    def close(self, finished: bool) -> None:
        """Cancel what is left (unless *finished*) and disconnect."""
        if not finished and self._futures:
            try:
                self._client.cancel(self._futures)
            except Exception:  # pragma: no cover - the scheduler has gone
                pass
        self._client.close()


def run_local(tasks: Sequence[SweepTask], workers: int | None, on_row: OnRow) -> str:
    """Compute *tasks* on a fresh local pool, calling *on_row* (in this thread) for each
    row as it arrives; returns the pool's label.  (:func:`run_sweep` without the table:
    the benchmark times the pool with it.)"""
    pool = LocalPool(workers, len(tasks))
    finished = False
    try:
        for task, row in pool.map(compute_row, tasks):
            on_row(task, row)
        finished = True
    finally:
        pool.close(finished)
    return pool.label


def run_sweep(
    study_path: str | os.PathLike[str],
    output: str | os.PathLike[str],
    workers: int | None = None,
    scheduler: str | None = None,
    arithmetic: str = "float",
    progress: Callable[[SweepProgress], None] | None = None,
    flush_seconds: float | None = None,
) -> SweepSummary:
    """Run the study in *study_path* into the table *output* (``.parquet`` or ``.csv``).

    Every scenario is generated and validated first.  Rows of *output* (if it exists and
    is a table of the same study columns) whose key matches are kept and not computed
    again; the others are computed on a local process pool of *workers* processes
    (default: one per core) or, with *scheduler* (``tcp://host:port``), on the workers
    of a running dask.distributed scheduler.  Finished rows are written in batches, each
    an atomic replacement of the whole table, so the file on disk is always a complete
    table of the rows done so far, also after an interrupt.

    Raises
    ------
    NavreachError
        A bad study file, a generated scenario that does not validate, an output that is
        not a table of this study, or a scheduler that cannot be reached.
    """
    t0 = time.perf_counter()
    if scheduler is not None:
        check_address(scheduler)
    if arithmetic not in ("float", "exact"):
        raise NavreachError(f"--arithmetic must be float or exact, got {arithmetic!r}")
    target = Path(output)
    fmt = table_format(target)
    refuse_inputs_as_outputs([target], [study_path])
    study = load_study(study_path)
    if study.base.source and Path(study.base.source).exists():
        refuse_inputs_as_outputs([target], [study.base.source])
    tasks = expand_study(study, arithmetic, validate=False)
    columns = row_columns(study, max(t.max_k for t in tasks))
    done: dict[int, dict[str, Any]] = {}
    if target.exists():
        earlier = read_table(target, columns)
        by_key = {r["key"]: r for r in earlier}
        for task in tasks:
            old = by_key.get(task.key)
            if old is not None:
                done[task.row] = {**old, "row": task.row, **dict(zip(study.keys, task.values))}
    reused = len(done)
    todo = [t for t in tasks if t.row not in done]
    writer = BatchWriter(target, fmt, columns, flush_seconds)
    failed = [0]
    first: tuple[int, str, str] | None = None

    def on_row(task: SweepTask, row: dict[str, Any]) -> None:
        row.update(dict(zip(study.keys, task.values)))
        done[task.row] = row
        if row["status"] != "ok":
            failed[0] += 1
        writer.add(done)
        if progress is not None:
            progress(SweepProgress(len(done), len(tasks), reused, failed[0]))

    pool: LocalPool | DaskPool = DaskPool(scheduler) if scheduler is not None else LocalPool(workers, len(todo))
    finished = False
    try:
        # every scenario validated before any is computed, on the workers (the reader
        # takes milliseconds per scenario); the rows of the table were validated before
        for _, failure in pool.map(check_texts, _chunks(todo, VALIDATE_CHUNK)):
            if failure is not None:
                first = failure if first is None or failure[0] < first[0] else first
        if first is not None:
            row, key, problem = first
            raise scenario_error(study, tasks[row], key, problem)
        if progress is not None:
            progress(SweepProgress(len(done), len(tasks), reused, 0))
        try:
            for task, row in pool.map(compute_row, todo):
                on_row(task, row)
        finally:
            if done:  # also after an interrupt: the finished rows stay
                writer.flush(done)
        finished = True
    finally:
        pool.close(finished)
    counts = {s: sum(1 for r in done.values() if r["status"] == s) for s in STATUSES}
    compute = sum(float(done[t.row]["seconds"]) for t in todo if t.row in done)
    return SweepSummary(target, len(done), len(todo), reused, counts, time.perf_counter() - t0, compute, pool.label)
