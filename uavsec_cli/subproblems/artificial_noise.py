"""P6.1: artificial noise for fixed trajectory and beams (eq. 57–69; docs/model.md).

Per horizon slot j an SDP in the lifted AN matrix M_j >= 0. With the beams
fixed, T_k(M) = c_k + Tr(H_k M) and I_k(M) = T_k - Tr(H_k W_k):

    R_k   >= log2 T_k(M) - [log2 I_k^n + (I_k - I_k^n)/(I_k^n ln2)]
    C_e,k <= log2 E_k^n + (E_k - E_k^n)/(E_k^n ln2) - log2 F(M)
    rank one: delta (Tr M - u^H M u),   Tr M >= an_power_min_w.

Only the concave log2 I_k and log2 E_k are replaced by tangents, which lie
above them: both bounds are global and tight at M^n.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from ..control.case_data import CaseData, Iterate, principal
from .base import (elastic_rate_parameters, set_elastic_rate_parameters, LN2, Subproblem, hermitian_value, real_embedding, real_left_block,
                   real_psd_variable, real_rows)
from .beamforming import _traces, normalised_channels, transmit_budget


class ArtificialNoiseProblem(Subproblem):
    """P6.1 over the whole horizon."""

    stage = "P6"

    def _build(self) -> None:
        K, N, H = self.K, self.N, self.H
        self.M, cons = [], []  # M[j]: real 2N x 2N embedding of M_j
        for j in range(H):
            X, structure = real_psd_variable(N, name=f"M{j}")
            self.M.append(X)
            cons += structure
        self.Z = [cp.Variable(K + 1) for _ in range(H)]  # Tr(H_k M), then Tr(G M)
        self._rate_variables(H)  # Rv, Cv and their slacks sr, sc
        p = self.par = {
            "A": cp.Parameter((H * (K + 1), 2 * N * N)),  # real_rows of H_jk, then G_j
            "U": cp.Parameter((H, 2 * N * N)),  # real_rows of delta u_j u_j^H
            "c": cp.Parameter((H, K)),  # sum_r Tr(H_k W_r) + 1
            "invI": cp.Parameter((H, K), nonneg=True),
            "kapI": cp.Parameter((H, K)),
            "invE": cp.Parameter((H, K), nonneg=True),
            "kapE": cp.Parameter((H, K)),
            "budget": cp.Parameter(H, nonneg=True),  # cap on Tr M_j
            "an_min": cp.Parameter(nonneg=True),
            "w_tx": cp.Parameter(nonneg=True),
            **elastic_rate_parameters(),  # varpi_3, slack price, R_min, R_max
        }
        cost = 0
        # The bounds' right-hand sides and the rank term's linear part, kept for tests.
        self.rate_lb, self.eve_ub, self.rank_lin = [], [], []
        for j in range(H):
            Mj, Z = self.M[j], self.Z[j]
            trM = cp.trace(Mj[:N, :N])
            left = real_left_block(Mj, N)
            self.rank_lin.append(p["U"][j] @ left)
            self.rate_lb.append(cp.log(p["c"][j] + Z[:K]) / LN2
                                - cp.multiply(p["invI"][j], Z[:K]) + p["kapI"][j])
            self.eve_ub.append(p["invE"][j] * Z[K] + p["kapE"][j] - cp.log(Z[K] + 1.0) / LN2)
            cons += [
                Z == p["A"][j * (K + 1):(j + 1) * (K + 1)] @ left,
                self.Rv[j] <= self.rate_lb[j],
                self.Cv[j] >= self.eve_ub[j],
                trM >= p["an_min"],
                trM <= p["budget"][j],
            ]
            cost += p["w_tx"] * trM - self.rank_lin[j]
        self.problem = self._elastic_problem(cost, cons)

    def _set(self, it: Iterate, data: CaseData) -> None:
        p, H = self.par, self.H
        Hk, G = normalised_channels(it, data)
        Pn = _traces(Hk, it.W)  # (H, K, K)
        own = np.einsum("jkk->jk", Pn)
        c = Pn.sum(axis=2) + 1.0
        bM = np.real(np.einsum("jkab,jba->jk", Hk, it.M))
        In = c - own + bM
        e = np.real(np.einsum("jab,jkba->jk", G, it.W))
        f = np.real(np.einsum("jab,jba->j", G, it.M))
        En = e + f[:, None] + 1.0
        u, _ = principal(it.M)  # (H, N)
        U = data.rank1_penalty * np.einsum("ja,jb->jab", u, np.conj(u))
        p["A"].value = real_rows(np.concatenate([Hk, G[:, None]], axis=1)).reshape(H * (self.K + 1), -1)
        p["U"].value = real_rows(U)
        p["c"].value = c
        p["invI"].value = 1.0 / (In * LN2)
        p["kapI"].value = -(c - own) / (In * LN2) - np.log2(In) + 1.0 / LN2
        p["invE"].value = 1.0 / (En * LN2)
        p["kapE"].value = np.log2(En) + (e + 1.0) / (En * LN2) - 1.0 / LN2
        tr_W = np.real(np.einsum("jkii->j", it.W))
        p["budget"].value = np.maximum(data.an_min_w, transmit_budget(it, data) - tr_W)
        p["an_min"].value = data.an_min_w
        p["w_tx"].value = data.w_transmit / data.p_tx_max_w + data.rank1_penalty
        set_elastic_rate_parameters(p, data)

    def _extract(self, it: Iterate, data: CaseData) -> Iterate:
        new = it.copy()
        new.M = hermitian_value(np.array([m.value for m in self.M]))
        return new

    def load_point(self, M: np.ndarray) -> None:
        """Assign M (H, N, N) and its traces to the variables, to evaluate the bounds there."""
        N, K = self.N, self.K
        for j in range(self.H):
            X = real_embedding(M[j])
            self.M[j].value = X
            self.Z[j].value = self.par["A"].value[j * (K + 1):(j + 1) * (K + 1)] @ X[:, :N].flatten(order="F")
