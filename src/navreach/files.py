"""Output files: every file navreach writes appears whole or not at all, and never over an input.

Two rules hold for every output of every command and of the library's writers:

- **Missing folders are made.**  The folders of an output path that do not exist are
  created when the output is written (never before the work is done); if the write
  fails, the folders it created are removed again.  A path through a file
  (``notes.txt/out.h5``) is refused in one line naming that file.
- **``-`` is standard output.**  The bytes are written to a private temporary file and
  copied to standard output when complete, so that a failure writes nothing.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .errors import NavreachError

__all__ = [
    "STDOUT",
    "Interrupted",
    "atomic_output",
    "check_interruption",
    "check_output_folder",
    "interruption",
    "is_stdout",
    "note_interruption",
    "refuse_inputs_as_outputs",
]

#: The output path that means standard output.
STDOUT = "-"


def is_stdout(path: str | os.PathLike | None) -> bool:
    """Whether *path* is ``-``, standard output.

    >>> is_stdout("-"), is_stdout("out.h5"), is_stdout(None)
    (True, False, False)
    """
    return path is not None and os.fspath(path) == STDOUT


def check_output_folder(path: str | os.PathLike) -> None:
    """Raise unless the folder of *path* exists or can be made (the rule of this module).

    Every command calls this before its work, so that an output folder that can never be
    made (a file stands where a folder should be) fails at once, not after a computation.
    Nothing is created.

    Raises
    ------
    NavreachError
        One line naming the output and the file in the way.

    >>> check_output_folder("out/gap.h5")
    """
    if is_stdout(path):
        return
    folder = Path(path).parent
    while not folder.exists():
        if folder.parent == folder:
            return
        folder = folder.parent
    if not folder.is_dir():
        raise NavreachError(f"{path}: cannot write: {folder} is a file, not a folder")


def _make_folders(path: str | os.PathLike, folder: Path) -> list[Path]:
    """Create *folder* and its missing parents; return those created, deepest first."""
    check_output_folder(path)
    missing: list[Path] = []
    walk = folder
    while not walk.exists() and walk.parent != walk:
        missing.append(walk)
        walk = walk.parent
    for made in reversed(missing):
        try:
            made.mkdir()
        except FileExistsError:  # made by another process meanwhile
            continue
        except OSError as exc:
            _remove_folders(missing)
            raise NavreachError(f"{path}: cannot write: cannot create the folder {made}: {exc.strerror or exc}") from None
    return missing


def _remove_folders(folders: list[Path]) -> None:
    """Remove the (empty) folders an output created, deepest first."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:
            pass


@contextmanager
def atomic_output(path: str | os.PathLike, complete_after_interrupt: bool = False) -> Iterator[Path]:
    """A temporary path next to *path* to write to; renamed to *path* on success.

    After a signal (:func:`interruption`) the rename is refused, so that an interrupted
    computation never replaces the old file, unless *complete_after_interrupt*: a table
    of finished rows written as a run stops (``navreach sweep``) is whole and wanted.

    The temporary file is created empty with mode 0o666 filtered by the umask (the mode a
    plain new file gets; ``tempfile.mkstemp`` would give 0o600, which the rename keeps).
    After the block it is flushed to disk and renamed over *path*.  If the block raises,
    the temporary file is removed, no file appears at *path* and a file already there is
    left as it was.

    Raises
    ------
    The folders of *path* that do not exist are created first, and removed again if the
    block fails.  ``-`` (:data:`STDOUT`) writes to standard output: the temporary file
    is private and its bytes are copied to standard output after the block.

    NavreachError
        When a file stands where a folder of *path* should be, *path* is a folder, or the
        file cannot be written; one line naming *path*.
    """
    if is_stdout(path):
        with _stdout_output() as streamed:
            yield streamed
        return
    target = Path(path)
    if target.is_dir():
        raise NavreachError(f"{path}: cannot write: it is a folder")
    if target.exists() and not target.is_file():
        with _streamed_output(target) as streamed:
            yield streamed
        return
    made = _make_folders(path, target.parent)
    tmp: Path | None = None
    try:
        tmp = _create_temp(target)
        yield tmp
        # Flush to disk before the rename, so a crash cannot leave a renamed empty file.
        with open(tmp, "rb+") as raw:
            os.fsync(raw.fileno())
        # A signal whose exception a library swallowed ("Exception ignored") must still
        # not let an interrupted computation replace the old file.
        if not complete_after_interrupt:
            check_interruption()
        os.replace(tmp, target)
    except OSError as exc:
        _remove_quietly(tmp)
        _remove_folders(made)
        raise NavreachError(f"{path}: cannot write: {exc.strerror or exc}") from exc
    except BaseException:
        _remove_quietly(tmp)
        _remove_folders(made)
        raise


