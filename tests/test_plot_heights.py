"""Tests of navreach.plotting.heights and of the sagittal paths of apex-height runs.

The funnel panels are read back by the colour of their pixels at known states (G_h green,
O_h red, P^h_k its band's shade, on one colour scale for every height), as the one-height
funnel tests do; the sagittal path is checked against the flights written out from the
apex heights a run records.  Comparisons (nominal above robust) are read back the same
way, row by row, and animations frame by frame: an apex state appears in the panel of its
apex height, and at that height in the sagittal plane, in the frame of its apex time.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from navreach.errors import NavreachError
from navreach.plotting import GOAL_COLOR, OBSTACLE_COLOR, band_colors, draw_figure, mass_center_path, save_figure
from navreach.plotting.colors import policy_style
from navreach.plotting.funnel import shown_bands
from navreach.plotting.heights import height_panel
from navreach.result import HeightResult
from navreach.runs import parse_run
from navreach.simulate import simulate

START = (-0.5, 0.3)


@pytest.fixture(scope="module")
def runs(hurdle_high: HeightResult) -> dict[str, Any]:
    """The navreach run from the documented start (it rises to 0.85 m) and max-accel's,
    as read back from their files."""
    return {policy: parse_run(simulate(hurdle_high, START, policy).to_json()) for policy in ("navreach", "max-accel")}


def _render(fig: Any) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).astype(float) / 255.0


def _pixel(ax: Any, image: np.ndarray, q: Any) -> np.ndarray:
    x, y = ax.transData.transform(np.asarray(q, dtype=float))
    return image[int(round(image.shape[0] - y)), int(round(x))]


def _deep_point(ax: Any, union: Any) -> np.ndarray:
    """The centre of the largest inscribed disc of *union*'s pieces, at least 4 pixels deep."""
    radius, center = max((p.chebyshev() for p in union.pieces), key=lambda rc: float(rc[0]))
    (x0, y0), (x1, y1) = ax.transData.transform([[0.0, 0.0], [1.0, 1.0]])
    assert float(radius) * min(abs(x1 - x0), abs(y1 - y0)) > 4, "no piece is wide enough to sample"
    return np.asarray(center).astype(float)


def _same_color(pixel: np.ndarray, color: Any) -> bool:
    return bool(np.abs(pixel - np.asarray(to_rgba(color))).max() < 2.5 / 255)


def test_one_funnel_panel_per_height_on_one_colour_scale(hurdle_high: HeightResult, runs: dict[str, Any]) -> None:
    fig = draw_figure(hurdle_high, "funnel", list(runs.values()), label_bands=False)
    panels = [ax for ax in fig.axes if ax.get_title().startswith("apex height")]
    assert [ax.get_title().splitlines()[0] for ax in panels] == ["apex height $y_{1}$ = 0.65 m", "apex height $y_{2}$ = 0.85 m"]
    assert panels[0].get_xlim() == panels[1].get_xlim() and panels[0].get_ylim() == panels[1].get_ylim()
    image = _render(fig)
    count = max(shown_bands(height_panel(hurdle_high, h)) for h in range(2))
    colors = band_colors(count)
    for h, ax in enumerate(panels):
        mode = hurdle_high.modes[h]
        expected = [(_deep_point(ax, mode.obstacle), OBSTACLE_COLOR)]
        if h == 1:  # G_0 is a sliver too thin to sample (the hurdle is leapt from the high apex)
            expected.append((_deep_point(ax, mode.goal), GOAL_COLOR))
        expected += [(_deep_point(ax, mode.P[k]), colors[k - 1]) for k in range(1, count + 1) if not mode.P[k].is_empty()]
        for q, color in expected:
            assert _same_color(_pixel(ax, image, q), color), (h, q, _pixel(ax, image, q), to_rgba(color))
    # The navreach run's states at 0.85 m are drawn, filled, in the 0.85 m panel.
    navreach = runs["navreach"]
    color, _ = policy_style("navreach", [])
    for state, y in zip(navreach.apex_states[1:-1], navreach.heights[1:-1]):
        assert y == 0.85 and _same_color(_pixel(panels[1], image, state), color), state
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "stride to another apex height" in labels and "$G_h$ (goal at this apex height)" in labels


