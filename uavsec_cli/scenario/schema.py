"""Scenario schema: frozen dataclasses, one per TOML table.

Every key is declared with :func:`~.fields.key`, which keeps beside the field its
unit, its meaning and its validation rule (range, choices, decibel or
magnitude limit). The loader validates from this metadata and the key
reference (``docs/scenarios.md``) is generated from it, so a rule or a
description has exactly one owner.

Every field has a default. Table I of the paper gives the defaults wherever it
has a value; the others are this project's starting points, explained in
``docs/decisions.md``. Units are SI unless the key name says otherwise
(``*_db``, ``*_dbm``).

This module only *describes* the scenario. Loading lives in :mod:`.loader`,
validation in :mod:`.validate`, sweep expansion in :mod:`.cases` and TOML
output in :mod:`.toml`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .fields import (
    NOISE_DBM,
    POSITION,
    Plausible,
    _region_center,
    _region_count,
    _region_radius,
    _region_side,
    key,
)

Vec3 = tuple[float, float, float]
Vec2 = tuple[float, float]

METHODS = ("online_mpc", "offline_mpc", "bcd")
# The figures `uavsec plot` draws: the paper's Figs. 2-7, then ours (the one list: plots.paper.DRAW,
# the tests and the Makefile read it).
FIGURES = ("fig2", "fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9", "fig10", "fig11")
DISTANCE_FORMS = ("linear", "squared")
DISTURBANCE_MODELS = ("none", "gaussian", "wind", "gusts")
WINDY_MODELS = ("wind", "gusts")  # the models with a mean drift wind_mps * t_c
DISTURBANCE_ESTIMATES = ("none", "observer", "kalman")
FORECASTS = ("none", "mean", "exact")
SOLVER_METHODS = ("sdp", "vector")
POWER_BOUNDS = ("slack", "tangent")
DESCENT_POWERS = ("signed", "clipped")
DESIGNS = ("auto", "nominal", "robust")
# [channel] fading (model/fading/): the models (model.fading.registry.MODELS has one class each),
# the elevation-dependent Rician K, and what the design plans on.
CHANNEL_MODELS = ("los", "rician", "plos")
RICIAN_K_FORMS = ("fixed", "elevation")
CHANNEL_DESIGNS = ("los", "mean", "outage")
OUTAGE_BACKOFFS = ("users", "all")  # what the outage design backs off at the iterate


@dataclass(frozen=True)
class UAV:
    """The aircraft and its antenna array (eq. 1-11)."""

    start_m: Vec3 = key(
        (0.0, 0.0, 700.0),
        unit="m",
        magnitude=True,
        plausible=POSITION,
        doc="start point q_A (x, y, z); z must lie in the altitude band",
    )
    goal_m: Vec3 = key(
        (3000.0, 0.0, 700.0),
        unit="m",
        magnitude=True,
        plausible=POSITION,
        doc="goal point q_B (x, y, z); z must lie in the altitude band",
    )
    antennas: int = key(4, ge=1, doc="N, elements of the uniform linear array")
    spacing_wavelengths: float = key(
        0.5, unit="wavelengths", gt=0, doc="element spacing of the array"
    )
    array_axis: Vec3 = key(
        (1.0, 0.0, 0.0), doc="direction of the array axis (normalised to unit length)"
    )
    initial_velocity_mps: Vec3 = key(
        (0.0, 0.0, 0.0),
        unit="m/s",
        magnitude=True,
        doc="v(-1), the velocity before the first slot (acceleration limit)",
    )
    weight_n: float = key(
        39.2,
        unit="N",
        gt=0,
        doc="W, the aircraft's weight (Table I prints 39.2 kg; read as newtons)",
    )
    air_density: float = key(1.225, unit="kg/m^3", gt=0, doc="rho, air density (Table I)")
    rotor_area_m2: float = key(1.0, unit="m^2", gt=0, doc="S, rotor disc area (Table I)")
    profile_drag: float = key(0.08, ge=0, doc="zeta, profile drag coefficient (Table I)")
    descent_power: str = key(
        "signed",
        choices=DESCENT_POWERS,
        doc='climb term of eq. 7: "signed" W v_z (negative in descents, the paper) '
        'or "clipped" W max(0, v_z) (a descent recovers no power)',
    )


@dataclass(frozen=True)
class Limits:
    """Motion, power and rate limits (eq. 19b-19h)."""

    slot_s: float = key(10.0, unit="s", gt=0, doc="t_c, slot length (Table I)")
    v_max_mps: float = key(120.0, unit="m/s", gt=0, doc="V_max, horizontal speed limit (Table I)")
    u_max_mps: float = key(
        30.0, unit="m/s", gt=0, doc="U_max, vertical speed limit |v_z| (Table I, eq. 19c)"
    )
    a_max_mps2: float = key(
        8.0, unit="m/s^2", gt=0, doc="a_max, acceleration limit between slots (Table I)"
    )
    z_min_m: float = key(500.0, unit="m", ge=0, doc="Z_min, lowest altitude (Table I)")
    z_max_m: float = key(
        900.0,
        unit="m",
        plausible=Plausible(10.0, 2e4, "an altitude in km rather than metres?"),
        doc="Z_max, highest altitude (Table I)",
    )
    p_max_w: float = key(
        3000.0, unit="W", gt=0, doc="P_max, flight plus transmit power per slot (eq. 19f)"
    )
    p_tx_max_w: float = key(5.0, unit="W", gt=0, doc="transmit budget, beams plus AN, per slot")
    r_min_bps_hz: float = key(
        0.5, unit="bps/Hz", ge=0, doc="R_min, least rate of every user (eq. 19g)"
    )
    r_max_bps_hz: float = key(
        1.0,
        unit="bps/Hz",
        ge=0,
        doc="R_max, most the eavesdropper may get of each user's beam (eq. 19h)",
    )
    an_power_min_w: float = key(0.0, unit="W", ge=0, doc="floor on the AN intensity, Tr M >= this")


@dataclass(frozen=True)
class Channel:
    """Large-scale line-of-sight channel (eq. 8-11) and the fading around it (docs/model.md)."""

    g0_db: float = key(
        -60.0,
        unit="dB",
        decibel=True,
        plausible=Plausible(-120.0, -10.0, "a linear gain rather than dB (1e-6 is -60 dB)?"),
        doc="beta_0, channel gain at 1 m",
    )
    alpha_user: float = key(2.3, gt=0, doc="alpha_1, path-loss exponent to the users (Table I)")
    alpha_eve: float = key(
        2.5, gt=0, doc="alpha_2, path-loss exponent to the eavesdropper (Table I)"
    )
    noise_dbm: float = key(
        -110.0,
        unit="dBm",
        decibel=True,
        plausible=NOISE_DBM,
        doc="sigma^2, noise power at each user",
    )
    eve_noise_dbm: float = key(
        -110.0,
        unit="dBm",
        decibel=True,
        plausible=NOISE_DBM,
        doc="sigma_e^2, noise power at the eavesdropper",
    )
    # Fading around the LoS rows (docs/model.md, "Fading channels"); "los" is the paper.
    model: str = key(
        "los",
        id_default="los",
        choices=CHANNEL_MODELS,
        doc='small-scale model around the LoS rows: "los" (the paper, deterministic), "rician" '
        '(LoS part plus CN(0, I) scattering, K-factor), "plos" (Al-Hourani LoS probability, '
        "NLoS excess loss, Rayleigh NLoS)",
    )
    rician_k_user_db: float = key(
        10.0,
        id_default=10.0,
        unit="dB",
        decibel=True,
        doc='Rician K-factor of the users\' links (model "rician")',
    )
    rician_k_eve_db: float = key(
        10.0,
        id_default=10.0,
        unit="dB",
        decibel=True,
        doc='Rician K-factor of the eavesdroppers\' links (model "rician")',
    )
    rician_k_form: str = key(
        "fixed",
        id_default="fixed",
        choices=RICIAN_K_FORMS,
        doc='"fixed": the two K-factors above; "elevation": K(theta) = K_0 exp((2/pi) '
        "ln(K_90/K_0) theta) for every node (You and Zhang, IEEE TWC 2019)",
    )
    rician_k_min_db: float = key(
        0.0,
        id_default=0.0,
        unit="dB",
        decibel=True,
        doc='K_0 of the "elevation" form: K at the horizon',
    )
    rician_k_max_db: float = key(
        20.0,
        id_default=20.0,
        unit="dB",
        decibel=True,
        doc='K_90 of the "elevation" form: K straight below the UAV',
    )
    plos_a: float = key(
        9.61,
        id_default=9.61,
        gt=0,
        doc='a of P_LoS = 1/(1 + a exp(-b (theta - a))), theta in degrees (model "plos"; '
        "urban, Al-Hourani et al., IEEE WCL 2014)",
    )
    plos_b: float = key(
        0.16, id_default=0.16, gt=0, doc="b of P_LoS (urban, Al-Hourani et al. 2014)"
    )
    plos_eta_los_db: float = key(
        1.0,
        id_default=1.0,
        unit="dB",
        ge=0,
        doc="mean excess loss of a LoS link (urban, Al-Hourani et al. 2014)",
    )
    plos_eta_nlos_db: float = key(
        20.0,
        id_default=20.0,
        unit="dB",
        ge=0,
        doc="mean excess loss of an NLoS link (urban, Al-Hourani et al. 2014)",
    )
    design: str = key(
        "los",
        id_default="los",
        choices=CHANNEL_DESIGNS,
        doc='what every subproblem plans on: "los" the LoS rows (the paper), "mean" E[h h^H], '
        '"outage" the outage Grams (rates met with probability >= 1 - outage_eps)',
    )
    outage_eps: float = key(
        0.1,
        id_default=0.1,
        gt=0,
        le=0.5,
        doc='epsilon of the "outage" design: P[R_k < R_min] <= eps, P[C_e,k > R_max] <= eps',
    )
    outage_backoff: str = key(
        "users",
        id_default="users",
        choices=OUTAGE_BACKOFFS,
        doc='what the "outage" design backs off to its 0.7 eps quantile at the iterate: "users" '
        '(the eavesdroppers keep the restriction, a guarantee for any beams) or "all" (the '
        "eavesdroppers too: less conservative, no guarantee)",
    )
    draws: int = key(
        300,
        id_default=300,
        ge=1,
        doc='fading draws per slot of the Monte Carlo evaluation (not for "los"), seeded '
        "from the case's seed",
    )
    secrecy_target_bps_hz: float = key(
        0.5,
        id_default=0.5,
        unit="bps/Hz",
        ge=0,
        doc="secrecy outage: P[R^s_k < this] per user and slot (Monte Carlo)",
    )


@dataclass(frozen=True)
class User:
    """One ground user, a ``[[users]]`` table: a fixed position, or a region it is dropped in."""

    position_m: Vec2 | None = key(
        None,
        unit="m",
        magnitude=True,
        plausible=POSITION,
        doc="ground position (x, y); z = 0. Required unless a region is given "
        "(region_center_m with region_radius_m, or region_x_m with region_y_m)",
    )
    region_center_m: Vec2 | None = _region_center("user")
    region_radius_m: float | None = _region_radius("user")
    region_x_m: Vec2 | None = _region_side("x", "user")
    region_y_m: Vec2 | None = _region_side("y", "user")
    count: int = _region_count(
        "user", '; the sweep key "users.count" may raise it in the last [[users]] table'
    )


@dataclass(frozen=True)
class Eavesdropper:
    """The eavesdropper, the ``[eavesdropper]`` table: one, known exactly (the paper).

    ``[[eavesdroppers]]`` tables (:class:`EavesdropperRegion`) replace it with
    several, each with an error disc.
    """

    position_m: Vec2 = key(
        (1500.0, 250.0),
        unit="m",
        magnitude=True,
        plausible=POSITION,
        doc="ground position (x, y); z = 0",
    )


@dataclass(frozen=True)
class EavesdropperRegion:
    """One eavesdropper of a ``[[eavesdroppers]]`` table: an estimate and a disc it lies in."""

    position_m: Vec2 | None = key(
        None,
        unit="m",
        magnitude=True,
        plausible=POSITION,
        doc="the estimated ground position (x, y), centre of the error disc; z = 0. Required "
        "unless a region is given, in which each case's seed drops the estimate",
    )
    error_radius_m: float = key(
        0.0,
        unit="m",
        ge=0,
        magnitude=True,
        doc="radius of the disc around the estimate in which the eavesdropper lies",
    )
    true_position_m: Vec2 | None = key(
        None,
        unit="m",
        magnitude=True,
        plausible=POSITION,
        doc="where it really is, inside the disc; omitted: drawn uniformly "
        "in the disc from the case's seed",
    )
    region_center_m: Vec2 | None = _region_center("eavesdropper's estimate")
    region_radius_m: float | None = _region_radius("eavesdropper's estimate")
    region_x_m: Vec2 | None = _region_side("x", "eavesdropper's estimate")
    region_y_m: Vec2 | None = _region_side("y", "eavesdropper's estimate")
    count: int = _region_count("eavesdropper")


@dataclass(frozen=True)
class Robust:
    """What the design protects against when eavesdroppers' positions are uncertain."""

    design: str = key(
        "auto",
        choices=DESIGNS,
        doc='"nominal" plans against the estimates, "robust" against every protected point '
        'of every disc; "auto": robust when any error radius > 0',
    )
    samples: int = key(
        17,
        ge=1,
        doc="fixed protected points per disc of the robust design: its centre and "
        "samples - 1 equally spaced on its rim (9 more per disc follow the UAV: "
        "docs/uncertainty.md)",
    )


