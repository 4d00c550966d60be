"""The C export of a course with apex heights: ``navreach_course_height_control(stage, h, q, ...)``.

The small course of test_courseheights (a gap, then a 0.62 m hurdle, apex heights 0.65 and
0.85 m, K = 3; the session fixture ``course_high``) is exported, compiled and
called in every mode (stage, height) on float32 states, random in D and near every stored
piece's edges.  Every REACHABLE answer is checked with the apex map between the two heights
written from its formula (test_courseheights.maps_of): the next state lies in the target of
the next stage and height; (next height, u) lies in the relation of
:mod:`navreach.courseheightcontrol` (through its stride views, and for some states through
its query itself); and away from the stored pieces' edges status, steps and next stage are
those of the course at that height (:func:`navreach.control.classify_course_states`).  The
same export runs bit-identically on the emulated Cortex-M4F.
"""

from __future__ import annotations

import ctypes
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from conftest import COURSE_HIGH_YAML
from navreach.control import classify_course_states, control_relations
from navreach.courseheightcontrol import course_view, query_course_height_states, stride_view
from navreach.errors import FirmwareError
from navreach.firmware import export_firmware
from navreach.firmware.courseheights import NEXT_SHIFT, check_course_height_sets, course_height_views
from navreach.firmware.modes import split_by_preimages
from navreach.geometry import FLOAT, Polytope
from navreach.geometry.planar import segment_distances
from test_courseheights import maps_of
from test_firmware import ARM_CC, CC, QEMU, _compile_library, _run_emulated

#: The budgets of a course export (issue 11), which a course with apex heights is held to.
TABLE_BUDGET, BUDGET_US = 128 * 1024, 50.0
#: States per mode checked against the sets: random in D's box, and near the pieces' edges.
N_RANDOM, N_NEAR = 1200, 800
#: Reachable states per mode whose (h', u) is checked against query itself (one query each).
N_QUERY = 25
MODES = [(0, 0), (0, 1), (1, 0), (1, 1)]
STATUS = {"reachable": 0, "goal": 1, "obstacle": 2, "lost": 3, "deadlock": 3, "outside": 4}

needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (gcc or cc) on PATH")


class CourseHeightFirmware:
    """The compiled export of a course with apex heights, called through ctypes."""

    def __init__(self, lib: Path, prefix: str = "navreach", real=ctypes.c_float) -> None:
        self.dll = ctypes.CDLL(str(lib))
        self.real = real
        self.fn = getattr(self.dll, f"{prefix}_course_height_control")
        self.fn.restype = ctypes.c_int
        out = ctypes.POINTER(ctypes.c_int)
        self.fn.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.POINTER(real), ctypes.POINTER(real), out, out, out]

    def __call__(self, s: int, h: int, q) -> tuple[int, float, int, int, int]:
        arr = (self.real * 2)(*q)
        u, steps, stage, nxt = self.real(123.0), ctypes.c_int(99), ctypes.c_int(99), ctypes.c_int(99)
        status = self.fn(s, h, arr, ctypes.byref(u), ctypes.byref(steps), ctypes.byref(stage), ctypes.byref(nxt))
        return status, u.value, steps.value, stage.value, nxt.value

    def many(self, s: int, h: int, X: np.ndarray) -> np.ndarray:
        """``(status, u, steps, next_stage, next_h)`` of each row of *X*, as an (N, 5) array."""
        return np.array([self(s, h, q) for q in X.tolist()], dtype=np.float64).reshape(-1, 5)


@pytest.fixture(scope="module")
def small_export(course_high, tmp_path_factory) -> tuple:
    if CC is None:
        pytest.skip("no C compiler (gcc or cc) on PATH")
    d = tmp_path_factory.mktemp("course-heights")
    exp = export_firmware(course_high, d)
    return exp, CourseHeightFirmware(_compile_library(d)), d


def _view(result, s: int, h: int):
    return course_height_views(result)[s * len(result.heights) + h]


