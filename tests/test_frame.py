"""Tests of navreach.frame (one height frame for terrain, y, y_TD and the segments), of
the warnings ``navreach validate`` prints, and of the sagittal figure in any frame."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from matplotlib.colors import to_rgba
from typer.testing import CliRunner

from navreach.cli import app
from navreach.frame import ground_height, height_warnings, leg_length, terrain_heights
from navreach.plotting import mass_center_path, plot_sagittal
from navreach.plotting.colors import policy_style
from navreach.result import compute_reach
from navreach.scenario import load_scenario, parse_scenario
from navreach.simulate import simulate

from texts import SCENARIOS

runner = CliRunner()
GAP = yaml.safe_load((SCENARIOS / "gap.yaml").read_text(encoding="utf-8"))
HURDLE = yaml.safe_load((SCENARIOS / "hurdle.yaml").read_text(encoding="utf-8"))
START = (-0.5, 0.3)


def scenario_text(data: dict[str, Any], lift: float = 0.0, terrain_lift: float | None = None, **hopper: float) -> str:
    """*data* (a hopper scenario) with every height raised by *lift* (the terrain by
    *terrain_lift* if given), the hopper's keys replaced by *hopper*, and K = 6."""
    data = yaml.safe_load(yaml.safe_dump(data))
    h = data["hopper"]
    h["apex_height"] += lift
    h["touchdown_height"] += lift
    h.update(hopper)
    data["task"]["obstacle"] = [[[x, y + lift] for x, y in segment] for segment in data["task"]["obstacle"]]
    t = lift if terrain_lift is None else terrain_lift
    data["terrain"] = [[x, y + t] for x, y in data["terrain"]]
    data["task"]["max_steps"] = 6
    return yaml.safe_dump(data)


def test_terrain_heights_and_the_ground() -> None:
    terrain = [(-1.0, 0.0), (1.0, 0.0), (1.0, -0.6), (1.3, -0.6), (1.3, 0.15), (2.0, 0.15)]
    assert terrain_heights(terrain, 0.0) == [0.0]
    assert set(terrain_heights(terrain, 1.0)) == {-0.6, 0.0}
    assert ground_height(terrain, 1.0) == 0.0 and ground_height(terrain, 1.2) == -0.6
    assert ground_height(terrain, -5.0) == 0.0 and ground_height(terrain, 9.0) == 0.15  # beyond the ends
    model = parse_scenario(scenario_text(GAP, 0.3)).hopper
    assert np.isclose(leg_length(model, -0.5), 0.32)  # y_TD 0.62 over ground at 0.3


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda p: p.stem)
def test_the_bundled_scenarios_are_in_one_frame(path: Path) -> None:
    assert height_warnings(load_scenario(path)) == []


def test_one_frame_moved_is_no_warning() -> None:
    assert height_warnings(parse_scenario(scenario_text(GAP, 0.3))) == []
    assert height_warnings(parse_scenario(scenario_text(GAP, -2.0))) == []


def test_terrain_above_touchdown_height_under_the_approach() -> None:
    """The terrain given from the ground (at 0.4 m) while y_TD is from the ground too."""
    (warning,) = height_warnings(parse_scenario(scenario_text(GAP, terrain_lift=0.4)))
    assert warning.startswith("terrain: rises to 0.4 m at x = ")
    assert "under the approach to the obstacle (x from -1 to 1 m), above touchdown_height = 0.32 m" in warning
    assert "one frame" in warning


def test_a_segment_below_the_terrain() -> None:
    data = yaml.safe_load(yaml.safe_dump(HURDLE))
    data["task"]["obstacle"] = [[[1.0, 0.2], [1.1, 0.2]]]  # under the hurdle's top (0.25 m)
    data["hopper"]["apex_height"] = 0.65
    (warning,) = height_warnings(parse_scenario(yaml.safe_dump(data)))
    assert warning.startswith("task.obstacle[0]: the segment lies below the terrain at x = 1.05 m (segment at 0.2 m, terrain at 0.25 m)")


