"""The discrete navigation problem of Section 2, built from a scenario.

A :class:`NavigationProblem` holds the control system ``f``, the control set ``U``, the
region of operation ``D`` and the goal and obstacle sets ``G`` and ``O`` (both within D),
all in one arithmetic mode.  The hopper kind builds them from Section 4; the affine kind
takes them from the scenario file as given.

A :class:`CourseProblem` is an obstacle course of the hopper: the same f, U and D, and one
:class:`CourseStage` per obstacle.  Stage s (``s = 0 .. n-1``, the hopper has crossed
obstacles 1..s and obstacle s+1 is next) has the LBA sets of Section 4 for obstacle s+1,
its leap set ``G_{s+1}`` and obstacle set ``O_{s+1}``; the set ``B_s`` of states that have
gone back over obstacle s or whose orbit meets it again (the LBA obstacle and leap sets of
obstacle s in the reverse direction ``-sigma_s``; ``B_0`` is empty); the states to avoid,
``A_s = O_{s+1} u B_s``; and the leap states ``L_s = G_{s+1} \\ A_s``, from which the flight
passes over obstacle s+1 and the next apex is in stage s+1 (in the last stage: the course
is done).

A :class:`HeightProblem` is the hopper with apex-height modes (``hopper.apex_heights``): the
same U and D, and one :class:`HeightMode` per apex height y_h with its LBA sets ``G_h`` and
``O_h`` and the maps ``f_{h,h'}`` to every allowed next height (:mod:`navreach.hopper`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from . import hopper
from .errors import OptionError, ScenarioError
from .geometry import FLOAT, AffineSystem, Arithmetic, Polytope, Union, disjoint_union, keep_piece, merge_pieces, subtract
from .scenario import Halfspaces, HopperModel, Scenario

__all__ = [
    "NavigationProblem",
    "CourseStage",
    "CourseProblem",
    "HeightMode",
    "HeightProblem",
    "build_problem",
    "build_course_problem",
    "missing_leaps",
    "build_height_problem",
    "CourseHeightProblem",
    "build_course_height_problem",
    "check_problem",
]


@dataclass(eq=True)
class NavigationProblem:
    """``q+ = f(q, u)`` with ``u in U``, to reach G within D while avoiding O.

    Attributes
    ----------
    system
        The affine map ``f(q, u) = A q + B u + c``.
    controls
        U, a polytope in control space.
    domain
        D, a bounded polytope in state space.
    goal, obstacle
        G and O, unions of interior-disjoint pieces within D.
    disturbance
        W, the bounded set of an additive disturbance ``q+ = f(q, u) + w`` (for the robust
        sets of :mod:`navreach.reach`), or None for the nominal problem of the paper.
    """

    system: AffineSystem
    controls: Polytope
    domain: Polytope
    goal: Union
    obstacle: Union
    disturbance: Polytope | None = None

    @property
    def arith(self) -> Arithmetic:
        return self.domain.arith


@dataclass(eq=True)
class CourseStage:
    """The sets of stage s of a course: obstacles 1..s crossed, obstacle s+1 next.

    Attributes
    ----------
    name
        The name of obstacle s+1 (``"obstacle s+1"`` when the file gives none).
    direction
        ``sigma_{s+1}``, the direction obstacle s+1 is crossed in.
    goal
        ``G_{s+1}``: the LBA leap set of obstacle s+1 (the flight through the apex passes
        over every segment, in direction sigma_{s+1}).
    obstacle
        ``O_{s+1}``: the LBA obstacle set of obstacle s+1.
    back
        ``B_s``: the LBA obstacle and leap sets of obstacle s for ``-sigma_s`` (empty for
        s = 0): a hopper that backs up must not fall back into an obstacle it has crossed.
    avoid
        ``A_s = O_{s+1} u B_s``, the states stage s must avoid.
    leap
        ``L_s = G_{s+1} \\ A_s``: the leap states of stage s; the apex after one is in stage
        s+1, and in the last stage reaching one finishes the course.
    """

    name: str
    direction: int
    goal: Union
    obstacle: Union
    back: Union
    avoid: Union
    leap: Union


@dataclass(eq=True)
class CourseProblem:
    """An obstacle course of the hopper: ``q+ = f(q, u)``, ``u in U``, within D, stage by stage.

    Attributes
    ----------
    system, controls, domain
        f, U and D, as in :class:`NavigationProblem`.
    stages
        One :class:`CourseStage` per obstacle, in crossing order.
    disturbance
        W of a robust course (``q+ = f(q, u) + w``, :mod:`navreach.course`), or None.
    """

    system: AffineSystem
    controls: Polytope
    domain: Polytope
    stages: tuple[CourseStage, ...]
    disturbance: Polytope | None = None

    @property
    def arith(self) -> Arithmetic:
        return self.domain.arith

    def stage_problem(self, s: int) -> NavigationProblem:
        """Obstacle s+1 alone: reach the leap set ``L_s`` while avoiding ``A_s``, within D.

        Its sets (free space ``D \\ (A_s u G_{s+1})``, as ``G_{s+1} \\ L_s`` lies in A_s)
        tell from where obstacle s+1 can be crossed, whether or not the course can then be
        finished: the winning set of the deadlock definition.
        """
        stage = self.stages[s]
        return NavigationProblem(self.system, self.controls, self.domain, stage.leap, stage.avoid, self.disturbance)


@dataclass(eq=True)
class HeightMode:
    """Mode h of the apex-height modes: the apex is at height y_h.

    Attributes
    ----------
    height
        ``y_h`` (m).
    goal, obstacle
        ``G_h`` and ``O_h``: the LBA sets of Section 4 for the orbit through an apex at
        y_h, within D.
    transitions
        The modes h' the next apex may be in (:func:`navreach.hopper.height_transitions`),
        lowest first; h itself is one of them.
    systems
        ``f_{h,h'}`` for each of `transitions`, in the same order
        (:func:`navreach.hopper.apex_map_between`).
    """

    height: float
    goal: Union
    obstacle: Union
    transitions: tuple[int, ...]
    systems: tuple[AffineSystem, ...]

    def system(self, h_next: int) -> AffineSystem:
        """``f_{h,h'}``: the apex map to mode *h_next*, which must be allowed."""
        return self.systems[self.transitions.index(h_next)]


@dataclass(eq=True)
class HeightProblem:
    """The hopper with apex-height modes: ``q+ = f_{h,h'}(q, u)``, ``u in U``, within D.

    Attributes
    ----------
    controls, domain
        U and D, as in :class:`NavigationProblem` (the same in every mode).
    modes
        One :class:`HeightMode` per apex height, lowest first.
    disturbance
        W of robust apex-height modes (``q+ = f_{h,h'}(q, u) + w``, :mod:`navreach.heights`),
        or None.
    """

    controls: Polytope
    domain: Polytope
    modes: tuple[HeightMode, ...]
    disturbance: Polytope | None = None

    @property
    def arith(self) -> Arithmetic:
        return self.domain.arith

    @property
    def heights(self) -> tuple[float, ...]:
        """``y_1 .. y_m``."""
        return tuple(mode.height for mode in self.modes)

    def height_problem(self, h: int) -> NavigationProblem:
        """The paper's problem at the one constant apex height y_h (the map that keeps it)."""
        mode = self.modes[h]
        return NavigationProblem(mode.system(h), self.controls, self.domain, mode.goal, mode.obstacle)


def _polytope(h: Halfspaces, arith: Arithmetic) -> Polytope:
    # The file's numbers as typed (exact mode: read_rational, so that 1/6 printed to 17
    # digits is 1/6).
    return Polytope(arith.read(h.A), arith.read(h.b), arith)


def _within(domain: Polytope, polys: list[Polytope]) -> list[Polytope]:
    """Interior-disjoint pieces of ``(u polys) n D``; *polys* may be unbounded."""
    pieces = [p for p in (keep_piece(domain.intersect(q)) for q in polys) if p is not None]
    return merge_pieces(disjoint_union(merge_pieces(pieces, disjoint=False)))


def build_problem(scenario: Scenario, arith: Arithmetic) -> NavigationProblem:
    """The discrete navigation problem of *scenario* in arithmetic *arith*.

    Raises
    ------
    ScenarioError
        When the goal set does not meet the domain (there is nothing to reach).
    OptionError
        For an obstacle course, whose problem :func:`build_course_problem` builds, and
        for apex-height modes (:func:`build_height_problem`).
    """
    if scenario.course is not None:
        raise OptionError(f"{scenario.source}: an obstacle course has a problem per stage: build it with build_course_problem")
    if scenario.heights is not None:
        raise OptionError(f"{scenario.source}: apex-height modes have a problem per height: build it with build_height_problem")
    if scenario.hopper is not None:
        model = scenario.hopper
        system, controls, domain = _hopper_box(model, arith)
        goals = [hopper.goal_polytope(model, arith)]
        obstacles = hopper.obstacle_polytopes(model, arith)
        goal_key = "task"
    else:
        aff = scenario.affine
        assert aff is not None
        system = AffineSystem(arith.read(aff.A), arith.read(aff.B), arith.read(aff.c), arith)
        controls = _polytope(aff.controls, arith)
        domain = _polytope(aff.domain, arith)
        goals = [_polytope(g, arith) for g in aff.goal]
        obstacles = [_polytope(o, arith) for o in aff.obstacles]
        goal_key = "goal"
    domain = domain.reduced()
    controls = controls.reduced()
    goal = _within(domain, goals)
    if not goal:
        raise ScenarioError(scenario.source, goal_key, "the goal set G does not meet the domain D (nothing to reach)")
    obstacle = _within(domain, obstacles)
    n = system.n
    # W is kept as given: it may have empty interior (a point or a segment), which
    # reduced() is not for.
    disturbance = None if scenario.disturbance is None else _polytope(scenario.disturbance, arith)
    return NavigationProblem(system, controls, domain, Union(goal, arith, n), Union(obstacle, arith, n), disturbance)


def _hopper_box(model: HopperModel, arith: Arithmetic) -> tuple[AffineSystem, Polytope, Polytope]:
    """f, U and D of the hopper (Equation 2, the acceleration interval, the domain box)."""
    system = hopper.apex_map(model, arith)
    controls = Polytope.from_box([model.accel_limits[0]], [model.accel_limits[1]], arith)
    (xlo, xhi), (vlo, vhi) = model.domain
    domain = Polytope.from_box([xlo, vlo], [xhi, vhi], arith)
    return system, controls, domain


def build_course_problem(scenario: Scenario, arith: Arithmetic) -> CourseProblem:
    """The stages of the obstacle course of *scenario* in arithmetic *arith*.

    Every set is built from the LBA polyhedra of :mod:`navreach.hopper` within D, as
    :func:`build_problem` builds G and O: for a course of one obstacle, ``A_0`` is that
    problem's O and ``G_1`` its G, piece for piece.

    Raises
    ------
    ScenarioError
        When the leap set of an obstacle does not meet the domain (key
        ``task.obstacles[i]``).
    OptionError
        When *scenario* is not an obstacle course.
    """
    obstacles = scenario.course
    if obstacles is None:
        raise OptionError(f"{scenario.source}: not an obstacle course (no task.obstacles): build it with build_problem")
    if scenario.heights is not None:
        raise OptionError(
            f"{scenario.source}: a course with apex heights has a problem per stage and height: build it with build_course_height_problem"
        )
    model = scenario.hopper
    assert model is not None
    return _course_problem(scenario, model, arith, require_leaps=True)


def _course_problem(scenario: Scenario, model: HopperModel, arith: Arithmetic, require_leaps: bool) -> CourseProblem:
    """The stages of the course of *scenario* for the one-height hopper *model*.

    With *require_leaps* an obstacle whose leap set misses D is an error; without, its
    stage has an empty leap set (a course with apex heights, where another height may
    leap it).
    """
    obstacles = scenario.course
    assert obstacles is not None
    system, controls, domain = _hopper_box(model, arith)
    domain, controls = domain.reduced(), controls.reduced()
    n = system.n
    stages = []
    for s, ob in enumerate(obstacles):
        goal = _within(domain, [hopper.goal_polytope(model, arith, ob)])
        if not goal and require_leaps:
            raise ScenarioError(
                scenario.source, f"task.obstacles[{s}]", "its leap set G does not meet the domain D (no state leaps over it)"
            )
        obstacle = hopper.obstacle_polytopes(model, arith, ob)
        back: list[Polytope] = []
        if s > 0:
            crossed = obstacles[s - 1]
            reverse = -crossed.direction
            back = hopper.obstacle_polytopes(model, arith, crossed, reverse) + [hopper.goal_polytope(model, arith, crossed, reverse)]
        avoid = _within(domain, obstacle + back)
        leap = merge_pieces(subtract(goal, avoid))
        stages.append(
            CourseStage(
                name=ob.name if ob.name is not None else f"obstacle {s + 1}",
                direction=ob.direction,
                goal=Union(goal, arith, n),
                obstacle=Union(_within(domain, obstacle), arith, n),
                back=Union(_within(domain, back), arith, n),
                avoid=Union(avoid, arith, n),
                leap=Union(leap, arith, n),
            )
        )
    disturbance = None if scenario.disturbance is None else _polytope(scenario.disturbance, arith)
    return CourseProblem(system, controls, domain, tuple(stages), disturbance)


def build_height_problem(scenario: Scenario, arith: Arithmetic) -> HeightProblem:
    """The apex-height modes of *scenario* in arithmetic *arith*.

    Each mode's G_h and O_h are built as :func:`build_problem` builds G and O, at the
    mode's height: for one height the mode's sets and map are that problem's, piece for
    piece.

    Raises
    ------
    ScenarioError
        When no mode's goal set meets the domain (key ``task``).
    OptionError
        When *scenario* has no apex-height modes.
    """
    heights = scenario.heights
    model = scenario.hopper
    if heights is None or model is None:
        raise OptionError(f"{scenario.source}: no apex-height modes (no hopper.apex_heights): build it with build_problem")
    if scenario.course is not None:
        raise OptionError(
            f"{scenario.source}: a course with apex heights has a problem per stage and height: build it with build_course_height_problem"
        )
    _, controls, domain = _hopper_box(model, arith)
    domain, controls = domain.reduced(), controls.reduced()
    n = 2
    transitions = hopper.height_transitions(model)
    modes = []
    for h, y in enumerate(heights):
        at = hopper.at_height(model, y)
        goal = _within(domain, [hopper.goal_polytope(at, arith)])
        obstacle = _within(domain, hopper.obstacle_polytopes(at, arith))
        systems = tuple(hopper.apex_map_between(model, h, j, arith) for j in transitions[h])
        modes.append(HeightMode(y, Union(goal, arith, n), Union(obstacle, arith, n), transitions[h], systems))
    if all(mode.goal.is_empty() for mode in modes):
        raise ScenarioError(scenario.source, "task", "the goal set G does not meet the domain D at any apex height (nothing to reach)")
    disturbance = None if scenario.disturbance is None else _polytope(scenario.disturbance, arith)
    return HeightProblem(controls, domain, tuple(modes), disturbance)


@dataclass(eq=True)
class CourseHeightProblem:
    """An obstacle course of the hopper with apex-height modes.

    Attributes
    ----------
    courses
        ``courses[h]``: the course at the one apex height y_h (its stages' sets are
        ``A_{s,h}``, ``G_{s+1,h}``, ``L_{s,h}``), as :func:`build_course_problem` builds it.
    stages
        ``stages[s]``: obstacle s+1 alone with apex heights, the modes' problem with
        ``G_h = L_{s,h}`` and ``O_h = A_{s,h}``; its maps ``f_{h,h'}``, U and D are those
        of every stage.

    Every course and stage carries the disturbance set W of a robust course with apex
    heights (:attr:`disturbance`), or None.
    """

    courses: tuple[CourseProblem, ...]
    stages: tuple[HeightProblem, ...]

    @property
    def arith(self) -> Arithmetic:
        return self.stages[0].arith

    @property
    def domain(self) -> Polytope:
        return self.stages[0].domain

    @property
    def controls(self) -> Polytope:
        return self.stages[0].controls

    @property
    def heights(self) -> tuple[float, ...]:
        """``y_1 .. y_m``."""
        return self.stages[0].heights

    @property
    def transitions(self) -> tuple[tuple[int, ...], ...]:
        """For each height h, the allowed next heights h'."""
        return tuple(mode.transitions for mode in self.stages[0].modes)

    @property
    def disturbance(self) -> Polytope | None:
        """W of a robust course with apex heights (``q+ = f_{h,h'}(q, u) + w``,
        :mod:`navreach.courseheights`), or None; every course and stage carries it."""
        return self.stages[0].disturbance

    def without_disturbance(self) -> CourseHeightProblem:
        """The same course with W left out: its nominal problem."""
        return CourseHeightProblem(
            tuple(dataclasses.replace(course, disturbance=None) for course in self.courses),
            tuple(dataclasses.replace(stage, disturbance=None) for stage in self.stages),
        )


def build_course_height_problem(scenario: Scenario, arith: Arithmetic) -> CourseHeightProblem:
    """The stages of the course of *scenario* at each of its apex heights, in *arith*.

    Raises
    ------
    ScenarioError
        When the leap set of an obstacle does not meet the domain at any apex height
        (key ``task.obstacles[i]``).  At some heights only, those heights have no leap
        over it (:func:`missing_leaps` says which).
    OptionError
        When *scenario* is not a course with apex heights.
    """
    model, heights = scenario.hopper, scenario.heights
    if scenario.course is None or heights is None or model is None:
        raise OptionError(f"{scenario.source}: not an obstacle course with apex heights (task.obstacles and hopper.apex_heights)")
    # A leap set that misses D at some heights leaves those heights without a leap (states
    # there must change height first, see missing_leaps); at every height, nothing leaps.
    courses = [_course_problem(scenario, hopper.at_height(model, y), arith, require_leaps=False) for y in heights]
    for s in range(len(scenario.course)):
        if all(course.stages[s].goal.is_empty() for course in courses):
            raise ScenarioError(
                scenario.source, f"task.obstacles[{s}]", "its leap set G does not meet the domain D at any apex height (no state leaps over it)"
            )
    transitions = hopper.height_transitions(model)
    systems = [tuple(hopper.apex_map_between(model, h, j, arith) for j in transitions[h]) for h in range(len(heights))]
    first = courses[0]
    stages = tuple(
        HeightProblem(
            first.controls,
            first.domain,
            tuple(
                HeightMode(y, course.stages[s].leap, course.stages[s].avoid, transitions[h], systems[h])
                for h, (y, course) in enumerate(zip(heights, courses))
            ),
            first.disturbance,
        )
        for s in range(len(first.stages))
    )
    return CourseHeightProblem(tuple(courses), stages)


def missing_leaps(problem: HeightProblem | CourseHeightProblem) -> list[str]:
    """One-line notices of the apex heights at which a leap set misses D.

    Such a height simply has no leap over that obstacle: its states must change height
    before they can leap.  The builders allow it as long as some height leaps (an error
    otherwise); ``navreach compute`` and ``info`` print these as warnings.
    """
    notes = []
    if isinstance(problem, HeightProblem):
        for mode in problem.modes:
            if mode.goal.is_empty():
                notes.append(
                    f"task: at apex height {mode.height:g} m the goal set G does not meet the domain D:"
                    " no leap at that height (states there must change height first)"
                )
        return notes
    for s in range(len(problem.stages)):
        for y, course in zip(problem.heights, problem.courses):
            stage = course.stages[s]
            if stage.goal.is_empty():
                notes.append(
                    f"task.obstacles[{s}] ({stage.name}): at apex height {y:g} m its leap set G does not meet the domain D:"
                    " no leap over it at that height (states there must change height first)"
                )
    return notes


def check_problem(scenario: Scenario) -> None:
    """Check what only the geometry can tell (G meets D), without computing any R_k.

    Raises
    ------
    ScenarioError
        As :func:`build_problem` (or, for a course, :func:`build_course_problem`) does.
    """
    if scenario.course is not None and scenario.heights is not None:
        build_course_height_problem(scenario, FLOAT)
    elif scenario.course is not None:
        build_course_problem(scenario, FLOAT)
    elif scenario.heights is not None:
        build_height_problem(scenario, FLOAT)
    else:
        build_problem(scenario, FLOAT)
