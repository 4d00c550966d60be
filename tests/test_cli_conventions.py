"""The conventions of the command line as a whole: help that reads as words, shell
completion, and a README whose command table is the CLI's."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
import typer
from typer.testing import CliRunner, Result

from navreach.cli import app

from clicheck import plain

runner = CliRunner()
README = Path(__file__).resolve().parent.parent / "README.md"

#: A metavar of words: upper-case names, file patterns and alternatives (``FILE|-``,
#: ``X,XDOT``, ``RUN.gif|RUN.mp4``, ``SX,SXDOT|W``).
WORDS = re.compile(r"^[A-Z][A-Z0-9_]*(\.[a-z0-9]+)?([,|]([A-Z][A-Z0-9_]*(\.[a-z0-9]+)?|-))*$")


def invoke(*args: Any, **kwargs: Any) -> Result:
    return runner.invoke(app, [str(a) for a in args], prog_name="navreach", **kwargs)


def commands() -> dict[str, Any]:
    """The commands, in their order (typer may vendor click: no isinstance checks)."""
    return dict(typer.main.get_command(app).commands)  # type: ignore[attr-defined]


def is_choice(param: Any) -> bool:
    return bool(param.type_descriptor.is_choice)


def choices(param: Any) -> list[str]:
    return [str(c) for c in param.type_descriptor.choices]


def test_every_parameter_shows_words_or_choices() -> None:
    for name, command in commands().items():
        for param in command.params:
            if getattr(param, "is_flag", False):
                continue
            if is_choice(param):
                continue
            assert param.metavar is not None and WORDS.match(param.metavar), (name, param.name, param.metavar)


@pytest.mark.parametrize("name", [None, *sorted(commands())])
def test_help_shows_no_python_types(name: str | None) -> None:
    done = invoke(*([name] if name else []), "--help", env={"COLUMNS": "200"})
    assert done.exit_code == 0, done.stderr
    text = plain(done.stdout)
    for token in ("<bool>", "<path>", "<str>", "<int", "<float>", "list[", "PATH", "TEXT", "INTEGER", "{scenario", "{result"):
        assert token not in text, (name, token)
    # Every choice option lists its choices.
    for command in [commands()[name]] if name else []:
        for param in command.params:
            if is_choice(param):
                assert "<" + "|".join(choices(param)) + ">" in text, (name, param.name)


def test_no_arguments_print_the_help_and_no_error_line() -> None:
    done = invoke()
    assert done.exit_code == 2 and "Commands" in done.stdout and done.stderr == ""


def test_readme_command_table_is_the_cli() -> None:
    """One row per command, in --help's order, and every option of a command in its row."""
    rows = {}
    for line in README.read_text(encoding="utf-8").split("## Commands", 1)[1].split("\n## ", 1)[0].splitlines():
        match = re.match(r"\| `navreach ([a-z-]+)([^`]*)` \|", line)
        if match:
            rows[match.group(1)] = match.group(2)
    listed = re.findall(r"^│ ([a-z][a-z-]+) ", invoke("--help", env={"COLUMNS": "200"}).stdout, flags=re.M)
    assert list(rows) == listed == list(commands())
    for name, command in commands().items():
        for param in command.params:
            if type(param).__name__ != "TyperOption":
                continue
            names = [*param.opts, *param.secondary_opts]
            assert any(re.search(rf"(?<![\w-]){re.escape(n)}(?![\w-])", rows[name]) for n in names), (name, names)


def test_completion_of_commands_and_choices() -> None:
    def complete(words: str) -> list[str]:
        done = invoke(env={"_NAVREACH_COMPLETE": "complete_bash", "COMP_WORDS": words, "COMP_CWORD": str(len(words.split()) - (0 if words.endswith(" ") else 1))})
        assert done.exit_code == 0, done.stderr
        return done.stdout.split()

    assert complete("navreach exp") == ["export", "export-firmware"]
    assert complete("navreach plot r.h5 --kind ") == ["funnel", "sagittal", "both"]
    assert complete("navreach compute --arith") == ["--arithmetic"]


def test_completion_script_and_install(tmp_path: Path) -> None:
    shown = invoke("--show-completion", "bash", env={"HOME": str(tmp_path)})
    assert shown.exit_code == 0 and "_NAVREACH_COMPLETE=complete_bash" in shown.stdout and "complete " in shown.stdout
    installed = invoke("--install-completion", "bash", env={"HOME": str(tmp_path)})
    assert installed.exit_code == 0, installed.stderr
    script = next((tmp_path / ".bash_completions").glob("navreach*"))
    assert "_NAVREACH_COMPLETE" in script.read_text(encoding="utf-8")
    assert str(script.name) in (tmp_path / ".bashrc").read_text(encoding="utf-8")
