"""The ``pidexp`` command line: argument handling only (see pidexp.orchestration.experiment)."""

# ruff: noqa: E402  (the start-up handler of `python -m pidexp.cli` before the imports)
from __future__ import annotations

from pidexp.orchestration.interrupt import STOP_SIGNALS, catch_start

if __name__ == "__main__":  # `python -m pidexp.cli`: a stop while typer and the commands
    catch_start()  # import is one line, as for `pidexp` (`pidexp.entry`)

import functools
import json
import math
import signal
from pathlib import Path
from typing import Optional

import typer

from pidexp.cli_errors import OneLineErrors, errors, fail, one_line, written_since
from pidexp.errors import ConfigError, ExperimentError, PidexpError, RunInterrupted

app = typer.Typer(
    cls=OneLineErrors,
    help="Reproduce Xin et al. (ICRA 2018) projected-inverse-dynamics experiments in MuJoCo.",
    add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help text as written: units in brackets ("[s]") stay visible
)


def _out_folder(out: Optional[str]) -> Optional[Path]:
    """--out as a path; an empty one is refused (it would write into the working folder)."""
    if out is None:
        return None
    if not out.strip():
        fail(ConfigError(f"--out {out!r}: empty: give a folder for the results"))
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


def _check_duration(duration: Optional[float]) -> None:
    """--duration names itself when it is not a horizon (the config's own check says
    `duration:` as for a key in the YAML)."""
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ConfigError(f"--duration {duration:g}: must be a finite number of seconds > 0")


@app.command("list")
def list_configs(
    configs: Path = typer.Option(Path("configs"), "--configs", help="Folder searched recursively."),
) -> None:
    """One line per experiment YAML: name and description."""
    from pidexp.config import load_config

    if not configs.is_dir():
        fail(ExperimentError(f"{configs}: " + ("not a folder" if configs.exists() else
                                               "no such folder")))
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
    from pidexp.orchestration.batch import run_experiments, run_in_turn
    from pidexp.orchestration.experiment import plan_experiments
    from pidexp.orchestration.interrupt import reported_at_end

    with errors():
        if short and duration is not None:
            raise ConfigError("--quick and --duration exclude each other")
        _check_duration(duration)
        if render:  # it is render.enabled=true: with a --set of it, which counts is unclear
            given = [o for o in overrides if o.partition("=")[0].strip() in ("render",
                                                                             "render.enabled")]
            if given:
                raise ConfigError(f"--render and --set {given[0]}: give one of them")
            overrides = [*overrides, "render.enabled=true"]
        plans = plan_experiments(configs, _out_folder(out), overrides, variant, duration, short,
                                 workers)
    for note in (note for plan in plans for note in plan.notes):
        typer.echo(f"note: {note}")
    code = 0
    dirs = ", ".join(str(plan.exp_dir) for plan in plans)
    with errors(), reported_at_end(lambda: f"every run had ended: figures, verdicts in {dirs}"):
        finished = (iter(run_experiments(plans, workers, typer.echo)) if workers > 1
                    else run_in_turn(plans, _sim_bars))
        for i, (verdict, paths) in enumerate(finished):  # to its end: the stop handlers go
            cfg = plans[i].cfg
            typer.echo(f"{cfg.name}: figure {paths.figure}, verdict {paths.verdict}")
            for line in verdict.summary_lines():
                typer.echo(f"  {line}")
            code = max(code, verdict.exit_code, _report_unfinished(paths.variant_dirs, "  "))
    raise typer.Exit(code)


@app.command()
def plot(run_dir: Path = typer.Argument(..., help="Experiment folder of a finished run.")) -> None:
    """Re-draw an experiment's figure from its CSVs, without simulating."""
    from pidexp.orchestration.interrupt import leaving
    from pidexp.orchestration.rundir import plot_run_dir

    with errors(), leaving(written_since([], run_dir, below=False)):
        typer.echo(str(plot_run_dir(run_dir)))


