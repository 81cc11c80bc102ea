"""Run a scenario's cases, in a process pool or on a Dask cluster, into the result store.

The runner knows nothing about the physics: it takes the case function
(``uavsec_cli.control.case_runner.run_case`` in production, a test double in
the tests) as an argument. Workers only compute; the parent process alone
writes files, one case at a time as results arrive, so stored data never
depend on the worker count, the executor, the completion order or process ids
(docs/results.md).

Executors: ``local`` (this process, or worker processes from a fork server,
:mod:`uavsec_cli.pool`, where a worker that dies fails only its case) and
``dask`` (an existing ``distributed`` cluster, given by its scheduler address;
the optional extra ``uavsec[dask]``).
"""

from __future__ import annotations

import functools
import threading
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import closing, contextmanager
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa

from uavsec_cli import pool as worker_pool
from uavsec_cli import store
from uavsec_cli.errors import UsageError
from uavsec_cli.records import SUMMARY_COLUMNS, CaseResult
from uavsec_cli.store import ResultsInUseError  # noqa: F401  (re-exported for the CLI)

CaseFn = Callable[..., CaseResult]  # case_fn(case, on_slot=None) -> CaseResult
EXECUTORS = ("local", "dask")
DASK_MISSING = "the dask executor needs the distributed package: pip install 'uavsec[dask]'"
DASK_CLOSE_S = 10  # longest wait for the Dask client to close [s]


@dataclass(frozen=True)
class CaseFnRef:
    """A case function named by module and attribute, imported where it is first called.

    It pickles as its two names, so the parent of a worker pool never
    imports the controller (numpy, scipy, cvxpy): the workers' fork server
    has it already.
    """

    module: str
    name: str

    def __call__(self, case, on_slot=None):
        import importlib

        fn = getattr(importlib.import_module(self.module), self.name)
        return fn(case, on_slot=on_slot) if on_slot is not None else fn(case)


@dataclass
class CaseOutcome:
    """What a worker hands back for one case: Arrow tables ready to store, and the log."""

    case_id: str
    status: str
    tables: dict[str, pa.Table]
    log: str


# --------------------------------------------------------------------------- one case


def _case_row(row: Mapping, case, wall_s: float) -> dict:
    """The ``cases`` row of a result, with identity, swept keys and wall time filled in."""
    row = dict(row)
    if row.get("case_id", case.case_id) != case.case_id:
        raise ValueError(f"case_fn returned case_id {row['case_id']!r} for case {case.case_id!r}")
    row.setdefault("case_id", case.case_id)
    row.setdefault("method", case.method)
    row.setdefault("seed", case.seed)
    row.setdefault("wall_s", wall_s)
    for key, value in case.swept:
        row.setdefault(key, value)
    return row


def _failure_log(case, tb: str) -> str:
    """Log text of a case whose case function raised."""
    return f"{_case_head(case)}\n\n{tb}"


def _case_head(case) -> str:
    swept = ", ".join(f"{k}={v!r}" for k, v in case.swept)
    head = f"case {case.case_id} failed (method={case.method}, seed={case.seed}"
    return f"{head}{', ' + swept if swept else ''})"


def execute_case(
    case_fn: CaseFn,
    case,
    swept: Sequence[pa.Field],
    on_slot: Callable[[int, int], None] | None = None,
    max_memory: int | None = None,
) -> CaseOutcome:
    """Run one case and convert its rows to Arrow tables.

    Any exception from ``case_fn`` (or from rows that break the schema) makes
    the case ``failed``, with the traceback as its log; so does an allocation
    beyond ``max_memory`` bytes of address space (MemoryError). The case's
    peak resident memory is recorded (``peak_rss_mb``: of the process that
    ran it, from the case's start where Linux can reset the peak).
    ``KeyboardInterrupt`` is not caught: it stops the sweep.
    """
    return outcome_of(case, worker_pool.compute_case(case_fn, case, on_slot, max_memory), swept)


