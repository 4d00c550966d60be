"""navreach.plotting.sweep: heat maps and lines of a study's table, read back as pixels."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from matplotlib import colormaps
from matplotlib.colors import to_rgb
from matplotlib.image import imread

from navreach.errors import NavreachError
from navreach.plotting.sweep import EMPTY_COLOR, FEASIBLE_COLOR, REFUSED_COLOR, save_sweep_plot
from navreach.sweep import parse_study, row_columns
from navreach.sweep_table import write_table

from texts import SWEEP_BASE

X, Y = "task.obstacle[0][1][0]", "hopper.accel_limits[1]"
XS, YS = [1.1, 1.2, 1.3, 1.4, 1.5], [0.5, 1.0, 1.5, 2.0]


def _columns(two_axes: bool = True):
    axes = [{"key": X, "values": XS}] + ([{"key": Y, "values": YS}] if two_axes else [])
    return row_columns(parse_study(yaml.safe_dump({"base": SWEEP_BASE, "axes": axes, "start": [[-0.5, 0.0]]})), 4)


def _row(i: int, x: float, y: float | None, steps: int | None, status: str = "ok") -> dict:
    row = {"row": i, X: x, "status": status, "start0_region": ("reachable" if steps is not None else "lost") if status == "ok" else None, "start0_steps": steps}
    if y is not None:
        row[Y] = y
    return row


def _steps(x: float, y: float) -> int | None:
    """A made-up measure: wider gaps need more strides, and are out of reach for low y."""
    if x == 1.5:
        return None if y < 2.0 else 9
    if round(x - 1.0, 6) > y / 2 + 0.05:
        return None
    return int(round(3 + 10 * (x - 1.1)))


@pytest.fixture
def table(tmp_path: Path) -> Path:
    rows, i = [], 0
    for x in XS:
        for y in YS:
            status = "failed" if (x, y) == (1.1, 2.0) else "ok"
            rows.append(_row(i, x, y, _steps(x, y) if status == "ok" else None, status))
            i += 1
    path = tmp_path / "t.parquet"
    write_table(path, _columns(), rows)
    return path


def _pixel(image: np.ndarray, where: tuple[int, int]) -> np.ndarray:
    col, row = where
    return image[row, col, :3]


def _close(rgb: np.ndarray, color, tol: float = 0.03) -> bool:
    return bool(np.abs(rgb - np.array(to_rgb(color))).max() < tol)


def test_heat_map_cells_and_feasibility_contour(tmp_path: Path, table: Path) -> None:
    done = save_sweep_plot(table, tmp_path / "h.png", X, "start0_steps", Y, dpi=80)
    image = imread(done.path)
    assert done.cells == 20 and done.feasible == sum(1 for x in XS for y in YS if (x, y) != (1.1, 2.0) and _steps(x, y) is not None)
    lo = min(s for x in XS for y in YS if (s := _steps(x, y)) is not None and (x, y) != (1.1, 2.0))
    hi = max(s for x in XS for y in YS if (s := _steps(x, y)) is not None and (x, y) != (1.1, 2.0))
    viridis = colormaps["viridis"]
    assert _close(_pixel(image, done.pixels[(1.1, 2.0)]), REFUSED_COLOR)
    assert _close(_pixel(image, done.pixels[(1.4, 0.5)]), EMPTY_COLOR)  # lost: no steps
    assert _close(_pixel(image, done.pixels[(1.1, 0.5)]), viridis(0.0))  # the fewest strides
    assert _close(_pixel(image, done.pixels[(1.5, 2.0)]), viridis(1.0))  # the most
    assert (lo, hi) == (3, 9)
    # the contour runs between the feasible (1.3, 0.5) and the infeasible (1.4, 0.5)
    (c0, r0), (c1, _) = done.pixels[(1.3, 0.5)], done.pixels[(1.4, 0.5)]
    between = [_pixel(image, ((c0 * (10 - t) + c1 * t) // 10, r0)) for t in range(1, 10)]
    assert any(_close(p, FEASIBLE_COLOR) for p in between)
    # and not through the middle of the feasible block
    (c0, r0), (c1, _) = done.pixels[(1.1, 1.0)], done.pixels[(1.2, 1.0)]
    assert not any(_close(_pixel(image, ((c0 * (10 - t) + c1 * t) // 10, r0)), FEASIBLE_COLOR) for t in range(1, 10))


def test_line_plot_of_one_axis(tmp_path: Path) -> None:
    rows = [_row(i, x, None, _steps(x, 1.0)) for i, x in enumerate(XS)]
    write_table(tmp_path / "l.csv", _columns(two_axes=False), rows)
    done = save_sweep_plot(tmp_path / "l.csv", tmp_path / "l.png", X, "start0_steps", dpi=80)
    image = imread(done.path)
    assert done.cells == 5 and done.feasible == 4
    assert _close(_pixel(image, done.pixels[(1.1, None)]), "#1f77b4")
    assert _close(_pixel(image, done.pixels[(1.5, None)]), EMPTY_COLOR)  # drawn at 0, marked empty
    # the feasibility boundary between 1.4 (feasible) and 1.5 (not)
    (c0, _), (c1, _) = done.pixels[(1.4, None)], done.pixels[(1.5, None)]
    middle = (c0 + c1) // 2
    red = max(sum(_close(image[r, c, :3], FEASIBLE_COLOR, 0.1) for r in range(image.shape[0])) for c in range(middle - 2, middle + 3))
    assert red > 20


@pytest.mark.parametrize(
    "x, y, measure, words",
    [
        ("nope", Y, "start0_steps", "--x nope: not an axis"),
        (X, X, "start0_steps", "both"),
        (X, Y, "area_Q", "--measure area_Q: no such column"),
        (X, Y, "start0_region", "not a numeric measure"),
        (X, None, "start0_steps", "several rows have"),
    ],
)
def test_bad_choices_are_one_line(tmp_path: Path, table: Path, x, y, measure, words) -> None:
    with pytest.raises(NavreachError, match=words.replace("[", r"\[")) as caught:
        save_sweep_plot(table, tmp_path / "h.png", x, measure, y)
    assert "\n" not in str(caught.value) and not (tmp_path / "h.png").exists()


def test_cli_plot_sweep(tmp_path: Path, table: Path) -> None:
    from typer.testing import CliRunner

    from navreach.cli import app

    runner = CliRunner()
    done = runner.invoke(app, ["plot-sweep", str(table), "--x", X, "--y", Y, "--measure", "start0_steps", "-o", str(tmp_path / "c.png")])
    assert done.exit_code == 0, done.output
    feasible = sum(1 for x in XS for y in YS if (x, y) != (1.1, 2.0) and _steps(x, y) is not None)
    assert f"(20 scenarios, {feasible} feasible)" in done.output and (tmp_path / "c.png").stat().st_size > 1000
    bad = runner.invoke(app, ["plot-sweep", str(table), "--x", X, "--measure", "start0_steps", "-o", str(tmp_path / "c.txt")])
    assert bad.exit_code == 1 and "a figure file ends in" in bad.stderr
