"""The ``uavsec run`` command: run every case of a scenario into the result store.

Exit codes: 0 success, 2 bad input (one line on stderr, nothing written),
1 internal failure (traceback in ``<out>/<name>/logs/error.log``), 130 Ctrl-C.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any, NoReturn

import typer

from ..scenario import Case, Scenario
from ..scenario.schema import SOLVER_METHODS
from .common import (
    EXIT_INTERRUPTED,
    RUN_ERROR_LOG,
    check_out_folder,
    exit_on_bad_input,
    fail_bad_input,
    fail_internal,
    log_traceback,
    print_lines,
    print_table,
    set_option,
)
from .tables import stale_lines, status_counts, summary_table

CASE_FN_PATH = "uavsec_cli.control.fly_case.run_case"
SOLVER_MODULE = "uavsec_cli.subproblems"  # the convex subproblems, and cvxpy (about 1 s to import)
WARM_MODULE = "uavsec_cli.control.warm"  # compiles the shapes in the fork server
WARM_ENV = "UAVSEC_WARM_SCENARIO"  # control/warm.py's ENV (not imported here: it is light)
GB = 2**30
MEMORY_MARGIN_GB = 1.0  # kept free of the workers' limits for this process and the system


class Executor(StrEnum):
    """``--executor``: where the cases run."""

    local = "local"
    dask = "dask"


# ``--method``: the values of ``solver.method``, from the schema (mypy cannot list them).
SolverMethod = StrEnum("SolverMethod", [(m, m) for m in SOLVER_METHODS])  # type: ignore[misc]


def load_case_fn() -> Any:
    """The production case function, as a reference that is imported where cases run.

    Workers import it (their fork server has already); this process does
    only when it runs cases itself (``--workers 1``).
    """
    import importlib.util

    from ..runner.spec import CaseFnRef

    module, name = CASE_FN_PATH.rsplit(".", 1)
    if importlib.util.find_spec(module) is None:
        raise ModuleNotFoundError(f"No module named {module!r}")
    return CaseFnRef(module, name)


def worker_preload(cases: Sequence[Case]) -> tuple[str, ...]:
    """What the workers import before their first case: the case function's module, and the
    subproblems (cvxpy) if any case will solve one (not if every case starts at its goal)."""
    from ..control.estimate import needs_solver

    modules = (CASE_FN_PATH.rsplit(".", 1)[0],)
    return modules + (SOLVER_MODULE,) if any(needs_solver(c) for c in cases) else modules


def warmed_preload(preload: tuple[str, ...], scenario_text: str) -> tuple[str, ...]:
    """``preload`` and, if it imports the subproblems, the module that compiles the scenario's
    shapes in the fork server before it forks the workers (``control/warm.py``), which reads
    the resolved scenario from its environment variable, set here for the server to inherit."""
    if SOLVER_MODULE not in preload:
        return preload
    os.environ[WARM_ENV] = scenario_text
    return preload + (WARM_MODULE,)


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


def _case_fn_or_exit() -> Any:
    """:func:`load_case_fn`, or exit 1 with a clear message if the controller is missing."""
    try:
        return load_case_fn()
    except ImportError as exc:
        fail_internal(f"the controller {CASE_FN_PATH} is not available ({exc})")


def _interrupted(root: Path, cases: Sequence[Case]) -> NoReturn:
    """Report how much of an interrupted sweep is stored, and exit 130."""
    from .. import store

    done = len(store.completed_case_ids(root) & {c.case_id for c in cases}) if root.is_dir() else 0
    typer.echo(
        f"interrupted: {done} of {len(cases)} cases stored in {root}; "
        "run the same command again to resume",
        err=True,
    )
    raise typer.Exit(EXIT_INTERRUPTED)


def _solver_overrides(scenario: Scenario, rebuild: bool, method: str | None) -> Scenario:
    """Apply ``--rebuild`` ([solver] reuse = false) and ``--method`` to the loaded scenario."""
    solver = scenario.solver
    if method is not None:
        solver = dataclasses.replace(solver, method=str(method))
    if rebuild:
        solver = dataclasses.replace(solver, reuse=False)
    return dataclasses.replace(scenario, solver=solver)


def _prepare(
    scenario_path: Path,
    out: Path,
    rebuild: bool = False,
    method: str | None = None,
    sets: Sequence[str] = (),
) -> tuple[Scenario, list[Case], str]:
    """Load, validate and expand the scenario, ``--set`` applied; exit 2 on bad input. Writes nothing."""
    from ..scenario import expand_cases, scenario_to_toml
    from .overrides import load_with_overrides, overrides_comment

    scenario = _solver_overrides(load_with_overrides(scenario_path, sets), rebuild, method)
    with exit_on_bad_input():
        cases = expand_cases(scenario)
        text = overrides_comment(sets) + scenario_to_toml(scenario)
    check_out_folder(out)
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
        Executor,
        typer.Option(
            "--executor",
            help="Where cases run: local processes (--workers), "
            "or the Dask cluster at --scheduler.",
        ),
    ] = Executor.local,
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
        SolverMethod | None,
        typer.Option(
            "--method",
            help="Beam/AN solver: the paper's SDPs, or the rank-one vector SCA (solver.method).",
            show_default=False,
        ),
    ] = None,
    sets: Annotated[
        list[str] | None,
        set_option(
            "Override one scenario key, e.g. --set mpc.horizon=3 or --set 'sweep.mpc.horizon=[1,3]' "
            "(repeatable; recorded in the stored scenario.toml; see `uavsec keys`). The results still "
            "go to OUT/<name>/, replacing cases the changed scenario no longer has: add "
            "--set name=NEW to keep them apart."
        ),
    ] = None,
    keep_stale: Annotated[
        bool,
        typer.Option(
            "--keep-stale",
            help="Reuse stored cases that other code computed (stale: their code_fingerprint is "
            "not this code's, or they have none) instead of rerunning them; `show` and the "
            "report mark them.",
        ),
    ] = False,
    retry_failed: Annotated[
        bool,
        typer.Option(
            "--retry-failed",
            help="Rerun only the stored cases whose status is failed; leave every other case, "
            "stored or not, as it is.",
        ),
    ] = False,
    tls_ca_file: Annotated[
        Path | None,
        typer.Option(
            "--tls-ca-file",
            metavar="PEM",
            show_default=False,
            help="With a tls:// --scheduler: the cluster's CA certificate (as for dask scheduler "
            "and dask worker). Without the TLS options, Dask's configuration "
            "(distributed.comm.tls.*) applies.",
        ),
    ] = None,
    tls_cert: Annotated[
        Path | None,
        typer.Option(
            "--tls-cert", metavar="PEM", show_default=False, help="This client's certificate."
        ),
    ] = None,
    tls_key: Annotated[
        Path | None,
        typer.Option(
            "--tls-key",
            metavar="PEM",
            show_default=False,
            help="This client's private key (if --tls-cert does not hold it).",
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
    from ..runner.sigint import sigint_to_main

    with sigint_to_main():  # first, so that every thread started later blocks SIGINT
        _check_executor(executor, scheduler)  # with dask: imports distributed
        if force and (keep_stale or retry_failed):
            fail_bad_input(
                f"--force reruns every case: it excludes {'--keep-stale' if keep_stale else '--retry-failed'}"
            )
        security = _tls_security(executor, scheduler, (tls_ca_file, tls_cert, tls_key))
        limit = _max_memory_bytes(max_memory, workers, executor)
        _run(
            scenario,
            out,
            workers,
            force,
            executor,
            scheduler,
            rebuild,
            None if method is None else str(method),
            tuple(sets or ()),
            limit,
            RunOptions(keep_stale, retry_failed, security),
        )


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """What a run does with stored cases, and the Dask client's TLS security."""

    keep_stale: bool = False
    retry_failed: bool = False
    security: Any = None  # a distributed.Security, or None


