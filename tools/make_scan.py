"""Write ``scenarios/scan-course.csv``: a synthetic, seeded sagittal slice of a terrain scan.

The terrain is a three-obstacle course for the paper's hopper: flat ground (y = 0), the
paper's 0.3 m gap (x from 1.0 to 1.3 m, floor at -0.6 m), 1.1 m of ground, a step up of
0.15 m onto a ledge at x = 2.4 m, and on the ledge a hurdle 0.1 m wide and 0.1 m tall
(x from 3.8 to 3.9 m), the ledge running on to x = 6.0 m.

The points are what a range sensor looking down from the left would return, roughly:

- 6000 returns uniform in x over the scanned stretch, heights with Gaussian noise of 5 mm
  (sigma);
- over the gap almost nothing (the floor is deep and steep-walled): 2 % of its returns come
  back from the floor, the rest are lost;
- the ledge's face and the hurdle's top and sides are surfaces too: returns at a vertical
  face land anywhere up its height;
- a shadow just behind the hurdle (4 cm with no returns, narrower than the 5 cm dropout
  limit, so it reads as ground) and ten short dropouts of 1 to 3 cm elsewhere (dust,
  specular spots);
- 1 % low outliers (multipath: 5 to 30 cm below the surface), which the high quantile per
  bin ignores.

The points are written shuffled (a scan need not be in order), with 5 decimals.

Usage: ``python tools/make_scan.py [OUT.csv]`` (default ``scenarios/scan-course.csv``).
The output is the same on every run (seed 12).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

SEED = 12
POINTS = 6000
X_RANGE = (-1.5, 6.0)
NOISE = 0.005

#: The surface as (x from, x to, height): the ground, gap, ledge and hurdle.
SURFACE = [(-1.5, 1.0, 0.0), (1.0, 1.3, -0.6), (1.3, 2.4, 0.0), (2.4, 3.8, 0.15), (3.8, 3.9, 0.25), (3.9, 6.0, 0.15)]

#: Vertical faces (x, y low, y high) where returns land anywhere up the face.
FACES = [(1.0, -0.6, 0.0), (1.3, -0.6, 0.0), (2.4, 0.0, 0.15), (3.8, 0.15, 0.25), (3.9, 0.15, 0.25)]


def surface(x: np.ndarray) -> np.ndarray:
    """The height of the terrain's surface at each x."""
    y = np.empty_like(x)
    for lo, hi, h in SURFACE:
        y[(x >= lo) & (x < hi)] = h
    y[x >= SURFACE[-1][1]] = SURFACE[-1][2]
    return y


def make_scan(seed: int = SEED) -> np.ndarray:
    """The scan's points ``(n, 2)``, shuffled."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(*X_RANGE, POINTS)
    y = surface(x)
    # Over the gap: only 2 % of the returns come back, from the floor.
    in_gap = (x > 1.0) & (x < 1.3)
    keep = ~in_gap | (rng.uniform(size=len(x)) < 0.02)
    # The hurdle's shadow, and short dropouts elsewhere.
    keep &= ~((x > 3.9) & (x < 3.94))
    for start in rng.uniform(-1.4, 5.8, 10):
        if not (0.9 < start < 1.4 or 3.7 < start < 4.0):
            keep &= ~((x > start) & (x < start + rng.uniform(0.01, 0.03)))
    x, y = x[keep], y[keep]
    # Returns from the vertical faces.
    faces = []
    for fx, lo, hi in FACES:
        n = 12
        faces.append(np.column_stack([np.full(n, fx) + rng.normal(0.0, 0.002, n), rng.uniform(lo, hi, n)]))
    pts = np.vstack([np.column_stack([x, y + rng.normal(0.0, NOISE, len(x))]), *faces])
    # Multipath: 1 % of the returns 5 to 30 cm low.
    low = rng.uniform(size=len(pts)) < 0.01
    pts[low, 1] -= rng.uniform(0.05, 0.3, low.sum())
    return pts[rng.permutation(len(pts))]


def main(argv: list[str]) -> None:
    out = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parent.parent / "scenarios" / "scan-course.csv"
    pts = make_scan()
    with open(out, "w", encoding="utf-8", newline="\n") as handle:
        handle.write("x,y\n")
        for px, py in pts:
            handle.write(f"{px:.5f},{py:.5f}\n")
    print(f"{out}: {len(pts)} points")


if __name__ == "__main__":
    main(sys.argv)
