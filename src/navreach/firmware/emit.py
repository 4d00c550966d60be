"""Tables and C source for ``navreach export-firmware``.

The generated module answers, for one apex state q, what ``navreach query`` answers: the
region of q, ``steps = min J_q`` and a control u of the relation ``U_{q,k}`` (Section 3,
Equation 1), chosen like :func:`navreach.control.robust_control` to keep the next apex
state far from the boundary of the union ``result.targets[k-1]`` (Section 5).

Soundness in the chosen precision comes from margins (unit roundoff ``u_r``: 2^-24 for
float, 2^-53 for double).  Every classification row ``a . q <= b`` (unit-norm a) is
evaluated as ``b' - a1 q1 - a2 q2`` after a box test has bounded ``|q_i| <= Q_i``; the
rounding error of that evaluation, with the rounding of the stored coefficients, is below
``4.01 u_r (|a1| Q1 + |a2| Q2 + |b|)``.  The emitter stores ``b' = b - eps`` (rounded
down) for tests that must be sound and ``b' = b + eps`` (rounded up) for tests that must
not miss, with ``eps = SAFETY u_r (|a1| Q1 + |a2| Q2 + |b|)`` and ``SAFETY = 8``.  The
control rows of the target ``targets[k-1]`` are stored scaled to distances in
``z = q / metric`` and all lowered by the same ``Delta_k`` (see :func:`build_tables`), so
that the margin they give is the exact one minus a constant and its maximizer is unchanged.

Speed comes from an index: a tree of cells over D's box (GRID x GRID, a cell split in four
while its estimated worst case is above TARGET_CYCLES, at most MAX_DEPTH times).  For each
cell (widened by CELL_OVERLAP, so that rounding of the cell index is harmless) it lists, in
the order of ``classify_state`` (D, G, O, R_1 .. R_K), the pieces whose boundary crosses
the cell with the rows that cross it (a row that holds over the whole cell, with the
rounding bound to spare, holds in float too and is skipped), and stops at the first piece
that contains the whole cell.  For each R_k piece it also lists the pieces of the target
that f(cell, U) can meet and their rows that can bind there (see :func:`_control_subsets`).
Identical lists are stored once.  A target with several pieces has, besides, its exposed
boundary (segments and the vertices that can be nearest, see :func:`_union_boundary`) and a
coarse grid over its box in z whose cells list the boundary terms, and the pairs of them,
that can be nearest there (see :class:`_Relevance`); the firmware walks the next state's
path f(q, U) through that grid.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..control import boundary_segments
from ..errors import FirmwareError
from ..files import atomic_output
from ..result import ReachResult
from ..tolerances import ROBUST_TOL, SHARED_FACET_TOL
from .ctext import check_prefix, comment_text
from .template import (
    C_NAMES,
    CONCAVE_SOURCE,
    EMU_LINKER,
    EMU_MAIN,
    EMU_STARTUP,
    HEADER,
    SOURCE,
    UNION_SOURCE,
)

__all__ = ["FirmwareError", "FirmwareExport", "build_tables", "export_firmware", "read_emulation", "write_emulation"]

#: Factor between the proven rounding bound (about 4 u_r per unit of row magnitude for the
#: classification rows, 7 for the control rows) and the margin stored in the tables.
SAFETY = 8.0
#: The ends of a relation interval, computed by a division, are moved inward by
#: INTERVAL_SHRINK u_r of their magnitude (plus the smallest normal number): then every
#: control between them satisfies every row exactly (see docs/firmware.md).
INTERVAL_SHRINK = 8.0
#: In the union search, an end of a piece's relation interval within this fraction of U's
#: width of another piece's interval is a junction (two pieces sharing an edge, with the
#: rounding gap of the lowered rows between them): a candidate of lower priority.
JUNCTION_FRACTION = 1e-3
#: Margins within TIE_FACTOR times the proven margin evaluation error (plus query's own
#: ROBUST_TOL / 2) of the best are ties: a tie within query's tolerance is one here too.
TIE_FACTOR = 2.0
#: The documented bound on how far the firmware's margin can fall below query's:
#: TIE_TOL + CHOICE_FACTOR times the margin evaluation error (see docs/firmware.md).
CHOICE_FACTOR = 4.0
#: Offline pruning of the boundary terms (see _Relevance): the relative and absolute slack
#: on its distance bounds, so that float rounding in the emitter never drops a term.
PRUNE_SLACK = 1e-9
#: A joint of two boundary segments turning right by less than this (the sine of the angle)
#: counts as straight: the foot slack of the segments covers the thin wedge it leaves.
STRAIGHT_TOL = 1e-12
#: Cells along the longer side of a union target's box in the grid of the union search
#: (each with its own list of the boundary terms that can be nearest in it): the choice
#: whose worst path is cheapest (tried from the coarsest until one is dearer than the one
#: before); and how much each cell is widened (relative to its size)
#: so that rounding on the path is harmless.
ZGRID_CHOICES = (8, 16, 32)
ZCELL_OVERLAP = 1e-2
#: Squares along the longer side of a union target's box in the grid that tells which of
#: its boundary terms can be nearest where (see _Relevance).
RELEVANCE_GRID = 256
#: Cells per axis of the grid index over D's box, and how much each cell is widened.
GRID = 8
CELL_OVERLAP = 1e-3
#: A cell whose estimated worst case is above this many cycles is split (up to MAX_DEPTH
#: times); SPLIT marks a split cell in the node table.
TARGET_CYCLES = 2700
MAX_DEPTH = 5
SPLIT = 0xFFFF
#: csub rows: the low bits hold the target piece; LAST ends an entry's list, TERMS marks
#: the last row of a union entry (it names the target's grid); NONE: an entry without one.
CSUB_LAST = 0x8000
CSUB_TERMS = 0x4000
CSUB_NONE = 0xFFFF
#: Evaluation passes of the concave search (bracketed Newton steps; see docs/firmware.md).
MAX_ITER = 4
#: Newton iterations of the square root of the union search (from a bit-level first guess
#: within 4.5 %: the error squares each time, so 3 reach float and 4 double precision).
SQRT_ITER = {"float": 3, "double": 4}
#: A crossing of a segment's line and a corner is a quadratic in u whose leading coefficient
#: is |WZ|^2 - (n . WZ)^2; below QUAD_FACTOR u_r |WZ|^2 it is rounding noise (the path runs
#: along the normal) and the equation is solved as a linear one.
QUAD_FACTOR = 64.0
UNIT = {"float": 2.0**-24, "double": 2.0**-53}
CTYPE = {"float": "float", "double": "double"}
UINT = {"float": "uint32_t", "double": "uint64_t"}
SQRT_MAGIC = {"float": "0x1fbd1df5u", "double": "0x1ff7a3bea91d9b1bu"}

# The cycle model of the report (Cortex-M4F at 72 MHz, tables in flash with 2 wait states):
#: cycles per stored row tested (index load, 3 loads at 3 cycles, 2 multiply-adds, compare).
CYCLES_PER_ROW = 18
#: cycles per control row set-up (index, 4 loads, 2 multiply-adds, 2 local stores).
CYCLES_PER_ALPHA_ROW = 30
#: cycles per row of one search pass (2 local loads, a multiply-add, 2 compares, loop).
CYCLES_PER_SEARCH_ROW = 14
#: cycles per row of the concave search's last pass (2 multiplies and a compare for the
#: end of the maximizer set, then the soundness check or the relation's ends by division).
CYCLES_PER_TIE_ROW = 30
#: cycles per row of a piece's relation interval in the union search (a division, compare).
CYCLES_PER_INTERVAL_ROW = 25
#: cycles per boundary term set-up (index, 5 loads, 4 multiply-adds, 6 local stores).
CYCLES_PER_TERM_SETUP = 40
#: cycles per candidate control (its crossing formula with a division, range tests, keep).
CYCLES_PER_CANDIDATE = 60
#: cycles per boundary term evaluated at a candidate (foot test, multiply-adds, compare).
CYCLES_PER_TERM_EVAL = 24
#: cycles per cell of a union target's grid entered on the path (2 divisions, compares).
CYCLES_PER_ZSTEP = 60
#: cycles per square root (a bit-level guess and SQRT_ITER Newton steps with a division).
CYCLES_PER_SQRT = 60
#: cycles per kept candidate in the final choice.
CYCLES_PER_PICK = 10
#: fixed cost per call (checks, cell index), per grid entry and per piece searched.
CYCLES_PER_CALL = 120
CYCLES_PER_ENTRY = 20
#: cycles per level of the cell tree descended (2 float operations, 2 conversions, a load).
CYCLES_PER_LEVEL = 20
CYCLES_PER_PIECE = 80
CLOCK_HZ = 72e6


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


# --------------------------------------------------------------------------------------
# Planar geometry for the union boundary (scaled coordinates z = q / metric)
# --------------------------------------------------------------------------------------


def _hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of planar points, counter-clockwise (monotone chain)."""
    pts = sorted(set(map(tuple, np.asarray(points, dtype=np.float64).tolist())))
    if len(pts) <= 2:
        return np.array(pts, dtype=np.float64).reshape(-1, 2)

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and (out[-1][0] - out[-2][0]) * (p[1] - out[-2][1]) - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0]) <= 0:
                out.pop()
            out.append(p)
        return out

    return np.array(half(pts)[:-1] + half(list(reversed(pts)))[:-1], dtype=np.float64)


