"""``navreach query``: the report rows for states, and reading states from CSV.

What the sets say about a state (its region, ``min J_q``, Theorem 1's relation
``U_{q,k}`` and the robust u) is decided in :mod:`navreach.control`; this module turns it
into :class:`StateReport` rows and reads the points files.
"""

from __future__ import annotations

import csv
import io
import json
import os
import stat
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .control import (
    COURSE_REGIONS,
    REGIONS,
    all_controls,
    choose_controls,
    choose_course_controls,
    classify_course_states,
    classify_states,
    control_relations,
    course_relations,
)
from .courseheightcontrol import CourseHeightReport, check_stage, query_course_height_states
from .errors import QueryError
from .heightcontrol import HeightReport, height_index, query_height_states
from .result import CourseHeightResult, CourseResult, HeightResult, ReachResult
from .vectors import Flaw, VectorFlaw, parse_vector

__all__ = [
    "POINTS_CHUNK",
    "REGIONS",
    "COURSE_REGIONS",
    "STAGE_COLUMN",
    "HEIGHT_COLUMN",
    "StateReport",
    "iter_points_csv",
    "iter_staged_points_csv",
    "iter_height_points_csv",
    "iter_course_height_points_csv",
    "query_height_rows",
    "query_course_height_rows",
    "query_lines",
    "query_states",
    "read_points_csv",
    "states_from_tokens",
]

#: The optional column of a points file that gives each state's stage (obstacle courses).
STAGE_COLUMN = "stage"

#: The optional column of a points file that gives each state's apex height, m
#: (apex-height modes).
HEIGHT_COLUMN = "height"


@dataclass(frozen=True)
class StateReport:
    """The answer for one state.

    Attributes
    ----------
    state
        The state as given.
    region
        ``outside`` (not in D), ``goal`` (in G), ``obstacle`` (in O), ``reachable`` (in
        some R_k, k >= 1) or ``lost`` (in D but in none of G, O, R_1 .. R_K).
    steps
        ``min J_q`` for reachable states, 0 in G, None otherwise.
    controls
        ``U_{q,k}`` for reachable states; all of U for goal, obstacle and lost states
        (J_q is empty, Equation 1); None outside D.  For a scalar control: sorted
        disjoint intervals ``(lo, hi)``; for a vector control: polytopes ``{"A", "b"}``.
    u
        For reachable states the robust choice of :func:`navreach.control.robust_control`
        (a float for a scalar control, a list of floats otherwise); None for the others.
    stage, next_stage
        For a state of an obstacle course: its stage s, and the stage of the next apex
        (``s + 1`` for a leap state, n when the leap finishes the course; s otherwise).
        None for a one-obstacle result, whose rows leave them out.  For a course,
        ``steps`` counts the strides to the end of the whole course and ``region`` may be
        ``deadlock`` (see :func:`navreach.control.classify_course_states`).
    """

    state: tuple[float, ...]
    region: str
    steps: int | None
    controls: list | None
    u: Any = None
    stage: int | None = None
    next_stage: int | None = None

    def to_json(self) -> dict:
        """The JSON object ``navreach query`` prints.

        ``{"state", "region", "steps", "controls", "u"}``; for a state of a course
        ``{"state", "stage", "region", "steps", "next_stage", "controls", "u"}``.
        """
        u = list(self.u) if isinstance(self.u, tuple) else self.u
        if self.stage is None:
            return {"state": list(self.state), "region": self.region, "steps": self.steps, "controls": self.controls, "u": u}
        return {
            "state": list(self.state),
            "stage": self.stage,
            "region": self.region,
            "steps": self.steps,
            "next_stage": self.next_stage,
            "controls": self.controls,
            "u": u,
        }


def query_states(result: ReachResult | CourseResult, states: Any, stages: Any = None) -> list[StateReport]:
    """Classify each state (row of *states*) and give its control relation and robust u.

    The states are classified, and the reachable ones get their relations and robust
    choices, in batches (the same answers as state by state, many times faster).  For an
    obstacle course each state is of a stage, *stages* (one integer for all, or one per
    state; default 0), and the relation and u are those of the stage
    (:func:`navreach.control.course_relation`).  A one-obstacle result has the one stage
    0, and its reports are the same whether *stages* is given or not.

    Raises
    ------
    QueryError
        When a state has the wrong number of components or a non-finite one, or a stage
        is out of range.
    """
    if isinstance(result, CourseResult):
        return _query_course(result, states, 0 if stages is None else stages)
    _one_stage(result, stages)
    return [StateReport(tuple(q), region, steps, controls, u) for q, region, steps, controls, u in _answers(result, states)]


