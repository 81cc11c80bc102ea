"""Scenario schema: frozen dataclasses, one per TOML table (SPEC §9).

Every field has a default. Table I of the paper gives the defaults wherever it
has a value; the rest are the starting points named in SPEC §9. Units are SI
unless the key name says otherwise (``*_db``, ``*_dbm``).

This module only *describes* the scenario. Loading, validation, sweep
expansion and TOML output live in :mod:`uavsec_cli.scenario.loader`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

Vec3 = tuple[float, float, float]
Vec2 = tuple[float, float]

METHODS = ("online_mpc", "offline_mpc", "bcd")
DISTANCE_FORMS = ("linear", "squared")
DISTURBANCE_MODELS = ("none", "gaussian", "wind")
FORECASTS = ("none", "mean", "exact")
SOLVER_METHODS = ("sdp", "vector")


@dataclass(frozen=True)
class UAV:
    """The aircraft and its antenna array (SPEC §2–4)."""

    start_m: Vec3 = (0.0, 0.0, 700.0)  # q_A [m]
    goal_m: Vec3 = (3000.0, 0.0, 700.0)  # q_B [m]
    antennas: int = 4  # N, ULA elements
    spacing_wavelengths: float = 0.5  # element spacing [wavelengths]
    array_axis: Vec3 = (1.0, 0.0, 0.0)  # unit vector along the array
    initial_velocity_mps: Vec3 = (0.0, 0.0, 0.0)  # v(-1) [m/s]
    weight_n: float = 39.2  # W [N]  (Table I "39.2 kg", read as newtons, SPEC §3)
    air_density: float = 1.225  # rho [kg/m^3], Table I
    rotor_area_m2: float = 1.0  # S [m^2], Table I
    profile_drag: float = 0.08  # zeta, Table I


@dataclass(frozen=True)
class Limits:
    """Motion, power and rate limits (eq. 19b–19h, SPEC §2, §6)."""

    slot_s: float = 10.0  # t_c [s], Table I
    v_max_mps: float = 120.0  # V_max [m/s], Table I
    u_max_mps: float = 30.0  # U_max [m/s], Table I
    a_max_mps2: float = 8.0  # a_max [m/s^2], Table I
    z_min_m: float = 500.0  # Z_min [m], Table I
    z_max_m: float = 900.0  # Z_max [m], Table I
    p_max_w: float = 3000.0  # P_max, flight + transmit [W]
    p_tx_max_w: float = 5.0  # transmit budget, beams + AN [W]
    r_min_bps_hz: float = 0.5  # R_min, per user
    r_max_bps_hz: float = 1.0  # R_max, eavesdropper rate per beam
    an_power_min_w: float = 0.0  # AN intensity floor, Tr M >= this [W]


@dataclass(frozen=True)
class Channel:
    """Large-scale channel model (eq. 8–11, SPEC §4)."""

    g0_db: float = -60.0  # reference gain at 1 m [dB]
    alpha_user: float = 2.3  # alpha_1, Table I
    alpha_eve: float = 2.5  # alpha_2, Table I
    noise_dbm: float = -110.0  # user noise power [dBm]
    eve_noise_dbm: float = -110.0  # eavesdropper noise power [dBm]


@dataclass(frozen=True)
class User:
    position_m: Vec2  # ground position (x, y) [m], z = 0


@dataclass(frozen=True)
class Eavesdropper:
    position_m: Vec2 = (1500.0, 250.0)  # ground position (x, y) [m]


@dataclass(frozen=True)
class Weights:
    """Objective weights of J (SPEC §6); the terms are normalised."""

    distance: float = 5.0  # varpi_1
    flight_power: float = 0.1  # varpi_2
    secrecy: float = 0.01  # varpi_3
    transmit_power: float = 0.05  # varpi_4 (extension; 0 is the paper)
    distance_form: str = "linear"  # "linear" | "squared" (eq. 19)


@dataclass(frozen=True)
class MPC:
    horizon: int = 5  # N_p
    inner_iterations: int = 3  # tau
    goal_tolerance_m: float = 50.0  # eps of Algorithm 1 [m]
    max_slots: int = 80
    rank1_penalty: float = 0.01  # delta, eq. 53-55
    slack_penalty: float = 10.0  # elastic rate constraints (SPEC §6)


@dataclass(frozen=True)
class BCD:
    slots: int = 40  # length of the one-shot BCD plan


@dataclass(frozen=True)
class Solver:
    reuse: bool = True  # compile once (DPP) and re-solve; False rebuilds each solve
    method: str = "sdp"  # "sdp" (paper P5.2/P6.1) | "vector"


@dataclass(frozen=True)
class Disturbance:
    model: str = "none"  # "none" | "gaussian" | "wind"
    std_m: float = 0.0  # per-axis std of d(i) [m]
    wind_mps: Vec3 = (0.0, 0.0, 0.0)  # mean drift velocity [m/s] (model "wind")
    forecast: str = "none"  # offline_mpc's forecast: "none" | "mean" | "exact"


DEFAULT_USERS: tuple[User, ...] = (
    User((600.0, 300.0)),
    User((1200.0, -300.0)),
    User((1800.0, 300.0)),
    User((2400.0, -300.0)),
)


@dataclass(frozen=True)
class Scenario:
    """A fully resolved scenario: one sweep point, all methods and seeds."""

    name: str = "scenario"
    figure: str | None = None
    methods: tuple[str, ...] = ("online_mpc",)
    seeds: tuple[int, ...] = (0,)
    uav: UAV = field(default_factory=UAV)
    limits: Limits = field(default_factory=Limits)
    channel: Channel = field(default_factory=Channel)
    users: tuple[User, ...] = DEFAULT_USERS
    eavesdropper: Eavesdropper = field(default_factory=Eavesdropper)
    weights: Weights = field(default_factory=Weights)
    mpc: MPC = field(default_factory=MPC)
    bcd: BCD = field(default_factory=BCD)
    solver: Solver = field(default_factory=Solver)
    disturbance: Disturbance = field(default_factory=Disturbance)
    sweep: tuple[tuple[str, tuple], ...] = ()  # (("mpc.horizon", (1, 3, 5)), ...)


@dataclass(frozen=True)
class Case:
    """One run: a sweep point of a scenario, one method, one seed."""

    case_id: str  # short stable hash of the resolved parameters
    scenario: Scenario  # sweep already applied (sweep == ())
    method: str
    seed: int
    swept: tuple[tuple[str, object], ...] = ()  # (("mpc.horizon", 5), ...)