def test_each_flight_goes_through_its_own_apex(hurdle_high: HeightResult, runs: dict[str, Any]) -> None:
    model = hurdle_high.scenario.hopper
    run = runs["navreach"]
    path = mass_center_path(model, run)
    g, y_td, uT = model.gravity, model.touchdown_height, model.stance_time
    Y = run.heights
    assert Y[0] == 0.65 and max(Y) == 0.85
    for (x, _), y in zip(run.apex_states, Y):
        assert np.min(np.hypot(path[:, 0] - x, path[:, 1] - y)) < 1e-9
    at_td = np.flatnonzero(np.isclose(path[:, 1], y_td))
    for n, ((x, v), u) in enumerate(zip(run.apex_states[:-1], run.control_array[:, 0])):
        fall, rise = math.sqrt(2 * (Y[n] - y_td) / g), math.sqrt(2 * (Y[n + 1] - y_td) / g)
        touchdown = x + v * fall
        liftoff = touchdown + v * uT + u * uT**2 / 2
        assert np.min(np.abs(path[at_td, 0] - touchdown)) < 1e-9
        assert np.min(np.abs(path[at_td, 0] - liftoff)) < 1e-9
        assert np.isclose(liftoff + (v + u * uT) * rise, run.apex_states[n + 1][0])
    assert path[:, 1].max() == pytest.approx(0.85, abs=1e-12)
    # A run that keeps the low height never rises above it.
    assert mass_center_path(model, runs["max-accel"])[:, 1].max() == pytest.approx(0.65, abs=1e-12)


def test_the_sagittal_panel_shows_the_run_rising_for_the_leap(hurdle_high: HeightResult, runs: dict[str, Any]) -> None:
    fig = draw_figure(hurdle_high, "sagittal", [runs["navreach"]])
    (ax,) = fig.axes
    assert ax.get_ylim()[1] > 0.85
    image = _render(fig)
    color, _ = policy_style("navreach", [])
    x1 = runs["navreach"].apex_states[1][0]
    assert _same_color(_pixel(ax, image, (x1, 0.85)), color)  # the apex marker, at 0.85 m
    assert _same_color(_pixel(ax, image, (x1, 0.75)), "white")  # nothing between the apexes
    texts = [t.get_text() for t in ax.texts]
    assert "apex height $y_{1}$ = 0.65 m" in texts and "apex height $y_{2}$ = 0.85 m" in texts


def test_both_kinds_and_the_files(hurdle_high: HeightResult, runs: dict[str, Any], tmp_path: Path) -> None:
    fig = draw_figure(hurdle_high, None, list(runs.values()))
    assert len([ax for ax in fig.axes if ax.get_title().startswith("apex height")]) == 2
    assert any(ax.get_title().startswith("sagittal plane") for ax in fig.axes)
    target = save_figure(hurdle_high, tmp_path / "made" / "hurdle-high.png", runs=[runs["navreach"]], dpi=30)
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and sorted(p.name for p in target.parent.iterdir()) == ["hurdle-high.png"]