@app.command()
def check(run_dir: Path = typer.Argument(..., help="Experiment folder of a finished run.")) -> None:
    """Re-evaluate the expectations from metrics.json; exit 0 when all hold.

    A variant folder whose results were made by another config than the experiment's
    (stale) counts as not run."""
    from pidexp.orchestration.interrupt import leaving
    from pidexp.orchestration.rundir import check_run_dir, unfinished_runs

    with errors(), leaving(written_since([], run_dir, below=False)):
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
    from pidexp.orchestration.interrupt import leaving, reported_at_end
    from pidexp.orchestration.resume import other_code_text
    from pidexp.orchestration.sweep import (BACKENDS, MAX_RUNS, describe_plan, plan_notes,
                                            plan_sweep, run_sweep)

    mapped = None
    with errors():
        _check_duration(duration)
        if backend not in BACKENDS:  # before the plan is printed: bad input is one line
            raise ExperimentError(f"--backend {backend!r}: must be one of {', '.join(BACKENDS)}")
        planned = functools.partial(plan_sweep, config, grid, _out_folder(out), variant, short,
                                    overrides, duration, max_runs or MAX_RUNS)
        if recompute:
            from pidexp.orchestration.map_recompute import recompute_lines  # lazy: start-up

            with leaving(written_since([], Path(out) if out else Path("results") / "ablations")):
                typer.echo("\n".join(recompute_lines(planned, bool(
                    grid or overrides or variant or short or duration is not None
                    or retry_failed))))
            raise typer.Exit(0)
        plan = planned()
        typer.echo(describe_plan(plan) + other_code_text(
            run.run_dir for run in plan.runs if run.same_as is None))
        for note in plan_notes(plan):
            typer.echo(f"note: {note}")
        with reported_at_end(lambda: f"every run had ended: {plan.out_dir} written"), leaving(
                lambda: f"{plan.out_dir}: sweep.csv holds the runs finished before; those in "
                "progress have no metrics.json (not results); start the sweep again to resume"):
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
    from pidexp.orchestration.interrupt import leaving
    from pidexp.tools.report import write_report

    with errors(), leaving(written_since([results / "REPORT.md", results / "report.html"])):
        md, page, unreadable = write_report(results, embed)
    typer.echo(f"{md}\n{page}")
    for bad in unreadable:  # also in its section; a failed run is a result (exit 0)
        typer.echo(f"error: {one_line(bad.line())}", err=True)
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
    from pidexp.orchestration.interrupt import leaving, reported_at_end
    from pidexp.orchestration.outdir import check_output_folder

    with errors():
        if write == check:
            raise ConfigError("give exactly one of --write and --check")
        if full and write:
            raise ConfigError("--full checks the committed verdict.json / sweep.csv: use --check")
        paths = regression.figure_configs(configs)
        if check and not full:  # missing or unreadable: one line before anything runs
            regression.load_reference(reference)
        elif write:  # a reference that cannot be written: the same
            check_output_folder(reference.parent)
        out = out or (regression.FULL_OUT if full else regression.QUICK_OUT)
        untouched = ("nothing compared with the committed results" if full
                     else f"{reference} neither checked nor written")
        try:
            with reported_at_end(lambda: f"every figure had run into {out}"), leaving(
                    written_since([], out)):
                if full:  # no progress bars: their thread would make the pool spawn
                    raise typer.Exit(_full_check(paths, maps, out, workers))
                with _sim_bars() as factory:
                    entries = regression.quick_verdicts(paths, out, factory, typer.echo)
        except RunInterrupted as exc:
            raise RunInterrupted(f"{exc}; {untouched}", exc.signum) from None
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
        count = len(entries)
        typer.echo(f"{count} figure{'s' * (count != 1)}: verdicts as in {reference}")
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
    from pidexp.orchestration.interrupt import leaving, stop_at_once
    from pidexp.bench_format import format_bench

    # a --placo-python that is no Python: one line before anything is timed; a stop ends
    # it at once (its runs are in temporary folders, the timings so far are dropped)
    with errors(), stop_at_once(), leaving(lambda: "nothing written (no timings printed)"):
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

    with errors():
        report = inspect_mcap(mcap)
    typer.echo(json.dumps(report.to_dict()) if as_json else format_report(report))


def main(prog_name: Optional[str] = None) -> None:
    """The program: `app`, then stop signals ignored while Python shuts down (the command
    has printed its last line and set its exit code; a Ctrl-C now would only lose it)."""
    try:
        app(prog_name=prog_name)
    finally:
        for signum in STOP_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)


if __name__ == "__main__":
    main()
