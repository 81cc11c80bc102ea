"""Constants of one case, derived once from its Scenario, and the horizon iterate.

Everything here is SI; the subproblems apply the numerical scaling of docs/decisions.md ("Numerics")
(km, noise-normalised channels) themselves.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypedDict

import numpy as np

from ..model.channel import ChannelParams, channel_rows, gram, noise_power_w, steering_rows
from ..model.motion import MotionLimits
from ..model.power import PropulsionParams, hover_power
from ..model.regions import TRACK_POINTS, grid_points, protected_points, track_points, true_position
from ..scenario.schema import Scenario, eavesdropper_regions, robust_design


@dataclass(frozen=True)
class CaseData:
    """Geometry, limits and weights of one case in SI units."""

    users: np.ndarray  # (K, 3) ground positions [m], z = 0
    eve_points: (
        np.ndarray
    )  # (P, 3) the points the design protects [m]: per eavesdropper, centre first
    eve_owner: np.ndarray  # (P,) which eavesdropper each protected point belongs to
    eve_estimates: np.ndarray  # (E, 3) estimated positions, the discs' centres [m]
    eve_radii: np.ndarray  # (E,) error radii [m]
    eve_true: np.ndarray  # (E, 3) true positions [m]
    robust: bool  # the design protects every sampled point of each disc, not only the estimates
    start: np.ndarray  # q_A (3,) [m]
    goal: np.ndarray  # q_B (3,) [m]
    v_initial: np.ndarray  # velocity before slot 0 (3,) [m/s]
    channel: ChannelParams
    alpha_user: float
    alpha_eve: float
    sigma2: float  # user noise [W]
    sigma_e2: float  # eavesdropper noise [W]
    propulsion: PropulsionParams
    motion: MotionLimits
    p_max_w: float
    p_tx_max_w: float
    r_min: float
    r_max: float
    an_min_w: float
    w_distance: float  # varpi_1
    w_flight: float  # varpi_2
    w_secrecy: float  # varpi_3
    w_transmit: float  # varpi_4
    distance_form: str
    horizon_slots: int  # H = N_p + 1 slots per horizon (i' = i .. i + N_p)
    inner_iterations: int  # tau
    rank1_penalty: float  # delta
    slack_penalty: float
    p4_slack_scale: float  # P4's slack price is slack_penalty * this
    power_bound: str  # P4's induced-power bound: "slack" | "tangent"
    goal_tolerance_m: float
    max_slots: int
    # (T, 3) rows (x, y, r) of the discs whose protected points also follow the UAV (the robust
    # design's discs of radius > 0): TRACK_POINTS more points each at every position
    # (:func:`~uavsec_cli.model.regions.track_points`), after the fixed eve_points
    eve_track: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    @property
    def eve(self) -> np.ndarray:
        """The first protected point (3,): the eavesdropper, when there is one with radius 0."""
        return self.eve_points[0]

    @property
    def P(self) -> int:
        """Number of protected points (part of the subproblems' shape): fixed ones, then those that follow the UAV."""
        return self.eve_points.shape[0] + TRACK_POINTS * self.eve_track.shape[0]

    def eve_points_at(self, q) -> np.ndarray:
        """Every protected point (..., P, 3) [m] for UAV position(s) q (..., 3): eve_points, then the track points."""
        q = np.asarray(q, dtype=float)
        fixed = np.broadcast_to(self.eve_points, q.shape[:-1] + self.eve_points.shape)
        if not self.eve_track.shape[0]:
            return fixed
        axis = np.asarray(self.channel.array_axis, dtype=float)
        flat = q.reshape(-1, 3)
        moving = np.array(
            [
                np.vstack([track_points(qi, row[:2], row[2], axis) for row in self.eve_track])
                for qi in flat
            ]
        ).reshape(q.shape[:-1] + (-1, 3))
        return np.concatenate([fixed, moving], axis=-2)

    @property
    def E(self) -> int:
        """Number of eavesdroppers."""
        return self.eve_estimates.shape[0]

    def eve_grid(self) -> np.ndarray:
        """The measuring grid of every disc (E, G, 3) [m] (:func:`~uavsec_cli.model.regions.grid_points`)."""
        return np.stack([grid_points(c, r) for c, r in zip(self.eve_estimates, self.eve_radii)])

    @property
    def K(self) -> int:
        return self.users.shape[0]

    @property
    def N(self) -> int:
        return self.channel.antennas

    @property
    def flight_distance(self) -> float:
        """D = |q_A - q_B| [m], floored at 1 m so start == goal stays finite."""
        return max(float(np.linalg.norm(self.start - self.goal)), 1.0)

    @property
    def hover_power_w(self) -> float:
        return hover_power(self.propulsion)

    def user_rows(self, q) -> np.ndarray:
        """h_k^H at UAV position(s) q (..., 3) -> (..., K, N)."""
        q = np.asarray(q, dtype=float)
        return channel_rows(q[..., None, :], self.users, self.alpha_user, self.channel)

    def eve_row(self, q) -> np.ndarray:
        """g_e^H at q (..., 3) -> (..., N) of the first protected point."""
        return channel_rows(q, self.eve, self.alpha_eve, self.channel)

    def eve_rows(self, q) -> list[np.ndarray]:
        """g_p^H at q (..., 3) of every protected point p: a list of P arrays (..., N)."""
        if not self.eve_track.shape[0]:
            return [channel_rows(q, p, self.alpha_eve, self.channel) for p in self.eve_points]
        points = self.eve_points_at(q)
        return [
            channel_rows(q, points[..., p, :], self.alpha_eve, self.channel) for p in range(self.P)
        ]

    def eve_steerings(self, q) -> list[np.ndarray]:
        """Steering rows at q of every protected point: a list of P arrays (..., N)."""
        if not self.eve_track.shape[0]:
            return [steering_rows(q, p, self.channel) for p in self.eve_points]
        points = self.eve_points_at(q)
        return [steering_rows(q, points[..., p, :], self.channel) for p in range(self.P)]

    def user_steering(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        return steering_rows(q[..., None, :], self.users, self.channel)

    def eve_steering(self, q) -> np.ndarray:
        return steering_rows(q, self.eve, self.channel)


class EavesdropperFields(TypedDict):
    """The eavesdroppers' fields of CaseData (:func:`eavesdropper_geometry`)."""

    eve_points: np.ndarray
    eve_owner: np.ndarray
    eve_track: np.ndarray
    eve_estimates: np.ndarray
    eve_radii: np.ndarray
    eve_true: np.ndarray
    robust: bool


def eavesdropper_geometry(scenario: Scenario, seed: int = 0) -> EavesdropperFields:
    """The eavesdroppers' fields of CaseData: protected points, estimates, radii, true positions.

    The nominal design protects the estimates; the robust one, per disc, its
    centre and ``robust.samples - 1`` rim points (one point at radius 0), and
    for each disc of radius > 0 the TRACK_POINTS points that follow the UAV
    (``eve_track``). A true position not given is drawn in its disc from ``seed``.
    """
    regions = eavesdropper_regions(scenario)
    robust = robust_design(scenario)
    estimates = np.array([[r.position_m[0], r.position_m[1], 0.0] for r in regions])
    radii = np.array([r.error_radius_m for r in regions])
    points, owner, track, track_owner = [], [], [], []
    for e, (c, r) in enumerate(zip(estimates, radii)):
        pts = protected_points(c, r if robust else 0.0, scenario.robust.samples)
        points.append(pts)
        owner += [e] * len(pts)
        if robust and r > 0.0:
            track.append([c[0], c[1], r])
            track_owner += [e] * TRACK_POINTS
    true = np.array(
        [
            [r.true_position_m[0], r.true_position_m[1], 0.0]
            if r.true_position_m is not None
            else true_position(c, r.error_radius_m, seed, e)
            for e, (r, c) in enumerate(zip(regions, estimates))
        ]
    )
    return EavesdropperFields(
        eve_points=np.vstack(points),
        eve_owner=np.array(owner + track_owner),
        eve_track=np.array(track, dtype=float).reshape(-1, 3),
        eve_estimates=estimates,
        eve_radii=radii,
        eve_true=true,
        robust=robust,
    )


def case_data(scenario: Scenario, seed: int = 0) -> CaseData:
    """Derive the SI constants of a (sweep-applied) scenario; ``seed`` draws true eavesdropper positions."""
    s = scenario
    axis = np.asarray(s.uav.array_axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    return CaseData(
        users=np.array([[u.position_m[0], u.position_m[1], 0.0] for u in s.users]),
        **eavesdropper_geometry(s, seed),
        start=np.asarray(s.uav.start_m, dtype=float),
        goal=np.asarray(s.uav.goal_m, dtype=float),
        v_initial=np.asarray(s.uav.initial_velocity_mps, dtype=float),
        channel=ChannelParams(
            antennas=s.uav.antennas,
            spacing_wavelengths=s.uav.spacing_wavelengths,
            array_axis=tuple(axis),
            g0_db=s.channel.g0_db,
        ),
        alpha_user=s.channel.alpha_user,
        alpha_eve=s.channel.alpha_eve,
        sigma2=noise_power_w(s.channel.noise_dbm),
        sigma_e2=noise_power_w(s.channel.eve_noise_dbm),
        propulsion=PropulsionParams(
            weight_n=s.uav.weight_n,
            air_density=s.uav.air_density,
            rotor_area_m2=s.uav.rotor_area_m2,
            profile_drag=s.uav.profile_drag,
            descent_power=s.uav.descent_power,
        ),
        motion=MotionLimits(
            slot_s=s.limits.slot_s,
            v_max_mps=s.limits.v_max_mps,
            u_max_mps=s.limits.u_max_mps,
            a_max_mps2=s.limits.a_max_mps2,
            z_min_m=s.limits.z_min_m,
            z_max_m=s.limits.z_max_m,
        ),
        p_max_w=s.limits.p_max_w,
        p_tx_max_w=s.limits.p_tx_max_w,
        r_min=s.limits.r_min_bps_hz,
        r_max=s.limits.r_max_bps_hz,
        an_min_w=s.limits.an_power_min_w,
        w_distance=s.weights.distance,
        w_flight=s.weights.flight_power,
        w_secrecy=s.weights.secrecy,
        w_transmit=s.weights.transmit_power,
        distance_form=s.weights.distance_form,
        horizon_slots=s.mpc.horizon + 1,
        inner_iterations=s.mpc.inner_iterations,
        rank1_penalty=s.mpc.rank1_penalty,
        slack_penalty=s.mpc.slack_penalty,
        p4_slack_scale=s.mpc.p4_slack_scale,
        power_bound=s.mpc.power_bound,
        goal_tolerance_m=s.mpc.goal_tolerance_m,
        max_slots=s.mpc.max_slots,
    )


@dataclass
class Iterate:
    """One point of the alternating optimisation over a horizon of H slots.

    q[j] is the position at the start of horizon slot j (q[0] is measured);
    v[j] the velocity applied in slot j; W[j, k] and M[j] the lifted beam and
    AN matrices transmitted in slot j.
    """

    q: np.ndarray  # (H + 1, 3) [m]
    v: np.ndarray  # (H, 3) [m/s]
    W: np.ndarray  # (H, K, N, N) complex [W]
    M: np.ndarray  # (H, N, N) complex [W]

    def copy(self) -> Iterate:
        return Iterate(self.q.copy(), self.v.copy(), self.W.copy(), self.M.copy())


def principal(X: np.ndarray) -> tuple[np.ndarray, float]:
    """Principal eigenvector u_1 (unit norm) and eigenvalue lambda_1 of Hermitian X (..., N, N)."""
    vals, vecs = np.linalg.eigh(X)
    return vecs[..., :, -1], np.maximum(vals[..., -1], 0.0)


def rank_one_vector(X: np.ndarray) -> np.ndarray:
    """w = sqrt(lambda_1) u_1: the vector actually transmitted for a lifted X (docs/model.md)."""
    u, lam = principal(X)
    return np.sqrt(lam)[..., None] * u


def rank1_gap(X: np.ndarray) -> np.ndarray:
    """1 - lambda_1 / Tr X (0 for a rank-one or zero matrix)."""
    _, lam = principal(X)
    tr = np.real(np.trace(X, axis1=-2, axis2=-1))
    return np.where(tr > 1e-15, 1.0 - lam / np.maximum(tr, 1e-300), 0.0)


__all__ = ["CaseData", "case_data", "Iterate", "principal", "rank_one_vector", "rank1_gap", "gram"]
