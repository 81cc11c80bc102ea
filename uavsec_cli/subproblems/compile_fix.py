"""A faster, smaller cone restructuring step for cvxpy's compilation (importing applies it).

When cvxpy compiles a parametrized (DPP) problem for a conic solver, it
reorders the rows of every second-order and exponential cone constraint
(``ConicSolver.format_constraints``). It does so block by block: the problem
tensor, reshaped to (constraint rows) x (variables x parameters) columns, is
cut into one slice per constraint and each slice is multiplied by that
constraint's small reordering matrix. Each of those products allocates
work space and an index array as long as the column count, so compile time
and memory grow with (number of cone constraints) x (variables) x
(parameters): cubically in the number of slots of a problem. Measured here
(cvxpy 1.9) on P4 at K = 4: 650 MB at 10 slots, 4.6 GB at 20, and the 15 GB
that the OOM killer ended at BCD's 40.

This module replaces the block-diagonal operator cvxpy builds for that step
by one sparse block-diagonal matrix with the same blocks (identity for
zero, nonnegative and PSD constraints, minus identity for equalities), so
the reordering is a single sparse product: the same matrix, in one pass.
The compiled data are identical (tests/test_compile_fix.py compares them
with cvxpy's own on each subproblem). Where a block is not a plain sparse
matrix or identity, cvxpy's own operator is used.
"""

from __future__ import annotations

import scipy.sparse as sp
from cvxpy.reductions.solvers.conic_solvers import conic_solver as _conic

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
