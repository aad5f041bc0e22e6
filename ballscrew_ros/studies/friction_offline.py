"""The parts of ``experiment friction`` run offline, without ROS: the same plans
(:func:`~ballscrew_ros.studies.friction_experiment.friction_parts`), the same plant steps (eqs 1-5, zero-order
hold at the loop rate, the axis's encoder), recorded as the plant node records them.

``plateaus`` runs the closed loop of ``sim.simulate`` (SMC with the part's gains on the trapezoid), ``breakaway``
and ``presliding`` step the plant open loop with the torque source's answers
(:class:`~ballscrew_ros.loop.torque_profile.TorqueSource`). Each part is a
:class:`~ballscrew_ros.bag.foreign.JointSeries` with the plant node's alignment (the effort stamped t_{k+1} is
the torque held over [t_k, t_{k+1}), sample 0 carries 0) and a run description like a bag's: ``nodes.plant``
(axis values, l_p, rate, initial state) and the
driver's ``experiment`` block. :func:`write_bag` writes one as a rosbag2 MCAP bag (``/joint_states`` and
``/run_description``) that :func:`~ballscrew_ros.bag.foreign.read_joint_states` reads back. ``disturbance``
adds a white torque disturbance (N·m RMS, one value per sample, seeded) to the plant's input, not to the recorded
effort. Pure Python (numpy, rosbags for the bag).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_ros.bag.foreign import JointSeries
from ballscrew_ros.loop.torque_profile import TorqueSource, make_profile
from ballscrew_ros.loop.trajectory import make_reference
from ballscrew_ros.physics.axis_file import AxisDescription
from ballscrew_ros.physics.encoder import quantize
from ballscrew_ros.studies.friction_experiment import PARTS, Part, friction_parts


def _description(axis: AxisDescription, part: Part, rate_hz: float, duration: float) -> dict[str, Any]:
    plant = {
        "node": "plant", "mode": "lockstep", "rate_hz": rate_hz, "preset": None, "duration": duration,
        "initial_state": {"theta0": 0.0, "omega0": 0.0, "z0": 0.0}, "coupling": None,
        "l_p": axis.mechanics.l_p, "axis": {"file": None, **axis.as_dict()},
    }  # fmt: skip
    driver = {"node": part.driver, "experiment": part.experiment, "offline": True}
    merged = {**plant, **driver}
    merged["nodes"] = {"plant": plant, part.driver: driver}
    return merged


def _series(name: str, theta: np.ndarray, omega: np.ndarray, held: np.ndarray, rate_hz: float,
            description: dict[str, Any]) -> JointSeries:  # fmt: skip
    """Samples k = 0..N−1 (θ measured, ω) with effort_k = the torque held over [t_{k−1}, t_k) (0 at k = 0)."""
    n = theta.size
    stamps = np.rint(np.arange(n) * (1e9 / rate_hz)).astype(np.int64)
    effort = np.concatenate(([0.0], held[: n - 1]))
    return JointSeries(
        path=Path(f"<offline {name}>"), topic="/joint_states", joint="screw", stamps_ns=stamps,
        t=(stamps - stamps[0]) * 1e-9, position=theta, velocity=omega, effort=effort, description=description,
    )  # fmt: skip


def _noise(n: int, disturbance: float, seed: int) -> np.ndarray:
    if disturbance <= 0.0:
        return np.zeros(n)
    return disturbance * np.random.default_rng(seed).standard_normal(n)


def run_part(
    axis: AxisDescription, part: Part, rate_hz: float = 1000.0, disturbance: float = 0.0, seed: int = 0
) -> JointSeries:
    """One part of the experiment on ``axis`` offline, recorded as the plant node records it."""
    T = 1.0 / rate_hz
    n = round(part.duration * rate_hz)
    q = axis.encoder.resolution
    desc = _description(axis, part, rate_hz, part.duration)
    w = _noise(n, disturbance, seed)
    plant = axis.plant()
    theta, omega, held = np.empty(n), np.empty(n), np.empty(n)
    if part.driver == "reference":
        from ballscrew_ros.control import ControllerConfig, make_controller
        from ballscrew_ros.loop import sim

        gains = {k: v for k, v in part.controller.items() if k != "controller"}
        config = ControllerConfig.for_controller(part.controller["controller"]).replace(**gains, dt=T)
        config, _ = sim.axis_arguments(axis, config)
        p = part.params
        ref = make_reference("trapezoid", speeds=tuple(v * 1e-3 for v in p["plateau_speeds_mm_s"]),
                             durations=tuple(p["plateau_durations"]), ramp_time=p["ramp_time"],
                             max_acceleration=p["max_acceleration"], start_time=p["start_time"],
                             l_p=axis.mechanics.l_p)  # fmt: skip
        law = make_controller(part.controller["controller"], config)
        if disturbance <= 0.0:
            result = sim.simulate(law, ref, n * T, rate_hz, plant=plant, encoder_resolution=q)
            return _series(part.name, result.theta_measured, result.omega, result.torque, rate_hz, desc)
        law.reset()
        for k in range(n):
            th, om, _ = plant.state
            theta[k], omega[k] = quantize(th, q), om
            held[k] = law.compute(k * T, theta[k], om, ref.sample(k * T)).torque
            plant.step(held[k] + w[k], T)
        return _series(part.name, theta, omega, held, rate_hz, desc)
    params = dict(part.params)
    kind = params.pop("profile")
    if "frequencies_hz" in params:
        params["frequencies"] = tuple(params.pop("frequencies_hz"))
    source = TorqueSource(make_profile(kind, **params))
    for k in range(n):
        th, om, _ = plant.state
        theta[k], omega[k] = quantize(th, q), om
        held[k] = source.answer(k * T, theta[k])
        plant.step(held[k] + w[k], T)
    return _series(part.name, theta, omega, held, rate_hz, desc)


def run_experiment(
    axis: AxisDescription,
    parts: tuple[str, ...] = PARTS,
    rate_hz: float = 1000.0,
    disturbance: float = 0.0,
    seed: int = 0,
) -> list[JointSeries]:
    """Every part of ``experiment friction`` for ``axis``, offline (:func:`run_part`)."""
    plans = friction_parts(axis, parts, rate_hz)
    return [run_part(axis, p, rate_hz, disturbance, seed + i) for i, p in enumerate(plans)]


def write_bag(series: JointSeries, path: str | Path) -> Path:
    """``series`` as a rosbag2 MCAP bag: ``/joint_states`` (joint ``screw``) and its run description on
    ``/run_description`` (one message per node of ``description['nodes']``)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    types = get_typestore(Stores.ROS2_JAZZY)
    msgs = types.types
    path = Path(path)
    nodes = series.description.get("nodes") or {"run": series.description}
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        desc = writer.add_connection("/run_description", "std_msgs/msg/String", typestore=types)
        conn = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=types)
        for node in nodes.values():
            text = json.dumps(node, allow_nan=True)
            writer.write(desc, 0, types.serialize_cdr(msgs["std_msgs/msg/String"](text), "std_msgs/msg/String"))
        vel = series.velocity if series.velocity is not None else np.full(len(series), math.nan)
        eff = series.effort if series.effort is not None else np.full(len(series), math.nan)
        for i, ns in enumerate(series.stamps_ns.tolist()):
            sec, nsec = divmod(ns, 1_000_000_000)
            header = msgs["std_msgs/msg/Header"](msgs["builtin_interfaces/msg/Time"](sec, nsec), "")
            msg = msgs["sensor_msgs/msg/JointState"](header, ["screw"], np.array([series.position[i]]),
                                                      np.array([vel[i]]), np.array([eff[i]]))  # fmt: skip
            writer.write(conn, ns + 1, types.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    return path
