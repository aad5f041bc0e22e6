"""Closed-loop figures of merit from plain arrays (offline runs and recorded bags alike).

Inputs: sample times t (s), tracking error of table travel e = x − x_r (m), torque u (N·m) and, for the
reversal figures, the reference velocity (any unit: only its sign changes are used). Errors are reported in
µm of travel, torques in N·m.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

UM = 1e6


def _arrays(*xs: ArrayLike) -> list[np.ndarray]:
    out = [np.asarray(x, dtype=float) for x in xs]
    n = len(out[0])
    if n < 2:
        raise ValueError(f"need at least 2 samples, got {n}")
    for a in out:
        if a.shape != (n,):
            raise ValueError(f"arrays must be 1-D of equal length {n}, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError("arrays must be finite")
    return out


def max_abs_um(e: ArrayLike) -> float:
    """max |e| in µm."""
    return float(np.max(np.abs(e)) * UM)


def rms_um(e: ArrayLike) -> float:
    """RMS of e in µm."""
    e = np.asarray(e, dtype=float)
    return float(np.sqrt(np.mean(e * e)) * UM)


def tail_mask(t: ArrayLike, fraction: float = 0.2) -> np.ndarray:
    """Samples in the last ``fraction`` of the run (the steady-state window)."""
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must be in (0, 1], got {fraction!r}")
    t = np.asarray(t, dtype=float)
    return t >= t[-1] - fraction * (t[-1] - t[0])


def chatter(t: ArrayLike, u: ArrayLike) -> float:
    """Control chatter: total variation of u per second, Σ|Δu| / duration (N·m/s)."""
    t, u = _arrays(t, u)
    return float(np.sum(np.abs(np.diff(u))) / (t[-1] - t[0]))


def reversals(t: ArrayLike, v_ref: ArrayLike) -> np.ndarray:
    """Times (s) where the reference velocity changes sign (direction reversals), by linear interpolation."""
    t, v = _arrays(t, v_ref)
    sv = np.sign(v)
    idx = np.nonzero(sv[:-1] * sv[1:] < 0)[0]
    return t[idx] - v[idx] * (t[idx + 1] - t[idx]) / (v[idx + 1] - v[idx])


def reversal_figures(
    t: ArrayLike, e: ArrayLike, v_ref: ArrayLike, decay_fraction: float = 0.1, window: float | None = None
) -> dict[str, float]:
    """Reversal-peak error and its decay time.

    For every reversal with a full window after it (default window: half the mean spacing of reversals), the
    peak |e| in the window and the decay time = time from the reversal to the last sample in the window with
    |e| > max(decay_fraction·peak, baseline), where baseline is the median |e| of the run. Returns the worst
    peak (µm), the mean peak, the worst and the median decay time (s), and the count; NaN if no reversal.
    """
    t, e, v = _arrays(t, e, v_ref)
    times = reversals(t, v)
    nan = {"reversal_peak_um": math.nan, "reversal_peak_mean_um": math.nan, "reversal_decay_s": math.nan,
           "reversal_decay_median_s": math.nan, "reversals": 0}  # fmt: skip
    if len(times) == 0:
        return nan
    if window is None:
        window = 0.5 * (float(np.mean(np.diff(times))) if len(times) > 1 else t[-1] - times[0])
    baseline = float(np.median(np.abs(e)))
    peaks, decays = [], []
    for tr in times:
        if tr + window > t[-1]:
            continue
        sel = (t >= tr) & (t <= tr + window)
        ae = np.abs(e[sel])
        peak = float(ae.max())
        above = np.nonzero(ae > max(decay_fraction * peak, baseline))[0]
        peaks.append(peak)
        decays.append(float(t[sel][above[-1]] - tr) if len(above) else 0.0)
    if not peaks:
        return nan
    return {
        "reversal_peak_um": max(peaks) * UM,
        "reversal_peak_mean_um": float(np.mean(peaks)) * UM,
        "reversal_decay_s": max(decays),
        "reversal_decay_median_s": float(np.median(decays)),
        "reversals": len(peaks),
    }


def amplitude_ratio(t: ArrayLike, x: ArrayLike, x_ref: ArrayLike, frequency_hz: float) -> float:
    """Least-squares amplitude of x at ``frequency_hz`` over that of x_r (< 1: the motion shrinks, ISO 230-4)."""
    t, x, xr = _arrays(t, x, x_ref)
    w = 2.0 * math.pi * frequency_hz
    basis = np.c_[np.sin(w * t), np.cos(w * t), np.ones_like(t)]
    cx = np.linalg.lstsq(basis, x, rcond=None)[0]
    cr = np.linalg.lstsq(basis, xr, rcond=None)[0]
    return float(math.hypot(cx[0], cx[1]) / math.hypot(cr[0], cr[1]))


def summarize(
    t: ArrayLike,
    e: ArrayLike,
    u: ArrayLike,
    v_ref: ArrayLike | None = None,
    settle: float = 0.2,
    tail_fraction: float = 0.2,
) -> dict[str, Any]:
    """All figures of one run (e in m of travel, u in N·m).

    max_error_um, rms_error_um over the whole run; settled_max_error_um over t ≥ t₀ + settle (the positioning
    error once the raw step's initial jump is gone); steady-state error (mean e and mean |e|, µm) and torque at
    rest (mean u, std u, N·m) over the last ``tail_fraction``; max_torque (N·m); chatter (N·m/s); reversal
    figures if ``v_ref`` is given.
    """
    t, e, u = _arrays(t, e, u)
    tail = tail_mask(t, tail_fraction)
    settled = t >= t[0] + settle
    out: dict[str, Any] = {
        "max_error_um": max_abs_um(e),
        "rms_error_um": rms_um(e),
        "settled_max_error_um": max_abs_um(e[settled]) if settled.any() else math.nan,
        "steady_state_error_um": float(np.mean(e[tail]) * UM),
        "steady_state_abs_error_um": float(np.mean(np.abs(e[tail])) * UM),
        "rest_torque_mean": float(np.mean(u[tail])),
        "rest_torque_std": float(np.std(u[tail])),
        "max_torque": float(np.max(np.abs(u))),
        "chatter": chatter(t, u),
    }
    if v_ref is not None:
        out.update(reversal_figures(t, e, v_ref))
    return out


def scenario_figures(result: Any) -> dict[str, Any]:
    """:func:`summarize` of an offline run (a :class:`~ballscrew_ros.loop.sim.SimResult`), plus the amplitude
    ratio for a sine reference."""
    figs = summarize(result.t, result.error_travel, result.torque, result.reference_omega)
    desc = result.reference_description
    if desc.get("type") == "sine":
        figs["amplitude_ratio"] = amplitude_ratio(
            result.t, result.x, result.x_reference, float(desc["frequency_hz"])
        )
    return figs
