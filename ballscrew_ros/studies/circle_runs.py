"""Sets of circle runs (chapter §7): read from bags or ``.npz``, simulated, paired CW/CCW and reported.

Runs are grouped by :func:`run_key` (controller, radius, frequency); a group with both directions is analysed
as one bidirectional ISO 230-4 test (G(b), H, servo-mismatch lag), a lone direction alone. :func:`report_runs`
prints the tables and, over several feeds, the radius shrink against feed per controller (Fig 21).
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ballscrew_ros.analysis.dbb.bidirectional import radius_shrink
from ballscrew_ros.analysis.dbb.format import format_report, format_shrink, format_single
from ballscrew_ros.analysis.dbb.types import DIRECTIONS, BidirectionalTest, CircularRun
from ballscrew_ros.studies.circle import (
    CirclePath,
    analyse_circle,
    bidirectional,
    circle_from_axes,
    circle_namespaces,
    load_circle,
    simulate_circle,
)

if TYPE_CHECKING:
    from ballscrew_ros.bag.load import Run

RunKey = tuple[str, float, float]
"""(controller, radius in µm rounded to 1 nm, frequency in Hz rounded to 1 µHz) of a run: its CW/CCW group."""

Result = BidirectionalTest | CircularRun
"""The analysis of one group: a CW/CCW pair, or a lone direction."""


def load_runs(path: str, settle: float | None = None) -> list[CirclePath]:
    """The circle runs of an ``.npz`` (:meth:`CirclePath.save`) or a bag: one per axis pair ``P/x``, ``P/y``
    (``/x`` and ``/y``, or ``/ccw_1hz/x`` and ``/ccw_1hz/y`` … of a graph that ran several circles)."""
    if path.endswith(".npz"):
        run = load_circle(path)
        if settle is not None:
            run = dataclasses.replace(run, settle=float(settle))
        return [run]
    from ballscrew_ros.bag.load import load, namespaces

    spaces = namespaces(path)
    prefixes = circle_namespaces(spaces)
    if not prefixes:
        raise ValueError(f"{path}: a circular test needs an x and a y axis (/x and /y), the bag has {spaces}")
    return [circle_of_axes(load(path, f"{prefix}/x"), load(path, f"{prefix}/y"), settle) for prefix in prefixes]


def circle_of_axes(ax: Run, ay: Run, settle: float | None = None) -> CirclePath:
    """The circle run of two recorded axes (:func:`circle_from_axes` of their travel, reference and torque)."""
    return circle_from_axes(
        ax.t, ax.x, ax.x_r, ay.t, ay.x, ay.x_r, ax.controller, settle, torque_x=ax.torque, torque_y=ay.torque
    )


def load_run(path: str, settle: float | None = None) -> CirclePath:
    """The one circle run of ``path`` (ValueError if it holds several: use :func:`load_runs`)."""
    runs = load_runs(path, settle)
    if len(runs) != 1:
        raise ValueError(f"{path} holds {len(runs)} circles; use load_runs")
    return runs[0]


def simulate_runs(
    controllers: Sequence[str],
    radius_mm: float,
    frequencies_hz: Sequence[float],
    rate_hz: float = 1000.0,
    settle: float | None = None,
    save: Path | None = None,
) -> list[CirclePath]:
    """CW and CCW circles of every controller and frequency offline (:func:`simulate_circle`); with ``save`` each
    run is also written to ``save/<controller>_R<r>mm_<f>Hz_<dir>.npz``."""
    runs = []
    for ctl in controllers:
        for f in frequencies_hz:
            for direction in DIRECTIONS:
                run = simulate_circle(ctl, radius_mm, f, direction, rate_hz=rate_hz, settle=settle)
                runs.append(run)
                if save is not None:
                    save.mkdir(parents=True, exist_ok=True)
                    run.save(save / f"{ctl}_R{radius_mm:g}mm_{f:g}Hz_{direction}.npz")
    return runs


def run_key(run: CirclePath) -> RunKey:
    """The group of ``run``: runs of one key are the two directions of one test."""
    return run.controller, round(run.radius * 1e6, 3), round(run.frequency_hz, 6)


def analyse_runs(runs: list[CirclePath]) -> dict[RunKey, Result]:
    """Pair CW/CCW runs of the same controller, radius and frequency; a lone direction is analysed alone."""
    groups: dict[RunKey, dict[str, CirclePath]] = defaultdict(dict)
    for run in runs:
        groups[run_key(run)][run.direction] = run
    out: dict[RunKey, Result] = {}
    for key, pair in groups.items():
        if len(pair) == 2:
            out[key] = bidirectional(pair["cw"], pair["ccw"])
        else:
            (only,) = pair.values()
            out[key] = analyse_circle(only)
    return out


def report_runs(results: dict[RunKey, Result]) -> str:
    """The ISO 230-4 tables, then the radius shrink against feed per controller and radius."""
    blocks = []
    for (ctl, _, _), res in sorted(results.items()):
        title = f"== {ctl}"
        blocks.append(
            format_report(res, title) if isinstance(res, BidirectionalTest) else f"{title}\n{format_single(res)}"
        )
    by_circle: dict[tuple[str, float], list[CircularRun]] = defaultdict(list)
    for (ctl, radius, _), res in results.items():
        by_circle[ctl, radius] += [res.cw, res.ccw] if isinstance(res, BidirectionalTest) else [res]
    for (ctl, radius), runs in sorted(by_circle.items()):
        for direction in DIRECTIONS:
            same = [r for r in runs if r.direction == direction]
            if len({round(r.feed, 12) for r in same}) >= 2:
                blocks.append(
                    f"== {ctl}: radius shrink with feed, R = {radius * 1e-3:g} mm, {direction.upper()} (Fig 21)\n"
                    + format_shrink(radius_shrink(same))
                )
    return "\n\n".join(blocks)


def plot_runs(results: dict[RunKey, Result], out: Path) -> list[Path]:
    """Polar ΔR plots: one PNG per (radius, frequency), one panel per controller; returns the written paths
    (``out`` itself for one circle, else ``out`` with ``_R<r>mm_<f>Hz`` added to its stem)."""
    from ballscrew_ros.analysis.dbb.plot import dbb_png

    by_feed: dict[tuple[float, float], dict[str, Result]] = defaultdict(dict)
    for (ctl, radius, freq), res in sorted(results.items()):
        by_feed[radius, freq][ctl] = res
    written = []
    out.parent.mkdir(parents=True, exist_ok=True)
    multiple = len(by_feed) > 1
    for (radius, freq), panels in by_feed.items():
        target = out.with_name(f"{out.stem}_R{radius * 1e-3:g}mm_{freq:g}Hz{out.suffix}") if multiple else out
        dbb_png(panels, target, title=f"ISO 230-4 circular test, R = {radius * 1e-3:g} mm, {freq:g} Hz")
        written.append(target)
    return written
