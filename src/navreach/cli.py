"""The ``navreach`` command line: parse arguments, call one library function, report.

Every :class:`~navreach.errors.NavreachError` becomes a one-line message on stderr and
exit code 1; usage errors exit with 2 (typer's convention).
"""

from __future__ import annotations

import json
import signal
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import typer
from typer.core import TyperGroup

from . import cliparams
from ._version import __version__
from .choices import ArithmeticName, ExportFormat, FigureKind, ImageFormat, NoiseMode, Policy, Precision
from .errors import NavreachError, QueryError
from .files import (
    EXIT_SIGNAL_BASE,
    Interrupted,
    check_output_folder,
    install_signal_handlers,
    interrupted_line,
    interruption,
    is_stdout,
    note_interruption,
    refuse_inputs_as_outputs,
    restore_signal_handlers,
)
from .limits import MAX_SEED, MAX_STEPS, MAX_STRIDES, MAX_TRIALS, MAX_WORKERS
from .vectors import Flaw, VectorFlaw, parse_vector

if TYPE_CHECKING:
    from rich.console import Console
    from rich.table import Table

#: Exit codes besides 0: a user's error, a usage error, a bug (navreach's own), and
#: interruptions, 128 + the signal's number as shells report them.
EXIT_ERROR, EXIT_USAGE, EXIT_BUG = 1, 2, 70

# click's exception classes, as typer's public BadParameter descends from them (typer may
# vendor click or depend on it).
_UsageError: type[Exception] = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")
_ClickError: type[Exception] = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")

#: Where a bug is reported (printed with its one line).
REPORT = "please report it with the command line; --debug prints the traceback"


class _Boundary(TyperGroup):
    """The one error boundary of the command line.

    Every way a command can end becomes an exit code and at most one line on stderr: a
    usage error (exit 2) in one line instead of a panel, a signal (SIGINT 130, SIGTERM 143)
    as ``navreach: interrupted``, and an exception that is no navreach error as one line
    with "please report" (exit 70; the traceback only with ``--debug``).  Commands turn
    navreach errors into one line and exit 1 themselves (:func:`_run`).
    """

    def get_params(self, ctx: Any) -> list[Any]:
        return _worded(super().get_params(ctx))

    def get_command(self, ctx: Any, name: str) -> Any:
        command = super().get_command(ctx, name)
        if command is not None:
            _worded(command.get_params(ctx))
        return command

    def main(
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        windows_expand_args: bool = True,
        **extra: Any,
    ) -> Any:
        note_interruption(None)  # a new run: no signal of an earlier one in this process counts
        previous = install_signal_handlers()
        try:
            code = self._main(args, prog_name, complete_var, **extra)
        finally:
            restore_signal_handlers(previous)
        if standalone_mode:
            sys.exit(code)
        return code

    def _main(self, args: Any, prog_name: Any, complete_var: Any, **extra: Any) -> int:
        try:
            code = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except _UsageError as exc:
            if type(exc).__name__ == "NoArgsIsHelpError":  # the help was printed: nothing to add
                return EXIT_USAGE
            ctx = getattr(exc, "ctx", None)
            where = f"{ctx.command_path}: " if ctx is not None else ""
            hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
            _line(f"navreach: usage error: {where}{_flat(_message(exc))}{hint}")
            return EXIT_USAGE
        except _ClickError as exc:
            _line(f"navreach: error: {_flat(_message(exc))}")
            return int(getattr(exc, "exit_code", EXIT_ERROR))
        except (typer.Abort, KeyboardInterrupt, Interrupted):
            code = 130
        except SystemExit as exc:  # a typer.Exit raised outside click's handling
            code = exc.code if isinstance(exc.code, int) else EXIT_ERROR
        code = code if isinstance(code, int) else 0
        signum = interruption()
        if signum is not None:
            _line(interrupted_line(signum))
            return EXIT_SIGNAL_BASE + signum
        return code


def _worded(params: list[Any]) -> list[Any]:
    """Parameters whose help shows words, not Python types.

    typer prints a type beside every parameter (``<bool>`` beside a flag, ``<path>`` or
    ``<list[Path]>`` beside an argument's metavar); a flag takes no value and an argument
    is named by its metavar (``RESULT``, ``SCENARIO``), so both show none.  Every other
    option has a metavar of words (``FILE|-``, ``X,XDOT``, ``K``) or lists its choices
    (``tests/test_cli_conventions.py`` checks every command's help).
    """
    cliparams.install(params)  # their values are read without pydantic (start time)
    for param in params:
        if getattr(param, "is_flag", False) and param.metavar is None:
            param.metavar = ""
        elif param.param_type_name == "argument" and param.metavar is not None:
            param.display_type_rich = lambda ctx: None  # the metavar names it
    return params


app = typer.Typer(
    name="navreach",
    help="Exact reachable sets for discrete navigation problems (Duperret & Koditschek).",
    add_completion=True,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    cls=_Boundary,
    context_settings={"help_option_names": ["-h", "--help"]},
)


class _LazyConsole:
    """A rich Console made on first use: importing rich takes about 0.05 s, and most
    answers (``query``'s JSON lines, ``--version``) print through none."""

    def __init__(self, stderr: bool) -> None:
        self._stderr = stderr
        self._console: Console | None = None

    def __getattr__(self, name: str) -> Any:
        if self._console is None:
            from rich.console import Console

            self._console = Console(stderr=self._stderr, highlight=False, soft_wrap=True)
        return getattr(self._console, name)


out = cast("Console", _LazyConsole(stderr=False))
err = cast("Console", _LazyConsole(stderr=True))

_debug = False


def _line(text: str) -> None:
    err.print(text, markup=False, soft_wrap=True)


def _message(exc: Exception) -> str:
    """A click exception's message (``format_message``), or its text."""
    fmt = getattr(exc, "format_message", None)
    return str(fmt()) if callable(fmt) else str(exc)


def _flat(text: str) -> str:
    """*text* on one line (click's messages may hold newlines)."""
    return " ".join(text.split())


def _fail(message: str) -> None:
    _line(f"navreach: error: {_flat(message)}")
    raise typer.Exit(EXIT_ERROR)


def _run(action: Callable[[], None]) -> None:
    """Run a command's work: a navreach error is one line and exit 1; any other exception
    is a bug, one line with "please report" and exit 70 (the traceback with --debug)."""
    try:
        action()
    except NavreachError as exc:
        _fail(str(exc))
    except (typer.Exit, _ClickError, KeyboardInterrupt, Interrupted):
        raise
    except Exception as exc:
        if interruption() is not None:  # a signal that a library turned into another error
            raise Interrupted(interruption() or signal.SIGINT) from None
        if _debug:
            traceback.print_exc()
        _line(f"navreach: internal error: {type(exc).__name__}: {_flat(str(exc))[:300]}; {REPORT}")
        raise typer.Exit(EXIT_BUG) from None


def _version(value: bool) -> None:
    if value:
        out.print(f"navreach {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
    debug: bool = typer.Option(False, "--debug", help="Print the traceback of an internal error (a bug to report)."),
) -> None:
    """Exact R_k sets of discrete navigation problems, for legged-robot maneuvers."""
    global _debug
    _debug = debug


def _outputs(scenarios: list[Path], output: Path | None) -> list[Path]:
    """The result files of ``compute``: -o names the file of one scenario (``-``: standard
    output), or the folder (made if missing) of several."""
    if output is not None and is_stdout(output):
        if len(scenarios) > 1:
            raise typer.BadParameter("- (standard output) takes one result; with several scenarios give a folder", param_hint="-o/--output")
        _refuse_terminal("an HDF5 result file", "-o/--output")
        return [output]
    if output is not None and not output.is_dir():
        if len(scenarios) == 1:
            return [output]
        if output.exists() or output.suffix.lower() == ".h5":
            raise typer.BadParameter("names one file; with several scenarios give a folder (made if missing) or leave it out", param_hint="-o/--output")
    folder = output if output is not None else Path.cwd()
    targets = [folder / f"{s.stem}.h5" for s in scenarios]
    if len(set(targets)) < len(targets):
        raise typer.BadParameter("two scenario files have the same name and would write the same result file", param_hint="SCENARIOS")
    return targets


