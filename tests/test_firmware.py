"""The C export: compiled with the host compiler, called through ctypes, compared with query.

Every bundled scenario is exported, compiled with ``-std=c99 -Wall -Wextra -Werror
-pedantic`` and called on random states in D and states near the boundaries of every piece.
The firmware must agree with :func:`navreach.control.classify_states` on every state farther
than its documented margin from a boundary, every control it returns for a REACHABLE state
must map the state into the target ``result.targets[k-1]`` under the exact map, and its
control must keep a margin within the documented ``choice_tol`` of
:func:`navreach.control.robust_control`'s (the distance to the boundary of the union), with
the same u wherever query's maximizer is well separated.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from conftest import cached_bundled
from navreach import compute_reach, load_scenario
from navreach.control import boundary_distance, choose_control, classify_states, control_relation
from navreach.firmware import export_firmware
from navreach.firmware.emulation import read_emulation, write_emulation
from navreach.scenario import parse_scenario

from texts import SLIDER_YAML

#: Courses are left out: the firmware does not export them yet (test_course.py checks that).
SCENARIOS = [p for p in sorted((Path(__file__).resolve().parent.parent / "scenarios").glob("*.yaml")) if load_scenario(p).course is None and load_scenario(p).heights is None]
NAMES = [p.stem for p in SCENARIOS]
#: The paper's scenarios (Figures 1 and 6): the issue's hard budget applies to them.
PAPER = ["gap", "ledge", "hurdle", "reversal"]
#: The other bundled scenarios take the union search; docs/firmware.md gives their estimates
#: (about 0.5 ms and 4 ms).  These bounds catch a regression of the cycle model or tables.
UNION_BUDGET_US = {"double_integrator": 1000.0, "gap-robust": 8000.0}
CC = shutil.which("gcc") or shutil.which("cc")
ARM_CC = shutil.which("arm-none-eabi-gcc")
QEMU = shutil.which("qemu-system-arm")
ARM_FLAGS = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]
#: States per scenario run on the emulated Cortex-M4.
N_EMULATED = 400
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
STATUS = {0: "reachable", 1: "goal", 2: "obstacle", 3: "lost", 4: "outside", 5: "bad_input"}
N_RANDOM, N_NEAR = 6000, 4000
#: States per scenario whose control is compared with robust_control (each costs a query).
N_CHOICE = 250
#: Where query's maximizer is this well separated (in u), the firmware's u must be within it.
U_SEPARATION = 1e-3

needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (gcc or cc) on PATH")

_RESULTS: dict = {}


def result_of(name: str):
    if name not in _RESULTS:
        _RESULTS[name] = compute_reach(load_scenario(next(p for p in SCENARIOS if p.stem == name)), "float")
    return _RESULTS[name]


def _compile_library(directory: Path, prefix: str = "navreach", extra: tuple[str, ...] = ()) -> Path:
    lib = directory / f"lib{prefix}.so"
    cmd = [CC, *FLAGS, *extra, "-O2", "-shared", "-fPIC", str(directory / f"{prefix}.c"), "-o", str(lib)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    return lib


class Firmware:
    """The compiled export of one scenario, called through ctypes."""

    def __init__(self, lib: Path, real=ctypes.c_float, prefix: str = "navreach") -> None:
        self.dll = ctypes.CDLL(str(lib))
        self.fn = getattr(self.dll, f"{prefix}_control")
        self.real = real
        self.fn.restype = ctypes.c_int
        self.fn.argtypes = [ctypes.POINTER(real), ctypes.POINTER(real), ctypes.POINTER(ctypes.c_int)]

    def __call__(self, q) -> tuple[int, float, int]:
        arr = (self.real * 2)(*q)
        u = self.real(123.0)
        steps = ctypes.c_int(99)
        status = self.fn(arr, ctypes.byref(u), ctypes.byref(steps))
        return status, u.value, steps.value


def _pieces(result):
    pb = result.problem
    out = [pb.domain] + list(pb.goal.pieces) + list(pb.obstacle.pieces)
    for Rk in result.R[1:]:
        out.extend(Rk.pieces)
    return out


def _edge_distance(result, X: np.ndarray) -> np.ndarray:
    """Distance of each state to the boundary of the nearest piece of D, G, O or any R_k."""
    best = np.full(len(X), np.inf)
    for p in _pieces(result):
        V = p.vertices.astype(np.float64)
        A, B = V, np.roll(V, -1, axis=0)
        E = B - A
        ee = np.maximum(np.einsum("ij,ij->i", E, E), 1e-300)
        R = X[:, None, :] - A[None]
        t = np.clip(np.einsum("pij,ij->pi", R, E) / ee, 0, 1)
        D = R - t[..., None] * E[None]
        best = np.minimum(best, np.sqrt(np.einsum("pij,pij->pi", D, D)).min(axis=1))
    return best


def _states(result, seed: int) -> np.ndarray:
    """Random states in (slightly beyond) D's box and states near every piece's edges."""
    rng = np.random.default_rng(seed)
    lo, hi = (np.asarray(v, dtype=np.float64) for v in result.problem.domain.box)
    pad = 0.05 * (hi - lo)
    X = rng.uniform(lo - pad, hi + pad, size=(N_RANDOM, 2))
    near = []
    pieces = _pieces(result)
    for _ in range(N_NEAR):
        V = pieces[rng.integers(len(pieces))].vertices.astype(np.float64)
        i = rng.integers(len(V))
        t = rng.uniform()
        p = V[i] + t * (V[(i + 1) % len(V)] - V[i])
        near.append(p + rng.normal(size=2) * 10.0 ** rng.uniform(-7, -2))
    return np.vstack([X, np.array(near)]).astype(np.float32).astype(np.float64)


def _python_regions(result, X: np.ndarray) -> tuple[list[str], np.ndarray]:
    """What ``navreach query`` decides for many states: :func:`classify_states`."""
    classes = classify_states(result, X)
    return list(classes.regions), classes.steps


def _map(result):
    system = result.problem.system
    return tuple(m.astype(np.float64) for m in (system.A, system.B, system.c))


def _assert_sound(result, X: np.ndarray, status: np.ndarray, us: np.ndarray, steps: np.ndarray) -> int:
    """Every REACHABLE control maps its state into targets[k-1] under the exact map."""
    A, B, c = _map(result)
    Uv = result.problem.controls.vertices.astype(np.float64)[:, 0]
    reach = np.flatnonzero(status == 0)
    assert np.all((us[reach] >= Uv.min()) & (us[reach] <= Uv.max()))
    Y = X[reach] @ A.T + us[reach, None] * B[:, 0][None, :] + c
    for k in np.unique(steps[reach]):
        sel = steps[reach] == k
        assert result.targets[k - 1].contains_points(Y[sel]).all(), f"an unsound control at k={k}"
    return len(reach)


def _margin(result, k: int, q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Query's margin of each control u for state q: the signed distance of f(q, u) to the
    boundary of the union targets[k-1] in z = q / metric."""
    A, B, c = _map(result)
    Y = (A @ q + c)[None, :] + np.asarray(u, dtype=np.float64)[:, None] * B[:, 0][None, :]
    return boundary_distance(result, k - 1, Y)