def query_lines(result: ReachResult | CourseResult, states: Any, stages: Any = None) -> list[str]:
    """The JSON line ``navreach query`` prints for each state (row of *states*).

    ``json.dumps(report.to_json(), allow_nan=False)`` of each :func:`query_states`
    report; for a one-obstacle result made without the report objects (the fast path of
    ``navreach query --points``).

    Raises
    ------
    QueryError
        As :func:`query_states`.
    """
    encode = json.JSONEncoder(allow_nan=False).encode
    if isinstance(result, CourseResult):
        return [encode(report.to_json()) for report in query_states(result, states, stages)]
    _one_stage(result, stages)
    return [
        encode({"state": q, "region": region, "steps": steps, "controls": controls, "u": list(u) if isinstance(u, tuple) else u})
        for q, region, steps, controls, u in _answers(result, states)
    ]


def _one_stage(result: ReachResult, stages: Any) -> None:
    if stages is not None and np.any(np.asarray(stages) != 0):
        raise QueryError(f"scenario {result.scenario.name!r} has one obstacle: its only stage is 0")


def _answers(result: ReachResult, states: Any) -> Iterator[tuple[list, str, int | None, list | None, Any]]:
    """``(state, region, steps, controls, u)`` of each state, as :class:`StateReport` has
    them: classified, and the reachable ones given their relations and robust choices, in
    batches (:func:`navreach.control.control_relations`,
    :func:`~navreach.control.choose_controls`), the same numbers as state by state."""
    rows = np.asarray(states, dtype=np.float64)
    classes = classify_states(result, rows)
    rows = rows.reshape(len(classes), result.problem.system.n)
    reachable = np.flatnonzero(classes.regions == "reachable")
    relations = control_relations(result, rows[reachable], classes.steps[reachable])
    choices = choose_controls(result, rows[reachable], classes.steps[reachable], relations)
    everything = all_controls(result)
    controls: list = [None if region == "outside" else everything for region in classes.regions.tolist()]
    us: list = [None] * len(rows)
    for i, relation, u in zip(reachable.tolist(), relations, choices.u):
        controls[i], us[i] = relation, u
    steps = [k if k >= 0 else None for k in classes.steps.tolist()]
    return zip(rows.tolist(), classes.regions.tolist(), steps, controls, us)


def _query_course(result: CourseResult, states: Any, stages: Any) -> list[StateReport]:
    """:func:`query_states` for an obstacle course: the relations and robust choices of
    the reachable states in batches per target, as for one obstacle."""
    rows = np.asarray(states, dtype=np.float64)
    classes = classify_course_states(result, stages, rows)
    rows = rows.reshape(len(classes), result.problem.system.n)
    reach = np.flatnonzero(classes.regions == "reachable")
    S, K = classes.stages[reach], classes.steps[reach]
    relations, flags = course_relations(result, S, rows[reach], K, classes.next_stages[reach] > S)
    choices = choose_course_controls(result, S, rows[reach], K, flags, relations)
    everything = all_controls(result)
    controls: list = [None if region == "outside" else everything for region in classes.regions.tolist()]
    us: list = [None] * len(rows)
    for i, relation, u in zip(reach.tolist(), relations, choices.u):
        controls[i], us[i] = relation, u
    reports = []
    for i, q in enumerate(rows.tolist()):
        state = classes[i]
        reports.append(StateReport(tuple(q), state.region, state.steps, controls[i], us[i], state.stage, state.next_stage))
    return reports


