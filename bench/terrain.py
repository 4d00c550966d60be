"""`make bench`: obstacles from terrain on a scan of 10^6 points.

The points are the surface of the bundled scan's terrain (``tools/make_scan.py``: a gap,
a step up onto a ledge, a hurdle on it, 7.5 m in all) with 5 mm of noise, a million of
them.  Timed, as CPU-time medians: detection (the points to a height profile, then the
features and their segments) against the goal of 1 s; and, for scale, reading the same
points from a CSV file.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tools"))

import make_scan  # noqa: E402
from navreach.terrain import ScanRule, detect_features, profile_from_points, read_scan, stride_length  # noqa: E402

POINTS = 10**6
GOAL = 1.0


def _cpu(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        times.append(time.process_time() - t0)
    return statistics.median(times), out


def main() -> int:
    rng = np.random.default_rng(1)
    x = rng.uniform(*make_scan.X_RANGE, POINTS + POINTS // 10)
    x = x[~((x > 1.0) & (x < 1.3))][:POINTS]  # no returns over the gap
    pts = np.column_stack([x, make_scan.surface(x) + rng.normal(0.0, make_scan.NOISE, len(x))])
    ground_run = stride_length(0.65, 0.32, 0.2, 9.81, 1.5)

    def detect():
        return detect_features(profile_from_points(pts, ScanRule()), 0.32, 0.65, ground_run)

    t_detect, found = _cpu(detect, 5)
    names = ", ".join(f.name for f in found.features)
    print(f"\nobstacles from terrain, {len(pts):,} points (CPU medians)")
    print(f"  detection (profile + features): {t_detect * 1e3:8.1f} ms   goal {GOAL * 1e3:.0f} ms   {'ok' if t_detect < GOAL else 'MISSED'}   features: {names}")
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "scan.csv"
        np.savetxt(path, pts, delimiter=",", header="x,y", comments="", fmt="%.5f")
        t_read, _ = _cpu(lambda: read_scan(path), 3)
    print(f"  reading the CSV (for scale):    {t_read * 1e3:8.1f} ms")
    return 0 if t_detect < GOAL else 1


if __name__ == "__main__":
    sys.exit(main())
