"""``navreach query``'s fast path (navreach.fastquery): the same lines and exit codes as the
full command line on the same arguments, and the full command line wherever it declines."""

from __future__ import annotations

import signal
import subprocess
import sys
from collections.abc import Callable

import pytest
from typer.testing import CliRunner

from navreach.cli import app
from navreach.entry import main
from navreach.fastquery import answer
from navreach.result import CourseResult, HeightResult, ReachResult
from navreach.store import write_result

from texts import bundled

runner = CliRunner()


@pytest.fixture(autouse=True)
def program_name(monkeypatch: pytest.MonkeyPatch) -> None:
    """The name the command line's messages give the program, as the installed one has it."""
    monkeypatch.setattr(sys, "argv", ["navreach"])


@pytest.fixture(scope="module")
def files(
    tiny_results: dict[str, ReachResult],
    course_of: Callable[..., CourseResult],
    hurdle_high: HeightResult,
    tmp_path_factory: pytest.TempPathFactory,
) -> dict[str, str]:
    """Result files of each kind the fast path meets: one obstacle in both arithmetic
    modes, a course, apex-height modes (declined), and files that are not results."""
    folder = tmp_path_factory.mktemp("fastquery")
    paths = {"tiny": folder / "tiny.h5", "exact": folder / "exact.h5", "course": folder / "course.h5", "heights": folder / "heights.h5"}
    write_result(tiny_results["float"], paths["tiny"])
    write_result(tiny_results["exact"], paths["exact"])
    write_result(course_of(bundled("course-gap-hurdle"), "float"), paths["course"])
    write_result(hurdle_high, paths["heights"])
    (folder / "text.h5").write_text("not HDF5\n", encoding="utf-8")
    return {**{k: str(p) for k, p in paths.items()}, "text": str(folder / "text.h5"), "missing": str(folder / "missing.h5")}


def _full(args: list[str]) -> tuple[int, str, str]:
    """Exit code, standard output and standard error of the full command line."""
    done = runner.invoke(app, ["query", *args])
    return done.exit_code, done.stdout, done.stderr


def _entry(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """The same through the program's entry point, the way the installed program runs."""
    try:
        code = main(["query", *args])
    except SystemExit as ended:
        code = ended.code if isinstance(ended.code, int) else 1
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize(
    "name, states",
    [
        ("tiny", ["0.5", "1.0"]),
        ("tiny", ["0.5", "1.0", "-0.25", "0", "9", "9", "1e-3", "-2.5"]),
        ("exact", ["0.5", "1.0", "0.1", "0.2"]),
        ("course", ["-0.5", "0.3", "2.0", "0.4"]),
        ("tiny", ["--", "-0.5", "0.3"]),  # the README's form for negative states
    ],
)
def test_answers_as_the_command_line_does(files: dict[str, str], name: str, states: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    code = answer([files[name], *states])
    captured = capsys.readouterr()
    expected = _full([files[name], *states])
    assert expected[0] == 0 and expected[1].count("\n") == len([s for s in states if s != "--"]) // 2
    assert (code, captured.out, captured.err) == expected


@pytest.mark.parametrize(
    "name, states",
    [
        ("missing", ["0.5", "1.0"]),  # no such file
        ("text", ["0.5", "1.0"]),  # not HDF5
        ("tiny", ["0.5"]),  # not a whole state
        ("tiny", ["0.5", "1.0", "0.2"]),
        ("tiny", ["nan", "1.0"]),  # not finite
        ("tiny", ["1e999", "1.0"]),
        ("heights", ["-0.5", "0.3"]),  # apex heights: the full command line's rows
    ],
)
def test_declines_what_it_cannot_answer_cleanly(files: dict[str, str], name: str, states: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert answer([files[name], *states]) is None
    assert capsys.readouterr().out == ""
    expected = _full([files[name], *states])
    assert _entry([files[name], *states], capsys) == expected
    assert expected[0] == (0 if name == "heights" else 1)


@pytest.mark.parametrize(
    "args",
    [
        [],
        ["RESULT"],
        ["--help"],
        ["-h"],
        ["RESULT", "0.5", "--stage", "0"],
        ["RESULT", "--height", "0.65", "0.5", "1.0"],
        ["RESULT", "0.5", "one"],
        ["RESULT", "--"],
        ["RESULT", "-x", "1.0"],
        ["--points", "RESULT"],
        ["-", "0.5", "1.0"],
    ],
)
def test_other_forms_go_to_the_command_line_unread(files: dict[str, str], args: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    args = [files["tiny"] if a == "RESULT" else a for a in args]
    assert answer(args) is None
    assert capsys.readouterr() == ("", "")
    assert _full(args)[0] != 0 or args[0] in ("--help", "-h")  # the command line's usage error, or help


@pytest.mark.parametrize("signum, line", [(signal.SIGINT, "navreach: interrupted"), (signal.SIGTERM, "navreach: interrupted (signal 15)")])
def test_a_signal_ends_it_as_the_command_line_ends(files: dict[str, str], signum: int, line: str) -> None:
    """A signal while the fast path reads the result (sent by the process to itself as the
    reading starts): the command line's one line and 128 + the signal, nothing printed."""
    child = (
        "import os, sys\n"
        "import navreach.store\n"
        "read = navreach.store.read_result\n"
        f"navreach.store.read_result = lambda path: (os.kill(os.getpid(), {int(signum)}), read(path))[1]\n"
        "from navreach.entry import main\n"
        "sys.exit(main())\n"
    )
    done = subprocess.run([sys.executable, "-c", child, "query", files["tiny"], "0.5", "1.0"], capture_output=True, text=True, timeout=120)
    assert (done.returncode, done.stdout, done.stderr) == (128 + signum, "", line + "\n")
