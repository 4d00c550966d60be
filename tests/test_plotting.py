"""Tests of navreach.plotting and ``navreach plot``: the funnel and sagittal figures.

The figures are checked by what they are made of: written files by their type and size,
rendered funnels by the colour of the pixels at known states (G green, O red, P_k its
shade of blue, lost states white, W black and to scale), and sagittal paths by
Equation 2.  Robust results are computed with a small K, so that the suite stays quick.
"""

from __future__ import annotations

import ast
import dataclasses
import json
import os
import shutil
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.offsetbox import AnchoredOffsetbox
from typer.testing import CliRunner, Result

from navreach import compute_reach, load_scenario, parse_scenario, write_result
from navreach.cli import app
from navreach.control import classify_state
from navreach.errors import NavreachError
from navreach.hopper import fall_time
from navreach.plotting import (
    DISTURBANCE_COLOR,
    FRAMES_PER_STRIDE,
    GOAL_COLOR,
    HOLD_FRAMES,
    LOST_COLOR,
    OBSTACLE_COLOR,
    STANCE_DIP,
    AnimationInfo,
    RunFile,
    band_colors,
    disturbance_text,
    draw_figure,
    frame_times,
    mass_center_path,
    panel_names,
    parse_run,
    plot_funnel,
    plot_sagittal,
    read_run,
    save_animation,
    save_figure,
)
from navreach.plotting.animate import MAX_ANIMATED_STRIDES
from navreach.plotting.labels import run_label
from navreach.plotting.sagittal import stride_time, timed_mass_center_path
from navreach.result import ReachResult
from navreach.runs import Run, Stride, write_run
from navreach.simulate import simulate, trial_seed

from clicheck import assert_usage_error
from texts import CUBE_YAML

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
FIXTURES = Path(__file__).resolve().parent / "fixtures"

#: The gap's documented start: min J_q = 5; navreach reaches G, max-accel enters O.
GAP_START = (-0.5, 0.3)


PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

runner = CliRunner()


def _result(name: str, arithmetic: str = "float", max_steps: int = 5) -> ReachResult:
    return compute_reach(load_scenario(SCENARIOS / f"{name}.yaml"), arithmetic, max_steps=max_steps)


@pytest.fixture(scope="module")
def gap() -> ReachResult:
    return _result("gap")


@pytest.fixture(scope="module")
def gap_exact() -> ReachResult:
    return _result("gap", "exact")


@pytest.fixture(scope="module")
def integrator() -> ReachResult:
    return _result("double_integrator", max_steps=4)


