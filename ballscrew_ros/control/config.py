"""Controller configuration: the §6 gains, the scaling *reading* of the law, the friction estimate, fuzzy MFs.

One frozen, validated dataclass shared by the offline simulator and the ROS controller node (which maps its
parameters onto it and reuses this validation in its on-set callback). Bad values raise ValueError with the reason.

Readings (how eq (6)'s unit-input-gain law becomes a torque for J·θ̈ + F = u, eq 5):

* ``consistent``: torque = Ĵ·(acceleration-form law); friction terms in N·m; K = F̃ + Ĵ·η (η in rad/s²).
* ``eta_torque``: as ``consistent`` but K = F̃ + η (η in N·m).
* ``literal``: the law applied as torque with J ignored (Ĵ := 1); K = F̃ + η.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

from ballscrew_ros import bounds
from ballscrew_ros.physics.params import MECHANICS, PRESETS, FrictionParams, get_preset

READINGS: tuple[str, ...] = ("consistent", "eta_torque", "literal")
FRICTION_ESTIMATES: tuple[str, ...] = ("auto", "none", "feedforward", "observer")
AUTO_SMC_FEEDFORWARD_MIN_RATE_HZ: float = 2000.0
"""``friction_estimate="auto"`` (the default) is the chapter's −f̂ (``feedforward``) for every law, except SMC
sampled slower than this (T > 0.5 ms, e.g. the 1 kHz ROS graph), which runs ``none``: measured in
doc/control_design.md, SMC's sampled relay tracks 0.01 sin t 300× better without the copy of the hat parameters
at 1 kHz (and wins at 0.5-1.5 kHz), while from 2 kHz on the feedforward wins for SMC too, as for CSMC and FSMC."""
BOUND_VELOCITIES: tuple[str, ...] = ("reference", "measured")

Triangle = tuple[float, float, float]

DEFAULT_INPUT_MF: tuple[Triangle, Triangle, Triangle] = ((-1.0, -1.0, 0.0), (-1.0, 0.0, 1.0), (0.0, 1.0, 1.0))
"""N, Z, P on the normalized universe [−1, 1] (Fig. 8 is lost: even partition, shoulders at ±1)."""

DEFAULT_OUTPUT_MF: tuple[Triangle, Triangle, Triangle, Triangle, Triangle] = (
    (-1.0, -1.0, -0.5),
    (-1.0, -0.5, 0.0),
    (-0.5, 0.0, 0.5),
    (0.0, 0.5, 1.0),
    (0.5, 1.0, 1.0),
)
"""NB, NS, ZO, PS, PB on the normalized universe [−1, 1] (Fig. 9 is lost: even partition)."""

# §6 gains per law; FSMC has no η, φ (its robust part is the fuzzy K_f).
CHAPTER_GAINS: dict[str, dict[str, float]] = {
    "smc": {"lam": 150.0, "eta": 120.0, "phi": 0.1},
    "csmc": {"lam": 150.0, "eta": 20.0, "phi": 0.1},
    "fsmc": {"lam": 150.0, "eta": 0.0, "phi": 0.1},
}


_UNSET_IS_DEFAULT = object()


@dataclass(frozen=True)
class Option:
    """How a :class:`ControllerConfig` field is set from outside (the ``simulate`` CLI options, the controller
    node's parameters; field metadata ``"option"``): help text, unit, inclusive bounds (``lo_open``: lo
    excluded), string choices. ``unset`` is the outside value that leaves the field at its default (None: the
    §6 value of the law; 0.0 for ``sampling_c`` / ``max_torque``); without it the default is given as is."""

    name: str
    help: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple[str, ...] = ()
    unset: Any = _UNSET_IS_DEFAULT
    default: Any = None
    kind: type = float

    @property
    def text(self) -> str:
        return f"{self.help} ({self.unit})" if self.unit else self.help

    @property
    def outside_default(self) -> Any:
        """The default value outside (a node parameter's): ``unset`` if it has one, else the field default."""
        return self.default if self.unset is _UNSET_IS_DEFAULT else self.unset


def _field(default: Any, help: str, unit: str = "", **kwargs: Any) -> Any:
    """A dataclass field set from outside, described by an :class:`Option`."""
    return field(default=default, metadata={"option": (help, unit, kwargs)})


_POSITIVE: dict[str, Any] = {"lo": 0.0, "hi": 1e6, "lo_open": True}
_PRESETS = tuple(PRESETS)


def _check_triangles(name: str, tris: Any, count: int) -> tuple[Triangle, ...]:
    try:
        out = tuple(tuple(float(v) for v in tri) for tri in tris)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {count} triangles (a, b, c), got {tris!r}") from None
    if len(out) != count or any(len(tri) != 3 for tri in out):
        raise ValueError(f"{name} must be {count} triangles (a, b, c), got {tris!r}")
    for a, b, c in out:
        if not all(math.isfinite(v) for v in (a, b, c)):
            raise ValueError(f"{name}: triangle {(a, b, c)} is not finite")
        if not (-1.0 <= a <= b <= c <= 1.0 and a < c):
            raise ValueError(f"{name}: triangle {(a, b, c)} needs -1 <= a <= b <= c <= 1 and a < c")
    return out


@dataclass(frozen=True)
class ControllerConfig:
    """All settings of one controller; every field is validated in ``__post_init__``.

    lam, eta, phi: λ (1/s), η (rad/s² in ``consistent``, N·m otherwise), boundary layer φ (rad/s), eqs (8)-(15).
    reading: see module docstring. friction_estimate: f̂ of eq (10) from ``none``, ``feedforward`` (LuGre copy
    driven by the reference velocity) or ``observer`` (driven by the measured velocity); ``auto`` (default) is
    ``feedforward``, or ``none`` for SMC sampled slower than 2 kHz (:meth:`friction_estimate_for`).
    sampling_aware: widen the boundary layer to φ_eff = max(φ, c·T·K/Ĵ) (and the fuzzy s, s_c scales alike) so
    the sampled loop is not a relay; ``sampling_c`` overrides c (default 1 SMC, 2 CSMC, 2 FSMC).
    fuzzy_*: FSMC scaling factors (s, s_c in rad/s; output in N·m) and MF triangles on [−1, 1] (eq 17, Figs 8-10).
    nominal, bound: Table 2 preset names for f̂ (hat) and F̃ (tilde). inertia: Ĵ (kg·m²), default Table 1.
    max_torque: symmetric saturation (N·m), ``inf`` = none. dt: sample period T (s) at which ξ and f̂ advance.
    """

    lam: float = _field(150.0, "λ of eqs (8), (14); unset = §6 value (150)", "1/s", unset=None, **_POSITIVE)
    eta: float = _field(120.0, "η of eq (11): rad/s² (consistent) or N·m; unset = §6 value of the law", lo=0.0,
                        hi=1e9, unset=None)  # fmt: skip
    phi: float = _field(0.1, "boundary layer φ; unset = §6 value (0.1)", "rad/s", unset=None, **_POSITIVE)
    reading: str = _field("consistent", "how the unit-gain law becomes torque", choices=READINGS)
    friction_estimate: str = _field("auto", "f̂ of eq (10); auto: per law", choices=FRICTION_ESTIMATES)
    bound_velocity: str = _field("reference", "velocity of F̃", choices=BOUND_VELOCITIES)
    sampling_aware: bool = _field(False, "widen φ to c·T·K/Ĵ so the sampled loop is no relay")
    sampling_c: float | None = _field(None, "c of the sampling-aware layer; 0 = law default", lo=0.0, hi=1e3,
                                      unset=0.0)  # fmt: skip
    fuzzy_s_scale: float = _field(4.0, "FSMC input scale of s", "rad/s", **_POSITIVE)
    fuzzy_sc_scale: float = _field(4.0, "FSMC input scale of s_c", "rad/s", **_POSITIVE)
    fuzzy_out_scale: float = _field(20.0, "FSMC output scale", "N·m", **_POSITIVE)
    fuzzy_input_mf: tuple[Triangle, ...] = field(default=DEFAULT_INPUT_MF)
    fuzzy_output_mf: tuple[Triangle, ...] = field(default=DEFAULT_OUTPUT_MF)
    nominal: str = _field("nominal", "Table 2 preset of f̂ (hat values)", choices=_PRESETS)
    bound: str = _field("bound", "Table 2 preset of F̃ (tilde values)", choices=_PRESETS)
    inertia: float = MECHANICS.J
    max_torque: float = _field(math.inf, "saturation in the law; 0 = none", "N·m", lo=0.0, hi=1e9, unset=0.0)
    dt: float = 1e-3

    READINGS: ClassVar[tuple[str, ...]] = READINGS
    FRICTION_ESTIMATES: ClassVar[tuple[str, ...]] = FRICTION_ESTIMATES

    def __post_init__(self) -> None:
        def number(name: str) -> float:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{name} must be a number, got {value!r}")
            value = float(value)
            if math.isnan(value):
                raise ValueError(f"{name} must not be NaN")
            object.__setattr__(self, name, value)
            return value

        for name in ("lam", "phi", "fuzzy_s_scale", "fuzzy_sc_scale", "fuzzy_out_scale", "inertia", "dt"):
            bounds.positive(name, number(name))
        bounds.non_negative("eta", number("eta"))
        if not number("max_torque") > 0.0:
            raise ValueError(f"max_torque must be > 0 (inf = no saturation), got {self.max_torque!r}")
        if self.sampling_c is not None:
            bounds.positive("sampling_c", number("sampling_c"), note=" (or None)")
        if not isinstance(self.sampling_aware, bool):
            raise ValueError(f"sampling_aware must be a bool, got {self.sampling_aware!r}")
        if self.reading not in READINGS:
            raise ValueError(f"unknown reading {self.reading!r}; choose one of {list(READINGS)}")
        if self.friction_estimate not in FRICTION_ESTIMATES:
            raise ValueError(
                f"unknown friction_estimate {self.friction_estimate!r}; choose one of {list(FRICTION_ESTIMATES)}"
            )
        if self.bound_velocity not in BOUND_VELOCITIES:
            raise ValueError(
                f"unknown bound_velocity {self.bound_velocity!r}; choose one of {list(BOUND_VELOCITIES)}"
            )
        for name in ("nominal", "bound"):
            if getattr(self, name) not in PRESETS:
                raise ValueError(f"unknown {name} preset {getattr(self, name)!r}; choose one of {sorted(PRESETS)}")
        object.__setattr__(self, "fuzzy_input_mf", _check_triangles("fuzzy_input_mf", self.fuzzy_input_mf, 3))
        object.__setattr__(self, "fuzzy_output_mf", _check_triangles("fuzzy_output_mf", self.fuzzy_output_mf, 5))
        lo = min(t[0] for t in self.fuzzy_input_mf)
        hi = max(t[2] for t in self.fuzzy_input_mf)
        if lo > -1.0 or hi < 1.0:
            raise ValueError("fuzzy_input_mf must cover the whole universe [-1, 1]")

    @classmethod
    def for_controller(cls, name: str, **overrides: Any) -> ControllerConfig:
        """The §6 gains of ``name`` (SMC λ=150, η=120, φ=0.1; CSMC λ=150, η=20, φ=0.1; FSMC λ=150) + overrides."""
        if name not in CHAPTER_GAINS:
            raise ValueError(f"unknown controller {name!r}; choose one of {sorted(CHAPTER_GAINS)}")
        unknown = set(overrides) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise ValueError(f"unknown ControllerConfig fields {sorted(unknown)}")
        return cls(**{**CHAPTER_GAINS[name], **overrides})

    def replace(self, **changes: Any) -> ControllerConfig:
        """A validated copy with ``changes`` applied (ValueError on bad values or unknown names)."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise ValueError(f"unknown ControllerConfig fields {sorted(unknown)}")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (for the run description); ``inf`` stays a float."""
        out = dataclasses.asdict(self)
        out["fuzzy_input_mf"] = [list(t) for t in self.fuzzy_input_mf]
        out["fuzzy_output_mf"] = [list(t) for t in self.fuzzy_output_mf]
        return out

    def friction_estimate_for(self, law: str) -> str:
        """The f̂ mode law ``law`` runs: ``friction_estimate``, or for ``auto`` ``none`` if ``law`` is SMC and
        1/dt < :data:`AUTO_SMC_FEEDFORWARD_MIN_RATE_HZ`, else ``feedforward``."""
        if law not in CHAPTER_GAINS:
            raise ValueError(f"unknown controller {law!r}; choose one of {sorted(CHAPTER_GAINS)}")
        if self.friction_estimate != "auto":
            return self.friction_estimate
        slow = self.dt * AUTO_SMC_FEEDFORWARD_MIN_RATE_HZ > 1.0 + 1e-9
        return "none" if law == "smc" and slow else "feedforward"

    @property
    def nominal_params(self) -> FrictionParams:
        return get_preset(self.nominal)

    @property
    def bound_params(self) -> FrictionParams:
        return get_preset(self.bound)

    @property
    def law_inertia(self) -> float:
        """The factor that turns the acceleration-form law into torque: Ĵ, or 1 in the ``literal`` reading."""
        return 1.0 if self.reading == "literal" else self.inertia

    @property
    def eta_torque(self) -> float:
        """η as a torque (N·m): Ĵ·η in ``consistent``, η otherwise."""
        return self.inertia * self.eta if self.reading == "consistent" else self.eta


def options() -> tuple[Option, ...]:
    """The :class:`Option` of every field set from outside, in field order."""
    out = []
    for f in dataclasses.fields(ControllerConfig):
        if "option" not in f.metadata:
            continue
        help_, unit, kwargs = f.metadata["option"]
        kind = str if kwargs.get("choices") else bool if isinstance(f.default, bool) else float
        out.append(Option(f.name, help_, unit, default=f.default, kind=kind, **kwargs))
    return tuple(out)


def overrides_from(values: dict[str, Any]) -> dict[str, Any]:
    """The ControllerConfig overrides that outside ``values`` (CLI options, node parameters by field name) set:
    a value that is None (not given) or the option's ``unset`` leaves the field at its default."""
    out = {}
    for opt in options():
        value = values.get(opt.name)
        if value is None or (opt.unset is not _UNSET_IS_DEFAULT and value == opt.unset):
            continue
        out[opt.name] = value
    return out
