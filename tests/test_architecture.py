"""The layout's promises, checked on the source: no import cycles, no reaching into
another module's private names, and the heavy libraries only where they belong."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / "src"
PACKAGE = SRC / "navreach"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_type_checking(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def _imports(name: str) -> list[tuple[str, str]]:
    """``(imported module, imported name or "")`` for every import in module *name*,
    function-level ones included, ``if TYPE_CHECKING`` blocks left out."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = {id(n) for block in ast.walk(tree) if _is_type_checking(block) for n in ast.walk(block)}
    out = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out += [(alias.name, "") for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                out.append((sub, "") if sub in MODULES else (target, alias.name))
    return [(m, n) for m, n in out if m.split(".")[0] == "navreach" or m in MODULES]


def _graph() -> dict[str, set[str]]:
    return {name: {m for m, _ in _imports(name) if m in MODULES and m != name} for name in MODULES}


def test_no_import_cycles() -> None:
    graph = _graph()
    # A package's __init__ re-exports its modules; an edge into a package stands for the
    # modules it names, so cycles through an __init__ count too.
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append(stack[stack.index(nxt) :] + [nxt])
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name)
    # The lazy top-level package imports nothing at import time but its version.
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


def test_no_module_imports_another_modules_private_names() -> None:
    leaks = [
        f"{name} imports {target}.{imported}"
        for name in MODULES
        for target, imported in _imports(name)
        if imported.startswith("_") and not imported.startswith("__") and target != name
    ]
    assert not leaks, "\n".join(leaks)


@pytest.mark.parametrize(
    "library, owners",
    [
        ("cdd", {"navreach.geometry.enumeration"}),
        ("matplotlib", {m for m in MODULES if m.startswith("navreach.plotting")}),
        ("h5py", {"navreach.store"}),
        ("dask", {"navreach.sweep_run"}),
        ("distributed", {"navreach.sweep_run"}),
        ("pyarrow", {"navreach.sweep_table"}),
    ],
)
def test_heavy_libraries_stay_in_their_modules(library: str, owners: set[str]) -> None:
    users = set()
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import) and any(a.name.split(".")[0] == library for a in node.names):
                users.add(name)
            elif isinstance(node, ast.ImportFrom) and not node.level and (node.module or "").split(".")[0] == library:
                users.add(name)
    assert users <= owners, users - owners


def test_the_command_line_starts_without_the_heavy_libraries() -> None:
    import subprocess
    import sys

    code = (
        "import sys, navreach.cli, navreach; "
        "print(' '.join(m for m in ('h5py', 'cdd', 'scipy', 'matplotlib', 'numpy', 'dask', 'distributed', 'pyarrow') if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == ""


#: What each command may not import, whatever it is given (issue: start time).
_NOT_AT_START = ("h5py", "cdd", "scipy", "matplotlib")
#: What the start time also watches: the command line's own libraries, and pydantic, which
#: typer would import to read the options (navreach.cliparams reads them instead).
_WATCHED = (*_NOT_AT_START, "numpy", "typer", "rich", "pydantic")


def _modules_after(argv: list[str], prints: str = "", watched: tuple[str, ...] = _NOT_AT_START) -> set[str]:
    """The *watched* libraries in sys.modules after ``navreach ARGV`` ran in a fresh
    interpreter through the program's entry point (and printed *prints*)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from navreach.entry import main\n"
        f"sys.argv = ['navreach', *{argv!r}]\n"
        "try:\n    main()\nexcept SystemExit:\n    pass\n"
        f"print(' '.join(m for m in {watched!r} if m in sys.modules), file=sys.stderr)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert prints in done.stdout, done.stdout + done.stderr
    return set(done.stderr.strip().splitlines()[-1].split()) if done.stderr.strip() else set()


@pytest.mark.parametrize("argv, prints", [(["--help"], "Usage"), (["--version"], "navreach"), (["validate", "--help"], "Usage")])
def test_help_and_version_import_no_heavy_library(argv: list[str], prints: str) -> None:
    assert _modules_after(argv, prints) & {*_NOT_AT_START, "numpy", "pydantic"} == set()


def test_version_imports_not_even_the_command_line() -> None:
    assert _modules_after(["--version"], "navreach 0.", _WATCHED) == set()
    assert _modules_after(["--debug", "--version"], "navreach 0.", _WATCHED) == {"typer", "rich"}  # typer's own --version


def test_validate_imports_no_heavy_library() -> None:
    # The scanned course's hurdle has six segments: its leap set has more rows than
    # geometry.lowdim enumerates, so its check builds the problem (with cdd).
    scenarios = sorted(str(p) for p in (SRC.parent / "scenarios").glob("*.yaml") if p.stem != "scan-course")
    assert _modules_after(["validate", *scenarios], ": ok (") == set()


def test_query_and_simulate_import_no_matplotlib(tmp_path: Path) -> None:
    from navreach.result import compute_reach
    from navreach.scenario import parse_scenario
    from navreach.store import write_result

    from texts import TINY_YAML

    result_file = tmp_path / "tiny.h5"
    write_result(compute_reach(parse_scenario(TINY_YAML)), result_file)
    # A query of states is answered by navreach.fastquery: no typer, rich or pydantic; with
    # an option it goes to the command line, which prints its JSON lines itself (no rich).
    assert _modules_after(["query", str(result_file), "0.5", "1.0"], '"region": "reachable"', _WATCHED) == {"numpy", "h5py", "cdd"}
    assert _modules_after(["query", str(result_file), "0.5", "1.0", "--stage", "0"], '"region": "reachable"', _WATCHED) == {"numpy", "h5py", "cdd", "typer"}
    assert "matplotlib" not in _modules_after(["simulate", str(result_file), "--start", "0.5,1.0"], "outcome:")


def test_public_names_load_on_first_use() -> None:
    import navreach
    import navreach.simulate

    assert callable(navreach.simulate) and navreach.simulate.__name__ == "simulate"
    assert set(navreach.__all__) <= set(dir(navreach))
    for name in navreach.__all__:
        assert getattr(navreach, name) is not None
    with pytest.raises(AttributeError):
        navreach.no_such_name  # noqa: B018