@dataclass(frozen=True)
class Weights:
    """Weights of the objective J (eq. 19); every term is normalised."""

    distance: float = key(5.0, ge=0, doc="varpi_1, weight of the distance to the goal")
    flight_power: float = key(
        0.1, ge=0, doc="varpi_2, weight of the propulsion power (per hover power)"
    )
    secrecy: float = key(0.01, ge=0, doc="varpi_3, weight of the sum secrecy rate")
    secrecy_path_share: float = key(
        1.0,
        ge=0,
        id_default=1.0,
        doc="share of varpi_3 that P4 (the path) sees; P5.2/P6.1 see all of it. 1 is the paper; "
        "0 flies the speed-first path with the secrecy-first beams and AN",
    )
    transmit_power: float = key(
        0.05, ge=0, doc="varpi_4, weight of the transmit power (0 is the paper)"
    )
    distance_form: str = key(
        "linear",
        choices=DISTANCE_FORMS,
        doc='distance term: "linear" |q - q_B| or "squared" |q - q_B|^2 (the paper)',
    )


@dataclass(frozen=True)
class MPC:
    """The receding horizon and the alternating optimisation (Algorithm 1)."""

    horizon: int = key(5, ge=1, doc="N_p, the horizon has N_p + 1 slots")
    inner_iterations: int = key(3, ge=1, doc="tau, rounds of P4 -> P5.2 -> P6.1 per slot")
    goal_tolerance_m: float = key(
        50.0, unit="m", gt=0, doc="eps, the flight ends once within this of q_B"
    )
    max_slots: int = key(80, ge=1, doc="the flight stops after this many slots, arrived or not")
    rank1_penalty: float = key(
        0.01, ge=0, doc="delta, weight of the rank-one penalty of P5.2/P6.1 (eq. 54-56, 69)"
    )
    slack_penalty: float = key(
        10.0, ge=0, doc="price per bps/Hz of violating a rate constraint (elastic constraints)"
    )
    p4_slack_scale: float = key(
        0.1,
        ge=0,
        doc="P4 prices its rate slacks at slack_penalty times this "
        "(1 is the paper; P5.2, P6.1 and Phi keep slack_penalty)",
    )
    power_bound: str = key(
        "slack",
        choices=POWER_BOUNDS,
        doc='P4\'s bound of the induced power: "slack" (slack variable y, valid at every '
        'velocity) or "tangent" (tangent of g(v_h), Lemma 1)',
    )
    disturbance_estimate: str = key(
        "kalman",
        choices=DISTURBANCE_ESTIMATES,
        id_default="none",
        doc="online MPC's estimate d_hat of the disturbance, from the measured residual "
        'q(i+1) - q(i) - v(i) t_c, predicted as q + v t_c + d_hat in P4: "none" (the paper), '
        '"observer" (first-order, gain observer_gain) or "kalman" (random walk plus noise)',
    )
    observer_gain: float = key(
        0.5,
        gt=0,
        le=1,
        doc='gain g of the observer: d_hat <- d_hat + g (residual - d_hat) (disturbance_estimate "observer")',
    )
    kalman_walk_m: float = key(
        2.0,
        unit="m",
        ge=0,
        doc="standard deviation of the disturbance's random walk from one slot to the next "
        '(process noise of disturbance_estimate "kalman")',
    )
    kalman_noise_m: float = key(
        10.0,
        unit="m",
        gt=0,
        doc="standard deviation of the part of d(i) that does not persist to the next slot "
        '(measurement noise of disturbance_estimate "kalman")',
    )
    kalman_prior_m: float = key(
        100.0,
        unit="m",
        gt=0,
        doc='standard deviation of the estimate before the first measurement (disturbance_estimate "kalman")',
    )
    distance_growth: float = key(
        1.5,
        ge=1,
        id_default=1.0,
        doc="P4's distance weight is multiplied by this for every slot that ends no closer to "
        "q_B than the flight came before (1: the paper; docs/decisions.md, arrival priority)",
    )


