"""A session: many runs through one graph's processes, reset between runs, as a simulator's episodes. One real
session of three runs (three laws, two references, different initial states and lengths) on one axis, beside
fresh graphs of the same runs: every recorded stream of a run after a reset equals the fresh graph's byte for
byte (read back with the mcap reader) and the offline loop; each bag describes its own run; the spec derives the
recorder's bags, the plants' on_finish and the manager's per-run parameters, and refuses runs that differ in
more than a run's parameters."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from ballscrew_ros.graph.axes import Axis, session_graph
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import SCENARIOS

pytestmark = [pytest.mark.ros, pytest.mark.numeric, pytest.mark.slow]

RUNS = (("fsmc", "sine_5mm", 0.3), ("smc", "step_1mm", 0.2), ("csmc", "sine_1mm_1hz", 0.25))
"""(law, scenario, duration) of each run: sines start on the reference (θ0, ω0, z0, ẑ0 set), the step at rest."""


def axes(bags: Path, tag: str) -> list[list[Axis]]:
    return [[Axis("x", law, SCENARIOS[s], d, bags / f"{tag}{i}_{law}")] for i, (law, s, d) in enumerate(RUNS)]


def streams(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    """Every message of the bag's stamped streams, ``(log time, CDR bytes)`` by topic (mcap's reader)."""
    from mcap.reader import make_reader

    out: dict[str, list[tuple[int, bytes]]] = {}
    for path in sorted(bag.glob("*.mcap")):
        with path.open("rb") as f:
            for _schema, channel, message in make_reader(f).iter_messages():
                if channel.topic.rsplit("/", 1)[-1] in ("joint_states", "torque_command", "controller_state",
                                                       "reference", "clock"):  # fmt: skip
                    out.setdefault(channel.topic, []).append((message.log_time, bytes(message.data)))
    return out


def descriptions(bag: Path) -> dict[str, Any]:
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {d["node"]: d for d in json.loads(meta["custom_data"]["ballscrew_ros.run_description"])}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[list[Axis]], list[list[Axis]]]:
    """One session of :data:`RUNS`, and each run again as a fresh graph of its own (new processes)."""
    from conftest import domain_environment

    from ballscrew_ros.graph.run import run_graph, run_session

    tmp = tmp_path_factory.mktemp("session")
    session, fresh = axes(tmp, "session"), axes(tmp, "fresh")
    with domain_environment():
        bags = run_session(session, tmp / "logs", margin=0.0)
        assert bags == [[run[0].bag] for run in session]
        for i, run in enumerate(fresh):
            run_graph(run, tmp / f"logs{i}", margin=0.0, domain_per_bag=True)
    return session, fresh


def test_a_run_after_a_reset_equals_a_fresh_graphs_run_byte_for_byte(recorded) -> None:
    session, fresh = recorded
    for (mine,), (theirs,) in zip(session, fresh, strict=True):
        got, want = streams(mine.bag), streams(theirs.bag)
        assert sorted(got) == ["/x/clock", "/x/controller_state", "/x/joint_states", "/x/reference",
                               "/x/torque_command"]  # fmt: skip
        for topic in got:
            assert got[topic] == want[topic], (mine.bag.name, topic)


def test_every_run_of_the_session_equals_the_offline_loop(recorded) -> None:
    from ballscrew_ros.bag import load

    session, _ = recorded
    for (axis,) in session:
        off = sim.run(axis.controller, axis.reference, axis.duration,
                      start_on_reference=sim.starts_on_reference(axis.reference))  # fmt: skip
        run = load(axis.bag)
        n = off.t.size
        k = np.rint(run.t * 1000.0).astype(int)
        np.testing.assert_array_equal(k, np.arange(n + 1))  # from k = 0, every sample once, state n last
        np.testing.assert_array_equal(run.theta[:n], off.theta)
        np.testing.assert_array_equal(run.u[:n], off.torque)


def test_each_bag_describes_its_own_run(recorded) -> None:
    session, _ = recorded
    for (axis,), (law, scenario, duration) in zip(session, RUNS, strict=True):
        desc = descriptions(axis.bag)
        assert sorted(desc) == ["controller", "plant", "reference"]
        assert desc["controller"]["controller"] == law
        assert desc["reference"]["reference"] == SCENARIOS[scenario].describe()
        assert desc["plant"]["duration"] == duration
        assert desc["plant"]["initial_state"]["theta0"] == axis.plant_params(False)["theta0"]


def test_the_session_spec_derives_bags_finish_and_per_run_parameters(tmp_path: Path) -> None:
    runs = axes(tmp_path, "s")
    spec, plans = session_graph(runs)
    (recorder,) = [n for n in spec.nodes if n.executable == "recorder"]
    i = recorder.args.index("-o")
    assert recorder.args[i + 1 : i + 4] == tuple(str(r[0].bag) for r in runs)  # one bag per run, in order
    (plant,) = [n for n in spec.nodes if n.executable == "plant"]
    assert plant.params["on_finish"] == "deactivate" and plant.params["duration"] == 0.3
    (plan,) = plans.values()  # one group: the axis's bag
    assert [p["/x/controller"]["controller"] for p in plan] == ["smc", "csmc"]  # the runs after the first
    assert plan[0]["/x/plant"] == {"duration": 0.2, "theta0": 0.0, "omega0": 0.0, "z0": 0.0}  # step: from rest
    assert plan[1]["/x/reference"]["type"] == "sine"
    with pytest.raises(ValueError, match="axes"):
        session_graph([runs[0], [Axis("y", "smc", SCENARIOS["step_1mm"], 0.1, tmp_path / "b")]])
    other = Axis("x", "smc", SCENARIOS["step_1mm"], 0.1, tmp_path / "c", feedback="table")
    with pytest.raises(ValueError, match="differs from the first run's in more than"):
        session_graph([runs[0], [other]])


def test_a_session_of_one_run_ends_with_its_run(ros_domain, tmp_path: Path) -> None:
    """The report repeats an incomplete bag as a session of its own run: its manager ends with that run."""
    from ballscrew_ros.graph.run import run_session

    (run,) = axes(tmp_path, "one")[1:2]
    assert run_session([run], tmp_path / "logs", margin=0.0, timeout=60.0) == [[run[0].bag]]
    assert streams(run[0].bag)["/x/joint_states"][-1][0] == 200_000_000  # state n = 200 of the 0.2 s step
