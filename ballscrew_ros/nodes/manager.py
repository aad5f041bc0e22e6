"""``manager`` node: drives the lifecycle of a graph's loop nodes (:mod:`ballscrew_ros.nodes.lifecycle`), as nav2's
lifecycle_manager does.

``node_names`` (fully qualified, comma-separated, in activation order; a graph's :meth:`~ballscrew_ros.graph.spec.
GraphSpec.processes` lists the plant last): waits for each node's lifecycle services, configures them all, then
activates them one by one, and spins until stopped. A transition that fails, or a node whose services do not
appear within ``timeout``, is logged with the node's name and ends the process with exit code 1 (a supervisor then
stops the graph). ``ros2 lifecycle get /plant`` shows each node's state at any time.

A service answer can be lost (a reply written before the client's reply reader is matched is dropped), so while
a transition's answer has not come, the node's ``~/get_state`` is asked every ``ANSWER_WAIT``: in the goal state
it is done, in the start state or on its way the answer is awaited further (up to ``timeout``), anywhere else it
failed. A request is never sent twice (module :meth:`ManagerNode._transition`).
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from typing import Any

from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.node import Node

from ballscrew_ros.nodes.parameters import Param, Params
from ballscrew_ros.nodes.spin import StopFlag, run_node

PARAMS = (
    Param("node_names", "", "the managed nodes (/ns/name), comma-separated, in activation order", read_only=True),
    Param("timeout", 60.0, "how long to wait for a node's lifecycle services and for each transition (s)",
          lo=0.0, hi=3600.0, lo_open=True, read_only=True),
)  # fmt: skip

ANSWER_WAIT = 2.0  # s: while an answer is not back, the node's state is asked this often
#: transition → (start state, goal state, the states it passes through meanwhile)
STEPS = {
    Transition.TRANSITION_CONFIGURE: (State.PRIMARY_STATE_UNCONFIGURED, State.PRIMARY_STATE_INACTIVE,
                                      State.TRANSITION_STATE_CONFIGURING),
    Transition.TRANSITION_ACTIVATE: (State.PRIMARY_STATE_INACTIVE, State.PRIMARY_STATE_ACTIVE,
                                     State.TRANSITION_STATE_ACTIVATING),
}  # fmt: skip


def names(value: str) -> list[str]:
    """The node names of a comma-separated ``node_names`` value (ValueError if one is not fully qualified)."""
    out = [n.strip() for n in value.split(",") if n.strip()]
    bad = [n for n in out if not n.startswith("/")]
    if bad:
        raise ValueError(f"node_names must be fully qualified (/ns/name), got {bad}")
    return out


class ManagerNode(Node):
    """Configures, then activates, the nodes of ``node_names`` from a worker thread (the executor serves the
    service responses meanwhile)."""

    def __init__(self, stop: StopFlag) -> None:
        super().__init__("manager")
        self.stop, self.exit_code = stop, 0
        self.p = Params(self, PARAMS)
        self.nodes = names(self.p["node_names"])
        self.change = {n: self.create_client(ChangeState, f"{n}/change_state") for n in self.nodes}
        self.get = {n: self.create_client(GetState, f"{n}/get_state") for n in self.nodes}
        self.worker = threading.Thread(target=self._bring_up, name="lifecycle", daemon=True)
        self.worker.start()

    def _fail(self, message: str) -> None:
        self.get_logger().error(f"manager: {message}")
        self.exit_code = 1
        self.stop.set()

    def _answer(self, client: Any, request: Any, wait: float) -> Any | None:
        """``client``'s answer to ``request`` within ``wait`` seconds, or None."""
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if done.wait(wait):
            return future.result()
        client.remove_pending_request(future)
        return None

    def _transition(self, node: str, transition: int, deadline: float) -> str | None:
        """Take ``node`` through ``transition``: None once its answer says so, or — the answer lost — its
        ``~/get_state`` shows the goal state; else why not. Sent once: a copy reaching a node that has moved on is
        an invalid transition, which rclpy's lifecycle node raises on (ending the node)."""
        start, goal, passing = STEPS[transition]
        done = threading.Event()
        client = self.change[node]
        future = client.call_async(ChangeState.Request(transition=Transition(id=transition)))
        future.add_done_callback(lambda _f: done.set())
        try:
            while not self.stop.is_set():
                left = deadline - time.monotonic()
                if left <= 0.0:
                    return "no answer in time"
                if done.wait(min(ANSWER_WAIT, left)):
                    return None if future.result().success else "refused (its log says why)"
                got = self._answer(self.get[node], GetState.Request(), ANSWER_WAIT)
                state = None if got is None else got.current_state.id
                if state == goal:
                    return None  # done; its answer was lost
                if state not in (start, passing, None):
                    return f"failed: it went to {got.current_state.label} (its log says why)"
            return "stopped"
        finally:
            if not future.done():
                client.remove_pending_request(future)

    def _bring_up(self) -> None:
        timeout = self.p["timeout"]
        for n in self.nodes:
            if not all(c[n].wait_for_service(timeout_sec=timeout) for c in (self.change, self.get)):
                return self._fail(f"{n} offers no lifecycle services within {timeout:g} s")
        # configure all at once (each builds its entities and warms up on its own), then activate in order
        for batch, label in (
            (self.nodes, "configure"),
            *(([n], "activate") for n in self.nodes),
        ):
            transition = getattr(Transition, f"TRANSITION_{label.upper()}")
            deadline = time.monotonic() + timeout
            with ThreadPoolExecutor(len(batch)) as pool:  # the configures run side by side
                results = dict(zip(batch, pool.map(partial(self._transition, transition=transition,
                                                           deadline=deadline), batch), strict=True))  # fmt: skip
            if self.stop.is_set():
                return None
            for n in batch:
                if results[n] is not None:
                    return self._fail(f"{label} of {n}: {results[n]}")
        self.get_logger().info(f"manager: {len(self.nodes)} node(s) active: {', '.join(self.nodes)}")
        return None


def main(args: list[str] | None = None) -> int:
    return run_node(ManagerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
