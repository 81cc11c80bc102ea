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


# --------------------------------------------------------------------------- points that follow the UAV
#
# At a fixed steering angle (a fixed sin theta = a.(p - q)/|p - q|) an eavesdropper's rate
# log2(1 + G |s^H w|^2 / (G |s^H m|^2 + sigma^2)) grows with its path gain G, i.e. as it comes
# closer. So, level set by level set of sin theta, the worst point of a disc is the disc's point
# closest to the UAV on it: a point of the rim, or an interior point where the distance is
# stationary along the level set. On the ground the gradients of |p - q| and of sin theta are
# parallel only where p - q is parallel to the array axis's horizontal part a_h: the interior
# candidates lie on the chord of the disc along a_h through the UAV's ground point. The rim is
# sampled by :func:`protected_points`; these points add, for the UAV's position q, the chord and
# the two rim points where sin theta is largest and smallest (the disc's edges in the beam's
# angle, where a beam aimed past the disc is heard best).

TRACK_CHORD = 7  # interior points on the chord, equally spaced (the chord's ends are rim points)
TRACK_POINTS = 2 + TRACK_CHORD  # per disc: the two sin-theta extremes of the rim, then the chord


def _sin_theta(q: np.ndarray, p: np.ndarray, axis: np.ndarray) -> np.ndarray:
    diff = p - q
    return (diff @ axis) / np.maximum(np.linalg.norm(diff, axis=-1), 1e-12)


def rim_angle_extremes(q, centre, radius: float, axis) -> tuple[float, float]:
    """Angles t (from the x axis) of the rim points c + r (cos t, sin t) with the largest and smallest sin theta.

    sin theta(t) = (alpha + beta cos t + gamma sin t) / sqrt(delta + eps cos t + zeta sin t) with
    d0 = c - q, alpha = a.d0, (beta, gamma) = r a_h, delta = |d0|^2 + r^2, (eps, zeta) = 2 r d0_h.
    Its stationary points solve A C^2 + B S^2 + D C S + E C + F S = 0 (C = cos t, S = sin t),
    a quartic in tan(t / 2); the extremes are among its real roots and t = pi.
    """
    q, axis = np.asarray(q, dtype=float), np.asarray(axis, dtype=float)
    c = _ground(np.asarray(centre, dtype=float)[:2])
    d0 = c - q
    alpha = float(axis @ d0)
    beta, gamma = radius * axis[0], radius * axis[1]
    delta = float(d0 @ d0) + radius**2
    eps, zeta = 2.0 * radius * d0[0], 2.0 * radius * d0[1]
    A = gamma * eps - 0.5 * beta * zeta
    B = 0.5 * gamma * eps - beta * zeta
    D = 0.5 * (gamma * zeta - beta * eps)
    E = gamma * delta - 0.5 * alpha * zeta
    F = 0.5 * alpha * eps - beta * delta
    coeffs = np.array([A - E, 2.0 * (F - D), 4.0 * B - 2.0 * A, 2.0 * (D + F), A + E])
    scale = np.max(np.abs(coeffs))
    roots = np.roots(coeffs / scale) if scale > 0.0 else np.array([])
    real = np.real(roots[np.abs(np.imag(roots)) <= 1e-9 * np.maximum(1.0, np.abs(roots))])
    t = 2.0 * np.arctan(real)
    for _ in range(3):  # Newton on the stationarity condition: the roots to full precision
        C, S = np.cos(t), np.sin(t)
        h = A * C**2 + B * S**2 + D * C * S + E * C + F * S
        dh = 2.0 * (B - A) * C * S + D * (C**2 - S**2) - E * S + F * C
        t = t - np.where(np.abs(dh) > 1e-12 * scale, h / np.where(dh != 0.0, dh, 1.0), 0.0)
    t = np.concatenate([t, [np.pi]])
    rim = c + radius * np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], axis=-1)
    s = _sin_theta(q, rim, axis)
    return float(t[np.argmax(s)]), float(t[np.argmin(s)])


def track_points(q, centre, radius: float, axis, chord: int = TRACK_CHORD) -> np.ndarray:
    """The points of one disc that follow the UAV at q (3,): (2 + chord, 3).

    First the rim points of largest and smallest sin theta (:func:`rim_angle_extremes`), then
    ``chord`` points equally spaced inside the chord along a_h through the UAV's ground point
    (its ends, on the rim, excluded). For a vertical array (a_h = 0, the angle depends on the
    distance alone) the line runs through the ground point and the disc's centre (the x axis if
    they coincide). If the line misses the disc, no interior point is a candidate and the chord
    points go to the rim instead: on the near arc, the arc from one extreme to the other that
    passes the rim point closest to the line, equally spaced in sin theta (ends excluded).
    """
    q, axis = np.asarray(q, dtype=float), np.asarray(axis, dtype=float)
    c = _ground(np.asarray(centre, dtype=float)[:2])
    t_hi, t_lo = rim_angle_extremes(q, c, radius, axis)
    ext = c + radius * np.array(
        [[np.cos(t_hi), np.sin(t_hi), 0.0], [np.cos(t_lo), np.sin(t_lo), 0.0]]
    )
    foot = np.array([q[0], q[1], 0.0])
    u = np.array([axis[0], axis[1], 0.0])
    if np.linalg.norm(u) <= 1e-12:
        u = c - foot
    if np.linalg.norm(u) <= 1e-12:
        u = np.array([1.0, 0.0, 0.0])
    u = u / np.linalg.norm(u)
    s0 = float(u @ (c - foot))  # the line's point closest to the centre is foot + s0 u
    away = foot + s0 * u - c
    miss2 = float(away @ away)
    fractions = np.arange(1, chord + 1) / (chord + 1)
    if miss2 < radius**2:
        s = s0 + np.sqrt(radius**2 - miss2) * (2.0 * fractions - 1.0)
        inner = foot + s[:, None] * u
    else:  # the near arc: from t_lo to t_hi through the angle of ``away``
        t_near = float(np.arctan2(away[1], away[0]))
        start, span = t_lo, np.mod(t_hi - t_lo, 2.0 * np.pi)
        if np.mod(t_near - t_lo, 2.0 * np.pi) > span:  # the near point is on the other arc
            start, span = t_hi, 2.0 * np.pi - span
        inner = _arc_points(q, c, radius, axis, start, span, fractions)
    return np.vstack([ext, inner])


def _arc_points(q, c, radius: float, axis, start: float, span: float, fractions) -> np.ndarray:
    """Rim points on the arc from angle ``start`` over ``span``, equally spaced in sin theta.

    sin theta runs from one extreme to the other along the arc; the points sit where it has
    passed the given fractions of that range (found by bisection on the arc's parameter), so
    they crowd where the angle seen from the UAV changes fastest: below the UAV's closest pass.
    """

    def rim(t):
        return c + radius * np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], axis=-1)

    s_a, s_b = _sin_theta(q, rim(np.array([start, start + span])), axis)
    target = s_a + (s_b - s_a) * np.asarray(fractions, dtype=float)
    sign = 1.0 if s_b >= s_a else -1.0
    lo, hi = np.zeros_like(target), np.ones_like(target)
    for _ in range(50):  # sign * (sin theta - target) rises along the arc
        mid = 0.5 * (lo + hi)
        above = sign * (_sin_theta(q, rim(start + span * mid), axis) - target) > 0.0
        lo, hi = np.where(above, lo, mid), np.where(above, mid, hi)
    return rim(start + span * 0.5 * (lo + hi))
