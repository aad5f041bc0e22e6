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

The package gathers the public names of the analysis; they live in :mod:`~ballscrew_ros.analysis.dbb.types`
(result types, grid constants), :mod:`~ballscrew_ros.analysis.dbb.fit` (LSQ circle and conic),
:mod:`~ballscrew_ros.analysis.dbb.run` (one direction), :mod:`~ballscrew_ros.analysis.dbb.bidirectional`
(CW + CCW, radius shrink) and :mod:`~ballscrew_ros.analysis.dbb.format` (text tables); the figure
(:mod:`~ballscrew_ros.analysis.dbb.plot`) and the backlash reading of a path
(:mod:`~ballscrew_ros.analysis.dbb.backlash`) are imported where they are used.
"""

from ballscrew_ros.analysis.dbb.bidirectional import analyse_bidirectional, radius_shrink
from ballscrew_ros.analysis.dbb.fit import fit_circle, fit_ellipse
from ballscrew_ros.analysis.dbb.format import format_report, format_shrink, format_single
from ballscrew_ros.analysis.dbb.run import analyse_run, find_reversal_spikes, resample_deviation
from ballscrew_ros.analysis.dbb.types import (
    DIRECTIONS,
    GRID_POINTS,
    MAX_CLOSING_GAP,
    MAX_RADIAL_FRACTION,
    MIN_POINTS,
    REVERSAL_ANGLES,
    BidirectionalTest,
    CircleFit,
    CircularRun,
    Direction,
    EllipseFit,
    RadiusShrink,
    ReversalSpike,
)

__all__ = [
    "DIRECTIONS",
    "GRID_POINTS",
    "MAX_CLOSING_GAP",
    "MAX_RADIAL_FRACTION",
    "MIN_POINTS",
    "REVERSAL_ANGLES",
    "BidirectionalTest",
    "CircleFit",
    "CircularRun",
    "Direction",
    "EllipseFit",
    "RadiusShrink",
    "ReversalSpike",
    "analyse_bidirectional",
    "analyse_run",
    "find_reversal_spikes",
    "fit_circle",
    "fit_ellipse",
    "format_report",
    "format_shrink",
    "format_single",
    "radius_shrink",
    "resample_deviation",
]
