"""Figures of merit of a recorded run: :func:`ballscrew_ros.analysis.metrics.summarize` (the offline simulator's
own metric functions) applied to a :class:`~ballscrew_ros.bag.load.Run`, plus the amplitude ratio for a sine."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ballscrew_ros.analysis import metrics
from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.load import Run
from ballscrew_ros.loop.trajectory import SCENARIOS


def reference_description(run: Run) -> dict[str, Any]:
    """The reference's ``describe()`` dict from the run description ({} if absent)."""
    ref = run.description.get("reference")
    return ref if isinstance(ref, dict) else {}


def scenario_name(run: Run) -> str:
    """The chapter scenario (``step_1mm``, ``sine_5mm``, …) whose reference the run used, else the run's own."""
    ref = reference_description(run)
    for name, scenario in SCENARIOS.items():
        want = scenario.describe()
        if ref and all(_close(ref.get(k), v) for k, v in want.items()):
            return name
    return run.scenario


def _close(a: Any, b: Any) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def usable_rows(run: Run, until: float | None = None) -> np.ndarray:
    """Mask of the rows with error, torque and reference speed (and, given ``until`` (s), t < until).

    Raises BagError if fewer than 2 rows remain.
    """
    e, u, v = run.error_m, run.torque, run.omega_r
    ok = np.isfinite(e) & np.isfinite(u) & np.isfinite(v)
    if until is not None:
        ok &= run.t < until
    if ok.sum() < 2:
        missing = [name for name, a in (("reference", e), ("torque", u)) if not np.isfinite(a).any()]
        lacking = f" (no {' or '.join(missing)} data)" if missing else ""
        raise BagError(f"{run.path}: fewer than 2 samples with error and torque{lacking}")
    return ok


def run_figures(
    run: Run, rows: np.ndarray | None = None, reference: dict[str, Any] | None = None
) -> dict[str, Any]:
    """All figures of one run (errors in µm of travel, torques in N·m) on ``rows`` (default
    :func:`usable_rows`); ``reference`` (default :func:`reference_description`) tells a sine's frequency.

    Raises BagError if the bag has no reference or no torque to compute them from.
    """
    ok = usable_rows(run) if rows is None else rows
    t = run.t[ok]
    figs: dict[str, Any] = metrics.summarize(t, run.error_m[ok], run.torque[ok], run.omega_r[ok])
    ref = reference_description(run) if reference is None else reference
    if ref.get("type") == "sine" and "frequency_hz" in ref:
        figs["amplitude_ratio"] = metrics.amplitude_ratio(t, run.x[ok], run.x_r[ok], float(ref["frequency_hz"]))
    figs["samples"] = int(ok.sum())
    figs["duration_s"] = float(t[-1] - t[0])
    return figs
