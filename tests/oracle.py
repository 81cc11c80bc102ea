"""Independent recomputation of stored metrics from the stored state (test oracle).

Uses only ``uavsec_cli.model`` and the resolved scenario: nothing from the
controller, so a stored number that disagrees points at the controller.
"""

from __future__ import annotations

import numpy as np

from uavsec_cli.model.power import propulsion_power
from uavsec_cli.model.rates import rates_vectors
from uavsec_cli.problem.case_data import case_data


def stored_vectors(row, K: int, N: int) -> tuple[np.ndarray, np.ndarray]:
    w = (np.asarray(row["w_re"]) + 1j * np.asarray(row["w_im"])).reshape(K, N)
    m = np.asarray(row["m_re"]) + 1j * np.asarray(row["m_im"])
    return w, m


def recompute_slot(row, scenario):
    """(R, C, Rs, p_fly, p_tx, p_an) of one stored slot row, from its position, velocity and vectors."""
    data = case_data(scenario)
    q = np.array([row["x_m"], row["y_m"], row["z_m"]])
    v = np.array([row["vx_mps"], row["vy_mps"], row["vz_mps"]])
    w, m = stored_vectors(row, data.K, data.N)
    R, C, Rs = rates_vectors(data.user_rows(q), data.eve_row(q), w, m, data.sigma2, data.sigma_e2)
    return (
        R,
        C,
        Rs,
        float(propulsion_power(v, data.propulsion)),
        float(np.sum(np.abs(w) ** 2)),
        float(np.sum(np.abs(m) ** 2)),
    )
