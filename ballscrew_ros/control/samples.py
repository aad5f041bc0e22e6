"""The values a law takes and gives per sample (no compiled code: the reference and the configuration read them
without loading the laws)."""

from __future__ import annotations

import math
from typing import NamedTuple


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