def _check_choice(result, report: dict, q: np.ndarray, k: int, u_fw: float) -> bool:
    """The firmware's u against robust_control's for one reachable state.

    Its margin must be within the documented ``choice_tol`` of query's (and not above it,
    query's being the maximum).  Where query's maximizer is well separated -- the margin
    stays below ``m* - choice_tol`` for every u farther than U_SEPARATION from it, checked
    on a grid with the margin's Lipschitz constant covering the gaps -- the firmware's u
    must be that close to query's.  Returns whether the maximizer was well separated.
    """
    choice = choose_control(result, q.tolist(), k, control_relation(result, q.tolist(), k)[1])
    tol = report["choice_tol"]
    got = float(_margin(result, k, q, [u_fw])[0])
    assert got >= choice.margin - tol, (q.tolist(), k, u_fw, choice.u, got, choice.margin)
    assert got <= choice.margin + 1e-9, (q.tolist(), k, u_fw, choice.u, got, choice.margin)
    Uv = result.problem.controls.vertices.astype(np.float64)[:, 0]
    grid = np.linspace(Uv.min(), Uv.max(), 4001)
    _, B, _ = _map(result)
    lipschitz = float(np.linalg.norm(B[:, 0] / np.asarray(result.scenario.metric, dtype=np.float64)))
    slack = lipschitz * (grid[1] - grid[0]) / 2
    far = np.abs(grid - choice.u) >= U_SEPARATION
    sides = [v for v in (choice.u - U_SEPARATION, choice.u + U_SEPARATION) if Uv.min() <= v <= Uv.max()]
    separated = bool(np.all(_margin(result, k, q, grid[far]) < choice.margin - tol - slack))
    separated &= bool(np.all(_margin(result, k, q, sides) < choice.margin - tol)) if sides else True
    if separated:
        assert abs(u_fw - choice.u) < U_SEPARATION, (q.tolist(), k, u_fw, choice.u)
    return separated


@pytest.fixture(scope="module")
def exports(tmp_path_factory) -> dict:
    if CC is None:
        pytest.skip("no C compiler (gcc or cc) on PATH")
    out = {}
    for name in NAMES:
        d = tmp_path_factory.mktemp(name)
        exp = export_firmware(result_of(name), d)
        out[name] = (exp, Firmware(_compile_library(d)))
    return out


@needs_cc
@pytest.mark.parametrize("name", NAMES)
def test_firmware_agrees_with_query_and_is_sound(name, exports) -> None:
    result = result_of(name)
    exp, fw = exports[name]
    X = _states(result, seed=NAMES.index(name))
    assert len(X) >= 10_000
    calls = [fw(q) for q in X.tolist()]
    status = np.array([c[0] for c in calls])
    us = np.array([c[1] for c in calls])
    fsteps = np.array([c[2] for c in calls])
    regions, psteps = _python_regions(result, X)

    # Soundness, on every state: a REACHABLE u maps q into targets[k-1] under the exact map.
    assert _assert_sound(result, X, status, us, fsteps) > 500
    # Every other status returns the control of U closest to 0.
    Uv = result.problem.controls.vertices.astype(np.float64)[:, 0]
    rest = min(max(0.0, Uv.min()), Uv.max())
    assert np.all(np.abs(us[status != 0] - rest) <= 1e-7)

    # Agreement on every state farther than the documented margin from a piece boundary.
    margin = exp.report["class_margin"]
    far = _edge_distance(result, X) > margin
    assert far.mean() > 0.5
    fw_region = np.array([STATUS[s] for s in status], dtype=object)
    mismatch = np.flatnonzero(far & ((fw_region != np.array(regions, dtype=object)) | (fsteps != psteps)))
    for i in mismatch:
        # The only other documented difference: a reachable state whose best margin is
        # below the control margin (LOST).
        assert regions[i] == "reachable" and fw_region[i] == "lost", (X[i], regions[i], fw_region[i])
        k = int(psteps[i])
        choice = choose_control(result, X[i].tolist(), k, control_relation(result, X[i].tolist(), k)[1])
        assert choice.margin <= exp.report["control_margin"], (X[i], choice.margin)

    # The choice of u: query's rule (the distance to the boundary of the union target).
    agree = np.flatnonzero(far & (status == 0) & (fsteps == psteps))
    rng = np.random.default_rng(7)
    separated = [_check_choice(result, exp.report, X[i], int(fsteps[i]), float(us[i])) for i in rng.choice(agree, size=min(N_CHOICE, len(agree)), replace=False)]
    assert np.mean(separated) > 0.5, "too few states with a well-separated maximizer to compare u"


@needs_cc
@pytest.mark.parametrize("name", NAMES)
def test_firmware_budget_on_the_bundled_scenario(name, exports) -> None:
    r = exports[name][0].report
    if name in PAPER:
        assert r["table_bytes"] <= 32 * 1024
        assert r["worst_microseconds"] <= 50.0, r
        assert r["union_targets"] == [], "every nominal hopper target is one convex piece"
    else:
        # The double integrator and the robust gap: targets of several pieces, the union
        # search, outside the paper's budget (docs/firmware.md gives their numbers).
        assert r["union_targets"]
        assert r["worst_microseconds"] <= UNION_BUDGET_US.get(name, 0.0), r


#: q+ = q + (u, 0), a box goal: along y = 0 the margin min(x - 2, 4 - x, 0.5) is flat for
#: x in [2.5, 3.5], so query's tie rule decides: the maximizer closest to 0.
PLATEAU_YAML = """\
kind: affine
name: plateau
system: {A: [[1, 0], [0, 1]], B: [[1], [0]], c: [0, 0]}
controls: {lower: [-1], upper: [1]}
domain: {lower: [-1, -2], upper: [5, 2]}
goal:
  - {lower: [2, -0.5], upper: [4, 0.5]}
max_steps: 2
"""

#: The same with a stem on top (a T): a union of two pieces whose shared edge is not
#: boundary; along y = 0 the margin is the same plateau, and along y = 0.9 (in the stem) it
#: has one sharp peak at x = 3.
T_YAML = PLATEAU_YAML.replace("name: plateau", "name: tee").replace(
    "  - {lower: [2, -0.5], upper: [4, 0.5]}\n", "  - {lower: [2, -0.5], upper: [4, 0.5]}\n  - {lower: [2.8, 0.5], upper: [3.2, 1.5]}\n"
)


@needs_cc
@pytest.mark.parametrize("text, union", [(PLATEAU_YAML, False), (T_YAML, True)], ids=["one-piece", "two-pieces"])
def test_ties_go_to_the_maximizer_closest_to_zero(tmp_path, text, union) -> None:
    result = compute_reach(parse_scenario(text), "float")
    exp = export_firmware(result, tmp_path)
    assert (0 in exp.report["union_targets"]) == union
    fw = Firmware(_compile_library(tmp_path))
    cases = [((1.8, 0.0), 0.7), ((4.3, 0.0), -0.8), ((1.3, 0.2), 1.0)]
    if union:
        cases.append(((2.6, 0.9), 0.4))  # the stem's peak, not a plateau
    for q, expected in cases:
        status, u, steps = fw(q)
        assert (status, steps) == (0, 1), q
        choice = choose_control(result, list(q), 1, control_relation(result, list(q), 1)[1])
        assert choice.u == pytest.approx(expected, abs=1e-9)
        assert u == pytest.approx(expected, abs=1e-6), (q, u, expected)


