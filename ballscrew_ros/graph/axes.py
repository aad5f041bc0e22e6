"""Namespaced axes recorded to bags: the graphs of the report's §6 runs and of the §7 circles.

Each :class:`Axis` is a node triple — ``plant``, ``controller``, ``reference`` — under its own namespace (``/x``,
``/smc_step_1mm``, …; the relative topic names make them independent axes) with its own clock, and each bag is
one ``recorder --gate --axes NS ...`` process, so a two-axis circle is one bag with ``/x`` and ``/y``. The
start gates follow from the spec (:meth:`GraphSpec.gated`), so every stream is recorded from the first sample.
In lockstep each axis reproduces ``sim.run(controller, reference, duration, start_on_reference=..., coupling=...,
feedback=...)`` bit for bit: the initial state is :func:`ballscrew_ros.loop.sim.initial_state`, as the offline
loop's (with ``feedback`` = table, the screw placed so that the table is on the reference).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ballscrew_ros import bounds
from ballscrew_ros.graph.spec import GraphSpec, NodeSpec, check_namespace
from ballscrew_ros.loop.feedback import FEEDBACKS, coupling_params
from ballscrew_ros.loop.sim import initial_state, starts_on_reference
from ballscrew_ros.loop.trajectory import SHAPE_PARAMS, Reference, reference_params
from ballscrew_ros.physics.backlash import make_plant, screw_angle_for_table
from ballscrew_ros.physics.params import NOMINAL, TRUE, BacklashParams, FrictionParams

UNLIMITED_TORQUE = 1e6
"""The plant node's largest ``max_torque`` (N·m): no saturation, like ``sim.run``."""

PER_RUN = {"plant": ("theta0", "omega0", "z0", "duration"), "controller": ("controller", "z_hat0"),
           "reference": SHAPE_PARAMS}  # fmt: skip
"""Per executable, the parameters a session sets anew for each run (the others stay those of its first run).
A run sets every one its nodes use (the plant's initial state and the controller's ẑ0 always: zeros from rest);
a reference parameter a run leaves out (a step's frequency) is one its reference does not use."""


@dataclass(frozen=True)
class Axis:
    """One namespaced axis of a graph: ``controller`` tracking ``reference`` for ``duration`` s, recorded into
    the bag folder ``bag`` (axes that share a bag share a recorder). Sines start on the reference (plant state,
    bristle state and the controller's friction estimate), as ``sim.run(start_on_reference=True)``. ``coupling``
    (backlash > 0) makes the plant the two-mass axis, ``feedback`` what the law is fed back from."""

    ns: str
    controller: str
    reference: Reference
    duration: float
    bag: Path
    coupling: BacklashParams | None = None
    feedback: str = "motor"

    def __post_init__(self) -> None:
        if not self.ns:
            raise ValueError("an axis of a recorded graph needs a namespace")
        check_namespace(self.ns)
        bounds.positive("duration", self.duration)
        if self.feedback not in FEEDBACKS:
            raise ValueError(f"feedback must be one of {', '.join(FEEDBACKS)}, got {self.feedback!r}")
        coupling_params(self.coupling)  # a coupling the plant node can take

    def nodes(self, realtime: bool, margin: float = 0.0, group: str = "") -> list[NodeSpec]:
        """Controller, reference and plant of this axis (the plant last: it starts the run)."""
        return [
            NodeSpec("controller", self.controller_params(), self.ns, group=group),
            NodeSpec("reference", reference_params(self.reference), self.ns, group=group),
            NodeSpec("plant", self.plant_params(realtime, margin), self.ns, group=group),
        ]

    def plant_params(self, realtime: bool, margin: float = 0.0) -> dict[str, Any]:
        out: dict[str, Any] = {
            "mode": "realtime" if realtime else "lockstep",
            "duration": self.duration + margin,
            # the offline loop has no actuator limit; the plant node's default 100 N·m could clip a transient
            # of a fast 1 kHz loop and break the bit-for-bit equality with it
            "max_torque": UNLIMITED_TORQUE,
            **coupling_params(self.coupling),
        }
        plant, _ = start_params(self.reference)
        if self.feedback == "table" and starts_on_reference(self.reference):  # the table on the reference
            screw = make_plant(coupling=self.coupling)  # as sim.simulate puts it
            plant["theta0"] = screw_angle_for_table(screw, plant["theta0"], plant["omega0"])
        return {**out, **plant}

    def controller_params(self) -> dict[str, Any]:
        out: dict[str, Any] = {"controller": self.controller}
        if self.feedback != "motor":
            out["feedback"] = self.feedback
        return {**out, **start_params(self.reference)[1]}


def start_params(
    reference: Reference, friction: FrictionParams = TRUE, nominal: FrictionParams = NOMINAL
) -> tuple[dict[str, float], dict[str, float]]:
    """The plant's (``theta0``, ``omega0``, ``z0``) and the controller's (``z_hat0``) initial state for a run of
    ``reference``: on it if it starts there (a sine, :func:`~ballscrew_ros.loop.sim.initial_state` for the plant's
    ``friction`` and the law's ``nominal`` set), else at rest (zeros, said: a session's next run resets them)."""
    if not starts_on_reference(reference):
        return {"theta0": 0.0, "omega0": 0.0, "z0": 0.0}, {"z_hat0": 0.0}
    s0 = initial_state(reference, friction, nominal)
    return {"theta0": s0.theta, "omega0": s0.omega, "z0": s0.z}, {"z_hat0": s0.z_hat}


