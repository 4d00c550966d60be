"""`navreach terrain`: a height profile or a scan and a hopper file to a scenario file.

The features of the terrain (navreach.terrain) become the obstacles of a scenario (one
feature) or of an obstacle course (several, ``task.obstacles`` in crossing order), with
the domain sized to the terrain and YAML comments naming each feature and the rule that
placed its segments.  The text is validated as a scenario before anything is written, and
the file (and the figure) appear whole or not at all.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import NavreachError, ScenarioError, TerrainError
from .files import atomic_output, check_output_folder, is_stdout, refuse_inputs_as_outputs
from .scenario import HopperSettings, load_hopper, load_terrain, parse_scenario
from .terrain import DEFAULT_THRESHOLD, Detection, Profile, ScanRule, detect_features, profile_from_polyline, scan_profile, stride_length

__all__ = ["DEFAULT_MAX_STEPS", "DEFAULT_SPEED", "TerrainScenario", "terrain_scenario", "write_terrain_scenario"]

#: ``task.max_steps`` of a written scenario unless given: enough for the bundled courses.
DEFAULT_MAX_STEPS: int = 30

#: The apex speed bound of a written domain unless given (m/s): ``xdot`` in [-1.5, 1.5], as
#: in every scenario of the paper's Section 5.
DEFAULT_SPEED: float = 1.5


@dataclass(frozen=True, eq=False)
class TerrainScenario:
    """The features found and the scenario text written for them.

    Attributes
    ----------
    detection
        The features and the rule's parameters.
    hopper
        The hopper they were found for.
    text
        The scenario file's text (validated).
    """

    detection: Detection
    hopper: HopperSettings
    text: str


def _profile(path: Path, rule: ScanRule) -> tuple[Profile, Any]:
    """The profile of a ``.csv`` scan or a YAML terrain, and the scenario's ``terrain``
    value that gives it back (a path to the scan, or the polyline)."""
    if path.suffix.lower() == ".csv":
        return scan_profile(path, rule), {"points": path, "rule": rule}
    polyline, profile = load_terrain(path)
    if profile is not None:
        assert profile.rule is not None
        return profile, {"points": Path(profile.source), "rule": profile.rule}
    try:
        return profile_from_polyline(polyline, f"{path}: terrain"), polyline
    except TerrainError as exc:
        raise TerrainError(str(exc)) from None


def terrain_scenario(
    profile_path: str | os.PathLike[str],
    hopper_path: str | os.PathLike[str],
    output: str | os.PathLike[str],
    threshold: float = DEFAULT_THRESHOLD,
    direction: int = 1,
    speed: float = DEFAULT_SPEED,
    max_steps: int = DEFAULT_MAX_STEPS,
    rule: ScanRule = ScanRule(),
) -> TerrainScenario:
    """Find the features of a profile and build the scenario text for them (not written).

    Parameters
    ----------
    profile_path
        A scan (``.csv`` with header ``x,y``), or a YAML file with a ``terrain`` (a polyline
        or ``{points: scan.csv, ...}``; a scenario file will do) or a bare polyline.
    hopper_path
        A YAML file with a scenario's ``hopper`` mapping (``leg_length`` optional: the
        touchdown height) and optionally ``gravity``; a whole hopper scenario will do.
    output
        Where the scenario will be written: names it, and the scan path is written
        relative to its folder (``-``, standard output: named after the profile, the
        scan relative to the current folder).
    threshold, direction, speed, max_steps
        The terrain threshold (m), sigma, the apex speed bound of the domain (m/s; the
        ground run is a stride at that speed) and K.
    rule
        How a ``.csv`` scan becomes a profile.

    Raises
    ------
    NavreachError
        One line naming the file and the problem: a bad profile or hopper, no ground level,
        no feature, a feature that cannot be leapt at the apex height.
    """
    hopper = load_hopper(hopper_path)
    if not (math.isfinite(speed) and speed > 0):
        raise NavreachError(f"the apex speed bound must be positive, got {speed}")
    profile, terrain = _profile(Path(profile_path), rule)
    ground_run = stride_length(hopper.apex_height, hopper.touchdown_height, hopper.stance_time, hopper.gravity, speed)
    found = detect_features(profile, hopper.leg_length, hopper.apex_height, ground_run, threshold, direction, hopper.touchdown_height)
    if not found.features:
        raise TerrainError(f"{profile.source}: no obstacle: nothing leaves the ground level by more than {threshold:g} m")
    if found.not_leapable:
        raise TerrainError(f"{profile.source}: " + "; ".join(f.describe(hopper.apex_height, found.leg_length) for f in found.not_leapable))
    target = Path(profile_path).with_suffix(".yaml").name if is_stdout(output) else Path(output)
    text = _scenario_text(found, hopper, terrain, Path(target), speed, max_steps, Path(profile_path).name)
    try:
        parse_scenario(text, str(target))  # the scan is found relative to target's folder
    except ScenarioError as exc:  # a bug of this module, or numbers the scenario refuses
        raise NavreachError(f"{profile.source}: the scenario for these features does not validate: {exc.problem} ({exc.key})") from None
    return TerrainScenario(detection=found, hopper=hopper, text=text)


def write_terrain_scenario(
    profile_path: str | os.PathLike[str],
    hopper_path: str | os.PathLike[str],
    output: str | os.PathLike[str],
    plot: str | os.PathLike[str] | None = None,
    dpi: float = 100,
    **options: Any,
) -> TerrainScenario:
    """`terrain_scenario`, then write the scenario to *output* (``-``: standard output)
    and the figure of the profile, points, features and segments to *plot*, each
    atomically (missing folders are made); nothing is written unless all of it succeeds
    up to the writing, and no input is overwritten."""
    outputs = [Path(output)] + ([Path(plot)] if plot is not None else [])
    inputs = [Path(profile_path), Path(hopper_path)]
    refuse_inputs_as_outputs(outputs, inputs)
    check_output_folder(output)
    if plot is not None:
        from .plotting.terrain import figure_format

        figure_format(plot)
        check_output_folder(plot)
    made = terrain_scenario(profile_path, hopper_path, output, **options)
    if made.detection.profile.points is not None:
        refuse_inputs_as_outputs(outputs, [Path(made.detection.profile.source)])
    figure = None
    if plot is not None:
        from .plotting.terrain import draw_terrain, save_terrain_figure

        figure = draw_terrain(made.detection, made.hopper.apex_height)
    with atomic_output(output) as tmp:
        tmp.write_text(made.text, encoding="utf-8")
    if figure is not None and plot is not None:
        save_terrain_figure(figure, plot, dpi)
    return made


# --------------------------------------------------------------------------------------
# The scenario text
# --------------------------------------------------------------------------------------


def _num(value: float) -> str:
    """A number as YAML 1.1 reads it back exactly (an exponent needs a decimal point)."""
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    text = repr(float(value))
    if "e" in text and "." not in text.split("e")[0]:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


_PLAIN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*")


def _text(value: str) -> str:
    """A string as YAML: plain when it is a simple word, else quoted (JSON is YAML)."""
    return value if _PLAIN.fullmatch(value) else json.dumps(value)


def _point(p: tuple[float, float]) -> str:
    return f"[{_num(p[0])}, {_num(p[1])}]"


def _segments(segments: tuple[tuple[tuple[float, float], tuple[float, float]], ...]) -> str:
    return "[" + ", ".join(f"[{_point(a)}, {_point(b)}]" for a, b in segments) + "]"


def _scenario_text(
    found: Detection, hopper: HopperSettings, terrain: Any, target: Path, speed: float, max_steps: int, profile_name: str
) -> str:
    lo, hi = found.profile.extent
    leg = found.leg_length
    lines = [
        f"# Obstacles from the terrain of {profile_name}, found by `navreach terrain` with the hopper of {Path(hopper.source).name}.",
        "# Heights y are in the frame of the touchdown and apex heights, as the terrain gives them.",
    ]
    rule = found.profile.rule
    if rule is not None:
        lines.append(
            f"# Profile: bins of {rule.bin_width:g} m in x, each at the {rule.quantile:g} quantile of its heights "
            f"(bins with fewer than {rule.min_returns} returns are empty); no returns over more than {rule.max_dropout:g} m is a gap."
        )
    lines += [
        f"# Features: maximal x-intervals where the profile leaves the running ground level by more than {found.threshold:g} m;",
        f"#   ground: flat runs (heights within {found.threshold:g} m) of at least {found.ground_run:.4g} m, a stride at {speed:g} m/s.",
        f"# Segments: the upper convex hull of each feature's profile from rim to rim, raised by the leg length {_num(leg)} m"
        + (
            "."
            if hopper.leg_length is not None
            else f" (the touchdown height {_num(hopper.touchdown_height)} m above the approach's ground at y = {found.approach_level:.4g} m)."
        ),
    ]
    for f in found.features:
        lines.append(f"#   {f.describe(hopper.apex_height, leg)}")
    lines += [
        f"name: {_text(target.stem)}",
        f"description: {_text(f'Obstacles found in {profile_name} by navreach terrain')}",
        f"gravity: {_num(hopper.gravity)}",
        "hopper:",
        f"  apex_height: {_num(hopper.apex_height)}              # y, m",
        f"  touchdown_height: {_num(hopper.touchdown_height)}         # y_TD, m",
        f"  stance_time: {_num(hopper.stance_time)}              # u_T, s",
        f"  accel_limits: [{_num(hopper.accel_limits[0])}, {_num(hopper.accel_limits[1])}]      # [u_min, u_max], m/s^2",
        f"  leg_length: {_num(leg)}               # m, the raise of every segment",
        "task:",
        f"  domain: {{x: [{_num(lo)}, {_num(hi)}], xdot: [{_num(-speed)}, {_num(speed)}]}}   # x: the terrain's extent",
        f"  max_steps: {max_steps}",
    ]
    if len(found.features) == 1:
        (f,) = found.features
        lines += [
            f"  direction: {found.direction}",
            f"  obstacle:                      # {f.name}, x from {f.x_range[0]:.4g} to {f.x_range[1]:.4g} m",
            *(f"    - [{_point(a)}, {_point(b)}]" for a, b in f.segments),
        ]
    else:
        lines.append("  obstacles:                     # in crossing order")
        for f in found.features:
            kind = "" if f.kind == f.name else f" ({f.kind})"
            lines.append(f"    # {f.name}{kind}: x from {f.x_range[0]:.4g} to {f.x_range[1]:.4g} m")
            lines.append(f"    - {{name: {_text(f.name)}, direction: {found.direction}, segments: {_segments(f.segments)}}}")
    if isinstance(terrain, dict):
        where = os.path.relpath(Path(terrain["points"]).resolve(), target.resolve().parent)
        r = terrain["rule"]
        lines.append(
            f"terrain: {{points: {_text(where)}, bin_width: {_num(r.bin_width)}, quantile: {_num(r.quantile)}, "
            f"max_dropout: {_num(r.max_dropout)}, min_returns: {r.min_returns}}}"
        )
    else:
        lines.append("terrain: [" + ", ".join(_point((float(a), float(b))) for a, b in terrain) + "]")
    return "\n".join(lines) + "\n"