def _states(result, s: int, h: int, seed: int, n_random: int = N_RANDOM, n_near: int = N_NEAR) -> tuple[np.ndarray, np.ndarray]:
    """Random states of D's box (a little beyond) and states near the edges of the pieces
    mode (s, h) tests, in float32, with each one's distance to the nearest such edge."""
    view = _view(result, s, h).view
    pieces = [result.problem.domain, *view.problem.goal.pieces, *view.problem.obstacle.pieces, *(p for R in view.R[1:] for p in R.pieces)]
    starts = np.vstack([p.vertices.astype(np.float64) for p in pieces])
    ends = np.vstack([np.roll(p.vertices.astype(np.float64), -1, axis=0) for p in pieces])
    rng = np.random.default_rng(seed)
    lo, hi = (np.asarray(v, dtype=np.float64) for v in result.problem.domain.box)
    pad = 0.05 * (hi - lo)
    edge = rng.integers(len(starts), size=n_near)
    on = starts[edge] + rng.uniform(size=(n_near, 1)) * (ends[edge] - starts[edge])
    near = on + rng.normal(size=(n_near, 2)) * 10.0 ** rng.uniform(-7, -2, size=(n_near, 1))
    X = np.vstack([rng.uniform(lo - pad, hi + pad, size=(n_random, 2)), near]).astype(np.float32).astype(np.float64)
    return X, segment_distances(X, starts, ends).min(axis=1)


def _in_relation(relation: list, u: float) -> bool:
    return any(lo <= u <= hi for lo, hi in relation)


def _step(maps: dict, h: int, j: int, X: np.ndarray, u: np.ndarray) -> np.ndarray:
    A, B = maps[h, j]
    return X @ A.T + np.multiply.outer(u, B)


@needs_cc
@pytest.mark.parametrize("mode", MODES, ids=[f"s{s}h{h}" for s, h in MODES])
def test_course_height_firmware_is_sound_and_agrees_with_query(mode, course_high, small_export) -> None:
    s, h = mode
    result = course_high
    exp, fw, _ = small_export
    maps = maps_of(COURSE_HIGH_YAML)
    last = len(result.sets.stages) - 1
    X, edge = _states(result, s, h, seed=51 + 2 * s + h)
    got = fw.many(s, h, X)
    status, u, steps, stage, nxt = got[:, 0].astype(int), got[:, 1], got[:, 2].astype(int), got[:, 3].astype(int), got[:, 4].astype(int)
    reach = np.flatnonzero(status == 0)
    assert len(reach) > 150, len(reach)
    assert np.all((u[reach] >= -0.5) & (u[reach] <= 0.5))
    assert set(nxt[reach].tolist()) <= set(result.sets.transitions[h]) and set(stage[reach].tolist()) <= {s, min(s + 1, last)}
    if s < last:
        assert (stage[reach] == s + 1).sum() > 20, "leap states are found"
    # Sound: under the map written from its formula, the next apex lies in the next mode's R_{k-1}.
    for t in np.unique(stage[reach]).tolist():
        for j in np.unique(nxt[reach]).tolist():
            for k in np.unique(steps[reach]).tolist():
                sel = reach[(stage[reach] == t) & (nxt[reach] == j) & (steps[reach] == k)]
                if len(sel):
                    Y = _step(maps, h, j, X[sel], u[sel])
                    assert result.sets.stages[t][j].R[k - 1].contains_points(Y).all(), f"an unsound control at (s, h) = {mode}, k = {k}, to ({t}, {j})"
    # In query's relation: (h', u) keeps the state on a fewest-strides path.
    for t in np.unique(stage[reach]).tolist():
        for j in np.unique(nxt[reach]).tolist():
            sel = reach[(stage[reach] == t) & (nxt[reach] == j)]
            relations = control_relations(stride_view(result, s, h, j, t != s), X[sel], steps[sel])
            assert all(_in_relation(rel, float(v)) for rel, v in zip(relations, u[sel].tolist()))
    far = edge > 10 * exp.report["class_margin"]
    asked = reach[far[reach]][:N_QUERY]
    for i, report in zip(asked.tolist(), query_course_height_states(result, X[asked], s, result.heights[h])):
        relation = {y: c for y, c in report.controls}
        assert report.steps == steps[i] and report.next_stage == stage[i]
        assert _in_relation(relation[result.heights[nxt[i]]], float(u[i])), (X[i], report, u[i], nxt[i])
    # Away from the stored pieces' edges: region, steps and next stage of the course at height y_h.
    classes = classify_course_states(course_view(result, h), s, X)
    want = np.array([STATUS[r] for r in classes.regions])
    want_stage = np.where(want == 1, last + 1, np.where(want == 0, classes.next_stages, s))
    want_steps = np.where(want <= 1, classes.steps, -1)
    agree = (status == want) & (steps == want_steps) & (stage == want_stage)
    assert agree[far].sum() >= far.sum() - 2, (int(agree[far].sum()), int(far.sum()))  # LOST within the control margin aside
    off = np.flatnonzero(status != 0)
    assert np.all(nxt[off] == h) and np.all(steps[off][status[off] != 1] == -1)


