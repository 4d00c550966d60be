"""What a notebook shows: the short reprs and HTML of scenarios and results, and figures
that display themselves (IPython's display protocol: ``_repr_png_``, ``_repr_html_``)."""

from __future__ import annotations

from html.parser import HTMLParser
from typing import Any

import pytest

from navreach.plotting import draw_figure, plot_funnel, plot_sagittal
from navreach.plotting.canvas import new_figure
from navreach.scenario import parse_scenario

from texts import SCENARIOS, SLIDER_YAML, TINY_YAML

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


class _Cells(HTMLParser):
    """The text of every table cell, and whether every tag was closed."""

    def __init__(self) -> None:
        super().__init__()
        self.open: list[str] = []
        self.cells: list[str] = []

    def handle_starttag(self, tag: str, attrs: Any) -> None:
        self.open.append(tag)

    def handle_endtag(self, tag: str) -> None:
        assert self.open.pop() == tag

    def handle_data(self, data: str) -> None:
        if self.open and self.open[-1] in ("td", "th"):
            self.cells.append(data)


def cells(html: str) -> list[str]:
    parser = _Cells()
    parser.feed(html)
    assert parser.open == []
    return parser.cells


def test_scenario_repr_and_html() -> None:
    scenario = parse_scenario(TINY_YAML + "start: {x: -0.5, xdot: 0.3}\n")
    assert repr(scenario) == "<Scenario 'tiny': hopper, K = 3, nominal sets, from <string>>"
    shown = cells(scenario._repr_html_())
    assert "x [m], xdot [m/s]" in shown and "-0.5, 0.3" in shown and "nominal" in shown
    course = parse_scenario((SCENARIOS / "course-gap-hurdle.yaml").read_text(encoding="utf-8"))
    assert repr(course).startswith("<Scenario 'course-gap-hurdle': hopper course of 2 obstacles, K = 30, course sets")
    assert "hopper course: gap, hurdle" in cells(course._repr_html_())


def test_a_warning_is_in_the_html() -> None:
    text = (SCENARIOS / "gap.yaml").read_text(encoding="utf-8").replace("touchdown_height: 0.32", "touchdown_height: -0.1")
    text = text.replace("[[1.0, 0.32], [1.3, 0.32]]", "[[1.0, -0.1], [1.3, -0.1]]")
    shown = cells(parse_scenario(text)._repr_html_())
    assert "warning" in shown and any(c.startswith("terrain: rises to 0 m") for c in shown)


@pytest.mark.parametrize("mode", ["float", "exact"])
def test_result_repr_and_html(result_of: Any, mode: str) -> None:
    result = result_of(TINY_YAML, mode)
    pieces = sum(len(R) for R in result.R)
    assert repr(result) == f"<ReachResult 'tiny': hopper, K = 3 (max_steps reached, no fixed point), {mode}, nominal sets, {pieces} pieces in R_0..R_3>"
    shown = cells(result._repr_html_())
    assert mode in shown and f"{pieces} in R_0..R_3" in shown
    assert shown[shown.index("P measure") + 1 : shown.index("P measure") + 3] == ["0", str(len(result.R[0]))]


def test_reprs_of_a_fixed_point_and_a_course(result_of: Any) -> None:
    slider = result_of(SLIDER_YAML.replace("max_steps: 3", "max_steps: 6"), "float")
    assert repr(slider).startswith("<ReachResult 'slider': affine, K = 3 (fixed point), float, nominal sets, ")
    import navreach

    course = navreach.compute_reach(parse_scenario((SCENARIOS / "course-gap-hurdle.yaml").read_text(encoding="utf-8")), max_steps=2)
    assert repr(course).startswith("<CourseResult 'course-gap-hurdle': hopper course of 2 stages, K = 2 (max_steps reached")
    html = course._repr_html_()
    cells(html)
    assert "stage 0: gap" in html and "stage 1: hurdle" in html


def test_figures_display_themselves(result_of: Any) -> None:
    result = result_of(TINY_YAML, "float")
    funnel = plot_funnel(result, label_bands=False)
    assert funnel.axes[0].get_xlabel().startswith("x") and funnel._repr_png_().startswith(PNG_MAGIC)
    sagittal = plot_sagittal(result)
    assert sagittal._repr_png_().startswith(PNG_MAGIC)
    assert draw_figure(result, "funnel", label_bands=False)._repr_png_().startswith(PNG_MAGIC)


def test_plots_into_given_axes_return_them(result_of: Any) -> None:
    result = result_of(TINY_YAML, "float")
    fig = new_figure((10.0, 4.0))
    left, right = fig.subplots(1, 2)
    assert plot_funnel(result, ax=left, label_bands=False) is left
    assert plot_sagittal(result, [], right) is right
    assert fig._repr_png_().startswith(PNG_MAGIC)
