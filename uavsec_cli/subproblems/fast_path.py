"""Everything here that reaches into cvxpy's internals, in one module.

The rest of the package uses cvxpy's public API only. Six shortcuts depend
on cvxpy's private structure; they are tested against cvxpy's own path on
every subproblem (tests/test_fast_path.py) and the cvxpy versions they were
tested with are the range pyproject.toml allows.

1. **Importing cvxpy without scipy.stats.** cvxpy's ``atoms.quantum_rel_entr``
   does ``from scipy.stats import entropy`` at import time, and importing
   scipy.stats (hundreds of docstrings parsed) was the largest single part of
   importing the controller: about a second of the ~3 s before a worker can
   start its first case, measured with ``python -X importtime``. While cvxpy
   is imported below, a stand-in ``scipy.stats`` offers ``entropy`` as a thin
   function that imports the real one when first called; the stand-in is
   removed once cvxpy is in, so ``import scipy.stats`` anywhere afterwards gets
   the real module. Where scipy.stats or cvxpy is already imported, or the
   stand-in is not enough (cvxpy asks for more of scipy.stats), cvxpy is
   imported the ordinary way. scipy.optimize gets the same treatment: cvxpy
   imports it only to learn that its SciPy solver is installed (never used
   here), 0.3-0.6 s of every worker's start. ``uavsec_cli.subproblems`` imports this module
   first, so every subproblem's ``import cvxpy`` finds it done.

2. **A one-pass cone restructuring** (:func:`block_diag_operator`). When cvxpy
   compiles a parametrized (DPP) problem for a conic solver, it reorders the
   rows of every second-order and exponential cone constraint
   (``ConicSolver.format_constraints``) block by block: the problem tensor,
   reshaped to (constraint rows) x (variables x parameters) columns, is cut
   into one slice per constraint and each slice is multiplied by that
   constraint's small reordering matrix. Each product allocates work space and
   an index array as long as the column count, so compile time and memory grow
   cubically in the number of slots (measured with cvxpy 1.9 on P4 at K = 4:
   650 MB at 10 slots, 4.6 GB at 20, and the 15 GB that the OOM killer ended
   at BCD's 40). Here the block-diagonal operator cvxpy builds for that step is
   one sparse block-diagonal matrix with the same blocks (identity for zero,
   nonnegative and PSD constraints, minus identity for equalities): the same
   matrix, in one pass, and identical compiled data. Where a block is not a
   plain sparse matrix or identity, cvxpy's own operator is used. Installed on
   import.

3. **Clarabel on cvxpy's compiled data, primal values only**
   (:func:`solve_attempt`). ``get_problem_data`` applies the parameters,
   ``solve_via_data`` solves, and only the primal values of the problem's own
   variables are unpacked: cvxpy's ``unpack_results`` also recovers every dual
   and every auxiliary variable, which took a sixth of each MPC step of the
   vector method (docs/decisions.md, "Speed").

4. **Parameter values without cvxpy's projection test** (:func:`set_value`),
   the same checks for the attributes the subproblems use.

5. **The parameter-to-data step without its sparse slicing**
   (:func:`matrix_from_tensor`): on every re-solve cvxpy multiplies its
   cached tensors by the parameter vector and then cuts the result into the
   solver's A, b, c and P through several scipy constructions, slices and
   checks, which cost a vector-method solve more than the products (0.4 of
   its 1.9x of case wall over solver time). The same products give the same
   values and the same arrays are put together directly, bit for bit.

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
import sys
import types
from typing import Any

TARGET = "cvxpy"
STATS = "scipy.stats"
OPTIMIZE = "scipy.optimize"


# ----------------------------------------------------------------------------- 1. the import


def entropy(*args, **kwargs):
    """scipy.stats.entropy, imported on first use."""
    from scipy.stats import entropy as real

    return real(*args, **kwargs)


def _stand_in(name: str, attrs: dict[str, Any]) -> types.ModuleType:
    """A module standing in for ``name`` while cvxpy is imported.

    It offers ``attrs``; any other attribute asked of it imports the real
    module (the stand-in steps aside first) and hands that attribute over.
    """
    module = types.ModuleType(
        name, f"stand-in for {name} while cvxpy is imported (uavsec_cli.subproblems.fast_path)"
    )
    vars(module).update(attrs)

    def __getattr__(attr: str) -> Any:
        if attr.startswith("__"):
            raise AttributeError(attr)
        _remove(module)
        return getattr(importlib.import_module(name), attr)

    vars(module)["__getattr__"] = __getattr__  # module-level __getattr__ (PEP 562)
    return module


def _stand_ins() -> list[types.ModuleType]:
    """scipy.stats (cvxpy imports ``entropy`` from it) and scipy.optimize (cvxpy's check that
    its SciPy solver is installed imports it, 0.3-0.6 s, for a solver never used here)."""
    return [_stand_in(STATS, {"entropy": entropy}), _stand_in(OPTIMIZE, {})]


def _remove(stand_in: types.ModuleType) -> None:
    name = stand_in.__name__
    if sys.modules.get(name) is stand_in:
        del sys.modules[name]
    scipy = sys.modules.get("scipy")
    short = name.rpartition(".")[2]
    if scipy is not None and vars(scipy).get(short) is stand_in:
        delattr(scipy, short)


def _about_stand_ins(err: ImportError) -> bool:
    return any((err.name or "").startswith(name) or name in str(err) for name in (STATS, OPTIMIZE))


def _forget_partial_cvxpy() -> None:
    for name in [n for n in sys.modules if n == TARGET or n.startswith(TARGET + ".")]:
        del sys.modules[name]


def import_cvxpy() -> types.ModuleType:
    """cvxpy, imported with the scipy.stats and scipy.optimize stand-ins in place.

    Where cvxpy, scipy.stats or scipy.optimize is imported already, there is
    nothing to save and cvxpy is imported the ordinary way.
    """
    if any(name in sys.modules for name in (TARGET, STATS, OPTIMIZE)):
        import cvxpy

        return cvxpy
    stand_ins = _stand_ins()
    for module in stand_ins:
        sys.modules[module.__name__] = module
    try:
        import cvxpy
    except ImportError as err:
        if not _about_stand_ins(err):
            raise
        for module in stand_ins:
            _remove(module)
        _forget_partial_cvxpy()
        import cvxpy  # the ordinary way
    finally:
        for module in stand_ins:
            _remove(module)
    return cvxpy


import_cvxpy()

import cvxpy as cp  # noqa: E402  (imported just above, with the stand-in)
import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402
from cvxpy.reductions.cvx_attr2constr import (  # noqa: E402
    CvxAttr2Constr,
    recover_value_for_leaf,
)
from cvxpy.reductions.dcp2cone.cone_matrix_stuffing import ConeMatrixStuffing  # noqa: E402
from cvxpy.reductions.solution import Solution  # noqa: E402
from cvxpy.reductions.solvers.conic_solvers import conic_solver as _conic  # noqa: E402
from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import CLARABEL  # noqa: E402

# ----------------------------------------------------------------------------- 2. compiling

_ORIGINAL = getattr(_conic, "as_block_diag_linear_operator", None)
_HAS_OPERATORS = all(
    hasattr(_conic, name)
    for name in ("LinearOperator", "IdentityOperator", "NegativeIdentityOperator")
)


def block_diag_operator(matrices):
    """The block diagonal of cvxpy's reordering blocks, as one sparse matrix operator."""
    blocks = []
    for op in matrices:
        if isinstance(op, _conic.NegativeIdentityOperator):
            blocks.append(-sp.identity(op.shape[0], format="csr"))
        elif isinstance(op, _conic.IdentityOperator):
            blocks.append(sp.identity(op.shape[0], format="csr"))
        elif sp.issparse(op):
            blocks.append(op)
        else:  # a general linear operator: leave it to cvxpy
            assert _ORIGINAL is not None  # installed only where cvxpy has it
            return _ORIGINAL(matrices)
    matrix = sp.block_diag(blocks, format="csr")
    return _conic.LinearOperator(matrix, matrix.shape)


