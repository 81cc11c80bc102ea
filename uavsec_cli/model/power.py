"""Rotary-wing propulsion power, eq. 7, and the two upper bounds P4 can use.

- :func:`power_upper_bound`: the tangent of g(v_h) (Lemma 1), valid where the
  tangent stays positive;
- :func:`power_upper_bound_slack`: Zeng, Xu and Zhang's slack form of the
  induced power, valid at every velocity (``mpc.power_bound = "slack"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PropulsionParams:
    """The aircraft of eq. 7 (values: the scenario's ``[uav]``, whose keys these are)."""

    weight_n: float  # W [N]
    air_density: float  # rho [kg/m^3]
    rotor_area_m2: float  # S [m^2]
    profile_drag: float  # zeta
    descent_power: str  # "signed": W v_z (eq. 7 as printed); "clipped": W max(0, v_z)

    @property
    def hover_speed(self) -> float:
        """V_h = sqrt(W / (2 rho S)) [m/s]."""
        return float(np.sqrt(self.weight_n / (2.0 * self.air_density * self.rotor_area_m2)))

    @property
    def induced_coeff(self) -> float:
        """c1 = W^2 / (sqrt(2) rho S) [W m/s], the induced-power coefficient."""
        return self.weight_n**2 / (np.sqrt(2.0) * self.air_density * self.rotor_area_m2)

    @property
    def drag_coeff(self) -> float:
        """c2 = zeta rho S / 8 [W s^3/m^3], the blade-drag coefficient."""
        return self.profile_drag * self.air_density * self.rotor_area_m2 / 8.0


def _g(vh_sq: np.ndarray, hover_speed: float) -> np.ndarray:
    """g(v_h) = |v_h|^2 + sqrt(|v_h|^4 + 4 V_h^4), convex in v_h (the tangent used in P_ub)."""
    return vh_sq + np.sqrt(vh_sq**2 + 4.0 * hover_speed**4)


def climb_power(vz, params: PropulsionParams) -> np.ndarray:
    """The climb term of eq. 7 [W]: W v_z ("signed") or W max(0, v_z) ("clipped").

    Signed, a descent returns power (a steep one makes P negative); clipped,
    a descent costs nothing and recovers nothing, and the term stays convex.
    """
    vz = np.asarray(vz, dtype=float)
    return params.weight_n * (np.maximum(vz, 0.0) if params.descent_power == "clipped" else vz)


def propulsion_power(v, params: PropulsionParams) -> np.ndarray:
    """P(v) of eq. 7 [W] for velocities ``v`` of shape (..., 3) [m/s].

    With ``descent_power = "signed"`` (the paper's model) it can be negative
    in a steep descent.
    """
    v = np.asarray(v, dtype=float)
    vh_sq = v[..., 0] ** 2 + v[..., 1] ** 2
    induced = params.induced_coeff * _g(vh_sq, params.hover_speed) ** -0.5
    drag = params.drag_coeff * vh_sq**1.5
    return induced + climb_power(v[..., 2], params) + drag


def hover_power(params: PropulsionParams) -> float:
    """P(0) [W]; 156.8 W with Table I."""
    return float(propulsion_power(np.zeros(3), params))


def g_tangent_at(vh_n, hover_speed: float) -> tuple[np.ndarray, np.ndarray]:
    """g(v_h^n) and its gradient 2 v_h^n (1 + |v_h^n|^2 / sqrt(|v_h^n|^4 + 4 V_h^4))."""
    vh_n = np.asarray(vh_n, dtype=float)
    sq = np.sum(vh_n**2, axis=-1)
    root = np.sqrt(sq**2 + 4.0 * hover_speed**4)
    grad = 2.0 * vh_n * (1.0 + sq / root)[..., None]
    return sq + root, grad


def power_upper_bound(v, v_n, params: PropulsionParams) -> np.ndarray:
    """P_ub(v) at the expansion point v_n, with tau at its largest feasible value.

    P_ub(v) = c1 tau^(-1/2) + W v_z + c2 |v_h|^3, tau = g(v_h^n) + grad g(v_h^n).(v_h - v_h^n).
    Since g is convex the tangent lies below g, so P_ub >= P, with equality at v = v_n.
    Where the tangent is not positive no tau exists and the bound is +inf.
    """
    v = np.asarray(v, dtype=float)
    g_n, grad = g_tangent_at(np.asarray(v_n, dtype=float)[..., :2], params.hover_speed)
    tau = g_n + np.sum(grad * (v[..., :2] - np.asarray(v_n, dtype=float)[..., :2]), axis=-1)
    vh_sq = v[..., 0] ** 2 + v[..., 1] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        induced = np.where(tau > 0, params.induced_coeff * np.abs(tau) ** -0.5, np.inf)
    return induced + climb_power(v[..., 2], params) + params.drag_coeff * vh_sq**1.5


def induced_y(vh_sq, hover_speed: float) -> np.ndarray:
    """y(v_h) = (sqrt(1 + a^2) - a)^(1/2), a = |v_h|^2 / (2 V_h^2): the induced power is P_i0 y.

    It is the positive root of y^-2 = y^2 + |v_h|^2 / V_h^2, and equals
    sqrt(2) V_h g(v_h)^(-1/2); computed as (sqrt(1 + a^2) + a)^(-1/2) (no cancellation).
    """
    a = np.asarray(vh_sq, dtype=float) / (2.0 * hover_speed**2)
    return (np.sqrt(1.0 + a**2) + a) ** -0.5


def slack_bound_terms(vh_n, hover_speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The slack bound's data at v_h^n: (y^n, slope, offset) with

    y^-2 <= 2 y^n y - (y^n)^2 + (2 v_h^n . v_h - |v_h^n|^2) / V_h^2
          = 2 y^n y + slope . v_h + offset,

    slope = 2 v_h^n / V_h^2, offset = -(y^n)^2 - |v_h^n|^2 / V_h^2. The right-hand
    side is the first-order expansion, at (y^n, v_h^n), of the convex
    y^2 + |v_h|^2 / V_h^2, so it lies below it: any y feasible here satisfies
    y^-2 <= y^2 + |v_h|^2 / V_h^2, i.e. y >= y(v_h) (Zeng, Xu and Zhang).
    """
    vh_n = np.asarray(vh_n, dtype=float)
    sq = np.sum(vh_n**2, axis=-1)
    y_n = induced_y(sq, hover_speed)
    return y_n, 2.0 * vh_n / hover_speed**2, -(y_n**2) - sq / hover_speed**2


def slack_bound_y(v, v_n, hover_speed: float, iterations: int = 200) -> np.ndarray:
    """The least y >= 0 with y^-2 <= 2 y^n y - (y^n)^2 + (2 v_h^n.v_h - |v_h^n|^2)/V_h^2.

    The right side minus the left grows strictly in y (y^n > 0), so the root
    is unique; it is found by bisection, every point at once.
    """
    v, v_n = np.asarray(v, dtype=float), np.asarray(v_n, dtype=float)
    y_n, slope, offset = slack_bound_terms(v_n[..., :2], hover_speed)
    c = np.sum(slope * v[..., :2], axis=-1) + offset  # h(y) = 2 y^n y + c - y^-2
    lo = np.zeros_like(c + y_n)
    # h(y) >= 2 y^n y + c - 1 for y >= 1, so h > 0 beyond max(1, (1 - c) / (2 y^n)).
    hi = np.maximum(1.0, (1.0 - c) / (2.0 * y_n)) * 1.0001 + 1e-12
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        with np.errstate(divide="ignore"):
            above = 2.0 * y_n * mid + c - mid**-2.0 >= 0.0
        hi = np.where(above, mid, hi)
        lo = np.where(above, lo, mid)
    return hi


def power_upper_bound_slack(v, v_n, params: PropulsionParams) -> np.ndarray:
    """P_ub(v) of the slack form at the expansion point v_n, y at its least feasible value.

    P_ub(v) = P_i0 y + climb + c2 |v_h|^3 with P_i0 = c1 / (sqrt(2) V_h) (the hover
    induced power) and y from :func:`slack_bound_y`. P_ub >= P at every velocity
    (y >= y(v_h)), with equality at v = v_n; unlike :func:`power_upper_bound` it is
    finite everywhere, so one SCA step may stop or reverse the UAV.
    """
    v = np.asarray(v, dtype=float)
    V_h = params.hover_speed
    y = slack_bound_y(v, v_n, V_h)
    vh_sq = v[..., 0] ** 2 + v[..., 1] ** 2
    induced = params.induced_coeff / (np.sqrt(2.0) * V_h) * y
    return induced + climb_power(v[..., 2], params) + params.drag_coeff * vh_sq**1.5


def cruise_speed(params: PropulsionParams) -> float:
    """Level-flight speed that minimises energy per metre, P(v)/v [m/s] (max-range speed)."""
    speeds = np.linspace(0.5, 60.0, 2000)
    v = np.stack([speeds, np.zeros_like(speeds), np.zeros_like(speeds)], axis=-1)
    return float(speeds[np.argmin(propulsion_power(v, params) / speeds)])
