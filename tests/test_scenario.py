"""Tests of navreach.scenario: YAML scenario files to validated scenario objects."""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import hashlib
import os
import re
import signal
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

import navreach.scenario as scenario_module
from navreach.errors import ScenarioError, UnsupportedError
from navreach.scenario import (
    DEFAULT_GRAVITY,
    MAX_MAGNITUDE,
    MAX_NESTING,
    MAX_STEPS,
    AffineModel,
    Halfspaces,
    HopperModel,
    Obstacle,
    Segment,
    load_scenario,
    parse_scenario,
)

from texts import TINY_YAML

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"

HOPPER: dict[str, Any] = {
    "name": "gap",
    "description": "Leap a 0.3 m gap from a running start",
    "gravity": 9.81,
    "hopper": {
        "apex_height": 0.65,
        "touchdown_height": 0.32,
        "stance_time": 0.2,
        "accel_limits": [-0.5, 0.5],
    },
    "task": {
        "direction": 1,
        "obstacle": [[[1.0, 0.32], [1.3, 0.32]]],
        "domain": {"x": [-1.0, 2.0], "xdot": [-1.5, 1.5]},
        "max_steps": 20,
    },
    "terrain": [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.5, 0.0]],
}

AFFINE: dict[str, Any] = {
    "kind": "affine",
    "name": "double-integrator",
    "system": {"A": [[1, 1], [0, 1]], "B": [[0.5], [1]], "c": [0, 0]},
    "controls": {"lower": [-1], "upper": [1]},
    "domain": {"lower": [-5, -2], "upper": [5, 2]},
    "goal": [{"lower": [-0.5, -0.5], "upper": [0.5, 0.5]}],
    "obstacles": [{"A": [[1, 0]], "b": [-3]}],
    "max_steps": 10,
}

DELETE = object()


def changed(doc: dict[str, Any], path: str, value: Any) -> str:
    """*doc* as YAML text with the value at the dotted *path* replaced (or deleted)."""
    doc = copy.deepcopy(doc)
    *parents, last = path.split(".")
    node = doc
    for part in parents:
        node = node[part]
    if value is DELETE:
        del node[last]
    else:
        node[last] = value
    return yaml.safe_dump(doc, sort_keys=False)


def load_error(tmp_path: Path, text: str) -> ScenarioError:
    """The error of loading *text* from a file, checked to be one line naming the file."""
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    error = info.value
    message = str(error)
    assert message.startswith(f"{path}: ")
    assert "\n" not in message
    assert error.source == str(path)
    return error


def segments(*segs: Any) -> list[Any]:
    return [[list(p), list(q)] for p, q in segs]


# -- bad hopper input --------------------------------------------------------------------

