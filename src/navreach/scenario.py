"""Scenario files: YAML text to validated, immutable scenario objects.

This module is the only place in navreach that knows the YAML keys.  A scenario is either
the paper's sagittal hopper (``kind: hopper``, the default; Section 4 of Duperret &
Koditschek) or a general affine system ``q+ = A q + B u + c`` with polytopic controls,
domain, goal and obstacles (``kind: affine``).  Everything a user can get wrong in a file is
reported as a `ScenarioError` that names the file, the key path (``task.obstacle[0][1]``)
and the problem on one line.

The reader is bounded, so that no file can make it run out of time, memory or stack: a
scenario is a regular file of at most `MAX_SCENARIO_BYTES`, nested at most `MAX_NESTING`
levels deep, with numbers of magnitude at most `MAX_MAGNITUDE` and a step bound of at most
`MAX_STEPS`.

A hopper scenario has either one obstacle (``task.obstacle`` and ``task.direction``, as in
the paper) or an obstacle course (``task.obstacles``: obstacles 1..n in the order they are
crossed, each with its own direction).  `HopperModel.obstacles` holds them either way;
`HopperModel.course` tells the two forms apart.

The objects hold numbers exactly as the YAML parser produced them (``int`` or ``float``) in
tuples, so that they are hashable and compare by value.  The field names of `HopperModel`
and `AffineModel` follow the paper where it names the quantity (``sigma`` is
`HopperModel.direction`, ``u_T`` is `HopperModel.stance_time`, ``A``, ``B`` and so on).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import stat
import unicodedata
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import yaml

from navreach.choices import ScenarioKind, choice_values
from navreach.errors import GeometryError, ScenarioError, TerrainError, UnsupportedError
from navreach.geometry.arithmetic import FLOAT
from navreach.geometry.lowdim import cube_half_width, is_bounded
from navreach.geometry.planar import unit_rows
from navreach.limits import MAX_STEPS
from navreach.terrain import DEFAULT_THRESHOLD, Profile, ScanRule, detect_features, profile_from_polyline, scan_profile, stride_length
from navreach.tolerances import CONTAINS_TOL, INTERIOR_TOL
from navreach.vectors import Flaw, VectorFlaw, parse_vector

__all__ = [
    "Halfspaces",
    "Segment",
    "Obstacle",
    "HopperModel",
    "HopperSettings",
    "AffineModel",
    "Scenario",
    "load_scenario",
    "load_hopper",
    "load_terrain",
    "parse_scenario",
    "DEFAULT_GRAVITY",
    "MAX_SCENARIO_BYTES",
    "MAX_NESTING",
    "MAX_MAGNITUDE",
    "MAX_STEPS",
    "MIN_POSITIVE",
]

#: Gravitational acceleration g (m/s^2) used when a hopper scenario does not give one.
DEFAULT_GRAVITY: float = 9.81

_MIB = 2**20

#: The largest scenario file, in bytes (1 MiB).  The bundled scenarios are under 3 KB, and
#: PyYAML reads a MiB in several seconds, so the bound also bounds the time spent reading.
MAX_SCENARIO_BYTES: int = _MIB
_LIMIT = f"{MAX_SCENARIO_BYTES // _MIB} MiB"

#: The deepest nesting of lists and mappings in a scenario file.  A scenario needs six
#: levels (``task.obstacle[0][1][0]`` is the deepest value), a course seven
#: (``task.obstacles[0].segments[0][1][0]``); PyYAML's composer recurses
#: once per level, so this keeps a crafted file far from Python's recursion limit.
MAX_NESTING: int = 64

#: The largest magnitude of a number in a scenario file.  Below 2**53 (about 9.007e15)
#: every integer is exactly a double, so float and exact arithmetic read the same numbers.
MAX_MAGNITUDE: float = 1e15

#: The least value of a quantity that must be positive (gravity, stance time, the
#: metric's scales): with every number at most `MAX_MAGNITUDE`, it keeps the apex map,
#: the scaled coordinates z = q / metric and the exported float32 tables finite.
MIN_POSITIVE: float = 1e-6

#: An integer literal with more digits than this is not converted (see `_HugeInteger`);
#: such an integer is far above `MAX_MAGNITUDE` anyway.
_INTEGER_DIGITS = 100

_HOPPER_STATE_NAMES = ("x", "xdot")
_HOPPER_CONTROL_NAMES = ("u",)
_HOPPER_UNITS = ("m", "m/s")
_BARE_EXPONENT = re.compile(r"[-+]?[0-9]+[eE][-+]?[0-9]+")


# --------------------------------------------------------------------------------------
# Data classes
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Halfspaces:
    """The polytope ``{x : A x <= b}`` as plain tuples.

    Lists given to the constructor are converted to tuples.  At least one halfspace is
    required and every row of `A` must have the same length.

    Attributes
    ----------
    A
        The constraint rows, one tuple per halfspace.
    b
        The right-hand sides, one per row of `A`.
    """

    A: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]

    def __post_init__(self) -> None:
        A = tuple(tuple(row) for row in self.A)
        b = tuple(self.b)
        if not A or not A[0]:
            raise ValueError("a polytope needs at least one halfspace in at least one dimension")
        if any(len(row) != len(A[0]) for row in A):
            raise ValueError("every row of A must have the same length")
        if len(b) != len(A):
            raise ValueError(f"b has {len(b)} entries but A has {len(A)} rows")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "b", b)

    @property
    def dim(self) -> int:
        """The dimension of the space the polytope lives in (columns of `A`)."""
        return len(self.A[0])

    @classmethod
    def box(cls, lower: Sequence[float], upper: Sequence[float]) -> Halfspaces:
        """The box ``lower <= x <= upper``.

        Parameters
        ----------
        lower, upper
            The bounds, one per coordinate.

        Returns
        -------
        Halfspaces
            For each coordinate ``i`` in order, the row ``+e_i x <= upper[i]`` followed by
            the row ``-e_i x <= -lower[i]``.
        """
        if len(lower) != len(upper):
            raise ValueError(f"lower has {len(lower)} entries but upper has {len(upper)}")
        n = len(lower)
        rows: list[tuple[float, ...]] = []
        rhs: list[float] = []
        for i in range(n):
            unit = tuple(1.0 if j == i else 0.0 for j in range(n))
            rows.append(unit)
            rhs.append(upper[i])
            rows.append(tuple(-v if v else 0.0 for v in unit))
            # 0 - lower keeps a lower bound of 0.0 from turning into -0.0.
            rhs.append(0 - lower[i])
        return cls(tuple(rows), tuple(rhs))


@dataclass(frozen=True)
class Segment:
    """One obstacle line segment ``L(x_O1, x_O2)`` in the sagittal ``(x, y)`` plane.

    Attributes
    ----------
    start
        The endpoint ``x_O1``; lexicographically smaller than `end` (the paper's convention).
    end
        The endpoint ``x_O2``.
    """

    start: tuple[float, float]
    end: tuple[float, float]


@dataclass(frozen=True)
class Obstacle:
    """One obstacle of Section 4: ``p >= 1`` line segments, crossed in direction sigma.

    Attributes
    ----------
    segments
        The line segments ``L(x_O1, x_O2)`` that encode the obstacle.
    direction
        ``sigma``: +1 to cross it forwards in x, -1 to cross it backwards.
    name
        A name for messages and reports (a course's ``name`` key), or None.
    """

    segments: tuple[Segment, ...]
    direction: int
    name: str | None = None

    @property
    def x_range(self) -> tuple[float, float]:
        """``(x_min, x_max)``: the extent of the obstacle's segments in x."""
        xs = [x for seg in self.segments for x in (seg.start[0], seg.end[0])]
        return min(xs), max(xs)


@dataclass(frozen=True)
class HopperModel:
    """The sagittal hopper of Section 4 with its linear apex map (Equation 2).

    Attributes
    ----------
    apex_height
        The constant ballistic apex height ``y`` (m).
    touchdown_height
        The touchdown and liftoff height ``y_TD`` (m), below `apex_height`.
    stance_time
        The stance duration ``u_T`` (s), positive.
    accel_limits
        ``(u_min, u_max)``: the interval of average horizontal stance accelerations
        (m/s^2); it contains 0.
    gravity
        The gravitational acceleration ``g`` (m/s^2), positive.
    obstacles
        The obstacles in the order they are crossed: the one obstacle of the paper, or
        obstacles 1..n of a course.  Every endpoint lies below `apex_height`.
    domain
        ``((x_lo, x_hi), (xdot_lo, xdot_hi))``: the box of apex states considered.
    terrain
        The terrain profile as ``(x, y)`` points, for figures only, or None.
    course
        True for an obstacle course (``task.obstacles``), even of one obstacle; False for
        the paper's one-obstacle form (``task.obstacle`` and ``task.direction``).
    apex_heights
        The apex heights ``y_1 < ... < y_m`` of a scenario with apex-height modes
        (``hopper.apex_heights``, even of one height); empty for the paper's one constant
        apex height.  With heights, `apex_height` is the lowest of them.
    max_height_change
        The most the apex height may change in one stride (m), or None for any change
        (``hopper.max_height_change``; only with `apex_heights`).
    start_height
        The documented start's apex height (``start.height``, one of `apex_heights`), or
        None.
    """

    apex_height: float
    touchdown_height: float
    stance_time: float
    accel_limits: tuple[float, float]
    gravity: float
    obstacles: tuple[Obstacle, ...]
    domain: tuple[tuple[float, float], tuple[float, float]]
    terrain: tuple[tuple[float, float], ...] | None
    course: bool = False
    apex_heights: tuple[float, ...] = ()
    max_height_change: float | None = None
    start_height: float | None = None

    @property
    def heights(self) -> tuple[float, ...]:
        """The apex heights of the modes: `apex_heights`, or the one `apex_height`."""
        return self.apex_heights or (self.apex_height,)

    @property
    def direction(self) -> int:
        """``sigma`` of the one obstacle (not for a course: each of its obstacles has one).

        Raises
        ------
        UnsupportedError
            For a course.
        """
        return self._single().direction

    @property
    def obstacle(self) -> tuple[Segment, ...]:
        """The segments of the one obstacle (not for a course).

        Raises
        ------
        UnsupportedError
            For a course.
        """
        return self._single().segments

    def _single(self) -> Obstacle:
        if self.course:
            raise UnsupportedError(
                f"a one-obstacle computation is not yet supported for courses (this one has {_count(len(self.obstacles), 'obstacle')})"
            )
        return self.obstacles[0]


@dataclass(frozen=True)
class AffineModel:
    """A discrete-time affine control system ``q+ = A q + B u + c`` with polytopic sets.

    Attributes
    ----------
    A
        The ``n x n`` state matrix.
    B
        The ``n x m`` input matrix.
    c
        The constant term, ``n`` entries.
    controls
        The bounded, non-empty control set ``U`` in ``R^m``.
    domain
        The bounded state domain ``D`` in ``R^n``, with non-empty interior.
    goal
        The goal set ``G`` as a union of polytopes, each with non-empty interior.
    obstacles
        The obstacle set ``O`` as a union of polytopes (possibly none), each with non-empty
        interior.
    """

    A: tuple[tuple[float, ...], ...]
    B: tuple[tuple[float, ...], ...]
    c: tuple[float, ...]
    controls: Halfspaces
    domain: Halfspaces
    goal: tuple[Halfspaces, ...]
    obstacles: tuple[Halfspaces, ...]


@dataclass(frozen=True)
class Scenario:
    """A validated scenario file.

    Attributes
    ----------
    name
        The scenario's name (the file stem when the file does not give one).
    description
        Free text, possibly empty.
    kind
        ``"hopper"`` or ``"affine"``.
    max_steps
        ``K``, the largest number of steps the reach recursion computes.
    state_names
        One name per state component (``("x", "xdot")`` for the hopper).
    control_names
        One name per control component (``("u",)`` for the hopper).
    units
        One unit per state component (``("m", "m/s")`` for the hopper; may be empty
        strings for an affine system).
    hopper
        The hopper model when `kind` is ``"hopper"``, else None.
    affine
        The affine model when `kind` is ``"affine"``, else None.
    start
        A documented start state, one number per state component, or None.
    metric
        Positive per-component scales of the state space (all 1.0 unless given).
    disturbance
        The set W of a bounded additive disturbance on the map, ``q+ = f(q, u) + w`` with
        ``w in W`` (the ``disturbance`` key), or None for the nominal problem.  Bounded and
        non-empty; it may have empty interior (a point or a segment).
    source
        Where the text came from (the path as given, or ``"<string>"``), for messages.
    text
        The exact text that was parsed; for a scenario that reads a scan or detects its
        obstacles (``terrain: {points}``, ``obstacles: auto``), the same scenario resolved:
        the terrain's profile and the obstacles found in it, written out (so that a result
        file holds what was computed, and reads back without the scan).
    sha256
        The hex SHA-256 digest of `text` encoded as UTF-8.
    warnings
        One-line notices about things the parser fixed (for example reordered endpoints).
    start_stage
        The stage of `start` in an obstacle course (its ``start.stage`` key; 0 when not
        given, and always 0 for one obstacle).
    """

    name: str
    description: str
    kind: str
    max_steps: int
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    units: tuple[str, ...]
    hopper: HopperModel | None
    affine: AffineModel | None
    start: tuple[float, ...] | None
    metric: tuple[float, ...]
    disturbance: Halfspaces | None
    source: str
    text: str
    sha256: str
    warnings: tuple[str, ...]
    start_stage: int = 0

    def __repr__(self) -> str:
        from .summary import describe_scenario

        return describe_scenario(self)

    def _repr_html_(self) -> str:
        from .summary import scenario_html

        return scenario_html(self)

    @property
    def course(self) -> tuple[Obstacle, ...] | None:
        """The obstacles of an obstacle course in crossing order, or None for any other
        scenario (one obstacle, or an affine system)."""
        if self.hopper is None or not self.hopper.course:
            return None
        return self.hopper.obstacles

    @property
    def heights(self) -> tuple[float, ...] | None:
        """The apex heights of a scenario with apex-height modes (``hopper.apex_heights``),
        lowest first, or None for any other scenario (one apex height, or affine)."""
        if self.hopper is None or not self.hopper.apex_heights:
            return None
        return self.hopper.apex_heights

    def with_max_steps(self, k: int) -> Scenario:
        """Return a copy with another step bound ``K``.

        `text` and `sha256` still describe the file that was read.

        Parameters
        ----------
        k
            The new bound, an integer from 1 to `MAX_STEPS`.

        Raises
        ------
        ScenarioError
            If `k` is not an integer from 1 to `MAX_STEPS` (key ``max_steps``).
        """
        _Reader(self.source).max_steps(k, "max_steps")
        return dataclasses.replace(self, max_steps=k)


# --------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario file.

    Parameters
    ----------
    path
        The YAML file, read as UTF-8 (byte for byte: line endings are kept, so
        `Scenario.sha256` is the digest of the file).  It must be a regular file of at most
        `MAX_SCENARIO_BYTES`; a FIFO or a device is refused without reading from it.

    Returns
    -------
    Scenario
        The validated scenario, with `Scenario.source` set to ``str(path)``.

    Raises
    ------
    ScenarioError
        If the file cannot be read, is not a regular file, is too large, or does not
        validate.
    """
    # A file name need not be text (bytes that are not UTF-8 arrive as surrogates): the
    # source recorded in results and messages shows such bytes as U+FFFD.
    source = str(path).encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    data = _read_file(path, source)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, "", f"cannot read file: not UTF-8 text ({exc.reason} at byte {exc.start})") from exc
    return parse_scenario(text, source)


def parse_scenario(text: str, source: str = "<string>") -> Scenario:
    """Validate scenario text.

    Parameters
    ----------
    text
        The YAML document, at most `MAX_SCENARIO_BYTES` as UTF-8.
    source
        Where the text came from, used in messages and for the default name.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        On a YAML syntax error or any invalid or missing value.
    """
    reader = _Reader(source)
    if len(text.encode("utf-8", "surrogatepass")) > MAX_SCENARIO_BYTES:
        reader.fail("", f"the text is larger than {_LIMIT}, the most a scenario may be")
    top = reader.load_yaml(text)
    kind = _kind(reader, top.get("kind", ScenarioKind.HOPPER.value), "kind")
    layout = _KINDS[ScenarioKind(kind)]
    reader.dims.update(layout.dims)
    given = reader.section(top, "", layout.keys)
    fields = layout.fields(reader, given)
    if reader.from_terrain:
        text = _resolved_text(top, fields["hopper"], source, text, reader.scans)
    default_name = "scenario" if source == "<string>" else Path(source).stem
    return Scenario(
        name=default_name if given["name"] is None else given["name"],
        description=given["description"],
        kind=kind,
        source=source,
        text=text,
        sha256=hashlib.sha256(text.encode("utf-8")).hexdigest(),
        warnings=tuple(reader.warnings),
        **fields,
    )


def _read_file(path: str | os.PathLike[str], source: str) -> bytes:
    """The bytes of the regular file *path*, at most `MAX_SCENARIO_BYTES` of them.

    The file is opened without blocking and checked before anything is read, so that a
    FIFO with no writer or ``/dev/zero`` is refused instead of read forever.
    """
    too_large = ScenarioError(source, "", f"cannot read file: it is larger than {_LIMIT}, the most a scenario file may be")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise ScenarioError(source, "", f"cannot read file: {exc.strerror or exc}") from exc
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ScenarioError(source, "", f"cannot read file: it is {_file_type(info.st_mode)}, not a regular file")
        if info.st_size > MAX_SCENARIO_BYTES:
            raise too_large
        file = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with file:
        try:
            # One byte more than allowed tells a file that grew since fstat.
            data = file.read(MAX_SCENARIO_BYTES + 1)
        except OSError as exc:
            raise ScenarioError(source, "", f"cannot read file: {exc.strerror or exc}") from exc
    if len(data) > MAX_SCENARIO_BYTES:
        raise too_large
    return data


def _file_type(mode: int) -> str:
    """``"a folder"``, ``"a FIFO"`` and so on, for a file that is not a regular file."""
    for test, name in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "a special file"


# --------------------------------------------------------------------------------------
# Reading values at a key path
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _HugeInteger:
    """An integer written with more than `_INTEGER_DIGITS` digits, kept unconverted.

    Converting such a literal to `int` takes time that grows faster than its length, and
    no reader would accept the result: every number is at most `MAX_MAGNITUDE`.
    """

    digits: int
    negative: bool

    def __str__(self) -> str:
        sign = "a negative" if self.negative else "an"
        return f"{sign} integer of {self.digits} digits"


class _ScenarioLoader(yaml.SafeLoader):
    """PyYAML's safe loader, bounded: a repeated mapping key is an error, nesting deeper
    than `MAX_NESTING` is refused, and an integer literal of more than `_INTEGER_DIGITS`
    digits is not converted.

    Plain ``yaml.safe_load`` keeps the last of two equal keys without a word, which would
    let a typo-free but duplicated ``apex_height`` silently win; its composer recurses once
    per level of nesting, so deep nesting ends in a RecursionError.
    """

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._top_key = ""

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node | None:
        # The composer passes the key node as the index of a mapping value; remember the
        # top-level key, so that a message can say under which key the nesting is.
        if self._depth == 1 and isinstance(index, yaml.ScalarNode):
            self._top_key = str(index.value)
        self._depth += 1
        try:
            if self._depth > MAX_NESTING:
                raise _TooDeep(self._top_key, self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


class _TooDeep(yaml.YAMLError):
    """YAML nested deeper than `MAX_NESTING`, under the top-level key `key`."""

    def __init__(self, key: str, mark: yaml.Mark) -> None:
        super().__init__(key, mark)
        self.key = key
        self.mark = mark


def _construct_unique_mapping(loader: _ScenarioLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    loader.flatten_mapping(node)
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            duplicate = key in seen
        except TypeError:  # an unhashable key; construct_mapping reports it
            continue
        if duplicate:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


def _construct_bounded_int(loader: _ScenarioLoader, node: yaml.ScalarNode) -> int | _HugeInteger:
    text = str(node.value).strip()
    digits = text.lstrip("+-").replace("_", "").lstrip("0")
    if len(digits) > _INTEGER_DIGITS:
        return _HugeInteger(len(digits), text.startswith("-"))
    return loader.construct_yaml_int(node)


_ScenarioLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)
_ScenarioLoader.add_constructor("tag:yaml.org,2002:int", _construct_bounded_int)


def _describe(value: Any) -> str:
    """A short phrase for a YAML value of the wrong kind, for messages."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"the text {value!r}"
    if isinstance(value, list):
        return f"a list of {_count(len(value), 'item')}"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, _HugeInteger):
        return str(value)
    return f"{value!r}"


def _count(n: int, noun: str) -> str:
    """``"1 number"``, ``"2 numbers"``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _join(parent: str, child: Any) -> str:
    return f"{parent}.{child}" if parent else str(child)


#: How a value at a key path is read: ``read(reader, value, key_path)`` returns the checked
#: value or raises `ScenarioError`.
_Read = Callable[["_Reader", Any, str], Any]


@dataclass(frozen=True)
class _Optional:
    """A key that may be left out, and the value it then has (None: filled in later)."""

    read: _Read | Mapping[str, Any]
    default: Any = None


#: The keys of one mapping in a scenario file, in the order they are read: each maps to a
#: reader, to the table of a nested mapping, or to an `_Optional` of either.  The message
#: for an unknown key lists the required keys, then the optional ones, in table order.
_Table = Mapping[str, Any]


class _Reader:
    """Reads values at key paths of one source, raising `ScenarioError` on bad input.

    `dims` holds the dimensions that lengths may name: ``"n"`` (state) and ``"m"``
    (control), known once the system has been read.
    """

    def __init__(self, source: str) -> None:
        self.source = source
        self.warnings: list[str] = []
        self.dims: dict[str, int] = {}
        # Whether the scenario reads a scan or detects its obstacles (see _resolved_text),
        # and the scans it read: (the file as named in the scenario, SHA-256 of its bytes).
        self.from_terrain = False
        self.scans: list[tuple[str, str]] = []

    def error(self, key: str, problem: str) -> ScenarioError:
        return ScenarioError(self.source, key, problem)

    def fail(self, key: str, problem: str) -> NoReturn:
        raise self.error(key, problem)

    def warn(self, notice: str) -> None:
        self.warnings.append(notice)

    def dim(self, length: int | str) -> int:
        """*length* itself, or the dimension it names (``"n"`` or ``"m"``)."""
        return self.dims[length] if isinstance(length, str) else length

    def load_yaml(self, text: str) -> dict[Any, Any]:
        try:
            data = yaml.load(text, Loader=_ScenarioLoader)  # noqa: S506 - a SafeLoader subclass
        except _TooDeep as exc:
            where = f"at line {exc.mark.line + 1}, column {exc.mark.column + 1}"
            self.fail(exc.key, f"nested deeper than {MAX_NESTING} levels {where}")
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
            problem = " ".join(str(exc.problem or exc.context or "syntax error").split())
            self.fail("", f"invalid YAML{where}: {problem}")
        except yaml.YAMLError as exc:
            self.fail("", f"invalid YAML: {' '.join(str(exc).split())}")
        if not isinstance(data, dict):
            self.fail("", f"the top level must be a mapping of keys, got {_describe(data)}")
        return data

    def check_keys(self, given: dict[Any, Any], key: str, required: Sequence[str], optional: Sequence[str]) -> None:
        allowed = tuple(required) + tuple(optional)
        for name in given:
            if name not in allowed or not isinstance(name, str):
                self.fail(_join(key, name), f"unknown key; expected one of: {', '.join(allowed)}")
        for name in required:
            if name not in given:
                self.fail(_join(key, name), "missing required key")

    def mapping(self, value: Any, key: str, required: Sequence[str], optional: Sequence[str] = ()) -> dict[Any, Any]:
        if not isinstance(value, dict):
            self.fail(key, f"must be a mapping, got {_describe(value)}")
        self.check_keys(value, key, required, optional)
        return value

    def section(self, value: Any, key: str, table: _Table) -> dict[str, Any]:
        """Read the mapping *value* by *table*: every key of the table, in its order.

        Returns
        -------
        dict
            The value read for each key of *table*; the default of an optional key that
            is not given.
        """
        required = [name for name, spec in table.items() if not isinstance(spec, _Optional)]
        optional = [name for name, spec in table.items() if isinstance(spec, _Optional)]
        given = self.mapping(value, key, required, optional)
        out = {}
        for name, spec in table.items():
            if name not in given:
                out[name] = spec.default
                continue
            how = spec.read if isinstance(spec, _Optional) else spec
            here = _join(key, name)
            out[name] = self.section(given[name], here, how) if isinstance(how, Mapping) else how(self, given[name], here)
        return out

    def sequence(self, value: Any, key: str, what: str, min_len: int = 0) -> list[Any]:
        if not isinstance(value, list) or len(value) < min_len:
            self.fail(key, f"must be {what}, got {_describe(value)}")
        return value

    def number(self, value: Any, key: str) -> float:
        (number,) = parse_vector((value,), 1, lambda bad: self._bad_number(bad, key), keep_int=True, bound=MAX_MAGNITUDE)
        return number

    def positive(self, value: Any, key: str) -> float:
        """A number from `MIN_POSITIVE` up (gravity, stance time, touchdown height ...)."""
        number = self.number(value, key)
        if number <= 0:
            self.fail(key, f"must be positive, got {number}")
        if number < MIN_POSITIVE:
            self.fail(key, f"must be at least {MIN_POSITIVE:g}, got {number:g} (a smaller value overflows the sets' numbers)")
        return number

    def numbers(self, value: Any, key: str, length: int | str, form: str = "") -> tuple[float, ...]:
        """A list of *length* numbers (a length or the name of a dimension), kept as parsed."""
        count = self.dim(length)

        def error(bad: VectorFlaw) -> ScenarioError:
            if bad.index is None:
                shape = f" {form}" if form else ""
                return self.error(key, f"must be a list of {_count(count, 'number')}{shape}, got {_describe(value)}")
            return self._bad_number(bad, f"{key}[{bad.index}]")

        return parse_vector(value, count, error, keep_int=True, bound=MAX_MAGNITUDE)

    def _bad_number(self, bad: VectorFlaw, key: str) -> ScenarioError:
        value = bad.value
        if bad.kind is Flaw.NOT_FINITE:
            return self.error(key, f"must be finite, got {value}")
        if bad.kind is Flaw.TOO_LARGE or isinstance(value, _HugeInteger):
            return self.error(key, f"must be at most {MAX_MAGNITUDE:g} in magnitude, got {_describe(value)}")
        hint = ""
        if isinstance(value, str) and _BARE_EXPONENT.fullmatch(value.strip()):
            # PyYAML follows YAML 1.1, whose floats need a decimal point.
            hint = " (YAML reads an exponent number without a decimal point as text; write 1.0e-3, not 1e-3)"
        return self.error(key, f"must be a number, got {_describe(value)}{hint}")

    def point(self, value: Any, key: str) -> tuple[float, float]:
        return self.numbers(value, key, 2, "[x, y]")  # type: ignore[return-value]

    def interval(self, value: Any, key: str) -> tuple[float, float]:
        lo, hi = self.numbers(value, key, 2, "[lo, hi]")
        if not lo < hi:
            self.fail(key, f"empty interval: lo = {lo} is not below hi = {hi}")
        return lo, hi

    def matrix(
        self, value: Any, key: str, rows: int | str | None = None, cols: int | str | None = None
    ) -> tuple[tuple[float, ...], ...]:
        if not isinstance(value, list) or not value:
            self.fail(key, f"must be a non-empty list of rows, got {_describe(value)}")
        if rows is not None and len(value) != self.dim(rows):
            self.fail(key, f"must have {self.dim(rows)} rows (one per state), got {len(value)}")
        first = value[0]
        width = self.dim(cols) if cols is not None else (len(first) if isinstance(first, list) else 0)
        if width == 0:
            self.fail(f"{key}[0]", f"must be a non-empty list of numbers, got {_describe(first)}")
        return tuple(self.numbers(row, f"{key}[{i}]", width) for i, row in enumerate(value))

    def max_steps(self, value: Any, key: str) -> int:
        if (isinstance(value, _HugeInteger) and not value.negative) or (type(value) is int and value > MAX_STEPS):
            self.fail(key, f"must be at most {MAX_STEPS}, got {_describe(value)}")
        if type(value) is not int or value < 1:
            self.fail(key, f"must be an integer >= 1, got {_describe(value)}")
        return value

    def string(self, value: Any, key: str, allow_empty: bool = True, line: bool = True) -> str:
        """A string; *line*: one line (no control character at all), else text (tabs and
        newlines allowed).  Either way no NUL, no other control character and no lone
        surrogate, which no file format downstream can store."""
        if not isinstance(value, str):
            self.fail(key, f"must be a string, got {_describe(value)}")
        if not allow_empty and not value.strip():
            self.fail(key, "must not be empty")
        for ch in value:
            if (unicodedata.category(ch) in ("Cc", "Cs") and (line or ch not in "\t\n")):
                what = "a surrogate" if unicodedata.category(ch) == "Cs" else "a control character"
                kind = "one line of printable text" if line else "printable text"
                self.fail(key, f"must be {kind}; it has {what} (U+{ord(ch):04X})")
        return value

    def strings(self, value: Any, key: str, length: int | str) -> tuple[str, ...]:
        count = self.dim(length)
        if not isinstance(value, list) or len(value) != count:
            self.fail(key, f"must be a list of {_count(count, 'string')}, got {_describe(value)}")
        return tuple(self.string(item, f"{key}[{i}]") for i, item in enumerate(value))

    def names(self, value: Any, key: str, length: int | str) -> tuple[str, ...]:
        names = self.strings(value, key, length)
        for i, name in enumerate(names):
            if not name.strip():
                self.fail(f"{key}[{i}]", "must not be empty")
            if name in names[:i]:
                self.fail(f"{key}[{i}]", f"duplicate name {name!r}")
        return names


def _with(method: Callable[..., Any], *args: Any, **kwargs: Any) -> _Read:
    """The reader ``method(reader, value, key, *args, **kwargs)``: a `_Reader` method with
    its arguments after the key path fixed, for the tables."""
    return lambda r, value, key: method(r, value, key, *args, **kwargs)


# --------------------------------------------------------------------------------------
# Values with more to check than their type
# --------------------------------------------------------------------------------------


def _kind(r: _Reader, value: Any, key: str) -> str:
    if not isinstance(value, str) or value not in choice_values(ScenarioKind):
        r.fail(key, f"must be one of: {', '.join(choice_values(ScenarioKind))}")
    return value


def _direction(r: _Reader, value: Any, key: str) -> int:
    """The hopper's ``sigma``: the integer 1 or -1."""
    if type(value) is not int or value not in (1, -1):
        r.fail(key, f"must be 1 (forwards in x) or -1 (backwards), got {_describe(value)}")
    return value


def _bounds(r: _Reader, value: Any, key: str) -> tuple[float, float]:
    """``[lo, hi]`` with ``lo <= hi`` (a point is allowed)."""
    lo, hi = r.numbers(value, key, 2, "[lo, hi]")
    if lo > hi:
        r.fail(key, f"empty interval: lo = {lo} is above hi = {hi}")
    return lo, hi


def _obstacle(r: _Reader, value: Any, key: str) -> tuple[Segment, ...]:
    """Read the hopper's obstacle segments, putting each pair of endpoints in order."""
    items = r.sequence(value, key, "a non-empty list of segments [[x1, y1], [x2, y2]]", min_len=1)
    segments = []
    for i, item in enumerate(items):
        here = f"{key}[{i}]"
        if not isinstance(item, list) or len(item) != 2:
            r.fail(here, f"must be a segment [[x1, y1], [x2, y2]], got {_describe(item)}")
        first = r.point(item[0], f"{here}[0]")
        second = r.point(item[1], f"{here}[1]")
        if first == second:
            r.fail(here, f"has zero length (both endpoints are [{first[0]}, {first[1]}])")
        if second < first:
            # The paper's convention: x_O1 < x_O2 lexicographically.
            first, second = second, first
            r.warn(
                f"{here}: endpoints were not in lexicographic order; reordered to "
                f"[[{first[0]}, {first[1]}], [{second[0]}, {second[1]}]]"
            )
        segments.append(Segment(start=first, end=second))
    return tuple(segments)


def _apex_heights(r: _Reader, value: Any, key: str) -> tuple[float, ...]:
    """Read the apex heights of the modes: a non-empty list of numbers, strictly increasing."""
    items = r.sequence(value, key, "a non-empty list of apex heights [y_1, ..., y_m] (m)", min_len=1)
    heights = tuple(r.number(item, f"{key}[{i}]") for i, item in enumerate(items))
    for i in range(1, len(heights)):
        if not heights[i - 1] < heights[i]:
            same = "repeats" if heights[i - 1] == heights[i] else "is below"
            r.fail(f"{key}[{i}]", f"{heights[i]} {same} {key}[{i - 1}] = {heights[i - 1]}: list distinct heights from lowest to highest")
    return heights


def _course(r: _Reader, value: Any, key: str) -> tuple[Obstacle, ...]:
    """Read a course's obstacles (``task.obstacles``), each by `_COURSE_OBSTACLE`."""
    items = r.sequence(value, key, "a non-empty list of obstacles {direction, segments, name}", min_len=1)
    obstacles = []
    for i, item in enumerate(items):
        given = r.section(item, f"{key}[{i}]", _COURSE_OBSTACLE)
        obstacles.append(Obstacle(segments=given["segments"], direction=given["direction"], name=given["name"]))
    return tuple(obstacles)


def _task(r: _Reader, value: Any, key: str) -> dict[str, Any]:
    """Read a hopper's task: one obstacle by `_SINGLE_TASK`, or a course by `_COURSE_TASK`
    (the form with ``obstacles``)."""
    if isinstance(value, dict) and value.get("obstacles") == "auto":
        return r.section(value, key, _AUTO_TASK)
    if isinstance(value, dict) and "obstacles" in value:
        for single in ("obstacle", "direction"):
            if single in value:
                r.fail(
                    _join(key, single),
                    "give either obstacles (a course) or obstacle and direction (one obstacle), not both",
                )
        return r.section(value, key, _COURSE_TASK)
    return r.section(value, key, _SINGLE_TASK)


def _terrain(r: _Reader, value: Any, key: str) -> tuple[tuple[tuple[float, float], ...], Profile | None]:
    """Read the terrain: a polyline of at least two points ``[x, y]``, or a scan
    ``{points: scan.csv, ...}`` (see `_scan_terrain`); with the scan's profile, or None."""
    if isinstance(value, dict):
        profile = _scan_terrain(r, value, key)
        return profile.polyline(), profile
    items = r.sequence(value, key, "a list of at least 2 points [x, y], or a mapping {points: scan.csv}", min_len=2)
    return tuple(r.point(item, f"{key}[{i}]") for i, item in enumerate(items)), None


def _metric(r: _Reader, value: Any, key: str) -> tuple[float, ...]:
    """Read the per-component scales of the state: n positive numbers."""
    scales = r.numbers(value, key, "n")
    for i, scale in enumerate(scales):
        if scale <= 0:
            r.fail(f"{key}[{i}]", f"must be positive, got {scale}")
        if scale < MIN_POSITIVE:
            r.fail(f"{key}[{i}]", f"must be at least {MIN_POSITIVE:g}, got {scale:g} (a smaller scale overflows the margins in z = q / metric)")
    return scales


def _system(r: _Reader, value: Any, key: str) -> tuple[Any, Any, Any]:
    """Read ``{A, B, c}`` of ``q+ = A q + B u + c``; sets the dimensions n and m."""
    given = r.mapping(value, key, ("A", "B"), ("c",))
    A = r.matrix(given["A"], f"{key}.A")
    n = len(A)
    if len(A[0]) != n:
        r.fail(f"{key}.A", f"must be square, got {n} x {len(A[0])}")
    r.dims["n"] = n
    B = r.matrix(given["B"], f"{key}.B", rows="n")
    r.dims["m"] = len(B[0])
    c = r.numbers(given["c"], f"{key}.c", "n") if "c" in given else (0.0,) * n
    return A, B, c


def _polytope(dim: str, strict_box: bool, bounded: bool, interior: bool) -> _Read:
    """The reader of one polytope in the space of dimension *dim* (``"n"`` or ``"m"``).

    Either ``{A: [[..]], b: [..]}`` (meaning ``A x <= b``) or ``{lower: [..], upper: [..]}``;
    with `strict_box` a box needs ``lower < upper`` in every coordinate, else only
    ``lower <= upper``.  Checked by linear programming to be non-empty, and bounded or with
    interior as asked.
    """

    def read(r: _Reader, value: Any, key: str) -> Halfspaces:
        poly = _parse_polytope(r, value, key, r.dim(dim), strict_box)
        _check_polytope(r, poly, key, bounded=bounded, interior=interior)
        return poly

    return read


def _polytopes(dim: str, min_len: int) -> _Read:
    """The reader of a union of at least *min_len* polytopes, each with non-empty interior."""
    what = "a list of polytopes" if min_len == 0 else "a non-empty list of polytopes"
    piece = _polytope(dim, strict_box=True, bounded=False, interior=True)

    def read(r: _Reader, value: Any, key: str) -> tuple[Halfspaces, ...]:
        return tuple(piece(r, item, f"{key}[{i}]") for i, item in enumerate(r.sequence(value, key, what, min_len=min_len)))

    return read


def _parse_polytope(r: _Reader, value: Any, key: str, dim: int, strict_box: bool) -> Halfspaces:
    """Read ``{A: [[..]], b: [..]}`` (meaning ``A x <= b``) or ``{lower: [..], upper: [..]}``."""
    given = r.mapping(value, key, (), ("A", "b", "lower", "upper"))
    halfspace_form = "A" in given or "b" in given
    box_form = "lower" in given or "upper" in given
    if halfspace_form and box_form:
        r.fail(key, "give either A and b or lower and upper, not both")
    if not halfspace_form and not box_form:
        r.fail(key, "must be a polytope {A: [[...]], b: [...]} or a box {lower: [...], upper: [...]}")
    if halfspace_form:
        r.check_keys(given, key, ("A", "b"), ())
        A = r.matrix(given["A"], f"{key}.A", cols=dim)
        b = r.numbers(given["b"], f"{key}.b", len(A))
        for i, row in enumerate(A):
            if not any(row):
                r.fail(f"{key}.A[{i}]", "is all zero, which is not a halfspace")
        return Halfspaces(A, b)
    r.check_keys(given, key, ("lower", "upper"), ())
    lower = r.numbers(given["lower"], f"{key}.lower", dim)
    upper = r.numbers(given["upper"], f"{key}.upper", dim)
    for i, (lo, hi) in enumerate(zip(lower, upper)):
        if lo > hi or (strict_box and lo == hi):
            relation = "above" if lo > hi else "equal to"
            r.fail(key, f"empty interval in coordinate {i}: lower {lo} is {relation} upper {hi}")
    return Halfspaces.box(lower, upper)


def _check_polytope(r: _Reader, poly: Halfspaces, key: str, bounded: bool, interior: bool) -> None:
    """Check by linear programming that `poly` is non-empty (and bounded, with interior)."""
    radius = _chebyshev_radius(poly)
    if radius is None:
        r.fail(key, "is empty")
    if interior and radius <= INTERIOR_TOL:
        r.fail(key, "has empty interior")
    if bounded and not _is_bounded(poly):
        r.fail(key, "is unbounded")


def _chebyshev_radius(poly: Halfspaces) -> float | None:
    """The radius of the largest ball in `poly` (capped at 1), or None if it is empty.

    The sliver rule's LP, exactly in pure Python in one or two dimensions
    (:func:`navreach.geometry.lowdim.cube_half_width`), else with the geometry engine's
    LP; only ``radius > INTERIOR_TOL`` matters here.
    """
    exact = cube_half_width(poly.A, poly.b)
    if exact is not None:
        return None if exact < 0 else float(exact)
    from navreach.geometry.enumeration import chebyshev_ball

    radius, _ = chebyshev_ball(FLOAT, np.array(poly.A, dtype=float), np.array(poly.b, dtype=float))
    value = float(radius)  # type: ignore[arg-type]  # a float in float mode
    return None if value < 0 else value


def _is_bounded(poly: Halfspaces) -> bool:
    """Whether the non-empty `poly` is bounded (exactly in one or two dimensions, else
    cdd finds no rays)."""
    bounded = is_bounded(poly.A)
    if bounded is not None:
        return bounded
    from navreach.geometry.enumeration import h_to_v

    try:
        h_to_v(FLOAT, np.array(poly.A, dtype=float), np.array(poly.b, dtype=float))
    except GeometryError:
        return False
    return True


def _contains(poly: Halfspaces, point: Sequence[float]) -> bool:
    """Whether `point` lies within CONTAINS_TOL of every facet of `poly` (unit-norm rows)."""
    A, b = unit_rows(poly.A, poly.b)
    return bool(np.all(A @ np.array(point, dtype=float) - b <= CONTAINS_TOL))


# --------------------------------------------------------------------------------------
# The file format: the keys of each kind
# --------------------------------------------------------------------------------------

_COMMON_KEYS: _Table = {
    "kind": _Optional(_kind),
    "name": _Optional(_with(_Reader.string, allow_empty=False)),
    "description": _Optional(_with(_Reader.string, line=False), ""),
}

_HOPPER_DOMAIN: _Table = {name: _Reader.interval for name in _HOPPER_STATE_NAMES}

#: The task of the paper: one obstacle, crossed in one direction.
_SINGLE_TASK: _Table = {
    "direction": _direction,
    "obstacle": _obstacle,
    "domain": _HOPPER_DOMAIN,
    "max_steps": _Reader.max_steps,
}

#: One obstacle of a course: its segments, its own direction and an optional name.
_COURSE_OBSTACLE: _Table = {
    "direction": _direction,
    "segments": _obstacle,
    "name": _Optional(_with(_Reader.string, allow_empty=False)),
}

#: An obstacle course: obstacles 1..n in the order they are crossed.
_COURSE_TASK: _Table = {
    "obstacles": _course,
    "domain": _HOPPER_DOMAIN,
    "max_steps": _Reader.max_steps,
}

#: Obstacles from terrain (``obstacles: auto``): the features of the terrain, each crossed
#: in *direction*, found with the threshold and the ground run (see navreach.terrain).
_AUTO_TASK: _Table = {
    "obstacles": lambda r, value, key: value,
    "domain": _HOPPER_DOMAIN,
    "max_steps": _Reader.max_steps,
    "direction": _Optional(_direction, 1),
    "terrain_threshold": _Optional(_Reader.positive, DEFAULT_THRESHOLD),
    "ground_run": _Optional(_Reader.positive),
}

def _start_stage(r: _Reader, value: Any, key: str) -> int:
    """``start.stage``: an integer >= 0 (checked against the number of obstacles later)."""
    if type(value) is not int or value < 0:
        r.fail(key, f"must be an integer >= 0 (the stage of the start in the course), got {_describe(value)}")
    return value


#: A hopper scenario (Section 4 of the paper).
_HOPPER_FILE: _Table = {
    "hopper": {
        # One of the two: the paper's constant apex height, or the apex-height modes.
        "apex_height": _Optional(_Reader.number),
        "apex_heights": _Optional(_apex_heights),
        "touchdown_height": _Reader.number,
        "stance_time": _Reader.positive,
        "accel_limits": _with(_Reader.numbers, 2, "[u_min, u_max]"),
        # For obstacles from terrain; the touchdown height unless given.
        "leg_length": _Optional(_Reader.positive),
        "max_height_change": _Optional(_Reader.positive),
    },
    # One obstacle (_SINGLE_TASK) or an obstacle course (_COURSE_TASK).
    "task": _task,
    **_COMMON_KEYS,
    "gravity": _Optional(_Reader.positive, DEFAULT_GRAVITY),
    "terrain": _Optional(_terrain),
    # The start apex state; in a course also the stage it is in (default 0), with
    # apex-height modes the height it is at (default the lowest).
    "start": _Optional({**{name: _Reader.number for name in _HOPPER_STATE_NAMES}, "stage": _Optional(_start_stage, 0), "height": _Optional(_Reader.number)}),
    "metric": _Optional(_metric),
    # The disturbance box W: {x: [lo, hi], xdot: [lo, hi]} (m, m/s).
    "disturbance": _Optional({name: _bounds for name in _HOPPER_STATE_NAMES}),
}

#: An affine scenario ``q+ = A q + B u + c``; ``system`` is read first, as it gives n and m.
_AFFINE_FILE: _Table = {
    "system": _system,
    "controls": _polytope("m", strict_box=False, bounded=True, interior=False),
    "domain": _polytope("n", strict_box=True, bounded=True, interior=True),
    "goal": _polytopes("n", min_len=1),
    "max_steps": _Reader.max_steps,
    **_COMMON_KEYS,
    "obstacles": _Optional(_polytopes("n", min_len=0), ()),
    "state_names": _Optional(_with(_Reader.names, "n")),
    "control_names": _Optional(_with(_Reader.names, "m")),
    "units": _Optional(_with(_Reader.strings, "n")),
    "start": _Optional(_with(_Reader.numbers, "n")),
    "metric": _Optional(_metric),
    # The disturbance polytope W: bounded and non-empty, possibly a point or a segment.
    "disturbance": _Optional(_polytope("n", strict_box=False, bounded=True, interior=False)),
}


# --------------------------------------------------------------------------------------
# The two kinds: what the tables cannot say
# --------------------------------------------------------------------------------------


def _hopper_fields(r: _Reader, given: dict[str, Any]) -> dict[str, Any]:
    """The checks across keys of a hopper scenario, and its `Scenario` fields."""
    hop, task = given["hopper"], given["task"]
    heights, apex_key = _heights_of(r, hop)
    apex, touchdown = heights[0], hop["touchdown_height"]
    if not touchdown < apex:
        if hop["apex_heights"] is not None:
            r.fail(apex_key, f"must be above touchdown_height ({touchdown}), as every apex height must")
        r.fail("hopper.touchdown_height", f"must be below apex_height ({apex})")
    u_min, u_max = hop["accel_limits"]
    if u_min > u_max:
        r.fail("hopper.accel_limits", f"empty range: u_min = {u_min} is above u_max = {u_max}")
    if not u_min <= 0 <= u_max:
        # Section 4: the stance acceleration ranges over a closed interval containing zero.
        r.fail("hopper.accel_limits", f"must contain 0 (got [{u_min}, {u_max}])")
    terrain, profile = given["terrain"] if given["terrain"] is not None else (None, None)
    auto = task.get("obstacles") == "auto"
    r.from_terrain = auto or profile is not None
    if auto:
        found = _auto_obstacles(r, given, terrain, profile)
        # Several features make a course; one, the paper's one-obstacle form.
        rest = {name: value for name, value in task.items() if name != "obstacles"}
        task = {**rest, "obstacles": found} if len(found) > 1 else {**rest, "obstacle": found[0].segments, "direction": found[0].direction}
    course = "obstacles" in task
    if course:
        obstacles = task["obstacles"]
        segment_keys = [f"task.obstacles[{i}].segments[{j}]" for i, ob in enumerate(obstacles) for j in range(len(ob.segments))]
    else:
        obstacles = (Obstacle(segments=task["obstacle"], direction=task["direction"]),)
        segment_keys = [f"task.obstacle[{j}]" for j in range(len(task["obstacle"]))]
    tops = [max(seg.start[1], seg.end[1]) for ob in obstacles for seg in ob.segments]
    # Section 4 restricts apex heights to y > max(y_O1, y_O2) so that g_q^- and g_q^+ exist.
    highest, top_y = max(enumerate(tops), key=lambda item: item[1])
    if not apex > top_y:
        r.fail(
            apex_key,
            f"must be above every obstacle endpoint ({segment_keys[highest]} reaches y = {top_y})",
        )
    domain = tuple(task["domain"][name] for name in _HOPPER_STATE_NAMES)
    if course:
        _check_course(r, obstacles, domain[0])
    start, start_stage, start_height = None, 0, None
    if given["start"] is not None:
        start = tuple(given["start"][name] for name in _HOPPER_STATE_NAMES)
        start_height = given["start"]["height"]
        if start_height is not None and start_height not in (hop["apex_heights"] or ()):
            if hop["apex_heights"] is None:
                r.fail("start.height", "is only for apex-height modes (hopper.apex_heights)")
            listed = ", ".join(str(y) for y in heights)
            r.fail("start.height", f"{start_height} is not one of hopper.apex_heights ({listed})")
        for name, value, (lo, hi) in zip(_HOPPER_STATE_NAMES, start, domain):
            if not lo <= value <= hi:
                r.fail(f"start.{name}", f"{value} is outside task.domain.{name} [{lo}, {hi}]")
        start_stage = given["start"]["stage"]
        if start_stage >= len(obstacles):
            stages = f"a course of {len(obstacles)} obstacles has stages 0 to {len(obstacles) - 1}" if course else "one obstacle has the one stage 0"
            r.fail("start.stage", f"stage {start_stage} is out of range: {stages}")
    disturbance = None
    if given["disturbance"] is not None:
        bounds = [given["disturbance"][name] for name in _HOPPER_STATE_NAMES]
        disturbance = Halfspaces.box([lo for lo, _ in bounds], [hi for _, hi in bounds])
    model = HopperModel(
        apex_height=apex,
        touchdown_height=touchdown,
        stance_time=hop["stance_time"],
        accel_limits=(u_min, u_max),
        gravity=given["gravity"],
        obstacles=obstacles,
        domain=domain,  # type: ignore[arg-type]
        terrain=terrain,
        course=course,
        apex_heights=() if hop["apex_heights"] is None else heights,
        max_height_change=hop["max_height_change"],
        start_height=start_height,
    )
    return {
        "max_steps": task["max_steps"],
        "state_names": _HOPPER_STATE_NAMES,
        "control_names": _HOPPER_CONTROL_NAMES,
        "units": _HOPPER_UNITS,
        "hopper": model,
        "affine": None,
        "start": start,
        "start_stage": start_stage,
        "metric": _given_or(given["metric"], (1.0,) * len(_HOPPER_STATE_NAMES)),
        "disturbance": disturbance,
    }


def _heights_of(r: _Reader, hop: dict[str, Any]) -> tuple[tuple[float, ...], str]:
    """The apex heights (one, or the modes'), and the key of the lowest for messages.

    Exactly one of ``apex_height`` and ``apex_heights`` is given; ``max_height_change``
    only with the second.
    """
    one, many = hop["apex_height"], hop["apex_heights"]
    if one is not None and many is not None:
        r.fail("hopper.apex_heights", "give either apex_height (one apex height) or apex_heights (apex-height modes), not both")
    if many is None:
        if one is None:
            r.fail("hopper.apex_height", "missing required key (or give apex_heights, a list of apex heights)")
        if hop["max_height_change"] is not None:
            r.fail("hopper.max_height_change", "is only for apex-height modes (hopper.apex_heights)")
        return (one,), "hopper.apex_height"
    return many, "hopper.apex_heights[0]"


def _check_course(r: _Reader, obstacles: tuple[Obstacle, ...], x_domain: tuple[float, float]) -> None:
    """The checks across the obstacles of a course; every message names both obstacles.

    Names are unique; the domain contains every obstacle in x; no segment of one obstacle
    meets a segment of another; the obstacles are apart in x; they share one direction
    (after crossing an obstacle the hopper must not go back over it, and crossing the next
    one the other way would take it back over one of the two); and they are listed in the
    order they are crossed, each beyond the one before in that direction.
    """

    def label(i: int) -> str:
        name = obstacles[i].name
        return f"task.obstacles[{i}]" + (f" ({name})" if name is not None else "")

    for j, ob in enumerate(obstacles):
        for i in range(j):
            if ob.name is not None and ob.name == obstacles[i].name:
                r.fail(f"task.obstacles[{j}].name", f"duplicate name {ob.name!r} (also {label(i)})")
    lo, hi = x_domain
    for i, ob in enumerate(obstacles):
        a, b = ob.x_range
        if not lo <= a <= b <= hi:
            r.fail(
                f"task.obstacles[{i}]",
                f"spans x from {a} to {b}, outside task.domain.x [{lo}, {hi}]: the domain of a course must contain all its obstacles",
            )
    for j, ob in enumerate(obstacles):
        for i in range(j):
            for sj, seg in enumerate(ob.segments):
                for si, other in enumerate(obstacles[i].segments):
                    if _segments_meet(seg, other):
                        r.fail(
                            f"task.obstacles[{j}].segments[{sj}]",
                            f"meets task.obstacles[{i}].segments[{si}] of {label(i)}: the obstacles of a course must be apart",
                        )
    for j, ob in enumerate(obstacles):
        for i in range(j):
            (a, b), (c, d) = obstacles[i].x_range, ob.x_range
            if c <= b and a <= d:
                r.fail(
                    f"task.obstacles[{j}]",
                    f"overlaps {label(i)} in x ([{c}, {d}] and [{a}, {b}]): the obstacles of a course must be apart in x",
                )
    for j in range(1, len(obstacles)):
        before, ob = obstacles[j - 1], obstacles[j]
        if ob.direction != before.direction:
            r.fail(
                f"task.obstacles[{j}].direction",
                f"is {ob.direction} but {label(j - 1)} is crossed with direction {before.direction}: "
                "a course is crossed in one direction (turning back would cross an obstacle twice)",
            )
        (a, b), (c, d) = before.x_range, ob.x_range
        if (c < a) if before.direction == 1 else (d > b):
            way = "forwards in x, so at larger x" if before.direction == 1 else "backwards in x, so at smaller x"
            r.fail(
                f"task.obstacles[{j}]",
                f"is out of crossing order: it must lie beyond {label(j - 1)} in direction {before.direction} ({way}); "
                "list the obstacles in the order they are crossed",
            )


def _segments_meet(first: Segment, second: Segment) -> bool:
    """Whether two closed segments share a point, decided exactly in rationals."""
    p1, p2, q1, q2 = (tuple(Fraction(v) for v in point) for point in (first.start, first.end, second.start, second.end))

    def turn(o: tuple[Fraction, ...], p: tuple[Fraction, ...], q: tuple[Fraction, ...]) -> int:
        cross = (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])
        return (cross > 0) - (cross < 0)

    def within(o: tuple[Fraction, ...], p: tuple[Fraction, ...], q: tuple[Fraction, ...]) -> bool:
        # q on the line through o and p: is it between them?
        return min(o[0], p[0]) <= q[0] <= max(o[0], p[0]) and min(o[1], p[1]) <= q[1] <= max(o[1], p[1])

    d1, d2, d3, d4 = turn(q1, q2, p1), turn(q1, q2, p2), turn(p1, p2, q1), turn(p1, p2, q2)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return True
    return (
        (d1 == 0 and within(q1, q2, p1))
        or (d2 == 0 and within(q1, q2, p2))
        or (d3 == 0 and within(p1, p2, q1))
        or (d4 == 0 and within(p1, p2, q2))
    )


