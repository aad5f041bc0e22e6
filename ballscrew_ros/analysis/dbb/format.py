"""Text tables of the ISO 230-4 circular test (§7): deviations in µm, angles in degrees, feeds in mm/min."""

from __future__ import annotations

import math
from typing import Any

from ballscrew_ros.analysis.dbb.types import AxisPlay, BidirectionalTest, CircularRun, RadiusShrink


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
    if test.lost_motion:
        lines.append(format_lost_motion(test.lost_motion))
    return "\n".join(lines)


def format_lost_motion(play: tuple[AxisPlay, ...]) -> str:
    """One line: each axis' backlash and lateral play (µm; play only from a CW + CCW pair)."""
    cells = []
    for p in play:
        lateral = "" if math.isnan(p.lateral_play) else f", lateral play {p.lateral_play * 1e6:+.3f}"
        cells.append(f"{p.axis} backlash {p.backlash * 1e6:+.3f}{lateral}")
    return "lost motion [µm]: " + "; ".join(cells)


def format_shrink(shrink: RadiusShrink) -> str:
    """Radius deviation against feed, one line per feed (mm/min, µm)."""
    lines = [f"{'feed [mm/min]':>14}{'ΔR mean [µm]':>14}"]
    lines += [
        f"{f * 6e4:>14.1f}{d * 1e6:>14.3f}" for f, d in zip(shrink.feeds, shrink.radius_deviations, strict=True)
    ]
    lines.append(f"slope {shrink.slope * 1e6 / 6e4:.4g} µm per mm/min; shrinks as feed rises: {shrink.shrinks}")
    return "\n".join(lines)


def format_single(run: CircularRun) -> str:
    """One direction alone (no CW/CCW pair): G, mean radius deviation, F max/min (µm) and the reversal spikes
    as outward height (µm) / width at half height (°)."""
    um = 1e6
    spikes = ", ".join(
        f"{sp.axis}{math.degrees(sp.reversal_angle):.0f}° {sp.height * um:.2f}/{math.degrees(sp.width):.1f}°"
        for sp in run.spikes
    )
    return (
        f"R = {run.nominal_radius * 1e3:g} mm, feed = {run.feed * 6e4:.1f} mm/min, {run.direction.upper()} only\n"
        f"G = {run.circular_deviation * um:.3f} µm, mean radius dev. = {run.mean_radius_deviation * um:.3f} µm, "
        f"F max/min = {run.radial_deviation_max * um:+.2f}/{run.radial_deviation_min * um:+.2f} µm\n"
        f"spikes h[µm]/w: {spikes}" + (f"\n{format_lost_motion(run.lost_motion)}" if run.lost_motion else "")
    )


def _lost(entry: BidirectionalTest | CircularRun) -> dict[str, AxisPlay]:
    return {p.axis: p for p in entry.lost_motion}


def summary_record(
    controller: str, entry: BidirectionalTest | CircularRun, frequency_hz: float | None = None
) -> dict[str, Any]:
    """One test as a flat dict at the edge (µm, ms, mm, mm/min, Hz): the commanded ``frequency_hz`` (default:
    the measured turn rate) and its feed 2πR·f, G per direction, G(b), H, mean radius deviation, y lag, each
    axis' backlash and lateral play; None where a lone direction has no figure."""
    um = 1e6
    runs = {r.direction: r for r in ((entry.cw, entry.ccw) if isinstance(entry, BidirectionalTest) else (entry,))}
    first = next(iter(runs.values()))
    pair = isinstance(entry, BidirectionalTest)
    play = _lost(entry)
    frequency = first.angular_rate / (2.0 * math.pi) if frequency_hz is None else float(frequency_hz)
    return {
        "controller": controller,
        "radius_mm": first.nominal_radius * 1e3,
        "frequency_hz": frequency,
        "feed_mm_min": 2.0 * math.pi * first.nominal_radius * frequency * 6e4,
        "directions": sorted(runs),
        "g_cw_um": runs["cw"].circular_deviation * um if "cw" in runs else None,
        "g_ccw_um": runs["ccw"].circular_deviation * um if "ccw" in runs else None,
        "g_bidirectional_um": entry.bidirectional_deviation * um if pair else None,
        "hysteresis_um": entry.hysteresis * um if pair else None,
        "mean_radius_deviation_um": sum(r.mean_radius_deviation for r in runs.values()) / len(runs) * um,
        "y_lag_ms": (entry.lag if pair else first.axis_lag) * 1e3,
        "backlash_x_um": play["x"].backlash * um if "x" in play else None,
        "backlash_y_um": play["y"].backlash * um if "y" in play else None,
        "lateral_play_x_um": play["x"].lateral_play * um if "x" in play else None,
        "lateral_play_y_um": play["y"].lateral_play * um if "y" in play else None,
    }


SUMMARY_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("controller", "controller", "s"),
    ("radius_mm", "R mm", "g"),
    ("frequency_hz", "f Hz", ".4g"),
    ("feed_mm_min", "feed mm/min", ".1f"),
    ("g_cw_um", "G CW µm", ".2f"),
    ("g_ccw_um", "G CCW µm", ".2f"),
    ("g_bidirectional_um", "G(b) µm", ".2f"),
    ("hysteresis_um", "H µm", ".2f"),
    ("mean_radius_deviation_um", "ΔR mean µm", ".2f"),
    ("y_lag_ms", "y lag ms", ".4f"),
    ("backlash_x_um", "backl. x µm", ".2f"),
    ("backlash_y_um", "backl. y µm", ".2f"),
)
"""(record key, header, format) of the summary table's columns."""


def format_summary(records: list[dict[str, Any]]) -> str:
    """The summary table of :func:`summary_record` rows, one line per test (``-``: no such figure)."""

    def cell(value: Any, fmt: str) -> str:
        if value is None or (isinstance(value, float) and not math.isfinite(value)):
            return "-"
        return format(value, fmt)

    rows = [[h for _, h, _ in SUMMARY_COLUMNS]]
    rows += [[cell(r[k], fmt) for k, _, fmt in SUMMARY_COLUMNS] for r in records]
    widths = [max(len(row[i]) for row in rows) for i in range(len(SUMMARY_COLUMNS))]

    def line(row: list[str]) -> str:
        return "  ".join(
            c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths, strict=True))
        )

    return "\n".join(line(row) for row in rows)


def shrink_record(controller: str, radius: float, direction: str, shrink: RadiusShrink) -> dict[str, Any]:
    """The radius shrink against feed (Fig 21) of one controller, radius (m) and direction, at the edge."""
    return {
        "controller": controller,
        "radius_mm": radius * 1e3,
        "direction": direction,
        "feeds_mm_min": [float(f) * 6e4 for f in shrink.feeds],
        "mean_radius_deviations_um": [float(d) * 1e6 for d in shrink.radius_deviations],
        "slope_um_per_mm_min": shrink.slope * 1e6 / 6e4,
        "shrinks": shrink.shrinks,
    }


def format_shrink_line(record: dict[str, Any]) -> str:
    """One line of :func:`shrink_record`: slope and whether the radius shrinks as the feed rises."""
    return (
        f"{record['controller']} R {record['radius_mm']:g} mm {record['direction'].upper()}: "
        f"{record['slope_um_per_mm_min']:.4g} µm per mm/min over {len(record['feeds_mm_min'])} feeds, "
        f"shrinks as feed rises: {'yes' if record['shrinks'] else 'no'}"
    )
