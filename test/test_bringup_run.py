"""One run of the README's command, ``bringup --mode lockstep --live --record``, checked many ways (as
launch_testing checks one launch): the bag holds every sample from k = 0 and equals the offline loop, the summary's
figures are the bag's, the recorder lost nothing, the run description says what ran, every status was OK, the
plant's clock and the log times are the samples' times, and the live view served the run sample for sample."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import PYTHON, NodeProcess, domain_environment
from rosbags.highlevel import AnyReader
from test_live import Client, assert_equals_the_bag, served_url

from ballscrew_ros.analysis.bag_figures import run_figures
from ballscrew_ros.bag import load
from ballscrew_ros.bag.load import Run
from ballscrew_ros.bag.stats import drops_of
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.nodes.common import CLOCK_RATE_HZ
from ballscrew_ros.wire.cdr import stamp_ns as cdr_stamp_ns

CONTROLLER, DURATION, STEPS = "csmc", 2.0, 2000
CONTRACT = {"/joint_states", "/reference", "/torque_command", "/controller_state", "/clock"}
T_NS = 1_000_000


@pytest.fixture(scope="module")
def bringup_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Run, Client]:
    """(bringup's log, its bag, a live client that followed the whole run) of one lockstep bringup."""
    folder = tmp_path_factory.mktemp("bringup")
    bag = folder / "run"
    with domain_environment():
        command = ["bringup", "--mode", "lockstep", "--controller", CONTROLLER, "--duration", str(DURATION),
                   "--live", "-p", "live:port=0", "-p", "live:qos=reliable", "--record", str(bag)]  # fmt: skip
        proc = NodeProcess([PYTHON, "-m", "ballscrew_ros", *command], folder / "bringup.log", env=dict(os.environ))
        try:
            client = Client(served_url(proc), ["/joint_states", "/live/tracking"])
            assert proc.wait(120) == 0, proc.log()
        finally:
            proc.stop()
        client.close()
    return proc.log(), load(bag), client


def _k(stamps_ns: np.ndarray) -> np.ndarray:
    return np.rint(np.asarray(stamps_ns) / T_NS).astype(int)


@pytest.mark.ros
def test_the_bag_holds_the_run_from_the_first_sample_and_equals_the_offline_loop(bringup_run) -> None:
    """From k = 0 to the end, each sample once; a lockstep run does not wait for its recorder, so on a busy host
    the recorder may lose a sample, and then its drop report counts exactly what the bag lacks."""
    _, run, _ = bringup_run
    k = _k(run.stamps_ns)
    assert k[0] == 0 and k[-1] == STEPS and np.all(np.diff(k) > 0), k
    assert run.recorder_stats["topics"]["/joint_states"]["missing"] == STEPS + 1 - k.size
    offline = sim.run(CONTROLLER, SCENARIOS["step_1mm"], DURATION)
    inside = k < STEPS
    np.testing.assert_array_equal(run.x[inside], offline.x[k[inside]])
    answered = inside & np.isfinite(run.u)
    np.testing.assert_array_equal(run.u[answered], offline.torque[k[answered]])
    np.testing.assert_array_equal(run.s[answered], offline.s[k[answered]])
    assert np.isfinite(run.theta_r).sum() >= k.size - run.recorder_stats["topics"]["/reference"]["missing"]
    assert run_figures(run)["max_torque"] > 0


@pytest.mark.ros
def test_the_summary_prints_the_bags_figures(bringup_run) -> None:
    log, run, _ = bringup_run
    worst_um = np.nanmax(np.abs(run.error_m)) * 1e6  # at k = 0 (the step), which the bag holds (above)
    assert f"({STEPS + 1} samples)" in log, log
    assert f"max |e| {worst_um:.3f} µm" in log, (worst_um, log)


@pytest.mark.ros
def test_the_drop_report_counts_what_the_bag_lacks(bringup_run) -> None:
    log, run, _ = bringup_run
    stats: dict[str, Any] = run.recorder_stats["topics"]
    with AnyReader([Path(run.path)]) as reader:
        stamps = {t: set() for t in CONTRACT}
        for c, _, raw in reader.messages():
            if c.topic in stamps:
                stamps[c.topic].add(cdr_stamp_ns(raw))
    for topic in ("/joint_states", "/torque_command", "/controller_state"):
        got = stats[topic]
        assert got["first_stamp_ns"] == 0 and got["distinct_stamps"] == len(stamps[topic]), (topic, got)
        assert got["missing"] == got["expected"] - len(stamps[topic]), (topic, got)
    assert stats["/joint_states"]["expected"] == STEPS + 1, stats["/joint_states"]
    assert f"drops: {drops_of(stats)}" in log, log  # bringup's line says what the bag's metadata says
    # the reference comes in chunks of 50 setpoints, one point per sample: a chunk or two more at most
    assert run.message_counts["/reference"] <= math.ceil((STEPS + 1) / 50) + 2, run.message_counts


@pytest.mark.ros
def test_the_run_description_says_what_ran(bringup_run) -> None:
    _, run, _ = bringup_run
    assert run.controller == CONTROLLER
    described = run.description
    assert described["reference"]["type"] == "step", described
    assert described["reference"]["amplitude_mm"] == 1.0, described
    metadata = (Path(run.path) / "metadata.yaml").read_text()
    assert "ballscrew_ros.run_description" in metadata and json.dumps(described["reference"]["type"]) in metadata


@pytest.mark.ros
def test_every_status_of_the_run_was_ok(bringup_run) -> None:
    _, run, _ = bringup_run
    with AnyReader([Path(run.path)]) as reader:
        connections = [c for c in reader.connections if c.topic == "/diagnostics"]
        statuses = [st for c, _, raw in reader.messages(connections=connections)
                    for st in reader.deserialize(raw, c.msgtype).status]  # fmt: skip
    names = {st.name for st in statuses}
    assert {"/plant", "/controller"} <= names, names
    ok = 0  # diagnostic_msgs/DiagnosticStatus OK
    assert {(st.level, st.hardware_id) for st in statuses} == {(ok, "/")}, {
        (st.name, st.level, st.message) for st in statuses if st.level != ok}  # fmt: skip
    assert "finished" in {st.message for st in statuses if st.name == "/plant"}


@pytest.mark.ros
def test_the_live_view_served_the_run_it_recorded(bringup_run) -> None:
    _, run, client = bringup_run
    assert_equals_the_bag(client, run, "", at_least=STEPS)


@pytest.mark.ros
def test_the_clock_and_the_log_times_are_the_samples_times(bringup_run) -> None:
    _, run, _ = bringup_run
    with AnyReader([Path(run.path)]) as reader:
        messages = [(c.topic, log_time, raw) for c, log_time, raw in reader.messages()]
        clock = [reader.deserialize(raw, "rosgraph_msgs/msg/Clock") for t, _, raw in messages if t == "/clock"]
    # the plant's /clock, and only it: every 10th sample (clock_rate_hz 100), t = 0 included, each once
    every = round(1000 / CLOCK_RATE_HZ)
    ticks = [m.clock.sec * 10**9 + m.clock.nanosec for m in clock]
    assert ticks[0] == 0 and ticks == sorted(set(ticks)), ticks[:5]
    assert set(ticks) <= set(np.arange(0, STEPS + 1, every) * T_NS)
    assert len(ticks) == STEPS // every + 1 - run.recorder_stats["topics"].get("/clock", {}).get("missing", 0)
    # sim time (the recorder's default): the log time of a stamped message is its stamp, exactly
    stamped = [(t, log_time, cdr_stamp_ns(raw)) for t, log_time, raw in messages if t in CONTRACT]
    assert {t for t, _, _ in stamped} == CONTRACT
    assert all(log_time == stamp for _, log_time, stamp in stamped)
