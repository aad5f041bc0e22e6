"""The chapter's result figures from recorded runs (Figs 11-14): one row per controller, its error (µm of travel)
in column (a), (c), (e) and its control input (N·m) in (b), (d), (f), against time. matplotlib Agg (headless)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ballscrew_ros.bag.load import Run

UM = 1e6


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

    ``height_px`` defaults to 300 px per run. Returns the path written.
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
    for i, run in enumerate(runs):
        name = run.controller.upper()
        t = run.t - run.t[0]
        ax_e, ax_u = axes[i]
        ax_e.plot(t, run.error_m * UM, lw=0.8, color="tab:blue")
        ax_e.set_ylabel("error (µm)")
        ax_e.set_title(f"({letters[(2 * i) % 26]}) Positioning error of {name}", fontsize="medium")
        ax_u.plot(t, run.torque, lw=0.8, color="tab:red")
        ax_u.set_ylabel("control input (N·m)")
        ax_u.set_title(f"({letters[(2 * i + 1) % 26]}) Control input of {name}", fontsize="medium")
        for ax in (ax_e, ax_u):
            ax.grid(True, lw=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    if title is None:
        scenarios = sorted({r.scenario for r in runs})
        title = ", ".join(scenarios)
    fig.suptitle(title)
    out = Path(path)
    fig.savefig(out, format="png", dpi=dpi)
    return out