@needs_cc
def test_course_height_firmware_finishes_the_course_in_the_closed_loop(course_high, small_export) -> None:
    """From states of every P^(0,h)_3 the firmware's strides, with the formula's maps, take
    one stride fewer each time, cross into stage 1 and end in the goal."""
    result = course_high
    _, fw, _ = small_export
    maps = maps_of(COURSE_HIGH_YAML)
    rng = np.random.default_rng(3)
    finished = 0
    for h in range(2):
        pieces = result.sets.stages[0][h].P[3].pieces
        starts = np.vstack([rng.dirichlet(np.ones(len(p.vertices)), size=4) @ p.vertices.astype(np.float64) for p in pieces])
        for q0 in starts.astype(np.float32).tolist():
            s, y, q, path = 0, h, np.array(q0), []
            for _ in range(4):
                status, u, k, t, j = fw(s, y, np.float32(q).tolist())
                path.append((status, k))
                if status != 0:
                    break
                q, s, y = _step(maps, y, j, np.float32(q).astype(np.float64)[None, :], np.array([u]))[0], t, j
            if path[0] != (0, 3):
                continue  # a start within the class margin of a piece edge
            assert path == [(0, 3), (0, 2), (0, 1), (1, 0)] and s == 1, path
            finished += 1
    assert finished >= 8


@needs_cc
def test_course_height_firmware_budgets_and_interface(course_high, small_export) -> None:
    exp, fw, d = small_export
    r = exp.report
    assert (r["stages"], r["heights"], r["modes"], r["apex_heights"], r["K"]) == (2, 2, 4, [0.65, 0.85], 3)
    assert [(m["stage"], m["height"]) for m in r["per_mode"]] == MODES
    assert r["table_bytes"] == sum(m["table_bytes"] for m in r["per_mode"]) <= TABLE_BUDGET
    assert r["worst_microseconds"] <= BUDGET_US and r["cycle_model"]["per_stage_call"] > 30
    assert r["robust"] is False
    assert json.loads((d / "navreach_report.json").read_text())["per_mode"] == r["per_mode"]
    header, source = (d / "navreach.h").read_text(), (d / "navreach.c").read_text()
    assert "#define NAVREACH_STAGES 2" in header and "#define NAVREACH_HEIGHTS 2" in header
    assert "navreach_course_height_control(int stage, int h" in header and course_high.scenario.sha256 in header
    assert " * Sets: stage 1 of 2 (hurdle next) at apex height 0.85 m (h = 1 of 2)" in source and "#define NAVREACH_S1H1_ROBUST 0" in source
    heights = (ctypes.c_float * 2).in_dll(fw.dll, "navreach_apex_heights")
    assert list(heights) == [float(np.float32(0.65)), float(np.float32(0.85))]
    symbols = subprocess.run(["nm", "-g", "--defined-only", str(d / "libnavreach.so")], capture_output=True, text=True, check=True).stdout
    assert sorted((line.split()[1], line.split()[-1]) for line in symbols.splitlines()) == [("R", "navreach_apex_heights"), ("T", "navreach_course_height_control")]
    # Every set's next mode is its stage and next height, packed; its k grows.
    for s, h in MODES:
        mv = _view(course_high, s, h)
        assert mv.steps == sorted(mv.steps) and len(mv.maps) == len(mv.steps)
        assert {(code >> NEXT_SHIFT, code & 0xFF) for code in mv.next_mode} <= {(t, j) for t in (s, min(s + 1, 1)) for j in (0, 1)}


