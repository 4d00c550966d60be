"""`make bench`: the cost of a course with apex heights, nominal and robust.

The paper's gap, then a 0.62 m hurdle, with apex heights 0.65 and 0.85 m (any change of
height allowed), at K = 3 and 5; each row against the same course at the one height
0.65 m (``apex_height``), and the robust rows against the nominal ones.  The robust rows
add the gap-robust apex error (1 cm, 1 cm/s).  No goal: the rows say what the mode pair
(stage, height) costs, and where the robust recursion spends more than the nominal one
(an erosion ``C_k (-) W`` per mode and step).  CPU time, best of ``--repeat`` runs after
one untimed warm-up run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "src"))

import navreach  # noqa: E402

#: The course: a gap, then a hurdle that the 0.65 m apex clears only fast.
COURSE = """\
name: gap-then-high-hurdle
hopper: {apex_heights: [0.65, 0.85], touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]}
task:
  domain: {x: [-1.0, 3.0], xdot: [-1.5, 1.5]}
  max_steps: 5
  obstacles:
    - {name: gap, direction: 1, segments: [[[1.0, 0.32], [1.3, 0.32]]]}
    - {name: hurdle, direction: 1, segments: [[[2.0, 0.62], [2.1, 0.62]]]}
"""

#: The apex error of scenarios/gap-robust.yaml.
DISTURBANCE = "disturbance: {x: [-0.01, 0.01], xdot: [-0.01, 0.01]}\n"


def _cpu(fn, repeat: int) -> tuple[float, object]:
    """Best CPU seconds of *repeat* calls of *fn* after one untimed call, and its value."""
    value = fn()
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        value = fn()
        best = min(best, time.process_time() - t0)
    return best, value


def _computing(text: str, arith: str, K: int):
    """A call that computes the scenario *text* to K in *arith*."""
    return lambda: navreach.compute_reach(navreach.parse_scenario(text), arith, max_steps=K)


def _pieces(result) -> int:
    """Pieces of every mode's last set (R_K, or the robust C_K)."""
    stages = result.sets.stages
    return sum(len(mode.R[-1]) for row in stages for mode in (row if isinstance(row, list) else [row]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per row (best is kept)")
    args = parser.parse_args(argv)
    one = COURSE.replace("apex_heights: [0.65, 0.85]", "apex_height: 0.65")
    print("\na course with apex heights (gap, then a 0.62 m hurdle; heights 0.65, 0.85 m): CPU, best of runs")
    cols = f"{'sets':<9}{'arith':<7}{'K':>3}{'one height':>12}{'two heights':>13}{'ratio':>7}{'pieces':>8}{'vs nominal':>12}"
    print(cols)
    print("-" * len(cols))
    nominal: dict[tuple[str, int], float] = {}
    for kind, extra in (("nominal", ""), ("robust", DISTURBANCE)):
        for arith, K, repeat in (("float", 3, args.repeat), ("float", 5, args.repeat), ("exact", 3, 1)):
            t_one, _ = _cpu(_computing(one + extra, arith, K), repeat)
            t_two, result = _cpu(_computing(COURSE + extra, arith, K), repeat)
            if kind == "nominal":
                nominal[arith, K] = t_two
            versus = "" if kind == "nominal" else f"{t_two / nominal[arith, K]:.1f}x"
            print(f"{kind:<9}{arith:<7}{K:>3}{t_one:>11.3f}s{t_two:>12.3f}s{t_two / t_one:>6.1f}x{_pieces(result):>8}{versus:>12}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
