"""The C text of an export: its tables as C literals, filled into the templates.

:func:`render` builds the tables (:func:`navreach.firmware.tables.build_tables`) and the
report (:func:`navreach.firmware.cost.build_report`), writes every table as a
``static const`` array and fills ``header.h.in`` and ``source.c.in`` (see
:mod:`navreach.firmware.template`).  Numbers reach the C only through :func:`_lit` and the
index formatter; scenario text (names, units) only inside comments, through
:func:`~navreach.firmware.ctext.comment_text`; the prefix only after
:func:`~navreach.firmware.ctext.check_prefix`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .._version import __version__
from ..errors import FirmwareError
from ..geometry import AffineSystem
from ..result import ReachResult
from .cost import MAX_ITER, build_report
from .ctext import check_prefix, comment_text
from .tables import CSUB_LAST, CSUB_NONE, CSUB_TERMS, UNIT, build_tables
from .template import C_NAMES, CONCAVE_SOURCE, HEADER, SOURCE, UNION_SOURCE

__all__ = ["c_literal", "render"]

#: The ends of a relation interval, computed by a division, are moved inward by
#: INTERVAL_SHRINK u_r of their magnitude (plus the smallest normal number): then every
#: control between them satisfies every row exactly (see docs/firmware.md).
INTERVAL_SHRINK = 8.0
#: In the union search, an end of a piece's relation interval within this fraction of U's
#: width of another piece's interval is a junction (two pieces sharing an edge, with the
#: rounding gap of the lowered rows between them): a candidate of lower priority.
JUNCTION_FRACTION = 1e-3
#: Newton iterations of the square root of the union search (from a bit-level first guess
#: within 4.5 %: the error squares each time, so 3 reach float and 4 double precision).
SQRT_ITER = {"float": 3, "double": 4}
#: A crossing of a segment's line and a corner is a quadratic in u whose leading coefficient
#: is |WZ|^2 - (n . WZ)^2; below QUAD_FACTOR u_r |WZ|^2 it is rounding noise (the path runs
#: along the normal) and the equation is solved as a linear one.
QUAD_FACTOR = 64.0
#: The C types of each precision: the real, and the unsigned integer of its bit pattern
#: (for the square root's first guess, ``SQRT_MAGIC``).
CTYPE = {"float": "float", "double": "double"}
UINT = {"float": "uint32_t", "double": "uint64_t"}
SQRT_MAGIC = {"float": "0x1fbd1df5u", "double": "0x1ff7a3bea91d9b1bu"}


def _lit(x: float, precision: str) -> str:
    """*x* as a C literal of the precision, with enough digits to read back the same number."""
    value = float(x)
    if precision == "float":
        with np.errstate(over="ignore"):  # a value beyond float32 becomes inf, refused below
            value = float(np.float32(value))
    if not math.isfinite(value):
        raise FirmwareError(f"a table value ({float(x):g}) is beyond the range of {precision}: the scenario's numbers are too large or its metric too small for this precision")
    return f"{value:.8e}f" if precision == "float" else f"{value:.16e}"


def c_literal(x: float, precision: str) -> str:
    """*x* as a C literal of *precision*, as every table of the export writes its numbers.

    >>> c_literal(0.65, "float")
    '6.49999976e-01f'
    """
    return _lit(x, precision)


def _robust(result: ReachResult) -> bool:
    """Whether the exported sets are robust.  A mode view (:mod:`navreach.firmware.modes`)
    keeps its targets in ``E`` whether or not it is robust; its problem's W says which."""
    return result.robust and result.problem.disturbance is not None


def _sets_line(result: ReachResult, mode: str | None = None) -> str:
    """What the sets are, for the header: nominal R_k, or robust C_k with W's box; for an
    embedded mode controller, what the *mode* is first."""
    W = result.problem.disturbance
    if not _robust(result) or W is None:
        line = "nominal (the R_k of the paper; no disturbance)"
    else:
        V = W.vertices.astype(np.float64)
        box = ", ".join(f"{n} in [{a:g}, {b:g}]" for n, a, b in zip(result.scenario.state_names, V.min(axis=0), V.max(axis=0)))
        line = f"robust (C_k: done within k strides for every w in W; W has {len(V)} vertices, box {box})"
    return line if mode is None else f"{mode}; {line}"


def _array(name: str, ctype: str, rows: list, fmt, width: int = 1) -> str:
    """A static const 2-D table; an empty one is a single row of zeros (C has no empty arrays)."""
    width = len(rows[0]) if rows else width
    body = ",\n".join("    {" + ", ".join(fmt(v) for v in row) + "}" for row in rows) or "    {" + ", ".join(["0"] * width) + "}"
    return f"static const {ctype} {name}[{max(len(rows), 1)}][{width}] = {{\n{body}\n}};\n"


