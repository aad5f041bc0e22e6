"""Helpers shared by the nodes: QoS profiles, declared parameters with validation, stamps, the stoppable spin loop.

Topic names are relative (a namespace gives a second axis). QoS choice (figures in ``benchmarks/loop.py``): the
1 kHz streams are RELIABLE, KEEP_LAST 1000 (a second of samples: a process stalled for up to a second on a
loaded machine loses nothing), VOLATILE. Over loopback shared memory a reliable sample costs the same as a
best-effort one when nothing is lost, and lockstep needs every sample; the ``qos`` parameter switches the streams
to BEST_EFFORT for comparison. ``run_description`` is TRANSIENT_LOCAL so late joiners (the recorder) get it.
"""

from __future__ import annotations

import math
import signal
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ballscrew_ros.loop import realtime

JOINT = "screw"
"""The one joint of the axis in joint_states, reference and torque_command."""

CONTROLLER_STATE_NAMES = ("s", "s_c", "u_eq", "u_switch", "torque")
"""Order of the values in ``controller_state.position``."""

QOS_CHOICES = ("reliable", "best_effort")
CLOCK_RATE_HZ = 100.0
"""Default rate of the plant's ``/clock`` (simulated time). gazebo_ros publishes 10 Hz; the graph's sim-time
nodes only need it to follow the run, and a 1 kHz clock cost each of them a delivery per sample (README
"Benchmarks")."""
STREAM_DEPTH = 1000  # 1 s at 1 kHz: a process stalled for up to a second loses no sample


def stream_qos(reliability: str = "reliable", depth: int = STREAM_DEPTH) -> QoSProfile:
    """QoS of the 1 kHz streams (joint_states, reference, torque_command, controller_state)."""
    if reliability not in QOS_CHOICES:
        raise ValueError(f"qos must be one of {QOS_CHOICES}, got {reliability!r}")
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )


LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""QoS of ``run_description``: the last value is kept for late-joining subscribers."""


# --------------------------------------------------------------------------------------------- stamps


def stamp_from_ns(ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds."""
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def ns_from_stamp(stamp: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time (exact)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def period_ns(rate_hz: float) -> int:
    """Sample period in integer ns; the rate must give a whole number of ns (1 kHz → 1,000,000)."""
    p = round(1e9 / rate_hz)
    if p <= 0 or abs(p * rate_hz - 1e9) > 1e-6 * 1e9:
        raise ValueError(f"rate_hz={rate_hz!r} does not give a whole number of nanoseconds per sample")
    return p


def sample_index(ns: int, period: int) -> int:
    """Sample number k of a stamp on the grid t_k = k·T (stamps are exact multiples of the period)."""
    return (ns + period // 2) // period


# ------------------------------------------------------------------------------------------ parameters


@dataclass(frozen=True)
class Param:
    """One declared parameter: default, description, bounds and choices, enforced by :func:`declare`.

    ``lo``/``hi`` are inclusive unless ``lo_open``/``hi_open``; ``choices`` restricts strings; ``read_only``
    parameters can be set only at start-up (``--ros-args -p`` or a YAML file). ``default=None`` declares an
    optional parameter of type ``type_`` that stays unset (None) until given a value.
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
    extra: str = field(default="", compare=False)
    type_: type | None = None

    @property
    def kind(self) -> type:
        return self.type_ or type(self.default)

    def descriptor(self) -> ParameterDescriptor:
        constraints = []
        if self.lo is not None or self.hi is not None:
            lo = "-inf" if self.lo is None else f"{self.lo:g}"
            hi = "inf" if self.hi is None else f"{self.hi:g}"
            constraints.append(f"{'(' if self.lo_open else '['}{lo}, {hi}{')' if self.hi_open else ']'}")
        if self.choices:
            constraints.append("one of " + ", ".join(self.choices))
        if self.extra:
            constraints.append(self.extra)
        d = ParameterDescriptor(
            name=self.name,
            description=self.description,
            additional_constraints="; ".join(constraints),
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
        if self.kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f"{self.name} must be a number, got {value!r}"
            value = float(value)
            if not math.isfinite(value):
                return f"{self.name} must be finite, got {value!r}"
        elif self.kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                return f"{self.name} must be an integer, got {value!r}"
        elif not isinstance(value, self.kind):
            return f"{self.name} must be of type {self.kind.__name__}, got {value!r}"
        if self.choices and value not in self.choices:
            return f"{self.name} must be one of {list(self.choices)}, got {value!r}"
        if self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo):
            return f"{self.name} must be {'>' if self.lo_open else '>='} {self.lo:g}, got {value!r}"
        if self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi):
            return f"{self.name} must be {'<' if self.hi_open else '<='} {self.hi:g}, got {value!r}"
        return None


class Params:
    """The validated parameter values of a node, kept in sync with the parameter server.

    ``on_change(name, value)`` may raise ValueError to reject a value that is valid alone but not in context
    (e.g. an unknown preset name built lazily); the reason is returned to the caller and the old value stays.
    """

    def __init__(
        self,
        node: Node,
        specs: Sequence[Param],
        on_change: Callable[[dict[str, Any]], None] | None = None,
    ) -> None:
        self._specs = {p.name: p for p in specs}
        self._on_change = on_change
        self.values: dict[str, Any] = {}
        for p in specs:
            # default None: an optional (dynamically typed) parameter that stays unset until given a value
            default = Parameter.Type.INTEGER_ARRAY if p.kind is list else p.default
            declared = node.declare_parameter(p.name, default, p.descriptor()).value
            reason = p.check(declared)
            if reason:
                raise ValueError(f"invalid start-up parameter: {reason}")
            self.values[p.name] = self._coerce(p, declared)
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
            changes[prm.name] = self._coerce(spec, prm.value)
        if self._on_change is not None and changes:
            try:
                self._on_change({**self.values, **changes})
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        self.values.update(changes)
        return SetParametersResult(successful=True)


# ------------------------------------------------------------------------------------ real-time loop

REALTIME_PARAMS = (
    Param(
        "thread_priority",
        realtime.default_priority(),
        "SCHED_FIFO priority of the process's threads (1-99, as ros2_control's controller_manager); 0 = normal "
        "scheduling. Refused without CAP_SYS_NICE or an rtprio limit: then a warning and normal priority",
        lo=0,
        hi=99,
        read_only=True,
    ),
    Param("cpu_affinity", None, "CPUs the process may run on; empty = any", type_=list, read_only=True),
    Param("lock_memory", False, "lock the process's memory (mlockall) against page faults", read_only=True),
)
"""The real-time parameters of every loop node (plant, controller, reference, relay)."""


class LoopProcess:
    """The real-time state of a loop node's process: the policy applied (:func:`realtime.apply`) and the GC
    pauses since start-up (:class:`realtime.GcWatch`, after :func:`realtime.freeze_heap`).

    Built at the end of a node's ``__init__``, once its start-up work is done: what start-up allocated is frozen
    out of the collections, and the DDS threads rclpy created with the node get the policy with the main thread.
    ``exclude`` are kernel thread ids to leave at normal priority (a disk writer).
    """

    def __init__(self, node: Node, values: dict[str, Any], exclude: Sequence[int] = ()) -> None:
        policy = realtime.Policy(
            priority=values["thread_priority"],
            cpus=tuple(values["cpu_affinity"] or ()),
            lock_memory=values["lock_memory"],
        )
        self.frozen = realtime.freeze_heap()
        self.gc = realtime.GcWatch()
        self.applied = realtime.apply(policy, exclude)
        if self.applied.warning:
            node.get_logger().warning(self.applied.warning)
        a = self.applied
        node.get_logger().info(
            f"{node.get_name()}: {a.scheduling} priority {a.priority} on {a.threads} threads, "
            f"CPUs {a.cpus}, memory {'locked' if a.memory_locked else 'pageable'}"
        )

    def describe(self) -> dict[str, Any]:
        """The applied policy, for ``run_description``."""
        return self.applied.as_dict()

    def stats(self) -> dict[str, Any]:
        """Policy and GC figures, for ``diagnostics``."""
        return {**self.applied.as_dict(), **self.gc.stats()}

    def gc_summary(self) -> str:
        g = self.gc.stats()
        return f"GC {g['gc_collections']:.0f} collections, longest {g['gc_longest_us']:.0f} µs"


def sim_time_by_default(node: Node) -> None:
    """Run ``node`` on sim time (the plant's ``/clock``) unless ``use_sim_time`` was given on the command line or
    in a params file: a simulator's nodes are expected on sim time (gazebo_ros)."""
    if "use_sim_time" not in node._parameter_overrides:  # what --ros-args / --params-file set for this node
        node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])


# --------------------------------------------------------------------------------------- spin and main


class Listened:
    """Whether ``publisher`` has matched subscribers (:attr:`value`), re-checked at 20 Hz on the steady clock: a
    1 kHz stream nobody reads is not serialized. :meth:`refresh` checks at once (at a start gate)."""

    def __init__(self, node: Node, publisher: Any, period: float = 0.05) -> None:
        self._publisher = publisher
        self.value = True
        node.create_timer(period, self.refresh, clock=RclpyClock(clock_type=ClockType.STEADY_TIME))

    def refresh(self) -> None:
        self.value = self._publisher.get_subscription_count() > 0


def make_executor(context: rclpy.context.Context | None = None) -> rclpy.executors.Executor:
    """rclpy's EventsExecutor where it exists (it holds 1 kHz across processes on 2 cores), else the default."""
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)


