"""Declared parameters of the nodes: :class:`Param` (default, description, bounds, choices) and :class:`Params`
(validated values kept in sync with the parameter server), and the parameters several nodes declare, each declared
here once: ``rate_hz``, ``qos``, ``wait_for_subscribers``, the real-time ones and the controller's
:class:`~ballscrew_ros.control.ControllerConfig` fields (from the fields' :class:`~ballscrew_ros.control.config.
Option` metadata, as the ``simulate`` CLI options are).
"""

from __future__ import annotations

import contextlib
import difflib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from ballscrew_ros import bounds
from ballscrew_ros.control.config import options
from ballscrew_ros.loop import realtime

QOS_CHOICES = ("reliable", "best_effort")


@dataclass(frozen=True)
class Param:
    """One declared parameter: default, description, bounds and choices, enforced by :func:`declare`.

    ``lo``/``hi`` are inclusive unless ``lo_open``/``hi_open``; ``choices`` restricts strings; ``read_only``
    parameters can be set only at start-up (``--ros-args -p`` or a YAML file); ``per_run`` ones (a run's initial
    state and length) at start-up or while the node is not active, and they apply at its next ``~/reset``.
    ``default=None`` declares an optional parameter of type ``type_`` that stays unset (None) until given a value.
    ``at_start``, if given, supplies the default when the node declares it (an environment override read in the
    node's own process, not when a warm parent imported this module); ``default`` is the one the docs show.
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    read_only: bool = False
    per_run: bool = False
    extra: str = field(default="", compare=False)
    type_: type | None = None
    at_start: Callable[[], Any] | None = field(default=None, compare=False)

    def start_default(self) -> Any:
        """The default as declared now: ``at_start()`` if given, else ``default``."""
        return self.default if self.at_start is None else self.at_start()

    @property
    def kind(self) -> type:
        return self.type_ or type(self.default)

    def constraints(self) -> list[str]:
        """Bounds, choices and when it may be set, as the descriptor's ``additional_constraints`` and ``--help``
        say them."""
        constraints = []
        if self.lo is not None or self.hi is not None:
            constraints.append(bounds.rule(self.lo, self.hi, self.lo_open, self.hi_open))
        if self.choices:
            constraints.append("one of " + ", ".join(self.choices))
        if self.extra:
            constraints.append(self.extra)
        if self.per_run:
            constraints.append("set while not active; applies at the next ~/reset")
        return constraints

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(
            name=self.name,
            description=self.description,
            additional_constraints="; ".join(self.constraints()),
            read_only=self.read_only,
        )
        if self.kind is list:
            d.type = ParameterType.PARAMETER_INTEGER_ARRAY
        elif self.kind is float:
            d.dynamic_typing = True  # accept `-p lam:=50` as well as `50.0`; coerced and checked below
            if self.lo is not None and self.hi is not None:
                d.floating_point_range = [FloatingPointRange(from_value=self.lo, to_value=self.hi, step=0.0)]
        elif self.kind is int and self.lo is not None and self.hi is not None:
            d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=1)]
        return d

    def check(self, value: Any) -> str | None:
        """The reason ``value`` is invalid, or None."""
        if value is None and self.default is None:
            return None
        if self.kind is list:
            if not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
                return f"{self.name} must be a list of integers, got {value!r}"
            return None
        if self.kind in (float, int):
            if self.kind is int and (isinstance(value, bool) or not isinstance(value, int)):
                return f"{self.name} must be an integer, got {value!r}"
            return bounds.violation(self.name, value, self.lo, self.hi, self.lo_open, self.hi_open)
        if not isinstance(value, self.kind):
            return f"{self.name} must be of type {self.kind.__name__}, got {value!r}"
        if self.choices and value not in self.choices:
            return f"{self.name} must be one of {list(self.choices)}, got {value!r}"
        return None


class Params:
    """The validated parameter values of a node, kept in sync with the parameter server.

    ``on_change(name, value)`` may raise ValueError to reject a value that is valid alone but not in context
    (e.g. an unknown preset name built lazily); the reason is returned to the caller and the old value stays.
    ``active()`` says whether the node is active: a ``per_run`` parameter is refused then.
    """

    def __init__(
        self,
        node: Node,
        specs: Sequence[Param],
        on_change: Callable[[dict[str, Any]], None] | None = None,
        active: Callable[[], bool] | None = None,
    ) -> None:
        self._specs = {p.name: p for p in specs}
        self._on_change = on_change
        self._active = active
        self.values: dict[str, Any] = {}
        for p in specs:
            # default None: an optional (dynamically typed) parameter that stays unset until given a value
            default = Parameter.Type.INTEGER_ARRAY if p.kind is list else p.start_default()
            declared = node.declare_parameter(p.name, default, p.descriptor()).value
            reason = p.check(declared)
            if reason:
                raise ValueError(f"invalid start-up parameter: {reason}")
            self.values[p.name] = self._coerce(p, declared)
        check_overrides(node)
        node.add_on_set_parameters_callback(self._validate)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    @staticmethod
    def _coerce(spec: Param, value: Any) -> Any:
        if spec.kind is list:
            return [int(v) for v in value or ()]
        return float(value) if spec.kind is float and value is not None else value

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        changes: dict[str, Any] = {}
        for prm in params:
            spec = self._specs.get(prm.name)
            if spec is None:
                if prm.name == "use_sim_time":
                    continue
                return SetParametersResult(successful=False, reason=f"unknown parameter {prm.name!r}")
            reason = spec.check(prm.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            if spec.per_run and self._active is not None and self._active():
                return SetParametersResult(
                    successful=False,
                    reason=(
                        f"{prm.name} sets up a run: deactivate the node first, it applies at the next ~/reset"
                    ),
                )
            changes[prm.name] = self._coerce(spec, prm.value)
        if self._on_change is not None and changes:
            try:
                self._on_change({**self.values, **changes})
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        self.values.update(changes)
        return SetParametersResult(successful=True)


REALTIME_PARAMS = (
    Param(
        "thread_priority",
        realtime.DEFAULT_PRIORITY,
        "SCHED_FIFO priority of the process's threads (1-99, as ros2_control's controller_manager); 0 = normal "
        "scheduling. Refused without CAP_SYS_NICE or an rtprio limit: then a warning and normal priority",
        lo=0,
        hi=99,
        read_only=True,
        at_start=realtime.default_priority,  # $BALLSCREW_THREAD_PRIORITY of the node's process
    ),
    Param("cpu_affinity", None, "CPUs the process may run on; empty = any", type_=list, read_only=True),
    Param("lock_memory", False, "lock the process's memory (mlockall) against page faults", read_only=True),
)
"""The real-time parameters of every loop node (plant, controller, reference, relay)."""


RATE_HZ = Param("rate_hz", 1000.0, "sample rate (Hz); every loop node must use the plant's", lo=1.0, hi=100_000.0,
                read_only=True)  # fmt: skip
QOS = Param("qos", "reliable", "reliability of the 1 kHz streams", choices=QOS_CHOICES, read_only=True)


def wait_for_subscribers(default: int, description: str) -> Param:
    """A start gate: wait until a publisher has ``default`` (or the value given) matched subscribers."""
    return Param("wait_for_subscribers", default, description, lo=0, hi=1000, read_only=True)


def wait_for_nodes(name: str = "wait_for_nodes", topic: str = "the gated stream") -> Param:
    """The named half of a start gate: the fully qualified nodes (comma-separated) that must subscribe to
    ``topic`` before the gate opens, so a subscriber from outside the graph never opens it for them."""
    return Param(
        name, "", f"comma-separated nodes (/ns/name) that must subscribe to {topic} first", read_only=True
    )


def config_params() -> tuple[Param, ...]:
    """The controller's parameters for the ControllerConfig fields set from outside (field metadata)."""
    return tuple(
        Param(
            o.name, o.outside_default, o.text, lo=o.lo, hi=o.hi, lo_open=o.lo_open, choices=o.choices, type_=o.kind
        )
        for o in options()
    )


