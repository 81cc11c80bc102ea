"""Fading channels (model/fading): the draws against their distributions, the Monte Carlo
evaluation against an independent loop, the Rician limit K -> infinity, the outage design's
bounds against their achieved outage, and the seeding."""

from __future__ import annotations

import numpy as np
import pytest

from uavsec_cli.model.channel import ChannelParams, channel_rows
from uavsec_cli.model.fading import (
    design_grams,
    design_rates,
    draw_slot,
    evaluate_slot,
    fading_rng,
    model_class,
    node_geometry,
)
from uavsec_cli.model.fading.evaluate import draw_rates, probability_error
from uavsec_cli.model.fading.los import LineOfSight
from uavsec_cli.model.fading.outage import backoff_eve_theta, backoff_user_theta
from uavsec_cli.model.fading.plos import ProbabilisticLoS, los_probability
from uavsec_cli.model.fading.rician import Rician, elevation_k
from uavsec_cli.model.rates import rates_vectors

CP = ChannelParams(antennas=4, spacing_wavelengths=0.5, array_axis=(1.0, 0.0, 0.0), g0_db=-60.0)
USERS = np.array([[0.0, 0.0, 0.0], [300.0, 100.0, 0.0], [-200.0, 300.0, 0.0], [500.0, -100.0, 0.0]])
EVES = np.array([[150.0, -200.0, 0.0], [-350.0, -50.0, 0.0]])
SIGMA2 = 10.0 ** ((-110.0 - 30.0) / 10.0)
URBAN = ProbabilisticLoS(plos_a=9.61, plos_b=0.16, plos_eta_los_db=1.0, plos_eta_nlos_db=20.0)


def rician(k_user_db=6.0, k_eve_db=3.0, form="fixed", k_min_db=0.0, k_max_db=20.0) -> Rician:
    return Rician(k_user_db, k_eve_db, form, k_min_db, k_max_db)


def scene(q=(100.0, 50.0, 600.0)):
    """LoS rows and geometry of the users and eavesdroppers seen from q."""
    q = np.asarray(q, dtype=float)[None]
    return (
        channel_rows(q, USERS, 2.3, CP),
        node_geometry(q, USERS),
        channel_rows(q, EVES, 2.5, CP),
        node_geometry(q, EVES),
    )


def beams(user_rows, rng, power=0.5, spread=0.3):
    """Beams near maximum-ratio towards each user (w_k ~ conj(h_k)), plus a random part, and an AN vector."""
    mrt = np.conj(user_rows) / np.linalg.norm(user_rows, axis=-1, keepdims=True)
    noise = rng.standard_normal(mrt.shape) + 1j * rng.standard_normal(mrt.shape)
    w = mrt + spread * noise / np.linalg.norm(noise, axis=-1, keepdims=True)
    w = np.sqrt(power) * w / np.linalg.norm(w, axis=-1, keepdims=True)
    m = rng.standard_normal(4) + 1j * rng.standard_normal(4)
    return w, 0.3 * m / np.linalg.norm(m)


# --------------------------------------------------------------------------- the draws


@pytest.mark.parametrize("k_db", [0.0, 6.0, 12.0])
def test_rician_envelope_mean_power_and_k_factor(k_db):
    """E|h_n|^2 = beta and the moment estimator of K (Greenstein, Michelson and Erceg, IEEE Commun.
    Lett. 1999: gamma = Var G / E[G]^2, K = sqrt(1 - gamma) / (1 - sqrt(1 - gamma))) recover the model's."""
    rows, geom, _, _ = scene()
    model = rician(k_user_db=k_db)
    h = model.draw(rows, geom, "user", np.random.default_rng(3), 40_000)
    beta = np.mean(np.abs(rows) ** 2, axis=-1)
    for node in range(rows.shape[0]):
        g = np.abs(h[:, node, :].ravel()) ** 2 / beta[node]
        assert abs(g.mean() - 1.0) <= 4.0 * g.std() / np.sqrt(g.size)
        gamma = g.var() / g.mean() ** 2
        k_hat = np.sqrt(1.0 - gamma) / (1.0 - np.sqrt(1.0 - gamma))
        assert k_hat == pytest.approx(10.0 ** (k_db / 10.0), rel=0.05)


