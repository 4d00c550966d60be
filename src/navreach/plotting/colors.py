"""The colours of navreach's figures, as named constants (the tests sample rendered
figures for them).

The apex-plane colours follow Figures 1 and 6 of the paper: the goal set G green, the
obstacle set O red, the k-step sets in blue and the "as good as lost" rest of D white.
Here each minimum-step band P_k gets its own shade of blue, dark next to G (k = 1) and
lighter as k grows, so that the funnel into G reads at a glance; the lightest shade is
still clearly blue, never white.  The bands of a robust result (P_k = C_k \\ C_{k-1}, the
states whose robust steps are k) take the same shades; its disturbance set W is black.
An obstacle course's panels colour each stage's leap set as G and its avoid set as O, and
hatch its deadlock set in black.
"""

from __future__ import annotations

from typing import Any

from matplotlib import colormaps
from matplotlib.colors import to_rgba

__all__ = [
    "GOAL_COLOR",
    "OBSTACLE_COLOR",
    "LOST_COLOR",
    "OUTSIDE_COLOR",
    "TERRAIN_COLOR",
    "SEGMENT_COLOR",
    "DISTURBANCE_COLOR",
    "DEADLOCK_COLOR",
    "DEADLOCK_HATCH",
    "BAND_COLORMAP",
    "BAND_DARKEST",
    "BAND_LIGHTEST",
    "OUTLINE_LIGHTEST",
    "band_colors",
    "policy_style",
]

#: G, the goal set.
GOAL_COLOR = "#2ca02c"
#: O, the obstacle set.
OBSTACLE_COLOR = "#d62728"
#: The states of D in none of G, O, R_1 .. R_K ("as good as lost").
LOST_COLOR = "#ffffff"
#: The part of the axes outside D (only visible when D is not a box).
OUTSIDE_COLOR = "#d9d9d9"
#: The terrain polyline of the sagittal figure.
TERRAIN_COLOR = "#000000"
#: The encoded obstacle line segments of the sagittal figure.
SEGMENT_COLOR = OBSTACLE_COLOR
#: The disturbance set W of a robust result, drawn to scale in a corner of the funnel.
DISTURBANCE_COLOR = "#000000"

#: The hatching of an obstacle course's deadlock sets DL_s (drawn over the sets beneath).
DEADLOCK_COLOR = "#000000"
DEADLOCK_HATCH = "///"

#: The colormap of the bands P_k, sampled from BAND_DARKEST (k = 1) to BAND_LIGHTEST.
BAND_COLORMAP = "Blues"
BAND_DARKEST = 0.95
BAND_LIGHTEST = 0.25
#: The lightest shade when the sets are drawn as outlines (a pale line is hard to see).
OUTLINE_LIGHTEST = 0.45

#: Colour and marker of each policy of ``navreach simulate``: the paper draws the
#: reactive controller's runs in (dark) blue and the maximum-acceleration failure in
#: yellow.  Unknown policies take the next of _OTHER_STYLES.
_POLICY_STYLES = {
    "navreach": ("#0b2c7a", "o"),
    "max-accel": ("#f0b400", "s"),
    "max-decel": ("#e66101", "D"),
    "relation-random": ("#7b3294", "^"),
}
_OTHER_STYLES = (("#4d4d4d", "v"), ("#1b7837", "P"), ("#8c510a", "X"))


def band_colors(count: int, lightest: float = BAND_LIGHTEST) -> list[tuple[float, float, float, float]]:
    """The RGBA colours of the bands ``P_1 .. P_count``, darkest first.

    Parameters
    ----------
    count
        The number of bands drawn (the largest k shown).
    lightest
        The colormap value of the last band (BAND_DARKEST is that of the first).
    """
    cmap = colormaps[BAND_COLORMAP]
    if count <= 0:
        return []
    if count == 1:
        return [_rgba(cmap(BAND_DARKEST))]
    step = (BAND_DARKEST - lightest) / (count - 1)
    return [_rgba(cmap(BAND_DARKEST - i * step)) for i in range(count)]


def _rgba(color: Any) -> tuple[float, float, float, float]:
    r, g, b, a = color
    return float(r), float(g), float(b), float(a)


def policy_style(policy: str, others: list[str]) -> tuple[tuple[float, float, float, float], str]:
    """``(rgba, marker)`` of *policy*; *others* lists the unknown policies seen so far."""
    if policy in _POLICY_STYLES:
        color, marker = _POLICY_STYLES[policy]
    else:
        if policy not in others:
            others.append(policy)
        color, marker = _OTHER_STYLES[others.index(policy) % len(_OTHER_STYLES)]
    return to_rgba(color), marker
