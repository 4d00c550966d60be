"""Runs written by ``navreach simulate -o RUN.json``, read back for the figures.

A run file is the JSON object of :meth:`navreach.simulate.Run.to_json`::

    {"policy": "navreach", "start": [x, xdot], "apex_states": [[x, xdot], ...],
     "controls": [u, ...], "outcome": "goal", "strides": 5}

with one more apex state than controls (the start first, no control at the last state).

A run file does not name the scenario it was computed for, so :func:`check_run` checks
that the run is consistent with the result it is drawn on instead: the same number of
state and control components, every control in U, and every apex state where the run's
own outcome puts it: each state before the last in D and in neither G nor O (a run stops
at the first state in G, in O or outside D), and the last state in G for ``goal``, in O
for ``obstacle``, outside D for ``outside``.  G, O and D do not depend on K, so a run is
accepted on a result of the same scenario computed with any step bound or arithmetic; a
state within ``AGREEMENT_TOL`` of a boundary counts as consistent either way.  A run from
a scenario whose sets agree on every one of its states (the gap and the ledge share their
approach, for instance) cannot be told apart, and is accepted.  Should a run file carry a
``scenario_sha256`` (or ``scenario``, the name) field, it must match the result's.

A run file may also record the apex noise it was simulated with: ``"noise"`` (the
half-widths, one per state component, as ``navreach.simulate`` takes them) and
``"seed"``; the figures then say that the run is one seeded draw of that noise.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..choices import Outcome, choice_values
from ..errors import FormatError, NavreachError
from ..result import ReachResult
from ..tolerances import AGREEMENT_TOL
from ..vectors import Flaw, VectorFlaw, parse_vector

__all__ = ["RunFile", "read_run", "parse_run", "as_run", "check_run"]

#: The outcomes a run ends with (those of navreach.simulate.OUTCOMES).
_STOPPING = {"goal", "obstacle", "outside"}
_OUTCOMES = choice_values(Outcome)


@dataclass(frozen=True)
class RunFile:
    """A closed-loop run as the figures draw it.

    Attributes
    ----------
    policy
        The policy that chose the controls.
    apex_states
        The apex states, the start first, shape ``(strides + 1, n)``.
    controls
        The control applied at each apex state but the last, shape ``(strides, m)``.
    outcome
        How the run ended (``goal``, ``obstacle``, ``lost``, ``outside``, ``max-strides``).
    source
        Where the run came from (the file name), for messages.
    scenario_sha256, scenario
        The scenario's SHA-256 and name when the file records them, else None.
    noise, seed
        The apex noise half-widths and the seed of the run when the file records them,
        else None.
    """

    policy: str
    apex_states: np.ndarray = field(repr=False)
    controls: np.ndarray = field(repr=False)
    outcome: str
    source: str = "<run>"
    scenario_sha256: str | None = None
    scenario: str | None = None
    noise: tuple[float, ...] | None = None
    seed: int | None = None

    @property
    def start(self) -> np.ndarray:
        """The start state."""
        return self.apex_states[0]

    @property
    def strides(self) -> int:
        """The number of strides (controls applied)."""
        return len(self.controls)


def read_run(path: str | os.PathLike[str]) -> RunFile:
    """Read a run file written by ``navreach simulate -o``.

    Parameters
    ----------
    path
        The JSON file.

    Raises
    ------
    FormatError
        If the file is missing or unreadable, is not JSON, or is not a run: a one-line
        message that names the file and the first problem found.
    """
    where = str(path)
    p = Path(path)
    if not p.exists():
        raise FormatError(f"{where}: no such file")
    if p.is_dir():
        raise FormatError(f"{where}: not a navreach run file (it is a folder)")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise FormatError(f"{where}: not a navreach run file (not UTF-8 text)") from None
    except OSError as exc:
        raise FormatError(f"{where}: cannot read: {exc.strerror or exc}") from exc
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(f"{where}: not a navreach run file (not JSON: {exc.msg} at line {exc.lineno})") from None
    return parse_run(data, where)


def parse_run(data: Any, where: str = "<run>") -> RunFile:
    """Validate the JSON object *data* of a run (see the module docstring).

    Raises
    ------
    FormatError
        For a missing key or a value of the wrong shape; the message names *where*.
    """

    def bad(problem: str) -> FormatError:
        return FormatError(f"{where}: not a navreach run file ({problem})")

    if not isinstance(data, dict):
        raise bad("expected a JSON object")
    missing = [key for key in ("policy", "start", "apex_states", "controls", "outcome") if key not in data]
    if missing:
        raise bad("missing " + ", ".join(repr(key) for key in missing))
    policy, outcome = data["policy"], data["outcome"]
    if not isinstance(policy, str) or not policy:
        raise bad("'policy' must be a non-empty string")
    if outcome not in _OUTCOMES:
        raise bad(f"'outcome' must be one of {', '.join(_OUTCOMES)}; got {outcome!r}")
    start = _numbers(data["start"], "'start'", bad)
    states = data["apex_states"]
    if not isinstance(states, list) or not states:
        raise bad("'apex_states' must be a non-empty list of states")
    rows = [_numbers(q, f"'apex_states'[{i}]", bad) for i, q in enumerate(states)]
    if any(len(q) != len(start) for q in rows):
        raise bad(f"every apex state must have {len(start)} components, as 'start' has")
    if rows[0] != start:
        raise bad("'start' is not the first apex state")
    controls = data["controls"]
    if not isinstance(controls, list) or len(controls) != len(rows) - 1:
        raise bad(f"'controls' must be a list of {len(rows) - 1} controls, one per apex state but the last")
    us = [[u] if _is_number(u) else u for u in controls]
    us = [_numbers(u, f"'controls'[{i}]", bad) for i, u in enumerate(us)]
    if us and any(len(u) != len(us[0]) for u in us):
        raise bad("every control must have the same number of components")
    strides = data.get("strides", len(us))
    if not isinstance(strides, int) or isinstance(strides, bool) or strides != len(us):
        raise bad(f"'strides' must be the number of controls, {len(us)}")
    extra = {}
    for key in ("scenario_sha256", "scenario"):
        value = data.get(key)
        if value is not None and not isinstance(value, str):
            raise bad(f"{key!r} must be a string")
        extra[key] = value
    noise = data.get("noise")
    if noise is not None:
        values = _numbers(noise, "'noise'", bad)
        if len(values) != len(start) or min(values) < 0:
            raise bad(f"'noise' must hold {len(start)} half-widths >= 0, one per state component")
        extra["noise"] = tuple(values)
    seed = data.get("seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or seed < 0):
        raise bad("'seed' must be an integer >= 0")
    extra["seed"] = seed
    m = len(us[0]) if us else 0
    return RunFile(
        policy,
        np.array(rows, dtype=np.float64).reshape(len(rows), len(start)),
        np.array(us, dtype=np.float64).reshape(len(us), m),
        outcome,
        where,
        **extra,
    )


def as_run(run: Any) -> RunFile:
    """A :class:`RunFile` from a run file path, a :class:`navreach.simulate.Run`, a JSON
    object or a :class:`RunFile` (returned as it is)."""
    if isinstance(run, RunFile):
        return run
    if isinstance(run, (str, os.PathLike)):
        return read_run(run)
    if hasattr(run, "to_json"):
        return parse_run(run.to_json(), f"<{getattr(run, 'policy', 'run')} run>")
    return parse_run(run)


def checked_runs(result: ReachResult, runs: Any) -> list[RunFile]:
    """Each of *runs* read (:func:`as_run`) and checked against *result* (:func:`check_run`)."""
    plotted = [as_run(r) for r in runs]
    for run in plotted:
        check_run(result, run)
    return plotted


def check_run(result: ReachResult, run: RunFile) -> None:
    """Check that *run* can be a run of *result*'s scenario (see the module docstring).

    Raises
    ------
    NavreachError
        Naming the run's file and the first inconsistency found.
    """
    sc = result.scenario
    pb = result.problem
    where = run.source
    other = f"{where}: not a run of scenario {sc.name!r}"
    if run.scenario_sha256 is not None and run.scenario_sha256 != sc.sha256:
        raise NavreachError(f"{other}: it records scenario SHA-256 {run.scenario_sha256[:12]}..., this result {sc.sha256[:12]}...")
    if run.scenario is not None and run.scenario != sc.name:
        raise NavreachError(f"{other}: it records scenario {run.scenario!r}")
    n, m = pb.system.n, pb.system.m
    if run.apex_states.shape[1] != n:
        raise NavreachError(f"{other}: its states have {run.apex_states.shape[1]} components, this scenario's {n} ({' '.join(sc.state_names)})")
    if run.strides and run.controls.shape[1] != m:
        raise NavreachError(f"{other}: its controls have {run.controls.shape[1]} components, this scenario's {m}")
    if run.strides:
        outside_u = _violation([pb.controls], run.controls) > AGREEMENT_TOL
        if outside_u.any():
            i = int(np.flatnonzero(outside_u)[0])
            raise NavreachError(f"{other}: its control {_show(run.controls[i])} at stride {i} is outside U")
    X = run.apex_states
    in_D = _violation([pb.domain], X)
    in_G = _violation(pb.goal.pieces, X)
    in_O = _violation(pb.obstacle.pieces, X)
    inside, out = -AGREEMENT_TOL, AGREEMENT_TOL
    last = len(X) - 1
    names = sc.state_names
    for i in range(len(X)):
        ends = run.outcome if i == last else None
        if ends == "outside":
            wrong = "it ends outside D, but its last state is inside D" if in_D[i] < inside else None
        elif in_D[i] > out:
            wrong = f"its state {_state(X[i], names)} at stride {i} is outside D"
        elif ends == "goal":
            wrong = f"it ends in G, but its last state {_state(X[i], names)} is not in G" if in_G[i] > out else None
        elif in_G[i] < inside:
            wrong = f"its state {_state(X[i], names)} at stride {i} is in G, where the run would have stopped"
        elif ends == "obstacle":
            wrong = f"it ends in O, but its last state {_state(X[i], names)} is not in O" if in_O[i] > out else None
        elif in_O[i] < inside:
            wrong = f"its state {_state(X[i], names)} at stride {i} is in O, where the run would have stopped"
        else:
            wrong = None
        if wrong:
            raise NavreachError(f"{other}: {wrong}")


def _violation(pieces: Sequence[Any], X: np.ndarray) -> np.ndarray:
    """Per row of *X*: the least, over *pieces*, of the largest facet violation.

    For a piece ``A x <= b`` with unit-norm rows, ``max_i (A_i x - b_i)`` is negative
    inside (minus the distance to the nearest facet line) and positive outside (at most
    the distance to the piece).  +inf for no pieces.
    """
    best = np.full(len(X), np.inf)
    for p in pieces:
        A = np.asarray(p.A).astype(np.float64)
        b = np.asarray(p.b).astype(np.float64)
        norms = np.linalg.norm(A, axis=1)
        norms[norms == 0] = 1.0
        value = ((X @ A.T - b) / norms).max(axis=1) if len(A) else np.full(len(X), -np.inf)
        best = np.minimum(best, value)
    return best


def _numbers(value: Any, key: str, bad: Any) -> list[float]:
    def error(flaw: VectorFlaw) -> FormatError:
        return bad(f"{key} must hold finite numbers" if flaw.kind is Flaw.NOT_FINITE else f"{key} must be a non-empty list of numbers")

    return list(parse_vector(value, None, error))


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _show(u: np.ndarray) -> str:
    return f"{u[0]:g}" if len(u) == 1 else "(" + ", ".join(f"{v:g}" for v in u) + ")"


def _state(q: np.ndarray, names: Sequence[str]) -> str:
    return "(" + ", ".join(f"{name}={v:.4g}" for name, v in zip(names, q)) + ")"
