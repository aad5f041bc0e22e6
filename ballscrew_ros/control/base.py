"""The controller interface shared by the offline simulator and the ROS controller node.

One :meth:`Controller.compute` call is one sample k: it takes the measured (θ_k, ω_k) and the reference sample k,
returns the torque to hold over [t_k, t_k + T) and advances the controller's own state (ξ and ẑ) to k + 1.

Shared pieces of eqs (8)-(10) for n = 2, with e = θ − θ_r, ė = ω − θ̇_r, ξ = ∫e:

* s = (d/dt + λ)²ξ = ė + 2λe + λ²ξ (8);  s_c = (d/dt + λ)(d/dt − λ)ξ = ė − λ²ξ (14);
* û = −f̂ + θ̈_r − 3λ²e − 3λė − λ³ξ (10), turned into torque u_eq = F̂ + J_law·(θ̈_r − 3λ²e − 3λė − λ³ξ)
  with J_law = Ĵ (``consistent``, ``eta_torque``) or 1 (``literal``); F̂ = −J_law·f̂ is the friction estimate.

ξ is integrated by the trapezoidal rule *including* e_k: ξ_k = ξ_{k−1} + T·(e_{k−1} + e_k)/2, ξ_0 = 0, so ξ
matches ∫₀ᵗ e to second order and a run that starts on the reference has ξ = 0 exactly.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import ClassVar, NamedTuple

from ballscrew_ros.control.config import ControllerConfig
from ballscrew_ros.control.friction import FrictionEstimate, bound_torque


class ReferenceSample(NamedTuple):
    """Setpoint at one instant: angle θ_r (rad), speed θ̇_r (rad/s), acceleration θ̈_r (rad/s²)."""

    theta: float
    omega: float
    alpha: float


class ControlOutput(NamedTuple):
    """Torque to apply (N·m, after saturation), s and s_c (rad/s), û and the robust part as torques (N·m)."""

    torque: float
    s: float
    s_c: float
    u_eq: float
    u_switch: float


class ControllerState(NamedTuple):
    """What a bumpless switch carries over: ξ (rad·s), e_{k−1} (rad; NaN before the first sample), ẑ (rad)."""

    xi: float
    e_prev: float
    z_hat: float


def limit_torque(u: float, max_torque: float = math.inf) -> float:
    """The torque guard of the control path: ValueError if ``u`` is not finite, else clip to ±max_torque."""
    u = float(u)
    if not math.isfinite(u):
        raise ValueError(f"torque must be finite, got {u!r}")
    return min(max(u, -max_torque), max_torque)


def sat(x: float) -> float:
    """Saturation function of eq (11): x clipped to [−1, 1]."""
    return min(max(x, -1.0), 1.0)


class Controller(ABC):
    """A sliding-mode law of the chapter. Subclasses implement :meth:`robust` (the v_c / K_f part)."""

    name: ClassVar[str]
    default_sampling_c: ClassVar[float] = 1.0

    def __init__(self, config: ControllerConfig) -> None:
        if not isinstance(config, ControllerConfig):
            raise ValueError(f"config must be a ControllerConfig, got {type(config).__name__}")
        self.config = config
        self.friction = FrictionEstimate(config.friction_estimate_for(self.name), config.nominal_params, config.dt)
        self._bound = config.bound_params
        self._lam = config.lam
        self._J = config.law_inertia
        self._bound_on_ref = config.bound_velocity == "reference"
        self._c = config.sampling_c if config.sampling_c is not None else self.default_sampling_c
        self.reset()

    # --- state -------------------------------------------------------------------------------------------
    def reset(self, z_hat: float = 0.0) -> None:
        """Back to ξ = 0, no previous sample, ẑ = ``z_hat`` (e.g. the steady deflection when starting moving)."""
        self.xi = 0.0
        self.e_prev = math.nan
        self.friction.z = float(z_hat)

    @property
    def state(self) -> ControllerState:
        return ControllerState(self.xi, self.e_prev, self.friction.z)

    def load_state(self, state: ControllerState) -> None:
        """Take over ξ, e_{k−1} and ẑ (a bumpless switch)."""
        self.xi, self.e_prev, self.friction.z = float(state.xi), float(state.e_prev), float(state.z_hat)

    # --- the law -----------------------------------------------------------------------------------------
    def gain(self, v: float) -> float:
        """K = F̃(v) + η as a torque (N·m), eq (11); v is θ̇_r or ω (``bound_velocity``)."""
        return bound_torque(v, self._bound) + self.config.eta_torque

    def layer(self, K: float) -> float:
        """Boundary layer φ, widened to max(φ, c·T·K/J_law) when ``sampling_aware``."""
        if self.config.sampling_aware:
            return max(self.config.phi, self._c * self.config.dt * K / self._J)
        return self.config.phi

    @abstractmethod
    def robust(self, s: float, s_c: float, v: float) -> float:
        """The robust part as a torque (N·m): −K·sat(s/φ) (11), −K·sat((s+s_c)/φ) (15) or K_f(s, s_c) (17)."""

    def compute(self, t: float, theta: float, omega: float, ref: ReferenceSample, steps: int = 1) -> ControlOutput:
        """One sample: torque for [t, t+T) from measured θ (rad), ω (rad/s) and the reference sample.

        ``steps``: periods since the previous computed sample (> 1 when samples were skipped, e.g. by a controller
        that fell behind a realtime loop): ξ's trapezoid and ẑ's hold then span steps·T.
        """
        if not (isinstance(steps, int) and steps >= 1):
            raise ValueError(f"{self.name}: steps must be an integer >= 1, got {steps!r}")
        for label, value in (
            ("t", t),
            ("theta", theta),
            ("omega", omega),
            *zip(("theta_r", "omega_r", "alpha_r"), ref, strict=True),
        ):
            if not math.isfinite(value):
                raise ValueError(f"{self.name}: {label} must be finite, got {value!r}")
        lam = self._lam
        e = theta - ref.theta
        ed = omega - ref.omega
        if not math.isnan(self.e_prev):
            self.xi += 0.5 * self.config.dt * steps * (self.e_prev + e)
        self.e_prev = e
        xi = self.xi
        s = ed + 2.0 * lam * e + lam * lam * xi
        s_c = ed - lam * lam * xi
        v_f = self.friction.velocity(omega, ref.omega)
        u_eq = self.friction.torque(v_f) + self._J * (
            ref.alpha - 3.0 * lam * lam * e - 3.0 * lam * ed - lam * lam * lam * xi
        )
        u_sw = self.robust(s, s_c, ref.omega if self._bound_on_ref else omega)
        torque = limit_torque(u_eq + u_sw, self.config.max_torque)
        self.friction.advance(v_f, steps)
        return ControlOutput(torque, s, s_c, u_eq, u_sw)
