"""Obstacles from terrain: a height profile or a scan, its features, and their segments.

Section 5 of Duperret & Koditschek places every obstacle segment by hand, "to span the
horizontal width of the physical obstacle and to vertically extend beyond the physical
obstacle by the length of the hopper's leg", and leaves the automation from sensor data to
future work.  This module does that step by one documented rule, in numpy throughout (no
Python loop over points; the loops that remain run over ground runs and features).

Heights
    ``y`` is measured in the one height frame of a hopper scenario (navreach.frame): the
    frame of the touchdown height ``y_TD`` and of the apex height.  Its origin is free; the
    bundled scenarios put the ground the hopper runs on at ``y = 0``.  A scan must be given
    in that frame (its ``y`` is the height of the surface, not a range).

The height profile
    A polyline ``[[x, y], ...]`` with ``x`` non-decreasing (a vertical step repeats an
    ``x``), or one made from measured surface points (`profile_from_points`): the points
    are binned in ``x`` into bins of width `ScanRule.bin_width` (edges at multiples of it);
    a bin's height is the value at rank ``floor(q (n - 1))`` of its ``n`` heights in
    ascending order, ``q`` = `ScanRule.quantile` (a high quantile: a few low outliers, such
    as returns from below the surface, do not lower it and open a fake gap; one high
    outlier among two or more returns does not raise it).  A bin with fewer than
    `ScanRule.min_returns` returns counts as empty, and the profile runs from the first bin
    that is not to the last.  A run of empty bins wider than `ScanRule.max_dropout` is a
    gap: no footing there, height ``-inf`` (the conservative reading for a hopper: where
    nothing was seen it cannot land); a narrower run takes the heights linearly
    interpolated between its neighbours' bin centres (to the nanometre).  The profile is
    the step function of the bins, as a polyline: each bin is a flat piece over its width.

The running ground level
    A *flat window* is a run of consecutive profile vertices spanning at least the ground
    run ``L`` in ``x`` (a stride: `stride_length`, by default at the fastest apex speed of
    the domain) whose heights lie within the threshold ``t`` of each other, with no gap in
    it.  A vertex in some flat window is *ground*; a maximal run of ground vertices with no
    jump of more than ``t`` between neighbours is a *ground run*, and its *levels* are the
    medians of its heights over its first and over its last ``L``.  The running ground
    level is the level the hopper runs on, behind it in the crossing direction: a vertex is
    *on the ground level* if it is ground, or within ``t`` of the last level of the ground
    run crossed before it, or within ``t`` of the first level of the ground run after it
    with every vertex in between within ``t`` of that level too (the ground leading into a
    new level).  So a stretch of ground between two obstacles is ground however short, as
    long as it is at the level the hopper came from, and a new level (a ledge) is ground
    once it is at least a stride long.  A profile without a ground run has no ground
    level, and is an error.

Features
    Every maximal run of vertices off the ground level is one feature, together with the
    two vertices on the ground level that bound it (its *rims*); so is a jump of more than
    ``t`` between two neighbouring vertices on the ground level at different levels (a
    step with no width).  Features that share a rim are one feature.  A feature is a
    ``gap`` (some of it more than ``t`` below both rims, or no returns), a ``hurdle`` (more
    than ``t`` above both rims), a ``step-up`` or ``step-down`` (rims more than ``t``
    apart, in the crossing direction), or a mix (``gap+step-up`` is the paper's ledge).

Segments
    The paper's rule made exact: the edges of the upper convex hull of the feature's
    profile from rim to rim (as a function of ``x``: at a vertical step, the upper end), each raised
    by the leg length (given, or the touchdown height above the ground of the approach:
    ``y_TD`` less the first level of the first ground run crossed, so ``y_TD`` itself where
    that ground is at ``y = 0``).  A gap gives the chord between its rims, a hurdle its
    top, a gap before a ledge the sloped chord from the near rim to the ledge's edge.  A
    step with no width gives the vertical segment over it.  The raise adds the decimal
    numbers as written (``0.25 + 0.32`` is ``0.57``, not ``0.5700000000000001``).  A
    feature whose segments reach the apex height cannot be leapt at that apex height: it
    is reported as such (`Feature.leapable`), with its numbers, not dropped.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import math
import os
import re
import stat
from collections.abc import Sequence
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path

import numpy as np

from .errors import TerrainError
from .tolerances import TERRAIN_HULL_TOL, TERRAIN_LENGTH_TOL

__all__ = [
    "DEFAULT_BIN_WIDTH",
    "DEFAULT_MAX_DROPOUT",
    "DEFAULT_MIN_RETURNS",
    "DEFAULT_QUANTILE",
    "DEFAULT_THRESHOLD",
    "GAP_DRAW_DEPTH",
    "MAX_BINS",
    "MAX_SCAN_BYTES",
    "Detection",
    "Feature",
    "Profile",
    "ScanRule",
    "detect_features",
    "profile_from_points",
    "profile_from_polyline",
    "raise_height",
    "read_scan",
    "scan_profile",
    "stride_length",
]

#: The default bin width of a scan's height profile (m): 2 cm, a tenth of the paper's
#: narrowest feature (the 0.1 m hurdle).
DEFAULT_BIN_WIDTH: float = 0.02

#: The default quantile of the heights in a bin (0.9: see the module docstring).
DEFAULT_QUANTILE: float = 0.9

#: The default widest run of empty bins that is still ground (m): a run of no returns
#: wider than 5 cm is a gap.
DEFAULT_MAX_DROPOUT: float = 0.05

#: The default fewest returns of a bin that is not empty: one or two returns may be a
#: stray reflection; from three on, the quantile rule outvotes one high outlier.
DEFAULT_MIN_RETURNS: int = 3

#: The default terrain threshold (m): the profile leaves the ground level where it is more
#: than 2 cm above or below it.
DEFAULT_THRESHOLD: float = 0.02

#: In figures only (`Profile.polyline`), a gap of no returns is drawn this far (m) below
#: the lowest measured height; detection treats it as no footing at all.
GAP_DRAW_DEPTH: float = 0.5

#: The largest points file, in bytes (256 MiB: some ten million points).
MAX_SCAN_BYTES: int = 256 * 2**20

#: The most bins a scan's profile may have (ten million: 200 km at 2 cm), so that a stray
#: point far away cannot make the profile take all memory.
MAX_BINS: int = 10**7

_BLANK_LINES = re.compile(r"(?m)^[ \t\r]*\n")


@dataclass(frozen=True)
class ScanRule:
    """How measured points become a height profile (the ``terrain`` keys of a scenario).

    Attributes
    ----------
    bin_width
        The width of the bins in x (m), positive.
    quantile
        The rank of a bin's height among its returns, in [0, 1].
    max_dropout
        The widest run of empty bins (m) read as ground; a wider one is a gap.
    min_returns
        A bin with fewer returns than this is empty (too few to tell noise from surface).
    """

    bin_width: float = DEFAULT_BIN_WIDTH
    quantile: float = DEFAULT_QUANTILE
    max_dropout: float = DEFAULT_MAX_DROPOUT
    min_returns: int = DEFAULT_MIN_RETURNS

    def __post_init__(self) -> None:
        if not (math.isfinite(self.bin_width) and self.bin_width > 0):
            raise TerrainError(f"the bin width (bin_width, --bin-width) must be positive, got {self.bin_width}")
        if not 0 <= self.quantile <= 1:
            raise TerrainError(f"the quantile (quantile, --quantile) must be from 0 to 1, got {self.quantile}")
        if not (math.isfinite(self.max_dropout) and self.max_dropout >= 0):
            raise TerrainError(f"the dropout limit (max_dropout, --max-dropout) must be 0 or more, got {self.max_dropout}")
        if not self.min_returns >= 1:
            raise TerrainError(f"the fewest returns of a bin (min_returns) must be 1 or more, got {self.min_returns}")


@dataclass(frozen=True, eq=False)
class Profile:
    """A height profile: a polyline with ``x`` non-decreasing.

    Attributes
    ----------
    x, y
        The vertices; ``y`` is ``-inf`` where a scan saw nothing over a gap (no footing).
    source
        Where it came from, for messages.
    points
        The measured points ``(n, 2)`` it was made from, or None for a given polyline.
    rule
        The `ScanRule` it was made by, or None for a given polyline.
    sha256
        The SHA-256 of the scan file's bytes as read, or None for a given polyline: the
        provenance a resolved scenario records (see `navreach.scenario`).
    """

    x: np.ndarray
    y: np.ndarray
    source: str
    points: np.ndarray | None = None
    rule: ScanRule | None = None
    sha256: str | None = None

    @property
    def extent(self) -> tuple[float, float]:
        """``(x_min, x_max)`` of the profile."""
        return float(self.x[0]), float(self.x[-1])

    def polyline(self) -> tuple[tuple[float, float], ...]:
        """The profile for figures: gaps of no returns drawn `GAP_DRAW_DEPTH` below the
        lowest measured height, and runs of equal heights shortened to their ends."""
        y = self.y.copy()
        gap = ~np.isfinite(y)
        if gap.any():
            y[gap] = y[~gap].min() - GAP_DRAW_DEPTH
        keep = np.ones(len(y), dtype=bool)
        keep[1:-1] = (y[1:-1] != y[:-2]) | (y[1:-1] != y[2:])
        return tuple((float(a), float(b)) for a, b in zip(self.x[keep], y[keep]))


@dataclass(frozen=True)
class Feature:
    """One obstacle found in a profile.

    Attributes
    ----------
    name
        Its kind, numbered when the profile has several of that kind (``gap-2``).
    kind
        ``gap``, ``hurdle``, ``step-up``, ``step-down``, a mix joined by ``+``, or ``rough``.
    rims
        The two vertices on the ground level that bound it, in increasing x.
    lowest, highest
        The extreme heights of its profile between the rims (``-inf``: no returns).
    segments
        Its obstacle segments ``((x1, y1), (x2, y2))``, endpoints in lexicographic order.
    top
        The highest segment endpoint.
    leapable
        Whether `top` is below the apex height.
    """

    name: str
    kind: str
    rims: tuple[tuple[float, float], tuple[float, float]]
    lowest: float
    highest: float
    segments: tuple[tuple[tuple[float, float], tuple[float, float]], ...]
    top: float
    leapable: bool

    @property
    def x_range(self) -> tuple[float, float]:
        """``(x_min, x_max)`` from rim to rim."""
        return self.rims[0][0], self.rims[1][0]

    def describe(self, apex_height: float, leg_length: float) -> str:
        """One line with the feature's numbers, and why it cannot be leapt if it cannot."""
        (a, ya), (b, yb) = self.rims
        low = "no returns" if self.lowest == -math.inf else f"lowest {self.lowest:.4g} m"
        line = (
            f"{self.name}: x from {a:.4g} to {b:.4g} m, rims at y = {ya:.4g} and {yb:.4g} m, {low}, highest {self.highest:.4g} m; "
            f"{len(self.segments)} segment{'s' if len(self.segments) != 1 else ''} up to y = {self.top:.4g} m"
        )
        if not self.leapable:
            line += (
                f"; not leapable at apex height {apex_height:.4g} m: its segments reach y = {self.top:.4g} m "
                f"(the profile's top {self.top - leg_length:.4g} m plus the leg length {leg_length:.4g} m)"
            )
        return line


