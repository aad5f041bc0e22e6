"""The axis as two masses coupled across a deadband (§2.1 backlash), an option of the plant (off by default).

Eq (4) lumps screw, motor and table into one inertia J = J_rot + m·l_p². With backlash the nut drives the table
only in contact, through the axial stiffness k_a and damping c_a of screw, nut and bearings:

    J_rot·θ̈ + F(θ̇, z) = u − l_p·F_c          (screw and motor, LuGre friction F of eqs (1)-(3))
    m·ẍ_t = F_c − c_t·ẋ_t                      (table; c_t an optional viscous friction of its guides)
    F_c = 0 in the gap −b₋ < δ < b₊,  k_a·(δ ∓ b±) + c_a·δ̇ in contact,  δ = l_p·θ − x_t

with b₊ + b₋ = ``backlash`` (:class:`~ballscrew_ros.physics.params.BacklashParams`, which cites its default
values). Contact changes are events of the integrator (:mod:`ballscrew_ros.physics.twomass`), as v = 0 is.

:class:`TwoMassPlant` has the interface of :class:`~ballscrew_ros.physics.axis.BallScrewPlant` (``state`` is the
screw's (θ, ω, z); ``x`` is the *table* travel), plus ``table`` = (x_t, ẋ_t). :func:`make_plant` builds either;
:func:`table_state` reads (x_t, ẋ_t) from either (for the rigid axis x_t = l_p·θ).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ballscrew_ros import bounds
from ballscrew_ros.physics import integrator, twomass
from ballscrew_ros.physics.axis import BallScrewPlant, PlantState, step_inputs
from ballscrew_ros.physics.params import MECHANICS, TRUE, BacklashParams, FrictionParams, MechanicalParams
from ballscrew_ros.physics.twomass_stage import _contact

_NO_LOG = np.empty((0, 3))


class TableState(NamedTuple):
    """Table travel x_t (m) and velocity ẋ_t (m/s)."""

    x: float
    v: float


def pack_coupling(coupling: BacklashParams, mechanics: MechanicalParams) -> np.ndarray:
    """q = (l_p, m, k_a, c_a, c_t, b₊, b₋, has_gap) as the float64 array the kernels take."""
    bp, bm = coupling.edges
    c = coupling
    return np.array(
        [mechanics.l_p, mechanics.m, c.stiffness, c.damping, c.table_viscous, bp, bm, float(c.backlash > 0.0)]
    )


def rest_delta(coupling: BacklashParams, omega: float, l_p: float) -> float:
    """δ = l_p·θ − x_t of a table carried steadily at screw speed ω (rad/s): on the edge ahead (ω > 0) or behind
    (ω < 0), deflected by the guides' viscous force c_t·l_p·ω over k_a; centred in the gap at rest (m)."""
    bp, bm = coupling.edges
    if omega == 0.0:
        return 0.5 * (bp - bm)
    return (bp if omega > 0.0 else -bm) + coupling.table_viscous * l_p * omega / coupling.stiffness


