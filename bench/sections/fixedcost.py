"""Section "fixedcost": a run's fixed cost (imports, compilation, whole `uavsec run`s), per revision.

With ``--before REV ...`` every measurement runs on those revisions' code too,
interleaved with this checkout's (bench/fresh.py). The sweeps are the shipped
CI scenario (scenarios/ci/benchmarks.toml) with a few keys changed, written as
plain TOML of only those keys, so that older revisions read them too.
"""

from __future__ import annotations

import functools
import tempfile
from collections.abc import Sequence
from pathlib import Path

from common import ci_scenario, ci_toml, load_note, table
from fresh import Run, compile_cost, fastest_interleaved, import_time, parallel_ceiling, run_time

# Cases at their goal: nothing to solve (the CI geometry with start = goal, default mpc and
# disturbance, no bcd table).
EMPTY_SET = {
    "name": "bench-empty",
    "methods": ["online_mpc"],
    "seeds": [0, 1, 2, 3],
    "uav.start_m": [1000.0, 0.0, 600.0],
    "uav.goal_m": [1000.0, 0.0, 600.0],
    "mpc": None,
    "bcd": None,
    "disturbance": None,
}
# Short flights: the CI geometry to 2 km at up to 25 m/s, N_p = 3, a gaussian disturbance.
SHORT_SET = {
    "name": "bench-short",
    "methods": ["online_mpc", "offline_mpc"],
    "seeds": [0, 1],
    "uav.goal_m": [2000.0, 0.0, 600.0],
    "limits.v_max_mps": 25.0,
    "mpc.horizon": 3,
    "bcd": None,
    "disturbance": {"model": "gaussian", "std_m": 3.0},
}
EMPTY = "4 empty cases (start = goal)"
SHORT = "4 short flights (8 slots; 2 methods x 2 seeds, K = 2, N = 4, N_p = 3)"


