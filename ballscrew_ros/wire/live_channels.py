"""The live view's channels (the ``live`` node's Foxglove WebSocket server), without ROS.

Forwarded unchanged (CDR, ``ros2msg`` schema): the contract topics of every axis (``joint_states``,
``reference``, ``torque_command``, ``controller_state``, ``run_description``) and ``/diagnostics``. Derived, as
JSON (channels no topic carries; ``log_time`` = the sample's stamp, as a bag's log times are sim time):

* ``<axis>/live/tracking`` per sample k (every ``decimation``-th): ``t`` (s), ``error_um`` = l_p·(θ − θ_r)·10⁶
  (the controllers' error e = θ − θ_r, as :attr:`ballscrew_ros.bag.load.Run.error_m`), ``x_mm`` = l_p·θ·10³
  and ``x_ref_mm`` = l_p·θ_r·10³ (eq (5)); θ from ``joint_states``, θ_r from the ``reference`` point of the same
  stamp (:class:`Tracker` pairs them in either arrival order).
* ``<axis>/live/latency`` once a second: the plant's state → command latency p50/p99/max (µs) from its
  ``/diagnostics`` status.
* ``/live/xy`` (two axes or more): the first two axes' travel and reference paired by stamp (:class:`XYPairer`),
  the §7 circle as an XY plot.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from ballscrew_ros.physics.params import MECHANICS
from ballscrew_ros.wire.cdr import read_joint_state, read_trajectory
from ballscrew_ros.wire.topics import (
    CONTROLLER_STATE,
    DIAGNOSTICS,
    JOINT_STATES,
    REFERENCE,
    RUN_DESCRIPTION,
    SCREW_JOINT,
    TORQUE_COMMAND,
    TopicSpec,
    resolve,
)
from ballscrew_ros.wire.tracking import TrackingPairs

FORWARDED: tuple[TopicSpec, ...] = (JOINT_STATES, REFERENCE, TORQUE_COMMAND, CONTROLLER_STATE, RUN_DESCRIPTION)
"""The contract topics of each axis served as they are (``/diagnostics`` once, for every axis)."""
TRACKING, LATENCY, XY = "live/tracking", "live/latency", "/live/xy"
TRACKING_FIELDS = ("t", "error_um", "x_mm", "x_ref_mm")
LATENCY_FIELDS = ("latency_us_p50", "latency_us_p99", "latency_us_max")
XY_FIELDS = ("t", "x_mm", "y_mm", "x_ref_mm", "y_ref_mm")
_PENDING = 1000  # XY halves kept waiting for their partner, at most


def json_schema(title: str, fields: Sequence[str]) -> dict:
    """The JSON schema of a derived channel: an object of numbers (null where not finite)."""
    props = {name: {"type": ["number", "null"]} for name in fields}
    return {"title": title, "type": "object", "properties": props, "required": list(fields)}


DERIVED_SCHEMAS = {
    TRACKING: json_schema("ballscrew_ros/Tracking", TRACKING_FIELDS),
    LATENCY: json_schema("ballscrew_ros/Latency", LATENCY_FIELDS),
    XY: json_schema("ballscrew_ros/XY", XY_FIELDS),
}


def derived_schema(topic: str) -> dict:
    """The JSON schema of a derived channel's topic (``/x/live/tracking`` → :data:`TRACKING`'s)."""
    for name, schema in DERIVED_SCHEMAS.items():
        if topic == name or topic.endswith("/" + name.lstrip("/")):
            return schema
    raise KeyError(f"{topic!r} is not a derived channel")


def parse_axes(text: str, own: str = "/") -> list[str]:
    """Absolute namespaces of the comma-separated ``text`` (``x, /y``; ``/`` = root); empty = ``[own]``."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    out = ["/" + n.strip("/") for n in names] or ["/" + own.strip("/")]
    if len(set(out)) != len(out):
        raise ValueError(f"axes must be distinct, got {out}")
    return out


def channels(axes: Sequence[str]) -> dict[str, str]:
    """Every channel served for ``axes`` (absolute namespaces): topic → ROS message type, or ``json``."""
    out: dict[str, str] = {}
    for ns in axes:
        out.update({resolve(t.name, ns): t.msgtype for t in FORWARDED})
        out[resolve(TRACKING, ns)] = out[resolve(LATENCY, ns)] = "json"
    out[DIAGNOSTICS.name] = DIAGNOSTICS.msgtype
    if len(axes) >= 2:
        out[XY] = "json"
    return out


def _num(v: float) -> str:
    """A JSON number that reads back as the same double (repr round-trips), null if not finite."""
    return repr(v) if math.isfinite(v) else "null"


