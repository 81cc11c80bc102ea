"""The quickstart with [solver] method = "vector": end to end, the same acceptance as tests/test_quickstart.py.

The end-to-end checks of test_quickstart.py (tables and columns, goal reached,
stored rates and powers equal an exact recompute, constraints on feasible
slots and >= 90 % feasible, Phi monotone in P5/P6, honest timing) are
imported and run here against a `uavsec run` of a temporary copy of
scenarios/quickstart.toml that selects the vector solver.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_quickstart import (  # noqa: F401  (collected here, with this module's `run` fixture)
    QUICKSTART,
    test_constraints_hold_on_feasible_slots,
    test_goal_reached_within_tolerance,
    test_phi_monotone_in_p5_p6_and_falls_over_rounds,
    test_store_has_every_table_and_column,
    test_stored_rates_and_powers_equal_exact_recompute,
    test_timing_columns_are_honest,
)
from typer.testing import CliRunner

from uavsec_cli.cli import app
from uavsec_cli.control.case_runner import run_case
from uavsec_cli.records import TABLES
from uavsec_cli.scenario import expand_cases, load_scenario
from uavsec_cli.store import read_table


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("vector")
    path = tmp / "quickstart_vector.toml"
    path.write_text(QUICKSTART.read_text() + '\n[solver]\nmethod = "vector"\n')
    out = tmp / "results"
    result = CliRunner().invoke(app, ["run", str(path), "--out", str(out), "--workers", "1"])
    assert result.exit_code == 0, result.output
    scenario = load_scenario(path)
    assert scenario.solver.method == "vector"
    res = out / scenario.name
    tables = {t: read_table(res, t) for t in TABLES}
    return scenario, res, tables


def test_cases_table_records_the_solver_method(run):
    _, _, t = run
    assert t["cases"].method_solver.tolist() == ["vector"]


def test_vector_beams_are_rank_one(run):
    _, _, t = run
    assert np.all(t["users"].rank1_gap.abs() < 1e-9)


@pytest.fixture(scope="module")
def direct():
    """run_case on the loaded quickstart with the solver replaced (no CLI, no store)."""
    scenario = load_scenario(QUICKSTART)
    vector = dataclasses.replace(
        scenario, solver=dataclasses.replace(scenario.solver, method="vector")
    )
    case = expand_cases(vector)[0]
    return case, run_case(case)


def test_run_case_with_vector_reaches_goal(direct):
    case, result = direct
    assert "Traceback" not in result.log, result.log
    row = result.case
    assert row["method_solver"] == "vector" and row["reached_goal"]
    assert row["final_distance_m"] <= case.scenario.mpc.goal_tolerance_m
    assert np.mean([s["feasible"] for s in result.slots]) >= 0.9
    assert all(
        r["status"] in ("optimal", "optimal_inaccurate")
        for r in result.iterations
        if r["stage"] != "init"
    )
