"""Text and identifiers that reach the generated C: the one gate between a scenario and C.

A scenario file is data from anyone; the C it becomes is compiled into a robot's firmware.
Every string taken from a scenario (its name, state names, units) passes through
:func:`comment_text` before it is written into a C comment, and every prefix of a C symbol
through :func:`check_prefix`.  Nothing else from a scenario is written into C as text:
numbers are written by the emitter's own literal formatter.
"""

from __future__ import annotations

import re

from ..errors import FirmwareError

__all__ = ["MAX_PREFIX", "MAX_COURSE_PREFIX", "MAX_COURSE_HEIGHT_PREFIX", "check_prefix", "comment_text"]

#: The longest accepted ``--prefix``.  C99 guarantees 31 significant characters of an
#: external identifier; the longest exported name is ``<prefix>_control``.
MAX_PREFIX = 23
#: The longest prefix of an obstacle-course export, whose longest exported name is
#: ``<prefix>_course_control``.
MAX_COURSE_PREFIX = 16
#: The longest prefix of an export of a course with apex heights, whose longest exported
#: name is ``<prefix>_course_height_control`` (``navreach`` fits).
MAX_COURSE_HEIGHT_PREFIX = 9

_PREFIX = re.compile(r"[a-z][a-z0-9]*(?:_[a-z0-9]+)*")

# The characters a comment may keep as they are: printable ASCII less the backslash (a line
# splice, and the start of a universal character name) and the characters that open or close
# a comment or a trigraph, which are handled in pairs below.
_UNSAFE = re.compile(r"[^\x20-\x7e]|\\")

#: Identifiers the generated code must not define: the C99 keywords and the names that the
#: headers it includes (float.h, stddef.h, stdint.h) define or reserve, matched exactly.
_RESERVED = frozenset(
    """
    auto break case char const continue default do double else enum extern float for goto if
    inline int long register restrict return short signed sizeof static struct switch typedef
    union unsigned void volatile while _Bool _Complex _Imaginary
    NULL offsetof ptrdiff_t size_t wchar_t
    FLT_RADIX FLT_ROUNDS FLT_EVAL_METHOD DECIMAL_DIG FLT_MANT_DIG DBL_MANT_DIG LDBL_MANT_DIG
    FLT_DIG DBL_DIG LDBL_DIG FLT_MIN_EXP DBL_MIN_EXP LDBL_MIN_EXP FLT_MIN_10_EXP DBL_MIN_10_EXP
    LDBL_MIN_10_EXP FLT_MAX_EXP DBL_MAX_EXP LDBL_MAX_EXP FLT_MAX_10_EXP DBL_MAX_10_EXP
    LDBL_MAX_10_EXP FLT_MAX DBL_MAX LDBL_MAX FLT_EPSILON DBL_EPSILON LDBL_EPSILON FLT_MIN DBL_MIN
    LDBL_MIN
    """.split()
)
# stdint.h: every name of these shapes (int8_t, INT8_MAX, UINT_LEAST16_MIN, INTMAX_C, ...).
_STDINT = re.compile(
    r"u?int(?:_least|_fast)?(?:8|16|32|64)_t|u?int(?:max|ptr)_t"
    r"|U?INT(?:_LEAST|_FAST)?(?:8|16|32|64)_(?:MIN|MAX|C)|U?INT(?:MAX|PTR)_(?:MIN|MAX|C)"
    r"|(?:PTRDIFF|SIG_ATOMIC|SIZE|WCHAR|WINT)_(?:MIN|MAX)"
)


def comment_text(text: str) -> str:
    """*text* reduced to what can stand inside a C block comment and mean nothing to C.

    Non-printable and non-ASCII characters and the backslash become ``_``; ``*/`` and ``/*``
    (which would close or nest the comment) and ``??`` (a trigraph, still on in ``-std=c99``)
    are split by a space.  The result is one line of printable ASCII.

    >>> comment_text("x */ int f(void){return 0;} /*")
    'x * / int f(void){return 0;} / *'
    >>> comment_text("a\\nb??/")
    'a_b? ?/'
    """
    safe = _UNSAFE.sub("_", text)
    while True:
        split = safe.replace("*/", "* /").replace("/*", "/ *").replace("??", "? ?")
        if split == safe:
            return safe
        safe = split


def check_prefix(prefix: str, names: tuple[str, ...] = ()) -> str:
    """*prefix* if it makes safe C identifiers, else a :class:`FirmwareError`.

    A prefix is lower-case letters, digits and single underscores, starting with a letter and
    not ending with an underscore (``__`` and a leading ``_`` are reserved to the compiler, as
    GCC's ``__real`` is), at most :data:`MAX_PREFIX` characters.  *names* are the suffixes the
    export uses (``control`` for ``<prefix>_control``, ``H`` for ``<PREFIX>_H``); none of the
    resulting identifiers may be a C keyword or a name of float.h, stddef.h or stdint.h.

    >>> check_prefix("hopper")
    'hopper'
    """
    if not isinstance(prefix, str) or not _PREFIX.fullmatch(prefix):
        raise FirmwareError(
            f"prefix must be lower-case letters, digits and single underscores, starting with a letter "
            f"and not ending with an underscore; got {prefix!r}"
        )
    if len(prefix) > MAX_PREFIX:
        raise FirmwareError(f"prefix must be at most {MAX_PREFIX} characters; got {len(prefix)}")
    for name in names:
        ident = f"{prefix.upper() if name.isupper() else prefix}_{name}"
        if ident in _RESERVED or _STDINT.fullmatch(ident):
            raise FirmwareError(f"prefix {prefix!r} makes {ident}, a name the C headers define; choose another")
    return prefix
