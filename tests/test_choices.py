"""Tests of navreach.choices: every named choice defined once, as plain strings on disk."""

from __future__ import annotations

import json
import re
from enum import StrEnum

import pytest
from typer.testing import CliRunner

from navreach.choices import ArithmeticName, FigureKind, NoiseMode, Outcome, Policy, Precision, Region, ScenarioKind, choice_values
from navreach.cli import app
from navreach.geometry import EXACT, FLOAT, arithmetic
from navreach.plotting import KINDS
from navreach.query import REGIONS
from navreach.simulate import NOISE_MODES, OUTCOMES, POLICIES

#: The values as files, JSON and the command line spell them; changing one breaks files.
SPELLED = {
    ArithmeticName: ("float", "exact"),
    Policy: ("navreach", "max-accel", "max-decel", "relation-random"),
    NoiseMode: ("uniform", "vertices", "adversarial"),
    Outcome: ("goal", "obstacle", "lost", "outside", "max-strides"),
    FigureKind: ("funnel", "sagittal", "both"),
    Precision: ("float", "double"),
    Region: ("outside", "goal", "obstacle", "reachable", "lost", "deadlock"),
    ScenarioKind: ("hopper", "affine"),
}


@pytest.mark.parametrize("choice", list(SPELLED), ids=lambda c: c.__name__)
def test_values_are_the_plain_strings(choice: type[StrEnum]) -> None:
    assert choice_values(choice) == SPELLED[choice]
    assert all(type(v) is str for v in choice_values(choice))
    for member, text in zip(choice, SPELLED[choice]):
        assert member == text and hash(member) == hash(text) and str(member) == text and f"{member}" == text
        assert json.dumps(member) == json.dumps(text)
        assert choice(text) is member


def test_library_tuples_are_the_choices() -> None:
    assert POLICIES == SPELLED[Policy]
    assert OUTCOMES == SPELLED[Outcome]
    assert NOISE_MODES == SPELLED[NoiseMode]
    assert KINDS == SPELLED[FigureKind]
    assert REGIONS == SPELLED[Region][:-1]  # deadlock is for courses only
    assert all(type(v) is str for v in POLICIES + OUTCOMES + NOISE_MODES + KINDS + REGIONS)
    assert (arithmetic(ArithmeticName.FLOAT), arithmetic("exact")) == (FLOAT, EXACT)
    assert (FLOAT.name, EXACT.name) == SPELLED[ArithmeticName]


@pytest.mark.parametrize(
    "command, option, choice",
    [
        ("compute", "--arithmetic", ArithmeticName),
        ("simulate", "--policy", Policy),
        ("simulate", "--noise-mode", NoiseMode),
        ("plot", "--kind", FigureKind),
        ("export-firmware", "--precision", Precision),
    ],
)
def test_cli_offers_exactly_the_choices(command: str, option: str, choice: type[StrEnum]) -> None:
    result = CliRunner().invoke(app, [command, "--help"], env={"COLUMNS": "200"}, terminal_width=200)
    assert result.exit_code == 0, result.output
    line = next(line for line in result.output.splitlines() if f"{option} " in line)
    # typer writes the choices as <a|b> (or [a|b] in older releases).
    offered = re.search(r"[<\[]([a-z-]+(?:\|[a-z-]+)+)[>\]]", line)
    assert offered is not None, line
    assert tuple(offered.group(1).split("|")) == SPELLED[choice]
