"""Eavesdroppers whose position is known to within a disc on the ground: its points.

An eavesdropper is known by an estimate p_e and an error radius r_e: it lies
somewhere in the disc |p - p_e| <= r_e (z = 0). This module gives the three
point sets the rest of the code uses, all pure numpy, in metres:

- :func:`protected_points`: the points a design protects (its rate constraint
  and its secrecy term hold at every one of them);
- :func:`grid_points`: a dense polar grid of the whole disc, fixed and
  independent of the design's points, on which the worst case is measured;
- :func:`true_position`: where the eavesdropper really is when the scenario
  does not say, drawn uniformly in the disc from the case's seed.
"""

from __future__ import annotations

import numpy as np

GRID_RINGS = 8  # rings of the measuring grid, at r_e * i / GRID_RINGS, i = 1 .. GRID_RINGS (the last is the rim)
GRID_ANGLES = 16  # points per ring, at angles 2 pi (a + frac(i phi)) / GRID_ANGLES on ring i
GOLDEN = (
    np.sqrt(5.0) - 1.0
) / 2.0  # phi: an irrational turn, so no grid angle is a design angle 2 pi i / n
GRID_POINTS = 1 + GRID_RINGS * GRID_ANGLES  # 129 per disc, the centre included
TRUE_POSITION_STREAM = (
    17  # second word of the true positions' seed (the disturbance uses the seed alone)
)


def _ground(xy) -> np.ndarray:
    xy = np.asarray(xy, dtype=float)
    return np.concatenate([xy, np.zeros(xy.shape[:-1] + (1,))], axis=-1)


def protected_points(estimate, radius: float, samples: int) -> np.ndarray:
    """The design's points of one disc (n, 3): its centre, then samples - 1 on its rim.

    The rim points sit at angles 2 pi i / (samples - 1) from the x axis. A
    disc of radius 0 (or ``samples`` = 1) is its centre alone.
    """
    centre = _ground(np.asarray(estimate, dtype=float)[:2])
    if radius <= 0.0 or samples <= 1:
        return centre[None]
    angles = 2.0 * np.pi * np.arange(samples - 1) / (samples - 1)
    rim = centre + radius * np.stack(
        [np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=-1
    )
    return np.vstack([centre[None], rim])


def grid_points(estimate, radius: float) -> np.ndarray:
    """The measuring grid of one disc (GRID_POINTS, 3): the centre and GRID_RINGS rings of GRID_ANGLES points.

    Ring i (1 .. GRID_RINGS) has radius r_e i / GRID_RINGS, so the last ring is
    the rim; its points are at angles 2 pi (a + frac(i phi)) / GRID_ANGLES,
    a = 0 .. GRID_ANGLES - 1, phi = (sqrt 5 - 1)/2: each ring turned by an
    irrational fraction of a step, so that no grid point is one of the
    design's rim points. At radius 0 every point is the centre.
    """
    centre = _ground(np.asarray(estimate, dtype=float)[:2])
    i = np.arange(1, GRID_RINGS + 1)
    rings = radius * i / GRID_RINGS
    angles = (
        2.0
        * np.pi
        * (np.arange(GRID_ANGLES)[None] + np.mod(i * GOLDEN, 1.0)[:, None])
        / GRID_ANGLES
    )
    dx = (rings[:, None] * np.cos(angles)).ravel()
    dy = (rings[:, None] * np.sin(angles)).ravel()
    ring = centre + np.stack([dx, dy, np.zeros_like(dx)], axis=-1)
    return np.vstack([centre[None], ring])


def true_position(estimate, radius: float, seed: int, index: int) -> np.ndarray:
    """Eavesdropper ``index``'s position (3,), uniform in its disc, from the case's seed.

    The radius from the centre is r_e sqrt(U) and the angle 2 pi V, with U, V
    uniform on [0, 1) from ``numpy.random.default_rng((seed, 17, index))``: the
    same seed puts the eavesdropper at the same relative place of a disc of
    any radius, so a sweep over the radius moves it outward along one ray.
    """
    u, v = np.random.default_rng((seed, TRUE_POSITION_STREAM, index)).random(2)
    r, a = radius * np.sqrt(u), 2.0 * np.pi * v
    return _ground(np.asarray(estimate, dtype=float)[:2]) + np.array(
        [r * np.cos(a), r * np.sin(a), 0.0]
    )
