"""The sets of a result as plain polygons, for other tools: JSON, CSV and GeoJSON.

``navreach export`` writes every convex piece of D, G, O and of each ``R_k`` and ``P_k``
(robust results: ``C_k``, ``E_k = C_k (-) W`` and ``P_k``), each named by its set, its k
and its index among the set's pieces, so that MATLAB, a GIS tool or a web page can draw
them without reading HDF5.  ``docs/export-formats.md`` specifies the three formats:

- ``json``: provenance and one object per piece with its vertices and its halfspaces
  ``A x <= b``; any number of state components;
- ``csv``: one row per vertex, ``set,k,piece,vertex,x,xdot`` (the state's own names);
- ``geojson``: a FeatureCollection of Polygons whose coordinates are the state ``(x,
  xdot)``, not longitude and latitude.

An obstacle course (:class:`~navreach.result.CourseResult`) writes D, then for each stage
s its sets G, O, B, A and L (``G_{s+1}``, ``O_{s+1}``, ``B_s``, ``A_s``, ``L_s``), every
``R^(s)_k`` and ``P^(s)_k``, and its deadlock set DL, each piece with its stage as well
(a ``stage`` key, column or property that one-obstacle exports do not have).

Apex-height modes (:class:`~navreach.result.HeightResult`) write D, then for each apex
height y_h, lowest first, its sets G and O (``G_h``, ``O_h``), every ``R^h_k`` and
``P^h_k``, each piece with its apex height in m (a ``height`` key, column or property
that other exports do not have).

A course with apex heights (:class:`~navreach.result.CourseHeightResult`) writes D, then
for each stage s and, within it, each apex height y_h, lowest first, the stage's sets at
that height as a course writes them (G, O, B, A, L, every ``R^(s,h)_k`` and
``P^(s,h)_k``, and DL), each piece with both its stage and its apex height (``stage``
and ``height`` keys, columns or properties).

CSV and GeoJSON describe polygons, so they need a planar state (two components).  The
vertices of a planar piece are counter-clockwise.  Numbers are the doubles of the result
(an exact result's rationals rounded to the nearest double), written in the shortest
text that reads back to the same double.  This module imports neither matplotlib nor
h5py.
"""

from __future__ import annotations

import csv
import io
import json
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from .choices import ExportFormat, choice_values
from .courseheightcontrol import course_view
from .errors import NavreachError, OptionError
from .files import atomic_output
from .result import CourseHeightResult, CourseResult, HeightResult, ReachResult, StageResult

__all__ = [
    "EXPORT_FORMAT",
    "FORMATS",
    "SUFFIXES",
    "CSV_COLUMNS",
    "COURSE_CSV_COLUMNS",
    "HEIGHT_CSV_COLUMNS",
    "COURSE_HEIGHT_CSV_COLUMNS",
    "ExportedPiece",
    "exported_pieces",
    "format_sets",
    "export_sets",
]

#: The version of the layout of every export format (a reader checks it).
EXPORT_FORMAT = 1

#: The export formats.
FORMATS = choice_values(ExportFormat)

#: The file suffix of each format (``navreach export`` infers the format from it).
SUFFIXES = {".json": ExportFormat.JSON.value, ".csv": ExportFormat.CSV.value, ".geojson": ExportFormat.GEOJSON.value}

#: The leading columns of the CSV format; the state's names follow.
CSV_COLUMNS = ("set", "k", "piece", "vertex")

#: The leading columns of the CSV format of an obstacle course.
COURSE_CSV_COLUMNS = ("set", "stage", "k", "piece", "vertex")

#: The leading columns of the CSV format of apex-height modes.
HEIGHT_CSV_COLUMNS = ("set", "height", "k", "piece", "vertex")

#: The leading columns of the CSV format of a course with apex heights.
COURSE_HEIGHT_CSV_COLUMNS = ("set", "stage", "height", "k", "piece", "vertex")

#: Any result export writes.
_Result = ReachResult | CourseResult | HeightResult | CourseHeightResult

#: Said in every GeoJSON file, since GIS tools take the first two coordinates for
#: longitude and latitude.
GEOJSON_NOTE = "coordinates are the state (not longitude, latitude)"

#: What the formats that draw polygons need: a state of two components.
_PLANAR = 2


