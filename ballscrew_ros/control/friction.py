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

from typing import NamedTuple

from ballscrew_ros.control import kernel
from ballscrew_ros.physics.params import FrictionParams


def g(v: float, p: FrictionParams) -> float:
    """Eq (3) for a scalar: g(v) = (F_C + (F_S − F_C)·exp(−(v/v_s)²)) / σ₀ (rad)."""
    return kernel.g(float(v), kernel.friction_block(p), 0)


def bound_torque(v: float, p: FrictionParams) -> float:
    """F̃(v) = F̃_c + (F̃_s − F̃_c)·exp(−(v/ṽ_s)²) + σ̃₂|v| (N·m): the bound on the friction mismatch."""
    return kernel.bound_torque(float(v), kernel.friction_block(p), 0)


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
    return Hold(*kernel.hold_average(float(z), float(v), float(dt), kernel.friction_block(p), 0))
