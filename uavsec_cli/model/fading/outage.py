"""The design-side channel of each ``channel.design`` (docs/model.md, "Outage design").

The subproblems see every channel only through Tr(H X) of a lifted matrix X (a beam
W_k = w_k w_k^H or the AN M = m m^H). The outage design gives each node two matrices,
linear in X like today's H = h h^H, so every subproblem keeps its form:

- user k:  R_k >= log2(1 + Tr(L_k W_k) / (sum_{r != k} Tr(U_k W_r) + Tr(U_k M) + sigma^2))
  holds unless |h_k^H w_k|^2 < w_k^H L_k w_k (probability <= eps/2, a rank-1 lower Gram) or
  the interference-plus-AN form h_k^H Q h_k, Q = sum_{r != k} w_r w_r^H + m m^H (rank <= min(N, K)),
  exceeds Tr(U_k Q) (probability <= eps/2): P[R_k < R_min] <= eps whenever the design meets
  R_min with these matrices.
- eavesdropper e, user k: C_e,k <= log2(1 + Tr(U_e W_k) / (Tr(L_e M) + sigma_e^2)) unless
  |g_e^H w_k|^2 > Tr(U_e W_k) or |g_e^H m|^2 < Tr(L_e M), each with probability <= eps/(2E)
  over the E eavesdroppers: P[max_e C_e,k > R_max] <= eps by the union bound.

That is the restriction. The design then backs the users' part of it off at the iterate
(:func:`backoff_user_theta`, called by problem/planned.py): L_k, U_k = (1 - theta_k) G +
theta_k E[h_k h_k^H], with theta_k the largest in [0, 1] whose design-side SINR at the iterate
is at most the BACKOFF_SHARE * eps quantile of the SINR on Monte Carlo draws: the users' rates
are then that quantile at the iterate, not a bound elsewhere. The eavesdroppers keep the
restriction unless ``channel.outage_backoff = "all"`` (:func:`backoff_eve_theta`).

The "los" design gives L = U = h_los h_los^H (the paper); "mean" gives L = U = E[h h^H].
The matrices per model are each model's ``outage_grams`` (Rician: a noncentral chi-square
tail bound; plos: the NLoS probability and a Rayleigh quantile).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import FadingModel, Geometry, check_probability, los_gram
from .rician import DEGENERATE_TRACE


@dataclass(frozen=True)
class DesignGrams:
    """What the design plans on, per node: users (K, N, N) and eavesdropper points (P, N, N)."""

    user_signal: np.ndarray  # L_k: Tr(L_k W_k) is the designed useful power (lower bound)
    user_interference: np.ndarray  # U_k: the other beams and the AN at user k (upper bound)
    eve_signal: np.ndarray  # U_e: what the eavesdropper gets of a beam (upper bound)
    eve_an: np.ndarray  # L_e: the AN at the eavesdropper (lower bound)


def user_bound_eps(eps: float) -> float:
    """Each of a user's two bounds may fail with eps/2."""
    check_probability(eps)
    return eps / 2.0


def eve_bound_eps(eps: float, n_eves: int) -> float:
    """Each of an eavesdropper's two bounds may fail with eps/(2E), E eavesdroppers."""
    check_probability(eps)
    return eps / (2.0 * max(int(n_eves), 1))


