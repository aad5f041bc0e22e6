"""Friction estimate f̂ and uncertainty bound F̃ used by the laws (eqs 10-11 with Table 2 hat / tilde presets).

f̂ needs the bristle state z, which is not measured, so a copy of eq (1) with the nominal (hat) parameters runs
inside the controller, driven either by the *reference* velocity (``feedforward``) or by the *measured*
velocity (``observer``). Over each zero-order hold the driving velocity v is frozen and eq (1) is solved
exactly: ẑ relaxes to sgn(v)·ĝ(v) at rate |v|/ĝ(v) (explicit Euler would be unstable for |v| > 2ĝ/T).
"""

from __future__ import annotations

import math

from ballscrew_ros.physics.params import FrictionParams


def g(v: float, p: FrictionParams) -> float:
    """Eq (3) for a scalar: g(v) = (F_C + (F_S − F_C)·exp(−(v/v_s)²)) / σ₀ (rad)."""
    return (p.Fc + (p.Fs - p.Fc) * math.exp(-((v / p.vs) ** 2))) / p.sigma0


def bound_torque(v: float, p: FrictionParams) -> float:
    """F̃(v) = F̃_c + (F̃_s − F̃_c)·exp(−(v/ṽ_s)²) + σ̃₂|v| (N·m): the bound on the friction mismatch."""
    return p.Fc + (p.Fs - p.Fc) * math.exp(-((v / p.vs) ** 2)) + p.sigma2 * abs(v)


class FrictionEstimate:
    """LuGre copy with nominal parameters; ``mode`` is ``none``, ``feedforward`` or ``observer``."""

    def __init__(self, mode: str, params: FrictionParams, dt: float) -> None:
        if mode not in ("none", "feedforward", "observer"):
            raise ValueError(f"unknown friction estimate mode {mode!r}")
        self.mode = mode
        self.params = params
        self.dt = dt
        self.z = 0.0

    def velocity(self, omega: float, omega_ref: float) -> float:
        """The velocity that drives the copy: θ̇_r (feedforward) or the measured ω (observer)."""
        return omega_ref if self.mode == "feedforward" else omega

    def torque(self, v: float) -> float:
        """Eq (2) with hats at the current ẑ: F̂ = σ̂₀ẑ + σ̂₁·dẑ/dt + σ̂₂v (N·m); 0 for ``none``."""
        if self.mode == "none":
            return 0.0
        p = self.params
        zd = v - abs(v) * self.z / g(v, p)
        return p.sigma0 * self.z + p.sigma1 * zd + p.sigma2 * v

    def advance(self, v: float) -> None:
        """Exact solution of eq (1) over one hold of length dt with v frozen."""
        if self.mode == "none" or v == 0.0:
            return
        gv = g(v, self.params)
        z_ss = math.copysign(gv, v)
        self.z = z_ss + (self.z - z_ss) * math.exp(-abs(v) * self.dt / gv)
