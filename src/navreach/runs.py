"""Closed-loop runs and Monte Carlo summaries: what they hold and their JSON files.

:func:`navreach.simulate` makes a :class:`Run` and :func:`navreach.simulate_trials` a
:class:`TrialSummary`; this module owns both types, writes them (:func:`write_run`,
:func:`write_summary`), reads a run file back (:func:`read_run`, :func:`parse_run`) and
checks a run against the result it is drawn on (:func:`check_run`).  It imports neither
matplotlib nor h5py.  ``docs/run-format.md`` specifies the files.

A run file is one JSON object.  Format 5 (:data:`RUN_FORMAT`, written since runs went
through courses with apex heights)::

    {"format": 5, "policy": "navreach", "start": [x, xdot],
     "apex_states": [[x, xdot], ...], "controls": [u, ...], "outcome": "goal",
     "strides": 5, "scenario": "gap", "scenario_sha256": "...", "noise": null,
     "noise_mode": "uniform", "seed": 0, "trial": null,
     "stages": [0, 0, ...], "hit": null, "heights": null,
     "regions": ["reachable", ..., "goal"]}

``stages`` has the stage of each apex state (all 0 for one obstacle) and ``hit`` the name
of the obstacle a course run ended on (outcome ``obstacle``), else null.  ``heights`` has
the apex height (m) of each apex state of a run with apex-height modes (in a course too:
then each apex state has both its stage and its height, the mode (stage, height)), null
for a run of one apex height.  ``regions`` has the region each apex state was classified
in while simulating (a run that stops in a deadlock state of a course ends ``lost`` with
the last region ``deadlock``), null where not known (a run read from an older file).
Format 4 is the same object without ``regions``, format 3 also without ``heights``,
format 2 also without ``stages`` and ``hit``, format 1 without ``format`` and with the
first six keys only (those of a run file written before), optionally with ``noise``
(half-widths) and ``seed``, or ``scenario`` and ``scenario_sha256``; all are still read
(formats 1 and 2 as runs of stage 0, formats 1 to 3 as runs of one apex height, formats
1 to 4 without regions).  A run read from a file has no steps to go or margins (those
fields of its :class:`Stride` records are None), and regions only from format 5 on.

A run that records ``scenario_sha256`` is of the scenario file with that SHA-256, and
:func:`check_run` compares the hash with the result's.  A format-1 run without it does
not say which scenario it belongs to, so it is checked for consistency with the result
instead: the same number of state and control components, every control in U, and
every apex state where the run's own outcome puts it (each state before the last in D
and in neither G nor O, the last in G for ``goal``, in O for ``obstacle``, outside D for
``outside``).  G, O and D do not depend on K, so such a run is accepted on a result of
the same scenario computed with any step bound or arithmetic; a state within
``AGREEMENT_TOL`` of a boundary counts as consistent either way, and a run of a scenario
whose sets agree on every one of its states cannot be told apart.
"""

from __future__ import annotations

import json
import os
import re
import reprlib
import stat
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .choices import NoiseMode, Outcome, Region, choice_values
from .errors import FormatError, NavreachError
from .files import atomic_output
from .geometry.planar import unit_rows
from .problem import CourseHeightProblem, CourseProblem, HeightProblem, NavigationProblem
from .result import CourseHeightResult, CourseResult, HeightResult, ReachResult
from .tolerances import AGREEMENT_TOL
from .vectors import Flaw, VectorFlaw, parse_vector

__all__ = [
    "Run",
    "RunFile",
    "Stride",
    "TrialSummary",
    "RUN_FORMAT",
    "SUMMARY_FORMAT",
    "MAX_RUN_BYTES",
    "write_run",
    "write_summary",
    "read_run",
    "parse_run",
    "as_run",
    "check_run",
    "checked_runs",
]

#: The run file format :func:`write_run` writes (1 is the unversioned file of before; 3
#: added the stages of a course run, 4 the apex heights of a run with apex-height modes,
#: 5 the region of every apex state, for courses with apex heights).
RUN_FORMAT = 5

