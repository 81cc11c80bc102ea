"""Where the vector method's bounds are expanded: the best of a few points, by the exact Phi.

The SDP steps (P5.2, P6.1) are convex in the lifted matrices, so their answer
hardly depends on the iterate they start from. The vector SCA steps only
improve locally around their expansion point, and the iterate they inherit
was made for other positions: P4 has just moved the UAV, often by tens of
metres, which turns every steering vector. Measured on 16 random scenarios,
the vector flights then drifted away from the SDP's, with a mean secrecy
from 87 % to 143 % of the SDP's.

So before each vector P5 or P6 solve, every slot takes as its expansion point
the candidate with the lowest exact Phi (``penalized_per_slot``): the iterate
itself, or vectors with the iterate's powers pointed afresh (beams:
maximum-ratio and regularised zero-forcing; AN: at the eavesdropper, and into
the users' null space when N > K). With q fixed, P5 and P6 decouple per slot,
so the choice is per slot. The bounds stay tight at the point chosen, whose
Phi is no higher than the iterate's: the step still never raises Phi.
"""

from __future__ import annotations

import numpy as np

from ..control.case_data import CaseData, Iterate
from ..control.initial import matched
from ..control.objective import penalized_per_slot


def lifted(x: np.ndarray) -> np.ndarray:
    """x x^H for vectors x (..., N)."""
    return np.einsum("...a,...b->...ab", x, np.conj(x))


def unit(x: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """x / |x| along the last axis; ``fallback`` where |x| vanishes."""
    norm = np.linalg.norm(x, axis=-1, keepdims=True)
    return np.where(norm > 1e-300, x / np.where(norm > 1e-300, norm, 1.0), fallback)


def beam_candidates(it: Iterate, data: CaseData, w: np.ndarray) -> list[np.ndarray]:
    """Maximum-ratio and regularised zero-forcing beams (H, K, N) with the powers of w (H, K, N).

    The regularisation is the MMSE one: K sigma^2 / P for a total beam power P.
    """
    q = it.q[: it.v.shape[0]]
    rows = data.user_rows(q) / np.sqrt(data.sigma2)  # h_jk^H / sigma (H, K, N)
    power = np.linalg.norm(w, axis=-1, keepdims=True)  # (H, K, 1) amplitudes
    mrt = matched(rows, data.user_steering(q))
    total = np.maximum(np.sum(power[..., 0] ** 2, axis=-1), 1e-300)  # (H,)
    gram = np.einsum("jka,jkb->jab", np.conj(rows), rows) + (data.K / total)[:, None, None] * np.eye(data.N)
    rzf = np.swapaxes(np.linalg.solve(gram, np.conj(np.swapaxes(rows, -1, -2))), -1, -2)  # (H, K, N)
    return [mrt * power, unit(rzf, mrt) * power]


def noise_candidates(it: Iterate, data: CaseData, m: np.ndarray) -> list[np.ndarray]:
    """AN vectors (H, N) with the powers of m (H, N): at the eavesdropper, and (N > K) its part
    orthogonal to every user's channel."""
    q = it.q[: it.v.shape[0]]
    eve = data.eve_row(q)  # g_j^H (H, N)
    power = np.linalg.norm(m, axis=-1, keepdims=True)
    aimed = matched(eve, data.eve_steering(q))
    out = [aimed * power]
    if data.N > data.K:
        rows = data.user_rows(q)  # (H, K, N): project onto their null space
        projector = np.einsum("jak,jkb->jab", np.linalg.pinv(rows), rows)
        out.append(unit(aimed - np.einsum("jab,jb->ja", projector, aimed), aimed) * power)
    return out


def best_per_slot(it: Iterate, data: CaseData, field: str, candidates: list[np.ndarray]) -> Iterate:
    """A copy of ``it`` whose ``field`` ("W" or "M") takes, slot by slot, the lowest-Phi candidate.

    ``candidates`` are lifted arrays shaped like ``it.W`` or ``it.M``. A
    candidate replaces the iterate's slot only if it strictly lowers that
    slot's exact Phi.
    """
    best = it.copy()
    phi = penalized_per_slot(it, data)
    current = getattr(it, field)
    for candidate in candidates:
        finite = np.all(np.isfinite(candidate.reshape(candidate.shape[0], -1)), axis=1)
        trial = it.copy()
        setattr(trial, field, np.where(finite.reshape((-1,) + (1,) * (candidate.ndim - 1)), candidate, current))
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            trial_phi = penalized_per_slot(trial, data)
        better = finite & (trial_phi < phi)  # NaN compares False: a broken candidate is never taken
        getattr(best, field)[better] = candidate[better]
        phi = np.where(better, trial_phi, phi)
    return best