def test_rician_gain_along_a_beam_is_noncentral_chi_square():
    """2 (K+1) |h^H u|^2 / beta ~ chi'^2_2(2 K |a^H u|^2) for a unit beam u: a KS test against scipy."""
    stats = pytest.importorskip("scipy.stats")
    rows, geom, _, _ = scene()
    model = rician(k_user_db=6.0)
    k = 10.0**0.6
    u = np.conj(rows[1]) / np.linalg.norm(rows[1])
    u = (u + 0.4 * np.roll(u, 1)) / np.linalg.norm(u + 0.4 * np.roll(u, 1))
    h = model.draw(rows, geom, "user", np.random.default_rng(5), 20_000)[:, 1, :]
    beta = np.mean(np.abs(rows[1]) ** 2)
    x = 2.0 * (k + 1.0) * np.abs(h @ u) ** 2 / beta
    nc = 2.0 * k * np.abs(rows[1] @ u) ** 2 / beta
    assert stats.kstest(x, stats.ncx2(df=2, nc=nc).cdf).pvalue > 1e-3


def test_elevation_k_factor_meets_its_end_points_and_grows():
    theta = np.linspace(0.0, np.pi / 2, 50)
    k = elevation_k(theta, 0.0, 20.0)
    assert k[0] == pytest.approx(1.0) and k[-1] == pytest.approx(100.0)
    assert np.all(np.diff(k) > 0)
    model = rician(form="elevation")
    _, geom, _, _ = scene()
    # every node gets K(theta) of its own elevation, whatever its role
    assert np.allclose(model.k_factor(geom, "eve"), elevation_k(geom.elevation_rad, 0.0, 20.0))


def test_plos_los_fraction_matches_the_closed_form():
    """The fraction of LoS draws (rows exactly eta_LoS^-1/2 h_los) is P_LoS(theta) within 4 sigma."""
    rows, geom, _, _ = scene(q=(-100.0, 0.0, 120.0))  # low elevations: P_LoS well inside (0, 1)
    p = URBAN.p_los(geom)
    assert np.all((p > 0.05) & (p < 0.999)) and p.min() < 0.5
    d = 20_000
    h = URBAN.draw(rows, geom, "user", np.random.default_rng(11), d)
    los = np.all(np.isclose(h, np.sqrt(URBAN.los_factor) * rows[None], rtol=0, atol=0), axis=-1)
    frac = los.mean(axis=0)
    assert np.all(np.abs(frac - p) <= 4.0 * probability_error(p, d) + 1e-12)
    # NLoS draws carry eta_NLoS^-1 beta per antenna on average (Rayleigh)
    beta = np.mean(np.abs(rows) ** 2, axis=-1)
    j = int(np.argmin(p))
    nlos_power = (np.abs(h) ** 2).mean(axis=-1)[~los[:, j], j] / beta[j]
    assert nlos_power.mean() == pytest.approx(URBAN.nlos_factor, rel=0.05)


def test_plos_probability_is_al_hourani_urban():
    """P_LoS = 1 / (1 + a exp(-b (theta - a))): 1/(1+a) at theta = a, rising to 1."""
    assert los_probability(9.61, 9.61, 0.16) == pytest.approx(1.0 / 10.61)
    theta = np.linspace(0.0, 90.0, 91)
    p = los_probability(theta, 9.61, 0.16)
    assert np.all(np.diff(p) > 0) and p[-1] > 0.999


@pytest.mark.parametrize("model", [rician(), rician(form="elevation"), URBAN])
def test_mean_gram_is_the_mean_of_h_h_conjugate(model):
    rows, geom, _, _ = scene(q=(0.0, 0.0, 200.0))
    h = model.draw(rows, geom, "user", np.random.default_rng(2), 40_000)
    empirical = np.einsum("dni,dnj->nij", np.conj(h), h) / h.shape[0]
    exact = model.mean_gram(rows, geom, "user")
    err = np.linalg.norm(empirical - exact, axis=(1, 2)) / np.linalg.norm(exact, axis=(1, 2))
    assert np.all(err < 0.03)


def test_los_model_draws_are_the_los_rows_and_its_grams_today_s():
    rows, geom, _, _ = scene()
    h = LineOfSight().draw(rows, geom, "user", np.random.default_rng(0), 3)
    assert np.array_equal(h, np.broadcast_to(rows, h.shape))
    g = design_grams(LineOfSight(), "outage", rows, geom, rows, geom, 0.1, 1)
    assert np.array_equal(g.user_signal, np.conj(rows)[:, :, None] * rows[:, None, :])


# --------------------------------------------------------------------------- the evaluation