def outcome_of(case, computed: worker_pool.Computed, swept: Sequence[pa.Field]) -> CaseOutcome:
    """A computed case as Arrow tables and its log; rows outside the contract fail the case."""
    if computed.result is not None:
        try:
            result = computed.result
            row = _case_row(result.case, case, computed.wall_s)
            row.setdefault("peak_rss_mb", computed.peak_rss_mb)
            full = CaseResult(row, result.slots, result.users, result.iterations, result.log)
            tables, log = store.case_tables(full, swept), result.log
            return CaseOutcome(
                case.case_id, tables["cases"].column("status")[0].as_py(), tables, log
            )
        except Exception:
            computed = worker_pool.Computed(
                None, computed.wall_s, computed.peak_rss_mb, traceback.format_exc()
            )
    tables = _failed_tables(case, swept, computed.wall_s, computed.peak_rss_mb)
    return CaseOutcome(
        case.case_id,
        tables["cases"].column("status")[0].as_py(),
        tables,
        _failure_log(case, computed.traceback),
    )


def _failed_tables(case, swept, wall_s: float, peak_rss_mb: float | None) -> dict[str, pa.Table]:
    """The tables of a case that could not run: one ``cases`` row, status failed."""
    solver = getattr(getattr(case, "scenario", None), "solver", None)
    row = store.failed_case_row(
        case.case_id,
        case.method,
        case.seed,
        dict(case.swept),
        wall_s,
        getattr(solver, "method", None),
        peak_rss_mb=peak_rss_mb,
    )
    return store.case_tables(CaseResult(row), swept)


def died_outcome(death: worker_pool.Death, swept: Sequence[pa.Field]) -> CaseOutcome:
    """The failed case of a worker that died while running it, with the cause as its log."""
    case = death.case
    seen = (
        f", last seen at {death.peak_rss_mb:.0f} MB resident"
        if death.peak_rss_mb is not None
        else ""
    )
    log = (
        f"{_case_head(case)}\n\nits worker process died after {death.wall_s:.1f} s{seen}: "
        f"{death.cause}\n(exit code {death.exitcode}; the other cases ran on in a new worker)\n"
    )
    tables = _failed_tables(case, swept, death.wall_s, death.peak_rss_mb)
    return CaseOutcome(case.case_id, tables["cases"].column("status")[0].as_py(), tables, log)


# --------------------------------------------------------------------------- execution


def _run_inline(
    case_fn: CaseFn, cases: Sequence, swept, reporter, max_memory: int | None = None
) -> Iterator[CaseOutcome]:
    """Run cases one after another in this process, with a per-case slot bar."""
    for case in cases:
        reporter.case_started(case)
        yield execute_case(case_fn, case, swept, on_slot=reporter.on_slot, max_memory=max_memory)


def _run_pool(
    case_fn: CaseFn,
    cases: Sequence,
    swept,
    workers: int,
    reporter=None,
    max_memory: int | None = None,
) -> Iterator[CaseOutcome]:
    """Run cases in worker processes (uavsec_cli.pool); yield outcomes as they complete.

    A worker that dies mid-case gives that case a failed outcome naming the
    cause; a new worker runs the remaining cases. With one worker and a
    reporter, the running case's slots are reported.
    """
    # Workers only compute (no Arrow, no pandas there); this process makes the tables.
    task = functools.partial(worker_pool.compute_task, case_fn=case_fn, max_memory=max_memory)
    slot_bar = reporter if workers == 1 and getattr(reporter, "on_slot", None) else None
    started: set[str] = set()

    def on_slot(case, i, n):
        if case.case_id not in started:
            started.add(case.case_id)
            slot_bar.case_started(case)
        slot_bar.on_slot(i, n)

    # pyarrow imports pandas on the first conversion of rows: have that happen
    # now, while the fork server is still importing the controller.
    pa.array([0.0])
    events = worker_pool.run_tasks(task, cases, workers, on_slot if slot_bar else None)
    with closing(events):
        for kind, value in events:
            yield (
                outcome_of(value.case, value, swept)
                if kind == "done"
                else died_outcome(value, swept)
            )


