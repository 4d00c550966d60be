"""Obstacles from terrain in scenario files (``obstacles: auto``, ``terrain: {points}``) and
the ``navreach terrain`` command that writes them out."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner, Result

from navreach.cli import app
from navreach.errors import ScenarioError
from navreach.scenario import load_hopper, load_scenario, parse_scenario
from navreach.terrain_scenario import terrain_scenario

from clicheck import assert_error

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"

HOPPER = """hopper:
  apex_height: 0.65
  touchdown_height: 0.32
  stance_time: 0.2
  accel_limits: [-0.5, 0.5]
"""

runner = CliRunner()


def invoke(*args: object) -> Result:
    return runner.invoke(app, [str(a) for a in args])


def _auto(name: str) -> str:
    """The bundled scenario *name* with its hand-placed obstacles replaced by ``auto``."""
    text = (SCENARIOS / f"{name}.yaml").read_text(encoding="utf-8")
    text = re.sub(r"  obstacles:.*?\n(    - .*\n)+", "  obstacles: auto\n", text)
    text = re.sub(r"  direction: 1.*\n  obstacle:.*\n(    - .*\n)+", "  obstacles: auto\n", text)
    assert "obstacles: auto" in text
    return text


@pytest.mark.parametrize("name", ["gap", "ledge", "hurdle", "course-gap-hurdle"])
def test_obstacles_auto_gives_the_hand_placed_scenario(name: str) -> None:
    hand = load_scenario(SCENARIOS / f"{name}.yaml")
    auto = parse_scenario(_auto(name), f"{name}.yaml")
    assert auto.hopper == hand.hopper
    assert auto.course == hand.course


def _scan(path: Path, seed: int = 3) -> Path:
    """A noisy scan of the gap scenario's terrain: 0.3 m of no returns over the gap."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.5, 2.5, 6000)
    x = x[(x < 1.0) | (x > 1.3)]
    y = rng.normal(0.0, 0.005, len(x))
    np.savetxt(path, np.column_stack([x, y]), delimiter=",", header="x,y", comments="", fmt="%.5f")
    return path


def test_a_scan_terrain_is_read_relative_to_the_scenario_file(tmp_path: Path) -> None:
    (tmp_path / "scans").mkdir()
    _scan(tmp_path / "scans" / "gap.csv")
    text = _auto("gap").replace(
        "terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.5, 0.0]]",
        "terrain: {points: scans/gap.csv, bin_width: 0.02}",
    )
    path = tmp_path / "gap-scan.yaml"
    path.write_text(text, encoding="utf-8")
    scenario = load_scenario(path)
    ((seg,),) = [ob.segments for ob in scenario.hopper.obstacles]
    # The gap's rims are within a bin of the true edges, one leg length above the noisy ground.
    assert 0.98 <= seg.start[0] <= 1.0 and 1.3 <= seg.end[0] <= 1.32
    assert abs(seg.start[1] - 0.32) < 0.02 and abs(seg.end[1] - 0.32) < 0.02
    assert scenario.hopper.terrain is not None and len(scenario.hopper.terrain) > 10


