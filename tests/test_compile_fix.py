"""The one-pass cone restructuring (uavsec_cli.subproblems.compile_fix) compiles to cvxpy's own data."""

from __future__ import annotations

import dataclasses
import tracemalloc

import cvxpy as cp
import numpy as np
import pytest

from uavsec_cli.control.alternating import METHOD_CLASSES
from uavsec_cli.control.initial import initial_iterate
from uavsec_cli.problem.case_data import case_data
from uavsec_cli.scenario.schema import Scenario
from uavsec_cli.subproblems import compile_fix
from uavsec_cli.subproblems.trajectory import TrajectoryProblem

SLOTS = 3


def _data():
    base = Scenario()
    return case_data(
        dataclasses.replace(
            base, users=base.users[:2], uav=dataclasses.replace(base.uav, antennas=2)
        )
    )


def _compiled(cls, data, it):
    """(A, b, c) of a freshly built problem, parameters set from ``it``."""
    problem = cls(data.K, data.N, SLOTS)
    problem._set(it, data)
    compiled, _, _ = problem.problem.get_problem_data(cp.CLARABEL)
    return compiled["A"].toarray(), compiled["b"], compiled["c"]


@pytest.mark.parametrize(
    "cls",
    [TrajectoryProblem, *METHOD_CLASSES["sdp"], *METHOD_CLASSES["vector"]],
    ids=lambda c: c.__name__,
)
def test_the_compiled_problem_data_are_cvxpy_s_own(cls):
    assert compile_fix.INSTALLED
    data = _data()
    it = initial_iterate(data.start, data, SLOTS)
    fast = _compiled(cls, data, it)
    compile_fix.uninstall()
    try:
        own = _compiled(cls, data, it)
    finally:
        compile_fix.install()
    for mine, theirs in zip(fast, own):
        np.testing.assert_array_equal(mine, theirs)


def test_many_cone_constraints_compile_in_bounded_memory():
    """cvxpy's block-by-block restructuring took 750 MB on this problem; one pass needs little."""
    xs = [cp.Variable(8) for _ in range(40)]
    cons = []
    for x in xs:
        P, c = cp.Parameter((5, 8), value=np.ones((5, 8))), cp.Parameter(5, value=np.ones(5))
        cons += [cp.log(P @ x + c) >= -1, cp.norm(x) <= 1]
    problem = cp.Problem(cp.Minimize(sum(cp.sum(x) for x in xs)), cons)
    tracemalloc.start()
    try:
        problem.get_problem_data(cp.CLARABEL)
        peak = tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()
    assert peak < 150, f"compiling allocated up to {peak:.0f} MB"


def test_cvxpy_is_imported_without_scipy_stats_which_still_works_after():
    """uavsec_cli._quick_cvxpy: scipy.stats stays out of cvxpy's import, and is whole afterwards."""
    import subprocess
    import sys

    code = (
        "import sys, uavsec_cli, cvxpy\n"
        "assert 'scipy.stats' not in sys.modules, 'scipy.stats was imported with cvxpy'\n"
        "entropy = sys.modules['cvxpy.atoms.quantum_rel_entr'].entropy\n"
        "assert abs(entropy([0.5, 0.5]) - 0.6931471805599453) < 1e-12\n"
        "import scipy.stats\n"
        "assert scipy.stats.norm.cdf(0.0) == 0.5 and hasattr(scipy.stats, '__path__')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
