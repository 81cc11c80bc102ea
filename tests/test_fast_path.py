"""uavsec_cli.subproblems.fast_path and .solving, the modules that use cvxpy's internals, against cvxpy's own path.

- the one-pass cone restructuring compiles to cvxpy's own data, on every subproblem;
- the Clarabel attempt on compiled data gives what ``problem.solve()`` gives, on every subproblem;
- cvxpy is imported without scipy.stats and scipy.optimize, which still work afterwards.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import tracemalloc

import cvxpy as cp
import numpy as np
import pytest

from uavsec_cli.control.alternating import method_classes
from uavsec_cli.control.initial import initial_iterate
from uavsec_cli.problem.case_data import case_data
from uavsec_cli.scenario.schema import Scenario
from uavsec_cli.subproblems import base, fast_path, solving
from uavsec_cli.subproblems.trajectory import TrajectoryProblem

SLOTS = 3


def _data():
    base = Scenario()
    return case_data(
        dataclasses.replace(
            base, users=base.users[:2], uav=dataclasses.replace(base.uav, antennas=2)
        )
    )


# P4's forms (shape keywords, required): the linear distance, the tangent power bound, signed climb.
P4_FORMS = dict(distance_form="linear", power_bound="tangent", descent_power="signed")


def _build(cls, data):
    """A freshly built problem of ``cls`` for ``data``'s K, N over SLOTS slots."""
    return cls(data.K, data.N, SLOTS, **(P4_FORMS if cls is TrajectoryProblem else {}))


def _compiled(cls, data, it):
    """(A, b, c) of a freshly built problem, parameters set from ``it``."""
    problem = _build(cls, data)
    problem._set(it, data)
    compiled, _, _ = problem.problem.get_problem_data(cp.CLARABEL)
    return compiled["A"].toarray(), compiled["b"], compiled["c"]


@pytest.mark.parametrize(
    "cls",
    [TrajectoryProblem, *method_classes()["sdp"], *method_classes()["vector"]],
    ids=lambda c: c.__name__,
)
def test_the_compiled_problem_data_are_cvxpy_s_own(cls):
    assert fast_path.INSTALLED
    data = _data()
    it = initial_iterate(data.start, data, SLOTS)
    fast = _compiled(cls, data, it)
    fast_path.uninstall()
    try:
        own = _compiled(cls, data, it)
    finally:
        fast_path.install()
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
    """scipy.stats and scipy.optimize stay out of cvxpy's import by the subproblems, and are whole
    afterwards, whatever cvxpy of the declared range takes from them.

    cvxpy 1.9.0-1.9.3 import ``entropy`` from scipy.stats (the stand-in's lazy function), 1.9.4
    imports nothing from it; every version asks scipy.optimize only whether it is installed.
    """
    import subprocess
    import sys

    code = (
        "import sys, types, uavsec_cli.subproblems, cvxpy\n"
        "from uavsec_cli.subproblems import fast_path\n"
        "assert 'scipy.stats' not in sys.modules, 'scipy.stats was imported with cvxpy'\n"
        "assert 'scipy.optimize' not in sys.modules, 'scipy.optimize was imported with cvxpy'\n"
        "assert 'SCIPY' in cvxpy.installed_solvers()\n"
        "held = [(m.__name__, k) for m in list(sys.modules.values()) if isinstance(m, types.ModuleType)\n"
        "        and m.__name__.startswith('cvxpy') for k, v in vars(m).items()\n"
        "        if isinstance(v, types.ModuleType) and 'stand-in' in (v.__doc__ or '')]\n"
        "assert not held, f'cvxpy holds a stand-in module: {held}'\n"
        "lazy = [m for m in list(sys.modules.values()) if getattr(m, 'entropy', None) is fast_path.entropy\n"
        "        and m is not fast_path]\n"
        "for m in lazy:  # where cvxpy took entropy from the stand-in, it works\n"
        "    assert abs(m.entropy([0.5, 0.5]) - 0.6931471805599453) < 1e-12, m.__name__\n"
        "print(len(lazy))\n"
        "import scipy.stats\n"
        "assert scipy.stats.norm.cdf(0.0) == 0.5 and hasattr(scipy.stats, '__path__')\n"
        "from scipy import optimize\n"
        "assert abs(optimize.brentq(lambda x: x - 0.25, 0.0, 1.0) - 0.25) < 1e-12\n"
        "assert hasattr(optimize, '__path__')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    takes_entropy = "from scipy.stats import entropy" in inspect.getsource(
        importlib.import_module("cvxpy.atoms.quantum_rel_entr")
    )
    assert done.stdout.split() == (["1"] if takes_entropy else ["0"]), done.stdout


def every_subproblem():
    """P4, P5 and P6 of both methods, compiled for a two-user, two-antenna case."""
    data = _data()
    for method, (beams, noise) in method_classes().items():
        for cls in (TrajectoryProblem, beams, noise):
            yield pytest.param(data, cls, id=f"{method}-{cls.__name__}")


