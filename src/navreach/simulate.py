"""Closed-loop runs, apex to apex: a policy picks u each stride and the apex map moves on.

The map is the discrete system of the result, ``q+ = A q + B u + c`` (Equation 2 for the
hopper), evaluated in double precision.  Optional noise on each new apex state,
``q+ = f(q, u) + w``, models the imperfect anchoring of the apex map seen in Figures 4
and 5 of the paper, and lets a user try the robust sets (a scenario's ``disturbance``
key, see :mod:`navreach.reach`) against the disturbance they were computed for.

Policies:

``navreach``
    The robust choice of :func:`navreach.control.choose_control`: the control of the
    relation that keeps f(q, u) farthest inside ``result.targets[k-1]`` (R_{k-1}, or for
    a robust result ``E_{k-1} = C_{k-1} (-) W``, so that the margin is beyond W).
``max-accel``, ``max-decel``
    The largest or smallest control of U every stride, whatever the state (the paper's
    comparison in Figures 1 and 6); scalar controls only.
``relation-random``
    A control drawn at random from Theorem 1's relation ``U_{q,k}`` every stride (an
    interval chosen with probability proportional to its length, then a uniform point in
    it; for vector controls a random convex combination of the vertices of a randomly
    chosen polytope), so that a user can see that every choice in the relation succeeds.
    Draws whose next state would lie within ``RELATION_INSET`` of the boundary of
    ``result.targets[k-1]`` are drawn again (up to 64 draws a stride, then the robust
    choice is taken): in exact arithmetic every control of the relation would do, but in
    floating point a state pushed into the rounding layer of the sets stride after stride
    (which a random choice does, a factor at a time, in the narrow funnels of the hopper)
    can end up outside them.  See :mod:`navreach.tolerances`.

Noise sets (the ``noise`` argument, ``--noise``):

half-widths ``(a_1, .., a_n)``
    The box ``[-a_1, a_1] x .. x [-a_n, a_n]`` (``--noise SX,SXDOT``).  All zero is no
    noise.
``"W"``
    The scenario's disturbance set W (its ``disturbance`` key, read from
    ``result.scenario.disturbance``, so that a nominal result computed with ``--nominal``
    can be tried against the W of its robust twin).  A scenario without the key is an
    error.

Noise modes (``noise_mode``, ``--noise-mode``), each stride after the map:

``uniform``
    A uniform point of the noise set.  For half-widths every component is an independent
    uniform number in ``[-a_i, a_i]``.  For W: a uniform point of W by rejection from its
    bounding box.  A W that is flat (thinner than ``INTERIOR_TOL``, the sliver rule of
    :mod:`navreach.tolerances`, in some direction: a point, a segment, a polygon in
    3-D) is sampled uniformly in its affine hull instead, where it has an interior; the
    samples are then within ``INTERIOR_TOL`` of W.
``vertices``
    A vertex of the noise set, each with the same probability (the box has ``2^n``
    corners, fewer where a half-width is 0).
``adversarial``
    The vertex that puts the next state deepest outside, or nearest to the boundary of,
    the set it must stay in to finish in time: from a state with ``min J_q = k`` that is
    ``result.R[k-1]`` (``R_{k-1}`` of a nominal result, the cumulative ``C_{k-1}`` of a
    robust one; not ``targets``), measured by the signed distance of
    :func:`navreach.control.boundary_distance` with ``sets="R"`` (exact for planar
    states, a lower bound by pieces otherwise).  Ties go to the first vertex in
    lexicographic order.  Where that set is convex its signed distance is concave, so
    its smallest value over the noise set is at a vertex and the adversary is the worst
    case; for a union (the hopper's sets) it is the worst vertex, which need not be the
    worst point of the noise set.  From a lost state (no k; only the constant policies
    go on there) it takes a uniformly drawn vertex, as ``vertices`` does.  With a
    deterministic policy every run from one start is then the same.

Seeds: one ``numpy`` generator per run, seeded with *seed*, draws the noise and the
``relation-random`` controls, so that a run repeats.  :func:`simulate_trials` gives trial
``i`` the generator of ``numpy.random.SeedSequence(seed).spawn(N)[i]``, which does not
depend on N: trial i is the same run whatever the number of trials, and
``simulate(..., seed=trial_seed(seed, i))`` repeats it alone.  A run records its noise,
noise mode and seed (for a trial, the seed and the trial's index), and the name and
SHA-256 of its scenario: :mod:`navreach.runs` owns the :class:`Run` and its file.

Outcomes: each stride the current apex state is classified (:func:`navreach.control.classify_state`)
and the run stops with ``goal`` (in G), ``obstacle`` (in O) or ``outside`` (not in D).  A
``lost`` state (in D but in none of G, O, R_1 .. R_K) stops the set-based policies
(``navreach``, ``relation-random``) with ``lost``: Theorem 1 allows any u there, but the
task cannot be completed within K steps.  The constant policies do not look at the sets
and go on through lost states.  A run that reaches the stride limit ends with
``max-strides``.

Obstacle courses: a run keeps the stage of its apex state (the start's is *stage*, or
the scenario's ``start.stage``, else 0) and classifies each state in its stage
(:func:`navreach.control.classify_course_states`).  The stage goes up by one after the
stride from a leap state (for ``navreach`` and ``relation-random``: when the relation's
target is the next stage's, :func:`navreach.control.course_relation`).  ``goal`` is the
last stage's leap set, ``obstacle`` is ``A_s`` (the run records which obstacle,
:attr:`navreach.runs.Run.hit`), and the set policies stop with ``lost`` in a deadlock
state too (J is empty there).  The adversary measures the next state against the next
stage's ``R_{k-1}`` after a leap.

Apex-height modes (a :class:`~navreach.result.HeightResult`): a run keeps the apex height
of its apex state (the start's is *height*, else the scenario's ``start.height``, else the
lowest) and classifies each state in its height's sets
(:func:`navreach.heightcontrol.classify_height_states`).  Each stride ``navreach`` picks u
and the next height by :func:`navreach.heightcontrol.choose_height_control` (the largest
margin over every allowed next height), ``relation-random`` a next height of the relation
at random (with probability proportional to the length of its controls) and then a
control of it as above, and the constant policies keep the current height.  The stride
is the map between the two heights (:func:`navreach.hopper.apex_map_between`), and the
run records the apex height of every state (:attr:`navreach.runs.Stride.height`).  Noise
is added to ``(x, xdot)`` as for one height; the adversary measures the next state
against ``R^{h'}_{k-1}`` of the next height.

Courses with apex heights (a :class:`~navreach.result.CourseHeightResult`): the mode is
the pair (stage, height), and a run is both of the above at once.  Each state is
classified in the course at its height (:func:`navreach.courseheightcontrol.classify_course_height_states`);
``navreach`` takes u, the next height and the next stage from
:func:`navreach.courseheightcontrol.choose_course_height_control` (the relation of
:func:`~navreach.courseheightcontrol.course_height_relation`, retried into the other
stage's targets on the rounding boundary of ``L_s`` as for a course), ``relation-random``
draws a next height and a control of it as for heights, and the constant policies keep
the height and leap as for a course.  The start is in the stage given (else
``start.stage``, else 0) at the height given (else ``start.height``, else the lowest).

Monte Carlo (:func:`simulate_trials`, ``--trials N``): N runs from one start under the
same noise, summarized by a :class:`TrialSummary`: the count of every outcome, the
success rate (the fraction that reach G), the strides of the successful runs and the
worst margin, the smallest margin of the ``navreach`` choice over every stride of every
run (in the scenario's metric; negative only where a state lies in a set within the
float tolerance alone, see :mod:`navreach.control`).  From a state of a robust result's
``C_k`` every run of ``navreach`` under noise in W reaches G within k strides, whatever
the mode; a nominal result promises nothing under noise.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from itertools import product
from typing import Any

import numpy as np

from .choices import NoiseMode, Outcome, Policy, choice_values
from .control import (
    ControlChoice,
    boundary_distance,
    choose_control,
    choose_course_control,
    classify_course_states,
    classify_states,
    control_relation,
    course_boundary_distance,
    course_relation,
    course_stages,
    course_target_distance,
)
from .courseheightcontrol import (
    choose_course_height_control,
    classify_course_height_states,
    course_height_relation,
    course_view,
    stride_view,
)
from .errors import QueryError
from .geometry import FLOAT, AffineSystem, Polytope
from .heightcontrol import choose_height_control, classify_height_states, height_index, height_relation, mode_view
from .limits import MAX_SEED, MAX_STRIDES, MAX_TRIALS
from .problem import CourseHeightProblem, HeightProblem
from .result import CourseHeightResult, CourseResult, HeightResult, ReachResult
from .runs import Run, Stride, TrialSummary
from .tolerances import INTERIOR_TOL, RELATION_INSET
from .vectors import Flaw, VectorFlaw, parse_vector

__all__ = [
    "simulate",
    "simulate_trials",
    "trial_seed",
    "POLICIES",
    "OUTCOMES",
    "NOISE_MODES",
]

#: The policies :func:`simulate` knows.
POLICIES = choice_values(Policy)

#: The ways a run can end.
OUTCOMES = choice_values(Outcome)

#: How the noise of each stride is drawn from the noise set (see the module docstring).
NOISE_MODES = choice_values(NoiseMode)

#: Trials run in lockstep at a time by :func:`simulate_trials` (their states are classified
#: together each stride); more are run batch after batch, so memory stays bounded.
TRIAL_BATCH = 256

#: Policies that read the sets, and stop in a lost state.
_SET_POLICIES = ("navreach", "relation-random")


def simulate(
    result: ReachResult | CourseResult | HeightResult | CourseHeightResult,
    start: Sequence[float],
    policy: str = "navreach",
    steps: int | None = None,
    noise: Sequence[float] | str | None = None,
    seed: int | np.random.SeedSequence = 0,
    on_stride: Callable[[Stride], None] | None = None,
    noise_mode: str = "uniform",
    stage: int | None = None,
    height: float | None = None,
) -> Run:
    """Run the closed loop from *start* until an outcome (see the module docstring).

    Parameters
    ----------
    result
        The computed sets and the system.
    start
        The start apex state, one number per state component.
    policy
        One of :data:`POLICIES`.
    steps
        The largest number of strides; default ``K + 10``.
    noise
        The noise set added to each new apex state: half-widths, one per state component
        (the box ``[-noise_i, noise_i]``), or ``"W"`` for the scenario's disturbance set.
        None for none.
    seed
        Seeds the noise and the ``relation-random`` draws, so that runs repeat: an
        integer, or a ``numpy.random.SeedSequence`` (:func:`trial_seed` gives that of one
        trial of :func:`simulate_trials`).
    on_stride
        Called with each :class:`Stride` as soon as it is known (its ``u`` filled in).
    noise_mode
        One of :data:`NOISE_MODES`: how each stride's noise is drawn from the noise set.
    stage
        For an obstacle course, the stage of the start state (default: the scenario's
        ``start.stage``, else 0); the run goes through the rest of the course (see
        :mod:`navreach.simulate`).  A one-obstacle result has the one stage 0.
    height
        For apex-height modes, the apex height of the start state (m), one of the
        result's (default: the scenario's ``start.height``, else the lowest).  Only for
        results with apex-height modes.

    Returns
    -------
    Run
        The run, which records the scenario's name and SHA-256, the noise, the noise mode
        and the seed (see :mod:`navreach.runs`): an integer seed as it is, the seed of
        ``trial_seed(s, i)`` as seed ``s`` and trial ``i``, any other ``SeedSequence``
        as None.

    Raises
    ------
    QueryError
        For a start or noise with the wrong number of components or a non-finite one, a
        negative noise, noise ``"W"`` for a scenario without a disturbance, an unknown
        policy or noise mode, a noise mode other than ``uniform`` without noise, a
        constant policy with a vector control, a negative stride limit or a seed that is
        not an integer >= 0; a start height that is not one of the result's apex heights,
        or one given to a result without apex-height modes.
    """
    if not isinstance(seed, np.random.SeedSequence):
        _check_seed(seed)
    loop = _ClosedLoop(result, start, policy, steps, noise, noise_mode, stage, height)
    return loop.run(np.random.default_rng(seed), _recorded_seed(seed), on_stride)


def simulate_trials(
    result: ReachResult | CourseResult | HeightResult | CourseHeightResult,
    start: Sequence[float],
    policy: str = "navreach",
    trials: int = 100,
    steps: int | None = None,
    noise: Sequence[float] | str | None = None,
    seed: int = 0,
    noise_mode: str = "uniform",
    on_trial: Callable[[int, Run], None] | None = None,
    stage: int | None = None,
    height: float | None = None,
) -> TrialSummary:
    """Monte Carlo: *trials* closed-loop runs from *start*, summarized.

    Trial ``i`` runs :func:`simulate` with the generator of ``trial_seed(seed, i)``, so it
    is the same run whatever *trials* is (see the module docstring).

    Parameters
    ----------
    result, start, policy, steps, noise, noise_mode, stage, height
        As for :func:`simulate`.
    trials
        N, the number of runs (at least 1).
    seed
        The integer the trials' seeds are spawned from.
    on_trial
        Called with the trial's index and its :class:`Run` after each trial (a progress
        bar).

    Raises
    ------
    QueryError
        As :func:`simulate` does, and for a number of trials that is not an integer >= 1.
    """
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or not 1 <= trials <= MAX_TRIALS:
        raise QueryError(f"the number of trials must be an integer from 1 to {MAX_TRIALS:,}, got {trials!r}")
    _check_seed(seed)
    loop = _ClosedLoop(result, start, policy, steps, noise, noise_mode, stage, height)
    outcomes: list[str] = []
    hits: list[str | None] = []
    strides: list[int] = []
    worst: float | None = None
    children = np.random.SeedSequence(seed).spawn(int(trials))
    done = 0

    def finished(i: int, run: Run) -> None:
        nonlocal done
        done += 1
        if on_trial is not None:
            on_trial(done - 1, run)

    # In batches, so that memory stays bounded whatever the number of trials.
    for first in range(0, int(trials), TRIAL_BATCH):
        batch = range(first, min(first + TRIAL_BATCH, int(trials)))
        rngs = [np.random.default_rng(children[i]) for i in batch]
        for run in loop.run_many(rngs, [(int(seed), i) for i in batch], on_run=finished):
            outcomes.append(run.outcome)
            hits.append(run.hit)
            strides.append(run.strides)
            margins = [s.margin for s in run.records if s.margin is not None]
            if margins:
                worst = min(margins) if worst is None else min(worst, min(margins))
    return TrialSummary(
        policy=policy,
        sets="robust" if result.robust else "nominal",
        start=tuple(float(v) for v in loop.start),
        steps=loop.limit,
        noise=loop.noise_spec,
        noise_mode=noise_mode,
        seed=int(seed),
        outcomes=tuple(outcomes),
        strides=tuple(strides),
        worst_margin=worst,
        scenario=result.scenario.name,
        scenario_sha256=result.scenario.sha256,
        hits=tuple(hits),
        start_stage=loop.start_stage,
        start_height=loop.height_of(loop.start_mode),
    )


def trial_seed(seed: int, i: int) -> np.random.SeedSequence:
    """The seed of trial *i* of ``simulate_trials(..., seed=seed)``: ``SeedSequence(seed).spawn(N)[i]``."""
    _check_seed(seed)
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or i < 0:
        raise QueryError(f"a trial index is an integer >= 0, got {i!r}")
    return np.random.SeedSequence(seed, spawn_key=(int(i),))


#: The entropy pool of a default ``numpy.random.SeedSequence``: one of another size draws
#: other numbers from the same entropy, and is not recorded.
_POOL_SIZE = np.random.SeedSequence(0).pool_size


def _recorded_seed(seed: int | np.random.SeedSequence) -> tuple[int | None, int | None]:
    """``(seed, trial)`` as a run records *seed* (see :func:`simulate`)."""
    if not isinstance(seed, np.random.SeedSequence):
        return int(seed), None
    key = tuple(seed.spawn_key)
    if isinstance(seed.entropy, (int, np.integer)) and len(key) <= 1 and seed.pool_size == _POOL_SIZE:
        return int(seed.entropy), (int(key[0]) if key else None)
    return None, None


def _check_seed(seed: Any) -> None:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= MAX_SEED:
        raise QueryError(f"the seed must be an integer from 0 to 2^64 - 1, got {seed!r}")


class _ClosedLoop:
    """The validated arguments of a run, and the loop itself (shared by every trial)."""

    def __init__(
        self,
        result: ReachResult | CourseResult | HeightResult | CourseHeightResult,
        start: Sequence[float],
        policy: str,
        steps: int | None,
        noise: Sequence[float] | str | None,
        noise_mode: str,
        stage: int | None = None,
        height: float | None = None,
    ) -> None:
        pb = result.problem
        n = pb.domain.dim
        names = " ".join(result.scenario.state_names)
        self.result = result
        self.course = result if isinstance(result, CourseResult) else None
        self.heights = result if isinstance(result, HeightResult) else None
        # A course with apex heights: the mode is (stage, height), each stage a course at
        # every height (course_view) and each stride a one-height view (stride_view).
        self.course_heights = result if isinstance(result, CourseHeightResult) else None
        staged = self.course if self.course is not None else (course_view(self.course_heights, 0) if self.course_heights is not None else None)
        self.stage_count = 1 if staged is None else len(staged.stages)
        self.obstacle_names = () if staged is None else tuple(stage.name for stage in staged.stages)
        moded = self.heights if self.heights is not None else self.course_heights
        self.mode_heights = None if moded is None else tuple(float(y) for y in moded.heights)
        self.start = _vector(start, n, f"a start state has {n} numbers ({names})", "start state components must be finite numbers")
        if stage is None:
            stage = result.scenario.start_stage if result.scenario.start is not None and list(self.start) == list(result.scenario.start) else 0
        if staged is not None:
            self.start_stage = int(course_stages(staged, stage, 1)[0])
        elif isinstance(stage, bool) or stage != 0:
            raise QueryError(f"scenario {result.scenario.name!r} has one obstacle: its only stage is 0, got stage {stage!r}")
        else:
            self.start_stage = 0
        self.start_mode = 0
        if moded is not None:
            hopper = result.scenario.hopper
            given = height if height is not None else (hopper.start_height if hopper is not None and hopper.start_height is not None else moded.heights[0])
            self.start_mode = height_index(moded, given)  # type: ignore[arg-type]  # it reads .heights only
        elif height is not None:
            raise QueryError(f"a start apex height is for results with apex-height modes (hopper.apex_heights); scenario {result.scenario.name!r} has the one apex height")
        self.noise_spec, self.noise = _noise_set(result, noise)
        if policy not in POLICIES:
            raise QueryError(f"unknown policy {policy!r}; expected one of: {', '.join(POLICIES)}")
        if noise_mode not in NOISE_MODES:
            raise QueryError(f"unknown noise mode {noise_mode!r}; expected one of: {', '.join(NOISE_MODES)}")
        if noise_mode != "uniform" and noise is None:
            raise QueryError(f"noise mode {noise_mode} needs noise (half-widths or W)")
        if policy in ("max-accel", "max-decel") and pb.controls.dim != 1:
            raise QueryError(f"policy {policy} needs a scalar control; this scenario has {pb.controls.dim}")
        self.limit = result.sets.K + 10 if steps is None else steps
        if self.limit > MAX_STRIDES:
            raise QueryError(f"the stride limit must be at most {MAX_STRIDES:,}, got {self.limit}")
        if self.limit < 0:
            raise QueryError(f"the stride limit must be >= 0, got {self.limit}")
        self.policy = policy
        self.noise_mode = noise_mode
        # The float map of each stride: (h, h') -> f_{h,h'} with apex-height modes, else
        # the one system under (0, 0).
        self.systems: dict[tuple[int, int], AffineSystem] = {}
        if moded is not None:
            # Every stage's modes share the maps f_{h,h'} (see navreach.courseheights).
            modes = moded.problem.modes if isinstance(moded, HeightResult) else moded.problem.stages[0].modes
            for h, mode in enumerate(modes):
                for j in mode.transitions:
                    self.systems[h, j] = mode.system(j).to(FLOAT)
        else:
            assert not isinstance(pb, (HeightProblem, CourseHeightProblem))
            self.systems[0, 0] = pb.system.to(FLOAT)
        self.u_range = _u_range(result)

    def height_of(self, mode: int) -> float | None:
        """The apex height (m) of *mode*; None without apex-height modes."""
        return None if self.mode_heights is None else self.mode_heights[mode]

    def run(
        self,
        rng: np.random.Generator,
        seed: tuple[int | None, int | None],
        on_stride: Callable[[Stride], None] | None = None,
    ) -> Run:
        """One run drawing from *rng*, which is that of ``(seed, trial)`` *seed* (recorded)."""
        return self.run_many([rng], [seed], on_stride=on_stride)[0]

    def run_many(
        self,
        rngs: Sequence[np.random.Generator],
        seeds: Sequence[tuple[int | None, int | None]],
        on_stride: Callable[[Stride], None] | None = None,
        on_run: Callable[[int, Run], None] | None = None,
    ) -> list[Run]:
        """Runs in lockstep, run i drawing from ``rngs[i]`` only: the states of every run
        still going are classified together each stride (:func:`classify_states`), and
        each run is the one :meth:`run` would make alone.  *on_run* is called with a run's
        index as it ends (not in index order)."""
        policy = self.policy
        strides: list[list[Stride]] = [[] for _ in rngs]
        outcomes = ["max-strides"] * len(rngs)
        hits: list[str | None] = [None] * len(rngs)
        states = {i: self.start for i in range(len(rngs))}
        stages = dict.fromkeys(range(len(rngs)), self.start_stage)
        modes = dict.fromkeys(range(len(rngs)), self.start_mode)
        runs: list[Run | None] = [None] * len(rngs)
        for index in range(self.limit + 1):
            if not states:
                break
            going = sorted(states)
            classes = self._classify(
                np.array([states[i] for i in going]),
                np.array([stages[i] for i in going], dtype=np.int64),
                np.array([modes[i] for i in going], dtype=np.int64),
            )
            for row, i in enumerate(going):
                region, k, leap, hit = classes[row]
                state, stage, mode = states[i], stages[i], modes[i]
                here = tuple(float(v) for v in state)
                y = self.height_of(mode)
                # A set policy stops where J is empty: lost, or deadlocked in a course.
                stop = region in ("goal", "obstacle", "outside") or (region in ("lost", "deadlock") and policy in _SET_POLICIES)
                if stop or index == self.limit:
                    outcomes[i] = ("lost" if region == "deadlock" else region) if stop else "max-strides"
                    if region == "obstacle" and self.obstacle_names and hit is not None:
                        hits[i] = self.obstacle_names[hit]
                    strides[i].append(Stride(index, here, region, k, stage=stage, height=y))
                    if on_stride is not None:
                        on_stride(strides[i][-1])
                    del states[i]
                    ended = runs[i] = self._finish(strides[i], outcomes[i], seeds[i], hits[i])
                    if on_run is not None:
                        on_run(i, ended)
                    continue
                u, margin, leap, after = self._control(here, stage, mode, k, leap, rngs[i])
                strides[i].append(Stride(index, here, region, k, u, margin, stage, y))
                if on_stride is not None:
                    on_stride(strides[i][-1])
                u_vec = np.atleast_1d(np.asarray(u, dtype=np.float64))
                state = self.systems[mode, after].step(state, u_vec).astype(np.float64)
                # The stride from a leap state crosses obstacle s+1: the next apex is in stage s+1.
                into = stage + 1 if leap and stage + 1 < self.stage_count else stage
                if self.noise is not None:
                    state = state + self.noise.draw(self.noise_mode, rngs[i], state, self._distance(into, k, mode=mode, after=after))
                states[i], stages[i], modes[i] = state, into, after
        return [run for run in runs if run is not None]

    def _classify(self, X: np.ndarray, stages: np.ndarray, modes: np.ndarray) -> list[tuple[str, int | None, bool, int | None]]:
        """``(region, steps, leap, obstacle hit)`` of each state, in its stage (its apex
        height's sets with apex-height modes)."""
        if self.course_heights is not None:
            staged: list[tuple[str, int | None, bool, int | None]] = [("outside", None, False, None)] * len(X)
            for h in np.unique(modes).tolist():
                rows = np.flatnonzero(modes == h)
                found = classify_course_height_states(self.course_heights, h, stages[rows], X[rows])
                for j, row in enumerate(rows.tolist()):
                    c = found[j]
                    staged[row] = (c.region, c.steps, c.leap, c.hit)
            return staged
        if self.heights is not None:
            out: list[tuple[str, int | None, bool, int | None]] = [("outside", None, False, None)] * len(X)
            for h in np.unique(modes).tolist():
                rows = np.flatnonzero(modes == h)
                classes = classify_height_states(self.heights, h, X[rows])
                for j, row in enumerate(rows.tolist()):
                    out[row] = (*classes[j], False, None)
            return out
        if self.course is None:
            assert isinstance(self.result, ReachResult)
            classes = classify_states(self.result, X)
            return [(*classes[row], False, None) for row in range(len(classes))]
        course_classes = classify_course_states(self.course, stages, X)
        return [(c.region, c.steps, c.leap, c.hit) for c in (course_classes[row] for row in range(len(course_classes)))]

    def _distance(self, into: int, k: int | None, sets: str = "R", mode: int = 0, after: int = 0) -> Callable[[np.ndarray], np.ndarray] | None:
        """The signed distance to the set the next state must lie in to finish in time
        (*sets* ``"R"``: ``R_{k-1}``, or the cumulative ``C_{k-1}`` of a robust result) or
        where the controller makes it land (``"targets"``); ``R^(into)_{k-1}`` in a
        course, ``R^{after}_{k-1}`` of the next apex height with apex-height modes.  None
        without k (a lost state)."""
        if k is None or k < 1:
            return None
        j = k - 1
        if self.course is not None:
            course = self.course
            return lambda P: course_boundary_distance(course, into, j, P)
        if self.course_heights is not None:
            # R^(into, after)_{k-1}: the sets of the stride view that stays in stage *into*.
            target = stride_view(self.course_heights, into, mode, after, False)
            return lambda P: boundary_distance(target, j, P, sets=sets)
        if self.heights is not None:
            view = mode_view(self.heights, mode, after)
            return lambda P: boundary_distance(view, j, P, sets=sets)
        result = self.result
        assert isinstance(result, ReachResult)
        return lambda P: boundary_distance(result, j, P, sets=sets)

    def _control(self, here: tuple[float, ...], stage: int, mode: int, k: int | None, leap: bool, rng: np.random.Generator) -> tuple[Any, float | None, bool, int]:
        """The policy's u at a state that does not stop the run, with its margin (navreach),
        whether the stride leaps into the next stage, and the next apex height's mode."""
        if self.policy == "max-accel":
            return self.u_range[1], None, leap, mode
        if self.policy == "max-decel":
            return self.u_range[0], None, leap, mode
        assert k is not None
        if self.mode_heights is not None:
            return self._height_control(here, stage, mode, k, leap, rng)
        if self.course is not None:
            relation, leap = course_relation(self.course, stage, here, k, leap)
        else:
            assert isinstance(self.result, ReachResult)
            _, relation = control_relation(self.result, here, k)
        if self.policy == "navreach":
            choice = self._choose(here, stage, k, leap, relation)
            return choice.u, choice.margin, leap, mode
        distance = self._target_distance(stage, k, leap)
        u = _random_control(self.systems[0, 0], here, k, relation, rng, distance, lambda: self._choose(here, stage, k, leap, relation).u)
        return u, None, leap, mode

    def _height_control(self, here: tuple[float, ...], stage: int, mode: int, k: int, leap: bool, rng: np.random.Generator) -> tuple[Any, float | None, bool, int]:
        """u, margin, leap flag and next height of a set policy with apex-height modes, in
        a course too (module docstring)."""
        relation: list[tuple[int, list]]
        if self.course_heights is not None:
            both = self.course_heights
            relation, leap = course_height_relation(both, stage, mode, here, k, leap)

            def robust() -> tuple[Any, float, int]:
                choice = choose_course_height_control(both, stage, mode, here, k, leap, relation)
                return choice.u, choice.margin, choice.next_height

            def view(after: int) -> ReachResult:
                return stride_view(both, stage, mode, after, leap)
        else:
            assert self.heights is not None
            result = self.heights
            relation = height_relation(result, mode, here, k)

            def robust() -> tuple[Any, float, int]:
                choice = choose_height_control(result, mode, here, k, relation)
                return choice.u, choice.margin, choice.next_height

            def view(after: int) -> ReachResult:
                return mode_view(result, mode, after)

        if self.policy == "navreach":
            u, margin, after = robust()
            return u, margin, leap, after
        if not relation:
            raise QueryError(f"no control and next height map {list(here)} into an R_{k - 1}: it lies on the boundary of R_{k} within rounding")
        lengths = np.array([sum(hi - lo for lo, hi in controls) for _, controls in relation], dtype=np.float64)
        p = lengths / lengths.sum() if lengths.sum() > 0 else None
        after, controls = relation[int(rng.choice(len(relation), p=p))]
        target = view(after)
        u = _random_control(self.systems[mode, after], here, k, controls, rng, lambda P: boundary_distance(target, k - 1, P, sets="targets"), lambda: None)
        if u is None:  # no draw away from the rounding layer: the robust choice, height and all
            u, _, after = robust()
        return u, None, leap, after

    def _target_distance(self, stage: int, k: int, leap: bool) -> Callable[[np.ndarray], np.ndarray]:
        """The signed distance to where the controller makes the next state land (the
        relation's target: ``targets[k-1]``, per stage in a course)."""
        if self.course is not None:
            course = self.course
            return lambda P: course_target_distance(course, stage, k, leap, P)
        plain = self._distance(stage, k, "targets")
        assert plain is not None
        return plain

    def _choose(self, here: tuple[float, ...], stage: int, k: int, leap: bool, relation: list) -> ControlChoice:
        """The robust choice of u in *relation* (:func:`choose_control`, per stage in a course)."""
        if self.course is not None:
            return choose_course_control(self.course, stage, here, k, leap, relation)
        assert isinstance(self.result, ReachResult)
        return choose_control(self.result, here, k, relation)

    def _finish(self, strides: list[Stride], outcome: str, seed: tuple[int | None, int | None], hit: str | None = None) -> Run:
        sc = self.result.scenario
        return Run(
            self.policy,
            tuple(float(v) for v in self.start),
            tuple(strides),
            outcome,
            scenario=sc.name,
            scenario_sha256=sc.sha256,
            noise=self.noise_spec,
            noise_mode=self.noise_mode,
            seed=seed[0],
            trial=seed[1],
            hit=hit,
        )


def _noise_set(result: ReachResult | CourseResult | HeightResult | CourseHeightResult, noise: Sequence[float] | str | None) -> tuple[tuple[float, ...] | str | None, _NoiseSet | None]:
    """``(noise as given, normalized; the noise set or None for no noise)``."""
    if noise is None:
        return None, None
    if isinstance(noise, str):
        if noise != "W":
            raise QueryError(f"noise is half-widths or 'W' (the scenario's disturbance set); got {noise!r}")
        W = result.scenario.disturbance
        if W is None:
            raise QueryError(f"noise W is the scenario's disturbance set, but scenario {result.scenario.name!r} has no disturbance key")
        return "W", _NoiseSet.polytope(Polytope(W.A, W.b, FLOAT))
    n = result.problem.domain.dim
    names = " ".join(result.scenario.state_names)
    amplitude = _vector(noise, n, f"the noise has {n} numbers ({names})", "noise half-widths must be finite numbers")
    if np.any(amplitude < 0):
        raise QueryError("noise half-widths must not be negative")
    lo, hi = (np.asarray(v, dtype=np.float64) for v in result.problem.domain.box)
    if np.any(amplitude > hi - lo):
        size = ", ".join(f"{name} {width:g}" for name, width in zip(result.scenario.state_names, hi - lo))
        raise QueryError(f"noise half-widths must be at most the size of D's box ({size}); got {', '.join(f'{v:g}' for v in amplitude)}")
    spec = tuple(float(v) for v in amplitude)
    return spec, (_NoiseSet.box(amplitude) if np.any(amplitude > 0) else None)


#: Points a rejection draw of a uniform point of W proposes at once (a batch, to cut the
#: number of calls; not a tolerance).
_PROPOSALS = 16


class _NoiseSet:
    """A bounded noise set: its vertices, and a uniform point of it (module docstring)."""

    def __init__(self, vertices: np.ndarray, half_widths: np.ndarray | None, hull: Polytope | None, origin: np.ndarray, basis: np.ndarray) -> None:
        # Lexicographic order, duplicates dropped: the order "vertices" draws from and
        # "adversarial" breaks ties by.
        self.vertices = np.unique(np.asarray(vertices, dtype=np.float64), axis=0)
        self.half_widths = half_widths
        self.hull = hull
        self.origin = origin
        self.basis = basis
        Z = (self.vertices - origin) @ basis
        self.low, self.high = Z.min(axis=0), Z.max(axis=0)

    @classmethod
    def box(cls, half_widths: np.ndarray) -> _NoiseSet:
        corners = np.array(list(product(*[(-a, a) for a in half_widths.tolist()])), dtype=np.float64)
        n = len(half_widths)
        return cls(corners, half_widths, None, np.zeros(n), np.eye(n))

    @classmethod
    def polytope(cls, W: Polytope) -> _NoiseSet:
        V = W.vertices.astype(np.float64)
        origin, basis = _affine_frame(V)
        d = basis.shape[1]
        if d == V.shape[1]:
            hull: Polytope | None = W
        elif d >= 2:
            hull = Polytope.from_vertices((V - origin) @ basis, FLOAT)
        else:
            hull = None  # a point or a segment: its bounding box in the frame is the set
        return cls(V, None, hull, origin, basis)

    def draw(self, mode: str, rng: np.random.Generator, nominal: np.ndarray, distance: Callable[[np.ndarray], np.ndarray] | None) -> np.ndarray:
        """The noise w of one stride, whose nominal next state is *nominal*; *distance* is
        the signed distance to the set the next state must lie in (None without one)."""
        if mode == "uniform":
            return self.uniform(rng)
        if mode == "adversarial" and distance is not None:
            # The set the next state must lie in: R[k-1], not targets (see the module docstring).
            d = distance(nominal[None, :] + self.vertices)
            return self.vertices[int(np.argmin(d))].copy()
        return self.vertices[int(rng.integers(len(self.vertices)))].copy()

    def uniform(self, rng: np.random.Generator) -> np.ndarray:
        if self.half_widths is not None:
            return rng.uniform(-self.half_widths, self.half_widths)
        d = self.basis.shape[1]
        if d == 0:
            return self.origin.copy()
        if self.hull is None:
            z = rng.uniform(self.low, self.high)
        else:
            while True:
                Z = rng.uniform(self.low, self.high, size=(_PROPOSALS, d))
                inside = np.flatnonzero(self.hull.contains_points(Z, tol=0.0))
                if len(inside):
                    z = Z[inside[0]]
                    break
        return self.origin + self.basis @ z


def _affine_frame(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(origin, basis)`` of the affine hull of the points *V*: ``w = origin + basis z``.

    The dimension is the smallest d whose best-fitting d-dimensional affine subspace (by
    SVD) has every point within ``INTERIOR_TOL``; the identity frame when it is the whole
    space, so that a full-dimensional set is sampled in its own coordinates.
    """
    n = V.shape[1]
    center = V.mean(axis=0)
    X = V - center
    _, _, Vt = np.linalg.svd(X)
    for d in range(n):
        basis = Vt[:d].T
        residual = X - (X @ basis) @ basis.T
        if np.linalg.norm(residual, axis=1).max() <= INTERIOR_TOL:
            return center, basis
    return np.zeros(n), np.eye(n)


def _vector(values: Sequence[float], n: int, count_message: str, finite_message: str) -> np.ndarray:
    def bad(flaw: VectorFlaw) -> QueryError:
        if flaw.kind is Flaw.LENGTH:
            return QueryError(f"{count_message}; got {len(values)}")
        if flaw.kind is Flaw.NOT_FINITE:
            return QueryError(finite_message)
        return QueryError(f"{finite_message}; got {values!r}")

    return np.array(parse_vector(values, n, bad), dtype=np.float64)


def _u_range(result: ReachResult | CourseResult | HeightResult | CourseHeightResult) -> tuple[Any, Any]:
    """``(u_min, u_max)`` of a scalar U, as floats (None, None for a vector control)."""
    if result.problem.controls.dim != 1:
        return None, None
    V = result.problem.controls.vertices.astype(np.float64)
    return float(V.min()), float(V.max())


#: How many controls relation-random draws at once before it falls back to the robust choice.
_DRAWS = 64


def _random_control(
    system: AffineSystem,
    q: tuple[float, ...],
    k: int,
    relation: list,
    rng: np.random.Generator,
    distance: Callable[[np.ndarray], np.ndarray],
    choose: Callable[[], Any],
) -> Any:
    """A random control of the relation, away from its rounding layer (see the module
    docstring): *system* is the stride's float map, *distance* measures the next states
    against the relation's target, and *choose* gives the control to fall back on (the
    robust choice's u)."""
    if not relation:
        raise QueryError(f"no control maps {list(q)} into R_{k - 1}: it lies on the boundary of R_{k} within rounding")
    m = system.m
    if m == 1:
        lengths = np.array([hi - lo for lo, hi in relation], dtype=np.float64)
        p = lengths / lengths.sum() if lengths.sum() > 0 else None
        which = rng.choice(len(relation), size=_DRAWS, p=p)
        ends = np.array(relation, dtype=np.float64)[which]
        draws = ends[:, 0] + rng.uniform(size=_DRAWS) * (ends[:, 1] - ends[:, 0])
        controls = draws[:, None]
    else:
        controls = np.empty((_DRAWS, m))
        vertices = [Polytope(p["A"], p["b"], FLOAT).vertices.astype(np.float64) for p in relation]
        for i, which in enumerate(rng.integers(len(relation), size=_DRAWS)):
            V = vertices[which]
            controls[i] = rng.dirichlet(np.ones(len(V))) @ V
    nxt = system.step(np.tile(np.asarray(q, dtype=np.float64), (_DRAWS, 1)), controls)
    inside = np.flatnonzero(distance(nxt) >= RELATION_INSET)
    if len(inside) == 0:
        return choose()
    u = controls[inside[0]]
    return float(u[0]) if m == 1 else tuple(float(v) for v in u)
