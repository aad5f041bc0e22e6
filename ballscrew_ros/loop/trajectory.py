"""Reference trajectories θ_r(t), θ̇_r(t), θ̈_r(t) in screw angle (rad), specified in mm of table travel.

The chapter's scenarios are a 1 mm step and the sines 0.01·sin t, 5·sin t and sin 2πt (mm); :class:`Trapezoid` is
a velocity profile of constant-speed plateaus joined by S-curve ramps (the friction experiment's). Shapes are
registered in :data:`REFERENCES`; :func:`make_reference` builds one by name, so a new shape is one class and one
registry line. Every reference returns exact (analytic) derivatives, which the SMC laws need (eq 10).
"""

from __future__ import annotations

import bisect
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, NamedTuple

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


def _floats(name: str, values: Sequence[float]) -> tuple[float, ...]:
    """``values`` as a tuple of finite floats; ValueError (one line) otherwise."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise ValueError(f"{name} must be a list of numbers, got {values!r}")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise ValueError(f"{name} must be a list of numbers, got {list(values)!r}")
        out.append(_finite(name, v))
    return tuple(out)


class _Segment(NamedTuple):
    """One piece of a :class:`Trapezoid`: from ``t0`` for ``T`` s (inf: the final rest), at travel ``x0`` and
    speed ``v0``, changing the speed by ``dv`` along a cosine S-curve (``ramp`` False: a plateau, ``dv`` = 0)."""

    t0: float
    T: float
    x0: float
    v0: float
    dv: float
    ramp: bool


def ramp_duration(dv: float, ramp_time: float, max_acceleration: float) -> float:
    """Length (s) of a cosine S-curve changing the speed by ``dv`` (m/s): ``ramp_time``, or longer if its peak
    acceleration π·|dv|/(2T) would exceed ``max_acceleration`` (m/s²; 0 = no limit)."""
    if max_acceleration > 0.0:
        return max(ramp_time, 0.5 * math.pi * abs(dv) / max_acceleration)
    return ramp_time


@functools.lru_cache(maxsize=64)
def _segments(
    speeds: tuple[float, ...], durations: tuple[float, ...], ramp: float, max_acceleration: float, start: float
) -> tuple[tuple[_Segment, ...], list[float]]:
    """The pieces of a trapezoid and their start times: rest until ``start``, then per plateau a ramp from the
    previous speed (0 for the first) and the plateau, then a ramp to 0 and rest for ever. Travel at each joint is
    exact (closed form)."""
    out = [_Segment(0.0, start, 0.0, 0.0, 0.0, False)]
    t, x, v = start, 0.0, 0.0
    for speed, hold in (*zip(speeds, durations, strict=True), (0.0, math.inf)):
        T = ramp_duration(speed - v, ramp, max_acceleration)
        out.append(_Segment(t, T, x, v, speed - v, True))
        t, x, v = t + T, x + v * T + 0.5 * (speed - v) * T, speed
        out.append(_Segment(t, hold, x, v, 0.0, False))
        t, x = t + hold, x + v * hold
    return tuple(out), [p.t0 for p in out]


@dataclass(frozen=True, slots=True)
class Trapezoid(Reference):
    """Constant-speed plateaus joined by jerk-limited (cosine) S-curves, from rest at ``start_time`` back to rest.

    ``speeds`` (m/s of travel, signed) are held for ``durations`` (s; one value for all, or one per plateau). Each
    change of speed Δv (from 0 to the first, between plateaus, from the last to 0) takes
    T = max(``ramp_time``, π·|Δv| / (2·``max_acceleration``)) (``max_acceleration`` m/s², 0 = no limit) along
    v(τ) = v₀ + Δv·(1 − cos(πτ/T))/2, a(τ) = Δv·π/(2T)·sin(πτ/T), x(τ) = x₀ + v₀τ + Δv/2·(τ − T/π·sin(πτ/T)):
    speed and acceleration are continuous, the acceleration is 0 on the plateaus and its peak is π·|Δv|/(2T).
    A 0 speed is a dwell. Travel starts at 0; the reference holds the end position for ever after.
    """

    kind: ClassVar[str] = "trapezoid"
    speeds: tuple[float, ...] = (1e-3, -1e-3)
    durations: tuple[float, ...] = (1.0,)
    ramp_time: float = 0.05
    max_acceleration: float = 0.0
    start_time: float = 0.0

    def __post_init__(self) -> None:
        speeds = _floats("speeds", self.speeds)
        durations = _floats("durations", self.durations)
        if not speeds:
            raise ValueError("speeds must hold at least one plateau speed")
        if len(durations) not in (1, len(speeds)):
            raise ValueError(
                f"durations must hold one value or one per plateau ({len(speeds)}), got {len(durations)}"
            )
        if any(d < 0.0 for d in durations):
            raise ValueError(f"durations must be >= 0, got {list(durations)}")
        if _finite("ramp_time", self.ramp_time) < 0.0:
            raise ValueError(f"ramp_time must be >= 0, got {self.ramp_time!r}")
        if _finite("max_acceleration", self.max_acceleration) < 0.0:
            raise ValueError(f"max_acceleration must be >= 0 (0 = no limit), got {self.max_acceleration!r}")
        if self.ramp_time == 0.0 and self.max_acceleration == 0.0:
            raise ValueError("ramp_time or max_acceleration must be > 0 (a speed step has no finite acceleration)")
        if _finite("start_time", self.start_time) < 0.0:
            raise ValueError(f"start_time must be >= 0, got {self.start_time!r}")
        object.__setattr__(self, "speeds", speeds)
        object.__setattr__(self, "durations", durations * len(speeds) if len(durations) == 1 else durations)
        object.__setattr__(self, "ramp_time", float(self.ramp_time))
        object.__setattr__(self, "max_acceleration", float(self.max_acceleration))
        object.__setattr__(self, "start_time", float(self.start_time))

    def _pieces(self) -> tuple[_Segment, ...]:
        return _segments(self.speeds, self.durations, self.ramp_time, self.max_acceleration, self.start_time)[0]

    def travel(self, t: float) -> tuple[float, float, float]:
        if t < 0.0:
            return 0.0, 0.0, 0.0
        pieces, starts = _segments(self.speeds, self.durations, self.ramp_time, self.max_acceleration,
                                   self.start_time)  # fmt: skip
        seg = pieces[bisect.bisect_right(starts, t) - 1]
        tau = t - seg.t0
        if not seg.ramp:
            return seg.x0 + seg.v0 * tau, seg.v0, 0.0
        arg = math.pi * tau / seg.T
        x = seg.x0 + seg.v0 * tau + 0.5 * seg.dv * (tau - seg.T / math.pi * math.sin(arg))
        return x, seg.v0 + 0.5 * seg.dv * (1.0 - math.cos(arg)), 0.5 * math.pi * seg.dv / seg.T * math.sin(arg)

    @property
    def duration(self) -> float:
        """Time (s) the motion ends: the end of the last ramp to rest."""
        return self._pieces()[-1].t0

    @property
    def reach(self) -> float:
        """Largest |x| (m) of the motion: at the joints of its pieces or where a ramp reverses (v = 0)."""
        out = 0.0
        for seg in self._pieces():
            out = max(out, abs(seg.x0))
            if seg.ramp and seg.v0 * (seg.v0 + seg.dv) < 0.0:
                tau = seg.T / math.pi * math.acos(1.0 + 2.0 * seg.v0 / seg.dv)
                out = max(out, abs(self.travel(seg.t0 + tau)[0]))
        return out

    @property
    def end_travel(self) -> float:
        """Travel (m) held after the end."""
        return self._pieces()[-1].x0

    def plateaus(self) -> list[dict[str, float]]:
        """Per plateau: its ``speed`` (m/s of travel), ``start`` and ``end`` (s, the constant-speed window) and the
        ``ramp`` before it (s): where a static map (steady torque against speed) is read."""
        pieces = self._pieces()
        return [
            {"speed": p.v0, "start": p.t0, "end": p.t0 + p.T, "ramp": r.T}
            for r, p in zip(pieces[1:-2:2], pieces[2:-1:2], strict=True)
        ]

    def describe(self) -> dict[str, Any]:
        """The parameters (lists as plain lists) and the ``duration`` of the motion (s)."""
        return {
            "type": self.kind,
            "speeds": list(self.speeds),
            "durations": list(self.durations),
            "ramp_time": self.ramp_time,
            "max_acceleration": self.max_acceleration,
            "start_time": self.start_time,
            "duration": self.duration,
        }


REFERENCES: dict[str, type[Reference]] = {Step.kind: Step, Sine.kind: Sine, Trapezoid.kind: Trapezoid}
"""Registry of reference shapes by name."""


def make_registered(registry: dict[str, type[Any]], what: str, kind: str, params: dict[str, Any]) -> Any:
    """An instance of the dataclass ``registry[kind]`` from ``params``; ValueError (one line) for an unknown kind
    or a parameter it does not take. ``what`` names the registry in the message (``reference``)."""
    try:
        cls = registry[kind]
    except KeyError:
        raise ValueError(f"unknown {what} type {kind!r}; choose one of {sorted(registry)}") from None
    allowed = {f.name for f in fields(cls)}
    unknown = set(params) - allowed
    if unknown:
        raise ValueError(f"{what} {kind!r} takes {sorted(allowed)}, not {sorted(unknown)}")
    return cls(**params)


def make_reference(kind: str, **params: Any) -> Reference:
    """Build a registered reference by name, e.g. ``make_reference("sine", amplitude_mm=5, frequency_hz=1)``."""
    return make_registered(REFERENCES, "reference", kind, params)


SHAPE_PARAMS = ("type", "amplitude_mm", "frequency_hz", "phase", "start_time", "plateau_speeds_mm_s",
                "plateau_durations", "ramp_time", "max_acceleration")  # fmt: skip
"""The reference node's parameters that describe its :class:`Reference` (its shape; the lead is the axis')."""


def reference_params(reference: Reference) -> dict[str, Any]:
    """The reference node's parameters (of :data:`SHAPE_PARAMS`) that make ``reference``: a step's or sine's
    fields as they are, a trapezoid's speeds in mm/s of travel (the node's ``build_reference`` reads them back)."""
    if isinstance(reference, Trapezoid):
        return {"type": reference.kind, "plateau_speeds_mm_s": [v * 1e3 for v in reference.speeds],
                "plateau_durations": list(reference.durations), "ramp_time": reference.ramp_time,
                "max_acceleration": reference.max_acceleration, "start_time": reference.start_time}  # fmt: skip
    return {k: v for k, v in reference.describe().items() if k in SHAPE_PARAMS}


SCENARIOS: dict[str, Reference] = {
    "step_1mm": Step(amplitude_mm=1.0),
    "sine_0.01mm": Sine(amplitude_mm=0.01, frequency_hz=1.0 / (2.0 * math.pi)),
    "sine_5mm": Sine(amplitude_mm=5.0, frequency_hz=1.0 / (2.0 * math.pi)),
    "sine_1mm_1hz": Sine(amplitude_mm=1.0, frequency_hz=1.0),
}
"""The chapter's four scenarios (Figs 11-14): step 1 mm; 0.01·sin t; 5·sin t; sin 2πt (mm)."""
