"""The ``pidexp`` command line: argument handling only (see pidexp.orchestration.experiment)."""

from __future__ import annotations

import contextlib
import functools
import errno
import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NoReturn, Optional

import typer
from typer.core import TyperGroup

from pidexp.errors import ConfigError, ExperimentError, PidexpError, RunInterrupted

# OS errors that say the input (a path, a name) is at fault: exit 2, as for bad input
INPUT_ERRNOS = {errno.ENOENT, errno.ENOTDIR, errno.EISDIR, errno.EEXIST, errno.EACCES,
                errno.EPERM, errno.EROFS, errno.ENAMETOOLONG, errno.ELOOP, errno.EINVAL}


def _one_line(text: Any) -> str:
    return " ".join(str(text).split())


class _OneLineErrors(TyperGroup):
    """Usage errors (an unknown option, a missing argument) as one line ``error: ...`` and
    exit 2, not a box; any other error escaping a command as one line too (exit 1;
    ``PIDEXP_TRACEBACK=1`` shows the traceback instead).

    Click's exceptions are recognised by what they have (``format_message``, an integer
    ``exit_code``): typer >= 0.20 raises those of its own copy of click."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True,
             **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode, **extra)
        try:
            code = super().main(args, prog_name, complete_var, False, **extra)
        except Exception as exc:  # noqa: BLE001 (never a traceback on the command line)
            if type(exc).__name__ == "NoArgsIsHelpError":
                exc.show()  # `pidexp` alone: the help
                sys.exit(exc.exit_code)
            if callable(getattr(exc, "format_message", None)) and isinstance(
                getattr(exc, "exit_code", None), int
            ):
                ctx = getattr(exc, "ctx", None)
                hint = f" ({ctx.command_path} --help)" if ctx is not None else ""
                typer.echo(f"error: {_one_line(exc.format_message())}{hint}", err=True)
                sys.exit(exc.exit_code)
            if type(exc).__name__ == "Abort":
                typer.echo("error: aborted", err=True)
                sys.exit(1)
            if os.environ.get("PIDEXP_TRACEBACK"):
                raise
            typer.echo(f"error: internal error: {type(exc).__name__}: {_one_line(exc)} "
                       "(PIDEXP_TRACEBACK=1 shows where)", err=True)
            sys.exit(1)
        sys.exit(code or 0)


app = typer.Typer(
    cls=_OneLineErrors,
    help="Reproduce Xin et al. (ICRA 2018) projected-inverse-dynamics experiments in MuJoCo.",
    add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help text as written: units in brackets ("[s]") stay visible
)


def _fail(exc: PidexpError | OSError) -> NoReturn:
    """Print ``error: <message>`` on stderr; exit 2 for bad input (an OS error about a
    path or name included), 128 + signal when interrupted, 1 otherwise."""
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        typer.echo(f"error: {where}{_one_line(exc.strerror or exc)}", err=True)
        raise typer.Exit(2 if exc.errno in INPUT_ERRNOS else 1)
    typer.echo(f"error: {_one_line(exc)}", err=True)
    if isinstance(exc, RunInterrupted):
        raise typer.Exit(exc.exit_code)
    raise typer.Exit(2 if isinstance(exc, (ConfigError, ExperimentError)) else 1)


@contextlib.contextmanager
def _errors() -> Iterator[None]:
    """A pidexp or OS error inside the block: one line and the exit code of `_fail`."""
    try:
        yield
    except (PidexpError, OSError) as exc:
        _fail(exc)


def _out_folder(out: Optional[str]) -> Optional[Path]:
    """--out as a path; an empty one is refused (it would write into the working folder)."""
    if out is None:
        return None
    if not out.strip():
        _fail(ConfigError(f"--out {out!r}: empty: give a folder for the results"))
    return Path(out)


def _sim_bars():
    from pidexp.progress import sim_bars  # lazy (both bars): rich only when something runs
    return sim_bars()


def _run_bar(label: str):
    from pidexp.progress import run_bar
    return run_bar(label)


def _report_unfinished(variant_dirs: dict[str, Path], indent: str = "") -> int:
    """One line per run that is not complete; 1 if there is one, else 0."""
    from pidexp.orchestration.rundir import unfinished_runs

    unfinished = unfinished_runs(variant_dirs)
    for name, what in unfinished.items():
        typer.echo(f"{indent}{name}: {what}")
    return 1 if unfinished else 0


@app.command("list")
def list_configs(
    configs: Path = typer.Option(Path("configs"), "--configs", help="Folder searched recursively."),
) -> None:
    """One line per experiment YAML: name and description."""
    from pidexp.config import load_config

    if not configs.is_dir():
        _fail(ExperimentError(f"{configs}: no such folder"))
    files = sorted(p for p in configs.rglob("*") if p.suffix in (".yaml", ".yml") and p.is_file())
    loaded, bad = [], False
    for path in files:
        try:
            loaded.append(load_config(path))
        except PidexpError as exc:
            typer.echo(f"error: {exc}", err=True)
            bad = True
    width = max((len(cfg.name) for cfg in loaded), default=0)
    for cfg in loaded:
        typer.echo(f"{cfg.name:<{width}}  {cfg.description}".rstrip())
    if bad:
        raise typer.Exit(2)


@app.command()
def run(
    configs: list[Path] = typer.Argument(..., metavar="CONFIG", help="Experiment YAML files."),
    out: Optional[str] = typer.Option(None, "--out", help="Experiment folder (one CONFIG only)."),
    overrides: list[str] = typer.Option([], "--set", help="dotted.key=value (YAML value)."),
    variant: Optional[str] = typer.Option(None, "--variant", help="Run only this variant."),
    duration: Optional[float] = typer.Option(None, "--duration", help="Simulated time [s]."),
    short: bool = typer.Option(False, "--quick", help="Run the short CI horizon ci.duration."),
    render: bool = typer.Option(
        False, "--render", help="Render snapshots / video as the config's render: block says."
    ),
    workers: int = typer.Option(
        1, "--workers", min=1, help="Runs at once (processes); every variant is one run."
    ),
) -> None:
    """Simulate experiments, draw their figures and judge their expectations."""
    from pidexp.orchestration.experiment import plan_experiments, run_experiment, run_experiments

    if render:
        overrides = [*overrides, "render.enabled=true"]
    with _errors():
        if short and duration is not None:
            raise ConfigError("--quick and --duration exclude each other")
        plans = plan_experiments(configs, _out_folder(out), overrides, variant, duration, short)
    for note in (note for plan in plans for note in plan.notes):
        typer.echo(f"note: {note}")
    code = 0
    if workers > 1:
        with _errors():
            done = run_experiments(plans, workers, typer.echo)
    for i, plan in enumerate(plans):
        cfg = plan.cfg
        with _errors():
            if workers > 1:
                verdict, paths = done[i]
            else:
                with _sim_bars() as factory:
                    verdict, paths = run_experiment(cfg, plan.exp_dir, factory, plan.only)
        typer.echo(f"{cfg.name}: figure {paths.figure}, verdict {paths.verdict}")
        for line in verdict.summary_lines():
            typer.echo(f"  {line}")
        code = max(code, verdict.exit_code, _report_unfinished(paths.variant_dirs, "  "))
    raise typer.Exit(code)


@app.command()
def plot(run_dir: Path = typer.Argument(..., help="Experiment folder of a finished run.")) -> None:
    """Re-draw an experiment's figure from its CSVs, without simulating."""
    from pidexp.orchestration.rundir import plot_run_dir

    with _errors():
        typer.echo(str(plot_run_dir(run_dir)))