def _affine_fields(r: _Reader, given: dict[str, Any]) -> dict[str, Any]:
    """The checks across keys of an affine scenario, and its `Scenario` fields."""
    A, B, c = given["system"]
    n, m = r.dims["n"], r.dims["m"]
    domain = given["domain"]
    start = given["start"]
    if start is not None and not _contains(domain, start):
        r.fail("start", f"{list(start)} is outside the domain")
    model = AffineModel(A=A, B=B, c=c, controls=given["controls"], domain=domain, goal=given["goal"], obstacles=given["obstacles"])
    return {
        "max_steps": given["max_steps"],
        "state_names": _given_or(given["state_names"], tuple(f"q{i + 1}" for i in range(n))),
        "control_names": _given_or(given["control_names"], tuple(f"u{i + 1}" for i in range(m))),
        "units": _given_or(given["units"], ("",) * n),
        "hopper": None,
        "affine": model,
        "start": start,
        "metric": _given_or(given["metric"], (1.0,) * n),
        "disturbance": given["disturbance"],
    }


def _given_or(value: Any, default: Any) -> Any:
    """*value*, or *default* for an optional key that was not given (read as None)."""
    return default if value is None else value


@dataclass(frozen=True)
class _Layout:
    """One kind of scenario file: its keys, the dimensions known before reading them, and
    what checks the values across keys and builds the `Scenario` fields."""

    keys: _Table
    dims: Mapping[str, int]
    fields: Callable[[_Reader, dict[str, Any]], dict[str, Any]]


