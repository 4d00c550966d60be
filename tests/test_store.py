"""Tests of navreach.store: HDF5 round trips, the file layout, atomic writes, bad files."""

from __future__ import annotations

import dataclasses
import errno
import hashlib
import os
from fractions import Fraction
from pathlib import Path

import h5py
import numpy as np
import pytest

from navreach import store
from navreach.errors import FormatError, NavreachError
from navreach.geometry import Union
from navreach.result import CourseResult, ReachResult, compute_reach
from navreach.scenario import load_scenario
from navreach.store import FORMAT_VERSION, read_result, write_result
from texts import TINY_YAML as TINY


GROUP_TYPES = {"result", "system", "sets", "polytope", "union", "union-sequence"}


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("scenario") / "tiny.yaml"
    path.write_text(TINY, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def float_result(scenario_file: Path) -> ReachResult:
    return compute_reach(load_scenario(scenario_file), arithmetic="float")


@pytest.fixture(scope="module")
def exact_result(scenario_file: Path) -> ReachResult:
    return compute_reach(load_scenario(scenario_file), arithmetic="exact")


@pytest.fixture(params=["float", "exact"])
def result(request: pytest.FixtureRequest, float_result: ReachResult, exact_result: ReachResult) -> ReachResult:
    return float_result if request.param == "float" else exact_result


@pytest.fixture
def written(tmp_path: Path, float_result: ReachResult) -> Path:
    path = tmp_path / "good.h5"
    write_result(float_result, path)
    return path


def _all_polytopes(r: ReachResult):
    yield r.problem.controls
    yield r.problem.domain
    for u in [r.problem.goal, r.problem.obstacle, *r.R, *r.P]:
        yield from u.pieces


def _format_error(path: Path) -> str:
    with pytest.raises(FormatError) as info:
        read_result(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    assert "\n" not in message
    return message


def _leftovers(folder: Path, keep: set[str]) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name not in keep)


# -- round trips ------------------------------------------------------------------------


def test_round_trip_is_equal(tmp_path: Path, result: ReachResult) -> None:
    path = tmp_path / "r.h5"
    write_result(result, path)
    back = read_result(path)
    assert back == result
    assert back.arithmetic == result.arithmetic
    assert back.sets.fixed_point == result.sets.fixed_point
    assert back.sets.repeats == result.sets.repeats
    assert back.sets.step_seconds == result.sets.step_seconds
    assert back.scenario.sha256 == result.scenario.sha256


def test_float_round_trip_is_bit_exact(tmp_path: Path, float_result: ReachResult) -> None:
    path = tmp_path / "r.h5"
    write_result(float_result, path)
    back = read_result(path)
    for p, q in zip(_all_polytopes(float_result), _all_polytopes(back)):
        assert q.A.dtype == np.float64
        assert p.A.tobytes() == q.A.tobytes()
        assert p.b.tobytes() == q.b.tobytes()
        assert p.vertices.tobytes() == q.vertices.tobytes()


def test_exact_round_trip_gives_fractions(tmp_path: Path, exact_result: ReachResult) -> None:
    path = tmp_path / "r.h5"
    write_result(exact_result, path)
    back = read_result(path)
    system = back.problem.system
    for array in [system.A, system.B, system.c]:
        assert array.dtype == object
        assert all(type(v) is Fraction for v in array.ravel())
    for p, q in zip(_all_polytopes(exact_result), _all_polytopes(back)):
        for array in [q.A, q.b, q.vertices]:
            assert array.dtype == object
            assert all(type(v) is Fraction for v in array.ravel())
        assert np.array_equal(p.vertices, q.vertices)
    # Rationals that no double holds survive: the hopper's exact apex map has some.
    assert any(float(v) != v for p in _all_polytopes(back) for v in p.b)


def test_exact_strings_are_rationals(tmp_path: Path, exact_result: ReachResult) -> None:
    path = tmp_path / "r.h5"
    write_result(exact_result, path)
    with h5py.File(path, "r") as f:
        strings = f["system/A_exact"].asstr()[()]
        floats = f["system/A"][()]
    assert strings.shape == floats.shape == exact_result.problem.system.A.shape
    for s, x, v in zip(strings.ravel(), floats.ravel(), exact_result.problem.system.A.ravel()):
        assert Fraction(s) == v
        assert x == float(v)


def test_vertices_are_restored_without_enumeration(
    tmp_path: Path, result: ReachResult, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "r.h5"
    write_result(result, path)

    def no_enumeration(*args: object, **kwargs: object) -> None:
        raise AssertionError("vertex enumeration during read")

    monkeypatch.setattr("navreach.geometry.polytope.h_to_v", no_enumeration)
    back = read_result(path)
    for p, q in zip(_all_polytopes(result), _all_polytopes(back)):
        assert q._minimal == p._minimal
        assert np.array_equal(q.vertices, p.vertices)


def test_requested_max_steps_is_kept(tmp_path: Path, scenario_file: Path) -> None:
    result = compute_reach(load_scenario(scenario_file), max_steps=2)
    path = tmp_path / "r.h5"
    write_result(result, path)
    back = read_result(path)
    assert back == result
    assert back.max_steps == back.scenario.max_steps == 2
    assert back.scenario.text == TINY


def test_empty_union_and_repeats(tmp_path: Path, float_result: ReachResult) -> None:
    empty = Union([], float_result.problem.domain.arith, 2)
    sets = dataclasses.replace(
        float_result.sets,
        R=[*float_result.R, empty],
        P=[*float_result.P, empty],
        fixed_point=True,
        repeats=2,
        step_seconds=[*float_result.sets.step_seconds, 0.5],
    )
    result = dataclasses.replace(float_result, sets=sets)
    path = tmp_path / "r.h5"
    write_result(result, path)
    back = read_result(path)
    assert back == result
    assert back.R[-1].is_empty() and back.R[-1].dim == 2
    assert back.sets.repeats == 2 and back.sets.fixed_point is True


# -- layout -----------------------------------------------------------------------------


def test_every_group_is_typed_and_versioned(tmp_path: Path, result: ReachResult) -> None:
    path = tmp_path / "r.h5"
    write_result(result, path)
    groups: dict[str, str] = {}
    with h5py.File(path, "r") as f:

        def visit(name: str, obj: object) -> None:
            if isinstance(obj, h5py.Group):
                groups[name] = obj.attrs["navreach-type"]
                assert obj.attrs["navreach-version"] == FORMAT_VERSION

        visit("/", f)
        f.visititems(visit)
    assert set(groups.values()) <= GROUP_TYPES
    assert groups["/"] == "result"
    assert groups["system"] == "system"
    assert groups["sets/U"] == groups["sets/D"] == groups["sets/R/0/0"] == "polytope"
    assert groups["sets/G"] == groups["sets/O"] == groups["sets/P/1"] == "union"
    assert groups["sets/R"] == groups["sets/P"] == "union-sequence"


def test_root_records_provenance(tmp_path: Path, result: ReachResult) -> None:
    path = tmp_path / "r.h5"
    write_result(result, path)
    with h5py.File(path, "r") as f:
        a = f.attrs
        assert a["scenario_text"] == TINY
        assert a["scenario_sha256"] == hashlib.sha256(TINY.encode("utf-8")).hexdigest()
        assert a["navreach_version"] == result.navreach_version
        assert a["arithmetic"] == result.arithmetic
        assert a["scenario_name"] == "tiny" and a["scenario_kind"] == "hopper"
        assert a["max_steps"] == 3 and a["steps"] == len(result.R) - 1
        assert list(a["state_names"]) == ["x", "xdot"]
        assert list(a["control_names"]) == ["u"]
        assert list(a["units"]) == ["m", "m/s"]
        assert f["sets/R"].attrs["count"] == len(result.R)
        assert f["sets/step_seconds"].shape == (len(result.R),)
        assert f["sets/D/A"].dtype == np.float64
        assert ("sets/D/A_exact" in f) == (result.arithmetic == "exact")


# -- atomic writes ----------------------------------------------------------------------


def _fail(*args: object, **kwargs: object) -> None:
    raise RuntimeError("failure in the middle of the write")


def test_write_leaves_no_temporary_file(tmp_path: Path, float_result: ReachResult) -> None:
    write_result(float_result, tmp_path / "r.h5")
    assert _leftovers(tmp_path, set()) == ["r.h5"]


def test_failed_write_leaves_nothing(tmp_path: Path, float_result: ReachResult, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(store, "_write_union", _fail)
    with pytest.raises(RuntimeError):
        write_result(float_result, tmp_path / "r.h5")
    assert _leftovers(tmp_path, set()) == []


def test_failed_overwrite_keeps_old_file(written: Path, float_result: ReachResult, monkeypatch: pytest.MonkeyPatch) -> None:
    before = written.read_bytes()
    monkeypatch.setattr(store, "_write_polytope", _fail)
    with pytest.raises(RuntimeError):
        write_result(float_result, written)
    assert written.read_bytes() == before
    assert _leftovers(written.parent, {written.name}) == []
    monkeypatch.undo()
    assert read_result(written) == float_result


def test_os_error_becomes_navreach_error(tmp_path: Path, float_result: ReachResult, monkeypatch: pytest.MonkeyPatch) -> None:
    def full(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(store, "_write_sequence", full)
    path = tmp_path / "r.h5"
    with pytest.raises(NavreachError) as info:
        write_result(float_result, path)
    assert str(info.value) == f"{path}: cannot write: No space left on device"
    assert _leftovers(tmp_path, set()) == []


def test_missing_folder(tmp_path: Path, float_result: ReachResult) -> None:
    path = tmp_path / "nowhere" / "r.h5"
    with pytest.raises(NavreachError) as info:
        write_result(float_result, path)
    assert str(info.value) == f"{path}: cannot write: folder {path.parent} does not exist"


def test_overwrite_replaces_file(written: Path, exact_result: ReachResult) -> None:
    write_result(exact_result, written)
    assert read_result(written) == exact_result


@pytest.mark.skipif(os.name != "posix", reason="POSIX file modes")
def test_file_mode_follows_umask(tmp_path: Path, float_result: ReachResult) -> None:
    path = tmp_path / "r.h5"
    old = os.umask(0o022)
    try:
        write_result(float_result, path)
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o644


# -- bad files --------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    assert _format_error(tmp_path / "absent.h5").endswith(": no such file")


def test_plain_text_file(tmp_path: Path) -> None:
    path = tmp_path / "notes.h5"
    path.write_text("hello\n", encoding="utf-8")
    assert _format_error(path).endswith(": not an HDF5 file")


def test_hdf5_without_attributes(tmp_path: Path) -> None:
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("x", data=np.arange(3))
    assert _format_error(path).endswith(": not a navreach result file")


def test_hdf5_of_other_type(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f.attrs["navreach-type"] = "polytope"
    assert "not a navreach result file" in _format_error(written)


def test_newer_format_version(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f.attrs["navreach-version"] = np.int64(99)
    assert _format_error(written) == (
        f"{written}: written by a newer navreach (format version 99); "
        f"this navreach reads format versions up to {FORMAT_VERSION}"
    )


def test_truncated_file(written: Path) -> None:
    data = written.read_bytes()
    written.write_bytes(data[: len(data) // 2])
    assert "damaged or truncated navreach file: " in _format_error(written)


def test_missing_dataset(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        del f["sets/R/1/0/b"]
    message = _format_error(written)
    assert "damaged or truncated navreach file: " in message
    assert "/sets/R/1/0/b" in message


def test_missing_piece(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        del f["sets/O/0"]
    assert "damaged or truncated navreach file: " in _format_error(written)


def test_group_of_wrong_type(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f["sets/G"].attrs["navreach-type"] = "polytope"
    assert "damaged or truncated navreach file: " in _format_error(written)


def test_scenario_text_not_matching_its_hash(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f.attrs["scenario_text"] = TINY.replace("max_steps: 3", "max_steps: 4")
    assert "does not match its SHA-256" in _format_error(written)


# -- robust results and older formats ------------------------------------------------------

FIXTURES = Path(__file__).resolve().parent / "fixtures"

#: The tiny gap with an apex error box W (robust sets C_k, E_k).
TINY_ROBUST = TINY + "disturbance: {x: [-0.01, 0.01], xdot: [-0.01, 0.02]}\n"


@pytest.fixture(scope="module", params=["float", "exact"])
def robust_result(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> ReachResult:
    path = tmp_path_factory.mktemp("robust") / "tiny-robust.yaml"
    path.write_text(TINY_ROBUST, encoding="utf-8")
    return compute_reach(load_scenario(path), arithmetic=request.param)


def test_robust_round_trip_is_equal(tmp_path: Path, robust_result: ReachResult) -> None:
    path = tmp_path / "r.h5"
    write_result(robust_result, path)
    back = read_result(path)
    assert back == robust_result
    assert back.robust and back.sets.E is not None
    assert back.problem.disturbance is not None
    assert back.problem.disturbance.same_set(robust_result.problem.disturbance)
    assert all(a.same_set(b) for a, b in zip(back.targets, robust_result.targets))


def test_robust_layout_names_its_sets(tmp_path: Path, robust_result: ReachResult) -> None:
    path = tmp_path / "r.h5"
    write_result(robust_result, path)
    with h5py.File(path, "r") as f:
        assert bool(f.attrs["robust"]) is True
        sets = f["sets"]
        assert {"W", "C", "E", "P"} <= set(sets) and "R" not in sets
        assert sets["W"].attrs["navreach-type"] == "polytope"
        assert sets["C"].attrs["count"] == sets["E"].attrs["count"] == robust_result.sets.K + 1
        W = sets["W/vertices"][()]
    assert sorted(map(tuple, W.tolist())) == [(-0.01, -0.01), (-0.01, 0.02), (0.01, -0.01), (0.01, 0.02)]


def test_nominal_result_of_a_robust_scenario_is_marked_nominal(tmp_path: Path) -> None:
    path = tmp_path / "tiny-robust.yaml"
    path.write_text(TINY_ROBUST, encoding="utf-8")
    result = compute_reach(load_scenario(path), nominal=True)
    assert not result.robust and result.problem.disturbance is None
    write_result(result, tmp_path / "n.h5")
    with h5py.File(tmp_path / "n.h5", "r") as f:
        assert bool(f.attrs["robust"]) is False and "R" in f["sets"] and "W" not in f["sets"]
    back = read_result(tmp_path / "n.h5")
    assert back == result and back.scenario.disturbance is not None


def test_robust_file_without_its_eroded_sets_is_damaged(tmp_path: Path, robust_result: ReachResult) -> None:
    path = tmp_path / "r.h5"
    write_result(robust_result, path)
    with h5py.File(path, "r+") as f:
        del f["sets/E"]
    assert "missing group /sets/E" in _format_error(path)


@pytest.mark.parametrize("mode", ["float", "exact"])
def test_format_version_1_files_still_read(mode: str) -> None:
    """Files written by navreach before robust results (format 1) read as nominal results."""
    path = FIXTURES / f"format-v1-double-integrator-{mode}.h5"
    with h5py.File(path, "r") as f:
        assert f.attrs["navreach-version"] == 1 and "robust" not in f.attrs
    back = read_result(path)
    assert back.arithmetic == mode and not back.robust and back.problem.disturbance is None
    assert back.sets.K == 2 and back.scenario.name == "double-integrator"
    fresh = compute_reach(back.scenario, arithmetic=mode)
    for old, new in zip(back.R + back.P, fresh.R + fresh.P):
        assert old.same_set(new)


# -- obstacle courses (root attribute stages, group course) ------------------------------

#: The gap, then a hurdle 0.7 m further on, with a short step bound.
COURSE = """\
name: short-course
hopper: {apex_height: 0.65, touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]}
task:
  domain: {x: [-1.0, 4.0], xdot: [-1.5, 1.5]}
  max_steps: 4
  obstacles:
    - {name: gap, direction: 1, segments: [[[1.0, 0.32], [1.3, 0.32]]]}
    - {name: hurdle, direction: 1, segments: [[[2.0, 0.57], [2.1, 0.57]]]}
"""

COURSE_GROUP_TYPES = GROUP_TYPES | {"course", "stage", "alone"}


@pytest.fixture(scope="module", params=["float", "exact"])
def course_result(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("course") / "short-course.yaml"
    path.write_text(COURSE, encoding="utf-8")
    return compute_reach(load_scenario(path), arithmetic=request.param)


@pytest.fixture
def course_written(tmp_path: Path, course_result) -> Path:
    path = tmp_path / "course.h5"
    write_result(course_result, path)
    return path


def test_course_round_trip_is_equal(course_written: Path, course_result) -> None:
    back = read_result(course_written)
    assert isinstance(back, CourseResult)
    assert back == course_result
    assert back.problem == course_result.problem and back.sets == course_result.sets
    for stage, again in zip(course_result.stages, back.stages):
        assert again.name == stage.name
        assert again.deadlock == stage.deadlock and again.alone == stage.alone and again.leap == stage.leap


def test_course_layout(course_written: Path, course_result) -> None:
    groups: dict[str, str] = {}
    with h5py.File(course_written, "r") as f:

        def visit(name: str, obj: object) -> None:
            if isinstance(obj, h5py.Group):
                groups[name] = obj.attrs["navreach-type"]
                assert obj.attrs["navreach-version"] == FORMAT_VERSION

        visit("/", f)
        f.visititems(visit)
        assert f.attrs["stages"] == 2 and f["course"].attrs["stages"] == 2
        assert f.attrs["steps"] == course_result.sets.K == 4 and not f.attrs["robust"]
        assert list(f["sets"]) == ["D", "U", "step_seconds"]  # no single G, O, R or P
        assert f["course/0"].attrs["name"] == "gap" and f["course/1"].attrs["direction"] == 1
        assert sorted(f["course/1"]) == sorted(["G", "O", "B", "A", "L", "R", "P", "W", "DL", "alone"])
        assert sorted(f["course/0/alone"]) == ["P", "R", "W", "step_seconds"]
        assert f["course/0/R"].attrs["count"] == 5
    assert set(groups.values()) <= COURSE_GROUP_TYPES
    assert groups["course"] == "course" and groups["course/0"] == groups["course/1"] == "stage"
    assert groups["course/1/alone"] == "alone"
    for key in ("G", "O", "B", "A", "L", "W", "DL"):
        assert groups[f"course/1/{key}"] == "union"
    assert groups["course/1/R"] == groups["course/1/alone/P"] == "union-sequence"


def test_one_obstacle_files_have_no_course(written: Path) -> None:
    with h5py.File(written, "r") as f:
        assert "stages" not in f.attrs and "course" not in f


@pytest.mark.parametrize(
    "damage, fragment",
    [
        (lambda f: f["course/1"].__delitem__("L"), "missing group /course/1/L"),
        (lambda f: f["course/0/alone"].__delitem__("step_seconds"), "missing dataset /course/0/alone/step_seconds"),
        (lambda f: f["course"].attrs.__setitem__("stages", np.int64(3)), "/course: stages is not 2"),
        (lambda f: f.attrs.__setitem__("stages", np.int64(3)), "stages is 3 but the stored scenario is not a course of 3 obstacles"),
        (lambda f: f.attrs.__setitem__("steps", np.int64(3)), "steps is 3 but R has 5"),
        (lambda f: f["course/0"].attrs.__setitem__("navreach-type", "union"), "is not of navreach-type 'stage'"),
    ],
    ids=["leap-set", "alone-seconds", "course-stages", "root-stages", "steps", "stage-type"],
)
def test_damaged_course_files(course_written: Path, damage, fragment: str) -> None:
    with h5py.File(course_written, "r+") as f:
        damage(f)
    message = _format_error(course_written)
    assert "damaged or truncated navreach file: " in message and fragment in message, message
