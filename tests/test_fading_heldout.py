"""bench/fading_heldout.py in CI: its draws, its diagnosis and one of its flights.

The held-out channels and geometries come from the script's generator (seed
bench/fading_heldout.HELDOUT_SEED, which no scenario or other test uses). The diagnosis tells a
physically unattainable user-slot (the user alone, the whole budget on an MRT beam, in outage
more than eps) from one the design could serve; one Rician flight of the set arrives with the
outage design's achieved outage within eps + 3 sigma on at least 80 % of its user-slots (33 % of
them before the users' back-off at the iterate).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import fading_heldout as heldout  # noqa: E402

from uavsec_cli.problem.case_data import case_data  # noqa: E402
from uavsec_cli.scenario import expand_cases, parse_scenario  # noqa: E402


def test_the_held_out_set_is_its_seeds_and_covers_the_channels():
    a, b = heldout.flights(False), heldout.flights(False)
    assert a == b and len(a) == 9
    models = [t["channel"]["model"] for _, t in a]
    assert models.count("rician") == 5 and models.count("plos") == 4
    assert sum(t["channel"].get("rician_k_form") == "elevation" for _, t in a) == 1
    for _, t in a:
        assert t["channel"]["design"] == "outage" and "mpc" not in t  # default [mpc]
        assert 2 <= len(t["users"]) <= 3
        for key in ("rician_k_user_db", "rician_k_eve_db"):
            assert 0.0 <= t["channel"].get(key, 0.0) <= 15.0


def _data(label_prefix: str):
    label, table = next(
        (lab, t) for lab, t in heldout.flights(False) if lab.startswith(label_prefix)
    )
    case = expand_cases(parse_scenario(table, source=table["name"]))[0]
    return case_data(case.scenario, case.seed)


def test_the_diagnosis_tells_an_unattainable_slot_from_an_attainable_one():
    # high-rise plos, a user far to the side (elevation ~20 degrees): P_NLoS > 0.9, 34 dB NLoS loss
    data = _data("plos high-rise")
    user = data.users[0]
    q = np.array([user[0] + 1500.0, user[1], 600.0])
    assert heldout.diagnose(data, q, 0, 5.0, 0) == "alone"
    # suburban plos straight above the user: LoS almost surely, a strong link
    data = _data("plos suburban")
    user = data.users[0]
    q = np.array([user[0], user[1], 600.0])
    assert heldout.diagnose(data, q, 0, 5.0, 0) != "alone"


def test_one_held_out_flight_arrives_within_its_outage():
    # a Rician pair with the users' K-factor 2.3 dB, K = 3 users: with the restriction alone (no
    # back-off) the design gave users up, rate outage within eps + 3 sigma on 33 % of user-slots
    label, table = heldout.flights(False)[3]
    assert label.startswith("rician 2.3/")
    row = heldout.fly(label, table, "vector")
    assert row["arrived"]
    assert row["rate_ok"] >= 0.8 and row["eve_ok"] >= 0.8
    assert row["alone"] + row["with_eve"] + row["design"] == round(
        (1.0 - row["rate_ok"]) * row["user_slots"]
    )


def test_outage_backoff_all_backs_the_eavesdroppers_off_too():
    """channel.outage_backoff: "users" (default) keeps the eavesdroppers' restriction, "all"
    backs their beam Grams off too (a smaller design-side eavesdropper rate at the iterate)."""
    import dataclasses

    from uavsec_cli.control.initial import initial_iterate
    from uavsec_cli.problem.planned import planned

    label, table = heldout.flights(False)[3]
    case = expand_cases(parse_scenario(table, source=table["name"]))[0]
    users = case_data(case.scenario, case.seed)
    every = case_data(
        dataclasses.replace(
            case.scenario,
            channel=dataclasses.replace(case.scenario.channel, outage_backoff="all"),
        ),
        case.seed,
    )
    it = initial_iterate(users.start, users, 3)
    q, W, M = it.q[:3], it.W, it.M
    a, b = planned(users, q, W, M), planned(every, q, W, M)
    np.testing.assert_array_equal(a.user_signal, b.user_signal)  # the users' back-off either way
    beam_a = np.real(np.einsum("jab,jkba->jk", a.eve_signal[0], W))
    beam_b = np.real(np.einsum("jab,jkba->jk", b.eve_signal[0], W))
    assert np.all(beam_b <= beam_a + 1e-12) and np.any(beam_b < beam_a - 1e-9)
