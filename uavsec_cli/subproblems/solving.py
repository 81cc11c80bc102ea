"""Solving a compiled problem with Clarabel: cvxpy's internals that the solve reaches into.

The other four shortcuts (the import, the one-pass cone restructuring,
parameter values, the parameter-to-data step) are in :mod:`.fast_path`; the
numbering is that module's. Tested against cvxpy's own path on every
subproblem (tests/test_fast_path.py).

3. **Clarabel on cvxpy's compiled data, primal values only**
   (:func:`solve_attempt`). ``get_problem_data`` applies the parameters,
   ``solve_via_data`` solves, and only the primal values of the problem's own
   variables are unpacked: cvxpy's ``unpack_results`` also recovers every dual
   and every auxiliary variable, which took a sixth of each MPC step of the
   vector method (docs/decisions.md, "Speed").

6. **Clarabel without cvxpy's chain** (:class:`DirectClarabel`). Each
   re-solve of a compiled problem multiplies cvxpy's own tensors by the
   parameter vector and hands Clarabel the arrays cvxpy's interface would
   (A's structure, the cones and the settings are kept from the first
   solve); the primal values go straight into the variables. Bit for bit
   the same input to the solver, so the same solution; case wall over solver
   time of the vector method 1.55 -> 1.40.
"""

from __future__ import annotations

import importlib
from typing import Any

import cvxpy as cp
import numpy as np
import scipy.sparse as sp
from cvxpy.reductions.cvx_attr2constr import CvxAttr2Constr, recover_value_for_leaf
from cvxpy.reductions.dcp2cone.cone_matrix_stuffing import ConeMatrixStuffing
from cvxpy.reductions.solution import Solution
from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import CLARABEL

from .fast_path import canon_interface, last_column

# ----------------------------------------------------------------------------- 3. solving


def _variable_offsets(problem: cp.Problem, chain, inverse) -> list:
    """(variable, offset, size, shape, lowered) of the problem's own variables in the solver's x.

    What cvxpy's chain.invert needs for the primal (ConeMatrixStuffing splits
    x by offset, CvxAttr2Constr restores attribute-lowered variables such as
    nonneg or PSD ones), for the few variables of the problem only: no duals,
    and none of the many auxiliaries the cone reduction introduced.
    """
    stuffing = lowered = None
    for reduction, inv in zip(chain.reductions, inverse):
        if isinstance(reduction, ConeMatrixStuffing):
            stuffing = inv
        elif isinstance(reduction, CvxAttr2Constr) and inv:
            lowered = inv[0]  # id2new_var
    if stuffing is None:
        raise cp.error.SolverError("the solving chain has no cone matrix stuffing to invert")
    out = []
    for var in problem.variables():
        new = lowered.get(var.id, var) if lowered else var
        offset, shape = stuffing.var_offsets[new.id], stuffing.var_shapes[new.id]
        out.append((var, offset, int(np.prod(shape, dtype=int)), shape, new is not var))
    return out


def _primal_value(x: np.ndarray, var, offset: int, size: int, shape, lowered: bool):
    """One variable's value from the solver's x (:func:`_variable_offsets`)."""
    value = np.reshape(x[offset : offset + size], shape, order="F")
    return recover_value_for_leaf(var, value) if lowered else value


def _primal_values(problem: cp.Problem, chain, inverse, x: np.ndarray) -> dict[int, Any]:
    """{variable id: value} of the problem's own variables from the solver's x."""
    return {v[0].id: _primal_value(x, *v) for v in _variable_offsets(problem, chain, inverse)}


def solve_attempt(problem: cp.Problem, solver: str, opts: dict, warm: bool) -> float:
    """One solve of a compiled problem; sets problem.status and the variables' values.

    Returns the solver's own time [s]. Clarabel runs on the problem's compiled
    data without cvxpy's chain where it can (the module's point 6, the same
    data handed over, bit for bit), else on cvxpy's compiled data with only the
    primal values of the problem's variables unpacked (point 3); other solvers
    run through ``problem.solve``. Raises cvxpy's SolverError where
    ``problem.solve`` would.
    """
    if solver != cp.CLARABEL:
        problem.solve(solver=solver, warm_start=warm, **opts)
        stats = problem.solver_stats
        return float(stats.solve_time or 0.0) if stats is not None else 0.0
    if DIRECT and not warm:
        return direct_solver(problem).solve(problem, opts)
    return chain_attempt(problem, opts, warm)


