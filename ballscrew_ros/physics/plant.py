"""The ball-screw axis, eq (5): J·θ̈ + F(θ̇, z) = u with LuGre friction F of eqs (1)-(3).

:class:`BallScrewPlant` holds the state (θ, ω, z) and advances it over one zero-order-hold sample with
:meth:`BallScrewPlant.step`. This is the single plant code path used by the offline simulator and the ROS plant
node. Non-finite torques are rejected before they reach the physics.

NOTE: the integrator here is a temporary scipy placeholder; the fast stiff integrator replaces it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ballscrew_ros.physics import lugre
from ballscrew_ros.physics.params import MECHANICS, TRUE, FrictionParams, MechanicalParams


class PlantState(NamedTuple):
    """Screw angle θ (rad), speed ω (rad/s), mean bristle deflection z (rad)."""

    theta: float
    omega: float
    z: float


class BallScrewPlant:
    """Ball-screw stage with LuGre friction, stepped under zero-order-hold torque."""

    def __init__(
        self,
        friction: FrictionParams = TRUE,
        mechanics: MechanicalParams = MECHANICS,
        state: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        self.friction = friction
        self.mechanics = mechanics
        self.J = mechanics.J
        self.t = 0.0
        self.state = PlantState(*map(float, state))

    def reset(self, state: tuple[float, float, float] = (0.0, 0.0, 0.0), t: float = 0.0) -> None:
        self.state = PlantState(*map(float, state))
        self.t = float(t)

    @property
    def x(self) -> float:
        """Table travel x = l_p·θ (m)."""
        return self.mechanics.l_p * self.state.theta

    def friction_torque(self) -> float:
        """Eq (2) at the current state (N·m)."""
        return float(lugre.friction(self.state.omega, self.state.z, self.friction))

    def step(self, u: float, dt: float = 1e-3) -> PlantState:
        """Advance by ``dt`` seconds under constant torque ``u`` (N·m); returns the new state."""
        if not math.isfinite(u):
            raise ValueError(f"torque command must be finite, got {u!r}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        from ballscrew_ros.physics.ground_truth import replay

        y = replay(np.array([u]), dt, self.state, self.friction, self.mechanics, rtol=1e-8, atol=1e-12)[-1]
        self.state = PlantState(float(y[0]), float(y[1]), float(y[2]))
        self.t += dt
        return self.state
