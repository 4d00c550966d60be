"""Errors that navreach reports to users as one-line messages.

Every error a user can cause (bad scenario, unreadable result file, bad query) is a
`NavreachError`; the CLI prints ``str(error)`` and exits with code 1.  Anything else that
escapes is a bug.  Each kind also subclasses the built-in it stands for (``ValueError``:
a value that cannot be used), so that callers of the library can catch either.
"""

from __future__ import annotations

__all__ = ["NavreachError", "ScenarioError", "GeometryError", "FormatError", "QueryError", "FirmwareError", "OptionError", "TerrainError", "UnsupportedError"]


class NavreachError(Exception):
    """Base class of every error navreach reports to the user."""


class ScenarioError(NavreachError, ValueError):
    """A scenario file that cannot be read or does not validate.

    Parameters
    ----------
    source
        The file the scenario came from (or ``"<string>"``).
    key
        The key path inside the file, for example ``"hopper.apex_height"`` or
        ``"task.obstacle[0][1]"``; empty for problems with the file as a whole.
    problem
        What is wrong, as a short phrase.
    """

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source = source
        self.key = key
        self.problem = problem
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {problem}")


class GeometryError(NavreachError, ValueError):
    """A set operation that cannot be carried out (for example an unbounded set)."""


class FormatError(NavreachError, ValueError):
    """A result file that is not a navreach file, is damaged, or is of a newer version."""


class QueryError(NavreachError, ValueError):
    """A state, a points file or a run option given to ``query`` or ``simulate`` that cannot be used."""


class FirmwareError(NavreachError, ValueError):
    """A result, prefix or precision that the C emitter cannot export."""


class OptionError(NavreachError, ValueError):
    """A value given to a library function that it does not take (an unknown arithmetic or
    set family, say): a mistake of the calling code rather than of a file."""


class TerrainError(NavreachError, ValueError):
    """A terrain profile or scan that cannot be read or turned into obstacles (a points file
    without ``x,y``, a profile with no ground level, a leg length that is not positive)."""


class UnsupportedError(NavreachError, NotImplementedError):
    """A valid input that navreach cannot handle yet (querying, simulating, drawing or
    exporting an obstacle course): refused with a message that says so, rather than
    answered wrongly."""
