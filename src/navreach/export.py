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
from .errors import NavreachError, OptionError
from .files import atomic_output
from .result import ReachResult

__all__ = ["EXPORT_FORMAT", "FORMATS", "SUFFIXES", "ExportedPiece", "exported_pieces", "format_sets", "export_sets"]

#: The version of the layout of every export format (a reader checks it).
EXPORT_FORMAT = 1

#: The export formats.
FORMATS = choice_values(ExportFormat)

#: The file suffix of each format (``navreach export`` infers the format from it).
SUFFIXES = {".json": ExportFormat.JSON.value, ".csv": ExportFormat.CSV.value, ".geojson": ExportFormat.GEOJSON.value}

#: The leading columns of the CSV format; the state's names follow.
CSV_COLUMNS = ("set", "k", "piece", "vertex")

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
    """

    set: str
    k: int | None
    piece: int
    vertices: np.ndarray
    A: np.ndarray
    b: np.ndarray


def exported_pieces(result: ReachResult) -> list[ExportedPiece]:
    """Every piece of the sets of *result*, in the order the formats write them.

    D, G and O first, then the family ``R_0 .. R_K`` (robust: ``C_0 .. C_K``, then
    ``E_0 .. E_K``), then ``P_0 .. P_K``; within a set, its pieces in stored order.  An
    empty set has no pieces and so no entries.
    """
    pb = result.problem
    families: list[tuple[str, int | None, Any]] = [("D", None, [pb.domain]), ("G", None, pb.goal.pieces), ("O", None, pb.obstacle.pieces)]
    if result.robust:
        families += [("C", k, Ck.pieces) for k, Ck in enumerate(result.R)]
        families += [("E", k, Ek.pieces) for k, Ek in enumerate(result.targets)]
    else:
        families += [("R", k, Rk.pieces) for k, Rk in enumerate(result.R)]
    families += [("P", k, Pk.pieces) for k, Pk in enumerate(result.P)]
    return [_piece(name, k, i, p) for name, k, pieces in families for i, p in enumerate(pieces)]


def _piece(name: str, k: int | None, index: int, p: Any) -> ExportedPiece:
    facets = p.reduced()
    V = np.asarray(facets.vertices).astype(np.float64).reshape(-1, p.dim)
    if p.dim == _PLANAR and _signed_area(V) < 0:
        V = V[::-1]
    A = np.asarray(facets.A).astype(np.float64).reshape(-1, p.dim)
    b = np.asarray(facets.b).astype(np.float64).reshape(-1)
    return ExportedPiece(name, k, index, V, A, b)


def _signed_area(V: np.ndarray) -> float:
    x, y = V[:, 0], V[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0


def format_sets(result: ReachResult, fmt: str) -> str:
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


def _render(result: ReachResult, fmt: str) -> tuple[str, int]:
    """The text of :func:`format_sets` and the number of pieces in it."""
    if fmt not in FORMATS:
        raise OptionError(f"unknown export format {fmt!r}; expected one of: {', '.join(FORMATS)}")
    n = result.problem.system.n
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


def export_sets(result: ReachResult, path: str | os.PathLike[str], fmt: str) -> int:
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
        For CSV or GeoJSON of a state that is not planar, a folder that does not exist or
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


def _provenance(result: ReachResult) -> dict[str, Any]:
    sc = result.scenario
    return {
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


def _json_text(result: ReachResult, pieces: list[ExportedPiece]) -> str:
    sets = [
        {"set": p.set, "k": p.k, "piece": p.piece, "vertices": _floats(p.vertices), "A": _floats(p.A), "b": _floats(p.b)}
        for p in pieces
    ]
    return json.dumps({**_provenance(result), "sets": sets}, allow_nan=False) + "\n"


def _csv_text(result: ReachResult, pieces: list[ExportedPiece]) -> str:
    names = list(result.scenario.state_names)
    clash = sorted(set(names) & set(CSV_COLUMNS))
    if clash:
        raise NavreachError(f"cannot write csv: the state component {clash[0]!r} has the name of a column of the format ({', '.join(CSV_COLUMNS)})")
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*CSV_COLUMNS, *names])
    for row in _csv_rows(pieces):
        writer.writerow(row)
    return buffer.getvalue()


def _csv_rows(pieces: list[ExportedPiece]) -> Iterator[list[Any]]:
    for p in pieces:
        k = "" if p.k is None else p.k
        for i, vertex in enumerate(_floats(p.vertices)):
            yield [p.set, k, p.piece, i, *vertex]


def _geojson_text(result: ReachResult, pieces: list[ExportedPiece]) -> str:
    features = []
    for p in pieces:
        ring = _floats(p.vertices)
        ring.append(ring[0])  # a GeoJSON ring is closed: its last position is its first
        features.append(
            {
                "type": "Feature",
                "properties": {"set": p.set, "k": p.k, "piece": p.piece},
                "geometry": {"type": "Polygon", "coordinates": [ring]},
            }
        )
    # "navreach" is a foreign member (RFC 7946, section 6.1): readers that do not know it
    # ignore it.
    meta = {**_provenance(result), "note": GEOJSON_NOTE}
    return json.dumps({"type": "FeatureCollection", "navreach": meta, "features": features}, allow_nan=False) + "\n"
