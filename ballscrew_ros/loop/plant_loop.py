"""The plant node's sample loop, pure Python: :class:`BallScrewPlant` (eqs 1-5), or the two-mass axis with backlash
of its coupling parameters (:func:`~ballscrew_ros.loop.feedback.coupling_from`), stepped in lockstep or on the
wall clock, with the bookkeeping its diagnostics report.

Lockstep: state k goes out, the command stamped t_k steps the plant one period ``T`` (the same ``plant.step(u,
T)`` calls as ``sim.simulate``) and state k+1 goes out; an answer to a sample already stepped is ``stale``.
Realtime: period k covers [S_k, S_{k+1}] with S_k = origin + k·T of the wall clock (``perf_counter_ns``); each
tick steps the plant over its period with the torques :class:`~ballscrew_ros.loop.hold.CommandHold` says,
records the tick's lateness past S_{k+1} (jitter) and, when it ran more than a period late, skips the wall-clock
ticks it overran (``overruns``; simulated time does not jump). The latency of a sample is the time from its
publication to the first command answering it (a ring of :data:`RING` samples). The owner publishes: ``emit``
gets the CDR bytes of each new state, ``finish`` is called once ``duration`` of simulated time is stepped.
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from ballscrew_ros import __version__
from ballscrew_ros.loop import realtime, timing
from ballscrew_ros.loop.feedback import COUPLING_PARAMS, coupling_from, joints, readings
from ballscrew_ros.loop.health import Warn, verdict
from ballscrew_ros.loop.hold import CommandHold
from ballscrew_ros.physics.axis_file import AxisDescription, load_axis, resolve_axis
from ballscrew_ros.physics.backlash import make_plant
from ballscrew_ros.physics.params import MECHANICS, get_preset
from ballscrew_ros.wire import validate
from ballscrew_ros.wire.cdr import JointStateWriter
from ballscrew_ros.wire.validate import KINDS

RING = 1 << 14  # per-sample bookkeeping (publish and answer times) in a ring of this many samples
COUNTS = ("ticks", "missed", "late", "overruns", "timeouts", "nonfinite", "saturated", "resends", *KINDS,
          "stale")  # fmt: skip
"""The plant's counters, in the order of its diagnostics: missed = a sample not answered within its period,
overruns = wall-clock ticks skipped."""
STALL_S = 1.0  # a running loop with no step (tick or answer) for longer than this (s) is stalled
PLANT_WARN = ("timeouts", "missed", "late", "stale", *KINDS)
PLANT_ERROR = ("nonfinite",)


class TorqueDisturbance:
    """White noise of ``rms`` N·m, one draw per sample period (:meth:`next`, in blocks from one seeded
    generator): a disturbance torque inside the plant, added to the applied one (eq 5: J·θ̈ = u + d − F).
    ``rms`` 0: no draw at all, and the plant is stepped with u itself (lockstep stays the offline loop)."""

    BLOCK = 4096

    def __init__(self, rms: float, seed: int) -> None:
        self.rms = float(rms)
        self._rng = np.random.default_rng(seed)
        self._block: list[float] = []
        self._i = 0

    def __bool__(self) -> bool:
        return self.rms > 0.0

    def next(self) -> float:
        if self._i == len(self._block):
            self._block, self._i = (self.rms * self._rng.standard_normal(self.BLOCK)).tolist(), 0
        self._i += 1
        return self._block[self._i - 1]


class Stop(Protocol):
    def is_set(self) -> bool: ...


def clock_period(rate_hz: float, clock_rate_hz: float) -> int:
    """Samples between two /clock messages (0: no /clock); the clock rate must divide the sample rate."""
    if clock_rate_hz == 0:
        return 0
    every = round(rate_hz / clock_rate_hz)
    if every < 1 or abs(every * clock_rate_hz - rate_hz) > 1e-9 * rate_hz:
        raise ValueError(f"clock_rate_hz={clock_rate_hz:g} must divide rate_hz={rate_hz:g} (e.g. 10, 100, 1000)")
    return every


def clock_depth(clock_every: int, stream_depth: int) -> int:
    """History of ``/clock``: transient local, as gazebo_ros's simulator offers it (a late joiner gets the current
    time at once), reliable, and one second of samples like the streams (``stream_depth``; gazebo keeps 10), so a
    lockstep run far faster than real time does not overwrite clock messages a recorder has yet to take."""
    return max(10, stream_depth // clock_every)


AXIS_COVERS = ("preset", "encoder_resolution", *COUPLING_PARAMS)
"""The plant node's parameters an ``axis`` file replaces (and ``max_torque`` when the file has a torque limit)."""


