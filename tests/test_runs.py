"""Tests of navreach.runs: run and trial summary files, reading them back, and checking a
run against a result (by the SHA-256 of its scenario, or by consistency for an old file).

``tests/fixtures/run-v1-*.json`` are run files of format 1, written before runs recorded
their scenario: a plain ``navreach simulate -o`` run of the gap, and a noisy run with the
``noise`` and ``seed`` keys that ``tools/figures.py`` used to add.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from navreach import Run, TrialSummary, compute_reach, load_scenario, parse_scenario, simulate, simulate_trials, write_run, write_summary
from navreach import runs as runs_module
from navreach.errors import FormatError, NavreachError
from navreach.result import ReachResult
from navreach.runs import MAX_RUN_BYTES, RUN_FORMAT, SUMMARY_FORMAT, check_run, parse_run, read_run
from navreach.simulate import NOISE_MODES, OUTCOMES, trial_seed

from texts import CUBE_YAML, PLANE_YAML, SCENARIOS

FIXTURES = Path(__file__).resolve().parent / "fixtures"

#: The gap's documented start: min J_q = 5; navreach reaches G, max-accel enters O.
GAP_START = (-0.5, 0.3)

#: The keys of a run file of format 1 (written before the format key), in order.
V1_KEYS = ["policy", "start", "apex_states", "controls", "outcome", "strides"]

#: The keys of a run file of format 2, in order.
V2_KEYS = ["format", *V1_KEYS, "scenario", "scenario_sha256", "noise", "noise_mode", "seed", "trial"]
V3_KEYS = [*V2_KEYS, "stages", "hit"]
V4_KEYS = [*V3_KEYS, "heights"]
V5_KEYS = [*V4_KEYS, "regions"]


GOOD_RUN = {"policy": "navreach", "start": [0.0, 0.5], "apex_states": [[0.0, 0.5], [0.5, 0.5]], "controls": [0.0], "outcome": "max-strides", "strides": 1}


def _result(name: str, arithmetic: str = "float", max_steps: int = 5, nominal: bool = False) -> ReachResult:
    return compute_reach(load_scenario(SCENARIOS / f"{name}.yaml"), arithmetic, max_steps=max_steps, nominal=nominal)


@pytest.fixture(scope="module")
def gap() -> ReachResult:
    return _result("gap")


@pytest.fixture(scope="module")
def twin() -> ReachResult:
    """gap-robust's nominal sets: the gap's sets, from another scenario file."""
    return _result("gap-robust", nominal=True)


@pytest.fixture(scope="module")
def integrator() -> ReachResult:
    return _result("double_integrator", max_steps=4)


def _write(path: Path, data: Any) -> Path:
    path.write_text(data if isinstance(data, str) else json.dumps(data), encoding="utf-8")
    return path


def _format_1(run: Run, path: Path) -> Path:
    """*run* written as a format-1 file: the six keys only."""
    data = run.to_json()
    return _write(path, {key: data[key] for key in V1_KEYS})


def _one_line(info: pytest.ExceptionInfo, path: Path, fragment: str) -> None:
    message = str(info.value)
    assert message.startswith(f"{path}: ") and fragment in message and "\n" not in message, message


# --------------------------------------------------------------------------------------
# Writing


def test_write_run_records_the_scenario_the_noise_and_the_seed(tmp_path: Path, gap: ReachResult) -> None:
    run = simulate(gap, GAP_START, noise=[0.002, 0.001], seed=4)
    path = tmp_path / "run.json"
    write_run(run, path)
    data = json.loads(path.read_text(encoding="utf-8"))
    assert list(data) == V5_KEYS and data == run.to_json()
    assert data["stages"] == [0] * len(data["apex_states"]) and data["hit"] is None and data["heights"] is None
    assert data["format"] == RUN_FORMAT == 5 and data["policy"] == "navreach" and data["start"] == list(GAP_START)
    assert data["strides"] == len(data["controls"]) == len(data["apex_states"]) - 1
    assert data["scenario"] == "gap" and data["scenario_sha256"] == gap.scenario.sha256
    assert data["noise"] == [0.002, 0.001] and data["noise_mode"] == "uniform" and data["seed"] == 4 and data["trial"] is None
    assert [p.name for p in tmp_path.iterdir()] == ["run.json"]  # no temporary file left
    quiet = simulate(gap, GAP_START, "max-accel").to_json()
    assert quiet["noise"] is None and quiet["noise_mode"] == "uniform" and quiet["seed"] == 0


def test_write_run_failures_leave_nothing_behind(tmp_path: Path, gap: ReachResult) -> None:
    run = simulate(gap, [1.15, 0.6])
    (tmp_path / "file").write_text("x", encoding="utf-8")
    with pytest.raises(NavreachError, match="is a file, not a folder"):
        write_run(run, tmp_path / "file" / "run.json")
    (tmp_path / "file").unlink()
    with pytest.raises(NavreachError, match="it is a folder"):
        write_run(run, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_write_summary(tmp_path: Path, gap: ReachResult) -> None:
    s = simulate_trials(gap, GAP_START, trials=3, noise=[0.002, 0.002])
    path = tmp_path / "trials.json"
    write_summary(s, path)
    data = json.loads(path.read_text(encoding="utf-8"))
    assert data == s.to_json() and data["format"] == SUMMARY_FORMAT == 4
    assert data["start_stage"] == 0 and data["hits"] == {} and data["start_height"] is None
    assert data["scenario"] == "gap" and data["scenario_sha256"] == gap.scenario.sha256
    assert [p.name for p in tmp_path.iterdir()] == ["trials.json"]
    with pytest.raises(NavreachError, match="trials.json is a file, not a folder"):
        write_summary(s, tmp_path / "trials.json" / "trials.json")
    write_summary(s, tmp_path / "made" / "trials.json")  # a missing folder is made
    assert json.loads((tmp_path / "made" / "trials.json").read_text(encoding="utf-8")) == s.to_json()


def test_the_vocabulary_is_that_of_simulate() -> None:
    # runs.py cannot import simulate.py (which imports it), so it keeps its own copy.
    assert runs_module._OUTCOMES == OUTCOMES and runs_module._NOISE_MODES == NOISE_MODES
    s = TrialSummary("navreach", "nominal", (0.0,), 1, None, "uniform", 0, ("goal", "lost"), (1, 0), None)
    assert list(s.counts) == list(OUTCOMES)


# --------------------------------------------------------------------------------------
# Reading


def test_a_run_reads_back_as_it_was_written(tmp_path: Path, gap: ReachResult, twin: ReachResult) -> None:
    trial = simulate(twin, GAP_START, noise=[0.01, 0.0], seed=trial_seed(7, 2))
    assert (trial.seed, trial.trial) == (7, 2)
    for result, run in (
        (gap, simulate(gap, GAP_START)),
        (twin, simulate(twin, GAP_START, noise="W", noise_mode="adversarial", seed=3)),
        (twin, trial),
    ):
        path = tmp_path / "run.json"
        write_run(run, path)
        back = read_run(path)
        assert isinstance(back, Run) and back.source == str(path)
        assert back.to_json() == run.to_json()  # every key, the new ones included
        assert back.apex_states == run.apex_states and back.controls == run.controls
        assert (back.noise, back.noise_mode, back.seed, back.trial) == (run.noise, run.noise_mode, run.seed, run.trial)
        assert back.regions == run.regions and back.steps_to_go == [None] * len(run.records)
        assert back.apex_array.shape == (run.strides + 1, 2) and back.control_array.shape == (run.strides, 1)
        assert np.array_equal(back.apex_array, run.apex_states)
        check_run(result, back)


def test_vector_controls_read_back_as_tuples(tmp_path: Path, result_of: Any) -> None:
    r = result_of(PLANE_YAML, "float")
    run = simulate(r, [0.5, -0.3])
    path = tmp_path / "plane.json"
    write_run(run, path)
    assert all(isinstance(u, list) and len(u) == 2 for u in json.loads(path.read_text())["controls"])
    back = read_run(path)
    assert back.controls == run.controls and all(isinstance(u, tuple) for u in back.controls)
    assert back.control_array.shape == (run.strides, 2)
    check_run(r, back)


def test_a_format_1_run_file_still_reads() -> None:
    path = FIXTURES / "run-v1-gap-navreach.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    assert list(data) == V1_KEYS  # the fixture is an old file
    run = read_run(path)
    assert run.policy == "navreach" and run.outcome == "goal" and run.strides == 5 and run.start == GAP_START
    assert run.apex_states == data["apex_states"] and run.controls == data["controls"]
    assert (run.scenario, run.scenario_sha256, run.noise, run.noise_mode, run.seed, run.trial) == (None,) * 6
    noisy = read_run(FIXTURES / "run-v1-gap-robust-nominal-noise.json")
    assert noisy.noise == (0.01, 0.01) and noisy.seed == 2 and noisy.noise_mode is None and noisy.outcome == "lost"
    # Written again, an old run becomes format 5 with what it does not know left null.
    again = run.to_json()
    assert list(again) == V5_KEYS and again["format"] == 5 and again["scenario_sha256"] is None and again["heights"] is None
    assert again["regions"] is None
    assert {key: again[key] for key in V1_KEYS} == data
    assert again["stages"] == [0] * 6 and again["hit"] is None


def test_a_format_2_run_file_still_reads_as_a_run_of_stage_0() -> None:
    path = FIXTURES / "run-v2-reversal-navreach.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    assert list(data) == V2_KEYS and data["format"] == 2  # the fixture is an old file
    run = read_run(path)
    assert run.stages == [0] * 7 and run.hit is None and run.outcome == "goal" and run.strides == 6
    again = run.to_json()
    assert {key: again[key] for key in V2_KEYS if key != "format"} == {key: data[key] for key in V2_KEYS if key != "format"}
    # Stages and hit are format 3's: a format-2 file that has them is read without them.
    assert parse_run({**data, "stages": [1] * 7}).stages == [0] * 7


def test_a_format_3_run_file_still_reads_as_a_run_of_one_apex_height() -> None:
    path = FIXTURES / "run-v3-course-gap-hurdle-max-accel.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    assert list(data) == V3_KEYS and data["format"] == 3  # the fixture is an old file
    run = read_run(path)
    assert run.stages == [0, 0, 0, 0, 1] and run.hit == "hurdle" and run.heights is None
    again = run.to_json()
    assert {key: again[key] for key in V3_KEYS if key != "format"} == {key: data[key] for key in V3_KEYS if key != "format"}
    assert again["format"] == 5 and again["heights"] is None and again["regions"] is None
    # Heights are format 4's: a format-3 file that has them is read without them.
    assert parse_run({**data, "heights": [0.65] * 5}).heights is None


def test_a_format_4_run_file_still_reads_without_regions() -> None:
    path = FIXTURES / "run-v4-hurdle-high-navreach.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    assert list(data) == V4_KEYS and data["format"] == 4  # the fixture is an old file
    run = read_run(path)
    assert run.heights == [0.65, 0.85, 0.85, 0.85, 0.85] and run.stages == [0] * 5 and run.outcome == "goal"
    assert run.regions == [None] * 5 and run.known_regions is None
    again = run.to_json()
    assert {key: again[key] for key in V4_KEYS if key != "format"} == {key: data[key] for key in V4_KEYS if key != "format"}
    assert again["format"] == 5 and again["regions"] is None
    # Regions are format 5's: a format-4 file that has them is read without them.
    assert parse_run({**data, "regions": ["reachable"] * 4 + ["goal"]}).regions == [None] * 5


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        ({"regions": ["reachable", "goal"]}, "'regions' must be null or a list of 3 regions"),
        ({"regions": ["reachable", "inside", "goal"]}, "'regions' must be null or a list of 3 regions"),
        ({"regions": ["reachable", 1, "goal"]}, "'regions' must be null or a list of 3 regions"),
        ({"regions": ["reachable", "goal", "goal"]}, "'regions'[1] is goal, where the run would have stopped"),
        ({"regions": ["reachable", "reachable", "lost"]}, "'regions' ends in lost, but the outcome is goal"),
        ({"outcome": "lost"}, "'regions' ends in goal, but the outcome is lost"),
        ({"outcome": "max-strides"}, "'regions' ends in goal, where the run would have stopped, but the outcome is max-strides"),
    ],
    ids=["short", "unknown", "number", "goal-early", "lost-for-goal", "goal-for-lost", "goal-for-max-strides"],
)
def test_bad_regions_of_a_format_5_run_are_one_line_errors(tmp_path: Path, edit: dict, fragment: str) -> None:
    data = {"format": 5, "policy": "navreach", "start": [0.0, 0.5], "apex_states": [[0.0, 0.5], [0.5, 0.5], [1.0, 0.5]],
            "controls": [0.0, 0.0], "outcome": "goal", "regions": ["reachable", "reachable", "goal"]}
    assert parse_run(data).regions == ["reachable", "reachable", "goal"]
    assert parse_run({**data, "outcome": "lost", "regions": ["reachable", "reachable", "deadlock"]}).regions[-1] == "deadlock"
    path = _write(tmp_path / "run.json", {**data, **edit})
    with pytest.raises(FormatError) as info:
        read_run(path)
    _one_line(info, path, fragment)


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        ({"stages": [0, 1]}, "'stages' must be a list of 3 integers >= 0, one per apex state"),
        ({"stages": [0, 0, -1]}, "'stages' must be a list of 3 integers >= 0"),
        ({"stages": [0, 0.5, 1]}, "'stages' must be a list of 3 integers >= 0"),
        ({"stages": [1, 0, 0]}, "'stages' must stay or go up by one"),
        ({"stages": [0, 2, 2]}, "'stages' must stay or go up by one"),
        ({"hit": 3}, "'hit' must be a string"),
        ({"hit": "gap"}, "'hit' names an obstacle, but the outcome is goal"),
    ],
    ids=["short", "negative", "fraction", "down", "skip", "hit-number", "hit-without-obstacle"],
)
def test_bad_stages_of_a_format_3_run_are_one_line_errors(tmp_path: Path, edit: dict, fragment: str) -> None:
    data = {"format": 3, "policy": "navreach", "start": [0.0, 0.5], "apex_states": [[0.0, 0.5], [0.5, 0.5], [1.0, 0.5]],
            "controls": [0.0, 0.0], "outcome": "goal", "stages": [0, 0, 1], "hit": None}
    assert parse_run(data).stages == [0, 0, 1]
    path = _write(tmp_path / "run.json", {**data, **edit})
    with pytest.raises(FormatError) as info:
        read_run(path)
    _one_line(info, path, fragment)


@pytest.mark.parametrize(
    "content, fragment",
    [
        ("{not json", "not JSON"),
        ("[1, 2]", "expected a JSON object"),
        ({k: v for k, v in GOOD_RUN.items() if k != "controls"}, "missing 'controls'"),
        ({**GOOD_RUN, "outcome": "won"}, "'outcome' must be one of"),
        ({**GOOD_RUN, "outcome": "x" * 10_000}, "'outcome' must be one of"),
        ({**GOOD_RUN, "controls": []}, "'controls' must be a list of 1 controls"),
        ({**GOOD_RUN, "apex_states": [[0.0, 0.5], [0.5]]}, "every apex state must have 2 components"),
        ({**GOOD_RUN, "start": [9.0, 0.5]}, "'start' is not the first apex state"),
        ({**GOOD_RUN, "strides": 4}, "'strides' must be the number of controls, 1"),
        ('{"policy": "navreach", "start": [NaN, 0.5], "apex_states": [[NaN, 0.5]], "controls": [], "outcome": "lost"}', "finite"),
        ('{"policy": "navreach", "start": [1' + "0" * 400 + ', 0.5], "apex_states": [], "controls": [], "outcome": "lost"}', "'start' must hold finite numbers"),
        ({**GOOD_RUN, "policy": ""}, "'policy' must be a non-empty string"),
        ({**GOOD_RUN, "noise": [0.01, 10**400]}, "'noise' must hold finite numbers"),
        ({**GOOD_RUN, "noise": [0.01]}, "'noise' must be null, \"W\" or 2 half-widths >= 0"),
        ({**GOOD_RUN, "noise": [0.01, -0.01]}, "'noise' must be null, \"W\" or 2 half-widths >= 0"),
        ({**GOOD_RUN, "noise": "w"}, "'noise' must be null, \"W\" or 2 half-widths >= 0"),
        ({**GOOD_RUN, "noise_mode": "gaussian"}, "'noise_mode' must be null or one of uniform, vertices, adversarial"),
        ({**GOOD_RUN, "seed": -1}, "'seed' must be an integer >= 0"),
        ({**GOOD_RUN, "seed": "4"}, "'seed' must be an integer >= 0"),
        ({**GOOD_RUN, "trial": True}, "'trial' must be an integer >= 0"),
        ({**GOOD_RUN, "scenario": 3}, "'scenario' must be a string"),
        ({**GOOD_RUN, "scenario_sha256": "abc"}, "'scenario_sha256' must be 64 lowercase hexadecimal digits"),
        ({**GOOD_RUN, "format": 0}, "'format' must be an integer >= 1; got 0"),
        ({**GOOD_RUN, "format": "2"}, "'format' must be an integer >= 1; got '2'"),
        ({**GOOD_RUN, "format": 6}, "run format 6 is newer than this navreach reads (up to 5)"),
        ({**GOOD_RUN, "format": 10**4000}, "run format 100000000000000000...0000000000000000000 is newer"),
    ],
)
def test_bad_run_files(tmp_path: Path, content: Any, fragment: str) -> None:
    path = _write(tmp_path / "run.json", content)
    with pytest.raises(FormatError) as info:
        read_run(path)
    _one_line(info, path, "not a navreach run file")
    assert fragment in str(info.value) and len(str(info.value)) < 300


def test_good_optional_keys(tmp_path: Path) -> None:
    run = read_run(_write(tmp_path / "run.json", {**GOOD_RUN, "format": 2, "noise": "W", "noise_mode": "vertices", "seed": 5, "trial": 1}))
    assert (run.noise, run.noise_mode, run.seed, run.trial) == ("W", "vertices", 5, 1)
    explicit = read_run(_write(tmp_path / "v1.json", {**GOOD_RUN, "format": 1}))
    assert explicit.controls == [0.0] and explicit.scenario_sha256 is None


def test_missing_run_file_and_folders(tmp_path: Path) -> None:
    with pytest.raises(FormatError, match="no such file"):
        read_run(tmp_path / "nothing.json")
    with pytest.raises(FormatError) as info:
        read_run(tmp_path)
    _one_line(info, tmp_path, "not a navreach run file (it is a folder)")


# --------------------------------------------------------------------------------------
# Hostile files: reading always ends, with one line


def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path: Path) -> None:
    fifo = tmp_path / "run.json"
    os.mkfifo(fifo)
    caught: list[BaseException] = []

    def read() -> None:
        try:
            read_run(fifo)
        except BaseException as exc:  # noqa: BLE001 - handed to the test thread
            caught.append(exc)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout=10)
    if reader.is_alive():  # unblock the reader before failing
        with open(fifo, "wb"):
            pass
        pytest.fail("read_run waited on a FIFO")
    assert len(caught) == 1 and isinstance(caught[0], FormatError)
    assert str(caught[0]) == f"{fifo}: not a navreach run file (not a regular file: a FIFO, a device or a socket)"


def test_a_device_is_refused() -> None:
    with pytest.raises(FormatError, match=r"^/dev/zero: not a navreach run file \(not a regular file"):
        read_run("/dev/zero")


def test_a_file_larger_than_the_bound_is_refused_before_reading(tmp_path: Path) -> None:
    assert MAX_RUN_BYTES == 64 * 2**20
    big = tmp_path / "big.json"
    with open(big, "wb") as f:
        f.truncate(MAX_RUN_BYTES + 1)  # sparse: no disk space used
    with pytest.raises(FormatError) as info:
        read_run(big)
    _one_line(info, big, "not a navreach run file (larger than 64 MiB)")
    # At the bound a file is read (and here found not to be JSON).
    with open(big, "r+b") as f:
        f.truncate(MAX_RUN_BYTES)
    with pytest.raises(FormatError, match="not JSON"):
        read_run(big)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("[" * 100_000 + "]" * 100_000, "not JSON navreach reads: nested too deeply"),
        ('{"a": ' * 100_000 + "1" + "}" * 100_000, "not JSON navreach reads: nested too deeply"),
        ('{"seed": ' + "9" * 5_000 + "}", "not JSON navreach reads: Exceeds the limit"),
    ],
)
def test_deep_or_huge_json_is_a_format_error(tmp_path: Path, text: str, fragment: str) -> None:
    path = _write(tmp_path / "run.json", text)
    with pytest.raises(FormatError) as info:
        read_run(path)
    _one_line(info, path, fragment)


def test_text_that_is_not_utf_8_is_a_format_error(tmp_path: Path) -> None:
    path = tmp_path / "run.json"
    path.write_bytes(b'{"policy": "\xff"}')
    with pytest.raises(FormatError) as info:
        read_run(path)
    _one_line(info, path, "not a navreach run file (not UTF-8 text)")


def test_reading_runs_imports_no_matplotlib() -> None:
    fixture = FIXTURES / "run-v1-gap-navreach.json"
    code = f"import sys; from navreach.runs import read_run; read_run({str(fixture)!r}); assert 'matplotlib' not in sys.modules"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    subprocess.run([sys.executable, "-c", code], check=True, env=env)


# --------------------------------------------------------------------------------------
# Checking a run against a result


def test_a_run_is_checked_by_its_scenario_hash(tmp_path: Path, gap: ReachResult, twin: ReachResult) -> None:
    run = simulate(gap, GAP_START)
    path = tmp_path / "gap-run.json"
    write_run(run, path)
    check_run(gap, read_run(path))
    with pytest.raises(NavreachError) as info:
        check_run(twin, read_run(path))
    sha = gap.scenario.sha256
    _one_line(info, path, f"not a run of scenario 'gap-robust': it records scenario 'gap', SHA-256 {sha[:12]}..., this result {twin.scenario.sha256[:12]}...")
    # Without its hash the same run cannot be told from a run of gap-robust, whose nominal
    # sets are the gap's: the consistency check accepts it.
    check_run(twin, read_run(_format_1(run, tmp_path / "old.json")))
    # A run made in memory is named by its policy.
    with pytest.raises(NavreachError, match=r"^<navreach run>: not a run of scenario 'gap-robust'"):
        check_run(twin, run)


def test_a_run_of_the_same_scenario_with_another_K_or_arithmetic_is_accepted(tmp_path: Path, gap: ReachResult) -> None:
    other = _result("gap", "exact", max_steps=4)
    for policy in ("navreach", "max-accel"):
        run = simulate(gap, GAP_START, policy)
        check_run(other, run)
        check_run(other, read_run(_format_1(run, tmp_path / f"{policy}.json")))
    check_run(other, read_run(FIXTURES / "run-v1-gap-navreach.json"))


def test_a_run_with_a_matching_hash_must_still_fit_the_state(tmp_path: Path, gap: ReachResult) -> None:
    data = {**GOOD_RUN, "format": 2, "start": [0.0], "apex_states": [[0.0], [0.5]], "scenario_sha256": gap.scenario.sha256}
    with pytest.raises(NavreachError, match=r"x.json: not a run of scenario 'gap': its states have 1 components, this scenario's 2"):
        check_run(gap, parse_run(data, "x.json"))


def test_old_runs_of_other_scenarios_are_rejected_by_consistency(gap: ReachResult, integrator: ReachResult, tmp_path: Path) -> None:
    reversal = _result("reversal", max_steps=6)
    fast = _format_1(simulate(reversal, (0.6, 0.2), "max-accel"), tmp_path / "reversal-max-accel.json")  # u = 1.0, outside the gap's U
    with pytest.raises(NavreachError, match=r"not a run of scenario 'gap': its control 1 at stride 0 is outside U"):
        check_run(gap, read_run(fast))
    slow = _format_1(simulate(integrator, (4.0, 0.0), "navreach"), tmp_path / "integrator.json")  # ends in the integrator's G
    with pytest.raises(NavreachError, match="not a run of scenario 'gap'"):
        check_run(gap, read_run(slow))
    cube = compute_reach(parse_scenario(CUBE_YAML))
    solid = _format_1(simulate(cube, (1.0, 0.0, 0.0), "max-decel"), tmp_path / "cube.json")
    with pytest.raises(NavreachError, match="its states have 3 components, this scenario's 2 .x xdot."):
        check_run(gap, read_run(solid))
    # The same runs with their hash are refused by it.
    for result, start, policy in ((reversal, (0.6, 0.2), "max-accel"), (integrator, (4.0, 0.0), "navreach"), (cube, (1.0, 0.0, 0.0), "max-decel")):
        with pytest.raises(NavreachError, match=f"it records scenario '{result.scenario.name}', SHA-256"):
            check_run(gap, simulate(result, start, policy))


def test_an_old_run_that_passes_through_O_is_rejected(gap: ReachResult) -> None:
    data = {**GOOD_RUN, "apex_states": [[0.0, 0.5], [1.5, 0.5], [0.5, 0.5]], "controls": [0.0, 0.0], "strides": 2}
    with pytest.raises(NavreachError, match=r"stride 1 is in O, where the run would have stopped"):
        check_run(gap, parse_run(data, "x.json"))
    ends = {**GOOD_RUN, "outcome": "goal"}
    with pytest.raises(NavreachError, match="it ends in G, but its last state"):
        check_run(gap, parse_run(ends, "x.json"))
    named = {**GOOD_RUN, "scenario": "ledge"}
    with pytest.raises(NavreachError, match="it records scenario 'ledge'"):
        check_run(gap, parse_run(named, "x.json"))