def reference_columns(hu, he, w, m, s2, se2, r_min, r_max, target):
    """An independent evaluation: a loop over draws and users with eq. 16-18 written out."""
    d, k = hu.shape[0], hu.shape[1]
    R, C = np.zeros((d, k)), np.zeros((d, k))
    for i in range(d):
        for u in range(k):
            amp = [np.sum(hu[i, u] * w[r]) for r in range(k)]
            sig = abs(amp[u]) ** 2
            intf = sum(abs(a) ** 2 for r, a in enumerate(amp) if r != u)
            intf += abs(np.sum(hu[i, u] * m)) ** 2 + s2
            R[i, u] = np.log2(1.0 + sig / intf)
            C[i, u] = max(
                np.log2(1.0 + abs(np.sum(g * w[u])) ** 2 / (abs(np.sum(g * m)) ** 2 + se2))
                for g in he[i]
            )
    Rs = np.maximum(0.0, R - C)
    return dict(
        ergodic_rate_bps_hz=R.mean(0),
        ergodic_eve_rate_bps_hz=C.mean(0),
        ergodic_secrecy_bps_hz=Rs.mean(0),
        secrecy_outage_prob=(Rs < target).mean(0),
        rate_outage_prob=(R < r_min).mean(0),
        eve_outage_prob=(C > r_max).mean(0),
    )


@pytest.mark.parametrize("model", [rician(), URBAN])
def test_ergodic_columns_match_an_independent_loop(model):
    ur, ug, er, eg = scene()
    w, m = beams(ur, np.random.default_rng(4))
    hu, he = draw_slot(model, ur, ug, er, eg, fading_rng(5, 2), 300)
    got = evaluate_slot(hu, he, w, m, SIGMA2, SIGMA2, 1.0, 1.0, 0.5)
    want = reference_columns(hu, he, w, m, SIGMA2, SIGMA2, 1.0, 1.0, 0.5)
    for name, value in want.items():
        assert np.allclose(getattr(got, name), value, rtol=1e-10, atol=1e-12), name
    assert got.draws == 300
    # the columns of one user, as a users row carries them
    assert got.user_columns(1)["rate_outage_prob"] == pytest.approx(want["rate_outage_prob"][1])


def test_rician_metrics_tend_to_the_los_ones():
    """As K grows the ergodic rates approach the LoS rates (eq. 16-18) and the outages their indicators."""
    ur, ug, er, eg = scene()
    w, m = beams(ur, np.random.default_rng(8))
    R0, C0, _ = rates_vectors(ur, er[0], w, m, SIGMA2, SIGMA2)
    C0 = np.maximum(C0, rates_vectors(ur, er[1], w, m, SIGMA2, SIGMA2)[1])
    r_min, r_max = 0.5 * R0.min(), 1.5 * C0.max()  # thresholds away from the LoS values
    gaps = []
    for k_db in (10.0, 30.0, 60.0):
        model = rician(k_user_db=k_db, k_eve_db=k_db)
        hu, he = draw_slot(model, ur, ug, er, eg, fading_rng(1, 0), 300)
        got = evaluate_slot(hu, he, w, m, SIGMA2, SIGMA2, r_min, r_max, 0.1)
        gaps.append(np.max(np.abs(got.ergodic_rate_bps_hz - R0)))
        if k_db == 60.0:
            assert np.allclose(got.ergodic_rate_bps_hz, R0, atol=1e-3)
            assert np.allclose(got.ergodic_eve_rate_bps_hz, C0, atol=1e-3)
            assert np.allclose(got.ergodic_secrecy_bps_hz, np.maximum(0.0, R0 - C0), atol=1e-3)
            assert np.array_equal(got.rate_outage_prob, (R0 < r_min).astype(float))
            assert np.array_equal(got.eve_outage_prob, (C0 > r_max).astype(float))
    assert gaps[0] > gaps[1] > gaps[2]


# --------------------------------------------------------------------------- the outage design

OUTAGE_MODELS = {
    "rician": rician(),
    "rician_low_k": rician(k_user_db=0.0, k_eve_db=0.0),
    "rician_elevation": rician(form="elevation"),
    "plos_low": URBAN,
}
OUTAGE_Q = {"plos_low": (0.0, 0.0, 250.0)}


