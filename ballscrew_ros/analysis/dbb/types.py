"""Result types, grid constants and input checks of the ISO 230-4 circular test analysis (the chapter's §7).

The figures themselves are computed in :mod:`ballscrew_ros.analysis.dbb.fit` (LSQ circle and conic),
:mod:`ballscrew_ros.analysis.dbb.run` (one direction: ΔR(φ), G, F, reversal spikes, axis lag) and
:mod:`ballscrew_ros.analysis.dbb.bidirectional` (CW + CCW: G(b), H, servo-mismatch lag; radius shrink, Fig 21).
Everything is SI (m, rad, s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ballscrew_ros import bounds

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
class AxisPlay:
    """Lost motion of one axis (m; :mod:`ballscrew_ros.analysis.dbb.backlash`): ``backlash`` b (> 0: the table
    trails its drive, an outward step of ΔR at the axis' own reversals) and ``lateral_play`` p (the axis' own
    position jumping where the other axis reverses, > 0 against that axis' travel; NaN from one direction alone,
    where it cannot be told from stick motion)."""

    axis: str
    backlash: float
    lateral_play: float


@dataclass(frozen=True, slots=True)
class CircularRun:
    """ISO 230-4 figures of one direction of a circular test.

    ``angles`` is the uniform polar grid (rad, CCW from +x, 0.2° apart) and ``deviation`` the radial deviation
    ΔR(φ) about the LSQ centre from the nominal radius (m) on it, averaged over the turns recorded.
    ``lost_motion`` is the (x, y) backlash of :func:`ballscrew_ros.analysis.dbb.backlash.lost_motion`.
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
    lost_motion: tuple[AxisPlay, ...] = ()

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
    45° ellipse (m, peak-to-valley), ``square_ellipse`` the direction-independent part (squareness-like, m);
    ``lost_motion`` the (x, y) backlash (mean of the two directions) and lateral play (from the pair).
    """

    cw: CircularRun
    ccw: CircularRun
    fit: CircleFit
    bidirectional_deviation: float
    hysteresis: float
    lag: float
    lag_ellipse: float
    square_ellipse: float
    lost_motion: tuple[AxisPlay, ...] = ()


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
def as_path(name: str, values: ArrayLike) -> FloatArray:
    """``values`` as a finite 1-D float array of >= :data:`MIN_POINTS` samples (ValueError naming ``name``)."""
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    if arr.size < MIN_POINTS:
        raise ValueError(f"{name} has {arr.size} samples; a circular test needs at least {MIN_POINTS}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise ValueError(f"{name} contains {bad} non-finite value(s)")
    return arr


def check_positive(name: str, value: float) -> float:
    """``value`` as a finite float > 0 (ValueError naming ``name``)."""
    value = float(value)
    bounds.positive(name, value)
    return value


def travel_offsets(angles: ArrayLike, direction: Direction) -> dict[float, FloatArray]:
    """Per reversal angle of :data:`REVERSAL_ANGLES`: each of ``angles``' offset from it along the travel (rad,
    in [−π, π); > 0 after the reversal in the commanded direction)."""
    phi = np.asarray(angles, dtype=float)
    sign = 1.0 if as_direction(direction) == "ccw" else -1.0
    revs = [a for pair in REVERSAL_ANGLES.values() for a in pair]
    return {a: sign * ((phi - a + math.pi) % (2.0 * math.pi) - math.pi) for a in revs}


def reversal_zones(
    angles: ArrayLike, direction: Direction, before_deg: float = 10.0, after_deg: float = 35.0
) -> dict[float, NDArray[np.bool_]]:
    """Per reversal angle: the mask of ``angles`` from ``before_deg`` before to ``after_deg`` after it along the
    travel, where a reversal's transients live (stick-motion spikes, the crossing of a deadband)."""
    if not (0.0 <= before_deg < 45.0 and 0.0 < after_deg < 45.0):
        raise ValueError(f"need 0 <= before_deg < 45 and 0 < after_deg < 45, got {before_deg!r}, {after_deg!r}")
    before, after = math.radians(before_deg), math.radians(after_deg)
    return {a: (d >= -before) & (d <= after) for a, d in travel_offsets(angles, direction).items()}


def as_direction(direction: str) -> Direction:
    """'cw' or 'ccw' (any case) as a :data:`Direction` (ValueError otherwise)."""
    d = str(direction).lower()
    if d not in DIRECTIONS:
        raise ValueError(f"direction must be 'cw' or 'ccw', got {direction!r}")
    return d  # type: ignore[return-value]