class TwoMassPlant:
    """Screw and table coupled across a deadband, stepped under zero-order-hold torque (module docstring).

    ``state`` = screw (θ, ω, z) as :class:`PlantState`; :attr:`table` = (x_t, ẋ_t); :attr:`x` = x_t. ``tol`` is
    the integrator's tolerance on θ (rad), on δ it is tol·l_p (m). :attr:`stats`: accepted and rejected substeps,
    v = 0 events, Newton iterations and failures, contact events (:data:`twomass.CONTACTS`).
    """

    def __init__(
        self,
        coupling: BacklashParams,
        friction: FrictionParams = TRUE,
        mechanics: MechanicalParams = MECHANICS,
        state: tuple[float, ...] = (0.0, 0.0, 0.0),
        tol: float = integrator.DEFAULT_TOL,
    ) -> None:
        bounds.positive("tol", tol)
        if coupling.rigid:
            raise ValueError("TwoMassPlant needs a finite stiffness; a rigid axis is BallScrewPlant (make_plant)")
        self.coupling = coupling
        self.friction = friction
        self.mechanics = mechanics
        self.J = mechanics.J_rot
        self.tol = float(tol)
        self._p = integrator.pack_params(friction, mechanics)
        self._p[6] = mechanics.J_rot  # the screw side's inertia: eq (5) without the table
        self._q = pack_coupling(coupling, mechanics)
        self._y = np.zeros(4)  # (v, z, δ, w)
        self.stats = np.zeros(twomass.N_STATS, dtype=np.int64)
        self.reset(state)

    def reset(self, state: tuple[float, ...] = (0.0, 0.0, 0.0), t: float = 0.0) -> None:
        """Set (θ, ω, z) — the table placed by :func:`rest_delta` with ẋ_t = l_p·ω — or (θ, ω, z, x_t, ẋ_t)."""
        y = tuple(map(float, state))
        if len(y) not in (3, 5) or not all(map(math.isfinite, y)):
            raise ValueError(f"state must be 3 or 5 finite numbers (theta, omega, z[, x_t, v_t]), got {state!r}")
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        l_p = self.mechanics.l_p
        theta, omega, z = y[:3]
        if len(y) == 3:
            delta, w = rest_delta(self.coupling, omega, l_p), l_p * omega
        else:
            delta, w = l_p * theta - y[3], y[4]
        self._theta = theta
        self._y[:] = (omega, z, delta, w)
        self.t = float(t)
        self._h = 1e-3
        self._s = 0.0
        self._c = 0.0
        self._u_prev = math.nan
        self.stats[:] = 0

    @property
    def state(self) -> PlantState:
        """Screw angle θ (rad), speed ω (rad/s), bristle deflection z (rad)."""
        return PlantState(self._theta, float(self._y[0]), float(self._y[1]))

    @property
    def delta(self) -> float:
        """δ = l_p·θ − x_t (m): the nut's lead over the table."""
        return float(self._y[2])

    @property
    def table(self) -> TableState:
        """Table travel x_t (m) and velocity ẋ_t (m/s)."""
        return TableState(self.mechanics.l_p * self._theta - float(self._y[2]), float(self._y[3]))

    @property
    def x(self) -> float:
        """Table travel x_t (m)."""
        return self.table.x

    @property
    def accepted_steps(self) -> int:
        """Accepted integrator substeps since construction or :meth:`reset`."""
        return int(self.stats[integrator.ACCEPTED])

    @property
    def contact(self) -> int:
        """+1: the nut pushes the table ahead (δ ≥ b₊), −1: behind (δ ≤ −b₋), 0: in the gap."""
        bp, bm = self.coupling.edges
        return 1 if self.delta >= bp else (-1 if self.delta <= -bm else 0)

    def contact_force(self) -> float:
        """F_c at the current state (N); 0 in the gap."""
        c = self.contact if self.coupling.backlash > 0.0 else 1
        dd = self.mechanics.l_p * self._y[0] - self._y[3]
        return float(_contact(self._y[2], dd, float(c), self._q)[0])

    def friction_torque(self) -> float:
        """Eq (2) at the current state (N·m)."""
        from ballscrew_ros.physics import lugre

        return float(lugre.friction(self._y[0], self._y[1], self.friction))

    @property
    def coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """The compiled step's constants: the integrator's (friction and mechanics) and the coupling's."""
        return self._p, self._q

    def save(self) -> np.ndarray:
        """The stepping state as a compiled loop takes it (:data:`~ballscrew_ros.physics.integrator.S_FIELDS`)."""
        return np.array([self._theta, *self._y, self._h, self._s, self._c, self._u_prev, self.t])

    def load(self, S: np.ndarray) -> None:
        """Take back the stepping state :meth:`save` gave, as a compiled loop left it."""
        self._theta, self._y[:] = float(S[0]), S[1:5]
        self._h, self._s, self._c, self._u_prev, self.t = (float(x) for x in S[5:10])

    def step(self, u: float, dt: float = 1e-3) -> PlantState:
        """Advance by ``dt`` seconds under constant torque ``u`` (N·m); returns the screw's new state."""
        u, dt = step_inputs(u, dt)
        h_jump = integrator.jump_step(u - self._u_prev, self.tol, self._p, integrator.H_JUMP_FACTOR)
        theta, h, s, c, ok = twomass.advance(
            self._theta,
            self._y,
            u,
            dt,
            self._p,
            self._q,
            self.tol,
            integrator.DEFAULT_V_WEIGHT,
            self._h,
            self._s,
            self._c,
            h_jump,
            self.stats,
            _NO_LOG,
        )
        if not ok:
            raise RuntimeError(f"plant integrator failed at t={self.t} s (u={u} N·m): step size underflow")
        self._theta, self._h, self._s, self._c, self._u_prev = theta, h, s, c, u
        self.t += dt
        return self.state


Plant = BallScrewPlant | TwoMassPlant


def make_plant(
    friction: FrictionParams = TRUE,
    mechanics: MechanicalParams = MECHANICS,
    coupling: BacklashParams | None = None,
    state: tuple[float, ...] = (0.0, 0.0, 0.0),
    tol: float = integrator.DEFAULT_TOL,
) -> Plant:
    """The plant for ``coupling``: None → today's rigid axis (:class:`BallScrewPlant`, eq (5)); a rigid coupling
    without backlash → the same axis, the guides' c_t added to σ₂ as c_t·l_p²; otherwise :class:`TwoMassPlant`."""
    if coupling is None or coupling.rigid:
        if coupling is not None and coupling.table_viscous > 0.0:
            friction = friction.replace(sigma2=friction.sigma2 + coupling.table_viscous * mechanics.l_p**2)
        if len(state) != 3:
            raise ValueError(f"a rigid axis' state is (theta, omega, z), got {state!r}")
        return BallScrewPlant(friction=friction, mechanics=mechanics, state=state, tol=tol)  # type: ignore[arg-type]
    return TwoMassPlant(coupling, friction, mechanics, state, tol)


def table_state(plant: Plant) -> TableState:
    """(x_t, ẋ_t) of either plant (m, m/s): the table of a :class:`TwoMassPlant`, l_p·(θ, ω) of a rigid axis."""
    if isinstance(plant, TwoMassPlant):
        return plant.table
    l_p = plant.mechanics.l_p
    return TableState(l_p * plant.state.theta, l_p * plant.state.omega)


def screw_angle_for_table(plant: Plant, theta_table: float, omega: float) -> float:
    """Screw angle θ (rad) that puts the table of a plant reset to (θ, ω, z) at l_p·``theta_table``."""
    if isinstance(plant, TwoMassPlant):
        l_p = plant.mechanics.l_p
        return theta_table + rest_delta(plant.coupling, omega, l_p) / l_p
    return theta_table
