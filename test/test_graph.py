"""Graph specs: start gates derived from who listens to what, argv, the bringup graph, and a bringup that
records its own run from the first sample."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from ballscrew_ros.cli import bringup
from ballscrew_ros.graph.axes import Axis, circle_axes, recorded_graph
from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import SCENARIOS, Step


def gates(nodes: tuple[NodeSpec, ...]) -> dict[str, dict[str, int]]:
    keys = ("wait_for_subscribers", "wait_for_diag_subscribers")
    return {n.label: {k: n.params[k] for k in keys if k in n.params} for n in nodes}


def test_a_recorded_axis_waits_for_its_recorder_and_the_recorder_gate(tmp_path: Path) -> None:
    axis = Axis("x", "smc", Step(amplitude_mm=1.0), 1.0, tmp_path / "bag")
    got = gates(recorded_graph([axis]).gated())
    # joint_states: controller, recorder + its gate (the reference follows /clock); torque_command: plant, recorder
    assert got["x.plant"] == {"wait_for_subscribers": 3}
    assert got["x.controller"] == {"wait_for_subscribers": 2, "wait_for_diag_subscribers": 1}
    assert got["x.reference"] == {"wait_for_subscribers": 2}
    assert got["recorder_bag"] == {}


def test_bringup_gates_count_the_graph_and_a_recorder_of_its_own_not_the_monitor(tmp_path: Path) -> None:
    plain = gates(bringup.overrides(bringup.graph(bringup.parse_args([])), []))
    assert plain["plant"] == {"wait_for_subscribers": 1}  # the controller (the reference follows /clock)
    assert plain["controller"] == {"wait_for_subscribers": 1, "wait_for_diag_subscribers": 0}
    assert plain["reference"] == {"wait_for_subscribers": 1}  # the controller
    recorded = bringup.graph(bringup.parse_args(["--record", str(tmp_path / "bag")]))
    got = gates(bringup.overrides(recorded, []))
    assert got["plant"] == {"wait_for_subscribers": 3}
    assert got["controller"] == {"wait_for_subscribers": 2, "wait_for_diag_subscribers": 1}
    assert got["reference"] == {"wait_for_subscribers": 2}
    # a user's -p comes last
    over = bringup.overrides(recorded, ["plant:wait_for_subscribers=0"])
    assert over[0].params["wait_for_subscribers"] == "0"
    with pytest.raises(SystemExit, match="NODE:NAME=VALUE"):
        bringup.overrides(recorded, ["nobody:x=1"])


def test_circle_graph_has_one_recorder_per_circle_and_axes_in_their_namespaces(tmp_path: Path) -> None:
    axes = circle_axes("fsmc", 1.0, [0.5, 1.0], tmp_path, settle_turns=0.5)
    nodes = recorded_graph(axes, domain_per_bag=True).gated()
    recorders = [n for n in nodes if n.executable == "recorder"]
    assert [n.label for n in recorders] == [
        f"recorder_fsmc_{c}" for c in ("cw_0p5hz", "ccw_0p5hz", "cw_1hz", "ccw_1hz")
    ]
    assert {n.group for n in nodes} == {n.group for n in recorders}  # one DDS domain per bag
    plant = next(n for n in nodes if n.label == "cw_1hz.y.plant")
    assert plant.command()[-4:] == ["-r", "__ns:=/cw_1hz/y", "-r", "/clock:=/cw_1hz/y/clock"]
    assert gates((plant,))[plant.label] == {"wait_for_subscribers": 3}
    assert plant.params["thread_priority"] == 0  # lockstep: normal scheduling


def test_an_axis_starts_on_the_reference_as_the_offline_loop_does(tmp_path: Path) -> None:
    ref = SCENARIOS["sine_5mm"]
    axis = Axis("s", "fsmc", ref, 0.1, tmp_path / "bag")
    s0 = sim.initial_state(ref)
    assert (axis.plant_params(False)["theta0"], axis.controller_params()["z_hat0"]) == (s0.theta, s0.z_hat)
    offline = sim.run("fsmc", ref, 0.001, start_on_reference=True)
    assert offline.theta[0] == s0.theta and offline.z[0] == s0.z
    step = Axis("t", "smc", SCENARIOS["step_1mm"], 0.1, tmp_path / "b")
    assert {k: step.plant_params(False)[k] for k in ("theta0", "omega0", "z0")} == dict.fromkeys(
        ("theta0", "omega0", "z0"), 0.0
    )


def test_graph_names_must_be_distinct() -> None:
    with pytest.raises(ValueError, match="distinct"):
        GraphSpec((NodeSpec("plant"), NodeSpec("plant")))
    with pytest.raises(ValueError, match="namespace"):
        NodeSpec("plant", namespace="1x")


@pytest.mark.ros
@pytest.mark.slow  # two bringups end to end
def test_a_recorder_beside_bringup_leaves_its_summary_unchanged(start_node, tmp_path: Path) -> None:
    """An extra subscriber (a recorder started by hand) never opens a start gate in place of bringup's monitor:
    the gates name the graph's own subscribers, so the summary sees every sample from k = 0. The recorder beside
    records the run to its end, and its drop report counts what its bag lacks (a volatile reader misses what
    comes before it has matched the writer on its own side, which a busy host can delay past k = 0)."""
    from conftest import wait_until

    from ballscrew_ros.bag import load

    beside = start_node("recorder", "-o", str(tmp_path / "beside"), "--thread-priority", "0")
    assert wait_until(lambda: "recording" in beside.log(), 60), beside.log()
    # realtime, as a user runs it; 3 s, so the recorder beside has matched well before the end even on a busy host
    proc = start_node("bringup", "--duration", "3")
    assert proc.wait(120) == 0, proc.log()
    log = proc.log()
    # every sample answered by the controller, or said not seen (a controller behind the wall clock skips)
    seen = re.search(r"\((\d+) samples(?:, (\d+) not seen)?\)", log)
    assert seen and int(seen[1]) + int(seen[2] or 0) == 3001 and "max |e| 1000.000 µm" in log, log
    assert beside.stop() == 0, beside.log()
    run = load(tmp_path / "beside")
    k = np.unique(np.rint(run.stamps_ns / 1e6).astype(int))
    assert k[-1] == 3000, k[-1:]  # the state after the last step
    states = run.recorder_stats["topics"]["/joint_states"]
    assert states["missing"] == 3001 - k.size and states["expected"] == 3001, states
