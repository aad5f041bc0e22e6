"""Open-loop experiments on the plant: presliding, break-away and the Stribeck curve (eqs 1-5).

Each function runs a fresh :class:`~ballscrew_ros.physics.axis.BallScrewPlant` under a prescribed torque held over
1 ms samples and returns plain figures (SI units). They back ``python -m ballscrew_ros demo`` and make the model's
friction behaviour visible before any controller is involved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ballscrew_ros.physics import lugre
from ballscrew_ros.physics.axis import BallScrewPlant
from ballscrew_ros.physics.params import MECHANICS, TRUE, FrictionParams


@dataclass(frozen=True, slots=True)
class PreslidingResult:
    torque: float  # N·m, held after the ramp
    ramp_time: float  # s, 0 = torque step
    theta_final: float  # rad, displacement at the end
    theta_spring: float  # rad, u/σ₀ (the bristle spring alone)
    theta_quasistatic: float  # rad, −g₀·ln(1 − u/F_S): eq (1) integrated for slow monotone loading
    max_abs_omega_late: float  # rad/s over the last half of the hold: ~0 when stuck


def presliding(
    torque: float, ramp_time: float = 0.5, hold_time: float = 0.2, friction: FrictionParams = TRUE
) -> PreslidingResult:
    """Ramp the torque to a value below F_S, then hold it: the axis stays stuck in presliding (eq 1).

    For slow monotone loading from z = 0, eq (1) with v > 0 gives dz/dθ = 1 − z/g₀, so θ = −g₀·ln(1 − σ₀z/F_S):
    the displacement exceeds the spring value u/σ₀ (part of it is plastic), and a fast torque step adds more.
    """
    plant = BallScrewPlant(friction=friction)
    dt = 1e-3
    n_ramp, n_hold = round(ramp_time / dt), round(hold_time / dt)
    for k in range(n_ramp):
        plant.step(torque * (k + 1) / n_ramp, dt)
    omegas = np.array([plant.step(torque, dt).omega for _ in range(n_hold)])
    g0 = friction.Fs / friction.sigma0
    return PreslidingResult(
        torque=torque,
        ramp_time=ramp_time,
        theta_final=plant.state.theta,
        theta_spring=torque / friction.sigma0,
        theta_quasistatic=-g0 * np.log1p(-torque / friction.Fs),
        max_abs_omega_late=float(np.max(np.abs(omegas[n_hold // 2 :]))),
    )


@dataclass(frozen=True, slots=True)
class BreakawayResult:
    ramp_rate: float  # N·m/s
    breakaway_torque: float  # N·m, torque when the displacement leaves the presliding range
    theta_threshold: float  # rad, the gross-sliding criterion
    omega_at_breakaway: float  # rad/s


def breakaway(
    ramp_rate: float = 10.0, friction: FrictionParams = TRUE, presliding_multiple: float = 10.0
) -> BreakawayResult:
    """Ramp the torque from rest until gross sliding: θ beyond ``presliding_multiple``·F_S/σ₀.

    LuGre's break-away torque depends on the rate of force application (Canudas et al. 1995): it approaches F_S
    for slow ramps and drops below it for fast ones.
    """
    plant = BallScrewPlant(friction=friction)
    dt = 1e-3
    threshold = presliding_multiple * friction.Fs / friction.sigma0
    for k in range(1, round(2.0 * friction.Fs / (ramp_rate * dt)) + 1):
        u = ramp_rate * k * dt
        state = plant.step(u, dt)
        if state.theta > threshold:
            return BreakawayResult(ramp_rate, u, threshold, state.omega)
    raise RuntimeError(f"no break-away up to 2·F_S at {ramp_rate} N·m/s")


@dataclass(frozen=True, slots=True)
class StribeckPoint:
    torque: float  # N·m applied
    omega: float  # rad/s, speed reached at steady state
    friction_model: float  # N·m, F_ss(ω) from the Stribeck curve
    friction_measured: float  # N·m, eq (2) at the final state


def stribeck_points(
    torques: np.ndarray, settle_time: float = 0.5, friction: FrictionParams = TRUE
) -> list[StribeckPoint]:
    """Constant torques above F_C: the speed settles where u = F_ss(ω) on the stable (viscous) branch."""
    out = []
    for u in np.asarray(torques, dtype=float):
        plant = BallScrewPlant(friction=friction)
        for _ in range(round(settle_time / 1e-3)):
            plant.step(float(u), 1e-3)
        w = plant.state.omega
        out.append(
            StribeckPoint(
                torque=float(u),
                omega=w,
                friction_model=float(lugre.steady_state_friction(w, friction)),
                friction_measured=plant.friction_torque(),
            )
        )
    return out


def travel_um(theta: float) -> float:
    """Table travel in µm for a screw angle in rad (reporting edge only)."""
    return MECHANICS.travel(theta) * 1e6