def query_height_rows(result: HeightResult, states: Any, heights: Any) -> list[HeightReport]:
    """:func:`navreach.heightcontrol.query_height_states` of each state at its own apex height.

    *heights* is one apex height (m) for all the states (rows of *states*) or one per
    state, each one of the result's; the reports are in the order of the states, answered
    height by height.

    Raises
    ------
    QueryError
        When a height is not one of the result's, or a state is malformed.

    Examples
    --------
    The paper's gap with a second, higher apex height; one state at both heights:

    >>> from navreach.result import compute_heights
    >>> from navreach.scenario import parse_scenario
    >>> text = ("{hopper: {apex_heights: [0.65, 0.85], touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]},"
    ...         " task: {direction: 1, obstacle: [[[1.0, 0.32], [1.3, 0.32]]], domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]},"
    ...         " max_steps: 2}}")
    >>> result = compute_heights(parse_scenario(text))
    >>> rows = query_height_rows(result, [[0.5, 1.0], [0.5, 1.0], [5.0, 0.0]], [0.65, 0.85, 0.85])
    >>> [(r.height, r.region, r.steps, r.next_height) for r in rows]
    [(0.65, 'reachable', 1, 0.65), (0.85, 'lost', None, None), (0.85, 'outside', None, None)]
    """
    if np.ndim(heights) == 0:
        return query_height_states(result, states, float(heights))
    per_row = np.asarray(heights, dtype=np.float64).reshape(-1)
    rows = np.asarray(states, dtype=np.float64)
    if rows.ndim != 2 or len(rows) != len(per_row):
        raise QueryError(f"one apex height per state: {len(per_row)} heights for states of shape {rows.shape}")
    reports: list[HeightReport | None] = [None] * len(rows)
    for y in dict.fromkeys(per_row.tolist()):
        height_index(result, y)
        mine = np.flatnonzero(per_row == y)
        for i, report in zip(mine.tolist(), query_height_states(result, rows[mine], y)):
            reports[i] = report
    return [r for r in reports if r is not None]


def query_course_height_rows(result: CourseHeightResult, states: Any, stages: Any, heights: Any) -> list[CourseHeightReport]:
    """:func:`navreach.courseheightcontrol.query_course_height_states` of each state in its
    own mode (stage, height).

    *stages* is one stage for all the states (rows of *states*) or one per state, and
    *heights* one apex height (m) for all or one per state, each one of the result's; the
    reports are in the order of the states, answered mode by mode.

    Raises
    ------
    QueryError
        When a stage is out of range, a height is not one of the result's, or a state is
        malformed.

    Examples
    --------
    The gap, then a hurdle, with a second apex height; one state in three modes:

    >>> from navreach.result import compute_course_heights
    >>> from navreach.scenario import parse_scenario
    >>> text = ("{hopper: {apex_heights: [0.65, 0.85], touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]},"
    ...         " task: {domain: {x: [-1.0, 3.0], xdot: [-1.5, 1.5]}, max_steps: 2, obstacles: ["
    ...         "{name: gap, direction: 1, segments: [[[1.0, 0.32], [1.3, 0.32]]]},"
    ...         " {name: hurdle, direction: 1, segments: [[[2.0, 0.62], [2.1, 0.62]]]}]}}")
    >>> result = compute_course_heights(parse_scenario(text))
    >>> rows = query_course_height_rows(result, [[1.6, 0.9]] * 3, [1, 1, 0], [0.65, 0.85, 0.85])
    >>> [(r.stage, r.height, r.region, r.steps, r.next_stage) for r in rows]
    [(1, 0.65, 'reachable', 1, 1), (1, 0.85, 'reachable', 1, 1), (0, 0.85, 'obstacle', None, 0)]
    """
    rows = np.asarray(states, dtype=np.float64)
    if rows.ndim == 1:
        rows = rows[None, :]
    count = len(rows)
    S = np.full(count, stages) if np.ndim(stages) == 0 else np.asarray(stages).reshape(-1)
    H = np.full(count, heights, dtype=np.float64) if np.ndim(heights) == 0 else np.asarray(heights, dtype=np.float64).reshape(-1)
    if len(S) != count or len(H) != count:
        raise QueryError(f"one stage and one apex height per state: {len(S)} stages and {len(H)} heights for {count} states")
    for s in dict.fromkeys(S.tolist()):
        check_stage(result, s)
    for y in dict.fromkeys(H.tolist()):
        height_index(result, y)  # type: ignore[arg-type]  # it reads result.heights only
    reports: list[CourseHeightReport | None] = [None] * count
    for s, y in dict.fromkeys(zip(S.tolist(), H.tolist())):
        mine = np.flatnonzero((S == s) & (H == y))
        for i, report in zip(mine.tolist(), query_course_height_states(result, rows[mine], int(s), y)):
            reports[i] = report
    return [r for r in reports if r is not None]


