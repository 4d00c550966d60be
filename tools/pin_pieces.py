"""Pin the piece counts and areas of every bundled scenario (the regression fixture).

For each ``scenarios/*.yaml`` and both arithmetic modes, writes the number of pieces and
the area of every set per k (R and P, and E for a robust scenario), and of G and O, to
``tests/fixtures/bundled-pieces.json``, as ``[pieces, area]`` per k under the key
``scenario/mode/family``.  ``tests/test_bundled.py`` fails when a count
grows or an area moves: the counts are what keeps the firmware tables small.

Rerun it only after a change that makes counts smaller (and say so in the commit):
``python tools/pin_pieces.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

from navreach import compute_reach, load_scenario

ROOT = Path(__file__).resolve().parent.parent
FIXTURE = ROOT / "tests" / "fixtures" / "bundled-pieces.json"


def _families(result) -> dict[str, list]:
    fams = {"R": result.R, "P": result.P}
    if result.sets.E is not None:
        fams["E"] = result.sets.E
    out: dict[str, list] = {f: [[len(U), U.volume()] for U in seq] for f, seq in fams.items()}
    out["G"] = [[len(result.problem.goal), result.problem.goal.volume()]]
    out["O"] = [[len(result.problem.obstacle), result.problem.obstacle.volume()]]
    return out


def main() -> int:
    pins: dict[str, dict] = {}
    for path in sorted((ROOT / "scenarios").glob("*.yaml")):
        scenario = load_scenario(path)
        if scenario.course is not None or scenario.heights is not None:
            continue  # courses and apex-height modes are checked in their own tests
        pins[path.stem] = {mode: _families(compute_reach(scenario, mode)) for mode in ("float", "exact")}
        print(path.stem, {f: sum(n for n, _ in seq) for f, seq in pins[path.stem]["float"].items()})
    # One line per set family, keyed "scenario/mode/family", so that a diff shows which changed.
    lines = [
        f"  {json.dumps(f'{name}/{mode}/{fam}')}: {json.dumps(seq)}"
        for name, modes in pins.items()
        for mode, fams in modes.items()
        for fam, seq in fams.items()
    ]
    FIXTURE.write_text("{\n" + ",\n".join(lines) + "\n}\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