HOPPER_CASES = [
    # YAML and structure
    ("syntax", "hopper: {apex_height: 0.65\ntask: [", "", "invalid YAML at line"),
    ("tab-indent", "name: gap\n\tdescription: x\n", "", "invalid YAML at line 2"),
    ("duplicate-key", "name: a\nname: b\n", "", "duplicate key 'name'"),
    ("top-list", "- 1\n- 2\n", "", "top level must be a mapping"),
    ("top-scalar", "just text\n", "", "top level must be a mapping"),
    ("empty-file", "", "", "top level must be a mapping"),
    ("unknown-top", changed(HOPPER, "colour", "red"), "colour", "unknown key; expected one of: hopper, task"),
    ("non-string-key", changed(HOPPER, "name", "gap") + "1: x\n", "1", "unknown key"),
    ("unknown-hopper", changed(HOPPER, "hopper.apex", 0.6), "hopper.apex", "unknown key; expected one of: touchdown_height"),
    ("unknown-task", changed(HOPPER, "task.sigma", 1), "task.sigma", "unknown key"),
    ("unknown-domain", changed(HOPPER, "task.domain.y", [0, 1]), "task.domain.y", "expected one of: x, xdot"),
    ("missing-hopper", changed(HOPPER, "hopper", DELETE), "hopper", "missing required key"),
    ("missing-task", changed(HOPPER, "task", DELETE), "task", "missing required key"),
    ("missing-apex", changed(HOPPER, "hopper.apex_height", DELETE), "hopper.apex_height", "missing required key"),
    ("missing-stance", changed(HOPPER, "hopper.stance_time", DELETE), "hopper.stance_time", "missing required key"),
    ("missing-limits", changed(HOPPER, "hopper.accel_limits", DELETE), "hopper.accel_limits", "missing required key"),
    ("missing-direction", changed(HOPPER, "task.direction", DELETE), "task.direction", "missing required key"),
    ("missing-obstacle", changed(HOPPER, "task.obstacle", DELETE), "task.obstacle", "missing required key"),
    ("missing-max-steps", changed(HOPPER, "task.max_steps", DELETE), "task.max_steps", "missing required key"),
    ("missing-xdot", changed(HOPPER, "task.domain.xdot", DELETE), "task.domain.xdot", "missing required key"),
    ("hopper-not-mapping", changed(HOPPER, "hopper", [0.65]), "hopper", "must be a mapping"),
    ("kind-unknown", changed(HOPPER, "kind", "linear"), "kind", "must be one of: hopper, affine"),
    ("kind-not-string", changed(HOPPER, "kind", 1), "kind", "must be one of"),
    # number types
    ("apex-bool", changed(HOPPER, "hopper.apex_height", True), "hopper.apex_height", "must be a number, got the boolean true"),
    ("apex-string", changed(HOPPER, "hopper.apex_height", "high"), "hopper.apex_height", "must be a number, got the text 'high'"),
    ("apex-null", changed(HOPPER, "hopper.apex_height", None), "hopper.apex_height", "must be a number"),
    ("apex-list", changed(HOPPER, "hopper.apex_height", [0.65]), "hopper.apex_height", "must be a number"),
    ("stance-exponent-text", changed(HOPPER, "hopper.stance_time", "2e-1"), "hopper.stance_time", "write 1.0e-3, not 1e-3"),
    (
        "stance-exponent-unquoted",
        changed(HOPPER, "name", "gap").replace("stance_time: 0.2", "stance_time: 2e-1"),
        "hopper.stance_time",
        "got the text '2e-1' (YAML reads an exponent number without a decimal point as text",
    ),
    ("apex-inf", changed(HOPPER, "hopper.apex_height", float("inf")), "hopper.apex_height", "must be finite"),
    ("touchdown-nan", changed(HOPPER, "hopper.touchdown_height", float("nan")), "hopper.touchdown_height", "must be finite"),
    ("gravity-string", changed(HOPPER, "gravity", "9.81 m/s^2"), "gravity", "must be a number"),
    # hopper values
    ("apex-below-touchdown", changed(HOPPER, "hopper.apex_height", 0.31), "hopper.touchdown_height", "must be below apex_height (0.31)"),
    (
        "apex-at-obstacle",
        changed(HOPPER, "task.obstacle", segments(((1.0, 0.32), (1.3, 0.65)))),
        "hopper.apex_height",
        "must be above every obstacle endpoint (task.obstacle[0] reaches y = 0.65)",
    ),
    (
        "apex-below-second-segment",
        changed(HOPPER, "task.obstacle", segments(((1.0, 0.32), (1.1, 0.32)), ((1.1, 0.32), (1.3, 0.7)))),
        "hopper.apex_height",
        "must be above every obstacle endpoint (task.obstacle[1] reaches y = 0.7)",
    ),
    ("touchdown-at-apex", changed(HOPPER, "hopper.touchdown_height", 0.65), "hopper.touchdown_height", "must be below apex_height"),
    ("stance-zero", changed(HOPPER, "hopper.stance_time", 0), "hopper.stance_time", "must be positive"),
    ("stance-negative", changed(HOPPER, "hopper.stance_time", -0.2), "hopper.stance_time", "must be positive"),
    ("gravity-zero", changed(HOPPER, "gravity", 0.0), "gravity", "must be positive"),
    ("gravity-negative", changed(HOPPER, "gravity", -9.81), "gravity", "must be positive"),
    ("limits-short", changed(HOPPER, "hopper.accel_limits", [0.5]), "hopper.accel_limits", "must be a list of 2 numbers [u_min, u_max]"),
    ("limits-long", changed(HOPPER, "hopper.accel_limits", [-1, 0, 1]), "hopper.accel_limits", "must be a list of 2 numbers"),
    ("limits-scalar", changed(HOPPER, "hopper.accel_limits", 0.5), "hopper.accel_limits", "must be a list of 2 numbers"),
    ("limits-bool", changed(HOPPER, "hopper.accel_limits", [-0.5, True]), "hopper.accel_limits[1]", "must be a number"),
    ("limits-reversed", changed(HOPPER, "hopper.accel_limits", [0.5, -0.5]), "hopper.accel_limits", "empty range"),
    ("limits-positive", changed(HOPPER, "hopper.accel_limits", [0.1, 0.5]), "hopper.accel_limits", "must contain 0"),
    ("limits-negative", changed(HOPPER, "hopper.accel_limits", [-0.5, -0.1]), "hopper.accel_limits", "must contain 0"),
    # task values
    ("direction-zero", changed(HOPPER, "task.direction", 0), "task.direction", "must be 1"),
    ("direction-two", changed(HOPPER, "task.direction", 2), "task.direction", "must be 1"),
    ("direction-float", changed(HOPPER, "task.direction", 1.0), "task.direction", "must be 1"),
    ("direction-bool", changed(HOPPER, "task.direction", True), "task.direction", "must be 1"),
    ("direction-text", changed(HOPPER, "task.direction", "forwards"), "task.direction", "must be 1"),
    ("obstacle-empty", changed(HOPPER, "task.obstacle", []), "task.obstacle", "must be a non-empty list"),
    ("obstacle-mapping", changed(HOPPER, "task.obstacle", {"start": [1, 0]}), "task.obstacle", "must be a non-empty list"),
    ("segment-one-point", changed(HOPPER, "task.obstacle", [[[1.0, 0.32]]]), "task.obstacle[0]", "must be a segment"),
    ("segment-three-points", changed(HOPPER, "task.obstacle", [[[1, 0], [2, 0], [3, 0]]]), "task.obstacle[0]", "must be a segment"),
    ("segment-number", changed(HOPPER, "task.obstacle", [1.0]), "task.obstacle[0]", "must be a segment"),
    ("segment-flat", changed(HOPPER, "task.obstacle", [[1.0, 0.32]]), "task.obstacle[0][0]", "must be a list of 2 numbers [x, y]"),
    ("point-short", changed(HOPPER, "task.obstacle", [[[1.0, 0.32], [1.3]]]), "task.obstacle[0][1]", "must be a list of 2 numbers"),
    ("coordinate-text", changed(HOPPER, "task.obstacle", [[[1.0, 0.32], ["a", 0.32]]]), "task.obstacle[0][1][0]", "must be a number"),
    ("coordinate-inf", changed(HOPPER, "task.obstacle", [[[1.0, 0.32], [float("inf"), 0.32]]]), "task.obstacle[0][1][0]", "must be finite"),
    ("segment-zero-length", changed(HOPPER, "task.obstacle", [[[1.0, 0.32], [1, 0.32]]]), "task.obstacle[0]", "has zero length"),
    ("domain-not-mapping", changed(HOPPER, "task.domain", [[-1, 2], [-1, 1]]), "task.domain", "must be a mapping"),
    ("domain-reversed", changed(HOPPER, "task.domain.x", [2.0, -1.0]), "task.domain.x", "empty interval"),
    ("domain-point", changed(HOPPER, "task.domain.xdot", [1.0, 1.0]), "task.domain.xdot", "empty interval"),
    ("domain-short", changed(HOPPER, "task.domain.x", [2.0]), "task.domain.x", "must be a list of 2 numbers [lo, hi]"),
    ("domain-nan", changed(HOPPER, "task.domain.x", [float("nan"), 2.0]), "task.domain.x[0]", "must be finite"),
    ("max-steps-zero", changed(HOPPER, "task.max_steps", 0), "task.max_steps", "must be an integer >= 1"),
    ("max-steps-negative", changed(HOPPER, "task.max_steps", -3), "task.max_steps", "must be an integer >= 1"),
    ("max-steps-float", changed(HOPPER, "task.max_steps", 3.0), "task.max_steps", "must be an integer >= 1, got 3.0"),
    ("max-steps-bool", changed(HOPPER, "task.max_steps", True), "task.max_steps", "must be an integer >= 1"),
    ("max-steps-text", changed(HOPPER, "task.max_steps", "20"), "task.max_steps", "must be an integer >= 1"),
    # terrain, names, start, metric
    ("terrain-one-point", changed(HOPPER, "terrain", [[0.0, 0.0]]), "terrain", "at least 2 points"),
    ("terrain-scalar", changed(HOPPER, "terrain", 0.0), "terrain", "at least 2 points"),
    ("terrain-bad-point", changed(HOPPER, "terrain", [[0.0, 0.0], [1.0]]), "terrain[1]", "must be a list of 2 numbers [x, y]"),
    ("terrain-inf", changed(HOPPER, "terrain", [[0.0, 0.0], [1.0, float("-inf")]]), "terrain[1][1]", "must be finite"),
    ("name-empty", changed(HOPPER, "name", ""), "name", "must not be empty"),
    ("name-number", changed(HOPPER, "name", 3), "name", "must be a string"),
    ("description-list", changed(HOPPER, "description", ["a"]), "description", "must be a string"),
    ("description-null", changed(HOPPER, "description", None), "description", "must be a string"),
    ("start-list", changed(HOPPER, "start", [0.0, 0.0]), "start", "must be a mapping"),
    ("start-missing", changed(HOPPER, "start", {"x": 0.0}), "start.xdot", "missing required key"),
    ("start-unknown", changed(HOPPER, "start", {"x": 0.0, "xdot": 0.0, "y": 0.65}), "start.y", "unknown key"),
    ("start-outside", changed(HOPPER, "start", {"x": 3.0, "xdot": 0.0}), "start.x", "outside task.domain.x"),
    ("start-text", changed(HOPPER, "start", {"x": 0.0, "xdot": "fast"}), "start.xdot", "must be a number"),
    ("metric-short", changed(HOPPER, "metric", [1.0]), "metric", "must be a list of 2 numbers"),
    ("metric-zero", changed(HOPPER, "metric", [1.0, 0.0]), "metric[1]", "must be positive"),
    ("metric-negative", changed(HOPPER, "metric", [-1.0, 1.0]), "metric[0]", "must be positive"),
    # the disturbance box W
    ("disturbance-list", changed(HOPPER, "disturbance", [0.01, 0.01]), "disturbance", "must be a mapping"),
    ("disturbance-missing", changed(HOPPER, "disturbance", {"x": [-0.01, 0.01]}), "disturbance.xdot", "missing required key"),
    ("disturbance-unknown", changed(HOPPER, "disturbance", {"x": [0, 0], "xdot": [0, 0], "y": [0, 0]}), "disturbance.y", "unknown key"),
    ("disturbance-empty", changed(HOPPER, "disturbance", {"x": [0.01, -0.01], "xdot": [0, 0]}), "disturbance.x", "empty interval"),
    ("disturbance-scalar", changed(HOPPER, "disturbance", {"x": 0.01, "xdot": [0, 0]}), "disturbance.x", "must be a list of 2 numbers [lo, hi]"),
    ("disturbance-text", changed(HOPPER, "disturbance", {"x": [0, 0], "xdot": [0, "big"]}), "disturbance.xdot[1]", "must be a number"),
]


