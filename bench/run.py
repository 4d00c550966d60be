"""`make bench`: compute time per bundled scenario, navreach float and exact next to the
plain reference implementation with the `polytope` package, in one run, as ratios.

Times are wall-clock medians over repeated runs (this machine is shared, so the median
is the figure to quote).  The reference solves the same problem with the same K; the
areas per k of both are compared as a sanity check.

A second table times how navreach scales with the number of pieces, on the generated
scenarios of ``bench/generated.py`` (a hump obstacle of 1, 16 and 64 segments, K = 20; a
goal of 1, 4, 16 and 64 boxes, K = 3): navreach float next to the same recursion with
GEOS (``bench/reference_geos.py``, shapely), CPU-time medians, with the areas of R_k and
P_k compared.  The targets are 5x GEOS for 64 segments and 10x for 64 boxes.

A third table times the recursion against K (the gap in a 102 m wide domain, K = 20, 40
and 80, float and exact; CPU medians) with the exponent of a least-squares fit of
``t ~ K^e`` (goal: e <= 1.5 in float) and exact over float (goal: 5x); a fourth writes and
reads the result files of gap-robust and of the bundled course (goals: reading gap-robust
in 0.1 s, writing in at most the compute time).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import generated  # noqa: E402
import navreach  # noqa: E402
import reference_geos as geos  # noqa: E402

import reference_polytope as ref  # noqa: E402


def _cpu(fn, repeat: int) -> tuple[float, object]:
    """Median CPU time: steadier than wall time while others share the machine."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        times.append(time.process_time() - t0)
    return statistics.median(times), out


#: The scaling rows: (label, scenario text, target ratio over GEOS or None).
SCALING = [
    *((f"hump, {n} segments", lambda n=n: generated.hump(n), 5.0 if n == 64 else None) for n in (1, 16, 64)),
    *((f"goal, {n} boxes", lambda n=n: generated.goal_boxes(n), 10.0 if n == 64 else None) for n in (1, 4, 16, 64)),
]


def _scaling_table(repeat: int) -> None:
    cols = f"{'generated scenario':<20}{'K':>4}{'pieces R+P':>12}{'navreach float':>16}{'GEOS':>10}{'ratio':>8}{'target':>8}{'max area diff':>15}"
    print("\nscaling with the number of pieces: navreach float next to the same recursion with GEOS (CPU medians)")
    print(cols)
    print("-" * len(cols))
    for label, text, target in SCALING:
        scenario = navreach.parse_scenario(text())
        t_nav, res = _cpu(lambda s=scenario: navreach.compute_reach(s, "float"), repeat)
        inputs = _reference_inputs(res)
        t_geos, out = _cpu(lambda i=inputs, K=res.sets.K: geos.compute_reference(*i, K), repeat)
        diff = max(abs(g.area - ours.volume()) for g, ours in zip(out["R"] + out["P"], res.R + res.P))
        pieces = sum(len(U) for U in res.R + res.P)
        goal = f"{target:.0f}x" if target else "-"
        print(
            f"{label:<20}{res.sets.K:>4}{pieces:>12}{t_nav * 1e3:>13.1f} ms{t_geos * 1e3:>7.1f} ms"
            f"{t_nav / t_geos:>7.1f}x{goal:>8}{diff:>15.2e}"
        )


#: The K of the K table, and its goals: the fitted exponent in float, exact over float.
K_STEPS = (20, 40, 80)
K_EXPONENT_GOAL = 1.5
EXACT_RATIO_GOAL = 5.0


def _fitted_exponent(ks: list[int], times: list[float]) -> float:
    """The slope of log t against log K, least squares."""
    x = [math.log(k) for k in ks]
    y = [math.log(t) for t in times]
    mx, my = sum(x) / len(x), sum(y) / len(y)
    return sum((a - mx) * (b - my) for a, b in zip(x, y)) / sum((a - mx) ** 2 for a in x)


