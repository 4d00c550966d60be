"""`make bench`, second part: how fast states are answered, in states per second.

* classification (region and min J_q): ``classify_states`` on 10^6 states at once against
  the same predicates one state at a time (``classify_state`` in a loop, on a sample);
* the relation and the robust u of the reachable ones: ``control_relations`` and
  ``choose_controls`` on the whole batch against ``control_relation`` and
  ``choose_control`` state by state (on a sample, checked to give the same numbers);
* ``query_states`` (all of it, as report objects), in process;
* ``navreach query --points`` as a whole process on a CSV of 10^6 states (reading,
  answering with the robust u and printing JSON lines), start-up included.

The states are uniform in a box 10% larger than D around the gap scenario's D.  Times
are CPU seconds (the process's own, or the child's for the command), steadier than wall
time on a shared machine.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import navreach
from navreach.control import choose_control, choose_controls, classify_state, classify_states, control_relation, control_relations

HERE = Path(__file__).resolve().parent


def _states(result: navreach.ReachResult, count: int, seed: int = 0) -> np.ndarray:
    lo, hi = (np.asarray(v, dtype=np.float64) for v in result.problem.domain.box)
    span = hi - lo
    return np.random.default_rng(seed).uniform(lo - 0.05 * span, hi + 0.05 * span, size=(count, len(lo)))


def _rate(count: int, seconds: float) -> str:
    return f"{count / seconds:>12,.0f} states/s  ({count:,} in {seconds:.2f} s)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, default=HERE.parent / "scenarios" / "gap.yaml")
    parser.add_argument("--states", type=int, default=1_000_000, help="states classified at once")
    parser.add_argument("--sample", type=int, default=5_000, help="states classified one at a time, and given u one at a time")
    parser.add_argument("--points", type=int, default=1_000_000, help="rows of the CSV given to navreach query --points")
    args = parser.parse_args(argv)

    result = navreach.compute_reach(navreach.load_scenario(args.scenario))
    X = _states(result, args.states)
    print(f"query throughput on {result.scenario.name} (K = {result.sets.K}, float; CPU seconds)")
    t0 = time.process_time()
    batch = classify_states(result, X)
    t_batch = time.process_time() - t0
    sample = X[: args.sample]
    t0 = time.process_time()
    one = [classify_state(result, q) for q in sample.tolist()]
    t_one = time.process_time() - t0
    assert one == [batch[i] for i in range(len(sample))], "batched and one-at-a-time classification disagree"
    print(f"  classify_states, one batch   {_rate(len(X), t_batch)}")
    print(f"  classify_state, one by one   {_rate(len(sample), t_one)}   ({t_one / len(sample) / (t_batch / len(X)):.0f}x slower)")

    reach = np.flatnonzero(batch.regions == "reachable")
    Xr, kr = X[reach], batch.steps[reach]
    t0 = time.process_time()
    relations = control_relations(result, Xr, kr)
    choices = choose_controls(result, Xr, kr, relations)
    t_u = time.process_time() - t0
    few = min(args.sample, len(reach)) // 5
    t0 = time.process_time()
    singles = [choose_control(result, q, k, control_relation(result, q, k)[1]) for q, k in zip(Xr[:few].tolist(), kr[:few].tolist())]
    t_u_one = time.process_time() - t0
    assert [(c.u, c.margin) for c in singles] == list(zip(choices.u[:few], choices.margin[:few].tolist())), "batched and one-at-a-time u disagree"
    print(f"  relation and robust u, batch {_rate(len(reach), t_u)}   (reachable states)")
    print(f"  the same, one by one         {_rate(few, t_u_one)}   ({t_u_one / few / (t_u / len(reach)):.0f}x slower)")
    t0 = time.process_time()
    navreach.query_states(result, X)
    t_query = time.process_time() - t0
    print(f"  query_states (with u)        {_rate(len(X), t_query)}")
    with tempfile.TemporaryDirectory() as tmp:
        h5, csv = Path(tmp) / "r.h5", Path(tmp) / "points.csv"
        navreach.write_result(result, h5)
        np.savetxt(csv, X[: args.points], delimiter=",", header="x,xdot", comments="", fmt="%.17g")
        navreach_cli = Path(sys.executable).parent / "navreach"
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        done = subprocess.run([str(navreach_cli), "query", str(h5), "--points", str(csv)], capture_output=True, check=True)
        t_wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        t_cli = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        assert done.stdout.count(b"\n") == args.points
    print(f"  navreach query --points      {_rate(args.points, t_cli)}   (wall {t_wall:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
