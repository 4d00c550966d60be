"""Scenarios made to measure how the engine scales, as YAML text (bench inputs).

The bundled scenarios have one obstacle segment and one goal box; these have many, or more
state dimensions, so that the cost of merging and of vertex enumeration shows:

* :func:`hump` -- the gap scenario's hopper in front of a hump drawn as N segments;
* :func:`goal_boxes` -- the bundled double integrator with a goal of N small boxes;
* :func:`chain` -- an integrator chain of any length, the triple integrator (3-D) and the
  5-D chain of the issue among them;
* :func:`integrator_pair` -- two decoupled double integrators (4-D, two controls);
* :func:`wide_gap` -- the gap scenario in a domain wide enough that R_k keeps growing
  for every k asked for (the cost of the recursion in K).

Each returns the text of a scenario file (``navreach.parse_scenario`` reads it), so a
generated case can be written out and run with ``navreach compute`` as it is.
"""

from __future__ import annotations

import math

__all__ = ["hump", "goal_boxes", "chain", "integrator_pair", "wide_gap"]

#: The x range of :func:`wide_gap`'s domain: 100 m of run-up before the gap at 1.0 m.
WIDE_X = (-100.0, 2.0)

#: The hump spans the gap scenario's gap (x from 1.0 to 1.3 m) ...
HUMP_X = (1.0, 1.3)
#: ... and rises from one leg length (0.32 m) above its rims to 0.17 m more at its top,
#: below the 0.65 m apex height as Section 4 requires.
HUMP_Y = (0.32, 0.17)

#: The goal boxes of :func:`goal_boxes`: half-width (m and m/s) and the spacing of their
#: centres on a square grid around the origin.
BOX_HALF = 0.1
BOX_PITCH = 0.35


def _rows(matrix: list[list[float]]) -> str:
    return "[" + ", ".join("[" + ", ".join(repr(v) for v in row) + "]" for row in matrix) + "]"


def _vector(values: list[float]) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def hump(segments: int, max_steps: int = 20) -> str:
    """The gap scenario with its obstacle a hump of *segments* straight pieces.

    The endpoints lie on ``y = y0 + h sin(pi t)`` for ``t = 0 .. 1`` over the gap; one
    segment is the gap scenario's obstacle itself (a flat hump).
    """
    (x0, x1), (y0, h) = HUMP_X, HUMP_Y
    points = []
    for i in range(segments + 1):
        t = i / segments
        points.append((x0 + (x1 - x0) * t, y0 + (h * math.sin(math.pi * t) if segments > 1 else 0.0)))
    segs = "\n".join(f"    - [[{a[0]:.6f}, {a[1]:.6f}], [{b[0]:.6f}, {b[1]:.6f}]]" for a, b in zip(points, points[1:]))
    return f"""name: hump-{segments}
description: Leap a hump drawn as {segments} segments from a running start
hopper:
  apex_height: 0.65
  touchdown_height: 0.32
  stance_time: 0.2
  accel_limits: [-0.5, 0.5]
task:
  direction: 1
  obstacle:
{segs}
  domain: {{x: [-1.0, 2.0], xdot: [-1.5, 1.5]}}
  max_steps: {max_steps}
"""


def goal_boxes(boxes: int, max_steps: int = 3) -> str:
    """The bundled double integrator with a goal of *boxes* small boxes on a grid.

    The boxes (half-width ``BOX_HALF``) sit on a square grid of pitch ``BOX_PITCH`` around
    the origin, filled row by row; the gaps between them close after a step or two, so the
    pre-images overlap and merging has work to do.
    """
    side = math.ceil(math.sqrt(boxes))
    goal = []
    for i in range(boxes):
        r, c = divmod(i, side)
        p, v = (c - (side - 1) / 2) * BOX_PITCH, (r - (side - 1) / 2) * BOX_PITCH
        goal.append(f"  - {{lower: [{p - BOX_HALF:g}, {v - BOX_HALF:g}], upper: [{p + BOX_HALF:g}, {v + BOX_HALF:g}]}}")
    return f"""kind: affine
name: goal-boxes-{boxes}
description: Bring a double integrator into one of {boxes} goal boxes
system:
  A: [[1, 1], [0, 1]]
  B: [[0.5], [1]]
  c: [0, 0]
controls: {{lower: [-1], upper: [1]}}
domain: {{lower: [-5, -2], upper: [5, 2]}}
goal:
{chr(10).join(goal)}
obstacles:
  - {{A: [[1, 0]], b: [-3]}}
max_steps: {max_steps}
"""


def _chain_matrices(n: int) -> tuple[list[list[float]], list[list[float]]]:
    """Exact discretization (time step 1) of the n-th order integrator: ``A = exp(J)``."""
    A = [[1.0 / math.factorial(j - i) if j >= i else 0.0 for j in range(n)] for i in range(n)]
    B = [[1.0 / math.factorial(n - i)] for i in range(n)]
    return A, B


def chain(n: int, max_steps: int) -> str:
    """An n-th order integrator chain, a unit control bound, to reach a box at the origin."""
    A, B = _chain_matrices(n)
    zero = [0.0] * n
    return f"""kind: affine
name: chain-{n}
description: Bring an integrator chain of order {n} near rest at the origin
system:
  A: {_rows(A)}
  B: {_rows(B)}
  c: {_vector(zero)}
controls: {{lower: [-1], upper: [1]}}
domain: {{lower: {_vector([-5.0] * n)}, upper: {_vector([5.0] * n)}}}
goal:
  - {{lower: {_vector([-0.5] * n)}, upper: {_vector([0.5] * n)}}}
obstacles: []
max_steps: {max_steps}
"""


def integrator_pair(max_steps: int) -> str:
    """Two decoupled double integrators (state ``(p1, v1, p2, v2)``, one control each)."""
    A = [[1, 1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 1], [0, 0, 0, 1]]
    B = [[0.5, 0], [1, 0], [0, 0.5], [0, 1]]
    return f"""kind: affine
name: integrator-pair
description: Bring two decoupled double integrators near rest at the origin
system:
  A: {_rows(A)}
  B: {_rows(B)}
  c: [0, 0, 0, 0]
controls: {{lower: [-1, -1], upper: [1, 1]}}
domain: {{lower: [-5, -2, -5, -2], upper: [5, 2, 5, 2]}}
goal:
  - {{lower: [-0.5, -0.5, -0.5, -0.5], upper: [0.5, 0.5, 0.5, 0.5]}}
obstacles:
  - {{A: [[1, 0, 0, 0]], b: [-3]}}
max_steps: {max_steps}
"""


def wide_gap(max_steps: int) -> str:
    """The gap scenario (Figure 6(b)) with its domain widened to :data:`WIDE_X`, so that
    none of K = 20, 40 or 80 reaches a fixed point."""
    return f"""name: wide-gap-{max_steps}
description: Leap a 0.3 m gap, from anywhere in a 102 m run-up
hopper:
  apex_height: 0.65
  touchdown_height: 0.32
  stance_time: 0.2
  accel_limits: [-0.5, 0.5]
task:
  direction: 1
  obstacle:
    - [[1.0, 0.32], [1.3, 0.32]]
  domain: {{x: [{WIDE_X[0]}, {WIDE_X[1]}], xdot: [-1.5, 1.5]}}
  max_steps: {max_steps}
"""
