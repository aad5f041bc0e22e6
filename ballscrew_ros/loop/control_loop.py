"""The controller node's loop, pure Python: one sliding-mode law (SMC eqs 9-11, CSMC 14-15, FSMC 17) answering
the pairs of :class:`~ballscrew_ros.loop.pairing.SamplePairing`, and its run-time reconfiguration.

Each pair is one ``Controller.compute(t_k, θ_k, ω_k, ref_k, steps)`` call, as in ``sim.simulate``; a non-finite
input gives no torque (NaN: the plant's guard holds 0) and is counted. A parameter change is validated at once
(ControllerConfig's own validation, and the switch itself must be possible; a ValueError rejects it, the old law
stays) and applied at the start of the next sample computed, bumplessly (:func:`switch_controller` carries ξ,
e_{k−1} and ẑ over): that sample is ``switch_sample``.

A stall of the process itself (stopped, swapped out, starved: :class:`StallWatch` saw it not run for over
``max_gap``) leaves a backlog of states that the transport still delivers once it runs again (a reliable writer
repairs what the stopped reader missed, in order, for about as long as the stall lasted); answering them would
integrate ξ over samples whose answers the plant no longer applies, then throw the axis with the wound-up law.
So after a stall (:meth:`ControlLoop.admit`) the stale states are skipped until one is at the live edge, whose
pair resynchronises the law bumplessly (:meth:`~ballscrew_ros.control.base.Controller.resync`), or a state comes
again (lockstep: the plant still waits for that answer and no time passed, so the law goes on as it was).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any

from ballscrew_ros import __version__
from ballscrew_ros.control import ControllerConfig, make_controller, switch_controller
from ballscrew_ros.control.config import overrides_from
from ballscrew_ros.loop.feedback import table_angle
from ballscrew_ros.loop.health import verdict
from ballscrew_ros.loop.pairing import Pair, SamplePairing
from ballscrew_ros.physics.axis_file import lead_of
from ballscrew_ros.wire.topics import CONTROLLER_STATE_FIELDS, SCREW_JOINT, TABLE_JOINT
from ballscrew_ros.wire.tracking import TrackingError
from ballscrew_ros.wire.validate import KINDS

STATE_NAMES = CONTROLLER_STATE_FIELDS
"""Order of the values of an answer (``controller_state.position``)."""
COUNTS = ("samples", "resets", "switches", "resends", "nonfinite", "unanswered", "skipped", "stalls", "resyncs",
          *KINDS)  # fmt: skip
"""The controller's counters, in the order of its diagnostics (the last: messages rejected, by kind)."""
CONTROLLER_WARN = ("skipped", "unanswered", "stalls", *KINDS)
LIVE_SLACK = 20
"""After a stall, a state lagging the wall clock by at most this many periods more than the last one before it
is at the live edge: a writer a little behind its schedule (a loaded host) is still live; the first few answers
after the resync may come later than the plant's watchdog (5 periods by default) applies, the rest are fresh."""

CONTROLLER_ERROR = ("nonfinite",)


def controller_level(counts: dict[str, int], before: dict[str, int]) -> tuple[int, str]:
    """The controller's (level, message): ERROR for non-finite inputs, WARN while skipped / unanswered /
    malformed counts rose since ``before`` (updated), else OK. It never stalls on its own: it answers states."""
    return verdict(counts, before, CONTROLLER_WARN, CONTROLLER_ERROR)


def config_from_params(values: dict[str, Any]) -> ControllerConfig:
    """The ControllerConfig the node parameters describe (ValueError with the reason if invalid)."""
    overrides = {**overrides_from(values), "dt": 1.0 / values["rate_hz"]}
    return ControllerConfig.for_controller(values["controller"], **overrides)


