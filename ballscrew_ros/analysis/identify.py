"""Identify an axis's inertia and LuGre friction from recorded runs: the parts of ``experiment friction``.

The model is eq (5), J·θ̈ + F = u, with F = σ₀z + σ₁ż + σ₂θ̇ and ż = θ̇ − σ₀|θ̇|z/g(θ̇), σ₀·g(v) = F_C + (F_S −
F_C)·exp(−(v/v_s)²) (eqs 1-3). Each parameter is read where the data shows it, one small step per part:

1. :func:`static_map` (part ``plateaus``): on each constant-speed plateau, once settled, ż = 0 and θ̈ = 0, so the
   mean torque is the steady friction F_ss(v) = sgn(v)·σ₀g(v) + σ₂v; the (mean speed, mean torque) points of both
   directions are fitted for F_C, F_S, v_s, σ₂. Plateaus fast enough to be steady (|v| ≫ v_s) pin F_C and σ₂;
   F_S and v_s only if some plateau sits in the Stribeck range and still slides steadily (else: not determined
   here, see step 4).
2. :func:`inertia_iv` (``plateaus``, recorded speed): over each sample period in steady sliding (the Coulomb
   regime, :func:`coulomb_samples`) eq (5) integrated is exact, J·Δω = u·T − sgn(ω)·F_C·T − σ₂·Δθ; J by
   instrumental variables over those samples (unbiased in closed loop under a torque disturbance, whose RMS the
   residuals then estimate). Without a recorded speed, :func:`inertia`: between two steady plateaus
   J·Δv = ∫(u − F_ss(v)) dt (v from the position's differences), least squares over the ramps, whose ends carry
   the encoder's error.
3. :func:`presliding_guess` (``presliding``): below break-away the axis sticks, θ − θ̄ ≈ z and F ≈ σ₀z + σ₁ż: the
   torque's slope against position at the slowest frequency gives σ₀, its part in phase with the speed at the
   fastest the damping σ₁ (+σ₂). First guesses only: LuGre's presliding is hysteretic, not linear.
4. :func:`simulation_fit` (``presliding``, ``breakaway``): the recorded torques replayed open loop through the
   compiled plant (:func:`ballscrew_ros.analysis.replay.open_loop`, eqs 1-5), the simulated positions against the
   recorded ones: σ₀, σ₁ and, from the creep up to each break-away (a ramp to F_S: the creep speed grows as u
   nears σ₀g(v) and breaks away at u ≈ F_S − u̇·F_S/(σ₀v_s)), F_S and v_s. J, F_C and σ₂ stay at steps 1-2.
   Under a torque disturbance (the sliding samples of step 2 leave an unexplained torque above
   :data:`DISTURBED_SHARE` of F_C), :func:`prediction_fit` instead: the maximum-likelihood one-step prediction
   error of the recorded presliding speed (:mod:`ballscrew_ros.physics.inverse`), which the disturbance does not
   bias as it biases the simulation error.

Every fit is :func:`scipy.optimize.least_squares` on log-parameters; the covariance is (JᵀJ)⁻¹·s² from its
Jacobian (s² = SSR/(n − p)), the standard error the delta method's, the 95 % interval the t distribution's with
n − p degrees of freedom (exp of the log-interval). A parameter is **not determined** by the data when its
Jacobian column is (near) zero, when it is part of a (near) null direction of the column-scaled Jacobian (SVD),
or when its interval is wider than its value: then :class:`Estimate` says so (``determined`` False, a ``note``)
instead of a confident number. Pure (numpy, scipy; matplotlib in :func:`plot`), no ROS. SI: rad, rad/s, N·m, s.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_ros import require
from ballscrew_ros.bag.foreign import JointSeries
from ballscrew_ros.physics.axis_file import AxisDescription
from ballscrew_ros.physics.params import FrictionParams, MechanicalParams

PARTS = ("plateaus", "breakaway", "presliding")
"""The parts of ``experiment friction`` identify reads (``experiment.part`` of a bag's run description)."""

PARAMETERS: dict[str, tuple[str, str]] = {
    "J": ("kg·m²", "effective inertia J = J_rot + m·l_p² (eq 5)"),
    "Fc": ("N·m", "Coulomb torque F_C (eq 3)"),
    "Fs": ("N·m", "static torque F_S (eq 3)"),
    "vs": ("rad/s", "Stribeck velocity v_s (eq 3)"),
    "sigma2": ("N·m·s/rad", "viscous coefficient σ₂ (eq 2)"),
    "sigma0": ("N·m/rad", "bristle stiffness σ₀ (eqs 1-2)"),
    "sigma1": ("N·m·s/rad", "bristle damping σ₁ (eq 2)"),
}
"""The seven parameters identified: unit and meaning, in report order."""

CONFIDENCE = 0.95
COLUMN_TOL = 1e-8
"""A Jacobian column below this share of the largest one: the data do not see the parameter."""
SINGULAR_TOL = 1e-7
"""A singular value of the column-normalised Jacobian below this share of the largest: a null direction."""
NULL_SHARE = 0.3
"""A parameter whose weight in a null direction exceeds this is not determined (it trades off with others)."""
STEADY_SPREAD = 0.02
"""A plateau window is steady when the mean speeds of its two halves differ by less than this share of its mean
speed, and its speed stays above half the mean (no stick)."""


# ------------------------------------------------------------------------------------------------ results


@dataclass(frozen=True)
class Estimate:
    """One parameter: ``value`` (SI), ``stderr``, the 95 % interval (``low``, ``high``), ``determined`` (False:
    the data do not pin it down; ``note`` says why), the ``step`` that gave it and the ``true`` value if known."""

    name: str
    value: float
    stderr: float
    low: float
    high: float
    determined: bool
    step: str
    note: str = ""
    true: float | None = None

    @property
    def error(self) -> float | None:
        """(value − true)/true, None without a true value."""
        return None if self.true is None or self.true == 0 else (self.value - self.true) / self.true

    @property
    def covers_true(self) -> bool | None:
        """Whether the 95 % interval holds the true value (None without one)."""
        return None if self.true is None else bool(self.low <= self.true <= self.high)

    def as_dict(self) -> dict[str, Any]:
        unit, text = PARAMETERS[self.name]
        return {
            "name": self.name, "unit": unit, "meaning": text, "value": self.value, "stderr": self.stderr,
            "ci95": [self.low, self.high], "determined": self.determined, "step": self.step, "note": self.note,
            "true": self.true, "error": self.error, "covers_true": self.covers_true,
        }  # fmt: skip


@dataclass(frozen=True)
class Fit:
    """One least-squares fit: ``names`` and their estimates, the residual RMS and count, degrees of freedom."""

    names: tuple[str, ...]
    estimates: dict[str, Estimate]
    residual_rms: float
    samples: int
    dof: int
    residuals: np.ndarray = field(repr=False, default_factory=lambda: np.empty(0))


@dataclass(frozen=True)
class Identification:
    """What :func:`identify` found: the seven :class:`Estimate` s, the residuals of each step (``residuals``:
    step -> figures, SI), ``notes`` (what could not be read, and why), the ``parts`` used, and the data behind the
    plot (``points``: the static map's (v, F); ``replays``: the final open-loop replays)."""

    estimates: dict[str, Estimate]
    residuals: dict[str, dict[str, Any]]
    notes: list[str]
    parts: dict[str, str]
    points: np.ndarray = field(repr=False, default_factory=lambda: np.empty((0, 2)))
    replays: dict[str, Any] = field(repr=False, default_factory=dict)

    def value(self, name: str) -> float:
        return self.estimates[name].value

    def friction(self) -> FrictionParams:
        """The identified LuGre set (eqs 1-3); F_S at least F_C."""
        v = {k: self.value(k) for k in ("sigma0", "sigma1", "sigma2", "Fc", "Fs", "vs")}
        v["Fs"] = max(v["Fs"], v["Fc"])
        return FrictionParams(**v)

    def axis(self, m: float, l_p: float, base: AxisDescription | None = None) -> AxisDescription:
        """An axis file's description with the estimates: J_rot = J − m·l_p² (only J is identifiable: m and
        l_p are given), encoder and torque limit from ``base``. ValueError if J ≤ m·l_p²."""
        J_rot = self.value("J") - m * l_p**2
        if not J_rot > 0.0:
            raise ValueError(f"identified J = {self.value('J'):.6g} kg·m² is not above m·l_p² = {m * l_p**2:.6g}; "
                             "check the mass and lead given")  # fmt: skip
        mech = MechanicalParams(J_rot=J_rot, m=m, l_p=l_p)
        if base is None:
            return AxisDescription(mech, self.friction())
        return AxisDescription(mech, self.friction(), None, base.encoder, base.torque_limit)

    def as_dict(self) -> dict[str, Any]:
        return {
            "estimates": {k: e.as_dict() for k, e in self.estimates.items()},
            "residuals": self.residuals,
            "notes": list(self.notes),
            "parts": dict(self.parts),
        }


# ------------------------------------------------------------------------------------------- least squares


def _t_quantile(dof: int) -> float:
    require("scipy")
    from scipy.stats import t as student

    return float(student.ppf(0.5 + CONFIDENCE / 2.0, max(dof, 1)))


def least_squares_fit(
    residual: Callable[[np.ndarray], np.ndarray],
    names: Sequence[str],
    x0: dict[str, float],
    step: str,
    lower: dict[str, float] | None = None,
    upper: dict[str, float] | None = None,
    diff_step: float = 1e-4,
    max_nfev: int | None = None,
    threads: int = 1,
) -> Fit:
    """Minimise Σ residual(p)² over the positive parameters ``names`` (from ``x0``) with
    :func:`scipy.optimize.least_squares` on log p (trust region, bounds ``lower``/``upper``); covariance
    (JᵀJ)⁻¹·s² from the Jacobian at the optimum, s² = SSR/(n − p), and the identifiability tests of the module
    docstring. ``residual`` takes the parameter values in the order of ``names``; ``threads`` > 1 evaluates the
    forward-difference Jacobian's columns in that many threads (a GIL-free residual)."""
    require("scipy")
    from scipy.optimize import least_squares

    names = tuple(names)
    lo = np.array([math.log((lower or {}).get(n, 1e-300)) for n in names])
    hi = np.array([math.log((upper or {}).get(n, 1e300)) for n in names])
    y0 = np.clip(np.log([x0[n] for n in names]), lo + 1e-12, hi - 1e-12)

    def fun(y: np.ndarray) -> np.ndarray:
        return residual(np.exp(y))

    jac: Any = "2-point"
    if threads > 1:  # the columns' residuals at once: the compiled kernels release the GIL

        def jac(y: np.ndarray) -> np.ndarray:
            f0 = fun(y)
            steps = diff_step * np.maximum(1.0, np.abs(y))
            steps = np.where(y + steps > hi, -steps, steps)  # stay within the bounds, as scipy's 2-point does
            with ThreadPoolExecutor(threads) as pool:
                cols = list(pool.map(lambda j: (fun(y + steps[j] * np.eye(y.size)[j]) - f0) / steps[j],
                                     range(y.size)))  # fmt: skip
            return np.column_stack(cols)

    sol = least_squares(fun, y0, jac=jac, bounds=(lo, hi), x_scale=1.0, diff_step=diff_step, max_nfev=max_nfev,
                        method="trf")  # fmt: skip
    r = np.asarray(sol.fun, dtype=float)
    n, p = r.size, len(names)
    dof = max(n - p, 1)
    s2 = float(r @ r) / dof
    jac = np.asarray(sol.jac, dtype=float)
    norms = np.linalg.norm(jac, axis=0)
    big = float(norms.max()) if norms.size and norms.max() > 0 else 0.0
    blind = norms <= COLUMN_TOL * big if big > 0 else np.ones(p, dtype=bool)
    seen = ~blind
    cov = np.full((p, p), np.inf)
    null = np.zeros(p, dtype=bool)
    if seen.any():
        js = jac[:, seen] / norms[seen]
        _, sv, vt = np.linalg.svd(js, full_matrices=False)
        weak = sv < SINGULAR_TOL * sv[0]
        for row in vt[weak]:
            null[np.flatnonzero(seen)[np.abs(row) > NULL_SHARE]] = True
        inv = np.where(weak, 0.0, 1.0 / np.where(weak, 1.0, sv) ** 2)
        c = (vt.T * inv) @ vt / np.outer(norms[seen], norms[seen]) * s2
        idx = np.flatnonzero(seen)
        cov[np.ix_(idx, idx)] = c
    tq = _t_quantile(dof)
    values = np.exp(sol.x)
    out = {}
    for i, name in enumerate(names):
        se_log = math.sqrt(cov[i, i]) if math.isfinite(cov[i, i]) and not null[i] else math.inf
        value = float(values[i])
        stderr = value * se_log
        wide = not math.isfinite(se_log) or tq * se_log > 700.0  # exp would overflow: no finite interval
        low, high = (0.0, math.inf) if wide else (value * math.exp(-tq * se_log), value * math.exp(tq * se_log))
        note = ""
        if blind[i]:
            note = "the data do not depend on it (zero Jacobian column)"
        elif null[i]:
            note = "trades off with " + ", ".join(
                names[j] for j in np.flatnonzero(null) if j != i) + " (near-singular Jacobian)"  # fmt: skip
        elif high - low > value:
            note = "95 % interval wider than the value"
        out[name] = Estimate(name, value, stderr, low, high, not note, step, note)
    return Fit(names, out, math.sqrt(float(r @ r) / max(n, 1)), n, dof, r)


# ----------------------------------------------------------------------------------------------- the parts


def experiment_of(series: JointSeries) -> dict[str, Any]:
    """The ``experiment`` block of a bag's run description (the driving node's, merged or under ``nodes``)."""
    desc = series.description
    if isinstance(desc.get("experiment"), dict):
        return desc["experiment"]
    for node in (desc.get("nodes") or {}).values():
        if isinstance(node, dict) and isinstance(node.get("experiment"), dict):
            return node["experiment"]
    return {}


def part_of(series: JointSeries) -> str | None:
    """The friction experiment's part a bag records (``plateaus``, ``breakaway``, ``presliding``), else None."""
    exp = experiment_of(series)
    part = exp.get("part")
    return part if exp.get("kind", "friction") == "friction" and part in PARTS else None


def recorded_axis(series: JointSeries) -> AxisDescription | None:
    """The plant's axis values of the run description (own bags record them), None if absent."""
    from ballscrew_ros.physics.axis_file import axis_from_dict

    desc = series.description
    plant = (desc.get("nodes") or {}).get("plant", desc)
    axis = plant.get("axis") if isinstance(plant, dict) else None
    if not isinstance(axis, dict):
        return None
    try:
        data = {k: axis[k] for k in ("mechanics", "friction", "encoder") if k in axis}
        data["backlash"] = axis.get("backlash")
        return axis_from_dict(data, "run description")
    except (ValueError, KeyError, TypeError):
        return None


def _held(series: JointSeries) -> np.ndarray:
    """u_k, the torque held over [t_k, t_{k+1}) (the effort stamped t_{k+1}; NaN for the last sample)."""
    effort = series.require_effort("identification needs the applied torque")
    return np.append(effort[1:], math.nan)


def _speed(series: JointSeries) -> np.ndarray:
    """v_k, the mean speed over [t_k, t_{k+1}) from the positions (NaN for the last sample)."""
    return np.append(np.diff(series.position) / np.diff(series.t), math.nan)


@dataclass(frozen=True)
class Window:
    """A steady constant-speed window [start, end) (s): its mean speed (rad/s, from the positions) and torque."""

    start: float
    end: float
    speed: float
    torque: float
    kind: str = "static"
    acceleration: float = 0.0

    def steady_torque(self, J: float) -> float:
        """The friction torque of the window: the mean torque less J times its mean acceleration (eq 5)."""
        return self.torque - J * self.acceleration


def steady_windows(series: JointSeries) -> list[Window]:
    """The steady windows of a ``plateaus`` bag: per planned plateau (static and inertia; from its settled time,
    the inertia plateau's second half) the samples whose speed spread stays below :data:`STEADY_SPREAD`; without
    a plan, runs of ≥ 0.1 s where the 20 ms speed stays within that share of its value (second half of each)."""
    u, v, t = _held(series), _speed(series), series.t
    plan = experiment_of(series).get("plateaus")
    spans: list[tuple[float, float, str]] = []
    if isinstance(plan, list) and plan:
        for p in plan:
            kind = p.get("kind")
            if kind == "static":
                spans.append((float(p["settled"]), float(p["end"]), kind))
            elif kind == "inertia":
                spans.append((0.5 * (float(p["start"]) + float(p["end"])), float(p["end"]), kind))
    else:
        spans = _detect_plateaus(t, v)
    out = []
    for a, b, kind in spans:
        i = np.flatnonzero((t >= a) & (t < b) & np.isfinite(u) & np.isfinite(v))
        if i.size < 10:
            continue
        vm = (series.position[i[-1] + 1] - series.position[i[0]]) / (t[i[-1] + 1] - t[i[0]])
        vel = series.velocity[i] if series.velocity is not None and np.isfinite(series.velocity[i]).all() else v[i]
        half = vel.size // 2
        drift = abs(float(np.mean(vel[half:]) - np.mean(vel[:half])))
        # steady: no drift of the mean speed and no stick (a torque disturbance shakes the speed about a
        # steady mean, which keeps the mean torque on F_ss(v); stick-slip falls towards 0 and reverses)
        if (
            vm == 0.0
            or drift > STEADY_SPREAD * abs(vm)
            or np.any(np.sign(vel) != np.sign(vm))
            or (np.min(np.abs(vel)) < 0.5 * abs(vm))
        ):
            continue
        span = float(t[i[-1] + 1] - t[i[0]])
        acc = (_speed_at(series, v, int(i[-1]) + 1, -1) - _speed_at(series, v, int(i[0]), 1)) / span
        out.append(Window(float(t[i[0]]), float(t[i[-1] + 1]), float(vm), float(np.mean(u[i])), kind, acc))
    return out


def _runs(mask: np.ndarray, signal: np.ndarray) -> list[tuple[int, int]]:
    """The [k, j) runs of consecutive samples where ``mask`` holds and ``signal`` keeps the sign it starts with."""
    out, k = [], 0
    while k < mask.size:
        if not mask[k]:
            k += 1
            continue
        j = k
        while j < mask.size and mask[j] and np.sign(signal[j]) == np.sign(signal[k]):
            j += 1
        out.append((k, j))
        k = j
    return out


def _detect_plateaus(t: np.ndarray, v: np.ndarray) -> list[tuple[float, float, str]]:
    dt = float(np.median(np.diff(t)))
    width = max(3, round(0.02 / dt))
    finite = np.where(np.isfinite(v), v, 0.0)
    smooth = np.convolve(finite, np.ones(width) / width, mode="same")
    level = np.abs(smooth)
    flat = (level > 0) & (np.abs(np.gradient(smooth)) * width < STEADY_SPREAD * np.maximum(level, 1e-300))
    out = []
    for k, j in _runs(flat, smooth):
        if t[j - 1] - t[k] >= 0.1:
            out.append((0.5 * (t[k] + t[j - 1]), float(t[j - 1]), "static"))
    return out


def steady_friction(v: np.ndarray, Fc: float, Fs: float, vs: float, sigma2: float) -> np.ndarray:
    """F_ss(v) = sgn(v)·(F_C + (F_S − F_C)·exp(−(v/v_s)²)) + σ₂·v (eqs 1-3 with ż = 0), N·m."""
    return np.sign(v) * (Fc + (Fs - Fc) * np.exp(-((v / vs) ** 2))) + sigma2 * v


def static_map(windows: Sequence[Window], Fs_guess: float | None = None, J: float = 0.0) -> Fit:
    """F_C, F_S, v_s, σ₂ from the steady (speed, torque) points of both directions (step 1; with the inertia
    ``J``, each window's torque less J times its mean acceleration); F_S ≥ F_C is kept by fitting F_S − F_C."""
    v = np.array([w.speed for w in windows])
    F = np.array([w.steady_torque(J) for w in windows])
    if v.size < 3:
        raise ValueError(f"the static map needs at least 3 steady plateaus, got {v.size}")
    a = np.abs(v)
    fast = a >= np.quantile(a, 0.5)
    slope, icept = np.polyfit(a[fast], np.abs(F)[fast], 1) if fast.sum() >= 2 else (0.0, float(np.abs(F).min()))
    Fc0 = max(float(icept), 1e-6 * float(np.abs(F).max()))
    s20 = max(float(slope), 1e-9)
    dF0 = max((Fs_guess or 1.3 * Fc0) - Fc0, 0.05 * Fc0)
    vs0 = 0.3 * float(a.min())

    def residual(p: np.ndarray) -> np.ndarray:
        Fc, dF, vs, s2 = p
        return steady_friction(v, Fc, Fc + dF, vs, s2) - F

    fit = least_squares_fit(residual, ("Fc", "dF", "vs", "sigma2"), {"Fc": Fc0, "dF": dF0, "vs": vs0,
                            "sigma2": s20}, "static map", upper={"vs": 10.0 * float(a.max())})  # fmt: skip
    e = dict(fit.estimates)
    dF = e.pop("dF")
    Fs = e["Fc"].value + dF.value
    # F_S = F_C + ΔF: its error is ΔF's (F_C's is far smaller wherever ΔF is seen at all)
    e["Fs"] = Estimate("Fs", Fs, dF.stderr, e["Fc"].value + dF.low, e["Fc"].value + dF.high, dF.determined,
                       "static map", dF.note)  # fmt: skip
    if e["Fs"].determined and e["Fs"].high - e["Fs"].low > Fs:
        e["Fs"] = _undetermined(e["Fs"], "95 % interval wider than the value")
    return Fit(("Fc", "Fs", "vs", "sigma2"), e, fit.residual_rms, fit.samples, fit.dof, fit.residuals)


def _undetermined(e: Estimate, note: str) -> Estimate:
    return Estimate(e.name, e.value, e.stderr, e.low, e.high, False, e.step, note, e.true)


def inertia(series: JointSeries, windows: Sequence[Window], friction: Callable[[np.ndarray], np.ndarray]) -> Fit:
    """J from the speed changes between consecutive steady windows (step 2): J·(v_b − v_a) = Σ (u_k −
    F_ss(v_k))·T from the end of window a to the start of window b (eq 5 integrated), linear least squares."""
    u, v, t = _held(series), _speed(series), series.t
    dv, impulse = [], []
    for a, b in itertools.pairwise(windows):
        i = np.flatnonzero((t >= a.end) & (t < b.start))
        if i.size == 0 or b.start - a.end > 1.0 or a.speed * b.speed <= 0.0:
            continue
        if not (np.isfinite(u[i]).all() and np.isfinite(v[i]).all()):
            continue
        dt = np.diff(t)[i]
        dv.append(_speed_at(series, v, int(i[-1]) + 1, 1) - _speed_at(series, v, int(i[0]), -1))
        impulse.append(float(np.sum((u[i] - friction(v[i])) * dt)))
    x, y = np.array(dv), np.array(impulse)
    if x.size < 2 or not np.any(x):
        raise ValueError("the inertia needs at least 2 speed changes between steady plateaus")
    J = float(x @ y / (x @ x))
    r = y - J * x
    dof = max(x.size - 1, 1)
    se = math.sqrt(float(r @ r) / dof / float(x @ x))
    return _inertia_fit(J, se, dof, r, "ramps", "the ramps")


def _inertia_fit(J: float, se: float, dof: int, r: np.ndarray, step: str, what: str) -> Fit:
    """J's :class:`Fit` from its estimate, standard error, degrees of freedom and residuals ``r``: the
    t-interval, and not determined when it is wider than J or J is not positive (``what`` do not show it)."""
    tq = _t_quantile(dof)
    note = "95 % interval wider than the value" if 2 * tq * se > J else ""
    if not J > 0:
        note = f"not positive: {what} do not show the inertia"
    est = Estimate("J", J, se, J - tq * se, J + tq * se, not note, step, note)
    return Fit(("J",), {"J": est}, math.sqrt(float(r @ r) / r.size), int(r.size), dof, r)


DISTURBED_SHARE = 1e-3
"""An unexplained torque (RMS per period, the sliding samples' residuals) above this share of F_C is a torque
disturbance (the encoder's floor is far below: 8e-5·F_C for 1 nm of travel on axis A)."""
SLID_DEFLECTIONS = 10.0
"""A sample is in the Coulomb regime once the axis slid this many steady bristle deflections F_C/σ₀ in one
direction (z settled to e⁻¹⁰ of a change, eq 1) at over :data:`STRIBECK_SPEEDS` v_s."""
STRIBECK_SPEEDS = 10.0
"""Speeds (in v_s) above which the Stribeck term of eq (3) is nil (e⁻¹⁰⁰)."""


def coulomb_samples(series: JointSeries, Fc: float, sigma0: float, v_low: float) -> np.ndarray:
    """The samples k whose period [t_k, t_{k+1}] lies in steady sliding: |ω| ≥ ``v_low`` at both ends, one
    direction, and at least :data:`SLID_DEFLECTIONS` deflections F_C/σ₀ travelled in it since the axis last
    reversed or went slower (eq 1: z then sits at its steady F_C/σ₀, ż = 0)."""
    om, th = series.velocity, series.position
    fast = np.abs(om) >= v_low
    same = np.r_[False, np.sign(om[1:]) == np.sign(om[:-1])]
    sliding = same & fast & np.r_[False, fast[:-1]]
    travel = np.zeros(om.size)
    dth = np.abs(np.r_[0.0, np.diff(th)])
    for k in range(1, om.size):  # travel since the last reversal or slow sample
        travel[k] = travel[k - 1] + dth[k] if sliding[k] else 0.0
    settled = (travel >= SLID_DEFLECTIONS * Fc / sigma0) & fast
    # chosen by what is known at t_k, but for the period's own reversal (its sign of F_C): a choice by the
    # speed reached at t_{k+1} would depend on the period's disturbance and bias the estimate
    return np.flatnonzero(settled[:-1] & same[1:])


def inertia_iv(series: JointSeries, Fc: float, sigma2: float, sigma0: float, v_low: float) -> Fit:
    """J, with F_C and σ₂, from every sample in steady sliding (step 2, recorded speed): there eq (5) integrated
    over the period is exact, u_k·T = J·(ω_{k+1} − ω_k) + F_C·sgn(ω)·T + σ₂·(θ_{k+1} − θ_k) (eqs 1-3 with ż = 0;
    a torque disturbance adds its impulse), for the samples :func:`coulomb_samples` picks (``Fc``, ``sigma0``,
    ``v_low``; ``Fc``, ``sigma2`` also build the instrument). The speed change and travel depend on the period's
    disturbance, so least squares would be biased in closed loop; the instruments (u_k − sgn(ω_k)·F_C −
    σ₂ω_k)·T, sgn(ω_k)·T and ω_k·T are known before it (instrumental variables, as robots' IDIM-IV
    identification). The three are estimated together, so J's standard error carries its trade-off with F_C
    and σ₂: covariance s²·(ZᵀX)⁻¹ZᵀZ(XᵀZ)⁻¹."""
    if series.velocity is None or not np.isfinite(series.velocity).all():
        raise ValueError("the sample-wise inertia needs the recorded speed")
    k = coulomb_samples(series, Fc, sigma0, v_low)
    if k.size < 10:
        raise ValueError("the sample-wise inertia needs samples in steady sliding")
    u, om, th, t = _held(series), series.velocity, series.position, series.t
    T = t[k + 1] - t[k]
    sgn = np.sign(om[k])
    y = u[k] * T
    X = np.column_stack([om[k + 1] - om[k], sgn * T, th[k + 1] - th[k]])
    Z = np.column_stack([(u[k] - sgn * Fc - sigma2 * om[k]) * T, sgn * T, om[k] * T])
    zx = Z.T @ X
    beta = np.linalg.solve(zx, Z.T @ y)
    r = y - X @ beta
    dof = max(k.size - 3, 1)
    inv = np.linalg.inv(zx)
    cov = float(r @ r) / dof * inv @ (Z.T @ Z) @ inv.T
    J, se = float(beta[0]), math.sqrt(max(float(cov[0, 0]), 0.0))
    return _inertia_fit(J, se, dof, r, "sliding samples (IV)", "the sliding samples")


def _speed_at(series: JointSeries, v: np.ndarray, k: int, side: int) -> float:
    """ω at sample k: the recorded velocity, else the mean of the 5 position-difference speeds on the plateau's
    ``side`` (−1 before k, +1 from k on)."""
    if series.velocity is not None and math.isfinite(series.velocity[k]):
        return float(series.velocity[k])
    window = v[max(k - 5, 0) : k] if side < 0 else v[k : k + 5]
    return float(np.nanmean(window))


def _segments(series: JointSeries) -> list[tuple[float, float, float]]:
    """(start, end, f) of a presliding bag's frequencies (its plan), else the whole bag at f = 0."""
    prof = experiment_of(series).get("profile") or {}
    if prof.get("type") == "presliding":
        t0, cycles, out = float(prof.get("start_time", 0.0)), int(prof.get("cycles", 1)), []
        for f in prof.get("frequencies", []):
            out.append((t0, t0 + cycles / f, float(f)))
            t0 += cycles / f
        if out:
            return out
    return [(float(series.t[0]), float(series.t[-1]), 0.0)]


def presliding_guess(series: JointSeries, J: float, sigma2: float) -> dict[str, float]:
    """First σ₀, σ₁ from a presliding bag (step 3): u − J·θ̈ = k·θ + c·θ̇ + b regressed at the slowest frequency
    (σ₀ ≈ k) and at the fastest (σ₁ ≈ c − σ₂)."""
    u, v, t = _held(series), _speed(series), series.t
    acc = np.append(np.diff(v) / np.diff(t), math.nan)
    theta_mid = series.position + 0.5 * np.append(np.diff(series.position), math.nan)
    segs = _segments(series)

    def regress(seg: tuple[float, float, float]) -> np.ndarray:
        i = np.flatnonzero((t >= seg[0]) & (t < seg[1]))
        i = i[np.isfinite(u[i]) & np.isfinite(v[i]) & np.isfinite(acc[i])]
        A = np.column_stack([theta_mid[i], v[i], np.ones(i.size)])
        return np.linalg.lstsq(A, u[i] - J * acc[i], rcond=None)[0]

    k = float(regress(min(segs, key=lambda s: s[2] if s[2] > 0 else math.inf))[0])
    c = float(regress(max(segs, key=lambda s: s[2]))[1])
    return {"sigma0": max(k, 1e-3), "sigma1": max(c - sigma2, 1e-3 * math.sqrt(max(k, 1e-3)))}


def breakaway_windows(series: JointSeries) -> list[tuple[int, int]]:
    """(first, last) sample of each creep of a breakaway bag: from where a ramp's torque leaves 0 up to the last
    sample before the axis broke away (the torque falls to 0 again, the release, or the position jumps)."""
    u = _held(series)
    nz = np.isfinite(u) & (u != 0.0)
    out = [(k, j - 1) for k, j in _runs(nz, u) if j - k >= 10]
    return out


def breakaway_guess(series: JointSeries) -> float | None:
    """The largest |u| before each break-away (N·m), the mean over the ramps: a lower bound of F_S."""
    u = _held(series)
    peaks = [float(np.max(np.abs(u[a : b + 1]))) for a, b in breakaway_windows(series)]
    return float(np.mean(peaks)) if peaks else None


# ----------------------------------------------------------------------------------------------- the final fit


def _axis(p: dict[str, float], l_p: float) -> AxisDescription:
    """A rigid axis of J (as J_rot, m = 0+) and the LuGre set ``p``, ideal encoder: the replay's model."""
    mech = MechanicalParams(J_rot=p["J"], m=1e-300, l_p=l_p)
    fr = FrictionParams(sigma0=p["sigma0"], sigma1=p["sigma1"], sigma2=p["sigma2"], Fc=p["Fc"],
                        Fs=max(p["Fs"], p["Fc"]), vs=p["vs"])  # fmt: skip
    return AxisDescription(mech, fr)


def replay_residual(series: JointSeries, part: str, p: dict[str, float]) -> np.ndarray:
    """θ_sim − θ (rad) of the open-loop replay (:func:`~ballscrew_ros.analysis.replay.open_loop`, the model's
    unquantized θ) of ``series`` on the parameters ``p``: every sample of a presliding bag; for a breakaway bag the
    creeps (:func:`breakaway_windows`), each relative to its first sample (what a slip moved is not compared)."""
    from ballscrew_ros.analysis.replay import open_loop

    rep = open_loop(series, _axis(p, 1.0))
    d = rep.theta_true - rep.theta
    if part != "breakaway":
        return d
    return np.concatenate([d[a : b + 1] - d[a] for a, b in breakaway_windows(series)])


def simulation_fit(
    parts: dict[str, JointSeries],
    start: dict[str, float],
    free: Sequence[str] = ("sigma0", "sigma1", "Fs", "vs"),
) -> Fit:
    """The final simulation-error fit (step 4) of ``free`` over the open-loop parts (``presliding``,
    ``breakaway``), the others held at ``start``; residuals in rad (each part's samples as they are)."""
    names = tuple(free)
    used = {k: s for k, s in parts.items() if k in ("presliding", "breakaway")}
    if not used:
        raise ValueError("no open-loop part (presliding, breakaway) to fit the bristle parameters on")

    def residual(x: np.ndarray) -> np.ndarray:
        p = {**start, **dict(zip(names, x.tolist(), strict=True))}
        p["Fs"] = max(p["Fs"], p["Fc"] * (1.0 + 1e-9))
        return np.concatenate([replay_residual(s, k, p) for k, s in used.items()])

    lower = {"Fs": start["Fc"] * (1.0 + 1e-6)}
    return least_squares_fit(residual, names, start, "simulation error", lower=lower, diff_step=1e-4,
                             max_nfev=60)  # fmt: skip


def _packed(p: dict[str, float]) -> np.ndarray:
    """:func:`_axis` of ``p`` as the compiled kernels take it."""
    from ballscrew_ros.physics import integrator

    axis = _axis(p, 1.0)
    return integrator.pack_params(axis.friction, axis.mechanics)


def prediction_fit(
    parts: dict[str, JointSeries],
    start: dict[str, float],
    free: Sequence[str] = ("sigma0", "sigma1", "Fs", "vs"),
    v_top: float | None = None,
) -> Fit:
    """The maximum-likelihood prediction-error fit of ``free`` (step 4 under a torque disturbance) over the
    open-loop parts, with the recorded speed. Given the parameters, the speeds fix each period's disturbance w_k
    (:func:`ballscrew_ros.physics.inverse.disturbances`, which carries z along it), white on the true parameters;
    with white Gaussian w of unknown RMS the likelihood of the speeds, σ profiled out, is
    −log L = (n/2)·log Σw_k² + Σ log g_k, g_k = ∂ω_{k+1}/∂w_k (the change of variables from w to ω), which is the
    least-squares problem of the residuals w_k·(Π g_k)^(1/n): minimising Σw² alone would pull σ₁, which sets the
    presliding gain 1/σ₁, low. The periods used are those solved at ``start``; the covariance is (JᵀJ)⁻¹s² of
    those residuals, where the simulation error's residuals integrate the disturbance and mislead. With F_S and
    v_s free and ``v_top`` (the slowest steady plateau: v_s lies below it) the fit starts from the best point of
    a coarse (F_S, v_s) grid, v_s within [1e-4, 1]·``v_top``: from far off, the likelihood has a valley towards
    v_s → 0, where F_S no longer matters."""
    from ballscrew_ros.analysis.replay import recorded_initial_state
    from ballscrew_ros.physics import inverse

    names = tuple(free)
    used = {k: s for k, s in parts.items() if k in ("presliding", "breakaway")}
    if not used or any(s.velocity is None or not np.isfinite(s.velocity).all() for s in used.values()):
        raise ValueError("the prediction-error fit needs open-loop parts with the recorded speed")

    def periods(series: JointSeries, p: dict[str, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        init = recorded_initial_state(series.description) if series.stamps_ns[0] == 0 else None
        dt = float(np.median(np.diff(series.t)))
        w, _, gain, found, _ = inverse.disturbances(series.velocity, _held(series)[:-1], dt, _packed(p),
                                                    init[2] if init else 0.0, 1e-3 * p["Fc"])  # fmt: skip
        return w, gain, found

    keep = {}
    for k, series in used.items():
        _, gain, found = periods(series, start)
        keep[k] = found & (gain > 0.0)

    def residual(x: np.ndarray) -> np.ndarray:
        p = {**start, **dict(zip(names, x.tolist(), strict=True))}
        ws, logs = [], []
        for k, series in used.items():
            w, gain, _ = periods(series, p)
            ws.append(w[keep[k]])
            logs.append(np.log(np.maximum(gain[keep[k]], 1e-300)))
        return np.concatenate(ws) * math.exp(float(np.mean(np.concatenate(logs))))

    lower, upper = {"Fs": start["Fc"] * (1.0 + 1e-6)}, {"Fs": 10.0 * start["Fc"]}
    x0 = dict(start)
    if v_top is not None and {"Fs", "vs"} <= set(names):
        lower["vs"], upper["vs"] = 1e-4 * v_top, v_top
        grid = [(Fs, vs) for vs in np.geomspace(1e-3 * v_top, v_top, 7)
                for Fs in max(start["Fs"], start["Fc"] * 1.001) * np.geomspace(1.0, 1.6, 5)]  # fmt: skip

        def cost(point: tuple[float, float]) -> float:
            r = residual(np.array([{"Fs": point[0], "vs": point[1]}.get(n, start[n]) for n in names]))
            return float(r @ r)

        with ThreadPoolExecutor(os.cpu_count() or 1) as pool:
            costs = list(pool.map(cost, grid))
        x0["Fs"], x0["vs"] = (float(v) for v in grid[int(np.argmin(costs))])
    return least_squares_fit(residual, names, x0, "prediction error", lower=lower, upper=upper, diff_step=1e-4,
                             max_nfev=60, threads=os.cpu_count() or 1)  # fmt: skip


def _breakaway_only(fit: Fit, notes: list[str]) -> Fit:
    """A fit on a break-away alone, marked for what it cannot tell. σ₁: the creep of a slow ramp moves the
    bristles at ż ≈ u̇/σ₀ and the slip lasts less than a sample, so the damping never shows at the sample rate.
    σ₀, F_S, v_s: the creep is steep in all three and has several minima at the noise floor (axis A of
    test/test_identify.py: one 7-25 % off with intervals of 0.3 %), so the local Jacobian's intervals are not
    to be trusted. Record the presliding part to determine them."""
    est = dict(fit.estimates)
    for n, e in est.items():
        if n == "sigma1":
            est[n] = _undetermined(e, "no presliding part: a break-away's creep does not show the damping")
        elif e.determined:
            est[n] = _undetermined(e, "break-away alone: not unique (several fits at the noise floor)")
    notes.append("no presliding part: σ₁ is not determined; σ₀, F_S, v_s from the break-away alone are not unique")
    return Fit(fit.names, est, fit.residual_rms, fit.samples, fit.dof, fit.residuals)


def _scan_breakaway(series: JointSeries, start: dict[str, float], v_top: float, peak: float) -> dict[str, float]:
    """The (F_S, v_s) of a coarse grid with the smallest breakaway creep error, the others at ``start``: a start
    for the final fit, whose break-away is steep in both. v_s from 1e-3 to 1 × ``v_top`` (the slowest steady
    plateau: v_s lies below it), F_S from 1 to 1.6 × the ``peak`` torque before break-away."""
    best, out = math.inf, {}
    for vs in np.geomspace(1e-3 * v_top, v_top, 13):
        for Fs in peak * np.geomspace(1.0, 1.6, 11):
            if Fs <= start["Fc"]:
                continue
            p = {**start, "vs": float(vs), "Fs": float(Fs)}
            r = replay_residual(series, "breakaway", p)
            if (cost := float(r @ r)) < best:
                best, out = cost, {"vs": float(vs), "Fs": float(Fs)}
    return out


# ------------------------------------------------------------------------------------------------ identify


def identify(
    parts: dict[str, JointSeries],
    truth: AxisDescription | None = None,
    free: Sequence[str] = ("sigma0", "sigma1", "Fs", "vs"),
) -> Identification:
    """Steps 1-4 of the module docstring on the parts given (``plateaus`` is needed for J, F_C and σ₂;
    ``presliding`` and ``breakaway`` for σ₀, σ₁ and, where the static map cannot, F_S and v_s). ``truth``: the
    axis the data came from, to report errors against (default: the one a bag's run description records)."""
    unknown = set(parts) - set(PARTS)
    if unknown:
        raise ValueError(f"unknown part(s) {', '.join(sorted(unknown))}; the parts are {', '.join(PARTS)}")
    if "plateaus" not in parts:
        raise ValueError("identify needs the plateaus part (the static map and the inertia)")
    if truth is None:
        truth = next((a for s in parts.values() if (a := recorded_axis(s)) is not None), None)
    notes: list[str] = []
    residuals: dict[str, dict[str, Any]] = {}
    est: dict[str, Estimate] = {}
    plateaus = parts["plateaus"]
    windows = steady_windows(plateaus)
    Fs_guess = breakaway_guess(parts["breakaway"]) if "breakaway" in parts else None
    smap = static_map(windows, Fs_guess)
    est.update(smap.estimates)
    residuals["static map"] = {"rms_N_m": smap.residual_rms, "points": smap.samples,
                               "plateaus": [[w.speed, w.torque] for w in windows]}  # fmt: skip
    a = np.abs([w.speed for w in windows])
    notes.append(f"static map: {len(windows)} steady plateaus, |v| {a.min():.4g} to {a.max():.4g} rad/s "
                 f"({a.min() / est['vs'].value:.3g} to {a.max() / est['vs'].value:.3g} v_s)")  # fmt: skip
    Fc, s2 = est["Fc"].value, est["sigma2"].value
    Fs_map, vs_map = est["Fs"].value, est["vs"].value

    def fss(v: np.ndarray) -> np.ndarray:
        return steady_friction(v, Fc, max(Fs_map, Fc), vs_map, s2)

    jfit = inertia(plateaus, windows, fss)
    est["J"] = jfit.estimates["J"]
    residuals["ramps"] = {"rms_N_m_s": jfit.residual_rms, "ramps": jfit.samples}
    start = {"J": est["J"].value, "Fc": Fc, "sigma2": s2, "Fs": Fs_map, "vs": vs_map}
    if not est["Fs"].determined and Fs_guess is not None:
        start["Fs"] = max(1.02 * Fs_guess, Fc * 1.001)
    # the guess's J·θ̈ is a small term in presliding: leave it out rather than take an undetermined J
    J_guess = start["J"] if est["J"].determined else 0.0
    guess = presliding_guess(parts["presliding"], J_guess, s2) if "presliding" in parts else None
    if guess is None:
        s0 = 20.0 * start["Fs"] / max(abs(float(np.ptp(parts["breakaway"].position))), 1e-12) \
            if "breakaway" in parts else 1.0  # fmt: skip
        guess = {"sigma0": s0, "sigma1": math.sqrt(s0 * start["J"])}
        notes.append("no presliding part: σ₀, σ₁ start from the break-away's travel")
    start.update(guess)
    open_parts = {k: s for k, s in parts.items() if k in ("presliding", "breakaway")}
    ivfit = None
    if plateaus.velocity is not None and np.isfinite(plateaus.velocity).all() and open_parts:
        # every sliding sample rather than the ramps' impulses: the impulses of a whole ramp carry the
        # encoder's error at its two ends and the disturbance of its settling time
        v_low = STRIBECK_SPEEDS * vs_map if est["vs"].determined else float(a.min())
        try:
            ivfit = inertia_iv(plateaus, Fc, s2, start["sigma0"], v_low)
        except ValueError as exc:  # no σ₀ to tell settled sliding by (no open-loop part), or no such sample
            notes.append(f"J from the ramps: {exc}")
    # the torque the model leaves unexplained per period: a disturbance's RMS (or the encoder's floor)
    unexplained = 0.0 if ivfit is None else ivfit.residual_rms / float(np.median(np.diff(plateaus.t)))
    if ivfit is not None:
        est["J"] = ivfit.estimates["J"]
        residuals["sliding samples"] = {"rms_N_m_s": ivfit.residual_rms, "samples": ivfit.samples,
                                        "unexplained_torque_rms_N_m": unexplained}  # fmt: skip
    if est["J"].determined:  # the static map again, each window's torque less its J·θ̈
        smap = static_map(windows, Fs_guess, est["J"].value)
        est.update(smap.estimates)
        residuals["static map"]["rms_N_m"] = smap.residual_rms
        Fc, s2 = est["Fc"].value, est["sigma2"].value
    start.update({"J": est["J"].value, "Fc": Fc, "sigma2": s2})
    replays: dict[str, Any] = {}
    if open_parts:
        fit_free = [n for n in free if n not in ("Fs", "vs") or not est[n].determined or "breakaway" in parts]
        if not est["vs"].determined:
            start["vs"] = 0.1 * float(a.min())  # v_s lies well below the slowest steady plateau
        disturbed = unexplained > DISTURBED_SHARE * Fc
        presliding = parts.get("presliding")
        predicted = disturbed and presliding is not None and presliding.velocity is not None
        if predicted:
            # the open-loop simulation has no disturbance, and one that dithers the bristles looks like a lower
            # F_S to it; the one-step prediction follows the recorded speed, disturbance and all
            sfit = prediction_fit({"presliding": presliding}, start, fit_free, float(a.min()))
            notes.append(f"a torque disturbance of {unexplained:.3g} N·m RMS per period (the sliding samples): "
                         "σ₀, σ₁, F_S, v_s by the prediction error of the presliding speed")  # fmt: skip
        elif presliding is not None:
            # presliding alone pins σ₀, σ₁ and, through its hysteresis, F_S and v_s; the break-away's creep is
            # so steep in F_S, v_s and σ₀ that its finite-difference Jacobian would claim too much: a check only
            sfit = simulation_fit({"presliding": presliding}, start, fit_free)
        else:  # the break-away alone: from the best of a grid, and from the first guess to test uniqueness
            if Fs_guess is not None:
                start.update(_scan_breakaway(parts["breakaway"], start, float(a.min()), Fs_guess))
            sfit = simulation_fit(open_parts, start, fit_free)
            sfit = _breakaway_only(sfit, notes)
        if presliding is not None and "breakaway" in parts:
            notes.append("breakaway: replayed as a check of the presliding fit, not fitted")
        for name, e in sfit.estimates.items():
            est[name] = e
        if disturbed and not predicted and sfit.estimates:
            # no recorded speed to predict: the simulation error's Stribeck curve is biased by the disturbance
            for n in ("Fs", "vs"):
                if est[n].step == "simulation error":
                    est[n] = _undetermined(est[n], f"a torque disturbance of {unexplained:.3g} N·m RMS (the "
                                           "sliding samples) dithers the bristles: the simulation error cannot "
                                           "tell it from the Stribeck curve")  # fmt: skip
            notes.append(f"a torque disturbance of {unexplained:.3g} N·m RMS per period and no recorded speed: "
                         "F_S and v_s not determined")  # fmt: skip
        final = {**start, **{n: e.value for n, e in sfit.estimates.items()}}
        from ballscrew_ros.analysis.replay import open_loop

        for k, s in open_parts.items():
            r = replay_residual(s, k, final)
            rep = open_loop(s, _axis(final, 1.0))
            replays[k] = rep
            residuals[f"simulation {k}"] = {"rms_rad": float(np.sqrt(np.mean(r * r))), "samples": int(r.size),
                                            "max_rad": float(np.max(np.abs(r)))}  # fmt: skip
    else:
        for n in ("sigma0", "sigma1"):
            est[n] = Estimate(n, start[n], math.inf, 0.0, math.inf, False, "none",
                              "no presliding or breakaway part: not determined by the data")  # fmt: skip
        notes.append("no open-loop part: σ₀, σ₁ are not determined by the data")
    for n in ("Fs", "vs"):
        if not est[n].determined and est[n].step == "static map":
            est[n] = _undetermined(est[n], "the steady plateaus are all well above v_s: not determined by the "
                                   "static map, and no breakaway part")  # fmt: skip
    if truth is not None:
        true = {"J": truth.mechanics.J, **truth.friction.as_dict()}
        est = {k: Estimate(e.name, e.value, e.stderr, e.low, e.high, e.determined, e.step, e.note, true[k])
               for k, e in est.items()}  # fmt: skip
    ordered = {k: est[k] for k in PARAMETERS}
    points = np.array([[w.speed, w.torque] for w in windows])
    return Identification(ordered, residuals, notes, {k: str(s.path) for k, s in parts.items()}, points, replays)


def sort_parts(
    series: Iterable[JointSeries], given: dict[str, JointSeries] | None = None
) -> dict[str, JointSeries]:
    """The parts by name: each bag's ``experiment.part`` (run description), overridden by ``given``;
    ValueError for a bag with none and not given, or two bags of one part."""
    out: dict[str, JointSeries] = {}
    for s in series:
        part = part_of(s)
        if part is None:
            raise ValueError(f"{s.path}: no friction experiment part in its run description; name it with "
                             f"--part NAME=BAG ({', '.join(PARTS)})")  # fmt: skip
        if part in out:
            raise ValueError(f"two bags of part {part}: {out[part].path} and {s.path}")
        out[part] = s
    out.update(given or {})
    return out


# ------------------------------------------------------------------------------------------------ plotting


def plot(result: Identification, path: str | Path, title: str = "") -> Path:
    """The static map (steady points and the fitted F_ss(v), |v| log scale) and, per open-loop part, the
    recorded against the simulated travel (PNG at ``path``, matplotlib Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    n = 1 + len(result.replays)
    fig, axes = plt.subplots(n, 1, figsize=(8, 3.2 * n), constrained_layout=True, squeeze=False)
    ax = axes[0, 0]
    pts = result.points
    e = {k: v.value for k, v in result.estimates.items()}
    if pts.size:
        grid = np.geomspace(max(np.abs(pts[:, 0]).min() * 0.3, 1e-9), np.abs(pts[:, 0]).max() * 1.5, 300)
        for sign, colour in ((1.0, "C0"), (-1.0, "C1")):
            sel = np.sign(pts[:, 0]) == sign
            ax.plot(np.abs(pts[sel, 0]), np.abs(pts[sel, 1]), "o", color=colour, ms=4,
                    label=f"steady plateaus, {'+' if sign > 0 else '−'}")  # fmt: skip
        ax.plot(grid, steady_friction(grid, e["Fc"], max(e["Fs"], e["Fc"]), e["vs"], e["sigma2"]), "k-", lw=0.8,
                label="F_ss(v) identified")  # fmt: skip
        ax.set_xscale("log")
    ax.set_xlabel("|v| (rad/s)")
    ax.set_ylabel("|F| (N·m)")
    ax.legend(fontsize=8)
    for row, (name, rep) in enumerate(result.replays.items(), start=1):
        ax = axes[row, 0]
        ax.plot(rep.t, rep.theta * 1e6, color="0.6", lw=1.6, label="recorded")
        ax.plot(rep.t, rep.theta_true * 1e6, color="C0", lw=0.8, label="simulated, identified")
        ax.set_ylabel(f"{name}: θ (µrad)")
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=8)
    for a in axes[:, 0]:
        a.grid(True, lw=0.3)
    fig.suptitle(title or "identify")
    fig.savefig(path, format="png", dpi=110)
    plt.close(fig)
    return path