def test_what_the_height_figure_refuses(hurdle_high: HeightResult, runs: dict[str, Any], tiny_results) -> None:
    from conftest import cached_bundled, cached_heights

    from texts import TINY_YAML

    with pytest.raises(NavreachError, match="unknown figure kind 'apex'"):
        draw_figure(hurdle_high, "apex")
    modes = "apex-height modes are compared with apex-height modes of the same heights, height by height"
    course = cached_bundled("course-gap-hurdle", "float")
    other = cached_heights(TINY_YAML.replace("apex_height: 0.65", "apex_heights: [0.65, 0.75]"))
    cases = [
        (tiny_results["float"], hurdle_high, f"cannot compare the apex-height modes of 'hurdle-high' with the one-height scenario 'tiny': {modes}"),
        (hurdle_high, tiny_results["float"], f"cannot compare the apex-height modes of 'hurdle-high' with the one-height scenario 'tiny': {modes}"),
        (hurdle_high, course, f"cannot compare the apex-height modes of 'hurdle-high' with the course 'course-gap-hurdle': {modes}"),
        (course, hurdle_high, f"cannot compare the apex-height modes of 'hurdle-high' with the course 'course-gap-hurdle': {modes}"),
        (hurdle_high, other, "cannot compare 'hurdle-high' with 'tiny' height by height: apex heights 0.65, 0.85 m against 0.65, 0.75 m"),
    ]
    for first, second, message in cases:
        with pytest.raises(NavreachError) as info:
            draw_figure(first, "funnel", compare=second)
        assert str(info.value) == message
    with pytest.raises(NavreachError, match="a comparison draws the funnels only; kind 'both' cannot be compared"):
        draw_figure(hurdle_high, "both", compare=hurdle_high)
    # A run of the tiny gap is not a run of the high hurdle.
    tiny_run = simulate(tiny_results["float"], [0.5, 1.0])
    with pytest.raises(NavreachError, match="not a run of scenario 'hurdle-high'"):
        draw_figure(hurdle_high, "funnel", [tiny_run])


