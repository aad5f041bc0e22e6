"""The chapter's result figures from recorded runs (Figs 11-14): one row per controller, its error (µm of travel)
in column (a), (c), (e) and its control input (N·m) in (b), (d), (f), against time. matplotlib Agg (headless).

A trace with more samples than its panel has pixels (a 100 kHz run: a chattering input would paint a solid band)
is drawn as its envelope, the min–max band and the mean of each pixel-wide time bin (:func:`envelope`). An error
whose initial jump dwarfs the settled error (the raw step: 1,000 µm against a few µm) gets an inset of the error
after the settle window (:data:`SETTLE_S`, the one of :func:`ballscrew_ros.analysis.metrics.summarize`) at its own
scale."""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_ros.analysis import metrics
from ballscrew_ros.bag.load import Run

UM = 1e6
SETTLE_S = inspect.signature(metrics.summarize).parameters["settle"].default
"""The settle window (s) of the inset: the error after it is the positioning error of the metrics."""
INSET_RATIO = 20.0
"""An error panel gets the settled inset when its max |e| exceeds the settled max |e| by this factor."""
PANEL_FRACTION = 0.4
"""About the width of one panel's plot area as a fraction of the figure's (two columns): its bins per pixel."""


def envelope(t: np.ndarray, y: np.ndarray, bins: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The finite samples of ``y(t)`` in ``bins`` equal time bins over their span: per non-empty bin its mean
    time, min, max and mean of ``y`` (empty arrays if no sample is finite)."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(t) & np.isfinite(y)
    t, y = t[ok], y[ok]
    if t.size == 0:
        return t, y, y, y
    if np.any(np.diff(t) < 0):
        order = np.argsort(t, kind="stable")
        t, y = t[order], y[order]
    edges = np.linspace(t[0], t[-1], max(int(bins), 1) + 1)
    starts = np.unique(np.searchsorted(t, edges[:-1], side="left"))
    starts = starts[starts < t.size]
    counts = np.diff(np.append(starts, t.size))
    return (np.add.reduceat(t, starts) / counts, np.minimum.reduceat(y, starts), np.maximum.reduceat(y, starts),
            np.add.reduceat(y, starts) / counts)  # fmt: skip


def _trace(ax: Any, t: np.ndarray, y: np.ndarray, color: str, bins: int) -> bool:
    """``y(t)`` on ``ax``: the samples, or their :func:`envelope` if more than two per bin. True if enveloped."""
    if np.count_nonzero(np.isfinite(y)) <= 2 * bins:
        ax.plot(t, y, lw=0.8, color=color)
        return False
    tc, lo, hi, mean = envelope(t, y, bins)
    ax.fill_between(tc, lo, hi, color=color, alpha=0.3, lw=0)
    ax.plot(tc, mean, lw=0.8, color=color)
    return True


def _settled_inset(ax: Any, t: np.ndarray, e_um: np.ndarray, color: str, bins: int) -> Any | None:
    """An inset of ``e_um`` after :data:`SETTLE_S` at its own scale, if the whole run's max |e| exceeds the
    settled one by :data:`INSET_RATIO` (placed in the half of ``ax`` away from the settled level); else None."""
    settled = (t >= SETTLE_S) & np.isfinite(e_um)
    if np.count_nonzero(settled) < 2:
        return None
    tail = float(np.max(np.abs(e_um[settled])))
    whole = float(np.nanmax(np.abs(e_um)))
    if not whole > INSET_RATIO * tail:
        return None
    low, high = ax.get_ylim()
    level = float(np.median(e_um[settled]))
    bottom = 0.08 if level > (low + high) / 2 else 0.44
    ins = ax.inset_axes((0.36, bottom, 0.61, 0.46))
    _trace(ins, t[settled], e_um[settled], color, bins)
    ins.set_title(f"after {SETTLE_S:g} s (µm)", fontsize="x-small", pad=2)
    ins.tick_params(labelsize="x-small")
    ins.grid(True, lw=0.3)
    return ins


def plot_runs(
    runs: Sequence[Run],
    path: str | Path,
    *,
    width_px: int = 1200,
    height_px: int | None = None,
    dpi: int = 100,
    title: str | None = None,
) -> Path:
    """Write the Figs 11-14 layout of ``runs`` to a PNG of exactly ``width_px`` × ``height_px`` pixels.

    ``height_px`` defaults to 300 px per run. Long traces are drawn as envelopes and a dominated error gets a
    settled inset (see the module docstring). Returns the path written.
    """
    if not runs:
        raise ValueError("plot_runs needs at least one run")
    height_px = 300 * len(runs) if height_px is None else height_px
    if width_px < 200 or height_px < 150:
        raise ValueError(f"figure of {width_px}×{height_px} px is too small (min 200×150)")
    if dpi <= 0:
        raise ValueError(f"dpi must be > 0, got {dpi}")
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi, layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(runs), 2, sharex=True, squeeze=False))
    letters = "abcdefghijklmnopqrstuvwxyz"
    bins = max(50, int(width_px * PANEL_FRACTION))
    for i, run in enumerate(runs):
        name = run.controller.upper()
        t = run.t - run.t[0]
        ax_e, ax_u = axes[i]
        e_um = run.error_m * UM
        _trace(ax_e, t, e_um, "tab:blue", bins)
        ax_e.set_ylabel("error (µm)")
        ax_e.set_title(f"({letters[(2 * i) % 26]}) Positioning error of {name}", fontsize="medium")
        banded = _trace(ax_u, t, run.torque, "tab:red", bins)
        ax_u.set_ylabel("control input (N·m)")
        how = " (band: min–max per pixel, line: mean)" if banded else ""
        ax_u.set_title(f"({letters[(2 * i + 1) % 26]}) Control input of {name}{how}", fontsize="medium")
        for ax in (ax_e, ax_u):
            ax.grid(True, lw=0.3)
        _settled_inset(ax_e, t, e_um, "tab:blue", bins // 2)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    if title is None:
        scenarios = sorted({r.scenario for r in runs})
        title = ", ".join(scenarios)
    fig.suptitle(title)
    out = Path(path)
    fig.savefig(out, format="png", dpi=dpi)
    return out
