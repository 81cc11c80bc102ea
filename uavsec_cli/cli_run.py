"""The ``uavsec run`` and ``uavsec show`` commands.

:mod:`uavsec_cli.cli` registers :func:`run` and :func:`show` on its ``app``.
Exit codes: 0 success, 2 bad input (one line on stderr, nothing written),
1 internal failure (traceback in ``<out>/<name>/logs/error.log``), 130 Ctrl-C.
"""

from __future__ import annotations

import math
import re
import traceback
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, NoReturn

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from uavsec_cli.records import STATUS_FAILED

EXIT_INTERNAL = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT
CASE_FN_PATH = "uavsec_cli.control.case_runner.run_case"
STATUS_STYLES = {"ok": "green", "infeasible": "bold yellow", "failed": "bold red"}


# --------------------------------------------------------------------------- helpers


def load_case_fn():
    """The production case function, as a reference that is imported where cases run.

    Workers import it (their fork server has already); this process does
    only when it runs cases itself (``--workers 1``).
    """
    import importlib.util

    from uavsec_cli.runner import CaseFnRef

    module, name = CASE_FN_PATH.rsplit(".", 1)
    if importlib.util.find_spec(module) is None:
        raise ModuleNotFoundError(f"No module named {module!r}")
    return CaseFnRef(module, name)


GB = 2**30
MEMORY_MARGIN_GB = 1.0  # kept free of the workers' limits for this process and the system


def machine_memory_gb() -> float | None:
    """Physical memory of this machine [GB], None if unknown."""
    import os

    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") / GB
    except (ValueError, OSError, AttributeError):
        return None


def default_max_memory_gb(workers: int) -> float | None:
    """The machine's memory, less a margin, shared by the workers [GB]; None if unknown."""
    total = machine_memory_gb()
    if total is None:
        return None
    return max(0.5, (total - MEMORY_MARGIN_GB) / workers)


def _case_fn_or_exit():
    """:func:`load_case_fn`, or exit 1 with a clear message if the controller is missing."""
    try:
        return load_case_fn()
    except ImportError as exc:
        _fail_internal(f"the controller {CASE_FN_PATH} is not available ({exc})")


def _fail_internal(message: str) -> NoReturn:
    """One line on stderr and exit code 1."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(EXIT_INTERNAL)


def _write_error_log(root: Path, text: str) -> Path | None:
    """Write an internal failure's traceback to ``<root>/logs/error.log``; None if impossible."""
    from uavsec_cli import store

    path = root / store.LOG_DIR / "error.log"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        store.atomic_write_text(path, text)
    except OSError:
        return None
    return path