@pytest.mark.parametrize(
    ("edit", "key", "message"),
    [
        (("terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.5, 0.0]]", ""), "task.obstacles", "auto needs a terrain"),
        (("  obstacles: auto\n", "  obstacles: auto\n  terrain_threshold: 0\n"), "task.terrain_threshold", "must be positive"),
        (("  accel_limits: [-0.5, 0.5]      # [u_min, u_max]\n", "  accel_limits: [-0.5, 0.5]\n  leg_length: -0.1\n"), "hopper.leg_length", "must be positive"),
        (("[1.0, -0.6], [1.3, -0.6]", "[1.0, 0.6], [1.3, 0.6]"), "task.obstacles", "not leapable at apex height 0.65 m: its segments reach y = 0.92 m"),
        (("[1.0, -0.6], [1.3, -0.6]", "[1.0, 0.0], [1.3, 0.0]"), "task.obstacles", "the terrain has no obstacle"),
        (("[1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.5, 0.0]", "[0.9, -0.6], [1.3, 0.0], [2.5, 0.0]"), "task.obstacles", "x = 0.9 is less than x = 1"),
        (("terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.5, 0.0]]", "terrain: [[0, 0], [0.3, 0.2], [0.6, 0], [0.9, 0.2]]"), "task.obstacles", "no ground level"),
        (("terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.5, 0.0]]", "terrain: {points: missing.csv}"), "terrain.points", "missing.csv: cannot read points file"),
    ],
)
def test_auto_errors_name_the_file_and_key(edit: tuple[str, str], key: str, message: str) -> None:
    text = _auto("gap")
    assert edit[0] in text
    text = text.replace(*edit)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "gap.yaml")
    assert info.value.source == "gap.yaml"
    assert info.value.key == key
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_load_hopper_takes_a_hopper_file_or_a_whole_scenario(tmp_path: Path) -> None:
    path = tmp_path / "hopper.yaml"
    path.write_text(HOPPER + "  leg_length: 0.3\ngravity: 9.8\n", encoding="utf-8")
    hop = load_hopper(path)
    assert (hop.apex_height, hop.leg_length, hop.gravity) == (0.65, 0.3, 9.8)
    whole = load_hopper(SCENARIOS / "gap.yaml")
    assert whole.leg_length is None and whole.touchdown_height == 0.32
    path.write_text(HOPPER.replace("0.32", "0.7"), encoding="utf-8")
    with pytest.raises(ScenarioError, match="hopper.touchdown_height: must be below apex_height"):
        load_hopper(path)


# --------------------------------------------------------------------------------------
# navreach terrain
# --------------------------------------------------------------------------------------


@pytest.fixture
def hopper_file(tmp_path: Path) -> Path:
    path = tmp_path / "hopper.yaml"
    path.write_text(HOPPER, encoding="utf-8")
    return path


def test_terrain_writes_a_course_that_validates_and_computes(tmp_path: Path, hopper_file: Path) -> None:
    out, fig = tmp_path / "course.yaml", tmp_path / "course.png"
    result = invoke("terrain", SCENARIOS / "course-gap-hurdle.yaml", "--hopper", hopper_file, "-o", out, "--plot", fig)
    assert result.exit_code == 0, result.stderr
    assert result.stdout.splitlines()[0].startswith("gap: x from 1 to 1.3 m")
    assert "(course of 2 obstacles)" in result.stdout
    written = load_scenario(out)
    hand = load_scenario(SCENARIOS / "course-gap-hurdle.yaml")
    assert written.course == hand.course
    assert written.hopper.domain == ((-1.5, 4.5), (-1.5, 1.5))
    text = out.read_text(encoding="utf-8")
    assert "# gap: x from 1 to 1.3 m" in text and "raised by the leg length 0.32 m" in text
    assert fig.read_bytes().startswith(b"\x89PNG")
    computed = invoke("compute", "-q", out, "-o", tmp_path / "course.h5")
    assert computed.exit_code == 0, computed.stderr


def test_terrain_writes_one_obstacle_as_a_plain_scenario_from_a_scan(tmp_path: Path, hopper_file: Path) -> None:
    scan = _scan(tmp_path / "gap.csv")
    (tmp_path / "out").mkdir()
    out = tmp_path / "out" / "gap.yaml"
    result = invoke("terrain", scan, "--hopper", hopper_file, "-o", out)
    assert result.exit_code == 0, result.stderr
    assert "(scenario of 1 obstacle)" in result.stdout
    written = load_scenario(out)
    assert written.course is None and written.hopper.direction == 1
    assert '{points: "../gap.csv", bin_width: 0.02' in out.read_text(encoding="utf-8")
    # The file gives back the same segments when it detects them itself.
    auto = out.read_text(encoding="utf-8")
    auto = re.sub(r"  direction: 1\n  obstacle:.*\n(    - .*\n)+", "  obstacles: auto\n", auto)
    assert parse_scenario(auto, str(out)).hopper == written.hopper


def test_terrain_backwards_orders_the_course_the_other_way(tmp_path: Path, hopper_file: Path) -> None:
    made = terrain_scenario(SCENARIOS / "course-gap-hurdle.yaml", hopper_file, tmp_path / "back.yaml", direction=-1)
    assert [f.name for f in made.detection.features] == ["hurdle", "gap"]
    assert parse_scenario(made.text, str(tmp_path / "back.yaml")).course is not None