@dataclass(frozen=True)
class ExportedPiece:
    """One convex piece of one set, as the formats write it.

    Attributes
    ----------
    set
        ``D``, ``G``, ``O``, ``R`` or ``P`` (robust results: ``C``, ``E`` and ``P``).
    k
        The k of ``R_k``, ``P_k``, ``C_k`` or ``E_k``; None for D, G and O.
    piece
        Its index among the pieces of that set (from 0).
    vertices
        Float array ``(m, n)``; counter-clockwise for a planar state.
    A, b
        Its facets ``A x <= b`` as floats (redundant rows removed).
    stage
        For an obstacle course, the stage s of a stage's set (None for D and for one
        obstacle); the set is then also ``B``, ``A``, ``L`` or ``DL`` (see the module
        docstring).
    height
        For apex-height modes, the apex height y_h (m) of a mode's set (None for D and
        without modes); a course with apex heights has both.
    """

    set: str
    k: int | None
    piece: int
    vertices: np.ndarray
    A: np.ndarray
    b: np.ndarray
    stage: int | None = None
    height: float | None = None


def exported_pieces(result: _Result) -> list[ExportedPiece]:
    """Every piece of the sets of *result*, in the order the formats write them.

    D, G and O first, then the family ``R_0 .. R_K`` (robust: ``C_0 .. C_K``, then
    ``E_0 .. E_K``), then ``P_0 .. P_K``; within a set, its pieces in stored order.  An
    empty set has no pieces and so no entries.  An obstacle course: D, then stage by
    stage G, O, B, A, L, ``R^(s)_0 .. R^(s)_K`` (robust: ``C^(s)_k``, then ``E^(s)_k``),
    ``P^(s)_0 .. P^(s)_K`` and DL.  Apex-height modes: D, then height by height G, O,
    ``R^h_0 .. R^h_K`` and ``P^h_0 .. P^h_K``.  A course with apex heights: D, then stage by
    stage and, within a stage, height by height, the stage's sets as a course's.
    """
    if isinstance(result, CourseHeightResult):
        out = [_piece("D", None, 0, result.problem.domain)]
        views = [course_view(result, h) for h in range(len(result.heights))]
        for s in range(len(result.sets.stages)):
            for y, view in zip(result.heights, views):
                out += _stage_pieces(view.stages[s], float(y))
        return out
    if isinstance(result, HeightResult):
        out = [_piece("D", None, 0, result.problem.domain)]
        for mode in result.modes:
            y = float(mode.height)
            mode_sets: list[tuple[str, int | None, Any]] = [("G", None, mode.goal.pieces), ("O", None, mode.obstacle.pieces)]
            mode_sets += [("R", k, Rk.pieces) for k, Rk in enumerate(mode.R)]
            mode_sets += [("P", k, Pk.pieces) for k, Pk in enumerate(mode.P)]
            out += [_piece(name, k, i, p, height=y) for name, k, pieces in mode_sets for i, p in enumerate(pieces)]
        return out
    if isinstance(result, CourseResult):
        out = [_piece("D", None, 0, result.problem.domain)]
        for stage in result.stages:
            out += _stage_pieces(stage)
        return out
    pb = result.problem
    families: list[tuple[str, int | None, Any]] = [("D", None, [pb.domain]), ("G", None, pb.goal.pieces), ("O", None, pb.obstacle.pieces)]
    if result.robust:
        families += [("C", k, Ck.pieces) for k, Ck in enumerate(result.R)]
        families += [("E", k, Ek.pieces) for k, Ek in enumerate(result.targets)]
    else:
        families += [("R", k, Rk.pieces) for k, Rk in enumerate(result.R)]
    families += [("P", k, Pk.pieces) for k, Pk in enumerate(result.P)]
    return [_piece(name, k, i, p) for name, k, pieces in families for i, p in enumerate(pieces)]


def _stage_pieces(stage: StageResult, height: float | None = None) -> list[ExportedPiece]:
    """The pieces of one stage of a course (at apex height *height*, for a course with apex
    heights): G, O, B, A, L, the R or C and E family, P and DL."""
    stage_sets: list[tuple[str, int | None, Any]] = [
        ("G", None, stage.goal.pieces),
        ("O", None, stage.obstacle.pieces),
        ("B", None, stage.back.pieces),
        ("A", None, stage.avoid.pieces),
        ("L", None, stage.leap.pieces),
    ]
    if stage.sets.E is not None:  # a robust course: C^(s)_k and E^(s)_k, as for one obstacle
        stage_sets += [("C", k, Ck.pieces) for k, Ck in enumerate(stage.R)]
        stage_sets += [("E", k, Ek.pieces) for k, Ek in enumerate(stage.sets.E)]
    else:
        stage_sets += [("R", k, Rk.pieces) for k, Rk in enumerate(stage.R)]
    stage_sets += [("P", k, Pk.pieces) for k, Pk in enumerate(stage.P)]
    stage_sets.append(("DL", None, stage.deadlock.pieces))
    return [_piece(name, k, i, p, stage.index, height) for name, k, pieces in stage_sets for i, p in enumerate(pieces)]


