"""Run records: a bag's record carries the figures ``analysis.bag_figures.run_figures`` computes (one place),
``until`` cuts the samples, the figures table refuses two runs of one controller and scenario."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from ballscrew_ros.analysis.bag_figures import run_figures, usable_rows
from ballscrew_ros.bag import BagError, load
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.reporting import records

pytestmark = pytest.mark.numeric

SAMPLE = Path(__file__).resolve().parents[1] / "bags" / "samples" / "step_1mm_csmc"


def test_record_from_bag_has_the_bags_own_figures() -> None:
    run = load(SAMPLE)
    rec = records.record_from_bag(run, "ROS graph")
    assert rec.figures == run_figures(run)
    assert (rec.controller, rec.scenario, rec.source) == ("csmc", "step_1mm", "ROS graph")
    assert rec.rate_hz == pytest.approx(1.0 / run.dt)
    assert rec.t.size == rec.figures["samples"] == int(usable_rows(run).sum())


def test_record_from_bag_until_keeps_the_earlier_samples() -> None:
    run = load(SAMPLE)
    rec = records.record_from_bag(run, scenario="step_1mm", until=0.05)
    assert rec.t.max() < 0.05 and rec.figures["samples"] == rec.t.size == int((run.t < 0.05).sum())
    assert rec.figures == run_figures(run, usable_rows(run, 0.05))
    with pytest.raises(BagError, match="fewer than 2 samples"):
        records.record_from_bag(run, until=run.t[0])


def test_figures_table_and_order() -> None:
    runs = [records.record_from_sim(sim.run(c, SCENARIOS["step_1mm"], 0.01), "step_1mm") for c in ("fsmc", "smc")]
    table = records.figures_table(runs)
    assert set(table) == {"fsmc", "smc"} and table["smc"]["step_1mm"] is runs[1].figures
    assert [r.controller for r in sorted(runs, key=records.run_order)] == ["smc", "fsmc"]
    with pytest.raises(ValueError, match="two runs of smc on step_1mm"):
        records.figures_table([*runs, dataclasses.replace(runs[1])])
    pairs = records.paired_figures(table, {"smc": table["smc"]})
    assert [(c, s) for c, s, _, _ in pairs] == [("smc", "step_1mm")]
