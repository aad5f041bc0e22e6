"""Plant physics: LuGre friction (eqs 1-3), the ball-screw axis (eqs 4-5), its stiff integrator and presets; the
optional two-mass axis with backlash (§2.1, :mod:`ballscrew_ros.physics.backlash`)."""

from ballscrew_ros.physics.params import (
    BOUND,
    MECHANICS,
    NOMINAL,
    PRESETS,
    TRUE,
    BacklashParams,
    FrictionParams,
    MechanicalParams,
    get_preset,
)

__all__ = [
    "BOUND",
    "MECHANICS",
    "NOMINAL",
    "PRESETS",
    "TRUE",
    "BacklashParams",
    "FrictionParams",
    "MechanicalParams",
    "get_preset",
]
