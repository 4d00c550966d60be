"""``navreach run``: a scenario from file to figure in one call.

Compute the sets, run the closed loop from the scenario's own ``start`` with the navreach
controller and with the baseline that fails (Section 5 and Figure 6: a constant extreme
acceleration, toward the obstacle), write both runs, and draw the Figure-6 pair (the
apex-plane funnel and, for a hopper, the sagittal paths).

An obstacle course is run the same way, through its stages (the baseline accelerates in
the course's one direction), and apex-height modes from the start's apex height
(``start.height``, else the lowest): the navreach run picks the next height each stride,
the baseline keeps it.  A course with apex heights combines both: the runs go through
its stages from the start's height, and the figure is its grid of (stage, height)
panels.  Where the figure cannot be drawn (plotting refuses the result), the result and
the runs are still written and :attr:`ScenarioRun.note` says why the figure was left out.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from .choices import Policy
from .errors import NavreachError, UnsupportedError
from .files import check_output_folder, refuse_inputs_as_outputs

__all__ = ["ScenarioRun", "baseline_policy", "run_scenario"]


@dataclass(frozen=True)
class ScenarioRun:
    """What :func:`run_scenario` wrote and what the runs did.

    Attributes
    ----------
    result, figure
        The result file and the figure (None when it could not be drawn: see *note*).
    runs
        ``(policy, run file, outcome, strides)`` for each policy run.
    note
        Why there is no figure (one line), or None.
    hits
        For each policy run of an obstacle course, the obstacle it ended on, or None.
    """

    result: Path
    figure: Path | None
    runs: tuple[tuple[str, Path, str, int], ...]
    note: str | None = None
    hits: tuple[str | None, ...] = ()


def baseline_policy(scenario) -> str:
    """The constant extreme control that Figure 6 compares with: accelerating toward the
    obstacle at the maximum (``max-accel`` for sigma = +1, ``max-decel`` for sigma = -1;
    ``max-accel`` for an affine scenario with one control)."""
    hopper = scenario.hopper
    # A course is crossed in one direction (scenario validation): that of its first obstacle.
    direction = scenario.course[0].direction if scenario.course is not None else (hopper.direction if hopper is not None else 1)
    if direction < 0:
        return Policy.MAX_DECEL.value
    return Policy.MAX_ACCEL.value


def run_scenario(path: str | os.PathLike[str], folder: str | os.PathLike[str] = ".", arithmetic: str = "float", dpi: float = 100) -> ScenarioRun:
    """Compute *path*'s sets, simulate its ``start`` and draw the figure, into *folder*.

    Writes ``<stem>.h5``, ``<stem>-navreach.json``, ``<stem>-<baseline>.json`` (see
    :func:`baseline_policy`) and ``<stem>.png``.  The folder is created if missing (:mod:`navreach.files`).

    Raises
    ------
    NavreachError
        For a scenario that does not validate, has no ``start`` key, or a folder that
        cannot be made; as the steps themselves do.
    """
    from .plotting import default_kind, save_figure
    from .problem import check_problem
    from .result import compute_reach
    from .runs import write_run
    from .scenario import load_scenario
    from .simulate import simulate
    from .store import write_result

    scenario = load_scenario(path)
    check_problem(scenario)
    if scenario.start is None:
        raise NavreachError(f"{path}: start: navreach run needs the scenario's start state (add a start key, or use compute, simulate and plot)")
    if scenario.affine is not None and scenario.affine.B and len(scenario.affine.B[0]) != 1:
        raise NavreachError(f"{path}: navreach run compares with a constant extreme control, which needs one control")
    out = Path(folder)
    stem = Path(path).stem
    policies = (Policy.NAVREACH.value, baseline_policy(scenario))
    targets = [out / f"{stem}.h5", *(out / f"{stem}-{p}.json" for p in policies), out / f"{stem}.png"]
    refuse_inputs_as_outputs(targets, [path])
    check_output_folder(targets[0])  # the folder itself is made when the first file is written
    result = compute_reach(scenario, arithmetic)
    write_result(result, targets[0])
    runs, hits = [], []
    for policy, target in zip(policies, targets[1:3]):
        run = simulate(result, list(scenario.start), policy)
        write_run(run, target)
        runs.append((policy, target, run.outcome, run.strides))
        hits.append(run.hit)
    try:
        figure = save_figure(result, targets[3], default_kind(result), [target for _, target, _, _ in runs], dpi)
    except UnsupportedError as exc:
        # Plotting does not take this result yet (an obstacle course): the sets and the
        # runs are written all the same.
        return ScenarioRun(targets[0], None, tuple(runs), f"figure skipped: {exc}", tuple(hits))
    return ScenarioRun(targets[0], Path(figure), tuple(runs), None, tuple(hits))