@pytest.mark.parametrize("name", list(OUTAGE_MODELS))
@pytest.mark.parametrize("eps", [0.05, 0.2])
def test_single_bounds_hold_with_probability_one_minus_eps(name, eps):
    """P[|h^H w|^2 < w^H L w] <= eps and P[h^H Q h > Tr(U Q)] <= eps (+3 sigma) on random beams."""
    model = OUTAGE_MODELS[name]
    rows, geom, _, _ = scene(OUTAGE_Q.get(name, (100.0, 50.0, 600.0)))
    rng = np.random.default_rng(21)
    d = 20_000
    h = model.draw(rows, geom, "user", rng, d)
    sigma = 3.0 * np.sqrt(eps * (1 - eps) / d)
    for rank in (1, 3):
        low, up = model.outage_grams(rows, geom, "user", eps, rank)
        for _ in range(4):
            x = rng.standard_normal((rank, 4)) + 1j * rng.standard_normal((rank, 4))
            x[0] += 2.0 * np.conj(rows[0]) / np.linalg.norm(rows[0])  # partly along user 0
            for node in range(rows.shape[0]):
                got = np.sum(np.abs(h[:, node, :] @ x.T) ** 2, axis=-1)
                bound_up = np.real(np.einsum("ri,ij,rj->", np.conj(x), up[node], x))
                assert (
                    np.mean(got > bound_up * (1 + 1e-9)) <= eps + sigma
                )  # LoS draws meet it exactly
                if rank == 1:
                    bound_low = np.real(np.conj(x[0]) @ low[node] @ x[0])
                    assert np.mean(got < bound_low * (1 - 1e-9)) <= eps + sigma


@pytest.mark.parametrize("name", list(OUTAGE_MODELS))
def test_outage_design_rates_are_met_with_probability_one_minus_eps(name):
    """The rates the outage design believes (design_rates) are a lower bound of R_k and an upper
    bound of the worst eavesdropper's C_k, each failing with probability <= eps (+3 sigma)."""
    model = OUTAGE_MODELS[name]
    ur, ug, er, eg = scene(OUTAGE_Q.get(name, (100.0, 50.0, 600.0)))
    eps, d = 0.1, 20_000
    grams = design_grams(model, "outage", ur, ug, er, eg, eps, n_eves=2)
    rng = np.random.default_rng(31)
    sigma = 3.0 * np.sqrt(eps * (1 - eps) / d)
    for trial in range(3):
        w, m = beams(ur, rng, power=0.5, spread=0.2 * trial)
        R_d, C_d = design_rates(grams, w, m, SIGMA2, SIGMA2)
        hu, he = draw_slot(model, ur, ug, er, eg, rng, d)
        R, C = draw_rates(hu, he, w, m, SIGMA2, SIGMA2)
        assert np.all(np.mean(R < R_d - 1e-9, axis=0) <= eps + sigma)
        assert np.all(np.mean(C > C_d.max(axis=0) + 1e-9, axis=0) <= eps + sigma)


@pytest.mark.parametrize("name", list(OUTAGE_MODELS))
def test_backed_off_user_bounds_are_the_iterates_quantile_not_a_bound(name):
    """At the iterate, the back-off's design-side rate is about the BACKOFF_SHARE * eps quantile of
    the rate: on independent draws the rate falls below it with probability <= eps (+3 sigma);
    it lies between the restriction's rate and the mean design's."""
    model = OUTAGE_MODELS[name]
    ur, ug, er, eg = scene(OUTAGE_Q.get(name, (100.0, 50.0, 600.0)))
    eps, d = 0.1, 20_000
    rng = np.random.default_rng(41)
    sigma = 3.0 * np.sqrt(eps * (1 - eps) / d)
    moved = 0.0
    for trial in range(3):
        w, m = beams(ur, rng, power=0.5, spread=0.2 * trial)
        W, M = np.einsum("ka,kb->kab", w, np.conj(w)), np.outer(m, np.conj(m))
        theta = backoff_user_theta(model, ur, ug, eps, W, M, SIGMA2)
        assert np.all((theta >= 0.0) & (theta <= 1.0))
        moved = max(moved, float(theta.max()))
        kw = dict(at=(W, M))
        backed = design_grams(model, "outage", ur, ug, er, eg, eps, 2, user_theta=theta, **kw)
        strict = design_grams(model, "outage", ur, ug, er, eg, eps, 2, **kw)
        mean = design_grams(model, "mean", ur, ug, er, eg, eps, 2)
        R_b, _ = design_rates(backed, w, m, SIGMA2, SIGMA2)
        R_s, _ = design_rates(strict, w, m, SIGMA2, SIGMA2)
        R_m, _ = design_rates(mean, w, m, SIGMA2, SIGMA2)
        # a ratio of two functions linear in theta: between the restriction's and the mean's
        assert np.all(np.minimum(R_s, R_m) - 1e-9 <= R_b)
        assert np.all(R_b <= np.maximum(R_s, R_m) + 1e-9)
        hu, he = draw_slot(model, ur, ug, er, eg, rng, d)
        R, _ = draw_rates(hu, he, w, m, SIGMA2, SIGMA2)
        assert np.all(np.mean(R < R_b - 1e-9, axis=0) <= eps + sigma)
    assert moved > 0.0  # the restriction is conservative: the back-off moves off it
    # a user without a beam keeps the restriction
    W0 = W.copy()
    W0[1] = 0.0
    assert backoff_user_theta(model, ur, ug, eps, W0, M, SIGMA2)[1] == 0.0