def design_grams(
    model: FadingModel,
    design: str,
    user_rows,
    user_geom: Geometry,
    eve_rows,
    eve_geom: Geometry,
    eps: float,
    n_eves: int,
    at=None,
    user_theta=None,
    eve_theta=None,
) -> DesignGrams:
    """The design-side matrices of ``design`` ("los" | "mean" | "outage") for the LoS rows.

    ``eve_rows`` are the design's protected points (P, N) (several per eavesdropper for the
    robust design: each point gets the bound of its eavesdropper, the true one being one of
    them); ``n_eves`` is E, over which the eavesdropper's risk is split. ``at`` = (W (K, N, N),
    M (N, N)), the lifted iterate, or None: where the outage bounds are made tight (a user's
    signal bound at W_k, its interference bound at sum_{r!=k} W_r + M, an eavesdropper's beam
    bound at sum_k W_k, its AN bound at M); the bounds hold for any ``at``.

    ``user_theta`` (K,) or None: each user's weight theta of the back-off at the iterate
    (:func:`backoff_user_theta`): its two Grams become (1 - theta) G + theta E[h h^H], G the
    restriction's; ``eve_theta`` (P,) the same for each protected point (:func:`backoff_eve_theta`).
    None (and theta = 0) is the restriction.
    """
    user_rows, eve_rows = np.asarray(user_rows), np.asarray(eve_rows)
    if design == "los":
        gu, ge = los_gram(user_rows), los_gram(eve_rows)
        return DesignGrams(gu, gu, ge, ge)
    if design == "mean":
        gu = model.mean_gram(user_rows, user_geom, "user")
        ge = model.mean_gram(eve_rows, eve_geom, "eve")
        return DesignGrams(gu, gu, ge, ge)
    if design == "outage":
        n, k = user_rows.shape[-1], user_rows.shape[-2]
        at_sig = at_int = at_beam = at_an = None
        if at is not None:
            W, M = np.asarray(at[0]), np.asarray(at[1])
            p = eve_rows.shape[0]
            at_sig, at_int = W, W.sum(axis=0)[None] - W + M[None]
            at_beam = np.broadcast_to(W.sum(axis=0), (p,) + M.shape)
            at_an = np.broadcast_to(M, (p,) + M.shape)
        eu = user_bound_eps(eps)
        u_low, _ = model.outage_grams(user_rows, user_geom, "user", eu, 1, at_sig)
        _, u_up = model.outage_grams(user_rows, user_geom, "user", eu, min(n, k), at_int)
        ee = eve_bound_eps(eps, n_eves)
        _, e_up = model.outage_grams(eve_rows, eve_geom, "eve", ee, 1, at_beam)
        e_low, _ = model.outage_grams(eve_rows, eve_geom, "eve", ee, 1, at_an)
        if user_theta is not None:  # the back-off at the iterate: towards the mean Gram
            mean = model.mean_gram(user_rows, user_geom, "user")
            u_low, u_up = blend(u_low, mean, user_theta), blend(u_up, mean, user_theta)
        if eve_theta is not None:
            mean = model.mean_gram(eve_rows, eve_geom, "eve")
            e_low, e_up = blend(e_low, mean, eve_theta), blend(e_up, mean, eve_theta)
        return DesignGrams(u_low, u_up, e_up, e_low)
    raise ValueError(f"unknown channel design {design!r}; known: los, mean, outage")


# The back-off at the iterate (docs/model.md, "Outage design"): a node's Grams move from the
# restriction's towards the mean Gram E[h h^H], by the largest weight theta in [0, 1] whose
# design-side SINR at the iterate is still on the safe side of the BACKOFF_SHARE * eps quantile of
# the SINR on BACKOFF_DRAWS draws of the fading model (common random numbers: a fixed seed of its
# own, so the same iterate gives the same Grams).
BACKOFF_SHARE = 0.7
BACKOFF_DRAWS = 1000
BACKOFF_SEED = 20_271  # no case, test or bench draws from it
BISECTIONS = 24


def blend(G, mean, theta) -> np.ndarray:
    """(1 - theta) G + theta mean per node, for Grams (nodes, N, N) and weights theta (nodes,)."""
    t = np.asarray(theta, dtype=float)[..., None, None]
    return (1.0 - t) * G + t * mean


def _largest_theta(ok) -> np.ndarray:
    """The largest theta in [0, 1] per node with ok(theta) (bisection; ok is taken as monotone,
    true at 0 where the restriction is safe): 1 where ok(1), 0 where not ok(0)."""
    one = ok(1.0)
    lo, hi = np.zeros(one.shape), np.ones(one.shape)
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        good = ok(mid)
        lo, hi = np.where(good, mid, lo), np.where(good, hi, mid)
    return np.where(one, 1.0, np.where(ok(0.0), lo, 0.0))


