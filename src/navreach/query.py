"""``navreach query``: the report rows for states, and reading states from CSV.

What the sets say about a state (its region, ``min J_q``, Theorem 1's relation
``U_{q,k}`` and the robust u) is decided in :mod:`navreach.control`; this module turns it
into :class:`StateReport` rows and reads the points files.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .control import REGIONS, all_controls, choose_control, classify_states, control_relation
from .errors import QueryError
from .result import ReachResult, refuse_course
from .vectors import Flaw, VectorFlaw, parse_vector

__all__ = ["StateReport", "query_states", "read_points_csv", "REGIONS"]


@dataclass(frozen=True)
class StateReport:
    """The answer for one state.

    Attributes
    ----------
    state
        The state as given.
    region
        ``outside`` (not in D), ``goal`` (in G), ``obstacle`` (in O), ``reachable`` (in
        some R_k, k >= 1) or ``lost`` (in D but in none of G, O, R_1 .. R_K).
    steps
        ``min J_q`` for reachable states, 0 in G, None otherwise.
    controls
        ``U_{q,k}`` for reachable states; all of U for goal, obstacle and lost states
        (J_q is empty, Equation 1); None outside D.  For a scalar control: sorted
        disjoint intervals ``(lo, hi)``; for a vector control: polytopes ``{"A", "b"}``.
    u
        For reachable states the robust choice of :func:`navreach.control.robust_control`
        (a float for a scalar control, a list of floats otherwise); None for the others.
    """

    state: tuple[float, ...]
    region: str
    steps: int | None
    controls: list | None
    u: Any = None

    def to_json(self) -> dict:
        """The JSON object ``navreach query`` prints."""
        u = list(self.u) if isinstance(self.u, tuple) else self.u
        return {"state": list(self.state), "region": self.region, "steps": self.steps, "controls": self.controls, "u": u}


def query_states(result: ReachResult, states: Any) -> list[StateReport]:
    """Classify each state (row of *states*) and give its control relation and robust u.

    The states are classified together (:func:`navreach.control.classify_states`); the
    relation and the robust choice are then computed for each reachable state.

    Raises
    ------
    QueryError
        When a state has the wrong number of components or a non-finite one.
    UnsupportedError
        For an obstacle course (not yet supported).
    """
    refuse_course(result, "query_states")
    rows = np.asarray(states, dtype=np.float64)
    classes = classify_states(result, rows)
    rows = rows.reshape(len(classes), result.problem.system.n)
    everything = all_controls(result)
    reports = []
    for i, q in enumerate(rows.tolist()):
        region, steps = classes[i]
        u = None
        if region == "outside":
            controls = None
        elif region == "reachable":
            assert steps is not None
            _, controls = control_relation(result, q, steps)
            if controls:
                u = choose_control(result, q, steps, controls).u
        else:
            controls = everything
        reports.append(StateReport(tuple(q), region, steps, controls, u))
    return reports


def read_points_csv(path: str | Path, state_names: Sequence[str]) -> np.ndarray:
    """States from a CSV file with a header naming the state components.

    Raises
    ------
    QueryError
        Naming the file and line when the header or a value is wrong.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise QueryError(f"{path}: cannot read points file: {exc.strerror if isinstance(exc, OSError) else exc}") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise QueryError(f"{path}: empty points file; expected a header line {','.join(state_names)}")
    header = [h.strip() for h in rows[0]]
    if header != list(state_names):
        raise QueryError(f"{path}: line 1: header must be {','.join(state_names)}; got {','.join(header)}")
    points = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue

        def bad(flaw: VectorFlaw) -> QueryError:
            if flaw.kind is Flaw.LENGTH:
                return QueryError(f"{path}: line {lineno}: expected {len(state_names)} values, got {len(row)}")
            if flaw.kind is Flaw.NOT_A_NUMBER:
                return QueryError(f"{path}: line {lineno}: not a number: {','.join(row)}")
            return QueryError(f"{path}: line {lineno}: values must be finite")

        points.append(list(parse_vector(row, len(state_names), bad, text=True)))
    return np.array(points, dtype=np.float64).reshape(-1, len(state_names))