@dataclass(frozen=True, eq=False)
class Detection:
    """The features of a profile and what they were found with.

    Attributes
    ----------
    profile
        The height profile.
    features
        The features in crossing order (increasing x for direction 1, decreasing for -1).
    leg_length, threshold, ground_run, apex_height, direction
        The parameters of the rule (m; ``direction`` is sigma).
    approach_level
        The ground level of the approach: the first level of the first ground run crossed.
    ground
        Per profile vertex: whether it is in a flat window (ground).
    on_level
        Per profile vertex: whether it is on the running ground level.
    """

    profile: Profile
    features: tuple[Feature, ...]
    leg_length: float
    approach_level: float
    threshold: float
    ground_run: float
    apex_height: float
    direction: int
    ground: np.ndarray = field(repr=False)
    on_level: np.ndarray = field(repr=False)

    @property
    def not_leapable(self) -> tuple[Feature, ...]:
        """The features whose segments reach the apex height."""
        return tuple(f for f in self.features if not f.leapable)

    def rule(self) -> str:
        """The rule with its numbers, in one line."""
        return (
            f"features: maximal x-intervals off the running ground level by more than {self.threshold:g} m "
            f"(ground: flat runs of at least {self.ground_run:.4g} m); segments: the upper convex hull from rim to rim "
            f"raised by the leg length {self.leg_length:g} m"
        )