@app.command()
def check(run_dir: Path = typer.Argument(..., help="Experiment folder of a finished run.")) -> None:
    """Re-evaluate the expectations from metrics.json; exit 0 when all hold.

    A variant folder whose results were made by another config than the experiment's
    (stale) counts as not run."""
    from pidexp.orchestration.rundir import check_run_dir, unfinished_runs

    with _errors():
        checked = check_run_dir(run_dir)
    for line in checked.verdict.summary_lines():
        typer.echo(line)
    unfinished = unfinished_runs(dict.fromkeys(checked.metrics), checked.metrics)
    for name, what in unfinished.items():
        typer.echo(f"{name}: {what}")
    for note in checked.notes:
        typer.echo(f"note: {note}")
    typer.echo(f"verdict {checked.verdict_path}")
    raise typer.Exit(max(checked.verdict.exit_code, 1 if unfinished else 0))


@app.command()
def sweep(
    config: Path = typer.Argument(..., help="Experiment or study YAML (its sweep: block)."),
    grid: list[str] = typer.Option([], "--grid", help="dotted.key=v1,v2,... (YAML values)."),
    workers: int = typer.Option(1, "--workers", min=1, help="Runs at once."),
    backend: str = typer.Option("local", "--backend", help="local | dask."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler address."),
    out: Optional[str] = typer.Option(None, "--out", help="Sweep folder."),
    retry_failed: bool = typer.Option(False, "--retry-failed", help="Run failed runs again."),
    overrides: list[str] = typer.Option([], "--set", help="dotted.key=value (YAML value)."),
    duration: Optional[float] = typer.Option(None, "--duration", help="Simulated time [s]."),
    short: bool = typer.Option(False, "--quick", help="Run the short CI horizon ci.duration."),
    variant: Optional[str] = typer.Option(None, "--variant", help="Run only this variant."),
    max_runs: Optional[int] = typer.Option(
        None, "--max-runs", min=1, help="Refuse a plan of more runs than this (default 2000)."
    ),
    recompute: bool = typer.Option(False, "--recompute", help="A claim map: judge its "
                                   "sweep.csv again (today's claims and rule); run nothing."),
) -> None:
    """Run the Cartesian product of a grid of config keys; one row per run in sweep.csv.
    A claim map (sweep.slices) runs its slices, then states where every claim holds."""
    from pidexp.orchestration.claim_map import run_map, sweep_lines
    from pidexp.orchestration.sweep import BACKENDS, MAX_RUNS, describe_plan, plan_sweep, run_sweep

    mapped = None
    with _errors():
        if backend not in BACKENDS:  # before the plan is printed: bad input is one line
            raise ExperimentError(f"--backend {backend!r}: must be one of {', '.join(BACKENDS)}")
        planned = functools.partial(plan_sweep, config, grid, _out_folder(out), variant, short,
                                    overrides, duration, max_runs or MAX_RUNS)
        if recompute:
            from pidexp.orchestration.map_recompute import recompute_lines  # lazy: start-up

            typer.echo("\n".join(recompute_lines(planned, bool(
                grid or overrides or variant or short or duration is not None or retry_failed))))
            raise typer.Exit(0)
        plan = planned()
        typer.echo(describe_plan(plan))
        if plan.cfg.sweep.slices:
            mapped = run_map(plan, workers, backend, scheduler, retry_failed, _run_bar)
            result = mapped.sweep
        else:
            with _run_bar(plan.cfg.name) as bar:
                result = run_sweep(plan, workers, backend, scheduler, retry_failed, bar)
    typer.echo("\n".join(sweep_lines(plan.cfg.name, result, mapped)))
    raise typer.Exit(1 if any(row["status"] != "complete" for row in result.rows) else 0)


@app.command()
def report(
    results: Path = typer.Argument(Path("results"), help="Results folder."),
    embed: bool = typer.Option(False, "--embed", help="Inline the images (one HTML file)."),
    check: bool = typer.Option(False, "--check", help="Exit 2 if a results file is unreadable."),
) -> None:
    """Write RESULTS/REPORT.md and RESULTS/report.html: figures, claims, verdicts, sweeps."""
    from pidexp.tools.report import write_report

    with _errors():
        md, page, unreadable = write_report(results, embed)
    typer.echo(f"{md}\n{page}")
    for bad in unreadable:  # also in its section; a failed run is a result (exit 0)
        typer.echo(f"error: {_one_line(bad.line())}", err=True)
    raise typer.Exit(2 if check and unreadable else 0)


@app.command()
def verdicts(
    write: bool = typer.Option(False, "--write", help="Store the verdicts as the reference."),
    check: bool = typer.Option(False, "--check", help="Fail when a verdict differs from it."),
    configs: str = typer.Option("configs/*.yaml", "--configs", help="Glob of figure configs."),
    reference: Path = typer.Option(Path("results/verdicts.json"), "--reference"),
    out: Optional[Path] = typer.Option(
        None, "--out", help="Folder of the runs [results/quick, with --full results/full]."),
    full: bool = typer.Option(
        False, "--full", help="At full length, against results/<figure>/verdict.json, and the "
        "claim maps' guard points against their sweep.csv (with --check)."),
    maps: str = typer.Option("configs/ablations/*.yaml", "--maps", help="Glob of map studies."),
    workers: int = typer.Option(1, "--workers", min=1, help="Runs at once (with --full)."),
) -> None:
    """Run the figure configs with --quick; write or check their verdicts (exit 1: changed)."""
    from pidexp.orchestration import regression

    with _errors():
        if write == check:
            raise ConfigError("give exactly one of --write and --check")
        if full and write:
            raise ConfigError("--full checks the committed verdict.json / sweep.csv: use --check")
        paths = regression.figure_configs(configs)
        if full:
            raise typer.Exit(_full_check(paths, maps, out or regression.FULL_OUT, workers))
        out = out or regression.QUICK_OUT
        with _sim_bars() as factory:
            entries = regression.quick_verdicts(paths, out, factory, typer.echo)
        every = configs == regression.FIGURE_GLOB
        if write:  # a subset of the configs: their entries merged into the reference
            typer.echo(f"wrote {regression.write_reference(entries, reference, not every)}"
                       + ("" if every else f" ({len(entries)} merged)"))
            raise typer.Exit(0)
        problems, notes = regression.check(entries, reference, every)
    for line in notes:
        typer.echo(f"note: {line}")
    for line in problems:
        typer.echo(f"error: {line}", err=True)
    if problems:
        typer.echo(f"if intended: pidexp verdicts --write, and commit {reference}", err=True)
    elif notes:
        typer.echo(f"update the reference: pidexp verdicts --write, and commit {reference}")
    else:
        typer.echo(f"{len(entries)} figures: verdicts as in {reference}")
    raise typer.Exit(1 if problems else 0)


def _full_check(paths: list[Path], maps: str, out: Path, workers: int) -> int:
    """`pidexp verdicts --check --full`: figures at full length, then every map's guards."""
    from pidexp.orchestration import regression

    problems, notes, count = regression.check_full(paths, maps, out, workers, typer.echo)
    for line in notes:
        typer.echo(f"note: {line}")
    for line in problems:
        typer.echo(f"error: {line}", err=True)
    if problems:
        typer.echo("if intended: rerun the figure or map, commit its results", err=True)
        return 1
    typer.echo(f"{count} figures at full length and the maps' guard points: as committed")
    return 0


@app.command()
def bench(
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    ticks: int = typer.Option(500, "--ticks", min=1, help="Timed control ticks per stance."),
    loops: bool = typer.Option(True, "--loops/--no-loops", help="Also time full logged runs."),
    loop_duration: Optional[float] = typer.Option(
        None, "--loop-duration", min=0.01, help="Simulated time of the timed runs [s] (2, walks 3)."
    ),
    placo_python: Optional[str] = typer.Option(
        None, "--placo-python", envvar="PIDEXP_PLACO_PYTHON",
        help="Python of a venv with placo: time its dynamics QP beside (benchmarks/README.md).",
    ),
    scaling: bool = typer.Option(
        True, "--scaling/--no-scaling", help="Tick vs stance feet / tasks; sweep vs workers."
    ),
    sweep_runs: int = typer.Option(6, "--sweep-runs", min=1, help="Runs of the scaling sweep."),
    sweep_duration: float = typer.Option(
        1.0, "--sweep-duration", min=0.01, help="Simulated time of each sweep run [s]."
    ),
    qp: bool = typer.Option(
        True, "--qp/--no-qp", help="Time the controller's contact QPs under every solver."
    ),
) -> None:
    """Time the control tick (reference and fast path, placo's QP), the contact QP's
    solvers, scaling and the loop."""
    from pidexp.bench import run_bench
    from pidexp.bench_format import format_bench

    with _errors():  # a --placo-python that is no Python: one line before anything is timed
        result = run_bench(ticks=ticks, loops=loops, loop_duration=loop_duration,
                           placo_python=placo_python or None, scaling=scaling,
                           sweep_runs=sweep_runs, sweep_duration=sweep_duration, qp=qp)
    typer.echo(json.dumps(result) if as_json else format_bench(result))


@app.command("inspect")
def inspect_command(
    mcap: Path = typer.Argument(..., help="An MCAP file (a run folder's run.mcap)."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Channels, schemas, message counts, time range and each channel's fields of an MCAP."""
    from pidexp.tools.inspect import format_report, inspect_mcap

    with _errors():
        report = inspect_mcap(mcap)
    typer.echo(json.dumps(report.to_dict()) if as_json else format_report(report))


if __name__ == "__main__":
    app()
