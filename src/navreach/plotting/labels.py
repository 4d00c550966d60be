"""The words and numbers of the figures: axis labels, state names, run legends, and what
tells the two panels (or rows) of a comparison apart.

Shared by the funnel and the sagittal plane (both name their runs the same way), and by
the comparisons of one-obstacle results and of courses, so that none imports the other.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..errors import NavreachError
from ..result import ReachResult
from ..runs import Run

__all__ = ["run_label", "axis_label", "math_name", "figure_number", "check_same_state", "panel_names"]


def run_label(policy: str, group: Sequence[Run]) -> str:
    """``navreach: in G after 5 strides``, or ``navreach (3 runs)`` for several runs.

    A run with apex noise says so, with its seed (and trial) where it records them:
    ``navreach (one run, noise ±0.01, ±0.01, seed 4): in O after 5 strides``, and
    ``noise W`` for the scenario's disturbance set; a noise mode other than uniform
    comes first, ``adversarial noise W``.
    """
    if len(group) > 1:
        return f"{policy} ({len(group)} runs)"
    run = group[0]
    if isinstance(run.noise, tuple):  # half-widths; all zero is no noise
        noise = ", ".join("±" + figure_number(v) for v in run.noise) if any(v > 0 for v in run.noise) else None
    else:
        noise = run.noise  # "W" or None
    if noise is not None:
        mode = f"{run.noise_mode} " if run.noise_mode not in (None, "uniform") else ""
        seed = f", seed {run.seed}" if run.seed is not None else ""
        trial = f", trial {run.trial}" if run.trial is not None else ""
        policy = f"{policy} (one run, {mode}noise {noise}{seed}{trial})"
    strides = f"{run.strides} stride" + ("" if run.strides == 1 else "s")
    where = {"goal": "G", "obstacle": "O"}.get(run.outcome, run.outcome)
    if run.outcome in ("goal", "obstacle"):
        return f"{policy}: in {where} after {strides}"
    if run.outcome == "outside":
        return f"{policy}: leaves D after {strides}"
    return f"{policy}: {where} after {strides}"


def axis_label(name: str, unit: str) -> str:
    """``x [m]``; a name ``<letter>dot`` (the hopper's ``xdot``) is typeset with a dot."""
    name = math_name(name)
    return f"{name} [{unit}]" if unit else name


def math_name(name: str) -> str:
    """A state name for a figure: ``<letter>dot`` (the hopper's ``xdot``) with a dot."""
    if len(name) == 4 and name.endswith("dot") and name[0].isalpha():
        return rf"$\dot{{{name[0]}}}$"
    return name


def figure_number(value: float) -> str:
    """A number as the figures print it: 3 significant digits, no minus zero."""
    text = f"{float(value):.3g}"
    return "0" if text == "-0" else text


def check_same_state(first: ReachResult, second: ReachResult) -> None:
    """Raise NavreachError unless the two results have the same state space: as many
    components, with the same names and units (their funnels share the axes)."""

    def state(result: ReachResult) -> str:
        sc = result.scenario
        return ", ".join(f"{n} [{u}]" if u else n for n, u in zip(sc.state_names, sc.units))

    a, b = first.scenario, second.scenario
    if (first.problem.system.n, tuple(a.state_names), tuple(a.units)) != (second.problem.system.n, tuple(b.state_names), tuple(b.units)):
        raise NavreachError(
            f"cannot compare {a.name!r} with {b.name!r}: their state spaces differ ({state(first)} against {state(second)})"
        )


def panel_names(first: ReachResult, second: ReachResult) -> tuple[str, str]:
    """What tells the two panels of a comparison apart.

    ``nominal`` and ``robust`` when one result is robust and the other not (with the
    scenario names when those differ too); otherwise the scenario name and arithmetic,
    ``gap (float)``, with K added when that is all that differs.
    """
    if first.robust != second.robust:
        names = ["robust" if r.robust else "nominal" for r in (first, second)]
        if first.scenario.name != second.scenario.name:
            names = [f"{r.scenario.name}, {n}" for r, n in zip((first, second), names)]
        return names[0], names[1]
    names = [f"{r.scenario.name} ({r.arithmetic})" for r in (first, second)]
    if names[0] == names[1]:
        names = [f"{r.scenario.name} ({r.arithmetic}, K = {r.sets.K})" for r in (first, second)]
    return names[0], names[1]
