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
from abc import ABC
from typing import ClassVar

import numpy as np

from ballscrew_ros.control import kernel
from ballscrew_ros.control.config import ControllerConfig
from ballscrew_ros.control.samples import ControllerState, ControlOutput, ReferenceSample, limit_torque, sat

__all__ = ["ControlOutput", "Controller", "ControllerState", "ReferenceSample", "limit_torque", "sat"]


class Controller(ABC):
    """A sliding-mode law of the chapter over its compiled kernel (:func:`~ballscrew_ros.control.kernel.
    law_step`): its constants in :attr:`P` (:func:`~ballscrew_ros.control.kernel.pack`), ξ, e_{k−1} and ẑ in
    :attr:`X`. Subclasses name the law and its sampling constant c."""

    name: ClassVar[str]
    default_sampling_c: ClassVar[float] = 1.0

    def __init__(self, config: ControllerConfig) -> None:
        if not isinstance(config, ControllerConfig):
            raise ValueError(f"config must be a ControllerConfig, got {type(config).__name__}")
        self.config = config
        self.friction_mode = config.friction_estimate_for(self.name)
        self.P = kernel.pack(self.name, config, self.default_sampling_c)
        self.X = np.zeros(kernel.N_X)
        self._out, self._work = np.zeros(5), np.empty(kernel.N_WORK)  # results, the law's scratch
        self.reset()

    # --- state -------------------------------------------------------------------------------------------
    def reset(self, z_hat: float = 0.0) -> None:
        """Back to ξ = 0, no previous sample, ẑ = ``z_hat`` (e.g. the steady deflection when starting moving)."""
        self.X[:] = (0.0, math.nan, float(z_hat))

    @property
    def xi(self) -> float:
        """ξ = ∫e (rad·s), trapezoidal over the samples so far."""
        return float(self.X[kernel.XI])

    @property
    def e_prev(self) -> float:
        """e_{k−1} (rad); NaN before the first sample."""
        return float(self.X[kernel.E_PREV])

    @property
    def z_hat(self) -> float:
        """ẑ of the friction estimate's copy of eq (1) (rad)."""
        return float(self.X[kernel.Z_HAT])

    @property
    def state(self) -> ControllerState:
        return ControllerState(*map(float, self.X))

    def load_state(self, state: ControllerState) -> None:
        """Take over ξ, e_{k−1} and ẑ (a bumpless switch)."""
        self.X[:] = tuple(map(float, state))

    def resync(self, theta: float, omega: float, ref: ReferenceSample) -> None:
        """A bumpless restart at a sample after the law was away (its process stalled while the axis moved on):
        ξ such that s = 0 there (8), so no integral of the stale samples is applied, and ẑ at the steady state of
        eq (1) for the velocity the estimate follows (ω with the observer, else θ̇_r)."""
        lam = float(self.P[kernel.P_LAM])
        e, e_dot = float(theta) - float(ref[0]), float(omega) - float(ref[1])
        v = float(omega) if self.P[kernel.P_MODE] == kernel.OBSERVER else float(ref[1])
        xi = -(e_dot + 2.0 * lam * e) / (lam * lam)
        self.X[:] = (xi, math.nan, kernel.steady_z(v, self.P, kernel.P_NOMINAL))

    # --- the law -----------------------------------------------------------------------------------------
    def gain(self, v: float) -> float:
        """K = F̃(v) + η as a torque (N·m), eq (11); v is θ̇_r or ω (``bound_velocity``)."""
        return kernel.gain(self.P, float(v))

    def layer(self, K: float) -> float:
        """Boundary layer φ, widened to max(φ, c·T·K/J_law) when ``sampling_aware``."""
        return kernel.layer(self.P, float(K))

    def robust(self, s: float, s_c: float, v: float) -> float:
        """The robust part as a torque (N·m): −K·sat(s/φ) (11), −K·sat((s+s_c)/φ) (15) or K_f(s, s_c) (17)."""
        return kernel.robust(self.P, float(s), float(s_c), float(v), self._work)

    def compute(self, t: float, theta: float, omega: float, ref: ReferenceSample, steps: int = 1) -> ControlOutput:
        """One sample: torque for [t, t+T) from measured θ (rad), ω (rad/s) and the reference sample.

        ``steps``: periods since the previous computed sample (> 1 when samples were skipped, e.g. by a controller
        that fell behind a realtime loop): ξ's trapezoid and ẑ's hold then span steps·T.
        """
        if not (isinstance(steps, int) and steps >= 1):
            raise ValueError(f"{self.name}: steps must be an integer >= 1, got {steps!r}")
        out = self._out
        status = kernel.law_step(self.P, self.X, float(t), float(theta), float(omega), float(ref[0]),
                                 float(ref[1]), float(ref[2]), steps, out, self._work)  # fmt: skip
        if status != kernel.OK:
            raise ValueError(kernel.failure(self.name, status, out[0], (t, theta, omega, *ref)))
        return ControlOutput(float(out[0]), float(out[1]), float(out[2]), float(out[3]), float(out[4]))