def _piece(name: str, k: int | None, index: int, p: Any, stage: int | None = None, height: float | None = None) -> ExportedPiece:
    facets = p.reduced()
    V = np.asarray(facets.vertices).astype(np.float64).reshape(-1, p.dim)
    if p.dim == _PLANAR and _signed_area(V) < 0:
        V = V[::-1]
    A = np.asarray(facets.A).astype(np.float64).reshape(-1, p.dim)
    b = np.asarray(facets.b).astype(np.float64).reshape(-1)
    return ExportedPiece(name, k, index, V, A, b, stage, height)


def _signed_area(V: np.ndarray) -> float:
    x, y = V[:, 0], V[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0


def format_sets(result: _Result, fmt: str) -> str:
    """The text of the sets of *result* in the format *fmt* (``json``, ``csv`` or
    ``geojson``), as :func:`export_sets` writes it.

    >>> import json, navreach
    >>> text = ("{kind: affine, name: line, system: {A: [[1, 0], [0, 1]], B: [[1], [0]]},"
    ...         " controls: {lower: [-1], upper: [1]}, domain: {lower: [-2, -1], upper: [2, 1]},"
    ...         " goal: [{lower: [-0.5, -0.5], upper: [0.5, 0.5]}], max_steps: 1}")
    >>> result = navreach.compute_reach(navreach.parse_scenario(text))
    >>> data = json.loads(format_sets(result, "json"))
    >>> [(s["set"], s["k"]) for s in data["sets"]]
    [('D', None), ('G', None), ('R', 0), ('R', 1), ('R', 1), ('P', 0), ('P', 1), ('P', 1)]
    >>> data["sets"][1]["vertices"]
    [[0.5, -0.5], [0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5]]
    >>> format_sets(result, "csv").splitlines()[:2]
    ['set,k,piece,vertex,q1,q2', 'D,,0,0,-2.0,-1.0']

    Raises
    ------
    OptionError
        For an unknown format.
    NavreachError
        For CSV or GeoJSON of a state that is not planar.
    """
    return _render(result, fmt)[0]


def _render(result: _Result, fmt: str) -> tuple[str, int]:
    """The text of :func:`format_sets` and the number of pieces in it."""
    if fmt not in FORMATS:
        raise OptionError(f"unknown export format {fmt!r}; expected one of: {', '.join(FORMATS)}")
    n = result.problem.domain.dim
    if fmt != ExportFormat.JSON and n != _PLANAR:
        raise NavreachError(
            f"the {fmt} export draws polygons and needs a planar state (2 components); scenario {result.scenario.name!r} has {n}; json works in any dimension"
        )
    pieces = exported_pieces(result)
    if fmt == ExportFormat.JSON:
        text = _json_text(result, pieces)
    elif fmt == ExportFormat.CSV:
        text = _csv_text(result, pieces)
    else:
        text = _geojson_text(result, pieces)
    return text, len(pieces)


def export_sets(result: _Result, path: str | os.PathLike[str], fmt: str) -> int:
    """Write the sets of *result* to *path* in the format *fmt*; return the number of
    pieces written.

    The file is written atomically (a temporary file in the same folder, renamed when
    complete): on failure no file appears and a file already at *path* is left as it
    was.  ``-`` writes to standard output.

    Parameters
    ----------
    result
        A nominal or robust result (see :func:`exported_pieces` for the sets written).
    path
        The output file, or ``-`` for standard output.
    fmt
        ``json``, ``csv`` or ``geojson`` (``docs/export-formats.md``).

    Raises
    ------
    OptionError
        For an unknown format.
    NavreachError
        For CSV or GeoJSON of a state that is not planar, a file where a folder of *path* should be, or
        a file that cannot be written; all of them before anything is written.
    """
    text, count = _render(result, fmt)
    if os.fspath(path) == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
        return count
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8", newline="")
    return count


# --------------------------------------------------------------------------------------
# The three formats (docs/export-formats.md)


def _floats(X: np.ndarray) -> list[Any]:
    """Nested Python floats (numpy's own scalars would print as ``np.float64(...)``),
    without minus zeros."""
    return (X + 0.0).tolist()


def _provenance(result: _Result) -> dict[str, Any]:
    sc = result.scenario
    meta: dict[str, Any] = {
        "format": EXPORT_FORMAT,
        "navreach_version": result.navreach_version,
        "scenario": sc.name,
        "scenario_sha256": sc.sha256,
        "arithmetic": result.arithmetic,
        "robust": result.robust,
        "K": result.sets.K,
        "state_names": list(sc.state_names),
        "units": list(sc.units),
    }
    if isinstance(result, (CourseResult, CourseHeightResult)):
        # An obstacle course: its stages, each named by the obstacle it crosses.
        course = result if isinstance(result, CourseResult) else course_view(result, 0)
        meta["stages"] = [{"stage": stage.index, "obstacle": stage.name, "direction": stage.problem.direction} for stage in course.stages]
    if isinstance(result, (HeightResult, CourseHeightResult)):
        # Apex-height modes: each height and the heights its next apex may be at.
        heights = [float(y) for y in result.heights]
        meta["heights"] = [{"height": heights[h], "next_heights": [heights[j] for j in result.sets.transitions[h]]} for h in range(len(heights))]
    return meta


def _json_text(result: _Result, pieces: list[ExportedPiece]) -> str:
    sets = [
        {"set": p.set, **_stage_key(result, p), "k": p.k, "piece": p.piece, "vertices": _floats(p.vertices), "A": _floats(p.A), "b": _floats(p.b)}
        for p in pieces
    ]
    return json.dumps({**_provenance(result), "sets": sets}, allow_nan=False) + "\n"


def _stage_key(result: _Result, p: ExportedPiece) -> dict[str, Any]:
    """``{"stage": s}`` for a piece of an obstacle course, ``{"height": y_h}`` for one of
    apex-height modes, both for a course with apex heights (null for D), nothing
    otherwise."""
    if isinstance(result, CourseHeightResult):
        return {"stage": p.stage, "height": p.height}
    if isinstance(result, HeightResult):
        return {"height": p.height}
    return {"stage": p.stage} if isinstance(result, CourseResult) else {}


def _csv_text(result: _Result, pieces: list[ExportedPiece]) -> str:
    names = list(result.scenario.state_names)
    both = isinstance(result, CourseHeightResult)
    course = both or isinstance(result, CourseResult)
    heights = both or isinstance(result, HeightResult)
    columns = COURSE_HEIGHT_CSV_COLUMNS if both else COURSE_CSV_COLUMNS if course else HEIGHT_CSV_COLUMNS if heights else CSV_COLUMNS
    clash = sorted(set(names) & set(columns))
    if clash:
        raise NavreachError(f"cannot write csv: the state component {clash[0]!r} has the name of a column of the format ({', '.join(columns)})")
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*columns, *names])
    for row in _csv_rows(pieces, course, heights):
        writer.writerow(row)
    return buffer.getvalue()


def _csv_rows(pieces: list[ExportedPiece], course: bool = False, heights: bool = False) -> Iterator[list[Any]]:
    for p in pieces:
        k = "" if p.k is None else p.k
        stage = ["" if p.stage is None else p.stage] if course else []
        height = ["" if p.height is None else p.height] if heights else []
        for i, vertex in enumerate(_floats(p.vertices)):
            yield [p.set, *stage, *height, k, p.piece, i, *vertex]


def _geojson_text(result: _Result, pieces: list[ExportedPiece]) -> str:
    features = []
    for p in pieces:
        ring = _floats(p.vertices)
        ring.append(ring[0])  # a GeoJSON ring is closed: its last position is its first
        features.append(
            {
                "type": "Feature",
                "properties": {"set": p.set, **_stage_key(result, p), "k": p.k, "piece": p.piece},
                "geometry": {"type": "Polygon", "coordinates": [ring]},
            }
        )
    # "navreach" is a foreign member (RFC 7946, section 6.1): readers that do not know it
    # ignore it.
    meta = {**_provenance(result), "note": GEOJSON_NOTE}
    return json.dumps({"type": "FeatureCollection", "navreach": meta, "features": features}, allow_nan=False) + "\n"
