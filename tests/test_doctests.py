"""The ``>>>`` examples of the public docstrings run, and say what they show."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "navreach.course",
    "navreach.heights",
    "navreach.hopper",
    "navreach.export",
    "navreach.files",
    "navreach.firmware.ctext",
    "navreach.firmware.emulation",
    "navreach.firmware.template",
    "navreach.geometry.planar",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(name)
    failed, attempted = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert attempted > 0 and failed == 0
