"""One validation layer for every message a node takes in on the 1 kHz streams: decode (:mod:`.cdr`) and check
length, finiteness and the stamp's sample against the run. A message that fails raises :class:`Rejected` with its
``kind`` (one of :data:`KINDS`), which the receiving node counts under that name in its ``/diagnostics`` (and
bringup's summary) and warns about; it never reaches a law or the physics, and never raises anything else.

Joints are looked up by name (JointState and JointTrajectory are keyed by it): a message without the joint read
is ``malformed``.

- ``joint_states`` (controller, reference, bringup's monitor): a finite position and velocity of the joint named,
  ``screw`` (the controller's full-closed loop reads ``table``);
- ``/clock`` (reference): a time on the grid, its sample;
- ``reference`` (controller, monitor): every point with a finite position, velocity and acceleration of
  ``screw``;
- ``torque_command`` (plant): an effort per joint named, one of them ``screw``'s, answering a sample already
  published (0 ≤ k ≤ the newest): a
  stamp ahead of the plant is ``out_of_window`` (in realtime it would otherwise be applied as if on time). A
  non-finite effort passes: the plant's command hold replaces it by zero torque and counts it ``nonfinite``.

Every stamp must name a sample k ≥ 0 of the run's grid t_k = k·T.
"""

from __future__ import annotations

import math

from ballscrew_ros.wire.cdr import CdrError, read_joint_state, read_trajectory, stamp_ns
from ballscrew_ros.wire.topics import SCREW_JOINT

KINDS = ("malformed", "non_finite_input", "out_of_window")
"""The kinds of rejected messages, as counted: not a message of its type or of the wrong lengths; values that are
not finite; a stamp outside the run's samples."""


class Rejected(ValueError):
    """A message that fails validation: ``kind`` (of :data:`KINDS`) and the reason."""

    def __init__(self, kind: str, reason: str) -> None:
        super().__init__(reason)
        self.kind = kind


def sample(stamp: int, period_ns: int) -> int:
    """The sample k of a stamp on the grid t_k = k·T; ``out_of_window`` before t = 0."""
    k = (stamp + period_ns // 2) // period_ns
    if k < 0:
        raise Rejected("out_of_window", f"stamp {stamp * 1e-9:g} s is before the run's start")
    return k


def _finite(values: tuple[float, ...], what: str) -> None:
    if not all(math.isfinite(v) for v in values):
        raise Rejected("non_finite_input", f"non-finite {what}")


def clock(data: bytes | memoryview, period_ns: int) -> int:
    """The sample k of a ``rosgraph_msgs/Clock`` message's time."""
    try:
        return sample(stamp_ns(data), period_ns)
    except CdrError as exc:
        raise Rejected("malformed", str(exc)) from None


def _joint(names: list[str], joint: str) -> int:
    """The index of ``joint`` among a message's ``names``; :class:`Rejected` (malformed) if it is not there."""
    try:
        return names.index(joint)
    except ValueError:
        raise Rejected("malformed", f"no joint {joint!r} (joints: {', '.join(names) or 'none'})") from None


def state(data: bytes | memoryview, period_ns: int, joint: str = SCREW_JOINT) -> tuple[int, float, float]:
    """``(k, position, velocity)`` of ``joint`` in a ``joint_states`` message; :class:`Rejected` if it is not
    there (or has no position and velocity)."""
    try:
        stamp, names, position, velocity, _ = read_joint_state(data)
    except CdrError as exc:
        raise Rejected("malformed", str(exc)) from None
    i = _joint(names, joint)
    if not (len(position) > i and len(velocity) > i):
        raise Rejected("malformed", f"no position or velocity of joint {joint!r}")
    _finite((position[i], velocity[i]), "position or velocity")
    return sample(stamp, period_ns), position[i], velocity[i]


def reference(data: bytes | memoryview, period_ns: int) -> list[tuple[int, float, float, float]]:
    """``[(k, θ_r, θ̇_r, θ̈_r), ...]`` of a ``reference`` message (point i at stamp + time_from_start), or
    :class:`Rejected` for the whole message if one point is bad."""
    names: list[str] = []
    try:
        stamp, points = read_trajectory(data, names)
    except CdrError as exc:
        raise Rejected("malformed", str(exc)) from None
    i = _joint(names, SCREW_JOINT)
    out = []
    for offset, positions, velocities, accelerations in points:
        if not (len(positions) > i and len(velocities) > i and len(accelerations) > i):
            raise Rejected("malformed", "a point without position, velocity and acceleration")
        values = (positions[i], velocities[i], accelerations[i])
        _finite(values, "setpoint")
        out.append((sample(stamp + offset, period_ns), *values))
    return out


def command(data: bytes | memoryview, period_ns: int, newest: int) -> tuple[int, float]:
    """``(k, u)`` of a ``torque_command`` answering sample k ≤ ``newest`` (the last state published), or
    :class:`Rejected`."""
    try:
        stamp, names, _, _, effort = read_joint_state(data)
    except CdrError as exc:
        raise Rejected("malformed", str(exc)) from None
    i = _joint(names, SCREW_JOINT)
    if len(effort) != len(names):
        raise Rejected("malformed", f"effort of length {len(effort)} for {len(names)} joint(s)")
    k = sample(stamp, period_ns)
    if k > newest:
        raise Rejected("out_of_window", f"answers sample {k}, not yet published (the newest is {newest})")
    return k, effort[i]
