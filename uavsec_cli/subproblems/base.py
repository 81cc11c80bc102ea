"""What the three subproblems share: solving with fallbacks, statistics, caching.

Each subproblem is compiled once per shape with cvxpy Parameters (DPP; docs/model.md, "Solving")
and re-solved with new parameter values. ``reuse=False`` rebuilds the problem
before every solve, as MATLAB CVX does: the honest baseline for benchmarks.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from ..problem.planned import splits_signal
from .fast_path import set_value
from .solving import solve_attempt

LN2 = float(np.log(2.0))
# Ordered attempts: Clarabel (gap and feasibility 1e-7), Clarabel relaxed, Clarabel
# unequilibrated, then SCS.
# cvxpy keeps one Clarabel solver per problem and carries its settings over
# from solve to solve, so every attempt sets every key it changes: a relaxed
# retry must not leak into the next case's solves (results must not depend on
# which cases a worker ran before). SCS runs cold for the same reason.
ATTEMPTS = (
    (
        "CLARABEL",
        {
            "tol_gap_abs": 1e-7,
            "tol_gap_rel": 1e-7,
            "tol_feas": 1e-7,
            "max_iter": 200,
            "static_regularization_constant": 1e-8,
        },
        False,
    ),
    (
        "CLARABEL",
        {
            "tol_gap_abs": 1e-6,
            "tol_gap_rel": 1e-6,
            "tol_feas": 1e-6,
            "max_iter": 400,
            "static_regularization_constant": 1e-7,
        },
        False,
    ),
    # Without equilibration and with shorter steps Clarabel solved P4 instances
    # on which both attempts above stalled (measured on saved failures).
    (
        "CLARABEL",
        {
            "tol_gap_abs": 1e-6,
            "tol_gap_rel": 1e-6,
            "tol_feas": 1e-6,
            "max_iter": 400,
            "static_regularization_constant": 1e-7,
            "equilibrate_enable": False,
            "max_step_fraction": 0.9,
        },
        False,
    ),
    ("SCS", {"eps_abs": 1e-6, "eps_rel": 1e-6, "max_iters": 20000}, False),
)
# P4's exponential cones: at 1e-7 Clarabel stalls near 1e-6 and ends "almost solved"
# after ~90 iterations, where 1e-6 is reached in ~30 (3x less solver time, the
# same objective to 2e-6 relative; measured on the reference case). The SDPs
# keep 1e-7: their step must not raise Phi (docs/model.md).
ATTEMPTS_1E6 = (
    (
        "CLARABEL",
        {**ATTEMPTS[0][1], "tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "tol_feas": 1e-6},
        False,
    ),
) + ATTEMPTS[1:]
ACCEPTED = (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)


@dataclass(frozen=True)
class SolveStats:
    """Outcome of one subproblem solve, over all attempts."""

    status: str  # cvxpy status of the accepted attempt, or "failed: ..." / "error: ..."
    solver_s: float  # the solvers' own time, summed over attempts [s]
    wall_s: float  # wall time of the whole solve call, parameter updates included [s]
    ok: bool  # a usable solution was produced
    solver: str = ""  # the solver that produced it


INACCURATE_MAX_VIOLATION = (
    1e-4  # an "optimal_inaccurate" point is used only if this close to feasible
)


def _finite(variables) -> bool:
    return all(v.value is not None and np.all(np.isfinite(v.value)) for v in variables)


def _clear(variables) -> None:
    """Forget the variables' values."""
    for v in variables:
        v.value = None


def _is_panic(exc: BaseException) -> bool:
    """A Rust solver's panic (pyo3's PanicException, e.g. Clarabel's "Eigval error").

    pyo3 derives it from BaseException, so ``except Exception`` misses it and
    it would end the whole sweep; it is a solver failure like any other.
    """
    return type(exc).__name__ == "PanicException"


def _usable(problem: cp.Problem, variables, solver: str) -> bool:
    """A finite solution; an inaccurate one must also (nearly) satisfy every constraint.

    An "inaccurate" point (SCS's, or Clarabel's AlmostSolved) can be far from
    feasible: Clarabel ended AlmostSolved on a P6.1 with the UAV on a user at
    ground level (channel gains 1e8 times the noise) with the AN matrix's
    Hermitian blocks 3e3 apart (an equality constraint) and an eigenvalue of
    -1.4, i.e. no covariance at all: its rates were the log of a negative
    number, NaN. Such a point is a failed attempt and the next one is tried.
    """
    if problem.status not in ACCEPTED or not _finite(variables):
        return False
    if problem.status == cp.OPTIMAL:
        return True
    with np.errstate(invalid="ignore", divide="ignore"):  # e.g. log of a negative argument: NaN
        violations = [float(np.max(c.violation(), initial=0.0)) for c in problem.constraints]
    return all(v <= INACCURATE_MAX_VIOLATION for v in violations)  # a NaN violation is not usable


