"""Per-slot, per-user and per-case records under the exact model (docs/results.md)."""

from __future__ import annotations

import numpy as np

from ..model.power import propulsion_power
from ..model.rates import rates_vectors
from ..records import STATUS_FAILED, STATUS_INFEASIBLE, STATUS_OK
from .case_data import CaseData
from .flight import FlownSlot
from .objective import rate_violation

FEASIBLE_TOL = 1e-6  # feasible = (max_violation <= 1e-6)
SLOT_OK = "ok"  # slots.status when every solve of the slot succeeded
STATUS_FAILURES_SHOWN = 3  # failures named in slots.status; the case log has them all


def slot_status(failures: list[str]) -> str:
    """``"ok"``, or the slot's failed solves, e.g. ``"P5@2: failed: CLARABEL:SolverError, ..."``.

    A failed solve kept the previous iterate (docs/model.md, "Solving"). At most
    STATUS_FAILURES_SHOWN are named, then how many there were.
    """
    if not failures:
        return SLOT_OK
    shown = "; ".join(failures[:STATUS_FAILURES_SHOWN])
    more = len(failures) - STATUS_FAILURES_SHOWN
    return shown + (f"; ... ({len(failures)} failed solves)" if more > 0 else "")


def slot_rows(case_id: str, i: int, s: FlownSlot, data: CaseData) -> tuple[dict, list[dict]]:
    """The ``slots`` row and the ``users`` rows of one flown slot."""
    R, C, Rs = rates_vectors(data.user_rows(s.q), data.eve_row(s.q), s.w, s.m, data.sigma2, data.sigma_e2)
    p_fly = float(propulsion_power(s.v, data.propulsion))
    p_tx = float(np.sum(np.abs(s.w) ** 2))
    p_an = float(np.sum(np.abs(s.m) ** 2))
    violations = [
        float(np.max(np.maximum(0.0, data.r_min - R), initial=0.0)),
        float(np.max(np.maximum(0.0, C - data.r_max), initial=0.0)),
        p_tx + p_an - data.p_tx_max_w,
        p_tx + p_an + p_fly - data.p_max_w,
        0.0,
    ]
    max_violation = max(violations)
    slot = dict(
        case_id=case_id, slot=i, t_s=i * data.motion.slot_s,
        x_m=s.q[0], y_m=s.q[1], z_m=s.q[2], vx_mps=s.v[0], vy_mps=s.v[1], vz_mps=s.v[2],
        dx_m=s.d[0], dy_m=s.d[1], dz_m=s.d[2],
        dist_to_goal_m=float(np.linalg.norm(s.q - data.goal)),
        p_fly_w=p_fly, p_tx_w=p_tx, p_an_w=p_an, p_total_w=p_fly + p_tx + p_an,
        secrecy_sum_bps_hz=float(np.sum(Rs)),
        feasible=bool(max_violation <= FEASIBLE_TOL), max_violation=max_violation,
        inner_iterations=s.inner_iterations, step_wall_s=s.step_wall_s, solver_s=s.solver_s,
        status=slot_status(s.failures),
        w_re=np.real(s.w).ravel().tolist(), w_im=np.imag(s.w).ravel().tolist(),
        m_re=np.real(s.m).tolist(), m_im=np.imag(s.m).tolist(),
    )
    users = [
        dict(case_id=case_id, slot=i, user=k, rate_bps_hz=float(R[k]), eve_rate_bps_hz=float(C[k]),
             secrecy_bps_hz=float(Rs[k]), rank1_gap=float(s.gaps[k]))
        for k in range(data.K)
    ]
    return slot, users


def case_row(case_id: str, method: str, seed: int, swept: dict, slots: list[dict], final_q: np.ndarray,
             data: CaseData, wall_s: float, failed: bool, method_solver: str = "sdp") -> dict:
    """The ``cases`` row: status, arrival and means over the flown slots."""
    final_distance = float(np.linalg.norm(final_q - data.goal))
    n = len(slots)

    def mean(key):
        return float(np.mean([r[key] for r in slots])) if n else float("nan")

    if failed:
        status = STATUS_FAILED
    elif all(r["feasible"] for r in slots):
        status = STATUS_OK
    else:
        status = STATUS_INFEASIBLE
    row = dict(
        case_id=case_id, method=method, method_solver=method_solver, seed=seed, status=status, n_slots=n,
        reached_goal=bool(final_distance <= data.goal_tolerance_m), final_distance_m=final_distance,
        mean_secrecy_bps_hz=mean("secrecy_sum_bps_hz"), mean_total_power_w=mean("p_total_w"),
        mean_transmit_power_w=float(np.mean([r["p_tx_w"] + r["p_an_w"] for r in slots])) if n else float("nan"),
        energy_j=float(sum(r["p_total_w"] for r in slots) * data.motion.slot_s),
        wall_s=wall_s, solver_s=float(sum(r["solver_s"] for r in slots)),
    )
    row.update(swept)
    return row


__all__ = ["slot_rows", "slot_status", "case_row", "rate_violation", "FEASIBLE_TOL", "SLOT_OK"]
