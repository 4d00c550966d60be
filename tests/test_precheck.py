"""Tests of navreach.precheck: validate's goal-meets-domain check without the geometry
engine says what building the whole problem (navreach.problem.check_problem) says."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navreach.errors import ScenarioError
from navreach.precheck import check_scenario_sets
from navreach.problem import check_problem
from navreach.scenario import load_scenario, parse_scenario

from texts import CUBE_YAML, SCENARIOS, SLIDER_YAML, bundled


def _outcome(check, scenario) -> str | None:  # type: ignore[no-untyped-def]
    try:
        check(scenario)
    except ScenarioError as exc:
        return str(exc)
    return None


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda p: p.stem)
def test_bundled_scenarios_pass(path) -> None:  # type: ignore[no-untyped-def]
    scenario = load_scenario(path)  # from the file: a scenario may read a scan beside it
    assert _outcome(check_scenario_sets, scenario) is None is _outcome(check_problem, scenario)


@settings(max_examples=25)
@given(lo=st.floats(-1.0, 1.9), width=st.one_of(st.floats(1e-5, 3.0), st.floats(1e-5, 1e-3)), v=st.floats(0.0, 1.5))
def test_hopper_domains_that_may_miss_the_goal(lo: float, width: float, v: float) -> None:
    """Domains from far before the gap to over it, some meeting G in a sliver only."""
    text = bundled("gap").replace("domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}", f"domain: {{x: [{lo:.17e}, {lo + width:.17e}], xdot: [-1.5, {v:.17e}]}}")
    scenario = parse_scenario(re.sub(r"^start:.*\n", "", text, flags=re.MULTILINE))
    assert _outcome(check_scenario_sets, scenario) == _outcome(check_problem, scenario)


def test_a_hopper_domain_thinner_than_the_sliver_rule() -> None:
    text = bundled("gap").replace("domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}", "domain: {x: [0.0, 1.0e-8], xdot: [-1.5, 1.5]}")
    outcome = _outcome(check_scenario_sets, parse_scenario(re.sub(r"^start:.*\n", "", text, flags=re.MULTILINE)))
    assert outcome is not None and "task.domain: has empty interior" in outcome


@pytest.mark.parametrize("domain, met", [("{lower: [-2, -1], upper: [2, 1]}", True), ("{lower: [-2, 0.6], upper: [2, 1]}", False)])
def test_affine_goal_and_domain(domain: str, met: bool) -> None:
    text = SLIDER_YAML.replace("domain: {lower: [-2, -1], upper: [2, 1]}", f"domain: {domain}").replace(
        "  - {lower: [1.5, -1], upper: [2, 1]}", "  - {lower: [1.5, 0.6], upper: [2, 1]}"
    )
    scenario = parse_scenario(text)
    outcome = _outcome(check_scenario_sets, scenario)
    assert outcome == _outcome(check_problem, scenario)
    assert (outcome is None) is met


def test_higher_dimensions_are_checked_by_the_problem() -> None:
    scenario = parse_scenario(CUBE_YAML)
    assert _outcome(check_scenario_sets, scenario) is None
    missing = parse_scenario(CUBE_YAML.replace("{lower: [-0.5, -0.5, -0.5], upper: [0.5, 0.5, 0.5]}", "{lower: [3, 3, 3], upper: [4, 4, 4]}"))
    assert "does not meet the domain" in (_outcome(check_scenario_sets, missing) or "")


@pytest.mark.parametrize("xdot_hi, met", [(1.5, True), (0.05, False)])
def test_an_obstacle_of_many_segments_is_checked_by_the_problem(tmp_path: Path, xdot_hi: float, met: bool) -> None:
    """A hurdle of six segments has more rows than the enumeration takes (lowdim.MAX_ROWS):
    the answer then comes from building the problem, never from the row limit."""
    shutil.copy(SCENARIOS / "scan-course.csv", tmp_path)
    path = tmp_path / "scan-course.yaml"
    path.write_text(re.sub(r"^start:.*\n", "", bundled("scan-course"), flags=re.MULTILINE).replace("xdot: [-1.5, 1.5]", f"xdot: [-1.5, {xdot_hi}]"), encoding="utf-8")
    scenario = load_scenario(path)
    outcome = _outcome(check_scenario_sets, scenario)
    assert outcome == _outcome(check_problem, scenario)
    assert outcome is None if met else "does not meet the domain D" in (outcome or "")
