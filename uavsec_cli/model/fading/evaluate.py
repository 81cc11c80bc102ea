"""Monte Carlo evaluation of one flown slot on fading draws (docs/results.md, ``users``).

For each draw the paper's rates (eq. 16-18) are computed on the faded rows, with the slot's
transmitted beams w_k and AN m:

    R_k   = log2(1 + |h_k^H w_k|^2 / (sum_{r!=k} |h_k^H w_r|^2 + |h_k^H m|^2 + sigma^2))
    C_k   = max_e log2(1 + |g_e^H w_k|^2 / (|g_e^H m|^2 + sigma_e^2))      (the worst eavesdropper)
    R^s_k = [R_k - C_k]^+

and per user: the ergodic means E[R_k], E[C_k], E[R^s_k], the secrecy outage P[R^s_k < target],
the rate outage P[R_k < R_min] and the eavesdropper outage P[C_k > R_max].

The draws are seeded per case and slot by ``fading_rng(seed, slot)``: a SeedSequence of
(seed, FADING_STREAM, slot), independent of the disturbance (the seed alone) and of the true
eavesdropper positions (second word 17), and the same whichever slots are evaluated first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import FadingModel, Geometry

FADING_STREAM = 29  # second word of the fading draws' seed


def fading_rng(seed: int, slot: int) -> np.random.Generator:
    """The generator of slot ``slot``'s draws in the case seeded ``seed``."""
    return np.random.default_rng(np.random.SeedSequence((int(seed), FADING_STREAM, int(slot))))


# The users-table columns of a faded slot, one per user: SlotFading's fields of those names.
USER_COLUMNS = (
    "ergodic_rate_bps_hz",
    "ergodic_eve_rate_bps_hz",
    "ergodic_secrecy_bps_hz",
    "secrecy_outage_prob",
    "rate_outage_prob",
    "eve_outage_prob",
)


@dataclass(frozen=True)
class SlotFading:
    """Per user (K,): the ``users`` columns of one slot."""

    ergodic_rate_bps_hz: np.ndarray
    ergodic_eve_rate_bps_hz: np.ndarray
    ergodic_secrecy_bps_hz: np.ndarray
    secrecy_outage_prob: np.ndarray
    rate_outage_prob: np.ndarray
    eve_outage_prob: np.ndarray
    draws: int

    def user_columns(self, k: int) -> dict:
        """User k's columns as a ``users`` row fragment."""
        return {name: float(getattr(self, name)[k]) for name in USER_COLUMNS}


def draw_slot(
    model: FadingModel,
    user_rows,
    user_geom: Geometry,
    eve_rows,
    eve_geom: Geometry,
    rng: np.random.Generator,
    draws: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Faded rows of the users (D, K, N) and of the eavesdroppers (D, E, N): users first, then eves."""
    return (
        model.draw(user_rows, user_geom, "user", rng, draws),
        model.draw(eve_rows, eve_geom, "eve", rng, draws),
    )


def draw_rates(user_draws, eve_draws, w, m, sigma2: float, sigma_e2: float):
    """(R (D, K), C (D, K)) per draw: the users' rates and the worst eavesdropper's rate of each stream."""
    w, m = np.asarray(w), np.asarray(m)
    P = np.abs(user_draws @ w.T) ** 2  # (D, K, K): [d, k, r] = |h_k^H w_r|^2
    signal = np.einsum("dkk->dk", P)
    interference = P.sum(axis=-1) - signal + np.abs(user_draws @ m) ** 2 + sigma2
    R = np.log2(1.0 + signal / interference)
    beam = np.abs(eve_draws @ w.T) ** 2  # (D, E, K)
    an = np.abs(eve_draws @ m) ** 2  # (D, E)
    C = np.log2(1.0 + beam / (an[..., None] + sigma_e2)).max(axis=1)
    return R, C


def evaluate_slot(
    user_draws,
    eve_draws,
    w,
    m,
    sigma2: float,
    sigma_e2: float,
    r_min: float,
    r_max: float,
    secrecy_target: float,
) -> SlotFading:
    """The Monte Carlo columns of one slot from its draws (see the module's formulas)."""
    R, C = draw_rates(user_draws, eve_draws, w, m, sigma2, sigma_e2)
    Rs = np.maximum(0.0, R - C)
    return SlotFading(
        ergodic_rate_bps_hz=R.mean(axis=0),
        ergodic_eve_rate_bps_hz=C.mean(axis=0),
        ergodic_secrecy_bps_hz=Rs.mean(axis=0),
        secrecy_outage_prob=(Rs < secrecy_target).mean(axis=0),
        rate_outage_prob=(R < r_min).mean(axis=0),
        eve_outage_prob=(C > r_max).mean(axis=0),
        draws=int(R.shape[0]),
    )


def probability_error(p, draws: int) -> np.ndarray:
    """sigma of a Monte Carlo probability estimate: sqrt(p (1 - p) / D)."""
    p = np.asarray(p, dtype=float)
    return np.sqrt(p * (1.0 - p) / max(int(draws), 1))
