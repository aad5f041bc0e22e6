"""Bags and recorders under faults: a live bag, k = 0 counting, a full disk, a recovered bag's report, a
read-only output folder, garbage metadata. Real recorder processes over real DDS, real file systems (tmpfs), and
every bag read back with the independent ``mcap`` reader. Each test's ``fault`` marker is its fault-matrix row
(test/fault_matrix.py)."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from conftest import wait_until
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from test_bag_files import make_bag
from test_recorder import TOPICS, FakeGraph, _expected

from ballscrew_ros.bag import load
from ballscrew_ros.bag.recover import read_complete

ROOT = Path(__file__).resolve().parents[1]
T_NS = 1_000_000
ROOT_USER = os.geteuid() == 0


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "ballscrew_ros", *args], capture_output=True, text=True, cwd=ROOT,
                          check=False, timeout=120)  # fmt: skip


def _one_error_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in stderr, stderr
    return lines[0]


def _mcap_counts(mcap: Path) -> dict[str, int]:
    """Messages per topic of a finalized .mcap, counted by reading every message (mcap's own reader)."""
    counts: dict[str, int] = {}
    with mcap.open("rb") as f:
        for _, channel, _ in make_reader(f).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def _metadata_counts(bag: Path) -> dict[str, int]:
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
            if t["message_count"]}  # fmt: skip


def _stamps(mcap: Path, topic: str) -> list[int]:
    with mcap.open("rb") as f:
        decoded = make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=[topic])
        return sorted({m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, _, _, m in decoded})


