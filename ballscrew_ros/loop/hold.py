"""The realtime plant's command hold, pure Python: which torque the axis holds over each wall-clock period.

Period k covers [S_k, S_{k+1}] of the wall clock. Commands are ``(receive ns, sample answered, torque)``
arrivals; :class:`CommandHold` takes those received by S_{k+1}, drops the stale ones (answering a sample more than
``command_timeout`` old: a backlog or a reordered message, never applied and never feeding the watchdog), applies
each from its arrival on (``hold="arrival"``: the transport delay is physical dead time) or from the tick
(``"tick"``), and zeroes the torque over the whole period when no valid command came within ``command_timeout``
(the watchdog). Non-finite commands are zero torque; torque saturates at ±``max_torque``.

With ``trace`` the hold records what an exact offline redo needs (:class:`TimingLog`: per arrival its period,
offset and sample; the periods the watchdog zeroed); :func:`replay` runs a plant through a log.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable, MutableMapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_ros.loop.health import Warn

Arrival = tuple[int, int, float]
"""(receive time ns, sample index answered, torque)."""


def sanitize(u: float, max_torque: float) -> tuple[float, bool]:
    """Command → applied torque: non-finite → 0 (flagged True), else clipped to ±max_torque."""
    if not math.isfinite(u):
        return 0.0, True
    return min(max(u, -max_torque), max_torque), False


def hold_steps(
    held: float, segments: list[tuple[int, float]], T_ns: int, T: float
) -> tuple[list[tuple[float, float]], float]:
    """The ``plant.step(u, dt)`` calls of one realtime period (zero-order hold switched at arrivals).

    ``segments`` are (offset ns within the period, torque from then on) in arrival order; ``held`` is the torque
    held when the period starts. Returns the (u, dt) calls and the torque held at the end. A period without
    arrivals is one ``step(held, T)``, exactly as in lockstep and ``sim.simulate``.
    """
    calls: list[tuple[float, float]] = []
    t = 0
    for offset, u in segments:
        if offset > t:
            calls.append((held, (offset - t) * 1e-9))
            t = offset
        held = u
    if t < T_ns:
        calls.append((held, T if t == 0 else (T_ns - t) * 1e-9))
    return calls, held


class CommandHold:
    """The hold of one realtime run: :meth:`period` turns the arrivals of period k into ``step(u, dt)`` calls.

    ``max_torque``, ``command_timeout`` (s) and ``hold`` are attributes the owner may change between periods.
    ``counts`` (shared with the owner's counters) gets ``stale``, ``late``, ``missed``, ``timeouts``,
    ``nonfinite`` and ``saturated``; ``warn`` is told of each stale, non-finite, saturated command and timeout.
    """

    def __init__(
        self,
        period_ns: int,
        period_s: float,
        max_torque: float,
        command_timeout: float,
        hold: str = "arrival",
        counts: MutableMapping[str, int] | None = None,
        warn: Warn | None = None,
        trace: bool = False,
    ) -> None:
        self.T_ns, self.T = period_ns, period_s
        self.max_torque, self.command_timeout, self.hold = max_torque, command_timeout, hold
        self.counts = collections.Counter() if counts is None else counts
        self.warn = warn or (lambda _kind, _message: None)
        self.held = 0.0  # torque held at the end of the last period
        self.last_valid_recv = -1
        self.trace = trace
        self.trace_arrivals: list[tuple[int, int, int]] = []  # (period, offset ns, sample answered)
        self.trace_timeouts: list[int] = []  # periods the watchdog zeroed

    def apply(self, u: float) -> float:
        """The torque a command ``u`` applies (non-finite → 0, saturated), counted and warned about."""
        applied, bad = sanitize(u, self.max_torque)
        if bad:
            self.counts["nonfinite"] += 1
            self.warn("nonfinite", f"non-finite torque command {u!r} replaced by 0")
        elif applied != u:
            self.counts["saturated"] += 1
            self.warn("saturated", f"torque command {u:g} N·m saturated to {applied:g} N·m")
        return applied

    def period(
        self, k: int, start: int, end: int, arrivals: collections.deque[Arrival]
    ) -> list[tuple[float, float]]:
        """Period k over [start, end] (ns): take the arrivals received by ``end`` (left of the deque), return
        the ``step(u, dt)`` calls; :attr:`held` is the torque at the end."""
        segments: list[tuple[int, float]] = []  # (offset ns within the period, torque from then on)
        on_time = False
        while arrivals and arrivals[0][0] <= end:
            recv, j, u = arrivals.popleft()
            if (k - j) * self.T > self.command_timeout:
                self.counts["stale"] += 1
                self.warn("stale", f"stale torque_command for sample {j} ignored at sample {k}")
                continue
            on_time |= j == k
            self.counts["late"] += j < k  # answers a sample whose period is already over
            applied = self.apply(u)  # non-finite → 0 N·m, and it does not feed the watchdog
            if math.isfinite(u):
                self.last_valid_recv = recv
            offset = 0 if self.hold == "tick" else min(max(recv - start, 0), self.T_ns)
            segments.append((offset, applied))
            if self.trace:
                self.trace_arrivals.append((k, offset, j))
        self.counts["missed"] += not on_time
        if self.last_valid_recv < 0 or end - self.last_valid_recv > self.command_timeout * 1e9:
            self.counts["timeouts"] += 1
            if k > 0:
                self.warn("timeout", "command timeout: applying zero torque")
            if self.trace:
                self.trace_timeouts.append(k)
            self.held = 0.0
            segments = []
        calls, self.held = hold_steps(self.held, segments, self.T_ns, self.T)
        return calls

    def timing_log(self, samples: int) -> TimingLog:
        """What this run's hold did, for :func:`replay` (needs ``trace``)."""
        return TimingLog(
            arrivals=np.array(self.trace_arrivals, dtype=np.int64).reshape(-1, 3),
            timeouts=np.array(self.trace_timeouts, dtype=np.int64),
            samples=samples,
            period_ns=self.T_ns,
            max_torque=self.max_torque,
            hold=self.hold,
            period_s=self.T,
        )


@dataclass(frozen=True)
class TimingLog:
    """The plant's ``timing_log`` (.npz): ``arrivals`` rows (period, offset ns, sample answered), ``timeouts``
    (periods zeroed by the watchdog), ``samples`` stepped, the period, ``max_torque`` and ``hold``."""

    arrivals: np.ndarray
    timeouts: np.ndarray
    samples: int
    period_ns: int
    max_torque: float
    hold: str
    period_s: float

    def save(self, path: str | Path) -> None:
        np.savez(
            path,
            arrivals=self.arrivals,
            timeouts=self.timeouts,
            samples=np.int64(self.samples),
            period_ns=np.int64(self.period_ns),
            max_torque=np.float64(self.max_torque),
            hold=np.array(self.hold),
            period_s=np.float64(self.period_s),
        )

    @classmethod
    def load(cls, path: str | Path) -> TimingLog:
        with np.load(path) as f:
            period_ns = int(f["period_ns"])
            return cls(
                arrivals=f["arrivals"].reshape(-1, 3),
                timeouts=f["timeouts"],
                samples=int(f["samples"]),
                period_ns=period_ns,
                max_torque=float(f["max_torque"]),
                hold=str(f["hold"]),
                period_s=float(f["period_s"]) if "period_s" in f.files else 1.0 / (1e9 / period_ns),
            )

    def answered(self) -> set[int]:
        """The samples whose answers reached the plant."""
        return {int(j) for j in self.arrivals[:, 2]}


def replay(
    log: TimingLog, plant: Any, answer: Callable[[int, tuple[float, float, float]], float | None]
) -> np.ndarray:
    """Redo a realtime run offline: ``plant`` (``state``, ``step(u, dt)``) stepped exactly as the realtime plant
    stepped it with this log's timing. ``answer(j, state_j)`` gives the torque the controller sent for sample j
    (None: it computed none), called once per period on its start state. Returns the states, shape (samples, 3).
    """
    by_period: dict[int, list[tuple[int, int]]] = {}
    for j, offset, k in log.arrivals.tolist():
        by_period.setdefault(j, []).append((offset, k))
    timeouts = set(log.timeouts.tolist())
    states = np.empty((log.samples, 3))
    torques: dict[int, float] = {}
    held = 0.0
    for j in range(log.samples):
        states[j] = plant.state
        u = answer(j, tuple(plant.state))
        if u is not None:
            torques[j] = u
        if j in timeouts:  # the watchdog: zero torque over the whole period, arrivals ignored
            held, segments = 0.0, []
        else:
            segments = [(off, sanitize(torques[k], log.max_torque)[0]) for off, k in by_period.get(j, [])]
        calls, held = hold_steps(held, segments, log.period_ns, log.period_s)
        for torque, dt in calls:
            plant.step(torque, dt)
    return states
