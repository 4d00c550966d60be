"""Obstacles from terrain: profiles, the ground level, features and their segments."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from navreach.errors import TerrainError
from navreach.scenario import load_scenario
from navreach.terrain import (
    ScanRule,
    detect_features,
    profile_from_points,
    profile_from_polyline,
    raise_height,
    read_scan,
    stride_length,
)

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"

#: The paper's hopper (Section 5) and the stride at 1.5 m/s, the domain's fastest speed.
LEG, APEX = 0.32, 0.65
STRIDE = stride_length(0.65, 0.32, 0.2, 9.81, 1.5)


def _segments(scenario) -> list[list[tuple[tuple[float, float], tuple[float, float]]]]:
    return [[(s.start, s.end) for s in ob.segments] for ob in scenario.hopper.obstacles]


@pytest.mark.parametrize("name", ["gap", "ledge", "hurdle", "course-gap-hurdle"])
def test_bundled_terrains_give_back_their_hand_placed_segments_exactly(name: str) -> None:
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    hop = scenario.hopper
    detection = detect_features(profile_from_polyline(hop.terrain), hop.touchdown_height, hop.apex_height, STRIDE)
    assert [list(f.segments) for f in detection.features] == _segments(scenario)
    assert all(f.leapable for f in detection.features)


def test_feature_kinds_of_the_paper() -> None:
    kinds = []
    for name in ("gap", "ledge", "hurdle"):
        hop = load_scenario(SCENARIOS / f"{name}.yaml").hopper
        kinds += [f.kind for f in detect_features(profile_from_polyline(hop.terrain), LEG, APEX, STRIDE).features]
    assert kinds == ["gap", "gap+step-up", "hurdle"]


def test_a_step_with_no_width_is_a_vertical_segment_and_direction_orders_the_features() -> None:
    terrain = [[0, 0], [2, 0], [2, 0.15], [4, 0.15], [4.5, 0.15], [4.5, -0.5], [4.8, -0.5], [4.8, 0.15], [7, 0.15]]
    forwards = detect_features(profile_from_polyline(terrain), LEG, APEX, STRIDE)
    assert [(f.kind, f.segments) for f in forwards.features] == [
        ("step-up", (((2.0, 0.32), (2.0, 0.47)),)),
        ("gap", (((4.5, 0.47), (4.8, 0.47)),)),
    ]
    backwards = detect_features(profile_from_polyline(terrain), LEG, APEX, STRIDE, direction=-1)
    assert [f.kind for f in backwards.features] == ["gap", "step-down"]
    assert [f.segments for f in backwards.features] == [f.segments for f in reversed(forwards.features)]


def test_a_short_platform_is_part_of_a_hurdle_and_a_long_one_is_a_new_ground_level() -> None:
    short = [[0, 0], [2, 0], [2, 0.2], [2.5, 0.2], [2.5, 0], [4, 0]]
    (hurdle,) = detect_features(profile_from_polyline(short), LEG, APEX, STRIDE).features
    assert hurdle.kind == "hurdle" and hurdle.segments == (((2.0, 0.52), (2.5, 0.52)),)
    long = [[0, 0], [2, 0], [2, 0.2], [3.5, 0.2], [3.5, 0], [5, 0]]
    up, down = detect_features(profile_from_polyline(long), LEG, APEX, STRIDE).features
    assert (up.kind, down.kind) == ("step-up", "step-down")


def test_features_that_reach_the_apex_are_reported_not_dropped() -> None:
    terrain = [[0, 0], [2, 0], [2, 0.4], [2.1, 0.4], [2.1, 0], [3, 0], [3, -0.5], [3.2, -0.5], [3.2, 0], [5, 0]]
    hurdle, gap = detect_features(profile_from_polyline(terrain), LEG, APEX, STRIDE).features
    assert not hurdle.leapable and gap.leapable
    assert hurdle.top == 0.72
    line = hurdle.describe(APEX, LEG)
    assert "not leapable at apex height 0.65 m" in line and "reach y = 0.72 m" in line


def test_the_default_leg_length_is_the_touchdown_height_above_the_approach() -> None:
    gap = [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.5, 0.0]]
    at_zero = detect_features(profile_from_polyline(gap), None, APEX, STRIDE, touchdown_height=0.32)
    assert at_zero.leg_length == 0.32 and at_zero.approach_level == 0.0
    # The same terrain and robot with the frame's origin 0.3 m lower: every height + 0.3.
    raised = [[x, y + 0.3] for x, y in gap]
    up = detect_features(profile_from_polyline(raised), None, APEX + 0.3, STRIDE, touchdown_height=0.62)
    assert up.leg_length == 0.32
    assert up.features[0].segments == (((1.0, 0.62), (1.3, 0.62)),)
    backwards = detect_features(profile_from_polyline(raised), None, APEX + 0.3, STRIDE, direction=-1, touchdown_height=0.62)
    assert backwards.leg_length == 0.32
    with pytest.raises(TerrainError, match=r"the ground of the approach is at y = 0.3 m, not below the touchdown height 0.2 m"):
        detect_features(profile_from_polyline(raised), None, APEX, STRIDE, touchdown_height=0.2)


def test_raise_adds_the_numbers_as_written() -> None:
    assert raise_height(0.25, 0.32) == 0.57
    assert raise_height(0.15, 0.32) == 0.47
    assert raise_height(-0.1, 0.3) == 0.2


def test_a_profile_with_no_ground_level_is_an_error() -> None:
    bumpy = [[0.1 * i, 0.1 * (i % 2)] for i in range(40)]
    with pytest.raises(TerrainError, match=r"bumpy: no ground level: no flat run .* of at least 1.078 m, a stride"):
        detect_features(profile_from_polyline(bumpy, "bumpy"), LEG, APEX, STRIDE)


@pytest.mark.parametrize("leg", [0.0, -0.1, math.nan])
def test_a_leg_length_that_is_not_positive_is_an_error(leg: float) -> None:
    with pytest.raises(TerrainError, match="t.yaml: leg length must be positive"):
        detect_features(profile_from_polyline([[0, 0], [3, 0]], "t.yaml"), leg, APEX, STRIDE)


def test_polyline_errors_name_the_point() -> None:
    with pytest.raises(TerrainError, match="fewer than two points"):
        profile_from_polyline([[0, 0]])
    with pytest.raises(TerrainError, match="point 2: x = 0.5 is less than x = 1"):
        profile_from_polyline([[0, 0], [1, 0], [0.5, 0]])
    with pytest.raises(TerrainError, match="point 1: values must be finite"):
        profile_from_polyline([[0, 0], [1, math.inf]])


# --------------------------------------------------------------------------------------
# Scans
# --------------------------------------------------------------------------------------


def _write(tmp_path: Path, text: str, name: str = "scan.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_read_scan_takes_either_column_order_blank_lines_and_a_bom(tmp_path: Path) -> None:
    path = _write(tmp_path, "\ufeffy,x\n0.1,2\n\n  \n0.2,1\n")
    assert read_scan(path).tolist() == [[2.0, 0.1], [1.0, 0.2]]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("a,b\n1,2\n3,4\n", r"line 1: header must name the columns x,y \(in either order\); got a,b"),
        ("", "line 1: header must name the columns x,y .*got nothing"),
        ("x,y\n1,2\n", r"fewer than two points \(1\)"),
        ("x,y\n1,2\n3,nan\n", r"line 3: values must be finite"),
        ("x,y\n1,2\n3,inf\n", r"line 3: values must be finite"),
        ("x,y\n1,2\n\n3,abc\n", r"line 4: not a number: 3,abc"),
        ("x,y\n1,2\n3\n", r"line 3: expected 2 values \(x,y\), got 1"),
    ],
)
def test_bad_scans_are_one_line_errors_naming_the_file(tmp_path: Path, text: str, message: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(TerrainError, match=f"^{path}: {message}") as info:
        read_scan(path)
    assert "\n" not in str(info.value)


def test_read_scan_refuses_what_is_not_a_regular_file(tmp_path: Path) -> None:
    with pytest.raises(TerrainError, match="not a regular file"):
        read_scan(tmp_path)
    if hasattr(os, "mkfifo"):
        fifo = tmp_path / "scan.csv"
        os.mkfifo(fifo)  # no writer: opening it to read would block
        with pytest.raises(TerrainError, match="scan.csv: cannot read points file: not a regular file"):
            read_scan(fifo)
    with pytest.raises(TerrainError, match="cannot read points file"):
        read_scan(tmp_path / "missing.csv")


def test_bins_take_a_high_quantile_and_a_wide_dropout_is_a_gap() -> None:
    rng = np.random.default_rng(1)
    x = rng.uniform(0.0, 4.0, 4000)
    x = x[(x < 2.0) | (x > 2.3)]  # no returns over 0.3 m
    y = np.zeros_like(x)
    y[::50] = -0.4  # a few low outliers: returns from below the surface
    profile = profile_from_points(np.column_stack([x, y]), ScanRule())
    assert np.isfinite(profile.y).sum() > 0 and (profile.y[np.isfinite(profile.y)] == 0).all()
    (gap,) = detect_features(profile, LEG, APEX, STRIDE).features
    assert gap.kind == "gap" and gap.lowest == -math.inf
    ((a, ya), (b, yb)), = gap.segments
    assert (ya, yb) == (LEG, LEG)
    assert 1.98 <= a <= 2.0 and 2.3 <= b <= 2.32


def test_a_stray_point_far_away_is_refused_not_binned() -> None:
    with pytest.raises(TerrainError, match=r"scan.csv: the points span x from 0 to 1e\+09 m: more than 10,000,000 bins"):
        profile_from_points(np.array([[0.0, 0.0], [1.0, 0.0], [1e9, 0.0]]), ScanRule(), "scan.csv")


def test_a_short_dropout_is_interpolated_ground() -> None:
    x = np.concatenate([np.linspace(0, 2, 400), np.linspace(2.04, 4, 400)])
    profile = profile_from_points(np.column_stack([x, np.zeros_like(x)]), ScanRule(max_dropout=0.05))
    assert np.isfinite(profile.y).all()
    assert detect_features(profile, LEG, APEX, STRIDE).features == ()


# --------------------------------------------------------------------------------------
# Properties on random terrains
# --------------------------------------------------------------------------------------


@st.composite
def terrains(draw: st.DrawFn) -> tuple[list[list[float]], list[tuple[float, float]]]:
    """A random terrain of ground pieces and features between them, and the x-interval
    of each feature: a gap, a hurdle (each 5 to 50 cm below or above the ground on both
    sides) or a step with no width; the ground after a feature is at the level before, or at a new one at least a
    stride long."""
    level = 0.0
    x = 0.0
    pts = [[x, level]]
    x += draw(st.floats(STRIDE + 0.1, 3.0))
    intervals = []
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["gap", "hurdle", "step"]))
        width = draw(st.floats(0.05, 0.5))
        size = draw(st.floats(0.05, 0.5))
        change = draw(st.sampled_from([0.0, 0.0, 0.1, -0.1, 0.25, -0.25]))
        if kind == "step" and change == 0.0:
            change = 0.15
        pts.append([x, level])
        start = x
        if kind != "step":
            # At least 5 cm below or above the levels on both sides.
            other = min(level, level + change) - size if kind == "gap" else max(level, level + change) + size
            pts += [[x, other], [x + width, other]]
            x += width
        level += change
        pts.append([x, level])
        intervals.append((start, x))
        run = draw(st.floats(STRIDE + 0.1, 2.5)) if change else draw(st.floats(0.1, 2.0))
        x += run
    pts.append([x + STRIDE + 0.1, level])
    return pts, intervals


def _clearance(detection) -> float:
    """The least height of a segment above the profile, less the leg length, over the
    segments' spans (vertices and segment ends: both are piecewise linear)."""
    p = detection.profile
    worst = math.inf
    for f in detection.features:
        for (x1, y1), (x2, y2) in f.segments:
            inside = (p.x >= x1) & (p.x <= x2) & np.isfinite(p.y)
            if x2 == x1:
                seg = np.full(inside.sum(), max(y1, y2))
            else:
                seg = y1 + (p.x[inside] - x1) * (y2 - y1) / (x2 - x1)
            if inside.any():
                worst = min(worst, float((seg - p.y[inside] - detection.leg_length).min()))
    return worst


