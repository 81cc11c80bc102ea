"""Independent recomputation of stored metrics from the stored state (test oracle).

Imports nothing from ``uavsec_cli``: the channels (eq. 8-11), the rates of the
transmitted vectors (eq. 16-18) and the propulsion power (eq. 7) are written
out again here in plain numpy, from the scenario's values as a plain mapping,
so a stored number that disagrees points at the package.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np


def as_mapping(scenario) -> Mapping:
    """The scenario as nested dicts: a resolved Scenario (a dataclass) or its dict already."""
    if dataclasses.is_dataclass(scenario) and not isinstance(scenario, type):
        return dataclasses.asdict(scenario)
    return scenario


def noise_w(dbm: float) -> float:
    return 10.0 ** ((dbm - 30.0) / 10.0)


def channel_row(q, node_xy, alpha: float, uav: Mapping, g0_db: float) -> np.ndarray:
    """h^H (N,) of a ground node at (x, y) seen from q: sqrt(g0 d^-alpha) times the ULA steering row."""
    diff = np.array([node_xy[0], node_xy[1], 0.0]) - np.asarray(q, dtype=float)
    d = float(np.linalg.norm(diff))
    axis = np.asarray(uav["array_axis"], dtype=float)
    axis = axis / np.linalg.norm(axis)
    sin_theta = float(diff @ axis) / max(d, 1e-12)
    n = np.arange(uav["antennas"])
    steering = np.exp(-2j * np.pi * uav["spacing_wavelengths"] * sin_theta * n)
    gain = 10.0 ** (g0_db / 10.0) * max(d, 1.0) ** (-alpha)  # distance floored at 1 m
    return np.sqrt(gain) * steering


def first_eavesdropper(sc: Mapping):
    """(x, y) of the first eavesdropper (the estimate, centre of its disc), as the design's first point."""
    if sc.get("eavesdroppers"):
        return sc["eavesdroppers"][0]["position_m"]
    return sc["eavesdropper"]["position_m"]


def propulsion_power(v, uav: Mapping) -> float:
    """P(v) of eq. 7 for a rotary-wing UAV [W]."""
    W, rho, S, zeta = uav["weight_n"], uav["air_density"], uav["rotor_area_m2"], uav["profile_drag"]
    vx, vy, vz = (float(c) for c in v)
    vh2 = vx**2 + vy**2
    hover = np.sqrt(W / (2.0 * rho * S))
    induced = W**2 / (np.sqrt(2.0) * rho * S) * (vh2 + np.sqrt(vh2**2 + 4.0 * hover**4)) ** -0.5
    climb = W * (max(vz, 0.0) if uav["descent_power"] == "clipped" else vz)
    return float(induced + climb + zeta * rho * S / 8.0 * vh2**1.5)


def stored_vectors(row, K: int, N: int) -> tuple[np.ndarray, np.ndarray]:
    w = (np.asarray(row["w_re"]) + 1j * np.asarray(row["w_im"])).reshape(K, N)
    m = np.asarray(row["m_re"]) + 1j * np.asarray(row["m_im"])
    return w, m


def recompute_slot(row, scenario):
    """(R, C, Rs, p_fly, p_tx, p_an) of one stored slot row, from its position, velocity and vectors.

    C is the rate of the first eavesdropper (its estimate); ``scenario`` is the
    case's resolved scenario (sweep applied), as a Scenario or as nested dicts.
    """
    sc = as_mapping(scenario)
    uav, ch = sc["uav"], sc["channel"]
    K, N = len(sc["users"]), uav["antennas"]
    q = np.array([row["x_m"], row["y_m"], row["z_m"]])
    v = np.array([row["vx_mps"], row["vy_mps"], row["vz_mps"]])
    w, m = stored_vectors(row, K, N)
    sigma2, sigma_e2 = noise_w(ch["noise_dbm"]), noise_w(ch["eve_noise_dbm"])
    g = channel_row(q, first_eavesdropper(sc), ch["alpha_eve"], uav, ch["g0_db"])
    R, C = np.zeros(K), np.zeros(K)
    for k, user in enumerate(sc["users"]):
        h = channel_row(q, user["position_m"], ch["alpha_user"], uav, ch["g0_db"])
        heard = np.abs(w @ h) ** 2  # |h_k^H w_r|^2 for every beam r
        interference = heard.sum() - heard[k] + abs(h @ m) ** 2 + sigma2
        R[k] = np.log2(1.0 + heard[k] / interference)
        C[k] = np.log2(1.0 + abs(g @ w[k]) ** 2 / (abs(g @ m) ** 2 + sigma_e2))
    return (
        R,
        C,
        np.maximum(0.0, R - C),
        propulsion_power(v, uav),
        float(np.sum(np.abs(w) ** 2)),
        float(np.sum(np.abs(m) ** 2)),
    )
