"""The tables of ``navreach export-firmware``: every number the generated C stores.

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

:func:`build_tables` computes them as plain Python numbers in a :class:`FirmwareTables`;
:mod:`navreach.firmware.render` writes them as C and :mod:`navreach.firmware.cost` gives the
cycle model that decides where a cell is split.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control import boundary_segments
from ..errors import FirmwareError
from ..geometry import FLOAT, AffineSystem
from ..geometry.planar import convex_hull, polygon_meets, segment_distances, unit_rows
from ..result import ReachResult
from ..tolerances import ROBUST_TOL, SHARED_FACET_TOL
from .cost import CYCLES_PER_CALL, MAX_DEPTH, TARGET_CYCLES, concave_cost, entry_cost, union_cost, zcell_cost

__all__ = ["FirmwareTables", "build_tables"]

#: Factor between the proven rounding bound (about 4 u_r per unit of row magnitude for the
#: classification rows, 7 for the control rows) and the margin stored in the tables.
SAFETY = 8.0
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
#: SPLIT marks a split cell in the node table (a cell is split while its estimated worst
#: case is above :data:`~navreach.firmware.cost.TARGET_CYCLES`, up to MAX_DEPTH times).
SPLIT = 0xFFFF
#: csub rows: the low bits hold the target piece; LAST ends an entry's list, TERMS marks
#: the last row of a union entry (it names the target's grid); NONE: an entry without one.
CSUB_LAST = 0x8000
CSUB_TERMS = 0x4000
CSUB_NONE = 0xFFFF
#: The unit roundoff u_r of each precision of the C.
UNIT = {"float": 2.0**-24, "double": 2.0**-53}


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


def _extent(coef: np.ndarray, center: np.ndarray, half: np.ndarray, const: float) -> tuple[float, float]:
    """The range of ``const + coef . x`` over the box ``center +- half``."""
    mid = const + float(coef @ center)
    spread = float(np.abs(coef) @ half)
    return mid - spread, mid + spread


# --------------------------------------------------------------------------------------
# The exposed boundary of a union target (scaled coordinates z = q / metric)
# --------------------------------------------------------------------------------------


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
    verts: list[np.ndarray] = []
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
        d = segment_distances(centers, S[:, 0], S[:, 1])
        if len(V):
            d = np.hstack([d, segment_distances(centers, V, V)])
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


@dataclass(frozen=True)
class FirmwareTables:
    """The tables of one export as plain Python numbers, before they become C.

    Every list is a table of the C as stored, row by row; an index is a position in another
    table.  Sets are numbered as in the firmware: 0 = D, 1 = G, 2 = O, 2 + k = R_k.  The
    instance is frozen (no field can be rebound); its lists are not meant to be changed.
    """

    #: The arithmetic of the C: ``"float"`` or ``"double"``.
    precision: str
    #: D's box, rounded outwards in the precision (lower and upper bound per component).
    lo: list[float]
    hi: list[float]
    #: ``Q_i = max(|lo_i|, |hi_i|)``, the bound on ``|q_i|`` of the rounding bounds.
    Q: list[float]
    #: U, rounded inwards in the precision.
    ulo: float
    uhi: float
    #: The number of steps: the sets are R_1 .. R_K.
    K: int
    #: Cells per axis of the index's top level over D's box.
    grid: int
    #: The classification rows ``a1, a2, b'`` (``a . q <= b'``, b' raised for D and O,
    #: lowered for G and R_k); the last row is ``0 <= -1``, the test of a cell outside D.
    rows: list[list[float]]
    #: Per piece: its first row in :attr:`rows` and its number of rows.
    pieces: list[list[int]]
    #: Per set: its first piece in :attr:`pieces` and its number of pieces.
    sets: list[list[int]]
    #: The control rows ``eta1, eta2, g, rho'`` of the target pieces: the slack
    #: ``rho' - eta . q - g u`` of f(q, u), a distance in ``z = q / metric`` lowered by Delta_k.
    crows: list[list[float]]
    #: Per target piece: its first row in :attr:`crows` and its number of rows.
    cpieces: list[list[int]]
    #: Per k = 1 .. K: the first piece of ``targets[k-1]`` in :attr:`cpieces` and its number.
    csets: list[list[int]]
    #: The boundary segments of the union targets in z: ``n1, n2, beta, t0, t1`` (distance
    #: ``n . z - beta``, foot ``(n2, -n1) . z`` in ``[t0, t1]``, widened past its rounding).
    segs: list[list[float]]
    #: The vertices of the union targets' boundaries (in z) that can be nearest.
    verts: list[list[float]]
    #: The number of segments (a boundary term below it is a segment, else a vertex).
    n_seg: int
    #: The k whose target ``targets[k-1]`` has several pieces (the union search).
    union_k: list[int]
    #: Per union target, its grid in z: origin (2), inverse cell sizes (2), cell sizes (2).
    zgrid: list[list[float]]
    #: Per union target: cells per axis (2) and its first cell in :attr:`zcells`.
    zdim: list[list[int]]
    #: Per grid cell: its first entry in :attr:`termidx`, its number of terms and of pairs.
    zcells: list[list[int]]
    #: The next state in z: ``z = Az q + cz + wz u``.
    Az: list[list[float]]
    cz: list[float]
    wz: list[float]
    #: Per component, top-level cells per unit of state (``grid / (hi - lo)``, rounded).
    inv: list[float]
    #: The cell tree: ``grid x grid`` cells row-major (x fastest), then the children of split
    #: cells; per node its first entry and count, or its first child (4) and ``SPLIT``.
    nodes: list[list[int]]
    #: Per cell entry: set, first row in :attr:`rowidx`, number of rows, first row in
    #: :attr:`csub` (``CSUB_NONE``: none), and the modelled cycles, rows and multiply-adds of
    #: its control search (the last three are not stored in the C).
    entries: list[list[int]]
    #: The rows to test per entry (positions in :attr:`rows`).
    rowidx: list[int]
    #: Per R_k entry, the target pieces that f(cell, U) can meet: ``flags | piece``, first
    #: and count in :attr:`crowidx`; a union entry ends with ``CSUB_TERMS | CSUB_LAST``, the
    #: target's position in :attr:`zgrid` and 0 (see ``CSUB_*``).
    csub: list[list[int]]
    #: The control rows that can bind (positions in :attr:`crows`).
    crowidx: list[int]
    #: Per grid cell its boundary terms (a segment, or ``n_seg`` + a vertex), then its pairs
    #: (``a << 8 | b``, positions in the cell's terms).
    termidx: list[int]
    #: The most target pieces, control rows, boundary terms of a grid cell and candidates of
    #: one control search (the sizes of the C's stack arrays).
    max_pieces: int
    max_kept: int
    max_terms: int
    max_cand: int
    #: The classification margin (``NAVREACH_CLASS_MARGIN``, state units).
    eps_class: float
    #: The largest Delta_k, and Delta_k per k (z units).
    eps_ctrl: float
    delta: list[float]
    #: The bound on the float error of a margin of the union search (0 without one).
    eps_union: float
    #: The bound on the float error of an evaluated margin (``NAVREACH_MARGIN_ERR``).
    eps_margin: float
    #: The tie tolerance and the bound on the margin shortfall against query's choice.
    tie_tol: float
    choice_tol: float

    @property
    def wide_entries(self) -> bool:
        """Whether a cell entry needs 16 bits for its set number or its count of rows.

        The C packs an entry's set and count into one 16-bit word (``set << 8 | count``)
        when both fit in 8 bits, as for every one-obstacle export; otherwise (a stage of a
        course with more than 253 sets, a cell testing more than 255 rows) each has a
        16-bit word of its own: the tables are typed by need.
        """
        return self.K + 2 > 255 or max((e[2] for e in self.entries), default=0) > 255

    @property
    def entry_words(self) -> int:
        """The 16-bit words of one cell entry in the C (:attr:`wide_entries`)."""
        return 4 if self.wide_entries else 3

    def leaves(self) -> Iterator[list[list[int]]]:
        """The entries of each cell of the tree that is not split, cell by cell."""
        for first, count in self.nodes:
            if count != SPLIT:
                yield self.entries[first:first + count]


def build_tables(result: ReachResult, precision: str = "float", grid: int = GRID, maps: Sequence[AffineSystem] | None = None) -> FirmwareTables:
    """The tables of the export of *result* as plain Python numbers.

    Rows, pieces and sets as stored, the boundary of every target with several pieces, and
    the grid index over D's box: for each cell the sequence of tests the firmware makes
    there (see the module docstring).

    Parameters
    ----------
    result
        A reach result with planar states and one control.
    precision
        The arithmetic of the C, ``"float"`` or ``"double"``: the rounding of the stored
        numbers and the margins depend on it.
    grid
        Cells per axis of the index's top level over D's box.
    maps
        Per k = 1 .. K, the map whose next state must lie in ``targets[k-1]``, when it is
        not the result's own (the sets of an apex-height mode aim at other apex heights,
        :mod:`navreach.firmware.heights`); only for targets of one piece each.

    Returns
    -------
    FirmwareTables
        Every table and bound of the export.

    Raises
    ------
    FirmwareError
        For a result that is not planar with one control, or another precision, or
        *maps* with a target of several pieces.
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
    if maps is not None and (len(maps) != K or any(len(result.targets[k].pieces) > 1 for k in range(K))):
        raise FirmwareError("per-set maps need one map and a target of at most one piece per set")
    for k in range(1, K + 1):
        first = len(cpieces)
        scaled = []
        Ak, Bk, ck = (A, B, c) if maps is None else (maps[k - 1].A.astype(np.float64), maps[k - 1].B.astype(np.float64)[:, 0], maps[k - 1].c.astype(np.float64))
        for p in result.targets[k - 1].pieces:
            part = []
            for a, b in zip(p.A.astype(np.float64), p.b.astype(np.float64)):
                w = 1.0 / float(np.linalg.norm(a * metric))
                part.append((w * (a @ Ak), w * float(a @ Bk), w * float(b - a @ ck)))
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
        rows_z = [unit_rows(p.A, p.b, metric) for p in result.targets[k - 1].pieces]
        rel = _Relevance(S, V, box, rows_z)
        # The resolution whose worst path is cheapest (the coarsest of equal ones).
        best = None
        for cells in ZGRID_CHOICES:
            grid_k = _zgrid_cells(rel, box, cells, precision, s0, n_seg + v0)
            line_cost = _line_bound(grid_k["costs"], grid_k["o"], grid_k["hz"], wz, length)
            if best is not None and line_cost >= best[0]:
                break  # finer grids only get dearer from here
            best = (line_cost, grid_k)
        assert best is not None  # the first grid is always kept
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
    # The rows of the pieces, without the last (``never``, stored but not tested in cells).
    tested = R_arr[: len(row_tol)]
    neg_a, tol_arr = -tested[:, :2], np.array(row_tol, dtype=np.float64)
    abs_a = np.abs(neg_a)
    C_arr = np.array(crows, dtype=np.float64).reshape(-1, 4)
    store: dict[str, Any] = {"rowidx": [], "csub": [], "crowidx": [], "seen": {}}
    stats = {"max_kept": 1, "max_terms": max_terms, "max_cand": 1, "max_pieces": 1}

    def intern(key: str, seq: list) -> int:
        tag = (key, tuple(map(tuple, seq)) if key == "csub" else tuple(seq))
        hit = store["seen"].get(tag)
        if hit is None:
            hit = len(store[key])
            store[key].extend(seq)
            store["seen"][tag] = hit
        return hit

    def control_list(k: int, center: np.ndarray, half: np.ndarray) -> tuple[list[list[int]], int, tuple[int, int]]:
        """The csub rows of an R_k entry, and its modelled cycles, rows and multiply-adds."""
        subs = _control_subsets(k, center, half, uc, uh, csets, cpieces, C_arr, crow_err)
        if k not in zcost:
            seq = [[pc, intern("crowidx", kept), len(kept)] for pc, kept in subs]
            if seq:
                seq[-1][0] |= CSUB_LAST
            n = sum(len(kept) for _, kept in subs)
            stats["max_kept"] = max(stats["max_kept"], n)
            cycles, n_rows, n_macs = concave_cost(n)
            return seq, cycles, (n_rows, n_macs)
        zi, o, hz, n, costs, crosses, sizes, path, line_cost, line_cross = zcost[k]
        # The reach of the cell in z: the cells of the target's grid it meets bound the
        # path's cost by the sum of its `path` most expensive ones.
        corners = np.array([[center[0] + sx * half[0], center[1] + sy * half[1]] for sx in (-1, 1) for sy in (-1, 1)])
        Y = np.vstack([corners @ A.T + c + ulo * B, corners @ A.T + c + uhi * B]) / metric
        i0 = [int(np.clip(math.floor((Y[:, i].min() - o[i]) / hz[i]) - 1, 0, n[i] - 1)) for i in range(2)]
        i1 = [int(np.clip(math.floor((Y[:, i].max() - o[i]) / hz[i]) + 1, 0, n[i] - 1)) for i in range(2)]
        # Pieces that f(cell, U) misses (the hull of its corners' images, the rows widened
        # by their rounding) are dropped: the row-by-row test above is loose.
        H = convex_hull(np.vstack([corners @ A.T + c + ulo * B, corners @ A.T + c + uhi * B]), FLOAT, merge_tol=0.0)
        target = result.targets[k - 1].pieces
        first = csets[k - 1][0]
        subs = [(pc, kept) for pc, kept in subs if polygon_meets(H, *unit_rows(target[pc - first].A, target[pc - first].b, widen=2 * delta[k - 1] + SHARED_FACET_TOL))]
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
        cycles, c_rows, c_macs = union_cost(len(subs), n_rows, worst_cells, worst_cross, fixed, big, path)
        return seq, cycles, (c_rows, c_macs)

    def cell_entries(center: np.ndarray, half: np.ndarray) -> tuple[list[list[int]], int]:
        entries: list[list[int]] = []
        rows_cost = CYCLES_PER_CALL
        ctrl_worst = 0
        # The range of every row's slack over the cell at once, each as _extent gives it.
        mid = tested[:, 2] + (neg_a[:, 0] * center[0] + neg_a[:, 1] * center[1])
        spread = abs_a[:, 0] * half[0] + abs_a[:, 1] * half[1]
        holds = (mid - spread > tol_arr).tolist()  # the row holds in all of the cell
        fails = (mid + spread < -tol_arr).tolist()  # the row fails in all of the cell
        for s, (pfirst, pcount) in enumerate(sets):
            for pi in range(pfirst, pfirst + pcount):
                r0, n = pieces[pi]
                crossing, empty = [], False
                for j in range(r0, r0 + n):
                    if holds[j]:
                        continue
                    if fails[j]:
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
                rows_cost += entry_cost(len(crossing))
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
    return FirmwareTables(
        precision=precision, lo=lo, hi=hi, Q=Q, ulo=ulo, uhi=uhi, K=K, grid=grid, rows=rows, pieces=pieces,
        sets=sets, crows=crows, cpieces=cpieces, csets=csets, segs=segs, verts=verts, n_seg=n_seg,
        union_k=sorted(bounds), zgrid=zgrid, zdim=zdim, zcells=zcells, Az=Az.tolist(), cz=cz.tolist(),
        wz=wz.tolist(), inv=inv, nodes=nodes, entries=entries, rowidx=store["rowidx"], csub=store["csub"],
        crowidx=store["crowidx"], termidx=termidx, max_pieces=stats["max_pieces"], max_kept=stats["max_kept"],
        max_terms=stats["max_terms"], max_cand=stats["max_cand"], eps_class=eps_class, eps_ctrl=eps_ctrl,
        delta=delta, eps_union=eps_union, eps_margin=eps_margin, tie_tol=tie_tol, choice_tol=choice_tol,
    )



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
            costs[cy, cx] = zcell_cost(len(ids), len(pairs), n_lv)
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
        # _extent of each row (eta1, eta2, gamma, rho) over the box, for all rows at once.
        rows, err = C_arr[r0:r0 + n], np.asarray(crow_err[r0:r0 + n], dtype=np.float64)
        neg = -rows[:, :3]
        mid = rows[:, 3] + (neg[:, 0] * box_c[0] + neg[:, 1] * box_c[1] + neg[:, 2] * box_c[2])
        spread = np.abs(neg[:, 0]) * box_h[0] + np.abs(neg[:, 1]) * box_h[1] + np.abs(neg[:, 2]) * box_h[2]
        lo_r, hi_r = mid - spread - err, mid + spread + err
        top = hi_r.min()
        if top < 0:
            continue
        out.append((pi, [r0 + j for j in np.flatnonzero(lo_r <= top).tolist()]))
    return out

