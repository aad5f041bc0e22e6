"""The friction identification sequence of ``experiment friction``: three parts, each sized from the axis.

The parts, for an axis J·θ̈ = u − F (eq 5) with LuGre friction F = σ₀z + σ₁ż + σ₂θ̇ (eqs 1-3):

1. ``plateaus`` (closed loop, reference :class:`~ballscrew_ros.loop.trajectory.Trapezoid`): constant screw speeds
   log-spaced from 0.1·v_s up to ``top`` (3000·v_s, at most F_C/σ₂), first a fast ``inertia`` plateau, each
   direction in descending order with a dwell between: the steady torque of a plateau is the static map F_ss(v) =
   sgn(v)·(F_C + (F_S − F_C)·exp(−(v/v_s)²)) + σ₂·v (eqs 1-3 with ż = 0) — F_C, F_S, v_s, σ₂ — and the S-curve
   ramps, whose peak J·θ̈ is a quarter of F_C, give J. A plateau holds for its settling time (4 travel constants
   g(v)/|v| of eq (1), at least 0.15 s of the loop's own settling) plus a 0.25 s window.
2. ``breakaway`` (open loop, torque source ``ramp``): u = ±rate·t with rate = F_S per second, released (zero
   torque) once θ moved 5·F_S/σ₀ (five bristle deflections at F_S) from where the ramp began; one ramp each way.
3. ``presliding`` (open loop, torque source ``presliding``): 3 cycles of 0.5·F_C·sin(2πft) at f = f_c/32, f_c/8,
   f_c/2, f_c, 2·f_c, f_c = σ₀/(2πσ₁) the bristle corner (within 1 Hz … rate/8): |u| < F_S keeps it presliding,
   F ≈ σ₀z + σ₁ż, so the slow cycles give σ₀ and the fast ones σ₁.

Below the speed where the static map's slope turns positive (:func:`steady_speed`, ≈ 3.3·v_s for the chapter's
axis) steady sliding is unstable for any 1 kHz position loop on a J this small (the map's negative slope, ≈
2(F_S − F_C)/v_s·… N·m·s/rad, is beyond the damping a sampled loop can add): those plateaus stick-slip. They are
recorded all the same (their data fits a model; ``steady`` in the plan says which plateaus reach a steady state).
Pure Python: no ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ballscrew_ros.loop.torque_profile import Presliding, Ramp
from ballscrew_ros.loop.trajectory import Trapezoid, reference_params
from ballscrew_ros.physics import lugre
from ballscrew_ros.physics.axis_file import AxisDescription, preset_axis
from ballscrew_ros.physics.params import TOP_SPEED, TRAVEL

PARTS = ("plateaus", "breakaway", "presliding")
"""The parts of the friction experiment, in the order they run."""

CONTROLLER = {"controller": "smc", "lam": 300.0, "phi": 30.0, "friction_estimate": "none"}
"""The plateaus' law: SMC (eqs 9-11) with a boundary layer wide enough (φ = 30 rad/s, λ = 300/s) that the 1 kHz
loop is linear, not a relay: measured offline on the chapter's axis with a 1 nm encoder, the plateau torques from
10·v_s to 3000·v_s (3 rad/s) equal F_ss(v) to 1e-7, where the §6 gains chatter (≈ 10 % off). Its gain K/φ grows
with the speed (K = F̃(v) + Ĵη, eq 11), so :func:`controller_for` widens φ in proportion above 3 rad/s."""
PHI_SPEED = 3.0
"""The top plateau speed (rad/s) φ = 30 rad/s was measured at."""

LOWEST = 0.1
"""The slowest plateau, in v_s."""
HIGHEST = 3000.0
"""The fastest regular plateau, in v_s (above it the law above chatters on the chapter's axis)."""
PER_DECADE = 3
"""Plateau speeds per decade."""
SETTLE_CONSTANTS = 4.0
"""Travel constants g(v)/|v| of eq (1) a plateau settles for before its window."""
MIN_SETTLE = 0.15
"""Shortest settling of a plateau (s): the loop's own transient after a ramp."""
WINDOW = 0.25
"""Steady window of each plateau (s)."""
MAX_SETTLE = 3.0
"""Longest settling of a plateau (s)."""
RAMP_TIME = 0.02
"""Shortest S-curve between plateaus (s)."""
INERTIA_SHARE = 0.25
"""Peak J·θ̈ of the ramps as a share of F_C: the acceleration torque J is read from."""
INERTIA_RAMP = 0.025
"""Length (s) of the S-curve up to the inertia plateau at that peak acceleration."""
INERTIA_HOLD = 0.1
"""Length (s) of the inertia plateau."""
DWELL = 0.3
"""Rest between the two directions (s)."""
SLOWEST = 1.0
"""Lowest presliding frequency (Hz): its 3 cycles take 3 s."""


@dataclass(frozen=True)
class Part:
    """One part of the sequence: the ``driver`` node (``reference`` or ``torque_source``) with its ROS
    ``params``, the ``controller`` node's params (closed loop) or None (open loop), the plant's ``duration`` (s)
    and the ``experiment`` block of the driver's run description."""

    name: str
    driver: str
    params: dict[str, Any]
    controller: dict[str, Any] | None
    duration: float
    experiment: dict[str, Any] = field(default_factory=dict)


def steady_speed(axis: AxisDescription) -> float:
    """The speed (rad/s) above which the static map F_ss(v) rises (dF_ss/dv ≥ 0 from there on): steady sliding
    at constant speed is stable only above it (for a loop that cannot add the map's negative damping)."""
    f = axis.friction
    v = np.geomspace(1e-3 * f.vs, 1e4 * f.vs, 4001)
    slope = np.diff(lugre.steady_state_friction(v, f))
    falling = np.nonzero(slope < 0.0)[0]
    return float(v[falling[-1] + 1]) if falling.size else 0.0


def plateau_speeds(axis: AxisDescription, per_decade: int = PER_DECADE) -> np.ndarray:
    """The regular plateau speeds (rad/s, ascending): log-spaced, ``per_decade`` a decade, from 0.1·v_s to
    3000·v_s, at most where σ₂·v = F_C and at most 1 % of the top travel speed (at least 30·v_s)."""
    f, l_p = axis.friction, axis.mechanics.l_p
    top = HIGHEST * f.vs
    if f.sigma2 > 0.0:
        top = min(top, f.Fc / f.sigma2)
    top = max(min(top, 0.01 * TOP_SPEED / l_p), 30.0 * f.vs)
    lo = LOWEST * f.vs
    n = max(2, round(per_decade * math.log10(top / lo)) + 1)
    return np.geomspace(lo, top, n)


def controller_for(top: float) -> dict[str, Any]:
    """The plateaus' controller parameters for a top plateau speed ``top`` (rad/s): :data:`CONTROLLER` with φ
    widened by F̃(top)/F̃(3 rad/s) (the bound preset's F̃ of eq 11), so the loop's gain K/φ stays that measured."""
    from ballscrew_ros.control.friction import bound_torque
    from ballscrew_ros.physics.params import get_preset

    bound = get_preset("bound")
    scale = max(1.0, bound_torque(top, bound) / bound_torque(PHI_SPEED, bound))
    return {**CONTROLLER, "phi": CONTROLLER["phi"] * scale}


def plateaus_part(axis: AxisDescription, rate_hz: float = 1000.0, per_decade: int = PER_DECADE) -> Part:
    """Part 1: the trapezoid of plateaus, both directions (see the module docstring)."""
    f, m = axis.friction, axis.mechanics
    J, l_p = m.J, m.l_p
    speeds = [float(v) for v in plateau_speeds(axis, per_decade)[::-1]]
    alpha = INERTIA_SHARE * f.Fc / J  # rad/s², the peak acceleration of every ramp
    v_inertia = 2.0 * alpha * INERTIA_RAMP / math.pi  # reached in INERTIA_RAMP s at that peak (cosine S-curve)
    limit = axis.torque_limit if axis.torque_limit is not None else math.inf
    if f.sigma2 > 0.0:  # friction plus the acceleration torque within half the torque limit
        v_inertia = min(v_inertia, max((0.5 * limit - 1.25 * f.Fc) / f.sigma2, speeds[0]))
    v_inertia = float(max(min(v_inertia, 0.05 * TOP_SPEED / l_p), speeds[0]))
    g = lugre.g(np.array(speeds), f)
    settle = [float(s) for s in np.clip(SETTLE_CONSTANTS * g / np.array(speeds), MIN_SETTLE, MAX_SETTLE)]
    one = [v_inertia, *speeds]
    holds = [INERTIA_HOLD, *(s + WINDOW for s in settle)]
    signed = [*one, 0.0, *(-v for v in one)]
    durations = [*holds, DWELL, *holds]
    settles = [0.0, *settle]
    settles = [*settles, DWELL, *settles]
    ref = Trapezoid(
        speeds=tuple(l_p * v for v in signed),
        durations=tuple(durations),
        ramp_time=RAMP_TIME,
        max_acceleration=alpha * l_p,
        start_time=0.05,
    )
    if ref.reach > TRAVEL:
        raise ValueError(f"the plateaus would travel {ref.reach * 1e3:.4g} mm, beyond ±{TRAVEL * 1e3:g} mm")
    v_steady = steady_speed(axis)
    plan = []
    for i, (p, v, s) in enumerate(zip(ref.plateaus(), signed, settles, strict=True)):
        kind = "inertia" if i in (0, len(one) + 1) else ("dwell" if v == 0.0 else "static")
        plan.append({
            "speed": v, "speed_mm_s": v * l_p * 1e3, "start": p["start"], "end": p["end"],
            "settled": p["start"] + s if kind == "static" else p["end"], "kind": kind,
            "steady": bool(kind == "static" and abs(v) >= 3.0 * v_steady),
        })  # fmt: skip
    experiment = {
        "speeds": [float(v) for v in signed],
        "plateaus": plan,
        "v_steady": v_steady,
        "peak_acceleration": alpha,
        "inertia_speed": v_inertia,
        "controller": controller_for(speeds[0]),
    }
    return Part("plateaus", "reference", reference_params(ref), controller_for(speeds[0]), ref.duration + 0.1,
                experiment)  # fmt: skip


def breakaway_part(axis: AxisDescription) -> Part:
    """Part 2: a slow torque ramp each way to break-away, released after 5·F_S/σ₀ of motion."""
    f = axis.friction
    profile = Ramp(rate=f.Fs, cap=1.2 * f.Fs, release=5.0 * f.Fs / f.sigma0, rest=0.2, ramps=2, start_time=0.05)
    experiment = {"profile": profile.describe(), "release_deflections": 5.0}
    return Part("breakaway", "torque_source", _profile_params(profile), None, profile.duration, experiment)


def presliding_part(axis: AxisDescription, rate_hz: float = 1000.0) -> Part:
    """Part 3: sines of 0.5·F_C below break-away about the bristle corner f_c = σ₀/(2πσ₁)."""
    f = axis.friction
    top = rate_hz / 8.0
    corner = min(f.sigma0 / (2.0 * math.pi * f.sigma1), top) if f.sigma1 > 0.0 else top
    freqs = tuple(min(max(corner * k, SLOWEST), top) for k in (1 / 32, 1 / 8, 1 / 2, 1.0, 2.0))
    profile = Presliding(amplitude=0.5 * f.Fc, frequencies=tuple(dict.fromkeys(freqs)), cycles=3, start_time=0.05)
    experiment = {"profile": profile.describe(), "corner_hz": corner}
    return Part("presliding", "torque_source", _profile_params(profile), None, profile.duration + 0.05, experiment)


def _profile_params(profile: Ramp | Presliding) -> dict[str, Any]:
    """The torque source's parameters for ``profile``."""
    d = profile.describe()
    out = {"profile": d.pop("type")}
    d.pop("duration")
    if "frequencies" in d:
        d["frequencies_hz"] = d.pop("frequencies")
    return {**out, **d}


def friction_parts(
    axis: AxisDescription | None = None,
    parts: tuple[str, ...] = PARTS,
    rate_hz: float = 1000.0,
    per_decade: int = PER_DECADE,
) -> list[Part]:
    """The parts of the sequence for ``axis`` (None: the chapter's, Table 1 and the Table 2 ``true`` preset),
    each's ``experiment`` with ``kind``, ``part``, ``sequence`` and ``index`` first."""
    axis = preset_axis("true") if axis is None else axis
    build = {
        "plateaus": lambda: plateaus_part(axis, rate_hz, per_decade),
        "breakaway": lambda: breakaway_part(axis),
        "presliding": lambda: presliding_part(axis, rate_hz),
    }
    unknown = [p for p in parts if p not in build]
    if unknown:
        raise ValueError(f"unknown part(s) {', '.join(unknown)}; choose from {', '.join(PARTS)}")
    out = []
    for i, name in enumerate(parts):
        part = build[name]()
        head = {"kind": "friction", "part": name, "sequence": list(parts), "index": i}
        out.append(Part(part.name, part.driver, part.params, part.controller, part.duration,
                        {**head, **part.experiment}))  # fmt: skip
    return out