def axis_of(values: dict[str, Any], defaults: dict[str, Any]) -> AxisDescription | None:
    """The axis file of parameter ``axis`` (a path or a shipped axis's name; '' = none: ``preset`` and the
    coupling parameters); ValueError (one line) if it is invalid or a parameter it replaces is given too (not
    at its ``defaults`` value): the file's values or the parameters', never a silent mix."""
    if not values.get("axis"):
        return None
    axis = load_axis(resolve_axis(values["axis"]))
    covers = (*AXIS_COVERS, "max_torque") if axis.torque_limit is not None else AXIS_COVERS
    given = [f"{k}:={values[k]}" for k in covers if values[k] != defaults[k]]
    if given:
        raise ValueError(f"axis:={values['axis']} describes the axis; leave out {', '.join(given)} (or edit the "
                         f"file)")  # fmt: skip
    return axis


def describe(
    values: dict[str, Any], policy: dict[str, Any], axis: AxisDescription | None = None
) -> dict[str, Any]:
    """The plant's ``run_description``: its parameters that define the run (the saturation ``max_torque`` too) and
    the real-time ``policy``; with an ``axis`` file, its path and values (mechanics, torque limit, friction,
    backlash, encoder) and l_p."""
    coupling = coupling_from(values) if axis is None else axis.backlash
    out = {"node": "plant", **{k: values[k] for k in ("mode", "rate_hz", "preset", "clock_rate_hz", "duration",
                                                       "max_torque")},
           "realtime": policy, "version": __version__,
           "initial_state": {k: values[k] for k in ("theta0", "omega0", "z0")},
           "coupling": None if coupling is None else coupling.as_dict(),
           "torque_noise": {"rms": values.get("torque_noise", 0.0),
                            "seed": values.get("noise_seed", 0)}}  # fmt: skip
    if axis is not None:
        path = str(resolve_axis(values["axis"]).resolve())
        out.update(preset=None, l_p=axis.mechanics.l_p, axis={"file": path, **axis.as_dict()})
    return out


def plant_level(run: PlantLoop, before: dict[str, int], now: float) -> tuple[int, str]:
    """The plant's level at monotonic ``now`` (s): ERROR for non-finite commands or a running loop with no step
    for over :data:`STALL_S`, WARN while watchdog / missed / late / stale counts rose, else OK."""
    idle = now - run.progress_at
    running = run.started and not run.finished and not run.paused
    stalled = f"stalled: no step for {idle:.1f} s" if running and idle > STALL_S else ""
    return verdict(run.counts, before, PLANT_WARN, PLANT_ERROR, stalled)