@needs_cc
def test_union_goal_with_touching_pieces(tmp_path) -> None:
    # The slider of the query tests: a union goal whose pieces touch, so that relations
    # are joined from two pieces and the union's boundary is not the pieces' edges.
    result = compute_reach(parse_scenario(SLIDER_YAML), "float")
    exp = export_firmware(result, tmp_path)
    assert 0 in exp.report["union_targets"]
    fw = Firmware(_compile_library(tmp_path))
    X = _states(result, seed=5)[:3000]
    calls = [fw(q) for q in X.tolist()]
    status = np.array([c[0] for c in calls])
    us = np.array([c[1] for c in calls])
    steps = np.array([c[2] for c in calls])
    assert _assert_sound(result, X, status, us, steps) > 200
    _, psteps = _python_regions(result, X)
    far = _edge_distance(result, X) > exp.report["class_margin"]
    reach = np.flatnonzero(far & (status == 0) & (steps == psteps))
    for i in reach[:150]:
        _check_choice(result, exp.report, X[i], int(steps[i]), float(us[i]))


@needs_cc
def test_fallback_when_the_search_is_cut_short(tmp_path) -> None:
    # With one pass the concave search evaluates only u = rest; where rest leaves the
    # target its margin is negative and the fallback must give the end of the relation
    # interval nearest to rest (sound), never LOST while the relation is wider than
    # rounding, and never an unsound control.
    result = result_of("gap")
    full = export_firmware(result, tmp_path / "full")
    export_firmware(result, tmp_path / "cut")
    src = (tmp_path / "cut" / "navreach.c").read_text()
    src, n = re.subn(r"#define NAVREACH_MAX_ITER \d+", "#define NAVREACH_MAX_ITER 1", src)
    assert n == 1
    (tmp_path / "cut" / "navreach.c").write_text(src)
    fw_full = Firmware(_compile_library(tmp_path / "full"))
    fw_cut = Firmware(_compile_library(tmp_path / "cut"))
    X = _states(result, seed=21)
    a = np.array([fw_full(q) for q in X.tolist()])
    b = np.array([fw_cut(q) for q in X.tolist()])
    steps = b[:, 2].astype(int)
    _assert_sound(result, X, b[:, 0], b[:, 1], steps)
    # The same statuses, except for states whose best margin is within rounding.
    for i in np.flatnonzero(a[:, 0] != b[:, 0]):
        assert a[i, 0] == 0 and b[i, 0] == 3, (X[i], a[i], b[i])
        k = int(a[i, 2])
        choice = choose_control(result, X[i].tolist(), k, control_relation(result, X[i].tolist(), k)[1])
        assert choice.margin <= full.report["control_margin"]
    # The fallback ran: many controls sit at the end of their relation (margin ~ 0).
    ends = 0
    for i in np.flatnonzero((b[:, 0] == 0) & (b[:, 1] != 0.0))[:400]:
        k = int(b[i, 2])
        ends += float(_margin(result, k, X[i], [b[i, 1]])[0]) < 1e-4
    assert ends > 50


@needs_cc
def test_bad_inputs_give_their_statuses(exports) -> None:
    fw = exports["gap"][1]
    nan, inf = float("nan"), float("inf")
    assert fw((nan, 0.0))[0] == 5 and fw((0.0, nan))[0] == 5
    assert fw((inf, 0.0))[0] == 5 and fw((0.0, -inf))[0] == 5
    assert fw((3.4e38, 0.0))[:3:2] == (4, -1)
    assert fw((-1e30, 1e30))[0] == 4 and fw((0.0, 1e6))[0] == 4
    f = fw.fn
    u = ctypes.c_float(5.0)
    steps = ctypes.c_int(7)
    q = (ctypes.c_float * 2)(0.0, 0.3)
    assert f(None, ctypes.byref(u), ctypes.byref(steps)) == 5 and steps.value == -1 and u.value == 0.0
    assert f(q, None, ctypes.byref(steps)) == 5
    assert f(q, ctypes.byref(u), None) == 5
    assert f(None, None, None) == 5


@needs_cc
@pytest.mark.parametrize("name", ["gap", "double_integrator"])
def test_export_is_reproducible(tmp_path, name) -> None:
    result = result_of(name)
    first = export_firmware(result, tmp_path / "a")
    second = export_firmware(compute_reach(load_scenario(next(p for p in SCENARIOS if p.stem == name)), "float"), tmp_path / "b")
    for a, b in zip(first.files, second.files):
        assert a.read_bytes() == b.read_bytes()
    header = first.files[0].read_text()
    assert result.scenario.sha256 in header and f"K = {len(result.R) - 1}" in header
    assert "#ifndef NAVREACH_H" in header and 'extern "C"' in header
    source = first.files[1].read_text()
    # No mutable global state: every object at file scope is a static const table.
    for line in source.splitlines():
        if re.match(r"^(static\s+)?(const\s+)?(float|double|int|unsigned)\b[^(]*[=;]\s*(\{)?$", line):
            assert line.startswith("static const "), line
    assert ("navreach_union" in source) == (name == "double_integrator")