@pytest.mark.parametrize("data, cls", list(every_subproblem()))
def test_the_clarabel_attempt_matches_cvxpys_own_solve(data, cls):
    """solve_attempt unpacks only the primal: the same status, objective and values as problem.solve()."""
    sub = _build(cls, data)
    sub._set(initial_iterate(data.start, data, SLOTS), data)
    opts = base.ATTEMPTS[0][1]
    solve_time = solving.solve_attempt(sub.problem, "CLARABEL", opts, False)
    ours = {v.id: v.value for v in sub.problem.variables()}
    status, value = sub.problem.status, sub.problem.value
    sub.problem.solve(solver="CLARABEL", warm_start=False, **opts)
    assert status == sub.problem.status == cp.OPTIMAL
    # problem.value is the solver's objective (point 6), cvxpy's the objective re-evaluated at
    # the solution: equal within the solver's tolerances (gap and feasibility 1e-7)
    assert solve_time > 0 and value == pytest.approx(sub.problem.value, rel=1e-6, abs=1e-7)
    for v in sub.problem.variables():
        np.testing.assert_allclose(ours[v.id], v.value, rtol=1e-9, atol=1e-12, err_msg=v.name())


def _resolve_data(cls, data, its):
    """The arrays handed to Clarabel on re-solves of one compiled problem, one set per iterate."""
    problem = _build(cls, data)
    out = []
    for it in its:
        problem._set(it, data)
        compiled, _, _ = problem.problem.get_problem_data(
            cp.CLARABEL, solver_opts=base.ATTEMPTS[0][1]
        )
        arrays = []
        for key in ("A", "P"):
            m = compiled.get(key)
            if m is not None:
                m = m.tocsc()
                arrays += [m.data, m.indices, m.indptr, np.array(m.shape)]
        out.append(arrays + [np.asarray(compiled["b"]), np.asarray(compiled["c"])])
    return out


@pytest.mark.parametrize(
    "cls",
    [TrajectoryProblem, *method_classes()["sdp"], *method_classes()["vector"]],
    ids=lambda c: c.__name__,
)
def test_the_parameter_to_data_step_gives_cvxpy_s_arrays_bit_for_bit(cls):
    """fast_path.matrix_from_tensor: the same A, P, b, c as cvxpy's own, on re-solves too."""
    data = _data()
    first = initial_iterate(data.start, data, SLOTS)
    moved = dataclasses.replace(first, q=first.q + np.array([150.0, -40.0, 10.0]))
    fast = _resolve_data(cls, data, [first, moved, first])
    fast_path.uninstall_tensor()
    try:
        own = _resolve_data(cls, data, [first, moved, first])
    finally:
        fast_path.install_tensor()
    assert len(fast) == len(own) == 3
    for mine, theirs in zip(fast, own):
        assert len(mine) == len(theirs)
        for a, b in zip(mine, theirs):
            assert a.shape == b.shape
            assert a.tobytes() == b.tobytes()  # bit for bit, signed zeros and index types included


def _chain_clarabel_input(problem):
    """What cvxpy's own Clarabel interface hands the solver: (P, q, A, b) of the compiled problem."""
    import scipy.sparse as sp

    data, _, _ = problem.get_problem_data(cp.CLARABEL, solver_opts=base.ATTEMPTS[0][1])
    q = np.asarray(data["c"])
    P = data.get("P")
    P = sp.triu(P if P is not None else sp.csc_array((q.size, q.size))).tocsc()
    return P, q, data["A"], np.asarray(data["b"])


@pytest.mark.parametrize("data, cls", list(every_subproblem()))
def test_the_direct_clarabel_data_are_the_chain_s_bit_for_bit(data, cls):
    """Point 6: the arrays made without cvxpy's chain are those its Clarabel interface makes,
    on a first solve and on re-solves at moved iterates, and so is the solution."""
    sub = _build(cls, data)
    first = initial_iterate(data.start, data, SLOTS)
    moved = dataclasses.replace(first, q=first.q + np.array([150.0, -40.0, 10.0]))
    direct = solving.direct_solver(sub.problem)
    assert direct.ok, "this subproblem takes cvxpy's chain on every solve"
    for it in (first, moved, first):
        sub._set(it, data)
        P, q, A, b, _ = direct._data(sub.problem)
        theirs = _chain_clarabel_input(sub.problem)
        for mine, own in ((P, theirs[0]), (A, theirs[2])):
            assert tuple(mine.shape) == own.shape
            assert mine.has_canonical_format == own.has_canonical_format
            assert np.array(mine.data).tobytes() == own.data.tobytes()  # signed zeros too
            assert list(mine.indices) == own.indices.tolist()
            assert list(mine.indptr) == own.indptr.tolist()
        assert np.array(q).tobytes() == theirs[1].tobytes()
        assert np.array(b).tobytes() == theirs[3].tobytes()
        opts = base.ATTEMPTS[0][1]
        t_direct = solving.solve_attempt(sub.problem, "CLARABEL", opts, False)
        ours = {v.id: v.value for v in sub.problem.variables()}
        status = sub.problem.status
        solving.chain_attempt(sub.problem, opts, False)
        assert t_direct > 0 and status == sub.problem.status == cp.OPTIMAL
        for v in sub.problem.variables():
            assert ours[v.id].tobytes() == np.asarray(v.value).tobytes(), v.name()
