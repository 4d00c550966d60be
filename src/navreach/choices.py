"""The named choices of navreach, each defined once.

Every value a user picks from a fixed list (on the command line, in a scenario file, in
a run file) is a member of one `enum.StrEnum` here.  The CLI offers the members as its
choices; the library modules derive their tuples of names (``navreach.simulate.POLICIES``
and the like) from them.  A member is a `str` and compares equal to its value, so files
and JSON that store the plain text are read and written as before.

>>> Policy("max-accel") is Policy.MAX_ACCEL
True
>>> Outcome.MAX_STRIDES == "max-strides"
True
>>> [str(kind) for kind in FigureKind]
['funnel', 'sagittal', 'both']
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["ArithmeticName", "Policy", "NoiseMode", "Outcome", "FigureKind", "ImageFormat", "ExportFormat", "Precision", "Region", "ScenarioKind", "choice_values"]


class ArithmeticName(StrEnum):
    """The two arithmetic modes of the geometry engine (`navreach.geometry.Arithmetic`).

    ``float`` is IEEE double precision with the tolerances of `navreach.tolerances`;
    ``exact`` is GMP rationals.  (The name keeps this enum apart from the class
    `navreach.geometry.Arithmetic`, which is the mode itself.)
    """

    FLOAT = "float"
    EXACT = "exact"


class Policy(StrEnum):
    """How `navreach.simulate.simulate` chooses the control of each stride."""

    NAVREACH = "navreach"
    MAX_ACCEL = "max-accel"
    MAX_DECEL = "max-decel"
    RELATION_RANDOM = "relation-random"


class NoiseMode(StrEnum):
    """How the apex noise of each stride is drawn from the noise set."""

    UNIFORM = "uniform"
    VERTICES = "vertices"
    ADVERSARIAL = "adversarial"


class Outcome(StrEnum):
    """The ways a closed-loop run ends."""

    GOAL = "goal"
    OBSTACLE = "obstacle"
    LOST = "lost"
    OUTSIDE = "outside"
    MAX_STRIDES = "max-strides"


class FigureKind(StrEnum):
    """The figures ``navreach plot`` draws: the apex-plane funnel, the sagittal plane, or both."""

    FUNNEL = "funnel"
    SAGITTAL = "sagittal"
    BOTH = "both"


class ImageFormat(StrEnum):
    """The file formats of a figure of ``navreach plot`` (chosen by ``--format`` or the suffix)."""

    PNG = "png"
    PDF = "pdf"
    SVG = "svg"


class ExportFormat(StrEnum):
    """The file formats of ``navreach export``: the sets as polygons for other tools."""

    JSON = "json"
    CSV = "csv"
    GEOJSON = "geojson"


class Precision(StrEnum):
    """The arithmetic of the C that ``navreach export-firmware`` writes."""

    FLOAT = "float"
    DOUBLE = "double"


class Region(StrEnum):
    """Where a state lies, in the order `navreach.query.classify_state` decides it.

    ``deadlock`` is only for a state of an obstacle course (`navreach.control.classify_course_states`):
    obstacle s+1 can be crossed from it, the course not finished.
    """

    OUTSIDE = "outside"
    GOAL = "goal"
    OBSTACLE = "obstacle"
    REACHABLE = "reachable"
    LOST = "lost"
    DEADLOCK = "deadlock"


class ScenarioKind(StrEnum):
    """The two kinds of scenario file: the paper's sagittal hopper and a general affine system."""

    HOPPER = "hopper"
    AFFINE = "affine"


def choice_values(choice: type[StrEnum]) -> tuple[str, ...]:
    """The values of *choice* as plain strings, in declaration order.

    The library keeps its tuples of names (``POLICIES``, ``KINDS``, ...) as plain strings,
    so that code comparing or storing them sees exactly what it saw before.

    >>> choice_values(NoiseMode)
    ('uniform', 'vertices', 'adversarial')
    """
    return tuple(member.value for member in choice)
