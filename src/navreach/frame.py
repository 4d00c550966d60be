"""The height frame of a hopper scenario, and the checks that its heights agree.

Every height of a hopper scenario is measured in **one frame**, as in Section 4 of the
paper ("the robot locomotes over ground represented by some terrain height function
h(x)", with the mass center at ``(x, y)``): the terrain profile ``h(x)``, the apex height
``y``, the touchdown height ``y_TD`` and the obstacle segments' endpoints.  The frame's
origin is free: the bundled scenarios put the ground the hopper runs on at ``y = 0``, so
``y_TD = 0.32 m`` is also the leg length there; a scenario whose ground is at 0.3 m gives
``y_TD = 0.62 m`` for the same robot.  The leg length is ``y_TD`` minus the ground height
under the approach (:func:`leg_length`).

:func:`height_warnings` finds the heights that cannot be meant in one frame: terrain
above ``y_TD`` under the approach to an obstacle (the foot would touch down below the
ground) and a segment below the terrain.  ``navreach validate`` and ``compute`` print
them as warnings; the sets do not depend on the terrain, which is for figures only.

>>> ground_height([(-1.0, 0.3), (1.0, 0.3), (1.0, -0.3), (1.3, -0.3)], 0.0)
0.3
>>> ground_height([(-1.0, 0.3), (1.0, 0.3), (1.0, -0.3), (1.3, -0.3)], 1.0)  # a step: its top
0.3
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from .tolerances import HEIGHT_TOL

if TYPE_CHECKING:
    from .scenario import HopperModel, Scenario

__all__ = ["terrain_heights", "ground_height", "leg_length", "height_warnings", "scenario_warnings"]

Point = tuple[float, float]


def terrain_heights(terrain: Sequence[Point], x: float) -> list[float]:
    """The heights of the terrain polyline at *x*: one per edge over *x* (both ends of a
    vertical edge there); beyond the polyline's ends, the height of the nearer end."""
    heights: list[float] = []
    for (x1, y1), (x2, y2) in zip(terrain[:-1], terrain[1:]):
        lo, hi = min(x1, x2), max(x1, x2)
        if not lo <= x <= hi:
            continue
        if x1 == x2:
            heights += [y1, y2]
        else:
            heights.append(y1 + (y2 - y1) * (x - x1) / (x2 - x1))
    if not heights:
        nearest = min(terrain, key=lambda p: abs(p[0] - x))
        heights.append(nearest[1])
    return heights


def ground_height(terrain: Sequence[Point], x: float) -> float:
    """The height of the ground at *x*: the highest of :func:`terrain_heights` (the top of
    a step)."""
    return max(terrain_heights(terrain, x))


def leg_length(model: HopperModel, x: float) -> float:
    """The hopper's leg length for a run that starts at *x*: ``y_TD`` minus the ground
    height there (``y_TD`` itself without a terrain); never below 0."""
    if not model.terrain:
        return model.touchdown_height
    return max(0.0, model.touchdown_height - ground_height(model.terrain, x))


def height_warnings(scenario: Scenario) -> list[str]:
    """One-line warnings where the heights of a hopper scenario cannot be in one frame.

    - ``terrain``: the terrain rises above ``y_TD`` under the approach to an obstacle
      (from the domain's edge, or the obstacle crossed before, to the obstacle's segments,
      in its direction);
    - ``task.obstacle[j]`` (a course: ``task.obstacles[i].segments[j]``): a segment lies
      below the terrain (under its lowest height at some x).

    None for a scenario without a hopper or without a terrain.
    """
    model = scenario.hopper
    if model is None or not model.terrain:
        return []
    terrain = [(float(x), float(y)) for x, y in model.terrain]
    warnings: list[str] = []
    obstacles = model.obstacles
    (x_lo, x_hi), _ = model.domain
    y_td = model.touchdown_height
    for i, obstacle in enumerate(obstacles):
        first, last = obstacle.x_range
        name = obstacle.name if obstacle.name is not None else ("the obstacle" if len(obstacles) == 1 else f"obstacle {i + 1}")
        if obstacle.direction > 0:
            a = obstacles[i - 1].x_range[1] if i > 0 else x_lo
            span = (a, first - HEIGHT_TOL)
        else:
            b = obstacles[i - 1].x_range[0] if i > 0 else x_hi
            span = (last + HEIGHT_TOL, b)
        top = _highest(terrain, *span)
        if top is not None and top[1] > y_td + HEIGHT_TOL:
            warnings.append(
                f"terrain: rises to {top[1]:g} m at x = {top[0]:g} m under the approach to {name} "
                f"(x from {min(span):.6g} to {max(span):.6g} m), above touchdown_height = {y_td:g} m: the foot would touch down "
                "below the ground; the terrain, y, y_TD and the segments are heights in one frame"
            )
        for j, segment in enumerate(obstacle.segments):
            below = _below(terrain, segment.start, segment.end)
            if below is None:
                continue
            x, s, t = below
            key = f"task.obstacles[{i}].segments[{j}]" if model.course else f"task.obstacle[{j}]"
            warnings.append(
                f"{key}: the segment lies below the terrain at x = {x:g} m (segment at {s:g} m, terrain at {t:g} m); "
                "the segments, y_TD and the terrain are heights in one frame"
            )
    return warnings


def scenario_warnings(scenario: Scenario) -> list[str]:
    """Every warning about *scenario*: the parser's notices (``Scenario.warnings``), then
    :func:`height_warnings`."""
    return [*scenario.warnings, *height_warnings(scenario)]


def _highest(terrain: Sequence[Point], a: float, b: float) -> Point | None:
    """The highest point of the terrain over ``a <= x <= b``, or None if it has none."""
    if a > b:
        return None
    best: Point | None = None
    for (x1, y1), (x2, y2) in zip(terrain[:-1], terrain[1:]):
        lo, hi = max(min(x1, x2), a), min(max(x1, x2), b)
        if lo > hi:
            continue
        for x in (lo, hi):
            h = (max(y1, y2) if x1 == x2 else y1 + (y2 - y1) * (x - x1) / (x2 - x1))
            if best is None or h > best[1]:
                best = (x, h)
    return best


def _below(terrain: Sequence[Point], p: Point, q: Point) -> tuple[float, float, float] | None:
    """``(x, segment height, terrain height)`` where the segment p-q is lowest below the
    terrain by more than HEIGHT_TOL (the segment's top against the terrain's lowest
    height at x), or None."""
    (x1, y1), (x2, y2) = p, q
    xs = sorted({x1, x2} | {x for x, _ in terrain if min(x1, x2) < x < max(x1, x2)})
    # Between two of them the terrain is straight or a step: its middle tells which.
    xs += [(a + b) / 2 for a, b in zip(xs[:-1], xs[1:])]
    worst: tuple[float, float, float] | None = None
    for x in xs:
        s = max(y1, y2) if x1 == x2 else y1 + (y2 - y1) * (x - x1) / (x2 - x1)
        t = min(terrain_heights(terrain, x))
        if s < t - HEIGHT_TOL and (worst is None or t - s > worst[2] - worst[1]):
            worst = (x, s, t)
    return worst
