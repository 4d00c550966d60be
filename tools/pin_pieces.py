"""Pin the piece counts and areas of every bundled scenario (the regression fixture).

For each ``scenarios/*.yaml`` and both arithmetic modes, writes the number of pieces and
the area of every set per k (R and P, and E for a robust scenario), and of G and O, to
``tests/fixtures/bundled-pieces.json``, as ``[pieces, area]`` per k under the key
``scenario/mode/family``.  An obstacle course has the families of each stage s under
``scenario/mode/s<s>/family``: R and P per k, and its goal G, avoid set A, leap set L and
deadlock set DL.  ``tests/test_bundled.py`` fails when a count grows or an area moves:
the counts are what keeps the firmware tables small.

Rerun it only after a change that makes counts smaller (and say so in the commit):
``python tools/pin_pieces.py``, or ``python tools/pin_pieces.py NAME ...`` to pin only
those scenarios (file stems) and keep the others' pins as they are.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from navreach import compute_reach, load_scenario

ROOT = Path(__file__).resolve().parent.parent
FIXTURE = ROOT / "tests" / "fixtures" / "bundled-pieces.json"


def _counts(sets) -> list:
    return [[len(U), U.volume()] for U in sets]


def _families(result) -> dict[str, list]:
    if getattr(result, "stages", None) is not None:
        out: dict[str, list] = {}
        for stage in result.stages:
            s = f"s{stage.index}"
            out[f"{s}/R"], out[f"{s}/P"] = _counts(stage.R), _counts(stage.P)
            for family, union in (("G", stage.goal), ("A", stage.avoid), ("L", stage.leap), ("DL", stage.deadlock)):
                out[f"{s}/{family}"] = _counts([union])
        return out
    fams = {"R": result.R, "P": result.P}
    if result.sets.E is not None:
        fams["E"] = result.sets.E
    out = {f: _counts(seq) for f, seq in fams.items()}
    out["G"] = _counts([result.problem.goal])
    out["O"] = _counts([result.problem.obstacle])
    return out


def main(names: list[str]) -> int:
    paths = sorted((ROOT / "scenarios").glob("*.yaml"))
    unknown = set(names) - {p.stem for p in paths}
    if unknown:
        print(f"no bundled scenario {', '.join(sorted(unknown))}", file=sys.stderr)
        return 2
    old = json.loads(FIXTURE.read_text(encoding="utf-8")) if names else {}
    pins: dict[str, dict] = {}
    for path in paths:
        if names and path.stem not in names:
            continue
        scenario = load_scenario(path)
        if scenario.course is not None or scenario.heights is not None:
            continue  # courses and apex-height modes are checked in their own tests
        pins[path.stem] = {mode: _families(compute_reach(scenario, mode)) for mode in ("float", "exact")}
        print(path.stem, {f: sum(n for n, _ in seq) for f, seq in pins[path.stem]["float"].items()})
    fresh = {f"{name}/{mode}/{fam}": seq for name, modes in pins.items() for mode, fams in modes.items() for fam, seq in fams.items()}
    # The scenarios not pinned again keep their entries; the order is that of the file names.
    merged = {key: seq for key, seq in old.items() if key.split("/")[0] not in pins}
    merged.update(fresh)
    order = {p.stem: i for i, p in enumerate(paths)}
    keys = sorted(merged, key=lambda key: order.get(key.split("/")[0], len(order)))
    # One line per set family, keyed "scenario/mode/family", so that a diff shows which changed.
    lines = [f"  {json.dumps(key)}: {json.dumps(merged[key])}" for key in keys]
    FIXTURE.write_text("{\n" + ",\n".join(lines) + "\n}\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