@needs_cc
def test_course_height_firmware_bad_inputs_goal_and_outside(course_high, small_export) -> None:
    _, fw, _ = small_export
    for s, h in ((-1, 0), (2, 0), (0, -1), (0, 2), (1 << 30, 1)):
        assert fw(s, h, (0.0, 0.3)) == (5, 0.0, -1, -1, -1)
    nan = float("nan")
    assert fw(0, 0, (nan, 0.3))[0] == 5 and fw(1, 1, (0.0, float("inf")))[0] == 5
    assert fw(1, 0, (1e6, 0.0)) == (4, 0.0, -1, 1, 0)
    u, steps, stage = ctypes.c_float(5.0), ctypes.c_int(7), ctypes.c_int(7)
    q = (ctypes.c_float * 2)(0.0, 0.3)
    assert fw.fn(0, 1, q, ctypes.byref(u), ctypes.byref(steps), ctypes.byref(stage), None) == 5
    assert (u.value, steps.value, stage.value) == (0.0, -1, 0)
    for h in range(2):
        goal = course_high.sets.stages[1][h].R[0].pieces[0].chebyshev()[1]
        assert fw(1, h, np.asarray(goal).astype(float).tolist()) == (1, 0.0, 0, 2, h)
        avoid = course_high.problem.courses[h].stages[0].avoid.pieces[0].chebyshev()[1]
        assert fw(0, h, np.asarray(avoid).astype(float).tolist()) == (2, 0.0, -1, 0, h)


def test_pieces_go_to_the_first_pre_image_that_holds_them() -> None:
    def box(x0, x1, y0, y1) -> Polytope:
        return Polytope.from_vertices([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], FLOAT)

    first, second = box(0, 2, 0, 1), box(1, 3, 0, 1)
    inside_both, only_second, across = box(1.2, 1.8, 0, 1), box(2.2, 2.8, 0, 1), box(0.5, 2.5, 0, 1)
    groups = split_by_preimages([inside_both, only_second, across], [first, second])
    assert groups[0][0] is inside_both and groups[1][0] is only_second
    # The piece across both: each takes its share (x in 0.5 .. 2 and 1 .. 2.5), since the
    # second holds states the first does not; a candidate that adds nothing takes nothing.
    assert sum(p.volume() for p in groups[0][1:]) == pytest.approx(1.5) and sum(p.volume() for p in groups[1][1:]) == pytest.approx(1.5)
    assert split_by_preimages([across], [first, first]) == {0: split_by_preimages([across], [first])[0]}


def test_every_state_of_fewest_strides_k_is_in_a_set_of_k(course_high) -> None:
    """The sets of step k of mode (s, h) cover P^(s,h)_k, and a leap state's sets aim at the
    next stage (a test of the split, without C)."""
    from navreach.geometry import subtract

    result = course_high
    for s, h in MODES:
        mv = _view(result, s, h)
        leap = result.problem.courses[h].stages[s].leap
        for k in range(1, result.sets.K + 1):
            held = [p for j, R in enumerate(mv.view.R[1:]) if mv.steps[j] == k for p in R.pieces]
            assert not subtract(list(result.sets.stages[s][h].P[k].pieces), held), (s, h, k)
        for R, code in zip(mv.view.R[1:], mv.next_mode):
            inside = R.intersect(leap).volume() if s < 1 else 0.0
            assert (code >> NEXT_SHIFT == s + 1) == (inside > 0.5 * R.volume()), (s, h, code)
        # Within a step and a side of L, the sets that keep the height come first.
        for k in range(1, result.sets.K + 1):
            for t in (s, s + 1):
                order = [code & 0xFF for j, code in enumerate(mv.next_mode) if mv.steps[j] == k and code >> NEXT_SHIFT == t]
                assert order == sorted(order, key=lambda j: (j != h, j)), (s, h, k, t, order)


