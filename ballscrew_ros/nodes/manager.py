"""``manager`` node: drives the lifecycle of a graph's loop nodes (:mod:`ballscrew_ros.nodes.lifecycle`), as nav2's
lifecycle_manager does.

``node_names`` (fully qualified, comma-separated, in activation order; a graph's :meth:`~ballscrew_ros.graph.spec.
GraphSpec.processes` lists the plant last): waits for each node's lifecycle services, configures them all, then
activates them one by one, and spins until stopped. A transition that fails, or a node whose services do not
appear within ``timeout``, is logged with the node's name and ends the process with exit code 1 (a supervisor then
stops the graph). ``ros2 lifecycle get /plant`` shows each node's state at any time.
"""

from __future__ import annotations

import threading

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.node import Node

from ballscrew_ros.nodes.parameters import Param, Params
from ballscrew_ros.nodes.spin import StopFlag, run_node

PARAMS = (
    Param("node_names", "", "the managed nodes (/ns/name), comma-separated, in activation order", read_only=True),
    Param("timeout", 60.0, "how long to wait for a node's lifecycle services and for each transition (s)",
          lo=0.0, hi=3600.0, lo_open=True, read_only=True),
)  # fmt: skip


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
        self.worker = threading.Thread(target=self._bring_up, name="lifecycle", daemon=True)
        self.worker.start()

    def _fail(self, message: str) -> None:
        self.get_logger().error(f"manager: {message}")
        self.exit_code = 1
        self.stop.set()

    def _bring_up(self) -> None:
        timeout = self.p["timeout"]
        for n in self.nodes:
            if not self.change[n].wait_for_service(timeout_sec=timeout):
                return self._fail(f"{n} offers no lifecycle services within {timeout:g} s")
        # configure all at once (each builds its entities and warms up on its own), then activate in order
        for ids, label in (
            ([(n, Transition.TRANSITION_CONFIGURE) for n in self.nodes], "configure"),
            *(([(n, Transition.TRANSITION_ACTIVATE)], "activate") for n in self.nodes),
        ):
            requests = {n: ChangeState.Request(transition=Transition(id=i)) for n, i in ids}
            futures = {n: self.change[n].call_async(request) for n, request in requests.items()}
            for n, future in futures.items():
                done = threading.Event()
                future.add_done_callback(lambda _f, done=done: done.set())
                if self.stop.is_set():
                    return None
                if not done.wait(timeout) or not future.result().success:
                    return self._fail(f"{label} of {n} failed (its log says why)")
        self.get_logger().info(f"manager: {len(self.nodes)} node(s) active: {', '.join(self.nodes)}")
        return None


def main(args: list[str] | None = None) -> int:
    return run_node(ManagerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
