"""The plant node's loop without ROS: lockstep steps as the offline loop, the realtime schedule's accounting,
latency bookkeeping, resends and the diagnostics figures."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from ballscrew_ros.loop.health import throttled
from ballscrew_ros.loop.plant_loop import COUNTS, PlantLoop, clock_depth, clock_period, describe
from ballscrew_ros.physics.axis import BallScrewPlant
from ballscrew_ros.physics.params import MECHANICS, get_preset
from ballscrew_ros.wire.cdr import encode_joint_state, read_joint_state

pytestmark = pytest.mark.numeric

MS = 1_000_000
VALUES = {"mode": "lockstep", "rate_hz": 1000.0, "preset": "true", "theta0": 0.0, "omega0": 0.0, "z0": 0.0,
          "command_timeout": 0.005, "max_torque": 20.0, "encoder_resolution": 0.0, "duration": 0.0,
          "hold": "arrival", "timing_log": "", "wait_for_answer": True, "clock_rate_hz": 100.0}  # fmt: skip


class Run:
    """A :class:`PlantLoop` whose emitted states, finish and warnings are kept."""

    def __init__(self, **values: object) -> None:
        self.states: list[tuple[int, float, float, float]] = []
        self.finished = 0
        self.warnings: list[tuple[str, str]] = []
        self.loop = PlantLoop({**VALUES, **values}, MS, self._emit, self._finish, self._warn)

    def _emit(self, data: bytes) -> None:
        stamp, _, position, velocity, effort = read_joint_state(data)
        self.states.append((stamp, position[0], velocity[0], effort[0]))

    def _finish(self) -> None:
        self.finished += 1
        self.loop.finished = True

    def _warn(self, kind: str, message: str) -> None:
        self.warnings.append((kind, message))


def _command(k: int, u: float) -> bytes:
    return encode_joint_state(k * MS, ["screw"], effort=[u])


def test_clock_period_depth_and_description() -> None:
    assert clock_period(1000.0, 100.0) == 10 and clock_period(1000.0, 0.0) == 0
    with pytest.raises(ValueError, match="must divide"):
        clock_period(1000.0, 300.0)
    assert clock_depth(10, 1000) == 100 and clock_depth(1000, 1000) == 10
    desc = describe(VALUES, {"priority": 0})
    assert desc["node"] == "plant" and desc["realtime"] == {"priority": 0} and desc["clock_rate_hz"] == 100.0


def test_lockstep_makes_the_offline_step_calls_and_finishes_after_duration() -> None:
    run = Run(duration=0.005)
    torques = [3.0, -50.0, math.nan, 1.5, 2.0]
    reference = BallScrewPlant(friction=get_preset("true"), mechanics=MECHANICS)
    assert run.loop.start(2) is False  # lockstep: no wall-clock schedule
    for k, u in enumerate(torques):
        assert run.loop.receive(1, _command(k, u)) is False
        reference.step(0.0 if math.isnan(u) else min(max(u, -20.0), 20.0), 1e-3)
        assert run.states[-1][1:3] == tuple(reference.state[:2])  # bit for bit
    assert [s[0] for s in run.states] == [k * MS for k in range(1, 6)] and run.finished == 1
    assert run.states[1][3] == -20.0 and run.loop.counts["saturated"] == 1 and run.loop.counts["nonfinite"] == 1
    run.loop.receive(1, _command(4, 1.0))  # an answer to a sample already stepped
    run.loop.receive(1, encode_joint_state(0, ["screw"], effort=[1.0, 2.0]))  # not one effort value
    assert run.loop.counts["stale"] == 1 and run.loop.counts["malformed"] == 1 and len(run.states) == 5
    assert [kind for kind, _ in run.warnings] == ["saturated", "nonfinite", "stale", "malformed"]


def test_latency_counts_the_first_answer_of_each_published_sample() -> None:
    run = Run()
    run.loop.start(2)
    run.loop.state()
    published = int(run.loop.published_at[0])
    run.loop.receive(published + 40_000, _command(0, 0.0))
    run.loop.receive(published + 90_000, _command(0, 0.0))  # a duplicate: stale, no second latency
    assert len(run.loop.latency) == 1 and run.loop.latency.percentile_us(50) == 40.5


def test_realtime_schedule_waits_for_the_answer_to_state_0_then_ticks_and_skips_overruns() -> None:
    run = Run(mode="realtime")
    assert run.loop.start(2) is False and run.loop.awaiting_answer  # the schedule waits for the closed loop
    assert run.loop.receive(10, _command(3, 1.0)) is False  # not an answer to state 0
    origin = time.perf_counter_ns()
    assert run.loop.receive(origin, _command(0, 1.0)) is True and not run.loop.awaiting_answer
    run.loop.begin(origin)
    run.loop.tick(origin + MS - 1)  # a timer that fired early: nothing
    assert run.states == [] and len(run.loop.jitter) == 0
    run.loop.tick(origin + MS + 30_000)
    assert len(run.states) == 1 and run.loop.k == 1 and run.loop.jitter.percentile_us(50) == 30.5
    assert run.states[0][3] == 1.0 and run.loop.counts["missed"] == 0
    behind = time.perf_counter_ns() - origin  # the next tick comes that late: the ticks it overran are skipped
    run.loop.origin = origin - 5 * MS - behind
    run.loop.tick(time.perf_counter_ns())
    overruns = run.loop.counts["overruns"]  # 5 periods late, 2 ticks done: at least 3 skipped
    assert overruns >= 3 and run.loop.k == 2 and run.loop.k_wall == 2 + overruns


def test_resend_after_the_period_and_the_statistics() -> None:
    run = Run()
    assert run.loop.resend(0.0) is False  # not started
    run.loop.start(2)
    run.loop.waiting_since -= 1.0
    assert run.loop.resend(0.5) is True and run.loop.resend(0.5) is False and run.loop.counts["resends"] == 1
    assert read_joint_state(run.loop.state_bytes())[0] == 0
    stats = run.loop.stats({"gc_collections": 0})
    assert list(stats)[: len(COUNTS)] == list(COUNTS)
    assert list(stats)[len(COUNTS) :] == ["samples", "sim_time", "wall_time", "gc_collections", "tick_priority",
                                          "rate_hz",
                                          "answered", "jitter_us_p50", "jitter_us_p99", "jitter_us_max",
                                          "latency_us_p50", "latency_us_p99", "latency_us_max"]  # fmt: skip
    assert run.loop.status == "running" and "plant: done after 0 samples" in run.loop.summary({}, "GC 0")


def test_throttled_warnings_pass_one_per_period_and_kind() -> None:
    seen: list[str] = []
    warn = throttled(seen.append, 60.0, periods={"fast": 0.0})
    for kind in ("a", "a", "b", "fast", "fast"):
        warn(kind, kind)
    assert seen == ["a", "b", "fast", "fast"]


def test_a_torque_disturbance_is_seeded_unmeasured_and_recorded() -> None:
    """``torque_noise`` (N·m RMS) adds one seeded draw per period to the torque the plant is stepped with, not
    to the effort it publishes, and the run description records it; 0 (the default) leaves the plant alone."""
    from ballscrew_ros.loop.plant_loop import TorqueDisturbance

    a, b = TorqueDisturbance(0.04, 7), TorqueDisturbance(0.04, 7)
    draws = [a.next() for _ in range(5000)]
    assert draws == [b.next() for _ in range(5000)] and not TorqueDisturbance(0.0, 7)
    assert abs(float(np.std(draws)) - 0.04) < 0.002 and abs(float(np.mean(draws))) < 0.002
    desc = describe({**VALUES, "torque_noise": 0.04, "noise_seed": 7}, {"priority": 0})
    assert desc["torque_noise"] == {"rms": 0.04, "seed": 7}
    runs = {rms: Run(torque_noise=rms, noise_seed=7) for rms in (0.0, 0.5)}
    for run in runs.values():
        run.loop.start(2)
        for k in range(50):
            run.loop.receive(1, _command(k, 1.0))
    quiet, shaken = runs[0.0].states, runs[0.5].states
    assert [s[3] for s in quiet] == [s[3] for s in shaken]  # the same efforts published: u, not u + d
    assert quiet[-1][1] != shaken[-1][1]  # but the axis moved otherwise
