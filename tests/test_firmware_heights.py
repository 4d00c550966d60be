"""The C export of apex-height modes: ``navreach_height_control(h, q, u, steps, next_h)``.

The bundled high hurdle's export (its sets, to its fixed point at K = 19, are shared with
test_heights) is compiled and
called on random states in D and states near every stored piece's edges, per apex height,
in float32.  Every REACHABLE answer is checked with the apex map between the two heights
written from its formula (test_heights.Modes): the next state lies in ``R^(h')_{k-1}``;
(h', u) lies in the relation of :mod:`navreach.heightcontrol` (per next height, through its
mode views); and away from the stored pieces' edges status and steps are those of
:func:`navreach.heightcontrol.classify_height_states`.  The same export runs bit-identically
on the emulated Cortex-M4F.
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

from navreach.control import control_relations
from navreach.errors import FirmwareError
from navreach.firmware import export_firmware
from navreach.firmware.course import MAX_STAGE_SETS
from navreach.firmware.heights import check_height_sets, height_views, next_height_order
from navreach.geometry.planar import segment_distances
from navreach.heightcontrol import classify_height_states, height_relation, mode_view
from test_firmware import ARM_CC, CC, QEMU, _compile_library, _run_emulated
from test_heights import HURDLE_HIGH_YAML, TWO_YAML, height_result, modes_of

#: The flash of the hopper's microcontroller (an STM32F303, 256 KB) and the time budget of
#: a call.  (The course budget of 128 KB of tables holds for the high hurdle up to K = 10,
#: 117 KB, not at its own K = 19, 174 KB: docs/firmware.md.)
FLASH_BYTES, BUDGET_US = 256 * 1024, 50.0
#: States per apex height checked against the sets.
N_RANDOM, N_NEAR = 2500, 1500
#: States per apex height whose (h', u) is checked against heightcontrol.height_relation
#: itself (one query each; the others through the batched relation of the same views).
N_RELATION = 60
STATUS = {0: "reachable", 1: "goal", 2: "obstacle", 3: "lost", 4: "outside", 5: "bad_input"}

needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (gcc or cc) on PATH")


class HeightFirmware:
    """The compiled export of apex-height modes, called through ctypes."""

    def __init__(self, lib: Path, prefix: str = "navreach", real=ctypes.c_float) -> None:
        self.dll = ctypes.CDLL(str(lib))
        self.real = real
        self.fn = getattr(self.dll, f"{prefix}_height_control")
        self.fn.restype = ctypes.c_int
        self.fn.argtypes = [ctypes.c_int, ctypes.POINTER(real), ctypes.POINTER(real), ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int)]

    def __call__(self, h: int, q) -> tuple[int, float, int, int]:
        arr = (self.real * 2)(*q)
        u, steps, nxt = self.real(123.0), ctypes.c_int(99), ctypes.c_int(99)
        status = self.fn(h, arr, ctypes.byref(u), ctypes.byref(steps), ctypes.byref(nxt))
        return status, u.value, steps.value, nxt.value

    def many(self, h: int, X: np.ndarray) -> np.ndarray:
        """``(status, u, steps, next_h)`` of each row of *X*, as an (N, 4) float array."""
        return np.array([self(h, q) for q in X.tolist()], dtype=np.float64).reshape(-1, 4)


def _high():
    return height_result(HURDLE_HIGH_YAML, "float")


@pytest.fixture(scope="module")
def high_export(tmp_path_factory) -> tuple:
    if CC is None:
        pytest.skip("no C compiler (gcc or cc) on PATH")
    d = tmp_path_factory.mktemp("hurdle-high")
    exp = export_firmware(_high(), d)
    return exp, HeightFirmware(_compile_library(d)), d


_VIEWS: dict = {}


def _views(result) -> list:
    """The mode views of *result* (cached: the results are cached by test_heights)."""
    key = id(result)
    if key not in _VIEWS:
        _VIEWS[key] = height_views(result)
    return _VIEWS[key]


def _states(result, h: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random states of D's box (a little beyond) and states near the edges of the pieces
    apex height h tests, in float32, with each one's distance to the nearest such edge."""
    view = _views(result)[h].view
    pieces = [result.problem.domain, *view.problem.goal.pieces, *view.problem.obstacle.pieces, *(p for R in view.R[1:] for p in R.pieces)]
    starts = np.vstack([p.vertices.astype(np.float64) for p in pieces])
    ends = np.vstack([np.roll(p.vertices.astype(np.float64), -1, axis=0) for p in pieces])
    rng = np.random.default_rng(seed)
    lo, hi = (np.asarray(v, dtype=np.float64) for v in result.problem.domain.box)
    pad = 0.05 * (hi - lo)
    edge = rng.integers(len(starts), size=N_NEAR)
    on = starts[edge] + rng.uniform(size=(N_NEAR, 1)) * (ends[edge] - starts[edge])
    near = on + rng.normal(size=(N_NEAR, 2)) * 10.0 ** rng.uniform(-7, -2, size=(N_NEAR, 1))
    X = np.vstack([rng.uniform(lo - pad, hi + pad, size=(N_RANDOM, 2)), near]).astype(np.float32).astype(np.float64)
    distance = np.concatenate([segment_distances(X[i:i + 500], starts, ends).min(axis=1) for i in range(0, len(X), 500)])
    return X, distance


