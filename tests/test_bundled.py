"""The bundled scenarios: exact and float agree, and a forward search confirms the sets.

The forward search never uses the backward recursion: from sample states it tries every
sequence of controls from a grid and stops at the first that reaches G while staying in
D and out of O u G.  Such a sequence is an admissible plan, so by Corollary 1 its length is
in J_q and ``min J_q`` from the sets can be no larger.  It knows nothing of disturbances,
so for a robust scenario it checks the scenario's nominal sets (``--nominal``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from conftest import cached_bundled
from navreach import compute_reach, load_scenario
from navreach.tolerances import AGREEMENT_TOL
from test_reach import NEAR, boundary_distance, forward_search, min_steps, sample_states, task_of

#: The one-obstacle and affine scenarios; the bundled courses are tested in test_course.py,
#: the apex-height modes in test_heights.py.
SCENARIOS = [p for p in sorted((Path(__file__).resolve().parent.parent / "scenarios").glob("*.yaml")) if load_scenario(p).course is None and load_scenario(p).heights is None]
NAMES = [p.stem for p in SCENARIOS]
#: Pieces and area of every set per k of the bundled scenarios, pinned by tools/pin_pieces.py.
PINNED = json.loads((Path(__file__).resolve().parent / "fixtures" / "bundled-pieces.json").read_text(encoding="utf-8"))
#: The areas may move by float rounding only: the sets stay the same.
PINNED_AREA_TOL = 1e-12

@pytest.fixture(scope="module")
def results() -> dict:
    cache: dict = {}

    def get(name: str, mode: str, max_steps: int | None = None, nominal: bool = False):
        key = (name, mode, max_steps, nominal)
        if key not in cache:
            path = next(p for p in SCENARIOS if p.stem == name)
            cache[key] = compute_reach(load_scenario(path), mode, max_steps=max_steps, nominal=nominal)
        return cache[key]

    return get


def test_a_robust_scenario_is_bundled() -> None:
    assert any(load_scenario(p).disturbance is not None for p in SCENARIOS)


@pytest.mark.parametrize("name", NAMES)
def test_exact_and_float_agree_on_the_bundled_scenario(name, results) -> None:
    robust = load_scenario(next(p for p in SCENARIOS if p.stem == name)).disturbance is not None
    f, e = results(name, "float"), results(name, "exact")
    assert f.robust == e.robust == robust
    assert f.sets.K == e.sets.K and f.sets.fixed_point == e.sets.fixed_point
    for Rf, Re in zip(f.R + f.P + list(f.targets), e.R + e.P + list(e.targets)):
        assert Rf.volume() == pytest.approx(Re.volume(), abs=1e-9)
    task = task_of(f.scenario.text)
    # Around every piece of R_k; a robust result's C_k nest, so its partition suffices.
    X = sample_states(task, f.P if robust else f.R, 300, seed=3)
    far = boundary_distance(f.R + e.R + [f.problem.goal, f.problem.obstacle], X) > AGREEMENT_TOL
    assert far.mean() > 0.9
    X = X[far]
    assert min_steps(f.R, X).tolist() == min_steps(e.R, X).tolist()
    assert (min_steps(f.R, X) >= 1).sum() > 30


@pytest.mark.parametrize("name", NAMES)
def test_forward_search_never_beats_the_sets(name, results) -> None:
    """A grid plan of k steps from q means q in R_k, and so min J_q <= k."""
    K = 5  # the R_k for k <= 5 do not depend on max_steps; the search tree stays small
    res = results(name, "float", K, nominal=True)
    task = task_of(res.scenario.text)
    controls = np.linspace(task.u_lo, task.u_hi, 5)
    X = sample_states(task, res.R, 60, seed=11)
    X = X[boundary_distance(res.R, X) > NEAR]
    found = 0
    for q in X:
        k_grid = forward_search(task, q, controls, res.sets.K)
        if k_grid is None:
            continue
        found += 1
        assert res.R[k_grid].contains_points(q[None, :])[0], (q, k_grid)
        assert 1 <= min_steps(res.R, q[None, :])[0] <= k_grid
    assert found >= 10


@pytest.mark.parametrize("mode", ["float", "exact"])
@pytest.mark.parametrize("name", NAMES)
def test_piece_counts_never_grow_and_the_sets_stay(name, mode, results) -> None:
    """The counts are the firmware's table sizes: merging may make them smaller, never larger."""
    res = results(name, mode)
    families = {"R": res.R, "P": res.P, "G": [res.problem.goal], "O": [res.problem.obstacle]}
    if res.sets.E is not None:
        families["E"] = res.sets.E
    assert {f"{name}/{mode}/{f}" for f in families} == {key for key in PINNED if key.startswith(f"{name}/{mode}/")}
    for family, sets in families.items():
        pinned = PINNED[f"{name}/{mode}/{family}"]
        assert len(sets) == len(pinned), family
        for k, (U, (pieces, area)) in enumerate(zip(sets, pinned)):
            assert len(U) <= pieces, f"{family}_{k} has {len(U)} pieces, {pieces} pinned"
            assert U.volume() == pytest.approx(area, abs=PINNED_AREA_TOL), f"{family}_{k}"