def _tls_security(executor: Executor, scheduler: str | None, files: tuple[Path | None, ...]) -> Any:
    """The Dask client's ``distributed.Security`` from the TLS options; warn on an open address.

    Exit 2 if TLS options are given without a tls:// Dask scheduler, or their
    files are missing. An unencrypted scheduler address that is not loopback
    gets a warning on stderr: anyone who reaches it can run code here.
    """
    from ..runner.dask_security import insecure_address, insecure_warning, tls_security

    given = [f for f in files if f is not None]
    if given and (executor != Executor.dask or not (scheduler or "").startswith("tls://")):
        fail_bad_input(
            "--tls-ca-file, --tls-cert and --tls-key need --executor dask with a tls:// --scheduler"
        )
    if executor == Executor.dask and scheduler and insecure_address(scheduler):
        typer.echo(insecure_warning(scheduler), err=True)
    if not given:
        return None
    with exit_on_bad_input():
        return tls_security(*(None if f is None else str(f) for f in files))


def _max_memory_bytes(max_memory: float | None, workers: int, executor: Executor) -> int | None:
    """``--max-memory`` in bytes, or its default; exit 2 if it is not a positive number.

    On Dask the workers' machines are not this one: only an explicit value applies.
    """
    if max_memory is not None and not (math.isfinite(max_memory) and max_memory > 0):
        fail_bad_input(f"--max-memory: must be a positive number of GB, got {max_memory!r}")
    if max_memory is None:
        max_memory = default_max_memory_gb(workers) if executor == Executor.local else None
    return None if max_memory is None else int(max_memory * GB)