@given(terrains())
def test_segments_clear_the_profile_by_the_leg_length_and_no_feature_is_missed(drawn) -> None:
    pts, intervals = drawn
    detection = detect_features(profile_from_polyline(pts), LEG, 5.0, STRIDE)
    assert _clearance(detection) >= -1e-12
    assert len(detection.features) == len(intervals)
    for (a, b), f in zip(intervals, detection.features):
        assert f.x_range == (a, b)


def _sample(pts: list[list[float]], rng: np.random.Generator, noise: float) -> np.ndarray:
    """Points on the terrain's surface, 2000 per metre, at the highest point of any
    vertical step, with Gaussian noise of *noise* metres in height."""
    P = np.asarray(pts)
    # Whole bins of 2 cm only: a bin the scan covers in part holds a few noisy returns.
    end = math.floor(P[-1, 0] / 0.02) * 0.02
    x = np.sort(rng.uniform(P[0, 0], end, int(2000 * (end - P[0, 0]))))
    # The surface as a function of x: at a vertical step, take the upper end.
    y = np.interp(x, P[:, 0], P[:, 1])
    for (xa, ya), (xb, yb) in zip(P[:-1], P[1:]):
        if xa == xb:
            continue
        inside = (x > xa) & (x < xb)
        y[inside] = ya + (x[inside] - xa) * (yb - ya) / (xb - xa)
    return np.column_stack([x, y + rng.normal(0.0, noise, len(x))])


