"""Tests of navreach.plotting.courseheights: the figures of a course with apex heights.

The funnel panels, a row per apex height (the highest on top) and a column per stage,
are read back by the colour of their pixels at known states (``L_{s,h}`` green,
``A_{s,h}`` red, ``P^(s,h)_k`` its band's shade on one colour scale, ``DL_(s,h)``
hatched), as the course and height funnel tests do; a comparison of float and exact is
read back panel by panel, and an animation frame by frame: an apex state appears in the
panel of its mode, and at its apex height in the sagittal plane, at its apex time.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from conftest import COURSE_HIGH_YAML  # the course_high fixtures' scenario: 2 stages x 2 heights, K = 3
from navreach import parse_scenario
from navreach.errors import NavreachError
from navreach.geometry import Union, subtract
from navreach.plotting import GOAL_COLOR, LOST_COLOR, OBSTACLE_COLOR, band_colors, draw_figure, save_animation, save_figure
from navreach.plotting.colors import DEADLOCK_COLOR, policy_style
from navreach.plotting.courseheights import mode_panels
from navreach.plotting.labels import figure_number
from navreach.result import CourseHeightResult, compute_course_heights
from navreach.runs import Run, parse_run
from navreach.simulate import simulate

#: The scenario's start: navreach rises to 0.85 m in the first stride, leaps the gap and
#: then the hurdle; max-accel keeps 0.65 m and falls into the gap.
START = (-0.9, 1.0)


@pytest.fixture(scope="module")
def runs(course_high: CourseHeightResult) -> dict[str, Run]:
    """The navreach and max-accel runs from the start, as read back from their files."""
    return {policy: parse_run(simulate(course_high, START, policy).to_json()) for policy in ("navreach", "max-accel")}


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


def test_a_funnel_panel_per_mode_on_one_colour_scale(course_high: CourseHeightResult) -> None:
    fig = draw_figure(course_high, "funnel", label_bands=False)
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


def test_runs_are_drawn_in_the_panels_of_their_modes_above_the_whole_course(course_high: CourseHeightResult, runs: dict[str, Run]) -> None:
    """A run's apex state is drawn, filled, in the panel of its mode (stage, height) only;
    a stride to another height is dashed to a hollow marker in the panel it leaves, a
    leap into the next stage is not drawn.  Below, the sagittal plane: the whole course,
    every apex height, and each flight through its own apex."""
    navreach, baseline = runs["navreach"], runs["max-accel"]
    assert navreach.stages == [0, 0, 0, 1] and navreach.heights == [0.65, 0.85, 0.85, 0.85] and navreach.outcome == "goal"
    assert set(baseline.heights) == {0.65} and baseline.outcome == "obstacle"
    fig = draw_figure(course_high, None, [navreach, baseline], label_bands=False)  # both: the grid above the sagittal plane
    panels = _mode_panels(fig)
    image = _render(fig)
    where = {mode: ax for ax, mode in zip(panels, mode_panels(course_high))}
    color, _ = policy_style("navreach", [])
    heights = [float(y) for y in course_high.heights]
    for i, (q, s, y) in enumerate(zip(navreach.apex_array, navreach.stages, navreach.heights)):
        h = heights.index(y)
        if i:  # (the start is a star in the run's colour)
            assert _same_color(_pixel(where[s, h], image, q), color), (i, s, h)
        for other, ax in where.items():
            if other != (s, h) and not (i == 1 and other == (0, 0)):
                assert not _same_color(_pixel(ax, image, q), color), (i, other)
    # The rise to 0.85 m leaves the 0.65 m panel dashed, to a hollow marker (white inside).
    assert _same_color(_pixel(where[0, 0], image, navreach.apex_array[1]), "white")
    # The leap over the gap is not drawn in stage 0: half way along it, no run colour.
    middle = navreach.apex_array[2:4].mean(axis=0)
    assert not _same_color(_pixel(where[0, 1], image, middle), color)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "stride to another apex height" in labels and "navreach: in G after 3 strides" in labels
    # The sagittal panel shows the whole course, every obstacle named, every apex height,
    # and the navreach run's apex markers at their own heights.
    sagittal = next(ax for ax in fig.axes if ax.get_title().startswith("sagittal plane"))
    for ob in course_high.scenario.course:
        for seg in ob.segments:
            middle = (np.asarray(seg.start) + np.asarray(seg.end)) / 2
            assert _same_color(_pixel(sagittal, image, middle), OBSTACLE_COLOR), ob.name
    texts = {t.get_text() for t in sagittal.texts}
    assert {"gap", "hurdle", "apex height $y_{1}$ = 0.65 m", "apex height $y_{2}$ = 0.85 m"} <= texts
    x1 = float(navreach.apex_array[1][0])
    assert _same_color(_pixel(sagittal, image, (x1, 0.85)), color) and not _same_color(_pixel(sagittal, image, (x1, 0.75)), color)


def _near(ax: Any, q: np.ndarray, run: Run, pixels: float = 8.0) -> bool:
    """Whether *q* is within *pixels* of *run*'s apex states or the strides between them in *ax*."""
    P = ax.transData.transform(run.apex_array)
    x = ax.transData.transform(np.asarray(q, dtype=float))
    for a, b in zip(P[:-1], P[1:]):
        t = float(np.clip(np.dot(x - a, b - a) / max(float(np.dot(b - a, b - a)), 1e-12), 0.0, 1.0))
        if np.hypot(*(x - (a + t * (b - a)))) < pixels:
            return True
    return False


