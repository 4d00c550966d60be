"""Tests of the ``navreach`` command line (navreach.cli), through typer's CliRunner.

The runner keeps stdout and stderr apart (``result.stdout``, ``result.stderr``), so every
test says on which stream a message appears.  Errors a user can cause end with exit code 1
and one line ``navreach: error: ...`` on stderr; usage errors with exit code 2.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import signal
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
from rich.console import Console
from typer.testing import CliRunner, Result

from navreach import __version__, cli
from navreach.cli import app
from navreach.errors import ScenarioError
from navreach.query import query_states
from navreach.result import CourseResult, HeightResult, ReachResult
from navreach.store import read_result

from clicheck import assert_error, assert_usage_error, plain
from texts import SCENARIOS
from texts import SLIDER_YAML as _SLIDER_K3

#: The slider with room for its fixed point at R_3 = R_2.
SLIDER_YAML = _SLIDER_K3.replace("max_steps: 3", "max_steps: 6")


#: B = 0: no state ever moves, so R_1 = Pre(G) \ G is empty.
FROZEN_YAML = """\
kind: affine
name: frozen
system: {A: [[1, 0], [0, 1]], B: [[0], [0]]}
controls: {lower: [-1], upper: [1]}
domain: {lower: [-1, -1], upper: [1, 1]}
goal:
  - {lower: [-0.5, -0.5], upper: [0.5, 0.5]}
