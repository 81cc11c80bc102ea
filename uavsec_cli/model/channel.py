"""Uniform-linear-array line-of-sight channels, eq. 8–11 (docs/model.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def noise_power_w(dbm: float) -> float:
    """sigma^2 = 10^((dBm - 30)/10) [W]."""
    return 10.0 ** ((dbm - 30.0) / 10.0)


@dataclass(frozen=True)
class ChannelParams:
    """The array and the reference gain (values: the scenario's ``[uav]`` and ``[channel]``)."""

    antennas: int  # N
    spacing_wavelengths: float  # s
    array_axis: tuple[float, float, float]  # unit vector a
    g0_db: float  # reference gain at 1 m [dB]

    @property
    def g0(self) -> float:
        return 10.0 ** (self.g0_db / 10.0)


def _ground(p) -> np.ndarray:
    """Ground nodes (x, y) -> (x, y, 0); 3-vectors pass through."""
    p = np.asarray(p, dtype=float)
    if p.shape[-1] == 2:
        p = np.concatenate([p, np.zeros(p.shape[:-1] + (1,))], axis=-1)
    return p


def steering_rows(q, p, params: ChannelParams) -> np.ndarray:
    """Unit-gain steering rows [e^(-j 2 pi s n sin(theta))]_n, shape (..., N).

    ``q`` is the UAV position (..., 3) and ``p`` the node position(s) (..., 2|3);
    sin(theta) = a.(p - q)/d (docs/model.md, "Channels").
    """
    q = np.asarray(q, dtype=float)
    diff = _ground(p) - q
    d = np.linalg.norm(diff, axis=-1)
    axis = np.asarray(params.array_axis, dtype=float)
    sin_theta = (diff @ axis) / np.maximum(d, 1e-12)
    n = np.arange(params.antennas)
    return np.exp(-2j * np.pi * params.spacing_wavelengths * sin_theta[..., None] * n)


def path_gain(q, p, alpha: float, params: ChannelParams) -> np.ndarray:
    """g0 d^(-alpha), with d floored at 1 m so a node below the UAV stays finite."""
    d = np.linalg.norm(_ground(p) - np.asarray(q, dtype=float), axis=-1)
    return params.g0 * np.maximum(d, 1.0) ** (-alpha)


def channel_rows(q, p, alpha: float, params: ChannelParams) -> np.ndarray:
    """h(q,p)^H as row vectors (..., N): the received amplitude of w is ``row @ w``."""
    return np.sqrt(path_gain(q, p, alpha, params))[..., None] * steering_rows(q, p, params)


def gram(row) -> np.ndarray:
    """H = h h^H from the row h^H, so that |h^H w|^2 = w^H H w = Tr(H w w^H)."""
    row = np.asarray(row)
    return np.conj(row)[..., :, None] * row[..., None, :]