def install() -> bool:
    """Use :func:`block_diag_operator` in cvxpy's conic solvers; False if cvxpy lacks the hook."""
    if _ORIGINAL is None or not _HAS_OPERATORS:
        return False
    _conic.as_block_diag_linear_operator = block_diag_operator
    return True


def uninstall() -> None:
    """Restore cvxpy's own operator (for tests that compare the two)."""
    if _ORIGINAL is not None:
        _conic.as_block_diag_linear_operator = _ORIGINAL


INSTALLED = install()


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


# ----------------------------------------------------------------------------- 4. parameter values

_TOL = cp.settings.GENERAL_PROJECTION_TOL
# Attributes whose values set_value leaves to cvxpy's own setter (none is used by the subproblems).
_CVXPY_CHECKS: tuple[str, ...] = (
    "nonpos",
    "pos",
    "neg",
    "PSD",
    "NSD",
    "symmetric",
    "diag",
    "boolean",
    "integer",
)
_CVXPY_CHECKS += ("complex", "imag", "hermitian", "sparsity", "bounds")


def set_value(param: cp.Parameter, value) -> None:
    """``param.value = value`` without cvxpy's projection test, for the subproblems' ``_set``.

    cvxpy's setter projects every value onto the parameter's attributes and
    compares (``Leaf._validate_value``): about 0.14 ms a parameter, 8 % of a
    vector-method case's wall time (22 parameters a solve). This keeps what
    that test decides for the attributes used here (none, or ``nonneg``): a
    float array of the parameter's shape, stored as it is; NaN, a wrong shape,
    or a nonneg value below -GENERAL_PROJECTION_TOL raise ValueError as cvxpy
    does. Any other attribute is left to cvxpy's own setter.
    """
    kind = getattr(param, "_uavsec_kind", None)
    if kind is None:  # a parameter's attributes are fixed when it is made: decided once
        attrs = param.attributes
        own = param.sparse_idx is not None or any(attrs.get(a) for a in _CVXPY_CHECKS)
        kind = _OWN if own else (_NONNEG if attrs.get("nonneg") else _PLAIN)
        param._uavsec_kind = kind  # type: ignore[attr-defined]  # kept with the parameter
    if kind == _OWN:
        param.value = value
        return
    arr = np.asarray(value, dtype=float)  # a float array is kept, not copied, as cvxpy keeps it
    if arr.shape != param.shape:
        raise ValueError(f"Invalid dimensions {arr.shape} for Parameter value.")
    if np.isnan(arr).any():
        raise ValueError("Parameter value must be real (not NaN).")
    if kind == _NONNEG and (arr < -_TOL).any():
        raise ValueError("Parameter value must be nonnegative.")
    param._value = arr


