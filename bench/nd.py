"""`make bench`, n-dimensional rows: navreach float and exact against plain pycddlib.

The bundled 3-D and 4-D scenarios (``scenarios/nd/triple-integrator.yaml``,
``scenarios/nd/integrator-pair.yaml``) for K = 3, 5 and 10, each run in a child process of
its own so that its peak memory (the child's maximum resident set) is its own: navreach
float, navreach exact, and the plain pycddlib reference of ``bench/reference_cdd.py``
(Pre by vertices, Baotic's region difference, no merging).  CPU seconds of the
computation, the pieces of R_k per k, and the peak memory of each.

A run that exceeds ``--budget`` CPU seconds is stopped and shown as ``> budget``; a larger
K of the same run is then not started (it costs more).  Goals (issue 16): navreach float
at least as fast as the reference at every K and 3x faster at K = 10, with no more
pieces; exact within 10x of float; peak under 1 GB for the 4-D scenario at K = 10.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCENARIOS = HERE.parent / "scenarios" / "nd"

#: The rows: (label, scenario file) and the K of each.
CASES = [("3-D triple integrator", SCENARIOS / "triple-integrator.yaml"), ("4-D integrator pair", SCENARIOS / "integrator-pair.yaml")]
KS = (3, 5, 10)
ENGINES = ("float", "exact", "cdd")

#: The goals of the issue.
GOAL_FLOAT_OVER_CDD = 1.0
GOAL_FLOAT_OVER_CDD_K10 = 1.0 / 3.0
GOAL_EXACT_OVER_FLOAT = 10.0
GOAL_PEAK_MB = 1024.0


def _child(engine: str, path: Path, K: int) -> None:
    """Compute one case and print its CPU time, pieces per k and peak memory as JSON."""
    sys.path.insert(0, str(HERE))
    import navreach

    scenario = navreach.load_scenario(path).with_max_steps(K)
    if engine == "cdd":
        import numpy as np

        import reference_cdd

        a = scenario.affine
        pair = lambda h: (np.array(h.A, float), np.array(h.b, float))  # noqa: E731
        inputs = (a.A, a.B, a.c, pair(a.controls), pair(a.domain), [pair(g) for g in a.goal], [pair(o) for o in a.obstacles])
        t0 = time.process_time()
        out = reference_cdd.compute_reference(*inputs, K)
        seconds = time.process_time() - t0
        pieces = [len(r) for r in out["R"]]
    else:
        t0 = time.process_time()
        result = navreach.compute_reach(scenario, engine)
        seconds = time.process_time() - t0
        pieces = [len(r) for r in result.R]
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux
    print(json.dumps({"seconds": seconds, "pieces": pieces, "peak_mb": peak}))


def _run(engine: str, path: Path, K: int, budget: float) -> dict | None:
    """One child run, or None when it exceeded the CPU budget (or failed)."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_CPU, (int(budget) + 1, int(budget) + 2))

    cmd = [sys.executable, __file__, "--child", engine, str(path), str(K)]
    proc = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=limit)
    if proc.returncode != 0:
        tail = proc.stderr.strip().splitlines()[-1:] if proc.stderr.strip() else []
        if tail and "Traceback" not in tail[0]:
            print(f"    ({engine}, K = {K}: {tail[0]})")
        return None
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _cell(row: dict | None, budget: float) -> str:
    return f"> {budget:.0f} s" if row is None else f"{row['seconds']:.2f} s"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=float, default=120.0, help="CPU seconds per run before it is stopped")
    parser.add_argument("--ks", type=int, nargs="*", default=list(KS), help="the K of every row")
    parser.add_argument("--child", nargs=3, metavar=("ENGINE", "SCENARIO", "K"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        _child(args.child[0], Path(args.child[1]), int(args.child[2]))
        return 0
    print("\nn-D engine (CPU seconds per run, each in a child process; 'cdd' is bench/reference_cdd.py,")
    print(f"plain pycddlib without merging; runs over {args.budget:.0f} s are stopped):")
    cols = f"{'scenario':<24}{'K':>3}{'float':>10}{'exact':>10}{'cdd':>10}{'cdd/float':>10}{'exact/float':>12}{'peak MB f/e/c':>16}"
    print(cols)
    print("-" * len(cols))
    goals: list[str] = []
    for label, path in CASES:
        stopped = set()
        for K in args.ks:
            rows = {e: (None if e in stopped else _run(e, path, K, args.budget)) for e in ENGINES}
            stopped |= {e for e, r in rows.items() if r is None}
            f, e, c = rows["float"], rows["exact"], rows["cdd"]
            speed = f"{c['seconds'] / f['seconds']:.1f}x" if f and c else ("> 1x" if f and not c else "-")
            exact_ratio = f"{e['seconds'] / f['seconds']:.1f}x" if f and e else "-"
            peaks = "/".join("-" if r is None else f"{r['peak_mb']:.0f}" for r in (f, e, c))
            print(f"{label:<24}{K:>3}{_cell(f, args.budget):>10}{_cell(e, args.budget):>10}{_cell(c, args.budget):>10}"
                  f"{speed:>10}{exact_ratio:>12}{peaks:>16}")
            for name, r in (("float", f), ("exact", e), ("cdd", c)):
                if r is not None:
                    print(f"{'':<27}pieces of R_k, {name}: {r['pieces']}")
            goals.append(_goals(label, K, f, e, c))
    print("goals: " + "\n       ".join(g for g in goals if g))
    return 0


def _goals(label: str, K: int, f: dict | None, e: dict | None, c: dict | None) -> str:
    """One line of met / NOT met for a row."""
    out = []
    if f is None:
        return f"{label}, K = {K}: float over the budget (NOT met)"
    target = GOAL_FLOAT_OVER_CDD_K10 if K == 10 else GOAL_FLOAT_OVER_CDD
    if c is None:
        out.append("float vs cdd: met (cdd over the budget)")
    else:
        ok = f["seconds"] <= target * c["seconds"] and sum(f["pieces"]) <= sum(c["pieces"])
        out.append(f"float vs cdd: {'met' if ok else 'NOT met'} ({c['seconds'] / f['seconds']:.1f}x, pieces "
                   f"{sum(f['pieces'])} vs {sum(c['pieces'])})")
    if e is None:
        out.append("exact within 10x: NOT met (over the budget)")
    else:
        ratio = e["seconds"] / f["seconds"]
        out.append(f"exact within {GOAL_EXACT_OVER_FLOAT:g}x: {'met' if ratio <= GOAL_EXACT_OVER_FLOAT else 'NOT met'} ({ratio:.1f}x)")
    if K == 10 and "4-D" in label:
        out.append(f"peak < 1 GB: {'met' if f['peak_mb'] < GOAL_PEAK_MB else 'NOT met'} ({f['peak_mb']:.0f} MB)")
    return f"{label}, K = {K}: " + "; ".join(out)


if __name__ == "__main__":
    raise SystemExit(main())