def solve_with_fallback(
    problem: cp.Problem, variables, attempts=ATTEMPTS
) -> tuple[str, float, bool, str]:
    """Solve, retrying with relaxed Clarabel settings and then SCS (docs/decisions.md, "Numerics and solver").

    Returns (status, summed solver time, ok, solver name). Never raises on a
    solver failure (SolverError, a numerical error, a solver panic, a status
    other than optimal, a solution with NaN or inf in any variable): the caller
    keeps its previous iterate and records the status.
    The status names every failed attempt before the one accepted, e.g.
    ``"optimal (SCS after CLARABEL:SolverError, CLARABEL:SolverError)"``. An
    attempt that raises reports no solver time; its wall time is counted instead.
    """
    solver_s = 0.0
    statuses = []
    for solver, opts, warm in attempts:
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():  # the status is recorded; the warning adds nothing
                warnings.simplefilter("ignore", UserWarning)
                solve_time = solve_attempt(problem, solver, opts, warm)
        except (cp.error.SolverError, ArithmeticError, ValueError) as exc:
            solver_s += time.perf_counter() - t0
            statuses.append(f"{solver}:{type(exc).__name__}")
            continue
        except BaseException as exc:  # noqa: BLE001  (re-raised unless it is a solver panic)
            if not _is_panic(exc):
                raise
            solver_s += time.perf_counter() - t0
            statuses.append(f"{solver}:{type(exc).__name__}")
            continue
        solver_s += float(solve_time or 0.0)
        if _usable(problem, variables, solver):
            status = (
                problem.status
                if not statuses
                else f"{problem.status} ({solver} after {', '.join(statuses)})"
            )
            return status, solver_s, True, solver
        finite = problem.status not in ACCEPTED or _finite(variables)
        if not finite:  # discard it: cvxpy evaluates expressions at the variables' values when
            _clear(
                variables
            )  # it recompiles for another solver, and a NaN there would raise forever
        statuses.append(f"{solver}:{problem.status}" + ("" if finite else " but NaN/inf"))
    return "failed: " + ", ".join(statuses), solver_s, False, ""


def elastic_rate_parameters() -> dict:
    """Parameters of the elastic rate terms: varpi_3, the slack price, R_min and R_max.

    The slack price is ``mpc.slack_penalty`` in P5.2 and P6.1 and
    ``slack_penalty * mpc.p4_slack_scale`` in P4 (:func:`set_elastic_rate_parameters`).
    """
    return {
        "secrecy_weight": cp.Parameter(nonneg=True, name="secrecy_weight"),
        "slack_price": cp.Parameter(nonneg=True, name="slack_price"),
        "min_user_rate": cp.Parameter(name="min_user_rate"),
        "max_eve_rate": cp.Parameter(name="max_eve_rate"),
    }


def elastic_rate_terms(Rv, Cv, sr, sc, p: dict):
    """R_k >= R_min and C_e,k <= R_max with priced nonnegative slacks, and the secrecy cost.

    ``Rv`` and ``Cv`` are the bounds of R_k and C_e,k; returns (constraints, cost)
    with cost = varpi_3 * sum(C - R) + slack_penalty * sum(slacks).
    """
    # eq. 19g: R_k >= R_min and eq. 19h: C_e,k <= R_max, each with its slack (docs/model.md,
    # "Constraints"); the secrecy term -varpi_3 sum_k (R_k - C_e,k) of J (eq. 19, 20)
    cons = [Rv + sr >= p["min_user_rate"], Cv - sc <= p["max_eve_rate"]]
    return cons, p["secrecy_weight"] * cp.sum(Cv - Rv) + p["slack_price"] * cp.sum(sr + sc)


# The outage design plans on R_min (1 + this) and R_max (1 - this): where its Grams are the LoS
# rows themselves (a plos node whose NLoS probability is within its share of eps) the achieved
# rate has a point mass at the design's, and a solution on the constraint, to the solver's
# tolerance, would count as an outage on every LoS draw (docs/model.md, "Outage design").
OUTAGE_RATE_MARGIN = 1e-3


def set_elastic_rate_parameters(p: dict, data, slack_scale: float = 1.0) -> None:
    """Values of :func:`elastic_rate_parameters` from the case; the slack price times ``slack_scale``;
    under the outage design R_min and R_max with the margin OUTAGE_RATE_MARGIN.

    P4 passes ``mpc.p4_slack_scale``: with the beams frozen it would otherwise
    price crossing a binding rate constraint (which the next P5.2 removes by
    re-pointing the beams) as a full violation, and hold the UAV short of the
    goal. A scale of 1 is the paper's single price.
    """
    set_value(p["secrecy_weight"], data.weights.secrecy)
    set_value(p["slack_price"], data.mpc.slack_penalty * slack_scale)
    margin = OUTAGE_RATE_MARGIN if splits_signal(data) else 0.0
    set_value(p["min_user_rate"], data.limits.r_min_bps_hz * (1.0 + margin))
    set_value(p["max_eve_rate"], data.limits.r_max_bps_hz * (1.0 - margin))


