"""Shared fixtures: a tiny hopper scenario and the hypothesis settings of the suite."""

from __future__ import annotations

import functools
import os
from collections.abc import Callable

import pytest
from hypothesis import HealthCheck, settings

from navreach.geometry import EXACT, FLOAT, Arithmetic
from navreach.problem import NavigationProblem, build_problem
from navreach.reach import ReachSets, reach_sets
from navreach.scenario import Scenario, parse_scenario

# "ci" keeps the whole geometry/hopper/reach suite well under a minute and a half on two
# cores; "thorough" is for a local hunt (HYPOTHESIS_PROFILE=thorough).
settings.register_profile(
    "ci",
    max_examples=30,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("thorough", max_examples=500, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


MODES = {"float": FLOAT, "exact": EXACT}


@functools.cache
def cached_problem(text: str, mode: str) -> NavigationProblem:
    """The navigation problem of scenario *text* in arithmetic *mode*, built once."""
    return build_problem(parse_scenario(text), MODES[mode])


@functools.cache
def cached_reach(text: str, mode: str, max_steps: int) -> ReachSets:
    """``reach_sets`` of scenario *text*, computed once per mode and step bound."""
    return reach_sets(cached_problem(text, mode), max_steps)


@pytest.fixture
def tiny_yaml() -> str:
    return TINY_YAML


@pytest.fixture
def tiny_scenario() -> Scenario:
    return parse_scenario(TINY_YAML)


@pytest.fixture(params=["float", "exact"])
def arith(request: pytest.FixtureRequest) -> Arithmetic:
    """Each arithmetic mode in turn."""
    return MODES[request.param]


@pytest.fixture
def problem_of() -> Callable[[str, str], NavigationProblem]:
    """``problem_of(yaml_text, "float" | "exact")``, cached across tests."""
    return cached_problem


@pytest.fixture
def reach_of() -> Callable[[str, str, int], ReachSets]:
    """``reach_of(yaml_text, "float" | "exact", max_steps)``, cached across tests."""
    return cached_reach


@pytest.fixture
def tiny_problem(arith: Arithmetic) -> NavigationProblem:
    """The tiny scenario's problem, in each arithmetic mode."""
    return cached_problem(TINY_YAML, arith.name)


@pytest.fixture
def tiny_reach(arith: Arithmetic) -> tuple[NavigationProblem, ReachSets]:
    """The tiny scenario's problem and its sets up to its ``max_steps``, in each mode."""
    scenario = parse_scenario(TINY_YAML)
    return cached_problem(TINY_YAML, arith.name), cached_reach(TINY_YAML, arith.name, scenario.max_steps)


# --------------------------------------------------------------------------------------
# Whole results (ReachResult) built from the cached sets, for the query and CLI tests.

from navreach import __version__  # noqa: E402
from navreach.result import ReachResult  # noqa: E402

from texts import TINY_YAML  # noqa: E402


@functools.cache
def cached_result(text: str, mode: str) -> ReachResult:
    """The ``ReachResult`` of scenario *text* up to its ``max_steps``, from the cached sets."""
    scenario = parse_scenario(text)
    sets = cached_reach(text, mode, scenario.max_steps)
    seconds = float(sum(sets.step_seconds))
    return ReachResult(scenario, mode, cached_problem(text, mode), sets, scenario.max_steps, seconds, __version__)


@pytest.fixture(scope="module")
def result_of() -> Callable[[str, str], ReachResult]:
    """``result_of(yaml_text, "float" | "exact")``: a ``ReachResult``, cached across tests."""
    return cached_result


@pytest.fixture(scope="module")
def tiny_results() -> dict[str, ReachResult]:
    """The tiny scenario's ``ReachResult`` in each mode, keyed ``"float"`` and ``"exact"``."""
    return {mode: cached_result(TINY_YAML, mode) for mode in MODES}


# --------------------------------------------------------------------------------------
# Obstacle courses (CourseResult), computed once per text, mode and step bound.

from navreach.result import CourseResult, compute_course  # noqa: E402


@functools.cache
def cached_course(text: str, mode: str, max_steps: int | None = None) -> CourseResult:
    """The ``CourseResult`` of the course scenario *text*, computed once."""
    return compute_course(parse_scenario(text), mode, max_steps)


@pytest.fixture(scope="session")
def course_of() -> Callable[..., CourseResult]:
    """``course_of(yaml_text, "float" | "exact"[, max_steps])``: a ``CourseResult``, cached."""
    return cached_course


@functools.cache
def cached_bundled(name: str, mode: str) -> object:
    """The result of the bundled scenario ``scenarios/<name>.yaml``, read from its file (a
    scanned course reads its scan beside it), computed once for the whole session."""
    from pathlib import Path

    from navreach import compute_reach, load_scenario

    return compute_reach(load_scenario(Path(__file__).resolve().parent.parent / "scenarios" / f"{name}.yaml"), mode)
@pytest.fixture(scope="session")
def sweep_small_rows(tmp_path_factory: pytest.TempPathFactory) -> list[dict]:
    """The rows of texts.SWEEP_SMALL on a local pool of two processes, read back from Parquet."""
    import yaml

    from navreach.sweep_run import run_sweep
    from navreach.sweep_table import read_sweep_table

    from texts import SWEEP_SMALL

    folder = tmp_path_factory.mktemp("sweep-small")
    (folder / "study.yaml").write_text(yaml.safe_dump(SWEEP_SMALL, sort_keys=False), encoding="utf-8")
    run_sweep(folder / "study.yaml", folder / "small.parquet", workers=2)
    return read_sweep_table(folder / "small.parquet")[1]


# --------------------------------------------------------------------------------------
# Apex-height modes (HeightResult): the bundled high hurdle, computed once.

from navreach.result import HeightResult  # noqa: E402

#: Steps of the high hurdle computed for the tests: its documented start needs 4.
HURDLE_HIGH_STEPS = 5


@functools.cache
def cached_heights(text: str, mode: str = "float", max_steps: int | None = None) -> HeightResult:
    """The ``HeightResult`` of the apex-height scenario *text*, computed once."""
    from navreach.result import compute_heights

    return compute_heights(parse_scenario(text), mode, max_steps)


@pytest.fixture(scope="session")
def hurdle_high() -> HeightResult:
    """``scenarios/hurdle-high.yaml`` up to K = 5 (float): its start takes 4 strides, rising
    from 0.65 m to 0.85 m for the leap."""
    from texts import bundled

    return cached_heights(bundled("hurdle-high"), "float", HURDLE_HIGH_STEPS)


@pytest.fixture(scope="session")
def hurdle_high_robust() -> HeightResult:
    """:func:`hurdle_high` robust to an apex error of 1 cm and 1 cm/s (the gap-robust W),
    up to the same K: the sets C^h_k that a comparison draws beside the nominal ones."""
    from texts import bundled

    text = bundled("hurdle-high") + "disturbance: {x: [-0.01, 0.01], xdot: [-0.01, 0.01]}\n"
    return cached_heights(text, "float", HURDLE_HIGH_STEPS)


@pytest.fixture(scope="session")
def hurdle_high_h5(hurdle_high: HeightResult, tmp_path_factory: pytest.TempPathFactory):
    """:func:`hurdle_high` written to a result file (``hurdle-high.h5``)."""
    from navreach.store import write_result

    path = tmp_path_factory.mktemp("hurdle-high") / "hurdle-high.h5"
    write_result(hurdle_high, path)
    return path


# -- a course with apex heights --------------------------------------------------------------

from navreach.result import CourseHeightResult  # noqa: E402

#: A course with apex heights: the paper's gap, then a hurdle at 0.62 m that the 0.65 m
#: apex clears only fast, with a second apex height 0.85 m.  From the start (-0.9, 1.0) at
#: 0.65 m navreach rises to 0.85 m, leaps the gap and then the hurdle in 3 strides; its
#: stage 0 has deadlock states at both heights (the gap crossed too fast for the hurdle).
COURSE_HIGH_YAML = """\
name: course-high-test
hopper: {apex_heights: [0.65, 0.85], touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]}
task:
  domain: {x: [-1.0, 3.0], xdot: [-1.5, 1.5]}
  max_steps: 3
  obstacles:
    - {name: gap, direction: 1, segments: [[[1.0, 0.32], [1.3, 0.32]]]}
    - {name: hurdle, direction: 1, segments: [[[2.0, 0.62], [2.1, 0.62]]]}
start: {x: -0.9, xdot: 1.0, height: 0.65}
"""


@functools.cache
def cached_course_heights(text: str, mode: str = "float", max_steps: int | None = None) -> CourseHeightResult:
    """The ``CourseHeightResult`` of the course-height scenario *text*, computed once."""
    from navreach.result import compute_course_heights

    return compute_course_heights(parse_scenario(text), mode, max_steps)


@pytest.fixture(scope="session")
def course_high() -> CourseHeightResult:
    """:data:`COURSE_HIGH_YAML` at K = 3 in float (about 0.2 s): 2 stages x 2 heights."""
    return cached_course_heights(COURSE_HIGH_YAML, "float")


@pytest.fixture(scope="session")
def course_high_exact() -> CourseHeightResult:
    """:data:`COURSE_HIGH_YAML` at K = 3 in exact arithmetic (about 0.6 s)."""
    return cached_course_heights(COURSE_HIGH_YAML, "exact")


@pytest.fixture(scope="session")
def course_high_h5(course_high: CourseHeightResult, tmp_path_factory: pytest.TempPathFactory):
    """:func:`course_high` written to a result file (``course-high.h5``)."""
    from navreach.store import write_result

    path = tmp_path_factory.mktemp("course-high") / "course-high.h5"
    write_result(course_high, path)
    return path


@pytest.fixture(scope="session")
def course_heights_of() -> Callable[..., CourseHeightResult]:
    """``course_heights_of(yaml_text, "float" | "exact"[, max_steps])``: a
    ``CourseHeightResult`` (robust when the text has a disturbance), cached."""
    return cached_course_heights


@pytest.fixture(scope="session")
def course_high_bundled() -> CourseHeightResult:
    """``scenarios/course-high.yaml`` at its own K = 6 (float, about 1.5 s): its start takes
    6 strides, which the course at the one apex height 0.65 m cannot do at all."""
    from texts import bundled

    return cached_course_heights(bundled("course-high"), "float")