@needs_cc
def test_export_runs_clean_under_sanitizers(tmp_path) -> None:
    export_firmware(result_of("double_integrator"), tmp_path, prefix="di")
    driver = tmp_path / "main.c"
    driver.write_text(
        '#include <stdio.h>\n#include "di.h"\n'
        "int main(void) {\n"
        "    int i, j, steps, n[6] = {0, 0, 0, 0, 0, 0};\n"
        "    float u, q[2];\n"
        "    for (i = 0; i < 300; ++i) for (j = 0; j < 300; ++j) {\n"
        "        q[0] = -12.0f + 24.0f * (float)i / 299.0f; q[1] = -6.0f + 12.0f * (float)j / 299.0f;\n"
        "        n[di_control(q, &u, &steps)]++;\n"
        "    }\n"
        "    q[0] = 1e38f; q[1] = -1e38f; n[di_control(q, &u, &steps)]++;\n"
        "    n[di_control(NULL, &u, &steps)]++;\n"
        '    printf("%d %d %d %d %d %d\\n", n[0], n[1], n[2], n[3], n[4], n[5]);\n'
        "    return 0;\n}\n"
    )
    exe = tmp_path / "run"
    cmd = [CC, *FLAGS, "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g", str(tmp_path / "di.c"), str(driver), "-o", str(exe)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0 and "sanitize" in done.stderr and "cannot find" in done.stderr:
        pytest.skip(f"sanitizer runtime missing: {done.stderr.strip()}")
    assert done.returncode == 0, done.stderr
    ran = subprocess.run([str(exe)], capture_output=True, text=True, check=False)
    assert ran.returncode == 0 and "runtime error" not in ran.stderr, ran.stderr
    counts = [int(v) for v in ran.stdout.split()]
    assert counts[0] > 0 and counts[4] > 0 and counts[5] == 1


@needs_cc
@pytest.mark.parametrize("name", ["gap", "double_integrator"])
def test_double_precision_export_compiles_and_agrees(tmp_path, name) -> None:
    result = result_of(name)
    exp = export_firmware(result, tmp_path, prefix="fwd", precision="double")
    assert "typedef double fwd_real;" in exp.files[0].read_text()
    fw = Firmware(_compile_library(tmp_path, "fwd"), ctypes.c_double, "fwd")
    X = _states(result, seed=11)[:2000]
    regions, psteps = _python_regions(result, X)
    far = _edge_distance(result, X) > exp.report["class_margin"]
    calls = [fw(q) for q in X.tolist()]
    for (status, _, s), region, steps, ok in zip(calls, regions, psteps, far):
        if ok and region != "reachable":
            assert (STATUS[status], s) == (region, steps)
    status = np.array([c[0] for c in calls])
    _assert_sound(result, X, status, np.array([c[1] for c in calls]), np.array([c[2] for c in calls]))
    reach = np.flatnonzero(far & (status == 0))
    for i in reach[:40]:
        _check_choice(result, exp.report, X[i], int(calls[i][2]), float(calls[i][1]))


def test_cli_export_firmware(tmp_path) -> None:
    from navreach.cli import app
    from navreach.store import write_result

    h5 = tmp_path / "gap.h5"
    write_result(result_of("gap"), h5)
    runner = CliRunner()
    done = runner.invoke(app, ["export-firmware", str(h5), "-o", str(tmp_path / "fw")])
    assert done.exit_code == 0, done.output
    assert "bytes of tables" in done.output and "us at 72 MHz" in done.output
    report = json.loads((tmp_path / "fw" / "navreach_report.json").read_text())
    assert report["K"] == 20 and report["table_bytes"] > 0
    done = runner.invoke(app, ["export-firmware", str(h5), "-o", str(tmp_path / "fw2"), "--prefix", "Bad-Name"])
    assert done.exit_code == 1 and "prefix" in done.output
    done = runner.invoke(app, ["export-firmware", str(tmp_path / "missing.h5"), "-o", str(tmp_path / "fw3")])
    assert done.exit_code == 1


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="no arm-none-eabi-gcc (make firmware-check installs it)")
@pytest.mark.parametrize("name", ["hurdle", "double_integrator"])
def test_export_cross_compiles_for_cortex_m4(tmp_path, name) -> None:
    export_firmware(result_of(name), tmp_path)
    flags = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", *FLAGS, "-Os"]
    done = subprocess.run(["arm-none-eabi-gcc", *flags, "-c", str(tmp_path / "navreach.c"), "-o", str(tmp_path / "navreach.o")], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr


def _run_emulated(directory: Path, states: np.ndarray, extra: tuple[tuple[str, list[str]], ...] = ()) -> list[tuple[int, int, float]]:
    """Build the export in *directory* with the emulation harness (and the *extra* sources
    with their flags) and run it in QEMU."""
    write_emulation(directory, states)
    objects = []
    for src, flags in (("navreach.c", FLAGS), ("emu_main.c", ["-std=c99", "-Wall", "-Wextra", "-Werror"]), ("emu_startup.c", ["-std=c99", "-Wall", "-Wextra", "-Werror"]), *extra):
        obj = directory / (src[:-2] + ".o")
        cmd = [ARM_CC, *ARM_FLAGS, *flags, "-O2", "-ffreestanding", "-fno-tree-loop-distribute-patterns", "-c", str(directory / src), "-o", str(obj)]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stderr
        objects.append(str(obj))
    elf = directory / "emu.elf"
    done = subprocess.run([ARM_CC, *ARM_FLAGS, "-nostdlib", "-T", str(directory / "emu_link.ld"), *objects, "-lgcc", "-o", str(elf)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    ran = subprocess.run([QEMU, "-M", "mps2-an386", "-nographic", "-semihosting", "-kernel", str(elf)], capture_output=True, text=True, timeout=300, check=False)
    return read_emulation(ran.stdout + ran.stderr)


@needs_cc
@pytest.mark.skipif(QEMU is None or ARM_CC is None, reason="no qemu-system-arm or arm-none-eabi-gcc (make firmware-emulate installs them)")
@pytest.mark.parametrize("name", NAMES)
def test_export_runs_on_an_emulated_cortex_m4(name, exports, tmp_path) -> None:
    # The export of every bundled scenario on QEMU's Cortex-M4F (mps2-an386): on a fixed
    # list of states its status, steps and u must be bit-identical to the host build (both
    # IEEE single precision, no contraction in ISO C mode), which the other tests compare
    # with navreach query; the states far from every boundary are compared here too.
    exp, fw = exports[name]
    for f in exp.files[:2]:
        shutil.copy(f, tmp_path / f.name)
    result = result_of(name)
    X = _states(result, seed=31)
    X = X[np.random.default_rng(31).choice(len(X), size=N_EMULATED, replace=False)]
    got = _run_emulated(tmp_path, X)
    assert len(got) == len(X)
    host = [fw(q) for q in X.tolist()]

    def bits(u: float) -> int:
        return int(np.array([u], dtype=np.float32).view(np.uint32)[0])

    for q, (status, steps, u), (h_status, h_u, h_steps) in zip(X.tolist(), got, host):
        assert (status, steps, bits(u)) == (h_status, h_steps, bits(h_u)), (q, (status, steps, u), (h_status, h_steps, h_u))
    regions, psteps = _python_regions(result, X)
    far = _edge_distance(result, X) > exp.report["class_margin"]
    same = sum(1 for (status, steps, _), region, k, ok in zip(got, regions, psteps, far) if ok and (STATUS[status], steps) == (region, k))
    assert same >= far.sum() - 2, (same, int(far.sum()))  # LOST within the control margin aside
    print(f"{name}: {len(X)} states on the emulated Cortex-M4, status, steps and u bit-identical to the host build; "
          f"{same} of the {int(far.sum())} far from every boundary agree with navreach query")


#: The harness's text depends only on the templates and the states' bit patterns, so its
#: bytes are fixed (an export's numbers also depend on the platform's floating-point
#: libraries; test_export_is_reproducible compares two exports instead).  A change to an
#: emu_* template changes these on purpose.
EMU_STATES = [[0.0, 0.3], [-1.5, 2.25], [1e-7, -0.1]]
EMU_SHA256 = {
    "navreach": {
        "emu_main.c": "1aaa3b6acbfecfd9966055b646a0ae80607733680018e8058bc93264103f8e44",
        "emu_startup.c": "37a578cfab96f064f18c639047f4224ffc8a81aaca436fa8ca50420d00b15d22",
        "emu_link.ld": "096b38bc7b67eb74f2060ae3ca210bfaecc2fdf3e4004a0d3bc9e914a37f29c4",
    },
    "hop_ctl": {
        "emu_main.c": "2d2f47ef4fb20c7cbee0e392b3a8b719d5cd8fa18d2d9bc0491cc2937b3437e1",
        "emu_startup.c": "cbea2060ae886bab9a607c53af6581a53e0b1d742b5efa651076735e788593e2",
        "emu_link.ld": "75843ae662391571975914101167da3b9c26a7b276946f0a4575bc3fd57c59df",
    },
}


@pytest.mark.parametrize("prefix", sorted(EMU_SHA256))
def test_emulation_harness_bytes_are_fixed(tmp_path, prefix) -> None:
    files = write_emulation(tmp_path, EMU_STATES, prefix=prefix)
    assert {f.name: hashlib.sha256(f.read_bytes()).hexdigest() for f in files} == EMU_SHA256[prefix]


def test_emulation_output_is_parsed_and_bad_input_refused(tmp_path) -> None:
    from navreach.errors import FirmwareError

    text = "qemu: a line of its own\n00000000 00000002 3f800000\n00000003 ffffffff 00000000\nend\nafter\n"
    assert read_emulation(text) == [(0, 2, 1.0), (3, -1, 0.0)]
    with pytest.raises(FirmwareError, match="no end line"):
        read_emulation("00000000 00000002 3f800000\n")
    for states in ([], [[0.0, float("nan")]]):
        with pytest.raises(FirmwareError, match="at least one state"):
            write_emulation(tmp_path, states)


@needs_cc
def test_header_and_report_say_whether_the_sets_are_robust(exports) -> None:
    robust = [n for n in NAMES if result_of(n).robust]
    assert robust, "a robust scenario is bundled"
    for name in NAMES:
        exp, _ = exports[name]
        header, report = exp.files[0].read_text(), exp.report
        if name in robust:
            assert "#define NAVREACH_ROBUST 1" in header
            assert " * Sets: robust (C_k: done within k strides for every w in W; W has 4 vertices, box x in [-0.01, 0.01], xdot in [-0.01, 0.01])." in header
            assert report["robust"] is True
            assert report["disturbance_vertices"] == [[-0.01, -0.01], [-0.01, 0.01], [0.01, -0.01], [0.01, 0.01]]
        else:
            assert "#define NAVREACH_ROBUST 0" in header and " * Sets: nominal" in header
            assert report["robust"] is False and report["disturbance_vertices"] is None


#: Names that try to leave a C comment, splice a line, open a trigraph or a string, or define
#: code: none of them may change what the export defines.
HOSTILE_NAMES = [
    "x */ int INJECTED(void){return system(0);} /*",
    "a\nint INJECTED2(void) { return 1; }\n/*",
    "splice \\\nint INJECTED3;",
    "trigraph ??/\nint INJECTED4;",
    "/* nested",
    '"quote\' ?? ??= ??) \x01\x7f é ☃',
    "*/*/*/",
]


def _hostile_slider(name: str):
    """The slider with *name* in its name, state names and units.  Set after validation,
    which refuses control characters: a crafted result file can carry them all the same."""
    import dataclasses

    scenario = parse_scenario(SLIDER_YAML, "hostile.yaml")
    return dataclasses.replace(scenario, name=name, state_names=(name + " p", "*/ v"), units=(name, "m/s */ int INJECTED5;"))


@needs_cc
@pytest.mark.parametrize("name", HOSTILE_NAMES)
def test_hostile_scenario_text_defines_nothing_in_the_c(tmp_path, name) -> None:
    scenario = _hostile_slider(name)
    exp = export_firmware(compute_reach(scenario, "float"), tmp_path)
    header, source = (f.read_text(encoding="ascii") for f in exp.files[:2])
    assert "??" not in header + source
    obj = tmp_path / "navreach.o"
    done = subprocess.run([CC, *FLAGS, "-c", str(exp.files[1]), "-o", str(obj)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    nm = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout.split("\n")
    symbols = [line.split() for line in nm if line.strip()]
    defined = {s[-1] for s in symbols if len(s) == 3}
    undefined = {s[-1] for s in symbols if len(s) == 2}
    # Exactly one external function, no calls out (no libc, no libm), every name prefixed.
    assert {s[-1] for s in symbols if len(s) == 3 and s[1] == "T"} == {"navreach_control"}
    assert undefined == set()
    assert all(sym.startswith("navreach_") or sym.startswith(".") for sym in defined), defined


def test_comment_text_keeps_comments_closed() -> None:
    from navreach.firmware.ctext import comment_text

    for name in HOSTILE_NAMES:
        text = comment_text(name)
        assert "*/" not in text and "/*" not in text and "??" not in text and "\\" not in text
        assert all(0x20 <= ord(c) <= 0x7E for c in text)
    assert comment_text("gap: leap 0.3 m, x [m], xdot [m/s]") == "gap: leap 0.3 m, x [m], xdot [m/s]"


@pytest.mark.parametrize("prefix", ["_", "__x", "x_", "a__b", "Bad", "9x", "x-y", "", "é", "a" * 24, "x\n"])
def test_prefix_must_make_safe_identifiers(prefix) -> None:
    from navreach.errors import FirmwareError
    from navreach.firmware.ctext import check_prefix

    with pytest.raises(FirmwareError, match="prefix"):
        check_prefix(prefix)


def test_prefix_accepts_plain_names_and_refuses_header_names() -> None:
    from navreach.errors import FirmwareError
    from navreach.firmware.ctext import check_prefix
    from navreach.firmware.template import C_NAMES

    for prefix in ("navreach", "hop2", "my_robot", "a" * 23):
        assert check_prefix(prefix, C_NAMES) == prefix
    assert "control" in C_NAMES and "H" in C_NAMES
    with pytest.raises(FirmwareError, match="FLT_MAX"):
        check_prefix("flt", ("MAX",))
    with pytest.raises(FirmwareError, match="int8_t"):
        check_prefix("int8", ("t",))


def test_a_literal_beyond_the_precision_is_refused() -> None:
    from navreach.errors import FirmwareError
    from navreach.firmware.render import _lit

    assert _lit(1.5, "float") == "1.50000000e+00f"
    with pytest.raises(FirmwareError, match="beyond the range of float"):
        _lit(1e39, "float")
    assert float(_lit(1e39, "double")) == 1e39


# --------------------------------------------------------------------------------------
# Obstacle courses: navreach_course_control(stage, q, u, steps, next_stage)

#: The bundled obstacle courses made for the export; the three-stage one has the issue's
#: budgets.  (scan-course, found in a scan, has many pieces: tested on its own below.)
COURSES = ["course-gap-hurdle", "course-three"]
COURSE_BUDGET_BYTES, COURSE_BUDGET_US = 128 * 1024, 50.0
#: States per stage of a course export checked against the sets.
N_COURSE_RANDOM, N_COURSE_NEAR = 3000, 2000


def course_of(name: str):
    return cached_bundled(name, "float")


class CourseFirmware:
    """The compiled export of a course, called through ctypes."""

    def __init__(self, lib: Path, prefix: str = "navreach") -> None:
        self.dll = ctypes.CDLL(str(lib))
        self.fn = getattr(self.dll, f"{prefix}_course_control")
        self.fn.restype = ctypes.c_int
        self.fn.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_float), ctypes.POINTER(ctypes.c_float), ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int)]

    def __call__(self, stage: int, q) -> tuple[int, float, int, int]:
        arr = (ctypes.c_float * 2)(*q)
        u, steps, nxt = ctypes.c_float(123.0), ctypes.c_int(99), ctypes.c_int(99)
        status = self.fn(stage, arr, ctypes.byref(u), ctypes.byref(steps), ctypes.byref(nxt))
        return status, u.value, steps.value, nxt.value


@pytest.fixture(scope="module")
def course_exports(tmp_path_factory) -> dict:
    if CC is None:
        pytest.skip("no C compiler (gcc or cc) on PATH")
    out = {}
    for name in COURSES:
        d = tmp_path_factory.mktemp(name)
        exp = export_firmware(course_of(name), d)
        out[name] = (exp, CourseFirmware(_compile_library(d)), d)
    return out


def _stage_pieces(course, s: int) -> list:
    """Every piece the firmware of stage s tests: D, the stage's goal, A_s, and the pieces
    of every R^(s)_k split by target piece (:func:`navreach.firmware.course.stage_views`)."""
    from navreach.firmware.course import stage_views

    key = ("stage views", id(course))
    if key not in _RESULTS:
        _RESULTS[key] = (course, stage_views(course))
    view = _RESULTS[key][1][s].view
    return [course.problem.domain, *view.problem.goal.pieces, *view.problem.obstacle.pieces, *(p for R in view.R[1:] for p in R.pieces)]


def _course_states(course, s: int, seed: int, n_random: int = N_COURSE_RANDOM, n_near: int = N_COURSE_NEAR) -> tuple[np.ndarray, np.ndarray]:
    """Random states of D's box (a little beyond) and states near the stage's piece edges,
    in float32, with each one's distance to the nearest piece edge."""
    rng = np.random.default_rng(seed)
    lo, hi = (np.asarray(v, dtype=np.float64) for v in course.problem.domain.box)
    pad = 0.05 * (hi - lo)
    pieces = _stage_pieces(course, s)
    near = []
    for _ in range(n_near):
        V = pieces[rng.integers(len(pieces))].vertices.astype(np.float64)
        i = rng.integers(len(V))
        p = V[i] + rng.uniform() * (V[(i + 1) % len(V)] - V[i])
        near.append(p + rng.normal(size=2) * 10.0 ** rng.uniform(-7, -2))
    X = np.vstack([rng.uniform(lo - pad, hi + pad, size=(n_random, 2)), *near]).astype(np.float32).astype(np.float64)
    best = np.full(len(X), np.inf)
    for p in pieces:
        V = p.vertices.astype(np.float64)
        E = np.roll(V, -1, axis=0) - V
        ee = np.maximum(np.einsum("ij,ij->i", E, E), 1e-300)
        R = X[:, None, :] - V[None]
        t = np.clip(np.einsum("pij,ij->pi", R, E) / ee, 0, 1)
        D = R - t[..., None] * E[None]
        best = np.minimum(best, np.sqrt(np.einsum("pij,pij->pi", D, D)).min(axis=1))
    return X, best


def _course_expected(course, s: int, X: np.ndarray) -> list[tuple[int, int, int]]:
    """``(status, steps, next_stage)`` of each state from the course's sets directly."""
    stage, n = course.stages[s], len(course.stages)
    inside = course.problem.domain.contains_points(X)
    avoid = stage.avoid.contains_points(X)
    leap = stage.leap.contains_points(X)
    member = np.array([R.contains_points(X) for R in stage.R])
    out = []
    for i in range(len(X)):
        ks = np.flatnonzero(member[1:, i]) + 1
        if not inside[i]:
            out.append((4, -1, s))
        elif avoid[i]:
            out.append((2, -1, s))
        elif s == n - 1 and member[0, i]:
            out.append((1, 0, n))
        elif len(ks):
            out.append((0, int(ks[0]), s + 1 if s + 1 < n and leap[i] else s))
        else:
            out.append((3, -1, s))
    return out


@needs_cc
@pytest.mark.parametrize("name", COURSES)
def test_course_firmware_is_sound_and_agrees_with_the_sets(name, course_exports) -> None:
    """Every REACHABLE u maps q into CourseSets.target(s, k, leap) under the exact map;
    away from the stored pieces' edges status, steps and next stage are the sets'."""
    course = course_of(name)
    exp, fw, _ = course_exports[name]
    A, B, c = (m.astype(np.float64) for m in (course.problem.system.A, course.problem.system.B, course.problem.system.c))
    margin = exp.report["class_margin"]
    for s in range(len(course.stages)):
        X, edge = _course_states(course, s, seed=41 + s)
        got = [fw(s, q) for q in X.tolist()]
        expected = _course_expected(course, s, X)
        reached, leaps = 0, 0
        for q, (status, u, steps, nxt) in zip(X, got):
            if status != 0:
                continue
            assert -0.5 <= u <= 0.5 and nxt in (s, s + 1)
            target = course.target(s, steps, nxt == s + 1)
            assert target.contains_points((A @ q + B[:, 0] * u + c)[None, :])[0], f"stage {s}: an unsound control at k={steps}"
            reached += 1
            leaps += nxt == s + 1
        far = edge > 10 * margin
        agree = sum(1 for (status, _, steps, nxt), want, ok in zip(got, expected, far) if ok and (status, steps, nxt) == want)
        assert agree >= far.sum() - 2, (s, agree, int(far.sum()))  # LOST within the control margin aside
        assert reached > 500
        if s + 1 < len(course.stages):
            assert leaps > 20, (s, leaps)


#: Random states per stage whose firmware u is compared with query's.
N_CHOICE_STATES = 600


@needs_cc
def test_course_firmware_u_is_querys_where_the_target_is_one_piece(course_exports) -> None:
    """The firmware keeps f(q, u) deepest in one convex piece T of the target, query
    farthest from the boundary of the whole target.  Inside one convex piece the two
    margins are the same function of u, so where the target is one piece the firmware's
    margin is query's within the report's choice_tol; where it has several, it is never
    above query's (the maximum).  It can be below it only where query's best next state
    lies across an edge two pieces share (docs/firmware.md says why the firmware does not
    take query's rule); the count of such sampled states is printed."""
    from navreach.control import course_target_distance, robust_course_control

    name = "course-three"
    course = course_of(name)
    exp, fw, _ = course_exports[name]
    tol = exp.report["choice_tol"]
    A, B, c = (m.astype(np.float64) for m in (course.problem.system.A, course.problem.system.B, course.problem.system.c))
    one, several, below = 0, 0, 0
    for s in range(len(course.stages)):
        X, edge = _course_states(course, s, seed=101 + s, n_random=N_CHOICE_STATES, n_near=0)
        for q, far in zip(X, edge > 10 * exp.report["class_margin"]):
            status, u, steps, nxt = fw(s, q.tolist())
            if status != 0 or not far:
                continue
            leap = nxt == s + 1
            choice = robust_course_control(course, s, q.tolist())
            got = float(course_target_distance(course, s, steps, leap, (A @ q + B[:, 0] * u + c)[None, :])[0])
            assert got <= choice.margin + 1e-9, (s, q.tolist(), got, choice.margin)
            if len(course.target(s, steps, leap).pieces) == 1:
                assert got >= choice.margin - tol, (s, q.tolist(), u, choice.u, got, choice.margin)
                one += 1
            else:
                several += 1
                below += got < choice.margin - tol
    print(f"{name}: {one} states with a one-piece target, {several} with several ({below} where the firmware's margin is below query's)")
    assert one > 50 and several > 20, (one, several, below)


@needs_cc
def test_course_firmware_budgets_and_interface(course_exports) -> None:
    exp, _, d = course_exports["course-three"]
    r = exp.report
    assert r["stages"] == 3 and len(r["per_stage"]) == 3
    assert r["table_bytes"] <= COURSE_BUDGET_BYTES, r["table_bytes"]
    assert r["worst_microseconds"] <= COURSE_BUDGET_US, r["worst_microseconds"]
    assert r["table_bytes"] == sum(stage["table_bytes"] for stage in r["per_stage"])
    header = (d / "navreach.h").read_text()
    assert "#define NAVREACH_STAGES 3" in header and "navreach_course_control(int stage" in header
    assert "navreach_control(" not in header and course_of("course-three").scenario.sha256 in header
    symbols = subprocess.run(["nm", "-g", "--defined-only", str(d / "libnavreach.so")], capture_output=True, text=True, check=True).stdout
    assert [line.split()[-1] for line in symbols.splitlines() if line.split()[1] == "T"] == ["navreach_course_control"]
    # Reproducible: the same result gives the same bytes.
    again = export_firmware(course_of("course-three"), d / "again")
    assert [f.read_bytes() for f in again.files[:2]] == [f.read_bytes() for f in exp.files[:2]]


@needs_cc
def test_course_firmware_bad_inputs(course_exports) -> None:
    _, fw, _ = course_exports["course-gap-hurdle"]
    for stage in (-1, 2, 1 << 30):
        status, u, steps, nxt = fw(stage, (0.0, 0.3))
        assert (status, u, steps, nxt) == (5, 0.0, -1, -1)
    nan = float("nan")
    assert fw(0, (nan, 0.3))[0] == 5 and fw(1, (0.0, float("inf")))[0] == 5
    assert fw(0, (1e6, 0.0))[::2] == (4, -1) and fw(0, (1e6, 0.0))[3] == 0
    u, steps, nxt = ctypes.c_float(5.0), ctypes.c_int(7), ctypes.c_int(7)
    q = (ctypes.c_float * 2)(0.0, 0.3)
    assert fw.fn(0, q, ctypes.byref(u), ctypes.byref(steps), None) == 5 and steps.value == -1 and u.value == 0.0
    assert fw.fn(0, None, ctypes.byref(u), ctypes.byref(steps), ctypes.byref(nxt)) == 5 and nxt.value == 0
    assert fw.fn(0, q, None, None, None) == 5
    # The last stage's goal: the course is done.
    course = course_of("course-gap-hurdle")
    goal = np.asarray(course.stages[-1].R[0].pieces[0].chebyshev()[1]).astype(float)
    assert fw(1, goal.tolist())[::2] == (1, 0) and fw(1, goal.tolist())[3] == 2


@needs_cc
def test_cli_export_firmware_of_a_course(tmp_path) -> None:
    from navreach.cli import app
    from navreach.store import write_result

    h5 = tmp_path / "course.h5"
    write_result(course_of("course-gap-hurdle"), h5)
    runner = CliRunner()
    done = runner.invoke(app, ["export-firmware", str(h5), "-o", str(tmp_path / "fw")])
    assert done.exit_code == 0, done.output
    assert "(2 stages)" in done.output and "us at 72 MHz" in done.output
    done = runner.invoke(app, ["export-firmware", str(h5), "-o", str(tmp_path / "fw2"), "--prefix", "a" * 17])
    assert done.exit_code == 1 and "at most 16 characters" in done.output and not (tmp_path / "fw2").exists()


@needs_cc
def test_a_course_stage_that_nothing_finishes_exports_and_answers_lost(tmp_path) -> None:
    # K = 1 with the hurdle 2 m beyond the gap: no stride of stage 0 finishes the course.
    text = (Path(__file__).resolve().parent.parent / "scenarios" / "course-gap-hurdle.yaml").read_text()
    text = text.replace("[[[2.0, 0.57], [2.1, 0.57]]]", "[[[3.5, 0.57], [3.6, 0.57]]]").replace("max_steps: 30 ", "max_steps: 1 ")
    course = compute_reach(parse_scenario(text), "float")
    assert course.sets.K == 1 and course.stages[0].R[1].is_empty() and not course.stages[1].R[1].is_empty()
    export_firmware(course, tmp_path)
    fw = CourseFirmware(_compile_library(tmp_path))
    q = np.asarray(course.stages[0].leap.pieces[0].chebyshev()[1]).astype(float).tolist()
    assert fw(0, q)[::2] == (3, -1)
    q = np.asarray(course.stages[1].R[1].pieces[0].chebyshev()[1]).astype(float).tolist()
    status, u, steps, nxt = fw(1, q)
    assert (status, steps, nxt) == (0, 1, 1)


#: The emulation harness calls <prefix>_control(q, u, steps); for a course export this shim
#: (test code, not part of the export) makes it the course controller of one stage.
COURSE_SHIM_H = """#ifndef NAVREACH_SHIM_H
#define NAVREACH_SHIM_H
#include "navreach_course.h"
navreach_status navreach_control(const navreach_real q[NAVREACH_NX], navreach_real *u, int *steps);
#endif
"""
COURSE_SHIM_C = """#include "navreach.h"
navreach_status navreach_control(const navreach_real q[NAVREACH_NX], navreach_real *u, int *steps)
{
    int next;
    return navreach_course_control(EMU_STAGE, q, u, steps, &next);
}
"""


@needs_cc
@pytest.mark.skipif(QEMU is None or ARM_CC is None, reason="no qemu-system-arm or arm-none-eabi-gcc (make firmware-emulate installs them)")
@pytest.mark.parametrize("name", COURSES)
def test_course_export_runs_on_an_emulated_cortex_m4(name, course_exports, tmp_path) -> None:
    # Each stage of the course export on QEMU's Cortex-M4F: status, steps and u
    # bit-identical to the host build, which the tests above check against the sets.
    exp, fw, _ = course_exports[name]
    course = course_of(name)
    n = len(course.stages)
    per_stage = N_EMULATED // n
    for s in range(n):
        d = tmp_path / f"s{s}"
        d.mkdir()
        shutil.copy(exp.files[0], d / "navreach_course.h")
        shutil.copy(exp.files[1], d / "navreach.c")
        (d / "navreach.h").write_text(COURSE_SHIM_H)
        (d / "shim.c").write_text(COURSE_SHIM_C)
        X, _ = _course_states(course, s, seed=61 + s)
        X = X[np.random.default_rng(61 + s).choice(len(X), size=per_stage, replace=False)]
        got = _run_emulated(d, X, extra=(("shim.c", ["-std=c99", "-Wall", "-Wextra", "-Werror", f"-DEMU_STAGE={s}"]),))
        assert len(got) == len(X)
        for q, (status, steps, u) in zip(X.tolist(), got):
            h_status, h_u, h_steps, _ = fw(s, q)
            assert (status, steps, np.float32(u).view(np.uint32)) == (h_status, h_steps, np.float32(h_u).view(np.uint32)), (s, q)
    print(f"{name}: {per_stage} states per stage on the emulated Cortex-M4, bit-identical to the host build")


@needs_cc
def test_course_export_of_exact_sets_agrees_with_float(course_exports, tmp_path) -> None:
    """The export of the exact course sets is sound against them and answers as the float
    export does on every state away from the stored pieces' edges."""
    exact = compute_reach(load_scenario(Path(__file__).resolve().parent.parent / "scenarios" / "course-gap-hurdle.yaml"), "exact")
    exp_f, fw_f, _ = course_exports["course-gap-hurdle"]
    exp_e = export_firmware(exact, tmp_path)
    fw_e = CourseFirmware(_compile_library(tmp_path))
    assert exp_e.report["table_bytes"] == exp_f.report["table_bytes"]
    A, B, c = (m.astype(np.float64) for m in (exact.problem.system.A, exact.problem.system.B, exact.problem.system.c))
    margin = max(exp_e.report["class_margin"], exp_f.report["class_margin"])
    for s in range(len(exact.stages)):
        X, edge = _course_states(course_of("course-gap-hurdle"), s, seed=71 + s)
        X, edge = X[:2500], edge[:2500]
        got_e = [fw_e(s, q) for q in X.tolist()]
        got_f = [fw_f(s, q) for q in X.tolist()]
        for q, (status, u, steps, nxt) in zip(X, got_e):
            if status == 0:
                assert exact.target(s, steps, nxt == s + 1).contains_points((A @ q + B[:, 0] * u + c)[None, :])[0]
        far = edge > 10 * margin
        same = sum(1 for a, b, ok in zip(got_e, got_f, far) if ok and (a[0], a[2], a[3]) == (b[0], b[2], b[3]))
        assert same >= far.sum() - 2, (s, same, int(far.sum()))


@needs_cc
def test_double_precision_course_export_compiles_and_is_sound(tmp_path) -> None:
    course = course_of("course-gap-hurdle")
    export_firmware(course, tmp_path, prefix="hopd", precision="double")
    dll = ctypes.CDLL(str(_compile_library(tmp_path, "hopd")))
    fn = dll.hopd_course_control
    fn.restype = ctypes.c_int
    fn.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int)]
    A, B, c = (m.astype(np.float64) for m in (course.problem.system.A, course.problem.system.B, course.problem.system.c))
    reached = 0
    for s in range(len(course.stages)):
        X, _ = _course_states(course, s, seed=81 + s)
        for q in X[:1500]:
            u, steps, nxt = ctypes.c_double(), ctypes.c_int(), ctypes.c_int()
            if fn(s, (ctypes.c_double * 2)(*q), ctypes.byref(u), ctypes.byref(steps), ctypes.byref(nxt)) == 0:
                assert course.target(s, steps.value, nxt.value == s + 1).contains_points((A @ q + B[:, 0] * u.value + c)[None, :])[0]
                reached += 1
    assert reached > 150


