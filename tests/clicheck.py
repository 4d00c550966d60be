"""What every command's failure must look like, for the test modules that run the CLI."""

from __future__ import annotations

import re

from typer.testing import Result


def plain(text: str) -> str:
    """*text* without rich's box drawing and with runs of white space made one space."""
    return " ".join(re.sub(r"[│╭╮╰╯─]", " ", text).split())


def assert_error(result: Result, *fragments: str) -> str:
    """Exit code 1, nothing on stdout, one line ``navreach: error: ...`` on stderr."""
    assert result.exit_code == 1, (result.stdout, result.stderr, result.exception)
    # A NavreachError ends as typer.Exit (SystemExit); anything else would be a bug.
    assert isinstance(result.exception, SystemExit), result.exception
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    line = lines[0]
    assert line.startswith("navreach: error: ")
    assert "Traceback" not in result.stderr
    for fragment in fragments:
        assert fragment in line, (fragment, line)
    return line


def assert_usage_error(result: Result, *fragments: str) -> None:
    """Exit code 2, nothing on stdout, one line ``navreach: usage error: ...`` on stderr."""
    assert result.exit_code == 2, (result.stdout, result.stderr)
    assert result.stdout == ""
    assert len(result.stderr.splitlines()) == 1, result.stderr
    text = plain(result.stderr)
    assert text.startswith("navreach: usage error: navreach") and "--help" in text
    for fragment in fragments:
        assert fragment in text, (fragment, text)
