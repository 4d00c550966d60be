"""`make bench`, third part: how long commands take as whole processes, against the budgets.

Each command runs as a fresh process, interleaved with a bare ``python -c pass`` (the
same interpreter, in the same run), so that the time over the bare interpreter is what
navreach adds.  Medians of --repeat runs of each, in CPU seconds of the child (user +
system: what the command costs, steadier than the wall clock on a shared machine) and in
wall-clock seconds (what a user waits, which on a loaded machine includes waiting for a
core).

The budgets (CPU time over the bare interpreter): ``--version`` 0.15 s, a one-state
``query`` 0.4 s, a funnel ``plot`` of the gap 1.5 s; ``--help`` and ``validate`` have
none, but are listed, as is the set of heavy libraries each command imports.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import navreach

HERE = Path(__file__).resolve().parent
HEAVY = ("numpy", "h5py", "cdd", "scipy", "matplotlib", "pydantic", "rich", "typer")


#: The children run as an installed navreach does: with bytecode caches (the first,
#: untimed run of each command writes them where the environment would not).
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def _run(argv: list[str]) -> tuple[float, float]:
    """``(wall seconds, CPU seconds)`` of one run of *argv* (the child's user + system time)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, capture_output=True, env=ENV)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _imports(args: list[str]) -> str:
    """The heavy libraries ``navreach ARGS`` leaves in sys.modules (run as the entry point)."""
    code = (
        "import sys\nfrom navreach.entry import main\n"
        f"sys.argv = ['navreach', *{args!r}]\n"
        "try:\n    main()\nexcept SystemExit:\n    pass\n"
        f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules) or '-', file=sys.stderr)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=ENV)
    return done.stderr.strip().splitlines()[-1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="runs of each command (median)")
    parser.add_argument("--program", type=Path, default=Path(sys.executable).parent / "navreach", help="the navreach program to time (default: this environment's)")
    args = parser.parse_args(argv)

    cli = str(args.program)
    gap = HERE.parent / "scenarios" / "gap.yaml"
    with tempfile.TemporaryDirectory() as tmp:
        h5 = Path(tmp) / "gap.h5"
        navreach.write_result(navreach.compute_reach(navreach.load_scenario(gap)), h5)
        png = str(Path(tmp) / "funnel.png")
        commands = [
            ("--version", ["--version"], 0.15),
            ("--help", ["--help"], None),
            ("validate gap.yaml", ["validate", str(gap)], None),
            ("query gap.h5 -0.5 0.3", ["query", str(h5), "-0.5", "0.3"], 0.4),
            ("plot gap.h5 --kind funnel", ["plot", str(h5), "--kind", "funnel", "-o", png], 1.5),
        ]
        bare: list[tuple[float, float]] = []
        times: dict[str, list[tuple[float, float]]] = {label: [] for label, _, _ in commands}
        for _label, command, _budget in commands:
            _run([cli, *command])  # writes the bytecode caches
        for _ in range(args.repeat):
            for label, command, _ in commands:
                bare.append(_run([sys.executable, "-c", "pass"]))
                times[label].append(_run([cli, *command]))
        base_wall, base_cpu = (statistics.median(t[i] for t in bare) for i in (0, 1))
        print(f"\nstart-up: whole processes, medians of {args.repeat}; bare python -c pass: {base_cpu:.3f} s CPU, {base_wall:.3f} s wall")
        cols = f"{'command':<28}{'CPU':>8}{'over bare':>11}{'budget':>13}{'wall':>9}{'over bare':>11}   imports"
        print(cols)
        print("-" * (len(cols) + 30))
        for label, command, budget in commands:
            wall, cpu = (statistics.median(t[i] for t in times[label]) for i in (0, 1))
            over = cpu - base_cpu
            verdict = "-" if budget is None else f"{budget:.2f} {'ok' if over <= budget else 'OVER'}"
            print(f"{label:<28}{cpu:>7.3f}s{over:>10.3f}s{verdict:>13}{wall:>8.3f}s{wall - base_wall:>10.3f}s   {_imports(command)}")
        print("budgets are on the CPU time over the bare interpreter")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