def chain_attempt(problem: cp.Problem, opts: dict, warm: bool) -> float:
    """A Clarabel solve through cvxpy's chain: its compiled data, only the primal unpacked."""
    data, chain, inverse = problem.get_problem_data(cp.CLARABEL, solver_opts=opts)
    result = chain.solve_via_data(problem, data, warm_start=warm, verbose=False, solver_opts=opts)
    status = CLARABEL.STATUS_MAP.get(str(result.status), cp.SOLVER_ERROR)
    if status in cp.settings.ERROR:
        raise cp.error.SolverError(f"Solver 'CLARABEL' failed: {result.status}")
    primal = (
        _primal_values(problem, chain, inverse, np.asarray(result.x))
        if status in cp.settings.SOLUTION_PRESENT
        else {}
    )
    problem.unpack(Solution(status, float(result.obj_val), primal, {}, {}))
    return float(result.solve_time)


# ----------------------------------------------------------------------------- 6. solving without the chain

_reduction_base: Any = importlib.import_module("cvxpy.reductions.reduction").Reduction
_clarabel_conif: Any = importlib.import_module(
    "cvxpy.reductions.solvers.conic_solvers.clarabel_conif"
)
DIRECT = True  # solve_attempt takes point 6 for Clarabel (the tests compare it with the chain)


class _Csc:
    """A CSC matrix as Clarabel's Python binding reads it: data, indices, indptr and shape.

    The binding copies each into a Rust vector element by element; from a
    Python list that is a third as long as from a numpy array (measured on
    the vector subproblems: 0.74 against 0.96 ms a set-up). ``tolist`` keeps
    every double as it is, signed zeros included.
    """

    __slots__ = ("data", "indices", "indptr", "shape", "has_canonical_format")

    def __init__(self, data, indices, indptr, shape, canonical: bool) -> None:
        self.data, self.indices, self.indptr = data, indices, indptr
        self.shape, self.has_canonical_format = shape, canonical