class Subproblem:
    """Base class: owns its cvxpy problem; subclasses define _build, _set and _extract."""

    stage = ""
    attempts = ATTEMPTS  # solver attempts, in order (solve_with_fallback)
    problem: cp.Problem  # built by _build
    par: dict[str, cp.Parameter]  # its parameters by name, set by _set

    def __init__(self, K: int, N: int, H: int, *, reuse: bool = True, points: int = 1, **shape):
        self.K, self.N, self.H, self.reuse = K, N, H, reuse
        self.P = points  # eavesdropper positions protected (CaseData.eve_points): one bound of C_e,k each
        self.shape = shape
        self._build()
        assert self.problem.is_dpp(), f"{type(self).__name__} is not DPP"

    def _rate_variables(self, rows: int) -> None:
        """Rv, Cv (bounds of R_k and C_e,k) and their slacks sr, sc, each (rows, K)."""
        self.Rv = cp.Variable((rows, self.K), name="rate_lower_bound")  # lower bounds of R_k
        self.Cv = cp.Variable((rows, self.K), name="eve_rate_upper_bound")  # upper bounds of C_e,k
        self.sr = cp.Variable(
            (rows, self.K), nonneg=True, name="rate_slack"
        )  # slack of R_k >= R_min
        self.sc = cp.Variable(
            (rows, self.K), nonneg=True, name="eve_rate_slack"
        )  # slack of C_e,k <= R_max

    def _elastic_problem(self, cost, cons: list) -> cp.Problem:
        """Minimise cost plus the priced rate slacks, subject to cons and the elastic rate constraints."""
        rate_cons, rate_cost = elastic_rate_terms(self.Rv, self.Cv, self.sr, self.sc, self.par)
        return cp.Problem(cp.Minimize(cost + rate_cost), cons + rate_cons)

    def _build(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _set(self, it, data) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _extract(self, it, data):  # pragma: no cover - abstract
        raise NotImplementedError

    def step(self, it, data):
        """Update the parameters from the iterate, solve, return (new iterate, SolveStats).

        On failure the previous iterate is returned unchanged, with the status.
        """
        t0 = time.perf_counter()
        if not self.reuse:
            self._build()
        self._set(it, data)
        status, solver_s, ok, solver = solve_with_fallback(
            self.problem, self.problem.variables(), self.attempts
        )
        new = self._extract(it, data) if ok else it
        return new, SolveStats(status, solver_s, time.perf_counter() - t0, ok, solver)


def column_times_ones(v, cols: int):
    """A length-P expression as a (P, cols) matrix, each column v (for one bound per point and user)."""
    return cp.reshape(v, (v.shape[0], 1), order="F") @ np.ones((1, cols))


def ones_times_row(v, rows: int):
    """A length-K expression as a (rows, K) matrix, each row v."""
    return np.ones((rows, 1)) @ cp.reshape(v, (1, v.shape[0]), order="F")


# Several protected eavesdropper points (P > 1) are written as (P, K) matrix expressions, one per
# slot: cvxpy compiles those in a fraction of the time P scalar bounds take (first solve at P = 17,
# loaded machine: P4 27 -> 7 s, P6 9.5 -> 1.3 s, vector P6 52 -> 10 s). P = 1 keeps its scalar form.


# Hermitian N x N matrices W = A + jB are optimised as real symmetric 2N x 2N
# PSD variables [[A, -B], [B, A]] (the same cone cvxpy would build from a complex
# variable, without its costly complex-to-real unpacking on every solve).


def real_psd_variable(N: int, name: str | None = None):
    """A real 2N x 2N PSD variable with the block structure of a Hermitian N x N matrix."""
    X = cp.Variable((2 * N, 2 * N), PSD=True, name=name)
    return X, [X[:N, :N] == X[N:, N:], X[:N, N:] == -X[N:, :N]]


def real_left_block(X, N: int):
    """vec_F of the left 2N x N block [A; B] of a real-embedded Hermitian variable."""
    return cp.vec(X[:, :N], order="F")


def real_rows(X: np.ndarray) -> np.ndarray:
    """Rows r with Tr(X W) = r @ vec_F([A; B]) for Hermitian X (..., N, N) and W = A + jB.

    Re Tr(X W) = <Re X, A> + <Im X, B> since A is symmetric and B antisymmetric.
    """
    X = np.asarray(X)
    block = np.concatenate([np.real(X), np.imag(X)], axis=-2)  # (..., 2N, N)
    return np.swapaxes(block, -1, -2).reshape(X.shape[:-2] + (-1,))


def hermitian_value(Xv: np.ndarray) -> np.ndarray:
    """W = A + jB from the value of a real-embedded variable (symmetrised against round-off)."""
    N = Xv.shape[-1] // 2
    A, B = Xv[..., :N, :N], Xv[..., N:, :N]
    A = 0.5 * (A + np.swapaxes(A, -1, -2))
    B = 0.5 * (B - np.swapaxes(B, -1, -2))
    return A + 1j * B


def real_embedding(W: np.ndarray) -> np.ndarray:
    """[[A, -B], [B, A]] of Hermitian W = A + jB (for assigning points in tests)."""
    A, B = np.real(W), np.imag(W)
    return np.block([[A, -B], [B, A]])