def _refuse_terminal(what: str, option: str) -> None:
    """Refuse to write *what* (binary data) to standard output when it is a terminal."""
    if sys.stdout.isatty():
        raise typer.BadParameter(f"- writes {what} to standard output, which is a terminal; redirect it (> FILE, | COMMAND) or give a file", param_hint=option)


def _refuse_stdout(output: Path | None, why: str, option: str = "-o/--output") -> None:
    """A usage error for ``-`` where the output is not one stream (*why* says what it is)."""
    if is_stdout(output):
        raise typer.BadParameter(f"cannot be - (standard output): {why}", param_hint=option)


def _reporter(streamed: bool) -> Console:
    """Where a command's messages go: standard error when standard output carries data."""
    return err if streamed else out


@app.command("run")
def run_command(
    scenario: Path = typer.Argument(..., metavar="SCENARIO", help="A scenario YAML file with a start key."),
    output: Path = typer.Option(Path("."), "-o", "--output", metavar="DIR", help="The folder for the result, the runs and the figure (made if missing)."),
    arithmetic: ArithmeticName = typer.Option(ArithmeticName.FLOAT, "--arithmetic", help="float or exact (GMP rationals)."),
    dpi: int = typer.Option(100, "--dpi", metavar="N", min=10, max=1200, help="Resolution of the PNG."),
) -> None:
    """The whole pipeline on one scenario: compute, simulate its start, draw the figure.

    The start is simulated with navreach and with the baseline that fails (max-accel
    toward the obstacle: max-decel for sigma = -1), and the Figure-6 pair is drawn into
    DIR/<stem>.png.
    """
    from .pipeline import run_scenario
    from .plotting.lean import lean_artists

    lean_artists()  # before matplotlib's artists are made (start time), as plot does

    _refuse_stdout(output, "run writes several files (the result, the runs and the figure) into a folder")

    def action() -> None:
        done = run_scenario(scenario, output, arithmetic.value, dpi)
        out.print(f"{scenario} -> {done.result}", markup=False)
        for i, (policy, path, outcome, strides) in enumerate(done.runs):
            count = f"{strides} stride" + ("" if strides == 1 else "s")
            hit = f" ({done.hits[i]})" if i < len(done.hits) and done.hits[i] is not None else ""
            out.print(f"  {policy}: {outcome}{hit} after {count} -> {path}", markup=False)
        if done.figure is None:
            out.print(f"  {done.note}", markup=False)
        else:
            out.print(f"  figure -> {done.figure}", markup=False)

    _run(action)


@app.command()
def compute(
    scenarios: list[Path] = typer.Argument(..., metavar="SCENARIO", help="Scenario YAML files, computed in turn."),
    output: Path | None = typer.Option(
        None, "-o", "--output", metavar="FILE|DIR|-",
        help="Result file (one scenario; - writes the HDF5 bytes to standard output) or a folder (made if missing). Default: <stem>.h5 here.",
    ),
    arithmetic: ArithmeticName = typer.Option(ArithmeticName.FLOAT, "--arithmetic", help="float or exact (GMP rationals)."),
    max_steps: int | None = typer.Option(None, "--max-steps", metavar="K", min=1, max=MAX_STEPS, help="Override the scenario's max_steps (K)."),
    nominal: bool = typer.Option(
        False, "--nominal", help="Ignore the scenario's disturbance key: the nominal sets, to compare with the robust ones."
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar and no summary."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON summary per result instead of the table (docs/summaries.md)."),
) -> None:
    """Compute R_0..R_K and the minimum-step partition, and write them to HDF5.

    A scenario with a disturbance key gets the robust sets C_0..C_K instead (unless
    --nominal is given).
    """
    from .frame import scenario_warnings
    from .problem import check_problem
    from .result import compute_reach, result_warnings
    from .scenario import load_scenario
    from .store import write_result
    from .summary import result_summary

    targets = _outputs(scenarios, output)
    streamed = is_stdout(output)
    if streamed and as_json:
        raise typer.BadParameter("-o - writes the result to standard output; the JSON summary needs it too: give a file", param_hint="--json")
    report = _reporter(streamed)

    def action() -> None:
        refuse_inputs_as_outputs(targets, scenarios)
        for target in targets:
            check_output_folder(target)
        loaded = [load_scenario(s) for s in scenarios]  # every file validated before any work
        if max_steps is not None:
            loaded = [s.with_max_steps(max_steps) for s in loaded]
        for scenario in loaded:
            check_problem(scenario)
        for scenario, target in zip(loaded, targets):
            for warning in scenario_warnings(scenario):
                err.print(f"navreach: warning: {scenario.source}: {warning}", markup=False)
            try:
                result = _compute_with_progress(compute_reach, scenario, arithmetic.value, quiet or as_json, nominal)
            except NavreachError as exc:  # a set the scenario's numbers make impossible: name the file
                if str(exc).startswith(f"{scenario.source}:"):
                    raise
                raise NavreachError(f"{scenario.source}: cannot compute the sets: {exc}") from None
            for warning in result_warnings(result):
                err.print(f"navreach: warning: {scenario.source}: {warning}", markup=False)
            write_result(result, target)
            if as_json:
                _print_json(result_summary(result, None if streamed else target))
            elif not quiet:
                _print_summary(result, target, report)

    _run(action)


def _compute_with_progress(compute_reach, scenario, arithmetic: str, quiet: bool, nominal: bool):
    if quiet or not err.is_terminal:
        return compute_reach(scenario, arithmetic, nominal=nominal)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn(f"{scenario.name} [{arithmetic}]"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=err, transient=True
    ) as bar:
        task = bar.add_task("k", total=scenario.max_steps)
        return compute_reach(scenario, arithmetic, progress=lambda report: bar.update(task, completed=report.k), nominal=nominal)


def _is_course(result) -> bool:
    from .result import CourseResult

    return isinstance(result, CourseResult)


def _course_stop_reason(result) -> str:
    sets = result.sets
    K = sets.K
    if sets.robust and sets.fixed_point:
        return f"stopped at k = {K}: every stage's C_{K} = C_{K - 1}, so the robust sets have stopped growing (fixed point)"
    if sets.fixed_point and sets.repeats is None:
        return f"stopped at k = {K}: every stage's R_{K} is empty, so every later R_k is empty (fixed point)"
    if sets.fixed_point:
        return f"stopped at k = {K}: every stage's R_{K} = R_{sets.repeats}, so no new R_k can appear (fixed point)"
    return f"computed up to K = {K} (max_steps) without reaching a fixed point"


def _is_heights(result) -> bool:
    from .result import HeightResult

    return isinstance(result, HeightResult)


def _heights_stop_reason(result) -> str:
    sets = result.sets
    K = sets.K
    if sets.robust and sets.fixed_point:
        return f"stopped at k = {K}: every height's C_{K} = C_{K - 1}, so the robust sets have stopped growing (fixed point)"
    if sets.fixed_point and sets.repeats is None:
        return f"stopped at k = {K}: every height's R_{K} is empty, so every later R_k is empty (fixed point)"
    if sets.fixed_point:
        return f"stopped at k = {K}: every height's R_{K} = R_{sets.repeats}, so no new R_k can appear (fixed point)"
    return f"computed up to K = {K} (max_steps) without reaching a fixed point (--max-steps goes further)"


def _is_course_heights(result) -> bool:
    from .result import CourseHeightResult

    return isinstance(result, CourseHeightResult)


def _stop_reason(result) -> str:
    if _is_course(result) or _is_course_heights(result):
        return _course_stop_reason(result)
    if _is_heights(result):
        return _heights_stop_reason(result)
    sets = result.sets
    if sets.robust and sets.fixed_point:
        return f"stopped at k = {sets.K}: C_{sets.K} = C_{sets.K - 1}, so the robust sets have stopped growing (fixed point)"
    if sets.fixed_point and sets.R[-1].is_empty():
        return f"stopped at k = {sets.K}: R_{sets.K} is empty, so every later R_k is empty (fixed point)"
    if sets.fixed_point:
        return f"stopped at k = {sets.K}: R_{sets.K} = R_{sets.repeats}, so no new R_k can appear (fixed point)"
    return f"computed up to K = {sets.K} (max_steps) without reaching a fixed point (--max-steps goes further)"