def jsonable(value: Any) -> Any:
    """``value`` with non-finite floats as strings (JSON has none), through dicts, lists and tuples."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    return value


class ControlLoop:
    """The law of one controller run from the node's parameter ``values`` (kept by reference: the live values).

    ``warn(message)`` is told of states given up and resets (:class:`SamplePairing`), ``error(message)`` of
    non-finite inputs, ``switched(k)`` of a switch that took effect at sample k.
    """

    def __init__(
        self,
        values: dict[str, Any],
        backlog: int,
        warn: Callable[[str], None],
        error: Callable[[str], None],
        switched: Callable[[int], None],
    ) -> None:
        self.values = values
        self.law = make_controller(values["controller"], config_from_params(values))
        self.law.reset(values["z_hat0"])
        self.T = 1.0 / values["rate_hz"]
        self.pending_law: tuple[str, ControllerConfig] | None = None  # applied at the next computed sample
        self.counts = dict.fromkeys(COUNTS, 0)
        self.tracking = TrackingError()
        self.pairing = SamplePairing(round(values["max_gap"] / self.T), backlog, self.counts, warn)
        self.switch_sample = -1
        self.error, self.switched = error, switched
        self.T_ns = round(1e9 / values["rate_hz"])  # as nodes.common.period_ns
        self.resync_limit_ns = backlog * self.T_ns  # the writers' history: what they can still repair
        self.stall_pending = False  # set by the stall watch's thread, taken by admit()
        self.resyncing = False
        self._resync_k = -1  # the sample whose pair resynchronises the law
        self._lag: int | None = None  # recv − k·T (ns) of the last state admitted
        self._live_lag, self._since, self._seen = 0, 0, -1  # while resyncing: the lag before, since when, last k
        self.l_p = lead_of(values.get("axis", ""))
        """The axis' lead (m/rad): the table's reading as screw angle, the tracking error in µm."""
        self.feedback = values.get("feedback", "motor")
        self.joint = TABLE_JOINT if self.feedback == "table" else SCREW_JOINT
        """The ``joint_states`` joint the law is fed back from ('' = the first, the screw)."""

    def measured(self, position: float, velocity: float) -> tuple[float, float]:
        """The law's (θ, ω) from the fed-back joint's reading: the screw's as it is, the table's (m, m/s) as the
        equivalent screw angle (:func:`~ballscrew_ros.loop.feedback.table_angle`), as ``sim.simulate``."""
        if self.joint == TABLE_JOINT:
            return table_angle(position, velocity, self.l_p)
        return position, velocity

    def reconfigure(self, values: dict[str, Any]) -> None:
        """Validate new parameter ``values`` (ValueError: rejected) and schedule the law they describe."""
        config = config_from_params(values)  # ValueError → rejected with the reason, old law kept
        switch_controller(self.law, values["controller"], config)  # the switch itself must be possible too
        target = self.pending_law or (self.law.name, self.law.config)
        if (values["controller"], config) != target:
            self.pending_law = (values["controller"], config)
        self.pairing.max_gap = round(values["max_gap"] / self.T)

    def reset(self) -> None:
        """A time jump (the plant restarted, or a gap > ``max_gap``): the law starts afresh (ξ = 0, ẑ = z_hat0);
        after a restart, so does the tracking error (a new run)."""
        self.law.reset(self.values["z_hat0"])
        if self.pairing.went_back:
            self.tracking = TrackingError()

    def stalled(self) -> None:
        """The process did not run for over ``max_gap`` (called from :class:`StallWatch`'s thread)."""
        self.stall_pending = True

    def admit(self, k: int, recv_ns: int) -> bool:
        """Whether state k, received at ``recv_ns`` (monotonic ns), is to be paired and answered: always, but
        after a stall the stale states are skipped (counted) until one is at the live edge, its lag behind the
        wall clock (recv − k·T) within :data:`LIVE_SLACK` periods of the last state's before the stall, or
        ``backlog`` periods have passed since the first (its pair resynchronises the law), or a state comes again
        (a lockstep plant waits for that answer, and no time passed: the law goes on).

        The time limit is what decides when the writer's schedule moved during the stall (a plant that paused,
        or whose publish blocked on the stopped reader: seen here, ≈ 0.1 s): every later lag is then shifted, and
        a reliable writer repairs the missed states in order at the stream's pace, so nothing at the receiver
        tells live from late; its history (``backlog`` states, the stream depth) is the most it can repair."""
        lag = recv_ns - k * self.T_ns
        if self.stall_pending:
            self.stall_pending = False
            self.counts["stalls"] += 1
            if self._lag is not None:  # a state came before the stall: there is a law state to protect
                self.resyncing, self._live_lag, self._since, self._seen = True, self._lag, recv_ns, -1
        if self.resyncing:
            if k == self._seen:  # asked again
                self.counts["skipped"] -= 1
                self.resyncing = False
            elif k < self.pairing.last_state:  # a restart: the pairing resets the law
                self.resyncing = False
            elif lag - self._live_lag <= LIVE_SLACK * self.T_ns or recv_ns - self._since > self.resync_limit_ns:
                self.resyncing, self._resync_k = False, k
                self.pairing.resync()
            else:
                self._seen = k
                self.pairing.skip(k)
                return False
        self._lag = lag
        return True

    def answer(self, pair: Pair) -> tuple[float, list[float]]:
        """The torque and the :data:`STATE_NAMES` values for ``pair`` (remembered for a resend)."""
        k = pair.k
        if self.pending_law is not None:  # a parameter change takes effect at this sample
            name, config = self.pending_law
            self.pending_law = None
            self.law = switch_controller(self.law, name, config)
            self.switch_sample = k
            self.counts["switches"] += 1
            self.switched(k)
        if k == self._resync_k:
            self._resync_k = -1
            self.law.resync(pair.theta, pair.omega, pair.ref)
            self.counts["resyncs"] += 1
        try:
            out = self.law.compute(k * self.T, pair.theta, pair.omega, pair.ref, pair.steps)
            values = [out.s, out.s_c, out.u_eq, out.u_switch, out.torque]
            torque = out.torque
        except ValueError as exc:  # non-finite input: no torque from this law (the plant's guard holds 0)
            self.error(f"sample {k}: {exc}")
            self.counts["nonfinite"] += 1
            torque = math.nan
            values = [math.nan] * len(STATE_NAMES)
        self.pairing.answered(k, (torque, values))
        self.counts["samples"] += 1
        self.tracking.add(k, pair.theta - pair.ref.theta)
        return torque, values

    def gains(self) -> str:
        cfg = self.law.config
        return f"λ={cfg.lam:g} η={cfg.eta:g} φ={cfg.phi:g} reading={cfg.reading} f̂={cfg.friction_estimate}"

    def describe(self, policy: dict[str, Any]) -> dict[str, Any]:
        """The controller's ``run_description`` with the real-time ``policy``."""
        return {
            "node": "controller",
            "controller": self.law.name,
            "config": jsonable(self.law.config.as_dict()),
            "z_hat0": self.values["z_hat0"],
            "feedback": self.feedback,
            "switch_sample": self.switch_sample,
            "realtime": policy,
            "version": __version__,
        }

    def status(self, process: dict[str, Any]) -> dict[str, Any]:
        """The diagnostics values: counters, last sample answered, switch sample, then ``process``."""
        last = self.pairing.last_k
        return {**self.counts, "last_sample": last, "switch_sample": self.switch_sample,
                **self.tracking.values(self.l_p), **process}  # fmt: skip

    def summary(self, tail: str) -> str:
        n = self.counts
        return f"controller: done, {n['samples']} samples, {n['resets']} resets, {n['switches']} switches; {tail}"


class StallWatch:
    """Finds stalls of the process: a daemon thread beats (:meth:`beat`) every ``period`` s, and so does the owner
    on each input; a beat that comes over ``limit()`` s after the one before calls ``stalled()`` (a SIGSTOP, a
    swap-out, a starved CPU). Whichever runs first after the stall sees it, so an input taken before the watch's
    thread is scheduled again is already judged stale."""

    def __init__(self, stalled: Callable[[], None], limit: Callable[[], float], period: float = 0.02) -> None:
        self.stalled, self.limit, self.period = stalled, limit, period
        self.last = time.monotonic_ns()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, name="stall watch", daemon=True)
        self.thread.start()

    def beat(self, now_ns: int) -> None:
        """A sign of life at ``now_ns`` (monotonic ns)."""
        gap, self.last = now_ns - self.last, now_ns
        if gap > self.limit() * 1e9:
            self.stalled()

    def _run(self) -> None:
        while not self.stop.wait(self.period):
            self.beat(time.monotonic_ns())

    def close(self) -> None:
        self.stop.set()
