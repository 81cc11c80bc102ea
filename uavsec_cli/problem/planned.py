"""What the subproblems plan on: the design-side channel of ``channel.design`` (docs/model.md).

Every subproblem sees a channel only through Tr(G X) of a lifted beam or AN X (P4, with the
steering frozen at the iterate, through the normalised form Tr(G_hat X), G = beta G_hat). The
"los" design is the paper's G = h h^H and the subproblems keep their own code for it, so that
"los" stays bit for bit what it was. "mean" and "outage" give each node two matrices
(:class:`~uavsec_cli.model.fading.outage.DesignGrams`): a user's signal Gram L_k and the Gram U_k of
what interferes at it, an eavesdropper point's beam Gram U_p and AN Gram L_p. "outage" makes them
tight at the iterate (W^n, M^n), and backs the users' off there towards E[h h^H] (their rates at
the iterate are the 0.7 eps quantile of the Monte Carlo rate, found on the rows with their path
gain, so P4's steering Grams get the same weights); the eavesdroppers' bounds hold for any
iterate.

Every Gram of the three models is lambda r r^H + c I for the node's LoS row r (:func:`gram_parts`
recovers lambda and c): the vector forms, which act through rows, use lambda r and fold the
isotropic part c |x|^2 in at the iterate (docs/model.md, "Outage design", the vector method).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.fading import design_grams, node_geometry
from ..model.fading.outage import backoff_eve_theta, backoff_user_theta
from .case_data import CaseData


@dataclass(frozen=True)
class Planned:
    """Per slot (S,): users (S, K, N, N), and per protected point p a list of (S, N, N)."""

    user_signal: np.ndarray
    user_interference: np.ndarray
    eve_signal: list[np.ndarray]
    eve_an: list[np.ndarray]


def plans_on_los(data: CaseData) -> bool:
    """True when the subproblems plan on the LoS rows as the paper does (their own code)."""
    return data.channel.design == "los" or data.channel.model == "los"


def splits_signal(data: CaseData) -> bool:
    """True when a user's signal Gram differs from its interference Gram (the "outage" design):
    P5.2 then carries the own beam's trace with its own rows (a shape of its compiled problem)."""
    return not plans_on_los(data) and data.channel.design == "outage"


def planned(data: CaseData, q, W, M, steering: bool = False) -> Planned:
    """The design-side Grams at positions q (S, 3) for the iterate W (S, K, N, N), M (S, N, N).

    Divided by the noise powers (sigma^2 for users, sigma_e^2 for eavesdroppers), as the SDPs
    use them; with ``steering`` the Grams of the steering rows (path gain 1), as P4 uses them.
    """
    q = np.asarray(q, dtype=float)
    # the back-off needs the true SNRs, steering rows or not
    actual, actual_e = data.user_rows(q), np.stack(data.eve_rows(q), axis=-2)
    if steering:
        urows, erows = data.user_steering(q), np.stack(data.eve_steerings(q), axis=-2)
        su = se = 1.0
    else:
        urows, erows = actual, actual_e
        su, se = data.sigma2, data.sigma_e2
    points = data.eve_points_at(q)  # (S, P, 3)
    ug = node_geometry(q[:, None, :], data.users[None])
    eg = node_geometry(q[:, None, :], points)
    parts = []
    for j in range(q.shape[0]):
        geom_u = type(ug)(ug.elevation_rad[j], ug.distance_m[j])
        geom_e = type(eg)(eg.elevation_rad[j], eg.distance_m[j])
        user_theta = eve_theta = None
        if data.channel.design == "outage":  # the back-off at the iterate
            eps = data.channel.outage_eps
            # the users' always; the eavesdroppers' with channel.outage_backoff = "all" (they
            # keep the restriction, a guarantee, by default; docs/model.md, "Outage design")
            user_theta = backoff_user_theta(
                data.fading, actual[j], geom_u, eps, W[j], M[j], data.sigma2
            )
            if data.channel.outage_backoff == "all":
                eve_theta = backoff_eve_theta(
                    data.fading, actual_e[j], geom_e, eps, data.E, W[j], M[j], data.sigma_e2
                )
        parts.append(
            design_grams(
                data.fading,
                data.channel.design,
                urows[j],
                geom_u,
                erows[j],
                geom_e,
                data.channel.outage_eps,
                data.E,
                at=(W[j], M[j]),
                user_theta=user_theta,
                eve_theta=eve_theta,
            )
        )
    es = np.stack([g.eve_signal for g in parts]) / se  # (S, P, N, N)
    ea = np.stack([g.eve_an for g in parts]) / se
    return Planned(
        user_signal=np.stack([g.user_signal for g in parts]) / su,
        user_interference=np.stack([g.user_interference for g in parts]) / su,
        eve_signal=[es[:, p] for p in range(es.shape[1])],
        eve_an=[ea[:, p] for p in range(ea.shape[1])],
    )


def gram_parts(G, rows) -> tuple[np.ndarray, np.ndarray]:
    """(lambda, c) with G = lambda r r^H + c I for Grams G (..., N, N) and rows r (..., N).

    For v orthogonal to r, v^H G v = c |v|^2, so c = (Tr G - r^H G r / |r|^2) / (N - 1) and
    lambda = (r^H G r / |r|^2 - c) / |r|^2; with N = 1, c = 0.
    """
    G, r = np.asarray(G), np.asarray(rows)
    n = r.shape[-1]
    r2 = np.maximum(np.sum(np.abs(r) ** 2, axis=-1), 1e-300)
    along = np.real(np.einsum("...a,...ab,...b->...", r, G, np.conj(r))) / r2  # h^H G h, h = r^H
    trace = np.real(np.trace(G, axis1=-2, axis2=-1))
    c = (trace - along) / (n - 1) if n > 1 else np.zeros_like(along)
    return (along - c) / r2, c


__all__ = ["Planned", "gram_parts", "planned", "plans_on_los", "splits_signal"]