def test_float_and_exact_are_compared_mode_by_mode(course_high: CourseHeightResult, course_high_exact: CourseHeightResult, runs: dict[str, Run]) -> None:
    """The grid of one above the grid of the other, on one colour scale and the same axes:
    the exact sets are the float sets, so every sampled state has the same colour in both.
    Each grid's runs are drawn in it alone."""
    navreach, baseline = runs["navreach"], runs["max-accel"]
    fig = draw_figure(course_high, "funnel", [navreach], compare=course_high_exact, compare_runs=[baseline], label_bands=False)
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
            if _near(top, q, navreach) or _near(bottom, q, baseline):
                continue
            assert _same_color(_pixel(bottom, image, q), color), (s, h, q)
            assert _same_color(_pixel(top, image, q), color), (s, h, q)
            sampled += 1
    assert sampled >= 12
    assert sum(1 for ax in fig.axes if ax.get_ylabel().startswith("k: ")) == 1
    # navreach's apex at 0.85 m in stage 0 is in the float grid's panel of that mode only,
    # max-accel's at 0.65 m in the exact grid's.
    where = [dict(zip(mode_panels(course_high), panels[r * 4:(r + 1) * 4])) for r in (0, 1)]
    color, _ = policy_style("navreach", [])
    other, _ = policy_style("max-accel", [])
    q, b = navreach.apex_array[2], baseline.apex_array[2]
    assert _same_color(_pixel(where[0][0, 1], image, q), color) and not _same_color(_pixel(where[1][0, 1], image, q), color)
    assert _same_color(_pixel(where[1][0, 0], image, b), other) and not _same_color(_pixel(where[0][0, 0], image, b), other)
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


def test_what_the_course_height_figure_refuses(course_high: CourseHeightResult, hurdle_high: Any, runs: dict[str, Run], tmp_path: Path) -> None:
    import dataclasses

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
    # A run of the course at one height is not a run of this one; nor is one at a height it does not have.
    alien = simulate(course, [-0.9, 1.0])
    moved = dataclasses.replace(runs["navreach"], records=tuple(dataclasses.replace(r, height=0.7) for r in runs["navreach"].records))
    for bad, message in ((alien, "not a run of scenario 'course-high-test'"), (moved, "its apex height 0.7 m at stride 0 is not one of the scenario's")):
        with pytest.raises(NavreachError, match=message):
            save_figure(course_high, tmp_path / "c.png", runs=[bad])
        with pytest.raises(NavreachError, match=message):
            save_animation(course_high, tmp_path / "c.gif", [bad])
    with pytest.raises(NavreachError, match="an animation needs at least one run to move"):
        save_animation(course_high, tmp_path / "c.gif", [])
    assert not list(tmp_path.iterdir())


def _frame_writer(wanted: set[int]) -> Any:
    """A movie writer (matplotlib's AbstractMovieWriter) that keeps the pixels of the
    frames numbered in *wanted* (None for the others, which it does not draw)."""
    from matplotlib.animation import AbstractMovieWriter

    class Frames(AbstractMovieWriter):
        def setup(self, fig: Any, outfile: Any, dpi: Any = None) -> None:
            super().setup(fig, outfile, dpi)
            self.frames: list[np.ndarray | None] = []

        def grab_frame(self, **kwargs: Any) -> None:
            if len(self.frames) not in wanted:
                self.frames.append(None)
                return
            self.fig.canvas.draw()
            self.frames.append(np.asarray(self.fig.canvas.buffer_rgba()).astype(float) / 255.0)

        def finish(self) -> None:
            pass

    return Frames(fps=20)


def _first_strides(run: Run, strides: int) -> Run:
    """*run* cut after *strides* strides (an animation of a few strides is cheap)."""
    import dataclasses

    return dataclasses.replace(run, records=run.records[: strides + 1], outcome="max-strides")