class PlantLoop:
    """The loop of one plant run from the node's parameter ``values`` (mode, preset, initial state, hold,
    watchdog, saturation, encoder, duration, wait_for_answer, timing_log), sample period ``period_ns``; an
    ``axis`` (:func:`axis_of`) replaces preset, mechanics, coupling and encoder (its torque limit is the owner's
    to put in ``max_torque``, which stays settable at run time).

    ``emit(data)`` publishes a state, ``finish()`` ends the run, ``warn(kind, message)`` reports stale,
    non-finite and saturated commands and watchdog timeouts. ``counts`` are the counters of :data:`COUNTS`.
    """

    def __init__(
        self,
        values: dict[str, Any],
        period_ns: int,
        emit: Callable[[bytes], None],
        finish: Callable[[], None],
        warn: Warn,
        axis: AxisDescription | None = None,
    ) -> None:
        self.T_ns = period_ns
        self.T = 1.0 / values["rate_hz"]  # the dt of sim.simulate, so lockstep makes the same step() calls
        self.initial = (values["theta0"], values["omega0"], values["z0"])
        self.coupling = coupling_from(values) if axis is None else axis.backlash
        self.friction = get_preset(values["preset"]) if axis is None else axis.friction  # before make_plant's c_t
        self.mechanics = MECHANICS if axis is None else axis.mechanics
        self.plant = make_plant(self.friction, self.mechanics, self.coupling, self.initial)
        self.disturbance = TorqueDisturbance(values.get("torque_noise", 0.0), values.get("noise_seed", 0))
        scratch = make_plant(self.friction, self.mechanics, self.coupling)
        for u in (0.0, 12.0):  # load / compile the integrator now, not on the first 1 ms tick
            scratch.step(u, self.T)
        self.lockstep = values["mode"] == "lockstep"
        self.wait_for_answer = values["wait_for_answer"]
        self.resolution = values["encoder_resolution"] if axis is None else axis.encoder.resolution
        self.n_steps = round(values["duration"] / self.T) if values["duration"] > 0 else -1
        self.emit, self.finish, self.warn = emit, finish, warn
        self.counts = collections.Counter(dict.fromkeys(COUNTS, 0))
        tracing = bool(values["timing_log"]) and not self.lockstep
        self.hold = CommandHold(period_ns, self.T, values["max_torque"], values["command_timeout"], values["hold"],
                                self.counts, warn, trace=tracing)  # fmt: skip
        n = len(names := joints(self.plant))
        self.writer = JointStateWriter(names, n, n, n)
        self.k = 0
        self.applied = 0.0  # torque held over the last interval (effort of the state message)
        self.jitter, self.latency = timing.Durations(), timing.Durations()
        self.published_at = np.zeros(RING, dtype=np.int64)
        self.answered = np.zeros(RING, dtype=bool)
        self.t_start_wall = self.t_end_wall = 0
        self.started = self.finished = False
        # realtime command hand-over: (recv_ns, sample answered, u) appended by the executor thread
        self.arrivals: collections.deque[tuple[int, int, float]] = collections.deque()
        self.origin = self.k_wall = 0
        self.waiting_since = 0.0
        self.awaiting_answer = False  # realtime: state 0 published, schedule not started yet
        self.thread: threading.Thread | None = None
        self.tick_priority = 0  # SCHED_FIFO priority of the tick thread (0: none, or normal scheduling)
        self.progress_at = 0.0  # monotonic s of the last step (or start, unpause, reset): the stall check
        self.paused, self.paused_at = False, 0  # paused since paused_at (perf_counter ns)
        self.lock = threading.Lock()  # a tick against the services (pause, reset) of the executor thread

    def retune(self, values: dict[str, Any]) -> None:
        """The run-time parameters of the hold: ``max_torque``, ``command_timeout``, ``hold``."""
        self.hold.max_torque, self.hold.command_timeout = values["max_torque"], values["command_timeout"]
        self.hold.hold = values["hold"]

    # ------------------------------------------------------------------------------------------ states
    def state_bytes(self) -> bytes:
        """State k (θ encoder-quantized, ω, effort = torque held over the last interval; on a two-mass axis also
        the table's x_t, ẋ_t, F_c: :func:`~ballscrew_ros.loop.feedback.readings`), stamped t_k, as CDR."""
        return self.writer.write(self.k * self.T_ns, *readings(self.plant, self.resolution, self.applied))

    def state(self) -> bytes:
        """:meth:`state_bytes`, recorded as published now (the latency of its answer counts from here)."""
        data = self.state_bytes()
        self.published_at[self.k % RING] = time.perf_counter_ns()
        self.answered[self.k % RING] = False
        return data

    def start(self, awaited: int) -> bool:
        """The start gate opened (``awaited`` subscribers); True if the realtime schedule starts now, not with
        the answer to state 0 (``wait_for_answer``, and only when answers are awaited at all)."""
        self.started = True
        self.t_start_wall = time.perf_counter_ns()
        self.waiting_since = self.progress_at = time.monotonic()
        self.awaiting_answer = not self.lockstep and self.wait_for_answer and awaited > 0
        return not self.lockstep and not self.awaiting_answer

    def begin(self, origin: int) -> None:
        """Realtime: period k covers [origin + k·T, origin + (k+1)·T] of the wall clock."""
        self.origin = self.t_start_wall = origin  # the achieved rate counts from the closed loop on
        self.k_wall = 0

    def receive(self, recv: int, data: bytes) -> bool:
        """A ``torque_command`` (CDR) received at ``recv`` (ns): :meth:`command` if it passes
        :func:`~ballscrew_ros.wire.validate.command` (one effort, answering a sample already published), else
        counted by its kind (``malformed``, ``out_of_window``) and warned about."""
        try:
            k, u = validate.command(data, self.T_ns, self.k)
        except validate.Rejected as exc:
            self.counts[exc.kind] += 1
            self.warn(exc.kind, f"{exc.kind} torque_command ({exc}) ignored")
            return False
        return self.command(recv, k, u)

    def command(self, recv: int, k: int, u: float) -> bool:
        """A well-formed command ``u`` answering sample ``k``, received at ``recv`` (ns); True if it closes the
        realtime loop (then the schedule begins at ``recv``, the command applied from t = 0)."""
        if 0 <= self.k - k < RING and not self.answered[k % RING]:
            self.answered[k % RING] = True
            self.latency.add(recv - int(self.published_at[k % RING]))
        if self.lockstep:
            if self.finished or self.paused or k != self.k:  # paused: answered again after the unpause's resend
                if k < self.k:  # a duplicate (after a resend) or an answer to a sample already stepped
                    self.counts["stale"] += 1
                    self.warn("stale", f"stale torque_command for sample {k} ignored")
                return False
            self.applied = self.hold.apply(u)
            self.plant.step(self.applied + self.disturbance.next() if self.disturbance else self.applied, self.T)
            self._stepped()
            return False
        if not self.awaiting_answer:
            self.arrivals.append((recv, k, u))
            return False
        if k != 0:
            return False
        self.awaiting_answer = False
        self.arrivals.append((recv, k, u))
        return True

    def _stepped(self) -> None:
        """Sample k is stepped: emit state k+1, finish after ``duration``."""
        self.k += 1
        self.counts["ticks"] += 1
        self.waiting_since = self.progress_at = time.monotonic()
        self.emit(self.state())
        if self.k == self.n_steps:
            self.finish()

    def resend(self, period: float) -> bool:
        """True (counted) if the pending state should go out again: unanswered for ``period`` s in lockstep
        or before the realtime loop is closed."""
        waiting = (self.lockstep or self.awaiting_answer) and not self.paused
        if not (waiting and self.started and not self.finished and time.monotonic() - self.waiting_since > period):
            return False
        self.waiting_since = time.monotonic()
        self.counts["resends"] += 1
        return True

    # ---------------------------------------------------------------------------------------- realtime
    def start_thread(self, stop: Stop, fail: Callable[[Exception], None]) -> None:
        """Tick from a dedicated thread (:attr:`thread`) until ``stop`` or the end; ``fail(exc)`` if it dies."""
        self.thread = threading.Thread(target=self.run, args=(stop, fail), name="plant-1kHz", daemon=True)
        self.thread.start()

    def run(self, stop: Stop, fail: Callable[[Exception], None]) -> None:
        """The realtime loop of a dedicated thread, one priority above the process's other threads
        (:func:`~ballscrew_ros.loop.realtime.lead_thread`): sleep to each deadline S_{k+1}, :meth:`tick`."""
        try:
            self.tick_priority = realtime.lead_thread()
            while not stop.is_set() and not self.finished:
                if self.paused:
                    time.sleep(self.T)
                    continue
                deadline = self.origin + (self.k_wall + 1) * self.T_ns
                now = time.perf_counter_ns()
                if deadline > now:
                    time.sleep((deadline - now) * 1e-9)
                self.tick(time.perf_counter_ns())
        except Exception as exc:  # a dead loop must not leave a silent, healthy-looking node
            fail(exc)

    def tick(self, now: int) -> None:
        """One wall-clock period at ``now`` (ns): step over [S_k, S_{k+1}], emit state k+1; a tick early for
        the schedule (an executor timer) or while paused does nothing."""
        with self.lock:
            self._tick(now)

    def _tick(self, now: int) -> None:
        if self.finished or self.paused:
            return
        deadline = self.origin + (self.k_wall + 1) * self.T_ns
        if now < deadline:
            return
        self.jitter.add(now - deadline)
        d = self.disturbance.next() if self.disturbance else 0.0  # one draw per period, held over it
        for u, dt in self.hold.period(self.k, deadline - self.T_ns, deadline, self.arrivals):
            self.plant.step(u + d if d else u, dt)
        self.applied = self.hold.held
        self.k_wall += 1
        self._stepped()
        if self.finished:
            return
        behind = (time.perf_counter_ns() - self.origin) // self.T_ns - self.k_wall
        if behind > 0:  # overrun of more than a period: skip those wall-clock ticks (sim time does not jump)
            self.counts["overruns"] += int(behind)
            self.k_wall += int(behind)

    # ---------------------------------------------------------------------------------------- services
    def pause(self, now: int) -> None:
        """Pause at ``now`` (perf_counter ns): no step and no new state until :meth:`unpause`."""
        with self.lock:
            if not self.paused:
                self.paused, self.paused_at = True, now

    def unpause(self, now: int) -> bytes | None:
        """Resume at ``now`` (ns). Realtime: every wall-clock time of the run moves on by the pause (an answer
        that arrived during it counts as arrived at the resume), so the schedule resumes mid-period where it
        stopped with nothing missed. Lockstep: the pending state, to publish again (its answer is repeated)."""
        with self.lock:
            if not self.paused:
                return None
            shift = now - self.paused_at
            self.origin += shift
            self.t_start_wall += shift
            self.published_at += shift
            if self.hold.last_valid_recv >= 0:
                self.hold.last_valid_recv += shift
            arrivals = [(min(recv, self.paused_at) + shift, k, u) for recv, k, u in self.arrivals]
            self.arrivals.clear()
            self.arrivals.extend(arrivals)
            self.paused = False
            self.waiting_since = self.progress_at = time.monotonic()
            return self.state() if self.lockstep and self.started and not self.finished else None

    def reset(self, now: int) -> None:
        """State and simulated time back to their initial values at ``now`` (ns), as a restarted plant: state 0
        is emitted (the controller and reference follow the stamp going back); realtime: period 0 starts now."""
        with self.lock:
            self.plant = make_plant(self.friction, self.mechanics, self.coupling, self.initial)
            self.k = self.k_wall = 0
            self.applied = self.hold.held = 0.0
            self.hold.last_valid_recv = -1
            self.arrivals.clear()
            self.answered[:] = False
            self.origin = now
            self.waiting_since = self.progress_at = time.monotonic()
            if self.started and not self.paused:
                self.emit(self.state())

    # ------------------------------------------------------------------------------------- diagnostics
    @property
    def status(self) -> str:
        if self.finished or not self.started:
            return "finished" if self.finished else "waiting"
        return "paused" if self.paused else "running"

    def stats(self, process: dict[str, Any]) -> dict[str, Any]:
        """Loop figures so far: counters, achieved rate, jitter and latency percentiles (µs), with the
        ``process`` figures (real-time policy, GC) after the times."""
        end = self.t_end_wall or time.perf_counter_ns()
        elapsed = (end - self.t_start_wall) * 1e-9 if self.started else 0.0
        out: dict[str, Any] = dict(self.counts)
        out.update(samples=self.k, sim_time=self.k * self.T, wall_time=elapsed)
        out.update(process)
        out["tick_priority"] = self.tick_priority
        out["rate_hz"] = self.counts["ticks"] / elapsed if elapsed > 0 else 0.0
        out["answered"] = len(self.latency)
        for name, durations in (("jitter_us", self.jitter), ("latency_us", self.latency)):
            for key, v in durations.percentiles_us().items():
                out[f"{name}_{key}"] = v
        return out

    def summary(self, process: dict[str, Any], tail: str) -> str:
        """The close log line: :meth:`stats` with ``process``, then ``tail`` (the GC summary)."""
        st = self.stats(process)
        return (
            f"plant: done after {self.k} samples ({self.k * self.T:g} s simulated): {st['rate_hz']:.1f} Hz, "
            f"missed {st['missed']}, late {st['late']}, watchdog {st['timeouts']}, "
            f"latency p50/p99 {st['latency_us_p50']:.0f}/{st['latency_us_p99']:.0f} µs, "
            f"jitter p99 {st['jitter_us_p99']:.0f} µs; {tail}"
        )

    def write_timing_log(self, path: str) -> None:
        """The realtime timing of the run (``timing_log``): what an offline replay needs to redo it exactly."""
        if self.hold.trace:
            self.hold.timing_log(self.k).save(path)
