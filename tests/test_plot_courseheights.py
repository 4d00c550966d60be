"""Tests of navreach.plotting.courseheights: the figures of a course with apex heights.

The funnel panels, a row per apex height (the highest on top) and a column per stage,
are read back by the colour of their pixels at known states (``L_{s,h}`` green,
``A_{s,h}`` red, ``P^(s,h)_k`` its band's shade on one colour scale, ``DL_(s,h)``
hatched), as the course and height funnel tests do; a comparison of float and exact is
read back panel by panel.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from navreach import parse_scenario
from navreach.errors import NavreachError, UnsupportedError
from navreach.geometry import Union, subtract
from navreach.plotting import GOAL_COLOR, LOST_COLOR, OBSTACLE_COLOR, band_colors, draw_figure, save_animation, save_figure
from navreach.plotting.colors import DEADLOCK_COLOR
from navreach.plotting.courseheights import mode_panels
from navreach.plotting.labels import figure_number
from navreach.result import CourseHeightResult, compute_course_heights

#: The paper's gap, then a hurdle at 0.62 m that the 0.65 m apex clears only fast, with a
#: second apex height 0.85 m; K = 3 keeps it cheap (0.2 s float, 0.6 s exact).
COURSE_HIGH_YAML = """\
name: course-high-test
hopper: {apex_heights: [0.65, 0.85], touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]}
task:
  domain: {x: [-1.0, 3.0], xdot: [-1.5, 1.5]}
  max_steps: 3
  obstacles:
    - {name: gap, direction: 1, segments: [[[1.0, 0.32], [1.3, 0.32]]]}
    - {name: hurdle, direction: 1, segments: [[[2.0, 0.62], [2.1, 0.62]]]}
start: {x: -0.9, xdot: 1.0, height: 0.65}
"""


@pytest.fixture(scope="module")
def course_high() -> CourseHeightResult:
    return compute_course_heights(parse_scenario(COURSE_HIGH_YAML), "float")


@pytest.fixture(scope="module")
def course_high_exact() -> CourseHeightResult:
    return compute_course_heights(parse_scenario(COURSE_HIGH_YAML), "exact")


def _render(fig: Any) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).astype(float) / 255.0


def _pixel(ax: Any, image: np.ndarray, q: Any) -> np.ndarray:
    x, y = ax.transData.transform(np.asarray(q, dtype=float))
    return image[int(round(image.shape[0] - y)), int(round(x))]


def _same_color(pixel: np.ndarray, color: Any) -> bool:
    return bool(np.abs(pixel - np.asarray(to_rgba(color))).max() < 2.5 / 255)


def _deep(ax: Any, union: Union) -> np.ndarray | None:
    """The centre of *union*'s largest inscribed disc, or None when it is under 4 pixels."""
    if union.is_empty():
        return None
    radius, center = max((p.chebyshev() for p in union.pieces), key=lambda rc: float(rc[0]))
    (x0, y0), (x1, y1) = ax.transData.transform([[0.0, 0.0], [1.0, 1.0]])
    if float(radius) * min(abs(x1 - x0), abs(y1 - y0)) <= 4:
        return None
    return np.asarray(center).astype(float)


def _minus(union: Union, *others: Union) -> Union:
    return Union(subtract(list(union.pieces), [p for o in others for p in o.pieces]), union.arith, union.dim)


def _mode_panels(fig: Any) -> list[Any]:
    return [ax for ax in fig.axes if ": stage " in ax.get_title()]


def _expected_colors(result: CourseHeightResult, ax: Any, s: int, h: int, colors: list[Any]) -> list[tuple[np.ndarray, Any]]:
    """Deep states of mode (s, h)'s leap set, avoid set and bands, each with its colour
    (the deadlock set's hatching taken out of every one)."""
    stage, sets = result.problem.courses[h].stages[s], result.sets.stages[s][h]
    wanted = [(_minus(stage.leap, sets.deadlock), GOAL_COLOR), (_minus(stage.avoid, sets.deadlock), OBSTACLE_COLOR)]
    wanted += [(_minus(sets.P[k], stage.leap, sets.deadlock), colors[k - 1]) for k in range(1, len(sets.P))]
    out = []
    for union, color in wanted:
        q = _deep(ax, union)
        if q is not None:
            out.append((q, color))
    return out


