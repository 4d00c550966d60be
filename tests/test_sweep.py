"""navreach.sweep: study files, their expansion, rows, and runs on the local pool."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from navreach.errors import FormatError, NavreachError, ScenarioError, UnsupportedError
from navreach.limits import MAX_SWEEP_ROWS
from navreach.sweep import check_texts, compute_row, expand_study, load_study, parse_key_path, parse_study, row_columns
from navreach.sweep_run import run_sweep
from navreach.sweep_table import read_sweep_table, read_table
from navreach.tolerances import AGREEMENT_TOL, VOLUME_SCREEN_TOL

from texts import SWEEP_BASE, SWEEP_SMALL

ROOT = Path(__file__).resolve().parent.parent
BASE, SMALL = SWEEP_BASE, SWEEP_SMALL

def study_text(study: dict) -> str:
    return yaml.safe_dump(study, sort_keys=False)


def write_study(folder: Path, study: dict, name: str = "study.yaml") -> Path:
    path = folder / name
    path.write_text(study_text(study), encoding="utf-8")
    return path


def without_seconds(rows):
    return [{k: v for k, v in row.items() if k not in ("seconds", "cpu_seconds")} for row in rows]


# --------------------------------------------------------------------------------------
# The study file


def test_key_paths() -> None:
    assert parse_key_path("task.obstacle[0][1][0]") == ("task", "obstacle", 0, 1, 0)
    assert parse_key_path("disturbance.x[1]") == ("disturbance", "x", 1)
    for bad in ["", "a.", ".a", "a..b", "[0]", "a[x]", "a[0]b", "a b"]:
        with pytest.raises(ValueError):
            parse_key_path(bad)


def test_axis_forms_and_grid() -> None:
    study = parse_study(study_text({"base": BASE, "axes": [
        {"key": "task.obstacle[0][1][0]", "from": 1.1, "to": 1.8, "step": 0.1},
        {"key": "hopper.accel_limits[1]", "from": 0.5, "to": 1.0, "num": 3},
        {"key": "task.max_steps", "values": [2, 3]},
    ]}))
    first, second, third = study.axes
    assert [v for (v,) in first.values] == [1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8]
    assert [v for (v,) in second.values] == [0.5, 0.75, 1.0]
    assert [v for (v,) in third.values] == [2, 3] and all(isinstance(v, int) for (v,) in third.values)
    assert study.size == 8 * 3 * 2
    tasks = expand_study(study)
    assert len(tasks) == 48 and tasks[1].values == (1.1, 0.5, 3)  # the last axis varies fastest
    generated = yaml.safe_load(tasks[5].text)
    assert generated["task"]["obstacle"][0][1][0] == 1.1 and generated["hopper"]["accel_limits"][1] == 1.0 and generated["task"]["max_steps"] == 3
    assert tasks[0].max_k == 3
    # the scenario's own start is the one start state when the study gives none
    assert study.starts == ((0.2, 0.8),) and study.starts_from_scenario


def test_zip_group_moves_keys_together() -> None:
    study = parse_study(study_text(SMALL))
    assert study.keys == ("task.obstacle[0][1][0]", "hopper.accel_limits[0]", "hopper.accel_limits[1]")
    assert study.size == 4
    assert [t.values for t in expand_study(study)][:2] == [(1.2, -0.5, 0.5), (1.2, -1.0, 1.0)]


@pytest.mark.parametrize(
    "change, key, words",
    [
        ({"axes": [{"key": "hopper.accel_limit[1]", "values": [1.0]}]}, "axes[0].key", "no key 'accel_limit'"),
        ({"axes": [{"key": "hopper.accel_limits[2]", "values": [1.0]}]}, "axes[0].key", "no index 2"),
        ({"axes": [{"key": "hopper.accel_limits", "values": [1.0]}]}, "axes[0].key", "not a number"),
        ({"axes": [{"key": "task.obstacle[0][1][0]", "values": []}]}, "axes[0].values", "non-empty"),
        ({"axes": [{"key": "task.obstacle[0][1][0]", "values": ["x"]}]}, "axes[0].values[0]", "finite number"),
        ({"axes": [{"key": "task.obstacle[0][1][0]", "from": 1, "to": 2}]}, "axes[0]", "give values"),
        ({"axes": [{"key": "task.obstacle[0][1][0]", "from": 1, "to": 2, "step": -0.1}]}, "axes[0].step", "non-zero"),
        ({"axes": [{"key": "task.max_steps", "values": [2.5]}]}, "axes[0]", "whole number"),
        ({"axes": [{"zip": [{"key": "hopper.accel_limits[0]", "values": [-1]}, {"key": "hopper.accel_limits[1]", "values": [1, 2]}]}]}, "axes[0].zip", "same number"),
        ({"axes": [{"key": "hopper.apex_height", "values": [1]}, {"key": "hopper.apex_height", "values": [2]}]}, "axes[1]", "two axes"),
        ({"axes": [{"key": "gravity", "values": [1]}]}, "axes[0].key", "no key 'gravity'"),
        ({"axes": [{"key": "task.obstacle[0][1][0]", "values": [1.2]}], "start": [[0.0]]}, "start[0]", "needs 2 numbers"),
        ({"axes": [{"key": "task.obstacle[0][1][0]", "values": [1.2]}], "starts": []}, "starts", "unknown key"),
        ({"axes": [{"key": "task.obstacle[0][1][0]", "from": 0, "to": 1e9, "step": 1}]}, "axes[0]", f"the {MAX_SWEEP_ROWS}"),
        ({"axes": [{"key": "task.obstacle[0][1][0]", "from": 0, "to": 1, "num": 1000}, {"key": "hopper.apex_height", "from": 0.6, "to": 1, "num": 1000}]}, "axes", "1000 x 1000"),
    ],
)
def test_bad_study_files_are_one_line(change: dict, key: str, words: str) -> None:
    with pytest.raises(ScenarioError) as caught:
        parse_study(study_text({"base": BASE, **change}), "s.yaml")
    assert caught.value.source == "s.yaml" and caught.value.key == key
    assert words in str(caught.value) and "\n" not in str(caught.value)


def test_base_file_is_relative_to_the_study_and_checked(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "base.yaml").write_text(yaml.safe_dump(BASE), encoding="utf-8")
    study = load_study(write_study(tmp_path / "sub", {"base": "base.yaml", "axes": [{"key": "hopper.apex_height", "values": [0.6, 0.7]}]}))
    assert study.size == 2 and study.base.name == "gap"
    with pytest.raises(ScenarioError, match="base: cannot read .*nothere.yaml: no such file"):
        parse_study(study_text({"base": "nothere.yaml", "axes": []}), "s.yaml", tmp_path)
    bad = {**BASE, "hopper": {**BASE["hopper"], "stance_time": -1}}
    with pytest.raises(ScenarioError) as caught:
        parse_study(study_text({"base": bad, "axes": [{"key": "hopper.apex_height", "values": [0.6]}]}), "s.yaml")
    assert str(caught.value).startswith("s.yaml: base.hopper.stance_time: ")


def test_aliases_and_courses_are_refused() -> None:
    text = "base: &b {name: x}\naxes: [*b]\n"
    with pytest.raises(ScenarioError, match="aliases"):
        parse_study(text, "s.yaml")
    course = (ROOT / "scenarios" / "course-gap-hurdle.yaml").resolve()
    with pytest.raises(UnsupportedError, match="courses are not supported"):
        parse_study(study_text({"base": str(course), "axes": [{"key": "hopper.apex_height", "values": [0.6]}]}), "s.yaml")


def test_first_bad_generated_scenario_is_reported_with_its_axis_values() -> None:
    study = parse_study(study_text({"base": BASE, "axes": [{"key": "hopper.accel_limits[1]", "values": [0.5, 0.7, -0.9, -2.0]}]}), "s.yaml")
    with pytest.raises(ScenarioError) as caught:
        expand_study(study)
    message = str(caught.value)
    assert message.startswith("s.yaml: scenario 2 (hopper.accel_limits[1] = -0.9): hopper.accel_limits")
    assert "\n" not in message


# --------------------------------------------------------------------------------------
# Rows


def test_row_measures_agree_with_the_sets(sweep_small_rows) -> None:
    from navreach.control import classify_state
    from navreach.result import compute_reach
    from navreach.scenario import parse_scenario

    study = parse_study(study_text(SMALL))
    task = expand_study(study)[3]
    row = sweep_small_rows[3]
    assert row["status"] == "ok" and row["message"] is None and row["row"] == 3
    assert (row["task.obstacle[0][1][0]"], row["hopper.accel_limits[0]"], row["hopper.accel_limits[1]"]) == (1.4, -1.0, 1.0)
    result = compute_reach(parse_scenario(task.text), "float")
    assert row["area_G"] == result.problem.goal.volume()
    assert row["area_R2"] == result.R[2].volume() and row["area_P1"] == result.P[1].volume()
    assert math.isclose(row["area_winning"], sum(P.volume() for P in result.P))
    region, steps = classify_state(result, [0.2, 0.8])
    assert (row["start0_region"], row["start0_steps"]) == (region, steps)
    assert row["start0_margin"] is not None and row["start0_margin"] > 0
    assert row["robust"] is False and row["K"] == 4
    # the columns of a row are the columns of the table
    assert set(row) == {name for name, _ in row_columns(study, 4)}


def test_a_wider_gap_is_harder(sweep_small_rows) -> None:
    narrow, wide = sweep_small_rows[0], sweep_small_rows[2]  # same accel limits, far rim 1.2 vs 1.4
    assert narrow["area_G"] > wide["area_G"]
    assert narrow["area_winning"] > wide["area_winning"]


def test_robust_rows_are_the_C_k() -> None:
    robust = {**BASE, "disturbance": {"x": [-0.01, 0.01], "xdot": [-0.01, 0.01]}}
    study = parse_study(study_text({"base": robust, "axes": [{"key": "disturbance.x[1]", "values": [0.01, 0.02]}]}))
    rows = [compute_row(t) for t in expand_study(study)]
    assert all(r["status"] == "ok" and r["robust"] for r in rows)
    # C_k only grow; a larger error leaves a smaller winning set
    assert all(r[f"area_R{k}"] <= r[f"area_R{k + 1}"] + VOLUME_SCREEN_TOL for r in rows for k in range(r["K"]))
    assert rows[0]["area_winning"] > rows[1]["area_winning"]


def test_invalid_geometry_is_a_row_not_a_crash() -> None:
    # a domain of slow states only: the reader accepts it, G does not meet D
    base = {k: v for k, v in BASE.items() if k != "start"}
    study = parse_study(study_text({"base": base, "axes": [{"key": "task.domain.xdot[1]", "values": [1.5, 0.01]}]}))
    tasks = expand_study(study)
    row = compute_row(tasks[-1])
    assert row["status"] == "invalid" and "does not meet the domain" in row["message"]
    assert "area_G" not in row  # the table writes it empty
    assert compute_row(tasks[0])["status"] == "ok"


# --------------------------------------------------------------------------------------
# Runs, tables and resuming


def test_csv_and_parquet_hold_the_same_rows(tmp_path: Path, sweep_small_rows) -> None:
    study = write_study(tmp_path, SMALL)
    done = run_sweep(study, tmp_path / "s.csv", workers=1)
    assert done.rows == 4 and done.computed == 4 and done.counts["ok"] == 4
    columns = row_columns(load_study(study), 4)
    assert without_seconds(read_table(tmp_path / "s.csv", columns)) == without_seconds(sweep_small_rows)


def test_resume_skips_rows_already_computed(tmp_path: Path) -> None:
    study = write_study(tmp_path, SMALL)
    first = run_sweep(study, tmp_path / "s.parquet", workers=2)
    rows = read_sweep_table(tmp_path / "s.parquet")[1]
    again = run_sweep(study, tmp_path / "s.parquet", workers=2)
    assert (again.computed, again.reused) == (0, 4) and first.computed == 4
    assert read_sweep_table(tmp_path / "s.parquet")[1] == rows  # seconds too: nothing was recomputed
    # one more value on the first axis: only its two scenarios are new
    bigger = {**SMALL, "axes": [{"key": "task.obstacle[0][1][0]", "values": [1.2, 1.3, 1.4]}, SMALL["axes"][1]]}
    write_study(tmp_path, bigger)
    third = run_sweep(study, tmp_path / "s.parquet", workers=2)
    assert (third.computed, third.reused, third.rows) == (2, 4, 6)
    new = read_sweep_table(tmp_path / "s.parquet")[1]
    assert [r["seconds"] for r in new if r["task.obstacle[0][1][0]"] != 1.3] == [r["seconds"] for r in rows]
    assert [r["row"] for r in new] == list(range(6))


def test_an_other_studys_table_is_refused(tmp_path: Path) -> None:
    study = write_study(tmp_path, SMALL)
    run_sweep(study, tmp_path / "s.csv", workers=1)
    other = write_study(tmp_path, {**SMALL, "start": [[0.0, 0.5]]}, "other.yaml")
    with pytest.raises(FormatError, match="a table of another study"):
        run_sweep(other, tmp_path / "s.csv", workers=1)
    (tmp_path / "junk.parquet").write_bytes(b"not parquet")
    with pytest.raises(FormatError, match="not a Parquet table"):
        run_sweep(study, tmp_path / "junk.parquet", workers=1)
    (tmp_path / "junk.csv").write_text("a,b\n1,2\n")
    with pytest.raises(FormatError, match="not a navreach sweep table"):
        run_sweep(study, tmp_path / "junk.csv", workers=1)
    link = tmp_path / "same.csv"  # the study file itself, under a table's name
    link.symlink_to(study)
    with pytest.raises(NavreachError, match="refusing to write over an input"):
        run_sweep(study, link, workers=1)


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), pytest.param(signal.SIGTERM, 143, marks=pytest.mark.slow)])
def test_interrupt_keeps_finished_rows_and_resume_finishes(tmp_path: Path, signum: int, code: int) -> None:
    longer = {**SMALL, "base": {**BASE, "task": {**BASE["task"], "max_steps": 12}}, "axes": [{"key": "task.obstacle[0][1][0]", "from": 1.1, "to": 1.6, "num": 12}]}
    study = write_study(tmp_path, longer)
    table = tmp_path / "s.parquet"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    cmd = [sys.executable, "-m", "navreach.cli", "sweep", str(study), "-o", str(table), "--workers", "1", "--flush-seconds", "0"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not table.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signum)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    assert stderr.strip() == "navreach: interrupted" + ("" if signum == signal.SIGINT else f" (signal {signum})")
    kept = read_sweep_table(table)[1]
    assert 1 <= len(kept) < 12 and all(r["status"] == "ok" for r in kept)
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    done = run_sweep(study, table, workers=2)
    assert done.reused == len(kept) and done.computed == 12 - len(kept)


# --------------------------------------------------------------------------------------
# The command line


def test_cli_sweep_exit_codes_and_messages(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from navreach.cli import app

    runner = CliRunner()
    study = write_study(tmp_path, SMALL)
    done = runner.invoke(app, ["sweep", str(study), "-o", str(tmp_path / "s.csv"), "--workers", "1"])
    assert done.exit_code == 0, done.output
    assert "4 rows (4 ok); 4 computed on the local pool of 1 process" in done.output
    again = runner.invoke(app, ["sweep", str(study), "-o", str(tmp_path / "s.csv")])
    assert again.exit_code == 0 and "nothing to compute, 4 kept from the table" in again.output
    bad = write_study(tmp_path, {"base": BASE, "axes": [{"key": "hopper.accel_limits[1]", "values": [0.5, -0.9]}]}, "bad.yaml")
    failed = runner.invoke(app, ["sweep", str(bad), "-o", str(tmp_path / "bad.csv")])
    assert failed.exit_code == 1 and not (tmp_path / "bad.csv").exists()
    assert failed.stderr.count("\n") == 1 and "scenario 1 (hopper.accel_limits[1] = -0.9)" in failed.stderr
    usage = runner.invoke(app, ["sweep", str(study), "-o", str(tmp_path / "u.csv"), "--workers", "2", "--scheduler", "tcp://h:1"])
    assert usage.exit_code == 2 and "--workers" in usage.stderr
    suffix = runner.invoke(app, ["sweep", str(study), "-o", str(tmp_path / "s.xlsx")])
    assert suffix.exit_code == 1 and "name it .parquet or .csv" in suffix.stderr


@pytest.mark.parametrize("name, robust", [("gap-width.yaml", False), ("gap-width-robust.yaml", True)])
def test_bundled_studies_validate(name: str, robust: bool) -> None:
    study = load_study(ROOT / "scenarios" / "studies" / name)
    assert study.size >= 400 and study.starts == ((-0.5, 0.0),)
    assert (study.base.disturbance is not None) is robust
    tasks = expand_study(study, validate=False)
    # `navreach sweep` reads every one; here every fifth and the last, through the same reader
    assert check_texts(tasks[::5] + tasks[-1:]) is None
    widths = sorted({round(t.values[0] - 1.0, 6) for t in tasks})
    limits = sorted({t.values[-1] for t in tasks})
    assert (widths[0], widths[-1], limits[0], limits[-1]) == (0.1, 0.8, 0.25, 2.0)
    # the terrain's pit moves with the far rim, both accel limits together
    assert all(t.values[0] == t.values[1] == t.values[2] and t.values[3] == -t.values[4] for t in tasks)


def test_exact_rows_agree_with_float_rows() -> None:
    study = parse_study(study_text({**SMALL, "axes": SMALL["axes"][:1]}))
    floats, exacts = expand_study(study, "float"), expand_study(study, "exact")
    assert floats[0].key != exacts[0].key  # a table keeps both apart
    for f, e in zip(floats, exacts):
        rf, re_ = compute_row(f), compute_row(e)
        assert rf["status"] == re_["status"] == "ok" and re_["arithmetic"] == "exact"
        assert (rf["K"], rf["fixed_point_k"]) == (re_["K"], re_["fixed_point_k"])
        for name in ("start0_region", "start0_steps", "start1_region", "start1_steps"):
            assert rf[name] == re_[name]
        for name in ["area_G", "area_O", "area_winning"] + [f"area_R{k}" for k in range(5)]:
            assert math.isclose(rf[name], re_[name], rel_tol=AGREEMENT_TOL), name
