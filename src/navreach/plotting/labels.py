"""The words and numbers of the figures: axis labels, state names, run legends.

Shared by the funnel and the sagittal plane (both name their runs the same way), so that
neither imports the other.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..runs import Run

__all__ = ["run_label", "axis_label", "math_name", "figure_number"]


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
