"""One joint's ``sensor_msgs/JointState`` stream from any rosbag2 bag (MCAP or sqlite3, read with rosbags'
AnyReader; no ROS needed): this package's bags (topic ``joint_states``, joint ``screw``) and foreign ones, under
other topic and joint names, in rotary (rad, rad/s, N·m) or linear units (m, m/s, N).

:func:`read_joint_states` is the whole API; it returns a :class:`JointSeries` in the screw's rotary SI units. A
linear joint is turned into the equivalent screw angle with the lead l_p (m/rad) of x = l_p·θ (eq 5): θ = x/l_p,
ω = ẋ/l_p and the torque τ = F·l_p (the same power F·ẋ = τ·ω). Every refusal is one :class:`BagError` line.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.wire.topics import JOINT_STATES, RUN_DESCRIPTION, SCREW_JOINT

JOINT_STATE_TYPES = ("sensor_msgs/msg/JointState", "sensor_msgs/JointState")
"""The message types read (ROS 2 and ROS 1 spellings of the same type)."""


@dataclass(frozen=True, slots=True, eq=False)
class JointSeries:
    """The samples of one joint, in stamp order, one per distinct stamp (a re-sent state once).

    ``stamps_ns``: int64 stamps (``header.stamp``; the receive time when no message has a stamp set); ``t``: s
    since the first sample; ``position`` θ (rad); ``velocity`` ω (rad/s) and ``effort`` τ (N·m), None when the
    stream has none (NaN where a single message lacks it). ``lead``: l_p (m/rad) the linear joint was converted
    with, None for a rotary one. ``description``: the run description of this package's bags (the
    ``run_description`` messages next to ``topic``, else the bag's metadata), empty for a foreign bag.
    """

    path: Path
    topic: str
    joint: str
    stamps_ns: np.ndarray
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray | None
    effort: np.ndarray | None
    lead: float | None = None
    description: dict[str, Any] = field(default_factory=dict)
    stamped: bool = True

    def __len__(self) -> int:
        return int(self.stamps_ns.size)

    @property
    def what(self) -> str:
        """``joint 'screw' of /joint_states in BAG``, for messages."""
        return f"joint {self.joint!r} of {self.topic} in {self.path}"

    def require_effort(self, why: str = "the applied torque is needed") -> np.ndarray:
        """``effort``; BagError (one line) when the stream has none."""
        if self.effort is None or not np.isfinite(self.effort).any():
            raise BagError(f"{self.what} has no effort; {why}")
        return self.effort

    def require_velocity(self, why: str = "the speed is needed") -> np.ndarray:
        """``velocity``; BagError (one line) when the stream has none."""
        if self.velocity is None or not np.isfinite(self.velocity).any():
            raise BagError(f"{self.what} has no velocity; {why}")
        return self.velocity


def _folder(path: str | Path) -> Path:
    """The bag folder of ``path`` (the folder, its metadata.yaml, one of its .mcap or .db3 files)."""
    from ballscrew_ros.bag.load import bag_dir

    p = Path(path)
    if p.is_file() and p.suffix == ".db3":
        p = p.parent
    return bag_dir(p)


def _pick_topic(folder: Path, topics: dict[str, str], topic: str | None) -> str:
    states = sorted(t for t, kind in topics.items() if kind in JOINT_STATE_TYPES)
    if topic is not None:
        wanted = "/" + topic.lstrip("/")
        if wanted not in topics:
            raise BagError(f"{folder}: no topic {wanted} (JointState topics: {', '.join(states) or 'none'})")
        if wanted not in states:
            raise BagError(f"{folder}: topic {wanted} is {topics[wanted]}, not a sensor_msgs/JointState")
        return wanted
    if not states:
        raise BagError(
            f"{folder}: no sensor_msgs/JointState topic (topics: {', '.join(sorted(topics)) or 'none'})"
        )
    if len(states) == 1:
        return states[0]
    named = [t for t in states if t.rsplit("/", 1)[-1] == JOINT_STATES.name]  # commands are JointStates too
    if len(named) == 1:
        return named[0]
    raise BagError(f"{folder}: several JointState topics ({', '.join(named or states)}); choose one with --topic")


def _pick_joint(what: str, names: set[str], joint: str | None) -> str:
    listed = ", ".join(sorted(names)) or "none"
    if joint is not None:
        if joint not in names:
            raise BagError(f"{what}: no joint {joint!r} (joints: {listed})")
        return joint
    if len(names) == 1:
        return next(iter(names))
    if SCREW_JOINT in names:
        return SCREW_JOINT
    raise BagError(f"{what}: several joints ({listed}); choose one with --joint")


def _at(values: Any, i: int) -> float:
    return float(values[i]) if len(values) > i else math.nan


def read_joint_states(
    path: str | Path, topic: str | None = None, joint: str | None = None, lead: float | None = None
) -> JointSeries:
    """The samples of ``joint`` on JointState ``topic`` of the bag at ``path`` (MCAP or sqlite3 rosbag2).

    ``topic``: default the bag's only JointState topic, else its only one named ``joint_states`` (this
    package's ``torque_command`` and ``controller_state`` are JointStates too). ``joint``: default the only joint
    of the stream, else ``screw``. ``lead`` (m/rad): the joint is linear (m, m/s, N), converted to the screw's
    θ = x/l_p, ω = ẋ/l_p, τ = F·l_p; None: rotary (rad, rad/s, N·m), taken as it is. A message without the
    joint is left out. BagError (one line, listing what there is) for no JointState topic, several and none
    chosen, a joint not found, or a bag that cannot be read.
    """
    if lead is not None and not (math.isfinite(lead) and lead > 0.0):
        raise BagError(f"lead must be finite and > 0 m/rad, got {lead!r}")
    folder = _folder(path)
    samples: dict[int, tuple[float, float, float]] = {}
    descriptions: list[dict[str, Any]] = []
    names: set[str] = set()
    stamped = False
    try:
        with AnyReader([folder]) as reader:
            topics = {t: info.msgtype or "" for t, info in reader.topics.items()}
            chosen = _pick_topic(folder, topics, topic)
            space = chosen.rsplit("/", 1)[0]
            desc_topic = f"{space}/{RUN_DESCRIPTION.name}"
            conns = [c for c in reader.connections if c.topic in (chosen, desc_topic)]
            rows: list[tuple[int, int, Any]] = []
            for conn, log_ns, raw in reader.messages(connections=conns):
                msg: Any = reader.deserialize(raw, conn.msgtype)
                if conn.topic == desc_topic:
                    descriptions += _descriptions(msg.data)
                    continue
                stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
                stamped = stamped or stamp != 0
                names.update(msg.name)
                rows.append((stamp, log_ns, msg))
    except (AnyReaderError, ReaderError, EOFError, OSError, KeyError) as exc:
        raise BagError(f"{folder}: cannot read bag ({exc}); if it is truncated, try `bag recover`") from None
    name = _pick_joint(f"{folder}: {chosen}", names, joint)
    have_velocity = have_effort = False
    for stamp, log_ns, msg in rows:
        joints = list(msg.name)
        if name not in joints:
            continue
        i = joints.index(name)
        have_velocity |= len(msg.velocity) > i
        have_effort |= len(msg.effort) > i
        samples[stamp if stamped else log_ns] = (_at(msg.position, i), _at(msg.velocity, i), _at(msg.effort, i))
    if not samples:
        raise BagError(f"{folder}: {chosen} holds no message with joint {name!r}")
    stamps = np.array(sorted(samples), dtype=np.int64)
    values = np.array([samples[s] for s in stamps.tolist()], dtype=float).reshape(-1, 3)
    if lead is not None:
        values = values * np.array([1.0 / lead, 1.0 / lead, lead])
    if not descriptions:
        descriptions = _metadata_descriptions(folder, space or "/")
    from ballscrew_ros.bag.load import merge_descriptions

    return JointSeries(
        path=folder,
        topic=chosen,
        joint=name,
        stamps_ns=stamps,
        t=(stamps - stamps[0]) * 1e-9,
        position=values[:, 0],
        velocity=values[:, 1] if have_velocity else None,
        effort=values[:, 2] if have_effort else None,
        lead=lead,
        description=merge_descriptions(descriptions),
        stamped=stamped,
    )


def _descriptions(text: str) -> list[dict[str, Any]]:
    """The JSON objects of a ``run_description`` message; none if it is no such JSON (a foreign String)."""
    try:
        value = json.loads(text)
    except (json.JSONDecodeError, TypeError):
        return []
    items = value if isinstance(value, list) else [value]
    return [item for item in items if isinstance(item, dict)]


def _metadata_descriptions(folder: Path, namespace: str) -> list[dict[str, Any]]:
    """The run descriptions a recorder stored in the bag's metadata (``custom_data``), of ``namespace``."""
    from ballscrew_ros.bag.load import custom_data
    from ballscrew_ros.bag.writer import RUN_DESCRIPTION_KEY

    try:
        text = custom_data(folder).get(RUN_DESCRIPTION_KEY)
    except BagError:
        return []
    items = _descriptions(text) if text else []
    return [d for d in items if d.get("namespace", namespace) == namespace]
