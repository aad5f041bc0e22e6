"""The §7 circle through the real ROS graph: two circles (CW, CCW) of one controller as four namespaced axes
(``cw_2hz/x``, ``cw_2hz/y``, ``ccw_2hz/x``, ``ccw_2hz/y``: plant, controller, reference processes each) in one
lockstep graph, one recorder process and bag per circle. Each bag holds both axes and every node's run
description, each recorded path equals the offline circle (``simulate_circle``) bit for bit, and
``python -m ballscrew_ros dbb BAG BAG`` pairs the two bags into the ISO 230-4 table of the offline test.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from ballscrew_ros.bag.load import namespaces
from ballscrew_ros.bag.writer import RUN_DESCRIPTION_KEY
from ballscrew_ros.graph.axes import Axis, circle_axes
from ballscrew_ros.graph.run import run_graph
from ballscrew_ros.studies.circle import bidirectional, simulate_circle

pytestmark = [pytest.mark.ros, pytest.mark.numeric, pytest.mark.slow]

CONTROLLER = "fsmc"
RADIUS_MM = 1.0
FREQUENCY_HZ = 2.0
SETTLE_TURNS = 0.25  # 0.625 s per circle: the shortest run with a run-in and one whole turn


def test_two_axis_circle_graph_records_one_bag_per_circle_equal_to_the_offline_loop(ros_domain, tmp_path, capsys):
    from ballscrew_ros.cli.dbb import main
    from ballscrew_ros.studies.circle_runs import load_runs

    axes = circle_axes(CONTROLLER, RADIUS_MM, [FREQUENCY_HZ], tmp_path / "bags", SETTLE_TURNS)
    assert [a.ns for a in axes] == ["cw_2hz/x", "cw_2hz/y", "ccw_2hz/x", "ccw_2hz/y"]
    bags = run_graph(axes, tmp_path / "logs")
    assert sorted(b.name for b in bags) == ["fsmc_ccw_2hz", "fsmc_cw_2hz"]
    paths = {}
    for direction in ("cw", "ccw"):
        bag = tmp_path / "bags" / f"fsmc_{direction}_2hz"
        assert namespaces(bag) == [f"/{direction}_2hz/x", f"/{direction}_2hz/y"]
        # every node's latched run description (plant, controller and reference of both axes) reached the metadata
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        descs = json.loads(meta["custom_data"][RUN_DESCRIPTION_KEY])
        got = sorted((d["namespace"], d["node"]) for d in descs)
        assert got == [(f"/{direction}_2hz/{a}", n) for a in "xy" for n in ("controller", "plant", "reference")], (
            got
        )
        offline = simulate_circle(
            CONTROLLER, RADIUS_MM, FREQUENCY_HZ, direction, settle=SETTLE_TURNS / FREQUENCY_HZ
        )
        (recorded,) = load_runs(str(bag), settle=offline.settle)
        n = offline.t.size
        # the plants ran PLANT_MARGIN beyond the duration (the samples a lagging recorder may miss)
        assert recorded.t[-1] > offline.t[-1] + 0.01
        run = recorded.until(offline.t[-1] + 1e-3)
        assert run.direction == direction and run.controller == CONTROLLER
        assert run.t.size == n + 1  # the state after the offline run's last command
        np.testing.assert_array_equal(np.rint(run.t * 1e3), np.arange(n + 1))  # every sample k·1 ms once
        for ros, off in ((run.x, offline.x), (run.y, offline.y), (run.torque_x, offline.torque_x)):
            np.testing.assert_array_equal(ros[:n], off)
        assert np.ptp(run.x) > 1.9e-3 and np.ptp(run.y) > 1.9e-3  # the axes went round the 1 mm circle
        paths[direction] = (run, offline)
    ros_test = bidirectional(paths["cw"][0], paths["ccw"][0])
    off_test = bidirectional(paths["cw"][1], paths["ccw"][1])
    assert ros_test.bidirectional_deviation == off_test.bidirectional_deviation
    assert ros_test.cw.circular_deviation == off_test.cw.circular_deviation

    # the dbb command on the two bags: the whole recorded turns after the run-in, CW and CCW paired
    bag_args = [str(tmp_path / "bags" / f"fsmc_{d}_2hz") for d in ("cw", "ccw")]
    settle = SETTLE_TURNS / FREQUENCY_HZ
    assert main([*bag_args, "--settle", str(settle), "--detail"]) == 0
    out = capsys.readouterr().out
    (cw,), (ccw,) = (load_runs(b, settle=settle) for b in bag_args)
    assert f"bidirectional G(b) = {bidirectional(cw, ccw).bidirectional_deviation * 1e6:.3f} µm" in out
    assert "== fsmc\nR = 1 mm, feed = 75" in out  # 2 Hz on R = 1 mm: 754 mm/min


def test_circle_axes_and_run_graph_reject_bad_input(tmp_path: Path) -> None:
    from ballscrew_ros.loop.trajectory import Step

    with pytest.raises(ValueError, match="settle_turns"):
        circle_axes("smc", 1.0, [1.0], tmp_path, settle_turns=-1.0)
    with pytest.raises(ValueError, match="direction"):
        circle_axes("smc", 1.0, [1.0], tmp_path, directions=("up",))
    with pytest.raises(ValueError, match="namespace"):
        Axis("1x", "smc", Step(amplitude_mm=1.0), 1.0, tmp_path / "b")
    with pytest.raises(ValueError, match="duration"):
        Axis("x", "smc", Step(amplitude_mm=1.0), 0.0, tmp_path / "b")
    with pytest.raises(ValueError, match="distinct"):
        run_graph([Axis("x", "smc", Step(amplitude_mm=1.0), 1.0, tmp_path / "b")] * 2, tmp_path / "logs")