#: The trial summary format :func:`write_summary` writes (1 is the unversioned file of
#: before; 3 added the start's stage and the obstacles hit in a course, 4 the start's
#: apex height).
SUMMARY_FORMAT = 4

#: The largest run file :func:`read_run` reads, in bytes (64 MiB: a run of a million
#: strides is about 60 MB).  A larger file is refused before it is read.
MAX_RUN_BYTES = 64 * 1024 * 1024

#: The outcomes and noise modes a run may record (those of :mod:`navreach.choices`).
_OUTCOMES = choice_values(Outcome)
_NOISE_MODES = choice_values(NoiseMode)

#: The regions a run may record for its apex states (those of :mod:`navreach.choices`).
_REGIONS = choice_values(Region)

#: The regions where every run stops: its last apex state's region is the outcome.
_STOPPING = ("goal", "obstacle", "outside")

#: The keys every run file has (format 1 and 2); ``strides`` may be left out.
_RUN_KEYS = ("policy", "start", "apex_states", "controls", "outcome")

#: A scenario's SHA-256 as :class:`navreach.scenario.Scenario` records it.
_SHA256 = re.compile(r"[0-9a-f]{64}")

#: Values quoted in messages are cut short (a file may hold anything).
_QUOTE = reprlib.Repr()
_QUOTE.maxstring = _QUOTE.maxother = 40


@dataclass(frozen=True)
class Stride:
    """One apex state of a run and what the policy did there.

    Attributes
    ----------
    index
        The stride number, 0 for the start state.
    state
        The apex state.
    region
        Its region (see :data:`navreach.control.REGIONS`); None for a run read from a file.
    steps
        ``min J_q`` (0 in G, None where it is not defined or for a run read from a file).
    u
        The control applied from this state (None at the last state of the run): a
        number for a scalar control, a tuple for a vector control.
    margin
        For policy ``navreach``: the margin of the chosen u (see
        :class:`~navreach.control.ControlChoice`); None otherwise and for a run read
        from a file.
    stage
        The stage of the state in an obstacle course (0 for one obstacle).  For a course,
        *steps* counts the strides to the end of the whole course.
    height
        The apex height of the state (m) in a run with apex-height modes (then *u* is
        applied with the stride to the next state's height, and *steps* and *region* are
        those of the state at this height); None for one apex height.
    """

    index: int
    state: tuple[float, ...]
    region: str | None
    steps: int | None
    u: Any = None
    margin: float | None = None
    stage: int = 0
    height: float | None = None


