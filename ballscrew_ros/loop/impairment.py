"""Network impairment between plant and controller: one-way delay, jitter and loss, seeded and reproducible.

Pure Python/numpy (no rclpy): the same :class:`Link` drives the offline closed loop (:func:`impair`, on
``sim.simulate``) and the ``relay`` node, so a lockstep run through the relay makes the same decisions as the
offline run with the same seed.

Model, on the sample grid t_k = k·T (integer nanoseconds, so equal times compare exactly):

* Each message of a path (``state``: joint_states plant → controller; ``command``: torque_command controller →
  plant) is lost with probability ``loss`` (independent draws), else arrives after ``delay + U(0, jitter)``:
  ``delay`` is the minimum one-way latency, ``jitter`` the spread above it.
* The controller answers a state when it arrives, and ignores a state older than one it already answered
  (out-of-order arrival; the controller node does the same). The answer leaves at that arrival time, so a
  command's total latency is state delay + command delay.
* The plant holds, over [t_m, t_{m+1}), the newest command (by stamp) that has arrived by t_m (``hold:=tick``);
  a command older than the one applied is dropped (out-of-order, counted) and never reaches the physics. Before
  the first command arrives, or if ``command_timeout`` (s) passes without a new one, it holds zero torque.

With no impairment (zero delay, jitter and loss) every state is answered and command k is applied over
[t_k, t_{k+1}): exactly the sequence of ``sim.simulate``. Draws are made per path, per sample index, in blocks of
fixed size from ``numpy.random.default_rng([seed, path])``, so they depend only on (seed, path, k) — not on how
or in what order they are queried. The realtime ``relay`` takes the same draws message by message
(:class:`MessageDraws`: the n-th message of a path gets the draw of sample n) and applies them on the wall clock
(:class:`DelayQueue`).
"""

from __future__ import annotations

import dataclasses
import heapq
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ballscrew_ros import bounds
from ballscrew_ros.physics.axis import BallScrewPlant

NS = 1_000_000_000
LOST = -1
"""Arrival time of a lost message."""
_BLOCK = 1024  # draws per refill of a delay line; fixed, so the draws do not depend on the query pattern
LINK_COUNTS = ("states_sent", "states_lost", "states_stale", "commands_sent", "commands_lost", "commands_stale",
               "commands_applied", "timeouts")  # fmt: skip


@dataclass(frozen=True)
class PathImpairment:
    """One direction of the link: minimum one-way ``delay`` (s), ``jitter`` (s, uniform extra delay in
    [0, jitter]) and ``loss`` (probability in [0, 1) that a message never arrives)."""

    delay: float = 0.0
    jitter: float = 0.0
    loss: float = 0.0

    def __post_init__(self) -> None:
        for name in ("delay", "jitter", "loss"):
            value = getattr(self, name)
            bounds.non_negative(name, value)
            object.__setattr__(self, name, float(value))
        if self.delay > 60.0 or self.jitter > 60.0:
            raise ValueError(f"delay and jitter must be <= 60 s, got delay={self.delay}, jitter={self.jitter}")
        if self.loss >= 1.0:
            raise ValueError(f"loss must be < 1 (1 = nothing ever arrives), got {self.loss!r}")

    @property
    def ideal(self) -> bool:
        return self.delay == 0.0 and self.jitter == 0.0 and self.loss == 0.0


