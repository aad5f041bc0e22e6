"""Reference solutions of the plant with scipy's stiff solvers (LSODA / Radau), for tests and benchmarks.

Slow (seconds per simulated second) but trustworthy at rtol 1e-10, atol 1e-13. scipy is a test dependency;
nothing on the 1 kHz path imports this module.
"""

from __future__ import annotations

import numpy as np

from ballscrew_ros import require
from ballscrew_ros.physics.params import MECHANICS, TRUE, FrictionParams, MechanicalParams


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
