"""Reading and writing a :class:`~navreach.result.ReachResult` as an HDF5 file.

The layout (format version :data:`FORMAT_VERSION`) is specified in ``docs/hdf5-format.md``.
In short: every group carries a ``navreach-type`` and a ``navreach-version`` attribute;
the root records the software version, the scenario text and its SHA-256; every set is
stored in H-representation ``A x <= b`` together with its vertices, as float64 arrays and,
in exact mode, also as ``"p/q"`` strings that restore the rationals without loss.

Files are written atomically: to a temporary file in the target's folder, then renamed
over the target, so that a failed write leaves no half-written file behind and leaves an
existing file untouched.

This is the only module that imports h5py.
"""

from __future__ import annotations

import os
from fractions import Fraction
from typing import Any, Callable

import h5py
import numpy as np

from .files import atomic_output, refuse_inputs_as_outputs
from .errors import FormatError, ScenarioError
from .geometry import AffineSystem, Arithmetic, Polytope, Union, arithmetic
from .course import CourseSets, StageSets
from .problem import CourseProblem, CourseStage, NavigationProblem
from .reach import ReachSets
from .result import CourseResult, ReachResult
from .scenario import Scenario, parse_scenario

__all__ = ["FORMAT_VERSION", "write_result", "read_result"]

#: The layout version this navreach writes; it reads every version up to this one.
#: Version 2 added robust results (``robust`` attribute, groups ``W``, ``C`` and ``E``);
#: a nominal result is laid out as in version 1.  Version 3 added obstacle courses (root
#: attribute ``stages``, group ``course``); other results are laid out as in version 2.
FORMAT_VERSION = 3

#: Attribute names every group carries (anndata's convention, with our prefix).
TYPE_ATTR = "navreach-type"
VERSION_ATTR = "navreach-version"

#: ``repeats`` attribute value standing for ``ReachSets.repeats is None``.
NO_REPEAT = -1

_STR = h5py.string_dtype(encoding="utf-8")


# ======================================================================================
# Writing
# ======================================================================================


def write_result(result: ReachResult | CourseResult, path: str | os.PathLike[str]) -> None:
    """Write *result* to the HDF5 file *path* (format version :data:`FORMAT_VERSION`).

    The file is written to a temporary file in the same folder and renamed to *path*
    only when complete: on any failure the temporary file is removed, no file appears at
    *path*, and a file already there is left as it was.

    Parameters
    ----------
    result
        A result from :func:`navreach.compute_reach` (or :func:`read_result`).
    path
        The output file; it is replaced if it exists.

    Raises
    ------
    NavreachError
        If the folder does not exist or the file cannot be written.
    """
    if result.scenario.source != "<string>":
        refuse_inputs_as_outputs([path], [result.scenario.source])
    with atomic_output(path) as tmp:
        with h5py.File(tmp, "w") as f:
            _write_root(f, result)


def _mark(group: h5py.Group, kind: str) -> None:
    group.attrs[TYPE_ATTR] = kind
    group.attrs[VERSION_ATTR] = np.int64(FORMAT_VERSION)