_OWN, _PLAIN, _NONNEG = 0, 1, 2  # how set_value sets a parameter: cvxpy's setter, plain, nonneg


# ----------------------------------------------------------------------------- 5. parameters -> data

_canon: Any = importlib.import_module("cvxpy.cvxcore.python.canonInterface")
_ORIGINAL_TENSOR = _canon.get_matrix_from_tensor
_LAST_COLUMN: dict[int, tuple[Any, np.ndarray, bool]] = {}  # id(indices) -> (indices, rows, unique)


def _last_column(indices: np.ndarray, start: int) -> tuple[np.ndarray, bool]:
    """The rows of the offset column (``indices[start:]``) and whether they are distinct; cached."""
    hit = _LAST_COLUMN.get(id(indices))
    if hit is None or hit[0] is not indices:
        rows = np.asarray(indices[start:], dtype=np.intp)
        hit = (indices, rows, bool(np.unique(rows).size == rows.size))
        _LAST_COLUMN[id(indices)] = hit
    return hit[1], hit[2]


def matrix_from_tensor(
    problem_data_tensor,
    param_vec,
    var_length,
    nonzero_rows=None,
    with_offset=True,
    problem_data_index=None,
):
    """cvxpy's ``canonInterface.get_matrix_from_tensor``, without its sparse slicing, per solve.

    With a cached index (every re-solve of a compiled problem's A and P),
    cvxpy multiplies the reduced tensor by the parameter vector, wraps the
    values in a CSC matrix of the problem data and offset, and slices the
    offset column off it (a fancy-indexing copy) and into a dense vector: a
    few scipy constructions and checks that cost more than the product. Here
    the same product gives the same values, and the matrix is its first
    columns (the leading part of the data and indices, the index pointers
    less the last), the offset the last column's values put in place: the
    same arrays, bit for bit (tests/test_fast_path.py). The objective's
    tensor (no index) goes through :func:`_objective_from_tensor`. Any other
    call (no index, explicit-zero rows, an offset column with repeated rows)
    is cvxpy's own.
    """
    if (
        param_vec is not None
        and problem_data_index is None
        and (nonzero_rows is None or nonzero_rows.size == 0)
        and with_offset
        and sp.issparse(problem_data_tensor)
        and problem_data_tensor.format in ("csc", "csr")
        and problem_data_tensor.shape[0] == var_length + 1
    ):
        return _objective_from_tensor(problem_data_tensor, param_vec, var_length)
    if (
        param_vec is None
        or problem_data_index is None
        or (nonzero_rows is not None and nonzero_rows.size > 0)
    ):
        return _ORIGINAL_TENSOR(
            problem_data_tensor,
            param_vec,
            var_length,
            nonzero_rows=nonzero_rows,
            with_offset=with_offset,
            problem_data_index=problem_data_index,
        )
    indices, indptr, shape = problem_data_index
    flat = problem_data_tensor @ param_vec
    if not with_offset:
        return sp.csc_array((flat, indices, indptr), shape=shape), None
    start = int(indptr[-2])
    rows, unique = _last_column(indices, start)
    if not unique:
        return _ORIGINAL_TENSOR(
            problem_data_tensor,
            param_vec,
            var_length,
            nonzero_rows=nonzero_rows,
            with_offset=with_offset,
            problem_data_index=problem_data_index,
        )
    A = sp.csc_array((flat[:start], indices[:start], indptr[:-1]), shape=(shape[0], shape[1] - 1))
    b = np.zeros(shape[0])
    b[rows] = flat[start:]
    return A, np.squeeze(b)


