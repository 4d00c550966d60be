"""The C export: compiled with the host compiler, called through ctypes, compared with query.

Every bundled scenario is exported, compiled with ``-std=c99 -Wall -Wextra -Werror
-pedantic`` and called on random states in D and states near the boundaries of every piece.
The firmware must agree with :func:`navreach.query.classify_state` on every state farther
than its documented margin from a boundary, and every control it returns for a REACHABLE
state must map the state into R_{k-1} under the exact map.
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

from navreach import compute_reach, load_scenario
from navreach.control import boundary_distance, choose_control
from navreach.firmware import export_firmware
from navreach.query import classify_state, control_relation

SCENARIOS = sorted((Path(__file__).resolve().parent.parent / "scenarios").glob("*.yaml"))
NAMES = [p.stem for p in SCENARIOS]
CC = shutil.which("gcc") or shutil.which("cc")
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
STATUS = {0: "reachable", 1: "goal", 2: "obstacle", 3: "lost", 4: "outside", 5: "bad_input"}
N_RANDOM, N_NEAR = 6000, 4000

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
    """``classify_state`` for many states at once (the same predicates, vectorized)."""
    pb = result.problem
    regions = np.full(len(X), "lost", dtype=object)
    steps = np.full(len(X), -1)
    todo = np.ones(len(X), dtype=bool)
    for name, members in (("outside", ~pb.domain.contains_points(X)), ("goal", pb.goal.contains_points(X)), ("obstacle", pb.obstacle.contains_points(X))):
        hit = todo & members
        regions[hit] = name
        if name == "goal":
            steps[hit] = 0
        todo &= ~hit
    for k, Rk in enumerate(result.R[1:], start=1):
        hit = todo & Rk.contains_points(X)
        regions[hit] = "reachable"
        steps[hit] = k
        todo &= ~hit
    return list(regions), steps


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
    for i in range(0, len(X), 97):  # the vectorized classification is classify_state's
        region, steps = classify_state(result, X[i].tolist())
        assert (region, -1 if steps is None else steps) == (regions[i], psteps[i])

    # Soundness, on every state: a REACHABLE u maps q into R_{k-1} under the exact map.
    system = result.problem.system
    A, B, c = (m.astype(np.float64) for m in (system.A, system.B, system.c))
    Uv = result.problem.controls.vertices.astype(np.float64)[:, 0]
    reach = np.flatnonzero(status == 0)
    assert len(reach) > 500
    assert np.all((us[reach] >= Uv.min()) & (us[reach] <= Uv.max()))
    Y = X[reach] @ A.T + us[reach, None] * B[:, 0][None, :] + c
    for k in np.unique(fsteps[reach]):
        sel = fsteps[reach] == k
        assert result.R[k - 1].contains_points(Y[sel]).all(), f"an unsound control at k={k}"

    # Agreement on every state farther than the documented margin from a piece boundary.
    margin = exp.report["class_margin"]
    far = _edge_distance(result, X) > margin
    assert far.mean() > 0.5
    fw_region = np.array([STATUS[s] for s in status], dtype=object)
    mismatch = np.flatnonzero(far & ((fw_region != np.array(regions, dtype=object)) | (fsteps != psteps)))
    for i in mismatch:
        # The only other documented difference: a reachable state whose best next state
        # lies within the control margin of the boundary of R_{k-1}.
        assert regions[i] == "reachable", (X[i], regions[i], fw_region[i])
        k = int(psteps[i])
        choice = choose_control(result, X[i].tolist(), k, control_relation(result, X[i].tolist(), k))
        assert choice.margin <= exp.report["control_margin"], (X[i], choice.margin)

    # The choice of u: within a stated tolerance of query's robust margin, where R_{k-1}
    # is one convex piece (the documented rule is the same there).
    agree = np.flatnonzero(far & (status == 0) & (fsteps == psteps))
    rng = np.random.default_rng(7)
    for i in rng.choice(agree, size=min(150, len(agree)), replace=False):
        k = int(fsteps[i])
        if len(result.R[k - 1].pieces) != 1:
            continue
        q = X[i].tolist()
        best = choose_control(result, q, k, control_relation(result, q, k)).margin
        y = A @ X[i] + us[i] * B[:, 0] + c
        got = float(boundary_distance(result, k - 1, y[None, :])[0])
        assert got >= best - 1e-5, (q, k, got, best)


@needs_cc
@pytest.mark.parametrize("name", NAMES)
def test_firmware_budget_on_the_bundled_scenario(name, exports) -> None:
    r = exports[name][0].report
    assert r["table_bytes"] <= 32 * 1024
    assert r["worst_microseconds"] <= 50.0, r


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
def test_export_is_reproducible(tmp_path) -> None:
    result = result_of("gap")
    first = export_firmware(result, tmp_path / "a")
    second = export_firmware(compute_reach(load_scenario(next(p for p in SCENARIOS if p.stem == "gap")), "float"), tmp_path / "b")
    for a, b in zip(first.files, second.files):
        assert a.read_bytes() == b.read_bytes()
    header = first.files[0].read_text()
    assert result.scenario.sha256 in header and "K = 20" in header
    assert "#ifndef NAVREACH_H" in header and 'extern "C"' in header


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
def test_double_precision_export_compiles_and_agrees(tmp_path) -> None:
    result = result_of("gap")
    exp = export_firmware(result, tmp_path, prefix="gapd", precision="double")
    assert "typedef double gapd_real;" in exp.files[0].read_text()
    fw = Firmware(_compile_library(tmp_path, "gapd"), ctypes.c_double, "gapd")
    X = _states(result, seed=11)[:2000]
    regions, psteps = _python_regions(result, X)
    far = _edge_distance(result, X) > exp.report["class_margin"]
    for q, region, steps, ok in zip(X.tolist(), regions, psteps, far):
        status, _, s = fw(q)
        if ok and region != "reachable":
            assert (STATUS[status], s) == (region, steps)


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
def test_export_cross_compiles_for_cortex_m4(tmp_path) -> None:
    export_firmware(result_of("hurdle"), tmp_path)
    flags = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", *FLAGS, "-Os"]
    done = subprocess.run(["arm-none-eabi-gcc", *flags, "-c", str(tmp_path / "navreach.c"), "-o", str(tmp_path / "navreach.o")], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