def recorded_graph(
    axes: Sequence[Axis], realtime: bool = False, margin: float = 0.0, domain_per_bag: bool = False
) -> GraphSpec:
    """``axes`` and one gated recorder per bag folder as one graph spec (start gates derived). Lockstep graphs
    run at normal scheduling (``thread_priority`` 0): their samples do not depend on timing. With
    ``domain_per_bag`` each bag's nodes form a group of their own (its own DDS domain)."""
    if not axes:
        raise ValueError("a graph needs at least one axis")
    bounds.non_negative("margin", margin)
    names = [a.ns for a in axes]
    if len(set(names)) != len(names):
        raise ValueError(f"axis namespaces must be distinct, got {names}")
    bags: dict[Path, list[str]] = {}
    for a in axes:
        bags.setdefault(Path(a.bag), []).append(a.ns)
    group = {bag: (bag.name if domain_per_bag else "") for bag in bags}
    normal = [] if realtime else ["--thread-priority", "0"]
    nodes = [
        NodeSpec(
            "recorder",
            args=("-o", str(bag), "--gate", "--axes", *spaces, *normal),
            axes=tuple(spaces),
            gate=True,
            group=group[bag],
            name=f"recorder_{bag.name}",
        )
        for bag, spaces in bags.items()
    ]
    for a in axes:
        for n in a.nodes(realtime, margin, group[Path(a.bag)]):
            nodes.append(n if realtime else replace(n, params={**n.params, "thread_priority": 0}))
    return GraphSpec(tuple(nodes))


def session_graph(
    runs: Sequence[Sequence[Axis]], realtime: bool = False, margin: float = 0.0
) -> tuple[GraphSpec, dict[str, list[dict[str, dict[str, Any]]]]]:
    """A session: the runs ``runs`` (each a list of axes, the same namespaces sharing the same bags in every run)
    through one graph. The graph is :func:`recorded_graph` of the first run, one DDS domain per bag, each
    recorder given every run's bag (``-o``), the plants ``on_finish:=deactivate``; and per group the
    ``manager``'s runs after the first: node → the :data:`PER_RUN` parameters of each. ValueError if a run
    differs from the first in more than those."""
    if not runs:
        raise ValueError("a session needs at least one run")
    first = {a.ns: a for a in runs[0]}
    slots = {a.ns: Path(a.bag).name for a in runs[0]}  # namespace → its group (the first run's bag)
    spec = recorded_graph(runs[0], realtime, margin, domain_per_bag=True)
    plans: dict[str, list[dict[str, dict[str, Any]]]] = {g: [] for g in slots.values()}
    outputs: dict[str, list[str]] = {g: [] for g in slots.values()}
    for i, run in enumerate(runs):
        if sorted(a.ns for a in run) != sorted(first):
            raise ValueError(f"run {i + 1} has axes {sorted(a.ns for a in run)}, the first {sorted(first)}")
        bags: dict[str, set[Path]] = {}
        for a in run:
            bags.setdefault(slots[a.ns], set()).add(Path(a.bag))
        if any(len(b) != 1 for b in bags.values()):
            raise ValueError(f"run {i + 1}: the axes of one bag of the first run must share one bag in every run")
        for group, (bag,) in bags.items():
            outputs[group].append(str(bag))
        if i == 0:
            continue
        changes: dict[str, dict[str, dict[str, Any]]] = {g: {} for g in plans}
        for a in run:
            for mine, theirs in zip(a.nodes(realtime, margin), first[a.ns].nodes(realtime, margin), strict=True):
                keys = PER_RUN[mine.executable]
                fixed = {k: v for k, v in mine.params.items() if k not in keys}
                if fixed != {k: v for k, v in theirs.params.items() if k not in keys}:
                    raise ValueError(f"run {i + 1}, axis {a.ns}: the {mine.executable} differs from the first "
                                     f"run's in more than {', '.join(keys)}")  # fmt: skip
                changes[slots[a.ns]][mine.node_name] = {k: v for k, v in mine.params.items() if k in keys}
        for group, change in changes.items():
            plans[group].append(change)
    nodes = []
    for n in spec.nodes:
        if n.executable == "recorder":
            i = n.args.index("-o")
            n = replace(n, args=(*n.args[: i + 1], *outputs[n.group], *n.args[i + 2 :]))
        elif n.executable == "plant":
            n = replace(n, params={**n.params, "on_finish": "deactivate"})
        nodes.append(n)
    return replace(spec, nodes=tuple(nodes)), plans


def circle_axes(
    controller: str,
    radius_mm: float,
    frequencies_hz: Sequence[float],
    bags: Path,
    settle_turns: float = 1.0,
    directions: Sequence[str] = ("cw", "ccw"),
    prefixed: bool = True,
) -> list[Axis]:
    """The §7 circles of one controller as axis pairs of one graph: per direction and frequency the namespaces
    ``<dir>_<f>hz/x`` and ``/y`` (``prefixed``; else ``x`` and ``y``, the runs of a session) (x = R cos ωt,
    y = ±R sin ωt: ``studies.circle.circle_references``), ``settle_turns`` + 1 turns long (one extra sample
    closes the turn, as ``simulate_circle``), one bag per circle ``bags/<controller>_<dir>_<f>hz`` with both
    axes."""
    from ballscrew_ros.studies.circle import circle_namespace, circle_references

    bounds.non_negative("settle_turns", settle_turns)
    out = []
    for f in frequencies_hz:
        for d in directions:
            xr, yr = circle_references(radius_mm, frequency_hz=f, direction=d)  # type: ignore[arg-type]
            period = 1.0 / xr.frequency_hz
            duration = settle_turns * period + period + 1.0 / 1000.0  # the float simulate_circle runs
            ns = circle_namespace(d, f)
            bag = bags / f"{controller}_{ns}"
            pre = f"{ns}/" if prefixed else ""
            out += [Axis(f"{pre}x", controller, xr, duration, bag), Axis(f"{pre}y", controller, yr, duration, bag)]
    return out