def dask_available() -> bool:
    """True if ``distributed`` (the extra ``uavsec[dask]``) can be imported."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


_CASE_LOCK = threading.Lock()


def execute_case_serially(
    case_fn: CaseFn, case, swept: Sequence[pa.Field], max_memory: int | None = None
) -> CaseOutcome:
    """:func:`execute_case`, one at a time per process: the Dask task.

    A Dask worker may run several tasks at once in threads, but the compiled
    subproblems are cached per process and are not thread-safe, so cases of
    one worker process take turns. Parallelism comes from worker processes
    (``dask worker --nworkers N --nthreads 1``).
    """
    with _CASE_LOCK:
        return execute_case(case_fn, case, swept, max_memory=max_memory)


def _dask_client(scheduler: str):
    """A ``distributed.Client`` connected to ``scheduler``; UsageError if that fails."""
    try:
        import distributed
    except ImportError:
        raise UsageError(DASK_MISSING, key="--executor") from None
    try:
        return distributed.Client(scheduler, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise UsageError(
            f"cannot connect to the Dask scheduler at {scheduler!r}: {type(exc).__name__}: {exc}",
            key="--scheduler",
        ) from None


def _run_dask(
    case_fn: CaseFn,
    cases: Sequence,
    swept,
    scheduler: str,
    client=None,
    max_memory: int | None = None,
) -> Iterator[CaseOutcome]:
    """Run cases on the Dask cluster at ``scheduler``; yield outcomes as they complete.

    ``pure=False``: every case is its own task, never deduplicated or served
    from the cluster's memory of an earlier, identical call. A case whose
    task fails on the cluster (its worker died more often than the scheduler's
    ``allowed-failures``: KilledWorker, or any other error outside the case
    function) is stored as failed with that error; the others go on. On Ctrl-C or an
    error the cases not yet finished are cancelled (a task already running on
    a worker finishes there, and its result is dropped). The client closes at
    the end, unless it was given connected (``client``): then its owner closes
    it. The workers are the cluster's own: they are never stopped.
    """
    import distributed

    owned = client is None
    if owned:
        client = _dask_client(scheduler)
    futures: list = []
    try:
        futures = client.map(
            execute_case_serially,
            [case_fn] * len(cases),
            list(cases),
            [tuple(swept)] * len(cases),
            [max_memory] * len(cases),
            pure=False,
        )
        case_of = {fut.key: case for fut, case in zip(futures, cases)}
        for fut in distributed.as_completed(futures, loop=client.loop):  # wakes every 0.1 s
            try:
                outcome = fut.result()
            except Exception as exc:  # noqa: BLE001  (the task, not the case function, failed)
                outcome = _lost_outcome(case_of[fut.key], swept, exc)
            fut.release()  # the parent has it; the cluster may forget it
            yield outcome
    except BaseException:
        try:
            client.cancel(futures)
        except Exception:  # noqa: BLE001  (the client may be broken already)
            pass
        raise
    finally:
        if owned:
            _close_client(client)


def _lost_outcome(case, swept, exc: BaseException) -> CaseOutcome:
    """The failed case of a Dask task that did not return (e.g. KilledWorker: its worker died)."""
    cause = f"{type(exc).__name__}: {exc}"
    if type(exc).__name__ == "KilledWorker":
        cause += (
            "\n(the Dask worker running it died, e.g. killed by the OS for its memory, "
            "as often as the scheduler allows; the other cases ran on)"
        )
    log = f"{_case_head(case)}\n\nthe Dask task did not return: {cause}\n"
    tables = _failed_tables(case, swept, float("nan"), None)
    return CaseOutcome(case.case_id, tables["cases"].column("status")[0].as_py(), tables, log)


def _close_client(client) -> None:
    """Close a Dask client, whatever state it is in."""
    try:
        client.close(timeout=DASK_CLOSE_S)
    except Exception:  # noqa: BLE001  (closing is best effort)
        pass


# --------------------------------------------------------------------------- progress


class _NoProgress:
    """Progress reporter that shows nothing."""

    on_slot = None

    def case_started(self, case) -> None:
        """Nothing to show."""

    def case_done(self, outcome: CaseOutcome) -> None:
        """Nothing to show."""


class _RichProgress:
    """Progress bars on stderr: finished cases with ETA, and, inline, the slots of the current case."""

    def __init__(self, progress, n_cases: int, n_skipped: int, inline: bool):
        self.progress = progress
        label = f"cases ({n_skipped} already done)" if n_skipped else "cases"
        self.cases_task = progress.add_task(label, total=n_cases)
        self.slot_task = progress.add_task("slots", total=None, visible=False) if inline else None

    def case_started(self, case) -> None:
        """Reset the slot bar for a new case."""
        if self.slot_task is not None:
            self.progress.reset(
                self.slot_task,
                total=None,
                visible=True,
                description=f"  {case.method} {case.case_id}",
            )

    def on_slot(self, slot_index: int, max_slots: int) -> None:
        """Called by the case function after each slot."""
        self.progress.update(self.slot_task, total=max_slots, completed=slot_index + 1)

    def case_done(self, outcome: CaseOutcome) -> None:
        """Advance the cases bar."""
        self.progress.advance(self.cases_task)

    def finish(self) -> None:
        """Hide the slot bar once no case is running."""
        if self.slot_task is not None:
            self.progress.update(self.slot_task, visible=False)


@contextmanager
def _reporter(enabled: bool, n_cases: int, n_skipped: int, inline: bool):
    """A progress reporter: rich bars on stderr if enabled, else a silent one."""
    if not enabled or n_cases == 0:
        yield _NoProgress()
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=Console(stderr=True)) as progress:
        reporter = _RichProgress(progress, n_cases, n_skipped, inline)
        try:
            yield reporter
        finally:
            reporter.finish()


# --------------------------------------------------------------------------- sweep


def _resolved_text(scenario) -> str:
    """The resolved TOML text of a scenario (the loader's serializer)."""
    from uavsec_cli.scenario.loader import scenario_to_toml

    return scenario_to_toml(scenario)


def _check_unique(cases: Sequence) -> None:
    """Case ids must be unique: each names its files."""
    seen: set[str] = set()
    for case in cases:
        if case.case_id in seen:
            raise ValueError(f"duplicate case_id {case.case_id!r} in the case list")
        seen.add(case.case_id)


def _split_done(root: Path, cases: Sequence, schema: pa.Schema, force: bool):
    """Split cases into (to run, already complete); a stale-schema case is rerun."""
    if force:
        return list(cases), []
    complete = store.completed_case_ids(root)
    done = [
        c
        for c in cases
        if c.case_id in complete and store.stored_schema_matches(root, c.case_id, schema)
    ]
    done_ids = {c.case_id for c in done}
    return [c for c in cases if c.case_id not in done_ids], done


def _remove_stale(root: Path, cases: Sequence) -> list[str]:
    """Delete complete cases that the scenario no longer has; return their ids."""
    stale = sorted(store.completed_case_ids(root) - {c.case_id for c in cases})
    for case_id in stale:
        store.remove_case(root, case_id)
    return stale


def _new_manifest(
    scenario, cases, done, workers, force, stale, root, executor="local", scheduler=None
) -> dict:
    """The manifest at the start of a run: every case pending or already stored."""
    statuses = store.stored_statuses(root, [c.case_id for c in done])
    entries = {
        c.case_id: {
            "method": c.method,
            "seed": c.seed,
            "swept": dict(c.swept),
            "status": statuses.get(c.case_id, "pending"),
            "resumed": c.case_id in statuses,
        }
        for c in cases
    }
    return {
        "scenario": scenario.name,
        "figure": scenario.figure,
        "versions": store.package_versions(),
        "git_commit": store.git_commit(),
        "started_at": store.now_iso(),
        "ended_at": None,
        "state": "running",
        "executor": executor,
        "scheduler": scheduler,
        "workers": workers if executor == "local" else None,
        "force": force,
        "n_cases": len(cases),
        "removed_stale_cases": stale,
        "cases": entries,
    }


def run_sweep(
    scenario,
    cases: Sequence,
    out_dir,
    case_fn: CaseFn,
    workers: int = 2,
    force: bool = False,
    progress: bool = True,
    *,
    scenario_text: str | None = None,
    label: str | None = None,
    executor: str = "local",
    scheduler: str | None = None,
    isolate: bool = False,
    max_memory: int | None = None,
    cost: Callable | None = None,
) -> list[dict]:
    """Run every incomplete case of a scenario and store the results.

    Parameters
    ----------
    scenario : Scenario
        The resolved scenario; its ``name`` names the folder ``<out_dir>/<name>``.
    cases : sequence of Case
        ``expand_cases(scenario)``; the summary follows this order.
    out_dir : path
        Parent of the results folder.
    case_fn : callable
        ``case_fn(case, on_slot=None) -> CaseResult``; must pickle when ``workers > 1``
        or with Dask (and be importable on the Dask workers).
    workers : int
        Worker processes of the local executor; 1 runs inline in this
        process unless ``isolate`` (either way with a per-case slot bar).
        Ignored with Dask.
    force : bool
        Rerun and rewrite cases that are already complete.
    progress : bool
        Show progress bars on stderr.
    scenario_text : str, optional
        The resolved TOML to store as ``scenario.toml``; default: the loader's
        ``scenario_to_toml(scenario)``.
    label : str, optional
        How the folder is named in error messages (default ``<out_dir>/<name>``).
    executor : {"local", "dask"}
        ``local``: this process or a process pool; ``dask``: the Dask cluster
        at ``scheduler``. Stored tables are the same either way.
    scheduler : str, optional
        The Dask scheduler's address, e.g. ``tcp://host:8786``; required with
        ``executor="dask"`` and only then.
    isolate : bool
        Run every case in a worker process, even with ``workers=1``: a case
        whose process dies (out of memory, a crash in the solver, a signal)
        is then stored as failed and the sweep goes on. ``uavsec run`` sets it.
    max_memory : int, optional
        Address space allowed per case [bytes] (RLIMIT_AS while the case
        runs); beyond it the case fails (MemoryError). None: no limit.
    cost : callable, optional
        ``cost(case)``, an estimate of a case's run time; cases start in
        decreasing cost (the stored tables and the summary do not depend on
        the order).

    Returns
    -------
    list of dict
        One summary row per case (see :func:`sweep_summary`).

    Raises
    ------
    ResultsInUseError
        Another run holds the folder's lock.
    UsageError
        ``executor="dask"`` and ``distributed`` is not installed, or the
        scheduler cannot be reached.
    KeyboardInterrupt
        On Ctrl-C, after stopping the workers; finished cases are kept and no
        partial file is left, so a rerun resumes.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {executor!r}")
    if (executor == "dask") != (scheduler is not None):
        raise ValueError("a scheduler address is needed with executor='dask', and only then")
    _check_unique(cases)
    root = store.results_dir(out_dir, scenario.name)
    with store.locked(root, label or str(root)):
        store.init_results_dir(root)
        store.clean_partial(root)
        swept = store.sweep_fields(scenario)
        stale = _remove_stale(root, cases)
        store.write_scenario_text(
            root, scenario_text if scenario_text is not None else _resolved_text(scenario)
        )
        todo, done = _split_done(root, cases, store.table_schema("cases", swept), force)
        manifest = _new_manifest(
            scenario, cases, done, workers, force, stale, root, executor, scheduler
        )
        store.write_manifest(root, manifest)
        try:
            plan = _Plan(workers, isolate, max_memory, scheduler if executor == "dask" else None)
            _run_and_store(
                root, case_fn, longest_first(todo, cost), swept, plan, progress, len(done), manifest
            )
            manifest["state"] = "finished"
        except KeyboardInterrupt:
            manifest["state"] = "interrupted"
            raise
        except BaseException:
            manifest["state"] = "error"
            raise
        finally:
            store.clean_partial(root)
            manifest["ended_at"] = store.now_iso()
            store.write_manifest(root, manifest)
    return sweep_summary(root, cases, ran={c.case_id for c in todo})


@dataclass(frozen=True)
class _Plan:
    """How the cases of one run are executed (see :func:`run_sweep`)."""

    workers: int
    isolate: bool
    max_memory: int | None
    scheduler: str | None


def longest_first(cases: Sequence, cost: Callable | None) -> list:
    """Cases in decreasing estimated cost (stable: ties keep their order); as given without ``cost``.

    Starting the longest cases first keeps every worker busy to the end of a
    sweep instead of leaving one long case to run alone.
    """
    if cost is None:
        return list(cases)
    ranked = sorted(enumerate(cases), key=lambda ic: (-float(cost(ic[1])), ic[0]))
    return [case for _, case in ranked]


def _run_and_store(root, case_fn, todo, swept, plan: _Plan, progress, n_done, manifest) -> None:
    """Compute the cases to run and store each one as soon as it arrives.

    With a ``scheduler`` the cases run on that Dask cluster, else locally.
    """
    if not todo:
        return
    client = _dask_client(plan.scheduler) if plan.scheduler is not None else None  # before any bar
    try:
        _compute_and_store(root, case_fn, todo, swept, plan, progress, n_done, manifest, client)
    finally:
        if client is not None:
            _close_client(client)


def _compute_and_store(
    root, case_fn, todo, swept, plan: _Plan, progress, n_done, manifest, client
) -> None:
    """The body of :func:`_run_and_store`, once the Dask client (if any) is connected."""
    workers = min(plan.workers, len(todo))
    local = plan.scheduler is None
    inline = local and workers == 1 and not plan.isolate
    with _reporter(progress, len(todo), n_done, inline=local and workers == 1) as reporter:
        if not local:
            outcomes = _run_dask(case_fn, todo, swept, plan.scheduler, client, plan.max_memory)
        elif inline:
            outcomes = _run_inline(case_fn, todo, swept, reporter, plan.max_memory)
        else:
            outcomes = _run_pool(case_fn, todo, swept, workers, reporter, plan.max_memory)
        with closing(outcomes):
            for outcome in outcomes:
                store.write_case(root, outcome.tables, outcome.log)
                manifest["cases"][outcome.case_id]["status"] = outcome.status
                store.write_manifest(root, manifest)
                reporter.case_done(outcome)


def sweep_summary(root, cases: Sequence, ran: set[str] = frozenset()) -> list[dict]:
    """One dict per complete case, in ``cases`` order, for the CLI's summary table.

    Keys: those of :data:`SUMMARY_COLUMNS`, ``swept`` (a dict of the swept
    values) and ``resumed`` (True if the case was stored by an earlier run).
    """
    rows = []
    for case in cases:
        stored = store.read_case_row(root, case.case_id)
        if stored is None:
            continue
        row = {name: stored.get(name) for name in SUMMARY_COLUMNS}
        row["swept"] = {key: stored.get(key) for key, _ in case.swept}
        row["resumed"] = case.case_id not in ran
        rows.append(row)
    return rows


__all__ = [
    "CaseFnRef",
    "CaseOutcome",
    "ResultsInUseError",
    "dask_available",
    "died_outcome",
    "execute_case",
    "longest_first",
    "outcome_of",
    "execute_case_serially",
    "run_sweep",
    "sweep_summary",
    "SUMMARY_COLUMNS",
    "EXECUTORS",
    "DASK_MISSING",
]