@pytest.mark.parametrize(("text", "key", "phrase"), [case[1:] for case in HOPPER_CASES], ids=[case[0] for case in HOPPER_CASES])
def test_bad_hopper_input(tmp_path: Path, text: str, key: str, phrase: str) -> None:
    error = load_error(tmp_path, text)
    assert error.key == key
    assert phrase in error.problem


def test_yaml_error_reports_line(tmp_path: Path) -> None:
    error = load_error(tmp_path, "name: gap\nhopper: {apex_height: 0.65\n")
    assert error.key == ""
    assert "line 3" in error.problem


def test_unknown_key_lists_allowed_keys() -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(changed(HOPPER, "hopper.apex", 0.6), "gap.yaml")
    assert str(info.value) == (
        "gap.yaml: hopper.apex: unknown key; expected one of: "
        "touchdown_height, stance_time, accel_limits, apex_height, apex_heights, leg_length, max_height_change"
    )


def test_apex_message_matches_documentation() -> None:
    text = changed(HOPPER, "task.obstacle", segments(((1.0, 0.32), (1.3, 0.7))))
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "gap.yaml")
    assert str(info.value) == (
        "gap.yaml: hopper.apex_height: must be above every obstacle endpoint (task.obstacle[0] reaches y = 0.7)"
    )


# -- apex-height modes -------------------------------------------------------------------


def with_heights(heights: Any, **hopper: Any) -> dict[str, Any]:
    """The gap scenario with ``hopper.apex_heights`` instead of ``apex_height``."""
    doc = copy.deepcopy(HOPPER)
    del doc["hopper"]["apex_height"]
    doc["hopper"]["apex_heights"] = heights
    doc["hopper"].update(hopper)
    return doc


HEIGHTS = with_heights([0.65, 0.85])

HEIGHT_CASES = [
    ("unsorted", with_heights([0.85, 0.65]), "hopper.apex_heights[1]", "0.65 is below hopper.apex_heights[0] = 0.85"),
    ("repeated", with_heights([0.65, 0.65]), "hopper.apex_heights[1]", "0.65 repeats hopper.apex_heights[0]"),
    ("empty", with_heights([]), "hopper.apex_heights", "must be a non-empty list of apex heights"),
    ("scalar", with_heights(0.65), "hopper.apex_heights", "must be a non-empty list of apex heights"),
    ("text", with_heights([0.65, "high"]), "hopper.apex_heights[1]", "must be a number"),
    ("below-touchdown", with_heights([0.3, 0.85]), "hopper.apex_heights[0]", "must be above touchdown_height (0.32)"),
    (
        "below-obstacle",
        yaml.safe_load(changed(with_heights([0.5, 0.85]), "task.obstacle", segments(((1.0, 0.32), (1.3, 0.6))))),
        "hopper.apex_heights[0]",
        "must be above every obstacle endpoint (task.obstacle[0] reaches y = 0.6)",
    ),
    ("both", with_heights([0.65, 0.85], apex_height=0.65), "hopper.apex_heights", "give either apex_height"),
    ("neither", yaml.safe_load(changed(HOPPER, "hopper.apex_height", DELETE)), "hopper.apex_height", "missing required key"),
    ("change-zero", with_heights([0.65, 0.85], max_height_change=0), "hopper.max_height_change", "must be positive"),
    ("change-without-heights", yaml.safe_load(changed(HOPPER, "hopper.max_height_change", 0.1)), "hopper.max_height_change", "only for apex-height modes"),
    ("start-height-unknown", yaml.safe_load(changed(HEIGHTS, "start", {"x": 0.0, "xdot": 0.0, "height": 0.7})), "start.height", "0.7 is not one of hopper.apex_heights (0.65, 0.85)"),
    ("start-height-without-heights", yaml.safe_load(changed(HOPPER, "start", {"x": 0.0, "xdot": 0.0, "height": 0.65})), "start.height", "only for apex-height modes"),
]


@pytest.mark.parametrize(("doc", "key", "phrase"), [case[1:] for case in HEIGHT_CASES], ids=[case[0] for case in HEIGHT_CASES])
def test_bad_apex_heights(tmp_path: Path, doc: dict[str, Any], key: str, phrase: str) -> None:
    error = load_error(tmp_path, yaml.safe_dump(doc))
    assert error.key == key
    assert phrase in error.problem


def test_apex_heights_are_read_as_modes() -> None:
    doc = yaml.safe_load(changed(with_heights([0.65, 0.75, 0.85], max_height_change=0.1), "start", {"x": 0.0, "xdot": 0.3, "height": 0.75}))
    scenario = parse_scenario(yaml.safe_dump(doc))
    model = scenario.hopper
    assert model is not None and scenario.heights == model.heights == model.apex_heights == (0.65, 0.75, 0.85)
    assert (model.apex_height, model.max_height_change, model.start_height) == (0.65, 0.1, 0.75)
    # One constant apex height is no mode scenario, though it has one height.
    single = parse_scenario(yaml.safe_dump(HOPPER))
    assert single.heights is None and single.hopper is not None and single.hopper.heights == (0.65,)
    assert parse_scenario(yaml.safe_dump(with_heights([0.65]))).heights == (0.65,)


def test_apex_heights_read_for_courses() -> None:
    doc = with_heights([0.65, 0.85])
    task = doc["task"]
    task["obstacles"] = [{"direction": task.pop("direction"), "segments": task.pop("obstacle")}]
    scenario = parse_scenario(yaml.safe_dump(doc))
    assert scenario.course is not None and scenario.heights == (0.65, 0.85)


# -- bad affine input --------------------------------------------------------------------

