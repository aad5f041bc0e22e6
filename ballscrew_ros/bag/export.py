"""Write a run given as arrays (e.g. an offline ``sim`` result) as a bag with the graph's topics and stamps.

The messages are what the ROS graph publishes (README "Topic contract"), serialized with rosbags, so ``load``,
``analyze``, ``plot`` and ``play`` treat an offline run and a recorded one alike. Log time = stamp + ``t0_ns``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ballscrew_ros.bag.load import CONTROLLER_STATE_FIELDS
from ballscrew_ros.bag.stats import RecordingStats
from ballscrew_ros.bag.writer import CHUNK_BYTES, BagWriter, typestore
from ballscrew_ros.wire.topics import (
    CONTROLLER_STATE,
    JOINT_STATES,
    REFERENCE,
    RUN_DESCRIPTION,
    SCREW_JOINT,
    TORQUE_COMMAND,
)
from ballscrew_ros.wire.topics import resolve as resolve_topic

JOINT = SCREW_JOINT  # the contract's screw joint


def write_run(
    path: str | Path,
    t: ArrayLike,
    theta: ArrayLike,
    theta_r: ArrayLike,
    u: ArrayLike,
    *,
    omega: ArrayLike | None = None,
    omega_r: ArrayLike | None = None,
    alpha_r: ArrayLike | None = None,
    effort: ArrayLike | None = None,
    controller_state: Mapping[str, ArrayLike] | None = None,
    description: Mapping[str, Any] | None = None,
    namespace: str = "/",
    t0_ns: int = 1_700_000_000_000_000_000,
    compress: bool = True,
    chunk_bytes: int = CHUNK_BYTES,
) -> RecordingStats:
    """Write ``joint_states``, ``reference``, ``torque_command`` (and ``controller_state``, ``run_description``)
    for samples at times ``t`` (s, rounded to ns) to a new bag at ``path``. Arrays are SI (rad, rad/s, N·m)."""
    t_ns = np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)
    n = t_ns.size
    if n == 0 or np.any(np.diff(t_ns) <= 0):
        raise ValueError("t must be non-empty and strictly increasing")

    def col(a: ArrayLike | None, name: str) -> np.ndarray:
        arr = np.zeros(n) if a is None else np.asarray(a, dtype=float)
        if arr.shape != (n,):
            raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
        return arr

    theta_a, theta_r_a, u_a = col(theta, "theta"), col(theta_r, "theta_r"), col(u, "u")
    omega_a, omega_r_a, alpha_r_a = col(omega, "omega"), col(omega_r, "omega_r"), col(alpha_r, "alpha_r")
    effort_a = u_a if effort is None else col(effort, "effort")
    ctl = {k: col(v, k) for k, v in (controller_state or {}).items()}
    ts = typestore()
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    JointState, String = T["sensor_msgs/msg/JointState"], T["std_msgs/msg/String"]
    Trajectory, Point = T["trajectory_msgs/msg/JointTrajectory"], T["trajectory_msgs/msg/JointTrajectoryPoint"]
    Duration = T["builtin_interfaces/msg/Duration"]
    empty = np.zeros(0)
    zero = Duration(sec=0, nanosec=0)

    def header(k: int, frame: str = "") -> Any:
        s = int(t_ns[k])
        return Header(stamp=Time(sec=s // 1_000_000_000, nanosec=s % 1_000_000_000), frame_id=frame)

    def ser(msg: Any) -> bytes:
        return bytes(ts.serialize_cdr(msg, msg.__msgtype__))

    frame = str((description or {}).get("controller", ""))
    with BagWriter(path, compress=compress, chunk_bytes=chunk_bytes, threaded=False) as w:
        specs = [JOINT_STATES, REFERENCE, TORQUE_COMMAND] + ([CONTROLLER_STATE] if ctl else [])
        h = {
            s.name: w.add_topic(
                resolve_topic(s.name, namespace), s.msgtype, qos=s.qos(), stamped=True, trajectory=s.trajectory
            )
            for s in specs
        }
        if description is not None:
            hd = w.add_topic(resolve_topic(RUN_DESCRIPTION.name, namespace), RUN_DESCRIPTION.msgtype,
                             qos=RUN_DESCRIPTION.qos())  # fmt: skip
            w.put(hd, t0_ns, ser(String(data=json.dumps(dict(description)))))
        names = [name for name in CONTROLLER_STATE_FIELDS if name in ctl]
        for k in range(n):
            log = t0_ns + int(t_ns[k])
            sl = slice(k, k + 1)
            js = JointState(
                header=header(k), name=[JOINT], position=theta_a[sl], velocity=omega_a[sl], effort=effort_a[sl]
            )
            w.put(h[JOINT_STATES.name], log, ser(js))
            point = Point(positions=theta_r_a[sl], velocities=omega_r_a[sl], accelerations=alpha_r_a[sl],
                          effort=empty, time_from_start=zero)  # fmt: skip
            w.put(h[REFERENCE.name], log, ser(Trajectory(header=header(k), joint_names=[JOINT], points=[point])))
            cmd = JointState(header=header(k), name=[JOINT], position=empty, velocity=empty, effort=u_a[sl])
            w.put(h[TORQUE_COMMAND.name], log + 1000, ser(cmd))
            if ctl:
                values = np.array([ctl[name][k] for name in names])
                state = JointState(
                    header=header(k, frame), name=names, position=values, velocity=empty, effort=empty
                )
                w.put(h[CONTROLLER_STATE.name], log + 2000, ser(state))
        return w.close()
