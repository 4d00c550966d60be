"""Reading and writing a :class:`~navreach.result.ReachResult` as an HDF5 file.

The layout (format version :data:`FORMAT_VERSION`) is specified in ``docs/hdf5-format.md``.
In short: every group carries a ``navreach-type`` and a ``navreach-version`` attribute;
the root records the software version, the scenario text and its SHA-256; every set is
stored in H-representation ``A x <= b`` together with its vertices, as float64 arrays and,
in exact mode, also as ``"p/q"`` strings that restore the rationals without loss.  Since
format 3 the root dataset ``digests`` lists a SHA-256 of every group's attributes and
every dataset's values, and the root attribute ``content_sha256`` is the SHA-256 of that
list.

Reading verifies before it trusts (see "Verification" in the format document): the
layout first, without reading any data (links, object kinds, types and versions,
attributes, dtypes, shapes, and sizes bounded by the file's size), then the values
(finite floats, exact strings of bounded length that match their floats), then the
digests.  Every refusal is one line naming the file and the first bad HDF5 path.

Files are written atomically: to a temporary file in the target's folder, then renamed
over the target, so that a failed write leaves no half-written file behind and leaves an
existing file untouched.

This is the only module that imports h5py.
"""

from __future__ import annotations

import hashlib
import io
import math
import os
import re
import struct
from collections.abc import Iterable
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .course import CourseSets, StageSets
from .courseheights import CourseHeightSets, StageModeSets
from .errors import FormatError, NavreachError, ScenarioError
from .files import atomic_output, refuse_inputs_as_outputs
from .geometry import AffineSystem, Arithmetic, Polytope, Union, arithmetic
from .heights import HeightSets, ModeSets
from .hopper import height_transitions
from .problem import CourseHeightProblem, CourseProblem, CourseStage, HeightMode, HeightProblem, NavigationProblem
from .reach import ReachSets
from .result import CourseHeightResult, CourseResult, HeightResult, ReachResult
from .scenario import parse_scenario

__all__ = ["FORMAT_VERSION", "Verification", "write_result", "read_result", "verify_result"]

#: The layout version this navreach writes; it reads every version up to this one.
#: Version 2 added robust results (``robust`` attribute, groups ``W``, ``C`` and ``E``);
#: a nominal result is laid out as in version 1.  Version 3 added the digests
#: (dataset ``digests`` and attribute ``content_sha256`` at the root).  Version 4 added
#: obstacle courses; version 5 packs the pieces of each union and sequence into a few
#: datasets per group (:data:`PACKED_VERSION`) and adds robust courses
#: (:data:`ROBUST_COURSE_VERSION`) and apex-height modes (:data:`HEIGHTS_VERSION`).
FORMAT_VERSION = 5

#: The first format version with a ``robust`` root attribute.
ROBUST_VERSION = 2

#: The first format version with digests.
DIGEST_VERSION = 3

#: The first format version with obstacle courses (root attribute ``stages``, group
#: ``course``); a result that is no course is laid out as in version 3.
COURSE_VERSION = 4

#: The first format version with packed unions: a union or a sequence of unions is one
#: group whose pieces are concatenated in ``A``, ``b`` and ``vertices`` with an ``index``
#: of their sizes (before, one group per polytope); stage groups are zero-padded.
PACKED_VERSION = 5

#: The first format version with robust courses (a course with ``robust`` true: ``/sets/W``
#: and an ``E`` sequence in every stage and its ``alone`` group).
ROBUST_COURSE_VERSION = 5

#: The first format version with apex-height modes (root attribute ``heights``, group
#: ``heights``).
HEIGHTS_VERSION = 5

#: Any result: what :func:`write_result` writes and :func:`read_result` reads.
AnyResult = ReachResult | CourseResult | HeightResult | CourseHeightResult

#: Attribute names every group carries (anndata's convention, with our prefix).
TYPE_ATTR = "navreach-type"
VERSION_ATTR = "navreach-version"

#: Root dataset (format 3 on): one row ``(path, SHA-256)`` per group and dataset.
DIGESTS = "digests"

#: Root attribute (format 3 on): the SHA-256 of the ``digests`` dataset.
DIGEST_ATTR = "content_sha256"

#: ``repeats`` attribute value standing for ``ReachSets.repeats is None``.
NO_REPEAT = -1

#: The range of an int64 attribute; an integer attribute outside it is refused.
INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1

#: The most decimal digits of the numerator or the denominator of an ``_exact`` string:
#: Python's default limit on converting between ``int`` and ``str``
#: (``sys.get_int_max_str_digits()``), so navreach cannot write longer numbers either.
MAX_EXACT_DIGITS = 4300

#: The longest ``_exact`` string a reader parses: a sign, two such integers and a slash.
#: Checked before any number is parsed, so that no string can make parsing slow.
MAX_EXACT_CHARS = 2 * MAX_EXACT_DIGITS + 2

#: The fewest bytes one element of a dataset takes in a file navreach wrote (a float64
#: takes 8; a string element 16, its reference into the heap, plus its text).  The
#: elements a file declares, times this, must fit in the file's size: a crafted header
#: cannot make a reader allocate more memory than the file is large.
MIN_ELEMENT_BYTES = 8

#: The HDF5 file-format versions navreach writes (h5py's ``libver``): those of HDF5 1.8,
#: whose object headers, link tables and heaps carry checksums, so that the HDF5 library
#: itself refuses most damage to the file's structure.  Every HDF5 since 1.8 reads them.
HDF5_LIBVER = ("v108", "v108")

_STR = h5py.string_dtype(encoding="utf-8")

#: A lowercase hexadecimal SHA-256.
_HEX_SHA256 = re.compile(r"[0-9a-f]{64}")

#: An exact value as written (``str(Fraction)``): an integer without leading zeros, and
#: for a non-integer a slash and a denominator; lowest terms are checked separately.
_RATIONAL = re.compile(r"(0|-?[1-9][0-9]*)(?:/([1-9][0-9]*))?")


# ======================================================================================
# Writing
# ======================================================================================


class _Unwritable(Exception):
    """A value the format cannot hold; becomes a NavreachError naming the target."""


def write_result(result: AnyResult, path: str | os.PathLike[str]) -> None:
    """Write *result* to the HDF5 file *path* (format version :data:`FORMAT_VERSION`).

    The file is written to a temporary file in the same folder and renamed to *path*
    only when complete: on any failure the temporary file is removed, no file appears at
    *path*, and a file already there is left as it was.  The file ends with its digests
    (``digests`` and ``content_sha256``) of the values written.

    Parameters
    ----------
    result
        A result from :func:`navreach.compute_reach` (or :func:`read_result`).
    path
        The output file; it is replaced if it exists.

    Raises
    ------
    NavreachError
        If a file stands where a folder of *path* should be (missing folders are made), the file cannot be written, or the result
        holds a value the format cannot store (not finite, too large for a float64, or an
        exact number with more than :data:`MAX_EXACT_DIGITS` digits).
    """
    if result.scenario.source != "<string>":
        refuse_inputs_as_outputs([path], [result.scenario.source])
    # The file is built in memory and written out in one go: HDF5 itself never writes to
    # the disk, so a full disk is an OSError of a plain write (one line, the temporary file
    # removed), not a crash inside HDF5's writer.
    image = io.BytesIO()
    try:
        with h5py.File(image, "w", libver=HDF5_LIBVER) as f:
            digests: dict[str, str] = {}
            _write_root(f, result, digests)
            _write_digests(f, digests)
    except _Unwritable as exc:
        raise NavreachError(f"{path}: cannot write: {exc}") from None
    with atomic_output(path) as tmp:
        tmp.write_bytes(image.getbuffer())


def _write_group(group: h5py.Group, kind: str, digests: dict[str, str], attrs: dict[str, Any] | None = None) -> None:
    """Mark *group* as of navreach-type *kind* and give it *attrs*: plain values (str,
    tuple of str, int, bool or float), written as the format's types (variable-length
    UTF-8, int64, bool, float64); the group's digest is taken of the same values."""
    values = {TYPE_ATTR: kind, VERSION_ATTR: FORMAT_VERSION, **(attrs or {})}
    for name, value in values.items():
        if isinstance(value, bool):
            group.attrs[name] = np.bool_(value)
        elif isinstance(value, int):
            group.attrs[name] = np.int64(value)
        elif isinstance(value, float):
            group.attrs[name] = np.float64(value)
        elif isinstance(value, str):
            group.attrs[name] = value
        else:
            group.attrs.create(name, np.array(list(value), dtype=object), dtype=_STR)
    digests[group.name] = _sha256(_group_record(values))


# -- the format's groups, as tables -----------------------------------------------------
#
# The members of /sets, of a course's stage and of its alone group, in the format's order
# (the order of the walk, so of "the first bad path").  The writer, the layout check and
# the reader all follow these tables: a new set is one entry here, with its value in
# the writer's and the builder's dictionaries.

#: Member kinds: a polytope group, a union, a sequence of unions, seconds per step.
_POLYTOPE, _UNION, _SEQUENCE, _SECONDS = "polytope", "union", "union-sequence", "seconds"


@dataclass(frozen=True)
class _Member:
    """One member of a group: its *name*, *kind* and dimension (``"n"`` the state's,
    ``"m"`` the control's).  A sequence and the seconds have ``steps + 1`` entries."""

    name: str
    kind: str
    dim: str = "n"


_U, _D = _Member("U", _POLYTOPE, "m"), _Member("D", _POLYTOPE)
_STEP_SECONDS = _Member("step_seconds", _SECONDS)

#: ``/sets`` of a nominal result.
_NOMINAL_SETS = (_U, _D, _Member("G", _UNION), _Member("O", _UNION), _Member("R", _SEQUENCE), _Member("P", _SEQUENCE), _STEP_SECONDS)

#: ``/sets`` of a robust result: W, C_k and E_k in place of R_k.
_ROBUST_SETS = (
    _U, _D, _Member("G", _UNION), _Member("O", _UNION), _Member("W", _POLYTOPE),
    _Member("C", _SEQUENCE), _Member("E", _SEQUENCE), _Member("P", _SEQUENCE), _STEP_SECONDS,
)

#: ``/sets`` of an obstacle course (the sets are in ``/course``).
_COURSE_SETS = (_U, _D, _STEP_SECONDS)

#: The unions of a stage group, in the format's order.
_STAGE_UNIONS = ("G", "O", "B", "A", "L", "W", "DL")

#: A stage group ``/course/<s>`` (the group ``alone`` last).
_STAGE = (*(_Member(key, _UNION) for key in _STAGE_UNIONS[:5]), _Member("R", _SEQUENCE), _Member("P", _SEQUENCE), _Member("W", _UNION), _Member("DL", _UNION))