@dataclass(frozen=True)
class BCD:
    """The one-shot BCD benchmark."""

    slots: int = key(40, ge=1, doc="length of the BCD plan, in slots")


@dataclass(frozen=True)
class Solver:
    """How the convex subproblems are solved."""

    reuse: bool = key(
        True, doc="compile each problem once and re-solve it; false rebuilds every solve"
    )
    method: str = key(
        "sdp",
        choices=SOLVER_METHODS,
        doc='P5/P6 as the paper\'s SDPs ("sdp") or over the vectors directly ("vector")',
    )


@dataclass(frozen=True)
class Disturbance:
    """The disturbance d(i) added to every slot's motion, q(i+1) = q(i) + v(i) t_c + d(i) (eq. 2)."""

    model: str = key(
        "none",
        choices=DISTURBANCE_MODELS,
        doc='"none", "gaussian" (zero mean), "wind" (a drift plus gaussian noise) or "gusts" '
        "(the wind's drift, a time-correlated gust and gaussian noise)",
    )
    std_m: float = key(
        0.0, unit="m", ge=0, magnitude=True, doc="per-axis standard deviation of d(i)"
    )
    wind_mps: Vec3 = key(
        (0.0, 0.0, 0.0),
        unit="m/s",
        magnitude=True,
        doc='mean drift velocity (models "wind" and "gusts")',
    )
    gust_std_mps: float = key(
        1.5,
        unit="m/s",
        ge=0,
        magnitude=True,
        doc='intensity sigma of the gust velocity, per axis (model "gusts": first-order '
        "Gauss-Markov, Dryden-like; docs/model.md)",
    )
    gust_time_s: float = key(
        30.0,
        unit="s",
        gt=0,
        magnitude=True,
        doc='correlation time T of the gust velocity (model "gusts"; Dryden: scale length / airspeed)',
    )
    forecast: str = key(
        "none",
        choices=FORECASTS,
        doc='what offline MPC knows of the disturbance: "none", its "mean", or the "exact" draws',
    )


