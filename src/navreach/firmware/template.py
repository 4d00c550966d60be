"""The C templates of the export, read from ``templates/`` beside this module.

The C text lives in real files so that a C programmer can read and edit it:
``header.h.in`` (the export's ``<prefix>.h``), ``source.c.in`` (its ``<prefix>.c``), which
takes the concave search (``concave.c.in``) and the union search (``union.c.in``) as
``${concave}`` and ``${union}``, each only when some target needs it, so that no unused
function or table is emitted; ``course_header.h.in`` and ``course_source.c.in`` for an
obstacle course (``${mode_sources}``: each stage's ``source.c.in``, its header inline),
``height_header.h.in`` and ``height_source.c.in`` for apex-height modes (the same, one
controller per apex height), ``course_height_header.h.in`` and ``course_height_source.c.in``
for a course with apex heights (one controller per pair of stage and apex height); and the
emulation harness (``emu_main.c.in``,
``emu_startup.c.in``, ``emu_link.ld.in``: a bare-metal program for the Cortex-M4 of QEMU's
mps2-an386 board that calls the controller on a fixed list of states and prints each answer
over semihosting; not part of the export).

They are :class:`string.Template` texts: ``${p}`` is the prefix, ``${P}`` the upper-case
prefix, ``$$`` a literal dollar sign.  Every byte of a file reaches the output, so the
output stays reproducible only as long as the files do: ``concave.c.in`` and
``union.c.in`` end with a blank line that separates them from what follows in
``source.c.in``.
"""

from __future__ import annotations

import re
from importlib.resources import files
from string import Template

__all__ = [
    "CONCAVE_SOURCE",
    "COURSE_HEADER",
    "COURSE_HEIGHT_HEADER",
    "COURSE_HEIGHT_SOURCE",
    "COURSE_SOURCE",
    "C_NAMES",
    "EMU_LINKER",
    "EMU_MAIN",
    "EMU_STARTUP",
    "HEADER",
    "HEIGHT_HEADER",
    "HEIGHT_SOURCE",
    "SOURCE",
    "UNION_SOURCE",
    "load_template",
]

#: The folder of the template files, inside the package (shipped as package data).
TEMPLATE_DIR = "templates"


def load_template(name: str) -> Template:
    """The template file *name* of ``navreach/firmware/templates/``.

    Parameters
    ----------
    name
        The file name, such as ``"header.h.in"``.

    Returns
    -------
    string.Template
        Its text, read as UTF-8 with universal newlines (a checkout with CRLF line ends
        gives the same output).

    >>> load_template("emu_link.ld.in").substitute(p="hop").splitlines()[0][:8]
    '/* link.'
    """
    return Template((files(__package__) / TEMPLATE_DIR / name).read_text(encoding="utf-8"))


HEADER = load_template("header.h.in")
SOURCE = load_template("source.c.in")
CONCAVE_SOURCE = load_template("concave.c.in")
UNION_SOURCE = load_template("union.c.in")
COURSE_HEADER = load_template("course_header.h.in")
COURSE_SOURCE = load_template("course_source.c.in")
HEIGHT_HEADER = load_template("height_header.h.in")
HEIGHT_SOURCE = load_template("height_source.c.in")
COURSE_HEIGHT_HEADER = load_template("course_height_header.h.in")
COURSE_HEIGHT_SOURCE = load_template("course_height_source.c.in")
EMU_MAIN = load_template("emu_main.c.in")
EMU_STARTUP = load_template("emu_startup.c.in")
EMU_LINKER = load_template("emu_link.ld.in")

#: The suffixes of every identifier the templates define or use (``control`` of
#: ``${p}_control``, ``H`` of ``${P}_H``), for :func:`~navreach.firmware.ctext.check_prefix`.
C_NAMES = tuple(
    sorted({name for t in (HEADER, SOURCE, CONCAVE_SOURCE, UNION_SOURCE, COURSE_HEADER, COURSE_SOURCE, HEIGHT_HEADER, HEIGHT_SOURCE,
                         COURSE_HEIGHT_HEADER, COURSE_HEIGHT_SOURCE, EMU_MAIN, EMU_STARTUP, EMU_LINKER)
            for name in re.findall(r"\$\{[pP]\}_([A-Za-z0-9_]+)", t.template)})
)
