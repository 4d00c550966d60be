"""The emulation harness: the export run on QEMU's mps2-an386 board (a Cortex-M4F).

Not part of the export: the tests and ``make firmware-emulate`` build it beside an export
with arm-none-eabi-gcc, run it with ``qemu-system-arm -M mps2-an386 -nographic
-semihosting -kernel`` and compare its answers bit for bit with the host build (see
``docs/firmware.md``).  The C is in ``templates/emu_*.in``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import FirmwareError
from ..files import atomic_output
from .ctext import check_prefix
from .template import C_NAMES, EMU_LINKER, EMU_MAIN, EMU_STARTUP

__all__ = ["read_emulation", "write_emulation"]


def write_emulation(directory: str | os.PathLike[str], states: ArrayLike, prefix: str = "navreach") -> list[Path]:
    """A bare-metal harness for QEMU's mps2-an386 (Cortex-M4F) beside an export in *directory*.

    Writes ``emu_main.c`` (the controller called on each of *states*, stored as float bit
    patterns), ``emu_startup.c`` (vector table, reset handler, semihosting) and
    ``emu_link.ld``.  Built with the export's ``<prefix>.c`` by arm-none-eabi-gcc and run
    with ``qemu-system-arm -M mps2-an386 -nographic -semihosting -kernel``, it prints one
    line per state that :func:`read_emulation` parses.  Only for float exports.

    Parameters
    ----------
    directory
        The folder of the export (created if missing).
    states
        The apex states, ``(N, 2)``, rounded to float.
    prefix
        The prefix of the export.

    Returns
    -------
    list of Path
        The three files written.

    Raises
    ------
    FirmwareError
        For a bad prefix, or no states, or a state that is not finite.
    """
    check_prefix(prefix, C_NAMES)
    X = np.asarray(states, dtype=np.float32).reshape(-1, 2)
    if len(X) == 0 or not np.all(np.isfinite(X)):
        raise FirmwareError("the emulation needs at least one state, all finite")
    bits = X.view(np.uint32)
    rows = ",\n".join(f"    {{0x{int(a):08x}UL, 0x{int(b):08x}UL}}" for a, b in bits)
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    texts = {
        "emu_main.c": EMU_MAIN.substitute(p=prefix, count=len(X), states=rows),
        "emu_startup.c": EMU_STARTUP.substitute(p=prefix),
        "emu_link.ld": EMU_LINKER.substitute(p=prefix),
    }
    files = []
    for name, text in texts.items():
        with atomic_output(out / name) as tmp:
            tmp.write_bytes(text.encode("utf-8"))
        files.append(out / name)
    return files


def read_emulation(text: str) -> list[tuple[int, int, float]]:
    """``(status, steps, u)`` per state from the harness's output (see :func:`write_emulation`).

    Parameters
    ----------
    text
        What the emulator printed (other lines, such as QEMU's own, are skipped).

    Returns
    -------
    list of (int, int, float)
        The status, the steps and u of each state, in the order of the states.

    Raises
    ------
    FirmwareError
        When the output has no ``end`` line (the program did not finish).

    >>> read_emulation("00000000 00000002 3f800000\\nend\\n")
    [(0, 2, 1.0)]
    """
    out: list[tuple[int, int, float]] = []
    for line in text.splitlines():
        parts = line.split()
        if parts == ["end"]:
            return out
        if len(parts) == 3 and all(len(p) == 8 for p in parts):
            status, steps, u = (int(p, 16) for p in parts)
            steps = steps - (1 << 32) if steps >= 1 << 31 else steps
            out.append((status, steps, float(np.array([u], dtype=np.uint32).view(np.float32)[0])))
    raise FirmwareError("the emulation's output has no end line: it did not finish")