def _in_relation(relation: list, u: float) -> bool:
    return any(lo <= u <= hi for lo, hi in relation)


@needs_cc
@pytest.mark.parametrize("h", [0, 1])
def test_height_firmware_is_sound_and_agrees_with_heightcontrol(h, high_export) -> None:
    result = _high()
    exp, fw, _ = high_export
    modes = modes_of(HURDLE_HIGH_YAML)
    X, edge = _states(result, h, seed=41 + h)
    got = fw.many(h, X)
    status, u, steps, nxt = got[:, 0].astype(int), got[:, 1], got[:, 2].astype(int), got[:, 3].astype(int)
    reach = np.flatnonzero(status == 0)
    assert len(reach) > 1000
    assert np.all((u[reach] >= modes.u_lo) & (u[reach] <= modes.u_hi))
    assert set(nxt[reach].tolist()) == set(result.sets.transitions[h]), "both next heights are chosen somewhere"
    # Sound: under the map written from its formula, the next apex lies in R^(h')_{k-1}.
    for h_next in result.sets.transitions[h]:
        for k in np.unique(steps[reach]).tolist():
            sel = reach[(steps[reach] == k) & (nxt[reach] == h_next)]
            Y = modes.step(h, h_next, X[sel], u[sel])
            assert result.target(h, k, h_next).contains_points(Y).all(), f"an unsound control at h={h}, k={k}, h'={h_next}"
    # In heightcontrol's relation: (h', u) keeps the state on a minimum-step path.
    for h_next in result.sets.transitions[h]:
        sel = reach[nxt[reach] == h_next]
        relations = control_relations(mode_view(result, h, h_next), X[sel], steps[sel])
        assert all(_in_relation(rel, float(v)) for rel, v in zip(relations, u[sel].tolist()))
    for i in reach[:N_RELATION].tolist():
        relation = dict(height_relation(result, h, X[i].tolist(), int(steps[i])))
        assert _in_relation(relation[int(nxt[i])], float(u[i])), (X[i], steps[i], nxt[i], u[i], relation)
    # Away from the stored pieces' edges: the region and steps of the sets.
    classes = classify_height_states(result, h, X)
    far = edge > 10 * exp.report["class_margin"]
    agree = sum(1 for i in np.flatnonzero(far).tolist() if (STATUS[status[i]], steps[i] if status[i] == 0 else classes.steps[i]) == (classes.regions[i], classes.steps[i]))
    assert agree >= far.sum() - 2, (agree, int(far.sum()))  # LOST within the control margin aside
    off = np.flatnonzero(status != 0)
    assert np.all(nxt[off] == h) and np.all(steps[off][status[off] != 1] == -1)


