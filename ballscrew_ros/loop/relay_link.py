"""The relay node's two modes, pure Python: the seeded :class:`~ballscrew_ros.loop.impairment.Link` answering a
lockstep plant, and the wall-clock delay line of a realtime one (:class:`~ballscrew_ros.loop.impairment.
DelayQueue` per impaired path, published by a dedicated thread).

Lockstep (:class:`LockstepRelay`): the relay answers every plant sample k itself with the torque the link says
the plant holds over [t_k, t_{k+1}); it forwards state k to the controller only if the link delivers it in
order, and then waits for the controller's answer before answering the plant. A repeated state (the plant's
resend) repeats what was done; a state 0 after later ones (the plant restarted) starts a new link run.

Realtime (:class:`DelayLineRelay`): each message on an impaired path is lost or due at its arrival + its drawn
latency; the thread sleeps to the earliest due time (``perf_counter_ns``) and publishes what is due in due order
(ties in arrival order); the unimpaired direction is forwarded at once from the caller.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any

from ballscrew_ros.loop import timing
from ballscrew_ros.loop.health import verdict
from ballscrew_ros.loop.impairment import LOST, DelayQueue, Impairment, Link

PATHS = ("states", "commands")
"""The relay's paths: plant → controller (``state`` impairment), controller → plant (``command``)."""
RELAY_WARN = ("states_stale", "commands_stale", "timeouts", "states_reordered", "commands_reordered")
"""Counts that put the relay in WARN when they rose (losses are the impairment asked for, not a fault)."""


def relay_level(counts: dict[str, Any], before: dict[str, int]) -> tuple[int, str]:
    """The relay's (level, message): WARN while stale / watchdog / reordered counts of either mode rose since
    ``before`` (updated), else OK."""
    present = tuple(key for key in RELAY_WARN if key in counts)
    return verdict(counts, before, present, ())


def impairment_from_params(values: dict[str, Any]) -> Impairment:
    """The :class:`Impairment` the relay's parameters describe (ValueError with the reason)."""
    return Impairment.symmetric(
        values["delay_ms"] * 1e-3,
        values["jitter_ms"] * 1e-3,
        values["loss"],
        values["seed"],
        values["command_timeout"] or None,
        paths=values["paths"],
    )


class LockstepRelay:
    """The lockstep relay of one link: :meth:`state` for each plant state, :meth:`command` for each controller
    answer. ``to_controller(msg)`` forwards a state, ``to_plant(k, torque)`` answers sample k; ``warn(kind,
    message)`` (kinds ``mode``, ``order``) and ``info(message)`` report."""

    def __init__(
        self,
        impairment: Impairment,
        period_ns: int,
        to_controller: Callable[[Any], None],
        to_plant: Callable[[int, float], None],
        warn: Callable[[str, str], None],
        info: Callable[[str], None],
    ) -> None:
        self.link = Link(impairment, period_ns)
        self.to_controller, self.to_plant, self.warn, self.info = to_controller, to_plant, warn, info
        self.k = -1  # last plant sample handled
        self.waiting: Any = None  # state forwarded to the controller, answer pending
        self.last_reply: tuple[int, float] | None = None

    def state(self, k: int, msg: Any) -> None:
        """Plant state ``msg`` of sample ``k``."""
        if k == self.k:  # a lockstep resend: repeat what we did
            if self.waiting is not None:
                self.to_controller(self.waiting)
            elif self.last_reply is not None:
                self.to_plant(*self.last_reply)
            return
        if self.waiting is not None and k == self.k + 1:  # a lockstep plant waits for our answer: never happens
            self.warn("mode", f"relay: plant sample {k} before sample {self.k} was answered: is the plant in "
                      "realtime mode? then start the relay with mode:=realtime")  # fmt: skip
        if k == 0 and self.k > 0:
            self.info("relay: plant restarted at t = 0, new link run")
            self.link.reset()
        elif k != self.k + 1:
            self.warn("order", f"relay: plant sample {k} after {self.k}; ignored")
            return
        self.k = k
        if self.link.state_answered(k):
            self.waiting = msg
            self.to_controller(msg)
        else:
            self._reply(k)

    def command(self, k: int, u: float) -> None:
        """The controller's torque ``u`` for sample ``k`` (a duplicate answer to an earlier sample is ignored)."""
        if self.waiting is None or k != self.k:
            return
        self.waiting = None
        self.link.send_command(k, u if math.isfinite(u) else math.nan)
        self._reply(k)

    def _reply(self, k: int) -> None:
        self.last_reply = (k, self.link.hold(k))
        self.to_plant(*self.last_reply)

    def counts(self) -> dict[str, Any]:
        return dict(self.link.counts)


