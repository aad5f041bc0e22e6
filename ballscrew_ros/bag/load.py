"""Load a recorded run from a rosbag2 bag as numpy arrays (reading with rosbags' AnyReader; no ROS needed).

Every signal is aligned on the ``joint_states`` sample times (``header.stamp`` = simulated time kT): a
``reference`` point, a ``torque_command`` and a ``controller_state`` carry the stamp of the sample they are for
(README "Topic contract"), so they land on the same row; a row with no such message holds NaN.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.writer import RECORDER_STATS_KEY, RUN_DESCRIPTION_KEY
from ballscrew_ros.physics.params import MECHANICS, travel
from ballscrew_ros.wire.topics import (
    CONTROLLER_STATE,
    JOINT_STATES,
    REFERENCE,
    RUN_DESCRIPTION,
    SCREW_JOINT,
    TABLE_JOINT,
    TORQUE_COMMAND,
)
from ballscrew_ros.wire.topics import CONTROLLER_STATE_FIELDS as CONTROLLER_STATE_FIELDS  # loaded as arrays


@dataclass(frozen=True, slots=True, eq=False)
class Run:
    """One recorded axis run, SI units, one row per ``joint_states`` sample.

    ``stamps_ns`` (int64 header stamps), ``t`` (s), ``theta`` (rad), ``omega`` (rad/s), ``effort`` (applied
    torque, N·m); the reference ``theta_r``, ``omega_r``, ``alpha_r`` (rad, rad/s, rad/s²); the commanded torque
    ``u`` (N·m, ``torque_command``); the controller's ``s``, ``s_c``, ``u_eq``, ``u_switch``, ``torque``;
    ``description`` (the run description dict). A two-mass axis' ``joint_states`` has a joint ``table`` too:
    ``x_table`` (m), ``v_table`` (m/s), ``contact_force`` (N), empty arrays otherwise; :attr:`x` is then the
    table's travel (:attr:`x_source` says which). Joints are read by name: ``malformed`` counts, by topic, the
    messages left out because they lack the joint ``screw``.
    """

    path: Path
    namespace: str
    description: dict[str, Any]
    stamps_ns: np.ndarray
    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    effort: np.ndarray
    theta_r: np.ndarray
    omega_r: np.ndarray
    alpha_r: np.ndarray
    u: np.ndarray
    controller_state: dict[str, np.ndarray]
    message_counts: dict[str, int] = field(default_factory=dict)
    recorder_stats: dict[str, Any] | None = None
    x_table: np.ndarray = field(default_factory=lambda: np.empty(0))
    v_table: np.ndarray = field(default_factory=lambda: np.empty(0))
    contact_force: np.ndarray = field(default_factory=lambda: np.empty(0))
    malformed: dict[str, int] = field(default_factory=dict)

    @property
    def l_p(self) -> float:
        """Lead l_p (m/rad): the run description's, else Table 1's."""
        value = self.description.get("l_p", self.description.get("mechanics", {}).get("l_p"))
        return float(value) if value is not None else MECHANICS.l_p

    @property
    def x_source(self) -> str:
        """``table`` if the bag has the table's travel (a two-mass axis), else ``screw`` (x = l_p·θ)."""
        return TABLE_JOINT if self.x_table.size else "screw"

    @property
    def x(self) -> np.ndarray:
        """Table travel (m): the ``table`` joint's, else l_p·θ (the rigid axis, eq (5))."""
        return self.x_table if self.x_table.size else self.l_p * self.theta

    x_r = travel("theta_r")
    error_m = travel("error")

    @property
    def error(self) -> np.ndarray:
        """Tracking error e = θ − θ_r (rad), the controllers' error."""
        return self.theta - self.theta_r

    @property
    def torque(self) -> np.ndarray:
        """The control input u_k over [t_k, t_k+1) (N·m): the commanded torque where sample k was answered, else
        what the plant applied over that period (the effort of sample k+1: a state the controller skipped, a
        watchdog period); the applied torques alone in a bag without commands."""
        u, effort = self.u, self.effort
        if not np.isfinite(u).any():
            return effort
        applied = np.append(effort[1:], np.nan)  # effort of sample k+1 = torque held over [t_k, t_k+1)
        return np.where(np.isfinite(u), u, applied)

    @property
    def s(self) -> np.ndarray:
        return self.controller_state["s"]

    @property
    def s_c(self) -> np.ndarray:
        return self.controller_state["s_c"]

    @property
    def controller(self) -> str:
        """Controller name: the run description's, else ``controller_state.header.frame_id``, else ``?``."""
        ctl = self.description.get("controller")
        if isinstance(ctl, dict):
            ctl = ctl.get("type") or ctl.get("name")
        return str(ctl or self.description.get("_frame_id") or "?")

    @property
    def scenario(self) -> str:
        """Scenario name from the run description (``scenario``, else the reference type), else ``?``."""
        sc = self.description.get("scenario")
        if sc:
            return str(sc)
        ref = self.description.get("reference")
        if isinstance(ref, dict):
            return str(ref.get("scenario") or ref.get("name") or ref.get("type") or "?")
        return str(ref or "?")

    @property
    def dt(self) -> float:
        """Sample period T (s): the median spacing of ``t``."""
        return float(np.median(np.diff(self.t))) if self.t.size > 1 else math.nan


