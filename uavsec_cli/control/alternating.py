"""The alternating loop of Algorithm 1: tau rounds of P4 -> P5.2 -> P6.1 (docs/model.md)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..subproblems.artificial_noise import ArtificialNoiseProblem
from ..subproblems.base import Subproblem
from ..subproblems.beamforming import BeamformingProblem
from ..subproblems.trajectory import TrajectoryProblem
from ..subproblems.vector_beams import VectorBeamformingProblem
from ..subproblems.vector_noise import VectorNoiseProblem
from .case_data import CaseData, Iterate
from .objective import evaluate

_CACHE: dict[tuple, "Subproblems"] = {}

# [solver] method -> (P5, P6) classes; P4 (trajectory) is shared by both.
METHOD_CLASSES = {
    "sdp": (BeamformingProblem, ArtificialNoiseProblem),  # the paper: SDPs in lifted W, M
    "vector": (VectorBeamformingProblem, VectorNoiseProblem),  # SCA in w_k, m directly
}


@dataclass
class Subproblems:
    """The three compiled problems of one shape (K, N, H, P4's forms, protected points) and method."""

    trajectory: TrajectoryProblem
    beamforming: Subproblem
    noise: Subproblem


def subproblems_for(data: CaseData, slots: int, reuse: bool = True, method: str = "sdp") -> Subproblems:
    """Compiled problems for this shape and solver method, built once per process (DPP)."""
    if method not in METHOD_CLASSES:
        raise ValueError(f"unknown solver method {method!r}; expected one of {sorted(METHOD_CLASSES)}")
    descent = data.propulsion.descent_power
    key = (data.K, data.N, slots, data.distance_form, data.power_bound, descent, reuse, method, data.P)
    if key not in _CACHE:
        shape = dict(distance_form=data.distance_form, power_bound=data.power_bound, descent_power=descent)
        beams, noise = METHOD_CLASSES[method]
        # points: the eavesdropper positions each eavesdropper-rate bound is written for
        _CACHE[key] = Subproblems(
            TrajectoryProblem(data.K, data.N, slots, reuse=reuse, points=data.P, **shape),
            beams(data.K, data.N, slots, reuse=reuse, points=data.P),
            noise(data.K, data.N, slots, reuse=reuse, points=data.P),
        )
    return _CACHE[key]


@dataclass
class Outcome:
    """The final iterate of one alternating optimisation and its records."""

    iterate: Iterate
    records: list[dict] = field(default_factory=list)  # one per stage, iterations table
    solver_s: float = 0.0
    failures: list[str] = field(default_factory=list)


def _record(stage: str, iteration: int, it: Iterate, data: CaseData, solver_s: float, status: str) -> dict:
    ev = evaluate(it, data)
    return dict(iteration=iteration, stage=stage, objective=ev.objective, violation=ev.violation,
                penalized_objective=ev.penalized, solver_s=solver_s, status=status)


def alternate(it: Iterate, data: CaseData, problems: Subproblems, v_prev, rounds: int,
              converge_tol: float | None = None) -> Outcome:
    """Run ``rounds`` rounds of P4, P5.2, P6.1 from ``it``.

    With ``converge_tol`` set, stop early once a whole round lowers Phi by less
    than that fraction (the BCD benchmark runs "to convergence").
    """
    out = Outcome(iterate=it, records=[_record("init", 0, it, data, 0.0, "")])
    last_phi = out.records[0]["penalized_objective"]
    for n in range(1, rounds + 1):
        for problem, stage in ((problems.trajectory, "P4"), (problems.beamforming, "P5"),
                               (problems.noise, "P6")):
            if stage == "P4":
                it, stats = problem.step(it, data, v_prev=v_prev)
            else:
                it, stats = problem.step(it, data)
            out.solver_s += stats.solver_s
            if not stats.ok:
                out.failures.append(f"{stage}@{n}: {stats.status}")
            out.records.append(_record(stage, n, it, data, stats.solver_s, stats.status))
        phi = out.records[-1]["penalized_objective"]
        if converge_tol is not None and last_phi - phi <= converge_tol * max(abs(last_phi), 1e-9):
            break
        last_phi = phi
    out.iterate = it
    return out