#: A stage's ``alone`` group: obstacle s+1 alone.
_ALONE = (_Member("R", _SEQUENCE), _Member("P", _SEQUENCE), _Member("W", _UNION), _STEP_SECONDS)


#: A mode group ``/heights/<h>`` of apex-height modes (the group ``f`` of its maps last).
_HEIGHT = (_Member("G", _UNION), _Member("O", _UNION), _Member("R", _SEQUENCE), _Member("P", _SEQUENCE), _Member("W", _UNION))

#: Robust apex-height modes: /sets as for a robust course, and an E sequence after each
#: mode's R (the cumulative C^h_k) and P.
_ROBUST_HEIGHT = (*_HEIGHT[:4], _Member("E", _SEQUENCE), *_HEIGHT[4:])

#: A robust course: W beside U and D, and an E sequence after each R and P.
_ROBUST_COURSE_SETS = (_U, _D, _Member("W", _POLYTOPE), _STEP_SECONDS)
_ROBUST_STAGE = (*_STAGE[:7], _Member("E", _SEQUENCE), *_STAGE[7:])
_ROBUST_ALONE = (*_ALONE[:2], _Member("E", _SEQUENCE), *_ALONE[2:])


#: A course with apex heights: ``/heights/<h>`` holds only the maps ``f`` of mode h, and
#: ``/course/<s>/<h>`` the stage table of stage s at height h (with its ``alone`` group).
_HEIGHT_MAPS_ONLY: tuple[_Member, ...] = ()


def _sets_table(robust: bool, course: bool) -> tuple[_Member, ...]:
    if course:
        return _course_sets_table(robust)
    return _ROBUST_SETS if robust else _NOMINAL_SETS


def _course_sets_table(robust: bool) -> tuple[_Member, ...]:
    return _ROBUST_COURSE_SETS if robust else _COURSE_SETS


def _stage_table(robust: bool) -> tuple[_Member, ...]:
    return _ROBUST_STAGE if robust else _STAGE


def _alone_table(robust: bool) -> tuple[_Member, ...]:
    return _ROBUST_ALONE if robust else _ALONE


def _height_table(robust: bool) -> tuple[_Member, ...]:
    return _ROBUST_HEIGHT if robust else _HEIGHT


def _stage_name(s: int, stages: int, version: int = 5) -> str:
    """The name of stage *s*'s group: zero-padded to the width of the last stage's number
    from format 5 on, so that HDF5's alphabetical order is the stages' order."""
    return str(s).zfill(len(str(stages - 1))) if version >= PACKED_VERSION else str(s)


def _write_root(f: h5py.File, result: AnyResult, digests: dict[str, str]) -> None:
    scenario, sets = result.scenario, result.sets
    course = {"stages": len(result.problem.stages)} if isinstance(result, CourseResult) else {}
    if isinstance(result, HeightResult):
        course = {"heights": len(result.problem.modes)}
    if isinstance(result, CourseHeightResult):
        course = {"stages": len(result.problem.stages), "heights": len(result.problem.heights)}
    _write_group(
        f,
        "result",
        digests,
        {
            **course,
            "navreach_version": str(result.navreach_version),
            "scenario_name": scenario.name,
            "scenario_kind": scenario.kind,
            "scenario_source": scenario.source,
            "scenario_text": scenario.text,
            "scenario_sha256": scenario.sha256,
            "arithmetic": result.arithmetic,
            "max_steps": int(result.max_steps),
            "steps": sets.K,
            "fixed_point": bool(sets.fixed_point),
            "repeats": NO_REPEAT if sets.repeats is None else int(sets.repeats),
            "seconds": float(result.seconds),
            "robust": sets.robust,
            "state_names": tuple(scenario.state_names),
            "control_names": tuple(scenario.control_names),
            "units": tuple(scenario.units),
        },
    )
    exact = arithmetic(result.arithmetic).exact
    problem = result.problem
    if isinstance(problem, HeightProblem):
        # /system is the map that keeps the lowest apex height; /heights holds every map.
        _write_system(f.create_group("system"), problem.modes[0].system(0), exact, digests)
    elif isinstance(problem, CourseHeightProblem):
        _write_system(f.create_group("system"), problem.courses[0].system, exact, digests)
    else:
        _write_system(f.create_group("system"), problem.system, exact, digests)
    g = f.create_group("sets")
    _write_group(g, "sets", digests)
    values: dict[str, Any] = {"U": problem.controls, "D": problem.domain, "step_seconds": result.sets.step_seconds}
    if isinstance(result, CourseHeightResult):
        if result.sets.robust:
            assert result.problem.disturbance is not None
            values["W"] = result.problem.disturbance
        _write_members(g, _course_sets_table(result.sets.robust), values, exact, digests)
        _write_height_maps(f, result.problem.stages[0], exact, digests, with_sets=None)
        _write_course_heights(f, result, exact, digests)
        return
    if isinstance(result, HeightResult):
        if result.sets.robust:
            assert result.problem.disturbance is not None
            values["W"] = result.problem.disturbance
        _write_members(g, _course_sets_table(result.sets.robust), values, exact, digests)
        _write_heights(f, result, exact, digests)
        return
    if isinstance(result, CourseResult):
        if result.sets.robust:
            assert result.problem.disturbance is not None
            values["W"] = result.problem.disturbance
        _write_members(g, _course_sets_table(result.sets.robust), values, exact, digests)
        _write_course(f, result, exact, digests)
        return
    problem, sets = result.problem, result.sets  # a one-obstacle result from here on
    values.update(G=problem.goal, O=problem.obstacle, P=sets.P)
    if sets.E is not None:
        values.update(W=problem.disturbance, C=sets.R, E=sets.E)
    else:
        values["R"] = sets.R
    _write_members(g, _sets_table(sets.E is not None, False), values, exact, digests)


def _write_course(f: h5py.File, result: CourseResult, exact: bool, digests: dict[str, str]) -> None:
    """The stages of an obstacle course: group ``course`` (``docs/hdf5-format.md``)."""
    course = f.create_group("course")
    count = len(result.problem.stages)
    _write_group(course, "course", digests, {"stages": count})
    for s, (stage, sets) in enumerate(zip(result.problem.stages, result.sets.stages)):
        g = course.create_group(_stage_name(s, count))
        _write_group(g, "stage", digests, {"name": stage.name, "direction": int(stage.direction)})
        values: dict[str, Any] = dict(_stage_unions(stage, sets))
        values.update(R=sets.R, P=sets.P, E=sets.E)
        _write_members(g, _stage_table(sets.E is not None), values, exact, digests)
        alone = g.create_group("alone")
        repeats = NO_REPEAT if sets.alone.repeats is None else int(sets.alone.repeats)
        _write_group(alone, "alone", digests, {"steps": sets.alone.K, "fixed_point": bool(sets.alone.fixed_point), "repeats": repeats})
        alone_values = {"R": sets.alone.R, "P": sets.alone.P, "E": sets.alone.E, "W": sets.alone_won, "step_seconds": sets.alone.step_seconds}
        _write_members(alone, _alone_table(sets.alone.E is not None), alone_values, exact, digests)


def _write_heights(f: h5py.File, result: HeightResult, exact: bool, digests: dict[str, str]) -> None:
    """The apex-height modes: group ``heights`` (``docs/hdf5-format.md``)."""
    _write_height_maps(f, result.problem, exact, digests, with_sets=result.sets)


def _write_height_maps(f: h5py.File, problem: HeightProblem, exact: bool, digests: dict[str, str], with_sets: HeightSets | None) -> None:
    """Group ``heights``: one group per mode with its maps ``f``, and its sets *with_sets*
    (None for a course with apex heights, whose sets are in ``course``)."""
    group = f.create_group("heights")
    count = len(problem.modes)
    _write_group(group, "heights", digests, {"modes": count})
    for h, mode in enumerate(problem.modes):
        g = group.create_group(_stage_name(h, count))
        _write_group(g, "height", digests, {"height": float(mode.height)})
        if with_sets is not None:
            sets = with_sets.modes[h]
            values = {"G": mode.goal, "O": mode.obstacle, "R": sets.R, "P": sets.P, "E": sets.E, "W": sets.won}
            _write_members(g, _height_table(sets.E is not None), values, exact, digests)
        maps = g.create_group("f")
        _write_group(maps, "maps", digests, {"count": len(mode.transitions)})
        for h_next, system in zip(mode.transitions, mode.systems):
            _write_system(maps.create_group(_stage_name(h_next, count)), system, exact, digests)


def _write_course_heights(f: h5py.File, result: CourseHeightResult, exact: bool, digests: dict[str, str]) -> None:
    """The stages of a course with apex heights: group ``course``, one group per stage and
    in it one per height (``docs/hdf5-format.md``)."""
    course = f.create_group("course")
    problem, sets = result.problem, result.sets
    count, heights = len(problem.stages), len(problem.heights)
    _write_group(course, "course", digests, {"stages": count})
    for s in range(count):
        first = problem.courses[0].stages[s]
        g = course.create_group(_stage_name(s, count))
        _write_group(g, "stage", digests, {"name": first.name, "direction": int(first.direction)})
        alone = sets.alone[s]
        for h in range(heights):
            stage, mode = problem.courses[h].stages[s], sets.stages[s][h]
            sub = g.create_group(_stage_name(h, heights))
            _write_group(sub, "stage-height", digests, {"height": float(problem.heights[h])})
            values: dict[str, Any] = dict(_stage_unions(stage, mode))
            values.update(R=mode.R, P=mode.P, E=mode.E)
            _write_members(sub, _stage_table(mode.E is not None), values, exact, digests)
            a = sub.create_group("alone")
            repeats = NO_REPEAT if alone.repeats is None else int(alone.repeats)
            _write_group(a, "alone", digests, {"steps": alone.K, "fixed_point": bool(alone.fixed_point), "repeats": repeats})
            a_mode = alone.modes[h]
            a_values = {"R": a_mode.R, "P": a_mode.P, "E": a_mode.E, "W": mode.alone_won, "step_seconds": alone.step_seconds}
            _write_members(a, _alone_table(a_mode.E is not None), a_values, exact, digests)


def _stage_unions(stage: CourseStage, sets: StageSets | StageModeSets) -> tuple[tuple[str, Union], ...]:
    return tuple(
        zip(_STAGE_UNIONS, (stage.goal, stage.obstacle, stage.back, stage.avoid, stage.leap, sets.won, sets.deadlock), strict=True)
    )


def _write_members(group: h5py.Group, table: tuple[_Member, ...], values: dict[str, Any], exact: bool, digests: dict[str, str]) -> None:
    """The members of *table*, in its order, each from ``values[name]``."""
    for member in table:
        value = values[member.name]
        if member.kind == _POLYTOPE:
            _write_polytope(group.create_group(member.name), value, exact, digests)
        elif member.kind == _UNION:
            _write_packed(group.create_group(member.name), [value], exact, digests, sequence=False)
        elif member.kind == _SEQUENCE:
            _write_packed(group.create_group(member.name), list(value), exact, digests, sequence=True)
        else:
            _write_array(group, member.name, np.asarray(value, dtype=np.float64).reshape(-1), False, digests)