def test_backed_off_eavesdropper_bounds_hold_at_the_iterate():
    """The eavesdropper's back-off (not used by the design, which keeps the restriction there):
    at the iterate its design-side rate is exceeded with probability <= eps / E (+3 sigma) on
    independent draws, and it is at most the restriction's."""
    model = OUTAGE_MODELS["rician_low_k"]
    ur, ug, er, eg = scene()
    eps, d, E = 0.1, 20_000, 2
    rng = np.random.default_rng(43)
    sigma = 3.0 * np.sqrt(eps * (1 - eps) / d)
    w, m = beams(ur, rng, power=0.5, spread=0.3)
    W, M = np.einsum("ka,kb->kab", w, np.conj(w)), np.outer(m, np.conj(m))
    theta = backoff_eve_theta(model, er, eg, eps, E, W, M, SIGMA2)
    assert np.all((theta >= 0.0) & (theta <= 1.0)) and theta.max() > 0.0
    kw = dict(at=(W, M))
    backed = design_grams(model, "outage", ur, ug, er, eg, eps, E, eve_theta=theta, **kw)
    strict = design_grams(model, "outage", ur, ug, er, eg, eps, E, **kw)
    _, C_b = design_rates(backed, w, m, SIGMA2, SIGMA2)
    _, C_s = design_rates(strict, w, m, SIGMA2, SIGMA2)
    assert np.all(C_b <= C_s + 1e-9)
    _, he = draw_slot(model, ur, ug, er, eg, rng, d)
    for p in range(er.shape[0]):  # each point as if it were the eavesdropper
        amp = np.abs(he[:, p] @ w.T) ** 2 / (np.abs(he[:, p] @ m)[:, None] ** 2 + SIGMA2)
        assert np.all(np.mean(np.log2(1.0 + amp) > C_b[p] + 1e-9, axis=0) <= eps / E + sigma)


def test_outage_grams_tend_to_los_as_k_grows_and_the_design_choices_differ():
    ur, ug, er, eg = scene()
    los = design_grams(LineOfSight(), "los", ur, ug, er, eg, 0.1, 2)
    big = design_grams(rician(80.0, 80.0), "outage", ur, ug, er, eg, 0.1, 2)
    for a, b in ((big.user_signal, los.user_signal), (big.eve_signal, los.eve_signal)):
        assert np.allclose(a, b, rtol=1e-3, atol=1e-3 * np.abs(b).max())
    model = rician()
    mean = design_grams(model, "mean", ur, ug, er, eg, 0.1, 2)
    out = design_grams(model, "outage", ur, ug, er, eg, 0.1, 2)
    # along each user's own LoS direction: outage lower < mean < outage upper
    u = np.conj(ur) / np.linalg.norm(ur, axis=-1, keepdims=True)
    quad = lambda G: np.real(np.einsum("ki,kij,kj->k", np.conj(u), G, u))  # noqa: E731
    assert np.all(quad(out.user_signal) < quad(mean.user_signal))
    assert np.all(quad(mean.user_signal) < quad(out.user_interference))


# --------------------------------------------------------------------------- seeding and bad input


def test_draws_are_reproducible_per_seed_and_slot_and_apart_from_the_disturbance():
    ur, ug, er, eg = scene()
    a = draw_slot(rician(), ur, ug, er, eg, fading_rng(7, 3), 50)
    b = draw_slot(rician(), ur, ug, er, eg, fading_rng(7, 3), 50)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    for other in (fading_rng(7, 4), fading_rng(8, 3)):
        c = draw_slot(rician(), ur, ug, er, eg, other, 50)
        assert not np.allclose(a[0], c[0])
    # the disturbance draws from default_rng(seed): the fading stream is another one
    assert not np.allclose(
        fading_rng(7, 0).standard_normal(8), np.random.default_rng(7).standard_normal(8)
    )


def test_bad_input_is_rejected():
    ur, ug, er, eg = scene()
    for eps in (0.0, 1.0, -0.1, 1.5):
        with pytest.raises(ValueError, match="outside"):
            design_grams(rician(), "outage", ur, ug, er, eg, eps, 1)
        with pytest.raises(ValueError, match="outside"):
            URBAN.outage_grams(ur, ug, "user", eps, 1)
    with pytest.raises(ValueError, match="unknown channel design"):
        design_grams(rician(), "median", ur, ug, er, eg, 0.1, 1)
    with pytest.raises(KeyError, match="known: los, rician, plos"):
        model_class("nakagami")
    assert model_class("rician") is Rician
