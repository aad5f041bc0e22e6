"""The report's pipeline: job order, repeated runs, sample checks, figures drawn as their runs come in."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ballscrew_ros import reporting as rp
from ballscrew_ros.bag import BagError
from ballscrew_ros.cli import report as cli
from ballscrew_ros.control import CONTROLLERS
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.reproduction import checks, driver, retry
from ballscrew_ros.reproduction.jobs import CIRCLE_FREQUENCIES_HZ, Settings, jobs_for

pytestmark = pytest.mark.numeric


def test_figures_are_ready_once_every_controllers_run_is_in() -> None:
    """The report renders a Figs 11–14 plot while other runs go on, once all three controllers' runs are in."""
    settings = cli.parse_args([])
    runs = [rp.record_from_sim(sim.run(c, SCENARIOS["step_1mm"], 0.01), "step_1mm") for c in CONTROLLERS]
    res = driver.Results()
    res.near = runs[:2]
    assert driver.ready_figures(settings, res, set()) == []
    res.near = runs
    ready = driver.ready_figures(settings, res, set())
    assert [name for name, _, _ in ready] == ["step_1mm_near.png"]
    assert [r.controller for r in ready[0][1]] == list(CONTROLLERS)
    assert driver.ready_figures(settings, res, {"step_1mm_near.png"}) == []


def test_jobs_alternate_graphs_with_offline_runs_longest_first(tmp_path: Path) -> None:
    jobs = jobs_for(Settings(out=tmp_path))
    assert [j.graph for j in jobs[:4]] == [True, False] * 2  # two graphs (§6, §7), every law through each
    assert [j.controllers for j in jobs if j.graph] == [tuple(CONTROLLERS)] * 2
    graphs = [j.cost for j in jobs if j.graph]
    assert graphs == sorted(graphs, reverse=True)
    assert {j.kind for j in jobs} == {"near", "ros", "circle", "backlash"}
    offline = jobs_for(Settings(out=tmp_path, no_ros=True, circle=False))
    assert {j.kind for j in offline} == {"near", "offline", "backlash"} and not any(j.graph for j in offline)
    assert not any(j.kind == "backlash" and j.scenario == "circle" for j in offline)  # --no-circle: no ball bar


def test_circle_frequencies_default_and_bad_values(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.parse_args([]).circle_hz == CIRCLE_FREQUENCIES_HZ
    with pytest.raises(SystemExit):
        cli.parse_args(["--help"])
    assert "default 0.5,1,2" in " ".join(capsys.readouterr().out.split())  # the help says the real default
    with pytest.raises(SystemExit):
        cli.parse_args(["--circle-hz", "0,1"])


def test_an_incomplete_bag_is_run_once_more_and_twice_incomplete_raises(tmp_path: Path) -> None:
    runs: list[list[str]] = []
    failures = {"b": 1, "c": 2}

    def run(todo: list[str], logs: Path) -> None:
        runs.append([*todo, logs.name])

    def record(u: str) -> str:
        if failures.get(u, 0) > 0:
            failures[u] -= 1
            raise BagError(f"{tmp_path / u}: 3 of 5 samples recorded")
        return u.upper()

    with pytest.raises(BagError):
        retry.with_retry(["a", "b", "c"], run, record, lambda u: tmp_path / u, tmp_path / "logs" / "smc")
    failures.update(b=1, c=0)
    runs.clear()
    (tmp_path / "b").mkdir()
    out, reruns = retry.with_retry(["a", "b"], run, record, lambda u: tmp_path / u, tmp_path / "logs" / "smc")
    assert runs == [["a", "b", "smc"], ["b", "smc.rerun"]]
    assert out == {"a": "A", "b": "B"} and reruns == {"b": "3 of 5 samples recorded"}
    assert (tmp_path / "logs" / "smc" / "b.incomplete").is_dir()  # the first bag is kept beside its logs


def test_missing_samples_are_named_by_their_spans() -> None:
    k = np.concatenate([np.arange(0, 10), np.arange(20, 30)])
    assert checks.missing(k, 32) == "20 of 32 samples recorded, k = 10–19, 30–31 missing"
    checks.require_samples(Path("bag"), np.arange(5), 5)
    with pytest.raises(BagError, match="bag: 4 of 5 samples recorded, k = 2 missing"):
        checks.require_samples(Path("bag"), np.array([0, 1, 3, 4]), 5)


def test_a_bag_that_lost_commands_is_incomplete(tmp_path: Path) -> None:
    from ballscrew_ros.bag import load
    from ballscrew_ros.bag.export import write_run

    res = sim.run("smc", SCENARIOS["step_1mm"], 0.05)
    samples = Path(__file__).resolve().parents[1] / "bags" / "samples"
    checks.require_commands(samples / "step_1mm_smc", [load(samples / "step_1mm_smc")], 1000)
    u = res.torque.copy()
    u[10:20] = np.nan  # answers the recorder never got
    write_run(tmp_path / "lost", res.t, res.theta, res.reference, u)
    with pytest.raises(BagError, match="commands 40 of 50 samples recorded, k = 10–19 missing"):
        checks.require_commands(tmp_path / "lost", [load(tmp_path / "lost")], 50)


def test_a_graph_job_waits_while_another_graph_runs_and_an_offline_job_can_go() -> None:
    from ballscrew_ros.reproduction.jobs import Settings, jobs_for

    queue = jobs_for(Settings())
    graph = next(j for j in queue if j.graph)
    first_offline = next(i for i, j in enumerate(queue) if not j.graph)
    assert queue[0].graph  # the longest graph starts first
    assert driver.next_job(queue, []) == 0 and driver.next_job(queue, [queue[first_offline]]) == 0
    assert driver.next_job(queue, [graph]) == first_offline  # not a second graph beside the first
    graphs_only = [j for j in queue if j.graph]
    assert driver.next_job(graphs_only, [graph]) == 0  # nothing offline left: the next graph goes
