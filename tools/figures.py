"""`make figures`: the funnel and sagittal figures of every bundled scenario.

For each scenario file given, through the ``navreach`` command line:

1. ``navreach compute SCENARIO -o OUT/<stem>.h5``;
2. for a scenario with a documented ``start``, ``navreach simulate`` from it with the
   ``navreach`` and the ``max-accel`` policy, into ``OUT/<stem>-<policy>.json``;
3. ``navreach plot OUT/<stem>.h5 -o OUT/<stem>.png --run ...``: both figures side by side
   for a hopper scenario, the funnel alone for an affine one (it has no sagittal plane).

Usage: ``python tools/figures.py OUT scenarios/*.yaml``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from navreach import load_scenario

POLICIES = ("navreach", "max-accel")


def navreach(*args: object) -> None:
    """Run ``navreach ARGS`` with this interpreter; stop on failure."""
    command = [sys.executable, "-m", "navreach.cli", *(str(a) for a in args)]
    done = subprocess.run(command, stdout=subprocess.PIPE, text=True)
    if done.returncode != 0:
        sys.stdout.write(done.stdout)
        raise SystemExit(f"figures: failed: navreach {' '.join(str(a) for a in args)}")


def main(out: Path, scenarios: list[Path]) -> None:
    out.mkdir(exist_ok=True)
    for path in scenarios:
        scenario = load_scenario(path)
        result = out / f"{path.stem}.h5"
        navreach("compute", path, "-o", result, "-q")
        runs: list[object] = []
        if scenario.start is not None:
            start = ",".join(repr(float(v)) for v in scenario.start)
            for policy in POLICIES:
                run = out / f"{path.stem}-{policy}.json"
                navreach("simulate", result, f"--start={start}", "--policy", policy, "-o", run)
                runs += ["--run", run]
        kind = "both" if scenario.hopper is not None else "funnel"
        figure = out / f"{path.stem}.png"
        navreach("plot", result, "-o", figure, "--kind", kind, *runs)
        print(f"{path} -> {figure}")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        raise SystemExit("usage: python tools/figures.py OUT SCENARIO.yaml...")
    main(Path(sys.argv[1]), [Path(p) for p in sys.argv[2:]])