def _write_root(f: h5py.File, result: ReachResult | CourseResult) -> None:
    scenario, sets = result.scenario, result.sets
    _mark(f, "result")
    attrs = f.attrs
    attrs["navreach_version"] = str(result.navreach_version)
    attrs["scenario_name"] = scenario.name
    attrs["scenario_kind"] = scenario.kind
    attrs["scenario_source"] = scenario.source
    attrs["scenario_text"] = scenario.text
    attrs["scenario_sha256"] = scenario.sha256
    attrs["arithmetic"] = result.arithmetic
    attrs["max_steps"] = np.int64(result.max_steps)
    attrs["steps"] = np.int64(sets.K)
    attrs["fixed_point"] = np.bool_(sets.fixed_point)
    attrs["repeats"] = np.int64(NO_REPEAT if sets.repeats is None else sets.repeats)
    attrs["seconds"] = np.float64(result.seconds)
    attrs["robust"] = np.bool_(sets.robust)
    for key in ("state_names", "control_names", "units"):
        attrs.create(key, np.array(list(getattr(scenario, key)), dtype=object), dtype=_STR)

    exact = arithmetic(result.arithmetic).exact
    problem = result.problem
    _write_system(f.create_group("system"), problem.system, exact)
    g = f.create_group("sets")
    _mark(g, "sets")
    _write_polytope(g.create_group("U"), problem.controls, exact)
    _write_polytope(g.create_group("D"), problem.domain, exact)
    if isinstance(result, CourseResult):
        _write_course(f, g, result, exact)
        return
    _write_union(g.create_group("G"), problem.goal, exact)
    _write_union(g.create_group("O"), problem.obstacle, exact)
    if sets.E is not None:
        assert problem.disturbance is not None
        _write_polytope(g.create_group("W"), problem.disturbance, exact)
        _write_sequence(g.create_group("C"), sets.R, exact)
        _write_sequence(g.create_group("E"), sets.E, exact)
    else:
        _write_sequence(g.create_group("R"), sets.R, exact)
    _write_sequence(g.create_group("P"), sets.P, exact)
    g.create_dataset("step_seconds", data=np.asarray(sets.step_seconds, dtype=np.float64).reshape(-1))


def _write_course(f: h5py.File, sets_group: h5py.Group, result: CourseResult, exact: bool) -> None:
    """The stages of an obstacle course: root attribute ``stages`` and group ``course``
    (``docs/hdf5-format.md``, "Obstacle courses")."""
    f.attrs["stages"] = np.int64(len(result.problem.stages))
    sets_group.create_dataset("step_seconds", data=np.asarray(result.sets.step_seconds, dtype=np.float64).reshape(-1))
    course = f.create_group("course")
    _mark(course, "course")
    course.attrs["stages"] = np.int64(len(result.problem.stages))
    for stage in result.stages:
        g = course.create_group(str(stage.index))
        _mark(g, "stage")
        g.attrs["name"] = stage.name
        g.attrs["direction"] = np.int64(stage.problem.direction)
        unions = (
            ("G", stage.goal),
            ("O", stage.obstacle),
            ("B", stage.back),
            ("A", stage.avoid),
            ("L", stage.leap),
            ("W", stage.won),
            ("DL", stage.deadlock),
        )
        for key, union in unions:
            _write_union(g.create_group(key), union, exact)
        _write_sequence(g.create_group("R"), stage.R, exact)
        _write_sequence(g.create_group("P"), stage.P, exact)
        alone = g.create_group("alone")
        _mark(alone, "alone")
        alone.attrs["steps"] = np.int64(stage.alone.K)
        alone.attrs["fixed_point"] = np.bool_(stage.alone.fixed_point)
        alone.attrs["repeats"] = np.int64(NO_REPEAT if stage.alone.repeats is None else stage.alone.repeats)
        _write_sequence(alone.create_group("R"), stage.alone.R, exact)
        _write_sequence(alone.create_group("P"), stage.alone.P, exact)
        _write_union(alone.create_group("W"), stage.sets.alone_won, exact)
        alone.create_dataset("step_seconds", data=np.asarray(stage.alone.step_seconds, dtype=np.float64).reshape(-1))


def _write_array(group: h5py.Group, name: str, values: np.ndarray, exact: bool) -> None:
    """Dataset *name* (float64) and, in exact mode, *name*_exact ("p/q" strings)."""
    values = np.asarray(values)
    group.create_dataset(name, data=_floats(values))
    if exact:
        # Fraction(v) is exact for Fractions, ints and floats alike, so nothing is rounded.
        strings = np.array([str(Fraction(v)) for v in values.ravel()], dtype=object).reshape(values.shape)
        group.create_dataset(f"{name}_exact", data=strings, dtype=_STR)


def _floats(values: np.ndarray) -> np.ndarray:
    if values.dtype == np.float64:
        return values
    return np.array([float(v) for v in values.ravel()], dtype=np.float64).reshape(values.shape)


