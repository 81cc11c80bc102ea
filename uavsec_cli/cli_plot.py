"""The ``uavsec plot`` command: figures from stored results, never a re-run.

A results folder whose scenario names a paper figure (``figure = "fig4"``)
gets that figure, ``OUT/fig4.png``; any other folder, or every folder with
``--report``, gets the standard report of :mod:`uavsec_cli.plots.report` in
``OUT/<folder name>/`` (trajectories, time series and, for a sweep, the case
metrics against the swept keys).

:mod:`uavsec_cli.cli` registers :func:`plot` on its ``app``. Exit codes:
0 when at least one figure was written; 2 for bad input (RESULTS_DIR missing
or holding no results, a bad option, or nothing could be drawn), one line on
stderr; 1 when drawing failed unexpectedly (traceback in
``<results folder>/logs/plot-error.log``).
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table
from rich.text import Text

FORMATS = ("png", "pdf")
EXIT_INTERNAL = 1


@dataclass
class Written:
    figure: str
    source: Path
    n_cases: int
    path: Path


def _scenario_hint(figure: str) -> str:
    return f"scenarios/{figure}.toml"


def _output_name(figure: str, root: Path, first: bool, fmt: str) -> str:
    """figN.fmt for a figure's main folder; figN-<folder>.fmt for any further one."""
    return f"{figure}.{fmt}" if first else f"{figure}-{root.name}.{fmt}"


def _log_failure(root: Path, figure: str) -> Path | None:
    """Write the current traceback to ``<root>/logs/plot-error.log``; None if impossible."""
    from uavsec_cli import store

    path = root / store.LOG_DIR / "plot-error.log"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        store.atomic_write_text(path, f"uavsec plot: {figure}\n{traceback.format_exc()}")
    except OSError:
        return None
    return path


def plot(
    results_dir: Annotated[
        Path,
        typer.Argument(
            metavar="RESULTS_DIR",
            show_default=False,
            help="A results folder (OUT/<scenario name>) or a folder of them, e.g. results/.",
        ),
    ],
    figure: Annotated[
        str | None,
        typer.Option(
            "--figure",
            metavar="figN",
            show_default=False,
            help="Draw only this paper figure (fig2 ... fig9); default: each folder's figure, "
            "or its standard report if it names none.",
        ),
    ] = None,
    report: Annotated[
        bool,
        typer.Option(
            "--report",
            help="Draw the standard report for every folder, also those that name a paper figure.",
        ),
    ] = False,
    out: Annotated[Path, typer.Option("--out", help="Folder the figures are written to.")] = Path(
        "figures"
    ),
    fmt: Annotated[str, typer.Option("--format", metavar="png|pdf", help="File format.")] = "png",
) -> None:
    """Draw figures from stored results: the paper's (OUT/figN.png) or a standard report (OUT/<name>/)."""
    from uavsec_cli import cli
    from uavsec_cli.plots import data as plot_data
    from uavsec_cli.plots.data import FIGURES

    if figure is not None and figure not in FIGURES:
        cli.fail_bad_input(f"--figure: must be one of {', '.join(FIGURES)}, got {figure!r}")
    if figure is not None and report:
        cli.fail_bad_input("--figure and --report exclude each other")
    if fmt not in FORMATS:
        cli.fail_bad_input(f"--format: must be png or pdf, got {fmt!r}")
    if out.exists() and not out.is_dir():
        cli.fail_bad_input(f"--out {out}: exists and is not a folder")
    with cli.exit_on_bad_input():
        cat = plot_data.catalogue(results_dir)

    notes: list[str] = []
    written: list[Written] = []
    failed: list[str] = []

    def collect(outcomes) -> None:
        for outcome in outcomes:
            if isinstance(outcome, Written):
                written.append(outcome)
            elif outcome.startswith("internal"):
                failed.append(outcome)
            else:
                notes.append(outcome)

    if report:
        folders = sorted({p for ps in cat.by_figure.values() for p in ps} | set(cat.unnamed))
        for root in folders:
            collect(_draw_report(root, out, fmt))
    else:
        # The paper's figures missing from a folder of them are listed; a folder
        # with no paper figure at all (a user's own results) is not told about them.
        wanted = [figure] if figure else list(FIGURES) if cat.by_figure else []
        for fig_id in wanted:
            if not cat.folders(fig_id):
                notes.append(
                    f"{fig_id}: no results in {results_dir} (run {_scenario_hint(fig_id)})"
                )
            for n, root in enumerate(cat.folders(fig_id)):
                collect([_draw_one(fig_id, root, out, _output_name(fig_id, root, n == 0, fmt))])
        if figure is None:
            for root in cat.unnamed:
                collect(_draw_report(root, out, fmt))

    for line in notes + failed:
        typer.echo(
            line if line.startswith(("note:", "fig", "report")) else f"error: {line}", err=True
        )
    if written:
        _print_written(written)
    if failed:
        raise typer.Exit(EXIT_INTERNAL)
    if not written:
        raise typer.Exit(cli.EXIT_BAD_INPUT)