@dataclass(frozen=True)
class Run:
    """A closed-loop run: made by :func:`navreach.simulate`, or read from a run file.

    Attributes
    ----------
    policy
        The policy that chose u.
    start
        The start state.
    records
        Every apex state visited, the start included, with its region and control.
    outcome
        One of :data:`navreach.simulate.OUTCOMES`.
    scenario, scenario_sha256
        The name and the SHA-256 of the scenario file of the result the run was made
        on; None when not recorded (a format-1 file).
    noise
        The noise set added to each apex state, as :func:`navreach.simulate` took it:
        half-widths, ``"W"`` (the scenario's disturbance set) or None.
    noise_mode
        How the noise was drawn (one of :data:`navreach.simulate.NOISE_MODES`); None
        when not recorded.
    seed, trial
        The seed of the run's generator, and the trial index when the run is trial
        ``trial`` of :func:`navreach.simulate_trials` (its generator is then that of
        ``trial_seed(seed, trial)``); None when not recorded.
    source
        Where the run was read from (the file name), for messages; None for a run made
        in memory.  Not compared.
    hit
        The name of the obstacle of a course that the run ended on (outcome
        ``obstacle``: the next obstacle's set, or falling back into the one just
        crossed); None otherwise and for one obstacle.
    """

    policy: str
    start: tuple[float, ...]
    records: tuple[Stride, ...]
    outcome: str
    scenario: str | None = None
    scenario_sha256: str | None = None
    noise: tuple[float, ...] | str | None = None
    noise_mode: str | None = None
    seed: int | None = None
    trial: int | None = None
    source: str | None = field(default=None, compare=False)
    hit: str | None = None

    @property
    def apex_states(self) -> list[list[float]]:
        """The apex states, the start first (one more than there are controls)."""
        return [list(s.state) for s in self.records]

    @property
    def controls(self) -> list[Any]:
        """The control applied at each stride."""
        return [s.u for s in self.records[:-1]]

    @property
    def regions(self) -> list[str | None]:
        """The region of each apex state."""
        return [s.region for s in self.records]

    @property
    def stages(self) -> list[int]:
        """The stage of each apex state (all 0 for one obstacle)."""
        return [s.stage for s in self.records]

    @property
    def heights(self) -> list[float] | None:
        """The apex height (m) of each apex state of a run with apex-height modes; None
        for a run of one apex height."""
        heights = [s.height for s in self.records]
        if any(y is None for y in heights):
            return None
        return [float(y) for y in heights if y is not None]

    @property
    def known_regions(self) -> list[str] | None:
        """The region of every apex state, or None when one is not known (a run read from
        a file of format 4 or older)."""
        regions = self.regions
        if any(r is None for r in regions):
            return None
        return [str(r) for r in regions]

    @property
    def steps_to_go(self) -> list[int | None]:
        """``min J_q`` of each apex state."""
        return [s.steps for s in self.records]

    @property
    def strides(self) -> int:
        """The number of strides taken (controls applied)."""
        return len(self.records) - 1

    @property
    def apex_array(self) -> np.ndarray:
        """The apex states as floats, shape ``(strides + 1, n)``."""
        return np.array(self.apex_states, dtype=np.float64).reshape(len(self.records), len(self.start))

    @property
    def control_array(self) -> np.ndarray:
        """The controls as floats, shape ``(strides, m)`` (``(0, 0)`` without strides)."""
        rows = [np.atleast_1d(np.asarray(u, dtype=np.float64)) for u in self.controls]
        return np.array(rows, dtype=np.float64).reshape(len(rows), len(rows[0]) if rows else 0)

    def to_json(self) -> dict:
        """The run as the JSON object of a format-5 run file (see the module docstring).

        >>> run = Run("max-accel", (0.0, 0.5), (Stride(0, (0.0, 0.5), "reachable", 1, 0.5), Stride(1, (0.5, 0.5), "goal", 0)), "goal")
        >>> run.to_json()["controls"], run.to_json()["format"], run.to_json()["stages"], run.to_json()["heights"]
        ([0.5], 5, [0, 0], None)
        >>> run.to_json()["regions"]
        ['reachable', 'goal']
        """
        return {
            "format": RUN_FORMAT,
            "policy": self.policy,
            "start": list(self.start),
            "apex_states": self.apex_states,
            "controls": [list(u) if isinstance(u, tuple) else u for u in self.controls],
            "outcome": self.outcome,
            "strides": self.strides,
            "scenario": self.scenario,
            "scenario_sha256": self.scenario_sha256,
            "noise": list(self.noise) if isinstance(self.noise, tuple) else self.noise,
            "noise_mode": self.noise_mode,
            "seed": self.seed,
            "trial": self.trial,
            "stages": self.stages,
            "hit": self.hit,
            "heights": self.heights,
            "regions": self.known_regions,
        }


#: The name :mod:`navreach.plotting` gave a run read from a file; it is a :class:`Run`.
RunFile = Run


