"""Rotary-wing propulsion power, eq. 7, and its convex upper bound (Lemma 1, eq. 24-26; docs/model.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PropulsionParams:
    weight_n: float = 39.2  # W [N]
    air_density: float = 1.225  # rho [kg/m^3]
    rotor_area_m2: float = 1.0  # S [m^2]
    profile_drag: float = 0.08  # zeta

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


def propulsion_power(v, params: PropulsionParams) -> np.ndarray:
    """P(v) of eq. 7 [W] for velocities ``v`` of shape (..., 3) [m/s].

    Can be negative in a steep descent: that is the paper's model.
    """
    v = np.asarray(v, dtype=float)
    vh_sq = v[..., 0] ** 2 + v[..., 1] ** 2
    induced = params.induced_coeff * _g(vh_sq, params.hover_speed) ** -0.5
    climb = params.weight_n * v[..., 2]
    drag = params.drag_coeff * vh_sq**1.5
    return induced + climb + drag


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
    return induced + params.weight_n * v[..., 2] + params.drag_coeff * vh_sq**1.5


def cruise_speed(params: PropulsionParams) -> float:
    """Level-flight speed that minimises energy per metre, P(v)/v [m/s] (max-range speed)."""
    speeds = np.linspace(0.5, 60.0, 2000)
    v = np.stack([speeds, np.zeros_like(speeds), np.zeros_like(speeds)], axis=-1)
    return float(speeds[np.argmin(propulsion_power(v, params) / speeds)])
