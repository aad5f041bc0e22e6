"""The report's §7 section (:func:`circle_block`): the verdicts, the ISO 230-4 figures per controller and feed,
the recorded circles against the offline loop, and the polar plots."""

from __future__ import annotations

import math

from ballscrew_ros.analysis.circle_claims import MM_PER_MIN
from ballscrew_ros.analysis.dbb import GRID_POINTS
from ballscrew_ros.reporting.cells import format_figures
from ballscrew_ros.reporting.circle_summary import CircleSection
from ballscrew_ros.reporting.document import Image, Paragraph, Section, Table
from ballscrew_ros.reporting.records import UM

FIGURE_HEADER = ("controller", "feed mm/min", "G CW µm", "G CCW µm", "G(b) µm", "H µm", "mean ΔR CW µm",
                 "mean ΔR CCW µm", "max spike µm", "lag y–x ms")  # fmt: skip
CHECK_HEADER = ("controller", "circle", "samples", "max |Δx| µm", "max |Δy| µm", "same ISO 230-4 figures")


def _figures(circle: CircleSection) -> Table:
    body = []
    for c, ts in circle.tests.items():
        for t in ts:
            spikes = [max(sp.height, -sp.depth) for r in (t.cw, t.ccw) for sp in r.spikes]
            lengths = (t.cw.circular_deviation, t.ccw.circular_deviation, t.bidirectional_deviation, t.hysteresis,
                       t.cw.mean_radius_deviation, t.ccw.mean_radius_deviation)  # fmt: skip
            body.append([c, f"{t.cw.feed * MM_PER_MIN:.0f}", *(v * UM for v in lengths),
                         max(spikes) * UM if spikes else math.nan, t.lag * 1e3])  # fmt: skip
    return Table(FIGURE_HEADER, body, "metrics")


def circle_block(circle: CircleSection) -> Section:
    """§7: how the circles were run, the verdicts, the figures, the recorded-vs-offline checks, the polar plots."""
    sec = Section("§7 two-axis circular test (ISO 230-4, double ball bar)", "circle")
    feeds = ", ".join(f"{f * MM_PER_MIN:.0f}" for f in circle.feeds)
    sec.add(Paragraph(
        f"Two independent axes (x, y: own plant and own controller each) track x = R cos ωt, y = ±R sin ωt, "
        f"R = {circle.radius * 1e3:g} mm, CW and CCW, feeds {feeds} mm/min, {circle.source}; after the run-in, "
        f"one analysed turn resampled at {360 / GRID_POINTS:g}° ({GRID_POINTS} points, §7.1)."
    ))  # fmt: skip
    header = ["statement", *(c.upper() for c in circle.tests), "verdict", "figures"]
    body = [[v.statement, *(v.per_controller.get(c, "–") for c in circle.tests), v.shown,
             format_figures(v.figures)] for v in circle.verdicts]  # fmt: skip
    sec.add(Table(header, body, "claims"), _figures(circle))
    if circle.checks:
        sec.add(Paragraph(
            "Each recorded circle (one bag per direction and feed, both axes) against the same circle run offline "
            f"(ballscrew_ros.studies.circle.simulate_circle: two independent {circle.rate_hz / 1e3:g} kHz "
            "loops): in lockstep the graph must reproduce the path exactly, and with it every ISO 230-4 figure."
        ))  # fmt: skip
        keys = ("controller", "circle", "samples", "max_dx_um", "max_dy_um")
        rows = [[*(k[n] for n in keys), "yes" if k["same_figures"] else "no"] for k in circle.checks]
        sec.add(Table(CHECK_HEADER, rows))
        exact = sum(1 for k in circle.checks if k["max_dx_um"] == 0.0 and k["max_dy_um"] == 0.0)
        sec.add(Paragraph(f"{exact} of {len(circle.checks)} recorded circles equal the offline loop exactly."))
    for i, (png, f) in enumerate(zip(circle.polar_png, circle.feeds, strict=True)):
        alt = f"DBB polar plot, {f * MM_PER_MIN:.0f} mm/min, CW (blue) and CCW (red)"
        sec.add(Image(f"dbb_{i}.png", png, alt))
    return sec