def test_a_mode_with_too_many_sets_is_refused_in_one_line(course_high) -> None:
    views = course_height_views(course_high)
    counts = [len(mv.steps) for mv in views]
    check_course_height_sets(course_high, views, limit=max(counts))
    over = next(i for i, c in enumerate(counts) if c == max(counts))
    s, h = divmod(over, 2)
    y = course_high.heights[h]
    with pytest.raises(FirmwareError, match=rf"^stage {s} at apex height {y:g} m of 'course-high-test' has {counts[over]} sets to test .* use a smaller K$"):
        check_course_height_sets(course_high, views, limit=max(counts) - 1)


@needs_cc
def test_cli_export_firmware_of_a_course_with_apex_heights(course_high_h5, tmp_path) -> None:
    from navreach.cli import app

    h5 = course_high_h5
    runner = CliRunner()
    done = runner.invoke(app, ["export-firmware", str(h5), "-o", str(tmp_path / "fw")])
    assert done.exit_code == 0, done.output
    assert "(2 stages x 2 apex heights)" in done.output and "us at 72 MHz" in done.output
    again = runner.invoke(app, ["export-firmware", str(h5), "-o", str(tmp_path / "again")])
    assert again.exit_code == 0
    assert [(tmp_path / "again" / n).read_bytes() for n in ("navreach.h", "navreach.c")] == [(tmp_path / "fw" / n).read_bytes() for n in ("navreach.h", "navreach.c")]
    done = runner.invoke(app, ["export-firmware", str(h5), "-o", str(tmp_path / "fw2"), "--prefix", "a" * 10])
    assert done.exit_code == 1 and "at most 9 characters" in done.output and not (tmp_path / "fw2").exists()
    assert len(done.stderr.strip().splitlines()) == 1


@needs_cc
def test_course_height_export_of_exact_sets_agrees_with_float(course_high, course_high_exact, small_export, tmp_path) -> None:
    """The export of the exact sets is sound against them and answers as the float export
    does away from the stored pieces' edges."""
    flt, exact = course_high, course_high_exact
    maps = maps_of(COURSE_HIGH_YAML)
    exp_f, fw_f, _ = small_export
    exp_e = export_firmware(exact, tmp_path)
    fw_e = CourseHeightFirmware(_compile_library(tmp_path))
    assert exp_e.report["table_bytes"] == exp_f.report["table_bytes"]
    margin = max(exp_e.report["class_margin"], exp_f.report["class_margin"])
    for s, h in MODES:
        X, edge = _states(flt, s, h, seed=71 + 2 * s + h, n_random=500, n_near=300)
        got_f, got_e = fw_f.many(s, h, X), fw_e.many(s, h, X)
        reach = got_e[:, 0] == 0
        for k, t, j in np.unique(got_e[reach][:, 2:5], axis=0).astype(int).tolist():
            sel = reach & (got_e[:, 2] == k) & (got_e[:, 3] == t) & (got_e[:, 4] == j)
            assert exact.sets.stages[t][j].R[k - 1].contains_points(_step(maps, h, j, X[sel], got_e[sel, 1])).all(), ((s, h), k, t, j)
        far = edge > 10 * margin
        same = np.all(got_e[:, [0, 2, 3, 4]] == got_f[:, [0, 2, 3, 4]], axis=1)
        assert same[far].sum() >= far.sum() - 2, ((s, h), int(same[far].sum()), int(far.sum()))


