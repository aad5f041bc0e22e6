"""Friction estimate f̂ and uncertainty bound F̃ used by the laws (eqs 10-11 with Table 2 hat / tilde presets).

f̂ needs the bristle state z, which is not measured, so a copy of eq (1) with the nominal (hat) parameters runs
inside the controller, driven either by the *reference* velocity (``feedforward``) or by the *measured*
velocity (``observer``). Over each zero-order hold [t_k, t_k + T) the driving velocity v is frozen and eq (1) is
solved exactly: ẑ(t_k + τ) = z_∞ + (ẑ_k − z_∞)·e^{−aτ} with z_∞ = sgn(v)·ĝ(v), a = |v|/ĝ(v) (explicit Euler
would be unstable for |v| > 2ĝ/T).

The torque held over the sample is the *hold average* of eq (2) along that solution,
F̂_k = σ̂₀·mean(ẑ) + σ̂₁·(ẑ_{k+1} − ẑ_k)/T + σ̂₂·v, both terms in closed form (:func:`hold_average`). Evaluating
eq (2) at t_k instead (instantaneous dẑ/dt = v − |v|ẑ_k/ĝ) over-weights the bristle transient: just after a
reference reversal ẑ_k ≈ −z_∞, so dẑ/dt ≈ 2v and σ̂₁·2v (≈ 150 N·m on sin 2πt · 5 mm at 1 kHz) is held for the
whole sample although ẑ settles within a fraction of it; the hold average bounds that impulse by σ̂₁·|Δẑ| ≤ 2σ̂₁ĝ.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ballscrew_ros.physics.params import FrictionParams


def g(v: float, p: FrictionParams) -> float:
    """Eq (3) for a scalar: g(v) = (F_C + (F_S − F_C)·exp(−(v/v_s)²)) / σ₀ (rad)."""
    return (p.Fc + (p.Fs - p.Fc) * math.exp(-((v / p.vs) ** 2))) / p.sigma0


def bound_torque(v: float, p: FrictionParams) -> float:
    """F̃(v) = F̃_c + (F̃_s − F̃_c)·exp(−(v/ṽ_s)²) + σ̃₂|v| (N·m): the bound on the friction mismatch."""
    return p.Fc + (p.Fs - p.Fc) * math.exp(-((v / p.vs) ** 2)) + p.sigma2 * abs(v)


class Hold(NamedTuple):
    """Eq (1) over one hold with v frozen: ẑ at its end (rad), its mean over the hold (rad), F̂ averaged (N·m)."""

    z_next: float
    z_mean: float
    torque: float


def hold_average(z: float, v: float, dt: float, p: FrictionParams) -> Hold:
    """Exact solution of eq (1) over [0, dt) from ẑ(0) = ``z`` at frozen v, and eq (2) averaged over it.

    With x = a·dt, a = |v|/ĝ(v): ẑ(dt) = z_∞ + (z − z_∞)e^{−x}, mean(ẑ) = z_∞ + (z − z_∞)(1 − e^{−x})/x and the
    mean of dẑ/dt is (ẑ(dt) − z)/dt, so mean(F̂) = σ̂₀·mean(ẑ) + σ̂₁·(ẑ(dt) − z)/dt + σ̂₂·v. v = 0: ẑ is frozen.
    """
    if v == 0.0:
        return Hold(z, z, p.sigma0 * z)
    gv = g(v, p)
    z_ss = math.copysign(gv, v)
    x = abs(v) * dt / gv
    decay = -math.expm1(-x)  # 1 − e^{−x}, exact for small x
    z_next = z_ss + (z - z_ss) * (1.0 - decay)
    z_mean = z_ss + (z - z_ss) * (decay / x if x > 1e-300 else 1.0)
    return Hold(z_next, z_mean, p.sigma0 * z_mean + p.sigma1 * (z_next - z) / dt + p.sigma2 * v)


class FrictionEstimate:
    """LuGre copy with nominal parameters; ``mode`` is ``none``, ``feedforward`` or ``observer``.

    ``none`` applies no torque but keeps the copy running on θ̇_r, so a bumpless switch to a law with the
    feedforward (``auto`` mixes them at 1 kHz: SMC none, CSMC/FSMC feedforward) hands over the ẑ built up.
    """

    def __init__(self, mode: str, params: FrictionParams, dt: float) -> None:
        if mode not in ("none", "feedforward", "observer"):
            raise ValueError(f"unknown friction estimate mode {mode!r}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        self.mode = mode
        self.params = params
        self.dt = dt
        self.z = 0.0

    def velocity(self, omega: float, omega_ref: float) -> float:
        """The velocity that drives the copy: the measured ω (observer), else θ̇_r."""
        return omega if self.mode == "observer" else omega_ref

    def torque(self, v: float) -> float:
        """F̂ to hold over the next sample: eq (2) with hats averaged over the hold (N·m); 0 for ``none``."""
        if self.mode == "none":
            return 0.0
        return hold_average(self.z, v, self.dt, self.params).torque

    def advance(self, v: float, steps: int = 1) -> None:
        """ẑ to the end of the hold: the exact solution of eq (1) over steps·dt with v frozen (in every mode)."""
        self.z = hold_average(self.z, v, self.dt * steps, self.params).z_next