_KINDS: dict[ScenarioKind, _Layout] = {
    ScenarioKind.HOPPER: _Layout(_HOPPER_FILE, {"n": len(_HOPPER_STATE_NAMES), "m": len(_HOPPER_CONTROL_NAMES)}, _hopper_fields),
    # system sets n and m as it is read.
    ScenarioKind.AFFINE: _Layout(_AFFINE_FILE, {}, _affine_fields),
}


# --------------------------------------------------------------------------------------
# Obstacles from terrain (navreach.terrain has the rule)
# --------------------------------------------------------------------------------------

#: The keys of a scan terrain ``{points: scan.csv, ...}``, all but ``points`` optional.
_SCAN_KEYS = ("points", "bin_width", "quantile", "max_dropout", "min_returns")


def _scan_terrain(r: _Reader, value: dict[Any, Any], key: str) -> Profile:
    """The height profile of ``terrain: {points: FILE, bin_width, quantile, max_dropout,
    min_returns}``, the file resolved relative to the scenario file."""
    given = r.mapping(value, key, ["points"], _SCAN_KEYS[1:])
    name = r.string(given["points"], f"{key}.points", allow_empty=False)
    rule = {}
    for field_name in _SCAN_KEYS[1:]:
        if field_name not in given:
            continue
        here = f"{key}.{field_name}"
        if field_name == "min_returns":
            number = given[field_name]
            if type(number) is not int or number < 1:
                r.fail(here, f"must be an integer >= 1, got {_describe(number)}")
        elif field_name == "quantile":
            number = r.number(given[field_name], here)
            if not 0 <= number <= 1:
                r.fail(here, f"must be from 0 to 1, got {number}")
        elif field_name == "max_dropout":
            number = r.number(given[field_name], here)
            if number < 0:
                r.fail(here, f"must be 0 or more, got {number}")
        else:
            number = r.positive(given[field_name], here)
        rule[field_name] = number
    base = Path(r.source).parent if r.source != "<string>" else Path()
    try:
        profile = scan_profile(base / name, ScanRule(**rule))
    except TerrainError as exc:
        raise r.error(f"{key}.points", str(exc)) from None
    if profile.sha256 is not None:
        r.scans.append((name, profile.sha256))
    return profile