def _meets(poly: np.ndarray, A: np.ndarray, b: np.ndarray) -> bool:
    """Whether the convex polygon *poly* meets ``{x : A x <= b}`` (Sutherland-Hodgman)."""
    P = [np.asarray(v, dtype=np.float64) for v in poly]
    for a, bb in zip(A, b):
        out = []
        for i in range(len(P)):
            cur, nxt = P[i], P[(i + 1) % len(P)]
            fc, fn = float(a @ cur - bb), float(a @ nxt - bb)
            if fc <= 0:
                out.append(cur)
            if (fc < 0 < fn) or (fn < 0 < fc):
                out.append(cur + (nxt - cur) * (fc / (fc - fn)))
        P = out
        if not P:
            return False
    return True


def _unit_rows(piece, widen: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The rows ``a . x <= b`` of *piece* with unit-norm a, b raised by *widen*."""
    A = piece.A.astype(np.float64)
    norms = np.linalg.norm(A, axis=1)
    return A / norms[:, None], piece.b.astype(np.float64) / norms + widen


def _point_segment(Z: np.ndarray, P0: np.ndarray, P1: np.ndarray) -> np.ndarray:
    """``dist(Z[i], segment P0[j] P1[j])`` as a ``(len(Z), len(P0))`` array."""
    E = P1 - P0
    ee = np.maximum(np.einsum("ij,ij->i", E, E), 1e-300)
    R = Z[:, None, :] - P0[None, :, :]
    t = np.clip(np.einsum("pij,ij->pi", R, E) / ee[None, :], 0.0, 1.0)
    D = R - t[:, :, None] * E[None, :, :]
    return np.sqrt(np.einsum("pij,pij->pi", D, D))


def _union_boundary(result: ReachResult, j: int, metric: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The boundary of the union ``targets[j]`` in z: segments (N, 2, 2), their rows, vertices.

    The segments are :func:`navreach.control.boundary_segments` (shared edges removed),
    oriented with the set on their left.  Each row is ``n1, n2, beta, t0, t1``: ``n`` the
    inward unit normal, the signed distance ``n . z - beta``, and the foot of z on the
    segment's line at ``d . z`` in ``[t0, t1]`` with ``d = (n2, -n1)``.  The vertices are
    the segment ends where the margin can be a distance to a point: all but the convex
    corners and straight joints (exactly one segment in and one out, turning left or not at
    all), whose nearest points are on the segments themselves.
    """
    S = boundary_segments(result, j) / metric
    rows = []
    for P0, P1 in S:
        d = P1 - P0
        d = d / np.linalg.norm(d)
        n = np.array([-d[1], d[0]])
        rows.append([n[0], n[1], float(n @ P0), float(d @ P0), float(d @ P1)])
    verts = []
    for _, E in S:
        incoming = [i for i in range(len(S)) if np.linalg.norm(S[i, 1] - E) <= SHARED_FACET_TOL]
        outgoing = [i for i in range(len(S)) if np.linalg.norm(S[i, 0] - E) <= SHARED_FACET_TOL]
        if len(incoming) == 1 and len(outgoing) == 1:
            din = S[incoming[0], 1] - S[incoming[0], 0]
            dout = S[outgoing[0], 1] - S[outgoing[0], 0]
            cross = (din[0] * dout[1] - din[1] * dout[0]) / (np.linalg.norm(din) * np.linalg.norm(dout))
            if cross > 0 or (cross >= -STRAIGHT_TOL and float(din @ dout) > 0):
                continue  # a convex corner or a straight joint
        if not any(np.linalg.norm(v - E) <= SHARED_FACET_TOL for v in verts):
            verts.append(E)
    for P0, _ in S:  # a segment start that ends no segment (never in a closed boundary)
        dangling = not any(np.linalg.norm(S[i, 1] - P0) <= SHARED_FACET_TOL for i in range(len(S)))
        if dangling and not any(np.linalg.norm(v - P0) <= SHARED_FACET_TOL for v in verts):
            verts.append(P0)
    return S, np.array(rows, dtype=np.float64).reshape(-1, 5), np.array(verts, dtype=np.float64).reshape(-1, 2)


class _Relevance:
    """Which boundary terms of a union target can be nearest, on a grid of squares in z.

    A term (segment or vertex) can be the nearest at some point of a square of side h
    only if, at the square's centre, its distance is within ``h sqrt(2)`` of the smallest
    (distances are 1-Lipschitz).  A box then needs the terms of the squares it meets, and
    only the squares that meet the target count (the margin matters inside it).
    """

    def __init__(self, S: np.ndarray, V: np.ndarray, box: np.ndarray, pieces: list[tuple[np.ndarray, np.ndarray]]) -> None:
        self.n_seg = len(S)
        span = box[1] - box[0]
        self.h = float(span.max()) / RELEVANCE_GRID
        self.origin = box[0] - self.h
        self.shape = np.ceil(span / self.h).astype(int) + 3
        gx = self.origin[0] + self.h * (np.arange(self.shape[0]) + 0.5)
        gy = self.origin[1] + self.h * (np.arange(self.shape[1]) + 0.5)
        centers = np.stack(np.meshgrid(gx, gy, indexing="ij"), axis=-1).reshape(-1, 2)
        d = _point_segment(centers, S[:, 0], S[:, 1])
        if len(V):
            d = np.hstack([d, _point_segment(centers, V, V)])
        near = d.min(axis=1, keepdims=True)
        mask = d <= near + self.h * math.sqrt(2) * (1 + PRUNE_SLACK) + PRUNE_SLACK
        # Only squares that meet the target matter (the margin is needed inside it).
        reach = self.h / math.sqrt(2) * (1 + PRUNE_SLACK) + PRUNE_SLACK
        meets = np.zeros(len(centers), dtype=bool)
        for H, b in pieces:  # unit rows in z
            meets |= (centers @ H.T - b[None, :]).max(axis=1) <= reach
        self.mask = (mask & meets[:, None]).reshape(*self.shape, -1)
        self.centers = centers.reshape(*self.shape, 2)

    def terms(self, x0: float, x1: float, y0: float, y1: float) -> tuple[list[int], list[int], list[tuple[int, int]]]:
        """The segments and vertices that can be nearest in the box [x0, x1] x [y0, y1] (in
        z), and the pairs of them (positions in the two lists together) that can be nearest
        together (both in one square): only these can cross at a local maximum of the
        margin."""
        lo = np.clip(np.floor((np.array([x0, y0]) - self.origin) / self.h).astype(int), 0, self.shape)
        hi = np.clip(np.floor((np.array([x1, y1]) - self.origin) / self.h).astype(int) + 1, 0, self.shape)
        M = self.mask[lo[0]:hi[0], lo[1]:hi[1]].reshape(-1, self.mask.shape[2])
        used = np.flatnonzero(M.any(axis=0))
        sub = M[:, used].astype(np.int64)
        together = (sub.T @ sub) > 0
        pairs = [(int(a), int(b)) for a, b in zip(*np.nonzero(np.triu(together, 1)))]
        return [int(i) for i in used if i < self.n_seg], [int(i) - self.n_seg for i in used if i >= self.n_seg], pairs


def build_tables(result: ReachResult, precision: str = "float", grid: int = GRID) -> dict:
    """The tables of the export as plain Python numbers (also used by the tests).

    Rows, pieces and sets as stored, the boundary of every target with several pieces, and
    the grid index over D's box: for each cell the sequence of tests the firmware makes
    there (see the module docstring).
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
    Az, cz, wz = A / metric[:, None], c / metric, B / metric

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
    # and 2 + k = R_k shrunk (a state within the margin counts as outside).  R_k decides
    # the steps; the controls aim at targets[k - 1] (R_{k-1}, or its robust erosion).
    sets = [add_set([pb.domain], +1), add_set(pb.goal.pieces, -1), add_set(pb.obstacle.pieces, +1)]
    K = len(result.R) - 1
    for k in range(1, K + 1):
        sets.append(add_set(result.R[k].pieces, -1))
    never = len(rows)
    rows.append([0.0, 0.0, -1.0])  # 0 <= -1: the test of a cell that lies outside D

    # Control rows: the rows a . y <= b of each piece of targets[k-1], written for
    # y = f(q, u) = A q + B u + c and scaled to distances in z:  w (b - a . f(q, u)) =
    # rho - eta . q - gamma u  with  w = 1 / |a * metric|.  All rows of one target are
    # lowered by the same Delta_k = SAFETY u_r max |eta1| Q1 + |eta2| Q2 + |gamma| Umax + |rho|,
    # above their float evaluation error (7 roundings and the stored coefficients).
    crows: list[list[float]] = []
    crow_err: list[float] = []  # storage and rounding errors on both sides of a row
    cpieces: list[list[int]] = []
    csets: list[list[int]] = []
    delta: list[float] = []
    for k in range(1, K + 1):
        first = len(cpieces)
        scaled = []
        for p in result.targets[k - 1].pieces:
            part = []
            for a, b in zip(p.A.astype(np.float64), p.b.astype(np.float64)):
                w = 1.0 / float(np.linalg.norm(a * metric))
                part.append((w * (a @ A), w * float(a @ B), w * float(b - a @ c)))
            scaled.append(part)
        size = max((abs(h[0]) * Q[0] + abs(h[1]) * Q[1] + abs(g) * umax + abs(r) for part in scaled for h, g, r in part), default=0.0)
        d_k = SAFETY * unit * size * (1 + 4 * unit)  # (1 + 4 u_r): the bound's second-order terms
        delta.append(d_k)
        for part in scaled:
            start = len(crows)
            for h, g, r in part:
                crows.append([_round(h[0], precision, 0), _round(h[1], precision, 0), _round(g, precision, 0), _round(r - d_k, precision, -1)])
                crow_err.append(2 * d_k)
            cpieces.append([start, len(crows) - start])
        csets.append([first, len(cpieces) - first])
    eps_ctrl = max(delta, default=0.0)

    # The boundary of each target with several pieces (the union search); a target with
    # one piece is convex and its rows give the margin exactly (the concave search).
    segs: list[list[float]] = []
    verts: list[list[float]] = []
    bounds: dict[int, tuple] = {}
    for k in range(1, K + 1):
        if len(result.targets[k - 1].pieces) < 2:
            continue
        S, srows, V = _union_boundary(result, k - 1, metric)
        bounds[k] = (S, V, len(segs), len(verts))
        segs.extend(srows.tolist())
        verts.extend(V.tolist())
    n_seg = len(segs)
    # The margin evaluation error of the union search: z0 = Az q + cz, then a distance to a
    # line (foot test included) or to a point; every value is below zsum in magnitude.
    zbound = [abs(Az[i, 0]) * Q[0] + abs(Az[i, 1]) * Q[1] + abs(cz[i]) + abs(wz[i]) * umax for i in range(2)]
    far = max([abs(v) for row in segs for v in row[2:]] + [abs(v) for row in verts for v in row] + [0.0])
    zsum = zbound[0] + zbound[1] + far
    foot_slack = SAFETY * unit * zsum if segs else 0.0
    for row in segs:  # the foot interval widened past its rounding (see docs/firmware.md)
        row[3] -= foot_slack
        row[4] += foot_slack
    eps_union = (SAFETY * unit * zsum + foot_slack) if segs else 0.0
    # Per union target a grid of cells in z over its box, each with the terms that can be
    # nearest in it (widened by ZCELL_OVERLAP): the firmware walks the next state's path.
    zgrid: list[list[float]] = []
    zdim: list[list[int]] = []
    zcells: list[list[int]] = []
    zcost: dict[int, tuple] = {}
    termidx: list[int] = []
    seen_terms: dict[tuple, int] = {}
    length = (uhi - ulo) * float(np.linalg.norm(wz))  # of the next state's path in z
    max_terms = 1
    for zi, (k, (S, V, s0, v0)) in enumerate(sorted(bounds.items())):
        pts = np.vstack([p.vertices.astype(np.float64) for p in result.targets[k - 1].pieces]) / metric
        box = np.array([pts.min(axis=0), pts.max(axis=0)])
        rows_z = [_unit_rows(_Scaled(p, metric)) for p in result.targets[k - 1].pieces]
        rel = _Relevance(S, V, box, rows_z)
        # The resolution whose worst path is cheapest (the coarsest of equal ones).
        best = None
        for cells in ZGRID_CHOICES:
            grid_k = _zgrid_cells(rel, box, cells, precision, s0, n_seg + v0)
            line_cost = _line_bound(grid_k["costs"], grid_k["o"], grid_k["hz"], wz, length)
            if best is not None and line_cost >= best[0]:
                break  # finer grids only get dearer from here
            best = (line_cost, grid_k)
        line_cost, grid_k = best
        o, hz, n = grid_k["o"], grid_k["hz"], grid_k["n"]
        zgrid.append([o[0], o[1], _round(1 / hz[0], precision, 0), _round(1 / hz[1], precision, 0), hz[0], hz[1]])
        zdim.append([n[0], n[1], len(zcells)])
        for block, n_ids, n_pairs in grid_k["cells"]:
            if block not in seen_terms:
                seen_terms[block] = len(termidx)
                termidx.extend(block)
            zcells.append([seen_terms[block], n_ids, n_pairs])
        # A path over U meets at most this many cells (one more per grid line it crosses).
        span = (abs(wz[0]) + abs(wz[1])) * (uhi - ulo) / hz[0]
        path = min(n[0] + n[1], math.ceil(span) + 3)
        line_cross = _line_bound(grid_k["crosses"].astype(float), o, hz, wz, length)
        zcost[k] = (zi, o, hz, n, grid_k["costs"], grid_k["crosses"], grid_k["sizes"], path, line_cost, line_cross)
        max_terms = max(max_terms, int(grid_k["sizes"].max()))  # any cell the path may enter
    eps_margin = max(eps_ctrl, eps_union)
    tie_tol = TIE_FACTOR * eps_margin + ROBUST_TOL / 2
    choice_tol = tie_tol + CHOICE_FACTOR * eps_margin

    # The grid index: GRID x GRID cells over D's box, each split into four (up to
    # MAX_DEPTH times) while its worst-case cost is above TARGET_CYCLES.  Each cell is
    # widened by CELL_OVERLAP of its size, so that a state whose cell index rounds to a
    # neighbour still lies in the cell used.
    inv = [_round(grid / (hi[i] - lo[i]), precision, 0) for i in range(2)]
    uc, uh = (ulo + uhi) / 2, (uhi - ulo) / 2
    R_arr = np.array(rows, dtype=np.float64)
    C_arr = np.array(crows, dtype=np.float64).reshape(-1, 4)
    store = {"rowidx": [], "csub": [], "crowidx": [], "seen": {}}
    stats = {"max_kept": 1, "max_terms": max_terms, "max_cand": 1, "max_pieces": 1}

    def intern(key: str, seq: list) -> int:
        tag = (key, tuple(map(tuple, seq)) if key == "csub" else tuple(seq))
        hit = store["seen"].get(tag)
        if hit is None:
            hit = len(store[key])
            store[key].extend(seq)
            store["seen"][tag] = hit
        return hit

    def control_list(k: int, center: np.ndarray, half: np.ndarray) -> tuple[list[list[int]], int, tuple[int, int, int]]:
        """The csub rows of an R_k entry, and its modelled cycles, rows and multiply-adds."""
        subs = _control_subsets(k, center, half, uc, uh, csets, cpieces, C_arr, crow_err)
        if k not in zcost:
            seq = [[pc, intern("crowidx", kept), len(kept)] for pc, kept in subs]
            if seq:
                seq[-1][0] |= CSUB_LAST
            n = sum(len(kept) for _, kept in subs)
            stats["max_kept"] = max(stats["max_kept"], n)
            return seq, _concave_cost(n), (n * (MAX_ITER + 2), n * (MAX_ITER + 4))
        zi, o, hz, n, costs, crosses, sizes, path, line_cost, line_cross = zcost[k]
        # The reach of the cell in z: the cells of the target's grid it meets bound the
        # path's cost by the sum of its `path` most expensive ones.
        corners = np.array([[center[0] + sx * half[0], center[1] + sy * half[1]] for sx in (-1, 1) for sy in (-1, 1)])
        Y = np.vstack([corners @ A.T + c + ulo * B, corners @ A.T + c + uhi * B]) / metric
        i0 = [int(np.clip(math.floor((Y[:, i].min() - o[i]) / hz[i]) - 1, 0, n[i] - 1)) for i in range(2)]
        i1 = [int(np.clip(math.floor((Y[:, i].max() - o[i]) / hz[i]) + 1, 0, n[i] - 1)) for i in range(2)]
        # Pieces that f(cell, U) misses (the hull of its corners' images, the rows widened
        # by their rounding) are dropped: the row-by-row test above is loose.
        H = _hull(np.vstack([corners @ A.T + c + ulo * B, corners @ A.T + c + uhi * B]))
        target = result.targets[k - 1].pieces
        first = csets[k - 1][0]
        subs = [(pc, kept) for pc, kept in subs if _meets(H, *_unit_rows(target[pc - first], 2 * delta[k - 1] + SHARED_FACET_TOL))]
        seq = [[pc, intern("crowidx", kept), len(kept)] for pc, kept in subs]
        if not seq:
            return [], 0, (0, 0)
        seq.append([CSUB_TERMS | CSUB_LAST, zi, 0])
        sub = (slice(i0[1], i1[1] + 1), slice(i0[0], i1[0] + 1))
        worst_cells = min(float(np.sort(costs[sub].ravel())[::-1][:path].sum()), line_cost)
        worst_cross = int(min(np.sort(crosses[sub].ravel())[::-1][:path].sum(), line_cross))
        big = int(sizes[sub].max())
        n_rows = sum(len(kept) for _, kept in subs)
        fixed = 2 * len(subs) + 1  # the interval ends and rest
        stats["max_pieces"] = max(stats["max_pieces"], len(subs))
        stats["max_cand"] = max(stats["max_cand"], worst_cross + fixed)
        cost = (
            len(subs) * CYCLES_PER_PIECE + n_rows * (CYCLES_PER_ALPHA_ROW + CYCLES_PER_INTERVAL_ROW) + int(worst_cells)
            + fixed * (CYCLES_PER_CANDIDATE + big * CYCLES_PER_TERM_EVAL + CYCLES_PER_SQRT) + (worst_cross + fixed) * CYCLES_PER_PICK
        )
        evals = (worst_cross + fixed) * big
        return seq, cost, (n_rows + evals, 2 * n_rows + 2 * evals + 4 * path * big)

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
                csub_first, ctrl = CSUB_NONE, (0, 0, 0)
                if s >= 3:
                    seq, cycles, (n_rows, n_macs) = control_list(s - 2, center, half)
                    if seq:
                        csub_first = intern("csub", seq)
                    ctrl = (cycles, n_rows, n_macs)
                entries.append([s, intern("rowidx", crossing), len(crossing), csub_first, *ctrl])
                rows_cost += CYCLES_PER_ENTRY + CYCLES_PER_ROW * len(crossing)
                if s < 3 or s - 2 not in zcost:
                    # The union search's cost is that of the path through the target's
                    # grid, which a smaller cell hardly shortens: it does not split cells.
                    ctrl_worst = max(ctrl_worst, ctrl[0])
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
    return {
        "precision": precision, "lo": lo, "hi": hi, "Q": Q, "ulo": ulo, "uhi": uhi, "K": K, "grid": grid,
        "rows": rows, "pieces": pieces, "sets": sets, "crows": crows, "cpieces": cpieces, "csets": csets,
        "segs": segs, "verts": verts, "n_seg": n_seg, "union_k": sorted(bounds), "zgrid": zgrid, "zdim": zdim, "zcells": zcells,
        "Az": Az.tolist(), "cz": cz.tolist(), "wz": wz.tolist(),
        "inv": inv, "nodes": nodes, "entries": entries, "rowidx": store["rowidx"], "csub": store["csub"],
        "crowidx": store["crowidx"], "termidx": termidx, "max_pieces": stats["max_pieces"],
        "max_kept": stats["max_kept"], "max_terms": stats["max_terms"], "max_cand": stats["max_cand"],
        "eps_class": eps_class, "eps_ctrl": eps_ctrl, "delta": delta, "eps_union": eps_union,
        "eps_margin": eps_margin, "tie_tol": tie_tol, "choice_tol": choice_tol,
    }


def _concave_cost(n: int) -> int:
    """The cycle model of one concave search over *n* rows (see the report)."""
    if n == 0:
        return 0
    return CYCLES_PER_PIECE + n * (CYCLES_PER_ALPHA_ROW + MAX_ITER * CYCLES_PER_SEARCH_ROW + CYCLES_PER_TIE_ROW)


class _Scaled:
    """A piece's rows in z = q / metric (``(A * metric) z <= b``), for :func:`_unit_rows`."""

    def __init__(self, piece, metric: np.ndarray) -> None:
        self.A = piece.A.astype(np.float64) * metric[None, :]
        self.b = piece.b.astype(np.float64)


def _zgrid_cells(rel: _Relevance, box: np.ndarray, cells: int, precision: str, seg0: int, vert0: int) -> dict:
    """A grid of about *cells* x *cells* over a union target's box in z, with per cell its
    terms and pairs (see :class:`_Relevance`) as stored, and the cycle model's numbers."""
    h = float((box[1] - box[0]).max()) / cells
    o = [_round(box[0][i], precision, -1) for i in range(2)]
    hz = [_round(h, precision, 0)] * 2
    n = [max(math.ceil((box[1][i] - o[i]) / hz[i]), 1) for i in range(2)]
    costs, crosses, sizes = np.zeros(n[::-1]), np.zeros(n[::-1], dtype=int), np.zeros(n[::-1], dtype=int)
    out = []
    w = ZCELL_OVERLAP * hz[0]
    for cy in range(n[1]):
        for cx in range(n[0]):
            x0, x1 = o[0] + cx * hz[0] - w, o[0] + (cx + 1) * hz[0] + w
            y0, y1 = o[1] + cy * hz[1] - w, o[1] + (cy + 1) * hz[1] + w
            ls, vs, pairs = rel.terms(x0, x1, y0, y1)
            ids = tuple([seg0 + i for i in ls] + [vert0 + i for i in vs])
            if len(ids) > 255:
                raise FirmwareError("a cell of a target's grid has more than 255 boundary terms")
            out.append((ids + tuple((a << 8) | b for a, b in pairs), len(ids), len(pairs)))
            n_lv = sum(1 for a, b in pairs if (a < len(ls)) != (b < len(ls)))
            costs[cy, cx] = _zcell_cost(len(ids), len(pairs), n_lv)
            crosses[cy, cx] = len(pairs) + n_lv  # a line and a vertex cross up to twice
            sizes[cy, cx] = len(ids)
    return {"o": o, "hz": hz, "n": n, "cells": out, "costs": costs, "crosses": crosses, "sizes": sizes}


def _line_bound(values: np.ndarray, o: list[float], hz: list[float], wz: np.ndarray, length: float) -> float:
    """The largest sum of *values* (per cell of a target's grid, ``[cy, cx]``) over the
    cells that one path can meet: a segment of direction wz and the given length.

    A segment meets a cell only if its line does (within the cell's widening), so the
    lines through cell corners (where the set of cells met changes) are enough; along each,
    the cells met are ordered by their projection on wz and every window of the segment's
    length (plus a cell's diagonal on each side) is summed.
    """
    d = np.asarray(wz, dtype=np.float64)
    if not np.any(d) or values.size == 0:
        return float(values.max(initial=0.0))
    d = d / np.linalg.norm(d)
    nrm = np.array([-d[1], d[0]])
    ny, nx = values.shape
    w = ZCELL_OVERLAP * hz[0]
    X0 = o[0] + np.arange(nx)[None, :] * hz[0] - w + np.zeros((ny, 1))
    Y0 = o[1] + np.arange(ny)[:, None] * hz[1] - w + np.zeros((1, nx))
    corners = [(X0, Y0), (X0 + hz[0] + 2 * w, Y0), (X0, Y0 + hz[1] + 2 * w), (X0 + hz[0] + 2 * w, Y0 + hz[1] + 2 * w)]
    offs = np.stack([cx * nrm[0] + cy * nrm[1] for cx, cy in corners])
    along = np.stack([cx * d[0] + cy * d[1] for cx, cy in corners])
    lo_o, hi_o = offs.min(axis=0).ravel(), offs.max(axis=0).ravel()
    lo_a, hi_a = along.min(axis=0).ravel(), along.max(axis=0).ravel()
    vals = values.ravel()
    width = float((hi_a - lo_a).max())  # every cell projects to the same width
    best = 0.0
    for c in np.unique(np.concatenate([lo_o, hi_o])):
        on = np.flatnonzero((lo_o <= c) & (hi_o >= c) & (vals > 0))
        if len(on) == 0:
            continue
        order = on[np.argsort(lo_a[on], kind="stable")]
        starts = lo_a[order]
        total = np.concatenate([[0.0], np.cumsum(vals[order])])
        # A segment meets the cells whose start lies in [t - width, t + length] for its start
        # t; the largest such sums are those of the windows [s_i, s_i + width + length].
        first = np.searchsorted(starts, starts, side="left")
        last = np.searchsorted(starts, starts + width + length, side="right")
        best = max(best, float((total[last] - total[first]).max()))
    return best


def _zcell_cost(terms: int, pairs: int, line_vertex: int) -> int:
    """The cycle model of one cell of a union target's grid on the path (see the report):
    the step to it, its terms set up, and every crossing of a listed pair a candidate."""
    cand = pairs + line_vertex
    return (
        CYCLES_PER_ZSTEP + terms * CYCLES_PER_TERM_SETUP
        + cand * (CYCLES_PER_CANDIDATE + terms * CYCLES_PER_TERM_EVAL + CYCLES_PER_SQRT)
        + line_vertex * CYCLES_PER_SQRT  # the discriminant of a line-vertex crossing
    )


def _control_subsets(k, center, half, uc, uh, csets, cpieces, C_arr, crow_err) -> list[tuple[int, list[int]]]:
    """For each piece of targets[k-1] that f(cell, U) can meet, the rows that can bind.

    Over the box cell x U, a row whose slack is always above the largest slack of the row
    ``r*`` with the smallest maximum is never the smallest one, and it holds wherever
    ``r*`` holds (with the storage and rounding errors on both sides): it is dropped.  A
    piece with a row violated over the whole box is skipped.
    """
    first, count = csets[k - 1]
    box_c = np.array([center[0], center[1], uc])
    box_h = np.array([half[0], half[1], uh])
    out = []
    for pi in range(first, first + count):
        r0, n = cpieces[pi]
        lo_r, hi_r = [], []
        for j in range(r0, r0 + n):
            h1, h2, g, r = C_arr[j]
            a, b = _extent(-np.array([h1, h2, g]), box_c, box_h, r)
            lo_r.append(a - crow_err[j])
            hi_r.append(b + crow_err[j])
        top = min(hi_r)
        if top < 0:
            continue
        out.append((pi, [r0 + j for j in range(n) if lo_r[j] <= top]))
    return out


def _disturbance_vertices(result: ReachResult) -> list[list[float]] | None:
    """The vertices of W for a robust result (sorted, as floats), None for a nominal one."""
    W = result.problem.disturbance
    if W is None:
        return None
    return sorted([float(v) for v in row] for row in W.vertices)


def _sets_line(result: ReachResult) -> str:
    """What the sets are, for the header: nominal R_k, or robust C_k with W's box."""
    W = result.problem.disturbance
    if W is None:
        return "nominal (the R_k of the paper; no disturbance)"
    V = W.vertices.astype(np.float64)
    box = ", ".join(f"{n} in [{a:g}, {b:g}]" for n, a, b in zip(result.scenario.state_names, V.min(axis=0), V.max(axis=0)))
    return f"robust (C_k: done within k strides for every w in W; W has {len(V)} vertices, box {box})"


def _report(result: ReachResult, t: dict, prefix: str) -> dict:
    real = 4 if t["precision"] == "float" else 8
    shorts = 2 * len(t["nodes"]) + 3 * len(t["entries"]) + 3 * len(t["csub"]) + len(t["rowidx"]) + len(t["crowidx"])
    reals = len(t["rows"]) * 3 + len(t["crows"]) * 4
    if t["segs"]:
        shorts += len(t["termidx"]) + 3 * len(t["zdim"]) + 3 * len(t["zcells"])
        reals += len(t["segs"]) * 5 + len(t["verts"]) * 2 + len(t["zgrid"]) * 6
    table_bytes = reals * real + 2 * shorts
    worst = (0, 0, 0)
    for first, count in t["nodes"]:
        if count == SPLIT:
            continue
        rows, macs = 0, 0
        cycles = CYCLES_PER_CALL + MAX_DEPTH * CYCLES_PER_LEVEL
        ctrl = (0, 0, 0)
        for s, _, rcount, _, c_cycles, c_rows, c_macs in t["entries"][first:first + count]:
            rows += rcount
            macs += 2 * rcount
            cycles += CYCLES_PER_ENTRY + CYCLES_PER_ROW * rcount
            ctrl = max(ctrl, (c_cycles, c_rows, c_macs))
        # Classification stops at the first hit, and the control search runs once.
        worst = max(worst, (cycles + ctrl[0], rows + ctrl[1], macs + ctrl[2]))
    cycles, rows, macs = worst
    # concave: 2 reals a row; union: a term is 6 reals and an int, a candidate 2 reals and a
    # byte, a piece 2 reals.
    union_stack = real * (6 * t["max_terms"] + 2 * t["max_cand"] + 2 * t["max_pieces"]) + 4 * t["max_terms"] + t["max_cand"] if t["segs"] else 0
    stack = max(real * 2 * max(t["max_kept"], 2), union_stack)
    return {
        "scenario": result.scenario.name, "prefix": prefix, "precision": t["precision"], "K": t["K"],
        "grid": t["grid"], "table_bytes": table_bytes, "worst_rows": rows, "worst_multiply_adds": macs,
        "worst_cycles": cycles, "worst_microseconds": cycles / CLOCK_HZ * 1e6,
        "class_margin": t["eps_class"], "control_margin": t["eps_ctrl"] + t["eps_margin"],
        "margin_error": t["eps_margin"], "tie_tol": t["tie_tol"], "choice_tol": t["choice_tol"],
        "union_targets": [k - 1 for k in t["union_k"]], "max_candidates": t["max_cand"] if t["segs"] else 0,
        "stack_bytes": stack,
        "robust": result.robust,
        "disturbance_vertices": _disturbance_vertices(result),
        "cycle_model": {
            "clock_hz": CLOCK_HZ, "per_call": CYCLES_PER_CALL, "per_level": CYCLES_PER_LEVEL, "per_entry": CYCLES_PER_ENTRY,
            "per_row": CYCLES_PER_ROW, "per_piece": CYCLES_PER_PIECE, "per_alpha_row": CYCLES_PER_ALPHA_ROW,
            "per_search_row": CYCLES_PER_SEARCH_ROW, "search_passes": MAX_ITER, "per_tie_row": CYCLES_PER_TIE_ROW,
            "per_interval_row": CYCLES_PER_INTERVAL_ROW, "per_term_setup": CYCLES_PER_TERM_SETUP,
            "per_candidate": CYCLES_PER_CANDIDATE, "per_term_eval": CYCLES_PER_TERM_EVAL, "per_sqrt": CYCLES_PER_SQRT,
            "per_pick": CYCLES_PER_PICK, "per_zstep": CYCLES_PER_ZSTEP,
            "note": "Cortex-M4F, tables in flash with 2 wait states (3 cycles a load), FPU operations 1-3 cycles, a division 14; an estimate, not a measurement",
        },
    }


def _array(name: str, ctype: str, rows: list, fmt, width: int = 1) -> str:
    """A static const 2-D table; an empty one is a single row of zeros (C has no empty arrays)."""
    width = len(rows[0]) if rows else width
    body = ",\n".join("    {" + ", ".join(fmt(v) for v in row) + "}" for row in rows) or "    {" + ", ".join(["0"] * width) + "}"
    return f"static const {ctype} {name}[{max(len(rows), 1)}][{width}] = {{\n{body}\n}};\n"


def _vector(name: str, ctype: str, values: list, fmt) -> str:
    items = [fmt(v) for v in values] or ["0"]
    lines = [", ".join(items[i:i + 12]) for i in range(0, len(items), 12)]
    return f"static const {ctype} {name}[{len(items)}] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


def render(result: ReachResult, prefix: str = "navreach", precision: str = "float") -> tuple[str, str, dict]:
    """The header text, the source text and the report of an export."""
    from .. import __version__

    check_prefix(prefix, C_NAMES)
    t = build_tables(result, precision)
    report = _report(result, t, prefix)
    P, p = prefix.upper(), prefix
    real = CTYPE[precision]

    def lit(x: float) -> str:
        return _lit(x, precision)

    def idx(x: int) -> str:
        return f"{int(x)}u"

    sizes = [len(t["entries"]), len(t["rowidx"]), len(t["crowidx"]), len(t["termidx"]), len(t["crows"]), len(t["rows"]), len(t["csub"]), len(t["zcells"])]
    if max(sizes) >= CSUB_NONE or t["n_seg"] + len(t["verts"]) >= CSUB_NONE or len(t["cpieces"]) >= CSUB_TERMS:
        raise FirmwareError("the tables exceed 65535 entries: use a smaller K")
    if max((n for _, _, n, *_ in t["entries"]), default=0) > 255 or t["K"] + 2 > 255:
        raise FirmwareError("a cell tests more than 255 rows, or K is above 253: use a smaller K")
    entries = [[(s << 8) | n, first, csub] for s, first, n, csub, *_ in t["entries"]]
    tables = [
        _array(f"{p}_rows", real, t["rows"], lit),
        _array(f"{p}_crows", real, t["crows"], lit),
        _array(f"{p}_nodes", "unsigned short", t["nodes"], idx),
        _array(f"{p}_entries", "unsigned short", entries, idx),
        _vector(f"{p}_rowidx", "unsigned short", t["rowidx"], idx),
        _array(f"{p}_csub", "unsigned short", t["csub"], idx),
        _vector(f"{p}_crowidx", "unsigned short", t["crowidx"], idx),
    ]
    union = bool(t["segs"])
    if union:
        tables += [
            _array(f"{p}_segs", real, t["segs"], lit),
            _array(f"{p}_verts", real, t["verts"], lit, 2),
            _vector(f"{p}_termidx", "unsigned short", t["termidx"], idx),
            _array(f"{p}_zgrid", real, t["zgrid"], lit),
            _array(f"{p}_zdim", "unsigned short", t["zdim"], idx),
            _array(f"{p}_zcells", "unsigned short", t["zcells"], idx),
        ]
    pieces_per_k = ", ".join(str(count) for _, count in t["sets"][3:])
    # Scenario text (names, units) goes into comments only, and only through comment_text.
    units = ", ".join(f"{n} [{u}]" for n, u in zip(result.scenario.state_names, result.scenario.units))
    dom = ", ".join(f"{float(a):g} <= {n} <= {float(b):g}" for n, a, b in zip(result.scenario.state_names, *result.problem.domain.box))
    subs = {
        "P": P, "p": p, "real": real, "version": comment_text(__version__), "scenario": comment_text(result.scenario.name),
        "sha": comment_text(result.scenario.sha256), "K": t["K"], "precision": precision, "units": comment_text(units),
        "sets": comment_text(_sets_line(result)), "robust": 1 if result.robust else 0,
        "pieces_per_k": pieces_per_k, "ulo": lit(t["ulo"]), "uhi": lit(t["uhi"]),
        "lo0": lit(t["lo"][0]), "lo1": lit(t["lo"][1]), "hi0": lit(t["hi"][0]), "hi1": lit(t["hi"][1]),
        "inv0": lit(t["inv"][0]), "inv1": lit(t["inv"][1]),
        "grid": t["grid"], "cm": lit(report["class_margin"]), "um": lit(report["control_margin"]),
        "tie": lit(t["tie_tol"]), "err": lit(t["eps_margin"]), "ctol": lit(t["choice_tol"]),
        "maxit": MAX_ITER, "maxpieces": t["max_pieces"], "junction": lit(JUNCTION_FRACTION * (t["uhi"] - t["ulo"])), "maxrows": max(t["max_kept"], 2), "maxterms": t["max_terms"], "maxcand": t["max_cand"],
        "shrink": lit(INTERVAL_SHRINK * UNIT[precision]), "real_min": "FLT_MIN" if precision == "float" else "DBL_MIN",
        "bytes": report["table_bytes"], "real_max": "FLT_MAX" if precision == "float" else "DBL_MAX",
        "rows": report["worst_rows"], "macs": report["worst_multiply_adds"], "us": f"{report['worst_microseconds']:.1f}",
        "stack": report["stack_bytes"], "nseg": t["n_seg"], "uint": UINT[precision], "magic": SQRT_MAGIC[precision],
        "sqrt_iter": SQRT_ITER[precision], "union_targets": ", ".join(str(k - 1) for k in t["union_k"]) or "none",
        "az00": lit(t["Az"][0][0]), "az01": lit(t["Az"][0][1]), "az10": lit(t["Az"][1][0]), "az11": lit(t["Az"][1][1]),
        "cz0": lit(t["cz"][0]), "cz1": lit(t["cz"][1]), "wz0": lit(t["wz"][0]), "wz1": lit(t["wz"][1]),
        "ww": lit(t["wz"][0] ** 2 + t["wz"][1] ** 2), "quad": lit(QUAD_FACTOR * UNIT[precision]),
        "last": f"0x{CSUB_LAST:04X}u", "terms": f"0x{CSUB_TERMS:04X}u", "none": f"0x{CSUB_NONE:04X}u",
        "dom": comment_text(dom),
    }
    subs["tables"] = "".join(tables)
    # Each search only when some target takes it (no unused static function).
    concave = any(len(result.targets[k - 1].pieces) == 1 for k in range(1, t["K"] + 1))
    subs["concave"] = CONCAVE_SOURCE.substitute(subs) if concave else ""
    subs["union"] = UNION_SOURCE.substitute(subs) if union else ""
    call_concave = f"ok = {p}_concave({p}_csub[s][1], {p}_csub[s][2], q, u);"
    call_union = f"ok = {p}_union(s, q, u);"
    if concave and union:
        subs["dispatch"] = f"if ({p}_csub[s][0] & {subs['last']}) {{\n                    {call_concave}\n                }} else {{\n                    {call_union}\n                }}"
    else:
        subs["dispatch"] = call_concave if concave else call_union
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


def write_emulation(directory: str | os.PathLike[str], states, prefix: str = "navreach") -> list[Path]:
    """A bare-metal harness for QEMU's mps2-an386 (Cortex-M4F) beside an export in *directory*.

    Writes ``emu_main.c`` (the controller called on each of *states*, stored as float bit
    patterns), ``emu_startup.c`` (vector table, reset handler, semihosting) and
    ``emu_link.ld``.  Built with the export's ``<prefix>.c`` by arm-none-eabi-gcc and run
    with ``qemu-system-arm -M mps2-an386 -nographic -semihosting -kernel``, it prints one
    line per state that :func:`read_emulation` parses.  Only for float exports.
    """
    check_prefix(prefix, C_NAMES)
    X = np.asarray(states, dtype=np.float32).reshape(-1, 2)
    if len(X) == 0 or not np.all(np.isfinite(X)):
        raise FirmwareError("the emulation needs at least one state, all finite")
    bits = X.view(np.uint32)
    rows = ",\n".join(f"    {{0x{int(a):08x}UL, 0x{int(b):08x}UL}}" for a, b in bits)
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    texts = {
        "emu_main.c": EMU_MAIN.substitute(p=prefix, count=len(X), states=rows),
        "emu_startup.c": EMU_STARTUP.substitute(p=prefix),
        "emu_link.ld": EMU_LINKER.substitute(p=prefix),
    }
    files = []
    for name, text in texts.items():
        with atomic_output(out / name) as tmp:
            tmp.write_bytes(text.encode("utf-8"))
        files.append(out / name)
    return files


def read_emulation(text: str) -> list[tuple[int, int, float]]:
    """``(status, steps, u)`` per state from the harness's output (see :func:`write_emulation`)."""
    out = []
    for line in text.splitlines():
        parts = line.split()
        if parts == ["end"]:
            return out
        if len(parts) == 3 and all(len(p) == 8 for p in parts):
            status, steps, u = (int(p, 16) for p in parts)
            steps = steps - (1 << 32) if steps >= 1 << 31 else steps
            out.append((status, steps, float(np.array([u], dtype=np.uint32).view(np.float32)[0])))
    raise FirmwareError("the emulation's output has no end line: it did not finish")
