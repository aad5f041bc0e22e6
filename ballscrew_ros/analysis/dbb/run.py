"""ISO 230-4 analysis of one direction of a circular test (§7.1-7.2): radial deviation ΔR(φ) on the 0.2° grid,
circular deviation G, F_max/F_min, the reversal spikes of stick motion (Figs 17-19), the axis lag and each axis'
backlash (:mod:`ballscrew_ros.analysis.dbb.backlash`)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ballscrew_ros import require
from ballscrew_ros.analysis.dbb.backlash import MIN_PLAY_POINTS, lost_motion
from ballscrew_ros.analysis.dbb.fit import fit_circle, fit_ellipse
from ballscrew_ros.analysis.dbb.types import (
    GRID_POINTS,
    MAX_CLOSING_GAP,
    MAX_RADIAL_FRACTION,
    REVERSAL_ANGLES,
    CircularRun,
    Direction,
    FloatArray,
    ReversalSpike,
    as_direction,
    as_path,
    check_positive,
    reversal_zones,
    travel_offsets,
)


# ----------------------------------------------------------------------------------------- radial deviation
def _progress(x: FloatArray, y: FloatArray, centre: tuple[float, float], direction: Direction) -> FloatArray:
    """Unwrapped polar angle, signed so that it increases in the commanded direction (rad)."""
    phi = np.unwrap(np.arctan2(y - centre[1], x - centre[0]))
    return phi if direction == "ccw" else -phi


def resample_deviation(
    x: ArrayLike,
    y: ArrayLike,
    centre: tuple[float, float],
    radius: float,
    direction: Direction,
    points: int = GRID_POINTS,
) -> tuple[FloatArray, FloatArray]:
    """ΔR(φ) = |p − centre| − R on a uniform grid of ``points`` polar angles per turn (§7.1: 0.2°, 1800).

    Linear interpolation along the path's angular progress; where the path covers an angle on several turns
    the values are averaged. A path that falls short of a full turn by at most 3.6° (e.g. exactly one
    commanded period of a lagging axis) is closed by interpolating across the gap.
    Returns (angles in [0, 2π) CCW from +x, ΔR in m).
    """
    x = as_path("x", x)
    y = as_path("y", y)
    if points < 8:
        raise ValueError(f"points must be >= 8, got {points}")
    direction = as_direction(direction)
    psi = _progress(x, y, centre, direction)
    order = np.argsort(psi, kind="stable")
    psi, dev = psi[order], (np.hypot(x - centre[0], y - centre[1]) - radius)[order]
    gap = 2.0 * math.pi - (psi[-1] - psi[0])
    if gap > MAX_CLOSING_GAP:
        span = math.degrees(psi[-1] - psi[0])
        raise ValueError(f"the path covers {span:.1f}° in the {direction} direction; a full turn is needed")
    if gap > 0.0:  # a turn that falls short by a fraction of a degree (a lagging axis): close it linearly
        psi, dev = np.append(psi, psi[0] + 2.0 * math.pi), np.append(dev, dev[0])
    angles = np.arange(points) * (2.0 * math.pi / points)
    base = angles if direction == "ccw" else (-angles) % (2.0 * math.pi)
    m0 = math.floor((psi[0] - 2.0 * math.pi) / (2.0 * math.pi))
    m1 = math.ceil(psi[-1] / (2.0 * math.pi))
    cand = base[None, :] + 2.0 * math.pi * np.arange(m0, m1 + 1)[:, None]
    inside = (cand >= psi[0]) & (cand <= psi[-1])
    vals = np.interp(np.where(inside, cand, psi[0]), psi, dev)
    deviation = np.sum(np.where(inside, vals, 0.0), axis=0) / np.count_nonzero(inside, axis=0)
    return angles, deviation


# ------------------------------------------------------------------------------------------ reversal spikes
def find_reversal_spikes(
    angles: ArrayLike,
    deviation: ArrayLike,
    direction: Direction,
    before_deg: float = 10.0,
    after_deg: float = 35.0,
) -> tuple[ReversalSpike, ...]:
    """Stick-motion spike at each axis reversal (0°, 90°, 180°, 270°) of a ΔR(φ) profile (§7.2, Figs 17-19).

    The stuck axis lets the error grow *after* the reversal in the direction of travel, so each spike is
    looked for in a zone from ``before_deg`` before to ``after_deg`` after its reversal angle. The
    circle/ellipse part (harmonics 0-2, fitted outside the zones) is removed first; the spike is then measured
    against a straight baseline through its flanks (the rest of the ±45° around the reversal). ``height`` is
    the largest outward excursion in the zone, ``depth`` the largest inward one, ``width`` the full width at
    half ``height``.
    """
    angles = np.asarray(angles, dtype=float)
    dev = np.asarray(deviation, dtype=float)
    if angles.shape != dev.shape or angles.ndim != 1 or angles.size < 8:
        raise ValueError("angles and deviation must be equal-length 1-D arrays of at least 8 values")
    if not (np.all(np.isfinite(angles)) and np.all(np.isfinite(dev))):
        raise ValueError("angles and deviation must be finite")
    sign = 1.0 if as_direction(direction) == "ccw" else -1.0
    zones = reversal_zones(angles, direction, before_deg, after_deg)
    revs = [(axis, a) for axis, pair in REVERSAL_ANGLES.items() for a in pair]
    offsets = travel_offsets(angles, direction)
    in_any = np.logical_or.reduce(list(zones.values()))
    harmonics = np.column_stack([np.ones_like(angles)] + [f(k * angles) for k in (1, 2) for f in (np.cos, np.sin)])
    coef, *_ = np.linalg.lstsq(harmonics[~in_any], dev[~in_any], rcond=None)
    resid = dev - harmonics @ coef
    spikes = []
    for axis, a in revs:
        d = offsets[a]
        order = np.argsort(d)
        d, r, zone = d[order], resid[order], zones[a][order]
        flank = ~zone & (np.abs(d) <= 0.25 * math.pi)
        slope, offset = np.polyfit(d[flank], r[flank], 1)
        dz, rz = d[zone], r[zone] - (slope * d[zone] + offset)
        k = int(np.argmax(rz))
        height = float(max(rz[k], 0.0))
        spikes.append(
            ReversalSpike(
                axis=axis,
                reversal_angle=a,
                peak_angle=float((a + sign * dz[k]) % (2.0 * math.pi)),
                height=height,
                width=_half_width(dz, rz, k, height),
                depth=float(min(np.min(rz), 0.0)),
            )
        )
    return tuple(spikes)


def _half_width(d: FloatArray, r: FloatArray, k: int, height: float) -> float:
    """Full width at half height around index k, crossings interpolated linearly (rad)."""
    if height == 0.0:
        return 0.0
    level = 0.5 * height
    s = r / level  # > 1 above half height

    def edge(step: int) -> float:
        i = k
        while 0 <= i + step < s.size and s[i + step] >= 1.0:
            i += step
        j = i + step
        if not 0 <= j < s.size:
            return float(d[i])
        f = (s[i] - 1.0) / (s[i] - s[j])
        return float(d[i] + f * (d[j] - d[i]))

    return edge(+1) - edge(-1)


# --------------------------------------------------------------------------------------------- whole runs
def analyse_run(
    t: ArrayLike,
    x: ArrayLike,
    y: ArrayLike,
    radius: float,
    direction: Direction,
    centre: tuple[float, float] = (0.0, 0.0),
    points: int = GRID_POINTS,
    before_deg: float = 10.0,
    after_deg: float = 35.0,
) -> CircularRun:
    """ISO 230-4 analysis of one direction: LSQ circle, ΔR(φ), G, F_max/F_min, spikes, ellipse, feed.

    ``t`` (s), ``x``/``y`` (m) are the recorded path over one or more whole turns; ``radius`` (m) and
    ``centre`` (m) the nominal circle; ``direction`` the commanded one ('cw' or 'ccw'). The path must turn in
    the commanded direction over at least one full turn, and stay within ``MAX_RADIAL_FRACTION``·R of the
    nominal radius (ValueError otherwise, with the reason).
    """
    t = as_path("t", t)
    x = as_path("x", x)
    y = as_path("y", y)
    if not (t.shape == x.shape == y.shape):
        raise ValueError(f"t, x, y differ in length: {t.size}, {x.size}, {y.size}")
    if not np.all(np.diff(t) > 0.0):
        raise ValueError("t must be strictly increasing")
    radius = check_positive("radius", radius)
    direction = as_direction(direction)
    centre = (float(centre[0]), float(centre[1]))
    if not all(map(math.isfinite, centre)):
        raise ValueError(f"centre must be finite, got {centre!r}")
    fit = fit_circle(x, y)
    c = (fit.centre_x, fit.centre_y)
    r = np.hypot(x - c[0], y - c[1])
    worst = float(np.max(np.abs(r - radius)))
    if worst > MAX_RADIAL_FRACTION * radius:
        raise ValueError(
            f"the path is not a circle of R = {radius * 1e3:g} mm: it strays {worst * 1e3:.3g} mm from it "
            f"(closest to the centre {float(r.min()) * 1e3:.3g} mm; the axes lost the reference), so its polar "
            f"angle and the direction of travel are undefined; ISO 230-4 evaluates paths near the nominal circle"
        )
    psi = _progress(x, y, c, direction)
    rate = float(np.polyfit(t - t[0], psi, 1)[0])
    if not rate > 0.0:
        raise ValueError(f"the path does not turn {direction} (mean angular rate {rate:.3g} rad/s)")
    angles, dev = resample_deviation(x, y, c, radius, direction, points)
    lag, gain = _axis_lag(t - t[0], x, y, rate, direction)
    return CircularRun(
        direction=direction,
        nominal_radius=radius,
        nominal_centre=centre,
        angular_rate=rate,
        turns=float((psi.max() - psi.min()) / (2.0 * math.pi)),
        fit=fit,
        angles=angles,
        deviation=dev,
        circular_deviation=float(r.max() - r.min()),
        radial_deviation_max=float(r.max() - radius),
        radial_deviation_min=float(r.min() - radius),
        spikes=find_reversal_spikes(angles, dev, direction, before_deg, after_deg),
        ellipse=fit_ellipse(x, y, c),
        axis_lag=lag,
        axis_gain_ratio=gain,
        lost_motion=lost_motion(angles, dev, direction) if points >= MIN_PLAY_POINTS else (),
    )


def _axis_lag(
    t: FloatArray, x: FloatArray, y: FloatArray, omega: float, direction: Direction
) -> tuple[float, float]:
    """Lag of y behind x (s) and amplitude ratio y/x from LSQ first harmonics A·cos(ωt − ϑ) of x(t) and y(t).

    Ideal CCW: ϑ_y = ϑ_x + π/2 (y = R sin ωt); CW: ϑ_y = ϑ_x − π/2. A lag τ adds ωτ to ϑ_y. The frequency
    starts from the mean angular rate ``omega`` and is refined by minimising the fit residual (variable
    projection, bounded Brent search within ±1 %), since a non-circular path turns at a non-uniform rate.
    """
    require("scipy")
    from scipy.optimize import minimize_scalar

    xy = np.column_stack([x, y])

    def fit(w: float) -> tuple[FloatArray, float]:
        basis = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
        coef, *_ = np.linalg.lstsq(basis, xy, rcond=None)
        return coef, float(np.sum((basis @ coef - xy) ** 2))

    best = minimize_scalar(
        lambda w: fit(w)[1],
        bounds=(0.99 * omega, 1.01 * omega),
        method="bounded",
        options={"xatol": 1e-12 * omega},
    )
    omega = float(best.x)
    coef, _ = fit(omega)
    (ax, ay), (bx, by) = coef[1], coef[2]
    quarter = 0.5 * math.pi if direction == "ccw" else -0.5 * math.pi
    d = math.atan2(by, ay) - math.atan2(bx, ax) - quarter
    d = (d + math.pi) % (2.0 * math.pi) - math.pi
    return d / omega, math.hypot(ay, by) / math.hypot(ax, bx)
