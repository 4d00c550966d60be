"""Tests of navreach.summary and of ``--json`` on info, validate and compute: the objects
parse, hold what the human output says, and have exactly the keys of docs/summaries.md."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner, Result

from navreach.cli import app
from navreach.store import read_result
from navreach.summary import SUMMARY_VERSION, result_summary, scenario_summary, stop_kind

from clicheck import assert_error, assert_usage_error
from texts import SCENARIOS, SLIDER_YAML, TINY_YAML

runner = CliRunner()
DOC = Path(__file__).resolve().parent.parent / "docs" / "summaries.md"


def invoke(*args: Any) -> Result:
    return runner.invoke(app, [str(a) for a in args])


def objects(result: Result) -> list[dict[str, Any]]:
    """The JSON Lines of standard output, each parsed."""
    assert result.exit_code == 0, (result.stdout, result.stderr)
    return [json.loads(line) for line in result.stdout.splitlines()]


def documented(section: str) -> set[str]:
    """The keys of the first table under the heading that starts with *section*."""
    text = DOC.read_text(encoding="utf-8")
    body = text.split(f"## {section}", 1)[1].split("\n## ", 1)[0]
    keys: set[str] = set()
    for line in body.splitlines():
        cell = line.split("|")[1] if line.startswith("| `") else ""
        keys.update(re.findall(r"`([A-Za-z_][A-Za-z_0-9]*)`", cell))
    return keys


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("summary")
    tiny = folder / "tiny.yaml"
    tiny.write_text(TINY_YAML + "start: {x: -0.5, xdot: 0.3}\n", encoding="utf-8")
    slider = folder / "slider.yaml"
    slider.write_text(SLIDER_YAML.replace("max_steps: 3", "max_steps: 6"), encoding="utf-8")
    return {"tiny": tiny, "slider": slider, "folder": folder}


def test_validate_json(files: dict[str, Path]) -> None:
    tiny, slider = objects(invoke("validate", "--json", files["tiny"], files["slider"]))
    assert tiny["summary"] == "scenario" and tiny["summary_version"] == SUMMARY_VERSION
    assert (tiny["name"], tiny["kind"], tiny["sets"], tiny["max_steps"]) == ("tiny", "hopper", "nominal", 3)
    assert tiny["file"] == str(files["tiny"]) and tiny["start"] == [-0.5, 0.3] and tiny["state"] == ["x", "xdot"]
    assert tiny["units"] == ["m", "m/s"] and tiny["controls"] == ["u"] and tiny["obstacles"] is None and tiny["warnings"] == []
    assert (slider["kind"], slider["max_steps"], slider["start"]) == ("affine", 6, None)
    assert set(tiny) == documented("`validate --json`")


def test_validate_json_of_a_robust_scenario_and_a_course() -> None:
    robust, course = objects(invoke("validate", "--json", SCENARIOS / "gap-robust.yaml", SCENARIOS / "course-gap-hurdle.yaml"))
    assert robust["sets"] == "robust" and course["sets"] == "course" and course["obstacles"] == ["gap", "hurdle"]


def test_validate_json_stops_at_an_error_in_one_line(files: dict[str, Path], tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(TINY_YAML.replace("max_steps: 3", "max_steps: 0"), encoding="utf-8")
    assert_error(invoke("validate", "--json", bad), f"{bad}: ", "max_steps")


def test_compute_json_matches_the_file_written(files: dict[str, Path], tmp_path: Path) -> None:
    target = tmp_path / "tiny.h5"
    (data,) = objects(invoke("compute", "--json", files["tiny"], "-o", target))
    assert data["summary"] == "result" and data["file"] == str(target)
    result = read_result(target)
    assert data["K"] == result.sets.K == 3 and data["stop"] == "max-steps" and data["repeats"] is None
    assert [row["k"] for row in data["steps"]] == list(range(4))
    assert [row["R_measure"] for row in data["steps"]] == [float(R.volume()) for R in result.R]
    assert [row["P_pieces"] for row in data["steps"]] == [len(P) for P in result.P]
    assert data["scenario"]["sha256"] == result.scenario.sha256 and data["arithmetic"] == "float"
    assert set(data) == documented("`compute --json`") - {"stages", "heights"}
    assert set(data["steps"][0]) == {"k", "R_pieces", "R_measure", "P_pieces", "P_measure", "P_vertices"}


def test_compute_json_of_several_files_and_a_fixed_point(files: dict[str, Path], tmp_path: Path) -> None:
    tiny, slider = objects(invoke("compute", "--json", files["tiny"], files["slider"], "-o", tmp_path))
    assert (tiny["scenario"]["name"], slider["scenario"]["name"]) == ("tiny", "slider")
    assert slider["stop"] == "repeat" and slider["repeats"] == 2 and slider["K"] == 3


def test_info_json(files: dict[str, Path], tmp_path: Path) -> None:
    target = tmp_path / "tiny.h5"
    assert invoke("compute", "-q", files["tiny"], "-o", target).exit_code == 0
    (data,) = objects(invoke("info", target, "--json"))
    assert data["summary"] == "info" and data["file"] == str(target)
    verified = data["verified"]
    assert verified["digest"] is not None and len(verified["digest"]) == 64 and verified["groups"] > 1 and verified["datasets"] > 1
    assert set(data) == documented("`compute --json`") - {"stages", "heights"} | documented("`info --json`")
    (computed,) = objects(invoke("compute", "--json", files["tiny"], "-o", tmp_path / "again.h5"))
    assert data["steps"] == computed["steps"]  # the same summary, read back


def test_the_robust_rows_and_the_course_stages(result_of: Any) -> None:
    robust = result_of((SCENARIOS / "gap-robust.yaml").read_text(encoding="utf-8").replace("max_steps: 20", "max_steps: 3"), "float")
    data = result_summary(robust)
    assert data["sets"] == "robust" and data["file"] is None and "E_measure" in data["steps"][1]
    assert data["steps"][1]["E_measure"] == float(robust.targets[1].volume())


def test_a_course_summary_has_stages(tmp_path: Path) -> None:
    (data,) = objects(invoke("compute", "--json", SCENARIOS / "course-gap-hurdle.yaml", "--max-steps", "2", "-o", tmp_path / "c.h5"))
    assert data["sets"] == "course" and "steps" not in data
    assert [s["name"] for s in data["stages"]] == ["gap", "hurdle"]
    assert set(data["stages"][0]) == {"index", "name", "direction", "leap_measure", "avoid_measure", "deadlock_measure", "deadlock_pieces", "steps"}
    assert set(data) == documented("`compute --json`") - {"steps", "heights"}


def test_a_heights_summary_has_heights(tmp_path: Path) -> None:
    (data,) = objects(invoke("compute", "--json", SCENARIOS / "hurdle-high.yaml", "--max-steps", "2", "-o", tmp_path / "h.h5"))
    assert data["sets"] == "heights" and "steps" not in data and "stages" not in data
    assert [(h["index"], h["height"], h["next_heights"]) for h in data["heights"]] == [(0, 0.65, [0.65, 0.85]), (1, 0.85, [0.65, 0.85])]
    assert set(data["heights"][0]) == {"index", "height", "next_heights", "won_measure", "steps"}
    assert [row["k"] for row in data["heights"][1]["steps"]] == [0, 1, 2]
    assert set(data) == documented("`compute --json`") - {"steps", "stages"}
    (checked,) = objects(invoke("validate", "--json", SCENARIOS / "hurdle-high.yaml"))
    assert checked["sets"] == "heights"


def test_compute_json_refuses_stdout_as_the_result(files: dict[str, Path]) -> None:
    assert_usage_error(invoke("compute", "--json", files["tiny"], "-o", "-"), "--json")


def test_stop_kind_and_scenario_summary_of_the_library(result_of: Any) -> None:
    from navreach.scenario import parse_scenario

    assert stop_kind(result_of(TINY_YAML, "float")) == "max-steps"
    assert stop_kind(result_of(SLIDER_YAML.replace("max_steps: 3", "max_steps: 6"), "float")) == "repeat"
    assert scenario_summary(parse_scenario(TINY_YAML))["file"] == "<string>"