#: The stated bound: 5 mm of noise on the points moves every segment endpoint by less
#: than one bin width (2 cm) in x and less than the terrain threshold (2 cm) in y.
NOISE_BOUND = 0.02


@given(terrains(), st.integers(0, 2**32 - 1))
def test_five_millimetres_of_noise_move_the_segments_less_than_the_stated_bound(drawn, seed: int) -> None:
    pts, intervals = drawn
    rng = np.random.default_rng(seed)
    clean_points = _sample(pts, rng, 0.0)
    noisy_points = clean_points + np.column_stack([np.zeros(len(clean_points)), rng.normal(0.0, 0.005, len(clean_points))])
    clean = detect_features(profile_from_points(clean_points), LEG, 5.0, STRIDE)
    noisy = detect_features(profile_from_points(noisy_points), LEG, 5.0, STRIDE)
    assert _clearance(noisy) >= -1e-12
    assert len(clean.features) == len(noisy.features) == len(intervals)
    dx, dy = segment_change(clean, noisy)
    assert dx < NOISE_BOUND and dy < NOISE_BOUND

def _envelope(feature, x: np.ndarray) -> np.ndarray:
    """The height of a feature's segments over each x (the highest segment there), -inf
    where none spans it."""
    out = np.full(len(x), -np.inf)
    for (x1, y1), (x2, y2) in feature.segments:
        inside = (x >= x1) & (x <= x2)
        if x2 == x1:
            out[inside] = np.maximum(out[inside], max(y1, y2))
        else:
            out[inside] = np.maximum(out[inside], y1 + (x[inside] - x1) * (y2 - y1) / (x2 - x1))
    return out


def segment_change(clean, noisy) -> tuple[float, float]:
    """The largest shift of a segment end in x, and the largest change of the segments'
    height over the x both span, between two detections of the same features."""
    dx, dy = 0.0, 0.0
    for c, n in zip(clean.features, noisy.features):
        dx = max(dx, abs(c.x_range[0] - n.x_range[0]), abs(c.x_range[1] - n.x_range[1]))
        lo, hi = max(c.segments[0][0][0], n.segments[0][0][0]), min(c.segments[-1][1][0], n.segments[-1][1][0])
        x = np.linspace(lo, hi, 201)
        ec, en = _envelope(c, x), _envelope(n, x)
        both = np.isfinite(ec) & np.isfinite(en)
        if both.any():
            dy = max(dy, float(np.abs(ec[both] - en[both]).max()))
    return dx, dy