DEFAULT_USERS: tuple[User, ...] = (
    User((600.0, 300.0)),
    User((1200.0, -300.0)),
    User((1800.0, 300.0)),
    User((2400.0, -300.0)),
)


@dataclass(frozen=True)
class Scenario:
    """A fully resolved scenario: one sweep point, all methods and seeds."""

    name: str = key("scenario", doc="names the results folder, results/<name>/")
    figure: str | None = key(
        None,
        choices=FIGURES,
        doc="which of the paper's figures `uavsec plot` draws from these results",
    )
    methods: tuple[str, ...] = key(
        ("online_mpc",), choices=METHODS, doc="the methods to run, each its own case"
    )
    seeds: tuple[int, ...] = key((0,), doc="one case per seed; a seed draws the disturbance")
    uav: UAV = field(default_factory=UAV)
    limits: Limits = field(default_factory=Limits)
    channel: Channel = field(default_factory=Channel)
    users: tuple[User, ...] = key(DEFAULT_USERS, doc="the ground users, one [[users]] table each")
    eavesdropper: Eavesdropper = field(default_factory=Eavesdropper)
    eavesdroppers: tuple[EavesdropperRegion, ...] = key(
        (),
        doc="the eavesdroppers, one [[eavesdroppers]] table each; without any, [eavesdropper] "
        "is the only one (error radius 0)",
    )
    robust: Robust = field(default_factory=Robust)
    weights: Weights = field(default_factory=Weights)
    mpc: MPC = field(default_factory=MPC)
    bcd: BCD = field(default_factory=BCD)
    solver: Solver = field(default_factory=Solver)
    disturbance: Disturbance = field(default_factory=Disturbance)
    sweep: tuple[tuple[str, tuple], ...] = key(
        (),
        doc='"table.key" = [values, ...]: every combination of the listed values is a sweep point',
    )


@dataclass(frozen=True)
class Case:
    """One run: a sweep point of a scenario, one method, one seed."""

    case_id: str  # short stable hash of the resolved parameters
    scenario: Scenario  # sweep already applied (sweep == ())
    method: str
    seed: int
    swept: tuple[tuple[str, object], ...] = ()  # (("mpc.horizon", 5), ...)


def eavesdropper_regions(scenario: Scenario) -> tuple[EavesdropperRegion, ...]:
    """The eavesdroppers of a scenario: its ``[[eavesdroppers]]``, else ``[eavesdropper]`` with radius 0."""
    if scenario.eavesdroppers:
        return scenario.eavesdroppers
    return (EavesdropperRegion(scenario.eavesdropper.position_m),)


def robust_design(scenario: Scenario) -> bool:
    """Whether the design protects every sampled point of each disc ("robust") or the estimates only."""
    design = scenario.robust.design
    if design == "auto":
        return any(r.error_radius_m > 0 for r in eavesdropper_regions(scenario))
    return design == "robust"