def _objective_from_tensor(tensor, param_vec: np.ndarray, var_length: int):
    """The objective's (c as a 1 x n CSC row, offset d): cvxpy multiplies its tensor by the
    parameter vector made sparse, a sparse product that keeps the nonzero sums; here the
    tensor times the dense vector (the same products, summed in the same order of
    parameters: a parameter at zero adds only a signed zero), the nonzero entries kept."""
    dense = tensor @ param_vec
    row = dense[:var_length]
    kept = row != 0
    indptr = np.zeros(var_length + 1, dtype=np.int32)
    np.cumsum(kept, out=indptr[1:])
    c = sp.csc_array(
        (row[kept], np.zeros(int(indptr[-1]), dtype=np.int32), indptr), shape=(1, var_length)
    )
    return c, np.squeeze(dense[var_length:] + 0.0)  # + 0.0: a dropped zero reads as +0.0


def install_tensor() -> None:
    """Use :func:`matrix_from_tensor` for cvxpy's parameter-to-data step."""
    _canon.get_matrix_from_tensor = matrix_from_tensor


def uninstall_tensor() -> None:
    """Restore cvxpy's own (for tests that compare the two)."""
    _canon.get_matrix_from_tensor = _ORIGINAL_TENSOR


install_tensor()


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
        red = prog.reduced_A
        red.cache(False)
        if red.problem_data_index is None or red.mapping_nonzero is not None:
            return False
        indices, indptr, shape = red.problem_data_index
        start = int(indptr[-2])
        rows, unique = _last_column(indices, start)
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
        red = prog.reduced_P
        red.cache(False)
        if red.problem_data_index is None or red.mapping_nonzero is not None:
            return False
        indices, indptr, shape = red.problem_data_index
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
        return _canon.get_parameter_vector(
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


def direct_solver(problem: cp.Problem) -> DirectClarabel:
    """The problem's :class:`DirectClarabel`, made on its first solve and kept with it."""
    direct = getattr(problem, "_uavsec_direct", None)
    if direct is None:
        direct = DirectClarabel(problem)
        problem._uavsec_direct = direct  # type: ignore[attr-defined]
    return direct
