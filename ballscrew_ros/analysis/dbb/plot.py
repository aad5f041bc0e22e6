"""Double-Ball-Bar polar plot of ΔR(φ) (chapter §7, Figs 18-21): CW and CCW overlaid, one panel per controller.

The radial axis is the deviation ΔR in µm about a zero ring (the nominal circle), so the deviation is shown
magnified by R / (zero-ring radius): the factor is printed in each panel. Rendered with matplotlib's Agg backend.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_ros.analysis.dbb.types import BidirectionalTest, CircularRun

COLOURS = {"cw": "tab:blue", "ccw": "tab:red"}


def _nice(value: float) -> float:
    """Smallest 1-2-5 × 10ⁿ number ≥ value."""
    if not value > 0.0:
        return 1.0
    exp = math.floor(math.log10(value))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * 10.0**exp >= value * (1 - 1e-12):
            return m * 10.0**exp
    return 10.0 ** (exp + 1)


def _runs(entry: BidirectionalTest | CircularRun | Sequence[CircularRun]) -> list[CircularRun]:
    if isinstance(entry, BidirectionalTest):
        return [entry.cw, entry.ccw]
    if isinstance(entry, CircularRun):
        return [entry]
    return list(entry)


def _span(runs: Mapping[str, list[CircularRun]], scale_um: float | None) -> float:
    """Radial span either side of the zero ring (µm): ``scale_um``, else the largest |ΔR| rounded to 1-2-5."""
    peak = max(float(np.max(np.abs(r.deviation))) for rs in runs.values() for r in rs) * 1e6
    span = _nice(peak) if scale_um is None else float(scale_um)
    if not (math.isfinite(span) and span > 0.0):
        raise ValueError(f"scale_um must be finite and > 0, got {scale_um!r}")
    return span


def _checked(
    panels: Mapping[str, BidirectionalTest | CircularRun | Sequence[CircularRun]],
) -> dict[str, list[CircularRun]]:
    if not panels:
        raise ValueError("nothing to plot: give at least one panel")
    runs = {name: _runs(entry) for name, entry in panels.items()}
    if any(not r for r in runs.values()):
        raise ValueError("every panel needs at least one run")
    return runs


def _panel(ax: Any, name: str, rs: list[CircularRun], span: float) -> None:
    """One polar panel: the runs' ΔR(φ) (µm) about the zero ring one ``span`` from the centre."""
    zero = span  # the zero ring sits one span from the centre; ΔR = −span is the centre
    ax.set_rorigin(-zero)
    ax.set_ylim(-span, span)
    ax.set_yticks([-span, -0.5 * span, 0.0, 0.5 * span, span])
    ax.set_yticklabels([f"{v:g}" for v in (-span, -0.5 * span, 0.0, 0.5 * span, span)], fontsize=7)
    ax.set_thetagrids(range(0, 360, 45), fontsize=7)
    lines = []
    for r in rs:
        phi = np.append(r.angles, r.angles[0] + 2.0 * math.pi)
        dev = np.clip(np.append(r.deviation, r.deviation[0]) * 1e6, -span, span)
        ax.plot(phi, dev, color=COLOURS.get(r.direction), lw=0.9, label=r.direction.upper())
        lines.append(f"G {r.direction.upper()} {r.circular_deviation * 1e6:.2f} µm")
    ax.plot(np.linspace(0, 2 * math.pi, 361), np.zeros(361), color="0.4", lw=0.6, ls="--")
    mag = rs[0].nominal_radius * 1e6 / zero
    feed = rs[0].feed * 6e4
    ax.set_title(f"{name}\nR {rs[0].nominal_radius * 1e3:g} mm, {feed:.0f} mm/min, ×{mag:.3g}", fontsize=9)
    ax.text(0.5, -0.12, ",  ".join(lines), transform=ax.transAxes, ha="center", fontsize=7)
    ax.legend(loc="upper right", bbox_to_anchor=(1.15, 1.1), fontsize=7)


def _figure(width: float, height: float) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=100)


def dbb_figure(
    panels: Mapping[str, BidirectionalTest | CircularRun | Sequence[CircularRun]],
    title: str = "",
    scale_um: float | None = None,
):
    """Matplotlib figure: one polar panel per key (e.g. controller name), its runs' ΔR(φ) overlaid.

    ``scale_um`` is the radial span shown either side of the zero ring (µm); by default the largest |ΔR| of
    all panels rounded up to 1-2-5, so the panels share a scale and can be compared by eye.
    """
    runs = _checked(panels)
    span = _span(runs, scale_um)
    n = len(runs)
    fig = _figure(4.2 * n, 4.8)
    for i, (name, rs) in enumerate(runs.items()):
        _panel(fig.add_subplot(1, n, i + 1, projection="polar"), name, rs, span)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def dbb_grid_figure(
    rows: Mapping[str, Mapping[str, BidirectionalTest | CircularRun | Sequence[CircularRun]]],
    title: str = "",
):
    """Matplotlib figure of several circles: one row per key of ``rows`` (e.g. a feed), one polar panel per
    key of its mapping (a controller), as :func:`dbb_figure` draws them; each row has its own radial scale (the
    panels of one feed share it), since ΔR grows with the feed."""
    if not rows:
        raise ValueError("nothing to plot: give at least one row")
    grid = {label: _checked(panels) for label, panels in rows.items()}
    cols = max(len(r) for r in grid.values())
    fig = _figure(4.2 * cols, 4.8 * len(grid))
    for i, (label, runs) in enumerate(grid.items()):
        span = _span(runs, None)
        for j, (name, rs) in enumerate(runs.items()):
            _panel(fig.add_subplot(len(grid), cols, i * cols + j + 1, projection="polar"), f"{name}, {label}", rs,
                   span)  # fmt: skip
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def _png(fig: Any, path: str | Path | None) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    data = buf.getvalue()
    if path is not None:
        Path(path).write_bytes(data)
    return data


def dbb_png(
    panels: Mapping[str, BidirectionalTest | CircularRun | Sequence[CircularRun]],
    path: str | Path | None = None,
    title: str = "",
    scale_um: float | None = None,
) -> bytes:
    """PNG bytes of :func:`dbb_figure`; also written to ``path`` when given."""
    return _png(dbb_figure(panels, title, scale_um), path)


def dbb_grid_png(
    rows: Mapping[str, Mapping[str, BidirectionalTest | CircularRun | Sequence[CircularRun]]],
    path: str | Path | None = None,
    title: str = "",
) -> bytes:
    """PNG bytes of :func:`dbb_grid_figure`; also written to ``path`` when given."""
    return _png(dbb_grid_figure(rows, title), path)