def fixed_cost(out: list[str], before: Sequence[str], repeats: int = 3) -> None:
    """A run's fixed cost: imports, compilation, and whole `uavsec run`s of empty and short sweeps.

    Every revision's measurement is repeated ``repeats`` times, the revisions
    interleaved (so that they share the machine's load), and the fastest kept.
    """
    revs: list[str | None] = [*before, None]
    name = {rev: f"at {rev}" if rev else "now" for rev in revs}
    parts = {
        "parent (uavsec_cli.cli, uavsec_cli.runner.sweep)": [
            "uavsec_cli.cli",
            "uavsec_cli.runner.sweep|uavsec_cli.runner",  # the runner was one module before
        ],
        "controller (uavsec_cli.control.fly_case)": ["uavsec_cli.control.fly_case"],
        "controller and subproblems (cvxpy): what a case that solves imports": [
            "uavsec_cli.control.fly_case",
            "uavsec_cli.subproblems",
        ],
    }
    short = ci_scenario("benchmarks", SHORT_SET)
    rows = []
    for label, modules in parts.items():
        times = {rev: min(import_time(modules, rev) for _ in range(repeats)) for rev in revs}
        rows.append([f"import {label}", *(f"{times[rev]:.2f}" for rev in revs)])
    rows.append(
        [
            "compile P4 + P5.2 + P6.1 (K = 2, N = 4, N_p = 3): first solve minus re-solve",
            *(f"{min(compile_cost(short, rev) for _ in range(repeats)):.2f}" for rev in revs),
        ]
    )
    runs: dict[tuple, Run] = {}
    with tempfile.TemporaryDirectory() as tmp:
        files = {EMPTY: Path(tmp) / "empty.toml", SHORT: Path(tmp) / "short.toml"}
        files[EMPTY].write_text(ci_toml("benchmarks", EMPTY_SET))
        files[SHORT].write_text(ci_toml("benchmarks", SHORT_SET))
        for label, path in files.items():
            for workers in (1, 2):
                best = fastest_interleaved(
                    functools.partial(run_time, path, workers), revs, repeats
                )
                runs.update({(label, workers, rev): best[rev] for rev in revs})
                rows.append(
                    [
                        f"`uavsec run`, {label}, --workers {workers}",
                        *(f"{runs[label, workers, rev].wall:.2f}" for rev in revs),
                    ]
                )
            rows.append(
                [
                    f"speed-up 2 workers / 1, {label}",
                    *(
                        f"{runs[label, 1, rev].wall / runs[label, 2, rev].wall:.2f}x"
                        for rev in revs
                    ),
                ]
            )
        rows.append(
            [
                f"{SHORT}: the cases' own wall times, summed (1 worker)",
                *(f"{runs[SHORT, 1, rev].case_wall:.2f}" for rev in revs),
            ]
        )
        rows.append(  # the 2-worker run's best: the same run, its cases split evenly
            [
                f"{SHORT}: 1 worker's wall less half its cases' (2 ideal workers)",
                *(
                    f"{runs[SHORT, 1, rev].wall - runs[SHORT, 1, rev].case_wall / 2:.2f}"
                    for rev in revs
                ),
            ]
        )
    ceilings = sorted(parallel_ceiling() for _ in range(repeats))
    out.append(
        table(
            f"Fixed cost of a run [s] (fastest of {repeats}; fresh processes)",
            ["what", *(name[rev] for rev in revs)],
            rows,
        )
    )
    out.append(
        f"Measured with {load_note()} at the end, the revisions interleaved, so the ratios "
        "between the columns are the comparison; absolute times are this machine's. A run is "
        "the `uavsec` command as pip installs it for that revision (its workers import the "
        "command's script as their main module).\n"
    )
    out.append(
        f"This machine's own ceiling: two single-threaded numpy QR loops at once finish "
        f"{ceilings[len(ceilings) // 2]:.2f}x faster than one after the other (median of "
        f"{repeats}; {ceilings[0]:.2f}x-{ceilings[-1]:.2f}x), the 2-worker speed-up of work "
        "with no fixed cost at all. The machine's speed drifts from minute to minute (the "
        "same run repeated differs by 10-20 %), so ratios within one column are the firmest "
        "numbers here.\n"
    )
    one, two = runs[SHORT, 1, None], runs[SHORT, 2, None]
    ceiling = ceilings[len(ceilings) // 2]
    best_two = one.wall - one.case_wall + one.case_wall / ceiling
    out.append(
        f"What that ceiling allows the {SHORT} (this checkout): the 1-worker run's part outside "
        f"its cases ({one.wall - one.case_wall:.2f} s: start, imports, compilation, storing) "
        f"unchanged and its cases ({one.case_wall:.2f} s) shared at {ceiling:.2f}x give "
        f"{best_two:.2f} s on 2 workers, a speed-up of at most **{one.wall / best_two:.2f}x**; "
        f"measured {one.wall / two.wall:.2f}x ({two.wall - best_two:+.2f} s against that "
        "best). A speed-up of short sweeps measures this fixed part more than the workers.\n"
    )
    out.append(FIXED_COST_NOTE)


FIXED_COST_NOTE = (
    'What changed (docs/decisions.md, "A run\'s fixed cost"): the parent imports neither pandas '
    "nor the controller: its tables are built from numpy buffers (pyarrow's `pa.array` imports "
    "pandas on its first call) and Parquet files are read one by one (`pq.read_table` imports "
    "pyarrow.dataset, and pandas with it); cvxpy is imported without scipy.stats and "
    "scipy.optimize, and only when a case builds its first problem; the workers' fork server "
    "starts as soon as the cases are known and imports cvxpy only for a sweep that solves "
    "something; the `uavsec` script imports the CLI only when called (each worker imports the "
    "script); workers only compute and the parent makes the tables; the fork server compiles "
    "each distinct problem shape once before it forks the workers (control/warm.py), which "
    "used to compile their own side by side (about 1 s each for the short flights). The last "
    "two rows show how much of the 1-worker run a second worker could take at best.\n"
)