#: Rows of a points file read, classified and answered at a time: ``navreach query
#: --points`` prints each chunk's answers before it reads the next, so memory stays bounded
#: and the first answers come at once, whatever the file's length.
POINTS_CHUNK = 32768


def read_points_csv(path: str | Path, state_names: Sequence[str]) -> np.ndarray:
    """States from a CSV file with a header naming the state components (all at once).

    See :func:`iter_points_csv`, which this concatenates.

    Raises
    ------
    QueryError
        Naming the file and line when the header or a value is wrong.
    """
    chunks = list(iter_points_csv(path, state_names))
    if not chunks:
        return np.zeros((0, len(state_names)))
    return np.vstack(chunks)


def states_from_tokens(tokens: Sequence[str], names: Sequence[str]) -> list[list[float]]:
    """The STATE arguments of ``navreach query``: one or more states, each one finite
    number per component (*names*).

    Raises
    ------
    QueryError
        If the count is not a multiple of the components' or a token is not a finite number.

    >>> states_from_tokens(["-0.5", "0.3", "1", "0"], ["x", "xdot"])
    [[-0.5, 0.3], [1.0, 0.0]]
    """
    n = len(names)
    if len(tokens) % n:
        raise QueryError(f"a state has {n} numbers ({' '.join(names)}); got {len(tokens)}, not a multiple of {n}")
    return [_state_numbers(tokens[i : i + n], names) for i in range(0, len(tokens), n)]


def _state_numbers(tokens: Sequence[str], names: Sequence[str]) -> list[float]:
    """One state of the STATE arguments: one number per state component, finite."""

    def bad(flaw: VectorFlaw) -> QueryError:
        if flaw.kind is Flaw.LENGTH:
            return QueryError(f"a state has {len(names)} numbers ({' '.join(names)}); got {len(tokens)}")
        if flaw.kind is Flaw.NOT_A_NUMBER:
            return QueryError(f"state components must be numbers; got {' '.join(tokens)}")
        return QueryError("state components must be finite numbers")

    return list(parse_vector(tokens, len(names), bad, text=True))


def iter_points_csv(path: str | Path, state_names: Sequence[str], chunk: int = POINTS_CHUNK) -> Iterator[np.ndarray]:
    """The states of a points file, *chunk* rows at a time, as float arrays.

    The header names the state components, in any order (``xdot,x`` is fine; a byte-order
    mark before it is ignored); blank lines are skipped.  *path* ``-`` is standard input;
    any other path must be a regular file (a FIFO or a device such as ``/dev/zero`` is
    refused, it could block or never end).  A field over the csv module's limit (128 KB) is
    an error, not a traceback.

    Raises
    ------
    QueryError
        Naming the file and line when the file, the header or a value is wrong.
    """
    for states, _ in _read_points(path, state_names, chunk, ()):
        yield states


@dataclass(frozen=True)
class _Column:
    """An optional column of a points file beside the state's: its name, how one field is
    read (label, line and text to the value) and the dtype of a chunk of them."""

    name: str
    read: Callable[[str, int, str], Any]
    dtype: Any


def iter_staged_points_csv(
    path: str | Path, state_names: Sequence[str], stage_count: int, chunk: int = POINTS_CHUNK
) -> Iterator[tuple[np.ndarray, np.ndarray | None]]:
    """``(states, stages)`` of a points file that may have a ``stage`` column, *chunk* rows at a time.

    As :func:`iter_points_csv`, and the header may also name the column ``stage``
    (:data:`STAGE_COLUMN`): the stage of each state of an obstacle course of
    *stage_count* stages, an integer from 0 to ``stage_count - 1``.  *stages* is an
    integer array, or None when the file has no stage column.

    Raises
    ------
    QueryError
        Naming the file and line when the file, the header, a value or a stage is wrong.
    """
    for states, (stages,) in _read_points(path, state_names, chunk, (_stage_column(stage_count),)):
        yield states, stages