def _write_system(group: h5py.Group, system: AffineSystem, exact: bool) -> None:
    _mark(group, "system")
    _write_array(group, "A", system.A, exact)
    _write_array(group, "B", system.B, exact)
    _write_array(group, "c", system.c, exact)


def _write_polytope(group: h5py.Group, p: Polytope, exact: bool) -> None:
    _mark(group, "polytope")
    group.attrs["dim"] = np.int64(p.dim)
    group.attrs["minimal"] = np.bool_(p._minimal)
    _write_array(group, "A", p.A, exact)
    _write_array(group, "b", p.b, exact)
    # Vertices are stored so that reading needs no vertex enumeration.
    _write_array(group, "vertices", np.asarray(p.vertices).reshape(-1, p.dim), exact)


def _write_union(group: h5py.Group, u: Union, exact: bool) -> None:
    _mark(group, "union")
    group.attrs["pieces"] = np.int64(len(u.pieces))
    group.attrs["dim"] = np.int64(u.dim)
    for i, p in enumerate(u.pieces):
        _write_polytope(group.create_group(str(i)), p, exact)


def _write_sequence(group: h5py.Group, unions: list[Union], exact: bool) -> None:
    _mark(group, "union-sequence")
    group.attrs["count"] = np.int64(len(unions))
    for k, u in enumerate(unions):
        _write_union(group.create_group(str(k)), u, exact)


# ======================================================================================
# Reading
# ======================================================================================


class _Damaged(Exception):
    """A structural problem found while reading; becomes a FormatError with the path."""


def read_result(path: str | os.PathLike[str]) -> ReachResult | CourseResult:
    """Read a result written by :func:`write_result` (a :class:`CourseResult` for a course).

    The sets come back exactly as written (bit for bit in float mode, the same rationals
    in exact mode) with their vertices, so nothing is recomputed; the scenario is parsed
    again from the stored text.

    Parameters
    ----------
    path
        The HDF5 file.

    Raises
    ------
    FormatError
        If the file is missing, is not a navreach result file, was written by a newer
        navreach, or is damaged or truncated.
    """
    where = str(path)
    if not os.path.exists(path):
        raise FormatError(f"{where}: no such file")
    if os.path.isdir(path):
        raise FormatError(f"{where}: not an HDF5 file (it is a folder)")
    try:
        is_hdf5 = h5py.is_hdf5(path)
    except OSError as exc:
        raise FormatError(f"{where}: cannot read: {_os_detail(exc)}") from exc
    if not is_hdf5:
        raise FormatError(f"{where}: not an HDF5 file")
    try:
        with h5py.File(path, "r") as f:
            _check_root(f, where)
            return _read_root(f, where)
    except FormatError:
        raise
    except _Damaged as exc:
        raise FormatError(f"{where}: damaged or truncated navreach file: {_one_line(str(exc))}") from exc
    except (OSError, KeyError, ValueError, TypeError, IndexError) as exc:
        raise FormatError(f"{where}: damaged or truncated navreach file: {_detail(exc)}") from exc


def _check_root(f: h5py.File, where: str) -> None:
    kind = f.attrs.get(TYPE_ATTR)
    if kind is None:
        raise FormatError(f"{where}: not a navreach result file")
    kind = _as_str(kind)
    if kind != "result":
        raise FormatError(f"{where}: not a navreach result file (navreach-type {kind!r})")
    version = _version(f)
    if version > FORMAT_VERSION:
        raise FormatError(
            f"{where}: written by a newer navreach (format version {version}); "
            f"this navreach reads format versions up to {FORMAT_VERSION}"
        )


def _version(group: h5py.Group) -> int:
    raw = group.attrs.get(VERSION_ATTR)
    if raw is None:
        raise _Damaged(f"group {group.name} has no {VERSION_ATTR} attribute")
    version = _as_int(raw)
    if version < 1:
        raise _Damaged(f"group {group.name} has an unknown {VERSION_ATTR} {version}")
    return version


