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
from hypothesis import given
from hypothesis import strategies as st

from navreach import store
from navreach.errors import FormatError, NavreachError
from navreach.geometry import Union
from navreach.result import CourseResult, HeightResult, ReachResult, compute_reach
from navreach.scenario import load_scenario, parse_scenario
from navreach.store import FORMAT_VERSION, read_result, write_result

from texts import TINY_YAML as TINY

FIXTURES = Path(__file__).resolve().parent / "fixtures"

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


def _group_types(path: Path) -> dict[str, str]:
    """The navreach-type of every group of the file (the root as "/"), each checked to be
    of the current format version."""
    groups: dict[str, str] = {}
    with h5py.File(path, "r") as f:

        def visit(name: str, obj: object) -> None:
            if isinstance(obj, h5py.Group):
                groups[name] = obj.attrs["navreach-type"]
                assert obj.attrs["navreach-version"] == FORMAT_VERSION

        visit("/", f)
        f.visititems(visit)
    return groups


def test_every_group_is_typed_and_versioned(tmp_path: Path, result: ReachResult) -> None:
    path = tmp_path / "r.h5"
    write_result(result, path)
    groups = _group_types(path)
    assert set(groups.values()) <= GROUP_TYPES
    assert groups["/"] == "result"
    assert groups["system"] == "system"
    assert groups["sets/U"] == groups["sets/D"] == "polytope"
    assert groups["sets/G"] == groups["sets/O"] == "union"
    assert groups["sets/R"] == groups["sets/P"] == "union-sequence"
    # Packed: the pieces of a union or sequence are rows of its datasets, not groups.
    assert not [name for name in groups if name.startswith(("sets/R/", "sets/P/", "sets/G/"))]


