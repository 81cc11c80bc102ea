"""Property and hand-example tests of the pure-numpy physical model (docs/model.md, section 1)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavsec_cli.model.channel import (
    ChannelParams,
    channel_rows,
    gram,
    noise_power_w,
    path_gain,
    steering_rows,
)
from uavsec_cli.model.motion import MotionLimits, motion_violation, propagate
from uavsec_cli.model.power import (
    PropulsionParams,
    _g,
    g_tangent_at,
    hover_power,
    power_upper_bound,
    propulsion_power,
)
from uavsec_cli.model.rates import rates_matrices, rates_vectors, received_power

TABLE_I = PropulsionParams(
    weight_n=39.2, air_density=1.225, rotor_area_m2=1.0, profile_drag=0.08, descent_power="signed"
)

# ---------------------------------------------------------------- power (eq. 7, Lemma 1)


def test_hover_power_table_one():
    assert TABLE_I.hover_speed == pytest.approx(4.0, abs=1e-12)
    assert hover_power(TABLE_I) == pytest.approx(156.8, abs=1e-9)
    # P(0) = W V_h in closed form
    assert hover_power(TABLE_I) == pytest.approx(39.2 * 4.0, rel=1e-12)


def test_hover_induced_power_zeng_xu_zhang_2019():
    """Zeng, Xu, Zhang (2019): W = 20 N, rho = 1.225, S = 0.503 m^2 -> P_i = 80.57 W."""
    params = PropulsionParams(
        weight_n=20.0,
        air_density=1.225,
        rotor_area_m2=0.503,
        profile_drag=0.0,
        descent_power="signed",
    )
    assert hover_power(params) == pytest.approx(80.57, abs=0.01)
    assert params.hover_speed == pytest.approx(4.03, abs=0.01)


def test_power_hand_example_level_flight():
    """P at v = (3, 4, 0) (|v_h| = 5) from eq. 7 written out by hand."""
    W, rho, S, zeta = 39.2, 1.225, 1.0, 0.08
    Vh = 4.0
    induced = W**2 / (np.sqrt(2) * rho * S) * (25.0 + np.sqrt(625.0 + 4 * Vh**4)) ** -0.5
    drag = zeta * rho * S / 8.0 * 125.0
    assert propulsion_power(np.array([3.0, 4.0, 0.0]), TABLE_I) == pytest.approx(
        induced + drag, rel=1e-12
    )
    # climbing adds W v_z, descending subtracts it (can go negative: the paper's model)
    assert propulsion_power(np.array([3.0, 4.0, 2.0]), TABLE_I) == pytest.approx(
        induced + drag + 2 * W, rel=1e-12
    )
    assert propulsion_power(np.array([0.0, 0.0, -30.0]), TABLE_I) < 0.0


speed_h = st.floats(-120.0, 120.0, allow_nan=False)
speed_z = st.floats(-30.0, 30.0, allow_nan=False)
velocity = (
    st.tuples(speed_h, speed_h, speed_z)
    .map(np.array)
    .filter(lambda v: np.hypot(v[0], v[1]) <= 120.0)
)
params_st = st.builds(
    PropulsionParams,
    weight_n=st.floats(5.0, 100.0),
    air_density=st.floats(0.9, 1.3),
    rotor_area_m2=st.floats(0.2, 2.0),
    profile_drag=st.floats(0.0, 0.2),
    descent_power=st.just("signed"),
)


@settings(max_examples=300, deadline=None)
@given(v=velocity, v_n=velocity, params=st.one_of(st.just(TABLE_I), params_st))
def test_power_upper_bound_holds(v, v_n, params):
    ub = float(power_upper_bound(v, v_n, params))
    p = float(propulsion_power(v, params))
    assert ub >= p - 1e-9 * max(1.0, abs(p))


@settings(max_examples=200, deadline=None)
@given(v_n=velocity, params=st.one_of(st.just(TABLE_I), params_st))
def test_power_upper_bound_tight_at_expansion_point(v_n, params):
    assert float(power_upper_bound(v_n, v_n, params)) == pytest.approx(
        float(propulsion_power(v_n, params)), rel=1e-10, abs=1e-9
    )


def test_power_upper_bound_vectorised():
    rng = np.random.default_rng(0)
    v = rng.uniform(-50, 50, (20, 3))
    v_n = rng.uniform(-50, 50, (20, 3))
    ub = power_upper_bound(v, v_n, TABLE_I)
    assert ub.shape == (20,)
    assert np.all(ub >= propulsion_power(v, TABLE_I) - 1e-9)
    np.testing.assert_allclose(
        power_upper_bound(v_n, v_n, TABLE_I), propulsion_power(v_n, TABLE_I), rtol=1e-12
    )


vh = st.tuples(speed_h, speed_h).map(np.array)


@settings(max_examples=300, deadline=None)
@given(a=vh, b=vh, t=st.floats(0.0, 1.0), Vh=st.floats(0.5, 10.0))
def test_g_convex_and_tangent_below(a, b, t, Vh):
    def g(x):
        return float(_g(np.sum(np.asarray(x) ** 2), Vh))

    # midpoint (Jensen) convexity
    mid = t * a + (1 - t) * b
    assert g(mid) <= t * g(a) + (1 - t) * g(b) + 1e-9 * max(1.0, g(a), g(b))
    # tangent at b lies below g at a
    g_b, grad_b = g_tangent_at(b, Vh)
    assert float(g_b) == pytest.approx(g(b), rel=1e-12)
    assert float(g_b + grad_b @ (a - b)) <= g(a) + 1e-9 * max(1.0, g(a))


@settings(max_examples=100, deadline=None)
@given(b=vh, Vh=st.floats(0.5, 10.0), seed=st.integers(0, 2**31))
def test_g_gradient_matches_finite_difference(b, Vh, seed):
    _, grad = g_tangent_at(b, Vh)
    eps = 1e-5 * max(1.0, np.linalg.norm(b))
    fd = np.array(
        [
            (_g(np.sum((b + eps * e) ** 2), Vh) - _g(np.sum((b - eps * e) ** 2), Vh)) / (2 * eps)
            for e in np.eye(2)
        ]
    )
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-6 * max(1.0, np.abs(fd).max()))


# ---------------------------------------------------------------- channel (eq. 8-11)

pos_q = st.tuples(st.floats(-3000, 3000), st.floats(-3000, 3000), st.floats(100, 1000)).map(
    np.array
)
pos_p = st.tuples(st.floats(-3000, 3000), st.floats(-3000, 3000)).map(np.array)


@settings(max_examples=200, deadline=None)
@given(
    q=pos_q,
    p=pos_p,
    N=st.integers(1, 8),
    alpha=st.floats(2.0, 4.0),
    g0_db=st.floats(-80, -30),
    s=st.floats(0.1, 1.0),
)
def test_channel_gain_and_unit_modulus(q, p, N, alpha, g0_db, s):
    params = ChannelParams(
        antennas=N, spacing_wavelengths=s, array_axis=(1.0, 0.0, 0.0), g0_db=g0_db
    )
    d = np.linalg.norm(np.array([p[0], p[1], 0.0]) - q)
    row = channel_rows(q, p, alpha, params)
    assert row.shape == (N,)
    g0 = 10 ** (g0_db / 10)
    assert np.sum(np.abs(row) ** 2) == pytest.approx(N * g0 * d ** (-alpha), rel=1e-10)
    np.testing.assert_allclose(np.abs(steering_rows(q, p, params)), 1.0, rtol=1e-12)
    assert float(path_gain(q, p, alpha, params)) == pytest.approx(g0 * d ** (-alpha), rel=1e-10)
    # gram: |h^H w|^2 = Tr(H w w^H)
    w = np.arange(1, N + 1) * (1 + 0.5j)
    H = gram(row)
    assert np.abs(row @ w) ** 2 == pytest.approx(
        np.real(np.trace(H @ np.outer(w, np.conj(w)))), rel=1e-10
    )


def test_steering_sign_convention_hand_example():
    """Array along x, node at +x of the UAV: sin(theta) = 400/500 = 0.8 > 0 (docs/model.md, "Channels")."""
    params = ChannelParams(
        antennas=4, spacing_wavelengths=0.5, array_axis=(1.0, 0.0, 0.0), g0_db=-60.0
    )
    q = np.array([0.0, 0.0, 300.0])
    p = np.array([400.0, 0.0])
    a = steering_rows(q, p, params)
    # element n = exp(-j 2 pi s n sin(theta)) = exp(-j 0.8 pi n)
    assert a[0] == pytest.approx(1.0 + 0.0j, abs=1e-12)
    assert a[1] == pytest.approx(-0.8090169943749475 - 0.5877852522924731j, abs=1e-12)
    assert a[2] == pytest.approx(np.exp(-1.6j * np.pi), abs=1e-12)
    # a node at -x flips the sign of sin(theta): the conjugate
    b = steering_rows(q, np.array([-400.0, 0.0]), params)
    assert b[1] == pytest.approx(-0.8090169943749475 + 0.5877852522924731j, abs=1e-12)
    # the amplitude: sqrt(g0 d^-alpha) with d = 500 m, alpha = 2
    row = channel_rows(q, p, 2.0, params)
    assert row[1] == pytest.approx(
        np.sqrt(1e-6 / 500.0**2) * (-0.8090169943749475 - 0.5877852522924731j), rel=1e-12
    )
    # a node broadside to the array (along y) has sin(theta) = 0: all ones
    np.testing.assert_allclose(
        steering_rows(q, np.array([0.0, 400.0]), params), np.ones(4), atol=1e-12
    )


def test_steering_array_axis_y():
    params = ChannelParams(
        antennas=3, spacing_wavelengths=0.5, array_axis=(0.0, 1.0, 0.0), g0_db=-60.0
    )
    a = steering_rows(np.array([0.0, 0.0, 300.0]), np.array([0.0, 400.0]), params)
    assert a[1] == pytest.approx(np.exp(-1j * np.pi * 0.8), abs=1e-12)


def test_noise_power():
    assert noise_power_w(-110.0) == pytest.approx(1e-14, rel=1e-12)
    assert noise_power_w(30.0) == pytest.approx(1.0, rel=1e-12)


# ---------------------------------------------------------------- rates (eq. 16-18)

# Two users, N = 2, explicit rows h_k^H, g^H and vectors.
H1 = np.array([1.0, 1.0])  # h_1^H
H2 = np.array([1.0, -1.0j])  # h_2^H
G = np.array([0.5, 1.0j])  # g_e^H
W1 = np.array([2.0, 0.0])
W2 = np.array([0.5, 0.5j])
MV = np.array([0.5, -0.5])
SIGMA2, SIGMA_E2 = 1.0, 0.5


def test_two_user_rates_by_hand():
    # received powers |row @ x|^2, written out:
    # h1.w1 = 2           -> 4      h1.w2 = 0.5+0.5j -> 0.5    h1.m = 0         -> 0
    # h2.w1 = 2           -> 4      h2.w2 = 0.5+0.5  -> 1      h2.m = 0.5+0.5j  -> 0.5
    # g.w1  = 1           -> 1      g.w2  = 0.25-0.5 -> 0.0625 g.m  = 0.25-0.5j -> 0.3125
    R1 = np.log2(1 + 4 / (0.5 + 0.0 + 1.0))  # log2(11/3)
    R2 = np.log2(1 + 1 / (4 + 0.5 + 1.0))  # log2(13/11)
    C1 = np.log2(1 + 1 / (0.3125 + 0.5))  # log2(29/13)
    C2 = np.log2(1 + 0.0625 / (0.3125 + 0.5))  # log2(14/13)
    assert R1 == pytest.approx(np.log2(11 / 3)) and C2 == pytest.approx(np.log2(14 / 13))
    rows = np.vstack([H1, H2])
    w = np.vstack([W1, W2])
    R, C, Rs = rates_vectors(rows, G, w, MV, SIGMA2, SIGMA_E2)
    np.testing.assert_allclose(R, [R1, R2], rtol=1e-12)
    np.testing.assert_allclose(C, [C1, C2], rtol=1e-12)
    np.testing.assert_allclose(Rs, [R1 - C1, R2 - C2], rtol=1e-12)
    # the lifted form with W_k = w_k w_k^H, M = m m^H agrees
    Wl = np.stack([np.outer(x, np.conj(x)) for x in w])
    Ml = np.outer(MV, np.conj(MV))
    R_m, C_m, Rs_m = rates_matrices(rows, G, Wl, Ml, SIGMA2, SIGMA_E2)
    np.testing.assert_allclose(R_m, R, rtol=1e-12)
    np.testing.assert_allclose(C_m, C, rtol=1e-12)
    np.testing.assert_allclose(Rs_m, Rs, rtol=1e-12)
    # received_power on the same data
    assert float(received_power(H2, Ml)) == pytest.approx(0.5)
    assert float(received_power(G, Wl[1])) == pytest.approx(0.0625)


def test_secrecy_is_positive_part():
    """Eavesdropper with user 2's channel: both secrecy rates clip to 0."""
    rows = np.vstack([H1, H2])
    w = np.vstack([W1, W2])
    R, C, Rs = rates_vectors(rows, H2, w, MV, SIGMA2, SIGMA_E2)
    # g = h2: g.w1 -> 4, g.w2 -> 1, g.m -> 0.5
    np.testing.assert_allclose(
        C, [np.log2(1 + 4 / (0.5 + 0.5)), np.log2(1 + 1 / (0.5 + 0.5))], rtol=1e-12
    )
    assert np.all(R < C)
    np.testing.assert_array_equal(Rs, [0.0, 0.0])


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**31), K=st.integers(1, 4), N=st.integers(1, 5))
def test_rates_vectors_match_matrices_random(seed, K, N):
    rng = np.random.default_rng(seed)
    cplx = lambda *s: rng.normal(size=s) + 1j * rng.normal(size=s)  # noqa: E731
    rows, g, w, m = cplx(K, N), cplx(N), cplx(K, N), cplx(N)
    s2, se2 = rng.uniform(0.1, 2), rng.uniform(0.1, 2)
    Rv, Cv, Sv = rates_vectors(rows, g, w, m, s2, se2)
    Wl = np.einsum("ka,kb->kab", w, np.conj(w))
    Rm, Cm, Sm = rates_matrices(rows, g, Wl, np.outer(m, np.conj(m)), s2, se2)
    np.testing.assert_allclose(Rv, Rm, rtol=1e-10)
    np.testing.assert_allclose(Cv, Cm, rtol=1e-10)
    np.testing.assert_allclose(Sv, np.maximum(0.0, Rv - Cv), rtol=1e-12)
    # direct SINR loop
    for k in range(K):
        p = np.abs(rows[k] @ w.T) ** 2
        R = np.log2(1 + p[k] / (p.sum() - p[k] + abs(rows[k] @ m) ** 2 + s2))
        C = np.log2(1 + abs(g @ w[k]) ** 2 / (abs(g @ m) ** 2 + se2))
        assert Rv[k] == pytest.approx(R, rel=1e-10)
        assert Cv[k] == pytest.approx(C, rel=1e-10)


