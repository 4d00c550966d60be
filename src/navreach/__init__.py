"""navreach: exact reachable sets and reactive control for transitional legged maneuvers.

The package implements the discrete navigation problem of Duperret and Koditschek,
"Towards Reactive Control of Transitional Legged Robot Maneuvers": the sets ``R_k`` of
states that first complete a task in ``k`` steps, the minimum-step partition ``P_k``, and
the queries a controller needs; with a bounded apex-map error W, the robust sets ``C_k``
from which the task is done whatever the error.  Math names (``A``, ``B``, ``R_k``, ``sigma``) follow the
paper.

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
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import FormatError, GeometryError, NavreachError, QueryError, ScenarioError
from .geometry import EXACT, FLOAT, AffineSystem, Polytope, Union, minkowski_sum, pontryagin_difference
from .problem import NavigationProblem, build_problem
from .reach import ReachSets, StepReport, reach_sets
from .result import ReachResult, compute_reach
from .scenario import Scenario, load_scenario, parse_scenario
from .store import read_result, write_result
from .query import StateReport, query_states
from .control import ControlChoice, boundary_distance, control_relation, robust_control
from .runs import Run, Stride, TrialSummary, write_run, write_summary
from .simulate import simulate, simulate_trials, trial_seed

__all__ = [
    "__version__",
    "NavreachError",
    "ScenarioError",
    "GeometryError",
    "FormatError",
    "QueryError",
    "FLOAT",
    "EXACT",
    "Polytope",
    "Union",
    "AffineSystem",
    "minkowski_sum",
    "pontryagin_difference",
    "NavigationProblem",
    "build_problem",
    "ReachSets",
    "StepReport",
    "reach_sets",
    "ReachResult",
    "compute_reach",
    "Scenario",
    "load_scenario",
    "parse_scenario",
    "read_result",
    "write_result",
    "StateReport",
    "query_states",
    "ControlChoice",
    "control_relation",
    "robust_control",
    "boundary_distance",
    "Run",
    "Stride",
    "simulate",
    "write_run",
    "TrialSummary",
    "simulate_trials",
    "trial_seed",
    "write_summary",
]
