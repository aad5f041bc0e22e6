"""Parameters of the ball-screw stage: Table 1 (mechanics) and Table 2 (LuGre friction presets).

All values are SI: rad, rad/s, N·m, kg·m², m. The chapter's lead pitch of 1.5923 mm/rad is stored as
``l_p = 1.5923e-3`` m/rad, so table travel is ``x = l_p·θ``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from ballscrew_ros import bounds


@dataclass(frozen=True, slots=True)
class MechanicalParams:
    """Table 1: screw + motor inertia ``J_rot`` (kg·m²), moving mass ``m`` (kg), lead pitch ``l_p`` (m/rad)."""

    J_rot: float = 2.12e-4
    m: float = 62.4
    l_p: float = 1.5923e-3

    def __post_init__(self) -> None:
        for f in fields(self):
            bounds.positive(f"MechanicalParams.{f.name}", getattr(self, f.name))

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

TRAVEL = 0.1
"""Stroke of the table either side of its start (m), |x| ≤ 100 mm: assumed (the chapter gives no stroke), and
within the offline loop's divergence bound (100 rad = 159 mm), so a larger input is refused, not "diverged"."""
TOP_SPEED = 1.0
"""Top table speed (m/s): 6000 rpm, a servo motor's usual rating, on Table 1's 10 mm lead (also assumed)."""

TRUE = FrictionParams(sigma0=1e5, sigma1=math.sqrt(1e5), sigma2=0.4, Fc=6.24, Fs=9.36, vs=0.001)
"""Table 2, first column: the plant's actual friction."""

NOMINAL = FrictionParams(sigma0=2e5, sigma1=2 * math.sqrt(1e5), sigma2=1.2, Fc=6.24, Fs=9.36, vs=0.005)
"""Table 2, hat values: the model the controllers assume for f̂."""

BOUND = FrictionParams(sigma0=1e5, sigma1=math.sqrt(1e5), sigma2=1.0, Fc=6.24, Fs=9.36, vs=0.005)
"""Table 2, tilde values: the parameters that size the uncertainty bound F̃ (and so K = F̃ + η)."""

PRESETS: dict[str, FrictionParams] = {"true": TRUE, "nominal": NOMINAL, "bound": BOUND}


AXIAL_STIFFNESS = 1.0e8
"""Axial rigidity k_a of screw, nut and bearings (N/m) for Table 1's screw (:class:`BacklashParams`)."""

CONTACT_DAMPING = 2.0 * math.sqrt(AXIAL_STIFFNESS * MECHANICS.m)
"""c_a (N·s/m): the table critically damped on k_a, a fully plastic impact (§2.1; :class:`BacklashParams`)."""


@dataclass(frozen=True, slots=True)
class BacklashParams:
    """The screw/nut coupling of the two-mass axis with a deadband (§2.1; :mod:`ballscrew_ros.physics.backlash`).

    backlash: total width of the deadband (m of table travel, ≥ 0); asymmetry: a ∈ (−1, 1) splits it into the
    edges b₊ = backlash·(1 + a)/2 (screw ahead, pushing the table forward) and b₋ = backlash·(1 − a)/2, the
    chapter's unsymmetrical deadband; stiffness: axial stiffness k_a of screw, nut and support bearings (N/m;
    ``math.inf`` = rigid, only with backlash 0); damping: c_a (N·s/m) across the contact; table_viscous: c_t
    (N·s/m), viscous friction of the table's guides (0: Table 2's F already lumps the guides into the screw's
    friction torque, eq (4)).

    Defaults. k_a = 1e8 N/m (:data:`AXIAL_STIFFNESS`) is the feed-screw system's axial rigidity from THK's
    catalogue formula ("Rigidity of the feed screw system", THK Ball Screw general catalogue): 1/K = 1/K_S +
    1/K_N + 1/K_B + 1/K_H with the shaft K_S = A·E/(1000·L) N/µm (fixed–free; A = π·d₁²/4 mm², E = 2.06e5
    N/mm², L mm). Table 1's lead 2π·l_p = 10 mm and 62.4 kg are a Ø25 mm, 10 mm-lead screw's class: root
    d₁ ≈ 21.4 mm and L = 500 mm give K_S ≈ 148 N/µm; with a preloaded nut and a bearing pair of the catalogues'
    usual several hundred to 1000 N/µm (K_N ≈ 600, K_B ≈ 1000, K_H → ∞) K ≈ 106 N/µm. c_a (:data:`CONTACT_DAMPING`
    = 2·√(k_a·m) ≈ 1.6e5 N·s/m) damps the table on the contact critically, so an impact does not rebound: the
    classical model's "fully plastic" impacts of §2.1. A structural damping ratio (ζ ≈ 0.05 of the 266 Hz
    contact mode, c_a ≈ 6e3 N·s/m) gives the "modern" model's almost elastic impacts and transient vibrations.
    Like eq (4), the model lets a contact pull (F_c < 0 while δ̇ < 0 in contact ahead) until δ leaves it.
    """

    backlash: float = 0.0
    asymmetry: float = 0.0
    stiffness: float = AXIAL_STIFFNESS
    damping: float = CONTACT_DAMPING
    table_viscous: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and not math.isnan(value)):
                raise ValueError(f"BacklashParams.{f.name} must be a real number, got {value!r}")
        for name in ("backlash", "damping", "table_viscous"):
            bounds.non_negative(f"BacklashParams.{name}", getattr(self, name))
        if not -1.0 < self.asymmetry < 1.0:
            raise ValueError(f"BacklashParams.asymmetry must be in (-1, 1), got {self.asymmetry!r}")
        if not self.stiffness > 0.0:
            raise ValueError(f"BacklashParams.stiffness must be > 0 (math.inf = rigid), got {self.stiffness!r}")
        if self.rigid and self.backlash > 0.0:
            raise ValueError("BacklashParams: a deadband (backlash > 0) needs a finite stiffness")

    @property
    def rigid(self) -> bool:
        """Infinite stiffness: the axis is one body, eq (5)."""
        return math.isinf(self.stiffness)

    @property
    def edges(self) -> tuple[float, float]:
        """(b₊, b₋) (m): contact ahead at δ = l_p·θ − x_t ≥ b₊, behind at δ ≤ −b₋."""
        return 0.5 * self.backlash * (1.0 + self.asymmetry), 0.5 * self.backlash * (1.0 - self.asymmetry)

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def replace(self, **changes: float) -> BacklashParams:
        return BacklashParams(**{**asdict(self), **changes})


def get_preset(name: str) -> FrictionParams:
    """Return the Table 2 preset ``true``, ``nominal`` or ``bound``; a clear ValueError otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown friction preset {name!r}; choose one of {sorted(PRESETS)}") from None


def travel(angle: str) -> property:
    """A run's property in table travel, l_p·``angle`` (m; x = l_p·θ, eq (5)), for a class with ``l_p``."""
    return property(lambda self: self.l_p * getattr(self, angle), doc=f"l_p·{angle} (m of table travel)")
