"""The ball-screw axis, eq (5): J·θ̈ + F(θ̇, z) = u with LuGre friction F of eqs (1)-(3).

:class:`BallScrewPlant` holds the state (θ, ω, z) and advances it over one zero-order-hold sample with
:meth:`BallScrewPlant.step`. This is the single plant code path used by the offline simulator and the ROS plant
node. Non-finite torques are rejected before they reach the physics. The stiff time integration (adaptive
Radau IIA with v = 0 events) is :mod:`ballscrew_ros.physics.integrator`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ballscrew_ros import bounds
from ballscrew_ros.physics import integrator, lugre
from ballscrew_ros.physics.params import MECHANICS, TRUE, FrictionParams, MechanicalParams


class PlantState(NamedTuple):
    """Screw angle θ (rad), speed ω (rad/s), mean bristle deflection z (rad)."""

    theta: float
    omega: float
    z: float


def step_inputs(u: float, dt: float) -> tuple[float, float]:
    """A plant step's torque u (N·m) and hold dt (s) as floats; ValueError unless u is finite and dt finite > 0."""
    try:
        u = float(u)
        dt = float(dt)
    except (TypeError, ValueError):
        raise ValueError(f"torque and dt must be real numbers, got u={u!r}, dt={dt!r}") from None
    if not math.isfinite(u):
        raise ValueError(f"torque command must be finite, got {u!r}")
    if not (math.isfinite(dt) and dt > 0.0):  # inline: the hot path of every step
        bounds.positive("dt", dt)  # raises, saying why
    return u, dt


class BallScrewPlant:
    """Ball-screw stage with LuGre friction, stepped under zero-order-hold torque.

    ``tol`` is the integrator's absolute local error tolerance on θ (rad); the default keeps table travel
    within 1 nm of a tight scipy reference on the chapter's scenarios. :attr:`stats` counts accepted and
    rejected substeps, v = 0 events and Newton iterations since construction or :meth:`reset`.
    """

    def __init__(
        self,
        friction: FrictionParams = TRUE,
        mechanics: MechanicalParams = MECHANICS,
        state: tuple[float, float, float] = (0.0, 0.0, 0.0),
        tol: float = integrator.DEFAULT_TOL,
    ) -> None:
        bounds.positive("tol", tol)
        self.friction = friction
        self.mechanics = mechanics
        self.J = mechanics.J
        self.tol = float(tol)
        self._p = integrator.pack_params(friction, mechanics)
        self.stats = np.zeros(integrator.N_STATS, dtype=np.int64)
        self.reset(state)

    def reset(self, state: tuple[float, float, float] = (0.0, 0.0, 0.0), t: float = 0.0) -> None:
        """Set the state (θ, ω, z) and time; clears the integrator's memory and :attr:`stats`."""
        y = tuple(map(float, state))
        if len(y) != 3 or not all(map(math.isfinite, y)):
            raise ValueError(f"state must be three finite numbers (theta, omega, z), got {state!r}")
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        self.state = PlantState(*y)
        self.t = float(t)
        self._h = 1e-3
        self._s = 0.0
        self._u_prev = math.nan
        self.stats[:] = 0

    @property
    def accepted_steps(self) -> int:
        """Accepted integrator substeps since construction or :meth:`reset`."""
        return int(self.stats[integrator.ACCEPTED])

    @property
    def x(self) -> float:
        """Table travel x = l_p·θ (m)."""
        return self.mechanics.l_p * self.state.theta

    def friction_torque(self) -> float:
        """Eq (2) at the current state (N·m)."""
        return float(lugre.friction(self.state.omega, self.state.z, self.friction))

    @property
    def coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """The compiled step's constants: the integrator's (friction and mechanics) and the coupling's."""
        return self._p, np.zeros(0)

    def save(self) -> np.ndarray:
        """The stepping state as a compiled loop takes it (:data:`~ballscrew_ros.physics.integrator.S_FIELDS`)."""
        return np.array([*self.state, 0.0, 0.0, self._h, self._s, 0.0, self._u_prev, self.t])

    def load(self, S: np.ndarray) -> None:
        """Take back the stepping state :meth:`save` gave, as a compiled loop left it."""
        self.state = PlantState(float(S[0]), float(S[1]), float(S[2]))
        self._h, self._s, self._u_prev, self.t = float(S[5]), float(S[6]), float(S[8]), float(S[9])

    def step(self, u: float, dt: float = 1e-3) -> PlantState:
        """Advance by ``dt`` seconds under constant torque ``u`` (N·m), eqs (1)-(5); returns the new state."""
        u, dt = step_inputs(u, dt)
        theta, omega, z = self.state
        h_jump = integrator.jump_step(u - self._u_prev, self.tol, self._p, integrator.H_JUMP_FACTOR)
        theta, omega, z, h, s, ok = integrator.advance(
            theta,
            omega,
            z,
            u,
            dt,
            self._p,
            self.tol,
            integrator.DEFAULT_V_WEIGHT,
            self._h,
            self._s,
            h_jump,
            self.stats,
        )
        if not ok:
            raise RuntimeError(f"plant integrator failed at t={self.t} s (u={u} N·m): step size underflow")
        self._h, self._s, self._u_prev = h, s, u
        self.state = PlantState(theta, omega, z)
        self.t += dt
        return self.state