def test_a_funnel_panel_per_mode_on_one_colour_scale_above_the_whole_course(course_high: CourseHeightResult) -> None:
    fig = draw_figure(course_high, None, label_bands=False)  # both: the grid above the sagittal plane
    panels = _mode_panels(fig)
    assert [ax.get_title().splitlines()[0] for ax in panels] == [
        "$y_{2}$ = 0.85 m: stage 0: gap next (1 of 2)", "$y_{2}$ = 0.85 m: stage 1: hurdle next (2 of 2)",
        "$y_{1}$ = 0.65 m: stage 0: gap next (1 of 2)", "$y_{1}$ = 0.65 m: stage 1: hurdle next (2 of 2)",
    ]
    assert mode_panels(course_high) == [(0, 1), (1, 1), (0, 0), (1, 0)]
    assert len({(ax.get_xlim(), ax.get_ylim()) for ax in panels}) == 1  # shared axes
    assert [ax.get_xlabel() for ax in panels] == ["", "", "x [m]", "x [m]"]  # only the bottom row
    image = _render(fig)
    count = max(max(k for k, P in enumerate(m.P) if not P.is_empty()) for row in course_high.sets.stages for m in row)
    assert count == 3
    colors = band_colors(count)
    sampled = 0
    for ax, (s, h) in zip(panels, mode_panels(course_high)):
        for q, color in _expected_colors(course_high, ax, s, h, colors):
            assert _same_color(_pixel(ax, image, q), color), (s, h, q, _pixel(ax, image, q), to_rgba(color))
            sampled += 1
        area = course_high.sets.stages[s][h].deadlock.volume()
        assert f"deadlock area {figure_number(area)}" in [t.get_text() for t in ax.texts]
    assert sampled >= 14
    # Each row draws its own height's sets: the last stage's goal at 0.85 m reaches where
    # the one at 0.65 m does not (a higher apex clears the hurdle slower).
    high, low = (course_high.problem.courses[h].stages[1].leap for h in (1, 0))
    q = _deep(panels[1], _minus(high, low))
    assert q is not None
    assert _same_color(_pixel(panels[1], image, q), GOAL_COLOR) and not _same_color(_pixel(panels[3], image, q), GOAL_COLOR)
    # The deadlock set of stage 0 at 0.85 m is hatched: some pixels around a deep point
    # (outside the leap set, which it may overlap) are the hatch colour, the others the
    # lost white beneath.
    dl = _minus(course_high.sets.stages[0][1].deadlock, course_high.problem.courses[1].stages[0].leap)
    q = _deep(panels[0], dl)
    assert q is not None
    x, y = panels[0].transData.transform(q)
    row, col = int(round(image.shape[0] - y)), int(round(x))
    window = image[row - 4:row + 5, col - 4:col + 5].reshape(-1, 4)
    assert to_rgba(DEADLOCK_COLOR) == (0.0, 0.0, 0.0, 1.0)
    hatch = [float(p[:3].max()) < 0.1 for p in window]  # black, up to antialiasing
    white = [_same_color(p, LOST_COLOR) for p in window]
    assert sum(hatch) >= 3 and sum(white) >= 20
    assert all(abs(float(p[0]) - float(p[1])) < 0.01 for p in window)  # greys only: no band, leap or avoid colour
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels[:4] == ["leap set $L_{s,h}$ (last stage: goal)", "avoid set $A_{s,h}$", "deadlock set $DL_{s,h}$", "lost (in no $R^{(s,h)}_k$)"]
    assert any(ax.get_ylabel() == "k: fewest strides to the end of the course, any heights" for ax in fig.axes)
    assert sum(1 for ax in fig.axes if ax.get_ylabel().startswith("k: ")) == 1  # one colour bar
    # The sagittal panel shows the whole course, every obstacle named, and every apex height.
    sagittal = next(ax for ax in fig.axes if ax.get_title().startswith("sagittal plane"))
    for ob in course_high.scenario.course:
        for seg in ob.segments:
            middle = (np.asarray(seg.start) + np.asarray(seg.end)) / 2
            assert _same_color(_pixel(sagittal, image, middle), OBSTACLE_COLOR), ob.name
    texts = {t.get_text() for t in sagittal.texts}
    assert {"gap", "hurdle", "apex height $y_{1}$ = 0.65 m", "apex height $y_{2}$ = 0.85 m"} <= texts
    assert sagittal.get_ylim()[1] > 0.85