def _load(root: Path, what: str):
    """The results of one folder, or a one-line reason why there is nothing to draw."""
    from uavsec_cli.plots import data as plot_data

    try:
        results = plot_data.load_results(root)
    except plot_data.PlotInputError as err:
        return f"{what}: {root}: {err}"
    if results.drawable.empty:
        reason = "no complete case" if results.cases.empty else "no case that flew (all failed)"
        return f"{what}: {root}: {reason}; nothing to draw"
    if results.n_missing:  # said at once, on stderr: the figure may change when the run completes
        m = results.n_expected
        typer.echo(
            f"warning: {what}: {root} holds {m - results.n_missing} of {m} cases (the run "
            "is incomplete or still going); drawing those",
            err=True,
        )
    return results


def _draw_report(root: Path, out: Path, fmt: str) -> list[Written | str]:
    """The standard report of one folder, in ``OUT/<folder name>/``."""
    from uavsec_cli.plots import figures, report

    results = _load(root, "report")
    if isinstance(results, str):
        return [results]
    try:
        drawn = report.draw_report(results)
        folder = out / root.name
        folder.mkdir(parents=True, exist_ok=True)
        return [
            Written(
                f"report: {name}",
                root,
                len(results.drawable),
                figures.save(fig, folder / f"{name}.{fmt}"),
            )
            for name, fig in drawn.items()
        ]
    except Exception as exc:  # a drawing bug must not hide the other folders
        log = _log_failure(root, "report")
        where = f"traceback in {log}" if log else "could not write the traceback log"
        return [
            f"internal failure drawing the report of {root}: {type(exc).__name__}: {exc} ({where})"
        ]


def _draw_one(fig_id: str, root: Path, out: Path, name: str) -> Written | str:
    """Draw one figure from one folder: what was written, or a one-line reason why not."""
    from uavsec_cli.plots import figures

    results = _load(root, fig_id)
    if isinstance(results, str):
        return results
    try:
        fig = figures.draw(fig_id, results)
        out.mkdir(parents=True, exist_ok=True)
        path = figures.save(fig, out / name)
    except Exception as exc:  # a drawing bug must not hide the other figures
        log = _log_failure(root, fig_id)
        where = f"traceback in {log}" if log else "could not write the traceback log"
        return (
            f"internal failure drawing {fig_id} from {root}: {type(exc).__name__}: {exc} ({where})"
        )
    return Written(fig_id, root, len(results.drawable), path)


def _print_written(written: list[Written]) -> None:
    from uavsec_cli import cli

    table = Table(title="figures written")
    table.add_column("figure", no_wrap=True)
    table.add_column("from", overflow="fold")
    table.add_column("cases", justify="right")
    table.add_column("file", overflow="fold")
    for w in written:
        table.add_row(Text(w.figure), Text(str(w.source)), Text(str(w.n_cases)), Text(str(w.path)))
    console = cli.stdout_console()
    if not console.is_terminal:
        console.width = max(console.width, 120)
    console.print(table)
