"""The cycle model of the export: what a call of the generated controller costs, estimated.

The numbers are for a Cortex-M4F at 72 MHz with the tables in flash behind 2 wait states
(3 cycles a load; FPU operations 1-3 cycles, a division 14).  They are an estimate, not a
measurement (QEMU does not model the M4's timing).  The emitter uses the model twice: while
it builds the tables (:func:`navreach.firmware.tables.build_tables` splits a cell of the
index while its estimated worst case is above :data:`TARGET_CYCLES`) and for the report
(:func:`build_report`: the table size, the worst case over all cells, the stack bound).
``docs/firmware.md`` has the same numbers in a table.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..result import ReachResult

if TYPE_CHECKING:
    from .tables import FirmwareTables

__all__ = ["CLOCK_HZ", "build_report", "concave_cost", "entry_cost", "union_cost", "zcell_cost"]

# The bounds on the work of one call that the model counts.
#: Evaluation passes of the concave search (bracketed Newton steps; see docs/firmware.md).
MAX_ITER = 4
#: A cell whose estimated worst case is above this many cycles is split (up to MAX_DEPTH
#: times); a call descends at most MAX_DEPTH levels of the cell tree.
TARGET_CYCLES = 2700
MAX_DEPTH = 5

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
#: cycles a course export adds to its stage's call (checks of the stage and the outputs,
#: the switch, two table loads at 3 cycles that map the stage's set to k and next stage).
CYCLES_PER_STAGE_CALL = 30
#: cycles an export of a course with apex heights adds instead: the same, and a second
#: index checked, the mode's number ``stage * heights + h`` formed, the next mode split
#: into stage and height (a shift and a mask) and one more output stored.
CYCLES_PER_PAIR_CALL = 38
CLOCK_HZ = 72e6
#: Bytes of a ``static const`` index (``unsigned short``) and of a real per precision.
INDEX_BYTES = 2
REAL_BYTES = {"float": 4, "double": 8}
#: Microseconds per second, for the report's time.
MICROSECONDS_PER_SECOND = 1e6


def entry_cost(rows: int) -> int:
    """The cycle model of one entry of a cell that tests *rows* classification rows."""
    return CYCLES_PER_ENTRY + CYCLES_PER_ROW * rows


def concave_cost(n: int) -> tuple[int, int, int]:
    """The cycle model of one concave search over *n* rows: cycles, rows and multiply-adds."""
    if n == 0:
        cycles = 0
    else:
        cycles = CYCLES_PER_PIECE + n * (CYCLES_PER_ALPHA_ROW + MAX_ITER * CYCLES_PER_SEARCH_ROW + CYCLES_PER_TIE_ROW)
    return cycles, n * (MAX_ITER + 2), n * (MAX_ITER + 4)


def zcell_cost(terms: int, pairs: int, line_vertex: int) -> int:
    """The cycle model of one cell of a union target's grid on the path (see the report):
    the step to it, its terms set up, and every crossing of a listed pair a candidate."""
    cand = pairs + line_vertex
    return (
        CYCLES_PER_ZSTEP + terms * CYCLES_PER_TERM_SETUP
        + cand * (CYCLES_PER_CANDIDATE + terms * CYCLES_PER_TERM_EVAL + CYCLES_PER_SQRT)
        + line_vertex * CYCLES_PER_SQRT  # the discriminant of a line-vertex crossing
    )


def union_cost(pieces: int, rows: int, cells: float, crossings: int, fixed: int, terms: int, path: int) -> tuple[int, int, int]:
    """The cycle model of one union search: cycles, rows and multiply-adds.

    Parameters
    ----------
    pieces, rows
        The target's pieces searched and their control rows (each gives a relation interval).
    cells
        The modelled cycles of the most costly run of the target's grid cells on the path
        (a sum of :func:`zcell_cost`).
    crossings
        The crossings of listed pairs on that run, every one counted as a candidate.
    fixed
        The other candidates: the ends of the pieces' intervals and the control closest to 0.
    terms
        The most boundary terms of a grid cell the path can enter.
    path
        The most grid cells the path can enter.
    """
    cycles = (
        pieces * CYCLES_PER_PIECE + rows * (CYCLES_PER_ALPHA_ROW + CYCLES_PER_INTERVAL_ROW) + int(cells)
        + fixed * (CYCLES_PER_CANDIDATE + terms * CYCLES_PER_TERM_EVAL + CYCLES_PER_SQRT) + (crossings + fixed) * CYCLES_PER_PICK
    )
    evals = (crossings + fixed) * terms
    return cycles, rows + evals, 2 * rows + 2 * evals + 4 * path * terms


def _disturbance_vertices(result: ReachResult) -> list[list[float]] | None:
    """The vertices of W for a robust result (sorted, as floats), None for a nominal one."""
    W = result.problem.disturbance
    if W is None:
        return None
    return sorted([float(v) for v in row] for row in W.vertices)


def build_report(result: ReachResult, t: FirmwareTables, prefix: str) -> dict:
    """The report of an export (``<prefix>_report.json``) from its tables.

    Parameters
    ----------
    result
        The exported result (for the scenario's name and the disturbance).
    t
        Its tables, from :func:`navreach.firmware.tables.build_tables`.
    prefix
        The prefix of the C symbols.

    Returns
    -------
    dict
        The table size in bytes, the worst case over all cells of the index of the rows
        evaluated, multiply-adds and cycles per call (classification up to the cell's last
        entry plus the control search of its most expensive R_k entry) and the time at
        :data:`CLOCK_HZ`, the margins and tolerances, the targets that take the union
        search, the stack bound and the cycle model itself.
    """
    real = REAL_BYTES[t.precision]
    shorts = 2 * len(t.nodes) + t.entry_words * len(t.entries) + 3 * len(t.csub) + len(t.rowidx) + len(t.crowidx)
    reals = len(t.rows) * 3 + len(t.crows) * 4
    if t.segs:
        shorts += len(t.termidx) + 3 * len(t.zdim) + 3 * len(t.zcells)
        reals += len(t.segs) * 5 + len(t.verts) * 2 + len(t.zgrid) * 6
    table_bytes = reals * real + INDEX_BYTES * shorts
    worst = (0, 0, 0)
    for leaf in t.leaves():
        rows, macs = 0, 0
        cycles = CYCLES_PER_CALL + MAX_DEPTH * CYCLES_PER_LEVEL
        ctrl = (0, 0, 0)
        for _, _, rcount, _, c_cycles, c_rows, c_macs in leaf:
            rows += rcount
            macs += 2 * rcount
            cycles += entry_cost(rcount)
            ctrl = max(ctrl, (c_cycles, c_rows, c_macs))
        # Classification stops at the first hit, and the control search runs once.
        worst = max(worst, (cycles + ctrl[0], rows + ctrl[1], macs + ctrl[2]))
    cycles, rows, macs = worst
    # concave: 2 reals a row; union: a term is 6 reals and an int, a candidate 2 reals and a
    # byte, a piece 2 reals.
    union_stack = real * (6 * t.max_terms + 2 * t.max_cand + 2 * t.max_pieces) + 4 * t.max_terms + t.max_cand if t.segs else 0
    stack = max(real * 2 * max(t.max_kept, 2), union_stack)
    return {
        "scenario": result.scenario.name, "prefix": prefix, "precision": t.precision, "K": t.K,
        "grid": t.grid, "table_bytes": table_bytes, "worst_rows": rows, "worst_multiply_adds": macs,
        "worst_cycles": cycles, "worst_microseconds": cycles / CLOCK_HZ * MICROSECONDS_PER_SECOND,
        "class_margin": t.eps_class, "control_margin": t.eps_ctrl + t.eps_margin,
        "margin_error": t.eps_margin, "tie_tol": t.tie_tol, "choice_tol": t.choice_tol,
        "union_targets": [k - 1 for k in t.union_k], "max_candidates": t.max_cand if t.segs else 0,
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

