"""What the law measures on the two-mass axis with backlash (§2.1), one place for the offline loop and the graph.

``feedback = motor`` (semi-closed loop, the chapter's): the screw's rotary encoder, θ quantized to the encoder's
quantum q. ``feedback = table`` (full-closed loop): a linear scale on the table, read with the same quantum as
travel (l_p·q, :func:`scale_reading`) and given to the law as the equivalent screw angle and speed
(:func:`table_angle`: x_t/l_p, ẋ_t/l_p). The plant node publishes both readings on ``joint_states`` (joints
``screw`` and ``table``) and the controller divides by l_p, so ``sim.simulate`` and the graph make the same
floating-point operations.

The plant node's coupling parameters (:data:`COUPLING_PARAMS`) map onto
:class:`~ballscrew_ros.physics.params.BacklashParams`; the rule is one: ``backlash`` > 0 makes the axis two
masses, ``backlash`` = 0 is the rigid axis of eq (5) (the other coupling parameters then unused).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ballscrew_ros.physics.backlash import Plant, TwoMassPlant, table_state
from ballscrew_ros.physics.encoder import quantize
from ballscrew_ros.physics.params import BacklashParams
from ballscrew_ros.wire.topics import SCREW_JOINT, TABLE_JOINT

FEEDBACKS = ("motor", "table")
"""What the law is given: the screw's rotary encoder (semi-closed loop) or the table's linear scale (full-closed
loop)."""

COUPLING_PARAMS: Mapping[str, str] = {
    "backlash": "backlash",
    "backlash_asymmetry": "asymmetry",
    "axial_stiffness": "stiffness",
    "contact_damping": "damping",
    "table_viscous": "table_viscous",
}
"""The plant node's parameter for each :class:`BacklashParams` field."""


def coupling_from(values: Mapping[str, Any]) -> BacklashParams | None:
    """The coupling the plant node's parameter ``values`` describe: None (the rigid axis) unless backlash > 0."""
    if not values.get("backlash", 0.0) > 0.0:
        return None
    return BacklashParams(**{field: float(values[name]) for name, field in COUPLING_PARAMS.items()})


def coupling_params(coupling: BacklashParams | None) -> dict[str, float]:
    """The plant node's parameters for ``coupling`` (none for the rigid axis); :func:`coupling_from` inverts it."""
    if coupling is None or coupling.backlash == 0.0:
        if coupling is not None and coupling != BacklashParams(stiffness=coupling.stiffness):
            raise ValueError("the plant node's axis is two masses only with backlash > 0")
        return {}
    c = coupling.as_dict()
    return {name: c[field] for name, field in COUPLING_PARAMS.items()}


def scale_reading(x_t: float, l_p: float, resolution: float | None) -> float:
    """The table's linear scale (m): x_t on the grid of the encoder's quantum as travel, l_p·``resolution``."""
    return quantize(x_t, None if not resolution else l_p * resolution)


def table_angle(x: float, v: float, l_p: float) -> tuple[float, float]:
    """A table reading (m, m/s) as the equivalent screw angle and speed x/l_p, v/l_p (rad, rad/s)."""
    return x / l_p, v / l_p


def joints(plant: Plant) -> tuple[str, ...]:
    """The joints of the plant's ``joint_states``: ``screw``, and ``table`` on a two-mass axis."""
    return (SCREW_JOINT, TABLE_JOINT) if isinstance(plant, TwoMassPlant) else (SCREW_JOINT,)


def readings(
    plant: Plant, resolution: float | None, applied: float
) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """(positions, velocities, efforts) of :func:`joints`: the screw's θ quantized, ω and the ``applied`` torque;
    on a two-mass axis also the table's scale reading x_t, ẋ_t and the contact force F_c (N)."""
    theta, omega, _ = plant.state
    theta = quantize(theta, resolution)
    if not isinstance(plant, TwoMassPlant):
        return (theta,), (omega,), (applied,)
    x_t, v_t = table_state(plant)
    x = scale_reading(x_t, plant.mechanics.l_p, resolution)
    return (theta, x), (omega, v_t), (applied, plant.contact_force())