@pytest.mark.parametrize(
    ("csv", "fragment"),
    [
        ("a,b\n1,2\n3,4\n", "scan.csv: line 1: header must name the columns x,y"),
        ("x,y\n1,2\n2,nan\n", "scan.csv: line 3: values must be finite"),
        ("x,y\n1,2\n", "scan.csv: fewer than two points (1)"),
        ("x,y\n" + "".join(f"{i * 0.01},{0.1 * (i // 10 % 2)}\n" for i in range(400)), "scan.csv: no ground level"),
    ],
)
def test_terrain_bad_scans_are_one_line_errors_and_write_nothing(tmp_path: Path, hopper_file: Path, csv: str, fragment: str) -> None:
    scan = tmp_path / "scan.csv"
    scan.write_text(csv, encoding="utf-8")
    out, fig = tmp_path / "out.yaml", tmp_path / "out.png"
    assert_error(invoke("terrain", scan, "--hopper", hopper_file, "-o", out, "--plot", fig), fragment)
    assert not out.exists() and not fig.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hopper.yaml", "scan.csv"]


def test_terrain_refuses_a_leg_length_that_is_not_positive(tmp_path: Path) -> None:
    hop = tmp_path / "hopper.yaml"
    hop.write_text(HOPPER + "  leg_length: 0\n", encoding="utf-8")
    out = tmp_path / "out.yaml"
    assert_error(invoke("terrain", SCENARIOS / "gap.yaml", "--hopper", hop, "-o", out), "hopper.yaml: hopper.leg_length: must be positive")
    assert not out.exists()


def test_terrain_reports_what_cannot_be_leapt_and_writes_nothing(tmp_path: Path, hopper_file: Path) -> None:
    terrain = tmp_path / "wall.yaml"
    terrain.write_text("terrain: [[0, 0], [2, 0], [2, 0.4], [2.2, 0.4], [2.2, 0], [4, 0]]\n", encoding="utf-8")
    out = tmp_path / "out.yaml"
    assert_error(
        invoke("terrain", terrain, "--hopper", hopper_file, "-o", out),
        "hurdle: x from 2 to 2.2 m",
        "not leapable at apex height 0.65 m: its segments reach y = 0.72 m",
    )
    assert not out.exists()


def test_terrain_refuses_inputs_as_outputs_and_bad_figure_names(tmp_path: Path, hopper_file: Path) -> None:
    scan = _scan(tmp_path / "gap.csv")
    before = scan.read_bytes()
    assert_error(invoke("terrain", scan, "--hopper", hopper_file, "-o", scan), "refusing to write over an input")
    assert scan.read_bytes() == before
    out = tmp_path / "out.yaml"
    assert_error(invoke("terrain", scan, "--hopper", hopper_file, "-o", out, "--plot", tmp_path / "fig.gif"), "fig.gif: cannot write: suffix '.gif'")
    assert not out.exists()
    assert_error(invoke("terrain", scan, "--hopper", hopper_file, "-o", out, "--direction", "0"), "direction must be 1")
    assert not out.exists()


# --------------------------------------------------------------------------------------
# The bundled scan and the course it yields
# --------------------------------------------------------------------------------------


def test_the_bundled_scan_is_what_its_seeded_script_writes(tmp_path: Path) -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_scan", SCENARIOS.parent / "tools" / "make_scan.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "scan.csv"
    module.main(["make_scan.py", str(out)])
    assert out.read_bytes() == (SCENARIOS / "scan-course.csv").read_bytes()


def test_the_bundled_scan_course_is_what_navreach_terrain_writes_for_the_scan() -> None:
    target = SCENARIOS / "scan-course.yaml"
    made = terrain_scenario(SCENARIOS / "scan-course.csv", SCENARIOS / "gap.yaml", target)
    assert [f.name for f in made.detection.features] == ["gap", "step-up", "hurdle"]
    assert made.text == target.read_text(encoding="utf-8")
    course = load_scenario(target).course
    assert course is not None and [ob.name for ob in course] == ["gap", "step-up", "hurdle"]
    # The paper's gap, 0.3 m wide at x = 1.0, found to the bin.
    ((a, _), (b, _)), = [(s.start, s.end) for s in course[0].segments]
    assert (a, b) == (1.0, 1.3)


