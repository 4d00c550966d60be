"""Tests of navreach.pipeline and ``navreach run``: one command from scenario to figure."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from navreach.cli import app
from navreach.pipeline import baseline_policy
from navreach.scenario import parse_scenario
from navreach.store import read_result

from clicheck import assert_error
from texts import SCENARIOS, TINY_YAML

runner = CliRunner()


def test_run_writes_the_result_both_runs_and_the_figure(tmp_path: Path) -> None:
    from PIL import Image

    out = tmp_path / "made" / "here"  # made if missing
    done = runner.invoke(app, ["run", str(SCENARIOS / "gap.yaml"), "-o", str(out), "--dpi", "40"])
    assert done.exit_code == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["gap-max-accel.json", "gap-navreach.json", "gap.h5", "gap.png"]
    assert "navreach: goal after 5 strides" in done.stdout and "max-accel: obstacle after 4 strides" in done.stdout
    runs = {p: json.loads((out / f"gap-{p}.json").read_text()) for p in ("navreach", "max-accel")}
    assert runs["navreach"]["outcome"] == "goal" and runs["max-accel"]["outcome"] == "obstacle"
    assert runs["navreach"]["start"] == [-0.5, 0.3]
    assert read_result(out / "gap.h5").scenario.name == "gap"
    with Image.open(out / "gap.png") as image:
        assert image.size[0] > image.size[1] > 100  # the funnel and the sagittal panel side by side


def test_the_baseline_accelerates_toward_the_obstacle() -> None:
    assert baseline_policy(parse_scenario(TINY_YAML)) == "max-accel"
    backwards = TINY_YAML.replace("direction: 1", "direction: -1")
    assert baseline_policy(parse_scenario(backwards)) == "max-decel"


def test_run_needs_a_start(tmp_path: Path) -> None:
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY_YAML, encoding="utf-8")
    assert_error(runner.invoke(app, ["run", str(path), "-o", str(tmp_path / "out")]), f"{path}: start: navreach run needs the scenario's start state")
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_run_refuses_to_write_over_its_scenario(tmp_path: Path) -> None:
    path = tmp_path / "gap.png"  # a scenario named like the figure it would write
    path.write_text((SCENARIOS / "gap.yaml").read_text(encoding="utf-8"), encoding="utf-8")
    done = runner.invoke(app, ["run", str(path), "-o", str(tmp_path)])
    assert_error(done, "refusing to write over an input")


@pytest.mark.parametrize("flag", ["-h", "--help"])
def test_run_help(flag: str) -> None:
    done = runner.invoke(app, ["run", flag])
    assert done.exit_code == 0 and "SCENARIO" in done.stdout


def test_run_on_an_obstacle_course_writes_the_result_and_both_runs(tmp_path: Path) -> None:
    out = tmp_path / "out"
    done = runner.invoke(app, ["run", str(SCENARIOS / "course-gap-hurdle.yaml"), "-o", str(out), "--dpi", "40"])
    assert done.exit_code == 0, done.stderr
    lines = done.stdout.splitlines()
    stem = "course-gap-hurdle"
    assert f"  navreach: goal after 5 strides -> {out / (stem + '-navreach.json')}" in lines
    assert f"  max-accel: obstacle (hurdle) after 4 strides -> {out / (stem + '-max-accel.json')}" in lines
    runs = {p: json.loads((out / f"{stem}-{p}.json").read_text()) for p in ("navreach", "max-accel")}
    assert runs["navreach"]["stages"] == [0, 0, 0, 0, 1, 1] and runs["max-accel"]["hit"] == "hurdle"
    assert read_result(out / f"{stem}.h5").scenario.name == stem
    figure = out / f"{stem}.png"
    # The figure where plotting takes a course; otherwise one line says why it was left out.
    if figure.exists():
        assert lines[-1] == f"  figure -> {figure}"
    else:
        assert lines[-1].startswith("  figure skipped: ") and sorted(p.name for p in out.iterdir()) == [
            f"{stem}-max-accel.json",
            f"{stem}-navreach.json",
            f"{stem}.h5",
        ]


def test_the_baseline_of_a_course_accelerates_in_its_direction() -> None:
    text = (SCENARIOS / "course-gap-hurdle.yaml").read_text(encoding="utf-8")
    assert baseline_policy(parse_scenario(text)) == "max-accel"
