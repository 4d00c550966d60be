"""Tests of navreach.files: the rules every output follows, checked on every command.

- A missing output folder is made (only when the output is written), and a path through a
  file is refused before any work, in one line naming that file.
- ``-o -`` writes the output to standard output where it is one stream (JSON, a figure,
  an HDF5 result), the messages then going to standard error; commands whose output is
  several files refuse ``-`` in one line.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner, Result

from navreach.cli import app
from navreach.errors import NavreachError
from navreach.files import atomic_output, check_output_folder, is_stdout
from navreach.store import read_result, write_result

from clicheck import assert_error, assert_usage_error
from texts import TINY_YAML

runner = CliRunner()

#: The tiny gap with a start, for the commands that simulate it.
STARTED_YAML = TINY_YAML + "start: {x: -0.5, xdot: 0.3}\n"


def invoke(*args: Any) -> Result:
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def tiny_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("tiny")
    scenario = folder / "tiny.yaml"
    scenario.write_text(STARTED_YAML, encoding="utf-8")
    result = folder / "tiny.h5"
    assert invoke("compute", "-q", scenario, "-o", result).exit_code == 0
    run = folder / "run.json"
    assert invoke("simulate", result, "-o", run).exit_code == 0
    return {"scenario": scenario, "result": result, "run": run}


# --------------------------------------------------------------------------------------
# The library: atomic_output and check_output_folder


def test_is_stdout() -> None:
    assert is_stdout("-") and is_stdout(Path("-")) and not is_stdout("a-b") and not is_stdout(None)


def test_missing_folders_are_made_and_removed_again_on_failure(tmp_path: Path) -> None:
    target = tmp_path / "a" / "b" / "c.txt"
    with atomic_output(target) as tmp:
        tmp.write_text("x", encoding="utf-8")
    assert target.read_text(encoding="utf-8") == "x"
    failed = tmp_path / "d" / "e" / "f.txt"
    with pytest.raises(RuntimeError), atomic_output(failed) as tmp:
        tmp.write_text("half", encoding="utf-8")
        raise RuntimeError("the work failed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]  # d/ and d/e/ are gone


def test_a_file_on_the_way_is_refused(tmp_path: Path) -> None:
    (tmp_path / "notes").write_text("x", encoding="utf-8")
    for target in (tmp_path / "notes" / "out.h5", tmp_path / "notes" / "deeper" / "out.h5"):
        with pytest.raises(NavreachError, match=f"^{target}: cannot write: {tmp_path / 'notes'} is a file, not a folder$"):
            check_output_folder(target)
        with pytest.raises(NavreachError, match="is a file, not a folder"), atomic_output(target):
            pass
    check_output_folder(tmp_path / "missing" / "deeper" / "out.h5")
    check_output_folder("-")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes"]


def test_stdout_gets_the_bytes_only_when_complete(capfdbinary: pytest.CaptureFixture[bytes]) -> None:
    with atomic_output("-") as tmp:
        tmp.write_bytes(b"\x89PNG whole")
    with pytest.raises(RuntimeError), atomic_output("-") as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("the work failed")
    sys.stdout.flush()
    assert capfdbinary.readouterr().out == b"\x89PNG whole"


def test_a_result_streamed_reads_back_the_same(tmp_path: Path, capfdbinary: pytest.CaptureFixture[bytes], result_of: Callable[[str, str], Any]) -> None:
    result = result_of(TINY_YAML, "float")
    write_result(result, "-")
    sys.stdout.flush()
    data = capfdbinary.readouterr().out
    assert data.startswith(b"\x89HDF")
    (tmp_path / "copy.h5").write_bytes(data)
    assert read_result(tmp_path / "copy.h5") == result


# --------------------------------------------------------------------------------------
# Every command: missing output folders are made


def test_every_command_makes_missing_output_folders(tiny_files: dict[str, Path], tmp_path: Path) -> None:
    scenario, result, run = tiny_files["scenario"], tiny_files["result"], tiny_files["run"]
    commands = {
        "compute": (["compute", "-q", scenario, "-o"], "x.h5"),
        "simulate": (["simulate", result, "-o"], "run.json"),
        "simulate --trials": (["simulate", result, "--trials", 2, "-o"], "trials.json"),
        "plot": (["plot", result, "--kind", "funnel", "--run", run, "-o"], "f.svg"),
        "export": (["export", result, "-o"], "sets.csv"),
    }
    for name, (args, file) in commands.items():
        target = tmp_path / name.replace(" ", "") / "deeper" / file
        done = invoke(*args, target)
        assert done.exit_code == 0, (name, done.stderr)
        assert target.is_file() and target.stat().st_size > 0, name
    folder = tmp_path / "firmware" / "deeper"
    assert invoke("export-firmware", result, "-o", folder).exit_code == 0
    assert sorted(p.name for p in folder.iterdir()) == ["navreach.c", "navreach.h", "navreach_report.json"]


@pytest.mark.slow
def test_run_makes_its_missing_folder(tiny_files: dict[str, Path], tmp_path: Path) -> None:
    folder = tmp_path / "out" / "deeper"
    done = invoke("run", tiny_files["scenario"], "-o", folder)
    assert done.exit_code == 0, done.stderr
    assert sorted(p.name for p in folder.iterdir()) == ["tiny-max-accel.json", "tiny-navreach.json", "tiny.h5", "tiny.png"]


def test_every_command_refuses_a_file_on_the_way_before_any_work(tiny_files: dict[str, Path], tmp_path: Path) -> None:
    scenario, result, run = tiny_files["scenario"], tiny_files["result"], tiny_files["run"]
    blocker = tmp_path / "notes.txt"
    blocker.write_text("x", encoding="utf-8")
    cases = [
        ["compute", scenario, "-o", blocker / "x.h5"],
        ["simulate", result, "-o", blocker / "run.json"],
        ["plot", result, "--kind", "funnel", "-o", blocker / "f.png"],
        ["plot", result, "--run", run, "--animate", blocker / "a.gif"],
        ["export", result, "-o", blocker / "sets.json"],
        ["export-firmware", result, "-o", blocker / "fw"],
        ["export-firmware", result, "-o", blocker],
        ["run", scenario, "-o", blocker / "out"],
        ["run", scenario, "-o", blocker],
    ]
    for args in cases:
        assert_error(invoke(*args), "is a file, not a folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


# --------------------------------------------------------------------------------------
# -o -: standard output


def test_compute_streams_the_hdf5_and_reports_on_stderr(tiny_files: dict[str, Path], tmp_path: Path) -> None:
    done = invoke("compute", tiny_files["scenario"], "-o", "-")
    assert done.exit_code == 0, done.stderr
    assert done.stdout_bytes.startswith(b"\x89HDF")
    assert "tiny: " in done.stderr and "-> standard output" in done.stderr and " arithmetic, " in done.stderr
    copy = tmp_path / "copy.h5"
    copy.write_bytes(done.stdout_bytes)
    assert read_result(copy).R == read_result(tiny_files["result"]).R
    assert_usage_error(invoke("compute", tiny_files["scenario"], tiny_files["scenario"], "-o", "-"), "takes one result")
    assert_usage_error(invoke("compute", tiny_files["scenario"], "--json", "-o", "-"), "--json")


def test_simulate_streams_the_run_and_prints_the_strides_on_stderr(tiny_files: dict[str, Path]) -> None:
    done = invoke("simulate", tiny_files["result"], "-o", "-")
    assert done.exit_code == 0, done.stderr
    data = json.loads(done.stdout)
    assert data == json.loads(tiny_files["run"].read_text(encoding="utf-8"))
    assert done.stderr.splitlines()[0].startswith("stride 0: x=-0.5000") and "outcome: " in done.stderr
    trials = invoke("simulate", tiny_files["result"], "--trials", 3, "--noise", "0.001,0.001", "-o", "-")
    assert trials.exit_code == 0, trials.stderr
    summary = json.loads(trials.stdout)
    assert summary["trials"] == 3 and "success rate: " in trials.stderr


def test_plot_streams_the_image_in_the_format_asked(tiny_files: dict[str, Path]) -> None:
    args = ["plot", tiny_files["result"], "--kind", "funnel", "--no-labels"]
    png = invoke(*args, "-o", "-")
    assert png.exit_code == 0, png.stderr
    assert png.stdout_bytes.startswith(b"\x89PNG\r\n\x1a\n") and "-> standard output (png)" in png.stderr
    svg = invoke(*args, "-o", "-", "--format", "svg")
    assert svg.exit_code == 0 and svg.stdout.lstrip().startswith("<?xml") and "<svg" in svg.stdout
    pdf = invoke(*args, "-o", "-", "--format", "pdf")
    assert pdf.exit_code == 0 and pdf.stdout_bytes.startswith(b"%PDF-")


def test_plot_format_names_the_file_without_a_suffix(tiny_files: dict[str, Path], tmp_path: Path) -> None:
    target = tmp_path / "figure"
    done = invoke("plot", tiny_files["result"], "--kind", "funnel", "--format", "svg", "-o", target)
    assert done.exit_code == 0, done.stderr
    assert "<svg" in target.read_text(encoding="utf-8")
    assert_usage_error(invoke("plot", tiny_files["result"], "--format", "pdf", "-o", tmp_path / "f.png"), "pdf does not match the suffix")
    assert_error(invoke("plot", tiny_files["result"], "--kind", "funnel", "-o", tmp_path / "bare"), "no suffix", "or give its format")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figure"]


def test_export_streams_without_a_message(tiny_files: dict[str, Path]) -> None:
    done = invoke("export", tiny_files["result"], "-o", "-", "--format", "geojson")
    assert done.exit_code == 0 and done.stderr == ""
    assert json.loads(done.stdout)["type"] == "FeatureCollection"


def test_outputs_of_several_files_refuse_stdout(tiny_files: dict[str, Path]) -> None:
    assert_usage_error(invoke("export-firmware", tiny_files["result"], "-o", "-"), "cannot be - (standard output)", "several files")
    assert_usage_error(invoke("run", tiny_files["scenario"], "-o", "-"), "cannot be - (standard output)", "several files")
    assert_usage_error(invoke("plot", tiny_files["result"], "--run", tiny_files["run"], "--animate", "-"), "--animate", "a .gif or .mp4 file")


def test_binary_data_is_not_written_to_a_terminal(tiny_files: dict[str, Path]) -> None:
    """Through a pseudo-terminal: the usage error names the remedy; nothing else is written."""
    import pty

    for args in (["compute", tiny_files["scenario"], "-o", "-"], ["plot", tiny_files["result"], "-o", "-"]):
        leader, follower = pty.openpty()
        try:
            done = subprocess.run(
                [sys.executable, "-m", "navreach.cli", *map(str, args)],
                stdout=follower, stderr=subprocess.PIPE, text=True, timeout=120,
                env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
            )
            os.close(follower)
            follower = -1
            shown = _drain(leader)
        finally:
            if follower >= 0:
                os.close(follower)
            os.close(leader)
        assert done.returncode == 2, done.stderr
        assert "which is a terminal; redirect it" in done.stderr and len(done.stderr.splitlines()) == 1
        assert shown == b""


def _drain(fd: int) -> bytes:
    chunks = []
    while True:
        try:
            chunk = os.read(fd, 4096)
        except OSError:  # EIO: the other end is closed
            break
        if not chunk:
            break
        chunks.append(chunk)
    return b"".join(chunks)