def test_float_and_exact_are_compared_mode_by_mode(course_high: CourseHeightResult, course_high_exact: CourseHeightResult) -> None:
    """The grid of one above the grid of the other, on one colour scale and the same axes:
    the exact sets are the float sets, so every sampled state has the same colour in both."""
    fig = draw_figure(course_high, "funnel", compare=course_high_exact, label_bands=False)
    panels = _mode_panels(fig)
    assert len(panels) == 8 and len({(ax.get_xlim(), ax.get_ylim()) for ax in panels}) == 1
    assert [ax.get_title().splitlines()[:2] for ax in panels[::4]] == [
        ["course-high-test (float)", "$y_{2}$ = 0.85 m: stage 0: gap next (1 of 2)"],
        ["course-high-test (exact)", "$y_{2}$ = 0.85 m: stage 0: gap next (1 of 2)"],
    ]
    image = _render(fig)
    colors = band_colors(3)
    sampled = 0
    for i, (s, h) in enumerate(mode_panels(course_high)):
        top, bottom = panels[i], panels[i + 4]
        for q, color in _expected_colors(course_high_exact, bottom, s, h, colors):
            assert _same_color(_pixel(bottom, image, q), color), (s, h, q)
            assert _same_color(_pixel(top, image, q), color), (s, h, q)
            sampled += 1
    assert sampled >= 14
    assert sum(1 for ax in fig.axes if ax.get_ylabel().startswith("k: ")) == 1
    # The lost states are white in both grids.
    sets, stage = course_high.sets.stages[0][0], course_high.problem.courses[0].stages[0]
    lost = _minus(Union([course_high.problem.domain], course_high.problem.arith, 2), sets.won, sets.deadlock, stage.avoid, stage.leap)
    q = _deep(panels[2], lost)
    assert q is not None and _same_color(_pixel(panels[2], image, q), LOST_COLOR) and _same_color(_pixel(panels[6], image, q), LOST_COLOR)


def _course_at_one_height() -> Any:
    """The same course at the one apex height 0.65 m, to K = 1 (a course, not a course with apex heights)."""
    from conftest import cached_course

    text = COURSE_HIGH_YAML.replace("apex_heights: [0.65, 0.85]", "apex_height: 0.65").replace("name: course-high-test", "name: course-low")
    return cached_course(text.replace(", height: 0.65}", "}"), "float", 1)


