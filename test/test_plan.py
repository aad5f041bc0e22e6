"""The recorder's plan without ROS: contract topics per axis, reader depths, discovery filter, log times, the run
descriptions (periods of the stamped topics and of /clock) and the command line — with a real BagWriter."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import pytest

from ballscrew_ros.bag.load import load
from ballscrew_ros.bag.plan import (
    DESCRIPTION_DEPTH,
    READER_DEPTH,
    RecordingPlan,
    contract_topics,
    parse_args,
    reader_depth,
)
from ballscrew_ros.bag.writer import RUN_DESCRIPTION_KEY, BagWriter
from ballscrew_ros.wire.cdr import encode_joint_state
from ballscrew_ros.wire.topics import CLOCK, CONTRACT, JOINT_STATES, RUN_DESCRIPTION, TopicSpec, resolve

MS = 1_000_000


def test_contract_topics_per_axis_and_reader_depths() -> None:
    names = ("joint_states", "reference", "torque_command", "controller_state", "/clock", "run_description")
    assert [t for t, _ in contract_topics(lambda n: resolve(n, "/x"))] == [resolve(n, "/x") for n in names]
    topics = [t for t, _ in contract_topics(resolve, ["x", "/y/"])]
    assert topics[:6] == [f"/x/{s.name.lstrip('/')}" for s in CONTRACT] and topics[10] == "/y/clock"
    with pytest.raises(ValueError, match="axis namespace"):
        contract_topics(resolve, ["1x"])
    assert reader_depth(JOINT_STATES) == READER_DEPTH and reader_depth(RUN_DESCRIPTION) == DESCRIPTION_DEPTH


def test_discovery_stays_within_the_recorded_axes(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "bag", threaded=False) as writer:
        plan = RecordingPlan(writer, "/", ["x"], sim_time=True)
        assert plan.prefixes == ("/x/",)
        assert plan.discoverable("/x/diagnostics", ["diagnostic_msgs/msg/DiagnosticArray"], {})
        assert not plan.discoverable("/x/diagnostics", ["a/msg/A"], {"/x/diagnostics": None})  # known
        assert not plan.discoverable("/y/diagnostics", ["a/msg/A"], {})  # another axis
        assert not plan.discoverable("/x/two", ["a/msg/A", "b/msg/B"], {})  # of two types
        assert not plan.discoverable("/x/move/_action/status", ["a/msg/A"], {})
        assert RecordingPlan(writer, "/ns", None, True).prefixes == ("/ns/",)


def test_log_times_descriptions_and_the_bag(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "bag", threaded=False) as writer:
        plan = RecordingPlan(writer, "/", None, sim_time=True)
        for topic, spec in contract_topics(resolve):
            plan.add(topic, spec, reliable=True)
        assert plan.gate_topics(plan.gate_streams()) == ["/joint_states"]
        described: list[bytes] = []
        state, desc = plan.callback("/joint_states"), plan.callback("/run_description", described.append)
        for k in range(5):
            state(encode_joint_state(k * 2 * MS, ["screw"], [0.0], [0.0], [0.0]))
        assert plan.sim_now == [8 * MS] and plan.received == [5]
        assert plan.log_time(RUN_DESCRIPTION)(b"") == 8 * MS  # unstamped: the latest simulated time
        assert 0 < RecordingPlan(writer, "/", None, sim_time=False).log_time(JOINT_STATES)(b"")  # wall clock
        text = json.dumps({"node": "plant", "rate_hz": 500.0, "clock_rate_hz": 100.0})
        cdr = b"\x00\x01\x00\x00" + struct.pack("<I", len(text) + 1) + text.encode() + b"\x00"  # std_msgs/String
        desc(cdr)
        assert described == [cdr] and plan.received == [6]
        assert plan.describe(text, "/x/run")
        assert not plan.describe("not json", "/run_description")
        assert plan.clock_rate == 100.0 and list(plan.descriptions) == ["/x:plant"]
        assert writer._counters[plan.readers["/joint_states"].handle].period_ns == 2 * MS
        assert writer._counters[plan.readers[resolve(CLOCK.name)].handle].period_ns == 10 * MS
        plan.finish()
        assert json.loads(writer.custom_data[RUN_DESCRIPTION_KEY])[0]["namespace"] == "/x"
    assert len(load(tmp_path / "bag").theta) == 5


def test_command_line(tmp_path: Path) -> None:
    args = parse_args(["-o", str(tmp_path / "b"), "--axes", "x", "y", "--gate"], "recorder")
    assert args.axes == ["x", "y"] and args.gate and args.executor == "events" and args.chunk_kib == 256
    with pytest.raises(SystemExit):
        parse_args(["-o", str(tmp_path)])  # exists already
    with pytest.raises(SystemExit):
        parse_args(["-o", str(tmp_path / "c"), "--chunk-seconds", "0"])
    assert TopicSpec("/a", "std_msgs/msg/String").stamped  # a discovered topic is registered unstamped
