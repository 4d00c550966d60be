"""The program's entry point: --version answered alone, every other command line handed
to the CLI with its exit code."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from navreach import __version__
from navreach.cli import app
from navreach.entry import main


def test_version_is_the_clis_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    fast = capsys.readouterr().out
    assert fast == f"navreach {__version__}\n"
    assert CliRunner().invoke(app, ["--debug", "--version"]).stdout == fast  # typer's own --version


@pytest.mark.parametrize("argv, code", [(["--help"], 0), (["no-such-command"], 2), (["query"], 2)])
def test_other_command_lines_go_to_the_cli(argv: list[str], code: int, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as ended:
        main(argv)
    assert ended.value.code == code
    captured = capsys.readouterr()
    assert ("Usage" in captured.out) if code == 0 else captured.err.startswith("navreach: usage error:")