# ---------------------------------------------------------------- motion (eq. 2-6)


def test_propagate_hand_example():
    q0 = np.array([0.0, 0.0, 500.0])
    v = np.array([[10.0, 0.0, 0.0], [0.0, 5.0, 1.0]])
    q = propagate(q0, v, 2.0)
    np.testing.assert_allclose(q, [[0, 0, 500], [20, 0, 500], [20, 10, 502]])
    d = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    q = propagate(q0, v, 2.0, d)
    np.testing.assert_allclose(q, [[0, 0, 500], [21, 0, 500], [21, 10, 501]])


def test_motion_violation_hand_example():
    lim = MotionLimits(
        slot_s=2.0, v_max_mps=10.0, u_max_mps=1.0, a_max_mps2=2.0, z_min_m=500.0, z_max_m=900.0
    )
    v_prev = np.array([10.0, 0.0, 0.0])
    # slot 0: speed 12 (+2), |vz| 0, |dv| = 2 <= 4      -> 2
    # slot 1: speed 12 (+2), |vz| 9 (+8), |dv| = 9 (+5)  -> 8
    v = np.array([[12.0, 0.0, 0.0], [12.0, 0.0, -9.0]])
    np.testing.assert_allclose(motion_violation(v, v_prev, lim), [2.0, 8.0])
    # altitude band: 490 (10 below), 920 (20 above)
    pos = np.array([[0.0, 0.0, 490.0], [0.0, 0.0, 920.0]])
    np.testing.assert_allclose(motion_violation(v, v_prev, lim, pos), [10.0, 20.0])
    # the acceleration against v_prev: from rest to 6 m/s in one 2 s slot at 2 m/s^2 -> 2 over
    np.testing.assert_allclose(
        motion_violation(np.array([[6.0, 0.0, 0.0]]), np.zeros(3), lim), [2.0]
    )
    # all limits hold
    ok = np.array([[8.0, 0.0, 0.5], [8.0, 3.0, -0.5]])
    np.testing.assert_array_equal(
        motion_violation(
            ok, np.array([6.0, 0.0, 0.0]), lim, np.array([[0, 0, 600.0], [0, 0, 700.0]])
        ),
        [0.0, 0.0],
    )


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31), H=st.integers(1, 4), K=st.integers(1, 3), N=st.integers(1, 4))
def test_rates_matrices_on_a_stack_of_slots_equal_slot_by_slot(seed, H, K, N):
    """rates_matrices takes leading slot axes (the objective evaluates a whole horizon at once)."""
    rng = np.random.default_rng(seed)
    cplx = lambda *s: rng.normal(size=s) + 1j * rng.normal(size=s)  # noqa: E731
    rows, g = cplx(H, K, N), cplx(H, N)
    A, B = cplx(H, K, N, 2), cplx(H, N, 2)  # rank-two lifted matrices
    W = np.einsum("jkar,jkbr->jkab", A, np.conj(A))
    M = np.einsum("jar,jbr->jab", B, np.conj(B))
    stacked = rates_matrices(rows, g, W, M, 0.7, 1.3)
    for j in range(H):
        single = rates_matrices(rows[j], g[j], W[j], M[j], 0.7, 1.3)
        for a, b in zip(stacked, single):
            assert a.shape[-1] == K
            np.testing.assert_allclose(a[j], b, rtol=1e-12, atol=1e-15)