def stride_length(apex_height: float, touchdown_height: float, stance_time: float, gravity: float, speed: float) -> float:
    """The x-distance of one stride at apex speed *speed*: ``speed (2 t_f + u_T)``, with the
    fall time ``t_f = sqrt(2 (y - y_TD) / g)`` from apex to touchdown (Equation 2's flight).

    >>> round(stride_length(0.65, 0.32, 0.2, 9.81, 1.5), 4)
    1.0781
    """
    return abs(speed) * (2.0 * math.sqrt(2.0 * (apex_height - touchdown_height) / gravity) + stance_time)


def raise_height(y: float, leg_length: float) -> float:
    """``y + leg_length`` as the decimal numbers they print as, rounded once.

    >>> raise_height(0.25, 0.32), 0.25 + 0.32
    (0.57, 0.5700000000000001)
    """
    return float(Decimal(repr(float(y))) + Decimal(repr(float(leg_length))))


# --------------------------------------------------------------------------------------
# Reading points
# --------------------------------------------------------------------------------------


def read_scan(path: str | os.PathLike[str]) -> np.ndarray:
    """The points of a scan file: a CSV with the header ``x,y`` (in either order).

    The file must be a regular file (a FIFO or a device is refused without reading from
    it) of at most `MAX_SCAN_BYTES`, UTF-8 (a byte-order mark is ignored), with one point
    per line, two finite numbers; blank lines are skipped.  The points need not be in any
    order.

    Returns
    -------
    numpy.ndarray
        ``(n, 2)`` float array of ``(x, y)``, n >= 2.

    Raises
    ------
    TerrainError
        One line naming the file (and the line) and what is wrong.
    """
    return _read_scan(path)[0]