def to_json(fields: Sequence[str], values: Iterable[float]) -> bytes:
    """One derived message: ``{"field": value, ...}`` (hand-formatted: no ``json.dumps`` per sample)."""
    return ("{" + ",".join(f'"{k}":{_num(v)}' for k, v in zip(fields, values, strict=True)) + "}").encode()


@dataclass(frozen=True, slots=True)
class Sample:
    """One paired sample of an axis: stamp (ns), θ and θ_r (rad)."""

    stamp_ns: int
    theta: float
    theta_r: float

    def tracking(self, l_p: float) -> tuple[float, float, float, float]:
        """``TRACKING_FIELDS``: t (s), error (µm), travel and reference (mm)."""
        return (self.stamp_ns * 1e-9, l_p * (self.theta - self.theta_r) * 1e6, l_p * self.theta * 1e3,
                l_p * self.theta_r * 1e3)  # fmt: skip


class Tracker:
    """Pairs an axis's ``joint_states`` θ with the ``reference`` θ_r of the same stamp (raw CDR in; only the
    stamp and the ``screw`` joint's position of a state, the points of a reference chunk; a message without that
    joint is skipped), every ``decimation``-th
    sample k (k ≡ 0 mod ``decimation``, so a live run and its bag agree on which)."""

    def __init__(self, period_ns: int, decimation: int = 1) -> None:
        if period_ns <= 0 or decimation < 1:
            raise ValueError(f"period_ns must be > 0 and decimation >= 1, got {period_ns}, {decimation}")
        self.period_ns, self.decimation = period_ns, decimation
        self._pairs = TrackingPairs()
        self.latest_ns = 0  # newest state stamp seen

    def _k(self, stamp_ns: int) -> int:
        return (stamp_ns + self.period_ns // 2) // self.period_ns

    def on_reference(self, data: bytes | memoryview) -> list[Sample]:
        """Store a chunk's setpoints; the samples it completes (states that came first)."""
        names: list[str] = []
        stamp, points = read_trajectory(data, names)
        out: list[Sample] = []
        if SCREW_JOINT not in names:
            return out
        i = names.index(SCREW_JOINT)
        for dt, positions, _, _ in points:
            k = self._k(stamp + dt)
            if k % self.decimation or len(positions) <= i:
                continue
            pair = self._pairs.reference(k, positions[i])
            if pair is not None:
                out.append(Sample(k * self.period_ns, *pair))
        return out

    def on_state(self, data: bytes | memoryview) -> Sample | None:
        """The paired sample of a state, or None (not a decimated sample, no position, or θ_r still to come)."""
        stamp, names, position, _, _ = read_joint_state(data)
        self.latest_ns = stamp
        k = self._k(stamp)
        i = names.index(SCREW_JOINT) if SCREW_JOINT in names else len(position)
        if k % self.decimation or len(position) <= i:
            return None
        pair = self._pairs.state(k, position[i])
        return None if pair is None else Sample(stamp, *pair)


class XYPairer:
    """The first two axes' samples paired by stamp: ``add(i, sample)`` (i = 0 for X, 1 for Y) returns the
    ``XY_FIELDS`` values once both halves of a stamp are there."""

    def __init__(self, l_p: float = MECHANICS.l_p) -> None:
        self.l_p = l_p
        self._half: tuple[dict[int, Sample], dict[int, Sample]] = ({}, {})

    def add(self, i: int, s: Sample) -> tuple[float, ...] | None:
        other = self._half[1 - i].pop(s.stamp_ns, None)
        if other is None:
            self._half[i][s.stamp_ns] = s
            while len(self._half[i]) > _PENDING:
                del self._half[i][next(iter(self._half[i]))]
            return None
        x, y = (s, other) if i == 0 else (other, s)
        m = self.l_p * 1e3
        return (s.stamp_ns * 1e-9, m * x.theta, m * y.theta, m * x.theta_r, m * y.theta_r)


def latency_of(statuses: Iterable[tuple[str, str, Iterable[tuple[str, str]]]]) -> dict[str, tuple[float, ...]]:
    """Per axis namespace (``hardware_id``), the ``LATENCY_FIELDS`` of its plant's status among ``(name,
    hardware_id, key/values)`` of a ``/diagnostics`` message (NaN where a value is missing or not a number)."""
    out = {}
    for name, hardware_id, values in statuses:
        if name.rsplit("/", 1)[-1] != "plant":
            continue
        kv = dict(values)
        out["/" + hardware_id.strip("/")] = tuple(_float(kv.get(k)) for k in LATENCY_FIELDS)
    return out


def _float(text: str | None) -> float:
    try:
        return float(text) if text is not None else math.nan
    except ValueError:
        return math.nan