def _read_root(f: h5py.File, where: str) -> ReachResult | CourseResult:
    name = _as_str(_attr(f, "arithmetic"))
    try:
        arith = arithmetic(name)
    except ValueError:
        raise _Damaged(f"unknown arithmetic {name!r}") from None
    text = _as_str(_attr(f, "scenario_text"))
    source = _as_str(_attr(f, "scenario_source"))
    sha = _as_str(_attr(f, "scenario_sha256"))
    max_steps = _as_int(_attr(f, "max_steps"))
    try:
        scenario = parse_scenario(text, source)
        if scenario.max_steps != max_steps:
            scenario = scenario.with_max_steps(max_steps)
    except ScenarioError as exc:
        raise FormatError(f"{where}: the stored scenario does not validate: {_one_line(str(exc))}") from exc
    if scenario.sha256 != sha:
        raise _Damaged("the stored scenario text does not match its SHA-256")

    system = _read_system(_group(f, "system", "system"), arith)
    sets_group = _group(f, "sets", "sets")
    controls = _read_polytope(_group(sets_group, "U", "polytope"), arith)
    domain = _read_polytope(_group(sets_group, "D", "polytope"), arith)
    if "stages" in f.attrs:
        # An obstacle course: its sets are stage by stage, in /course.
        return _read_course(f, sets_group, scenario, arith, system, controls, domain)
    goal = _read_union(_group(sets_group, "G", "union"), arith)
    obstacle = _read_union(_group(sets_group, "O", "union"), arith)
    # Format 1 has no robust attribute: its results are all nominal.
    robust = _version(f) >= 2 and bool(_attr(f, "robust"))
    disturbance, E = None, None
    if robust:
        disturbance = _read_polytope(_group(sets_group, "W", "polytope"), arith)
        R = _read_sequence(_group(sets_group, "C", "union-sequence"), arith)
        E = _read_sequence(_group(sets_group, "E", "union-sequence"), arith)
    else:
        R = _read_sequence(_group(sets_group, "R", "union-sequence"), arith)
    P = _read_sequence(_group(sets_group, "P", "union-sequence"), arith)
    step_seconds = np.asarray(_dataset(sets_group, "step_seconds")[()], dtype=np.float64).reshape(-1)

    steps = _as_int(_attr(f, "steps"))
    name = "C" if robust else "R"
    if len(R) != steps + 1 or len(P) != steps + 1 or (E is not None and len(E) != steps + 1):
        counts = f"{name} has {len(R)}, P has {len(P)}" + ("" if E is None else f", E has {len(E)}")
        raise _Damaged(f"steps is {steps} but {counts} sets")
    repeats = _as_int(_attr(f, "repeats"))
    sets = ReachSets(
        R,
        P,
        bool(_attr(f, "fixed_point")),
        None if repeats == NO_REPEAT else repeats,
        [float(s) for s in step_seconds],
        E,
    )
    problem = NavigationProblem(system, controls, domain, goal, obstacle, disturbance)
    seconds = float(_attr(f, "seconds"))
    version = _as_str(_attr(f, "navreach_version"))
    return ReachResult(scenario, arith.name, problem, sets, max_steps, seconds, version)


def _read_course(
    f: h5py.File,
    sets_group: h5py.Group,
    scenario: Scenario,
    arith: Arithmetic,
    system: AffineSystem,
    controls: Polytope,
    domain: Polytope,
) -> CourseResult:
    """The stages of an obstacle course, whose f, U and D are read already."""
    count = _as_int(_attr(f, "stages"))
    if scenario.course is None or len(scenario.course) != count:
        raise _Damaged(f"stages is {count} but the stored scenario is not a course of {count} obstacles")
    steps = _as_int(_attr(f, "steps"))
    course = _group(f, "course", "course")
    if _as_int(_attr(course, "stages")) != count:
        raise _Damaged(f"{course.name}: stages is not {count}")
    read = _read_children(course, count, "stage", lambda g: _read_stage(g, arith, steps))
    problem = CourseProblem(system, controls, domain, tuple(stage for stage, _ in read))
    repeats = _as_int(_attr(f, "repeats"))
    step_seconds = np.asarray(_dataset(sets_group, "step_seconds")[()], dtype=np.float64).reshape(-1)
    sets = CourseSets(
        [stage_sets for _, stage_sets in read],
        bool(_attr(f, "fixed_point")),
        None if repeats == NO_REPEAT else repeats,
        [float(s) for s in step_seconds],
    )
    max_steps = _as_int(_attr(f, "max_steps"))
    seconds = float(_attr(f, "seconds"))
    version = _as_str(_attr(f, "navreach_version"))
    return CourseResult(scenario, arith.name, problem, sets, max_steps, seconds, version)