def _k_table(repeat: int, repeat_slow: int) -> None:
    cols = f"{'K':>4}{'pieces P':>10}{'float':>12}{'exact':>12}{'exact/float':>13}{'goal':>7}"
    print("\ncost in K: the gap in a 102 m wide domain (bench/generated.py wide_gap), CPU medians")
    print(cols)
    print("-" * len(cols))
    times: dict[str, list[float]] = {"float": [], "exact": []}
    for K in K_STEPS:
        scenario = navreach.parse_scenario(generated.wide_gap(K))
        t_float, res = _cpu(lambda s=scenario: navreach.compute_reach(s, "float"), repeat)
        t_exact, exact = _cpu(lambda s=scenario: navreach.compute_reach(s, "exact"), repeat_slow)
        assert [len(u.pieces) for u in res.P] == [len(u.pieces) for u in exact.P], "float and exact piece counts differ"
        times["float"].append(t_float)
        times["exact"].append(t_exact)
        pieces = sum(len(u.pieces) for u in res.P)
        print(f"{res.sets.K:>4}{pieces:>10}{t_float:>10.3f} s{t_exact:>10.3f} s{t_exact / t_float:>12.1f}x{EXACT_RATIO_GOAL:>6.0f}x")
    for mode, goal in (("float", f"goal <= {K_EXPONENT_GOAL}"), ("exact", "no goal")):
        print(f"fitted exponent, {mode}: t ~ K^{_fitted_exponent(list(K_STEPS), times[mode]):.2f} ({goal})")


#: The result files of the file table, and the goal for reading gap-robust (seconds).
FILE_SCENARIOS = ("gap-robust", "course-gap-hurdle")
READ_GOAL = 0.1


def _file_table(repeat: int) -> None:
    cols = f"{'scenario':<20}{'mode':<7}{'compute':>10}{'write':>10}{'read':>10}{'size':>10}  goals"
    print("\nresult files: write_result and read_result (verified), CPU medians")
    print(cols)
    print("-" * len(cols))
    with tempfile.TemporaryDirectory() as folder:
        for name in FILE_SCENARIOS:
            scenario = navreach.load_scenario(HERE.parent / "scenarios" / f"{name}.yaml")
            for mode in ("float", "exact"):
                t_compute, res = _cpu(lambda s=scenario, m=mode: navreach.compute_reach(s, m), 1 if mode == "exact" else repeat)
                path = Path(folder) / f"{name}-{mode}.h5"
                t_write, _ = _cpu(lambda r=res, p=path: navreach.write_result(r, p), repeat)
                t_read, back = _cpu(lambda p=path: navreach.read_result(p), repeat)
                assert back == res, "the file does not read back as written"
                goals = [f"write <= compute: {'met' if t_write <= t_compute else 'MISSED'}"]
                if name == "gap-robust" and mode == "float":
                    goals.append(f"read <= {READ_GOAL} s: {'met' if t_read <= READ_GOAL else 'MISSED'}")
                size = path.stat().st_size / 1e3
                print(f"{name:<20}{mode:<7}{t_compute:>8.3f} s{t_write:>8.3f} s{t_read:>8.3f} s{size:>7.0f} kB  {'; '.join(goals)}")


