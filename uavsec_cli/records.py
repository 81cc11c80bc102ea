"""What one finished case hands to the store (docs/results.md).

The controller fills a :class:`CaseResult`; the store writes it. Neither knows
the other: this module is the contract between them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

# Column order of each table (units and meanings: docs/results.md). Swept keys are extra
# columns of ``cases`` (named by the dotted key, e.g. "mpc.horizon").
CASES_COLUMNS = (
    "case_id",
    "method",
    "seed",
    "status",
    "n_slots",
    "reached_goal",
    "final_distance_m",
    "mean_secrecy_bps_hz",
    "mean_total_power_w",
    "mean_transmit_power_w",
    "energy_j",
    "wall_s",
    "solver_s",
    "method_solver",  # [solver] method: "sdp" | "vector"
    # Eavesdroppers (docs/uncertainty.md): the design, the true positions, and what leaked.
    "robust_design",
    "n_eavesdroppers",
    "n_protected",
    "eve_true_x_m",
    "eve_true_y_m",
    "mean_secrecy_true_bps_hz",
    "mean_eve_rate_true_bps_hz",
    "mean_secrecy_worst_bps_hz",
    "mean_eve_rate_worst_bps_hz",
    "eve_outage_fraction",
    "max_eve_gap_bps_hz",
    "peak_rss_mb",  # peak resident memory of the process that ran the case [MB]
)
SLOTS_COLUMNS = (
    "case_id",
    "slot",
    "t_s",
    "x_m",
    "y_m",
    "z_m",
    "vx_mps",
    "vy_mps",
    "vz_mps",
    "dx_m",
    "dy_m",
    "dz_m",
    "dist_to_goal_m",
    "p_fly_w",
    "p_tx_w",
    "p_an_w",
    "p_total_w",
    "secrecy_sum_bps_hz",
    "feasible",
    "max_violation",
    "inner_iterations",
    "step_wall_s",
    "solver_s",
    "status",  # "ok" if every solve of the slot succeeded, else its failures: "P5@2: failed: ..."
    "w_re",
    "w_im",
    "m_re",
    "m_im",
    # Eavesdroppers (docs/uncertainty.md): the design's worst protected point, the true
    # positions, the worst point of the measuring grid of every disc, and the outage flag.
    "eve_rate_design_bps_hz",
    "eve_rate_true_bps_hz",
    "eve_rate_true_each_bps_hz",
    "secrecy_true_bps_hz",
    "eve_rate_worst_bps_hz",
    "secrecy_worst_bps_hz",
    "eve_outage",
)
USERS_COLUMNS = (
    "case_id",
    "slot",
    "user",
    "rate_bps_hz",
    "eve_rate_bps_hz",
    "secrecy_bps_hz",
    "rank1_gap",
)
ITERATIONS_COLUMNS = (
    "case_id",
    "slot",
    "iteration",
    "stage",
    "objective",
    "violation",
    "penalized_objective",
    "solver_s",
    "status",
)
TABLES = {
    "cases": CASES_COLUMNS,
    "slots": SLOTS_COLUMNS,
    "users": USERS_COLUMNS,
    "iterations": ITERATIONS_COLUMNS,
}

# Case status values.
STATUS_OK = "ok"  # every slot feasible
STATUS_INFEASIBLE = "infeasible"  # ran to the end, some slot violated a rate constraint
STATUS_FAILED = "failed"  # could not continue (solver failure, internal error)


@dataclass
class CaseResult:
    """Rows of the four tables for one case, plus a free-text log."""

    case: dict  # one row of ``cases`` (swept keys included)
    slots: list[dict] = field(default_factory=list)
    users: list[dict] = field(default_factory=list)
    iterations: list[dict] = field(default_factory=list)
    log: str = ""  # e.g. a traceback when status == "failed"
    cause: str = ""  # why the case failed, one line ("RuntimeError: ..."); "" unless it did

    @property
    def status(self) -> str:
        """The case's outcome, STATUS_OK / STATUS_INFEASIBLE / STATUS_FAILED: its ``cases`` row's."""
        return str(self.case.get("status", ""))
