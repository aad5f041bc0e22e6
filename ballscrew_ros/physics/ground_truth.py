"""Reference solutions of the plant with scipy's stiff solvers (LSODA / Radau), for tests and benchmarks.

Slow (seconds per simulated second) but trustworthy at rtol 1e-10, atol 1e-13. scipy is a test dependency;
nothing on the 1 kHz path imports this module.
"""

from __future__ import annotations

import numpy as np

from ballscrew_ros import require
from ballscrew_ros.physics.params import MECHANICS, TRUE, BacklashParams, FrictionParams, MechanicalParams


def rhs(y: np.ndarray, u: float, p: FrictionParams, J: float) -> np.ndarray:
    """Eqs (1)-(5) as a first-order system in y = (θ, ω, z) under a constant torque u."""
    _, w, z = y
    gv = (p.Fc + (p.Fs - p.Fc) * np.exp(-((w / p.vs) ** 2))) / p.sigma0
    zd = w - abs(w) * z / gv
    F = p.sigma0 * z + p.sigma1 * zd + p.sigma2 * w
    return np.array([w, (u - F) / J, zd])


def replay(
    torques: np.ndarray,
    dt: float = 1e-3,
    y0: tuple[float, float, float] = (0.0, 0.0, 0.0),
    friction: FrictionParams = TRUE,
    mechanics: MechanicalParams = MECHANICS,
    method: str = "LSODA",
    rtol: float = 1e-10,
    atol: float = 1e-13,
) -> np.ndarray:
    """Integrate a zero-order-hold torque sequence; returns states (len(torques)+1, 3) at the sample instants."""
    require("scipy")
    from scipy.integrate import solve_ivp

    J = mechanics.J
    out = np.empty((len(torques) + 1, 3))
    out[0] = y = np.asarray(y0, dtype=float)
    for k, u in enumerate(np.asarray(torques, dtype=float)):
        sol = solve_ivp(
            lambda _t, yy, u=u: rhs(yy, u, friction, J),
            (0.0, dt),
            y,
            method=method,
            rtol=rtol,
            atol=atol,
            first_step=1e-9,
        )
        if not sol.success:
            raise RuntimeError(f"{method} failed at sample {k}: {sol.message}")
        out[k + 1] = y = sol.y[:, -1]
    return out


def rhs_two_mass(
    y: np.ndarray, u: float, c: int, p: FrictionParams, mechanics: MechanicalParams, coupling: BacklashParams
) -> np.ndarray:
    """The two-mass axis with backlash (:mod:`ballscrew_ros.physics.backlash`) in y = (θ, ω, z, δ, ẋ_t), contact
    mode c (+1 ahead, −1 behind, 0 gap): eq (5) for the screw with J_rot and u − l_p·F_c, m·ẍ_t = F_c − c_t·ẋ_t."""
    theta, w, z, d, wt = y
    l_p, dd = mechanics.l_p, mechanics.l_p * w - wt
    bp, bm = coupling.edges
    fc = 0.0 if c == 0 else coupling.stiffness * (d - (bp if c > 0 else -bm)) + coupling.damping * dd
    screw = rhs(np.array([theta, w, z]), u - l_p * fc, p, mechanics.J_rot)
    return np.array([screw[0], screw[1], screw[2], dd, (fc - coupling.table_viscous * wt) / mechanics.m])


def replay_two_mass(
    torques: np.ndarray,
    coupling: BacklashParams,
    dt: float = 1e-3,
    y0: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0),
    friction: FrictionParams = TRUE,
    mechanics: MechanicalParams = MECHANICS,
    method: str = "LSODA",
    rtol: float = 1e-10,
    atol: float = 1e-13,
) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold replay of the two-mass axis from y0 = (θ, ω, z, δ, ẋ_t), restarted at every gap edge
    (terminal events at δ = b₊ and δ = −b₋, the new contact mode from the sign of δ̇ there); δ's tolerance is
    atol·l_p. Returns (states (len(torques)+1, 5) at the sample instants, contact event times from the start)."""
    require("scipy")
    from scipy.integrate import solve_ivp

    bp, bm = coupling.edges
    gap = coupling.backlash > 0.0
    scale = np.array([1.0, 1.0, 1.0, mechanics.l_p, mechanics.l_p])

    def mode(y: np.ndarray, prev: int) -> int:
        if not gap:
            return 1
        d, dd = y[3], mechanics.l_p * y[1] - y[4]
        if d > bp + 1e-18 or (d >= bp - 1e-18 and dd > 0.0):
            return 1
        if d < -bm - 1e-18 or (d <= -bm + 1e-18 and dd < 0.0):
            return -1
        return 0 if -bm - 1e-18 <= d <= bp + 1e-18 else prev

    def edge_ahead(_t: float, y: np.ndarray, *_: object) -> float:
        return y[3] - bp

    def edge_behind(_t: float, y: np.ndarray, *_: object) -> float:
        return y[3] + bm

    edge_ahead.terminal = edge_behind.terminal = True  # type: ignore[attr-defined]

    def events(c: int) -> tuple:
        """Only the crossing that leaves mode c's region (a restart on an edge must not re-trigger it)."""
        edge_ahead.direction = -1.0 if c > 0 else 1.0  # type: ignore[attr-defined]
        edge_behind.direction = 1.0 if c < 0 else -1.0  # type: ignore[attr-defined]
        return (edge_ahead, edge_behind)

    out = np.empty((len(torques) + 1, 5))
    out[0] = y = np.asarray(y0, dtype=float)
    c, times = mode(y, 0), []
    for k, u in enumerate(np.asarray(torques, dtype=float)):
        t = 0.0
        while True:
            sol = solve_ivp(
                lambda _t, yy, u=u, c=c: rhs_two_mass(yy, u, c, friction, mechanics, coupling),
                (t, dt),
                y,
                method=method,
                rtol=rtol,
                atol=atol * scale,
                first_step=1e-9,
                events=events(c) if gap else None,
            )
            if not sol.success:
                raise RuntimeError(f"{method} failed at sample {k}: {sol.message}")
            y = sol.y[:, -1]
            if sol.status != 1:
                break
            hit = 0 if sol.t_events[0].size else 1
            t, y = float(sol.t_events[hit][0]), sol.y_events[hit][0].copy()
            y[3] = bp if hit == 0 else -bm
            c = mode(y, c)
            times.append(k * dt + t)
        out[k + 1] = y
    return out, np.array(times)