def _create_temp(target: Path) -> Path:
    """An empty new file ``.<name>.<pid>.<random>.tmp`` beside *target*.

    Temporary files of *target* left by a process that no longer runs (one killed with
    SIGKILL, or by a power cut) are removed first: their name carries the writer's pid.
    """
    import secrets  # here, not at the top: the command line's start does without it

    _remove_stale_temps(target)
    while True:
        tmp = target.with_name(f".{target.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return tmp


def _remove_quietly(tmp: Path | None) -> None:
    if tmp is None:
        return
    try:
        os.unlink(tmp)
    except OSError:
        pass


@contextmanager
def _streamed_output(target: Path) -> Iterator[Path]:
    """A private temporary file, copied into the device or FIFO *target* after the block."""
    import shutil
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="navreach-"))
    tmp = folder / target.name
    try:
        tmp.touch()
        yield tmp
        with open(tmp, "rb") as src, open(target, "wb") as dst:
            shutil.copyfileobj(src, dst)
    except OSError as exc:
        raise NavreachError(f"{target}: cannot write: {exc.strerror or exc}") from exc
    finally:
        shutil.rmtree(folder, ignore_errors=True)


@contextmanager
def _stdout_output() -> Iterator[Path]:
    """A private temporary file, its bytes copied to standard output after the block."""
    import shutil
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="navreach-"))
    tmp = folder / "stdout"
    try:
        tmp.touch()
        yield tmp
        check_interruption()
        sink = getattr(sys.stdout, "buffer", None)
        if sink is None:  # a text-only stream (a notebook's): text is written as text
            try:
                text = tmp.read_text(encoding="utf-8")
            except UnicodeDecodeError:
                raise NavreachError("-: cannot write binary data to this standard output (it takes text only)") from None
            sys.stdout.write(text)
            sys.stdout.flush()
            return
        with open(tmp, "rb") as src:
            shutil.copyfileobj(src, sink)
        sink.flush()
    except OSError as exc:
        raise NavreachError(f"-: cannot write to standard output: {exc.strerror or exc}") from exc
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def refuse_inputs_as_outputs(outputs: Iterable[str | os.PathLike], inputs: Iterable[str | os.PathLike]) -> None:
    """Raise when an output path is one of the inputs (the same file, through links too).

    Writing a result over the scenario it was computed from, or a run over the result it
    was read from, destroys the input; every command checks this before any work.

    Raises
    ------
    NavreachError
        One line naming the output and the input it would replace.

    >>> refuse_inputs_as_outputs(["out.h5"], ["gap.yaml"])
    """
    sources = [Path(p) for p in inputs]
    for out in outputs:
        if is_stdout(out):
            continue
        target = Path(out)
        if not target.exists():
            continue
        for source in sources:
            try:
                same = source.exists() and os.path.samefile(target, source)
            except OSError:
                same = False
            if same:
                raise NavreachError(f"{out}: refusing to write over an input of this command ({source})")


def _remove_stale_temps(target: Path) -> None:
    prefix = f".{target.name}."
    try:
        siblings = list(target.parent.iterdir())
    except OSError:
        return
    for path in siblings:
        name = path.name
        if not (name.startswith(prefix) and name.endswith(".tmp")):
            continue
        pid = name[len(prefix) :].split(".")[0]
        if pid.isdigit() and not _running(int(pid)):
            _remove_quietly(path)


def _running(pid: int) -> bool:
    """Whether a process with this pid exists (one of another user's counts as running)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True
    return True


# --------------------------------------------------------------------------------------
# Interruptions: a signal noted here stops every later write from completing


_interrupted: int | None = None


class Interrupted(BaseException):
    """A run stopped by SIGINT or SIGTERM (a ``BaseException``, like ``KeyboardInterrupt``,
    so that no ``except Exception`` takes it for an error and goes on)."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(f"interrupted by signal {signum}")


#: A run ended by a signal exits with 128 + the signal's number, as shells report it.
EXIT_SIGNAL_BASE = 128


def _interrupt(signum: int, frame: Any) -> None:
    note_interruption(signum)
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Interrupted(signum)


def install_signal_handlers() -> dict[int, Any]:
    """Note SIGINT and SIGTERM and raise them (``KeyboardInterrupt``, :class:`Interrupted`)
    for the length of a command line; the handlers replaced, for
    :func:`restore_signal_handlers`."""
    previous: dict[int, Any] = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[signum] = signal.signal(signum, _interrupt)
        except ValueError:  # not the main thread (a test runner's worker): leave them
            pass
    return previous


def restore_signal_handlers(previous: dict[int, Any]) -> None:
    """Put back the handlers :func:`install_signal_handlers` replaced."""
    for signum, handler in previous.items():
        signal.signal(signum, handler)


def interrupted_line(signum: int) -> str:
    """The one line a command line interrupted by the signal *signum* ends with."""
    return "navreach: interrupted" + (f" (signal {signum})" if signum != signal.SIGINT else "")


def note_interruption(signum: int | None) -> None:
    """Record that the signal *signum* arrived (the command line's handlers call this);
    None clears it, as each command line run starts."""
    global _interrupted
    _interrupted = signum


def interruption() -> int | None:
    """The signal that interrupted this run, or None."""
    return _interrupted


def check_interruption() -> None:
    """Raise :class:`Interrupted` if a signal has arrived, even one whose exception a
    library swallowed."""
    if _interrupted is not None:
        raise Interrupted(_interrupted)
