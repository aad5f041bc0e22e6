"""Open-loop torque profiles u(t) for identification, and :class:`TorqueSource`, the torque source node's loop.

The axis under a prescribed torque is eq (5), J·θ̈ = u − F, with F the LuGre friction of eqs (1)-(3): no
controller between the command and the plant, so what is recorded is the friction's own answer to u.

- :class:`Ramp` (``ramp``): u = ±min(rate·τ, cap), τ the time since the ramp began — a slow ramp to break-away.
  With ``release`` > 0 a ramp ends as soon as the measured angle has moved more than ``release`` (rad) from where
  it began (the axis broke away): zero torque then for ``rest`` s, and the next of ``ramps`` ramps starts, in the
  other direction. Without a release they are functions of time (each ``ramp_length`` = cap/rate + hold + rest).
- :class:`Presliding` (``presliding``): u = A·sin(2π·f_i·(t − t_i)) for ``cycles`` whole cycles at each of the
  ``frequencies`` in turn (continuous, 0 at each joint), then 0: |u| ≤ A < F_S keeps the axis in presliding, where
  F ≈ σ₀·z + σ₁·ż (eq 2) shows the bristle stiffness σ₀ at the slow frequencies and the damping σ₁ (corner
  σ₀/σ₁ rad/s) at the fast ones.

Before ``start_time`` every profile is 0. :class:`TorqueSource` answers sample k (t_k, the measured θ_k) with
u_k; it is the only state (the release), so a replay of the recorded θ reproduces the recorded torque bit for bit.
Pure Python, no ROS.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar

from ballscrew_ros.loop.trajectory import make_registered


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


@dataclass(frozen=True, slots=True)
class TorqueProfile:
    """Base class: :meth:`torque` u(t) (N·m) of a profile that depends on time only."""

    kind: ClassVar[str] = ""
    start_time: float = 0.0

    def torque(self, t: float) -> float:
        raise NotImplementedError

    @property
    def duration(self) -> float:
        """Time (s) after which the profile is 0 for good (with a release: at the latest)."""
        raise NotImplementedError

    def describe(self) -> dict[str, Any]:
        """Plain-dict description (the torque source's run description): ``type`` and the parameters."""
        out: dict[str, Any] = {"type": self.kind}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = list(value) if isinstance(value, tuple) else value
        out["duration"] = self.duration
        return out


@dataclass(frozen=True, slots=True)
class Ramp(TorqueProfile):
    """``ramps`` torque ramps u = d·min(rate·τ, cap), d = ``direction``, −d, d, …; each ends when the axis moved
    ``release`` rad from where the ramp began (0: never; then at cap/rate + ``hold``), followed by ``rest`` s of
    zero torque."""

    kind: ClassVar[str] = "ramp"
    rate: float = 10.0
    cap: float = 12.0
    release: float = 0.0
    hold: float = 0.0
    rest: float = 0.2
    ramps: int = 1
    direction: int = 1

    def __post_init__(self) -> None:
        for name in ("start_time", "release", "hold", "rest", "rate", "cap"):
            value = _finite(name, getattr(self, name))
            if value < 0.0 or (value == 0.0 and name in ("rate", "cap")):
                raise ValueError(f"{name} must be {'> 0' if name in ('rate', 'cap') else '>= 0'}, got {value!r}")
            object.__setattr__(self, name, value)
        if isinstance(self.ramps, bool) or not isinstance(self.ramps, int) or self.ramps < 1:
            raise ValueError(f"ramps must be an integer >= 1, got {self.ramps!r}")
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be 1 or -1, got {self.direction!r}")

    @property
    def ramp_length(self) -> float:
        """Longest time (s) of one ramp and its rest: up to the cap, held ``hold`` s, then ``rest``."""
        return self.cap / self.rate + self.hold + self.rest

    @property
    def duration(self) -> float:
        return self.start_time + self.ramps * self.ramp_length

    def ramp_torque(self, i: int, tau: float) -> float:
        """Torque of ramp i (0-based) ``tau`` s after it began (before any release)."""
        sign = self.direction if i % 2 == 0 else -self.direction
        if tau > self.cap / self.rate + self.hold:
            return 0.0
        return sign * min(self.rate * tau, self.cap)

    def torque(self, t: float) -> float:
        """u(t) without a release (``release`` = 0): ramps back to back, each ``ramp_length`` long."""
        if t < self.start_time:
            return 0.0
        i, tau = divmod(t - self.start_time, self.ramp_length)
        return 0.0 if i >= self.ramps else self.ramp_torque(int(i), tau)


@dataclass(frozen=True, slots=True)
class Presliding(TorqueProfile):
    """u = A·sin(2π·f_i·τ) for ``cycles`` cycles at each frequency f_i of ``frequencies`` (Hz), back to back."""

    kind: ClassVar[str] = "presliding"
    amplitude: float = 3.0
    frequencies: tuple[float, ...] = (1.0, 4.0, 16.0, 64.0)
    cycles: int = 3

    def __post_init__(self) -> None:
        if _finite("start_time", self.start_time) < 0.0:
            raise ValueError(f"start_time must be >= 0, got {self.start_time!r}")
        if _finite("amplitude", self.amplitude) <= 0.0:
            raise ValueError(f"amplitude must be > 0, got {self.amplitude!r}")
        object.__setattr__(self, "start_time", float(self.start_time))
        object.__setattr__(self, "amplitude", float(self.amplitude))
        if isinstance(self.frequencies, (str, bytes)) or not isinstance(self.frequencies, Sequence):
            raise ValueError(f"frequencies must be a list of numbers, got {self.frequencies!r}")
        freqs = tuple(_finite("frequencies", f) for f in self.frequencies)
        if not freqs or any(f <= 0.0 for f in freqs):
            raise ValueError(f"frequencies must be one or more values > 0 (Hz), got {list(self.frequencies)}")
        object.__setattr__(self, "frequencies", freqs)
        if isinstance(self.cycles, bool) or not isinstance(self.cycles, int) or self.cycles < 1:
            raise ValueError(f"cycles must be an integer >= 1, got {self.cycles!r}")

    def segments(self) -> list[tuple[float, float, float]]:
        """(start, end, frequency) of each frequency's cycles (s, s, Hz)."""
        out, t = [], self.start_time
        for f in self.frequencies:
            out.append((t, t + self.cycles / f, f))
            t += self.cycles / f
        return out

    @property
    def duration(self) -> float:
        return self.segments()[-1][1]

    def torque(self, t: float) -> float:
        for t0, t1, f in self.segments():
            if t0 <= t < t1:
                return self.amplitude * math.sin(2.0 * math.pi * f * (t - t0))
        return 0.0


PROFILES: dict[str, type[TorqueProfile]] = {Ramp.kind: Ramp, Presliding.kind: Presliding}
"""Registry of torque profiles by name."""


def make_profile(kind: str, **params: Any) -> TorqueProfile:
    """Build a registered profile by name, e.g. ``make_profile("ramp", rate=5.0, cap=12.0)``."""
    return make_registered(PROFILES, "torque profile", kind, params)


class TorqueSource:
    """The answer u_k to state k: the profile's torque at t_k, with a :class:`Ramp`'s release applied.

    Call :meth:`answer` once per sample, in order (a resend is answered from the caller's cache); a time going
    back (a restarted plant) starts the profile again. ``releases`` lists the (ramp, t) of each release.
    """

    def __init__(self, profile: TorqueProfile) -> None:
        self.profile = profile
        self.reset()

    def reset(self) -> None:
        self.ramp = 0  # the current ramp (Ramp with a release)
        self.ramp_start: float | None = None  # when it began (s), None until its first sample
        self.theta0 = 0.0  # θ where it began
        self.released = False
        self.released_at = 0.0  # when it was released (s)
        self.last_t = -math.inf
        self.releases: list[tuple[int, float]] = []

    def answer(self, t: float, theta: float) -> float:
        """u at t (s) for the measured angle θ (rad)."""
        if t < self.last_t:
            self.reset()
        self.last_t = t
        p = self.profile
        if not (isinstance(p, Ramp) and p.release > 0.0):
            return p.torque(t)
        if t < p.start_time or self.ramp >= p.ramps:
            return 0.0
        if self.ramp_start is None:
            self.ramp_start, self.theta0, self.released = t, theta, False
        if not self.released and abs(theta - self.theta0) > p.release:
            self.released, self.released_at = True, t  # broke away: zero torque from this sample on
            self.releases.append((self.ramp, t))
        if self.released:
            done = t - self.released_at >= p.rest
        else:
            tau = t - self.ramp_start
            if tau <= p.cap / p.rate + p.hold:
                return p.ramp_torque(self.ramp, tau)
            done = tau >= p.cap / p.rate + p.hold + p.rest  # never broke away: the rest follows the hold
        if done:  # the next ramp starts at this sample
            self.ramp, self.ramp_start = self.ramp + 1, None
            return self.answer(t, theta) if self.ramp < p.ramps else 0.0
        return 0.0
