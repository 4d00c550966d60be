"""Computing a scenario end to end: the :class:`ReachResult` every other command reads."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .geometry import arithmetic as _arithmetic
from .problem import NavigationProblem, build_problem
from .reach import ReachSets, StepReport, reach_sets
from .scenario import Scenario

__all__ = ["ReachResult", "compute_reach"]


@dataclass(eq=True)
class ReachResult:
    """Everything computed for one scenario, with its provenance.

    Attributes
    ----------
    scenario
        The validated scenario (its text and SHA-256 are the provenance).
    arithmetic
        ``"float"`` or ``"exact"``.
    problem
        The discrete navigation problem: f, U, D, G and O.
    sets
        ``R_0 .. R_K`` and ``P_0 .. P_K``, and whether a fixed point was reached.
    max_steps
        The K that was asked for (the recursion may have stopped earlier).
    seconds
        Wall-clock time of the computation.
    navreach_version
        The navreach version that computed it.
    cache
        What readers derive from the sets once and reuse (the stacked halfspace rows of
        each set for :func:`navreach.control.classify_states`, the boundary segments of
        :func:`navreach.control.boundary_segments`), keyed by its reader.  Not part of the
        result's identity: it is neither compared nor stored.
    """

    scenario: Scenario
    arithmetic: str
    problem: NavigationProblem
    sets: ReachSets
    max_steps: int
    seconds: float
    navreach_version: str
    cache: dict[Any, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def R(self):
        return self.sets.R

    @property
    def P(self):
        return self.sets.P

    @property
    def robust(self) -> bool:
        """Whether the sets are robust to the disturbance W of the problem."""
        return self.sets.robust

    @property
    def targets(self):
        """``targets[j]``: the set f(q, u) must land in from a state whose steps are ``j + 1``.

        Nominal: ``R_j`` (Theorem 1's relation ``U_{q,k}`` asks for ``f(q, u) in R_{k-1}``).
        Robust: ``E_j = C_j (-) W``, so that ``f(q, u) + w`` lies in ``C_j`` for every w.
        """
        return self.sets.E if self.sets.E is not None else self.sets.R


def compute_reach(
    scenario: Scenario,
    arithmetic: str = "float",
    max_steps: int | None = None,
    progress: Callable[[StepReport], None] | None = None,
    nominal: bool = False,
) -> ReachResult:
    """Build the discrete navigation problem of *scenario* and compute its sets.

    Parameters
    ----------
    scenario
        A scenario from :func:`navreach.load_scenario`.
    arithmetic
        ``"float"`` (double precision with the tolerances of :mod:`navreach.tolerances`)
        or ``"exact"`` (GMP rationals).
    max_steps
        Overrides the scenario's ``max_steps`` (K) when given.
    progress
        Called after each step with a :class:`~navreach.reach.StepReport`.
    nominal
        Ignore the scenario's ``disturbance`` and compute the nominal sets (to compare
        them with the robust ones).  Without a disturbance the sets are nominal anyway.
    """
    from ._version import __version__

    if max_steps is not None:
        scenario = scenario.with_max_steps(max_steps)
    arith = _arithmetic(arithmetic)
    t0 = time.perf_counter()
    problem: NavigationProblem = build_problem(scenario, arith)
    if nominal:
        problem = dataclasses.replace(problem, disturbance=None)
    sets: ReachSets = reach_sets(problem, scenario.max_steps, progress)
    return ReachResult(scenario, arith.name, problem, sets, scenario.max_steps, time.perf_counter() - t0, __version__)