def _sets_table(R: Sequence[Any], P: Sequence[Any], E: Sequence[Any] | None = None, measure: str = "area") -> Table:
    """The table of k, R_k and P_k (pieces, *measure*, P's vertices) of a result or of
    one part of it (a stage, an apex-height mode); with *E* a robust one's: R holds the
    cumulative C_k, and E_k = C_k (-) W, where the controls land, has a column too."""
    from rich.table import Table

    table = Table(box=None, pad_edge=False)
    name = "R" if E is None else "C"
    for col in ["k", f"{name} pieces", f"{name} {measure}", "P pieces", f"P {measure}", "P vertices", *([] if E is None else [f"E {measure}"])]:
        table.add_column(col, justify="right")
    for k, (Rk, Pk) in enumerate(zip(R, P)):
        verts = sum(len(p.vertices) for p in Pk.pieces)
        row = [str(k), str(len(Rk)), f"{Rk.volume():.6g}", str(len(Pk)), f"{Pk.volume():.6g}", str(verts)]
        table.add_row(*row, *([] if E is None else [f"{E[k].volume():.6g}"]))
    return table


def _result_table(result) -> Table:
    measure = "area" if result.problem.system.n == 2 else "volume"
    return _sets_table(result.R, result.P, result.targets if result.robust else None, measure)


def _print_parts(parts: Sequence[Any], header: Callable[[Any], str], footer: Callable[[Any], str], out: Console = out) -> None:
    """Per part of a result (a stage of a course, a mode of apex heights): a *header*
    line, the part's table of R_k and P_k, a *footer* line."""
    for part in parts:
        out.print(header(part), markup=False)
        out.print(_sets_table(part.R, part.P, getattr(part.sets, "E", None)))  # an apex-height mode has no E
        out.print(footer(part), markup=False)


def _print_json(data: dict) -> None:
    """One machine-readable summary, one line of JSON on standard output."""
    sys.stdout.write(json.dumps(data, allow_nan=False) + "\n")
    sys.stdout.flush()


def _print_stages(result, out: Console = out) -> None:
    """Per stage: what it crosses, its R^(s)_k and P^(s)_k table and its deadlock set."""
    count = len(result.stages)

    def header(stage) -> str:
        crossed = "start" if stage.index == 0 else f"{result.stages[stage.index - 1].name} crossed"
        finish = "the course ends beyond it" if stage.index == count - 1 else f"then stage {stage.index + 1}"
        return (
            f"stage {stage.index}: {crossed}, {stage.name} next (direction {stage.problem.direction}), {finish}; "
            f"leap area {stage.leap.volume():.6g}, avoid area {stage.avoid.volume():.6g}"
        )

    def footer(stage) -> str:
        return (
            f"stage {stage.index} deadlock area {stage.deadlock.volume():.6g} ({len(stage.deadlock)} pieces): "
            f"{stage.name} alone can be crossed from {stage.sets.alone_won.volume():.6g}, "
            f"the course finished from {stage.won.volume():.6g}"
        )

    _print_parts(result.stages, header, footer, out)


def _print_heights(result, out: Console = out) -> None:
    """Per apex height: the heights it may go to, its R^h_k and P^h_k table, its winning area."""
    heights = result.heights

    def header(mode) -> str:
        nexts = ", ".join(f"{heights[j]:g}" for j in mode.transitions)
        return (
            f"height {mode.index}: apex at {mode.height:g} m, next apex at {nexts} m; "
            f"goal area {mode.goal.volume():.6g}, obstacle area {mode.obstacle.volume():.6g}"
        )

    def footer(mode) -> str:
        return f"height {mode.index} winning area {mode.won.volume():.6g} ({len(mode.won)} pieces)"

    _print_parts(result.modes, header, footer, out)


def _print_course_heights(result, out: Console = out) -> None:
    """Per stage and apex height: its R^(s,h)_k and P^(s,h)_k table and its deadlock set."""
    problem, sets, heights = result.problem, result.sets, result.heights
    for s, row in enumerate(sets.stages):
        for h, mode in enumerate(row):
            stage = problem.courses[h].stages[s]
            nexts = ", ".join(f"{heights[j]:g}" for j in problem.transitions[h])
            out.print(
                f"stage {s} at height {h}: {stage.name} next, apex at {heights[h]:g} m, next apex at {nexts} m; "
                f"leap area {stage.leap.volume():.6g}, avoid area {stage.avoid.volume():.6g}",
                markup=False,
            )
            out.print(_sets_table(mode.R, mode.P, mode.E))
            out.print(
                f"stage {s} at height {h} deadlock area {mode.deadlock.volume():.6g} ({len(mode.deadlock)} pieces), "
                f"the course finished from {mode.won.volume():.6g}",
                markup=False,
            )


def _print_summary(result, target: Path, out: Console = out) -> None:
    shown = "standard output" if is_stdout(target) else target
    out.print(f"{result.scenario.name}: {result.scenario.source} -> {shown}", markup=False)
    if _is_course_heights(result):
        _print_course_heights(result, out)
    elif _is_course(result):
        _print_stages(result, out)
    elif _is_heights(result):
        _print_heights(result, out)
    else:
        out.print(_result_table(result))
    out.print(f"{_stop_reason(result)}; {result.arithmetic} arithmetic, {result.seconds:.3f} s", markup=False)
    retries = getattr(result, "exact_retries", 0)
    if retries:
        out.print(f"{retries} cdd operations retried in exact arithmetic", markup=False)


def _sets_kind(result) -> str:
    W = result.problem.disturbance
    if W is None:
        if result.scenario.disturbance is not None:
            return "nominal (R_k; the scenario's disturbance was left out with --nominal)"
        return "nominal (R_k)"
    V = W.vertices.astype(float)
    names = result.scenario.state_names
    box = ", ".join(f"{n} in [{lo:g}, {hi:g}]" for n, lo, hi in zip(names, V.min(axis=0), V.max(axis=0)))
    return f"robust (C_k) against w in W, {len(V)} vertices, bounding box {box}"