class DirectClarabel:
    """A compiled problem's Clarabel data, made from its parameters without cvxpy's chain.

    On every re-solve cvxpy's own path (``get_problem_data``, then
    ``solve_via_data``, then the unpacking) rebuilds its dictionaries, a
    scipy matrix for c and for A and another for A's negation, an empty
    quadratic term and its upper triangle, the cone list and the solver's
    settings, and re-evaluates the objective at the solution: about a third
    of the vector method's time outside the solver. Here what does not change
    between solves is kept from the first (the structure of A, the offset
    column's rows, the cones, the settings per attempt, the offset of each of
    the problem's variables in the solver's x) and each solve computes only
    the products of the parameter vector with cvxpy's own tensors, as cvxpy
    does. Clarabel gets the same arrays, bit for bit
    (tests/test_fast_path.py), so the same solution.

    ``problem.value`` is the solver's objective plus the constant offset
    (cvxpy's value where no solution is present); cvxpy re-evaluates the
    objective's expression instead, a last-digit difference nothing here
    reads. Problems this cannot make (variable bounds, a tensor in another
    form, repeated entries in P) take cvxpy's chain on every solve.
    """

    def __init__(self, problem: cp.Problem) -> None:
        _, chain, inverse = problem.get_problem_data(cp.CLARABEL)
        prog: Any = problem._cache.param_prog
        self.chain, self.prog = chain, prog  # a ParamConeProg (no type of its own in cvxpy)
        self.updates = [
            r
            for r in chain.reductions
            if getattr(type(r), "update_parameters", None)
            not in (None, getattr(_reduction_base, "update_parameters", None))
        ]
        self.ok = self._structure(prog)
        self.cones = _clarabel_conif.dims_to_solver_cones(prog.cone_dims)
        n = prog.x.size
        self.n = n
        self.empty_P = _Csc([], [], [0] * (n + 1), (n, n), True)
        self.vars = _variable_offsets(problem, chain, inverse)
        self.settings: dict[tuple, Any] = {}

    def _structure(self, prog) -> bool:
        """Keep A's structure; False where this path cannot make the data (then the chain does)."""
        if prog.lb_tensor is not None or prog.ub_tensor is not None:
            return False
        if not prog.total_param_size:  # no parameter vector to multiply
            return False
        self.P_perm = None
        if getattr(prog, "P", None) is not None and not self._quadratic(prog):
            return False
        q = prog.q
        if not (sp.issparse(q) and q.format in ("csc", "csr") and q.shape[0] == prog.x.size + 1):
            return False
        index = _reduced_index(prog.reduced_A)
        if index is None:
            return False
        indices, indptr, shape = index
        start = int(indptr[-2])
        rows, unique = last_column(indices, start)
        if not unique:
            return False
        # the matrix cvxpy hands over, -A, has A's structure; scipy decides its canonical format
        A = sp.csc_array(
            (np.zeros(start), indices[:start], indptr[:-1]), shape=(shape[0], shape[1] - 1)
        )
        self.start, self.rows, self.m = start, rows, shape[0]
        self.A_index = (A.indices.tolist(), A.indptr.tolist(), A.shape)
        self.A_canonical = bool(A.has_canonical_format)
        return True

    def _quadratic(self, prog) -> bool:
        """Keep the upper triangle's structure of P, as the positions in P's values it takes.

        cvxpy hands Clarabel ``triu(P).tocsc()``; with no repeated entry that
        is a fixed selection and order of P's values, found here once by
        passing each entry's own position through the same two steps.
        """
        index = _reduced_index(prog.reduced_P)
        if index is None:
            return False
        indices, indptr, shape = index
        nnz = int(indptr[-1])
        where = sp.csc_array((np.arange(1.0, nnz + 1.0), indices, indptr), shape=shape)
        upper = sp.triu(where).tocsc()
        perm = upper.data.astype(np.intp) - 1
        if np.unique(perm).size != perm.size or not np.array_equal(perm + 1.0, upper.data):
            return False  # entries were summed: leave P to cvxpy
        self.P_perm = perm
        self.P_index = (upper.indices.tolist(), upper.indptr.tolist(), upper.shape)
        self.P_canonical = bool(upper.has_canonical_format)
        return True

    def _settings(self, opts: dict):
        key = tuple(sorted(opts.items()))
        settings = self.settings.get(key)
        if settings is None:
            settings = self.settings[key] = CLARABEL.parse_solver_opts(False, opts)
        return settings

    def _param_vec(self) -> np.ndarray:
        prog = self.prog
        return canon_interface.get_parameter_vector(
            prog.total_param_size,
            prog.param_id_to_col,
            prog.param_id_to_size,
            lambda idx: np.array(prog.id_to_param[idx].value),
        )

    def _data(self, problem: cp.Problem):
        """(P, q, A, b, offset) as cvxpy's Clarabel interface hands them to Clarabel."""
        for reduction in self.updates:
            reduction.update_parameters(problem)
        param_vec = self._param_vec()
        dense = self.prog.q @ param_vec  # the objective: c and its constant (point 5)
        q = dense[: self.n] + 0.0  # what cvxpy's toarray of the sparse c gives: +0.0 off it
        offset = float(np.squeeze(dense[self.n :] + 0.0))
        flat = self.prog.reduced_A.reduced_mat @ param_vec
        b = np.zeros(self.m)
        b[self.rows] = flat[self.start :]
        indices, indptr, shape = self.A_index
        A = _Csc((-flat[: self.start]).tolist(), indices, indptr, shape, self.A_canonical)
        P = self.empty_P
        if self.P_perm is not None:
            values = (self.prog.reduced_P.reduced_mat @ param_vec)[self.P_perm]
            P = _Csc(values.tolist(), *self.P_index, self.P_canonical)
        return P, q.tolist(), A, b.tolist(), offset

    def solve(self, problem: cp.Problem, opts: dict) -> float:
        """Solve with Clarabel at ``opts``; set the status, the value and the primal values."""
        if not self.ok:
            return chain_attempt(problem, opts, False)
        import clarabel

        P, q, A, b, offset = self._data(problem)
        result = clarabel.DefaultSolver(P, q, A, b, self.cones, self._settings(opts)).solve()
        status = CLARABEL.STATUS_MAP.get(str(result.status), cp.SOLVER_ERROR)
        if status in cp.settings.ERROR:
            raise cp.error.SolverError(f"Solver 'CLARABEL' failed: {result.status}")
        if status in cp.settings.SOLUTION_PRESENT:
            x = np.asarray(result.x)
            for v in self.vars:
                v[0].save_value(_primal_value(x, *v))
            problem._value = float(result.obj_val) + offset
        elif status in cp.settings.INF_OR_UNB:  # as cvxpy's failure_solution and unpack
            for var, *_ in self.vars:
                var.save_value(None)
            infeasible = status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE)
            problem._value = float(np.inf if infeasible else -np.inf)  # type: ignore[assignment]
        else:  # what cvxpy's unpack refuses
            raise ValueError(f"Cannot unpack invalid solution: {status}")
        problem._status = status
        return float(result.solve_time)


def _reduced_index(reduced) -> tuple | None:
    """(indices, indptr, shape) of a cvxpy ReducedMat's problem data, cached as cvxpy caches it;
    None where its values are not that index's (no index, or explicit zeros kept)."""
    reduced.cache(False)
    if reduced.problem_data_index is None or reduced.mapping_nonzero is not None:
        return None
    return reduced.problem_data_index


def direct_solver(problem: cp.Problem) -> DirectClarabel:
    """The problem's :class:`DirectClarabel`, made on its first solve and kept with it."""
    direct = getattr(problem, "_uavsec_direct", None)
    if direct is None:
        direct = DirectClarabel(problem)
        problem._uavsec_direct = direct  # type: ignore[attr-defined]
    return direct