AFFINE_CASES = [
    ("unknown-top", changed(AFFINE, "gravity", 9.81), "gravity", "unknown key"),
    ("hopper-key", changed(AFFINE, "task", {}), "task", "unknown key"),
    ("missing-system", changed(AFFINE, "system", DELETE), "system", "missing required key"),
    ("missing-goal", changed(AFFINE, "goal", DELETE), "goal", "missing required key"),
    ("missing-B", changed(AFFINE, "system.B", DELETE), "system.B", "missing required key"),
    ("unknown-system", changed(AFFINE, "system.D", [[0]]), "system.D", "unknown key; expected one of: A, B, c"),
    # shapes
    ("A-empty", changed(AFFINE, "system.A", []), "system.A", "must be a non-empty list of rows"),
    ("A-scalar", changed(AFFINE, "system.A", 1), "system.A", "must be a non-empty list of rows"),
    ("A-not-square", changed(AFFINE, "system.A", [[1, 1]]), "system.A", "must be square, got 1 x 2"),
    ("A-ragged", changed(AFFINE, "system.A", [[1, 1], [0]]), "system.A[1]", "must be a list of 2 numbers"),
    ("A-empty-row", changed(AFFINE, "system.A", [[], []]), "system.A[0]", "must be a non-empty list of numbers"),
    ("A-flat", changed(AFFINE, "system.A", [1, 1]), "system.A[0]", "must be a non-empty list of numbers"),
    ("A-bool", changed(AFFINE, "system.A", [[1, True], [0, 1]]), "system.A[0][1]", "must be a number"),
    ("A-nan", changed(AFFINE, "system.A", [[1, float("nan")], [0, 1]]), "system.A[0][1]", "must be finite"),
    ("B-rows", changed(AFFINE, "system.B", [[0.5]]), "system.B", "must have 2 rows"),
    ("B-ragged", changed(AFFINE, "system.B", [[0.5], [1, 0]]), "system.B[1]", "must be a list of 1 number,"),
    ("B-no-columns", changed(AFFINE, "system.B", [[], []]), "system.B[0]", "must be a non-empty list of numbers"),
    ("c-length", changed(AFFINE, "system.c", [0, 0, 0]), "system.c", "must be a list of 2 numbers"),
    ("controls-columns", changed(AFFINE, "controls", {"A": [[1, 0]], "b": [1]}), "controls.A[0]", "must be a list of 1 number,"),
    ("controls-b-length", changed(AFFINE, "controls", {"A": [[1], [-1]], "b": [1]}), "controls.b", "must be a list of 2 numbers"),
    ("domain-columns", changed(AFFINE, "domain", {"A": [[1, 0, 0]], "b": [1]}), "domain.A[0]", "must be a list of 2 numbers"),
    ("goal-columns", changed(AFFINE, "goal", [{"A": [[1]], "b": [1]}]), "goal[0].A[0]", "must be a list of 2 numbers"),
    ("obstacle-b-length", changed(AFFINE, "obstacles", [{"A": [[1, 0]], "b": [1, 2]}]), "obstacles[0].b", "must be a list of 1 number,"),
    ("box-lower-length", changed(AFFINE, "domain", {"lower": [-5], "upper": [5, 2]}), "domain.lower", "must be a list of 2 numbers"),
    ("box-upper-length", changed(AFFINE, "controls", {"lower": [-1], "upper": [1, 1]}), "controls.upper", "must be a list of 1 number,"),
    # polytope forms
    ("both-forms", changed(AFFINE, "domain", {"A": [[1, 0]], "b": [1], "lower": [0, 0], "upper": [1, 1]}), "domain", "not both"),
    ("no-form", changed(AFFINE, "domain", {}), "domain", "must be a polytope"),
    ("polytope-list", changed(AFFINE, "domain", [[-5, 5], [-2, 2]]), "domain", "must be a mapping"),
    ("polytope-unknown", changed(AFFINE, "domain", {"lo": [0, 0]}), "domain.lo", "unknown key"),
    ("missing-b", changed(AFFINE, "domain", {"A": [[1, 0]]}), "domain.b", "missing required key"),
    ("missing-upper", changed(AFFINE, "goal", [{"lower": [0, 0]}]), "goal[0].upper", "missing required key"),
    ("zero-row", changed(AFFINE, "obstacles", [{"A": [[0, 0]], "b": [1]}]), "obstacles[0].A[0]", "is all zero"),
    ("zero-row-controls", changed(AFFINE, "controls", {"A": [[1], [0]], "b": [1, 1]}), "controls.A[1]", "is all zero"),
    ("domain-box-flat", changed(AFFINE, "domain", {"lower": [-5, 2], "upper": [5, 2]}), "domain", "empty interval in coordinate 1"),
    ("domain-box-reversed", changed(AFFINE, "domain", {"lower": [5, -2], "upper": [-5, 2]}), "domain", "empty interval in coordinate 0"),
    ("goal-box-flat", changed(AFFINE, "goal", [{"lower": [0, 0], "upper": [0, 1]}]), "goal[0]", "empty interval"),
    ("obstacle-box-flat", changed(AFFINE, "obstacles", [{"lower": [0, 0], "upper": [1, 0]}]), "obstacles[0]", "empty interval"),
    ("controls-box-reversed", changed(AFFINE, "controls", {"lower": [1], "upper": [-1]}), "controls", "empty interval"),
    # LP checks
    ("domain-unbounded", changed(AFFINE, "domain", {"A": [[1, 0], [0, 1], [0, -1]], "b": [5, 2, 2]}), "domain", "is unbounded"),
    ("domain-empty", changed(AFFINE, "domain", {"A": [[1, 0], [-1, 0], [0, 1], [0, -1]], "b": [-1, -1, 1, 1]}), "domain", "is empty"),
    ("domain-thin", changed(AFFINE, "domain", {"A": [[1, 0], [-1, 0], [0, 1], [0, -1]], "b": [0, 0, 1, 1]}), "domain", "has empty interior"),
    ("controls-unbounded", changed(AFFINE, "controls", {"A": [[1]], "b": [1]}), "controls", "is unbounded"),
    ("controls-empty", changed(AFFINE, "controls", {"A": [[1], [-1]], "b": [-1, -1]}), "controls", "is empty"),
    ("goal-list-empty", changed(AFFINE, "goal", []), "goal", "must be a non-empty list of polytopes"),
    ("goal-not-list", changed(AFFINE, "goal", {"lower": [0, 0], "upper": [1, 1]}), "goal", "must be a non-empty list of polytopes"),
    ("goal-empty", changed(AFFINE, "goal", [{"A": [[1, 0], [-1, 0]], "b": [-1, -1]}]), "goal[0]", "is empty"),
    ("goal-thin", changed(AFFINE, "goal", [{"A": [[1, 1], [-1, -1]], "b": [1, -1]}]), "goal[0]", "has empty interior"),
    ("obstacle-empty", changed(AFFINE, "obstacles", [{"lower": [0, 0], "upper": [1, 1]}, {"A": [[0, 1], [0, -1]], "b": [0, -1]}]), "obstacles[1]", "is empty"),
    ("obstacles-not-list", changed(AFFINE, "obstacles", None), "obstacles", "must be a list of polytopes"),
    # names, start, metric, max_steps
    ("state-names-length", changed(AFFINE, "state_names", ["p"]), "state_names", "must be a list of 2 strings"),
    ("state-names-duplicate", changed(AFFINE, "state_names", ["p", "p"]), "state_names[1]", "duplicate name 'p'"),
    ("state-names-empty", changed(AFFINE, "state_names", ["", "v"]), "state_names[0]", "must not be empty"),
    ("state-names-number", changed(AFFINE, "state_names", ["p", 2]), "state_names[1]", "must be a string"),
    ("control-names-length", changed(AFFINE, "control_names", ["a", "b"]), "control_names", "must be a list of 1 string,"),
    ("units-length", changed(AFFINE, "units", ["m"]), "units", "must be a list of 2 strings"),
    ("units-number", changed(AFFINE, "units", ["m", 1]), "units[1]", "must be a string"),
    ("start-length", changed(AFFINE, "start", [0, 0, 0]), "start", "must be a list of 2 numbers"),
    ("start-outside", changed(AFFINE, "start", [6, 0]), "start", "outside the domain"),
    ("start-mapping", changed(AFFINE, "start", {"p": 0, "v": 0}), "start", "must be a list of 2 numbers"),
    ("metric-length", changed(AFFINE, "metric", [1, 1, 1]), "metric", "must be a list of 2 numbers"),
    ("metric-zero", changed(AFFINE, "metric", [0, 1]), "metric[0]", "must be positive"),
    ("max-steps-missing", changed(AFFINE, "max_steps", DELETE), "max_steps", "missing required key"),
    ("max-steps-float", changed(AFFINE, "max_steps", 2.5), "max_steps", "must be an integer >= 1"),
    # the disturbance polytope W
    ("disturbance-box-empty", changed(AFFINE, "disturbance", {"lower": [0, 0.1], "upper": [0, 0]}), "disturbance", "empty interval in coordinate 1"),
    ("disturbance-unbounded", changed(AFFINE, "disturbance", {"A": [[1, 0]], "b": [0.1]}), "disturbance", "is unbounded"),
    ("disturbance-empty", changed(AFFINE, "disturbance", {"A": [[1, 0], [-1, 0], [0, 1], [0, -1]], "b": [-1, -1, 1, 1]}), "disturbance", "is empty"),
    ("disturbance-dimension", changed(AFFINE, "disturbance", {"lower": [0], "upper": [0]}), "disturbance.lower", "must be a list of 2 numbers"),
    ("disturbance-keys", changed(AFFINE, "disturbance", {"x": [0, 0]}), "disturbance.x", "unknown key"),
]