def _check_executor(executor: Executor, scheduler: str | None) -> None:
    """``--executor`` and ``--scheduler`` go together; exit 2 (nothing written) if not."""
    if executor == Executor.dask and not scheduler:
        fail_bad_input("--executor dask needs --scheduler ADDRESS (e.g. tcp://host:8786)")
    if executor != Executor.dask and scheduler is not None:
        fail_bad_input("--scheduler is only used with --executor dask")
    if executor == Executor.dask:
        from ..runner.dask_executor import DASK_MISSING, dask_available

        if not dask_available():
            fail_bad_input(DASK_MISSING)


def _run(
    scenario: Path,
    out: Path,
    workers: int,
    force: bool,
    executor: Executor = Executor.local,
    scheduler: str | None = None,
    rebuild: bool = False,
    method: str | None = None,
    sets: Sequence[str] = (),
    max_memory: int | None = None,
    options: RunOptions = RunOptions(),
) -> None:
    """The body of :func:`run`."""
    from ..control.estimate import case_cost
    from ..runner.spec import DaskCluster, LocalPool, Sweep

    prepared = None
    try:
        scenario_obj, cases, text = prepared = _prepare(scenario, out, rebuild, method, sets)
        case_fn = _case_fn_or_exit()
        preload = worker_preload(cases)
        if executor == Executor.local and workers > 1 and len(cases) > 1:
            from ..runner import pool

            preload = warmed_preload(preload, text)
            try:
                pool.prestart(preload)  # the workers' imports overlap with this process's own
            finally:
                os.environ.pop(WARM_ENV, None)  # the fork server has it; nothing else needs it
        from .. import store  # pyarrow and the runner: imported while the fork server starts
        from ..runner import sweep

        root = store.results_dir(out, scenario_obj.name)
        with exit_on_bad_input():  # the folder is in use by another run
            spec = (
                DaskCluster(scheduler, max_memory, options.security)
                if executor == Executor.dask and scheduler
                else LocalPool(workers, max_memory, preload=preload)
            )
            rows = sweep.run_sweep(
                Sweep(
                    scenario_obj,
                    cases,
                    out,
                    case_fn,
                    spec,
                    force=force,
                    progress=True,
                    scenario_text=text,
                    label=str(root),
                    cost=case_cost,
                    keep_stale=options.keep_stale,
                    retry_failed=options.retry_failed,
                )
            )
    except KeyboardInterrupt:
        if prepared is None:
            raise typer.Exit(EXIT_INTERRUPTED) from None
        from .. import store

        _interrupted(store.results_dir(out, prepared[0].name), prepared[1])
    except typer.Exit:
        raise
    except Exception as exc:  # internal failure: traceback to the log, one line to stderr
        from .. import store

        where = log_traceback(
            store.results_dir(out, prepared[0].name) if prepared else out, RUN_ERROR_LOG
        )
        fail_internal(f"internal failure: {type(exc).__name__}: {exc} ({where})")
    print_table(summary_table(rows, title=scenario_obj.name))
    line = status_counts(rows)
    resumed = sum(bool(r.get("resumed")) for r in rows)
    if resumed:
        line += f" ({resumed} marked * were stored by an earlier run)"
    print_lines(f"results in {root}")
    print_lines([line, *stale_lines(rows, len(cases))])