def _time(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _reference_inputs(result: navreach.ReachResult):
    """The problem as (H, h) arrays: the hopper from Section 4 by the reference's own
    builder, an affine scenario from its file's matrices."""
    sc = result.scenario
    if sc.hopper is not None:
        m = sc.hopper
        segs = tuple((seg.start, seg.end) for seg in m.obstacle)
        return ref.hopper_problem(
            m.apex_height, m.touchdown_height, m.stance_time, m.accel_limits, m.gravity, m.direction, segs, m.domain
        )
    a = sc.affine
    pair = lambda h: (np.array(h.A, float), np.array(h.b, float))  # noqa: E731
    return (np.array(a.A, float), np.array(a.B, float), np.array(a.c, float), pair(a.controls), pair(a.domain),
            [pair(g) for g in a.goal], [pair(o) for o in a.obstacles])


#: Scenarios computed with fewer steps than their max_steps in the bench, by both navreach and
#: the reference: the reference needs about 90 s for 3 steps of the double integrator, whose
#: R_k have several pieces each, and far longer for all 7.
BENCH_STEPS = {"double_integrator": 3}


#: The goals of the issue that defined courses: a three-stage course costs at most this many
#: times one obstacle in float, and exact mode finishes within this many seconds.
COURSE_GOAL_RATIO = 4.0
COURSE_GOAL_EXACT_SECONDS = 60.0


def _course_row(scenario: navreach.Scenario, args: argparse.Namespace) -> tuple:
    """A course next to its obstacles alone (CPU medians).

    One obstacle's time is the n-th part of building the course's problem (every
    obstacle's LBA sets) plus the mean over the stages of their one-obstacle recursions
    (:meth:`~navreach.problem.CourseProblem.stage_problem`: obstacle s+1 alone in the
    course's domain, with the same K).  Returns the times, the ratios to one obstacle and to
    n obstacles, and where the course's float time goes: building the stages, the coupled
    recursion, the one-obstacle recursions that the deadlock sets need (every stage but the
    last), and the rest (the winning and deadlock sets).
    """
    from navreach.geometry import EXACT, FLOAT
    from navreach.problem import build_course_problem
    from navreach.reach import reach_sets

    def one(arith, repeat):
        build, pb = _cpu(lambda: build_course_problem(scenario, arith), repeat)
        alone = [_cpu(lambda s=s: reach_sets(pb.stage_problem(s), scenario.max_steps), repeat)[0] for s in range(len(pb.stages))]
        return build, alone

    t_float, res = _cpu(lambda: navreach.compute_reach(scenario, "float"), args.repeat)
    t_exact, _ = _cpu(lambda: navreach.compute_reach(scenario, "exact"), args.repeat_slow)
    n = len(res.stages)
    build, alone = one(FLOAT, args.repeat)
    build_exact, alone_exact = one(EXACT, args.repeat_slow)
    one_float = build / n + statistics.mean(alone)
    one_exact = build_exact / n + statistics.mean(alone_exact)
    # The recursion's share, and that of the one-obstacle recursions of the deadlock sets
    # as the course runs them (sharing the course's pre-images), from the wall-clock step
    # times of the timed run's own clock.
    recursion = sum(res.sets.step_seconds) / res.seconds * t_float
    deadlock_problems = sum(sum(stage.sets.alone.step_seconds) for stage in res.stages) / res.seconds * t_float
    shares = {"build": build, "recursion": recursion, "deadlock problems": deadlock_problems}
    shares["rest"] = max(t_float - sum(shares.values()), 0.0)
    deadlock = " ".join(f"{stage.deadlock.volume():.4g}" for stage in res.stages)
    return scenario.name, n, res.sets.K, t_float, t_exact, one_float, one_exact, shares, deadlock


def _robust_row(scenario: navreach.Scenario, args: argparse.Namespace) -> tuple:
    """Robust float (median of --repeat runs) and exact (one run) next to the nominal sets."""
    t_float, res = _time(lambda: navreach.compute_reach(scenario, "float"), args.repeat)
    t_exact, _ = _time(lambda: navreach.compute_reach(scenario, "exact"), 1)
    t_nominal, _ = _time(lambda: navreach.compute_reach(scenario, "float", nominal=True), args.repeat)
    pieces = sum(len(E.pieces) for E in res.targets)
    return scenario.name, res.sets.K, t_float, t_exact, t_nominal, pieces


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", type=Path, default=sorted((HERE.parent / "scenarios").glob("*.yaml")))
    parser.add_argument("--repeat", type=int, default=7, help="runs of navreach float per scenario (median)")
    parser.add_argument("--repeat-slow", type=int, default=3, help="runs of exact mode per scenario (median)")
    parser.add_argument("--repeat-reference", type=int, default=1, help="runs of the reference per scenario")
    parser.add_argument(
        "--full-reference",
        action="store_true",
        help="also time the reference with its minimum-step partition (about 9 minutes for the gap)",
    )
    parser.add_argument("--repeat-scaling", type=int, default=5, help="runs per generated scenario (median)")
    parser.add_argument("--scaling-only", action="store_true", help="only the scaling table (generated scenarios)")
    parser.add_argument("--engine-only", action="store_true", help="only the tables of cost in K and of result files")
    args = parser.parse_args(argv)
    if args.scaling_only:
        _scaling_table(args.repeat_scaling)
        return 0
    if args.engine_only:
        _k_table(args.repeat_scaling, args.repeat_slow)
        _file_table(args.repeat_scaling)
        return 0

    cols = f"{'scenario':<18}{'K':>4}{'navreach float':>16}{'navreach exact':>16}{'polytope R_k':>14}{'ratio float':>13}{'ratio exact':>13}{'max area diff':>15}"
    print("navreach computes R_k and P_k; 'polytope R_k' is the reference computing the R_k only")
    print(cols)
    print("-" * len(cols))
    full_rows = []
    robust_rows = []
    course_rows = []
    for path in args.scenarios:
        scenario = navreach.load_scenario(path)
        if scenario.heights is not None:
            continue  # apex-height modes, with courses too: bench/heights.py
        if scenario.course is not None:
            course_rows.append(_course_row(scenario, args))
            continue
        if scenario.disturbance is not None:
            robust_rows.append(_robust_row(scenario, args))
            continue
        if path.stem in BENCH_STEPS:
            scenario = scenario.with_max_steps(BENCH_STEPS[path.stem])
        t_float, res = _time(lambda scenario=scenario: navreach.compute_reach(scenario, "float"), args.repeat)
        t_exact, _ = _time(lambda scenario=scenario: navreach.compute_reach(scenario, "exact"), args.repeat_slow)
        K = res.sets.K  # the reference has no fixed-point test: give it the same K
        inputs = _reference_inputs(res)
        t_ref, out = _time(lambda inputs=inputs, K=K: ref.compute_reference(*inputs, K, partition=False), args.repeat_reference)
        diff = max(abs(ref.region_volume(r) - ours.volume()) for r, ours in zip(out["R"], res.R))
        print(
            f"{scenario.name:<18}{K:>4}{t_float * 1e3:>13.1f} ms{t_exact * 1e3:>13.1f} ms{t_ref:>12.2f} s"
            f"{t_ref / t_float:>12.1f}x{t_ref / t_exact:>12.2f}x{diff:>15.2e}"
        )
        if args.full_reference:
            t_full, full = _time(lambda inputs=inputs, K=K: ref.compute_reference(*inputs, K), 1)
            pdiff = max(abs(ref.region_volume(p) - ours.volume()) for p, ours in zip(full["P"], res.P))
            full_rows.append((scenario.name, K, t_float, t_exact, t_full, pdiff))
    if full_rows:
        print("\nwith the reference computing R_k and P_k, as navreach does (one run):")
        for name, K, t_float, t_exact, t_full, pdiff in full_rows:
            print(
                f"{name:<18}{K:>4}{t_float * 1e3:>13.1f} ms{t_exact * 1e3:>13.1f} ms{t_full:>12.1f} s"
                f"{t_full / t_float:>12.0f}x{t_full / t_exact:>12.1f}x{pdiff:>15.2e}"
            )
    if robust_rows:
        print("\nrobust sets (the reference has none to compare with); 'nominal' is the same file with --nominal:")
        print(f"{'scenario':<18}{'K':>4}{'robust float':>16}{'robust exact':>16}{'nominal float':>16}{'E pieces':>10}")
        for name, K, t_float, t_exact, t_nominal, pieces in robust_rows:
            print(f"{name:<18}{K:>4}{t_float * 1e3:>13.1f} ms{t_exact:>14.2f} s{t_nominal * 1e3:>13.1f} ms{pieces:>10}")
    if course_rows:
        print("\nobstacle courses (the reference has none), CPU medians; 'one' is an obstacle alone (building")
        print("its sets and its one-obstacle recursion in the course's domain with the same K, the mean over")
        print("the stages); 'x one' is the course's time over one obstacle's, 'x n' over n obstacles':")
        cols = (f"{'scenario':<18}{'n':>3}{'K':>4}{'float':>10}{'one':>9}{'x one':>7}{'x n':>6}{'exact':>9}{'one':>8}"
                f"{'x one':>7}{'x n':>6}  deadlock area per stage")
        print(cols)
        print("-" * len(cols))
        for name, n, K, t_float, t_exact, one_float, one_exact, _, deadlock in course_rows:
            print(
                f"{name:<18}{n:>3}{K:>4}{t_float * 1e3:>7.0f} ms{one_float * 1e3:>6.0f} ms{t_float / one_float:>6.1f}x"
                f"{t_float / (n * one_float):>5.1f}x{t_exact:>7.2f} s{one_exact:>6.2f} s{t_exact / one_exact:>6.1f}x"
                f"{t_exact / (n * one_exact):>5.1f}x  {deadlock}"
            )
        print("where the float time goes (the coupled recursion from its own step times):")
        for name, _, _, t_float, *_, shares, _ in course_rows:
            print(f"  {name:<18}" + ", ".join(f"{key} {t * 1e3:.0f} ms ({t / t_float:.0%})" for key, t in shares.items()))
        for name, n, _, t_float, t_exact, one_float, *_ in course_rows:
            if n == 3:
                ok = "met" if t_float <= COURSE_GOAL_RATIO * one_float else "NOT met"
                print(f"goal for {name}: float within {COURSE_GOAL_RATIO:g}x one obstacle: {ok} ({t_float / one_float:.1f}x);"
                      f" exact within {COURSE_GOAL_EXACT_SECONDS:g} s: {'met' if t_exact <= COURSE_GOAL_EXACT_SECONDS else 'NOT met'} ({t_exact:.1f} s)")
    print("\nwall-clock medians; 'ratio' is the reference's time over navreach's; 'max area diff'")
    print("compares the areas of R_k (and P_k) computed by navreach and by the reference")
    _scaling_table(args.repeat_scaling)
    print("'ratio' here is navreach's time over GEOS's (lower is better)")
    _k_table(args.repeat_scaling, args.repeat_slow)
    _file_table(args.repeat_scaling)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
