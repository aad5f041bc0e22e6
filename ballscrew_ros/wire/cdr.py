"""Hand-written CDR (XCDR1, little endian) of the two message types of the 1 kHz hot path, without ROS.

rclpy converts every typed message between C and Python objects on publish and take; on these machines a typed
``JointState`` ping-pong between two processes makes 3,000–3,900 round trips per second and the same ping-pong
with serialized bytes 8,100–9,000 (``benchmarks/dds_floor.py`` prints both). The nodes therefore publish and
take the hot-path topics raw (``publish(bytes)``, ``create_subscription(..., raw=True)``) through this module:

* :class:`JointStateWriter` / :class:`TrajectoryWriter` keep one encoded message and patch the stamp and
  the values in place (``struct.pack_into``); the bytes have ``rclpy.serialization.serialize_message``'s layout
  with zeroed alignment padding, and rclpy reads them back as the same message (tested).
* :func:`read_joint_state` / :func:`read_trajectory` decode any message of the type (any names, any lengths);
  a truncated or inconsistent payload raises :class:`CdrError`.

Alignment is relative to the byte after the 4-byte encapsulation header, as CDR defines it.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

LITTLE = b"\x00\x01\x00\x00"  # encapsulation: CDR, little endian
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_F64 = struct.Struct("<d")


class CdrError(ValueError):
    """A payload that is not a well-formed message of the expected type."""


# ------------------------------------------------------------------------------------------- encoding


class _Encoder:
    def __init__(self) -> None:
        self.buf = bytearray(LITTLE)

    def align(self, n: int) -> None:
        self.buf += bytes(-(len(self.buf) - 4) % n)

    def u32(self, v: int) -> None:
        self.align(4)
        self.buf += _U32.pack(v)

    def time(self, sec: int, nanosec: int) -> int:
        self.align(4)
        at = len(self.buf)
        self.buf += _TIME.pack(sec, nanosec)
        return at

    def string(self, s: str) -> None:
        data = s.encode() + b"\x00"
        self.u32(len(data))
        self.buf += data

    def strings(self, items: Sequence[str]) -> None:
        self.u32(len(items))
        for s in items:
            self.string(s)

    def doubles(self, values: Sequence[float]) -> int:
        """The offset of the first value."""
        self.u32(len(values))
        if values:
            self.align(8)
        at = len(self.buf)
        for v in values:
            self.buf += _F64.pack(v)
        return at


def encode_joint_state(
    stamp_ns: int,
    name: Sequence[str],
    position: Sequence[float] = (),
    velocity: Sequence[float] = (),
    effort: Sequence[float] = (),
    frame_id: str = "",
) -> bytes:
    """``sensor_msgs/msg/JointState`` as CDR bytes."""
    return bytes(_joint_state(stamp_ns, name, position, velocity, effort, frame_id)[0].buf)


def _joint_state(
    stamp_ns: int,
    name: Sequence[str],
    position: Sequence[float],
    velocity: Sequence[float],
    effort: Sequence[float],
    frame_id: str,
) -> tuple[_Encoder, tuple[int, int, int]]:
    e = _Encoder()
    e.time(*divmod(stamp_ns, 1_000_000_000))
    e.string(frame_id)
    e.strings(name)
    return e, (e.doubles(position), e.doubles(velocity), e.doubles(effort))


class JointStateWriter:
    """One encoded ``JointState`` of fixed names and lengths, re-stamped and re-filled in place per sample.

    ``write(stamp_ns, position, velocity, effort)`` returns the bytes to publish (a new ``bytes`` each time);
    each value sequence must have the length it was built with.
    """

    def __init__(
        self,
        name: Sequence[str],
        n_position: int = 0,
        n_velocity: int = 0,
        n_effort: int = 0,
        frame_id: str = "",
    ) -> None:
        e, self._at = _joint_state(0, name, [0.0] * n_position, [0.0] * n_velocity, [0.0] * n_effort, frame_id)
        self._buf = e.buf
        self._sizes = (n_position, n_velocity, n_effort)
        self._packs = tuple(struct.Struct(f"<{n}d") for n in self._sizes)

    def write(
        self,
        stamp_ns: int,
        position: Sequence[float] = (),
        velocity: Sequence[float] = (),
        effort: Sequence[float] = (),
    ) -> bytes:
        buf = self._buf
        _TIME.pack_into(buf, 4, *divmod(stamp_ns, 1_000_000_000))
        for pack, at, values in zip(self._packs, self._at, (position, velocity, effort), strict=True):
            pack.pack_into(buf, at, *values)
        return bytes(buf)


def encode_trajectory_point(
    stamp_ns: int, joint: str, position: float, velocity: float, acceleration: float
) -> bytes:
    """``trajectory_msgs/msg/JointTrajectory`` with one joint and one point (time_from_start 0) as CDR bytes."""
    return TrajectoryWriter(joint, 1, 0).write(stamp_ns, [(position, velocity, acceleration)])


class TrajectoryWriter:
    """A ``JointTrajectory`` of one joint and ``n`` points ``period_ns`` apart (time_from_start i·period; the
    setpoints of n consecutive samples), re-filled in place: ``write(stamp_ns, [(θ, θ̇, θ̈), ...])``."""

    def __init__(self, joint: str, n: int, period_ns: int) -> None:
        e = _Encoder()
        e.time(0, 0)
        e.string("")  # header.frame_id
        e.strings([joint])
        e.u32(n)
        self._at: list[tuple[int, int, int]] = []
        for i in range(n):
            self._at.append((e.doubles([0.0]), e.doubles([0.0]), e.doubles([0.0])))
            e.doubles([])  # effort
            e.time(*divmod(i * period_ns, 1_000_000_000))  # time_from_start
        self._buf = e.buf
        self.n = n

    def write(self, stamp_ns: int, points: Sequence[tuple[float, float, float]]) -> bytes:
        buf = self._buf
        _TIME.pack_into(buf, 4, *divmod(stamp_ns, 1_000_000_000))
        pack = _F64.pack_into
        for (a_p, a_v, a_a), (p, v, a) in zip(self._at, points, strict=True):
            pack(buf, a_p, p)
            pack(buf, a_v, v)
            pack(buf, a_a, a)
        return bytes(buf)


# ------------------------------------------------------------------------------------------- decoding


def stamp_ns(data: bytes | memoryview) -> int:
    """The leading ``builtin_interfaces/Time`` (Header.stamp, Clock.clock) of a CDR payload, in ns (an odd
    representation id in the encapsulation header is little-endian)."""
    if len(data) < 12:
        raise CdrError(f"CDR message of {len(data)} bytes is too short to hold a stamp")
    sec, nsec = struct.unpack_from("<iI" if data[1] & 1 else ">iI", data, 4)
    return sec * 1_000_000_000 + nsec


def _head(data: bytes | memoryview, names: list[str] | None) -> tuple[int, int, int]:
    """``(stamp_ns, offset, size)`` after the Header and the string sequence that follows it (its strings
    appended to ``names`` unless None): the start of JointState and JointTrajectory. One function per message,
    no decoder object (this runs for every state and command: each call saved is a fraction of a µs a sample);
    every length is checked against the payload."""
    size = len(data)
    if size < 12 or data[1] != 1:
        raise CdrError(f"not a little-endian CDR payload of a stamped message ({size} bytes)")
    sec, nsec = _TIME.unpack_from(data, 4)
    pos = 12
    (n,) = _U32.unpack_from(data, pos) if pos + 4 <= size else _short()
    pos += 4 + n  # frame_id
    if pos > size:
        raise CdrError("payload ends inside a string")
    pos += -(pos - 4) % 4
    (count,) = _U32.unpack_from(data, pos) if pos + 4 <= size else _short()
    pos += 4
    for _ in range(count):
        pos += -(pos - 4) % 4
        (n,) = _U32.unpack_from(data, pos) if pos + 4 <= size else _short()
        pos += 4
        if n == 0 or pos + n > size:
            raise CdrError("malformed string")
        if names is not None:
            names.append(bytes(data[pos : pos + n - 1]).decode(errors="replace"))
        pos += n
    return sec * 1_000_000_000 + nsec, pos, size


def _doubles(data: bytes | memoryview, pos: int, size: int) -> tuple[tuple[float, ...], int]:
    """The float64 sequence at ``pos`` and the offset after it."""
    pos += -(pos - 4) % 4
    (n,) = _U32.unpack_from(data, pos) if pos + 4 <= size else _short()
    pos += 4
    if n:
        pos += -(pos - 4) % 8
    end = pos + 8 * n
    if end > size:
        raise CdrError(f"payload ends inside a sequence of {n} doubles")
    return struct.unpack_from(f"<{n}d", data, pos), end


def _short() -> tuple[int]:
    raise CdrError("payload ends inside a length field")


def read_joint_state(
    data: bytes | memoryview,
) -> tuple[int, list[str], tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """``(stamp_ns, name, position, velocity, effort)`` of a serialized ``sensor_msgs/msg/JointState``."""
    name: list[str] = []
    stamp, pos, size = _head(data, name)
    position, pos = _doubles(data, pos, size)
    velocity, pos = _doubles(data, pos, size)
    effort, _ = _doubles(data, pos, size)
    return stamp, name, position, velocity, effort


def read_trajectory(
    data: bytes | memoryview, names: list[str] | None = None
) -> tuple[int, list[tuple[int, tuple[float, ...], tuple[float, ...], tuple[float, ...]]]]:
    """``(stamp_ns, [(time_from_start_ns, positions, velocities, accelerations), ...])`` of a serialized
    ``trajectory_msgs/msg/JointTrajectory``; its joint names are appended to ``names`` if given."""
    stamp, pos, size = _head(data, names)
    pos += -(pos - 4) % 4
    (count,) = _U32.unpack_from(data, pos) if pos + 4 <= size else _short()
    pos += 4
    points = []
    for _ in range(count):
        positions, pos = _doubles(data, pos, size)
        velocities, pos = _doubles(data, pos, size)
        accelerations, pos = _doubles(data, pos, size)
        _effort, pos = _doubles(data, pos, size)
        pos += -(pos - 4) % 4
        if pos + 8 > size:
            raise CdrError("payload ends inside a time stamp")
        t_sec, t_nsec = _TIME.unpack_from(data, pos)
        pos += 8
        points.append((t_sec * 1_000_000_000 + t_nsec, positions, velocities, accelerations))
    return stamp, points


def trajectory_stamps(data: bytes | memoryview) -> list[int]:
    """The sample time of each point of a serialized ``JointTrajectory``: stamp + time_from_start."""
    stamp, points = read_trajectory(data)
    return [stamp + p[0] for p in points]
