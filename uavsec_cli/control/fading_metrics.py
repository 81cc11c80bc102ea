"""The Monte Carlo columns of a fading scenario (docs/results.md, ``users`` and ``cases``).

Each flown slot's beams and AN are evaluated on ``channel.draws`` draws of the channel model
(:func:`~uavsec_cli.model.fading.evaluate.evaluate_slot`): the users' faded rows at the flown
position and the eavesdroppers' at their true positions, seeded per case and slot by
:func:`~uavsec_cli.model.fading.evaluate.fading_rng` (an independent stream of the case's seed).
A "los" scenario has none of these columns: its rows are what they were.
"""

from __future__ import annotations

import time

import numpy as np

from ..model.channel import channel_rows
from ..model.fading import draw_slot, evaluate_slot, fading_rng, node_geometry
from ..model.fading.evaluate import USER_COLUMNS
from ..model.fading.registry import is_deterministic
from ..problem.case_data import CaseData


def evaluates(data: CaseData) -> bool:
    """Whether the case gets the Monte Carlo columns: every model but "los"."""
    return not is_deterministic(data.fading)


def slot_fading(slot: int, q, w, m, data: CaseData, seed: int) -> list[dict]:
    """Per user, the Monte Carlo columns of one flown slot (position q, beams w (K, N), AN m)."""
    q = np.asarray(q, dtype=float)
    urows = data.user_rows(q)
    erows = channel_rows(q, data.eve_true, data.channel.alpha_eve, data.channel_params)
    ud, ed = draw_slot(
        data.fading,
        urows,
        node_geometry(q, data.users),
        erows,
        node_geometry(q, data.eve_true),
        fading_rng(seed, slot),
        data.channel.draws,
    )
    res = evaluate_slot(
        ud,
        ed,
        w,
        m,
        data.sigma2,
        data.sigma_e2,
        data.limits.r_min_bps_hz,
        data.limits.r_max_bps_hz,
        data.channel.secrecy_target_bps_hz,
    )
    return [res.user_columns(k) for k in range(data.K)]


def add_fading(slots, users: list[dict], data: CaseData, seed: int) -> float:
    """Add the Monte Carlo columns to the ``users`` rows of the flown slots, in place; the seconds it took.

    ``slots`` are the flown slots (``FlownSlot``) in order, ``users`` their rows (K per slot).
    """
    t0 = time.perf_counter()
    K = data.K
    for i, s in enumerate(slots):
        for k, cols in enumerate(slot_fading(i, s.q, s.w, s.m, data, seed)):
            users[i * K + k].update(cols)
    return time.perf_counter() - t0


def case_fading(users: list[dict], data: CaseData, eval_s: float) -> dict:
    """The ``cases`` columns: means over slots and users, and the worst slot of each quantity."""
    K = data.K
    n = len(users) // K if K else 0

    def grid(name):  # (slots, K)
        return np.array([u[name] for u in users], dtype=float).reshape(n, K)

    nan = float("nan")
    if n == 0:
        return dict(fading_draws=int(data.channel.draws), fading_eval_s=eval_s)
    secrecy = grid("ergodic_secrecy_bps_hz").sum(axis=1)
    out = dict(
        fading_draws=int(data.channel.draws),
        fading_eval_s=eval_s,
        mean_ergodic_secrecy_bps_hz=float(secrecy.mean()),
        min_ergodic_secrecy_bps_hz=float(secrecy.min()),
        mean_ergodic_rate_bps_hz=float(grid("ergodic_rate_bps_hz").mean()),
        mean_ergodic_eve_rate_bps_hz=float(grid("ergodic_eve_rate_bps_hz").mean()),
    )
    for name in ("secrecy_outage_prob", "rate_outage_prob", "eve_outage_prob"):
        g = grid(name)
        out[f"mean_{name}"] = float(g.mean()) if g.size else nan
        out[f"worst_{name}"] = float(g.max(axis=1).max()) if g.size else nan
    return out


__all__ = ["USER_COLUMNS", "add_fading", "case_fading", "evaluates", "slot_fading"]
