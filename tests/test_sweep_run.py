"""navreach.sweep_run on a real dask.distributed cluster: the same rows as the local pool,
and a worker killed mid-sweep costs only the rows it held."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from navreach.errors import NavreachError
from navreach.sweep import load_study, row_columns
from navreach.sweep_run import run_sweep
from navreach.sweep_table import read_sweep_table, read_table

from test_sweep import without_seconds, write_study
from texts import SWEEP_BASE as BASE
from texts import SWEEP_SMALL as SMALL

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of two worker processes (one thread each), like two machines."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=50) as local:
        yield local


def test_scheduler_rows_equal_local_pool_rows_bit_for_bit(tmp_path: Path, cluster, sweep_small_rows) -> None:
    study = write_study(tmp_path, SMALL)
    done = run_sweep(study, tmp_path / "d.parquet", scheduler=cluster.scheduler_address)
    assert done.computed == 4 and "2 workers" in done.workers
    rows = read_sweep_table(tmp_path / "d.parquet")[1]
    assert without_seconds(rows) == without_seconds(sweep_small_rows)


@pytest.mark.slow
def test_a_killed_worker_costs_only_its_rows(tmp_path: Path, cluster) -> None:
    longer = {**SMALL, "base": {**BASE, "task": {**BASE["task"], "max_steps": 8}}, "axes": [{"key": "task.obstacle[0][1][0]", "from": 1.1, "to": 1.6, "num": 10}]}
    study = write_study(tmp_path, longer)
    reference = tmp_path / "local.parquet"
    run_sweep(study, reference, workers=2)
    with distributed.Client(cluster.scheduler_address, set_as_default=False) as client:
        pids = sorted(client.run(os.getpid).values())
    table = tmp_path / "d.parquet"
    seen: list[int] = []

    def progress(report) -> None:
        seen.append(report.done)
        if report.done:  # the table on disk is a whole table at every moment
            assert len(read_sweep_table(table)[1]) == report.done
        if report.done == 2:
            os.kill(pids[0], signal.SIGKILL)  # one of the cluster's worker processes

    done = run_sweep(study, table, scheduler=cluster.scheduler_address, progress=progress, flush_seconds=0)
    assert done.computed == 10 and done.counts["ok"] == 10
    assert seen[-1] == 10 and seen == sorted(seen)
    assert without_seconds(read_sweep_table(table)[1]) == without_seconds(read_sweep_table(reference)[1])
    cluster.wait_for_workers(2, timeout=60)  # the nanny has restarted it, for the other tests


def test_resume_through_the_scheduler(tmp_path: Path, cluster) -> None:
    study = write_study(tmp_path, SMALL)
    run_sweep(study, tmp_path / "d.csv", workers=1)
    again = run_sweep(study, tmp_path / "d.csv", scheduler=cluster.scheduler_address)
    assert (again.computed, again.reused) == (0, 4)


def test_bad_scheduler_addresses_are_one_line(tmp_path: Path) -> None:
    study = write_study(tmp_path, SMALL)
    with pytest.raises(NavreachError, match="not a scheduler address"):
        run_sweep(study, tmp_path / "x.csv", scheduler="no port")
    assert not (tmp_path / "x.csv").exists()


def test_cli_sweep_through_the_scheduler(tmp_path: Path, cluster, sweep_small_rows) -> None:
    from typer.testing import CliRunner

    from navreach.cli import app

    study = write_study(tmp_path, SMALL)
    done = CliRunner().invoke(app, ["sweep", str(study), "-o", str(tmp_path / "c.csv"), "--scheduler", cluster.scheduler_address])
    assert done.exit_code == 0, done.output
    assert f"4 computed on the dask scheduler {cluster.scheduler_address} (2 workers)" in done.output
    columns = row_columns(load_study(study), 4)
    assert without_seconds(read_table(tmp_path / "c.csv", columns)) == without_seconds(sweep_small_rows)


@pytest.mark.slow
def test_a_killed_local_worker_keeps_the_finished_rows(tmp_path: Path) -> None:
    import multiprocessing

    longer = {**SMALL, "base": {**BASE, "task": {**BASE["task"], "max_steps": 8}}, "axes": [{"key": "task.obstacle[0][1][0]", "from": 1.1, "to": 1.6, "num": 10}]}
    study = write_study(tmp_path, longer)
    table = tmp_path / "t.parquet"
    before = set(multiprocessing.active_children())

    def progress(report) -> None:
        if report.done == 2:
            os.kill(sorted(p.pid for p in set(multiprocessing.active_children()) - before)[0], signal.SIGKILL)  # a worker of this pool

    with pytest.raises(NavreachError, match="a worker process of the local pool died"):
        run_sweep(study, table, workers=2, progress=progress, flush_seconds=0)
    kept = read_sweep_table(table)[1]
    assert 2 <= len(kept) < 10 and all(r["status"] == "ok" for r in kept)
    again = run_sweep(study, table, workers=2)
    assert (again.reused, again.computed) == (len(kept), 10 - len(kept))