def iter_height_points_csv(
    path: str | Path, state_names: Sequence[str], heights: Sequence[float], chunk: int = POINTS_CHUNK
) -> Iterator[tuple[np.ndarray, np.ndarray | None]]:
    """``(states, heights)`` of a points file that may have a ``height`` column, *chunk* rows at a time.

    As :func:`iter_points_csv`, and the header may also name the column ``height``
    (:data:`HEIGHT_COLUMN`): the apex height (m) of each state of a result with apex-height
    modes, one of *heights*.  The second item is a float array, or None when the file has
    no height column.

    Raises
    ------
    QueryError
        Naming the file and line when the file, the header, a value or a height is wrong.
    """
    for states, (values,) in _read_points(path, state_names, chunk, (_height_column(heights),)):
        yield states, values


def iter_course_height_points_csv(
    path: str | Path, state_names: Sequence[str], stage_count: int, heights: Sequence[float], chunk: int = POINTS_CHUNK
) -> Iterator[tuple[np.ndarray, np.ndarray | None, np.ndarray | None]]:
    """``(states, stages, heights)`` of a points file of a course with apex heights, *chunk* rows at a time.

    As :func:`iter_points_csv`, and the header may also name a ``stage`` column (as
    :func:`iter_staged_points_csv` reads it) and a ``height`` column (as
    :func:`iter_height_points_csv` reads it), either or both, in any order among the
    state's columns; each is None when the file does not have it.

    Raises
    ------
    QueryError
        Naming the file and line when the file, the header, a value, a stage or a height
        is wrong.
    """
    columns = (_stage_column(stage_count), _height_column(heights))
    for states, (stages, values) in _read_points(path, state_names, chunk, columns):
        yield states, stages, values


def _stage_column(stage_count: int) -> _Column:
    return _Column(STAGE_COLUMN, lambda label, lineno, text: _stage_value(label, lineno, text, stage_count), np.int64)


def _height_column(heights: Sequence[float]) -> _Column:
    return _Column(HEIGHT_COLUMN, lambda label, lineno, text: _height_value(label, lineno, text, heights), np.float64)


def _read_points(
    path: str | Path, state_names: Sequence[str], chunk: int, columns: Sequence[_Column]
) -> Iterator[tuple[np.ndarray, tuple[np.ndarray | None, ...]]]:
    """The reader of them all: the optional *columns* are allowed beside the state's, and
    each chunk comes with one array per optional column (None when the file has not got
    it)."""
    label = "<stdin>" if str(path) == "-" else str(path)
    try:
        if str(path) == "-":
            handle = io.TextIOWrapper(sys.stdin.buffer, encoding="utf-8-sig", newline="")
        else:
            kind = os.stat(path).st_mode
            if not stat.S_ISREG(kind):
                raise QueryError(f"{label}: cannot read points file: not a regular file (give '-' to read standard input)")
            handle = open(path, encoding="utf-8-sig", newline="")
    except OSError as exc:
        raise QueryError(f"{label}: cannot read points file: {exc.strerror or exc}") from None
    with handle:
        reader = csv.reader(handle)
        lineno = 1
        rows: list[list[str]] = []
        lines: list[int] = []
        extra: list[list[Any]] = [[] for _ in columns]
        order: list[int] = []
        try:
            header = next(reader, None)
            if header is None:
                raise QueryError(f"{label}: empty points file; expected a header line {','.join(state_names)}")
            names = [h.strip() for h in header]
            # Where each optional column is in a line (None: not in the file).
            where = [names.index(c.name) if c.name in names else None for c in columns]
            present = sorted(i for i in where if i is not None)
            names = [name for i, name in enumerate(names) if i not in present]
            order = _columns(label, names, state_names, [c.name for c in columns])
            width = len(state_names) + len(present)

            def values() -> tuple[np.ndarray | None, ...]:
                return tuple(np.array(got, dtype=c.dtype) if at is not None else None for c, at, got in zip(columns, where, extra))

            for lineno, row in enumerate(reader, start=2):
                if not row or (not row[0].strip() and all(not c.strip() for c in row)):
                    continue
                if present:
                    try:
                        if len(row) != width:
                            raise QueryError(f"{label}: line {lineno}: expected {width} values, got {len(row)}")
                        for c, at, got in zip(columns, where, extra):
                            if at is not None:
                                got.append(c.read(label, lineno, row[at]))
                    except QueryError:
                        _chunk_values(label, rows, lines, state_names, order)  # a bad row before it is reported first
                        raise
                    row = [v for i, v in enumerate(row) if i not in present]
                rows.append(row)
                lines.append(lineno)
                if len(rows) == chunk:
                    yield _chunk_values(label, rows, lines, state_names, order), values()
                    rows, lines, extra = [], [], [[] for _ in columns]
            if rows:
                yield _chunk_values(label, rows, lines, state_names, order), values()
        except csv.Error as exc:
            _chunk_values(label, rows, lines, state_names, order)  # a bad row before it is reported first
            raise QueryError(f"{label}: line {lineno + 1}: not CSV: {exc}") from None
        except UnicodeDecodeError as exc:
            _chunk_values(label, rows, lines, state_names, order)
            raise QueryError(f"{label}: cannot read points file: not UTF-8 text ({exc.reason})") from None


