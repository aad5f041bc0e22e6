"""ISO 230-4 circular test (Double Ball Bar) analysis of a recorded planar path — the chapter's §7.

A machine (here: two simulated ball-screw axes) follows a nominal circle of radius R about a nominal centre,
clockwise (CW) and counter-clockwise (CCW). The ball bar measures the radial deviation ΔR(φ) of the path, one
value per 0.2° (1800 per turn, §7.1). From it ISO 230-4 defines

- **circular deviation G** — the radial range of one direction's path about its least-squares (LSQ) circle centre;
- **bidirectional circular deviation G(b)** — the radial range of the CW and CCW paths together, about the LSQ
  centre of both;
- **radial deviation F** — the deviation of the path from the nominal radius (here: about the LSQ centre, the
  DBB convention once the set-up offset is removed), reported as F_max / F_min and as the mean radius deviation;
- **circular hysteresis H** — the largest radial difference between the CW and CCW paths.

Beyond the standard's figures it extracts the error signatures §7.2 describes: the *reversal spikes* of stick
motion where one axis stops and reverses (φ = 0°, 180° for x, 90°, 270° for y; Figs 17-19), the
*direction-dependent 45° ellipse* of a servo mismatch (a time lag τ between the axes turns the circle into an
ellipse whose major axis flips between 45° and 135° with the direction; τ follows from the xy term of a fitted
conic and the feedrate), and the *radius shrink with feedrate* (Fig 21: the amplitude of each axis drops as the
feed rises). Everything is SI (m, rad, s); :func:`format_report` prints µm.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

Direction = Literal["cw", "ccw"]
DIRECTIONS: tuple[Direction, Direction] = ("cw", "ccw")

GRID_POINTS = 1800
"""Samples per turn of the resampled radial deviation: one per 0.2°, as a DBB records (§7.1)."""

MIN_POINTS = 16
"""Fewest path samples accepted (the conic fit needs 5; a turn with fewer than 16 points is not a test)."""

MAX_CLOSING_GAP = math.radians(3.6)
"""Largest shortfall of a full turn (rad, 1 %) that the resampling closes by interpolating across it."""

MAX_RADIAL_FRACTION = 0.5
"""Largest radial deviation, as a fraction of R, of a path still analysed as a circle: beyond it the path can pass
the centre, where its polar angle (and the direction check) is meaningless (SMC/FSMC at 4 Hz, R = 1 mm, 1 kHz)."""

REVERSAL_ANGLES: dict[str, tuple[float, float]] = {"x": (0.0, math.pi), "y": (0.5 * math.pi, 1.5 * math.pi)}
"""Polar angles (rad) at which each axis of x = R cos φ, y = R sin φ stops and reverses."""

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------------------------- result types
@dataclass(frozen=True, slots=True)
class CircleFit:
    """Least-squares circle: centre (m), radius (m) and RMS radial residual (m)."""

    centre_x: float
    centre_y: float
    radius: float
    rms_residual: float


@dataclass(frozen=True, slots=True)
class EllipseFit:
    """Conic fitted to the path: A·x² + B·xy + C·y² + D·x + E·y = 1 (coordinates about the LSQ centre).

    ``orientation`` is the major-axis angle (rad, in [0, π)); ``major``/``minor`` are semi-axes (m);
    ``xy_coupling`` = B/(A + C) (for a pure lag δ = ωτ between the axes it is ±sin δ, the sign set by the
    direction); ``scale_ratio`` = √(C/A) = s_x/s_y for a pure axis-scale mismatch.
    """

    orientation: float
    major: float
    minor: float
    xy_coupling: float
    scale_ratio: float

    @property
    def eccentricity_pv(self) -> float:
        """Peak-to-valley radial size of the ellipse, major − minor (m)."""
        return self.major - self.minor


@dataclass(frozen=True, slots=True)
class ReversalSpike:
    """A stick-motion spike at an axis reversal (§7.2, ISO 230-4 'reversal spike', the chapter's Fig 19).

    ``height`` (m, ≥ 0) is the outward peak above the local baseline, ``width`` its full angular width at half
    height (rad), ``peak_angle`` where it peaks (rad); ``depth`` (m, ≤ 0) the deepest inward excursion in the
    same zone (an axis that stops short of the reversal); ``reversal_angle`` the nominal reversal (rad).
    """

    axis: str
    reversal_angle: float
    peak_angle: float
    height: float
    width: float
    depth: float


@dataclass(frozen=True, slots=True)
class CircularRun:
    """ISO 230-4 figures of one direction of a circular test.

    ``angles`` is the uniform polar grid (rad, CCW from +x, 0.2° apart) and ``deviation`` the radial deviation
    ΔR(φ) about the LSQ centre from the nominal radius (m) on it, averaged over the turns recorded.
    ``axis_lag`` (s, > 0: y behind x) and ``axis_gain_ratio`` (y amplitude / x amplitude) compare the first
    harmonics of x(t) and y(t) — a time-domain view of the servo mismatch that needs only one direction.
    """

    direction: Direction
    nominal_radius: float
    nominal_centre: tuple[float, float]
    angular_rate: float
    turns: float
    fit: CircleFit
    angles: FloatArray
    deviation: FloatArray
    circular_deviation: float
    radial_deviation_max: float
    radial_deviation_min: float
    spikes: tuple[ReversalSpike, ...]
    ellipse: EllipseFit
    axis_lag: float
    axis_gain_ratio: float

    @property
    def feed(self) -> float:
        """Feedrate along the path, R·|ω| (m/s)."""
        return self.nominal_radius * self.angular_rate

    @property
    def mean_radius_deviation(self) -> float:
        """LSQ radius − nominal radius (m): < 0 when the circle shrinks (Fig 21)."""
        return self.fit.radius - self.nominal_radius

    @property
    def centre_offset(self) -> tuple[float, float]:
        """LSQ centre − nominal centre (m)."""
        return self.fit.centre_x - self.nominal_centre[0], self.fit.centre_y - self.nominal_centre[1]


@dataclass(frozen=True, slots=True)
class BidirectionalTest:
    """CW + CCW runs of one circle at one feed: G(b), hysteresis H and the servo-mismatch lag.

    ``lag`` τ (s) > 0 means the y axis lags the x axis; ``lag_ellipse`` is the direction-dependent part of the
    45° ellipse (m, peak-to-valley), ``square_ellipse`` the direction-independent part (squareness-like, m).
    """

    cw: CircularRun
    ccw: CircularRun
    fit: CircleFit
    bidirectional_deviation: float
    hysteresis: float
    lag: float
    lag_ellipse: float
    square_ellipse: float


@dataclass(frozen=True, slots=True)
class RadiusShrink:
    """Mean radius deviation against feed (Fig 21): sorted feeds (m/s), deviations (m), fitted slope (s)."""

    feeds: FloatArray
    radius_deviations: FloatArray
    slope: float

    @property
    def shrinks(self) -> bool:
        """True when the radius deviation falls strictly as the feed rises (the chapter's Fig 21 claim)."""
        return bool(self.feeds.size >= 2 and np.all(np.diff(self.radius_deviations) < 0.0))


# ------------------------------------------------------------------------------------------------ validation
def _as_path(name: str, values: ArrayLike) -> FloatArray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    if arr.size < MIN_POINTS:
        raise ValueError(f"{name} has {arr.size} samples; a circular test needs at least {MIN_POINTS}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise ValueError(f"{name} contains {bad} non-finite value(s)")
    return arr


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return value


def _direction(direction: str) -> Direction:
    d = str(direction).lower()
    if d not in DIRECTIONS:
        raise ValueError(f"direction must be 'cw' or 'ccw', got {direction!r}")
    return d  # type: ignore[return-value]


# ---------------------------------------------------------------------------------------------------- fits
def fit_circle(x: ArrayLike, y: ArrayLike) -> CircleFit:
    """Algebraic least-squares circle (Kåsa): x² + y² = 2a·x + 2b·y + c solved with ``numpy.linalg.lstsq``.

    Exact for points on a circle; for the small deviations of a circular test it equals the ISO 230-4 LSQ
    circle to second order. Coordinates are centred on their mean first for conditioning.
    """
    x = _as_path("x", x)
    y = _as_path("y", y)
    if x.shape != y.shape:
        raise ValueError(f"x and y differ in length: {x.size} vs {y.size}")
    x0, y0 = float(np.mean(x)), float(np.mean(y))
    u, v = x - x0, y - y0
    scale = float(np.sqrt(np.mean(u * u + v * v)))
    if not scale > 0.0:
        raise ValueError("the path is a single point; no circle can be fitted")
    u, v = u / scale, v / scale
    design = np.column_stack([2.0 * u, 2.0 * v, np.ones_like(u)])
    (a, b, c), *_ = np.linalg.lstsq(design, u * u + v * v, rcond=None)
    r2 = c + a * a + b * b
    if not r2 > 0.0:
        raise ValueError("the path is degenerate (collinear points); no circle can be fitted")
    cx, cy, radius = x0 + a * scale, y0 + b * scale, math.sqrt(r2) * scale
    resid = np.hypot(x - cx, y - cy) - radius
    return CircleFit(float(cx), float(cy), float(radius), float(np.sqrt(np.mean(resid * resid))))


def fit_ellipse(x: ArrayLike, y: ArrayLike, centre: tuple[float, float]) -> EllipseFit:
    """Least-squares conic A·u² + B·uv + C·v² + D·u + E·v = 1 in u = x − x_c, v = y − y_c (``lstsq``).

    Semi-axes from the eigenvalues of [[A, B/2], [B/2, C]] after moving to the conic's own centre.
    """
    x = _as_path("x", x)
    y = _as_path("y", y)
    u, v = x - centre[0], y - centre[1]
    scale = float(np.sqrt(np.mean(u * u + v * v)))
    if not scale > 0.0:
        raise ValueError("the path is a single point; no ellipse can be fitted")
    u, v = u / scale, v / scale
    design = np.column_stack([u * u, u * v, v * v, u, v])
    (A, B, C, D, E), *_ = np.linalg.lstsq(design, np.ones_like(u), rcond=None)
    M = np.array([[A, 0.5 * B], [0.5 * B, C]])
    lam, vec = np.linalg.eigh(M)
    if not lam[0] > 0.0:
        raise ValueError("the path is not elliptical (fitted conic is not an ellipse)")
    c = -0.5 * np.linalg.solve(M, np.array([D, E]))
    k = 1.0 + float(c @ M @ c)
    semi = np.sqrt(k / lam) * scale  # lam ascending -> semi descending: semi[0] is the major semi-axis
    major_dir = vec[:, 0]
    orientation = math.atan2(major_dir[1], major_dir[0]) % math.pi
    return EllipseFit(
        orientation=float(orientation),
        major=float(semi[0]),
        minor=float(semi[1]),
        xy_coupling=float(B / (A + C)),
        scale_ratio=float(math.sqrt(C / A)) if A > 0.0 and C > 0.0 else math.nan,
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
    x = _as_path("x", x)
    y = _as_path("y", y)
    if points < 8:
        raise ValueError(f"points must be >= 8, got {points}")
    direction = _direction(direction)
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
def _angle_diff(a: FloatArray, b: float) -> FloatArray:
    return (a - b + math.pi) % (2.0 * math.pi) - math.pi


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
    sign = 1.0 if _direction(direction) == "ccw" else -1.0
    if not (0.0 <= before_deg < 45.0 and 0.0 < after_deg < 45.0):
        raise ValueError(f"need 0 <= before_deg < 45 and 0 < after_deg < 45, got {before_deg!r}, {after_deg!r}")
    before, after = math.radians(before_deg), math.radians(after_deg)
    revs = [(axis, a) for axis, pair in REVERSAL_ANGLES.items() for a in pair]
    offsets = {a: sign * _angle_diff(angles, a) for _, a in revs}  # along the travel, in [−π, π)
    zones = {a: (d >= -before) & (d <= after) for a, d in offsets.items()}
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
    t = _as_path("t", t)
    x = _as_path("x", x)
    y = _as_path("y", y)
    if not (t.shape == x.shape == y.shape):
        raise ValueError(f"t, x, y differ in length: {t.size}, {x.size}, {y.size}")
    if not np.all(np.diff(t) > 0.0):
        raise ValueError("t must be strictly increasing")
    radius = _positive("radius", radius)
    direction = _direction(direction)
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
    )


def _axis_lag(
    t: FloatArray, x: FloatArray, y: FloatArray, omega: float, direction: Direction
) -> tuple[float, float]:
    """Lag of y behind x (s) and amplitude ratio y/x from LSQ first harmonics A·cos(ωt − ϑ) of x(t) and y(t).

    Ideal CCW: ϑ_y = ϑ_x + π/2 (y = R sin ωt); CW: ϑ_y = ϑ_x − π/2. A lag τ adds ωτ to ϑ_y. The frequency
    starts from the mean angular rate ``omega`` and is refined by minimising the fit residual (variable
    projection, bounded Brent search within ±1 %), since a non-circular path turns at a non-uniform rate.
    """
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


def analyse_bidirectional(
    cw: CircularRun, ccw: CircularRun, cw_path: tuple[ArrayLike, ArrayLike], ccw_path: tuple[ArrayLike, ArrayLike]
) -> BidirectionalTest:
    """G(b), hysteresis H and the servo-mismatch lag from a CW and a CCW run of the same circle and feed.

    G(b) is the radial range of both paths about the LSQ centre of their union. A lag τ of y behind x makes
    the CCW path x² + y² + 2 sin(ωτ)·xy = R² cos²(ωτ) and the CW path the same with −sin: so
    sin(ωτ) = (k_ccw − k_cw)/2 with k = B/(A + C) of the fitted conics, and τ = asin(…)/ω.
    """
    if cw.direction != "cw" or ccw.direction != "ccw":
        raise ValueError(f"need a cw and a ccw run, got {cw.direction!r} and {ccw.direction!r}")
    if not math.isclose(cw.nominal_radius, ccw.nominal_radius, rel_tol=1e-9):
        raise ValueError(f"runs have different nominal radii: {cw.nominal_radius} vs {ccw.nominal_radius}")
    if not math.isclose(cw.angular_rate, ccw.angular_rate, rel_tol=0.01):
        raise ValueError(f"runs have different feeds: {cw.feed:.6g} vs {ccw.feed:.6g} m/s")
    xs = np.concatenate([_as_path("cw x", cw_path[0]), _as_path("ccw x", ccw_path[0])])
    ys = np.concatenate([_as_path("cw y", cw_path[1]), _as_path("ccw y", ccw_path[1])])
    fit = fit_circle(xs, ys)
    c = (fit.centre_x, fit.centre_y)
    r = np.hypot(xs - c[0], ys - c[1])
    _, dev_cw = resample_deviation(*cw_path, c, cw.nominal_radius, "cw", cw.angles.size)
    _, dev_ccw = resample_deviation(*ccw_path, c, ccw.nominal_radius, "ccw", ccw.angles.size)
    omega = 0.5 * (cw.angular_rate + ccw.angular_rate)
    k_cw, k_ccw = cw.ellipse.xy_coupling, ccw.ellipse.xy_coupling
    s = float(np.clip(0.5 * (k_ccw - k_cw), -1.0, 1.0))
    radius = cw.nominal_radius
    return BidirectionalTest(
        cw=cw,
        ccw=ccw,
        fit=fit,
        bidirectional_deviation=float(r.max() - r.min()),
        hysteresis=float(np.max(np.abs(dev_cw - dev_ccw))),
        lag=math.asin(s) / omega,
        lag_ellipse=radius * abs(s),
        square_ellipse=radius * abs(0.5 * (k_ccw + k_cw)),
    )


def radius_shrink(runs: Sequence[CircularRun]) -> RadiusShrink:
    """Mean radius deviation against feed (the chapter's Fig 21 claim): sorted by feed, with a LSQ slope."""
    if len(runs) < 2:
        raise ValueError(f"need runs at two or more feeds, got {len(runs)}")
    feeds = np.array([r.feed for r in runs])
    devs = np.array([r.mean_radius_deviation for r in runs])
    order = np.argsort(feeds)
    feeds, devs = feeds[order], devs[order]
    if np.ptp(feeds) <= 0.0:
        raise ValueError("all runs have the same feed; a shrink against feed needs different feeds")
    return RadiusShrink(feeds, devs, float(np.polyfit(feeds, devs, 1)[0]))


# ------------------------------------------------------------------------------------------------ printing
def format_report(test: BidirectionalTest, title: str = "") -> str:
    """ISO 230-4 table of a bidirectional test, deviations in µm, angles in degrees, lag in ms.

    Spike rows give outward height (µm) / width at half height (°) / inward dip (µm) per direction.
    """
    um = 1e6
    lines = [title] if title else []
    lines.append(
        f"R = {test.cw.nominal_radius * 1e3:g} mm, feed = {test.cw.feed * 6e4:.1f} mm/min "
        f"({test.cw.angular_rate / (2 * math.pi):.4g} Hz)"
    )
    lines.append(f"{'':22}{'CW':>21}{'CCW':>21}")
    rows = [
        ("circular deviation G [µm]", lambda r: r.circular_deviation * um),
        ("mean radius dev. [µm]", lambda r: r.mean_radius_deviation * um),
        ("F max / min [µm]", None),
        ("centre offset x [µm]", lambda r: r.centre_offset[0] * um),
        ("centre offset y [µm]", lambda r: r.centre_offset[1] * um),
        ("ellipse major-minor [µm]", lambda r: r.ellipse.eccentricity_pv * um),
        ("ellipse orientation [°]", lambda r: math.degrees(r.ellipse.orientation)),
        ("y lag, 1st harmonic [ms]", lambda r: r.axis_lag * 1e3),
        ("y/x gain - 1 [ppm]", lambda r: (r.axis_gain_ratio - 1.0) * 1e6),
    ]
    for name, f in rows:
        if f is None:
            cells = "".join(
                f"{f'{r.radial_deviation_max * um:+.2f}/{r.radial_deviation_min * um:+.2f}':>21}"
                for r in (test.cw, test.ccw)
            )
            lines.append(f"{name:<22}{cells}")
            continue
        lines.append(f"{name:<30}{f(test.cw):>13.3f}{f(test.ccw):>21.3f}")
    for sp, other in zip(test.cw.spikes, test.ccw.spikes, strict=True):
        cells = "".join(
            f"{f'{s.height * um:.2f}/{math.degrees(s.width):.1f}/{s.depth * um:.2f}':>21}" for s in (sp, other)
        )
        lines.append(f"{f'spike {sp.axis}{math.degrees(sp.reversal_angle):4.0f}° h/w°/dip':<22}{cells}")
    lines.append(
        f"bidirectional G(b) = {test.bidirectional_deviation * um:.3f} µm, "
        f"hysteresis H = {test.hysteresis * um:.3f} µm"
    )
    lines.append(
        f"servo mismatch from the 45° ellipse: lag y behind x = {test.lag * 1e3:+.4f} ms "
        f"({test.lag_ellipse * um:.3f} µm CW/CCW-dependent, {test.square_ellipse * um:.3f} µm independent)"
    )
    return "\n".join(lines)


def format_shrink(shrink: RadiusShrink) -> str:
    """Radius deviation against feed, one line per feed (mm/min, µm)."""
    lines = [f"{'feed [mm/min]':>14}{'ΔR mean [µm]':>14}"]
    lines += [
        f"{f * 6e4:>14.1f}{d * 1e6:>14.3f}" for f, d in zip(shrink.feeds, shrink.radius_deviations, strict=True)
    ]
    lines.append(f"slope {shrink.slope * 1e6 / 6e4:.4g} µm per mm/min; shrinks as feed rises: {shrink.shrinks}")
    return "\n".join(lines)
