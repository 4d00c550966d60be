"""`make bench`: the cost of apex-height modes as the number of heights m grows.

The bundled high hurdle (``scenarios/hurdle-high.yaml``) with m = 1, 2, 3 and 5 apex
heights evenly spaced from 0.85 m down to 0.65 m (m = 1 is 0.85 m alone, at which the
hurdle can be leapt), any change of height allowed: m^2 maps.  Goal: the cost per step
grows at most like m^2, i.e. the last column (per-step time over m^2 times that of m = 1)
stays at or below 1.  CPU time, best of ``--repeat`` runs after one untimed warm-up run
(the first run of a process pays for imports and caches), since the machine is shared.

Every row stops at the same K (``--max-steps``, default 5), so that the rows compare the
same steps.  The sets themselves grow with m: the union of the pre-images of m maps has a
sawtooth boundary with one tooth, and so one convex piece, per plan of heights (about
m^(k-1) pieces at step k until the sets reach the domain's edges), so the full K = 20
recursion is out of reach beyond m = 2 (m = 3 reaches 1,272 pieces per height at k = 8,
whose step alone takes minutes).  The ``full K`` rows run m = 1 and 2 to their fixed
points.

A second table does the same for a course with apex heights, whose mode is the pair
(stage, height): the bundled ``scenarios/course-high.yaml`` (the gap, then the hurdle that
only a higher apex clears at walking speed) with m = 1, 2, 3 of the same heights, at the
course's own K (``--course-steps``, default: the scenario's 6): CPU time and the pieces of
every mode's ``R^(s,h)_k`` per k.  m = 1 is 0.85 m alone, as above (at 0.65 m alone the
course has almost nothing to win, see the scenario).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "src"))

import yaml  # noqa: E402

import navreach  # noqa: E402

#: The apex heights of each row, m = 1, 2, 3, 5.
HEIGHTS = {1: [0.85], 2: [0.65, 0.85], 3: [0.65, 0.75, 0.85], 5: [0.65, 0.7, 0.75, 0.8, 0.85]}


#: The course with apex heights of the second table.
COURSE_HEIGHTS = [1, 2, 3]


def scenario_with(heights: list[float], stem: str = "hurdle-high") -> navreach.Scenario:
    """The bundled scenario *stem* (the high hurdle, or the course course-high) with these
    apex heights (and no start height)."""
    doc = yaml.safe_load((HERE.parent / "scenarios" / f"{stem}.yaml").read_text(encoding="utf-8"))
    doc["hopper"]["apex_heights"] = heights
    doc["start"].pop("height", None)
    doc["name"] = f"{stem}-{len(heights)}"
    return navreach.parse_scenario(yaml.safe_dump(doc, sort_keys=False))


#: A row whose first run takes longer than this (CPU seconds) is not repeated.
REPEAT_BELOW = 5.0


def _cpu(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        times.append(time.process_time() - t0)
        if times[0] > REPEAT_BELOW:
            break
    return min(times), out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="float runs per row (best of)")
    parser.add_argument("--exact", action="store_true", help="also time exact mode (one run per row)")
    parser.add_argument("--max-steps", type=int, default=5, help="K of every row (the same for all, see above)")
    parser.add_argument("--full", type=int, nargs="*", default=[1, 2], help="the m run to their fixed points as well")
    parser.add_argument("--course-steps", type=int, default=None, help="K of the course rows (default: the scenario's)")
    args = parser.parse_args(argv)
    navreach.compute_reach(scenario_with(HEIGHTS[1]).with_max_steps(2), "float")  # warm-up: imports, caches
    print("\napex-height modes on the high hurdle: m heights, m^2 maps (CPU, best of runs)")
    cols = f"{'m':>3}{'K':>4}{'pieces R':>10}{'float':>12}{'per step':>12}{'exact':>10}{'won area (lowest)':>19}{'per step / (m^2 x m=1)':>25}"
    print(cols)
    print("-" * len(cols))
    base: dict[bool, float] = {}  # per-step time of m = 1, at the common K (False) and the full K (True)
    rows = [(m, args.max_steps) for m in HEIGHTS] + [(m, None) for m in args.full]
    for m, max_steps in rows:
        heights = HEIGHTS[m]
        scenario = scenario_with(heights) if max_steps is None else scenario_with(heights).with_max_steps(max_steps)
        t_float, res = _cpu(lambda s=scenario: navreach.compute_reach(s, "float"), args.repeat)
        t_exact = _cpu(lambda s=scenario: navreach.compute_reach(s, "exact"), 1)[0] if args.exact else None
        K = res.sets.K
        per_step = t_float / K
        full = max_steps is None
        base.setdefault(full, per_step)
        pieces = sum(len(R) for mode in res.modes for R in mode.R)
        exact = f"{t_exact:>9.2f}s" if t_exact is not None else f"{'-':>10}"
        print(
            f"{m:>3}{K:>4}{pieces:>10}{t_float * 1e3:>9.0f} ms{per_step * 1e3:>9.1f} ms{exact}"
            f"{res.modes[0].won.volume():>19.4f}{per_step / (m * m * base[full]):>25.2f}"
            + ("  (full K)" if full else "")
        )
    _course_table(args)
    return 0


def _course_table(args: argparse.Namespace) -> None:
    """The course with apex heights: m = 1, 2, 3, CPU time and pieces per k."""
    print("\ncourses x apex heights on course-high (gap, then the wide hurdle): m heights, modes (stage, height)")
    cols = f"{'m':>3}{'K':>4}{'fixed':>7}{'float':>12}{'per step':>12}{'exact':>10}{'won area (s0, lowest)':>23}{'per step / (m^2 x m=1)':>25}  pieces of R_k per k"
    print(cols)
    print("-" * len(cols))
    base = None
    for m in COURSE_HEIGHTS:
        scenario = scenario_with(HEIGHTS[m], "course-high")
        if args.course_steps is not None:
            scenario = scenario.with_max_steps(args.course_steps)
        t_float, res = _cpu(lambda s=scenario: navreach.compute_reach(s, "float"), args.repeat)
        t_exact = _cpu(lambda s=scenario: navreach.compute_reach(s, "exact"), 1)[0] if args.exact else None
        sets = res.sets
        per_step = t_float / sets.K
        base = per_step if base is None else base
        pieces = [sum(len(mode.R[k]) for row in sets.stages for mode in row) for k in range(sets.K + 1)]
        exact = f"{t_exact:>9.2f}s" if t_exact is not None else f"{'-':>10}"
        print(
            f"{m:>3}{sets.K:>4}{'yes' if sets.fixed_point else 'no':>7}{t_float * 1e3:>9.0f} ms{per_step * 1e3:>9.1f} ms{exact}"
            f"{sets.stages[0][0].won.volume():>23.4f}{per_step / (m * m * base):>25.2f}  {' '.join(map(str, pieces))}"
        )


if __name__ == "__main__":
    raise SystemExit(main())
