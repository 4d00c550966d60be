"""navreach.plotting.lean: artists made without their set() documentation draw the same."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from navreach.result import ReachResult
from navreach.store import write_result


def test_the_program_draws_the_figure_the_library_draws(tiny_results: dict[str, ReachResult], tmp_path: Path) -> None:
    """``navreach plot`` (lean artists, in a fresh process) writes the bytes that
    save_figure writes in this process, with matplotlib's artists made as usual."""
    from navreach.plotting.figure import save_figure

    result = tiny_results["float"]
    write_result(result, tmp_path / "tiny.h5")
    save_figure(result, tmp_path / "library.png", "funnel")
    done = subprocess.run(
        [sys.executable, "-c", "import sys; from navreach.entry import main; sys.exit(main())", "plot", str(tmp_path / "tiny.h5"), "--kind", "funnel", "-o", str(tmp_path / "program.png")],
        capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "program.png").read_bytes() == (tmp_path / "library.png").read_bytes()


def test_lean_artists_keep_set_working() -> None:
    """After lean_artists, a new artist class takes the same keywords (aliases too) and
    its set() carries the short note instead of matplotlib's property list."""
    code = (
        "from navreach.plotting.lean import PROPERTIES_NOTE, lean_artists\n"
        "lean_artists()\n"
        "from matplotlib.lines import Line2D\n"
        "line = Line2D([0, 1], [0, 1])\n"
        "line.set(lw=3, color='red', label='a')\n"
        "assert (line.get_linewidth(), line.get_color(), line.get_label()) == (3, 'red', 'a')\n"
        "assert PROPERTIES_NOTE in Line2D.set.__doc__ and 'linewidth' not in Line2D.set.__doc__\n"
        "print('ok')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.stdout == "ok\n", done.stderr