@app.command()
def info(
    result_file: Path = typer.Argument(..., metavar="RESULT", help="A result file (.h5) written by navreach compute."),
    verify: bool = typer.Option(
        False, "--verify", help="Only check the file completely (layout, values, digests) and say what was verified."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON summary (sets per k, provenance, what was verified; docs/summaries.md)."),
) -> None:
    """Print the sets per k and the provenance of a result file."""
    from .store import verify_result

    def action() -> None:
        checked = verify_result(result_file)
        if as_json:
            from .summary import verified_summary

            _print_json(verified_summary(checked))
            return
        if verify:
            out.print(checked.summary(), markup=False)
            return
        result = checked.result
        sc = result.scenario
        from .result import result_warnings

        for warning in result_warnings(result):
            err.print(f"navreach: warning: {result_file}: {warning}", markup=False)
        if _is_course_heights(result):
            _print_course_heights(result)
            out.print(_stop_reason(result), markup=False)
            out.print(f"scenario: {sc.name} (hopper course with apex heights) from {sc.source}", markup=False)
            out.print(f"digest: {checked.status}", markup=False)
            out.print(f"arithmetic: {result.arithmetic}", markup=False)
            out.print(f"sets: {_course_height_sets_kind(result)}", markup=False)
            return
        if _is_course(result):
            _print_course_info(result)
            return
        if _is_heights(result):
            _print_height_info(result, checked.status)
            return
        out.print(_result_table(result))
        out.print(_stop_reason(result), markup=False)
        pb: Any = result.problem
        rows = [
            ("scenario", f"{sc.name} ({sc.kind}) from {sc.source}"),
            ("description", sc.description or "-"),
            ("scenario sha256", sc.sha256),
            ("digest", checked.status),
            ("arithmetic", result.arithmetic),
            ("max_steps", str(result.max_steps)),
            ("state", ", ".join(f"{n} [{u}]" if u else n for n, u in zip(sc.state_names, sc.units))),
            ("controls", ", ".join(sc.control_names)),
            ("G, O pieces", f"{len(pb.goal)}, {len(pb.obstacle)}"),
            ("sets", _sets_kind(result)),
            ("computed by", f"navreach {result.navreach_version} in {result.seconds:.3f} s"),
        ]
        for key, value in rows:
            out.print(f"{key}: {value}", markup=False)

    _run(action)


def _print_course_info(result) -> None:
    sc = result.scenario
    _print_stages(result)
    out.print(_stop_reason(result), markup=False)
    rows = [
        ("scenario", f"{sc.name} (hopper course) from {sc.source}"),
        ("description", sc.description or "-"),
        ("scenario sha256", sc.sha256),
        ("arithmetic", result.arithmetic),
        ("max_steps", str(result.max_steps)),
        ("state", ", ".join(f"{n} [{u}]" if u else n for n, u in zip(sc.state_names, sc.units))),
        ("controls", ", ".join(sc.control_names)),
        ("stages", ", ".join(f"{s.index}: {s.name} (direction {s.problem.direction})" for s in result.stages)),
        ("sets", _course_sets_kind(result)),
        ("computed by", f"navreach {result.navreach_version} in {result.seconds:.3f} s"),
    ]
    for key, value in rows:
        out.print(f"{key}: {value}", markup=False)


def _course_sets_kind(result) -> str:
    if not result.robust:
        if result.scenario.disturbance is not None:
            return "nominal course (R^(s)_k per stage; the scenario's disturbance was left out with --nominal)"
        return "nominal course (R^(s)_k per stage)"
    V = result.problem.disturbance.vertices.astype(float)
    names = result.scenario.state_names
    box = ", ".join(f"{n} in [{lo:g}, {hi:g}]" for n, lo, hi in zip(names, V.min(axis=0), V.max(axis=0)))
    return f"robust course (C^(s)_k and E^(s)_k per stage), W: {box}"


def _course_height_sets_kind(result) -> str:
    if not result.robust:
        if result.scenario.disturbance is not None:
            return "nominal (R^(s,h)_k per stage and apex height; the scenario's disturbance was left out with --nominal)"
        return "nominal (R^(s,h)_k per stage and apex height)"
    return f"robust (C^(s,h)_k and E^(s,h)_k per stage and apex height), W: {_box_of(result)}"


def _box_of(result) -> str:
    """The bounding box of the result's disturbance set W, per state component."""
    V = result.problem.disturbance.vertices.astype(float)
    names = result.scenario.state_names
    return ", ".join(f"{n} in [{lo:g}, {hi:g}]" for n, lo, hi in zip(names, V.min(axis=0), V.max(axis=0)))


def _height_sets_kind(result) -> str:
    if not result.robust:
        if result.scenario.disturbance is not None:
            return "nominal (R^h_k per apex height; the scenario's disturbance was left out with --nominal)"
        return "nominal (R^h_k per apex height)"
    V = result.problem.disturbance.vertices.astype(float)
    names = result.scenario.state_names
    box = ", ".join(f"{n} in [{lo:g}, {hi:g}]" for n, lo, hi in zip(names, V.min(axis=0), V.max(axis=0)))
    return f"robust (C^h_k and E^h_k per apex height), W: {box}"


def _print_height_info(result, status: str) -> None:
    sc = result.scenario
    _print_heights(result)
    out.print(_stop_reason(result), markup=False)
    change = sc.hopper.max_height_change
    rows = [
        ("scenario", f"{sc.name} (hopper with apex-height modes) from {sc.source}"),
        ("description", sc.description or "-"),
        ("scenario sha256", sc.sha256),
        ("digest", status),
        ("arithmetic", result.arithmetic),
        ("max_steps", str(result.max_steps)),
        ("state", ", ".join(f"{n} [{u}]" if u else n for n, u in zip(sc.state_names, sc.units)) + ", apex height [m]"),
        ("controls", ", ".join(sc.control_names) + ", next apex height"),
        ("apex heights", ", ".join(f"{y:g}" for y in result.heights) + (f" m, at most {change:g} m of change per stride" if change is not None else " m, any change")),
        ("sets", _height_sets_kind(result)),
        ("computed by", f"navreach {result.navreach_version} in {result.seconds:.3f} s"),
    ]
    for key, value in rows:
        out.print(f"{key}: {value}", markup=False)


def _read_heights(path: Path, command: str):
    """The apex-height result in *path*, for a command given a height option."""
    from .store import read_result

    result = read_result(path)
    if not _is_heights(result):
        raise QueryError(f"{path}: navreach {command} --height is for results with apex-height modes (hopper.apex_heights)")
    return result


@app.command()
def validate(
    scenarios: list[Path] = typer.Argument(..., metavar="SCENARIO", help="Scenario YAML files to check."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON summary per file (docs/summaries.md) instead of the ok line."),
) -> None:
    """Check scenario files without computing anything."""
    from .frame import scenario_warnings
    from .precheck import check_scenario_sets
    from .scenario import load_scenario

    def action() -> None:
        for path in scenarios:
            scenario = load_scenario(path)
            check_scenario_sets(scenario)
            for warning in scenario_warnings(scenario):
                err.print(f"navreach: warning: {scenario.source}: {warning}", markup=False)
            if as_json:
                from .summary import scenario_summary

                _print_json(scenario_summary(scenario))
                continue
            if scenario.course is not None:
                names = ", ".join(ob.name if ob.name is not None else f"obstacle {i + 1}" for i, ob in enumerate(scenario.course))
                count = len(scenario.course)
                stages = f"{count} obstacle{'' if count == 1 else 's'}: {names}"
                robust = ", robust to its disturbance W" if scenario.disturbance is not None else ""
                out.print(f"{path}: ok (hopper course {scenario.name!r} of {stages}; K = {scenario.max_steps}{robust})", markup=False)
                continue
            if scenario.heights is not None:
                heights = ", ".join(f"{y:g}" for y in scenario.heights)
                robust = ", robust to its disturbance W" if scenario.disturbance is not None else ""
                out.print(f"{path}: ok (hopper {scenario.name!r} with apex heights {heights} m; K = {scenario.max_steps}{robust})", markup=False)
                continue
            robust = ", robust to its disturbance W" if scenario.disturbance is not None else ""
            out.print(f"{path}: ok ({scenario.kind} scenario {scenario.name!r}, K = {scenario.max_steps}{robust})", markup=False)

    _run(action)


@app.command()
def terrain(
    profile: Path = typer.Argument(..., metavar="PROFILE", help="A scan (.csv, header x,y) or a YAML file with a terrain key."),
    hopper: Path = typer.Option(..., "--hopper", metavar="HOPPER.yaml", help="A hopper mapping (leg_length optional) and optional gravity; a scenario will do."),
    output: Path = typer.Option(..., "-o", "--output", metavar="SCENARIO.yaml", help="The scenario or course to write."),
    plot: Path | None = typer.Option(None, "--plot", metavar="FIG.png", help="Draw the profile, points, features and segments (.png, .pdf, .svg)."),
    threshold: float = typer.Option(0.02, "--threshold", metavar="T", help="How far (m) the profile must leave the ground level to be an obstacle."),
    direction: int = typer.Option(1, "--direction", metavar="SIGMA", help="sigma: 1 to cross forwards in x, -1 backwards."),
    speed: float = typer.Option(1.5, "--speed", metavar="V", help="The apex speed bound of the domain (m/s); the ground run is a stride at it."),
    max_steps: int = typer.Option(30, "--max-steps", metavar="K", min=1, max=MAX_STEPS, help="K of the written scenario."),
    bin_width: float = typer.Option(0.02, "--bin-width", metavar="W", help="A scan's bin width in x (m)."),
    quantile: float = typer.Option(0.9, "--quantile", metavar="Q", help="A scan bin's height: this quantile of its returns."),
    max_dropout: float = typer.Option(0.05, "--max-dropout", metavar="D", help="A scan's widest run of no returns (m) that is still ground."),
) -> None:
    """Find the obstacles of a terrain and write them as a scenario (one) or a course."""
    from .terrain import ScanRule
    from .terrain_scenario import write_terrain_scenario

    def action() -> None:
        rule = ScanRule(bin_width=bin_width, quantile=quantile, max_dropout=max_dropout)
        made = write_terrain_scenario(
            profile, hopper, output, plot, threshold=threshold, direction=direction, speed=speed, max_steps=max_steps, rule=rule
        )
        found = made.detection
        report = err if is_stdout(output) else out  # the scenario itself may be on stdout
        for feature in found.features:
            report.print(feature.describe(found.apex_height, found.leg_length), markup=False)
        kind = "course" if len(found.features) > 1 else "scenario"
        report.print(f"{profile} -> {output} ({kind} of {len(found.features)} obstacle{'s' if len(found.features) != 1 else ''})", markup=False)
        if plot is not None:
            report.print(f"  figure -> {plot}", markup=False)

    _run(action)


@app.command(context_settings={"ignore_unknown_options": True})
def query(
    result_file: Path = typer.Argument(..., metavar="RESULT", help="A result file (.h5) written by navreach compute."),
    state: list[str] | None = typer.Argument(
        None, metavar="STATE", help="States, their components in order (x xdot for the hopper); several states one after another."
    ),
    points: Path | None = typer.Option(
        None, "--points", metavar="FILE|-",
        help="CSV file of states, with a header naming the components (any order; optional stage column for a course, height column with apex-height modes); - reads standard input.",
    ),
    stage: int | None = typer.Option(None, "--stage", metavar="S", help="The stage of the states in an obstacle course (0 to n-1). Default: 0."),
    height: float | None = typer.Option(
        None, "--height", metavar="Y", help="Apex-height modes: the apex height of the states, m (default: the lowest)."
    ),
) -> None:
    """Region, minimum steps and control relation of states, one JSON object per line.

    With --points the file is read, answered and printed in chunks, so answers stream out
    as they are computed.  For an obstacle course each row also has the state's stage and
    the stage of the next apex, and steps count the strides to the end of the course.
    """
    from .query import iter_points_csv, iter_staged_points_csv, query_lines, states_from_tokens

    for token in state or []:
        if token.startswith("-") and not _is_number(token):
            raise typer.BadParameter(f"no such option: {token}", param_hint="STATE")
    if state and points is not None:
        raise typer.BadParameter("give a state or --points, not both", param_hint="STATE")
    if not state and points is None:
        raise typer.BadParameter("give a state (its components) or --points FILE.csv", param_hint="STATE")

    def action() -> None:
        from .problem import CourseProblem
        from .store import read_result

        result = read_result(result_file)
        if _is_course_heights(result):
            _query_course_heights(result, result_file, state, points, stage, height)
            return
        if height is not None:
            result = _read_heights(result_file, "query")
        if _is_heights(result):
            if stage is not None:
                raise typer.BadParameter("is for obstacle courses; this result has apex-height modes (see --height)", param_hint="--stage")
            _query_heights(result, result_file, state, points, height)
            return
        names = result.scenario.state_names
        count = len(result.problem.stages) if isinstance(result.problem, CourseProblem) else 1
        if stage is not None and not 0 <= stage < count:
            kind = f"a course of {count} obstacles has stages 0 to {count - 1}" if count > 1 else "a one-obstacle result has the one stage 0"
            raise typer.BadParameter(f"stage {stage} is out of range: {kind}", param_hint="--stage")
        chunks: Any
        if points is not None and count > 1:
            chunks = ((X, stage if S is None else S, S is not None) for X, S in iter_staged_points_csv(points, names, count))
        elif points is not None:
            chunks = ((X, stage, False) for X in iter_points_csv(points, names))
        else:
            assert state is not None
            chunks = [(states_from_tokens(state, names), stage, False)]
        for rows, stages, from_file in chunks:
            if from_file and stage is not None:
                raise QueryError(f"{points}: line 1: the file has a stage column: give --stage or the column, not both")
            lines = query_lines(result, rows, stages)  # type: ignore[arg-type]  # not a HeightResult here
            if lines:
                sys.stdout.write("\n".join(lines) + "\n")
                sys.stdout.flush()

    _run(action)


def _query_course_heights(result, result_file: Path, state: list[str] | None, points: Path | None, stage: int | None, height: float | None) -> None:
    """``navreach query`` of a course with apex heights: the states of one stage at one apex
    height (``--stage``, default 0; ``--height``, default the lowest), or a points file's in
    the modes of its ``stage`` and ``height`` columns."""
    from .courseheightcontrol import check_stage
    from .heightcontrol import height_index
    from .query import iter_course_height_points_csv, query_course_height_rows, states_from_tokens

    names = result.scenario.state_names
    s = 0 if stage is None else stage
    y = result.heights[0] if height is None else height
    try:
        check_stage(result, s)
    except QueryError as exc:
        raise QueryError(f"{result_file}: --stage: {exc}") from None
    try:
        height_index(result, y)
    except QueryError as exc:
        raise QueryError(f"{result_file}: --height: {exc}") from None
    chunks: Any
    if points is not None:
        chunks = iter_course_height_points_csv(points, names, len(result.sets.stages), result.heights)
    else:
        chunks = [(states_from_tokens(state or [], names), None, None)]
    for chunk, stages, heights in chunks:
        if stages is not None and stage is not None:
            raise QueryError(f"{points}: line 1: the file has a stage column: give --stage or the column, not both")
        if heights is not None and height is not None:
            raise QueryError(f"{points}: line 1: the file has a height column: give --height or the column, not both")
        rows = query_course_height_rows(result, chunk, s if stages is None else stages, y if heights is None else heights)
        lines = [json.dumps(report.to_json(), allow_nan=False) for report in rows]
        if lines:
            sys.stdout.write("\n".join(lines) + "\n")
            sys.stdout.flush()


def _query_heights(result, result_file: Path, state: list[str] | None, points: Path | None, height: float | None) -> None:
    """``navreach query`` of a result with apex-height modes: the states at one apex height
    (``--height``, default the lowest), or a points file's at the heights of its ``height``
    column."""
    from .heightcontrol import height_index
    from .query import iter_height_points_csv, query_height_rows, states_from_tokens

    names = result.scenario.state_names
    y = result.heights[0] if height is None else height
    try:
        height_index(result, y)
    except QueryError as exc:
        raise QueryError(f"{result_file}: --height: {exc}") from None
    chunks: Any
    if points is not None:
        chunks = iter_height_points_csv(points, names, result.heights)
    else:
        chunks = [(states_from_tokens(state or [], names), None)]
    for chunk, heights in chunks:
        if heights is not None and height is not None:
            raise QueryError(f"{points}: line 1: the file has a height column: give --height or the column, not both")
        rows = query_height_rows(result, chunk, y if heights is None else heights)
        lines = [json.dumps(report.to_json(), allow_nan=False) for report in rows]
        if lines:
            sys.stdout.write("\n".join(lines) + "\n")
            sys.stdout.flush()


@app.command()
def simulate(
    result_file: Path = typer.Argument(..., metavar="RESULT", help="A result file (.h5) written by navreach compute."),
    start: str | None = typer.Option(
        None, "--start", metavar="X,XDOT|X,XDOT,HEIGHT",
        help="The start apex state, comma-separated (X,XDOT for the hopper; with apex-height modes also its apex height, else start.height, else the lowest). Default: the scenario's start.",
    ),
    policy: Policy = typer.Option(Policy.NAVREACH, "--policy", help="How u is chosen each stride."),
    steps: int | None = typer.Option(None, "--steps", metavar="N", min=0, max=MAX_STRIDES, help="The most strides to take. Default: K + 10."),
    noise: str | None = typer.Option(
        None, "--noise", metavar="SX,SXDOT|W", help="Apex noise: half-widths, comma-separated (SX,SXDOT), or W for the scenario's disturbance set."
    ),
    noise_mode: NoiseMode = typer.Option(
        NoiseMode.UNIFORM, "--noise-mode", help="uniform (in the noise set), vertices (a random vertex) or adversarial (the worst vertex)."
    ),
    seed: int = typer.Option(0, "--seed", metavar="S", min=0, max=MAX_SEED, help="Seed of the noise and of relation-random."),
    trials: int | None = typer.Option(None, "--trials", metavar="N", min=1, max=MAX_TRIALS, help="Run N trials and print a Monte Carlo summary instead of the strides."),
    output: Path | None = typer.Option(
        None, "-o", "--output", metavar="FILE|-",
        help="Write the run as JSON to this file (with --trials: the summary); - writes it to standard output and the strides to standard error.",
    ),
    stage: int | None = typer.Option(
        None, "--stage", metavar="S", help="The stage of the start state in an obstacle course (0 to n-1). Default: the scenario's start.stage, else 0."
    ),
) -> None:
    """Run the closed loop apex to apex from a start state, one line per stride.

    An obstacle course is run stage by stage, to the end of the course; with apex-height
    modes each stride also picks the next apex height.
    With --trials N: N runs under the same noise, each with its own seeded stream, and a summary instead of the strides.
    """
    from .runs import write_run, write_summary
    from .simulate import simulate as run_closed_loop

    report = _reporter(is_stdout(output))

    def action() -> None:
        from .problem import CourseHeightProblem, CourseProblem

        refuse_inputs_as_outputs([output] if output is not None else [], [result_file])
        if output is not None:
            check_output_folder(output)
        from .store import read_result

        result = read_result(result_file)
        course = isinstance(result.problem, (CourseProblem, CourseHeightProblem))
        count = len(result.problem.stages) if isinstance(result.problem, (CourseProblem, CourseHeightProblem)) else 1
        if stage is not None and not 0 <= stage < count:
            kind = f"a course of {count} obstacles has stages 0 to {count - 1}" if count > 1 else "a one-obstacle result has the one stage 0"
            raise typer.BadParameter(f"stage {stage} is out of range: {kind}", param_hint="--stage")
        names = result.scenario.state_names
        height: float | None = None
        if start is not None and (_is_heights(result) or _is_course_heights(result)):
            count = len(start.split(","))
            if count not in (len(names), len(names) + 1):
                wanted = ",".join(names)
                raise QueryError(f"--start needs {len(names)} or {len(names) + 1} comma-separated numbers ({wanted}[,height]); got {count}: {start}")
            q = _numbers(start, "--start", [*names, "height"][:count])
            if count > len(names):
                height = q.pop()
                from .heightcontrol import height_index

                try:
                    height_index(result, height)  # type: ignore[arg-type]  # a HeightResult here
                except QueryError as exc:
                    raise QueryError(f"{result_file}: --start: {exc}") from None
        elif start is not None:
            q = _numbers(start, "--start", names)
        elif result.scenario.start is not None:
            q = list(result.scenario.start)
        else:
            raise QueryError(f"scenario {result.scenario.name!r} has no start key: give --start {','.join(n.upper() for n in names)}")
        amplitude = _noise_option(noise, names)
        if trials is not None:
            summary = _trials_with_progress(result, q, policy.value, trials, steps, amplitude, seed, noise_mode.value, stage, height)
            if output is not None:
                write_summary(summary, output)  # before any output, so that a failure prints one line only
            for line in _summary_lines(summary, names):
                report.print(line, markup=False)
            return
        run = run_closed_loop(result, q, policy.value, steps, amplitude, seed, noise_mode=noise_mode.value, stage=stage, height=height)
        if output is not None:
            write_run(run, output)  # before any output, so that a failure prints one line only
        for record in run.records:
            report.print(_stride_line(record, names, course), markup=False)
        strides = f"{run.strides} stride" + ("" if run.strides == 1 else "s")
        margins = [s.margin for s in run.records if s.margin is not None]
        least = f"; smallest margin {min(margins):.4g}" if margins else ""
        hit = f" ({run.hit})" if run.hit is not None else ""
        report.print(f"outcome: {run.outcome}{hit} after {strides}{least}", markup=False)

    _run(action)


def _noise_option(text: str | None, names):
    """``--noise``: None, the literal W (the scenario's disturbance set) or half-widths."""
    if text is None:
        return None
    if text.strip() == "W":
        return "W"
    if "," not in text and not _is_number(text.strip()):
        raise QueryError(f"--noise takes {len(names)} comma-separated half-widths ({','.join(names)}) or W (the scenario's disturbance set); got {text}")
    return _numbers(text, "--noise", names)


def _trials_with_progress(result, q, policy: str, trials: int, steps, noise, seed: int, noise_mode: str, stage: int | None = None, height: float | None = None):
    from .simulate import simulate_trials

    if not err.is_terminal:
        return simulate_trials(result, q, policy, trials, steps, noise, seed, noise_mode, stage=stage, height=height)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("trials"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=err, transient=True) as bar:
        task = bar.add_task("trials", total=trials)
        return simulate_trials(
            result, q, policy, trials, steps, noise, seed, noise_mode, on_trial=lambda i, run: bar.update(task, completed=i + 1), stage=stage, height=height
        )


def _summary_lines(summary, names) -> list[str]:
    """The Monte Carlo summary block of ``navreach simulate --trials``."""
    start = " ".join(f"{name}={value:.4f}" for name, value in zip(names, summary.start))
    if summary.noise is None:
        noise = "none"
    elif summary.noise == "W":
        noise = f"W (the scenario's disturbance set), {summary.noise_mode}"
    else:
        noise = ", ".join(f"{name} +-{value:g}" for name, value in zip(names, summary.noise)) + f", {summary.noise_mode}"
    counts = ", ".join(f"{name} {count}" for name, count in summary.counts.items())
    goal = summary.counts["goal"]
    if summary.stride_range is not None:
        low, median, high = summary.stride_range
        histogram = ", ".join(f"{strides}: {count}" for strides, count in summary.stride_histogram)
        strides = f"min {low}, median {median:g}, max {high} ({histogram})"
    else:
        strides = "- (no trial reached G)"
    margin = "-" if summary.worst_margin is None else f"{summary.worst_margin:.6g}"
    stage = f" (stage {summary.start_stage})" if summary.start_stage else ""
    if summary.start_height is not None:
        stage += f" at apex height {summary.start_height:g} m"
    lines = [
        f"trials: {summary.trials} from {start}{stage}, policy {summary.policy}, {summary.sets} sets, at most {summary.steps} strides",
        f"noise: {noise}, seed {summary.seed}",
        f"outcomes: {counts}",
        f"success rate: {summary.success_rate:.3f} ({goal} of {summary.trials} reach G)",
        f"strides to G: {strides}",
        f"worst margin: {margin}",
    ]
    if summary.hit_counts:
        lines.insert(3, "obstacles hit: " + ", ".join(f"{name} {count}" for name, count in summary.hit_counts.items()))
    return lines


def _numbers(text: str, option: str, names) -> list[float]:
    """Comma-separated numbers, one per state component, finite."""
    parts = text.split(",")

    def bad(flaw: VectorFlaw) -> QueryError:
        if flaw.kind is Flaw.LENGTH:
            return QueryError(f"{option} needs {len(names)} comma-separated numbers ({','.join(names)}); got {len(parts)}: {text}")
        if flaw.kind is Flaw.NOT_A_NUMBER:
            return QueryError(f"{option} values must be numbers; got {text}")
        return QueryError(f"{option} values must be finite numbers; got {text}")

    return list(parse_vector(parts, len(names), bad, text=True))


def _stride_line(stride, names, course: bool = False) -> str:
    state = " ".join(f"{name}={value:.4f}" for name, value in zip(names, stride.state))
    if course:
        state = f"stage={stride.stage} {state}"
    if stride.height is not None:
        state = f"{state} height={stride.height:g}"
    steps = "-" if stride.steps is None else str(stride.steps)
    if stride.u is None:
        u = "-"
    elif isinstance(stride.u, tuple):
        u = "(" + ", ".join(f"{v:.3f}" for v in stride.u) + ")"
    else:
        u = f"{stride.u:.3f}"
    margin = "" if stride.margin is None else f" margin={stride.margin:.4f}"
    return f"stride {stride.index}: {state} region={stride.region} steps={steps} u={u}{margin}"


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


@app.command()
def plot(
    result_file: Path = typer.Argument(..., metavar="RESULT", help="A result file (.h5) written by navreach compute."),
    output: Path | None = typer.Option(
        None, "-o", "--output", metavar="FIGURE|-",
        help="The figure: .png, .pdf or .svg; - writes the image to standard output. Default: <stem>.png here (<stem>-vs-<other stem>.png with --compare).",
    ),
    image_format: ImageFormat | None = typer.Option(
        None, "--format", help="The image format, whatever the suffix of -o. Default: from the suffix; png for -."
    ),
    kind: FigureKind | None = typer.Option(None, "--kind", help="funnel, sagittal or both. Default: both for a hopper, else funnel; funnel only with --compare."),
    runs: list[Path] | None = typer.Option(None, "--run", metavar="RUN.json", help="A run written by navreach simulate -o, drawn on top (repeatable)."),
    compare: Path | None = typer.Option(
        None, "--compare", metavar="OTHER.h5", help="A second result file: its funnel beside the first, same axes and colours of k (nominal vs robust, say)."
    ),
    compare_runs: list[Path] | None = typer.Option(
        None, "--compare-run", metavar="RUN.json", help="A run drawn on the --compare panel (repeatable); --run goes on the first."
    ),
    max_k: int | None = typer.Option(None, "--max-k", metavar="K", min=1, help="Draw the bands P_k only up to this k."),
    outlines: bool = typer.Option(False, "--outlines", help="Draw the outlines of the overlapping R_k instead of the P_k."),
    labels: bool = typer.Option(True, "--labels/--no-labels", help="Write k inside each band."),
    dpi: int | None = typer.Option(None, "--dpi", metavar="N", min=10, max=1200, help="Resolution of a PNG (default 100) and of an animation (default 60)."),
    animate: Path | None = typer.Option(
        None, "--animate", metavar="RUN.gif|RUN.mp4",
        help="Animate the --run runs: the sagittal hops and the apex state stepping down the bands, and x against time. With -o the figure is written too.",
    ),
) -> None:
    """Draw the funnel and the sagittal figure of a result, two funnels, or an animation.

    The apex-plane funnel and the sagittal-plane figure of a result, or the funnels of two
    results side by side (--compare), or runs animated (--animate).
    """
    from .plotting.lean import lean_artists

    lean_artists()  # before matplotlib's artists are made (start time)
    from .plotting.figure import save_figure
    from .runs import read_run

    if compare_runs and compare is None:
        raise typer.BadParameter("needs --compare OTHER.h5, the result of the panel it is drawn on", param_hint="--compare-run")
    if compare is not None and kind in (FigureKind.SAGITTAL, FigureKind.BOTH):
        raise typer.BadParameter(f"--compare draws the two funnels only, not {kind.value!r}; give --kind funnel or leave it out", param_hint="--kind")
    if animate is not None:
        if compare is not None:
            raise typer.BadParameter("an animation shows one result; draw the comparison without --animate", param_hint="--compare")
        if not runs:
            raise typer.BadParameter("needs --run RUN.json, the run to move", param_hint="--animate")
        if output is None and kind is not None:
            raise typer.BadParameter("chooses the figure of -o, and --animate without -o writes no figure", param_hint="--kind")
    _refuse_stdout(animate, "an animation is written to a .gif or .mp4 file", "--animate")
    streamed = is_stdout(output)
    fmt = image_format.value if image_format is not None else (ImageFormat.PNG.value if streamed else None)
    if streamed and fmt in (ImageFormat.PNG.value, ImageFormat.PDF.value):
        _refuse_terminal(f"{str(fmt).upper()} bytes", "-o/--output")
    given = output.suffix.lower() if output is not None and not streamed else ""
    if image_format is not None and given in (".png", ".pdf", ".svg") and given != f".{fmt}":
        raise typer.BadParameter(f"{fmt} does not match the suffix of {output}; leave --format out or change the suffix", param_hint="--format")
    suffix = f".{fmt}" if fmt is not None else ".png"
    default = f"{result_file.stem}-vs-{compare.stem}{suffix}" if compare is not None else f"{result_file.stem}{suffix}"
    target = output if output is not None else (Path(default) if animate is None else None)
    options = {"max_k": max_k, "outlines": outlines, "label_bands": labels}
    report = _reporter(streamed)

    def action() -> None:
        inputs = [result_file, *([compare] if compare is not None else []), *(runs or []), *(compare_runs or [])]
        written = [p for p in (target, animate) if p is not None]
        refuse_inputs_as_outputs(written, inputs)
        for path in written:
            check_output_folder(path)
        # A course draws its stages, apex-height modes their heights and a course with
        # apex heights its modes (stage, height) (compared and animated mode by mode too).
        from .store import read_result

        result = read_result(result_file)
        other = read_result(compare) if compare is not None else None
        if other is not None and _is_course_heights(result) != _is_course_heights(other):
            both_file, one_file = (result_file, compare) if _is_course_heights(result) else (compare, result_file)
            one = other if _is_course_heights(result) else result
            what = "a course" if _is_course(one) else "apex-height modes" if _is_heights(one) else "a one-obstacle result"
            raise NavreachError(
                f"{one_file}: cannot compare {what} with the course with apex heights in {both_file}: a course with apex heights is compared with a course with apex heights, mode by mode"
            )
        if other is not None and _is_heights(result) != _is_heights(other):
            modes_file, one_file = (result_file, compare) if _is_heights(result) else (compare, result_file)
            what = "a course" if _is_course(result) or _is_course(other) else "a one-height result"
            raise NavreachError(
                f"{one_file}: cannot compare {what} with the apex-height modes in {modes_file}: apex-height modes are compared with apex-height modes, height by height"
            )
        if other is not None and _is_course(result) != _is_course(other):
            course_file, one_file = (result_file, compare) if _is_course(result) else (compare, result_file)
            raise NavreachError(f"{one_file}: cannot compare a one-obstacle result with the course in {course_file}: a course is compared with a course, stage by stage")
        loaded = [read_run(path) for path in runs or []]
        loaded_other = [read_run(path) for path in compare_runs or []]
        if target is not None:
            figure = None if kind is None else kind.value
            save_figure(result, target, figure, loaded, 100 if dpi is None else dpi, other, loaded_other, fmt, **options)
            both = f"{result_file} and {compare}" if compare is not None else f"{result_file}"
            shown = f"standard output ({fmt})" if streamed else target
            report.print(f"{result.scenario.name}: {both} -> {shown}", markup=False)
        if animate is not None:
            from .plotting.animate import save_animation

            info = _animate_with_progress(save_animation, result, animate, loaded, dpi, options)
            report.print(f"{result.scenario.name}: {result_file} -> {animate} ({info.frames} frames, {info.seconds:.1f} s)", markup=False)

    _run(action)


def _animate_with_progress(save_animation, result, target: Path, runs, dpi: int | None, options: dict[str, Any]):
    if not err.is_terminal:
        return save_animation(result, target, runs, dpi, **options)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn(f"{target.name}: frames"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=err, transient=True) as bar:
        task = bar.add_task("frames", total=None)
        return save_animation(result, target, runs, dpi, progress=lambda i, n: bar.update(task, completed=i + 1, total=n), **options)


@app.command()
def export(
    result_file: Path = typer.Argument(..., metavar="RESULT", help="A result file (.h5) written by navreach compute."),
    output: Path | None = typer.Option(
        None, "-o", "--output", metavar="FILE|-", help="The file; - writes to standard output. Default: <stem>.<format> here."
    ),
    fmt: ExportFormat | None = typer.Option(
        None, "--format", help="json (any dimension), csv or geojson (planar states). Default: from the suffix of -o (.json, .csv, .geojson); json for - or no -o."
    ),
) -> None:
    """Write every set of a result as polygons for other tools (JSON, CSV, GeoJSON).

    D, G, O, each R_k and P_k (robust: C_k, E_k and P_k), with k and the piece's index
    (docs/export-formats.md).
    """
    from .export import SUFFIXES, export_sets

    if fmt is not None:
        chosen = fmt.value
    elif output is None or str(output) == "-":
        chosen = ExportFormat.JSON.value
    elif output.suffix.lower() in SUFFIXES:
        chosen = SUFFIXES[output.suffix.lower()]
    else:
        given = f"suffix {output.suffix!r}" if output.suffix else "no suffix"
        raise typer.BadParameter(f"cannot tell the format of {output} ({given}); give --format json, csv or geojson", param_hint="--format")
    target = output if output is not None else Path(f"{result_file.stem}.{chosen}")
    streamed = str(target) == "-"

    def action() -> None:
        if not streamed:
            refuse_inputs_as_outputs([target], [result_file])
            check_output_folder(target)

        from .store import read_result

        result = read_result(result_file)
        count = export_sets(result, target, chosen)
        if not streamed:
            pieces = f"{count} piece" + ("" if count == 1 else "s")
            out.print(f"{result.scenario.name}: {result_file} -> {target} ({chosen}, {pieces})", markup=False)

    _run(action)


@app.command("export-firmware")
def export_firmware(
    result_file: Path = typer.Argument(..., metavar="RESULT", help="A result file (.h5) written by navreach compute."),
    output: Path = typer.Option(..., "-o", "--output", metavar="DIR", help="The folder for <prefix>.h, <prefix>.c and <prefix>_report.json (made if missing)."),
    prefix: str = typer.Option(
        "navreach",
        "--prefix",
        metavar="NAME",
        help="Prefix of every C symbol and file name (lower-case letters, digits and single underscores, starting with a letter; at most 23 characters: "
        "16 for a course or apex heights, 9 for a course with apex heights).",
    ),
    precision: Precision = typer.Option(Precision.FLOAT, "--precision", help="Arithmetic of the generated C: float or double."),
) -> None:
    """Write the sets and the robust controller as a self-contained C99 module (for an
    obstacle course: one controller per stage behind <prefix>_course_control; for apex-height
    modes: one per apex height behind <prefix>_height_control; for a course with apex
    heights: one per stage and height behind <prefix>_course_height_control)."""
    from .firmware import export_firmware as _export
    from .store import read_result

    _refuse_stdout(output, "the firmware is several files (<prefix>.h, <prefix>.c, <prefix>_report.json) in a folder")

    def action() -> None:
        targets = [output / f"{prefix}{end}" for end in (".h", ".c", "_report.json")]
        refuse_inputs_as_outputs(targets, [result_file])
        check_output_folder(targets[0])
        # A course exports navreach_course_control, apex heights navreach_height_control,
        # a course with apex heights navreach_course_height_control.
        result = read_result(result_file)
        done = _export(result, output, prefix=prefix, precision=precision.value)
        out.print(f"{done.summary()} -> {output}", markup=False)

    _run(action)


@app.command()
def sweep(
    study: Path = typer.Argument(..., metavar="STUDY", help="A study file: a base scenario and axes over its keys (docs in navreach.sweep)."),
    output: Path = typer.Option(..., "-o", "--output", metavar="TABLE", help="The table, .parquet or .csv; rows already in it for the same scenarios are kept."),
    workers: int | None = typer.Option(None, "--workers", metavar="N", min=1, max=MAX_WORKERS, help="Local worker processes. Default: one per core."),
    scheduler: str | None = typer.Option(None, "--scheduler", metavar="ADDRESS", help="A running dask.distributed scheduler (tcp://host:8786) instead of the local pool."),
    arithmetic: ArithmeticName = typer.Option(ArithmeticName.FLOAT, "--arithmetic", help="float or exact (GMP rationals)."),
    flush_seconds: float | None = typer.Option(
        None, "--flush-seconds", metavar="S", min=0.0, max=3600.0, help="Write the table with the rows done so far at most this often (0: after every row). Default: 2 s."
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar and no summary."),
) -> None:
    """Compute every scenario of a design study, one table row each, on all local cores
    or on a dask cluster."""
    from .sweep_run import run_sweep

    if workers is not None and scheduler is not None:
        raise typer.BadParameter("the workers are the scheduler's with --scheduler; leave --workers out", param_hint="--workers")

    def action() -> None:
        done = _sweep_with_progress(run_sweep, study, output, workers, scheduler, arithmetic.value, flush_seconds, quiet)
        if not quiet:
            counts = ", ".join(f"{n} {status}" for status, n in done.counts.items() if n)
            work = f"{done.computed} computed on the {done.workers} ({done.compute_seconds:.1f} s of scenarios)" if done.computed else "nothing to compute"
            out.print(f"{study} -> {output}: {done.rows} rows ({counts or 'none'}); {work}, {done.reused} kept from the table; {done.seconds:.1f} s", markup=False)

    _run(action)


def _sweep_with_progress(run_sweep, study: Path, output: Path, workers, scheduler, arithmetic: str, flush_seconds: float | None, quiet: bool):
    if quiet or not err.is_terminal:
        return run_sweep(study, output, workers, scheduler, arithmetic, flush_seconds=flush_seconds)
    import time

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    columns = (TextColumn(study.name), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn())
    with Progress(*columns, console=err, transient=True) as bar:
        task = bar.add_task("rows", total=None, rate="")
        t0 = time.perf_counter()

        def report(p) -> None:
            computed = p.done - p.reused
            rate = f"{computed / (time.perf_counter() - t0):.1f} rows/s" if computed else ""
            bar.update(task, completed=p.done, total=p.total, rate=rate)

        return run_sweep(study, output, workers, scheduler, arithmetic, progress=report, flush_seconds=flush_seconds)


@app.command("plot-sweep")
def plot_sweep(
    table: Path = typer.Argument(..., metavar="TABLE", help="A table written by navreach sweep (.parquet or .csv)."),
    x: str = typer.Option(..., "--x", metavar="KEY", help="The axis across: a key path of the study, as in its table's columns."),
    y: str | None = typer.Option(None, "--y", metavar="KEY", help="The axis up (a heat map). Leave out for a line plot of the measure over --x."),
    measure: str = typer.Option(..., "--measure", metavar="NAME", help="A numeric column: area_winning, area_G, start0_steps, start0_margin, K, seconds, ..."),
    output: Path | None = typer.Option(None, "-o", "--output", metavar="FIG", help="The figure: .png, .pdf or .svg. Default: <stem>-<measure>.png here."),
    dpi: int = typer.Option(100, "--dpi", metavar="N", min=10, max=1200, help="Resolution of a PNG."),
    title: str | None = typer.Option(None, "--title", metavar="T", help="The figure's title. Default: the measure, the table and how many scenarios are feasible."),
    xlabel: str | None = typer.Option(None, "--xlabel", metavar="T", help="The label across. Default: the --x key."),
    ylabel: str | None = typer.Option(None, "--ylabel", metavar="T", help="The label up. Default: the --y key (the measure for a line)."),
    where: list[str] | None = typer.Option(None, "--where", metavar="CUT", help="KEY=VALUE: keep the rows where the axis KEY has this VALUE (repeatable), for a study of more axes."),
) -> None:
    """Draw a measure of a study over one or two of its axes, with the feasibility contour."""
    target = output if output is not None else Path(f"{table.stem}-{measure}.png")
    cuts: dict[str, float] = {}
    for item in where or []:
        key, sep, value = item.rpartition("=")
        if not sep or not key or not _is_number(value):
            raise typer.BadParameter(f"takes KEY=VALUE with a number for VALUE, got {item!r}", param_hint="--where")
        cuts[key.strip()] = float(value)

    def action() -> None:
        from .plotting.sweep import save_sweep_plot

        refuse_inputs_as_outputs([target], [table])
        done = save_sweep_plot(table, target, x, measure, y, dpi, title, xlabel, ylabel, cuts)
        out.print(f"{table} -> {target} ({done.cells} scenarios, {done.feasible} feasible)", markup=False)

    _run(action)


if __name__ == "__main__":  # pragma: no cover
    app()
