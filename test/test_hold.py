"""The realtime command hold without ROS: stale filter, watchdog, arrival segments, and the timing-log replay."""

from __future__ import annotations

import collections
import math

import numpy as np
import pytest

from ballscrew_ros.loop.hold import CommandHold, TimingLog, hold_steps, replay, sanitize
from ballscrew_ros.physics.axis import BallScrewPlant

pytestmark = pytest.mark.numeric

MS = 1_000_000


def _hold(**kwargs) -> tuple[CommandHold, list[tuple[str, str]]]:
    warnings: list[tuple[str, str]] = []
    args = {"max_torque": 20.0, "command_timeout": 0.005, "trace": True} | kwargs
    return CommandHold(MS, 1e-3, warn=lambda kind, msg: warnings.append((kind, msg)), **args), warnings


def test_sanitize_and_hold_steps() -> None:
    assert sanitize(math.nan, 5.0) == (0.0, True) and sanitize(-9.0, 5.0) == (-5.0, False)
    assert hold_steps(1.0, [], MS, 1e-3) == ([(1.0, 1e-3)], 1.0)  # no arrival: one step of T, as in lockstep
    calls, held = hold_steps(1.0, [(250_000, 2.0), (250_000, 3.0), (MS, 4.0)], MS, 1e-3)
    assert calls == [(1.0, 250_000 * 1e-9), (3.0, 750_000 * 1e-9)] and held == 4.0


def test_a_period_splits_at_arrivals_and_counts_late_answers() -> None:
    hold, _ = _hold()
    arrivals = collections.deque(
        [(10 * MS + 300_000, 10, 5.0), (10 * MS + 800_000, 9, 6.0), (11 * MS + 1, 11, 0.0)]
    )
    calls = hold.period(10, 10 * MS, 11 * MS, arrivals)
    assert calls == [(0.0, 300_000 * 1e-9), (5.0, 500_000 * 1e-9), (6.0, 200_000 * 1e-9)] and hold.held == 6.0
    assert list(arrivals) == [(11 * MS + 1, 11, 0.0)]  # the next period's arrival stays queued
    assert (hold.counts["late"], hold.counts["missed"], hold.counts["timeouts"]) == (1, 0, 0)
    assert hold.trace_arrivals == [(10, 300_000, 10), (10, 800_000, 9)]
    hold.hold = "tick"  # from the tick on: the newest command over the whole period
    assert hold.period(11, 11 * MS, 12 * MS, arrivals) == [(0.0, 1e-3)] and hold.counts["missed"] == 0


def test_stale_answers_never_reach_the_physics_nor_feed_the_watchdog() -> None:
    hold, warnings = _hold()
    arrivals = collections.deque([(MS, 0, 3.0)])
    hold.period(0, 0, MS, arrivals)
    arrivals.append((10 * MS, 3, 7.0))  # 7 samples late > 5 ms timeout
    calls = hold.period(10, 10 * MS, 11 * MS, arrivals)
    assert calls == [(0.0, 1e-3)] and hold.counts["stale"] == 1  # and the watchdog zeroed the period
    assert [k for k, _ in warnings] == ["stale", "timeout"] and hold.trace_timeouts == [10]
    assert "stale torque_command for sample 3 ignored at sample 10" in warnings[0][1]


def test_non_finite_and_oversized_commands() -> None:
    hold, warnings = _hold()
    assert hold.period(0, 0, MS, collections.deque([(0, 0, math.inf)])) == [(0.0, 1e-3)]
    assert hold.counts["timeouts"] == 1  # a non-finite command is no valid command for the watchdog
    assert hold.period(1, MS, 2 * MS, collections.deque([(MS, 1, -1e9)])) == [(-20.0, 1e-3)]
    assert (hold.counts["nonfinite"], hold.counts["saturated"]) == (1, 1)
    assert [k for k, _ in warnings] == ["nonfinite", "saturated"]  # no timeout warning at sample 0


def test_a_timing_log_replays_the_run_it_logged(tmp_path) -> None:
    """A run driven through the hold by seeded arrival times, replayed from its saved log: the same states."""
    rng = np.random.default_rng(3)
    hold, _ = _hold(max_torque=5.0, command_timeout=0.003)
    plant, queue, states, torques = BallScrewPlant(), collections.deque(), [], {}
    n = 400
    for k in range(n):
        states.append(plant.state)
        torques[k] = 8.0 * math.sin(k / 20.0) - 4.0 * plant.state[1]
        if rng.random() > 0.1:  # answered, within [0, 2.5) periods; a tenth never
            queue.append((k * MS + int(rng.random() * 2.5 * MS), k, torques[k]))
            queue = collections.deque(sorted(queue))
        for u, dt in hold.period(k, k * MS, (k + 1) * MS, queue):
            plant.step(u, dt)
    log = hold.timing_log(n)
    log.save(tmp_path / "timing.npz")
    loaded = TimingLog.load(tmp_path / "timing.npz")
    assert loaded.samples == n and loaded.answered() <= set(torques) and len(loaded.timeouts) > 0
    again = replay(loaded, BallScrewPlant(), lambda j, _state: torques[j])
    np.testing.assert_array_equal(again, np.array(states))
