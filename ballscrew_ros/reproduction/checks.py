"""A recorded run against the offline loop: is every sample there, and are they the same."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_ros import reporting as rp
from ballscrew_ros.analysis.metrics import scenario_figures
from ballscrew_ros.bag import BagError, Run
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import SCENARIOS


def missing(k: np.ndarray, n: int) -> str:
    """What a bag with samples ``k`` lacks of the samples 0..n−1: ``2722 of 3002 samples recorded, k = 1200–1479
    missing``."""
    gone = np.setdiff1d(np.arange(n), k)
    runs = np.split(gone, np.nonzero(np.diff(gone) != 1)[0] + 1) if gone.size else []
    spans = ", ".join(f"{r[0]}" if r.size == 1 else f"{r[0]}–{r[-1]}" for r in runs[:4]) + (
        ", …" if len(runs) > 4 else ""
    )
    return f"{n - gone.size} of {n} samples recorded" + (f", k = {spans} missing" if gone.size else "")


def require_samples(bag: Path, k: np.ndarray, n: int) -> None:
    """BagError unless the sample indices ``k`` are exactly 0..n−1 (a recorder that fell behind lost some)."""
    if k.size != n or not np.array_equal(k, np.arange(n)):
        raise BagError(f"{bag}: {missing(k, n)}")


def require_commands(bag: Path, runs: Sequence[Run], n: int) -> None:
    """BagError unless each axis ``runs`` loaded from ``bag`` holds the controller's answer to every state k < n: a
    recorder that fell behind can lose commands while the states are all there (the applied torque then stands in
    for them)."""
    for run in runs:
        k = np.rint(run.t * 1000.0)[np.isfinite(run.u)]
        if not np.array_equal(k[k < n], np.arange(n)):
            raise BagError(f"{bag}: commands {missing(k[k < n], n)}")


def offline_run(controller: str, scenario: str, duration: float, rate_hz: float) -> sim.SimResult:
    """The offline loop of one §6 run (sines start on the reference, the step from rest)."""
    ref = SCENARIOS[scenario]
    return sim.run(controller, ref, duration, rate_hz, start_on_reference=sim.starts_on_reference(ref))


def cross_check(rec: rp.RunRecord, controller: str, scenario: str, duration: float) -> dict[str, Any]:
    """The recorded run against the offline 1 kHz loop of the same law and scenario: max |Δx| (µm), max |Δu|,
    |Δu| of the first sample, sample counts, and the offline run's own figures."""
    off = offline_run(controller, scenario, duration, 1000.0)
    k = np.rint(rec.t * 1000.0).astype(int)
    ok = (k >= 0) & (k < off.t.size)
    dx = np.abs(rec.x[ok] - off.x[k[ok]])
    du = np.abs(rec.torque[ok] - off.torque[k[ok]])
    first = np.nonzero(k[ok] == 0)[0]
    return {
        "offline_figures": scenario_figures(off),
        "samples": int(ok.sum()),
        "expected": int(off.t.size),
        "max_dx_um": max_um(dx),
        "max_du": float(du.max()) if du.size else math.nan,
        "first_du": float(du[first[0]]) if first.size else math.nan,
    }


def max_um(d: np.ndarray) -> float:
    """The largest of the travel differences ``d`` (m) in µm (NaN for none)."""
    return float(d.max() * rp.UM) if d.size else math.nan


def same_test(a: Any, b: Any) -> bool:
    """Two BidirectionalTests with the same figures (G, G(b), H, lag, mean radius, spikes) to 1e-12: the paths
    are equal bit for bit, but a bag's times are stamps / 1e9, the offline loop's k·T (the lag moves 1e-22 s)."""

    def figs(t: Any) -> list[float]:
        out = [t.bidirectional_deviation, t.hysteresis, t.lag]
        for r in (t.cw, t.ccw):
            out += [r.circular_deviation, r.mean_radius_deviation, *(sp.height for sp in r.spikes)]
        return out

    return all(math.isclose(u, v, rel_tol=1e-12, abs_tol=1e-18) for u, v in zip(figs(a), figs(b), strict=True))
