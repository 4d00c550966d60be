"""Plain coercion of the command line's values, so that no command imports pydantic.

typer (from 0.24 on) turns every option's text into its value through a pydantic
``TypeAdapter``; importing pydantic and building the adapters takes about 0.15 s of CPU,
more than most of navreach's answers, and every command pays it.  The parameters of
navreach are of a few plain kinds (a path, a word, a whole or real number with optional
bounds, one of an enum's values, or a list of one of them), and :func:`install` gives each
of those a coercion that is the same function of the text, with the same messages (less
pydantic's "Value error, " before a choice's), in a few lines of Python.  A parameter of any other kind, and a typer without this coercion
step, keep typer's own.  ``tests/test_cliparams.py`` holds both ways to the same answers
on every kind.
"""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any, get_args, get_origin

import typer

#: pydantic's lax reading of an integer: ASCII digits, ``_`` between them, a sign, an
#: all-zero fraction (``5.0``, not ``5.``), blanks around.
_INTEGER = re.compile(r"\s*[+-]?[0-9](?:_?[0-9])*(?:\.0+)?\s*")

#: The words pydantic reads as a boolean (in any case).
_TRUE, _FALSE = {"1", "on", "t", "true", "y", "yes"}, {"0", "off", "f", "false", "n", "no"}

_NOT_BOOLEAN = "Input should be a valid boolean, unable to interpret input"
_NOT_INTEGER = "Input should be a valid integer, unable to parse string as an integer"
_NOT_NUMBER = "Input should be a valid number, unable to parse string as a number"


def _bound(number: float) -> str:
    """A bound as pydantic prints it: a whole float without its ``.0``."""
    return str(int(number)) if isinstance(number, float) and number.is_integer() else str(number)


def _boolean(value: Any) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, str):
        word = value.strip().lower()
        if word in _TRUE or word in _FALSE:
            return word in _TRUE
        if word == "":  # typer reads an empty value as false
            return False
    elif isinstance(value, (int, float)) and value in (0, 1):
        return bool(value)
    raise ValueError(_NOT_BOOLEAN)


def _integer(text: str) -> int:
    if _INTEGER.fullmatch(text) is None:
        raise ValueError(_NOT_INTEGER)
    return int(text.strip().partition(".")[0])


def _real(text: str) -> float:
    if not text.isascii() or text.strip().lower().lstrip("+-").startswith("0x"):
        raise ValueError(_NOT_NUMBER)
    try:
        return float(text)
    except ValueError:
        raise ValueError(_NOT_NUMBER) from None


@dataclass(frozen=True)
class _Plain:
    """The coercion of one parameter: *kind* is ``bool``, ``path``, ``str``, ``int``,
    ``float`` or ``choice``; *many* for a list of them."""

    kind: str
    many: bool
    info: Any  # typer's ParameterInfo: bounds, path checks, choices' case
    choices: tuple[Enum, ...] = ()

    def coerce(self, value: Any, param: Any, ctx: Any) -> Any:
        """typer's coercion contract: ``None`` stays missing, a list stays a list."""
        multi = param.multiple or param.nargs == -1
        if value is None:
            return () if multi else None
        if multi and isinstance(value, str):
            raise typer.BadParameter("Value must be an iterable.", ctx=ctx, param=param)
        try:
            if self.many:
                return [self.one(v, ctx) for v in (value if isinstance(value, (list, tuple)) else [value])]
            return self.one(value, ctx)
        except ValueError as exc:
            raise typer.BadParameter(str(exc), ctx=ctx, param=param) from None

    def one(self, value: Any, ctx: Any) -> Any:
        if self.kind == "path":
            return self.path(value)
        if self.kind == "bool":
            return _boolean(value)
        if self.kind == "str":
            return value if isinstance(value, str) else str(value)
        if self.kind == "choice":
            return self.choice(value, ctx)
        number: float
        if self.kind == "int":
            if isinstance(value, float) and not value.is_integer():
                raise ValueError("Input should be a valid integer, got a number with a fractional part")
            number = int(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else _integer(str(value))
        else:
            number = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else _real(str(value))
        low, high = self.info.min, self.info.max
        if low is not None and number < low:
            raise ValueError(f"Input should be greater than or equal to {_bound(low)}")
        if high is not None and not number <= high:
            raise ValueError(f"Input should be less than or equal to {_bound(high)}")
        return number

    def path(self, value: Any) -> Path:
        """A Path, checked as typer checks one that exists (the defaults: readable)."""
        info = self.info
        path = value if isinstance(value, Path) else Path(value)
        if info.file_okay and info.allow_dash and os.fspath(path) == "-":
            return path
        if info.resolve_path:
            path = Path(os.path.realpath(path))
        label = "file" if info.file_okay and not info.dir_okay else "dir" if info.dir_okay and not info.file_okay else "path"
        try:
            st = os.stat(path)
        except OSError:
            if not info.exists:
                return path
            raise ValueError(f"{label} {str(value)!r} does not exist.") from None
        where = repr(str(value))
        if not info.file_okay and stat.S_ISREG(st.st_mode):
            raise ValueError(f"{label} {where} is a file.")
        if not info.dir_okay and stat.S_ISDIR(st.st_mode):
            raise ValueError(f"{label} {where} is a directory.")
        if info.readable and not os.access(path, os.R_OK):
            raise ValueError(f"{label} {where} is not readable.")
        if info.writable and not os.access(path, os.W_OK):
            raise ValueError(f"{label} {where} is not writable.")
        return path

    def choice(self, value: Any, ctx: Any) -> Enum:
        if isinstance(value, Enum) and value in self.choices:
            return value

        def normed(text: str) -> str:
            if ctx is not None and ctx.token_normalize_func is not None:
                text = ctx.token_normalize_func(text)
            return text if self.info.case_sensitive else text.casefold()

        wanted = normed(str(value))
        names = {choice: normed(str(choice.value)) for choice in self.choices}
        for choice, name in names.items():
            if name == wanted:
                return choice
        raise ValueError(f"{value!r} is not one of {', '.join(map(repr, names.values()))}.")


def _plain_for(annotation: Any, info: Any) -> _Plain | None:
    many = get_origin(annotation) is list
    if many:
        args = get_args(annotation)
        if len(args) != 1:
            return None
        annotation = args[0]
    if getattr(info, "parser", None) is not None or getattr(info, "click_type", None) is not None:
        return None
    if isinstance(annotation, type) and issubclass(annotation, Enum):
        return _Plain("choice", many, info, tuple(annotation))
    kind = {bool: "bool", Path: "path", str: "str", int: "int", float: "float"}.get(annotation)
    if kind is None or (kind == "path" and getattr(info, "path_type", None) not in (None, Path)):
        return None
    if kind in ("int", "float") and getattr(info, "clamp", False):
        return None
    return _Plain(kind, many, info)


def install(params: list[Any]) -> None:
    """Give each of *params* (typer's parameters) the plain coercion of its kind, where
    typer coerces through pydantic and the kind is one of the plain ones."""
    for param in params:
        descriptor = getattr(param, "type_descriptor", None)
        if descriptor is None or not hasattr(param, "get_runtime_param") or getattr(descriptor, "file_annotation", None) is not None:
            continue
        plain = _plain_for(descriptor.annotation, descriptor.parameter_info)
        if plain is not None:
            param.get_runtime_param = lambda plain=plain: plain
