"""``navreach query RESULT STATE...`` answered without the command line's libraries.

A one-state query computes in milliseconds, but importing typer, its click and
:mod:`navreach.cli` costs about a fifth of its start.  The entry point
(:mod:`navreach.entry`) hands the plainest form of the command, a result file and the
states' numbers with no option, to :func:`answer`, which reads the file and prints the
same JSON lines through the same library functions as the ``query`` command of
:mod:`navreach.cli`.

Anything else goes to the full command line, so that every message and exit code stays
the one it gives: a command line of another form is declined before anything is read,
and when the answer cannot be given cleanly (a missing or damaged file, a state that is
not one, a result with apex-height modes, whose query takes ``--height``, or any other
exception) nothing has been printed and the full command line runs it again from the
start, which fails, or answers, as it always does.  An interrupt (SIGINT, SIGTERM) is
reported by the entry point, whose signal handlers are set around this call, with the
command line's line and exit code.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

__all__ = ["answer"]


def answer(args: Sequence[str]) -> int | None:
    """Answer ``navreach query ARGS`` and return its exit code, or None when the full
    command line must run it (nothing has been printed then).

    *args* are the words after ``query``: a result file, perhaps ``--``, and one or more
    numbers, no option; any other form returns None at once.
    """
    # ``--`` straight after the file (how negative states are written) ends the options.
    states = list(args[2:]) if args[1:2] == ["--"] else list(args[1:])
    if not args or args[0].startswith("-") or not states or not all(_is_number(token) for token in states):
        return None
    if "_NAVREACH_COMPLETE" in os.environ:  # shell completion asks the command line
        return None
    # A signal meanwhile is the entry point's to report, as during its imports.
    text = _lines(args[0], states)
    if text is None:
        return None
    sys.stdout.write(text)
    sys.stdout.flush()
    return 0


def _lines(path: str, tokens: Sequence[str]) -> str | None:
    """The text ``navreach query PATH TOKENS...`` prints, or None when it cannot be had
    cleanly here."""
    from .files import Interrupted, interruption

    try:
        from .query import query_lines, states_from_tokens
        from .result import CourseHeightResult, HeightResult
        from .store import read_result

        result = read_result(path)
        if isinstance(result, (HeightResult, CourseHeightResult)):
            return None
        lines = query_lines(result, states_from_tokens(tokens, result.scenario.state_names))
    except Exception:
        signum = interruption()
        if signum is not None:  # a signal that a library turned into another error
            raise Interrupted(signum) from None
        return None
    return "\n".join(lines) + "\n" if lines else ""


def _is_number(token: str) -> bool:
    """Whether *token* reads as a number (the command line's test of a STATE word that
    starts with ``-``)."""
    try:
        float(token)
    except ValueError:
        return False
    return True
