"""Tests of navreach.export and ``navreach export``: the sets as JSON, CSV and GeoJSON.

Every file is read back with a plain reader (``json``, ``csv``) and each polygon is
checked against the piece it names: the same area (shoelace) as ``piece.volume()``, its
vertices inside the piece and counter-clockwise, and every piece of every set present
once.
"""

from __future__ import annotations

import csv
import io
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner, Result

from navreach import FLOAT, compute_reach, load_scenario, parse_scenario, write_result
from navreach.cli import app
from navreach.errors import NavreachError, OptionError
from navreach.export import CSV_COLUMNS, EXPORT_FORMAT, GEOJSON_NOTE, export_sets, exported_pieces, format_sets
from navreach.result import ReachResult

from clicheck import assert_error, assert_usage_error
from texts import CUBE_YAML, SCENARIOS, SLIDER_YAML, TINY_YAML

#: Areas agree to rounding: both are the shoelace formula on the same doubles.
AREA_REL = 1e-12

runner = CliRunner()


@pytest.fixture(scope="module")
def tiny() -> ReachResult:
    return compute_reach(parse_scenario(TINY_YAML))


@pytest.fixture(scope="module")
def tiny_exact() -> ReachResult:
    return compute_reach(parse_scenario(TINY_YAML), "exact")


@pytest.fixture(scope="module")
def slider() -> ReachResult:
    return compute_reach(parse_scenario(SLIDER_YAML))


@pytest.fixture(scope="module")
def robust() -> ReachResult:
    """gap-robust's robust sets C_0 .. C_4 and E_0 .. E_4."""
    return compute_reach(load_scenario(SCENARIOS / "gap-robust.yaml"), max_steps=4)


@pytest.fixture(scope="module")
def results(tiny: ReachResult, tiny_exact: ReachResult, slider: ReachResult, robust: ReachResult) -> dict[str, ReachResult]:
    return {"tiny": tiny, "tiny-exact": tiny_exact, "slider": slider, "robust": robust}


NAMES = ["tiny", "tiny-exact", "slider", "robust"]


def _source(result: ReachResult, name: str, k: int | None) -> list[Any]:
    """The pieces of the set that an exported polygon names."""
    pb = result.problem
    if name in ("D", "G", "O"):
        assert k is None
        return {"D": [pb.domain], "G": pb.goal.pieces, "O": pb.obstacle.pieces}[name]
    assert isinstance(k, int) and 0 <= k <= result.sets.K
    if name in ("R", "C"):
        assert (name == "C") == result.robust
        return result.R[k].pieces
    if name == "E":
        assert result.robust
        return result.targets[k].pieces
    assert name == "P"
    return result.P[k].pieces


def _expected_keys(result: ReachResult) -> list[tuple[str, int | None, int]]:
    pb = result.problem
    keys: list[tuple[str, int | None, int]] = [("D", None, 0)]
    keys += [("G", None, i) for i in range(len(pb.goal))] + [("O", None, i) for i in range(len(pb.obstacle))]
    families = [("C", result.R), ("E", result.targets)] if result.robust else [("R", result.R)]
    for name, sets in [*families, ("P", result.P)]:
        keys += [(name, k, i) for k, union in enumerate(sets) for i in range(len(union))]
    return keys


