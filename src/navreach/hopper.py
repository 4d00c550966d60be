"""The paper's sagittal hopper (Section 4): the apex map of Equation 2 and the LBA sets.

For a constant apex height ``y`` the apex state is ``q = (x, xdot)`` and the control is the
average horizontal stance acceleration ``u``.  Names follow the paper: ``y`` apex height,
``y_TD`` touchdown (and lift-off) height, ``u_T`` stance time, ``g`` gravity, ``sigma`` the
crossing direction, and for segment ``i`` the endpoints ``(x1, y1) < (x2, y2)``.

The LBA sets are those of one obstacle: the scenario's one obstacle by default, or any
obstacle of a course, in its own direction or (for the sets a course must avoid once an
obstacle is crossed) in the reverse direction ``-sigma``.

With apex-height modes (``hopper.apex_heights``, ``y_1 < ... < y_m``) the apex height is a
discrete state h beside ``(x, xdot)``: each stride picks ``u`` and the next height
``y_h'`` among the allowed ones (:func:`height_transitions`).  From apex height y_h to
y_h', with fall time ``tau_d = sqrt(2 (y_h - y_TD)/g)`` and rise time
``tau_u = sqrt(2 (y_h' - y_TD)/g)``, the map stays affine (:func:`apex_map_between`):
``x+ = x + xdot (tau_d + u_T + tau_u) + u (u_T^2/2 + u_T tau_u)``, ``xdot+ = xdot + u u_T``;
for h' = h it is Equation 2.  The LBA sets of mode h are those of the orbit through the
current apex at y_h (:func:`at_height`).
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction
from typing import TYPE_CHECKING, Any

from .geometry.arithmetic import Arithmetic, to_rational
from .scenario import HopperModel, Obstacle, Segment

if TYPE_CHECKING:
    from .geometry import AffineSystem, Polytope

# The polytope engine (and cdd) is imported by the functions that build polytopes, so
# that the half-spaces alone (what navreach validate checks) come without it.

__all__ = [
    "apex_map",
    "apex_map_between",
    "at_height",
    "height_transitions",
    "goal_halfspaces",
    "obstacle_halfspaces",
    "fall_time",
    "goal_polytope",
    "obstacle_polytopes",
]


def fall_time(model: HopperModel, height: float) -> float:
    """``sqrt(2/g (y - height))``: the time to fall from the apex to *height*."""
    return math.sqrt(2.0 / model.gravity * (model.apex_height - height))


def apex_map(model: HopperModel, arith: Arithmetic) -> AffineSystem:
    """Equation 2 as ``q+ = A q + B u``.

    ``x+ = x + u_T xdot + (2 xdot + u u_T) s + (u_T^2 / 2) u`` and ``xdot+ = xdot + u u_T``
    with ``s = sqrt(2/g (y - y_TD))``, the flight time from apex to touchdown.
    """
    s: Any = fall_time(model, model.touchdown_height)
    uT: Any = model.stance_time
    if arith.exact:
        s, uT = to_rational(s), to_rational(uT)
    A = [[1, uT + 2 * s], [0, 1]]
    B = [[uT * s + uT * uT / 2], [uT]]
    from .geometry import AffineSystem

    return AffineSystem(A, B, [0, 0], arith)


def at_height(model: HopperModel, height: float) -> HopperModel:
    """The one-height hopper at apex height *height*: mode h's apex map and LBA sets.

    Its `HopperModel.apex_height` is *height* and it has no modes of its own, so that
    :func:`apex_map`, :func:`goal_polytope` and :func:`obstacle_polytopes` give the sets
    of the orbit through an apex at that height.
    """
    return dataclasses.replace(model, apex_height=height, apex_heights=(), max_height_change=None, start_height=None)


def height_transitions(model: HopperModel) -> tuple[tuple[int, ...], ...]:
    """For each mode h, the modes h' the next apex may be in, lowest first.

    Every h' with ``|y_h' - y_h| <= max_height_change`` (any h' when there is no bound),
    decided in exact rationals of the numbers as written, so that a change equal to the
    bound is allowed in both arithmetic modes.  h itself is always allowed.

    >>> from navreach.scenario import parse_scenario
    >>> text = ("{hopper: {apex_heights: [0.65, 0.75, 0.85], max_height_change: 0.1, touchdown_height: 0.32,"
    ...         " stance_time: 0.2, accel_limits: [-0.5, 0.5]}, task: {direction: 1,"
    ...         " obstacle: [[[1.0, 0.32], [1.3, 0.32]]], domain: {x: [-1, 2], xdot: [-1.5, 1.5]}, max_steps: 3}}")
    >>> height_transitions(parse_scenario(text).hopper)
    ((0, 1), (0, 1, 2), (1, 2))
    """
    heights = [Fraction(y) for y in model.heights]
    bound = None if model.max_height_change is None else Fraction(model.max_height_change)
    return tuple(
        tuple(j for j, other in enumerate(heights) if bound is None or abs(other - here) <= bound) for here in heights
    )


def apex_map_between(model: HopperModel, h: int, h_next: int, arith: Arithmetic) -> AffineSystem:
    """The apex map from apex height ``y_h`` to ``y_h'`` (modes *h* and *h_next*).

    ``x+ = x + xdot (tau_d + u_T + tau_u) + u (u_T^2/2 + u_T tau_u)`` and
    ``xdot+ = xdot + u u_T``: the fall from y_h to touchdown (``tau_d``), the stance at
    constant horizontal acceleration u, the rise to y_h' (``tau_u``).  For ``h' = h`` it
    is :func:`apex_map` of that height, number for number.
    """
    from .geometry import AffineSystem, to_rational

    heights = model.heights
    if h == h_next:
        return apex_map(at_height(model, heights[h]), arith)
    tau_d: Any = fall_time(at_height(model, heights[h]), model.touchdown_height)
    tau_u: Any = fall_time(at_height(model, heights[h_next]), model.touchdown_height)
    uT: Any = model.stance_time
    if arith.exact:
        tau_d, tau_u, uT = to_rational(tau_d), to_rational(tau_u), to_rational(uT)
    A = [[1, tau_d + uT + tau_u], [0, 1]]
    B = [[uT * uT / 2 + uT * tau_u], [uT]]
    return AffineSystem(A, B, [0, 0], arith)


def _crossing(model: HopperModel, obstacle: Obstacle | None, direction: int | None) -> tuple[tuple[Segment, ...], int]:
    """The segments and the direction sigma of the LBA sets asked for."""
    if obstacle is None:
        segments, sigma = model.obstacle, model.direction
    else:
        segments, sigma = obstacle.segments, obstacle.direction
    return segments, sigma if direction is None else direction


def goal_halfspaces(
    model: HopperModel, obstacle: Obstacle | None = None, direction: int | None = None
) -> tuple[list[list[float]], list[float]]:
    """The goal set G of Section 4 as ``A q <= b`` (closed), four rows per segment.

    Row by row, for each segment: ``x + sigma s1 xdot >= x1``, ``-x + sigma s1 xdot >= -x1``
    and the same with ``s2, x2``: the orbit passes over both endpoints, in direction sigma.

    Parameters
    ----------
    model
        The hopper.
    obstacle
        The obstacle (default: the model's one obstacle; a course must name one).
    direction
        sigma (default: the obstacle's own); ``-obstacle.direction`` gives the leap back
        over it.
    """
    segments, sigma = _crossing(model, obstacle, direction)
    A: list[list[float]] = []
    b: list[float] = []
    for seg in segments:
        for (xe, ye) in (seg.start, seg.end):
            s = fall_time(model, ye)
            # a . q >= beta  becomes  -a . q <= -beta
            A += [[-1.0, -sigma * s], [1.0, -sigma * s]]
            b += [-xe, xe]
    return A, b


def obstacle_halfspaces(
    model: HopperModel, obstacle: Obstacle | None = None, direction: int | None = None
) -> list[tuple[list[list[float]], list[float]]]:
    """The six polyhedra ``O_i`` of Section 4 for each segment, as ``A q <= b`` pairs.

    The first four are the orbits that cross the segment (either way, before or after the
    apex), the last two those that have already passed an endpoint in direction sigma.
    *obstacle* and *direction* as for :func:`goal_halfspaces`: in the reverse direction the
    last two are the orbits that have gone back over the obstacle.
    """
    segments, sigma = _crossing(model, obstacle, direction)
    out: list[tuple[list[list[float]], list[float]]] = []
    for seg in segments:
        (x1, y1), (x2, y2) = seg.start, seg.end
        s1, s2 = fall_time(model, y1), fall_time(model, y2)
        # Each entry: rows a and bounds beta of "a . q >= beta".
        geq = [
            ([[1, s1], [-1, -s2]], [x1, -x2]),
            ([[-1, -s1], [1, s2]], [-x1, x2]),
            ([[-1, s1], [1, -s2]], [-x1, x2]),
            ([[1, -s1], [-1, s2]], [x1, -x2]),
            ([[sigma, -sigma * s1]], [sigma * x1]),
            ([[sigma, -sigma * s2]], [sigma * x2]),
        ]
        for rows, beta in geq:
            out.append(([[-float(v) for v in r] for r in rows], [-float(v) for v in beta]))
    return out


def goal_polytope(model: HopperModel, arith: Arithmetic, obstacle: Obstacle | None = None, direction: int | None = None) -> Polytope:
    """G as a (possibly unbounded) polyhedron in *arith*; intersect with D before use.

    *obstacle* and *direction* as for :func:`goal_halfspaces`.
    """
    from .geometry import Polytope

    A, b = goal_halfspaces(model, obstacle, direction)
    return Polytope(A, b, arith)


def obstacle_polytopes(
    model: HopperModel, arith: Arithmetic, obstacle: Obstacle | None = None, direction: int | None = None
) -> list[Polytope]:
    """The polyhedra whose union is O (unbounded; intersect with D before use).

    *obstacle* and *direction* as for :func:`goal_halfspaces`.
    """
    from .geometry import Polytope

    return [Polytope(A, b, arith) for A, b in obstacle_halfspaces(model, obstacle, direction)]