def _read_stage(group: h5py.Group, arith: Arithmetic, steps: int) -> tuple[CourseStage, StageSets]:
    """One stage of a course: its problem sets and its computed sets."""
    unions = {key: _read_union(_group(group, key, "union"), arith) for key in ("G", "O", "B", "A", "L", "W", "DL")}
    R = _read_sequence(_group(group, "R", "union-sequence"), arith)
    P = _read_sequence(_group(group, "P", "union-sequence"), arith)
    if len(R) != steps + 1 or len(P) != steps + 1:
        raise _Damaged(f"{group.name}: steps is {steps} but R has {len(R)}, P has {len(P)} sets")
    alone_group = _group(group, "alone", "alone")
    alone_R = _read_sequence(_group(alone_group, "R", "union-sequence"), arith)
    alone_P = _read_sequence(_group(alone_group, "P", "union-sequence"), arith)
    alone_steps = _as_int(_attr(alone_group, "steps"))
    if len(alone_R) != alone_steps + 1 or len(alone_P) != alone_steps + 1:
        raise _Damaged(f"{alone_group.name}: steps is {alone_steps} but R has {len(alone_R)}, P has {len(alone_P)} sets")
    repeats = _as_int(_attr(alone_group, "repeats"))
    alone_seconds = np.asarray(_dataset(alone_group, "step_seconds")[()], dtype=np.float64).reshape(-1)
    alone = ReachSets(
        alone_R,
        alone_P,
        bool(_attr(alone_group, "fixed_point")),
        None if repeats == NO_REPEAT else repeats,
        [float(s) for s in alone_seconds],
    )
    alone_won = _read_union(_group(alone_group, "W", "union"), arith)
    stage = CourseStage(
        name=_as_str(_attr(group, "name")),
        direction=_as_int(_attr(group, "direction")),
        goal=unions["G"],
        obstacle=unions["O"],
        back=unions["B"],
        avoid=unions["A"],
        leap=unions["L"],
    )
    return stage, StageSets(R, P, unions["W"], alone, alone_won, unions["DL"])


def _attr(group: h5py.Group, key: str) -> Any:
    if key not in group.attrs:
        raise _Damaged(f"group {group.name} has no attribute {key!r}")
    return group.attrs[key]


def _group(parent: h5py.Group, key: str, kind: str) -> h5py.Group:
    """The subgroup *key* of *parent*, checked to be a group of navreach-type *kind*."""
    if key not in parent:
        raise _Damaged(f"missing group {_join(parent.name, key)}")
    group = parent[key]
    if not isinstance(group, h5py.Group):
        raise _Damaged(f"{group.name} is not a group")
    found = group.attrs.get(TYPE_ATTR)
    if found is None or _as_str(found) != kind:
        raise _Damaged(f"group {group.name} is not of navreach-type {kind!r}")
    _version(group)
    return group


def _dataset(group: h5py.Group, key: str) -> h5py.Dataset:
    if key not in group:
        raise _Damaged(f"missing dataset {_join(group.name, key)}")
    ds = group[key]
    if not isinstance(ds, h5py.Dataset):
        raise _Damaged(f"{ds.name} is not a dataset")
    return ds


