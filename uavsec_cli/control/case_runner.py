"""One case, end to end: plan and fly with its method, then make its records."""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable

from ..problem.case_data import case_data
from ..records import CaseResult
from ..scenario.schema import Case
from .alternating import bcd_subproblems, subproblems_for
from .disturbance import forecast_disturbance, true_disturbance
from .flight import fly_mpc, fly_open_loop, plan_bcd
from .metrics import case_row, slot_rows


def run_case(case: Case, on_slot: Callable[[int, int], None] | None = None) -> CaseResult:
    """Run one case; a failure mid-flight is recorded (status "failed"), never raised."""
    t0 = time.perf_counter()
    data = case_data(case.scenario, case.seed)  # the seed also draws true eavesdropper positions
    # BCD flies its whole plan, which may be longer than mpc.max_slots; a longer
    # sequence from the same seed starts with the same values.
    n_slots = (
        max(data.mpc.max_slots, case.scenario.bcd.slots)
        if case.method == "bcd"
        else data.mpc.max_slots
    )
    d = true_disturbance(case.scenario.disturbance, data.motion.slot_s, n_slots, case.seed)
    swept = dict(case.swept)
    solver = case.scenario.solver.method  # "sdp" | "vector": the P5/P6 formulation
    flown, final_q, log = [], data.start.copy(), ""
    try:
        reuse = case.scenario.solver.reuse

        def problems():  # built when the first slot needs them (not at all if start == goal)
            return subproblems_for(data, data.horizon_slots, reuse, solver)

        if case.method == "online_mpc":  # slots flown before an exception are kept
            flown, final_q = fly_mpc(data, d, problems, on_slot, flown=flown)
        elif case.method == "offline_mpc":
            forecast = forecast_disturbance(case.scenario.disturbance, data.motion.slot_s, d)
            plan, _ = fly_mpc(data, forecast, problems, on_slot)
            flown, final_q = fly_open_loop(plan, data, d)
        elif case.method == "bcd":
            slots = case.scenario.bcd.slots
            plan = plan_bcd(
                data, bcd_subproblems(data, slots, reuse, solver), slots, on_slot=on_slot
            )
            flown, final_q = fly_open_loop(plan, data, d)
        else:  # the loader rejects other names
            raise ValueError(f"unknown method {case.method!r}")
    except Exception:  # recorded, so that a sweep never dies on one case
        log = (
            f"case {case.case_id} failed after {len(flown)} flown slots "
            f"(method={case.method}, seed={case.seed})\n\n{traceback.format_exc()}"
        )
        if flown:  # where the flight stopped
            last = flown[-1]
            final_q = last.q + last.v * data.motion.slot_s + last.d
    slots, users, iterations = [], [], []
    for i, s in enumerate(flown):
        row, urows = slot_rows(case.case_id, i, s, data)
        slots.append(row)
        users.extend(urows)
        iterations.extend(dict(case_id=case.case_id, slot=i, **r) for r in s.iterations)
        if s.failures:
            log += f"slot {i}: solver failures: {'; '.join(s.failures)}\n"
    crow = case_row(
        case.case_id,
        case.method,
        case.seed,
        swept,
        slots,
        final_q,
        data,
        time.perf_counter() - t0,
        failed="Traceback" in log,
        method_solver=solver,
    )
    return CaseResult(case=crow, slots=slots, users=users, iterations=iterations, log=log)