def _vector(name: str, ctype: str, values: list, fmt) -> str:
    """A static const 1-D table, 12 items a line; an empty one is a single zero."""
    items = [fmt(v) for v in values] or ["0"]
    lines = [", ".join(items[i:i + 12]) for i in range(0, len(items), 12)]
    return f"static const {ctype} {name}[{len(items)}] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


def render(
    result: ReachResult, prefix: str = "navreach", precision: str = "float", embedded: bool = False, maps: Sequence[AffineSystem] | None = None, mode: str | None = None
) -> tuple[str, str, dict]:
    """The header text, the source text and the report of an export of *result*.

    Parameters
    ----------
    result
        A reach result with planar states and one control.
    prefix
        The prefix of every C symbol (``<prefix>_control``) and macro (``<PREFIX>_K``).
    precision
        The arithmetic of the C, ``"float"`` or ``"double"``.
    embedded
        For one stage of a course export (:mod:`navreach.firmware.course`): the header
        text goes into the source instead of its ``#include``, and ``<prefix>_control``
        is ``static``, so that several such sources make one translation unit.
    maps
        Per set, the map to its target, for a mode view whose sets aim along different
        maps (:mod:`navreach.firmware.modes`); see
        :func:`~navreach.firmware.tables.build_tables`.
    mode
        For an embedded mode controller: what the mode is (its stage, its apex height),
        said first on the header's line of what the sets are.

    Returns
    -------
    tuple of (str, str, dict)
        The text of ``<prefix>.h``, of ``<prefix>.c`` and the report.

    Raises
    ------
    FirmwareError
        For a result that is not planar with one control, a bad prefix or precision, or
        tables too large for their 16-bit indices.
    """
    check_prefix(prefix, C_NAMES)
    t = build_tables(result, precision, maps=maps)
    report = build_report(result, t, prefix)
    P, p = prefix.upper(), prefix
    real = CTYPE[precision]

    def lit(x: float) -> str:
        return _lit(x, precision)

    def idx(x: int) -> str:
        return f"{int(x)}u"

    sizes = [len(t.entries), len(t.rowidx), len(t.crowidx), len(t.termidx), len(t.crows), len(t.rows), len(t.csub), len(t.zcells)]
    if max(sizes) >= CSUB_NONE or t.n_seg + len(t.verts) >= CSUB_NONE or len(t.cpieces) >= CSUB_TERMS:
        raise FirmwareError("the tables exceed 65535 entries: use a smaller K")
    if t.K + 2 >= CSUB_NONE:
        raise FirmwareError(f"{t.K} sets to test are more than the {CSUB_NONE - 3} a controller's 16-bit set numbers hold: use a smaller K")
    if t.wide_entries:
        # Set and count of rows each in a 16-bit word (more than 253 sets, or a cell with
        # more than 255 rows to test).
        entries = [[s, n, first, csub] for s, first, n, csub, *_ in t.entries]
        fields = {"eset": "(unsigned)t[0]", "erows": "t[1]", "efirst": "t[2]", "ecsub": "t[3]",
                  "elayout": "set (0 = D, 1 = G, 2 = O, 2 + k = R_k), number of rows"}
    else:
        entries = [[(s << 8) | n, first, csub] for s, first, n, csub, *_ in t.entries]
        fields = {"eset": "(unsigned)t[0] >> 8", "erows": "t[0] & 0xFFu", "efirst": "t[1]", "ecsub": "t[2]",
                  "elayout": "set (0 = D, 1 = G, 2 = O, 2 + k = R_k) << 8 | number of rows"}
    tables = [
        _array(f"{p}_rows", real, t.rows, lit),
        _array(f"{p}_crows", real, t.crows, lit),
        _array(f"{p}_nodes", "unsigned short", t.nodes, idx),
        _array(f"{p}_entries", "unsigned short", entries, idx),
        _vector(f"{p}_rowidx", "unsigned short", t.rowidx, idx),
        _array(f"{p}_csub", "unsigned short", t.csub, idx),
        _vector(f"{p}_crowidx", "unsigned short", t.crowidx, idx),
    ]
    union = bool(t.segs)
    if union:
        tables += [
            _array(f"{p}_segs", real, t.segs, lit),
            _array(f"{p}_verts", real, t.verts, lit, 2),
            _vector(f"{p}_termidx", "unsigned short", t.termidx, idx),
            _array(f"{p}_zgrid", real, t.zgrid, lit),
            _array(f"{p}_zdim", "unsigned short", t.zdim, idx),
            _array(f"{p}_zcells", "unsigned short", t.zcells, idx),
        ]
    pieces_per_k = ", ".join(str(count) for _, count in t.sets[3:])
    # Scenario text (names, units) goes into comments only, and only through comment_text.
    units = ", ".join(f"{n} [{u}]" for n, u in zip(result.scenario.state_names, result.scenario.units))
    dom = ", ".join(f"{float(a):g} <= {n} <= {float(b):g}" for n, a, b in zip(result.scenario.state_names, *result.problem.domain.box))
    subs = {
        "P": P, "p": p, "real": real, "version": comment_text(__version__), "scenario": comment_text(result.scenario.name),
        "sha": comment_text(result.scenario.sha256), "K": t.K, "precision": precision, "units": comment_text(units),
        "sets": comment_text(_sets_line(result, mode)), "robust": 1 if _robust(result) else 0,
        "pieces_per_k": pieces_per_k, "ulo": lit(t.ulo), "uhi": lit(t.uhi),
        "lo0": lit(t.lo[0]), "lo1": lit(t.lo[1]), "hi0": lit(t.hi[0]), "hi1": lit(t.hi[1]),
        "inv0": lit(t.inv[0]), "inv1": lit(t.inv[1]),
        "grid": t.grid, "cm": lit(report["class_margin"]), "um": lit(report["control_margin"]),
        "tie": lit(t.tie_tol), "err": lit(t.eps_margin), "ctol": lit(t.choice_tol),
        "maxit": MAX_ITER, "maxpieces": t.max_pieces, "junction": lit(JUNCTION_FRACTION * (t.uhi - t.ulo)), "maxrows": max(t.max_kept, 2), "maxterms": t.max_terms, "maxcand": t.max_cand,
        "shrink": lit(INTERVAL_SHRINK * UNIT[precision]), "real_min": "FLT_MIN" if precision == "float" else "DBL_MIN",
        "bytes": report["table_bytes"], "real_max": "FLT_MAX" if precision == "float" else "DBL_MAX",
        "rows": report["worst_rows"], "macs": report["worst_multiply_adds"], "us": f"{report['worst_microseconds']:.1f}",
        "stack": report["stack_bytes"], "nseg": t.n_seg, "uint": UINT[precision], "magic": SQRT_MAGIC[precision],
        "sqrt_iter": SQRT_ITER[precision], "union_targets": ", ".join(str(k - 1) for k in t.union_k) or "none",
        "az00": lit(t.Az[0][0]), "az01": lit(t.Az[0][1]), "az10": lit(t.Az[1][0]), "az11": lit(t.Az[1][1]),
        "cz0": lit(t.cz[0]), "cz1": lit(t.cz[1]), "wz0": lit(t.wz[0]), "wz1": lit(t.wz[1]),
        "ww": lit(t.wz[0] ** 2 + t.wz[1] ** 2), "quad": lit(QUAD_FACTOR * UNIT[precision]),
        "last": f"0x{CSUB_LAST:04X}u", "terms": f"0x{CSUB_TERMS:04X}u", "none": f"0x{CSUB_NONE:04X}u",
        "dom": comment_text(dom),
    } | fields
    subs["tables"] = "".join(tables)
    subs["linkage"] = "static " if embedded else ""
    # Each search only when some target takes it (no unused static function).
    concave = any(len(result.targets[k - 1].pieces) == 1 for k in range(1, t.K + 1))
    subs["concave"] = CONCAVE_SOURCE.substitute(subs) if concave else ""
    subs["union"] = UNION_SOURCE.substitute(subs) if union else ""
    call_concave = f"ok = {p}_concave({p}_csub[s][1], {p}_csub[s][2], q, u);"
    call_union = f"ok = {p}_union(s, q, u);"
    if concave and union:
        subs["dispatch"] = f"if ({p}_csub[s][0] & {subs['last']}) {{\n                    {call_concave}\n                }} else {{\n                    {call_union}\n                }}"
    elif concave or union:
        subs["dispatch"] = call_concave if concave else call_union
    else:
        # No R_k (a stage of a course that nothing finishes within K): no entry has a
        # control search, and the tables and helper it would use are named, not unused.
        subs["dispatch"] = f"(void){p}_csub;\n                (void){p}_crowidx;\n                (void){p}_crows;\n                (void){p}_abs;"
    header = HEADER.substitute(subs)
    subs["own_header"] = header if embedded else f'#include "{p}.h"'
    return header, SOURCE.substitute(subs), report

