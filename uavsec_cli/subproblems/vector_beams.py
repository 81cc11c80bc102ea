"""P5, method "vector": transmit beamforming in the beam vectors w_k themselves.

The same objective and constraints as P5.2 (SPEC §6–7), but optimised over
w_k in C^N instead of the lifted W_k = w_k w_k^H, so no SDP and no rank
penalty (the beams are rank one by construction). Channels are divided by the
noise power (SPEC §1), so the noise is 1. With a_k = h_k^H w_k and the
interference plus noise I_k = sum_{r != k} |h_k^H w_r|^2 + |h_k^H m|^2 + 1 (a
convex quadratic in w):

    |a|^2 / I >= 2 Re(conj(a^n) a) / I^n - |a^n|^2 I / (I^n)^2     (tangent of the
                 jointly convex quadratic-over-linear |a|^2/I at (a^n, I^n))
    R_k       >= log2(1 + that)                                     (concave in w)
    C_e,k     <= log2(1 + x^n) + (x - x^n) / ((1 + x^n) ln2),
                 x = |g^H w_k|^2 / (|g^H m|^2 + 1)                  (convex in w)

Both are global bounds, tight at w^n. Where the tangent is <= -1 the rate
bound is -inf (outside the domain of the log): still a valid lower bound, and
the current iterate is always inside the domain.

DPP (SPEC §13) without auxiliary variables: every tangent coefficient is
folded into a complex Parameter row, e.g. cI |h^H w|^2 = |(sqrt(cI) h^H) w|^2,
so parameters only multiply the variables linearly, inside parameter-free
atoms (sum_squares, real). One Parameter per kind holds all slots' rows.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from ..control.case_data import CaseData, Iterate, rank_one_vector
from .base import LN2, Subproblem
from .beamforming import transmit_budget


def normalised_rows(it: Iterate, data: CaseData) -> tuple[np.ndarray, np.ndarray]:
    """h_{j,k}^H / sigma (H, K, N) and g_j^H / sigma_e (H, N) at the slot-start positions."""
    q = it.q[: it.v.shape[0]]
    return data.user_rows(q) / np.sqrt(data.sigma2), data.eve_row(q) / np.sqrt(data.sigma_e2)


def received(rows: np.ndarray, X: np.ndarray) -> np.ndarray:
    """r X r^H for rows r (..., N) and Hermitian X (..., N, N): Tr(H X), |r x|^2 for X = x x^H."""
    return np.real(np.einsum("...a,...ab,...b->...", rows, X, np.conj(rows)))


def abs2(z) -> cp.Expression:
    """|z|^2 of a complex scalar expression, as one second-order cone.

    (cvxpy's complex canonicalisation of sum_squares needs an array argument.)
    """
    return cp.sum_squares(cp.reshape(z, (1,), order="F"))


class VectorBeamformingProblem(Subproblem):
    """P5 over the whole horizon, in the beam vectors (the slots decouple)."""

    stage = "P5"

    def _build(self) -> None:
        K, N, H = self.K, self.N, self.H
        # w[j][:, k] is user k's beam in slot j
        self.w = [cp.Variable((N, K), complex=True, name=f"w{j}") for j in range(H)]
        self.Rv = cp.Variable((H, K))  # lower bounds of R_k
        self.Cv = cp.Variable((H, K))  # upper bounds of C_e,k
        self.sr = cp.Variable((H, K), nonneg=True)  # slack of R_k >= R_min
        self.sc = cp.Variable((H, K), nonneg=True)  # slack of C_e,k <= R_max
        # rows of slot j, user k at index j K + k
        p = self.par = {
            "La": cp.Parameter((H * K, N), complex=True),  # (conj(a^n)/I^n) h_jk^H: Re(La w) = Re(conj(a^n) a)/I^n
            "Bi": cp.Parameter((H * K, N), complex=True),  # sqrt(cI) h_jk^H, cI = |a^n|^2/(I^n)^2
            "kL": cp.Parameter((H, K)),  # -cI (|h^H m|^2 + 1)
            "Ge": cp.Parameter((H * K, N), complex=True),  # sqrt(1/((1 + x^n)(F + 1) ln2)) g_j^H
            "kapE": cp.Parameter((H, K)),
            "budget": cp.Parameter(H, nonneg=True),  # cap on sum_k |w_jk|^2
            "w_tx": cp.Parameter(nonneg=True),  # varpi_4 / P_tx,max
            "w_sec": cp.Parameter(nonneg=True),  # varpi_3
            "slack": cp.Parameter(nonneg=True),
            "r_min": cp.Parameter(),
            "r_max": cp.Parameter(),
        }
        cons, cost = [], 0
        self.rate_lb, self.eve_ub = [], []  # the bounds' right-hand sides, kept for tests
        self.sinr_lb = []  # the tangent of |a|^2 / I, kept for tests
        for j in range(H):
            w = self.w[j]
            sinr, eve = [], []
            for k in range(K):
                row = j * K + k
                others = [r for r in range(K) if r != k]
                interference = cp.sum_squares(p["Bi"][row] @ w[:, others]) if others else 0.0
                sinr.append(2.0 * cp.real(p["La"][row] @ w[:, k]) - interference)
                eve.append(abs2(p["Ge"][row] @ w[:, k]))
            sinr = cp.hstack(sinr) + p["kL"][j]
            self.sinr_lb.append(sinr)
            self.rate_lb.append(cp.log(1.0 + sinr) / LN2)
            self.eve_ub.append(cp.hstack(eve) + p["kapE"][j])
            power = cp.sum_squares(w)
            cons += [self.Rv[j] <= self.rate_lb[j], self.Cv[j] >= self.eve_ub[j], power <= p["budget"][j]]
            cost += p["w_tx"] * power
        cons += [self.Rv + self.sr >= p["r_min"], self.Cv - self.sc <= p["r_max"]]
        cost += p["w_sec"] * cp.sum(self.Cv - self.Rv) + p["slack"] * cp.sum(self.sr + self.sc)
        self.problem = cp.Problem(cp.Minimize(cost), cons)

    def _set(self, it: Iterate, data: CaseData) -> None:
        p, H, K = self.par, self.H, self.K
        h, g = normalised_rows(it, data)  # (H, K, N), (H, N)
        w = rank_one_vector(it.W)  # (H, K, N)
        amp = np.einsum("jka,jra->jkr", h, w)  # h_jk^H w_jr
        own = np.einsum("jkk->jk", amp)
        # the fixed AN enters through M itself: exact for any M, |h^H m|^2 for M = m m^H
        bM = received(h, it.M[:, None])  # (H, K)
        In = np.sum(np.abs(amp) ** 2, axis=2) - np.abs(own) ** 2 + bM + 1.0  # >= 1
        f = received(g, it.M)  # |g^H m|^2
        x = np.abs(np.einsum("ja,jka->jk", g, w)) ** 2 / (f[:, None] + 1.0)
        cI = np.abs(own) ** 2 / In**2
        invE = 1.0 / ((1.0 + x) * (f[:, None] + 1.0) * LN2)
        p["La"].value = ((np.conj(own) / In)[..., None] * h).reshape(H * K, -1)
        p["Bi"].value = (np.sqrt(cI)[..., None] * h).reshape(H * K, -1)
        p["kL"].value = -cI * (bM + 1.0)
        p["Ge"].value = (np.sqrt(invE)[..., None] * g[:, None]).reshape(H * K, -1)
        p["kapE"].value = np.log2(1.0 + x) - x / ((1.0 + x) * LN2)
        tr_M = np.real(np.einsum("jii->j", it.M))
        p["budget"].value = np.maximum(0.0, transmit_budget(it, data) - tr_M)
        p["w_tx"].value = data.w_transmit / data.p_tx_max_w
        p["w_sec"].value = data.w_secrecy
        p["slack"].value = data.slack_penalty
        p["r_min"].value = data.r_min
        p["r_max"].value = data.r_max

    def _extract(self, it: Iterate, data: CaseData) -> Iterate:
        new = it.copy()
        w = np.array([np.asarray(wj.value).T for wj in self.w])  # (H, K, N)
        new.W = np.einsum("jka,jkb->jkab", w, np.conj(w))
        return new