@dataclass(frozen=True)
class Impairment:
    """Both directions, the seed of the draws and the plant-side watchdog (``command_timeout`` in s, None =
    hold the last command for ever)."""

    state: PathImpairment = field(default_factory=PathImpairment)
    command: PathImpairment = field(default_factory=PathImpairment)
    seed: int = 0
    command_timeout: float | None = None

    def __post_init__(self) -> None:
        for name in ("state", "command"):
            if not isinstance(getattr(self, name), PathImpairment):
                raise ValueError(f"{name} must be a PathImpairment, got {getattr(self, name)!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        if self.command_timeout is not None:
            t = self.command_timeout
            bounds.positive("command_timeout", t, note=" (or None)")
            object.__setattr__(self, "command_timeout", float(t))

    @classmethod
    def symmetric(cls, delay: float = 0.0, jitter: float = 0.0, loss: float = 0.0, seed: int = 0,
                  command_timeout: float | None = None, paths: str = "both") -> Impairment:  # fmt: skip
        """The same impairment on ``paths`` (``state``, ``command`` or ``both``); the round trip then has
        ``2·delay`` of dead time when both paths are impaired."""
        if paths not in ("state", "command", "both"):
            raise ValueError(f"paths must be 'state', 'command' or 'both', got {paths!r}")
        p = PathImpairment(delay, jitter, loss)
        none = PathImpairment()
        return cls(
            state=p if paths in ("state", "both") else none,
            command=p if paths in ("command", "both") else none,
            seed=seed,
            command_timeout=command_timeout,
        )

    @property
    def ideal(self) -> bool:
        return self.state.ideal and self.command.ideal

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


class _Draws:
    """The random draws of one path, block by block from one generator seeded by (seed, stream)."""

    def __init__(self, path: PathImpairment, seed: int, stream: int) -> None:
        self.path = path
        self._delay_ns, self._jitter_ns = round(path.delay * NS), round(path.jitter * NS)
        self._rng = np.random.default_rng([seed, stream])

    def _block(self) -> tuple[np.ndarray, np.ndarray]:
        """The next :data:`_BLOCK` messages: lost (bool) and extra latency U(0, jitter) (ns, int64)."""
        u = self._rng.random((2, _BLOCK))
        return u[0] < self.path.loss, np.rint(u[1] * self._jitter_ns).astype(np.int64)


class DelayLine(_Draws):
    """Arrival times of the messages of one path: message k, sent at ``send_ns``, arrives at
    ``send_ns + delay + U(0, jitter)`` or is lost. Draws depend only on (seed, path, k)."""

    def __init__(self, path: PathImpairment, seed: int, stream: int) -> None:
        super().__init__(path, seed, stream)
        self._lost = np.zeros(0, dtype=bool)
        self._extra_ns = np.zeros(0, dtype=np.int64)

    def _fill(self, k: int) -> None:
        while k >= len(self._lost):
            lost, extra_ns = self._block()
            self._lost = np.concatenate([self._lost, lost])
            self._extra_ns = np.concatenate([self._extra_ns, extra_ns])

    def lost(self, k: int) -> bool:
        if k < 0:
            raise ValueError(f"message index must be >= 0, got {k}")
        self._fill(k)
        return bool(self._lost[k])

    def latency_ns(self, k: int) -> int:
        """One-way latency of message k (ns), whether or not it is lost."""
        self.lost(k)
        return self._delay_ns + int(self._extra_ns[k])

    def arrival_ns(self, k: int, send_ns: int) -> int:
        """Arrival time (ns) of message k sent at ``send_ns``, or :data:`LOST`."""
        return LOST if self.lost(k) else send_ns + self.latency_ns(k)

    @property
    def max_latency_ns(self) -> int:
        return self._delay_ns + self._jitter_ns


class MessageDraws(_Draws):
    """The draws of :class:`DelayLine` taken message by message, in order, in constant memory: :meth:`next`
    gives the one-way latency (ns) of message n = 0, 1, 2, … of the path, or :data:`LOST` — the same values as
    ``DelayLine(path, seed, stream).arrival_ns(n, 0)`` (same generator, same blocks), with only the current
    block kept. The per-message draw of the realtime ``relay``, which runs for as long as the graph does."""

    def __init__(self, path: PathImpairment, seed: int, stream: int) -> None:
        super().__init__(path, seed, stream)
        self._lost: list[bool] = []
        self._extra_ns: list[int] = []
        self._i = _BLOCK
        self.n = 0
        """Messages drawn so far."""

    def next(self) -> int:
        if self._i == _BLOCK:
            lost, extra_ns = self._block()
            self._lost, self._extra_ns = lost.tolist(), extra_ns.tolist()
            self._i = 0
        i = self._i
        self._i += 1
        self.n += 1
        return LOST if self._lost[i] else self._delay_ns + self._extra_ns[i]


class DelayQueue:
    """One impaired path of the realtime relay: :meth:`offer` message n of the path (the n-th offered) received
    at ``recv_ns`` (perf_counter_ns) is lost, or due at ``recv_ns`` + its drawn latency (:class:`MessageDraws`);
    :meth:`pop_due` returns the messages due by ``now_ns`` in due order (ties in arrival order). A message whose
    sample index ``k`` is below that of the newest one delivered was overtaken: counted ``reordered`` and dropped
    (``reorder='drop'``) or delivered all the same (``'deliver'``). A k = 0 after later samples is a plant
    restart, not a reorder. Not thread-safe: the relay holds a lock around it."""

    def __init__(self, path: PathImpairment, seed: int, stream: int, reorder: str = "drop") -> None:
        if reorder not in ("drop", "deliver"):
            raise ValueError(f"reorder must be 'drop' or 'deliver', got {reorder!r}")
        self.draws = MessageDraws(path, seed, stream)
        self.reorder = reorder
        self.heap: list[tuple[int, int, int, Any]] = []  # (due ns, message number, sample k, item)
        self.newest = -1  # sample index of the newest message delivered
        self.counts = dict.fromkeys(("sent", "delivered", "lost", "reordered"), 0)

    def offer(self, recv_ns: int, k: int, item: Any) -> int:
        """Enqueue ``item`` (sample ``k``) received at ``recv_ns``; its due time (ns), or :data:`LOST`."""
        self.counts["sent"] += 1
        latency = self.draws.next()
        if latency == LOST:
            self.counts["lost"] += 1
            return LOST
        due = recv_ns + latency
        heapq.heappush(self.heap, (due, self.draws.n, k, item))  # message numbers are unique: items never compared
        return due

    def next_due(self) -> int | None:
        return self.heap[0][0] if self.heap else None

    def pop_due(self, now_ns: int) -> list[tuple[int, Any]]:
        """(due ns, item) of the messages to publish now, oldest due first."""
        out = []
        while self.heap and self.heap[0][0] <= now_ns:
            due, _, k, item = heapq.heappop(self.heap)
            if k == 0 and self.newest > 0:
                self.newest = -1  # the plant restarted
            if k < self.newest:
                self.counts["reordered"] += 1
                if self.reorder == "drop":
                    continue
            else:
                self.newest = k
            self.counts["delivered"] += 1
            out.append((due, item))
        return out

    @property
    def in_flight(self) -> int:
        return len(self.heap)


class Link:
    """The impaired network between plant and controller of one run, sample period ``period_ns``.

    Controller side: :meth:`state_answered` (is state k answered by the controller?) then
    :meth:`send_command` for each answered state. Plant side: :meth:`hold` (the torque over [t_m, t_{m+1})).
    Call them for k = 0, 1, 2, … in order; :meth:`reset` starts a new run with the same draws.
    """

    def __init__(self, impairment: Impairment, period_ns: int = 1_000_000) -> None:
        if not isinstance(impairment, Impairment):
            raise ValueError(f"impairment must be an Impairment, got {impairment!r}")
        if isinstance(period_ns, bool) or not isinstance(period_ns, int) or period_ns <= 0:
            raise ValueError(f"period_ns must be a positive integer, got {period_ns!r}")
        self.impairment = impairment
        self.period_ns = period_ns
        self.states = DelayLine(impairment.state, impairment.seed, 0)
        self.commands = DelayLine(impairment.command, impairment.seed, 1)
        self._timeout_ns = None if impairment.command_timeout is None else round(impairment.command_timeout * NS)
        self._lookahead = -(-self.states.max_latency_ns // period_ns) + 1
        self.reset()

    def reset(self) -> None:
        """Forget messages in flight and counts; the draws stay (same seed → same run)."""
        self.in_flight: list[tuple[int, int, float]] = []  # (arrival ns, stamp k, torque)
        self.applied_k = -1  # stamp of the command being held; -1: none yet
        self.applied_torque = 0.0
        self.last_arrival_ns = -1
        self.counts = dict.fromkeys(LINK_COUNTS, 0)

    def state_arrival_ns(self, k: int) -> int:
        return self.states.arrival_ns(k, k * self.period_ns)

    def _overtaken(self, k: int, arrival: int) -> bool:
        """A newer state arrives strictly before state k (ties keep stamp order): the controller drops k."""
        for i in range(k + 1, k + 1 + self._lookahead):
            a = self.state_arrival_ns(i)
            if a != LOST and a < arrival:
                return True
        return False

    def state_answered(self, k: int) -> bool:
        """Whether the controller receives state k in order and answers it (counts the state as sent)."""
        self.counts["states_sent"] += 1
        arrival = self.state_arrival_ns(k)
        if arrival == LOST:
            self.counts["states_lost"] += 1
            return False
        if self._overtaken(k, arrival):
            self.counts["states_stale"] += 1
            return False
        return True

    def send_command(self, k: int, torque: float) -> None:
        """The controller's answer to state k leaves when state k arrived."""
        self.counts["commands_sent"] += 1
        arrival = self.commands.arrival_ns(k, self.state_arrival_ns(k))
        if arrival == LOST:
            self.counts["commands_lost"] += 1
            return
        self.in_flight.append((arrival, k, float(torque)))

    def hold(self, m: int) -> float:
        """Torque (N·m) the plant holds over [t_m, t_{m+1}): the newest command arrived by t_m, else 0."""
        now = m * self.period_ns
        arrived = [c for c in self.in_flight if c[0] <= now]
        if arrived:
            self.in_flight = [c for c in self.in_flight if c[0] > now]
            for arrival, k, torque in sorted(arrived):
                if k <= self.applied_k:
                    self.counts["commands_stale"] += 1
                    continue
                self.applied_k, self.applied_torque, self.last_arrival_ns = k, torque, arrival
                self.counts["commands_applied"] += 1
        if self.applied_k < 0:
            return 0.0
        if self._timeout_ns is not None and now - self.last_arrival_ns > self._timeout_ns:
            self.counts["timeouts"] += 1
            return 0.0
        return self.applied_torque


# ------------------------------------------------------------------------------- offline closed loop


class ImpairedController:
    """A :class:`~ballscrew_ros.control.Controller` behind the link, for ``sim.simulate``: state k is computed
    only if the link delivers it in order (like the controller node); the answer enters the link. On a state
    that never arrives it returns its previous output unchanged (what the recorded ``torque`` then shows)."""

    def __init__(self, inner: Any, link: Link) -> None:
        self.inner = inner
        self.link = link
        self.name = inner.name
        self.config = inner.config
        self.k = 0
        self.computed = -1  # last sample computed
        self.last = None

    def reset(self, z_hat: float = 0.0) -> None:
        self.inner.reset(z_hat)
        self.link.reset()
        self.k = 0
        self.computed = -1
        self.last = None

    def compute(self, t: float, theta: float, omega: float, ref: Any) -> Any:
        k = self.k
        self.k += 1
        if self.link.state_answered(k):
            # like the node: after states that never arrived, ξ and ẑ integrate over the gap
            steps = k - self.computed if self.computed >= 0 else 1
            self.computed = k
            self.last = self.inner.compute(t, theta, omega, ref, steps)
            self.link.send_command(k, self.last.torque)
        elif self.last is None:
            from ballscrew_ros.control.samples import ControlOutput

            self.last = ControlOutput(0.0, 0.0, 0.0, 0.0, 0.0)
        return self.last


class ImpairedPlant(BallScrewPlant):
    """A :class:`BallScrewPlant` whose torque comes through the link: :meth:`step` ignores the ``u`` it is
    given (the controller's output, which already entered the link through :class:`ImpairedController`) and
    holds :meth:`Link.hold` over the period. :attr:`applied` lists the torques actually held."""

    def __init__(self, link: Link, **kwargs: Any) -> None:
        self.link = link
        super().__init__(**kwargs)

    def reset(self, state: tuple[float, float, float] = (0.0, 0.0, 0.0), t: float = 0.0) -> None:
        super().reset(state, t)
        self.m = 0
        self.applied: list[float] = []

    def step(self, u: float, dt: float = 1e-3) -> Any:
        if abs(dt * NS - self.link.period_ns) > 1e-3:
            raise ValueError(f"dt={dt} s does not match the link period {self.link.period_ns} ns")
        held = self.link.hold(self.m)
        self.m += 1
        self.applied.append(held)
        return super().step(held, dt)


def impair(
    controller: Any, impairment: Impairment, plant: BallScrewPlant | None = None
) -> tuple[ImpairedController, ImpairedPlant, Link]:
    """Controller and plant for ``sim.simulate(ctrl, ref, duration, plant=plant)`` with ``impairment`` between
    them (default plant: Table 2 true friction at rest; a given plant lends friction, mechanics, state, tol)."""
    period = round(controller.config.dt * NS)
    if abs(period - controller.config.dt * NS) > 1e-6:
        raise ValueError(f"controller dt={controller.config.dt} s is not a whole number of nanoseconds")
    link = Link(impairment, period)
    kwargs: dict[str, Any] = {}
    if plant is not None:
        kwargs = {"friction": plant.friction, "mechanics": plant.mechanics, "state": plant.state, "tol": plant.tol}
    return ImpairedController(controller, link), ImpairedPlant(link, **kwargs), link
