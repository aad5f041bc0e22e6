"""Reference trajectories θ_r(t), θ̇_r(t), θ̈_r(t) in screw angle (rad), specified in mm of table travel.

The chapter's scenarios are a 1 mm step and the sines 0.01·sin t, 5·sin t and sin 2πt (mm). Shapes are
registered in :data:`REFERENCES`; :func:`make_reference` builds one by name, so a new shape is one class and one
registry line. Every reference returns exact (analytic) derivatives, which the SMC laws need (eq 10).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from ballscrew_ros.control.samples import ReferenceSample
from ballscrew_ros.physics.params import MECHANICS


def _finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


@dataclass(frozen=True, slots=True)
class Reference:
    """Base class: subclasses define :meth:`travel` (m, m/s, m/s²); angles follow from x = l_p·θ."""

    kind: ClassVar[str] = ""
    l_p: float = field(default=MECHANICS.l_p, kw_only=True)

    def travel(self, t: float) -> tuple[float, float, float]:
        raise NotImplementedError

    def sample(self, t: float) -> ReferenceSample:
        """Setpoint at time t (s) in screw angle: (θ_r, θ̇_r, θ̈_r)."""
        x, xd, xdd = self.travel(t)
        return ReferenceSample(x / self.l_p, xd / self.l_p, xdd / self.l_p)

    def samples(self, t: np.ndarray) -> np.ndarray:
        """(θ_r, θ̇_r, θ̈_r) at every time of ``t`` (3 × n), each equal to :meth:`sample` there bit for bit (what
        a compiled loop takes up front)."""
        return np.array([self.sample(ti) for ti in t.tolist()], dtype=np.float64).reshape(-1, 3).T.copy()

    def describe(self) -> dict[str, Any]:
        """Plain-dict description (for run metadata and reports)."""
        out: dict[str, Any] = {"type": self.kind}
        for f in fields(self):
            if f.name != "l_p":
                out[f.name] = getattr(self, f.name)
        return out


@dataclass(frozen=True, slots=True)
class Step(Reference):
    """Step of ``amplitude_mm`` of travel at ``start_time`` (s) with zero derivatives: the chapter's raw step."""

    kind: ClassVar[str] = "step"
    amplitude_mm: float = 1.0
    start_time: float = 0.0

    def __post_init__(self) -> None:
        _finite("amplitude_mm", self.amplitude_mm)
        if _finite("start_time", self.start_time) < 0.0:
            raise ValueError(f"start_time must be >= 0, got {self.start_time!r}")

    def travel(self, t: float) -> tuple[float, float, float]:
        return (self.amplitude_mm * 1e-3 if t >= self.start_time else 0.0), 0.0, 0.0

    def samples(self, t: np.ndarray) -> np.ndarray:
        """:meth:`Reference.samples`, element-wise."""
        out = np.zeros((3, t.size))
        out[0] = np.where(t >= self.start_time, self.amplitude_mm * 1e-3, 0.0)
        return out / self.l_p


@dataclass(frozen=True, slots=True)
class Sine(Reference):
    """x_r = A·sin(2π·f·(t − t₀) + φ) mm of travel for t ≥ t₀ (held at its t₀ value before).

    The chapter's 0.01·sin t is ``Sine(0.01, 1/(2π))``; sin 2πt is ``Sine(1.0, 1.0)``.
    """

    kind: ClassVar[str] = "sine"
    amplitude_mm: float = 1.0
    frequency_hz: float = 1.0 / (2.0 * math.pi)
    phase: float = 0.0
    start_time: float = 0.0

    def __post_init__(self) -> None:
        _finite("amplitude_mm", self.amplitude_mm)
        if _finite("frequency_hz", self.frequency_hz) <= 0.0:
            raise ValueError(f"frequency_hz must be > 0, got {self.frequency_hz!r}")
        _finite("phase", self.phase)
        if _finite("start_time", self.start_time) < 0.0:
            raise ValueError(f"start_time must be >= 0, got {self.start_time!r}")

    def travel(self, t: float) -> tuple[float, float, float]:
        a = self.amplitude_mm * 1e-3
        w = 2.0 * math.pi * self.frequency_hz
        if t < self.start_time:
            return a * math.sin(self.phase), 0.0, 0.0
        arg = w * (t - self.start_time) + self.phase
        return a * math.sin(arg), a * w * math.cos(arg), -a * w * w * math.sin(arg)

    def samples(self, t: np.ndarray) -> np.ndarray:
        """:meth:`Reference.samples` with :meth:`travel`'s arithmetic element-wise (libm's sin and cos, as
        there; numpy's own may differ in the last bit)."""
        a = self.amplitude_mm * 1e-3
        w = 2.0 * math.pi * self.frequency_hz
        arg = w * (t - self.start_time) + self.phase
        sin = np.fromiter(map(math.sin, arg.tolist()), np.float64, t.size)
        cos = np.fromiter(map(math.cos, arg.tolist()), np.float64, t.size)
        out = np.stack([a * sin, a * w * cos, -a * w * w * sin])
        before = t < self.start_time
        out[:, before] = np.array([[a * math.sin(self.phase)], [0.0], [0.0]])
        return out / self.l_p


REFERENCES: dict[str, type[Reference]] = {Step.kind: Step, Sine.kind: Sine}
"""Registry of reference shapes by name."""


def make_reference(kind: str, **params: Any) -> Reference:
    """Build a registered reference by name, e.g. ``make_reference("sine", amplitude_mm=5, frequency_hz=1)``."""
    try:
        cls = REFERENCES[kind]
    except KeyError:
        raise ValueError(f"unknown reference type {kind!r}; choose one of {sorted(REFERENCES)}") from None
    allowed = {f.name for f in fields(cls)}
    unknown = set(params) - allowed
    if unknown:
        raise ValueError(f"reference {kind!r} takes {sorted(allowed)}, not {sorted(unknown)}")
    return cls(**params)


SCENARIOS: dict[str, Reference] = {
    "step_1mm": Step(amplitude_mm=1.0),
    "sine_0.01mm": Sine(amplitude_mm=0.01, frequency_hz=1.0 / (2.0 * math.pi)),
    "sine_5mm": Sine(amplitude_mm=5.0, frequency_hz=1.0 / (2.0 * math.pi)),
    "sine_1mm_1hz": Sine(amplitude_mm=1.0, frequency_hz=1.0),
}
"""The chapter's four scenarios (Figs 11-14): step 1 mm; 0.01·sin t; 5·sin t; sin 2πt (mm)."""
