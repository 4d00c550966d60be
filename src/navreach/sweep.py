"""Design studies: one scenario file, many scenarios, one table row each.

A *study file* (YAML) names a base scenario and axes over scalar key paths of it::

    base: gap.yaml                     # relative to the study file, or an inline mapping
    axes:
      - key: task.obstacle[0][1][0]    # the far rim of the gap
        from: 1.1
        to: 1.8
        step: 0.05
      - zip:                           # keys that move together: one value index for all
          - {key: hopper.accel_limits[0], values: [-0.5, -1.0]}
          - {key: hopper.accel_limits[1], values: [0.5, 1.0]}
    start:                             # optional: states evaluated in every scenario
      - {x: -0.5, xdot: 0.0}

Each axis is a list (``values``), a linspace (``from``, ``to``, ``num``) or a range
(``from``, ``to``, ``step``); the study is the full grid of its axes (a ``zip`` group is
one axis).  :func:`expand_study` writes every scenario's text and validates it with
:func:`navreach.scenario.parse_scenario` before anything is computed; the first bad one is
reported with its axis values.  :func:`compute_row` computes one scenario's row: the
measures of :data:`MEASURES` (areas of G, O, every R_k and P_k band and the winning set,
the fixed point) and, for each start state, its region, steps, robust u and margin.  For a
scenario with a disturbance the sets are the robust C_k (the ``robust`` column says so):
the R_k columns then hold C_k.

:func:`navreach.sweep_run.run_sweep` runs a study on a local process pool or on a
dask.distributed scheduler and keeps the table on disk (:mod:`navreach.sweep_table`),
resumable and never half written.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
import re
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .errors import NavreachError, ScenarioError, UnsupportedError
from .limits import MAX_SWEEP_ROWS
from .scenario import MAX_NESTING, MAX_SCENARIO_BYTES, Scenario, load_scenario, parse_scenario
from .tolerances import SWEEP_STEP_TOL

__all__ = [
    "Axis",
    "Study",
    "SweepTask",
    "SweepProgress",
    "SweepSummary",
    "MEASURES",
    "STATUSES",
    "load_study",
    "parse_study",
    "expand_study",
    "check_texts",
    "scenario_error",
    "compute_row",
    "row_columns",
]

#: A row's status: computed; the scenario's geometry refused by the problem builder (G
#: outside D, say); or the computation failed (the message says how).
STATUSES = ("ok", "invalid", "failed")

#: The measures of every row besides the per-k areas and the start states.
MEASURES = ("area_G", "area_O", "area_winning", "K", "fixed_point_k")

#: Digits kept of a value of a ``step`` range: ``0.1 + 2 * 0.1`` is written 0.3.
STEP_DIGITS = 12

_KEY_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*|\[[0-9]+\]")


@dataclass(frozen=True)
class Axis:
    """One axis of a study: the keys it sets and, for each value index, their values.

    ``values[i][j]`` is the value of ``keys[j]`` at index i (a plain axis has one key; a
    ``zip`` group several, all of the same length).
    """

    keys: tuple[str, ...]
    values: tuple[tuple[float, ...], ...]

    def __len__(self) -> int:
        return len(self.values)


@dataclass(frozen=True)
class Study:
    """A validated study file (before its scenarios are generated).

    Attributes
    ----------
    source
        The study file (or ``"<string>"``), for messages.
    base
        The base scenario, validated; its text is what the axes modify.
    base_mapping
        The base scenario's YAML as plain data.
    axes
        The axes, in the order of the file (the last one varies fastest).
    starts
        The start states evaluated in every row; when the file gives none, the base
        scenario's ``start`` (per generated scenario, so an axis may move it), if any.
    starts_from_scenario
        Whether `starts` is the scenario's own ``start`` key.
    """

    source: str
    base: Scenario
    base_mapping: dict[str, Any]
    axes: tuple[Axis, ...]
    starts: tuple[tuple[float, ...], ...]
    starts_from_scenario: bool

    @property
    def keys(self) -> tuple[str, ...]:
        """Every key path the study sets, axis by axis: the axis columns of the table."""
        return tuple(k for axis in self.axes for k in axis.keys)

    @property
    def size(self) -> int:
        """The number of scenarios (rows) of the full grid."""
        return math.prod(len(a) for a in self.axes)


@dataclass(frozen=True)
class SweepTask:
    """What a worker needs for one row: plain, picklable data, no file paths.

    ``key`` identifies the row's work (the SHA-256 of the scenario text, the arithmetic
    and the start states): a row of an earlier run with the same key is reused.
    """

    row: int
    values: tuple[float, ...]
    text: str
    source: str
    arithmetic: str
    starts: tuple[tuple[float, ...], ...]
    starts_from_scenario: bool
    max_k: int
    key: str


@dataclass(frozen=True)
class SweepProgress:
    """Passed to the progress callback after each row (and once at the start)."""

    done: int
    total: int
    reused: int
    failed: int


@dataclass(frozen=True)
class SweepSummary:
    """What :func:`run_sweep` did: rows in the table, computed now, reused from the file."""

    output: Path
    rows: int
    computed: int
    reused: int
    counts: dict[str, int]
    seconds: float
    compute_seconds: float
    workers: str


# --------------------------------------------------------------------------------------
# The study file
# --------------------------------------------------------------------------------------


class _StudyLoader(yaml.SafeLoader):
    """PyYAML's safe loader without aliases (a handful of anchors can stand for an
    exponential number of nodes once the base is copied) and with bounded nesting."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(None, None, "aliases (*name) are not allowed in a study file", event.start_mark)
        self._depth = getattr(self, "_depth", 0) + 1
        try:
            if self._depth > MAX_NESTING:
                raise yaml.composer.ComposerError(None, None, f"nested deeper than {MAX_NESTING} levels", self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def load_study(path: str | os.PathLike[str]) -> Study:
    """Read and validate a study file; a relative ``base`` path is read beside it.

    Raises
    ------
    ScenarioError
        One line naming the study file, the key and the problem (or the base scenario's
        own error).

    >>> import pathlib, tempfile
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (folder / "study.yaml").write_text("base: ../../scenarios/gap.yaml\\naxes: []\\n")
    >>> load_study(folder / "study.yaml")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    navreach.errors.ScenarioError: .../study.yaml: base: cannot read .../gap.yaml: ...
    """
    source = str(path)
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_SCENARIO_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(source, "", f"cannot read file: {exc.strerror or exc}") from None
    if len(data) > MAX_SCENARIO_BYTES:
        raise ScenarioError(source, "", f"the file is larger than {MAX_SCENARIO_BYTES} bytes, the most a study file may be")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, "", f"cannot read file: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    return parse_study(text, source, Path(path).parent)


def parse_study(text: str, source: str = "<string>", folder: str | os.PathLike[str] = ".") -> Study:
    """Validate study text; a ``base`` path is relative to *folder*.

    >>> study = parse_study('''
    ... base: {hopper: {apex_height: 0.65, touchdown_height: 0.32, stance_time: 0.2,
    ...                 accel_limits: [-0.5, 0.5]},
    ...        task: {direction: 1, obstacle: [[[1.0, 0.32], [1.3, 0.32]]],
    ...               domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}, max_steps: 3}}
    ... axes:
    ...   - {key: "task.obstacle[0][1][0]", from: 1.2, to: 1.4, num: 3}
    ... ''')
    >>> study.keys, study.size
    (('task.obstacle[0][1][0]',), 3)
    """
    try:
        top = yaml.load(text, Loader=_StudyLoader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ScenarioError(source, "", f"not valid YAML: {_flat(problem)}{where}") from None
    if not isinstance(top, dict):
        raise ScenarioError(source, "", "a study file is a mapping with the keys base and axes (start optional)")
    unknown = sorted(str(k) for k in top if k not in ("base", "axes", "start", "name", "description"))
    if unknown:
        raise ScenarioError(source, unknown[0], "unknown key (a study has base, axes and optionally start, name, description)")
    if "base" not in top:
        raise ScenarioError(source, "base", "missing: the base scenario, a file name or a mapping")
    base, mapping = _base(top["base"], source, Path(folder))
    if base.course is not None:
        raise UnsupportedError(f"{source}: base: sweeps of obstacle courses are not supported yet ({base.name!r} is a course)")
    axes = _axes(top.get("axes"), source, mapping)
    if math.prod(len(a) for a in axes) > MAX_SWEEP_ROWS:
        sizes = " x ".join(str(len(a)) for a in axes)
        raise ScenarioError(source, "axes", f"{sizes} = {math.prod(len(a) for a in axes)} scenarios, more than the {MAX_SWEEP_ROWS} a study may have")
    if "start" in top:
        starts = _starts(top["start"], source, base.state_names)
        from_scenario = False
    else:
        starts = (base.start,) if base.start is not None else ()
        from_scenario = base.start is not None
    return Study(source, base, mapping, tuple(axes), starts, from_scenario)


#: libyaml's emitter when PyYAML has it (ten times faster than the pure-Python one; the
#: text is the same YAML either way, and the scenario reader is what validates it).
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def _dump(mapping: Any) -> str:
    return yaml.dump(mapping, Dumper=_DUMPER, sort_keys=False, default_flow_style=None, width=1000)


def _flat(text: str) -> str:
    return " ".join(str(text).split())


def _base(value: Any, source: str, folder: Path) -> tuple[Scenario, dict[str, Any]]:
    if isinstance(value, str):
        path = Path(value) if Path(value).is_absolute() else folder / value
        if not path.is_file():
            raise ScenarioError(source, "base", f"cannot read {path}: no such file")
        base = load_scenario(path)
        text = base.text
    elif isinstance(value, dict):
        text = _dump(value)
        try:
            base = parse_scenario(text, f"{source}: base")
        except ScenarioError as exc:
            raise ScenarioError(source, _join("base", exc.key), exc.problem) from None
    else:
        raise ScenarioError(source, "base", "must be a scenario file name (relative to the study file) or a scenario mapping")
    mapping = yaml.safe_load(text)
    if not isinstance(mapping, dict):  # pragma: no cover - parse_scenario accepted it
        raise ScenarioError(source, "base", "the base scenario is not a mapping")
    return base, mapping


def _join(parent: str, key: str) -> str:
    if not key:
        return parent
    return f"{parent}{key}" if key.startswith("[") else f"{parent}.{key}"


def parse_key_path(path: str) -> tuple[str | int, ...]:
    """``"task.obstacle[0][1][0]"`` -> ``("task", "obstacle", 0, 1, 0)``.

    Raises
    ------
    ValueError
        When *path* is not names separated by dots, each followed by ``[i]`` indices.

    >>> parse_key_path("hopper.accel_limits[1]")
    ('hopper', 'accel_limits', 1)
    """
    parts: list[str | int] = []
    pos = 0
    expect_name = True
    while pos < len(path):
        if not expect_name and path[pos] == ".":
            pos += 1
            expect_name = True
            continue
        match = _KEY_PATH.match(path, pos)
        if match is None or (expect_name and match.group().startswith("[")) or (not expect_name and not match.group().startswith("[")):
            raise ValueError(f"not a key path at character {pos + 1}: {path!r} (names joined by dots, indices as [0])")
        token = match.group()
        parts.append(int(token[1:-1]) if token.startswith("[") else token)
        pos = match.end()
        expect_name = False
    if not parts or expect_name:
        raise ValueError(f"not a key path: {path!r} (names joined by dots, indices as [0])")
    return tuple(parts)


def _lookup(mapping: Any, parts: Sequence[str | int]) -> Any:
    """The value at *parts*; KeyError with a phrase when it is not there."""
    node = mapping
    for depth, part in enumerate(parts):
        here = "".join(f"[{p}]" if isinstance(p, int) else ("." if i else "") + p for i, p in enumerate(parts[:depth])) or "the top"
        if isinstance(part, int):
            if not isinstance(node, list):
                raise KeyError(f"{here} is not a list in the base scenario")
            if part >= len(node):
                raise KeyError(f"{here} has {len(node)} entries in the base scenario, no index {part}")
        elif not isinstance(node, dict) or part not in node:
            raise KeyError(f"no key {part!r} under {here} in the base scenario")
        node = node[part]
    return node


def _assign(mapping: Any, parts: Sequence[str | int], value: Any) -> None:
    node = mapping
    for part in parts[:-1]:
        node = node[part]
    node[parts[-1]] = value


def _axes(value: Any, source: str, mapping: dict[str, Any]) -> list[Axis]:
    if value is None:
        raise ScenarioError(source, "axes", "missing: a list of axes, each {key, values} or {key, from, to, num|step} or {zip: [...]}")
    if not isinstance(value, list) or not value:
        raise ScenarioError(source, "axes", "must be a non-empty list of axes")
    axes: list[Axis] = []
    seen: set[str] = set()
    for i, item in enumerate(value):
        where = f"axes[{i}]"
        if isinstance(item, dict) and "zip" in item:
            if set(item) != {"zip"}:
                raise ScenarioError(source, where, "a zip group has the one key zip, a list of axes")
            members = item["zip"]
            if not isinstance(members, list) or len(members) < 2:
                raise ScenarioError(source, f"{where}.zip", "must be a list of at least two axes that move together")
            parsed = [_axis(m, source, f"{where}.zip[{j}]", mapping) for j, m in enumerate(members)]
            lengths = {len(values) for _, values in parsed}
            if len(lengths) > 1:
                counts = ", ".join(f"{key}: {len(values)}" for key, values in parsed)
                raise ScenarioError(source, f"{where}.zip", f"the axes of a zip group need the same number of values ({counts})")
            keys = tuple(key for key, _ in parsed)
            values = tuple(zip(*(vals for _, vals in parsed)))
        else:
            key, vals = _axis(item, source, where, mapping)
            keys, values = (key,), tuple((v,) for v in vals)
        for key in keys:
            if key in seen:
                raise ScenarioError(source, where, f"the key {key} is set by two axes")
            seen.add(key)
        axes.append(Axis(keys, values))
    return axes


def _axis(item: Any, source: str, where: str, mapping: dict[str, Any]) -> tuple[str, tuple[float, ...]]:
    if not isinstance(item, dict) or "key" not in item:
        raise ScenarioError(source, where, "an axis is a mapping with key and values, or key, from, to and num or step")
    key = item["key"]
    if not isinstance(key, str):
        raise ScenarioError(source, f"{where}.key", "must be a key path such as hopper.accel_limits[1]")
    try:
        parts = parse_key_path(key)
        current = _lookup(mapping, parts)
    except (ValueError, KeyError) as exc:
        raise ScenarioError(source, f"{where}.key", str(exc.args[0])) from None
    if isinstance(current, bool) or not isinstance(current, (int, float)):
        raise ScenarioError(source, f"{where}.key", f"{key} is {type(current).__name__} in the base scenario, not a number: only scalar numbers can be swept")
    forms = {"values"}, {"from", "to", "num"}, {"from", "to", "step"}
    given = set(item) - {"key"}
    if given not in forms:
        raise ScenarioError(source, where, f"give values, or from, to and num, or from, to and step (got {', '.join(sorted(given)) or 'nothing'})")
    if "values" in item:
        raw = item["values"]
        if not isinstance(raw, list) or not raw:
            raise ScenarioError(source, f"{where}.values", "must be a non-empty list of numbers")
        values = tuple(_number(v, source, f"{where}.values[{j}]") for j, v in enumerate(raw))
    else:
        lo = _number(item["from"], source, f"{where}.from")
        hi = _number(item["to"], source, f"{where}.to")
        if "num" in item:
            num = item["num"]
            if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= MAX_SWEEP_ROWS:
                raise ScenarioError(source, f"{where}.num", f"must be a whole number from 1 to {MAX_SWEEP_ROWS}")
            values = tuple(lo + (hi - lo) * j / (num - 1) for j in range(num)) if num > 1 else (lo,)
            if num > 1:
                values = values[:-1] + (hi,)  # the end exactly as written
        else:
            step = _number(item["step"], source, f"{where}.step")
            if step == 0 or (hi - lo) / step < 0:
                raise ScenarioError(source, f"{where}.step", f"must be non-zero and lead from {lo:g} to {hi:g}")
            count = math.floor((hi - lo) / step + SWEEP_STEP_TOL) + 1
            if count > MAX_SWEEP_ROWS:
                raise ScenarioError(source, where, f"{count} values, more than the {MAX_SWEEP_ROWS} a study may have")
            values = tuple(float(f"{lo + j * step:.{STEP_DIGITS}g}") for j in range(count))
    if isinstance(current, int):
        if not all(float(v).is_integer() for v in values):
            raise ScenarioError(source, where, f"{key} is a whole number in the base scenario; every value must be one too")
        values = tuple(int(v) for v in values)
    return key, values


def _number(value: Any, source: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(source, key, f"must be a finite number, got {value!r}")
    return value


def _starts(value: Any, source: str, names: Sequence[str]) -> tuple[tuple[float, ...], ...]:
    if not isinstance(value, list) or not value:
        raise ScenarioError(source, "start", f"must be a non-empty list of states, each {{{', '.join(f'{n}: ...' for n in names)}}} or [{', '.join(names)}]")
    starts = []
    for i, item in enumerate(value):
        where = f"start[{i}]"
        if isinstance(item, dict):
            if set(item) != set(names):
                raise ScenarioError(source, where, f"needs exactly the keys {', '.join(names)}")
            state = tuple(float(_number(item[n], source, f"{where}.{n}")) for n in names)
        elif isinstance(item, list):
            if len(item) != len(names):
                raise ScenarioError(source, where, f"needs {len(names)} numbers ({', '.join(names)}), got {len(item)}")
            state = tuple(float(_number(v, source, f"{where}[{j}]")) for j, v in enumerate(item))
        else:
            raise ScenarioError(source, where, f"must be a mapping of {', '.join(names)} or a list of {len(names)} numbers")
        starts.append(state)
    return tuple(starts)


# --------------------------------------------------------------------------------------
# Generating the scenarios
# --------------------------------------------------------------------------------------


def expand_study(study: Study, arithmetic: str = "float", validate: bool = True) -> list[SweepTask]:
    """Every scenario of the full grid, written (and, unless not *validate*, validated) as
    tasks.  :func:`navreach.sweep_run.run_sweep` validates on its workers instead, with
    :func:`check_texts`: the scenario reader takes a few milliseconds per scenario.

    Raises
    ------
    ScenarioError
        For the first generated scenario that does not validate: one line with the study
        file, the axis values and the scenario reader's key and problem.
    """
    paths = [parse_key_path(k) for axis in study.axes for k in axis.keys]
    max_k = 0
    tasks = []
    for row, combo in enumerate(itertools.product(*(axis.values for axis in study.axes))):
        values = tuple(v for group in combo for v in group)
        mapping = copy.deepcopy(study.base_mapping)
        for parts, value in zip(paths, values):
            _assign(mapping, parts, value)
        text = _dump(mapping)
        task = SweepTask(row, values, text, f"{Path(study.source).name}#{row}", arithmetic, (), study.starts_from_scenario, 0, "")
        if validate:
            failure = check_texts([task])
            if failure is not None:
                raise scenario_error(study, task, *failure[1:])
        # the scenario's own start is in its text, and so in the key; the worker reads it
        starts = () if study.starts_from_scenario else study.starts
        max_k = max(max_k, int(_dig(mapping, ("task", "max_steps")) or 0))
        tasks.append(SweepTask(row, values, text, task.source, arithmetic, starts, study.starts_from_scenario, 0, _row_key(text, arithmetic, starts)))
    return [_with_max_k(t, max_k) for t in tasks]


def _dig(mapping: Any, parts: Sequence[str]) -> Any:
    for part in parts:
        if not isinstance(mapping, dict) or part not in mapping:
            return None
        mapping = mapping[part]
    return mapping


def check_texts(tasks: Sequence[SweepTask]) -> tuple[int, str, str] | None:
    """The first of *tasks* whose scenario text does not validate, as ``(row, key,
    problem)``, or None when all do.  Run on the workers, a chunk of tasks at a time.

    A generated scenario must be a one-obstacle scenario (the base is one, and no scalar
    turns it into a course) whose ``start``, when the study evaluates the scenario's own,
    is a state; the reader checks both.
    """
    for task in tasks:
        try:
            scenario = parse_scenario(task.text, task.source)
        except ScenarioError as exc:
            return task.row, exc.key, exc.problem
        if scenario.course is not None:  # pragma: no cover - a scalar cannot make a course
            return task.row, "task.obstacles", "a sweep of an obstacle course is not supported yet"
    return None


def scenario_error(study: Study, task: SweepTask, key: str, problem: str) -> ScenarioError:
    """The one-line error of a generated scenario that does not validate: the study file,
    the scenario's index and axis values, the reader's key and problem."""
    label = ", ".join(f"{k} = {v}" for k, v in zip(study.keys, task.values))
    return ScenarioError(study.source, "", f"scenario {task.row} ({label}): {key + ': ' if key else ''}{problem}")


def _with_max_k(task: SweepTask, max_k: int) -> SweepTask:
    return SweepTask(task.row, task.values, task.text, task.source, task.arithmetic, task.starts, task.starts_from_scenario, max_k, task.key)


def _row_key(text: str, arithmetic: str, starts: Sequence[Sequence[float]]) -> str:
    payload = json.dumps({"scenario": hashlib.sha256(text.encode("utf-8")).hexdigest(), "arithmetic": arithmetic, "starts": [list(s) for s in starts]})
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()


def row_columns(study: Study, max_k: int) -> list[tuple[str, str]]:
    """The table's columns as ``(name, type)``, type one of int, float, str, bool.

    The axis columns come first, named by their key paths; then the row's bookkeeping,
    the measures, ``area_R{k}`` and ``area_P{k}`` for k = 0 .. the largest K of the study
    (empty beyond a row's own last k), and four columns per start state.
    """
    cols: list[tuple[str, str]] = [("row", "int")]
    cols += [(k, "float") for k in study.keys]
    cols += [("status", "str"), ("message", "str"), ("seconds", "float"), ("cpu_seconds", "float"), ("arithmetic", "str"), ("robust", "bool")]
    cols += [("area_G", "float"), ("area_O", "float"), ("area_winning", "float"), ("K", "int"), ("fixed_point_k", "int")]
    cols += [(f"area_R{k}", "float") for k in range(max_k + 1)]
    cols += [(f"area_P{k}", "float") for k in range(max_k + 1)]
    for i in range(len(study.starts)):
        cols += [(f"start{i}_region", "str"), (f"start{i}_steps", "int"), (f"start{i}_u", "float"), (f"start{i}_margin", "float")]
    cols += [("scenario_sha256", "str"), ("key", "str"), ("navreach_version", "str")]
    return cols


# --------------------------------------------------------------------------------------
# One row (run in the workers)
# --------------------------------------------------------------------------------------


def compute_row(task: SweepTask) -> dict[str, Any]:
    """Compute one scenario's row.  Never raises for a scenario's own trouble: a
    scenario whose geometry the problem builder refuses is ``invalid``, a computation that
    fails is ``failed``, each with the one-line message.

    The row holds plain Python values (int, float, str, bool, None), so that every
    executor returns the same row bit for bit.
    """
    from ._version import __version__

    t0, c0 = time.perf_counter(), time.process_time()
    row: dict[str, Any] = {"row": task.row, "arithmetic": task.arithmetic, "key": task.key, "navreach_version": __version__}
    row["scenario_sha256"] = hashlib.sha256(task.text.encode("utf-8")).hexdigest()
    try:
        row.update(_measures(task))
        row["status"], row["message"] = "ok", None
    except ScenarioError as exc:
        row["status"], row["message"] = "invalid", _flat(str(exc))
    except NavreachError as exc:
        row["status"], row["message"] = "failed", _flat(str(exc))
    except Exception as exc:  # a bug: the row says so, the sweep goes on
        last = traceback.extract_tb(exc.__traceback__)[-1]
        row["status"], row["message"] = "failed", f"internal error: {type(exc).__name__}: {_flat(str(exc))[:300]} ({Path(last.filename).name}:{last.lineno})"
    row["seconds"] = time.perf_counter() - t0
    row["cpu_seconds"] = time.process_time() - c0
    return row


def _measures(task: SweepTask) -> dict[str, Any]:
    from .control import choose_control, classify_state, control_relation
    from .result import ReachResult, compute_reach

    scenario = parse_scenario(task.text, task.source)
    result = compute_reach(scenario, task.arithmetic)
    assert isinstance(result, ReachResult)  # courses are refused when the study is read
    sets = result.sets
    row: dict[str, Any] = {
        "robust": bool(result.robust),
        "area_G": float(result.problem.goal.volume()),
        "area_O": float(result.problem.obstacle.volume()),
        "area_winning": float(sum(float(P.volume()) for P in sets.P)),
        "K": int(sets.K),
        "fixed_point_k": int(sets.K) if sets.fixed_point else None,
    }
    for k in range(task.max_k + 1):
        row[f"area_R{k}"] = float(sets.R[k].volume()) if k <= sets.K else None
        row[f"area_P{k}"] = float(sets.P[k].volume()) if k <= sets.K else None
    starts = task.starts
    if task.starts_from_scenario and scenario.start is not None:
        starts = (scenario.start,)
    for i, state in enumerate(starts):
        region, steps = classify_state(result, state)
        u = margin = None
        if region == "reachable" and steps is not None:
            try:
                choice = choose_control(result, state, steps, control_relation(result, state, steps)[1])
                u = float(choice.u) if not isinstance(choice.u, tuple) else float(choice.u[0])
                margin = float(choice.margin)
            except NavreachError:  # on the boundary within rounding: no u to report
                pass
        row[f"start{i}_region"] = region
        row[f"start{i}_steps"] = None if steps is None else int(steps)
        row[f"start{i}_u"] = u
        row[f"start{i}_margin"] = margin
    return row
