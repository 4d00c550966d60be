"""navreach: exact reachable sets and reactive control for transitional legged maneuvers.

The package implements the discrete navigation problem of Duperret and Koditschek,
"Towards Reactive Control of Transitional Legged Robot Maneuvers": the sets ``R_k`` of
states that first complete a task in ``k`` steps, the minimum-step partition ``P_k``, and
the queries a controller needs; with a bounded apex-map error W, the robust sets ``C_k``
from which the task is done whatever the error; for an obstacle course (obstacles crossed
one after another), the sets of every stage and its deadlock set.  Math names (``A``,
``B``, ``R_k``, ``sigma``) follow the paper.

Typical use::

    import navreach
    scenario = navreach.load_scenario("scenarios/gap.yaml")
    result = navreach.compute_reach(scenario, arithmetic="exact")
    navreach.write_result(result, "gap.h5")
    print(navreach.query_states(result, [[-0.5, 0.3]]))
    print(navreach.robust_control(result, [-0.5, 0.3]).u)
    print(navreach.simulate(result, [-0.5, 0.3]).outcome)
    robust = navreach.compute_reach(navreach.load_scenario("scenarios/gap-robust.yaml"))
    print(navreach.simulate_trials(robust, [-0.5, 0.3], trials=100, noise="W").success_rate)
    course = navreach.compute_reach(navreach.load_scenario("scenarios/course-gap-hurdle.yaml"))
    print([stage.deadlock.volume() for stage in course.stages])

    navreach.run_sweep("scenarios/studies/gap-width.yaml", "gap-width.parquet")  # a design study
"""

from __future__ import annotations

import sys
import types
from typing import TYPE_CHECKING, Any

from ._version import __version__
from .lazyload import lazy_exports

#: Where each public name lives.  They are imported on first use (PEP 562), so that
#: ``navreach --help`` or ``navreach validate`` does not import cdd, h5py or scipy.
_EXPORTS = {
    "NavreachError": "errors",
    "ScenarioError": "errors",
    "GeometryError": "errors",
    "FormatError": "errors",
    "QueryError": "errors",
    "FirmwareError": "errors",
    "FLOAT": "geometry",
    "EXACT": "geometry",
    "Polytope": "geometry",
    "Union": "geometry",
    "AffineSystem": "geometry",
    "minkowski_sum": "geometry",
    "pontryagin_difference": "geometry",
    "UnsupportedError": "errors",
    "NavigationProblem": "problem",
    "build_problem": "problem",
    "CourseProblem": "problem",
    "build_course_problem": "problem",
    "CourseSets": "course",
    "course_sets": "course",
    "ReachSets": "reach",
    "StepReport": "reach",
    "reach_sets": "reach",
    "ReachResult": "result",
    "CourseResult": "result",
    "compute_reach": "result",
    "compute_course": "result",
    "Scenario": "scenario",
    "Obstacle": "scenario",
    "load_scenario": "scenario",
    "parse_scenario": "scenario",
    "read_result": "store",
    "verify_result": "store",
    "write_result": "store",
    "StateReport": "query",
    "query_states": "query",
    "ControlChoice": "control",
    "classify_states": "control",
    "control_relation": "control",
    "robust_control": "control",
    "boundary_distance": "control",
    "Run": "runs",
    "Stride": "runs",
    "TrialSummary": "runs",
    "read_run": "runs",
    "write_run": "runs",
    "write_summary": "runs",
    "simulate": "simulate",
    "simulate_trials": "simulate",
    "Study": "sweep",
    "load_study": "sweep",
    "run_sweep": "sweep_run",
    "trial_seed": "simulate",
    "export_sets": "export",
}

__all__ = ["__version__", *_EXPORTS]


class _Package(types.ModuleType):
    """The package module, so that ``navreach.simulate`` stays the function.

    Importing the submodule ``navreach.simulate`` sets the package's attribute of that name
    to the module; the function of the same name takes its place (as an eager
    ``from .simulate import simulate`` would).
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if isinstance(value, types.ModuleType) and _EXPORTS.get(name) == name:
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals(), __all__)


if TYPE_CHECKING:  # the same names, for type checkers and editors (re-exported through __all__)
    from .control import ControlChoice, boundary_distance, classify_states, control_relation, robust_control  # noqa: F401
    from .course import CourseSets, course_sets  # noqa: F401
    from .errors import FirmwareError, FormatError, GeometryError, NavreachError, QueryError, ScenarioError, UnsupportedError  # noqa: F401
    from .export import export_sets  # noqa: F401
    from .geometry import EXACT, FLOAT, AffineSystem, Polytope, Union, minkowski_sum, pontryagin_difference  # noqa: F401
    from .problem import CourseProblem, NavigationProblem, build_course_problem, build_problem  # noqa: F401
    from .query import StateReport, query_states  # noqa: F401
    from .reach import ReachSets, StepReport, reach_sets  # noqa: F401
    from .result import CourseResult, ReachResult, compute_course, compute_reach  # noqa: F401
    from .runs import Run, Stride, TrialSummary, read_run, write_run, write_summary  # noqa: F401
    from .scenario import Obstacle, Scenario, load_scenario, parse_scenario  # noqa: F401
    from .simulate import simulate, simulate_trials, trial_seed  # noqa: F401
    from .store import read_result, verify_result, write_result  # noqa: F401
    from .sweep import Study, load_study  # noqa: F401
    from .sweep_run import run_sweep  # noqa: F401
