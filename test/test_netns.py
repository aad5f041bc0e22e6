"""Plant in one network namespace, controller + reference + recorder in another, joined by a veth pair: Fast DDS
discovery and the 1 kHz streams cross the veth (UDP only: shared memory is switched off, and the veth counters
must show the traffic), the lockstep loop closes, and the recorded step response equals ``sim.simulate`` bit
for bit. Addresses exist only inside the two namespaces the test creates; they are deleted whatever happens.
Skipped, with the reason, only where network namespaces cannot be created (not root, no ``ip``)."""

from __future__ import annotations

import os
import shutil
import subprocess
import uuid
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from conftest import PYTHON, NodeProcess, wait_until

from ballscrew_ros.bag import load
from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import Step

pytestmark = pytest.mark.ros
DURATION = 0.3  # s simulated (300 samples)
ADDR = {"plant": "10.77.0.1", "ctrl": "10.77.0.2"}


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=30)


class TwoHosts:
    """Two network namespaces ``plant`` and ``ctrl`` with a veth pair 10.77.0.1/24 ↔ 10.77.0.2/24."""

    def __init__(self) -> None:
        tag = uuid.uuid4().hex[:6]
        self.ns = {"plant": f"bsr-{tag}-p", "ctrl": f"bsr-{tag}-c"}
        self.dev = {"plant": f"bsr{tag}p", "ctrl": f"bsr{tag}c"}
        self.created: list[str] = []

    def __enter__(self) -> TwoHosts:
        try:
            for side in ("plant", "ctrl"):
                _ip("netns", "add", self.ns[side])
                self.created.append(self.ns[side])
            _ip("link", "add", self.dev["plant"], "netns", self.ns["plant"], "type", "veth",
                "peer", "name", self.dev["ctrl"], "netns", self.ns["ctrl"])  # fmt: skip
            for side in ("plant", "ctrl"):
                ns, dev = self.ns[side], self.dev[side]
                _ip("-n", ns, "link", "set", "lo", "up")
                _ip("-n", ns, "addr", "add", f"{ADDR[side]}/24", "dev", dev)
                _ip("-n", ns, "link", "set", dev, "up")
                _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)  # SPDP multicast out of the veth
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        for ns in self.created:  # deleting a namespace deletes its end of the veth, and so the pair
            _ip("netns", "del", ns, check=False)
        self.created.clear()

    def bytes_received(self, side: str) -> int:
        out = _ip("-n", self.ns[side], "-s", "-j", "link", "show", self.dev[side]).stdout
        import json

        return int(json.loads(out)[0]["stats64"]["rx"]["bytes"])

    def start(self, side: str, log: Path, command: str, *args: str, env: dict[str, str]) -> NodeProcess:
        argv = ["ip", "netns", "exec", self.ns[side], PYTHON, "-m", "ballscrew_ros", command, *args]
        return NodeProcess(argv, log, env=env)


@pytest.fixture
def hosts() -> Iterator[TwoHosts]:
    if shutil.which("ip") is None:
        pytest.skip("no `ip` command (iproute2): cannot create network namespaces")
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root (CAP_SYS_ADMIN); not root here")
    probe = f"bsr-probe-{uuid.uuid4().hex[:6]}"
    res = _ip("netns", "add", probe, check=False)
    if res.returncode != 0:
        pytest.skip(f"`ip netns add` failed here: {res.stderr.strip()}")
    _ip("netns", "del", probe, check=False)
    with TwoHosts() as h:
        yield h


@pytest.mark.parametrize("discovery", ["defaults", "static_peers"])
def test_loop_closes_across_namespaces(discovery: str, hosts: TwoHosts, ros_domain: int, tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_AUTOMATIC_DISCOVERY", "ROS_STATIC"))}
    env["ROS_DOMAIN_ID"] = str(ros_domain)
    env["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"  # no shared memory: /dev/shm is common to both namespaces
    peers = {"plant": env.copy(), "ctrl": env.copy()}
    if discovery == "static_peers":
        for side, other in (("plant", "ctrl"), ("ctrl", "plant")):
            peers[side]["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # no multicast: only the named peer
            peers[side]["ROS_STATIC_PEERS"] = ADDR[other]
    bag = tmp_path / "bag"
    ctrl_nodes = (  # in the ``ctrl`` namespace; the plant in ``plant``
        NodeSpec("recorder", args=("-o", str(bag), "--gate"), gate=True),  # the plant waits for its readers
        NodeSpec("controller", {"controller": "smc", "use_sim_time": True}),
        NodeSpec("reference", {"type": "step", "amplitude_mm": 1.0, "use_sim_time": True}),
    )
    plant_node = NodeSpec("plant", {"mode": "lockstep", "duration": DURATION})
    *ctrl_side, plant_spec = GraphSpec((*ctrl_nodes, plant_node)).gated()  # the gates of the whole graph
    procs: list[NodeProcess] = []
    try:
        for node in ctrl_side:
            procs.append(hosts.start("ctrl", tmp_path / f"{node.label}.log", *node.command(), env=peers["ctrl"]))
        # the controller side is up first; the plant starts the loop once the recorder's readers have matched
        # every stream on their own side (its gate)
        assert wait_until(lambda: "controller: smc" in procs[1].log(), 60), procs[1].log()
        plant = hosts.start("plant", tmp_path / "plant.log", *plant_spec.command(), env=peers["plant"])
        procs.insert(0, plant)
        code = plant.wait(90)
        logs = "\n".join(f"--- {p.log_path.name}\n{p.log()[-3000:]}" for p in procs)
        assert code == 0, logs
        for p in procs[1:]:
            assert p.poll() is None, logs  # the controller side is still up
        assert procs[1].stop() == 0, procs[1].log()
    finally:
        for p in reversed(procs):
            p.stop()
    # the streams went over the veth: ≥ 300 joint_states samples into the controller's namespace, 300 commands
    # back into the plant's (each RTPS datagram of a JointState sample is > 100 bytes; measured ~480 kB / 160 kB)
    assert hosts.bytes_received("ctrl") > 300 * 100 and hosts.bytes_received("plant") > 300 * 100
    run = load(bag)
    n = round(DURATION * 1000)
    offline = sim.run("smc", Step(amplitude_mm=1.0), DURATION)
    np.testing.assert_array_equal(run.stamps_ns[: n + 1], np.arange(n + 1) * 1_000_000)
    np.testing.assert_array_equal(run.theta[:n], offline.theta)
    # torque_command: the controller's gate counts the recorder's reader once the controller's writer has matched
    # it; the reader's own side of the match may still come a few samples late. Every command it did record
    # equals the offline one
    got = ~np.isnan(run.u[:n])
    assert got[n // 2 :].all(), np.nonzero(~got)[0]
    np.testing.assert_array_equal(run.u[:n][got], offline.torque[got])
    # the step response: the table moved most of the way to the 1 mm setpoint in 0.3 s
    x_final = run.theta[n] * 1.5923e-3
    assert 0.9e-3 < x_final < 1.2e-3, x_final