def _write_array(group: h5py.Group, name: str, values: np.ndarray, exact: bool, digests: dict[str, str]) -> None:
    """Dataset *name* (float64) and, in exact mode, *name*_exact ("p/q" strings)."""
    path = _join(group.name, name)
    values = np.asarray(values)
    try:
        floats = _floats(values)
    except OverflowError:
        raise _Unwritable(f"{path} holds a value too large for a float64") from None
    if not np.all(np.isfinite(floats)):
        raise _Unwritable(f"{path} holds a value that is not finite")
    group.create_dataset(name, data=floats)
    digests[path] = _sha256(_dataset_record(_FLOAT64, floats.shape, floats))
    if exact:
        too_long = f"{path} holds a number of more than {MAX_EXACT_DIGITS} digits"
        try:
            # Fraction(v) is exact for Fractions, ints and floats alike, so nothing is rounded.
            # Python refuses to convert integers of more digits than its limit to text.
            strings = [str(Fraction(v)) for v in values.ravel()]
        except ValueError:
            raise _Unwritable(too_long) from None
        if any(len(part) > MAX_EXACT_DIGITS for text in strings for part in text.lstrip("-").split("/")):
            raise _Unwritable(too_long)
        data = np.array(strings, dtype=object).reshape(values.shape)
        group.create_dataset(f"{name}_exact", data=data, dtype=_STR)
        digests[f"{path}_exact"] = _sha256(_dataset_record(_STRING, data.shape, data))


def _write_ints(group: h5py.Group, name: str, values: np.ndarray, digests: dict[str, str]) -> None:
    """Dataset *name* of int64 (the offsets of packed unions)."""
    data = np.ascontiguousarray(values, dtype=np.int64)
    group.create_dataset(name, data=data)
    digests[_join(group.name, name)] = _sha256(_dataset_record(_INT64, data.shape, data))


def _floats(values: np.ndarray) -> np.ndarray:
    if values.dtype == np.float64:
        return values
    return np.array([float(v) for v in values.ravel()], dtype=np.float64).reshape(values.shape)


def _write_system(group: h5py.Group, system: AffineSystem, exact: bool, digests: dict[str, str]) -> None:
    _write_group(group, "system", digests)
    _write_array(group, "A", system.A, exact, digests)
    _write_array(group, "B", system.B, exact, digests)
    _write_array(group, "c", system.c, exact, digests)


def _write_polytope(group: h5py.Group, p: Polytope, exact: bool, digests: dict[str, str]) -> None:
    _write_group(group, "polytope", digests, {"dim": p.dim, "minimal": bool(p._minimal)})
    _write_array(group, "A", p.A, exact, digests)
    _write_array(group, "b", p.b, exact, digests)
    # Vertices are stored so that reading needs no vertex enumeration.
    _write_array(group, "vertices", np.asarray(p.vertices).reshape(-1, p.dim), exact, digests)


#: The columns of a packed group's ``index``: a piece's rows, its vertices, whether minimal.
_INDEX_COLUMNS = 3


def _write_packed(group: h5py.Group, unions: list[Union], exact: bool, digests: dict[str, str], sequence: bool) -> None:
    """A union (*sequence* false, one union) or a sequence of unions in one packed group:
    every piece's rows in one ``A`` and ``b``, its vertices in one ``vertices``, and the
    ``index`` of each piece's row and vertex counts (format 5, ``docs/hdf5-format.md``)."""
    dim = int(unions[0].dim) if unions else 0
    pieces = [p for u in unions for p in u.pieces]
    attrs = {"pieces": len(pieces), "dim": dim}
    _write_group(group, _SEQUENCE if sequence else _UNION, digests, {"count": len(unions), **attrs} if sequence else attrs)
    exact_empty = np.empty((0, dim), dtype=object) if exact else np.empty((0, dim))
    vertices = [np.asarray(p.vertices).reshape(-1, dim) for p in pieces]
    A = np.concatenate([p.A for p in pieces]) if pieces else exact_empty
    b = np.concatenate([p.b for p in pieces]) if pieces else exact_empty[:, 0]
    V = np.concatenate(vertices) if pieces else exact_empty
    _write_array(group, "A", A, exact, digests)
    _write_array(group, "b", b, exact, digests)
    # Vertices are stored so that reading needs no vertex enumeration.
    _write_array(group, "vertices", V, exact, digests)
    index = np.array([(len(p.b), len(v), int(bool(p._minimal))) for p, v in zip(pieces, vertices)], dtype=np.int64)
    _write_ints(group, "index", index.reshape(-1, _INDEX_COLUMNS), digests)
    if sequence:
        _write_ints(group, "unions", np.array([len(u.pieces) for u in unions], dtype=np.int64), digests)


def _write_digests(f: h5py.File, digests: dict[str, str]) -> None:
    """The ``digests`` dataset and the ``content_sha256`` attribute, last.

    Each digest was taken of the values as they were handed to HDF5, with the records
    the reader computes from what it reads back; every round trip checks that the two
    agree.
    """
    table = np.array(sorted(digests.items()), dtype=object).reshape(len(digests), 2)
    f.create_dataset(DIGESTS, data=table, dtype=_STR)
    f.attrs[DIGEST_ATTR] = _sha256(_dataset_record(_STRING, table.shape, table))


# ======================================================================================
# Records: the canonical bytes digests are taken of (the format document's "Digests")
# ======================================================================================

#: Dataset kinds in records: float64 arrays, int64 arrays (format 5 on) and
#: variable-length UTF-8 strings.
_FLOAT64 = "float64"
_INT64 = "int64"
_STRING = "string"


def _field(data: bytes) -> bytes:
    """*data* preceded by its length (8-byte little-endian unsigned)."""
    return struct.pack("<Q", len(data)) + data


def _shape_bytes(shape: tuple[int, ...]) -> bytes:
    """The number of dimensions and each extent, each 8-byte little-endian unsigned."""
    return struct.pack(f"<{len(shape) + 1}Q", len(shape), *shape)


def _strings_bytes(values: Iterable[bytes | str]) -> bytes:
    """Each string as UTF-8 in a length-prefixed field, in order."""
    return b"".join(_field(v if isinstance(v, bytes) else v.encode("utf-8")) for v in values)


def _dataset_record(kind: str, shape: tuple[int, ...], values: np.ndarray) -> bytes:
    """A dataset's record: its kind, shape and values (C order).

    Floats as IEEE float64 little-endian, integers as int64 little-endian; strings as
    UTF-8, each length-prefixed.
    """
    if kind == _FLOAT64:
        data = np.ascontiguousarray(values, dtype="<f8").tobytes()
    elif kind == _INT64:
        data = np.ascontiguousarray(values, dtype="<i8").tobytes()
    else:
        data = _strings_bytes(np.asarray(values, dtype=object).ravel())
    return _field(b"dataset") + _field(kind.encode()) + _shape_bytes(tuple(shape)) + data


def _group_record(attrs: dict[str, Any]) -> bytes:
    """A group's record: its attributes in code-point order of their names, each its
    name, kind, shape and value (``content_sha256`` of the root is left out)."""
    names = sorted(name for name in attrs if name != DIGEST_ATTR)
    parts = [_field(b"group"), struct.pack("<Q", len(names))]
    for name in names:
        value = attrs[name]
        parts.append(_field(name.encode("utf-8")))
        if isinstance(value, bool):
            parts += [_field(b"bool"), _shape_bytes(()), bytes([value])]
        elif isinstance(value, int):
            parts += [_field(b"int64"), _shape_bytes(()), struct.pack("<q", value)]
        elif isinstance(value, float):
            parts += [_field(b"float64"), _shape_bytes(()), struct.pack("<d", value)]
        elif isinstance(value, str):
            parts += [_field(_STRING.encode()), _shape_bytes(()), _field(value.encode("utf-8"))]
        else:
            parts += [_field(_STRING.encode()), _shape_bytes((len(value),)), _strings_bytes(value)]
    return b"".join(parts)


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


# -- low-level access: h5py's object identifiers, one HDF5 call per question ------------

#: The memory type that reads variable-length strings as ``bytes`` objects.
_VLEN_BYTES = h5py.h5t.py_create(_STR)

# Attribute kinds, as the layout check names them in messages.
_A_STRING, _A_STRINGS, _A_INT, _A_BOOL, _A_FLOAT = "a string", "a list of strings", "an integer", "a boolean", "a number"


def _attribute_names(oid: Any) -> list[bytes]:
    names: list[bytes] = []
    h5py.h5a.iterate(oid, names.append)
    return names


def _attribute_layout(aid: Any) -> tuple[str | None, tuple[int, ...] | None]:
    """An attribute's kind (None when navreach writes no such type) and shape (None
    for an empty dataspace), from its header alone."""
    if aid.get_space().get_simple_extent_type() == h5py.h5s.NULL:
        return None, None
    shape = aid.shape
    tid = aid.get_type()
    cls = tid.get_class()
    if cls == h5py.h5t.STRING:
        kind = (_A_STRINGS if len(shape) == 1 else _A_STRING) if tid.is_variable_str() else None
    elif cls == h5py.h5t.INTEGER:
        kind = _A_INT
    elif cls == h5py.h5t.FLOAT:
        kind = _A_FLOAT
    elif cls == h5py.h5t.ENUM and aid.dtype == np.bool_:
        kind = _A_BOOL  # h5py's numpy-compatible boolean enum
    else:
        kind = None
    if kind not in (None, _A_STRINGS) and shape != ():
        kind = None
    return kind, shape


def _read_attribute(aid: Any, kind: str | None, shape: tuple[int, ...] | None) -> Any:
    """An attribute of *kind* (from :func:`_attribute_layout`) as a plain value: str,
    tuple of str, int, bool or float.  Raises ValueError for another kind."""
    if kind in (_A_STRING, _A_STRINGS):
        assert shape is not None
        raw = np.empty(shape, dtype=object)
        aid.read(raw, mtype=_VLEN_BYTES)
        texts = tuple(_text(v) for v in raw.ravel())
        return texts[0] if kind == _A_STRING else texts
    if kind in (_A_INT, _A_BOOL, _A_FLOAT):
        value = np.empty((), dtype=aid.dtype)
        aid.read(value)
        plain = {_A_INT: int, _A_BOOL: bool, _A_FLOAT: float}[kind](value[()])
        if kind == _A_INT and not INT64_MIN <= plain <= INT64_MAX:
            raise ValueError(f"integer {plain} does not fit in int64")
        return plain
    raise ValueError(f"an attribute of a type navreach does not write ({aid.dtype}, shape {shape})")