def _lower_quantile(x, level: float) -> np.ndarray:
    """The ``level`` quantile of each row of x (nodes, D): its floor(level (D - 1))-th smallest
    value (numpy's "lower" quantile), by a partial sort."""
    i = int(np.floor(level * (x.shape[-1] - 1)))
    return np.partition(x, i, axis=-1)[..., i]


def _forms(h, X) -> np.ndarray:
    """r X_i r^H for every row r of h[i] (nodes, D, N) and X (nodes, N, N): (nodes, D), real."""
    return np.real(np.sum(np.matmul(h, X) * np.conj(h), axis=-1))


def _traces(G, X) -> np.ndarray:
    """Tr(G_i X_i) (nodes,) for Grams G and matrices X (nodes, N, N), real."""
    return np.real(np.einsum("...ab,...ba->...", G, X))


def backoff_user_theta(
    model: FadingModel, user_rows, user_geom: Geometry, eps: float, W, M, sigma2: float
) -> np.ndarray:
    """Per user (K,): the weight theta of its back-off at the iterate.

    ``user_rows`` are the users' LoS rows (K, N) with their path gain (not the steering rows),
    ``W`` (K, N, N) and ``M`` (N, N) the lifted iterate, ``sigma2`` the users' noise power. The
    SINR s_k = h_k^H W_k h_k / (h_k^H Q_k h_k + sigma^2), Q_k = sum_{r != k} W_r + M, is drawn
    BACKOFF_DRAWS times and its BACKOFF_SHARE * eps quantile is the target; theta_k is the
    largest in [0, 1] whose design-side SINR Tr(L_k W_k)^+ / (Tr(U_k Q_k) + sigma^2) with
    L_k, U_k = (1 - theta) G + theta E[h_k h_k^H] (G the restriction's, at the iterate) is at
    most the target (in closed form: both traces are linear in theta); 0 (the restriction) where
    W_k is (near) zero or the restriction itself is above the target. The design's rate at the
    iterate is then the target quantile of the rate (to the Monte Carlo error), not a bound.
    """
    rows = np.asarray(user_rows)
    W, M = np.asarray(W), np.asarray(M)
    k, n = rows.shape[-2], rows.shape[-1]
    Q = W.sum(axis=0)[None] - W + M[None]
    eu = user_bound_eps(eps)
    low = model.outage_grams(rows, user_geom, "user", eu, 1, W)[0]
    up = model.outage_grams(rows, user_geom, "user", eu, min(n, k), Q)[1]
    mean = model.mean_gram(rows, user_geom, "user")
    a0, am = _traces(low, W), _traces(mean, W)
    c0, cm = _traces(up, Q), _traces(mean, Q)
    rng = np.random.default_rng(BACKOFF_SEED)
    h = model.draw(rows, user_geom, "user", rng, BACKOFF_DRAWS).transpose(1, 0, 2)  # (K, D, N)
    sig = _forms(h, W)  # (K, D): h_k^H W_k h_k per draw (rows h^H)
    inter = _forms(h, Q)
    target = _lower_quantile(sig / (inter + sigma2), BACKOFF_SHARE * eps)  # (K,)

    # Both Grams' traces are linear in theta and the interference trace is >= 0 (a PSD Q on
    # blends of PSD upper Grams), so design(theta) <= target is
    # theta (da - target dc) <= target (c0 + sigma^2) - a0: the largest theta in closed form.
    slack = target * (c0 + sigma2) - a0  # >= 0 where the restriction is on the safe side
    slope = (am - a0) - target * (cm - c0)
    theta = np.where(slope > 0.0, np.clip(slack / np.where(slope > 0.0, slope, 1.0), 0.0, 1.0), 1.0)
    live = np.real(np.trace(W, axis1=-2, axis2=-1)) > DEGENERATE_TRACE
    return np.where(live & (target > 0.0) & (slack >= 0.0), theta, 0.0)


