"""The §7 two-axis circular test as the report shows it: per controller the ISO 230-4 tests by feed, the shrink of
the mean radius with feed, the verdicts (:mod:`ballscrew_ros.analysis.circle_claims`) and the polar plots."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ballscrew_ros.analysis.circle_claims import CircleVerdict, by_feed, circle_verdicts
from ballscrew_ros.analysis.dbb import BidirectionalTest, RadiusShrink, radius_shrink
from ballscrew_ros.reporting.drawing import polar_tasks, render_polar


@dataclass(frozen=True)
class CircleSection:
    """§7 two-axis circular test: ``tests[controller][feed index]`` (ascending feed), the shrink of the mean
    radius with feed per controller and direction, the verdicts and the polar plots (PNG bytes per feed)."""

    radius: float
    frequencies_hz: tuple[float, ...]
    rate_hz: float
    source: str
    tests: dict[str, list[BidirectionalTest]]
    shrink: dict[str, dict[str, RadiusShrink]]
    verdicts: list[CircleVerdict]
    polar_png: list[bytes]
    checks: list[dict[str, Any]] = field(default_factory=list)
    """Per recorded circle: the bag against the offline loop (``controller``, ``circle``, ``samples``,
    ``max_dx_um``, ``max_dy_um``, ``same_figures``)."""

    @property
    def feeds(self) -> list[float]:
        """The feed (m/s) of each circle frequency: 2π·f·R."""
        return [f * 2 * math.pi * self.radius for f in self.frequencies_hz]


def circle_section(
    tests: Mapping[str, Sequence[BidirectionalTest]],
    rate_hz: float,
    source: str,
    scale_um: float | None = None,
    checks: Sequence[dict[str, Any]] = (),
    polar_png: Sequence[bytes] | None = None,
) -> CircleSection:
    """Shrink, verdicts and polar plots (one PNG per feed, one panel per controller) of ``tests[controller]`` =
    one :class:`BidirectionalTest` per feed (the same radius and feeds for every controller). ``polar_png``:
    the plots already rendered (:func:`~ballscrew_ros.reporting.drawing.polar_tasks` of the same tests, source
    and scale, in order)."""
    ordered = by_feed(tests)
    first = next(iter(ordered.values()))
    shrink: dict[str, dict[str, RadiusShrink]] = {}
    if len(first) >= 2:
        shrink = {
            c: {d: radius_shrink([getattr(t, d) for t in ts]) for d in ("cw", "ccw")} for c, ts in ordered.items()
        }
    if polar_png is None:
        polar_png = [render_polar(task) for task in polar_tasks(ordered, source, scale_um)]
    elif len(polar_png) != len(first):
        raise ValueError(f"{len(polar_png)} polar plots given for {len(first)} feeds")
    return CircleSection(
        radius=first[0].cw.nominal_radius,
        frequencies_hz=tuple(t.cw.angular_rate / (2 * math.pi) for t in first),
        rate_hz=float(rate_hz),
        source=source,
        tests=ordered,
        shrink=shrink,
        verdicts=circle_verdicts(ordered, shrink),
        polar_png=list(polar_png),
        checks=list(checks),
    )
