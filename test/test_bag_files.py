"""Bag files without ROS: BagWriter output read by two independent readers, drop counting, crash recovery."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from ballscrew_ros.bag import BagError, load, recover
from ballscrew_ros.bag.export import write_run
from ballscrew_ros.bag.stats import StampCounter
from ballscrew_ros.bag.writer import RECORDER_STATS_KEY, BagWriter, typestore
from ballscrew_ros.wire.cdr import stamp_ns as cdr_stamp_ns

pytestmark = pytest.mark.numeric

ROOT = Path(__file__).resolve().parents[1]
N = 1200
T_NS = 1_000_000


def signals(n: int = N) -> dict[str, np.ndarray]:
    k = np.arange(n, dtype=float)
    return {
        "t": k * 1e-3,
        "theta": 1e-3 * k + 0.25,
        "omega": np.sin(k),
        "theta_r": 2e-3 * k,
        "omega_r": np.cos(k),
        "alpha_r": -k,
        "u": 0.25 * k - 3.0,
        "effort": 0.5 * k,
    }


def make_bag(path: Path, n: int = N, **kwargs: object) -> dict[str, np.ndarray]:
    sig = signals(n)
    ctl = {
        "s": sig["theta"] + 1,
        "s_c": sig["theta"] + 2,
        "u_eq": -sig["u"],
        "u_switch": sig["omega"],
        "torque": sig["u"],
    }
    desc = {"controller": "csmc", "reference": {"type": "step", "amplitude_mm": 1.0, "start_time": 0.0}}
    write_run(path, sig["t"], sig["theta"], sig["theta_r"], sig["u"], omega=sig["omega"], omega_r=sig["omega_r"],
              alpha_r=sig["alpha_r"], effort=sig["effort"], controller_state=ctl, description=desc,
              **kwargs)  # fmt: skip
    return {**sig, **ctl}


def test_bag_is_rosbag2_v9_mcap_with_ros2msg_schemas_and_zstd_chunks(tmp_path: Path) -> None:
    make_bag(tmp_path / "b")
    meta = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["b.mcap"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts == {"/joint_states": N, "/reference": N, "/torque_command": N, "/controller_state": N,
                      "/run_description": 1}  # fmt: skip
    for topic in meta["topics_with_message_count"]:
        assert topic["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
    with (tmp_path / "b" / "b.mcap").open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert "float64[] position" in summary.schemas[1].data.decode()
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        assert len(summary.chunk_indexes) > 1  # bounded chunks (256 KiB, not one 1 MiB blob)
    stats = json.loads(meta["custom_data"][RECORDER_STATS_KEY])
    assert stats["missing"] == 0 and stats["messages"] == 4 * N + 1


def test_two_independent_readers_see_every_written_value(tmp_path: Path) -> None:
    sig = make_bag(tmp_path / "b")
    k = np.arange(N)
    # reader 1: rosbags AnyReader (typestore from the embedded definitions)
    got: dict[str, list] = {"js": [], "ref": [], "ctl": []}
    with AnyReader([tmp_path / "b"]) as reader:
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == "/joint_states":
                got["js"].append((msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, msg.position[0],
                                  msg.velocity[0], msg.effort[0]))  # fmt: skip
            elif conn.topic == "/reference":
                p = msg.points[0]
                got["ref"].append((p.positions[0], p.velocities[0], p.accelerations[0]))
            elif conn.topic == "/controller_state":
                got["ctl"].append(tuple(msg.position))
    js = np.array(got["js"])
    np.testing.assert_array_equal(js[:, 0], k * T_NS)
    np.testing.assert_array_equal(js[:, 1], sig["theta"])
    np.testing.assert_array_equal(js[:, 2], sig["omega"])
    np.testing.assert_array_equal(js[:, 3], sig["effort"])
    np.testing.assert_array_equal(np.array(got["ref"]), np.c_[sig["theta_r"], sig["omega_r"], sig["alpha_r"]])
    np.testing.assert_array_equal(np.array(got["ctl"]), np.c_[sig["s"], sig["s_c"], sig["u_eq"], sig["u_switch"],
                                                               sig["torque"]])  # fmt: skip
    # reader 2: mcap + mcap_ros2 (its own CDR decoder, from the schemas in the file)
    with (tmp_path / "b" / "b.mcap").open("rb") as f:
        decoded = make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(["/torque_command"])
        cmd = [(m.header.stamp.nanosec, m.effort[0]) for _, _, _, m in decoded]
    assert len(cmd) == N
    np.testing.assert_array_equal(np.array(cmd)[:, 1], sig["u"])
    # the library API gives the same arrays
    run = load(tmp_path / "b")
    np.testing.assert_array_equal(run.stamps_ns, k * T_NS)
    np.testing.assert_array_equal(run.t, k / 1000)
    np.testing.assert_array_equal(run.theta, sig["theta"])
    np.testing.assert_array_equal(run.u, sig["u"])
    np.testing.assert_array_equal(run.s_c, sig["s_c"])
    np.testing.assert_allclose(run.error, sig["theta"] - sig["theta_r"])
    assert run.controller == "csmc" and run.description["reference"]["type"] == "step"


def test_stamp_counter_finds_gaps_and_duplicates() -> None:
    c = StampCounter("/joint_states")
    for k in [0, 1, 2, 5, 6, 6, 7, 10]:
        c.add(k * T_NS)
    s = c.stats(received=8)
    assert (s.period_ns, s.expected, s.distinct_stamps, s.missing, s.duplicates) == (T_NS, 11, 7, 4, 1)


def test_cdr_stamp_is_read_without_deserializing() -> None:
    ts = typestore()
    Clock, Time = ts.types["rosgraph_msgs/msg/Clock"], ts.types["builtin_interfaces/msg/Time"]
    raw = ts.serialize_cdr(Clock(clock=Time(sec=12, nanosec=345)), "rosgraph_msgs/msg/Clock")
    assert cdr_stamp_ns(raw) == 12 * 10**9 + 345
    with pytest.raises(ValueError, match="too short"):
        cdr_stamp_ns(b"\x00\x01\x00\x00")


def test_writer_refuses_existing_path_and_bad_settings(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="exists"):
        BagWriter(tmp_path)
    with pytest.raises(ValueError, match="chunk_bytes"):
        BagWriter(tmp_path / "x", chunk_bytes=10)


@pytest.mark.parametrize("fraction", [0.15, 0.5, 0.999])
def test_killed_recording_is_recovered_from_complete_chunks(tmp_path: Path, fraction: float) -> None:
    sig = make_bag(tmp_path / "full", chunk_bytes=16 * 1024)
    src = tmp_path / "full" / "full.mcap"
    bag = tmp_path / "killed"
    bag.mkdir()
    data = src.read_bytes()
    (bag / "killed.mcap").write_bytes(data[: int(len(data) * fraction)])  # as a SIGKILL leaves it: no summary
    with pytest.raises(BagError, match="bag recover"):
        load(bag)
    report = recover(bag)
    assert report.messages > 0 and report.chunks >= 1 and report.dropped_bytes > 0
    run = load(bag)  # a valid bag again, in place
    m = run.t.size
    assert m >= 1 and report.topics["/joint_states"] == m
    np.testing.assert_array_equal(run.stamps_ns, np.arange(m) * T_NS)  # a gap-free prefix of the recording
    np.testing.assert_array_equal(run.theta, sig["theta"][:m])
    assert run.controller == "csmc"  # the run description survived
    assert (bag / "killed.mcap.damaged").exists()
    assert recover(bag).intact


def test_recover_cli_reports_and_fails_cleanly(tmp_path: Path) -> None:
    make_bag(tmp_path / "full", n=300, chunk_bytes=8 * 1024)
    bag = tmp_path / "k"
    bag.mkdir()
    data = (tmp_path / "full" / "full.mcap").read_bytes()
    (bag / "k.mcap").write_bytes(data[: len(data) - 100])
    cli = [sys.executable, "-m", "ballscrew_ros", "bag", "recover"]
    ok = subprocess.run([*cli, str(bag)], capture_output=True, text=True, cwd=ROOT, check=False)
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.startswith("recovered ") and "messages" in ok.stdout
    saved = int(ok.stdout.split()[1])
    assert saved == sum(load(bag).message_counts.values())
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "junk.mcap").write_bytes(b"not an mcap file at all")
    bad = subprocess.run([*cli, str(junk)], capture_output=True, text=True, cwd=ROOT, check=False)
    assert bad.returncode != 0 and "error:" in bad.stderr and "Traceback" not in bad.stderr
    shutil.rmtree(junk)
    assert math.isfinite(saved)


def test_namespaced_axis_is_found_and_selected(tmp_path: Path) -> None:
    sig = signals(50)
    write_run(tmp_path / "x", sig["t"], sig["theta"], sig["theta_r"], sig["u"], namespace="/x")
    run = load(tmp_path / "x")
    assert run.namespace == "/x" and run.t.size == 50
    np.testing.assert_array_equal(run.theta, sig["theta"])
    assert load(tmp_path / "x", namespace="x").namespace == "/x"
    with pytest.raises(BagError, match="no joint_states in namespace '/y'"):
        load(tmp_path / "x", namespace="/y")


def test_torque_of_an_unanswered_sample_is_what_the_plant_applied(tmp_path) -> None:
    """A realtime bag: samples the controller skipped (or the watchdog zeroed) have no finite command; the control
    input there is the torque the plant held over the period, the effort of the next state."""
    import numpy as np

    from ballscrew_ros.bag import load
    from ballscrew_ros.bag.export import write_run

    n = 10
    u = np.linspace(1.0, 2.0, n)
    u[[3, 4]] = np.nan
    effort = 10.0 + np.arange(n)  # effort of sample k = torque held over [t_k−1, t_k)
    write_run(tmp_path / "b", np.arange(n) / 1000, np.zeros(n), np.zeros(n), u, effort=effort)
    torque = load(tmp_path / "b").torque
    np.testing.assert_array_equal(torque[[3, 4]], effort[[4, 5]])
    keep = np.isfinite(u)
    np.testing.assert_array_equal(torque[keep], u[keep])
