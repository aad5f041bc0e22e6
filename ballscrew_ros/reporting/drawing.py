"""The report's figures (matplotlib Agg, PNG bytes): Figs 11–14 per scenario (:func:`scenario_png`), the
near-continuous vs networked bars (:func:`contrast_png`) and the §7 polar plots (:func:`render_polar`). The
``*_tasks`` lists let a caller render them in worker processes (:func:`render_task`, :func:`render_polar`)."""

from __future__ import annotations

import io
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ballscrew_ros.analysis.circle_claims import by_feed, feed_label
from ballscrew_ros.analysis.dbb import BidirectionalTest
from ballscrew_ros.reporting.records import RunRecord, paired_figures, run_order


class Report(Protocol):
    """What the drawing needs of a :class:`~ballscrew_ros.reporting.assembly.Report`."""

    near: list[RunRecord]
    networked: list[RunRecord]
    near_label: str
    networked_label: str

    def figure_tables(self) -> tuple[Any, Any]: ...


SCENARIO_TITLES = {
    "step_1mm": "Fig 11 — step 1 mm",
    "sine_0.01mm": "Fig 12 — 0.01 sin t mm",
    "sine_5mm": "Fig 13 — 5 sin t mm",
    "sine_1mm_1hz": "Fig 14 — sin 2πt mm",
}
FigureTask = tuple[str, list[RunRecord], str]
"""(file name, runs, title) of one Figs 11–14 plot."""
PolarTask = tuple[dict[str, BidirectionalTest], str, float | None]
"""(panels, title, scale in µm) of one polar plot."""


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def scenario_png(records: Sequence[RunRecord], title: str) -> bytes:
    """Figs 11–14 layout (:func:`ballscrew_ros.analysis.plots.plot_runs`) of one scenario's runs, as PNG bytes."""
    from ballscrew_ros.analysis.plots import plot_runs

    ordered = sorted(records, key=run_order)  # one scenario: by controller
    with tempfile.TemporaryDirectory() as tmp:
        path = plot_runs(ordered, Path(tmp) / "fig.png", width_px=1100, height_px=230 * len(ordered), title=title)  # type: ignore[arg-type]
        return path.read_bytes()


def figure_tasks(report: Report) -> list[FigureTask]:
    """(file name, runs, title) of every Figs 11–14 plot: per scenario, networked then near-continuous.

    Each is :func:`scenario_png` of its runs; a caller may render them in parallel into ``report.png_cache``.
    """
    out = []
    for s, title in SCENARIO_TITLES.items():
        for tag, label, recs in (("net", report.networked_label, report.networked),
                                 ("near", report.near_label, report.near)):  # fmt: skip
            rs = [r for r in recs if r.scenario == s]
            if rs:
                out.append((f"{s}_{tag}.png", rs, f"{title} — {label}"))
    return out


def render_task(task: FigureTask) -> tuple[str, bytes]:
    """``(name, PNG)`` of one :func:`figure_tasks` entry (module-level, so worker processes can run it)."""
    name, runs, title = task
    return name, scenario_png(runs, title)


def contrast_png(report: Report) -> bytes:
    """Bar chart (log scale): RMS error and TV(u) of every run, near-continuous beside networked."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    pairs = paired_figures(*report.figure_tables(), by_scenario=True)
    labels = [f"{c.upper()}\n{s.replace('sine_', '').replace('_', ' ')}" for c, s, _, _ in pairs]
    fig = Figure(figsize=(11, 6.2), dpi=100, layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    x = np.arange(len(labels))
    for ax, key, ylabel in (
        (axes[0], "rms_error_um", "RMS error (µm)"),
        (axes[1], "chatter", "TV(u) (N·m/s)"),
    ):
        a = np.array([max(float(near[key]), 1e-9) for _, _, near, _ in pairs])
        b = np.array([max(float(net[key]), 1e-9) for _, _, _, net in pairs])
        ax.bar(x - 0.2, a, 0.4, label=report.near_label, color="tab:green")
        ax.bar(x + 0.2, b, 0.4, label=report.networked_label, color="tab:purple")
        ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        ax.grid(True, axis="y", lw=0.3, which="both")
        ax.legend(fontsize=8)
    axes[1].set_xticks(x, labels, fontsize=7)
    fig.suptitle("Near-continuous vs 1 kHz networked: the same laws, the same plant, only the sample rate differs")
    return _png(fig)


def polar_tasks(
    tests: Mapping[str, Sequence[BidirectionalTest]], source: str, scale_um: float | None = None
) -> list[PolarTask]:
    """(panels, title, scale) of every polar plot of the §7 section: one per feed, one panel per controller.
    Each is :func:`render_polar`; a caller may render them in parallel and pass the PNGs on."""
    ordered = by_feed(tests)
    first = next(iter(ordered.values()))
    return [
        (
            {c.upper(): ts[i] for c, ts in ordered.items()},
            f"ΔR(φ), R = {t0.cw.nominal_radius * 1e3:g} mm, {feed_label(t0.cw.feed)}, {source}",
            scale_um,
        )
        for i, t0 in enumerate(first)
    ]


def render_polar(task: PolarTask) -> bytes:
    """PNG of one :func:`polar_tasks` entry (module-level, so worker processes can run it)."""
    from ballscrew_ros.analysis.dbb.plot import dbb_png

    panels, title, scale_um = task
    return dbb_png(panels, title=title, scale_um=scale_um)