def bag_dir(path: str | Path) -> Path:
    """The bag folder of ``path`` (the folder, its ``metadata.yaml`` or its ``.mcap``); BagError if none."""
    p = Path(path)
    if not p.exists():
        raise BagError(f"{p}: no such file or directory")
    if p.is_file():
        if p.name == "metadata.yaml" or p.suffix == ".mcap":
            p = p.parent
        else:
            raise BagError(f"{p}: not a bag (expected a rosbag2 bag folder with metadata.yaml)")
    if not (p / "metadata.yaml").is_file():
        from ballscrew_ros.bag.lock import BagBusy, holder

        busy = holder(p)
        if busy is not None:  # a live recording: its lock is held
            raise BagBusy(f"{p}: being recorded ({busy} holds its lock); it is readable once the recording ends")
        if any(p.glob("*.mcap")):
            raise BagError(
                f"{p}: no metadata.yaml - the recording was not finalized (crash?); "
                f"run `python -m ballscrew_ros bag recover {p}`"
            )
        raise BagError(f"{p}: not a bag (no metadata.yaml)")
    return p


def custom_data(path: str | Path) -> dict[str, str]:
    """The ``custom_data`` mapping of a bag's ``metadata.yaml`` (empty if none)."""
    meta_path = bag_dir(path) / "metadata.yaml"
    try:
        meta = yaml.load(meta_path.read_text("utf8"), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        info = meta["rosbag2_bagfile_information"]
    except (yaml.YAMLError, KeyError, TypeError) as exc:
        raise BagError(f"{meta_path}: not rosbag2 metadata ({exc})") from None
    return dict(info.get("custom_data") or {})


def iter_messages(path: str | Path, topics: list[str] | None = None) -> Iterator[tuple[str, str, int, bytes]]:
    """Yield ``(topic, msgtype, log_time_ns, raw CDR)`` of a bag in log-time order; BagError on a damaged bag."""
    folder = bag_dir(path)
    try:
        with AnyReader([folder]) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            for conn, timestamp, raw in reader.messages(connections=conns):
                yield conn.topic, conn.msgtype, timestamp, bytes(raw)
    except (AnyReaderError, ReaderError, EOFError, OSError, ValueError) as exc:
        if isinstance(exc, BagError):
            raise
        raise BagError(f"{folder}: cannot read bag ({exc}); if it is truncated, try `bag recover`") from None


def bag_topics(path: str | Path) -> dict[str, tuple[str, int]]:
    """``{topic: (msgtype, message count)}`` of a bag."""
    folder = bag_dir(path)
    try:
        with AnyReader([folder]) as reader:
            return {name: (info.msgtype or "", info.msgcount) for name, info in reader.topics.items()}
    except (AnyReaderError, ReaderError, EOFError, OSError, ValueError) as exc:
        raise BagError(f"{folder}: cannot read bag ({exc}); if it is truncated, try `bag recover`") from None


def namespaces(path: str | Path) -> list[str]:
    """The namespaces (axes) that have a ``joint_states`` topic in the bag, e.g. ``['/']`` or ``['/x', '/y']``."""
    return _namespaces(bag_topics(path))


def _namespaces(topics: Iterable[str]) -> list[str]:
    return sorted((t.rsplit("/", 1)[0] or "/") for t in topics if t.rsplit("/", 1)[-1] == JOINT_STATES.name)


def _pick_namespace(folder: Path, topics: list[str], namespace: str | None) -> str:
    spaces = _namespaces(topics)
    if not spaces:
        raise BagError(f"{folder}: bag has no joint_states topic, nothing to load (topics: {topics})")
    if namespace is None:
        if len(spaces) > 1:
            raise BagError(f"{folder}: bag holds several axes {spaces}; choose one with namespace=")
        return spaces[0]
    namespace = "/" + namespace.strip("/")
    if namespace not in spaces:
        raise BagError(f"{folder}: no joint_states in namespace {namespace!r} (axes: {spaces})")
    return namespace


def _stamp(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def load(path: str | Path, namespace: str | None = None) -> Run:
    """Load the run of one axis from the bag at ``path`` (``namespace`` picks the axis when there are several).

    Raises BagError for a path that is no bag, a damaged bag, or a bag without ``joint_states``.
    """
    folder = bag_dir(path)
    js: dict[int, tuple[float, float, float]] = {}
    table: dict[int, tuple[float, float, float]] = {}
    ref: dict[int, tuple[float, float, float]] = {}
    cmd: dict[int, float] = {}
    ctl: dict[int, dict[str, float]] = {}
    descriptions: list[dict[str, Any]] = []
    frame_id = ""
    counts: dict[str, int] = {}
    skipped: dict[str, int] = {}  # messages without the joint screw, by topic
    try:
        with AnyReader([folder]) as reader:  # opened once: parsing metadata.yaml is a good part of the cost
            namespace = _pick_namespace(folder, sorted(reader.topics), namespace)
            prefix = namespace.rstrip("/") + "/"
            names = {
                prefix + JOINT_STATES.name: "js",
                prefix + REFERENCE.name: "ref",
                prefix + TORQUE_COMMAND.name: "cmd",
                prefix + CONTROLLER_STATE.name: "ctl",
                prefix + RUN_DESCRIPTION.name: "desc",
            }
            conns = [c for c in reader.connections if c.topic in names]
            for conn, _, raw in reader.messages(connections=conns):
                kind = names[conn.topic]
                counts[conn.topic] = counts.get(conn.topic, 0) + 1
                msg: Any = reader.deserialize(raw, conn.msgtype)
                if kind == "js":
                    joints = list(msg.name)
                    if SCREW_JOINT not in joints:  # joints by name: a state without the screw is malformed
                        skipped[conn.topic] = skipped.get(conn.topic, 0) + 1
                        continue
                    i = joints.index(SCREW_JOINT)
                    js[_stamp(msg.header)] = tuple(_at(v, i) for v in (msg.position, msg.velocity, msg.effort))
                    if TABLE_JOINT in joints:
                        i = list(msg.name).index(TABLE_JOINT)
                        table[_stamp(msg.header)] = tuple(
                            _at(v, i) for v in (msg.position, msg.velocity, msg.effort)
                        )
                elif kind == "ref":  # one point per sample: stamp + time_from_start
                    joints = list(msg.joint_names)
                    if SCREW_JOINT not in joints:
                        skipped[conn.topic] = skipped.get(conn.topic, 0) + 1
                        continue
                    i, t0 = joints.index(SCREW_JOINT), _stamp(msg.header)
                    for point in msg.points:
                        ref[t0 + _duration_ns(point.time_from_start)] = (
                            _at(point.positions, i),
                            _at(point.velocities, i),
                            _at(point.accelerations, i),
                        )
                elif kind == "cmd":
                    joints = list(msg.name)
                    if SCREW_JOINT not in joints:
                        skipped[conn.topic] = skipped.get(conn.topic, 0) + 1
                        continue
                    cmd[_stamp(msg.header)] = _at(msg.effort, joints.index(SCREW_JOINT))
                elif kind == "ctl":
                    ctl[_stamp(msg.header)] = dict(zip(msg.name, map(float, msg.position), strict=False))
                    frame_id = msg.header.frame_id or frame_id
                else:
                    descriptions += _parse_descriptions(msg.data, conn.topic)
    except (AnyReaderError, ReaderError, EOFError, OSError) as exc:
        raise BagError(f"{folder}: cannot read bag ({exc}); if it is truncated, try `bag recover`") from None
    if not js:
        why = f" with a joint {SCREW_JOINT!r}" if skipped else ""
        raise BagError(f"{folder}: joint_states in {namespace!r} holds no messages{why}")
    extra = custom_data(folder)
    if not descriptions and RUN_DESCRIPTION_KEY in extra:
        descriptions = _parse_descriptions(extra[RUN_DESCRIPTION_KEY], "metadata.yaml custom_data")
        # a multi-axis recorder (``--axes``) stores each description with the namespace it came from
        descriptions = [d for d in descriptions if d.get("namespace", namespace) == namespace]
    description = merge_descriptions(descriptions)
    if frame_id:
        description = {**description, "_frame_id": frame_id}
    stamps = np.array(sorted(js), dtype=np.int64)
    js_arr = np.array([js[s] for s in stamps], dtype=float).reshape(-1, 3)
    ref_arr = _aligned(stamps, ref, 3)
    cmd_arr = _aligned(stamps, {k: (v,) for k, v in cmd.items()}, 1)[:, 0]
    ctl_arr = {
        name: _aligned(stamps, {k: (v.get(name, math.nan),) for k, v in ctl.items()}, 1)[:, 0]
        for name in CONTROLLER_STATE_FIELDS
    }
    stats = extra.get(RECORDER_STATS_KEY)
    table_arr = _aligned(stamps, table, 3) if table else np.empty((0, 3))
    return Run(
        path=folder,
        namespace=namespace,
        description=description,
        stamps_ns=stamps,
        t=stamps / 1e9,
        theta=js_arr[:, 0],
        omega=js_arr[:, 1],
        effort=js_arr[:, 2],
        theta_r=ref_arr[:, 0],
        omega_r=ref_arr[:, 1],
        alpha_r=ref_arr[:, 2],
        u=cmd_arr,
        controller_state=ctl_arr,
        message_counts=counts,
        recorder_stats=json.loads(stats) if stats else None,
        x_table=table_arr[:, 0],
        v_table=table_arr[:, 1],
        contact_force=table_arr[:, 2],
        malformed=skipped,
    )


def _duration_ns(d: Any) -> int:
    return int(d.sec) * 1_000_000_000 + int(d.nanosec)


def _at(values: Any, i: int) -> float:
    return float(values[i]) if len(values) > i else math.nan


def _aligned(stamps: np.ndarray, values: dict[int, tuple[float, ...]], width: int) -> np.ndarray:
    out = np.full((stamps.size, width), math.nan)
    if values:
        keys = np.fromiter(values, dtype=np.int64, count=len(values))
        rows = np.searchsorted(stamps, keys)
        ok = (rows < stamps.size) & (stamps[np.minimum(rows, stamps.size - 1)] == keys)
        data = np.array(list(values.values()), dtype=float).reshape(-1, width)
        out[rows[ok]] = data[ok]
    return out


def _parse_descriptions(text: str, where: str) -> list[dict[str, Any]]:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise BagError(f"run description in {where} is not JSON ({exc})") from None
    items = value if isinstance(value, list) else [value]
    if not all(isinstance(item, dict) for item in items):
        raise BagError(f"run description in {where} is not a JSON object (or a list of them)")
    return items


def merge_descriptions(descriptions: list[dict[str, Any]]) -> dict[str, Any]:
    """One run description from the nodes' messages: keys merged (later win); ``nodes`` keeps each by name."""
    merged: dict[str, Any] = {}
    for desc in descriptions:
        merged.update(desc)
    if len(descriptions) > 1:
        merged["nodes"] = {str(d.get("node", i)): d for i, d in enumerate(descriptions)}
    return merged