def axis_lead(what: str) -> Param:
    """``axis``: the axis file whose lead l_p (m/rad) ``what`` (the plant's own ``axis`` takes the whole file)."""
    return Param("axis", "", f"axis description YAML (doc/axis.md; a path or a shipped axis's name): its lead l_p "
                 f"{what}; '' = Table 1's l_p", read_only=True)  # fmt: skip


LOOP_PARAMS = (RATE_HZ, QOS, *REALTIME_PARAMS)
"""Declared by every loop node (plant, controller, reference, relay)."""


# ------------------------------------------------------------------------------- start-up overrides and files

BUILT_IN = ("use_sim_time",)
"""Parameters every rclpy node declares itself."""


def check_graph(nodes: Iterable[Any]) -> str | None:
    """Why the parameters of a graph's nodes (:class:`~ballscrew_ros.graph.spec.NodeSpec`, values as given:
    ``-p`` strings are read as YAML, as rcl does) would be refused by the nodes themselves, or None: checked
    before any process starts, so a bad value is one line and no node is left half started."""
    import importlib

    import yaml

    for node in nodes:
        params = node_params(importlib.import_module(f"ballscrew_ros.nodes.{node.executable}"))
        if params is None:  # the recorder takes command-line options
            continue
        table = {p.name: p for p in params}
        for name, value in node.params.items():
            spec = table.get(name)
            if spec is None:
                if name in BUILT_IN:
                    continue
                return f"{node.label}: unknown parameter {name!r}{_closest(name, table)}"
            if isinstance(value, str) and spec.kind is not str:
                try:
                    value = yaml.safe_load(value)
                except yaml.YAMLError:
                    return f"{node.label}: {name} must be of type {spec.kind.__name__}, got {value!r}"
                if spec.kind is float and isinstance(value, str):  # 1e9: YAML 1.1 wants a dot, rcl does not
                    with contextlib.suppress(ValueError):
                        value = float(value)
            reason = spec.check(value)
            if reason:
                return f"{node.label}: {reason}"
    return None