@needs_cc
def test_double_precision_course_height_export_compiles_and_is_sound(course_high, tmp_path) -> None:
    result = course_high
    maps = maps_of(COURSE_HIGH_YAML)
    export_firmware(result, tmp_path, prefix="chd", precision="double")
    fw = CourseHeightFirmware(_compile_library(tmp_path, "chd"), "chd", ctypes.c_double)
    reached = 0
    for s, h in MODES:
        X, _ = _states(result, s, h, seed=81 + 2 * s + h, n_random=300, n_near=200)
        for row, q in zip(fw.many(s, h, X), X):
            status, u, k, t, j = int(row[0]), row[1], int(row[2]), int(row[3]), int(row[4])
            if status == 0:
                assert result.sets.stages[t][j].R[k - 1].contains_points(_step(maps, h, j, q[None, :], np.array([u])))[0]
                reached += 1
    assert reached > 300


#: The emulation harness calls <prefix>_control(q, u, steps) on its states in order; this
#: shim (test code, not part of the export) gives the first EMU_PER_MODE states to mode 0,
#: the next to mode 1, ..., and packs the next stage and height into the steps' upper bits.
SHIM_H = """#ifndef NAVREACH_SHIM_H
#define NAVREACH_SHIM_H
#include "navreach_course_heights.h"
navreach_status navreach_control(const navreach_real q[NAVREACH_NX], navreach_real *u, int *steps);
#endif
"""
SHIM_C = """#include "navreach.h"
static unsigned navreach_shim_calls;
navreach_status navreach_control(const navreach_real q[NAVREACH_NX], navreach_real *u, int *steps)
{
    int mode = (int)(navreach_shim_calls++ / EMU_PER_MODE), stage, next_h;
    navreach_status status = navreach_course_height_control(mode / NAVREACH_HEIGHTS, mode % NAVREACH_HEIGHTS, q, u, steps, &stage, &next_h);
    if (status == NAVREACH_REACHABLE) {
        *steps += (stage << 16) + (next_h << 24);
    }
    return status;
}
"""


@needs_cc
@pytest.mark.skipif(QEMU is None or ARM_CC is None, reason="no qemu-system-arm or arm-none-eabi-gcc (make firmware-emulate installs them)")
def test_course_height_export_runs_on_an_emulated_cortex_m4(course_high, small_export, tmp_path) -> None:
    # Every mode of the export on QEMU's Cortex-M4F in one run: status, steps, next stage,
    # next height and u bit-identical to the host build, which the tests above check.
    exp, fw, _ = small_export
    per_mode = 100
    shutil.copy(exp.files[0], tmp_path / "navreach_course_heights.h")
    shutil.copy(exp.files[1], tmp_path / "navreach.c")
    (tmp_path / "navreach.h").write_text(SHIM_H)
    (tmp_path / "shim.c").write_text(SHIM_C)
    X = []
    for s, h in MODES:
        # Half of them reachable (their u and next mode are compared too), half any state.
        states, _ = _states(course_high, s, h, seed=61 + 2 * s + h)
        reachable = np.flatnonzero(fw.many(s, h, states)[:, 0] == 0)
        rng = np.random.default_rng(61 + 2 * s + h)
        X.append(np.vstack([states[rng.choice(reachable, size=per_mode // 2, replace=False)], states[rng.choice(len(states), size=per_mode - per_mode // 2, replace=False)]]))
    got = _run_emulated(tmp_path, np.vstack(X), extra=(("shim.c", ["-std=c99", "-Wall", "-Wextra", "-Werror", f"-DEMU_PER_MODE={per_mode}u"]),))
    assert len(got) == per_mode * len(MODES)
    reached = 0
    for i, (status, steps, u) in enumerate(got):
        s, h = MODES[i // per_mode]
        q = X[i // per_mode][i % per_mode].tolist()
        h_status, h_u, h_steps, h_stage, h_next = fw(s, h, q)
        packed = h_steps + (h_stage << 16) + (h_next << 24) if h_status == 0 else h_steps
        assert (status, steps, np.float32(u).view(np.uint32)) == (h_status, packed, np.float32(h_u).view(np.uint32)), (s, h, q)
        reached += h_status == 0
    assert reached >= per_mode // 2 * len(MODES)
