"""``navreach export-firmware``: the export written to disk.

The generated module answers, for one apex state q, what ``navreach query`` answers: the
region of q, ``steps = min J_q`` and a control u of the relation ``U_{q,k}`` (Section 3,
Equation 1), chosen like :func:`navreach.control.robust_control` to keep the next apex
state far from the boundary of the union ``result.targets[k-1]`` (Section 5).

The stages: :mod:`~navreach.firmware.tables` computes every stored number (and the
margins that make the C sound in its precision), :mod:`~navreach.firmware.cost` estimates
the cycles of a call, :mod:`~navreach.firmware.render` writes the C from the templates in
``templates/``; this module writes the files.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import FirmwareError
from ..files import atomic_output
from ..result import CourseHeightResult, CourseResult, HeightResult, ReachResult
from .course import render_course
from .courseheights import render_course_heights
from .heights import render_heights
from .render import render

__all__ = ["FirmwareError", "FirmwareExport", "export_firmware"]


@dataclass
class FirmwareExport:
    """What :func:`export_firmware` wrote and the report it made."""

    files: list[Path]
    report: dict = field(default_factory=dict)

    def summary(self) -> str:
        """One line: the table size, the worst case per call and its estimated time."""
        r = self.report
        kinds = [f"{r[key]} {name}" for key, name in (("stages", "stages"), ("heights", "apex heights")) if key in r]
        stages = f" ({' x '.join(kinds)})" if kinds else ""
        return (
            f"{r['scenario']}{stages}: {r['table_bytes']} bytes of tables, worst case {r['worst_rows']} rows and "
            f"{r['worst_multiply_adds']} multiply-adds, about {r['worst_microseconds']:.1f} us at 72 MHz"
        )


def export_firmware(result: ReachResult | CourseResult | HeightResult | CourseHeightResult, directory: str | os.PathLike[str], prefix: str = "navreach", precision: str = "float") -> FirmwareExport:
    """Write ``<prefix>.h``, ``<prefix>.c`` and ``<prefix>_report.json`` into *directory*.

    An obstacle course gets ``<prefix>_course_control(stage, q, u, steps, next_stage)``
    (:mod:`navreach.firmware.course`) instead of ``<prefix>_control(q, u, steps)``, and
    apex-height modes ``<prefix>_height_control(h, q, u, steps, next_h)``
    (:mod:`navreach.firmware.heights`), and a course with apex heights
    ``<prefix>_course_height_control(stage, h, q, u, steps, next_stage, next_h)``
    (:mod:`navreach.firmware.courseheights`).

    Raises
    ------
    FirmwareError
        For a result that is not planar with one control, a bad prefix or precision.
    """
    if isinstance(result, CourseHeightResult):
        header, source, report = render_course_heights(result, prefix, precision)
    elif isinstance(result, CourseResult):
        header, source, report = render_course(result, prefix, precision)
    elif isinstance(result, HeightResult):
        header, source, report = render_heights(result, prefix, precision)
    else:
        header, source, report = render(result, prefix, precision)
    out = Path(directory)
    files = [out / f"{prefix}.h", out / f"{prefix}.c", out / f"{prefix}_report.json"]
    report["header_sha256"] = hashlib.sha256(header.encode()).hexdigest()
    report["source_sha256"] = hashlib.sha256(source.encode()).hexdigest()
    texts = [header, source, json.dumps(report, indent=2, sort_keys=True) + "\n"]
    for path, text in zip(files, texts):
        with atomic_output(path) as tmp:
            tmp.write_bytes(text.encode("utf-8"))
    return FirmwareExport(files, report)