def test_a_course_height_run_is_animated_mode_panel_by_mode_panel(course_high: CourseHeightResult, runs: dict[str, Run], tmp_path: Path) -> None:
    """Each apex state appears, when the run reaches it, in the panel of its mode, and at
    its own apex height in the sagittal plane: the run is seen rising for the gap."""
    from navreach.plotting import FRAMES_PER_STRIDE, HOLD_FRAMES, draw_animation, frame_times

    run = _first_strides(runs["navreach"], 1)
    assert run.heights == [0.65, 0.85] and run.stages == [0, 0]
    anim = draw_animation(course_high, [run], label_bands=False, dpi=30)
    writer = _frame_writer({FRAMES_PER_STRIDE - 1, FRAMES_PER_STRIDE})
    anim.save(tmp_path / "unused.gif", writer=writer, dpi=30)  # type: ignore[arg-type]
    assert not list(tmp_path.iterdir())
    fig = writer.fig
    panels = _mode_panels(fig)
    where = {mode: ax for ax, mode in zip(panels, mode_panels(course_high))}
    sagittal = next(ax for ax in fig.axes if ax.get_title().startswith("sagittal plane"))
    clock = next(ax for ax in fig.axes if ax.get_title() == "mass-center x against time")
    assert len(panels) == 4 and clock.get_ylabel() == "x [m]"
    color, _ = policy_style("navreach", [])
    before, at = writer.frames[FRAMES_PER_STRIDE - 1], writer.frames[FRAMES_PER_STRIDE]
    assert before is not None and at is not None
    q0, q1 = run.apex_array
    assert not _same_color(_pixel(where[0, 1], before, q1), color)
    assert _same_color(_pixel(where[0, 1], at, q1), color)  # filled in the 0.85 m panel of stage 0
    assert not _same_color(_pixel(where[0, 0], at, q1), color)  # hollow where the stride lands in the 0.65 m one
    assert _same_color(_pixel(where[0, 0], at, q0), color)
    for mode in ((1, 0), (1, 1)):
        assert not _same_color(_pixel(where[mode], at, q1), color)
    assert not _same_color(_pixel(sagittal, before, (q1[0], 0.85)), color)
    assert _same_color(_pixel(sagittal, at, (q1[0], 0.85)), color)
    assert len(writer.frames) == len(frame_times(course_high.scenario.hopper, [run])) + HOLD_FRAMES


def test_cli_runs_and_plots_a_course_with_apex_heights(course_high: CourseHeightResult, tmp_path: Path) -> None:
    """navreach run: the result, both runs through the modes and the figure; then plot
    --run of the files it wrote."""
    import json

    from typer.testing import CliRunner

    from navreach.cli import app
    from navreach.store import write_result

    def invoke(*args: object):
        return CliRunner().invoke(app, [str(a) for a in args])

    scenario = tmp_path / "course-high.yaml"
    scenario.write_text(COURSE_HIGH_YAML, encoding="utf-8")
    out = tmp_path / "out"
    done = invoke("run", scenario, "-o", out, "--dpi", "20")
    assert done.exit_code == 0, done.stderr
    h5, figure = out / "course-high.h5", out / "course-high.png"
    assert done.stdout.splitlines() == [
        f"{scenario} -> {h5}",
        f"  navreach: goal after 3 strides -> {out / 'course-high-navreach.json'}",
        f"  max-accel: obstacle (gap) after 3 strides -> {out / 'course-high-max-accel.json'}",
        f"  figure -> {figure}",
    ]
    navreach = json.loads((out / "course-high-navreach.json").read_text(encoding="utf-8"))
    assert navreach["stages"] == [0, 0, 0, 1] and navreach["heights"] == [0.65, 0.85, 0.85, 0.85]
    assert figure.read_bytes()[:4] == b"\x89PNG"
    # plot --run takes the runs it wrote (the sagittal figure alone: the grid is drawn above).
    again = tmp_path / "again.png"
    done = invoke("plot", h5, "--run", out / "course-high-navreach.json", "--run", out / "course-high-max-accel.json", "--kind", "sagittal", "-o", again, "--dpi", "10")
    assert done.exit_code == 0, done.stderr
    assert done.stdout.splitlines() == [f"course-high-test: {h5} -> {again}"] and again.read_bytes()[:4] == b"\x89PNG"
    # A course is not compared with a course with apex heights: one line, exit 1, no file.
    course_h5 = tmp_path / "course.h5"
    write_result(_course_at_one_height(), course_h5)
    done = invoke("plot", course_h5, "--compare", h5, "-o", tmp_path / "no.png")
    assert done.exit_code == 1 and done.stderr.strip() == (
        f"navreach: error: {course_h5}: cannot compare a course with the course with apex heights in {h5}: "
        "a course with apex heights is compared with a course with apex heights, mode by mode"
    )
    assert not (tmp_path / "no.png").exists()


def test_robust_sets_are_drawn_as_a_robust_course(course_heights_of: Any) -> None:
    """A disturbance W: every panel is drawn as a robust course's stage panel, W's size in
    its title and W to scale in a corner, under the colour bar of robust steps."""
    from matplotlib.offsetbox import AnchoredOffsetbox

    from test_courseheights_robust import ROBUST_TWO_YAML  # the robust tests' course (K = 3), computed once

    result = course_heights_of(ROBUST_TWO_YAML, "float")
    assert result.robust
    fig = draw_figure(result, "funnel", label_bands=False)
    panels = _mode_panels(fig)
    assert len(panels) == 4
    for ax in panels:
        assert ax.get_title().endswith("robust, against W: x ±0.01 m, $\\dot{x}$ ±0.01 m/s"), ax.get_title()
        assert any(isinstance(a, AnchoredOffsetbox) for a in ax.artists)
    assert any(ax.get_ylabel() == "k: robust steps, the course done within k strides whatever W" for ax in fig.axes)
    assert "lost (in no $C^{(s,h)}_k$)" in [t.get_text() for t in fig.legends[0].get_texts()]