def _chunk_values(label: str, rows: list[list[str]], lines: list[int], state_names: Sequence[str], order: list[int]) -> np.ndarray:
    """The numbers of a chunk of points-file rows, in state order, as a float array.

    Each field is read with ``float`` and must be finite, as :func:`parse_vector` reads
    text; a whole chunk is converted at once, and only a chunk with a bad row goes
    through the row-by-row check that names the first bad line.
    """
    n = len(state_names)
    if all(len(row) == n for row in rows):
        try:
            values = np.array([float(v) for row in rows for v in row], dtype=np.float64).reshape(len(rows), n)
        except ValueError:
            values = None
        if values is not None and np.isfinite(values).all():
            return np.ascontiguousarray(values[:, order])
    for lineno, row in zip(lines, rows):

        def bad(flaw: VectorFlaw, lineno: int = lineno, row: list[str] = row) -> QueryError:
            if flaw.kind is Flaw.LENGTH:
                return QueryError(f"{label}: line {lineno}: expected {n} values, got {len(row)}")
            if flaw.kind is Flaw.NOT_A_NUMBER:
                return QueryError(f"{label}: line {lineno}: not a number: {','.join(row)[:200]}")
            return QueryError(f"{label}: line {lineno}: values must be finite")

        parse_vector(row, n, bad, text=True)
    raise AssertionError("a chunk that float() refuses has a row that parse_vector refuses")


def _columns(label: str, header: list[str], state_names: Sequence[str], optional: Sequence[str] = ()) -> list[int]:
    """For each state component, the column holding it (the header names every one once;
    *header* is without the *optional* columns)."""
    if sorted(header) != sorted(state_names) or len(set(header)) != len(header):
        also = f" and optionally {' and '.join(optional)}" if optional else ""
        raise QueryError(f"{label}: line 1: header must name the columns {','.join(state_names)}{also} (in any order); got {','.join(header)[:200]}")
    return [header.index(name) for name in state_names]


def _height_value(label: str, lineno: int, text: str, heights: Sequence[float]) -> float:
    """The apex height in the height column of one line: one of *heights* (m)."""
    value = text.strip()
    listed = ", ".join(f"{y:g}" for y in heights)
    try:
        y = float(value)
    except ValueError:
        raise QueryError(f"{label}: line {lineno}: column {HEIGHT_COLUMN}: not a number: {value[:40]!r}; expected one of the apex heights {listed} m") from None
    if y not in [float(v) for v in heights]:
        raise QueryError(f"{label}: line {lineno}: column {HEIGHT_COLUMN}: apex height {value[:40]} is not one of the result's apex heights ({listed} m)")
    return y


def _stage_value(label: str, lineno: int, text: str, stage_count: int) -> int:
    """The stage in the stage column of one line: an integer from 0 to ``stage_count - 1``."""
    value = text.strip()
    if not (value.isascii() and value.isdigit()) or len(value) > 6:
        raise QueryError(f"{label}: line {lineno}: column {STAGE_COLUMN}: a stage is an integer from 0 to {stage_count - 1}; got {value[:40]!r}")
    stage = int(value)
    if stage >= stage_count:
        raise QueryError(f"{label}: line {lineno}: column {STAGE_COLUMN}: stage {stage} is out of range (stages 0 to {stage_count - 1})")
    return stage