def _auto_obstacles(r: _Reader, given: dict[str, Any], terrain: Any, profile: Profile | None) -> tuple[Obstacle, ...]:
    """The obstacles of ``task.obstacles: auto``: the features of the terrain."""
    hop, task = given["hopper"], given["task"]
    key = "task.obstacles"
    if terrain is None:
        r.fail(key, "auto needs a terrain: a polyline [[x, y], ...] or {points: scan.csv}")
    ground_run = task["ground_run"]
    if ground_run is None:
        speed = max(abs(v) for v in task["domain"]["xdot"])
        ground_run = stride_length(hop["apex_height"], hop["touchdown_height"], hop["stance_time"], given["gravity"], speed)
    try:
        if profile is None:
            profile = profile_from_polyline(terrain, f"{r.source}: terrain")
        found = detect_features(
            profile, hop["leg_length"], hop["apex_height"], ground_run, task["terrain_threshold"], task["direction"], hop["touchdown_height"]
        )
    except TerrainError as exc:
        raise r.error(key, f"auto: {exc}") from None
    if not found.features:
        r.fail(key, f"auto: the terrain has no obstacle (nothing leaves the ground level by more than {task['terrain_threshold']:g} m)")
    if found.not_leapable:
        r.fail(key, "auto: " + "; ".join(f.describe(hop["apex_height"], found.leg_length) for f in found.not_leapable))
    return tuple(
        Obstacle(segments=tuple(Segment(start=a, end=b) for a, b in f.segments), direction=task["direction"], name=f.name)
        for f in found.features
    )


