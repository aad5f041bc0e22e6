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

A *session* (``runs``: a JSON file of the runs after the first, each ``{"/ns/node": {"parameter": value}}``) runs
many runs through the same processes, as a simulator is reset between episodes: the plants run with
``on_finish:=deactivate``; once every plant is inactive the controllers and references are deactivated (so
everything sent is acknowledged), the ``recorders`` split their bags (``-o`` names one per run), the parameters
are set, every loop node is reset (``~/reset``: the state of a new process) and activated again, plants last. A
run after a reset equals a fresh graph's run bit for bit. After the last run the manager exits with 0.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from typing import Any

from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from std_srvs.srv import Trigger

from ballscrew_ros.nodes.parameters import Param, Params
from ballscrew_ros.nodes.spin import StopFlag, run_node

PARAMS = (
    Param("node_names", "", "the managed nodes (/ns/name), comma-separated, in activation order", read_only=True),
    Param("timeout", 60.0, "how long to wait for a node's lifecycle services and for each transition (s)",
          lo=0.0, hi=3600.0, lo_open=True, read_only=True),
    Param("runs", "", "a session: JSON file of the runs after the first ([{\"/ns/node\": {parameter: value}}]); "
          "the manager exits 0 after the last", read_only=True),
    Param("recorders", "", "the session's recorders (/ns/name), comma-separated: ~/split between runs",
          read_only=True),
)  # fmt: skip

ANSWER_WAIT = 2.0  # s: while an answer is not back, the node's state is asked this often
#: transition → (start state, goal state, the states it passes through meanwhile)
STEPS = {
    Transition.TRANSITION_CONFIGURE: (State.PRIMARY_STATE_UNCONFIGURED, State.PRIMARY_STATE_INACTIVE,
                                      State.TRANSITION_STATE_CONFIGURING),
    Transition.TRANSITION_ACTIVATE: (State.PRIMARY_STATE_INACTIVE, State.PRIMARY_STATE_ACTIVE,
                                     State.TRANSITION_STATE_ACTIVATING),
    Transition.TRANSITION_DEACTIVATE: (State.PRIMARY_STATE_ACTIVE, State.PRIMARY_STATE_INACTIVE,
                                       State.TRANSITION_STATE_DEACTIVATING),
}  # fmt: skip
POLL = 0.02  # s between two looks at a session's plants, waiting for their runs to end


def role(name: str) -> str:
    """The executable of a graph's node from its name (``/x/plant`` → ``plant``)."""
    return name.rstrip("/").rsplit("/", 1)[-1]