def _publish(graph: FakeGraph, n: int, skip: dict[str, set[int]] | None = None) -> None:
    """The contract's streams for k = 0 … n-1 at 1 kHz, leaving out ``skip[topic]`` samples of a topic."""
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    skip = skip or {}
    t0 = time.monotonic()
    for k in range(n):
        x = _expected(k)
        stamp = Time(sec=(k * T_NS) // 10**9, nanosec=(k * T_NS) % 10**9)
        js = JointState(name=["screw"], position=[x["theta"]], velocity=[x["omega"]], effort=[x["effort"]])
        point = JointTrajectoryPoint(positions=[x["theta_r"]], velocities=[x["omega_r"]],
                                     accelerations=[x["alpha_r"]])  # fmt: skip
        ref = JointTrajectory(joint_names=["screw"], points=[point])
        cmd = JointState(name=["screw"], effort=[x["u"]])
        ctl = JointState(name=["s", "s_c", "u_eq", "u_switch", "torque"], position=x["ctl"])
        for msg in (js, ref, cmd, ctl):
            msg.header.stamp = stamp
        for name, msg in zip(TOPICS, (js, ref, cmd, ctl, Clock(clock=stamp)), strict=True):
            if k not in skip.get(name, ()):
                graph.pubs[name].publish(msg)
        delay = t0 + (k + 1) / 1000 - time.monotonic()
        if delay > 0:
            time.sleep(delay)


def _mount_tmpfs(where: Path, *options: str) -> Iterator[Path]:
    where.mkdir()
    mount = ["mount", "-t", "tmpfs", "-o", ",".join(options), "tmpfs", str(where)]
    done = subprocess.run(mount, capture_output=True, check=False)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs ({done.stderr.decode().strip()})")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A real 1 MiB file system (tmpfs), so a recorder fills it in a few seconds."""
    if not ROOT_USER:
        pytest.skip("mounting a small tmpfs needs root")
    yield from _mount_tmpfs(tmp_path / "disk", "size=1m")


@pytest.fixture
def read_only_folder(tmp_path: Path) -> Iterator[Path]:
    """A folder nobody may write into: a read-only tmpfs for root (who ignores modes), mode 555 for the others."""
    if ROOT_USER:
        yield from _mount_tmpfs(tmp_path / "ro", "ro,size=64k")
        return
    folder = tmp_path / "ro"
    folder.mkdir(mode=0o555)
    yield folder
    folder.chmod(0o755)


@pytest.mark.ros
@pytest.mark.fault(
    "live bag",
    happens="`bag recover` on a bag still being recorded is refused in one line and renames nothing (and"
    " `bag info` says it is being recorded, by which pid); the recorder then closes it with every message",
    counted="metadata counts = the .mcap's",
)
def test_recover_refuses_a_live_bag(start_node, ros_node, tmp_path: Path) -> None:
    """A bag being recorded: recover and info refuse it and leave it untouched; its recorder then closes it
    whole."""
    n = 3000
    bag = tmp_path / "bag"
    rec = start_node("recorder", "-o", str(bag), "--chunk-seconds", "0.2")
    graph = FakeGraph(ros_node)
    graph.wait_for_recorder()
    publisher = threading.Thread(target=_publish, args=(graph, n))
    publisher.start()
    mcap = bag / "bag.mcap"
    assert wait_until(lambda: len(read_complete(mcap)[2]) > 500, 20, interval=0.1)
    out = _cli("bag", "recover", str(bag))
    line = _one_error_line(out.stderr)
    assert out.returncode != 0 and "being recorded" in line and "recording pid" in line, line
    assert sorted(p.name for p in bag.iterdir()) == ["bag.mcap", "recording.lock"]
    assert not any(p.name.startswith(".bag") for p in tmp_path.iterdir())  # no half-built copy left
    info = _cli("bag", "info", str(bag))  # a live bag is said to be recorded, not crashed
    line = _one_error_line(info.stderr)
    assert info.returncode != 0 and "being recorded" in line and "recording pid" in line, line
    publisher.join()
    graph.wait_delivered()
    rec.signal(signal.SIGINT)
    assert rec.wait(20) == 0, rec.log()
    assert sorted(p.name for p in bag.iterdir()) == ["bag.mcap", "metadata.yaml"]  # the lock is gone
    counts = _mcap_counts(mcap)
    assert counts == _metadata_counts(bag)
    assert {t: counts["/" + t.lstrip("/")] for t in TOPICS} == {t: n for t in TOPICS}
    again = _cli("bag", "recover", str(bag))
    assert again.returncode == 0 and "intact" in again.stdout, again.stdout + again.stderr


@pytest.mark.ros
@pytest.mark.fault(
    "samples missing from k = 0",
    happens="a stream whose first samples never reach the recorder is counted from k = 0 (its stats, `bag info`,"
    " --json); the committed sample bags hold every stamped topic from k = 0 without a gap",
    counted="samples missing before the first one received, as missing from k = 0 of the run",
)
def test_recorder_counts_missing_samples_from_k0(start_node, ros_node, tmp_path: Path) -> None:
    """The 40 samples of a stream sent before its first recorded one are missing, in the recorder's stats, bag
    info and --json; the sample bags miss none."""
    n, late = 600, 40
    bag = tmp_path / "bag"
    rec = start_node("recorder", "-o", str(bag))
    graph = FakeGraph(ros_node)
    graph.wait_for_recorder()
    _publish(graph, n, skip={"controller_state": set(range(late))})
    graph.wait_delivered()
    rec.signal(signal.SIGINT)
    assert rec.wait(20) == 0, rec.log()
    assert _stamps(bag / "bag.mcap", "/controller_state")[0] == late * T_NS  # what the bag holds (mcap reader)
    ctl = load(bag).recorder_stats["topics"]["/controller_state"]
    assert (ctl["expected"], ctl["missing"], ctl.get("before_first")) == (n, late, late), ctl
    info = _cli("bag", "info", str(bag))
    row = ["/controller_state", "messages", str(n), str(n - late), str(late), str(late), f"{(n - 1) / 1000:.3f}"]
    assert any(line.split()[:7] == row for line in info.stdout.splitlines()), info.stdout
    gaps = json.loads(_cli("bag", "info", str(bag), "--json").stdout)["recording"]["topics"]["/controller_state"]
    got = (gaps["expected"], gaps["received_stamps"], gaps["missing"], gaps["before_first"])
    assert got == (n, n - late, late, late), gaps
    for sample in sorted((ROOT / "bags" / "samples").glob("step_1mm_*")):
        mcap = next(sample.glob("*.mcap"))
        for topic in ("/joint_states", "/torque_command", "/controller_state"):
            stamps = _stamps(mcap, topic)
            assert stamps == [k * T_NS for k in range(len(stamps))] and len(stamps) >= 2001, (sample, topic)
        stats = load(sample).recorder_stats
        firsts = {s.get("first_stamp_ns") for s in stats["topics"].values()}
        assert stats["missing"] == 0 and firsts <= {None, 0}, stats


@pytest.mark.ros
@pytest.mark.fault(
    "full disk",
    happens="a recorder that fills its disk stops with one error line and exit 1, its bag closed at the last"
    " complete chunk; `bag recover` on the full disk: one line",
    counted="gap-free from k = 0, metadata = the .mcap's",
)
def test_recorder_survives_a_full_disk(start_node, ros_node, small_disk: Path, tmp_path: Path) -> None:
    """A recorder on a 1 MiB tmpfs ends in one line with a readable bag; recover on the full disk changes
    nothing."""
    bag = small_disk / "bag"
    rec = start_node("recorder", "-o", str(bag), "--no-compress", "--chunk-kib", "16")
    graph = FakeGraph(ros_node)
    graph.wait_for_recorder()
    stop = threading.Event()

    def publish() -> None:
        while not stop.is_set() and rec.poll() is None:
            _publish(graph, 500)  # stamps repeat every 0.5 s: the disk fills anyway

    publisher = threading.Thread(target=publish)
    publisher.start()
    try:
        code = rec.wait(60)
    finally:
        stop.set()
        publisher.join()
    log = rec.log()
    errors = [line for line in log.splitlines() if line.startswith("error: ")]
    assert code == 1 and len(errors) == 1 and "Traceback" not in log, log
    assert "No space left on device" in errors[0] and "last complete chunk" in errors[0], errors
    mcap = bag / "bag.mcap"
    counts = _mcap_counts(mcap)
    assert counts == _metadata_counts(bag) and counts["/joint_states"] >= 500, counts
    assert _stamps(mcap, "/joint_states") == [k * T_NS for k in range(500)]
    assert not (bag / "recording.lock").exists()
    # a killed recording on the same disk, then the disk filled to the last byte: recover cannot write
    killed = small_disk / "killed"
    killed.mkdir()
    data = mcap.read_bytes()
    (killed / "killed.mcap").write_bytes(data[:100_000])  # a few complete 16 KiB chunks and a torn one
    with (small_disk / "filler").open("wb", buffering=0) as f, pytest.raises(OSError, match="No space"):
        while True:
            f.write(b"\0" * 4096)
    before = hashlib.sha256((killed / "killed.mcap").read_bytes()).hexdigest()
    out = _cli("bag", "recover", str(killed))
    line = _one_error_line(out.stderr)
    assert out.returncode != 0 and "No space left on device" in line, line
    assert [p.name for p in killed.iterdir()] == ["killed.mcap"]
    assert hashlib.sha256((killed / "killed.mcap").read_bytes()).hexdigest() == before
    assert sorted(p.name for p in small_disk.iterdir()) == ["bag", "filler", "killed"]


@pytest.mark.ros
@pytest.mark.fault(
    "recovered bag",
    happens="`bag info` on a recovered bag claims no recording time (the recovery's is not the recording's)",
    counted="the controller's unanswered samples apart from drops (0)",
)
def test_bag_info_of_a_recovered_bag(start_node, ros_node, tmp_path: Path) -> None:
    """The bag of a SIGKILLed recorder, recovered: its info says the wall time is unknown (null in --json), drops
    0, and counts the unanswered samples apart."""
    n = 800
    skipped = set(range(100, 200, 10))
    bag = tmp_path / "bag"
    rec = start_node("recorder", "-o", str(bag), "--chunk-seconds", "0.2")
    graph = FakeGraph(ros_node)
    graph.wait_for_recorder()
    _publish(graph, n, skip={"torque_command": skipped, "controller_state": skipped})
    mcap = bag / "bag.mcap"
    assert wait_until(lambda: len(read_complete(mcap)[2]) == 5 * n + 1 - 2 * len(skipped), 30, interval=0.2)
    rec.signal(signal.SIGKILL)
    assert rec.wait(10) == -signal.SIGKILL
    assert _cli("bag", "recover", str(bag)).returncode == 0
    stamps = _stamps(mcap, "/torque_command")  # the recovered bag, read by mcap
    assert set(range(n)) - {s // T_NS for s in stamps} == skipped and len(_stamps(mcap, "/joint_states")) == n
    out = _cli("bag", "info", str(bag))
    assert out.returncode == 0, out.stderr
    assert "drops: 0" in out.stdout, out.stdout
    assert f"torque_command {len(skipped)}, controller_state {len(skipped)}" in out.stdout, out.stdout
    recording = next(line for line in out.stdout.splitlines() if line.startswith("recording:"))
    assert "wall time is unknown" in recording and "of wall time" not in recording, out.stdout
    assert json.loads(_cli("bag", "info", str(bag), "--json").stdout)["recording"]["wall_s"] is None


@pytest.mark.fault("hostile command-line value")
def test_recorder_refuses_a_read_only_output_folder(read_only_folder: Path) -> None:
    """`recorder -o` into a read-only folder: one error line and exit 2 before any ROS work"""
    t0 = time.monotonic()
    out = _cli("recorder", "-o", str(read_only_folder / "bag"))
    line = _one_error_line(out.stderr)
    assert out.returncode == 2 and "cannot write in" in line and str(read_only_folder) in line, line
    assert time.monotonic() - t0 < 20 and not (read_only_folder / "bag").exists()


@pytest.mark.fault("misleading message")
def test_recover_rebuilds_garbage_metadata_of_an_intact_mcap(tmp_path: Path) -> None:
    """`bag recover` on an intact .mcap with garbage (or lying) metadata.yaml rebuilds it from the .mcap, which it
    leaves untouched, and `analyze` then reads the bag"""
    bag = tmp_path / "bag"
    make_bag(bag, n=400)
    mcap = bag / "bag.mcap"
    digest = hashlib.sha256(mcap.read_bytes()).hexdigest()
    good = _metadata_counts(bag)
    for garbage in ("{not: [yaml", _lying_metadata(bag)):
        (bag / "metadata.yaml").write_text(garbage)
        if garbage.startswith("{not"):
            assert "bag recover" in _cli("analyze", str(bag)).stderr  # analyze names the cure
        out = _cli("bag", "recover", str(bag))
        assert out.returncode == 0 and "metadata.yaml rebuilt" in out.stdout, out.stdout + out.stderr
        assert _metadata_counts(bag) == _mcap_counts(mcap) == good
        assert hashlib.sha256(mcap.read_bytes()).hexdigest() == digest
        assert (bag / "metadata.yaml.damaged").read_text() == garbage
        assert _cli("analyze", str(bag)).returncode == 0
        assert "intact" in _cli("bag", "recover", str(bag)).stdout
        (bag / "metadata.yaml.damaged").unlink()


def _lying_metadata(bag: Path) -> str:
    """The bag's metadata.yaml with every count multiplied by 15 (as a recovery under a live writer left it)."""
    meta: Any = yaml.safe_load((bag / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    info["message_count"] *= 15
    for topic in info["topics_with_message_count"]:
        topic["message_count"] *= 15
    return yaml.safe_dump(meta)
