"""Parameters of the ball-screw stage: Table 1 (mechanics) and Table 2 (LuGre friction presets).

All values are SI: rad, rad/s, N·m, kg·m², m. The chapter's lead pitch of 1.5923 mm/rad is stored as
``l_p = 1.5923e-3`` m/rad, so table travel is ``x = l_p·θ``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields


@dataclass(frozen=True, slots=True)
class MechanicalParams:
    """Table 1: screw + motor inertia ``J_rot`` (kg·m²), moving mass ``m`` (kg), lead pitch ``l_p`` (m/rad)."""

    J_rot: float = 2.12e-4
    m: float = 62.4
    l_p: float = 1.5923e-3

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"MechanicalParams.{f.name} must be finite and > 0, got {value!r}")

    @property
    def J(self) -> float:
        """Effective inertia of eq (4)-(5): J = J_rot + m·l_p² (kg·m²)."""
        return self.J_rot + self.m * self.l_p**2

    def travel(self, theta: float) -> float:
        """Table travel x = l_p·θ (m) for a screw angle θ (rad)."""
        return self.l_p * theta

    def angle(self, x: float) -> float:
        """Screw angle θ = x / l_p (rad) for a table travel x (m)."""
        return x / self.l_p


@dataclass(frozen=True, slots=True)
class FrictionParams:
    """One LuGre parameter set of Table 2 (eqs 1-3).

    sigma0: bristle stiffness σ₀ (N·m/rad); sigma1: bristle damping σ₁ (N·m·s/rad);
    sigma2: viscous coefficient σ₂ (N·m·s/rad); Fc: Coulomb torque F_C (N·m);
    Fs: static (break-away) torque F_S (N·m); vs: Stribeck velocity v_s (rad/s).
    """

    sigma0: float
    sigma1: float
    sigma2: float
    Fc: float
    Fs: float
    vs: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value):
                raise ValueError(f"FrictionParams.{f.name} must be finite, got {value!r}")
        for name in ("sigma0", "Fc", "Fs", "vs"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"FrictionParams.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("sigma1", "sigma2"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"FrictionParams.{name} must be >= 0, got {getattr(self, name)!r}")
        if self.Fs < self.Fc:
            raise ValueError(f"FrictionParams: Fs ({self.Fs}) must be >= Fc ({self.Fc})")

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def replace(self, **changes: float) -> FrictionParams:
        return FrictionParams(**{**asdict(self), **changes})


MECHANICS = MechanicalParams()
"""Table 1 of the chapter."""

TRUE = FrictionParams(sigma0=1e5, sigma1=math.sqrt(1e5), sigma2=0.4, Fc=6.24, Fs=9.36, vs=0.001)
"""Table 2, first column: the plant's actual friction."""

NOMINAL = FrictionParams(sigma0=2e5, sigma1=2 * math.sqrt(1e5), sigma2=1.2, Fc=6.24, Fs=9.36, vs=0.005)
"""Table 2, hat values: the model the controllers assume for f̂."""

BOUND = FrictionParams(sigma0=1e5, sigma1=math.sqrt(1e5), sigma2=1.0, Fc=6.24, Fs=9.36, vs=0.005)
"""Table 2, tilde values: the parameters that size the uncertainty bound F̃ (and so K = F̃ + η)."""

PRESETS: dict[str, FrictionParams] = {"true": TRUE, "nominal": NOMINAL, "bound": BOUND}


def get_preset(name: str) -> FrictionParams:
    """Return the Table 2 preset ``true``, ``nominal`` or ``bound``; a clear ValueError otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown friction preset {name!r}; choose one of {sorted(PRESETS)}") from None


def travel(angle: str) -> property:
    """A run's property in table travel, l_p·``angle`` (m; x = l_p·θ, eq (5)), for a class with ``l_p``."""
    return property(lambda self: self.l_p * getattr(self, angle), doc=f"l_p·{angle} (m of table travel)")