@pytest.fixture(scope="module")
def gap_runs(gap: ReachResult, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The gap's navreach and max-accel runs from the documented start, as run files."""
    folder = tmp_path_factory.mktemp("runs")
    files = {}
    for policy in ("navreach", "max-accel"):
        path = folder / f"gap-{policy}.json"
        write_run(simulate(gap, GAP_START, policy), path)
        files[policy] = path
    return files


@pytest.fixture(scope="module")
def gap_file(gap: ReachResult, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("result") / "gap.h5"
    write_result(gap, path)
    return path


#: The seeded apex noise of the runs drawn on the robust figures: as large as gap-robust's W.
NOISE = (0.01, 0.01)
NOISE_SEED = 2


@pytest.fixture(scope="module")
def robust() -> ReachResult:
    """gap-robust's robust sets C_0 .. C_6 (W: +-1 cm, +-1 cm/s)."""
    return compute_reach(load_scenario(SCENARIOS / "gap-robust.yaml"), max_steps=6)


@pytest.fixture(scope="module")
def nominal() -> ReachResult:
    """gap-robust's nominal sets up to K = 8: more bands than ``robust``, so that a shared
    colour scale differs from the robust panel's own."""
    return compute_reach(load_scenario(SCENARIOS / "gap-robust.yaml"), max_steps=8, nominal=True)


def _write_noisy_run(run: Run, path: Path) -> Path:
    """A run file that records its noise and seed, as ``tools/figures.py`` writes them."""
    write_run(run, path)
    return path


@pytest.fixture(scope="module")
def noisy_runs(nominal: ReachResult, robust: ReachResult, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One seeded noisy navreach run on each: from the gap's start on the nominal sets, from
    the middle of the robust P_3 on the robust sets (the gap's start needs 20 robust steps)."""
    folder = tmp_path_factory.mktemp("noisy")
    inner = np.asarray(max((p.chebyshev() for p in robust.P[3].pieces), key=lambda rc: float(rc[0]))[1]).astype(float)
    return {
        "nominal": _write_noisy_run(simulate(nominal, GAP_START, "navreach", noise=NOISE, seed=NOISE_SEED), folder / "nominal.json"),
        "robust": _write_noisy_run(simulate(robust, inner.tolist(), "navreach", noise=NOISE, seed=NOISE_SEED), folder / "robust.json"),
    }


@pytest.fixture(scope="module")
def robust_files(nominal: ReachResult, robust: ReachResult, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("robust")
    files = {"nominal": folder / "gap-robust-nominal.h5", "robust": folder / "gap-robust.h5"}
    write_result(nominal, files["nominal"])
    write_result(robust, files["robust"])
    return files


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# --------------------------------------------------------------------------------------
# Written files


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == PNG_MAGIC and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


@pytest.mark.parametrize("suffix", [".png", ".pdf", ".svg"])
def test_each_format_is_written_with_its_type(gap: ReachResult, gap_runs: dict[str, Path], tmp_path: Path, suffix: str) -> None:
    target = tmp_path / f"gap{suffix}"
    assert save_figure(gap, target, "both", list(gap_runs.values())) == target
    data = target.read_bytes()
    assert _files(tmp_path) == [target.name]  # no temporary file left behind
    assert 10_000 < len(data) < 2_000_000
    if suffix == ".png":
        width, height = _png_size(data)
        assert (width, height) == (1400, 560)  # 14 x 5.6 inches at 100 dpi
    elif suffix == ".pdf":
        assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")
    else:
        text = data.decode("utf-8")
        assert text.startswith("<?xml") and "<svg" in text and text.rstrip().endswith("</svg>")


def test_png_resolution_and_kinds(gap: ReachResult, tmp_path: Path) -> None:
    sizes = {}
    for kind in ("funnel", "sagittal"):
        target = tmp_path / f"{kind}.png"
        save_figure(gap, target, kind, dpi=50)
        sizes[kind] = _png_size(target.read_bytes())
    assert sizes == {"funnel": (350, 300), "sagittal": (400, 210)}


@pytest.mark.parametrize("suffix", [".pdf", ".svg"])
def test_vector_files_repeat(gap: ReachResult, tmp_path: Path, suffix: str) -> None:
    """No date or random id in PDF and SVG: the same figure gives the same bytes."""
    first, second = tmp_path / f"a{suffix}", tmp_path / f"b{suffix}"
    save_figure(gap, first, "funnel")
    save_figure(gap, second, "funnel")
    assert first.read_bytes() == second.read_bytes()


# --------------------------------------------------------------------------------------
# The colours of a rendered funnel


def _render(ax: Any) -> np.ndarray:
    fig = ax.figure
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).astype(float) / 255.0


def _pixel(ax: Any, image: np.ndarray, q: Any) -> np.ndarray:
    x, y = ax.transData.transform(np.asarray(q, dtype=float))
    return image[int(round(image.shape[0] - y)), int(round(x))]


def _pixels_per_unit(ax: Any) -> float:
    (x0, y0), (x1, y1) = ax.transData.transform([[0.0, 0.0], [1.0, 1.0]])
    return min(abs(x1 - x0), abs(y1 - y0))


def _deep_point(ax: Any, union: Any) -> np.ndarray:
    """The centre of the largest inscribed cube of *union*'s pieces, at least 4 pixels deep."""
    best = max((p.chebyshev() for p in union.pieces), key=lambda rc: float(rc[0]))
    radius, center = best
    assert float(radius) * _pixels_per_unit(ax) > 4, "no piece is wide enough to sample"
    return np.asarray(center).astype(float)


def _lost_point(result: ReachResult, ax: Any) -> np.ndarray:
    """A lost state whose neighbours 4 pixels away are lost too, outside the box of W
    (of a rendered robust funnel)."""
    step = 4 / _pixels_per_unit(ax)
    boxes = [a.get_window_extent() for a in ax.artists]
    (xlo, xhi), (vlo, vhi) = result.scenario.hopper.domain
    for x in np.linspace(xlo + 0.05, xhi - 0.05, 31):
        for v in np.linspace(vlo + 0.05, vhi - 0.05, 31):
            if any(box.expanded(1.1, 1.1).contains(*ax.transData.transform((x, v))) for box in boxes):
                continue
            around = [(x + dx, v + dv) for dx in (-step, 0, step) for dv in (-step, 0, step)]
            if all(classify_state(result, q)[0] == "lost" for q in around):
                return np.array([x, v])
    raise AssertionError("no lost state found")


def _same_color(pixel: np.ndarray, color: Any) -> bool:
    return bool(np.abs(pixel - np.asarray(to_rgba(color))).max() < 2.5 / 255)


@pytest.mark.parametrize("mode", ["float", "exact"])
def test_funnel_colors_at_known_states(gap: ReachResult, gap_exact: ReachResult, mode: str) -> None:
    result = gap if mode == "float" else gap_exact
    ax = plot_funnel(result, label_bands=False).axes[0]
    image = _render(ax)
    K = result.sets.K
    expected = [(_deep_point(ax, result.problem.goal), GOAL_COLOR), (_deep_point(ax, result.problem.obstacle), OBSTACLE_COLOR)]
    colors = band_colors(K)
    for k in range(1, K + 1):
        expected.append((_deep_point(ax, result.P[k]), colors[k - 1]))
    expected.append((_lost_point(result, ax), LOST_COLOR))
    for q, color in expected:
        region, steps = classify_state(result, q.tolist())
        assert _same_color(_pixel(ax, image, q), color), (q, region, steps, _pixel(ax, image, q), to_rgba(color))


def test_band_shades_darken_towards_the_goal() -> None:
    colors = np.array(band_colors(20))[:, :3]
    luminance = colors @ [0.299, 0.587, 0.114]
    assert np.all(np.diff(luminance) > 0)  # lighter as k grows
    assert luminance[-1] < 0.9 and np.all(colors[:, 2] > colors[:, 0])  # still blue, never white
    assert band_colors(1) == band_colors(5)[:1]


def test_max_k_draws_later_bands_as_lost(gap: ReachResult) -> None:
    ax = plot_funnel(gap, max_k=2, label_bands=False).axes[0]
    image = _render(ax)
    assert _same_color(_pixel(ax, image, _deep_point(ax, gap.P[2])), band_colors(2)[1])
    assert _same_color(_pixel(ax, image, _deep_point(ax, gap.P[3])), LOST_COLOR)
    assert ax.get_title().startswith("gap: apex plane") and "k <= 2" in ax.get_title()


def test_outlines_leave_the_sets_unfilled(gap: ReachResult) -> None:
    ax = plot_funnel(gap, outlines=True, label_bands=False).axes[0]
    image = _render(ax)
    assert _same_color(_pixel(ax, image, _deep_point(ax, gap.P[3])), LOST_COLOR)
    assert _same_color(_pixel(ax, image, _deep_point(ax, gap.problem.goal)), GOAL_COLOR)
    assert len(ax.collections) == gap.sets.K  # one outline per R_k


def test_bands_are_labelled_with_k(gap: ReachResult) -> None:
    ax = plot_funnel(gap).axes[0]
    labels = sorted(int(t.get_text()) for t in ax.texts)
    assert labels and set(labels) <= set(range(1, gap.sets.K + 1)) and 1 in labels
    assert [t for t in plot_funnel(gap, label_bands=False).axes[0].texts] == []


def test_funnel_axes_legend_and_colorbar(gap: ReachResult, gap_runs: dict[str, Path]) -> None:
    fig = draw_figure(gap, "funnel", [gap_runs["navreach"], gap_runs["max-accel"]])
    ax, bar = fig.axes
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == r"$\dot{x}$ [m/s]"
    assert ax.get_xlim() == (-1.0, 2.0) and ax.get_ylim() == (-1.5, 1.5)
    assert "gap" in fig.get_suptitle()
    assert [float(t) for t in bar.get_yticks()] == [1.0, 2.0, 3.0, 4.0, 5.0]
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels[:3] == ["G (goal)", "O (obstacle)", "lost (in no $R_k$)"]
    assert "navreach: in G after 5 strides" in labels and "max-accel: in O after 4 strides" in labels
    assert "start" in labels


def test_a_run_is_drawn_at_its_apex_states(gap: ReachResult, gap_runs: dict[str, Path]) -> None:
    run = read_run(gap_runs["navreach"])
    ax = plot_funnel(gap, [run], label_bands=False).axes[0]
    line = ax.lines[0]
    assert np.allclose(np.column_stack(line.get_data()), run.apex_states)
    image = _render(ax)
    start_color = line.get_color()
    assert _same_color(_pixel(ax, image, run.start), start_color)


def test_affine_funnel_axis_labels(integrator: ReachResult) -> None:
    ax = plot_funnel(integrator).axes[0]
    assert ax.get_xlabel() == "p [m]" and ax.get_ylabel() == "v [m/s]"


# --------------------------------------------------------------------------------------
# No seams: each set is one path, and touching sets leave no light hairline between them

#: The resolution at which the issue saw the seams, and the one the vector files are
#: rasterized at here.
SEAM_DPI = 250

#: How far from an edge (pixels) the sets on either side are read, and how much lighter
#: than the lighter of them (per channel, of 255) an edge pixel may be: rounding only.
SEAM_REACH = 3
SEAM_TOLERANCE = 4 / 255


def _drawn_sets(result: ReachResult) -> list[tuple[str, Any, Any]]:
    """``(name, union, colour)`` of each filled set, in drawing order (later ones on top)."""
    colors = band_colors(result.sets.K)
    bands = [(f"P{k}", result.P[k], colors[k - 1]) for k in range(1, result.sets.K + 1)]
    return [*bands, ("G", result.problem.goal, GOAL_COLOR), ("O", result.problem.obstacle, OBSTACLE_COLOR)]


def _edge_samples(result: ReachResult, ax: Any, step: float) -> list[tuple[np.ndarray, set[str], np.ndarray]]:
    """Points on the edges of the drawn pieces where only filled sets are near: each with
    the sets seen within SEAM_REACH pixels (*step* pixels per data unit) and the lightest
    colour those sets allow (their channel-wise maximum)."""
    drawn = _drawn_sets(result)
    # Within SEAM_REACH pixels, densely enough to see a lost strip a pixel wide.
    angles = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
    radii = np.linspace(0.5, SEAM_REACH, 6) / step
    ring = np.vstack([r * np.column_stack([np.cos(angles), np.sin(angles)]) for r in radii])
    points = []
    for _, union, _ in drawn:
        for piece in union.pieces:
            V = np.asarray(piece.vertices).astype(float)
            for a, b in zip(V, np.roll(V, -1, axis=0)):
                points += [a + t * (b - a) for t in np.linspace(0.05, 0.95, 40)]
    Q = np.array(points)
    around = (Q[:, None, :] + ring[None, :, :]).reshape(-1, 2)
    owner = np.full(len(around), -1)
    for i, (_, union, _) in enumerate(drawn):  # the topmost set containing each point
        owner[union.contains_points(around)] = i
    owner = owner.reshape(len(Q), len(ring))
    samples = []
    for q, owners in zip(Q, owner):
        if owners.min() < 0:
            continue  # near a lost state or outside D: a true edge, not a seam
        seen = {drawn[i][0] for i in owners}
        lightest = np.max([to_rgba(drawn[i][2])[:3] for i in set(owners.tolist())], axis=0)
        samples.append((q, seen, lightest))
    return samples


def _assert_no_seams(result: ReachResult, ax: Any, image: np.ndarray, scale: float) -> None:
    """No pixel on a shared edge is lighter than the sets on both sides of it.

    *image* is the rendered figure (RGB in [0, 1]) and *scale* its pixels per display
    unit of *ax*.
    """
    (x0, y0), (x1, y1) = ax.transData.transform([[0.0, 0.0], [1.0, 1.0]])
    step = min(abs(x1 - x0), abs(y1 - y0)) * scale
    samples = _edge_samples(result, ax, step)
    inside = [s for s in samples if len(s[1]) == 1]  # an edge two pieces of one set share
    between = [s for s in samples if len(s[1]) == 2]
    assert len(inside) > 50 and len(between) > 50, (len(inside), len(between))
    height = image.shape[0]
    for q, seen, lightest in samples:
        x, y = ax.transData.transform(q) * scale
        pixel = image[int(height - y), int(x), :3]
        assert np.all(pixel <= lightest + SEAM_TOLERANCE), (q, sorted(seen), np.round(pixel * 255), np.round(lightest * 255))


@pytest.fixture(scope="module")
def seam_results(gap: ReachResult, robust: ReachResult) -> dict[str, ReachResult]:
    """The gap (O of three pieces, bands that touch) and gap-robust (bands of many pieces)."""
    return {"gap": gap, "robust": robust}


@pytest.mark.parametrize("name", ["gap", "robust"])
def test_each_set_is_one_path_in_svg(seam_results: dict[str, ReachResult], name: str, tmp_path: Path) -> None:
    import xml.etree.ElementTree as ET

    from matplotlib.colors import to_hex

    result = seam_results[name]
    target = tmp_path / "funnel.svg"
    save_figure(result, target, "funnel")
    svg = "{http://www.w3.org/2000/svg}"
    root = ET.fromstring(target.read_text(encoding="utf-8"))
    funnel = next(g for g in root.iter(f"{svg}g") if g.get("id") == "axes_1")
    paths = list(funnel.iter(f"{svg}path"))
    for set_name, union, color in _drawn_sets(result):
        (group,) = [g for g in funnel.iter(f"{svg}g") if g.get("id") == f"navreach-{set_name}"]
        (path,) = list(group.iter(f"{svg}path"))
        assert path.get("d").count("M ") == len(union.pieces) and path.get("d").count("z") == len(union.pieces)
        fill = f"fill: {to_hex(color)}"
        assert sum(fill in (p.get("style") or "") for p in paths) == 1, set_name  # no other path of its colour
    assert sum(len(u.pieces) for _, u, _ in _drawn_sets(result)) > len(_drawn_sets(result))  # pieces were joined


@pytest.mark.parametrize("name", ["gap", "robust"])
def test_no_seams_when_the_fills_are_antialiased(seam_results: dict[str, ReachResult], name: str) -> None:
    """Agg with antialiased fills, as PDF and SVG viewers draw them: no light hairlines."""
    result = seam_results[name]
    ax = plot_funnel(result, label_bands=False).axes[0]
    for patch in ax.patches:
        patch.set_antialiased(True)
    fig = ax.figure
    fig.set_dpi(SEAM_DPI)
    _assert_no_seams(result, ax, _render(ax), 1.0)


@pytest.mark.skipif(shutil.which("pdftoppm") is None, reason="needs pdftoppm (poppler) to rasterize the PDF")
@pytest.mark.parametrize("name", ["gap", "robust"])
def test_no_seams_in_the_pdf(seam_results: dict[str, ReachResult], name: str, tmp_path: Path) -> None:
    from PIL import Image

    result = seam_results[name]
    fig = draw_figure(result, "funnel", label_bands=False)
    pdf = tmp_path / "funnel.pdf"
    fig.savefig(pdf, format="pdf")  # the axes keep the layout of this drawing
    subprocess.run(["pdftoppm", "-r", str(SEAM_DPI), "-png", "-singlefile", str(pdf), str(tmp_path / "funnel")], check=True)
    with Image.open(tmp_path / "funnel.png") as raster:
        image = np.asarray(raster.convert("RGB")).astype(float) / 255.0
    _assert_no_seams(result, fig.axes[0], image, SEAM_DPI / fig.dpi)


# --------------------------------------------------------------------------------------
# Robust results: the sets C_k, W to scale


def _disturbance_boxes(ax: Any) -> list[AnchoredOffsetbox]:
    return [a for a in ax.artists if isinstance(a, AnchoredOffsetbox)]


def _drawn_disturbance(ax: Any) -> Any:
    """The artist that draws W (a polygon, or a line for a point or a segment)."""
    (box,) = _disturbance_boxes(ax)
    drawing = box.get_child().get_children()[0]  # HPacker: [W in data units, its label]
    (artist,) = drawing.get_children()
    return artist


def _state_where(ax: Any, result: ReachResult, wanted: Any) -> np.ndarray:
    """A state of D where *wanted(q)* holds, and holds 4 pixels around it too."""
    step = 4 / _pixels_per_unit(ax)
    (xlo, xhi), (vlo, vhi) = result.scenario.hopper.domain
    for x in np.linspace(xlo + 0.05, xhi - 0.05, 61):
        for v in np.linspace(vlo + 0.05, vhi - 0.05, 61):
            if all(wanted((x + dx, v + dv)) for dx in (-step, 0, step) for dv in (-step, 0, step)):
                return np.array([x, v])
    raise AssertionError("no such state")


@pytest.fixture(scope="module")
def robust_exact() -> ReachResult:
    return compute_reach(load_scenario(SCENARIOS / "gap-robust.yaml"), "exact", max_steps=6)


@pytest.mark.parametrize("mode", ["float", "exact"])
def test_robust_funnel_colors_at_known_states(robust: ReachResult, robust_exact: ReachResult, mode: str) -> None:
    """The bands are the robust partition P_k = C_k minus C_{k-1}; white is in no C_k."""
    result = robust if mode == "float" else robust_exact
    assert result.robust
    ax = plot_funnel(result, label_bands=False).axes[0]
    image = _render(ax)
    K = result.sets.K
    colors = band_colors(K)
    expected = [(_deep_point(ax, result.problem.goal), GOAL_COLOR), (_deep_point(ax, result.problem.obstacle), OBSTACLE_COLOR)]
    for k in range(1, K + 1):
        q = _deep_point(ax, result.P[k])
        assert classify_state(result, q.tolist()) == ("reachable", k)  # robust steps k
        expected.append((q, colors[k - 1]))
    expected.append((_lost_point(result, ax), LOST_COLOR))
    for q, color in expected:
        assert _same_color(_pixel(ax, image, q), color), (q, classify_state(result, q.tolist()), _pixel(ax, image, q), to_rgba(color))


def test_robust_funnel_says_robust_and_states_W(robust: ReachResult, nominal: ReachResult) -> None:
    fig = draw_figure(robust, "funnel")
    ax, bar = fig.axes
    assert "robust partition $P_k" in ax.get_title()
    assert r"W: x ±0.01 m, $\dot{x}$ ±0.01 m/s" in ax.get_title()
    assert bar.get_ylabel().startswith("k: robust steps")
    assert [t.get_text() for t in fig.legends[0].get_texts()][:3] == ["G (goal)", "O (obstacle)", "lost (in no $C_k$)"]
    fig = draw_figure(nominal, "funnel")
    ax, bar = fig.axes
    assert "W" not in ax.get_title() and "robust" not in bar.get_ylabel() and _disturbance_boxes(ax) == []
    assert [t.get_text() for t in fig.legends[0].get_texts()][2] == "lost (in no $R_k$)"


def test_W_is_drawn_to_scale_in_a_free_corner(robust: ReachResult) -> None:
    ax = plot_funnel(robust, label_bands=False).axes[0]
    image = _render(ax)
    polygon = _drawn_disturbance(ax)
    extent = polygon.get_window_extent()
    V = robust.problem.disturbance.vertices.astype(float)
    (x0, y0), (x1, y1) = ax.transData.transform([V.min(axis=0), V.max(axis=0)])
    assert abs(extent.width - (x1 - x0)) < 0.01 and abs(extent.height - (y1 - y0)) < 0.01  # data units
    assert 2 < extent.width < 6  # 2 cm of the 3 m wide axes
    middle = image[int(image.shape[0] - (extent.y0 + extent.y1) / 2), int((extent.x0 + extent.x1) / 2)]
    assert _same_color(middle, DISTURBANCE_COLOR)
    # The lower left corner of the gap's funnel is lost: W goes there, inside the axes.
    box = ax.bbox
    assert box.x0 < extent.x0 < box.x0 + 0.3 * box.width and box.y0 < extent.y0 < box.y0 + 0.15 * box.height


def test_W_makes_room_for_a_run(robust: ReachResult) -> None:
    corner = [[-0.95, -1.45], [-0.9, -1.4]]
    run = parse_run({"policy": "navreach", "start": corner[0], "apex_states": corner, "controls": [0.0], "outcome": "lost"}, "corner.json")
    (alone,) = _disturbance_boxes(plot_funnel(robust).axes[0])
    (beside,) = _disturbance_boxes(plot_funnel(robust, [run]).axes[0])
    assert alone.loc == AnchoredOffsetbox.codes["lower left"] and beside.loc != alone.loc


def test_robust_outlines_are_the_boundaries_of_C_k(robust: ReachResult) -> None:
    """Not of the eroded sets E_k = C_k (-) W that the controller aims at (0.01 inside)."""
    from navreach.plotting.colors import OUTLINE_LIGHTEST

    ax = plot_funnel(robust, outlines=True, label_bands=False).axes[0]
    K = robust.sets.K
    colors = [to_rgba(c) for c in band_colors(K, OUTLINE_LIGHTEST)]
    assert len(ax.collections) == K
    ks = [colors.index(to_rgba(c.get_colors()[0])) + 1 for c in ax.collections]
    assert ks == list(range(K, 0, -1))  # largest k first: each edge in the k where it appears
    eps = 1e-3
    for k, collection in zip(ks, ax.collections):
        segments = collection.get_segments()
        assert len(segments)
        for a, b in segments:
            d = (b - a) / np.linalg.norm(b - a)
            mid, normal = (a + b) / 2, np.array([-d[1], d[0]])
            sides = robust.R[k].contains_points(np.array([mid + eps * normal, mid - eps * normal]))
            assert sides[0] != sides[1], (k, a, b)


INTEGRATOR_W = {
    "box": ("{lower: [-0.05, 0.0], upper: [0.05, 0.1]}", "W: p ±0.05 m, v [0, 0.1] m/s"),
    "point": ("{lower: [0.05, 0.0], upper: [0.05, 0.0]}", "W: p = 0.05 m, v = 0 m/s"),
    "triangle": ("{A: [[1, 1], [-1, 1], [0, -1]], b: [0.1, 0.1, 0]}", "W within p ±0.1 m, v [0, 0.1] m/s"),
}


@pytest.mark.parametrize("shape", sorted(INTEGRATOR_W))
def test_W_of_any_shape_is_stated_and_drawn(shape: str) -> None:
    given, text = INTEGRATOR_W[shape]
    yaml = (SCENARIOS / "double_integrator.yaml").read_text(encoding="utf-8") + f"disturbance: {given}\n"
    result = compute_reach(parse_scenario(yaml), max_steps=2)
    assert result.robust and disturbance_text(result) == text
    ax = plot_funnel(result, label_bands=False).axes[0]
    assert text in ax.get_title()
    _render(ax)
    artist = _drawn_disturbance(ax)
    if shape == "point":
        assert artist.get_marker() == "o" and len(artist.get_xdata()) == 1
    else:
        V = result.problem.disturbance.vertices.astype(float)
        assert np.allclose(artist.get_xy()[: len(V)], V)
    nominal = compute_reach(parse_scenario(yaml), max_steps=2, nominal=True)
    assert disturbance_text(nominal) is None and _disturbance_boxes(plot_funnel(nominal).axes[0]) == []


def test_a_seeded_noisy_run_says_so(nominal: ReachResult, noisy_runs: dict[str, Path]) -> None:
    run = read_run(noisy_runs["nominal"])
    assert run.noise == NOISE and run.seed == NOISE_SEED
    fig = draw_figure(nominal, "funnel", [run])
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(label.startswith("navreach (one run, noise ±0.01, ±0.01, seed 2): ") for label in labels), labels
    # A format-1 file with the noise and seed keys tools/figures.py used to add: the same label.
    old = read_run(FIXTURES / "run-v1-gap-robust-nominal-noise.json")
    assert old.scenario_sha256 is None and old.noise_mode is None
    assert run_label("navreach", [old]) == "navreach (one run, noise ±0.01, ±0.01, seed 2): lost after 4 strides"


def test_labels_name_the_noise_set_its_mode_and_the_trial(nominal: ReachResult) -> None:
    def label(**kwargs: Any) -> str:
        return run_label("navreach", [simulate(nominal, GAP_START, steps=1, **kwargs)])

    assert label() == "navreach: max-strides after 1 stride"
    assert label(noise=[0.0, 0.0], seed=3) == "navreach: max-strides after 1 stride"  # no noise at all
    assert label(noise="W", seed=3) == "navreach (one run, noise W, seed 3): max-strides after 1 stride"
    assert label(noise=[0.01, 0.0], noise_mode="vertices") == "navreach (one run, vertices noise ±0.01, ±0, seed 0): max-strides after 1 stride"
    assert label(noise="W", noise_mode="adversarial") == "navreach (one run, adversarial noise W, seed 0): max-strides after 1 stride"
    assert label(noise="W", seed=trial_seed(5, 7)) == "navreach (one run, noise W, seed 5, trial 7): max-strides after 1 stride"


# --------------------------------------------------------------------------------------
# Two results side by side (compare)


def test_comparison_shares_limits_and_colours(nominal: ReachResult, robust: ReachResult, noisy_runs: dict[str, Path]) -> None:
    # Sampled without runs, which would hide the states sampled; the runs are checked below.
    fig = draw_figure(nominal, compare=robust, label_bands=False)
    left, right, bar = fig.axes
    assert left.get_xlim() == right.get_xlim() == (-1.0, 2.0) and left.get_ylim() == right.get_ylim() == (-1.5, 1.5)
    assert left.get_title() == "nominal: minimum-step partition $P_k$\nno disturbance (the scenario's W left out)"
    assert right.get_title().startswith("robust: partition $P_k = C_k")
    assert right.get_title().endswith(r"against W: x ±0.01 m, $\dot{x}$ ±0.01 m/s")
    assert fig.get_suptitle().startswith("gap-robust: ")
    # One colour bar for both: K = 8 of the nominal result; k = 2 is not the robust panel's own shade.
    count = nominal.sets.K
    assert (nominal.sets.K, robust.sets.K) == (8, 6)
    assert [float(t) for t in bar.get_yticks()] == [float(k) for k in range(1, count + 1)]
    assert bar.get_ylabel() == "k: fewest strides to G (nominal), robust steps (robust)"
    colors = band_colors(count)
    assert not _same_color(np.asarray(colors[1]), band_colors(robust.sets.K)[1])
    image = _render(left)
    for ax, result in ((left, nominal), (right, robust)):
        for k in range(1, result.sets.K + 1):
            q = _deep_point(ax, result.P[k])
            assert _same_color(_pixel(ax, image, q), colors[k - 1]), (result.robust, k, q)
    # A state in the nominal funnel but in no C_k: blue on the left, white on the right.
    q = _state_where(left, robust, lambda s: classify_state(nominal, s)[0] == "reachable" and classify_state(robust, s)[0] == "lost")
    assert _same_color(_pixel(left, image, q), colors[classify_state(nominal, q.tolist())[1] - 1])
    assert _same_color(_pixel(right, image, q), LOST_COLOR)
    assert _disturbance_boxes(left) == [] and len(_disturbance_boxes(right)) == 1  # W on the robust panel
    # Each panel draws and names its own run, under it.
    fig = draw_figure(nominal, runs=[noisy_runs["nominal"]], compare=robust, compare_runs=[noisy_runs["robust"]])
    left, right, bar = fig.axes
    for ax, name in ((left, "nominal"), (right, "robust")):
        (label,) = [t.get_text() for t in ax.get_legend().get_texts()]
        run = read_run(noisy_runs[name])
        assert label.startswith("navreach (one run, noise ±0.01, ±0.01, seed 2): ")
        assert f"after {run.strides} stride" in label
        assert np.allclose(np.column_stack(ax.lines[0].get_data()), run.apex_states)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["G (goal)", "O (obstacle)", "lost (in no $R_k$ / $C_k$)", "start"]


def test_panel_names(gap: ReachResult, gap_exact: ReachResult, nominal: ReachResult, robust: ReachResult) -> None:
    assert panel_names(nominal, robust) == ("nominal", "robust")
    assert panel_names(robust, nominal) == ("robust", "nominal")
    assert panel_names(gap, robust) == ("gap, nominal", "gap-robust, robust")
    assert panel_names(gap, gap_exact) == ("gap (float)", "gap (exact)")
    assert panel_names(gap, nominal) == ("gap (float)", "gap-robust (float)")
    assert panel_names(gap, _result("gap", max_steps=3)) == ("gap (float, K = 5)", "gap (float, K = 3)")


def test_a_comparison_of_the_same_kind(gap: ReachResult, gap_exact: ReachResult) -> None:
    fig = draw_figure(gap, compare=gap_exact, outlines=True, max_k=3)
    left, right, bar = fig.axes
    assert left.get_title() == "gap (float): sets $R_k$, k <= 3\nno disturbance"
    assert right.get_title() == "gap (exact): sets $R_k$, k <= 3\nno disturbance"
    assert bar.get_ylabel() == "k: boundary of $R_k$" and len(left.collections) == len(right.collections) == 3
    assert fig.get_suptitle().startswith("gap: Leap")
    assert left.get_legend() is None and right.get_legend() is None  # no runs


def test_comparison_errors(gap: ReachResult, integrator: ReachResult, robust: ReachResult, tmp_path: Path) -> None:
    cases = [
        (dict(compare=integrator), r"cannot compare 'gap' with 'double-integrator': their state spaces differ \(x \[m\], xdot \[m/s\] against p \[m\], v \[m/s\]\)"),
        (dict(compare=compute_reach(parse_scenario(CUBE_YAML))), r"the funnel figure needs a planar state \(2 components\); scenario 'cube' has 3"),
        (dict(compare=robust, kind="both"), "a comparison draws the two funnels only; kind 'both' cannot be compared"),
        (dict(compare=robust, kind="sagittal"), "kind 'sagittal' cannot be compared"),
        (dict(compare=robust, kind="map"), "unknown figure kind 'map'"),
        (dict(compare=robust, max_k=0), "max_k must be an integer >= 1"),
        (dict(compare_runs=[GOOD_RUN]), "runs for a second panel need a result to compare with"),
    ]
    for options, pattern in cases:
        with pytest.raises(NavreachError, match=pattern):
            save_figure(gap, tmp_path / "f.png", **options)
    other = parse_run(simulate(_result("reversal", max_steps=6), (0.6, 0.2), "max-accel").to_json(), "reversal.json")
    with pytest.raises(NavreachError, match="reversal.json: not a run of scenario 'gap-robust'"):
        save_figure(gap, tmp_path / "f.png", compare=robust, compare_runs=[other])
    assert _files(tmp_path) == []


@pytest.mark.parametrize("suffix", [".pdf", ".svg"])
def test_comparison_vector_files_repeat(nominal: ReachResult, robust: ReachResult, noisy_runs: dict[str, Path], tmp_path: Path, suffix: str) -> None:
    first, second = tmp_path / f"a{suffix}", tmp_path / f"b{suffix}"
    for target in (first, second):
        save_figure(nominal, target, runs=[noisy_runs["nominal"]], compare=robust, compare_runs=[noisy_runs["robust"]])
    assert first.read_bytes() == second.read_bytes() and len(first.read_bytes()) > 10_000


# --------------------------------------------------------------------------------------
# The sagittal path (Equation 2)


def test_mass_center_path_follows_equation_2(gap: ReachResult, gap_runs: dict[str, Path]) -> None:
    model = gap.scenario.hopper
    run = read_run(gap_runs["navreach"])
    path = mass_center_path(model, run)
    y, y_td, uT = model.apex_height, model.touchdown_height, model.stance_time
    s = fall_time(model, y_td)
    # Every apex state is on the path, at the apex height.
    for x, _ in run.apex_states:
        assert np.min(np.hypot(path[:, 0] - x, path[:, 1] - y)) < 1e-9
    # Touchdown and lift-off at y_TD, x as Equation 2 splits it; stance dips below.
    at_td = np.flatnonzero(np.isclose(path[:, 1], y_td))
    for n, ((x, v), u) in enumerate(zip(run.apex_states[:-1], run.control_array[:, 0])):
        touchdown = x + v * s
        liftoff = touchdown + v * uT + u * uT**2 / 2
        assert np.min(np.abs(path[at_td, 0] - touchdown)) < 1e-9
        assert np.min(np.abs(path[at_td, 0] - liftoff)) < 1e-9
        assert np.isclose(liftoff + (v + u * uT) * s, run.apex_states[n + 1][0])
    assert np.isclose(path[:, 1].min(), y_td - STANCE_DIP * (y - y_td), atol=1e-3)
    assert path[:, 1].max() <= y + 1e-12
    # The leap ends beyond the gap, one leg length above the ground.
    assert path[-1, 0] > 1.3 and np.isclose(path[-1, 1], y_td)


def test_the_failing_leap_ends_in_the_gap(gap: ReachResult, gap_runs: dict[str, Path]) -> None:
    model = gap.scenario.hopper
    path = mass_center_path(model, read_run(gap_runs["max-accel"]))
    x, y = path[-1]
    assert 1.0 < x < 1.3 and y < 0  # below the rims: it falls in
    assert np.isclose(y, -0.6 + model.touchdown_height) or np.isclose(x, 1.3)


def test_without_terrain_the_last_arc_ends_at_touchdown_height(tmp_path: Path) -> None:
    text = (SCENARIOS / "gap.yaml").read_text(encoding="utf-8")
    lines = [line for line in text.splitlines() if not line.startswith("terrain:")]
    scenario = parse_scenario("\n".join(lines) + "\n").with_max_steps(5)
    assert scenario.hopper.terrain is None
    result = compute_reach(scenario)
    run = parse_run(simulate(result, GAP_START, "max-accel").to_json())
    path = mass_center_path(scenario.hopper, run)
    assert np.isclose(path[-1, 1], scenario.hopper.touchdown_height)
    ax = plot_sagittal(result, [run]).axes[0]
    assert ax.get_xlabel() == "x [m]"


def test_sagittal_figure_draws_terrain_segments_and_runs(gap: ReachResult, gap_runs: dict[str, Path]) -> None:
    ax = plot_sagittal(gap, list(gap_runs.values())).axes[0]
    terrain = np.column_stack(ax.lines[0].get_data())
    assert np.allclose(terrain, gap.scenario.hopper.terrain)
    assert to_rgba(ax.lines[0].get_color()) == to_rgba("black")
    segment = np.column_stack(ax.lines[1].get_data())
    assert np.allclose(segment, [[1.0, 0.32], [1.3, 0.32]]) and to_rgba(ax.lines[1].get_color()) == to_rgba(OBSTACLE_COLOR)
    colors = {to_rgba(line.get_color()) for line in ax.lines[2:] if len(line.get_xdata()) > 50}
    assert len(colors) == 2  # one colour per policy
    assert ax.get_aspect() == 1.0


# --------------------------------------------------------------------------------------
# Animations of runs


@pytest.fixture(scope="module")
def gap_gif(gap: ReachResult, gap_runs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, AnimationInfo]:
    """The gap's navreach run (5 strides), animated at the default resolution."""
    folder = tmp_path_factory.mktemp("animation")
    target = folder / "gap-navreach.gif"
    info = save_animation(gap, target, [read_run(gap_runs["navreach"])])
    assert _files(folder) == [target.name]  # no temporary file left behind
    return target, info


def _documented_frames(model: Any, strides: int) -> int:
    """The module docstring's count: FRAMES_PER_STRIDE per stride, the last fall in steps
    of at most a stride's step (it lands one leg above flat ground: a fall of s), and the
    frame at 0."""
    s = fall_time(model, model.touchdown_height)
    step = (2 * s + model.stance_time) / FRAMES_PER_STRIDE
    return FRAMES_PER_STRIDE * strides + int(np.ceil(s / step)) + 1


def test_an_animation_has_the_documented_frames(gap: ReachResult, gap_runs: dict[str, Path], gap_gif: tuple[Path, AnimationInfo]) -> None:
    from PIL import Image

    from navreach.plotting.animate import ANIMATION_DPI, ANIMATION_SIZE, FRAMES_PER_SECOND

    target, info = gap_gif
    run = read_run(gap_runs["navreach"])
    count = _documented_frames(gap.scenario.hopper, run.strides)
    assert (run.strides, count) == (5, 66)
    assert info.frames == count and info.seconds == pytest.approx((count + HOLD_FRAMES) / FRAMES_PER_SECOND)
    with Image.open(target) as gif:
        assert gif.format == "GIF" and gif.n_frames == count  # the held frames are merged into the last
        assert gif.size == (round(ANIMATION_SIZE[0] * ANIMATION_DPI), round(ANIMATION_SIZE[1] * ANIMATION_DPI)) == (780, 336)
        durations, frames = [], []
        for i in range(gif.n_frames):
            gif.seek(i)
            durations.append(gif.info["duration"])
            frames.append(np.asarray(gif.convert("RGB")).astype(int))
    frame_ms = 1000 // FRAMES_PER_SECOND
    assert durations == [frame_ms] * (count - 1) + [frame_ms * (HOLD_FRAMES + 1)]
    # Frames differ where things move, and only there: the sets and axes stay put.
    first, middle, last = frames[0], frames[count // 2], frames[-1]
    changed = np.abs(first - middle).max(axis=2) > 0
    assert 0.001 < changed.mean() < 0.1
    assert np.abs(middle - last).max() > 0


def test_frame_times_follow_the_strides(gap: ReachResult, gap_runs: dict[str, Path]) -> None:
    model = gap.scenario.hopper
    runs = [read_run(gap_runs["navreach"]), read_run(gap_runs["max-accel"])]  # 5 and 4 strides
    times = frame_times(model, runs)
    stride = stride_time(model)
    assert stride == pytest.approx(2 * fall_time(model, model.touchdown_height) + model.stance_time)
    step = stride / FRAMES_PER_STRIDE
    assert times[0] == 0.0 and np.all(np.diff(times) > 0) and np.all(np.diff(times) <= step * (1 + 1e-12))
    assert np.allclose(times[: 5 * FRAMES_PER_STRIDE + 1], np.arange(5 * FRAMES_PER_STRIDE + 1) * step)
    ends = [timed_mass_center_path(model, run)[0][-1] for run in runs]
    assert times[-1] == pytest.approx(max(ends))  # until the last one has landed
    assert len(frame_times(model, runs[:1])) == _documented_frames(model, 5)


def test_the_timed_path_reaches_apex_n_at_n_strides(gap: ReachResult, gap_runs: dict[str, Path]) -> None:
    model = gap.scenario.hopper
    run = read_run(gap_runs["navreach"])
    t, path = timed_mass_center_path(model, run)
    assert np.array_equal(path, mass_center_path(model, run)) and len(t) == len(path)
    assert np.all(np.diff(t) >= 0)
    for n, (x, _) in enumerate(run.apex_states):
        at = np.flatnonzero(np.isclose(t, n * stride_time(model)))
        assert len(at) and np.allclose(path[at[0]], [x, model.apex_height])


def test_animation_errors(gap: ReachResult, integrator: ReachResult, gap_runs: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.animation

    run = read_run(gap_runs["navreach"])
    cases = [
        (gap, "a.gif", [], "an animation needs at least one run to move"),
        (integrator, "a.gif", [run], "the sagittal figure needs a hopper scenario"),
        (gap, "a.png", [run], "a.png: cannot write: suffix '.png'; an animation file ends in .gif, .mp4"),
        (gap, "a.gif/a.gif", [run], "is a file, not a folder"),
    ]
    long = parse_run({**run.to_json(), "apex_states": [run.start] * (MAX_ANIMATED_STRIDES + 2), "controls": [0.0] * (MAX_ANIMATED_STRIDES + 1),
                      "stages": [0] * (MAX_ANIMATED_STRIDES + 2), "regions": None, "outcome": "max-strides", "strides": MAX_ANIMATED_STRIDES + 1}, "long.json")
    cases.append((gap, "a.gif", [long], f"cannot animate a run of {MAX_ANIMATED_STRIDES + 1} strides (navreach); an animation shows at most {MAX_ANIMATED_STRIDES}"))
    for result, name, runs, fragment in cases:
        blocker = _write(tmp_path / name.split("/")[0], "a file") if "/" in name else None
        with pytest.raises(NavreachError) as info:
            save_animation(result, tmp_path / name, runs)
        assert fragment in str(info.value) and "\n" not in str(info.value), str(info.value)
        if blocker is not None:
            blocker.unlink()
    monkeypatch.setattr(matplotlib.animation.writers, "is_available", lambda name: False)
    with pytest.raises(NavreachError, match="a.mp4: cannot write an MP4: it needs ffmpeg, which is not installed; a .gif works without it"):
        save_animation(gap, tmp_path / "a.mp4", [run])
    assert _files(tmp_path) == []


# --------------------------------------------------------------------------------------
# Run files (read and checked by navreach.runs, tests/test_runs.py)


def _write(path: Path, data: Any) -> Path:
    path.write_text(data if isinstance(data, str) else json.dumps(data), encoding="utf-8")
    return path


GOOD_RUN = {"policy": "navreach", "start": [0.0, 0.5], "apex_states": [[0.0, 0.5], [0.5, 0.5]], "controls": [0.0], "outcome": "max-strides", "strides": 1}


def test_run_files_are_read_by_navreach_runs_and_the_names_stay_here() -> None:
    import navreach.runs

    assert RunFile is Run
    assert (read_run, parse_run) == (navreach.runs.read_run, navreach.runs.parse_run)
    from navreach.plotting import check_run

    assert check_run is navreach.runs.check_run


def test_a_run_of_the_gap_is_drawn_on_the_gap_only(gap: ReachResult, gap_runs: dict[str, Path], robust: ReachResult, tmp_path: Path) -> None:
    """By its scenario's SHA-256: the sets of gap-robust's nominal twin are the gap's."""
    draw_figure(gap, "funnel", [gap_runs["navreach"]])
    with pytest.raises(NavreachError, match=f"{gap_runs['navreach']}: not a run of scenario 'gap-robust': it records scenario 'gap', SHA-256"):
        draw_figure(robust, "funnel", [gap_runs["navreach"]])
    assert _files(tmp_path) == []


# --------------------------------------------------------------------------------------
# Errors of save_figure: one line, nothing written


@pytest.mark.parametrize(
    "name, kind, fragment",
    [
        ("f.png", "map", "unknown figure kind 'map'; expected one of: funnel, sagittal, both"),
        ("f.jpg", "both", "suffix '.jpg'; a figure file ends in .png, .pdf, .svg"),
        ("f", "both", "no suffix"),
        ("f.png/f.png", "both", "is a file, not a folder"),
    ],
)
def test_save_figure_errors(gap: ReachResult, tmp_path: Path, name: str, kind: str, fragment: str) -> None:
    blocker = [_write(tmp_path / name.split("/")[0], "a file")] if "/" in name else []
    with pytest.raises(NavreachError) as info:
        save_figure(gap, tmp_path / name, kind)
    assert fragment in str(info.value) and "\n" not in str(info.value)
    assert _files(tmp_path) == [p.name for p in blocker]


def test_missing_folders_are_made(gap: ReachResult, tmp_path: Path) -> None:
    target = save_figure(gap, tmp_path / "missing" / "deeper" / "f.png", "funnel")
    assert target.read_bytes().startswith(b"\x89PNG")


def test_a_failed_figure_leaves_an_existing_file_alone(gap: ReachResult, tmp_path: Path) -> None:
    target = _write(tmp_path / "f.png", "old")
    bad = parse_run({**GOOD_RUN, "outcome": "goal"}, "x.json")
    with pytest.raises(NavreachError):
        save_figure(gap, target, "both", [bad])
    assert target.read_text() == "old" and _files(tmp_path) == ["f.png"]


def test_kinds_need_the_right_scenario(integrator: ReachResult, tmp_path: Path) -> None:
    with pytest.raises(NavreachError, match="the sagittal figure needs a hopper scenario; 'double-integrator' is an affine scenario"):
        save_figure(integrator, tmp_path / "f.png", "sagittal")
    with pytest.raises(NavreachError, match="sagittal figure needs a hopper"):
        save_figure(integrator, tmp_path / "f.png", "both")
    cube = compute_reach(parse_scenario(CUBE_YAML))
    with pytest.raises(NavreachError, match=r"the funnel figure needs a planar state \(2 components\); scenario 'cube' has 3"):
        save_figure(cube, tmp_path / "f.png", "funnel")
    with pytest.raises(NavreachError, match="max_k must be an integer >= 1"):
        save_figure(integrator, tmp_path / "f.png", "funnel", max_k=0)
    assert _files(tmp_path) == []
    save_figure(integrator, tmp_path / "f.png")  # the default kind of an affine result: the funnel
    assert _files(tmp_path) == ["f.png"]


def test_the_plotting_modules_import_each_other_without_a_cycle() -> None:
    """Every import between the modules of navreach.plotting, nested ones included."""
    folder = Path(__file__).resolve().parent.parent / "src" / "navreach" / "plotting"
    names = {p.stem for p in folder.glob("*.py")} - {"__init__"}
    edges: dict[str, set[str]] = {}
    for name in names:
        tree = ast.parse((folder / f"{name}.py").read_text(encoding="utf-8"))
        edges[name] = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module in names}
    assert edges["funnel"] and edges["sagittal"]  # the walk finds them

    def reaches(start: str, goal: str, seen: set[str]) -> bool:
        return any(n == goal or (n not in seen and reaches(n, goal, seen | {n})) for n in edges[start])

    assert [name for name in sorted(names) if reaches(name, name, set())] == []


def test_matplotlib_is_imported_lazily() -> None:
    code = "import sys, navreach, navreach.cli; assert 'matplotlib' not in sys.modules, 'imported'"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    subprocess.run([sys.executable, "-c", code], check=True, env=env)


# --------------------------------------------------------------------------------------
# navreach plot


def _invoke(*args: Any) -> Result:
    return runner.invoke(app, [str(a) for a in args])


def _assert_one_line_error(result: Result, *fragments: str) -> None:
    assert result.exit_code == 1, (result.stdout, result.stderr, result.exception)
    assert isinstance(result.exception, SystemExit)
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("navreach: error: "), result.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


def test_cli_plot_writes_the_figure(gap_file: Path, gap_runs: dict[str, Path], tmp_path: Path) -> None:
    target = tmp_path / "gap.svg"
    result = _invoke("plot", gap_file, "-o", target, "--kind", "funnel", "--run", gap_runs["navreach"], "--run", gap_runs["max-accel"], "--max-k", "4", "--no-labels")
    assert result.exit_code == 0, (result.stdout, result.stderr)
    assert result.stdout.strip() == f"gap: {gap_file} -> {target}"
    text = target.read_text(encoding="utf-8")
    assert "<svg" in text and len(text) > 10_000


def test_cli_plot_default_output_is_the_stem_here(gap_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = _invoke("plot", gap_file, "--outlines", "--dpi", "40")
    assert result.exit_code == 0, (result.stdout, result.stderr)
    assert _png_size((tmp_path / "gap.png").read_bytes()) == (560, 224)


def test_cli_plot_errors(gap_file: Path, gap_runs: dict[str, Path], tmp_path: Path) -> None:
    fake = _write(tmp_path / "fake.h5", "not a result")
    _assert_one_line_error(_invoke("plot", fake, "-o", tmp_path / "a.png"), f"{fake}: not an HDF5 file")
    # A figure kind is one of the CLI's choices: anything else is a usage error (exit 2).
    assert_usage_error(_invoke("plot", gap_file, "-o", tmp_path / "a.png", "--kind", "map"), "--kind", "'map' is not one of")
    other = tmp_path / "other.json"
    write_run(simulate(_result("reversal", max_steps=6), (0.6, 0.2), "max-accel"), other)
    _assert_one_line_error(_invoke("plot", gap_file, "-o", tmp_path / "a.png", "--run", other), f"{other}: not a run of scenario 'gap'")
    _assert_one_line_error(_invoke("plot", gap_file, "-o", tmp_path / "a.png", "--run", fake), f"{fake}: not a navreach run file")
    _assert_one_line_error(_invoke("plot", gap_file, "-o", fake / "a.png"), f"{fake} is a file, not a folder")
    _assert_one_line_error(_invoke("plot", gap_file, "-o", tmp_path / "a.gif"), "suffix '.gif'")
    assert _files(tmp_path) == ["fake.h5", "other.json"]


def test_cli_plot_compare(robust_files: dict[str, Path], noisy_runs: dict[str, Path], tmp_path: Path) -> None:
    target = tmp_path / "compare.png"
    result = _invoke(
        "plot", robust_files["nominal"], "--compare", robust_files["robust"], "-o", target, "--dpi", "50",
        "--run", noisy_runs["nominal"], "--compare-run", noisy_runs["robust"],
    )
    assert result.exit_code == 0, (result.stdout, result.stderr)
    assert result.stdout.strip() == f"gap-robust: {robust_files['nominal']} and {robust_files['robust']} -> {target}"
    assert _png_size(target.read_bytes()) == (650, 330)  # 13 x 6.6 inches at 50 dpi
    assert _files(tmp_path) == ["compare.png"]


def test_cli_plot_compare_default_output(robust_files: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = _invoke("plot", robust_files["nominal"], "--compare", robust_files["robust"], "--kind", "funnel", "--dpi", "20")
    assert result.exit_code == 0, (result.stdout, result.stderr)
    assert _files(tmp_path) == ["gap-robust-nominal-vs-gap-robust.png"]


def test_cli_plot_compare_errors(robust_files: dict[str, Path], gap_file: Path, noisy_runs: dict[str, Path], tmp_path: Path) -> None:
    nominal, robust = robust_files["nominal"], robust_files["robust"]
    target = tmp_path / "a.png"
    assert_usage_error(_invoke("plot", nominal, "-o", target, "--compare-run", noisy_runs["robust"]), "--compare-run", "needs --compare OTHER.h5")
    for kind in ("both", "sagittal"):
        assert_usage_error(_invoke("plot", nominal, "-o", target, "--compare", robust, "--kind", kind), "--kind", f"--compare draws the two funnels only, not '{kind}'")
    integrator = tmp_path / "integrator.h5"
    write_result(_result("double_integrator", max_steps=2), integrator)
    _assert_one_line_error(_invoke("plot", nominal, "-o", target, "--compare", integrator), "cannot compare 'gap-robust' with 'double-integrator': their state spaces differ")
    _assert_one_line_error(_invoke("plot", nominal, "-o", target, "--compare", tmp_path / "none.h5"), f"{tmp_path / 'none.h5'}: no such file")
    other = tmp_path / "other.json"
    write_run(simulate(_result("reversal", max_steps=6), (0.6, 0.2), "max-accel"), other)
    _assert_one_line_error(_invoke("plot", nominal, "-o", target, "--compare", robust, "--compare-run", other), f"{other}: not a run of scenario 'gap-robust'")
    assert_usage_error(_invoke("plot", gap_file, "-o", target, "--compare", robust, "--kind", "map"), "--kind", "'map' is not one of")
    assert _files(tmp_path) == ["integrator.h5", "other.json"]


@pytest.mark.slow
def test_cli_plot_animate(gap_file: Path, gap_runs: dict[str, Path], tmp_path: Path) -> None:
    from PIL import Image

    target = tmp_path / "run.gif"
    result = _invoke("plot", gap_file, "--run", gap_runs["navreach"], "--animate", target, "--dpi", "40")
    assert result.exit_code == 0, (result.stdout, result.stderr)
    assert result.stdout.strip() == f"gap: {gap_file} -> {target} (66 frames, 4.3 s)"
    with Image.open(target) as gif:
        assert gif.n_frames == 66 and gif.size == (520, 224)  # 13 x 5.6 inches at 40 dpi
    assert _files(tmp_path) == ["run.gif"]  # without -o, no figure
    # With -o, the figure too.
    figure = tmp_path / "gap.png"
    result = _invoke("plot", gap_file, "--run", gap_runs["navreach"], "--animate", target, "--dpi", "20", "-o", figure, "--kind", "funnel")
    assert result.exit_code == 0, (result.stdout, result.stderr)
    assert result.stdout.splitlines() == [f"gap: {gap_file} -> {figure}", f"gap: {gap_file} -> {target} (66 frames, 4.3 s)"]
    assert _png_size(figure.read_bytes()) == (140, 120) and _files(tmp_path) == ["gap.png", "run.gif"]


def test_cli_plot_animate_errors(gap_file: Path, gap_runs: dict[str, Path], robust_files: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.animation

    run = gap_runs["navreach"]
    assert_usage_error(_invoke("plot", gap_file, "--animate", tmp_path / "a.gif"), "--animate", "needs --run RUN.json")
    assert_usage_error(_invoke("plot", gap_file, "--run", run, "--animate", tmp_path / "a.gif", "--compare", robust_files["robust"]), "--compare", "an animation shows one result")
    assert_usage_error(_invoke("plot", gap_file, "--run", run, "--animate", tmp_path / "a.gif", "--kind", "funnel"), "--kind", "--animate without -o writes no figure")
    _assert_one_line_error(_invoke("plot", gap_file, "--run", run, "--animate", tmp_path / "a.webm"), "suffix '.webm'; an animation file ends in .gif, .mp4")
    _assert_one_line_error(_invoke("plot", gap_file, "--run", run, "--animate", run), "refusing to write over an input")
    _assert_one_line_error(_invoke("plot", gap_file, "--run", run, "--animate", tmp_path / "a.gif", "--dpi", "1000"), "between 10 and 600 dpi")
    monkeypatch.setattr(matplotlib.animation.writers, "is_available", lambda name: False)
    _assert_one_line_error(_invoke("plot", gap_file, "--run", run, "--animate", tmp_path / "a.mp4"), "an MP4: it needs ffmpeg, which is not installed; a .gif works without it")
    assert _files(tmp_path) == []


# --------------------------------------------------------------------------------------
# Obstacle courses: a funnel panel per stage and the whole course in the sagittal plane


@pytest.fixture(scope="module")
def course() -> Any:
    from conftest import cached_bundled

    return cached_bundled("course-gap-hurdle", "float")


@pytest.fixture(scope="module")
def robust_course(course: Any) -> Any:
    """The bundled course with W = +-1 cm, +-1 cm/s (as gap-robust), to K = 12."""
    from conftest import cached_course

    text = (SCENARIOS / "course-gap-hurdle.yaml").read_text(encoding="utf-8") + "disturbance: {x: [-0.01, 0.01], xdot: [-0.01, 0.01]}\n"
    return cached_course(text, "float", 12)


def _course_run(course: Any, start: tuple[float, float]) -> Run:
    """A run through the course made from its sets alone: at each apex state the first u
    of a grid over U whose next state lies in the stage's target (Theorem 1's relation)."""
    A, B, c = (m.astype(float) for m in (course.problem.system.A, course.problem.system.B, course.problem.system.c))
    grid = np.linspace(-0.5, 0.5, 201)
    q, s = np.asarray(start, dtype=float), 0
    records = []
    for index in range(40):
        stage = course.stages[s]
        k = min(j for j, R in enumerate(stage.R) if R.contains_points(q[None, :])[0])
        leap = bool(stage.leap.contains_points(q[None, :])[0])
        if k == 0:
            records.append(Stride(index, tuple(q), "goal", 0, stage=s))
            break
        Y = (A @ q + c)[None, :] + grid[:, None] * B[:, 0][None, :]
        u = float(grid[np.flatnonzero(course.target(s, k, leap).contains_points(Y))[len(grid) // 400]])
        records.append(Stride(index, tuple(q), "reachable", k, u, stage=s))
        q, s = A @ q + B[:, 0] * u + c, s + 1 if leap and s + 1 < len(course.stages) else s
    sc = course.scenario
    return Run("navreach", tuple(start), tuple(records), "goal", sc.name, sc.sha256)


def test_course_figure_has_a_funnel_per_stage_on_one_scale(course: Any) -> None:
    from navreach.geometry import Union, subtract
    from navreach.plotting.colors import DEADLOCK_COLOR

    fig = draw_figure(course, "funnel", label_bands=False)
    panels = [ax for ax in fig.axes if ax.get_title().startswith("stage ")]
    assert len(panels) == len(course.stages) == 2
    assert len({(ax.get_xlim(), ax.get_ylim()) for ax in panels}) == 1  # shared axes
    image = _render(panels[0])
    count = max(max(k for k, P in enumerate(stage.P) if not P.is_empty()) for stage in course.stages)
    colors = band_colors(count)
    for ax, stage in zip(panels, course.stages):
        arith = stage.leap.arith
        for union, color in ((stage.leap, GOAL_COLOR), (stage.avoid, OBSTACLE_COLOR)):
            clear = Union(subtract(list(union.pieces), list(stage.deadlock.pieces)), arith, 2)
            assert _same_color(_pixel(ax, image, _deep_point(ax, clear)), color)
        # Each band in the one colour of its k, the same in every panel.
        for k in (1, 3):
            band = Union(subtract(list(stage.P[k].pieces), list(stage.leap.pieces) + list(stage.deadlock.pieces)), arith, 2)
            if band.is_empty() or max(float(p.chebyshev()[0]) for p in band.pieces) * _pixels_per_unit(ax) <= 4:
                continue
            assert _same_color(_pixel(ax, image, _deep_point(ax, band)), colors[k - 1]), (stage.index, k)
    # The deadlock set of stage 0 is hatched: some pixels around a deep point are the
    # hatch colour, the others the lost white (or the leap set's green) beneath.
    first = course.stages[0]
    q = _deep_point(panels[0], first.deadlock)
    x, y = panels[0].transData.transform(q)
    row, col = int(round(image.shape[0] - y)), int(round(x))
    window = image[row - 4:row + 5, col - 4:col + 5].reshape(-1, 4)
    hatch = [_same_color(p, DEADLOCK_COLOR) for p in window]
    assert 0 < sum(hatch) < len(window)
    assert all(h or _same_color(p, LOST_COLOR) or _same_color(p, GOAL_COLOR) or p[:3].mean() < 0.9 for p, h in zip(window, hatch))
    # The lost states that are no deadlock carry no hatching.
    lost = Union(subtract([course.problem.domain], [p for s in (first.won, first.avoid, first.leap, first.deadlock) for p in s.pieces]), arith, 2)
    q = _deep_point(panels[0], lost)
    x, y = panels[0].transData.transform(q)
    row, col = int(round(image.shape[0] - y)), int(round(x))
    assert all(_same_color(p, LOST_COLOR) for p in image[row - 3:row + 4, col - 3:col + 4].reshape(-1, 4))


def test_course_runs_are_drawn_in_the_panel_of_their_stage(course: Any) -> None:
    run = _course_run(course, (-0.5, 0.3))
    assert len(run.records) == 8 and run.stages[0] == 0 and run.stages[-1] == 1  # 7 strides
    fig = draw_figure(course, "both", [run], label_bands=False)
    panels = [ax for ax in fig.axes if ax.get_title().startswith("stage ")]
    image = _render(panels[0])
    color = to_rgba(ax_color := "#0b2c7a")
    for i, (state, s) in enumerate(zip(run.apex_array, run.stages)):
        if i == 0:
            continue  # the start's star is drawn in the run's colour too, but larger
        assert _same_color(_pixel(panels[s], image, state), color), (i, s, ax_color)
        other = panels[1 - s]
        assert not _same_color(_pixel(other, image, state), color), (i, s)
    # The sagittal panel shows every obstacle's segments, named.
    sagittal = next(ax for ax in fig.axes if ax.get_title().startswith("sagittal"))
    for ob in course.scenario.course:
        for seg in ob.segments:
            middle = (np.asarray(seg.start) + np.asarray(seg.end)) / 2
            assert _same_color(_pixel(sagittal, image, middle), OBSTACLE_COLOR), ob.name
    assert {t.get_text() for t in sagittal.texts} >= {"gap", "hurdle"}
    # The sagittal figure alone, and the stages' outlines of R^(s)_k instead of the bands.
    alone = draw_figure(course, "sagittal", [run])
    assert [ax.get_title() for ax in alone.axes] == ["sagittal plane, mass-center paths"]
    outlined = draw_figure(course, "funnel", outlines=True, max_k=4)
    assert all(len(ax.collections) >= 4 for ax in outlined.axes if ax.get_title().startswith("stage "))


def test_a_course_run_file_without_stages_is_drawn_in_stage_0(course: Any, tmp_path: Path) -> None:
    staged = _course_run(course, (-0.5, 0.3))
    data = dataclasses.replace(staged, records=staged.records[:3], outcome="max-strides").to_json()
    del data["stages"]
    plain = parse_run(data)
    assert plain.stages == [0, 0, 0]
    fig = draw_figure(course, "funnel", [plain], label_bands=False)
    panels = [ax for ax in fig.axes if ax.get_title().startswith("stage ")]
    image = _render(panels[0])
    for state in plain.apex_array[1:]:
        assert _same_color(_pixel(panels[0], image, state), "#0b2c7a")
        assert not _same_color(_pixel(panels[1], image, state), "#0b2c7a")


def test_course_figure_errors(course: Any, gap: ReachResult, tmp_path: Path) -> None:
    run = _course_run(course, (-0.5, 0.3))
    beyond = tuple(dataclasses.replace(r, stage=2) if r is run.records[-1] else r for r in run.records)
    cases = [
        (dataclasses.replace(run, scenario_sha256=None), "a run of a course records its scenario's SHA-256"),
        (dataclasses.replace(run, records=beyond), "it reaches stage 2, this course has stages 0 to 1"),
    ]
    for bad, message in cases:
        with pytest.raises(NavreachError, match=message):
            save_figure(course, tmp_path / "c.png", runs=[bad])
    with pytest.raises(NavreachError, match="unknown figure kind"):
        save_figure(course, tmp_path / "c.png", kind="apex")
    with pytest.raises(NavreachError, match="max_k must be an integer >= 1"):
        save_figure(course, tmp_path / "c.png", max_k=0)
    for first, second in ((gap, course), (course, gap)):
        with pytest.raises(NavreachError, match="cannot compare the course 'course-gap-hurdle' with the one-obstacle scenario 'gap': a course is compared with a course"):
            save_figure(first, tmp_path / "c.png", compare=second)
    with pytest.raises(NavreachError, match="a course of 2 obstacles against one of 1"):
        save_figure(course, tmp_path / "c.png", compare=_one_obstacle_course())
    with pytest.raises(NavreachError, match="kind 'both' cannot be compared"):
        save_figure(course, tmp_path / "c.png", kind="both", compare=course)
    with pytest.raises(NavreachError, match="an animation needs at least one run to move"):
        save_animation(course, tmp_path / "c.gif", [])
    with pytest.raises(NavreachError, match="it reaches stage 2"):
        save_animation(course, tmp_path / "c.gif", [cases[1][0]])
    assert not list(tmp_path.iterdir())


def _one_obstacle_course() -> Any:
    from conftest import cached_course

    from texts import TINY_YAML, as_course

    return cached_course(as_course(TINY_YAML), "float")


def _short_course_run(course: Any) -> Run:
    """A run of 4 strides from deep inside P^(0)_4 (an animation draws 12 frames a stride)."""
    from navreach.geometry import Union, subtract

    stage = course.stages[0]
    band = Union(subtract(list(stage.P[4].pieces), list(stage.deadlock.pieces)), stage.leap.arith, 2)
    piece = max(band.pieces, key=lambda p: float(p.chebyshev()[0]))
    return _course_run(course, tuple(float(v) for v in piece.chebyshev()[1]))


def _stage_panels(fig: Any) -> list[Any]:
    return [ax for ax in fig.axes if "stage " in ax.get_title()]


def test_a_robust_course_is_drawn_with_its_robust_sets(robust_course: Any) -> None:
    """As the robust one-obstacle funnel: the bands P^(s)_k = C^(s)_k minus C^(s)_{k-1}, W's
    size in every stage's title and W to scale in a corner, the colour bar of robust steps."""
    from matplotlib.offsetbox import AnchoredOffsetbox

    from navreach.geometry import Union, subtract

    assert robust_course.robust
    fig = draw_figure(robust_course, "funnel", label_bands=False)
    panels = _stage_panels(fig)
    assert len(panels) == 2
    for ax in panels:
        assert "robust, against W: x" in ax.get_title()
        assert any(isinstance(a, AnchoredOffsetbox) for a in ax.artists)  # W, to scale
    assert any("robust steps, the course done within k strides whatever W" in ax.get_ylabel() for ax in fig.axes)
    image = _render(panels[0])
    stage = robust_course.stages[0]
    count = max(max(k for k, P in enumerate(st.P) if not P.is_empty()) for st in robust_course.stages)
    colors = band_colors(count)
    drawn = 0
    for k in range(1, count + 1):
        # The band of k is C_k minus C_{k-1}: a state of C_{k-1} is drawn in an earlier band.
        band = Union(subtract(list(stage.R[k].pieces), list(stage.R[k - 1].pieces) + list(stage.leap.pieces) + list(stage.deadlock.pieces)), stage.leap.arith, 2)
        if band.is_empty() or max(float(p.chebyshev()[0]) for p in band.pieces) * _pixels_per_unit(panels[0]) <= 4:
            continue
        assert _same_color(_pixel(panels[0], image, _deep_point(panels[0], band)), colors[k - 1]), k
        drawn += 1
    assert drawn >= 3


def test_two_courses_are_compared_stage_by_stage(course: Any, robust_course: Any) -> None:
    """A row of stage panels per course, on the same axes and colour scale of k; each
    row's runs in the panels of their stages."""
    from navreach.geometry import Union, subtract

    run = _course_run(course, (-0.5, 0.3))
    fig = draw_figure(course, "funnel", [run], compare=robust_course, label_bands=False)
    panels = _stage_panels(fig)
    assert [ax.get_title().split("\n")[0] for ax in panels] == [
        "nominal: stage 0: gap next (1 of 2)", "nominal: stage 1: hurdle next (2 of 2)",
        "robust: stage 0: gap next (1 of 2)", "robust: stage 1: hurdle next (2 of 2)",
    ]
    assert len({(ax.get_xlim(), ax.get_ylim()) for ax in panels}) == 1
    image = _render(panels[0])
    count = max(max(k for k, P in enumerate(st.P) if not P.is_empty()) for r in (course, robust_course) for st in r.stages)
    colors = band_colors(count)
    for row, result in ((panels[:2], course), (panels[2:], robust_course)):
        stage = result.stages[0]
        k = 3
        band = Union(subtract(list(stage.P[k].pieces), list(stage.leap.pieces) + list(stage.deadlock.pieces)), stage.leap.arith, 2)
        assert _same_color(_pixel(row[0], image, _deep_point(row[0], band)), colors[k - 1]), result.robust
    for i, (state, s) in enumerate(zip(run.apex_array, run.stages)):
        if i:
            assert _same_color(_pixel(panels[s], image, state), "#0b2c7a"), (i, s)
            assert not _same_color(_pixel(panels[2 + s], image, state), "#0b2c7a"), (i, s)


def _frame_writer() -> Any:
    """A movie writer (matplotlib's AbstractMovieWriter) that keeps each frame's pixels."""
    from matplotlib.animation import AbstractMovieWriter

    class Frames(AbstractMovieWriter):
        def __init__(self) -> None:
            super().__init__(fps=20)
            self.frames: list[np.ndarray] = []

        def setup(self, fig: Any, outfile: Any, dpi: Any = None) -> None:
            super().setup(fig, outfile, dpi)

        def grab_frame(self, **kwargs: Any) -> None:
            self.fig.canvas.draw()
            self.frames.append(np.asarray(self.fig.canvas.buffer_rgba()).astype(float) / 255.0)

        def finish(self) -> None:
            pass

    return Frames()


def test_a_course_run_is_animated_stage_panel_by_stage_panel(course: Any, tmp_path: Path) -> None:
    """Each apex state appears, when the run reaches it, in the panel of its stage: the
    run is seen leaping from the gap's panel into the hurdle's."""
    from navreach.plotting import draw_animation
    from navreach.plotting.animate import FRAMES_PER_STRIDE

    whole = _short_course_run(course)
    leap = whole.stages.index(1)  # the first apex state past the gap
    assert whole.strides == 4 and leap >= 1
    # From the apex state before the leap: at most two strides (12 frames each).
    run = _course_run(course, tuple(whole.apex_array[leap - 1]))
    leap = run.stages.index(1)
    assert leap == 1 and run.strides <= 2, run.stages
    anim = draw_animation(course, [run], label_bands=False, dpi=50)
    writer = _frame_writer()
    anim.save(tmp_path / "unused.gif", writer=writer, dpi=50)  # type: ignore[arg-type]
    assert not list(tmp_path.iterdir())
    fig = writer.fig
    panels = _stage_panels(fig)
    assert len(panels) == 2
    before, at = writer.frames[(leap - 1) * FRAMES_PER_STRIDE], writer.frames[leap * FRAMES_PER_STRIDE]
    color = "#0b2c7a"
    q = run.apex_array[leap]
    assert not _same_color(_pixel(panels[1], before, q), color)
    assert _same_color(_pixel(panels[1], at, q), color)
    assert _same_color(_pixel(panels[0], at, run.apex_array[leap - 1]), color)
    assert not _same_color(_pixel(panels[0], at, q), color)
    # The x-t panel shades the x range of both obstacles.
    clock = next(ax for ax in fig.axes if ax.get_title() == "mass-center x against time")
    assert "red bands: x of the encoded obstacles" in clock.get_xlabel()


def test_cli_plots_a_course(course: Any, tmp_path: Path) -> None:
    write_result(course, tmp_path / "course.h5")
    done = runner.invoke(app, ["plot", str(tmp_path / "course.h5"), "-o", str(tmp_path / "course.png")])
    assert done.exit_code == 0, done.output
    assert (tmp_path / "course.png").read_bytes().startswith(PNG_MAGIC)
    done = runner.invoke(app, ["plot", str(tmp_path / "course.h5"), "--compare", str(tmp_path / "course.h5"), "-o", str(tmp_path / "x.png")])
    assert done.exit_code == 0, done.output
    assert (tmp_path / "x.png").read_bytes().startswith(PNG_MAGIC)
    from conftest import cached_result

    from texts import TINY_YAML

    write_result(cached_result(TINY_YAML, "float"), tmp_path / "tiny.h5")
    done = runner.invoke(app, ["plot", str(tmp_path / "course.h5"), "--compare", str(tmp_path / "tiny.h5"), "-o", str(tmp_path / "y.png")])
    assert done.exit_code == 1 and "tiny.h5: cannot compare a one-obstacle result with the course in" in done.output
    assert not (tmp_path / "y.png").exists()
    run = _short_course_run(course)
    run = dataclasses.replace(run, records=run.records[:2], outcome="max-strides")  # one stride: 20 frames
    (tmp_path / "run.json").write_text(json.dumps(run.to_json()))
    done = runner.invoke(app, ["plot", str(tmp_path / "course.h5"), "--run", str(tmp_path / "run.json"), "--animate", str(tmp_path / "run.gif"), "--dpi", "20"])
    assert done.exit_code == 0, done.output
    assert (tmp_path / "run.gif").read_bytes().startswith(b"GIF8")