class StopFlag:
    """Set by SIGINT/SIGTERM (or by the node itself); the spin loop polls it and returns."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.signal: int | None = None

    def set(self, signum: int | None = None) -> None:
        self.signal = signum if self.signal is None else self.signal
        self._event.set()

    def is_set(self) -> bool:
        return self._event.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        return self._event.wait(timeout)


def spin_until_stopped(node: Node, stop: StopFlag, executor: rclpy.executors.Executor | None = None) -> None:
    """Spin ``node`` until ``stop`` is set or the context shuts down.

    EventsExecutor's ``spin()`` never returns after shutdown, so this spins until a future completes, which a
    20 Hz steady timer does once ``stop`` is set or the context is down; the timer also lets Python run the
    signal handlers. One ``spin_until_future_complete`` costs less CPU per event than a ``spin_once`` loop
    (measured ≈ 15-20 % per received message, ``benchmarks/loop.py``).
    """
    from rclpy.task import Future

    executor = executor or make_executor(node.context)
    executor.add_node(node)
    done = Future()

    def check() -> None:
        if (stop.is_set() or not node.context.ok()) and not done.done():
            done.set_result(None)

    timer = node.create_timer(0.05, check, clock=RclpyClock(clock_type=ClockType.STEADY_TIME))
    try:
        while not stop.is_set() and node.context.ok():
            executor.spin_until_future_complete(done, timeout_sec=1.0)
    finally:
        node.destroy_timer(timer)
        executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)


def run_node(factory: Callable[[StopFlag], Node], args: list[str] | None = None) -> int:
    """main() of a node executable: init rclpy with ROS arguments, spin until Ctrl-C/SIGTERM, clean shutdown.

    ``args`` are the command-line arguments after the program name (as ``python -m ballscrew_ros <cmd>`` passes
    them); with None, ``sys.argv`` is used as ``ros2 run`` passes it.
    """
    import sys

    argv = list(sys.argv if args is None else ["ballscrew_ros", *args])
    rclpy.init(args=argv, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = StopFlag()
    signals = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.signal(s, lambda signum, _frame: stop.set(signum)) for s in signals}
    node = None
    try:
        node = factory(stop)
        spin_until_stopped(node, stop)
        return int(getattr(node, "exit_code", 0))
    except (ValueError, rclpy.exceptions.ParameterException) as exc:  # bad start-up parameters: a clear message
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        for s, handler in previous.items():
            signal.signal(s, handler)
        if rclpy.ok():
            rclpy.shutdown()
