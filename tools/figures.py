"""`make figures`: the funnel and sagittal figures of every bundled scenario.

For each scenario file given, through the ``navreach`` command line:

1. ``navreach compute SCENARIO -o OUT/<stem>.h5``;
2. for a scenario with a documented ``start``, ``navreach simulate`` from it with the
   ``navreach`` and the ``max-accel`` policy, into ``OUT/<stem>-<policy>.json``;
3. ``navreach plot OUT/<stem>.h5 -o OUT/<stem>.png --run ...``: both figures side by side
   for a hopper scenario, the funnel alone for an affine one (it has no sagittal plane);
   for an obstacle course, a funnel per stage above the whole course in the sagittal
   plane (with the runs when ``navreach simulate`` can run the course).

A scenario with a ``disturbance`` key W (``scenarios/gap-robust.yaml``) gets robust sets in
step 1, and a comparison as well:

4. ``navreach compute SCENARIO --nominal -o OUT/<stem>-nominal.h5``, the nominal sets;
5. one ``navreach`` run on each result from the documented start under the same seeded
   uniform apex noise, as large as W allows (half-widths ``min(-lo, hi)`` of W's bounding
   box per component: W itself for a box symmetric about 0), into
   ``OUT/<stem>-nominal-noise.json`` and ``OUT/<stem>-noise.json``.  The seed is the
   first from 0 whose nominal run fails (ends anywhere but in G): the figure shows one
   such failure, not how often it happens.  The robust run from the same seed must
   reach G (the robust sets promise it), or the script stops;
6. ``navreach plot OUT/<stem>-nominal.h5 --compare OUT/<stem>.h5 -o OUT/<stem>-compare.png``
   with those runs: the nominal and the robust funnel side by side.

Usage: ``python tools/figures.py OUT scenarios/*.yaml``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from navreach import load_scenario, read_result, simulate, write_run

POLICIES = ("navreach", "max-accel")

#: Seeds tried, in order, for a nominal run that fails under the noise.
SEEDS = range(100)


def navreach(*args: object, optional: bool = False) -> bool:
    """Run ``navreach ARGS`` with this interpreter; stop on failure, or with *optional*
    say why it failed and return False (True when it succeeds)."""
    command = [sys.executable, "-m", "navreach.cli", *(str(a) for a in args)]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode == 0:
        return True
    if optional:
        print(f"figures: skipped: navreach {' '.join(str(a) for a in args[:2])}: {done.stderr.strip()}")
        return False
    sys.stdout.write(done.stdout + done.stderr)
    raise SystemExit(f"figures: failed: navreach {' '.join(str(a) for a in args)}")


def noisy_runs(nominal_file: Path, robust_file: Path, start: list[float], out: Path, stem: str) -> list[object]:
    """The two runs of step 5 (see the module docstring), as ``--run``/``--compare-run`` arguments."""
    nominal, robust = read_result(nominal_file), read_result(robust_file)
    W = robust.problem.disturbance
    assert W is not None
    V = np.asarray(W.vertices).astype(np.float64).reshape(-1, W.dim)
    noise = [float(v) for v in np.minimum(-V.min(axis=0), V.max(axis=0)).clip(min=0.0)]
    for seed in SEEDS:
        first = simulate(nominal, start, "navreach", noise=noise, seed=seed)
        if first.outcome != "goal":
            break
    else:
        raise SystemExit(f"figures: {stem}: the nominal run reaches G for every seed in {SEEDS}")
    second = simulate(robust, start, "navreach", noise=noise, seed=seed)
    if second.outcome != "goal":
        raise SystemExit(f"figures: {stem}: the robust run of seed {seed} ends with {second.outcome}, not in G")
    files = []
    for run, name in ((first, f"{stem}-nominal-noise"), (second, f"{stem}-noise")):
        path = out / f"{name}.json"
        write_run(run, path)  # the run records its noise and seed, which the legends show
        files.append(path)
    print(f"{stem}: seed {seed}: nominal run {first.outcome} after {first.strides}, robust run {second.outcome} after {second.strides}")
    return ["--run", files[0], "--compare-run", files[1]]


def main(out: Path, scenarios: list[Path]) -> None:
    out.mkdir(exist_ok=True)
    for path in scenarios:
        scenario = load_scenario(path)
        if scenario.heights is not None:
            print(f"{path}: skipped (figures of apex-height modes are not yet supported)")
            continue
        result = out / f"{path.stem}.h5"
        navreach("compute", path, "-o", result, "-q")
        runs: list[object] = []
        if scenario.start is not None:
            start = ",".join(repr(float(v)) for v in scenario.start)
            for policy in POLICIES:
                run = out / f"{path.stem}-{policy}.json"
                # A course is drawn without runs where simulate cannot run it yet.
                if navreach("simulate", result, f"--start={start}", "--policy", policy, "-o", run, optional=scenario.course is not None):
                    runs += ["--run", run]
        kind = "both" if scenario.hopper is not None else "funnel"
        figure = out / f"{path.stem}.png"
        navreach("plot", result, "-o", figure, "--kind", kind, *runs)
        print(f"{path} -> {figure}")
        if scenario.disturbance is not None:
            nominal = out / f"{path.stem}-nominal.h5"
            navreach("compute", path, "--nominal", "-o", nominal, "-q")
            noisy = noisy_runs(nominal, result, [float(v) for v in scenario.start], out, path.stem) if scenario.start is not None else []
            figure = out / f"{path.stem}-compare.png"
            navreach("plot", nominal, "--compare", result, "-o", figure, *noisy)
            print(f"{path} -> {figure}")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        raise SystemExit("usage: python tools/figures.py OUT SCENARIO.yaml...")
    main(Path(sys.argv[1]), [Path(p) for p in sys.argv[2:]])
