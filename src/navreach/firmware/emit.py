"""Tables and C source for ``navreach export-firmware``.

The generated module answers, for one apex state q, what ``navreach query`` answers: the
region of q, ``steps = min J_q`` and a control u of the relation ``U_{q,k}`` (Section 3,
Equation 1), chosen to keep the next apex state far inside R_{k-1} (Section 5).

Soundness in the chosen precision comes from margins (unit roundoff ``u_r``: 2^-24 for
float, 2^-53 for double).  Every stored row ``a . q <= b`` (unit-norm a) is evaluated as
``b' - a1 q1 - a2 q2`` after a box test has bounded ``|q_i| <= Q_i``; the rounding error of
that evaluation, with the rounding of the stored coefficients, is below
``4.01 u_r (|a1| Q1 + |a2| Q2 + |b|)``.  The emitter stores ``b' = b - eps`` (rounded
down) for tests that must be sound and ``b' = b + eps`` (rounded up) for tests that must
not miss, with ``eps = SAFETY u_r (|a1| Q1 + |a2| Q2 + |b|)`` and ``SAFETY = 8``.  The
control rows ``(a A) q + (a B) u <= b - a c`` of R_{k-1} carry one more term
``|a B| Umax`` and are evaluated with five roundings, under the same factor.

Speed comes from an index: a tree of cells over D's box (GRID x GRID, a cell split in four
while its estimated worst case is above TARGET_CYCLES, at most MAX_DEPTH times).  For each
cell (widened by CELL_OVERLAP, so that rounding of the cell index is harmless) it lists, in
the order of ``classify_state`` (D, G, O, R_1 .. R_K), the pieces whose boundary crosses
the cell with the rows that cross it (a row that holds over the whole cell, with the
rounding bound to spare, holds in float too and is skipped), and stops at the first piece
that contains the whole cell.  For each R_k piece it also lists the pieces of R_{k-1} that
f(cell, U) can meet and their rows that can bind there (see :func:`_control_subsets`).
Identical lists are stored once.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import NavreachError
from ..files import atomic_output
from ..result import ReachResult
from .template import HEADER, SOURCE

__all__ = ["FirmwareError", "FirmwareExport", "build_tables", "export_firmware"]

#: Factor between the proven rounding bound (about 4 u_r per unit of row magnitude, 5 for
#: the control rows) and the margin stored in the tables.
SAFETY = 8.0
#: Cells per axis of the grid index over D's box, and how much each cell is widened.
GRID = 8
CELL_OVERLAP = 1e-3
#: A cell whose estimated worst case is above this many cycles is split (up to MAX_DEPTH
#: times); SPLIT marks a split cell in the node table.
TARGET_CYCLES = 3000
MAX_DEPTH = 5
SPLIT = 0xFFFF
#: Evaluation passes of the control search per piece (see the module docstring).
MAX_ITER = 8
#: Margins (scaled units) within this of the best are ties, broken towards u = 0.
TIE_TOL = {"float": 1e-6, "double": 1e-12}
UNIT = {"float": 2.0**-24, "double": 2.0**-53}
CTYPE = {"float": "float", "double": "double"}

# The cycle model of the report (Cortex-M4F at 72 MHz, tables in flash with 2 wait states):
#: cycles per stored row tested (index load, 3 loads at 3 cycles, 2 multiply-adds, compare).
CYCLES_PER_ROW = 18
#: cycles per row of the control set-up (index, 5 loads, 3 multiply-adds, 3 local stores).
CYCLES_PER_ALPHA_ROW = 30
#: cycles per row of one search pass (3 local loads, 2 FPU operations, 2 compares, loop).
CYCLES_PER_SEARCH_ROW = 14
#: fixed cost per call (checks, cell index), per grid entry and per piece searched.
CYCLES_PER_CALL = 120
CYCLES_PER_ENTRY = 20
#: cycles per level of the cell tree descended (2 float operations, 2 conversions, a load).
CYCLES_PER_LEVEL = 20
CYCLES_PER_PIECE = 80
CLOCK_HZ = 72e6


class FirmwareError(NavreachError):
    """A result that the C emitter cannot export."""


@dataclass
class FirmwareExport:
    """What :func:`export_firmware` wrote and the report it made."""

    files: list[Path]
    report: dict = field(default_factory=dict)

    def summary(self) -> str:
        r = self.report
        return (
            f"{r['scenario']}: {r['table_bytes']} bytes of tables, worst case {r['worst_rows']} rows and "
            f"{r['worst_multiply_adds']} multiply-adds, about {r['worst_microseconds']:.1f} us at 72 MHz"
        )


def _round(x: float, precision: str, direction: int) -> float:
    """*x* in the target precision, rounded towards ``direction`` (-1 down, +1 up)."""
    if precision == "double":
        return float(x)
    f = np.float32(x)
    if direction < 0 and float(f) > x:
        f = np.nextafter(f, np.float32(-np.inf))
    if direction > 0 and float(f) < x:
        f = np.nextafter(f, np.float32(np.inf))
    return float(f)


def _lit(x: float, precision: str) -> str:
    if precision == "float":
        return f"{float(np.float32(x)):.8e}f"
    return f"{float(x):.16e}"


def _extent(coef: np.ndarray, center: np.ndarray, half: np.ndarray, const: float) -> tuple[float, float]:
    """The range of ``const + coef . x`` over the box ``center +- half``."""
    mid = const + float(coef @ center)
    spread = float(np.abs(coef) @ half)
    return mid - spread, mid + spread


def build_tables(result: ReachResult, precision: str = "float", grid: int = GRID) -> dict:
    """The tables of the export as plain Python numbers (also used by the tests).

    Rows, pieces and sets as stored, and the grid index over D's box: for each cell the
    sequence of tests the firmware makes there (see the module docstring).
    """
    pb = result.problem
    if pb.system.n != 2 or pb.system.m != 1:
        raise FirmwareError(f"export-firmware supports planar states and one control; {result.scenario.name} has n={pb.system.n}, m={pb.system.m}")
    if precision not in UNIT:
        raise FirmwareError(f"precision must be float or double, got {precision}")
    unit = UNIT[precision]
    blo, bhi = (np.asarray(v, dtype=np.float64) for v in pb.domain.box)
    lo = [_round(blo[i], precision, -1) for i in range(2)]
    hi = [_round(bhi[i], precision, 1) for i in range(2)]
    Q = [max(abs(lo[i]), abs(hi[i])) for i in range(2)]
    Uv = pb.controls.vertices.astype(np.float64)[:, 0]
    ulo, uhi = _round(float(Uv.min()), precision, 1), _round(float(Uv.max()), precision, -1)
    umax = max(abs(ulo), abs(uhi))
    A = pb.system.A.astype(np.float64)
    B = pb.system.B.astype(np.float64)[:, 0]
    c = pb.system.c.astype(np.float64)
    metric = np.asarray(result.scenario.metric, dtype=np.float64)

    rows: list[list[float]] = []
    row_tol: list[float] = []  # a bound above the float evaluation error of each row
    pieces: list[list[int]] = []
    eps_class = 0.0

    def add_set(polys, direction: int) -> list[int]:
        nonlocal eps_class
        first = len(pieces)
        for p in polys:
            start = len(rows)
            for a, b in zip(p.A.astype(np.float64), p.b.astype(np.float64)):
                size = abs(a[0]) * Q[0] + abs(a[1]) * Q[1] + abs(b)
                eps = SAFETY * unit * size
                eps_class = max(eps_class, 2 * eps)
                rows.append([_round(a[0], precision, 0), _round(a[1], precision, 0), _round(b + direction * eps, precision, direction)])
                row_tol.append(5 * unit * (size + eps))
            pieces.append([start, len(rows) - start])
        return [first, len(pieces) - first]

    # Sets: 0 = D and 2 = O loosened (a state within the margin counts as in them), 1 = G
    # and 2 + k = R_k shrunk (a state within the margin counts as outside).
    sets = [add_set([pb.domain], +1), add_set(pb.goal.pieces, -1), add_set(pb.obstacle.pieces, +1)]
    K = len(result.R) - 1
    for k in range(1, K + 1):
        sets.append(add_set(result.R[k].pieces, -1))
    never = len(rows)
    rows.append([0.0, 0.0, -1.0])  # 0 <= -1: the test of a cell that lies outside D

    crows: list[list[float]] = []
    crow_err: list[float] = []
    cpieces: list[list[int]] = []
    csets: list[list[int]] = []
    eps_ctrl = 0.0
    for k in range(1, K + 1):
        first = len(cpieces)
        for p in result.targets[k - 1].pieces:
            start = len(crows)
            for a, b in zip(p.A.astype(np.float64), p.b.astype(np.float64)):
                h = a @ A
                g = float(a @ B)
                r = float(b - a @ c)
                eps = SAFETY * unit * (abs(h[0]) * Q[0] + abs(h[1]) * Q[1] + abs(g) * umax + abs(r))
                eps_ctrl = max(eps_ctrl, eps)
                w = 1.0 / float(np.linalg.norm(a * metric))
                crows.append([_round(h[0], precision, 0), _round(h[1], precision, 0), _round(g, precision, 0), _round(r - eps, precision, -1), _round(w, precision, 0)])
                crow_err.append(2 * w * eps)
            cpieces.append([start, len(crows) - start])
        csets.append([first, len(cpieces) - first])

    # The grid index: GRID x GRID cells over D's box, each split into four (up to
    # MAX_DEPTH times) while its worst-case cost is above TARGET_CYCLES.  Each cell is
    # widened by CELL_OVERLAP of its size, so that a state whose cell index rounds to a
    # neighbour still lies in the cell used.
    inv = [_round(grid / (hi[i] - lo[i]), precision, 0) for i in range(2)]
    uc, uh = (ulo + uhi) / 2, (uhi - ulo) / 2
    R_arr = np.array(rows, dtype=np.float64)
    C_arr = np.array(crows, dtype=np.float64)
    store = {"rowidx": [], "csub": [], "crowidx": [], "seen": {}}

    def intern(key: str, seq: list) -> int:
        tag = (key, tuple(map(tuple, seq)) if key == "csub" else tuple(seq))
        hit = store["seen"].get(tag)
        if hit is None:
            hit = len(store[key])
            store[key].extend(seq)
            store["seen"][tag] = hit
        return hit

    def cell_entries(center: np.ndarray, half: np.ndarray) -> tuple[list[list[int]], int]:
        entries: list[list[int]] = []
        rows_cost = CYCLES_PER_CALL
        ctrl_worst = 0
        for s, (pfirst, pcount) in enumerate(sets):
            for pi in range(pfirst, pfirst + pcount):
                r0, n = pieces[pi]
                crossing, empty = [], False
                for j in range(r0, r0 + n):
                    smin, smax = _extent(-R_arr[j, :2], center, half, R_arr[j, 2])
                    if smin > row_tol[j]:
                        continue
                    if smax < -row_tol[j]:
                        empty = True
                        break
                    crossing.append(j)
                if s == 0 and empty:
                    crossing, empty = [never], False
                if empty or (s == 0 and not crossing):
                    continue  # the cell misses the piece, or lies in D
                subs = _control_subsets(s - 2, center, half, uc, uh, csets, cpieces, C_arr, crow_err) if s >= 3 else []
                csub_seq = [[pc, intern("crowidx", kept), len(kept)] for pc, kept in subs]
                entries.append([s, intern("rowidx", crossing), len(crossing), intern("csub", csub_seq) if csub_seq else 0, len(csub_seq)])
                rows_cost += CYCLES_PER_ENTRY + CYCLES_PER_ROW * len(crossing)
                ctrl_worst = max(ctrl_worst, sum(_search_cycles(len(kept)) for _, kept in subs))
                if (not crossing and s != 0) or (s == 0 and crossing == [never]):
                    return entries, rows_cost + ctrl_worst  # later sets cannot be reached
        return entries, rows_cost + ctrl_worst

    nodes: list[list[int]] = [[0, 0] for _ in range(grid * grid)]
    entries: list[list[int]] = []
    leaves: dict[tuple, int] = {}

    def build(node: int, ix: float, iy: float, width: float, depth: int) -> None:
        # The cell [ix, ix + width] x [iy, iy + width] in grid units.
        t_half = width * (0.5 + CELL_OVERLAP)
        center = np.array([lo[0] + (ix + width / 2) / inv[0], lo[1] + (iy + width / 2) / inv[1]])
        half = np.array([t_half / inv[0], t_half / inv[1]])
        found, cost = cell_entries(center, half)
        if cost > TARGET_CYCLES and depth < MAX_DEPTH:
            first = len(nodes)
            nodes.extend([0, 0] for _ in range(4))
            nodes[node] = [first, SPLIT]
            for sub in range(4):
                build(first + sub, ix + (sub % 2) * width / 2, iy + (sub // 2) * width / 2, width / 2, depth + 1)
            return
        key = tuple(map(tuple, found))
        if key not in leaves:  # identical cells share their entries
            leaves[key] = len(entries)
            entries.extend(found)
        nodes[node] = [leaves[key], len(found)]

    for iy in range(grid):
        for ix in range(grid):
            build(iy * grid + ix, float(ix), float(iy), 1.0, 0)
    rowidx, csub, crowidx = store["rowidx"], store["csub"], store["crowidx"]
    max_kept = max((n for _, _, n in csub), default=1)
    return {
        "precision": precision, "lo": lo, "hi": hi, "Q": Q, "ulo": ulo, "uhi": uhi, "K": K, "grid": grid,
        "rows": rows, "pieces": pieces, "sets": sets, "crows": crows, "cpieces": cpieces, "csets": csets,
        "inv": inv, "nodes": nodes, "entries": entries, "rowidx": rowidx, "csub": csub, "crowidx": crowidx,
        "max_kept": max(max_kept, 1), "eps_class": eps_class, "eps_ctrl": eps_ctrl,
    }


def _search_cycles(n: int) -> int:
    """The cycle model of one control search over *n* rows (see the report)."""
    return CYCLES_PER_PIECE + n * (CYCLES_PER_ALPHA_ROW + MAX_ITER * CYCLES_PER_SEARCH_ROW + CYCLES_PER_ROW)


def _control_subsets(k, center, half, uc, uh, csets, cpieces, C_arr, crow_err) -> list[tuple[int, list[int]]]:
    """For each piece of R_{k-1} that f(cell, U) can meet, the rows that can bind.

    Over the box cell x U, a row whose weighted slack is always above the largest weighted
    slack of the row ``r*`` with the smallest maximum is never the smallest one, and it holds
    wherever ``r*`` holds (with the storage and rounding errors on both sides): it is
    dropped.  A piece with a row violated over the whole box is skipped.
    """
    first, count = csets[k - 1]
    box_c = np.array([center[0], center[1], uc])
    box_h = np.array([half[0], half[1], uh])
    out = []
    for pi in range(first, first + count):
        r0, n = cpieces[pi]
        lo_r, hi_r = [], []
        for j in range(r0, r0 + n):
            h1, h2, g, r, w = C_arr[j]
            a, b = _extent(-w * np.array([h1, h2, g]), box_c, box_h, w * r)
            lo_r.append(a - crow_err[j])
            hi_r.append(b + crow_err[j])
        top = min(hi_r)
        if top < 0:
            continue
        out.append((pi, [r0 + j for j in range(n) if lo_r[j] <= top]))
    return out


def _report(result: ReachResult, t: dict, prefix: str) -> dict:
    real = 4 if t["precision"] == "float" else 8
    shorts = 2 * len(t["nodes"]) + 5 * len(t["entries"]) + 3 * len(t["csub"]) + len(t["rowidx"]) + len(t["crowidx"])
    table_bytes = (len(t["rows"]) * 3 + len(t["crows"]) * 5) * real + 2 * shorts
    csub = t["csub"]
    worst = (0, 0, 0)
    for first, count in t["nodes"]:
        if count == SPLIT:
            continue
        rows, macs = 0, 0
        cycles = CYCLES_PER_CALL + MAX_DEPTH * CYCLES_PER_LEVEL
        ctrl = (0, 0, 0)
        for s, rfirst, rcount, cfirst, ccount in t["entries"][first:first + count]:
            rows += rcount
            macs += 2 * rcount
            cycles += CYCLES_PER_ENTRY + CYCLES_PER_ROW * rcount
            if s >= 3:
                kept = [n for _, _, n in csub[cfirst:cfirst + ccount]]
                # alpha (2 multiply-adds and 3 loads a row), the passes (2 each), the check (1)
                ctrl = max(ctrl, (sum(_search_cycles(n) for n in kept), sum(n * (MAX_ITER + 2) for n in kept), sum(n * (2 * MAX_ITER + 3) for n in kept)))
        # Classification stops at the first hit, and the control search runs once.
        worst = max(worst, (cycles + ctrl[0], rows + ctrl[1], macs + ctrl[2]))
    cycles, rows, macs = worst
    return {
        "scenario": result.scenario.name, "prefix": prefix, "precision": t["precision"], "K": t["K"],
        "grid": t["grid"], "table_bytes": table_bytes, "worst_rows": rows, "worst_multiply_adds": macs,
        "worst_cycles": cycles, "worst_microseconds": cycles / CLOCK_HZ * 1e6,
        "class_margin": t["eps_class"], "control_margin": t["eps_ctrl"],
        "cycle_model": {
            "clock_hz": CLOCK_HZ, "per_call": CYCLES_PER_CALL, "per_level": CYCLES_PER_LEVEL, "per_entry": CYCLES_PER_ENTRY,
            "per_row": CYCLES_PER_ROW, "per_piece": CYCLES_PER_PIECE, "per_alpha_row": CYCLES_PER_ALPHA_ROW,
            "per_search_row": CYCLES_PER_SEARCH_ROW, "search_passes": MAX_ITER,
            "note": "Cortex-M4F, tables in flash with 2 wait states (3 cycles a load), FPU operations 1-3 cycles; an estimate, not a measurement",
        },
    }


def _array(name: str, ctype: str, rows: list, fmt) -> str:
    body = ",\n".join("    {" + ", ".join(fmt(v) for v in row) + "}" for row in rows) or "    {0}"
    width = len(rows[0]) if rows else 1
    return f"static const {ctype} {name}[{max(len(rows), 1)}][{width}] = {{\n{body}\n}};\n"


def _vector(name: str, ctype: str, values: list, fmt) -> str:
    items = [fmt(v) for v in values] or ["0"]
    lines = [", ".join(items[i:i + 12]) for i in range(0, len(items), 12)]
    return f"static const {ctype} {name}[{len(items)}] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


def render(result: ReachResult, prefix: str = "navreach", precision: str = "float") -> tuple[str, str, dict]:
    """The header text, the source text and the report of an export."""
    from .. import __version__

    if not prefix.isidentifier() or not prefix.isascii() or prefix != prefix.lower():
        raise FirmwareError(f"prefix must be a lower-case C identifier, got {prefix!r}")
    t = build_tables(result, precision)
    report = _report(result, t, prefix)
    P, p = prefix.upper(), prefix
    real = CTYPE[precision]

    def lit(x: float) -> str:
        return _lit(x, precision)

    def idx(x: int) -> str:
        return f"{int(x)}u"

    if max(len(t["entries"]), len(t["rowidx"]), len(t["crowidx"]), len(t["crows"]), len(t["rows"])) > 65535:
        raise FirmwareError("the tables exceed 65535 entries: use a smaller K")
    tables = "".join([
        _array(f"{p}_rows", real, t["rows"], lit),
        _array(f"{p}_crows", real, t["crows"], lit),
        _array(f"{p}_nodes", "unsigned short", t["nodes"], idx),
        _array(f"{p}_entries", "unsigned short", t["entries"], idx),
        _vector(f"{p}_rowidx", "unsigned short", t["rowidx"], idx),
        _array(f"{p}_csub", "unsigned short", t["csub"], idx),
        _vector(f"{p}_crowidx", "unsigned short", t["crowidx"], idx),
    ])
    pieces_per_k = ", ".join(str(count) for _, count in t["sets"][3:])
    units = ", ".join(f"{n} [{u}]" for n, u in zip(result.scenario.state_names, result.scenario.units))
    subs = {
        "P": P, "p": p, "real": real, "version": __version__, "scenario": result.scenario.name,
        "sha": result.scenario.sha256, "K": t["K"], "precision": precision, "units": units,
        "pieces_per_k": pieces_per_k, "ulo": lit(t["ulo"]), "uhi": lit(t["uhi"]),
        "lo0": lit(t["lo"][0]), "lo1": lit(t["lo"][1]), "hi0": lit(t["hi"][0]), "hi1": lit(t["hi"][1]),
        "inv0": lit(t["inv"][0]), "inv1": lit(t["inv"][1]),
        "grid": t["grid"], "cm": lit(t["eps_class"]), "um": lit(t["eps_ctrl"]),
        "tie": lit(TIE_TOL[precision]), "maxit": MAX_ITER, "maxrows": t["max_kept"],
        "tables": tables, "bytes": report["table_bytes"], "real_max": "FLT_MAX" if precision == "float" else "DBL_MAX",
        "rows": report["worst_rows"], "macs": report["worst_multiply_adds"], "us": f"{report['worst_microseconds']:.1f}",
        "dom": ", ".join(f"{float(a):g} <= {n} <= {float(b):g}" for n, a, b in zip(result.scenario.state_names, *result.problem.domain.box)),
    }
    return HEADER.substitute(subs), SOURCE.substitute(subs), report


def export_firmware(result: ReachResult, directory: str | os.PathLike[str], prefix: str = "navreach", precision: str = "float") -> FirmwareExport:
    """Write ``<prefix>.h``, ``<prefix>.c`` and ``<prefix>_report.json`` into *directory*.

    Raises
    ------
    FirmwareError
        For a result that is not planar with one control, a bad prefix or precision.
    """
    header, source, report = render(result, prefix, precision)
    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FirmwareError(f"{out}: cannot create the output folder: {exc.strerror}") from None
    files = [out / f"{prefix}.h", out / f"{prefix}.c", out / f"{prefix}_report.json"]
    report["header_sha256"] = hashlib.sha256(header.encode()).hexdigest()
    report["source_sha256"] = hashlib.sha256(source.encode()).hexdigest()
    texts = [header, source, json.dumps(report, indent=2, sort_keys=True) + "\n"]
    for path, text in zip(files, texts):
        with atomic_output(path) as tmp:
            tmp.write_bytes(text.encode("utf-8"))
    return FirmwareExport(files, report)