def test_cli_plots_height_modes_with_a_run(hurdle_high_h5: Path, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from navreach.cli import app

    def invoke(*args: object):
        return CliRunner().invoke(app, [str(a) for a in args])

    run = tmp_path / "run.json"
    assert invoke("simulate", hurdle_high_h5, "-o", run).exit_code == 0
    figure = tmp_path / "hurdle-high.png"
    done = invoke("plot", hurdle_high_h5, "--run", run, "--kind", "sagittal", "--dpi", "30", "-o", figure)
    assert done.exit_code == 0, done.stderr
    assert done.stdout.splitlines() == [f"hurdle-high: {hurdle_high_h5} -> {figure}"]
    assert figure.read_bytes()[:4] == b"\x89PNG"


def test_cli_compares_and_animates_height_modes(hurdle_high_h5: Path, hurdle_high_robust: HeightResult, runs: dict[str, Any], tmp_path: Path) -> None:
    import json

    from typer.testing import CliRunner

    from navreach.cli import app
    from navreach.store import write_result

    def invoke(*args: object):
        return CliRunner().invoke(app, [str(a) for a in args])

    robust = tmp_path / "robust.h5"
    write_result(hurdle_high_robust, robust)
    figure = tmp_path / "compare.png"
    done = invoke("plot", hurdle_high_h5, "--compare", robust, "--dpi", "10", "-o", figure)
    assert done.exit_code == 0, done.stderr
    assert done.stdout.splitlines() == [f"hurdle-high: {hurdle_high_h5} and {robust} -> {figure}"]
    assert figure.read_bytes()[:4] == b"\x89PNG"
    run = tmp_path / "run.json"
    run.write_text(json.dumps(_first_strides(runs["navreach"], 1).to_json()), encoding="utf-8")
    gif = tmp_path / "run.gif"
    done = invoke("plot", hurdle_high_h5, "--run", run, "--animate", gif, "--dpi", "10")
    assert done.exit_code == 0, done.stderr
    assert done.stdout.startswith(f"hurdle-high: {hurdle_high_h5} -> {gif} (") and gif.read_bytes()[:4] == b"GIF8"
    # A course is not compared with apex-height modes either: one line, no file.
    from conftest import cached_bundled

    course = tmp_path / "course.h5"
    write_result(cached_bundled("course-gap-hurdle", "float"), course)
    done = invoke("plot", course, "--compare", hurdle_high_h5, "-o", tmp_path / "no.png")
    assert done.exit_code == 1 and done.stderr.strip() == (
        f"navreach: error: {course}: cannot compare a course with the apex-height modes in {hurdle_high_h5}: "
        "apex-height modes are compared with apex-height modes, height by height"
    )
    assert not (tmp_path / "no.png").exists()


def test_plot_funnel_draws_one_height_and_plot_sagittal_every_apex(hurdle_high: HeightResult, runs: dict[str, Any]) -> None:
    from navreach.plotting import plot_funnel, plot_sagittal

    with pytest.raises(NavreachError, match="has a funnel per apex height"):
        plot_funnel(hurdle_high)
    assert plot_funnel(height_panel(hurdle_high, 1)).axes[0].get_xlabel() == "x [m]"
    ax = plot_sagittal(hurdle_high, [runs["navreach"]]).axes[0]
    assert ax.get_ylim()[1] > 0.85


# --------------------------------------------------------------------------------------
# Comparisons height by height, and animations of runs that change their apex height


def test_two_height_results_are_compared_height_by_height(hurdle_high: HeightResult, hurdle_high_robust: HeightResult, runs: dict[str, Any]) -> None:
    """A row of height panels per result, on the same axes and colour scale of k; each
    row's runs in the panels of their apex heights, and only in its own row."""
    navreach = runs["navreach"]
    fig = draw_figure(hurdle_high, "funnel", [navreach], compare=hurdle_high_robust, label_bands=False)
    panels = [ax for ax in fig.axes if "apex height" in ax.get_title()]
    assert [ax.get_title().split("\n")[0] for ax in panels] == [
        "nominal: apex height $y_{1}$ = 0.65 m", "nominal: apex height $y_{2}$ = 0.85 m",
        "robust: apex height $y_{1}$ = 0.65 m", "robust: apex height $y_{2}$ = 0.85 m",
    ]
    assert all(ax.get_title().endswith("against W: x ±0.01 m, $\\dot{x}$ ±0.01 m/s") for ax in panels[2:]), panels[2].get_title()
    assert len({(ax.get_xlim(), ax.get_ylim()) for ax in panels}) == 1
    image = _render(fig)
    count = max(shown_bands(height_panel(r, h)) for r in (hurdle_high, hurdle_high_robust) for h in range(2))
    colors = band_colors(count)
    sampled = 0
    for row, result in ((panels[:2], hurdle_high), (panels[2:], hurdle_high_robust)):
        for h, ax in enumerate(row):
            mode = result.modes[h]
            assert _same_color(_pixel(ax, image, _deep_point(ax, mode.obstacle)), OBSTACLE_COLOR), (result.robust, h)
            for k in range(1, count + 1):
                if not mode.P[k].is_empty() and max(float(p.chebyshev()[0]) for p in mode.P[k].pieces) > 0.03:
                    q = _deep_point(ax, mode.P[k])
                    assert _same_color(_pixel(ax, image, q), colors[k - 1]), (result.robust, h, k)
                    sampled += 1
    assert sampled >= 8
    # The robust bands are smaller: a state deep in a nominal band but in no C^h_k is white there.
    color, _ = policy_style("navreach", [])
    for state, y in zip(navreach.apex_states[1:-1], navreach.heights[1:-1]):
        assert y == 0.85 and _same_color(_pixel(panels[1], image, state), color), state
        assert not _same_color(_pixel(panels[3], image, state), color), state
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "lost (in no $R^h_k$ / $C^h_k$)" in labels


def _frame_writer() -> Any:
    """A movie writer (matplotlib's AbstractMovieWriter) that keeps each frame's pixels."""
    from matplotlib.animation import AbstractMovieWriter

    class Frames(AbstractMovieWriter):
        def setup(self, fig: Any, outfile: Any, dpi: Any = None) -> None:
            super().setup(fig, outfile, dpi)
            self.frames: list[np.ndarray] = []

        def grab_frame(self, **kwargs: Any) -> None:
            self.fig.canvas.draw()
            self.frames.append(np.asarray(self.fig.canvas.buffer_rgba()).astype(float) / 255.0)

        def finish(self) -> None:
            pass

    return Frames(fps=20)


def test_frame_times_follow_strides_of_each_apex_height(hurdle_high: HeightResult, runs: dict[str, Any]) -> None:
    """Every apex of the run whose last apex comes latest is a frame, with
    FRAMES_PER_STRIDE frames evenly over each of its strides, whatever their lengths."""
    from navreach.plotting import FRAMES_PER_STRIDE, frame_times
    from navreach.plotting.sagittal import apex_times, stride_time, timed_mass_center_path

    model = hurdle_high.scenario.hopper
    navreach = runs["navreach"]
    apexes = apex_times(model, navreach)
    g, y_td, uT = model.gravity, model.touchdown_height, model.stance_time
    written = np.cumsum([0.0] + [math.sqrt(2 * (a - y_td) / g) + uT + math.sqrt(2 * (b - y_td) / g)
                                 for a, b in zip(navreach.heights[:-1], navreach.heights[1:])])
    assert np.allclose(apexes, written) and apexes[1] - apexes[0] > stride_time(model) + 0.05  # the rise to 0.85 m is longer
    times = frame_times(model, [navreach])
    assert np.array_equal(times[: FRAMES_PER_STRIDE * navreach.strides + 1 : FRAMES_PER_STRIDE], apexes)
    for n in range(navreach.strides):
        within = np.diff(times[n * FRAMES_PER_STRIDE:(n + 1) * FRAMES_PER_STRIDE + 1])
        assert np.allclose(within, (apexes[n + 1] - apexes[n]) / FRAMES_PER_STRIDE)
    assert times[-1] == pytest.approx(float(timed_mass_center_path(model, navreach)[0][-1]))
    # With max-accel's run (5 strides at 0.65 m, its last apex later) the frames follow that one.
    both = frame_times(model, [navreach, runs["max-accel"]])
    assert np.allclose(both[: 5 * FRAMES_PER_STRIDE + 1], np.arange(5 * FRAMES_PER_STRIDE + 1) * stride_time(model) / FRAMES_PER_STRIDE)


def test_a_height_run_is_animated_height_panel_by_height_panel(hurdle_high: HeightResult, runs: dict[str, Any], tmp_path: Path) -> None:
    """Each apex state appears, when the run reaches it, in the panel of its apex height,
    and at its own apex height in the sagittal plane: the run is seen rising for the leap."""
    from navreach.plotting import FRAMES_PER_STRIDE, HOLD_FRAMES, draw_animation, frame_times

    run = _first_strides(runs["navreach"], 1)
    assert run.heights == [0.65, 0.85]
    anim = draw_animation(hurdle_high, [run], label_bands=False, dpi=40)
    writer = _frame_writer()
    anim.save(tmp_path / "unused.gif", writer=writer, dpi=40)  # type: ignore[arg-type]
    assert not list(tmp_path.iterdir())
    fig = writer.fig
    panels = [ax for ax in fig.axes if ax.get_title().startswith("apex height")]
    sagittal = next(ax for ax in fig.axes if ax.get_title().startswith("sagittal plane"))
    clock = next(ax for ax in fig.axes if ax.get_title() == "mass-center x against time")
    assert len(panels) == 2 and clock.get_xlabel().startswith("t [s] (grey lines: apex times; ") and clock.get_ylabel() == "x [m]"
    color, _ = policy_style("navreach", [])
    before, at = writer.frames[FRAMES_PER_STRIDE - 1], writer.frames[FRAMES_PER_STRIDE]
    q0, q1 = run.apex_array[0], run.apex_array[1]
    assert not _same_color(_pixel(panels[1], before, q1), color)
    assert _same_color(_pixel(panels[1], at, q1), color)  # filled in the 0.85 m panel
    assert not _same_color(_pixel(panels[0], at, q1), color)  # hollow where the stride lands in the 0.65 m one
    assert _same_color(_pixel(panels[0], at, q0), color)
    # The apex marker at 0.85 m in the sagittal plane appears with the apex.
    assert not _same_color(_pixel(sagittal, before, (q1[0], 0.85)), color)
    assert _same_color(_pixel(sagittal, at, (q1[0], 0.85)), color)
    assert len(writer.frames) == len(frame_times(hurdle_high.scenario.hopper, [run])) + HOLD_FRAMES


def _first_strides(run: Any, strides: int) -> Any:
    """*run* cut after *strides* strides (an animation of a few strides is cheap)."""
    import dataclasses

    return dataclasses.replace(run, records=run.records[: strides + 1], outcome="max-strides")