#: States per stage of the scanned course's export checked on the host, and on the
#: emulated Cortex-M4F for its stage 0 (the one with 16-bit entries).
N_SCAN_HOST, N_SCAN_EMULATED = 400, 60


@pytest.fixture(scope="module")
def scan_export(tmp_path_factory) -> tuple:
    """``navreach export-firmware`` of the scanned course, whose stage 0 has more than 253
    sets (its R^(0)_k have up to 21 pieces), compiled for the host."""
    if CC is None:
        pytest.skip("no C compiler (gcc or cc) on PATH")
    from navreach.cli import app
    from navreach.store import write_result

    d = tmp_path_factory.mktemp("scan")
    write_result(course_of("scan-course"), d / "scan.h5")
    done = CliRunner().invoke(app, ["export-firmware", str(d / "scan.h5"), "-o", str(d / "fw")])
    assert done.exit_code == 0, done.output
    report = json.loads((d / "fw" / "navreach_report.json").read_text())
    return report, CourseFirmware(_compile_library(d / "fw")), d / "fw"


@needs_cc
def test_a_stage_of_more_than_253_sets_takes_16_bit_entries_and_stays_sound(scan_export) -> None:
    """Tables typed by need: only the stage with more than 253 sets stores each entry's set
    number and row count in 16-bit words of their own; every stage answers soundly."""
    report, fw, d = scan_export
    course = course_of("scan-course")
    sets = [stage["stage_sets"] for stage in report["per_stage"]]
    assert sets[0] > 253 and max(sets[1:]) <= 253
    source = (d / "navreach.c").read_text()
    wide = "entries: set (0 = D, 1 = G, 2 = O, 2 + k = R_k), number of rows,"
    assert source.count(wide) == 1 and source.index(wide) < source.index("navreach_s1_control")
    assert report["table_bytes"] == sum(stage["table_bytes"] for stage in report["per_stage"])
    # The scanned course is beyond the three-stage course's budgets (128 KB, 50 us).
    assert report["table_bytes"] > COURSE_BUDGET_BYTES and report["worst_microseconds"] > COURSE_BUDGET_US
    A, B, c = (m.astype(np.float64) for m in (course.problem.system.A, course.problem.system.B, course.problem.system.c))
    for s in range(len(course.stages)):
        X, edge = _course_states(course, s, seed=81 + s, n_random=N_SCAN_HOST // 2, n_near=N_SCAN_HOST // 2)
        got = [fw(s, q) for q in X.tolist()]
        expected = _course_expected(course, s, X)
        reached = 0
        for q, (status, u, steps, nxt) in zip(X, got):
            if status == 0:
                target = course.target(s, steps, nxt == s + 1)
                assert target.contains_points((A @ q + B[:, 0] * u + c)[None, :])[0], (s, steps)
                reached += 1
        far = edge > 10 * report["class_margin"]
        agree = sum(1 for (status, _, steps, nxt), want, ok in zip(got, expected, far) if ok and (status, steps, nxt) == want)
        assert agree >= far.sum() - 2, (s, agree, int(far.sum()))
        assert reached > 50
        assert len(_RESULTS["stage views", id(course)][1][s].steps) == sets[s]


@needs_cc
@pytest.mark.skipif(QEMU is None or ARM_CC is None, reason="no qemu-system-arm or arm-none-eabi-gcc (make firmware-emulate installs them)")
def test_the_16_bit_stage_runs_on_an_emulated_cortex_m4(scan_export, tmp_path) -> None:
    report, fw, d = scan_export
    course = course_of("scan-course")
    shutil.copy(d / "navreach.h", tmp_path / "navreach_course.h")
    shutil.copy(d / "navreach.c", tmp_path / "navreach.c")
    (tmp_path / "navreach.h").write_text(COURSE_SHIM_H)
    (tmp_path / "shim.c").write_text(COURSE_SHIM_C)
    X, _ = _course_states(course, 0, seed=91, n_random=N_SCAN_EMULATED // 2, n_near=N_SCAN_EMULATED // 2)
    got = _run_emulated(tmp_path, X, extra=(("shim.c", ["-std=c99", "-Wall", "-Wextra", "-Werror", "-DEMU_STAGE=0"]),))
    assert len(got) == len(X)
    for q, (status, steps, u) in zip(X.tolist(), got):
        h_status, h_u, h_steps, _ = fw(0, q)
        assert (status, steps, np.float32(u).view(np.uint32)) == (h_status, h_steps, np.float32(h_u).view(np.uint32)), q
    assert sum(status == 0 for status, _, _ in got) > 5
