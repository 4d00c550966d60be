"""The ``>>>`` examples of the public docstrings run, and say what they show."""

from __future__ import annotations

import doctest
import importlib
import re
import shutil
from pathlib import Path

import pytest

MODULES = [
    "navreach.course",
    "navreach.export",
    "navreach.files",
    "navreach.lazyload",
    "navreach.frame",
    "navreach.heights",
    "navreach.courseheights",
    "navreach.hopper",
    "navreach.summary",
    "navreach.firmware.ctext",
    "navreach.firmware.emulation",
    "navreach.firmware.heights",
    "navreach.firmware.render",
    "navreach.firmware.template",
    "navreach.geometry.affine",
    "navreach.geometry.planar",
    "navreach.terrain",
    "navreach.sweep",
    "navreach.sweep_table",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(name)
    failed, attempted = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert attempted > 0 and failed == 0


DOCS = Path(__file__).resolve().parent.parent / "docs"
SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def test_the_api_page_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """docs/api.md, from a folder holding the bundled scenarios (as the repository's root)."""
    shutil.copytree(SCENARIOS, tmp_path / "scenarios")
    monkeypatch.chdir(tmp_path)
    failed, attempted = doctest.testfile(str(DOCS / "api.md"), module_relative=False, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert attempted > 50 and failed == 0


def test_the_api_page_names_every_public_name() -> None:
    import navreach

    headings = [line for line in (DOCS / "api.md").read_text(encoding="utf-8").splitlines() if line.startswith("### ")]
    named = {name for line in headings for name in re.findall(r"`([A-Za-z_]+)`", line)}
    assert set(navreach.__all__) - {"__version__"} == named
