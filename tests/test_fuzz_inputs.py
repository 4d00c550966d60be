"""Fuzzing what a user or an attacker can hand navreach: mutated scenario files and
abused command lines.  Whatever the input, the answer is a result or one line naming the
file (exit 1, or 2 for usage), never a traceback.  ``make fuzz`` runs these (and the
damaged result files of test_store.py) with many more examples."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from navreach.cli import app
from navreach.errors import NavreachError
from navreach.scenario import parse_scenario

from texts import SCENARIOS

BASE = yaml.safe_load((SCENARIOS / "gap.yaml").read_text(encoding="utf-8"))

#: What a value of the file may be replaced with: numbers of every size and sign, text
#: that looks like code or paths, nesting, and nothing.
VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**30), max_value=10**30)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20)
    | st.sampled_from(["*/", "1e999", "-0", "../../etc/passwd", "\x00", "nan", ""]),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=3),
    max_leaves=8,
)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path of the parsed scenario, leaves and inner nodes alike."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for key, value in node.items():
            out += _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            out += _paths(value, (*prefix, i))
    return out


PATHS = _paths(BASE)


def _mutated(path: tuple, value: Any, drop: bool) -> dict:
    doc = copy.deepcopy(BASE)
    node = doc
    for key in path[:-1]:
        node = node[key]
    if drop and isinstance(node, dict):
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return doc


def _one_line_or_scenario(text: str) -> None:
    try:
        scenario = parse_scenario(text, "fuzz.yaml")
    except NavreachError as exc:
        message = str(exc)
        assert message.startswith("fuzz.yaml") and "\n" not in message, message
        return
    # Accepted: every number that reached the scenario is finite.
    assert all(math.isfinite(v) for v in scenario.hopper.accel_limits)


@settings(suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(PATHS), VALUES, st.booleans())
def test_a_mutated_scenario_validates_or_fails_in_one_line(path: tuple, value: Any, drop: bool) -> None:
    _one_line_or_scenario(yaml.safe_dump(_mutated(path, value, drop), allow_unicode=True))


@given(st.text(max_size=300))
def test_any_text_as_a_scenario_fails_in_one_line(text: str) -> None:
    try:
        parse_scenario(text, "fuzz.yaml")
    except NavreachError as exc:
        assert str(exc).startswith("fuzz.yaml") and "\n" not in str(exc)


runner = CliRunner()

WORDS = st.sampled_from(
    ["compute", "query", "simulate", "plot", "info", "validate", "export-firmware", "run", "--start", "--trials", "--noise", "-o",
     "--points", "--seed", "--steps", "--max-steps", "--kind", "--prefix", "-", "--", "W", "1e308,1e308", "-1", "0", "nan", "x,y",
     "99999999999999999999", "/dev/null", "/dev/zero", "gap.h5", "missing.yaml", "--arithmetic", "exact", "--debug"]
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.lists(WORDS | st.text(max_size=6), min_size=1, max_size=6))
def test_an_abused_command_line_ends_in_one_line(tmp_path: Path, words: list[str]) -> None:
    # Nothing may be written outside tmp_path: the words name only relative paths there.
    import os

    here = os.getcwd()
    os.chdir(tmp_path)
    try:
        done = runner.invoke(app, words)
    finally:
        os.chdir(here)
    assert done.exit_code in (0, 1, 2, 130), (words, done.exit_code, done.stderr)
    assert "Traceback" not in done.stderr and "internal error" not in done.stderr, (words, done.stderr)
    if done.exit_code in (1, 2):
        assert len(done.stderr.strip().splitlines()) == 1, (words, done.stderr)