@dataclass(frozen=True)
class HopperSettings:
    """A hopper file's ``hopper`` mapping and ``gravity``: the robot without a task.

    Attributes
    ----------
    apex_height, touchdown_height, stance_time, accel_limits, gravity
        As in `HopperModel`.
    leg_length
        ``hopper.leg_length`` (m), or None: the touchdown height above the ground (see
        `navreach.terrain.detect_features`).
    source
        The file it was read from.
    """

    apex_height: float
    touchdown_height: float
    stance_time: float
    accel_limits: tuple[float, float]
    gravity: float
    leg_length: float | None
    source: str


def load_hopper(path: str | os.PathLike[str]) -> HopperSettings:
    """Read a hopper file: the ``hopper`` mapping of a scenario, and optionally ``gravity``
    (a whole hopper scenario is read too, and only those two keys are used).

    Raises
    ------
    ScenarioError
        If the file cannot be read or its hopper does not validate.
    """
    source = str(path).encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    try:
        text = _read_file(path, source).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, "", f"cannot read file: not UTF-8 text ({exc.reason} at byte {exc.start})") from exc
    reader = _Reader(source)
    top = reader.load_yaml(text)
    if "task" in top:
        parse_scenario(text, source)
        top = {name: top[name] for name in ("hopper", "gravity") if name in top}
    given = reader.section(top, "", {"hopper": _HOPPER_FILE["hopper"], "gravity": _HOPPER_FILE["gravity"]})
    hop = given["hopper"]
    if not hop["touchdown_height"] < hop["apex_height"]:
        reader.fail("hopper.touchdown_height", f"must be below apex_height ({hop['apex_height']})")
    u_min, u_max = hop["accel_limits"]
    if not u_min <= 0 <= u_max:
        reader.fail("hopper.accel_limits", f"must contain 0 (got [{u_min}, {u_max}])")
    return HopperSettings(
        apex_height=hop["apex_height"],
        touchdown_height=hop["touchdown_height"],
        stance_time=hop["stance_time"],
        accel_limits=(u_min, u_max),
        gravity=given["gravity"],
        leg_length=hop["leg_length"],
        source=source,
    )