def _read_scan(path: str | os.PathLike[str]) -> tuple[np.ndarray, str]:
    """`read_scan`'s points and the SHA-256 of the bytes they were read from."""
    label = str(path)
    try:
        mode = os.stat(path).st_mode
        if not stat.S_ISREG(mode):
            raise TerrainError(f"{label}: cannot read points file: not a regular file")
        with open(path, "rb") as handle:
            data = handle.read(MAX_SCAN_BYTES + 1)
    except OSError as exc:
        raise TerrainError(f"{label}: cannot read points file: {exc.strerror or exc}") from None
    if len(data) > MAX_SCAN_BYTES:
        raise TerrainError(f"{label}: points file larger than {MAX_SCAN_BYTES // 2**20} MiB, the most navreach reads")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise TerrainError(f"{label}: cannot read points file: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    first, _, body = text.partition("\n")
    header = [h.strip() for h in first.strip("\r").split(",")]
    if sorted(header) != ["x", "y"]:
        shown = ",".join(header)[:200] if first.strip() else "nothing"
        raise TerrainError(f"{label}: line 1: header must name the columns x,y (in either order); got {shown}")
    points = _parse_rows(label, body)
    if len(points) < 2:
        raise TerrainError(f"{label}: fewer than two points ({len(points)}): a profile needs at least two")
    if header[0] == "y":
        points = points[:, ::-1].copy()
    return points, hashlib.sha256(data).hexdigest()


def _parse_rows(label: str, body: str) -> np.ndarray:
    """The rows of *body* (the lines after the header) as an ``(n, 2)`` finite array."""
    if not body.strip():
        return np.zeros((0, 2))
    rows = None
    for text in (body, _BLANK_LINES.sub("", body)):
        try:
            rows = np.loadtxt(io.StringIO(text), delimiter=",", dtype=np.float64, ndmin=2, comments=None)
            break
        except ValueError:
            continue
    if rows is None or rows.shape[1] != 2 or not np.isfinite(rows).all():
        raise TerrainError(f"{label}: {_first_bad_line(body)}")
    return rows


def _first_bad_line(body: str) -> str:
    """What is wrong with the first bad line of *body* (only on the error path: a loop)."""
    for lineno, line in enumerate(body.split("\n"), start=2):
        if not line.strip():
            continue
        fields = line.strip().split(",")
        if len(fields) != 2:
            return f"line {lineno}: expected 2 values (x,y), got {len(fields)}"
        try:
            values = [float(f) for f in fields]
        except ValueError:
            return f"line {lineno}: not a number: {line.strip()[:200]}"
        if not all(math.isfinite(v) for v in values):
            return f"line {lineno}: values must be finite, got {line.strip()[:200]}"
    return "cannot read the points"


# --------------------------------------------------------------------------------------
# Profiles
# --------------------------------------------------------------------------------------


def profile_from_polyline(points: Sequence[Sequence[float]], source: str = "<terrain>") -> Profile:
    """A given polyline ``[[x, y], ...]`` as a profile.

    >>> profile_from_polyline([[0, 0], [1, 0], [1, 0.2], [2, 0.2]]).extent
    (0.0, 2.0)

    Raises
    ------
    TerrainError
        For fewer than two points, non-finite values, x decreasing, or no extent in x.
    """
    P = np.asarray(points, dtype=np.float64).reshape(-1, 2) if len(points) else np.zeros((0, 2))
    if len(P) < 2:
        raise TerrainError(f"{source}: fewer than two points ({len(P)}): a profile needs at least two")
    bad = np.flatnonzero(~np.isfinite(P).all(axis=1))
    if len(bad):
        raise TerrainError(f"{source}: point {bad[0]}: values must be finite, got {P[bad[0]].tolist()}")
    back = np.flatnonzero(np.diff(P[:, 0]) < 0)
    if len(back):
        i = int(back[0]) + 1
        raise TerrainError(
            f"{source}: point {i}: x = {P[i, 0]:g} is less than x = {P[i - 1, 0]:g} before it: "
            "a height profile goes forwards in x (a vertical step repeats an x)"
        )
    if P[-1, 0] <= P[0, 0]:
        raise TerrainError(f"{source}: every point has x = {P[0, 0]:g}: a profile must extend in x")
    return Profile(x=P[:, 0].copy(), y=P[:, 1].copy(), source=source)


def profile_from_points(points: np.ndarray, rule: ScanRule = ScanRule(), source: str = "<points>") -> Profile:
    """The height profile of measured points by *rule* (see the module docstring).

    >>> pts = np.array([[0.0, 0.0], [0.05, 0.01], [0.1, 0.0], [0.19, 0.0]])
    >>> p = profile_from_points(pts, ScanRule(bin_width=0.1, min_returns=1))
    >>> p.x.tolist(), p.y.tolist()
    ([0.0, 0.1, 0.1, 0.2], [0.0, 0.0, 0.0, 0.0])

    Raises
    ------
    TerrainError
        For fewer than two points, non-finite values or points all at one x.
    """
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 2 or len(P) < 2:
        raise TerrainError(f"{source}: fewer than two points ({len(P) if P.ndim == 2 else 0}): a profile needs at least two")
    if not np.isfinite(P).all():
        raise TerrainError(f"{source}: values must be finite")
    x, y = P[:, 0], P[:, 1]
    w = rule.bin_width
    span = (float(x.max()) - float(x.min())) / w
    if not span < MAX_BINS:
        raise TerrainError(
            f"{source}: the points span x from {x.min():g} to {x.max():g} m: more than {MAX_BINS:,} bins of {w:g} m, the most a profile may have"
        )
    k = np.floor(x / w).astype(np.int64)
    counts = np.bincount(k - k.min())
    # Bins with too few returns are empty; the profile runs from the first bin with
    # enough to the last.
    full_bins = np.flatnonzero(counts >= rule.min_returns)
    if len(full_bins) < 1:
        raise TerrainError(f"{source}: no bin of {w:g} m holds {rule.min_returns} returns: too few points for a profile")
    k0 = int(k.min()) + int(full_bins[0])
    nb = int(full_bins[-1] - full_bins[0]) + 1
    keep = (k >= k0) & (k < k0 + nb)
    k, y = k[keep] - k0, y[keep]
    # Sort by bin, then by height within a bin: a bin's heights are then one slice.
    order = np.lexsort((y, k))
    ys = y[order]
    counts = np.bincount(k, minlength=nb)
    starts = np.cumsum(counts) - counts
    full = counts >= rule.min_returns
    rank = np.floor(rule.quantile * (counts[full] - 1)).astype(np.int64)
    h = np.empty(nb)
    h[full] = ys[starts[full] + rank]
    edges = np.round((np.arange(nb + 1) + k0) * w, 9)
    if not full.all():
        centres = 0.5 * (edges[:-1] + edges[1:])
        idx = np.arange(nb)
        before = np.maximum.accumulate(np.where(full, idx, -1))
        after = np.minimum.accumulate(np.where(full, idx, nb)[::-1])[::-1]
        # The first and last bins hold points, so every empty bin has both neighbours.
        empty = ~full
        width = (after - before - 1) * w
        gap = empty & (width > rule.max_dropout + TERRAIN_LENGTH_TOL)
        fill = empty & ~gap
        # Rounded to nanometres, as the bin edges are, so that they print as short decimals.
        h[fill] = np.round(np.interp(centres[fill], centres[full], h[full]), 9)
        h[gap] = -np.inf
    xs = np.column_stack([edges[:-1], edges[1:]]).ravel()
    return Profile(x=xs, y=np.repeat(h, 2), source=source, points=P, rule=rule)


# --------------------------------------------------------------------------------------
# Detection
# --------------------------------------------------------------------------------------


def _range_tables(y: np.ndarray, longest: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Sparse tables of running maxima and minima over windows of 2^j vertices, up to
    *longest*: ``hi[j][i] = max(y[i : i + 2^j])``."""
    hi, lo = [y], [y]
    step = 1
    while 2 * step <= longest:
        hi.append(np.maximum(hi[-1][:-step], hi[-1][step:]))
        lo.append(np.minimum(lo[-1][:-step], lo[-1][step:]))
        step *= 2
    return hi, lo


def _window_range(hi: list[np.ndarray], lo: list[np.ndarray], a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``max(y[a..b]) - min(y[a..b])`` for each pair, ``a <= b`` (inclusive)."""
    out = np.empty(len(a))
    length = b - a + 1
    level = np.floor(np.log2(np.maximum(length, 1))).astype(np.int64)
    for j in np.unique(level):
        sel = level == j
        s, e = a[sel], b[sel] - (1 << int(j)) + 1
        out[sel] = np.maximum(hi[j][s], hi[j][e]) - np.minimum(lo[j][s], lo[j][e])
    return out


def _ground(x: np.ndarray, y: np.ndarray, gap: np.ndarray, threshold: float, ground_run: float) -> np.ndarray:
    """Per vertex: whether some flat window (at least *ground_run* long, heights within
    *threshold*, no gap) contains it."""
    n = len(x)
    yz = np.where(gap, 0.0, y)
    gaps = np.concatenate([[0], np.cumsum(gap)])
    idx = np.arange(n)
    # Windows from each vertex forwards to the first vertex ground_run on, and backwards.
    fwd = np.searchsorted(x, x + ground_run - TERRAIN_LENGTH_TOL, side="left")
    back = np.searchsorted(x, x - ground_run + TERRAIN_LENGTH_TOL, side="right") - 1
    f_ok, b_ok = fwd < n, back >= 0
    f_end, b_start = np.minimum(fwd, n - 1), np.maximum(back, 0)
    longest = int(max((f_end - idx).max(initial=0), (idx - b_start).max(initial=0))) + 1
    hi, lo = _range_tables(yz, longest)
    flat_f = f_ok & (gaps[f_end + 1] == gaps[idx]) & (_window_range(hi, lo, idx, f_end) <= threshold)
    flat_b = b_ok & (gaps[idx + 1] == gaps[b_start]) & (_window_range(hi, lo, b_start, idx) <= threshold)
    # Vertex i is in a flat window iff a forward window from a <= i reaches it, or a
    # backward one from e >= i does: any longer flat window is covered by these.
    reach_f = np.maximum.accumulate(np.where(flat_f, f_end, -1))
    reach_b = np.minimum.accumulate(np.where(flat_b, b_start, n)[::-1])[::-1]
    return (reach_f >= idx) | (reach_b <= idx)


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and last index of each maximal run of True in *mask*."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1


def detect_features(
    profile: Profile,
    leg_length: float | None,
    apex_height: float,
    ground_run: float,
    threshold: float = DEFAULT_THRESHOLD,
    direction: int = 1,
    touchdown_height: float | None = None,
) -> Detection:
    """The features of *profile* and their obstacle segments (see the module docstring).

    Parameters
    ----------
    profile
        The height profile.
    leg_length
        How far each segment is raised above the hull (m), positive; None: the touchdown
        height above the ground of the approach, ``y_TD`` less the first level of the
        first ground run crossed (``y_TD`` itself where that ground is at ``y = 0``).
    apex_height
        The apex height (m): features whose segments reach it are not leapable.
    ground_run
        The shortest flat run that is ground (m), positive: a stride (`stride_length`).
    threshold
        How far the profile must leave the ground level to be a feature (m), positive.
    direction
        sigma: the crossing order of the features (1: increasing x).
    touchdown_height
        ``y_TD`` (m), in the profile's frame: needed when *leg_length* is None.

    >>> p = profile_from_polyline([[-1.5, 0], [1, 0], [1, -0.6], [1.3, -0.6], [1.3, 0], [2.5, 0]])
    >>> [f.segments for f in detect_features(p, 0.32, 0.65, 1.0).features]
    [(((1.0, 0.32), (1.3, 0.32)),)]

    Raises
    ------
    TerrainError
        For a parameter that is not positive, or a profile with no ground level.
    """
    if leg_length is None and touchdown_height is None:
        raise TerrainError(f"{profile.source}: give a leg length or the touchdown height")
    given = (("leg length", leg_length),) if leg_length is not None else ()
    for name, value in (*given, ("terrain threshold", threshold), ("ground run", ground_run)):
        if not (math.isfinite(value) and value > 0):
            raise TerrainError(f"{profile.source}: {name} must be positive, got {value}")
    if direction not in (1, -1):
        raise TerrainError(f"{profile.source}: direction must be 1 (forwards in x) or -1 (backwards), got {direction}")
    if direction == -1:
        # Detect on the mirror image (x -> -x), in which the crossing goes forwards.
        mirror = Profile(x=-profile.x[::-1], y=profile.y[::-1], source=profile.source)
        found = detect_features(mirror, leg_length, apex_height, ground_run, threshold, 1, touchdown_height)
        return Detection(
            profile=profile,
            features=tuple(_mirrored(f) for f in found.features),
            leg_length=found.leg_length,
            approach_level=found.approach_level,
            threshold=threshold,
            ground_run=ground_run,
            apex_height=apex_height,
            direction=-1,
            ground=found.ground[::-1].copy(),
            on_level=found.on_level[::-1].copy(),
        )
    x, y = profile.x, profile.y
    n = len(x)
    gap = ~np.isfinite(y)
    ground = _ground(x, y, gap, threshold, ground_run)
    # Ground runs, split at a jump of more than the threshold (no flat window holds both
    # sides of it: a step with no width between two levels).
    with np.errstate(invalid="ignore"):
        jump = np.abs(np.diff(y)) > threshold
    starts = np.flatnonzero(ground & ~np.concatenate([[False], ground[:-1] & ~jump]))
    ends = np.flatnonzero(ground & ~np.concatenate([ground[1:] & ~jump, [False]]))
    if not len(starts):
        raise TerrainError(
            f"{profile.source}: no ground level: no flat run (heights within {threshold:g} m of each other) "
            f"of at least {ground_run:.4g} m, a stride"
        )
    # The levels of each ground run: medians over its first and last ground_run.
    head = np.empty(len(starts))
    tail = np.empty(len(starts))
    for r, (s, e) in enumerate(zip(starts, ends)):
        head_end = np.searchsorted(x, x[s] + ground_run, side="right")
        tail_start = np.searchsorted(x, x[e] - ground_run, side="left")
        head[r] = np.median(y[s : min(head_end, e + 1)])
        tail[r] = np.median(y[max(tail_start, s) : e + 1])
    approach = float(head[0])
    if leg_length is None:
        assert touchdown_height is not None
        # In the terrain's frame: y_TD above the approach's ground, the decimals as written.
        leg_length = float(Decimal(repr(float(touchdown_height))) - Decimal(repr(approach)))
        if not leg_length > 0:
            raise TerrainError(
                f"{profile.source}: the ground of the approach is at y = {approach:.4g} m, not below the touchdown "
                f"height {touchdown_height:g} m: no leg length (y_TD is a height in the terrain's frame)"
            )
    idx = np.arange(n)
    prev = np.searchsorted(ends, idx, side="left") - 1
    nxt = np.minimum(np.searchsorted(starts, idx, side="right"), len(starts) - 1)
    # Behind: any vertex at the level of the last ground run crossed.  Ahead: only the
    # vertices that lead into the next ground run at its level, with nothing in between.
    behind = (prev >= 0) & (np.abs(y - tail[np.maximum(prev, 0)]) <= threshold)
    ahead_level = ~gap & (np.abs(y - head[nxt]) <= threshold)
    next_bad = np.minimum.accumulate(np.where(ground | ahead_level, n, idx)[::-1])[::-1]
    ahead = ahead_level & (next_bad >= starts[nxt]) & (starts[nxt] > idx)
    on = ~gap & (ground | behind | ahead)
    # The ground run whose level each vertex on the ground level is at.
    level = np.where(ground, np.searchsorted(starts, idx, side="right") - 1, np.where(behind, prev, nxt))
    spans = _feature_spans(on, level, y, threshold, x)
    features = [_feature(profile, i, j, leg_length, apex_height, threshold) for i, j in spans]
    return Detection(
        profile=profile,
        features=tuple(_named(features)),
        leg_length=leg_length,
        approach_level=approach,
        threshold=threshold,
        ground_run=ground_run,
        apex_height=apex_height,
        direction=1,
        ground=ground,
        on_level=on,
    )


def _feature_spans(on: np.ndarray, level: np.ndarray, y: np.ndarray, threshold: float, x: np.ndarray) -> list[tuple[int, int]]:
    """``(first rim, last rim)`` vertex indices of each feature, in increasing x: the runs
    off the ground level, and the jumps by more than *threshold* from one level to another."""
    n = len(on)
    a, b = _runs(~on)
    spans = list(zip(np.maximum(a - 1, 0).tolist(), np.minimum(b + 1, n - 1).tolist()))
    both = on[:-1] & on[1:] & (level[:-1] != level[1:])
    with np.errstate(invalid="ignore"):
        jumps = np.flatnonzero(both & (np.abs(np.diff(np.where(on, y, 0.0))) > threshold))
    spans += [(int(k), int(k) + 1) for k in jumps]
    spans.sort()
    merged: list[tuple[int, int]] = []
    for i, j in spans:
        if merged and (i <= merged[-1][1] or x[i] <= x[merged[-1][1]]):
            merged[-1] = (merged[-1][0], max(merged[-1][1], j))
        else:
            merged.append((i, j))
    return merged


def _upper_hull(px: np.ndarray, py: np.ndarray) -> list[tuple[float, float]]:
    """The upper convex hull of points sorted by x (equal x: the highest), left to right."""
    hull: list[tuple[float, float]] = []
    for p in zip(px.tolist(), py.tolist()):
        while len(hull) >= 2:
            (ox, oy), (ax, ay) = hull[-2], hull[-1]
            cross = (ax - ox) * (p[1] - oy) - (ay - oy) * (p[0] - ox)
            # cross >= 0: the middle point is not above the chord (by TERRAIN_HULL_TOL).
            if cross >= -TERRAIN_HULL_TOL * math.hypot(p[0] - ox, p[1] - oy):
                hull.pop()
            else:
                break
        hull.append(p)
    return hull


def _feature(profile: Profile, i: int, j: int, leg: float, apex: float, threshold: float) -> Feature:
    x, y = profile.x[i : j + 1], profile.y[i : j + 1]
    seen = np.isfinite(y)
    xs, ys = x[seen], y[seen]
    # As a function of x: at a vertical step the upper end.
    last = np.concatenate([xs[1:] != xs[:-1], [True]])
    firsts = np.concatenate([[0], np.flatnonzero(last[:-1]) + 1])
    ux, uy = xs[last], np.maximum.reduceat(ys, firsts)
    hull = _upper_hull(ux, uy)
    rims = ((float(x[0]), float(y[0])), (float(x[-1]), float(y[-1])))
    if len(hull) == 1:
        # A step with no width: the vertical segment over it.
        low, high = sorted((rims[0][1], rims[1][1]))
        hull_edges = [((hull[0][0], low), (hull[0][0], high))]
    else:
        hull_edges = list(zip(hull[:-1], hull[1:]))
    segments = tuple(((a[0], raise_height(a[1], leg)), (b[0], raise_height(b[1], leg))) for a, b in hull_edges)
    inner = y[1:-1]
    lowest = float(inner.min()) if len(inner) else min(rims[0][1], rims[1][1])
    highest = float(inner[np.isfinite(inner)].max()) if np.isfinite(inner).any() else max(rims[0][1], rims[1][1])
    top = max(max(a[1], b[1]) for a, b in segments)
    return Feature(
        name="",
        kind=_kind(rims, lowest, highest, threshold),
        rims=rims,
        lowest=lowest,
        highest=highest,
        segments=segments,
        top=top,
        leapable=top < apex,
    )


def _mirrored(f: Feature) -> Feature:
    """A feature found in the mirror image (x -> -x), back in the profile's frame."""
    (a, ya), (b, yb) = f.rims
    # Endpoints in lexicographic order again (a vertical segment: lower end first).
    segments = tuple((min(p, q), max(p, q)) for p, q in (((-x2, y2), (-x1, y1)) for (x1, y1), (x2, y2) in reversed(f.segments)))
    return Feature(**{**f.__dict__, "rims": ((-b, yb), (-a, ya)), "segments": segments})


def _kind(rims: tuple[tuple[float, float], tuple[float, float]], lowest: float, highest: float, threshold: float) -> str:
    """The kind of a feature; its rims in crossing order (the mirror image for -1)."""
    (_, ya), (_, yb) = rims
    parts = []
    if lowest < min(ya, yb) - threshold:
        parts.append("gap")
    if highest > max(ya, yb) + threshold:
        parts.append("hurdle")
    rise = yb - ya
    if rise > threshold:
        parts.append("step-up")
    elif rise < -threshold:
        parts.append("step-down")
    return "+".join(parts) or "rough"


def _named(features: list[Feature]) -> list[Feature]:
    """Name each feature by its kind, numbered in crossing order where a kind repeats."""
    counts: dict[str, int] = {}
    for f in features:
        counts[f.kind] = counts.get(f.kind, 0) + 1
    seen: dict[str, int] = {}
    out = []
    for f in features:
        seen[f.kind] = seen.get(f.kind, 0) + 1
        name = f.kind if counts[f.kind] == 1 else f"{f.kind}-{seen[f.kind]}"
        out.append(Feature(**{**f.__dict__, "name": name}))
    return out


def scan_profile(path: str | os.PathLike[str], rule: ScanRule = ScanRule()) -> Profile:
    """`read_scan` then `profile_from_points`, the profile named after the file and
    carrying the SHA-256 of the bytes read."""
    points, digest = _read_scan(path)
    return dataclasses.replace(profile_from_points(points, rule, source=str(Path(path))), sha256=digest)