@needs_cc
def test_height_firmware_takes_the_high_hurdle_from_the_documented_start(high_export) -> None:
    """The closed loop through the firmware, with the formula's maps: 4 strides, rising to
    the 0.85 m apex for the leap, and every stride one fewer to go."""
    _, fw, _ = high_export
    modes = modes_of(HURDLE_HIGH_YAML)
    q, h, path = np.array([-0.5, 0.3]), 0, []
    for _ in range(_high().sets.K):
        status, u, steps, nxt = fw(h, np.float32(q).tolist())
        path.append((h, status, steps))
        if status != 0:
            break
        q, h = modes.step(h, nxt, np.float32(q).astype(np.float64)[None, :], np.array([u]))[0], nxt
    assert [s for _, s, _ in path] == [0, 0, 0, 0, 1]
    assert [k for _, _, k in path] == [4, 3, 2, 1, 0]
    assert path[-1][0] == 1, "the leap is from the 0.85 m apex"


@needs_cc
def test_height_firmware_budgets_and_interface(high_export) -> None:
    exp, fw, d = high_export
    r = exp.report
    assert r["heights"] == 2 and r["apex_heights"] == [0.65, 0.85] and len(r["per_height"]) == 2
    assert r["table_bytes"] == sum(mode["table_bytes"] for mode in r["per_height"])
    assert r["K"] == 19 and r["worst_microseconds"] <= BUDGET_US, r["worst_microseconds"]
    # Tables and code within the flash: the code is about 3.5 KB (docs/firmware.md).
    assert r["table_bytes"] + 8 * 1024 <= FLASH_BYTES, r["table_bytes"]
    assert max(mode["stage_sets"] for mode in r["per_height"]) <= MAX_STAGE_SETS
    assert json.loads((d / "navreach_report.json").read_text())["per_height"] == r["per_height"]
    header = (d / "navreach.h").read_text()
    assert "#define NAVREACH_HEIGHTS 2" in header and "navreach_height_control(int h" in header
    assert "navreach_control(" not in header and _high().scenario.sha256 in header
    source = (d / "navreach.c").read_text()
    for h in range(2):
        assert f"#define NAVREACH_H{h}_ROBUST 0" in source
    assert source.count("; nominal (the R_k of the paper; no disturbance).") == 2 and "robust (C_k" not in source
    heights = (ctypes.c_float * 2).in_dll(fw.dll, "navreach_apex_heights")
    assert list(heights) == [float(np.float32(0.65)), float(np.float32(0.85))]
    symbols = subprocess.run(["nm", "-g", "--defined-only", str(d / "libnavreach.so")], capture_output=True, text=True, check=True).stdout
    defined = sorted((line.split()[1], line.split()[-1]) for line in symbols.splitlines())
    assert defined == [("R", "navreach_apex_heights"), ("T", "navreach_height_control")]


@needs_cc
def test_height_firmware_bad_inputs_and_goal(high_export) -> None:
    _, fw, _ = high_export
    for h in (-1, 2, 1 << 30):
        assert fw(h, (0.0, 0.3)) == (5, 0.0, -1, -1)
    nan = float("nan")
    assert fw(0, (nan, 0.3))[0] == 5 and fw(1, (0.0, float("inf")))[0] == 5
    assert fw(1, (1e6, 0.0)) == (4, 0.0, -1, 1)
    u, steps, nxt = ctypes.c_float(5.0), ctypes.c_int(7), ctypes.c_int(7)
    q = (ctypes.c_float * 2)(0.0, 0.3)
    assert fw.fn(0, q, ctypes.byref(u), ctypes.byref(steps), None) == 5 and steps.value == -1 and u.value == 0.0
    assert fw.fn(1, None, ctypes.byref(u), ctypes.byref(steps), ctypes.byref(nxt)) == 5 and nxt.value == 1
    for mode in _high().modes:
        goal = np.asarray(mode.goal.pieces[0].chebyshev()[1]).astype(float).tolist()
        assert fw(mode.index, goal) == (1, 0.0, 0, mode.index)


def test_next_heights_are_tried_keeping_the_height_first() -> None:
    assert next_height_order(0, (0, 1)) == [0, 1]
    assert next_height_order(2, (1, 2, 3)) == [2, 1, 3]


def test_every_state_of_fewest_strides_k_is_in_a_set_of_k() -> None:
    """The sets of step k cover P^(h)_k (a test of the split, without C)."""
    from navreach.geometry import subtract

    result = height_result(TWO_YAML, "float")
    for h, mv in enumerate(_views(result)):
        for k in range(1, result.sets.K + 1):
            held = [p for j, R in enumerate(mv.view.R[1:]) if mv.steps[j] == k for p in R.pieces]
            assert not subtract(list(result.sets.modes[h].P[k].pieces), held), (h, k)
        assert mv.steps == sorted(mv.steps) and len(mv.maps) == len(mv.steps)


