"""The managed life of the loop nodes (plant, controller, reference, relay): ROS 2 lifecycle states, as
rclpy.lifecycle and ros2_control's hardware components have them.

- *unconfigured*: the parameters are declared and validated (bad ones end the process with exit code 2);
- ``configure``: the node creates its publishers, subscriptions, timers and services, applies its real-time
  policy and publishes its ``run_description``;
- ``activate``: the node *arms*: it starts streaming as soon as the graph's own listeners of its streams are
  matched (its ``wait_for_*`` gates, derived from the graph by :meth:`~ballscrew_ros.graph.spec.GraphSpec.gated`),
  so no sample is sent before its readers are there; a subscriber from outside the graph (``ros2 topic echo``, a
  viewer, a second recorder) never starts anything;
- ``deactivate``: the node stops streaming (the plant pauses its simulated time; ``activate`` resumes it), once
  every reliable reader has acknowledged what it sent;
- ``~/reset`` (std_srvs/Trigger, while configured): a fresh run from the current parameters, as a new process
  would start it (the plant, while active, restarts its run instead); the parameters marked per-run (a run's
  initial state and length) can be set only while the node is not active. A session of runs through one graph —
  deactivate, set parameters, reset, activate — is what the ``manager``'s ``runs`` does;
- ``cleanup``: every entity made by ``configure`` is destroyed and the node's state starts afresh;
- ``shutdown``: the process exits.

``autostart`` (default true, for a lone ``ros2 run``) makes the node configure and activate itself once it
spins. A graph started by bringup, by the report or by the launch file sets ``autostart:=false`` and its
``manager`` (:mod:`ballscrew_ros.nodes.manager`) drives the transitions over the lifecycle services
(``~/change_state``, ``~/get_state``), as nav2's lifecycle_manager does; ``ros2 lifecycle set /plant activate``
works the same way.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rclpy.lifecycle import Node as LifecycleNode
from std_srvs.srv import Trigger

from ballscrew_ros.nodes.common import sim_time_by_default
from ballscrew_ros.nodes.parameters import Param, Params
from ballscrew_ros.nodes.spin import StopFlag

AUTOSTART = Param(
    "autostart",
    True,
    "configure and activate at start-up; false: stay unconfigured until a lifecycle manager (the manager "
    "executable, ros2 lifecycle set) drives the transitions",
    read_only=True,
)
ARM_PERIOD = 0.01
"""How often (s, steady clock) an armed node checks whether its listeners are matched."""
SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE
_KINDS = ("publisher", "subscription", "timer", "service", "client")


class LoopNode(LifecycleNode):
    """A managed node of the graph: the ``stop`` flag of its spin loop, its ``exit_code``, its validated
    parameters ``p`` (plus :data:`AUTOSTART`); on sim time (the plant's ``/clock``) unless ``sim_time`` is False
    (the plant) or told otherwise.

    Subclasses build their pure state in ``__init__`` and :meth:`cleanup`, and fill in :meth:`configure` (the
    ROS entities), :meth:`activate`, :meth:`deactivate` and :meth:`finish` (the process ends).
    """

    BUILT_IN_PARAMS: tuple[Param, ...] = (AUTOSTART,)
    """Declared by every lifecycle node beside its own table (a node's ``--help`` lists them too)."""

    def __init__(
        self,
        name: str,
        stop: StopFlag,
        params: Sequence[Param],
        on_change: Callable[[dict[str, Any]], None] | None = None,
        sim_time: bool = True,
    ) -> None:
        super().__init__(name)
        if sim_time:
            sim_time_by_default(self)
        self.stop, self.exit_code = stop, 0
        self.p = Params(self, (*params, *self.BUILT_IN_PARAMS), on_change=on_change, active=lambda: self.active)
        self.configured = self.active = False
        self._made: list[tuple[str, Any]] = []  # what configure() created, destroyed by cleanup
        self._steady = RclpyClock(clock_type=ClockType.STEADY_TIME)
        self._arming: Any = None  # the timer of arm(), until its condition holds
        self._autostart = self.create_timer(0.001, self._start_by_itself, clock=self._steady) if (
            self.p["autostart"]
        ) else None  # fmt: skip

    # ------------------------------------------------------------------------------------- the hooks
    def configure(self) -> None:
        """Create the publishers, subscriptions, timers and services; apply the real-time policy."""

    def activate(self) -> None:
        """Arm: start streaming once the graph's listeners are matched (or resume)."""

    def deactivate(self) -> None:
        """Stop streaming (pause)."""

    def cleanup(self) -> None:
        """Start the node's own state afresh (ValueError: refused, the node stays configured); its entities are
        destroyed next."""

    def finish(self) -> None:
        """The process ends (configured nodes only): final diagnostics and summary."""

    def reset_run(self) -> str:
        """``~/reset``: start a fresh run from the current parameters, as a new process would; what was done (a
        ValueError says why not)."""
        raise ValueError(f"{self.get_name()} has no ~/reset")

    # ------------------------------------------------------------------------------------ transitions
    def _start_by_itself(self) -> None:
        self.destroy_timer(self._autostart)
        for step in (self.trigger_configure, self.trigger_activate):
            if step() != SUCCESS:
                self.exit_code = self.exit_code or 1
                self.stop.set()
                return

    def _entities(self) -> set[tuple[str, int]]:
        return {(kind, id(e)) for kind in _KINDS for e in getattr(self, f"{kind}s")}

    def _transition(self, name: str, action: Callable[[], None]) -> TransitionCallbackReturn:
        try:
            action()
        except Exception as exc:  # a transition that fails says why, and the node stays in its state
            self.get_logger().error(f"{name} failed: {exc}")
            return FAILURE
        self.get_logger().info(f"{self.get_name()}: {name}d")
        return SUCCESS

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        before = self._entities()

        def configure() -> None:
            if self._made:  # a configure that failed half-way: undo it first
                self._destroy_made()
            try:
                self.configure()
                if type(self).reset_run is not LoopNode.reset_run:
                    self.create_service(Trigger, "~/reset", self._serve_reset)
            finally:  # what configure made, if it failed half-way too
                self._made = [(k, e) for k in _KINDS for e in getattr(self, f"{k}s") if (k, id(e)) not in before]
            self.configured = True

        return self._transition("configure", configure)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        def activate() -> None:
            self.activate()
            self.active = True

        return self._transition("activate", activate)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        def deactivate() -> None:
            self.deactivate()
            self.active = False

        return self._transition("deactivate", deactivate)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        def cleanup() -> None:
            self.cleanup()  # first: a node may refuse (ValueError), and then keeps its entities
            self._destroy_made()
            self.configured = False

        return self._transition("cleanup", cleanup)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.stop.set()  # the spin loop returns, and run_node calls close()
        return SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.exit_code = self.exit_code or 1
        self.stop.set()
        return SUCCESS

    def _serve_reset(self, _request: Any, response: Any) -> Any:
        try:
            response.message = self.reset_run()
            response.success = True
        except ValueError as exc:
            response.success, response.message = False, f"reset refused: {exc}"
        self.get_logger().info(f"{self.get_name()}: {response.message}")
        return response

    def _destroy_made(self) -> None:
        for kind, entity in reversed(self._made):
            getattr(self, f"destroy_{kind}")(entity)
        self._made = []

    def arm(self, ready: Callable[[], bool], armed: Callable[[], None]) -> None:
        """Call ``armed`` once ``ready()`` holds, checked now and every :data:`ARM_PERIOD` until it does or
        :meth:`disarm` is called: how :meth:`activate` starts streaming only when the graph's listeners of the
        node's streams are matched (its ``wait_for_*`` gates)."""
        self.disarm()

        def check() -> None:
            if self._arming is not None and ready():
                self.disarm()
                armed()

        self._arming = self.create_timer(ARM_PERIOD, check, clock=self._steady)
        check()

    def disarm(self) -> None:
        """Stop waiting for :meth:`arm`'s condition (deactivated before it held)."""
        if self._arming is not None:
            self.destroy_timer(self._arming)
            self._arming = None

    def drop(self, *entities: Any) -> None:
        """Destroy each timer or subscription given (None: nothing), as deactivate drops what activate made."""
        from rclpy.timer import Timer

        for entity in entities:
            if entity is not None:
                (self.destroy_timer if isinstance(entity, Timer) else self.destroy_subscription)(entity)

    def close(self) -> None:
        """Called by :func:`~ballscrew_ros.nodes.spin.run_node` at exit: :meth:`finish` if configured."""
        if self.configured:
            self.finish()