def _closest(name: str, known: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``known`` (difflib), or ''."""
    match = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


def check_overrides(node: Node) -> None:
    """ValueError naming every parameter given to ``node`` at start-up (``-p``, a params file) that it does not
    declare, and the closest declared name: rclpy would ignore it and run the node on its default."""
    declared = set(node._parameters)
    unknown = [name for name in node._parameter_overrides if name not in declared]
    if unknown:
        listed = ", ".join(f"{n!r}{_closest(n, declared)}" for n in sorted(unknown))
        raise ValueError(f"unknown parameter{'s' * (len(unknown) > 1)} {listed} for node "
                         f"{node.get_fully_qualified_name()}")  # fmt: skip


# ------------------------------------------------------------------------------------------- a node's --help


def node_params(module: ModuleType) -> tuple[Param, ...] | None:
    """Every parameter the node of ``module`` declares: its ``PARAMS`` table and the parameters its node class
    declares beside it (``BUILT_IN_PARAMS``: a lifecycle node's ``autostart``); None if it has no table (the
    recorder takes command-line options)."""
    table = getattr(module, "PARAMS", None)
    if table is None:
        return None
    classes = [v for v in vars(module).values() if isinstance(v, type)]
    beside = {p.name: p for cls in classes for p in getattr(cls, "BUILT_IN_PARAMS", ())}
    return (*table, *beside.values())


def _shown(value: Any) -> str:
    """A default as it is written after ``-p NAME:=`` (booleans lower-case, '' quoted, None: unset)."""
    if value is None:
        return "(unset)"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return value or "''"
    return f"{value:.6g}" if isinstance(value, float) else repr(value)


KIND_NAMES = {float: "float", int: "int", str: "string", bool: "bool", list: "int list"}


def help_text(prog: str, summary: str, params: Sequence[Param], width: int = 100) -> str:
    """A node's ``--help``: usage, ``summary``, then per parameter its name, default, type and constraints on one
    line and its description wrapped beneath (all from ``params``, the node's table)."""
    import textwrap

    usage = f"usage: {prog} [-h] [--ros-args [-p NAME:=VALUE]... [--params-file FILE] [-r FROM:=TO]... "
    lines = [usage + "[--log-level LEVEL]]", "", summary, "",
             "parameters (--ros-args -p NAME:=VALUE, or a --params-file):"]  # fmt: skip
    names = max(len(p.name) for p in params)
    defaults = min(max(len(_shown(p.default)) for p in params), 16)
    for p in params:
        kind = "; ".join(
            [KIND_NAMES.get(p.kind, p.kind.__name__), *p.constraints()] + ["start-up only"] * p.read_only
        )
        lines.append(f"  {p.name:<{names}}  {_shown(p.default):<{defaults}}  {kind}")
        lines += textwrap.wrap(p.description, width, initial_indent=" " * 6, subsequent_indent=" " * 6)
    lines += ["", *textwrap.wrap(f"Also rclpy's own {', '.join(BUILT_IN)}. -r __ns:=/NS puts the node in a "
                                 "namespace; --log-level warn (or NAME:=LEVEL) keeps its log to warnings and "
                                 "errors.", width)]  # fmt: skip
    return "\n".join(lines)