@needs_cc
def test_cli_export_firmware_of_apex_heights(tmp_path) -> None:
    from navreach.cli import app
    from navreach.store import write_result

    h5 = tmp_path / "high.h5"
    write_result(height_result(TWO_YAML, "float"), h5)
    runner = CliRunner()
    done = runner.invoke(app, ["export-firmware", str(h5), "-o", str(tmp_path / "fw")])
    assert done.exit_code == 0, done.output
    assert "(2 apex heights)" in done.output and "us at 72 MHz" in done.output
    # Reproducible: the same result file gives the same bytes.
    assert runner.invoke(app, ["export-firmware", str(h5), "-o", str(tmp_path / "again")]).exit_code == 0
    assert [(tmp_path / "again" / name).read_bytes() for name in ("navreach.h", "navreach.c")] == [(tmp_path / "fw" / name).read_bytes() for name in ("navreach.h", "navreach.c")]
    done = runner.invoke(app, ["export-firmware", str(h5), "-o", str(tmp_path / "fw2"), "--prefix", "a" * 17])
    assert done.exit_code == 1 and "at most 16 characters" in done.output and not (tmp_path / "fw2").exists()


@needs_cc
def test_height_export_of_exact_sets_agrees_with_float(tmp_path) -> None:
    """The export of the exact sets is sound against them and answers as the float export
    does away from the stored pieces' edges."""
    flt, exact = height_result(TWO_YAML, "float"), height_result(TWO_YAML, "exact")
    modes = modes_of(TWO_YAML)
    exp_f = export_firmware(flt, tmp_path / "f")
    exp_e = export_firmware(exact, tmp_path / "e")
    fw_f, fw_e = HeightFirmware(_compile_library(tmp_path / "f")), HeightFirmware(_compile_library(tmp_path / "e"))
    assert exp_e.report["table_bytes"] == exp_f.report["table_bytes"]
    margin = max(exp_e.report["class_margin"], exp_f.report["class_margin"])
    for h in range(2):
        X, edge = _states(flt, h, seed=71 + h)
        got_f, got_e = fw_f.many(h, X), fw_e.many(h, X)
        for row, q in zip(got_e, X):
            status, u, k, h_next = int(row[0]), row[1], int(row[2]), int(row[3])
            if status == 0:
                assert exact.target(h, k, h_next).contains_points(modes.step(h, h_next, q[None, :], np.array([u])))[0]
        far = edge > 10 * margin
        same = np.all(got_e[:, [0, 2, 3]] == got_f[:, [0, 2, 3]], axis=1)
        assert same[far].sum() >= far.sum() - 2, (h, int(same[far].sum()), int(far.sum()))


@needs_cc
def test_double_precision_height_export_compiles_and_is_sound(tmp_path) -> None:
    result = height_result(TWO_YAML, "float")
    modes = modes_of(TWO_YAML)
    export_firmware(result, tmp_path, prefix="hopd", precision="double")
    fw = HeightFirmware(_compile_library(tmp_path, "hopd"), "hopd", ctypes.c_double)
    reached = 0
    for h in range(2):
        X, _ = _states(result, h, seed=81 + h)
        for q in X[:1500]:
            status, u, k, h_next = fw(h, q.tolist())
            if status == 0:
                assert result.target(h, k, h_next).contains_points(modes.step(h, h_next, q[None, :], np.array([u])))[0]
                reached += 1
    assert reached > 300


def test_an_apex_height_with_too_many_sets_is_refused_in_one_line() -> None:
    views = _views(_high())
    counts = [len(mv.steps) for mv in views]
    check_height_sets(_high(), views, limit=max(counts))
    with pytest.raises(FirmwareError, match=rf"^apex height 0.65 m of 'hurdle-high' has {counts[0]} sets to test .* more than the {counts[0] - 1} .* use a smaller K$"):
        check_height_sets(_high(), views, limit=counts[0] - 1)