max_steps: 4
"""

#: Valid YAML, but the goal box lies outside D: the problem cannot be built.
NOGOAL_YAML = FROZEN_YAML.replace("{lower: [-0.5, -0.5], upper: [0.5, 0.5]}", "{lower: [5, 5], upper: [6, 6]}")
assert NOGOAL_YAML != FROZEN_YAML

runner = CliRunner()


def invoke(*args: Any) -> Result:
    return runner.invoke(app, [str(a) for a in args])


def h5_files(folder: Path) -> list[str]:
    """Result files and temporary files left in *folder*."""
    return sorted(p.name for p in folder.iterdir() if p.suffix in (".h5", ".tmp"))


@pytest.fixture(scope="module")
def tiny_text(tiny_results: dict[str, ReachResult]) -> str:
    """The tiny scenario of conftest (K = 3), as YAML text."""
    return tiny_results["float"].scenario.text


@pytest.fixture
def tiny_file(tmp_path: Path, tiny_text: str) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(tiny_text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def tiny_h5(tmp_path_factory: pytest.TempPathFactory, tiny_text: str) -> Path:
    """The tiny scenario computed once by ``navreach compute`` (float)."""
    folder = tmp_path_factory.mktemp("tiny")
    scenario = folder / "tiny.yaml"
    scenario.write_text(tiny_text, encoding="utf-8")
    target = folder / "tiny.h5"
    result = invoke("compute", scenario, "-o", target, "--quiet")
    assert result.exit_code == 0, result.stderr
    return target


@pytest.fixture(scope="module")
def tiny_read(tiny_h5: Path) -> ReachResult:
    return read_result(tiny_h5)


@pytest.fixture(scope="module")
def affine_h5(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """scenarios/double_integrator.yaml with K = 3 (state p, v)."""
    target = tmp_path_factory.mktemp("affine") / "di.h5"
    result = invoke("compute", SCENARIOS / "double_integrator.yaml", "--max-steps", 3, "-o", target, "-q")
    assert result.exit_code == 0, result.stderr
    return target


def reachable_state(result: ReachResult, k: int = 1) -> list[float]:
    """The Chebyshev center of the largest piece of P_k: a state with min J_q = k."""
    piece = max(result.P[k].pieces, key=lambda p: p.volume())
    _, center = piece.chebyshev()
    return center.astype(np.float64).tolist()


# --------------------------------------------------------------------------------------
# Version and help
# --------------------------------------------------------------------------------------


def test_version() -> None:
    result = invoke("--version")
    assert result.exit_code == 0
    assert result.stdout.strip() == f"navreach {__version__}"


@pytest.mark.parametrize("command", [[], ["compute"], ["validate"], ["info"], ["query"]])
def test_help(command: list[str]) -> None:
    result = invoke(*command, "--help")
    assert result.exit_code == 0, result.stderr
    assert "Usage: navreach" in plain(result.stdout)
    if not command:
        for name in ("compute", "validate", "info", "query"):
            assert name in result.stdout


# --------------------------------------------------------------------------------------
# compute
# --------------------------------------------------------------------------------------


def test_compute_one_scenario_with_output(tmp_path: Path, tiny_file: Path) -> None:
    target = tmp_path / "out.h5"
    result = invoke("compute", tiny_file, "-o", target)
    assert result.exit_code == 0, result.stderr
    assert result.stderr == ""
    stored = read_result(target)
    assert stored.sets.K == 3 and stored.max_steps == 3
    assert stored.arithmetic == "float"
    assert stored.scenario.text == tiny_file.read_text(encoding="utf-8")
    assert h5_files(tmp_path) == ["out.h5"]
    # The summary: where it went, the k table, the stop reason and the arithmetic.
    lines = result.stdout.splitlines()
    assert lines[0] == f"tiny: {tiny_file} -> {target}"
    assert lines[1].split() == ["k", "R", "pieces", "R", "area", "P", "pieces", "P", "area", "P", "vertices"]
    rows = [line.split() for line in lines[2:6]]
    assert [row[0] for row in rows] == ["0", "1", "2", "3"]
    for k, row in enumerate(rows):
        assert int(row[1]) == len(stored.R[k]) and int(row[3]) == len(stored.P[k])
        assert float(row[2]) == pytest.approx(stored.R[k].volume(), rel=1e-5)
    assert "computed up to K = 3 (max_steps) without reaching a fixed point (--max-steps goes further); float arithmetic" in lines[6]
    assert len(lines) == 7


def test_compute_default_output_is_stem_h5_here(tmp_path: Path, tiny_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = invoke("compute", "tiny.yaml")
    assert result.exit_code == 0, result.stderr
    assert h5_files(tmp_path) == ["tiny.h5"]
    assert read_result(tmp_path / "tiny.h5").sets.K == 3
    assert f"-> {tmp_path / 'tiny.h5'}" in result.stdout


def test_compute_several_scenarios_into_a_folder(tmp_path: Path, tiny_file: Path) -> None:
    other = tmp_path / "slider.yaml"
    other.write_text(SLIDER_YAML, encoding="utf-8")
    out = tmp_path / "out"
    out.mkdir()
    result = invoke("compute", tiny_file, other, "-o", out)
    assert result.exit_code == 0, result.stderr
    assert h5_files(out) == ["slider.h5", "tiny.h5"]
    assert read_result(out / "tiny.h5").scenario.name == "tiny"
    assert read_result(out / "slider.h5").scenario.name == "slider"
    assert f"tiny: {tiny_file} -> {out / 'tiny.h5'}" in result.stdout
    assert f"slider: {other} -> {out / 'slider.h5'}" in result.stdout


def test_compute_one_scenario_into_a_folder(tmp_path: Path, tiny_file: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    result = invoke("compute", tiny_file, "-o", out, "-q")
    assert result.exit_code == 0, result.stderr
    assert h5_files(out) == ["tiny.h5"]


def test_compute_several_scenarios_without_output(tmp_path: Path, tiny_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "slider.yaml").write_text(SLIDER_YAML, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    result = invoke("compute", "tiny.yaml", "slider.yaml")
    assert result.exit_code == 0, result.stderr
    assert h5_files(tmp_path) == ["slider.h5", "tiny.h5"]


def test_compute_one_output_file_for_several_scenarios_is_a_usage_error(tmp_path: Path, tiny_file: Path) -> None:
    other = tmp_path / "slider.yaml"
    other.write_text(SLIDER_YAML, encoding="utf-8")
    result = invoke("compute", tiny_file, other, "-o", tmp_path / "file.h5")
    assert_usage_error(result, "Invalid value for -o/--output", "names one file")
    assert h5_files(tmp_path) == []


def test_compute_exact(tmp_path: Path, tiny_file: Path) -> None:
    target = tmp_path / "exact.h5"
    result = invoke("compute", tiny_file, "--arithmetic", "exact", "-o", target)
    assert result.exit_code == 0, result.stderr
    assert read_result(target).arithmetic == "exact"
    assert "; exact arithmetic, " in result.stdout


def test_compute_unknown_arithmetic_is_a_usage_error(tmp_path: Path, tiny_file: Path) -> None:
    result = invoke("compute", tiny_file, "--arithmetic", "double", "-o", tmp_path / "x.h5")
    assert_usage_error(result, "--arithmetic")
    assert h5_files(tmp_path) == []


def test_compute_max_steps(tmp_path: Path, tiny_file: Path) -> None:
    target = tmp_path / "two.h5"
    result = invoke("compute", tiny_file, "--max-steps", 2, "-o", target)
    assert result.exit_code == 0, result.stderr
    stored = read_result(target)
    assert stored.sets.K <= 2 and stored.max_steps == 2
    assert "computed up to K = 2 (max_steps)" in result.stdout


@pytest.mark.parametrize("value", ["0", "-1", "two"])
def test_compute_bad_max_steps_is_a_usage_error(tmp_path: Path, tiny_file: Path, value: str) -> None:
    result = invoke("compute", tiny_file, f"--max-steps={value}", "-o", tmp_path / "x.h5")
    assert_usage_error(result, "--max-steps")
    assert h5_files(tmp_path) == []


@pytest.mark.parametrize("flag", ["--quiet", "-q"])
def test_compute_quiet_prints_nothing(tmp_path: Path, tiny_file: Path, flag: str) -> None:
    result = invoke("compute", tiny_file, flag, "-o", tmp_path / "q.h5")
    assert result.exit_code == 0, result.stderr
    assert result.stdout == "" and result.stderr == ""
    assert read_result(tmp_path / "q.h5").sets.K == 3


def test_compute_stop_reasons(tmp_path: Path) -> None:
    slider = tmp_path / "slider.yaml"
    slider.write_text(SLIDER_YAML, encoding="utf-8")
    frozen = tmp_path / "frozen.yaml"
    frozen.write_text(FROZEN_YAML, encoding="utf-8")
    result = invoke("compute", slider, frozen, "-o", tmp_path)
    assert result.exit_code == 0, result.stderr
    assert "stopped at k = 3: R_3 = R_2, so no new R_k can appear (fixed point); float arithmetic" in result.stdout
    assert "stopped at k = 1: R_1 is empty, so every later R_k is empty (fixed point); float arithmetic" in result.stdout
    assert read_result(tmp_path / "slider.h5").sets.K == 3
    assert read_result(tmp_path / "frozen.h5").sets.K == 1


def test_compute_with_a_progress_bar(tmp_path: Path, tiny_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """On a terminal the progress bar (on stderr) must not change the result."""
    screen = io.StringIO()
    monkeypatch.setattr(cli, "err", Console(file=screen, force_terminal=True, width=80))
    result = invoke("compute", tiny_file, "-o", tmp_path / "bar.h5")
    assert result.exit_code == 0, screen.getvalue()
    assert read_result(tmp_path / "bar.h5").sets.K == 3
    assert "computed up to K = 3" in result.stdout


def test_compute_full_gap_scenario(tmp_path: Path) -> None:
    """The bundled gap scenario, all 20 steps, and its documented start state."""
    target = tmp_path / "gap.h5"
    result = invoke("compute", SCENARIOS / "gap.yaml", "-o", target)
    assert result.exit_code == 0, result.stderr
    assert "computed up to K = 20 (max_steps) without reaching a fixed point (--max-steps goes further); float arithmetic" in result.stdout
    stored = read_result(target)
    assert stored.sets.K == 20
    start = list(stored.scenario.start)
    assert start == [-0.5, 0.3]
    answer = invoke("query", target, *start)
    assert answer.exit_code == 0, answer.stderr
    report = json.loads(answer.stdout)
    J = [k for k in range(1, 21) if stored.R[k].contains_points(np.array([start]))[0]]
    assert report["region"] == "reachable" and report["steps"] == min(J)
    assert report["controls"]


# --------------------------------------------------------------------------------------
# compute and validate: bad scenario files
# --------------------------------------------------------------------------------------

#: (id, edit of the tiny scenario text, fragments of the message after "<file>: ").
BAD = [
    ("unknown-key", lambda t: t + "colour: red\n", ["colour: unknown key; expected one of: "]),
    (
        "apex-below-obstacle",
        lambda t: t.replace("[[[1.0, 0.32], [1.3, 0.32]]]", "[[[1.0, 0.32], [1.3, 0.7]]]"),
        ["hopper.apex_height: must be above every obstacle endpoint (task.obstacle[0] reaches y = 0.7)"],
    ),
    (
        "non-finite",
        lambda t: t.replace("x: [-1.0, 2.0]", "x: [-1.0, .inf]"),
        ["task.domain.x[1]: must be finite, got inf"],
    ),
    ("max-steps-0", lambda t: t.replace("max_steps: 3", "max_steps: 0"), ["task.max_steps: must be an integer >= 1, got 0"]),
    ("yaml-syntax", lambda t: t.replace("accel_limits: [-0.5, 0.5]}", "accel_limits: [-0.5, 0.5]"), ["invalid YAML at line"]),
    (
        "huge-integer",
        lambda t: t.replace("stance_time: 0.2", "stance_time: " + "9" * 401),
        ["hopper.stance_time: must be at most 1e+15 in magnitude, got an integer of 401 digits"],
    ),
    (
        "max-steps-huge",
        lambda t: t.replace("max_steps: 3", "max_steps: 9223372036854775808"),
        ["task.max_steps: must be at most 10000, got 9223372036854775808"],
    ),
    ("deep", lambda t: t + "description: " + "[" * 1000 + "]" * 1000 + "\n", ["description: nested deeper than 64 levels at line"]),
]


def _write_bad(folder: Path, tiny_text: str, edit: Any) -> Path:
    path = folder / "bad.yaml"
    text = edit(tiny_text)
    assert text != tiny_text
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("edit, fragments", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_compute_bad_scenario(tmp_path: Path, tiny_text: str, monkeypatch: pytest.MonkeyPatch, edit: Any, fragments: list[str]) -> None:
    _write_bad(tmp_path, tiny_text, edit)
    monkeypatch.chdir(tmp_path)
    line = assert_error(invoke("compute", "bad.yaml"), *fragments)
    assert line.startswith("navreach: error: bad.yaml: ")
    assert h5_files(tmp_path) == []
    # The same file given with -o, and to validate.
    assert_error(invoke("compute", "bad.yaml", "-o", "out.h5"), *fragments)
    assert h5_files(tmp_path) == []
    assert_error(invoke("validate", "bad.yaml"), *fragments)


def test_compute_missing_scenario_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    line = assert_error(invoke("compute", "nofile.yaml"), "cannot read file")
    assert line.startswith("navreach: error: nofile.yaml: cannot read file: ")
    assert h5_files(tmp_path) == []
    assert_error(invoke("validate", "nofile.yaml"), "nofile.yaml: cannot read file")


def test_compute_scenario_that_is_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "latin1.yaml"
    path.write_bytes("name: caf\u00e9\n".encode("latin-1"))
    assert_error(invoke("compute", path, "-o", tmp_path / "x.h5"), f"{path}: cannot read file: not UTF-8 text")
    assert h5_files(tmp_path) == []


@pytest.mark.parametrize("edit, fragments", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_compute_validates_every_scenario_before_computing_any(
    tmp_path: Path, tiny_file: Path, tiny_text: str, edit: Any, fragments: list[str]
) -> None:
    bad = _write_bad(tmp_path, tiny_text, edit)
    assert_error(invoke("compute", tiny_file, bad, "-o", tmp_path), f"{bad}: ", *fragments)
    assert h5_files(tmp_path) == []


def test_compute_scenario_whose_goal_misses_the_domain_writes_nothing(tmp_path: Path, tiny_file: Path) -> None:
    """A goal outside D is a scenario error ("nothing to reach"): it too must stop the run
    before any result file is written."""
    bad = tmp_path / "nogoal.yaml"
    bad.write_text(NOGOAL_YAML, encoding="utf-8")
    assert_error(invoke("compute", bad, "-o", tmp_path / "x.h5"), f"{bad}: goal: the goal set G does not meet the domain D")
    assert h5_files(tmp_path) == []
    result = invoke("compute", tiny_file, bad, "-o", tmp_path)
    assert result.exit_code == 1
    assert h5_files(tmp_path) == [], "the first scenario was written although the second is invalid"
    assert_error(result, f"{bad}: goal: ")


def test_validate_scenario_whose_goal_misses_the_domain(tmp_path: Path) -> None:
    """``validate`` must reject what ``compute`` rejects as a scenario error."""
    bad = tmp_path / "nogoal.yaml"
    bad.write_text(NOGOAL_YAML, encoding="utf-8")
    assert_error(invoke("validate", bad), f"{bad}: goal: the goal set G does not meet the domain D")


def test_compute_failure_leaves_an_existing_output_alone(tmp_path: Path, tiny_file: Path, tiny_text: str) -> None:
    target = tmp_path / "out.h5"
    target.write_bytes(b"precious")
    bad = _write_bad(tmp_path, tiny_text, BAD[0][1])
    assert_error(invoke("compute", bad, "-o", target))
    assert target.read_bytes() == b"precious"


def test_compute_output_in_missing_folder_is_made(tmp_path: Path, tiny_file: Path) -> None:
    target = tmp_path / "nope" / "deeper" / "x.h5"
    assert invoke("compute", "-q", tiny_file, "-o", target).exit_code == 0
    assert target.is_file()


def test_compute_output_through_a_file_is_refused_before_work(tmp_path: Path, tiny_file: Path) -> None:
    (tmp_path / "notes.txt").write_text("x", encoding="utf-8")
    target = tmp_path / "notes.txt" / "x.h5"
    assert_error(invoke("compute", tiny_file, "-o", target), f"{target}: cannot write: {tmp_path / 'notes.txt'} is a file, not a folder")


def test_endpoints_out_of_order_warn_and_go_on(tmp_path: Path, tiny_text: str) -> None:
    path = tmp_path / "reversed.yaml"
    path.write_text(tiny_text.replace("[[[1.0, 0.32], [1.3, 0.32]]]", "[[[1.3, 0.32], [1.0, 0.32]]]"), encoding="utf-8")
    warning = (
        f"navreach: warning: {path}: task.obstacle[0]: endpoints were not in lexicographic order; "
        "reordered to [[1.0, 0.32], [1.3, 0.32]]"
    )
    result = invoke("compute", path, "-o", tmp_path / "r.h5")
    assert result.exit_code == 0, result.stderr
    assert result.stderr.splitlines() == [warning]
    assert "computed up to K = 3" in result.stdout
    assert read_result(tmp_path / "r.h5").sets.K == 3
    quiet = invoke("compute", path, "-o", tmp_path / "r.h5", "-q")
    assert quiet.exit_code == 0 and quiet.stdout == ""
    assert quiet.stderr.splitlines() == [warning]
    checked = invoke("validate", path)
    assert checked.exit_code == 0
    assert checked.stderr.splitlines() == [warning]


# --------------------------------------------------------------------------------------
# validate
# --------------------------------------------------------------------------------------


def test_validate_ok(tmp_path: Path, tiny_file: Path) -> None:
    result = invoke("validate", tiny_file, SCENARIOS / "double_integrator.yaml", SCENARIOS / "gap-robust.yaml")
    assert result.exit_code == 0, result.stderr
    assert result.stderr == ""
    assert result.stdout.splitlines() == [
        f"{tiny_file}: ok (hopper scenario 'tiny', K = 3)",
        f"{SCENARIOS / 'double_integrator.yaml'}: ok (affine scenario 'double-integrator', K = 10)",
        f"{SCENARIOS / 'gap-robust.yaml'}: ok (hopper scenario 'gap-robust', K = 20, robust to its disturbance W)",
    ]
    assert h5_files(tmp_path) == []


def test_validate_bad_file(tmp_path: Path, tiny_file: Path, tiny_text: str) -> None:
    bad = _write_bad(tmp_path, tiny_text, BAD[3][1])
    result = invoke("validate", tiny_file, bad)
    assert result.exit_code == 1
    assert result.stdout.splitlines() == [f"{tiny_file}: ok (hopper scenario 'tiny', K = 3)"]
    assert result.stderr.splitlines() == [f"navreach: error: {bad}: task.max_steps: must be an integer >= 1, got 0"]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_validate_refuses_a_fifo_and_a_device(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)

    def expire(signum: int, frame: Any) -> None:
        raise TimeoutError("validate is still reading the FIFO")

    # A reader that regressed would wait for a writer forever; the alarm turns that into a failure.
    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(20)
    try:
        result = invoke("validate", fifo)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    assert_error(result, f"{fifo}: cannot read file: it is a FIFO, not a regular file")
    assert_error(invoke("validate", os.devnull), f"{os.devnull}: cannot read file: it is a character device, not a regular file")


def test_compute_max_steps_above_the_bound(tmp_path: Path, tiny_file: Path) -> None:
    assert_usage_error(invoke("compute", tiny_file, "--max-steps", "10001", "-o", tmp_path / "x.h5"), "--max-steps", "less than or equal to 10000")
    assert h5_files(tmp_path) == []
    # The library refuses it as well, naming the key.
    from navreach.scenario import load_scenario

    with pytest.raises(ScenarioError, match="max_steps: must be at most 10000, got 10001"):
        load_scenario(tiny_file).with_max_steps(10001)


def test_validate_without_files_is_a_usage_error() -> None:
    assert_usage_error(invoke("validate"), "Missing argument")


# --------------------------------------------------------------------------------------
# info
# --------------------------------------------------------------------------------------


def test_info(tiny_h5: Path, tiny_text: str, tiny_read: ReachResult) -> None:
    result = invoke("info", tiny_h5)
    assert result.exit_code == 0, result.stderr
    assert result.stderr == ""
    lines = result.stdout.splitlines()
    assert lines[0].split()[:3] == ["k", "R", "pieces"]
    assert [line.split()[0] for line in lines[1:5]] == ["0", "1", "2", "3"]
    assert lines[5] == "computed up to K = 3 (max_steps) without reaching a fixed point (--max-steps goes further)"
    fields = dict(line.split(": ", 1) for line in lines[6:])
    assert fields["scenario sha256"] == hashlib.sha256(tiny_text.encode("utf-8")).hexdigest()
    assert fields["arithmetic"] == "float"
    assert fields["max_steps"] == "3"
    assert fields["state"] == "x [m], xdot [m/s]"
    assert fields["controls"] == "u"
    assert fields["scenario"].startswith("tiny (hopper) from ")
    assert fields["G, O pieces"] == f"{len(tiny_read.problem.goal)}, {len(tiny_read.problem.obstacle)}"
    assert fields["sets"] == "nominal (R_k)"
    assert fields["computed by"].startswith(f"navreach {__version__} in ")


def test_info_exact_and_affine(tmp_path: Path, affine_h5: Path, tiny_file: Path) -> None:
    result = invoke("info", affine_h5)
    assert result.exit_code == 0, result.stderr
    assert "state: p [m], v [m/s]" in result.stdout and "controls: a" in result.stdout
    target = tmp_path / "exact.h5"
    assert invoke("compute", tiny_file, "--arithmetic", "exact", "-o", target, "-q").exit_code == 0
    assert "arithmetic: exact" in invoke("info", target).stdout.splitlines()


def test_info_on_a_text_file(tmp_path: Path) -> None:
    path = tmp_path / "x.h5"
    path.write_text("not a result\n", encoding="utf-8")
    assert_error(invoke("info", path), f"{path}: not an HDF5 file")


def test_info_on_a_foreign_hdf5_file(tmp_path: Path) -> None:
    path = tmp_path / "foreign.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("data", data=np.arange(3))
    assert_error(invoke("info", path), f"{path}: not a navreach result file")


def test_info_on_a_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "missing.h5"
    assert_error(invoke("info", path), f"{path}: no such file")


# --------------------------------------------------------------------------------------
# query
# --------------------------------------------------------------------------------------


def _one_report(result: Result) -> dict:
    assert result.exit_code == 0, (result.stderr, result.exception)
    assert result.stderr == ""
    lines = result.stdout.splitlines()
    assert len(lines) == 1
    report = json.loads(lines[0])
    assert list(report) == ["state", "region", "steps", "controls", "u"]
    return report


def test_query_one_state(tiny_h5: Path, tiny_read: ReachResult) -> None:
    q = reachable_state(tiny_read, 2)
    report = _one_report(invoke("query", tiny_h5, *[repr(v) for v in q]))
    assert report["state"] == q
    assert report["region"] == "reachable" and report["steps"] == 2
    assert report["controls"] and type(report["u"]) is float
    assert any(lo <= report["u"] <= hi for lo, hi in report["controls"])
    assert report == query_states(tiny_read, [q])[0].to_json()


@pytest.mark.parametrize(
    "args",
    [["--", "-0.5", "0.3"], ["-0.5", "0.3"], ["-.5", ".3"], ["-5e-1", "3e-1"]],
    ids=["double-dash", "bare-negative", "no-leading-zero", "exponent"],
)
def test_query_negative_components(tiny_h5: Path, tiny_read: ReachResult, args: list[str]) -> None:
    report = _one_report(invoke("query", tiny_h5, *args))
    assert report["state"] == [-0.5, 0.3]
    assert report == query_states(tiny_read, [[-0.5, 0.3]])[0].to_json()


def test_query_both_components_negative(tiny_h5: Path, tiny_read: ReachResult) -> None:
    report = _one_report(invoke("query", tiny_h5, "-0.2", "-1.0"))
    assert report == query_states(tiny_read, [[-0.2, -1.0]])[0].to_json()


def test_query_regions(tiny_h5: Path, tiny_read: ReachResult) -> None:
    _, goal = tiny_read.problem.goal.pieces[0].chebyshev()
    cases = {
        "goal": goal.astype(float).tolist(),
        "outside": [3.0, 0.0],
        "reachable": reachable_state(tiny_read, 1),
    }
    for region, q in cases.items():
        report = _one_report(invoke("query", tiny_h5, *[repr(v) for v in q]))
        assert report["region"] == region, q
    outside = _one_report(invoke("query", tiny_h5, "3.0", "0.0"))
    assert outside["controls"] is None and outside["steps"] is None


def test_query_points_file(tmp_path: Path, tiny_h5: Path, tiny_read: ReachResult) -> None:
    states = [reachable_state(tiny_read, 1), [-0.5, 0.3], [3.0, 0.0]]
    path = tmp_path / "points.csv"
    path.write_text("x,xdot\n" + "".join(f"{a!r},{b!r}\n" for a, b in states), encoding="utf-8")
    result = invoke("query", tiny_h5, "--points", path)
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    assert [json.loads(line) for line in lines] == [r.to_json() for r in query_states(tiny_read, states)]
    assert [json.loads(line)["region"] for line in lines] == ["reachable", "lost", "outside"]


def test_query_points_file_with_header_only(tmp_path: Path, tiny_h5: Path) -> None:
    path = tmp_path / "points.csv"
    path.write_text("x,xdot\n", encoding="utf-8")
    result = invoke("query", tiny_h5, "--points", path)
    assert result.exit_code == 0, result.stderr
    assert result.stdout == ""


@pytest.mark.parametrize(
    "state, message",
    [
        (["0.1"], "a state has 2 numbers (x xdot); got 1"),
        (["0.1", "0.2", "0.3"], "a state has 2 numbers (x xdot); got 3, not a multiple of 2"),
        (["abc", "0.3"], "state components must be numbers; got abc 0.3"),
        (["0.1", "1,5"], "state components must be numbers"),
        (["nan", "0.3"], "state components must be finite numbers"),
        (["0.1", "inf"], "state components must be finite numbers"),
        (["-inf", "0.3"], "state components must be finite numbers"),
    ],
)
def test_query_bad_state(tiny_h5: Path, state: list[str], message: str) -> None:
    assert_error(invoke("query", tiny_h5, *state), message)


def test_query_state_and_points_is_a_usage_error(tmp_path: Path, tiny_h5: Path) -> None:
    path = tmp_path / "points.csv"
    path.write_text("x,xdot\n0,0\n", encoding="utf-8")
    assert_usage_error(invoke("query", tiny_h5, "0.1", "0.2", "--points", path), "give a state or --points, not both")
    assert_usage_error(invoke("query", tiny_h5, "--points", path, "--", "-0.1", "0.2"), "not both")


def test_query_without_state_is_a_usage_error(tiny_h5: Path) -> None:
    assert_usage_error(invoke("query", tiny_h5), "give a state (its components) or --points FILE.csv")


@pytest.mark.parametrize(
    "text, message",
    [
        ("a,b\n0,0\n", "line 1: header must name the columns x,xdot (in any order); got a,b"),
        ("x,x\n0,0\n", "line 1: header must name the columns x,xdot (in any order); got x,x"),
        ("x,xdot\n" + "1" * 200_000 + ",0\n", "line 2: not CSV: field larger than field limit"),
        ("x,xdot\n0,0\n0.1,zero\n", "line 3: not a number: 0.1,zero"),
        ("x,xdot\n0,0,0\n", "line 2: expected 2 values, got 3"),
        ("x,xdot\nnan,0\n", "line 2: values must be finite"),
        ("", "empty points file"),
    ],
    ids=["header", "twice", "huge-field", "value", "columns", "nan", "empty"],
)
def test_query_bad_points_file(tmp_path: Path, tiny_h5: Path, text: str, message: str) -> None:
    path = tmp_path / "points.csv"
    path.write_text(text, encoding="utf-8")
    assert_error(invoke("query", tiny_h5, "--points", path), f"{path}: {message}")


def test_query_missing_points_file(tmp_path: Path, tiny_h5: Path) -> None:
    path = tmp_path / "none.csv"
    assert_error(invoke("query", tiny_h5, "--points", path), f"{path}: cannot read points file")


def test_query_missing_or_foreign_result_file(tmp_path: Path) -> None:
    missing = tmp_path / "R.h5"
    assert_error(invoke("query", missing, "0", "0"), f"{missing}: no such file")
    missing.write_text("x\n", encoding="utf-8")
    assert_error(invoke("query", missing, "0", "0"), f"{missing}: not an HDF5 file")


def test_query_exact_result(tmp_path: Path, tiny_file: Path, tiny_results: dict) -> None:
    target = tmp_path / "exact.h5"
    assert invoke("compute", tiny_file, "--arithmetic", "exact", "-o", target, "-q").exit_code == 0
    stored = read_result(target)
    q = reachable_state(stored, 1)
    report = _one_report(invoke("query", target, *[repr(v) for v in q]))
    assert report == query_states(stored, [q])[0].to_json()
    assert report["region"] == "reachable" and report["steps"] == 1
    assert all(type(v) is float for interval in report["controls"] for v in interval)


def test_query_affine_scenario(tmp_path: Path, affine_h5: Path) -> None:
    stored = read_result(affine_h5)
    assert stored.sets.K == 3 and stored.scenario.state_names == ("p", "v")
    report = _one_report(invoke("query", affine_h5, "0.6", "0"))
    assert report == query_states(stored, [[0.6, 0.0]])[0].to_json()
    assert report["region"] == "reachable" and report["steps"] == 1
    # p+ = p + v + a/2 in [-0.5, 0.5] and v+ = v + a in [-0.5, 0.5] from (0.6, 0): a in [-0.5, -0.2].
    assert np.allclose(report["controls"], [[-0.5, -0.2]], atol=1e-8)
    assert _one_report(invoke("query", affine_h5, "--", "-4", "-1.5"))["state"] == [-4.0, -1.5]
    assert_error(invoke("query", affine_h5, "0.6", "0", "1"), "a state has 2 numbers (p v); got 3, not a multiple of 2")
    points = tmp_path / "pv.csv"
    points.write_text("p,v\n0.6,0\n0,0\n", encoding="utf-8")
    result = invoke("query", affine_h5, "--points", points)
    assert result.exit_code == 0, result.stderr
    assert [json.loads(line)["region"] for line in result.stdout.splitlines()] == ["reachable", "goal"]
    points.write_text("x,xdot\n0,0\n", encoding="utf-8")
    assert_error(invoke("query", affine_h5, "--points", points), f"{points}: line 1: header must name the columns p,v (in any order); got x,xdot")


# --------------------------------------------------------------------------------------
# simulate --trials, --noise-mode and --noise W
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def robust_h5(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """scenarios/gap-robust.yaml with K = 6: the robust sets and, with --nominal, the nominal ones."""
    folder = tmp_path_factory.mktemp("robust")
    out = {}
    for kind, extra in (("robust", []), ("nominal", ["--nominal"])):
        target = folder / f"gap-{kind}.h5"
        result = invoke("compute", SCENARIOS / "gap-robust.yaml", "--max-steps", 6, *extra, "-o", target, "-q")
        assert result.exit_code == 0, result.stderr
        out[kind] = target
    return out


def _start_option(q: list[float]) -> str:
    return "--start=" + ",".join(repr(v) for v in q)


def test_simulate_trials_prints_one_summary_block(robust_h5: dict) -> None:
    from navreach.simulate import simulate_trials

    stored = read_result(robust_h5["robust"])
    q = reachable_state(stored, 4)
    result = invoke("simulate", robust_h5["robust"], _start_option(q), "--noise", "W", "--noise-mode", "vertices", "--trials", 8, "--seed", 3)
    assert result.exit_code == 0, (result.stdout, result.stderr)
    assert result.stderr == ""
    summary = simulate_trials(stored, q, "navreach", 8, None, "W", 3, "vertices")
    low, median, high = summary.stride_range
    histogram = ", ".join(f"{s}: {n}" for s, n in summary.stride_histogram)
    assert result.stdout.splitlines() == [
        f"trials: 8 from x={q[0]:.4f} xdot={q[1]:.4f}, policy navreach, robust sets, at most 16 strides",
        "noise: W (the scenario's disturbance set), vertices, seed 3",
        "outcomes: goal 8, obstacle 0, lost 0, outside 0, max-strides 0",
        "success rate: 1.000 (8 of 8 reach G)",
        f"strides to G: min {low}, median {median:g}, max {high} ({histogram})",
        f"worst margin: {summary.worst_margin:.6g}",
    ]
    assert high <= 4


def test_simulate_trials_writes_the_summary_json(tmp_path: Path, robust_h5: dict) -> None:
    from navreach.simulate import simulate_trials

    stored = read_result(robust_h5["nominal"])
    assert not stored.robust and stored.scenario.disturbance is not None
    q = reachable_state(stored, 5)
    target = tmp_path / "trials.json"
    result = invoke("simulate", robust_h5["nominal"], _start_option(q), "--noise", "0.01,0.01", "--trials", 12, "-o", target)
    assert result.exit_code == 0, result.stderr
    data = json.loads(target.read_text(encoding="utf-8"))
    assert data == simulate_trials(stored, q, trials=12, noise=[0.01, 0.01]).to_json()
    assert data["sets"] == "nominal" and data["noise"] == [0.01, 0.01] and data["noise_mode"] == "uniform"
    assert sum(data["outcomes"].values()) == 12
    lines = result.stdout.splitlines()
    assert len(lines) == 6 and lines[1] == "noise: x +-0.01, xdot +-0.01, uniform, seed 0"
    assert lines[2] == "outcomes: " + ", ".join(f"{k} {v}" for k, v in data["outcomes"].items())
    assert [p.name for p in tmp_path.iterdir()] == ["trials.json"]
    # A policy without margins.
    lines = _ok_lines(invoke("simulate", robust_h5["nominal"], _start_option(q), "--policy", "max-accel", "--trials", 2))
    assert lines[-1] == "worst margin: -" and lines[0].endswith("policy max-accel, nominal sets, at most 16 strides")


def _ok_lines(result: Result) -> list[str]:
    assert result.exit_code == 0, (result.stdout, result.stderr)
    return result.stdout.splitlines()


def test_simulate_noise_mode_without_trials_keeps_the_run_file(tmp_path: Path, robust_h5: dict) -> None:
    from navreach.simulate import simulate as run_closed_loop

    stored = read_result(robust_h5["robust"])
    q = reachable_state(stored, 3)
    target = tmp_path / "run.json"
    lines = _ok_lines(invoke("simulate", robust_h5["robust"], _start_option(q), "--noise", "W", "--noise-mode", "adversarial", "-o", target))
    run = run_closed_loop(stored, q, noise="W", noise_mode="adversarial")
    data = json.loads(target.read_text(encoding="utf-8"))
    assert list(data) == ["format", "policy", "start", "apex_states", "controls", "outcome", "strides", "scenario", "scenario_sha256", "noise", "noise_mode", "seed", "trial",
                          "stages", "hit", "heights", "regions"]
    assert data["noise"] == "W" and data["noise_mode"] == "adversarial" and data["scenario_sha256"] == stored.scenario.sha256
    assert data == run.to_json() and run.outcome == "goal" and run.strides <= 3
    assert len(lines) == run.strides + 2 and lines[0].startswith("stride 0: x=") and lines[-1].startswith("outcome: goal after")


def test_simulate_trials_with_a_progress_bar(robust_h5: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    """On a terminal the progress bar (on stderr) must not change the summary."""
    q = reachable_state(read_result(robust_h5["robust"]), 2)
    args = ["simulate", robust_h5["robust"], _start_option(q), "--noise", "W", "--trials", 5]
    plain_lines = _ok_lines(invoke(*args))
    screen = io.StringIO()
    monkeypatch.setattr(cli, "err", Console(file=screen, force_terminal=True, width=80))
    assert _ok_lines(invoke(*args)) == plain_lines


def test_simulate_trials_errors(tmp_path: Path, robust_h5: dict, tiny_h5: Path) -> None:
    target = tmp_path / "trials.json"
    assert_error(
        invoke("simulate", tiny_h5, "--start=-0.5,0.3", "--noise", "W", "--trials", 3, "-o", target),
        "noise W is the scenario's disturbance set, but scenario 'tiny' has no disturbance key",
    )
    assert_error(invoke("simulate", tiny_h5, "--start=-0.5,0.3", "--noise", "W"), "has no disturbance key")
    assert_error(invoke("simulate", tiny_h5, "--start=-0.5,0.3", "--noise-mode", "vertices", "--trials", 3), "noise mode vertices needs noise")
    assert_error(invoke("simulate", tiny_h5, "--start=-0.5,0.3", "--noise", "w"), "--noise takes 2 comma-separated half-widths (x,xdot) or W (the scenario's disturbance set); got w")
    assert_error(
        invoke("simulate", tiny_h5, "--start=-0.5,0.3", "--noise", "W", "--trials", 2, "-o", tmp_path / "no" / "trials.json"),
        "has no disturbance key",
    )
    assert list(tmp_path.iterdir()) == []  # the folder of a failed output is not made
    assert_usage_error(invoke("simulate", tiny_h5, "--start=-0.5,0.3", "--trials", 0), "--trials")
    assert_usage_error(invoke("simulate", tiny_h5, "--start=-0.5,0.3", "--noise-mode", "gaussian"), "--noise-mode")
    text = plain(invoke("simulate", "--help").stdout)
    assert "--trials" in text and "--noise-mode" in text and "adversarial" in text


# --------------------------------------------------------------------------------------
# robust results: compute, --nominal, info
# --------------------------------------------------------------------------------------


def test_compute_robust_and_nominal_from_one_scenario(tmp_path: Path, tiny_text: str) -> None:
    path = tmp_path / "tiny-robust.yaml"
    path.write_text(tiny_text + "disturbance: {x: [-0.01, 0.01], xdot: [-0.01, 0.01]}\n", encoding="utf-8")
    result = invoke("compute", path, "-o", tmp_path / "robust.h5")
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[1].split() == ["k", "C", "pieces", "C", "area", "P", "pieces", "P", "area", "P", "vertices", "E", "area"]
    robust = read_result(tmp_path / "robust.h5")
    assert robust.robust
    for k, line in enumerate(lines[2 : 2 + robust.sets.K + 1]):
        assert float(line.split()[-1]) == pytest.approx(robust.targets[k].volume(), rel=1e-5)
    assert invoke("compute", path, "--nominal", "-o", tmp_path / "nominal.h5", "-q").exit_code == 0
    nominal = read_result(tmp_path / "nominal.h5")
    assert not nominal.robust and nominal.scenario.sha256 == robust.scenario.sha256
    info = invoke("info", tmp_path / "robust.h5").stdout
    assert "sets: robust (C_k) against w in W, 4 vertices, bounding box x in [-0.01, 0.01], xdot in [-0.01, 0.01]" in info
    info = invoke("info", tmp_path / "nominal.h5").stdout
    assert "sets: nominal (R_k; the scenario's disturbance was left out with --nominal)" in info


def test_compute_robust_fixed_point_says_the_sets_stopped_growing(tmp_path: Path, tiny_text: str) -> None:
    path = tmp_path / "wide-error.yaml"
    text = tiny_text.replace("max_steps: 3", "max_steps: 30") + "disturbance: {x: [-0.02, 0.02], xdot: [-0.03, 0.03]}\n"
    path.write_text(text, encoding="utf-8")
    result = invoke("compute", path, "-o", tmp_path / "r.h5")
    assert result.exit_code == 0, result.stderr
    K = read_result(tmp_path / "r.h5").sets.K
    assert f"stopped at k = {K}: C_{K} = C_{K - 1}, so the robust sets have stopped growing (fixed point)" in result.stdout


def test_compute_bad_disturbance_writes_nothing(tmp_path: Path, tiny_text: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(tiny_text + "disturbance: {x: [0.01, -0.01], xdot: [0, 0]}\n", encoding="utf-8")
    result = invoke("compute", path, "-o", tmp_path / "r.h5")
    assert result.exit_code == 1
    assert result.stderr.strip() == f"navreach: error: {path}: disturbance.x: empty interval: lo = 0.01 is above hi = -0.01"
    assert h5_files(tmp_path) == []


# --------------------------------------------------------------------------------------
# Outputs never replace inputs, and never replace a device or FIFO with a regular file


def test_compute_refuses_to_write_over_its_scenario(tmp_path: Path, tiny_file: Path) -> None:
    before = tiny_file.read_bytes()
    assert_error(invoke("compute", tiny_file, "-o", tiny_file, "-q"), str(tiny_file), "refusing to write over an input")
    link = tmp_path / "link.h5"
    link.symlink_to(tiny_file)
    assert_error(invoke("compute", tiny_file, "-o", link, "-q"), "refusing to write over an input")
    hard = tmp_path / "hard.h5"
    hard.hardlink_to(tiny_file)
    assert_error(invoke("compute", tiny_file, "-o", hard, "-q"), "refusing to write over an input")
    assert tiny_file.read_bytes() == before and link.is_symlink()


def test_simulate_plot_and_export_refuse_to_write_over_their_inputs(tmp_path: Path, tiny_h5: Path) -> None:
    copy = tmp_path / "tiny.h5"
    copy.write_bytes(tiny_h5.read_bytes())
    before = copy.read_bytes()
    assert_error(invoke("simulate", copy, "--start=-0.5,0.3", "-o", copy), "refusing to write over an input")
    run = tmp_path / "run.json"
    assert invoke("simulate", copy, "--start=-0.5,0.3", "-o", run).exit_code == 0
    run_before = run.read_bytes()
    assert_error(invoke("plot", copy, "-o", copy), "refusing to write over an input")
    renamed = tmp_path / "run.png"
    renamed.write_bytes(run_before)
    assert_error(invoke("plot", copy, "--run", renamed, "-o", renamed), "refusing to write over an input")
    named = tmp_path / "tiny.c"
    named.write_bytes(before)
    assert_error(invoke("export-firmware", named, "-o", tmp_path, "--prefix", "tiny"), "refusing to write over an input")
    assert copy.read_bytes() == before and named.read_bytes() == before and run.read_bytes() == run_before


def test_compute_into_a_fifo_streams_and_keeps_the_fifo(tmp_path: Path, tiny_file: Path) -> None:
    import os
    import threading

    fifo = tmp_path / "pipe.h5"
    os.mkfifo(fifo)
    received: list[bytes] = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()), daemon=True)
    reader.start()
    result = invoke("compute", tiny_file, "-o", fifo, "-q")
    reader.join(timeout=60)
    assert result.exit_code == 0, result.stderr
    assert fifo.is_fifo()
    assert received and received[0].startswith(b"\x89HDF\r\n\x1a\n")
    copy = tmp_path / "copy.h5"
    copy.write_bytes(received[0])
    assert read_result(copy).max_steps == 3


def test_compute_into_a_null_device_keeps_the_device(tmp_path: Path, tiny_file: Path) -> None:
    import os
    import stat

    null = tmp_path / "null"
    try:
        os.mknod(null, 0o666 | stat.S_IFCHR, os.makedev(1, 3))  # a private /dev/null
    except (PermissionError, OSError) as exc:
        pytest.skip(f"cannot make a device node here: {exc}")
    result = invoke("compute", tiny_file, "-o", null, "-q")
    assert result.exit_code == 0, result.stderr
    assert stat.S_ISCHR(null.stat().st_mode)
    assert h5_files(tmp_path) == []


def test_compute_says_how_many_cdd_operations_were_retried_exactly(tmp_path: Path, tiny_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from navreach.geometry import enumeration

    def fail(*args, **kwargs):
        raise RuntimeError("*Error: Numerical inconsistency is found.  Use the GMP exact arithmetic.")

    monkeypatch.setattr(enumeration.cdd, "polyhedron_from_matrix", fail)  # float cdd only
    result = invoke("compute", tiny_file, "-o", tmp_path / "out.h5")
    assert result.exit_code == 0, result.stderr
    line = result.stdout.splitlines()[-1]
    assert re.fullmatch(r"[1-9][0-9]* cdd operations retried in exact arithmetic", line), line
    assert read_result(tmp_path / "out.h5").sets.K == 3


# --------------------------------------------------------------------------------------
# One error boundary: bugs, signals, and what a killed run leaves behind


def test_an_internal_error_is_one_line_that_asks_for_a_report(tiny_h5: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import navreach.store

    def broken(path: Any) -> Any:
        raise RuntimeError("a bug\nover two lines")

    monkeypatch.setattr(navreach.store, "read_result", broken)
    monkeypatch.setattr(navreach.store, "verify_result", broken)
    result = invoke("info", tiny_h5)
    assert result.exit_code == cli.EXIT_BUG
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("navreach: internal error: RuntimeError: a bug over two lines; please report")
    assert "Traceback" not in result.stderr
    debug = invoke("--debug", "info", tiny_h5)
    assert debug.exit_code == cli.EXIT_BUG and "Traceback" in debug.stderr and "RuntimeError: a bug" in debug.stderr


def _navreach() -> str:
    import shutil
    import sys

    found = Path(sys.executable).parent / "navreach"
    return str(found) if found.exists() else (shutil.which("navreach") or "navreach")


@pytest.mark.parametrize("signame, code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_signal_stops_compute_with_one_line_and_leaves_the_old_file(tmp_path: Path, signame: str, code: int) -> None:
    import signal
    import subprocess
    import time

    target = tmp_path / "gap-robust.h5"
    target.write_bytes(b"the old result")
    # The robust gap in exact arithmetic takes seconds: long enough to be interrupted.
    proc = subprocess.Popen(
        [_navreach(), "compute", str(SCENARIOS / "gap-robust.yaml"), "--arithmetic", "exact", "-q", "-o", str(target)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(1.5)
    proc.send_signal(getattr(signal, signame))
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == code, (out, err)
    assert out == "" and len(err.splitlines()) == 1 and err.startswith("navreach: interrupted"), err
    assert target.read_bytes() == b"the old result"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gap-robust.h5"]


def test_temporary_files_of_a_killed_run_are_removed_by_the_next(tmp_path: Path, tiny_file: Path) -> None:
    import subprocess

    target = tmp_path / "out.h5"
    dead = tmp_path / ".out.h5.999999999.0badc0de.tmp"  # no such pid
    dead.write_bytes(b"half a file")
    alive = subprocess.Popen(["sleep", "30"])
    try:
        live = tmp_path / f".out.h5.{alive.pid}.0badc0de.tmp"  # a writer still running
        live.write_bytes(b"being written")
        assert invoke("compute", tiny_file, "-o", target, "-q").exit_code == 0
        assert not dead.exists() and live.exists()
    finally:
        alive.kill()
        alive.wait()
    assert read_result(target).max_steps == 3


@pytest.mark.parametrize(
    "args",
    [
        ["simulate", "{h5}", "--start=-0.5,0.3", "--trials", "99999999999999999999"],
        ["simulate", "{h5}", "--start=-0.5,0.3", "--steps", "1000001"],
        ["simulate", "{h5}", "--start=-0.5,0.3", "--seed", "18446744073709551616"],
        ["compute", "{yaml}", "--max-steps", "10001"],
    ],
)
def test_numeric_options_have_documented_ranges(tiny_h5: Path, tiny_file: Path, args: list[str]) -> None:
    filled = [a.format(h5=tiny_h5, yaml=tiny_file) for a in args]
    assert_usage_error(invoke(*filled), "Input should be less than or equal to")


def test_noise_beyond_the_domain_is_one_line(tiny_h5: Path) -> None:
    assert_error(invoke("simulate", tiny_h5, "--start=-0.5,0.3", "--noise", "1e308,1e308"), "noise half-widths must be at most the size of D's box")


def test_query_several_states_and_points_from_stdin(tiny_h5: Path, tiny_read: ReachResult) -> None:
    many = invoke("query", tiny_h5, "--", "-0.5", "0.3", "0.5", "1.0")
    assert many.exit_code == 0, many.stderr
    rows = [json.loads(line) for line in many.stdout.splitlines()]
    assert [r["state"] for r in rows] == [[-0.5, 0.3], [0.5, 1.0]]
    piped = runner.invoke(app, ["query", str(tiny_h5), "--points", "-"], input="xdot,x\n0.3,-0.5\n1.0,0.5\n")
    assert piped.exit_code == 0, piped.stderr
    assert [json.loads(line) for line in piped.stdout.splitlines()] == rows


def test_query_prints_no_nan(tiny_h5: Path) -> None:
    result = invoke("query", tiny_h5, "--", "-0.5", "0.3")
    assert "NaN" not in result.stdout and "Infinity" not in result.stdout


# --------------------------------------------------------------------------------------
# info --verify, and damaged files in the commands that read results
# --------------------------------------------------------------------------------------

FIXTURES = Path(__file__).resolve().parent / "fixtures"


def test_info_verify(tmp_path: Path, tiny_h5: Path) -> None:
    result = invoke("info", tiny_h5, "--verify")
    assert result.exit_code == 0, result.stderr
    assert result.stderr == ""
    assert re.fullmatch(
        rf"{re.escape(str(tiny_h5))}: verified: format 5, \d+ groups, \d+ datasets, "
        r"the SHA-256 of every dataset and attribute matches\n",
        result.stdout,
    ), result.stdout
    fields = dict(line.split(": ", 1) for line in invoke("info", tiny_h5).stdout.splitlines()[6:])
    with h5py.File(tiny_h5, "r") as f:
        digest = f.attrs["content_sha256"]
    assert fields["digest"] == f"the SHA-256 of every dataset and attribute matches (content_sha256 {digest})"

    old = FIXTURES / "format-v2-tiny-float.h5"
    result = invoke("info", old, "--verify")
    assert result.exit_code == 0, result.stderr
    assert result.stdout.startswith(f"{old}: no digest (written by navreach format 2): layout and values checked only (")
    assert len(result.stdout.splitlines()) == 1
    fields = dict(line.split(": ", 1) for line in invoke("info", old).stdout.splitlines()[6:])
    assert fields["digest"] == "none (written by navreach format 2): layout and values checked only"

    edited = tmp_path / "edited.h5"
    edited.write_bytes(tiny_h5.read_bytes())
    with h5py.File(edited, "r+") as f:
        f["sets/R/b"][-1] += 0.01
    for args in (["--verify"], []):
        assert_error(invoke("info", edited, *args), f"{edited}: /sets/R/b: digest mismatch")


@pytest.mark.parametrize("source", ["computed", "format 2"])
def test_query_never_prints_nan_from_a_damaged_control_set(tmp_path: Path, tiny_h5: Path, source: str) -> None:
    """NaN in U once came out as ``"controls": [[NaN, NaN]]`` (not JSON) with exit 0; now
    the file does not load, with or without a digest."""
    original = tiny_h5 if source == "computed" else FIXTURES / "format-v2-tiny-float.h5"
    damaged = tmp_path / "nan.h5"
    damaged.write_bytes(original.read_bytes())
    with h5py.File(damaged, "r+") as f:
        f["sets/U/vertices"][...] = np.nan
        f["sets/U/b"][0] = np.nan
    result = invoke("query", damaged, "--", -0.5, 0.3)
    line = assert_error(result, f"{damaged}: /sets/U/b: element (0,) is nan, not finite")
    assert "NaN" not in result.stdout + line


def test_a_scenario_file_name_that_is_not_utf8(tmp_path: Path, tiny_text: str) -> None:
    import os

    name = os.fsdecode(b"tiny\xff.yaml")  # a byte that is not UTF-8, as a surrogate
    path = tmp_path / name
    path.write_text(tiny_text, encoding="utf-8")
    target = tmp_path / "out.h5"
    assert invoke("compute", path, "-o", target, "-q").exit_code == 0
    assert read_result(target).scenario.source.endswith("tiny\ufffd.yaml")


# --------------------------------------------------------------------------------------
# obstacle courses: compute, info and validate; the other commands refuse them
# --------------------------------------------------------------------------------------

COURSE_FILE = SCENARIOS / "course-gap-hurdle.yaml"


@pytest.fixture(scope="module")
def course_h5(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The bundled course computed once by ``navreach compute`` (float)."""
    target = tmp_path_factory.mktemp("course") / "course.h5"
    result = invoke("compute", COURSE_FILE, "-o", target, "-q")
    assert result.exit_code == 0, result.stderr
    return target


