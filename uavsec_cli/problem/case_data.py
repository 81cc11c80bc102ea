"""Constants of one case, derived once from its Scenario.

Everything here is SI; the subproblems apply the numerical scaling of docs/decisions.md ("Numerics")
(km, noise-normalised channels) themselves. The scenario's values are not copied
under new names: the ``[limits]``, ``[weights]``, ``[mpc]`` and ``[channel]``
tables are held as loaded (``data.limits.p_tx_max_w``, ``data.weights.secrecy``,
``data.mpc.slack_penalty``, ``data.channel.alpha_user``), and what is derived
from them (positions as arrays, noise powers in W, the model's parameter
records, the protected eavesdropper points) is computed once by :func:`case_data`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import Any, TypedDict, TypeVar

import numpy as np

from ..model.channel import ChannelParams, channel_rows, noise_power_w, steering_rows
from ..model.fading import FadingModel, model_class
from ..model.fading.los import LineOfSight
from ..model.motion import MotionLimits
from ..model.power import PropulsionParams, hover_power
from ..model.regions import (
    TRACK_POINTS,
    grid_points,
    protected_points,
    track_points,
    true_position,
)
from ..scenario.regions import point_count
from ..scenario.schema import (
    MPC,
    Channel,
    Limits,
    Scenario,
    Weights,
    robust_design,
)
from .drops import eavesdropper_points, user_points

ROWS_KEPT = 16  # positions whose channel rows CaseData keeps


@dataclass(frozen=True)
class CaseData:
    """Geometry, limits and weights of one case in SI units."""

    users: np.ndarray  # (K, 3) ground positions [m], z = 0
    # (P, 3) the points the design protects [m]: per eavesdropper, centre first
    eve_points: np.ndarray
    eve_owner: np.ndarray  # (P,) which eavesdropper each protected point belongs to
    eve_estimates: np.ndarray  # (E, 3) estimated positions, the discs' centres [m]
    eve_radii: np.ndarray  # (E,) error radii [m]
    eve_true: np.ndarray  # (E, 3) true positions [m]
    robust: bool  # the design protects every sampled point of each disc, not only the estimates
    start: np.ndarray  # q_A (3,) [m]
    goal: np.ndarray  # q_B (3,) [m]
    v_initial: np.ndarray  # velocity before slot 0 (3,) [m/s]
    channel_params: ChannelParams  # the model's record of the array and the reference gain
    propulsion: PropulsionParams
    motion: MotionLimits
    sigma2: float  # user noise [W]
    sigma_e2: float  # eavesdropper noise [W]
    channel: Channel  # [channel] as loaded: path-loss exponents alpha_user, alpha_eve, noise, g0
    limits: Limits  # [limits] as loaded: power and rate limits, the AN floor
    weights: Weights  # [weights] as loaded: varpi_1 .. varpi_4 and the distance form
    mpc: MPC  # [mpc] as loaded: tau, delta, the slack prices, P4's power bound, the stop rules
    # (T, 3) rows (x, y, r) of the discs whose protected points also follow the UAV (the robust
    # design's discs of radius > 0): TRACK_POINTS more points each at every position
    # (:func:`~uavsec_cli.model.regions.track_points`), after the fixed eve_points
    eve_track: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    # the fading model of ``channel.model`` (model/fading/), built from the [channel] keys of its
    # fields' names; what the subproblems plan on is ``channel.design`` (problem/planned.py)
    fading: FadingModel = field(default_factory=LineOfSight)
    # channel rows already made at recent positions (:meth:`_rows_at`), not part of the case
    _rows: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def trajectory_shape(self) -> dict[str, str]:
        """P4's forms, which change its compiled problem: TrajectoryProblem's shape keywords.

        The one place they are read from the scenario; the cache of compiled
        problems (``control/alternating.py``) keys on the same dict. A key a
        new constraint needs in P4's structure goes here.
        """
        return dict(
            distance_form=self.weights.distance_form,
            power_bound=self.mpc.power_bound,
            descent_power=self.propulsion.descent_power,
        )

    @property
    def horizon_slots(self) -> int:
        """H = N_p + 1 slots per horizon (i' = i .. i + N_p)."""
        return self.mpc.horizon + 1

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
        axis = np.asarray(self.channel_params.array_axis, dtype=float)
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
        return self.channel_params.antennas

    @cached_property
    def flight_distance(self) -> float:
        """D = |q_A - q_B| [m], floored at 1 m so start == goal stays finite."""
        return max(float(np.linalg.norm(self.start - self.goal)), 1.0)

    @cached_property
    def hover_power_w(self) -> float:
        return hover_power(self.propulsion)

    def _rows_at(self, kind: str, q: np.ndarray, make):
        """``make(q)``, kept for the last few positions asked (read-only arrays).

        Within an MPC step the positions stay fixed while P5 and P6 are set and
        the exact model records each iterate: the same rows were made up to ten
        times a step (2-3 % of a vector-method case's wall time). The rows are
        made by the same code at the same q, so they are the same bits.
        """
        key = (kind, q.shape, q.tobytes())
        hit = self._rows.get(key)
        if hit is None:
            if len(self._rows) >= ROWS_KEPT:
                self._rows.clear()
            hit = make(q)
            for arr in hit if isinstance(hit, list) else [hit]:
                arr.setflags(write=False)
            self._rows[key] = hit
        return list(hit) if isinstance(hit, list) else hit

    def user_rows(self, q) -> np.ndarray:
        """h_k^H at UAV position(s) q (..., 3) -> (..., K, N)."""
        q = np.asarray(q, dtype=float)
        return self._rows_at(
            "user",
            q,
            lambda q: channel_rows(
                q[..., None, :], self.users, self.channel.alpha_user, self.channel_params
            ),
        )

    def eve_row(self, q) -> np.ndarray:
        """g_e^H at q (..., 3) -> (..., N) of the first protected point."""
        return channel_rows(q, self.eve, self.channel.alpha_eve, self.channel_params)

    def eve_rows(self, q) -> list[np.ndarray]:
        """g_p^H at q (..., 3) of every protected point p: a list of P arrays (..., N)."""
        return self._rows_at("eve", np.asarray(q, dtype=float), self._eve_rows)

    def _eve_rows(self, q: np.ndarray) -> list[np.ndarray]:
        if not self.eve_track.shape[0]:
            return [
                channel_rows(q, p, self.channel.alpha_eve, self.channel_params)
                for p in self.eve_points
            ]
        points = self.eve_points_at(q)
        return [
            channel_rows(q, points[..., p, :], self.channel.alpha_eve, self.channel_params)
            for p in range(self.P)
        ]

    def eve_steerings(self, q) -> list[np.ndarray]:
        """Steering rows at q of every protected point: a list of P arrays (..., N)."""
        if not self.eve_track.shape[0]:
            return [steering_rows(q, p, self.channel_params) for p in self.eve_points]
        points = self.eve_points_at(q)
        return [steering_rows(q, points[..., p, :], self.channel_params) for p in range(self.P)]

    def user_steering(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        return steering_rows(q[..., None, :], self.users, self.channel_params)

    def eve_steering(self, q) -> np.ndarray:
        return steering_rows(q, self.eve, self.channel_params)


class EavesdropperGeometry(TypedDict):
    """The eavesdroppers' fields of :class:`CaseData`."""

    eve_points: np.ndarray
    eve_owner: np.ndarray
    eve_track: np.ndarray
    eve_estimates: np.ndarray
    eve_radii: np.ndarray
    eve_true: np.ndarray
    robust: bool


def eavesdropper_geometry(scenario: Scenario, seed: int = 0) -> EavesdropperGeometry:
    """The eavesdroppers' fields of CaseData: protected points, estimates, radii, true positions.

    The nominal design protects the estimates; the robust one, per disc, its
    centre and ``robust.samples - 1`` rim points (one point at radius 0), and
    for each disc of radius > 0 the TRACK_POINTS points that follow the UAV
    (``eve_track``). A true position not given is drawn in its disc from ``seed``.
    """
    regions = eavesdropper_points(scenario, seed)  # an estimate dropped in a region: drawn
    robust = robust_design(scenario)
    estimates = np.array([[*_fixed(r.position_m), 0.0] for r in regions])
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
    return EavesdropperGeometry(
        eve_points=np.vstack(points),
        eve_owner=np.array(owner + track_owner),
        eve_track=np.array(track, dtype=float).reshape(-1, 3),
        eve_estimates=estimates,
        eve_radii=radii,
        eve_true=true,
        robust=robust,
    )


T = TypeVar("T")


def _fixed(position: tuple[float, float] | None) -> tuple[float, float]:
    if position is None:  # eavesdropper_points fixes every estimate
        raise ValueError("an eavesdropper without a fixed estimate")
    return position


def model_params(cls: type[T], section: object, **derived: Any) -> T:
    """One of the model's parameter records, each field taken from the scenario table's key of
    the same name, except those given in ``derived``.

    The model states no defaults: its values come from the scenario, whose
    schema is the one place a default is written.
    """
    names = [f.name for f in fields(cls) if f.name not in derived]  # type: ignore[arg-type]
    return cls(**{name: getattr(section, name) for name in names}, **derived)


def motion_limits(scenario: Scenario) -> MotionLimits:
    """The model's motion limits (19b-19e) of a scenario: its ``[limits]`` keys of the same names.

    The one place a :class:`~uavsec_cli.model.motion.MotionLimits` is made from
    a scenario (:attr:`CaseData.motion`). A new motion limit is a field of
    MotionLimits and a key of the same name in ``schema.Limits``; nothing else
    copies it (tests/test_case_data.py checks that every field has its key).
    """
    return model_params(MotionLimits, scenario.limits)


def case_data(scenario: Scenario, seed: int = 0) -> CaseData:
    """Derive the SI constants of a (sweep-applied) scenario.

    ``seed`` draws the true eavesdropper positions not given and every point
    dropped in a region (users and eavesdroppers' estimates: problem/drops.py).
    """
    s = scenario
    axis = np.asarray(s.uav.array_axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    return CaseData(
        users=np.column_stack([user_points(s, seed), np.zeros(point_count(s.users))]),
        **eavesdropper_geometry(s, seed),
        start=np.asarray(s.uav.start_m, dtype=float),
        goal=np.asarray(s.uav.goal_m, dtype=float),
        v_initial=np.asarray(s.uav.initial_velocity_mps, dtype=float),
        channel_params=model_params(
            ChannelParams, s.uav, array_axis=tuple(axis), g0_db=s.channel.g0_db
        ),
        propulsion=model_params(PropulsionParams, s.uav),
        motion=motion_limits(s),
        sigma2=noise_power_w(s.channel.noise_dbm),
        sigma_e2=noise_power_w(s.channel.eve_noise_dbm),
        channel=s.channel,
        limits=s.limits,
        weights=s.weights,
        mpc=s.mpc,
        fading=model_params(model_class(s.channel.model), s.channel),
    )


__all__ = ["CaseData", "case_data", "eavesdropper_geometry", "model_params", "motion_limits"]