def read_runs(path: str) -> list[dict[str, dict[str, Any]]]:
    """The runs of a session file (ValueError with the reason if it is not a JSON list of node → parameters)."""
    import json

    try:
        runs = json.loads(open(path, encoding="utf-8").read())  # noqa: SIM115 - read at once
    except (OSError, ValueError) as exc:
        raise ValueError(f"runs {path}: {exc}") from None
    if not (isinstance(runs, list) and all(isinstance(r, dict) and all(isinstance(v, dict) for v in r.values())
                                           for r in runs)):  # fmt: skip
        raise ValueError(f"runs {path}: expected a JSON list of {{node: {{parameter: value}}}}")
    return runs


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
        self.plants = [n for n in self.nodes if role(n) == "plant"]  # they start a run: activated last
        self.others = [n for n in self.nodes if role(n) != "plant"]
        self.session = bool(self.p["runs"])  # a session, if only of one run: the manager ends with it
        self.runs = read_runs(self.p["runs"]) if self.session else []
        self.recorders = names(self.p["recorders"])
        unknown = {n for run in self.runs for n in run} - set(self.nodes)
        if unknown:
            raise ValueError(f"runs {self.p['runs']}: nodes not managed here: {sorted(unknown)}")
        if self.runs and any(role(n) == "relay" for n in self.nodes):
            raise ValueError("a session (runs) has no relay: its impairments cannot be reset")
        self.change = {n: self.create_client(ChangeState, f"{n}/change_state") for n in self.nodes}
        self.get = {n: self.create_client(GetState, f"{n}/get_state") for n in self.nodes}
        self.set_params = {n: self.create_client(SetParameters, f"{n}/set_parameters") for n in self.nodes}
        self.reset = {n: self.create_client(Trigger, f"{n}/reset") for n in self.nodes}
        self.split = {n: self.create_client(Trigger, f"{n}/split") for n in self.recorders}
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

    def _batch(self, nodes: list[str], label: str, timeout: float) -> str | None:
        """``nodes`` through the transition ``label`` side by side; why not, for the first that failed."""
        transition = getattr(Transition, f"TRANSITION_{label.upper()}")
        deadline = time.monotonic() + timeout
        with ThreadPoolExecutor(max(len(nodes), 1)) as pool:
            results = dict(zip(nodes, pool.map(partial(self._transition, transition=transition, deadline=deadline),
                                               nodes), strict=True))  # fmt: skip
        if self.stop.is_set():
            return "stopped"
        return next((f"{label} of {n}: {results[n]}" for n in nodes if results[n] is not None), None)

    def _calls(self, calls: list[tuple[str, Any, Any]], timeout: float) -> str | None:
        """The service calls ``(node, client, request)`` side by side; why not, for the first that failed."""

        def one(call: tuple[str, Any, Any]) -> str | None:
            node, client, request = call
            got = self._answer(client, request, timeout)
            if got is None:
                return f"{client.srv_name}: no answer in time"
            results = getattr(got, "results", None)
            if results is not None:  # SetParameters
                bad = [r.reason for r in results if not r.successful]
                return f"{node}: {'; '.join(bad)}" if bad else None
            return None if got.success else f"{client.srv_name}: {got.message}"

        with ThreadPoolExecutor(max(len(calls), 1)) as pool:
            return next((why for why in pool.map(one, calls) if why is not None), None)

    def _finished(self, plants: list[str]) -> str | None:
        """Wait until every plant of ``plants`` is inactive (its run done: ``on_finish:=deactivate``)."""
        waiting = list(plants)
        while waiting and not self.stop.is_set():
            got = self._answer(self.get[waiting[0]], GetState.Request(), ANSWER_WAIT)
            state = None if got is None else got.current_state.id
            if state == State.PRIMARY_STATE_INACTIVE:
                waiting.pop(0)
            elif state not in (None, State.PRIMARY_STATE_ACTIVE, State.TRANSITION_STATE_DEACTIVATING):
                return f"{waiting[0]} went to {got.current_state.label} (its log says why)"
            else:
                time.sleep(POLL)
        return "stopped" if self.stop.is_set() else None

    def _next_run(self, run: dict[str, dict[str, Any]], timeout: float) -> str | None:
        """Between two runs of a session: split the bags, set ``run``'s parameters, reset, activate."""
        from rclpy.parameter import Parameter

        params = [
            (
                n,
                self.set_params[n],
                SetParameters.Request(
                    parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
                ),
            )
            for n, values in run.items()
        ]
        steps = (
            lambda: self._calls([(n, self.split[n], Trigger.Request()) for n in self.recorders], timeout),
            lambda: self._calls(params, timeout),
            lambda: self._calls([(n, self.reset[n], Trigger.Request()) for n in self.nodes], timeout),
            lambda: self._batch(self.others, "activate", timeout),
            lambda: self._batch(self.plants, "activate", timeout),
        )  # fmt: skip
        return next((why for step in steps if (why := step()) is not None), None)

    def _session(self, timeout: float) -> str | None:
        """The runs after the first, then the end of the last (every plant inactive, every node deactivated)."""
        services = [(n, c[n]) for n in self.nodes for c in (self.set_params, self.reset)] if self.runs else []
        services += [(n, self.split[n]) for n in self.recorders if self.runs]  # ~/reset: once configured
        for n, client in services:
            if not client.wait_for_service(timeout_sec=timeout):
                return f"{n} offers no {client.srv_name} within {timeout:g} s"
        for i, run in enumerate([*self.runs, None], 2):
            why = self._finished(self.plants) or self._batch(self.others, "deactivate", timeout)
            if why is None and run is not None:
                why = self._next_run(run, timeout)
            if why is not None:
                return f"run {i - 1 if run is None else i}: {why}"
        return None

    def _bring_up(self) -> None:
        timeout = self.p["timeout"]
        for n in self.nodes:
            if not all(c[n].wait_for_service(timeout_sec=timeout) for c in (self.change, self.get)):
                return self._fail(f"{n} offers no lifecycle services within {timeout:g} s")
        # configure all at once (each builds its entities and warms up on its own), then activate in order
        for batch, label in ((self.nodes, "configure"), *(([n], "activate") for n in self.nodes)):
            why = self._batch(batch, label, timeout)
            if why == "stopped":
                return None
            if why is not None:
                return self._fail(why)
        self.get_logger().info(f"manager: {len(self.nodes)} node(s) active: {', '.join(self.nodes)}")
        if not self.session:
            return None
        why = self._session(timeout)
        if why == "stopped":
            return None
        if why is not None:
            return self._fail(why)
        self.get_logger().info(f"manager: session of {len(self.runs) + 1} runs done")
        self.stop.set()
        return None


def main(args: list[str] | None = None) -> int:
    return run_node(ManagerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