def _read_dataset(did: Any, kind: str, shape: tuple[int, ...]) -> np.ndarray:
    """A dataset's values: float64 (native order) or ``bytes`` objects (strings)."""
    if kind in (_FLOAT64, _INT64):
        out = np.empty(shape, dtype=np.float64 if kind == _FLOAT64 else np.int64)
        did.read(h5py.h5s.ALL, h5py.h5s.ALL, out)
    else:
        out = np.empty(shape, dtype=object)
        did.read(h5py.h5s.ALL, h5py.h5s.ALL, out, mtype=_VLEN_BYTES)
    return out


def _text(raw: Any) -> str:
    """A stored string as text (ValueError when it is not UTF-8)."""
    return raw.decode("utf-8") if isinstance(raw, bytes) else str(raw)


# ======================================================================================
# Reading
# ======================================================================================


@dataclass(frozen=True)
class Verification:
    """What :func:`verify_result` checked in a result file, with the result it read.

    Attributes
    ----------
    result
        The result, as :func:`read_result` returns it.
    path
        The file, as given.
    format_version
        The file's format version.
    groups
        The number of groups checked (the root included).
    datasets
        The number of datasets checked (the ``digests`` table left out).
    digest
        The ``content_sha256`` that matched, or None for a file of format 1 or 2 (written
        before digests), whose layout and values alone were checked.
    """

    result: AnyResult = field(repr=False)
    path: str
    format_version: int
    groups: int
    datasets: int
    digest: str | None

    @property
    def status(self) -> str:
        """What the digest check found, as a phrase."""
        if self.digest is None:
            return f"none (written by navreach format {self.format_version}): layout and values checked only"
        return f"the SHA-256 of every dataset and attribute matches ({DIGEST_ATTR} {self.digest})"

    def summary(self) -> str:
        """One line saying what was verified, starting with the file's path."""
        counted = f"{self.groups} groups, {self.datasets} datasets"
        if self.digest is None:
            return (
                f"{self.path}: no digest (written by navreach format {self.format_version}): "
                f"layout and values checked only ({counted})"
            )
        return f"{self.path}: verified: format {self.format_version}, {counted}, the SHA-256 of every dataset and attribute matches"


def read_result(path: str | os.PathLike[str]) -> AnyResult:
    """Read a result written by :func:`write_result`, verified as :func:`verify_result` does.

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
        navreach, or fails a check; one line naming the file and the first bad HDF5 path.
    """
    return verify_result(path).result


def verify_result(path: str | os.PathLike[str]) -> Verification:
    """Check the result file *path* completely and read it.

    First the layout, without reading any data: every link is a hard link, every
    object is the documented kind of group or dataset with its documented attributes,
    ``navreach-type`` and ``navreach-version``, every dataset has the documented dtype
    and a shape that fits the others, and the sizes declared fit in the file.  Then
    the values: floats are finite, exact strings are short enough, are rationals in
    lowest terms and round to their float companions.  Then, from format 3 on, the
    digests.  Then the stored scenario, which must match its SHA-256 and the root's
    attributes.

    Parameters
    ----------
    path
        The HDF5 file.

    Returns
    -------
    Verification
        The result and what was checked.

    Raises
    ------
    FormatError
        On the first problem, one line: ``<file>: <HDF5 path>: <problem>``.
    """
    where = str(path)
    if not os.path.exists(path):
        raise FormatError(f"{where}: no such file")
    if os.path.isdir(path):
        raise FormatError(f"{where}: not an HDF5 file (it is a folder)")
    try:
        is_hdf5 = h5py.is_hdf5(path)
        size = os.path.getsize(path)
    except OSError as exc:
        raise FormatError(f"{where}: cannot read: {_os_detail(exc)}") from exc
    if not is_hdf5:
        raise FormatError(f"{where}: not an HDF5 file")
    try:
        heap_problem = _global_heap_problem(Path(path).read_bytes())
    except OSError as exc:
        raise FormatError(f"{where}: cannot read: {_os_detail(exc)}") from exc
    if heap_problem is not None:
        raise FormatError(f"{where}: damaged or truncated navreach file: {heap_problem}")
    checker: _Checker | None = None
    try:
        with h5py.File(path, "r") as f:
            version = _check_root(f, where)
            checker = _Checker(f, version, size)
            checker.check_layout()
            checker.check_values()
            digest = checker.check_digests()
            result = checker.build(where)
            return Verification(result, where, version, len(checker.groups), len(checker.arrays), digest)
    except FormatError:
        raise
    except _Bad as exc:
        raise FormatError(f"{where}: {_one_line(str(exc))}") from None
    except (OSError, KeyError, ValueError, TypeError, IndexError, RuntimeError, OverflowError) as exc:
        at = f"{checker.at}: " if checker is not None else ""
        raise FormatError(f"{where}: {at}damaged or truncated navreach file: {_detail(exc)}") from exc


#: HDF5's global heap collections (where variable-length strings live): their signature,
#: the smallest size the library writes, and the bytes of an object's header.
_GCOL, _GCOL_MIN_SIZE, _GCOL_OBJECT_HEADER = b"GCOL", 4096, 16


