"""The convex subproblems of Algorithm 1 (P4, P5.2, P6.1 and the vector forms of P5, P6).

:mod:`.fast_path` is imported first: it imports cvxpy (without scipy.stats)
and installs the one-pass compile step before any subproblem is built.
"""

from . import fast_path  # noqa: F401  (before any subproblem imports cvxpy)