#: What compute and info print for the bundled course, stage by stage.
COURSE_LINES = [
    "stage 0: start, gap next (direction 1), then stage 1; leap area 0.220351, avoid area 9.36325",
    "stage 0 deadlock area 0.205658 (13 pieces): gap alone can be crossed from 3.16075, the course finished from 2.95509",
    "stage 1: gap crossed, hurdle next (direction 1), the course ends beyond it; leap area 0.156923, avoid area 13.614",
    "stage 1 deadlock area 0 (0 pieces): hurdle alone can be crossed from 0.588526, the course finished from 0.588526",
]


def test_compute_prints_every_stage_and_its_deadlock_area(tmp_path: Path) -> None:
    target = tmp_path / "c.h5"
    result = invoke("compute", COURSE_FILE, "-o", target)
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0] == f"course-gap-hurdle: {COURSE_FILE} -> {target}"
    for line in COURSE_LINES:
        assert line in lines, line
    # One table per stage: k = 0 .. 24 with the pieces and areas of R_k and P_k.
    assert plain(lines[2]) == "k R pieces R area P pieces P area P vertices"
    assert plain(lines[3]) == "0 0 0 0 0 0"
    assert plain(lines[4]) == "1 1 0.115131 1 0.115131 5"
    assert lines[-1].startswith("stopped at k = 24: every stage's R_24 = R_23, so no new R_k can appear (fixed point); float arithmetic, ")
    assert isinstance(read_result(target), CourseResult)


