"""The ``navreach`` command line: parse arguments, call one library function, report.

Every :class:`~navreach.errors.NavreachError` becomes a one-line message on stderr and
exit code 1; usage errors exit with 2 (typer's convention).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Callable, List, Optional

import typer
from rich.console import Console
from rich.table import Table

from ._version import __version__
from .choices import ArithmeticName, FigureKind, NoiseMode, Policy, Precision
from .errors import NavreachError, QueryError
from .files import refuse_inputs_as_outputs
from .vectors import Flaw, VectorFlaw, parse_vector

app = typer.Typer(
    name="navreach",
    help="Exact reachable sets for discrete navigation problems (Duperret & Koditschek).",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
out = Console(highlight=False, soft_wrap=True)
err = Console(stderr=True, highlight=False, soft_wrap=True)


def _fail(message: str) -> None:
    err.print(f"navreach: error: {message}", markup=False)
    raise typer.Exit(1)


def _run(action: Callable[[], None]) -> None:
    try:
        action()
    except NavreachError as exc:
        _fail(str(exc))


def _version(value: bool) -> None:
    if value:
        out.print(f"navreach {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
) -> None:
    """Exact R_k sets of discrete navigation problems, for legged-robot maneuvers."""


def _outputs(scenarios: List[Path], output: Optional[Path]) -> List[Path]:
    if output is not None and not output.is_dir():
        if len(scenarios) > 1:
            raise typer.BadParameter("names one file; with several scenarios give a folder or leave it out", param_hint="-o/--output")
        return [output]
    folder = output if output is not None else Path.cwd()
    targets = [folder / f"{s.stem}.h5" for s in scenarios]
    if len(set(targets)) < len(targets):
        raise typer.BadParameter("two scenario files have the same name and would write the same result file", param_hint="SCENARIOS")
    return targets


@app.command()
def compute(
    scenarios: List[Path] = typer.Argument(..., help="Scenario YAML files, computed in turn."),
    output: Optional[Path] = typer.Option(
        None, "-o", "--output", help="Result file (one scenario) or an existing folder. Default: <stem>.h5 here."
    ),
    arithmetic: ArithmeticName = typer.Option(ArithmeticName.FLOAT, "--arithmetic", help="float or exact (GMP rationals)."),
    max_steps: Optional[int] = typer.Option(None, "--max-steps", min=1, help="Override the scenario's max_steps (K)."),
    nominal: bool = typer.Option(
        False, "--nominal", help="Ignore the scenario's disturbance key: the nominal sets, to compare with the robust ones."
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar and no summary."),
) -> None:
    """Compute R_0..R_K and the minimum-step partition, and write them to HDF5.

    A scenario with a disturbance key gets the robust sets C_0..C_K instead (unless
    --nominal is given).
    """
    from .problem import check_problem
    from .result import compute_reach
    from .scenario import load_scenario
    from .store import write_result

    targets = _outputs(scenarios, output)

    def action() -> None:
        refuse_inputs_as_outputs(targets, scenarios)
        loaded = [load_scenario(s) for s in scenarios]  # every file validated before any work
        if max_steps is not None:
            loaded = [s.with_max_steps(max_steps) for s in loaded]
        for scenario in loaded:
            check_problem(scenario)
        for scenario, target in zip(loaded, targets):
            for warning in scenario.warnings:
                err.print(f"navreach: warning: {scenario.source}: {warning}", markup=False)
            result = _compute_with_progress(compute_reach, scenario, arithmetic.value, quiet, nominal)
            write_result(result, target)
            if not quiet:
                _print_summary(result, target)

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
    if sets.fixed_point and sets.repeats is None:
        return f"stopped at k = {K}: every stage's R_{K} is empty, so every later R_k is empty (fixed point)"
    if sets.fixed_point:
        return f"stopped at k = {K}: every stage's R_{K} = R_{sets.repeats}, so no new R_k can appear (fixed point)"
    return f"computed up to K = {K} (max_steps) without reaching a fixed point"


def _stop_reason(result) -> str:
    if _is_course(result):
        return _course_stop_reason(result)
    sets = result.sets
    if sets.robust and sets.fixed_point:
        return f"stopped at k = {sets.K}: C_{sets.K} = C_{sets.K - 1}, so the robust sets have stopped growing (fixed point)"
    if sets.fixed_point and sets.R[-1].is_empty():
        return f"stopped at k = {sets.K}: R_{sets.K} is empty, so every later R_k is empty (fixed point)"
    if sets.fixed_point:
        return f"stopped at k = {sets.K}: R_{sets.K} = R_{sets.repeats}, so no new R_k can appear (fixed point)"
    return f"computed up to K = {sets.K} (max_steps) without reaching a fixed point"


def _sets_table(result) -> Table:
    table = Table(box=None, pad_edge=False)
    measure = "area" if result.problem.system.n == 2 else "volume"
    # A robust result's R holds the cumulative C_k; E_k = C_k (-) W is where controls land.
    name = "C" if result.robust else "R"
    columns = ["k", f"{name} pieces", f"{name} {measure}", "P pieces", f"P {measure}", "P vertices"]
    if result.robust:
        columns.append(f"E {measure}")
    for col in columns:
        table.add_column(col, justify="right")
    for k, (Rk, Pk) in enumerate(zip(result.R, result.P)):
        verts = sum(len(p.vertices) for p in Pk.pieces)
        row = [str(k), str(len(Rk)), f"{Rk.volume():.6g}", str(len(Pk)), f"{Pk.volume():.6g}", str(verts)]
        if result.robust:
            row.append(f"{result.targets[k].volume():.6g}")
        table.add_row(*row)
    return table


def _stage_table(stage) -> Table:
    table = Table(box=None, pad_edge=False)
    for col in ["k", "R pieces", "R area", "P pieces", "P area", "P vertices"]:
        table.add_column(col, justify="right")
    for k, (Rk, Pk) in enumerate(zip(stage.R, stage.P)):
        verts = sum(len(p.vertices) for p in Pk.pieces)
        table.add_row(str(k), str(len(Rk)), f"{Rk.volume():.6g}", str(len(Pk)), f"{Pk.volume():.6g}", str(verts))
    return table


def _print_stages(result) -> None:
    """Per stage: what it crosses, its R^(s)_k and P^(s)_k table and its deadlock set."""
    count = len(result.stages)
    for stage in result.stages:
        crossed = "start" if stage.index == 0 else f"{result.stages[stage.index - 1].name} crossed"
        finish = "the course ends beyond it" if stage.index == count - 1 else f"then stage {stage.index + 1}"
        out.print(
            f"stage {stage.index}: {crossed}, {stage.name} next (direction {stage.problem.direction}), {finish}; "
            f"leap area {stage.leap.volume():.6g}, avoid area {stage.avoid.volume():.6g}",
            markup=False,
        )
        out.print(_stage_table(stage))
        out.print(
            f"stage {stage.index} deadlock area {stage.deadlock.volume():.6g} ({len(stage.deadlock)} pieces): "
            f"{stage.name} alone can be crossed from {stage.sets.alone_won.volume():.6g}, "
            f"the course finished from {stage.won.volume():.6g}",
            markup=False,
        )


def _print_summary(result, target: Path) -> None:
    out.print(f"{result.scenario.name}: {result.scenario.source} -> {target}", markup=False)
    if _is_course(result):
        _print_stages(result)
    else:
        out.print(_sets_table(result))
    out.print(f"{_stop_reason(result)}; {result.arithmetic} arithmetic, {result.seconds:.3f} s", markup=False)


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
def info(result_file: Path = typer.Argument(..., help="A result file written by navreach compute.")) -> None:
    """Print the sets per k and the provenance of a result file."""
    from .store import read_result

    def action() -> None:
        result = read_result(result_file)
        sc = result.scenario
        if _is_course(result):
            _print_course_info(result)
            return
        out.print(_sets_table(result))
        out.print(_stop_reason(result), markup=False)
        pb = result.problem
        rows = [
            ("scenario", f"{sc.name} ({sc.kind}) from {sc.source}"),
            ("description", sc.description or "-"),
            ("scenario sha256", sc.sha256),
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
        ("sets", "nominal course (R^(s)_k per stage)"),
        ("computed by", f"navreach {result.navreach_version} in {result.seconds:.3f} s"),
    ]
    for key, value in rows:
        out.print(f"{key}: {value}", markup=False)


def _read_one_obstacle(path: Path, command: str):
    """The result in *path*, refused (UnsupportedError) if it is an obstacle course."""
    from .result import refuse_course
    from .store import read_result

    result = read_result(path)
    refuse_course(result, f"{path}: navreach {command}")
    return result


@app.command()
def validate(scenarios: List[Path] = typer.Argument(..., help="Scenario YAML files to check.")) -> None:
    """Check scenario files without computing anything."""
    from .problem import check_problem
    from .scenario import load_scenario

    def action() -> None:
        for path in scenarios:
            scenario = load_scenario(path)
            check_problem(scenario)
            for warning in scenario.warnings:
                err.print(f"navreach: warning: {scenario.source}: {warning}", markup=False)
            if scenario.course is not None:
                names = ", ".join(ob.name if ob.name is not None else f"obstacle {i + 1}" for i, ob in enumerate(scenario.course))
                count = len(scenario.course)
                stages = f"{count} obstacle{'' if count == 1 else 's'}: {names}"
                out.print(f"{path}: ok (hopper course {scenario.name!r} of {stages}; K = {scenario.max_steps})", markup=False)
                continue
            robust = ", robust to its disturbance W" if scenario.disturbance is not None else ""
            out.print(f"{path}: ok ({scenario.kind} scenario {scenario.name!r}, K = {scenario.max_steps}{robust})", markup=False)

    _run(action)


@app.command(context_settings={"ignore_unknown_options": True})
def query(
    result_file: Path = typer.Argument(..., help="A result file written by navreach compute."),
    state: Optional[List[str]] = typer.Argument(None, help="One state, its components in order (x xdot for the hopper)."),
    points: Optional[Path] = typer.Option(None, "--points", help="CSV file of states, with a header naming the components."),
) -> None:
    """Region, minimum steps and control relation of states, one JSON object per line."""
    from .query import query_states, read_points_csv

    for token in state or []:
        if token.startswith("-") and not _is_number(token):
            raise typer.BadParameter(f"no such option: {token}", param_hint="STATE")
    if state and points is not None:
        raise typer.BadParameter("give a state or --points, not both", param_hint="STATE")
    if not state and points is None:
        raise typer.BadParameter("give a state (its components) or --points FILE.csv", param_hint="STATE")

    def action() -> None:
        result = _read_one_obstacle(result_file, "query")
        names = result.scenario.state_names
        if points is not None:
            states = read_points_csv(points, names)
        else:
            assert state is not None
            states = [_state_numbers(state, names)]
        for report in query_states(result, states):
            sys.stdout.write(json.dumps(report.to_json()) + "\n")

    _run(action)


def _state_numbers(tokens: List[str], names) -> List[float]:
    """The STATE argument of ``navreach query``: one number per state component, finite."""

    def bad(flaw: VectorFlaw) -> QueryError:
        if flaw.kind is Flaw.LENGTH:
            return QueryError(f"a state has {len(names)} numbers ({' '.join(names)}); got {len(tokens)}")
        if flaw.kind is Flaw.NOT_A_NUMBER:
            return QueryError(f"state components must be numbers; got {' '.join(tokens)}")
        return QueryError("state components must be finite numbers")

    return list(parse_vector(tokens, len(names), bad, text=True))


@app.command()
def simulate(
    result_file: Path = typer.Argument(..., help="A result file written by navreach compute."),
    start: str = typer.Option(..., "--start", help="The start apex state, comma-separated (X,XDOT for the hopper)."),
    policy: Policy = typer.Option(Policy.NAVREACH, "--policy", help="How u is chosen each stride."),
    steps: Optional[int] = typer.Option(None, "--steps", min=0, help="The most strides to take. Default: K + 10."),
    noise: Optional[str] = typer.Option(
        None, "--noise", help="Apex noise: half-widths, comma-separated (SX,SXDOT), or W for the scenario's disturbance set."
    ),
    noise_mode: NoiseMode = typer.Option(
        NoiseMode.UNIFORM, "--noise-mode", help="uniform (in the noise set), vertices (a random vertex) or adversarial (the worst vertex)."
    ),
    seed: int = typer.Option(0, "--seed", min=0, help="Seed of the noise and of relation-random."),
    trials: Optional[int] = typer.Option(None, "--trials", min=1, help="Run N trials and print a Monte Carlo summary instead of the strides."),
    output: Optional[Path] = typer.Option(
        None, "-o", "--output", help="Write the run as JSON to this file (with --trials: the summary)."
    ),
) -> None:
    """Run the closed loop apex to apex from a start state, one line per stride.

    With --trials N: N runs under the same noise, each with its own seeded stream, and a summary instead of the strides.
    """
    from .runs import write_run, write_summary
    from .simulate import simulate as run_closed_loop

    def action() -> None:
        refuse_inputs_as_outputs([output] if output is not None else [], [result_file])
        result = _read_one_obstacle(result_file, "simulate")
        names = result.scenario.state_names
        q = _numbers(start, "--start", names)
        amplitude = _noise_option(noise, names)
        if trials is not None:
            summary = _trials_with_progress(result, q, policy.value, trials, steps, amplitude, seed, noise_mode.value)
            if output is not None:
                write_summary(summary, output)  # before any output, so that a failure prints one line only
            for line in _summary_lines(summary, names):
                out.print(line, markup=False)
            return
        run = run_closed_loop(result, q, policy.value, steps, amplitude, seed, noise_mode=noise_mode.value)
        if output is not None:
            write_run(run, output)  # before any output, so that a failure prints one line only
        for stride in run.records:
            out.print(_stride_line(stride, names), markup=False)
        count = f"{run.strides} stride" + ("" if run.strides == 1 else "s")
        out.print(f"outcome: {run.outcome} after {count}", markup=False)

    _run(action)


def _noise_option(text: Optional[str], names):
    """``--noise``: None, the literal W (the scenario's disturbance set) or half-widths."""
    if text is None:
        return None
    if text.strip() == "W":
        return "W"
    if "," not in text and not _is_number(text.strip()):
        raise QueryError(f"--noise takes {len(names)} comma-separated half-widths ({','.join(names)}) or W (the scenario's disturbance set); got {text}")
    return _numbers(text, "--noise", names)


def _trials_with_progress(result, q, policy: str, trials: int, steps, noise, seed: int, noise_mode: str):
    from .simulate import simulate_trials

    if not err.is_terminal:
        return simulate_trials(result, q, policy, trials, steps, noise, seed, noise_mode)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("trials"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=err, transient=True) as bar:
        task = bar.add_task("trials", total=trials)
        return simulate_trials(result, q, policy, trials, steps, noise, seed, noise_mode, on_trial=lambda i, run: bar.update(task, completed=i + 1))


def _summary_lines(summary, names) -> List[str]:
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
    return [
        f"trials: {summary.trials} from {start}, policy {summary.policy}, {summary.sets} sets, at most {summary.steps} strides",
        f"noise: {noise}, seed {summary.seed}",
        f"outcomes: {counts}",
        f"success rate: {summary.success_rate:.3f} ({goal} of {summary.trials} reach G)",
        f"strides to G: {strides}",
        f"worst margin: {margin}",
    ]


def _numbers(text: str, option: str, names) -> List[float]:
    """Comma-separated numbers, one per state component, finite."""
    parts = text.split(",")

    def bad(flaw: VectorFlaw) -> QueryError:
        if flaw.kind is Flaw.LENGTH:
            return QueryError(f"{option} needs {len(names)} comma-separated numbers ({','.join(names)}); got {len(parts)}: {text}")
        if flaw.kind is Flaw.NOT_A_NUMBER:
            return QueryError(f"{option} values must be numbers; got {text}")
        return QueryError(f"{option} values must be finite numbers; got {text}")

    return list(parse_vector(parts, len(names), bad, text=True))


def _stride_line(stride, names) -> str:
    state = " ".join(f"{name}={value:.4f}" for name, value in zip(names, stride.state))
    steps = "-" if stride.steps is None else str(stride.steps)
    if stride.u is None:
        u = "-"
    elif isinstance(stride.u, tuple):
        u = "(" + ", ".join(f"{v:.3f}" for v in stride.u) + ")"
    else:
        u = f"{stride.u:.3f}"
    return f"stride {stride.index}: {state} region={stride.region} steps={steps} u={u}"


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


@app.command()
def plot(
    result_file: Path = typer.Argument(..., help="A result file written by navreach compute."),
    output: Optional[Path] = typer.Option(
        None, "-o", "--output", help="The figure: .png, .pdf or .svg. Default: <stem>.png here (<stem>-vs-<other stem>.png with --compare)."
    ),
    kind: Optional[FigureKind] = typer.Option(None, "--kind", help="funnel, sagittal or both. Default: both for a hopper, else funnel; funnel only with --compare."),
    runs: Optional[List[Path]] = typer.Option(None, "--run", help="A run written by navreach simulate -o, drawn on top (repeatable)."),
    compare: Optional[Path] = typer.Option(
        None, "--compare", help="A second result file: its funnel beside the first, same axes and colours of k (nominal vs robust, say)."
    ),
    compare_runs: Optional[List[Path]] = typer.Option(
        None, "--compare-run", help="A run drawn on the --compare panel (repeatable); --run goes on the first."
    ),
    max_k: Optional[int] = typer.Option(None, "--max-k", min=1, help="Draw the bands P_k only up to this k."),
    outlines: bool = typer.Option(False, "--outlines", help="Draw the outlines of the overlapping R_k instead of the P_k."),
    labels: bool = typer.Option(True, "--labels/--no-labels", help="Write k inside each band."),
    dpi: int = typer.Option(100, "--dpi", min=10, max=1200, help="Resolution of a PNG."),
) -> None:
    """Draw the apex-plane funnel and the sagittal-plane figure of a result, or the funnels
    of two results side by side (--compare)."""
    from .plotting import save_figure
    from .runs import read_run

    if compare_runs and compare is None:
        raise typer.BadParameter("needs --compare OTHER.h5, the result of the panel it is drawn on", param_hint="--compare-run")
    if compare is not None and kind in (FigureKind.SAGITTAL, FigureKind.BOTH):
        raise typer.BadParameter(f"--compare draws the two funnels only, not {kind.value!r}; give --kind funnel or leave it out", param_hint="--kind")
    default = f"{result_file.stem}-vs-{compare.stem}.png" if compare is not None else f"{result_file.stem}.png"
    target = output if output is not None else Path(default)

    def action() -> None:
        inputs = [result_file, *([compare] if compare is not None else []), *(runs or []), *(compare_runs or [])]
        refuse_inputs_as_outputs([target], inputs)
        result = _read_one_obstacle(result_file, "plot")
        other = _read_one_obstacle(compare, "plot") if compare is not None else None
        loaded = [read_run(path) for path in runs or []]
        loaded_other = [read_run(path) for path in compare_runs or []]
        figure = None if kind is None else kind.value
        save_figure(result, target, figure, loaded, dpi, other, loaded_other, max_k=max_k, outlines=outlines, label_bands=labels)
        both = f"{result_file} and {compare}" if compare is not None else f"{result_file}"
        out.print(f"{result.scenario.name}: {both} -> {target}", markup=False)

    _run(action)


@app.command("export-firmware")
def export_firmware(
    result_file: Path = typer.Argument(..., help="A result file written by navreach compute."),
    output: Path = typer.Option(..., "-o", "--output", help="The folder for <prefix>.h, <prefix>.c and <prefix>_report.json."),
    prefix: str = typer.Option("navreach", "--prefix", help="Prefix of every C symbol and file name (lower-case letters, digits and single underscores, starting with a letter; at most 23 characters)."),
    precision: Precision = typer.Option(Precision.FLOAT, "--precision", help="Arithmetic of the generated C: float or double."),
) -> None:
    """Write the sets and the robust controller as a self-contained C99 module."""
    from .firmware import export_firmware as _export

    def action() -> None:
        refuse_inputs_as_outputs([output / f"{prefix}{end}" for end in (".h", ".c", "_report.json")], [result_file])
        result = _read_one_obstacle(result_file, "export-firmware")
        done = _export(result, output, prefix=prefix, precision=precision.value)
        out.print(f"{done.summary()} -> {output}", markup=False)

    _run(action)


if __name__ == "__main__":  # pragma: no cover
    app()
