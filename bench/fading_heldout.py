"""Held-out check of the outage design (issue 27's acceptance, beyond the tests).

"The outage design keeps the achieved outage at or below eps (plus 3 sigma of the Monte Carlo
error) on at least 80 % of slots; every flight still arrives." Scenarios that no test, scenario
or other bench section uses, drawn here from generator seed HELDOUT_SEED: a route of 1.3-2.0 km
at 550-750 m, K = 2-3 users (15-85 % along, 120-400 m to a random side), one eavesdropper
(25-75 % along, 80-400 m to a random side), each flown with ``channel.design = "outage"``,
eps = 0.1 and every ``[mpc]`` key at its default (slack price 10, N_p = 5, tau = 3), by both
solver methods, on nine channels:

- four Rician channels with the users' and the eavesdropper's K-factors drawn in 0-15 dB;
- the elevation form K(theta) with K_0 drawn in 0-5 dB and K_90 in 10-20 dB;
- the four environments of Al-Hourani et al. 2014 (suburban, urban, dense urban, high-rise).

Per flight: arrival, and the fraction of user-slots whose stored ``rate_outage_prob`` and
``eve_outage_prob`` are at most eps + 3 sigma, sigma = sqrt(eps (1 - eps) / draws). Every
user-slot over that limit in rate outage is diagnosed at its flown position on DIAG_DRAWS draws
of the channel (a stream of its own):

- "alone": the user alone, the slot's whole transmit budget min(P_tx,max, P_max - P_fly) on the
  MRT beam toward its LoS row, no AN, no other user. If even that is in outage more than eps the
  slot is physically unattainable (no beam does better for one user without interference on
  these channels: the scattered part is isotropic, the LoS part is largest along the row);
- "with eve": the same user with the eavesdropper's constraint too, searched over a grid: the
  budget split between the beam (MRT, or MRT with the eavesdropper's LoS row projected out) and
  AN along the eavesdropper's LoS row projected onto the user's null space. If no point of the
  grid keeps both outages at most eps the slot is reported as unattainable with the
  eavesdropper (a heuristic: better beams may exist);
- otherwise "design": attainable, the design did not attain it.

Plain python: ``python bench/fading_heldout.py [--quick]`` prints the table (bench/run.py runs it
as the section "fading_heldout"). ``--quick`` flies three channels with both methods;
``--only`` and ``--methods`` choose flights. tests/test_fading_heldout.py checks the draws, the
diagnosis and one flight in CI.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

HELDOUT_SEED = 27_0309  # no test, scenario or other bench section uses it
DIAG_SEED = 27_0310
DIAG_DRAWS = 4000
EPS = 0.1
SPLITS = np.linspace(0.02, 1.0, 50)  # the beam's share of the budget in the "with eve" search
# (a, b, eta_LoS dB, eta_NLoS dB) of Al-Hourani et al. 2014's four environments
ENVIRONMENTS = {
    "suburban": (4.88, 0.43, 0.1, 21.0),
    "urban": (9.61, 0.16, 1.0, 20.0),
    "dense urban": (12.08, 0.11, 1.6, 23.0),
    "high-rise": (27.23, 0.08, 2.3, 34.0),
}


def channels(rng: np.random.Generator) -> list[tuple[str, dict]]:
    """The nine held-out channels as ``[channel]`` tables (outage design, eps 0.1)."""
    out = []
    for _ in range(4):
        ku, ke = (round(float(x), 1) for x in rng.uniform(0.0, 15.0, 2))
        out.append(
            (
                f"rician {ku}/{ke} dB",
                {"model": "rician", "rician_k_user_db": ku, "rician_k_eve_db": ke},
            )
        )
    k0, k90 = round(float(rng.uniform(0.0, 5.0)), 1), round(float(rng.uniform(10.0, 20.0)), 1)
    out.append(
        (
            f"K(theta) {k0}..{k90} dB",
            {
                "model": "rician",
                "rician_k_form": "elevation",
                "rician_k_min_db": k0,
                "rician_k_max_db": k90,
            },
        )
    )
    for env, (a, b, el, en) in ENVIRONMENTS.items():
        out.append(
            (
                f"plos {env}",
                {
                    "model": "plos",
                    "plos_a": a,
                    "plos_b": b,
                    "plos_eta_los_db": el,
                    "plos_eta_nlos_db": en,
                },
            )
        )
    for _, ch in out:
        ch.update(design="outage", outage_eps=EPS)
    return out


def geometry(rng: np.random.Generator, name: str) -> dict:
    """One scenario table without its channel: the route, 2-3 users, one eavesdropper."""
    length = float(rng.uniform(1300.0, 2000.0))
    z = round(float(rng.uniform(550.0, 750.0)))
    heading = float(rng.uniform(0.0, 2.0 * np.pi))
    along = np.array([np.cos(heading), np.sin(heading)])
    side = np.array([-along[1], along[0]])

    def at(frac: float, off: float) -> list[float]:
        p = frac * length * along + off * side
        return [round(float(p[0]), 1), round(float(p[1]), 1)]

    def lateral(lo: float, hi: float) -> float:
        return float(rng.choice([-1.0, 1.0]) * rng.uniform(lo, hi))

    users = [
        {"position_m": at(float(rng.uniform(0.15, 0.85)), lateral(120.0, 400.0))}
        for _ in range(int(rng.integers(2, 4)))
    ]
    eve = at(float(rng.uniform(0.25, 0.75)), lateral(80.0, 400.0))
    goal = at(1.0, 0.0)
    return {
        "name": name,
        "methods": ["online_mpc"],
        "seeds": [0],
        "uav": {"start_m": [0.0, 0.0, float(z)], "goal_m": [goal[0], goal[1], float(z)]},
        "users": users,
        "eavesdropper": {"position_m": eve},
    }


def flights(quick: bool) -> list[tuple[str, dict]]:
    """(label, scenario table) of every held-out channel, one geometry each."""
    rng = np.random.default_rng(HELDOUT_SEED)
    chosen = channels(rng)
    out = []
    for i, (label, ch) in enumerate(chosen):
        table = geometry(rng, f"heldout-fading-{i}")
        table["channel"] = ch
        out.append((label, table))
    if quick:  # a Rician pair, K(theta) and urban plos
        out = [out[0], out[4], out[6]]
    return out


# --------------------------------------------------------------------------- the diagnosis


def _unit(x: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(x)
    return x / n if n > 0 else x


def diagnose(data, q, k: int, budget: float, slot: int) -> str:
    """ "alone", "with eve" or "design" for user k at the flown position q (see the module doc)."""
    from uavsec_cli.model.channel import channel_rows
    from uavsec_cli.model.fading import node_geometry

    rng = np.random.default_rng(np.random.SeedSequence((DIAG_SEED, slot, k)))
    urow = data.user_rows(q)[k : k + 1]  # (1, N) row h^H
    ugeom = node_geometry(q, data.users[k : k + 1])
    erow = channel_rows(q, data.eve_true, data.channel.alpha_eve, data.channel_params)
    egeom = node_geometry(q, data.eve_true)
    hu = data.fading.draw(urow, ugeom, "user", rng, DIAG_DRAWS)[:, 0]  # (D, N)
    he = data.fading.draw(erow, egeom, "eve", rng, DIAG_DRAWS)  # (D, E, N)
    r_min, r_max = data.limits.r_min_bps_hz, data.limits.r_max_bps_hz
    mrt = _unit(np.conj(urow[0]))
    alone = np.log2(1.0 + budget * np.abs(hu @ mrt) ** 2 / data.sigma2)
    if np.mean(alone < r_min) > EPS:
        return "alone"
    u = urow[0] / np.linalg.norm(urow[0])
    beams = [mrt]
    for e in range(erow.shape[0]):
        g = _unit(erow[e])
        zf = mrt - np.conj(g) * (g @ mrt)  # the eavesdropper's row projected out
        if np.linalg.norm(zf) > 1e-9:
            beams.append(_unit(zf))
    an = _unit(np.conj(erow[0]) - np.conj(u) * (u @ np.conj(erow[0])))  # in the user's null space
    for b in beams:
        for f in SPLITS:
            w, m = np.sqrt(f * budget) * b, np.sqrt((1.0 - f) * budget) * an
            R = np.log2(1.0 + np.abs(hu @ w) ** 2 / (np.abs(hu @ m) ** 2 + data.sigma2))
            C = np.log2(1.0 + np.abs(he @ w) ** 2 / (np.abs(he @ m) ** 2 + data.sigma_e2)).max(
                axis=1
            )
            if np.mean(R < r_min) <= EPS and np.mean(C > r_max) <= EPS:
                return "design"
    return "with eve"


# --------------------------------------------------------------------------- the flights


def fly(label: str, table: dict, method: str) -> dict:
    """One held-out flight and its summary row."""
    from uavsec_cli.control.fly_case import run_case
    from uavsec_cli.problem.case_data import case_data
    from uavsec_cli.scenario import expand_cases, parse_scenario

    table = dict(table, solver={"method": method})
    case = expand_cases(parse_scenario(table, source=table["name"]))[0]
    t0 = time.perf_counter()
    res = run_case(case)
    wall = time.perf_counter() - t0
    data = case_data(case.scenario, case.seed)
    draws = data.channel.draws
    lim = EPS + 3.0 * np.sqrt(EPS * (1.0 - EPS) / draws)
    slots = {int(s["slot"]): s for s in res.slots}
    reasons = {"alone": 0, "with eve": 0, "design": 0}
    rate_ok = eve_ok = 0
    for u in res.users:
        eve_ok += u["eve_outage_prob"] <= lim
        if u["rate_outage_prob"] <= lim:
            rate_ok += 1
            continue
        s = slots[int(u["slot"])]
        q = np.array([s["x_m"], s["y_m"], s["z_m"]])
        budget = min(data.limits.p_tx_max_w, data.limits.p_max_w - s["p_fly_w"])
        reasons[diagnose(data, q, int(u["user"]), max(budget, 0.0), int(u["slot"]))] += 1
    n = max(len(res.users), 1)
    attainable = n - reasons["alone"]
    return {
        "channel": label,
        "method": method,
        "K": data.K,
        "arrived": bool(res.case["reached_goal"]),
        "slots": int(res.case["n_slots"]),
        "rate_ok": rate_ok / n,
        "rate_ok_attainable": (rate_ok / attainable) if attainable else float("nan"),
        "eve_ok": eve_ok / n,
        "alone": reasons["alone"],
        "with_eve": reasons["with eve"],
        "design": reasons["design"],
        "user_slots": len(res.users),
        "tx_w": float(res.case["mean_transmit_power_w"]),
        "secrecy": float(res.case.get("mean_ergodic_secrecy_bps_hz", float("nan"))),
        "wall_s": wall,
    }


def fading_heldout(
    out: list[str],
    quick: bool = False,
    only: list[int] | None = None,
    methods: tuple[str, ...] = ("sdp", "vector"),
) -> list[dict]:
    """Fly every held-out flight (or the channels ``only``, by index), append the markdown table
    to ``out``, return the rows."""
    from common import load_note, table

    out.append(load_note() + " (before the flights)\n")
    rows = []
    chosen = flights(quick)
    if only is not None:
        chosen = [chosen[i] for i in only]
    for label, sc in chosen:
        for method in methods:
            r = fly(label, sc, method)
            rows.append(r)
            print(
                f"[fading_heldout] {label} {method}: rate {r['rate_ok']:.2f} eve {r['eve_ok']:.2f}"
                f" arrived {r['arrived']} ({r['wall_s']:.0f} s)",
                file=sys.stderr,
            )
    passed = sum(r["rate_ok"] >= 0.8 and r["eve_ok"] >= 0.8 and r["arrived"] for r in rows)
    out.append(
        table(
            f"Held-out outage design (eps {EPS}, default [mpc], 300 draws): {passed} of "
            f"{len(rows)} flights arrive with rate and eavesdropper outage <= eps + 3 sigma on "
            ">= 80 % of user-slots",
            [
                "channel",
                "method",
                "K",
                "arrived",
                "slots",
                "rate <= eps+3sd",
                "of attainable",
                "eve <= eps+3sd",
                "failing: alone / with eve / design",
                "tx W",
                "ergodic secrecy",
            ],
            [
                (
                    r["channel"],
                    r["method"],
                    r["K"],
                    "yes" if r["arrived"] else "no",
                    r["slots"],
                    f"{r['rate_ok']:.2f}",
                    f"{r['rate_ok_attainable']:.2f}",
                    f"{r['eve_ok']:.2f}",
                    f"{r['alone']} / {r['with_eve']} / {r['design']}",
                    f"{r['tx_w']:.2f}",
                    f"{r['secrecy']:.2f}",
                )
                for r in rows
            ],
        )
    )
    out.append(
        '"alone": the user alone on its MRT beam with the whole budget is in outage more than '
        'eps (unattainable); "with eve": no point of the beam/AN grid meets both its outage and '
        'the eavesdropper\'s (heuristic); "design": attainable, not attained. "of attainable": '
        'the rate column over the user-slots not marked "alone".\n'
    )
    out.append(load_note() + " (after the flights)\n")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="three channels, both methods")
    parser.add_argument("--only", type=int, nargs="+", help="only these channels (0-8)")
    parser.add_argument("--methods", nargs="+", default=["sdp", "vector"])
    parser.add_argument("--json", help="also write the rows to this file")
    args = parser.parse_args()
    out: list[str] = []
    rows = fading_heldout(out, args.quick, args.only, tuple(args.methods))
    print("\n".join(out))
    if args.json:
        import json

        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
