"""One small held-out geometry of bench/robust_heldout.py, checked in CI.

The geometry comes from the held-out generator (seed bench/robust_heldout.HELDOUT_SEED, which no
scenario or other test uses), shortened to three slots. Every new column is recomputed by the
script's own numpy (no uavsec_cli model, metrics or region code), and the robust design keeps
the measuring grid within R_max (1 + 2 %) on every slot it marks feasible.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import robust_heldout as heldout  # noqa: E402


@pytest.fixture(scope="module")
def geometry():
    sc = heldout.heldout_geometries(1)[0]
    return {**sc, "mpc": {"horizon": 1, "inner_iterations": 1, "max_slots": 3}}


@pytest.mark.parametrize(("design", "method"), [("robust", "vector"), ("nominal", "sdp")])
def test_heldout_geometry_recomputed_independently(geometry, design, method):
    result = heldout.run_one(geometry, design, method)
    assert len(result.slots) == 3
    errors, extra = heldout.recompute(geometry, result, design == "robust")
    assert len(errors) >= 15  # every slot and case column named in the script was compared
    bad = {k: v for k, v in errors.items() if v > 1e-9}
    assert not bad, bad
    if design == "robust":
        r_max = geometry["limits"]["r_max_bps_hz"]
        feasible = [s for s in result.slots if s["feasible"]]
        assert feasible
        limit = r_max * (1 + heldout.OUTAGE_RTOL) + heldout.FEASIBLE_TOL
        assert all(s["eve_rate_worst_bps_hz"] <= limit for s in feasible)
        assert np.isfinite(extra["fine_worst"])


def test_independent_track_points_find_the_rim_extremes():
    """The script's search finds the rim's sin-theta extremes: none of 3600 rim points lies beyond them."""
    rng = np.random.default_rng(heldout.HELDOUT_SEED)
    for _ in range(20):
        q = np.array([*rng.uniform(-300, 1500, 2), rng.uniform(200, 900)])
        c, r = rng.uniform(0, 1200, 2), rng.uniform(50, 300)
        pts = heldout.track(q, c, r)
        t = np.linspace(0, 2 * np.pi, 3600, endpoint=False)
        rim = np.stack([c[0] + r * np.cos(t), c[1] + r * np.sin(t), 0 * t], axis=1)
        s_rim, s_pts = (((p - q)[..., 0] / np.linalg.norm(p - q, axis=-1)) for p in (rim, pts))
        assert s_pts[0] >= s_rim.max() - 1e-12 and s_pts[1] <= s_rim.min() + 1e-12
        assert np.all(np.linalg.norm(pts[:, :2] - c, axis=1) <= r * (1 + 1e-12))  # in the disc