def _global_heap_problem(data: bytes) -> str | None:
    """What is wrong with a global heap collection of the file *data*, or None.

    HDF5 walks a collection's objects by their sizes when it first reads a string
    stored there, and with a damaged size it can walk in place forever (a free-space
    object of size 0), so navreach walks every collection first, as HDF5 does, and
    refuses a file whose objects do not end exactly where the collection ends.
    """
    start = data.find(_GCOL)
    while start != -1:
        header = data[start : start + 16]
        if len(header) == 16 and header[4] == 1:
            size = struct.unpack_from("<Q", header, 8)[0]
            end = start + size
            if _GCOL_MIN_SIZE <= size and end <= len(data):
                at = start + 16
                while at < end:
                    if end - at < _GCOL_OBJECT_HEADER:  # too small for a header: free space
                        break
                    index, _, _, length = struct.unpack_from("<HHIQ", data, at)
                    if index == 0:  # the free space, which runs to the end
                        if length != end - at:
                            return f"the global heap at byte {start} has free space of {length} bytes where {end - at} are left"
                        break
                    at += _GCOL_OBJECT_HEADER + -(-length // 8) * 8
                if at > end:
                    return f"an object of the global heap at byte {start} runs past its end"
        start = data.find(_GCOL, start + 1)
    return None


class _Bad(Exception):
    """A problem at one HDF5 path; becomes ``FormatError("<file>: <path>: <problem>")``."""

    def __init__(self, path: str, problem: str) -> None:
        super().__init__(f"{path}: {problem}")


def _check_root(f: h5py.File, where: str) -> int:
    """The file's format version, after checking that it is a result this navreach reads."""
    names = _attribute_names(f.id)
    kind = _root_attribute(f, names, TYPE_ATTR, _A_STRING)
    if kind is None:
        raise FormatError(f"{where}: not a navreach result file")
    if kind != "result":
        raise FormatError(f"{where}: not a navreach result file (navreach-type {kind!r})")
    version = _root_attribute(f, names, VERSION_ATTR, _A_INT)
    if version is None or version < 1:
        raise _Bad("/", f"attribute {VERSION_ATTR!r} is missing or not a format version")
    if version > FORMAT_VERSION:
        raise FormatError(
            f"{where}: written by a newer navreach (format version {version}); "
            f"this navreach reads format versions up to {FORMAT_VERSION}"
        )
    return version


def _root_attribute(f: h5py.File, names: list[bytes], name: str, kind: str) -> Any:
    """The root attribute *name* if it is there and of *kind*, else None."""
    if name.encode() not in names:
        return None
    aid = h5py.h5a.open(f.id, name.encode())
    found, shape = _attribute_layout(aid)
    return _read_attribute(aid, kind, shape) if found == kind else None


#: Each group kind's attributes besides navreach-type and navreach-version.
_GROUP_ATTRS: dict[str, dict[str, str]] = {
    "system": {},
    "sets": {},
    "polytope": {"dim": _A_INT, "minimal": _A_BOOL},
    "union": {"pieces": _A_INT, "dim": _A_INT},
    "union-sequence": {"count": _A_INT, "pieces": _A_INT, "dim": _A_INT},
    "course": {"stages": _A_INT},
    "stage": {"name": _A_STRING, "direction": _A_INT},
    "alone": {"steps": _A_INT, "fixed_point": _A_BOOL, "repeats": _A_INT},
    "heights": {"modes": _A_INT},
    "height": {"height": _A_FLOAT},
    "stage-height": {"height": _A_FLOAT},
    "maps": {"count": _A_INT},
}

#: Group attributes of formats before :data:`PACKED_VERSION` where they differ.
_UNPACKED_GROUP_ATTRS: dict[str, dict[str, str]] = {"union-sequence": {"count": _A_INT}}


def _group_attrs(kind: str, version: int) -> dict[str, str]:
    if version < PACKED_VERSION and kind in _UNPACKED_GROUP_ATTRS:
        return _UNPACKED_GROUP_ATTRS[kind]
    return _GROUP_ATTRS[kind]


def _root_attrs(version: int, course: bool = False, heights: bool = False) -> dict[str, str]:
    """The root's attributes in format *version* (a *course*'s from format 4 on, apex-height
    modes' from format 5 on), besides navreach-type and -version."""
    attrs = {
        "navreach_version": _A_STRING,
        "scenario_name": _A_STRING,
        "scenario_kind": _A_STRING,
        "scenario_source": _A_STRING,
        "scenario_text": _A_STRING,
        "scenario_sha256": _A_STRING,
        "arithmetic": _A_STRING,
        "max_steps": _A_INT,
        "steps": _A_INT,
        "fixed_point": _A_BOOL,
        "repeats": _A_INT,
        "seconds": _A_FLOAT,
        "state_names": _A_STRINGS,
        "control_names": _A_STRINGS,
        "units": _A_STRINGS,
    }
    if version >= ROBUST_VERSION:
        attrs["robust"] = _A_BOOL
    if version >= DIGEST_VERSION:
        attrs[DIGEST_ATTR] = _A_STRING
    if course:
        attrs["stages"] = _A_INT
    if heights:
        attrs["heights"] = _A_INT
    return attrs


@dataclass
class _Array:
    """A dataset that passed the layout check; its values come in the value check."""

    path: str
    did: Any
    kind: str
    shape: tuple[int, ...]
    #: The float dataset an ``_exact`` dataset must round to.
    companion: str | None = None
    #: float64 array, Fractions (``_exact``) or str (the digests table).
    values: np.ndarray | None = None
    digest: str | None = None


class _Checker:
    """The checks of one open file, pass by pass, and the result built from what passed.

    Every check names the HDF5 path it concerns; :attr:`at` is the path being read, for
    errors that HDF5 itself raises.  The walk follows the documented tree (the format
    document's order; members of a union or sequence in numeric order), so "the first
    bad path" is the first in that order.  It works on h5py's low-level identifiers
    (one HDF5 call per question), which keeps a complete check faster than h5py's
    high-level objects were at reading alone.
    """

    def __init__(self, f: h5py.File, version: int, size: int) -> None:
        self.version = version
        self.size = size
        self.root = f.id
        self.declared = 0
        self.at = "/"
        self.exact = False
        self.course = False
        self.heights = False
        #: The next modes of each ``/heights/h/f`` group, as its members name them.
        self.maps: dict[str, tuple[int, ...]] = {}
        self.groups: dict[str, dict[str, Any]] = {}
        self.arrays: dict[str, _Array] = {}
        self.table: _Array | None = None
        #: The packed groups (format 5): path and whether a sequence, checked after the values.
        self.packed: list[tuple[str, bool]] = []

    # -- pass 1: the layout, no data read ----------------------------------------------

    def check_layout(self) -> None:
        version, f = self.version, self.root
        self.course = version >= COURSE_VERSION and b"stages" in _attribute_names(f)
        self.heights = version >= HEIGHTS_VERSION and b"heights" in _attribute_names(f)
        root = self.group_attributes(f, "/", "result", _root_attrs(version, self.course, self.heights))
        name = root["arithmetic"]
        if name not in ("float", "exact"):
            raise _Bad("/", f"attribute 'arithmetic' is {name!r}, expected 'float' or 'exact'")
        self.exact = name == "exact"
        if not _HEX_SHA256.fullmatch(root["scenario_sha256"]):
            raise _Bad("/", "attribute 'scenario_sha256' is not a lowercase hexadecimal SHA-256")
        if version >= DIGEST_VERSION and not _HEX_SHA256.fullmatch(root[DIGEST_ATTR]):
            raise _Bad("/", f"attribute {DIGEST_ATTR!r} is not a lowercase hexadecimal SHA-256")
        steps, max_steps, repeats = root["steps"], root["max_steps"], root["repeats"]
        if max_steps < 1 or steps < 0:
            raise _Bad("/", f"attributes 'steps' {steps} and 'max_steps' {max_steps} are not step counts")
        if repeats != NO_REPEAT and not (root["fixed_point"] and 0 <= repeats < steps):
            raise _Bad("/", f"attribute 'repeats' is {repeats}, but steps is {steps} (fixed point: {root['fixed_point']})")
        if not math.isfinite(root["seconds"]):
            raise _Bad("/", "attribute 'seconds' is not finite")
        robust = version >= ROBUST_VERSION and root["robust"]

        modes = ["course", "heights"] if self.course and self.heights else ["course"] if self.course else ["heights"] if self.heights else []
        top = ["system", "sets", *modes] + ([DIGESTS] if version >= DIGEST_VERSION else [])
        self.members(f, "/", top)
        n, m = self.system(f)
        for key, size in (("state_names", n), ("units", n), ("control_names", m)):
            if len(root[key]) != size:
                raise _Bad("/", f"attribute {key!r} has {len(root[key])} entries, expected {size}")
        if self.course and self.heights:
            self.height_sets(f, n, m, steps, root["heights"], robust, maps_only=True)
            self.course_height_sets(f, n, steps, root["stages"], root["heights"], robust)
        elif self.course:
            if robust and version < ROBUST_COURSE_VERSION:
                raise _Bad("/", f"attribute 'robust' is true, but robust courses are not part of format {version} (only from {ROBUST_COURSE_VERSION} on)")
            self.course_sets(f, n, m, steps, root["stages"], robust)
        elif self.heights:
            self.height_sets(f, n, m, steps, root["heights"], robust)
        else:
            self.sets(f, n, m, steps, robust)
        if version >= DIGEST_VERSION:
            self.table = self.dataset(f, "/", DIGESTS, ("rows", 2), _STRING, register=False)

    def system(self, f: Any, where: str = "/", name: str = "system") -> tuple[int, int]:
        """Check ``/system`` (or the system group *name* of *where*); the state and
        control dimensions n and m."""
        path = _join(where, name)
        g = self.group(f, where, name, "system")
        self.members(g, path, self.array_names(("A", "B", "c")))
        n, cols = self.array(g, path, "A", ("n", "n"))
        if cols != n or n < 1:
            raise _Bad(f"{path}/A", f"shape {(n, cols)}, expected (n, n) with n >= 1")
        m = self.array(g, path, "B", (n, "m"))[1]
        if m < 1:
            raise _Bad(f"{path}/B", f"shape {(n, m)}, expected (n, m) with m >= 1")
        self.array(g, path, "c", (n,))
        return n, m

    def height_sets(self, f: Any, n: int, m: int, steps: int, count: int, robust: bool = False, maps_only: bool = False) -> None:
        """``/sets`` of apex-height modes (U, D, step_seconds; W when robust) and
        ``/heights``: one group per mode, with its sets (``E`` sequences when robust; none
        when *maps_only*, a course with apex heights) and its maps to the allowed next
        modes."""
        g = self.group(f, "/", "sets", "sets")
        dims = {"n": n, "m": m}
        self.table_members(g, "/sets", _course_sets_table(robust), dims, steps)
        if count < 1:
            raise _Bad("/", f"attribute 'heights' is {count}, expected at least 1")
        heights = self.group(f, "/", "heights", "heights")
        if self.groups["/heights"]["modes"] != count:
            raise _Bad("/heights", f"attribute 'modes' is {self.groups['/heights']['modes']}, the root's heights is {count}")
        self.numbered_members(heights, "/heights", "modes", count, lambda h: _stage_name(h, count))
        for h in range(count):
            name = _stage_name(h, count)
            path = f"/heights/{name}"
            mode = self.group(heights, "/heights", name, "height")
            if not math.isfinite(self.groups[path]["height"]):
                raise _Bad(path, "attribute 'height' is not finite")
            self.table_members(mode, path, _HEIGHT_MAPS_ONLY if maps_only else _height_table(robust), dims, steps, more=("f",))
            maps = self.group(mode, path, "f", "maps")
            names = self.members(maps, f"{path}/f", None)
            allowed = sorted(int(name) for name in names if name.isdigit() and _stage_name(int(name), count) == name and int(name) < count)
            if len(allowed) != len(names) or self.groups[f"{path}/f"]["count"] != len(names) or h not in allowed:
                raise _Bad(f"{path}/f", f"members must be the allowed next modes (0 to {count - 1}, {h} among them), one per 'count'")
            self.maps[f"{path}/f"] = tuple(allowed)
            for h_next in allowed:
                if self.system(maps, f"{path}/f", _stage_name(h_next, count)) != (n, m):
                    raise _Bad(f"{path}/f/{h_next}", f"a system of another shape than /system's {(n, m)}")

    def sets(self, f: Any, n: int, m: int, steps: int, robust: bool) -> None:
        g = self.group(f, "/", "sets", "sets")
        self.table_members(g, "/sets", _sets_table(robust, False), {"n": n, "m": m}, steps)

    def table_members(self, g: Any, path: str, table: tuple[_Member, ...], dims: dict[str, int], steps: int, more: tuple[str, ...] = ()) -> None:
        """Check that *g* holds exactly the members of *table* (and *more*, checked by the
        caller), then each of them in the table's order."""
        self.members(g, path, [*(member.name for member in table), *more])
        for member in table:
            dim = dims[member.dim]
            if member.kind == _POLYTOPE:
                self.polytope(g, path, member.name, dim)
            elif member.kind == _UNION:
                self.union(g, path, member.name, dim)
            elif member.kind == _SEQUENCE:
                self.sequence(g, path, member.name, steps + 1, dim)
            else:
                self.dataset(g, path, member.name, (steps + 1,), _FLOAT64)

    def course_sets(self, f: Any, n: int, m: int, steps: int, stages: int, robust: bool = False) -> None:
        """``/sets`` of a course (U, D, step_seconds; W when robust) and ``/course``: one
        group per stage (with ``E`` sequences when robust)."""
        g = self.group(f, "/", "sets", "sets")
        dims = {"n": n, "m": m}
        self.table_members(g, "/sets", _course_sets_table(robust), dims, steps)
        if stages < 1:
            raise _Bad("/", f"attribute 'stages' is {stages}, expected at least 1")
        course = self.group(f, "/", "course", "course")
        if self.groups["/course"]["stages"] != stages:
            raise _Bad("/course", f"attribute 'stages' is {self.groups['/course']['stages']}, the root's is {stages}")
        self.numbered_members(course, "/course", "stages", stages, lambda s: _stage_name(s, stages, self.version))
        for s in range(stages):
            name = _stage_name(s, stages, self.version)
            path = f"/course/{name}"
            stage = self.group(course, "/course", name, "stage")
            self.table_members(stage, path, _stage_table(robust), dims, steps, more=("alone",))
            alone = self.group(stage, path, "alone", "alone")
            a_path = f"{path}/alone"
            a_steps = self.groups[a_path]["steps"]
            if a_steps < 0 or a_steps > steps:
                raise _Bad(a_path, f"attribute 'steps' is {a_steps}, expected 0 to the course's {steps}")
            self.table_members(alone, a_path, _alone_table(robust), dims, a_steps)

    def course_height_sets(self, f: Any, n: int, steps: int, stages: int, heights: int, robust: bool = False) -> None:
        """``/course`` of a course with apex heights: one group per stage, and in it one
        ``stage-height`` group per apex height (the stage table and its ``alone``; with
        ``E`` sequences when robust)."""
        if stages < 1:
            raise _Bad("/", f"attribute 'stages' is {stages}, expected at least 1")
        course = self.group(f, "/", "course", "course")
        if self.groups["/course"]["stages"] != stages:
            raise _Bad("/course", f"attribute 'stages' is {self.groups['/course']['stages']}, the root's is {stages}")
        self.numbered_members(course, "/course", "stages", stages, lambda s: _stage_name(s, stages))
        dims = {"n": n}
        for s in range(stages):
            name = _stage_name(s, stages)
            path = f"/course/{name}"
            stage = self.group(course, "/course", name, "stage")
            self.numbered_members(stage, path, "heights", heights, lambda h: _stage_name(h, heights))
            for h in range(heights):
                h_name = _stage_name(h, heights)
                h_path = f"{path}/{h_name}"
                sub = self.group(stage, path, h_name, "stage-height")
                if self.groups[h_path]["height"] != self.groups[f"/heights/{h_name}"]["height"]:
                    raise _Bad(h_path, f"attribute 'height' is {self.groups[h_path]['height']}, but /heights/{h_name} has {self.groups[f'/heights/{h_name}']['height']}")
                self.table_members(sub, h_path, _stage_table(robust), dims, steps, more=("alone",))
                alone = self.group(sub, h_path, "alone", "alone")
                a_path = f"{h_path}/alone"
                a_steps = self.groups[a_path]["steps"]
                if a_steps < 0 or a_steps > steps:
                    raise _Bad(a_path, f"attribute 'steps' is {a_steps}, expected 0 to the course's {steps}")
                self.table_members(alone, a_path, _alone_table(robust), dims, a_steps)

    def polytope(self, parent: Any, where: str, name: str, dim: int) -> None:
        path = _join(where, name)
        g = self.group(parent, where, name, "polytope")
        if self.groups[path]["dim"] != dim:
            raise _Bad(path, f"attribute 'dim' is {self.groups[path]['dim']}, expected {dim}")
        self.members(g, path, self.array_names(("A", "b", "vertices")))
        rows = self.array(g, path, "A", ("rows", dim))[0]
        self.array(g, path, "b", (rows,))
        vertices = self.array(g, path, "vertices", ("vertices", dim))[0]
        if rows < 1:
            raise _Bad(f"{path}/A", "no rows: a polytope needs at least one halfspace")
        if vertices < 1:
            raise _Bad(f"{path}/vertices", "no rows: a polytope of a result has at least one vertex")

    def union(self, parent: Any, where: str, name: str, dim: int) -> None:
        path = _join(where, name)
        g = self.group(parent, where, name, "union")
        attrs = self.groups[path]
        if attrs["dim"] != dim:
            raise _Bad(path, f"attribute 'dim' is {attrs['dim']}, expected {dim}")
        if self.version >= PACKED_VERSION:
            self.pack(g, path, attrs["pieces"], dim, None)
            return
        for i in range(self.numbered_members(g, path, "pieces", attrs["pieces"])):
            self.polytope(g, path, str(i), dim)

    def sequence(self, parent: Any, where: str, name: str, count: int, dim: int) -> None:
        path = _join(where, name)
        g = self.group(parent, where, name, "union-sequence")
        attrs = self.groups[path]
        if self.version >= PACKED_VERSION:
            if attrs["count"] != count:
                raise _Bad(path, f"attribute 'count' is {attrs['count']}, expected steps + 1 = {count}")
            if attrs["dim"] != dim:
                raise _Bad(path, f"attribute 'dim' is {attrs['dim']}, expected {dim}")
            self.pack(g, path, attrs["pieces"], dim, count)
            return
        found = self.numbered_members(g, path, "count", attrs["count"])
        if found != count:
            raise _Bad(path, f"attribute 'count' is {found}, expected steps + 1 = {count}")
        for k in range(count):
            self.union(g, path, str(k), dim)

    def pack(self, g: Any, path: str, pieces: int, dim: int, count: int | None) -> None:
        """Check a packed union (*count* None) or sequence of *count* unions (format 5):
        its datasets and their shapes; the index is checked with the values."""
        self.members(g, path, [*self.array_names(("A", "b", "vertices")), "index", *(["unions"] if count is not None else [])])
        if pieces < 0:
            raise _Bad(path, f"attribute 'pieces' is {pieces}, not a number of pieces")
        rows = self.array(g, path, "A", ("rows", dim))[0]
        self.array(g, path, "b", (rows,))
        vertices = self.array(g, path, "vertices", ("vertices", dim))[0]
        self.dataset(g, path, "index", (pieces, _INDEX_COLUMNS), _INT64)
        if count is not None:
            self.dataset(g, path, "unions", (count,), _INT64)
        if rows < pieces or vertices < pieces:
            raise _Bad(path, f"{rows} rows and {vertices} vertices for {pieces} pieces: each piece needs at least one of each")
        self.packed.append((path, count is not None))

    def numbered_members(self, g: Any, path: str, key: str, count: int, name_of: Any = str) -> int:
        """Check that *g*'s members are exactly ``name_of(i)`` for i = 0 .. count-1
        ("0" .. "count-1" unless told); *count*."""
        names = self.members(g, path, None)
        # Compared with what is there before any list of count names is made: a count of
        # 10^10 costs nothing.
        if count != len(names):
            raise _Bad(path, f"attribute {key!r} is {count}, but the group has {len(names)} members")
        self.members(g, path, [name_of(i) for i in range(count)], names)
        return count

    def array_names(self, names: tuple[str, ...]) -> list[str]:
        return [*names, *(f"{name}_exact" for name in names)] if self.exact else list(names)

    def array(self, g: Any, where: str, name: str, shape: tuple[int | str, ...]) -> tuple[int, ...]:
        """Check the float dataset *name* and, in exact mode, its ``_exact`` companion."""
        found = self.dataset(g, where, name, shape, _FLOAT64).shape
        if self.exact:
            self.dataset(g, where, f"{name}_exact", found, _STRING, companion=_join(where, name))
        return found

    def members(self, g: Any, path: str, expected: list[str] | None, found: list[str] | None = None) -> list[str]:
        """The names of *g*'s links, each checked to be a hard link; with *expected*,
        checked to be exactly those."""
        if found is None:
            self.at = path
            links: list[tuple[bytes, int]] = []
            g.links.iterate(lambda name, info: links.append((name, info.type)), info=True)
            found = []
            for raw, kind in links:
                try:
                    name = raw.decode("utf-8")
                except UnicodeDecodeError:
                    raise _Bad(path, f"a member's name {raw!r} is not UTF-8") from None
                if kind != h5py.h5l.TYPE_HARD:
                    raise _Bad(_join(path, name), _link_problem(g, name))
                found.append(name)
        if expected is not None:
            have = set(found)
            for name in expected:
                if name not in have:
                    raise _Bad(_join(path, name), "missing")
            extra = sorted(have - set(expected))
            if extra:
                raise _Bad(_join(path, extra[0]), "not part of the format (unexpected member)")
        return found

    def open(self, parent: Any, path: str, name: str, want: type) -> tuple[Any, int]:
        """The object *name* of *parent*, checked to be of the identifier type *want* and
        reached by this one link; with its number of attributes."""
        self.at = path
        oid = h5py.h5o.open(parent, name.encode("utf-8"))
        if not isinstance(oid, want):
            found = {h5py.h5g.GroupID: "a group", h5py.h5d.DatasetID: "a dataset"}.get(type(oid), "a named datatype")
            expected = "a group" if want is h5py.h5g.GroupID else "a dataset"
            raise _Bad(path, f"{found}, expected {expected}")
        info = h5py.h5o.get_info(oid)
        if info.rc != 1:
            raise _Bad(path, f"reached by {info.rc} hard links; an object of a result has one path only")
        return oid, info.num_attrs

    def group(self, parent: Any, where: str, name: str, kind: str) -> Any:
        path = _join(where, name)
        gid, _ = self.open(parent, path, name, h5py.h5g.GroupID)
        self.group_attributes(gid, path, kind, _group_attrs(kind, self.version))
        return gid

    def group_attributes(self, gid: Any, path: str, kind: str, spec: dict[str, str]) -> dict[str, Any]:
        """Check and read the group's attributes, all of them: the documented ones and
        no other."""
        self.at = path
        names = {raw.decode("utf-8", "replace"): raw for raw in _attribute_names(gid)}
        found = self.attribute(gid, path, names, TYPE_ATTR, _A_STRING)
        if found != kind:
            raise _Bad(path, f"{TYPE_ATTR} is {found!r}, expected {kind!r}")
        version = self.attribute(gid, path, names, VERSION_ATTR, _A_INT)
        if version > FORMAT_VERSION:
            raise _Bad(
                path,
                f"written by a newer navreach (format version {version}); "
                f"this navreach reads format versions up to {FORMAT_VERSION}",
            )
        if version != self.version:
            raise _Bad(path, f"{VERSION_ATTR} is {version}, but the file is format version {self.version}")
        for name in names:
            if name not in spec and name not in (TYPE_ATTR, VERSION_ATTR):
                raise _Bad(path, f"attribute {name!r} is not part of the format")
        values = {TYPE_ATTR: found, VERSION_ATTR: version}
        for name, want in spec.items():
            values[name] = self.attribute(gid, path, names, name, want)
        self.groups[path] = values
        return values

    def attribute(self, gid: Any, path: str, names: dict[str, bytes], name: str, want: str) -> Any:
        """The attribute *name*, its type and shape checked before it is read."""
        if name not in names:
            raise _Bad(path, f"no attribute {name!r}")
        aid = h5py.h5a.open(gid, names[name])
        kind, shape = _attribute_layout(aid)
        if kind != want:
            raise _Bad(path, f"attribute {name!r} is not {want} (dtype {aid.dtype}, shape {shape})")
        if shape and shape[0] * MIN_ELEMENT_BYTES > self.size:
            raise _Bad(path, f"attribute {name!r} declares {shape[0]} strings, more than the file can hold")
        try:
            return _read_attribute(aid, kind, shape)
        except ValueError as exc:
            raise _Bad(path, f"attribute {name!r} cannot be read: {_detail(exc)}") from None

    def dataset(
        self,
        parent: Any,
        where: str,
        name: str,
        shape: tuple[int | str, ...],
        kind: str,
        companion: str | None = None,
        register: bool = True,
    ) -> _Array:
        """Check a dataset's kind, dtype, storage and shape (an ``int`` extent is required,
        a ``str`` one is free and names it in messages), and count its size."""
        path = _join(where, name)
        did, attributes = self.open(parent, path, name, h5py.h5d.DatasetID)
        if attributes:
            raise _Bad(path, "has attributes; the datasets of a result have none")
        tid = did.get_type()
        if kind == _FLOAT64:
            if tid.get_class() != h5py.h5t.FLOAT or tid.get_size() != 8:
                raise _Bad(path, f"dtype {did.dtype}, expected float64")
        elif kind == _INT64:
            if tid.get_class() != h5py.h5t.INTEGER or tid.get_size() != 8 or tid.get_sign() != h5py.h5t.SGN_2:
                raise _Bad(path, f"dtype {did.dtype}, expected int64")
        elif tid.get_class() != h5py.h5t.STRING or not tid.is_variable_str() or tid.get_cset() != h5py.h5t.CSET_UTF8:
            raise _Bad(path, f"dtype {did.dtype}, expected variable-length UTF-8 strings")
        space = did.get_space()
        found = None if space.get_simple_extent_type() == h5py.h5s.NULL else space.shape
        if found is None or len(found) != len(shape) or any(
            isinstance(want, int) and got != want for got, want in zip(found, shape)
        ):
            expected = "(" + ", ".join(str(w) for w in shape) + ("," if len(shape) == 1 else "") + ")"
            raise _Bad(path, f"shape {found}, expected {expected}")
        plist = did.get_create_plist()
        if plist.get_layout() == h5py.h5d.VIRTUAL:
            raise _Bad(path, "a virtual dataset (its data would come from other datasets), not allowed")
        if plist.get_external_count():
            raise _Bad(path, "stored in an external file, not allowed")
        if plist.get_nfilters():
            raise _Bad(path, "compressed or filtered, not allowed")
        nbytes = math.prod(found) * MIN_ELEMENT_BYTES
        self.declared += nbytes
        if nbytes > self.size:
            raise _Bad(path, f"shape {found} declares {nbytes} bytes, more than the file's {self.size}")
        if self.declared > self.size:
            raise _Bad(path, f"the datasets up to here declare {self.declared} bytes, more than the file's {self.size}")
        array = _Array(path, did, kind, found, companion)
        if register:
            self.arrays[path] = array
        return array

    # -- pass 2: the values ------------------------------------------------------------

    def check_values(self) -> None:
        arrays = list(self.arrays.values()) + ([self.table] if self.table is not None else [])
        digests = self.version >= DIGEST_VERSION
        for array in arrays:
            self.at = array.path
            raw = _read_dataset(array.did, array.kind, array.shape)
            if array.kind == _FLOAT64:
                finite = np.isfinite(raw).ravel()
                if not finite.all():
                    first = int(np.argmin(finite))
                    raise _Bad(array.path, f"element {_index(first, raw.shape)} is {raw.ravel()[first]}, not finite")
                array.values = raw
            elif array.kind == _INT64:
                array.values = raw
            else:
                array.values = self.strings(array, raw)
            if digests:
                array.digest = _sha256(_dataset_record(array.kind, array.shape, raw))
        for path, sequence in self.packed:
            self.check_index(path, sequence)

    def check_index(self, path: str, sequence: bool) -> None:
        """A packed group's ``index`` (and a sequence's ``unions``) fit its arrays: every
        piece has at least one row and one vertex, ``minimal`` is 0 or 1, the counts add up
        to the rows of ``A`` and ``vertices`` (and the pieces of the unions to the pieces)."""
        self.at = f"{path}/index"
        index = self.arrays[f"{path}/index"].values
        assert index is not None
        rows, vertices = self.arrays[f"{path}/A"].shape[0], self.arrays[f"{path}/vertices"].shape[0]
        for column, what, total in ((0, "rows", rows), (1, "vertices", vertices)):
            counts = index[:, column]
            bad = np.flatnonzero((counts < 1) | (counts > total))
            if len(bad):
                raise _Bad(self.at, f"element ({int(bad[0])}, {column}) is {int(counts[bad[0]])}: a piece has 1 to {total} {what}")
            if sum(counts.tolist()) != total:
                raise _Bad(self.at, f"the pieces' {what} add up to {sum(counts.tolist())}, but there are {total}")
        bad = np.flatnonzero((index[:, 2] != 0) & (index[:, 2] != 1))
        if len(bad):
            raise _Bad(self.at, f"element ({int(bad[0])}, 2) is {int(index[bad[0], 2])}, not 0 or 1 (minimal)")
        if sequence:
            self.at = f"{path}/unions"
            unions = self.arrays[self.at].values
            assert unions is not None
            pieces = len(index)
            bad = np.flatnonzero((unions < 0) | (unions > pieces))
            if len(bad):
                raise _Bad(self.at, f"element ({int(bad[0])},) is {int(unions[bad[0]])}: a union has 0 to {pieces} pieces")
            if sum(unions.tolist()) != pieces:
                raise _Bad(self.at, f"the unions' pieces add up to {sum(unions.tolist())}, but there are {pieces}")

    def strings(self, array: _Array, raw: np.ndarray) -> np.ndarray:
        """The strings of *array*: decoded, and for an ``_exact`` dataset parsed as
        rationals and compared with the float companion."""
        out = np.empty(raw.shape, dtype=object)
        flat = out.ravel()
        floats = None if array.companion is None else self.arrays[array.companion].values
        floats = None if floats is None else floats.ravel()
        # The same number recurs (a vertex shared by neighbouring pieces, 0, 1 and -1 in
        # the rows): each distinct string is parsed once, with its nearest double.
        parsed: dict[str, tuple[Fraction, float]] = {}
        for i, item in enumerate(raw.ravel()):
            try:
                text = _text(item)
            except UnicodeDecodeError:
                raise _Bad(array.path, f"element {_index(i, raw.shape)} is not UTF-8") from None
            if floats is None:
                flat[i] = text
                continue
            known = parsed.get(text)
            if known is None:
                value = _parse_exact(text, array.path, i, raw.shape)
                try:
                    nearest = float(value)
                except OverflowError:
                    nearest = math.inf
                known = parsed[text] = (value, nearest)
            value, nearest = known
            if nearest != floats[i]:
                raise _Bad(
                    array.path,
                    f"element {_index(i, raw.shape)} is not the value of {array.companion}: its nearest "
                    f"double is {nearest!r}, {array.companion} holds {float(floats[i])!r}",
                )
            flat[i] = value
        return out

    # -- pass 3: the digests -----------------------------------------------------------

    def check_digests(self) -> str | None:
        """The matching ``content_sha256``, or None for a file without digests."""
        table = self.table
        if table is None:
            return None
        self.at = table.path
        assert table.digest is not None and table.values is not None
        root_digest = self.groups["/"][DIGEST_ATTR]
        if table.digest != root_digest:
            raise _Bad(table.path, f"its SHA-256 does not match the root attribute {DIGEST_ATTR}")
        rows = table.values.tolist()
        listed = {path: digest for path, digest in rows}
        if [path for path, _ in rows] != sorted(listed):
            raise _Bad(table.path, "rows not in order of their paths, or a path listed twice")
        computed: dict[str, str | None] = {path: _sha256(_group_record(a)) for path, a in self.groups.items()}
        computed.update((path, array.digest) for path, array in self.arrays.items())
        for path, digest in computed.items():
            if path not in listed:
                raise _Bad(path, f"not listed in {table.path}: added since navreach wrote the file")
            if listed[path] != digest:
                raise _Bad(path, "digest mismatch: changed since navreach wrote the file")
        for path in listed:
            if path not in computed:
                raise _Bad(path, f"listed in {table.path} but not in the file: removed since navreach wrote it")
        return root_digest

    # -- the result --------------------------------------------------------------------

    def build(self, where: str) -> AnyResult:
        root = self.groups["/"]
        arith = arithmetic(root["arithmetic"])
        self.at = "/"
        try:
            scenario = parse_scenario(root["scenario_text"], root["scenario_source"])
            if scenario.max_steps != root["max_steps"]:
                scenario = scenario.with_max_steps(root["max_steps"])
        except ScenarioError as exc:
            raise FormatError(f"{where}: the stored scenario does not validate: {_one_line(str(exc))}") from exc
        if scenario.sha256 != root["scenario_sha256"]:
            raise _Bad("/", "attribute 'scenario_text' does not match its SHA-256 (scenario_sha256)")
        for key, stored in (
            ("scenario_name", scenario.name),
            ("scenario_kind", scenario.kind),
            ("state_names", tuple(scenario.state_names)),
            ("control_names", tuple(scenario.control_names)),
            ("units", tuple(scenario.units)),
        ):
            if stored != root[key]:
                raise _Bad("/", f"attribute {key!r} does not match the stored scenario")
        robust = self.version >= ROBUST_VERSION and root["robust"]
        if robust and scenario.disturbance is None:
            raise _Bad("/", "attribute 'robust' is true, but the stored scenario has no disturbance")

        A, B, c = (self.values(f"/system/{key}", arith) for key in ("A", "B", "c"))
        system = AffineSystem(A, B, c, arith)
        sets = self.read_members("/sets", _course_sets_table(robust) if self.heights else _sets_table(robust, self.course), arith)
        if self.course and self.heights:
            return self.build_course_heights(scenario, arith, sets, robust)
        if self.course:
            if scenario.heights is not None:
                raise _Bad("/", "no attribute 'heights', but the stored scenario has apex-height modes")
            return self.build_course(scenario, arith, system, sets, robust)
        if self.heights:
            return self.build_heights(scenario, arith, sets["U"], sets["D"], sets.get("W"))
        if scenario.heights is not None:
            raise _Bad("/", "no attribute 'heights', but the stored scenario has apex-height modes")
        R = sets["C"] if robust else sets["R"]
        repeats = root["repeats"]
        reach = ReachSets(R, sets["P"], root["fixed_point"], None if repeats == NO_REPEAT else repeats, sets["step_seconds"], sets.get("E"))
        problem = NavigationProblem(system, sets["U"], sets["D"], sets["G"], sets["O"], sets.get("W"))
        return ReachResult(
            scenario, arith.name, problem, reach, root["max_steps"], root["seconds"], root["navreach_version"]
        )

    def build_course(self, scenario: Any, arith: Arithmetic, system: AffineSystem, sets: dict[str, Any], robust: bool = False) -> CourseResult:
        root = self.groups["/"]
        count = root["stages"]
        if scenario.course is None or len(scenario.course) != count:
            raise _Bad("/", f"attribute 'stages' is {count}, but the stored scenario is not a course of {count} obstacles")
        stages, stage_sets = [], []
        for s in range(count):
            path = f"/course/{_stage_name(s, count, self.version)}"
            attrs = self.groups[path]
            unions = self.read_members(path, _stage_table(robust), arith)
            alone_attrs = self.groups[f"{path}/alone"]
            alone_sets = self.read_members(f"{path}/alone", _alone_table(robust), arith)
            repeats = alone_attrs["repeats"]
            alone = ReachSets(
                alone_sets["R"], alone_sets["P"], alone_attrs["fixed_point"], None if repeats == NO_REPEAT else repeats,
                alone_sets["step_seconds"], alone_sets.get("E"),
            )
            stages.append(
                CourseStage(
                    name=attrs["name"], direction=attrs["direction"], goal=unions["G"], obstacle=unions["O"],
                    back=unions["B"], avoid=unions["A"], leap=unions["L"],
                )
            )
            stage_sets.append(StageSets(unions["R"], unions["P"], unions["W"], alone, alone_sets["W"], unions["DL"], unions.get("E")))
        repeats = root["repeats"]
        course = CourseSets(stage_sets, root["fixed_point"], None if repeats == NO_REPEAT else repeats, sets["step_seconds"])
        problem = CourseProblem(system, sets["U"], sets["D"], tuple(stages), sets.get("W"))
        return CourseResult(scenario, arith.name, problem, course, root["max_steps"], root["seconds"], root["navreach_version"])

    def build_course_heights(self, scenario: Any, arith: Arithmetic, sets: dict[str, Any], robust: bool = False) -> CourseHeightResult:
        root = self.groups["/"]
        count, m = root["stages"], root["heights"]
        if scenario.course is None or len(scenario.course) != count or scenario.heights is None or len(scenario.heights) != m:
            raise _Bad("/", f"attributes 'stages' {count} and 'heights' {m}, but the stored scenario is not a course of {count} obstacles with {m} apex heights")
        transitions = height_transitions(scenario.hopper)
        systems = []
        for h in range(m):
            path = f"/heights/{_stage_name(h, m)}"
            if self.groups[path]["height"] != float(scenario.heights[h]):
                raise _Bad(path, f"attribute 'height' is {self.groups[path]['height']}, but the stored scenario's apex height {h} is {scenario.heights[h]}")
            allowed = self.maps[f"{path}/f"]
            if allowed != transitions[h]:
                raise _Bad(f"{path}/f", f"maps to modes {list(allowed)}, but the stored scenario allows {list(transitions[h])}")
            systems.append(tuple(self.system_of(f"{path}/f/{_stage_name(j, m)}", arith) for j in allowed))
        per_height: list[list[CourseStage]] = [[] for _ in range(m)]
        stage_sets: list[list[StageModeSets]] = []
        alone_sets: list[HeightSets] = []
        for s in range(count):
            path = f"/course/{_stage_name(s, count)}"
            attrs = self.groups[path]
            row, alone_modes = [], []
            for h in range(m):
                h_path = f"{path}/{_stage_name(h, m)}"
                unions = self.read_members(h_path, _stage_table(robust), arith)
                a = self.read_members(f"{h_path}/alone", _alone_table(robust), arith)
                per_height[h].append(
                    CourseStage(
                        name=attrs["name"], direction=attrs["direction"], goal=unions["G"], obstacle=unions["O"],
                        back=unions["B"], avoid=unions["A"], leap=unions["L"],
                    )
                )
                row.append(StageModeSets(unions["R"], unions["P"], unions["W"], a["W"], unions["DL"], unions.get("E")))
                alone_modes.append(ModeSets(a["R"], a["P"], a["W"], a.get("E")))
                a_attrs = self.groups[f"{h_path}/alone"]
            repeats = a_attrs["repeats"]
            alone_sets.append(
                HeightSets(alone_modes, transitions, a_attrs["fixed_point"], None if repeats == NO_REPEAT else repeats, a["step_seconds"])
            )
            stage_sets.append(row)
        controls, domain, W = sets["U"], sets["D"], sets.get("W")
        courses = tuple(CourseProblem(systems[h][transitions[h].index(h)], controls, domain, tuple(per_height[h]), W) for h in range(m))
        stages = tuple(
            HeightProblem(
                controls, domain,
                tuple(HeightMode(float(scenario.heights[h]), per_height[h][s].leap, per_height[h][s].avoid, transitions[h], systems[h]) for h in range(m)),
                W,
            )
            for s in range(count)
        )
        repeats = root["repeats"]
        result_sets = CourseHeightSets(stage_sets, alone_sets, transitions, root["fixed_point"], None if repeats == NO_REPEAT else repeats, sets["step_seconds"])
        problem = CourseHeightProblem(courses, stages)
        return CourseHeightResult(scenario, arith.name, problem, result_sets, root["max_steps"], root["seconds"], root["navreach_version"])

    def read_members(self, path: str, table: tuple[_Member, ...], arith: Arithmetic) -> dict[str, Any]:
        """The members of the group *path* as *table* lists them, by name: polytopes,
        unions, lists of unions and lists of seconds."""
        out: dict[str, Any] = {}
        for member in table:
            where = _join(path, member.name)
            if member.kind == _POLYTOPE:
                out[member.name] = self.polytope_of(where, arith)
            elif member.kind == _UNION:
                out[member.name] = self.union_of(where, arith)
            elif member.kind == _SEQUENCE:
                out[member.name] = self.sequence_of(where, arith)
            else:
                out[member.name] = [float(v) for v in self.values(where, arith)]
        return out

    def build_heights(self, scenario: Any, arith: Arithmetic, controls: Polytope, domain: Polytope, disturbance: Polytope | None = None) -> HeightResult:
        root = self.groups["/"]
        count = root["heights"]
        if scenario.heights is None or len(scenario.heights) != count:
            raise _Bad("/", f"attribute 'heights' is {count}, but the stored scenario does not have {count} apex heights")
        transitions = height_transitions(scenario.hopper)
        modes, mode_sets = [], []
        for h in range(count):
            path = f"/heights/{_stage_name(h, count)}"
            height = self.groups[path]["height"]
            if height != float(scenario.heights[h]):
                raise _Bad(path, f"attribute 'height' is {height}, but the stored scenario's apex height {h} is {scenario.heights[h]}")
            allowed = self.maps[f"{path}/f"]
            if allowed != transitions[h]:
                raise _Bad(f"{path}/f", f"maps to modes {list(allowed)}, but the stored scenario allows {list(transitions[h])}")
            systems = tuple(self.system_of(f"{path}/f/{_stage_name(j, count)}", arith) for j in allowed)
            members = self.read_members(path, _height_table(disturbance is not None), arith)
            modes.append(HeightMode(height, members["G"], members["O"], allowed, systems))
            mode_sets.append(ModeSets(members["R"], members["P"], members["W"], members.get("E")))
        repeats = root["repeats"]
        step_seconds = [float(v) for v in self.values("/sets/step_seconds", arith)]
        sets = HeightSets(mode_sets, transitions, root["fixed_point"], None if repeats == NO_REPEAT else repeats, step_seconds)
        problem = HeightProblem(controls, domain, tuple(modes), disturbance)
        return HeightResult(scenario, arith.name, problem, sets, root["max_steps"], root["seconds"], root["navreach_version"])

    def system_of(self, path: str, arith: Arithmetic) -> AffineSystem:
        A, B, c = (self.values(f"{path}/{key}", arith) for key in ("A", "B", "c"))
        return AffineSystem(A, B, c, arith)

    def values(self, path: str, arith: Arithmetic) -> np.ndarray:
        """The checked values at *path* in *arith*'s number type (the ``_exact`` ones in
        exact mode; ``step_seconds`` has none)."""
        exact = self.arrays.get(f"{path}_exact") if arith.exact else None
        values = (exact or self.arrays[path]).values
        assert values is not None
        return values

    def polytope_of(self, path: str, arith: Arithmetic) -> Polytope:
        A, b, V = (self.values(f"{path}/{key}", arith) for key in ("A", "b", "vertices"))
        return Polytope.from_arrays(A, b, arith, vertices=V, minimal=self.groups[path]["minimal"])

    def union_of(self, path: str, arith: Arithmetic) -> Union:
        attrs = self.groups[path]
        if self.version >= PACKED_VERSION:
            return Union(self.packed_pieces(path, arith), arith, attrs["dim"])
        pieces = [self.polytope_of(f"{path}/{i}", arith) for i in range(attrs["pieces"])]
        return Union(pieces, arith, attrs["dim"])

    def sequence_of(self, path: str, arith: Arithmetic) -> list[Union]:
        attrs = self.groups[path]
        if self.version >= PACKED_VERSION:
            pieces = self.packed_pieces(path, arith)
            counts = self.arrays[f"{path}/unions"].values
            assert counts is not None
            ends = np.cumsum(counts).tolist()
            return [Union(pieces[end - n : end], arith, attrs["dim"]) for n, end in zip(counts.tolist(), ends)]
        return [self.union_of(f"{path}/{k}", arith) for k in range(attrs["count"])]

    def packed_pieces(self, path: str, arith: Arithmetic) -> list[Polytope]:
        """The pieces of a packed group, in order: views of its arrays, sliced by its index."""
        A, b, V = (self.values(f"{path}/{key}", arith) for key in ("A", "b", "vertices"))
        index = self.arrays[f"{path}/index"].values
        assert index is not None
        rows, vertices, minimal = (index[:, i].tolist() for i in range(_INDEX_COLUMNS))
        r_ends, v_ends = np.cumsum(rows).tolist(), np.cumsum(vertices).tolist()
        return [
            Polytope.from_arrays(A[re - r : re], b[re - r : re], arith, vertices=V[ve - v : ve], minimal=bool(mi))
            for r, re, v, ve, mi in zip(rows, r_ends, vertices, v_ends, minimal)
        ]


def _parse_exact(text: str, path: str, flat: int, shape: tuple[int, ...]) -> Fraction:
    """The rational an ``_exact`` string holds, its length checked before it is parsed
    (element *flat* of an array of *shape*, named in messages)."""
    index = _Lazy(lambda: str(_index(flat, shape)))
    if len(text) > MAX_EXACT_CHARS:
        raise _Bad(path, f"element {index} has {len(text)} characters, more than the {MAX_EXACT_CHARS} allowed")
    match = _RATIONAL.fullmatch(text)
    if match is None:
        raise _Bad(path, f"element {index} is {_clip(text)!r}, not a rational 'p/q' or 'p'")
    p, q = match.group(1), match.group(2)
    if len(p.lstrip("-")) > MAX_EXACT_DIGITS or (q is not None and len(q) > MAX_EXACT_DIGITS):
        raise _Bad(path, f"element {index} has more than {MAX_EXACT_DIGITS} digits")
    if q is None:
        return Fraction(int(p))
    num, den = int(p), int(q)
    if den == 1 or math.gcd(num, den) != 1:
        raise _Bad(path, f"element {index} is {_clip(text)!r}, not in lowest terms")
    return Fraction(num, den)


class _Lazy:
    """Text made only when a message is formatted (an element's index, on refusal)."""

    def __init__(self, make: Any) -> None:
        self.make = make

    def __format__(self, spec: str) -> str:
        return format(self.make(), spec)


def _link_problem(gid: Any, name: str) -> str:
    link = h5py.Group(gid).get(name, getlink=True)
    if isinstance(link, h5py.SoftLink):
        return f"a soft link (to {link.path}), not allowed"
    if isinstance(link, h5py.ExternalLink):
        return f"an external link (to {link.path} in {link.filename}), not allowed"
    return "a link of another kind than a hard link, not allowed"


def _index(flat: int, shape: tuple[int, ...]) -> tuple[int, ...]:
    return tuple(int(i) for i in np.unravel_index(flat, shape))


def _clip(text: str, keep: int = 40) -> str:
    return text if len(text) <= keep else text[:keep] + "..."


# ======================================================================================
# Small helpers
# ======================================================================================


def _join(parent: str, key: str) -> str:
    return f"{parent.rstrip('/')}/{key}"


def _one_line(text: str) -> str:
    """*text* as one line: runs of white space become one space, and other characters
    that do not print (a damaged name can hold any) are escaped."""
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in " ".join(text.split()))


def _detail(exc: BaseException) -> str:
    text = _one_line(str(exc)) or type(exc).__name__
    if isinstance(exc, KeyError):
        text = text.strip("'\"")
    return text


def _os_detail(exc: OSError) -> str:
    return _one_line(exc.strerror or str(exc))