def format_cell(value) -> str:
    """A stored value as short text: floats to 4 significant digits, NaN/None as '-'."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        items = value.tolist() if hasattr(value, "tolist") else value
        if isinstance(items, list):
            return "[" + ", ".join(format_cell(v) for v in items) + "]"
        return format_cell(items)
    return str(value)


def status_text(status: str) -> Text:
    """A status, coloured; anything but "ok" stands out."""
    return Text(str(status), style=STATUS_STYLES.get(status, "bold red"))


def arrival_text(arrived) -> Text:
    """Whether a case reached the goal, "yes" or "no"; "no" stands out."""
    return Text(format_cell(arrived), style="" if arrived or arrived is None else "bold yellow")


def _metres(distances: Sequence[float]) -> str:
    """ "161 m", or "47–187 m" for several final distances."""
    lo, hi = min(distances), max(distances)
    return f"{lo:.0f} m" if f"{lo:.0f}" == f"{hi:.0f}" else f"{lo:.0f}–{hi:.0f} m"


def status_counts(rows: Sequence[Mapping]) -> str:
    """E.g. "4 cases: 3 ok and arrived, 1 ok but did not arrive (161 m)".

    ``rows`` are cases rows (``status``, ``reached_goal``, ``final_distance_m``).
    A case's status says whether its solves and constraints were fine; whether
    it reached the goal is reported beside it, with how far short the others
    ended. A failed case is counted as failed only.
    """
    groups: dict[tuple[str, bool | None], list[float]] = {}
    for row in rows:
        status = str(row["status"])
        arrived = None if status == STATUS_FAILED else bool(row.get("reached_goal"))
        distance = row.get("final_distance_m")
        groups.setdefault((status, arrived), []).append(
            float(distance) if distance is not None else math.nan
        )
    order = {status: i for i, status in enumerate(STATUS_STYLES)}
    parts = []
    for (status, arrived), distances in sorted(
        groups.items(), key=lambda g: (order.get(g[0][0], len(order)), g[0][0], not g[0][1])
    ):
        n = len(distances)
        if arrived is None:
            parts.append(f"{n} {status}")
        elif arrived:
            parts.append(f"{n} {status} and arrived")
        else:
            known = [d for d in distances if not math.isnan(d)]
            short = f" ({_metres(known)})" if known else ""
            parts.append(f"{n} {status} {'but' if status == 'ok' else 'and'} did not arrive{short}")
    n = len(rows)
    return f"{n} case{'s' if n != 1 else ''}" + (f": {', '.join(parts)}" if parts else "")


# --------------------------------------------------------------------------- run


LABELS = {  # readable headers, units in brackets
    "n_slots": "slots",
    "reached_goal": "arrived",
    "final_distance_m": "final dist [m]",
    "mean_secrecy_bps_hz": "mean secrecy [bps/Hz]",
    "mean_total_power_w": "mean total power [W]",
    "mean_transmit_power_w": "mean tx power [W]",
    "energy_j": "energy [J]",
    "wall_s": "wall [s]",
    "solver_s": "solver [s]",
}
SUMMARY_METRICS = (
    "n_slots",
    "final_distance_m",
    "mean_secrecy_bps_hz",
    "mean_transmit_power_w",
    "wall_s",
)
UNBROKEN = ("case_id", "method", "status")  # never wrapped


def build_table(
    title: str | None, names: Sequence[str], numeric: Sequence[bool], rows: Sequence[Sequence[Text]]
) -> Table:
    """A rich table with readable headers, wrapped to the width of their values."""
    table = Table(title=title)
    for i, (name, is_number) in enumerate(zip(names, numeric)):
        width = max((row[i].cell_len for row in rows), default=0)
        table.add_column(
            Text(wrap_header(LABELS.get(name, name), width)),
            justify="right" if is_number else "left",
            no_wrap=name in UNBROKEN,
            overflow="fold",
        )
    for row in rows:
        table.add_row(*row)
    return table


def wrap_header(label: str, width: int) -> str:
    """Break a header after spaces and dots so it is about ``width`` wide."""
    pieces = [p for p in re.split(r"(?<=[. ])", label) if p]
    width = max(width, 4, *(len(p.strip()) for p in pieces))
    lines, line = [], ""
    for piece in pieces:
        if line and len((line + piece).rstrip()) > width:
            lines.append(line.rstrip())
            line = ""
        line += piece
    return "\n".join([*lines, line.rstrip()])


def summary_table(rows: Sequence[Mapping], title: str | None = None) -> Table:
    """The rich table of a sweep summary (rows from :func:`uavsec_cli.runner.run_sweep`).

    Cases stored by an earlier run are marked with ``*`` after their id.
    """
    swept_keys = list(rows[0]["swept"]) if rows else []
    names = ["case_id", "method", "seed", *swept_keys, "status", "reached_goal", *SUMMARY_METRICS]
    numeric = [
        False,
        False,
        True,
        *[True] * len(swept_keys),
        False,
        False,
        *[True] * len(SUMMARY_METRICS),
    ]
    cells = []
    for row in rows:
        case_id = row["case_id"] + ("*" if row.get("resumed") else "")
        line = [Text(case_id), Text(row["method"]), Text(str(row["seed"]))]
        line += [Text(format_cell(row["swept"].get(key))) for key in swept_keys]
        line += [status_text(row["status"]), arrival_text(row["reached_goal"])]
        line += [Text(format_cell(row[name])) for name in SUMMARY_METRICS]
        cells.append(line)
    return build_table(title, names, numeric, cells)


def print_table(table: Table) -> None:
    """Print a table on stdout; when stdout is not a terminal, at full width."""
    from uavsec_cli import cli

    console = cli.stdout_console()
    if not console.is_terminal:
        needed = console.measure(table, options=console.options.update(width=10_000)).maximum
        if needed > console.width:
            console = Console(highlight=False, width=needed)
    console.print(table)


def _interrupted(root: Path, cases: Sequence) -> NoReturn:
    """Report how much of an interrupted sweep is stored, and exit 130."""
    from uavsec_cli import store

    done = len(store.completed_case_ids(root) & {c.case_id for c in cases}) if root.is_dir() else 0
    typer.echo(
        f"interrupted: {done} of {len(cases)} cases stored in {root}; "
        "run the same command again to resume",
        err=True,
    )
    raise typer.Exit(EXIT_INTERRUPTED)


def _check_out_dir(out: Path) -> None:
    """``--out`` must be a folder or not exist yet (checked before anything is written)."""
    from uavsec_cli import cli

    if out.exists() and not out.is_dir():
        cli.fail_bad_input(f"--out {out}: exists and is not a folder")


def _solver_overrides(scenario, rebuild: bool, method: str | None):
    """Apply ``--rebuild`` ([solver] reuse = false) and ``--method`` to the loaded scenario."""
    import dataclasses

    from uavsec_cli import cli
    from uavsec_cli.scenario.schema import SOLVER_METHODS

    solver = scenario.solver
    if method is not None:
        if method not in SOLVER_METHODS:
            cli.fail_bad_input(
                f"--method: must be one of {', '.join(SOLVER_METHODS)}, got {method!r}"
            )
        solver = dataclasses.replace(solver, method=method)
    if rebuild:
        solver = dataclasses.replace(solver, reuse=False)
    return dataclasses.replace(scenario, solver=solver)


def _prepare(
    scenario_path: Path,
    out: Path,
    rebuild: bool = False,
    method: str | None = None,
    sets: Sequence[str] = (),
):
    """Load, validate and expand the scenario, ``--set`` applied; exit 2 on bad input. Writes nothing."""
    from uavsec_cli import cli
    from uavsec_cli.cli_set import apply_overrides, overrides_comment
    from uavsec_cli.scenario.loader import expand_cases, scenario_to_toml

    scenario = cli.load_or_exit(scenario_path)
    with cli.exit_on_bad_input():
        scenario = apply_overrides(scenario, sets, str(scenario_path))
    scenario = _solver_overrides(scenario, rebuild, method)
    with cli.exit_on_bad_input():
        cases = expand_cases(scenario)
        text = overrides_comment(sets) + scenario_to_toml(scenario)
    _check_out_dir(out)
    return scenario, cases, text


def run(
    scenario: Annotated[
        Path,
        typer.Argument(
            metavar="SCENARIO.toml", show_default=False, help="The scenario file to run."
        ),
    ],
    out: Annotated[
        Path,
        typer.Option(
            "--out", help="Parent folder of the results; they go to OUT/<scenario name>/."
        ),
    ] = Path("results"),
    workers: Annotated[
        int,
        typer.Option(
            "--workers",
            min=1,
            help="Worker processes; a case "
            "whose worker dies (out of memory, a solver crash) is "
            "stored as failed and the others go on. 1 runs the "
            "cases in this process, with a per-case slot bar.",
        ),
    ] = 2,
    force: Annotated[
        bool,
        typer.Option(
            "--force",
            help="Rerun cases that are already stored (default: skip them, so a rerun resumes).",
        ),
    ] = False,
    executor: Annotated[
        str,
        typer.Option(
            "--executor",
            metavar="local|dask",
            help="Where cases run: local processes (--workers), "
            "or the Dask cluster at --scheduler.",
        ),
    ] = "local",
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            metavar="ADDRESS",
            help="The Dask scheduler, e.g. tcp://host:8786 (with --executor dask).",
            show_default=False,
        ),
    ] = None,
    rebuild: Annotated[
        bool,
        typer.Option(
            "--rebuild",
            help="Rebuild every convex problem "
            "before each solve, as MATLAB CVX does (solver.reuse "
            "= false): the baseline for benchmarks.",
        ),
    ] = False,
    method: Annotated[
        str | None,
        typer.Option(
            "--method",
            metavar="sdp|vector",
            help="Beam/AN solver: the paper's SDPs, or the rank-one vector SCA (solver.method).",
            show_default=False,
        ),
    ] = None,
    sets: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            metavar="KEY=VALUE",
            show_default=False,
            help="Override one scenario key, e.g. --set mpc.horizon=3 or --set 'sweep.mpc.horizon=[1,3]' "
            "(repeatable; recorded in the stored scenario.toml; see `uavsec keys`). The results still "
            "go to OUT/<name>/, replacing cases the changed scenario no longer has: add "
            "--set name=NEW to keep them apart.",
        ),
    ] = None,
    max_memory: Annotated[
        float | None,
        typer.Option(
            "--max-memory",
            metavar="GB",
            show_default=False,
            help="Memory (address space) allowed per case; a case that needs more is stored as "
            "failed (MemoryError). If not given, each case may use the machine's memory less "
            "1 GB, divided by --workers (local executor only).",
        ),
    ] = None,
) -> None:
    """Run every case of a scenario and store the results (Parquet); print a summary."""
    from uavsec_cli.sigint import sigint_to_main

    with sigint_to_main():  # first, so that every thread started later blocks SIGINT
        if executor == "local" and workers > 1:
            from uavsec_cli import pool

            pool.prestart()  # workers' imports overlap with this process's own
        _check_executor(executor, scheduler)  # may import distributed (and numpy)
        limit = _max_memory_bytes(max_memory, workers, executor)
        _run(
            scenario,
            out,
            workers,
            force,
            executor,
            scheduler,
            rebuild,
            method,
            tuple(sets or ()),
            limit,
        )


def _max_memory_bytes(max_memory: float | None, workers: int, executor: str) -> int | None:
    """``--max-memory`` in bytes, or its default; exit 2 if it is not a positive number.

    On Dask the workers' machines are not this one: only an explicit value applies.
    """
    from uavsec_cli import cli

    if max_memory is not None and not (math.isfinite(max_memory) and max_memory > 0):
        cli.fail_bad_input(f"--max-memory: must be a positive number of GB, got {max_memory!r}")
    if max_memory is None:
        max_memory = default_max_memory_gb(workers) if executor == "local" else None
    return None if max_memory is None else int(max_memory * GB)


def _check_executor(executor: str, scheduler: str | None) -> None:
    """``--executor`` and ``--scheduler`` go together; exit 2 (nothing written) if not."""
    from uavsec_cli import cli
    from uavsec_cli.runner import DASK_MISSING, EXECUTORS, dask_available

    if executor not in EXECUTORS:
        cli.fail_bad_input(f"--executor: must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    if executor == "dask" and not scheduler:
        cli.fail_bad_input("--executor dask needs --scheduler ADDRESS (e.g. tcp://host:8786)")
    if executor != "dask" and scheduler is not None:
        cli.fail_bad_input("--scheduler is only used with --executor dask")
    if executor == "dask" and not dask_available():
        cli.fail_bad_input(DASK_MISSING)


def _run(
    scenario: Path,
    out: Path,
    workers: int,
    force: bool,
    executor: str = "local",
    scheduler: str | None = None,
    rebuild: bool = False,
    method: str | None = None,
    sets: Sequence[str] = (),
    max_memory: int | None = None,
) -> None:
    """The body of :func:`run`."""
    from uavsec_cli import cli, store
    from uavsec_cli.control.estimate import case_cost
    from uavsec_cli.runner import run_sweep

    prepared = None
    try:
        scenario_obj, cases, text = prepared = _prepare(scenario, out, rebuild, method, sets)
        case_fn = _case_fn_or_exit()
        root = store.results_dir(out, scenario_obj.name)
        with cli.exit_on_bad_input():  # the folder is in use by another run
            rows = run_sweep(
                scenario_obj,
                cases,
                out,
                case_fn,
                workers=workers,
                force=force,
                progress=True,
                scenario_text=text,
                label=str(root),
                executor=executor,
                scheduler=scheduler,
                max_memory=max_memory,
                cost=case_cost,
            )
    except KeyboardInterrupt:
        if prepared is None:
            raise typer.Exit(EXIT_INTERRUPTED) from None
        _interrupted(store.results_dir(out, prepared[0].name), prepared[1])
    except typer.Exit:
        raise
    except Exception as exc:  # internal failure: traceback to the log, one line to stderr
        root = store.results_dir(out, prepared[0].name) if prepared else out
        log = _write_error_log(root, traceback.format_exc())
        where = f"traceback in {log}" if log else "could not write the traceback log"
        _fail_internal(f"internal failure: {type(exc).__name__}: {exc} ({where})")
    print_table(summary_table(rows, title=scenario_obj.name))
    line = status_counts(rows)
    resumed = sum(bool(r.get("resumed")) for r in rows)
    if resumed:
        line += f" ({resumed} marked * were stored by an earlier run)"
    cli.stdout_console().print(f"results in {root}", markup=False, soft_wrap=True)
    cli.stdout_console().print(line, markup=False, soft_wrap=True)


# --------------------------------------------------------------------------- show


def _cases_table(frame, title: str) -> Table:
    """A rich table of the stored ``cases`` rows, every column."""
    names = list(frame.columns)
    numeric = [frame[name].dtype.kind in "fiub" for name in names]
    styled = {"status": status_text, "reached_goal": arrival_text}
    cells = [
        [styled.get(k, lambda x: Text(format_cell(x)))(_plain(v)) for k, v in record.items()]
        for record in frame.to_dict("records")
    ]
    return build_table(title, names, numeric, cells)


def _in_run_order(frame, manifest: Mapping):
    """The cases rows in the scenario's order (the manifest's), not by hash."""
    order = {case_id: i for i, case_id in enumerate(manifest.get("cases", {}))}
    rank = frame["case_id"].map(lambda cid: order.get(cid, len(order)))
    return (
        frame.assign(_rank=rank)
        .sort_values(["_rank", "case_id"], kind="stable")
        .drop(columns="_rank")
        .reset_index(drop=True)
    )


def _plain(value):
    """numpy scalars to Python scalars, so they format like stored values."""
    return value.item() if hasattr(value, "item") and getattr(value, "ndim", 1) == 0 else value


SHOW_FORMATS = ("table", "csv", "json")


def show(
    results_dir: Annotated[
        Path,
        typer.Argument(
            metavar="RESULTS_DIR", show_default=False, help="A results folder, OUT/<scenario name>."
        ),
    ],
    fmt: Annotated[
        str,
        typer.Option(
            "--format",
            metavar="table|csv|json",
            help="table: readable; csv or json: the cases table for "
            "other programs (columns as in docs/results.md).",
        ),
    ] = "table",
) -> None:
    """Print the stored cases table of a results folder."""
    from uavsec_cli import cli, store

    if fmt not in SHOW_FORMATS:
        cli.fail_bad_input(f"--format: must be one of {', '.join(SHOW_FORMATS)}, got {fmt!r}")
    if not results_dir.exists():
        cli.fail_bad_input(f"{results_dir}: no such folder")
    if not store.is_results_dir(results_dir):
        cli.fail_bad_input(
            f"{results_dir}: not a uavsec results folder (no cases/ or manifest.json)"
        )
    manifest = store.read_manifest(results_dir) or {}
    frame = _in_run_order(store.read_table(results_dir, "cases"), manifest)
    line = status_counts(frame.to_dict("records"))
    expected = manifest.get("n_cases")
    if expected is not None and expected != len(frame):
        line += f" (of {expected} in the scenario; run it again to complete)"
    if fmt == "csv":
        typer.echo(frame.to_csv(index=False), nl=False)
    elif fmt == "json":
        typer.echo(frame.to_json(orient="records", indent=2, double_precision=15))
    else:
        print_table(_cases_table(frame, title=str(results_dir)))
        cli.stdout_console().print(line, markup=False, soft_wrap=True)
        return
    typer.echo(line, err=True)  # csv and json keep stdout for the data