def _shoelace(V: np.ndarray) -> float:
    """Signed area: positive for counter-clockwise vertices."""
    x, y = V[:, 0], V[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0


def _check_polygons(result: ReachResult, polygons: dict[tuple[str, int | None, int], np.ndarray]) -> None:
    """Each polygon is its piece: the same area, counter-clockwise, vertices inside."""
    assert list(polygons) == _expected_keys(result)
    for (name, k, index), V in polygons.items():
        piece = _source(result, name, k)[index]
        area = _shoelace(V)
        assert area > 0, (name, k, index)  # counter-clockwise
        assert area == pytest.approx(piece.volume(), rel=AREA_REL), (name, k, index)
        # An exact piece's vertices are written as the nearest doubles: within the float
        # mode's containment tolerance of the piece.
        assert np.all(piece.to(FLOAT).contains_points(V)), (name, k, index)
        assert len(V) == len(piece.vertices)


@pytest.mark.parametrize("name", NAMES)
def test_json_reads_back_as_the_sets(results: dict[str, ReachResult], name: str, tmp_path: Path) -> None:
    result = results[name]
    target = tmp_path / "sets.json"
    count = export_sets(result, target, "json")
    data = json.loads(target.read_text(encoding="utf-8"))
    sc = result.scenario
    assert {key: data[key] for key in ("format", "scenario", "scenario_sha256", "arithmetic", "robust", "K", "state_names", "units")} == {
        "format": EXPORT_FORMAT,
        "scenario": sc.name,
        "scenario_sha256": sc.sha256,
        "arithmetic": result.arithmetic,
        "robust": result.robust,
        "K": result.sets.K,
        "state_names": list(sc.state_names),
        "units": list(sc.units),
    }
    assert count == len(data["sets"])
    polygons = {}
    for entry in data["sets"]:
        assert set(entry) == {"set", "k", "piece", "vertices", "A", "b"}
        V, A, b = np.array(entry["vertices"]), np.array(entry["A"]), np.array(entry["b"])
        # The halfspaces hold the vertices, each facet through at least two of them.
        slack = b[:, None] - A @ V.T
        assert slack.min() > -1e-9 and np.all((np.abs(slack) < 1e-9).sum(axis=1) >= 2)
        polygons[(entry["set"], entry["k"], entry["piece"])] = V
    _check_polygons(result, polygons)


@pytest.mark.parametrize("name", NAMES)
def test_csv_reads_back_as_the_sets(results: dict[str, ReachResult], name: str, tmp_path: Path) -> None:
    result = results[name]
    target = tmp_path / "sets.csv"
    export_sets(result, target, "csv")
    with open(target, newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    x, y = result.scenario.state_names
    assert list(rows[0]) == [*CSV_COLUMNS, x, y]
    vertices: dict[tuple[str, int | None, int], list[tuple[int, float, float]]] = defaultdict(list)
    for row in rows:
        key = (row["set"], int(row["k"]) if row["k"] else None, int(row["piece"]))
        vertices[key].append((int(row["vertex"]), float(row[x]), float(row[y])))
    polygons = {}
    for key, points in vertices.items():
        assert [p[0] for p in points] == list(range(len(points)))  # in ring order, from 0
        polygons[key] = np.array([p[1:] for p in points])
    _check_polygons(result, polygons)


@pytest.mark.parametrize("name", NAMES)
def test_geojson_is_a_feature_collection_of_the_sets(results: dict[str, ReachResult], name: str, tmp_path: Path) -> None:
    result = results[name]
    target = tmp_path / "sets.geojson"
    export_sets(result, target, "geojson")
    data = json.loads(target.read_text(encoding="utf-8"))
    assert data["type"] == "FeatureCollection"
    meta = data["navreach"]
    assert meta["format"] == EXPORT_FORMAT and meta["scenario_sha256"] == result.scenario.sha256 and meta["note"] == GEOJSON_NOTE
    assert meta["state_names"] == list(result.scenario.state_names)
    polygons = {}
    for feature in data["features"]:
        assert feature["type"] == "Feature" and set(feature["properties"]) == {"set", "k", "piece"}
        geometry = feature["geometry"]
        assert geometry["type"] == "Polygon" and len(geometry["coordinates"]) == 1  # an exterior ring, no holes
        (ring,) = geometry["coordinates"]
        assert len(ring) >= 4 and ring[0] == ring[-1]  # closed
        props = feature["properties"]
        polygons[(props["set"], props["k"], props["piece"])] = np.array(ring[:-1])
    _check_polygons(result, polygons)


def test_robust_sets_are_named_C_E_and_P(robust: ReachResult) -> None:
    names = {(p.set, p.k) for p in exported_pieces(robust)}
    assert {n for n, _ in names} == {"D", "G", "O", "C", "E", "P"}
    assert ("C", 0) in names and ("E", robust.sets.K) in names
    # E_k = C_k (-) W lies inside C_k.
    for p in exported_pieces(robust):
        if p.set == "E":
            assert np.all(robust.R[p.k].contains_points(p.vertices))


def test_json_in_any_dimension_and_polygons_only_in_the_plane(tmp_path: Path) -> None:
    cube = compute_reach(parse_scenario(CUBE_YAML))
    data = json.loads(format_sets(cube, "json"))
    assert data["state_names"] == ["q1", "q2", "q3"]
    for entry in data["sets"]:
        V = np.array(entry["vertices"])
        assert V.shape[1] == 3
        assert np.all(_source(cube, entry["set"], entry["k"])[entry["piece"]].contains_points(V))
    for fmt in ("csv", "geojson"):
        with pytest.raises(NavreachError) as info:
            export_sets(cube, tmp_path / f"cube.{fmt}", fmt)
        message = str(info.value)
        assert f"the {fmt} export draws polygons and needs a planar state (2 components); scenario 'cube' has 3" in message
        assert "\n" not in message
    with pytest.raises(OptionError, match="unknown export format 'xml'; expected one of: json, csv, geojson"):
        export_sets(cube, tmp_path / "cube.xml", "xml")
    assert list(tmp_path.iterdir()) == []


def test_the_same_result_gives_the_same_bytes(tiny: ReachResult, tmp_path: Path) -> None:
    for fmt in ("json", "csv", "geojson"):
        first, second = tmp_path / f"a.{fmt}", tmp_path / f"b.{fmt}"
        export_sets(tiny, first, fmt)
        export_sets(tiny, second, fmt)
        assert first.read_bytes() == second.read_bytes() == format_sets(tiny, fmt).encode("utf-8")
        assert b"-0.0," not in first.read_bytes()  # no minus zeros


def test_a_state_name_that_is_a_column_is_refused() -> None:
    text = SLIDER_YAML + "state_names: [k, v]\n"
    result = compute_reach(parse_scenario(text), max_steps=1)
    with pytest.raises(NavreachError, match="cannot write csv: the state component 'k' has the name of a column"):
        format_sets(result, "csv")
    assert json.loads(format_sets(result, "json"))["state_names"] == ["k", "v"]


def test_a_failed_export_writes_nothing(tiny: ReachResult, tmp_path: Path) -> None:
    target = tmp_path / "sets.json"
    target.write_text("old", encoding="utf-8")
    (tmp_path / "file").write_text("x", encoding="utf-8")
    with pytest.raises(NavreachError, match="is a file, not a folder"):
        export_sets(tiny, tmp_path / "file" / "sets.json", "json")
    (tmp_path / "file").unlink()
    cube = compute_reach(parse_scenario(CUBE_YAML))
    with pytest.raises(NavreachError):
        export_sets(cube, target, "csv")
    assert target.read_text(encoding="utf-8") == "old" and [p.name for p in tmp_path.iterdir()] == ["sets.json"]


# --------------------------------------------------------------------------------------
# navreach export


def _invoke(*args: Any) -> Result:
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def tiny_file(tiny: ReachResult, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("result") / "tiny.h5"
    write_result(tiny, path)
    return path


def test_cli_export_writes_each_format(tiny_file: Path, tiny: ReachResult, tmp_path: Path) -> None:
    count = len(exported_pieces(tiny))
    for fmt in ("json", "csv", "geojson"):
        target = tmp_path / f"sets.{fmt}"
        result = _invoke("export", tiny_file, "--format", fmt, "-o", target)
        assert result.exit_code == 0, (result.stdout, result.stderr)
        assert result.stdout.strip() == f"tiny: {tiny_file} -> {target} ({fmt}, {count} pieces)"
        assert target.read_text(encoding="utf-8") == format_sets(tiny, fmt)


def test_cli_export_infers_the_format_and_the_file(tiny_file: Path, tiny: ReachResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "sets.GeoJSON"
    assert _invoke("export", tiny_file, "-o", target).exit_code == 0
    assert target.read_text(encoding="utf-8") == format_sets(tiny, "geojson")
    monkeypatch.chdir(tmp_path)
    assert _invoke("export", tiny_file).exit_code == 0
    assert (tmp_path / "tiny.json").read_text(encoding="utf-8") == format_sets(tiny, "json")
    assert _invoke("export", tiny_file, "--format", "csv").exit_code == 0
    assert (tmp_path / "tiny.csv").read_text(encoding="utf-8") == format_sets(tiny, "csv")


def test_cli_export_to_standard_output(tiny_file: Path, tiny: ReachResult) -> None:
    result = _invoke("export", tiny_file, "-o", "-", "--format", "csv")
    assert result.exit_code == 0, result.stderr
    assert result.stdout == format_sets(tiny, "csv") and result.stderr == ""
    rows = list(csv.reader(io.StringIO(result.stdout)))
    assert rows[0] == ["set", "k", "piece", "vertex", "x", "xdot"]
    result = _invoke("export", tiny_file, "-o", "-")  # json by default
    assert result.exit_code == 0 and json.loads(result.stdout)["scenario"] == "tiny"


def test_cli_export_errors(tiny_file: Path, tmp_path: Path) -> None:
    assert_usage_error(_invoke("export", tiny_file, "-o", tmp_path / "sets.txt"), "--format", "cannot tell the format of", "give --format json, csv or geojson")
    assert_usage_error(_invoke("export", tiny_file, "--format", "xml"), "--format", "'xml' is not one of")
    fake = tmp_path / "fake.h5"
    fake.write_text("not a result", encoding="utf-8")
    assert_error(_invoke("export", fake, "-o", tmp_path / "a.json"), f"{fake}: not an HDF5 file")
    assert_error(_invoke("export", tiny_file, "-o", tiny_file, "--format", "json"), "refusing to write over an input of this command")
    (tmp_path / "no").write_text("x", encoding="utf-8")
    assert_error(_invoke("export", tiny_file, "-o", tmp_path / "no" / "a.json"), f"{tmp_path / 'no'} is a file, not a folder")
    (tmp_path / "no").unlink()
    cube = tmp_path / "cube.h5"
    write_result(compute_reach(parse_scenario(CUBE_YAML)), cube)
    assert_error(_invoke("export", cube, "-o", tmp_path / "cube.geojson"), "needs a planar state (2 components); scenario 'cube' has 3; json works in any dimension")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cube.h5", "fake.h5"]


# --------------------------------------------------------------------------------------
# Obstacle courses: every stage's sets, with the stage


def _shoelace(V: np.ndarray) -> float:
    x, y = V[:, 0], V[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def test_a_course_exports_every_stage_set_with_its_stage(tmp_path: Path, course_of) -> None:
    from navreach.export import COURSE_CSV_COLUMNS

    from texts import bundled

    course = course_of(bundled("course-gap-hurdle"), "float")
    data = json.loads(format_sets(course, "json"))
    assert data["K"] == course.sets.K and [s["obstacle"] for s in data["stages"]] == ["gap", "hurdle"]
    assert data["sets"][0]["set"] == "D" and data["sets"][0]["stage"] is None
    by_key: dict[tuple[str, int | None, int | None], list[dict]] = defaultdict(list)
    for entry in data["sets"]:
        assert list(entry)[:3] == ["set", "stage", "k"]
        by_key[(entry["set"], entry["stage"], entry["k"])].append(entry)
    for stage in course.stages:
        s = stage.index
        named = {"G": stage.goal, "O": stage.obstacle, "B": stage.back, "A": stage.avoid, "L": stage.leap, "DL": stage.deadlock}
        named |= {f"R{k}": Rk for k, Rk in enumerate(stage.R)} | {f"P{k}": Pk for k, Pk in enumerate(stage.P)}
        for name, union in named.items():
            family, k = (name[0], int(name[1:])) if name[0] in "RP" and name[1:].isdigit() else (name, None)
            entries = by_key.get((family, s, k), [])
            assert len(entries) == len(union.pieces), (name, s)
            # The polygons hold the areas of the sets (counter-clockwise, so positive).
            area = sum(_shoelace(np.array(e["vertices"])) for e in entries)
            assert area == pytest.approx(union.volume(), abs=1e-9), (name, s)
    assert sum(len(v) for v in by_key.values()) == len(exported_pieces(course))
    assert by_key[("DL", 0, None)] and not by_key.get(("DL", 1, None))
    rows = list(csv.reader(io.StringIO(format_sets(course, "csv"))))
    assert rows[0] == [*COURSE_CSV_COLUMNS, "x", "xdot"] and rows[1][:3] == ["D", "", ""]
    assert {(r[0], r[1]) for r in rows[1:]} >= {("DL", "0"), ("R", "1"), ("L", "1"), ("B", "1")}
    geo = json.loads(format_sets(course, "geojson"))
    assert geo["features"][1]["properties"]["stage"] == 0 and geo["navreach"]["stages"][1]["obstacle"] == "hurdle"
    # The command writes it too.
    h5 = tmp_path / "course.h5"
    write_result(course, h5)
    done = runner.invoke(app, ["export", str(h5), "-o", str(tmp_path / "course.geojson")])
    assert done.exit_code == 0, done.stderr
    assert json.loads((tmp_path / "course.geojson").read_text(encoding="utf-8")) == geo


def test_one_obstacle_exports_have_no_stage(tiny: ReachResult) -> None:
    data = json.loads(format_sets(tiny, "json"))
    assert "stages" not in data and all("stage" not in entry for entry in data["sets"])
    assert format_sets(tiny, "csv").splitlines()[0] == ",".join([*CSV_COLUMNS, "x", "xdot"])


# --------------------------------------------------------------------------------------
# Apex-height modes: every height's sets, with the height


def test_height_modes_export_every_height_set_with_its_height(tmp_path: Path, hurdle_high, hurdle_high_h5: Path) -> None:
    from navreach.export import HEIGHT_CSV_COLUMNS

    data = json.loads(format_sets(hurdle_high, "json"))
    assert data["K"] == hurdle_high.sets.K and "stages" not in data
    assert data["heights"] == [{"height": 0.65, "next_heights": [0.65, 0.85]}, {"height": 0.85, "next_heights": [0.65, 0.85]}]
    assert data["sets"][0]["set"] == "D" and data["sets"][0]["height"] is None
    by_key: dict[tuple[str, float | None, int | None], list[dict]] = defaultdict(list)
    for entry in data["sets"]:
        assert list(entry)[:3] == ["set", "height", "k"]
        by_key[(entry["set"], entry["height"], entry["k"])].append(entry)
    for mode in hurdle_high.modes:
        named = {("G", None): mode.goal, ("O", None): mode.obstacle}
        named |= {("R", k): Rk for k, Rk in enumerate(mode.R)} | {("P", k): Pk for k, Pk in enumerate(mode.P)}
        for (family, k), union in named.items():
            entries = by_key.get((family, mode.height, k), [])
            assert len(entries) == len(union.pieces), (family, k, mode.height)
            area = sum(_shoelace(np.array(e["vertices"])) for e in entries)
            assert area == pytest.approx(union.volume(), abs=1e-9), (family, k, mode.height)
    assert sum(len(v) for v in by_key.values()) == len(exported_pieces(hurdle_high))
    rows = list(csv.reader(io.StringIO(format_sets(hurdle_high, "csv"))))
    assert rows[0] == [*HEIGHT_CSV_COLUMNS, "x", "xdot"] and rows[1][:3] == ["D", "", ""]
    assert {(r[0], r[1]) for r in rows[1:]} >= {("G", "0.65"), ("P", "0.85"), ("O", "0.85")}
    geo = json.loads(format_sets(hurdle_high, "geojson"))
    assert geo["features"][1]["properties"]["height"] == 0.65 and geo["navreach"]["heights"][1]["height"] == 0.85
    done = runner.invoke(app, ["export", str(hurdle_high_h5), "-o", str(tmp_path / "hh.geojson")])
    assert done.exit_code == 0, done.stderr
    assert json.loads((tmp_path / "hh.geojson").read_text(encoding="utf-8")) == geo


# --------------------------------------------------------------------------------------
# Courses with apex heights: every set of every (stage, height), with both


def test_a_course_with_apex_heights_exports_every_mode_set_with_its_stage_and_height(tmp_path: Path, course_high, course_high_h5: Path) -> None:
    from navreach.export import COURSE_HEIGHT_CSV_COLUMNS

    data = json.loads(format_sets(course_high, "json"))
    assert data["K"] == course_high.sets.K and [s["obstacle"] for s in data["stages"]] == ["gap", "hurdle"]
    assert data["heights"] == [{"height": 0.65, "next_heights": [0.65, 0.85]}, {"height": 0.85, "next_heights": [0.65, 0.85]}]
    assert data["sets"][0]["set"] == "D" and data["sets"][0]["stage"] is None and data["sets"][0]["height"] is None
    by_key: dict[tuple[str, int | None, float | None, int | None], list[dict]] = defaultdict(list)
    for entry in data["sets"]:
        assert list(entry)[:4] == ["set", "stage", "height", "k"]
        by_key[(entry["set"], entry["stage"], entry["height"], entry["k"])].append(entry)
    # Every set of every mode, read from the result's own problem and sets (not the export's view).
    for s, row in enumerate(course_high.sets.stages):
        for h, mode in enumerate(row):
            y = course_high.heights[h]
            stage = course_high.problem.courses[h].stages[s]
            named = {("G", None): stage.goal, ("O", None): stage.obstacle, ("B", None): stage.back, ("A", None): stage.avoid, ("L", None): stage.leap}
            named |= {("DL", None): mode.deadlock} | {("R", k): Rk for k, Rk in enumerate(mode.R)} | {("P", k): Pk for k, Pk in enumerate(mode.P)}
            for (family, k), union in named.items():
                entries = by_key.get((family, s, y, k), [])
                assert len(entries) == len(union.pieces), (family, k, s, y)
                area = sum(_shoelace(np.array(e["vertices"])) for e in entries)
                assert area == pytest.approx(union.volume(), abs=1e-9), (family, k, s, y)
    assert sum(len(v) for v in by_key.values()) == len(exported_pieces(course_high))
    assert by_key[("DL", 0, 0.65, None)] and by_key[("DL", 0, 0.85, None)] and not by_key.get(("DL", 1, 0.85, None))
    rows = list(csv.reader(io.StringIO(format_sets(course_high, "csv"))))
    assert rows[0] == [*COURSE_HEIGHT_CSV_COLUMNS, "x", "xdot"] and rows[1][:4] == ["D", "", "", ""]
    assert {(r[0], r[1], r[2]) for r in rows[1:]} >= {("DL", "0", "0.65"), ("R", "1", "0.85"), ("L", "1", "0.65"), ("B", "1", "0.85")}
    geo = json.loads(format_sets(course_high, "geojson"))
    assert geo["features"][1]["properties"] == {"set": "G", "stage": 0, "height": 0.65, "k": None, "piece": 0}
    assert geo["navreach"]["stages"][1]["obstacle"] == "hurdle" and geo["navreach"]["heights"][1]["height"] == 0.85
    for suffix in ("json", "csv", "geojson"):
        target = tmp_path / f"ch.{suffix}"
        done = runner.invoke(app, ["export", str(course_high_h5), "-o", str(target)])
        assert done.exit_code == 0, done.stderr
        assert target.read_text(encoding="utf-8") == format_sets(course_high, suffix), suffix


def test_a_robust_course_with_apex_heights_exports_C_E_and_P_per_mode(course_heights_of) -> None:
    from conftest import COURSE_HIGH_YAML

    robust = course_heights_of(COURSE_HIGH_YAML + "disturbance: {x: [-0.005, 0.005], xdot: [-0.005, 0.005]}\n", "float", 2)
    data = json.loads(format_sets(robust, "json"))
    assert data["robust"] is True
    families = {(entry["set"], entry["stage"], entry["height"]) for entry in data["sets"]}
    assert {"C", "E", "P"} <= {name for name, _, _ in families} and "R" not in {name for name, _, _ in families}
    for s, row in enumerate(robust.sets.stages):
        for h, mode in enumerate(row):
            y = robust.heights[h]
            for family, sets in (("C", mode.R), ("E", mode.E)):
                for k, union in enumerate(sets):
                    entries = [e for e in data["sets"] if (e["set"], e["stage"], e["height"], e["k"]) == (family, s, y, k)]
                    assert len(entries) == len(union.pieces), (family, s, y, k)
