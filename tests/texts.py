"""Scenario texts shared by several test modules, and the bundled scenarios' folder."""

from __future__ import annotations

from pathlib import Path

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"

#: The gap of Figure 6(b) with a short step bound.
TINY_YAML = """\
name: tiny
hopper: {apex_height: 0.65, touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]}
task:
  direction: 1
  obstacle: [[[1.0, 0.32], [1.3, 0.32]]]
  domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}
  max_steps: 3
"""

#: q+ = q + (u, 0): three goal boxes, the right two touching along x = 0.6 for |y| <= 0.1,
#: so that G is a union whose boundary is not the pieces' edges, and U_{q,k} can be two
#: intervals, or one interval joined from two pieces.  R_3 = R_2: a fixed point.
SLIDER_YAML = """\
kind: affine
name: slider
system: {A: [[1, 0], [0, 1]], B: [[1], [0]]}
controls: {lower: [-1], upper: [1]}
domain: {lower: [-2, -1], upper: [2, 1]}
goal:
  - {lower: [-0.8, -0.5], upper: [-0.4, 0.5]}
  - {lower: [0.4, -0.5], upper: [0.6, 0.5]}
  - {lower: [0.6, -0.1], upper: [0.8, 0.1]}
obstacles:
  - {lower: [1.5, -1], upper: [2, 1]}
max_steps: 3
"""

#: q+ = q + u with a box of two-dimensional controls: U_{q,k} is a polygon, or on the
#: boundary of R_k a segment or a single point.
PLANE_YAML = """\
kind: affine
name: plane
system: {A: [[1, 0], [0, 1]], B: [[1, 0], [0, 1]]}
controls: {lower: [-0.2, -0.2], upper: [0.2, 0.2]}
domain: {lower: [-1, -1], upper: [1, 1]}
goal:
  - {lower: [-0.1, -0.1], upper: [0.1, 0.1]}
max_steps: 3
"""

#: A 3-D affine system: no funnel, no CSV or GeoJSON polygons, and another number of
#: state components than the hopper's.
CUBE_YAML = """\
kind: affine
name: cube
system: {A: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], B: [[1], [0], [0]]}
controls: {lower: [-1], upper: [1]}
domain: {lower: [-2, -1, -1], upper: [2, 1, 1]}
goal:
  - {lower: [-0.5, -0.5, -0.5], upper: [0.5, 0.5, 0.5]}
max_steps: 1
"""


def bundled(name: str) -> str:
    """The text of the bundled scenario *name* (file stem)."""
    return (SCENARIOS / f"{name}.yaml").read_text(encoding="utf-8")


def as_course(text: str) -> str:
    """A one-obstacle hopper scenario written as a course of that one obstacle."""
    import yaml

    doc = yaml.safe_load(text)
    task = doc["task"]
    task["obstacles"] = [{"direction": task.pop("direction"), "segments": task.pop("obstacle")}]
    return yaml.safe_dump(doc, sort_keys=False)
#: A study's base (as data, the way a study file holds it inline): the gap of Figure 6(b)
#: with a short K, each scenario a few tens of milliseconds.
SWEEP_BASE = {
    "name": "gap",
    "hopper": {"apex_height": 0.65, "touchdown_height": 0.32, "stance_time": 0.2, "accel_limits": [-0.5, 0.5]},
    "task": {"direction": 1, "obstacle": [[[1.0, 0.32], [1.3, 0.32]]], "domain": {"x": [-1.0, 2.0], "xdot": [-1.5, 1.5]}, "max_steps": 4},
    "start": {"x": 0.2, "xdot": 0.8},
}

#: A study of four scenarios over it: two gap widths x a zip group of both accel limits.
SWEEP_SMALL = {
    "base": SWEEP_BASE,
    "axes": [
        {"key": "task.obstacle[0][1][0]", "values": [1.2, 1.4]},
        {"zip": [{"key": "hopper.accel_limits[0]", "from": -0.5, "to": -1.0, "num": 2}, {"key": "hopper.accel_limits[1]", "from": 0.5, "to": 1.0, "num": 2}]},
    ],
    "start": [{"x": 0.2, "xdot": 0.8}, [-0.5, 0.0]],
}
