"""The ``navreach`` program's entry point: answer ``--version`` at once, else run the CLI.

Importing the command line (typer, its vendored click and the coercion of its options)
costs more than most answers do, and ``navreach --version`` is asked by scripts and
package managers that want one line.  :func:`main` prints that line from
:mod:`navreach._version` alone; every other command line goes to :mod:`navreach.cli`
(which prints the same line for ``--version`` among other options), except the plainest
``query`` (a result file and states), which :mod:`navreach.fastquery` answers without
it when it can.  A signal that arrives while those modules are still being imported ends
the run as one during a command does: one line, exit 128 + the signal.
"""

from __future__ import annotations

import os
import signal
import sys


def main(argv: list[str] | None = None) -> int:
    """Run ``navreach`` with *argv* (default: the process's arguments) and return its exit
    code; the CLI itself ends with :class:`SystemExit`, as typer does."""
    args = sys.argv[1:] if argv is None else argv
    if args == ["--version"]:
        from ._version import __version__

        sys.stdout.write(f"navreach {__version__}\n")
        return 0
    # numpy's OpenBLAS starts a thread per core at import, and they spin while they wait:
    # 0.1 s of CPU per start on two cores, for matrices far too small to share out.  A
    # user's own setting wins.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from .files import EXIT_SIGNAL_BASE, Interrupted, install_signal_handlers, interrupted_line, interruption, note_interruption, restore_signal_handlers

    # Imports take most of a start; Ctrl-C during them must not print a traceback.
    note_interruption(None)  # a new run: no signal of an earlier one in this process counts
    previous = install_signal_handlers()
    try:
        if args[:1] == ["query"]:
            from .fastquery import answer

            code = answer(args[1:])
            if code is not None:
                return code
        from .cli import app
    except (KeyboardInterrupt, Interrupted):
        signum = interruption() or signal.SIGINT
        sys.stderr.write(interrupted_line(signum) + "\n")
        return EXIT_SIGNAL_BASE + signum
    finally:
        restore_signal_handlers(previous)
    app(args=args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
