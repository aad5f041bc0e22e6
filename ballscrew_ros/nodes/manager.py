"""``manager`` node: drives the lifecycle of a graph's loop nodes (:mod:`ballscrew_ros.nodes.lifecycle`), as nav2's
lifecycle_manager does.

``node_names`` (fully qualified, comma-separated, in activation order; a graph's :meth:`~ballscrew_ros.graph.spec.
GraphSpec.processes` lists the plant last): waits for each node's lifecycle services, configures them all, then
activates them one by one, and spins until stopped. A transition that fails, or a node whose services do not
appear within ``timeout``, is logged with the node's name and ends the process with exit code 1 (a supervisor then
stops the graph). ``ros2 lifecycle get /plant`` shows each node's state at any time.

A service answer can be lost (a reply written before the client's reply reader is matched is dropped), so a
transition whose answer has not come within ``ANSWER_WAIT`` is settled by asking the node's ``~/get_state``: in
the goal state it is done, still in the start state the request is sent again, anywhere else it failed.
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

ANSWER_WAIT = 2.0  # s: an answer not back by then is taken as lost and the node's state asked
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

    def _transition(self, node: str, transition: int, deadline: float) -> bool:
        """Take ``node`` through ``transition`` (sent again while its answer is lost and the node has not moved);
        whether it reached the goal state before ``deadline``."""
        start, goal, passing = STEPS[transition]
        request = ChangeState.Request(transition=Transition(id=transition))
        sent = 0
        while not self.stop.is_set() and time.monotonic() < deadline:
            answer = self._answer(self.change[node], request, min(ANSWER_WAIT, deadline - time.monotonic()))
            sent += 1
            if answer is not None and (answer.success or sent == 1):
                return answer.success
            if answer is not None:  # a resent request refused: an earlier copy, slow to start, may have done it
                got = self._answer(self.get[node], GetState.Request(), ANSWER_WAIT)
                return got is not None and got.current_state.id == goal
            while not self.stop.is_set() and time.monotonic() < deadline:
                got = self._answer(self.get[node], GetState.Request(), ANSWER_WAIT)
                state = None if got is None else got.current_state.id
                if state == goal:
                    return True
                if state == start:
                    break  # the request or its answer was lost before the node moved: send it again
                if state not in (passing, None):
                    return False  # it moved elsewhere (errorprocessing, finalized): the transition failed
                time.sleep(0.05)  # still in the transition, or the node busy with it: ask again
        return False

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
                if not results.get(n):
                    return self._fail(f"{label} of {n} failed (its log says why)")
        self.get_logger().info(f"manager: {len(self.nodes)} node(s) active: {', '.join(self.nodes)}")
        return None


def main(args: list[str] | None = None) -> int:
    return run_node(ManagerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