def test_what_the_course_height_figure_refuses(course_high: CourseHeightResult, hurdle_high: Any, tmp_path: Path) -> None:
    from navreach.simulate import simulate

    course, heights = _course_at_one_height(), hurdle_high
    assert [ax.get_title() for ax in draw_figure(course_high, "sagittal").axes] == ["sagittal plane, mass-center paths"]
    rule = "a course with apex heights is compared with one of as many obstacles and the same heights, mode by mode"
    other_heights = compute_course_heights(parse_scenario(COURSE_HIGH_YAML.replace("0.85]", "0.8]")), "float", 1)
    one_obstacle = COURSE_HIGH_YAML.replace("    - {name: hurdle, direction: 1, segments: [[[2.0, 0.62], [2.1, 0.62]]]}\n", "")
    cases = [
        (course_high, course, f"cannot compare the course with apex heights 'course-high-test' with the course 'course-low': {rule}"),
        (course, course_high, f"cannot compare the course with apex heights 'course-high-test' with the course 'course-low': {rule}"),
        (heights, course_high, f"cannot compare the course with apex heights 'course-high-test' with the apex-height modes 'hurdle-high': {rule}"),
        (course_high, other_heights, "cannot compare 'course-high-test' with 'course-high-test' mode by mode: apex heights 0.65, 0.85 m against 0.65, 0.8 m"),
        (course_high, compute_course_heights(parse_scenario(one_obstacle), "float", 1),
         "cannot compare 'course-high-test' with 'course-high-test' mode by mode: a course of 2 obstacles against one of 1"),
    ]
    for first, second, message in cases:
        with pytest.raises(NavreachError) as info:
            save_figure(first, tmp_path / "c.png", compare=second)
        assert str(info.value) == message
    with pytest.raises(NavreachError, match="a comparison draws the funnels only; kind 'both' cannot be compared"):
        save_figure(course_high, tmp_path / "c.png", kind="both", compare=course_high)
    with pytest.raises(NavreachError, match="unknown figure kind 'apex'"):
        save_figure(course_high, tmp_path / "c.png", kind="apex")
    # No run is a run of a course with apex heights yet: drawn or animated, it is refused.
    run = simulate(course, [-0.9, 1.0])
    for draw in (lambda: save_figure(course_high, tmp_path / "c.png", runs=[run]), lambda: save_animation(course_high, tmp_path / "c.gif", [run])):
        with pytest.raises(UnsupportedError) as refused:
            draw()
        assert str(refused.value) == (
            "<navreach run>: runs on courses with apex heights cannot be drawn yet ('course-high-test'); draw the sets without --run"
        )
    assert not list(tmp_path.iterdir())


def test_cli_plots_a_course_with_apex_heights(course_high: CourseHeightResult, tmp_path: Path) -> None:
    import json

    from typer.testing import CliRunner

    from navreach.cli import app
    from navreach.simulate import simulate
    from navreach.store import write_result

    def invoke(*args: object):
        return CliRunner().invoke(app, [str(a) for a in args])

    h5 = tmp_path / "course-high.h5"
    write_result(course_high, h5)
    figure = tmp_path / "course-high.png"
    done = invoke("plot", h5, "--kind", "sagittal", "--dpi", "20", "-o", figure)  # the grid is drawn above
    assert done.exit_code == 0, done.stderr
    assert done.stdout.splitlines() == [f"course-high-test: {h5} -> {figure}"] and figure.read_bytes()[:4] == b"\x89PNG"
    # A course is not compared with a course with apex heights: one line, exit 1, no file.
    course = _course_at_one_height()
    course_h5 = tmp_path / "course.h5"
    write_result(course, course_h5)
    done = invoke("plot", course_h5, "--compare", h5, "-o", tmp_path / "no.png")
    assert done.exit_code == 1 and done.stderr.strip() == (
        f"navreach: error: {course_h5}: cannot compare a course with the course with apex heights in {h5}: "
        "a course with apex heights is compared with a course with apex heights, mode by mode"
    )
    # Runs are refused in one line, drawn or animated.
    run = tmp_path / "run.json"
    run.write_text(json.dumps(simulate(course, [-0.9, 1.0]).to_json()), encoding="utf-8")
    for extra in (["-o", tmp_path / "no.png"], ["--animate", tmp_path / "no.gif"]):
        done = invoke("plot", h5, "--run", run, *extra)
        assert done.exit_code == 1 and done.stderr.strip() == (
            f"navreach: error: {run}: runs on courses with apex heights cannot be drawn yet ('course-high-test'); draw the sets without --run"
        ), done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["course-high.h5", "course-high.png", "course.h5", "run.json"]