def _read_array(group: h5py.Group, key: str, arith: Arithmetic, ndim: int) -> np.ndarray:
    """Dataset *key* in *arith*'s number type: Fractions from *key*_exact in exact mode."""
    if arith.exact:
        ds = _dataset(group, f"{key}_exact")
        raw = np.asarray(ds.asstr()[()], dtype=object)
        out = np.empty(raw.shape, dtype=object)
        try:
            out.ravel()[:] = [Fraction(s) for s in raw.ravel()]
        except (ValueError, ZeroDivisionError):
            raise _Damaged(f"{ds.name} holds a value that is not a rational number") from None
    else:
        ds = _dataset(group, key)
        if ds.dtype != np.float64:
            raise _Damaged(f"{ds.name} is not float64")
        out = np.asarray(ds[()], dtype=np.float64)
    if out.ndim != ndim:
        raise _Damaged(f"{ds.name} has shape {out.shape}, expected {ndim} dimensions")
    return out


def _read_system(group: h5py.Group, arith: Arithmetic) -> AffineSystem:
    A = _read_array(group, "A", arith, 2)
    B = _read_array(group, "B", arith, 2)
    c = _read_array(group, "c", arith, 1)
    try:
        # The values are already in arith's number type, so the constructor keeps them.
        return AffineSystem(A, B, c, arith)
    except ValueError as exc:
        raise _Damaged(f"{group.name}: {exc}") from None


def _read_polytope(group: h5py.Group, arith: Arithmetic) -> Polytope:
    dim = _as_int(_attr(group, "dim"))
    A = _read_array(group, "A", arith, 2)
    b = _read_array(group, "b", arith, 1)
    V = _read_array(group, "vertices", arith, 2)
    if A.shape[1] != dim or A.shape[0] != b.shape[0] or V.shape[1] != dim:
        raise _Damaged(
            f"{group.name}: shapes do not fit dim {dim}: A {A.shape}, b {b.shape}, vertices {V.shape}"
        )
    return Polytope.from_arrays(A, b, arith, vertices=V, minimal=bool(_attr(group, "minimal")))


def _read_union(group: h5py.Group, arith: Arithmetic) -> Union:
    count = _as_int(_attr(group, "pieces"))
    dim = _as_int(_attr(group, "dim"))
    pieces = _read_children(group, count, "polytope", lambda g: _read_polytope(g, arith))
    if any(p.dim != dim for p in pieces):
        raise _Damaged(f"{group.name}: a piece is not of dimension {dim}")
    return Union(pieces, arith, dim)


def _read_sequence(group: h5py.Group, arith: Arithmetic) -> list[Union]:
    count = _as_int(_attr(group, "count"))
    return _read_children(group, count, "union", lambda g: _read_union(g, arith))


def _read_children(group: h5py.Group, count: int, kind: str, read: Callable[[h5py.Group], Any]) -> list[Any]:
    """Subgroups "0" .. "count-1" of *group*, each read by *read*."""
    names = {key for key in group.keys() if isinstance(group[key], h5py.Group)}
    expected = {str(i) for i in range(count)}
    if names != expected:
        raise _Damaged(f"{group.name}: expected subgroups 0..{count - 1}, found {sorted(names)}")
    return [read(_group(group, str(i), kind)) for i in range(count)]


# ======================================================================================
# Small helpers
# ======================================================================================


def _as_str(value: Any) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray) and value.shape == ():
        return _as_str(value[()])
    if not isinstance(value, str):
        raise _Damaged(f"expected a string attribute, found {value!r}")
    return value


def _as_int(value: Any) -> int:
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise _Damaged(f"expected an integer attribute, found {value!r}")
    return int(value)


def _join(parent: str, key: str) -> str:
    return f"{parent.rstrip('/')}/{key}"


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _detail(exc: BaseException) -> str:
    text = _one_line(str(exc)) or type(exc).__name__
    if isinstance(exc, KeyError):
        text = text.strip("'\"")
    return text


def _os_detail(exc: OSError) -> str:
    return _one_line(exc.strerror or str(exc))
