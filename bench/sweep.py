"""`make bench`: rows per second of `navreach sweep` on the bundled study with 1, 2, 4 and
all local workers, the parallel efficiency against one worker, and the per-scenario
overhead against the median scenario's compute time.

For each pool size the study's scenarios (written once, timed apart) are validated and
computed on a fresh local pool, as `navreach sweep` does (process start included; the
table is left out).  Per pool:

- rows/s: rows over the wall time of the pool;
- efficiency: speed-up over one worker divided by the number of workers that can run at
  once (min(workers, cores)), measured in wall-clock time;
- CPU accounting: the rows' own CPU time (``cpu_seconds``, measured in the workers), the
  CPU of validating the scenarios on the pool, and the rest of the CPU the run took (the
  command and every worker process: process start, imports, transfer), per row and
  against the median row; the goal is an overhead under 10% of the median;
- projected efficiency: the rows' CPU over min(workers, cores) times the time the pool
  would take on an idle machine (each row costing its CPU plus the overheads, handed in
  order to the first free worker), i.e. against a serial run with no overhead at all;
  the goal is >= 80% on all local cores.

On a shared machine the wall time of a scenario includes waiting for a core, its CPU
time does not: the wall-clock rates say as much about the other users as about the
pool, which is why the load average is printed beside them and the CPU accounting is
given too.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
STUDY = HERE.parent / "scenarios" / "studies" / "gap-width.yaml"


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - macOS
        return os.cpu_count() or 1


def _load() -> str:
    try:
        return " ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover
        return "?"


def _children_cpu() -> float:
    """User + system CPU seconds of this process's live descendants."""
    import psutil

    total = 0.0
    for child in psutil.Process().children(recursive=True):
        try:
            times = child.cpu_times()
        except psutil.Error:
            continue
        total += times.user + times.system
    return total


def _makespan(costs: list[float], n: int) -> float:
    """The finish time of tasks of *costs* handed in order to the first free of *n*
    workers (what the pool does on an otherwise idle machine)."""
    import heapq

    free = [0.0] * n
    for cost in costs:
        heapq.heappush(free, heapq.heappop(free) + cost)
    return max(free)


def main(argv: list[str] | None = None) -> int:
    from navreach.sweep import check_texts, compute_row, expand_study, load_study
    from navreach.sweep_run import VALIDATE_CHUNK, LocalPool

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", type=Path, default=STUDY, help="The study file (default: the bundled gap-width study).")
    parser.add_argument("--sample", type=int, default=None, help="Run only this many of its scenarios, spread evenly over the study.")
    parser.add_argument("--workers", type=str, default=None, help="Pool sizes, comma-separated (default: 1,2,4,all).")
    args = parser.parse_args(argv)

    cores = _cores()
    c0 = time.process_time()
    study = load_study(args.study)
    tasks = expand_study(study, validate=False)
    expand = time.process_time() - c0
    if args.sample is not None and args.sample < len(tasks):
        step = len(tasks) / args.sample
        tasks = [tasks[int(i * step)] for i in range(args.sample)]
    sizes = [int(w) for w in args.workers.split(",")] if args.workers else sorted({1, 2, 4, cores})
    print(f"navreach sweep on {args.study.name}: {len(tasks)} scenarios, {cores} cores; writing them: {1e3 * expand / study.size:.2f} ms CPU each (in the command, before the pool starts)")
    measured = []
    for n in sizes:
        load = _load()
        before = _children_cpu()
        t0, m0 = time.perf_counter(), time.process_time()
        pool = LocalPool(n, len(tasks))
        chunks = [tasks[i : i + VALIDATE_CHUNK] for i in range(0, len(tasks), VALIDATE_CHUNK)]
        assert all(failure is None for _, failure in pool.map(check_texts, chunks))
        checked = time.perf_counter() - t0
        check_cpu = time.process_time() - m0 + _children_cpu() - before
        rows = [row for _, row in pool.map(compute_row, tasks)]
        wall = time.perf_counter() - t0
        main_cpu = time.process_time() - m0
        pool_cpu = _children_cpu() - before  # the forkserver and the workers, before they end
        pool.close(True)
        measured.append((n, load, checked, wall, rows, main_cpu, pool_cpu, check_cpu))

    print("\nmeasured (wall clock, on the machine as loaded as it is)")
    cols = f"{'workers':>8}{'check s':>9}{'wall s':>9}{'rows/s':>9}{'speed-up':>10}{'efficiency':>12}{'load (1, 5, 15 min)':>22}"
    print(cols)
    print("-" * len(cols))
    base = None
    for n, load, checked, wall, rows, _, _, _ in measured:
        rate = len(rows) / wall
        base = rate if base is None and n == 1 else base
        speedup = rate / base if base else float("nan")
        print(f"{n:>8}{checked:>9.2f}{wall:>9.1f}{rate:>9.2f}{speedup:>10.2f}{100 * speedup / min(n, cores):>11.0f}%{load:>22}")

    print("\nCPU accounting (independent of the load): the rows' own CPU time against all the CPU the run took")
    cols = (
        f"{'workers':>8}{'rows cpu s':>12}{'median ms':>11}{'run cpu s':>11}{'checks ms/row':>15}{'of median':>11}"
        f"{'pool ms/row':>13}{'of median':>11}{'projected efficiency':>22}"
    )
    print(cols)
    print("-" * len(cols))
    summary = {}
    for n, _, _, _, rows, main_cpu, pool_cpu, check_cpu in measured:
        cpu = [float(r["cpu_seconds"]) for r in rows]
        median = statistics.median(cpu)
        total = main_cpu + pool_cpu
        checks = check_cpu / len(rows)
        # writing the scenarios (in the command), process start, imports, transfer
        pool = (total - check_cpu - sum(cpu)) / len(rows) + expand / study.size
        # on an idle machine: each row costs its CPU plus the overheads, handed in order to
        # the first free worker; more workers than cores share them.  Against a perfect
        # serial run (the rows' CPU alone, no overhead at all).
        costs = [c + checks + pool for c in cpu]
        span = _makespan(costs, n) * max(1.0, n / cores)
        efficiency = sum(cpu) / (min(n, cores) * span)
        summary[n] = (efficiency, pool / median, checks / median)
        print(
            f"{n:>8}{sum(cpu):>12.1f}{1e3 * median:>11.1f}{total:>11.1f}{1e3 * checks:>15.2f}{100 * checks / median:>10.1f}%"
            f"{1e3 * pool:>13.2f}{100 * pool / median:>10.1f}%{100 * efficiency:>21.0f}%"
        )
    if cores in summary:
        eff, pool, checks = summary[cores]
        print(
            f"goals: efficiency >= 80% on all {cores} cores: projected {100 * eff:.0f}% ({'met' if eff >= 0.8 else 'not met'}); "
            f"overhead (start, imports, transfer) < 10% of the median scenario: {100 * pool:.1f}% ({'met' if pool < 0.1 else 'not met'}), "
            f"and validating each scenario first costs {100 * checks:.1f}% more"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
