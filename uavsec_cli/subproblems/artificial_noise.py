"""P6.1: artificial noise for fixed trajectory and beams (eq. 57–69; docs/model.md).

Per horizon slot j an SDP in the lifted AN matrix M_j >= 0. With the beams
fixed, T_k(M) = c_k + Tr(H_k M) and I_k(M) = T_k - Tr(H_k W_k):

    R_k   >= log2 T_k(M) - [log2 I_k^n + (I_k - I_k^n)/(I_k^n ln2)]
    C_e,k <= log2 E_k^n + (E_k - E_k^n)/(E_k^n ln2) - log2 F(M)
    rank one: delta (Tr M - u^H M u),   Tr M >= an_power_min_w.

Only the concave log2 I_k and log2 E_k are replaced by tangents, which lie
above them: both bounds are global and tight at M^n. The bound of C_e,k is
written for every protected eavesdropper position (as in P5.2).
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from ..problem.case_data import CaseData
from ..problem.iterate import Iterate, principal
from .base import (
    LN2,
    Subproblem,
    column_times_ones,
    elastic_rate_parameters,
    hermitian_value,
    ones_times_row,
    real_embedding,
    real_left_block,
    real_psd_variable,
    real_rows,
    set_elastic_rate_parameters,
)
from .beamforming import _traces, normalised_channels, transmit_budget


class ArtificialNoiseProblem(Subproblem):
    """P6.1 over the whole horizon."""

    stage = "P6"

    def _build(self) -> None:
        K, N, H, P = self.K, self.N, self.H, self.P
        self.M, cons = [], []  # M[j]: real 2N x 2N embedding of M_j
        for j in range(H):
            X, structure = real_psd_variable(N, name=f"M{j}")
            self.M.append(X)
            cons += structure
        self.Z = [cp.Variable(K + P) for _ in range(H)]  # Tr(H_k M), then Tr(G_p M)
        self._rate_variables(H)  # Rv, Cv and their slacks sr, sc
        p = self.par = {
            "A": cp.Parameter((H * (K + P), 2 * N * N)),  # real_rows of H_jk, then G_jp
            "U": cp.Parameter((H, 2 * N * N)),  # real_rows of delta u_j u_j^H
            "c": cp.Parameter((H, K)),  # sum_r Tr(H_k W_r) + 1
            "invI": cp.Parameter((H, K), nonneg=True),
            "kapI": cp.Parameter((H, K)),
            "invE": cp.Parameter((H * P, K), nonneg=True),  # row j P + p: point p of slot j
            "kapE": cp.Parameter((H * P, K)),
            "budget": cp.Parameter(H, nonneg=True),  # cap on Tr M_j
            "an_min": cp.Parameter(nonneg=True),
            "w_tx": cp.Parameter(nonneg=True),
            **elastic_rate_parameters(),  # varpi_3, slack price, R_min, R_max
        }
        cost = 0
        # The bounds' right-hand sides and the rank term's linear part, kept for tests.
        self.rate_lb, self.eve_ub, self.eve_ub_points, self.rank_lin = (
            [],
            [],
            [],
            [],
        )  # eve_ub: first point
        for j in range(H):
            Mj, Z = self.M[j], self.Z[j]
            trM = cp.trace(Mj[:N, :N])
            left = real_left_block(Mj, N)
            self.rank_lin.append(p["U"][j] @ left)
            self.rate_lb.append(
                cp.log(p["c"][j] + Z[:K]) / LN2 - cp.multiply(p["invI"][j], Z[:K]) + p["kapI"][j]
            )
            if P > 1:  # every point at once: a (P, K) matrix of bounds
                rows = slice(j * P, (j + 1) * P)
                ub = (
                    cp.multiply(p["invE"][rows], column_times_ones(Z[K:], K))
                    + p["kapE"][rows]
                    - column_times_ones(cp.log(Z[K:] + 1.0), K) / LN2
                )
                self.eve_ub_points.append([ub[e] for e in range(P)])
                eve_cons = [ones_times_row(self.Cv[j], P) >= ub]
            else:
                self.eve_ub_points.append(
                    [p["invE"][j] * Z[K] + p["kapE"][j] - cp.log(Z[K] + 1.0) / LN2]
                )
                eve_cons = [self.Cv[j] >= self.eve_ub_points[j][0]]
            self.eve_ub.append(self.eve_ub_points[j][0])
            cons += [
                Z == p["A"][j * (K + P) : (j + 1) * (K + P)] @ left,
                self.Rv[j] <= self.rate_lb[j],
                *eve_cons,
                trM >= p["an_min"],
                trM <= p["budget"][j],
            ]
            cost += p["w_tx"] * trM - self.rank_lin[j]
        self.problem = self._elastic_problem(cost, cons)

    def _set(self, it: Iterate, data: CaseData) -> None:
        p, H, P = self.par, self.H, self.P
        Hk, Gs = normalised_channels(it, data)
        Pn = _traces(Hk, it.W)  # (H, K, K)
        own = np.einsum("jkk->jk", Pn)
        c = Pn.sum(axis=2) + 1.0
        bM = np.real(np.einsum("jkab,jba->jk", Hk, it.M))
        In = c - own + bM
        invE, kapE = [], []
        for G in Gs:  # each protected point's tangent of log2 E_k
            e = np.real(np.einsum("jab,jkba->jk", G, it.W))
            f = np.real(np.einsum("jab,jba->j", G, it.M))
            En = e + f[:, None] + 1.0
            invE.append(1.0 / (En * LN2))
            kapE.append(np.log2(En) + (e + 1.0) / (En * LN2) - 1.0 / LN2)
        u, _ = principal(it.M)  # (H, N)
        U = data.mpc.rank1_penalty * np.einsum("ja,jb->jab", u, np.conj(u))
        p["A"].value = real_rows(np.concatenate([Hk, *[G[:, None] for G in Gs]], axis=1)).reshape(
            H * (self.K + P), -1
        )
        p["U"].value = real_rows(U)
        p["c"].value = c
        p["invI"].value = 1.0 / (In * LN2)
        p["kapI"].value = -(c - own) / (In * LN2) - np.log2(In) + 1.0 / LN2
        p["invE"].value = np.stack(invE, axis=1).reshape(H * P, self.K)
        p["kapE"].value = np.stack(kapE, axis=1).reshape(H * P, self.K)
        tr_W = np.real(np.einsum("jkii->j", it.W))
        p["budget"].value = np.maximum(data.limits.an_power_min_w, transmit_budget(it, data) - tr_W)
        p["an_min"].value = data.limits.an_power_min_w
        p["w_tx"].value = (
            data.weights.transmit_power / data.limits.p_tx_max_w + data.mpc.rank1_penalty
        )
        set_elastic_rate_parameters(p, data)

    def _extract(self, it: Iterate, data: CaseData) -> Iterate:
        new = it.copy()
        new.M = hermitian_value(np.array([m.value for m in self.M]))
        return new

    def load_point(self, M: np.ndarray) -> None:
        """Assign M (H, N, N) and its traces to the variables, to evaluate the bounds there."""
        N, K, P, A = self.N, self.K, self.P, self.par["A"].value
        if A is None:
            raise ValueError("load_point needs the parameters set (_set) first")
        for j in range(self.H):
            X = real_embedding(M[j])
            self.M[j].value = X
            self.Z[j].value = A[j * (K + P) : (j + 1) * (K + P)] @ X[:, :N].flatten(order="F")