def test_info_of_a_course(course_h5: Path) -> None:
    result = invoke("info", course_h5)
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    for line in COURSE_LINES + [
        "stopped at k = 24: every stage's R_24 = R_23, so no new R_k can appear (fixed point)",
        f"scenario: course-gap-hurdle (hopper course) from {COURSE_FILE}",
        "stages: 0: gap (direction 1), 1: hurdle (direction 1)",
        "sets: nominal course (R^(s)_k per stage)",
        "max_steps: 30",
    ]:
        assert line in lines, line


def test_validate_a_course() -> None:
    result = invoke("validate", COURSE_FILE)
    assert result.exit_code == 0, result.stderr
    assert result.stdout.splitlines() == [f"{COURSE_FILE}: ok (hopper course 'course-gap-hurdle' of 2 obstacles: gap, hurdle; K = 30)"]


def test_plot_compares_a_course_only_with_a_course(tmp_path: Path, course_h5: Path, tiny_h5: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    for first, second in ((tiny_h5, course_h5), (course_h5, tiny_h5)):
        line = assert_error(invoke("plot", first, "--compare", second, "-o", out / "c.png"), f"{tiny_h5}: cannot compare a one-obstacle result with the course in {course_h5}")
        assert line.endswith("a course is compared with a course, stage by stage")
    assert list(out.iterdir()) == []


def test_query_a_course_by_stage(tmp_path: Path, course_h5: Path) -> None:
    result = invoke("query", course_h5, "--", "-0.5", "0.3", "0.45", "0.9")
    assert result.exit_code == 0, result.stderr
    start, deadlocked = (json.loads(line) for line in result.stdout.splitlines())
    assert list(start) == ["state", "stage", "region", "steps", "next_stage", "controls", "u"]
    assert (start["stage"], start["region"], start["steps"], start["next_stage"]) == (0, "reachable", 7, 0)
    assert start["u"] is not None and start["controls"][0][1] == 0.5
    assert (deadlocked["region"], deadlocked["steps"], deadlocked["u"]) == ("deadlock", None, None)
    result = invoke("query", course_h5, "--stage", "1", "2.05", "0.5")
    assert result.exit_code == 0, result.stderr
    over = json.loads(result.stdout)
    assert (over["stage"], over["region"], over["steps"], over["next_stage"]) == (1, "goal", 0, 2)
    points = tmp_path / "p.csv"
    points.write_text("xdot,stage,x\n0.3,0,-0.5\n0.5,1,2.05\n", encoding="utf-8")
    result = invoke("query", course_h5, "--points", points)
    assert result.exit_code == 0, result.stderr
    rows = [json.loads(line) for line in result.stdout.splitlines()]
    assert [(r["state"], r["stage"], r["region"]) for r in rows] == [([-0.5, 0.3], 0, "reachable"), ([2.05, 0.5], 1, "goal")]
    # Without a stage column --stage gives the stage of every row.
    points.write_text("x,xdot\n2.05,0.5\n", encoding="utf-8")
    result = invoke("query", course_h5, "--points", points, "--stage", "1")
    assert result.exit_code == 0, result.stderr
    assert json.loads(result.stdout)["region"] == "goal"


def test_query_of_a_one_obstacle_result_is_unchanged_by_stage_0(tiny_h5: Path) -> None:
    plain_rows = invoke("query", tiny_h5, "--", "-0.5", "0.3")
    staged = invoke("query", tiny_h5, "--stage", "0", "--", "-0.5", "0.3")
    assert plain_rows.exit_code == staged.exit_code == 0
    assert staged.stdout == plain_rows.stdout and "stage" not in plain_rows.stdout
    assert_usage_error(invoke("query", tiny_h5, "--stage", "1", "--", "-0.5", "0.3"), "--stage", "stage 1 is out of range: a one-obstacle result has the one stage 0")


@pytest.mark.parametrize(
    ("rows", "fragment"),
    [
        ("x,xdot,stage\n0.0,0.3,0.5\n", "line 2: column stage: a stage is an integer from 0 to 1; got '0.5'"),
        ("x,xdot,stage\n0.0,0.3,one\n", "line 2: column stage: a stage is an integer from 0 to 1; got 'one'"),
        ("x,xdot,stage\n0.0,0.3,-1\n", "line 2: column stage: a stage is an integer from 0 to 1; got '-1'"),
        ("x,xdot,stage\n0.0,0.3,0\n0.0,0.3,2\n", "line 3: column stage: stage 2 is out of range (stages 0 to 1)"),
        ("x,xdot,stage\n0.0,0.3\n", "line 2: expected 3 values, got 2"),
        ("x,xdot,stage,stage\n0.0,0.3,0,0\n", "line 1: header must name the columns x,xdot and optionally stage"),
    ],
    ids=["fraction", "word", "negative", "out-of-range", "short", "two-stage-columns"],
)
def test_bad_stage_columns_are_one_line_errors(tmp_path: Path, course_h5: Path, rows: str, fragment: str) -> None:
    points = tmp_path / "p.csv"
    points.write_text(rows, encoding="utf-8")
    assert_error(invoke("query", course_h5, "--points", points), f"{points}: {fragment}")


def test_query_stage_out_of_range_is_a_usage_error(tmp_path: Path, course_h5: Path) -> None:
    assert_usage_error(invoke("query", course_h5, "--stage", "2", "--", "0.0", "0.3"), "--stage", "stage 2 is out of range: a course of 2 obstacles has stages 0 to 1")
    assert_usage_error(invoke("query", course_h5, "--stage", "-1", "--", "0.0", "0.3"), "--stage")
    points = tmp_path / "p.csv"
    points.write_text("x,xdot,stage\n0.0,0.3,1\n", encoding="utf-8")
    assert_error(invoke("query", course_h5, "--points", points, "--stage", "0"), "the file has a stage column: give --stage or the column, not both")


def _course_cases():
    from test_scenario import COURSE_CASES, course_changed

    cases = [(case_id, course_changed(edit), key) for case_id, edit, key, _ in COURSE_CASES]
    # What only the geometry tells: no state of D leaps over the gap forwards.
    # (The start moves into the narrowed domain, so that only the leap set is wrong.)
    text = re.sub(r"^start: .*$", "start: {x: -0.4, xdot: -0.3}", COURSE_FILE.read_text(encoding="utf-8"), flags=re.M)
    cases.append(("leap-set-outside-domain", text.replace("xdot: [-1.5, 1.5]", "xdot: [-1.5, -0.1]"), "task.obstacles[0]"))
    return cases


@pytest.mark.parametrize(("text", "key"), [c[1:] for c in _course_cases()], ids=[c[0] for c in _course_cases()])
def test_every_malformed_course_is_one_line_naming_file_and_key(tmp_path: Path, text: str, key: str) -> None:
    path = tmp_path / "course.yaml"
    path.write_text(text, encoding="utf-8")
    target = tmp_path / "course.h5"
    assert_error(invoke("compute", path, "-o", target), f"navreach: error: {path}: {key}: ")
    assert h5_files(tmp_path) == []
    assert_error(invoke("validate", path), f"navreach: error: {path}: {key}: ")


# --------------------------------------------------------------------------------------
# apex-height modes: compute, info and validate; the commands that cannot read them refuse
# --------------------------------------------------------------------------------------

#: The tiny gap with a second apex height (K = 3).
HEIGHTS_TEXT = """\
name: two-heights
hopper: {apex_heights: [0.65, 0.85], max_height_change: 0.2, touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]}
task:
  direction: 1
  obstacle: [[[1.0, 0.32], [1.3, 0.32]]]
  domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}
  max_steps: 3
start: {x: -0.5, xdot: 0.3, height: 0.85}
"""


@pytest.fixture(scope="module")
def heights_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The scenario file and its result, computed once by ``navreach compute`` (float)."""
    folder = tmp_path_factory.mktemp("heights")
    scenario = folder / "two-heights.yaml"
    scenario.write_text(HEIGHTS_TEXT, encoding="utf-8")
    target = folder / "two-heights.h5"
    result = invoke("compute", scenario, "-o", target, "-q")
    assert result.exit_code == 0, result.stderr
    return scenario, target


#: What compute and info print for the two heights, height by height.
HEIGHT_LINES = [
    "height 0: apex at 0.65 m, next apex at 0.65, 0.85 m; goal area 0.220351, obstacle area 3.36325",
    "height 0 winning area 1.76405 (8 pieces)",
    "height 1: apex at 0.85 m, next apex at 0.65, 0.85 m; goal area 0.358055, obstacle area 3.38155",
    "height 1 winning area 1.83767 (8 pieces)",
]


def test_compute_prints_every_height(tmp_path: Path, heights_files: tuple[Path, Path]) -> None:
    scenario, _ = heights_files
    target = tmp_path / "h.h5"
    result = invoke("compute", scenario, "-o", target)
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0] == f"two-heights: {scenario} -> {target}"
    for line in HEIGHT_LINES:
        assert line in lines, line
    assert plain(lines[2]) == "k R pieces R area P pieces P area P vertices"
    assert plain(lines[3]) == "0 1 0.220351 1 0.220351 3"
    assert lines[-1].startswith("computed up to K = 3 (max_steps) without reaching a fixed point (--max-steps goes further); float arithmetic, ")
    assert isinstance(read_result(target), HeightResult)


def test_info_of_height_modes(heights_files: tuple[Path, Path]) -> None:
    scenario, target = heights_files
    result = invoke("info", target)
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    for line in HEIGHT_LINES + [
        f"scenario: two-heights (hopper with apex-height modes) from {scenario}",
        "apex heights: 0.65, 0.85 m, at most 0.2 m of change per stride",
        "state: x [m], xdot [m/s], apex height [m]",
        "sets: nominal (R^h_k per apex height)",
        "max_steps: 3",
    ]:
        assert line in lines, line
    verified = invoke("info", target, "--verify")
    assert verified.exit_code == 0 and "verified: format 5" in verified.stdout


def test_validate_height_modes(heights_files: tuple[Path, Path]) -> None:
    scenario, _ = heights_files
    result = invoke("validate", scenario)
    assert result.exit_code == 0, result.stderr
    assert result.stdout.splitlines() == [f"{scenario}: ok (hopper 'two-heights' with apex heights 0.65, 0.85 m; K = 3)"]


@pytest.mark.parametrize("first", ["tiny", "heights"])
def test_plot_compare_of_heights_with_one_height_is_one_line(tmp_path: Path, heights_files: tuple[Path, Path], tiny_h5: Path, first: str) -> None:
    _, target = heights_files
    pair = [tiny_h5, target] if first == "tiny" else [target, tiny_h5]
    line = assert_error(invoke("plot", pair[0], "--compare", pair[1], "-o", tmp_path / "c.png"), "navreach: error: ")
    assert line == (
        f"navreach: error: {tiny_h5}: cannot compare a one-height result with the apex-height modes in {target}: "
        "apex-height modes are compared with apex-height modes, height by height"
    )
    assert list(tmp_path.iterdir()) == []


def test_run_takes_height_modes(tmp_path: Path, heights_files: tuple[Path, Path]) -> None:
    """The result, both runs from the start's apex height (start.height: 0.85 m) and the
    figure; the baseline keeps its height."""
    scenario, _ = heights_files
    out = tmp_path / "out"
    result = invoke("run", scenario, "-o", out, "--dpi", "30")
    assert result.exit_code == 0, result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["two-heights-max-accel.json", "two-heights-navreach.json", "two-heights.h5", "two-heights.png"]
    assert isinstance(read_result(out / "two-heights.h5"), HeightResult)
    navreach = json.loads((out / "two-heights-navreach.json").read_text(encoding="utf-8"))
    baseline = json.loads((out / "two-heights-max-accel.json").read_text(encoding="utf-8"))
    assert navreach["heights"][0] == 0.85 and set(navreach["heights"]) <= {0.65, 0.85}
    assert set(baseline["heights"]) == {0.85}
    assert result.stdout.splitlines()[-1] == f"  figure -> {out / 'two-heights.png'}"


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (("apex_heights: [0.65, 0.85]", "apex_heights: [0.85, 0.65]"), "hopper.apex_heights[1]"),
        (("apex_heights: [0.65, 0.85]", "apex_heights: [0.3, 0.85]"), "hopper.apex_heights[0]"),
        (("max_height_change: 0.2", "max_height_change: -0.2"), "hopper.max_height_change"),
        (("height: 0.85}", "height: 0.75}"), "start.height"),
    ],
    ids=["unsorted", "below-touchdown", "negative-change", "start-height"],
)
def test_every_malformed_height_scenario_is_one_line_naming_file_and_key(tmp_path: Path, edit: tuple[str, str], key: str) -> None:
    path = tmp_path / "h.yaml"
    path.write_text(HEIGHTS_TEXT.replace(*edit), encoding="utf-8")
    assert_error(invoke("compute", path, "-o", tmp_path / "h.h5"), f"navreach: error: {path}: {key}: ")
    assert h5_files(tmp_path) == []
    assert_error(invoke("validate", path), f"navreach: error: {path}: {key}: ")


def test_query_height_modes(heights_files: tuple[Path, Path]) -> None:
    """Rows gain the current height, the relation per next height and the robust choice's
    next height; the default height is the lowest."""
    _, target = heights_files
    result = invoke("query", target, "--", "0.5", "1.0")
    assert result.exit_code == 0, result.stderr
    (row,) = [json.loads(line) for line in result.stdout.splitlines()]
    assert row["state"] == [0.5, 1.0] and row["height"] == 0.65 and row["region"] == "reachable" and row["steps"] == 1
    assert [entry["height"] for entry in row["controls"]] == [0.65, 0.85]
    assert row["next_height"] in (0.65, 0.85) and row["u"] is not None
    high = invoke("query", target, "--height", "0.85", "--", "0.5", "1.0", "5.0", "0.0")
    assert high.exit_code == 0, high.stderr
    rows = [json.loads(line) for line in high.stdout.splitlines()]
    assert [r["height"] for r in rows] == [0.85, 0.85] and rows[1]["region"] == "outside" and rows[1]["controls"] is None


def test_query_refuses_a_height_that_is_not_the_results(heights_files: tuple[Path, Path], tiny_h5: Path) -> None:
    _, target = heights_files
    assert_error(invoke("query", target, "--height", "0.7", "--", "0.5", "1.0"), f"{target}: --height: apex height 0.7 is not one of the result's apex heights (0.65, 0.85 m)")
    assert_error(invoke("query", tiny_h5, "--height", "0.65", "--", "0.5", "1.0"), f"{tiny_h5}: navreach query --height is for results with apex-height modes")