#: The emulation harness calls <prefix>_control(q, u, steps); for an apex-height export this
#: shim (test code, not part of the export) makes it the controller of one apex height.
SHIM_H = """#ifndef NAVREACH_SHIM_H
#define NAVREACH_SHIM_H
#include "navreach_heights.h"
navreach_status navreach_control(const navreach_real q[NAVREACH_NX], navreach_real *u, int *steps);
#endif
"""
SHIM_C = """#include "navreach.h"
navreach_status navreach_control(const navreach_real q[NAVREACH_NX], navreach_real *u, int *steps)
{
    int next;
    navreach_status status = navreach_height_control(EMU_H, q, u, steps, &next);
    /* The next height rides in the steps' upper bits, so the harness prints it too. */
    if (status == NAVREACH_REACHABLE) {
        *steps += next << 16;
    }
    return status;
}
"""


@needs_cc
@pytest.mark.skipif(QEMU is None or ARM_CC is None, reason="no qemu-system-arm or arm-none-eabi-gcc (make firmware-emulate installs them)")
def test_height_export_runs_on_an_emulated_cortex_m4(high_export, tmp_path) -> None:
    # Each apex height of the export on QEMU's Cortex-M4F: status, steps, next height and u
    # bit-identical to the host build, which the tests above check against the sets.
    exp, fw, _ = high_export
    result = _high()
    per_height = 200
    for h in range(2):
        d = tmp_path / f"h{h}"
        d.mkdir()
        shutil.copy(exp.files[0], d / "navreach_heights.h")
        shutil.copy(exp.files[1], d / "navreach.c")
        (d / "navreach.h").write_text(SHIM_H)
        (d / "shim.c").write_text(SHIM_C)
        X, _ = _states(result, h, seed=61 + h)
        X = X[np.random.default_rng(61 + h).choice(len(X), size=per_height, replace=False)]
        got = _run_emulated(d, X, extra=(("shim.c", ["-std=c99", "-Wall", "-Wextra", "-Werror", f"-DEMU_H={h}"]),))
        assert len(got) == len(X)
        for q, (status, steps, u) in zip(X.tolist(), got):
            h_status, h_u, h_steps, h_next = fw(h, q)
            packed = h_steps + (h_next << 16) if h_status == 0 else h_steps
            assert (status, steps, np.float32(u).view(np.uint32)) == (h_status, packed, np.float32(h_u).view(np.uint32)), (h, q)
    print(f"hurdle-high: {per_height} states per apex height on the emulated Cortex-M4, bit-identical to the host build")


@needs_cc
def test_robust_height_export_keeps_every_disturbed_next_state_in_its_set(tmp_path) -> None:
    """Robust modes: the target is E^(h')_{k-1} = C^(h')_{k-1} (-) W, so the next apex with
    the apex error at any corner of W lies in C^(h')_{k-1} (the map from its formula)."""
    from test_heights_robust import HALF_WIDTH, ROBUST_TWO_YAML, robust_result

    result = robust_result(ROBUST_TWO_YAML, "float")
    modes = modes_of(ROBUST_TWO_YAML)
    exp = export_firmware(result, tmp_path)
    assert exp.report["robust"] is True
    # Each apex height's embedded header says what its sets are: robust, with W.
    source = exp.files[1].read_text()
    for h, y in enumerate(result.heights):
        assert f" * Sets: apex height {y:g} m (h = {h} of 2), its R^(h)_k, split by next height and target piece; robust (C_k: " in source
        assert f"#define NAVREACH_H{h}_ROBUST 1" in source
    assert "nominal" not in source
    fw = HeightFirmware(_compile_library(tmp_path))
    corners = np.array([[sx, sy] for sx in (-1, 1) for sy in (-1, 1)]) * HALF_WIDTH
    reached = 0
    for h in range(2):
        X, _ = _states(result, h, seed=91 + h)
        got = fw.many(h, X[:2000])
        for q, (status, u, k, h_next) in zip(X, got.tolist()):
            if status != 0:
                continue
            Y = modes.step(h, int(h_next), q[None, :], np.array([u]))[0] + corners
            assert result.modes[int(h_next)].R[int(k) - 1].contains_points(Y).all(), (h, q, k, h_next, u)
            reached += 1
    assert reached > 500
