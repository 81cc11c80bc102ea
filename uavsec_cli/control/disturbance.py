"""Disturbance sequences d(i), seeded per case (docs/model.md, "Disturbance")."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..scenario.schema import Disturbance

CHUNK = 64  # slots drawn at a time: a long max_slots costs nothing until it is flown


class Disturbances(Protocol):
    """d(0), d(1), ... [m]: what a flight reads its disturbance from (an array works too)."""

    def __len__(self) -> int: ...

    def __getitem__(self, i: int) -> np.ndarray: ...


class DisturbanceSequence:
    """d(0), d(1), ... [m], drawn on demand from one seeded generator.

    ``gaussian``: i.i.d. N(0, std_m^2) per axis and slot; ``wind``: a drift
    wind_mps * t_c plus the same gust; ``none``: zero. Rows are drawn in order,
    a chunk at a time, so d(i) does not depend on how many slots are asked for
    nor on the process that draws it.
    """

    def __init__(self, model: Disturbance, slot_s: float, slots: int, seed: int):
        self.length = int(slots)
        self._rng = np.random.default_rng(seed)
        self._std = float(model.std_m)
        self._drift = (
            np.asarray(model.wind_mps, dtype=float) * slot_s
            if model.model == "wind"
            else np.zeros(3)
        )
        self._zero = model.model == "none"
        self._rows = np.zeros((0, 3))

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, i: int) -> np.ndarray:
        if not 0 <= i < self.length:
            raise IndexError(f"slot {i} outside the {self.length} slots of the disturbance")
        while self._rows.shape[0] <= i:
            gust = self._rng.normal(0.0, 1.0, size=(CHUNK, 3)) * self._std
            rows = np.zeros((CHUNK, 3)) if self._zero else gust + self._drift
            self._rows = np.vstack([self._rows, rows])
        return self._rows[i]


class ConstantSequence:
    """The same d(i) for every slot (a forecast of the mean, or zero)."""

    def __init__(self, value, slots: int):
        self.length = int(slots)
        self._value = np.asarray(value, dtype=float)

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, i: int) -> np.ndarray:
        if not 0 <= i < self.length:
            raise IndexError(f"slot {i} outside the {self.length} slots of the disturbance")
        return self._value.copy()


def true_disturbance(
    model: Disturbance, slot_s: float, slots: int, seed: int
) -> DisturbanceSequence:
    """What actually moves the UAV in slots 0 .. slots-1."""
    return DisturbanceSequence(model, slot_s, slots, seed)


def forecast_disturbance(model: Disturbance, slot_s: float, truth: Disturbances) -> Disturbances:
    """What offline MPC plans against: zero, the model's mean, or the true sequence."""
    if model.forecast == "exact":
        return truth
    if model.forecast == "mean" and model.model == "wind":
        return ConstantSequence(np.asarray(model.wind_mps, dtype=float) * slot_s, len(truth))
    return ConstantSequence(np.zeros(3), len(truth))