@dataclass(frozen=True)
class TrialSummary:
    """What N closed-loop runs from one start did (see :func:`navreach.simulate_trials`).

    Attributes
    ----------
    policy
        The policy that chose u.
    sets
        ``"robust"`` (the result holds the robust sets C_k) or ``"nominal"``.
    start
        The start state of every run.
    steps
        The stride limit of each run.
    noise
        The noise set: its half-widths, ``"W"`` (the scenario's disturbance set), or None.
    noise_mode
        One of :data:`navreach.simulate.NOISE_MODES`.
    seed
        The seed the trials' generators are spawned from.
    outcomes
        The outcome of each trial, trial 0 first.
    strides
        The strides each trial took.
    worst_margin
        The smallest margin of the ``navreach`` choice over every stride of every trial;
        None for the other policies, and when no trial took a stride.
    scenario, scenario_sha256
        The name and the SHA-256 of the scenario file of the result.
    hits
        For each trial the obstacle of a course it ended on (see :attr:`Run.hit`), or
        None; empty when not known.
    start_stage
        The stage of the start state (0 for one obstacle).
    start_height
        The apex height of the start state (m) with apex-height modes; None for one apex
        height.
    """

    policy: str
    sets: str
    start: tuple[float, ...]
    steps: int
    noise: tuple[float, ...] | str | None
    noise_mode: str
    seed: int
    outcomes: tuple[str, ...]
    strides: tuple[int, ...]
    worst_margin: float | None
    scenario: str | None = None
    scenario_sha256: str | None = None
    hits: tuple[str | None, ...] = ()
    start_stage: int = 0
    start_height: float | None = None

    @property
    def trials(self) -> int:
        """The number of runs."""
        return len(self.outcomes)

    @property
    def counts(self) -> dict[str, int]:
        """How many trials ended with each outcome, every outcome included."""
        return {name: self.outcomes.count(name) for name in _OUTCOMES}

    @property
    def hit_counts(self) -> dict[str, int]:
        """How many trials ended on each obstacle of a course, by name (in order of first hit)."""
        names = [h for h in self.hits if h is not None]
        return {name: names.count(name) for name in dict.fromkeys(names)}

    @property
    def success_rate(self) -> float:
        """The fraction of the trials that reached G."""
        return self.counts["goal"] / self.trials

    @property
    def goal_strides(self) -> list[int]:
        """The strides of each trial that reached G, in trial order."""
        return [s for o, s in zip(self.outcomes, self.strides) if o == "goal"]

    @property
    def stride_range(self) -> tuple[int, float, int] | None:
        """``(min, median, max)`` strides of the trials that reached G; None when none did."""
        used = self.goal_strides
        if not used:
            return None
        return min(used), float(np.median(used)), max(used)

    @property
    def stride_histogram(self) -> list[tuple[int, int]]:
        """``(strides, trials)`` for the successful trials, by increasing strides."""
        used = self.goal_strides
        return [(s, used.count(s)) for s in sorted(set(used))]

    def to_json(self) -> dict:
        """The summary as JSON-ready data (see ``docs/run-format.md``).

        ``{"format", "trials", "policy", "sets", "start", "steps", "noise", "noise_mode",
        "seed", "outcomes", "success_rate", "strides", "worst_margin", "scenario",
        "scenario_sha256", "start_stage", "hits", "start_height"}``: ``format`` is
        :data:`SUMMARY_FORMAT`; ``outcomes`` maps every outcome to its count; ``strides``
        has the ``min``, ``median`` and ``max`` strides of the successful trials (None
        when there is none) and their ``histogram`` as ``[strides, trials]`` pairs;
        ``hits`` maps each obstacle of a course that trials ended on to their count (empty
        for one obstacle); ``start_height`` is the start's apex height with apex-height
        modes (None for one apex height).
        """
        low, median, high = self.stride_range or (None, None, None)
        return {
            "format": SUMMARY_FORMAT,
            "trials": self.trials,
            "policy": self.policy,
            "sets": self.sets,
            "start": list(self.start),
            "steps": self.steps,
            "noise": list(self.noise) if isinstance(self.noise, tuple) else self.noise,
            "noise_mode": self.noise_mode,
            "seed": self.seed,
            "outcomes": self.counts,
            "success_rate": self.success_rate,
            "strides": {
                "min": low,
                "median": median,
                "max": high,
                "histogram": [list(pair) for pair in self.stride_histogram],
            },
            "worst_margin": self.worst_margin,
            "scenario": self.scenario,
            "scenario_sha256": self.scenario_sha256,
            "start_stage": self.start_stage,
            "hits": self.hit_counts,
            "start_height": self.start_height,
        }