class DelayLineRelay:
    """The realtime relay: per path of :data:`PATHS` a :class:`DelayQueue` (None: unimpaired, forwarded at
    once) and its output ``outputs[path](msg)``; :meth:`start` the thread, :meth:`offer` from the executor."""

    def __init__(
        self, impairment: Impairment, paths: str, reorder: str, outputs: dict[str, Callable[[Any], None]]
    ) -> None:
        imp = impairment
        self.queues: dict[str, DelayQueue | None] = {
            "states": DelayQueue(imp.state, imp.seed, 0, reorder) if paths in ("state", "both") else None,
            "commands": DelayQueue(imp.command, imp.seed, 1, reorder) if paths in ("command", "both") else None,
        }
        self.outputs = outputs
        self.forwarded = dict.fromkeys(PATHS, 0)  # unimpaired path: messages forwarded at once
        self.lateness = timing.Durations()  # wake-up past the due time
        self._cv = threading.Condition()
        self._closing = False
        self.thread: threading.Thread | None = None

    def start(self, fail: Callable[[Exception], None]) -> None:
        """Start the delay-line thread; ``fail(exc)`` if it dies."""
        self.thread = threading.Thread(target=self._run, args=(fail,), name="relay-delay-line", daemon=True)
        self.thread.start()

    def offer(self, path: str, recv: int, k: int, msg: Any) -> None:
        """Executor side: forward an unimpaired message at once, or enqueue it (never blocks on the delay)."""
        queue = self.queues[path]
        if queue is None:
            self.forwarded[path] += 1
            self.outputs[path](msg)
            return
        with self._cv:
            due = queue.offer(recv, k, msg)
            if due != LOST and due == self._next_due():  # the new head: the thread may sleep past it
                self._cv.notify()

    def _next_due(self) -> int | None:
        dues = [d for q in self.queues.values() if q is not None and (d := q.next_due()) is not None]
        return min(dues) if dues else None

    def _run(self, fail: Callable[[Exception], None]) -> None:
        try:
            self._loop()
        except Exception as exc:  # a dead delay line must not leave a silent, healthy-looking node
            fail(exc)

    def _loop(self) -> None:
        """Sleep to the earliest deadline (perf_counter_ns), publish what is due, in due order."""
        paths = [p for p, q in self.queues.items() if q is not None]
        while True:
            with self._cv:
                while True:
                    if self._closing:
                        return
                    now = time.perf_counter_ns()
                    due = self._next_due()
                    if due is not None and due <= now:
                        break
                    self._cv.wait(0.1 if due is None else (due - now) * 1e-9)
                batch = [(d, p, item) for p in paths for d, item in self.queues[p].pop_due(now)]
                batch.sort(key=lambda entry: entry[0])  # stable: arrival order within a path on equal due times
                for d, _, _ in batch:
                    self.lateness.add(now - d)
            for _, path, msg in batch:
                self.outputs[path](msg)

    def counts(self) -> dict[str, Any]:
        """Per path sent / delivered / lost / reordered / in_flight, and the publish lateness (µs)."""
        out: dict[str, Any] = {}
        with self._cv:
            for path, queue in self.queues.items():
                if queue is None:
                    n = self.forwarded[path]
                    counts = {"sent": n, "delivered": n, "lost": 0, "reordered": 0, "in_flight": 0}
                else:
                    counts = {**queue.counts, "in_flight": queue.in_flight}
                out.update({f"{path}_{key}": value for key, value in counts.items()})
            if len(self.lateness):
                out.update({f"lateness_us_{k}": round(v, 1) for k, v in self.lateness.percentiles_us().items()})
        return out

    def close(self) -> None:
        """Stop the thread (messages still in flight are not published)."""
        if self.thread is not None:
            with self._cv:
                self._closing = True
                self._cv.notify()
            self.thread.join(timeout=2.0)
