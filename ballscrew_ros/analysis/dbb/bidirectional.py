"""ISO 230-4 figures of a CW + CCW pair (§7): bidirectional deviation G(b), hysteresis H, the servo-mismatch lag
from the direction-dependent 45° ellipse, each axis' backlash and lateral play, and the radius shrink against
feed over several runs (Fig 21)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ballscrew_ros.analysis.dbb.backlash import bidirectional_lost_motion
from ballscrew_ros.analysis.dbb.fit import fit_circle
from ballscrew_ros.analysis.dbb.run import resample_deviation
from ballscrew_ros.analysis.dbb.types import BidirectionalTest, CircularRun, RadiusShrink, as_path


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
    xs = np.concatenate([as_path("cw x", cw_path[0]), as_path("ccw x", ccw_path[0])])
    ys = np.concatenate([as_path("cw y", cw_path[1]), as_path("ccw y", ccw_path[1])])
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
        lost_motion=bidirectional_lost_motion(cw.angles, cw.deviation, ccw.deviation)
        if cw.lost_motion and ccw.lost_motion
        else (),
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