def test_a_course_names_its_obstacles() -> None:
    data = yaml.safe_load((SCENARIOS / "course-gap-hurdle.yaml").read_text(encoding="utf-8"))
    data["task"]["obstacles"][1]["segments"] = [[[2.0, 0.1], [2.1, 0.1]]]
    (warning,) = height_warnings(parse_scenario(yaml.safe_dump(data)))
    assert warning.startswith("task.obstacles[1].segments[0]: the segment lies below the terrain")
    data["terrain"] = [[x, y + 0.5] for x, y in data["terrain"]]
    warnings = height_warnings(parse_scenario(yaml.safe_dump(data)))
    assert any("under the approach to gap" in w for w in warnings) and any("under the approach to hurdle (x from 1.3 to 2" in w for w in warnings)


def test_validate_warns_on_stderr_and_succeeds(tmp_path: Path) -> None:
    bad = tmp_path / "raised.yaml"
    bad.write_text(scenario_text(GAP, terrain_lift=0.4), encoding="utf-8")
    done = runner.invoke(app, ["validate", str(bad)])
    assert done.exit_code == 0
    assert done.stdout.startswith(f"{bad}: ok")
    (line,) = done.stderr.splitlines()
    assert line.startswith(f"navreach: warning: {bad}: terrain: rises to 0.4 m")
    as_json = runner.invoke(app, ["validate", "--json", str(bad)])
    assert as_json.exit_code == 0 and '"warnings": ["terrain: rises to 0.4 m' in as_json.stdout


# --------------------------------------------------------------------------------------
# The sagittal figure in any frame


@pytest.fixture(scope="module")
def frames() -> dict[float, Any]:
    """The gap, and the same gap with every height 0.3 m higher, with its max-accel run."""
    out = {}
    for lift in (0.0, 0.3):
        result = compute_reach(parse_scenario(scenario_text(GAP, lift)))
        out[lift] = (result, simulate(result, START, "max-accel"))
    return out


def test_the_fall_is_the_same_in_a_frame_moved_up(frames: dict[float, Any]) -> None:
    (low, low_run), (high, high_run) = frames[0.0], frames[0.3]
    assert low_run.outcome == high_run.outcome == "obstacle"
    below = mass_center_path(low.scenario.hopper, low_run)
    above = mass_center_path(high.scenario.hopper, high_run)
    assert np.allclose(above, below + [0.0, 0.3])
    x, y = above[-1]
    assert 1.0 < x < 1.3 and y < 0.3  # it ends in the gap, below the rims at 0.3 m


def test_a_terrain_moved_alone_still_draws_the_fall() -> None:
    """The issue's case: a terrain at 0.3 m under the paper's y_TD (0.32 m, a 2 cm leg)."""
    result = compute_reach(parse_scenario(scenario_text(GAP, terrain_lift=0.3)))
    run = simulate(result, START, "max-accel")
    x, y = mass_center_path(result.scenario.hopper, run)[-1]
    assert 1.0 < x < 1.3 and y < 0.3


def test_the_fall_is_drawn_into_the_gap_in_pixels(frames: dict[float, Any]) -> None:
    """The run's colour appears inside the gap, below the rims, in both frames."""
    for lift, (result, run) in frames.items():
        ax = plot_sagittal(result, [run]).axes[0]
        fig = ax.figure
        fig.set_dpi(100)
        fig.canvas.draw()
        image = np.asarray(fig.canvas.buffer_rgba()).astype(float) / 255.0
        color = np.asarray(to_rgba(policy_style("max-accel", [])[0]))
        (x0, y_rim), (x1, y_floor) = ax.transData.transform([[1.05, lift - 0.05], [1.25, lift - 0.55]])
        rows = slice(int(image.shape[0] - y_rim), int(image.shape[0] - y_floor))
        window = image[rows, int(x0) : int(x1)]
        hits = np.abs(window - color).max(axis=2) < 0.1
        assert hits.sum() >= 5, (lift, hits.sum())