@pytest.mark.parametrize(("text", "key", "phrase"), [case[1:] for case in AFFINE_CASES], ids=[case[0] for case in AFFINE_CASES])
def test_bad_affine_input(tmp_path: Path, text: str, key: str, phrase: str) -> None:
    error = load_error(tmp_path, text)
    assert error.key == key
    assert phrase in error.problem


# -- files ---------------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "absent.yaml"
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key == ""
    assert str(info.value).startswith(f"{path}: cannot read file: ")
    assert "\n" not in str(info.value)


def test_directory_is_not_readable(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="cannot read file"):
        load_scenario(tmp_path)


def test_non_utf8_file(tmp_path: Path) -> None:
    path = tmp_path / "latin1.yaml"
    path.write_bytes(changed(HOPPER, "description", "x").encode("utf-8") + b"# caf\xe9\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key == ""
    assert "cannot read file: not UTF-8" in info.value.problem


def test_text_and_sha256_round_trip(tmp_path: Path) -> None:
    text = "# Ünïcode comment\r\n" + changed(HOPPER, "description", "Sprung über die Lücke").replace("\n", "\r\n")
    data = text.encode("utf-8")
    path = tmp_path / "crlf.yaml"
    path.write_bytes(data)
    scenario = load_scenario(path)
    assert scenario.text == text
    assert scenario.sha256 == hashlib.sha256(data).hexdigest()
    assert scenario.description == "Sprung über die Lücke"
    assert parse_scenario(scenario.text) == dataclasses.replace(scenario, source="<string>")


@pytest.mark.parametrize("stem", ["gap", "ledge", "hurdle"])
def test_bundled_hopper_scenarios(stem: str) -> None:
    scenario = load_scenario(SCENARIOS / f"{stem}.yaml")
    assert scenario.kind == "hopper"
    assert scenario.name == stem
    assert scenario.warnings == ()
    model = scenario.hopper
    assert isinstance(model, HopperModel)
    assert scenario.affine is None
    # The parameters of every experiment in Section 5.
    assert (model.apex_height, model.touchdown_height, model.stance_time) == (0.65, 0.32, 0.2)
    assert model.accel_limits == (-0.5, 0.5)
    assert model.gravity == 9.81
    assert model.direction == 1
    assert model.domain == ((-1.0, 2.0), (-1.5, 1.5))
    assert scenario.max_steps == 20
    assert model.terrain is not None and len(model.terrain) >= 2
    assert scenario.start is not None
    # The encoded segment reaches a leg length (the touchdown height) above the terrain it spans.
    for segment in model.obstacle:
        assert segment.start < segment.end
        assert max(segment.start[1], segment.end[1]) < model.apex_height


def test_gap_scenario_values() -> None:
    scenario = load_scenario(SCENARIOS / "gap.yaml")
    assert scenario.description == "Leap a 0.3 m gap from a running start"
    assert scenario.hopper is not None
    assert scenario.hopper.obstacle == (Segment((1.0, 0.32), (1.3, 0.32)),)
    assert scenario.hopper.terrain == ((-1.5, 0.0), (1.0, 0.0), (1.0, -0.6), (1.3, -0.6), (1.3, 0.0), (2.5, 0.0))
    assert scenario.start == (-0.5, 0.3)
    assert scenario.state_names == ("x", "xdot")
    assert scenario.control_names == ("u",)
    assert scenario.units == ("m", "m/s")


def test_bundled_double_integrator() -> None:
    scenario = load_scenario(SCENARIOS / "double_integrator.yaml")
    assert scenario.kind == "affine"
    assert scenario.name == "double-integrator"
    assert scenario.hopper is None
    model = scenario.affine
    assert isinstance(model, AffineModel)
    assert model.A == ((1, 1), (0, 1))
    assert model.B == ((0.5,), (1,))
    assert model.controls == Halfspaces.box([-1], [1])
    assert model.domain == Halfspaces.box([-5, -2], [5, 2])
    assert model.goal == (Halfspaces.box([-0.5, -0.5], [0.5, 0.5]),)
    assert model.obstacles == (Halfspaces(((1, 0),), (-3,)),)
    assert scenario.state_names == ("p", "v")
    assert scenario.control_names == ("a",)
    assert scenario.units == ("m", "m/s")
    assert scenario.max_steps == 10


# -- defaults, warnings, values ------------------------------------------------------------


def test_hopper_defaults(tmp_path: Path) -> None:
    doc = copy.deepcopy(HOPPER)
    for key in ("name", "description", "gravity", "terrain"):
        del doc[key]
    path = tmp_path / "plain-gap.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    scenario = load_scenario(path)
    assert scenario.name == "plain-gap"
    assert scenario.description == ""
    assert scenario.kind == "hopper"
    assert scenario.hopper is not None
    assert scenario.hopper.gravity == DEFAULT_GRAVITY == 9.81
    assert scenario.hopper.terrain is None
    assert scenario.start is None
    assert scenario.metric == (1.0, 1.0)
    assert scenario.warnings == ()
    assert scenario.source == str(path)
    assert parse_scenario(yaml.safe_dump(doc)).name == "scenario"


def test_affine_defaults() -> None:
    doc = copy.deepcopy(AFFINE)
    del doc["obstacles"], doc["system"]["c"], doc["name"]
    scenario = parse_scenario(yaml.safe_dump(doc), "di.yaml")
    assert scenario.name == "di"
    assert scenario.affine is not None
    assert scenario.affine.c == (0.0, 0.0)
    assert scenario.affine.obstacles == ()
    assert scenario.state_names == ("q1", "q2")
    assert scenario.control_names == ("u1",)
    assert scenario.units == ("", "")
    assert scenario.metric == (1.0, 1.0)
    assert scenario.start is None


def test_affine_optional_values() -> None:
    doc = copy.deepcopy(AFFINE)
    doc.update(start=[4.0, 0.0], metric=[2.0, 0.5], controls={"lower": [0], "upper": [0]})
    scenario = parse_scenario(yaml.safe_dump(doc))
    assert scenario.start == (4.0, 0.0)
    assert scenario.metric == (2.0, 0.5)
    # A single control value is a non-empty control set; affine controls need not contain 0.
    assert scenario.affine is not None
    assert scenario.affine.controls == Halfspaces.box([0], [0])
    doc["controls"] = {"lower": [0.5], "upper": [1]}
    assert parse_scenario(yaml.safe_dump(doc)).affine is not None


def test_unbounded_goal_and_obstacle_allowed() -> None:
    text = changed(AFFINE, "goal", [{"A": [[1, 0]], "b": [0.5]}])
    scenario = parse_scenario(text)
    assert scenario.affine is not None
    assert scenario.affine.goal == (Halfspaces(((1, 0),), (0.5,)),)


def test_numbers_kept_as_parsed() -> None:
    text = changed(HOPPER, "hopper.accel_limits", [-1, 1])
    scenario = parse_scenario(text)
    assert scenario.hopper is not None
    assert scenario.hopper.accel_limits == (-1, 1)
    assert all(type(u) is int for u in scenario.hopper.accel_limits)
    assert type(scenario.hopper.apex_height) is float


def test_direction_backwards() -> None:
    scenario = parse_scenario(changed(HOPPER, "task.direction", -1))
    assert scenario.hopper is not None
    assert scenario.hopper.direction == -1


def test_reordered_endpoints_warn() -> None:
    text = changed(HOPPER, "task.obstacle", segments(((1.0, 0.32), (1.3, 0.32)), ((1.3, 0.32), (1.0, 0.32)), ((1.0, 0.5), (1.0, 0.3))))
    scenario = parse_scenario(text, "gap.yaml")
    assert scenario.hopper is not None
    assert scenario.hopper.obstacle == (
        Segment((1.0, 0.32), (1.3, 0.32)),
        Segment((1.0, 0.32), (1.3, 0.32)),
        Segment((1.0, 0.3), (1.0, 0.5)),
    )
    assert scenario.warnings == (
        "task.obstacle[1]: endpoints were not in lexicographic order; reordered to [[1.0, 0.32], [1.3, 0.32]]",
        "task.obstacle[2]: endpoints were not in lexicographic order; reordered to [[1.0, 0.3], [1.0, 0.5]]",
    )


@given(
    st.tuples(st.floats(-10, 10), st.floats(-1, 0.6)),
    st.tuples(st.floats(-10, 10), st.floats(-1, 0.6)),
)
def test_endpoints_always_ordered(first: tuple[float, float], second: tuple[float, float]) -> None:
    text = changed(HOPPER, "task.obstacle", segments((first, second)))
    if first == second:
        with pytest.raises(ScenarioError, match="zero length"):
            parse_scenario(text)
        return
    scenario = parse_scenario(text)
    assert scenario.hopper is not None
    (segment,) = scenario.hopper.obstacle
    assert segment.start < segment.end
    assert {segment.start, segment.end} == {first, second}
    assert len(scenario.warnings) == (1 if second < first else 0)


def test_scenarios_are_hashable_values() -> None:
    one = load_scenario(SCENARIOS / "gap.yaml")
    two = load_scenario(SCENARIOS / "gap.yaml")
    assert one == two
    assert hash(one) == hash(two)
    with pytest.raises(AttributeError):
        one.max_steps = 3  # type: ignore[misc]


def test_with_max_steps() -> None:
    scenario = parse_scenario(changed(HOPPER, "name", "gap"), "gap.yaml")
    shorter = scenario.with_max_steps(5)
    assert shorter.max_steps == 5
    assert scenario.max_steps == 20
    assert shorter.text == scenario.text and shorter.sha256 == scenario.sha256
    assert shorter.hopper == scenario.hopper


@pytest.mark.parametrize("k", [0, -1, 2.0, True, "3"])
def test_with_max_steps_rejects(k: Any) -> None:
    scenario = parse_scenario(yaml.safe_dump(AFFINE), "di.yaml")
    with pytest.raises(ScenarioError) as info:
        scenario.with_max_steps(k)
    assert info.value.key == "max_steps"
    assert str(info.value).startswith("di.yaml: max_steps: must be an integer >= 1")


# -- Halfspaces ----------------------------------------------------------------------------


def test_box_row_order() -> None:
    box = Halfspaces.box([-1, 0.0], [2, 3])
    assert box.A == ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
    assert box.b == (2, 1, 3, 0.0)
    assert str(box.b[3]) == "0.0"  # not -0.0
    assert box.dim == 2


def test_halfspaces_converts_lists_and_checks_shapes() -> None:
    poly = Halfspaces([[1, 0], [0, 1]], [1, 2])  # type: ignore[arg-type]
    assert poly.A == ((1, 0), (0, 1)) and poly.b == (1, 2)
    assert hash(poly) == hash(Halfspaces(((1, 0), (0, 1)), (1, 2)))
    with pytest.raises(ValueError):
        Halfspaces(((1, 0),), (1, 2))
    with pytest.raises(ValueError):
        Halfspaces(((1, 0), (1,)), (1, 2))
    with pytest.raises(ValueError):
        Halfspaces((), ())
    with pytest.raises(ValueError):
        Halfspaces.box([0], [1, 2])


def test_disturbance_is_optional_and_read_as_a_box_or_polytope() -> None:
    assert parse_scenario(changed(HOPPER, "name", "gap")).disturbance is None
    hop = parse_scenario(changed(HOPPER, "disturbance", {"x": [-0.02, 0.02], "xdot": [0, 0.03]}))
    assert hop.disturbance == Halfspaces.box([-0.02, 0], [0.02, 0.03])
    point = parse_scenario(changed(HOPPER, "disturbance", {"x": [0, 0], "xdot": [0, 0]}))
    assert point.disturbance == Halfspaces.box([0, 0], [0, 0])
    tri = {"A": [[-1, 0], [0, -1], [1, 1]], "b": [0.1, 0.1, 0.1]}
    aff = parse_scenario(changed(AFFINE, "disturbance", tri))
    assert aff.disturbance == Halfspaces(((-1, 0), (0, -1), (1, 1)), (0.1, 0.1, 0.1))
    seg = parse_scenario(changed(AFFINE, "disturbance", {"lower": [-0.1, 0], "upper": [0.1, 0]}))
    assert seg.disturbance == Halfspaces.box([-0.1, 0], [0.1, 0])


def test_bundled_robust_gap() -> None:
    robust = load_scenario(SCENARIOS / "gap-robust.yaml")
    nominal = load_scenario(SCENARIOS / "gap.yaml")
    assert robust.disturbance == Halfspaces.box([-0.01, -0.01], [0.01, 0.01])
    assert robust.hopper == nominal.hopper and robust.start == nominal.start


@pytest.mark.parametrize(
    "key, value, problem",
    [
        ("name", '"a\\0b"', "control character (U+0000)"),
        ("name", '"two\\nlines"', "one line of printable text"),
        ("name", '"\\ud800"', "surrogate (U+D800)"),
        ("description", '"bell \\a"', "control character (U+0007)"),
    ],
)
def test_text_keys_refuse_control_characters(key, value, problem) -> None:
    text = TINY_YAML.replace("name: tiny", f"{key}: {value}" if key == "name" else f"name: tiny\n{key}: {value}")
    with pytest.raises(ScenarioError, match=re.escape(problem)) as caught:
        parse_scenario(text, "t.yaml")
    assert str(caught.value).startswith(f"t.yaml: {key}: ")


def test_description_may_span_lines() -> None:
    text = TINY_YAML.replace("name: tiny", 'name: tiny\ndescription: "first\\n\\tsecond"')
    assert parse_scenario(text, "t.yaml").description == "first\n\tsecond"


# -- bounded input -------------------------------------------------------------------------


@contextlib.contextmanager
def deadline(seconds: int) -> Iterator[None]:
    """Fail instead of hanging when the block blocks (a read of a FIFO or of /dev/zero)."""

    def expire(signum: int, frame: Any) -> None:
        raise TimeoutError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def special_file_error(path: Path) -> ScenarioError:
    with deadline(20), pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key == ""
    assert "\n" not in str(info.value)
    return info.value


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_fifo_is_refused_without_reading(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    error = special_file_error(fifo)
    assert str(error) == f"{fifo}: cannot read file: it is a FIFO, not a regular file"


@pytest.mark.skipif(not Path("/dev/null").exists(), reason="no /dev/null on this system")
def test_device_is_refused_without_reading() -> None:
    # /dev/null stands for every device: /dev/zero is refused by the same test of the file
    # type, and a reader that regressed would fill memory from it instead of failing here.
    error = special_file_error(Path("/dev/null"))
    assert str(error) == "/dev/null: cannot read file: it is a character device, not a regular file"


def test_directory_is_named_as_such(tmp_path: Path) -> None:
    assert str(special_file_error(tmp_path)) == f"{tmp_path}: cannot read file: it is a folder, not a regular file"


def test_file_size_is_bounded(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert scenario_module.MAX_SCENARIO_BYTES == 2**20
    text = TINY_YAML + "# padding\n"
    path = tmp_path / "tiny.yaml"
    path.write_text(text, encoding="utf-8")
    monkeypatch.setattr(scenario_module, "MAX_SCENARIO_BYTES", len(text))
    assert load_scenario(path).name == "tiny"
    monkeypatch.setattr(scenario_module, "MAX_SCENARIO_BYTES", len(text) - 1)
    error = special_file_error(path)
    assert error.problem == "cannot read file: it is larger than 1 MiB, the most a scenario file may be"


def test_text_size_is_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    text = TINY_YAML.replace("name: tiny", "name: tinÿ")  # one character, two bytes
    monkeypatch.setattr(scenario_module, "MAX_SCENARIO_BYTES", len(text.encode("utf-8")))
    assert parse_scenario(text, "t.yaml").name == "tinÿ"
    monkeypatch.setattr(scenario_module, "MAX_SCENARIO_BYTES", len(text))
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "t.yaml")
    assert str(info.value) == "t.yaml: the text is larger than 1 MiB, the most a scenario may be"


def test_a_real_oversized_file_is_refused_unread(tmp_path: Path) -> None:
    path = tmp_path / "huge.yaml"
    with path.open("wb") as file:
        file.truncate(scenario_module.MAX_SCENARIO_BYTES + 1)  # sparse: no time spent writing
    assert "larger than 1 MiB" in special_file_error(path).problem


def nested(depth: int) -> str:
    """A flow list nested *depth* levels deep."""
    return "[" * depth + "]" * depth


@pytest.mark.parametrize(
    "text, key",
    [
        (TINY_YAML + f"description: {nested(1000)}\n", "description"),
        (TINY_YAML.replace("max_steps: 3", f"max_steps: {nested(100)}"), "task"),
        (TINY_YAML + "terrain:\n" + "".join("  " * i + "-\n" for i in range(200)), "terrain"),
        (nested(5000), ""),
    ],
    ids=["flow", "inner-key", "block", "top-level"],
)
def test_nesting_depth_is_bounded(tmp_path: Path, text: str, key: str) -> None:
    assert MAX_NESTING == 64
    error = load_error(tmp_path, text)
    assert error.key == key
    assert re.fullmatch(r"nested deeper than 64 levels at line \d+, column \d+", error.problem), error.problem


def test_nesting_below_the_bound_reaches_the_usual_checks() -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(TINY_YAML + f"description: {nested(MAX_NESTING - 2)}\n", "t.yaml")
    assert str(info.value) == "t.yaml: description: must be a string, got a list of 1 item"


HUGE = "9" * 401

NUMBER_CASES = [
    ("int-401-digits", TINY_YAML.replace("stance_time: 0.2", f"stance_time: {HUGE}"), "hopper.stance_time", "an integer of 401 digits"),
    ("int-5000-digits", TINY_YAML.replace("stance_time: 0.2", f"stance_time: {'9' * 5000}"), "hopper.stance_time", "an integer of 5000 digits"),
    ("negative", TINY_YAML.replace("apex_height: 0.65", f"apex_height: -{HUGE}"), "hopper.apex_height", "a negative integer of 401 digits"),
    ("int-21-digits", TINY_YAML.replace("stance_time: 0.2", f"stance_time: {10**20}"), "hopper.stance_time", str(10**20)),
    ("float", TINY_YAML.replace("stance_time: 0.2", "stance_time: 1.0e+16"), "hopper.stance_time", "1e+16"),
    ("in-a-list", TINY_YAML.replace("[1.3, 0.32]", f"[{HUGE}, 0.32]"), "task.obstacle[0][1][0]", "an integer of 401 digits"),
    ("interval", TINY_YAML.replace("x: [-1.0, 2.0]", "x: [-1.0, 2.0e+15]"), "task.domain.x[1]", "2000000000000000.0"),
]


@pytest.mark.parametrize(("text", "key", "got"), [c[1:] for c in NUMBER_CASES], ids=[c[0] for c in NUMBER_CASES])
def test_number_magnitude_is_bounded(tmp_path: Path, text: str, key: str, got: str) -> None:
    assert MAX_MAGNITUDE == 1e15
    error = load_error(tmp_path, text)
    assert error.key == key
    assert error.problem == f"must be at most 1e+15 in magnitude, got {got}"


def test_numbers_at_the_bound_are_accepted() -> None:
    doc = copy.deepcopy(AFFINE)
    doc["domain"] = {"lower": [-(10**15), -2], "upper": [1e15, 2]}
    scenario = parse_scenario(yaml.safe_dump(doc))
    assert scenario.affine is not None
    assert scenario.affine.domain == Halfspaces.box([-(10**15), -2], [1e15, 2])


@pytest.mark.parametrize(
    "value, problem",
    [
        ("9223372036854775808", "must be at most 10000, got 9223372036854775808"),
        (HUGE, "must be at most 10000, got an integer of 401 digits"),
        ("10001", "must be at most 10000, got 10001"),
        (f"-{HUGE}", "must be an integer >= 1, got a negative integer of 401 digits"),
    ],
)
def test_max_steps_is_bounded(tmp_path: Path, value: str, problem: str) -> None:
    assert MAX_STEPS == 10_000
    error = load_error(tmp_path, TINY_YAML.replace("max_steps: 3", f"max_steps: {value}"))
    assert (error.key, error.problem) == ("task.max_steps", problem)


def test_max_steps_up_to_the_bound() -> None:
    scenario = parse_scenario(TINY_YAML.replace("max_steps: 3", "max_steps: 10000"), "t.yaml")
    assert scenario.max_steps == MAX_STEPS
    with pytest.raises(ScenarioError) as info:
        scenario.with_max_steps(MAX_STEPS + 1)
    assert str(info.value) == "t.yaml: max_steps: must be at most 10000, got 10001"


@pytest.mark.parametrize(
    "old, new, key, problem",
    [
        ("direction: 1", f"direction: {HUGE}", "task.direction", "must be 1 (forwards in x) or -1 (backwards), got an integer of 401 digits"),
        ("name: tiny", f"name: {HUGE}", "name", "must be a string, got an integer of 401 digits"),
    ],
)
def test_huge_integers_where_no_number_goes(tmp_path: Path, old: str, new: str, key: str, problem: str) -> None:
    error = load_error(tmp_path, TINY_YAML.replace(old, new))
    assert (error.key, error.problem) == (key, problem)


@pytest.mark.parametrize("key, text", [("gravity", "gravity: 1.0e-300\n"), ("metric[0]", "metric: [1.0e-45, 1.0]\n")])
def test_positive_quantities_have_a_floor(key: str, text: str) -> None:
    with pytest.raises(ScenarioError, match=re.escape(f"t.yaml: {key}: must be at least 1e-06")):
        parse_scenario(TINY_YAML + text, "t.yaml")


# -- obstacle courses ----------------------------------------------------------------------

COURSE: dict[str, Any] = {
    "name": "course",
    "hopper": dict(HOPPER["hopper"]),
    "task": {
        "domain": {"x": [-1.0, 4.0], "xdot": [-1.5, 1.5]},
        "max_steps": 30,
        "obstacles": [
            {"name": "gap", "direction": 1, "segments": [[[1.0, 0.32], [1.3, 0.32]]]},
            {"name": "hurdle", "direction": 1, "segments": [[[2.0, 0.57], [2.1, 0.57]]]},
        ],
    },
}


def course_changed(edit: Callable[[dict[str, Any]], None]) -> str:
    """The course above as YAML text after *edit* changed a copy of it."""
    doc = copy.deepcopy(COURSE)
    edit(doc)
    return yaml.safe_dump(doc, sort_keys=False)


def _obstacle(i: int, **values: Any) -> Callable[[dict[str, Any]], None]:
    def edit(doc: dict[str, Any]) -> None:
        for key, value in values.items():
            if value is DELETE:
                del doc["task"]["obstacles"][i][key]
            else:
                doc["task"]["obstacles"][i][key] = value

    return edit


def _task(**values: Any) -> Callable[[dict[str, Any]], None]:
    return lambda doc: doc["task"].update(values)


def _swap(doc: dict[str, Any]) -> None:
    doc["task"]["obstacles"].reverse()


def _backwards(doc: dict[str, Any]) -> None:
    for ob in doc["task"]["obstacles"]:
        ob["direction"] = -1


HURDLE_AT = lambda x: [[[x, 0.57], [x + 0.1, 0.57]]]  # noqa: E731

#: Every malformed course: (id, edit, key, phrase).  Each is one line naming file and key.
COURSE_CASES = [
    ("empty", _task(obstacles=[]), "task.obstacles", "must be a non-empty list of obstacles"),
    ("not-a-list", _task(obstacles={"gap": 1}), "task.obstacles", "must be a non-empty list of obstacles"),
    ("entry-not-a-mapping", _task(obstacles=[5]), "task.obstacles[0]", "must be a mapping"),
    ("missing-segments", _obstacle(0, segments=DELETE), "task.obstacles[0].segments", "missing required key"),
    ("missing-direction", _obstacle(1, direction=DELETE), "task.obstacles[1].direction", "missing required key"),
    ("bad-direction", _obstacle(0, direction=0), "task.obstacles[0].direction", "must be 1"),
    ("unknown-key", _obstacle(0, height=0.3), "task.obstacles[0].height", "unknown key; expected one of: direction, segments, name"),
    ("no-segments", _obstacle(0, segments=[]), "task.obstacles[0].segments", "must be a non-empty list of segments"),
    ("bad-point", _obstacle(1, segments=[[[2.0, 0.57], [2.1]]]), "task.obstacles[1].segments[0][1]", "must be a list of 2 numbers"),
    ("empty-name", _obstacle(0, name=" "), "task.obstacles[0].name", "must not be empty"),
    ("duplicate-name", _obstacle(1, name="gap"), "task.obstacles[1].name", "duplicate name 'gap' (also task.obstacles[0] (gap))"),
    ("with-obstacle", _task(obstacle=[[[1.0, 0.32], [1.3, 0.32]]]), "task.obstacle", "give either obstacles (a course) or obstacle and direction"),
    ("with-direction", _task(direction=1), "task.direction", "not both"),
    ("apex", _obstacle(1, segments=[[[2.0, 0.7], [2.1, 0.7]]]), "hopper.apex_height", "(task.obstacles[1].segments[0] reaches y = 0.7)"),
    ("outside-domain", _obstacle(1, segments=HURDLE_AT(3.95)), "task.obstacles[1]", "spans x from 3.95 to 4.05, outside task.domain.x [-1.0, 4.0]"),
    (
        "segments-cross",
        _obstacle(1, segments=[[[1.2, 0.2], [1.2, 0.5]]]),
        "task.obstacles[1].segments[0]",
        "meets task.obstacles[0].segments[0] of task.obstacles[0] (gap)",
    ),
    (
        "segments-touch",
        _obstacle(1, segments=[[[1.5, 0.4], [1.3, 0.32]]]),
        "task.obstacles[1].segments[0]",
        "meets task.obstacles[0].segments[0] of task.obstacles[0] (gap)",
    ),
    ("overlap-in-x", _obstacle(1, segments=[[[1.2, 0.57], [1.4, 0.57]]]), "task.obstacles[1]", "overlaps task.obstacles[0] (gap) in x ([1.2, 1.4] and [1.0, 1.3])"),
    ("out-of-order", _swap, "task.obstacles[1]", "out of crossing order: it must lie beyond task.obstacles[0] (hurdle) in direction 1"),
    ("out-of-order-backwards", _backwards, "task.obstacles[1]", "out of crossing order: it must lie beyond task.obstacles[0] (gap) in direction -1"),
    ("reversal", _obstacle(1, direction=-1), "task.obstacles[1].direction", "is -1 but task.obstacles[0] (gap) is crossed with direction 1"),
]


@pytest.mark.parametrize(("edit", "key", "phrase"), [c[1:] for c in COURSE_CASES], ids=[c[0] for c in COURSE_CASES])
def test_bad_course_input(tmp_path: Path, edit: Callable[[dict[str, Any]], None], key: str, phrase: str) -> None:
    error = load_error(tmp_path, course_changed(edit))
    assert error.key == key
    assert phrase in error.problem, error.problem


def test_a_course_reads_its_obstacles_in_crossing_order() -> None:
    scenario = parse_scenario(course_changed(lambda doc: None))
    course = scenario.course
    assert course is not None and scenario.hopper is not None and scenario.hopper.course
    assert [ob.name for ob in course] == ["gap", "hurdle"]
    assert [ob.direction for ob in course] == [1, 1]
    assert course[1].segments == (Segment((2.0, 0.57), (2.1, 0.57)),)
    assert course[0].x_range == (1.0, 1.3)
    assert scenario.hopper.obstacles == course
    # A course has no one direction and no one obstacle.
    for name in ("direction", "obstacle"):
        with pytest.raises(UnsupportedError, match="not yet supported for courses"):
            getattr(scenario.hopper, name)


def test_a_one_obstacle_file_is_not_a_course() -> None:
    scenario = parse_scenario(changed(HOPPER, "name", "gap"))
    assert scenario.course is None and not scenario.hopper.course
    assert scenario.hopper.obstacles == (Obstacle(segments=scenario.hopper.obstacle, direction=1),)
    assert parse_scenario(changed(AFFINE, "name", "di")).course is None


def test_a_course_may_be_crossed_backwards_and_leave_names_out() -> None:
    def edit(doc: dict[str, Any]) -> None:
        _backwards(doc)
        _swap(doc)
        for ob in doc["task"]["obstacles"]:
            del ob["name"]

    scenario = parse_scenario(course_changed(edit))
    assert scenario.course is not None
    assert [ob.name for ob in scenario.course] == [None, None]
    assert [ob.x_range for ob in scenario.course] == [(2.0, 2.1), (1.0, 1.3)]


def test_obstacles_apart_by_any_distance_are_fine() -> None:
    scenario = parse_scenario(course_changed(_obstacle(1, segments=HURDLE_AT(1.3000001))))
    assert scenario.course is not None and len(scenario.course) == 2


def test_a_course_of_one_obstacle_is_a_course() -> None:
    scenario = parse_scenario(course_changed(lambda doc: doc["task"]["obstacles"].pop()))
    assert scenario.course is not None and len(scenario.course) == 1


def test_course_endpoints_are_reordered_with_a_warning() -> None:
    scenario = parse_scenario(course_changed(_obstacle(0, segments=[[[1.3, 0.32], [1.0, 0.32]]])))
    assert scenario.course[0].segments == (Segment((1.0, 0.32), (1.3, 0.32)),)
    assert scenario.warnings == (
        "task.obstacles[0].segments[0]: endpoints were not in lexicographic order; reordered to [[1.0, 0.32], [1.3, 0.32]]",
    )


def test_bundled_course() -> None:
    scenario = load_scenario(SCENARIOS / "course-gap-hurdle.yaml")
    model = scenario.hopper
    assert scenario.course is not None and scenario.warnings == ()
    assert [ob.name for ob in scenario.course] == ["gap", "hurdle"]
    # The paper's gap and hurdle (scenarios/gap.yaml and hurdle.yaml) and the robot of Section 5.
    gap, hurdle = (load_scenario(SCENARIOS / f"{stem}.yaml").hopper for stem in ("gap", "hurdle"))
    assert scenario.course[0].segments == gap.obstacle
    assert [(s.start[1], s.end[1]) for s in scenario.course[1].segments] == [(s.start[1], s.end[1]) for s in hurdle.obstacle]
    assert (model.apex_height, model.touchdown_height, model.stance_time, model.accel_limits) == (0.65, 0.32, 0.2, (-0.5, 0.5))


def test_a_course_may_have_a_disturbance() -> None:
    text = (SCENARIOS / "course-gap-hurdle.yaml").read_text(encoding="utf-8") + "disturbance: {x: [-0.01, 0.01], xdot: [0, 0]}\n"
    scenario = parse_scenario(text)
    assert scenario.course is not None and scenario.disturbance == Halfspaces.box([-0.01, 0.0], [0.01, 0.0])
