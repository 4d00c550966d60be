"""Running a study: where its rows are computed (a local process pool, or a
dask.distributed cluster) and how the table on disk grows.

The default is a :class:`concurrent.futures.ProcessPoolExecutor` of ``spawn``\\ ed
processes, one per core: it comes with Python (dask is an optional extra, ``pip install
'navreach[cluster]'``), has no scheduler process and no network layer between the
command and its workers, and costs a fraction of a millisecond per task, against the
tens of milliseconds to seconds a scenario takes.  ``spawn`` (not ``fork``) because the
command has threads (the progress bar's) and it is the one start method of every
platform.  With ``--scheduler tcp://host:port`` the same tasks go to a running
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
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from .errors import NavreachError
from .files import refuse_inputs_as_outputs
from .sweep import STATUSES, SweepProgress, SweepSummary, SweepTask, compute_row, expand_study, load_study, row_columns
from .sweep_table import BatchWriter, read_table, table_format

__all__ = ["run_sweep", "CONNECT_SECONDS", "WORKER_WAIT_SECONDS", "DASK_ALLOWED_FAILURES", "check_address", "local_workers", "run_local", "run_dask"]

#: How long ``--scheduler`` tries to reach the scheduler.
CONNECT_SECONDS = 10

#: How long ``--scheduler`` waits for a first worker to join a scheduler that has none.
WORKER_WAIT_SECONDS = 60

#: How many worker deaths one task may see before the sweep gives up on it (dask's
#: ``distributed.scheduler.allowed-failures``, whose default this is).
DASK_ALLOWED_FAILURES = 3

#: A scheduler's address: tcp:// or tls:// (or none, meaning tcp), a host and a port.
_ADDRESS = re.compile(r"((tcp|tls)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):[0-9]{1,5}")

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


def run_local(tasks: Sequence[SweepTask], workers: int | None, on_row: OnRow) -> str:
    """Compute *tasks* on a local pool, calling *on_row* (in this thread) for each row as
    it arrives; returns a label of the pool for the summary.

    Raises
    ------
    NavreachError
        When a worker process dies (killed, out of memory); the rows passed to *on_row*
        so far are complete.
    """
    count = local_workers(workers, len(tasks))
    label = f"local pool of {count} process{'' if count == 1 else 'es'}"
    if not tasks:
        return label
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(count, mp_context=multiprocessing.get_context("spawn"), initializer=_quiet_worker)
    futures = {}
    try:
        futures = {pool.submit(compute_row, task): task for task in tasks}
        for future in as_completed(futures):
            on_row(futures[future], future.result())
    except BrokenProcessPool:
        _stop(pool, futures, before)
        raise NavreachError("a worker process of the local pool died (killed, or out of memory); the finished rows are kept: run the sweep again for the rest") from None
    except BaseException:
        _stop(pool, futures, before)
        raise
    pool.shutdown()
    return label


def _stop(pool: ProcessPoolExecutor, futures: dict, before: set) -> None:
    """Cancel what has not started and end the pool's processes (the ones this call
    started: the children that were not there before it)."""
    for future in futures:
        future.cancel()
    for child in set(multiprocessing.active_children()) - before:
        child.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


def _worker_version() -> str:
    """Run on every dask worker before the tasks: navreach must import there."""
    from ._version import __version__

    return __version__


def check_address(address: str) -> None:
    """Raise NavreachError unless *address* looks like a scheduler's (tcp://HOST:PORT)."""
    if _ADDRESS.fullmatch(address) is None:
        raise NavreachError(f"--scheduler: {address!r} is not a scheduler address: give tcp://HOST:PORT (dask scheduler prints it)")


def run_dask(tasks: Sequence[SweepTask], address: str, on_row: OnRow) -> str:
    """Compute *tasks* on the workers of the dask.distributed scheduler at *address*.

    Raises
    ------
    NavreachError
        When distributed is not installed, the scheduler cannot be reached, no worker joins
        within :data:`WORKER_WAIT_SECONDS`, a worker runs another navreach version or
        cannot import it, or a task's workers died :data:`DASK_ALLOWED_FAILURES` times.
    """
    from ._version import __version__

    try:
        import dask
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:
        raise NavreachError("--scheduler needs dask.distributed: pip install 'navreach[cluster]'") from None
    check_address(address)
    try:
        with dask.config.set({"distributed.scheduler.allowed-failures": DASK_ALLOWED_FAILURES}):
            client = Client(address, timeout=CONNECT_SECONDS, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise NavreachError(f"{address}: cannot reach the dask scheduler: {' '.join(str(exc).split())[:200]}") from None
    futures: list[Any] = []
    try:
        try:
            client.wait_for_workers(1, timeout=WORKER_WAIT_SECONDS)
        except TimeoutError:
            raise NavreachError(f"{address}: no dask worker joined the scheduler within {WORKER_WAIT_SECONDS} s (start some with: dask worker {address})") from None
        try:
            versions = client.run(_worker_version)
        except Exception as exc:
            raise NavreachError(f"{address}: a dask worker cannot import navreach ({type(exc).__name__}: {' '.join(str(exc).split())[:200]}); install navreach {__version__} on every worker") from None
        other = sorted({v for v in versions.values() if v != __version__})
        if other:
            raise NavreachError(f"{address}: dask workers run navreach {', '.join(other)}, this command {__version__}: install the same version everywhere, so that rows agree")
        count = len(versions)
        if not tasks:
            return f"dask scheduler {address} ({count} workers)"
        futures = client.map(compute_row, list(tasks), pure=False)
        by_key = {f.key: t for f, t in zip(futures, tasks)}
        with client.as_current():  # as_completed asks for the current client
            for future in dask_completed(futures):
                task = by_key[future.key]
                try:
                    row = future.result()
                except Exception as exc:
                    raise NavreachError(f"{address}: scenario {task.row} could not be run on the dask workers: {type(exc).__name__}: {' '.join(str(exc).split())[:200]}") from None
                on_row(task, row)
                future.release()
        return f"dask scheduler {address} ({count} workers)"
    finally:
        if futures:
            try:
                client.cancel(futures)
            except Exception:  # pragma: no cover - the scheduler has gone
                pass
        client.close()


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
    tasks = expand_study(study, arithmetic)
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

    def on_row(task: SweepTask, row: dict[str, Any]) -> None:
        row.update(dict(zip(study.keys, task.values)))
        done[task.row] = row
        if row["status"] != "ok":
            failed[0] += 1
        writer.add(done)
        if progress is not None:
            progress(SweepProgress(len(done), len(tasks), reused, failed[0]))

    if progress is not None:
        progress(SweepProgress(len(done), len(tasks), reused, 0))
    try:
        if scheduler is not None:
            label = run_dask(todo, scheduler, on_row)
        else:
            label = run_local(todo, workers, on_row)
    finally:
        if done:  # also after an interrupt: the finished rows stay
            writer.flush(done)
    counts = {s: sum(1 for r in done.values() if r["status"] == s) for s in STATUSES}
    compute = sum(float(done[t.row]["seconds"]) for t in todo if t.row in done)
    return SweepSummary(target, len(done), len(todo), reused, counts, time.perf_counter() - t0, compute, label)