def test_a_scenario_from_a_scan_is_stored_resolved_and_reads_back_without_the_scan(tmp_path: Path) -> None:
    from navreach.result import compute_reach
    from navreach.store import read_result, write_result

    scan = _scan(tmp_path / "gap.csv")
    text = _auto("gap").replace(
        "terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.5, 0.0]]", "terrain: {points: gap.csv}"
    )
    path = tmp_path / "gap-scan.yaml"
    path.write_text(text, encoding="utf-8")
    scenario = load_scenario(path)
    assert "obstacles: auto" not in scenario.text and "points:" not in scenario.text
    assert parse_scenario(scenario.text, str(path)).hopper == scenario.hopper
    write_result(compute_reach(scenario, "float"), tmp_path / "gap.h5")
    scan.rename(tmp_path / "elsewhere.csv")
    stored = read_result(tmp_path / "gap.h5")
    assert stored.scenario.hopper == scenario.hopper


def test_a_resolved_scenario_records_the_sha256_of_its_original_text_and_of_its_scan(tmp_path: Path) -> None:
    import hashlib

    scan = _scan(tmp_path / "gap scan.csv")
    text = _auto("gap").replace(
        "terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.5, 0.0]]",
        "terrain: {points: gap scan.csv}",
    )
    path = tmp_path / "gap-scan.yaml"
    path.write_text(text, encoding="utf-8")
    scenario = load_scenario(path)
    header = [line for line in scenario.text.splitlines() if line.startswith("#")]
    assert f"# original scenario text SHA-256 {hashlib.sha256(text.encode()).hexdigest()}" in header
    assert f'# scan "gap scan.csv" SHA-256 {hashlib.sha256(scan.read_bytes()).hexdigest()}' in header
    # Another scan gives another record, and so another resolved text and SHA-256.
    scan.write_bytes(scan.read_bytes() + b"\n")
    again = load_scenario(path)
    assert again.sha256 != scenario.sha256 and again.hopper == scenario.hopper


@pytest.mark.parametrize(
    ("option", "value", "fragment"),
    [
        ("--bin-width", "0", "bin width (bin_width, --bin-width) must be positive"),
        ("--quantile", "1.5", "quantile (quantile, --quantile) must be from 0 to 1"),
        ("--threshold", "-0.01", "terrain threshold must be positive"),
        ("--speed", "0", "apex speed bound must be positive"),
    ],
)
def test_terrain_options_out_of_range_are_one_line_errors(tmp_path: Path, hopper_file: Path, option: str, value: str, fragment: str) -> None:
    scan = _scan(tmp_path / "gap.csv")
    out = tmp_path / "out.yaml"
    assert_error(invoke("terrain", scan, "--hopper", hopper_file, "-o", out, option, value), fragment)
    assert not out.exists()


def test_terrain_writes_to_standard_output_and_makes_missing_folders(tmp_path: Path, hopper_file: Path) -> None:
    result = invoke("terrain", SCENARIOS / "gap.yaml", "--hopper", hopper_file, "-o", "-")
    assert result.exit_code == 0, result.stderr
    assert parse_scenario(result.stdout, "gap.yaml").hopper.obstacle == load_scenario(SCENARIOS / "gap.yaml").hopper.obstacle
    assert "gap.yaml -> - (scenario of 1 obstacle)" in result.stderr
    out = tmp_path / "new" / "folder" / "gap.yaml"
    result = invoke("terrain", SCENARIOS / "gap.yaml", "--hopper", hopper_file, "-o", out, "--plot", tmp_path / "figs" / "gap.svg")
    assert result.exit_code == 0, result.stderr
    assert load_scenario(out).hopper.obstacle == load_scenario(SCENARIOS / "gap.yaml").hopper.obstacle
    assert (tmp_path / "figs" / "gap.svg").read_text(encoding="utf-8").lstrip().startswith("<?xml")
