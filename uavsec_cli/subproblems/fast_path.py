"""What reaches into cvxpy's internals to import and compile, with :mod:`.solving` to solve.

The rest of the package uses cvxpy's public API only. Six shortcuts depend
on cvxpy's private structure: points 1, 2, 4 and 5 here, 3 and 6 in
:mod:`.solving`. They are tested against cvxpy's own path on every
subproblem (tests/test_fast_path.py) and the cvxpy versions they were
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

3. Clarabel on cvxpy's compiled data, primal values only: :mod:`.solving`.

4. **Parameter values without cvxpy's projection test** (:func:`set_value`),
   the same checks for the attributes the subproblems use.

5. **The parameter-to-data step without its sparse slicing**
   (:func:`matrix_from_tensor`): on every re-solve cvxpy multiplies its
   cached tensors by the parameter vector and then cuts the result into the
   solver's A, b, c and P through several scipy constructions, slices and
   checks, which cost a vector-method solve more than the products (0.4 of
   its 1.9x of case wall over solver time). The same products give the same
   values and the same arrays are put together directly, bit for bit.

6. Clarabel without cvxpy's chain: :mod:`.solving`.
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
from cvxpy.reductions.solvers.conic_solvers import conic_solver as _conic  # noqa: E402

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

canon_interface: Any = importlib.import_module("cvxpy.cvxcore.python.canonInterface")
_ORIGINAL_TENSOR = canon_interface.get_matrix_from_tensor
_LAST_COLUMN: dict[int, tuple[Any, np.ndarray, bool]] = {}  # id(indices) -> (indices, rows, unique)


def last_column(indices: np.ndarray, start: int) -> tuple[np.ndarray, bool]:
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

    def cvxpy_s():
        return _ORIGINAL_TENSOR(
            problem_data_tensor,
            param_vec,
            var_length,
            nonzero_rows=nonzero_rows,
            with_offset=with_offset,
            problem_data_index=problem_data_index,
        )

    if (
        param_vec is None
        or problem_data_index is None
        or (nonzero_rows is not None and nonzero_rows.size > 0)
    ):
        return cvxpy_s()
    indices, indptr, shape = problem_data_index
    flat = problem_data_tensor @ param_vec
    if not with_offset:
        return sp.csc_array((flat, indices, indptr), shape=shape), None
    start = int(indptr[-2])
    rows, unique = last_column(indices, start)
    if not unique:
        return cvxpy_s()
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
    canon_interface.get_matrix_from_tensor = matrix_from_tensor


def uninstall_tensor() -> None:
    """Restore cvxpy's own (for tests that compare the two)."""
    canon_interface.get_matrix_from_tensor = _ORIGINAL_TENSOR


install_tensor()
