"""Backlash and lateral play of each axis from a circular test's ΔR(φ) (§2.1 seen by the §7 ball bar).

Lost motion moves an axis' table by a constant ±b/2 that flips when its drive force flips: with the encoder on
the screw (semi-closed loop) the table trails the screw by b₊ going forward and leads by b₋ going back. On a
circle x = R cos φ, y = R sin φ the radial deviation is ΔR ≈ e_x·cos φ + e_y·sin φ, so

* **backlash** of x (e_x jumping by b_x where x reverses, 0°/180°) is an outward step of ΔR by b_x at 0° and
  180°, the half circles y > 0 and y < 0 shifted apart along x; of y likewise at 90°/270°;
* **lateral play** of x (e_x jumping by p_x where the *other* axis reverses, 90°/270°) is a kink there, the half
  circles x < 0 and x > 0 shifted along x (cos φ = 0 at the reversal: no step of ΔR itself).

:func:`lost_motion` (one direction) fits ΔR with the circle's harmonics 0-2 (centre, radius, ellipse) and the
two backlash shapes e_a = −(b_a/2)·sgn(ȧ_r) on the points outside the reversal zones, from ``before_deg`` before
to ``after_deg`` after each reversal: the stick-motion spikes of friction (Figs 17-19) and the crossing of the
gap live there, so the spikes, which return to the circle, stay out of the steps, which persist.
:func:`lateral_play` needs both directions: in ΔR_ccw − ΔR_cw about a reversal the play is even (a kink, its
sign flips with the direction along the travel) while stick motion, mirrored by the reversed travel, is odd, so
the even part carries the play and none of the spikes. From one direction alone the kink cannot be told from
the other axis' stick motion, which shapes ΔR at the same angle.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ballscrew_ros.analysis.dbb.types import (
    REVERSAL_ANGLES,
    AxisPlay,
    Direction,
    FloatArray,
    as_direction,
    reversal_zones,
)

BEFORE_DEG, AFTER_DEG = 5.0, 20.0
"""Default reversal zone of the backlash fit (° before / after each reversal along the travel)."""

MIN_PLAY_POINTS = 72
"""Fewest grid points per turn of a lost-motion fit (5° apart)."""

PLAY_WINDOW_DEG = 45.0
"""Half-width (°) about each reversal of the lateral-play fit (the next reversal is 90° away)."""


def play_shapes(angles: ArrayLike, direction: Direction) -> FloatArray:
    """ΔR of unit lost motion on the polar ``angles`` (rad), columns (b_x, b_y, p_x, p_y): e_x = −½·sgn(ẋ_r),
    e_y = −½·sgn(ẏ_r) (backlash), e_x = −½·sgn(ẏ_r), e_y = −½·sgn(ẋ_r) (lateral play), times cos φ or sin φ."""
    phi = np.asarray(angles, dtype=float)
    turn = 1.0 if as_direction(direction) == "ccw" else -1.0
    sx, sy = np.sign(-turn * np.sin(phi)), np.sign(turn * np.cos(phi))  # signs of ẋ_r, ẏ_r
    c, s = np.cos(phi), np.sin(phi)
    return -0.5 * np.column_stack([sx * c, sy * s, sy * c, sx * s])


def _profile(angles: ArrayLike, deviation: ArrayLike) -> tuple[FloatArray, FloatArray]:
    phi = np.asarray(angles, dtype=float)
    dev = np.asarray(deviation, dtype=float)
    if phi.shape != dev.shape or phi.ndim != 1 or phi.size < MIN_PLAY_POINTS:
        raise ValueError(f"angles and deviation must be equal-length 1-D arrays of >= {MIN_PLAY_POINTS} values")
    if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(dev))):
        raise ValueError("angles and deviation must be finite")
    step = 2.0 * math.pi / phi.size
    if not np.allclose(phi, np.arange(phi.size) * step, rtol=0.0, atol=1e-9):
        raise ValueError("lost motion needs ΔR on a uniform whole-turn grid from 0 (dbb_run.resample_deviation)")
    return phi, dev


def lost_motion(
    angles: ArrayLike,
    deviation: ArrayLike,
    direction: Direction,
    before_deg: float = BEFORE_DEG,
    after_deg: float = AFTER_DEG,
) -> tuple[AxisPlay, AxisPlay]:
    """(x, y) backlash (m) of one direction's ΔR(φ) — the module docstring's fit; lateral play NaN."""
    phi, dev = _profile(angles, deviation)
    zones = reversal_zones(phi, direction, before_deg, after_deg)
    keep = ~np.logical_or.reduce(list(zones.values()))
    harmonics = [np.ones_like(phi)] + [f(k * phi) for k in (1, 2) for f in (np.cos, np.sin)]
    design = np.column_stack([*harmonics, play_shapes(phi, direction)[:, :2]])
    coef, *_ = np.linalg.lstsq(design[keep], dev[keep], rcond=None)
    return AxisPlay("x", float(coef[-2]), math.nan), AxisPlay("y", float(coef[-1]), math.nan)


def lateral_play(
    angles: ArrayLike, deviation_cw: ArrayLike, deviation_ccw: ArrayLike, window_deg: float = PLAY_WINDOW_DEG
) -> tuple[float, float]:
    """(p_x, p_y) lateral play (m) from a CW and a CCW ΔR(φ) on the same grid.

    About each reversal r the even part of D = ΔR_ccw − ΔR_cw (= 2·play shapes + direction-dependent servo
    terms) is fitted with the even background and play shape over |d| ≤ ``window_deg``; p_x from the y reversals
    (90°, 270°), p_y from the x reversals (0°, 180°), each the mean of its two. The even background is
    1, cos d, cos 2d: exactly the even part of the circle's harmonics 0-2 about a reversal.
    """
    phi, dcw = _profile(angles, deviation_cw)
    _, dccw = _profile(angles, deviation_ccw)
    if not 5.0 <= window_deg <= 80.0:
        raise ValueError(f"window_deg must be within [5, 80], got {window_deg!r}")
    n, step = phi.size, 2.0 * math.pi / phi.size
    diff = dccw - dcw
    shapes = 2.0 * play_shapes(phi, "ccw")
    m = round(math.radians(window_deg) / step)
    d = np.arange(m + 1) * step
    plays = []
    for column, axis in ((2, "y"), (3, "x")):  # p_x kinks where y reverses, p_y where x reverses
        fits = []
        for r in REVERSAL_ANGLES[axis]:
            i0 = round(r / step)
            ahead, behind = (i0 + np.arange(m + 1)) % n, (i0 - np.arange(m + 1)) % n
            even = 0.5 * (diff[ahead] + diff[behind])
            shape = 0.5 * (shapes[ahead, column] + shapes[behind, column])
            design = np.column_stack([np.ones_like(d), np.cos(d), np.cos(2.0 * d), shape])
            coef, *_ = np.linalg.lstsq(design, even, rcond=None)
            fits.append(coef[-1])
        plays.append(float(np.mean(fits)))
    return plays[0], plays[1]


def bidirectional_lost_motion(
    angles: ArrayLike, deviation_cw: ArrayLike, deviation_ccw: ArrayLike
) -> tuple[AxisPlay, AxisPlay]:
    """(x, y) backlash and lateral play (m) of a CW + CCW pair: the play from the pair (:func:`lateral_play`),
    its shapes taken out of each direction, the backlash fitted on each (:func:`lost_motion`) and averaged."""
    px, py = lateral_play(angles, deviation_cw, deviation_ccw)
    fits = []
    for direction, dev in (("cw", deviation_cw), ("ccw", deviation_ccw)):
        shapes = play_shapes(angles, direction)
        fits.append(lost_motion(angles, np.asarray(dev) - px * shapes[:, 2] - py * shapes[:, 3], direction))
    (xc, yc), (xa, ya) = fits
    x = AxisPlay("x", 0.5 * (xc.backlash + xa.backlash), px)
    return x, AxisPlay("y", 0.5 * (yc.backlash + ya.backlash), py)