def backoff_eve_theta(
    model: FadingModel,
    eve_rows,
    eve_geom: Geometry,
    eps: float,
    n_eves: int,
    W,
    M,
    sigma_e2: float,
) -> np.ndarray:
    """Per protected point (P,): the weight theta of its back-off at the iterate, as
    :func:`backoff_user_theta` for the users.

    The target of point p and stream k is the 1 - BACKOFF_SHARE * eps / E quantile of the
    eavesdropper's SINR g^H W_k g / (g^H M g + sigma_e^2) on BACKOFF_DRAWS draws (each point as
    if it were the eavesdropper); theta_p is the largest in [0, 1] whose design-side SINR
    Tr(U_p W_k) / (Tr(L_p M)^+ + sigma_e^2) is at least the target for every stream k.
    """
    rows = np.asarray(eve_rows)
    W, M = np.asarray(W), np.asarray(M)
    p, n = rows.shape[-2], rows.shape[-1]
    ee = eve_bound_eps(eps, n_eves)
    up = model.outage_grams(rows, eve_geom, "eve", ee, 1, np.broadcast_to(W.sum(0), (p, n, n)))[1]
    low = model.outage_grams(rows, eve_geom, "eve", ee, 1, np.broadcast_to(M, (p, n, n)))[0]
    mean = model.mean_gram(rows, eve_geom, "eve")
    b0 = np.real(np.einsum("pab,kba->pk", up, W))
    bm = np.real(np.einsum("pab,kba->pk", mean, W))
    f0, fm = _traces(low, M[None]), _traces(mean, M[None])
    rng = np.random.default_rng(BACKOFF_SEED + 1)
    g = model.draw(rows, eve_geom, "eve", rng, BACKOFF_DRAWS)  # (D, P, N)
    beam = np.real(np.einsum("dpa,kab,dpb->dpk", g, W, np.conj(g)))
    an = np.real(np.einsum("dpa,ab,dpb->dp", g, M, np.conj(g)))
    level = 1.0 - BACKOFF_SHARE * eps / max(int(n_eves), 1)
    target = np.quantile(beam / (an[..., None] + sigma_e2), level, axis=0)  # (P, K)

    def ok(t):
        t = np.broadcast_to(np.asarray(t, dtype=float), (p,))
        an_t = np.maximum(f0 + t * (fm - f0), 0.0)
        beam_t = b0 + t[:, None] * (bm - b0)
        return np.all(beam_t >= target * (an_t[:, None] + sigma_e2), axis=1)

    return _largest_theta(ok)


def _quad(G, x) -> np.ndarray:
    """x^H G x for Grams G (..., N, N) and vectors x (..., N), real."""
    return np.real(np.einsum("...i,...ij,...j->...", np.conj(x), G, x))


def design_rates(grams: DesignGrams, w, m, sigma2: float, sigma_e2: float):
    """The rates the design believes for transmit vectors w (K, N), m (N,).

    Returns (R (K,), C (P, K)): R_k = log2(1 + [w_k^H L_k w_k]^+ / (sum_{r!=k} w_r^H U_k w_r +
    m^H U_k m + sigma^2)) and C_p,k = log2(1 + w_k^H U_p w_k / ([m^H L_p m]^+ + sigma_e^2)), a lower
    and an upper bound that each hold with the probability of :func:`design_grams`.
    """
    w, m = np.asarray(w), np.asarray(m)
    # S[k, r] = w_r^H U_k w_r
    S = _quad(grams.user_interference[:, None, :, :], w[None, :, :])
    signal = np.maximum(0.0, _quad(grams.user_signal, w))
    interference = S.sum(axis=1) - np.diagonal(S) + _quad(grams.user_interference, m) + sigma2
    R = np.log2(1.0 + signal / interference)
    beam = _quad(grams.eve_signal[:, None, :, :], w[None, :, :])  # (P, K)
    an = np.maximum(0.0, _quad(grams.eve_an, m))[:, None]
    return R, np.log2(1.0 + beam / (an + sigma_e2))