def load_terrain(path: str | os.PathLike[str]) -> tuple[tuple[tuple[float, float], ...], Profile | None]:
    """Read the ``terrain`` key of a YAML file (a scenario file, or one with just that key):
    a polyline, or a scan ``{points: scan.csv, ...}`` resolved relative to the file.

    Returns
    -------
    tuple
        The polyline (for a scan, its profile's, as figures draw it) and the scan's profile,
        or None for a polyline.

    Raises
    ------
    ScenarioError
        If the file cannot be read, has no ``terrain`` or a bad one.
    """
    source = str(path).encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    try:
        text = _read_file(path, source).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, "", f"cannot read file: not UTF-8 text ({exc.reason} at byte {exc.start})") from exc
    reader = _Reader(source)
    top = reader.load_yaml(text)
    if "terrain" not in top:
        reader.fail("terrain", "missing required key: a polyline [[x, y], ...] or {points: scan.csv}")
    return _terrain(reader, top["terrain"], "terrain")


def _comment_safe(name: str) -> str:
    """*name* as one line of a YAML comment: JSON-quoted, so that no newline or control
    character of a file name can end the comment and add keys to the resolved text."""
    return json.dumps(name)


def _resolved_text(top: dict[Any, Any], model: HopperModel, source: str, original: str, scans: list[tuple[str, str]]) -> str:
    """The scenario *top* with its terrain as the profile's polyline and its obstacles as
    found: the same scenario, computable without the scan and without detection.

    Its header comments record the provenance: the SHA-256 of the *original* text and of
    each scan's bytes, so that a result says which file and which scan it was made from
    even though its own SHA-256 is that of the resolved text."""
    data = dict(top)
    data["terrain"] = [list(point) for point in (model.terrain or ())]
    task = {name: value for name, value in top["task"].items() if name not in ("obstacles", "direction", "terrain_threshold", "ground_run")}
    if model.course:
        task["obstacles"] = [
            {"name": ob.name, "direction": ob.direction, "segments": [[list(seg.start), list(seg.end)] for seg in ob.segments]}
            for ob in model.obstacles
        ]
    else:
        (ob,) = model.obstacles
        task["direction"] = ob.direction
        task["obstacle"] = [[list(seg.start), list(seg.end)] for seg in ob.segments]
    data["task"] = task
    header = f"# {Path(source).name}, resolved by navreach: the terrain's height profile and the obstacles found in it.\n"
    header += f"# original scenario text SHA-256 {hashlib.sha256(original.encode('utf-8', 'surrogatepass')).hexdigest()}\n"
    for name, digest in scans:
        header += f"# scan {_comment_safe(name)} SHA-256 {digest}\n"
    return header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
