"""Disturbance sequences d(i), seeded per case (SPEC §8)."""

from __future__ import annotations

import numpy as np

from ..scenario.schema import Disturbance


def true_disturbance(model: Disturbance, slot_s: float, slots: int, seed: int) -> np.ndarray:
    """d(0 .. slots-1) [m], shape (slots, 3).

    ``gaussian``: i.i.d. N(0, std_m^2) per axis and slot; ``wind``: a drift
    wind_mps * t_c plus the same gust; ``none``: zero. The same seed gives the
    same sequence, whatever process draws it.
    """
    rng = np.random.default_rng(seed)
    gust = rng.normal(0.0, 1.0, size=(slots, 3)) * model.std_m
    if model.model == "none":
        return np.zeros((slots, 3))
    if model.model == "wind":
        return gust + np.asarray(model.wind_mps, dtype=float) * slot_s
    return gust


def forecast_disturbance(model: Disturbance, slot_s: float, truth: np.ndarray) -> np.ndarray:
    """What offline MPC plans against: zero, the model's mean, or the true sequence."""
    if model.forecast == "exact":
        return truth.copy()
    if model.forecast == "mean" and model.model == "wind":
        return np.tile(np.asarray(model.wind_mps, dtype=float) * slot_s, (truth.shape[0], 1))
    return np.zeros_like(truth)