def test_packed_sequence_layout(tmp_path: Path, result: ReachResult) -> None:
    """A sequence holds every piece of every R_k in one A, b and vertices, in order, with
    each piece's row and vertex counts and minimal flag in index and each R_k's number of
    pieces in unions (docs/hdf5-format.md)."""
    path = tmp_path / "r.h5"
    write_result(result, path)
    pieces = [p for u in result.R for p in u.pieces]
    with h5py.File(path, "r") as f:
        g = f["sets/R"]
        assert sorted(g) == sorted(["A", "b", "vertices", "index", "unions", *(["A_exact", "b_exact", "vertices_exact"] if result.arithmetic == "exact" else [])])
        assert g.attrs["count"] == len(result.R) and g.attrs["pieces"] == len(pieces) and g.attrs["dim"] == 2
        assert g["unions"].dtype == np.int64 and g["unions"][()].tolist() == [len(u.pieces) for u in result.R]
        index = g["index"][()]
        assert index.tolist() == [[len(p.b), len(p.vertices), int(p._minimal)] for p in pieces]
        A = g["A"][()]
        last = pieces[-1]
        assert np.array_equal(A[-len(last.b) :], last.A.astype(np.float64))
        assert A.shape == (int(index[:, 0].sum()), 2) and g["vertices"].shape == (int(index[:, 1].sum()), 2)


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
    monkeypatch.setattr(store, "_write_packed", _fail)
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
    """The portable twin of the full-disk test below: the one plain write of the file fails."""

    def full(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_bytes", full)
    path = tmp_path / "r.h5"
    with pytest.raises(NavreachError) as info:
        write_result(float_result, path)
    assert str(info.value) == f"{path}: cannot write: No space left on device"
    assert _leftovers(tmp_path, set()) == []


def test_missing_folder_is_made(tmp_path: Path, float_result: ReachResult) -> None:
    path = tmp_path / "nowhere" / "r.h5"
    write_result(float_result, path)
    assert read_result(path) == float_result


def test_a_file_where_the_folder_should_be(tmp_path: Path, float_result: ReachResult) -> None:
    (tmp_path / "nowhere").write_text("x", encoding="utf-8")
    path = tmp_path / "nowhere" / "r.h5"
    with pytest.raises(NavreachError) as info:
        write_result(float_result, path)
    assert str(info.value) == f"{path}: cannot write: {path.parent} is a file, not a folder"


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
        del f["sets/R/b"]
    assert _format_error(written) == f"{written}: /sets/R/b: missing"


def test_missing_piece(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        pieces = int(f["sets/O"].attrs["pieces"])
        f["sets/O"].attrs["pieces"] = np.int64(pieces + 1)
    assert _format_error(written) == f"{written}: /sets/O/index: shape ({pieces}, 3), expected ({pieces + 1}, 3)"


def test_group_of_wrong_type(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f["sets/G"].attrs["navreach-type"] = "polytope"
    assert _format_error(written) == f"{written}: /sets/G: navreach-type is 'polytope', expected 'union'"


def test_edited_scenario_text_fails_the_digest(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f.attrs["scenario_text"] = TINY.replace("max_steps: 3", "max_steps: 4")
    assert _format_error(written) == f"{written}: /: digest mismatch: changed since navreach wrote the file"


def test_scenario_text_not_matching_its_hash(tmp_path: Path) -> None:
    """A file without digests (format 2) still has its scenario text checked."""
    path = tmp_path / "v2.h5"
    path.write_bytes((FIXTURES / "format-v2-tiny-float.h5").read_bytes())
    with h5py.File(path, "r+") as f:
        f.attrs["scenario_text"] = TINY.replace("max_steps: 3", "max_steps: 4")
    assert "does not match its SHA-256" in _format_error(path)


# -- robust results and older formats ------------------------------------------------------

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
    assert _format_error(path) == f"{path}: /sets/E: missing"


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


@pytest.mark.parametrize("name", ["tiny-float", "tiny-exact", "tiny-robust-float"])
def test_format_version_2_files_still_read(name: str) -> None:
    """Files written by navreach with robust results but before digests (format 2) read."""
    path = FIXTURES / f"format-v2-{name}.h5"
    with h5py.File(path, "r") as f:
        assert f.attrs["navreach-version"] == 2 and "robust" in f.attrs
    back = read_result(path)
    mode = "exact" if name.endswith("exact") else "float"
    assert back.arithmetic == mode and back.robust == ("robust" in name)
    assert back.sets.K == 3 and back.scenario.name == "tiny"
    fresh = compute_reach(back.scenario, arithmetic=mode)
    assert fresh.robust == back.robust
    for old, new in zip(back.R + back.P, fresh.R + fresh.P):
        assert old.same_set(new)


# -- verification: hostile and broken files ---------------------------------------------
#
# One test per kind of corruption seen in the wild; each must end in a one-line
# FormatError naming the file and the first bad HDF5 path, never in a traceback, a hang,
# a large allocation or an answer.


@pytest.fixture
def written_exact(tmp_path: Path, exact_result: ReachResult) -> Path:
    path = tmp_path / "exact.h5"
    write_result(exact_result, path)
    return path


def _bad_path(path: Path, hdf5_path: str) -> str:
    """The problem read_result reports for *path*, checked to name *hdf5_path* first."""
    message = _format_error(path)
    prefix = f"{path}: {hdf5_path}: "
    assert message.startswith(prefix), message
    return message[len(prefix) :]


def _same_sets(back: ReachResult, result: ReachResult) -> bool:
    """Equal results, down to every polytope's vertices and ``minimal`` flag."""
    return back == result and all(
        p._minimal == q._minimal and np.array_equal(p.vertices, q.vertices)
        for p, q in zip(_all_polytopes(result), _all_polytopes(back), strict=True)
    )


def test_verify_result_says_what_was_checked(written: Path, float_result: ReachResult) -> None:
    checked = store.verify_result(written)
    assert _same_sets(checked.result, float_result)
    assert checked.format_version == FORMAT_VERSION == 5
    with h5py.File(written, "r") as f:
        assert checked.digest == f.attrs["content_sha256"]
        table = f["digests"].asstr()[()]
    assert checked.groups + checked.datasets == len(table)
    assert checked.summary() == (
        f"{written}: verified: format 5, {checked.groups} groups, {checked.datasets} datasets, "
        "the SHA-256 of every dataset and attribute matches"
    )


def test_digests_of_text_beyond_ascii(tmp_path: Path) -> None:
    """The writer's digests of the values it writes agree with the reader's of what it
    reads back, for text of any script too."""
    text = 'description: "Sprung über die Lücke – 0,3 m ✓"\n' + TINY
    result = compute_reach(parse_scenario(text, "lücke.yaml"), arithmetic="exact", max_steps=1)
    path = tmp_path / "r.h5"
    write_result(result, path)
    checked = store.verify_result(path)
    assert checked.digest is not None and _same_sets(checked.result, result)
    assert checked.result.scenario.description == "Sprung über die Lücke – 0,3 m ✓"


def test_files_without_digests_say_so() -> None:
    checked = store.verify_result(FIXTURES / "format-v2-tiny-float.h5")
    assert checked.digest is None and checked.format_version == 2
    assert checked.status == "none (written by navreach format 2): layout and values checked only"
    assert "no digest (written by navreach format 2): layout and values checked only" in checked.summary()
    assert store.verify_result(FIXTURES / "format-v1-double-integrator-exact.h5").digest is None


def test_digests_follow_the_documented_records(written: Path) -> None:
    """Recomputes two digests from the format document's definition, independently of
    the implementation: a float dataset, a group, and content_sha256 over the table."""

    def field(data: bytes) -> bytes:
        return len(data).to_bytes(8, "little") + data

    def shape(s: tuple[int, ...]) -> bytes:
        return b"".join(x.to_bytes(8, "little") for x in (len(s), *s))

    with h5py.File(written, "r") as f:
        table = {p: d for p, d in f["digests"].asstr()[()]}
        b = f["sets/D/b"][()]
        record = field(b"dataset") + field(b"float64") + shape(b.shape) + b.astype("<f8").tobytes()
        assert table["/sets/D/b"] == hashlib.sha256(record).hexdigest()
        attrs = f["sets/R"].attrs
        record = field(b"group") + (5).to_bytes(8, "little")
        for name in sorted(attrs):
            value = attrs[name]
            if isinstance(value, str):
                record += field(name.encode()) + field(b"string") + shape(()) + field(value.encode())
            else:
                record += field(name.encode()) + field(b"int64") + shape(()) + int(value).to_bytes(8, "little", signed=True)
        assert table["/sets/R"] == hashlib.sha256(record).hexdigest()
        index = f["sets/R/index"][()]
        record = field(b"dataset") + field(b"int64") + shape(index.shape) + index.astype("<i8").tobytes()
        assert table["/sets/R/index"] == hashlib.sha256(record).hexdigest()
        rows = f["digests"][()]
        record = field(b"dataset") + field(b"string") + shape(rows.shape) + b"".join(field(s) for s in rows.ravel())
        assert f.attrs["content_sha256"] == hashlib.sha256(record).hexdigest()
    assert sorted(table) == list(table)


def test_dataset_declared_with_a_billion_rows(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        g = f["sets/R"]
        del g["A"]
        # Chunked and never written: a few hundred bytes on disk, 16 GB when read.
        g.create_dataset("A", shape=(10**9, 2), dtype="f8", chunks=(1024, 2))
    problem = _bad_path(written, "/sets/R/A")
    assert problem.startswith("shape (1000000000, 2) declares 16000000000 bytes, more than the file's ")


def test_dataset_grown_through_its_maxshape(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        g = f["sets/P"]
        vertices = g["vertices"][()]
        del g["vertices"]
        g.create_dataset("vertices", data=vertices, maxshape=(None, 2), chunks=True)
        g["vertices"].resize((10**8, 2))
    assert "declares 1600000000 bytes, more than the file's" in _bad_path(written, "/sets/P/vertices")


def test_absurd_counts_are_compared_with_what_is_there(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f["sets/R"].attrs["count"] = np.int64(10**10)
        f["sets/G"].attrs["pieces"] = np.int64(-1)
    assert _bad_path(written, "/sets/G") == "attribute 'pieces' is -1, not a number of pieces"
    with h5py.File(written, "r+") as f:
        f["sets/G"].attrs["pieces"] = np.int64(10**10)
    assert _bad_path(written, "/sets/G/index") == "shape (1, 3), expected (10000000000, 3)"
    with h5py.File(written, "r+") as f:
        f["sets/G"].attrs["pieces"] = np.int64(1)
    assert _bad_path(written, "/sets/R") == "attribute 'count' is 10000000000, expected steps + 1 = 4"


def test_soft_link_to_itself(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        del f["sets/R"]
        f["sets/R"] = h5py.SoftLink("/sets/R")
    assert _bad_path(written, "/sets/R") == "a soft link (to /sets/R), not allowed"


def test_group_replaced_by_a_dataset(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        del f["sets/G"]
        f["sets/G"] = np.zeros(3)
    assert _bad_path(written, "/sets/G") == "a dataset, expected a group"


def test_dataset_replaced_by_a_group(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        del f["system/B"]
        f["system"].create_group("B")
    assert _bad_path(written, "/system/B") == "a group, expected a dataset"


def test_external_link_to_another_result_is_not_followed(tmp_path: Path, written: Path, exact_result: ReachResult) -> None:
    other = tmp_path / "other.h5"
    write_result(exact_result, other)
    with h5py.File(written, "r+") as f:
        del f["sets/R"]
        f["sets/R"] = h5py.ExternalLink(str(other), "/sets/R")
    other.unlink()  # were it followed, HDF5 would fail on the missing file instead
    assert _bad_path(written, "/sets/R") == f"an external link (to /sets/R in {other}), not allowed"


def test_dataset_stored_in_another_file(tmp_path: Path, written: Path) -> None:
    raw = tmp_path / "raw.bin"
    raw.write_bytes(np.full(3, 0.25).tobytes())
    with h5py.File(written, "r+") as f:
        del f["system/c"]
        f["system"].create_dataset("c", shape=(2,), dtype="<f8", external=[(str(raw), 0, 16)])
    assert _bad_path(written, "/system/c") == "stored in an external file, not allowed"


def test_virtual_and_compressed_datasets(tmp_path: Path, written: Path) -> None:
    with h5py.File(written, "r+") as f:
        b = f["sets/D/b"][()]
        del f["sets/D/b"]
        f["sets/D"].create_dataset("b", data=b, compression="gzip")
    assert _bad_path(written, "/sets/D/b") == "compressed or filtered, not allowed"
    source = tmp_path / "source.h5"
    with h5py.File(source, "w") as f:
        f["b"] = b
    with h5py.File(written, "r+") as f:
        del f["sets/D/b"]
        layout = h5py.VirtualLayout(shape=b.shape, dtype="f8")
        layout[:] = h5py.VirtualSource(str(source), "b", shape=b.shape)
        f["sets/D"].create_virtual_dataset("b", layout)
    assert _bad_path(written, "/sets/D/b") == "a virtual dataset (its data would come from other datasets), not allowed"


def test_object_reached_by_two_hard_links(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        del f["sets/P/index"]
        f["sets/P/index"] = f["sets/R/index"]
    assert _bad_path(written, "/sets/R/index") == "reached by 2 hard links; an object of a result has one path only"


def test_members_and_attributes_beyond_the_format(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f["sets/D"].create_dataset("extra", data=[1.0])
    assert _bad_path(written, "/sets/D/extra") == "not part of the format (unexpected member)"
    with h5py.File(written, "r+") as f:
        del f["sets/D/extra"]
        f["sets"].attrs["note"] = "hello"
    assert _bad_path(written, "/sets") == "attribute 'note' is not part of the format"
    with h5py.File(written, "r+") as f:
        del f["sets"].attrs["note"]
        f["sets/D/b"].attrs["unit"] = "m"
    assert _bad_path(written, "/sets/D/b") == "has attributes; the datasets of a result have none"


def test_attribute_of_the_wrong_type(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f["sets/R"].attrs["dim"] = 2.0
    assert _bad_path(written, "/sets/R").startswith("attribute 'dim' is not an integer (dtype float64")


def test_nan_in_a_halfspace(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f["sets/R/b"][1] = np.nan
    assert _bad_path(written, "/sets/R/b") == "element (1,) is nan, not finite"


def test_nan_in_the_control_set_of_an_old_file(tmp_path: Path) -> None:
    """Files without digests get the value checks too."""
    path = tmp_path / "v2.h5"
    path.write_bytes((FIXTURES / "format-v2-tiny-float.h5").read_bytes())
    with h5py.File(path, "r+") as f:
        f["sets/U/vertices"][0, 0] = np.inf
    assert _bad_path(path, "/sets/U/vertices") == "element (0, 0) is inf, not finite"


def test_emptied_set(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        # R_2's pieces counted as R_1's: the index still fits the arrays.
        unions = f["sets/R/unions"]
        counts = unions[()]
        counts[1] += counts[2]
        counts[2] = 0
        unions[...] = counts
    assert _bad_path(written, "/sets/R/unions") == "digest mismatch: changed since navreach wrote the file"


def test_edited_value_in_a_well_formed_file(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f["sets/R/b"][-1] += 0.01  # same dtype, shape and layout; another set
    assert _bad_path(written, "/sets/R/b") == "digest mismatch: changed since navreach wrote the file"


def test_edited_value_with_its_digest_recomputed(written: Path) -> None:
    """Updating the dataset's row in the table is not enough: the table has a digest too."""
    with h5py.File(written, "r+") as f:
        ds = f["sets/R/b"]
        ds[-1] += 0.01
        values = ds[()]
        record = store._dataset_record("float64", values.shape, values)
        table = f["digests"]
        rows = table.asstr()[()]
        row = [p for p, _ in rows].index("/sets/R/b")
        table[row, 1] = hashlib.sha256(record).hexdigest()
    assert _bad_path(written, "/digests") == "its SHA-256 does not match the root attribute content_sha256"


def test_edited_attribute(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f["sets/U"].attrs["minimal"] = np.bool_(not f["sets/U"].attrs["minimal"])
    assert _bad_path(written, "/sets/U") == "digest mismatch: changed since navreach wrote the file"


def test_edited_minimal_flag_of_a_piece(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f["sets/P/index"][0, 2] = 1 - f["sets/P/index"][0, 2]
    assert _bad_path(written, "/sets/P/index") == "digest mismatch: changed since navreach wrote the file"


@pytest.mark.parametrize(
    "edit, fragment",
    [
        (lambda index: index.__setitem__((0, 0), 0), "/sets/P/index: element (0, 0) is 0: a piece has 1 to "),
        (lambda index: index.__setitem__((0, 1), index[0, 1] + 1), "/sets/P/index: the pieces' vertices add up to "),
        (lambda index: index.__setitem__((0, 2), 2), "/sets/P/index: element (0, 2) is 2, not 0 or 1 (minimal)"),
        (lambda index: index.__setitem__((0, 0), 2**62), "/sets/P/index: element (0, 0) is 4611686018427387904: a piece has 1 to "),
    ],
    ids=["no-rows", "vertices-sum", "minimal", "huge"],
)
def test_index_that_does_not_fit_its_arrays(written: Path, edit, fragment: str) -> None:
    """Checked before the digests, so an index edited with its digest recomputed is refused too."""
    with h5py.File(written, "r+") as f:
        index = f["sets/P/index"][()]
        edit(index)
        f["sets/P/index"][...] = index
    assert fragment in _format_error(written)


def test_unions_that_do_not_add_up(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f["sets/P/unions"][0] += 1
    assert "/sets/P/unions: the unions' pieces add up to " in _format_error(written)


def test_piece_removed_with_its_count(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        # The last piece of P_3 cut from every dataset, consistently.
        g = f["sets/P"]
        index = g["index"][()]
        rows, vertices = index[-1, :2]
        for name, cut in (("A", rows), ("b", rows), ("vertices", vertices)):
            data = g[name][()]
            del g[name]
            g[name] = data[: len(data) - cut]
        del g["index"]
        g["index"] = index[:-1]
        unions = g["unions"][()]
        unions[-1] -= 1
        g["unions"][...] = unions
        g.attrs["pieces"] = np.int64(len(index) - 1)
    assert _bad_path(written, "/sets/P") == "digest mismatch: changed since navreach wrote the file"


def test_exact_string_that_would_hang_the_parser(written_exact: Path) -> None:
    with h5py.File(written_exact, "r+") as f:
        f["sets/D/b_exact"][0] = "1e999999999"
    assert _bad_path(written_exact, "/sets/D/b_exact") == "element (0,) is '1e999999999', not a rational 'p/q' or 'p'"
    with h5py.File(written_exact, "r+") as f:
        f["sets/D/b_exact"][0] = "7" * 10**6
    assert _bad_path(written_exact, "/sets/D/b_exact") == (
        f"element (0,) has 1000000 characters, more than the {store.MAX_EXACT_CHARS} allowed"
    )


@pytest.mark.parametrize(
    "text, problem",
    [
        ("2/4", "not in lowest terms"),
        ("3/1", "not in lowest terms"),
        ("-0", "not a rational"),
        ("007", "not a rational"),
        (" 1", "not a rational"),
    ],
)
def test_exact_strings_are_canonical(written_exact: Path, text: str, problem: str) -> None:
    with h5py.File(written_exact, "r+") as f:
        f["sets/U/A_exact"][0, 0] = text
    assert problem in _bad_path(written_exact, "/sets/U/A_exact")


def test_exact_value_must_match_its_float(written_exact: Path) -> None:
    with h5py.File(written_exact, "r+") as f:
        f["sets/D/b_exact"][0] = "13/20"
        old = float(f["sets/D/b"][0])
    assert _bad_path(written_exact, "/sets/D/b_exact") == (
        f"element (0,) is not the value of /sets/D/b: its nearest double is 0.65, /sets/D/b holds {old!r}"
    )


def test_future_version_on_a_subgroup(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f["sets/R"].attrs["navreach-version"] = np.int64(99)
    assert _bad_path(written, "/sets/R") == (
        "written by a newer navreach (format version 99); this navreach reads format versions up to 5"
    )
    with h5py.File(written, "r+") as f:
        f["sets/R"].attrs["navreach-version"] = np.int64(2)
    assert _bad_path(written, "/sets/R") == "navreach-version is 2, but the file is format version 5"


def test_control_characters_in_a_damaged_name_stay_on_one_line(written: Path) -> None:
    with h5py.File(written, "r+") as f:
        f["sets"].attrs["bad\nname\x07"] = 1
    assert _bad_path(written, "/sets") == "attribute 'bad\\nname\\x07' is not part of the format"


def test_writer_refuses_what_the_reader_would_refuse(tmp_path: Path, float_result: ReachResult) -> None:
    U = float_result.problem.controls
    b = U.b.copy()
    b[0] = np.nan
    nan_U = type(U).from_arrays(U.A, b, U.arith, vertices=U.vertices, minimal=True)
    result = dataclasses.replace(float_result, problem=dataclasses.replace(float_result.problem, controls=nan_U))
    path = tmp_path / "r.h5"
    with pytest.raises(NavreachError) as info:
        write_result(result, path)
    assert str(info.value) == f"{path}: cannot write: /sets/U/b holds a value that is not finite"
    assert _leftovers(tmp_path, set()) == []


def _flip(data: bytes, position: int, bit: int) -> bytes:
    out = bytearray(data)
    out[position] ^= 1 << bit
    return bytes(out)


def _read_or_refuse(path: Path, result: ReachResult) -> bool:
    """True when *path* reads as *result*, False when it is refused in one line; any
    other outcome (another exception, another answer) fails the test."""
    try:
        back = read_result(path)
    except FormatError as exc:
        message = str(exc)
        assert message.startswith(f"{path}: ") and "\n" not in message, message
        return False
    assert _same_sets(back, result), "a damaged file gave another answer"
    return True


@pytest.mark.parametrize("mode, files", [("float", 160), ("exact", 40)])
def test_flipped_bytes_are_refused_or_harmless(
    tmp_path: Path, mode: str, files: int, float_result: ReachResult, exact_result: ReachResult
) -> None:
    """*files* files, each with one bit flipped, at evenly spaced places through the file
    (format 2 let 41 of 160 such files through, with other answers)."""
    result = float_result if mode == "float" else exact_result
    good = tmp_path / "good.h5"
    write_result(result, good)
    data = good.read_bytes()
    path = tmp_path / "flipped.h5"
    harmless = 0
    for i in range(files):
        path.write_bytes(_flip(data, i * len(data) // files, i % 8))
        harmless += _read_or_refuse(path, result)
    # Only bytes HDF5 never reads (free space, padding) may change harmlessly.
    assert harmless < files // 2


# -- fuzzing: random damage, with hypothesis --------------------------------------------
# A few seconds under the suite's "ci" profile; `make fuzz` runs the same tests with many
# more examples (HYPOTHESIS_PROFILE=thorough).


@pytest.fixture(scope="module")
def fuzz_files(tmp_path_factory: pytest.TempPathFactory, float_result: ReachResult, exact_result: ReachResult):
    """Per mode: the result, its file's bytes, its datasets' paths, and a scratch path."""
    folder = tmp_path_factory.mktemp("fuzz")
    out = _FuzzFiles()
    for mode, result in (("float", float_result), ("exact", exact_result)):
        good = folder / f"{mode}.h5"
        write_result(result, good)
        out[mode] = (result, good.read_bytes(), _dataset_names(good), folder / f"{mode}-damaged.h5")
    return out


class _FuzzFiles(dict):
    """The fuzz tests' files by mode, with a short repr: Hypothesis reprs the arguments of
    an example it replays, and the files' bytes would make a repr of hundreds of kB, whose
    warning (an error in this suite) stopped some replays early (a flaky-strategy error)."""

    def __repr__(self) -> str:
        return f"<fuzz files: {', '.join(self)}>"


def _dataset_names(path: Path) -> list[str]:
    """The datasets with at least one element (packed empty unions have empty ones: there
    is nothing in them to overwrite)."""
    names: list[str] = []
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) and obj.size > 0 else None)
    return sorted(names)


MODE = st.sampled_from(["float", "exact"])


@given(mode=MODE, where=st.floats(0, 1, exclude_max=True), bit=st.integers(0, 7))
def test_fuzz_flipped_byte(fuzz_files, mode: str, where: float, bit: int) -> None:
    result, data, _, path = fuzz_files[mode]
    path.write_bytes(_flip(data, int(where * len(data)), bit))
    _read_or_refuse(path, result)


@given(mode=MODE, where=st.floats(0, 1, exclude_max=True))
def test_fuzz_truncated(fuzz_files, mode: str, where: float) -> None:
    result, data, _, path = fuzz_files[mode]
    path.write_bytes(data[: int(where * len(data))])
    assert not _read_or_refuse(path, result)


@given(
    mode=MODE,
    # The dataset and its element as plain numbers (taken modulo the counts): every example
    # draws the same choices whatever the file holds.
    which=st.integers(0, 2**31 - 1),
    element=st.integers(0, 2**31 - 1),
    number=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-3, 3).map(float)),
    # HDF5's variable-length strings cannot hold NUL, and they are UTF-8, which has no
    # surrogates.
    text=st.text(st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",)), max_size=30),
)
def test_fuzz_overwritten_element(fuzz_files, mode: str, which: int, element: int, number: float, text: str) -> None:
    result, data, datasets, path = fuzz_files[mode]
    path.write_bytes(data)
    name = datasets[which % len(datasets)]
    with h5py.File(path, "r+") as f:
        ds = f[name]
        index = np.unravel_index(element % ds.size, ds.shape)
        if ds.dtype == np.float64:
            unchanged = np.float64(ds[index]).tobytes() == np.float64(number).tobytes()  # -0.0 is a change
            ds[index] = number
        elif ds.dtype == np.int64:
            value = int(np.clip(number, -(2**63), 2**63 - 1024)) if np.isfinite(number) else -1  # an int64
            unchanged = int(ds[index]) == value
            ds[index] = value
        else:
            unchanged = ds[index] == text.encode("utf-8")
            ds[index] = text
    assert _read_or_refuse(path, result) == unchanged


def test_writer_refuses_exact_numbers_beyond_the_bound(tmp_path: Path, exact_result: ReachResult) -> None:
    U = exact_result.problem.controls
    b = U.b.copy()
    b[0] = Fraction(1, 10**store.MAX_EXACT_DIGITS + 1)  # a denominator of 4301 digits
    huge_U = type(U).from_arrays(U.A, b, U.arith, vertices=U.vertices, minimal=True)
    problem = dataclasses.replace(exact_result.problem, controls=huge_U)
    path = tmp_path / "r.h5"
    with pytest.raises(NavreachError) as info:
        write_result(dataclasses.replace(exact_result, problem=problem), path)
    assert str(info.value) == f"{path}: cannot write: /sets/U/b holds a number of more than 4300 digits"
    assert _leftovers(tmp_path, set()) == []


def test_a_full_disk_is_one_line_and_leaves_the_old_file(tmp_path: Path) -> None:
    """On a 64 KB tmpfs (mounted here when the machine allows it): writing a result that
    does not fit fails in one line, the old file stays and no temporary file is left."""
    import subprocess

    from navreach import compute_reach, parse_scenario
    from navreach.errors import NavreachError

    from texts import bundled

    disk = tmp_path / "small"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(disk)], capture_output=True, check=False)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {mounted.stderr.decode().strip()}")
    try:
        target = disk / "r.h5"
        target.write_bytes(b"the old result")
        result = compute_reach(parse_scenario(bundled("gap-robust")))  # about 250 KB as a file
        with pytest.raises(NavreachError) as info:
            write_result(result, target)
        assert str(info.value).startswith(f"{target}: cannot write: No space left on device")
        assert "\n" not in str(info.value)
        assert target.read_bytes() == b"the old result"
        assert sorted(p.name for p in disk.iterdir()) == ["r.h5"]
    finally:
        subprocess.run(["umount", str(disk)], check=False)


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
    groups = _group_types(course_written)
    with h5py.File(course_written, "r") as f:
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
        (lambda f: f["course/1"].__delitem__("L"), "/course/1/L: missing"),
        (lambda f: f["course/0/alone"].__delitem__("step_seconds"), "/course/0/alone/step_seconds: missing"),
        (lambda f: f["course"].attrs.__setitem__("stages", np.int64(3)), "/course: attribute 'stages' is 3, the root's is 2"),
        (lambda f: f.attrs.__setitem__("stages", np.int64(3)), "/course: attribute 'stages' is 2, the root's is 3"),
        (lambda f: f.attrs.__setitem__("steps", np.int64(3)), "/sets/step_seconds: shape (5,), expected (4,)"),
        (lambda f: f["course/0"].attrs.__setitem__("navreach-type", "union"), "/course/0: navreach-type is 'union', expected 'stage'"),
    ],
    ids=["leap-set", "alone-seconds", "course-stages", "root-stages", "steps", "stage-type"],
)
def test_damaged_course_files(course_written: Path, damage, fragment: str) -> None:
    with h5py.File(course_written, "r+") as f:
        damage(f)
    message = _format_error(course_written)
    assert message.startswith(f"{course_written}: ") and fragment in message, message


@pytest.mark.parametrize("mode", ["float", "exact"])
def test_format_version_3_files_still_read(mode: str) -> None:
    """Files with digests but before obstacle courses (format 3) read and verify."""
    path = FIXTURES / f"format-v3-tiny-{mode}.h5"
    with h5py.File(path, "r") as f:
        assert f.attrs["navreach-version"] == 3 and "stages" not in f.attrs
    checked = store.verify_result(path)
    assert checked.format_version == 3 and checked.digest is not None
    fresh = compute_reach(checked.result.scenario, arithmetic=mode)
    for old, new in zip(checked.result.R + checked.result.P, fresh.R + fresh.P):
        assert old.same_set(new)


@pytest.mark.parametrize("mode", ["float", "exact"])
@pytest.mark.parametrize("name, steps", [("gap", 3), ("course-gap-hurdle", 1)])
def test_format_version_4_files_still_read(name: str, steps: int, mode: str) -> None:
    """Files of one polytope group per piece (format 4): the bundled gap (K = 3) and the
    bundled course (K = 1), as ``navreach compute --max-steps`` wrote them, read, verify
    and hold the sets navreach computes today."""
    path = FIXTURES / f"format-v4-{name}-{mode}.h5"
    with h5py.File(path, "r") as f:
        assert f.attrs["navreach-version"] == 4
    checked = store.verify_result(path)
    assert checked.format_version == 4 and checked.digest is not None
    old = checked.result
    assert old.arithmetic == mode and old.sets.K == steps
    fresh = compute_reach(old.scenario, arithmetic=mode, max_steps=steps)
    if isinstance(old, CourseResult):
        assert isinstance(fresh, CourseResult) and len(old.stages) == len(fresh.stages) == 2
        pairs = [(a, b) for s, t in zip(old.sets.stages, fresh.sets.stages) for a, b in zip(s.R + s.P, t.R + t.P)]
    else:
        pairs = list(zip(old.R + old.P, fresh.R + fresh.P))
    assert pairs
    for a, b in pairs:
        assert len(a.pieces) == len(b.pieces) and a.same_set(b)


def test_damaged_global_heap_is_refused_not_walked_forever(tmp_path: Path, written: Path) -> None:
    """HDF5 keeps variable-length strings in global heap collections and walks a
    collection's objects by their sizes; an object grown by 256 bytes (one flipped bit)
    made HDF5 2.0 walk in place forever on a zero-sized free space.  navreach walks the
    collections first.  The read runs in a child process, so that a regression fails
    the test instead of hanging the suite."""
    import struct
    import subprocess
    import sys

    data = bytearray(written.read_bytes())
    start = data.rfind(b"GCOL")
    at, objects = start + 16, []
    while True:
        index, _, _, size = struct.unpack_from("<HHIQ", data, at)
        if index == 0:
            break
        objects.append(at)
        at += 16 + -(-size // 8) * 8
    data[objects[-2] + 9] ^= 1  # the size of the last object but one, plus 256
    damaged = tmp_path / "heap.h5"
    damaged.write_bytes(bytes(data))
    code = "import sys\nfrom navreach import store\ntry:\n    store.read_result(sys.argv[1])\nexcept store.FormatError as e:\n    print(e)"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    child = subprocess.run([sys.executable, "-c", code, str(damaged)], capture_output=True, text=True, timeout=120, env=env)
    assert child.stdout.strip().startswith(f"{damaged}: damaged or truncated navreach file: the global heap at byte {start} "), child.stdout + child.stderr


def test_stage_groups_sort_in_numeric_order() -> None:
    """Format 5 pads stage names to one width, so HDF5's alphabetical order is numeric;
    files before format 5 keep their plain names."""
    names = [store._stage_name(s, 12) for s in range(12)]
    assert names[:3] == ["00", "01", "02"] and names[-1] == "11" and sorted(names) == names
    assert [store._stage_name(s, 10) for s in (0, 9)] == ["0", "9"]
    assert store._stage_name(3, 12, version=4) == "3"
# -- apex-height modes (format 5) -------------------------------------------------------------

HEIGHTS = """\
name: two-heights
hopper: {apex_heights: [0.65, 0.85], touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]}
task:
  direction: 1
  obstacle: [[[1.0, 0.62], [1.1, 0.62]]]
  domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}
  max_steps: 3
"""

HEIGHT_GROUP_TYPES = GROUP_TYPES | {"heights", "height", "maps"}


@pytest.fixture(scope="module", params=["float", "exact"])
def height_result(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("heights") / "two-heights.yaml"
    path.write_text(HEIGHTS, encoding="utf-8")
    return compute_reach(load_scenario(path), arithmetic=request.param)


@pytest.fixture
def height_written(tmp_path: Path, height_result) -> Path:
    path = tmp_path / "heights.h5"
    write_result(height_result, path)
    return path


def test_height_round_trip_is_equal(height_written: Path, height_result) -> None:
    back = read_result(height_written)
    assert isinstance(back, HeightResult)
    assert back == height_result
    assert back.problem == height_result.problem and back.sets == height_result.sets
    assert back.heights == (0.65, 0.85) and back.sets.transitions == ((0, 1), (0, 1))
    for mode, again in zip(height_result.modes, back.modes):
        assert again.problem.systems == mode.problem.systems and again.won == mode.won


def test_height_layout(height_written: Path, height_result) -> None:
    groups = _group_types(height_written)
    with h5py.File(height_written, "r") as f:
        assert f.attrs["heights"] == 2 and f["heights"].attrs["modes"] == 2 and "stages" not in f.attrs
        assert f.attrs["steps"] == height_result.sets.K == 3
        assert list(f["sets"]) == ["D", "U", "step_seconds"]
        assert [f[f"heights/{h}"].attrs["height"] for h in (0, 1)] == [0.65, 0.85]
        assert sorted(f["heights/1"]) == ["G", "O", "P", "R", "W", "f"]
        assert sorted(f["heights/0/f"]) == ["0", "1"] and f["heights/0/f"].attrs["count"] == 2
    assert set(groups.values()) <= HEIGHT_GROUP_TYPES
    assert groups["heights"] == "heights" and groups["heights/0"] == "height" and groups["heights/1/f"] == "maps"
    assert groups["heights/1/f/0"] == groups["system"] == "system"
    assert groups["heights/0/R"] == "union-sequence" and groups["heights/0/W"] == "union"


@pytest.mark.parametrize(
    "damage, fragment",
    [
        (lambda f: f["heights/1"].__delitem__("W"), "/heights/1/W: missing"),
        (lambda f: f["heights"].attrs.__setitem__("modes", np.int64(3)), "/heights: attribute 'modes' is 3, the root's heights is 2"),
        (lambda f: f["heights/0/f"].move("1", "7"), "/heights/0/f: members must be the allowed next modes"),
        (lambda f: f["heights/0/f"].__delitem__("1"), "/heights/0/f: members must be the allowed next modes"),
        (lambda f: f["heights/1"].attrs.__setitem__("height", 0.9), "/heights/1: digest mismatch"),
        (lambda f: f.attrs.__delitem__("heights"), "/heights: not part of the format (unexpected member)"),
        (lambda f: f["heights/0"].attrs.__setitem__("navreach-type", "stage"), "/heights/0: navreach-type is 'stage', expected 'height'"),
    ],
    ids=["won-set", "modes", "map-name", "map-missing", "height", "root-heights", "mode-type"],
)
def test_damaged_height_files(height_written: Path, damage, fragment: str) -> None:
    with h5py.File(height_written, "r+") as f:
        damage(f)
    message = _format_error(height_written)
    assert message.startswith(f"{height_written}: ") and fragment in message, message


@pytest.fixture(scope="module")
def robust_height_written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, HeightResult]:
    folder = tmp_path_factory.mktemp("robust-heights")
    scenario = folder / "robust-two-heights.yaml"
    scenario.write_text(HEIGHTS.replace("max_steps: 3", "max_steps: 2") + "disturbance: {x: [-0.01, 0.01], xdot: [-0.01, 0.01]}\n", encoding="utf-8")
    result = compute_reach(load_scenario(scenario), arithmetic="float")
    assert isinstance(result, HeightResult) and result.robust
    path = folder / "robust-heights.h5"
    write_result(result, path)
    return path, result


def test_robust_height_layout_and_round_trip(robust_height_written) -> None:
    path, result = robust_height_written
    back = read_result(path)
    assert isinstance(back, HeightResult) and back.robust and back.sets == result.sets and back.problem == result.problem
    with h5py.File(path, "r") as f:
        assert bool(f.attrs["robust"]) and list(f["sets"]) == ["D", "U", "W", "step_seconds"]
        assert sorted(f["heights/0"]) == ["E", "G", "O", "P", "R", "W", "f"]
        assert f["heights/1/E"].attrs["navreach-type"] == "union-sequence"
    assert set(_group_types(path).values()) <= HEIGHT_GROUP_TYPES


@pytest.mark.parametrize(
    "damage, fragment",
    [
        (lambda f: f["heights/1"].__delitem__("E"), "/heights/1/E: missing"),
        (lambda f: f["sets"].__delitem__("W"), "/sets/W: missing"),
    ],
    ids=["E", "W"],
)
def test_damaged_robust_height_files(robust_height_written, tmp_path: Path, damage, fragment: str) -> None:
    damaged = tmp_path / "damaged.h5"
    damaged.write_bytes(robust_height_written[0].read_bytes())
    with h5py.File(damaged, "r+") as f:
        damage(f)
    message = _format_error(damaged)
    assert message.startswith(f"{damaged}: ") and fragment in message, message


@pytest.mark.parametrize("name", ["tiny-float", "tiny-exact", "tiny-course-float"])
def test_format_version_4_tiny_files_still_read(name: str) -> None:
    """Files before apex-height modes (format 4), one obstacle and a course, read and verify."""
    path = FIXTURES / f"format-v4-{name}.h5"
    with h5py.File(path, "r") as f:
        assert f.attrs["navreach-version"] == 4 and "heights" not in f.attrs
    checked = store.verify_result(path)
    assert checked.format_version == 4 and checked.digest is not None
    fresh = compute_reach(checked.result.scenario, arithmetic=checked.result.arithmetic)
    assert type(fresh) is type(checked.result)
    old_sets = [stage.sets for stage in checked.result.stages] if isinstance(fresh, CourseResult) else [checked.result.sets]
    new_sets = [stage.sets for stage in fresh.stages] if isinstance(fresh, CourseResult) else [fresh.sets]
    for old, new in zip(old_sets, new_sets):
        assert old.R == new.R and old.P == new.P


# -- courses with apex heights (format 5) ------------------------------------------------------

COURSE_HEIGHTS = """\
name: gap-then-high-hurdle
hopper: {apex_heights: [0.65, 0.85], touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]}
task:
  domain: {x: [-1.0, 3.0], xdot: [-1.5, 1.5]}
  max_steps: 2
  obstacles:
    - {name: gap, direction: 1, segments: [[[1.0, 0.32], [1.3, 0.32]]]}
    - {name: hurdle, direction: 1, segments: [[[2.0, 0.62], [2.1, 0.62]]]}
"""


@pytest.fixture(scope="module", params=["float", "exact"])
def course_height_result(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("course-heights") / "gap-then-high-hurdle.yaml"
    path.write_text(COURSE_HEIGHTS, encoding="utf-8")
    return compute_reach(load_scenario(path), arithmetic=request.param)


@pytest.fixture
def course_height_written(tmp_path: Path, course_height_result) -> Path:
    path = tmp_path / "course-heights.h5"
    write_result(course_height_result, path)
    return path


def test_course_height_round_trip_is_equal(course_height_written: Path, course_height_result) -> None:
    from navreach.result import CourseHeightResult

    back = read_result(course_height_written)
    assert isinstance(back, CourseHeightResult) and isinstance(course_height_result, CourseHeightResult)
    assert back == course_height_result
    assert back.problem == course_height_result.problem and back.sets == course_height_result.sets
    assert back.heights == (0.65, 0.85) and back.sets.transitions == ((0, 1), (0, 1))
    for row, again in zip(course_height_result.sets.stages, back.sets.stages):
        for mode, other in zip(row, again):
            assert all(a.same_set(b) for a, b in zip(mode.R, other.R)) and mode.deadlock.same_set(other.deadlock)


def test_course_height_layout(course_height_written: Path) -> None:
    groups = _group_types(course_height_written)
    with h5py.File(course_height_written, "r") as f:
        assert f.attrs["stages"] == 2 and f.attrs["heights"] == 2
        assert sorted(f) == sorted(["system", "sets", "course", "heights", store.DIGESTS])
        assert sorted(f["heights/1"]) == ["f"] and sorted(f["heights/0/f"]) == ["0", "1"]
        assert sorted(f["course/1"]) == ["0", "1"] and f["course/1/1"].attrs["height"] == 0.85
        assert sorted(f["course/0/1"]) == ["A", "B", "DL", "G", "L", "O", "P", "R", "W", "alone"]
    assert groups["course/0"] == "stage" and groups["course/0/1"] == "stage-height" and groups["course/0/1/alone"] == "alone"


@pytest.mark.parametrize(
    "damage, fragment",
    [
        (lambda f: f["course/1/0"].__delitem__("DL"), "/course/1/0/DL: missing"),
        (lambda f: f["course/0"].move("1", "2"), "/course/0/1: missing"),
        (lambda f: f["course/0/1"].attrs.__setitem__("height", 0.9), "/course/0/1: attribute 'height' is 0.9, but /heights/1 has 0.85"),
        (lambda f: f["heights/1"].__delitem__("f"), "/heights/1/f: missing"),
        (lambda f: f.attrs.__delitem__("heights"), "/heights: not part of the format (unexpected member)"),
        (lambda f: f["course/0/0"].attrs.__setitem__("navreach-type", "stage"), "/course/0/0: navreach-type is 'stage', expected 'stage-height'"),
    ],
    ids=["deadlock", "height-name", "height", "maps", "root-heights", "type"],
)
def test_damaged_course_height_files(course_height_written: Path, damage, fragment: str) -> None:
    with h5py.File(course_height_written, "r+") as f:
        damage(f)
    message = _format_error(course_height_written)
    assert message.startswith(f"{course_height_written}: ") and fragment in message, message