# --------------------------------------------------------------------------------------
# Writing


def write_run(run: Run, path: str | os.PathLike[str]) -> None:
    """Write ``run.to_json()`` to *path* as JSON, atomically.

    The text goes to a new temporary file in the same folder (mode 0o666 filtered by the
    umask, as a plain new file), which is renamed to *path* once complete: on failure no
    file appears at *path* and a file already there is left as it was.

    Raises
    ------
    NavreachError
        When a file stands where a folder of *path* should be (missing folders are made), or the file cannot be written.
    """
    _write_json(run.to_json(), path)


def write_summary(summary: TrialSummary, path: str | os.PathLike[str]) -> None:
    """Write ``summary.to_json()`` to *path* as JSON, atomically (as :func:`write_run`).

    Raises
    ------
    NavreachError
        When a file stands where a folder of *path* should be, or the file cannot be written.
    """
    _write_json(summary.to_json(), path)


def _write_json(data: dict, path: str | os.PathLike[str]) -> None:
    text = json.dumps(data, allow_nan=False) + "\n"
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


# --------------------------------------------------------------------------------------
# Reading


def read_run(path: str | os.PathLike[str]) -> Run:
    """Read a run file written by ``navreach simulate -o`` (formats 1 to 4).

    Only a regular file of at most :data:`MAX_RUN_BYTES` is read: a FIFO, a device or a
    larger file is refused before reading, so that reading always ends.

    Parameters
    ----------
    path
        The JSON file.

    Raises
    ------
    FormatError
        If the file is missing or unreadable, not a regular file, too large, not UTF-8
        JSON (nested too deeply included) or not a run: a one-line message that names
        the file and the first problem found.
    """
    where = str(path)

    def bad(problem: str) -> FormatError:
        return FormatError(f"{where}: not a navreach run file ({problem})")

    try:
        # O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer.
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise FormatError(f"{where}: no such file") from None
    except IsADirectoryError:
        raise bad("it is a folder") from None
    except OSError as exc:
        raise FormatError(f"{where}: cannot read: {exc.strerror or exc}") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise bad("it is a folder" if stat.S_ISDIR(mode) else "not a regular file: a FIFO, a device or a socket")
    with os.fdopen(fd, "rb") as f:
        try:
            raw = f.read(MAX_RUN_BYTES + 1)
        except OSError as exc:
            raise FormatError(f"{where}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_RUN_BYTES:
        raise bad(f"larger than {MAX_RUN_BYTES // 2**20} MiB")
    try:
        data = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise bad("not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise bad(f"not JSON: {exc.msg} at line {exc.lineno}") from None
    except RecursionError:
        raise bad("not JSON navreach reads: nested too deeply") from None
    except ValueError as exc:  # a number too long to convert, say
        raise bad(f"not JSON navreach reads: {_one_line(exc)}") from None
    return parse_run(data, where)


def parse_run(data: Any, where: str = "<run>") -> Run:
    """Validate the JSON object *data* of a run file (see the module docstring).

    Parameters
    ----------
    data
        The object, as ``json.loads`` gives it.
    where
        Where it came from, for messages and :attr:`Run.source`.

    Raises
    ------
    FormatError
        For a missing key, a value of the wrong shape or a format newer than
        :data:`RUN_FORMAT`; the message names *where*.

    >>> parse_run({"policy": "max-accel", "start": [0, 0.5], "apex_states": [[0, 0.5], [0.5, 0.5]],
    ...            "controls": [0.5], "outcome": "goal"}, "old.json").controls
    [0.5]
    """

    def bad(problem: str) -> FormatError:
        return FormatError(f"{where}: not a navreach run file ({problem})")

    if not isinstance(data, dict):
        raise bad("expected a JSON object")
    version = data.get("format", 1)
    if not _is_count(version) or version < 1:
        raise bad(f"'format' must be an integer >= 1; got {_QUOTE.repr(version)}")
    if version > RUN_FORMAT:
        raise bad(f"run format {_QUOTE.repr(version)} is newer than this navreach reads (up to {RUN_FORMAT})")
    missing = [key for key in _RUN_KEYS if key not in data]
    if missing:
        raise bad("missing " + ", ".join(repr(key) for key in missing))
    policy, outcome = data["policy"], data["outcome"]
    if not isinstance(policy, str) or not policy:
        raise bad("'policy' must be a non-empty string")
    if outcome not in _OUTCOMES:
        raise bad(f"'outcome' must be one of {', '.join(_OUTCOMES)}; got {_QUOTE.repr(outcome)}")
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
    us = [_numbers([u] if _is_number(u) else u, f"'controls'[{i}]", bad) for i, u in enumerate(controls)]
    if us and any(len(u) != len(us[0]) for u in us):
        raise bad("every control must have the same number of components")
    strides = data.get("strides", len(us))
    if not _is_count(strides) or strides != len(us):
        raise bad(f"'strides' must be the number of controls, {len(us)}")
    scenario = _optional_string(data, "scenario", bad)
    sha256 = _optional_string(data, "scenario_sha256", bad)
    if sha256 is not None and not _SHA256.fullmatch(sha256):
        raise bad("'scenario_sha256' must be 64 lowercase hexadecimal digits")
    noise = data.get("noise")
    if noise is not None and noise != "W":
        values = _numbers(noise, "'noise'", bad) if isinstance(noise, list) else []
        if len(values) != len(start) or min(values) < 0:
            raise bad(f"'noise' must be null, \"W\" or {len(start)} half-widths >= 0, one per state component")
        noise = tuple(values)
    noise_mode = data.get("noise_mode")
    if noise_mode is not None and noise_mode not in _NOISE_MODES:
        raise bad(f"'noise_mode' must be null or one of {', '.join(_NOISE_MODES)}; got {_QUOTE.repr(noise_mode)}")
    seed, trial = data.get("seed"), data.get("trial")
    if seed is not None and not _is_count(seed):
        raise bad("'seed' must be an integer >= 0")
    if trial is not None and not _is_count(trial):
        raise bad("'trial' must be an integer >= 0")
    # Formats 1 and 2 are runs of one obstacle: every state in stage 0.
    stages = data.get("stages", [0] * len(rows)) if version >= 3 else [0] * len(rows)
    if not isinstance(stages, list) or len(stages) != len(rows) or not all(_is_count(v) for v in stages):
        raise bad(f"'stages' must be a list of {len(rows)} integers >= 0, one per apex state")
    if any(b < a or b > a + 1 for a, b in zip(stages, stages[1:])):
        raise bad("'stages' must stay or go up by one from one apex state to the next")
    hit = _optional_string(data, "hit", bad) if version >= 3 else None
    if hit is not None and outcome != "obstacle":
        raise bad(f"'hit' names an obstacle, but the outcome is {outcome}")
    # Formats 1 to 3 are runs of one apex height.
    heights: list[float | None] = [None] * len(rows)
    if version >= 4 and data.get("heights") is not None:
        given = data["heights"]
        if not isinstance(given, list) or len(given) != len(rows):
            raise bad(f"'heights' must be null or a list of {len(rows)} apex heights, one per apex state")
        recorded = _numbers(given, "'heights'", bad)
        if any(y <= 0 for y in recorded):
            raise bad("'heights' must hold apex heights > 0 (m)")
        heights = list(recorded)
    # Formats 1 to 4 do not record regions.
    regions: list[str | None] = [None] * len(rows)
    if version >= 5 and data.get("regions") is not None:
        regions = _regions(data["regions"], len(rows), outcome, bad)
    # One control is a number, as navreach.simulate gives it; several are a tuple.
    applied: list[Any] = [u[0] if len(u) == 1 else tuple(u) for u in us] + [None]
    records = tuple(
        Stride(i, tuple(q), region, None, u, None, stage, y) for i, (q, u, stage, y, region) in enumerate(zip(rows, applied, stages, heights, regions))
    )
    return Run(policy, tuple(start), records, outcome, scenario, sha256, noise, noise_mode, seed, trial, where, hit)


def _regions(given: Any, count: int, outcome: str, bad: Any) -> list[str | None]:
    """The ``regions`` of a format-5 run: one region per apex state, where a run stops at
    the first state in G, in O or outside D, and its outcome says where the last one is."""
    if not isinstance(given, list) or len(given) != count or not all(isinstance(r, str) and r in _REGIONS for r in given):
        raise bad(f"'regions' must be null or a list of {count} regions ({', '.join(_REGIONS)}), one per apex state")
    early = next((i for i, r in enumerate(given[:-1]) if r in _STOPPING), None)
    if early is not None:
        raise bad(f"'regions'[{early}] is {given[early]}, where the run would have stopped")
    last = given[-1]
    if outcome in _STOPPING and last != outcome or outcome == "lost" and last not in ("lost", "deadlock"):
        raise bad(f"'regions' ends in {last}, but the outcome is {outcome}")
    if outcome == "max-strides" and last in _STOPPING:
        raise bad(f"'regions' ends in {last}, where the run would have stopped, but the outcome is max-strides")
    return list(given)


def as_run(run: Any) -> Run:
    """A :class:`Run` from a run file path, a JSON object or a :class:`Run` (returned as it is)."""
    if isinstance(run, Run):
        return run
    if isinstance(run, (str, os.PathLike)):
        return read_run(run)
    return parse_run(run)


def checked_runs(result: ReachResult | CourseResult | HeightResult | CourseHeightResult, runs: Any) -> list[Run]:
    """Each of *runs* read (:func:`as_run`) and checked against *result* (:func:`check_run`)."""
    plotted = [as_run(r) for r in runs]
    for run in plotted:
        check_run(result, run)
    return plotted


# --------------------------------------------------------------------------------------
# Checking a run against a result


def check_run(result: ReachResult | CourseResult | HeightResult | CourseHeightResult, run: Run) -> None:
    """Check that *run* is a run of *result*'s scenario (see the module docstring).

    A run that records ``scenario_sha256`` must have the SHA-256 of the result's
    scenario file, and as many state and control components.  A run without it (a
    format-1 file) is checked for consistency with the result instead, the check it had
    before runs recorded their scenario: components, controls in U, and each apex state
    in the region its outcome implies; a ``scenario`` name it records must match.  Its
    stages must be the result's (0 for one obstacle); a run of a course must record its
    scenario's SHA-256.  A run of apex-height modes must record its scenario's SHA-256 and
    an apex height per state, each one of the result's, each change of height one the
    modes allow (``hopper.max_height_change``); a run of one apex height records none.
    A run of a course with apex heights is checked both ways.

    Raises
    ------
    NavreachError
        One line naming the run's file and the first mismatch or inconsistency found.
    """
    sc = result.scenario
    pb = result.problem
    # A run made in memory is named by its policy: <navreach run>.
    where = run.source if run.source is not None else f"<{run.policy} run>"
    other = f"{where}: not a run of scenario {sc.name!r}"
    if run.scenario_sha256 is not None and run.scenario_sha256 != sc.sha256:
        named = f"scenario {run.scenario!r}, " if run.scenario is not None else "scenario "
        raise NavreachError(f"{other}: it records {named}SHA-256 {run.scenario_sha256[:12]}..., this result {sc.sha256[:12]}...")
    if run.scenario_sha256 is None and run.scenario is not None and run.scenario != sc.name:
        raise NavreachError(f"{other}: it records scenario {run.scenario!r}")
    X, U = run.apex_array, run.control_array
    n, m = pb.domain.dim, pb.controls.dim
    if X.shape[1] != n:
        raise NavreachError(f"{other}: its states have {X.shape[1]} components, this scenario's {n} ({' '.join(sc.state_names)})")
    if run.strides and U.shape[1] != m:
        raise NavreachError(f"{other}: its controls have {U.shape[1]} components, this scenario's {m}")
    count = len(pb.stages) if isinstance(pb, (CourseProblem, CourseHeightProblem)) else 1
    if max(run.stages) >= count:
        raise NavreachError(f"{other}: it reaches stage {max(run.stages)}, this {'course has stages 0 to ' + str(count - 1) if count > 1 else 'scenario has the one stage 0'}")
    if isinstance(pb, CourseProblem):
        if run.scenario_sha256 is None:
            raise NavreachError(f"{other}: a run of a course records its scenario's SHA-256, this one does not")
        return
    if isinstance(pb, (HeightProblem, CourseHeightProblem)):
        _check_heights(result, run, other)
        return
    if run.heights is not None:
        raise NavreachError(f"{other}: it records apex heights, and this scenario has the one apex height")
    assert isinstance(pb, NavigationProblem)
    if run.scenario_sha256 is not None:
        return
    if run.strides:
        outside_u = _violation([pb.controls], U) > AGREEMENT_TOL
        if outside_u.any():
            i = int(np.flatnonzero(outside_u)[0])
            raise NavreachError(f"{other}: its control {_show(U[i])} at stride {i} is outside U")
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


def _check_heights(result: Any, run: Run, other: str) -> None:
    """The apex heights of a run of apex-height modes (see :func:`check_run`)."""
    if run.scenario_sha256 is None:
        raise NavreachError(f"{other}: a run of apex-height modes records its scenario's SHA-256, this one does not")
    heights = run.heights
    if heights is None:
        raise NavreachError(f"{other}: it records no apex heights, and this scenario has apex-height modes")
    listed = [float(y) for y in result.heights]
    modes = []
    for i, y in enumerate(heights):
        if y not in listed:
            raise NavreachError(f"{other}: its apex height {y:g} m at stride {i} is not one of the scenario's ({', '.join(f'{v:g}' for v in listed)} m)")
        modes.append(listed.index(y))
    for i, (h, j) in enumerate(zip(modes, modes[1:])):
        if j not in result.sets.transitions[h]:
            raise NavreachError(f"{other}: its apex height changes from {listed[h]:g} to {listed[j]:g} m at stride {i}, more than the scenario allows")


def _violation(pieces: Sequence[Any], X: np.ndarray) -> np.ndarray:
    """Per row of *X*: the least, over *pieces*, of the largest facet violation.

    For a piece ``A x <= b`` with unit-norm rows, ``max_i (A_i x - b_i)`` is negative
    inside (minus the distance to the nearest facet line) and positive outside (at most
    the distance to the piece).  +inf for no pieces.
    """
    best = np.full(len(X), np.inf)
    for p in pieces:
        A, b = unit_rows(p.A, p.b)
        value = (X @ A.T - b).max(axis=1) if len(A) else np.full(len(X), -np.inf)
        best = np.minimum(best, value)
    return best


def _numbers(value: Any, key: str, bad: Any) -> list[float]:
    def error(flaw: VectorFlaw) -> Exception:
        return bad(f"{key} must hold finite numbers" if flaw.kind is Flaw.NOT_FINITE else f"{key} must be a non-empty list of numbers")

    return list(parse_vector(value, None, error))


def _optional_string(data: dict, key: str, bad: Any) -> str | None:
    value = data.get(key)
    if value is not None and not isinstance(value, str):
        raise bad(f"{key!r} must be a string")
    return value


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_count(value: Any) -> bool:
    """An integer >= 0 (JSON ``true`` is not one)."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _one_line(exc: BaseException) -> str:
    lines = str(exc).splitlines()
    return lines[0] if lines else type(exc).__name__


def _show(u: np.ndarray) -> str:
    return f"{u[0]:g}" if len(u) == 1 else "(" + ", ".join(f"{v:g}" for v in u) + ")"


def _state(q: np.ndarray, names: Sequence[str]) -> str:
    return "(" + ", ".join(f"{name}={v:.4g}" for name, v in zip(names, q)) + ")"
