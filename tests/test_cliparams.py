"""cliparams: every parameter of every command reads its text as typer's own (pydantic)
coercion does, value for value and message for message, without importing pydantic."""

from __future__ import annotations

import math
from enum import Enum
from pathlib import Path
from typing import Any

import pytest
import typer
import typer.main

from navreach import cliparams
from navreach.cli import app

#: Texts of every kind, the awkward ones included (blanks, signs, underscores, other
#: scripts' digits, hexadecimal, infinities, empty).
NUMBERS = [
    "5", " 5 ", "+3", "-0", "0", "1", "9", "10", "11", "1024", "1025", "5.0", "5.00", "5.5", "1_000", "1__0", "_1", "0x10", "5e2", "1e-3",
    ".5", "5.", "", " ", "abc", "१२", "nan", "NaN", "inf", "-inf", "+inf", "Infinity", "1e400", "0x1p3", "-1", "4000", "3600", "99999999999999999999",
]
BOOLEANS = ["true", "True", " yes ", "No", "off", "t", "F", "1", "0", "2", "", "x"]
WORDS = ["a", "", "-", "ü", " two words "]


def _parameters() -> list[tuple[str, Any, Any]]:
    """``(where, parameter, context)`` of the group and every command."""
    group = typer.main.get_command(app)
    root = typer.Context(group, info_name="navreach")
    out = [(f"navreach {p.name}", p, root) for p in group.get_params(root)]
    for name in group.list_commands(root):  # type: ignore[attr-defined]
        command = group.get_command(root, name)  # type: ignore[attr-defined]
        ctx = typer.Context(command, info_name=name, parent=root)
        out += [(f"{name} {p.name}", p, ctx) for p in command.get_params(ctx)]
    return out


PARAMETERS = _parameters()


def _texts(param: Any, tmp_path: Path) -> list[Any]:
    annotation = param.type_descriptor.annotation
    leaf = getattr(annotation, "__args__", (annotation,))[0] if getattr(annotation, "__origin__", None) is list else annotation
    if isinstance(leaf, type) and issubclass(leaf, Enum):
        values = [str(c.value) for c in leaf]
        texts: list[Any] = [*values, *(v.upper() for v in values), "map", "", *leaf]
    elif leaf is bool:
        texts = [*BOOLEANS, True, False]
    elif leaf in (int, float):
        texts = [*NUMBERS, 3, 2.0, 2.5]
    elif leaf is Path:
        (tmp_path / "file.txt").write_text("x")
        texts = [*WORDS, str(tmp_path / "file.txt"), str(tmp_path), str(tmp_path / "missing" / "x.h5"), tmp_path]
    else:
        texts = WORDS
    texts.append(param.default)
    if param.multiple or param.nargs == -1:
        return [None, tuple(t for t in texts if isinstance(t, str)), ("a",), ()]
    return texts


def _outcome(runtime: Any, value: Any, param: Any, ctx: Any) -> tuple[str, Any]:
    try:
        got = runtime.coerce(value, param=param, ctx=ctx)
    except typer.BadParameter as exc:
        # pydantic puts "Value error, " before a validator's message (a choice's); the
        # plain coercion says the message alone.
        return "error", exc.format_message().replace("Value error, ", "")
    if isinstance(got, float) and math.isnan(got):
        return "nan", None
    return type(got).__name__, got


@pytest.mark.parametrize("where, param, ctx", PARAMETERS, ids=[w for w, _, _ in PARAMETERS])
def test_plain_coercion_is_typers(where: str, param: Any, ctx: Any, tmp_path: Path) -> None:
    if not hasattr(param, "type_descriptor"):  # click's own (--help): never coerced by pydantic
        return
    cliparams.install([param])
    assert "get_runtime_param" in vars(param), f"{where}: no plain coercion; the command would import pydantic"
    plain = param.get_runtime_param()
    typers = type(param).get_runtime_param(param)  # typer's own, through pydantic
    assert plain is not typers
    for value in _texts(param, tmp_path):
        assert _outcome(plain, value, param, ctx) == _outcome(typers, value, param, ctx), (where, value)


def test_other_kinds_keep_typers_coercion() -> None:
    """A parameter cliparams does not know (a tuple, a parser) is left to typer."""

    def command(
        pair: tuple[int, int] = typer.Option((1, 2), "--pair"),
        parsed: int = typer.Option(0, "--parsed", parser=int),
        clamped: int = typer.Option(0, "--clamped", min=0, max=3, clamp=True),
        plain: int = typer.Option(0, "--plain"),
    ) -> None:
        pass

    one = typer.Typer()
    one.command()(command)
    params = {p.name: p for p in typer.main.get_command(one).params if p.name in ("pair", "parsed", "clamped", "plain")}
    cliparams.install(list(params.values()))
    assert [name for name, p in params.items() if "get_runtime_param" in vars(p)] == ["plain"]