# -- the bundled obstacle courses ---------------------------------------------------------

#: The bundled obstacle courses at one apex height (their recursion is tested in
#: test_course.py; courses with apex heights in test_courseheights.py).
COURSES = [
    p.stem
    for p in sorted((Path(__file__).resolve().parent.parent / "scenarios").glob("*.yaml"))
    if load_scenario(p).course is not None and load_scenario(p).heights is None
]


@pytest.fixture(scope="module")
def courses() -> dict:
    return cached_bundled


def _stage_families(stage) -> dict[str, list]:
    return {"R": stage.R, "P": stage.P, "G": [stage.goal], "A": [stage.avoid], "L": [stage.leap], "DL": [stage.deadlock]}


def test_the_three_obstacle_course_is_bundled() -> None:
    assert "course-three" in COURSES and "course-gap-hurdle" in COURSES
    scenario = load_scenario(Path(__file__).resolve().parent.parent / "scenarios" / "course-three.yaml")
    assert [ob.name for ob in scenario.course] == ["gap", "ledge", "hurdle"]
    terrain = np.asarray(scenario.hopper.terrain)
    # The terrain steps up 0.15 m at the ledge's face, and the hurdle stands on the ledge.
    assert terrain[:, 1].max() == pytest.approx(0.25) and terrain[-1, 1] == pytest.approx(0.15)


@pytest.mark.parametrize("mode", ["float", "exact"])
@pytest.mark.parametrize("name", COURSES)
def test_course_piece_counts_never_grow_and_the_sets_stay(name, mode, courses) -> None:
    res = courses(name, mode)
    keys = {key for key in PINNED if key.startswith(f"{name}/{mode}/")}
    assert keys == {f"{name}/{mode}/s{stage.index}/{f}" for stage in res.stages for f in _stage_families(stage)}
    for stage in res.stages:
        for family, sets in _stage_families(stage).items():
            pinned = PINNED[f"{name}/{mode}/s{stage.index}/{family}"]
            assert len(sets) == len(pinned), family
            for k, (U, (pieces, area)) in enumerate(zip(sets, pinned)):
                assert len(U) <= pieces, f"stage {stage.index}: {family}_{k} has {len(U)} pieces, {pieces} pinned"
                assert U.volume() == pytest.approx(area, abs=PINNED_AREA_TOL), f"stage {stage.index}: {family}_{k}"


def test_the_three_obstacle_course_has_deadlocks_before_the_ledge_and_the_hurdle(courses) -> None:
    f, e = courses("course-three", "float"), courses("course-three", "exact")
    assert (f.sets.K, f.sets.fixed_point) == (e.sets.K, e.sets.fixed_point) == (20, False)
    for sf, se in zip(f.stages, e.stages):
        for a, b in zip(sf.R + sf.P + [sf.deadlock, sf.won], se.R + se.P + [se.deadlock, se.won]):
            assert a.volume() == pytest.approx(b.volume(), abs=1e-9)
    areas = [stage.deadlock.volume() for stage in f.stages]
    assert areas[0] > 0.1 and areas[1] > 0.05 and areas[2] == 0.0
    # The documented start takes 9 strides to the end of the course.
    start = np.array([[-0.5, 0.3]])
    assert min(k for k, R in enumerate(f.stages[0].R) if R.contains_points(start)[0]) == 9
